// The Dormand-Prince lane loops for one SIMD target: included by dopri_lanes.cpp (baseline) and
// dopri_lanes_x86_64_v3.cpp / _v4.cpp, each with its own HYBRIDLEARN_SIMD_NS and -march. No
// fusion anywhere (-ffp-contract=off, no fma calls), so every target gives the same bits.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#include "hybridlearn/base/aligned.hpp"

namespace hybridlearn::HYBRIDLEARN_SIMD_NS {
namespace {

constexpr int kLanes = kLanePad;  // every batch stride is a multiple of it (padded_lanes)

// out = y + hh * sum_j a_j k_j over all rows and the first `cols` lanes.
template <std::size_t J>
void combine(int n, int S, int cols, const double* y, const double* hh, const double* const* ks, const double* a,
             double* out) {
  std::array<double, J> c;
  std::array<const double*, J> k;
  for (std::size_t j = 0; j < J; ++j) {
    c[j] = a[j];
    k[j] = ks[j];
  }
  // S is a multiple of kLanes (padded_lanes): fixed-width inner loops vectorise without the
  // peeling and remainder code an unknown trip count costs on rows this short.
  for (int r = 0; r < n; ++r) {
    const std::size_t o_r = static_cast<std::size_t>(r) * S;
    for (int l0 = 0; l0 < cols; l0 += kLanes) {
#pragma omp simd
      for (int l = l0; l < l0 + kLanes; ++l) {
        double acc = 0.0;
        for (std::size_t j = 0; j < J; ++j) acc += c[j] * k[j][o_r + static_cast<std::size_t>(l)];
        out[o_r + static_cast<std::size_t>(l)] = y[o_r + static_cast<std::size_t>(l)] + hh[l] * acc;
      }
    }
  }
}

}  // namespace

void dopri_combine(int J, int n, int S, int cols, const double* y, const double* hh, const double* const* ks,
                   const double* a, double* out) {
  switch (J) {
    case 1: return combine<1>(n, S, cols, y, hh, ks, a, out);
    case 2: return combine<2>(n, S, cols, y, hh, ks, a, out);
    case 3: return combine<3>(n, S, cols, y, hh, ks, a, out);
    case 4: return combine<4>(n, S, cols, y, hh, ks, a, out);
    default: return combine<5>(n, S, cols, y, hh, ks, a, out);
  }
}

void dopri_error_sums(int n, int S, int cols, const double* y, const double* ynew, const double* hh,
                      const double* const* k, double atol, double rtol, double* err) {
  // Dormand-Prince 5(4) error weights (b_i - b*_i), for k1, k3, k4, k5, k6, k7.
  constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200,
                   e6 = 22.0 / 525, e7 = -1.0 / 40;
  const double *k0 = k[0], *k2 = k[1], *k3 = k[2], *k4 = k[3], *k5 = k[4], *k6 = k[5];
  std::fill(err, err + cols, 0.0);
  for (int r = 0; r < n; ++r) {
    const std::size_t o_r = static_cast<std::size_t>(r) * S;
    for (int l0 = 0; l0 < cols; l0 += kLanes) {
#pragma omp simd
      for (int l = l0; l < l0 + kLanes; ++l) {
        const std::size_t i = o_r + static_cast<std::size_t>(l);
        const double e = hh[l] * (e1 * k0[i] + e3 * k2[i] + e4 * k3[i] + e5 * k4[i] + e6 * k5[i] + e7 * k6[i]);
        const double sc = atol + rtol * std::max(std::abs(y[i]), std::abs(ynew[i]));
        err[l] += (e / sc) * (e / sc);
      }
    }
  }
}

}  // namespace hybridlearn::HYBRIDLEARN_SIMD_NS
