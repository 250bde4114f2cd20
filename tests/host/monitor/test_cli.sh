#!/usr/bin/env bash
# endless monitor and endless plot on LCM logs of the known sequence (tests/host/monitor/
# sequence.hpp): the check and the CSV report exactly the deliberate gap and malformed
# message; a nominal log passes; bad input is one line and exit 2 with no file left.
set -uo pipefail
cli=${ENDLESS_CLI:?} pub=${TELEMETRY_PUB:?}
t=$(mktemp -d /tmp/endless-moncli-XXXXXX)
trap 'rm -rf "$t"' EXIT
fails=0
ok() { echo "ok: $*"; }
bad() { echo "FAIL: $*" >&2; fails=$((fails + 1)); }
expect_eq() { if [ "$1" = "$2" ]; then ok "$3"; else bad "$3: expected '$2', got '$1'"; fi; }
expect_in() { if grep -qF -- "$2" <<<"$1"; then ok "$3"; else bad "$3: '$2' not in: $1"; fi; }

# 100 messages at 100 Hz, decimation 10; 40..42 missing, a malformed one after 60, an event after 70
"$pub" --log "$t/gap.lcm" --count 100 --gap-at 40 --gap-len 3 --malformed-after 60 --event-after 70
out=$("$cli" monitor --log "$t/gap.lcm" --check rate=100,duration=1 --csv "$t/gap.csv"); rc=$?
expect_eq "$rc" 1 "gap log: check fails"
first=$(head -n 1 <<<"$out")
expect_in "$first" "check FAIL (missing, malformed): 97 telemetry messages in 0.990 s (96.97 Hz; expected 100 at 100 Hz: fraction 0.970, min 0.95), missing 3 in 1 gap(s) (allowed 0), malformed 1, late 0" "gap log: summary line"
expect_eq "$(sed -n 2p <<<"$out")" "  cycle 430: 3 message(s) missing (cycle 390 -> 430, decimation 10)" "gap log: the gap"
expect_in "$(sed -n 3p <<<"$out")" "  malformed telemetry after cycle 600: cannot decode" "gap log: the malformed message"
expect_eq "$(wc -l <<<"$out")" 3 "gap log: nothing else reported"
expect_eq "$(wc -l <"$t/gap.csv")" 98 "gap CSV: header + 97 rows"
col=$(head -n 1 "$t/gap.csv" | tr , '\n' | grep -n '^missing_before$' | cut -d: -f1)
ccol=$(head -n 1 "$t/gap.csv" | tr , '\n' | grep -n '^cycle$' | cut -d: -f1)
expect_eq "$(awk -F, -v c="$col" -v k="$ccol" 'NR > 1 && $c != 0 { print $k ":" $c }' "$t/gap.csv")" "430:3" "gap CSV: one row flags 3 missing, at cycle 430"
expect_eq "$(awk -F, -v k="$ccol" 'NR > 1 { print $k }' "$t/gap.csv" | tr '\n' ' ' | cut -c1-40)" "0 10 20 30 40 50 60 70 80 90 100 110 120" "gap CSV: cycles in order"
expect_eq "$(wc -l <"$t/gap-events.csv")" 2 "events CSV: header + 1 event"
expect_in "$(tail -n 1 "$t/gap-events.csv")" ',700,7,1,4,3,1,4,101.5,100,"force of cable 4 above f_max"' "events CSV: the event"
[ -z "$(ls -A "$t" | grep -e '\.partial' -e '\.tmp\.')" ] && ok "no staging left" || bad "staging left: $(ls "$t")"

# the same with the gap and the malformed message allowed for: only the malformed one fails
out=$("$cli" monitor --log "$t/gap.lcm" --check rate=100,duration=1,max-missing=3 --quiet); rc=$?
expect_eq "$rc" 1 "max-missing=3: still fails (malformed)"
expect_in "$out" "check FAIL (malformed):" "max-missing=3: only malformed"

