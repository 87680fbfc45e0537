#pragma once
// The batched explicit backend: Dormand-Prince 5(4) with FSAL, run over all lanes of a batch at
// once (every stage is one vectorised flow call over the batch), with per-lane step size, error
// control and acceptance (masking), so each lane keeps its own time and no lane waits for
// another's event. It only steps: the Simulator (core/simulator.hpp) plans each segment and owns
// the events. For f_I = u the crossing time is known at the segment's start and the lane's last
// step is shortened to land on it; for other flows the simulator locates the crossing on this
// stepper's dense output (the 4th-order continuous extension of Dormand-Prince).
#include <memory>

#include "hybridlearn/core/simulator.hpp"

namespace hybridlearn {

struct DopriOptions {
  double rtol = 1e-6;
  double atol = 1e-9;
  double h_init = 1e-2;        // first step of a lane; later segments start from the last proposal
  double h_min = 1e-13;        // a lane whose step falls below this (relative to max(1, t)) fails
  long max_steps_per_segment = 1000000;
};

class BatchedDopriIntegrator final : public SimulatedIntegrator {
 public:
  explicit BatchedDopriIntegrator(DopriOptions options = {});
  ~BatchedDopriIntegrator() override;
  std::string_view name() const override { return "dopri"; }
  const DopriOptions& options() const noexcept { return options_; }

  void begin(const LearnerBatch& b) override;
  void start_segments(LearnerBatch& b, const SegmentPlan& plan, std::span<const int> lanes, StepReport& r) override;
  void step(LearnerBatch& b, const SegmentPlan& plan, std::span<const int> lanes, StepReport& r) override;
  void dense_state(int lane, double theta, double* x) const override;

 private:
  struct Work;
  void stages(LearnerBatch& b, int c0, int cols);
  void error_norms(const LearnerBatch& b, int c0, int cols);
  void finish_step(LearnerBatch& b, const SegmentPlan& plan, int lane, StepReport& r);
  void accept(LearnerBatch& b, const SegmentPlan& plan, int lane, double err, StepReport& r);

  DopriOptions options_;
  std::unique_ptr<Work> w_;
};

}  // namespace hybridlearn
