#include "hybridlearn/kernels/sincos.hpp"

namespace hybridlearn::kernels {

void sincos_lanes(int n, const double* __restrict x, double* __restrict s, double* __restrict c) {
#pragma omp simd
  for (int i = 0; i < n; ++i) sincos_lane(x[i], s[i], c[i]);
}

}  // namespace hybridlearn::kernels
