#include "dopri_lanes.hpp"

#include "hybridlearn/base/simd_target.hpp"

#define HYBRIDLEARN_SIMD_NS simd_baseline
#include "dopri_lanes.inc"
#undef HYBRIDLEARN_SIMD_NS

#define HYBRIDLEARN_DECLARE_DOPRI_LANES(ns)                                                                   \
  namespace hybridlearn::ns {                                                                                \
  void dopri_combine(int J, int n, int S, int cols, const double* y, const double* hh,                       \
                     const double* const* ks, const double* a, double* out);                                 \
  void dopri_error_sums(int n, int S, int cols, const double* y, const double* ynew, const double* hh,        \
                        const double* const* k, double atol, double rtol, double* err);                      \
  }
HYBRIDLEARN_FOR_EACH_SIMD_NS(HYBRIDLEARN_DECLARE_DOPRI_LANES)
#undef HYBRIDLEARN_DECLARE_DOPRI_LANES

namespace hybridlearn {

void dopri_combine(int J, int n, int S, int cols, const double* y, const double* hh, const double* const* ks,
                   const double* a, double* out) {
  HYBRIDLEARN_SIMD_DISPATCH(dopri_combine(J, n, S, cols, y, hh, ks, a, out))
}

void dopri_error_sums(int n, int S, int cols, const double* y, const double* ynew, const double* hh,
                      const double* const* k, double atol, double rtol, double* err) {
  HYBRIDLEARN_SIMD_DISPATCH(dopri_error_sums(n, S, cols, y, ynew, hh, k, atol, rtol, err))
}

}  // namespace hybridlearn
