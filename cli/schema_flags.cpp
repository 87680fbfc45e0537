#include "schema_flags.hpp"

#include <set>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn::cli {
namespace {

std::string help_of(const KeySpec& k, const std::string& note, bool show_range) {
  std::string h = k.doc;
  const std::string def = default_display(k);
  if (!def.empty()) h += " (default " + def + ")";
  if (const std::string r = range_text(k); show_range && !r.empty()) h += "; " + r;
  return h + note;
}

// What --help shows for the value (the flag's text is parsed by the key's own rules).
const char* type_name_of(const KeySpec& k) {
  switch (k.type) {
    case KeyType::integer: return "INT";
    case KeyType::real: return "FLOAT";
    case KeyType::boolean: return "BOOL";
    case KeyType::choice: return k.choices.empty() ? "TEXT" : "CHOICE";
  }
  return "TEXT";
}

}  // namespace

void SchemaFlags::add(CLI::App& app, const std::string& section, const std::vector<KeySpec>& keys, const std::string& note,
                      bool show_range) {
  for (const KeySpec& k : keys) {
    const std::string path = section + "." + k.name;
    if (entries_.count(path)) continue;
    std::string names = flag_of(section, k.name);
    for (const auto& a : k.aliases) names += ",--" + a;
    Entry& e = entries_[path];
    e.section = section;
    e.spec = k;
    e.option = app.add_option(names, e.text, help_of(k, note, show_range))->type_name(type_name_of(k));
  }
}

void SchemaFlags::add_system_keys(CLI::App& app) {
  std::map<std::string, std::string> systems_of;  // key -> "brockett, scooter"
  std::map<std::string, std::string> ranges_of;   // key -> "serpent: must be in (0, 1]; scooter: ..."
  std::map<std::string, std::set<std::string>> distinct;  // key -> its ranges over the systems
  for (const auto& d : system_registry())
    for (const auto& k : d.keys) {
      systems_of[k.name] += (systems_of[k.name].empty() ? "" : ", ") + d.name;
      ranges_of[k.name] += (ranges_of[k.name].empty() ? "" : "; ") + d.name + ": " + range_text(k);
      distinct[k.name].insert(range_text(k));
    }
  for (const auto& d : system_registry())
    for (const auto& k : d.keys) {
      // One flag for all the systems: where they bound the key differently, each range by name.
      const bool one_range = distinct[k.name].size() == 1;
      add(app, "system", {k}, " [" + (one_range ? systems_of[k.name] : ranges_of[k.name]) + "]", one_range);
    }
}

Settings SchemaFlags::given() const {
  Settings s;
  for (const auto& [path, e] : entries_) {
    if (e.option->count() == 0) continue;
    try {
      // System keys are checked against the chosen system when it is built (SystemKeys);
      // here only the word's type, so that a key of another system is named as such.
      KeySpec type_only = e.spec;
      if (e.section == "system") type_only = KeySpec{e.spec.name, e.spec.type};
      s[path] = Setting{parse_value(type_only, e.text), 0};
    } catch (const ValidationError& err) {
      throw ValidationError(flag_of(e.section, e.spec.name), err.reason());
    }
  }
  return s;
}

std::string flag_for_culprit(const std::string& culprit) {
  const auto dot = culprit.find('.');
  if (dot == std::string::npos || culprit.find(' ') != std::string::npos) return culprit;
  const std::string section = culprit.substr(0, dot);
  if (section != "system" && section != "learner" && section != "integrator" && section != "search") return culprit;
  return flag_of(section, culprit.substr(dot + 1));
}

void rethrow_as_flag(const ValidationError& e) { throw ValidationError(flag_for_culprit(e.culprit()), e.reason()); }

}  // namespace hybridlearn::cli
