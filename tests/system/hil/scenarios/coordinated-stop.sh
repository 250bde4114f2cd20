# coordinated-stop: 6 s into a 20 s yaw turn the winch of node 1 on can0 freezes (winchsim
# fault `frozen`: it stops following while its drive stays enabled and reports), so the
# platform no longer follows (a yaw turn of Z12 changes only the lengths of can0's four cables,
# so one of them freezes): a fault after which every drive can still be commanded
# (docs/safety.md). Asserts: the first fault is tracking error 104 (or the measured-force
# monitor 120 naming bus 0 node 1, which the frozen winch's following error also trips);
# exit 4; in the frame log every cycle in which all 12 drives are commanded enable operation
# (the turn and the whole stop) is the IK of one pose within 0.1 mm (the pose fitted with the
# core's IK, hil_canlog_check --image), each target steps within its winch's speed and
# acceleration limits, the last 5 of those cycles stand still, no quick stop (0x0002) is
# ever sent and every drive ends with shutdown 0x06 (hold, brake, switch off).
scenario() {
  start_rig --fault frozen:node=1,bus=can0,at=6
  start_fw turn:0,0,1.5,20
  wait_exit fw 40 || { stop_rig; fail "endless-fw did not stop within 40 s"; return; }
  stop_rig
  fault_exit_first || return
  code=$(event_field "$first" 4)
  case "$code" in
    104) ;;
    120) [ "$(event_field "$first" 8)" = 0 ] && [ "$(event_field "$first" 9)" = 1 ] ||
      { fail "fault 120 names bus $(event_field "$first" 8) node $(event_field "$first" 9), expected bus 0 node 1"; return; } ;;
    *) fail "first fault ${code:-none}, expected 104 (tracking) or 120 (measured force) of the frozen winch: $first"; return ;;
  esac
  coordinated_stop_check --nodes-per-bus 4 --buses 3 || { fail "frame log: $(head -n 1 "$dir/canlog-check.txt")"; return; }
  pass "fault $code ($(event_text "$first")) -> coordinated stop: $(ik_summary)"
}
