#include "hybridlearn/sweep/config.hpp"

#include <algorithm>
#include <cinttypes>
#include <climits>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/core/rng.hpp"
#include "hybridlearn/systems/brockett.hpp"
#include "hybridlearn/systems/scooter.hpp"
#include "hybridlearn/systems/serpent.hpp"

namespace hybridlearn {
namespace {

enum class Kind { integer, real, boolean, string };

const char* kind_name(Kind k) {
  switch (k) {
    case Kind::integer: return "an integer";
    case Kind::real: return "a number";
    case Kind::boolean: return "true or false";
    case Kind::string: return "a string";
  }
  return "?";
}

struct KeySpec {
  const char* key;
  Kind kind;
};

// ---- the systems a sweep can name -------------------------------------------------------------

struct SystemBuild {
  std::shared_ptr<const HybridSystem> system;
  std::function<LearningProblem(std::uint64_t)> make_problem;
  std::string shape_key;
  std::string default_integrator;
  LearnerParams defaults;  // the system's learner defaults (before [learner] keys apply)
};

// Typed reads of a point's settings; every value was type-checked against the system's KeySpecs.
// Learners can share a batch only if they share the system object, so equal systems are built once.
using SystemCache = std::map<std::string, std::shared_ptr<const HybridSystem>>;

template <class S, class... Args>
std::shared_ptr<const S> cached(SystemCache& cache, const std::string& key, Args&&... args) {
  auto& slot = cache[key];
  if (!slot) slot = std::make_shared<const S>(std::forward<Args>(args)...);
  return std::static_pointer_cast<const S>(slot);
}

struct Reader {
  const Settings& s;
  std::string section;
  SystemCache* cache = nullptr;
  const SweepLimits* limits = nullptr;
  bool has(const char* k) const { return s.count(section + "." + k) > 0; }
  const ConfigValue& at(const char* k) const { return s.at(section + "." + k).value; }
  std::int64_t integer(const char* k, std::int64_t def) const { return has(k) ? std::get<std::int64_t>(at(k)) : def; }
  double real(const char* k, double def) const {
    if (!has(k)) return def;
    const auto& v = at(k);
    return std::holds_alternative<double>(v) ? std::get<double>(v) : static_cast<double>(std::get<std::int64_t>(v));
  }
  void check_size(const char* k, int v, int max) const {
    if (v > max)
      throw ValidationError(k, "at most " + std::to_string(max) + " in a sweep (SweepLimits), got " + std::to_string(v));
  }
  bool boolean(const char* k, bool def) const { return has(k) ? std::get<bool>(at(k)) : def; }
  std::string string(const char* k, const std::string& def) const { return has(k) ? std::get<std::string>(at(k)) : def; }
};

int to_int(std::int64_t v, const char* key) {
  if (v < INT_MIN || v > INT_MAX) throw ValidationError(key, "integer out of range, got " + std::to_string(v));
  return static_cast<int>(v);
}

SystemBuild build_brockett(const Reader& r) {
  BrockettSetup setup;
  setup.boundaries = to_int(r.integer("boundaries", 4), "boundaries");
  setup.controllers = to_int(r.integer("controllers", 32), "controllers");
  r.check_size("boundaries", setup.boundaries, r.limits->max_boundaries);
  r.check_size("controllers", setup.controllers, r.limits->max_controllers);
  setup.offset_min = r.real("offset_min", setup.offset_min);
  setup.offset_max = r.real("offset_max", setup.offset_max);
  auto sys = cached<BrockettSystem>(*r.cache, "brockett");
  SystemBuild b;
  b.system = sys;
  b.make_problem = [setup, sys](std::uint64_t seed) { return make_brockett_problem(setup, seed, sys); };
  b.shape_key = "brockett/" + std::to_string(setup.boundaries) + "/" + std::to_string(setup.controllers);
  b.default_integrator = "analytic";
  return b;
}

SystemBuild build_serpent(const Reader& r) {
  SerpentSetup setup;
  setup.links = to_int(r.integer("links", 15), "links");
  setup.controllers = to_int(r.integer("controllers", 21 * static_cast<std::int64_t>(setup.links)), "controllers");
  setup.offset_min_fraction = r.real("offset_min_fraction", setup.offset_min_fraction);
  setup.random_offsets = r.boolean("random_offsets", setup.random_offsets);
  if (setup.links < 1) throw ValidationError("links", "must be >= 1, got " + std::to_string(setup.links));
  r.check_size("links", setup.links, r.limits->max_links);
  r.check_size("controllers", setup.controllers, r.limits->max_controllers);
  const auto uniform = [&](const char* key, double def) {
    const double v = r.real(key, def);
    return Eigen::VectorXd::Constant(setup.links, v);
  };
  setup.length = uniform("length", 1.0);
  setup.mass = uniform("mass", 1.0);
  setup.drag_coeff = uniform("drag_coeff", 1.0);
  const std::string drag = r.string("drag", "componentwise");
  kernels::SerpentDrag reading;
  try {
    reading = parse_serpent_drag(drag);
  } catch (const ValidationError& e) {
    throw ValidationError("drag", e.reason());
  }
  auto sys = cached<SerpentSystem>(*r.cache, "serpent/" + std::to_string(setup.links) + "/" + drag, setup.links, reading);
  SystemBuild b;
  b.system = sys;
  b.make_problem = [setup, sys](std::uint64_t seed) { return make_serpent_problem(setup, seed, sys); };
  b.shape_key = "serpent/" + std::to_string(setup.links) + "/" + std::to_string(setup.controllers) + "/" + drag;
  b.default_integrator = "dopri";
  b.defaults = serpent_learner_params(LearnerParams{});
  return b;
}

SystemBuild build_scooter(const Reader& r) {
  ScooterSetup setup;
  setup.boundaries = to_int(r.integer("boundaries", setup.boundaries), "boundaries");
  const std::string dir = r.string("direction", "forward");
  if (dir != "forward" && dir != "backward")
    throw ValidationError("direction", "expected forward or backward, got '" + dir + "'");
  setup.direction = dir == "forward" ? +1 : -1;
  setup.servo_rate = r.real("servo_rate", setup.servo_rate);
  setup.offset_min_fraction = r.real("offset_min_fraction", setup.offset_min_fraction);
  setup.random_offsets = r.boolean("random_offsets", setup.random_offsets);
  r.check_size("boundaries", setup.boundaries, r.limits->max_boundaries);
  auto sys = cached<ScooterSystem>(*r.cache, "scooter/" + dir, ScooterParams{}, setup.direction);
  SystemBuild b;
  b.system = sys;
  b.make_problem = [setup, sys](std::uint64_t seed) { return make_scooter_problem(setup, seed, sys); };
  b.shape_key = "scooter/" + dir + "/" + std::to_string(setup.boundaries);
  b.default_integrator = "dopri";
  // The scooter's rates are ~0.01 m/s: its thresholds are the paper's read in cm/s (docs/systems.md).
  b.defaults = scooter_learner_params(LearnerParams{});
  return b;
}

struct SystemEntry {
  const char* name;
  std::vector<KeySpec> keys;
  SystemBuild (*build)(const Reader&);
};

const std::vector<SystemEntry>& systems() {
  static const std::vector<SystemEntry> list = {
      {"brockett",
       {{"boundaries", Kind::integer}, {"controllers", Kind::integer}, {"offset_min", Kind::real},
        {"offset_max", Kind::real}},
       build_brockett},
      {"serpent",
       {{"links", Kind::integer}, {"controllers", Kind::integer}, {"drag", Kind::string},
        {"offset_min_fraction", Kind::real}, {"random_offsets", Kind::boolean}, {"length", Kind::real},
        {"mass", Kind::real}, {"drag_coeff", Kind::real}},
       build_serpent},
      {"scooter",
       {{"boundaries", Kind::integer}, {"direction", Kind::string}, {"servo_rate", Kind::real},
        {"offset_min_fraction", Kind::real}, {"random_offsets", Kind::boolean}},
       build_scooter},
  };
  return list;
}

// ---- the fixed sections -----------------------------------------------------------------------

const std::vector<KeySpec> kLearnerKeys = {
    {"mode", Kind::string},          {"exploration", Kind::string},     {"boundary_step", Kind::string},
    {"reward", Kind::string},        {"alpha", Kind::real},             {"gamma", Kind::real},
    {"c", Kind::real},               {"delta_p", Kind::real},           {"sigma_n2", Kind::integer},
    {"sigma_th2", Kind::real},       {"sigma_inf2", Kind::real},        {"converge_window", Kind::integer},
    {"max_cycle_period", Kind::integer}, {"max_hits", Kind::integer},   {"post_convergence_hits", Kind::integer},
    {"eval_burn_in_hits", Kind::integer}, {"eval_hits", Kind::integer}, {"corner_eps", Kind::real},
    {"max_segment_time", Kind::real},
    {"alpha_decay", Kind::real},  // beyond the paper: per-pair decaying learning rate (docs/algorithm.md)
    // Cycle tuning (modes oriented / adaptive; docs/algorithm.md "Beyond the paper").
    {"tune_offsets", Kind::boolean},     {"learn_orientation", Kind::boolean}, {"learn_controllers", Kind::boolean},
    {"tune_after_hits", Kind::integer},  {"tune_step", Kind::real},         {"tune_max_step", Kind::real},
    {"tune_min_step", Kind::real},       {"tune_settle_cycles", Kind::integer}, {"tune_measure_cycles", Kind::integer},
    {"tune_contraction", Kind::real},
};
const std::vector<KeySpec> kIntegratorKeys = {{"name", Kind::string}, {"rtol", Kind::real}, {"atol", Kind::real}};
const std::vector<KeySpec> kRootKeys = {{"name", Kind::string}, {"seed", Kind::integer}, {"trials", Kind::integer},
                                        {"seeds", Kind::string}, {"batch", Kind::integer}};

std::string list_keys(const std::vector<KeySpec>& keys) {
  std::string s;
  for (const auto& k : keys) s += (s.empty() ? "" : ", ") + std::string(k.key);
  return s;
}

const KeySpec* find_key(const std::vector<KeySpec>& keys, const std::string& k) {
  for (const auto& spec : keys)
    if (k == spec.key) return &spec;
  return nullptr;
}

class Parser {
 public:
  Parser(std::string file, SweepLimits limits) : file_(std::move(file)), limits_(limits) {}

