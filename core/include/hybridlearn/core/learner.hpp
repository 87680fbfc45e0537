#pragma once
// Algorithm 1 of the paper for every lane of a batch: Q-learning over boundary-controller pairs
// (update (10)), directed exploration from the variance of recent updates, finite-difference
// boundary ascent, limit-cycle detection, then a greedy evaluation with everything frozen.
// See docs/algorithm.md for each equation's place here and for the readings chosen.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/core/corner_rule.hpp"
#include "hybridlearn/core/integrator.hpp"

namespace hybridlearn {

// One row per boundary hit of a traced lane: everything Fig. 3 plots.
struct TraceRow {
  int lane = 0;
  long hit = 0;             // hit number within the lane (learning hits, then evaluation hits)
  double t = 0.0;
  const double* x = nullptr;  // (n_state) x_I then x_E at the hit, contiguous
  int n_internal = 0, n_external = 0;
  double reward = 0.0;      // the reward of the segment that just ended
  int beta = 0;             // boundary hit (1-based, as in the paper)
  int xi = 0;               // controller chosen there (1-based)
  double sigma2 = 0.0;      // the exploration statistic sigma^2(beta) of that decision
  bool explore = false;
  bool evaluating = false;
};

class TraceSink {
 public:
  virtual ~TraceSink() = default;
  virtual bool wants(int lane) const = 0;
  virtual void row(const TraceRow& r) = 0;
};

// Snapshots of a running batch (docs/reliability.md, "In-flight snapshots"). When one is due,
// every lane pauses at its next hit; once the whole batch stands still, `save` sees it. A batch
// loaded from what it wrote continues exactly where this one did (train with resumed = true),
// because pausing is invisible to the learners (as at an evaluation).
struct TrainControl {
  std::function<void(const LearnerBatch&)> save;  // null: `now` only stops, nothing is written
  double interval_s = 0.0;                 // save every this many seconds of wall time (0: only on `now`)
  const std::atomic<bool>* now = nullptr;  // once set: save at the next standstill, then stop
  bool resumed = false;                    // the batch was loaded from a snapshot: do not start it again
  bool stopped = false;                    // out: stopped after a `now` save (its results are incomplete)
  long saves = 0;                          // out: snapshots written
  // Optional: every boundary hit the batch processes (learning and evaluation) is added here, one
  // relaxed add per step of the batch, so a progress line can count work while batches run.
  std::atomic<long>* hits = nullptr;
};

class Learner final : public HitHandler {
 public:
  explicit Learner(TraceSink* trace = nullptr, const TrainControl* control = nullptr);
  // Chooses every lane's first controller (beta = 0: every controller valid, all unexplored).
  void start(LearnerBatch& b);
  void on_hits(LearnerBatch& b, std::span<const int> lanes) override;

  // Exposed for tests: the decision at boundary state s for a lane whose state is x (n_ode rows
  // of the batch layout).
  struct Decision {
    int xi = -1;
    bool explore = false;
    double sigma2 = 0.0;
  };
  Decision decide(LearnerBatch& b, int lane, int s, bool learning);
  // keep_best at the end of learning: the best window's Q and offsets come back, but no boundary
  // passes the state (such a face keeps its offset). Exposed for tests.
  static void restore_best(LearnerBatch& b, int lane);
  // A snapshot is due: lanes pause at their next hit until train() has saved the batch.
  bool pausing() const noexcept { return pausing_; }
  void saved();  // the snapshot is written: the next one is due interval_s from now
  // Starts the frozen greedy evaluation from where the lane stands (a copy of a lane paused at a
  // evaluation, or a policy search's candidate at its initial state); its result's greedy_rate
  // is the rate measured.
  void begin_frozen_evaluation(LearnerBatch& b, int lane);
  // (The pair and value variances, the caches and Q's one writer, set_q, are LearnerBatch's.)

