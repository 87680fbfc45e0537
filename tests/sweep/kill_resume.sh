#!/usr/bin/env bash
# A sweep killed with SIGKILL at several points and resumed gives exactly the rows of an
# uninterrupted run; SIGINT stops it cleanly (exit 130, complete rows flushed, status
# "interrupted") and --resume finishes it. Usage: kill_resume.sh HYBRIDLEARN CONFIG WORKDIR
set -euo pipefail
hl=$1 cfg=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
"$hl" sweep "$cfg" --out "$work/full" --quiet >/dev/null
total=$(($(wc -l < "$work/full/results.csv") - 1))
partial=0
for delay in 0.1 0.3 0.6 0.9 1.3; do
  d=$work/kill-$delay
  "$hl" sweep "$cfg" --out "$d" --quiet --flush-interval 0 >/dev/null &
  pid=$!
  sleep "$delay"
  kill -KILL "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  rows=0
  [ -f "$d/results.csv" ] && rows=$(($(wc -l < "$d/results.csv") - 1))
  [ "$rows" -gt 0 ] && [ "$rows" -lt "$total" ] && partial=$((partial + 1))
  "$hl" sweep "$cfg" --out "$d" --resume --quiet >/dev/null
  cmp "$work/full/results.csv" "$d/results.csv"
  echo "SIGKILL after ${delay}s: $rows of $total rows on disk; resumed run identical"
done
[ "$partial" -ge 1 ] || { echo "no kill landed mid-run (machine too fast or too slow?)"; exit 1; }

d=$work/sigint
"$hl" sweep "$cfg" --out "$d" --quiet --threads 1 >/dev/null &
pid=$!
sleep 0.5
kill -INT "$pid"
rc=0
wait "$pid" || rc=$?
[ "$rc" -eq 130 ] || { echo "SIGINT: exit $rc, expected 130"; exit 1; }
grep -q '"status": "interrupted"' "$d/manifest.json"
"$hl" sweep "$cfg" --out "$d" --resume --quiet >/dev/null
cmp "$work/full/results.csv" "$d/results.csv"
grep -q '"status": "complete"' "$d/manifest.json"
echo "SIGINT: exit 130, interrupted manifest, resumed run identical"
echo "kill/resume: $partial of 5 kills mid-run, all resumed runs identical"
