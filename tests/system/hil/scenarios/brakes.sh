# brakes: the Z12 with holding brakes commanded by the master (z12-brakes.img: controlword
# bit 14 on cables 1, 3, .., 0x60FE:1 on cables 2, 4, ..; engage 150 ms, release 100 ms, packed
# by tests/system/hil/run from robots/z12.json); the simulated drives model the same brakes.
# SIGTERM (QUIT) 3 s into the turn. Asserts, from the frame log (hil_canlog_check --brakes):
# at start no brake is released before every drive reported OPERATION ENABLED; at the end every
# brake is applied while every winch stands still, no target moves from then on, and the first
# switch-off (0x06) comes at least the engage time after the last apply; 6 brakes by the
# controlword, 6 by 0x60FE:1. Also: a controlled stop (exit 0, QUITTING -> SHUTDOWN ->
# STOPPED, no quick stop), and the drives saw no motion against a closed brake and no SYNC with
# the power off and the brake open (winchsim's moved-braked and unbraked-off), every brake
# closed at the end.
hil_image=z12-brakes.img
brake_engage_ms=150
scenario() {
  [ -f "$HIL_DATA/$hil_image" ] || { fail "no $hil_image in $HIL_DATA (tests/system/hil/run packs it)"; return; }
  start_rig
  start_fw turn:0,0,1.5,60
  wait_for "$dir/fw.log" 'RUNNING \(state change\)|-> RUNNING' 30 || { stop_rig; fail "never RUNNING: $(tail -n 1 "$dir/fw.log")"; return; }
  sleep 3
  kill -TERM "$fw_pid"
  wait_exit fw 20 || { stop_rig; fail "endless-fw did not stop within 20 s of SIGTERM"; return; }
  stop_rig
  [ "$fw_rc" = 0 ] || { fail "endless-fw exited $fw_rc after SIGTERM, expected 0: $(tail -n 1 "$dir/fw.log")"; return; }
  grep -q 'QUITTING -> SHUTDOWN' "$dir/fw.log" || { fail "no QUITTING -> SHUTDOWN in fw.log"; return; }
  grep -q -- '-> STOPPED' "$dir/fw.log" || { fail "no -> STOPPED in fw.log"; return; }
  canlog_check --require-enabled --no-quick-stop --final-cw 0x06 --nodes-per-bus 4 --buses 3 --brakes "$brake_engage_ms" ||
    { fail "frame log: $(head -n 1 "$dir/canlog-check.txt")"; return; }
  modes=$(sed -n 's/^canlog-check: brakes: //p' "$dir/canlog-check.txt")
  [ "$modes" = "6 by controlword bit 14, 6 by 0x60FE:1" ] || { fail "brakes commanded: '$modes', expected 6 by controlword bit 14, 6 by 0x60FE:1"; return; }
  sim_clean || return
  sim=$(grep '^winchsim: rx ' "$dir/winchsim.log" | tail -n 1)
  echo "$sim" | grep -q 'brakes closed 12 moved-braked 0 unbraked-off 0$' ||
    { fail "the drives' brakes: ${sim##*; }"; return; }
  pass "QUIT mid-turn with 12 brakes ($modes): released after enable, applied at standstill, switched off >= $brake_engage_ms ms later; drives: ${sim##*; }"
}
