#include "hybridlearn/core/learner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "test_util.hpp"

namespace hybridlearn {
namespace {

LearnerBatch one_lane(const LearningProblem& p, LearnerParams params = {}) {
  return LearnerBatch({p}, {params}, {5});
}

// Puts lane 0 on boundary `face` (0-based) at x_I = x, as if a segment under controller `a`
// that started at state s at time t0 with reward accumulator r0 just ended at time t with r.
void place_hit(LearnerBatch& b, int s, int a, int face, Eigen::Vector2d x, double t0, double t, double r0, double r) {
  b.beta[0] = s;
  b.xi[0] = a;
  b.x[b.at(0, 0)] = x[0];
  b.x[b.at(1, 0)] = x[1];
  b.x[b.at(3, 0)] = r;
  b.seg_t0[0] = t0;
  b.seg_r0[0] = r0;
  b.t[0] = t;
  b.hit[0] = face;
  for (int j = 0; j < 2; ++j) b.u[b.at(j, 0)] = b.controllers[b.ctrl_at(a, j, 0)];
}

double Q(const LearnerBatch& b, int s, int a) { return b.q[b.pair_at(s * b.shape().k + a, 0)]; }

void set_history(LearnerBatch& b, int s, int a, std::initializer_list<double> vals) {
  const int W = b.shape().window, k = b.shape().k;
  int w = 0;
  for (double v : vals) b.q_hist[b.hist_at(s * k + a, w++ % W, 0)] = v;
  b.q_count[b.pair_at(s * k + a, 0)] = static_cast<std::int32_t>(vals.size());
}

}  // namespace

TEST(Learner, UpdateTenOnHandComputedNumbers) {
  LearnerParams p;
  p.step = BoundaryStep::frozen;
  LearnerBatch b = one_lane(testing::square_problem(0.5), p);
  // State 1 (boundary 1, normal +x), controller 3 (index 2, -x) flew to boundary 3 (normal -x).
  b.set_q(0, 1, 2, 0.1);
  b.set_q(0, 3, 0, 0.8);   // the only valid controller at boundary 3 (+x)
  b.set_q(0, 3, 1, 50.0);  // invalid at boundary 3: must not enter max_a Q(s', a)
  place_hit(b, 1, 2, 2, {-0.5, 0.0}, 1.0, 3.0, 0.1, 0.5);
  Learner L;
  const int lane = 0;
  L.on_hits(b, std::span<const int>(&lane, 1));
  // R = (0.5 - 0.1) / (3 - 1) = 0.2; Q += 0.75 * (0.2 + 0.25 * 0.8 - 0.1) = 0.225
  EXPECT_NEAR(Q(b, 1, 2), 0.325, 1e-15);
  EXPECT_EQ(b.q_count[b.pair_at(1 * 4 + 2, 0)], 1);
  EXPECT_EQ(b.hits[0], 1);
  EXPECT_EQ(b.beta[0], 3);
}

TEST(Learner, IntegralRewardUsesTheSegmentIntegral) {
  LearnerParams p;
  p.step = BoundaryStep::frozen;
  p.reward = RewardKind::segment_integral;
  LearnerBatch b = one_lane(testing::square_problem(0.5), p);
  place_hit(b, 1, 2, 2, {-0.5, 0.0}, 1.0, 3.0, 0.1, 0.5);
  Learner L;
  const int lane = 0;
  L.on_hits(b, std::span<const int>(&lane, 1));
  EXPECT_NEAR(Q(b, 1, 2), 0.75 * 0.4, 1e-15);  // R = 0.4, Q(s', .) = 0
}

TEST(Learner, ExcessRewardSubtractsTheAverageRateTimesDuration) {
  LearnerParams p;
  p.step = BoundaryStep::frozen;
  p.reward = RewardKind::segment_excess;
  LearnerBatch b = one_lane(testing::square_problem(0.5), p);
  place_hit(b, 1, 2, 2, {-0.5, 0.0}, 1.0, 3.0, 0.1, 0.5);
  Learner L;
  const int lane = 0;
  L.on_hits(b, std::span<const int>(&lane, 1));
  // average rate so far 0.1 / 1 = 0.1; R = 0.4 - 0.1 * 2 = 0.2
  EXPECT_NEAR(Q(b, 1, 2), 0.75 * 0.2, 1e-15);
}

TEST(Learner, AlphaDecayUsesThePairsUpdateCount) {
  LearnerParams p;
  p.step = BoundaryStep::frozen;
  p.alpha_decay = 2.0;
  LearnerBatch b = one_lane(testing::square_problem(0.5), p);
  b.set_q(0, 1, 2, 0.1);
  b.set_q(0, 3, 0, 0.8);
  set_history(b, 1, 2, {0.1, 0.1, 0.1, 0.1, 0.1, 0.1});  // 6 earlier updates of (1, 3)
  place_hit(b, 1, 2, 2, {-0.5, 0.0}, 1.0, 3.0, 0.1, 0.5);
  b.rebuild_caches(0);  // the histories were edited by hand
  Learner L;
  const int lane = 0;
  L.on_hits(b, std::span<const int>(&lane, 1));
  // alpha = 0.75 / (1 + 6 / 2) = 0.1875; target 0.2 + 0.25 * 0.8 = 0.4: Q = 0.1 + 0.1875 * 0.3
  EXPECT_NEAR(Q(b, 1, 2), 0.15625, 1e-15);
  EXPECT_EQ(b.q_count[b.pair_at(1 * 4 + 2, 0)], 7);
  // A pair's first update uses alpha itself (the UpdateTen number).
  LearnerBatch c = one_lane(testing::square_problem(0.5), p);
  c.set_q(0, 1, 2, 0.1);
  c.set_q(0, 3, 0, 0.8);
  place_hit(c, 1, 2, 2, {-0.5, 0.0}, 1.0, 3.0, 0.1, 0.5);
  L.on_hits(c, std::span<const int>(&lane, 1));
  EXPECT_NEAR(Q(c, 1, 2), 0.325, 1e-15);
}

TEST(Learner, AlphaDecayOneWithAlphaOneIsTheRunningMean) {
  // alpha_n = 1 / (n + 1) and gamma = 0: Q(s, a) is the plain mean of the rewards it has seen.
  LearnerParams p;
  p.step = BoundaryStep::frozen;
  p.reward = RewardKind::segment_integral;
  p.alpha = 1.0;
  p.alpha_decay = 1.0;
  p.gamma = 0.0;
  LearnerBatch b = one_lane(testing::square_problem(0.5), p);
  Learner L;
  const int lane = 0;
  const double rewards[] = {0.4, 1.0, -0.3, 2.5, 0.7};
  double sum = 0.0;
  int n = 0;
  for (double r : rewards) {
    place_hit(b, 1, 2, 2, {-0.5, 0.0}, 1.0, 3.0, 0.0, r);
    L.on_hits(b, std::span<const int>(&lane, 1));
    sum += r;
    ++n;
    EXPECT_NEAR(Q(b, 1, 2), sum / n, 1e-14) << n;
  }
}

TEST(Learner, AlphaDecayMustBeFiniteAndNonNegative) {
  LearnerParams p;
  p.alpha_decay = -1.0;
  try {
    validate_params(p);
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "alpha_decay");
  }
  p.alpha_decay = std::nan("");
  EXPECT_THROW(validate_params(p), ValidationError);
  p.alpha_decay = 0.0;
  EXPECT_NO_THROW(validate_params(p));
}

