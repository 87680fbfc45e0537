// libFuzzer target: any bytes given to the sweep-config parser either parse or throw a
// hybridlearn::Error naming the problem; nothing else (no crash, no other exception, no sanitizer
// report, no hang).
#include <cstddef>
#include <cstdint>
#include <string>

#include "hybridlearn/sweep/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > 4096) return 0;  // configs are small; long inputs only slow the search
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    // Small systems only: instrumented, a 122-link serpent's validation alone takes > 10 s (0.4 s
    // in a release build), which libFuzzer would report as a hang. Larger sizes are an error here.
    hybridlearn::SweepLimits limits;
    limits.max_boundaries = 64;
    limits.max_controllers = 512;
    limits.max_links = 12;
    limits.max_points = 64;
    const hybridlearn::SweepConfig c = hybridlearn::parse_sweep_config_text(text, "fuzz.toml", limits);
    if (c.learner_count() < 1 || c.config_hash.size() != 16) __builtin_trap();
  } catch (const hybridlearn::Error&) {
  }
  return 0;
}
