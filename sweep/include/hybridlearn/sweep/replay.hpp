#pragma once
// Replays a controller sequence on a system (`hybridlearn simulate`, hybridlearn.simulate() in
// Python): segment s applies controls[s] from the end of segment s-1 until x_I reaches a
// boundary, and the state at every segment end is kept. Each system says how in its descriptor
// (SystemDescriptor::replay); nothing here names one. Used to replay a learned gait and to
// cross-check the model against an independent implementation.
#include <map>
#include <string>
#include <vector>

#include "hybridlearn/integrators/factory.hpp"
#include "hybridlearn/systems/registry.hpp"

namespace hybridlearn {

struct ReplaySetup {
  std::string system = "serpent";       // a registered system whose descriptor has a replay
  std::map<std::string, KeyValue> keys;  // of its replay.system_keys, those given (the rest: the system's defaults)
  ReplayLists lists;                     // of its replay.lists, those given (the rest: the world's defaults)
  std::vector<std::vector<double>> controls;  // one row of m inputs per segment
  IntegratorSpec integrator{"cvode", 1e-10, 1e-12};
  std::vector<double> offsets;          // boundary offsets (default: the world's)
};

struct SegmentEnds {
  int n_internal = 0, n_external = 0;
  std::vector<double> t;    // (segments + 1): t = 0, then each segment's end
  std::vector<double> x;    // (segments + 1) x (n_internal + n_external), row-major
  std::string failure;      // empty unless the replay failed (the rows so far are kept)
  // What simulate prints after seg,t: columns.size() rows of x from first_row, so named.
  int first_row = 0;
  std::vector<std::string> columns;
};

// The systems simulate can replay on, in registry order.
std::vector<std::string> replay_systems();
// find_system for a replay: throws ValidationError("system", ...) for an unknown name or a system
// without a replay.
const SystemDescriptor& find_replay_system(const std::string& name);

// The number of inputs m of the replayed system (2 for Brockett, N for the serpent).
int replay_inputs(const ReplaySetup& s);
// Throws ValidationError naming the key (system, one of its keys or lists, controls, offsets,
// integrator, rtol, atol).
SegmentEnds replay_controls(const ReplaySetup& s);

}  // namespace hybridlearn
