// `import hybridlearn`: batch learning from Python on the same code as the CLI. train() is a
// one-point sweep (sweep/config.hpp single_point_sweep), sweep() runs a TOML config or a dict;
// both return the rows of results.csv as a numpy structured array (a pandas DataFrame with
// frame=True). Keys come from the one parameter schema, so the keys, defaults and errors are the
// CLI's and the sweeps'. C++ trains on its own thread without the GIL; Ctrl-C stops it and keeps
// the finished learners (run_control.hpp). Systems can be defined in Python (py_system.hpp).
// docs/python.md.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/eval.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <future>
#include <cstdint>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "convert.hpp"
#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/learner_params.hpp"
#include "hybridlearn/base/rng.hpp"
#include "hybridlearn/integrators/factory.hpp"
#include "hybridlearn/sweep/config.hpp"
#include "hybridlearn/sweep/policy_file.hpp"
#include "hybridlearn/sweep/replay.hpp"
#include "hybridlearn/sweep/results.hpp"
#include "hybridlearn/sweep/runner.hpp"
#include "hybridlearn/systems/registry.hpp"
#include "py_system.hpp"
#include "run_control.hpp"

namespace py = pybind11;
namespace hl = hybridlearn;
namespace hp = hybridlearn::python;

namespace {

py::object finish(py::object array, bool frame) {
  if (!frame) return array.attr("view")(py::module_::import("hybridlearn").attr("Results"));
  py::object df = py::module_::import("pandas").attr("DataFrame")(array);
  for (const std::string& c : hp::nullable_count_columns()) df[py::str(c)] = df[py::str(c)].attr("astype")("Int64");
  return df;
}

// Ctrl-C arrived: raise hybridlearn.Interrupted (a KeyboardInterrupt) carrying what finished.
[[noreturn]] void raise_interrupted(const std::string& message, const py::object& results, const py::object& out) {
  const py::object cls = py::module_::import("hybridlearn").attr("Interrupted");
  const py::object e = cls(message, results, out);
  PyErr_SetObject(cls.ptr(), e.ptr());
  throw py::error_already_set();
}

bool is_keyboard_interrupt(const py::error_already_set& e) { return e.matches(PyExc_KeyboardInterrupt); }

// trace: None, a learner index, or a list of them; the indices asked for, each checked.
std::vector<int> trace_indices(const py::object& trace, int trials) {
  std::vector<int> v;
  if (trace.is_none()) return v;
  if (py::isinstance<py::int_>(trace) && !py::isinstance<py::bool_>(trace)) v.push_back(trace.cast<int>());
  else if (py::isinstance<py::list>(trace) || py::isinstance<py::tuple>(trace)) v = trace.cast<std::vector<int>>();
  else throw py::type_error("trace: expected a learner index or a list of them");
  for (int i : v)
    if (i < 0 || i >= trials) throw py::value_error("trace: learner " + std::to_string(i) + " is not in [0, trials)");
  return v;
}

// A seed: any integer in [0, 2^64).
std::uint64_t seed_of(const py::int_& seed) {
  if (seed < py::int_(0) || seed >= py::int_(py::module_::import("builtins").attr("pow")(2, 64)))
    throw py::value_error("seed: must be in [0, 2**64), got " + std::string(py::repr(seed)));
  return seed.cast<std::uint64_t>();
}

py::object train(const std::string& system, int trials, const py::int_& seed, int threads, int batch, bool frame,
                 const py::object& trace, const py::object& progress, const py::object& policy,
                 const py::object& trial_seeds, const py::kwargs& keys) {
  if (trials < 1) throw py::value_error("trials: must be at least 1, got " + std::to_string(trials));
  if (threads < 0) throw py::value_error("threads: must be >= 0 (0 = all hardware threads)");
  if (batch < 1) throw py::value_error("batch: must be at least 1");
  hl::SweepConfig c;
  try {
    c = hl::single_point_sweep(hp::settings_of(system, keys), seed_of(seed), trials, hl::SeedScheme::per_trial, batch);
    if (!trial_seeds.is_none()) {
      std::vector<std::uint64_t> seeds;
      for (const py::handle& s : trial_seeds) seeds.push_back(seed_of(py::reinterpret_borrow<py::int_>(s)));
      hl::set_trial_seeds(c, std::move(seeds), "trial_seeds");
    }
  } catch (const hl::ValidationError& e) {
    throw py::value_error(e.what());
  }
  trials = c.trials;  // trial_seeds: their number
  const std::vector<int> traced = trace_indices(trace, trials);
  std::vector<int> all(static_cast<std::size_t>(trials));
  for (int i = 0; i < trials; ++i) all[static_cast<std::size_t>(i)] = i;
  std::vector<std::string> rows(all.size());
  std::map<int, std::unique_ptr<hp::TraceCollector>> traces;
  for (int i : traced) traces[i] = std::make_unique<hp::TraceCollector>();
  std::atomic<bool> stop{false};
  hp::Progress count;
  count.total = trials;
  hl::RunOptions ro;
  ro.threads = threads;
  ro.cancel = &stop;
  ro.snapshot_now = &stop;
  std::vector<hl::PolicyRecord> policies(all.size());
  if (!policy.is_none()) ro.on_policy = [&policies](const hl::PolicyRecord& r) { policies[static_cast<std::size_t>(r.learner)] = r; };
  if (!traces.empty())
    ro.trace_sink = [&traces](int i) -> hl::TraceSink* {
      auto it = traces.find(i);
      return it == traces.end() ? nullptr : it->second.get();
    };
  auto work = [&] {
    hl::run_learners(c, all, ro, [&](int i, const std::string& row, const hl::LaneResult&) {
      rows[static_cast<std::size_t>(i)] = row;
      ++count.done;
    });
  };
  const auto columns = hl::results_columns(c.coord_names, c.wall_time);
  auto finished = [&] {
    std::vector<std::string> done;
    for (const auto& r : rows)
      if (!r.empty()) done.push_back(r);
    return finish(hp::rows_to_array(columns, done), frame);
  };
  try {
    hp::run_interruptible(work, stop, count, progress, "train");
  } catch (const py::error_already_set& e) {
    if (!is_keyboard_interrupt(e)) throw;
    raise_interrupted("train: interrupted; " + std::to_string(count.done.load()) + " of " + std::to_string(trials) +
                          " learners finished (in .results)",
                      finished(), py::none());
  } catch (const hl::ValidationError& e) {
    throw py::value_error(e.what());
  }
  py::object results = finished();
  if (!policy.is_none()) {
    std::vector<hl::PolicyRecord> kept;
    for (hl::PolicyRecord& r : policies)
      if (r.policy.eta > 0) kept.push_back(std::move(r));
    try {
      hl::write_policies(py::str(py::module_::import("os").attr("fspath")(policy)), kept);
    } catch (const hl::ValidationError& e) {
      throw py::value_error("policy: " + std::string(e.what()));
    }
  }
  if (traced.empty()) return results;
  if (py::isinstance<py::int_>(trace)) return py::make_tuple(results, traces.begin()->second->to_array());
  py::dict d;
  for (const auto& [i, t] : traces) d[py::int_(i)] = t->to_array();
  return py::make_tuple(results, d);
}

hl::SweepConfig parse_config(const py::object& config) {
  try {
    if (py::isinstance<py::dict>(config)) {
      std::ostringstream text;
      text << hp::to_toml(config.cast<py::dict>());
      return hl::parse_sweep_config_text(text.str(), "<dict>");
    }
    return hl::parse_sweep_config(py::str(py::module_::import("os").attr("fspath")(config)));
  } catch (const hl::ValidationError& e) {
    throw py::value_error(e.what());
  }
}

py::object read_rows(const hl::SweepConfig& c, const std::string& dir, bool frame) {
  const hl::ResultsTable t = hl::read_results(dir + "/results.csv", hl::results_header(c.coord_names, c.wall_time),
                                              c.learner_count(), false);
  std::vector<std::string> rows;
  for (const auto& [i, row] : t.rows) rows.push_back(row);
  return finish(hp::rows_to_array(hl::results_columns(c.coord_names, c.wall_time), rows), frame);
}

py::object sweep(const py::object& config, const py::object& out, bool resume, int threads, bool frame,
                 const py::object& progress) {
  const hl::SweepConfig c = parse_config(config);
  hl::SweepOptions so;
  so.out_dir = out.is_none() ? py::str(py::module_::import("tempfile").attr("mkdtemp")("", "hybridlearn-sweep-")).cast<std::string>()
                             : py::str(py::module_::import("os").attr("fspath")(out)).cast<std::string>();
  so.resume = resume;
  so.threads = threads;
  std::atomic<bool> stop{false};
  so.cancel = &stop;
  so.snapshot_now = &stop;  // Ctrl-C: the running batches are snapshotted, so resume=True goes on from them
  hp::Progress count;
  count.total = c.learner_count();
  so.progress = [&count](const hl::SweepProgress& p) { count.done = p.done; };
  hl::SweepSummary s;
  try {
    hp::run_interruptible([&] { s = hl::run_sweep(c, so); }, stop, count, progress, "sweep");
  } catch (const py::error_already_set& e) {
    if (!is_keyboard_interrupt(e)) throw;
    py::object rows = py::none();  // none yet when Ctrl-C came before the sweep wrote its files
    try {
      rows = read_rows(c, so.out_dir, frame);
    } catch (const hl::Error&) {
    }
    raise_interrupted("sweep: interrupted; the finished rows are in " + so.out_dir + "/results.csv (resume=True goes on)",
                      rows, py::str(so.out_dir));
  } catch (const hl::ValidationError& e) {
    throw py::value_error(e.what());
  }
  py::object rows = read_rows(c, s.dir, frame);
  // A temporary directory of a finished sweep holds nothing the rows do not: gone. (An interrupted
  // one stays, named in the error, for resume=True.)
  if (out.is_none()) py::module_::import("shutil").attr("rmtree")(so.out_dir);
  return rows;
}

// simulate(): the segment ends of a replayed controller sequence as numpy arrays.
// A replay key's value: a list of numbers is a list key; a bool, int, float or str a system key.
void add_replay_key(hl::ReplaySetup& s, const std::string& key, const py::handle& v) {
  if (py::isinstance<py::bool_>(v)) s.keys[key] = v.cast<bool>();
  else if (py::isinstance<py::int_>(v)) s.keys[key] = v.cast<std::int64_t>();
  else if (py::isinstance<py::float_>(v)) s.keys[key] = v.cast<double>();
  else if (py::isinstance<py::str>(v)) s.keys[key] = v.cast<std::string>();
  else s.lists[key] = v.cast<std::vector<double>>();
}

py::dict simulate(const std::string& system, const py::object& controls, const std::string& integrator, double rtol,
                  double atol, const std::vector<double>& offsets, const py::kwargs& keys) {
  hl::ReplaySetup s;
  s.system = system;
  s.integrator = hl::IntegratorSpec{integrator, rtol, atol};
  s.offsets = offsets;
  for (const auto& [k, v] : keys) {
    const std::string key = k.cast<std::string>();
    try {
      add_replay_key(s, key, v);
    } catch (const py::cast_error&) {
      throw py::value_error(key + ": expected a number, a string or a list of numbers");
    }
  }
  auto a = py::array_t<double, py::array::forcecast>::ensure(controls);
  if (!a || a.ndim() != 2) throw py::value_error("controls: expected a 2-D array (segments, inputs)");
  for (py::ssize_t r = 0; r < a.shape(0); ++r) {
    std::vector<double> row;
    for (py::ssize_t j = 0; j < a.shape(1); ++j) row.push_back(a.at(r, j));
    s.controls.push_back(std::move(row));
  }
  hl::SegmentEnds e;
  try {
    py::gil_scoped_release release;
    e = hl::replay_controls(s);
  } catch (const hl::ValidationError& err) {
    throw py::value_error(err.what());
  }
  const auto n = static_cast<py::ssize_t>(e.t.size()), w = static_cast<py::ssize_t>(e.n_internal + e.n_external);
  py::dict d;
  d["t"] = py::array_t<double>(n, e.t.data());
  d["x_I"] = py::array_t<double>({n, static_cast<py::ssize_t>(e.n_internal)}, {w * 8, py::ssize_t{8}}, e.x.data());
  d["x_E"] = py::array_t<double>({n, static_cast<py::ssize_t>(e.n_external)}, {w * 8, py::ssize_t{8}}, e.x.data() + e.n_internal);
  d["failure"] = e.failure.empty() ? py::object(py::none()) : py::object(py::str(e.failure));
  return d;
}

// fly_policy(): a policy file's learner flown greedily, sampled at fps (sweep/policy_file.hpp).
py::object fly_policy(const py::object& path, int learner, long hits, double fps, bool frame) {
  hl::PolicyFlight f;
  try {
    const std::vector<hl::PolicyRecord> all = hl::read_policies(py::str(py::module_::import("os").attr("fspath")(path)), "policy");
    const hl::PolicyRecord* rec = nullptr;
    for (const hl::PolicyRecord& r : all)
      if (r.learner == learner) rec = &r;
    if (!rec) throw hl::ValidationError("learner", "the file holds no learner " + std::to_string(learner));
    py::gil_scoped_release release;
    f = hl::fly_policy(*rec, hl::FlightOptions{hits, fps});
  } catch (const hl::ValidationError& e) {
    throw py::value_error(e.what());
  }
  const auto n = static_cast<py::ssize_t>(f.t.size()), w = static_cast<py::ssize_t>(f.columns.size());
  const auto h = static_cast<py::ssize_t>(f.hit_t.size());
  py::dict d;
  d["t"] = py::array_t<double>(n, f.t.data());
  d["segment"] = py::array_t<int>(n, f.segment.data());
  d["boundary"] = py::array_t<int>(n, f.boundary.data());
  d["controller"] = py::array_t<int>(n, f.controller.data());
  d["x"] = py::array_t<double>({n, w}, f.x.data());
  d["columns"] = f.columns;
  d["hit_t"] = py::array_t<double>(h, f.hit_t.data());
  d["hit_x"] = py::array_t<double>({h, w}, f.hit_x.data());
  d["rate"] = f.rate;
  d["failure"] = f.failure.empty() ? py::object(py::none()) : py::object(py::str(f.failure));
  if (!frame) return d;
  py::dict cols;
  cols["t"] = d["t"];
  cols["segment"] = d["segment"];
  cols["boundary"] = d["boundary"];
  cols["controller"] = d["controller"];
  for (py::ssize_t c = 0; c < w; ++c) {
    std::vector<double> col;
    for (py::ssize_t r = 0; r < n; ++r) col.push_back(f.x[static_cast<std::size_t>(r * w + c)]);
    cols[py::str(f.columns[static_cast<std::size_t>(c)])] = py::array_t<double>(n, col.data());
  }
  return py::module_::import("pandas").attr("DataFrame")(cols);
}

// problem(): learner `seed`'s world as a registered system draws it (controllers, boundaries,
// initial state, parameters), as the dict a Python system's problem() returns.
py::dict problem(const std::string& system, unsigned long long seed, const py::kwargs& keys) {
  try {
    const hl::SystemDescriptor& d = hl::find_system(system);
    std::map<std::string, hl::KeyValue> given;
    for (const auto& [k, v] : keys) {
      const std::string key = py::str(k);
      const hl::KeySpec* spec = hl::find_key(d.keys, key);
      if (!spec) throw hl::ValidationError(key, "unknown key for system '" + system + "' (expected one of " + hl::key_names(d.keys) + ")");
      given[key] = hp::key_value(*spec, v);
    }
    hl::SystemCache cache;
    const hl::SystemBuild b = d.build(hl::SystemKeys(d, given), cache);
    hl::LearningProblem p;
    {
      py::gil_scoped_release release;  // a Python system's problem() takes the GIL itself
      p = b.make_problem(seed);
    }
    return hp::problem_to_dict(p);
  } catch (const hl::ValidationError& e) {
    throw py::value_error(e.what());
  }
}

// _time_flow(): seconds per right-hand side of a registered system over `lanes` lanes, timed on a
// C++ thread without the GIL as training calls it (a Python system takes the GIL per call).
// The median of `repeats` runs of `calls` calls; bench/python_rhs.py tabulates it.
double time_flow(const std::string& system, int lanes, int calls, int repeats) {
  if (lanes < 1 || calls < 1 || repeats < 1) throw py::value_error("lanes, calls and repeats must be >= 1");
  hl::SystemCache cache;
  const hl::SystemDescriptor& d = hl::find_system(system);
  const hl::SystemBuild b = d.build(hl::SystemKeys(d, {}), cache);
  const hl::HybridSystem& sys = *b.system;
  const auto L = static_cast<std::size_t>(lanes);
  std::vector<double> x(static_cast<std::size_t>(sys.n_ode()) * L), u(static_cast<std::size_t>(sys.n_input()) * L),
      p(static_cast<std::size_t>(sys.n_params()) * L, 1.0), dx(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = 0.5 * std::sin(0.37 * static_cast<double>(i));
  for (std::size_t i = 0; i < u.size(); ++i) u[i] = std::cos(0.11 * static_cast<double>(i));
  std::vector<double> per_call;
  {
    py::gil_scoped_release release;
    std::async(std::launch::async, [&] {
      for (int r = 0; r < repeats; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        for (int c = 0; c < calls; ++c) sys.flow(lanes, lanes, x.data(), u.data(), p.empty() ? nullptr : p.data(), dx.data());
        per_call.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / calls);
      }
    }).get();
  }
  std::sort(per_call.begin(), per_call.end());
  return per_call[per_call.size() / 2];
}

// help(train): every key of the schema with its default, generated from it.
std::string train_doc() {
  std::string d =
      "train(system='brockett', trials=1, seed=1, threads=0, batch=8, frame=False, trace=None, progress=None,\n"
      "      policy=None, trial_seeds=None, **keys)\n\n"
      "Learns `trials` learners (as `hybridlearn train`) and returns their results.csv rows as a numpy\n"
      "structured array (a pandas DataFrame with frame=True). trace=i (or a list): also learner i's\n"
      "trace (the columns of train --trace), returned as (results, trace) (or (results, {i: trace})).\n"
      "progress: None (a bar on stderr in a terminal or notebook), False, or a callable(done, total).\n"
      "policy=PATH: also write every learner's final policy there (fly_policy() flies it).\n"
      "Trial i learns with seed derive_seed(seed, i), whatever `trials` is; trial_seeds=[s, ...] runs\n"
      "learners with exactly those seeds instead (a results row's seed column reruns that row).\n"
      "Ctrl-C raises hybridlearn.Interrupted (a KeyboardInterrupt) whose .results holds the finished\n"
      "learners. Keys are those of docs/sweeps.md:\n";
  auto section = [&d](const std::string& title, const std::vector<hl::KeySpec>& keys) {
    d += "\n" + title + ":\n";
    for (const auto& k : keys)
      d += "  " + k.name + " = " + (k.default_text.empty() && k.default_value ? hl::to_string(*k.default_value) : k.default_text) +
           "  -- " + k.doc + "\n";
  };
  for (const auto& s : hl::system_registry())
    if (!s.keys.empty()) section("system '" + s.name + "'", s.keys);
  section("learner", hl::learner_key_specs());
  section("integrator (integrator=NAME)", hl::integrator_keys());
  return d + "\nA bad key or value raises ValueError naming the key; a value of the wrong type, TypeError.\n";
}

// The rows train() and sweep() return: a numpy structured array that prints as a table.
const char* const kResultsSource = R"(
import numpy as _np
class Results(_np.ndarray):
    """results.csv rows as a numpy structured array (a pandas DataFrame: pandas.DataFrame(r)).
    Prints as a table; indexing, fields and numpy functions work as on any structured array."""
    def _table(self, limit=20):
        names = self.dtype.names
        rows = self.reshape(-1)
        shown = list(rows[:limit]) if len(rows) > limit else list(rows)
        def cell(v):
            if isinstance(v, (float, _np.floating)):
                return "nan" if v != v else "%.6g" % v
            if isinstance(v, bytes):
                return v.decode()
            return str(v)
        cells = [[cell(r[n]) for n in names] for r in shown]
        widths = [max([len(n)] + [len(c[i]) for c in cells]) for i, n in enumerate(names)]
        lines = ["  ".join(n.rjust(w) for n, w in zip(names, widths))]
        lines += ["  ".join(c.rjust(w) for c, w in zip(row, widths)) for row in cells]
        if len(rows) > limit:
            lines.append("... %d rows in all" % len(rows))
        return "\n".join(lines)
    def __repr__(self):
        if self.dtype.names is None or self.ndim != 1:
            return repr(self.view(_np.ndarray))
        return "hybridlearn.Results: %d rows\n%s" % (len(self), self._table())
    def __str__(self):
        if self.dtype.names is None or self.ndim != 1:
            return str(self.view(_np.ndarray))
        return self._table()
)";

