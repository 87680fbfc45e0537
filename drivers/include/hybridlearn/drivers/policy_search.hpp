#pragma once
// A ceiling for a learner's policy class: a direct search over what the learner can end with, a
// boundary -> controller table and the boundary offsets, for the same problem (the same seeded
// controllers). The cross-entropy method: each generation samples `population` candidates from
// a categorical distribution per boundary state and a normal one per offset, evaluates all of
// them as lanes of batches across TBB tasks, and moves the distributions towards the elite.
// A candidate's fitness is the learner's own measure, the frozen greedy evaluation
// (eval_burn_in_hits, then eval_hits) from the initial state. The best few candidates are then
// measured again over final_eval_hits, which removes most of the luck of a short window; the best
// of those is the ceiling. docs/algorithm.md, "Ceiling".
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "hybridlearn/core/learner_params.hpp"
#include "hybridlearn/core/problem.hpp"
#include "hybridlearn/core/schema.hpp"
#include "hybridlearn/drivers/trainer.hpp"

namespace hybridlearn {

struct SearchOptions {
  bool ceiling = false;          // sweeps: search each learner's ceiling too (results' ceiling, pct_ceiling)
  int population = 256;
  int generations = 25;
  double elite_fraction = 0.1;
  double smoothing = 0.7;        // weight of the elite in each new distribution
  bool search_offsets = true;    // false: the problem's initial offsets throughout
  long final_eval_hits = 20000;  // the finalists' measurement
  int finalists = 8;             // best candidates over all generations, measured again
  int threads = 0;               // 0: all hardware threads
  int chunk_lanes = 64;          // candidates per batch
};

struct PolicyCandidate {
  std::vector<int> table;        // (eta + 1) the controller chosen at boundary state s (0: the start)
  std::vector<double> offsets;   // (eta)
  // At a corner, where the corner rule removes table[s], the allowed controller with the largest
  // preference (rows s * k + a) is flown: the sampling distribution it was drawn from.
  std::shared_ptr<const std::vector<double>> preference;
  double fitness = -std::numeric_limits<double>::infinity();  // greedy rate over eval_hits (-inf: failed)
};

struct SearchResult {
  PolicyCandidate best;                 // the best finalist
  double ceiling = 0.0;                 // its rate over final_eval_hits
  std::vector<double> generation_best;  // the best fitness of each generation
  long evaluations = 0;                 // candidate evaluations, finalists included
  long hits = 0;                        // boundary hits simulated for them
};

// Throws ValidationError naming the option (population, generations, ...) for a bad one.
void check_search_options(const SearchOptions& options);

// The search's keys, once: a sweep's [search] table, `hybridlearn search`'s flags and the docs'
// key table; each is the SearchOptions member of its name (`ceiling`: sweeps only).
const std::vector<KeySpec>& search_key_specs();
// Defaults with the given keys applied, each checked (ValidationError names the key).
SearchOptions search_options_of(const std::vector<std::pair<std::string, KeyValue>>& keys);
// Every key's value in `o` (the options a sweep's configuration hash covers).
std::vector<std::pair<std::string, KeyValue>> search_key_values(const SearchOptions& o);

SearchResult search_policy(const LearningProblem& problem, const LearnerParams& params,
                           const IntegratorFactory& make_integrator, const SearchOptions& options, std::uint64_t seed);

// The frozen greedy rate of each candidate from the problem's initial state (burn-in, then
// params.eval_hits; -inf where the lane fails). `hits` (optional) adds the hits simulated.
std::vector<double> evaluate_policies(const LearningProblem& problem, const LearnerParams& params,
                                      const IntegratorFactory& make_integrator,
                                      const std::vector<PolicyCandidate>& candidates, const SearchOptions& options,
                                      long* hits = nullptr);

}  // namespace hybridlearn
