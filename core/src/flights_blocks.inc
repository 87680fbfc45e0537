// The body of axis_flight_estimates for one SIMD target: included by flights.cpp (baseline) and
// flights_x86_64_v3.cpp / _v4.cpp, each with its own HYBRIDLEARN_SIMD_NS and -march.
#include <limits>

#include "hybridlearn/core/flights.hpp"

namespace hybridlearn::HYBRIDLEARN_SIMD_NS {

void axis_flight_estimates(int axes, int k, const float* __restrict recip, const float* __restrict room_up,
                           const float* __restrict room_down, float* __restrict t) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
#pragma omp simd
  for (int a = 0; a < k; ++a) t[a] = kInf;
  for (int j = 0; j < axes; ++j) {
    const float up = room_up[j], down = -room_down[j];
    const float* r = recip + static_cast<long>(j) * k;
#pragma omp simd
    for (int a = 0; a < k; ++a) {
      // r is NaN where u_a(j) = 0: both products are NaN, and `v < t` ignores them.
      const float ra = r[a], pu = up * ra, pd = down * ra;
      const float v = ra > 0.0f ? pu : pd;
      t[a] = v < t[a] ? v : t[a];
    }
  }
#pragma omp simd
  for (int a = 0; a < k; ++a) t[a] = t[a] > 0.0f ? t[a] : 0.0f;
}

}  // namespace hybridlearn::HYBRIDLEARN_SIMD_NS
