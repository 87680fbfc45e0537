#!/usr/bin/env bash
# `hybridlearn train` is a one-point sweep: for every system x mode, train --results and a sweep of
# the same keys must write byte-identical rows (issue: the scooter's oriented/adaptive learners
# once differed, because the mode and the system's defaults were applied in another order).
# Where a mode does not fit a system (oriented/adaptive need a planar f_I = u), both must refuse it
# naming learn_orientation. Usage: train_is_sweep.sh HYBRIDLEARN WORKDIR
set -uo pipefail
hl=$1 W=$2
rm -rf "$W" && mkdir -p "$W"
budget=(max_hits=1500 post_convergence_hits=300 eval_hits=200 tune_after_hits=100)
pass=0 fail=0
for system in brockett serpent scooter; do
  extra=()
  [[ $system == serpent ]] && extra=(links=3)
  for mode in value literal oriented adaptive; do
    case=$system-$mode
    {
      printf 'name = "%s"\nseed = 3\ntrials = 2\n[system]\nname = "%s"\n' "$case" "$system"
      for kv in "${extra[@]}"; do printf '%s = %s\n' "${kv%%=*}" "${kv#*=}"; done
      printf '[learner]\nmode = "%s"\n' "$mode"
      for kv in "${budget[@]}"; do printf '%s = %s\n' "${kv%%=*}" "${kv#*=}"; done
      printf '[output]\nwall_time = false\n'
    } > "$W/$case.toml"
    flags=(--system "$system" --mode "$mode" --seed 3 --trials 2)
    for kv in "${extra[@]}" "${budget[@]}"; do k=${kv%%=*}; flags+=("--${k//_/-}" "${kv#*=}"); done
    train_out=$("$hl" train "${flags[@]}" --results "$W/$case.train.csv" 2>&1); train_rc=$?
    sweep_out=$("$hl" sweep "$W/$case.toml" --out "$W/$case" --quiet 2>&1); sweep_rc=$?
    if [[ $train_rc -ne 0 || $sweep_rc -ne 0 ]]; then
      if [[ $train_rc -eq 2 && $sweep_rc -ne 0 && $train_out == *"--learn-orientation: needs a planar"* &&
            $sweep_out == *"learner.learn_orientation: needs a planar"* ]]; then
        echo "$case: refused by both, naming learn_orientation"; pass=$((pass + 1))
      else
        echo "FAIL $case: train rc $train_rc: ${train_out:0:300} | sweep rc $sweep_rc: ${sweep_out:0:300}"; fail=$((fail + 1))
      fi
    elif cmp -s "$W/$case.train.csv" "$W/$case/results.csv"; then
      echo "$case: identical rows ($(($(wc -l < "$W/$case.train.csv") - 1)) learners)"; pass=$((pass + 1))
    else
      echo "FAIL $case: rows differ"; diff "$W/$case.train.csv" "$W/$case/results.csv" | head -6; fail=$((fail + 1))
    fi
  done
done
echo "train is a sweep: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
