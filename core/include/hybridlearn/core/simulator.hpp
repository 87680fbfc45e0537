#pragma once
// The one segment loop (Drake's Simulator: the simulator owns events, integrators only step).
// Simulator::run keeps the set of active lanes, plans each lane's segment (the exact crossing when
// f_I = u, else the max_segment_time limit), asks the stepper to advance all of them by one step
// (one virtual call per batch per step), finds the crossings of general flows on the stepper's
// dense output (guards.hpp), counts steps, right-hand sides and segments, writes every lane
// failure (one message per kind, in simulator.cpp) and hands the lanes that crossed to the
// HitHandler. The integrators (integrators/) are BatchSteppers under it.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hybridlearn/core/integrator.hpp"

namespace hybridlearn {

// Why a lane failed. The simulator words each kind once; steppers only name the kind.
enum class LaneFailure : std::uint8_t {
  no_crossing_ahead,        // f_I = u and the controller moves away from or along every face
  beyond_max_segment_time,  // no crossing before t0 + max_segment_time
  non_finite_state,         // a step produced NaN or inf
  step_below_h_min,         // adaptive step size collapsed (value: the step size)
  too_many_steps,           // more than the stepper's step budget in one segment
  solver_error,             // the solver's own report (detail: e.g. CVODE's flag)
};

// The one wording of each failure kind: "controller C: why" (no lane: see simulator.cpp). t0 is the segment's start,
// value and detail as in StepReport (detail, if any, is appended to a max_segment_time failure).
std::string failure_message(const LearnerBatch& b, int lane, LaneFailure why, std::string_view integrator, double t0,
                            double value = 0.0, const std::string& detail = {});

// Each lane's current segment, planned by the simulator when the segment starts; (1 x stride) each.
struct SegmentPlan {
  AlignedVector<double> t0;       // the segment's start
  AlignedVector<double> tau;      // planned length: the exact crossing's tau, or max_segment_time
  AlignedVector<double> t_end;    // t0 + tau: no step goes past it
  AlignedVector<double> t_limit;  // t0 + max_segment_time
  AlignedVector<std::int32_t> boundary;  // face crossed at t_end when known exactly (f_I = u), else -1
};

// How one call of step() (or start_segments()) left a lane.
enum class StepEnd : std::uint8_t {
  rejected,     // the step was rejected; the lane is where it was
  moved,        // the lane advanced and is short of t_end
  reached_end,  // the lane landed on plan.t_end
  crossed,      // the stepper located the crossing itself (report.boundary); x, t hold it
  failed,       // report.failure says why
};

// Written by the stepper for the lanes it was given; read and cleared by the simulator. (lanes) each.
struct StepReport {
  std::vector<StepEnd> end;
  std::vector<std::int32_t> boundary;   // with StepEnd::crossed
  std::vector<LaneFailure> failure;     // with StepEnd::failed
  std::vector<double> failure_value;    // the number the message quotes (a step size)
  std::vector<std::string> failure_detail;  // the solver's own words
  std::vector<std::int64_t> steps, rhs_evals;  // work done for the lane since the simulator last looked
  void fail(int lane, LaneFailure why, double value = 0.0, std::string detail = {});
};

class BatchStepper {
 public:
  virtual ~BatchStepper() = default;
  virtual std::string_view name() const = 0;
  // Called once at the start of a run: sizes the stepper's workspace for this batch; throws when
  // the stepper cannot integrate the batch's system.
  virtual void begin(const LearnerBatch&) {}
  // `lanes` begin the segments planned for them (new controller in batch.u).
  virtual void start_segments(LearnerBatch& b, const SegmentPlan& plan, std::span<const int> lanes, StepReport& r) = 0;
  // Advances every lane of `lanes` by one step, never past plan.t_end, and sets r.end of each.
  virtual void step(LearnerBatch& b, const SegmentPlan& plan, std::span<const int> lanes, StepReport& r) = 0;
  // Dense output of `lane`'s last step: the full ODE state (n_ode values) at fraction theta of it.
  // Needed only for systems whose f_I is not u (the simulator then locates crossings on it).
  virtual void dense_state(int lane, double theta, double* x) const;
};

class Simulator {
 public:
  // Runs until no lane of `b` is active.
  void run(LearnerBatch& b, BatchStepper& stepper, HitHandler& handler);
  const IntegratorStats& stats() const noexcept { return totals_; }   // of the last run
  const std::vector<long>& lane_segments() const noexcept { return segments_; }  // (lanes) of the last run

 private:
  void prepare(const LearnerBatch& b);
  void start(LearnerBatch& b, BatchStepper& s, std::span<const int> lanes);
  bool plan_segment(LearnerBatch& b, int lane);
  void settle(LearnerBatch& b, BatchStepper& s, int lane);
  bool locate_crossing(LearnerBatch& b, const BatchStepper& s, int lane);
  void account(LearnerBatch& b, int lane);
  void fail(LearnerBatch& b, int lane, LaneFailure why, double value = 0.0, const std::string& detail = {});
  void keep_active(const LearnerBatch& b);

  std::string_view name_;
  bool exact_ = false;       // f_I = u: crossings planned exactly at each segment's start
  SegmentPlan plan_;
  StepReport report_;
  std::vector<int> active_, hits_, live_;
  std::vector<double> step_t0_;  // (lanes) time at the last step's start (general flows)
  std::vector<double> g_prev_;   // (lanes*eta) guards at the last step's end (general flows)
  std::vector<double> g_now_, x_dense_;
  std::vector<long> segments_;
  IntegratorStats totals_;
};

// An integrator that runs under the Simulator: SegmentIntegrator::run is the segment loop.
class SimulatedIntegrator : public SegmentIntegrator, public BatchStepper {
 public:
  std::string_view name() const override = 0;
  void run(LearnerBatch& b, HitHandler& handler) override;
  const Simulator& simulator() const noexcept { return simulator_; }

 private:
  Simulator simulator_;
};

}  // namespace hybridlearn
