#include "simulate.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <numbers>
#include <sstream>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/core/error.hpp"
#include "hybridlearn/integrators/factory.hpp"
#include "hybridlearn/systems/registry.hpp"
#include "hybridlearn/systems/serpent.hpp"

namespace hybridlearn::cli {

void add_simulate_options(CLI::App& sub, SimulateOptions& o) {
  sub.add_option("--system", o.system, "serpent or brockett (a registered system whose replay is implemented)")
      ->capture_default_str();
  sub.add_option("--links", o.links, "Serpent: number of links N")->capture_default_str();
  sub.add_option("--drag", o.drag, "Serpent drag reading: componentwise, isotropic, prose or literal")->capture_default_str();
  sub.add_option("--controls", o.controls, "CSV with header u1,...,um and one row per segment")->required();
  sub.add_option("--integrator", o.integrator, "cvode (default), dopri or analytic (Brockett)")->capture_default_str();
  sub.add_option("--rtol", o.rtol, "Relative tolerance")->capture_default_str();
  sub.add_option("--atol", o.atol, "Absolute tolerance")->capture_default_str();
  sub.add_option("--offsets", o.offsets, "Boundary offsets from the centre, one per boundary (serpent order: +theta1, -theta1, +theta2, ...); default: at the bounds")
      ->delimiter(',');
  sub.add_option("--length", o.length, "Serpent link lengths l_i (one value for all, or N)")->delimiter(',');
  sub.add_option("--mass", o.mass, "Serpent link masses m_i (one value for all, or N)")->delimiter(',');
  sub.add_option("--coeff", o.coeff, "Serpent fin constants c_i (one value for all, or N)")->delimiter(',');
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

Eigen::VectorXd per_link(const std::vector<double>& v, int n, const char* flag) {
  const bool zero_ok = std::string(flag) == "--coeff";  // no drag on a link is allowed; no length or mass is not
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]) || (zero_ok ? v[i] < 0.0 : v[i] <= 0.0))
      throw ValidationError(flag, "value " + std::to_string(i + 1) + " is " + std::to_string(v[i]) + ", must be finite and " +
                                      (zero_ok ? ">= 0" : "> 0"));
  if (v.empty()) return Eigen::VectorXd::Ones(n);
  if (v.size() == 1) return Eigen::VectorXd::Constant(n, v[0]);
  if (static_cast<int>(v.size()) != n)
    throw ValidationError(flag, "needs 1 or N = " + std::to_string(n) + " values, got " + std::to_string(v.size()));
  return Eigen::Map<const Eigen::VectorXd>(v.data(), n);
}

// Feeds the rows one per segment and prints the state at each segment's end.
class Replay final : public HitHandler {
 public:
  Replay(std::vector<std::vector<double>> rows, int n_internal, bool serpent)
      : rows_(std::move(rows)), nI_(n_internal), serpent_(serpent) {}
  void start(LearnerBatch& b) {
    print(b, -1);
    begin(b, 0);
  }
  void on_hits(LearnerBatch& b, std::span<const int>) override {
    print(b, seg_);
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
  void print(const LearnerBatch& b, int s) const {
    if (serpent_)
      std::printf("%d,%.17g,%.17g,%.17g,%.17g,%.17g\n", s, b.t[0], b.x[b.at(nI_, 0)], b.x[b.at(nI_ + 1, 0)],
                  b.x[b.at(nI_ + 2, 0)], b.x[b.at(nI_ + 3, 0)]);
    else
      std::printf("%d,%.17g,%.17g,%.17g,%.17g\n", s, b.t[0], b.x[b.at(0, 0)], b.x[b.at(1, 0)], b.x[b.at(2, 0)]);
  }
  std::vector<std::vector<double>> rows_;
  int nI_;
  bool serpent_;
  int seg_ = 0;
};

}  // namespace

