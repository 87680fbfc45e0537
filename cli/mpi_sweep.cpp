#include "mpi_sweep.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/sweep/results.hpp"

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
    // Worker: ask for learners, train them, send each row back.
    while (true) {
      MPI_Send(nullptr, 0, MPI_CHAR, 0, kReady, MPI_COMM_WORLD);
      MPI_Status st;
      MPI_Probe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &st);
      if (st.MPI_TAG == kStop) {
        MPI_Recv(nullptr, 0, MPI_CHAR, 0, kStop, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        break;
      }
      int n = 0;
      MPI_Get_count(&st, MPI_INT, &n);
      std::vector<int> idx(static_cast<std::size_t>(n));
      MPI_Recv(idx.data(), n, MPI_INT, 0, kWork, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      RunOptions ro;
      ro.threads = o.threads;
      ro.batch = batch;
      ro.trace_dir = dir + "/traces";
      run_learners(config, idx, ro, [](int i, const std::string& row, const LaneResult&) {
                     send_string(std::to_string(i) + "\n" + row, 0, kResult);
                   });
    }
    return 0;
  }

  // Rank 0: the only writer.
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<int> mine = shard_learners(config, shard);
  SweepWriter w(config, o, dir, static_cast<int>(mine.size()));
  std::vector<int> todo;
  for (int i : mine)
    if (!w.has(i)) todo.push_back(i);
  std::size_t next = 0;
  int stopped = 0, ran = 0;
  const int per_request = 2 * batch;
  while (stopped < size - 1) {
    int flag = 0;
    MPI_Status st;
    MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st);
    if (!flag) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));  // do not spin a core
      continue;
    }
    if (st.MPI_TAG == kResult) {
      const std::string msg = recv_string(st);
      const auto nl = msg.find('\n');
      int i = 0;
      if (nl == std::string::npos || std::sscanf(msg.c_str(), "%d", &i) != 1)
        throw Error("MPI: malformed result message from rank " + std::to_string(st.MPI_SOURCE));
      const std::string row = msg.substr(nl + 1);
      // The row itself carries the result (core/result.hpp): no second encoding to keep in step.
      const LaneResult r = parse_result_row(split_csv_line(row.substr(0, row.size() - 1)), config.coord_names.size(),
                                            config.wall_time);
      w.add(i, row, r);
      ++ran;
      w.flush_if_due();
      if (o.progress)
        o.progress(w.progress(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()));
    } else {  // kReady
      MPI_Recv(nullptr, 0, MPI_CHAR, st.MPI_SOURCE, kReady, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      const bool cancel = o.cancel && o.cancel->load();
      if (next < todo.size() && !cancel) {
        const std::size_t end = std::min(todo.size(), next + static_cast<std::size_t>(per_request));
        MPI_Send(todo.data() + next, static_cast<int>(end - next), MPI_INT, st.MPI_SOURCE, kWork, MPI_COMM_WORLD);
        next = end;
      } else {
        MPI_Send(nullptr, 0, MPI_CHAR, st.MPI_SOURCE, kStop, MPI_COMM_WORLD);
        ++stopped;
      }
    }
  }
  const bool cancelled = w.rows() < static_cast<int>(mine.size());
  w.flush(cancelled ? "interrupted" : "complete");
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
