// The serpent as users run it: `hybridlearn train --system serpent` and `hybridlearn sweep` at the
// CLI's defaults (corner_eps 0.1, reward integral, 15 links / 315 controllers / 30 boundaries, batch
// 8), built through the same code the CLI uses (single_point_sweep + run_learners, parse_sweep_config
// + run_sweep), so a change of a default changes what is measured. serpent_bench.cpp keeps the
// library-default rows (corner_eps 1e-4) for comparison with older results.
//
// Only the learning budget (learner.max_hits) and, where a case says so, the evaluation length are
// set; everything else is the registry's and resolve_learner_params'. Counters, per run:
//   updates_per_s      learner updates (learning hits + evaluation hits) per wall second
//   rhs_per_update     right-hand-side evaluations per update (evaluation included)
//   ns_per_rhs         wall ns / right-hand-side evaluations (all lanes, all threads)
//   bytes_per_learner  a batch's buffers (HYBRIDLEARN_BATCH_BUFFERS + tuning) / its lanes
#include <benchmark/benchmark.h>

#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <type_traits>
#include <vector>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/sweep/config.hpp"
#include "hybridlearn/sweep/results.hpp"
#include "hybridlearn/sweep/runner.hpp"

namespace hl = hybridlearn;

namespace {

// What cli/main.cpp sets before any work (batch buffers stay in a heap that is kept), so the
// library-level runs here pay what `hybridlearn train` and `sweep` pay.
const bool kCliMallocSettings = [] {
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  return true;
}();

// How long each learner's greedy evaluation runs after learning.
enum class Eval : int {
  defaults = 0,   // the CLI's: post-convergence 10000, burn-in 200, eval 2000
  short_cli = 1,  // `--post-hits 0 --eval-hits 1` (the burn-in of 200 stays), as docs/performance.md
  one_hit = 2,    // post 0, burn-in 0, eval 1: only for the lane scan, whose budget is learning hits
};

hl::Setting integer(std::int64_t v) { return hl::Setting{v, 0}; }

// The settings `hybridlearn train --system serpent --links N --max-hits H [eval flags]` gives.
hl::Settings serpent_settings(int links, long max_hits, Eval eval) {
  hl::Settings s;
  s["system.name"] = hl::Setting{std::string("serpent"), 0};
  s["system.links"] = integer(links);  // controllers and boundaries: the system's defaults (21 N, 2 N)
  s["learner.max_hits"] = integer(max_hits);
  if (eval != Eval::defaults) {
    s["learner.post_convergence_hits"] = integer(0);
    s["learner.eval_hits"] = integer(1);
  }
  if (eval == Eval::one_hit) s["learner.eval_burn_in_hits"] = integer(0);
  return s;
}

// What `hybridlearn train` builds from those flags (cli/train.cpp: train_config).
hl::SweepConfig train_config(int links, long max_hits, Eval eval, int trials) {
  constexpr std::uint64_t kCliSeed = 1;
  constexpr int kCliBatch = 8;
  return hl::single_point_sweep(serpent_settings(links, max_hits, eval), kCliSeed, trials, hl::SeedScheme::per_trial,
                                kCliBatch);
}

// Bytes of one batch's per-lane buffers (the buffer tables and the tuning's), per lane, for the
// batch the runner allocates (config.batch lanes, or fewer when there are fewer learners).
double bytes_per_learner(const hl::SweepConfig& c, const hl::SweepPoint& pt) {
  const int lanes = std::min(c.batch, c.trials);
  std::vector<hl::LearningProblem> problems;
  std::vector<hl::LearnerParams> params(static_cast<std::size_t>(lanes), pt.params);
  std::vector<std::uint64_t> seeds;
  for (int i = 0; i < lanes; ++i) {
    seeds.push_back(c.seed_of(i));
    problems.push_back(pt.make_problem(seeds.back()));
  }
  const hl::LearnerBatch batch(problems, params, seeds);
  std::size_t bytes = 0;
  batch.for_each_buffer([&](const char*, const auto& buf, hl::BufferRole) {
    bytes += buf.size() * sizeof(typename std::decay_t<decltype(buf)>::value_type);
  });
  return static_cast<double>(bytes) / lanes;
}

// Totals over the learners of a run (summed over benchmark iterations).
struct Work {
  double updates = 0, rhs = 0, learners = 0, bytes = 0;  // bytes: sum of bytes_per_learner over learners
  double wall_s = 0;  // the timed part only (Google Benchmark's own time is not readable here)