TEST(Learner, VarianceWindowUnderVisitedPairsGetSigmaInf) {
  LearnerBatch b = one_lane(testing::square_problem());
  EXPECT_EQ(b.pair_variance(0, 1, 2), 100.0);
  set_history(b, 1, 2, {1.0, 2.0});
  EXPECT_EQ(b.pair_variance(0, 1, 2), 100.0);  // 2 < sigma_n^2 = 3 updates
  set_history(b, 1, 2, {1.0, 2.0, 4.0});
  // population variance of {1, 2, 4}: mean 7/3, ((4/3)^2 + (1/3)^2 + (5/3)^2) / 3 = 14/9
  EXPECT_NEAR(b.pair_variance(0, 1, 2), 14.0 / 9.0, 1e-14);
  // A ring: a fourth value replaces the oldest -> {5, 2, 4}
  set_history(b, 1, 2, {1.0, 2.0, 4.0, 5.0});
  EXPECT_NEAR(b.pair_variance(0, 1, 2), 14.0 / 9.0, 1e-14);
}

TEST(Learner, ExplorationDrawsProportionalToVariance) {
  LearnerBatch b = testing::brockett_batch(1, 4, 32);
  // At boundary 1 (normal +x) the valid controllers are those with u_x < 0.
  const double h = b.offsets[b.at(0, 0)];
  b.x[b.at(0, 0)] = h;
  b.x[b.at(1, 0)] = 0.0;
  std::vector<int> valid;
  for (int a = 0; a < 32; ++a)
    if (b.is_valid(0, 1, a)) valid.push_back(a);
  ASSERT_GE(valid.size(), 8u);
  double total = 0;
  std::map<int, double> expect;
  for (std::size_t j = 0; j < valid.size(); ++j) {
    const double d = 0.01 * static_cast<double>(j + 1);  // values {0, d, 2d}: variance 2d^2/3
    set_history(b, 1, valid[j], {0.0, d, 2 * d});
    expect[valid[j]] = 2 * d * d / 3;
    total += 2 * d * d / 3;
  }
  b.rebuild_caches(0);  // the histories were edited by hand
  Learner L;
  std::map<int, int> count;
  const int n = 40000;
  for (int i = 0; i < n; ++i) {
    const Learner::Decision d = L.decide(b, 0, 1, true);
    ASSERT_TRUE(d.explore);  // V(s) has no history yet: sigma_inf^2
    ASSERT_TRUE(b.is_valid(0, 1, d.xi)) << "drew an invalid controller";
    ++count[d.xi];
  }
  for (auto [a, w] : expect) {
    const double pa = w / total;
    const double sd = std::sqrt(n * pa * (1 - pa));
    EXPECT_NEAR(count[a], n * pa, 5 * sd + 1) << "controller " << a;  // 5 sigma per cell
  }
}

