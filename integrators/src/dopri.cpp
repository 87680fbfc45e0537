#include "hybridlearn/integrators/dopri.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "hybridlearn/core/error.hpp"

namespace hybridlearn {

bool crossing_or_fail(LearnerBatch& b, int l, Crossing& c) {
  c = first_crossing(b, l, &b.u[b.at(0, l)], static_cast<std::size_t>(b.stride()));
  if (c.boundary < 0) {
    b.fail_lane(l, "controller " + std::to_string(b.xi[static_cast<std::size_t>(l)] + 1) +
                       " moves away from or along every boundary: no crossing ahead");
    return false;
  }
  if (c.tau > b.params(l).max_segment_time) {
    b.fail_lane(l, "no boundary crossing within max_segment_time");
    return false;
  }
  return true;
}

namespace {

// Dormand-Prince 5(4) tableau (Hairer, Norsett & Wanner, Table 5.2).
// The flows are autonomous, so the stage times c_i are not needed.
constexpr double a21 = 1.0 / 5;
constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                 a65 = -5103.0 / 18656;
constexpr double a71 = 35.0 / 384, a73 = 500.0 / 1113, a74 = 125.0 / 192, a75 = -2187.0 / 6784, a76 = 11.0 / 84;
constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200, e6 = 22.0 / 525,
                 e7 = -1.0 / 40;

// Per-chunk scratch: seven stages and two state buffers, (n_ode x stride) each.
struct Work {
  int n = 0, S = 0;
  AlignedVector<double> k[7], ytmp, ynew, hh, err, h, t_end;
  AlignedVector<std::int32_t> target;  // boundary the segment ends on
  AlignedVector<std::int64_t> seg_steps;
  // compact scratch for recomputing k1 of lanes that start a new segment
  AlignedVector<double> cx, cu, cp, cdx;
  void resize(int n_, int S_, int m, int np) {
    n = n_;
    S = S_;
    const auto N = static_cast<std::size_t>(n) * S;
    for (auto& v : k) v.assign(N, 0.0);
    ytmp.assign(N, 0.0);
    ynew.assign(N, 0.0);
    hh.assign(static_cast<std::size_t>(S), 0.0);
    err.assign(static_cast<std::size_t>(S), 0.0);
    h.assign(static_cast<std::size_t>(S), 0.0);
    t_end.assign(static_cast<std::size_t>(S), 0.0);
    target.assign(static_cast<std::size_t>(S), -1);
    seg_steps.assign(static_cast<std::size_t>(S), 0);
    cx.assign(N, 0.0);
    cu.assign(static_cast<std::size_t>(std::max(1, m)) * S, 0.0);
    cp.assign(static_cast<std::size_t>(std::max(1, np)) * S, 0.0);
    cdx.assign(N, 0.0);
  }
};

// ytmp = y + hh * sum_j a_j k_j over all rows and lanes.
template <int J>
void combine(int n, int S, const double* y, const double* hh, const double* const (&ks)[J], const double (&a)[J],
             double* out) {
  for (int r = 0; r < n; ++r) {
    const double* yr = y + static_cast<std::size_t>(r) * S;
    double* o = out + static_cast<std::size_t>(r) * S;
#pragma omp simd
    for (int l = 0; l < S; ++l) {
      double acc = 0.0;
      for (int j = 0; j < J; ++j) acc += a[j] * ks[j][static_cast<std::size_t>(r) * S + l];
      o[l] = yr[l] + hh[l] * acc;
    }
  }
}

}  // namespace

void BatchedDopriIntegrator::run(LearnerBatch& b, HitHandler& handler) {
  const HybridSystem& sys = b.system();
  if (!sys.internal_rate_is_input())
    throw Error("the dopri integrator locates events exactly for systems with f_I = u; system '" +
                std::string(sys.name()) + "' is not one (use --integrator cvode)");
  const BatchShape& sh = b.shape();
  const int n = sh.n_ode(), S = b.stride(), B = b.lanes(), m = sh.n_input, np = sh.n_params;
  const DopriOptions& o = options_;
  Work w;
  w.resize(n, S, m, np);
  const double* P = b.sys_params.data();
  auto f = [&](const double* y, double* dy) { sys.flow(S, S, y, b.u.data(), np ? P : nullptr, dy); };

  std::vector<int> starting, hits;
  // Starts a segment for `lanes`: exact crossing time, first step, and k1 = f(y) (one compact
  // flow call for just these lanes, so the batch pays nothing for lanes in mid-segment).
  auto start_segments = [&](const std::vector<int>& lanes) {
    std::vector<int> live;
    for (int l : lanes) {
      if (!b.active(l)) continue;
      Crossing c;
      if (!crossing_or_fail(b, l, c)) continue;
      const auto L = static_cast<std::size_t>(l);
      w.t_end[L] = b.t[L] + c.tau;
      w.target[L] = c.boundary;
      w.seg_steps[L] = 0;
      if (!(w.h[L] > 0.0)) w.h[L] = o.h_init;
      live.push_back(l);
    }
    if (live.empty()) return;
    const int nc = static_cast<int>(live.size()), C = padded_lanes(nc);
    gather_lanes(b.x.data(), n, S, live, C, w.cx.data());  // padded with a real lane
    gather_lanes(b.u.data(), m, S, live, C, w.cu.data());
    gather_lanes(b.sys_params.data(), np, S, live, C, w.cp.data());
    sys.flow(C, C, w.cx.data(), w.cu.data(), np ? w.cp.data() : nullptr, w.cdx.data());
    for (int c = 0; c < nc; ++c) {
      const int l = live[static_cast<std::size_t>(c)];
      for (int r = 0; r < n; ++r) w.k[0][b.at(r, l)] = w.cdx[static_cast<std::size_t>(r) * C + c];
      ++b.rhs_evals[static_cast<std::size_t>(l)];
    }
  };

  for (int l = 0; l < B; ++l) starting.push_back(l);
  start_segments(starting);

  double* y = b.x.data();
  const double* k[7];
  for (int j = 0; j < 7; ++j) k[j] = w.k[j].data();
  while (b.active_count() > 0) {
    for (int l = 0; l < S; ++l) {
      const auto L = static_cast<std::size_t>(l);
      w.hh[L] = (l < B && b.active(l)) ? std::min(w.h[L], w.t_end[L] - b.t[L]) : 0.0;
    }
    const double* hh = w.hh.data();
    {
      const double* ks[1] = {k[0]};
      const double a[1] = {a21};
      combine<1>(n, S, y, hh, ks, a, w.ytmp.data());
      f(w.ytmp.data(), w.k[1].data());
    }
    {
      const double* ks[2] = {k[0], k[1]};
      const double a[2] = {a31, a32};
      combine<2>(n, S, y, hh, ks, a, w.ytmp.data());
      f(w.ytmp.data(), w.k[2].data());
    }
    {
      const double* ks[3] = {k[0], k[1], k[2]};
      const double a[3] = {a41, a42, a43};
      combine<3>(n, S, y, hh, ks, a, w.ytmp.data());
      f(w.ytmp.data(), w.k[3].data());
    }
    {
      const double* ks[4] = {k[0], k[1], k[2], k[3]};
      const double a[4] = {a51, a52, a53, a54};
      combine<4>(n, S, y, hh, ks, a, w.ytmp.data());
      f(w.ytmp.data(), w.k[4].data());
    }
    {
      const double* ks[5] = {k[0], k[1], k[2], k[3], k[4]};
      const double a[5] = {a61, a62, a63, a64, a65};
      combine<5>(n, S, y, hh, ks, a, w.ytmp.data());
      f(w.ytmp.data(), w.k[5].data());
    }
    {
      const double* ks[5] = {k[0], k[2], k[3], k[4], k[5]};
      const double a[5] = {a71, a73, a74, a75, a76};
      combine<5>(n, S, y, hh, ks, a, w.ynew.data());
      f(w.ynew.data(), w.k[6].data());
    }
    // Per-lane scaled RMS error of the embedded 4th-order solution.
    std::fill(w.err.begin(), w.err.end(), 0.0);
    for (int r = 0; r < n; ++r) {
      const std::size_t o_r = static_cast<std::size_t>(r) * S;
      double* err = w.err.data();
#pragma omp simd
      for (int l = 0; l < S; ++l) {
        const std::size_t i = o_r + static_cast<std::size_t>(l);
        const double e = hh[l] * (e1 * k[0][i] + e3 * k[2][i] + e4 * k[3][i] + e5 * k[4][i] + e6 * k[5][i] +
                                  e7 * k[6][i]);
        const double sc = o.atol + o.rtol * std::max(std::abs(y[i]), std::abs(w.ynew[i]));
        err[l] += (e / sc) * (e / sc);
      }
    }
    hits.clear();
    for (int l = 0; l < B; ++l) {
      const auto L = static_cast<std::size_t>(l);
      if (!b.active(l)) continue;
      b.rhs_evals[L] += 6;
      ++b.steps[L];
      const double err = std::sqrt(w.err[L] / n);
      const double hh_l = w.hh[L];
      if (!std::isfinite(err)) {
        std::ostringstream why;
        why << "non-finite state in a dopri step at t=" << b.t[L];
        b.fail_lane(l, why.str());
        continue;
      }
      if (err <= 1.0) {
        const bool last = hh_l == w.t_end[L] - b.t[L];
        for (int r = 0; r < n; ++r) {
          y[b.at(r, l)] = w.ynew[b.at(r, l)];
          w.k[0][b.at(r, l)] = w.k[6][b.at(r, l)];  // FSAL
        }
        b.t[L] = last ? w.t_end[L] : b.t[L] + hh_l;
        const double grow = err == 0.0 ? 5.0 : std::min(5.0, std::max(0.2, 0.9 * std::pow(err, -0.2)));
        // Do not let a short final step shrink the next segment's first step.
        w.h[L] = last ? std::max(w.h[L], hh_l * grow) : hh_l * grow;
        if (last) {
          b.hit[L] = w.target[L];
          hits.push_back(l);
        }
      } else {
        w.h[L] = hh_l * std::max(0.2, 0.9 * std::pow(err, -0.2));
      }
      if (++w.seg_steps[L] > o.max_steps_per_segment) {
        b.fail_lane(l, "dopri: more than max_steps_per_segment steps in one segment");
        continue;
      }
      if (w.h[L] < o.h_min * std::max(1.0, std::abs(b.t[L]))) {
        std::ostringstream why;
        why << "dopri: step size " << w.h[L] << " below h_min at t=" << b.t[L];
        b.fail_lane(l, why.str());
      }
    }
    if (!hits.empty()) {
      handler.on_hits(b, hits);
      start_segments(hits);
    }
  }
}

}  // namespace hybridlearn
