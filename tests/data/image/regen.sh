#!/usr/bin/env bash
# Regenerate the small golden robot image of tests/common/test_image.c (and the fuzz seed) from
# robots/z12.json, and the images of golden/cases.txt; run only after a change of the format
# or of the robot files (the writer must reproduce them as they are):
#   tests/data/image/regen.sh BUILD_DIR        (BUILD_DIR holds host/endless)
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../../.." && pwd)
build=${1:?usage: regen.sh BUILD_DIR}
"$build/host/endless" pack "$root/robots/z12.json" --grid 0.5 --orientation yaw:36 --quiet \
  -o "$here/z12-small.img" --c-array "$here/z12-small.c" --c-symbol endless_test_image
mkdir -p "$root/tests/system/fuzz/corpus/image"
cp "$here/z12-small.img" "$root/tests/system/fuzz/corpus/image/z12-small.img"
# a seed with section 9 (safety): brakes by controlword and 0x60FE:1, a force monitor per cable
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
awk '/"max_accel_mps2":/ { n++; print $0 ","
       printf "        \"brake\": {\"mode\": \"%s\", \"engage_ms\": %d, \"release_ms\": 40},\n", (n % 2 ? "controlword" : "output"), 10 * n
       printf "        \"force_monitor\": {\"slack_margin_n\": 0.25, \"overload_margin_n\": %g, \"filter_ms\": 10}\n", n / 2; next }
     { print }' "$root/robots/z12.json" >"$tmp/z12-safety.json"
"$build/host/endless" pack "$tmp/z12-safety.json" --grid 0.5 --orientation yaw:36 --quiet \
  -o "$root/tests/system/fuzz/corpus/image/z12-safety.img"
grep -v '^#' "$here/golden/cases.txt" | while read -r img robot grid orient; do
  "$build/host/endless" pack "$root/$robot" --grid "$grid" --orientation "$orient" --method icf --quiet \
    -o "$here/golden/$img"
done