 private:
  // What a hit gives every phase: the lane, the boundary state it lands in, time, reward.
  struct Hit {
    int lane, s_next;
    double t, r, reward;  // time, reward accumulator, the segment's reward (LearnerParams::reward)
  };
  // One hit of one lane, by phase (learning, tuning, evaluating).
  void process(LearnerBatch& b, int lane, const double* rate, std::size_t rate_stride);
  void pause_at_hit(LearnerBatch& b, int lane);
  bool segment_ok(LearnerBatch& b, int lane);
  static Hit read_hit(const LearnerBatch& b, int lane);
  void learning_hit(LearnerBatch& b, const Hit& h, const double* rate, std::size_t rate_stride);
  void tuning_phase_hit(LearnerBatch& b, const Hit& h);
  void evaluating_hit(LearnerBatch& b, const Hit& h);
  static void update_q(LearnerBatch& b, const Hit& h);
  static void boundary_ascent(LearnerBatch& b, int lane, const double* rate, std::size_t rate_stride);
  static void apply_pending_steps(LearnerBatch& b, int lane, int hit_face);
  static bool start_tuning_if_due(LearnerBatch& b, const Hit& h, long n);
  static void check_steady(LearnerBatch& b, const Hit& h, long n);
  static void observe_rate_window(LearnerBatch& b, const Hit& h, long n);
  static void start_evaluation(LearnerBatch& b, const Hit& h);
  void trace_hit(const LearnerBatch& b, const Hit& h, long hit_no, const Decision& d, bool evaluating);
  void begin_segment(LearnerBatch& b, int lane, int s, const Decision& d);
  TraceSink* trace_;
  const TrainControl* control_;
  std::chrono::steady_clock::time_point next_save_;
  bool pausing_ = false;
  CornerRule corners_;
  // scratch, reused across calls: the hits' rates and their gathered inputs, a traced row
  std::vector<double> hit_rates_, gather_x_, gather_u_, gather_p_, rates_, xrow_;
};

// The steady criterion (docs/algorithm.md, "Steady"), the paper's own words: the external state
// increases at a steady rate and the learner has stopped exploring. Learning hits are cut into
// windows of `window` (= converge_window) hits; a window is quiet when at most
// kSteadyExploreFraction of its hits followed an exploration, and the learner is steady once two
// consecutive quiet windows gain reward at positive rates within kSteadyTolerance (relative) of
// each other. steady_at is then the first hit of the first of them.
inline constexpr double kSteadyExploreFraction = 0.01, kSteadyTolerance = 0.05;
struct SteadyWindow {
  double t0 = 0.0, r0 = 0.0;  // time and reward accumulator at the current window's start
  long explore0 = 0;          // explore_hits there
  double prev_rate = 0.0;     // the last window's reward rate if it was quiet, else 0
  long steady_at = -1;
};
// At learning hit n (time t, accumulator r, explore_hits so far): updates w, returns w.steady_at.
// The boundary step size c at learning hit `hits` of a lane steady since `steady_at` (-1: not yet):
// c, or c * settle_hits / (settle_hits + hits - steady_at) once steady with settle_hits > 0.
double settled_step_size(const LearnerParams& p, long hits, long steady_at);

long observe_steady(SteadyWindow& w, long n, double t, double r, long explore_hits, long window);

// Do the lane's last `count` (beta, xi) codes, up to hit number `last`, repeat with period p?
bool cycle_repeats(const LearnerBatch& b, int lane, long last, long count, int p);
// The smallest period (<= shape().period, repeating at least twice) of the last `window` codes
// up to hit `last`; 0 when they are not periodic. The limit-cycle check.
int cycle_period(const LearnerBatch& b, int lane, long last, int window);
// hits_to_target's bookkeeping after one more evaluation of the lane at its current hit:
// target_since is the first of the unbroken run of evaluations at >= target_rate that ends
// there (-1: none). Returns it.
long target_run(LearnerBatch& b, int lane, double rate);
// An exchange of one group of lanes standing at it (LearnerParams::lanes): ranked by their reward
// rate since the last exchange (ties: the lower lane first), the worst floor(replace_fraction n)
// (at most n / 2) take a copy of the best (LearnerBatch::assign_lane), the r-th worst from the
// r-th best; then every lane's rate restarts. `lanes` ascending.
void exchange_lanes(LearnerBatch& b, std::span<const int> lanes);

// Learns every lane to the end (learning, then greedy evaluation) and fills batch.results; lanes
// with evaluations pause at each one while train() evaluates copies of them, and lanes of a group
// at each exchange until the whole group stands there. With a control, it
// also saves snapshots, and may stop early (control->stopped).
void train(LearnerBatch& batch, SegmentIntegrator& integrator, TraceSink* trace = nullptr,
           TrainControl* control = nullptr);

}  // namespace hybridlearn
