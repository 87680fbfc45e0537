// A hybrid system of your own, trained with hybridlearn's batch trainer.
//
// "Diagonal spin": a point x_I in the cube [-1, 1]^3 moves with unit speed, dx_I/dt = u, and is
// rewarded for its angular momentum about the cube's main diagonal n = (1, 1, 1)/sqrt(3):
//   R = (x_I x u) . n.
// x_E (n_E = 1) accumulates R as well, the 3-D analogue of Brockett's x_E. Since
// |(x_I x u) . n| <= |x_I x n| |u| and the farthest points of the cube from the diagonal are
// sqrt(8/3) away, no policy can earn more than sqrt(8/3) ~ 1.633 per unit time; circling the
// diagonal (the circle inscribed in the hexagonal cross-section x+y+z = 0) earns sqrt(3/2) ~ 1.22.
// The learner only sees 6 axis-aligned boundaries (faces of a box it shrinks or grows) and
// 48 constant unit-speed controllers; it learns which controller to switch to at each face.
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>

#include <hybridlearn/base/rng.hpp>
#include <hybridlearn/drivers/trainer.hpp>
#include <hybridlearn/integrators/analytic.hpp>
#include <hybridlearn/sweep/config.hpp>
#include <hybridlearn/sweep/runner.hpp>
#include <hybridlearn/systems/registry.hpp>

namespace hl = hybridlearn;

// ODE rows of one lane: [x1 x2 x3 | x_E | r]; each row holds `stride` lanes side by side.
class DiagonalSpin final : public hl::HybridSystem {
 public:
  DiagonalSpin() : HybridSystem(/*n_I=*/3, /*n_E=*/1, /*m=*/3, -Eigen::Vector3d::Ones(), Eigen::Vector3d::Ones()) {}
  std::string_view name() const override { return "diagonal-spin"; }

  // One call for the whole batch: loop over the lanes.
  void flow(int lanes, int stride, const double* x, const double* u, const double*, double* dx) const override {
    for (int l = 0; l < lanes; ++l) {
      for (int j = 0; j < 3; ++j) dx[j * stride + l] = u[j * stride + l];
      dx[3 * stride + l] = dx[4 * stride + l] = spin(x, u, stride, l);
    }
  }

  // x_I moves linearly under a constant u and (x_I x u) . n stays constant along the segment
  // (u x u = 0), so the analytic integrator can jump straight to the next boundary.
  bool internal_rate_is_input() const override { return true; }
  bool has_closed_form() const override { return true; }
  void closed_form(int lanes, int stride, const double* x0, const double* u, const double*, const double* tau,
                   double* x1) const override {
    for (int l = 0; l < lanes; ++l) {
      const double e = spin(x0, u, stride, l);
      for (int j = 0; j < 3; ++j) x1[j * stride + l] = x0[j * stride + l] + u[j * stride + l] * tau[l];
      for (int j = 3; j < 5; ++j) x1[j * stride + l] = x0[j * stride + l] + e * tau[l];
    }
  }

  std::vector<hl::ReferenceRate> references() const override { return {{"unit-speed bound", kBound}}; }
  static constexpr double kBound = 1.6329931618554521;  // sqrt(8/3)

 private:
  // (x x u) . n with n = (1, 1, 1)/sqrt(3): the sum of the cross product's components.
  static double spin(const double* x, const double* u, int s, int l) {
    const double a = x[l], b = x[s + l], c = x[2 * s + l];
    const double p = u[l], q = u[s + l], w = u[2 * s + l];
    return ((b * w - c * q) + (c * p - a * w) + (a * q - b * p)) / std::numbers::sqrt3;
  }
};

// One learner's world, drawn from its seed: 48 unit-speed controllers, 6 per octant of the sphere
// (so every face has controllers pointing back inside: condition (3) of the paper), and the 6
// faces of a box at random offsets between 0.1 and 1 from the centre.
hl::LearningProblem make_problem(std::uint64_t seed, std::shared_ptr<const DiagonalSpin> system) {
  hl::Rng rng(seed, hl::RngStream::instance);
  hl::LearningProblem p;
  p.system = system;
  p.controllers.inputs.resize(48, 3);
  for (int a = 0; a < 48; ++a) {
    // Uniform on the sphere (Archimedes: z uniform, azimuth uniform) restricted to octant a % 8.
    const double z = rng.uniform(), phi = rng.uniform(0.0, std::numbers::pi / 2), rho = std::sqrt(1 - z * z);
    const Eigen::Vector3d dir(rho * std::cos(phi), rho * std::sin(phi), z);
    for (int j = 0; j < 3; ++j) p.controllers.inputs(a, j) = ((a >> j) & 1) ? -dir[j] : dir[j];
  }
  p.boundaries = hl::BoundarySet::axis_aligned(system->lower(), system->upper(), /*min_fraction=*/0.1);
  for (int i = 0; i < p.boundaries.size(); ++i) p.boundaries.offsets[i] = rng.uniform(0.1, 1.0);
  p.initial_state = Eigen::VectorXd::Zero(system->n_state());  // x_I = 0, x_E = 0
  return p;
}

