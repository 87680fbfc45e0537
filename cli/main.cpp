// hybridlearn: the command-line front end. Each subcommand parses its flags (CLI11), builds the
// learners' problems, runs them, and prints a summary. Errors in the input exit with status 2 and
// a message naming the flag or value at fault.
#include <malloc.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/base/simd_target.hpp"
#include "hybridlearn/core/schema.hpp"
#include "hybridlearn/sweep/config.hpp"
#include "hybridlearn/sweep/results.hpp"
#include "mpi_sweep.hpp"
#include "robot.hpp"
#include "robot_emulator.hpp"
#include "simulate.hpp"
#include "completion.hpp"
#include "sweep.hpp"
#include "search.hpp"
#include "train.hpp"

namespace hl = hybridlearn;

namespace {

// Which code runs: the SIMD target the kernels dispatch to is part of what produced a number.
std::string version_text() {
  std::string simd;
  try {
    simd = hl::simd_summary();
  } catch (const std::exception& e) {
    simd = std::string("unavailable: ") + e.what();
  }
  return std::string("hybridlearn ") + HYBRIDLEARN_VERSION + " (" + HYBRIDLEARN_GIT_COMMIT + ")\nsimd: " + simd;
}

}  // namespace

namespace {
// "--checkpoint-hits: renamed --evaluate-every ..." for a flag renamed since 0.1 (schema.hpp
// renamed_keys, and train's --checkpoints file), else "".
std::string renamed_flag(int argc, char** argv) {
  auto flag_of = [](const std::string& path) {
    std::string f = "--" + path.substr(path.find('.') + 1);
    std::replace(f.begin(), f.end(), '_', '-');
    return f;
  };
  std::vector<std::pair<std::string, std::string>> renamed{{"--checkpoints", "--evaluations"}};
  for (const hl::RenamedKey& r : hl::renamed_keys()) renamed.emplace_back(flag_of(r.old_path), flag_of(r.new_path));
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i], name = arg.substr(0, arg.find('='));
    if (name == "--fixed-offsets")  // the search's keys are schema keys now: a flag is a key's value
      return name + ": renamed --search-offsets false (search.search_offsets in a sweep's [search])";
    for (const auto& [old, now] : renamed)
      if (name == old) return old + ": renamed " + now + " (\"checkpoint\" meant two things: greedy evaluations are --evaluate-every "
                                                     "and --evaluations, snapshots --snapshot-interval)";
  }
  return "";
}
// "hybridlearn: did you mean --boundaries? (--bondaries is no flag of train)" for the first word
// that looks like a flag of the chosen subcommand but is none; "" otherwise.
std::string flag_hint(const CLI::App& app, int argc, char** argv) {
  const CLI::App* sub = nullptr;
  for (const CLI::App* s : app.get_subcommands({})) {
    for (int i = 1; i < argc && !sub; ++i)
      if (argv[i] == s->get_name()) sub = s;
  }
  if (!sub) return "";
  std::vector<std::string> names;
  for (const CLI::Option* o : sub->get_options())
    for (const std::string& n : o->get_lnames()) names.push_back(n);
  for (int i = 1; i < argc; ++i) {
    std::string w = argv[i];
    if (w.rfind("--", 0) != 0 || w.size() < 3) continue;
    w = w.substr(2, w.find('=') == std::string::npos ? std::string::npos : w.find('=') - 2);
    if (std::find(names.begin(), names.end(), w) != names.end()) continue;
    const std::string near = hl::nearest_name(w, names);
    if (!near.empty())
      return "hybridlearn: did you mean --" + near + "? (--" + w + " is no flag of " + sub->get_name() + ")";
  }
  return "";
}
}  // namespace

