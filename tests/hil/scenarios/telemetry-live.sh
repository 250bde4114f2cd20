# telemetry-live: endless monitor subscribes live while lcm-logger records the same
# firmware telemetry (a short turn of Z12). Asserts: the live monitor received telemetry and
# events, and its CSVs are identical to those of `endless monitor --log` on the recorded log
# (both take the kernel's receive timestamp, so even recv_utime agrees).
turn_s=${HIL_LIVE_TURN_S:-8}
scenario() {
  start_rig
  start_bg live endless monitor --csv "$dir/live.csv" --quiet
  sleep 0.5
  start_bg fw endless-fw --image "$HIL_DATA/z12.img" --can "$HIL_BUSES" --trajectory "turn:0,0,1.5,$turn_s" \
    --rate "$HIL_RATE" --decimation 10 $HIL_FW_OPTS
  wait_exit fw $((turn_s + 40)) || { stop_bg live; stop_rig; fail "endless-fw did not finish within $((turn_s + 40)) s"; return; }
  sleep 0.5
  stop_bg live
  stop_rig
  [ "$live_rc" = 0 ] || { fail "live endless monitor exited $live_rc: $(tail -n 1 "$dir/live.log")"; return; }
  telemetry_csv || { fail "endless monitor could not read the LCM log: $(tail -n 1 "$dir/monitor.log")"; return; }
  rows=$(($(wc -l <"$dir/live.csv") - 1))
  events=$(($(wc -l <"$dir/live-events.csv") - 1))
  [ "$rows" -gt 0 ] && [ "$events" -gt 0 ] || { fail "live monitor: $rows telemetry rows, $events events"; return; }
  cmp -s "$dir/live.csv" "$dir/telemetry.csv" ||
    { fail "live and log telemetry CSV differ ($rows live rows, $(($(wc -l <"$dir/telemetry.csv") - 1)) from the log)"; return; }
  cmp -s "$dir/live-events.csv" "$dir/telemetry-events.csv" || { fail "live and log events CSV differ"; return; }
  pass "live and log identical: $rows telemetry messages, $events events (endless-fw exit $fw_rc)"
}
