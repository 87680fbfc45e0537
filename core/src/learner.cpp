#include "hybridlearn/core/learner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/tuning.hpp"

namespace hybridlearn {

namespace {
// d_i.(x - centre): where the lane's state is along face i's normal (its offset if on the face).
double position_along(const LearnerBatch& b, int lane, int i) {
  const int nI = b.shape().n_internal;
  double pos = 0.0;
  for (int j = 0; j < nI; ++j) pos += b.normals[b.at(i * nI + j, lane)] * (b.x[b.at(j, lane)] - b.centre[b.at(j, lane)]);
  return pos;
}
}  // namespace

Learner::Decision Learner::decide(LearnerBatch& b, int lane, int s, bool learning) {
  const LearnerParams& P = b.params(lane);
  const int k = b.shape().k, words = b.shape().words();
  const std::size_t S = static_cast<std::size_t>(b.stride());
  corners_.allow(b, lane, s);
  Decision d;
  if (P.exploration == ExplorationRule::per_pair) {
    double mx = 0.0;
    for_each_bit(&b.valid_bits[b.at(s * words, lane)], S, words,
                 [&](int a) { mx = std::max(mx, b.pair_variance(lane, s, a)); });
    d.sigma2 = mx;
  } else {
    d.sigma2 = b.value_variance(lane, s);
  }
  const bool exploit = !learning || d.sigma2 < P.sigma_th2 ||
                       (P.max_state_explorations > 0 && b.state_explores[b.at(s, lane)] >= P.max_state_explorations);
  const std::uint64_t* allowed = corners_.allowed();
  if (exploit) {
    d.explore = false;
    if (corners_.all_of_e()) {
      d.xi = b.varg[b.at(s, lane)];
      return d;
    }
    double best = -std::numeric_limits<double>::infinity();
    for_each_bit(allowed, 1, words, [&](int a) {
      const double v = b.q[b.pair_at(s * k + a, lane)];
      if (v > best) {  // ties: the lowest index
        best = v;
        d.xi = a;
      }
    });
    return d;
  }
  // Explore: draw an allowed controller with probability proportional to its pair variance.
  double total = 0.0;
  int count = 0, last = -1;
  for_each_bit(allowed, 1, words, [&](int a) {
    total += b.pair_variance(lane, s, a);
    ++count;
    last = a;
  });
  RngState r;
  for (int w = 0; w < 4; ++w) r.s[w] = b.rng[b.at(w, lane)];
  const double draw = rng_uniform(r);
  for (int w = 0; w < 4; ++w) b.rng[b.at(w, lane)] = r.s[w];
  d.explore = true;
  ++b.state_explores[b.at(s, lane)];
  d.xi = last;
  if (!(total > 0.0)) {  // every candidate has converged exactly: uniform
    const int target = std::min(count - 1, static_cast<int>(draw * count));
    int c = 0;
    for_each_bit(allowed, 1, words, [&](int a) {
      if (c++ == target) d.xi = a;
    });
    return d;
  }
  const double target = draw * total;
  double acc = 0.0;
  bool found = false;
  for_each_bit(allowed, 1, words, [&](int a) {
    if (found) return;
    acc += b.pair_variance(lane, s, a);
    if (target < acc) {
      d.xi = a;
      found = true;
    }
  });
  return d;
}

void Learner::begin_segment(LearnerBatch& b, int lane, int s, const Decision& d) {
  const int m = b.shape().n_input;
  const auto L = static_cast<std::size_t>(lane);
  b.beta[L] = s;
  b.xi[L] = d.xi;
  b.explored[L] = d.explore ? 1 : 0;
  for (int j = 0; j < m; ++j) b.u[b.at(j, lane)] = b.controllers[b.ctrl_at(d.xi, j, lane)];
  b.seg_t0[L] = b.t[L];
  b.seg_r0[L] = b.x[b.at(b.system().reward_row(), lane)];
}

void Learner::start(LearnerBatch& b) {
  for (int l = 0; l < b.lanes(); ++l)
    if (b.active(l)) begin_segment(b, l, 0, decide(b, l, 0, true));
}

void Learner::on_hits(LearnerBatch& b, std::span<const int> lanes) {
  if (control_ && !pausing_)
    pausing_ = (control_->now && control_->now->load(std::memory_order_relaxed)) ||
               (control_->interval_s > 0.0 && std::chrono::steady_clock::now() >= next_save_);
  const BatchShape& sh = b.shape();
  const int no = sh.n_ode(), m = sh.n_input, np = sh.n_params;
  const int nh = static_cast<int>(lanes.size());
  if (nh == 0) return;
  if (control_ && control_->hits) control_->hits->fetch_add(nh, std::memory_order_relaxed);
  // Rates at the crossings (one flow call for all of them): they give the probe's dR / dp. When
  // a compact call would cost as many blocks of lanes as the whole batch, the whole batch's flow
  // in place, without the gathers (a lane's rate is the same either way).
  const int S = b.stride();
  if (padded_lanes(nh) >= S) {
    hit_rates_.resize(static_cast<std::size_t>(no) * static_cast<std::size_t>(S));
    b.system().flow(S, S, b.x.data(), b.u.data(), np ? b.sys_params.data() : nullptr, hit_rates_.data());
    for (int l : lanes) process(b, l, hit_rates_.data() + l, static_cast<std::size_t>(S));
    return;
  }
  gather_x_.resize(static_cast<std::size_t>(no) * nh);
  gather_u_.resize(static_cast<std::size_t>(m) * nh);
  gather_p_.assign(static_cast<std::size_t>(std::max(1, np)) * nh, 0.0);
  rates_.resize(static_cast<std::size_t>(no) * nh);
  gather_lanes(b.x.data(), no, b.stride(), lanes, nh, gather_x_.data());
  gather_lanes(b.u.data(), m, b.stride(), lanes, nh, gather_u_.data());
  gather_lanes(b.sys_params.data(), np, b.stride(), lanes, nh, gather_p_.data());
  b.system().flow(nh, nh, gather_x_.data(), gather_u_.data(), np ? gather_p_.data() : nullptr, rates_.data());
  for (int c = 0; c < nh; ++c) process(b, lanes[static_cast<std::size_t>(c)], rates_.data() + c, static_cast<std::size_t>(nh));
}

bool cycle_repeats(const LearnerBatch& b, int lane, long last, long count, int p) {
  const int R = b.shape().cycle_window;
  for (long t = last; t > last - count; --t)
    if (t - p < 0 || b.cycle_ring[b.at(static_cast<int>(t % R), lane)] != b.cycle_ring[b.at(static_cast<int>((t - p) % R), lane)])
      return false;
  return true;
}

int cycle_period(const LearnerBatch& b, int lane, long last, int window) {
  // A period must repeat at least twice inside the window to count.
  const int pmax = std::min(b.shape().period, window / 2);
  for (int p = 1; p <= pmax; ++p)
    if (cycle_repeats(b, lane, last, window - p, p)) return p;
  return 0;
}

// A segment the learner cannot use fails the lane (its reason names what and when).
bool Learner::segment_ok(LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  const double t = b.t[L];
  for (int j = 0; j < b.shape().n_ode(); ++j)
    if (!std::isfinite(b.x[b.at(j, lane)])) {
      b.fail_lane(lane, "non-finite state component " + std::to_string(j + 1) + " at t=" + number_text(t, 17));
      return false;
    }
  const int i = b.hit[L];
  if (i < 0 || i >= b.shape().eta) {
    b.fail_lane(lane, "integrator reported no boundary crossing at t=" + number_text(t, 17));
    return false;
  }
  if (!(t - b.seg_t0[L] > 0.0)) {
    b.fail_lane(lane, "zero-duration segment ending at boundary " + std::to_string(i + 1) + " at t=" + number_text(t, 17));
    return false;
  }
  return true;
}

Learner::Hit Learner::read_hit(const LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  const LearnerParams& P = b.params(lane);
  Hit h{lane, b.hit[L] + 1, b.t[L], b.x[b.at(b.system().reward_row(), lane)], 0.0};
  const double T = h.t - b.seg_t0[L];
  h.reward = h.r - b.seg_r0[L];
  if (P.reward == RewardKind::segment_mean) h.reward /= T;
  else if (P.reward == RewardKind::segment_excess && b.seg_t0[L] > 0.0)
    h.reward -= (b.seg_r0[L] / b.seg_t0[L]) * T;
  return h;
}

void Learner::trace_hit(const LearnerBatch& b, const Hit& h, long hit_no, const Decision& d, bool evaluating) {
  if (!trace_ || !trace_->wants(h.lane)) return;
  const BatchShape& sh = b.shape();
  xrow_.resize(static_cast<std::size_t>(sh.n_internal + sh.n_external));
  for (int j = 0; j < sh.n_internal + sh.n_external; ++j) xrow_[static_cast<std::size_t>(j)] = b.x[b.at(j, h.lane)];
  TraceRow row;
  row.lane = h.lane;
  row.hit = hit_no;
  row.t = h.t;
  row.x = xrow_.data();
  row.n_internal = sh.n_internal;
  row.n_external = sh.n_external;
  row.reward = h.reward;
  row.beta = h.s_next;
  row.xi = d.xi + 1;
  row.sigma2 = d.sigma2;
  row.explore = d.explore;
  row.evaluating = evaluating;
  trace_->row(row);
}

void Learner::process(LearnerBatch& b, int lane, const double* rate, std::size_t rs) {
  if (!segment_ok(b, lane)) return;
  const Hit h = read_hit(b, lane);
  switch (b.phase[static_cast<std::size_t>(lane)]) {
    case LanePhase::evaluating: return evaluating_hit(b, h);
    case LanePhase::tuning: tuning_phase_hit(b, h); break;
    default: learning_hit(b, h, rate, rs);
  }
  pause_at_hit(b, lane);
}

Learner::Learner(TraceSink* trace, const TrainControl* control)
    : trace_(trace), control_(control) {
  if (control_) saved();
}


// On a copy of a paused lane: the frozen greedy evaluation from where the lane stands.
void Learner::begin_frozen_evaluation(LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  start_evaluation(b, Hit{lane, b.beta[L], b.t[L], b.x[b.at(b.system().reward_row(), lane)], 0.0});
  begin_segment(b, lane, b.beta[L], decide(b, lane, b.beta[L], false));
}


void Learner::start_evaluation(LearnerBatch& b, const Hit& h) {
  const auto L = static_cast<std::size_t>(h.lane);
  b.phase[L] = LanePhase::evaluating;
  b.eval_hits[L] = 0;
  b.eval_t0[L] = h.t;
  b.eval_r0[L] = h.r;
}

// Q and the boundaries frozen: the greedy policy's long-run rate over the measured hits.
void Learner::evaluating_hit(LearnerBatch& b, const Hit& h) {
  const auto L = static_cast<std::size_t>(h.lane);
  const LearnerParams& P = b.params(h.lane);
  const long e = ++b.eval_hits[L];
  if (e == P.eval_burn_in_hits) {
    b.eval_t0[L] = h.t;
    b.eval_r0[L] = h.r;
  }
  if (e >= P.eval_burn_in_hits + P.eval_hits) {
    b.fill_result(h.lane);
    b.results[L].greedy_rate = (h.r - b.eval_r0[L]) / (h.t - b.eval_t0[L]);
    if (P.evaluate_every > 0) b.results[L].hits_to_target = target_run(b, h.lane, b.results[L].greedy_rate);
    b.phase[L] = LanePhase::done;
    trace_hit(b, h, b.hits[L] + e, Decision{b.xi[L], false, 0.0}, true);
    return;
  }
  const Decision d = decide(b, h.lane, h.s_next, false);
  trace_hit(b, h, b.hits[L] + e, d, true);
  begin_segment(b, h.lane, h.s_next, d);
}

// Q is frozen; the cycle's parameters are tuned (core/src/tuning.cpp) before the next decision.
void Learner::tuning_phase_hit(LearnerBatch& b, const Hit& h) {
  const auto L = static_cast<std::size_t>(h.lane);
  const LearnerParams& P = b.params(h.lane);
  const long n = ++b.hits[L];
  check_steady(b, h, n);
  observe_rate_window(b, h, n);
  tuning_hit(b, h.lane);
  const bool budget_spent = n - b.converged_at[L] >= P.converge_window + P.post_convergence_hits || n >= P.max_hits;
  const bool evaluate = budget_spent && tuning_finish(b, h.lane);
  const Decision d = decide(b, h.lane, h.s_next, false);
  b.cycle_ring[b.at(static_cast<int>(n % b.shape().cycle_window), h.lane)] = h.s_next * b.shape().k + d.xi;
  if (evaluate) start_evaluation(b, h);
  trace_hit(b, h, n, d, false);
  begin_segment(b, h.lane, h.s_next, d);
}

// Update (10) for the pair that produced this segment.
void Learner::update_q(LearnerBatch& b, const Hit& h) {
  const auto L = static_cast<std::size_t>(h.lane);
  const LearnerParams& P = b.params(h.lane);
  const int s = b.beta[L], a = b.xi[L], pair = s * b.shape().k + a;
  const double qsa = b.q[b.pair_at(pair, h.lane)];
  const std::int32_t cnt = b.q_count[b.pair_at(pair, h.lane)];
  const double alpha = P.alpha_decay > 0.0 ? P.alpha / (1.0 + cnt / P.alpha_decay) : P.alpha;
  b.learn_q(h.lane, s, a, qsa + alpha * (h.reward + P.gamma * b.vmax[b.at(h.s_next, h.lane)] - qsa));
}

// A boundary never moves past the state: an inward step waits (pending) until the state has left
// that face, and is then applied at most up to the state's own position. Otherwise the state
// would sit outside D-bar, and at the next corner no controller could leave every face it is
// outside of. Applies the pending moves of every face but the one just hit.
void Learner::apply_pending_steps(LearnerBatch& b, int lane, int hit_face) {
  for (int j = 0; j < b.shape().eta; ++j) {
    double& pend = b.pending_step[b.at(j, lane)];
    if (j == hit_face || pend == 0.0) continue;
    double& h = b.offsets[b.at(j, lane)];
    h = std::max({h + pend, position_along(b, lane, j), b.offset_min[b.at(j, lane)]});
    pend = 0.0;
  }
}

// Boundary ascent (Section III-B) on the boundary just hit, from the rates at the crossing.
double settled_step_size(const LearnerParams& p, long hits, long steady_at) {
  if (p.settle_hits <= 0 || steady_at < 0) return p.c;
  const double tau = static_cast<double>(p.settle_hits);
  return p.c * tau / (tau + static_cast<double>(std::max(0L, hits - steady_at)));
}

void Learner::boundary_ascent(LearnerBatch& b, int lane, const double* rate, std::size_t rs) {
  const LearnerParams& P = b.params(lane);
  const int i = b.hit[static_cast<std::size_t>(lane)], nI = b.shape().n_internal;
  apply_pending_steps(b, lane, i);
  RngState rng;
  for (int w = 0; w < 4; ++w) rng.s[w] = b.rng[b.at(w, lane)];
  const double sign = rng_uniform(rng) < 0.5 ? -1.0 : 1.0;
  for (int w = 0; w < 4; ++w) b.rng[b.at(w, lane)] = rng.s[w];
  const double dp = sign * P.delta_p;
  double gdot = 0.0;  // d g_i / dt at the crossing: how fast the state meets the boundary
  for (int j = 0; j < nI; ++j) gdot += b.normals[b.at(i * nI + j, lane)] * rate[static_cast<std::size_t>(j) * rs];
  if (!(gdot > 1e-12)) return;
  // Had boundary i stood dp further out, the segment would have flown dp / gdot longer and
  // gathered R * dp / gdot more reward: dR. (First order in dp; exact for Brockett.)
  const double dR = rate[static_cast<std::size_t>(b.system().reward_row()) * rs] * dp / gdot;
  const double c = settled_step_size(P, b.hits[static_cast<std::size_t>(lane)], b.steady_at[static_cast<std::size_t>(lane)]);
  double step = P.step == BoundaryStep::literal ? c * dR / dp : c * dR * sign;
  // The local step trusts the finite difference only within the probe: |step| <= |dp|.
  if (P.step == BoundaryStep::local) step = std::clamp(step, -P.delta_p, P.delta_p);
  double& h = b.offsets[b.at(i, lane)];
  if (step >= 0.0) {
    h = std::min(h + step, b.offset_max[b.at(i, lane)]);
  } else {
    double& pend = b.pending_step[b.at(i, lane)];
    pend = std::max(pend + step, b.offset_min[b.at(i, lane)] - h);
  }
}

long observe_steady(SteadyWindow& w, long n, double t, double r, long explore_hits, long window) {
  if (window <= 0 || n % window != 0) return w.steady_at;
  const double rate = t > w.t0 ? (r - w.r0) / (t - w.t0) : 0.0;
  const bool quiet = static_cast<double>(explore_hits - w.explore0) <= kSteadyExploreFraction * static_cast<double>(window);
  const bool agree = quiet && rate > 0.0 && w.prev_rate > 0.0 &&
                     std::abs(rate - w.prev_rate) <= kSteadyTolerance * std::max(rate, w.prev_rate);
  if (w.steady_at < 0 && agree) w.steady_at = n - 2 * window;
  w.prev_rate = quiet ? rate : 0.0;
  w.t0 = t;
  w.r0 = r;
  w.explore0 = explore_hits;
  return w.steady_at;
}

// The steady check on the lane's buffers (learning and tuning hits alike: every hit counts).
void Learner::check_steady(LearnerBatch& b, const Hit& h, long n) {
  const auto L = static_cast<std::size_t>(h.lane);
  SteadyWindow w{b.win_t0[L], b.win_r0[L], b.win_explore0[L], b.win_prev_rate[L], b.steady_at[L]};
  observe_steady(w, n, h.t, h.r, b.explore_hits[L], b.params(h.lane).converge_window);
  b.win_t0[L] = w.t0;
  b.win_r0[L] = w.r0;
  b.win_explore0[L] = w.explore0;
  b.win_prev_rate[L] = w.prev_rate;
  b.steady_at[L] = w.steady_at;
}

// The windows of rate_window learning hits (aligned at its multiples) behind best_window_rate and
// low_window_after_steady; a window counts for the latter when it starts once the lane is steady.
void Learner::observe_rate_window(LearnerBatch& b, const Hit& h, long n) {
  const auto L = static_cast<std::size_t>(h.lane);
  const long w = b.params(h.lane).rate_window;
  if (n % w != 0) return;
  const double rate = h.t > b.rwin_t0[L] ? (h.r - b.rwin_r0[L]) / (h.t - b.rwin_t0[L]) : 0.0;
  if (rate > b.best_window[L] && b.params(h.lane).keep_best) {
    const int pairs = b.shape().pairs(), eta = b.shape().eta;
    std::copy_n(&b.q[b.pair_at(0, h.lane)], pairs, &b.best_q[b.pair_at(0, h.lane)]);
    for (int i = 0; i < eta; ++i) b.best_offsets[b.at(i, h.lane)] = b.offsets[b.at(i, h.lane)];
  }
  b.best_window[L] = std::max(b.best_window[L], rate);
  if (b.steady_at[L] >= 0 && n - w >= b.steady_at[L]) b.low_after_steady[L] = std::min(b.low_after_steady[L], rate);
  b.rwin_t0[L] = h.t;
  b.rwin_r0[L] = h.r;
}

// keep_best, at the end of learning: Q and the offsets of the best window come back. A boundary
// never passes the state (as for a pending step): a face whose best offset lies on the state's far
// side keeps its current offset. (Put at the state instead, the state starts the evaluation on the
// face, and a controller that leaves through it ends a zero-duration segment: the lane failed.)
void Learner::restore_best(LearnerBatch& b, int lane) {
  if (!b.params(lane).keep_best || !std::isfinite(b.best_window[static_cast<std::size_t>(lane)])) return;
  const BatchShape& sh = b.shape();
  for (int s = 0; s < sh.states(); ++s)
    for (int a = 0; a < sh.k; ++a)
      if (b.is_valid(lane, s, a)) b.set_q(lane, s, a, b.best_q[b.pair_at(s * sh.k + a, lane)]);
  for (int i = 0; i < sh.eta; ++i) {
    const double best = b.best_offsets[b.at(i, lane)];
    if (best > position_along(b, lane, i)) b.offsets[b.at(i, lane)] = best;
    b.pending_step[b.at(i, lane)] = 0.0;
  }
}

void Learner::learning_hit(LearnerBatch& b, const Hit& h, const double* rate, std::size_t rs) {
  const auto L = static_cast<std::size_t>(h.lane);
  const LearnerParams& P = b.params(h.lane);
  update_q(b, h);
  if (P.step != BoundaryStep::frozen) boundary_ascent(b, h.lane, rate, rs);
  const long n = ++b.hits[L];
  if (b.explored[L]) ++b.explore_hits[L];
  check_steady(b, h, n);
  observe_rate_window(b, h, n);
  Decision d = decide(b, h.lane, h.s_next, true);
  b.streak[L] = d.explore ? 0 : b.streak[L] + 1;
  b.cycle_ring[b.at(static_cast<int>(n % b.shape().cycle_window), h.lane)] = h.s_next * b.shape().k + d.xi;
  if (start_tuning_if_due(b, h, n)) {
    trace_hit(b, h, n, d, false);
    begin_segment(b, h.lane, h.s_next, d);
    return;
  }
  const bool done_learning =
      (b.converged_at[L] >= 0 && n - b.converged_at[L] >= P.converge_window + P.post_convergence_hits) ||
      n >= P.max_hits;
  if (done_learning) {
    restore_best(b, h.lane);
    start_evaluation(b, h);
    d = decide(b, h.lane, h.s_next, false);
  }
  trace_hit(b, h, n, d, false);
  begin_segment(b, h.lane, h.s_next, d);
}

// Convergence, then (modes oriented / adaptive) the start of tuning. The limit cycle is checked
// only once the exploit streak is a full window long (O(window * p) then, nothing per hit
// before). Returns true when the lane has begun tuning.
bool Learner::start_tuning_if_due(LearnerBatch& b, const Hit& h, long n) {
  const auto L = static_cast<std::size_t>(h.lane);
  const LearnerParams& P = b.params(h.lane);
  if (b.streak[L] < P.converge_window) return false;
  int period = 0;
  if (b.converged_at[L] < 0) {
    period = cycle_period(b, h.lane, n, P.converge_window);
    if (period > 0) b.converged_at[L] = n - b.streak[L];
  }
  const long since = n - b.converged_at[L];
  const bool due = tuning_enabled(P) && b.converged_at[L] >= 0 && since >= P.converge_window + P.tune_after_hits &&
                   since < P.converge_window + P.post_convergence_hits && n < P.max_hits;
  if (!due) return false;
  // Tune the cycle the learner exploits now (its period, as at convergence) for the rest of the budget.
  if (period == 0) period = cycle_period(b, h.lane, n, P.converge_window);
  if (period == 0) return false;
  begin_tuning(b, h.lane, period);
  return true;
}

}  // namespace hybridlearn
