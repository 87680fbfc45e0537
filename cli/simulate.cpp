#include "simulate.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/sweep/replay.hpp"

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

int run_simulate(const SimulateOptions& o) {
  ReplaySetup s;
  s.system = o.system;
  s.links = o.links;
  s.drag = o.drag;
  s.integrator = IntegratorSpec{o.integrator, o.rtol, o.atol};
  s.offsets = o.offsets;
  s.length = o.length;
  s.mass = o.mass;
  s.coeff = o.coeff;
  SegmentEnds ends;
  try {
    s.controls = read_controls_csv(o.controls, replay_inputs(s));
    ends = replay_controls(s);
  } catch (const ValidationError& e) {
    if (e.culprit().rfind("--", 0) == 0) throw;  // already a flag (the controls file)
    throw ValidationError("--" + e.culprit(), e.reason());
  }
  const bool serpent = o.system == "serpent";
  const std::size_t w = static_cast<std::size_t>(ends.n_internal + ends.n_external);
  std::printf(serpent ? "seg,t,x,y,x_dot,y_dot\n" : "seg,t,x_I1,x_I2,x_E\n");
  for (std::size_t r = 0; r < ends.t.size(); ++r) {
    const double* x = ends.x.data() + r * w;
    const int seg = static_cast<int>(r) - 1;
    if (serpent)
      std::printf("%d,%.17g,%.17g,%.17g,%.17g,%.17g\n", seg, ends.t[r], x[ends.n_internal], x[ends.n_internal + 1],
                  x[ends.n_internal + 2], x[ends.n_internal + 3]);
    else
      std::printf("%d,%.17g,%.17g,%.17g,%.17g\n", seg, ends.t[r], x[0], x[1], x[2]);
  }
  if (!ends.failure.empty()) {
    std::fprintf(stderr, "hybridlearn: simulate failed: %s\n", ends.failure.c_str());
    return 1;
  }
  return 0;
}

}  // namespace hybridlearn::cli
