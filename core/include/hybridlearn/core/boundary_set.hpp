#pragma once
// The eta hyperplane decision boundaries p_i = {x_I : (x_I - o_i).d_i = 0} of Section II-B.
// We parameterise o_i = centre + h_i d_i, so a boundary's learned position is one scalar, its
// offset h_i along its unit normal d_i from the box centre; the guard (witness function) is
//   g_i(x_I) = d_i.(x_I - centre) - h_i,
// negative inside D-bar (eq. 2) and crossing zero upward when the state reaches the boundary.
// Offsets are kept in [offset_min_i, offset_max_i]; validation proves D-bar is a non-empty
// polytope inside the box for every offset vector in that range (D-bar grows with h, so checking
// the two extremes suffices).
#include <Eigen/Dense>

namespace hybridlearn {

struct BoundarySet {
  Eigen::MatrixXd normals;     // (eta x n_I) row i = d_i, unit length, pointing out of D-bar
  Eigen::VectorXd centre;      // (n_I) reference point the offsets are measured from
  Eigen::VectorXd offsets;     // (eta) initial h_i
  Eigen::VectorXd offset_min;  // (eta)
  Eigen::VectorXd offset_max;  // (eta)

  int size() const noexcept { return static_cast<int>(normals.rows()); }
  int dim() const noexcept { return static_cast<int>(normals.cols()); }

  // eta normals at angles 2*pi*i/eta in the plane (the Brockett set-up: eta = 4 gives 0, pi/2, pi, 3pi/2).
  static BoundarySet regular_polygon(int eta, const Eigen::Vector2d& centre, double offset_min, double offset_max);
  // 2 n_I axis-aligned boundaries forming a hyper-rectangle: rows 2j = +e_j, 2j+1 = -e_j.
  static BoundarySet axis_aligned(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper, double min_fraction);
};

// Row i of `normals` as an axis-aligned face +-e_j: j and the sign, or axis -1 when it is not one
// (the closed-form box checks here, the O(eta) guards of LearnerBatch).
struct AxisFace {
  int axis = -1;
  double sign = 0.0;
};
AxisFace axis_face(const Eigen::MatrixXd& normals, int i);

// Throws ValidationError naming the boundary and the reason when: dimensions disagree with n_I,
// a number is not finite, eta < n_I + 1, a normal is not of unit length, offsets fall outside
// their range, D-bar is empty at offset_min, not bounded / not inside [lower, upper] at
// offset_max. A redundant boundary (cut off by the others at the current offsets) is allowed.
void validate_boundaries(const BoundarySet& b, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper);

}  // namespace hybridlearn
