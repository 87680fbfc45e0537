#include "hybridlearn/core/polytope.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace hybridlearn {

namespace {

using Eigen::Index;

// Relative tolerance on pivots, reduced costs and feasibility. Rows of A and
// the objective are scaled to unit max-norm first, so "relative" mostly means
// "relative to 1 or to the magnitude of b".
constexpr double kTol = 1e-10;

// Simplex tableau for: maximise cost.z subject to T z = rhs, z >= 0, with
// T already expressed in terms of the current basis (basic columns are unit
// vectors). d holds the reduced costs and obj the current objective value.
struct Tableau {
  Eigen::MatrixXd T;
  Eigen::VectorXd rhs;
  Eigen::VectorXd d;
  double obj = 0.0;
  std::vector<Index> basis;

  // Price out the basic columns so that d is the reduced-cost row of `cost`.
  void set_costs(const Eigen::VectorXd& cost) {
    d = cost;
    obj = 0.0;
    for (Index r = 0; r < T.rows(); ++r) {
      const double cb = cost(basis[static_cast<std::size_t>(r)]);
      if (cb != 0.0) {
        d -= cb * T.row(r).transpose();
        obj += cb * rhs(r);
      }
    }
    // Exact zeros on basic columns, so they are never picked to enter.
    for (const Index j : basis) d(j) = 0.0;
  }

  void pivot(Index r, Index j) {
    const double p = T(r, j);
    T.row(r) /= p;
    rhs(r) /= p;
    const Eigen::RowVectorXd prow = T.row(r);  // copy: avoid reading a row while it is updated
    for (Index i = 0; i < T.rows(); ++i) {
      if (i == r) continue;
      const double f = T(i, j);
      if (f == 0.0) continue;
      T.row(i) -= f * prow;
      rhs(i) -= f * rhs(r);
      T(i, j) = 0.0;  // exact, so the basis stays a clean identity
    }
    T(r, j) = 1.0;
    const double f = d(j);
    d -= f * prow.transpose();
    obj += f * rhs(r);
    d(j) = 0.0;
    basis[static_cast<std::size_t>(r)] = j;
  }
};

enum class PhaseOutcome { optimal, unbounded };

// Primal simplex with Bland's rule (smallest entering index, ties in the ratio
// test broken by smallest basic index), which cannot cycle on degenerate
// vertices. Only columns < ncols may enter (used to keep artificials out).
PhaseOutcome run_simplex(Tableau& t, Index ncols) {
  const Index m = t.T.rows();
  // Bland terminates in exact arithmetic; the cap only guards against a
  // numerical loop, which would otherwise hang set-up silently.
  const long max_iter = 100L * static_cast<long>(m + ncols) + 1000L;
  for (long iter = 0; iter < max_iter; ++iter) {
    Index enter = -1;
    for (Index j = 0; j < ncols; ++j) {
      if (t.d(j) > kTol) {
        enter = j;
        break;
      }
    }
    if (enter < 0) return PhaseOutcome::optimal;

    const double colmax = m > 0 ? t.T.col(enter).cwiseAbs().maxCoeff() : 0.0;
    const double piv_tol = kTol * std::max(1.0, colmax);
    Index leave = -1;
    double best = 0.0;
    for (Index r = 0; r < m; ++r) {
      const double a = t.T(r, enter);
      if (a <= piv_tol) continue;
      // Round-off can leave rhs at -1e-17; treat it as the degenerate 0.
      const double ratio = std::max(0.0, t.rhs(r)) / a;
      if (leave < 0) {
        leave = r;
        best = ratio;
        continue;
      }
      const double tie = kTol * std::max(1.0, best);
      const std::size_t rs = static_cast<std::size_t>(r);
      const std::size_t ls = static_cast<std::size_t>(leave);
      if (ratio < best - tie) {
        leave = r;
        best = ratio;
      } else if (ratio <= best + tie && t.basis[rs] < t.basis[ls]) {
        leave = r;
        best = std::min(best, ratio);
      }
    }
    if (leave < 0) return PhaseOutcome::unbounded;
    t.pivot(leave, enter);
  }
  throw std::runtime_error("maximize_linear: simplex iteration limit reached");
}

LpResult infeasible_result() {
  LpResult res;
  res.status = LpStatus::infeasible;
  return res;
}

}  // namespace

