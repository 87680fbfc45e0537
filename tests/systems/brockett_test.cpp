#include "hybridlearn/systems/brockett.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/integrators/cvode_session.hpp"
#include "test_util.hpp"

namespace hybridlearn {

TEST(Brockett, ControllersAreUnitSpeedWithKOver8PerSector) {
  BrockettSetup s;
  s.controllers = 64;
  const LearningProblem p = make_brockett_problem(s, 3, testing::brockett());
  std::vector<int> per_sector(8, 0);
  for (int a = 0; a < 64; ++a) {
    EXPECT_NEAR(p.controllers.inputs.row(a).norm(), 1.0, 1e-15);
    double ang = std::atan2(p.controllers.inputs(a, 1), p.controllers.inputs(a, 0));
    if (ang < 0) ang += 2 * std::numbers::pi;
    ++per_sector[static_cast<int>(ang / (std::numbers::pi / 4))];
  }
  for (int c : per_sector) EXPECT_EQ(c, 8);
}

TEST(Brockett, OffsetsStartInsideTheirRange) {
  for (int eta : {4, 8}) {
    BrockettSetup s;
    s.boundaries = eta;
    s.controllers = 8 * eta;
    for (std::uint64_t seed = 0; seed < 20; ++seed) {
      const LearningProblem p = make_brockett_problem(s, seed, testing::brockett());
      EXPECT_NO_THROW(validate_problem(p));
      for (int i = 0; i < eta; ++i) {
        EXPECT_GE(p.boundaries.offsets[i], 0.05);
        EXPECT_LE(p.boundaries.offsets[i], 1.0);
      }
    }
  }
}

TEST(Brockett, BadSetupNamesTheOption) {
  BrockettSetup s;
  s.controllers = 30;
  try {
    make_brockett_problem(s, 1, testing::brockett());
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "controllers");
  }
  s = BrockettSetup{};
  s.boundaries = 2;
  try {
    make_brockett_problem(s, 1, testing::brockett());
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "boundaries");
  }
}

TEST(Brockett, MaxOffsetKeepsThePolygonInTheBox) {
  EXPECT_NEAR(brockett_max_offset(4), 1.0, 1e-11);
  EXPECT_NEAR(brockett_max_offset(8), 1.0, 1e-11);
  EXPECT_NEAR(brockett_max_offset(3), 0.5, 1e-11);  // triangle: the vertex at angle pi reaches x = -2h
  for (int eta : {3, 5, 6, 7, 12}) {
    const double h = brockett_max_offset(eta);
    BoundarySet b = BoundarySet::regular_polygon(eta, Eigen::Vector2d::Zero(), 0.05, h);
    EXPECT_NO_THROW(validate_boundaries(b, Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, 1))) << eta;
    b.offset_max.setConstant(h * 1.01);
    EXPECT_THROW(validate_boundaries(b, Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, 1)), ValidationError) << eta;
  }
}

// The sinusoidal optimum (12) with lambda = 1 on the unit circle: x_I = (cos t, sin t), and
// x_E grows at exactly 1. Integrated by CVODE (an independent path) over one period.
TEST(Brockett, SinusoidRateIsOne) {
  struct Ctx {} ctx;
  auto rhs = [](double t, const double* y, double* dy, void*) -> int {
    const double u1 = -std::sin(t), u2 = std::cos(t);  // (12) with u(0) = (0, 1)
    dy[0] = u1;
    dy[1] = u2;
    dy[2] = y[0] * u2 - y[1] * u1;
    return 0;
  };
  CvodeOptions o;
  o.rtol = 1e-11;
  o.atol = 1e-13;
  CvodeSession s(3, 0, rhs, nullptr, &ctx, o);
  const double y0[3] = {1, 0, 0};
  s.reinit(0, y0);
  double y[3];
  s.advance(2 * std::numbers::pi, y);
  EXPECT_NEAR(y[2] / (2 * std::numbers::pi), kBrockettSinusoidRate, 1e-8);
  EXPECT_NEAR(y[0], 1.0, 1e-8);
}

// 2A/L of the square [-1,1]^2 with corners rounded at radius r is maximal at r = 2/(2+sqrt(pi))
// and equals 4/(2+sqrt(pi)) there: the bound the CLI reports against.
TEST(Brockett, UpperBoundIsTheCheegerRate) {
  auto rate = [](double r) {
    const double A = 4 - (4 - std::numbers::pi) * r * r, L = 8 - (8 - 2 * std::numbers::pi) * r;
    return 2 * A / L;
  };
  const double r_star = 2 / (2 + std::sqrt(std::numbers::pi));
  EXPECT_NEAR(rate(r_star), brockett_upper_bound(), 1e-14);
  EXPECT_NEAR(brockett_upper_bound(), 1.0603, 1e-4);
  for (double r = 0.0; r <= 1.0; r += 0.01) EXPECT_LE(rate(r), brockett_upper_bound() + 1e-15);
  EXPECT_NEAR(rate(1.0), 1.0, 1e-15);  // the inscribed circle: the sinusoid
}

// The property the paper claims: the default mode converges and its greedy policy is good.
// A single seed's controllers can cap what any 4-cycle reaches below 0.8 (the best stable cycle
// averages ~0.86 over seeds), so the per-seed check is on a fixed seed and the rest on the mean.
TEST(Brockett, DefaultModeLearnsAGoodPolicy) {
  LearnerBatch one({make_brockett_problem(BrockettSetup{}, 1, testing::brockett())}, {LearnerParams{}}, {1});
  AnalyticIntegrator integ;
  train(one, integ);
  EXPECT_TRUE(one.results[0].periodic);
  EXPECT_GT(one.results[0].greedy_rate, 0.8);

  LearnerBatch b = testing::brockett_batch(8, 4, 32);
  train(b, integ);
  double mean = 0;
  for (const LaneResult& r : b.results) {
    EXPECT_FALSE(r.failed()) << r.failure;
    EXPECT_TRUE(r.periodic) << "seed " << r.seed;
    EXPECT_GT(r.greedy_rate, 0.6) << "seed " << r.seed;
    EXPECT_LE(r.greedy_rate, brockett_upper_bound());
    mean += r.greedy_rate / 8;
  }
  EXPECT_GT(mean, 0.8);
}

TEST(Brockett, EightBoundariesDoBetterThanFour) {
  LearnerBatch b4 = testing::brockett_batch(10, 4, 32), b8 = testing::brockett_batch(10, 8, 64);
  AnalyticIntegrator integ;
  train(b4, integ);
  train(b8, integ);
  double m4 = 0, m8 = 0;
  for (int i = 0; i < 10; ++i) {
    m4 += b4.results[static_cast<std::size_t>(i)].greedy_rate / 10;
    m8 += b8.results[static_cast<std::size_t>(i)].greedy_rate / 10;
  }
  EXPECT_GT(m8, m4);
  EXPECT_GT(m8, 0.9);
}

}  // namespace hybridlearn
