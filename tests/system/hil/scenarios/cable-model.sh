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
# The drives move a robot of their own (winchsim --plant, docs/cable-model.md "The drives'
# own cable model"): the platform's equilibrium on elastic cables over pulleys for the
# lengths the drums hold, each drive reporting its cable's tension as torque actual. Each
# RUNNING message is compared with the plant's equilibrium of its cycle (hil_cable_check
# --plant): the platform's pose and every tension within a tolerance derived from the counts
# and the drives' lag. A second, short run gives the firmware the plain robots/z12.json image
# (straight rigid cables) against the same plant, holding (0, 0, 1.5) m: that check, on its
# READY, CHECKING and RUNNING messages, must then fail.
hil_image=z12-cable.img
turn_s=${HIL_CABLE_TURN_S:-20}
plain_s=3
scenario() {
  start_rig --plant "$HIL_DATA/z12-cable.img" --plant-log "$dir/plant.csv"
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
  hil_cable_check --plant "$dir/plant.csv" "$HIL_DATA/z12-cable.img" "$dir/telemetry.csv" \
    >"$dir/plant-check.txt" 2>&1 || { fail "plant: $(tail -n 1 "$dir/plant-check.txt")"; return; }
  plain_image || return
  pass "$(tail -n 1 "$dir/cable-check.txt"); $(tail -n 1 "$dir/plant-check.txt"); plain image: $(tail -n 1 "$dir/plain/plant-check.txt"); $(tail -n 1 "$dir/telemetry-check.txt")"
}

# plain_image: the firmware and the drives' start on robots/z12.json's image (no pulleys, no
# stretch) with the cable plant behind the drives, holding the start pose $plain_s s, in
# $dir/plain; the plant check must report messages off (exit 1 and its "off by more than"
# line, for at least half the messages), whatever the firmware did.
plain_image() {
  _main=$dir
  dir=$_main/plain
  mkdir -p "$dir"
  ln -s ../.pids "$dir/.pids"
  hil_image=z12.img
  start_rig --plant "$HIL_DATA/z12-cable.img" --plant-log "$dir/plant.csv"
  start_fw "hold:0,0,1.5,$plain_s"
  wait_exit fw $((plain_s + 40))
  stop_rig
  _rc=2
  if telemetry_csv; then
    hil_cable_check --plant "$dir/plant.csv" --holding "$HIL_DATA/z12-cable.img" \
      "$dir/telemetry.csv" >"$dir/plant-check.txt" 2>&1
    _rc=$?
  fi
  dir=$_main
  hil_image=z12-cable.img
  # most messages off, not a transient (the cable image, checked so, has 1 of 1043 off: the
  # first message of the settling)
  _matched=$(sed -n 's/^plant: \([0-9]*\) of .*/\1/p' "$dir/plain/plant-check.txt" 2>/dev/null)
  _off=$(sed -n 's/.*; \([0-9]*\) messages off by more than.*/\1/p' "$dir/plain/plant-check.txt" 2>/dev/null)
  [ "$_rc" = 1 ] && [ -n "$_off" ] && [ -n "$_matched" ] && [ $((2 * _off)) -ge "$_matched" ] ||
    { fail "plain image against the cable plant: the plant check did not fail as it must (exit $_rc): $(tail -n 1 "$dir/plain/plant-check.txt" 2>/dev/null)"; return 1; }
}
