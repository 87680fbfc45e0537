#include "hybridlearn/core/batch.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "hybridlearn/core/error.hpp"

namespace hybridlearn {

void gather_lanes(const double* src, int rows, int stride, std::span<const int> lanes, int columns, double* dst) {
  const int n = static_cast<int>(lanes.size());
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c)
      dst[static_cast<std::size_t>(r) * columns + c] =
          src[static_cast<std::size_t>(r) * stride + lanes[static_cast<std::size_t>(std::min(c, n - 1))]];
}

LearnerBatch::LearnerBatch(const std::vector<LearningProblem>& problems, const std::vector<LearnerParams>& params,
                           const std::vector<std::uint64_t>& seeds)
    : params_(params) {
  if (problems.empty()) throw ValidationError("batch", "needs at least one learner");
  if (params.size() != problems.size() || seeds.size() != problems.size())
    throw ValidationError("batch", "problems, params and seeds must have one entry per learner");
  system_ = problems.front().system;
  if (!system_) throw ValidationError("learner 1", "has no system");
  lanes_ = static_cast<int>(problems.size());
  stride_ = padded_lanes(lanes_);
  const HybridSystem& s = *system_;
  shape_.n_internal = s.n_internal();
  shape_.n_external = s.n_external();
  shape_.n_input = s.n_input();
  shape_.n_params = s.n_params();
  shape_.eta = problems.front().boundaries.size();
  shape_.k = problems.front().controllers.size();
  shape_.window = params.front().sigma_n2;
  int period = 0;
  for (const auto& p : params) period = std::max(period, p.max_cycle_period ? p.max_cycle_period : 2 * shape_.eta);
  shape_.period = period;
  int window = 2;
  for (const auto& p : params) window = std::max(window, p.converge_window);
  // Cycle tuning checks that a measured window repeats the cycle: it needs measure + 1 cycles of codes.
  for (const auto& p : params)
    if (tuning_enabled(p)) window = std::max(window, (p.tune_measure_cycles + 1) * period);
  shape_.cycle_window = window;

  std::vector<ValidSets> valid_sets;
  valid_sets.reserve(problems.size());
  for (int l = 0; l < lanes_; ++l) {
    const std::string who = "learner " + std::to_string(l + 1);
    try {
      validate_params(params[static_cast<std::size_t>(l)]);
      if (problems[static_cast<std::size_t>(l)].system != system_)
        throw ValidationError("system", "every learner of a batch must share one system object");
      valid_sets.push_back(validate_problem(problems[static_cast<std::size_t>(l)]));
    } catch (const ValidationError& e) {
      throw ValidationError(who + ": " + e.culprit(), e.reason());
    }
    const auto& p = problems[static_cast<std::size_t>(l)];
    if (p.boundaries.size() != shape_.eta || p.controllers.size() != shape_.k)
      throw ValidationError(who, "every learner of a batch needs the same eta and k");
    const LearnerParams& lp = params[static_cast<std::size_t>(l)];
    if ((lp.learn_orientation || lp.learn_controllers) &&
        !(system_->internal_rate_is_input() && shape_.n_internal == 2 && shape_.n_input == 2))
      throw ValidationError(who + ": " + (lp.learn_orientation ? "learn_orientation" : "learn_controllers"),
                            "needs a planar x_I with f_I = u (n_I = m = 2), as Brockett's system; system '" +
                                std::string(system_->name()) + "' is not");
    if (params[static_cast<std::size_t>(l)].sigma_n2 != shape_.window)
      throw ValidationError(who + ": sigma_n2", "every learner of a batch needs the same window length");
  }

  const auto S = static_cast<std::size_t>(stride_);
  const auto n_ode = static_cast<std::size_t>(shape_.n_ode()), nI = static_cast<std::size_t>(shape_.n_internal),
             m = static_cast<std::size_t>(shape_.n_input), eta = static_cast<std::size_t>(shape_.eta),
             k = static_cast<std::size_t>(shape_.k), W = static_cast<std::size_t>(shape_.window),
             P = static_cast<std::size_t>(shape_.period);
  (void)P;
  x.assign(n_ode * S, 0.0);
  t.assign(S, 0.0);
  u.assign(m * S, 0.0);
  sys_params.assign(std::max<std::size_t>(1, static_cast<std::size_t>(shape_.n_params)) * S, 0.0);
  hit.assign(S, -1);
  seg_t0.assign(S, 0.0);
  seg_r0.assign(S, 0.0);
  controllers.assign(k * m * S, 0.0);
  normals.assign(eta * nI * S, 0.0);
  centre.assign(nI * S, 0.0);
  offsets.assign(eta * S, 0.0);
  offset_min.assign(eta * S, 0.0);
  offset_max.assign(eta * S, 0.0);
  pending_step.assign(eta * S, 0.0);
  valid.assign((eta + 1) * k * S, 0);
  const auto words = static_cast<std::size_t>(shape_.words());
  valid_bits.assign((eta + 1) * words * S, 0);
  inward_bits.assign(eta * words * S, 0);
  vmax.assign((eta + 1) * S, 0.0);
  varg.assign((eta + 1) * S, 0);
  undertried.assign((eta + 1) * S, 0);
  pair_var.assign((eta + 1) * k * S, 0.0);
  corner_eps.assign(S, 0.0);
  q.assign((eta + 1) * k * S, 0.0);
  q_hist.assign((eta + 1) * k * W * S, 0.0);
  q_count.assign((eta + 1) * k * S, 0);
  v_hist.assign((eta + 1) * W * S, 0.0);
  v_count.assign((eta + 1) * S, 0);
  beta.assign(S, 0);
  xi.assign(S, 0);
  rng.assign(4 * S, 0);
  phase.assign(S, LanePhase::done);  // padding lanes are never active
  explored.assign(S, 0);
  hits.assign(S, 0);
  explore_hits.assign(S, 0);
  streak.assign(S, 0);
  converged_at.assign(S, -1);
  cycle_ring.assign(static_cast<std::size_t>(shape_.cycle_window) * S, -1);
  eval_hits.assign(S, 0);
  eval_t0.assign(S, 0.0);
  eval_r0.assign(S, 0.0);
  steps.assign(S, 0);
  rhs_evals.assign(S, 0);
  corner_fallbacks.assign(S, 0);
  tune_period.assign(S, 0);
  tune_state.assign(S, 0);
  tune_param.assign(S, -1);
  tune_cursor.assign(S, 0);
  tune_pend.assign(S, -1);
  tune_count.assign(S, 0);
  tune_wait.assign(S, 0);
  tune_t0.assign(S, 0.0);
  tune_r0.assign(S, 0.0);
  tune_base.assign(S, 0.0);
  tune_saved.assign(static_cast<std::size_t>(tune_rows()) * S, 0.0);
  tune_pend_val.assign(static_cast<std::size_t>(tune_rows()) * S, 0.0);
  tune_delta.assign((2 * eta + k) * S, 0.0);
  tune_trials.assign(S, 0);
  tune_accepted.assign(S, 0);
  tune_dirty.assign(S, 0);
  tune_start.assign(S, -1);
  tune_snap.assign(2 * nI * S, 0.0);
  tune_e1.assign(S, 0.0);
  tune_member.assign((eta + k) * S, 0);
  results.assign(static_cast<std::size_t>(lanes_), LaneResult{});
  for (int l = 0; l < lanes_; ++l)
    load_lane(l, problems[static_cast<std::size_t>(l)], valid_sets[static_cast<std::size_t>(l)],
              seeds[static_cast<std::size_t>(l)]);
  // Axis-aligned boundaries shared by every lane?
  const Eigen::MatrixXd& N0 = problems.front().boundaries.normals;
  bool axis = true;
  for (const auto& p : problems) axis = axis && p.boundaries.normals == N0;
  for (const auto& p : params) axis = axis && !p.learn_orientation;  // normals will change per lane
  std::vector<int> idx(static_cast<std::size_t>(shape_.eta), -1);
  std::vector<double> sgn(static_cast<std::size_t>(shape_.eta), 0.0);
  for (int i = 0; i < shape_.eta && axis; ++i) {
    int nz = 0;
    for (int j = 0; j < shape_.n_internal; ++j)
      if (N0(i, j) != 0.0) {
        ++nz;
        idx[static_cast<std::size_t>(i)] = j;
        sgn[static_cast<std::size_t>(i)] = N0(i, j);
      }
    axis = nz == 1 && std::abs(sgn[static_cast<std::size_t>(i)]) == 1.0;
  }
  if (axis) {
    axis_index_ = std::move(idx);
    axis_sign_ = std::move(sgn);
  }
}

