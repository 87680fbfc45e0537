#include "hybridlearn/kernels/brockett.hpp"

namespace hybridlearn::kernels {

void brockett_flow(int lanes, int stride, const double* __restrict x, const double* __restrict u,
                   double* __restrict dx) {
  const double* x1 = x;
  const double* x2 = x + stride;
  const double* u1 = u;
  const double* u2 = u + stride;
#pragma omp simd
  for (int l = 0; l < lanes; ++l) {
    const double e = x1[l] * u2[l] - x2[l] * u1[l];
    dx[l] = u1[l];
    dx[stride + l] = u2[l];
    dx[2 * stride + l] = e;
    dx[3 * stride + l] = e;
  }
}

void brockett_closed_form(int lanes, int stride, const double* __restrict x0, const double* __restrict u,
                          const double* __restrict tau, double* __restrict x1) {
#pragma omp simd
  for (int l = 0; l < lanes; ++l) {
    const double a = x0[l], b = x0[stride + l], ua = u[l], ub = u[stride + l], t = tau[l];
    const double e = a * ub - b * ua;
    x1[l] = a + ua * t;
    x1[stride + l] = b + ub * t;
    x1[2 * stride + l] = x0[2 * stride + l] + e * t;
    x1[3 * stride + l] = x0[3 * stride + l] + e * t;
  }
}

}  // namespace hybridlearn::kernels
