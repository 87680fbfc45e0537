#include "hybridlearn/core/hybrid_system.hpp"

#include <cmath>
#include <string>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {

HybridSystem::HybridSystem(int n_internal, int n_external, int n_input, Eigen::VectorXd lower,
                           Eigen::VectorXd upper)
    : n_internal_(n_internal), n_external_(n_external), n_input_(n_input), lower_(std::move(lower)),
      upper_(std::move(upper)) {
  if (n_internal_ < 1) throw ValidationError("system", "n_I must be at least 1");
  if (n_external_ < 1) throw ValidationError("system", "n_E must be at least 1");
  if (n_input_ < 1) throw ValidationError("system", "the input dimension m must be at least 1");
  if (lower_.size() != n_internal_ || upper_.size() != n_internal_)
    throw ValidationError("system bounds", "x_Imin and x_Imax must have n_I = " + std::to_string(n_internal_) +
                                               " entries");
  for (int j = 0; j < n_internal_; ++j) {
    if (!std::isfinite(lower_[j]) || !std::isfinite(upper_[j]))
      throw ValidationError("system bounds", "x_I[" + std::to_string(j + 1) + "] bound is not finite");
    if (!(lower_[j] < upper_[j]))
      throw ValidationError("system bounds", "x_Imin[" + std::to_string(j + 1) + "] must be below x_Imax");
  }
}

void HybridSystem::closed_form(int, int, const double*, const double*, const double*, const double*, double*) const {
  throw Error("system '" + std::string(name()) + "' has no closed-form flow (use the cvode integrator)");
}

}  // namespace hybridlearn
