#include "sweep.hpp"

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/sweep/config.hpp"
#include "hybridlearn/sweep/runner.hpp"
#include "mpi_sweep.hpp"

namespace hybridlearn::cli {
namespace {

std::atomic<bool> g_stop{false};

// SIGTERM (Slurm's preemption) and SIGINT: no new batches, and the running ones write a snapshot
// at their next standstill and stop (docs/reliability.md), so --resume continues them mid-run.
extern "C" void on_signal(int sig) {
  g_stop.store(true);
  // A second Ctrl-C kills at once (the default action).
  std::signal(sig, SIG_DFL);
}

std::string fmt_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--";
  char buf[32];
  const long t = std::lround(s);
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t / 60) % 60);
  else if (t >= 60) std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  else std::snprintf(buf, sizeof buf, "%lds", t);
  return buf;
}

// A bar redrawn in place on a terminal; a plain line every 10 s otherwise (logs, Slurm).
class Progress {
 public:
  explicit Progress(bool quiet) : quiet_(quiet), tty_(::isatty(STDERR_FILENO) != 0) {}
  void operator()(const SweepProgress& p) {
    if (quiet_) return;
    const int fresh = p.done - p.resumed;
    const double rate = p.elapsed_s > 0 ? p.updates / p.elapsed_s : 0;
    const double eta = fresh > 0 ? p.elapsed_s * (p.total - p.done) / fresh : NAN;
    if (tty_) {
      if (p.elapsed_s - last_ < 0.2 && p.done < p.total) return;
      last_ = p.elapsed_s;
      const int width = 30;
      const int fill = p.total ? width * p.done / p.total : width;
      std::fprintf(stderr, "\r[%.*s%*s] %d/%d learners  %.3g updates/s  ETA %s   ", fill,
                   "##############################", width - fill, "", p.done, p.total, rate, fmt_duration(eta).c_str());
      if (p.done == p.total) std::fputc('\n', stderr);
    } else {
      if (p.elapsed_s - last_ < 10 && p.done < p.total && p.done != 0) return;
      last_ = p.elapsed_s;
      std::fprintf(stderr, "hybridlearn sweep: %d/%d learners done (%d resumed), %.3g updates/s, elapsed %s, ETA %s\n",
                   p.done, p.total, p.resumed, rate, fmt_duration(p.elapsed_s).c_str(), fmt_duration(eta).c_str());
    }
    std::fflush(stderr);
  }

 private:
  bool quiet_, tty_;
  double last_ = -1e9;
};

int env_int(const char* name, bool& present) {
  const char* v = std::getenv(name);
  present = v && *v;
  if (!present) return 0;
  char* end = nullptr;
  const long x = std::strtol(v, &end, 10);
  if (*end != '\0') throw ValidationError(name, std::string("is '") + v + "', expected an integer");
  return static_cast<int>(x);
}

// --shard, else a Slurm job array: task ID minus the array's first ID, of the array's task count.
ShardSpec shard_of(const SweepCliOptions& o) {
  if (!o.shard.empty()) return parse_shard(o.shard, "--shard");
  bool has_id = false, has_count = false, has_min = false;
  const int id = env_int("SLURM_ARRAY_TASK_ID", has_id);
  const int count = env_int("SLURM_ARRAY_TASK_COUNT", has_count);
  const int min = env_int("SLURM_ARRAY_TASK_MIN", has_min);
  if (!has_id) return {};
  if (!has_count) throw ValidationError("SLURM_ARRAY_TASK_COUNT", "is not set but SLURM_ARRAY_TASK_ID is");
  return parse_shard(std::to_string(id - min) + "/" + std::to_string(count),
                     "SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN / SLURM_ARRAY_TASK_COUNT");
}

}  // namespace

