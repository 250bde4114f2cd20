#!/usr/bin/env bash
# The interop scenarios inside the HIL VM's chroot of the host's root (tests/system/interop/run).
#   scenarios.sh ROOT BUILD DATA OUT NAME...
# Each NAME gets OUT/NAME/ (logs, frames.log) and OUT/NAME/result.
root=$1 build=$2 data=$3 out=$4
shift 4
here=$root/tests/system/interop
py=$root/build/interop/venv/bin/python
export PATH=$build/host:$build/firmware/port/linux:$build/tests/system/hil:$PATH
export PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1
pids=()
# the loop rate of the runs against the Python drives: 100 Hz (endless-fw --rate). At the
# robot's 500 Hz the twelve drives' interpreter, in the 1-instruction-per-ns guest, answered
# about 5 of the 12 SYNCs' TPDOs per cycle and the turn faulted on tracking error
export INTEROP_RATE=${INTEROP_RATE:-100}

bg() { # bg NAME CMD...: in the background, output in $dir/NAME.log, pid in $NAME
  local n=$1; shift
  "$@" >"$dir/$n.log" 2>&1 &
  printf -v "$n" '%s' "$!"
  pids+=($!)
}
wait_line() { # wait_line FILE REGEX SECONDS (guest time)
  local i=0
  until grep -Eq -- "$2" "$1" 2>/dev/null; do
    i=$((i + 1)); [ "$i" -le $(($3 * 2)) ] || return 1; sleep 0.5
  done
}
wait_pid() { # wait_pid PID SECONDS: its status, or 124 after killing it
  local i=0
  while kill -0 "$1" 2>/dev/null; do
    i=$((i + 1))
    if [ "$i" -gt $(($2 * 10)) ]; then kill -KILL "$1" 2>/dev/null; wait "$1" 2>/dev/null; return 124; fi
    sleep 0.1
  done
  wait "$1"
}
stop() { for p in "$@"; do kill -TERM "$p" 2>/dev/null; done; for p in "$@"; do wait "$p" 2>/dev/null; done; }
pass() { echo "PASS $*" >"$dir/result"; }
fail() { echo "FAIL $*" >"$dir/result"; }
canlog_start() {
  bg canlog hil_canlog -o "$dir/frames.log" "$@"
  wait_line "$dir/canlog.log" '^canlog: recording' 20
}

# the canopen library's master against endless winchsim on can0 (nodes 1-4 of the Z12 image)
sc_master-winchsim() {
  canlog_start can0
  bg sim endless winchsim --image "$data/z12.img" --can can0 --start 0,0,1.5
  bg master "$py" "$here/master_winchsim.py" --can can0 --nodes 1-4
  wait_pid "$master" 600
  local rc=$?
  stop "$sim" "$canlog"
  local line
  line=$(grep '^master: \(PASS\|FAIL\)' "$dir/master.log" | tail -n 1)
  if [ "$rc" = 0 ] && [ -n "$line" ]; then pass "${line#master: PASS }"; else fail "master exit $rc: ${line:-$(tail -n 1 "$dir/master.log")}"; fi
}

# the independent drives (drives.py) on the three buses, then endless-fw: start_drives ARGS...
start_drives() {
  canlog_start can0 can1 can2
  # normal scheduling: the firmware's SCHED_FIFO loop preempts the interpreter (at FIFO 60,
  # as winchsim runs, the drives' Python starved the loop into overruns at NMT start)
  bg drives "$py" "$here/drives.py" --robot "$root/robots/z12.json" --start 0,0,1.5 --can can0,can1,can2 "$@"
  wait_line "$dir/drives.log" '^drives: ready' 3000 || { fail "the drives did not start: $(tail -n 1 "$dir/drives.log")"; return 1; }
}
start_fw() { # start_fw TRAJECTORY [endless-fw options]
  local traj=$1; shift
  # SCHED_FIFO where permitted, else normal scheduling, which endless-fw runs only with
  # --allow-non-rt
  local rt="0 --allow-non-rt"
  if chrt -f 50 true 2>/dev/null; then rt=50; fi
  bg fw endless-fw --image "$data/z12.img" --can can0,can1,can2 --trajectory "$traj" --rate "$INTEROP_RATE" \
    --decimation 10 --rt $rt --pre-homed "$@"
}
stop_drives() { stop "$drives"; sleep 0.2; stop "$canlog"; }
# the HIL nominal scenario's 40 s yaw turn at (0, 0, 1.5) m
turn_s=${INTEROP_TURN_S:-40}

# the nominal turn against the drives, with endless's mapping as their factory one (today's
# endless-fw configures no PDO): every drive enabled, followed the turn, the firmware exits 0
sc_drives-nominal() {
  start_drives --factory endless || return
  start_fw "turn:0,0,1.5,$turn_s"
  wait_pid "$fw" $((turn_s + 60)); local rc=$?
  stop_drives
  [ "$rc" = 0 ] || { fail "endless-fw exited $rc: $(tail -n 2 "$dir/fw.log" | tr '\n' ' ')"; return; }
  local n_en n_sum
  n_en=$(grep -c -- '-> operation enabled' "$dir/drives.log")
  n_sum=$(grep -c '^drive .* tpdo=' "$dir/drives.log")
  [ "$n_sum" = 12 ] || { fail "$n_sum drive summaries, expected 12"; return; }
  [ "$n_en" -ge 12 ] || { fail "$n_en drives reached operation enabled, expected 12"; return; }
  local min
  min=$(sed -n 's/.* tpdo=\([0-9]*\).*/\1/p' "$dir/drives.log" | sort -n | head -n 1)
  [ "$min" -ge $((turn_s * INTEROP_RATE)) ] || { fail "a drive sent only $min TPDOs (turn: $((turn_s * INTEROP_RATE)) cycles)"; return; }
  grep -q 'trajectory done\|event 5\|done' "$dir/fw.log" || true
  pass "12 drives enabled, each >= $min TPDOs, endless-fw exit 0: $(grep 'endless-fw: summary:' "$dir/fw.log" | tail -n 1 | cut -c1-120)"
}

