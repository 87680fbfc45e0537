#pragma once
// The Dormand-Prince integrator's loops over lanes (dopri_lanes.inc), dispatched to the SIMD
// target (base/simd_target.hpp). Rows of `S` lanes, element (row, lane) at [row * S + lane]; both
// work on the first `cols` columns (a multiple of kLanePad; offset the pointers for a later range).
namespace hybridlearn {

// out = y + hh o sum_{j < J} a[j] ks[j], J in 1..5.
void dopri_combine(int J, int n, int S, int cols, const double* y, const double* hh, const double* const* ks,
                   const double* a, double* out);
// err[l] = sum over rows of (hh[l] (e . k)(row, l) / (atol + rtol max(|y|, |ynew|)))^2, with k the
// stages k1, k3, k4, k5, k6, k7 in that order.
void dopri_error_sums(int n, int S, int cols, const double* y, const double* ynew, const double* hh,
                      const double* const* k, double atol, double rtol, double* err);

}  // namespace hybridlearn
