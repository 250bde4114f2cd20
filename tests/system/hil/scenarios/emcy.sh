# emcy: node 3 on can2 sends EMCY 0x2310 and goes to FAULT 3 s into the cycles. Asserts:
# FAULT (exit 4) with event 106 "emergency message" naming bus 2 node 3 and the error code,
# quick stop to every drive, a valid frame log.
scenario() {
  start_rig --fault emcy:node=3,bus=can2,at=3,code=0x2310
  start_fw turn:0,0,1.5,60
  wait_exit fw 40 || { stop_rig; fail "endless-fw did not stop within 40 s"; return; }
  stop_rig
  grep -q ' can2 083#1023' "$dir/frames.log" || { fail "no EMCY 0x2310 from node 3 on can2 in the frame log"; return; }
  fault_common 106 2 3 || return
  code=$(event_field "$ev" 10)
  awk -v c="$code" 'BEGIN { exit !(c == 8976) }' || { fail "event 106 carries code $code, expected 8976 (0x2310)"; return; }
  pass "EMCY 0x2310 of bus 2 node 3 -> event 106, FAULT, quick stop to all 12 drives"
}
