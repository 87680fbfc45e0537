// The serpent's fast kernel: the body of serpent_flow for one SIMD target. Included once per
// target by serpent.cpp (baseline) and serpent_x86_64_v3.cpp / serpent_x86_64_v4.cpp, each with
// its own HYBRIDLEARN_SIMD_NS and compiler flags (CMakeLists.txt, simd_target.hpp). Everything
// here has internal linkage or lives in that namespace, so the copies never mix.
#include <cmath>
#include <cstddef>
#include <numbers>

#include "hybridlearn/kernels/serpent.hpp"
#include "hybridlearn/kernels/sincos.hpp"

// Vectorisation, checked with -fopt-info-vec-optimized (GCC 12.2, -O3 -std=c++20 -fopenmp-simd):
// in every drag reading and in both the full- and the partial-block code, the two per-link loops
// of link_step (kinematics + sincos, then the drag sums) and the block set-up and division loops
// are "loop vectorized", with 16-byte vectors for plain x86-64 and 32-byte vectors with
// -march=native (an AVX-512 machine, where GCC prefers 256-bit vectors). The one exception is
// the 8-element sqrt loop of the isotropic and prose readings: it vectorises only with
// -fno-math-errno (see link_step). The loops over links and blocks are not meant to vectorise.
// Measured, N = 15, 64 lanes, one core: reference ~200 ns per lane per right-hand side, this
// kernel ~80 ns (plain x86-64) and ~28 ns (-march=native, componentwise).

