#include "hybridlearn/kernels/sincos.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <vector>

#include "hybridlearn/base/rng.hpp"

namespace hybridlearn {
namespace {

struct MaxErr {
  double sin = 0.0, cos = 0.0, sin_at = 0.0, cos_at = 0.0;
  void add(double x) {
    double s, c;
    kernels::sincos_lane(x, s, c);
    const double es = std::abs(s - std::sin(x)), ec = std::abs(c - std::cos(x));
    if (es > sin) sin = es, sin_at = x;
    if (ec > cos) cos = ec, cos_at = x;
  }
};

// Our angles are sums of up to 60 joint angles in [-pi, pi] plus pi: |x| <= ~200.
TEST(SinCos, WithinFourE16OfLibmUpTo200) {
  MaxErr e;
  for (double x = -200.0; x <= 200.0; x += 1.0 / 4096.0) e.add(x);  // dense grid, 1.6M points
  Rng r(1, RngStream::instance);
  for (int i = 0; i < 1000000; ++i) e.add(r.uniform(-200.0, 200.0));
  for (int i = 0; i < 100000; ++i) e.add(r.uniform(-1.0, 1.0) * 1e-3);  // near 0
  // Near the quadrant edges, where reduction and the swap of sin/cos happen. The points are
  // stored first: under -ffp-contract=fast (GCC's default, even with -std=c++20) an inline
  // `a * b + c` may be contracted for one use of x and not another, so sincos_lane and std::sin
  // would see x values one ulp apart.
  std::vector<double> edges;
  for (int k = -128; k <= 128; ++k)
    for (int d = -50; d <= 50; ++d) {
      edges.push_back(k * (std::numbers::pi / 2) + d * 1e-12);
      edges.push_back(k * (std::numbers::pi / 4) + d * 1e-9);
    }
  for (double x : edges) e.add(x);
  EXPECT_LT(e.sin, 4e-16) << "at x = " << e.sin_at;
  EXPECT_LT(e.cos, 4e-16) << "at x = " << e.cos_at;
}

TEST(SinCos, WithinE13OfLibmUpTo1e5) {
  MaxErr e;
  Rng r(2, RngStream::instance);
  for (int i = 0; i < 1000000; ++i) e.add(r.uniform(-1e5, 1e5));
  std::vector<double> edges;  // multiples of pi/2 up to 1e5: the reduction's hard cases
  for (int k = 0; k <= 63661; k += 7) edges.push_back(k * (std::numbers::pi / 2));
  for (double x : edges) {
    e.add(x);
    e.add(-x);
    e.add(std::nextafter(x, 0.0));
  }
  EXPECT_LT(e.sin, 1e-13) << "at x = " << e.sin_at;
  EXPECT_LT(e.cos, 1e-13) << "at x = " << e.cos_at;
}

TEST(SinCos, ExactAtZeroAndQuadrantSigns) {
  double s, c;
  kernels::sincos_lane(0.0, s, c);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(c, 1.0);
  kernels::sincos_lane(-0.0, s, c);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(c, 1.0);
  // One point inside each quadrant, negative angles too: the signs come from k mod 4.
  for (int k = -9; k <= 9; ++k) {
    const double x = k * (std::numbers::pi / 2) + 0.3;
    kernels::sincos_lane(x, s, c);
    EXPECT_EQ(std::signbit(s), std::signbit(std::sin(x))) << x;
    EXPECT_EQ(std::signbit(c), std::signbit(std::cos(x))) << x;
  }
}

TEST(SinCos, PythagoreanIdentity) {
  Rng r(3, RngStream::instance);
  for (int i = 0; i < 200000; ++i) {
    const double x = r.uniform(-200.0, 200.0);
    double s, c;
    kernels::sincos_lane(x, s, c);
    EXPECT_NEAR(s * s + c * c, 1.0, 1e-15) << x;
  }
}

TEST(SinCos, NonFiniteGivesNan) {
  for (double x : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                   -std::numeric_limits<double>::infinity()}) {
    double s, c;
    kernels::sincos_lane(x, s, c);
    EXPECT_TRUE(std::isnan(s));
    EXPECT_TRUE(std::isnan(c));
  }
}

// The point of the routine: the vectorised loop gives the same bits for an element whether it is
// computed in the vector body or in the scalar remainder (n = 1 is all remainder), whatever its
// position and the loop length.
TEST(SinCos, LanesBitIdenticalWhateverThePath) {
  Rng r(4, RngStream::instance);
  std::vector<double> x(80), s_all(80), c_all(80), s(80), c(80);
  for (auto& v : x) v = r.uniform(-200.0, 200.0);
  kernels::sincos_lanes(80, x.data(), s_all.data(), c_all.data());
  auto bits = [](double v) { return std::bit_cast<std::uint64_t>(v); };
  for (int i = 0; i < 80; ++i) {
    double s1, c1;
    kernels::sincos_lanes(1, &x[static_cast<std::size_t>(i)], &s1, &c1);
    ASSERT_EQ(bits(s1), bits(s_all[static_cast<std::size_t>(i)])) << i;
    ASSERT_EQ(bits(c1), bits(c_all[static_cast<std::size_t>(i)])) << i;
  }
  for (int n = 1; n <= 67; ++n)
    for (int off : {0, 1, 3}) {
      std::fill(s.begin(), s.end(), -7.0);
      std::fill(c.begin(), c.end(), -7.0);
      kernels::sincos_lanes(n, x.data() + off, s.data() + off, c.data() + off);
      for (int i = off; i < off + n; ++i) {
        ASSERT_EQ(bits(s[static_cast<std::size_t>(i)]), bits(s_all[static_cast<std::size_t>(i)])) << n << " " << i;
        ASSERT_EQ(bits(c[static_cast<std::size_t>(i)]), bits(c_all[static_cast<std::size_t>(i)])) << n << " " << i;
      }
      EXPECT_EQ(s[static_cast<std::size_t>(off + n)], -7.0) << "wrote past n";
      if (off > 0) {
        EXPECT_EQ(s[static_cast<std::size_t>(off - 1)], -7.0) << "wrote before x";
      }
    }
}

// The inline scalar routine (compiled here) agrees with the library's loop to the last bit when
// both are built for the same FMA support (the usual build); to 1 ulp in any case (the library
// may be built with -march=native and this test without it: one rounding of a*b+c or two).
TEST(SinCos, InlineScalarMatchesTheLoop) {
  Rng r(5, RngStream::instance);
  std::vector<double> x(1000), s(1000), c(1000);
  for (auto& v : x) v = r.uniform(-200.0, 200.0);
  kernels::sincos_lanes(1000, x.data(), s.data(), c.data());
  for (std::size_t i = 0; i < x.size(); ++i) {
    double s1, c1;
    kernels::sincos_lane(x[i], s1, c1);
    EXPECT_NEAR(s1, s[i], 2.3e-16) << x[i];
    EXPECT_NEAR(c1, c[i], 2.3e-16) << x[i];
  }
}

}  // namespace
}  // namespace hybridlearn