# the scenarios below need the start-up of issue 15 (PDO configuration by SDO, 0x1018 read and
# compared, 0x1016 / master heartbeat): the drives keep the generic factory mapping of
# servo402.eds (RPDO1 = controlword, TPDO1 = statusword, type 255)

# refused: refused_common WHAT REGEX — endless-fw ends non-zero before any drive is enabled,
# with a line matching REGEX (the bus, node and object it names)
refused_common() {
  wait_pid "$fw" 120; local rc=$?
  stop_drives
  [ "$rc" != 0 ] && [ "$rc" != 124 ] || { fail "endless-fw exited $rc, expected a refusal ($1)"; return; }
  grep -Eiq "$2" "$dir/fw.log" || { fail "no line naming $1 in fw.log: $(grep -i 'fault\|refus\|error' "$dir/fw.log" | head -n 1)"; return; }
  ! grep -q -- '-> operation enabled' "$dir/drives.log" || { fail "a drive was enabled despite $1"; return; }
  pass "endless-fw exit $rc, no drive enabled: $(grep -Ei "$2" "$dir/fw.log" | head -n 1 | cut -c1-140)"
}

# a drive whose 0x1018 is not the expected one (product code 0x00402002 on can1 node 2)
sc_drives-identity() {
  [ -f "$data/z12-identity.img" ] || { fail "no z12-identity.img in $data (tests/system/interop/run packs it)"; return; }
  start_drives --identity can1:2=0x000000E5,0x00402002 || return
  bg fw endless-fw --image "$data/z12-identity.img" --can can0,can1,can2 --trajectory "turn:0,0,1.5,$turn_s" \
    --rate "$INTEROP_RATE" --decimation 10 --pre-homed
  refused_common "the wrong identity of bus 1 node 2" '1018.*(node 2|2:)|(node 2|2:).*1018|identity'
}

# a drive that keeps another TPDO1 mapping entry 2 than the one written (can2 node 3)
sc_drives-readback() {
  start_drives --readback-differs can2:3 || return
  start_fw "turn:0,0,1.5,$turn_s"
  refused_common "the differing read-back of 0x1A00:02 on bus 2 node 3" '1a00'
}

# a drive that aborts the write of 0x6060 (modes of operation) with 0x06090030 (can0 node 4)
sc_drives-sdo-abort() {
  start_drives --sdo-abort can0:4=6060:00:0x06090030 || return
  start_fw "turn:0,0,1.5,$turn_s"
  refused_common "the SDO abort of 0x6060 by bus 0 node 4" '6060.*06090030|06090030.*6060'
}

# the master killed (SIGKILL) while running: every drive's heartbeat consumer (0x1016:1,
# written by endless-fw) notices and reacts (0x6007)
sc_drives-master-killed() {
  start_drives || return
  start_fw "turn:0,0,1.5,$turn_s"
  wait_line "$dir/fw.log" '-> RUNNING' 120 || { stop "$fw"; stop_drives; fail "endless-fw did not reach RUNNING: $(tail -n 1 "$dir/fw.log")"; return; }
  sleep 2
  kill -KILL "$fw"; wait "$fw" 2>/dev/null
  sleep 2
  stop_drives
  local n_cons n_lost
  n_cons=$(grep -c 'heartbeat consumer 0x1016:1 = 0x00[0-9A-F]\{6\}' "$dir/drives.log")
  n_lost=$(grep -c 'hb_timeouts=1$' "$dir/drives.log")
  [ "$n_cons" -ge 12 ] || { fail "$n_cons drives got a heartbeat consumer (0x1016:1), expected 12"; return; }
  [ "$n_lost" = 12 ] || { fail "$n_lost of 12 drives noticed the master's heartbeat loss"; return; }
  grep -q 'heartbeat reaction: operation enabled -> ' "$dir/drives.log" || { fail "no drive left operation enabled on the loss"; return; }
  pass "12 drives noticed the killed master through 0x1016 and reacted: $(grep -m1 'heartbeat reaction' "$dir/drives.log")"
}

for name in "$@"; do
  dir=$out/$name
  rm -rf "$dir"; mkdir -p "$dir"
  t0=$(cut -d' ' -f1 /proc/uptime)
  pids=()
  if declare -F "sc_$name" >/dev/null; then "sc_$name"; else fail "no scenario $name"; fi
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done
  [ -s "$dir/result" ] || fail "the scenario ended without a result"
  read -r verdict detail <"$dir/result"
  echo "interop: $verdict $name (guest $t0 -> $(cut -d' ' -f1 /proc/uptime) s): $detail"
done
