#pragma once

// Small dense linear-programming helpers used to validate convex polytopes
// {x : A x <= b} at set-up time. Sizes are small (n ~ 100, m ~ 250), so the
// implementation favours robustness and clarity over speed.

#include <Eigen/Dense>

namespace hybridlearn {

enum class LpStatus { optimal, unbounded, infeasible };

struct LpResult {
  LpStatus status = LpStatus::infeasible;
  double value = 0.0;  // c.x at the optimum (only meaningful when optimal)
  Eigen::VectorXd x;   // an optimal point (size n) when optimal; empty otherwise
};

// Maximise c.x subject to A x <= b, x free (no sign constraints).
// A is (m x n), b is (m), c is (n). Dense two-phase simplex with Bland's rule
// (anti-cycling) and a relative tolerance of about 1e-10 on pivots/feasibility.
// Rows with b_i = +inf are ignored; rows of A that are exactly zero are the
// constraint 0 <= b_i. Throws std::invalid_argument on mismatched sizes or
// NaN / infinite data (other than b_i = +inf).
LpResult maximize_linear(const Eigen::VectorXd& c, const Eigen::MatrixXd& A, const Eigen::VectorXd& b);

// Chebyshev centre of {x : A x <= b} restricted to radius <= r_cap: maximises r s.t.
// A_i.x + r*||A_i|| <= b_i, 0 <= r <= r_cap.
// Returns {radius, centre}; radius < 0 or status infeasible means the set is empty. Rows of A with zero norm are
// treated as constraints 0 <= b_i.
// Empty set: status infeasible, radius -1, centre empty. r_cap = +inf is allowed; if the
// set then contains arbitrarily large balls: status unbounded, radius +inf, centre empty.
// Throws std::invalid_argument if r_cap is negative or NaN.
struct ChebyshevResult {
  LpStatus status;
  double radius;
  Eigen::VectorXd centre;
};
ChebyshevResult chebyshev_centre(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, double r_cap);

}  // namespace hybridlearn
