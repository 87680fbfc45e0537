#pragma once
// LearnerBatch: all mutable state of B independent learners ("lanes") of one system shape, stored
// structure-of-arrays (MuJoCo's mjData, Drake's Context). Every per-lane quantity is a set of rows
// of `stride` values (stride = B padded to kLanePad), lanes contiguous and each row 64-byte
// aligned: element (item, lane) of a buffer lives at [item * stride + lane]. Every buffer is
// listed once, with its rows (items), role and meaning, in HYBRIDLEARN_BATCH_BUFFERS below.
//
// Data flows one way: LearningProblem (constant) -> load_lane() -> integrator (writes x, t, hit)
// -> Learner::on_hits (writes Q through set_q / learn_q, boundaries, next controller) -> results.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hybridlearn/base/aligned.hpp"
#include "hybridlearn/core/learner_params.hpp"
#include "hybridlearn/core/problem.hpp"
#include "hybridlearn/core/result.hpp"
#include "hybridlearn/base/rng.hpp"

namespace hybridlearn {

// tuning: converged, Q frozen, the cycle's parameters tuned (LearnerParams::tune_*), then evaluating.
// paused: waiting at a hit, for an evaluation (LearnerParams::evaluate_every: a copy of the lane
// evaluates its greedy policy) or a snapshot (TrainControl); train() then returns it to
// resume_phase. Not active.
enum class LanePhase : std::uint8_t { learning, tuning, evaluating, done, failed, paused };

struct BatchShape {
  int n_internal = 0, n_external = 0, n_input = 0, n_params = 0;
  int eta = 0, k = 0;
  int window = 3;   // sigma_n^2
  int period = 8;   // longest limit-cycle period looked for
  int cycle_window = 200;  // (beta, xi) codes remembered for the limit-cycle check
  bool keeps_best = false;  // a lane keeps its best policy (LearnerParams::keep_best): best_q is allocated
  int n_ode() const { return n_internal + n_external + 1; }
  int words() const { return (k + 63) / 64; }  // 64-bit words of one controller bitset
  int states() const { return eta + 1; }       // boundary states beta = 0..eta
  int pairs() const { return states() * k; }   // boundary-controller pairs (beta, xi)
  int tune_params() const { return 2 * eta + k; }  // tuning ids: offset i, eta + angle i, 2 eta + controller a
  int tune_rows() const { return std::max({1, n_internal, n_input}); }  // rows of one tuned value
  bool operator==(const BatchShape&) const = default;
};

// What a buffer holds, which decides what a save file does with it (core/src/batch_io.cpp):
// param: per-lane problem data that never changes (saved, and a load refuses a file whose values
//        differ: a state resumes only against the problem it was learned on);
// state: mutable learner / continuous state, including the parameters tuning rewrites (restored);
// stat:  statistics and convergence counters (restored);
// cache: derived, read-mostly, rebuilt from the others (LearnerBatch::rebuild_caches; not saved).
enum class BufferRole : std::uint8_t { param, state, stat, cache };

// THE list of a batch's per-lane buffers, as MuJoCo's mjxmacro: X(name, element type, rows,
// initial value, role, doc). `rows` is an expression of the BatchShape `s`; every buffer is
// (rows x stride), element (item, lane) at [item * stride + lane]; the lane-major ones are in
// HYBRIDLEARN_LANE_MAJOR_BUFFERS below. The lists declare the members, allocate them, and drive
// copies, the save file and the tests that perturb every buffer.
#define HYBRIDLEARN_BATCH_BUFFERS(X)                                                                          \
  /* ---- continuous state (written by the integrator) ---- */                                               \
  X(x, double, s.n_ode(), 0.0, state, "(n_ode) [x_I; x_E; r]")                                                \
  X(t, double, 1, 0.0, state, "(1) simulated time")                                                          \
  X(u, double, s.n_input, 0.0, state, "(m) input of the current controller")                                 \
  X(sys_params, double, std::max(1, s.n_params), 0.0, state, "(n_params) system parameters (a robot measures them)") \
  X(hit, std::int32_t, 1, -1, state, "(1) boundary hit by the last segment (0-based, -1 none)")              \
  X(seg_t0, double, 1, 0.0, state, "(1) time at the segment's start")                                        \
  X(seg_r0, double, 1, 0.0, state, "(1) reward accumulator at the segment's start")                          \
  X(step_h, double, 1, 0.0, state, "(1) the adaptive integrator's next step size, carried across segments (0: none yet)") \
  /* ---- the problem, per lane (tuning rewrites controllers, normals and offsets) ---- */                   \
  X(normals, double, s.eta * s.n_internal, 0.0, state, "(eta*n_I) [i*n_I + j] = d_i(j)")                     \
  X(centre, double, s.n_internal, 0.0, param, "(n_I) the point offsets are measured from")                   \
  X(offsets, double, s.eta, 0.0, state, "(eta) h_i, learned")                                                \
  X(offset_min, double, s.eta, 0.0, param, "(eta) lower limit of h_i")                                       \
  X(offset_max, double, s.eta, 0.0, param, "(eta) upper limit of h_i for the per-hit step")                  \
  X(pending_step, double, s.eta, 0.0, state, "(eta) inward boundary moves waiting for the state to leave")  \
  X(corner_eps, double, 1, 0.0, param, "(1) absolute \"at a face\" distance")                                \
  X(problem_id, std::uint64_t, 1, 0, param, "(1) fingerprint of the lane's problem as it was loaded")       \
  X(group, std::int32_t, 1, 0, param, "(1) the lanes of one group learn together (LearnerParams::lanes); its first lane") \
  /* ---- derived, read-mostly caches (rebuild_caches) ---- */                                               \
  X(valid_bits, std::uint64_t, s.states() * s.words(), 0, cache, "((eta+1)*words) E(beta) as bitsets")       \
  X(inward_bits, std::uint64_t, s.eta * s.words(), 0, cache, "(eta*words) bit a of face i: d_i.u_a < 0 (f_I = u only)") \
  X(away_bits, std::uint64_t, s.eta * s.words(), 0, cache, "(eta*words) bit a of face i: d_i.u_a <= 0, never nearer (f_I = u only)") \
  X(flight_exact, std::uint64_t, s.words(), 0, cache, "(words) controllers with a component outside 1e+-30: flights exact") \
  X(vmax, double, s.states(), 0.0, cache, "(eta+1) V(s) = max over E(s) of Q(s, .)")                          \
  X(varg, std::int32_t, s.states(), 0, cache, "(eta+1) its argmax (lowest index on ties)")                   \
  X(undertried, std::int32_t, s.states(), 0, cache, "(eta+1) valid pairs of s with < sigma_n^2 updates")     \
  /* ---- the learner ---- */                                                                                \
  X(v_hist, double, s.states() * s.window, 0.0, state, "((eta+1)*window) ring of recent V(s)")              \
  X(v_count, std::int32_t, s.states(), 0, state, "(eta+1) updates of V(s)")                                  \
  X(state_explores, std::int64_t, s.states(), 0, state, "(eta+1) explorations chosen at s (max_state_explorations)") \
  X(beta, std::int32_t, 1, 0, state, "(1) 0 = none yet, else boundary index + 1")                            \
  X(xi, std::int32_t, 1, 0, state, "(1) current controller (0-based)")                                       \
  X(rng, std::uint64_t, 4, 0, state, "(4) xoshiro256** state")                                               \
  X(phase, LanePhase, 1, LanePhase::done, state, "(1) padding lanes stay done, never active")                \
  X(explored, std::uint8_t, 1, 0, state, "(1) the current segment's controller was an exploration")          \
  X(cycle_ring, std::int32_t, s.cycle_window, -1, state, "(cycle_window) last (beta, xi) codes, by hit number") \
  X(eval_t0, double, 1, 0.0, state, "(1) time at the start of the measured evaluation")                      \
  X(win_t0, double, 1, 0.0, state, "(1) steady check: time at the current window's start")                   \
  X(win_r0, double, 1, 0.0, state, "(1) steady check: reward accumulator there")                             \
  X(win_explore0, std::int64_t, 1, 0, state, "(1) steady check: explore_hits there")                         \
  X(win_prev_rate, double, 1, 0.0, state, "(1) steady check: the last window's reward rate (0: none, or it explored)") \
  X(eval_r0, double, 1, 0.0, state, "(1) reward accumulator there")                                          \
  X(rwin_t0, double, 1, 0.0, state, "(1) rate windows (rate_window): time at the current window's start")     \
  X(rwin_r0, double, 1, 0.0, state, "(1) rate windows: reward accumulator there")                             \
  X(best_offsets, double, s.eta, 0.0, state, "(eta) the offsets there")                                      \
  X(resume_phase, LanePhase, 1, LanePhase::done, state, "(1) the phase a paused lane returns to")            \
  X(evaluation_due, std::uint8_t, 1, 0, state, "(1) the lane paused for an evaluation not yet run") \
  X(exchange_due, std::uint8_t, 1, 0, state, "(1) the lane paused for its group's exchange (lanes > 1)") \
  X(xchg_t0, double, 1, 0.0, state, "(1) time at the group's last exchange (its rate since ranks it)") \
  X(xchg_r0, double, 1, 0.0, state, "(1) reward accumulator there") \
  /* ---- statistics / convergence ---- */                                                                   \
  X(hits, std::int64_t, 1, 0, stat, "(1) learning hits so far")                                              \
  X(explore_hits, std::int64_t, 1, 0, stat, "(1) learning hits after an exploration")                        \
  X(streak, std::int64_t, 1, 0, stat, "(1) consecutive exploiting decisions")                                \
  X(converged_at, std::int64_t, 1, -1, stat, "(1) hits before the converged streak, -1 until converged")     \
  X(steady_at, std::int64_t, 1, -1, stat, "(1) first hit of the first of two steady windows, -1 until steady") \
  X(best_window, double, 1, -HUGE_VAL, stat, "(1) the highest rate-window rate so far (-inf: none)")          \
  X(low_after_steady, double, 1, HUGE_VAL, stat, "(1) the lowest rate-window rate once steady (+inf: none)")  \
  X(eval_hits, std::int64_t, 1, 0, stat, "(1) evaluation hits so far")                                       \
  X(steps, std::int64_t, 1, 0, stat, "(1) integrator steps")                                                 \
  X(rhs_evals, std::int64_t, 1, 0, stat, "(1) right-hand side evaluations")                                  \
  X(corner_fallbacks, std::int64_t, 1, 0, stat, "(1) hits with no controller inward at every near face") \
  X(target_since, std::int64_t, 1, -1, stat, "(1) first evaluation of the current run at >= target_rate (-1: the last was below)")

// THE list of the lane-major buffers, the same X(...) form: lane l's `rows` values are one block
// [l * rows, (l + 1) * rows), and only the batch's lanes have one (no padding lanes). These are
// the tables a learner scans one lane at a time (one boundary state's k pairs are contiguous) and
// the ones that grow with (eta + 1) k: at N = 240 they are ~110 MB a lane. Element (item, lane) is
// at lane_at(item, lane, rows); pair_at / hist_at for the pair tables.
#define HYBRIDLEARN_LANE_MAJOR_BUFFERS(X)                                                                     \
  X(controllers, double, s.k * s.n_input, 0.0, state, "(k*m) [xi*m + j] = u_xi(j); ctrl_at")                          \
  /* filled for f_I = u with axis-aligned faces only (core/flights.hpp) */                                   \
  X(flight_recip, float, s.k * s.n_input, 0.0f, cache, "(k*m) [j*k + a] = 1/u_a(j), NaN if u_a(j) = 0 or outside 1e+-30") \
  X(q, double, s.pairs(), 0.0, state, "((eta+1)*k) Q(s, a); written only by set_q")                          \
  X(q_hist, double, s.pairs() * s.window, 0.0, state, "((eta+1)*k*window) ring of recent Q(s,a) values")     \
  X(q_count, std::int32_t, s.pairs(), 0, state, "((eta+1)*k) updates of each pair")                          \
  X(best_q, double, s.keeps_best ? s.pairs() : 0, 0.0, state, "((eta+1)*k, or 0) Q at the end of the best rate window (keep_best)")

// The cycle tuning's buffers (core/src/tuning.cpp; parameter ids: offset i, eta + angle i,
// 2 eta + controller a), the same X(...) form. All of it is state or stat: a run that is saved
// while tuning resumes exactly.
#define HYBRIDLEARN_TUNE_BUFFERS(X)                                                                           \
  X(period, std::int32_t, 1, 0, state, "(1) period of the converged cycle")                                  \
  X(state, std::int32_t, 1, 0, state, "(1) TuneState")                                                       \
  X(param, std::int32_t, 1, -1, state, "(1) parameter under trial")                                          \
  X(cursor, std::int32_t, 1, 0, state, "(1) next parameter to try")                                          \
  X(pend, std::int32_t, 1, -1, state, "(1) parameter whose change waits for a safe hit (-1 none)")           \
  X(count, std::int64_t, 1, 0, state, "(1) hits since the last change was applied")                          \
  X(wait, std::int64_t, 1, 0, state, "(1) hits the pending change has waited")                               \
  X(t0, double, 1, 0.0, state, "(1) time at the measurement's start")                                       \
  X(r0, double, 1, 0.0, state, "(1) reward accumulator there")                                               \
  X(base, double, 1, 0.0, state, "(1) the base cycle rate (the last kept measurement)")                      \
  X(saved, double, s.tune_rows(), 0.0, state, "(tune_rows) base value of the parameter under trial")         \
  X(pend_val, double, s.tune_rows(), 0.0, state, "(tune_rows) value the pending change writes")              \
  X(delta, double, s.tune_params(), 0.0, state, "(2 eta + k) compass step of each parameter")                \
  X(snap, double, 2 * s.n_internal, 0.0, state, "(2 n_I) x_I one and two cycles into the measurement")       \
  X(e1, double, 1, 0.0, state, "(1) how far x_I moved over the first measured cycle")                        \
  X(dirty, std::int32_t, 1, 0, state, "(1) the parameter under trial differs from its base value")           \
  X(member, std::uint8_t, s.eta + s.k, 0, state, "(eta + k) boundary i / controller eta + a is on the cycle") \
  X(trials, std::int64_t, 1, 0, stat, "(1) parameter moves measured")                                        \
  X(accepted, std::int64_t, 1, 0, stat, "(1) ... and kept")                                                  \
  X(start, std::int64_t, 1, -1, stat, "(1) hit at which tuning began (-1 never)")

#define HYBRIDLEARN_DECLARE_BUFFER(name, type, rows, init, role, doc) AlignedVector<type> name;

struct TuneBuffers {
  HYBRIDLEARN_TUNE_BUFFERS(HYBRIDLEARN_DECLARE_BUFFER)
};

// Copies `rows` rows (each `stride` long) of the listed lanes of `src` into a compact block `dst`
// of `columns` >= lanes.size() columns; extra columns repeat the last listed lane, so a kernel can
// run on whole SIMD blocks. For one flow call over a subset of lanes.
void gather_lanes(const double* src, int rows, int stride, std::span<const int> lanes, int columns, double* dst);

// The stride of a batch of `lanes` lanes: padded to kLanePad, plus one more block when that is a
// multiple of kAliasLanes. Rows 2 KB apart (or 4 KB, 8 KB, ...) fall in a handful of L1 sets, and
// the per-lane loops over a lane's rows (dopri's accept, the flight estimates) then missed on
// every row: a batch of 1 024 lanes cost 3x per update.
inline constexpr int kAliasLanes = 256;
int batch_stride(int lanes);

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
  // A lane-major buffer of `rows` rows (HYBRIDLEARN_LANE_MAJOR_BUFFERS): element (item, lane).
  static std::size_t lane_at(std::size_t item, int lane, std::size_t rows) noexcept {
    return static_cast<std::size_t>(lane) * rows + item;
  }
  // Pair (s * k + a) of q, q_count and best_q; entry j of its ring in q_hist.
  std::size_t pair_at(int pair, int lane) const noexcept {
    return lane_at(static_cast<std::size_t>(pair), lane, static_cast<std::size_t>(shape_.pairs()));
  }
  // Component j of controller a (controllers).
  std::size_t ctrl_at(int a, int j, int lane) const noexcept {
    const auto m = static_cast<std::size_t>(shape_.n_input);
    return lane_at(static_cast<std::size_t>(a) * m + static_cast<std::size_t>(j), lane, static_cast<std::size_t>(shape_.k) * m);
  }
  std::size_t hist_at(int pair, int j, int lane) const noexcept {
    return pair_at(pair, lane) * static_cast<std::size_t>(shape_.window) + static_cast<std::size_t>(j);
  }
  // True for the buffers of HYBRIDLEARN_LANE_MAJOR_BUFFERS (by name, as for_each_buffer passes it).
  static bool is_lane_major(std::string_view name) noexcept;
  // A buffer's rows: its size over the stride, or over the lanes for a lane-major one.
  template <class V>
  std::size_t rows_of(std::string_view name, const V& buf) const noexcept {
    return buf.size() / static_cast<std::size_t>(is_lane_major(name) ? lanes_ : stride_);
  }
  bool active(int lane) const noexcept { return phase[static_cast<std::size_t>(lane)] <= LanePhase::evaluating; }
  int active_count() const noexcept;

