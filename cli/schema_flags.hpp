#pragma once
// CLI flags derived from the parameter schema (core/schema.hpp): one option per key, spelled by
// flag_of(), its help and default taken from the KeySpec. After parsing, the given flags become
// "section.key" settings, exactly what a sweep's TOML file would hold.
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "hybridlearn/sweep/config.hpp"

namespace hybridlearn::cli {

class SchemaFlags {
 public:
  // One flag per key of `keys` in `section` (a key already added, e.g. "boundaries" of two
  // systems, gets one flag whose help names both). `note` is appended to each help line.
  // show_range false: the range is left to `note` (system keys whose systems bound them differently).
  void add(CLI::App& app, const std::string& section, const std::vector<KeySpec>& keys, const std::string& note = "",
           bool show_range = true);
  // Every system's keys, for --system X: the help says which systems have each key.
  void add_system_keys(CLI::App& app);
  // The flags given on the command line, parsed by their KeySpec (throws ValidationError naming the flag).
  Settings given() const;

 private:
  struct Entry {
    std::string section;
    KeySpec spec;
    std::string text;  // the word given
    CLI::Option* option = nullptr;
  };
  std::map<std::string, Entry> entries_;  // by path
};

// The flag spelling of a key path ("learner.alpha" -> "--alpha"); other culprits unchanged.
std::string flag_for_culprit(const std::string& culprit);
// Rethrows a ValidationError whose culprit is a key path with the path's flag spelling.
[[noreturn]] void rethrow_as_flag(const ValidationError& e);

}  // namespace hybridlearn::cli