  [[noreturn]] void fail(int line, const std::string& key, const std::string& reason) const {
    throw ConfigError(line > 0 ? file_ + ":" + std::to_string(line) + ": " + key : file_ + ": " + key, reason);
  }

  static int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

  // A scalar TOML node as a ConfigValue of the wanted kind (integers are accepted as numbers).
  ConfigValue scalar(const toml::node& n, Kind kind, const std::string& key) const {
    const int line = line_of(n);
    switch (kind) {
      case Kind::integer:
        if (auto v = n.as_integer()) return v->get();
        break;
      case Kind::real:
        if (auto v = n.as_floating_point()) return v->get();
        if (auto v = n.as_integer()) return static_cast<double>(v->get());
        break;
      case Kind::boolean:
        if (auto v = n.as_boolean()) return v->get();
        break;
      case Kind::string:
        if (auto v = n.as_string()) return v->get();
        break;
    }
    fail(line, key, std::string("expected ") + kind_name(kind) + ", got " + type_name(n));
  }

  static std::string type_name(const toml::node& n) {
    switch (n.type()) {
      case toml::node_type::string: return "a string";
      case toml::node_type::integer: return "an integer";
      case toml::node_type::floating_point: return "a floating-point number";
      case toml::node_type::boolean: return "a boolean";
      case toml::node_type::array: return "an array";
      case toml::node_type::table: return "a table";
      default: return "a date/time";
    }
  }

