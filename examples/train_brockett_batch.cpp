// A library user's view: train 32 Brockett learners on all cores and print what they learned.
//   build/release/examples/train_brockett_batch
#include <cstdio>
#include <memory>

#include "hybridlearn/drivers/trainer.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/systems/brockett.hpp"

int main() {
  namespace hl = hybridlearn;
  // The system is constant and shared by every learner; each learner draws its own controllers
  // and initial boundaries from its seed.
  auto system = std::make_shared<const hl::BrockettSystem>();
  hl::BrockettSetup setup;  // eta = 4 boundaries, k = 32 controllers
  hl::LearnerParams params = hl::apply_mode({}, "value");

  hl::LearnerSource learners;
  learners.count = 32;
  learners.seed = [](int i) { return hl::derive_seed(2026, static_cast<std::uint64_t>(i)); };
  learners.problem = [&](int i) { return hl::make_brockett_problem(setup, learners.seed(i), system); };
  learners.params = [&](int) { return params; };

  // One integrator per worker thread; results come back in learner order.
  const auto results = hl::train_parallel(
      learners, [] { return std::make_unique<hl::AnalyticIntegrator>(); }, hl::ParallelOptions{});

  double mean = 0;
  for (const hl::LaneResult& r : results) {
    if (r.failed()) {
      std::printf("learner with seed %llu failed: %s\n", static_cast<unsigned long long>(r.seed), r.failure.c_str());
      continue;
    }
    mean += r.greedy_rate / static_cast<double>(results.size());
  }
  std::printf("%zu learners, mean greedy rate %.4f (%.1f %% of the sinusoid's 1.0)\n", results.size(), mean,
              100 * mean);
  return 0;
}
