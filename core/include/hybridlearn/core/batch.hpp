#pragma once
// LearnerBatch: all mutable state of B independent learners ("lanes") of one system shape, stored
// structure-of-arrays (MuJoCo's mjData, Drake's Context). Every per-lane quantity is a set of rows
// of `stride` values (stride = B padded to kLanePad), lanes contiguous and each row 64-byte
// aligned: element (item, lane) of a buffer lives at [item * stride + lane]. The dimensions of
// each buffer are given beside it as (items x stride).
//
// Data flows one way: LearningProblem (constant) -> load_lane() -> integrator (writes x, t, hit)
// -> Learner::on_hits (writes Q, boundaries, next controller) -> results().
#include <algorithm>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "hybridlearn/core/aligned.hpp"
#include "hybridlearn/core/learner_params.hpp"
#include "hybridlearn/core/problem.hpp"
#include "hybridlearn/core/rng.hpp"

namespace hybridlearn {

// tuning: converged, Q frozen, the cycle's parameters tuned (LearnerParams::tune_*), then evaluating.
enum class LanePhase : std::uint8_t { learning, tuning, evaluating, done, failed };

// What a lane reports when it is finished. Written into a preallocated slot per lane.
struct LaneResult {
  std::uint64_t seed = 0;
  bool converged = false;
  long iterations = -1;        // hits up to the start of the converged exploit streak (-1: not converged)
  long learning_hits = 0;      // hits spent learning (including post-convergence learning)
  long explore_hits = 0;
  double greedy_rate = 0.0;    // long-run reward rate of the final greedy policy, boundaries frozen
  double sim_time = 0.0;       // simulated time at the end
  long integrator_steps = 0;
  long rhs_evals = 0;
  long corner_fallbacks = 0;   // hits where no valid controller pointed inward at every nearby face
  long tune_trials = 0;        // cycle tuning: parameter moves measured
  long tune_accepted = 0;      // ... and kept
  double tune_rate = 0.0;      // the last kept cycle rate the tuning measured (0: no tuning)
  long tune_start = -1;        // learning hit at which tuning began (-1: never)
  bool failed = false;
  bool finished = false;
  double wall_time = 0.0;      // seconds of wall time of the batch this learner ran in (set by train_parallel)       // set by train_parallel when the learner ran (false: cancelled before it started)
  std::string failure;         // why the lane failed (empty when it did not)
};

struct BatchShape {
  int n_internal = 0, n_external = 0, n_input = 0, n_params = 0;
  int eta = 0, k = 0;
  int window = 3;   // sigma_n^2
  int period = 8;   // longest limit-cycle period looked for
  int cycle_window = 200;  // (beta, xi) codes remembered for the limit-cycle check
  int n_ode() const { return n_internal + n_external + 1; }
  int words() const { return (k + 63) / 64; }  // 64-bit words of one controller bitset
  bool operator==(const BatchShape&) const = default;
};

// Copies `rows` rows (each `stride` long) of the listed lanes of `src` into a compact block `dst`
// of `columns` >= lanes.size() columns; extra columns repeat the last listed lane, so a kernel can
// run on whole SIMD blocks. For one flow call over a subset of lanes.
void gather_lanes(const double* src, int rows, int stride, std::span<const int> lanes, int columns, double* dst);

class LearnerBatch {
 public:
  // All problems must share one system object and one shape (eta, k, dimensions); all params one
  // window length. Validates each problem (throws ValidationError naming "learner <i>: ...").
  LearnerBatch(const std::vector<LearningProblem>& problems, const std::vector<LearnerParams>& params,
               const std::vector<std::uint64_t>& seeds);

  int lanes() const noexcept { return lanes_; }
  int stride() const noexcept { return stride_; }
  const BatchShape& shape() const noexcept { return shape_; }
  const HybridSystem& system() const noexcept { return *system_; }
  // When every lane's boundaries are the same axis-aligned set (d_i = +-e_j, as for the serpent and
  // Brockett with eta = 4), guards cost O(eta) instead of O(eta n_I): face i is axis_index[i] with
  // sign axis_sign[i]. Empty otherwise.
  const std::vector<int>& axis_index() const noexcept { return axis_index_; }
  const std::vector<double>& axis_sign() const noexcept { return axis_sign_; }
  const LearnerParams& params(int lane) const { return params_[static_cast<std::size_t>(lane)]; }
  std::size_t at(int item, int lane) const noexcept {
    return static_cast<std::size_t>(item) * static_cast<std::size_t>(stride_) + static_cast<std::size_t>(lane);
  }
  bool active(int lane) const noexcept { return phase[static_cast<std::size_t>(lane)] <= LanePhase::evaluating; }
  int active_count() const noexcept;

  // Marks a lane failed with a reason; its finished work (result slot) is kept.
  void fail_lane(int lane, std::string reason);