  // system.* keys are checked once the system's name is known (it can be a grid axis).
  Kind kind_of_path(const std::string& path, int line) const {
    const auto dot = path.find('.');
    if (dot == std::string::npos) fail(line, path, "a grid key must be 'section.key' (system., learner. or integrator.)");
    const std::string sec = path.substr(0, dot), key = path.substr(dot + 1);
    if (sec == "learner") {
      if (auto* k = find_key(kLearnerKeys, key)) return k->kind;
      fail(line, path, "unknown learner key (expected one of " + list_keys(kLearnerKeys) + ")");
    }
    if (sec == "integrator") {
      if (auto* k = find_key(kIntegratorKeys, key)) return k->kind;
      fail(line, path, "unknown integrator key (expected one of " + list_keys(kIntegratorKeys) + ")");
    }
    if (sec == "system") {
      if (key == "name") return Kind::string;
      for (const auto& e : systems())
        if (auto* k = find_key(e.keys, key)) return k->kind;
      fail(line, path, "unknown system key");
    }
    fail(line, path, "unknown section '" + sec + "' (grid keys start with system., learner. or integrator.)");
  }

  void section(const toml::node& node, const std::string& sec, const std::vector<KeySpec>* keys, Settings& out) {
    const toml::table* t = node.as_table();
    if (!t) fail(line_of(node), sec, "expected a table [" + sec + "], got " + type_name(node));
    for (auto&& [k, v] : *t) {
      const std::string key(k.str()), path = sec + "." + key;
      Kind kind;
      if (keys) {
        const KeySpec* spec = find_key(*keys, key);
        if (!spec) fail(line_of(v), path, "unknown key (expected one of " + list_keys(*keys) + ")");
        kind = spec->kind;
      } else {
        kind = kind_of_path(path, line_of(v));
      }
      out[path] = Setting{scalar(v, kind, path), line_of(v)};
    }
  }

