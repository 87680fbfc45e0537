// One grid point resolved from its settings, the sweep's own keys, and the key tables: the parts of
// a sweep configuration that `train` shares (it runs a one-point sweep).
#include <algorithm>

#include <nlohmann/json.hpp>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/base/rng.hpp"
#include "hybridlearn/sweep/config.hpp"

namespace hybridlearn {
namespace {

// Runs fn(); a ValidationError whose culprit is a key of `keys` (or the section's "name") is
// rethrown with the key's path ("learner.alpha"), any other culprit ("boundary 3") as it is.
template <class F>
auto in_section(const char* section, const std::vector<KeySpec>& keys, F&& fn) -> decltype(fn()) {
  try {
    return fn();
  } catch (const ConfigError&) {
    throw;
  } catch (const ValidationError& e) {
    if (e.culprit() == "name" || find_key(keys, e.culprit()))
      throw ValidationError(std::string(section) + "." + e.culprit(), e.reason());
    throw;
  }
}

const Setting* find_setting(const Settings& s, const std::string& path) {
  auto it = s.find(path);
  return it == s.end() ? nullptr : &it->second;
}

// The section's keys as (name, value) pairs, in the map's (key) order.
std::map<std::string, KeyValue> section_values(const Settings& s, const std::string& section, bool skip_name) {
  std::map<std::string, KeyValue> out;
  const std::string prefix = section + ".";
  for (const auto& [path, set] : s)
    if (path.rfind(prefix, 0) == 0 && !(skip_name && path == prefix + "name")) out[path.substr(prefix.size())] = set.value;
  return out;
}

void check_limit(const std::map<std::string, KeyValue>& keys, const char* key, int max) {
  auto it = keys.find(key);
  if (it == keys.end() || !std::holds_alternative<std::int64_t>(it->second)) return;
  const std::int64_t v = std::get<std::int64_t>(it->second);
  if (v > max)
    throw ValidationError(key, "at most " + std::to_string(max) + " in a sweep (SweepLimits), got " + std::to_string(v));
}

SystemBuild build_system(const SystemDescriptor& d, const Settings& s, SystemCache& cache, const SweepLimits& limits) {
  const auto given = section_values(s, "system", true);
  std::vector<KeySpec> named = d.keys;  // a key of another system is named by its path too
  for (const auto& [key, v] : given) named.push_back(KeySpec{key});
  return in_section("system", named, [&] {
    check_limit(given, "boundaries", limits.max_boundaries);
    check_limit(given, "controllers", limits.max_controllers);
    check_limit(given, "links", limits.max_links);
    const SystemKeys keys(d, given);
    return d.build(keys, cache);
  });
}

LearnerParams learner_params_of(const Settings& s, LearnerDefaults system_defaults, std::string& mode) {
  return in_section("learner", learner_key_specs(), [&] {
    std::vector<std::pair<std::string, KeyValue>> keys;
    for (auto& [key, v] : section_values(s, "learner", false)) {
      if (key == "mode") {
        check_value(*find_key(learner_key_specs(), "mode"), v);
        mode = as_choice(v);
      } else {
        keys.emplace_back(key, v);
      }
    }
    return resolve_learner_params(mode, system_defaults, keys);
  });
}

IntegratorSpec integrator_of(const Settings& s, const SystemBuild& b) {
  return in_section("integrator", integrator_keys(), [&] {
    const auto given = section_values(s, "integrator", false);
    for (const auto& [key, v] : given) {
      const KeySpec* spec = find_key(integrator_keys(), key);
      if (!spec) throw ValidationError(key, "unknown key (expected one of " + key_names(integrator_keys()) + ")");
      check_value(*spec, v);
    }
    IntegratorSpec spec;
    spec.name = given.count("name") ? as_choice(given.at("name")) : b.default_integrator;
    if (given.count("rtol")) spec.rtol = as_real(given.at("rtol"));
    if (given.count("atol")) spec.atol = as_real(given.at("atol"));
    check_integrator(spec, *b.system);
    return spec;
  });
}

SearchOptions search_of(const Settings& s) {
  return in_section("search", search_key_specs(), [&] {
    const auto given = section_values(s, "search", false);
    return search_options_of({given.begin(), given.end()});
  });
}

Settings resolved_settings(const SystemDescriptor& d, const Settings& given, const SweepPoint& pt) {
  Settings r;
  auto put = [&r](const std::string& path, KeyValue v) { r[path] = Setting{std::move(v), 0}; };
  put("system.name", d.name);
  for (const KeySpec& k : d.keys) {
    const std::string path = "system." + k.name;
    if (const Setting* g = find_setting(given, path)) r[path] = *g;
    else if (k.default_value) put(path, *k.default_value);  // a derived default follows the keys above
  }
  put("learner.mode", pt.mode);
  for (const LearnerKey& k : learner_keys())
    if (k.get) put("learner." + k.spec.name, k.get(pt.params));
  put("integrator.name", pt.integrator.name);
  put("integrator.rtol", pt.integrator.rtol);
  put("integrator.atol", pt.integrator.atol);
  for (auto& [name, v] : search_key_values(pt.search)) put("search." + name, v);
  return r;
}

}  // namespace

SweepPoint resolve_point(Settings s, std::uint64_t probe_seed, SystemCache& systems, const SweepLimits& limits) {
  const Setting* name = find_setting(s, "system.name");
  if (!name) throw ValidationError("system.name", "missing: the sweep must name a system (" + [] {
    std::string n;
    for (const auto& d : system_registry()) n += (n.empty() ? "" : ", ") + d.name;
    return n;
  }() + ")");
  const SystemDescriptor& d =
      in_section("system", {}, [&]() -> const SystemDescriptor& { return find_system(to_string(name->value)); });
  SweepPoint pt;
  const SystemBuild b = build_system(d, s, systems, limits);
  pt.mode = b.default_mode;
  pt.params = learner_params_of(s, b.learner_defaults, pt.mode);
  pt.integrator = integrator_of(s, b);
  pt.search = search_of(s);
  // Build the first trial's problem now: a bad set-up fails here, naming its key, not in a worker.
  const LearningProblem first = in_section("system", d.keys, [&] { return b.make_problem(probe_seed); });
  in_section("system", d.keys, [&] { return validate_problem(first); });
  in_section("learner", learner_key_specs(), [&] { check_params_fit(*b.system, pt.params); });
  pt.system = b.system;
  pt.make_problem = b.make_problem;
  // A batch also needs one variance window (LearnerBatch's shape), so points that differ in it
  // never share one, whatever the batch size.
  pt.shape_key = b.shape_key + "|sigma_n2=" + std::to_string(pt.params.sigma_n2);
  pt.summary = b.summary;
  pt.rate_display = b.rate_display;
  if (!b.not_learnable_key.empty()) pt.not_learnable_key = "system." + b.not_learnable_key;
  pt.not_learnable_why = b.not_learnable_why;
  pt.resolved = resolved_settings(d, s, pt);
  pt.settings = std::move(s);
  return pt;
}

void check_learnable(const SweepConfig& c) {
  for (const SweepPoint& pt : c.points)
    if (!pt.not_learnable_key.empty()) throw ValidationError(pt.not_learnable_key, pt.not_learnable_why);
}

void finish_sweep_config(SweepConfig& c) {
  nlohmann::json points = nlohmann::json::array();
  for (const SweepPoint& pt : c.points) {
    nlohmann::json jp = nlohmann::json::object();
    for (const auto& [path, set] : pt.resolved) jp[path] = to_string(set.value);
    points.push_back(std::move(jp));
  }
  nlohmann::json j;
  j["name"] = c.name;
  j["seed"] = c.seed;
  j["trials"] = c.trials;
  j["seeds"] = c.seeds == SeedScheme::per_trial ? "per-trial" : "per-learner";
  if (!c.trial_seeds.empty()) {  // as text: a seed may not fit a signed 64-bit integer
    std::vector<std::string> seeds;
    for (std::uint64_t v : c.trial_seeds) seeds.push_back(std::to_string(v));
    j["trial_seeds"] = seeds;
  }
  j["coords"] = c.coord_names;
  j["points"] = std::move(points);
  c.canonical_json = j.dump();
  c.config_hash = fnv1a_hex(c.canonical_json);
}

void set_trial_seeds(SweepConfig& c, std::vector<std::uint64_t> seeds, const std::string& culprit) {
  if (seeds.empty()) throw ValidationError(culprit, "needs at least one seed");
  if (c.seeds == SeedScheme::per_learner)
    throw ValidationError(culprit, "lists each trial's seed; seeds = \"per-learner\" cannot be given with it");
  c.trials = static_cast<int>(seeds.size());
  c.trial_seeds = std::move(seeds);
  finish_sweep_config(c);
}

SweepConfig single_point_sweep(Settings settings, std::uint64_t seed, int trials, SeedScheme seeds, int batch,
                               const SweepLimits& limits) {
  SweepConfig c;
  c.file = "train";
  c.name = "train";
  c.seed = seed;
  c.trials = trials;
  c.seeds = seeds;
  c.batch = batch;
  c.wall_time = false;
  SystemCache systems;
  c.points.push_back(resolve_point(std::move(settings), c.seed_of(0), systems, limits));
  finish_sweep_config(c);
  return c;
}

const std::vector<KeySpec>& sweep_root_keys() {
  static const std::vector<KeySpec> keys = [] {
    KeySpec name = key_choice("name", {}, "", "the sweep's name (manifest.json, progress lines)");
    name.default_text = "\"\"";
    KeySpec seeds = key_choice("seeds", {"per-trial", "per-learner"}, "per-trial",
                               "per-trial: every grid point sees the same trials; per-learner: independent");
    KeySpec trial_seeds{"trial_seeds", KeyType::integer, 0, 18446744073709551615.0};
    trial_seeds.array = true;
    trial_seeds.default_text = "[]";
    trial_seeds.doc = "each trial's seed exactly (integers, or decimal strings above 2^63), e.g. a results.csv row's "
                      "seed; trials is their number";
    return std::vector<KeySpec>{
        name, key_integer("seed", 1, "base seed; learner seeds derive from it", 0),
        key_integer("trials", 1, "learners per grid point", 1, 10000000), seeds,
        key_integer("batch", 8, "learners per structure-of-arrays batch (results do not depend on it)", 1, 4096),
        trial_seeds};
  }();
  return keys;
}

const std::vector<KeySpec>& sweep_output_keys() {
  static const std::vector<KeySpec> keys = [] {
    KeySpec traces{"traces", KeyType::integer, 0, 2147483647.0};
    traces.default_text = "[]";
    traces.array = true;
    traces.doc = "an array of learner indices whose per-hit trace is written (traces/learner-<i>.csv)";
    return std::vector<KeySpec>{traces,
                                key_bool("wall_time", true, "write the wall_s column (false: results.csv is "
                                                            "bit-identical run to run)"),
                                key_bool("policies", false, "write each finished learner's final policy to "
                                                            "policies/learner-<i>.json (simulate --policy flies it)"),
                                key_real("snapshot_interval", 60.0,
                                         "seconds between in-flight snapshots of running batches (0: only on SIGTERM/SIGINT); "
                                         "--snapshot-interval overrides it",
                                         0, std::numeric_limits<double>::infinity(), false, true)};
  }();
  return keys;
}

std::string keys_markdown() {
  std::string s = "### The sweep's own keys (top level)\n\n" + markdown_table(sweep_root_keys(), "") + "\n";
  s += "### [output]\n\n" + markdown_table(sweep_output_keys(), "output") + "\n";
  s += "### [learner]\n\nApplied in this order: the library's defaults, the mode's bundle, the system's learner "
       "defaults, then the keys given.\n\n" + markdown_table(learner_key_specs(), "learner") + "\n";
  s += "### [integrator]\n\n" + markdown_table(integrator_keys(), "integrator") + "\n";
  s += "### [search]\n\nThe ceiling: a policy search over the learner's own policy class for its problem "
       "(docs/algorithm.md, \"Ceiling\"). `hybridlearn search` takes the same keys as flags (all but ceiling).\n\n" +
       markdown_table(search_key_specs(), "search") + "\n";
  for (const auto& d : system_registry())
    s += "### [system] name = \"" + d.name + "\"\n\n" + d.doc + ".\n\n" + markdown_table(d.keys, "system") + "\n";
  return s;
}

}  // namespace hybridlearn
