# certified: Z12 with a certified image (endless pack --certify: the full turn proved feasible
# in every pose of the cells around (0, 0, 1.5) m; tests/system/hil/run packs it, the cells
# whose centre lies in the certify box, 0.4 m wide). Asserts:
#   1. the nominal turn at (0, 0, 1.5), inside certified-inside cells: exit 0, every drive
#      enabled, the turn done, forces within [f_min, f_max], a valid frame log;
#   2. a trajectory from there to x = 0.5 m (in the workspace map, outside the certified
#      cells): refused before motion (exit 3) with the verdict "outside the certified map"
#      (NOT_CERTIFIED), no enable operation and no target change on the buses.
turn_s=${HIL_CERT_TURN_S:-10}
cert_fw() {
  start_bg fw $(fw_cpu) endless-fw --image "$HIL_DATA/z12-certified.img" --can "$HIL_BUSES" --trajectory "$1" \
    --rate "$HIL_RATE" --decimation 10 $(fw_rt) --pre-homed
}
scenario() {
  [ -f "$HIL_DATA/z12-certified.img" ] || { fail "no certified image in $HIL_DATA"; return; }
  # the image says what it certified (endless inspect, the firmware's parser)
  endless inspect "$HIL_DATA/z12-certified.img" >"$dir/inspect.txt" 2>&1 || { fail "endless inspect: $(tail -n 1 "$dir/inspect.txt")"; return; }
  cert=$(grep '^certified map:' "$dir/inspect.txt")
  [ -n "$cert" ] || { fail "the image has no certified map (inspect.txt)"; return; }
  # 1. the turn inside the certified cells
  start_rig
  cert_fw "turn:0,0,1.5,$turn_s"
  wait_exit fw $((turn_s + 40)) || { stop_rig; fail "endless-fw did not finish within $((turn_s + 40)) s"; return; }
  stop_rig
  [ "$fw_rc" = 0 ] || { fail "the certified turn: endless-fw exited $fw_rc: $(tail -n 2 "$dir/fw.log" | tr '\n' ' ')"; return; }
  telemetry_csv || { fail "endless monitor could not read the LCM log: $(tail -n 1 "$dir/monitor.log")"; return; }
  check_telemetry_nominal "$dir/telemetry.csv" >"$dir/telemetry-check.txt" 2>&1 ||
    { fail "telemetry: $(tail -n 1 "$dir/telemetry-check.txt")"; return; }
  grep -q '^[^,]*,[^,]*,[^,]*,5,' "$dir/telemetry-events.csv" || { fail "no 'trajectory done' event (telemetry-events.csv)"; return; }
  canlog_check --require-enabled --nodes-per-bus 4 --buses 3 ||
    { fail "frame log of the turn: $(head -n 1 "$dir/canlog-check.txt")"; return; }
  turn=$(tail -n 1 "$dir/telemetry-check.txt")
  mkdir -p "$dir/turn"
  mv "$dir"/*.log "$dir/telemetry.lcm" "$dir"/telemetry*.csv "$dir"/*-check.txt "$dir/turn/"
  # 2. out of the certified cells, still in the workspace map
  {
    echo "t,x,y,z,roll,pitch,yaw"
    for i in 0 1 2 3 4 5 6 7 8 9 10; do
      awk -v i="$i" 'BEGIN { printf "%.1f,%.3f,0,1.5,0,0,0\n", i * 0.5, i * 0.05 }'
    done
  } >"$dir/leave-certified.csv"
  start_rig
  cert_fw "$dir/leave-certified.csv"
  wait_exit fw 20 || { stop_rig; fail "endless-fw did not exit within 20 s"; return; }
  sleep 0.3
  stop_rig
  [ "$fw_rc" = 3 ] || { fail "leaving the certified cells: endless-fw exited $fw_rc, expected 3 (refused): $(tail -n 1 "$dir/fw.log")"; return; }
  line=$(grep -i 'certified' "$dir/fw.log" | head -n 1)
  [ -n "$line" ] || { fail "no line naming the certified map (fw.log: $(tail -n 1 "$dir/fw.log"))"; return; }
  canlog_check --no-motion || { fail "frame log of the refused plan: $(head -n 1 "$dir/canlog-check.txt")"; return; }
  pass "$cert; the turn: $turn; out of it: $line"
}
