// `import hybridlearn`: batch learning from Python on the same code as the CLI. train() is a
// one-point sweep (sweep/config.hpp single_point_sweep), sweep() runs a TOML config or a dict;
// both return the rows of results.csv as a numpy structured array (a pandas DataFrame with
// frame=True). Keys come from the one parameter schema, so the keys, defaults and errors are the
// CLI's and the sweeps'. The GIL is released while C++ trains. docs/python.md.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "hybridlearn/core/error.hpp"
#include "hybridlearn/core/learner_params.hpp"
#include "hybridlearn/integrators/factory.hpp"
#include "hybridlearn/sweep/config.hpp"
#include "hybridlearn/sweep/results.hpp"
#include "hybridlearn/sweep/runner.hpp"
#include "hybridlearn/systems/registry.hpp"

namespace py = pybind11;
namespace hl = hybridlearn;

namespace {

// A Python value as the KeySpec's type; TypeError naming the key otherwise.
hl::KeyValue key_value(const hl::KeySpec& spec, const py::handle& v) {
  const std::string& k = spec.name;
  switch (spec.type) {
    case hl::KeyType::integer:
      if (py::isinstance<py::bool_>(v) || !py::isinstance<py::int_>(v))
        throw py::type_error(k + ": expected an integer, got " + std::string(py::str(v.get_type().attr("__name__"))));
      return static_cast<std::int64_t>(v.cast<long long>());
    case hl::KeyType::real:
      if (py::isinstance<py::bool_>(v) || !(py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v)))
        throw py::type_error(k + ": expected a number, got " + std::string(py::str(v.get_type().attr("__name__"))));
      return v.cast<double>();
    case hl::KeyType::boolean:
      if (!py::isinstance<py::bool_>(v))
        throw py::type_error(k + ": expected True or False, got " + std::string(py::str(v.get_type().attr("__name__"))));
      return v.cast<bool>();
    case hl::KeyType::choice:
      if (!py::isinstance<py::str>(v))
        throw py::type_error(k + ": expected a string, got " + std::string(py::str(v.get_type().attr("__name__"))));
      return v.cast<std::string>();
  }
  throw py::type_error(k + ": unknown key type");
}

const hl::KeySpec* find(const std::vector<hl::KeySpec>& specs, const std::string& name) {
  for (const auto& s : specs)
    if (s.name == name) return &s;
  return nullptr;
}

// keyword -> "section.key": the system's keys, then the learner's, then the integrator's
// (`integrator` itself is integrator.name).
hl::Settings settings_of(const std::string& system, const py::dict& keys) {
  const hl::SystemDescriptor& d = [&]() -> const hl::SystemDescriptor& {
    try {
      return hl::find_system(system);
    } catch (const hl::ValidationError& e) {
      throw py::value_error("system: " + e.reason());
    }
  }();
  hl::Settings s;
  s["system.name"] = hl::Setting{system, 0};
  for (const auto& [kh, v] : keys) {
    const std::string key = py::str(kh);
    if (const hl::KeySpec* k = find(d.keys, key)) s["system." + key] = hl::Setting{key_value(*k, v), 0};
    else if (const hl::KeySpec* l = find(hl::learner_key_specs(), key)) s["learner." + key] = hl::Setting{key_value(*l, v), 0};
    else if (key == "integrator") s["integrator.name"] = hl::Setting{key_value(*find(hl::integrator_keys(), "name"), v), 0};
    else if (const hl::KeySpec* i = find(hl::integrator_keys(), key)) s["integrator." + key] = hl::Setting{key_value(*i, v), 0};
    else
      throw py::value_error(key + ": not a key of system '" + system + "', the learner or the integrator (expected one of " +
                            hl::key_names(d.keys) + "; " + hl::key_names(hl::learner_key_specs()) + "; integrator, rtol, atol)");
  }
  return s;
}

