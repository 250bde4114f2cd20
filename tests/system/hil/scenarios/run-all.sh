# Runs HIL scenarios one after the other and prints one line per scenario:
#   hil: PASS|FAIL NAME (SECONDS s): detail
#
#   sh run-all.sh NAME...        (in the VM: /hil; natively: the staged payload directory)
#
# Expects HIL_DATA, HIL_OUT, HIL_RATE, HIL_BUSES, HIL_MAX_CNT, HIL_MAX_STEP_CNT in the
# environment and every program on PATH (tests/system/hil/run sets them). Each scenario gets
# HIL_SCENARIO_TIMEOUT seconds (default 90); its results go to $HIL_OUT/NAME/ (result,
# logs, frames.log, telemetry.lcm, ...). Exit: the number of failed scenarios (at most 100).
here=$(cd "$(dirname "$0")" && pwd)
failed=0
for name in "$@"; do
  dir="$HIL_OUT/$name"
  rm -rf "$dir"
  mkdir -p "$dir"
  start=$(date +%s)
  if [ ! -f "$here/$name.sh" ]; then
    echo "FAIL no scenario file $name.sh" >"$dir/result"
  else
    timeout "${HIL_SCENARIO_TIMEOUT:-90}" sh -c '
      dir=$1; . "$2/lib.sh"; . "$2/$3.sh"; trap cleanup EXIT; scenario' \
      sh "$dir" "$here" "$name" >"$dir/scenario.log" 2>&1
    rc=$?
    if [ -f "$dir/.pids" ]; then
      for p in $(cat "$dir/.pids"); do kill -KILL "$p" 2>/dev/null; done
    fi
    if [ ! -s "$dir/result" ]; then
      if [ "$rc" = 124 ] || [ "$rc" = 143 ]; then
        echo "FAIL timed out after ${HIL_SCENARIO_TIMEOUT:-90} s" >"$dir/result"
      else
        echo "FAIL the scenario ended (status $rc) without a result" >"$dir/result"
      fi
    fi
  fi
  secs=$(($(date +%s) - start))
  read -r verdict detail <"$dir/result"
  [ "$verdict" = PASS ] || failed=$((failed + 1))
  echo "hil: $verdict $name (${secs} s): $detail"
done
[ "$failed" -le 100 ] || failed=100
exit "$failed"
