# Shared helpers of the HIL scenarios (POSIX sh: busybox ash in the VM, dash natively).
#
# The runner (tests/hil/scenarios/run-all.sh) sets:
#   HIL_DATA   robot files, images, trajectories      PATH   holds every program
#   HIL_OUT    artifact root (one directory per scenario)
#   HIL_RATE   control loop rate [Hz] the emulator sustains
#   HIL_BUSES  the vcan interfaces, comma-separated (can0,can1,can2)
# A scenario is a file NAME.sh defining `scenario` (run with its directory as $dir); it ends
# with `pass "detail"` or `fail "what went wrong"`, which write $dir/result.

bg_pids=""

# start_bg NAME CMD...: run CMD in the background, output in $dir/NAME.log, pid in $NAME_pid
start_bg() {
  _name=$1
  shift
  "$@" >"$dir/$_name.log" 2>&1 &
  eval "${_name}_pid=$!"
  bg_pids="$bg_pids $!"
  echo "$!" >>"$dir/.pids" # the runner ends what a timed-out scenario left behind
}

# stop_bg NAME [SIGNAL]: signal (default TERM) and wait; its exit status in $NAME_rc
stop_bg() {
  eval "_pid=\${${1}_pid:-}"
  [ -n "$_pid" ] || return 0
  kill -"${2:-TERM}" "$_pid" 2>/dev/null
  wait "$_pid"
  eval "${1}_rc=$?"
  eval "${1}_pid="
}

# wait_exit NAME SECONDS: wait for a background program to end by itself; 1 on timeout
# (the program is then killed); its exit status in $NAME_rc
wait_exit() {
  eval "_pid=\${${1}_pid:-}"
  _i=0
  while kill -0 "$_pid" 2>/dev/null; do
    _i=$((_i + 1))
    if [ "$_i" -gt $(($2 * 10)) ]; then
      kill -KILL "$_pid" 2>/dev/null
      wait "$_pid" 2>/dev/null
      eval "${1}_rc=137"
      eval "${1}_pid="
      return 1
    fi
    sleep 0.1
  done
  wait "$_pid"
  eval "${1}_rc=$?"
  eval "${1}_pid="
  return 0
}

# wait_for FILE PATTERN SECONDS: until an extended regular expression matches a line of FILE
wait_for() {
  _i=0
  while ! grep -Eq "$2" "$1" 2>/dev/null; do
    _i=$((_i + 1))
    [ "$_i" -le $(($3 * 10)) ] || return 1
    sleep 0.1
  done
  return 0
}

# cleanup: end whatever a scenario left running
cleanup() {
  for _p in $bg_pids; do
    kill -TERM "$_p" 2>/dev/null
  done
  for _p in $bg_pids; do
    wait "$_p" 2>/dev/null
  done
  bg_pids=""
}

pass() {
  echo "PASS $*" >"$dir/result"
}

fail() {
  echo "FAIL $*" >"$dir/result"
}

# the common rig: frame logger on every bus, LCM logger, simulated drives
# start_rig [winchsim options...]
start_rig() {
  start_bg canlog hil_canlog -o "$dir/frames.log" $(echo "$HIL_BUSES" | tr ',' ' ')
  start_bg lcmlog lcm-logger -f -q "$dir/telemetry.lcm"
  start_bg winchsim endless winchsim --image "$HIL_DATA/z12.img" --can "$HIL_BUSES" --start 0,0,1.5 "$@"
  sleep 0.5
}

# stop_rig: simulator, loggers (in that order, so the log holds everything)
stop_rig() {
  stop_bg winchsim
  sleep 0.2
  stop_bg lcmlog INT
  stop_bg canlog
}

# telemetry_csv: decode the LCM log into $dir/telemetry.csv and $dir/telemetry-events.csv
telemetry_csv() {
  endless monitor --log "$dir/telemetry.lcm" --csv "$dir/telemetry.csv" --quiet >"$dir/monitor.log" 2>&1
}

# csv_col FILE NAME: the column number of NAME in the header of FILE (empty when absent)
csv_col() {
  head -n 1 "$1" | tr ',' '\n' | grep -nx "$2" | cut -d: -f1
}

# the frame-log check with the bounds of the Z12 image: targets within the cable length
# the image allows, steps within twice the cable speed limit per cycle
canlog_check() {
  hil_canlog_check --max-cnt "$HIL_MAX_CNT" --max-step-cnt "$HIL_MAX_STEP_CNT" "$@" "$dir/frames.log" \
    >"$dir/canlog-check.txt" 2>&1
}
