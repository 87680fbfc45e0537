#include "hybridlearn/core/polytope.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

namespace {

using hybridlearn::chebyshev_centre;
using hybridlearn::LpStatus;
using hybridlearn::maximize_linear;

// Own uniform mapping so results do not depend on the standard library's
// distribution implementation.
double uniform(std::mt19937_64& rng, double lo, double hi) {
  const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;  // [0, 1)
  return lo + (hi - lo) * u;
}

Eigen::MatrixXd unit_square_A() {
  Eigen::MatrixXd A(4, 2);
  A << 1, 0, -1, 0, 0, 1, 0, -1;
  return A;
}

// Rows appended: |x_j| <= h for every coordinate.
void append_box(Eigen::MatrixXd& A, Eigen::VectorXd& b, double h) {
  const Eigen::Index m = A.rows();
  const Eigen::Index n = A.cols();
  A.conservativeResize(m + 2 * n, n);
  b.conservativeResize(m + 2 * n);
  A.bottomRows(2 * n).setZero();
  for (Eigen::Index j = 0; j < n; ++j) {
    A(m + 2 * j, j) = 1.0;
    A(m + 2 * j + 1, j) = -1.0;
    b(m + 2 * j) = h;
    b(m + 2 * j + 1) = h;
  }
}

double max_violation(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& x) {
  return (A * x - b).maxCoeff();
}

// Brute force: every n-subset of rows solved as equalities; keep feasible
// vertices. Returns false if no feasible vertex exists.
bool brute_force_max(const Eigen::VectorXd& c, const Eigen::MatrixXd& A, const Eigen::VectorXd& b, double& best) {
  const int m = static_cast<int>(A.rows());
  const int n = static_cast<int>(A.cols());
  std::vector<int> idx(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) idx[static_cast<std::size_t>(i)] = i;
  bool found = false;
  best = -std::numeric_limits<double>::infinity();
  while (true) {
    Eigen::MatrixXd S(n, n);
    Eigen::VectorXd s(n);
    for (int i = 0; i < n; ++i) {
      S.row(i) = A.row(idx[static_cast<std::size_t>(i)]);
      s(i) = b(idx[static_cast<std::size_t>(i)]);
    }
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(S);
    if (lu.rank() == n) {
      const Eigen::VectorXd v = lu.solve(s);
      if (max_violation(A, b, v) <= 1e-9) {
        found = true;
        best = std::max(best, c.dot(v));
      }
    }
    // Next combination in lexicographic order.
    int i = n - 1;
    while (i >= 0 && idx[static_cast<std::size_t>(i)] == m - n + i) --i;
    if (i < 0) break;
    ++idx[static_cast<std::size_t>(i)];
    for (int j = i + 1; j < n; ++j) idx[static_cast<std::size_t>(j)] = idx[static_cast<std::size_t>(j - 1)] + 1;
  }
  return found;
}

// Random half-spaces a.x <= b with b >= 0 (so the origin is inside; some b = 0
// put the origin on the boundary, i.e. degenerate), plus a bounding box.
void random_polytope(std::mt19937_64& rng, int n, int m, Eigen::MatrixXd& A, Eigen::VectorXd& b) {
  A.resize(m, n);
  b.resize(m);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) A(i, j) = uniform(rng, -1.0, 1.0);
    b(i) = uniform(rng, 0.0, 1.0) < 0.2 ? 0.0 : uniform(rng, 0.1, 2.0);
  }
  append_box(A, b, 5.0);
}

TEST(MaximizeLinear, UnitSquare) {
  const Eigen::MatrixXd A = unit_square_A();
  const Eigen::Vector4d b(1, 1, 1, 1);
  const auto res = maximize_linear(Eigen::Vector2d(1, 1), A, b);
  ASSERT_EQ(res.status, LpStatus::optimal);
  EXPECT_NEAR(res.value, 2.0, 1e-12);
  ASSERT_EQ(res.x.size(), 2);
  EXPECT_NEAR(res.x(0), 1.0, 1e-12);
  EXPECT_NEAR(res.x(1), 1.0, 1e-12);

  const auto low = maximize_linear(Eigen::Vector2d(-1, -2), A, b);
  ASSERT_EQ(low.status, LpStatus::optimal);
  EXPECT_NEAR(low.value, 3.0, 1e-12);
  EXPECT_NEAR(low.x(0), -1.0, 1e-12);
  EXPECT_NEAR(low.x(1), -1.0, 1e-12);
}

