#pragma once
// The N-link swimming serpent as set up in Section IV-C of the paper: x_I = theta in [-pi, pi]^N,
// x_E = (x, y, xdot, ydot), u = theta_dot, reward rate R = xdot; 2N axis-aligned boundaries (a
// "hyper rectangular prism"), k >= 2N constant controllers from one of four libraries (the paper's
// random one by default), with an inward controller at every face. Kinematics, state layout and the drag readings: kernels/serpent.hpp.
#include <cstdint>
#include <memory>
#include <numbers>
#include <string_view>

#include <Eigen/Dense>

#include "hybridlearn/core/hybrid_system.hpp"
#include "hybridlearn/core/learner_params.hpp"
#include "hybridlearn/core/problem.hpp"
#include "hybridlearn/base/rng.hpp"
#include "hybridlearn/kernels/serpent.hpp"

namespace hybridlearn {

class SerpentSystem final : public HybridSystem {
 public:
  // Bounds [-pi, pi]^N; n_I = N, n_E = 4, m = N. Throws ValidationError("--links", ...) for links < 1.
  explicit SerpentSystem(int links, kernels::SerpentDrag drag = kernels::SerpentDrag::componentwise);
  std::string_view name() const override { return "serpent"; }
  int links() const noexcept { return n_internal(); }
  kernels::SerpentDrag drag() const noexcept { return drag_; }
  // Per-lane rows [l_1..l_N; m_1..m_N; c_1..c_N].
  int n_params() const override { return 3 * links(); }
  void flow(int lanes, int stride, const double* x, const double* u, const double* params, double* dx) const override;
  bool internal_rate_is_input() const override { return true; }
  // No known optimum to report against.
  std::vector<ReferenceRate> references() const override { return {}; }

 private:
  kernels::SerpentDrag drag_;
};

// "componentwise", "isotropic", "prose", "literal"; ValidationError("--drag", ...) otherwise.
kernels::SerpentDrag parse_serpent_drag(std::string_view name);
std::string_view to_string(kernels::SerpentDrag drag);

// Libraries of primitive controllers u in [-1, 1]^N (docs/systems.md, "Controller libraries"):
// random = the paper's (components uniform), pairs = two joints moved together, wave = a travelling
// body wave A sin(2 pi i / lambda + phi), sparse = one joint at a time.
enum class SerpentLibrary { random, pairs, wave, sparse };

// "random", "pairs", "wave", "sparse"; ValidationError("--library", ...) otherwise.
SerpentLibrary parse_serpent_library(std::string_view name);
std::string_view to_string(SerpentLibrary library);

// k controllers of N components (rows), drawn from `rng` in the order docs/systems.md gives.
// Controllers 2j and 2j+1 have component j > 0 and < 0 (inward at faces -e_j and +e_j), so
// k >= 2N; pairs needs N >= 2. Throws ValidationError("controllers" / "library") otherwise.
Eigen::MatrixXd draw_serpent_controllers(SerpentLibrary library, int links, int k, Rng& rng);

struct SerpentSetup {
  int links = 15;                     // N; must match the system's
  int controllers = 315;              // k; must be >= 2 N (each joint needs a + and a - controller)
  SerpentLibrary library = SerpentLibrary::random;
  double offset_min_fraction = 0.05;  // boundaries stay at least this fraction of pi from the centre, in (0, 1]
  // Initial offsets uniform in (0, initial_offset_max), raised to the minimum; false: at +-pi.
  // pi / 2, not the whole joint range: the default learner ends about 1.6x faster from there
  // (docs/systems.md, "Initial boundaries"), and the ceiling's best tables use small swings.
  bool random_offsets = true;
  double initial_offset_max = std::numbers::pi / 2;
  Eigen::VectorXd length, mass, drag_coeff;  // per link (l_i > 0, m_i > 0, c_i >= 0); empty = all 1
};

// Draws one learner's problem from `seed` (RngStream::instance): first the k controllers
// (draw_serpent_controllers; random: k x N components uniform in [-1, 1]), then (when
// random_offsets) the 2N offsets. Boundaries are
// BoundarySet::axis_aligned(-pi, pi, offset_min_fraction): rows 2j = +e_j, 2j+1 = -e_j, centre 0,
// offsets in [fraction pi, pi]. Controllers 2j and 2j+1 have component j forced positive and
// negative, so every boundary has a valid controller (condition (3)); the initial state is all
// zeros (n_state = N + 4), params = [l; m; c]. Throws ValidationError naming the option or field.
// The serpent's learner defaults (docs/systems.md), used by `train` and by sweeps: the reward is a
// segment's forward progress, a budget fit for 21 N^2 pairs, corner distance 0.1 of the box.
LearnerParams serpent_learner_params(LearnerParams p);

LearningProblem make_serpent_problem(const SerpentSetup& setup, std::uint64_t seed,
                                     std::shared_ptr<const SerpentSystem> system);

}  // namespace hybridlearn
