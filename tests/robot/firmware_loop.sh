#!/usr/bin/env bash
# `hybridlearn robot` learning through the real firmware: hybridlearn-firmware-sim runs the
# scooter's ELF on a simulated ATmega328P with its UART on a pty (--link), the servo pulses moving
# the simulated scooter and the HC-SR04's echo timed from its distance (docs/robot-protocol.md).
# Usage: firmware_loop.sh HYBRIDLEARN_BINARY FIRMWARE_SIM_BINARY CASE WORKDIR
set -uo pipefail
HL=$1 SIM=$2 CASE=$3 DIR=$4/firmware_loop_$3
rm -rf "$DIR" && mkdir -p "$DIR"
SIM_PID=
cleanup() { [ -n "$SIM_PID" ] && kill "$SIM_PID" 2>/dev/null; wait 2>/dev/null; }
trap cleanup EXIT
fail() { echo "FAIL ($CASE): $*"; echo "--- robot output:"; cat "$DIR/out" 2>/dev/null; echo "--- firmware-sim:"; cat "$DIR/sim" 2>/dev/null; exit 1; }

start_sim() {  # firmware-sim flags...
  rm -f "$DIR/tty"
  timeout 500 "$SIM" --link "$DIR/tty" --connect-timeout 20000 "$@" >"$DIR/sim" 2>&1 &
  SIM_PID=$!
  for _ in $(seq 200); do [ -e "$DIR/tty" ] && return 0; sleep 0.05; done
  fail "the firmware-sim made no link"
}
# The scooter as in cli.robot.scooter (tests/robot/robot_cli.sh), with shorter learning: the robot
# covers 2-3 cm per second of learning and the HC-SR04 reaches 4 m.
HOST=(robot --port "$DIR/tty" --baud 57600 --servo-min -0.6 --servo-max 0.6 --speed 1.0471975511965976 --seed 1
      --c 10 --sigma-th2 1e-5 --sigma-inf2 0.01 --timeout 1 --retries 3 --state "$DIR/state")
LEARN=(--max-hits 400 --post-hits 50 --eval-hits 50)
run_host() {  # extra flags...
  timeout 500 "$HL" "${HOST[@]}" "$@" >"$DIR/out" 2>&1
  RC=$?
  wait "$SIM_PID" 2>/dev/null
  SIM_PID=
}
# The learned greedy rate [m/s] must be above 25 % of the plant's best hand-designed gait for the
# direction (the harness prints both; docs/systems.md: scooter_hand_gaits).
expect_learned() {  # forward|backward
  local rate hand
  rate=$(sed -n 's/^greedy rate \(-\{0,1\}[0-9.e+-]*\) m\/s.*/\1/p' "$DIR/out")
  hand=$(sed -n "s/.*best hand gait forward \([0-9.e+-]*\) m\/s, backward \([0-9.e+-]*\) m\/s.*/\\$([ "$1" = forward ] && echo 1 || echo 2)/p" "$DIR/sim")
  [ -n "$rate" ] && [ -n "$hand" ] || fail "no greedy rate or hand gait printed"
  awk -v r="$rate" -v h="$hand" 'BEGIN { exit !(h > 0.01 && r > 0.25 * h) }' ||
    fail "$1: greedy rate $rate m/s is not above 25 % of the best hand gait $hand m/s"
  echo "$1: greedy rate $rate m/s = $(awk -v r="$rate" -v h="$hand" 'BEGIN { printf "%.0f", 100 * r / h }') % of the best hand gait $hand m/s"
}
# Learning covers metres: when the robot runs out of the sensor's range (11 readings without an
# echo end the host's run with the state saved), carry it back to the start (a fresh firmware-sim:
# a reset chip, the robot at the origin) and go on with --resume, as with the real robot.
learn() {  # direction distance-origin
  local resume=() session
  for session in 1 2 3 4 5 6; do
    start_sim --distance-origin "$2"
    run_host "${LEARN[@]}" --direction "$1" "${resume[@]}"
    cat "$DIR/out" >>"$DIR/all_sessions"
    [ "$RC" = 0 ] && { echo "learned in $session session(s)"; return 0; }
    [ "$RC" = 3 ] && grep -q "bad readings in a row (last: the distance sensor reported no echo)" "$DIR/out" ||
      fail "session $session: exit status $RC"
    resume=(--resume "$DIR/state")
  done
  fail "not done after 6 sessions"
}
clean_link() {
  grep -q "link: .* 0 corrupt, 0 lost, 0 stale, 0 bad readings, 0 timeouts" "$DIR/out" || fail "the last session's link had errors"
  grep -q " 0 line errors" "$DIR/sim" || fail "the line model changed bytes"
  grep -q "UART UBRR0 34 U2X0 1: 57142.9 baud" "$DIR/sim" || fail "the UART is not at the rate the firmware sets"
}

