#include "hybridlearn/core/learner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "hybridlearn/core/flights.hpp"
#include "hybridlearn/core/tuning.hpp"

namespace hybridlearn {

namespace {

// Calls f(a) for every controller a whose bit is set in the `words` words at bits[w * stride].
template <class F>
void for_each_bit(const std::uint64_t* bits, std::size_t stride, int words, F&& f) {
  for (int w = 0; w < words; ++w) {
    std::uint64_t m = bits[static_cast<std::size_t>(w) * stride];
    while (m) {
      f(w * 64 + __builtin_ctzll(m));
      m &= m - 1;
    }
  }
}

// Controller a's exact flight from the lane's state to its next crossing (x_I moves linearly).
double exact_flight(const LearnerBatch& b, int lane, int a) {
  return first_crossing(b, lane, &b.controllers[b.at(a * b.shape().n_input, lane)], static_cast<std::size_t>(b.stride())).tau;
}

std::string fmt(double v) {
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

}  // namespace

// The controllers that may follow a hit of boundary state s: E(s), narrowed at a corner to those
// that point inward at every face the state is within corner_eps of (our rule against Zeno
// traps: a segment then lasts at least corner_eps / |d . f|, so time cannot stall). Result:
// allowed_bits_ (a bitset over controllers); allowed_full_ when it is all of E(s).
void Learner::allowed_controllers(LearnerBatch& b, int lane, int s) {
  const int eta = b.shape().eta, words = b.shape().words();
  near_faces_.clear();
  guards_.resize(static_cast<std::size_t>(eta));
  lane_guards(b, lane, &b.x[b.at(0, lane)], static_cast<std::size_t>(b.stride()), guards_.data());
  const double eps = b.corner_eps[static_cast<std::size_t>(lane)];
  for (int i = 0; i < eta; ++i)
    if (i == s - 1 || guards_[static_cast<std::size_t>(i)] >= -eps) near_faces_.push_back(i);
  allowed_bits_.resize(static_cast<std::size_t>(words));
  for (int w = 0; w < words; ++w) allowed_bits_[static_cast<std::size_t>(w)] = b.valid_bits[b.at(s * words + w, lane)];
  allowed_full_ = true;
  const bool corner = near_faces_.size() > (s > 0 ? 1u : 0u);
  if (!corner) return;
  allowed_full_ = false;
  if (b.system().internal_rate_is_input() && corner_by_bitsets(b, lane, s)) return;
  corner_by_rates(b, lane, s);
}

namespace {
// A guard this close to 0 means the state is on the face.
double touch_distance(const LearnerBatch& b, int lane) { return 1e-9 * b.corner_eps[static_cast<std::size_t>(lane)] + 1e-12; }
}  // namespace

// f_I = u: E(s) AND "inward at face j" for every other face the state is near, a few word ANDs;
// else the same for the faces it touches. Returns false when neither leaves a controller.
bool Learner::corner_by_bitsets(LearnerBatch& b, int lane, int s) {
  const int words = b.shape().words();
  const double touch = touch_distance(b, lane);
  for (bool touched_only : {false, true}) {
    std::uint64_t any = 0;
    for (int w = 0; w < words; ++w) {
      std::uint64_t m = b.valid_bits[b.at(s * words + w, lane)];
      for (int i : near_faces_)
        if (i != s - 1 && (!touched_only || guards_[static_cast<std::size_t>(i)] >= -touch))
          m &= b.inward_bits[b.at(i * words + w, lane)];
      allowed_bits_[static_cast<std::size_t>(w)] = m;
      any |= m;
    }
    if (!any) continue;
    if (touched_only) keep_long_flights(b, lane);
    return true;
  }
  return false;
}

// The touched-faces fallback (counted): of its controllers keep those whose flight to the next
// crossing is at least half the longest any of them has (x_I moves linearly, so the time is
// exact): the fallback may not point inward at every near face, but it must not make a vanishing
// segment. Every decision is that of the exact flights (first_crossing): with axis-aligned faces
// the flights are estimated (core/flights.hpp) and computed exactly only where an estimate's
// error interval straddles the longest flight or half of it.
void Learner::keep_long_flights(LearnerBatch& b, int lane) {
  ++b.corner_fallbacks[static_cast<std::size_t>(lane)];
  const int words = b.shape().words();
  const bool estimated = !b.axis_index().empty();
  const double longest_at_least = estimated ? estimate_flights(b, lane) : exact_flights(b, lane);
  const double tol = estimated ? kFlightEstimateTolerance : 0.0;
  auto exact = [&](int a) { return tol > 0.0 ? exact_flight(b, lane, a) : flights_[static_cast<std::size_t>(a)]; };
  const double* t = flights_.data();
  // The longest flight: exactly only if some controller's keep/drop needs it. Bounds first.
  const double cut = longest_at_least * (1.0 - tol);
  double longest = -1.0;  // unknown
  auto exact_longest = [&] {
    if (longest >= 0.0) return longest;
    longest = 0.0;
    for (int w = 0; w < words; ++w)
      for (std::uint64_t m = allowed_bits_[static_cast<std::size_t>(w)]; m; m &= m - 1) {
        const int a = w * 64 + __builtin_ctzll(m);
        if (t[a] * (1.0 + tol) >= cut) longest = std::max(longest, exact(a));
      }
    return longest;
  };
  // Half the longest lies in [half_lo, half_hi] (one point for exact flights).
  const double half_lo = 0.5 * cut, half_hi = 0.5 * longest_at_least * (1.0 + tol);
  for (int w = 0; w < words; ++w) {
    std::uint64_t& bits = allowed_bits_[static_cast<std::size_t>(w)];
    for (std::uint64_t m = bits; m; m &= m - 1) {
      const int a = w * 64 + __builtin_ctzll(m);
      bool keep;
      if (t[a] * (1.0 - tol) >= half_hi) keep = true;
      else if (t[a] * (1.0 + tol) < half_lo) keep = false;
      else keep = exact(a) >= 0.5 * exact_longest();
      if (!keep) bits &= ~(std::uint64_t{1} << (a % 64));
    }
  }
}

// General faces: flights_[a] = the exact flight of every allowed a. Returns the longest.
double Learner::exact_flights(LearnerBatch& b, int lane) {
  flights_.resize(static_cast<std::size_t>(b.shape().k));
  double longest = 0.0;
  for_each_bit(allowed_bits_.data(), 1, b.shape().words(), [&](int a) {
    const double t = exact_flight(b, lane, a);
    flights_[static_cast<std::size_t>(a)] = t;
    longest = std::max(longest, t);
  });
  return longest;
}

// Axis-aligned faces and f_I = u: flights_[a] for every allowed a, within kFlightEstimateTolerance
// of its exact flight (exact where an estimate cannot be bounded: flight_exact, or outside the
// accepted range). Returns the largest of them. Uses the guards allowed_controllers computed at
// this state (guards_: the same g_i first_crossing computes).
double Learner::estimate_flights(LearnerBatch& b, int lane) {
  const BatchShape& sh = b.shape();
  const int nI = sh.n_internal, k = sh.k;
  // Room ahead along each axis: [0, nI) upward (+e_j faces), [nI, 2 nI) downward; the nearest face.
  rooms_.assign(2 * static_cast<std::size_t>(nI), std::numeric_limits<double>::infinity());
  for (int i = 0; i < sh.eta; ++i) {
    const int j = b.axis_index()[static_cast<std::size_t>(i)];
    double& room = rooms_[static_cast<std::size_t>(b.axis_sign()[static_cast<std::size_t>(i)] > 0.0 ? j : nI + j)];
    room = std::min(room, -guards_[static_cast<std::size_t>(i)]);
  }
  room_f_.resize(rooms_.size());
  for (std::size_t j = 0; j < rooms_.size(); ++j) room_f_[j] = flight_room(rooms_[j]);
  estimate_.resize(static_cast<std::size_t>(k));
  const float* recip = &b.flight_recip[static_cast<std::size_t>(lane) * static_cast<std::size_t>(k) * static_cast<std::size_t>(sh.n_input)];
  axis_flight_estimates(nI, k, recip, room_f_.data(), room_f_.data() + nI, estimate_.data());
  flights_.resize(static_cast<std::size_t>(k));
  double longest = 0.0;
  for (int w = 0; w < sh.words(); ++w) {
    const std::uint64_t odd = b.flight_exact[b.at(w, lane)];
    for (std::uint64_t m = allowed_bits_[static_cast<std::size_t>(w)]; m; m &= m - 1) {
      const int a = w * 64 + __builtin_ctzll(m);
      const float e = estimate_[static_cast<std::size_t>(a)];
      double t = e;
      if (((odd >> (a % 64)) & 1u) || !(e >= kFlightEstimateMin && e <= kFlightEstimateMax)) t = exact_flight(b, lane, a);
      flights_[static_cast<std::size_t>(a)] = t;
      longest = std::max(longest, t);
    }
  }
  return longest;
}

// General flows, or no controller inward at every near face: the candidates' internal rates at
// the current state decide.
void Learner::corner_by_rates(LearnerBatch& b, int lane, int s) {
  const BatchShape& sh = b.shape();
  const int nI = sh.n_internal, words = sh.words();
  std::vector<int> cand;
  for_each_bit(&b.valid_bits[b.at(s * words, lane)], static_cast<std::size_t>(b.stride()), words,
               [&](int a) { cand.push_back(a); });
  const int nc = static_cast<int>(cand.size());
  candidate_rates(b, lane, cand);
  // Tier 1: inward at every face within corner_eps. Tier 2 (a counted fallback): inward at every
  // face the state actually touches (guard within rounding of 0), so the segment cannot have zero
  // length. Tier 3: the controller that points most inward at the worst touched face.
  const double touch = touch_distance(b, lane);
  std::vector<int> tier1, tier2;
  int best = -1;
  double best_margin = -std::numeric_limits<double>::infinity();
  for (int c = 0; c < nc; ++c) {
    double margin = std::numeric_limits<double>::infinity();        // min over near faces of -d.f
    double touch_margin = std::numeric_limits<double>::infinity();  // min over touched faces
    for (int i : near_faces_) {
      double dg = 0.0;
      for (int j = 0; j < nI; ++j)
        dg += b.normals[b.at(i * nI + j, lane)] * gather_dx_[static_cast<std::size_t>(j) * nc + c];
      margin = std::min(margin, -dg);
      if (i == s - 1 || guards_[static_cast<std::size_t>(i)] >= -touch) touch_margin = std::min(touch_margin, -dg);
    }
    if (margin > 0.0) tier1.push_back(cand[c]);
    if (touch_margin > 0.0) tier2.push_back(cand[c]);
    if (touch_margin > best_margin) {
      best_margin = touch_margin;
      best = cand[c];
    }
  }
  if (tier1.empty()) ++b.corner_fallbacks[static_cast<std::size_t>(lane)];
  if (tier1.empty() && tier2.empty()) tier2.assign(1, best);
  std::fill(allowed_bits_.begin(), allowed_bits_.end(), 0);
  for (int a : tier1.empty() ? tier2 : tier1)
    if (a >= 0) allowed_bits_[static_cast<std::size_t>(a / 64)] |= std::uint64_t{1} << (a % 64);
}

// dx/dt of each candidate controller at the lane's state, into gather_dx_ (n_ode x candidates).
void Learner::candidate_rates(LearnerBatch& b, int lane, const std::vector<int>& cand) {
  const BatchShape& sh = b.shape();
  const int nc = static_cast<int>(cand.size()), nI = sh.n_internal, m = sh.n_input, no = sh.n_ode();
  gather_dx_.assign(static_cast<std::size_t>(no) * nc, 0.0);
  if (b.system().internal_rate_is_input()) {
    for (int c = 0; c < nc; ++c)
      for (int j = 0; j < nI; ++j)
        gather_dx_[static_cast<std::size_t>(j) * nc + c] = b.controllers[b.at(cand[c] * m + j, lane)];
    return;
  }
  gather_x_.resize(static_cast<std::size_t>(no) * nc);
  gather_u_.resize(static_cast<std::size_t>(m) * nc);
  gather_p_.assign(static_cast<std::size_t>(std::max(1, sh.n_params)) * nc, 0.0);
  for (int c = 0; c < nc; ++c) {
    for (int j = 0; j < no; ++j) gather_x_[static_cast<std::size_t>(j) * nc + c] = b.x[b.at(j, lane)];
    for (int j = 0; j < m; ++j) gather_u_[static_cast<std::size_t>(j) * nc + c] = b.controllers[b.at(cand[c] * m + j, lane)];
    for (int j = 0; j < sh.n_params; ++j) gather_p_[static_cast<std::size_t>(j) * nc + c] = b.sys_params[b.at(j, lane)];
  }
  b.system().flow(nc, nc, gather_x_.data(), gather_u_.data(), sh.n_params ? gather_p_.data() : nullptr, gather_dx_.data());
}

Learner::Decision Learner::decide(LearnerBatch& b, int lane, int s, bool learning) {
  const LearnerParams& P = b.params(lane);
  const int k = b.shape().k, words = b.shape().words();
  const std::size_t S = static_cast<std::size_t>(b.stride());
  allowed_controllers(b, lane, s);
  Decision d;
  if (P.exploration == ExplorationRule::per_pair) {
    double mx = 0.0;
    for_each_bit(&b.valid_bits[b.at(s * words, lane)], S, words,
                 [&](int a) { mx = std::max(mx, b.pair_var[b.at(s * k + a, lane)]); });
    d.sigma2 = mx;
  } else {
    d.sigma2 = b.value_variance(lane, s);
  }
  const bool exploit = !learning || d.sigma2 < P.sigma_th2 ||
                       (P.max_state_explorations > 0 && b.state_explores[b.at(s, lane)] >= P.max_state_explorations);
  const std::uint64_t* allowed = allowed_bits_.data();
  if (exploit) {
    d.explore = false;
    if (allowed_full_) {
      d.xi = b.varg[b.at(s, lane)];
      return d;
    }
    double best = -std::numeric_limits<double>::infinity();
    for_each_bit(allowed, 1, words, [&](int a) {
      const double v = b.q[b.at(s * k + a, lane)];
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
    total += b.pair_var[b.at(s * k + a, lane)];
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
    acc += b.pair_var[b.at(s * k + a, lane)];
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
  for (int j = 0; j < m; ++j) b.u[b.at(j, lane)] = b.controllers[b.at(d.xi * m + j, lane)];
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
  gather_dx_.resize(static_cast<std::size_t>(no) * nh);
  gather_lanes(b.x.data(), no, b.stride(), lanes, nh, gather_x_.data());
  gather_lanes(b.u.data(), m, b.stride(), lanes, nh, gather_u_.data());
  gather_lanes(b.sys_params.data(), np, b.stride(), lanes, nh, gather_p_.data());
  b.system().flow(nh, nh, gather_x_.data(), gather_u_.data(), np ? gather_p_.data() : nullptr, gather_dx_.data());
  rates_.swap(gather_dx_);  // process() may reuse the gather scratch at a corner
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
      b.fail_lane(lane, "non-finite state component " + std::to_string(j + 1) + " at t=" + fmt(t));
      return false;
    }
  const int i = b.hit[L];
  if (i < 0 || i >= b.shape().eta) {
    b.fail_lane(lane, "integrator reported no boundary crossing at t=" + fmt(t));
    return false;
  }
  if (!(t - b.seg_t0[L] > 0.0)) {
    b.fail_lane(lane, "zero-duration segment ending at boundary " + std::to_string(i + 1) + " at t=" + fmt(t));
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

void Learner::saved() {
  pausing_ = false;
  if (control_ && control_->interval_s > 0.0)
    next_save_ = std::chrono::steady_clock::now() +
                 std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(control_->interval_s));
}

namespace {
void pause_lane(LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  if (b.phase[L] == LanePhase::paused || !b.active(lane)) return;
  b.resume_phase[L] = b.phase[L];
  b.phase[L] = LanePhase::paused;
}
}  // namespace

// After a hit: a checkpoint (LearnerParams::checkpoint_hits) leaves the lane waiting, its next
// segment chosen, until train() has evaluated a copy of it (the hit that ends learning is none:
// the final evaluation measures that policy); a due snapshot pauses every lane at its next hit.
void Learner::pause_at_hit(LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  const long every = b.params(lane).checkpoint_hits;
  const LanePhase ph = b.phase[L];
  if (every > 0 && b.hits[L] % every == 0 && (ph == LanePhase::learning || ph == LanePhase::tuning) && !b.checkpoint_due[L]) {
    b.checkpoint_due[L] = 1;
    pause_lane(b, lane);
  }
  if (pausing_) pause_lane(b, lane);
}

// On a copy of a paused lane: the frozen greedy evaluation from where the lane stands.
void Learner::begin_frozen_evaluation(LearnerBatch& b, int lane) {
  const auto L = static_cast<std::size_t>(lane);
  start_evaluation(b, Hit{lane, b.beta[L], b.t[L], b.x[b.at(b.system().reward_row(), lane)], 0.0});
  begin_segment(b, lane, b.beta[L], decide(b, lane, b.beta[L], false));
}

namespace {
// hits_to_target's bookkeeping after one more evaluation at learning hit `hits`: target_since is
// the first of the unbroken run of evaluations at >= target_rate that ends here (-1: none).
long target_run(LearnerBatch& b, int lane, double rate) {
  const auto L = static_cast<std::size_t>(lane);
  std::int64_t& since = b.target_since[L];
  if (!(rate >= b.params(lane).target_rate)) since = -1;
  else if (since < 0) since = b.hits[L];
  return since;
}
}  // namespace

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
    if (P.checkpoint_hits > 0) b.results[L].hits_to_target = target_run(b, h.lane, b.results[L].greedy_rate);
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
  const double qsa = b.q[b.at(pair, h.lane)];
  const std::int32_t cnt = b.q_count[b.at(pair, h.lane)];
  const double alpha = P.alpha_decay > 0.0 ? P.alpha / (1.0 + cnt / P.alpha_decay) : P.alpha;
  b.learn_q(h.lane, s, a, qsa + alpha * (h.reward + P.gamma * b.vmax[b.at(h.s_next, h.lane)] - qsa));
}

// A boundary never moves past the state: an inward step waits (pending) until the state has left
// that face, and is then applied at most up to the state's own position. Otherwise the state
// would sit outside D-bar, and at the next corner no controller could leave every face it is
// outside of. Applies the pending moves of every face but the one just hit.
void Learner::apply_pending_steps(LearnerBatch& b, int lane, int hit_face) {
  const int nI = b.shape().n_internal;
  for (int j = 0; j < b.shape().eta; ++j) {
    double& pend = b.pending_step[b.at(j, lane)];
    if (j == hit_face || pend == 0.0) continue;
    double pos = 0.0;  // d_j.(x - centre): where the state is along d_j
    for (int q = 0; q < nI; ++q)
      pos += b.normals[b.at(j * nI + q, lane)] * (b.x[b.at(q, lane)] - b.centre[b.at(q, lane)]);
    double& h = b.offsets[b.at(j, lane)];
    h = std::max({h + pend, pos, b.offset_min[b.at(j, lane)]});
    pend = 0.0;
  }
}

// Boundary ascent (Section III-B) on the boundary just hit, from the rates at the crossing.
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
  double step = P.step == BoundaryStep::literal ? P.c * dR / dp : P.c * dR * sign;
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

void Learner::learning_hit(LearnerBatch& b, const Hit& h, const double* rate, std::size_t rs) {
  const auto L = static_cast<std::size_t>(h.lane);
  const LearnerParams& P = b.params(h.lane);
  update_q(b, h);
  if (P.step != BoundaryStep::frozen) boundary_ascent(b, h.lane, rate, rs);
  const long n = ++b.hits[L];
  if (b.explored[L]) ++b.explore_hits[L];
  check_steady(b, h, n);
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

namespace {
// The paused lanes' checkpoints: one batch of copies evaluates them all (the same integrator;
// its per-lane state lives in the batch, so the originals resume exactly), and each original
// records its rate.
void evaluate_checkpoints(LearnerBatch& b, std::span<const int> lanes, SegmentIntegrator& integrator) {
  LearnerBatch copy = b.clone_lanes(lanes);
  Learner evaluator;
  for (int c = 0; c < copy.lanes(); ++c) evaluator.begin_frozen_evaluation(copy, c);
  integrator.run(copy, evaluator);
  for (int c = 0; c < copy.lanes(); ++c) {
    const LaneResult& r = copy.results[static_cast<std::size_t>(c)];
    const double rate = r.failed() ? std::numeric_limits<double>::quiet_NaN() : r.greedy_rate;
    const int l = lanes[static_cast<std::size_t>(c)];
    b.results[static_cast<std::size_t>(l)].checkpoint_rates.push_back(rate);
    target_run(b, l, rate);
  }
}
}  // namespace

namespace {
std::vector<int> lanes_where(const LearnerBatch& b, bool (*pred)(const LearnerBatch&, std::size_t)) {
  std::vector<int> out;
  for (int l = 0; l < b.lanes(); ++l)
    if (pred(b, static_cast<std::size_t>(l))) out.push_back(l);
  return out;
}
}  // namespace

void train(LearnerBatch& batch, SegmentIntegrator& integrator, TraceSink* trace, TrainControl* control) {
  Learner learner(trace, control);
  if (!control || !control->resumed) {
    learner.start(batch);
    integrator.run(batch, learner);
  }
  while (true) {  // the batch stands still: every lane paused or done
    const std::vector<int> paused = lanes_where(batch, [](const LearnerBatch& b, std::size_t l) { return b.phase[l] == LanePhase::paused; });
    if (paused.empty()) return;
    const std::vector<int> due = lanes_where(batch, [](const LearnerBatch& b, std::size_t l) { return b.checkpoint_due[l] != 0; });
    if (!due.empty()) evaluate_checkpoints(batch, due, integrator);
    for (int l : due) batch.checkpoint_due[static_cast<std::size_t>(l)] = 0;
    if (control && learner.pausing()) {
      if (control->save) {
        control->save(batch);
        ++control->saves;
      }
      learner.saved();
      if (control->now && control->now->load()) {
        control->stopped = true;
        return;
      }
    }
    for (int l : paused) batch.phase[static_cast<std::size_t>(l)] = batch.resume_phase[static_cast<std::size_t>(l)];
    integrator.run(batch, learner);
  }
}

}  // namespace hybridlearn
