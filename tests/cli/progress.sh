#!/usr/bin/env bash
# train's progress on a terminal (a pty from script(1)): a bar of the hits taken against the most
# the run can take, redrawn every second, with learners done and a bound on the time left; and
# no progress text on stdout, where the results go. Usage: progress.sh HYBRIDLEARN WORKDIR
set -euo pipefail
hl=$1 work=$2
rm -rf "$work" && mkdir -p "$work"
script -qfec "$hl train --system serpent --trials 2 --threads 2 --max-hits 100000 >$work/out.txt" /dev/null >"$work/err.txt"
tr '\r' '\n' < "$work/err.txt" | grep -E '^train: \[[#.]{20}\] +[0-9]+ % of <= [0-9.e+]+ hits, [0-2]/2 learners done, [0-9]+ s, <= [0-9]+ s left' \
  > "$work/bars.txt" || { cat "$work/err.txt"; echo "FAIL: no progress bar on the terminal"; exit 1; }
grep -q "^train:" "$work/out.txt" && { echo "FAIL: progress text on stdout"; exit 1; }
grep -q "^trial 2 " "$work/out.txt" || { echo "FAIL: no results on stdout"; exit 1; }
echo "PASS (progress): $(wc -l < "$work/bars.txt") redraws, the last: $(tail -1 "$work/bars.txt" | sed 's/ *$//')"
