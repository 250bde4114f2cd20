# bus-garbage: during a turn, can2 carries frames endless does not use and drive frames of
# the wrong length (from 2 s to 6 s), then error frames (from 7 s). Documented reaction
# (docs/telemetry.md): garbage is counted and ignored, the loop keeps running; more than
# 10 error frames in 1 s on a bus is fault 109 (error-frame storm): a coordinated stop in
# platform space (docs/safety.md: the drives can still be commanded), then the default end
# of a fault: hold, brake, shutdown (0x06) to every drive, no quick stop, exit 4.
# Asserts: no fault while only garbage is on the bus; then either still running (a kernel
# that drops user-space error frames) or fault 109/108 naming bus 2; in every case the
# frame log of the master is valid (no bad value ever sent).
scenario() {
  start_rig --fault garbage:bus=can2,count=3,at=2,for=4 --fault error-frames:bus=can2,count=1,at=7
  start_fw turn:0,0,1.5,60 --duration 12
  wait_exit fw 45 || { stop_rig; fail "endless-fw did not stop within 45 s"; return; }
  stop_rig
  telemetry_csv || { fail "endless monitor could not read the LCM log: $(tail -n 1 "$dir/monitor.log")"; return; }
  sim_clean || return
  garbage=$(grep -cE ' can2 (07F|100|2FF|3A5|47E|555|6FF|7EF)#| can2 18[1-4]#[0-9A-F]{6}$| can2 70[1-4]#$| can2 08[1-4]#[0-9A-F]{4}$' "$dir/frames.log")
  [ "$garbage" -gt 0 ] || { fail "no garbage frame reached can2"; return; }
  errors=$(grep -cE ' can2 2[0-9A-F]{7}#' "$dir/frames.log")
  canlog_check --require-enabled --nodes-per-bus 4 --buses 3 || { fail "frame log: $(head -n 1 "$dir/canlog-check.txt")"; return; }
  # the first fault, if any, came after the garbage phase and is about bus 2's error frames
  first=$(awk -F, 'NR > 1 && $5 == 2 { print; exit }' "$dir/telemetry-events.csv")
  if [ -z "$first" ]; then
    [ "$fw_rc" = 0 ] || { fail "endless-fw exited $fw_rc without a fault event"; return; }
    pass "$garbage garbage frames and $errors error frames on can2: kept running, controlled stop at 12 s"
    return
  fi
  code=$(event_field "$first" 4)
  case "$code" in
    108|109) ;;
    *) fail "fault $code during garbage/error frames: $first"; return ;;
  esac
  [ "$errors" -gt 0 ] || { fail "fault $code without an error frame on the bus: $first"; return; }
  [ "$(event_field "$first" 8)" = 2 ] || { fail "fault $code names bus $(event_field "$first" 8), expected 2"; return; }
  [ "$fw_rc" = 4 ] || { fail "endless-fw exited $fw_rc after fault $code, expected 4"; return; }
  canlog_check --no-quick-stop --final-cw 0x06 --nodes-per-bus 4 --buses 3 || { fail "not a coordinated stop ending in shutdown: $(head -n 1 "$dir/canlog-check.txt")"; return; }
  pass "$garbage garbage frames ignored; $errors error frames on can2 -> fault $code on bus 2, coordinated stop, every drive shut down"
}
