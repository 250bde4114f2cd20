# workspace-refused: a trajectory from the centre out to x = 1.9 m leaves the workspace map.
# Asserts: endless-fw refuses it (exit 3, one line naming the sample) before any motion
# frame: no enable operation, no target change on the buses.
scenario() {
  start_rig
  start_fw "$HIL_DATA/leave-workspace.csv"
  wait_exit fw 20 || { stop_rig; fail "endless-fw did not exit within 20 s"; return; }
  sleep 0.3
  stop_rig
  [ "$fw_rc" = 3 ] || { fail "endless-fw exited $fw_rc, expected 3 (configuration refused): $(tail -n 1 "$dir/fw.log")"; return; }
  line=$(grep -iE 'refused|outside|workspace' "$dir/fw.log" | head -n 1)
  [ -n "$line" ] || { fail "no line saying why (fw.log: $(tail -n 1 "$dir/fw.log"))"; return; }
  canlog_check --no-motion || { fail "frame log: $(head -n 1 "$dir/canlog-check.txt")"; return; }
  pass "refused before motion: $line"
}
