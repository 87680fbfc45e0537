#!/usr/bin/env bash
# A snapshot that cannot be used is refused by name, never silently used (docs/reliability.md):
# truncated, damaged (one byte changed), of another configuration, of another batch split.
# Each resume exits 2 naming the snapshot file; after the bad file is put right, the resume
# finishes byte-identical to a clean run. Usage: snapshot_refusals.sh HYBRIDLEARN CONFIG WORKDIR
set -euo pipefail
hl=$1 cfg=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
"$hl" sweep "$cfg" --out "$work/full" --quiet --threads 2 > /dev/null
stopped() {  # a sweep of config $2 in $1, stopped by SIGTERM with its batches' snapshots on disk
  "$hl" sweep "$2" --out "$1" --quiet --threads 2 2> /dev/null &
  local pid=$!
  for _ in $(seq 200); do [ -n "$(ls "$1"/manifest.json 2>/dev/null)" ] && break; sleep 0.01; done
  sleep 0.2
  kill -TERM "$pid"
  wait "$pid" || true
  ls "$1"/snapshots/*.snap > /dev/null
}
refused() {  # name, dir, expected words, extra resume flags...
  local name=$1 d=$2 words=$3 rc=0
  shift 3
  "$hl" sweep "$cfg" --out "$d" --resume --quiet --threads 2 "$@" 2> "$d.err" > /dev/null || rc=$?
  [ "$rc" -eq 2 ] || { echo "$name: exit $rc, expected 2"; cat "$d.err"; exit 1; }
  grep -q "error: $d/snapshots/learners-.*\.snap: .*$words" "$d.err" || { echo "$name: not refused by name:"; cat "$d.err"; exit 1; }
  echo "$name: refused: $(sed 's/^hybridlearn: error: //' "$d.err" | head -1)"
}
finish() {
  "$hl" sweep "$cfg" --out "$1" --resume --quiet --threads 2 > /dev/null
  cmp "$work/full/results.csv" "$1/results.csv"
}

d=$work/truncated && stopped "$d" "$cfg"
f=$(ls "$d"/snapshots/*.snap | head -1) && cp "$f" "$work/keep.snap"
head -c $(( $(stat -c %s "$f") / 2 )) "$work/keep.snap" > "$f"
refused truncated "$d" "truncated"
cp "$work/keep.snap" "$f" && finish "$d"

d=$work/damaged && stopped "$d" "$cfg"
f=$(ls "$d"/snapshots/*.snap | head -1) && cp "$f" "$work/keep.snap"
size=$(stat -c %s "$f")
printf '\x5a' | dd of="$f" bs=1 seek=$(( size - 100 )) conv=notrunc status=none
refused damaged "$d" "damaged"
cp "$work/keep.snap" "$f" && finish "$d"

# Another configuration: the same learners, another learning rate; its snapshot copied over.
other=$work/other.toml
sed 's/^\(max_hits = .*\)/\1\nalpha = 0.5/' "$cfg" > "$other"
cmp -s "$cfg" "$other" && { echo "another config: sed found no max_hits line in $cfg"; exit 1; }
d=$work/other-config && stopped "$d" "$cfg" && stopped "$work/other" "$other"
f=$(ls "$d"/snapshots/*.snap | head -1) && cp "$f" "$work/keep.snap"
cp "$work/other/snapshots/$(basename "$f")" "$f"
refused "another config" "$d" "another configuration"
cp "$work/keep.snap" "$f" && finish "$d"

d=$work/other-batch && stopped "$d" "$cfg"
refused "another batch split" "$d" "splits differently" --batch 2
finish "$d"
