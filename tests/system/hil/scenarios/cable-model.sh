# cable-model: the second Z12 (robots/z12-cable.json: 25 mm swivelling pulleys, EA 20 kN;
# image section 11) turns once about z at (0, 0, 1.5) m. The simulated drives start at the
# unstretched pulley-aware lengths of the start pose (winchsim computes them from the image's
# cable model at f_min) and then follow what the firmware commands: a drive holds a count, it
# does not know the platform's pose. So the counts are checked where they are made: every
# target the firmware sent while RUNNING against an independent computation (hil_cable_check:
# the pulley construction of tests/support/pulley_ref.h at the commanded pose, stretched back
# by the commanded force, l0 = l / (1 + f / EA)), within 1 count. Asserts also: exit 0, every
# drive enabled, the turn done, forces in bounds, the final tracking error within the image's
# tolerance (FK inverts the same model), valid CiA 402 traffic in the frame log.
hil_image=z12-cable.img
turn_s=${HIL_CABLE_TURN_S:-20}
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
  canlog_check --strict --require-enabled --nodes-per-bus 4 --buses 3 --verbose ||
    { fail "frame log: $(head -n 1 "$dir/canlog-check.txt")"; return; }
  hil_cable_check "$HIL_DATA/$hil_image" "$dir/telemetry.csv" >"$dir/cable-check.txt" 2>&1 ||
    { fail "counts: $(tail -n 1 "$dir/cable-check.txt")"; return; }
  sim_clean || return
  pass "$(tail -n 1 "$dir/cable-check.txt"); $(tail -n 1 "$dir/telemetry-check.txt")"
}
