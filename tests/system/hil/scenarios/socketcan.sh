# socketcan: the Linux port's SocketCAN code (firmware/port/linux/socketcan.c, exercised by
# tests/system/hil/test_socketcan.c) on a real vcan interface: drive-ID filters, classic, CAN FD and
# error frames, non-blocking receive, ENETDOWN counting and the transmit queue on a real
# socket; once with the CAN FD MTU (the vcan default) and once with the classic MTU. It uses
# an interface of its own (vcan9), so the rig's buses are untouched.
scenario() {
  local ifc=vcan9
  ip link add dev "$ifc" type vcan 2>"$dir/ip.txt" || { fail "ip link add $ifc type vcan: $(tail -n 1 "$dir/ip.txt")"; return; }
  ip link set "$ifc" up || { fail "ip link set $ifc up"; return; }
  if ! test_socketcan "$ifc" >"$dir/fd.txt" 2>&1; then
    ip link del "$ifc"
    fail "FD MTU: $(tail -n 1 "$dir/fd.txt")"
    return
  fi
  ip link set "$ifc" down && ip link set "$ifc" mtu 16 && ip link set "$ifc" up ||
    { ip link del "$ifc"; fail "cannot set the classic MTU on $ifc"; return; }
  if ! test_socketcan "$ifc" >"$dir/classic.txt" 2>&1; then
    ip link del "$ifc"
    fail "classic MTU: $(tail -n 1 "$dir/classic.txt")"
    return
  fi
  ip link del "$ifc"
  pass "FD MTU: $(tail -n 1 "$dir/fd.txt"); classic MTU: $(tail -n 1 "$dir/classic.txt")"
}
