#include "hybridlearn/core/controller_set.hpp"

#include <cmath>
#include <string>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/hybrid_system.hpp"
#include "hybridlearn/core/polytope.hpp"
#include "hybridlearn/base/rng.hpp"

namespace hybridlearn {

int ValidSets::count(int beta) const {
  int c = 0;
  for (int a = 0; a < k; ++a) c += valid(beta, a) ? 1 : 0;
  return c;
}

namespace {

// Points on face i of D-bar (at the initial offsets) for checking condition (3) of a state-
// dependent internal flow: LP vertices of the face in random directions, and their mean.
std::vector<Eigen::VectorXd> face_samples(const BoundarySet& b, int i, const Eigen::VectorXd& lower,
                                          const Eigen::VectorXd& upper) {
  const int n = b.dim(), eta = b.size();
  Eigen::MatrixXd A(eta + 1 + 2 * n, n);
  Eigen::VectorXd rb(eta + 1 + 2 * n);
  const Eigen::VectorXd h = b.offsets + b.normals * b.centre;
  A.topRows(eta) = b.normals;
  rb.head(eta) = h;
  A.row(eta) = -b.normals.row(i);  // with row i this pins d_i.x = h_i
  rb[eta] = -h[i];
  for (int j = 0; j < n; ++j) {
    A.row(eta + 1 + 2 * j).setZero();
    A(eta + 1 + 2 * j, j) = 1.0;
    rb[eta + 1 + 2 * j] = upper[j];
    A.row(eta + 2 + 2 * j).setZero();
    A(eta + 2 + 2 * j, j) = -1.0;
    rb[eta + 2 + 2 * j] = -lower[j];
  }
  std::vector<Eigen::VectorXd> pts;
  Rng rng(0x5eed + static_cast<std::uint64_t>(i), RngStream::instance);
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(n);
  for (int s = 0; s < 2 * n + 4; ++s) {
    Eigen::VectorXd c(n);
    for (int j = 0; j < n; ++j) c[j] = rng.uniform(-1.0, 1.0);
    const LpResult r = maximize_linear(c, A, rb);
    if (r.status == LpStatus::optimal) {
      pts.push_back(r.x);
      mean += r.x;
    }
  }
  if (!pts.empty()) pts.push_back(mean / static_cast<double>(pts.size()));
  return pts;
}

}  // namespace

ValidSets valid_controller_sets(const HybridSystem& sys, const BoundarySet& b, const ControllerSet& c) {
  const int k = c.size(), m = c.input_dim(), eta = b.size(), n = sys.n_internal();
  if (k < 1) throw ValidationError("controller set", "needs at least one controller");
  if (m != sys.n_input())
    throw ValidationError("controller set", "controllers have " + std::to_string(m) + " inputs, but system '" +
                                                std::string(sys.name()) + "' takes m = " +
                                                std::to_string(sys.n_input()));
  for (int a = 0; a < k; ++a)
    for (int j = 0; j < m; ++j)
      if (!std::isfinite(c.inputs(a, j)))
        throw ValidationError("controller " + std::to_string(a + 1), "input is not finite");
  ValidSets v;
  v.eta = eta;
  v.k = k;
  v.mask.assign(static_cast<std::size_t>(eta + 1) * k, 0);
  for (int a = 0; a < k; ++a) v.mask[a] = 1;  // beta = 0: no boundary hit yet

  if (sys.internal_rate_is_input()) {
    if (m != n) throw ValidationError("system", "internal_rate_is_input() needs m = n_I");
    for (int i = 0; i < eta; ++i) {
      // A face with one nonzero normal component j (axis-aligned): d_i . u_a is that one product
      // (the other terms are +-0 and change neither a nonzero sum nor its sign test), O(k) not O(k n).
      int only = -1, nonzero = 0;
      for (int j = 0; j < n; ++j)
        if (b.normals(i, j) != 0.0) {
          ++nonzero;
          only = j;
        }
      for (int a = 0; a < k; ++a) {
        const double dot = nonzero == 1 ? b.normals(i, only) * c.inputs(a, only) : b.normals.row(i).dot(c.inputs.row(a));
        v.mask[static_cast<std::size_t>(i + 1) * k + a] = dot < 0.0 ? 1 : 0;
      }
    }
  } else {
    // d_i . f_I(x, u_a) < 0 on sample points of face i (x_E = 0: f_I does not depend on it).
    const int no = sys.n_ode();
    for (int i = 0; i < eta; ++i) {
      const auto pts = face_samples(b, i, sys.lower(), sys.upper());
      const int np = static_cast<int>(pts.size());
      if (np == 0) continue;
      std::vector<double> x(static_cast<std::size_t>(no) * np, 0.0), u(static_cast<std::size_t>(m) * np),
          dx(static_cast<std::size_t>(no) * np), p(static_cast<std::size_t>(std::max(1, sys.n_params())) * np, 0.0);
      for (int s = 0; s < np; ++s)
        for (int j = 0; j < n; ++j) x[static_cast<std::size_t>(j) * np + s] = pts[s][j];
      for (int a = 0; a < k; ++a) {
        for (int s = 0; s < np; ++s)
          for (int j = 0; j < m; ++j) u[static_cast<std::size_t>(j) * np + s] = c.inputs(a, j);
        sys.flow(np, np, x.data(), u.data(), sys.n_params() ? p.data() : nullptr, dx.data());
        bool inward = true;
        for (int s = 0; s < np && inward; ++s) {
          double g = 0.0;
          for (int j = 0; j < n; ++j) g += b.normals(i, j) * dx[static_cast<std::size_t>(j) * np + s];
          inward = g < 0.0;
        }
        v.mask[static_cast<std::size_t>(i + 1) * k + a] = inward ? 1 : 0;
      }
    }
  }
  for (int i = 0; i < eta; ++i)
    if (v.count(i + 1) == 0)
      throw ValidationError("boundary " + std::to_string(i + 1),
                            "no controller moves the state back inside D-bar (condition (3) needs d_i . f < 0 for "
                            "at least one of the " +
                                std::to_string(k) + " controllers)");
  return v;
}

}  // namespace hybridlearn
