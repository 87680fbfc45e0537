#pragma once
// The integrator keys (section "integrator" of the parameter schema) and the one place that turns
// them into integrators, for train, sweeps and simulate alike.
#include <string>
#include <vector>

#include "hybridlearn/core/hybrid_system.hpp"
#include "hybridlearn/core/schema.hpp"
#include "hybridlearn/core/integrator.hpp"

namespace hybridlearn {

struct IntegratorSpec {
  std::string name;           // analytic, dopri or cvode
  double rtol = 0, atol = 0;  // 0: the integrator's default
};

// name, rtol, atol.
const std::vector<KeySpec>& integrator_keys();

// Throws ValidationError("name", ...) when `system` cannot use the integrator (analytic needs a
// closed-form flow) and ValidationError("rtol"/"atol", ...) for a tolerance out of range.
void check_integrator(const IntegratorSpec& spec, const HybridSystem& system);
IntegratorFactory make_integrator_factory(const IntegratorSpec& spec);

}  // namespace hybridlearn