TEST(MaximizeLinear, Unbounded) {
  Eigen::MatrixXd A(1, 2);
  A << 1, 0;  // half-plane x <= 1
  const Eigen::VectorXd b = Eigen::VectorXd::Constant(1, 1.0);
  EXPECT_EQ(maximize_linear(Eigen::Vector2d(0, 1), A, b).status, LpStatus::unbounded);
  EXPECT_EQ(maximize_linear(Eigen::Vector2d(-1, 0), A, b).status, LpStatus::unbounded);
  const auto bounded = maximize_linear(Eigen::Vector2d(2, 0), A, b);
  ASSERT_EQ(bounded.status, LpStatus::optimal);
  EXPECT_NEAR(bounded.value, 2.0, 1e-12);
  // Zero objective over an unbounded set is still optimal (value 0).
  const auto zero = maximize_linear(Eigen::Vector2d(0, 0), A, b);
  ASSERT_EQ(zero.status, LpStatus::optimal);
  EXPECT_NEAR(zero.value, 0.0, 1e-12);
  EXPECT_LE(max_violation(A, b, zero.x), 1e-12);
}

TEST(MaximizeLinear, NoConstraints) {
  const Eigen::MatrixXd A(0, 3);
  const Eigen::VectorXd b(0);
  EXPECT_EQ(maximize_linear(Eigen::Vector3d(0, 1, 0), A, b).status, LpStatus::unbounded);
  const auto res = maximize_linear(Eigen::Vector3d::Zero(), A, b);
  ASSERT_EQ(res.status, LpStatus::optimal);
  EXPECT_EQ(res.x.size(), 3);
}

TEST(MaximizeLinear, Infeasible) {
  Eigen::MatrixXd A(2, 1);
  A << 1, -1;  // x <= -1 and x >= 1
  const Eigen::Vector2d b(-1, -1);
  EXPECT_EQ(maximize_linear(Eigen::VectorXd::Constant(1, 1.0), A, b).status, LpStatus::infeasible);
  EXPECT_EQ(maximize_linear(Eigen::VectorXd::Constant(1, 0.0), A, b).status, LpStatus::infeasible);
}

TEST(MaximizeLinear, ZeroRows) {
  Eigen::MatrixXd A(5, 2);
  A << 1, 0, -1, 0, 0, 1, 0, -1, 0, 0;
  Eigen::VectorXd b(5);
  b << 1, 1, 1, 1, 0.5;  // 0 <= 0.5: vacuous
  auto res = maximize_linear(Eigen::Vector2d(1, 0), A, b);
  ASSERT_EQ(res.status, LpStatus::optimal);
  EXPECT_NEAR(res.value, 1.0, 1e-12);
  b(4) = -0.5;  // 0 <= -0.5: empty
  EXPECT_EQ(maximize_linear(Eigen::Vector2d(1, 0), A, b).status, LpStatus::infeasible);
}

TEST(MaximizeLinear, FlatSetWithZeroRhs) {
  // x <= 0 and -x <= 0 (b = 0 rows) pin x = 0; |y| <= 1.
  const Eigen::MatrixXd A = unit_square_A();
  const Eigen::Vector4d b(0, 0, 1, 1);
  const auto res = maximize_linear(Eigen::Vector2d(1, 1), A, b);
  ASSERT_EQ(res.status, LpStatus::optimal);
  EXPECT_NEAR(res.value, 1.0, 1e-12);
  EXPECT_NEAR(res.x(0), 0.0, 1e-12);
  EXPECT_NEAR(res.x(1), 1.0, 1e-12);
  // The same set written with b < 0 on shifted coordinates: 2 <= x <= 2.
  const Eigen::Vector4d b2(2, -2, 1, 1);
  const auto res2 = maximize_linear(Eigen::Vector2d(1, 1), A, b2);
  ASSERT_EQ(res2.status, LpStatus::optimal);
  EXPECT_NEAR(res2.value, 3.0, 1e-12);
  EXPECT_NEAR(res2.x(0), 2.0, 1e-12);
}