void LearnerBatch::load_lane(int l, const LearningProblem& p, const ValidSets& vs, std::uint64_t seed) {
  const int nI = shape_.n_internal, m = shape_.n_input, eta = shape_.eta, k = shape_.k;
  for (int j = 0; j < shape_.n_internal + shape_.n_external; ++j) x[at(j, l)] = p.initial_state[j];
  x[at(shape_.n_internal + shape_.n_external, l)] = 0.0;
  for (int j = 0; j < shape_.n_params; ++j) sys_params[at(j, l)] = p.params[j];
  for (int a = 0; a < k; ++a)
    for (int j = 0; j < m; ++j) controllers[at(a * m + j, l)] = p.controllers.inputs(a, j);
  for (int i = 0; i < eta; ++i) {
    for (int j = 0; j < nI; ++j) normals[at(i * nI + j, l)] = p.boundaries.normals(i, j);
    offsets[at(i, l)] = p.boundaries.offsets[i];
    offset_min[at(i, l)] = p.boundaries.offset_min[i];
    offset_max[at(i, l)] = p.boundaries.offset_max[i];
  }
  for (int j = 0; j < nI; ++j) centre[at(j, l)] = p.boundaries.centre[j];
  const int words = shape_.words();
  for (int s = 0; s <= eta; ++s) {
    int count = 0, first = -1;
    for (int a = 0; a < k; ++a) {
      const bool v = vs.valid(s, a);
      valid[at(s * k + a, l)] = v ? 1 : 0;
      if (v) {
        valid_bits[at(s * words + a / 64, l)] |= std::uint64_t{1} << (a % 64);
        ++count;
        if (first < 0) first = a;
      }
      pair_var[at(s * k + a, l)] = params_[static_cast<std::size_t>(l)].sigma_inf2;
    }
    undertried[at(s, l)] = count;
    varg[at(s, l)] = first;  // every Q is 0: the lowest valid index is the argmax
  }
  if (p.system->internal_rate_is_input())
    for (int i = 0; i < eta; ++i)
      for (int a = 0; a < k; ++a)
        if (p.boundaries.normals.row(i).dot(p.controllers.inputs.row(a)) < 0.0)
          inward_bits[at(i * words + a / 64, l)] |= std::uint64_t{1} << (a % 64);
  const double width = (p.system->upper() - p.system->lower()).maxCoeff();
  corner_eps[static_cast<std::size_t>(l)] = params_[static_cast<std::size_t>(l)].corner_eps * width;
  const RngState r = rng_seed(seed, RngStream::learner);
  for (int w = 0; w < 4; ++w) rng[at(w, l)] = r.s[w];
  phase[static_cast<std::size_t>(l)] = LanePhase::learning;
  results[static_cast<std::size_t>(l)].seed = seed;
}

int LearnerBatch::active_count() const noexcept {
  int c = 0;
  for (int l = 0; l < lanes_; ++l) c += active(l) ? 1 : 0;
  return c;
}

void LearnerBatch::fail_lane(int lane, std::string reason) {
  auto& r = results[static_cast<std::size_t>(lane)];
  r.failed = true;
  r.failure = std::move(reason);
  r.learning_hits = hits[static_cast<std::size_t>(lane)];
  r.explore_hits = explore_hits[static_cast<std::size_t>(lane)];
  r.sim_time = t[static_cast<std::size_t>(lane)];
  r.integrator_steps = steps[static_cast<std::size_t>(lane)];
  r.rhs_evals = rhs_evals[static_cast<std::size_t>(lane)];
  r.corner_fallbacks = corner_fallbacks[static_cast<std::size_t>(lane)];
  r.tune_trials = tune_trials[static_cast<std::size_t>(lane)];
  r.tune_accepted = tune_accepted[static_cast<std::size_t>(lane)];
  r.converged = converged_at[static_cast<std::size_t>(lane)] >= 0;
  r.iterations = converged_at[static_cast<std::size_t>(lane)];
  phase[static_cast<std::size_t>(lane)] = LanePhase::failed;
}

}  // namespace hybridlearn
