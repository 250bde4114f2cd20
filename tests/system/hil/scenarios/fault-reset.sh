# fault-reset: with --hold-on-fault, node 1 on can0 faults (EMCY) 3 s into the turn; SIGUSR1
# (fault reset) re-enables and the turn resumes; SIGTERM ends it. Asserts: fault 106, event 7
# "fault reset", node 1 goes 0x0F -> 0x02 -> 0x80 -> 0x06 -> 0x07 -> 0x0F, RUNNING again
# with the trajectory time advancing after the reset, controlled stop (exit 0).
scenario() {
  start_rig --fault emcy:node=1,bus=can0,at=3
  start_fw turn:0,0,1.5,60 --hold-on-fault
  wait_for "$dir/fw.log" 'emergency message' 30 || { stop_rig; fail "no EMCY fault: $(tail -n 1 "$dir/fw.log")"; return; }
  sleep 1
  kill -USR1 "$fw_pid"
  wait_for "$dir/fw.log" 'fault reset' 10 || { stop_rig; fail "no fault reset event after SIGUSR1"; return; }
  n=0
  while [ "$(grep -c -- '-> RUNNING' "$dir/fw.log")" -lt 2 ]; do
    n=$((n + 1))
    [ "$n" -le 40 ] || { stop_rig; fail "not RUNNING again within 20 s of the reset: $(tail -n 1 "$dir/fw.log")"; return; }
    sleep "$hil_poll_s" # as wait_for (lib.sh): the loop goes through READY again
  done
  sleep 3
  kill -TERM "$fw_pid"
  wait_exit fw 20 || { stop_rig; fail "endless-fw did not stop within 20 s of SIGTERM"; return; }
  stop_rig
  [ "$fw_rc" = 0 ] || { fail "endless-fw exited $fw_rc, expected 0 after the reset and SIGTERM"; return; }
  telemetry_csv || { fail "endless monitor could not read the LCM log"; return; }
  ev=$(event_line 106)
  [ -n "$ev" ] && [ "$(event_field "$ev" 8)" = 0 ] && [ "$(event_field "$ev" 9)" = 1 ] ||
    { fail "no event 106 naming bus 0 node 1 ($ev)"; return; }
  reset=$(event_line 7)
  [ -n "$reset" ] || { fail "no event 7 (fault reset)"; return; }
  reset_cycle=$(event_field "$reset" 3)
  # motion resumed: RUNNING messages after the reset whose trajectory time advances
  awk -F, -v rc="$reset_cycle" 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
    $c["cycle"] > rc && $c["state"] == 4 { if (n == 0) t0 = $c["t_traj_s"]; n++; t1 = $c["t_traj_s"] }
    END { if (n < 3 || t1 - t0 < 1.0) { printf "after the reset: %d RUNNING messages, trajectory time %.2f -> %.2f s\n", n, t0, t1; exit 1 }
          printf "resumed: %d RUNNING messages, trajectory time %.2f -> %.2f s\n", n, t0, t1 }' \
    "$dir/telemetry.csv" >"$dir/resume.txt" || { fail "$(cat "$dir/resume.txt")"; return; }
  canlog_check --require-enabled --nodes-per-bus 4 --buses 3 --verbose || { fail "frame log: $(head -n 1 "$dir/canlog-check.txt")"; return; }
  seq=$(grep 'can0 node 1:' "$dir/canlog-check.txt")
  echo "$seq" | grep -q '0x0F 0x02 0x80 0x06 0x07 0x0F' || { fail "can0 node 1 controlwords: $seq"; return; }
  sim_clean || return
  pass "fault 106 -> SIGUSR1 -> fault reset -> 0x80 0x06 0x07 0x0F -> $(cat "$dir/resume.txt")"
}
