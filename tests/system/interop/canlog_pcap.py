#!/usr/bin/env python3
"""Frame logs of endless to pcapng (SocketCAN link type 227), for tshark's CANopen dissector.

    canlog_pcap.py LOG OUT.pcapng [--period-ms P]

LOG is either a HIL frame log (`candump -L` format of tests/system/hil/hil_canlog.c:
"(sec.usec) IFACE ID#DATA", "ID##F DATA" for CAN FD) or the output of endless-fw-framelog
(tests/firmware/core/framelog.c: "F cycle bus id len data...", stamped cycle x P ms). One
interface per bus (its name, or "busN" for the frame-log program), in the order first seen.
Bad input: one line naming the file, the line and what is wrong; exit 2. Only the standard
library: this is the conversion, tshark is the decoder.
"""
import re
import struct
import sys

CAN_ERR_FLAG = 0x20000000
CAN_EFF_FLAG = 0x80000000
LINKTYPE_CAN_SOCKETCAN = 227

CANDUMP = re.compile(r"^\((\d+)\.(\d{6})\) (\S+) ([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})(#|##)(.*)$")


def fail(msg):
    print(f"canlog_pcap: {msg}", file=sys.stderr)
    sys.exit(2)


def read_frames(path, period_us):
    """Yields (time_us, iface, can_id with flags, data, fd, brs)."""
    with open(path, encoding="ascii", errors="replace") as f:
        for n, line in enumerate(f, 1):
            line = line.rstrip("\n")
            if not line:
                continue
            where = f"{path}:{n}"
            if line.startswith("F "):
                p = line.split()
                try:
                    cycle, bus, cid, length = int(p[1]), int(p[2]), int(p[3], 16), int(p[4])
                    data = bytes(int(x, 16) for x in p[5:])
                except (ValueError, IndexError):
                    fail(f"{where}: not 'F cycle bus id len data': {line!r}")
                if len(data) != length or length > 64:
                    fail(f"{where}: length {length} but {len(data)} data bytes")
                yield cycle * period_us, f"bus{bus}", cid, data, length > 8, False
                continue
            m = CANDUMP.match(line)
            if not m:
                fail(f"{where}: not a candump -L line: {line!r}")
            t = int(m.group(1)) * 1000000 + int(m.group(2))
            iface, ids, sep, rest = m.group(3), m.group(4), m.group(5), m.group(6)
            cid = int(ids, 16)
            if len(ids) == 8 and not cid & CAN_ERR_FLAG:
                cid |= CAN_EFF_FLAG
            fd = sep == "##"
            brs = False
            if fd:
                if not rest:
                    fail(f"{where}: CAN FD frame without its flags digit")
                brs = bool(int(rest[0], 16) & 1)
                rest = rest[1:]
            if len(rest) % 2 or not re.fullmatch(r"[0-9A-Fa-f]*", rest):
                fail(f"{where}: data is not hex bytes: {rest!r}")
            data = bytes.fromhex(rest)
            if len(data) > (64 if fd else 8):
                fail(f"{where}: {len(data)} data bytes")
            yield t, iface, cid, data, fd, brs


def block(kind, body):
    body += b"\0" * (-len(body) % 4)
    n = 12 + len(body)
    return struct.pack("<II", kind, n) + body + struct.pack("<I", n)


def option(code, value):
    return struct.pack("<HH", code, len(value)) + value + b"\0" * (-len(value) % 4)


def main(argv):
    args = list(argv)
    period_ms = 2.0
    if "--period-ms" in args:
        i = args.index("--period-ms")
        try:
            period_ms = float(args[i + 1])
        except (IndexError, ValueError):
            fail("--period-ms wants a number of milliseconds")
        del args[i : i + 2]
    if len(args) != 2:
        fail("usage: canlog_pcap.py LOG OUT.pcapng [--period-ms P]")
    src, dst = args
    try:
        frames = list(read_frames(src, int(round(period_ms * 1000))))
    except OSError as e:
        fail(f"{src}: {e.strerror}")
    ifaces = {}
    out = [block(0x0A0D0D0A, struct.pack("<IHHq", 0x1A2B3C4D, 1, 0, -1))]
    for t, iface, cid, data, fd, brs in frames:
        if iface not in ifaces:
            ifaces[iface] = len(ifaces)
            opts = option(2, iface.encode()) + option(9, b"\x06") + option(0, b"")
            out.append(block(1, struct.pack("<HHI", LINKTYPE_CAN_SOCKETCAN, 0, 0) + opts))
        # SocketCAN header: id (network order, with the EFF/RTR/ERR flags), length, FD flags
        # (0x04 = FD frame, 0x01 = BRS), two reserved bytes; the data padded to 8 or 64
        flags = (0x04 | (0x01 if brs else 0)) if fd else 0
        pkt = struct.pack(">IBB2x", cid, len(data), flags) + data.ljust(64 if fd else 8, b"\0")
        body = struct.pack("<IIIII", ifaces[iface], t >> 32, t & 0xFFFFFFFF, len(pkt), len(pkt))
        out.append(block(6, body + pkt))
    with open(dst, "wb") as f:
        f.write(b"".join(out))
    print(f"canlog_pcap: {len(frames)} frames on {len(ifaces)} interfaces -> {dst}")


if __name__ == "__main__":
    main(sys.argv[1:])