  SweepConfig parse(const toml::table& root) {
    SweepConfig c;
    c.file = file_;
    Settings base;
    struct Axis {
      std::string name;
      int line, column;
      std::vector<Settings> values;  // each: the key paths it sets
      std::vector<std::pair<std::pair<int, int>, std::string>> paths;  // (line, column) -> key path, as written
    };
    std::vector<Axis> axes;
    for (auto&& [k, v] : root) {
      const std::string key(k.str());
      const int line = line_of(v);
      if (key == "system" || key == "learner" || key == "integrator") {
        section(v, key, key == "learner" ? &kLearnerKeys : key == "integrator" ? &kIntegratorKeys : nullptr, base);
      } else if (key == "output") {
        const toml::table* t = v.as_table();
        if (!t) fail(line, key, "expected a table [output], got " + type_name(v));
        for (auto&& [ok, ov] : *t) {
          const std::string okey(ok.str());
          if (okey == "wall_time") {
            c.wall_time = std::get<bool>(scalar(ov, Kind::boolean, "output.wall_time"));
          } else if (okey == "traces") {
            const toml::array* a = ov.as_array();
            if (!a) fail(line_of(ov), "output.traces", "expected an array of learner indices, got " + type_name(ov));
            for (const toml::node& e : *a) {
              const auto idx = std::get<std::int64_t>(scalar(e, Kind::integer, "output.traces"));
              if (idx < 0 || idx > INT_MAX) fail(line_of(e), "output.traces", "learner index must be >= 0");
              c.traces.push_back(static_cast<int>(idx));
            }
          } else {
            fail(line_of(ov), "output." + okey, "unknown key (expected one of traces, wall_time)");
          }
        }
      } else if (key == "grid") {
        const toml::table* t = v.as_table();
        if (!t) fail(line, key, "expected a table [grid], got " + type_name(v));
        for (auto&& [gk, gv] : *t) {
          Axis axis{std::string(gk.str()), line_of(gv), static_cast<int>(gk.source().begin.column), {}, {}};
          const toml::array* a = gv.as_array();
          if (!a || a->empty())
            fail(axis.line, "grid." + axis.name, "expected a non-empty array of values or of inline tables");
          for (const toml::node& e : *a) {
            Settings s;
            if (const toml::table* et = e.as_table()) {
              if (et->empty()) fail(line_of(e), "grid." + axis.name, "empty table in a grid axis");
              for (auto&& [ek, ev] : *et) {
                const std::string path(ek.str());
                s[path] = Setting{scalar(ev, kind_of_path(path, line_of(ev)), path), line_of(ev)};
                axis.paths.push_back({{line_of(ev), static_cast<int>(ek.source().begin.column)}, path});
              }
            } else {
              s[axis.name] = Setting{scalar(e, kind_of_path(axis.name, line_of(e)), axis.name), line_of(e)};
              axis.paths.push_back({{axis.line, axis.column}, axis.name});
            }
            axis.values.push_back(std::move(s));
          }
          axes.push_back(std::move(axis));
        }
      } else if (const KeySpec* spec = find_key(kRootKeys, key)) {
        const ConfigValue val = scalar(v, spec->kind, key);
        if (key == "name") {
          c.name = std::get<std::string>(val);
        } else if (key == "seed") {
          const auto s = std::get<std::int64_t>(val);
          if (s < 0) fail(line, key, "must be >= 0, got " + std::to_string(s));
          c.seed = static_cast<std::uint64_t>(s);
        } else if (key == "trials") {
          const auto n = std::get<std::int64_t>(val);
          if (n < 1 || n > 10000000) fail(line, key, "must be in [1, 10000000], got " + std::to_string(n));
          c.trials = static_cast<int>(n);
        } else if (key == "batch") {
          const auto n = std::get<std::int64_t>(val);
          if (n < 1 || n > 4096) fail(line, key, "must be in [1, 4096], got " + std::to_string(n));
          c.batch = static_cast<int>(n);
        } else if (key == "seeds") {
          const auto& s = std::get<std::string>(val);
          if (s == "per-trial") c.seeds = SeedScheme::per_trial;
          else if (s == "per-learner") c.seeds = SeedScheme::per_learner;
          else fail(line, key, "unknown scheme '" + s + "' (expected per-trial or per-learner)");
        }
      } else if (v.is_table()) {
        fail(line, key, "unknown table (expected [system], [learner], [integrator], [output] or [grid])");
      } else {
        fail(line, key, "unknown key (expected one of " + list_keys(kRootKeys) +
                            " or the tables [system], [learner], [integrator], [output], [grid])");
      }
    }
    if (!base.count("system.name")) fail(0, "system.name", "missing: the sweep must name a system (brockett, serpent or scooter)");

    // TOML tables iterate in key order; the grid's meaning follows the file's order instead.
    std::stable_sort(axes.begin(), axes.end(), [](const Axis& a, const Axis& b) {
      return std::pair(a.line, a.column) < std::pair(b.line, b.column);
    });
    // Coordinate columns: every key path a grid axis sets, in the order written.
    for (Axis& a : axes) {
      std::stable_sort(a.paths.begin(), a.paths.end());
      for (const auto& [pos, path] : a.paths)
        if (std::find(c.coord_names.begin(), c.coord_names.end(), path) == c.coord_names.end())
          c.coord_names.push_back(path);
    }

    // Cartesian product, first axis slowest.
    std::size_t n_points = 1;
    for (const Axis& a : axes) {
      n_points *= a.values.size();
      if (n_points > static_cast<std::size_t>(limits_.max_points))
        fail(a.line, "grid." + a.name, "the grid has more than " + std::to_string(limits_.max_points) + " points (split the sweep)");
    }
    if (n_points * static_cast<std::size_t>(c.trials) > static_cast<std::size_t>(INT_MAX))
      fail(0, "trials", "grid points x trials exceeds 2^31 learners");
    nlohmann::json jpoints = nlohmann::json::array();
    for (std::size_t p = 0; p < n_points; ++p) {
      Settings s = base;
      std::size_t rest = p;
      for (std::size_t ai = axes.size(); ai-- > 0;) {
        const Axis& a = axes[ai];
        const Settings& pick = a.values[rest % a.values.size()];
        rest /= a.values.size();
        for (const auto& [path, set] : pick) s[path] = set;
      }
      SweepPoint pt = resolve(std::move(s), c);
      for (const std::string& name : c.coord_names) {
        auto it = pt.settings.find(name);
        pt.coords.push_back(it == pt.settings.end() ? std::string() : to_string(it->second.value));
      }
      nlohmann::json jp = nlohmann::json::object();
      for (const auto& [path, set] : pt.settings) jp[path] = to_string(set.value);
      jpoints.push_back(std::move(jp));
      c.points.push_back(std::move(pt));
    }
    for (int t : c.traces)
      if (t >= c.learner_count())
        fail(0, "output.traces", "learner " + std::to_string(t) + " does not exist (the sweep has " +
                                     std::to_string(c.learner_count()) + " learners)");

    nlohmann::json j;
    j["name"] = c.name;
    j["seed"] = c.seed;
    j["trials"] = c.trials;
    j["seeds"] = c.seeds == SeedScheme::per_trial ? "per-trial" : "per-learner";
    j["coords"] = c.coord_names;
    j["points"] = std::move(jpoints);
    c.canonical_json = j.dump();
    c.config_hash = fnv1a_hex(c.canonical_json);
    return c;
  }