  // Marks a lane failed with a reason; its finished work (result slot) is kept.
  void fail_lane(int lane, std::string reason);

  HYBRIDLEARN_BATCH_BUFFERS(HYBRIDLEARN_DECLARE_BUFFER)
  HYBRIDLEARN_LANE_MAJOR_BUFFERS(HYBRIDLEARN_DECLARE_BUFFER)
  TuneBuffers tune;

  // Calls f(name, buffer, role) for every buffer of both lists (tuning's named "tune.<name>").
  template <class F>
  void for_each_buffer(F&& f) { visit_buffers(*this, f); }
  template <class F>
  void for_each_buffer(F&& f) const { visit_buffers(*this, f); }

  // ---- Q and the caches derived from it ----
  // Writes Q(s, a) of a lane and keeps V(s) and its argmax right: the one writer of q.
  void set_q(int lane, int s, int a, double value);
  // A learning update of pair (s, a) to `value`: set_q, and the pair's and V(s)'s histories
  // (q_hist, q_count, v_hist, v_count) with the cache that follows them (undertried).
  void learn_q(int lane, int s, int a, double value);
  // sigma^2 of one pair (sigma_inf^2 while it has fewer than sigma_n^2 updates), and of V(s).
  double pair_variance(int lane, int s, int a) const;
  double value_variance(int lane, int s) const;
  bool is_valid(int lane, int s, int a) const noexcept {
    return (valid_bits[at(s * shape_.words() + a / 64, lane)] >> (a % 64)) & 1u;
  }
  // Rebuilds every cache buffer of a lane from the others: for f_I = u, E(beta) and the inward
  // sets from the normals and controllers; then V(s), its argmax, the pair variances and the
  // under-tried counts. (Other flows keep the E(beta) found at set-up: their normals and
  // controllers never change.) For code that edits histories directly (tests, a resume).
  // Returns false when some boundary has no valid controller.
  bool rebuild_caches(int lane);

