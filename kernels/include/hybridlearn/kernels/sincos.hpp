#pragma once
// A deterministic, vectorisable sin/cos pair for the lane kernels.
//
// Why not std::sin/std::cos: a batch kernel must give bit-identical results for a lane whether the
// lane goes through the vector body of a loop or a scalar remainder, and libm (scalar) and libmvec
// (vector) differ by ulps. This routine is IEEE arithmetic plus integer bit masks, so the scalar
// and the vector code the compiler makes from it round identically.
//
// Fused multiply-adds are written out (fmadd below), never left to the compiler: GCC's default is
// -ffp-contract=fast even with -std=c++20 (only ISO C turns it off), and contraction is free to
// fuse one use of an expression and not another. Build the kernels with -ffp-contract=off (and
// never -ffast-math) so that only the explicit fmadd fuse; results then depend on the target's
// FMA support (one rounding or two) but not on the code path.
//
// Method: Cody-Waite reduction x = k pi/2 + r, k = nearest integer to x 2/pi by the 1.5*2^52
// magic-number rounding (which also leaves k mod 4 in the low mantissa bits, for the quadrant);
// pi/2 split in three parts (32 + 32 + 53 bits, so k*P1 and k*P2 are exact products for
// |k| < 2^21); fdlibm's minimax polynomials for sin and cos on [-pi/4, pi/4] (error < 2^-58);
// the quadrant chosen by bit masks. Measured against glibc (tests/kernels/sincos_test.cpp), with
// and without FMA: at most 1.2e-16 absolute error for |x| <= 1e5 (bounds asserted: 4e-16 for
// |x| <= 200, 1e-13 to 1e5). Valid for |x| < 2^51 (the rounding trick); NaN and +-inf give NaN.
// Vectorises: GCC 12 -O3 -std=c++20 -fopenmp-simd reports "loop vectorized using 16 byte
// vectors" for sincos_lanes (plain x86-64, SSE2) and 32 byte vectors with -march=native (an
// AVX-512 machine, where GCC prefers 256-bit vectors; 64 with -mprefer-vector-width=512).
#include <bit>
#include <cmath>
#include <cstdint>

// Each SIMD target's translation unit (kernels/src/serpent_<target>.cpp, simd_target.hpp) defines
// HYBRIDLEARN_SIMD_NS before including this header, so its copies of these inline functions,
// compiled for its instruction set, get their own names: the linker can then never hand an
// AVX-512 copy to baseline code (an ODR violation and a SIGILL on older CPUs).
#ifndef HYBRIDLEARN_SIMD_NS
#define HYBRIDLEARN_SIMD_NS simd_baseline
#endif

namespace hybridlearn::kernels {
inline namespace HYBRIDLEARN_SIMD_NS {

// a*b + c: one fused instruction where the target has a fast FMA (x86-64 with -mfma or
// -march=native, AArch64), else a rounded product and a rounded sum. std::fma then compiles to
// the instruction and vectorises; it is never the slow software fma.
inline double fmadd(double a, double b, double c) {
#if defined(__FP_FAST_FMA)
  return std::fma(a, b, c);
#else
  return a * b + c;
#endif
}

inline void sincos_lane(double x, double& s, double& c) {
  constexpr double kTwoOverPi = 0x1.45f306dc9c883p-1;
  constexpr double kMagic = 0x1.8p52;      // adding it rounds to an integer (ties to even)
  constexpr double kP1 = 0x1.921fb544p+0;  // pi/2 = P1 + P2 + P3 + O(1e-37)
  constexpr double kP2 = 0x1.0b4611a6p-34;
  constexpr double kP3 = 0x1.3198a2e037073p-69;
  // fdlibm __kernel_sin / __kernel_cos coefficients.
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                   S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                   S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                   C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                   C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;

  const double t = fmadd(x, kTwoOverPi, kMagic);
  const double k = t - kMagic;
  // The mantissa of t holds k + 2^51 in its low bits (2^51 is a multiple of 4), so its two lowest
  // bits are k mod 4, negative k included: no float-to-int conversion (which plain x86-64 cannot
  // vectorise for 64-bit integers) and no compare.
  const std::uint64_t q = std::bit_cast<std::uint64_t>(t);
  // x - k*P1 is exact (Sterbenz; k*P1 is an exact product), and so is k*P2.
  const double r = fmadd(-k, kP3, fmadd(-k, kP2, fmadd(-k, kP1, x)));

  const double z = r * r;
  const double ps = fmadd(z, fmadd(z, fmadd(z, fmadd(z, fmadd(z, S6, S5), S4), S3), S2), S1);
  const double sin_r = fmadd(z * r, ps, r);
  const double cpoly = z * fmadd(z, fmadd(z, fmadd(z, fmadd(z, fmadd(z, C6, C5), C4), C3), C2), C1);
  const double hz = 0.5 * z;
  const double w = 1.0 - hz;
  const double cos_r = w + fmadd(z, cpoly, (1.0 - w) - hz);  // fdlibm: (1 - w) - hz recovers w's rounding

  // Quadrant q: sin x = (S, C, -S, -C)[q], cos x = (C, -S, -C, S)[q]. Selected with bit masks and
  // the sign flipped by xor: integer and/or/xor/shift/sub vectorise even on SSE2, which has no
  // 64-bit integer compare to make a select mask from (GCC then refuses `cond ? a : b`).
  const std::uint64_t sb = std::bit_cast<std::uint64_t>(sin_r), cb = std::bit_cast<std::uint64_t>(cos_r);
  const std::uint64_t swap = 0 - (q & 1u);  // all ones when q is odd
  const std::uint64_t s0 = (sb & ~swap) | (cb & swap);
  const std::uint64_t c0 = (cb & ~swap) | (sb & swap);
  s = std::bit_cast<double>(s0 ^ ((q & 2u) << 62));         // negative for q = 2, 3
  c = std::bit_cast<double>(c0 ^ (((q + 1u) & 2u) << 62));  // negative for q = 1, 2
}

}  // namespace HYBRIDLEARN_SIMD_NS

// sin and cos of x[0..n) into s, c: a '#pragma omp simd' loop over sincos_lane (benchmarks, tests).
void sincos_lanes(int n, const double* x, double* s, double* c);

}  // namespace hybridlearn::kernels
