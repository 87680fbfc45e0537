#pragma once
// Many learners across TBB tasks. The learners are cut into chunks of `chunk_lanes` lanes; each
// chunk is one LearnerBatch (its own SoA buffers, small enough to stay in cache) trained by a
// per-worker integrator, and writes its results into preallocated slots by learner index. A
// learner's numbers depend only on its own problem, parameters and seed, so results are
// bit-identical whatever the chunk size or thread count.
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
};

using IntegratorFactory = std::function<std::unique_ptr<SegmentIntegrator>()>;

struct ParallelOptions {
  int threads = 0;        // 0: all hardware threads
  int chunk_lanes = 8;    // lanes per LearnerBatch (one SIMD block; docs/performance.md)
  // Called after each chunk (from a worker thread, serialised): learners finished so far.
  std::function<void(int done, int total, long hits)> progress;
};

// Trains every learner of `source`; result i belongs to learner i. `trace` (optional) sees the
// rows of learner 0 only.
std::vector<LaneResult> train_parallel(const LearnerSource& source, const IntegratorFactory& make_integrator,
                                       const ParallelOptions& options, TraceSink* trace = nullptr);

}  // namespace hybridlearn
