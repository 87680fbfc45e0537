// Brockett learners end to end (learning + greedy evaluation), per backend. Items = boundary hits
// (learner updates), so items_per_second is updates/s.
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/integrators/cvode_integrator.hpp"
#include "hybridlearn/kernels/brockett.hpp"
#include "hybridlearn/base/aligned.hpp"
#include "hybridlearn/systems/brockett.hpp"

namespace hl = hybridlearn;

namespace {

hl::LearnerBatch make_batch(int lanes, int eta, int k) {
  auto sys = std::make_shared<const hl::BrockettSystem>();
  hl::BrockettSetup setup;
  setup.boundaries = eta;
  setup.controllers = k;
  std::vector<hl::LearningProblem> probs;
  std::vector<hl::LearnerParams> params;
  std::vector<std::uint64_t> seeds;
  for (int i = 0; i < lanes; ++i) {
    seeds.push_back(hl::derive_seed(7, static_cast<std::uint64_t>(i)));
    probs.push_back(hl::make_brockett_problem(setup, seeds.back(), sys));
    hl::LearnerParams p;
    p.post_convergence_hits = 2000;
    params.push_back(p);
  }
  return hl::LearnerBatch(probs, params, seeds);
}

long total_hits(const hl::LearnerBatch& b) {
  long h = 0;
  for (const auto& r : b.results) h += r.learning_hits + 200 + 2000;  // learning + burn-in + evaluation
  return h;
}

template <class Integrator>
void BM_BrockettTrain(benchmark::State& state) {
  const int lanes = static_cast<int>(state.range(0));
  long hits = 0;
  for (auto _ : state) {
    state.PauseTiming();
    hl::LearnerBatch b = make_batch(lanes, 4, 32);
    Integrator integ;
    state.ResumeTiming();
    hl::train(b, integ);
    benchmark::DoNotOptimize(b.results.data());
    hits += total_hits(b);
  }
  state.SetItemsProcessed(hits);
}
BENCHMARK_TEMPLATE(BM_BrockettTrain, hl::AnalyticIntegrator)->Arg(1)->Arg(64)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_BrockettTrain, hl::CvodeIntegrator)->Arg(1)->Arg(64)->Unit(benchmark::kMillisecond);

void BM_BrockettFlowKernel(benchmark::State& state) {
  const int lanes = static_cast<int>(state.range(0));
  const int S = hl::padded_lanes(lanes);
  hl::AlignedVector<double> x(4 * static_cast<std::size_t>(S), 0.3), u(2 * static_cast<std::size_t>(S), 0.7),
      dx(4 * static_cast<std::size_t>(S));
  for (auto _ : state) {
    hl::kernels::brockett_flow(lanes, S, x.data(), u.data(), dx.data());
    benchmark::DoNotOptimize(dx.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * lanes);
}
BENCHMARK(BM_BrockettFlowKernel)->Arg(64)->Arg(1024)->Arg(4096);

}  // namespace


