#include "hybridlearn/core/learner_params.hpp"

#include <climits>
#include <cmath>
#include <limits>
#include <string>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/hybrid_system.hpp"

namespace hybridlearn {

namespace {

// oriented and adaptive: value, then the cycle tuning (adaptive also tunes controller directions).
void apply_tuning_mode(LearnerParams& p, bool controllers) {
  p.exploration = ExplorationRule::value;
  p.step = BoundaryStep::local;
  p.tune_offsets = true;
  p.learn_orientation = true;
  p.learn_controllers = controllers;
  // The tuning repairs the cycle afterwards, so the discrete phase may stop sooner. An explicit
  // sigma_th2 is applied after the mode (resolve_learner_params), so it still wins.
  p.sigma_th2 = 0.05 * 0.05;
}

// The modes, each once: its name and the bundle of readings it applies (learner_params.hpp).
struct Mode {
  const char* name;
  void (*apply)(LearnerParams&);
};

const std::vector<Mode>& modes() {
  static const std::vector<Mode> list = {
      {"value",
       [](LearnerParams& p) {
         p.exploration = ExplorationRule::value;
         p.step = BoundaryStep::local;
       }},
      {"literal",
       [](LearnerParams& p) {
         p.exploration = ExplorationRule::per_pair;
         p.step = BoundaryStep::literal;
       }},
      {"oriented", [](LearnerParams& p) { apply_tuning_mode(p, false); }},
      {"adaptive", [](LearnerParams& p) { apply_tuning_mode(p, true); }},
      // value, made to stop exploring on systems with hundreds of controllers and noisy segment
      // rewards (the serpent; docs/algorithm.md, "Mode steady"): Q averages its targets, a pair
      // counts as tried after 2 updates, and a state explores at most 300 times.
      {"steady",
       [](LearnerParams& p) {
         p.exploration = ExplorationRule::value;
         p.step = BoundaryStep::local;
         p.alpha_decay = 0.3;
         p.sigma_n2 = 2;
         p.sigma_th2 = 0.1 * 0.1;
         p.max_state_explorations = 300;
         p.keep_best = true;
         p.settle_hits = 5000;
       }},
  };
  return list;
}

}  // namespace

const std::vector<std::string>& learner_modes() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const Mode& m : modes()) n.emplace_back(m.name);
    return n;
  }();
  return names;
}