TEST(MaximizeLinear, DegenerateRedundantRows) {
  // Unit square plus many redundant rows through the vertex (1, 1).
  Eigen::MatrixXd A(16, 2);
  Eigen::VectorXd b(16);
  A.topRows(4) = unit_square_A();
  b.head(4).setOnes();
  for (int k = 0; k < 4; ++k) {
    A.row(4 + 3 * k) << 1, 1;  // x + y <= 2
    b(4 + 3 * k) = 2;
    A.row(5 + 3 * k) << 1, 0;  // x <= 1
    b(5 + 3 * k) = 1;
    A.row(6 + 3 * k) << 2, 1;  // 2x + y <= 3
    b(6 + 3 * k) = 3;
  }
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(1, 1), Eigen::Vector2d(1, 0.5), Eigen::Vector2d(0.3, 1)}) {
    const auto res = maximize_linear(c, A, b);
    ASSERT_EQ(res.status, LpStatus::optimal);
    EXPECT_NEAR(res.value, c.sum(), 1e-12);
    EXPECT_LE(max_violation(A, b, res.x), 1e-12);
  }
  // Same rows but shifted so the origin is outside: exercises phase 1 on a
  // degenerate vertex. Set becomes {x - s : ...} with s = (3, 3).
  const Eigen::Vector2d s(3, 3);
  const Eigen::VectorXd bs = b - A * s;
  const auto res = maximize_linear(Eigen::Vector2d(1, 1), A, bs);
  ASSERT_EQ(res.status, LpStatus::optimal);
  EXPECT_NEAR(res.value, 2.0 - 6.0, 1e-12);
  EXPECT_NEAR(res.x(0), -2.0, 1e-12);
  EXPECT_NEAR(res.x(1), -2.0, 1e-12);
}

TEST(MaximizeLinear, BealeCyclingExample) {
  // Beale's classic example on which the textbook largest-coefficient rule
  // cycles: max 3/4 x1 - 20 x2 + 1/2 x3 - 6 x4 with x >= 0; optimum 5/4.
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(7, 4);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(7);
  A.row(0) << 0.25, -8, -1, 9;
  A.row(1) << 0.5, -12, -0.5, 3;
  A.row(2) << 0, 0, 1, 0;
  b(2) = 1;
  A.bottomRows(4) = -Eigen::MatrixXd::Identity(4, 4);
  const Eigen::Vector4d c(0.75, -20, 0.5, -6);
  const auto res = maximize_linear(c, A, b);
  ASSERT_EQ(res.status, LpStatus::optimal);
  EXPECT_NEAR(res.value, 1.25, 1e-12);
  EXPECT_LE(max_violation(A, b, res.x), 1e-12);
}

void check_random_against_brute_force(int n, int m, int trials, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  for (int t = 0; t < trials; ++t) {
    Eigen::MatrixXd A;
    Eigen::VectorXd b;
    random_polytope(rng, n, m, A, b);
    // Every third trial moves the origin outside (b gets negative entries).
    if (t % 3 == 2) {
      Eigen::VectorXd shift(n);
      for (int j = 0; j < n; ++j) shift(j) = uniform(rng, -3.0, 3.0);
      b -= A * shift;
    }
    Eigen::VectorXd c(n);
    for (int j = 0; j < n; ++j) c(j) = uniform(rng, -1.0, 1.0);

    double expected = 0.0;
    ASSERT_TRUE(brute_force_max(c, A, b, expected));
    const auto res = maximize_linear(c, A, b);
    ASSERT_EQ(res.status, LpStatus::optimal) << "trial " << t;
    EXPECT_NEAR(res.value, expected, 1e-9) << "trial " << t;
    EXPECT_NEAR(c.dot(res.x), res.value, 1e-12);
    EXPECT_LE(max_violation(A, b, res.x), 1e-9) << "trial " << t;
  }
}

TEST(MaximizeLinear, Random2DAgainstBruteForce) { check_random_against_brute_force(2, 12, 300, 12345); }

TEST(MaximizeLinear, Random3DAgainstBruteForce) { check_random_against_brute_force(3, 18, 150, 67890); }

