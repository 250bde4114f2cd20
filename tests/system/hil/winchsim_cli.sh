#!/usr/bin/env bash
# endless winchsim's command line: every bad input exits 2 with one line naming it; a good
# one gets as far as the sockets (exit 1 with the interface named where the kernel has no
# CAN; where it has, the HIL scenarios run it).
#   winchsim_cli.sh ENDLESS ROBOTS_DIR
set -u
endless=$1
robot=$2/z12.json
fails=0
expect() { # expect CODE NEEDLE ARGS...
  local code=$1 needle=$2
  shift 2
  local err rc
  err=$("$endless" winchsim "$@" 2>&1 >/dev/null)
  rc=$?
  if [ "$rc" != "$code" ] || ! grep -qF -- "$needle" <<<"$err" || [ "$(wc -l <<<"$err")" != 1 ]; then
    echo "FAIL: winchsim $* -> exit $rc, stderr: $err (expected $code and one line with '$needle')"
    fails=$((fails + 1))
  fi
}
expect 2 "exactly one of --image FILE and --robot FILE"
expect 2 "exactly one of" --robot "$robot" --image x.img
expect 2 "nosuch.json" --robot nosuch.json
expect 2 "nosuch.img" --image nosuch.img
expect 2 "robot image refused" --image "$robot"
expect 2 "the robot has no bus 'can7'" --robot "$robot" --can can7=vcan0
expect 2 "4 interfaces for a robot with 3 buses" --robot "$robot" --can a,b,c,d
expect 2 "give every item as BUS=IFACE" --robot "$robot" --can can0=a,b
expect 2 "given twice" --robot "$robot" --can can0=a,0=b
expect 2 "bad interface name" --robot "$robot" --can can0=abcdefghijklmnopq
expect 2 "--nodes '0-3'" --robot "$robot" --nodes 0-3
expect 2 "--nodes '1-x'" --robot "$robot" --nodes 1-x
expect 2 "no node 9" --robot "$robot" --nodes 9
expect 2 "--start" --robot "$robot" --start 0,0
expect 2 "--start" --robot "$robot" --start 0,0,nan
expect 2 "--lag-ms" --robot "$robot" --lag-ms 0
expect 2 "--heartbeat-ms" --robot "$robot" --heartbeat-ms 70000
expect 2 "--duration" --robot "$robot" --duration -1
expect 2 "unknown fault 'meteor'" --robot "$robot" --fault meteor:node=1
expect 2 "no simulated drive has node 5" --robot "$robot" --fault emcy:node=5
expect 2 "cable 1 has no E A" --robot "$robot" --plant "$robot"
expect 2 "the plant needs every drive" --robot "$robot" --plant "$2/z12-cable.json" --nodes 1
expect 2 "--plant-log needs --plant" --robot "$robot" --plant-log x.csv
expect 2 "nosuch.img" --robot "$robot" --plant nosuch.img
expect 2 "--fault needs a SPEC" --robot "$robot" --fault
expect 2 "arguments" --robot "$robot" extra
if "$endless" winchsim --robot "$robot" --can vcan0 --nodes 1-4 --duration 0.2 --quiet >/dev/null 2>&1; then
  :
else
  rc=$?
  err=$("$endless" winchsim --robot "$robot" --can vcan0 --nodes 1-4 --duration 0.2 --quiet 2>&1 >/dev/null)
  if [ "$rc" != 1 ] || ! grep -q "vcan0" <<<"$err"; then
    echo "FAIL: a good command line -> exit $rc: $err (expected 0, or 1 naming vcan0 without CAN)"
    fails=$((fails + 1))
  fi
fi
[ "$fails" = 0 ] && echo "winchsim CLI: all cases ok"
exit $((fails > 0))
