#pragma once
// Saving and resuming a LearnerBatch: every mutable buffer of the learners (continuous state,
// learned offsets and pending steps, Q, histories, counts, RNG state, phase, statistics, result
// slots) goes into a versioned binary file; the problem's constant buffers (controllers,
// normals, centre, offset ranges, valid sets) go in too and are checked, not restored, on load, so
// a state is only ever resumed against the problem it was learned on. The derived caches are
// rebuilt (Learner::rebuild_caches). Loading into a batch built from the same problems and
// continuing gives bit-for-bit the run that was never interrupted.
//
// File: "HLBATCH\n", u32 version, u32 0x01020304 (byte order), the BatchShape and lane count as
// i32, then named sections (u32 name length, name, u32 element size, u64 element count, bytes),
// then the result slots. Native byte order and IEEE doubles: a file moves between machines of
// the same byte order.
#include <iosfwd>
#include <string>

#include "hybridlearn/core/batch.hpp"

namespace hybridlearn {

inline constexpr unsigned kBatchStateVersion = 1;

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
