// In-flight snapshots (core/learner.hpp TrainControl): a batch saved while it runs and loaded into
// a fresh batch finishes with exactly the results of an uninterrupted run, for every integrator
// and from any of its snapshots; saving changes nothing; `now` stops the run after one save.
#include <gtest/gtest.h>

#include <atomic>
#include <cstring>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "hybridlearn/core/batch_io.hpp"
#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/integrators/factory.hpp"
#include "hybridlearn/systems/serpent.hpp"
#include "test_util.hpp"

namespace hybridlearn {
namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

struct Case {
  const char* name;
  const char* integrator;
  bool serpent;
  const char* mode;
  bool together = false;  // the 3 lanes are one group of one problem (LearnerParams::lanes), exchanging
};

LearnerBatch make_batch(const Case& c, int lanes) {
  LearnerParams p = apply_mode({}, c.mode);
  p.max_hits = c.serpent ? 700 : 1500;
  p.post_convergence_hits = 400;
  p.tune_after_hits = 100;
  p.eval_burn_in_hits = 20;
  p.eval_hits = 100;
  p.evaluate_every = 250;  // evaluations and snapshots together
  if (!c.serpent) return testing::brockett_batch(lanes, 4, 32, p);
  if (!c.together) return testing::serpent3_batch(lanes, testing::serpent_params(p), 5);
  p.lanes = lanes;
  p.exchange_every = 60;      // several exchanges, between the evaluations and snapshots
  p.replace_fraction = 0.34;  // one of the 3 lanes is replaced at each
  static const auto sys = std::make_shared<const SerpentSystem>(3);
  SerpentSetup setup;
  setup.links = 3;
  setup.controllers = 12;
  const LearningProblem problem = make_serpent_problem(setup, 5, sys);
  std::vector<std::uint64_t> seeds;
  for (int g = 0; g < lanes; ++g) seeds.push_back(derive_seed(5, static_cast<std::uint64_t>(g)));
  const auto n = static_cast<std::size_t>(lanes);
  LearnerBatch b(std::vector<LearningProblem>(n, problem), std::vector<LearnerParams>(n, testing::serpent_params(p)), seeds);
  for (std::size_t l = 0; l < n; ++l) b.group[l] = 0;
  return b;
}

void expect_same(const std::vector<LaneResult>& a, const std::vector<LaneResult>& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t l = 0; l < a.size(); ++l) {
    EXPECT_EQ(a[l].learning_hits, b[l].learning_hits) << what << " lane " << l;
    EXPECT_EQ(a[l].explore_hits, b[l].explore_hits) << what << " lane " << l;
    EXPECT_EQ(a[l].periodic_iterations, b[l].periodic_iterations) << what << " lane " << l;
    EXPECT_EQ(a[l].integrator_steps, b[l].integrator_steps) << what << " lane " << l;
    EXPECT_EQ(a[l].rhs_evals, b[l].rhs_evals) << what << " lane " << l;
    EXPECT_EQ(a[l].tune_accepted, b[l].tune_accepted) << what << " lane " << l;
    EXPECT_EQ(a[l].steady_iterations, b[l].steady_iterations) << what << " lane " << l;
    EXPECT_EQ(a[l].evaluation_rates, b[l].evaluation_rates) << what << " lane " << l;
    EXPECT_TRUE(same_bits(a[l].greedy_rate, b[l].greedy_rate)) << what << " lane " << l;
    EXPECT_TRUE(same_bits(a[l].sim_time, b[l].sim_time)) << what << " lane " << l;
  }
}

class Snapshots : public ::testing::TestWithParam<Case> {};

TEST_P(Snapshots, AnySnapshotResumesToTheUninterruptedResult) {
  const Case c = GetParam();
  auto integrator = make_integrator_factory(IntegratorSpec{c.integrator})();
  LearnerBatch plain = make_batch(c, 3);
  train(plain, *integrator);
  if (c.together)  // the exchanges ran (each restarts the lanes' rates at their time)
    for (int l = 0; l < 3; ++l) EXPECT_GT(plain.xchg_t0[static_cast<std::size_t>(l)], 0.0) << "lane " << l;

  LearnerBatch saving = make_batch(c, 3);
  std::vector<std::string> files;
  TrainControl ctl;
  ctl.interval_s = 1e-9;  // a snapshot at every standstill
  ctl.save = [&](const LearnerBatch& b) {
    std::ostringstream out;
    save_batch_state(b, out);
    files.push_back(out.str());
  };
  train(saving, *integrator, nullptr, &ctl);
  expect_same(plain.results, saving.results, "saving");
  ASSERT_GT(files.size(), 20u);
  EXPECT_EQ(ctl.saves, static_cast<long>(files.size()));
  for (std::size_t k : {std::size_t{0}, files.size() / 3, files.size() / 2, files.size() - 1}) {
    LearnerBatch resumed = make_batch(c, 3);
    std::istringstream in(files[k]);
    load_batch_state(resumed, in, "snapshot");
    TrainControl again;
    again.resumed = true;
    again.save = [](const LearnerBatch&) {};
    train(resumed, *integrator, nullptr, &again);
    expect_same(plain.results, resumed.results, "resumed from snapshot " + std::to_string(k));
  }
}

TEST_P(Snapshots, NowSavesOnceAndStops) {
  const Case c = GetParam();
  auto integrator = make_integrator_factory(IntegratorSpec{c.integrator})();
  LearnerBatch b = make_batch(c, 3);
  std::atomic<bool> now{true};
  TrainControl ctl;
  ctl.now = &now;
  std::string file;
  ctl.save = [&](const LearnerBatch& batch) {
    std::ostringstream out;
    save_batch_state(batch, out);
    file = out.str();
  };
  train(b, *integrator, nullptr, &ctl);
  EXPECT_TRUE(ctl.stopped);
  EXPECT_EQ(ctl.saves, 1);
  for (int l = 0; l < b.lanes(); ++l) EXPECT_EQ(b.phase[static_cast<std::size_t>(l)], LanePhase::paused);
  // ... and what it saved finishes as if it had never stopped.
  LearnerBatch plain = make_batch(c, 3);
  train(plain, *integrator);
  LearnerBatch resumed = make_batch(c, 3);
  std::istringstream in(file);
  load_batch_state(resumed, in, "snapshot");
  TrainControl again;
  again.resumed = true;
  again.save = [](const LearnerBatch&) {};
  train(resumed, *integrator, nullptr, &again);
  expect_same(plain.results, resumed.results, "after now");
}

INSTANTIATE_TEST_SUITE_P(Integrators, Snapshots,
                         ::testing::Values(Case{"BrockettAnalyticAdaptive", "analytic", false, "adaptive"},
                                           Case{"BrockettDopriValue", "dopri", false, "value"},
                                           Case{"BrockettCvodeValue", "cvode", false, "value"},
                                           Case{"SerpentDopriSteady", "dopri", true, "steady"},
                                           Case{"SerpentDopriSteadyTogether", "dopri", true, "steady", true}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace hybridlearn
