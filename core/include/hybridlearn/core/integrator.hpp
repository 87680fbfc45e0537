#pragma once
// The one integrator interface (Drake's IntegratorBase with a single hook): run() flows every
// active lane of a batch under its current constant controller until its own first boundary
// crossing, writes the crossing into the lane's slots (x, t, hit), and hands the lanes that
// crossed to a HitHandler (the learner, or a replay), which picks each lane's next controller.
// Lanes never wait for each other's events. One virtual call per batch, not per lane per step.
// The simulated integrators (analytic, dopri, cvode) implement run() with the one segment loop of
// core/simulator.hpp and only step under it; the robot plant runs its own real-time loop.
#include <functional>
#include <memory>
#include <span>
#include <string_view>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/core/guards.hpp"  // lane_guards, first_crossing, Crossing

namespace hybridlearn {

class HitHandler {
 public:
  virtual ~HitHandler() = default;
  // `lanes` crossed a boundary: batch.x / t / hit hold the crossing. Each must leave the lane with
  // its next controller in batch.u, seg_t0 / seg_r0 reset, or its phase done / failed.
  virtual void on_hits(LearnerBatch& batch, std::span<const int> lanes) = 0;
};

// Totals over a run's lanes (the simulator's; per-lane steps and rhs_evals live in the batch).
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

// Makes a fresh integrator: the drivers call it once per worker thread (integrators/factory.hpp
// builds one from a name and tolerances).
using IntegratorFactory = std::function<std::unique_ptr<SegmentIntegrator>()>;

}  // namespace hybridlearn
