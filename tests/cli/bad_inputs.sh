#!/usr/bin/env bash
# The bad-input table: every row is a command with one thing wrong. Each must exit non-zero but not
# by a signal (no crash), within 20 s (no hang), print "hybridlearn: error:" (or CLI11's message
# for unknown flags and malformed numbers) with the expected text naming the culprit, and no
# stack trace / abort text. Usage: bad_inputs.sh HYBRIDLEARN WORKDIR
set -uo pipefail
hl=$1 W=$2
rm -rf "$W" && mkdir -p "$W"

# ---- fixtures: valid files, then damaged copies ----
printf 'u1,u2\n1,0.5\n-1,-0.5\n' > "$W/gait.csv"
printf 'u1,u3\n1,2\n' > "$W/bad_header.csv"
printf 'u1,u2\n1,x\n' > "$W/bad_cell.csv"
printf 'u1,u2\n1,nan\n' > "$W/nan_cell.csv"
base='name = "t"\nseed = 2\ntrials = 2\n[system]\nname = "brockett"\n[learner]\nmax_hits = 2000\npost_convergence_hits = 200\neval_hits = 200\n[output]\nwall_time = false\n'
printf "$base" > "$W/ok.toml"
printf "$base" | sed 's/max_hits = 2000/max_hits = 2000\nalhpa = 0.5/' > "$W/typo.toml"
printf "$base" | sed 's/max_hits = 2000/max_hits = "lots"/' > "$W/type.toml"
printf "$base" | sed 's/max_hits = 2000/max_hits = 2000\nalpha = nan/' > "$W/nan.toml"
printf "$base" | sed 's/max_hits = 2000/max_hits = 2000\ngamma = inf/' > "$W/inf.toml"
printf "$base" | sed 's/max_hits = 2000/max_hits = -3/' > "$W/negative.toml"
printf "$base" | sed 's/name = "brockett"/name = "brockett"\ncontrollers = 12/' > "$W/k.toml"
printf "$base" | sed 's/name = "brockett"/name = "brockett"\nboundaries = 2/' > "$W/eta.toml"
printf "$base" | sed 's/name = "brockett"/name = "snake"/' > "$W/system.toml"
printf "$base" | sed 's/name = "brockett"/name = "serpent"\nlinks = 4\ncontrollers = 6/' > "$W/serpent_k.toml"
printf "$base" | sed 's/name = "brockett"/name = "serpent"\nlinks = 4\nmass = 0.0/' > "$W/serpent_mass.toml"
printf "$base" | sed 's/name = "brockett"/name = "brockett"\nlinks = 4/' > "$W/foreign_key.toml"
printf "$base" | sed 's/seed = 2/seed = 2\nseed = 3/' > "$W/duplicate.toml"
printf "$base" | sed 's/\[output\]/[grid]\n"learner.alpha" = [0.5, 1.5]\n[output]/' > "$W/grid.toml"
printf "$base" | sed 's/\[output\]/[integrator]\nname = "rk4"\n[output]/' > "$W/integrator.toml"
printf "$base" | sed 's/\[output\]/[integrator]\nname = "cvode"\nrtol = 0.0\n[output]/' > "$W/rtol.toml"
printf "$base" | sed 's/name = "brockett"/name = "scooter"\ndirection = "up"/' > "$W/scooter.toml"
printf '[system\nname = "brockett"\n' > "$W/syntax.toml"
printf '\xff\xfe[system]\n' > "$W/binary.toml"
: > "$W/empty.toml"
"$hl" sweep "$W/ok.toml" --out "$W/done" --quiet >/dev/null || { echo "fixture sweep failed"; exit 1; }
"$hl" train --system brockett --max-hits 2000 --policy "$W/policy.json" >/dev/null || { echo "fixture policy failed"; exit 1; }
sed 's/"version": 1/"version": 9/' "$W/policy.json" > "$W/policy_v9.json"
sed '0,/"greedy": \[/s/"greedy": \[/"greedy": [0,/' "$W/policy.json" > "$W/policy_greedy.json"
for d in truncated corrupt foreign manifest; do cp -r "$W/done" "$W/$d"; done
head -c -10 "$W/done/results.csv" > "$W/truncated/results.csv"
sed -i '2s/,ok,/,okay,/' "$W/corrupt/results.csv"
sed -i 's/"config_hash": "[0-9a-f]*"/"config_hash": "0000000000000000"/' "$W/foreign/manifest.json"
echo '{ not json' > "$W/manifest/manifest.json"
"$hl" sweep "$W/ok.toml" --out "$W/shards" --shard 0/2 --quiet >/dev/null
: > "$W/a_file"
chmod 000 "$W/gait.csv" 2>/dev/null; cp "$W/gait.csv" "$W/unreadable.csv" 2>/dev/null; chmod 644 "$W/gait.csv"
chmod 000 "$W/unreadable.csv" 2>/dev/null

