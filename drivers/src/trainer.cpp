#include "hybridlearn/drivers/trainer.hpp"

#include <chrono>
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

}  // namespace

std::vector<LaneResult> train_parallel(const LearnerSource& src, const IntegratorFactory& make_integrator,
                                       const ParallelOptions& opt, TraceSink* trace) {
  if (src.count < 0) throw ValidationError("learners", "count must be >= 0");
  if (opt.chunk_lanes < 1) throw ValidationError("batch", "lanes per batch must be >= 1");
  if (opt.threads < 0) throw ValidationError("threads", "must be >= 0 (0 = all hardware threads)");
  std::vector<LaneResult> results(static_cast<std::size_t>(src.count));
  const int C = opt.chunk_lanes;
  // Chunk boundaries: every C learners, and wherever the group changes.
  std::vector<int> starts;
  for (int i = 0, begin = 0; i < src.count; ++i) {
    if (i == 0 || i - begin == C || (src.group && src.group(i) != src.group(i - 1))) {
      starts.push_back(i);
      begin = i;
    }
  }
  starts.push_back(src.count);
  const int chunks = static_cast<int>(starts.size()) - 1;
  std::mutex progress_mutex;
  int done = 0;
  long hits = 0;
  auto run_chunk = [&](int c, SegmentIntegrator& integ) {
    if (opt.cancel && opt.cancel->load(std::memory_order_relaxed)) return;
    const int lo = starts[static_cast<std::size_t>(c)], hi = starts[static_cast<std::size_t>(c) + 1];
    std::vector<LearningProblem> probs;
    std::vector<LearnerParams> params;
    std::vector<std::uint64_t> seeds;
    probs.reserve(static_cast<std::size_t>(hi - lo));
    for (int i = lo; i < hi; ++i) {
      probs.push_back(src.problem(i));
      params.push_back(src.params(i));
      seeds.push_back(src.seed(i));
    }
    LearnerBatch batch = [&] {
      try {
        return LearnerBatch(probs, params, seeds);
      } catch (const LearnerError& e) {
        throw LearnerError(lo + e.index(), e.key(), e.reason());  // its index in the whole run, not the chunk's
      }
    }();
    ChunkTrace chunk_trace;
    TraceSink* sink = c == 0 ? trace : nullptr;
    if (opt.trace_for) {
      for (int i = lo; i < hi; ++i) chunk_trace.sinks.push_back(opt.trace_for(i));
      sink = &chunk_trace;
    }
    TrainControl control;
    long restored_hits = 0;  // hits learned before the snapshot this chunk resumed from
    const bool controlled = opt.save || opt.snapshot_now;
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
    long h = -restored_hits;
    for (int i = lo; i < hi; ++i) {
      LaneResult& r = results[static_cast<std::size_t>(i)];
      r = std::move(batch.results[static_cast<std::size_t>(i - lo)]);
      r.finished = true;
      r.wall_s = wall;
      h += r.learning_hits;
    }
    if (opt.progress || opt.on_chunk) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      done += hi - lo;
      hits += h;
      if (opt.on_chunk) opt.on_chunk(lo, hi, results.data() + lo);
      if (opt.progress) opt.progress(done, src.count, hits);
    }
  };
  for_each_chunk(chunks, opt.threads, make_integrator, run_chunk);
  return results;
}

}  // namespace hybridlearn