LearnerParams apply_mode(LearnerParams p, std::string_view mode) {
  std::string names;
  for (const Mode& m : modes()) {
    if (mode == m.name) {
      m.apply(p);
      return p;
    }
    names += (names.empty() ? "" : ", ") + std::string(m.name);
  }
  throw ValidationError("mode", "unknown mode '" + std::string(mode) + "' (expected one of " + names + ")");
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
  throw ValidationError("boundary_step", "unknown step '" + std::string(s) + "' (expected local, literal or frozen)");
}
RewardKind parse_reward(std::string_view s) {
  if (s == "mean") return RewardKind::segment_mean;
  if (s == "integral") return RewardKind::segment_integral;
  if (s == "excess") return RewardKind::segment_excess;
  throw ValidationError("reward", "unknown reward '" + std::string(s) + "' (expected mean, integral or excess)");
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Accessors for one member, as plain function pointers (no captures: the member is a template
// argument), so the table below is one line per key.
template <auto M>
LearnerKey real_key(KeySpec s) {
  s.type = KeyType::real;
  return {std::move(s), [](LearnerParams& p, const KeyValue& v) { p.*M = as_real(v); },
          [](const LearnerParams& p) { return KeyValue{p.*M}; }};
}
template <auto M>
LearnerKey integer_key(KeySpec s) {
  using T = std::remove_reference_t<decltype(std::declval<LearnerParams&>().*M)>;
  s.type = KeyType::integer;
  s.hi = std::min(s.hi, static_cast<double>(std::numeric_limits<T>::max()));
  return {std::move(s), [](LearnerParams& p, const KeyValue& v) { p.*M = static_cast<T>(as_integer(v)); },
          [](const LearnerParams& p) { return KeyValue{static_cast<std::int64_t>(p.*M)}; }};
}
template <auto M>
LearnerKey bool_key(KeySpec s) {
  s.type = KeyType::boolean;
  return {std::move(s), [](LearnerParams& p, const KeyValue& v) { p.*M = as_bool(v); },
          [](const LearnerParams& p) { return KeyValue{p.*M}; }};
}
template <auto M, auto Parse>
LearnerKey choice_key(KeySpec s) {
  s.type = KeyType::choice;
  return {std::move(s), [](LearnerParams& p, const KeyValue& v) { p.*M = Parse(as_choice(v)); },
          [](const LearnerParams& p) { return KeyValue{std::string(to_string(p.*M))}; }};
}

// Ranges: {lo, hi, lo_open, hi_open}.
KeySpec spec(const char* name, double lo, double hi, bool lo_open, bool hi_open, const char* def, const char* doc,
             std::vector<std::string> aliases = {}) {
  KeySpec k;
  k.name = name;
  k.lo = lo, k.hi = hi, k.lo_open = lo_open, k.hi_open = hi_open;
  k.default_text = def;
  k.doc = doc;
  k.aliases = std::move(aliases);
  return k;
}
KeySpec choice(const char* name, std::vector<std::string> choices, const char* def, const char* doc) {
  KeySpec k = spec(name, -kInf, kInf, false, false, def, doc);
  k.choices = std::move(choices);
  return k;
}
KeySpec flag(const char* name, const char* def, const char* doc) { return spec(name, -kInf, kInf, false, false, def, doc); }

std::vector<LearnerKey> make_learner_keys() {
  using P = LearnerParams;
  LearnerKey mode{choice("mode", learner_modes(), "value (serpent: steady)",
                         "bundle of readings: value, literal; beyond the paper oriented, adaptive, steady (docs/algorithm.md)"),
                  nullptr, nullptr};
  mode.spec.type = KeyType::choice;
  return {
      mode,
      choice_key<&P::exploration, parse_exploration>(choice("exploration", {"value", "per-pair"}, "the mode's",
                                                            "exploration rule: variance of V(s), or per pair")),
      choice_key<&P::step, parse_boundary_step>(choice("boundary_step", {"local", "literal", "frozen"}, "the mode's",
                                                       "boundary step: c dR sign(dp), c dR/dp, or none")),
      choice_key<&P::reward, parse_reward>(choice("reward", {"mean", "integral", "excess"}, "mean (serpent: integral)",
                                                  "segment reward of (10): mean rate, integral, integral - rate x T")),
      real_key<&P::alpha>(spec("alpha", 0, 1, true, false, "0.75", "learning rate alpha of (10)")),
      real_key<&P::alpha_decay>(spec("alpha_decay", 0, kInf, false, false, "0",
                                     "pair visits tau: the n-th update uses alpha / (1 + n / tau); 0: constant alpha")),
      integer_key<&P::max_state_explorations>(spec("max_state_explorations", 0, kInf, false, false, "0",
                                                   "a boundary state that explored this often exploits from then on; 0: no limit")),
      bool_key<&P::keep_best>(flag("keep_best", "false (steady: true)",
                                   "the final evaluation flies the policy of the best rate window, not the last one")),
      real_key<&P::gamma>(spec("gamma", 0, 1, false, true, "0.25", "discount gamma of (10)")),
      real_key<&P::c>(spec("c", 0, kInf, false, false, "0.1 (scooter: 10)", "boundary step size c")),
      integer_key<&P::settle_hits>(spec("settle_hits", 0, kInf, false, false, "0 (steady: 5000)",
                                        "once steady, the boundary step is c tau / (tau + hits since steady); 0: always c")),
      real_key<&P::delta_p>(spec("delta_p", 0, kInf, true, false, "0.02", "boundary probe size, the magnitude of dp")),
      integer_key<&P::sigma_n2>(spec("sigma_n2", 2, 64, false, false, "3", "variance window sigma_n^2 (updates)")),
      real_key<&P::sigma_th2>(spec("sigma_th2", 0, kInf, true, false, "6.25e-4 (oriented, adaptive: 2.5e-3; scooter: x 1e-4)",
                                   "exploitation threshold sigma_th^2")),
      real_key<&P::sigma_inf2>(spec("sigma_inf2", 0, kInf, true, false, "100 (scooter: 0.01)",
                                    "variance of an under-visited pair sigma_inf^2; must exceed sigma_th2")),
      integer_key<&P::converge_window>(spec("converge_window", 2, kInf, false, false, "200",
                                            "consecutive exploiting, periodic hits that make a limit cycle")),
      integer_key<&P::max_cycle_period>(spec("max_cycle_period", 0, kInf, false, false, "0",
                                             "longest cycle period looked for (0: 2 eta); below converge_window")),
      integer_key<&P::max_hits>(spec("max_hits", 1, kInf, false, false, "40000 (serpent: 200000)",
                                     "learning hits before giving up (not converged)")),
      integer_key<&P::post_convergence_hits>(spec("post_convergence_hits", 0, kInf, false, false, "10000",
                                                  "learning hits after convergence", {"post-hits"})),
      integer_key<&P::eval_burn_in_hits>(spec("eval_burn_in_hits", 0, kInf, false, false, "200",
                                              "greedy evaluation: hits discarded first", {"burn-in"})),
      integer_key<&P::eval_hits>(spec("eval_hits", 1, kInf, false, false, "2000", "greedy evaluation: hits measured")),
      integer_key<&P::rate_window>(spec("rate_window", 1, kInf, false, false, "2000",
                                        "learning hits per window of best_window_rate and low_window_after_steady")),
      integer_key<&P::lanes>(spec("lanes", 1, 4096, false, false, "1",
                                  "lanes of the one problem learning together (population-based selection); 1: alone")),
      integer_key<&P::exchange_every>(spec("exchange_every", 1, kInf, false, false, "2000",
                                           "with lanes > 1: learning hits between exchanges")),
      real_key<&P::replace_fraction>(spec("replace_fraction", 0, 0.5, true, false, "0.25",
                                          "with lanes > 1: the share of lanes that take a copy of the best at an exchange")),
      real_key<&P::corner_eps>(spec("corner_eps", 0, 0.5, false, true, "1e-4 (serpent: 0.1)",
                                    "corner rule distance, as a fraction of the box width")),
      real_key<&P::max_segment_time>(spec("max_segment_time", 0, kInf, true, false, "1e6",
                                          "a segment longer than this fails the lane", {"max-segment"})),
      integer_key<&P::evaluate_every>(spec("evaluate_every", 0, kInf, false, false, "0",
                                            "evaluate the frozen greedy policy every this many hits (hits_to_target); 0: never")),
      real_key<&P::target_rate>(spec("target_rate", -kInf, kInf, false, false, "0",
                                     "hits_to_target: the greedy rate every later evaluation must reach")),
      bool_key<&P::tune_offsets>(flag("tune_offsets", "false (oriented, adaptive: true)", "tune the cycle's boundary offsets")),
      bool_key<&P::learn_orientation>(flag("learn_orientation", "false (oriented, adaptive: true)",
                                           "tune the cycle's boundary normals (n_I = 2, f_I = u)")),
      bool_key<&P::learn_controllers>(flag("learn_controllers", "false (adaptive: true)",
                                           "tune the cycle's controller directions (n_I = m = 2, f_I = u)")),
      integer_key<&P::tune_after_hits>(spec("tune_after_hits", 0, kInf, false, false, "5000",
                                            "post-convergence hits of ordinary learning before tuning starts")),
      real_key<&P::tune_step>(spec("tune_step", 0, kInf, true, false, "0.02", "initial compass step")),
      real_key<&P::tune_max_step>(spec("tune_max_step", 0, kInf, true, false, "0.16", "largest step; >= tune_step")),
      real_key<&P::tune_min_step>(spec("tune_min_step", 0, kInf, true, false, "1e-4",
                                       "a parameter whose step shrank below this is left alone; <= tune_step")),
      integer_key<&P::tune_settle_cycles>(spec("tune_settle_cycles", 1, 8, false, false, "2",
                                               "cycles flown after a change before measuring")),
      integer_key<&P::tune_measure_cycles>(spec("tune_measure_cycles", 1, 8, false, false, "2",
                                                "cycles the rate is measured over; >= 2 unless tune_contraction = 1")),
      real_key<&P::tune_contraction>(spec("tune_contraction", 0, 1, true, false, "0.5",
                                          "a kept move needs the last measured cycle to move x_I at most this x the first")),
  };
}

void check(bool ok, const char* name, const std::string& rule, double v) {
  if (!ok) throw ValidationError(name, rule + ", got " + std::to_string(v));
}

}  // namespace

const std::vector<LearnerKey>& learner_keys() {
  static const std::vector<LearnerKey> keys = make_learner_keys();
  return keys;
}

const std::vector<KeySpec>& learner_key_specs() {
  static const std::vector<KeySpec> specs = [] {
    std::vector<KeySpec> v;
    for (const auto& k : learner_keys()) v.push_back(k.spec);
    return v;
  }();
  return specs;
}

LearnerParams resolve_learner_params(std::string_view mode, LearnerDefaults system_defaults,
                                     const std::vector<std::pair<std::string, KeyValue>>& explicit_keys) {
  LearnerParams p = apply_mode(LearnerParams{}, mode);
  if (system_defaults) p = system_defaults(p);
  for (const auto& [name, value] : explicit_keys) {
    const LearnerKey* key = nullptr;
    for (const auto& k : learner_keys())
      if (k.spec.name == name) key = &k;
    if (!key || !key->set) throw ValidationError(name, "not a learner key (expected one of " + key_names(learner_key_specs()) + ")");
    check_value(key->spec, value);
    key->set(p, value);
  }
  validate_params(p);
  return p;
}

void check_params_fit(const HybridSystem& system, const LearnerParams& p) {
  if ((p.learn_orientation || p.learn_controllers) &&
      !(system.internal_rate_is_input() && system.n_internal() == 2 && system.n_input() == 2))
    throw ValidationError(p.learn_orientation ? "learn_orientation" : "learn_controllers",
                          "needs a planar x_I with f_I = u (n_I = m = 2), as Brockett's system; system '" +
                              std::string(system.name()) + "' is not");
}

void validate_params(const LearnerParams& p) {
  for (const auto& k : learner_keys())
    if (k.get) check_value(k.spec, k.get(p));
  check(p.sigma_inf2 > p.sigma_th2, "sigma_inf2", "must be larger than sigma_th2", p.sigma_inf2);
  check(p.max_cycle_period < p.converge_window, "max_cycle_period", "must be in [0, converge_window)", p.max_cycle_period);
  check(p.tune_max_step >= p.tune_step, "tune_max_step", "must be >= tune_step", p.tune_max_step);
  check(p.tune_min_step <= p.tune_step, "tune_min_step", "must be in (0, tune_step]", p.tune_min_step);
  check(p.tune_measure_cycles >= 2 || p.tune_contraction == 1.0, "tune_measure_cycles",
        "must be >= 2 to check contraction (or tune_contraction = 1)", p.tune_measure_cycles);
}

}  // namespace hybridlearn
