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

// The D-bar checks, written once for set-up validation (boundary_set.cpp) and tuning (tuning.cpp).
// True when {x : A x <= b} holds a ball of radius > min_radius (its Chebyshev centre, capped at r_cap).
bool holds_ball(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, double r_cap, double min_radius);
// The first axis direction (x_1 up, x_1 down, x_2 up, ...) along which {x : A x <= b} reaches
// past [lower, upper] by more than tol, 2 n LPs at most: axis -1 when there is none. status is
// that LP's (unbounded, or infeasible: the set is empty), reach the coordinate reached (optimal).
struct BoxExit {
  int axis = -1;
  int sign = 0;  // +1: above upper, -1: below lower
  LpStatus status = LpStatus::optimal;
  double reach = 0.0;
};
BoxExit first_box_exit(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& lower,
                       const Eigen::VectorXd& upper, double tol);

}  // namespace hybridlearn
