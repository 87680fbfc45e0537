#include "dopri_lanes.hpp"

#include "hybridlearn/core/simd_target.hpp"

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
#if HYBRIDLEARN_X86_TARGETS
HYBRIDLEARN_DECLARE_DOPRI_LANES(simd_x86_64_v3)
HYBRIDLEARN_DECLARE_DOPRI_LANES(simd_x86_64_v4)
#endif

namespace hybridlearn {

void dopri_combine(int J, int n, int S, int cols, const double* y, const double* hh, const double* const* ks,
                   const double* a, double* out) {
  switch (active_simd_target()) {
#if HYBRIDLEARN_X86_TARGETS
    case SimdTarget::avx512: return simd_x86_64_v4::dopri_combine(J, n, S, cols, y, hh, ks, a, out);
    case SimdTarget::avx2: return simd_x86_64_v3::dopri_combine(J, n, S, cols, y, hh, ks, a, out);
#endif
    default: return simd_baseline::dopri_combine(J, n, S, cols, y, hh, ks, a, out);
  }
}

void dopri_error_sums(int n, int S, int cols, const double* y, const double* ynew, const double* hh,
                      const double* const* k, double atol, double rtol, double* err) {
  switch (active_simd_target()) {
#if HYBRIDLEARN_X86_TARGETS
    case SimdTarget::avx512: return simd_x86_64_v4::dopri_error_sums(n, S, cols, y, ynew, hh, k, atol, rtol, err);
    case SimdTarget::avx2: return simd_x86_64_v3::dopri_error_sums(n, S, cols, y, ynew, hh, k, atol, rtol, err);
#endif
    default: return simd_baseline::dopri_error_sums(n, S, cols, y, ynew, hh, k, atol, rtol, err);
  }
}

}  // namespace hybridlearn