// The rows of results.csv (header `columns`) as a numpy structured array: counts int64 (-1 where
// the file has an empty cell), rates and times float64 (NaN), seeds uint64, text as Python str.
py::object rows_to_array(const std::vector<std::string>& columns, const std::vector<std::string>& rows) {
  static const std::vector<std::string> ints = {"learner", "point", "trial", "periodic", "periodic_iterations",
                                                "learning_hits", "explore_hits", "integrator_steps", "rhs_evals",
                                                "corner_fallbacks", "steady", "steady_iterations", "hits_to_target"};
  static const std::vector<std::string> reals = {"greedy_rate", "pct_reference", "pct_bound", "sim_time", "wall_s"};
  auto is = [](const std::vector<std::string>& v, const std::string& c) { return std::find(v.begin(), v.end(), c) != v.end(); };
  py::module_ np = py::module_::import("numpy");
  py::list dtype, records;
  for (const auto& c : columns)
    dtype.append(py::make_tuple(c, c == "seed" ? "u8" : is(ints, c) ? "i8" : is(reals, c) ? "f8" : "O"));
  for (const auto& row : rows) {
    std::string line = row;
    if (!line.empty() && line.back() == '\n') line.pop_back();
    const std::vector<std::string> f = hl::split_csv_line(line);
    py::list rec;
    for (std::size_t j = 0; j < columns.size(); ++j) {
      const std::string& c = columns[j];
      if (c == "seed") rec.append(py::int_(std::stoull(f[j])));
      else if (is(ints, c)) rec.append(f[j].empty() ? -1LL : std::stoll(f[j]));
      else if (is(reals, c)) rec.append(f[j].empty() ? std::numeric_limits<double>::quiet_NaN() : std::stod(f[j]));
      else rec.append(py::str(f[j]));
    }
    records.append(py::tuple(rec));
  }
  return np.attr("array")(records, py::arg("dtype") = np.attr("dtype")(dtype));
}

py::object finish(py::object array, bool frame) {
  if (!frame) return array;
  return py::module_::import("pandas").attr("DataFrame")(array);
}

py::object train(const std::string& system, int trials, long long seed, int threads, int batch, bool frame,
                 const py::kwargs& keys) {
  if (trials < 1) throw py::value_error("trials: must be at least 1, got " + std::to_string(trials));
  if (threads < 0) throw py::value_error("threads: must be >= 0 (0 = all hardware threads)");
  if (batch < 1) throw py::value_error("batch: must be at least 1");
  if (seed < 0) throw py::value_error("seed: must be >= 0");
  hl::SweepConfig c;
  try {
    c = hl::single_point_sweep(settings_of(system, keys), static_cast<std::uint64_t>(seed), trials, hl::SeedScheme::train, batch);
  } catch (const hl::ValidationError& e) {
    throw py::value_error(e.what());
  }
  std::vector<int> all(static_cast<std::size_t>(trials));
  for (int i = 0; i < trials; ++i) all[static_cast<std::size_t>(i)] = i;
  std::vector<std::string> rows(all.size());
  hl::RunOptions ro;
  ro.threads = threads;
  {
    py::gil_scoped_release release;
    hl::run_learners(c, all, ro, [&](int i, const std::string& row, const hl::LaneResult&) { rows[static_cast<std::size_t>(i)] = row; });
  }
  return finish(rows_to_array(hl::results_columns(c.coord_names, c.wall_time), rows), frame);
}

// A Python dict as TOML text (tables, arrays, strings, numbers, booleans).
toml::table to_toml(const py::dict& d);
void put(toml::table& t, const std::string& k, const py::handle& v);
toml::array to_toml_array(const py::handle& v) {
  toml::array a;
  for (const auto& e : v) {
    if (py::isinstance<py::dict>(e)) a.push_back(to_toml(e.cast<py::dict>()));
    else if (py::isinstance<py::bool_>(e)) a.push_back(e.cast<bool>());
    else if (py::isinstance<py::int_>(e)) a.push_back(e.cast<std::int64_t>());
    else if (py::isinstance<py::float_>(e)) a.push_back(e.cast<double>());
    else if (py::isinstance<py::str>(e)) a.push_back(e.cast<std::string>());
    else throw py::type_error("sweep: an array element of type " + std::string(py::str(e.get_type().attr("__name__"))));
  }
  return a;
}
void put(toml::table& t, const std::string& k, const py::handle& v) {
  if (py::isinstance<py::dict>(v)) t.insert(k, to_toml(v.cast<py::dict>()));
  else if (py::isinstance<py::bool_>(v)) t.insert(k, v.cast<bool>());
  else if (py::isinstance<py::int_>(v)) t.insert(k, v.cast<std::int64_t>());
  else if (py::isinstance<py::float_>(v)) t.insert(k, v.cast<double>());
  else if (py::isinstance<py::str>(v)) t.insert(k, v.cast<std::string>());
  else if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) t.insert(k, to_toml_array(v));
  else throw py::type_error(k + ": a value of type " + std::string(py::str(v.get_type().attr("__name__"))));
}
toml::table to_toml(const py::dict& d) {
  toml::table t;
  for (const auto& [k, v] : d) put(t, py::str(k), v);
  return t;
}