void add_sweep_options(CLI::App& sub, SweepCliOptions& o) {
  sub.add_option("config", o.config, "The sweep's TOML file (docs/sweeps.md)")->required();
  sub.add_option("--out", o.out, "Output directory (results.csv, manifest.json, traces/)")->capture_default_str();
  sub.add_option("--shard", o.shard,
                 "Run only learners with index = I (mod N), into OUT/shard-I-of-N (default: from "
                 "SLURM_ARRAY_TASK_ID/COUNT/MIN when set)");
  sub.add_option("--threads", o.threads, "Worker threads (0: all)")->capture_default_str();
  sub.add_option("--batch", o.batch, "Learners per batch (0: the config's 'batch', default 8)")->capture_default_str();
  sub.add_flag("--resume", o.resume, "Continue the sweep in OUT: skip the learners already in its results.csv");
  sub.add_flag("--quiet", o.quiet, "No progress output");
  sub.add_option("--flush-interval", o.flush_interval, "Seconds between rewrites of results.csv")->capture_default_str();
  sub.add_option("--snapshot-interval", o.snapshot_interval,
                 "Seconds between in-flight snapshots of running batches (default: output.snapshot_interval, 60; "
                 "0: only on SIGTERM/SIGINT)");
}

void add_merge_options(CLI::App& sub, MergeCliOptions& o) {
  sub.add_option("dirs", o.dirs, "Shard directories (or a sweep directory holding shard-I-of-N/)")->required();
  sub.add_option("--out", o.out, "Where the merged results.csv and manifest.json go (default: the first directory "
                                 "when it holds the shards, else ./merged)");
}

int run_sweep_command(const SweepCliOptions& o) {
  if (o.threads < 0) throw ValidationError("--threads", "must be >= 0");
  if (o.batch < 0) throw ValidationError("--batch", "must be >= 0");
  if (!(o.flush_interval >= 0) || !std::isfinite(o.flush_interval))
    throw ValidationError("--flush-interval", "must be finite and >= 0");
  if (o.snapshot_interval && !(*o.snapshot_interval >= 0 && std::isfinite(*o.snapshot_interval)))
    throw ValidationError("--snapshot-interval", "must be finite and >= 0");
  const SweepConfig config = parse_sweep_config(o.config);
  SweepOptions so;
  if (o.snapshot_interval) so.snapshot_interval_s = *o.snapshot_interval;
  so.snapshot_now = &g_stop;
  so.out_dir = o.out;
  so.threads = o.threads;
  so.batch = o.batch;
  so.resume = o.resume;
  so.flush_interval_s = o.flush_interval;
  so.command_line = o.command_line;
  so.cancel = &g_stop;
  Progress progress(o.quiet);
  so.progress = [&progress](const SweepProgress& p) { progress(p); };
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  // A file-size limit (ulimit -f) must be a write error naming the file (EFBIG), not a kill.
  std::signal(SIGXFSZ, SIG_IGN);

  if (mpi_world_size() > 1) return run_sweep_mpi(config, so, shard_of(o));
  so.shard = shard_of(o);
  const SweepSummary s = run_sweep(config, so);
  std::fprintf(stdout,
               "hybridlearn sweep: %s: %d learners (%d resumed, %d run), %d converged, %d failed; %ld updates in "
               "%.1f s; results in %s/results.csv\n",
               config.name.empty() ? o.config.c_str() : config.name.c_str(), s.total, s.resumed, s.ran, s.periodic,
               s.failed, s.updates, s.wall_s, s.dir.c_str());
  if (s.snapshots > 0)
    std::fprintf(stdout, "hybridlearn sweep: %ld in-flight snapshots written (the last %zu bytes)\n", s.snapshots,
                 s.snapshot_bytes);
  if (s.cancelled) {
    std::fprintf(stderr, "hybridlearn sweep: interrupted; %d of %d learners are in %s/results.csv and the running "
                         "batches in %s/snapshots; run again with --resume to finish\n", s.resumed + s.ran, s.total,
                 s.dir.c_str(), s.dir.c_str());
    return 130;
  }
  if (s.failed)
    std::fprintf(stderr, "hybridlearn sweep: %d learners failed (status 'failed', reason in the failure column)\n",
                 s.failed);
  return 0;  // failed lanes are results, not a failed sweep (docs/sweeps.md)
}

int run_merge_command(const MergeCliOptions& o) {
  std::string out = o.out;
  if (out.empty()) out = o.dirs.size() == 1 ? o.dirs[0] : "merged";
  const MergeSummary m = merge_sweeps(o.dirs, out);
  std::fprintf(stdout, "hybridlearn merge: %d shards, %d learners -> %s\n", m.shards, m.learners, m.results_path.c_str());
  return 0;
}

}  // namespace hybridlearn::cli
