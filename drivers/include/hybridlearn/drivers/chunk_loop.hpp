#pragma once
// The drivers' one parallel loop (train_parallel, evaluate_policies): chunks [0, chunks) across
// TBB tasks in an arena of `threads` threads (0: all hardware threads). Each worker thread gets
// one integrator from `make_integrator` and keeps it for every chunk it runs. A chunk must write
// only its own slots, so what it computes does not depend on which worker ran it or when.
#include <functional>

#include "hybridlearn/core/integrator.hpp"

namespace hybridlearn {

using ChunkBody = std::function<void(int chunk, SegmentIntegrator& integrator)>;

// Returns once every chunk has run; an exception thrown by a chunk is rethrown here.
void for_each_chunk(int chunks, int threads, const IntegratorFactory& make_integrator, const ChunkBody& run_chunk);

}  // namespace hybridlearn
