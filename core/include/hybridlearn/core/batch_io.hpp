#pragma once
// Saving and resuming a LearnerBatch. The file holds every buffer of the batch's lists
// (HYBRIDLEARN_BATCH_BUFFERS and HYBRIDLEARN_TUNE_BUFFERS in batch.hpp) but the caches, and the
// result slots. On load, state and stat buffers (continuous state, the boundaries, normals and
// controllers tuning rewrites, Q, histories, counts, RNG state, phase, tuning, statistics) are
// restored; param buffers (the problem's constant data and its fingerprint problem_id) must
// equal the batch's, so a state is only ever resumed against the problem it was learned on; then
// every cache is rebuilt (LearnerBatch::rebuild_caches). Loading into a batch built from the same
// problems and continuing gives bit-for-bit the run that was never interrupted, in any phase.
//
// File: "HLBATCH\n", u32 version, u32 0x01020304 (byte order), the BatchShape and lane count as
// i32, then named sections (u32 name length, name, u32 element size, u64 element count, bytes),
// then the result slots. Native byte order and IEEE doubles: a file moves between machines of
// the same byte order. A file of another version is refused (the buffer lists changed).
#include <iosfwd>
#include <string>

#include "hybridlearn/core/batch.hpp"

namespace hybridlearn {

// 2: the buffer tables, with tuning, normals and controllers as state and problem_id.
inline constexpr unsigned kBatchStateVersion = 7;  // 4: step_h, resume_phase, target_since (evaluations); 5: rate windows; 6: lanes' groups, exchanges; 7: lane-major tables, no padding lanes

void save_batch_state(const LearnerBatch& b, std::ostream& out);
// Writes PATH.tmp, then renames it over PATH (a crash never leaves half a file). Throws
// ValidationError(who, ...) when it cannot write.
void save_batch_state(const LearnerBatch& b, const std::string& path, const std::string& who);

// Restores the state saved from a batch of the same shape and problems. Throws
// ValidationError(who, ...) naming what does not match (version, shape, a problem buffer) or
// where the file is truncated.
void load_batch_state(LearnerBatch& b, std::istream& in, const std::string& who);
void load_batch_state(LearnerBatch& b, const std::string& path, const std::string& who);

}  // namespace hybridlearn