TEST(Learner, ExploitationPicksTheArgmaxOverValidControllersOnly) {
  LearnerBatch b = testing::brockett_batch(1, 4, 32);
  b.x[b.at(0, 0)] = b.offsets[b.at(0, 0)];
  b.x[b.at(1, 0)] = 0.0;
  int invalid = -1, best = -1;
  for (int a = 0; a < 32; ++a) {
    const bool v = b.is_valid(0, 1, a);
    if (!v && invalid < 0) invalid = a;
    if (v) set_history(b, 1, a, {0.5, 0.5, 0.5});
    if (v && best < 0 && a > 3) best = a;
  }
  for (int w = 0; w < 3; ++w) b.v_hist[b.at(1 * 3 + w, 0)] = 2.0;
  b.v_count[b.at(1, 0)] = 3;
  b.set_q(0, 1, invalid, 100.0);
  b.set_q(0, 1, best, 2.0);
  b.rebuild_caches(0);  // the histories were edited by hand
  Learner L;
  const Learner::Decision d = L.decide(b, 0, 1, true);
  EXPECT_FALSE(d.explore);
  EXPECT_EQ(d.xi, best);
  EXPECT_EQ(L.decide(b, 0, 1, false).xi, best);
}

TEST(Learner, LiteralRuleNeedsEveryPairBelowThreshold) {
  LearnerParams p = apply_mode({}, "literal");
  LearnerBatch b = testing::brockett_batch(1, 4, 32, p);
  b.x[b.at(0, 0)] = b.offsets[b.at(0, 0)];
  b.x[b.at(1, 0)] = 0.0;
  std::vector<int> valid;
  for (int a = 0; a < 32; ++a)
    if (b.is_valid(0, 1, a)) valid.push_back(a);
  for (int a : valid) set_history(b, 1, a, {0.3, 0.3, 0.3});
  b.rebuild_caches(0);  // the histories were edited by hand
  Learner L;
  EXPECT_FALSE(L.decide(b, 0, 1, true).explore);
  set_history(b, 1, valid[3], {0.3, 0.3, 0.5});  // one pair moving by 0.2 > sigma_th = 0.025
  b.rebuild_caches(0);  // the histories were edited by hand
  const auto d = L.decide(b, 0, 1, true);
  EXPECT_TRUE(d.explore);
  EXPECT_NEAR(d.sigma2, b.pair_variance(0, 1, valid[3]), 1e-15);
}

