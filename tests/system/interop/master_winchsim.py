"""The Python canopen library as the master of `endless winchsim` (an implementation we did not
write checks our simulated drives): its NMT master, SDO client and BaseNode402 take every node
of one bus through the CiA 402 state machine, read and write every object winchsim claims
(docs/hil.md, "The simulated drive") and run CSP over PDOs with the library's SYNC producer.

    python master_winchsim.py --can can0 --nodes 1-4 [--cycles 200]

Prints one line per check and "master: PASS ..." or "master: FAIL ..." (exit 1).
"""
import argparse
import logging
import os
import sys
import time

import canopen
from canopen.sdo import SdoAbortedError

HERE = os.path.dirname(os.path.abspath(__file__))
EDS = os.path.join(HERE, "servo402.eds")

# what winchsim's drives claim (docs/hil.md): index, subindex, size in bytes, writable
CLAIMED = [
    (0x1000, 0, 4, False), (0x1001, 0, 1, False), (0x1017, 0, 2, True), (0x6040, 0, 2, True),
    (0x6041, 0, 2, False), (0x6060, 0, 1, True), (0x6061, 0, 1, False), (0x6064, 0, 4, False),
    (0x6076, 0, 4, False), (0x6077, 0, 2, False), (0x607A, 0, 4, True), (0x60B2, 0, 2, True),
    (0x60C2, 1, 1, True), (0x60C2, 2, 1, True),
]
# test values of the writable ones (raw, unsigned as on the wire)
WRITE = {(0x1017, 0): 75, (0x6060, 0): 8, (0x607A, 0): 12345, (0x60B2, 0): 0xFFF6,
         (0x60C2, 1): 2, (0x60C2, 2): 0xFD}

failures = []


def check(ok, what):
    print(f"master: {'ok  ' if ok else 'FAIL'} {what}", flush=True)
    if not ok:
        failures.append(what)
    return ok


def expect_abort(node, index, sub, data, code, what):
    try:
        if data is None:
            node.sdo.upload(index, sub)
        else:
            node.sdo.download(index, sub, data)
    except SdoAbortedError as e:
        return check(e.code == code, f"node {node.id}: {what}: abort 0x{e.code:08X} "
                                      f"(expected 0x{code:08X})")
    return check(False, f"node {node.id}: {what}: no abort (expected 0x{code:08X})")


