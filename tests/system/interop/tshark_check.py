#!/usr/bin/env python3
"""A frame log of endless decoded by tshark's CANopen dissector (an implementation we did not
write), and the order of the master's traffic checked on that decoding alone.

    tshark_check.py LOG [--period-ms P] [--out DIR] [--require-sdo IDX:SUB]... [--min-cycles N]
                    [--exact-period] [--heartbeat-ms NODE=MS]... [--require-heartbeats]

LOG: a HIL frame log (candump -L) or endless-fw-framelog output, converted by canlog_pcap.py
into DIR/frames.pcapng (kept). Asserted, per bus:
  - zero frames that tshark marks malformed or with an expert error;
  - the master's first frame to each node that gets a PDO is the start-up's probe, an SDO
    upload of its statusword 0x6041:00, before any NMT command that reaches that node (a
    master must read a drive's state before it resets anything: docs/can-protocol.md);
  - every node that gets a PDO got SDO downloads (each --require-sdo among them) before its
    NMT start, and its NMT start before its first RPDO;
  - from the first SYNC after the first RPDO to the last RPDO, every SYNC interval carries
    exactly one RPDO1 for every node, and at least --min-cycles SYNCs; --exact-period: every
    SYNC interval is P ms (frame-log program: stamps are cycle x P);
  - heartbeats: each producer's period is the one written to its 0x1017 by SDO (decoded by
    tshark) or given by --heartbeat-ms; after the node's NMT start, every interval between two
    heartbeats within half a period of it, and the state operational (0x05) in each until the
    next NMT command;
    --require-heartbeats: every PDO node produces them. A producer without PDOs whose period
    --heartbeat-ms gives (the master: 127=50) is checked on every interval from its first.
Exit 0 when all hold, 1 with one line per failure, 2 on bad input.
"""
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
FIELDS = [
    "frame.number", "frame.interface_name", "frame.time_epoch", "can.id", "canopen.function_code",
    "canopen.node_id", "canopen.nmt_ctrl.cd", "canopen.nmt_ctrl.node_id", "canopen.sdo.ccs",
    "canopen.sdo.main_idx", "canopen.sdo.sub_idx", "canopen.sdo.data.bytes",
    "canopen.nmt_guard.state", "_ws.malformed", "_ws.expert.severity", "_ws.expert.message",
]
FC_NMT, FC_SYNC_EMCY, FC_RPDO1, FC_SDO_RX, FC_HEARTBEAT = 0x0, 0x1, 0x4, 0xC, 0xE
SEVERITY_ERROR = 0x00800000


def usage(msg):
    print(f"tshark_check: {msg}", file=sys.stderr)
    sys.exit(2)


def num(s):
    return int(s, 0) if s else None


def parse_args(argv):
    o = {"period_ms": 2.0, "out": None, "sdo": [], "min_cycles": 0, "exact": False, "hb": {},
         "require_hb": False, "log": None}
    it = iter(argv)
    for a in it:
        try:
            if a == "--period-ms":
                o["period_ms"] = float(next(it))
            elif a == "--out":
                o["out"] = next(it)
            elif a == "--require-sdo":
                idx, sub = next(it).split(":")
                o["sdo"].append((int(idx, 16), int(sub, 16)))
            elif a == "--min-cycles":
                o["min_cycles"] = int(next(it))
            elif a == "--exact-period":
                o["exact"] = True
            elif a == "--heartbeat-ms":
                node, ms = next(it).split("=")
                o["hb"][int(node, 0)] = float(ms)
            elif a == "--require-heartbeats":
                o["require_hb"] = True
            elif a.startswith("--") or o["log"]:
                usage(f"unknown argument '{a}'")
            else:
                o["log"] = a
        except (StopIteration, ValueError):
            usage(f"{a} wants a value (see the header of tshark_check.py)")
    if not o["log"]:
        usage("no LOG given")
    return o


def decode(o):
    out = o["out"] or os.path.dirname(os.path.abspath(o["log"]))
    os.makedirs(out, exist_ok=True)
    pcap = os.path.join(out, "frames.pcapng")
    subprocess.run([sys.executable, os.path.join(HERE, "canlog_pcap.py"), o["log"], pcap,
                    "--period-ms", str(o["period_ms"])], check=True, stdout=subprocess.DEVNULL)
    cmd = ["tshark", "-n", "-r", pcap, "-d", "can.subdissector,canopen", "-T", "fields",
           "-E", "separator=\t", "-E", "occurrence=f"]
    for f in FIELDS:
        cmd += ["-e", f]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        usage(f"tshark failed ({p.returncode}): {p.stderr.strip().splitlines()[-1:]}")
    rows = []
    for line in p.stdout.splitlines():
        v = line.split("\t")
        v += [""] * (len(FIELDS) - len(v))
        rows.append(dict(zip(FIELDS, v)))
    print(f"tshark_check: tshark decoded {len(rows)} frames of {pcap}")
    return rows


