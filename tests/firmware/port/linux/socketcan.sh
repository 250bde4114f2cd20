#!/usr/bin/env bash
# Runs tests/system/hil/test_socketcan natively on a vcan interface of a private network namespace
# (nothing outside it is touched): where the kernel has vcan and we may unshare (root), the
# namespace gets vcan0 (CAN FD MTU, the vcan default) and the test runs twice, the second time
# with the classic MTU; elsewhere (this development machine: no CAN in the kernel) it exits
# 77, CTest's skip code, with one line saying why. The HIL VM runs the same program
# (scripts/hil-vm ... -- /hil/bin/test_socketcan vcan0).
#   socketcan.sh TEST_SOCKETCAN
set -u
prog=$1
if [ "${ENDLESS_IN_NETNS:-}" != 1 ]; then
  if ! command -v unshare >/dev/null || ! command -v ip >/dev/null; then
    echo "socketcan.sh: SKIP: unshare or ip (iproute2) missing"
    exit 77
  fi
  if ! unshare -n true 2>/dev/null; then
    echo "socketcan.sh: SKIP: cannot create a network namespace (needs root)"
    exit 77
  fi
  ENDLESS_IN_NETNS=1 exec unshare -n "${BASH:-sh}" "$0" "$@"
fi
if ! why=$(ip link add vcan0 type vcan 2>&1); then
  echo "socketcan.sh: SKIP: this kernel cannot create a vcan interface (${why:-ip link add failed}); the HIL VM runs test_socketcan"
  exit 77
fi
ip link set vcan0 up || exit 1
"$prog" vcan0 || exit 1
ip link set vcan0 down && ip link set vcan0 mtu 16 && ip link set vcan0 up || exit 1
"$prog" vcan0 || exit 1