py::object sweep(const py::object& config, const py::object& out, bool resume, int threads, bool frame) {
  hl::SweepConfig c;
  try {
    if (py::isinstance<py::dict>(config)) {
      std::ostringstream text;
      text << to_toml(config.cast<py::dict>());
      c = hl::parse_sweep_config_text(text.str(), "<dict>");
    } else {
      c = hl::parse_sweep_config(py::str(py::module_::import("os").attr("fspath")(config)));
    }
  } catch (const hl::ValidationError& e) {
    throw py::value_error(e.what());
  }
  hl::SweepOptions so;
  so.out_dir = out.is_none() ? py::str(py::module_::import("tempfile").attr("mkdtemp")("", "hybridlearn-sweep-")).cast<std::string>()
                             : py::str(py::module_::import("os").attr("fspath")(out)).cast<std::string>();
  so.resume = resume;
  so.threads = threads;
  hl::SweepSummary s;
  try {
    py::gil_scoped_release release;
    s = hl::run_sweep(c, so);
  } catch (const hl::ValidationError& e) {
    throw py::value_error(e.what());
  }
  const hl::ResultsTable t = hl::read_results(s.dir + "/results.csv", hl::results_header(c.coord_names, c.wall_time),
                                              c.learner_count(), false);
  std::vector<std::string> rows;
  for (const auto& [i, row] : t.rows) rows.push_back(row);
  return finish(rows_to_array(hl::results_columns(c.coord_names, c.wall_time), rows), frame);
}

// help(train): every key of the schema with its default, generated from it.
std::string train_doc() {
  std::string d =
      "train(system='brockett', trials=1, seed=1, threads=0, batch=8, frame=False, **keys)\n\n"
      "Learns `trials` learners (as `hybridlearn train`) and returns their results.csv rows as a numpy\n"
      "structured array (a pandas DataFrame with frame=True). Keys are those of docs/sweeps.md:\n";
  auto section = [&d](const std::string& title, const std::vector<hl::KeySpec>& keys) {
    d += "\n" + title + ":\n";
    for (const auto& k : keys)
      d += "  " + k.name + " = " + (k.default_text.empty() && k.default_value ? hl::to_string(*k.default_value) : k.default_text) +
           "  -- " + k.doc + "\n";
  };
  for (const auto& s : hl::system_registry()) section("system '" + s.name + "'", s.keys);
  section("learner", hl::learner_key_specs());
  section("integrator (integrator=NAME)", hl::integrator_keys());
  return d + "\nA bad key or value raises ValueError naming the key; a value of the wrong type, TypeError.\n";
}

}  // namespace

PYBIND11_MODULE(hybridlearn, m) {
  m.doc() = "hybridlearn: the batched trainer of O'Flaherty & Egerstedt, 'Low-Dimensional Learning for Complex Robots'";
  m.def("train", &train, py::arg("system") = "brockett", py::arg("trials") = 1, py::arg("seed") = 1, py::arg("threads") = 0,
        py::arg("batch") = 8, py::arg("frame") = false, train_doc().c_str());
  m.def("sweep", &sweep, py::arg("config"), py::arg("out") = py::none(), py::arg("resume") = false, py::arg("threads") = 0,
        py::arg("frame") = false,
        "sweep(config, out=None, resume=False, threads=0, frame=False)\n\n"
        "Runs a sweep (a TOML path, or a dict of the same tables) into `out` (a new temporary directory\n"
        "when None) as `hybridlearn sweep` does, and returns its results.csv rows as train() does.");
  m.def("systems", [] {
    std::vector<std::string> v;
    for (const auto& s : hl::system_registry()) v.push_back(s.name);
    return v;
  }, "The registered systems' names.");
}
