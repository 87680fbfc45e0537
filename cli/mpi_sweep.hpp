#pragma once
// `mpirun -np R hybridlearn sweep ...`: rank 0 hands out learners and writes the sweep's files,
// ranks 1..R-1 train them. Built when HYBRIDLEARN_MPI is on (CMake finds Open MPI); otherwise a
// launch under mpirun with more than one rank is refused instead of R copies writing one directory.
#include "hybridlearn/sweep/config.hpp"
#include "hybridlearn/sweep/runner.hpp"

namespace hybridlearn::cli {

// Ranks in this launch: 1 when not started by mpirun (MPI is then never initialised).
int mpi_world_size();
int run_sweep_mpi(const SweepConfig& config, SweepOptions options, ShardSpec shard);
void mpi_finalize_if_started();

}  // namespace hybridlearn::cli