int main(int argc, char** argv) {
  // A batch's buffers (tens of MB for wide batches or large N) are freed and allocated again for
  // every batch; above glibc's mmap threshold each round trip is fresh pages and a page fault per
  // 4 KiB. Keep them in the heap and keep the heap: the next batch reuses warm memory.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  CLI::App app{"hybridlearn: learn switching policies and decision boundaries of hybrid robots\n"
               "(O'Flaherty & Egerstedt, \"Low-Dimensional Learning for Complex Robots\")"};
  app.require_subcommand(1);
  app.set_version_flag("--version", [] { return version_text(); });
  hl::cli::TrainOptions o;
  auto* train = app.add_subcommand("train", "Learn a system with Algorithm 1 and report the greedy policy's rate "
                                            "(a one-point sweep; every key of docs/sweeps.md is a flag)");
  hl::cli::add_train_options(*train, o);
  hl::cli::SearchCliOptions sco;
  auto* search = app.add_subcommand("search", "Search the learner's policy class directly (tables and offsets) for the "
                                              "ceiling its controllers allow, per trial of the same flags as train");
  hl::cli::add_search_options(*search, sco);
  auto* help = app.add_subcommand("help", "Reference: `hybridlearn help keys` prints every key with its type, default and "
                                          "range; `hybridlearn help columns` every column of results.csv");
  std::string topic;
  help->add_option("topic", topic, "keys, columns, or completion (a bash completion script: source <(hybridlearn help completion))")
      ->required()
      ->check(CLI::IsMember({"keys", "columns", "completion"}));
  hl::cli::SimulateOptions so;
  auto* sim = app.add_subcommand("simulate", "Replay a controller sequence, or fly a learned policy file (--policy), and print the states");
  hl::cli::add_simulate_options(*sim, so);
  hl::cli::SweepCliOptions swo;
  auto* sweep = app.add_subcommand("sweep", "Run a TOML-defined sweep of learners into a results directory (docs/sweeps.md)");
  hl::cli::add_sweep_options(*sweep, swo);
  hl::cli::MergeCliOptions mo;
  auto* merge = app.add_subcommand("merge", "Join the shard directories of one sweep into one results.csv");
  hl::cli::add_merge_options(*merge, mo);
  for (int i = 0; i < argc; ++i) swo.command_line += (i ? " " : "") + std::string(argv[i]);
  hl::cli::RobotOptions ro;
  auto* robot = app.add_subcommand("robot", "Learn on a real two-servo robot over a serial link (docs/robot-protocol.md)");
  hl::cli::add_robot_options(*robot, ro);
  hl::cli::RobotEmulatorOptions eo;
  auto* emu = app.add_subcommand("robot-emulator", "Simulate the robot on a pseudo-terminal for `hybridlearn robot --port`");
  hl::cli::add_robot_emulator_options(*emu, eo);
  if (const std::string old = renamed_flag(argc, argv); !old.empty()) {
    std::fprintf(stderr, "hybridlearn: error: %s\n", old.c_str());
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (app.exit(e) == 0) return 0;  // --help, --version
    if (const std::string hint = flag_hint(app, argc, argv); !hint.empty()) std::fprintf(stderr, "%s\n", hint.c_str());
    return 2;  // bad input, as every other error (docs/sweeps.md)
  }
  try {
    hl::active_simd_target();  // a bad HYBRIDLEARN_SIMD fails here, before any work
    if (*train) return hl::cli::run_train(o);
    if (*search) return hl::cli::run_search(sco);
    if (*help) {
      const std::string text = topic == "keys" ? hl::keys_markdown()
                               : topic == "columns" ? hl::results_markdown()
                                                    : hl::cli::bash_completion(app);
      return std::printf("%s", text.c_str()) < 0;
    }
    if (*sim) return hl::cli::run_simulate(so);
    if (*sweep) return hl::cli::run_sweep_command(swo);
    if (*merge) return hl::cli::run_merge_command(mo);
    if (*robot) return hl::cli::run_robot(ro);
    if (*emu) return hl::cli::run_robot_emulator(eo);
  } catch (const hl::Error& e) {
    std::fprintf(stderr, "hybridlearn: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hybridlearn: error: %s\n", e.what());
    return 2;
  }
  return 0;
}
