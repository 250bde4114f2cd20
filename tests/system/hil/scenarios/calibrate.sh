# calibrate: drives whose counts are offset by arbitrary amounts (winchsim --offsets: no
# drive counts from zero cable length), the platform at the start pose (0, 0, 1.5) m.
# Asserts: a run without a calibration file is refused (exit 3, one line naming the file)
# before any frame; `endless-fw --calibrate 0,0,1.5` exits 0 without enabling a drive and
# writes a file whose home counts are the offsets (+-1 count); the turn with that file
# completes with every force in bounds and the final tracking error within the image's
# tolerance (the firmware's lengths are true); the same file with the serials of cables 1
# and 2 exchanged (the two drives swapped after the calibration) is refused at start-up with
# the 0x1018:04 mismatch (fault 125, exit 4) and no drive enabled.
turn_s=${HIL_CALIB_TURN_S:-10}
offsets=123457,-987653,42,-5,2000001,-300000,7777777,-1,654321,-424242,99,-31415926
scenario() {
  start_rig --offsets "$offsets"
  endless-fw --image "$HIL_DATA/z12.img" --can "$HIL_BUSES" --rate "$HIL_RATE" $(fw_rt) --lcm off \
    --calibration "$dir/none.calib" >"$dir/fw-missing.log" 2>&1
  rc=$?
  [ "$rc" = 3 ] && [ "$(wc -l <"$dir/fw-missing.log")" = 1 ] &&
    grep -q "calibration '$dir/none.calib': No such file" "$dir/fw-missing.log" ||
    { stop_rig; fail "no calibration: exit $rc, expected 3 and one line: $(head -n 2 "$dir/fw-missing.log" | tr '\n' ' ')"; return; }

  start_bg cal $(fw_cpu) endless-fw --image "$HIL_DATA/z12.img" --can "$HIL_BUSES" --rate "$HIL_RATE" \
    $(fw_rt) --lcm off --calibration "$dir/z12.calib" --calibrate 0,0,1.5
  wait_exit cal 60 || { stop_rig; fail "endless-fw --calibrate did not end within 60 s"; return; }
  [ "$cal_rc" = 0 ] && [ -f "$dir/z12.calib" ] ||
    { stop_rig; fail "endless-fw --calibrate exited $cal_rc: $(tail -n 2 "$dir/cal.log" | tr '\n' ' ')"; return; }
  grep -q 'calibrated 12 drives' "$dir/cal.log" || { stop_rig; fail "no 'calibrated' line in cal.log"; return; }
  ! grep -q ' -> ENABLING' "$dir/cal.log" || { stop_rig; fail "--calibrate enabled the drives"; return; }
  homes=$(awk '$1 == "cable" { printf "%s%s", sep, $16; sep = "," }' "$dir/z12.calib")
  echo "$offsets $homes" | awk '{ n = split($1, o, ","); m = split($2, h, ",")
      if (n != m) { print "cables: " m ", offsets: " n; exit 1 }
      for (i = 1; i <= n; i++) if (o[i] - h[i] > 1 || h[i] - o[i] > 1) { print "cable " i ": home_cnt " h[i] ", offset " o[i]; exit 1 } }' \
    >"$dir/homes-check.txt" ||
    { stop_rig; fail "home counts are not the offsets: $(cat "$dir/homes-check.txt")"; return; }

  start_fw "turn:0,0,1.5,$turn_s" --calibration "$dir/z12.calib"
  wait_exit fw $((turn_s + 40)) || { stop_rig; fail "endless-fw did not finish within $((turn_s + 40)) s"; return; }
  [ "$fw_rc" = 0 ] || { stop_rig; fail "the calibrated turn: endless-fw exited $fw_rc: $(tail -n 2 "$dir/fw.log" | tr '\n' ' ')"; return; }

  # drives swapped after the calibration: the serials of cables 1 and 2 exchanged
  s1=$(awk '$1 == "cable" && $2 == 1 { print $14 }' "$dir/z12.calib")
  s2=$(awk '$1 == "cable" && $2 == 2 { print $14 }' "$dir/z12.calib")
  sed -e "/^cable 1 /s/serial $s1/serial $s2/" -e "/^cable 2 /s/serial $s2/serial $s1/" "$dir/z12.calib" >"$dir/swapped.calib"
  start_bg swapped $(fw_cpu) endless-fw --image "$HIL_DATA/z12.img" --can "$HIL_BUSES" --rate "$HIL_RATE" \
    $(fw_rt) --lcm off --calibration "$dir/swapped.calib" --trajectory "turn:0,0,1.5,$turn_s"
  wait_exit swapped 60 || { stop_rig; fail "the swapped run did not end within 60 s"; return; }
  stop_rig
  [ "$swapped_rc" = 4 ] && grep -q "0x1018:04 = $s1, expected $s2" "$dir/swapped.log" ||
    { fail "swapped drives: exit $swapped_rc, expected 4 with the 0x1018:04 mismatch: $(grep -m 1 FAULT "$dir/swapped.log")"; return; }
  ! grep -q ' -> ENABLING' "$dir/swapped.log" || { fail "the swapped run enabled the drives"; return; }

  telemetry_csv || { fail "endless monitor could not read the LCM log: $(tail -n 1 "$dir/monitor.log")"; return; }
  check_telemetry_nominal "$dir/telemetry.csv" >"$dir/telemetry-check.txt" 2>&1 ||
    { fail "the calibrated turn's telemetry: $(tail -n 1 "$dir/telemetry-check.txt")"; return; }
  sim_clean || return
  pass "home counts = offsets (+-1) of 12 drives; calibrated turn: $(tail -n 1 "$dir/telemetry-check.txt"); swapped drives refused: $(grep -m 1 -o 'cable 1: node 1 is another drive[^(]*' "$dir/swapped.log")"
}
