#!/usr/bin/env bash
# In-flight snapshots (docs/reliability.md): a sweep whose batches run far longer than the
# snapshot interval is killed with SIGKILL at 5 random points (a fixed random stream, so the test
# is repeatable) and resumed each time; the final results.csv must be byte-identical to an
# uninterrupted run, and each kill may lose at most about one interval of a batch's work (the age
# of the newest snapshot when the kill came, reported with the updates it stands for). Then
# SIGTERM: the sweep writes a snapshot of every running batch at once, exits 130 and resumes
# identically. Usage: snapshot_kill.sh HYBRIDLEARN CONFIG WORKDIR
set -euo pipefail
shopt -s nullglob
hl=$1 cfg=$2 work=$3
interval=0.1
rm -rf "$work" && mkdir -p "$work"
start=$(date +%s%N)
"$hl" sweep "$cfg" --out "$work/full" --quiet --threads 2 > "$work/full.txt"
full_s=$(( ($(date +%s%N) - start) / 1000000 ))
updates=$(sed -n 's/.* \([0-9]*\) updates in .*/\1/p' "$work/full.txt")
rate=$(( updates * 1000 / (full_s > 0 ? full_s : 1) / 2 ))  # updates per second per thread
RANDOM=17
mid=0
for k in 1 2 3 4 5; do
  d=$work/kill-$k
  delay_ms=$(( 200 + RANDOM % (full_s > 400 ? full_s - 300 : 100) ))
  "$hl" sweep "$cfg" --out "$d" --quiet --threads 2 --snapshot-interval "$interval" > /dev/null &
  pid=$!
  sleep "$(printf '%d.%03d' $((delay_ms / 1000)) $((delay_ms % 1000)))"
  kill -KILL "$pid" 2>/dev/null || true
  killed_at=$(date +%s%N)
  wait "$pid" 2>/dev/null || true
  files=("$d"/snapshots/*.snap)  # nullglob: none when the kill fell before the first snapshot
  snaps=${#files[@]}
  worst=0
  for f in "${files[@]}"; do
    age=$(( (killed_at - $(date -r "$f" +%s%N)) / 1000000 ))
    [ "$age" -gt "$worst" ] && worst=$age
  done
  [ "$snaps" -gt 0 ] && mid=$((mid + 1))
  # One interval plus the wait for the batch to stand still (one segment per lane) and slack.
  [ "$worst" -le 1500 ] || { echo "kill $k: newest snapshot was ${worst} ms old (interval ${interval} s)"; exit 1; }
  "$hl" sweep "$cfg" --out "$d" --resume --quiet --threads 2 > "$d.txt"
  cmp "$work/full/results.csv" "$d/results.csv"
  [ -z "$(ls "$d"/snapshots/ 2>/dev/null)" ] || { echo "kill $k: snapshots left after the sweep finished"; exit 1; }
  echo "SIGKILL after ${delay_ms} ms: $snaps batch snapshots on disk, the newest at most ${worst} ms old" \
       "(<= $(( worst * rate / 1000 )) updates of a thread lost); resumed run identical"
done
[ "$mid" -ge 3 ] || { echo "only $mid of 5 kills landed while batches ran (machine too fast or too slow?)"; exit 1; }

d=$work/sigterm
"$hl" sweep "$cfg" --out "$d" --quiet --threads 2 > /dev/null &
pid=$!
sleep "$(printf '%d.%03d' $(( full_s / 2000 )) $(( (full_s / 2) % 1000 )))"
kill -TERM "$pid"
rc=0
wait "$pid" || rc=$?
[ "$rc" -eq 130 ] || { echo "SIGTERM: exit $rc, expected 130"; exit 1; }
files=("$d"/snapshots/*.snap)
snaps=${#files[@]}
[ "$snaps" -ge 1 ] || { echo "SIGTERM: no snapshot written"; exit 1; }
grep -q '"status": "interrupted"' "$d/manifest.json"
# The learning hits of the rows already written: the resume does not run them again.
col=$(head -1 "$d/results.csv" | tr ',' '\n' | grep -n '^learning_hits$' | cut -d: -f1)
done_hits=$(tail -n +2 "$d/results.csv" | cut -d, -f"$col" | awk '{s += $1} END {print s + 0}')
"$hl" sweep "$cfg" --out "$d" --resume --quiet --threads 2 > "$d.txt"
cmp "$work/full/results.csv" "$d/results.csv"
# The resume counts only the updates it ran: not those its snapshots restored.
resumed_updates=$(sed -n 's/.* \([0-9]*\) updates in .*/\1/p' "$d.txt")
[ "$(( resumed_updates + done_hits ))" -lt "$updates" ] ||
  { echo "SIGTERM: the resume reports $resumed_updates updates, $done_hits were in results.csv: restored ones counted as run"; exit 1; }
echo "SIGTERM: exit 130, $snaps batch snapshots written at once, resumed run identical;" \
     "it ran $resumed_updates of the $updates updates ($done_hits already in results.csv, the rest restored)"
echo "snapshots: $mid of 5 kills mid-batch, all resumed runs identical; uninterrupted run ${full_s} ms, $rate updates/s per thread"