# nominal: 300 messages, a 2 s window
"$pub" --log "$t/ok.lcm" --count 300
out=$("$cli" monitor --log "$t/ok.lcm" --check rate=100,duration=2); rc=$?
expect_eq "$rc" 0 "nominal log: check passes"
expect_in "$out" "check PASS: 201 telemetry messages in 2.000 s (100.00 Hz" "nominal log: 201 messages in the window"
out=$("$cli" monitor --log "$t/ok.lcm" --check rate=100,duration=4); rc=$?
expect_eq "$rc" 1 "log shorter than the window: too few"
expect_in "$out" "check FAIL (too few messages): 300 telemetry messages" "too few: reported"
out=$("$cli" monitor --log "$t/ok.lcm"); rc=$?
expect_eq "$rc" 0 "no check: exit 0"
expect_eq "$out" "300 telemetry messages, missing 0 in 0 gap(s), malformed 0, late 0, out of order 0, events 0" "no check: summary"

# channel prefix
"$pub" --log "$t/hil.lcm" --count 50 --channel HIL
out=$("$cli" monitor --log "$t/hil.lcm" --channel HIL --check rate=100,duration=0.49); rc=$?
expect_eq "$rc" 0 "HIL prefix: passes"
out=$("$cli" monitor --log "$t/hil.lcm" --check rate=100,duration=0.49); rc=$?
expect_eq "$rc" 1 "default prefix on a HIL log: fails"
expect_in "$out" "check FAIL (no telemetry on ENDLESS_TELEMETRY)" "default prefix: no telemetry"

# plots of a log and of a CSV
"$cli" monitor --log "$t/ok.lcm" --csv "$t/ok.csv" --quiet
out=$("$cli" plot "$t/ok.lcm" -o "$t/plots-log" --title run); rc=$?
expect_eq "$rc" 0 "plot of a log"
expect_in "$out" "300 telemetry messages plotted" "plot of a log: summary"
out=$("$cli" plot "$t/ok.csv" -o "$t/plots-csv" --title run --quiet); rc=$?
expect_eq "$rc" 0 "plot of a CSV"
for f in forces tracking latency; do
  for e in svg png; do
    [ -s "$t/plots-log/$f.$e" ] && [ -s "$t/plots-csv/$f.$e" ] && ok "$f.$e" || bad "$f.$e missing"
  done
done
# the log and its CSV give the same plots
cmp -s "$t/plots-log/forces.svg" "$t/plots-csv/forces.svg" && ok "log and CSV plots identical" || bad "log and CSV plots differ"

# bad input: exit 2, one line naming what was wrong, no file written
bad_input() { # expected-substring, args...
  local want=$1; shift
  local err rc
  err=$("$cli" "$@" 2>&1 >/dev/null); rc=$?
  expect_eq "$rc" 2 "exit 2: $*"
  expect_eq "$(wc -l <<<"$err")" 1 "one line: $*"
  expect_in "$err" "$want" "message: $*"
}
head -c 5000 "$t/ok.lcm" >"$t/trunc.lcm"
# ok.lcm holds 300 telemetry events of one size: the cut falls inside the one starting at
at=$((5000 / ($(stat -c %s "$t/ok.lcm") / 300) * ($(stat -c %s "$t/ok.lcm") / 300)))
: >"$t/empty.lcm"
bad_input "endless monitor: --check: rate: expected a number, found 'abc'" monitor --log "$t/ok.lcm" --check rate=abc,duration=1
bad_input "endless monitor: --check: unknown key 'dur'" monitor --log "$t/ok.lcm" --check rate=1,dur=1
bad_input "endless monitor: $t/none.lcm: cannot open" monitor --log "$t/none.lcm" --csv "$t/none.csv"
bad_input "endless monitor: $t/trunc.lcm: event at byte $at: truncated" monitor --log "$t/trunc.lcm" --csv "$t/trunc.csv"
bad_input "endless monitor: $t/ok.csv: not an LCM log" monitor --log "$t/ok.csv"
bad_input "endless monitor: --log and --url exclude each other" monitor --log "$t/ok.lcm" --url memq://
bad_input "endless monitor: --duration is for live runs" monitor --log "$t/ok.lcm" --duration 3
bad_input "endless monitor: --url 'nope://x': unknown LCM provider" monitor --url nope://x
bad_input "endless monitor: --channel: 'a b'" monitor --channel "a b" --log "$t/ok.lcm"
bad_input "endless monitor: --duration: expected a time > 0 s" monitor --duration 0 --url memq://
bad_input "endless monitor: unknown option --rate" monitor --rate 3
bad_input "endless monitor: unexpected argument 'run.lcm' (options only, see --help)" monitor run.lcm
bad_input "endless plot: $t/gap-events.csv: line 1: column decimation missing" plot "$t/gap-events.csv" -o "$t/p2"
bad_input "endless plot: $t/trunc.lcm: event at byte $at" plot "$t/trunc.lcm" -o "$t/p3"
for f in none.csv none.csv.partial trunc.csv trunc.csv.partial trunc-events.csv.partial p2 p3; do
  [ ! -e "$t/$f" ] && ok "nothing left: $f" || bad "left behind: $f"
