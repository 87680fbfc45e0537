#include "hybridlearn/core/corner_rule.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "hybridlearn/core/flights.hpp"
#include "hybridlearn/core/guards.hpp"

namespace hybridlearn {

namespace {
// Controller a's exact flight from the lane's state to its next crossing (x_I moves linearly).
double exact_flight(const LearnerBatch& b, int lane, int a) {
  return first_crossing(b, lane, &b.controllers[b.ctrl_at(a, 0, lane)], 1).tau;
}
}  // namespace

// The controllers that may follow a hit of boundary state s: E(s), narrowed at a corner to those
// that point inward at every face the state is within corner_eps of (our rule against Zeno
// traps: a segment then lasts at least corner_eps / |d . f|, so time cannot stall). Result:
// allowed_bits_ (a bitset over controllers); allowed_full_ when it is all of E(s).
void CornerRule::allow(LearnerBatch& b, int lane, int s) {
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

// f_I = u: E(s) AND, for every other face the state is near, "inward" where it touches the face
// and "inward or along it" where it only nears it (a controller along a face, d.u = 0, never
// brings the state nearer, so no segment can shrink there: with controllers that move few joints
// most are along most faces); a few word ANDs. Else "inward" at the touched faces only. Returns
// false when neither leaves a controller.
bool CornerRule::corner_by_bitsets(LearnerBatch& b, int lane, int s) {
  const int words = b.shape().words();
  const double touch = touch_distance(b, lane);
  for (bool touched_only : {false, true}) {
    std::uint64_t any = 0;
    for (int w = 0; w < words; ++w) {
      std::uint64_t m = b.valid_bits[b.at(s * words + w, lane)];
      for (int i : near_faces_) {
        const bool touched = guards_[static_cast<std::size_t>(i)] >= -touch;
        if (i == s - 1 || (touched_only && !touched)) continue;
        m &= (touched ? b.inward_bits : b.away_bits)[b.at(i * words + w, lane)];
      }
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
void CornerRule::keep_long_flights(LearnerBatch& b, int lane) {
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
double CornerRule::exact_flights(LearnerBatch& b, int lane) {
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
double CornerRule::estimate_flights(LearnerBatch& b, int lane) {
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
void CornerRule::corner_by_rates(LearnerBatch& b, int lane, int s) {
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
void CornerRule::candidate_rates(LearnerBatch& b, int lane, const std::vector<int>& cand) {
  const BatchShape& sh = b.shape();
  const int nc = static_cast<int>(cand.size()), nI = sh.n_internal, m = sh.n_input, no = sh.n_ode();
  gather_dx_.assign(static_cast<std::size_t>(no) * nc, 0.0);
  if (b.system().internal_rate_is_input()) {
    for (int c = 0; c < nc; ++c)
      for (int j = 0; j < nI; ++j)
        gather_dx_[static_cast<std::size_t>(j) * nc + c] = b.controllers[b.ctrl_at(cand[c], j, lane)];
    return;
  }
  gather_x_.resize(static_cast<std::size_t>(no) * nc);
  gather_u_.resize(static_cast<std::size_t>(m) * nc);
  gather_p_.assign(static_cast<std::size_t>(std::max(1, sh.n_params)) * nc, 0.0);
  for (int c = 0; c < nc; ++c) {
    for (int j = 0; j < no; ++j) gather_x_[static_cast<std::size_t>(j) * nc + c] = b.x[b.at(j, lane)];
    for (int j = 0; j < m; ++j) gather_u_[static_cast<std::size_t>(j) * nc + c] = b.controllers[b.ctrl_at(cand[c], j, lane)];
    for (int j = 0; j < sh.n_params; ++j) gather_p_[static_cast<std::size_t>(j) * nc + c] = b.sys_params[b.at(j, lane)];
  }
  b.system().flow(nc, nc, gather_x_.data(), gather_u_.data(), sh.n_params ? gather_p_.data() : nullptr, gather_dx_.data());
}

}  // namespace hybridlearn
