#include "hybridlearn/core/schema.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {
namespace {

std::string number_text(double v, bool integer) {
  char buf[32];
  if (integer && std::abs(v) < 9.2e18) std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(v));
  else std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

bool in_range(const KeySpec& k, double v) {
  if (k.type == KeyType::real && !std::isfinite(v)) return false;
  if (k.lo_open ? !(v > k.lo) : !(v >= k.lo)) return false;
  if (k.hi_open ? !(v < k.hi) : !(v <= k.hi)) return false;
  return true;
}

[[noreturn]] void wrong_type(const KeySpec& k, const std::string& got) {
  throw ValidationError(k.name, "expected " + std::string(type_name(k.type)) + ", got " + got);
}

}  // namespace

KeySpec key_integer(std::string name, std::int64_t def, std::string doc, double lo, double hi) {
  KeySpec k{std::move(name), KeyType::integer, lo, hi};
  k.default_value = def;
  k.doc = std::move(doc);
  return k;
}
KeySpec key_real(std::string name, double def, std::string doc, double lo, double hi, bool lo_open, bool hi_open) {
  KeySpec k{std::move(name), KeyType::real, lo, hi, lo_open, hi_open};
  k.default_value = def;
  k.doc = std::move(doc);
  return k;
}
KeySpec key_bool(std::string name, bool def, std::string doc) {
  KeySpec k{std::move(name), KeyType::boolean};
  k.default_value = def;
  k.doc = std::move(doc);
  return k;
}
KeySpec key_choice(std::string name, std::vector<std::string> choices, std::string def, std::string doc) {
  KeySpec k{std::move(name), KeyType::choice};
  k.choices = std::move(choices);
  k.default_value = std::move(def);
  k.doc = std::move(doc);
  return k;
}

std::string to_string(const KeyValue& v) {
  if (const auto* i = std::get_if<std::int64_t>(&v)) return std::to_string(*i);
  if (const auto* d = std::get_if<double>(&v)) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", *d);
    return buf;
  }
  if (const auto* b = std::get_if<bool>(&v)) return *b ? "true" : "false";
  return std::get<std::string>(v);
}

std::string display_text(const KeyValue& v) {
  const auto* d = std::get_if<double>(&v);
  if (!d) return to_string(v);
  char buf[32];
  for (int digits = 1; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, *d);
    if (std::strtod(buf, nullptr) == *d) break;
  }
  return buf;
}

std::string default_display(const KeySpec& k) {
  if (!k.default_text.empty()) return k.default_text;
  return k.default_value ? display_text(*k.default_value) : std::string();
}

std::string_view type_name(KeyType t) {
  switch (t) {
    case KeyType::integer: return "an integer";
    case KeyType::real: return "a number";
    case KeyType::boolean: return "true or false";
    case KeyType::choice: return "a string";
  }
  return "?";
}

std::string range_text(const KeySpec& k) {
  if (k.type == KeyType::choice) return k.choices.empty() ? "" : "one of " + join(k.choices, ", ");
  if (k.type == KeyType::boolean) return "";
  // An integer's bound at its type's limit (int32, int64) is no bound a user needs to read.
  const bool integer = k.type == KeyType::integer, has_lo = std::isfinite(k.lo) && !(integer && k.lo <= -2147483648.0),
             has_hi = std::isfinite(k.hi) && !(integer && k.hi >= 2147483647.0);
  const std::string lo = number_text(k.lo, integer), hi = number_text(k.hi, integer);
  if (has_lo && has_hi) {
    return std::string("must be in ") + (k.lo_open ? "(" : "[") + lo + ", " + hi + (k.hi_open ? ")" : "]");
  }
  const std::string finite = integer ? "" : "finite and ";
  if (has_lo) return "must be " + finite + (k.lo_open ? "> " : ">= ") + lo;
  if (has_hi) return "must be " + finite + (k.hi_open ? "< " : "<= ") + hi;
  return k.type == KeyType::real ? "must be finite" : "";
}

