# stale-drive: 6 s into a 20 s yaw turn node 2 on can0 holds every TPDO1 back for 10 s
# (winchsim `late-tpdo`, delay 10000 ms: at most 32 held, the rest dropped, so none arrives
# before the run ends) while its heartbeat goes on: stale feedback, a fault after which every
# drive can still be commanded (docs/safety.md). Asserts: fault 119 naming bus 0 node 2, its
# age (the event's value) exactly one cycle past its limit (the firmware's TPDO age limit in
# cycles, the event's limit), node 2's heartbeats still on the bus after its last TPDO, exit 4,
# and the coordinated stop of coordinated-stop.sh in the frame log (IK of one pose within
# 0.1 mm in every enabled cycle, speed and acceleration limits, standstill, no quick stop,
# shutdown 0x06 to every drive).
scenario() {
  start_rig --fault late-tpdo:node=2,bus=can0,at=6,delay=10000
  start_fw turn:0,0,1.5,20
  wait_exit fw 40 || { stop_rig; fail "endless-fw did not stop within 40 s"; return; }
  stop_rig
  fault_exit_first || return
  [ "$(event_field "$first" 4)" = 119 ] || { fail "first fault $(event_field "$first" 4), expected 119 (stale feedback): $first"; return; }
  [ "$(event_field "$first" 8)" = 0 ] && [ "$(event_field "$first" 9)" = 2 ] ||
    { fail "fault 119 names bus $(event_field "$first" 8) node $(event_field "$first" 9), expected bus 0 node 2"; return; }
  age=$(event_field "$first" 10)
  limit=$(event_field "$first" 11)
  awk -v a="$age" -v l="$limit" 'BEGIN { exit !(l >= 1 && a == l + 1) }' ||
    { fail "stale feedback reported at an age of $age cycles (limit $limit): expected limit + 1"; return; }
  t_tpdo=$(last_frame_time ' can0 182#')
  t_hb=$(last_frame_time ' can0 702#')
  awk -v a="$t_tpdo" -v b="$t_hb" 'BEGIN { exit !(b > a + 0.2) }' ||
    { fail "node 2's heartbeat stopped with its TPDO (last TPDO $t_tpdo s, last heartbeat $t_hb s)"; return; }
  coordinated_stop_check --nodes-per-bus 4 --buses 3 || { fail "frame log: $(head -n 1 "$dir/canlog-check.txt")"; return; }
  pass "fault 119 on bus 0 node 2 at an age of $age cycles (limit $limit), heartbeats on after its last TPDO -> coordinated stop: $(ik_summary)"
}