case $CASE in
  learn_forward)  # a wall 0.3 m behind the sensor; the distance grows
    learn +1 0.3
    clean_link; expect_learned forward ;;
  learn_backward)  # from 3.9 m toward the wall
    learn -1 3.9
    clean_link; expect_learned backward ;;
  corrupt)  # one flipped bit in every 7th frame each way: counted by the host, skipped by the firmware
    start_sim --corrupt-every 7
    run_host --direction +1 --max-hits 100 --post-hits 10 --eval-hits 10
    [ "$RC" = 0 ] || fail "exit status $RC"
    sent=$(sed -n 's/.* status frames (\([0-9]*\) corrupted on purpose), [0-9]* commands (\([0-9]*\) corrupted on purpose).*/\1 \2/p' "$DIR/sim")
    read -r bad_frames bad_commands <<<"$sent"
    counted=$(sed -n 's/^link: .* \([0-9]*\) corrupt, \([0-9]*\) lost.*/\1 \2/p' "$DIR/out")
    read -r corrupt lost <<<"$counted"
    [ -n "$bad_frames" ] && [ "$bad_frames" -gt 10 ] && [ "$bad_commands" -gt 10 ] || fail "too few corrupted frames ($sent)"
    [ "$corrupt" = "$bad_frames" ] || fail "the host counted $corrupt corrupt frames, the line corrupted $bad_frames"
    [ "$lost" = 0 ] || fail "corrupt frames counted as lost too"
    grep -Eq "applied by the firmware .*: [1-9][0-9]* intact, 0 corrupted" "$DIR/sim" || fail "the firmware applied a corrupted command"
    # ... and every intact one (the last may come after the last status frame).
    commands=$(sed -n 's/.* status frames ([0-9]* corrupted on purpose), \([0-9]*\) commands.*/\1/p' "$DIR/sim")
    intact=$(sed -n 's/.*applied by the firmware .*: \([0-9]*\) intact.*/\1/p' "$DIR/sim")
    [ $((commands - bad_commands - intact)) -le 1 ] || fail "$intact of $((commands - bad_commands)) intact commands applied"
    echo "corrupt: $bad_frames status frames and $bad_commands commands corrupted; host counted $corrupt, firmware applied none" ;;
  baud_mismatch)  # the host's UART 5.5 % slow against the chip's 57143 baud: every stop bit lost
    start_sim --host-baud 54000
    run_host --direction +1 --max-hits 30 --max-errors 10
    [ "$RC" = 3 ] || fail "exit status $RC, expected 3"
    grep -q "error: robot: no status frame .* within 3 s\|corrupt frames in a row .*wrong --baud?" "$DIR/out" ||
      fail "no diagnosis of the wrong baud rate"
    grep -Eq " [1-9][0-9]* line errors" "$DIR/sim" || fail "the line model saw no errors" ;;
  deterministic)  # lockstep: two runs, the same hits bit for bit
    for run in 1 2; do
      start_sim
      run_host --direction +1 --max-hits 60 --post-hits 10 --eval-hits 10 --trace "$DIR/trace$run.csv"
      [ "$RC" = 0 ] || fail "run $run: exit status $RC"
    done
    [ "$(wc -l <"$DIR/trace1.csv")" -gt 60 ] || fail "no trace"
    cmp -s "$DIR/trace1.csv" "$DIR/trace2.csv" || fail "two lockstep runs differ: $(diff "$DIR/trace1.csv" "$DIR/trace2.csv" | head -3)" ;;
  *) fail "unknown case" ;;
esac
echo "PASS ($CASE)"