// The same system as a registry entry (systems/registry.hpp): once registered, a sweep or a
// one-point sweep names it by `[system] name = "diagonal-spin"`, with the schema's learner keys.
hl::SystemBuild build_diagonal_spin(const hl::SystemKeys&, hl::SystemCache& cache) {
  auto sys = hl::cached_system<DiagonalSpin>(cache, "diagonal-spin", [] { return std::make_shared<const DiagonalSpin>(); });
  hl::SystemBuild b;
  b.system = sys;
  b.make_problem = [sys](std::uint64_t seed) { return make_problem(seed, sys); };
  b.shape_key = b.summary = "diagonal-spin";
  b.default_integrator = "analytic";
  return b;
}

// Runs learners 0..n-1 of a one-point sweep of the registered system and checks that each row's
// greedy rate is the one train_parallel gave the learner with the same seed.
bool sweep_matches(const std::vector<hl::LaneResult>& direct, int n) {
  hl::register_system({"diagonal-spin", "a point in a cube spun about its diagonal", {}, build_diagonal_spin});
  hl::Settings s{{"system.name", {std::string("diagonal-spin"), 0}}, {"learner.sigma_th2", {0.1 * 0.1, 0}}};
  const hl::SweepConfig c = hl::single_point_sweep(s, 7, n, hl::SeedScheme::per_trial, 8);
  std::vector<int> learners(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) learners[static_cast<std::size_t>(i)] = i;
  int same = 0;
  hl::run_learners(c, learners, hl::RunOptions{}, [&](int i, const std::string&, const hl::LaneResult& r) {
    same += r.greedy_rate == direct[static_cast<std::size_t>(i)].greedy_rate ? 1 : 0;
  });
  std::printf("diagonal-spin as a registered system: %d of %d sweep rows equal train_parallel's\n", same, n);
  return same == n;
}

int main() {
  auto system = std::make_shared<const DiagonalSpin>();  // constant: shared by every learner
  hl::LearnerParams params = hl::apply_mode({}, "value");
  // A segment's mean reward depends on where on its 2-D face it starts, so Q values jitter more
  // than in 2-D: at the default threshold (0.025^2) only 10 of 32 learners converged, at 0.1^2 all.
  params.sigma_th2 = 0.1 * 0.1;

  // 16 learners; each callback may be called from several threads at once.
  hl::LearnerSource learners;
  learners.count = 16;
  learners.seed = [](int i) { return hl::derive_seed(7, static_cast<std::uint64_t>(i)); };
  learners.problem = [&](int i) { return make_problem(learners.seed(i), system); };
  learners.params = [&](int) { return params; };

  // Batches of 8 lanes over all cores, one integrator per worker; result i is learner i's.
  const auto results = hl::train_parallel(
      learners, [] { return std::make_unique<hl::AnalyticIntegrator>(); }, hl::ParallelOptions{});

  int good = 0;
  double mean = 0;
  for (std::size_t i = 0; i < results.size(); ++i) {
    const hl::LaneResult& r = results[i];
    if (r.failed()) {
      std::printf("learner %2zu: failed: %s\n", i, r.failure.c_str());
      continue;
    }
    std::printf("learner %2zu: %s after %5ld iterations, greedy rate %.4f (%.0f %% of the bound)\n", i,
                r.periodic ? "converged" : "NOT converged", r.periodic_iterations, r.greedy_rate,
                100 * r.greedy_rate / DiagonalSpin::kBound);
    // Checkable: a converged learner spins the right way (rate > 0) and never beats the bound.
    if (r.periodic && r.greedy_rate > 0 && r.greedy_rate <= DiagonalSpin::kBound) ++good;
    mean += r.greedy_rate / static_cast<double>(results.size());
  }
  std::printf("diagonal-spin: %d of %zu learners converged to a positive spin below the bound; mean rate %.4f\n",
              good, results.size(), mean);
  const bool registered_ok = sweep_matches(results, 4);
  return good == static_cast<int>(results.size()) && registered_ok ? 0 : 1;
}
