#!/usr/bin/env bash
# endless-fw start-up refusals (no CAN needed: everything here is refused before a socket is
# opened, except the last case, which needs an interface this machine lacks):
# each bad input gets exit code 2 (usage/input) or 3 (refused configuration) and exactly one
# line on stderr that names what was wrong; nothing on stdout.
#   cli.sh ENDLESS_FW [ENDLESS]     (ENDLESS: the host CLI, to pack a valid Z12 image)
set -u
fw=$1
endless=${2:-}
src=$(cd "$(dirname "$0")/../../../.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0

# expect CODE PATTERN ARGS...: exit code CODE, one stderr line matching PATTERN (grep -E)
expect() {
  local code=$1 pattern=$2
  shift 2
  "$fw" "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  local lines
  lines=$(wc -l <"$tmp/err")
  if [ "$rc" -ne "$code" ] || [ "$lines" -ne 1 ] || ! grep -Eq -- "$pattern" "$tmp/err" || [ -s "$tmp/out" ]; then
    echo "FAIL: endless-fw $* -> exit $rc (want $code), $lines stderr line(s), want /$pattern/:"
    sed 's/^/  | /' "$tmp/err"
    fails=$((fails + 1))
  else
    echo "ok: endless-fw $* -> $rc: $(cat "$tmp/err")"
  fi
}

expect 2 "^endless-fw: --image is required" --can vcan0
expect 2 "^endless-fw: --can is required" --image x.img
expect 2 "^endless-fw: unknown option '--sped'" --image x.img --can vcan0 --sped 3
expect 2 "^endless-fw: --rate: 'abc' is not a finite number" --image x.img --can vcan0 --rate abc
expect 2 "^endless-fw: --decimation: 0 is not in" --image x.img --can vcan0 --decimation 0
expect 2 "^endless-fw: --trajectory: field 2 of 'turn:0,zz,1'" --image x.img --can vcan0 --trajectory turn:0,zz,1
expect 2 "^endless-fw: --image '$tmp/none.img': No such file or directory" --image "$tmp/none.img" --can vcan0
# issue 18: a device is not "a directory", and a rate whose period cannot be expressed is refused
expect 2 "^endless-fw: --image '/dev/zero': not a regular file" --image /dev/zero --can vcan0
expect 2 "^endless-fw: --rate: 1e-300 Hz is not in \[1, 20000\]" --image x.img --can vcan0 --rate 1e-300
printf 'not an image at all, just text\n' >"$tmp/garbage.img"
expect 3 "^endless-fw: image '$tmp/garbage.img' refused: " --image "$tmp/garbage.img" --can vcan0

"$fw" --help >"$tmp/help" 2>&1 && grep -q "exit codes" "$tmp/help" || { echo "FAIL: --help"; fails=$((fails + 1)); }

if [ -n "$endless" ] && [ -x "$endless" ]; then
  if "$endless" pack "$src/robots/z12.json" -o "$tmp/z12.img" --grid 0.15 --quiet >"$tmp/pack.log" 2>&1; then
    cp "$tmp/z12.img" "$tmp/flip.img"
    # one flipped byte in the middle: the CRC refuses it
    size=$(stat -c %s "$tmp/flip.img")
    printf '\xff' | dd of="$tmp/flip.img" bs=1 seek=$((size / 2)) conv=notrunc status=none
    expect 3 "^endless-fw: image '$tmp/flip.img' refused: " --image "$tmp/flip.img" --can vcan0,vcan1,vcan2
    expect 2 "^endless-fw: --can: 1 interface given, image '$tmp/z12.img' \(.*\) has 3 buses" \
      --image "$tmp/z12.img" --can vcan0
    expect 3 "^endless-fw: bus load refused: bus [0-9] " --image "$tmp/z12.img" --can vcan0,vcan1,vcan2 --rate 5000 --pre-homed
    expect 3 "^endless-fw: trajectory refused: " --image "$tmp/z12.img" --can vcan0,vcan1,vcan2 \
      --trajectory turn:0,0,25 --quiet --pre-homed
    : >"$tmp/empty.csv" # issue 18: an empty file is at line 1, not line 0
    expect 2 "^endless-fw: --trajectory '$tmp/empty.csv':1:1: line 1, column 1: fewer than 2 waypoints" \
      --image "$tmp/z12.img" --can vcan0,vcan1,vcan2 --trajectory "$tmp/empty.csv" --pre-homed
    printf 't,x,y,z,roll,pitch,yaw\n0,0,0,1.5,0,0,0\n1,0,0,1.5,0,0,x\n' >"$tmp/bad.csv"
    expect 2 "^endless-fw: --trajectory '$tmp/bad.csv':3:" --image "$tmp/z12.img" --can vcan0,vcan1,vcan2 \
      --trajectory "$tmp/bad.csv" --pre-homed
    printf 't,x,y,z,roll,pitch,yaw [grad]\n0,0,0,1.5,0,0,0\n1,0,0,1.5,0,0,1\n' >"$tmp/grad.csv" # issue 18: units
    expect 2 "^endless-fw: --trajectory '$tmp/grad.csv':1:25: .*unknown angle unit 'grad'" --image "$tmp/z12.img" \
      --can vcan0,vcan1,vcan2 --trajectory "$tmp/grad.csv" --pre-homed
    # a refusal names the angle again in the unit of the CSV's header, and is not cut short
    printf 't,x,y,z,roll_deg,pitch_deg,yaw_deg\n0,0,0,1.5,0,0,0\n0.002,0,0,1.5,0,0,360\n' >"$tmp/spin.csv"
    expect 3 "^endless-fw: trajectory refused: .*faster than the loop can represent \\(540 deg in one period, limit 5\\.73 deg\\)$" \
      --image "$tmp/z12.img" --can vcan0,vcan1,vcan2 --trajectory "$tmp/spin.csv" --pre-homed
    # the calibration (docs/flashing.md): a run without one is refused, naming the default
    # path beside the image; a bad file names the line; another robot, image or bus/node
    # is refused before anything is sent
    z=(--image "$tmp/z12.img" --can vcan0,vcan1,vcan2 --quiet --lcm off)
    expect 3 "^endless-fw: calibration '$tmp/z12.calib': No such file or directory \(calibrate first" "${z[@]}"
    crc=$(gzip -c "$tmp/z12.img" | tail -c 8 | od -An -tx4 -N4 | tr -d ' \n')
    calib() { # calib ROBOT CRC BUS_OF_CABLE_1: a calibration file of Z12 on stdout
      printf 'endless-calibration 1\nrobot %s\nimage_crc32 0x%s\npose 0 0 1.5 0 0 0\ncables 12\n' "$1" "$2"
      for i in $(seq 1 12); do
        b=$(((i - 1) / 4)); [ "$i" = 1 ] && b=$3
        printf 'cable %d bus %d node %d vendor 0x00000001 product 0x00000002 revision 0x00000003 serial 0x%08X home_cnt -%d\n' \
          "$i" "$b" $(((i - 1) % 4 + 1)) "$i" $((i * 1000))
      done
    }
    calib endless-z12 "$crc" 0 >"$tmp/z12.calib"
    calib endless-z9 "$crc" 0 >"$tmp/robot.calib"
    expect 3 "^endless-fw: calibration '$tmp/robot.calib' refused: made for robot 'endless-z9', the image is robot 'endless-z12'" \
      "${z[@]}" --calibration "$tmp/robot.calib"
    calib endless-z12 0badc0de 0 >"$tmp/crc.calib"
    expect 3 "^endless-fw: calibration '$tmp/crc.calib' refused: made with image CRC-32 0x0BADC0DE, this image is 0x" \
      "${z[@]}" --calibration "$tmp/crc.calib"
    calib endless-z12 "$crc" 1 >"$tmp/bus.calib"
    expect 3 "^endless-fw: calibration '$tmp/bus.calib' refused: cable 1: bus 1 node 1, the image has bus 0 node 1" \
      "${z[@]}" --calibration "$tmp/bus.calib"
    sed 's/^cable 7 bus 1 node 3 .*serial 0x00000007 /&extra /' "$tmp/z12.calib" >"$tmp/fields.calib"
    expect 2 "^endless-fw: calibration '$tmp/fields.calib': line 12: a cable line has 16 fields" \
      "${z[@]}" --calibration "$tmp/fields.calib"
    mkdir "$tmp/dir.calib"
    expect 3 "^endless-fw: calibration '$tmp/dir.calib': Is a directory" "${z[@]}" --calibration "$tmp/dir.calib"
    expect 2 "^endless-fw: --calibrate: '$tmp/dir.calib' exists and is not a regular file \(not replaced\)" \
      "${z[@]}" --calibration "$tmp/dir.calib" --calibrate 0,0,1.5
    expect 2 "^endless-fw: --calibrate: '0,0' is not X,Y,Z or X,Y,Z,ROLL,PITCH,YAW" "${z[@]}" --calibrate 0,0
    expect 2 "^endless-fw: --calibrate moves nothing: not with --trajectory" "${z[@]}" --calibrate 0,0,1.5 \
      --trajectory hold
    expect 2 "^endless-fw: --pre-homed reads no calibration: not with --calibration" "${z[@]}" --pre-homed \
      --calibration "$tmp/z12.calib"
    expect 3 "^endless-fw: trajectory refused: " "${z[@]}" --calibrate 0,0,25
    # a valid configuration gets as far as the sockets; this machine has no CAN (exit 5)
    if ! ip link show vcan0 >/dev/null 2>&1; then
      expect 5 "^endless-fw: --can vcan0: cannot open a raw CAN socket: " "${z[@]}"
      expect 5 "^endless-fw: --can vcan0: cannot open a raw CAN socket: " "${z[@]}" --calibrate 0,0,1.5,0,0,0.5
      rm "$tmp/z12.calib"
      expect 5 "^endless-fw: --can vcan0: cannot open a raw CAN socket: " "${z[@]}" --pre-homed
    fi
  else
    echo "FAIL: endless pack z12.json:"; sed 's/^/  | /' "$tmp/pack.log"
    fails=$((fails + 1))
  fi
else
  echo "note: no endless CLI: the image cases were not run"
fi

[ "$fails" -eq 0 ] && echo "cli.sh: PASS" || echo "cli.sh: $fails FAILED"
[ "$fails" -eq 0 ]
