#pragma once
// Replays a controller sequence on a system (`hybridlearn simulate`, hybridlearn.simulate() in
// Python): segment s applies controls[s] from the end of segment s-1 until x_I reaches a
// boundary, and the state at every segment end is kept. Used to replay a learned gait and to
// cross-check the model against an independent implementation.
#include <string>
#include <vector>

#include "hybridlearn/integrators/factory.hpp"

namespace hybridlearn {

struct ReplaySetup {
  std::string system = "serpent";       // serpent or brockett
  int links = 15;                        // serpent: N
  std::string drag = "componentwise";   // serpent: the drag reading
  std::vector<std::vector<double>> controls;  // one row of m inputs per segment
  IntegratorSpec integrator{"cvode", 1e-10, 1e-12};
  std::vector<double> offsets;          // boundary offsets (default: at the bounds)
  std::vector<double> length, mass, coeff;  // serpent per-link parameters (one value = all links)
};

struct SegmentEnds {
  int n_internal = 0, n_external = 0;
  std::vector<double> t;    // (segments + 1): t = 0, then each segment's end
  std::vector<double> x;    // (segments + 1) x (n_internal + n_external), row-major
  std::string failure;      // empty unless the replay failed (the rows so far are kept)
};

// The number of inputs m of the replayed system (2 for Brockett, N for the serpent).
int replay_inputs(const ReplaySetup& s);
// Throws ValidationError naming the key (system, links, drag, controls, offsets, length, mass,
// coeff, integrator, rtol, atol).
SegmentEnds replay_controls(const ReplaySetup& s);

}  // namespace hybridlearn
