#include "hybridlearn/sweep/replay.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/base/error.hpp"
#include "hybridlearn/systems/registry.hpp"

namespace hybridlearn {

namespace {

// Feeds the rows one per segment and keeps the state at each segment's end.
class Replay final : public HitHandler {
 public:
  Replay(const std::vector<std::vector<double>>& rows, SegmentEnds& out) : rows_(rows), out_(out) {}
  void start(LearnerBatch& b) {
    keep(b);
    begin(b, 0);
  }
  void on_hits(LearnerBatch& b, std::span<const int>) override {
    keep(b);
    if (++seg_ >= static_cast<int>(rows_.size())) {
      b.phase[0] = LanePhase::done;
      return;
    }
    begin(b, seg_);
  }

 private:
  void begin(LearnerBatch& b, int s) {
    for (std::size_t j = 0; j < rows_[static_cast<std::size_t>(s)].size(); ++j)
      b.u[b.at(static_cast<int>(j), 0)] = rows_[static_cast<std::size_t>(s)][j];
    b.seg_t0[0] = b.t[0];
  }
  void keep(const LearnerBatch& b) {
    out_.t.push_back(b.t[0]);
    for (int j = 0; j < out_.n_internal + out_.n_external; ++j) out_.x.push_back(b.x[b.at(j, 0)]);
  }
  const std::vector<std::vector<double>>& rows_;
  SegmentEnds& out_;
  int seg_ = 0;
};

// "links, drag", or "none".
std::string listed(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out.empty() ? "none" : out;
}

}  // namespace

const SystemDescriptor& find_replay_system(const std::string& name) {
  const SystemDescriptor& d = [&]() -> const SystemDescriptor& {
    try {
      return find_system(name);
    } catch (const ValidationError& e) {
      throw ValidationError("system", e.reason());
    }
  }();
  if (!d.replay.world)
    throw ValidationError("system", "simulate cannot replay controls on '" + d.name + "' (it can on: " + listed(replay_systems()) + ")");
  return d;
}

namespace {
const SystemDescriptor& replayed_descriptor(const ReplaySetup& s) { return find_replay_system(s.system); }


std::shared_ptr<const HybridSystem> replayed_system(const ReplaySetup& s) {
  const SystemDescriptor& d = replayed_descriptor(s);
  const auto& allowed = d.replay.system_keys;
  for (const auto& [key, v] : s.keys)
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end())
      throw ValidationError(key, "not a key simulate takes for system '" + d.name + "' (it takes: " + listed(allowed) + ")");
  std::vector<std::string> lists;
  for (const auto& l : d.replay.lists) lists.push_back(l.first);
  for (const auto& [key, v] : s.lists)
    if (std::find(lists.begin(), lists.end(), key) == lists.end())
      throw ValidationError(key, "not a list simulate takes for system '" + d.name + "' (it takes: " + listed(lists) + ")");
  SystemCache cache;
  try {
    return d.build(SystemKeys(d, s.keys), cache).system;
  } catch (const ValidationError& e) {
    throw ValidationError(e.culprit() == "name" ? "system" : e.culprit(), e.reason());
  }
}

// The replay's problem: the boundaries at the bounds (or `offsets`), fixed, and as controllers
// the replayed rows plus +-e_j for every input so that condition (3) holds for any rows (the
// extra ones are never applied).
LearningProblem replay_problem(const ReplaySetup& s, std::shared_ptr<const HybridSystem> system) {
  const int m = system->n_input();
  LearningProblem p = replayed_descriptor(s).replay.world(std::move(system), s.lists);
  const int eta = p.boundaries.size();
  if (!s.offsets.empty()) {
    if (static_cast<int>(s.offsets.size()) != eta)
      throw ValidationError("offsets", "needs eta = " + std::to_string(eta) + " values, got " + std::to_string(s.offsets.size()));
    for (int i = 0; i < eta; ++i) {
      const double h = s.offsets[static_cast<std::size_t>(i)];
      if (!(h > 0.0) || h > p.boundaries.offset_max[i])
        throw ValidationError("offsets", "offset " + std::to_string(i + 1) + " must be in (0, " + std::to_string(p.boundaries.offset_max[i]) + "]");
      p.boundaries.offsets[i] = h;
    }
  }
  p.boundaries.offset_min = p.boundaries.offsets;  // a replay never moves its boundaries
  if (s.controls.empty()) throw ValidationError("controls", "has no control rows");
  const int n = static_cast<int>(s.controls.size());
  p.controllers.inputs.resize(n + 2 * m, m);
  for (int r = 0; r < n; ++r) {
    const auto& row = s.controls[static_cast<std::size_t>(r)];
    if (static_cast<int>(row.size()) != m)
      throw ValidationError("controls", "row " + std::to_string(r + 1) + " has " + std::to_string(row.size()) + " values, expected " + std::to_string(m));
    for (int j = 0; j < m; ++j) {
      if (!std::isfinite(row[static_cast<std::size_t>(j)]))
        throw ValidationError("controls", "row " + std::to_string(r + 1) + " value " + std::to_string(j + 1) + " is not finite");
      p.controllers.inputs(r, j) = row[static_cast<std::size_t>(j)];
    }
  }
  for (int j = 0; j < m; ++j) {
    p.controllers.inputs.row(n + 2 * j) = Eigen::RowVectorXd::Unit(m, j);
    p.controllers.inputs.row(n + 2 * j + 1) = -Eigen::RowVectorXd::Unit(m, j);
  }
  return p;
}

}  // namespace

std::vector<std::string> replay_systems() {
  std::vector<std::string> names;
  for (const auto& d : system_registry())
    if (d.replay.world) names.push_back(d.name);
  return names;
}

int replay_inputs(const ReplaySetup& s) { return replayed_system(s)->n_input(); }

SegmentEnds replay_controls(const ReplaySetup& s) {
  const std::shared_ptr<const HybridSystem> system = replayed_system(s);
  try {
    check_value(integrator_keys()[1], KeyValue{s.integrator.rtol});  // never 0 for "default"
    check_value(integrator_keys()[2], KeyValue{s.integrator.atol});
    check_integrator(s.integrator, *system);
  } catch (const ValidationError& e) {
    throw ValidationError(e.culprit() == "name" ? "integrator" : e.culprit(), e.reason());
  }
  const LearningProblem p = replay_problem(s, system);
  LearnerParams lp;
  lp.corner_eps = 0.0;
  LearnerBatch b({p}, {lp}, {0});
  const std::unique_ptr<SegmentIntegrator> integ = make_integrator_factory(s.integrator)();
  SegmentEnds out;
  out.n_internal = system->n_internal();
  out.n_external = system->n_external();
  const ReplayDescriptor& r = replayed_descriptor(s).replay;
  out.first_row = r.prints_internal ? 0 : out.n_internal;
  out.columns = r.columns;
  Replay replay(s.controls, out);
  replay.start(b);
  integ->run(b, replay);
  if (b.phase[0] == LanePhase::failed) out.failure = b.results[0].failure;
  return out;
}

}  // namespace hybridlearn
