#include "mpi_sweep.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/sweep/results.hpp"
#include "hybridlearn/sweep/runner.hpp"
#include "hybridlearn/sweep/snapshots.hpp"

#ifdef HYBRIDLEARN_HAVE_MPI
#include <mpi.h>
#endif

namespace hybridlearn::cli {
namespace {

// Launchers set these before main(); reading them avoids initialising MPI in a plain run.
int launcher_world_size() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", "MPI_LOCALNRANKS"}) {
    if (const char* v = std::getenv(name)) {
      const int n = std::atoi(v);
      if (n > 0) return n;
    }
  }
  return 1;
}

#ifdef HYBRIDLEARN_HAVE_MPI
bool g_started = false;
enum Tag : int { kReady = 1, kResult = 2, kWork = 3, kStop = 4 };

void send_string(const std::string& s, int dest, int tag) {
  MPI_Send(s.data(), static_cast<int>(s.size()), MPI_CHAR, dest, tag, MPI_COMM_WORLD);
}
std::string recv_string(MPI_Status& st) {
  int n = 0;
  MPI_Get_count(&st, MPI_CHAR, &n);
  std::string s(static_cast<std::size_t>(n), '\0');
  MPI_Recv(s.data(), n, MPI_CHAR, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return s;
}
#endif

}  // namespace

int mpi_world_size() {
  const int n = launcher_world_size();
  if (n <= 1) return 1;
#ifdef HYBRIDLEARN_HAVE_MPI
  if (!g_started) {
    MPI_Init(nullptr, nullptr);
    g_started = true;
    std::atexit(mpi_finalize_if_started);
  }
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  return size;
#else
  throw ValidationError("mpirun", "this hybridlearn was built without MPI (HYBRIDLEARN_MPI=OFF); use --shard I/N per "
                                  "process instead (docs/cluster.md)");
#endif
}

void mpi_finalize_if_started() {
#ifdef HYBRIDLEARN_HAVE_MPI
  if (g_started) {
    int finalized = 0;
    MPI_Finalized(&finalized);
    if (!finalized) MPI_Finalize();
  }
#endif
}

