# nominal: Z12 (12 drives on 3 buses) turns once about z at (0, 0, 1.5) m. Asserts: the
# firmware exits 0; every drive reached operation enabled (0x06 -> 0x07 -> 0x0F in the frame
# log, drive_state 5 in telemetry); the turn completed (event 5 "trajectory done", commanded
# yaw spans 2 pi); every force while RUNNING within [f_min, f_max]; the final tracking error
# within the image's tolerance; the frame log is valid CiA 402 traffic (SYNC once per cycle
# per bus, 4 RPDOs before each SYNC). Exact counts, no fractions: every message the firmware
# published was received (telemetry.csv rows = its summary's telemetry=, none dropped, one
# per `decimation` cycles), the turn took exactly turn * rate / decimation RUNNING messages,
# every bus carried the same number of SYNCs. counts.txt (those counts) and content.txt (what
# the firmware commanded in each message) are what tests/system/hil/run --same-as compares between runs;
# latency.txt is the wake-up latency distribution of the loop (virtual time in the VM).
turn_s=${HIL_TURN_S:-40}
decimation=10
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
  # no gap in the cycle counter, nothing malformed, late or out of order
  rate_hz=$(awk -v r="$HIL_RATE" -v d="$decimation" 'BEGIN { printf "%g", r / d }')
  endless monitor --log "$dir/telemetry.lcm" --check "rate=$rate_hz,duration=$turn_s,min-fraction=1,late-ms=$HIL_LATE_MS" --quiet \
    >"$dir/rate-check.txt" 2>&1 || { fail "telemetry: $(tail -n 1 "$dir/rate-check.txt")"; return; }
  canlog_check --strict --require-enabled --nodes-per-bus 4 --buses 3 --min-cycles $((HIL_RATE * turn_s)) --verbose ||
    { fail "frame log: $(head -n 1 "$dir/canlog-check.txt")"; return; }
  sim_clean || return
  # the exact counts
  summary=$(grep 'endless-fw: summary:' "$dir/fw.log" | tail -n 1)
  field() { echo "$summary" | tr ' ' '\n' | sed -n "s/^$1=//p"; }
  cycles=$(field cycles) published=$(field telemetry) dropped=$(field telemetry_dropped)
  [ -n "$cycles" ] && [ -n "$published" ] || { fail "no summary line in fw.log"; return; }
  received=$(($(wc -l <"$dir/telemetry.csv") - 1))
  running=$(awk -F, -v c="$(csv_col "$dir/telemetry.csv" state)" 'NR > 1 && $c == 4 { n++ } END { print n + 0 }' "$dir/telemetry.csv")
  [ "$dropped" = 0 ] || { fail "the firmware dropped $dropped telemetry messages"; return; }
  [ "$received" = "$published" ] || { fail "$received telemetry messages received, the firmware published $published"; return; }
  [ "$published" = $((cycles / decimation)) ] ||
    { fail "$published telemetry messages in $cycles cycles, expected $((cycles / decimation)) (one per $decimation)"; return; }
  [ "$running" = $((turn_s * HIL_RATE / decimation)) ] ||
    { fail "$running RUNNING messages, expected $((turn_s * HIL_RATE / decimation)) ($turn_s s at $HIL_RATE Hz / $decimation)"; return; }
  syncs=$(sed -n 's/.* SYNC \(can[^,]*\), RPDO.*/\1/p' "$dir/canlog-check.txt" | tr ' ' '\n')
  [ "$(echo "$syncs" | sed 's/.*=//' | sort -u | wc -l)" = 1 ] || { fail "SYNC counts differ between the buses: $(echo $syncs)"; return; }
  {
    echo "cycles $cycles"
    echo "telemetry $received"
    echo "running $running"
    echo "$syncs" | sed 's/^\(.*\)=/sync \1 /'
  } >"$dir/counts.txt"
  # what each message says the firmware commanded: its cycle, state, trajectory time, pose,
  # force distribution, cable lengths, speeds, targets, torque offsets and the drives' states.
  # Left out: times (utime, recv_utime, late, wake-up latency, compute time) and what the
  # simulated drives measured (their lag follows the guest's own timing, which depends on what
  # ran in the guest before: the same within a run of the same scenarios, not across lists)
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i ~ /^(cycle|decimation|state|n_cables|n_buses|t_traj_s|f_min_n|f_max_n)$|^(position_cmd|rpy_cmd|length_cmd|cable_speed|force_n|target_pos_cnt|torque_offset|drive_state)_/) keep[i] = 1 }
           { out = ""; for (i = 1; i <= NF; i++) if (keep[i]) out = out (out == "" ? "" : ",") $i; print out }' \
    "$dir/telemetry.csv" >"$dir/content.txt"
  # the loop's wake-up latency: every telemetry message's wake_latency_us (one cycle in 10),
  # the summary's mean and maximum over every cycle
  awk -F, -v c="$(csv_col "$dir/telemetry.csv" wake_latency_us)" 'NR > 1 { print $c }' "$dir/telemetry.csv" | sort -n |
    awk -v s="$summary" '{ v[NR] = $1 }
      END { split(s, f, " "); for (i in f) { split(f[i], kv, "="); x[kv[1]] = kv[2] }
            printf "wake-up latency [us] over %d sampled cycles: min %d, median %d, p90 %d, p99 %d, p99.9 %d, max %d; all %s cycles: mean %s, max %s\n",
              NR, v[1], v[int(NR * 0.5) + 1], v[int(NR * 0.9) + 1], v[int(NR * 0.99) + 1], v[int(NR * 0.999) + 1], v[NR],
              x["cycles"], x["latency_mean_us"], x["latency_max_us"] }' >"$dir/latency.txt"
  pass "$(tail -n 1 "$dir/telemetry-check.txt"); exact: $(tr '\n' ' ' <"$dir/counts.txt")(published $published, dropped 0); $(tail -n 1 "$dir/rate-check.txt")"
}
