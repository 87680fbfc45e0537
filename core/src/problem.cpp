#include "hybridlearn/core/problem.hpp"

#include <cmath>
#include <string>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {

ValidSets validate_problem(const LearningProblem& p) {
  if (!p.system) throw ValidationError("problem", "no system");
  const HybridSystem& s = *p.system;
  validate_boundaries(p.boundaries, s.lower(), s.upper());
  ValidSets v = valid_controller_sets(s, p.boundaries, p.controllers);
  if (p.initial_state.size() != s.n_state())
    throw ValidationError("initial state", "has " + std::to_string(p.initial_state.size()) + " entries, but n = " +
                                               std::to_string(s.n_state()));
  for (int j = 0; j < s.n_state(); ++j)
    if (!std::isfinite(p.initial_state[j])) throw ValidationError("initial state", "is not finite");
  if (p.params.size() != s.n_params())
    throw ValidationError("system parameters", "has " + std::to_string(p.params.size()) + " entries, but system '" +
                                                   std::string(s.name()) + "' takes " + std::to_string(s.n_params()));
  for (int j = 0; j < s.n_params(); ++j)
    if (!std::isfinite(p.params[j]))
      throw ValidationError("system parameter " + std::to_string(j + 1), "is not finite");
  const Eigen::VectorXd xi = p.initial_state.head(s.n_internal());
  for (int i = 0; i < p.boundaries.size(); ++i) {
    const double g = p.boundaries.normals.row(i).dot(xi - p.boundaries.centre) - p.boundaries.offsets[i];
    if (!(g < 0.0))
      throw ValidationError("initial state", "x_I(0) is not strictly inside boundary " + std::to_string(i + 1) +
                                                 " (guard " + std::to_string(g) + " >= 0)");
  }
  return v;
}

}  // namespace hybridlearn
