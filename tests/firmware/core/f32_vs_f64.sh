#!/usr/bin/env bash
# fw.f32-vs-f64: the control step built in single precision (endless::fw_core_f32) against the
# double build, cycle by cycle, on the harness's Z12 (f in [1, 100] N, 500 Hz, encoder
# 130 380 counts/m): the same states in the same cycles, target counts within MAX_CNT and
# forces within MAX_DF_N. Why these bounds: a float length of 2-3 m carries a relative error
# of a few 1e-7 through IK (about 1 um = 0.13 counts) and the counts round it: 2 counts is
# 15 um. The forces of the improved closed form come from a 6x6 Cholesky solve in float:
# relative errors of 1e-6..1e-5 of the 100 N band (measured: 2e-4 N); 0.01 N is 1e-4 of it.
#   f32_vs_f64.sh FRAMELOG_F64 FRAMELOG_F32
set -euo pipefail
f64=$1
f32=$2
MAX_CNT=2
MAX_DF_N=0.01
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for sc in nominal emcy-reset; do
  "$f64" --telemetry "$sc" >"$tmp/a" 2>/dev/null
  "$f32" --telemetry "$sc" >"$tmp/b" 2>/dev/null
  na=$(wc -l <"$tmp/a")
  nb=$(wc -l <"$tmp/b")
  if [ "$na" != "$nb" ]; then
    echo "fw.f32-vs-f64: $sc: $na cycles in f64, $nb in f32"
    exit 1
  fi
  paste -d'|' "$tmp/a" "$tmp/b" | awk -F'|' -v sc="$sc" -v maxc="$MAX_CNT" -v maxf="$MAX_DF_N" '
    { n = split($1, a, " "); split($2, b, " ")
      if (a[2] != b[2] || a[3] != b[3]) { printf "fw.f32-vs-f64: %s: line %d: cycle/state %s %s vs %s %s\n", sc, NR, a[2], a[3], b[2], b[3]; bad = 1; exit }
      m = (n - 3) / 2
      for (i = 4; i < 4 + m; i++) { d = a[i] - b[i]; if (d < 0) d = -d; if (d > dc) dc = d }
      for (i = 4 + m; i <= n; i++) { d = a[i] - b[i]; if (d < 0) d = -d; if (d > df) df = d; if (a[i] > fmax) fmax = a[i] }
    }
    END {
      if (bad) exit 1
      printf "fw.f32-vs-f64: %s: %d cycles, max |d counts| %d (bound %d), max |d force| %.3g N (bound %g N, forces up to %.3g N)\n", sc, NR, dc, maxc, df, maxf, fmax
      if (dc > maxc || df > maxf) exit 1
    }'
done
