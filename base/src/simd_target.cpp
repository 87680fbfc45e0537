#include "hybridlearn/base/simd_target.hpp"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace hybridlearn {
namespace {

bool cpu_runs(SimdTarget t) {
#if HYBRIDLEARN_X86_TARGETS
  __builtin_cpu_init();
  // The features of x86-64-v3 / -v4 that the compiler may use, one by one (clang 14 does not know
  // the level names); libgcc's and compiler-rt's checks include the OS's saving of the registers.
  const bool v3 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
                  __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2") && __builtin_cpu_supports("popcnt");
  if (t == SimdTarget::avx2) return v3;
  if (t == SimdTarget::avx512)
    return v3 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512cd");
#endif
  return t == SimdTarget::baseline;
}

std::string supported_list() {
  std::string s;
  for (SimdTarget t : supported_simd_targets()) s += (s.empty() ? "" : ", ") + std::string(to_string(t));
  return s;
}

SimdTarget checked(SimdTarget t, const std::string& source) {
  if (cpu_runs(t)) return t;
  throw std::invalid_argument(source + ": SIMD target '" + std::string(to_string(t)) + "' is not supported by this " +
                              (HYBRIDLEARN_X86_TARGETS ? "CPU" : "build") + " (supported: " + supported_list() + ")");
}

SimdTarget initial_target() {
  const char* env = std::getenv("HYBRIDLEARN_SIMD");
  if (!env || !*env) return supported_simd_targets().back();
  const std::string source = std::string("HYBRIDLEARN_SIMD=") + env;
  SimdTarget t;
  try {
    t = parse_simd_target(env);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }
  return checked(t, source);
}

constexpr int kUnset = -1;
std::atomic<int> g_target{kUnset};

}  // namespace

std::string_view to_string(SimdTarget t) {
  switch (t) {
    case SimdTarget::avx2: return "avx2";
    case SimdTarget::avx512: return "avx512";
    default: return "baseline";
  }
}

std::string_view describe(SimdTarget t) {
  switch (t) {
    case SimdTarget::avx2: return "x86-64-v3: AVX2, FMA";
    case SimdTarget::avx512: return "x86-64-v4: AVX-512 F/BW/DQ/VL, FMA";
    default: return "the build's own flags";
  }
}

SimdTarget parse_simd_target(std::string_view text) {
  for (SimdTarget t : {SimdTarget::baseline, SimdTarget::avx2, SimdTarget::avx512})
    if (text == to_string(t)) return t;
  throw std::invalid_argument("unknown SIMD target '" + std::string(text) + "' (expected baseline, avx2 or avx512)");
}

std::vector<SimdTarget> supported_simd_targets() {
  std::vector<SimdTarget> out;
  for (SimdTarget t : {SimdTarget::baseline, SimdTarget::avx2, SimdTarget::avx512})
    if (cpu_runs(t)) out.push_back(t);
  return out;
}

SimdTarget active_simd_target() {
  int t = g_target.load(std::memory_order_relaxed);
  if (t == kUnset) {
    int expected = kUnset;
    g_target.compare_exchange_strong(expected, static_cast<int>(initial_target()));
    t = g_target.load(std::memory_order_relaxed);
  }
  return static_cast<SimdTarget>(t);
}

void set_simd_target(SimdTarget t) { g_target.store(static_cast<int>(checked(t, "set_simd_target")), std::memory_order_relaxed); }

std::string simd_summary() {
  const SimdTarget t = active_simd_target();
#if defined(HYBRIDLEARN_NATIVE_BUILD)
  const char* build = "native build (-march=native)";
#else
  const char* build = "portable build";
#endif
  return std::string(to_string(t)) + " (" + std::string(describe(t)) + "); " + build;
}

}  // namespace hybridlearn
