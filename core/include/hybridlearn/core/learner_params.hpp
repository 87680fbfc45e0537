#pragma once
// Hyper-parameters and the selectable readings ("modes") of Algorithm 1. docs/algorithm.md says
// why each reading exists and what it measured.
#include <cstdint>
#include <string>
#include <string_view>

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
  double gamma = 0.25;            // discount of (10)
  double c = 0.1;                 // boundary step size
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
};

// A named bundle of readings: "value" (default) and "literal".
struct LearnerMode {
  std::string name;
  ExplorationRule exploration;
  BoundaryStep step;
};
LearnerParams apply_mode(LearnerParams p, std::string_view mode);  // throws ValidationError on an unknown name
std::string_view to_string(ExplorationRule r);
std::string_view to_string(BoundaryStep s);
std::string_view to_string(RewardKind r);
ExplorationRule parse_exploration(std::string_view s);
BoundaryStep parse_boundary_step(std::string_view s);
RewardKind parse_reward(std::string_view s);

// Throws ValidationError naming the parameter (e.g. "alpha: must be in (0, 1], got nan").
void validate_params(const LearnerParams& p);

}  // namespace hybridlearn
