#pragma once
// `hybridlearn search`: the policy search (drivers/policy_search.hpp) for the learners `train` with
// the same flags would run: per trial, the best boundary -> controller table and offsets found
// for that trial's seeded problem, and its rate, the ceiling a learner's pct_ceiling divides by.
#include <string>

#include <CLI/CLI.hpp>

#include "hybridlearn/drivers/policy_search.hpp"
#include "train.hpp"

namespace hybridlearn::cli {

struct SearchCliOptions {
  TrainOptions problem;  // system, learner, integrator and search keys, seed, trials, threads
  std::string out;       // one CSV row per trial
};

void add_search_options(CLI::App& sub, SearchCliOptions& o);
int run_search(const SearchCliOptions& o);

}  // namespace hybridlearn::cli
