# Shared helpers of the HIL scenarios (POSIX sh: busybox ash in the VM, dash natively).
#
# The runner (tests/system/hil/scenarios/run-all.sh) sets:
#   HIL_DATA   robot files, images, trajectories      PATH   holds every program
#   HIL_OUT    artifact root (one directory per scenario)
#   HIL_RATE   control loop rate [Hz] (the robot's own, 500 Hz for Z12)
#   HIL_BUSES  the vcan interfaces, comma-separated (can0,can1,can2)
# A scenario is a file NAME.sh defining `scenario` (run with its directory as $dir); it ends
# with `pass "detail"` or `fail "what went wrong"`, which write $dir/result.

bg_pids=""
# the robot image of the rig and the firmware (a scenario may set another one of $HIL_DATA)
hil_image=z12.img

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

# wait_for FILE PATTERN SECONDS: until an extended regular expression matches a line of FILE.
# Polls every 0.5 s: each poll forks and execs grep, about a million guest instructions of
# kernel work in the VM, which can delay the firmware's loop by up to ~1.1 ms of guest time;
# in READY (a step of ~800 us per cycle) that is an overrun, and at 10 polls a second the
# firmware's limit (5 overruns within 1 s) faulted the scenario (docs/hil.md, "Virtual time")
hil_poll_s=0.5
wait_for() {
  _i=0
  while ! grep -Eq "$2" "$1" 2>/dev/null; do
    _i=$((_i + 1))
    [ "$_i" -le $(($3 * 2)) ] || return 1
    sleep "$hil_poll_s"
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

# start_canlog: the frame logger on every bus, returning once it records
start_canlog() {
  start_bg canlog hil_canlog -o "$dir/frames.log" $(echo "$HIL_BUSES" | tr ',' ' ')
  wait_for "$dir/canlog.log" '^canlog: recording' 10 || echo "canlog did not start: $(cat "$dir/canlog.log")"
}

# the common rig: frame logger on every bus, LCM logger, simulated drives
# start_rig [winchsim options...]
start_rig() {
  start_canlog
  start_bg lcmlog lcm-logger -f -q "$dir/telemetry.lcm"
  # the drives answer a SYNC before the next cycle: above the firmware's SCHED_FIFO priority
  # (fw_rt) where chrt works, as real drives do not wait for the host's scheduler
  _rt=""
  if chrt -f 60 true 2>/dev/null; then _rt="chrt -f 60"; fi
  start_bg winchsim $_rt endless winchsim --image "$HIL_DATA/$hil_image" --can "$HIL_BUSES" --start 0,0,1.5 "$@"
  sleep 0.5
}

# the firmware's --rt: SCHED_FIFO 80 (its default) where permitted, else normal scheduling,
# which endless-fw refuses without --allow-non-rt
fw_rt() {
  if chrt -f 80 true 2>/dev/null; then echo "--rt 80"; else echo "--rt 0 --allow-non-rt"; fi
}

# vcan hands a frame to the receivers through the backlog of the CPU that sent it: a sender
# that migrates between CPUs can have its frames delivered out of order (an RPDO after the
# SYNC that followed it), which no CAN controller does. The firmware runs pinned to CPU 0
# (natively; the VM under icount has one CPU, where this changes nothing).
fw_cpu() {
  if taskset 1 true 2>/dev/null; then echo "taskset 1"; fi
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

# check_telemetry_nominal CSV: every cable's drive reached operation enabled (5), the
# commanded yaw spans a full turn, every force while RUNNING (state 4) lies in
# [f_min_n, f_max_n], and the last message's tracking error is within $HIL_TRACKING_TOL
# (the image's 0.01 m). Prints one summary line; exit 1 with the reason otherwise.
check_telemetry_nominal() {
  awk -F, -v tol="${HIL_TRACKING_TOL:-0.01}" '
    NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
    {
      rows++
      n = $col["n_cables"]
      for (c = 1; c <= n; c++) if ($col["drive_state_" c] == 5) enabled[c] = 1
      y = $col["rpy_cmd_rad_yaw"]
      if (rows == 1 || y < ymin) ymin = y
      if (rows == 1 || y > ymax) ymax = y
      if ($col["state"] == 4) {
        running++
        lo = $col["f_min_n"]; hi = $col["f_max_n"]
        for (c = 1; c <= n; c++) {
          f = $col["force_n_" c]
          if (f < lo - 1e-6 || f > hi + 1e-6) { bad++; if (!badmsg) badmsg = sprintf("cycle %s cable %d force %s outside [%s, %s]", $col["cycle"], c, f, lo, hi) }
          if (f < fmin || running == 1 && c == 1) fmin = f
          if (f > fmax) fmax = f
        }
      }
      last_err = $col["tracking_error_m"]
      if (last_err > maxerr) maxerr = last_err
    }
    END {
      if (rows == 0) { print "no telemetry rows"; exit 1 }
      for (c = 1; c <= n; c++) if (!enabled[c]) { printf "cable %d never reported operation enabled\n", c; exit 1 }
      if (ymax - ymin < 2 * 3.14159265 - 0.05) { printf "commanded yaw spans %.3f rad, not a full turn\n", ymax - ymin; exit 1 }
      if (running == 0) { print "no message in state RUNNING"; exit 1 }
      if (bad) { printf "%d forces out of bounds, first: %s\n", bad, badmsg; exit 1 }
      if (last_err > tol) { printf "final tracking error %.4g m over %.4g m\n", last_err, tol; exit 1 }
      printf "%d drives enabled, yaw span %.3f rad, forces in [%.3f, %.3f] N over %d running messages, final tracking error %.2g m (max %.2g)\n", n, ymax - ymin, fmin, fmax, running, last_err, maxerr
    }' "$1"
}

# start_fw TRAJECTORY [endless-fw options...]: the firmware on the rig's buses at the HIL rate;
# --pre-homed (winchsim counts from the image's home counts) unless the options name a
# calibration (--calibration FILE, --calibrate POSE: the calibrate scenario)
start_fw() {
  _traj=$1
  shift
  _homing=--pre-homed
  case " $* " in *" --calibration "* | *" --calibrate "*) _homing= ;; esac
  start_bg fw $(fw_cpu) endless-fw --image "$HIL_DATA/$hil_image" --can "$HIL_BUSES" --trajectory "$_traj" \
    --rate "$HIL_RATE" --decimation 10 $(fw_rt) $_homing "$@"
}

# event_line CODE: the first event of that code in telemetry-events.csv (empty when none)
event_line() {
  awk -F, -v c="$1" 'NR > 1 && $4 == c { print; exit }' "$dir/telemetry-events.csv"
}

# event_field LINE N: field N of an events CSV line (1 recv_utime .. 9 node, 10 value, 11 limit)
event_field() {
  echo "$1" | cut -d, -f"$2"
}

# fault_common CODE BUS NODE: the fault reaction every fault scenario asserts: endless-fw
# exited 4 (fault stop), an event CODE naming bus BUS and node NODE (in its fields and its
# text), state FAULT in telemetry, and quick stop (0x0002) to every enabled drive in a valid
# frame log. Sets $ev to the event line.
fault_common() {
  [ "$fw_rc" = 4 ] || { fail "endless-fw exited $fw_rc, expected 4 (fault stop): $(tail -n 1 "$dir/fw.log")"; return 1; }
  telemetry_csv || { fail "endless monitor could not read the LCM log: $(tail -n 1 "$dir/monitor.log")"; return 1; }
  ev=$(event_line "$1")
  [ -n "$ev" ] || { fail "no event $1 (telemetry-events.csv: $(awk -F, 'NR > 1 && $5 == 2 { print $4 }' "$dir/telemetry-events.csv" | tr '\n' ' '))"; return 1; }
  if [ "$(event_field "$ev" 8)" != "$2" ] || [ "$(event_field "$ev" 9)" != "$3" ]; then
    fail "event $1 names bus $(event_field "$ev" 8) node $(event_field "$ev" 9), expected bus $2 node $3"
    return 1
  fi
  echo "$ev" | grep -q "node $3" || { fail "event text does not name node $3: $ev"; return 1; }
  # the state after each event (field 6): FAULT is 7 (telemetry is decimated and may skip it)
  awk -F, 'NR > 1 && $6 == 7 { f = 1 } END { exit !f }' "$dir/telemetry-events.csv" ||
    { fail "no event reports state FAULT (7)"; return 1; }
  canlog_check --require-enabled --require-quick-stop --nodes-per-bus 4 --buses 3 ||
    { fail "frame log: $(head -n 1 "$dir/canlog-check.txt")"; return 1; }
  return 0
}

# first_frame_time REGEX: the timestamp [s] of the first frames.log line matching REGEX
first_frame_time() {
  grep -E "$1" "$dir/frames.log" | head -n 1 | sed 's/^(\([0-9.]*\)).*/\1/'
}
last_frame_time() {
  grep -E "$1" "$dir/frames.log" | tail -n 1 | sed 's/^(\([0-9.]*\)).*/\1/'
}

# sim_clean: the simulated drives' own count of bad values is zero (RPDOs of a wrong length
# or torque offset, targets further from the position than 0.1 s at the speed limit while
# enabled); the summary line of endless winchsim
sim_clean() {
  _line=$(grep '^winchsim: rx ' "$dir/winchsim.log" | tail -n 1)
  echo "$_line" | grep -q 'bad-rpdo 0 target-jumps 0' || { fail "the drives saw bad values: ${_line:-no winchsim summary}"; return 1; }
  return 0
}

# first_fault: the first fault event (severity 2) in telemetry-events.csv (empty when none)
first_fault() {
  awk -F, 'NR > 1 && $5 == 2 { print; exit }' "$dir/telemetry-events.csv"
}

# fault_exit_first: endless-fw exited 4 (fault stop) and its telemetry decodes; sets $first
# to the first fault event
fault_exit_first() {
  [ "$fw_rc" = 4 ] || { fail "endless-fw exited $fw_rc, expected 4 (fault stop): $(tail -n 1 "$dir/fw.log")"; return 1; }
  telemetry_csv || { fail "endless monitor could not read the LCM log: $(tail -n 1 "$dir/monitor.log")"; return 1; }
  first=$(first_fault)
  [ -n "$first" ] || { fail "exit 4 without a fault event in the telemetry"; return 1; }
  return 0
}

# event_text LINE: the text of an events CSV line (the last field, quoted, may hold commas)
event_text() {
  echo "$1" | cut -d, -f12- | sed 's/^"//; s/"$//'
}

# coordinated_stop_check [canlog_check options...]: the frame log of a coordinated stop
# (docs/safety.md) that ends the run: every cycle with every drive commanded enable operation,
# the stop included, is the IK of one pose within 0.1 mm with steps within each winch's speed
# and acceleration limits (hil_canlog_check --image), the last 5 of those cycles stand still
# (ENDLESS_FW_STANDSTILL_CYCLES before the brakes), no quick stop 0x0002 was ever sent, every
# drive was enabled and ends with shutdown 0x06
coordinated_stop_check() {
  canlog_check --image "$HIL_DATA/z12.img" --standstill 5 --no-quick-stop --final-cw 0x06 --require-enabled "$@"
}

# ik_summary: what the IK check of the last canlog_check found (its summary line's tail)
ik_summary() {
  tail -n 1 "$dir/canlog-check.txt" | sed 's/.*, IK of one pose/IK of one pose/'
}
