// The rate windows (LearnerParams::rate_window; results best_window_rate, low_window_after_steady)
// against an independent path, the learner's own trace; and keep_best, which must leave learning
// exactly as it was and fly the best window's policy in the final evaluation.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/integrators/factory.hpp"
#include "hybridlearn/systems/serpent.hpp"
#include "test_util.hpp"

namespace hybridlearn {
namespace {

LearnerBatch serpent_batch(int lanes, LearnerParams p) { return testing::serpent3_batch(lanes, p, 7); }

LearnerParams params(bool keep_best) {
  LearnerParams p = serpent_learner_params(apply_mode({}, "steady"));  // reward: the segment's integral
  p.max_hits = 6000;
  p.rate_window = 500;
  p.eval_burn_in_hits = 20;
  p.eval_hits = 200;
  p.keep_best = keep_best;
  return p;
}

// Every learning hit of every lane: time and the segment's reward (its integral, so the rewards of
// a window add up to the accumulator's rise over it).
struct Recorder final : TraceSink {
  std::vector<std::vector<std::pair<double, double>>> hits = std::vector<std::vector<std::pair<double, double>>>(4);
  bool wants(int lane) const override { return lane < 4; }
  void row(const TraceRow& r) override {
    if (!r.evaluating) hits[static_cast<std::size_t>(r.lane)].emplace_back(r.t, r.reward);
  }
};

TEST(RateWindows, BestAndLowestAfterSteadyAreTheTracesWindows) {
  LearnerBatch b = serpent_batch(4, params(false));
  Recorder rec;
  train(b, *make_integrator_factory(IntegratorSpec{"dopri"})(), &rec);
  int steady = 0;
  for (int l = 0; l < 4; ++l) {
    const LaneResult& r = b.results[static_cast<std::size_t>(l)];
    const auto& h = rec.hits[static_cast<std::size_t>(l)];
    ASSERT_EQ(static_cast<long>(h.size()), r.learning_hits);
    double best = -INFINITY, low = INFINITY, t0 = 0.0, sum = 0.0;
    for (std::size_t n = 1; n <= h.size(); ++n) {
      sum += h[n - 1].second;
      if (n % 500 != 0) continue;
      const double rate = sum / (h[n - 1].first - t0);
      best = std::max(best, rate);
      if (r.steady && static_cast<long>(n) - 500 >= r.steady_iterations) low = std::min(low, rate);
      t0 = h[n - 1].first;
      sum = 0.0;
    }
    EXPECT_NEAR(r.best_window_rate, best, 1e-9 * std::abs(best)) << "lane " << l;
    if (std::isfinite(low)) {
      ++steady;
      EXPECT_NEAR(r.low_window_after_steady, low, 1e-9 * std::abs(low)) << "lane " << l;
    } else {
      EXPECT_TRUE(std::isnan(r.low_window_after_steady)) << "lane " << l;
    }
  }
  EXPECT_GE(steady, 1);  // the test must see the "after steady" part too
}

TEST(KeepBest, LearnsExactlyAsWithoutItAndEvaluatesTheBestWindowsPolicy) {
  LearnerBatch plain = serpent_batch(4, params(false)), kept = serpent_batch(4, params(true));
  auto integrator = make_integrator_factory(IntegratorSpec{"dopri"})();
  train(plain, *integrator);
  train(kept, *integrator);
  const BatchShape& sh = kept.shape();
  for (int l = 0; l < 4; ++l) {
    const LaneResult &p = plain.results[static_cast<std::size_t>(l)], &k = kept.results[static_cast<std::size_t>(l)];
    EXPECT_EQ(p.learning_hits, k.learning_hits);
    EXPECT_EQ(p.explore_hits, k.explore_hits);
    EXPECT_EQ(p.steady_iterations, k.steady_iterations);
    EXPECT_EQ(p.best_window_rate, k.best_window_rate);
    // The evaluation flew the best window's Q (it does not learn, so Q is still that one).
    int differ = 0;
    for (int s = 0; s < sh.states(); ++s)
      for (int a = 0; a < sh.k; ++a)
        if (kept.is_valid(l, s, a)) {
          EXPECT_EQ(kept.q[kept.pair_at(s * sh.k + a, l)], kept.best_q[kept.pair_at(s * sh.k + a, l)]);
          differ += plain.q[plain.pair_at(s * sh.k + a, l)] != kept.q[kept.pair_at(s * sh.k + a, l)];
        }
    EXPECT_GT(differ, 0) << "lane " << l << ": the best window was the last one, nothing tested";
    for (int i = 0; i < sh.eta; ++i) EXPECT_GE(kept.offsets[kept.at(i, l)], kept.best_offsets[kept.at(i, l)]);
  }
}

// The best offsets come back only where the state stays inside: a face whose best offset lies at
// or behind the state keeps its own (the state on a face would end a zero-duration segment).
TEST(KeepBest, ABestOffsetThatWouldPassTheStateIsNotRestored) {
  LearnerBatch b = serpent_batch(1, params(true));
  b.best_window[0] = 0.5;
  const int up = 0, down = 1;  // faces +e_1 and -e_1 (rows 2j, 2j + 1)
  b.x[b.at(0, 0)] = 0.4;       // joint 1 at 0.4
  b.offsets[b.at(up, 0)] = 1.0;
  b.offsets[b.at(down, 0)] = 1.0;
  b.best_offsets[b.at(up, 0)] = 0.3;    // behind the state: would pass it
  b.best_offsets[b.at(down, 0)] = 0.7;  // in front (0.4 from -0.7): restored
  Learner::restore_best(b, 0);
  EXPECT_EQ(b.offsets[b.at(up, 0)], 1.0);
  EXPECT_EQ(b.offsets[b.at(down, 0)], 0.7);
  b.best_offsets[b.at(up, 0)] = 0.4;  // exactly at the state: kept as well
  Learner::restore_best(b, 0);
  EXPECT_EQ(b.offsets[b.at(up, 0)], 1.0);
}

}  // namespace
}  // namespace hybridlearn