const char* const kInterruptedSource = R"(
class Interrupted(KeyboardInterrupt):
    """Ctrl-C during train() or sweep(). .results: the finished learners' rows (as train() returns
    them); .out: the sweep directory (sweep() only; resume=True goes on from it)."""
    def __init__(self, message, results=None, out=None):
        super().__init__(message)
        self.results = results
        self.out = out
)";

}  // namespace

PYBIND11_MODULE(hybridlearn, m) {
  m.doc() = "hybridlearn: the batched trainer of O'Flaherty & Egerstedt, 'Low-Dimensional Learning for Complex Robots'";
  py::exec(kInterruptedSource, m.attr("__dict__"));
  py::exec(hp::kSystemClassSource, m.attr("__dict__"));
  py::exec(kResultsSource, m.attr("__dict__"));
  m.attr("Results").attr("__module__") = "hybridlearn";
  m.attr("Interrupted").attr("__module__") = "hybridlearn";
  m.attr("System").attr("__module__") = "hybridlearn";
  m.def("train", &train, py::arg("system") = "brockett", py::arg("trials") = 1, py::arg("seed") = 1, py::arg("threads") = 0,
        py::arg("batch") = 8, py::arg("frame") = false, py::arg("trace") = py::none(), py::arg("progress") = py::none(),
        py::arg("policy") = py::none(), py::arg("trial_seeds") = py::none(), train_doc().c_str());
  m.def("fly_policy", &fly_policy, py::arg("policy"), py::arg("learner") = 0, py::arg("hits") = 100, py::arg("fps") = 30.0,
        py::arg("frame") = false,
        "fly_policy(policy, learner=0, hits=100, fps=30, frame=False)\n\n"
        "Flies learner `learner` of a policy file (train(policy=PATH), hybridlearn train --policy) greedily\n"
        "from its problem's start for `hits` boundary hits, as `hybridlearn simulate --policy` does, and\n"
        "returns {'t', 'segment', 'boundary', 'controller' (frames,), 'x' (frames, columns), 'columns',\n"
        "'hit_t' (hits+1,), 'hit_x' (hits+1, columns), 'rate', 'failure'}: frames at t = f / fps; with\n"
        "frame=True a DataFrame of the frames (columns t, segment, boundary, controller, x_I1.., x_E1.., r).");
  m.def("sweep", &sweep, py::arg("config"), py::arg("out") = py::none(), py::arg("resume") = false, py::arg("threads") = 0,
        py::arg("frame") = false, py::arg("progress") = py::none(),
        "sweep(config, out=None, resume=False, threads=0, frame=False, progress=None)\n\n"
        "Runs a sweep (a TOML path, or a dict of the same tables) into `out` (a new temporary directory\n"
        "when None) as `hybridlearn sweep` does, and returns its results.csv rows as train() does.\n"
        "Ctrl-C snapshots the running batches and raises hybridlearn.Interrupted (.results, .out).");
  m.def("simulate", &simulate, py::arg("system") = "serpent", py::arg("controls"), py::arg("integrator") = "cvode",
        py::arg("rtol") = 1e-10, py::arg("atol") = 1e-12, py::arg("offsets") = std::vector<double>{},
        "simulate(system='serpent', controls, integrator='cvode', rtol=1e-10, atol=1e-12, offsets=[], **keys)\n\n"
        "Replays controls (segments x inputs), one row per segment, as `hybridlearn simulate` does, and\n"
        "returns the segment ends: {'t': (S+1,), 'x_I': (S+1, n_I), 'x_E': (S+1, n_E), 'failure': None or str}\n"
        "(row 0 is the start). keys: the system's replay keys (`hybridlearn simulate --help`), e.g. for the\n"
        "serpent links=15, drag='componentwise', length=[...], mass=[...], coeff=[...].");
  m.def("problem", &problem, py::arg("system"), py::arg("seed"),
        "problem(system, seed, **system_keys) -> dict\n\n"
        "Learner world `seed` of a registered system: controllers, normals, centre, offsets, offset_min,\n"
        "offset_max, initial_state, params (the dict a Python system's problem() returns).");
  m.def("register_system", &hp::register_python_system, py::arg("system"), py::arg("replace") = false,
        "register_system(system, replace=False)\n\n"
        "Adds a system defined in Python (a hybridlearn.System; see help(hybridlearn.System)), so that\n"
        "train(system=name) and sweep configs name it. replace=True replaces one registered before.");
  m.def("_time_flow", &time_flow, py::arg("system"), py::arg("lanes"), py::arg("calls"), py::arg("repeats") = 5,
        "Seconds per right-hand side call of a registered system over `lanes` lanes (median of `repeats`).");
  m.def("derive_seed", [](const py::int_& base, const py::int_& index) { return hl::derive_seed(seed_of(base), seed_of(index)); },
        py::arg("base"), py::arg("index"),
        "derive_seed(base, index): the seed of learner `index` of a sweep with seed `base` (seed scheme per_trial).");
  m.def("systems", [] {
    std::vector<std::string> v;
    for (const auto& s : hl::system_registry()) v.push_back(s.name);
    return v;
  }, "The registered systems' names.");
}
