#pragma once
// `hybridlearn train`: a one-point sweep (sweep/config.hpp single_point_sweep) run on the same
// code as `hybridlearn sweep`, with a summary for a person instead of a results directory. Its
// system, learner and integrator flags come from the parameter schema.
#include <cstdint>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "hybridlearn/sweep/config.hpp"
#include "schema_flags.hpp"

namespace hybridlearn::cli {

struct TrainOptions {
  std::string seed = "1", trials = "1", batch = "8";  // checked against the sweep's root keys
  std::vector<std::string> trial_seeds;  // --trial-seed: each learner's seed exactly
  int threads = 0;
  std::string trace;    // learner 0's per-hit trace
  std::string results;  // results.csv rows of every learner (the sweep's format)
  std::string evaluations;  // every learner's evaluation rates (learner.evaluate_every)
  std::string policy;   // every learner's final policy (sweep/policy_file.hpp)
  bool list_trials = false;
  SchemaFlags flags;
};

// The flags that describe learners (system, learner and integrator keys, seed, trials, threads,
// batch): train's, and the policy search's.
void add_problem_options(CLI::App& sub, TrainOptions& o);
// The one-point sweep they describe (errors name flags).
SweepConfig train_config(const TrainOptions& o);
void add_train_options(CLI::App& sub, TrainOptions& o);
int run_train(const TrainOptions& o);

}  // namespace hybridlearn::cli
