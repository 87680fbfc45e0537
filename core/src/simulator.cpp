#include "hybridlearn/core/simulator.hpp"

#include <algorithm>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "hybridlearn/core/guards.hpp"

namespace hybridlearn {

namespace {

// Crossing times of general flows are located to this fraction of the step (well below any
// integrator tolerance, a few Illinois iterations).
constexpr double kThetaTol = 1e-13;

template <class V, class T>
void reset(V& v, std::size_t n, T value) {
  v.assign(n, value);
}

}  // namespace

void StepReport::fail(int lane, LaneFailure why, double value, std::string detail) {
  const auto L = static_cast<std::size_t>(lane);
  end[L] = StepEnd::failed;
  failure[L] = why;
  failure_value[L] = value;
  failure_detail[L] = std::move(detail);
}

void BatchStepper::dense_state(int, double, double*) const {
  throw std::logic_error("integrator '" + std::string(name()) + "' has no dense output");
}

void SimulatedIntegrator::run(LearnerBatch& b, HitHandler& handler) {
  simulator_.run(b, *this, handler);
}

void Simulator::prepare(const LearnerBatch& b) {
  const auto S = static_cast<std::size_t>(b.stride()), B = static_cast<std::size_t>(b.lanes());
  const auto eta = static_cast<std::size_t>(b.shape().eta);
  exact_ = b.system().internal_rate_is_input();
  for (auto* v : {&plan_.t0, &plan_.tau, &plan_.t_end, &plan_.t_limit}) reset(*v, S, 0.0);
  reset(plan_.boundary, S, -1);
  reset(report_.end, S, StepEnd::rejected);
  reset(report_.boundary, S, -1);
  reset(report_.failure, S, LaneFailure::solver_error);
  reset(report_.failure_value, S, 0.0);
  report_.failure_detail.assign(S, std::string());
  reset(report_.steps, S, 0);
  reset(report_.rhs_evals, S, 0);
  reset(step_t0_, S, 0.0);
  reset(g_prev_, S * eta, 0.0);
  reset(g_now_, eta, 0.0);
  reset(x_dense_, static_cast<std::size_t>(b.shape().n_ode()), 0.0);
  reset(segments_, B, 0L);
  totals_ = {};
  active_.clear();
  for (int l = 0; l < b.lanes(); ++l)
    if (b.active(l)) active_.push_back(l);
}

void Simulator::run(LearnerBatch& b, BatchStepper& stepper, HitHandler& handler) {
  name_ = stepper.name();
  stepper.begin(b);
  prepare(b);
  start(b, stepper, active_);
  keep_active(b);
  while (!active_.empty()) {
    if (!exact_)
      for (int l : active_) step_t0_[static_cast<std::size_t>(l)] = b.t[static_cast<std::size_t>(l)];
    stepper.step(b, plan_, active_, report_);
    hits_.clear();
    for (int l : active_) settle(b, stepper, l);
    if (!hits_.empty()) {
      for (int l : hits_) ++segments_[static_cast<std::size_t>(l)];
      totals_.segments += static_cast<long>(hits_.size());
      handler.on_hits(b, hits_);
      start(b, stepper, hits_);
    }
    keep_active(b);
  }
}

void Simulator::keep_active(const LearnerBatch& b) {
  std::erase_if(active_, [&](int l) { return !b.active(l); });
}

// Plans the segments of `lanes` that are still active and lets the stepper begin them.
void Simulator::start(LearnerBatch& b, BatchStepper& s, std::span<const int> lanes) {
  live_.clear();
  for (int l : lanes)
    if (b.active(l) && plan_segment(b, l)) live_.push_back(l);
  if (live_.empty()) return;
  s.start_segments(b, plan_, live_, report_);
  for (int l : live_) account(b, l);
  if (exact_) return;
  const auto S = static_cast<std::size_t>(b.stride()), eta = static_cast<std::size_t>(b.shape().eta);
  for (int l : live_) lane_guards(b, l, &b.x[b.at(0, l)], S, &g_prev_[static_cast<std::size_t>(l) * eta]);
}

bool Simulator::plan_segment(LearnerBatch& b, int l) {
  const auto L = static_cast<std::size_t>(l);
  const double limit = b.params(l).max_segment_time;
  plan_.t0[L] = b.t[L];
  plan_.t_limit[L] = b.t[L] + limit;
  if (!exact_) {  // the crossing is found on the way; only the limit is known
    plan_.tau[L] = limit;
    plan_.t_end[L] = plan_.t_limit[L];
    plan_.boundary[L] = -1;
    return true;
  }
  const Crossing c = first_crossing(b, l, &b.u[b.at(0, l)], static_cast<std::size_t>(b.stride()));
  if (c.boundary < 0) {
    fail(b, l, LaneFailure::no_crossing_ahead);
    return false;
  }
  if (c.tau > limit) {
    fail(b, l, LaneFailure::beyond_max_segment_time);
    return false;
  }
  plan_.tau[L] = c.tau;
  plan_.t_end[L] = b.t[L] + c.tau;
  plan_.boundary[L] = c.boundary;
  return true;
}

// Books one lane's step: its work, then its failure, its crossing, or nothing.
void Simulator::settle(LearnerBatch& b, BatchStepper& s, int l) {
  const auto L = static_cast<std::size_t>(l);
  account(b, l);
  const StepEnd end = report_.end[L];
  if (end == StepEnd::rejected) return;
  if (end == StepEnd::failed) {
    fail(b, l, report_.failure[L], report_.failure_value[L], report_.failure_detail[L]);
    return;
  }
  if (end == StepEnd::crossed || (end == StepEnd::reached_end && plan_.boundary[L] >= 0)) {
    b.hit[L] = end == StepEnd::crossed ? report_.boundary[L] : plan_.boundary[L];
    hits_.push_back(l);
    return;
  }
  if (plan_.boundary[L] >= 0) return;  // exact segment, not there yet
  if (locate_crossing(b, s, l)) {
    hits_.push_back(l);
    return;
  }
  if (end == StepEnd::reached_end) fail(b, l, LaneFailure::beyond_max_segment_time);
}

// General flows: did a guard go from inside to outside over the last step? Then move the lane to
// the crossing on the step's dense output.
bool Simulator::locate_crossing(LearnerBatch& b, const BatchStepper& s, int l) {
  const auto L = static_cast<std::size_t>(l);
  const int eta = b.shape().eta, no = b.shape().n_ode();
  double* g0 = &g_prev_[L * static_cast<std::size_t>(eta)];
  lane_guards(b, l, &b.x[b.at(0, l)], static_cast<std::size_t>(b.stride()), g_now_.data());
  const auto state_at = [&](double theta, double* x) { s.dense_state(l, theta, x); };
  const StepCrossing c = crossing_in_step(lane_faces(b, l), g0, g_now_.data(), state_at, x_dense_.data(), kThetaTol);
  if (c.boundary < 0) {
    std::copy(g_now_.begin(), g_now_.end(), g0);
    return false;
  }
  if (c.theta < 1.0) {
    s.dense_state(l, c.theta, x_dense_.data());
    for (int r = 0; r < no; ++r) b.x[b.at(r, l)] = x_dense_[static_cast<std::size_t>(r)];
    b.t[L] = step_t0_[L] + c.theta * (b.t[L] - step_t0_[L]);
  }
  b.hit[L] = c.boundary;
  return true;
}

void Simulator::account(LearnerBatch& b, int l) {
  const auto L = static_cast<std::size_t>(l);
  b.steps[L] += report_.steps[L];
  b.rhs_evals[L] += report_.rhs_evals[L];
  totals_.steps += report_.steps[L];
  totals_.rhs_evals += report_.rhs_evals[L];
  report_.steps[L] = report_.rhs_evals[L] = 0;
}

void Simulator::fail(LearnerBatch& b, int l, LaneFailure why, double value, const std::string& detail) {
  b.fail_lane(l, failure_message(b, l, why, name_, plan_.t0[static_cast<std::size_t>(l)], value, detail));
}

// The one place a lane failure is worded: under which controller, and why. Not the lane: its
// position in a batch depends on --batch, and a learner's row must not (the row names the learner).
std::string failure_message(const LearnerBatch& b, int l, LaneFailure why, std::string_view integrator, double t0,
                            double value, const std::string& detail) {
  const auto L = static_cast<std::size_t>(l);
  std::ostringstream m;
  m << "controller " << b.xi[L] + 1 << ": ";
  switch (why) {
    case LaneFailure::no_crossing_ahead:
      m << "moves away from or along every boundary: no crossing ahead";
      break;
    case LaneFailure::beyond_max_segment_time:
      m << "no boundary crossing within max_segment_time=" << b.params(l).max_segment_time << " from t=" << t0;
      if (!detail.empty()) m << " (" << detail << ")";
      break;
    case LaneFailure::non_finite_state:
      m << "non-finite state in a " << integrator << " step at t=" << b.t[L];
      break;
    case LaneFailure::step_below_h_min:
      m << integrator << " step size " << value << " below h_min at t=" << b.t[L];
      break;
    case LaneFailure::too_many_steps:
      m << integrator << ": more than max_steps_per_segment steps in one segment";
      break;
    case LaneFailure::solver_error:
      m << integrator << ": " << detail;
      break;
  }
  return m.str();
}

}  // namespace hybridlearn
