#pragma once
// The parameter schema: every key a user can set (a sweep's TOML key, a CLI flag, a Python
// keyword) is one KeySpec with its type, range, default and a line of doc. Validation, the TOML
// reader, the CLI flags and the key tables in docs/sweeps.md (`hybridlearn help keys`) all come
// from these specs, so they cannot drift apart.
//
// A key lives in a section: "learner" (LearnerParams, core/learner_params.hpp), "integrator"
// (integrators/factory.hpp), "system" (one list per system, systems/registry.hpp), and the sweep's
// root and "output" keys (sweep/config.hpp). Its path is "section.name" ("learner.alpha").
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace hybridlearn {

enum class KeyType : std::uint8_t { integer, real, boolean, choice };

// A key's value: integers, reals, booleans and choices (as their name).
using KeyValue = std::variant<std::int64_t, double, bool, std::string>;

struct KeySpec {
  std::string name;  // within its section, snake_case ("sigma_th2")
  KeyType type = KeyType::real;
  // Allowed range of a number: [lo, hi], an end open when *_open. Reals must also be finite.
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;
  std::vector<std::string> choices{};  // the allowed names of a choice
  std::optional<KeyValue> default_value{};  // a fixed default (system keys); derived ones are built in code
  std::string default_text{};          // the default as the docs state it ("0.75", "21 x links"); empty: default_value
  std::string doc{};                   // one line
  std::vector<std::string> aliases{};  // further CLI spellings kept for old command lines ("post-hits")
  bool array = false;                  // an array of such values (output.traces); the range is each element's
};

// Short constructors for tables of keys with a fixed default.
KeySpec key_integer(std::string name, std::int64_t def, std::string doc, double lo = -std::numeric_limits<double>::infinity(),
                    double hi = std::numeric_limits<double>::infinity());
KeySpec key_real(std::string name, double def, std::string doc, double lo = -std::numeric_limits<double>::infinity(),
                 double hi = std::numeric_limits<double>::infinity(), bool lo_open = false, bool hi_open = false);
KeySpec key_bool(std::string name, bool def, std::string doc);
KeySpec key_choice(std::string name, std::vector<std::string> choices, std::string def, std::string doc);

// Canonical text: integers, %.17g reals, true/false, choice names.
std::string to_string(const KeyValue& v);
// For people (help, docs): reals in the shortest form that reads back to the same double ("0.05").
std::string display_text(const KeyValue& v);
std::string default_display(const KeySpec& k);  // default_text, else display_text(default_value), else ""
std::string_view type_name(KeyType t);  // "an integer", "a number", "true or false", "a string"
// "must be in (0, 1]", "must be >= 1", "one of value, literal", "" (anything of its type).
std::string range_text(const KeySpec& k);

// Throws ValidationError(k.name, "<range_text>, got <v>") when v is of the wrong type or outside
// the range. An integer is accepted where a real is expected.
void check_value(const KeySpec& k, const KeyValue& v);
// Parses a command-line word as k's type ("1e-3", "true", "value"), then check_value.
KeyValue parse_value(const KeySpec& k, const std::string& text);

double as_real(const KeyValue& v);          // an integer or a real, as a double
std::int64_t as_integer(const KeyValue& v);
bool as_bool(const KeyValue& v);
const std::string& as_choice(const KeyValue& v);

// The one spelling of a key as a CLI flag: "--alpha", "--sigma-th2"; a section's `name` key is
// the section's flag ("system.name" -> "--system", "integrator.name" -> "--integrator").
std::string flag_of(std::string_view section, std::string_view name);

const KeySpec* find_key(const std::vector<KeySpec>& keys, std::string_view name);
std::string key_names(const std::vector<KeySpec>& keys);  // "alpha, gamma, ..."

// Keys renamed since 0.1 ("checkpoint" meant both a greedy evaluation and a snapshot): a config,
// flag or keyword argument with an old name is refused with the new one, never ignored.
struct RenamedKey {
  std::string old_path, new_path;  // "learner.checkpoint_hits", "learner.evaluate_every"
};
const std::vector<RenamedKey>& renamed_keys();
// The reason for refusing an old path ("renamed learner.evaluate_every: ..."), or "" if it is not one.
std::string renamed_key_reason(const std::string& path);

// A Markdown table of keys (| key | type | default | range | meaning |), for docs and --help.
std::string markdown_table(const std::vector<KeySpec>& keys, std::string_view section);

}  // namespace hybridlearn