TEST(MaximizeLinear, RandomFeasibilityAgainstBruteForce) {
  // Half-spaces with b of either sign inside a box: sometimes empty.
  std::mt19937_64 rng(424242);
  int empty = 0;
  int nonempty = 0;
  for (int t = 0; t < 300; ++t) {
    const int n = 2;
    Eigen::MatrixXd A(8, n);
    Eigen::VectorXd b(8);
    for (int i = 0; i < 8; ++i) {
      A(i, 0) = uniform(rng, -1.0, 1.0);
      A(i, 1) = uniform(rng, -1.0, 1.0);
      b(i) = uniform(rng, -0.5, 0.5);
    }
    append_box(A, b, 2.0);
    const Eigen::Vector2d c(uniform(rng, -1.0, 1.0), uniform(rng, -1.0, 1.0));
    double expected = 0.0;
    const bool feasible = brute_force_max(c, A, b, expected);
    const auto res = maximize_linear(c, A, b);
    if (feasible) {
      ++nonempty;
      ASSERT_EQ(res.status, LpStatus::optimal) << "trial " << t;
      EXPECT_NEAR(res.value, expected, 1e-9) << "trial " << t;
    } else {
      ++empty;
      EXPECT_EQ(res.status, LpStatus::infeasible) << "trial " << t;
    }
  }
  // The generator must actually exercise both outcomes.
  EXPECT_GT(empty, 20);
  EXPECT_GT(nonempty, 20);
}

