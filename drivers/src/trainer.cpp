#include "hybridlearn/drivers/trainer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/drivers/chunk_loop.hpp"

namespace hybridlearn {
namespace {

// Routes a batch's trace rows to one sink per lane (lane i of the chunk = learner lo + i).
struct ChunkTrace final : TraceSink {
  std::vector<TraceSink*> sinks;
  bool wants(int lane) const override {
    return lane < static_cast<int>(sinks.size()) && sinks[static_cast<std::size_t>(lane)] &&
           sinks[static_cast<std::size_t>(lane)]->wants(0);
  }
  void row(const TraceRow& r) override {
    TraceRow local = r;
    local.lane = 0;
    sinks[static_cast<std::size_t>(r.lane)]->row(local);
  }
};

// A chunk's lanes: learner j (of the chunk) has params.lanes of them, from lane first[j] on, all
// with its problem; its first lane has its seed, lane g > 0 of it derive_seed(seed, g).
struct ChunkLanes {
  std::vector<LearningProblem> problems;
  std::vector<LearnerParams> params;
  std::vector<std::uint64_t> seeds;
  std::vector<int> learner, first;  // (lanes) the lane's learner; (learners) its first lane
};

ChunkLanes chunk_lanes(const LearnerSource& src, int lo, int hi) {
  ChunkLanes c;
  for (int i = lo; i < hi; ++i) {
    const LearningProblem p = src.problem(i);
    const LearnerParams lp = src.params(i);
    const std::uint64_t seed = src.seed(i);
    c.first.push_back(static_cast<int>(c.learner.size()));
    for (int g = 0; g < lp.lanes; ++g) {
      c.problems.push_back(p);
      c.params.push_back(lp);
      c.seeds.push_back(g == 0 ? seed : derive_seed(seed, static_cast<std::uint64_t>(g)));
      c.learner.push_back(i - lo);
    }
  }
  return c;
}

// With evaluations, a group's rate at each is the best of its lanes' (the best policy it holds
// then), and the start of the unbroken run at >= target_rate that ends with the last of them.
void merge_evaluations(const LearnerBatch& b, int first, int n, int best_lane, LaneResult& out) {
  const long every = b.params(first).evaluate_every;
  if (every <= 0) return;
  std::vector<double> best;
  for (int l = first; l < first + n; ++l) {
    const std::vector<double>& e = b.results[static_cast<std::size_t>(l)].evaluation_rates;
    best.resize(std::max(best.size(), e.size()), std::numeric_limits<double>::quiet_NaN());
    for (std::size_t i = 0; i < e.size(); ++i)
      if (std::isnan(best[i]) || e[i] > best[i]) best[i] = e[i];
  }
  const double target = b.params(first).target_rate;
  long since = -1;
  for (std::size_t i = 0; i < best.size(); ++i) {
    if (!(best[i] >= target)) since = -1;
    else if (since < 0) since = static_cast<long>(i + 1) * every;
  }
  if (since < 0) since = b.hits[static_cast<std::size_t>(best_lane)];  // the final evaluation starts the run
  out.hits_to_target = since;  // the caller keeps it only if the final rate reaches the target
  out.evaluation_rates = std::move(best);
}

// Learner j's result: that of its lane with the highest greedy rate (the first of equals; a
// failed lane only when all failed), with the seed and the work (hits, steps) of all its lanes.
int best_lane(const LearnerBatch& b, const ChunkLanes& c, int j) {
  const int first = c.first[static_cast<std::size_t>(j)], n = b.params(first).lanes;
  int best = first;
  for (int l = first + 1; l < first + n; ++l) {
    const LaneResult &r = b.results[static_cast<std::size_t>(l)], &rb = b.results[static_cast<std::size_t>(best)];
    if (!r.failed() && (rb.failed() || r.greedy_rate > rb.greedy_rate)) best = l;
  }
  return best;
}

LaneResult group_result(LearnerBatch& b, const ChunkLanes& c, int j) {
  const int first = c.first[static_cast<std::size_t>(j)], n = b.params(first).lanes;
  const int best = best_lane(b, c, j);
  if (n == 1) return std::move(b.results[static_cast<std::size_t>(first)]);
  LaneResult merged;
  merge_evaluations(b, first, n, best, merged);  // before the best lane's result moves out
  long hits = 0, explore = 0, steps = 0, rhs = 0;
  for (int l = first; l < first + n; ++l) {
    const LaneResult& r = b.results[static_cast<std::size_t>(l)];
    hits += r.learning_hits;
    explore += r.explore_hits;
    steps += r.integrator_steps;
    rhs += r.rhs_evals;
  }
  const std::uint64_t seed = b.results[static_cast<std::size_t>(first)].seed;  // the learner's
  LaneResult out = std::move(b.results[static_cast<std::size_t>(best)]);
  out.seed = seed;
  out.learning_hits = hits;
  out.explore_hits = explore;
  out.integrator_steps = steps;
  out.rhs_evals = rhs;
  if (b.params(first).evaluate_every > 0) {
    out.evaluation_rates = std::move(merged.evaluation_rates);
    out.hits_to_target = !out.failed() && out.greedy_rate >= b.params(first).target_rate ? merged.hits_to_target : -1;
  }
  return out;
}

}  // namespace

// Chunk boundaries: learners until the chunk holds chunk_lanes lanes (a learner with more lanes
// is a chunk of its own), and wherever the group changes.
std::vector<int> chunk_starts(const LearnerSource& src, int chunk_lanes) {
  std::vector<int> starts;
  for (int i = 0, lanes = 0; i < src.count; ++i) {
    const int n = src.params(i).lanes;
    if (i == 0 || lanes + n > chunk_lanes || (src.group && src.group(i) != src.group(i - 1))) {
      starts.push_back(i);
      lanes = 0;
    }
    lanes += n;
  }
  starts.push_back(src.count);
  return starts;
}

std::vector<LaneResult> train_parallel(const LearnerSource& src, const IntegratorFactory& make_integrator,
                                       const ParallelOptions& opt, TraceSink* trace) {
  if (src.count < 0) throw ValidationError("learners", "count must be >= 0");
  if (opt.chunk_lanes < 1) throw ValidationError("batch", "lanes per batch must be >= 1");
  if (opt.threads < 0) throw ValidationError("threads", "must be >= 0 (0 = all hardware threads)");
  std::vector<LaneResult> results(static_cast<std::size_t>(src.count));
  const std::vector<int> starts = chunk_starts(src, opt.chunk_lanes);
  const int chunks = static_cast<int>(starts.size()) - 1;
  std::mutex progress_mutex;
  int done = 0;
  long hits = 0;
  auto run_chunk = [&](int c, SegmentIntegrator& integ) {
    if (opt.cancel && opt.cancel->load(std::memory_order_relaxed)) return;
    const int lo = starts[static_cast<std::size_t>(c)], hi = starts[static_cast<std::size_t>(c) + 1];
    ChunkLanes cl = chunk_lanes(src, lo, hi);
    LearnerBatch batch = [&] {
      try {
        return LearnerBatch(cl.problems, cl.params, cl.seeds);
      } catch (const LearnerError& e) {  // its index in the whole run, not the chunk's lane
        throw LearnerError(lo + cl.learner[static_cast<std::size_t>(e.index())], e.key(), e.reason());
      }
    }();
    for (int l = 0; l < batch.lanes(); ++l) batch.group[static_cast<std::size_t>(l)] = cl.first[static_cast<std::size_t>(cl.learner[static_cast<std::size_t>(l)])];
    ChunkTrace chunk_trace;
    TraceSink* sink = c == 0 ? trace : nullptr;
    if (opt.trace_for) {
      for (int l = 0; l < batch.lanes(); ++l)  // a learner's trace is its first lane's
        chunk_trace.sinks.push_back(cl.first[static_cast<std::size_t>(cl.learner[static_cast<std::size_t>(l)])] == l
                                        ? opt.trace_for(lo + cl.learner[static_cast<std::size_t>(l)])
                                        : nullptr);
      sink = &chunk_trace;
    }
    TrainControl control;
    long restored_hits = 0;  // hits learned before the snapshot this chunk resumed from
    const bool controlled = opt.save || opt.snapshot_now || opt.hits;
    control.hits = opt.hits;
    if (opt.save) {
      control.save = [&](const LearnerBatch& b) { opt.save(lo, hi, b); };
      control.interval_s = opt.snapshot_interval_s;
    }
    control.now = opt.snapshot_now;
    control.resumed = opt.restore && opt.restore(lo, hi, batch);
    if (control.resumed)
      for (int l = 0; l < batch.lanes(); ++l) restored_hits += batch.hits[static_cast<std::size_t>(l)];
    const auto t0 = std::chrono::steady_clock::now();
    train(batch, integ, sink, controlled ? &control : nullptr);
    if (control.stopped) return;  // saved mid-run: its learners resume from the snapshot
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (opt.on_policy) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      for (int i = lo; i < hi; ++i) opt.on_policy(i, batch, best_lane(batch, cl, i - lo));
    }
    long h = -restored_hits;
    for (int i = lo; i < hi; ++i) {
      LaneResult& r = results[static_cast<std::size_t>(i)];
      r = group_result(batch, cl, i - lo);
      r.finished = true;
      r.wall_s = wall;
      h += r.learning_hits;
    }
    if (opt.progress || opt.on_chunk) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      done += hi - lo;
      hits += h;
      if (opt.on_chunk) opt.on_chunk(lo, hi, results.data() + lo, restored_hits);
      if (opt.progress) opt.progress(done, src.count, hits);
    }
  };
  for_each_chunk(chunks, opt.threads, make_integrator, run_chunk);
  return results;
}

}  // namespace hybridlearn