  // ---- continuous state (written by the integrator) ----
  AlignedVector<double> x;            // (n_ode x stride)  [x_I; x_E; r]
  AlignedVector<double> t;            // (1 x stride)      simulated time
  AlignedVector<double> u;            // (m x stride)      input of the current controller
  AlignedVector<double> sys_params;   // (n_params x stride)
  AlignedVector<std::int32_t> hit;    // (1 x stride)      boundary hit by the last segment (0-based, -1 none)
  AlignedVector<double> seg_t0;       // (1 x stride)      time at the segment's start
  AlignedVector<double> seg_r0;       // (1 x stride)      reward accumulator at the segment's start
  // ---- the problem, per lane ----
  AlignedVector<double> controllers;  // (k*m x stride)    [xi*m + j] = u_xi(j)
  AlignedVector<double> normals;      // (eta*n_I x stride) [i*n_I + j] = d_i(j)
  AlignedVector<double> centre;       // (n_I x stride)
  AlignedVector<double> offsets;      // (eta x stride)    h_i, learned
  AlignedVector<double> offset_min;   // (eta x stride)
  AlignedVector<double> offset_max;   // (eta x stride)
  AlignedVector<double> pending_step; // (eta x stride)    inward boundary moves waiting for the state to leave
  AlignedVector<std::uint8_t> valid;  // ((eta+1)*k x stride) E(beta) mask
  // ---- derived, read-mostly caches (kept in step with the above by the learner) ----
  AlignedVector<std::uint64_t> valid_bits;   // ((eta+1)*words x stride) E(beta) as bitsets
  AlignedVector<std::uint64_t> inward_bits;  // (eta*words x stride) bit a of face i: d_i.u_a < 0 (f_I = u only)
  AlignedVector<double> vmax;                // ((eta+1) x stride) V(s) = max over E(s) of Q(s, .)
  AlignedVector<std::int32_t> varg;          // ((eta+1) x stride) its argmax (lowest index on ties)
  AlignedVector<std::int32_t> undertried;    // ((eta+1) x stride) valid pairs of s with < sigma_n^2 updates
  AlignedVector<double> pair_var;            // ((eta+1)*k x stride) sigma^2(s, a), sigma_inf^2 while under-tried
  AlignedVector<double> corner_eps;   // (1 x stride)      absolute "at a face" distance
  // ---- the learner ----
  AlignedVector<double> q;             // ((eta+1)*k x stride)
  AlignedVector<double> q_hist;        // ((eta+1)*k*window x stride) ring of recent Q(s,a) values
  AlignedVector<std::int32_t> q_count; // ((eta+1)*k x stride) updates of each pair
  AlignedVector<double> v_hist;        // ((eta+1)*window x stride) ring of recent V(s)
  AlignedVector<std::int32_t> v_count; // ((eta+1) x stride)
  AlignedVector<std::int32_t> beta;    // (1 x stride) 0 = none yet, else boundary index + 1
  AlignedVector<std::int32_t> xi;      // (1 x stride) current controller (0-based)
  AlignedVector<std::uint64_t> rng;    // (4 x stride) xoshiro256** state
  AlignedVector<LanePhase> phase;      // (1 x stride)
  AlignedVector<std::uint8_t> explored;// (1 x stride) the current segment's controller was an exploration
  // ---- statistics / convergence ----
  AlignedVector<std::int64_t> hits;          // (1 x stride) learning hits so far
  AlignedVector<std::int64_t> explore_hits;  // (1 x stride)
  AlignedVector<std::int64_t> streak;        // (1 x stride) consecutive exploiting decisions
  AlignedVector<std::int64_t> converged_at;  // (1 x stride) -1 until converged
  AlignedVector<std::int32_t> cycle_ring;    // (cycle_window x stride) last (beta, xi) codes, by hit number
  AlignedVector<std::int64_t> eval_hits;     // (1 x stride)
  AlignedVector<double> eval_t0, eval_r0;    // (1 x stride)
  AlignedVector<std::int64_t> steps, rhs_evals, corner_fallbacks;  // (1 x stride) integrator/learner stats
  // ---- cycle tuning (core/src/tuning.cpp; parameter ids: offset i, eta + angle i, 2 eta + controller a) ----
  AlignedVector<std::int32_t> tune_period;   // (1 x stride) period of the converged cycle
  AlignedVector<std::int32_t> tune_state;    // (1 x stride) TuneState
  AlignedVector<std::int32_t> tune_param;    // (1 x stride) parameter under trial
  AlignedVector<std::int32_t> tune_cursor;   // (1 x stride) next parameter to try
  AlignedVector<std::int32_t> tune_pend;     // (1 x stride) parameter whose change waits for a safe hit (-1 none)
  AlignedVector<std::int64_t> tune_count;    // (1 x stride) hits since the last change was applied
  AlignedVector<std::int64_t> tune_wait;     // (1 x stride) hits the pending change has waited
  AlignedVector<double> tune_t0, tune_r0, tune_base;  // (1 x stride) measurement start, base cycle rate
  AlignedVector<double> tune_saved;    // (tune_rows x stride) base value of the parameter under trial
  AlignedVector<double> tune_pend_val; // (tune_rows x stride) value the pending change writes
  AlignedVector<double> tune_delta;    // ((2 eta + k) x stride) compass step of each parameter
  AlignedVector<std::int64_t> tune_trials, tune_accepted;  // (1 x stride)
  AlignedVector<double> tune_snap;           // (2 n_I x stride) x_I one and two cycles into the measurement
  AlignedVector<double> tune_e1;             // (1 x stride) how far x_I moved over the first measured cycle
  AlignedVector<std::int64_t> tune_start;    // (1 x stride) hit at which tuning began (-1 never)
  AlignedVector<std::int32_t> tune_dirty;    // (1 x stride) the parameter under trial differs from its base value
  AlignedVector<std::uint8_t> tune_member;   // ((eta + k) x stride) boundary i / controller eta + a is on the cycle
  int tune_rows() const noexcept { return std::max({1, shape_.n_internal, shape_.n_input}); }

  std::vector<LaneResult> results;  // (lanes) preallocated result slots

 private:
  int lanes_ = 0, stride_ = 0;
  BatchShape shape_;
  std::shared_ptr<const HybridSystem> system_;
  std::vector<LearnerParams> params_;
  std::vector<int> axis_index_;
  std::vector<double> axis_sign_;
  void load_lane(int lane, const LearningProblem& p, const ValidSets& valid_sets, std::uint64_t seed);
};

}  // namespace hybridlearn