namespace hybridlearn::kernels {
namespace {

constexpr int kBlock = 8;
constexpr double kEps2 = kSerpentProseEps * kSerpentProseEps;

inline std::size_t at(int row, int stride, int lane) {
  return static_cast<std::size_t>(row) * static_cast<std::size_t>(stride) + static_cast<std::size_t>(lane);
}

// Running per-lane sums over the links of one block of 8 lanes.
struct alignas(64) Acc {
  double phi[kBlock], phid[kBlock];  // phi_i, phi_dot_i of the current link
  double vx[kBlock], vy[kBlock];     // velocity of joint J_{i-1}: head velocity + sum_{j<i} l_j phid_j e_perp(phi_j)
  double fx[kBlock], fy[kBlock], ms[kBlock];
};

// The squared norm the isotropic and prose readings take the root of (the others need none).
template <SerpentDrag D>
inline double drag_norm2(double px, double py) {
  if constexpr (D == SerpentDrag::prose) return fmadd(px, px, fmadd(py, py, kEps2));
  return fmadd(px, px, py * py);
}

// One link's fin drag (13) added to the force (fx, fy): its joint's velocity (px, py), its rate
// phid, nrm = sqrt(drag_norm2) where the reading needs it. The one statement of each reading, for
// the lane-block kernel and the one-lane kernel alike.
template <SerpentDrag D>
inline void add_drag(double cc, double px, double py, double phid, double nrm, double& fx, double& fy) {
  if constexpr (D == SerpentDrag::componentwise) {
    fx = fmadd(-cc, px * std::abs(px), fx);
    fy = fmadd(-cc, py * std::abs(py), fy);
  } else if constexpr (D == SerpentDrag::isotropic) {
    const double g = cc * nrm;
    fx = fmadd(-g, px, fx);
    fy = fmadd(-g, py, fy);
  } else if constexpr (D == SerpentDrag::prose) {
    const double g = (cc * (phid * phid)) / nrm;
    fx = fmadd(-g, px, fx);
    fy = fmadd(-g, py, fy);
  } else {
    fx = fmadd(-cc, px * px, fx);
    fy = fmadd(-cc, py * py, fy);
  }
}

// One link for 8 lanes; th, ui, li, mi, ci point at 8 consecutive values (a row of the batch or a
// gathered copy: the arithmetic is the same either way, so the results are too).
template <SerpentDrag D>
inline void link_step(Acc& a, const double* __restrict th, const double* __restrict ui,
                      const double* __restrict li, const double* __restrict mi, const double* __restrict ci) {
  constexpr bool kNorm = D == SerpentDrag::isotropic || D == SerpentDrag::prose;
  alignas(64) double px[kBlock], py[kBlock], nrm[kBlock];
#pragma omp simd
  for (int l = 0; l < kBlock; ++l) {
    const double phi = a.phi[l] + th[l];
    const double phid = a.phid[l] + ui[l];
    a.phi[l] = phi;
    a.phid[l] = phid;
    double s, c;
    sincos_lane(phi, s, c);
    const double w = li[l] * phid;  // speed of J_i relative to J_{i-1}
    const double hw = 0.5 * w;
    px[l] = fmadd(-hw, s, a.vx[l]);
    py[l] = fmadd(hw, c, a.vy[l]);
    a.vx[l] = fmadd(-w, s, a.vx[l]);
    a.vy[l] = fmadd(w, c, a.vy[l]);
    if constexpr (kNorm) nrm[l] = drag_norm2<D>(px[l], py[l]);
  }
  // sqrt in a loop of its own: unless built with -fno-math-errno, GCC keeps a call to libm's sqrt
  // (for errno) beside the instruction, and a loop with a call does not vectorise. This way only
  // these 8 square roots stay scalar (sqrtsd, IEEE-exact like sqrtpd: the same bits either way).
  if constexpr (kNorm) {
#pragma omp simd
    for (int l = 0; l < kBlock; ++l) nrm[l] = std::sqrt(nrm[l]);
  }
#pragma omp simd
  for (int l = 0; l < kBlock; ++l) {
    add_drag<D>(ci[l], px[l], py[l], a.phid[l], kNorm ? nrm[l] : 0.0, a.fx[l], a.fy[l]);
    a.ms[l] = a.ms[l] + mi[l];
  }
}

// The n <= 8 lanes [base, base + n). Full: read as a whole block of rows [base, base + 8), which
// must exist (n < 8 only where the rows have room: flow_blocks); else gathered into a full block
// whose missing lanes repeat lane `base`, so that nothing is read or written past the lanes.
template <SerpentDrag D, bool Full>
void block(int N, int S, const double* __restrict x, const double* __restrict u, const double* __restrict p,
           double* __restrict dx, int base, int n) {
  Acc a;
  alignas(64) double xd[kBlock], yd[kBlock];
  auto gather = [&](const double* row, double* out) {
    for (int l = 0; l < kBlock; ++l) out[l] = row[l < n ? l : 0];
  };
  if constexpr (Full) {
#pragma omp simd
    for (int l = 0; l < kBlock; ++l) {
      xd[l] = x[at(N + 2, S, base + l)];
      yd[l] = x[at(N + 3, S, base + l)];
    }
  } else {
    gather(x + at(N + 2, S, base), xd);
    gather(x + at(N + 3, S, base), yd);
  }
#pragma omp simd
  for (int l = 0; l < kBlock; ++l) {
    a.phi[l] = std::numbers::pi;
    a.phid[l] = 0.0;
    a.vx[l] = xd[l];
    a.vy[l] = yd[l];
    a.fx[l] = a.fy[l] = a.ms[l] = 0.0;
  }
  for (int i = 0; i < N; ++i) {
    const double* th = x + at(i, S, base);
    const double* ui = u + at(i, S, base);
    const double* li = p + at(i, S, base);
    const double* mi = p + at(N + i, S, base);
    const double* ci = p + at(2 * N + i, S, base);
    if constexpr (Full) {
      link_step<D>(a, th, ui, li, mi, ci);
    } else {
      alignas(64) double g[5][kBlock];
      gather(th, g[0]);
      gather(ui, g[1]);
      gather(li, g[2]);
      gather(mi, g[3]);
      gather(ci, g[4]);
      link_step<D>(a, g[0], g[1], g[2], g[3], g[4]);
    }
  }
  alignas(64) double ax[kBlock], ay[kBlock];
#pragma omp simd
  for (int l = 0; l < kBlock; ++l) {
    ax[l] = a.fx[l] / a.ms[l];
    ay[l] = a.fy[l] / a.ms[l];
  }
  const int nl = n;  // (a full block read for a short tail writes only its n lanes)
  for (int i = 0; i < N; ++i) {
    const double* ui = u + at(i, S, base);
    double* out = dx + at(i, S, base);
#pragma omp simd
    for (int l = 0; l < nl; ++l) out[l] = ui[l];
  }
  double* dxx = dx + at(N, S, base);
  double* dxy = dx + at(N + 1, S, base);
  double* dvx = dx + at(N + 2, S, base);
  double* dvy = dx + at(N + 3, S, base);
  double* dr = dx + at(N + 4, S, base);
#pragma omp simd
  for (int l = 0; l < nl; ++l) {
    dxx[l] = xd[l];
    dxy[l] = yd[l];
    dvx[l] = ax[l];
    dvy[l] = ay[l];
    dr[l] = xd[l];
  }
}

// One lane, vectorised over its links instead of over lanes: what a block of one or two lanes
// costs in block() is a whole block's sincos per link. The links go in chunks of 8: the angle and
// rate prefix sums and the velocity and drag recurrences run link by link, as in link_step, and
// only the sincos of the chunk's 8 angles runs as a vector. Every operation on a value is the one
// link_step does, in the same order, so the results are bit-identical to the lane's in a block
// (SerpentKernel.LaneResultIndependentOfPosition).
template <SerpentDrag D>
void one_lane(int N, int S, const double* __restrict x, const double* __restrict u, const double* __restrict p,
              double* __restrict dx, int lane) {
  const double xd = x[at(N + 2, S, lane)], yd = x[at(N + 3, S, lane)];
  double phi = std::numbers::pi, phid = 0.0, vx = xd, vy = yd, fx = 0.0, fy = 0.0, ms = 0.0;
  for (int i0 = 0; i0 < N; i0 += kBlock) {
    const int m = N - i0 < kBlock ? N - i0 : kBlock;
    alignas(64) double ph[kBlock] = {}, pd[kBlock], sn[kBlock], cs[kBlock];
    for (int j = 0; j < m; ++j) {
      phi = phi + x[at(i0 + j, S, lane)];
      phid = phid + u[at(i0 + j, S, lane)];
      ph[j] = phi;
      pd[j] = phid;
    }
#pragma omp simd
    for (int j = 0; j < kBlock; ++j) sincos_lane(ph[j], sn[j], cs[j]);
    for (int j = 0; j < m; ++j) {
      const int i = i0 + j;
      const double li = p[at(i, S, lane)], mi = p[at(N + i, S, lane)], cc = p[at(2 * N + i, S, lane)];
      const double w = li * pd[j];
      const double hw = 0.5 * w;
      const double px = fmadd(-hw, sn[j], vx);
      const double py = fmadd(hw, cs[j], vy);
      vx = fmadd(-w, sn[j], vx);
      vy = fmadd(w, cs[j], vy);
      constexpr bool kNorm = D == SerpentDrag::isotropic || D == SerpentDrag::prose;
      add_drag<D>(cc, px, py, pd[j], kNorm ? std::sqrt(drag_norm2<D>(px, py)) : 0.0, fx, fy);
      ms = ms + mi;
    }
  }
  for (int i = 0; i < N; ++i) dx[at(i, S, lane)] = u[at(i, S, lane)];
  dx[at(N, S, lane)] = xd;
  dx[at(N + 1, S, lane)] = yd;
  dx[at(N + 2, S, lane)] = fx / ms;
  dx[at(N + 3, S, lane)] = fy / ms;
  dx[at(N + 4, S, lane)] = xd;
}

// A tail of at most this many lanes runs lane by lane (one_lane); a longer one as a block.
constexpr int kOneLaneTail = 1;

// The tail of lanes - full < 8 lanes: lane by lane when it is one lane; as a full block when the
// rows have room for one (a batch's stride is a multiple of 8: the padding lanes are read, their
// values dropped, never written); else gathered. The gathered block costs ~4x a full one (504
// against 125 ns at N = 15: eight scalar stores per row, then a vector load of them), so it is
// kept for callers whose rows end with the lanes.
template <SerpentDrag D>
void flow_blocks(int N, int lanes, int S, const double* x, const double* u, const double* p, double* dx) {
  const int full = lanes / kBlock * kBlock;
  for (int b = 0; b < full; b += kBlock) block<D, true>(N, S, x, u, p, dx, b, kBlock);
  const int n = lanes - full;
  if (n == 0) return;
  if (n <= kOneLaneTail) {
    for (int l = full; l < lanes; ++l) one_lane<D>(N, S, x, u, p, dx, l);
  } else if (full + kBlock <= S) {
    block<D, true>(N, S, x, u, p, dx, full, n);
  } else {
    block<D, false>(N, S, x, u, p, dx, full, n);
  }
}

}  // namespace

namespace HYBRIDLEARN_SIMD_NS {

void serpent_flow_fast(int links, SerpentDrag drag, int lanes, int stride, const double* x, const double* u,
                       const double* params, double* dx) {
  switch (drag) {
    case SerpentDrag::componentwise:
      flow_blocks<SerpentDrag::componentwise>(links, lanes, stride, x, u, params, dx);
      break;
    case SerpentDrag::isotropic:
      flow_blocks<SerpentDrag::isotropic>(links, lanes, stride, x, u, params, dx);
      break;
    case SerpentDrag::prose:
      flow_blocks<SerpentDrag::prose>(links, lanes, stride, x, u, params, dx);
      break;
    case SerpentDrag::literal:
      flow_blocks<SerpentDrag::literal>(links, lanes, stride, x, u, params, dx);
      break;
  }
}

}  // namespace HYBRIDLEARN_SIMD_NS
}  // namespace hybridlearn::kernels
