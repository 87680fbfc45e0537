// Evaluations (LearnerParams::evaluate_every, hits_to_target): an evaluation runs on a copy of
// the lane and must leave the learner itself exactly as it would have run without it, for every
// integrator; and the rate it measures must be that of an independent path, a learner whose
// budget ends at the evaluation.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/integrators/factory.hpp"
#include "hybridlearn/systems/serpent.hpp"
#include "test_util.hpp"

namespace hybridlearn {
namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

LearnerBatch serpent_batch(int lanes, LearnerParams p) {
  return testing::serpent3_batch(lanes, testing::serpent_params(p), 5);  // its reward and corner rule, the test's budget
}

enum class Case { brockett_analytic, brockett_dopri, brockett_cvode, serpent_dopri };

std::vector<LaneResult> run(Case c, int lanes, LearnerParams p) {
  const bool serpent = c == Case::serpent_dopri;
  const char* integ = c == Case::brockett_analytic ? "analytic" : c == Case::brockett_cvode ? "cvode" : "dopri";
  LearnerBatch b = serpent ? serpent_batch(lanes, p) : testing::brockett_batch(lanes, 4, 32, p);
  auto integrator = make_integrator_factory(IntegratorSpec{integ})();
  train(b, *integrator);
  return b.results;
}

LearnerParams small(LearnerParams p, long max_hits) {
  p.max_hits = max_hits;
  p.post_convergence_hits = 300;
  p.eval_burn_in_hits = 20;
  p.eval_hits = 100;
  return p;
}

void expect_same_learner(const LaneResult& a, const LaneResult& b, const char* what) {
  EXPECT_EQ(a.periodic, b.periodic) << what;
  EXPECT_EQ(a.periodic_iterations, b.periodic_iterations) << what;
  EXPECT_EQ(a.learning_hits, b.learning_hits) << what;
  EXPECT_EQ(a.explore_hits, b.explore_hits) << what;
  EXPECT_EQ(a.integrator_steps, b.integrator_steps) << what;
  EXPECT_EQ(a.rhs_evals, b.rhs_evals) << what;
  EXPECT_EQ(a.corner_fallbacks, b.corner_fallbacks) << what;
  EXPECT_EQ(a.tune_trials, b.tune_trials) << what;
  EXPECT_EQ(a.tune_accepted, b.tune_accepted) << what;
  EXPECT_EQ(a.steady_iterations, b.steady_iterations) << what;
  EXPECT_EQ(a.failed(), b.failed()) << what;
  EXPECT_TRUE(same_bits(a.greedy_rate, b.greedy_rate)) << what << ": " << a.greedy_rate << " vs " << b.greedy_rate;
  EXPECT_TRUE(same_bits(a.sim_time, b.sim_time)) << what;
}

class Evaluations : public ::testing::TestWithParam<Case> {};

// Every field of every lane bit-identical with and without evaluations, in value mode and in the
// tuning mode (adaptive: tuning state is copied and must not leak back), 1 and 5 lanes.
TEST_P(Evaluations, LeaveTheLearnerAsItWouldHaveRun) {
  const Case c = GetParam();
  const long budget = c == Case::serpent_dopri ? 900 : 1500;
  for (const char* mode : {"value", "adaptive"}) {
    if (c == Case::serpent_dopri && std::string(mode) == "adaptive") continue;  // tuning needs a planar x_I
    LearnerParams p = small(apply_mode({}, mode), budget);
    p.tune_after_hits = 100;
    for (int lanes : {1, 5}) {
      const auto plain = run(c, lanes, p);
      LearnerParams q = p;
      q.evaluate_every = 70;
      const auto checked = run(c, lanes, q);
      for (int l = 0; l < lanes; ++l) {
        SCOPED_TRACE(std::string(mode) + ", lane " + std::to_string(l) + " of " + std::to_string(lanes));
        expect_same_learner(plain[l], checked[l], "with evaluations");
        EXPECT_TRUE(plain[l].evaluation_rates.empty());
        // One per evaluation strictly before the end of learning.
        EXPECT_EQ(static_cast<long>(checked[l].evaluation_rates.size()), (checked[l].learning_hits - 1) / 70);
      }
    }
  }
}

// The rate at evaluation H is the final greedy rate of the same learner with max_hits = H (its
// first H hits are the same; it then evaluates the same frozen policy from the same state).
TEST_P(Evaluations, RateIsThatOfALearnerWhoseBudgetEndsThere) {
  const Case c = GetParam();
  LearnerParams p = small(apply_mode({}, "value"), 500);
  p.post_convergence_hits = 1000000;  // learning ends at max_hits, never earlier
  p.evaluate_every = 100;
  const auto checked = run(c, 3, p);
  for (int j = 0; j < 4; ++j) {
    LearnerParams stop = p;
    stop.evaluate_every = 0;
    stop.max_hits = 100L * (j + 1);
    const auto stopped = run(c, 3, stop);
    for (int l = 0; l < 3; ++l) {
      ASSERT_EQ(checked[l].evaluation_rates.size(), 4u);
      EXPECT_TRUE(same_bits(checked[l].evaluation_rates[static_cast<std::size_t>(j)], stopped[l].greedy_rate))
          << "lane " << l << " at hit " << stop.max_hits << ": " << checked[l].evaluation_rates[j] << " vs "
          << stopped[l].greedy_rate;
    }
  }
}

// hits_to_target from the rule, recomputed here from the evaluation rates and the final rate.
long expected_hits_to_target(const LaneResult& r, long every, double target) {
  if (!(r.greedy_rate >= target)) return -1;
  long since = r.learning_hits;
  for (std::size_t j = r.evaluation_rates.size(); j-- > 0;) {
    if (!(r.evaluation_rates[j] >= target)) break;
    since = every * static_cast<long>(j + 1);
  }
  return since;
}

TEST_P(Evaluations, HitsToTargetIsTheStartOfTheRunThatHoldsToTheEnd) {
  const Case c = GetParam();
  LearnerParams p = small(apply_mode({}, "value"), 1200);
  p.evaluate_every = 50;
  const auto first = run(c, 4, p);
  // A target in the middle of the measured rates, so that some evaluations miss it.
  std::vector<double> rates;
  for (const auto& r : first) rates.insert(rates.end(), r.evaluation_rates.begin(), r.evaluation_rates.end());
  ASSERT_FALSE(rates.empty());
  std::sort(rates.begin(), rates.end());
  p.target_rate = rates[rates.size() / 2];
  const auto again = run(c, 4, p);
  int held = 0;
  for (const auto& r : again) {
    EXPECT_EQ(r.hits_to_target, expected_hits_to_target(r, 50, p.target_rate));
    held += r.hits_to_target >= 0;
  }
  // Without evaluations there is nothing to report.
  LearnerParams off = p;
  off.evaluate_every = 0;
  for (const auto& r : run(c, 4, off)) EXPECT_EQ(r.hits_to_target, -1);
  RecordProperty("held", held);
}

INSTANTIATE_TEST_SUITE_P(Integrators, Evaluations,
                         ::testing::Values(Case::brockett_analytic, Case::brockett_dopri, Case::brockett_cvode,
                                           Case::serpent_dopri),
                         [](const auto& info) {
                           switch (info.param) {
                             case Case::brockett_analytic: return std::string("BrockettAnalytic");
                             case Case::brockett_dopri: return std::string("BrockettDopri");
                             case Case::brockett_cvode: return std::string("BrockettCvode");
                             default: return std::string("SerpentDopri");
                           }
                         });

// The copy an evaluation evaluates holds every buffer of the lane it was made from.
TEST(CloneLanes, CopiesEveryBufferOfTheListedLanes) {
  LearnerBatch b = testing::brockett_batch(10, 4, 32, apply_mode({}, "adaptive"));
  int salt = 0;
  b.for_each_buffer([&](const char*, auto& v, BufferRole) {
    for (auto& e : v) {
      using T = std::decay_t<decltype(e)>;
      if constexpr (std::is_enum_v<T>) e = static_cast<T>((++salt) % 5);
      else e = static_cast<T>(++salt % 1000);
    }
  });
  const std::vector<int> pick = {7, 2, 9};
  const LearnerBatch c = b.clone_lanes(pick);
  ASSERT_EQ(c.lanes(), 3);
  std::vector<const char*> names;
  std::vector<std::vector<double>> src, dst;  // per buffer: the values of lane pick[i] / copy lane i
  auto values = [](const auto& v, std::size_t rows, int stride, int lane, bool lane_major) {
    std::vector<double> out;
    for (std::size_t r = 0; r < rows; ++r)
      out.push_back(static_cast<double>(lane_major ? v[static_cast<std::size_t>(lane) * rows + r]
                                                   : v[r * static_cast<std::size_t>(stride) + static_cast<std::size_t>(lane)]));
    return out;
  };
  for (int i = 0; i < 3; ++i) {
    b.for_each_buffer([&](const char* name, const auto& v, BufferRole) {
      if (i == 0) names.push_back(name);
      src.push_back(values(v, b.rows_of(name, v), b.stride(), pick[static_cast<std::size_t>(i)], LearnerBatch::is_lane_major(name)));
    });
    c.for_each_buffer([&](const char* name, const auto& v, BufferRole) {
      dst.push_back(values(v, c.rows_of(name, v), c.stride(), i, LearnerBatch::is_lane_major(name)));
    });
  }
  ASSERT_EQ(src.size(), dst.size());
  for (std::size_t j = 0; j < src.size(); ++j) EXPECT_EQ(src[j], dst[j]) << names[j % names.size()];
}

}  // namespace
}  // namespace hybridlearn
