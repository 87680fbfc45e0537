#include "hybridlearn/systems/brockett.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <string>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/base/rng.hpp"
#include "hybridlearn/systems/registry.hpp"
#include "hybridlearn/kernels/brockett.hpp"

namespace hybridlearn {

BrockettSystem::BrockettSystem() : HybridSystem(2, 1, 2, Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, 1)) {}

void BrockettSystem::flow(int lanes, int stride, const double* x, const double* u, const double*, double* dx) const {
  kernels::brockett_flow(lanes, stride, x, u, dx);
}

void BrockettSystem::closed_form(int lanes, int stride, const double* x0, const double* u, const double*,
                                 const double* tau, double* x1) const {
  kernels::brockett_closed_form(lanes, stride, x0, u, tau, x1);
}

double brockett_upper_bound() { return 4.0 / (2.0 + std::sqrt(std::numbers::pi)); }

std::vector<ReferenceRate> BrockettSystem::references() const {
  return {{"sinusoid (12)", kBrockettSinusoidRate}, {"unit-speed bound", brockett_upper_bound()}};
}

double brockett_max_offset(int eta) {
  // Vertices of the regular eta-gon with inradius h lie at radius h / cos(pi/eta), at angles
  // (2i + 1) pi / eta; each must satisfy max(|x|, |y|) <= 1.
  double worst = 0.0;
  for (int i = 0; i < eta; ++i) {
    const double a = (2.0 * i + 1.0) * std::numbers::pi / eta;
    worst = std::max({worst, std::abs(std::cos(a)), std::abs(std::sin(a))});
  }
  // A hair inside, so rounding never puts a vertex outside the box.
  return std::cos(std::numbers::pi / eta) / worst * (1.0 - 1e-12);
}

LearningProblem make_brockett_problem(const BrockettSetup& setup, std::uint64_t seed,
                                      std::shared_ptr<const BrockettSystem> system) {
  if (setup.boundaries < 3)
    throw ValidationError("boundaries", "Brockett's x_I is 2-D, so eta must be at least n_I + 1 = 3, got " +
                                              std::to_string(setup.boundaries));
  if (setup.controllers < 8 || setup.controllers % 8 != 0)
    throw ValidationError("controllers", "k must be a positive multiple of 8 (k/8 directions from each of the 8 "
                                               "sectors), got " +
                                               std::to_string(setup.controllers));
  const double hmax = setup.offset_max > 0.0 ? setup.offset_max : brockett_max_offset(setup.boundaries);
  if (!(std::isfinite(setup.offset_min) && setup.offset_min > 0.0 && setup.offset_min < hmax))
    throw ValidationError("offset_min", "must be in (0, " + std::to_string(hmax) + ")");
  Rng rng(seed, RngStream::instance);
  LearningProblem p;
  p.system = std::move(system);
  const int k = setup.controllers;
  p.controllers.inputs.resize(k, 2);
  for (int a = 0; a < k; ++a) {
    const int sector = a % 8;  // interleaved, so any prefix of the list covers the sectors evenly
    const double angle = (sector + rng.uniform()) * std::numbers::pi / 4.0;
    p.controllers.inputs(a, 0) = std::cos(angle);
    p.controllers.inputs(a, 1) = std::sin(angle);
  }
  p.boundaries = BoundarySet::regular_polygon(setup.boundaries, Eigen::Vector2d::Zero(), setup.offset_min, hmax);
  for (int i = 0; i < setup.boundaries; ++i)
    p.boundaries.offsets[i] = std::max(setup.offset_min, rng.uniform(0.0, hmax));
  p.initial_state = Eigen::Vector3d::Zero();
  p.params.resize(0);
  return p;
}

// ---- the registry entry -----------------------------------------------------------------------

namespace {
SystemBuild build_brockett(const SystemKeys& k, SystemCache& cache) {
  BrockettSetup setup;
  setup.boundaries = k.count("boundaries");
  setup.controllers = k.count("controllers");
  setup.offset_min = k.real("offset_min");
  setup.offset_max = k.real("offset_max");
  auto sys = cached_system<BrockettSystem>(cache, "brockett", [] { return std::make_shared<const BrockettSystem>(); });
  SystemBuild b;
  b.system = sys;
  b.make_problem = [setup, sys](std::uint64_t seed) { return make_brockett_problem(setup, seed, sys); };
  b.shape_key = "brockett/" + std::to_string(setup.boundaries) + "/" + std::to_string(setup.controllers);
  b.summary = "eta=" + std::to_string(setup.boundaries) + " k=" + std::to_string(setup.controllers);
  b.default_integrator = "analytic";
  return b;
}
}  // namespace

namespace {
// simulate's world: the unit square's four boundaries, at offset 1.
LearningProblem brockett_replay_world(std::shared_ptr<const HybridSystem> system, const ReplayLists&) {
  LearningProblem p;
  p.boundaries = BoundarySet::regular_polygon(4, Eigen::Vector2d::Zero(), 0.0, 1.0);
  p.initial_state = Eigen::VectorXd::Zero(system->n_state());
  p.system = std::move(system);
  return p;
}
}  // namespace

HYBRIDLEARN_BUILT_IN_SYSTEM(brockett, 1) {
  static const SystemDescriptor d{
      "brockett",
      "Brockett's integrator (Table I, Fig. 3): x_I in [-1, 1]^2, f_I = u, reward the swept area rate",
      {key_integer("boundaries", BrockettSetup{}.boundaries, "decision boundaries eta (x_I is 2-D: at least n_I + 1)", 3),
       key_integer("controllers", BrockettSetup{}.controllers, "primitive controllers k, a multiple of 8", 1),
       key_real("offset_min", BrockettSetup{}.offset_min, "boundaries stay at least this far from the centre"),
       key_real("offset_max", BrockettSetup{}.offset_max,
                "initial offsets uniform in (0, offset_max); <= 0: as far out as the box allows")},
      build_brockett,
      {{}, {}, brockett_replay_world, true, {"x_I1", "x_I2", "x_E"}}};
  return d;
}

}  // namespace hybridlearn
