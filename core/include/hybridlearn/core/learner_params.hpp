#pragma once
// Hyper-parameters and the selectable readings ("modes") of Algorithm 1. docs/algorithm.md says
// why each reading exists and what it measured.
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hybridlearn/core/schema.hpp"

namespace hybridlearn {

// When is a boundary state "learned" (exploit) rather than explored?
enum class ExplorationRule : std::uint8_t {
  // The paper read literally: sigma^2(s) = max over valid a of the variance of the last
  // sigma_n^2 values of Q(s, a) (sigma_inf^2 while a pair has fewer); exploit when below sigma_th^2.
  per_pair,
  // sigma^2(s) = variance of the last sigma_n^2 values of V(s) = max_a Q(s, a), and every valid pair
  // tried at least sigma_n^2 times; exploit when below sigma_th^2.
  value,
};

// How the boundary that was just hit moves (Section III-B): o_i += step along d_i.
enum class BoundaryStep : std::uint8_t {
  literal,  // step = c * dR / dp            (the paper's formula: a gradient times c)
  local,    // step = c * dR * sign(dp)      (= c |dp| dR/dp: the same direction, scaled by |dp|)
  frozen,   // boundaries never move
};

// The reward that enters update (10) for one segment (one boundary-to-boundary flight).
enum class RewardKind : std::uint8_t {
  segment_mean,      // (1/T) * integral of R over the segment: the mean rate (Brockett default)
  segment_integral,  // integral of R over the segment (the serpent: its forward progress)
  // Semi-Markov "excess" reward: integral of R minus rho * T, with rho the lane's average rate so
  // far (r / t at the segment's start). Maximising it maximises the long-run rate rather than
  // progress per segment (long slow segments no longer look good).
  segment_excess,
};

struct LearnerParams {
  double alpha = 0.75;            // learning rate of (10)
  // Beyond the paper: a pair's n-th update (n = 0, 1, ...) uses alpha / (1 + n / alpha_decay), so
  // Q(s, a) settles to an average of its noisy targets and V(s)'s variance shrinks (the serpent's
  // reward depends on the joints and velocity the boundary was hit with). 0: constant alpha.
  double alpha_decay = 0.0;
  // Beyond the paper: a boundary state that has explored this many times exploits from then on
  // (0: no limit). With hundreds of controllers, a state the gait visits rarely keeps untried
  // pairs (sigma_inf^2) for a long time and explores at every visit; the limit ends that.
  long max_state_explorations = 0;
  // Beyond the paper: the lane keeps the policy (Q and the offsets) it had at the end of its best
  // rate window, and the final greedy evaluation flies that policy instead of the last one, so a
  // gait found and then lost is not lost (docs/algorithm.md, "Keep the best").
  bool keep_best = false;
  // Learning hits per window of the results best_window_rate and low_window_after_steady.
  long rate_window = 2000;
  // Beyond the paper: `lanes` lanes of the one problem learn together (population-based
  // selection, docs/algorithm.md "Learning together"): each explores with its own random stream,
  // and every exchange_every learning hits the worst replace_fraction of them (by reward rate
  // since the last exchange) take a copy of the best. The learner's result is its best lane's.
  int lanes = 1;
  long exchange_every = 2000;
  double replace_fraction = 0.25;
  double gamma = 0.25;            // discount of (10)
  double c = 0.1;                 // boundary step size
  // Beyond the paper: once the lane is steady, the boundary step is c * settle_hits /
  // (settle_hits + hits since steady_at), so the boundaries settle on the gait found instead of
  // drifting off it (docs/algorithm.md, "Settling"). 0: the step stays c.
  long settle_hits = 0;
  double delta_p = 0.02;          // boundary probe size |dp| (the paper leaves it open)
  int sigma_n2 = 3;               // window length sigma_n^2 (an integer count of updates)
  double sigma_th2 = 0.025 * 0.025;  // exploitation threshold sigma_th^2
  double sigma_inf2 = 100.0;      // variance of an under-visited pair sigma_inf^2
  ExplorationRule exploration = ExplorationRule::value;
  BoundaryStep step = BoundaryStep::local;
  RewardKind reward = RewardKind::segment_mean;

  // Convergence: a stable limit cycle = converge_window consecutive exploiting hits whose
  // (beta, xi) sequence is periodic with a period <= max_cycle_period (0: 2 * eta), and at most
  // converge_window / 2 so the cycle repeats at least twice inside the window.
  int converge_window = 200;
  int max_cycle_period = 0;
  long max_hits = 40000;               // learning hits before giving up ("not converged")
  long post_convergence_hits = 10000;  // keep learning after convergence (boundaries creep, Fig. 3)
  long eval_burn_in_hits = 200;        // greedy, frozen evaluation: hits discarded first
  long eval_hits = 2000;               // ... then the hits the long-run rate is measured over
  double corner_eps = 1e-4;            // a face within corner_eps * (box width) of the state is "at" it
  double max_segment_time = 1e6;       // a segment longer than this fails the lane
  // Evaluations (hits_to_target): every evaluate_every learning hits, a copy of the lane evaluates
  // the frozen greedy policy in force (eval_burn_in_hits + eval_hits, as the final evaluation); the
  // learner itself goes on untouched. hits_to_target is the first evaluation from which every
  // later one, and the final evaluation, rates at least target_rate. 0: no evaluations.
  long evaluate_every = 0;
  double target_rate = 0.0;

