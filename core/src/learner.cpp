#include "hybridlearn/core/learner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "hybridlearn/core/tuning.hpp"

namespace hybridlearn {

namespace {

// Population variance of the W values of a ring (the order of the ring does not matter).
double ring_variance(const AlignedVector<double>& buf, const LearnerBatch& b, std::size_t row0, int W, int lane) {
  double mean = 0.0;
  for (int w = 0; w < W; ++w) mean += buf[b.at(static_cast<int>(row0) + w, lane)];
  mean /= W;
  double v = 0.0;
  for (int w = 0; w < W; ++w) {
    const double d = buf[b.at(static_cast<int>(row0) + w, lane)] - mean;
    v += d * d;
  }
  return v / W;
}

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

// Recomputes V(s) and its argmax (lowest index on ties) from Q.
void rescan_value(LearnerBatch& b, int lane, int s) {
  const int k = b.shape().k, words = b.shape().words();
  double best = -std::numeric_limits<double>::infinity();
  int arg = -1;
  for_each_bit(&b.valid_bits[b.at(s * words, lane)], static_cast<std::size_t>(b.stride()), words, [&](int a) {
    const double v = b.q[b.at(s * k + a, lane)];
    if (v > best) {
      best = v;
      arg = a;
    }
  });
  b.vmax[b.at(s, lane)] = best;
  b.varg[b.at(s, lane)] = arg;
}

std::string fmt(double v) {
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

}  // namespace

double Learner::pair_variance(const LearnerBatch& b, int lane, int s, int a) {
  const int k = b.shape().k, W = b.shape().window;
  const int pair = s * k + a;
  if (b.q_count[b.at(pair, lane)] < W) return b.params(lane).sigma_inf2;
  return ring_variance(b.q_hist, b, static_cast<std::size_t>(pair) * W, W, lane);
}

double Learner::value_variance(const LearnerBatch& b, int lane, int s) {
  const int W = b.shape().window;
  if (b.undertried[b.at(s, lane)] > 0 || b.v_count[b.at(s, lane)] < W) return b.params(lane).sigma_inf2;
  return ring_variance(b.v_hist, b, static_cast<std::size_t>(s) * W, W, lane);
}

// The controllers that may follow a hit of boundary state s: E(s), narrowed at a corner to those
// that point inward at every face the state is within corner_eps of (our rule against Zeno
// traps: a segment then lasts at least corner_eps / |d . f|, so time cannot stall). Result:
// allowed_bits_ (a bitset over controllers); allowed_full_ when it is all of E(s).
void Learner::allowed_controllers(LearnerBatch& b, int lane, int s) {
  const BatchShape& sh = b.shape();
  const int k = sh.k, nI = sh.n_internal, eta = sh.eta, words = sh.words();
  const std::size_t S = static_cast<std::size_t>(b.stride());
  near_faces_.clear();
  guards_.resize(static_cast<std::size_t>(eta));
  std::vector<double>& g = guards_;
  lane_guards(b, lane, &b.x[b.at(0, lane)], S, g.data());
  const double eps = b.corner_eps[static_cast<std::size_t>(lane)];
  const double touch = 1e-9 * eps + 1e-12;  // a guard this close to 0 means the state is on the face
  for (int i = 0; i < eta; ++i)
    if (i == s - 1 || g[static_cast<std::size_t>(i)] >= -eps) near_faces_.push_back(i);
  allowed_bits_.resize(static_cast<std::size_t>(words));
  for (int w = 0; w < words; ++w) allowed_bits_[static_cast<std::size_t>(w)] = b.valid_bits[b.at(s * words + w, lane)];
  allowed_full_ = true;
  const bool corner = near_faces_.size() > (s > 0 ? 1u : 0u);
  if (!corner) return;
  allowed_full_ = false;
  if (b.system().internal_rate_is_input()) {
    // E(s) AND "inward at face j" for every other face the state is near: a few word ANDs.
    std::uint64_t any = 0;
    for (int w = 0; w < words; ++w) {
      std::uint64_t m = allowed_bits_[static_cast<std::size_t>(w)];
      for (int i : near_faces_)
        if (i != s - 1) m &= b.inward_bits[b.at(i * words + w, lane)];
      allowed_bits_[static_cast<std::size_t>(w)] = m;
      any |= m;
    }
    if (any) return;
    // Tier 2 with bitsets (see below): inward at every face the state touches.
    any = 0;
    for (int w = 0; w < words; ++w) {
      std::uint64_t m = b.valid_bits[b.at(s * words + w, lane)];
      for (int i : near_faces_)
        if (i != s - 1 && g[static_cast<std::size_t>(i)] >= -touch) m &= b.inward_bits[b.at(i * words + w, lane)];
      allowed_bits_[static_cast<std::size_t>(w)] = m;
      any |= m;
    }
    if (any) {
      // Of those, keep the ones whose flight to the next crossing is at least half the longest
      // any of them has (x_I moves linearly, so the time is exact): the fallback may not point
      // inward at every near face, but it must not make a vanishing segment.
      ++b.corner_fallbacks[static_cast<std::size_t>(lane)];
      const int m = sh.n_input;
      double longest = 0.0;
      auto flight = [&](int a) { return first_crossing(b, lane, &b.controllers[b.at(a * m, lane)], S).tau; };
      std::vector<double>& times = gather_p_;
      times.assign(static_cast<std::size_t>(k), 0.0);
      for_each_bit(allowed_bits_.data(), 1, words, [&](int a) {
        times[static_cast<std::size_t>(a)] = flight(a);
        longest = std::max(longest, times[static_cast<std::size_t>(a)]);
      });
      for_each_bit(allowed_bits_.data(), 1, words, [&](int a) {
        if (!(times[static_cast<std::size_t>(a)] >= 0.5 * longest))
          allowed_bits_[static_cast<std::size_t>(a / 64)] &= ~(std::uint64_t{1} << (a % 64));
      });
      return;
    }
  }
  // General flows, or no controller inward at every near face: evaluate the candidates' internal
  // rates at the current state.
  std::vector<int> cand;
  for_each_bit(&b.valid_bits[b.at(s * words, lane)], S, words, [&](int a) { cand.push_back(a); });
  const int nc = static_cast<int>(cand.size());
  const int m = sh.n_input, no = sh.n_ode();
  gather_dx_.assign(static_cast<std::size_t>(no) * nc, 0.0);
  if (b.system().internal_rate_is_input()) {
    for (int c = 0; c < nc; ++c)
      for (int j = 0; j < nI; ++j)
        gather_dx_[static_cast<std::size_t>(j) * nc + c] = b.controllers[b.at(cand[c] * m + j, lane)];
  } else {
    gather_x_.resize(static_cast<std::size_t>(no) * nc);
    gather_u_.resize(static_cast<std::size_t>(m) * nc);
    gather_p_.assign(static_cast<std::size_t>(std::max(1, sh.n_params)) * nc, 0.0);
    for (int c = 0; c < nc; ++c) {
      for (int j = 0; j < no; ++j) gather_x_[static_cast<std::size_t>(j) * nc + c] = b.x[b.at(j, lane)];
      for (int j = 0; j < m; ++j) gather_u_[static_cast<std::size_t>(j) * nc + c] = b.controllers[b.at(cand[c] * m + j, lane)];
      for (int j = 0; j < sh.n_params; ++j) gather_p_[static_cast<std::size_t>(j) * nc + c] = b.sys_params[b.at(j, lane)];
    }
    b.system().flow(nc, nc, gather_x_.data(), gather_u_.data(), sh.n_params ? gather_p_.data() : nullptr,
                    gather_dx_.data());
  }
  // Tier 1: inward at every face within corner_eps. Tier 2 (a counted fallback): inward at every
  // face the state actually touches (guard within rounding of 0), so the segment cannot have zero
  // length. Tier 3: the controller that points most inward at the worst touched face.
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
      if (i == s - 1 || g[static_cast<std::size_t>(i)] >= -touch) touch_margin = std::min(touch_margin, -dg);
    }
    if (margin > 0.0) tier1.push_back(cand[c]);
    if (touch_margin > 0.0) tier2.push_back(cand[c]);
    if (touch_margin > best_margin) {
      best_margin = touch_margin;
      best = cand[c];
    }
  }
  const std::vector<int>* pick = &tier1;
  if (tier1.empty()) {
    ++b.corner_fallbacks[static_cast<std::size_t>(lane)];
    if (!tier2.empty()) pick = &tier2;
    else {
      tier2.assign(1, best);
      pick = &tier2;
    }
  }
  std::fill(allowed_bits_.begin(), allowed_bits_.end(), 0);
  for (int a : *pick)
    if (a >= 0) allowed_bits_[static_cast<std::size_t>(a / 64)] |= std::uint64_t{1} << (a % 64);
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
    d.sigma2 = value_variance(b, lane, s);
  }
  const bool exploit = !learning || d.sigma2 < P.sigma_th2;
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

