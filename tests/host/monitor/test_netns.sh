#!/usr/bin/env bash
# Inside a private network namespace (tests/support/netns-run): telemetry published over
# UDP multicast on lo is recorded by the standard lcm-logger while endless monitor checks it
# live; endless monitor then reads the log, and lcm-logplayer replays it to a live monitor.
# All three see the same messages (CSV identical but for the receive-time columns).
set -uo pipefail
[ "${ENDLESS_IN_NETNS:-}" = 1 ] || { echo "test_netns: run me through tests/support/netns-run" >&2; exit 2; }
cli=${ENDLESS_CLI:?} pub=${TELEMETRY_PUB:?}
url="udpm://239.255.76.67:7667?ttl=0"
t=$(mktemp -d /tmp/endless-monnet-XXXXXX)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; rm -rf "$t"; }
trap cleanup EXIT
fails=0
ok() { echo "ok: $*"; }
bad() { echo "FAIL: $*" >&2; fails=$((fails + 1)); }
# the CSV without recv_utime and late (receive times differ between receivers)
content() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "recv_utime" || $i == "late") skip[i] = 1 }
           { out = ""; for (i = 1; i <= NF; i++) if (!skip[i]) out = out (out == "" ? "" : ",") $i; print out }' "$1"
}

lcm-logger -q -f --lcm-url="$url" "$t/rec.lcm" &
pids+=($!); logger=$!
# a window longer than the 1.5 s of publishing: a late last message under load still counts
"$cli" monitor --url "$url" --check rate=100,duration=2.5,min-fraction=0.55,wait=10 --csv "$t/live.csv" >"$t/live.out" &
pids+=($!); mon=$!
sleep 0.7 # both subscribed
# 150 messages at 100 Hz, 12 cables, an event after message 100
"$pub" --url "$url" --count 150 --rate 100 --event-after 100 || bad "publisher failed"
wait "$mon"; rc=$?
sleep 0.3 # the logger flushes every 100 ms
kill -INT "$logger"; wait "$logger" 2>/dev/null
cat "$t/live.out"
[ "$rc" = 0 ] && ok "live check passes" || bad "live check exit $rc"
grep -q "^check PASS: 150 telemetry messages" "$t/live.out" && ok "live: 150 messages" || bad "live: not 150 messages"
[ "$(wc -l <"$t/live.csv")" = 151 ] && ok "live CSV: 150 rows" || bad "live CSV: $(wc -l <"$t/live.csv") lines"

# the log, read directly
"$cli" monitor --log "$t/rec.lcm" --check rate=100,duration=2.5,min-fraction=0.55 --csv "$t/log.csv" >"$t/log.out"; rc=$?
cat "$t/log.out"
[ "$rc" = 0 ] && ok "log check passes" || bad "log check exit $rc"
# lcm-logger and the monitor both take LCM's receive time: the same rows, and recv_utime
# agrees too except, now and then, for the first message (seen 49 to 133 us apart)
if cmp -s <(content "$t/live.csv") <(content "$t/log.csv"); then ok "live and log CSV identical"; else bad "live and log CSV differ"; fi
n_recv=$(paste -d' ' <(cut -d, -f1 "$t/live.csv") <(cut -d, -f1 "$t/log.csv") | awk 'NR > 2 && $1 != $2' | wc -l)
[ "$n_recv" = 0 ] && ok "recv_utime equal from the second message on" || bad "recv_utime differs in $n_recv later rows"
if cmp -s "$t/live-events.csv" "$t/log-events.csv" || cmp -s <(cut -d, -f2- "$t/live-events.csv") <(cut -d, -f2- "$t/log-events.csv"); then
  ok "live and log events identical"
else
  bad "live and log events differ"
fi
[ "$(wc -l <"$t/log-events.csv")" = 2 ] && ok "one event" || bad "events: $(wc -l <"$t/log-events.csv") lines"

# replay with lcm-logplayer to a live monitor
"$cli" monitor --url "$url" --duration 4 --csv "$t/replay.csv" --quiet &
pids+=($!); mon=$!
sleep 0.7
lcm-logplayer --lcm-url="$url" "$t/rec.lcm" || bad "lcm-logplayer failed"
wait "$mon"; rc=$?
[ "$rc" = 0 ] && ok "replay monitor exit 0" || bad "replay monitor exit $rc"
if cmp -s <(content "$t/live.csv") <(content "$t/replay.csv"); then ok "live and replayed CSV identical"; else bad "live and replayed CSV differ ($(wc -l <"$t/replay.csv") lines)"; fi

# endless-fw's own telemetry, recorded in the HIL VM (tests/data/monitor/README.md): replayed
# with lcm-logplayer (at 4x: the log spans 9.5 s, the monitor listens 5 s), a live monitor
# sees what --log reads
fw=${ENDLESS_SOURCE_DIR:?}/tests/data/monitor/fw-turn.lcm
"$cli" monitor --log "$fw" --csv "$t/fw-log.csv" >"$t/fw-log.out"; rc=$?
[ "$rc" = 0 ] && grep -qx "47 telemetry messages, missing 0 in 0 gap(s), malformed 0, late 0, out of order 0, events 39" "$t/fw-log.out" &&
  ok "firmware log: 47 messages, 39 events" || bad "firmware log: exit $rc, $(cat "$t/fw-log.out")"
"$cli" monitor --url "$url" --duration 5 --csv "$t/fw-replay.csv" --quiet &
pids+=($!); mon=$!
sleep 0.7
lcm-logplayer --speed 4 --lcm-url="$url" "$fw" >/dev/null || bad "lcm-logplayer failed on the firmware log"
wait "$mon"; rc=$?
[ "$rc" = 0 ] && ok "firmware replay: exit 0" || bad "firmware replay: exit $rc"
if cmp -s <(content "$t/fw-log.csv") <(content "$t/fw-replay.csv"); then ok "firmware log and replay CSV identical"; else bad "firmware log and replay CSV differ"; fi
if cmp -s <(cut -d, -f2- "$t/fw-log-events.csv") <(cut -d, -f2- "$t/fw-replay-events.csv"); then ok "firmware events identical"; else bad "firmware events differ"; fi

# SIGTERM (as the HIL scenarios stop it) ends a live monitor cleanly: exit 0, the CSV in place
"$cli" monitor --url "$url" --csv "$t/term.csv" --quiet &
pids+=($!); mon=$!
sleep 0.5
"$pub" --url "$url" --count 300 --rate 100 &
pids+=($!); pub_pid=$!
sleep 1
kill -TERM "$mon"; wait "$mon"; rc=$?
kill "$pub_pid" 2>/dev/null; wait "$pub_pid" 2>/dev/null
[ "$rc" = 0 ] && ok "SIGTERM: exit 0" || bad "SIGTERM: exit $rc"
n=$(($(wc -l <"$t/term.csv" 2>/dev/null || echo 0) - 1))
[ "$n" -gt 50 ] && [ ! -e "$t/term.csv.partial" ] && ok "SIGTERM: CSV with $n rows" || bad "SIGTERM: CSV with $n rows"

echo "test_netns: $fails failure(s)"
[ "$fails" = 0 ]
