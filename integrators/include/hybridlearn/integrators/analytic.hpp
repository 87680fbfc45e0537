#pragma once
// Exact segments for systems with a closed-form flow whose internal state moves linearly in t
// (f_I = u): the first crossing is t* = min over boundaries with d_i.u > 0 of -g_i(x) / (d_i.u),
// then x(t*) = Phi(x, u, t*). Lanes advance one segment per round, vectorised over the batch.
#include "hybridlearn/core/integrator.hpp"

namespace hybridlearn {

class AnalyticIntegrator final : public SegmentIntegrator {
 public:
  std::string_view name() const override { return "analytic"; }
  void run(LearnerBatch& batch, HitHandler& handler) override;
};

}  // namespace hybridlearn
