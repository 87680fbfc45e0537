#include "hybridlearn/kernels/serpent.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include "hybridlearn/base/rng.hpp"

namespace hybridlearn {
namespace {

using kernels::SerpentDrag;

constexpr SerpentDrag kDrags[] = {SerpentDrag::componentwise, SerpentDrag::isotropic, SerpentDrag::prose,
                                  SerpentDrag::literal};
constexpr double kSentinel = -12345.678;

std::string drag_name(SerpentDrag d) {
  switch (d) {
    case SerpentDrag::componentwise: return "componentwise";
    case SerpentDrag::isotropic: return "isotropic";
    case SerpentDrag::prose: return "prose";
    case SerpentDrag::literal: return "literal";
  }
  return "?";
}

// A batch of serpent lanes in the kernel's SoA layout (rows of `stride` doubles).
struct Lanes {
  int N, lanes, S;
  std::vector<double> x, u, p, dx;
  Lanes(int links, int n, int stride)
      : N(links), lanes(n), S(stride), x(static_cast<std::size_t>((N + 5) * S), 0.0),
        u(static_cast<std::size_t>(N * S), 0.0), p(static_cast<std::size_t>(3 * N * S), 1.0),
        dx(static_cast<std::size_t>((N + 5) * S + kSlack), kSentinel) {}
  static constexpr int kSlack = 8;  // sentinels after the last row, to catch a write past it
  static std::size_t at(int row, int S, int l) { return static_cast<std::size_t>(row) * S + l; }
  double& theta(int i, int l) { return x[at(i, S, l)]; }
  double& X(int l) { return x[at(N, S, l)]; }
  double& Y(int l) { return x[at(N + 1, S, l)]; }
  double& xdot(int l) { return x[at(N + 2, S, l)]; }
  double& ydot(int l) { return x[at(N + 3, S, l)]; }
  double& r(int l) { return x[at(N + 4, S, l)]; }
  double& rate(int i, int l) { return u[at(i, S, l)]; }
  double& len(int i, int l) { return p[at(i, S, l)]; }
  double& mass(int i, int l) { return p[at(N + i, S, l)]; }
  double& coef(int i, int l) { return p[at(2 * N + i, S, l)]; }
  double out(int row, int l) const { return dx[at(row, S, l)]; }
  double xddot(int l) const { return out(N + 2, l); }
  double yddot(int l) const { return out(N + 3, l); }
  void fast(SerpentDrag d) { kernels::serpent_flow(N, d, lanes, S, x.data(), u.data(), p.data(), dx.data()); }
  void reference(SerpentDrag d) {
    kernels::serpent_flow_reference(N, d, lanes, S, x.data(), u.data(), p.data(), dx.data());
  }
  // Copies lane `from` of `o` into lane `to`.
  void copy_lane(const Lanes& o, int from, int to) {
    for (int row = 0; row < N + 5; ++row) x[at(row, S, to)] = o.x[at(row, o.S, from)];
    for (int row = 0; row < N; ++row) u[at(row, S, to)] = o.u[at(row, o.S, from)];
    for (int row = 0; row < 3 * N; ++row) p[at(row, S, to)] = o.p[at(row, o.S, from)];
  }
};

Lanes random_lanes(int N, int lanes, int S, std::uint64_t seed) {
  Lanes b(N, lanes, S);
  Rng r(seed, RngStream::instance);
  for (int l = 0; l < lanes; ++l) {
    for (int i = 0; i < N; ++i) {
      b.theta(i, l) = r.uniform(-std::numbers::pi, std::numbers::pi);
      b.rate(i, l) = r.uniform(-1.0, 1.0);
      b.len(i, l) = r.uniform(0.5, 1.5);
      b.mass(i, l) = r.uniform(0.5, 1.5);
      b.coef(i, l) = r.uniform(0.0, 2.0);
    }
    b.X(l) = r.uniform(-5.0, 5.0);
    b.Y(l) = r.uniform(-5.0, 5.0);
    b.xdot(l) = r.uniform(-1.0, 1.0);
    b.ydot(l) = r.uniform(-1.0, 1.0);
    b.r(l) = r.uniform(-1.0, 1.0);
  }
  return b;
}

// A bound on the size of the drag terms of a lane, sum_i c_i (V_i^2 + phid_i^2) / sum_i m_i with
// V_i >= |pdot_i|: the accelerations are sums of such terms, so compare to it, not to their
// (possibly cancelling) sum.
double accel_scale(Lanes& b, int l) {
  double v = std::abs(b.xdot(l)) + std::abs(b.ydot(l)), phid = 0.0, sum = 0.0, ms = 0.0;
  for (int i = 0; i < b.N; ++i) {
    phid += b.rate(i, l);
    v += b.len(i, l) * std::abs(phid);
    sum += b.coef(i, l) * (v * v + phid * phid);
    ms += b.mass(i, l);
  }
  return sum / ms;
}

// Mass positions by forward kinematics, in long double: the test's own, independent of the kernel.
struct Pos {
  std::vector<long double> x, y;
};
Pos mass_positions(int N, long double hx, long double hy, const std::vector<long double>& theta,
                   const std::vector<long double>& len) {
  Pos p;
  long double jx = hx, jy = hy, phi = std::numbers::pi_v<long double>;
  for (int i = 0; i < N; ++i) {
    phi += theta[static_cast<std::size_t>(i)];
    const long double l = len[static_cast<std::size_t>(i)];
    p.x.push_back(jx + 0.5L * l * std::cos(phi));
    p.y.push_back(jy + 0.5L * l * std::sin(phi));
    jx += l * std::cos(phi);
    jy += l * std::sin(phi);
  }
  return p;
}

const int kLinks[] = {1, 2, 3, 5, 15, 30, 60};
const int kLaneCounts[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 15, 16, 17, 31, 32, 33, 63, 64, 65};

TEST(SerpentKernel, FastMatchesReference) {
  for (int N : kLinks)
    for (int lanes : kLaneCounts)
      for (SerpentDrag d : kDrags) {
        SCOPED_TRACE("N " + std::to_string(N) + ", lanes " + std::to_string(lanes) + ", " + drag_name(d));
        const int S = lanes + 5;  // not a multiple of 8: rows start unaligned, and the padding is checked
        Lanes ref = random_lanes(N, lanes, S, static_cast<std::uint64_t>(1000 * N + lanes));
        Lanes fast = ref;
        ref.reference(d);
        fast.fast(d);
        for (int l = 0; l < lanes; ++l) {
          // theta_dot = u, the head velocity and the reward rate are copies: exact.
          for (int row : {0, N - 1, N, N + 1, N + 4}) ASSERT_EQ(fast.out(row, l), ref.out(row, l)) << "row " << row;
          for (int i = 0; i < N; ++i) ASSERT_EQ(fast.out(i, l), fast.rate(i, l));
          ASSERT_EQ(fast.out(N + 4, l), fast.xdot(l));
          const double tol = 1e-13 * accel_scale(ref, l);
          ASSERT_NEAR(fast.xddot(l), ref.xddot(l), tol) << "lane " << l;
          ASSERT_NEAR(fast.yddot(l), ref.yddot(l), tol) << "lane " << l;
        }
        for (int row = 0; row < N + 5; ++row)
          for (int l = lanes; l < S; ++l) ASSERT_EQ(fast.out(row, l), kSentinel) << "wrote past lanes, row " << row;
        for (std::size_t i = fast.dx.size() - Lanes::kSlack; i < fast.dx.size(); ++i)
          ASSERT_EQ(fast.dx[i], kSentinel) << "wrote past the last row";
      }
}

// A lane's result does not depend on where it sits in the batch or how large the batch is.
TEST(SerpentKernel, LaneResultIndependentOfPosition) {
  for (int N : kLinks)
    for (SerpentDrag d : kDrags) {
      SCOPED_TRACE("N " + std::to_string(N) + ", " + drag_name(d));
      Lanes big = random_lanes(N, 64, 64, static_cast<std::uint64_t>(77 + N));
      big.fast(d);
      Lanes one(N, 1, 1);
      one.copy_lane(big, 37, 0);
      one.fast(d);
      Lanes five = random_lanes(N, 5, 8, 5);  // lane 37 as lane 2 of a partial block
      five.copy_lane(big, 37, 2);
      five.fast(d);
      for (int row = 0; row < N + 5; ++row) {
        const auto want = std::bit_cast<std::uint64_t>(big.out(row, 37));
        ASSERT_EQ(std::bit_cast<std::uint64_t>(one.out(row, 0)), want) << "row " << row;
        ASSERT_EQ(std::bit_cast<std::uint64_t>(five.out(row, 2)), want) << "row " << row;
      }
    }
}

// (a) One link, joint still, head moving along +x at v: pdot = (v, 0), so xddot = -c v^2 / m.
TEST(SerpentKernel, OneLinkCoastingDecelerates) {
  for (double theta : {0.0, 0.7, -2.5}) {
    Lanes b(1, 1, 1);
    const double v = 1.75, c = 0.6, m = 1.3;
    b.theta(0, 0) = theta;
    b.xdot(0) = v;
    b.mass(0, 0) = m;
    b.coef(0, 0) = c;
    b.len(0, 0) = 0.9;
    b.fast(SerpentDrag::componentwise);
    EXPECT_EQ(b.xddot(0), -(c * (v * v)) / m);
    EXPECT_EQ(b.yddot(0), 0.0);
    b.reference(SerpentDrag::componentwise);
    EXPECT_EQ(b.xddot(0), -(c * (v * v)) / m);
    b.fast(SerpentDrag::isotropic);  // |pdot| = v: the same force
    EXPECT_DOUBLE_EQ(b.xddot(0), -c * v * v / m);
    b.fast(SerpentDrag::literal);
    EXPECT_DOUBLE_EQ(b.xddot(0), -c * v * v / m);
  }
}

// (b) Joints still and head at rest: nothing moves, no force.
TEST(SerpentKernel, AtRestNoForce) {
  for (int N : kLinks) {
    Lanes b = random_lanes(N, 11, 11, 3);
    for (int l = 0; l < 11; ++l) {
      for (int i = 0; i < N; ++i) b.rate(i, l) = 0.0;
      b.xdot(l) = b.ydot(l) = 0.0;
    }
    for (SerpentDrag d : kDrags) {
      b.fast(d);
      for (int l = 0; l < 11; ++l) {
        EXPECT_EQ(b.xddot(l), 0.0) << N << " " << drag_name(d);
        EXPECT_EQ(b.yddot(l), 0.0) << N << " " << drag_name(d);
      }
    }
  }
}

// (c) Eq. (13) as printed pushes only towards -x (and -y): it cannot swim.
TEST(SerpentKernel, LiteralReadingNeverAccelerates) {
  for (int N : kLinks) {
    Lanes b = random_lanes(N, 40, 40, 4);
    b.fast(SerpentDrag::literal);
    for (int l = 0; l < 40; ++l) {
      EXPECT_LE(b.xddot(l), 0.0);
      EXPECT_LE(b.yddot(l), 0.0);
    }
  }
}

// (d) Mirroring the body in the x axis (theta, u, ydot -> -theta, -u, -ydot) mirrors every mass
// velocity (p_y -> -p_y): yddot flips and xddot stays, except for the literal reading (below).
TEST(SerpentKernel, MirrorSymmetry) {
  for (int N : kLinks) {
    Lanes a = random_lanes(N, 20, 24, 5);
    Lanes m = a;
    for (int l = 0; l < 20; ++l) {
      for (int i = 0; i < N; ++i) {
        m.theta(i, l) = -a.theta(i, l);
        m.rate(i, l) = -a.rate(i, l);
      }
      m.ydot(l) = -a.ydot(l);
    }
    for (SerpentDrag d : kDrags) {
      a.fast(d);
      m.fast(d);
      for (int l = 0; l < 20; ++l) {
        const double tol = 1e-13 * accel_scale(a, l);
        if (d == SerpentDrag::literal) {
          // -c (p_x^2, p_y^2) is even in p_y: its yddot does not flip.
          EXPECT_NEAR(m.xddot(l), a.xddot(l), tol);
          EXPECT_NEAR(m.yddot(l), a.yddot(l), tol);
        } else {
          EXPECT_NEAR(m.xddot(l), a.xddot(l), tol) << N << " " << drag_name(d);
          EXPECT_NEAR(m.yddot(l), -a.yddot(l), tol) << N << " " << drag_name(d);
        }
        EXPECT_EQ(m.out(N + 1, l), -a.out(N + 1, l));
      }
    }
  }
}

// (e) The kernel's mass velocities against numerically differentiated mass positions: the state
// moves with theta(t) = theta + u t and the head at constant (xdot, ydot); central difference,
// h = 1e-6, in long double; the componentwise drag of those velocities gives the accelerations.
TEST(SerpentKernel, MassVelocitiesMatchFiniteDifferences) {
  for (int N : {1, 2, 3, 5, 15}) {
    Lanes b = random_lanes(N, 9, 9, 6);
    b.fast(SerpentDrag::componentwise);
    Lanes ref = b;
    ref.reference(SerpentDrag::componentwise);
    for (int l = 0; l < 9; ++l) {
      const long double h = 1e-6L;
      auto at_time = [&](long double t) {
        std::vector<long double> th, len;
        for (int i = 0; i < N; ++i) {
          th.push_back(static_cast<long double>(b.theta(i, l)) + t * b.rate(i, l));
          len.push_back(b.len(i, l));
        }
        return mass_positions(N, b.X(l) + t * b.xdot(l), b.Y(l) + t * b.ydot(l), th, len);
      };
      const Pos plus = at_time(h), minus = at_time(-h);
      long double fx = 0, fy = 0, ms = 0;
      for (int i = 0; i < N; ++i) {
        const auto ui = static_cast<std::size_t>(i);
        const long double vx = (plus.x[ui] - minus.x[ui]) / (2 * h), vy = (plus.y[ui] - minus.y[ui]) / (2 * h);
        fx -= b.coef(i, l) * vx * std::abs(vx);
        fy -= b.coef(i, l) * vy * std::abs(vy);
        ms += b.mass(i, l);
      }
      EXPECT_NEAR(b.xddot(l), static_cast<double>(fx / ms), 1e-6) << "N " << N << " lane " << l;
      EXPECT_NEAR(b.yddot(l), static_cast<double>(fy / ms), 1e-6) << "N " << N << " lane " << l;
      EXPECT_NEAR(ref.xddot(l), static_cast<double>(fx / ms), 1e-6) << "N " << N << " lane " << l;
      EXPECT_NEAR(ref.yddot(l), static_cast<double>(fy / ms), 1e-6) << "N " << N << " lane " << l;
    }
  }
}

// Closed forms with the body straight behind the head (phi = pi) and the head at rest: rotating
// every link at w moves mass i at (sum_{j<i} l_j + l_i/2) w along -y.
TEST(SerpentKernel, StraightBodyRotatingClosedForms) {
  const double w = 0.8, l1 = 1.2, l2 = 0.7, m1 = 1.0, m2 = 2.0, c1 = 0.5, c2 = 1.5;
  Lanes b(2, 1, 1);
  b.rate(0, 0) = w;  // theta_dot = (w, 0): both links turn at phi_dot = w
  b.len(0, 0) = l1;
  b.len(1, 0) = l2;
  b.mass(0, 0) = m1;
  b.mass(1, 0) = m2;
  b.coef(0, 0) = c1;
  b.coef(1, 0) = c2;
  const double v1 = 0.5 * l1 * w, v2 = (l1 + 0.5 * l2) * w;  // speeds of the masses, along -y
  b.fast(SerpentDrag::componentwise);
  EXPECT_NEAR(b.xddot(0), 0.0, 1e-15);
  EXPECT_NEAR(b.yddot(0), (c1 * v1 * v1 + c2 * v2 * v2) / (m1 + m2), 1e-14);
  b.fast(SerpentDrag::isotropic);
  EXPECT_NEAR(b.yddot(0), (c1 * v1 * v1 + c2 * v2 * v2) / (m1 + m2), 1e-14);
  // The prose: |f_i| = c_i phi_dot_i^2 with phi_dot_2 = w, the absolute rate (theta_dot_2 = 0).
  b.fast(SerpentDrag::prose);
  EXPECT_NEAR(b.yddot(0), (c1 + c2) * w * w / (m1 + m2), 1e-11);
  EXPECT_NEAR(b.xddot(0), 0.0, 1e-15);
  b.fast(SerpentDrag::literal);
  EXPECT_NEAR(b.yddot(0), -(c1 * v1 * v1 + c2 * v2 * v2) / (m1 + m2), 1e-14);
}

}  // namespace
}  // namespace hybridlearn