namespace {

// The system through the registry, with the keys simulate has flags for.
std::shared_ptr<const HybridSystem> simulated_system(const SimulateOptions& o) {
  try {
    const SystemDescriptor& d = find_system(o.system);
    if (d.name != "serpent" && d.name != "brockett")
      throw ValidationError("name", "simulate replays controls on brockett and serpent only, not '" + d.name + "'");
    std::map<std::string, KeyValue> keys;
    if (d.name == "serpent") keys = {{"links", std::int64_t{o.links}}, {"drag", o.drag}};
    SystemCache cache;
    return d.build(SystemKeys(d, keys), cache).system;
  } catch (const ValidationError& e) {
    throw ValidationError(e.culprit() == "name" ? "--system" : flag_of("system", e.culprit()), e.reason());
  }
}

std::unique_ptr<SegmentIntegrator> simulate_integrator(const SimulateOptions& o, const HybridSystem& sys) {
  const IntegratorSpec spec{o.integrator, o.rtol, o.atol};
  try {
    check_value(integrator_keys()[1], KeyValue{o.rtol});  // given or simulate's default: never 0 for "default"
    check_value(integrator_keys()[2], KeyValue{o.atol});
    check_integrator(spec, sys);
  } catch (const ValidationError& e) {
    throw ValidationError(flag_of("integrator", e.culprit()), e.reason());
  }
  return make_integrator_factory(spec)();
}

}  // namespace

int run_simulate(const SimulateOptions& o) {
  const bool serpent = o.system == "serpent";
  const std::shared_ptr<const HybridSystem> system = simulated_system(o);
  LearningProblem p;
  int m = 0;
  if (serpent) {
    auto sys = std::static_pointer_cast<const SerpentSystem>(system);
    m = o.links;
    p.system = sys;
    const Eigen::VectorXd lo = sys->lower(), hi = sys->upper();
    p.boundaries = BoundarySet::axis_aligned(lo, hi, 0.0);
    p.params.resize(3 * m);
    p.params << per_link(o.length, m, "--length"), per_link(o.mass, m, "--mass"), per_link(o.coeff, m, "--coeff");
    p.initial_state = Eigen::VectorXd::Zero(m + 4);
  } else {
    const auto& sys = system;
    m = 2;
    p.system = sys;
    p.boundaries = BoundarySet::regular_polygon(4, Eigen::Vector2d::Zero(), 0.0, 1.0);
    p.initial_state = Eigen::Vector3d::Zero();
  }
  const int eta = p.boundaries.size();
  if (!o.offsets.empty()) {
    if (static_cast<int>(o.offsets.size()) != eta)
      throw ValidationError("--offsets", "needs eta = " + std::to_string(eta) + " values, got " + std::to_string(o.offsets.size()));
    for (int i = 0; i < eta; ++i) {
      if (!(o.offsets[static_cast<std::size_t>(i)] > 0.0) || o.offsets[static_cast<std::size_t>(i)] > p.boundaries.offset_max[i])
        throw ValidationError("--offsets", "offset " + std::to_string(i + 1) + " must be in (0, " +
                                               std::to_string(p.boundaries.offset_max[i]) + "]");
      p.boundaries.offsets[i] = o.offsets[static_cast<std::size_t>(i)];
    }
  }
  p.boundaries.offset_min = p.boundaries.offsets;  // a replay never moves its boundaries
  // Controllers: the replayed rows, plus +-e_j for every joint so that condition (3) holds for
  // any CSV (the extra ones are never applied).
  const auto rows = read_controls_csv(o.controls, m);
  p.controllers.inputs.resize(static_cast<int>(rows.size()) + 2 * m, m);
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (int j = 0; j < m; ++j) p.controllers.inputs(static_cast<int>(r), j) = rows[r][static_cast<std::size_t>(j)];
  for (int j = 0; j < m; ++j) {
    p.controllers.inputs.row(static_cast<int>(rows.size()) + 2 * j) = Eigen::RowVectorXd::Unit(m, j);
    p.controllers.inputs.row(static_cast<int>(rows.size()) + 2 * j + 1) = -Eigen::RowVectorXd::Unit(m, j);
  }
  LearnerParams lp;
  lp.corner_eps = 0.0;
  LearnerBatch b({p}, {lp}, {0});
  const std::unique_ptr<SegmentIntegrator> integ = simulate_integrator(o, *p.system);
  std::printf(serpent ? "seg,t,x,y,x_dot,y_dot\n" : "seg,t,x_I1,x_I2,x_E\n");
  Replay replay(rows, p.system->n_internal(), serpent);
  replay.start(b);
  integ->run(b, replay);
  if (b.phase[0] == LanePhase::failed) {
    std::fprintf(stderr, "hybridlearn: simulate failed: %s\n", b.results[0].failure.c_str());
    return 1;
  }
  return 0;
}

}  // namespace hybridlearn::cli
