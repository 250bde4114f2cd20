# telemetry-live: endless monitor subscribes live while lcm-logger records the same
# firmware telemetry (Z12 enabled and holding its pose for a few seconds: a short turn is too
# fast for the tracking tolerance). Asserts: the live monitor received telemetry and
# events, and its CSVs are identical to those of `endless monitor --log` on the recorded log
# but for the receive-time columns (recv_utime, late: the logger's and the monitor's receive
# times of a message can differ).
hold_s=${HIL_LIVE_HOLD_S:-6}
# CSV without the recv_utime and late columns
content() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "recv_utime" || $i == "late") skip[i] = 1 }
           { out = ""; for (i = 1; i <= NF; i++) if (!skip[i]) out = out (out == "" ? "" : ",") $i; print out }' "$1"
}
scenario() {
  start_rig
  start_bg live endless monitor --csv "$dir/live.csv" --quiet
  sleep 0.5
  start_fw "hold:0,0,1.5,$hold_s"
  wait_exit fw $((hold_s + 40)) || { stop_bg live; stop_rig; fail "endless-fw did not finish within $((hold_s + 40)) s"; return; }
  sleep 0.5
  stop_bg live
  stop_rig
  [ "$fw_rc" = 0 ] || { fail "endless-fw exited $fw_rc: $(tail -n 1 "$dir/fw.log")"; return; }
  [ "$live_rc" = 0 ] || { fail "live endless monitor exited $live_rc: $(tail -n 1 "$dir/live.log")"; return; }
  telemetry_csv || { fail "endless monitor could not read the LCM log: $(tail -n 1 "$dir/monitor.log")"; return; }
  rows=$(($(wc -l <"$dir/live.csv") - 1))
  events=$(($(wc -l <"$dir/live-events.csv") - 1))
  [ "$rows" -gt 0 ] && [ "$events" -gt 0 ] || { fail "live monitor: $rows telemetry rows, $events events"; return; }
  content "$dir/live.csv" >"$dir/live.content"
  content "$dir/telemetry.csv" >"$dir/log.content"
  cmp -s "$dir/live.content" "$dir/log.content" ||
    { fail "live and log telemetry CSV differ ($rows live rows, $(($(wc -l <"$dir/telemetry.csv") - 1)) from the log)"; return; }
  cut -d, -f2- "$dir/live-events.csv" >"$dir/live-events.content"
  cut -d, -f2- "$dir/telemetry-events.csv" >"$dir/log-events.content"
  cmp -s "$dir/live-events.content" "$dir/log-events.content" || { fail "live and log events CSV differ"; return; }
  pass "live and log agree (receive times aside): $rows telemetry messages, $events events"
}
