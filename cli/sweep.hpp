#pragma once
// `hybridlearn sweep CONFIG.toml [--out DIR] [--shard I/N] [--threads T] [--resume]` and
// `hybridlearn merge DIR... [--out DIR]` (docs/sweeps.md, docs/cluster.md).
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace hybridlearn::cli {

struct SweepCliOptions {
  std::string config;
  std::string out = "sweep-out";
  std::string shard;  // "I/N"; empty: SLURM_ARRAY_TASK_* when set, else 0/1
  int threads = 0;
  int batch = 0;
  bool resume = false;
  bool quiet = false;
  double flush_interval = 1.0;
  std::optional<double> snapshot_interval;  // unset: the config's output.snapshot_interval
  std::string command_line;
};
struct MergeCliOptions {
  std::vector<std::string> dirs;
  std::string out;
};

void add_sweep_options(CLI::App& sub, SweepCliOptions& o);
void add_merge_options(CLI::App& sub, MergeCliOptions& o);
int run_sweep_command(const SweepCliOptions& o);
int run_merge_command(const MergeCliOptions& o);

}  // namespace hybridlearn::cli