def check(o, rows):
    errors = []
    malformed = [r for r in rows if r["_ws.malformed"] or
                 (num(r["_ws.expert.severity"]) or 0) >= SEVERITY_ERROR]
    if malformed:
        r = malformed[0]
        errors.append(f"{len(malformed)} malformed frames, the first #{r['frame.number']} on "
                      f"{r['frame.interface_name']} id 0x{int(r['can.id']):03X}: "
                      f"{r['_ws.expert.message'] or 'malformed'}")
    buses = {}
    for r in rows:
        buses.setdefault(r["frame.interface_name"], []).append(r)
    for bus, fr in buses.items():
        errors += check_bus(o, bus, fr)
    return errors


def check_bus(o, bus, fr):
    err = []
    period_s = o["period_ms"] / 1000.0
    master = []
    for r in fr:
        if not r["canopen.function_code"] or r["can.id"] == "":
            continue
        fc, cid = num(r["canopen.function_code"]), int(r["can.id"])
        if fc in (FC_NMT, FC_RPDO1, FC_SDO_RX) or cid == 0x80:
            master.append(r)
    if not master:
        return [f"{bus}: no frame of the master"]
    # the first frame of the master that reaches each node: SDO to it, or NMT to it or to all
    first_to = {}
    for r in master:
        fc = num(r["canopen.function_code"])
        if fc == FC_SDO_RX:
            first_to.setdefault(num(r["canopen.node_id"]), r)
        elif fc == FC_NMT:
            target = num(r["canopen.nmt_ctrl.node_id"])
            first_to.setdefault(target, r)
    sdo = {}         # node -> [(idx, sub, frame index, data)]
    start = {}       # node -> frame index of its first NMT start
    first_rpdo = {}  # node -> frame index
    leave = {}       # node -> frame index of the first other NMT command after a start
    syncs, rpdo_at = [], []
    for k, r in enumerate(fr):
        fc = num(r["canopen.function_code"])
        node = num(r["canopen.node_id"])
        if fc == FC_SDO_RX and num(r["canopen.sdo.ccs"]) == 1:
            sdo.setdefault(node, []).append((num(r["canopen.sdo.main_idx"]),
                                             num(r["canopen.sdo.sub_idx"]), k,
                                             r["canopen.sdo.data.bytes"]))
        elif fc == FC_NMT and num(r["canopen.nmt_ctrl.cd"]) == 1:
            target = num(r["canopen.nmt_ctrl.node_id"])
            start.setdefault(target, k)
        elif fc == FC_NMT and start:
            leave.setdefault(num(r["canopen.nmt_ctrl.node_id"]), k)
        elif fc == FC_RPDO1:
            first_rpdo.setdefault(node, k)
            rpdo_at.append((k, node))
        elif int(r["can.id"]) == 0x80:
            syncs.append((k, float(r["frame.time_epoch"])))
    nodes = sorted(first_rpdo)
    print(f"tshark_check: {bus}: {len(fr)} frames, nodes with PDOs {nodes}, {len(syncs)} SYNCs")
    for n in nodes:
        r = first_to.get(n)
        b = first_to.get(0)
        if b is not None and (r is None or int(b["frame.number"]) < int(r["frame.number"])):
            r = b
        if r is None:
            err.append(f"{bus}: node {n}: no frame of the master")
        elif not (num(r["canopen.function_code"]) == FC_SDO_RX and num(r["canopen.sdo.ccs"]) == 2
                  and num(r["canopen.sdo.main_idx"]) == 0x6041):
            err.append(f"{bus}: node {n}: the master's first frame to it (#{r['frame.number']}) "
                       "is not the probe (an SDO upload of 0x6041:00)")
    for n in nodes:
        s = min(start.get(n, 1 << 60), start.get(0, 1 << 60))
        if s == 1 << 60:
            err.append(f"{bus}: node {n}: PDOs but no NMT start")
            continue
        before = [(i, sb) for i, sb, k, _ in sdo.get(n, []) if k < s]
        if not before:
            err.append(f"{bus}: node {n}: no SDO download before its NMT start")
        for want in o["sdo"]:
            if want not in before:
                err.append(f"{bus}: node {n}: no SDO download of 0x{want[0]:04X}:{want[1]:02X} "
                           "before its NMT start")
        if first_rpdo[n] < s:
            err.append(f"{bus}: node {n}: RPDO (#{fr[first_rpdo[n]]['frame.number']}) before "
                       "its NMT start")
    # SYNC each cycle: one RPDO1 per node between two SYNCs of the PDO phase
    if rpdo_at:
        lo, hi = rpdo_at[0][0], rpdo_at[-1][0]
        phase = [(k, t) for k, t in syncs if lo < k <= hi]
        if len(phase) < o["min_cycles"]:
            err.append(f"{bus}: {len(phase)} SYNCs in the PDO phase, fewer than {o['min_cycles']}")
        bad, j = 0, 0
        for (k0, t0), (k1, t1) in zip(phase, phase[1:]):
            while j < len(rpdo_at) and rpdo_at[j][0] < k0:
                j += 1
            got = []
            while j < len(rpdo_at) and rpdo_at[j][0] < k1:
                got.append(rpdo_at[j][1])
                j += 1
            got.sort()
            if got != nodes:
                bad += 1
                if bad == 1:
                    err.append(f"{bus}: between the SYNCs #{fr[k0]['frame.number']} and "
                               f"#{fr[k1]['frame.number']} RPDO1 to nodes {got}, not {nodes}")
            if o["exact"] and abs((t1 - t0) - period_s) > 1e-6:
                bad += 1
                if bad == 1:
                    err.append(f"{bus}: SYNC #{fr[k1]['frame.number']} {1e3 * (t1 - t0):.3f} ms "
                               f"after the previous one, not {o['period_ms']} ms")
        if bad > 1:
            err.append(f"{bus}: {bad} SYNC intervals wrong in all")
    # heartbeats at their period
    period = dict(o["hb"])
    for n, writes in sdo.items():
        for i, sb, k, data in writes:
            if (i, sb) == (0x1017, 0) and data:
                period.setdefault(n, int.from_bytes(bytes.fromhex(data[:4]), "little"))
    beats = {}
    for k, r in enumerate(fr):
        if num(r["canopen.function_code"]) == FC_HEARTBEAT:
            beats.setdefault(num(r["canopen.node_id"]), []).append(
                (k, float(r["frame.time_epoch"]), num(r["canopen.nmt_guard.state"])))
    if o["require_hb"]:
        for n in nodes:
            if not beats.get(n):
                err.append(f"{bus}: node {n}: no heartbeat")
    for n, b in sorted(beats.items()):
        ms = period.get(n)
        s = min(start.get(n, 1 << 60), start.get(0, 1 << 60))
        after = [(k, t, st) for k, t, st in b if k > s]
        if n not in nodes and ms:
            # a producer that gets no PDO (the master, --heartbeat-ms): its period from its
            # first heartbeat on; its state follows its own state machine, not an NMT start
            gaps = [1e3 * (t1 - t0) for (_, t0, _), (_, t1, _) in zip(b, b[1:])]
            off = [g for g in gaps if abs(g - ms) > ms / 2]
            print(f"tshark_check: {bus}: node {n}: {len(b)} heartbeats, period {ms} ms, "
                  f"intervals {min(gaps, default=0):.1f}-{max(gaps, default=0):.1f} ms")
            if len(b) < 2 or off:
                err.append(f"{bus}: node {n}: {len(off)} heartbeat intervals off the {ms} ms "
                           f"period" + (f" (first {off[0]:.1f} ms)" if off else ", fewer than 2"))
            continue
        if ms is None:
            print(f"tshark_check: {bus}: node {n}: {len(b)} heartbeats, no period known")
            continue
        if ms == 0:
            continue
        if not after:
            if n in nodes:
                err.append(f"{bus}: node {n}: no heartbeat after its NMT start")
            continue
        gaps = [1e3 * (t1 - t0) for (_, t0, _), (_, t1, _) in zip(after, after[1:])]
        off = [g for g in gaps if abs(g - ms) > ms / 2]
        # operational from the first heartbeat after the start to the next NMT command
        end = min(leave.get(n, 1 << 60), leave.get(0, 1 << 60))
        end = end if end > s else 1 << 60
        states = {st for k, _, st in after[1:] if k < end}
        print(f"tshark_check: {bus}: node {n}: {len(after)} heartbeats after start, period "
              f"{ms} ms, intervals {min(gaps, default=0):.1f}-{max(gaps, default=0):.1f} ms")
        if off:
            err.append(f"{bus}: node {n}: {len(off)} heartbeat intervals off the {ms} ms period "
                       f"(first {off[0]:.1f} ms)")
        if states - {5}:
            err.append(f"{bus}: node {n}: heartbeat states {sorted(states - {5})} after its start")
    return err


def main(argv):
    o = parse_args(argv)
    if not os.path.isfile(o["log"]):
        usage(f"{o['log']}: no such file")
    errors = check(o, decode(o))
    for e in errors:
        print(f"tshark_check: FAIL {e}")
    if not errors:
        print("tshark_check: PASS zero malformed frames; the probe, SDO configuration, NMT start, "
              "RPDO1 of every node between each two SYNCs, heartbeats at their period")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