#ifdef HYBRIDLEARN_HAVE_MPI
namespace {

// A worker rank: asks for batches (saying how many it runs at once), trains them with snapshots
// in the sweep's snapshot directory, and sends each batch's rows back in one message, so that
// rank 0 never writes part of a batch (its snapshot and its rows never disagree on disk).
void mpi_worker(const SweepConfig& config, const SweepOptions& o, const std::string& dir, int batch) {
  MPI_Barrier(MPI_COMM_WORLD);  // rank 0 has made the directory and pruned the stale snapshots
  SnapshotStore store(dir + "/snapshots", config.config_hash);
  MPI_Barrier(MPI_COMM_WORLD);  // every rank's store cleared the cut-short writes before any saves
  RunOptions ro = sweep_run_options(config, o, dir, store);
  ro.batch = batch;
  std::string rows;  // "index\nrow" of the batch that is finishing
  ro.after_batch = [&rows](long restored_hits) {
    send_string(std::to_string(restored_hits) + "\n" + rows, 0, kResult);
    rows.clear();
  };
  const int slots = std::max(1, o.threads > 0 ? o.threads : static_cast<int>(std::thread::hardware_concurrency()));
  while (true) {
    MPI_Send(&slots, 1, MPI_INT, 0, kReady, MPI_COMM_WORLD);
    MPI_Status st;
    MPI_Probe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &st);
    if (st.MPI_TAG == kStop) {
      MPI_Recv(nullptr, 0, MPI_CHAR, 0, kStop, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      return;
    }
    int n = 0;
    MPI_Get_count(&st, MPI_INT, &n);
    std::vector<int> idx(static_cast<std::size_t>(n));
    MPI_Recv(idx.data(), n, MPI_INT, 0, kWork, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    run_learners(config, idx, ro, [&rows](int i, const std::string& row, const LaneResult&) {
      rows += std::to_string(i) + "\n" + row;
    });
  }
}

// A batch's rows from a worker: its restored hits, then "index\nrow" pairs.
void add_batch_rows(const std::string& msg, int from, const SweepConfig& config, SweepWriter& w, int& ran) {
  std::size_t pos = msg.find('\n');
  if (pos == std::string::npos) throw Error("MPI: malformed result message from rank " + std::to_string(from));
  w.updates -= std::atol(msg.substr(0, pos).c_str());  // run before the snapshot it resumed from
  while (++pos < msg.size()) {
    const std::size_t nl = msg.find('\n', pos), end = nl == std::string::npos ? nl : msg.find('\n', nl + 1);
    int i = 0;
    if (end == std::string::npos || std::sscanf(msg.c_str() + pos, "%d", &i) != 1)
      throw Error("MPI: malformed result message from rank " + std::to_string(from));
    const std::string row = msg.substr(nl + 1, end - nl);
    // The row itself carries the result (core/result.hpp): no second encoding to keep in step.
    w.add(i, row, parse_result_row(split_csv_line(row.substr(0, row.size() - 1)), config.coord_names.size(),
                                   config.wall_time));
    ++ran;
    pos = end;
  }
}

}  // namespace
#endif

int run_sweep_mpi(const SweepConfig& config, SweepOptions o, ShardSpec shard) {
#ifndef HYBRIDLEARN_HAVE_MPI
  (void)config, (void)o, (void)shard;
  throw ValidationError("mpirun", "built without MPI");
#else
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  o.shard = shard;
  o.mpi_ranks = size;
  const std::string dir = shard_dir(o.out_dir, shard);
  const int batch = o.batch > 0 ? o.batch : config.batch;
  if (rank != 0) {
    mpi_worker(config, o, dir, batch);
    return 0;
  }

  // Rank 0: the only writer of results.csv and manifest.json, and the pruner of snapshots.
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<int> mine = shard_learners(config, shard);
  SweepWriter w(config, o, dir, static_cast<int>(mine.size()));
  SnapshotStore store(dir + "/snapshots", config.config_hash);
  const auto in_results = [&w](int i) { return w.has(i); };
  store.prune(in_results);
  MPI_Barrier(MPI_COMM_WORLD);
  MPI_Barrier(MPI_COMM_WORLD);
  std::vector<int> todo;
  for (int i : mine)
    if (!w.has(i)) todo.push_back(i);
  // The batches a single process would cut (run_learners), so a snapshot is found on any resume.
  const std::vector<std::vector<int>> batches = batches_of(config, todo, batch);
  std::size_t next = 0;
  int stopped = 0, ran = 0;
  bool told_stop = false;
  while (stopped < size - 1) {
    int flag = 0;
    MPI_Status st;
    MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st);
    const bool cancel = o.cancel && o.cancel->load();
    if (cancel && !told_stop) {  // SIGTERM: what has arrived goes to disk now, before any SIGKILL
      w.flush("interrupted");
      told_stop = true;
    }
    if (!flag) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));  // do not spin a core
      continue;
    }
    if (st.MPI_TAG == kResult) {
      add_batch_rows(recv_string(st), st.MPI_SOURCE, config, w, ran);
      if (w.flush_if_due() || cancel) {
        if (cancel) w.flush("interrupted");
        store.rescan();
        store.prune(in_results);
      }
      if (o.progress)
        o.progress(w.progress(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()));
    } else {  // kReady, with how many batches the worker runs at once
      int slots = 1;
      MPI_Recv(&slots, 1, MPI_INT, st.MPI_SOURCE, kReady, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      std::vector<int> work;
      for (int b = 0; b < std::max(1, slots) && next < batches.size() && !cancel; ++b, ++next)
        work.insert(work.end(), batches[next].begin(), batches[next].end());
      if (!work.empty()) {
        MPI_Send(work.data(), static_cast<int>(work.size()), MPI_INT, st.MPI_SOURCE, kWork, MPI_COMM_WORLD);
      } else {
        MPI_Send(nullptr, 0, MPI_CHAR, st.MPI_SOURCE, kStop, MPI_COMM_WORLD);
        ++stopped;
      }
    }
  }
  const bool cancelled = w.rows() < static_cast<int>(mine.size());
  w.flush(cancelled ? "interrupted" : "complete");
  store.rescan();  // every worker has stopped: no write is in flight
  store.prune(in_results);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::fprintf(stdout,
               "hybridlearn sweep: %s: %zu learners (%d resumed, %d run on %d worker ranks), %d converged, %d failed; "
               "%ld updates in %.1f s; results in %s/results.csv\n",
               config.name.c_str(), mine.size(), w.resumed(), ran, size - 1, w.periodic(), w.failed(), w.updates,
               wall, dir.c_str());
  return cancelled ? 130 : 0;
#endif
}

}  // namespace hybridlearn::cli