LpResult maximize_linear(const Eigen::VectorXd& c, const Eigen::MatrixXd& A, const Eigen::VectorXd& b) {
  if (A.rows() != b.size() || A.cols() != c.size())
    throw std::invalid_argument("maximize_linear: dimension mismatch");
  if (!A.allFinite() || !c.allFinite())
    throw std::invalid_argument("maximize_linear: A and c must be finite");
  for (Index i = 0; i < b.size(); ++i) {
    if (std::isnan(b(i)) || b(i) == -std::numeric_limits<double>::infinity())
      throw std::invalid_argument("maximize_linear: b must not contain NaN or -inf");
  }

  const Index n = A.cols();
  double braw = 1.0;
  for (Index i = 0; i < b.size(); ++i)
    if (std::isfinite(b(i))) braw = std::max(braw, std::abs(b(i)));

  // Scale each row to unit max-norm so one tolerance fits all rows; drop
  // vacuous rows (b = +inf) and settle zero rows (0 <= b_i) right here.
  std::vector<Index> keep;
  std::vector<double> scale;
  for (Index i = 0; i < A.rows(); ++i) {
    if (b(i) == std::numeric_limits<double>::infinity()) continue;
    const double s = n > 0 ? A.row(i).cwiseAbs().maxCoeff() : 0.0;
    if (s == 0.0) {
      if (b(i) < -kTol * braw) return infeasible_result();
      continue;
    }
    keep.push_back(i);
    scale.push_back(s);
  }
  const Index m = static_cast<Index>(keep.size());
  Eigen::MatrixXd As(m, n);
  Eigen::VectorXd bs(m);
  for (Index r = 0; r < m; ++r) {
    const std::size_t rs = static_cast<std::size_t>(r);
    As.row(r) = A.row(keep[rs]) / scale[rs];
    bs(r) = b(keep[rs]) / scale[rs];
  }
  const double cmax = n > 0 ? c.cwiseAbs().maxCoeff() : 0.0;
  const Eigen::VectorXd cs = cmax > 0.0 ? Eigen::VectorXd(c / cmax) : c;

  // Standard form, columns [x+ (n) | x- (n) | slack (m) | artificial (k)]:
  //   A x+ - A x- + s = b,  everything >= 0.
  // Rows with b < 0 are negated (so rhs >= 0) and get an artificial variable,
  // since their slack would start negative.
  Index k = 0;
  for (Index r = 0; r < m; ++r)
    if (bs(r) < 0.0) ++k;
  const Index n0 = 2 * n + m;  // columns allowed in phase 2
  const Index ntot = n0 + k;

  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(m, ntot);
  Eigen::VectorXd rhs0(m);
  std::vector<Index> basis(static_cast<std::size_t>(m));
  Index art = 0;
  for (Index r = 0; r < m; ++r) {
    const double sign = bs(r) < 0.0 ? -1.0 : 1.0;
    M.block(r, 0, 1, n) = sign * As.row(r);
    M.block(r, n, 1, n) = -sign * As.row(r);
    M(r, 2 * n + r) = sign;
    rhs0(r) = sign * bs(r);
    if (sign < 0.0) {
      M(r, n0 + art) = 1.0;
      basis[static_cast<std::size_t>(r)] = n0 + art;
      ++art;
    } else {
      basis[static_cast<std::size_t>(r)] = 2 * n + r;
    }
  }

  Tableau t;
  t.T = M;
  t.rhs = rhs0;
  t.basis = basis;

  if (k > 0) {
    // Phase 1: maximise -(sum of artificials); feasible iff that reaches 0.
    Eigen::VectorXd cost1 = Eigen::VectorXd::Zero(ntot);
    cost1.tail(k).setConstant(-1.0);
    t.set_costs(cost1);
    run_simplex(t, ntot);  // bounded above by 0, so never unbounded
    const double bsmax = m > 0 ? bs.cwiseAbs().maxCoeff() : 0.0;
    const double feas_tol = kTol * std::max(1.0, bsmax) * static_cast<double>(1 + k);
    if (t.obj < -feas_tol) return infeasible_result();

    // Drive artificials (now at ~0) out of the basis where possible. A row
    // whose real entries are all ~0 is redundant: its artificial stays basic
    // at 0 and is harmless because artificials may not enter in phase 2.
    for (Index r = 0; r < m; ++r) {
      if (t.basis[static_cast<std::size_t>(r)] < n0) continue;
      Index jbest = -1;
      double abest = kTol;
      for (Index j = 0; j < n0; ++j) {
        const double a = std::abs(t.T(r, j));
        if (a > abest) {
          abest = a;
          jbest = j;
        }
      }
      if (jbest >= 0) {
        t.rhs(r) = 0.0;  // degenerate pivot: keeps other rhs unchanged
        t.pivot(r, jbest);
      }
    }
  }

  // Phase 2: the real objective on x+ - x-.
  Eigen::VectorXd cost2 = Eigen::VectorXd::Zero(ntot);
  cost2.head(n) = cs;
  cost2.segment(n, n) = -cs;
  t.set_costs(cost2);
  if (run_simplex(t, n0) == PhaseOutcome::unbounded) {
    LpResult res;
    res.status = LpStatus::unbounded;
    return res;
  }

  Eigen::VectorXd z = Eigen::VectorXd::Zero(ntot);
  for (Index r = 0; r < m; ++r) z(t.basis[static_cast<std::size_t>(r)]) = std::max(0.0, t.rhs(r));
  // Re-solve the final basis against the original data: this removes the
  // round-off accumulated over many tableau updates.
  if (m > 0) {
    Eigen::MatrixXd B(m, m);
    for (Index r = 0; r < m; ++r) B.col(r) = M.col(t.basis[static_cast<std::size_t>(r)]);
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(B);
    if (lu.isInvertible()) {
      const Eigen::VectorXd zb = lu.solve(rhs0);
      if (zb.allFinite()) {
        for (Index r = 0; r < m; ++r) z(t.basis[static_cast<std::size_t>(r)]) = zb(r);
      }
    }
  }

  LpResult res;
  res.status = LpStatus::optimal;
  res.x = z.head(n) - z.segment(n, n);
  res.value = c.dot(res.x);
  return res;
}

