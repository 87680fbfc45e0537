#include "hybridlearn/integrators/analytic.hpp"

#include <cmath>
#include <string>
#include <vector>

#include "hybridlearn/core/error.hpp"
#include "hybridlearn/integrators/dopri.hpp"

namespace hybridlearn {

void AnalyticIntegrator::run(LearnerBatch& b, HitHandler& handler) {
  const HybridSystem& sys = b.system();
  if (!sys.has_closed_form() || !sys.internal_rate_is_input())
    throw ValidationError("--integrator", "the analytic integrator needs a closed-form flow with f_I = u; system '" + std::string(sys.name()) +
                "' has none (use --integrator cvode)");
  const BatchShape& sh = b.shape();
  const int S = b.stride(), B = b.lanes(), no = sh.n_ode();
  AlignedVector<double> tau(static_cast<std::size_t>(S), 0.0), x1(static_cast<std::size_t>(no) * S, 0.0);
  std::vector<int> hit_lanes;
  hit_lanes.reserve(static_cast<std::size_t>(B));
  for (;;) {
    hit_lanes.clear();
    for (int l = 0; l < B; ++l) {
      tau[static_cast<std::size_t>(l)] = 0.0;
      if (!b.active(l)) continue;
      Crossing c;
      if (!crossing_or_fail(b, l, c)) continue;
      tau[static_cast<std::size_t>(l)] = c.tau;
      b.hit[static_cast<std::size_t>(l)] = c.boundary;
      hit_lanes.push_back(l);
    }
    if (hit_lanes.empty()) break;
    sys.closed_form(B, S, b.x.data(), b.u.data(), b.sys_params.data(), tau.data(), x1.data());
    for (int l : hit_lanes) {
      for (int j = 0; j < no; ++j) b.x[b.at(j, l)] = x1[b.at(j, l)];
      b.t[static_cast<std::size_t>(l)] += tau[static_cast<std::size_t>(l)];
      ++b.steps[static_cast<std::size_t>(l)];
    }
    handler.on_hits(b, hit_lanes);
  }
}

}  // namespace hybridlearn
