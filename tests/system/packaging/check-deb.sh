#!/usr/bin/env bash
# Build the Debian packages of a build tree (cpack -G DEB into a temporary directory) and
# check them: the endless-fw package holds the binary, the unit and the default config
# (a conffile), for the tree's architecture; systemd-analyze verify accepts the unit inside
# the unpacked package (--root, so that ExecStart's binary is the packaged one); the dev
# package holds the headers and the CMake package; endless-tools the CLI (native trees).
#   check-deb.sh BUILD_DIR ARCH
set -euo pipefail
build=$1
arch=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
bad() { echo "FAIL: $*"; fail=1; }

(cd "$tmp" && cpack -G DEB --config "$build/CPackConfig.cmake" -B "$tmp/out" >"$tmp/cpack.log" 2>&1) \
  || { cat "$tmp/cpack.log"; echo "FAIL: cpack"; exit 1; }
fw=$(ls "$tmp"/out/endless-fw_*_"$arch".deb 2>/dev/null | head -n 1 || true)
dev=$(ls "$tmp"/out/endless-dev_*_"$arch".deb 2>/dev/null | head -n 1 || true)
[ -n "$fw" ] || { ls -l "$tmp/out"; echo "FAIL: no endless-fw_*_$arch.deb"; exit 1; }
[ -n "$dev" ] || bad "no endless-dev_*_$arch.deb"

echo "--- dpkg -c $(basename "$fw")"
dpkg -c "$fw" | tee "$tmp/fw.list"
for f in ./usr/bin/endless-fw ./lib/systemd/system/endless-fw.service ./etc/endless/endless.conf; do
  grep -q " $f\$" "$tmp/fw.list" || bad "$(basename "$fw") lacks $f"
done
grep -q ' ./usr/bin/endless$' "$tmp/fw.list" && bad "$(basename "$fw") holds the host CLI"
grep -q ' ./usr/include/' "$tmp/fw.list" && bad "$(basename "$fw") holds headers"
[ "$(dpkg-deb --field "$fw" Architecture)" = "$arch" ] || bad "Architecture is not $arch"
[ "$(dpkg-deb --field "$fw" Package)" = endless-fw ] || bad "Package is not endless-fw"
dpkg-deb --field "$fw" Depends | grep -q 'libc6' || bad "Depends lacks libc6: $(dpkg-deb --field "$fw" Depends)"
mkdir -p "$tmp/ctl"
dpkg-deb -e "$fw" "$tmp/ctl"
grep -qx '/etc/endless/endless.conf' "$tmp/ctl/conffiles" 2>/dev/null || bad "endless.conf is not a conffile"

# the binary is the target's
mkdir -p "$tmp/root"
dpkg-deb -x "$fw" "$tmp/root"
case "$arch" in
  arm64) want='ARM aarch64' ;;
  amd64) want='x86-64' ;;
  *) want='' ;;
esac
if [ -n "$want" ]; then
  file "$tmp/root/usr/bin/endless-fw" | grep -q "$want" || bad "endless-fw is not $want: $(file -b "$tmp/root/usr/bin/endless-fw")"
fi

# the unit: every key known, ExecStart's binary present and executable, the conf it reads
# present (systemd-analyze checks all three against the root)
echo "--- systemd-analyze verify"
# the standard targets the unit orders itself against (sysinit.target, network-online.target,
# multi-user.target), from this machine's systemd, next to the packaged unit
cp -rn /lib/systemd/system/. "$tmp/root/lib/systemd/system/"
# systemd-analyze verify exits 0 on unknown keys and bad values and only prints them: any
# output is a refusal
if systemd-analyze verify --root="$tmp/root" /lib/systemd/system/endless-fw.service >"$tmp/verify.log" 2>&1 \
  && [ ! -s "$tmp/verify.log" ]; then
  echo "systemd-analyze verify: ok (no warning)"
else
  cat "$tmp/verify.log"
  bad "systemd-analyze verify refused or warned about the unit"
fi
# and it must object to a broken unit: the check can fail
sed 's|^ExecStart=/usr/bin/endless-fw|ExecStart=/usr/bin/endless-fw-missing|; s|^LimitRTPRIO=|LimitRTPRO=|' \
  "$tmp/root/lib/systemd/system/endless-fw.service" >"$tmp/root/lib/systemd/system/endless-broken.service"
