#pragma once
// The one integrator interface (Drake's IntegratorBase with a single hook): run() flows every
// active lane of a batch under its current constant controller until its own first boundary
// crossing, writes the crossing into the lane's slots (x, t, hit), and hands the lanes that
// crossed to a HitHandler (the learner, or a replay), which picks each lane's next controller.
// Lanes never wait for each other's events. One virtual call per batch, not per lane per step.
#include <span>
#include <string_view>

#include "hybridlearn/core/batch.hpp"

namespace hybridlearn {

class HitHandler {
 public:
  virtual ~HitHandler() = default;
  // `lanes` crossed a boundary: batch.x / t / hit hold the crossing. Each must leave the lane with
  // its next controller in batch.u, seg_t0 / seg_r0 reset, or its phase done / failed.
  virtual void on_hits(LearnerBatch& batch, std::span<const int> lanes) = 0;
};

struct IntegratorStats {
  long segments = 0;
  long steps = 0;
  long rhs_evals = 0;
};

class SegmentIntegrator {
 public:
  virtual ~SegmentIntegrator() = default;
  virtual std::string_view name() const = 0;
  // Runs until no lane is active. A lane whose integration fails is marked failed with the reason
  // (batch.fail_lane) and the others go on.
  virtual void run(LearnerBatch& batch, HitHandler& handler) = 0;
};

// Guard values g_i = d_i.(x_I - centre) - h_i of one lane (eta values into g).
void lane_guards(const LearnerBatch& b, int lane, const double* x_lane_rows, std::size_t row_stride, double* g);

// First boundary crossing of lane `lane` from its current x under the constant input u (rows
// u[j * u_stride]), for f_I = u, where x_I moves linearly: time to it and the boundary (0-based),
// or boundary -1 when none lies ahead.
struct Crossing {
  double tau;
  int boundary;
};
Crossing first_crossing(const LearnerBatch& b, int lane, const double* u, std::size_t u_stride);

}  // namespace hybridlearn