def objects(node):
    for index, sub, size, writable in CLAIMED:
        data = node.sdo.upload(index, sub)
        check(len(data) == size, f"node {node.id}: read 0x{index:04X}:{sub:02X} = {data.hex()} "
                                 f"({len(data)} bytes, claimed {size})")
        if writable and (index, sub) in WRITE:
            v = WRITE[(index, sub)]
            node.sdo.download(index, sub, v.to_bytes(size, "little"))
            back = int.from_bytes(node.sdo.upload(index, sub), "little")
            check(back == v, f"node {node.id}: write 0x{index:04X}:{sub:02X} = 0x{v:X}, "
                             f"read back 0x{back:X}")
            node.sdo.download(index, sub, data)  # as it was
        elif not writable:
            expect_abort(node, index, sub, data, 0x06010002, f"write of read-only 0x{index:04X}")
    check(node.sdo.upload(0x1000, 0)[:2] == (402).to_bytes(2, "little"),
          f"node {node.id}: device type names CiA 402 in its low word")
    expect_abort(node, 0x2000, 0, None, 0x06020000, "read of 0x2000 (no object)")
    expect_abort(node, 0x60C2, 3, None, 0x06090011, "read of 0x60C2:03 (no subindex)")
    expect_abort(node, 0x6040, 0, b"\x06\x00\x00\x00", 0x06070010, "4-byte write of 0x6040")
    expect_abort(node, 0x60B2, 0, (5000).to_bytes(2, "little"), 0x06090030,
                 "0x60B2 = 5000 per mille (out of range)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--can", default="can0")
    ap.add_argument("--nodes", default="1-4")
    ap.add_argument("--cycles", type=int, default=200)
    ap.add_argument("--period-ms", type=float, default=10.0)
    a = ap.parse_args()
    # the library warns on each SDO fallback of BaseNode402 (intended here: no PDO mapped yet)
    logging.getLogger("canopen").setLevel(logging.ERROR)
    lo, _, hi = a.nodes.partition("-")
    ids = list(range(int(lo), int(hi or lo) + 1))
    net = canopen.Network()
    net.connect(interface="socketcan", channel=a.can)
    nodes = [canopen.BaseNode402(i, EDS) for i in ids]
    for n in nodes:
        net.add_node(n)
        n.sdo.RESPONSE_TIMEOUT = 1.0
    print("master: ready", flush=True)
    # NMT: reset communication, then every node's boot-up (the library's heartbeat consumer)
    seen = {n.id: [] for n in nodes}
    for n in nodes:
        n.nmt.add_heartbeat_callback(lambda state, i=n.id: seen[i].append(state))
    net.nmt.state = "RESET COMMUNICATION"
    end = time.monotonic() + 10
    while time.monotonic() < end and not all(0 in v for v in seen.values()):
        time.sleep(0.05)
    for n in nodes:
        check(0 in seen[n.id], f"node {n.id}: boot-up after NMT reset communication")
    if failures:
        return finish(net)
    for n in nodes:
        n.sdo[0x1017].raw = 50
        st = n.nmt.wait_for_heartbeat(timeout=2)
        check(st == "PRE-OPERATIONAL", f"node {n.id}: heartbeat says {st}")
        objects(n)
    # CiA 402 over SDO (no PDO mapped yet in the library's view): the state machine
    for n in nodes:
        n.sdo[0x6060].raw = 8
        n.nmt.state = "OPERATIONAL"
        st = n.nmt.wait_for_heartbeat(timeout=2)
        check(st == "OPERATIONAL", f"node {n.id}: heartbeat after NMT start says {st}")
        n.setup_pdos(upload=False)
        for target in ("READY TO SWITCH ON", "SWITCHED ON", "OPERATION ENABLED"):
            try:
                n.state = target
                check(n.state == target, f"node {n.id}: BaseNode402 state {n.state}")
            except RuntimeError as e:
                check(False, f"node {n.id}: BaseNode402 to {target}: {e}")
        check(n.op_mode == "CYCLIC SYNCHRONOUS POSITION", f"node {n.id}: mode of operation display {n.op_mode}")
    if failures:
        return finish(net)
    # CSP over PDOs: the simulator's factory mapping is RPDO1 = 0x6040, TPDO1 = 0x6041 (type
    # 255), so the library maps endless's layout into it the CiA 301 way (its save(): COB-ID
    # bit 31, count 0, the entries, the count, the transmission type, enable), read back by
    # SDO; synchronous; the library sends SYNC and RPDO1
    start = {}
    for n in nodes:
        for m, entries, cob, comm, mapping in (
                (n.rpdo[1], (0x6040, 0x607A, 0x60B2), 0x200 + n.id, 0x1400, 0x1600),
                (n.tpdo[1], (0x6041, 0x6064, 0x6077), 0x180 + n.id, 0x1800, 0x1A00)):
            m.clear()
            for e in entries:
                m.add_variable(e)
            m.trans_type = 1
            m.cob_id = cob
            m.enabled = True
            try:
                m.save()
            except Exception as e:  # an SDO abort of the simulator names the object
                check(False, f"node {n.id}: mapping 0x{mapping:04X} through the library: {e}")
                continue
            check(n.sdo[mapping][0].raw == len(entries), f"node {n.id}: 0x{mapping:04X}:00 read back")
            for k, e in enumerate(entries):
                got = n.sdo[mapping][k + 1].raw
                check(got >> 16 == e, f"node {n.id}: 0x{mapping:04X}:{k + 1:02X} read back 0x{got:08X}")
            check(n.sdo[comm][2].raw == 1, f"node {n.id}: 0x{comm:04X}:02 transmission type 1")
        if failures:
            return finish(net)
        n.pdo.subscribe()
        start[n.id] = n.sdo[0x6064].raw
        n.rpdo[1]["Controlword"].raw = 0x0F
        n.rpdo[1]["Target position"].raw = start[n.id]
        n.rpdo[1]["Torque offset"].raw = 0
    period = a.period_ms / 1000.0
    step = 20  # counts per cycle
    for k in range(a.cycles):
        for n in nodes:
            n.rpdo[1]["Target position"].raw = start[n.id] + step * k
            n.rpdo[1].transmit()
        net.sync.transmit()
        time.sleep(period)
    time.sleep(0.2)
    for n in nodes:
        pos = n.tpdo[1]["Position actual value"].raw
        sw = n.tpdo[1]["Statusword"].raw
        want = start[n.id] + step * (a.cycles - 1)
        check(n.tpdo[1].timestamp is not None, f"node {n.id}: TPDO1 received after SYNC")
        check(abs(pos - want) <= step * 20, f"node {n.id}: CSP position {pos}, commanded {want}")
        check(sw & 0x6F == 0x27 and sw & 0x1000, f"node {n.id}: statusword 0x{sw:04X} "
                                                  "(operation enabled, drive follows)")
    # and back: quick stop, then disable through BaseNode402 (SDO)
    for n in nodes:
        n.rpdo_pointers.clear()
        n.tpdo_values.clear()
        n.sdo[0x6040].raw = 0x02
        time.sleep(0.5)
        sw = n.sdo[0x6041].raw
        check(sw & 0x6F in (0x07, 0x40, 0x60), f"node {n.id}: after quick stop statusword 0x{sw:04X}")
        n.state = "SWITCH ON DISABLED"
        check(n.state == "SWITCH ON DISABLED", f"node {n.id}: BaseNode402 state {n.state}")
        n.nmt.state = "STOPPED"
    return finish(net)


def finish(net):
    net.disconnect()
    if failures:
        print(f"master: FAIL {len(failures)} checks: {failures[0]}", flush=True)
        return 1
    print("master: PASS NMT, SDO (every claimed object read, written, aborts), CiA 402 through "
          "BaseNode402, CSP over PDOs with SYNC", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
