#pragma once
// The batched explicit backend: Dormand-Prince 5(4) with FSAL, run over all lanes of a batch at
// once (every stage is one vectorised flow call over the batch), with per-lane step size, error
// control and acceptance (masking), so each lane keeps its own time and no lane waits for
// another's event. Events: for systems with f_I = u (Brockett, the serpent) x_I is linear in t
// under a constant controller, so each lane's first crossing time is computed exactly at the
// segment's start and the lane's last step is shortened to land on it; no root finding needed.
#include "hybridlearn/core/integrator.hpp"

namespace hybridlearn {

struct DopriOptions {
  double rtol = 1e-6;
  double atol = 1e-9;
  double h_init = 1e-2;        // first step of a lane; later segments start from the last proposal
  double h_min = 1e-13;        // a lane whose step falls below this (relative to max(1, t)) fails
  long max_steps_per_segment = 1000000;
};

class BatchedDopriIntegrator final : public SegmentIntegrator {
 public:
  explicit BatchedDopriIntegrator(DopriOptions options = {}) : options_(options) {}
  std::string_view name() const override { return "dopri"; }
  void run(LearnerBatch& batch, HitHandler& handler) override;
  const DopriOptions& options() const noexcept { return options_; }

 private:
  DopriOptions options_;
};

// first_crossing (core/integrator.hpp) under the lane's current u, or marks the lane failed (no crossing ahead, or beyond max_segment_time) and
// returns false.
bool crossing_or_fail(LearnerBatch& b, int lane, Crossing& out);

}  // namespace hybridlearn