void check_value(const KeySpec& k, const KeyValue& v) {
  switch (k.type) {
    case KeyType::integer: {
      const auto* i = std::get_if<std::int64_t>(&v);
      if (!i) wrong_type(k, to_string(v));
      if (!in_range(k, static_cast<double>(*i))) throw ValidationError(k.name, range_text(k) + ", got " + to_string(v));
      return;
    }
    case KeyType::real: {
      if (!std::holds_alternative<double>(v) && !std::holds_alternative<std::int64_t>(v)) wrong_type(k, to_string(v));
      const double d = as_real(v);
      if (!in_range(k, d)) throw ValidationError(k.name, range_text(k) + ", got " + number_text(d, false));
      return;
    }
    case KeyType::boolean:
      if (!std::holds_alternative<bool>(v)) wrong_type(k, to_string(v));
      return;
    case KeyType::choice: {
      const auto* s = std::get_if<std::string>(&v);
      if (!s) wrong_type(k, to_string(v));
      if (k.choices.empty()) return;  // a free string (a sweep's name)
      for (const auto& c : k.choices)
        if (*s == c) return;
      throw ValidationError(k.name, "unknown value '" + *s + "' (expected " + join(k.choices, ", ") + ")");
    }
  }
}

KeyValue parse_value(const KeySpec& k, const std::string& text) {
  KeyValue v;
  const char* b = text.c_str();
  char* end = nullptr;
  switch (k.type) {
    case KeyType::integer: {
      errno = 0;
      const long long i = std::strtoll(b, &end, 10);
      if (text.empty() || *end != '\0' || errno == ERANGE) wrong_type(k, "'" + text + "'");
      v = static_cast<std::int64_t>(i);
      break;
    }
    case KeyType::real: {
      const double d = std::strtod(b, &end);
      if (text.empty() || *end != '\0') wrong_type(k, "'" + text + "'");
      v = d;
      break;
    }
    case KeyType::boolean:
      if (text == "true" || text == "1") v = true;
      else if (text == "false" || text == "0") v = false;
      else wrong_type(k, "'" + text + "'");
      break;
    case KeyType::choice: v = text; break;
  }
  check_value(k, v);
  return v;
}

double as_real(const KeyValue& v) {
  return std::holds_alternative<double>(v) ? std::get<double>(v) : static_cast<double>(std::get<std::int64_t>(v));
}
std::int64_t as_integer(const KeyValue& v) { return std::get<std::int64_t>(v); }
bool as_bool(const KeyValue& v) { return std::get<bool>(v); }
const std::string& as_choice(const KeyValue& v) { return std::get<std::string>(v); }

std::string flag_of(std::string_view section, std::string_view name) {
  std::string f = "--" + std::string(name == "name" && !section.empty() ? section : name);
  for (char& c : f)
    if (c == '_') c = '-';
  return f;
}

const KeySpec* find_key(const std::vector<KeySpec>& keys, std::string_view name) {
  for (const auto& k : keys)
    if (k.name == name) return &k;
  return nullptr;
}

std::string key_names(const std::vector<KeySpec>& keys) {
  std::string s;
  for (const auto& k : keys) s += (s.empty() ? "" : ", ") + k.name;
  return s;
}

std::string markdown_table(const std::vector<KeySpec>& keys, std::string_view section) {
  std::string s = "| key | type | default | range | meaning |\n|---|---|---|---|---|\n";
  for (const auto& k : keys) {
    const std::string path = section.empty() ? k.name : std::string(section) + "." + k.name;
    std::string range = range_text(k);
    if (range.rfind("must be ", 0) == 0) range = range.substr(8);
    if (range.rfind("one of ", 0) == 0) range = range.substr(7);
    static const char* const words[] = {"integer", "real", "boolean", "string"};
    static const char* const plurals[] = {"integers", "reals", "booleans", "strings"};
    const std::string type = k.array ? std::string("array of ") + plurals[static_cast<int>(k.type)] : words[static_cast<int>(k.type)];
    s += "| `" + path + "` | " + type + " | " +
         default_display(k) + " | " + range + " | " + k.doc + " |\n";
  }
  return s;
}

const std::vector<RenamedKey>& renamed_keys() {
  static const std::vector<RenamedKey> renamed{{"learner.checkpoint_hits", "learner.evaluate_every"},
                                               {"output.checkpoint_interval", "output.snapshot_interval"}};
  return renamed;
}

std::string renamed_key_reason(const std::string& path) {
  for (const RenamedKey& r : renamed_keys())
    if (r.old_path == path)
      return "renamed " + r.new_path + " (\"checkpoint\" meant two things: greedy evaluations are learner.evaluate_every, "
             "snapshots output.snapshot_interval)";
  return "";
}

}  // namespace hybridlearn
