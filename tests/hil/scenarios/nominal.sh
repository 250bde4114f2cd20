# nominal: Z12 (12 drives on 3 buses) turns once about z at (0, 0, 1.5) m. Asserts: the
# firmware exits 0; every drive reached operation enabled (0x06 -> 0x07 -> 0x0F in the frame
# log, drive_state 5 in telemetry); the turn completed (event 5 "trajectory done", commanded
# yaw spans 2 pi); every force while RUNNING within [f_min, f_max]; the final tracking error
# within the image's tolerance; telemetry at >= 95 % of rate / decimation; the frame log is
# valid CiA 402 traffic (SYNC once per cycle per bus, 4 RPDOs before each SYNC).
turn_s=${HIL_TURN_S:-30}
scenario() {
  start_rig
  start_fw "turn:0,0,1.5,$turn_s"
  wait_exit fw $((turn_s + 40)) || { stop_rig; fail "endless-fw did not finish within $((turn_s + 40)) s"; return; }
  stop_rig
  [ "$fw_rc" = 0 ] || { fail "endless-fw exited $fw_rc: $(tail -n 2 "$dir/fw.log" | tr '\n' ' ')"; return; }
  telemetry_csv || { fail "endless monitor could not read the LCM log: $(tail -n 1 "$dir/monitor.log")"; return; }
  check_telemetry_nominal "$dir/telemetry.csv" >"$dir/telemetry-check.txt" 2>&1 ||
    { fail "telemetry: $(tail -n 1 "$dir/telemetry-check.txt")"; return; }
  grep -q '^[^,]*,[^,]*,[^,]*,5,' "$dir/telemetry-events.csv" || { fail "no 'trajectory done' event (telemetry-events.csv)"; return; }
  rate_hz=$(awk -v r="$HIL_RATE" 'BEGIN { printf "%g", r / 10 }')
  endless monitor --log "$dir/telemetry.lcm" --check "rate=$rate_hz,duration=$turn_s,min-fraction=0.95,late-ms=$HIL_LATE_MS" --quiet \
    >"$dir/rate-check.txt" 2>&1 || { fail "telemetry rate: $(tail -n 1 "$dir/rate-check.txt")"; return; }
  canlog_check --strict --require-enabled --nodes-per-bus 4 --buses 3 --min-cycles $((HIL_RATE * turn_s * 95 / 100)) --verbose ||
    { fail "frame log: $(head -n 1 "$dir/canlog-check.txt")"; return; }
  sim_clean || return
  pass "$(cat "$dir/telemetry-check.txt" | tail -n 1); $(tail -n 1 "$dir/rate-check.txt")"
}
