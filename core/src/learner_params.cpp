#include "hybridlearn/core/learner_params.hpp"

#include <cmath>
#include <string>

#include "hybridlearn/core/error.hpp"

namespace hybridlearn {

LearnerParams apply_mode(LearnerParams p, std::string_view mode) {
  if (mode == "value") {
    p.exploration = ExplorationRule::value;
    p.step = BoundaryStep::local;
  } else if (mode == "literal") {
    p.exploration = ExplorationRule::per_pair;
    p.step = BoundaryStep::literal;
  } else if (mode == "oriented" || mode == "adaptive") {
    p.exploration = ExplorationRule::value;
    p.step = BoundaryStep::local;
    p.tune_offsets = true;
    p.learn_orientation = true;
    p.learn_controllers = mode == "adaptive";
    // The tuning repairs the cycle afterwards, so the discrete phase may stop sooner: sigma_th =
    // 0.05 (kept if the caller already chose another threshold).
    if (p.sigma_th2 == LearnerParams{}.sigma_th2) p.sigma_th2 = 0.05 * 0.05;
  } else {
    throw ValidationError("mode", "unknown mode '" + std::string(mode) +
                                      "' (expected value, literal, oriented or adaptive)");
  }
  return p;
}

std::string_view to_string(ExplorationRule r) { return r == ExplorationRule::value ? "value" : "per-pair"; }
std::string_view to_string(BoundaryStep s) {
  switch (s) {
    case BoundaryStep::literal: return "literal";
    case BoundaryStep::local: return "local";
    case BoundaryStep::frozen: return "frozen";
  }
  return "?";
}
std::string_view to_string(RewardKind r) {
  return r == RewardKind::segment_mean ? "mean" : r == RewardKind::segment_integral ? "integral" : "excess";
}

ExplorationRule parse_exploration(std::string_view s) {
  if (s == "value") return ExplorationRule::value;
  if (s == "per-pair") return ExplorationRule::per_pair;
  throw ValidationError("exploration", "unknown rule '" + std::string(s) + "' (expected value or per-pair)");
}
BoundaryStep parse_boundary_step(std::string_view s) {
  if (s == "literal") return BoundaryStep::literal;
  if (s == "local") return BoundaryStep::local;
  if (s == "frozen") return BoundaryStep::frozen;
  throw ValidationError("boundary-step", "unknown step '" + std::string(s) + "' (expected local, literal or frozen)");
}
RewardKind parse_reward(std::string_view s) {
  if (s == "mean") return RewardKind::segment_mean;
  if (s == "integral") return RewardKind::segment_integral;
  if (s == "excess") return RewardKind::segment_excess;
  throw ValidationError("reward", "unknown reward '" + std::string(s) + "' (expected mean, integral or excess)");
}

namespace {
void check(bool ok, const char* name, const std::string& rule, double v) {
  if (!ok) throw ValidationError(name, rule + ", got " + std::to_string(v));
}
}  // namespace

void validate_params(const LearnerParams& p) {
  check(std::isfinite(p.alpha) && p.alpha > 0 && p.alpha <= 1, "alpha", "must be in (0, 1]", p.alpha);
  check(std::isfinite(p.alpha_decay) && p.alpha_decay >= 0, "alpha_decay", "must be finite and >= 0 (0: constant alpha)",
        p.alpha_decay);
  check(std::isfinite(p.gamma) && p.gamma >= 0 && p.gamma < 1, "gamma", "must be in [0, 1)", p.gamma);
  check(std::isfinite(p.c) && p.c >= 0, "c", "must be finite and >= 0", p.c);
  check(std::isfinite(p.delta_p) && p.delta_p > 0, "delta_p", "must be finite and > 0", p.delta_p);
  check(p.sigma_n2 >= 2 && p.sigma_n2 <= 64, "sigma_n2", "must be an integer window of 2..64 updates", p.sigma_n2);
  check(std::isfinite(p.sigma_th2) && p.sigma_th2 > 0, "sigma_th2", "must be finite and > 0", p.sigma_th2);
  check(std::isfinite(p.sigma_inf2) && p.sigma_inf2 > p.sigma_th2, "sigma_inf2",
        "must be finite and larger than sigma_th2", p.sigma_inf2);
  check(p.converge_window >= 2, "converge_window", "must be >= 2", p.converge_window);
  check(p.max_cycle_period >= 0 && p.max_cycle_period < p.converge_window, "max_cycle_period",
        "must be in [0, converge_window)", p.max_cycle_period);
  check(p.max_hits >= 1, "max_hits", "must be >= 1", static_cast<double>(p.max_hits));
  check(p.post_convergence_hits >= 0, "post_convergence_hits", "must be >= 0",
        static_cast<double>(p.post_convergence_hits));
  check(p.eval_burn_in_hits >= 0, "eval_burn_in_hits", "must be >= 0", static_cast<double>(p.eval_burn_in_hits));
  check(p.eval_hits >= 1, "eval_hits", "must be >= 1", static_cast<double>(p.eval_hits));
  check(std::isfinite(p.corner_eps) && p.corner_eps >= 0 && p.corner_eps < 0.5, "corner_eps",
        "must be in [0, 0.5)", p.corner_eps);
  check(std::isfinite(p.max_segment_time) && p.max_segment_time > 0, "max_segment_time", "must be finite and > 0",
        p.max_segment_time);
  check(std::isfinite(p.tune_contraction) && p.tune_contraction > 0 && p.tune_contraction <= 1, "tune_contraction",
        "must be in (0, 1]", p.tune_contraction);
  check(p.tune_measure_cycles >= 2 || p.tune_contraction == 1.0, "tune_measure_cycles",
        "must be >= 2 to check contraction (or tune_contraction = 1)", p.tune_measure_cycles);
  check(p.tune_after_hits >= 0, "tune_after_hits", "must be >= 0", static_cast<double>(p.tune_after_hits));
  check(std::isfinite(p.tune_step) && p.tune_step > 0, "tune_step", "must be finite and > 0", p.tune_step);
  check(std::isfinite(p.tune_max_step) && p.tune_max_step >= p.tune_step, "tune_max_step",
        "must be finite and >= tune_step", p.tune_max_step);
  check(std::isfinite(p.tune_min_step) && p.tune_min_step > 0 && p.tune_min_step <= p.tune_step, "tune_min_step",
        "must be in (0, tune_step]", p.tune_min_step);
  check(p.tune_settle_cycles >= 1 && p.tune_settle_cycles <= 8, "tune_settle_cycles", "must be in 1..8",
        p.tune_settle_cycles);
  check(p.tune_measure_cycles >= 1 && p.tune_measure_cycles <= 8, "tune_measure_cycles", "must be in 1..8",
        p.tune_measure_cycles);
}

}  // namespace hybridlearn