TEST(Learner, BoundaryStepMovesAlongTheNormalAndStaysInRange) {
  for (BoundaryStep step : {BoundaryStep::local, BoundaryStep::literal}) {
    LearnerParams p;
    p.step = step;
    LearnerBatch b = one_lane(testing::square_problem(0.5), p);
    // Controller 1 (+x) flew from state 3 to boundary 1 at (0.5, 0.2): dx_E/dt = x1 u2 - x2 u1 = -0.2,
    // d g_1 / dt = u_x = 1, so dR/dp = -0.2 and the boundary must move inward.
    place_hit(b, 3, 0, 0, {0.5, 0.2}, 0.0, 1.0, 0.0, -0.2);
    Learner L;
    const int lane = 0;
    L.on_hits(b, std::span<const int>(&lane, 1));
    const double move = step == BoundaryStep::local ? -0.1 * 0.02 * 0.2 : -0.1 * 0.2;
    // The state sits on boundary 1, so the inward move waits until it has left the face...
    EXPECT_EQ(b.offsets[b.at(0, 0)], 0.5) << to_string(step);
    EXPECT_NEAR(b.pending_step[b.at(0, 0)], move, 1e-15) << to_string(step);
    // ...and is applied at the next hit elsewhere (boundary 3, x = -0.5), along d_1 only.
    place_hit(b, 1, 2, 2, {-0.5, 0.0}, 1.0, 2.0, -0.2, 0.0);
    L.on_hits(b, std::span<const int>(&lane, 1));
    EXPECT_NEAR(b.offsets[b.at(0, 0)], 0.5 + move, 1e-15) << to_string(step);
    EXPECT_EQ(b.pending_step[b.at(0, 0)], 0.0);
    EXPECT_EQ(b.offsets[b.at(1, 0)], 0.5);
    EXPECT_EQ(b.offsets[b.at(3, 0)], 0.5);
  }
  // A pending inward move never passes the state: the state is still at x = 0.49.
  {
    LearnerParams p;
    p.step = BoundaryStep::literal;
    LearnerBatch b = one_lane(testing::square_problem(0.5), p);
    b.pending_step[b.at(0, 0)] = -0.3;
    place_hit(b, 1, 1, 1, {0.49, 0.5}, 0.0, 1.0, 0.0, 0.1);  // hit boundary 2 near boundary 1
    Learner L;
    const int lane = 0;
    L.on_hits(b, std::span<const int>(&lane, 1));
    EXPECT_NEAR(b.offsets[b.at(0, 0)], 0.49, 1e-15);
  }
  // Outward moves apply at once and are clamped at offset_max: at (0.999, -0.9) under +x the
  // rate is +0.9, pushing outward past 1.
  LearnerParams p;
  p.step = BoundaryStep::literal;
  p.c = 1.0;
  LearnerBatch b = one_lane(testing::square_problem(0.999), p);
  place_hit(b, 3, 0, 0, {0.999, -0.9}, 0.0, 1.0, 0.0, 0.9);
  Learner L;
  const int lane = 0;
  L.on_hits(b, std::span<const int>(&lane, 1));
  EXPECT_EQ(b.offsets[b.at(0, 0)], 1.0);
}

TEST(Learner, LocalStepIsBoundedByTheProbe) {
  LearnerParams p;
  p.c = 1.0;
  LearnerBatch b = one_lane(testing::square_problem(0.5), p);
  // A grazing crossing (d g/dt = 0.01, R = 0.504) makes c dR = 0.02 * 50: the step is capped at |dp|.
  b.controllers[b.ctrl_at(0, 0, 0)] = 0.01;
  b.controllers[b.ctrl_at(0, 1, 0)] = 1.0;
  place_hit(b, 3, 0, 0, {0.5, -0.4}, 0.0, 1.0, 0.0, 0.4);
  Learner L;
  const int lane = 0;
  L.on_hits(b, std::span<const int>(&lane, 1));
  EXPECT_NEAR(b.offsets[b.at(0, 0)], 0.52, 1e-15);
}

// settle_hits: once steady, the step size is c * tau / (tau + hits since steady_at).
TEST(Learner, SettledStepSizeShrinksOnceSteady) {
  LearnerParams p;
  p.c = 0.1;
  EXPECT_EQ(settled_step_size(p, 5000, 1000), 0.1);  // settle_hits = 0: always c
  p.settle_hits = 400;
  EXPECT_EQ(settled_step_size(p, 5000, -1), 0.1);            // not steady yet
  EXPECT_NEAR(settled_step_size(p, 1400, 1000), 0.05, 1e-17);  // 400 hits on: half
  EXPECT_NEAR(settled_step_size(p, 2200, 1000), 0.025, 1e-17);
}

