#pragma once
// `hybridlearn help completion`: a bash completion script generated from the command line itself
// (every subcommand and its flags, from the CLI11 app) and the parameter schema (the names a
// choice key takes, true/false for a boolean key), so it cannot fall behind either.
#include <string>

#include <CLI/CLI.hpp>

namespace hybridlearn::cli {

std::string bash_completion(const CLI::App& app);

}  // namespace hybridlearn::cli
