#pragma once
// Runs a parsed sweep (sweep/config.hpp) on the batch trainer and writes its directory:
//   results.csv    one row per finished learner, sorted by index (sweep/results.hpp)
//   manifest.json  the parsed config, version, git commit, machine, threads, times, totals
//   traces/learner-<i>.csv  per-hit traces of the learners named in [output] traces
//   policies/learner-<i>.json  with [output] policies = true: each learner's final policy
//                  (sweep/policy_file.hpp), written before its row
// Both files are replaced atomically (temp file + rename) at most every flush_interval_s while
// learners finish, and at the end, so a crash loses at most that much finished work and never
// leaves a torn row. --resume reads results.csv back, checks it belongs to the same configuration
// (config hash, shard) and runs only the learners missing from it; since a learner's row depends
// only on the config and its index, a resumed sweep's file is byte-identical to an uninterrupted
// one (with [output] wall_time = false; otherwise the wall_s column differs).
//
// Shards: shard I of N runs the learners whose index = I (mod N) and writes into
// OUT/shard-I-of-N/; merge_sweeps() joins complete shards into one directory.
#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "hybridlearn/drivers/trainer.hpp"
#include "hybridlearn/integrators/factory.hpp"
#include "hybridlearn/sweep/config.hpp"
#include "hybridlearn/sweep/policy_file.hpp"
#include "hybridlearn/sweep/snapshots.hpp"