if systemd-analyze verify --root="$tmp/root" /lib/systemd/system/endless-broken.service >"$tmp/verify2.log" 2>&1 \
  && [ ! -s "$tmp/verify2.log" ]; then
  bad "systemd-analyze verify accepted a broken unit (the check cannot fail)"
else
  echo "systemd-analyze verify of a broken copy: $(wc -l <"$tmp/verify2.log") complaint(s), as it must"
fi
# the conf names every variable ExecStart uses
for v in $(grep -o '\${\?ENDLESS_[A-Z_]*' "$tmp/root/lib/systemd/system/endless-fw.service" | tr -d '${' | sort -u); do
  grep -q "^$v=" "$tmp/root/etc/endless/endless.conf" || bad "endless.conf does not set $v (used by ExecStart)"
done

# the default conf's values pass the packaged endless-fw's own checks (arguments, image,
# trajectory pre-check) up to the CAN sockets; native trees only (the binary must run here).
# In a network namespace of its own: nothing it opens can reach a network.
if [ "$arch" = "$(dpkg --print-architecture)" ] && [ -x "$build/host/endless" ] && unshare -n true 2>/dev/null; then
  echo "--- the default endless.conf with the packaged endless-fw"
  "$build/host/endless" pack "$(dirname "$0")/../../../robots/z12.json" --grid 0.1 --orientation yaw:36 --quiet -o "$tmp/robot.img"
  # run_conf [OPTION...]: the conf's values as ExecStart passes them, for the image and the
  # three buses of this one, plus OPTION...; sets conf_err and conf_rc
  run_conf() {
    conf_err=$(
      set -a
      # shellcheck disable=SC1091
      . "$tmp/root/etc/endless/endless.conf"
      set +a
      # shellcheck disable=SC2086
      timeout 60 unshare -n "$tmp/root/usr/bin/endless-fw" --image "$tmp/robot.img" --can can0,can1,can2 \
        --trajectory "$ENDLESS_TRAJECTORY" --lcm "$ENDLESS_LCM" --channel "$ENDLESS_CHANNEL" \
        --decimation "$ENDLESS_DECIMATION" --rt "$ENDLESS_RT_PRIO" $ENDLESS_OPTIONS "$@" 2>&1 >/dev/null
    ) && conf_rc=0 || conf_rc=$?
  }
  run_conf
  echo "endless-fw: exit $conf_rc: $conf_err"
  # no calibration beside the image yet: refused (exit 3) before any socket
  if [ "$conf_rc" -ne 3 ] || ! grep -q -- "calibration '$tmp/robot.calib'" <<<"$conf_err"; then
    bad "the default conf without a calibration was not refused (want exit 3 naming $tmp/robot.calib)"
  fi
  run_conf --pre-homed
  echo "endless-fw --pre-homed: exit $conf_rc: $conf_err"
  # (the new network namespace has no CAN interface, whatever the machine has)
  if [ "$conf_rc" -ne 5 ] || ! grep -q -- '--can can0' <<<"$conf_err"; then
    bad "the default conf's options did not get endless-fw to its CAN sockets (want exit 5 at --can can0)"
  fi
fi

if [ -n "$dev" ]; then
  dpkg -c "$dev" >"$tmp/dev.list"
  for f in ./usr/include/endless/forces.h ./usr/lib/cmake/endless/endlessConfig.cmake ./usr/lib/libendless_core_f64.a; do
    grep -q " $f\$" "$tmp/dev.list" || bad "$(basename "$dev") lacks $f"
  done
fi
tools=$(ls "$tmp"/out/endless-tools_*.deb 2>/dev/null | head -n 1 || true)
if [ -n "$tools" ]; then
  dpkg -c "$tools" | grep -q ' ./usr/bin/endless$' || bad "$(basename "$tools") lacks ./usr/bin/endless"
fi
echo "packages: $(cd "$tmp/out" && ls *.deb | tr '\n' ' ')"
[ "$fail" -eq 0 ] && echo "check-deb: ok"
exit "$fail"