# ---- the table: name | expected text | arguments (@W@ = the work directory) ----
table=$(cat <<'ROWS'
k_not_multiple_of_8|--controllers: k must be a positive multiple of 8|train --controllers 30
eta_too_small|--boundaries: must be >= 3, got 2|train --boundaries 2
flag_typo|did you mean --boundaries? (--bondaries is no flag of train)|train --bondaries 4
no_subcommand|A subcommand is required|
alpha_nan|--alpha: must be in (0, 1]|train --alpha nan
alpha_inf|--alpha: must be in (0, 1]|train --alpha inf
alpha_zero|--alpha: must be in (0, 1]|train --alpha 0
gamma_one|--gamma: must be in [0, 1)|train --gamma 1
gamma_negative|--gamma: must be in [0, 1)|train --gamma -0.5
c_negative|--c: must be finite and >= 0|train --c -1
delta_p_zero|--delta-p: must be finite and > 0|train --delta-p 0
window_too_short|--sigma-n2: must be in [2, 64]|train --sigma-n2 1
threshold_zero|--sigma-th2: must be finite and > 0|train --sigma-th2 0
corner_eps_too_big|--corner-eps: must be in [0, 0.5)|train --corner-eps 0.7
max_hits_negative|--max-hits: must be >= 1|train --max-hits -5
trials_zero|--trials: must be in [1, 10000000], got 0|train --trials 0
threads_negative|--threads: must be >= 0|train --threads -2
batch_zero|--batch: must be in [1, 4096], got 0|train --batch 0
unknown_mode|--mode|train --mode greedy
unknown_flag|--bogus|train --bogus 1
non_numeric_seed|--seed|train --seed banana
unknown_system|--system|train --system snake
serpent_k_too_small|--controllers: k must be at least 2 N = 10|train --system serpent --links 5 --controllers 9
serpent_no_links|--links|train --system serpent --links 0
serpent_drag|--drag: unknown value 'wet' (expected componentwise, isotropic, prose, literal)|train --system serpent --links 3 --drag wet
serpent_library|--library: unknown value 'foo' (expected random, pairs, wave, sparse)|train --system serpent --links 3 --library foo
serpent_wave|--library: 'wave' cannot be learned|train --system serpent --links 3 --library wave
serpent_pairs_one_link|--library: pairs needs at least 2 links|train --system serpent --links 1 --library pairs
analytic_on_serpent|--integrator: the analytic integrator needs a closed-form flow|train --system serpent --links 3 --integrator analytic
unknown_integrator|--integrator: unknown value 'euler' (expected analytic, dopri, cvode)|train --integrator euler
rtol_negative|--rtol: must be finite and > 0|train --integrator cvode --rtol -1
orientation_on_serpent|--learn-orientation: needs a planar x_I|train --system serpent --links 3 --mode oriented
scooter_direction|--direction|train --system scooter --direction sideways
trace_unwritable|--trace: cannot write '/nonexistent/dir/t.csv'|train --trace /nonexistent/dir/t.csv
controls_missing|--controls: cannot read '/nonexistent.csv'|simulate --links 3 --controls /nonexistent.csv
controls_bad_header|header is 'u1,u3', expected 'u1,u2'|simulate --links 2 --controls @W@/bad_header.csv
controls_bad_cell|bad_cell.csv:2 column 2: 'x' is not a number|simulate --links 2 --controls @W@/bad_cell.csv
controls_nan|nan_cell.csv:2 column 2|simulate --links 2 --controls @W@/nan_cell.csv
policy_missing|--policy /nonexistent.json: cannot be read|simulate --policy /nonexistent.json
policy_and_controls|--policy: flies a learned policy; --controls replays a sequence: give one of them|simulate --policy @W@/policy.json --controls @W@/gait.csv
policy_version|is policy file version 9, this build reads version 1|simulate --policy @W@/policy_v9.json
policy_learner|--learner: the file holds no learner 3 (it holds: 0)|simulate --policy @W@/policy.json --learner 3
policy_fps|--fps: must be a finite number > 0|simulate --policy @W@/policy.json --fps 0
policy_greedy|greedy has 6 entries, needs eta + 1 = 5|simulate --policy @W@/policy_greedy.json
policy_hits|--hits: must be >= 1, got 0|simulate --policy @W@/policy.json --hits 0
controls_or_policy|--controls: is required (or --policy FILE)|simulate --system brockett
policy_unwritable|--policy: cannot write '/nonexistent/p.json': No such file or directory|train --system brockett --max-hits 200 --policy /nonexistent/p.json
offsets_count|--offsets: needs eta = 4 values, got 2|simulate --links 2 --controls @W@/gait.csv --offsets 1 2
offsets_empty_dbar|--offsets: offset 1 must be in (0|simulate --system brockett --controls @W@/gait.csv --offsets -0.9 -0.9 -0.9 -0.9
mass_negative|--mass: value 1 is|simulate --links 2 --controls @W@/gait.csv --mass -1
length_count|--length: needs 1 or N = 2 values, got 3|simulate --links 2 --controls @W@/gait.csv --length 1,1,1
sweep_missing_config|/nonexistent.toml: cannot read the sweep configuration|sweep /nonexistent.toml --out @W@/x
sweep_empty_config|empty.toml: system.name: missing|sweep @W@/empty.toml --out @W@/x
sweep_syntax|syntax.toml:1|sweep @W@/syntax.toml --out @W@/x
sweep_binary|binary.toml:1|sweep @W@/binary.toml --out @W@/x
sweep_typo|typo.toml:8: learner.alhpa: unknown key (did you mean 'alpha'?)|sweep @W@/typo.toml --out @W@/x
sweep_wrong_type|type.toml:7: learner.max_hits: expected an integer, got a string|sweep @W@/type.toml --out @W@/x
sweep_nan|nan.toml:8: learner.alpha: must be in (0, 1]|sweep @W@/nan.toml --out @W@/x
sweep_inf|inf.toml:8: learner.gamma: must be in [0, 1)|sweep @W@/inf.toml --out @W@/x
sweep_negative|negative.toml:7: learner.max_hits: must be >= 1|sweep @W@/negative.toml --out @W@/x
sweep_k|k.toml:6: system.controllers: k must be a positive multiple of 8|sweep @W@/k.toml --out @W@/x
sweep_eta|eta.toml:6: system.boundaries: must be >= 3, got 2|sweep @W@/eta.toml --out @W@/x
sweep_unknown_system|system.toml:5: system.name: unknown system 'snake'|sweep @W@/system.toml --out @W@/x
sweep_serpent_k|serpent_k.toml:7: system.controllers: k must be at least 2 N = 8|sweep @W@/serpent_k.toml --out @W@/x
sweep_serpent_mass|serpent_mass.toml:7: system.mass: must be finite and > 0, got 0|sweep @W@/serpent_mass.toml --out @W@/x
sweep_foreign_key|foreign_key.toml:6: system.links: unknown key for system 'brockett'|sweep @W@/foreign_key.toml --out @W@/x
sweep_duplicate_key|duplicate.toml:3|sweep @W@/duplicate.toml --out @W@/x
sweep_grid_value|grid.toml:11: learner.alpha: must be in (0, 1]|sweep @W@/grid.toml --out @W@/x
sweep_integrator|integrator.toml:11: integrator.name: unknown value 'rk4' (expected analytic, dopri, cvode)|sweep @W@/integrator.toml --out @W@/x
sweep_rtol|rtol.toml:12: integrator.rtol: must be finite and > 0|sweep @W@/rtol.toml --out @W@/x
sweep_scooter_direction|scooter.toml:6: system.direction: unknown value 'up' (expected forward, backward)|sweep @W@/scooter.toml --out @W@/x
sweep_out_unwritable|--out: cannot create directory '/proc/hybridlearn-out'|sweep @W@/ok.toml --out /proc/hybridlearn-out
sweep_out_is_a_file|--out: cannot create directory|sweep @W@/ok.toml --out @W@/a_file
sweep_exists|already exists (add --resume|sweep @W@/ok.toml --out @W@/done
sweep_bad_shard|--shard: expected 0 <= I < N, got '2/2'|sweep @W@/ok.toml --out @W@/x --shard 2/2
sweep_shard_text|--shard: expected I/N|sweep @W@/ok.toml --out @W@/x --shard first
resume_truncated|results.csv:3: the last row has no newline|sweep @W@/ok.toml --out @W@/truncated --resume
resume_corrupt|results.csv:2: status 'okay' is not ok or failed|sweep @W@/ok.toml --out @W@/corrupt --resume
resume_foreign|--resume: '@W@/foreign' holds a sweep of another configuration|sweep @W@/ok.toml --out @W@/foreign --resume
resume_bad_manifest|manifest.json: not valid JSON|sweep @W@/ok.toml --out @W@/manifest --resume
merge_missing_shard|merge: shards missing: 1 (of 2)|merge @W@/shards --out @W@/merged
merge_no_dir|@W@/nothing/manifest.json: cannot read|merge @W@/nothing
merge_bad_manifest|manifest.json: not valid JSON|merge @W@/manifest --out @W@/merged2
robot_no_port|--port: cannot open '/nonexistent/tty'|robot --port /nonexistent/tty
robot_bad_baud|--baud: 12345 is not supported|robot --port /dev/null --baud 12345
no_subcommand|A subcommand is required|
max_hits_zero|--max-hits: must be >= 1, got 0|train --max-hits 0
controllers_zero|--controllers: must be >= 1, got 0|train --controllers 0
foreign_system_flag|--links: unknown key for system 'brockett'|train --system brockett --links 5
robot_mode|--mode: 'oriented' is not supported by robot (supported: value, literal)|robot --port /dev/null --mode oriented
bool_word|--tune-offsets: expected true or false, got 'yes'|train --tune-offsets yes
ROWS
)
if [ "$(id -u)" -ne 0 ]; then  # root reads any file, so this row only means something for users
  table+=$'\n'"controls_unreadable|--controls: cannot read|simulate --links 2 --controls @W@/unreadable.csv"
fi

pass=0 fail=0
while IFS='|' read -r name expect args; do
  [ -z "$name" ] && continue
  args=${args//@W@/$W}
  expect=${expect//@W@/$W}
  read -r -a argv <<< "$args"
  out=$(timeout 20 "$hl" "${argv[@]}" 2>&1 </dev/null)
  rc=$?
  why=""
  if [ "$rc" -eq 0 ]; then why="exit 0"
  elif [ "$rc" -eq 124 ]; then why="hung (timeout)"
  elif [ "$rc" -ge 128 ]; then why="killed by signal $((rc - 128))"
  elif [ "$rc" -ne 2 ]; then why="exit $rc, not 2 (bad input exits 2: docs/sweeps.md)"
  elif [[ "$out" != *"$expect"* ]]; then why="message lacks '$expect'"
  elif [[ "$out" == *"terminate called"* || "$out" == *"Aborted"* || "$out" == *"Segmentation"* ]]; then why="crash text"
  fi
  if [ -z "$why" ]; then
    pass=$((pass + 1))
  else
    fail=$((fail + 1))
    echo "FAIL $name: $why (rc $rc): $(printf '%s' "$out" | head -c 400)"
  fi
done <<< "$table"
echo "bad inputs: $pass passed, $fail failed, $((pass + fail)) cases"
[ "$fail" -eq 0 ]