TEST(MaximizeLinear, StrongDualityMediumRandom) {
  // Primal max c.x, A x <= b versus dual min b.y, A^T y = c, y >= 0, written
  // for the solver as max -b.y with A^T y <= c, -A^T y <= -c, -y <= 0. The
  // dual has equality rows and negative b, so it stresses phase 1.
  std::mt19937_64 rng(777);
  for (int t = 0; t < 10; ++t) {
    const int n = 12;
    Eigen::MatrixXd A;
    Eigen::VectorXd b;
    random_polytope(rng, n, 40, A, b);
    Eigen::VectorXd c(n);
    for (int j = 0; j < n; ++j) c(j) = uniform(rng, -1.0, 1.0);
    const auto primal = maximize_linear(c, A, b);
    ASSERT_EQ(primal.status, LpStatus::optimal);
    EXPECT_LE(max_violation(A, b, primal.x), 1e-9);

    const Eigen::Index m = A.rows();
    Eigen::MatrixXd D(2 * n + m, m);
    Eigen::VectorXd e(2 * n + m);
    D.topRows(n) = A.transpose();
    D.middleRows(n, n) = -A.transpose();
    D.bottomRows(m) = -Eigen::MatrixXd::Identity(m, m);
    e << c, -c, Eigen::VectorXd::Zero(m);
    const auto dual = maximize_linear(-b, D, e);
    ASSERT_EQ(dual.status, LpStatus::optimal);
    EXPECT_NEAR(primal.value, -dual.value, 1e-9 * std::max(1.0, std::abs(primal.value)));
    EXPECT_LE((A.transpose() * dual.x - c).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_GE(dual.x.minCoeff(), -1e-9);
  }
}

TEST(MaximizeLinear, Box15D) {
  const double pi = std::numbers::pi;
  const int n = 15;
  Eigen::MatrixXd A(0, n);
  Eigen::VectorXd b(0);
  append_box(A, b, pi);
  ASSERT_EQ(A.rows(), 30);
  for (int j = 0; j < n; ++j) {
    for (const double sign : {1.0, -1.0}) {
      Eigen::VectorXd c = Eigen::VectorXd::Zero(n);
      c(j) = sign;
      const auto res = maximize_linear(c, A, b);
      ASSERT_EQ(res.status, LpStatus::optimal);
      EXPECT_NEAR(res.value, pi, 1e-12);
      EXPECT_NEAR(res.x(j), sign * pi, 1e-12);
      EXPECT_LE(max_violation(A, b, res.x), 1e-12);
    }
  }
}

TEST(MaximizeLinear, RotatedBox130D) {
  // Full-size problem (n = 130, m = 260): {x : |q_j.x| <= h_j} for an
  // orthonormal Q, where max c.x = sum_j h_j |q_j.c| is known exactly.
  const int n = 130;
  std::mt19937_64 rng(2024);
  Eigen::MatrixXd R(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) R(i, j) = uniform(rng, -1.0, 1.0);
  // Orthonormalise by modified Gram-Schmidt, applied twice for accuracy
  // (avoids a spurious g++ 12 warning inside Eigen's householderQ()).
  Eigen::MatrixXd Q = R;
  for (int pass = 0; pass < 2; ++pass) {
    for (int j = 0; j < n; ++j) {
      for (int k = 0; k < j; ++k) Q.col(j) -= Q.col(k).dot(Q.col(j)) * Q.col(k);
      Q.col(j).normalize();
    }
  }
  ASSERT_LE((Q.transpose() * Q - Eigen::MatrixXd::Identity(n, n)).cwiseAbs().maxCoeff(), 1e-12);
  Eigen::VectorXd h(n);
  for (int j = 0; j < n; ++j) h(j) = uniform(rng, 0.5, 2.0);
  Eigen::MatrixXd A(2 * n, n);
  Eigen::VectorXd b(2 * n);
  A.topRows(n) = Q.transpose();
  A.bottomRows(n) = -Q.transpose();
  b << h, h;
  for (int t = 0; t < 3; ++t) {
    Eigen::VectorXd c(n);
    for (int j = 0; j < n; ++j) c(j) = uniform(rng, -1.0, 1.0);
    const double expected = h.dot((Q.transpose() * c).cwiseAbs());
    const auto res = maximize_linear(c, A, b);
    ASSERT_EQ(res.status, LpStatus::optimal);
    EXPECT_NEAR(res.value, expected, 1e-9 * expected);
    EXPECT_LE(max_violation(A, b, res.x), 1e-9);
  }
  const auto cheb = chebyshev_centre(A, b, 10.0);
  ASSERT_EQ(cheb.status, LpStatus::optimal);
  EXPECT_NEAR(cheb.radius, h.minCoeff(), 1e-9);
  EXPECT_LE(max_violation(A, b - cheb.radius * Eigen::VectorXd::Ones(2 * n), cheb.centre), 1e-9);
}

TEST(MaximizeLinear, RejectsBadInput) {
  const Eigen::MatrixXd A = unit_square_A();
  EXPECT_THROW(maximize_linear(Eigen::Vector3d(1, 1, 1), A, Eigen::Vector4d::Ones()), std::invalid_argument);
  EXPECT_THROW(maximize_linear(Eigen::Vector2d(1, 1), A, Eigen::Vector3d::Ones()), std::invalid_argument);
  Eigen::Vector4d b = Eigen::Vector4d::Ones();
  b(0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(maximize_linear(Eigen::Vector2d(1, 1), A, b), std::invalid_argument);
  // b = +inf is a vacuous row, not an error.
  b(0) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(maximize_linear(Eigen::Vector2d(1, 1), A, b).status, LpStatus::unbounded);
}

TEST(ChebyshevCentre, Square) {
  const auto res = chebyshev_centre(unit_square_A(), Eigen::Vector4d::Ones(), 10.0);
  ASSERT_EQ(res.status, LpStatus::optimal);
  EXPECT_NEAR(res.radius, 1.0, 1e-12);
  ASSERT_EQ(res.centre.size(), 2);
  EXPECT_NEAR(res.centre(0), 0.0, 1e-12);
  EXPECT_NEAR(res.centre(1), 0.0, 1e-12);
}

TEST(ChebyshevCentre, ThinRectangle) {
  // [0, 4] x [0, 1], with rows deliberately not normalised.
  Eigen::MatrixXd A(4, 2);
  A << 2, 0, -3, 0, 0, 5, 0, -1;
  const Eigen::Vector4d b(8, 0, 5, 0);
  const auto res = chebyshev_centre(A, b, 10.0);
  ASSERT_EQ(res.status, LpStatus::optimal);
  EXPECT_NEAR(res.radius, 0.5, 1e-12);
  EXPECT_NEAR(res.centre(1), 0.5, 1e-12);
  EXPECT_GE(res.centre(0), 0.5 - 1e-12);
  EXPECT_LE(res.centre(0), 3.5 + 1e-12);
}

TEST(ChebyshevCentre, EmptySet) {
  Eigen::MatrixXd A(2, 1);
  A << 1, -1;
  const auto res = chebyshev_centre(A, Eigen::Vector2d(-1, -1), 10.0);
  EXPECT_TRUE(res.status == LpStatus::infeasible || res.radius < 0.0);
  EXPECT_EQ(res.status, LpStatus::infeasible);
  EXPECT_LT(res.radius, 0.0);

  // Zero-norm row 0 <= -1 makes any set empty; 0 <= 1 changes nothing.
  Eigen::MatrixXd Z(5, 2);
  Z.topRows(4) = unit_square_A();
  Z.row(4).setZero();
  Eigen::VectorXd bz = Eigen::VectorXd::Ones(5);
  EXPECT_NEAR(chebyshev_centre(Z, bz, 10.0).radius, 1.0, 1e-12);
  bz(4) = -1.0;
  EXPECT_EQ(chebyshev_centre(Z, bz, 10.0).status, LpStatus::infeasible);
}

TEST(ChebyshevCentre, FlatSetHasZeroRadius) {
  const auto res = chebyshev_centre(unit_square_A(), Eigen::Vector4d(0, 0, 1, 1), 10.0);
  ASSERT_EQ(res.status, LpStatus::optimal);
  EXPECT_GE(res.radius, 0.0);
  EXPECT_NEAR(res.radius, 0.0, 1e-12);
  EXPECT_NEAR(res.centre(0), 0.0, 1e-12);
}

TEST(ChebyshevCentre, RadiusCap) {
  const Eigen::MatrixXd A = unit_square_A();
  const Eigen::Vector4d b = Eigen::Vector4d::Ones();
  const auto res = chebyshev_centre(A, b, 0.3);
  ASSERT_EQ(res.status, LpStatus::optimal);
  EXPECT_NEAR(res.radius, 0.3, 1e-12);
  // The capped ball must still fit inside the square.
  EXPECT_LE(max_violation(A, b - 0.3 * Eigen::Vector4d::Ones(), res.centre), 1e-12);

  // Without a cap a half-plane holds arbitrarily large balls.
  Eigen::MatrixXd H(1, 2);
  H << 1, 1;
  const Eigen::VectorXd hb = Eigen::VectorXd::Constant(1, 1.0);
  const auto capped = chebyshev_centre(H, hb, 2.5);
  ASSERT_EQ(capped.status, LpStatus::optimal);
  EXPECT_NEAR(capped.radius, 2.5, 1e-12);
  EXPECT_LE(H.row(0).dot(capped.centre) + 2.5 * std::sqrt(2.0), 1.0 + 1e-12);
  EXPECT_EQ(chebyshev_centre(H, hb, std::numeric_limits<double>::infinity()).status, LpStatus::unbounded);
  EXPECT_THROW(chebyshev_centre(A, b, -1.0), std::invalid_argument);
}

}  // namespace

// The shared D-bar checks (boundary_set.cpp at set-up, tuning.cpp during tuning), on closed forms:
// the square |x_j| <= 1 holds a ball of radius 1 exactly, and leaves the box [-0.5, 2]^2 first
// below x_1 = -0.5 (x_1 up reaches 1 < 2), at -1; a half-plane is unbounded on its open side.
TEST(Polytope, BallAndBoxExitOfASquare) {
  Eigen::MatrixXd A(4, 2);
  A << 1, 0, -1, 0, 0, 1, 0, -1;
  const Eigen::VectorXd b = Eigen::VectorXd::Ones(4);
  EXPECT_TRUE(hybridlearn::holds_ball(A, b, 10.0, 0.999));
  EXPECT_FALSE(hybridlearn::holds_ball(A, b, 10.0, 1.001));
  const Eigen::VectorXd lower = Eigen::VectorXd::Constant(2, -0.5), upper = Eigen::VectorXd::Constant(2, 2.0);
  const hybridlearn::BoxExit e = hybridlearn::first_box_exit(A, b, lower, upper, 1e-9);
  EXPECT_EQ(e.axis, 0);
  EXPECT_EQ(e.sign, -1);
  EXPECT_EQ(e.status, hybridlearn::LpStatus::optimal);
  EXPECT_NEAR(e.reach, -1.0, 1e-12);
  EXPECT_EQ(hybridlearn::first_box_exit(A, b, -upper, upper, 1e-9).axis, -1);  // inside [-2, 2]^2
  const hybridlearn::BoxExit open = hybridlearn::first_box_exit(A.topRows(1), b.head(1), -upper, upper, 1e-9);
  EXPECT_EQ(open.axis, 0);
  EXPECT_EQ(open.sign, -1);
  EXPECT_EQ(open.status, hybridlearn::LpStatus::unbounded);
}
