#!/usr/bin/env bash
# End to end through the two CLI processes: `robot-emulator --link` in the background, then
# `robot --port` against it (each with a timeout, so nothing can hang the test suite).
# Usage: robot_cli.sh HYBRIDLEARN_BINARY CASE WORKDIR
set -uo pipefail
HL=$1 CASE=$2 DIR=$3/robot_cli_$2
rm -rf "$DIR" && mkdir -p "$DIR"
EMU_PID=
cleanup() { [ -n "$EMU_PID" ] && kill "$EMU_PID" 2>/dev/null; wait 2>/dev/null; }
trap cleanup EXIT
fail() { echo "FAIL ($CASE): $*"; echo "--- robot output:"; cat "$DIR/out" 2>/dev/null; echo "--- emulator:"; cat "$DIR/emu" 2>/dev/null; exit 1; }

start_emulator() {  # emulator flags...
  rm -f "$DIR/tty"
  timeout 60 "$HL" robot-emulator --link "$DIR/tty" --connect-timeout 20 --servo-limit 1 "$@" >"$DIR/emu" 2>&1 &
  EMU_PID=$!
  for _ in $(seq 100); do [ -e "$DIR/tty" ] && return 0; sleep 0.05; done
  fail "the emulator made no link"
}
# Brockett's box and 32 directions (with the paper's 8 its learner settles on area-free 2-cycles).
ROBOT=(robot --port "$DIR/tty" --servo-min -1 --servo-max 1 --controllers 32 --seed 3 --max-hits 300 --post-hits 100
       --eval-hits 100 --timeout 0.2 --retries 2 --state "$DIR/state")
run_robot() {  # extra flags...
  timeout 30 "$HL" "${ROBOT[@]}" "$@" >"$DIR/out" 2>&1
  RC=$?
  wait "$EMU_PID" 2>/dev/null
  EMU_PID=
}
expect() {  # rc regex
  [ "$RC" = "$1" ] || fail "exit status $RC, expected $1"
  grep -Eq "$2" "$DIR/out" || fail "output does not match /$2/"
}

# The scooter plant (docs/systems.md): the servo box [-0.6, 0.6]^2 about the servos' centres is
# front [0.5, 1.7], back [0.2, 1.4] rad; 60 deg/s; the learner's constants read in cm/s as in
# `train --system scooter`, except sigma_th^2 = 1e-5 (m/s)^2, since the distance comes in whole mm
# over segments of a few 50 ms frames.
SCOOTER=(robot --port "$DIR/tty" --servo-min -0.6 --servo-max 0.6 --speed 1.0471975511965976 --seed 1
         --max-hits 1500 --post-hits 200 --eval-hits 100 --c 10 --sigma-th2 1e-5 --sigma-inf2 0.01
         --timeout 0.2 --retries 2)
run_scooter() {  # extra flags...
  timeout 30 "$HL" "${SCOOTER[@]}" "$@" >"$DIR/out" 2>&1
  RC=$?
  wait "$EMU_PID" 2>/dev/null
  EMU_PID=
}

case $CASE in
  learn)
    start_emulator; run_robot
    expect 0 "learning: .* ([3-9][0-9][0-9]|[0-9]{4,}) learning hits"
    grep -Eq "greedy rate 0\.[1-9]" "$DIR/out" || fail "no positive greedy rate"
    grep -q "link: .* 0 corrupt, 0 lost, 0 stale, 0 bad readings, 0 timeouts" "$DIR/out" || fail "a clean link had errors"
    [ -s "$DIR/state" ] || fail "no state saved at the end" ;;
  corrupt)
    start_emulator --corrupt-every 10; run_robot
    expect 0 "link: .* [1-9][0-9]* corrupt, 0 lost"
    grep -q "corrupt frame skipped: checksum mismatch" "$DIR/out" || fail "corrupt frames not logged" ;;
  bad_reading_every)
    start_emulator --bad-reading-every 15; run_robot
    expect 0 "link: .* [1-9][0-9]* bad readings"
    grep -q "no echo" "$DIR/out" || fail "bad readings not logged" ;;
  silent)
    start_emulator --go-silent-after 300; run_robot
    expect 3 "error: robot: no status frame .* for 3 x 0.2 s \(robot silent; 2 retries\)"
    grep -q "learner state saved to" "$DIR/out" || fail "no state saved on the error"
    start_emulator; run_robot --resume "$DIR/state"
    expect 0 "learning: "
    grep -q "resumed from $DIR/state" "$DIR/out" || fail "did not say it resumed" ;;
  hangup)
    start_emulator --hang-up-after 200; run_robot
    expect 3 "error: robot: the serial link .* closed .*robot disconnected" ;;
  stuck_sensor)
    start_emulator --bad-reading-after 200; run_robot
    expect 3 "error: robot: 11 bad readings in a row \(last: the distance sensor reported no echo\)" ;;
  scooter)  # forward, then backward: each learns a gait of >= 1 cm/s the asked way (seed 1)
    for dir in +1 -1; do
      start_emulator --plant scooter; run_scooter --direction $dir
      expect 0 "learning: converged after .* ([3-9][0-9][0-9]|[0-9]{4,}) learning hits"
      grep -Eq "greedy rate 0\.0[1-9]" "$DIR/out" || fail "direction $dir: greedy rate below 1 cm/s"
      grep -q "link: .* 0 corrupt, 0 lost, 0 stale, 0 bad readings, 0 timeouts" "$DIR/out" || fail "a clean link had errors"
      grep -q "robot-emulator: scooter on" "$DIR/emu" || fail "not the scooter plant"
    done ;;
  no_port)
    timeout 30 "$HL" robot --port /nonexistent/tty >"$DIR/out" 2>&1; RC=$?
    expect 2 "error: --port: cannot open '/nonexistent/tty'" ;;
  *) fail "unknown case" ;;
esac
echo "PASS ($CASE)"
