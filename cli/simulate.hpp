#pragma once
// `hybridlearn simulate`: replays a controller sequence (one CSV row per segment) and prints the
// state at the end of each segment. Used to replay a learned gait and to cross-check the model
// against an independent implementation.
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace hybridlearn::cli {

struct SimulateOptions {
  std::string system = "serpent";
  int links = 15;
  std::string drag = "componentwise";
  std::string controls;                 // CSV path, header u1,...,um
  std::string integrator = "cvode";
  double rtol = 1e-10, atol = 1e-12;
  std::vector<double> offsets;          // boundary offsets (default: at the bounds)
  std::vector<double> length, mass, coeff;  // serpent per-link parameters (one value = all links)
};

void add_simulate_options(CLI::App& sub, SimulateOptions& o);
int run_simulate(const SimulateOptions& o);

// Reads a controls CSV: header u1..um, then rows of m finite numbers. Throws ValidationError
// naming the file, line and column.
std::vector<std::vector<double>> read_controls_csv(const std::string& path, int m);

}  // namespace hybridlearn::cli
