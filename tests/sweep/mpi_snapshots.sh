#!/usr/bin/env bash
# MPI sweeps snapshot and resume (docs/reliability.md, "MPI"): with 3 ranks (rank 0 writes, two
# workers train with snapshots every 0.1 s),
#  1. SIGTERM to mpirun: every rank stops, the workers write a snapshot of each running batch, the
#     job exits, and `mpirun -np 2 ... --resume` finishes with results.csv byte-identical to a
#     plain run, having run fewer updates than the whole sweep;
#  2. SIGKILL of one worker rank: the job ends within 15 s with mpirun naming the lost rank, the
#     rows and snapshots already written survive, and the resume is byte-identical too.
# Usage: mpi_snapshots.sh HYBRIDLEARN CONFIG WORKDIR
set -euo pipefail
shopt -s nullglob
hl=$1 cfg=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
export ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0"  # Open MPI's plug-ins: see mpi_sweep.sh
mpi=(mpirun --allow-run-as-root --oversubscribe)
"$hl" sweep "$cfg" --out "$work/plain" --quiet --threads 2 > "$work/plain.txt"
all=$(sed -n 's/.* \([0-9]*\) updates in .*/\1/p' "$work/plain.txt")

# The workers' own PIDs (rank >= 1), from their environment.
worker_pid() {
  for p in $(pgrep -f "hybridlearn sweep $cfg --out $1" || true); do
    r=$(tr '\0' '\n' < "/proc/$p/environ" 2>/dev/null | sed -n 's/^OMPI_COMM_WORLD_RANK=//p')
    [ "${r:-0}" -ge 1 ] && { echo "$p $r"; return; }
  done
}
wait_for_snapshot() {  # until a worker has written a snapshot (at most 20 s)
  for _ in $(seq 200); do
    s=("$1"/snapshots/*.snap)
    [ ${#s[@]} -gt 0 ] && return 0
    sleep 0.1
  done
  echo "no snapshot appeared in $1"; exit 1
}
resume() {  # $1: dir; the resume must equal the plain run and leave no snapshot behind
  "${mpi[@]}" -np 2 "$hl" sweep "$cfg" --out "$1" --resume --quiet --threads 1 > "$1.resume.txt"
  cmp "$work/plain/results.csv" "$1/results.csv"
  s=("$1"/snapshots/*.snap)
  [ ${#s[@]} -eq 0 ] || { echo "$1: snapshots left after the sweep finished"; exit 1; }
  ran=$(sed -n 's/.* \([0-9]*\) updates in .*/\1/p' "$1.resume.txt")
  [ "$ran" -lt "$all" ] || { echo "$1: the resume ran $ran updates, the whole sweep is $all"; exit 1; }
  echo "$ran"
}

d=$work/sigterm
"${mpi[@]}" -np 3 "$hl" sweep "$cfg" --out "$d" --quiet --threads 1 --snapshot-interval 0.1 > /dev/null 2>&1 &
pid=$!
wait_for_snapshot "$d"
sleep 0.3
kill -TERM "$pid"
rc=0
wait "$pid" || rc=$?
[ "$rc" -ne 0 ] || { echo "SIGTERM: mpirun exited 0 (the sweep finished first?)"; exit 1; }
grep -q '"status": "interrupted"' "$d/manifest.json"
s=("$d"/snapshots/*.snap)
rows=$(( $(wc -l < "$d/results.csv") - 1 ))
ran=$(resume "$d")
echo "SIGTERM to mpirun: exit $rc, ${#s[@]} snapshots and $rows rows on disk; the resume ran $ran of $all updates, results.csv identical"

d=$work/lost-rank
"${mpi[@]}" -np 3 "$hl" sweep "$cfg" --out "$d" --quiet --threads 1 --snapshot-interval 0.1 > "$d.txt" 2>&1 &
pid=$!
wait_for_snapshot "$d"
read -r victim victim_rank <<< "$(worker_pid "$d")"
[ -n "$victim" ] || { echo "lost rank: no worker rank found"; exit 1; }
kill -KILL "$victim"
killed=$(date +%s%N)
rc=0
for _ in $(seq 150); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
kill -0 "$pid" 2>/dev/null && { echo "lost rank: the job still runs 15 s after the kill"; kill -KILL "$pid"; exit 1; }
wait "$pid" || rc=$?
took=$(( ($(date +%s%N) - killed) / 1000000 ))
[ "$rc" -ne 0 ] || { echo "lost rank: mpirun exited 0"; exit 1; }
# (Open MPI 4.1 names the rank; the PID it prints for a killed process may be 0.)
grep -q "process rank $victim_rank with PID" "$d.txt" || { cat "$d.txt"; echo "lost rank: mpirun did not name rank $victim_rank"; exit 1; }
s=("$d"/snapshots/*.snap)
rows_kept=$(( $(wc -l < "$d/results.csv") - 1 ))
ran=$(resume "$d")
echo "SIGKILL of rank $victim_rank (PID $victim): mpirun exited $rc after $took ms, saying \"$(grep -o "process rank $victim_rank with PID.*" "$d.txt")\"; $rows_kept rows and ${#s[@]} snapshots on disk; the resume ran $ran of $all updates, results.csv identical"
echo "PASS (mpi snapshots)"