  // Copies the lane's statistics into its result slot (all but greedy_rate, failure, the
  // evaluations' fields and those the drivers set: pct_*, wall_s, finished).
  void fill_result(int lane);
  // A new batch of copies of the listed lanes, every buffer and parameter as it is now (lane c of
  // the copy = lanes[c]): an evaluation runs on such a copy while the original waits.
  LearnerBatch clone_lanes(std::span<const int> lanes) const;
  // Lane `dst` becomes a copy of lane `src` (an exchange of LearnerParams::lanes), every buffer but
  // the ones that stay the lane's own: its random stream (rng), its group and the work it did
  // (steps, rhs_evals). Its result slot stays its own.
  void assign_lane(int dst, int src);

  std::vector<LaneResult> results;  // (lanes) preallocated result slots

 private:
  int lanes_ = 0, stride_ = 0;
  BatchShape shape_;
  std::shared_ptr<const HybridSystem> system_;
  std::vector<LearnerParams> params_;
  std::vector<int> axis_index_;
  std::vector<double> axis_sign_;
  LearnerBatch(const LearnerBatch& src, std::span<const int> lanes);  // clone_lanes
  void load_lane(int lane, const LearningProblem& p, const ValidSets& valid_sets, std::uint64_t seed);
  std::vector<ValidSets> validate_lanes(const std::vector<LearningProblem>& problems,
                                       const std::vector<LearnerParams>& params) const;
  void allocate_buffers();
  void find_axis_aligned_faces(const std::vector<LearningProblem>& problems);
  void rescan_value(int lane, int s);
  void rebuild_flight_cache(int lane);
  template <class Self, class F>
  static void visit_buffers(Self& self, F& f) {
#define HYBRIDLEARN_VISIT_BUFFER(name, type, rows, init, role, doc) f(#name, self.name, BufferRole::role);
#define HYBRIDLEARN_VISIT_TUNE(name, type, rows, init, role, doc) f("tune." #name, self.tune.name, BufferRole::role);
    HYBRIDLEARN_BATCH_BUFFERS(HYBRIDLEARN_VISIT_BUFFER)
    HYBRIDLEARN_LANE_MAJOR_BUFFERS(HYBRIDLEARN_VISIT_BUFFER)
    HYBRIDLEARN_TUNE_BUFFERS(HYBRIDLEARN_VISIT_TUNE)
#undef HYBRIDLEARN_VISIT_BUFFER
#undef HYBRIDLEARN_VISIT_TUNE
  }
};

// E(beta) of one face for f_I = u, the one place it is computed from a lane's buffers: sets bit a
// (of `words` words at bits[w * bits_stride]) when controller a points into D-bar at face i,
// d_i . u_a < 0 (condition (3)); controller a's inputs are rows a*m .. a*m + n_I - 1. Returns
// whether any controller does.
bool inward_controllers(const LearnerBatch& b, int lane, int face, std::uint64_t* bits, std::size_t bits_stride);
// The same set and, when `away` is not null, in the same pass the controllers along the face or
// inward (d_i.u_a <= 0: they never bring the state nearer to it). Returns whether any is inward.
bool face_controllers(const LearnerBatch& b, int lane, int face, std::uint64_t* inward, std::uint64_t* away,
                      std::size_t bits_stride);

}  // namespace hybridlearn
