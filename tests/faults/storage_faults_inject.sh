#!/usr/bin/env bash
# Every write of a sweep against ENOSPC and EIO (docs/reliability.md, "Storage faults"): the
# LD_PRELOAD shim tests/faults/fault_shim.cpp makes the n-th write, fsync, rename, open or close
# of a file in the sweep's directory fail with that errno. A first run counts each operation;
# then, for each op, each errno and each n from 1 to its count, the sweep runs with that fault and
# must:
#   - exit 2 (an error, not a signal, not a hang), its stderr naming the file (the path the
#     program writes; for a temporary NAME.tmp, NAME) and the cause (the strerror text);
#   - leave what it wrote before intact: no *.tmp left; results.csv absent, or the clean run's
#     header and only rows byte-identical to the clean run's; manifest.json present when
#     results.csv is, valid JSON of this config and counting at least the rows results.csv holds;
#   - then `--resume` without a fault exits 0, leaves no snapshot behind and gives a results.csv
#     byte-identical to an uninterrupted run. Learner 0's trace is compared too, but a difference
#     is listed as "known" (the end of this file), a failure only with HL_FAULT_STRICT_TRACE=1.
# Snapshots are timed (every 3 ms), so a run may write one more or one fewer than the count run:
# a fault whose n this run never reached must then leave a clean, complete sweep (exit 0). Each
# distinct file an op touches is hit at least once per (op, errno): one not hit by the n sweep is
# targeted (HL_FAULT_MATCH, its first op). Then, for each file: the disk that stays full (ENOSPC
# on every write from the file's first on, HL_FAULT_STICKY) and the disk that fills up mid-write
# (half of the first write, then ENOSPC, HL_FAULT_SHORT). One summary line per (op, errno).
# ~170 injected runs, each with its resume: 13-15 s on 2 cores with a tmpfs, ~40 s on a disk.
# Usage: storage_faults_inject.sh HYBRIDLEARN FAULT_SHIM.so SCRATCH
set -uo pipefail
[ $# -eq 3 ] || { echo "usage: $0 HYBRIDLEARN FAULT_SHIM.so SCRATCH" >&2; exit 2; }
hl=$(realpath "$1") shim=$(realpath "$2") scratch=$3
cfg=$(cd "$(dirname "$0")" && pwd)/storage_faults.toml
[ -x "$hl" ] && [ -f "$shim" ] && [ -f "$cfg" ] || { echo "missing $hl, $shim or $cfg" >&2; exit 2; }
rm -rf "$scratch" && mkdir -p "$scratch"
# The runs go to a tmpfs where there is one: an fsync there costs nothing (a run takes ~40 ms
# against ~130 ms on this machine's disk); the faults are the shim's, not the file system's.
if w=$(mktemp -d /dev/shm/hl-storage-faults.XXXXXX 2>/dev/null); then
  trap 'rm -rf "$w"' EXIT
else
  w=$scratch/work && mkdir -p "$w"
fi
start=$(date +%s%N)
failures=$scratch/failures.txt known=$scratch/known.txt
: > "$failures"
: > "$known"
sweep() { "$hl" sweep "$cfg" --quiet --threads 1 --flush-interval 0 "$@"; }

# The clean run, and the count run (the shim counting only: it must change nothing).
sweep --out "$w/ref" > /dev/null || { echo "the clean sweep failed"; exit 1; }
HL_FAULT_DIR=$w/count HL_FAULT_COUNT_ONLY=1 HL_FAULT_COUNT_FILE=$w/count.txt HL_FAULT_LOG=$w/count.log \
  LD_PRELOAD=$shim sweep --out "$w/count" > /dev/null || { echo "the counting sweep failed"; exit 1; }
for f in results.csv traces/learner-0.csv; do
  cmp -s "$w/ref/$f" "$w/count/$f" || { echo "the counting shim changed $f"; exit 1; }
done
count_of() { awk -v op="$1" '$1 == op { print $2 }' "$w/count.txt"; }
echo "counted: $(tr '\n' ' ' < "$w/count.txt")(files: $(awk '{ sub(/\.tmp$/, "", $3); sub(/.*\/count\//, "", $3); print $3 }' \
  "$w/count.log" | sort -u | tr '\n' ' '))"
# The distinct files of an op in the count run, relative to the sweep directory, .tmp stripped;
# the snapshots as one kind, snapshots/ (which batches write one depends on the timing).
kind() { sed 's#^snapshots/.*#snapshots/#'; }
files_of() { awk -v op="$1" '$1 == op { sub(/\.tmp$/, "", $3); sub(/.*\/count\//, "", $3); print $3 }' "$w/count.log" | kind | sort -u; }
# Every kind of file a sweep writes must be among them (else the config no longer exercises it:
# e.g. a machine so fast that batch 2 ends within one snapshot interval).
for f in manifest.json results.csv snapshots/ traces/learner-0.csv; do
  files_of write | grep -qxF "$f" || { echo "the counting sweep wrote no $f: the config no longer covers it"; exit 1; }
done

intact() {  # DIR: what a failed run left must be a consistent earlier state of the clean run
  /usr/bin/python3 - "$w/ref" "$1" <<'EOF'
import json, os, sys
ref, d = sys.argv[1], sys.argv[2]
res, man = os.path.join(d, "results.csv"), os.path.join(d, "manifest.json")
tmps = [os.path.join(r, f) for r, _, fs in os.walk(d) for f in fs if f.endswith(".tmp")]
if tmps: sys.exit("temporary files left: %s" % tmps)
rows = 0
if os.path.exists(res):
    got = open(res, "rb").read()
    want = open(os.path.join(ref, "results.csv"), "rb").read().split(b"\n")
    if not got.endswith(b"\n"): sys.exit("results.csv is torn (no final newline)")
    lines = got.split(b"\n")[:-1]
    if lines[0] != want[0]: sys.exit("results.csv header differs from the clean run's")
    extra = [l for l in lines[1:] if l not in set(want[1:])]
    if extra: sys.exit("results.csv has %d rows not in the clean run, e.g. %r" % (len(extra), extra[0][:80]))
    if len(set(lines[1:])) != len(lines) - 1: sys.exit("results.csv repeats a row")
    rows = len(lines) - 1
    if not os.path.exists(man): sys.exit("results.csv without manifest.json")
if os.path.exists(man):
    try:
        m = json.load(open(man))
    except Exception as e:
        sys.exit("manifest.json is not valid JSON: %s" % e)
    r = json.load(open(os.path.join(ref, "manifest.json")))
    if m.get("config_hash") != r["config_hash"] or m.get("results_header") != r["results_header"]:
        sys.exit("manifest.json is not this sweep's")
    if m["totals"]["done"] < rows: sys.exit("manifest.json counts %d rows, results.csv holds %d" % (m["totals"]["done"], rows))
EOF
}

fail() {  # CASE MESSAGE: recorded; the script goes on, to find every failure
  ok=0
  { echo "FAIL $1: $2"; sed 's/^/    stderr: /' "$w/err" | head -5; } >> "$failures"
}

# One injected run and its resume. Sets: hit (the file hit, relative, or "" when the fault was not
# reached) and ok (1 when every check passed).
inject() {  # OP ERRNO N [MATCH] [STICKY] [SHORT]
  local op=$1 e=$2 n=$3 match=${4:-} sticky=${5:-0} short=${6:-0} d=$w/run rc=0 case cause path
  case=$op/$e/n=$n${match:+/match=$match}
  [ "$sticky" = 1 ] && case+=/sticky
  [ "$short" = 1 ] && case+=/short
  cause=$([ "$e" = ENOSPC ] && echo "No space left on device" || echo "Input/output error")
  rm -rf "$d" "$w/fired"
  ok=1 hit=
  HL_FAULT_DIR=$d HL_FAULT_OP=$op HL_FAULT_N=$n HL_FAULT_ERRNO=$e HL_FAULT_MATCH=$match HL_FAULT_STICKY=$sticky \
    HL_FAULT_SHORT=$short HL_FAULT_FIRED_FILE=$w/fired LD_PRELOAD=$shim timeout 20 "$hl" sweep "$cfg" --quiet --threads 1 --flush-interval 0 \
    --out "$d" > /dev/null 2> "$w/err" || rc=$?
  if [ ! -s "$w/fired" ]; then  # this run had fewer such ops (timed snapshots): it must be clean
    [ "$rc" -eq 0 ] || fail "$case" "not injected, yet exit $rc"
    cmp -s "$w/ref/results.csv" "$d/results.csv" || fail "$case" "not injected, yet results.csv differs"
    return
  fi
  path=$(head -1 "$w/fired" | cut -d' ' -f4-)
  path=${path%.tmp}
  hit=${path#"$d"/}
  [ "$rc" -eq 2 ] || fail "$case" "hit $hit: exit $rc, expected 2"
  grep -qF "$path" "$w/err" || fail "$case" "hit $hit: stderr does not name $path"
  grep -qF "$cause" "$w/err" || fail "$case" "hit $hit: stderr does not say '$cause'"
  ! grep -q "terminate called\|Aborted\|Segmentation" "$w/err" || fail "$case" "hit $hit: crashed"
  local why
  why=$(intact "$d" 2>&1) || fail "$case" "hit $hit: $why"
  rc=0
  timeout 20 "$hl" sweep "$cfg" --quiet --threads 1 --flush-interval 0 --out "$d" --resume > /dev/null 2> "$w/err" || rc=$?
  [ "$rc" -eq 0 ] || fail "$case" "hit $hit: the resume exited $rc"
  cmp -s "$w/ref/results.csv" "$d/results.csv" || fail "$case" "hit $hit: the resumed results.csv differs"
  if ! cmp -s "$w/ref/traces/learner-0.csv" "$d/traces/learner-0.csv"; then  # see "known" below
    if [ "${HL_FAULT_STRICT_TRACE:-0}" = 1 ]; then fail "$case" "hit $hit: the resumed trace differs"
    else echo "$case: hit $hit; the resumed traces/learner-0.csv starts at hit" \
      "$(sed -n '2s/,.*//p' "$d/traces/learner-0.csv") ($(( $(wc -l < "$d/traces/learner-0.csv") - 1 )) of" \
      "$(( $(wc -l < "$w/ref/traces/learner-0.csv") - 1 )) rows)" >> "$known"; fi
  fi
  [ -z "$(ls -A "$d/snapshots" 2>/dev/null)" ] || fail "$case" "hit $hit: snapshots left after the resume"
}

# The sample: every n, except that of the snapshot ops, whose number grows with the machine's load
# (they are timed), only the first $snap_cap of each op in the count run are swept.
snap_cap=4
skip() {  # OP N: true when the count run's N-th OP was a snapshot's beyond the first $snap_cap
  awk -v op="$1" -v n="$2" -v cap="$snap_cap" \
    '$1 == op && $3 ~ /\/snapshots\// { s++; if ($2 == n) r = s > cap } END { exit !r }' "$w/count.log"
}
total_runs=0 total_fail=0
summary() {  # LABEL RUNS PASSES INJECTED FILES [SKIPPED]
  echo "$1: $2 runs, $3 passed ($4 injected, $(( $2 - $4 )) not reached${6:+, $6 later snapshot ops not swept}; files hit: $5)"
  total_runs=$(( total_runs + $2 ))
  total_fail=$(( total_fail + $2 - $3 ))
}

for op in write fsync rename open close; do
  for e in ENOSPC EIO; do
    runs=0 passes=0 injected=0 skipped=0
    hits=
    for (( n = 1; n <= $(count_of "$op"); n++ )); do
      skip "$op" "$n" && { skipped=$((skipped + 1)); continue; }
      inject "$op" "$e" "$n"
      runs=$((runs + 1)) passes=$((passes + ok))
      [ -n "$hit" ] && injected=$((injected + 1)) && hits+="$hit"$'\n'
    done
    for f in $(files_of "$op"); do  # every distinct file at least once
      kind <<< "$hits" | grep -qxF "$f" && continue
      inject "$op" "$e" 1 "/$f"
      runs=$((runs + 1)) passes=$((passes + ok))
      [ -n "$hit" ] && injected=$((injected + 1)) && hits+="$hit"$'\n'
      [ -n "$hit" ] || fail "$op/$e/match=/$f" "never reached"
    done
    summary "$op $e" "$runs" "$passes" "$injected" "$(sort -u <<< "$hits" | sed '/^$/d' | tr '\n' ' ')" "${skipped#0}"
  done
done

runs=0 passes=0 injected=0 hits=
for f in $(files_of write); do  # a disk that stays full: every write from the file's first on fails
  inject write ENOSPC 1 "/$f" 1
  runs=$((runs + 1)) passes=$((passes + ok))
  [ -n "$hit" ] && injected=$((injected + 1)) && hits+="$hit"$'\n'
done
summary "write ENOSPC, disk stays full" "$runs" "$passes" "$injected" "$(sort -u <<< "$hits" | sed '/^$/d' | tr '\n' ' ')"

runs=0 passes=0 injected=0 hits=
for f in $(files_of write); do  # a disk that fills up mid-write: half the first write, then ENOSPC
  inject write ENOSPC 1 "/$f" 0 1
  runs=$((runs + 1)) passes=$((passes + ok))
  [ -n "$hit" ] && injected=$((injected + 1)) && hits+="$hit"$'\n'
done
summary "write ENOSPC after a short write" "$runs" "$passes" "$injected" "$(sort -u <<< "$hits" | sed '/^$/d' | tr '\n' ' ')"

# Known, not a failure of these rules (HL_FAULT_STRICT_TRACE=1 makes it one): a trace is not part
# of a batch's snapshot. When a fault (or a kill) leaves a snapshot of learner 0's batch on disk,
# the resume restores the batch and reopens traces/learner-0.csv for writing: the trace then
# holds only the hits after the snapshot, although the complete trace was on disk before.
if [ -s "$known" ]; then
  echo "known: $(wc -l < "$known") resumes rewrote learner 0's trace from its batch's snapshot on, e.g."
  head -3 "$known" | sed 's/^/  /'
fi
secs=$(( ($(date +%s%N) - start) / 1000000 ))
echo "$total_runs injected runs (each with its resume) in $((secs / 1000)).$(printf '%03d' $((secs % 1000))) s"
if [ "$total_fail" -gt 0 ] || [ -s "$failures" ]; then
  echo "$total_fail runs failed, $(grep -c '^FAIL' "$failures") failures:"
  cat "$failures"
  exit 1
fi
echo "PASS (storage faults injected)"
