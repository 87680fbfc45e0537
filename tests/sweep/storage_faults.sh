#!/usr/bin/env bash
# Storage faults mid-sweep (docs/reliability.md): a file-size limit (ulimit -f: writes fail with
# EFBIG) hit by the first snapshot, and a snapshot directory that stops being writable (replaced
# by a file, which works as root too: ENOTDIR, or ENOENT for a write already under way). Each time the sweep must stop with exit 2 and an
# error naming the file and the cause (no signal), leave results.csv and manifest.json intact and
# parseable, and --resume, once the fault is gone, must finish byte-identical to a clean run.
# Usage: storage_faults.sh HYBRIDLEARN CONFIG WORKDIR
set -euo pipefail
hl=$1 cfg=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
"$hl" sweep "$cfg" --out "$work/full" --quiet --threads 2 > /dev/null
intact() {  # results.csv has the clean run's header and only rows of the clean run; the manifest parses
  head -1 "$1/results.csv" | cmp - <(head -1 "$work/full/results.csv")
  tail -n +2 "$1/results.csv" | while IFS= read -r row; do grep -qxF "$row" "$work/full/results.csv"; done
  /usr/bin/python3 -c "import json, sys; json.load(open(sys.argv[1]))" "$1/manifest.json"
}
expect_fault() {  # name, dir, expected words; the sweep's exit status in $rc, its stderr in $dir.err
  [ "$rc" -eq 2 ] || { echo "$1: exit $rc, expected 2 (an error, not a signal)"; cat "$2.err"; exit 1; }
  grep -q "$3" "$2.err" || { echo "$1: the error does not say '$3':"; cat "$2.err"; exit 1; }
  grep -q "error: $2/" "$2.err" || { echo "$1: the error does not name a file in $2:"; cat "$2.err"; exit 1; }
  intact "$2"
}

# 1. ulimit -f: results.csv and manifest.json (a few KB) fit, a snapshot (MBs) does not.
d=$work/fsize
rc=0
( ulimit -f 256; exec "$hl" sweep "$cfg" --out "$d" --quiet --threads 2 --snapshot-interval 0.05 ) 2> "$d.err" || rc=$?
expect_fault "file-size limit" "$d" "File too large"
[ -z "$(ls "$d"/snapshots/*.tmp 2>/dev/null)" ] || { echo "file-size limit: a temporary file was left"; exit 1; }
"$hl" sweep "$cfg" --out "$d" --resume --quiet --threads 2 > /dev/null
cmp "$work/full/results.csv" "$d/results.csv"
echo "file-size limit: exit 2 naming the snapshot and EFBIG, files intact, resumed run identical"

# 2. The snapshot directory cannot be made: a file stands where it goes, so the first snapshot,
# which comes after results.csv and manifest.json are written, fails (ENOTDIR / EEXIST). Put
# there before the sweep starts: replacing a directory the sweep may recreate at any moment races.
d=$work/unwritable
rc=0
mkdir -p "$d" && echo "not a directory" > "$d/snapshots"
"$hl" sweep "$cfg" --out "$d" --quiet --threads 2 --snapshot-interval 0.05 2> "$d.err" || rc=$?
expect_fault "unwritable snapshot directory" "$d" "Not a directory\|cannot create\|cannot write\|cannot rename\|No such file\|File exists"
rm "$d/snapshots"
"$hl" sweep "$cfg" --out "$d" --resume --quiet --threads 2 > /dev/null
cmp "$work/full/results.csv" "$d/results.csv"
echo "unwritable snapshot directory: exit 2 naming the file and the cause, files intact, resumed run identical"
