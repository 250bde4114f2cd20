# smoke: the rig itself. Every bus passes a frame between two raw sockets, LCM multicast
# loops back on lo, endless winchsim boots 12 drives whose boot-up heartbeats the frame
# logger records on the three buses.
scenario() {
  for b in $(echo "$HIL_BUSES" | tr ',' ' '); do
    hil_can_smoke "$b" >>"$dir/can-smoke.txt" 2>&1 || { fail "CAN on $b: $(tail -n 1 "$dir/can-smoke.txt")"; return; }
  done
  hil_lcm_smoke >"$dir/lcm-smoke.txt" 2>&1 || { fail "LCM: $(tail -n 1 "$dir/lcm-smoke.txt")"; return; }
  start_rig --duration 5
  sleep 1
  stop_rig
  boots=$(grep -Ec ' 70[1-4]#00$' "$dir/frames.log")
  buses=$(grep -E ' 70[1-4]#00$' "$dir/frames.log" | awk '{print $2}' | sort -u | wc -l)
  if [ "$boots" != 12 ] || [ "$buses" != 3 ]; then
    fail "expected 12 boot-up heartbeats on 3 buses, found $boots on $buses (frames.log)"
    return
  fi
  pass "CAN on $HIL_BUSES, $(cat "$dir/lcm-smoke.txt"), 12 drives booted"
}
