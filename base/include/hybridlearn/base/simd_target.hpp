#pragma once
// Runtime SIMD dispatch for the lane kernels. The README's build is portable (plain x86-64), and
// the hot lane kernels (the serpent's right-hand side, the corner rule's flight estimates) are
// compiled twice more, for x86-64-v3 (AVX2 + FMA) and x86-64-v4
// (AVX-512 F/BW/DQ/VL + FMA); the first call picks the best one this CPU runs.
//
// Numbers: kernels fuse a*b + c explicitly (sincos.hpp fmadd) and only where the target has FMA,
// so avx2 and avx512 give a lane bit-identical numbers (tests/kernels/simd_target_test.cpp forces
// each), while baseline rounds each product and sum separately and differs from them by rounding
// (~1e-16 relative per right-hand side; docs/performance.md, "SIMD targets").
//
// Override: the environment variable HYBRIDLEARN_SIMD = baseline | avx2 | avx512 (read once, at
// the first call), or set_simd_target(). Asking for a target this build or CPU lacks is an error,
// never a silent fallback.
#include <string>
#include <string_view>
#include <vector>

#if defined(__x86_64__) && !defined(HYBRIDLEARN_NO_X86_TARGETS)
#define HYBRIDLEARN_X86_TARGETS 1
#else
#define HYBRIDLEARN_X86_TARGETS 0
#endif

namespace hybridlearn {

enum class SimdTarget { baseline, avx2, avx512 };

std::string_view to_string(SimdTarget t);       // "baseline", "avx2", "avx512"
std::string_view describe(SimdTarget t);        // what the target's code uses, for --version
// Throws std::invalid_argument naming `text` and the choices.
SimdTarget parse_simd_target(std::string_view text);
// Compiled into this build and supported by this CPU, best last.
std::vector<SimdTarget> supported_simd_targets();
// The target the kernels run: HYBRIDLEARN_SIMD if set (std::invalid_argument when it names an
// unknown or unsupported target), else the best supported.
SimdTarget active_simd_target();
// Tests and benchmarks: make every later kernel call use `t` (std::invalid_argument when unsupported).
void set_simd_target(SimdTarget t);
// "avx512 (x86-64-v4: AVX-512 F/BW/DQ/VL, FMA); portable build" or "...; native build".
std::string simd_summary();

}  // namespace hybridlearn

// The per-target copies: each dispatched function exists once per namespace below, compiled by
// the file of that level (CMakeLists.txt). X(ns) for each namespace of this build, baseline first.
#if HYBRIDLEARN_X86_TARGETS
#define HYBRIDLEARN_FOR_EACH_SIMD_NS(X) X(simd_baseline) X(simd_x86_64_v3) X(simd_x86_64_v4)
#else
#define HYBRIDLEARN_FOR_EACH_SIMD_NS(X) X(simd_baseline)
#endif

// `return ns::call;` for the active target's namespace ns, looked up from the calling namespace.
#if HYBRIDLEARN_X86_TARGETS
#define HYBRIDLEARN_SIMD_DISPATCH(call)                                           \
  switch (::hybridlearn::active_simd_target()) {                                  \
    case ::hybridlearn::SimdTarget::avx512: return simd_x86_64_v4::call;          \
    case ::hybridlearn::SimdTarget::avx2: return simd_x86_64_v3::call;            \
    default: return simd_baseline::call;                                          \
  }
#else
#define HYBRIDLEARN_SIMD_DISPATCH(call) return simd_baseline::call;
#endif
