#!/usr/bin/env bash
# scripts/flash without a board: the dry run prints the exact commands; a real run issues
# exactly those (ssh and scp are replaced on PATH by recorders: nothing connects anywhere);
# every bad argument gets one line and exit 2.
#   flash.sh REPO
set -euo pipefail
repo=$1
flash="$repo/scripts/flash"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
bad() { echo "FAIL: $*"; fail=1; }

# fixtures: a minimal endless-fw package, another package, an image, a conf
mk_deb() {
  local name=$1 out=$2
  mkdir -p "$tmp/pkg-$name/DEBIAN"
  printf 'Package: %s\nVersion: 0.1.0\nArchitecture: arm64\nMaintainer: test <t@example.invalid>\nDescription: test\n' \
    "$name" >"$tmp/pkg-$name/DEBIAN/control"
  dpkg-deb --build "$tmp/pkg-$name" "$out" >/dev/null
}
mk_deb endless-fw "$tmp/endless-fw_0.1.0_arm64.deb"
mk_deb something-else "$tmp/other.deb"
printf 'ENDLSIMG\001\000\000\000rest' >"$tmp/robot.img"
printf 'NOTANIMG' >"$tmp/bad.img"
printf 'ENDLESS_IMAGE=/etc/endless/robot.img\nENDLESS_CAN=can0,can1\n' >"$tmp/endless.conf"
printf 'ENDLESS_CAN=can0\n' >"$tmp/bad.conf"

# recorders: ssh and scp append their arguments (and ssh its standard input) to a log
mkdir -p "$tmp/bin"
for c in ssh scp; do
  cat >"$tmp/bin/$c" <<REC
#!/usr/bin/env bash
{ printf '%q ' $c "\$@"; echo; } >>"$tmp/calls.log"
if [ $c = ssh ] && [ "\${@: -1}" = "-s" ]; then cat >>"$tmp/calls.log"; fi
exit 0
REC
  chmod +x "$tmp/bin/$c"
done
export PATH="$tmp/bin:$PATH"

args=(--host pi@board-1 --deb "$tmp/endless-fw_0.1.0_arm64.deb" --image "$tmp/robot.img" --conf "$tmp/endless.conf" --port 2222)
out=$(cd "$tmp" && "$flash" --dry-run "${args[@]}") || bad "dry run exited $?"
[ ! -e "$tmp/calls.log" ] || bad "the dry run ran ssh or scp: $(cat "$tmp/calls.log")"
dq() { printf '%q' "$1"; }
expect="ssh -p 2222 -o BatchMode=yes pi@board-1 rm\\ -rf\\ /tmp/endless-flash\\ \\&\\&\\ mkdir\\ -m\\ 700\\ /tmp/endless-flash 
scp -P 2222 -o BatchMode=yes $(dq "$tmp/endless-fw_0.1.0_arm64.deb") $(dq "$tmp/robot.img") $(dq "$tmp/endless.conf") pi@board-1:/tmp/endless-flash/ 
ssh -p 2222 -o BatchMode=yes pi@board-1 sh -s <<'EOF'
set -e
sudo -n true 2>/dev/null && S='sudo -n' || S=''
\$S dpkg -i /tmp/endless-flash/endless-fw_0.1.0_arm64.deb
\$S install -D -m 644 /tmp/endless-flash/robot.img /etc/endless/.robot.img.new
\$S mv -f /etc/endless/.robot.img.new /etc/endless/robot.img
\$S install -D -m 644 /tmp/endless-flash/endless.conf /etc/endless/.endless.conf.new
\$S mv -f /etc/endless/.endless.conf.new /etc/endless/endless.conf
\$S systemctl daemon-reload
\$S systemctl restart endless-fw.service
sleep 1
\$S systemctl is-active endless-fw.service || { \$S journalctl -u endless-fw.service -n 20 --no-pager; exit 1; }
rm -rf /tmp/endless-flash
EOF"
if [ "$out" != "$expect" ]; then
  bad "dry-run output differs:"
  diff <(echo "$expect") <(echo "$out") || true
fi

# the real run issues the same commands (the recorders stand in for ssh and scp)
(cd "$tmp" && "$flash" "${args[@]}" >"$tmp/real.out") || bad "run with recorders exited $?"
real=$(sed 's/^\(ssh .* sh -s\) $/\1 <<'"'"'EOF'"'"'/' "$tmp/calls.log"; echo EOF)
real=$(printf '%s\n' "$real" | sed '$d'; echo EOF)
if [ "$real" != "$expect" ]; then
  bad "the real run's commands differ from the dry run's:"
  diff <(echo "$expect") <(echo "$real") || true
fi
grep -q 'installed on pi@board-1 and restarted' "$tmp/real.out" || bad "no success line: $(cat "$tmp/real.out")"

# without --image/--conf, --no-restart: no image, conf or restart lines
out=$("$flash" --dry-run --no-restart --host board --deb "$tmp/endless-fw_0.1.0_arm64.deb")
grep -q 'robot.img\|endless.conf\|restart' <<<"$out" && bad "minimal dry run mentions image, conf or restart: $out"
grep -q '^ssh -p 22 -o BatchMode=yes board sh -s' <<<"$out" || bad "minimal dry run: no ssh to board on port 22: $out"

# argument errors: exit 2, one line on stderr naming the problem, nothing run
rm -f "$tmp/calls.log"
check_err() {
  local want="$1"
  shift
  local err rc=0
  err=$("$flash" "$@" 2>&1 >/dev/null) || rc=$?
  if [ "$rc" -ne 2 ] || [ "$(wc -l <<<"$err")" -ne 1 ] || ! grep -q -- "$want" <<<"$err"; then
    bad "flash $* -> exit $rc, stderr '$err' (want exit 2 and one line matching '$want')"
  fi
}
deb="$tmp/endless-fw_0.1.0_arm64.deb"
check_err '--host USER@BOARD is required' --deb "$deb"
check_err '--deb FILE is required' --host board
check_err "unknown argument '--hots'" --hots board --deb "$deb"
check_err '--host needs a value' --deb "$deb" --host
check_err "is not USER@HOST" --host 'pi@board;rm -rf /' --deb "$deb"
check_err "is not USER@HOST" --host '-oProxyCommand=x' --deb "$deb"
check_err "not a port number" --host board --deb "$deb" --port 70000
check_err "no such file" --host board --deb "$tmp/missing.deb"
check_err "not a Debian package" --host board --deb "$tmp/robot.img"
check_err "package 'something-else', want endless-fw" --host board --deb "$tmp/other.deb"
check_err "not a robot image" --host board --deb "$deb" --image "$tmp/bad.img"
check_err "no ENDLESS_IMAGE= line" --host board --deb "$deb" --conf "$tmp/bad.conf"
check_err "--identity '$tmp/nokey': no such file" --host board --deb "$deb" --identity "$tmp/nokey"
[ ! -e "$tmp/calls.log" ] || bad "a refused call ran ssh or scp: $(cat "$tmp/calls.log")"

[ "$fail" -eq 0 ] && echo "flash: ok (dry run, recorded run, 13 argument errors)"
exit "$fail"
