// Cycle tuning (modes oriented / adaptive): the orientation step follows the measured rate, the
// valid sets and caches equal a from-scratch recomputation, D-bar stays a bounded polytope inside
// the box, the modes converge, and results do not depend on batching or threads.
#include "hybridlearn/core/tuning.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/drivers/trainer.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "test_util.hpp"

namespace hybridlearn {
namespace {

Eigen::Vector2d dir(double deg) {
  const double a = deg * std::numbers::pi / 180.0;
  return {std::cos(a), std::sin(a)};
}

// A counter-clockwise pinwheel in the box: boundaries +x (offset 0.5), +y, -x, -y (offset 1);
// controllers at 100, 190, 280 and `last` degrees; Q says "at boundary i take controller i - 1",
// so the greedy cycle is +x -> +y -> -x -> -y -> +x.
LearnerBatch pinwheel(double last, LearnerParams p) {
  LearningProblem pr = testing::square_problem(1.0);
  pr.boundaries.offsets[0] = 0.5;
  pr.controllers.inputs.row(0) = dir(100);
  pr.controllers.inputs.row(1) = dir(190);
  pr.controllers.inputs.row(2) = dir(280);
  pr.controllers.inputs.row(3) = dir(last);
  LearnerBatch b({pr}, {p}, {7});
  for (int s = 1; s <= 4; ++s) b.set_q(0, s, s - 1, 1.0);
  // The cycle's codes (beta * k + xi), as the convergence check leaves them.
  for (int h = 1; h <= 4; ++h) b.cycle_ring[b.at(h, 0)] = h * 4 + (h - 1);
  b.hits[0] = 4;
  b.converged_at[0] = 0;
  begin_tuning(b, 0, 4);
  return b;
}

LearnerParams orientation_only() {
  LearnerParams p;
  p.learn_orientation = true;
  p.post_convergence_hits = 1500;
  p.eval_hits = 400;
  return p;
}

double normal_angle(const LearnerBatch& b, int i) {
  return std::atan2(b.normals[b.at(i * 2 + 1, 0)], b.normals[b.at(i * 2, 0)]);
}

// The lane's current boundaries and controllers as a problem's parts, for independent checks.
BoundarySet lane_boundaries(const LearnerBatch& b, int lane) {
  const int eta = b.shape().eta;
  BoundarySet s;
  s.normals.resize(eta, 2);
  s.centre = Eigen::Vector2d(b.centre[b.at(0, lane)], b.centre[b.at(1, lane)]);
  s.offsets.resize(eta);
  for (int i = 0; i < eta; ++i) {
    s.normals(i, 0) = b.normals[b.at(2 * i, lane)];
    s.normals(i, 1) = b.normals[b.at(2 * i + 1, lane)];
    s.offsets[i] = b.offsets[b.at(i, lane)];
  }
  s.offset_min = s.offset_max = s.offsets;
  return s;
}
ControllerSet lane_controllers(const LearnerBatch& b, int lane) {
  ControllerSet c;
  c.inputs.resize(b.shape().k, 2);
  for (int a = 0; a < b.shape().k; ++a)
    for (int j = 0; j < 2; ++j) c.inputs(a, j) = b.controllers[b.ctrl_at(a, j, lane)];
  return c;
}

// E(beta), its bitsets, the inward sets and the learner's caches equal a recomputation from the
// lane's current normals and controllers by the set-up code (valid_controller_sets) and
// LearnerBatch::rebuild_caches; D-bar passes the set-up validation at the current offsets.
void expect_consistent(LearnerBatch& b, int lane) {
  const int eta = b.shape().eta, k = b.shape().k, words = b.shape().words();
  const BoundarySet bs = lane_boundaries(b, lane);
  EXPECT_NO_THROW(validate_boundaries(bs, b.system().lower(), b.system().upper())) << "lane " << lane;
  EXPECT_TRUE(dbar_inside_box(b, lane));
  for (int i = 0; i < eta; ++i) EXPECT_NEAR(bs.normals.row(i).norm(), 1.0, 1e-12);
  const ValidSets v = valid_controller_sets(b.system(), bs, lane_controllers(b, lane));
  for (int s = 0; s <= eta; ++s)
    for (int a = 0; a < k; ++a) {
      const bool want = v.valid(s, a);
      ASSERT_EQ(b.is_valid(lane, s, a), want) << "lane " << lane << " s " << s << " a " << a;
      if (s > 0) {
        ASSERT_EQ(((b.inward_bits[b.at((s - 1) * words + a / 64, lane)] >> (a % 64)) & 1u) != 0, want);
      }
    }
  const auto vmax = b.vmax;
  const auto varg = b.varg, under = b.undertried;
  b.rebuild_caches(lane);
  for (int s = 0; s <= eta; ++s) {
    EXPECT_EQ(vmax[b.at(s, lane)], b.vmax[b.at(s, lane)]);
    EXPECT_EQ(varg[b.at(s, lane)], b.varg[b.at(s, lane)]);
    EXPECT_EQ(under[b.at(s, lane)], b.undertried[b.at(s, lane)]);
  }
}

double frozen_rate(double last) {
  LearnerParams p = orientation_only();
  p.post_convergence_hits = 0;  // the budget is spent at the first tuning hit: nothing moves
  LearnerBatch b = pinwheel(last, p);
  AnalyticIntegrator integ;
  train(b, integ);
  return b.results[0].greedy_rate;
}

}  // namespace

// The cycle meets boundary +x (the line x = 0.5, rotated about (0.5, 0)) below the x axis when it
// arrives from -y at 10 degrees, above it when it arrives at 50 degrees. Turning the normal so the
// line moves out where the cycle meets it makes the loop larger and its rate higher: the kept
// rotation is counter-clockwise in the first case, clockwise in the second.
TEST(Tuning, OrientationStepMovesTheNormalTheWayTheMeasuredRateRises) {
  for (double last : {10.0, 50.0}) {
    LearnerBatch b = pinwheel(last, orientation_only());
    AnalyticIntegrator integ;
    train(b, integ);
    const LaneResult& r = b.results[0];
    ASSERT_FALSE(r.failed()) << r.failure;
    EXPECT_GT(r.tune_accepted, 0);
    const double phi = normal_angle(b, 0);
    if (last == 10.0) EXPECT_GT(phi, 0.01) << "vertex below the axis: counter-clockwise";
    else EXPECT_LT(phi, -0.01) << "vertex above the axis: clockwise";
    // The other boundaries sit on the box edges: no rotation keeps D-bar inside the box.
    for (int i = 1; i < 4; ++i) EXPECT_NEAR(normal_angle(b, i), std::numbers::pi / 2 * i - (i == 3 ? 2 * std::numbers::pi : 0), 1e-12);
    // Measured: 0.7707 vs 0.7669 frozen at 10 degrees (the turn stops at 10 degrees, where
    // controller 1 would stop pointing inward); a small gain at 50 degrees.
    EXPECT_GT(r.greedy_rate, frozen_rate(last) + (last == 10.0 ? 1e-3 : 0.0));
    if (last == 10.0) {
      EXPECT_NEAR(phi, 10.0 * std::numbers::pi / 180.0, 1e-3);
    }
    EXPECT_NEAR(r.greedy_rate, r.tune_rate, 1e-9) << "the evaluation flies the cycle the tuning measured";
    expect_consistent(b, 0);
  }
}

TEST(Tuning, DbarCheckRefusesUnboundedAndEmptySets) {
  LearnerBatch b = testing::brockett_batch(1, 4, 8);
  EXPECT_TRUE(dbar_inside_box(b, 0));
  // Normal 2 turned to point like normal 1: nothing closes -x.
  const auto keep = b.normals;
  b.normals[b.at(2 * 2, 0)] = 0.0;
  b.normals[b.at(2 * 2 + 1, 0)] = 1.0;
  EXPECT_FALSE(dbar_inside_box(b, 0));
  b.normals = keep;
  // Outside the box.
  b.offsets[b.at(0, 0)] = 1.2;
  EXPECT_FALSE(dbar_inside_box(b, 0));
  // Empty: +x and -x boundaries cross (x <= -0.5 and x >= 0.6).
  b.offsets[b.at(0, 0)] = -0.5;
  b.offsets[b.at(2, 0)] = -0.6;
  EXPECT_FALSE(dbar_inside_box(b, 0));
}

TEST(Tuning, CachesMatchARecomputationAndDbarStaysInsideTheBox) {
  for (int eta : {4, 8}) {
    LearnerParams p = apply_mode({}, "adaptive");
    p.post_convergence_hits = 3000;
    p.tune_after_hits = 1000;
    LearnerBatch b = testing::brockett_batch(4, eta, 8 * eta, p, 21);
    AnalyticIntegrator integ;
    train(b, integ);
    long kept = 0, turned = 0;
    for (int l = 0; l < 4; ++l) {
      ASSERT_FALSE(b.results[static_cast<std::size_t>(l)].failed()) << b.results[static_cast<std::size_t>(l)].failure;
      kept += b.results[static_cast<std::size_t>(l)].tune_accepted;
      for (int i = 0; i < eta; ++i)
        turned += std::abs(std::atan2(b.normals[b.at(2 * i + 1, l)], b.normals[b.at(2 * i, l)]) -
                           std::atan2(std::sin(2 * std::numbers::pi * i / eta), std::cos(2 * std::numbers::pi * i / eta))) > 1e-9;
      expect_consistent(b, l);
    }
    EXPECT_GT(kept, 0) << "eta " << eta;     // the checks above ran on changed lanes
    EXPECT_GT(turned, 0) << "eta " << eta;
  }
}

// Stated rates (measured on 100 trials in docs/algorithm.md: 100.0 +- 0.2 % and 101.6 +- 3.1 %).
TEST(Tuning, AdaptiveModeConvergesAboveTheStatedRates) {
  for (int eta : {4, 8}) {
    LearnerBatch b = testing::brockett_batch(8, eta, 8 * eta, apply_mode({}, "adaptive"), 31);
    AnalyticIntegrator integ;
    train(b, integ);
    double mean = 0.0;
    for (int l = 0; l < 8; ++l) {
      const LaneResult& r = b.results[static_cast<std::size_t>(l)];
      ASSERT_FALSE(r.failed()) << r.failure;
      EXPECT_TRUE(r.periodic) << "lane " << l;
      EXPECT_GT(r.greedy_rate, eta == 4 ? 0.98 : 0.9) << "lane " << l;
      mean += r.greedy_rate / 8;
    }
    EXPECT_GT(mean, eta == 4 ? 0.99 : 0.98) << "eta " << eta;
  }
}

TEST(Tuning, SameResultsForAnyBatchSizeAndThreadCount) {
  for (const char* mode : {"oriented", "adaptive"}) {
    BrockettSetup setup;
    setup.boundaries = 8;
    setup.controllers = 64;
    LearnerParams p = apply_mode({}, mode);
    p.post_convergence_hits = 3000;
    p.tune_after_hits = 1000;
    LearnerSource src;
    src.count = 10;
    src.seed = [](int i) { return derive_seed(9, static_cast<std::uint64_t>(i)); };
    src.problem = [setup, seed = src.seed](int i) { return make_brockett_problem(setup, seed(i), testing::brockett()); };
    src.params = [p](int) { return p; };
    const IntegratorFactory f = [] { return std::make_unique<AnalyticIntegrator>(); };
    ParallelOptions serial, parallel;
    serial.threads = 1, serial.chunk_lanes = 1;
    parallel.threads = 2, parallel.chunk_lanes = 8;
    const auto a = train_parallel(src, f, serial);
    const auto c = train_parallel(src, f, parallel);
    ASSERT_EQ(a.size(), c.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].periodic_iterations, c[i].periodic_iterations) << mode << " " << i;
      EXPECT_EQ(a[i].learning_hits, c[i].learning_hits) << mode << " " << i;
      EXPECT_EQ(a[i].tune_trials, c[i].tune_trials) << mode << " " << i;
      EXPECT_EQ(a[i].tune_accepted, c[i].tune_accepted) << mode << " " << i;
      EXPECT_EQ(a[i].greedy_rate, c[i].greedy_rate) << mode << " " << i;  // bit-identical
      EXPECT_EQ(a[i].sim_time, c[i].sim_time) << mode << " " << i;
    }
  }
}

TEST(Tuning, ModesAndParametersAreValidated) {
  const LearnerParams o = apply_mode({}, "oriented"), a = apply_mode({}, "adaptive");
  EXPECT_TRUE(o.tune_offsets && o.learn_orientation && !o.learn_controllers);
  EXPECT_TRUE(a.tune_offsets && a.learn_orientation && a.learn_controllers);
  EXPECT_EQ(apply_mode({}, "value").learn_orientation, false);
  LearnerParams bad = a;
  bad.tune_min_step = 0.0;
  EXPECT_THROW(validate_params(bad), ValidationError);
}

}  // namespace hybridlearn
