#!/usr/bin/env bash
# scripts/reproduce end to end on shrunken copies of the shipped configs (3 trials; serpents with a
# 300-hit budget): every config parses and runs, the plot script writes the four PNGs and the tables
# name every grid point, and a second run resumes everything (0 learners run).
# Usage: reproduce_smoke.sh HYBRIDLEARN SOURCE_DIR WORKDIR
set -euo pipefail
hl=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work/configs"
for f in "$src"/examples/sweeps/{table1,fig3,fig5,serpent_sweep}.toml; do
  name=$(basename "$f")
  sed -E 's/^trials = [0-9]+/trials = 3/' "$f" > "$work/configs/$name"
  if grep -q '"serpent"' "$f"; then
    budget='max_hits = 300\npost_convergence_hits = 0\neval_burn_in_hits = 10\neval_hits = 50'
    if grep -q '^\[learner\]' "$f"; then  # the budget goes into the config's own [learner] table
      sed -i "s/^\[learner\]\$/[learner]\n$budget/" "$work/configs/$name"
    else
      printf "\n[learner]\n$budget\n" >> "$work/configs/$name"
    fi
    grep -q '^max_hits = 300' "$work/configs/$name" || { echo "FAIL: $name: the budget was not set"; exit 1; }
  fi
  grep -q '^trials = 3' "$work/configs/$name" || { echo "FAIL: $name: no 'trials =' line"; exit 1; }
done
run() {
  HL_BIN=$hl SWEEP_DIR=$work/configs FIGURES=$work/figures TABLES=$work/tables.md THREADS=2 \
    bash "$src/scripts/reproduce" "$work/out"
}
run > "$work/first.log" 2>&1 || { cat "$work/first.log"; exit 1; }
for png in table1 fig3 fig5 serpent_sweep; do
  [[ -s $work/figures/$png.png ]] || { echo "FAIL: no $png.png"; cat "$work/first.log"; exit 1; }
done
for row in '| value | 4 / 32 |' '| value | 8 / 64 |' '| literal | 4 / 32 |' '| literal | 8 / 64 |' \
           '| 5 | 105 | 10 | 3 |' '| 10 | 210 | 20 | 3 |' '| 15 | 315 | 30 | 3 |' '| 30 | 630 | 60 | 3 |'; do
  grep -qF "$row" "$work/tables.md" || { echo "FAIL: tables lack '$row'"; cat "$work/tables.md"; exit 1; }
done
[[ $(grep -c 'wall time' "$work/first.log") == 4 ]] || { echo "FAIL: 4 sweep wall times expected"; exit 1; }
run > "$work/second.log" 2>&1 || { cat "$work/second.log"; exit 1; }
[[ $(grep -c 'resumed, 0 run)' "$work/second.log") == 4 ]] || { echo "FAIL: rerun did not resume"; cat "$work/second.log"; exit 1; }
echo "PASS (reproduce)"
