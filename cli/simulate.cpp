#include "simulate.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/sweep/policy_file.hpp"
#include "hybridlearn/sweep/replay.hpp"
#include "hybridlearn/systems/registry.hpp"

namespace hybridlearn::cli {

void add_simulate_options(CLI::App& sub, SimulateOptions& o) {
  std::string systems;
  for (const std::string& n : replay_systems()) systems += (systems.empty() ? "" : ", ") + n;
  sub.add_option("--system", o.system, "a system whose replay is implemented: " + systems)->capture_default_str();
  o.controls_opt = sub.add_option("--controls", o.controls, "CSV with header u1,...,um and one row per segment");
  o.policy_opt = sub.add_option("--policy", o.policy,
                                "A policy file (train --policy): fly its learner's greedy policy instead, and print "
                                "frame,t,segment,boundary,controller,x_I..,x_E..,r at --fps");
  sub.add_option("--learner", o.learner, "With --policy: the learner's index in the file (results.csv's learner)")
      ->capture_default_str();
  sub.add_option("--hits", o.hits, "With --policy: boundary hits flown (>= 1)")->capture_default_str();
  sub.add_option("--fps", o.fps, "With --policy: frames per simulated second (> 0)")->capture_default_str();
  sub.add_option("--integrator", o.integrator, "cvode (default), dopri or analytic (Brockett)")->capture_default_str();
  sub.add_option("--rtol", o.rtol, "Relative tolerance")->capture_default_str();
  sub.add_option("--atol", o.atol, "Absolute tolerance")->capture_default_str();
  sub.add_option("--offsets", o.offsets, "Boundary offsets from the centre, one per boundary (serpent order: +theta1, -theta1, +theta2, ...); default: at the bounds")
      ->delimiter(',');
  // Each system's replay keys, in registry order; a name two systems share is one flag.
  for (const auto& d : system_registry()) {
    for (const std::string& key : d.replay.system_keys) {
      if (o.given.count(key)) continue;
      const KeySpec* spec = find_key(d.keys, key);
      const std::string def = spec && spec->default_value ? " (default " + display_text(*spec->default_value) + ")" : "";
      static const char* const type_names[] = {"INT", "FLOAT", "BOOL", "TEXT"};  // KeyType's order
      o.given[key] = sub.add_option("--" + key, o.key_text[key], d.name + ": " + (spec ? spec->doc : key) + def)
                         ->type_name(spec ? type_names[static_cast<int>(spec->type)] : "TEXT");
    }
    for (const auto& [list, doc] : d.replay.lists) {
      if (o.given.count(list)) continue;
      o.given[list] = sub.add_option("--" + list, o.lists[list], d.name + ": " + doc)->delimiter(',');
    }
  }
}

std::vector<std::vector<double>> read_controls_csv(const std::string& path, int m) {
  std::ifstream in(path);
  if (!in) throw ValidationError("--controls", "cannot read '" + path + "'");
  std::string line;
  int lineno = 0;
  auto where = [&](int col) {
    return "--controls " + path + ":" + std::to_string(lineno) + (col > 0 ? " column " + std::to_string(col) : "");
  };
  if (!std::getline(in, line)) throw ValidationError("--controls " + path, "is empty (expected a header u1,...,u" + std::to_string(m) + ")");
  ++lineno;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  {
    std::string expect;
    for (int j = 1; j <= m; ++j) expect += (j > 1 ? "," : "") + std::string("u") + std::to_string(j);
    if (line != expect) throw ValidationError(where(0), "header is '" + line + "', expected '" + expect + "'");
  }
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    int col = 0;
    while (std::getline(ss, cell, ',')) {
      ++col;
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      if (cell.empty() || end == cell.c_str() || *end != '\0')
        throw ValidationError(where(col), "'" + cell + "' is not a number");
      if (!std::isfinite(v)) throw ValidationError(where(col), "value is not finite");
      row.push_back(v);
    }
    if (static_cast<int>(row.size()) != m)
      throw ValidationError(where(0), "has " + std::to_string(row.size()) + " values, expected " + std::to_string(m));
    rows.push_back(std::move(row));
  }
  if (rows.empty()) throw ValidationError("--controls " + path, "has no control rows");
  return rows;
}