done

# issue 18 (docs/output.md): a device or FIFO is written through, never replaced; `-` is
# stdout; an output that is the input is refused; a failure leaves no staging behind
if mknod "$t/null" c 1 3 2>/dev/null; then
  "$cli" monitor --log "$t/ok.lcm" --csv "$t/null" --quiet; rc=$?
  expect_eq "$rc" 0 "--csv DEVICE: exit 0"
  [ -c "$t/null" ] && ok "--csv DEVICE: still a device" || bad "--csv DEVICE: replaced by a regular file"
  [ ! -e "$t/null-events.csv" ] && ok "--csv DEVICE: no events file beside it" || bad "--csv DEVICE: events file"
else
  echo "skip: mknod (not root)"
fi
mkfifo "$t/fifo"
timeout 60 cat "$t/fifo" >"$t/from-fifo.csv" &
reader=$!
"$cli" monitor --log "$t/ok.lcm" --csv "$t/fifo" --quiet; rc=$?
wait "$reader"
expect_eq "$rc" 0 "--csv FIFO: exit 0"
[ -p "$t/fifo" ] && ok "--csv FIFO: still a FIFO" || bad "--csv FIFO: replaced"
expect_eq "$(wc -l <"$t/from-fifo.csv")" 301 "--csv FIFO: the reader got header + 300 rows"
out=$("$cli" monitor --log "$t/ok.lcm" --csv - 2>"$t/stderr"); rc=$?
expect_eq "$rc" 0 "--csv -: exit 0"
expect_eq "$(wc -l <<<"$out")" 301 "--csv -: the CSV on stdout"
expect_in "$(cat "$t/stderr")" "300 telemetry messages" "--csv -: the summary on stderr"
[ ! -e "$t/-" ] && ok "--csv -: no file named -" || bad "--csv -: a file named -"
cp "$t/ok.lcm" "$t/keep.lcm"
bad_input "endless monitor: --csv $t/keep.lcm: the same file as --log $t/keep.lcm" monitor --log "$t/keep.lcm" --csv "$t/keep.lcm"
ln "$t/keep.lcm" "$t/hard.lcm"
bad_input "the same file as --log" monitor --log "$t/keep.lcm" --csv "$t/hard.lcm"
cmp -s "$t/ok.lcm" "$t/keep.lcm" && ok "the log is intact" || bad "the log was overwritten"
bad_input "endless plot: $t/empty.lcm: empty file" plot "$t/empty.lcm" -o "$t/p4"
mkdir "$t/adir"
bad_input "endless plot: $t/adir: is a directory" plot "$t/adir" -o "$t/p5"
bad_input "endless monitor: $t/adir: is a directory" monitor --log "$t/adir"
[ -z "$(ls -A "$t" | grep -e '\.partial' -e '\.tmp\.')" ] && ok "no staging left at the end" || bad "staging left: $(ls "$t")"

echo "test_cli: $fails failure(s)"
[ "$fails" = 0 ]