 private:
  int line_in(const Settings& s, const std::string& path) const {
    auto it = s.find(path);
    return it == s.end() ? 0 : it->second.line;
  }

  // Maps a library error's culprit ("--controllers", "alpha", "offset_min") to the config key.
  [[noreturn]] void rethrow(const ValidationError& e, const Settings& s, const std::string& sec) const {
    std::string k = e.culprit();
    if (k.rfind("--", 0) == 0) k = k.substr(2);
    for (char& ch : k)
      if (ch == '-') ch = '_';
    const std::string path = sec + "." + k;
    fail(line_in(s, path), path, e.reason());
  }

  SweepPoint resolve(Settings s, const SweepConfig& c) {
    SweepPoint pt;
    const std::string sys_name = std::get<std::string>(s.at("system.name").value);
    const SystemEntry* entry = nullptr;
    std::string names;
    for (const auto& e : systems()) {
      names += (names.empty() ? "" : ", ") + std::string(e.name);
      if (sys_name == e.name) entry = &e;
    }
    if (!entry) fail(line_in(s, "system.name"), "system.name", "unknown system '" + sys_name + "' (available: " + names + ")");
    for (const auto& [path, set] : s) {
      if (path.rfind("system.", 0) != 0 || path == "system.name") continue;
      const std::string key = path.substr(7);
      const KeySpec* spec = find_key(entry->keys, key);
      if (!spec)
        fail(set.line, path, "unknown key for system '" + sys_name + "' (expected one of " + list_keys(entry->keys) + ")");
      // Grid values were typed by the first system that has the key; re-check against this one.
      const bool ok = (spec->kind == Kind::integer && std::holds_alternative<std::int64_t>(set.value)) ||
                      (spec->kind == Kind::real && (std::holds_alternative<double>(set.value) ||
                                                    std::holds_alternative<std::int64_t>(set.value))) ||
                      (spec->kind == Kind::boolean && std::holds_alternative<bool>(set.value)) ||
                      (spec->kind == Kind::string && std::holds_alternative<std::string>(set.value));
      if (!ok) fail(set.line, path, std::string("expected ") + kind_name(spec->kind));
    }
    SystemBuild b;
    try {
      b = entry->build(Reader{s, "system", &cache_, &limits_});
    } catch (const ValidationError& e) {
      rethrow(e, s, "system");
    }

    // Learner: the system's defaults, then the mode, then explicit keys.
    Reader lr{s, "learner"};
    LearnerParams p = b.defaults;
    try {
      p = apply_mode(p, lr.string("mode", "value"));
      if (lr.has("exploration")) p.exploration = parse_exploration(lr.string("exploration", ""));
      if (lr.has("boundary_step")) p.step = parse_boundary_step(lr.string("boundary_step", ""));
      if (lr.has("reward")) p.reward = parse_reward(lr.string("reward", ""));
    } catch (const ValidationError& e) {
      rethrow(e, s, "learner");
    }
    const auto int_key = [&](const char* k, auto& field) {
      if (!lr.has(k)) return;
      const std::int64_t v = lr.integer(k, 0);
      using F = std::remove_reference_t<decltype(field)>;
      if (v < static_cast<std::int64_t>(std::numeric_limits<F>::min()) ||
          v > static_cast<std::int64_t>(std::numeric_limits<F>::max()))
        fail(line_in(s, std::string("learner.") + k), std::string("learner.") + k, "integer out of range");
      field = static_cast<F>(v);
    };
    p.alpha = lr.real("alpha", p.alpha);
    p.alpha_decay = lr.real("alpha_decay", p.alpha_decay);
    p.gamma = lr.real("gamma", p.gamma);
    p.c = lr.real("c", p.c);
    p.delta_p = lr.real("delta_p", p.delta_p);
    int_key("sigma_n2", p.sigma_n2);
    p.sigma_th2 = lr.real("sigma_th2", p.sigma_th2);
    p.sigma_inf2 = lr.real("sigma_inf2", p.sigma_inf2);
    int_key("converge_window", p.converge_window);
    int_key("max_cycle_period", p.max_cycle_period);
    int_key("max_hits", p.max_hits);
    int_key("post_convergence_hits", p.post_convergence_hits);
    int_key("eval_burn_in_hits", p.eval_burn_in_hits);
    int_key("eval_hits", p.eval_hits);
    p.corner_eps = lr.real("corner_eps", p.corner_eps);
    p.max_segment_time = lr.real("max_segment_time", p.max_segment_time);
    p.tune_offsets = lr.boolean("tune_offsets", p.tune_offsets);
    p.learn_orientation = lr.boolean("learn_orientation", p.learn_orientation);
    p.learn_controllers = lr.boolean("learn_controllers", p.learn_controllers);
    int_key("tune_after_hits", p.tune_after_hits);
    p.tune_step = lr.real("tune_step", p.tune_step);
    p.tune_max_step = lr.real("tune_max_step", p.tune_max_step);
    p.tune_min_step = lr.real("tune_min_step", p.tune_min_step);
    int_key("tune_settle_cycles", p.tune_settle_cycles);
    int_key("tune_measure_cycles", p.tune_measure_cycles);
    p.tune_contraction = lr.real("tune_contraction", p.tune_contraction);
    try {
      validate_params(p);
    } catch (const ValidationError& e) {
      rethrow(e, s, "learner");
    }

    Reader ir{s, "integrator"};
    pt.integrator.name = ir.string("name", b.default_integrator);
    pt.integrator.rtol = ir.real("rtol", 0.0);
    pt.integrator.atol = ir.real("atol", 0.0);
    const std::string& in = pt.integrator.name;
    if (in != "analytic" && in != "dopri" && in != "cvode")
      fail(line_in(s, "integrator.name"), "integrator.name", "unknown integrator '" + in + "' (expected analytic, dopri or cvode)");
    if (in == "analytic" && !b.system->has_closed_form())
      fail(line_in(s, "integrator.name"), "integrator.name",
           "the " + sys_name + " system has no closed-form flow (use dopri or cvode)");
    for (const char* k : {"rtol", "atol"}) {
      const double v = ir.real(k, 0.0);
      if (ir.has(k) && !(std::isfinite(v) && v > 0))
        fail(line_in(s, std::string("integrator.") + k), std::string("integrator.") + k,
             "must be finite and > 0, got " + to_string(ConfigValue{v}));
    }

    // Build the first trial's problem now: a bad set-up fails here, naming its key, not in a worker.
    LearningProblem first;
    try {
      first = b.make_problem(derive_seed(c.seed, 0));
    } catch (const ValidationError& e) {
      rethrow(e, s, "system");
    }
    // And one batch lane: the learner checks what needs both (e.g. learn_orientation on a planar system).
    try {
      LearnerBatch probe({first}, {p}, {derive_seed(c.seed, 0)});
    } catch (const ValidationError& e) {
      std::string culprit = e.culprit();
      if (culprit.rfind("learner ", 0) == 0 && culprit.find(": ") != std::string::npos)
        culprit = culprit.substr(culprit.find(": ") + 2);
      rethrow(ValidationError(culprit, e.reason()), s, "learner");
    }
    pt.system = b.system;
    pt.make_problem = b.make_problem;
    pt.params = p;
    pt.shape_key = b.shape_key;
    pt.settings = std::move(s);
    return pt;
  }