// The same outward local step as LocalStepIsBoundedByTheProbe, unclamped, once the lane has been
// steady for settle_hits hits: half as far.
TEST(Learner, BoundaryStepOfASteadyLaneIsSettled) {
  for (long settle : {0L, 300L}) {
    LearnerParams p;
    p.settle_hits = settle;
    LearnerBatch b = one_lane(testing::square_problem(0.5), p);
    b.hits[0] = 1300;
    b.steady_at[0] = 1000;
    // +x at (0.5, -0.4): R = 0.4, d g/dt = 1, so c dR sign(dp) = 0.1 * 0.4 * 0.02.
    place_hit(b, 3, 0, 0, {0.5, -0.4}, 0.0, 1.0, 0.0, 0.4);
    Learner L;
    const int lane = 0;
    L.on_hits(b, std::span<const int>(&lane, 1));
    const double full = 0.1 * 0.4 * 0.02;
    EXPECT_NEAR(b.offsets[b.at(0, 0)], 0.5 + (settle == 0 ? full : full / 2), 1e-15) << settle;
  }
}

// A crafted Zeno trap: near the top-right corner, the greedy table sends the state up-left from
// the right face and down-right from the top face, so segments shrink geometrically towards the
// corner. The corner rule must break it: the run finishes, time keeps advancing.
LearningProblem trap_problem() {
  LearningProblem p = testing::square_problem(1.0);
  p.controllers.inputs.resize(4, 2);
  p.controllers.inputs << -0.2, 0.98, 0.98, -0.2, -0.6, -0.8, 0.8, 0.6;
  p.boundaries.offsets.setConstant(1.0);
  return p;
}

double run_trap(double corner_eps, LaneResult* out) {
  LearnerParams p;
  p.step = BoundaryStep::frozen;
  p.max_hits = 1;  // straight to the greedy evaluation
  p.eval_burn_in_hits = 0;
  p.eval_hits = 400;
  p.corner_eps = corner_eps;
  LearnerBatch b = LearnerBatch({trap_problem()}, {p}, {1});
  // Greedy table: right face (1) -> controller 1 (up-left), top face (2) -> controller 2 (down-right).
  b.set_q(0, 1, 0, 1.0);
  b.set_q(0, 2, 1, 1.0);
  b.set_q(0, 3, 3, 1.0);
  b.set_q(0, 4, 3, 1.0);
  b.set_q(0, 0, 3, 1.0);
  b.x[b.at(0, 0)] = 0.9;  // start close to the corner
  b.x[b.at(1, 0)] = 0.8;
  AnalyticIntegrator integ;
  train(b, integ);
  *out = b.results[0];
  return b.t[0];
}

TEST(Learner, CornerRuleBreaksZenoTraps) {
  LaneResult r;
  const double t_end = run_trap(1e-4, &r);
  EXPECT_FALSE(r.failed()) << r.failure;
  EXPECT_GT(r.sim_time, 10.0);  // 400 hits, none vanishing: the state left the corner
  EXPECT_GT(t_end, 10.0);
  // Without the rule the same table stalls: time converges and a segment degenerates.
  LaneResult bad;
  run_trap(0.0, &bad);
  EXPECT_TRUE(bad.failed() || bad.sim_time < 2.0) << bad.sim_time;
}

}  // namespace hybridlearn

namespace hybridlearn {

// The one limit-cycle check: the smallest period with which the last `window` codes repeat, at
// least twice inside the window, wherever the ring wraps.
TEST(Learner, CyclePeriodFindsTheSmallestRepeatingPeriod) {
  LearnerBatch b = testing::brockett_batch(1, 4, 32);
  const int R = b.shape().cycle_window;
  const int pattern[] = {7, 40, 73, 106};  // period 4 (8 repeats too: the smallest counts)
  const long last = 3L * R + 17;                  // the ring has wrapped several times
  for (long t = last - R + 1; t <= last; ++t) b.cycle_ring[b.at(static_cast<int>(t % R), 0)] = pattern[t % 4];
  EXPECT_EQ(cycle_period(b, 0, last, 200), 4);
  EXPECT_TRUE(cycle_repeats(b, 0, last, 196, 4));
  EXPECT_TRUE(cycle_repeats(b, 0, last, 192, 8));
  EXPECT_FALSE(cycle_repeats(b, 0, last, 196, 3));
  EXPECT_EQ(cycle_period(b, 0, last, 7), 0);  // a period must fit twice in the window
  b.cycle_ring[b.at(static_cast<int>((last - 150) % R), 0)] = 3;  // one decision off the cycle
  EXPECT_EQ(cycle_period(b, 0, last, 200), 0);
  EXPECT_EQ(cycle_period(b, 0, last, 140), 4);  // ... older than a shorter window
  EXPECT_FALSE(cycle_repeats(b, 0, 2, 4, 1));  // codes before hit 0 do not exist
}

}  // namespace hybridlearn

