#pragma once
// `hybridlearn simulate`: replays a controller sequence (one CSV row per segment) and prints the
// state at the end of each segment; or flies a learned policy file (--policy) and prints its
// state at a fixed frame rate (sweep/policy_file.hpp). Used to replay a learned gait and to cross-check the model
// against an independent implementation.
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace hybridlearn::cli {

struct SimulateOptions {
  std::string system = "serpent";
  std::string controls;                 // CSV path, header u1,...,um
  // Or a learned policy (train --policy): its learner's greedy flight, sampled at fps.
  std::string policy;
  int learner = 0;
  long hits = 100;
  double fps = 30;
  const CLI::Option *controls_opt = nullptr, *policy_opt = nullptr;
  std::string integrator = "cvode";
  double rtol = 1e-10, atol = 1e-12;
  std::vector<double> offsets;          // boundary offsets (default: the system's replay world)
  // The replay keys of every system that has one (SystemDescriptor::replay), one flag each:
  // the system keys as text, the lists as numbers. Only flags given reach the replay.
  std::map<std::string, std::string> key_text;
  std::map<std::string, std::vector<double>> lists;
  std::map<std::string, const CLI::Option*> given;
};

void add_simulate_options(CLI::App& sub, SimulateOptions& o);
int run_simulate(const SimulateOptions& o);

// Reads a controls CSV: header u1..um, then rows of m finite numbers. Throws ValidationError
// naming the file, line and column.
std::vector<std::vector<double>> read_controls_csv(const std::string& path, int m);

}  // namespace hybridlearn::cli