  void add(long learning_hits, long rhs_evals, bool failed, const hl::LearnerParams& p, double lane_bytes) {
    // A finished learner ran burn-in + eval greedy hits after learning (core/src/learner.cpp).
    const long eval = failed ? 0 : p.eval_burn_in_hits + p.eval_hits;
    updates += static_cast<double>(learning_hits + eval);
    rhs += static_cast<double>(rhs_evals);
    learners += 1;
    bytes += lane_bytes;
  }
};

void report(benchmark::State& st, const Work& w) {
  using C = benchmark::Counter;
  st.SetItemsProcessed(static_cast<std::int64_t>(w.updates));
  st.counters["updates_per_s"] = C(w.updates, C::kIsRate);
  st.counters["rhs_per_update"] = w.rhs / std::max(1.0, w.updates);
  st.counters["ns_per_rhs"] = 1e9 * w.wall_s / std::max(1.0, w.rhs);
  st.counters["bytes_per_learner"] = w.bytes / std::max(1.0, w.learners);
  st.counters["learners"] = w.learners / static_cast<double>(st.iterations());
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Runs every learner of a one-point config the way `hybridlearn train` does (rows formatted too).
void run_train(benchmark::State& st, const hl::SweepConfig& c, int threads) {
  const hl::SweepPoint& pt = c.points.front();
  const double lane_bytes = bytes_per_learner(c, pt);
  std::vector<int> all(static_cast<std::size_t>(c.trials));
  for (int i = 0; i < c.trials; ++i) all[static_cast<std::size_t>(i)] = i;
  hl::RunOptions ro;
  ro.threads = threads;
  Work w;
  for (auto _ : st) {
    const auto t0 = std::chrono::steady_clock::now();
    hl::run_learners(c, all, ro, [&](int, const std::string& row, const hl::LaneResult& r) {
      benchmark::DoNotOptimize(row.data());
      w.add(r.learning_hits, r.rhs_evals, r.failed(), pt.params, lane_bytes);
    });
    w.wall_s += seconds_since(t0);
  }
  report(st, w);
}

// Item 1. `train --system serpent --trials L --threads T --max-hits 20000` with the evaluation at its
// defaults (eval 0) or `--post-hits 0 --eval-hits 1` (eval 1). args: lanes, threads, eval.
void BM_SerpentCliDefaults(benchmark::State& st) {
  const int lanes = static_cast<int>(st.range(0)), threads = static_cast<int>(st.range(1));
  const auto eval = static_cast<Eval>(st.range(2));
  run_train(st, train_config(15, 20000, eval, lanes), threads);
}
BENCHMARK(BM_SerpentCliDefaults)
    ->ArgNames({"lanes", "threads", "eval"})
    ->Args({8, 1, 0})->Args({8, 1, 1})->Args({16, 2, 0})
    ->Args({1, 1, 1})->Args({10, 1, 1})  // one learner (train's default), and a batch of 8 and one of 2
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1)->Repetitions(3)->ReportAggregatesOnly(true);

// Item 2. Cost against N with k = 21 N and eta = 2 N (the serpent's defaults): 8 learners, one
// thread, the same 1000 learning hits for every N and `--post-hits 0 --eval-hits 1` (201 greedy
// hits). An update costs ~60x more at N = 60 than at N = 5, so the default evaluation (2200 hits)
// alone would take 8 s a run there. args: links.
void BM_SerpentCliDefaultsLinks(benchmark::State& st) {
  const int links = static_cast<int>(st.range(0));
  run_train(st, train_config(links, 1000, Eval::short_cli, 8), 1);
}
BENCHMARK(BM_SerpentCliDefaultsLinks)
    ->ArgNames({"links"})
    ->Arg(5)->Arg(15)->Arg(30)->Arg(60)
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1)->Repetitions(3)->ReportAggregatesOnly(true);

// Larger serpents, one learner of one learning hit and a one-hit evaluation (no burn-in): what it
// allocates (bytes_per_learner) and its set-up (problem draw, validation, buffers, caches), which
// is nearly all of the time. args: links.
void BM_SerpentOneLearnerLinks(benchmark::State& st) {
  run_train(st, train_config(static_cast<int>(st.range(0)), 1, Eval::one_hit, 1), 1);
}
BENCHMARK(BM_SerpentOneLearnerLinks)
    ->ArgNames({"links"})
    ->Arg(60)->Arg(120)->Arg(240)
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1)->Repetitions(3)->ReportAggregatesOnly(true);

// Item 3. Lane scan: L learners (trials) of 200 learning hits each and a one-hit evaluation,
// batch 8 as the CLI. Each learner's set-up (problem draw, validation, buffers, ~3 ms at N = 15)
// is part of the rate, as in a run of many short learners; 200 hits keep it a minor part. The
// default evaluation (2200 hits) would multiply the work by 11. args: lanes, threads.
constexpr long kLaneScanHits = 200;