namespace hybridlearn {

struct ShardSpec {
  int index = 0;  // I, 0-based
  int count = 1;  // N
};
// Parses "I/N" (0 <= I < N); throws ValidationError(culprit, ...).
ShardSpec parse_shard(const std::string& text, const std::string& culprit);

struct SweepProgress {
  int done = 0;        // learners finished in this shard (resumed ones included)
  int total = 0;       // learners in this shard
  int resumed = 0;     // of `done`, read back from an earlier run
  long updates = 0;    // learning updates run by this process so far
  double elapsed_s = 0;
};

struct SweepOptions {
  std::string out_dir = "sweep-out";
  ShardSpec shard;
  int threads = 0;     // 0: all hardware threads
  int batch = 0;       // learners per batch; 0: the config's
  bool resume = false;
  double flush_interval_s = 1.0;
  const std::atomic<bool>* cancel = nullptr;  // set to stop after the running batches
  std::function<void(const SweepProgress&)> progress;
  // In-flight snapshots (sweep/snapshots.hpp): every snapshot_interval_s (< 0: the config's
  // output.snapshot_interval; 0: only when snapshot_now is set), and once snapshot_now is set
  // (SIGTERM, SIGINT), after which running batches stop.
  double snapshot_interval_s = -1.0;
  const std::atomic<bool>* snapshot_now = nullptr;
  std::string command_line;  // recorded in manifest.json
  int mpi_ranks = 0;         // recorded in manifest.json (0: not under MPI)
};

struct SweepSummary {
  std::string dir;     // where results.csv was written
  int total = 0;       // learners in this shard
  int resumed = 0;     // rows read back with --resume
  int ran = 0;         // learners run by this call
  int failed = 0, periodic = 0;  // over every row in the file
  long updates = 0;    // learning updates run by this call (a resumed batch: those after its snapshot)
  long snapshots = 0;  // in-flight snapshots written by this call
  std::size_t snapshot_bytes = 0;  // size of the last one
  double wall_s = 0;
  bool cancelled = false;
};

SweepSummary run_sweep(const SweepConfig& config, const SweepOptions& options);

// ---- pieces, for front ends that distribute learners themselves (MPI) ---------------------------

std::vector<int> shard_learners(const SweepConfig& config, ShardSpec shard);
// Where a shard's files go: out_dir itself, or out_dir/shard-I-of-N when the sweep is sharded.
std::string shard_dir(const std::string& out_dir, ShardSpec shard);

struct RunOptions {
  int threads = 0;  // 0: all hardware threads
  int batch = 0;    // learners per batch; 0: the config's
  std::string trace_dir;   // the traces of config.traces go to trace_dir/learner-<i>.csv ...
  std::string trace_file;  // ... or, when set, learner 0's trace goes here (train --trace)
  std::string trace_culprit = "output.traces";  // names the trace in an error
  // Where no CSV trace is asked for: learner i's trace rows go to trace_sink(i) (null: none);
  // the Python module collects them into numpy arrays this way.
  std::function<TraceSink*(int learner)> trace_sink;
  const std::atomic<bool>* cancel = nullptr;    // set to stop after the running batches
  SnapshotStore* snapshots = nullptr;           // in-flight snapshots of the running batches (null: none)
  // Called (serialised) after the rows of each batch: a writer that flushes here never writes
  // part of a batch's rows, so a batch's snapshot and its rows never disagree on disk.
  // `restored_hits`: of the batch's learning hits, those restored from its snapshot (not run now).
  std::function<void(long restored_hits)> after_batch;
  double snapshot_interval_s = 0.0;
  const std::atomic<bool>* snapshot_now = nullptr;  // without `snapshots`: stop the running batches
  std::atomic<long>* hits = nullptr;  // optional: every boundary hit counted as it happens (progress)
  // Optional: each finished learner's policy (sweep/policy_file.hpp), serialised, before its row.
  std::function<void(const PolicyRecord& policy)> on_policy;
};

// The order run_learners trains `learners` in: one list per integrator (in order of first
// appearance), shapes kept together (stably); and the batches it cuts them into at `batch` lanes
// (0: the config's). A front end that hands out batches (MPI) hands out these, so that a batch's
// snapshot is found again whoever resumes it.
std::vector<std::vector<int>> training_order(const SweepConfig& config, const std::vector<int>& learners);
std::vector<std::vector<int>> batches_of(const SweepConfig& config, const std::vector<int>& learners, int batch);

// Runs `learners` (indices into the sweep) and calls on_row (serialised) as each finishes.
using RowCallback = std::function<void(int learner, const std::string& row, const LaneResult& result)>;
void run_learners(const SweepConfig& config, const std::vector<int>& learners, const RunOptions& options,
                  const RowCallback& on_row);

// Owns one sweep directory: results.csv rows (resumed and new) and manifest.json.
class SweepWriter {
 public:
  // Creates the directory; with resume, reads and checks what is there; without, refuses to
  // overwrite an existing results.csv.
  SweepWriter(const SweepConfig& config, const SweepOptions& options, const std::string& dir, int total);
  bool has(int learner) const { return rows_.count(learner) > 0; }
  int resumed() const { return resumed_; }
  int rows() const { return static_cast<int>(rows_.size()); }
  void add(int learner, const std::string& row, const LaneResult& r);
  SweepProgress progress(double elapsed_s) const;  // this directory's counts, for a progress callback
  bool flush_if_due();          // writes when flush_interval_s has passed since the last write
  void flush(const char* status);  // "running", "complete" or "interrupted"
  std::string results_path() const { return dir_ + "/results.csv"; }
  int failed() const { return failed_; }
  int periodic() const { return periodic_; }  // rows whose learner found its limit cycle (the periodic column)
  long updates = 0;

 private:
  const SweepConfig& config_;
  const SweepOptions& options_;
  std::string dir_, header_, started_;
  int total_, resumed_ = 0, failed_ = 0, periodic_ = 0;
  std::map<int, std::string> rows_;
  double last_flush_ = 0;
};

// A sweep directory's run options (run_sweep's, and each MPI worker's): threads, batch, traces in
// dir/traces, cancellation, snapshots in `snapshots` at the interval, and with [output] policies
// each learner's policy in dir/policies.
RunOptions sweep_run_options(const SweepConfig& config, const SweepOptions& options, const std::string& dir,
                             SnapshotStore& snapshots);

// Joins shard directories (each holding results.csv + manifest.json of the same config hash and
// shard count, together covering every learner exactly once) into out_dir. A directory given
// that holds shard-*-of-* subdirectories stands for all of them. Throws ValidationError naming the
// shard that does not fit (other config, other N, duplicate or missing learners).
struct MergeSummary {
  int shards = 0, learners = 0;
  std::string results_path;
};
MergeSummary merge_sweeps(const std::vector<std::string>& dirs, const std::string& out_dir);

}  // namespace hybridlearn
