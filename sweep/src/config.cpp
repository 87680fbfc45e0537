#include "hybridlearn/sweep/config.hpp"

#include <algorithm>
#include <cinttypes>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "hybridlearn/base/rng.hpp"

namespace hybridlearn {
namespace {

class Parser {
 public:
  Parser(std::string file, SweepLimits limits) : file_(std::move(file)), limits_(limits) {}

  [[noreturn]] void fail(int line, const std::string& key, const std::string& reason) const {
    throw ConfigError(line > 0 ? file_ + ":" + std::to_string(line) + ": " + key : file_ + ": " + key, reason);
  }

  static int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

  // A scalar TOML node as a ConfigValue of the wanted kind (integers are accepted as numbers).
  ConfigValue scalar(const toml::node& n, KeyType kind, const std::string& key) const {
    const int line = line_of(n);
    switch (kind) {
      case KeyType::integer:
        if (auto v = n.as_integer()) return v->get();
        break;
      case KeyType::real:
        if (auto v = n.as_floating_point()) return v->get();
        if (auto v = n.as_integer()) return static_cast<double>(v->get());
        break;
      case KeyType::boolean:
        if (auto v = n.as_boolean()) return v->get();
        break;
      case KeyType::choice:
        if (auto v = n.as_string()) return v->get();
        break;
    }
    fail(line, key, "expected " + std::string(hybridlearn::type_name(kind)) + ", got " + type_name(n));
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

  // " (did you mean 'mode'?)" for a near miss, else " (expected one of ...)".
  static std::string expected_text(const std::string& key, const std::vector<KeySpec>& keys) {
    std::vector<std::string> names;
    for (const KeySpec& k : keys) names.push_back(k.name);
    const std::string near = nearest_name(key, names);
    return near.empty() ? " (expected one of " + key_names(keys) + ")" : " (did you mean '" + near + "'?)";
  }

  // system.* keys are checked once the system's name is known (it can be a grid axis).
  KeyType kind_of_path(const std::string& path, int line) const {
    const auto dot = path.find('.');
    if (dot == std::string::npos)
      fail(line, path, "a grid key must be 'section.key' (system., learner., integrator. or search.)");
    const std::string sec = path.substr(0, dot), key = path.substr(dot + 1);
    if (sec == "learner") {
      if (auto* k = find_key(learner_key_specs(), key)) return k->type;
      if (const std::string why = renamed_key_reason(path); !why.empty()) fail(line, path, why);
      fail(line, path, "unknown learner key" + expected_text(key, learner_key_specs()));
    }
    if (sec == "integrator") {
      if (auto* k = find_key(integrator_keys(), key)) return k->type;
      fail(line, path, "unknown integrator key" + expected_text(key, integrator_keys()));
    }
    if (sec == "search") {
      if (auto* k = find_key(search_key_specs(), key)) return k->type;
      fail(line, path, "unknown search key" + expected_text(key, search_key_specs()));
    }
    if (sec == "system") {
      if (key == "name") return KeyType::choice;
      for (const auto& d : system_registry())
        if (auto* k = find_key(d.keys, key)) return k->type;
      fail(line, path, "unknown system key");
    }
    fail(line, path, "unknown section '" + sec + "' (grid keys start with system., learner., integrator. or search.)");
  }

  // The keys of a section whose keys are fixed (system keys depend on the system: nullptr).
  static const std::vector<KeySpec>* section_keys(const std::string& sec) {
    if (sec == "learner") return &learner_key_specs();
    if (sec == "integrator") return &integrator_keys();
    if (sec == "search") return &search_key_specs();
    return nullptr;
  }

  void section(const toml::node& node, const std::string& sec, const std::vector<KeySpec>* keys, Settings& out) {
    const toml::table* t = node.as_table();
    if (!t) fail(line_of(node), sec, "expected a table [" + sec + "], got " + type_name(node));
    for (auto&& [k, v] : *t) {
      const std::string key(k.str()), path = sec + "." + key;
      KeyType kind;
      if (keys) {
        const KeySpec* spec = find_key(*keys, key);
        if (!spec && !renamed_key_reason(path).empty()) fail(line_of(v), path, renamed_key_reason(path));
        if (!spec) fail(line_of(v), path, "unknown key" + expected_text(key, *keys));
        kind = spec->type;
      } else {
        kind = kind_of_path(path, line_of(v));
      }
      out[path] = Setting{scalar(v, kind, path), line_of(v)};
    }
  }

  struct Axis {
    std::string name;
    int line, column;
    std::vector<Settings> values;  // each: the key paths it sets
    std::vector<std::pair<std::pair<int, int>, std::string>> paths;  // (line, column) -> key path, as written
  };

  SweepConfig parse(const toml::table& root) {
    SweepConfig c;
    c.file = file_;
    Settings base;
    std::vector<Axis> axes;
    for (auto&& [k, v] : root) {
      const std::string key(k.str());
      const int line = line_of(v);
      if (key == "system" || key == "learner" || key == "integrator" || key == "search") {
        section(v, key, section_keys(key), base);
      } else if (key == "output") {
        output(v, c);
      } else if (key == "grid") {
        grid(v, axes);
      } else if (key == "trial_seeds") {
        trial_seeds(v, c);
      } else if (const KeySpec* spec = find_key(sweep_root_keys(), key)) {
        root_key(*spec, scalar(v, spec->type, key), line, c);
      } else if (v.is_table()) {
        fail(line, key, "unknown table (expected [system], [learner], [integrator], [search], [output] or [grid])");
      } else {
        fail(line, key, "unknown key (expected one of " + key_names(sweep_root_keys()) +
                            " or the tables [system], [learner], [integrator], [search], [output], [grid])");
      }
    }
    if (!c.trial_seeds.empty()) {
      const int line = line_of(*root.get("trial_seeds"));
      if (const toml::node* t = root.get("trials"); t && c.trials != static_cast<int>(c.trial_seeds.size()))
        fail(line_of(*t), "trials", "is " + std::to_string(c.trials) + ", but trial_seeds lists " +
                                        std::to_string(c.trial_seeds.size()) + " seeds (give one of them)");
      if (c.seeds == SeedScheme::per_learner)
        fail(line, "trial_seeds", "lists each trial's seed; seeds = \"per-learner\" cannot be given with it");
      c.trials = static_cast<int>(c.trial_seeds.size());
    }
    order_axes(axes, c);
    expand(base, axes, c);
    for (int t : c.traces)
      if (t >= c.learner_count())
        fail(0, "output.traces", "learner " + std::to_string(t) + " does not exist (the sweep has " +
                                     std::to_string(c.learner_count()) + " learners)");
    finish_sweep_config(c);
    return c;
  }

 private:
  // trial_seeds = [5, "17976013367585798959", ...]: integers, or decimal strings for the seeds
  // above 2^63 that a TOML integer cannot hold.
  void trial_seeds(const toml::node& v, SweepConfig& c) const {
    const toml::array* a = v.as_array();
    if (!a || a->empty()) fail(line_of(v), "trial_seeds", "expected a non-empty array of seeds, got " + type_name(v));
    for (const toml::node& e : *a) {
      if (const auto* i = e.as_integer()) {
        if (i->get() < 0) fail(line_of(e), "trial_seeds", "a seed must be >= 0, got " + std::to_string(i->get()));
        c.trial_seeds.push_back(static_cast<std::uint64_t>(i->get()));
        continue;
      }
      const auto* str = e.as_string();
      const std::string text = str ? str->get() : std::string();
      char* end = nullptr;
      errno = 0;
      const unsigned long long seed = std::strtoull(text.c_str(), &end, 10);
      if (text.empty() || text[0] == '-' || *end != '\0' || errno == ERANGE)
        fail(line_of(e), "trial_seeds", "expected a seed (an integer in [0, 2^64), or one as a decimal string), got " +
                                            (str ? "'" + text + "'" : type_name(e)));
      c.trial_seeds.push_back(seed);
    }
  }

  void output(const toml::node& v, SweepConfig& c) const {
    const toml::table* t = v.as_table();
    if (!t) fail(line_of(v), "output", "expected a table [output], got " + type_name(v));
    for (auto&& [ok, ov] : *t) {
      const std::string okey(ok.str());
      if (okey == "wall_time") {
        c.wall_time = std::get<bool>(scalar(ov, KeyType::boolean, "output.wall_time"));
      } else if (okey == "policies") {
        c.policies = std::get<bool>(scalar(ov, KeyType::boolean, "output.policies"));
      } else if (okey == "snapshot_interval") {
        const ConfigValue v = scalar(ov, KeyType::real, "output.snapshot_interval");
        try {
          check_value(*find_key(sweep_output_keys(), "snapshot_interval"), v);
        } catch (const ValidationError& e) {
          fail(line_of(ov), "output.snapshot_interval", e.reason());
        }
        c.snapshot_interval_s = as_real(v);
      } else if (okey == "traces") {
        const toml::array* a = ov.as_array();
        if (!a) fail(line_of(ov), "output.traces", "expected an array of learner indices, got " + type_name(ov));
        for (const toml::node& e : *a) {
          const auto idx = std::get<std::int64_t>(scalar(e, KeyType::integer, "output.traces"));
          if (idx < 0 || idx > INT_MAX) fail(line_of(e), "output.traces", "learner index must be >= 0");
          c.traces.push_back(static_cast<int>(idx));
        }
      } else {
        if (const std::string why = renamed_key_reason("output." + okey); !why.empty()) fail(line_of(ov), "output." + okey, why);
        fail(line_of(ov), "output." + okey, "unknown key (expected one of " + key_names(sweep_output_keys()) + ")");
      }
    }
  }

  // [grid]: each axis is a key path with a list of values, or a label with a list of inline tables.
  void grid(const toml::node& v, std::vector<Axis>& axes) const {
    const toml::table* t = v.as_table();
    if (!t) fail(line_of(v), "grid", "expected a table [grid], got " + type_name(v));
    for (auto&& [gk, gv] : *t) {
      Axis axis{std::string(gk.str()), line_of(gv), static_cast<int>(gk.source().begin.column), {}, {}};
      const toml::array* a = gv.as_array();
      if (!a || a->empty()) fail(axis.line, "grid." + axis.name, "expected a non-empty array of values or of inline tables");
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
  }

  // TOML tables iterate in key order; the grid's meaning follows the file's order instead.
  // Coordinate columns: every key path a grid axis sets, in the order written.
  static void order_axes(std::vector<Axis>& axes, SweepConfig& c) {
    std::stable_sort(axes.begin(), axes.end(), [](const Axis& a, const Axis& b) {
      return std::pair(a.line, a.column) < std::pair(b.line, b.column);
    });
    for (Axis& a : axes) {
      std::stable_sort(a.paths.begin(), a.paths.end());
      for (const auto& [pos, path] : a.paths)
        if (std::find(c.coord_names.begin(), c.coord_names.end(), path) == c.coord_names.end())
          c.coord_names.push_back(path);
    }
  }

  // The Cartesian product, first axis slowest; every point resolved (and so checked) now.
  void expand(const Settings& base, const std::vector<Axis>& axes, SweepConfig& c) {
    std::size_t n_points = 1;
    for (const Axis& a : axes) {
      n_points *= a.values.size();
      if (n_points > static_cast<std::size_t>(limits_.max_points))
        fail(a.line, "grid." + a.name, "the grid has more than " + std::to_string(limits_.max_points) + " points (split the sweep)");
    }
    if (n_points * static_cast<std::size_t>(c.trials) > static_cast<std::size_t>(INT_MAX))
      fail(0, "trials", "grid points x trials exceeds 2^31 learners");
    for (std::size_t p = 0; p < n_points; ++p) {
      Settings s = base;
      std::size_t rest = p;
      for (std::size_t ai = axes.size(); ai-- > 0;) {
        const Axis& a = axes[ai];
        const Settings& pick = a.values[rest % a.values.size()];
        rest /= a.values.size();
        for (const auto& [path, set] : pick) s[path] = set;
      }
      SweepPoint pt = resolve(std::move(s), c.seed_of(0));
      if (!pt.not_learnable_key.empty())
        fail(line_in(pt.settings, pt.not_learnable_key), pt.not_learnable_key, pt.not_learnable_why);
      for (const std::string& name : c.coord_names) {
        auto it = pt.settings.find(name);
        pt.coords.push_back(it == pt.settings.end() ? std::string() : to_string(it->second.value));
      }
      c.points.push_back(std::move(pt));
    }
  }

  int line_in(const Settings& s, const std::string& path) const {
    auto it = s.find(path);
    return it == s.end() ? 0 : it->second.line;
  }

  void root_key(const KeySpec& spec, const ConfigValue& v, int line, SweepConfig& c) const {
    try {
      check_value(spec, v);
    } catch (const ValidationError& e) {
      fail(line, spec.name, e.reason());
    }
    if (spec.name == "name") c.name = as_choice(v);
    else if (spec.name == "seed") c.seed = static_cast<std::uint64_t>(as_integer(v));
    else if (spec.name == "trials") c.trials = static_cast<int>(as_integer(v));
    else if (spec.name == "batch") c.batch = static_cast<int>(as_integer(v));
    else if (spec.name == "seeds") c.seeds = as_choice(v) == "per-trial" ? SeedScheme::per_trial : SeedScheme::per_learner;
  }

  // A point's errors name a key path ("learner.alpha"): report it at the line it was written.
  SweepPoint resolve(Settings s, std::uint64_t probe_seed) {
    try {
      return resolve_point(s, probe_seed, cache_, limits_);
    } catch (const ValidationError& e) {
      fail(line_in(s, e.culprit()), e.culprit(), e.reason());
    }
  }

  std::string file_;
  SweepLimits limits_;
  SystemCache cache_;
};

}  // namespace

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
  if (!trial_seeds.empty()) return trial_seeds[static_cast<std::size_t>(trial_of(learner))];
  const int index = seeds == SeedScheme::per_learner ? learner : trial_of(learner);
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
