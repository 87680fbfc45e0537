// The serpent: right-hand-side kernels (ns per lane), learner updates per second per backend and
// batch size, thread scaling, cost against N, and one 15/315/30 learner to its limit cycle.
// Items processed = lanes (kernels) or learner updates = boundary hits (everything else).
// These learners use the library's defaults (corner_eps 1e-4), which no command runs; the CLI's
// and the sweep's defaults are measured in serpent_defaults_bench.cpp.
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "hybridlearn/base/aligned.hpp"
#include "hybridlearn/base/rng.hpp"
#include "hybridlearn/drivers/trainer.hpp"
#include "hybridlearn/integrators/cvode_integrator.hpp"
#include "hybridlearn/integrators/dopri.hpp"
#include "hybridlearn/kernels/serpent.hpp"
#include "hybridlearn/systems/serpent.hpp"

namespace hl = hybridlearn;
namespace k = hybridlearn::kernels;

namespace {

struct RhsData {
  int S;
  hl::AlignedVector<double> x, u, p, dx;
  RhsData(int links, int lanes) : S(hl::padded_lanes(lanes)) {
    const auto s = static_cast<std::size_t>(S);
    x.assign((links + 5) * s, 0.0);
    u.assign(links * s, 0.0);
    p.assign(3 * links * s, 1.0);
    dx.assign((links + 5) * s, 0.0);
    hl::Rng r(1, hl::RngStream::instance);
    for (auto& v : x) v = r.uniform(-3, 3);
    for (auto& v : u) v = r.uniform(-1, 1);
  }
};

void BM_SerpentRhsReference(benchmark::State& st) {
  const int links = static_cast<int>(st.range(0)), lanes = static_cast<int>(st.range(1));
  RhsData d(links, lanes);
  for (auto _ : st) {
    k::serpent_flow_reference(links, k::SerpentDrag::componentwise, lanes, d.S, d.x.data(), d.u.data(), d.p.data(), d.dx.data());
    benchmark::DoNotOptimize(d.dx.data());
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations() * lanes);
}
BENCHMARK(BM_SerpentRhsReference)->Args({15, 64});

void BM_SerpentRhs(benchmark::State& st) {
  const int links = static_cast<int>(st.range(0)), lanes = static_cast<int>(st.range(1));
  RhsData d(links, lanes);
  for (auto _ : st) {
    k::serpent_flow(links, k::SerpentDrag::componentwise, lanes, d.S, d.x.data(), d.u.data(), d.p.data(), d.dx.data());
    benchmark::DoNotOptimize(d.dx.data());
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations() * lanes);
}
BENCHMARK(BM_SerpentRhs)->Args({15, 1})->Args({15, 2})->Args({15, 8})->Args({15, 64})->Args({15, 1024})->Args({5, 64})->Args({10, 64})->Args({30, 64})->Args({60, 64});

// Learners that run a fixed number of learning updates each (no convergence wait), so a run's
// work is known: lanes x hits.
hl::LearnerSource serpent_source(int links, int lanes, long hits) {
  auto sys = std::make_shared<const hl::SerpentSystem>(links);
  hl::SerpentSetup setup;
  setup.links = links;
  setup.controllers = 21 * links;
  hl::LearnerParams p;
  p.reward = hl::RewardKind::segment_integral;
  p.max_hits = hits;
  p.eval_burn_in_hits = 0;
  p.eval_hits = 1;
  hl::LearnerSource s;
  s.count = lanes;
  s.seed = [](int i) { return hl::derive_seed(2024, static_cast<std::uint64_t>(i)); };
  s.problem = [setup, sys, seed = s.seed](int i) { return hl::make_serpent_problem(setup, seed(i), sys); };
  s.params = [p](int) { return p; };
  return s;
}

// 0: batched Dormand-Prince at its defaults (rtol 1e-6); 1: CVODE at its defaults (rtol 1e-8);
// 2: CVODE at the same rtol 1e-6 / atol 1e-9 as the batched one.
hl::IntegratorFactory backend(int which) {
  if (which == 0) return [] { return std::make_unique<hl::BatchedDopriIntegrator>(); };
  if (which == 2) {
    hl::CvodeOptions o;
    o.rtol = 1e-6;
    o.atol = 1e-9;
    return [o] { return std::make_unique<hl::CvodeIntegrator>(o); };
  }
  return [] { return std::make_unique<hl::CvodeIntegrator>(); };
}
const char* backend_name(int which) { return which == 0 ? "dopri" : which == 1 ? "cvode" : "cvode-1e-6"; }

// args: backend (0 dopri, 1 cvode), lanes, threads, links
void BM_SerpentUpdates(benchmark::State& st) {
  const int which = static_cast<int>(st.range(0)), lanes = static_cast<int>(st.range(1)),
            threads = static_cast<int>(st.range(2)), links = static_cast<int>(st.range(3));
  const long hits = 1000;
  const auto src = serpent_source(links, lanes, hits);
  hl::ParallelOptions o;
  o.threads = threads;
  o.chunk_lanes = 8;
  long done = 0;
  for (auto _ : st) {
    const auto res = hl::train_parallel(src, backend(which), o);
    for (const auto& r : res) done += r.learning_hits + 1;
  }
  st.SetItemsProcessed(done);
  st.SetLabel(backend_name(which));
}
// Each learner runs 1000 learning updates (set-up included: problem draw, validation, buffers).
BENCHMARK(BM_SerpentUpdates)
    ->ArgNames({"backend", "lanes", "threads", "links"})
    ->Args({0, 1, 1, 15})->Args({0, 64, 1, 15})->Args({0, 256, 1, 15})->Args({0, 256, 2, 15})
    ->Args({1, 8, 1, 15})->Args({2, 8, 1, 15})->Args({2, 16, 2, 15})
    ->Args({0, 64, 1, 5})->Args({0, 64, 1, 10})->Args({0, 64, 1, 30})->Args({0, 64, 1, 60})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1)->Repetitions(3);
// The large batches, once each (minutes otherwise).
BENCHMARK(BM_SerpentUpdates)
    ->ArgNames({"backend", "lanes", "threads", "links"})
    ->Args({0, 1024, 1, 15})->Args({0, 4096, 1, 15})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// Paper-sized learners (15 links, 315 controllers, 30 boundaries) run to convergence or the
// 200 000-hit cap, 16 in one batch on one thread: core-seconds per learner = real time / 16.
void BM_Serpent15LearnerToLimitCycle(benchmark::State& st) {
  const int which = static_cast<int>(st.range(0));
  auto src = serpent_source(15, 16, 200000);
  auto base = src.params;
  src.params = [base](int i) {
    hl::LearnerParams p = base(i);
    p.post_convergence_hits = 0;
    return p;
  };
  hl::ParallelOptions o;
  o.threads = 1;
  long done = 0, converged = 0;
  for (auto _ : st) {
    const auto res = hl::train_parallel(src, backend(which), o);
    for (const auto& r : res) {
      done += r.learning_hits;
      converged += r.periodic;
    }
  }
  st.SetItemsProcessed(done);
  st.counters["learners"] = 16;
  st.counters["converged"] = static_cast<double>(converged) / static_cast<double>(st.iterations());
  st.SetLabel(backend_name(which));
}
BENCHMARK(BM_Serpent15LearnerToLimitCycle)->Arg(0)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);

}  // namespace