void BM_SerpentCliDefaultsLanes(benchmark::State& st) {
  const int lanes = static_cast<int>(st.range(0)), threads = static_cast<int>(st.range(1));
  run_train(st, train_config(15, kLaneScanHits, Eval::one_hit, lanes), threads);
}
BENCHMARK(BM_SerpentCliDefaultsLanes)
    ->ArgNames({"lanes", "threads"})
    ->ArgsProduct({{8, 64, 1024}, {1, 2}})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1)->Repetitions(3)->ReportAggregatesOnly(true);
// The large runs once each (tens of seconds).
BENCHMARK(BM_SerpentCliDefaultsLanes)
    ->ArgNames({"lanes", "threads"})
    ->ArgsProduct({{4096, 16384}, {1, 2}})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// The SoA batch width (`--batch B`): 1024 learners of 200 hits in batches of B lanes, one
// thread. Wider batches fill the kernel's blocks at every restart but hold B learners' tables
// (~0.5 MB each at N = 15) at once. args: batch.
void BM_SerpentCliDefaultsBatch(benchmark::State& st) {
  const int batch = static_cast<int>(st.range(0));
  hl::SweepConfig c = train_config(15, kLaneScanHits, Eval::one_hit, 1024);
  c.batch = batch;
  run_train(st, c, 1);
}
BENCHMARK(BM_SerpentCliDefaultsBatch)
    ->ArgNames({"batch"})
    ->Arg(8)->Arg(64)->Arg(1024)
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1)->Repetitions(3)->ReportAggregatesOnly(true);

// Item 4. A whole `hybridlearn sweep`: parse, run and write results.csv + manifest.json (atomic
// writes, fsync) into a fresh directory. Serpent defaults except the learning budget; 2 x 8
// learners of two shapes, so the runner groups batches by shape as in examples/sweeps/serpent_sweep.toml.
const char* kSweepToml = R"(name = "bench_serpent"
seed = 1
trials = 8

[system]
name = "serpent"

[learner]
max_hits = 5000

[grid]
"system.links" = [5, 15]
)";

// Adds every row of a finished sweep directory's results.csv to `w`.
void add_results(const hl::SweepConfig& c, const std::string& dir, const std::vector<double>& point_bytes, Work& w) {
  const auto table = hl::read_results(dir + "/results.csv", "", c.learner_count(), false);
  const auto cols = hl::split_csv_line(table.header);
  auto col = [&](const char* name) {
    return static_cast<std::size_t>(std::find(cols.begin(), cols.end(), name) - cols.begin());
  };
  const auto hits = col("learning_hits"), rhs = col("rhs_evals"), status = col("status");
  for (const auto& [learner, row] : table.rows) {
    std::string line = row;
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
    const auto f = hl::split_csv_line(line);
    const auto p = static_cast<std::size_t>(c.point_of(learner));
    w.add(std::stol(f[hits]), std::stol(f[rhs]), f[status] != "ok", c.points[p].params, point_bytes[p]);
  }
}

std::filesystem::path fresh_dir(const char* what) {
  auto dir = std::filesystem::temp_directory_path() / (std::string(what) + "-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  return dir;
}

// args: threads.
void BM_SerpentSweep(benchmark::State& st) {
  const int threads = static_cast<int>(st.range(0));
  const auto root = fresh_dir("hybridlearn-bench-sweep");
  hl::SweepOptions o;
  o.threads = threads;
  Work w;
  int run = 0;
  for (auto _ : st) {
    const auto t0 = std::chrono::steady_clock::now();
    const hl::SweepConfig c = hl::parse_sweep_config_text(kSweepToml, "bench_serpent.toml");
    o.out_dir = (root / std::to_string(run++)).string();  // run_sweep refuses an existing results.csv
    const hl::SweepSummary s = hl::run_sweep(c, o);
    w.wall_s += seconds_since(t0);
    st.PauseTiming();  // reading the rows back is the benchmark's, not the sweep's
    std::vector<double> point_bytes;
    for (const auto& pt : c.points) point_bytes.push_back(bytes_per_learner(c, pt));
    add_results(c, s.dir, point_bytes, w);
    st.ResumeTiming();
  }
  std::filesystem::remove_all(root);
  report(st, w);
}
BENCHMARK(BM_SerpentSweep)
    ->ArgNames({"threads"})
    ->Arg(1)->Arg(2)
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1)->Repetitions(3)->ReportAggregatesOnly(true);

}  // namespace
