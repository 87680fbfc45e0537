#pragma once
// Cycle tuning, beyond the paper (modes "oriented" and "adaptive"; docs/algorithm.md).
//
// Once a lane has converged to a limit cycle, its Q table is frozen and the greedy cycle's
// continuous parameters are tuned by a compass search on the measured long-run rate: one
// parameter (a boundary offset, a boundary's normal angle, a controller's direction) of a boundary
// or controller the cycle uses is moved by +step; the lane flies settle cycles, then measures
// Δr/Δt over whole cycles; the move is kept if the rate rose and the cycle kept its period, else
// -step is tried, else the parameter goes back and its step halves. Everything a robot could
// measure: no model of the flow is used beyond the reward it collects.
//
// Invariants kept after every change: D-bar is a non-empty polytope inside the box (an LP per
// +-axis), every boundary has a valid controller (condition (3)), the state is strictly inside
// every boundary it is not on (a boundary change waits for a hit where that holds), and E(beta)
// with its bitsets and the learner's caches are recomputed from the new normals / controllers
// (LearnerBatch::rebuild_caches). Its buffers are LearnerBatch::tune (HYBRIDLEARN_TUNE_BUFFERS).
#include "hybridlearn/core/batch.hpp"

namespace hybridlearn {

enum TuneState : std::int32_t {
  tune_base = 0,      // measuring the rate of the unchanged cycle
  tune_plus = 1,      // measuring parameter + step
  tune_minus = 2,     // measuring parameter - step
  tune_revert = 3,    // waiting to put the parameter back, then the next trial
  tune_idle = 4,      // every parameter's step is below tune_min_step: fly the cycle
  tune_final = 5,     // the budget is spent: waiting to put an unkept trial back
  tune_finished = 6,  // ready for the frozen evaluation
};

// Is D-bar = {x : d_i.(x - centre) <= h_i} of the lane non-empty, bounded and inside the
// system's box? (2 n_I LPs.)
bool dbar_inside_box(const LearnerBatch& b, int lane);

// The lane converged to a cycle of `period` hits: start tuning (phase becomes tuning).
void begin_tuning(LearnerBatch& b, int lane, int period);

// One hit of a tuning lane, before its next decision (the state is on boundary b.hit[lane]).
// Applies a pending change when that is safe now, ends measurements and starts trials.
void tuning_hit(LearnerBatch& b, int lane);

// The post-convergence budget is spent: returns true when the lane can be evaluated now (no unkept
// trial left in place); otherwise it has asked for the revert and must stay in tuning.
bool tuning_finish(LearnerBatch& b, int lane);

}  // namespace hybridlearn
