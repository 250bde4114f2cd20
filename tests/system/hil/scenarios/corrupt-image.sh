# corrupt-image: one byte of the Z12 image flipped. Asserts: endless-fw refuses to start
# (exit 3) with one line naming the image and the CRC, and sends nothing on the buses;
# endless winchsim refuses the same image (exit 2, the same reason).
scenario() {
  start_canlog
  endless-fw --image "$HIL_DATA/corrupt.img" --can "$HIL_BUSES" --rate "$HIL_RATE" --rt 0 --allow-non-rt >"$dir/fw.log" 2>&1
  fw_rc=$?
  endless winchsim --image "$HIL_DATA/corrupt.img" --duration 1 >"$dir/winchsim.log" 2>&1
  sim_rc=$?
  sleep 0.3
  stop_bg canlog
  [ "$fw_rc" = 3 ] || { fail "endless-fw exited $fw_rc, expected 3: $(tail -n 1 "$dir/fw.log")"; return; }
  grep -qi 'crc' "$dir/fw.log" || { fail "endless-fw did not name the CRC: $(tail -n 1 "$dir/fw.log")"; return; }
  [ "$sim_rc" = 2 ] && grep -qi 'crc' "$dir/winchsim.log" ||
    { fail "endless winchsim exited $sim_rc: $(tail -n 1 "$dir/winchsim.log")"; return; }
  frames=$(wc -l <"$dir/frames.log")
  [ "$frames" = 0 ] || { fail "$frames frames on the buses from a refused start"; return; }
  pass "$(grep -i crc "$dir/fw.log" | head -n 1)"
}
