#pragma once
// The k primitive controllers kappa_xi of Section II-B and the valid sets E(beta) of condition (3).
// The paper's examples all use constant controllers (kappa_xi(x_I) = u_xi); so do we. For a
// constant controller condition (3) at boundary i reads d_i . f_I(x, u_xi) < 0 on the face; when
// f_I(x, u) = u that is exactly d_i . u_xi < 0; for other internal flows it is checked on sample
// points of the face.
#include <cstdint>
#include <vector>

#include <Eigen/Dense>

#include "hybridlearn/core/boundary_set.hpp"

namespace hybridlearn {

class HybridSystem;

struct ControllerSet {
  Eigen::MatrixXd inputs;  // (k x m) row xi = u_xi
  int size() const noexcept { return static_cast<int>(inputs.rows()); }
  int input_dim() const noexcept { return static_cast<int>(inputs.cols()); }
};

// E(beta) for beta = 0..eta as a dense mask: valid(beta, xi) = 1 when controller xi may be used
// after hitting boundary beta (beta = 0, "no boundary yet": every controller).
struct ValidSets {
  int eta = 0, k = 0;
  std::vector<std::uint8_t> mask;  // ((eta + 1) x k) row-major
  bool valid(int beta, int xi) const { return mask[static_cast<std::size_t>(beta) * k + xi] != 0; }
  int count(int beta) const;
};

// Computes E(beta) and throws ValidationError when a boundary has no valid controller
// (condition (3) violated), or the controller set's numbers/dimensions are bad.
ValidSets valid_controller_sets(const HybridSystem& sys, const BoundarySet& b, const ControllerSet& c);

}  // namespace hybridlearn