  std::string file_;
  SweepLimits limits_;
  SystemCache cache_;
};

}  // namespace

std::string to_string(const ConfigValue& v) {
  if (const auto* i = std::get_if<std::int64_t>(&v)) return std::to_string(*i);
  if (const auto* d = std::get_if<double>(&v)) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", *d);
    return buf;
  }
  if (const auto* b = std::get_if<bool>(&v)) return *b ? "true" : "false";
  return std::get<std::string>(v);
}

std::string fnv1a_hex(const std::string& bytes) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char ch : bytes) {
    h ^= ch;
    h *= 0x100000001b3ull;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016" PRIx64, h);
  return buf;
}

std::uint64_t SweepConfig::seed_of(int learner) const {
  const int index = seeds == SeedScheme::per_trial ? trial_of(learner) : learner;
  return derive_seed(seed, static_cast<std::uint64_t>(index));
}

SweepConfig parse_sweep_config_text(const std::string& text, const std::string& file, const SweepLimits& limits) {
  toml::table root;
  try {
    root = toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    throw ConfigError(file + ":" + std::to_string(e.source().begin.line), std::string(e.description()));
  }
  return Parser(file, limits).parse(root);
}

SweepConfig parse_sweep_config(const std::string& path, const SweepLimits& limits) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path, "cannot read the sweep configuration");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(path, "read error");
  return parse_sweep_config_text(ss.str(), path, limits);
}

}  // namespace hybridlearn
