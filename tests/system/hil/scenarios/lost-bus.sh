# lost-bus: 3 s into a 20 s yaw turn (RUNNING) can2 is set down (`ip link set can2 down`):
# what SocketCAN does when a controller's interface goes away (an adapter unplugged, a
# controller stopped): every read of its sockets fails once with ENETDOWN, every send with
# ENETDOWN, nothing of its drives arrives and nothing reaches them. (A bus-off error frame
# alone would leave the bus's drives talking on vcan; killing a simulator leaves the
# master's frames on a live bus.) The drives of can0 and can1 can still be commanded.
# Asserts: exit 4; the first fault names bus 2 (stale feedback 119 or heartbeat timeout 107
# of one of its drives); on can0 and can1 the coordinated stop of coordinated-stop.sh (every
# cycle with all their 8 drives enabled the IK of one pose within 0.1 mm, speed and
# acceleration limits, standstill, no quick stop, shutdown 0x06 to each of them; can2 is
# left out of the SYNC-count comparison: hil_canlog_check --lost-bus); can2 is set up again
# afterwards (the scenarios share the buses). Not asserted: that can2's drives stop by their
# own reaction to the master's lost heartbeat (0x1016, 0x6007 = 3): in a VM run they were
# still enabled a second after the run (winchsim's summary), cause not found yet.
scenario() {
  start_rig
  start_fw turn:0,0,1.5,20
  wait_for "$dir/fw.log" 'CHECKING -> RUNNING' 40 || { stop_rig; fail "endless-fw not RUNNING within 40 s: $(tail -n 1 "$dir/fw.log")"; return; }
  sleep 3
  ip link set can2 down || { stop_rig; fail "ip link set can2 down failed"; return; }
  if ! wait_exit fw 40; then
    ip link set can2 up
    stop_rig
    fail "endless-fw did not stop within 40 s of can2 going down"
    return
  fi
  ip link set can2 up
  stop_rig
  fault_exit_first || return
  code=$(event_field "$first" 4)
  case "$code" in
    107|119) ;;
    *) fail "first fault ${code:-none}, expected 119 (stale feedback) or 107 (heartbeat timeout) of a drive on can2: $first"; return ;;
  esac
  [ "$(event_field "$first" 8)" = 2 ] || { fail "fault $code names bus $(event_field "$first" 8), expected bus 2: $first"; return; }
  coordinated_stop_check --lost-bus can2 --buses 3 || { fail "frame log: $(head -n 1 "$dir/canlog-check.txt")"; return; }
  txerr=$(sed -n 's/.* tx_errors=\([0-9]*\).*/\1/p' "$dir/fw.log" | tail -n 1)
  pass "can2 down -> fault $code on bus 2 node $(event_field "$first" 9) ($(event_text "$first")); can0, can1: coordinated stop: $(ik_summary); sends refused by the down interface: ${txerr:-?}"
}