ChebyshevResult chebyshev_centre(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, double r_cap) {
  if (std::isnan(r_cap) || r_cap < 0.0) throw std::invalid_argument("chebyshev_centre: r_cap must be >= 0");
  if (A.rows() != b.size()) throw std::invalid_argument("chebyshev_centre: dimension mismatch");

  const Index m = A.rows();
  const Index n = A.cols();
  const bool capped = std::isfinite(r_cap);
  const Index rows = m + 1 + (capped ? 1 : 0);

  // Variables (x, r). A zero row gets norm 0 and so stays the constraint 0 <= b_i.
  Eigen::MatrixXd A2 = Eigen::MatrixXd::Zero(rows, n + 1);
  Eigen::VectorXd b2(rows);
  A2.topLeftCorner(m, n) = A;
  for (Index i = 0; i < m; ++i) A2(i, n) = A.row(i).norm();
  b2.head(m) = b;
  A2(m, n) = -1.0;  // r >= 0: an empty set then shows up as infeasible
  b2(m) = 0.0;
  if (capped) {
    A2(m + 1, n) = 1.0;
    b2(m + 1) = r_cap;
  }
  Eigen::VectorXd c2 = Eigen::VectorXd::Zero(n + 1);
  c2(n) = 1.0;

  const LpResult lp = maximize_linear(c2, A2, b2);
  switch (lp.status) {
    case LpStatus::optimal:
      // Clamp round-off: a point-like set must not read as empty (radius < 0).
      return {LpStatus::optimal, std::max(0.0, lp.x(n)), lp.x.head(n)};
    case LpStatus::unbounded:
      return {LpStatus::unbounded, std::numeric_limits<double>::infinity(), Eigen::VectorXd()};
    case LpStatus::infeasible:
      break;
  }
  return {LpStatus::infeasible, -1.0, Eigen::VectorXd()};
}

bool holds_ball(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, double r_cap, double min_radius) {
  const ChebyshevResult inner = chebyshev_centre(A, b, r_cap);
  return inner.status == LpStatus::optimal && inner.radius > min_radius;
}

BoxExit first_box_exit(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& lower,
                       const Eigen::VectorXd& upper, double tol) {
  const int n = static_cast<int>(A.cols());
  for (int j = 0; j < n; ++j) {
    for (int sign : {+1, -1}) {
      Eigen::VectorXd c = Eigen::VectorXd::Zero(n);
      c[j] = sign;
      const LpResult r = maximize_linear(c, A, b);
      const double limit = sign > 0 ? upper[j] : -lower[j];
      if (r.status != LpStatus::optimal || r.value > limit + tol) return {j, sign, r.status, sign * r.value};
    }
  }
  return {};
}

}  // namespace hybridlearn
