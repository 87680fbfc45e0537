#!/usr/bin/env bash
# The soak (docs/reliability.md): at least 20 kill/resume cycles of one small sweep, each killed
# after a random delay with SIGKILL or SIGTERM at random and resumed on 1 or 2 threads at random
# (a fixed random stream); whenever a sweep finishes, its results.csv must be byte-identical to
# an uninterrupted run, and the next cycle starts a fresh one. Usage: snapshot_soak.sh HL CONFIG WORKDIR
set -euo pipefail
hl=$1 cfg=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
# Any failing command: say where, and what the sweeps said (a flake must leave its reason).
trap 'echo "soak: failed at line $LINENO in cycle ${cycles:-0} (dir ${d:-?})"; tail -5 "$work/stderr.log" 2>/dev/null' ERR
"$hl" sweep "$cfg" --out "$work/full" --quiet --threads 2 > /dev/null
RANDOM=29
cycles=0 passes=0 kills=0 terms=0
d=$work/pass-0
while [ "$cycles" -lt 20 ]; do
  threads=$(( 1 + RANDOM % 2 ))
  delay_ms=$(( 60 + RANDOM % 400 ))
  resume=()
  [ -f "$d/manifest.json" ] && resume=(--resume)
  "$hl" sweep "$cfg" --out "$d" "${resume[@]}" --quiet --threads "$threads" --snapshot-interval 0.05 \
    > /dev/null 2>> "$work/stderr.log" &
  pid=$!
  sleep "0.$(printf '%03d' "$delay_ms")"
  if (( RANDOM % 2 )); then sig=KILL; else sig=TERM; fi
  kill -"$sig" "$pid" 2>/dev/null || true
  rc=0
  wait "$pid" || rc=$?
  cycles=$((cycles + 1))
  case $rc in
    0) ;;                                    # it finished before the signal
    130) terms=$((terms + 1)) ;;             # SIGTERM: snapshots written, clean exit
    137) kills=$((kills + 1)) ;;             # SIGKILL
    143) kills=$((kills + 1)) ;;             # SIGTERM before the handler was installed (a slow start): a kill
    *) echo "cycle $cycles: exit $rc after SIG$sig"; cat "$work/stderr.log"; exit 1 ;;
  esac
  if grep -q '"status": "complete"' "$d/manifest.json" 2>/dev/null; then
    cmp "$work/full/results.csv" "$d/results.csv"
    passes=$((passes + 1))
    d=$work/pass-$passes
  fi
done
# Finish the last sweep and check it too.
"$hl" sweep "$cfg" --out "$d" $([ -f "$d/manifest.json" ] && echo --resume) --quiet --threads 2 > /dev/null
cmp "$work/full/results.csv" "$d/results.csv"
passes=$((passes + 1))
echo "soak: $cycles cycles ($kills SIGKILL, $terms SIGTERM mid-run), $passes sweeps finished, every one identical"