void Learner::rebuild_caches(LearnerBatch& b, int lane) {
  const BatchShape& sh = b.shape();
  const int k = sh.k, W = sh.window, words = sh.words();
  for (int s = 0; s <= sh.eta; ++s) {
    int under = 0;
    for (int a = 0; a < k; ++a) {
      b.pair_var[b.at(s * k + a, lane)] = pair_variance(b, lane, s, a);
      const bool v = (b.valid_bits[b.at(s * words + a / 64, lane)] >> (a % 64)) & 1u;
      if (v && b.q_count[b.at(s * k + a, lane)] < W) ++under;
    }
    b.undertried[b.at(s, lane)] = under;
    rescan_value(b, lane, s);
  }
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
  const BatchShape& sh = b.shape();
  const int no = sh.n_ode(), m = sh.n_input, np = sh.n_params;
  const int nh = static_cast<int>(lanes.size());
  if (nh == 0) return;
  // Rates at the crossings (one flow call for all of them): they give the probe's dR / dp.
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

void Learner::process(LearnerBatch& b, int lane, const double* rate, std::size_t rs) {
  const BatchShape& sh = b.shape();
  const LearnerParams& P = b.params(lane);
  const auto L = static_cast<std::size_t>(lane);
  const int k = sh.k, nI = sh.n_internal, W = sh.window, no = sh.n_ode(), rrow = b.system().reward_row();
  const double t = b.t[L];
  const double r = b.x[b.at(rrow, lane)];
  for (int j = 0; j < no; ++j)
    if (!std::isfinite(b.x[b.at(j, lane)])) {
      b.fail_lane(lane, "non-finite state component " + std::to_string(j + 1) + " at t=" + fmt(t));
      return;
    }
  const int i = b.hit[L];
  if (i < 0 || i >= sh.eta) {
    b.fail_lane(lane, "integrator reported no boundary crossing at t=" + fmt(t));
    return;
  }
  const double T = t - b.seg_t0[L];
  if (!(T > 0.0)) {
    b.fail_lane(lane, "zero-duration segment ending at boundary " + std::to_string(i + 1) + " at t=" + fmt(t));
    return;
  }
  const int s_next = i + 1;
  xrow_.resize(static_cast<std::size_t>(sh.n_internal + sh.n_external));
  auto emit = [&](long hit_no, double reward, const Decision& d, bool evaluating) {
    if (!trace_ || !trace_->wants(lane)) return;
    for (int j = 0; j < sh.n_internal + sh.n_external; ++j) xrow_[static_cast<std::size_t>(j)] = b.x[b.at(j, lane)];
    TraceRow row;
    row.lane = lane;
    row.hit = hit_no;
    row.t = t;
    row.x = xrow_.data();
    row.n_internal = sh.n_internal;
    row.n_external = sh.n_external;
    row.reward = reward;
    row.beta = s_next;
    row.xi = d.xi + 1;
    row.sigma2 = d.sigma2;
    row.explore = d.explore;
    row.evaluating = evaluating;
    trace_->row(row);
  };
  double seg_reward = r - b.seg_r0[L];
  if (P.reward == RewardKind::segment_mean) seg_reward /= T;
  else if (P.reward == RewardKind::segment_excess && b.seg_t0[L] > 0.0)
    seg_reward -= (b.seg_r0[L] / b.seg_t0[L]) * T;

  if (b.phase[L] == LanePhase::evaluating) {
    const long e = ++b.eval_hits[L];
    if (e == P.eval_burn_in_hits) {
      b.eval_t0[L] = t;
      b.eval_r0[L] = r;
    }
    if (e >= P.eval_burn_in_hits + P.eval_hits) {
      LaneResult& res = b.results[L];
      res.greedy_rate = (r - b.eval_r0[L]) / (t - b.eval_t0[L]);
      res.converged = b.converged_at[L] >= 0;
      res.iterations = b.converged_at[L];
      res.learning_hits = b.hits[L];
      res.explore_hits = b.explore_hits[L];
      res.sim_time = t;
      res.integrator_steps = b.steps[L];
      res.rhs_evals = b.rhs_evals[L];
      res.corner_fallbacks = b.corner_fallbacks[L];
      res.tune_trials = b.tune_trials[L];
      res.tune_accepted = b.tune_accepted[L];
      res.tune_rate = b.tune_base[L];
      res.tune_start = b.tune_start[L];
      b.phase[L] = LanePhase::done;
      emit(b.hits[L] + e, seg_reward, Decision{b.xi[L], false, 0.0}, true);
      return;
    }
    const Decision d = decide(b, lane, s_next, false);
    emit(b.hits[L] + e, seg_reward, d, true);
    begin_segment(b, lane, s_next, d);
    return;
  }

  if (b.phase[L] == LanePhase::tuning) {
    // Q is frozen; the cycle's parameters are tuned (core/src/tuning.cpp) before the next decision.
    const long n = ++b.hits[L];
    tuning_hit(b, lane);
    const bool budget_spent = n - b.converged_at[L] >= P.converge_window + P.post_convergence_hits || n >= P.max_hits;
    const bool evaluate = budget_spent && tuning_finish(b, lane);
    const Decision d = decide(b, lane, s_next, false);
    b.cycle_ring[b.at(static_cast<int>(n % sh.cycle_window), lane)] = s_next * k + d.xi;
    if (evaluate) {
      b.phase[L] = LanePhase::evaluating;
      b.eval_hits[L] = 0;
      b.eval_t0[L] = t;
      b.eval_r0[L] = r;
    }
    emit(n, seg_reward, d, false);
    begin_segment(b, lane, s_next, d);
    return;
  }

  // ---- learning: update (10) for the pair that produced this segment ----
  const int s = b.beta[L], a = b.xi[L];
  const int pair = s * k + a;
  double& qsa = b.q[b.at(pair, lane)];
  const std::int32_t cnt = b.q_count[b.at(pair, lane)]++;
  const double alpha = P.alpha_decay > 0.0 ? P.alpha / (1.0 + cnt / P.alpha_decay) : P.alpha;
  qsa += alpha * (seg_reward + P.gamma * b.vmax[b.at(s_next, lane)] - qsa);
  b.q_hist[b.at(pair * W + cnt % W, lane)] = qsa;
  if (cnt + 1 == W) --b.undertried[b.at(s, lane)];  // a is always valid at s: it was chosen there
  b.pair_var[b.at(pair, lane)] = pair_variance(b, lane, s, a);
  {  // V(s) and its argmax, incrementally
    double& vm = b.vmax[b.at(s, lane)];
    std::int32_t& va = b.varg[b.at(s, lane)];
    if (qsa > vm || (qsa == vm && a < va)) {
      vm = qsa;
      va = a;
    } else if (a == va) {
      rescan_value(b, lane, s);
    }
  }
  const std::int32_t vc = b.v_count[b.at(s, lane)]++;
  b.v_hist[b.at(s * W + vc % W, lane)] = b.vmax[b.at(s, lane)];

  // ---- boundary ascent (Section III-B) on the boundary just hit ----
  if (P.step != BoundaryStep::frozen) {
    // A boundary never moves past the state: an inward step waits (pending) until the state has
    // left that face, and is then applied at most up to the state's own position. Otherwise the
    // state would sit outside D-bar, and at the next corner no controller could leave every face
    // it is outside of. Pending moves of the other faces are applied first.
    for (int j = 0; j < sh.eta; ++j) {
      double& pend = b.pending_step[b.at(j, lane)];
      if (j == i || pend == 0.0) continue;
      double pos = 0.0;  // d_j.(x - centre): where the state is along d_j
      for (int q = 0; q < nI; ++q)
        pos += b.normals[b.at(j * nI + q, lane)] * (b.x[b.at(q, lane)] - b.centre[b.at(q, lane)]);
      double& h = b.offsets[b.at(j, lane)];
      h = std::max({h + pend, pos, b.offset_min[b.at(j, lane)]});
      pend = 0.0;
    }
    RngState rs_;
    for (int w = 0; w < 4; ++w) rs_.s[w] = b.rng[b.at(w, lane)];
    const double sign = rng_uniform(rs_) < 0.5 ? -1.0 : 1.0;
    for (int w = 0; w < 4; ++w) b.rng[b.at(w, lane)] = rs_.s[w];
    const double dp = sign * P.delta_p;
    double gdot = 0.0;  // d g_i / dt at the crossing: how fast the state meets the boundary
    for (int j = 0; j < nI; ++j) gdot += b.normals[b.at(i * nI + j, lane)] * rate[static_cast<std::size_t>(j) * rs];
    if (gdot > 1e-12) {
      // Had boundary i stood dp further out, the segment would have flown dp / gdot longer and
      // gathered R * dp / gdot more reward: dR. (First order in dp; exact for Brockett.)
      const double dR = rate[static_cast<std::size_t>(rrow) * rs] * dp / gdot;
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
  }
  const long n = ++b.hits[L];
  if (b.explored[L]) ++b.explore_hits[L];

  // ---- next controller, convergence ----
  Decision d = decide(b, lane, s_next, true);
  b.streak[L] = d.explore ? 0 : b.streak[L] + 1;
  // Limit cycle: checked only once the exploit streak is a full window long (O(window * p) then,
  // nothing per hit before): the last window codes repeat with some period p <= max period.
  const int R = sh.cycle_window;
  b.cycle_ring[b.at(static_cast<int>(n % R), lane)] = s_next * k + d.xi;
  bool periodic = false;
  int period = 0;
  if (b.converged_at[L] < 0 && b.streak[L] >= P.converge_window) {
    // A period must repeat at least twice inside the window to count.
    const int pmax = std::min(sh.period, P.converge_window / 2);
    for (int p = 1; p <= pmax && !periodic; ++p) {
      periodic = true;
      period = p;
      for (long t = n; t > n - (P.converge_window - p) && periodic; --t)
        periodic = b.cycle_ring[b.at(static_cast<int>(t % R), lane)] == b.cycle_ring[b.at(static_cast<int>((t - p) % R), lane)];
    }
  }
  if (b.converged_at[L] < 0 && b.streak[L] >= P.converge_window && periodic) b.converged_at[L] = n - b.streak[L];
  if (tuning_enabled(P) && b.converged_at[L] >= 0 && n - b.converged_at[L] >= P.converge_window + P.tune_after_hits &&
      n - b.converged_at[L] < P.converge_window + P.post_convergence_hits && n < P.max_hits &&
      b.streak[L] >= P.converge_window) {
    // Tune the cycle the learner exploits now (its period, as at convergence) for the rest of the budget.
    const int pmax = std::min(sh.period, P.converge_window / 2);
    for (int p = 1; p <= pmax && period == 0; ++p) {
      bool ok = true;
      for (long t = n; t > n - (P.converge_window - p) && ok; --t)
        ok = b.cycle_ring[b.at(static_cast<int>(t % R), lane)] == b.cycle_ring[b.at(static_cast<int>((t - p) % R), lane)];
      if (ok) period = p;
    }
    if (period > 0) {
      begin_tuning(b, lane, period);
      emit(n, seg_reward, d, false);
      begin_segment(b, lane, s_next, d);
      return;
    }
  }
  const bool done_learning =
      (b.converged_at[L] >= 0 && n - b.converged_at[L] >= P.converge_window + P.post_convergence_hits) ||
      n >= P.max_hits;
  if (done_learning) {
    b.phase[L] = LanePhase::evaluating;
    b.eval_hits[L] = 0;
    b.eval_t0[L] = t;
    b.eval_r0[L] = r;
    d = decide(b, lane, s_next, false);
  }
  emit(n, seg_reward, d, false);
  begin_segment(b, lane, s_next, d);
}

void train(LearnerBatch& batch, SegmentIntegrator& integrator, TraceSink* trace) {
  Learner learner(trace);
  learner.start(batch);
  integrator.run(batch, learner);
}

}  // namespace hybridlearn
