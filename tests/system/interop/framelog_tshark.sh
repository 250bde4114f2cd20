#!/usr/bin/env bash
# interop.tshark-framelog: the frames of endless-fw-framelog's five scenarios (the firmware's
# control step against the harness's drives, deterministic, stamped cycle x 2 ms) decoded by
# tshark's CANopen dissector; tshark_check.py asserts zero malformed frames and the order
# (docs/hil.md, "Independent peers").
#   framelog_tshark.sh ENDLESS_FW_FRAMELOG OUT_DIR
set -euo pipefail
prog=$1 out=$2
here=$(cd "$(dirname "$0")" && pwd)
command -v tshark >/dev/null || { echo "interop: tshark missing (scripts/install-deps interop)"; exit 1; }
mkdir -p "$out"
rc=0
for s in nominal stop emcy-reset heartbeat quit-enabling; do
  "$prog" "$s" >"$out/$s.framelog" 2>/dev/null
  # the harness's loop is 500 Hz; every scenario but quit-enabling (quit while enabling) has a PDO phase
  min=20; [ "$s" = nominal ] && min=5000; [ "$s" = quit-enabling ] && min=0
  if ! /usr/bin/python3 "$here/tshark_check.py" "$out/$s.framelog" --out "$out/$s" --period-ms 2 \
        --exact-period --min-cycles "$min" --require-sdo 6060:00 --require-sdo 1017:00 \
        >"$out/$s.txt" 2>&1; then
    echo "interop: $s:"; cat "$out/$s.txt"; rc=1
  else
    echo "interop: $s: $(tail -1 "$out/$s.txt")"
  fi
done
exit $rc
