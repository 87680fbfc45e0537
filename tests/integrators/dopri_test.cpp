// The batched Dormand-Prince backend: exact on Brockett (its segments are polynomial), and on the
// serpent against CVODE at tight tolerance (an independent integrator with root finding).
#include "hybridlearn/integrators/dopri.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/integrators/cvode_integrator.hpp"
#include "hybridlearn/systems/serpent.hpp"
#include "test_util.hpp"

namespace hybridlearn {
namespace {

// Replays a fixed list of controllers, one per segment, and records (t, x) at every segment end.
struct Replay final : HitHandler {
  std::vector<std::vector<double>> controls;
  std::vector<std::vector<double>> ends;  // per hit: t then the ODE state
  std::vector<int> boundary;
  std::size_t seg = 0;
  void begin(LearnerBatch& b) {
    for (std::size_t j = 0; j < controls[seg].size(); ++j) b.u[b.at(static_cast<int>(j), 0)] = controls[seg][j];
    b.seg_t0[0] = b.t[0];
  }
  void on_hits(LearnerBatch& b, std::span<const int>) override {
    std::vector<double> row{b.t[0]};
    for (int r = 0; r < b.shape().n_ode(); ++r) row.push_back(b.x[b.at(r, 0)]);
    ends.push_back(row);
    boundary.push_back(b.hit[0]);
    if (++seg >= controls.size()) {
      b.phase[0] = LanePhase::done;
      return;
    }
    begin(b);
  }
};

Replay replay_serpent(SegmentIntegrator& integ, int links, int segments) {
  auto sys = std::make_shared<const SerpentSystem>(links);
  SerpentSetup setup;
  setup.links = links;
  setup.controllers = 2 * links;
  setup.random_offsets = false;  // boundaries at the bounds +-pi
  LearningProblem p = make_serpent_problem(setup, 1, sys);
  LearnerBatch b({p}, {LearnerParams{}}, {1});
  Replay r;
  Rng rng(77, RngStream::instance);
  // Controls that alternate the sign of every joint, so every segment leaves the face it starts on.
  for (int s = 0; s < segments; ++s) {
    std::vector<double> u(static_cast<std::size_t>(links));
    for (int j = 0; j < links; ++j) u[static_cast<std::size_t>(j)] = (s % 2 ? -1.0 : 1.0) * rng.uniform(0.2, 1.0);
    r.controls.push_back(u);
  }
  r.begin(b);
  integ.run(b, r);
  EXPECT_NE(b.phase[0], LanePhase::failed) << b.results[0].failure;
  return r;
}

}  // namespace

TEST(BatchedDopri, BrockettMatchesTheAnalyticFlow) {
  LearnerParams p;
  p.post_convergence_hits = 500;
  LearnerBatch a = testing::brockett_batch(5, 4, 32, p), d = testing::brockett_batch(5, 4, 32, p);
  AnalyticIntegrator ia;
  BatchedDopriIntegrator id;
  train(a, ia);
  train(d, id);
  for (int l = 0; l < 5; ++l) {
    const auto &ra = a.results[static_cast<std::size_t>(l)], &rd = d.results[static_cast<std::size_t>(l)];
    EXPECT_EQ(ra.periodic_iterations, rd.periodic_iterations);
    EXPECT_EQ(ra.learning_hits, rd.learning_hits);
    EXPECT_NEAR(ra.greedy_rate, rd.greedy_rate, 1e-10);
  }
}

TEST(BatchedDopri, SerpentFifteenAgreesWithCvodeAfter100Segments) {
  // 100 segments of ~10 time units each, every joint swinging over its whole range.
  BatchedDopriIntegrator dopri;  // default settings: rtol 1e-6, atol 1e-9
  CvodeOptions o;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  CvodeIntegrator cvode(o);
  const Replay rd = replay_serpent(dopri, 15, 100), rc = replay_serpent(cvode, 15, 100);
  ASSERT_EQ(rd.ends.size(), 100u);
  ASSERT_EQ(rc.ends.size(), 100u);
  for (std::size_t s = 0; s < 100; ++s) {
    ASSERT_EQ(rd.boundary[s], rc.boundary[s]) << "segment " << s;
    EXPECT_NEAR(rd.ends[s][0], rc.ends[s][0], 1e-8 * std::max(1.0, rc.ends[s][0]));  // hit times
  }
  const double x_d = rd.ends.back()[1 + 15], x_c = rc.ends.back()[1 + 15];
  const double scale = std::max(1.0, std::abs(x_c));
  // Stated tolerance of the default settings: 2e-5 relative after 100 long segments (measured 7e-6).
  EXPECT_NEAR(x_d, x_c, 2e-5 * scale) << "x after 100 segments";
  EXPECT_GT(std::abs(x_c), 1e-3);  // it really moved
  // Tighter tolerance converges on CVODE: the error is the integrator's, not the model's.
  DopriOptions tight;
  tight.rtol = 1e-10;
  tight.atol = 1e-12;
  BatchedDopriIntegrator dt(tight);
  const Replay rt = replay_serpent(dt, 15, 100);
  EXPECT_NEAR(rt.ends.back()[1 + 15], x_c, 1e-7 * scale);
  EXPECT_LT(std::abs(rt.ends.back()[1 + 15] - x_c), 0.1 * std::abs(x_d - x_c));
}

TEST(BatchedDopri, NoLaneWaitsForAnother) {
  // Lanes whose segments are short take many more segments than long ones in the same run.
  LearnerParams p;
  p.post_convergence_hits = 100;
  LearnerBatch b = testing::brockett_batch(16, 4, 32, p);
  BatchedDopriIntegrator d;
  train(b, d);
  long lo = 1L << 60, hi = 0;
  for (const auto& r : b.results) {
    lo = std::min(lo, r.learning_hits);
    hi = std::max(hi, r.learning_hits);
  }
  EXPECT_LT(lo, hi);  // lanes finished after different numbers of segments, each at its own pace
}

}  // namespace hybridlearn