namespace hybridlearn {
namespace {
// max_state_explorations: a state explores at most that often, then only exploits; 0 is the
// paper's rule (here: far more explorations than the cap allows).
TEST(Learner, MaxStateExplorationsCapsEachStatesExplorations) {
  for (long cap : {0L, 3L}) {
    LearnerParams p;
    p.max_hits = 3000;
    p.post_convergence_hits = 0;
    p.max_state_explorations = cap;
    LearnerBatch b = testing::brockett_batch(4, 8, 64, p);
    AnalyticIntegrator integ;
    train(b, integ);
    for (int l = 0; l < b.lanes(); ++l) {
      long total = 0;
      for (int s = 0; s < b.shape().states(); ++s) {
        const long e = b.state_explores[b.at(s, l)];
        if (cap > 0) {
          EXPECT_LE(e, cap) << "lane " << l << " state " << s;
        }
        total += e;
      }
      // Every exploration is counted at its state (the last learning decision too, which the
      // evaluation replaces: at most one more than the hits that followed an exploration).
      const long followed = b.results[static_cast<std::size_t>(l)].explore_hits;
      EXPECT_GE(total, followed) << "lane " << l;
      EXPECT_LE(total, followed + 1) << "lane " << l;
      if (cap > 0) {
        EXPECT_LE(b.results[static_cast<std::size_t>(l)].explore_hits, cap * b.shape().states());
      } else {
        EXPECT_GT(b.results[static_cast<std::size_t>(l)].explore_hits, 3 * b.shape().states());
      }
    }
  }
}
}  // namespace
}  // namespace hybridlearn

namespace hybridlearn {
namespace {

// The corner rule (core/corner_rule.hpp) in the exact box [-1, 1]^2 (faces +x, -x, +y, -y at 0.5)
// with the controllers +x, +y, -x, -y: after a hit of +y at (0.45, 0.5) the state is near +x
// (0.05 away) without touching it. E = {-y}, which flies along +x (d.u = 0): it never brings the
// state nearer, so it is allowed without the counted fallback. Before, the rule asked for
// "inward" at +x, left nothing, and fell back on every such hit (serpent libraries whose
// controllers move one or two joints: a fallback at nearly every decision).
TEST(CornerRule, AControllerAlongANearFaceIsAllowedWithoutAFallback) {
  LearningProblem p = testing::square_problem();
  p.boundaries = BoundarySet::axis_aligned(-Eigen::Vector2d::Ones(), Eigen::Vector2d::Ones(), 0.05);
  p.boundaries.offsets.setConstant(0.5);
  LearnerParams params;
  params.corner_eps = 0.1;
  LearnerBatch b({p}, {params}, {1});
  b.x[b.at(0, 0)] = 0.45;
  b.x[b.at(1, 0)] = 0.5;
  CornerRule rule;
  rule.allow(b, 0, 3);  // boundary state 3: face 2 (+y) was hit
  std::vector<int> allowed;
  for_each_bit(rule.allowed(), 1, b.shape().words(), [&](int a) { allowed.push_back(a); });
  EXPECT_EQ(allowed, std::vector<int>{3});  // -y
  EXPECT_EQ(b.corner_fallbacks[0], 0);
  // Touching +x instead (x = 0.5): along is not enough there and -y is not inward, so the rule
  // falls back (counted) on the rates, which leave -y as the least bad.
  b.x[b.at(0, 0)] = 0.5;
  rule.allow(b, 0, 3);
  allowed.clear();
  for_each_bit(rule.allowed(), 1, b.shape().words(), [&](int a) { allowed.push_back(a); });
  EXPECT_EQ(allowed, std::vector<int>{3});
  EXPECT_EQ(b.corner_fallbacks[0], 1);
}

}  // namespace
}  // namespace hybridlearn
