#!/usr/bin/env bash
# The lcm-gen Python types (no LCM Python module: Debian 12 has none) decode an LCM log of
# the known sequence to the same values as the C++ monitor; read_log.py (the example of
# docs/telemetry.md) runs on it.
set -euo pipefail
py=${ENDLESS_LCMTYPES_PYTHON_DIR:?}
command -v python3 >/dev/null || { echo "test_python: SKIP: no python3 on this machine" >&2; exit 77; }
t=$(mktemp -d /tmp/endless-monpy-XXXXXX)
trap 'rm -rf "$t"' EXIT
here=$(cd "$(dirname "$0")" && pwd)
"${TELEMETRY_PUB:?}" --log "$t/run.lcm" --count 50 --malformed-after 3 --event-after 9
"${ENDLESS_CLI:?}" monitor --log "$t/run.lcm" --csv "$t/run.csv" --quiet
export PYTHONPATH="$py:$here"
python3 "$here/check_python.py" "$t/run.lcm" "$t/run.csv"
out=$(python3 "$here/read_log.py" "$t/run.lcm")
echo "$out" | head -n 6
[ "$(grep -c '^cycle ' <<<"$out")" = 50 ] || { echo "read_log.py: expected 50 messages" >&2; exit 1; }
grep -q '^event 4: not a telemetry_t' <<<"$out" || { echo "read_log.py: the malformed message not reported" >&2; exit 1; }
grep -q '^cycle 0 state 4 t 0.000 s latency 1.0 ms forces \[N\] 30.00 ' <<<"$out" || { echo "read_log.py: message 0 wrong" >&2; exit 1; }
