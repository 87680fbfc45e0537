#pragma once
// Per-lane random numbers: xoshiro256** seeded by SplitMix64 from (seed, stream) alone, so a
// lane's numbers never depend on the batch size, chunking or thread count. Uniform doubles are
// made here (not by <random>'s distributions, whose output is implementation-defined), so the
// same seed gives the same numbers with every standard library.
#include <cstdint>

namespace hybridlearn {

inline std::uint64_t splitmix64(std::uint64_t& s) {
  std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Mixes a base seed and an index into a new seed (used for per-learner seeds in a sweep).
inline std::uint64_t derive_seed(std::uint64_t base, std::uint64_t index) {
  std::uint64_t s = base ^ (0xD1B54A32D192ED03ull * (index + 1));
  splitmix64(s);
  return splitmix64(s);
}

struct RngState {
  std::uint64_t s[4];
};

// Well-known streams of one learner: the problem instance (controllers, initial boundaries) and
// the learner's own choices are kept apart so that changing the learner mode does not change
// the controllers drawn for a seed.
enum class RngStream : std::uint64_t { instance = 0, learner = 1, search = 2 };

inline RngState rng_seed(std::uint64_t seed, RngStream stream) {
  std::uint64_t sm = seed ^ (0x632BE59BD9B4E019ull * (static_cast<std::uint64_t>(stream) + 1));
  RngState r;
  for (auto& w : r.s) w = splitmix64(sm);
  return r;
}

inline std::uint64_t rng_next(RngState& r) {
  auto rotl = [](std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); };
  const std::uint64_t result = rotl(r.s[1] * 5, 7) * 9;
  const std::uint64_t t = r.s[1] << 17;
  r.s[2] ^= r.s[0];
  r.s[3] ^= r.s[1];
  r.s[1] ^= r.s[2];
  r.s[0] ^= r.s[3];
  r.s[2] ^= t;
  r.s[3] = rotl(r.s[3], 45);
  return result;
}

// Uniform in [0, 1) with 53 random bits.
inline double rng_uniform(RngState& r) { return static_cast<double>(rng_next(r) >> 11) * 0x1.0p-53; }

inline double rng_uniform(RngState& r, double lo, double hi) { return lo + (hi - lo) * rng_uniform(r); }

// Uniform integer in [0, n) by Lemire's multiply-shift on the top 32 bits (bias < n / 2^32,
// negligible for n of a few hundred controllers).
inline std::uint32_t rng_index(RngState& r, std::uint32_t n) {
  return static_cast<std::uint32_t>(((rng_next(r) >> 32) * static_cast<std::uint64_t>(n)) >> 32);
}

// Simple object wrapper for code that owns one stream.
class Rng {
 public:
  Rng(std::uint64_t seed, RngStream stream) : st_(rng_seed(seed, stream)) {}
  double uniform() { return rng_uniform(st_); }
  double uniform(double lo, double hi) { return rng_uniform(st_, lo, hi); }
  std::uint32_t index(std::uint32_t n) { return rng_index(st_, n); }
  RngState& state() { return st_; }

 private:
  RngState st_;
};

}  // namespace hybridlearn
