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

bg() { # bg NAME CMD...: in the background, output in $dir/NAME.log, pid in $NAME
  local n=$1; shift
  "$@" >"$dir/$n.log" 2>&1 &
  printf -v "$n" '%s' "$!"
  pids+=($!)
}
wait_line() { # wait_line FILE REGEX SECONDS (guest time)
  local i=0
  until grep -Eq "$2" "$1" 2>/dev/null; do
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
