# heartbeat-loss: node 2 on can1 stops its heartbeat 3 s into the cycles (it otherwise runs
# on). Asserts: FAULT (exit 4) with event 107 "heartbeat timeout" naming bus 1 node 2,
# detected within the image's timeout (100 ms) plus a margin for the emulator (the time from
# the drive's last heartbeat to the first quick stop on the wire, and the event's own
# measurement), quick stop to every drive, a valid frame log.
scenario() {
  start_rig --fault heartbeat-stop:node=2,bus=can1,at=3
  start_fw turn:0,0,1.5,60
  wait_exit fw 40 || { stop_rig; fail "endless-fw did not stop within 40 s"; return; }
  stop_rig
  fault_common 107 1 2 || return
  measured=$(event_field "$ev" 10)
  limit=$(event_field "$ev" 11)
  t_hb=$(last_frame_time ' can1 702#')
  t_qs=$(first_frame_time ' 2..#02')
  react_ms=$(awk -v a="$t_hb" -v b="$t_qs" 'BEGIN { printf "%.0f", (b - a) * 1000 }')
  bound_ms=$(awk -v l="$limit" -v r="$HIL_RATE" 'BEGIN { printf "%.0f", l + 3 * 1000 / r + 150 }')
  awk -v m="$measured" -v l="$limit" 'BEGIN { exit !(m >= l && m <= l + 250) }' ||
    { fail "heartbeat timeout reported after $measured ms (limit $limit ms)"; return; }
  [ "$react_ms" -le "$bound_ms" ] ||
    { fail "first quick stop $react_ms ms after the last heartbeat of node 2 (bound $bound_ms ms)"; return; }
  measured=$(awk -v m="$measured" 'BEGIN { printf "%.1f", m }')
  pass "event 107 on bus 1 node 2 after $measured ms (timeout $limit ms), quick stop on the bus $react_ms ms after the last heartbeat, every drive quick-stopped"
}
