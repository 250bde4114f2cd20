# sigterm: SIGTERM to endless-fw 5 s into the turn. Asserts: a controlled stop (exit 0, state
# STOPPING then STOPPED, no fault, no quick stop), every drive ends with shutdown (0x0006),
# targets stay within the step bound while slowing down (valid frame log).
scenario() {
  start_rig
  start_fw turn:0,0,1.5,60
  wait_for "$dir/fw.log" 'RUNNING \(state change\)|-> RUNNING' 30 || { stop_rig; fail "never RUNNING: $(tail -n 1 "$dir/fw.log")"; return; }
  sleep 5
  kill -TERM "$fw_pid"
  wait_exit fw 20 || { stop_rig; fail "endless-fw did not stop within 20 s of SIGTERM"; return; }
  stop_rig
  [ "$fw_rc" = 0 ] || { fail "endless-fw exited $fw_rc after SIGTERM, expected 0: $(tail -n 1 "$dir/fw.log")"; return; }
  grep -q 'RUNNING -> QUITTING' "$dir/fw.log" || { fail "no RUNNING -> QUITTING in fw.log"; return; }
  grep -q 'QUITTING -> SHUTDOWN' "$dir/fw.log" || { fail "no QUITTING -> SHUTDOWN in fw.log"; return; }
  grep -q -- '-> STOPPED' "$dir/fw.log" || { fail "no -> STOPPED in fw.log"; return; }
  telemetry_csv || { fail "endless monitor could not read the LCM log"; return; }
  faults=$(awk -F, 'NR > 1 && $5 == 2' "$dir/telemetry-events.csv" | wc -l)
  [ "$faults" = 0 ] || { fail "$faults fault events during a controlled stop"; return; }
  canlog_check --require-enabled --no-quick-stop --final-cw 0x06 --nodes-per-bus 4 --buses 3 ||
    { fail "frame log: $(head -n 1 "$dir/canlog-check.txt")"; return; }
  sim_clean || return
  pass "SIGTERM mid-turn: RUNNING -> QUITTING -> SHUTDOWN -> STOPPED, exit 0, every drive shut down (0x06), no quick stop"
}
