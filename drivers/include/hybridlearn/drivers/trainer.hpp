#pragma once
// Many learners across TBB tasks. The learners are cut into chunks of `chunk_lanes` lanes; each
// chunk is one LearnerBatch (its own SoA buffers, small enough to stay in cache) trained by a
// per-worker integrator, and writes its results into preallocated slots by learner index. A
// learner's numbers depend only on its own problem, parameters and seed, so results are
// bit-identical whatever the chunk size or thread count.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/core/integrator.hpp"
#include "hybridlearn/core/learner.hpp"

namespace hybridlearn {

// Where learner i comes from. The callbacks are called from several threads at once.
struct LearnerSource {
  int count = 0;
  std::function<LearningProblem(int)> problem;
  std::function<LearnerParams(int)> params;
  std::function<std::uint64_t(int)> seed;
  // Optional: learners of different groups never share a batch (a batch needs one shape, so a
  // sweep over e.g. the serpent's link count puts each shape in its own group). Null: one group.
  std::function<int(int)> group;
};

struct ParallelOptions {
  int threads = 0;        // 0: all hardware threads
  int chunk_lanes = 8;    // lanes per LearnerBatch (one SIMD block; docs/performance.md)
  // Called after each chunk (from a worker thread, serialised): learners finished so far.
  std::function<void(int done, int total, long hits)> progress;
  // Called after each chunk (serialised, before `progress`) with the chunk's learners [lo, hi)
  // and their results, so a caller can write them out as they finish; `restored_hits`: of their
  // learning hits, those a resumed chunk had learned before its snapshot (0 otherwise).
  std::function<void(int lo, int hi, const LaneResult* results, long restored_hits)> on_chunk;
  // Optional: called (serialised, before on_chunk) for each finished learner of a chunk with its
  // batch and the lane whose result it reports, to read its policy (core/policy.hpp) from.
  std::function<void(int learner, const LearnerBatch& batch, int lane)> on_policy;
  // Optional per-learner traces: a sink for learner i, or null. Overrides `trace` when set.
  std::function<TraceSink*(int learner)> trace_for;
  // Set (e.g. from a SIGINT handler) to start no further chunks; chunks already running finish
  // and are reported. Learners never started keep a default LaneResult with `finished` false.
  const std::atomic<bool>* cancel = nullptr;
  // In-flight snapshots (learner.hpp TrainControl), for each chunk of learners [lo, hi): `restore`
  // may load a saved batch into the freshly built one and return true (it then continues from
  // there); `save` writes a standing batch, every snapshot_interval_s and once snapshot_now is
  // set, after which running chunks stop (their learners stay unfinished). Null: no snapshots;
  // snapshot_now then still stops the running chunks at their next standstill (Python's Ctrl-C).
  std::function<bool(int lo, int hi, LearnerBatch& batch)> restore;
  std::function<void(int lo, int hi, const LearnerBatch& batch)> save;
  double snapshot_interval_s = 0.0;
  const std::atomic<bool>* snapshot_now = nullptr;
  // Optional: every boundary hit of every batch is counted here as it happens (TrainControl::hits).
  std::atomic<long>* hits = nullptr;
};

// Where train_parallel cuts `source` into chunks: the first learner of each chunk, then
// source.count. A chunk holds learners until it has chunk_lanes lanes (a learner with more lanes
// is a chunk of its own), and a new group starts a new chunk.
std::vector<int> chunk_starts(const LearnerSource& source, int chunk_lanes);

// Trains every learner of `source`; result i belongs to learner i. `trace` (optional) sees the
// rows of learner 0 only.
std::vector<LaneResult> train_parallel(const LearnerSource& source, const IntegratorFactory& make_integrator,
                                       const ParallelOptions& options, TraceSink* trace = nullptr);

}  // namespace hybridlearn
