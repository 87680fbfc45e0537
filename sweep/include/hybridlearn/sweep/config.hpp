#pragma once
// A sweep: a TOML file naming a system, the learner's mode and hyper-parameters, the integrator,
// grids over any of them and a number of trials, expanded into a flat, indexed list of learners.
//
//   name = "table1"          seed = 1          trials = 100
//   [system]      name = "brockett"   boundaries = 4   controllers = 32
//   [learner]     mode = "value"      alpha = 0.75 ...
//   [integrator]  name = "analytic"   (rtol, atol)
//   [search]      ceiling = true      population = 1024 ...   (each learner's ceiling, too)
//   [output]      traces = [0, 1]     wall_time = true
//   [grid]        "learner.mode" = ["value", "literal"]
//                 shape = [{"system.boundaries" = 4, "system.controllers" = 32},
//                          {"system.boundaries" = 8, "system.controllers" = 64}]
//
// The grid is the Cartesian product of its axes in file order (the first axis varies slowest); an
// axis is either a key path with a list of values, or a label with a list of inline tables of
// key paths (values that change together). Learner index = point * trials + trial. Every key is
// checked: unknown keys, wrong types and out-of-range values throw ConfigError naming
// "FILE:LINE: key". docs/sweeps.md documents every key.
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/hybrid_system.hpp"
#include "hybridlearn/core/learner_params.hpp"
#include "hybridlearn/core/problem.hpp"
#include "hybridlearn/core/schema.hpp"
#include "hybridlearn/drivers/policy_search.hpp"
#include "hybridlearn/integrators/factory.hpp"
#include "hybridlearn/systems/registry.hpp"

namespace hybridlearn {

// culprit() is "FILE:LINE: key" (or "FILE: key" for a key that was not written in the file).
class ConfigError : public ValidationError {
 public:
  using ValidationError::ValidationError;
};

using ConfigValue = KeyValue;

struct Setting {
  ConfigValue value;
  int line = 0;  // where it was written (a grid entry's line for grid values); 0: not in the file
};
// "section.key" -> setting, for the sections system, learner, integrator and search.
using Settings = std::map<std::string, Setting>;

// One grid point, resolved: everything needed to build its learners.
struct SweepPoint {
  Settings settings;                         // base keys with the point's grid values applied
  // Every key that decides the point's results, given or default (the system's keys with a fixed
  // default, every learner and search key, the integrator's): what the configuration hash covers,
  // so a sweep resumed by a build whose defaults differ is refused, not silently mixed.
  Settings resolved;
  std::vector<std::string> coords;           // values of SweepConfig::coord_names at this point
  std::shared_ptr<const HybridSystem> system;
  std::function<LearningProblem(std::uint64_t seed)> make_problem;  // thread-safe
  LearnerParams params;
  std::string mode;  // the learner mode they were made with (given, or the system's default_mode)
  IntegratorSpec integrator;
  SearchOptions search;        // the [search] keys (search.ceiling: each learner's ceiling too; threads: the run's)
  std::string shape_key;  // learners of points with equal keys may share a batch
  std::string summary;    // the system's shape in words ("eta=4 k=32")
  RateDisplay rate_display;  // how train prints a rate (SystemBuild::rate_display)
  std::string not_learnable_key, not_learnable_why;  // SystemBuild's, the key as a path ("system.library")
};


enum class SeedScheme : std::uint8_t {
  per_trial,    // seed = derive_seed(seed, trial): every grid point sees the same trials (paired
                // comparisons); train's too, so trial t has one seed whatever the trial count
  per_learner,  // seed = derive_seed(seed, learner index): independent trials everywhere
};

struct SweepConfig {
  std::string file;        // the path it was read from (for messages)
  std::string name;
  std::uint64_t seed = 1;
  int trials = 1;
  SeedScheme seeds = SeedScheme::per_trial;
  // When set, trial t's seed is trial_seeds[t] exactly, and trials is its size: any row of a
  // results.csv runs again alone from the seed in that row (train --trial-seed, trial_seeds = [...]).
  std::vector<std::uint64_t> trial_seeds;
  int batch = 8;           // learners per structure-of-arrays batch
  std::vector<int> traces;  // learner indices whose per-hit trace is written
  bool wall_time = true;    // write the wall_s column (off: results.csv is bit-identical run to run)
  bool policies = false;    // write each finished learner's policy to policies/learner-<i>.json
  // Seconds between in-flight snapshots of running batches (sweep/snapshots.hpp); 0: only on
  // SIGTERM / SIGINT. Not part of the config hash: it changes no result.
  double snapshot_interval_s = 60.0;
  std::vector<std::string> coord_names;  // one results column per grid key path
  std::vector<SweepPoint> points;
  std::string canonical_json;  // the resolved configuration (everything that affects results)
  std::string config_hash;     // 16 hex digits of a 64-bit FNV-1a hash of canonical_json

  int learner_count() const { return static_cast<int>(points.size()) * trials; }
  int point_of(int learner) const { return learner / trials; }
  int trial_of(int learner) const { return learner % trials; }
  std::uint64_t seed_of(int learner) const;
};

// Largest sizes a sweep (and train, a one-point sweep) may ask for: a typo such as controllers =
// 3200000 is an error, not an out-of-memory kill. (The library itself has no such limits.)
struct SweepLimits {
  int max_boundaries = 1024;
  int max_controllers = 65536;
  int max_links = 256;
  int max_points = 10000;
};

// The sweep's root keys (name, seed, trials, seeds, batch) and [output] keys (traces, wall_time).
const std::vector<KeySpec>& sweep_root_keys();
const std::vector<KeySpec>& sweep_output_keys();
// Every key of the schema as Markdown tables, one per section and per system: what
// `hybridlearn help keys` prints and docs/sweeps.md holds.
std::string keys_markdown();

// Resolves one point's settings ("section.key" -> value): the system through the registry, the
// learner's parameters in the one order (mode, system defaults, explicit keys), the integrator;
// then builds the problem of `probe_seed` once, so that a bad set-up fails here. Errors name the
// key path ("learner.alpha: must be in (0, 1], got 0"); `systems` shares equal systems.
SweepPoint resolve_point(Settings settings, std::uint64_t probe_seed, SystemCache& systems, const SweepLimits& limits = {});

// A sweep of one point and `trials` learners (`hybridlearn train` runs one): the same
// SweepConfig that a TOML file without a grid gives.
SweepConfig single_point_sweep(Settings settings, std::uint64_t seed, int trials, SeedScheme seeds, int batch,
                               const SweepLimits& limits = {});

// Sets trial_seeds (and trials to their number) and refreshes the hash; throws
// ValidationError(culprit, ...) for an empty list or with seeds = per-learner.
void set_trial_seeds(SweepConfig& c, std::vector<std::uint64_t> seeds, const std::string& culprit);

// Fills canonical_json and config_hash from the resolved points (every sweep, parsed or built).
void finish_sweep_config(SweepConfig& c);

// Throws ValidationError(point.not_learnable_key, why) for the first point whose system learners
// cannot run on: what train, sweeps and run_learners call before any learner starts (a search does not).
void check_learnable(const SweepConfig& c);

// Parses and fully validates (every point's problem is built once for its first trial).
SweepConfig parse_sweep_config(const std::string& path, const SweepLimits& limits = {});
// The same from text; `file` names it in messages.
SweepConfig parse_sweep_config_text(const std::string& text, const std::string& file, const SweepLimits& limits = {});

std::string fnv1a_hex(const std::string& bytes);

}  // namespace hybridlearn
