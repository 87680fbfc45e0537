#include "hybridlearn/kernels/brockett.hpp"

#include <gtest/gtest.h>

#include "hybridlearn/base/aligned.hpp"
#include "hybridlearn/base/rng.hpp"

namespace hybridlearn {

// Lane counts around the SIMD widths (2, 4, 8 doubles) and their multiples.
class BrockettKernel : public ::testing::TestWithParam<int> {};

TEST_P(BrockettKernel, FlowMatchesTheScalarFormula) {
  const int lanes = GetParam(), S = padded_lanes(lanes);
  Rng r(static_cast<std::uint64_t>(lanes), RngStream::instance);
  AlignedVector<double> x(4 * static_cast<std::size_t>(S), 0.0), u(2 * static_cast<std::size_t>(S), 0.0),
      dx(4 * static_cast<std::size_t>(S), -7.0);
  for (auto& v : x) v = r.uniform(-1, 1);
  for (auto& v : u) v = r.uniform(-1, 1);
  kernels::brockett_flow(lanes, S, x.data(), u.data(), dx.data());
  for (int l = 0; l < lanes; ++l) {
    const double e = x[static_cast<std::size_t>(l)] * u[static_cast<std::size_t>(S + l)] -
                     x[static_cast<std::size_t>(S + l)] * u[static_cast<std::size_t>(l)];
    EXPECT_EQ(dx[static_cast<std::size_t>(l)], u[static_cast<std::size_t>(l)]);
    EXPECT_EQ(dx[static_cast<std::size_t>(S + l)], u[static_cast<std::size_t>(S + l)]);
    EXPECT_NEAR(dx[static_cast<std::size_t>(2 * S + l)], e, 1e-15);
    EXPECT_NEAR(dx[static_cast<std::size_t>(3 * S + l)], e, 1e-15);
  }
  for (int l = lanes; l < S; ++l) EXPECT_EQ(dx[static_cast<std::size_t>(l)], -7.0) << "wrote past the lane count";
}

TEST_P(BrockettKernel, ClosedFormMatchesFlowIntegratedByHand) {
  const int lanes = GetParam(), S = padded_lanes(lanes);
  Rng r(100 + static_cast<std::uint64_t>(lanes), RngStream::instance);
  AlignedVector<double> x(4 * static_cast<std::size_t>(S)), u(2 * static_cast<std::size_t>(S)),
      tau(static_cast<std::size_t>(S)), x1(4 * static_cast<std::size_t>(S));
  for (auto& v : x) v = r.uniform(-1, 1);
  for (auto& v : u) v = r.uniform(-1, 1);
  for (auto& v : tau) v = r.uniform(0, 2);
  kernels::brockett_closed_form(lanes, S, x.data(), u.data(), tau.data(), x1.data());
  for (int l = 0; l < lanes; ++l) {
    // 1000 explicit midpoint steps are exact for this polynomial flow up to rounding.
    double a = x[static_cast<std::size_t>(l)], b = x[static_cast<std::size_t>(S + l)], e = x[static_cast<std::size_t>(2 * S + l)];
    const double u1 = u[static_cast<std::size_t>(l)], u2 = u[static_cast<std::size_t>(S + l)];
    const double h = tau[static_cast<std::size_t>(l)] / 1000;
    for (int s = 0; s < 1000; ++s) {
      const double am = a + 0.5 * h * u1, bm = b + 0.5 * h * u2;
      e += h * (am * u2 - bm * u1);
      a += h * u1;
      b += h * u2;
    }
    EXPECT_NEAR(x1[static_cast<std::size_t>(l)], a, 1e-12);
    EXPECT_NEAR(x1[static_cast<std::size_t>(S + l)], b, 1e-12);
    EXPECT_NEAR(x1[static_cast<std::size_t>(2 * S + l)], e, 1e-12);
  }
}

INSTANTIATE_TEST_SUITE_P(LaneCounts, BrockettKernel, ::testing::Values(1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, 31, 32, 33, 63, 64, 65));

}  // namespace hybridlearn