namespace {
// The replay's setup from the flags given (a system key's text parsed against its KeySpec).
ReplaySetup replay_setup(const SimulateOptions& o) {
  ReplaySetup s;
  s.system = o.system;
  s.integrator = IntegratorSpec{o.integrator, o.rtol, o.atol};
  s.offsets = o.offsets;
  for (const auto& [name, option] : o.given) {
    if (option->count() == 0) continue;
    if (const auto it = o.lists.find(name); it != o.lists.end()) {
      s.lists[name] = it->second;
      continue;
    }
    const KeySpec* spec = find_key(find_replay_system(o.system).keys, name);
    const std::string& text = o.key_text.at(name);
    s.keys[name] = spec ? parse_value(*spec, text) : KeyValue{text};  // no spec: the replay names the key
  }
  return s;
}
}  // namespace

namespace {
int fly_policy_file(const SimulateOptions& o) {
  const std::vector<PolicyRecord> all = read_policies(o.policy);
  const PolicyRecord* rec = nullptr;
  for (const PolicyRecord& r : all)
    if (r.learner == o.learner) rec = &r;
  if (!rec) {
    std::string have;
    for (const PolicyRecord& r : all) have += (have.empty() ? "" : ", ") + std::to_string(r.learner);
    throw ValidationError("--learner", "the file holds no learner " + std::to_string(o.learner) + " (it holds: " + have + ")");
  }
  PolicyFlight f;
  try {
    f = fly_policy(*rec, FlightOptions{o.hits, o.fps});
  } catch (const ValidationError& e) {
    const bool flag = e.culprit() == "hits" || e.culprit() == "fps";
    throw ValidationError(flag ? "--" + e.culprit() : "--policy " + o.policy + ": " + e.culprit(), e.reason());
  }
  std::printf("frame,t,segment,boundary,controller");
  for (const std::string& c : f.columns) std::printf(",%s", c.c_str());
  std::printf("\n");
  const std::size_t w = f.columns.size();
  for (std::size_t r = 0; r < f.t.size(); ++r) {
    std::printf("%zu,%.17g,%d,%d,%d", r, f.t[r], f.segment[r], f.boundary[r], f.controller[r]);
    for (std::size_t c = 0; c < w; ++c) std::printf(",%.17g", f.x[r * w + c]);
    std::printf("\n");
  }
  std::fprintf(stderr, "simulate: learner %d (seed %llu) flew %ld boundary hits to t=%.6g: reward rate %.6g "
               "(its greedy rate in training %.6g); %zu frames at %g fps\n",
               rec->learner, static_cast<unsigned long long>(rec->seed), f.hits, f.end_t, f.rate, rec->greedy_rate,
               f.t.size(), o.fps);
  if (!f.failure.empty()) {
    std::fprintf(stderr, "hybridlearn: simulate failed: %s\n", f.failure.c_str());
    return 1;
  }
  return 0;
}
}  // namespace

int run_simulate(const SimulateOptions& o) {
  if (o.policy_opt->count() && o.controls_opt->count())
    throw ValidationError("--policy", "flies a learned policy; --controls replays a sequence: give one of them");
  if (o.policy_opt->count()) return fly_policy_file(o);
  if (!o.controls_opt->count()) throw ValidationError("--controls", "is required (or --policy FILE)");
  SegmentEnds ends;
  try {
    ReplaySetup s = replay_setup(o);
    s.controls = read_controls_csv(o.controls, replay_inputs(s));
    ends = replay_controls(s);
  } catch (const ValidationError& e) {
    if (e.culprit().rfind("--", 0) == 0) throw;  // already a flag (the controls file)
    throw ValidationError("--" + e.culprit(), e.reason());
  }
  const std::size_t w = static_cast<std::size_t>(ends.n_internal + ends.n_external);
  std::string header = "seg,t";
  for (const std::string& c : ends.columns) header += "," + c;
  std::printf("%s\n", header.c_str());
  for (std::size_t r = 0; r < ends.t.size(); ++r) {
    const double* x = ends.x.data() + r * w + ends.first_row;
    std::printf("%d,%.17g", static_cast<int>(r) - 1, ends.t[r]);
    for (std::size_t c = 0; c < ends.columns.size(); ++c) std::printf(",%.17g", x[c]);
    std::printf("\n");
  }
  if (!ends.failure.empty()) {
    std::fprintf(stderr, "hybridlearn: simulate failed: %s\n", ends.failure.c_str());
    return 1;
  }
  return 0;
}

}  // namespace hybridlearn::cli
