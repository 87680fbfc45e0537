#!/usr/bin/env bash
# `mpirun -np 2 hybridlearn sweep` (rank 0 writes, rank 1 trains) gives the same results.csv as a
# plain run. Usage: mpi_sweep.sh HYBRIDLEARN CONFIG WORKDIR
set -euo pipefail
hl=$1 cfg=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
"$hl" sweep "$cfg" --out "$work/plain" --quiet >/dev/null
# Under ASan (preset asan), LeakSanitizer cannot judge Open MPI: its dlopened plug-ins keep
# allocations past MPI_Finalize, and their one-frame stacks cannot be symbolised or suppressed.
# Leak checking stays on for every other test (the same sweep code without MPI); the rest of ASan
# stays on here.
ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0" \
  mpirun --allow-run-as-root --oversubscribe -np 2 "$hl" sweep "$cfg" --out "$work/mpi" --quiet --threads 1
cmp "$work/plain/results.csv" "$work/mpi/results.csv"
grep -q '"mpi_ranks": 2' "$work/mpi/manifest.json"
echo "mpirun -np 2: results.csv identical to the plain run"
