#pragma once
// Exact segments for systems with a closed-form flow whose internal state moves linearly in t
// (f_I = u): the Simulator plans the first crossing t* = min over boundaries with d_i.u > 0 of
// -g_i(x) / (d_i.u) (guards.hpp first_crossing), and one "step" is the whole segment,
// x(t*) = Phi(x, u, t*), vectorised over the batch.
#include "hybridlearn/core/simulator.hpp"

namespace hybridlearn {

class AnalyticIntegrator final : public SimulatedIntegrator {
 public:
  std::string_view name() const override { return "analytic"; }
  void begin(const LearnerBatch& b) override;
  void start_segments(LearnerBatch&, const SegmentPlan&, std::span<const int>, StepReport&) override {}
  void step(LearnerBatch& b, const SegmentPlan& plan, std::span<const int> lanes, StepReport& r) override;

 private:
  AlignedVector<double> tau_, x1_;  // (1 x stride), (n_ode x stride)
};

}  // namespace hybridlearn
