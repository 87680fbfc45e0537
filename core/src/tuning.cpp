#include "hybridlearn/core/tuning.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/core/polytope.hpp"

namespace hybridlearn {

namespace {

enum Kind { offset_kind, angle_kind, controller_kind };

Kind kind_of(const LearnerBatch& b, int id) {
  const int eta = b.shape().eta;
  return id < eta ? offset_kind : id < 2 * eta ? angle_kind : controller_kind;
}
int index_of(const LearnerBatch& b, int id) {
  const int eta = b.shape().eta;
  return id < eta ? id : id < 2 * eta ? id - eta : id - 2 * eta;
}
int n_params(const LearnerBatch& b) { return 2 * b.shape().eta + b.shape().k; }
int cycle_len(const LearnerBatch& b, int lane, int cycles) {
  return cycles * b.tune.period[static_cast<std::size_t>(lane)];
}

bool enabled(const LearnerBatch& b, int lane, int id) {
  const LearnerParams& P = b.params(lane);
  switch (kind_of(b, id)) {
    case offset_kind: return P.tune_offsets;
    case angle_kind: return P.learn_orientation;
    case controller_kind: return P.learn_controllers;
  }
  return false;
}
bool member(const LearnerBatch& b, int lane, int id) {
  const int eta = b.shape().eta;
  const int row = kind_of(b, id) == controller_kind ? eta + index_of(b, id) : index_of(b, id);
  return b.tune.member[b.at(row, lane)] != 0;
}

// The parameter's value: an offset (1 row), a normal (n_I rows) or a controller (m rows).
int rows_of(const LearnerBatch& b, int id) {
  const Kind kd = kind_of(b, id);
  return kd == offset_kind ? 1 : kd == angle_kind ? b.shape().n_internal : b.shape().n_input;
}
double* slot(LearnerBatch& b, int lane, int id, int j) {
  const int i = index_of(b, id);
  switch (kind_of(b, id)) {
    case offset_kind: return &b.offsets[b.at(i, lane)];
    case angle_kind: return &b.normals[b.at(i * b.shape().n_internal + j, lane)];
    case controller_kind: return &b.controllers[b.ctrl_at(i, j, lane)];
  }
  return nullptr;
}
void read(LearnerBatch& b, int lane, int id, AlignedVector<double>& dst) {
  for (int j = 0; j < rows_of(b, id); ++j) dst[b.at(j, lane)] = *slot(b, lane, id, j);
}

// The value of `id` moved by sign * step from its base value (tune_saved): an offset shifts, a
// normal or a controller rotates in the plane. Returns false when the move is clamped to nothing.
bool propose(LearnerBatch& b, int lane, int id, double sign, double* out) {
  const double step = sign * b.tune.delta[b.at(id, lane)];
  const double* base = &b.tune.saved[b.at(0, lane)];
  const std::size_t S = static_cast<std::size_t>(b.stride());
  if (kind_of(b, id) == offset_kind) {
    const double lo = b.offset_min[b.at(index_of(b, id), lane)];
    out[0] = std::max(lo, base[0] + step);
    return out[0] != base[0];
  }
  const double c = std::cos(step), s = std::sin(step), v0 = base[0], v1 = base[S];
  out[0] = c * v0 - s * v1;
  out[1] = s * v0 + c * v1;
  return true;
}

// Does the lane stay well-formed with `vals` written into `id`? D-bar non-empty, bounded and
// inside the box; every boundary with a valid controller. The lane is left unchanged.
bool feasible(LearnerBatch& b, int lane, int id, const double* vals) {
  const int r = rows_of(b, id);
  double old[8];
  for (int j = 0; j < r; ++j) {
    old[j] = *slot(b, lane, id, j);
    *slot(b, lane, id, j) = vals[j];
  }
  bool ok = kind_of(b, id) == controller_kind || dbar_inside_box(b, lane);
  if (ok && kind_of(b, id) != offset_kind) {
    std::vector<std::uint64_t> bits(static_cast<std::size_t>(b.shape().words()));
    for (int i = 0; i < b.shape().eta && ok; ++i) ok = inward_controllers(b, lane, i, bits.data(), 1);
  }
  for (int j = 0; j < r; ++j) *slot(b, lane, id, j) = old[j];
  return ok;
}

// A boundary change is applied only at a hit of another boundary, and only if the state is then
// strictly inside the changed boundary (it never ends up outside D-bar). Controller changes are
// always safe at a hit: the next segment's controller is chosen after them.
bool safe_now(const LearnerBatch& b, int lane, int id, const double* vals) {
  if (kind_of(b, id) == controller_kind) return true;
  const int i = index_of(b, id), nI = b.shape().n_internal;
  if (b.hit[static_cast<std::size_t>(lane)] == i) return false;
  const std::size_t S = static_cast<std::size_t>(b.stride());
  double g = 0.0;
  for (int j = 0; j < nI; ++j) {
    const double d = kind_of(b, id) == angle_kind ? vals[static_cast<std::size_t>(j) * S] : b.normals[b.at(i * nI + j, lane)];
    g += d * (b.x[b.at(j, lane)] - b.centre[b.at(j, lane)]);
  }
  const double h = kind_of(b, id) == offset_kind ? vals[0] : b.offsets[b.at(i, lane)];
  const double width = (b.system().upper() - b.system().lower()).maxCoeff();
  return g - h < -1e-9 * width;
}

void write(LearnerBatch& b, int lane, int id, const double* vals, std::size_t vstride) {
  for (int j = 0; j < rows_of(b, id); ++j) *slot(b, lane, id, j) = vals[static_cast<std::size_t>(j) * vstride];
  if (kind_of(b, id) != offset_kind) b.rebuild_caches(lane);  // E(beta) follows the new normal / controller
}

// Boundaries and controllers used by the last `p` decisions (codes beta * k + xi in the ring).
void record_members(LearnerBatch& b, int lane) {
  const int eta = b.shape().eta, k = b.shape().k, R = b.shape().cycle_window;
  const int p = b.tune.period[static_cast<std::size_t>(lane)];
  for (int r = 0; r < eta + k; ++r) b.tune.member[b.at(r, lane)] = 0;
  const long n = b.hits[static_cast<std::size_t>(lane)];
  for (long t = n - 1; t >= n - p && t >= 0; --t) {
    const int code = b.cycle_ring[b.at(static_cast<int>(t % R), lane)];
    if (code < 0) continue;
    const int s = code / k, a = code % k;
    if (s >= 1) b.tune.member[b.at(s - 1, lane)] = 1;
    b.tune.member[b.at(eta + a, lane)] = 1;
  }
}

// The last `M` decisions (the current hit's is not yet recorded) repeat with the cycle's period.
bool periodic_window(const LearnerBatch& b, int lane, long M) {
  const auto L = static_cast<std::size_t>(lane);
  return cycle_repeats(b, lane, b.hits[L] - 1, M, b.tune.period[L]);
}

void set_pending(LearnerBatch& b, int lane, int id, const double* vals) {
  for (int j = 0; j < rows_of(b, id); ++j) b.tune.pend_val[b.at(j, lane)] = vals[j];
  b.tune.pend[static_cast<std::size_t>(lane)] = id;
  b.tune.wait[static_cast<std::size_t>(lane)] = 0;
}
void set_pending_revert(LearnerBatch& b, int lane) {
  const int id = b.tune.param[static_cast<std::size_t>(lane)];
  double v[8];
  for (int j = 0; j < rows_of(b, id); ++j) v[j] = b.tune.saved[b.at(j, lane)];
  set_pending(b, lane, id, v);
}

// Starts the next trial from the cursor: the first parameter that is enabled, on the cycle, with
// a step above the minimum and a feasible move (+ first, then -). Infeasible both ways: its step
// halves. Nothing eligible: idle.
void next_trial(LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  const LearnerParams& P = b.params(lane);
  const int T = n_params(b);
  double vals[8];
  for (int c = 0; c < T; ++c) {
    const int id = (b.tune.cursor[L] + c) % T;
    if (!enabled(b, lane, id) || !member(b, lane, id)) continue;
    while (b.tune.delta[b.at(id, lane)] >= P.tune_min_step) {
      b.tune.param[L] = id;
      read(b, lane, id, b.tune.saved);
      for (double sign : {1.0, -1.0}) {
        if (propose(b, lane, id, sign, vals) && feasible(b, lane, id, vals)) {
          b.tune.state[L] = sign > 0 ? tune_plus : tune_minus;
          b.tune.cursor[L] = id;
          ++b.tune.trials[L];
          set_pending(b, lane, id, vals);
          return;
        }
      }
      b.tune.delta[b.at(id, lane)] *= 0.5;
    }
  }
  b.tune.state[L] = tune_idle;
}

bool try_apply(LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  const int id = b.tune.pend[L];
  const double* v = &b.tune.pend_val[b.at(0, lane)];
  if (!safe_now(b, lane, id, v)) return false;
  write(b, lane, id, v, static_cast<std::size_t>(b.stride()));
  b.tune.pend[L] = -1;
  b.tune.count[L] = 0;
  // A trial leaves the base values; a revert (or the final one) returns to them.
  const std::int32_t st = b.tune.state[L];
  b.tune.dirty[L] = st == tune_plus || st == tune_minus ? 1 : 0;
  return true;
}

}  // namespace

bool dbar_inside_box(const LearnerBatch& b, int lane) {
  const int eta = b.shape().eta, n = b.shape().n_internal;
  Eigen::MatrixXd A(eta, n);
  Eigen::VectorXd rhs(eta);
  for (int i = 0; i < eta; ++i) {
    double dc = 0.0;
    for (int j = 0; j < n; ++j) {
      A(i, j) = b.normals[b.at(i * n + j, lane)];
      dc += A(i, j) * b.centre[b.at(j, lane)];
    }
    rhs[i] = b.offsets[b.at(i, lane)] + dc;
  }
  const Eigen::VectorXd& lo = b.system().lower();
  const Eigen::VectorXd& hi = b.system().upper();
  const double width = (hi - lo).maxCoeff();
  return holds_ball(A, rhs, width, 1e-9 * width) && first_box_exit(A, rhs, lo, hi, 1e-9 * width).axis < 0;
}

void begin_tuning(LearnerBatch& b, int lane, int period) {
  const auto L = static_cast<std::size_t>(lane);
  const LearnerParams& P = b.params(lane);
  b.phase[L] = LanePhase::tuning;
  b.tune.start[L] = b.hits[L];
  b.tune.period[L] = period;
  for (int id = 0; id < n_params(b); ++id) b.tune.delta[b.at(id, lane)] = P.tune_step;
  record_members(b, lane);
  b.tune.state[L] = tune_base;
  b.tune.pend[L] = -1;
  b.tune.count[L] = 0;
  b.tune.cursor[L] = 0;
  b.tune.dirty[L] = 0;
}

namespace {

// A change that finds no safe hit in 8 cycles is given up: an untried trial counts as a failure;
// a revert that cannot land makes the current values the base (re-measured).
void give_up_pending(LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  std::int32_t& st = b.tune.state[L];
  b.tune.pend[L] = -1;
  b.tune.count[L] = 0;
  if (st == tune_plus || st == tune_minus) {
    if (b.tune.dirty[L]) {
      set_pending_revert(b, lane);
      st = tune_revert;
    } else {
      b.tune.delta[b.at(b.tune.param[L], lane)] *= 0.5;
      next_trial(b, lane);
    }
  } else if (st == tune_final) {
    st = tune_finished;
  } else {
    b.tune.dirty[L] = 0;
    st = tune_base;
  }
}

// A change is waiting for a safe hit: apply it if it is safe now, else wait (or give up).
void pending_hit(LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  std::int32_t& st = b.tune.state[L];
  if (!try_apply(b, lane)) {
    if (++b.tune.wait[L] > 8L * b.tune.period[L]) give_up_pending(b, lane);
    return;
  }
  if (st == tune_plus || st == tune_minus) return;  // a trial landed: its measurement starts
  if (st == tune_final) st = tune_finished;
  else if (st == tune_revert) next_trial(b, lane);
  if (b.tune.pend[L] >= 0) try_apply(b, lane);  // the next trial may land at once
}

// Stability: x_I at the same point of the cycle, one cycle apart, at the start and the end of
// the measurement. An attracting cycle's distances shrink; an unstable one's grow.
double dist_to_snap(const LearnerBatch& b, int lane, int row0) {
  double d2 = 0.0;
  for (int j = 0; j < b.shape().n_internal; ++j) {
    const double d = b.x[b.at(j, lane)] - b.tune.snap[b.at(row0 + j, lane)];
    d2 += d * d;
  }
  return std::sqrt(d2);
}
void snap(LearnerBatch& b, int lane, int row0) {
  for (int j = 0; j < b.shape().n_internal; ++j) b.tune.snap[b.at(row0 + j, lane)] = b.x[b.at(j, lane)];
}

// A measurement ended with `rate`: the base is recorded, a trial kept, or the other sign tried,
// or the parameter reverted with its step halved.
void judge_trial(LearnerBatch& b, int lane, double rate, bool same_period) {
  const auto L = static_cast<std::size_t>(lane);
  const LearnerParams& P = b.params(lane);
  std::int32_t& st = b.tune.state[L];
  const int id = b.tune.param[L];
  if (st == tune_base) {
    b.tune.base[L] = rate;
    next_trial(b, lane);
  } else if (same_period && rate > b.tune.base[L] + 1e-12) {  // kept
    b.tune.base[L] = rate;
    b.tune.dirty[L] = 0;
    ++b.tune.accepted[L];
    double& d = b.tune.delta[b.at(id, lane)];
    d = std::min(2.0 * d, P.tune_max_step);
    record_members(b, lane);
    b.tune.cursor[L] = (id + 1) % n_params(b);
    next_trial(b, lane);
  } else {
    double vals[8];
    if (st == tune_plus && propose(b, lane, id, -1.0, vals) && feasible(b, lane, id, vals)) {
      st = tune_minus;
      ++b.tune.trials[L];
      set_pending(b, lane, id, vals);
    } else {
      b.tune.delta[b.at(id, lane)] *= 0.5;
      b.tune.cursor[L] = (id + 1) % n_params(b);
      set_pending_revert(b, lane);
      st = tune_revert;
    }
  }
  if (b.tune.pend[L] >= 0) try_apply(b, lane);
}

// Settle, then measure the rate over whole cycles, snapshotting x_I for the stability test.
void measurement_hit(LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  const LearnerParams& P = b.params(lane);
  const long p = b.tune.period[L], c = b.tune.count[L];
  const long Sh = cycle_len(b, lane, P.tune_settle_cycles), M = cycle_len(b, lane, P.tune_measure_cycles);
  const double t = b.t[L], r = b.x[b.at(b.system().reward_row(), lane)];
  const int nI = b.shape().n_internal;
  if (c == Sh) {
    b.tune.t0[L] = t;
    b.tune.r0[L] = r;
    snap(b, lane, 0);
  }
  if (c == Sh + p) {
    b.tune.e1[L] = dist_to_snap(b, lane, 0);
    snap(b, lane, 0);
  }
  if (c == Sh + M - p) snap(b, lane, nI);
  if (c < Sh + M) return;
  const double width = (b.system().upper() - b.system().lower()).maxCoeff();
  const double e2 = dist_to_snap(b, lane, nI);
  const bool stable = e2 < 1e-9 * width || e2 <= P.tune_contraction * b.tune.e1[L];
  judge_trial(b, lane, (r - b.tune.r0[L]) / (t - b.tune.t0[L]), periodic_window(b, lane, M) && stable);
}

}  // namespace

void tuning_hit(LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  const std::int32_t st = b.tune.state[L];
  if (st == tune_finished) return;
  ++b.tune.count[L];
  if (b.tune.pend[L] >= 0) return pending_hit(b, lane);
  if (st == tune_revert) {  // waiting with nothing pending: a step shrank; look again
    next_trial(b, lane);
    if (b.tune.pend[L] >= 0) try_apply(b, lane);
    return;
  }
  if (st == tune_base || st == tune_plus || st == tune_minus) measurement_hit(b, lane);
}

bool tuning_finish(LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  std::int32_t& st = b.tune.state[L];
  if (st == tune_finished) return true;
  if (st == tune_final) return false;
  if (!b.tune.dirty[L]) {
    b.tune.pend[L] = -1;
    st = tune_finished;
    return true;
  }
  set_pending_revert(b, lane);
  st = tune_final;
  if (try_apply(b, lane)) {
    st = tune_finished;
    return true;
  }
  return false;
}

}  // namespace hybridlearn
