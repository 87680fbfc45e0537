#pragma once
// Brockett's system as set up in Section IV-A of the paper: x_I in [-1, 1]^2, x_E in R,
// k unit-speed constant controllers with k/8 directions drawn uniformly from each of the 8 equal
// sectors of the circle, eta boundaries with normals at angles 2 pi i / eta, offsets random.
#include <cstdint>
#include <memory>

#include "hybridlearn/core/hybrid_system.hpp"
#include "hybridlearn/core/problem.hpp"

namespace hybridlearn {

class BrockettSystem final : public HybridSystem {
 public:
  BrockettSystem();
  std::string_view name() const override { return "brockett"; }
  void flow(int lanes, int stride, const double* x, const double* u, const double* params, double* dx) const override;
  bool internal_rate_is_input() const override { return true; }
  bool has_closed_form() const override { return true; }
  void closed_form(int lanes, int stride, const double* x0, const double* u, const double* params, const double* tau,
                   double* x1) const override;
  std::vector<ReferenceRate> references() const override;
};

// The rate of the sinusoidal optimum (12) on the unit circle (|u| = 1, radius 1): exactly 1.
inline constexpr double kBrockettSinusoidRate = 1.0;
// The best long-run rate of any unit-speed periodic loop in [-1, 1]^2: 2A/L of the square's
// Cheeger set (corners rounded with radius r = 2 / (2 + sqrt(pi))), which equals 2r.
double brockett_upper_bound();

struct BrockettSetup {
  int boundaries = 4;          // eta
  int controllers = 32;        // k, a multiple of 8
  double offset_min = 0.05;    // boundaries stay at least this far from the centre
  // Offsets start uniform in (0, offset_max) (then raised to offset_min); offset_max <= 0 means
  // "as far out as keeps the regular eta-gon inside the box" (1 for eta = 4 and 8).
  double offset_max = 0.0;
};

// Largest common offset that keeps the regular eta-gon (normals at 2 pi i / eta) inside [-1, 1]^2.
double brockett_max_offset(int eta);

// Draws one learner's problem from `seed` (RngStream::instance). Throws ValidationError naming the
// option when the set-up is impossible (k not a positive multiple of 8, eta < 3, ...).
LearningProblem make_brockett_problem(const BrockettSetup& setup, std::uint64_t seed,
                                      std::shared_ptr<const BrockettSystem> system);

}  // namespace hybridlearn
