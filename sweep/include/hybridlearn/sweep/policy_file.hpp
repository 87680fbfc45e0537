#pragma once
// Learned policies as files, and their flight at a fixed frame rate.
//
// A policy file (JSON, format "hybridlearn-policy", version 1) holds one entry per learner: its
// index, seed, system, greedy rate, every resolved key that built it ("settings", typed values)
// and its Policy (core/policy.hpp): centre, normals, offsets, controllers, q, and greedy, the
// greedy map as 1-based controller numbers (entry 0 the start, entry i boundary i). Written by
// `train --policy FILE` and a sweep's [output] policies; read by `simulate --policy FILE`.
//
// A flight rebuilds the learner's problem from its settings and seed through the system
// registry (the same path train takes), loads the policy and flies it greedily, Q and the
// boundaries frozen, from the problem's initial state, deciding at each boundary exactly as the
// learner's evaluation does. The state between boundary hits is sampled at `fps` frames per
// simulated second (classical RK4 on the system's flow from each segment's start, at least 8
// steps a frame; the hits themselves come from the learner's integrator).
#include <cstdint>
#include <string>
#include <vector>

#include "hybridlearn/core/policy.hpp"
#include "hybridlearn/sweep/config.hpp"

namespace hybridlearn {

struct PolicyRecord {
  int learner = 0;  // index in its run (results.csv's learner column)
  std::uint64_t seed = 0;
  std::string system;
  double greedy_rate = 0.0;
  Settings settings;  // SweepPoint::resolved
  Policy policy;
};

// The file's text; and the file, written atomically (sweep/results.hpp write_file_atomic).
std::string policies_json(const std::vector<PolicyRecord>& records);
void write_policies(const std::string& path, const std::vector<PolicyRecord>& records);
// Throws ValidationError(culprit + " " + path, ...) for a file that cannot be read or parsed, or
// that is not a version-1 policy file.
std::vector<PolicyRecord> read_policies(const std::string& path, const std::string& culprit = "--policy");

struct FlightOptions {
  long hits = 100;   // boundary hits flown
  double fps = 30;   // frames per simulated second
};

struct PolicyFlight {
  std::vector<std::string> columns;  // x_I1.., x_E1.., r: the rows of each frame's state
  std::vector<double> t;             // (frames) frame f at t = f / fps
  std::vector<int> segment;          // (frames) 1-based
  std::vector<int> boundary;         // (frames) the boundary state the segment left (0: the start)
  std::vector<int> controller;       // (frames) 1-based
  std::vector<double> x;             // (frames x columns) row-major
  // The exact states: the start, then each boundary hit (as the learner's integrator found it).
  std::vector<double> hit_t;         // (hits + 1)
  std::vector<double> hit_x;         // ((hits + 1) x columns) row-major
  std::vector<int> hit_controller;   // (hits + 1) the controller flown from there (1-based; 0 after the last)
  long hits = 0;                     // boundary hits flown
  double end_t = 0.0;                // time of the last hit
  double rate = 0.0;                 // reward rate over the hits flown, (r(end_t) - r(0)) / end_t
  std::string failure;               // empty unless the flight failed (the frames so far are kept)
};

// Throws ValidationError naming "hits", "fps" or the record's settings key that does not build.
PolicyFlight fly_policy(const PolicyRecord& record, const FlightOptions& options);

}  // namespace hybridlearn
