#include "hybridlearn/integrators/analytic.hpp"

#include <algorithm>
#include <string>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {

void AnalyticIntegrator::begin(const LearnerBatch& b) {
  const HybridSystem& sys = b.system();
  if (!sys.has_closed_form() || !sys.internal_rate_is_input())
    throw ValidationError("integrator.name", "the analytic integrator needs a closed-form flow with f_I = u; system '" + std::string(sys.name()) +
                "' has none (use --integrator cvode)");
  tau_.assign(static_cast<std::size_t>(b.stride()), 0.0);
  x1_.assign(static_cast<std::size_t>(b.shape().n_ode()) * b.stride(), 0.0);
}

// Every lane of `lanes` jumps to its planned crossing; the others get tau = 0.
void AnalyticIntegrator::step(LearnerBatch& b, const SegmentPlan& plan, std::span<const int> lanes, StepReport& r) {
  const int no = b.shape().n_ode();
  std::fill(tau_.begin(), tau_.end(), 0.0);
  for (int l : lanes) tau_[static_cast<std::size_t>(l)] = plan.tau[static_cast<std::size_t>(l)];
  b.system().closed_form(b.lanes(), b.stride(), b.x.data(), b.u.data(), b.sys_params.data(), tau_.data(), x1_.data());
  for (int l : lanes) {
    const auto L = static_cast<std::size_t>(l);
    for (int j = 0; j < no; ++j) b.x[b.at(j, l)] = x1_[b.at(j, l)];
    b.t[L] += tau_[L];
    ++r.steps[L];
    r.end[L] = StepEnd::reached_end;
  }
}

}  // namespace hybridlearn