  // Cycle tuning, beyond the paper (modes oriented and adaptive; docs/algorithm.md "Beyond the
  // paper"). Once the lane has converged to a limit cycle, Q is frozen and the post-convergence
  // hits run a compass search on the cycle's measured long-run rate instead of the per-hit
  // boundary step: one parameter of a boundary or controller on the cycle is moved by +-step,
  // kept when the rate measured over whole cycles rises, and its step shrinks when neither sign helps.
  bool tune_offsets = false;       // the cycle's boundary offsets (kept while D-bar stays inside the box)
  bool learn_orientation = false;  // the cycle's boundary normals (rotated about o_i; needs n_I = 2, f_I = u)
  bool learn_controllers = false;  // the cycle's controller directions (rotated; needs m = n_I = 2, f_I = u)
  // Tuning starts once this many post-convergence hits of ordinary learning (Q updates, the
  // per-hit boundary step) have brought the boundaries out, at the first hit where the last
  // converge_window decisions are exploiting and periodic; it runs to the end of the budget.
  long tune_after_hits = 5000;
  double tune_step = 0.02;         // initial step (offset units for offsets, radians for angles)
  double tune_max_step = 0.16;     // a kept move doubles its step, up to this
  double tune_min_step = 1e-4;     // a parameter whose step shrank below this is left alone
  int tune_settle_cycles = 2;      // cycles flown after a change before measuring
  int tune_measure_cycles = 2;     // cycles the rate is measured over
  // A move is kept only if the cycle is clearly attracting: over the last measured cycle x_I moved
  // at most tune_contraction times as far as over the first (or less than 1e-9 of the box).
  double tune_contraction = 0.5;
};

// True when the lane tunes its cycle after convergence (any tune_* / learn_* flag set).
inline bool tuning_enabled(const LearnerParams& p) {
  return p.tune_offsets || p.learn_orientation || p.learn_controllers;
}

// The modes: named bundles of readings. "value" (default) and "literal" are readings of the
// paper; beyond it, "oriented" (value + tuning of the converged cycle's boundary offsets and
// orientations, sigma_th = 0.05) and "adaptive" (oriented + the cycle's controller directions).
const std::vector<std::string>& learner_modes();
// The mode's readings written over p (throws ValidationError("mode", ...) on an unknown name).
LearnerParams apply_mode(LearnerParams p, std::string_view mode);
std::string_view to_string(ExplorationRule r);
std::string_view to_string(BoundaryStep s);
std::string_view to_string(RewardKind r);
ExplorationRule parse_exploration(std::string_view s);
BoundaryStep parse_boundary_step(std::string_view s);
RewardKind parse_reward(std::string_view s);

// ---- the learner's keys (section "learner"): one entry per LearnerParams member, plus "mode" ----
struct LearnerKey {
  KeySpec spec;
  void (*set)(LearnerParams&, const KeyValue&);  // null for "mode" (a bundle, see resolve_learner_params)
  KeyValue (*get)(const LearnerParams&);
};
const std::vector<LearnerKey>& learner_keys();
const std::vector<KeySpec>& learner_key_specs();  // the specs alone, in the same order

// The one order in which a learner's parameters are formed, for train, sweeps and the robot alike:
// the library's defaults, then the mode's bundle, then the system's learner defaults (e.g. the
// serpent's reward and budget, the scooter's unit scaling), then the keys given explicitly; then
// validation. `explicit_keys` are (learner key, value) pairs, already type- and range-checked or
// not (they are checked here); errors name the key ("alpha: must be in (0, 1], got 0").
using LearnerDefaults = LearnerParams (*)(LearnerParams);
LearnerParams resolve_learner_params(std::string_view mode, LearnerDefaults system_defaults,
                                     const std::vector<std::pair<std::string, KeyValue>>& explicit_keys);

class HybridSystem;
// What needs both the system and the parameters: learn_orientation / learn_controllers need a
// planar x_I with f_I = u. Throws ValidationError naming the key.
void check_params_fit(const HybridSystem& system, const LearnerParams& p);

// Throws ValidationError naming the parameter (e.g. "alpha: must be in (0, 1], got nan"): every
// key's range from learner_keys(), then the rules that tie keys together.
void validate_params(const LearnerParams& p);

}  // namespace hybridlearn
