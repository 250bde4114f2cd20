"""Independent CiA 402 drives for endless-fw: each drive a canopen LocalNode whose object
dictionary comes from servo402.eds (a generic servo, factory mapping RPDO1 = controlword,
TPDO1 = statusword, TPDO type 255). The NMT slave, heartbeat producer, SDO server and PDO
maps are the library's; the CiA 402 state machine, CSP motion and heartbeat consumer are
written here, never through endless's codec.

    python drives.py --robot robots/z12.json --start 0,0,1.5 --can can0,can1,can2
                     [--factory generic|endless] [--identity BUS:NODE=VENDOR,PRODUCT]...
                     [--readback-differs BUS:NODE] [--sdo-abort BUS:NODE=INDEX:SUB[:CODE]]
                     [--duration S]

--factory endless makes the factory mapping endless's own (RPDO1 = 0x6040, 0x607A, 0x60B2;
TPDO1 = 0x6041, 0x6064, 0x6077, both type 1), for a master that does not configure PDOs.
--readback-differs: the drive keeps a different TPDO1 mapping entry 2 than the one written.
--sdo-abort: every write of that object is refused with CODE (default 0x06090030).
Prints "drives: ready", one line per event, and on SIGTERM one summary line per drive
("drive BUS:NODE nmt=... state=... rpdo=N tpdo=N pos=... target=... hb_timeouts=N ...").
"""
import argparse
import json
import logging
import math
import os
import signal
import struct
import sys
import threading
import time

import canopen
from canopen.sdo import SdoAbortedError

HERE = os.path.dirname(os.path.abspath(__file__))
EDS = os.path.join(HERE, "servo402.eds")

# CiA 402 states and their statusword patterns (mask 0x6F, or 0x4F for the first two)
NRTSO, SOD, RTSO, SO, OE, QSA, FRA, FAULT = range(8)
NAMES = ["not ready", "switch on disabled", "ready to switch on", "switched on",
         "operation enabled", "quick stop active", "fault reaction active", "fault"]
SW = {NRTSO: 0x00, SOD: 0x40, RTSO: 0x21, SO: 0x23, OE: 0x27, QSA: 0x07, FRA: 0x0F, FAULT: 0x08}


def next_state(s, cw, prev_cw):
    """CiA 402 device control: the state after controlword cw (from the profile's table)."""
    if s == FAULT:
        return SOD if (cw & 0x80) and not (prev_cw & 0x80) else FAULT
    if s in (NRTSO, FRA):
        return s
    if not cw & 0x02:  # disable voltage
        return SOD
    if s == QSA:
        return SOD if not cw & 0x04 else (OE if cw & 0x0F == 0x0F else QSA)
    if not cw & 0x04:  # quick stop
        return QSA if s == OE else SOD
    if cw & 0x0F == 0x06:  # shutdown
        return RTSO
    if cw & 0x0F == 0x07:  # switch on (or disable operation)
        return SO if s in (RTSO, SO, OE) else s
    if cw & 0x0F == 0x0F:  # enable operation (switch on + enable from ready: two steps)
        return OE if s in (SO, OE) else (SO if s == RTSO else s)
    return s


class Drive:
    def __init__(self, args, bus, node, counts, cfg):
        self.bus, self.id, self.cfg = bus, node, cfg
        self.name = f"{bus}:{node}"
        self.node = Servo(node, canopen.import_od(EDS, node), self)
        self.lock = threading.RLock()
        self.state, self.cw = SOD, 0
        self.pos = float(counts)
        self.target = int(round(counts))
        self.torque_offset = 0
        self.vel = 0.0
        self.rpdo = self.tpdo = self.syncs = 0
        self.hb_master = None   # (node id, time ms) of 0x1016:1
        self.hb_last = None
        self.hb_timeouts = 0
        self.started = False
        self.events = []
        self.args = args
        self.factory(args)

    def log(self, msg):
        self.events.append(msg)
        print(f"drive {self.name}: {msg}", flush=True)

    def factory(self, args):
        ds = self.node.data_store
        ds.clear()
        ident = args.identity.get(self.name)
        if ident:
            ds.setdefault(0x1018, {})[1] = struct.pack("<I", ident[0])
            ds[0x1018][2] = struct.pack("<I", ident[1])
        if args.factory == "endless":
            for idx, entries, cob in ((0x1600, (0x60400010, 0x607A0020, 0x60B20010), 0x200),
                                      (0x1A00, (0x60410010, 0x60640020, 0x60770010), 0x180)):
                m = ds.setdefault(idx, {})
                m[0] = struct.pack("<B", len(entries))
                for k, e in enumerate(entries, 1):
                    m[k] = struct.pack("<I", e)
                c = ds.setdefault(idx - 0x200, {})
                c[1] = struct.pack("<I", cob + self.id)
                c[2] = struct.pack("<B", 1)

    # ---- process data -------------------------------------------------------------------
    def on_nmt(self, cmd):
        st = self.node.nmt.state
        if cmd in (0x81, 0x82):
            # reset node / communication: factory values (all, or the communication area),
            # then the boot-up message and pre-operational (the library's slave stops at
            # INITIALISING)
            with self.lock:
                self.started = False
                if cmd == 0x81:
                    self.factory(self.args)
                    self.state, self.cw = SOD, 0
                else:
                    keep = {i: v for i, v in self.node.data_store.items() if i >= 0x2000}
                    self.factory(self.args)
                    self.node.data_store.update(keep)
                self.hb_master, self.hb_last = None, None
                self.node.nmt.send_command(0x81)
                self.node.nmt.send_command(0x80)
            self.log(f"NMT reset {'node' if cmd == 0x81 else 'communication'}: boot-up, pre-operational")
            return
        if st == "OPERATIONAL" and not self.started:
            # the PDO configuration as the master left it (the library reads the local OD)
            self.node.rpdo.read()
            self.node.tpdo.read()
            self.node.rpdo[1].add_callback(self.on_rpdo)
            r, t = self.node.rpdo[1], self.node.tpdo[1]
            self.log(f"operational; RPDO1 0x{r.cob_id:X} {[hex(v.index) for v in r.map]} type {r.trans_type}; "
                     f"TPDO1 0x{t.cob_id:X} {[hex(v.index) for v in t.map]} type {t.trans_type}")
            self.started = True
        elif st != "OPERATIONAL":
            self.started = False

    def on_rpdo(self, m):
        with self.lock:
            self.rpdo += 1
            for v in m.map:
                if v.index == 0x6040:
                    self.controlword(v.raw)
                elif v.index == 0x607A:
                    self.target = v.raw
                elif v.index == 0x60B2:
                    self.torque_offset = v.raw

    def controlword(self, cw):
        with self.lock:
            before = self.state
            self.state = next_state(self.state, cw, self.cw)
            self.cw = cw
            if self.state != before:
                self.log(f"{NAMES[before]} -> {NAMES[self.state]} (controlword 0x{cw:04X})")
                if self.state == QSA:
                    self.target = int(round(self.pos))

    def statusword(self):
        sw = SW[self.state] | 0x0200 | 0x0010  # remote, voltage enabled
        if self.state == OE and self.mode() == 8:
            sw |= 0x1000  # drive follows the command value
        if abs(self.target - self.pos) < 1.0:
            sw |= 0x0400
        return sw

    def mode(self):
        return struct.unpack("<b", self.node.get_data(0x6060, 0))[0]

    def on_sync(self, dt):
        """One CSP step: in operation enabled the position goes to the target of this cycle
        within the speed and acceleration limits; otherwise the drive decelerates at the
        acceleration limit to standstill (quick stop, disable). Then TPDO1 when synchronous."""
        with self.lock:
            self.syncs += 1
            vmax, amax = self.cfg["vmax"], self.cfg["amax"]
            if self.state == OE and self.mode() == 8:
                v_want = max(-vmax, min(vmax, (self.target - self.pos) / dt))
            else:
                v_want = 0.0
            self.vel += max(-amax * dt, min(amax * dt, v_want - self.vel))
            self.pos += self.vel * dt
            if self.state == QSA and self.vel == 0.0:
                qs = struct.unpack("<h", self.node.get_data(0x605A, 0))[0]
                if qs in (1, 2, 3, 4):  # stopped: on to switch on disabled
                    self.state = SOD
                    self.log("quick stop: stopped, switch on disabled (0x605A = %d)" % qs)
            t = self.node.tpdo[1] if self.started else None
            if t is None or not t.enabled or not 1 <= (t.trans_type or 0) <= 240:
                return
            values = {0x6041: self.statusword(), 0x6064: int(round(self.pos)),
                      0x6077: int(self.torque_offset + 10 * (self.target - self.pos) / self.cfg["cpm"] * 1000),
                      0x6061: self.mode()}
            for v in t.map:
                v.raw = max(-32768, min(32767, values.get(v.index, 0))) if v.index == 0x6077 else values.get(v.index, 0)
            t.transmit()
            self.tpdo += 1

    # ---- heartbeat consumer (0x1016:1) and its reaction (0x6007) ----------------------------
    def on_heartbeat(self, can_id, data, ts):
        if self.hb_master and can_id == 0x700 + self.hb_master[0]:
            self.hb_last = time.monotonic()

    def check_heartbeat(self):
        if not self.hb_master or self.hb_last is None:
            return
        if (time.monotonic() - self.hb_last) * 1000 > self.hb_master[1]:
            self.hb_timeouts += 1
            self.hb_last = None  # once per loss
            code = struct.unpack("<h", self.node.get_data(0x6007, 0))[0]
            self.log(f"heartbeat of node {self.hb_master[0]} lost ({self.hb_master[1]} ms); 0x6007 = {code}")
            self.node.emcy.send(0x8130, 0x11)
            before = self.state
            if code == 1 or code == 0:
                self.state = FAULT if code == 1 else self.state
            elif code == 2:
                self.state = SOD
            elif code == 3:
                self.state = QSA if self.state == OE else self.state
            self.target = int(round(self.pos))
            self.log(f"heartbeat reaction: {NAMES[before]} -> {NAMES[self.state]}")

    def summary(self):
        return (f"drive {self.name} nmt={self.node.nmt.state.replace(' ', '-')} "
                f"state={NAMES[self.state].replace(' ', '-')} rpdo={self.rpdo} tpdo={self.tpdo} "
                f"sync={self.syncs} pos={int(round(self.pos))} target={self.target} "
                f"hb_timeouts={self.hb_timeouts}")


class Servo(canopen.LocalNode):
    """A LocalNode with the drive's live objects (statusword, position, ...) behind the
    library's read callbacks, its controlword behind a write callback, and the scenario's
    faults (an SDO abort, a mapping that reads back otherwise)."""

    def __init__(self, node_id, od, drive):
        super().__init__(node_id, od)
        self.drive = drive
        self.add_read_callback(self.read_live)
        self.add_write_callback(self.write_live)

    def read_live(self, index, subindex, od):
        d = self.drive
        if index == 0x6041:
            return d.statusword()
        if index == 0x6064:
            return int(round(d.pos))
        if index == 0x6061:
            return d.mode()
        if index == 0x607A:
            return d.target
        return None

    def write_live(self, index, subindex, od, data):
        d = self.drive
        ab = d.cfg["abort"]
        if ab and (index, subindex) == ab[:2]:
            d.log(f"SDO write of 0x{index:04X}:{subindex:02X} refused with abort 0x{ab[2]:08X}")
            raise SdoAbortedError(ab[2])
        if index == 0x6040:
            d.controlword(struct.unpack("<H", data)[0])
        elif index == 0x607A:
            d.target = struct.unpack("<i", data)[0]
        elif index == 0x1016 and subindex == 1:
            v = struct.unpack("<I", data)[0]
            d.hb_master = ((v >> 16) & 0x7F, v & 0xFFFF) if v & 0xFFFF else None
            d.log(f"heartbeat consumer 0x1016:1 = 0x{v:08X}")

    def set_data(self, index, subindex, data, check_writable=False):
        super().set_data(index, subindex, data, check_writable)
        if self.drive.cfg["readback_differs"] and index == 0x1A00 and subindex == 2:
            v = struct.unpack("<I", data)[0]
            self.data_store[index][subindex] = struct.pack("<I", v ^ 0x00010000)
            self.drive.log(f"0x1A00:02 written 0x{v:08X}, kept 0x{v ^ 0x00010000:08X}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--robot", required=True)
    ap.add_argument("--start", default="0,0,1.5")
    ap.add_argument("--can", default=None, help="interfaces for the robot's buses, in order")
    ap.add_argument("--factory", choices=("generic", "endless"), default="generic")
    ap.add_argument("--identity", action="append", default=[])
    ap.add_argument("--readback-differs", action="append", default=[])
    ap.add_argument("--sdo-abort", action="append", default=[])
    ap.add_argument("--duration", type=float, default=3600.0)
    args = ap.parse_args()
    logging.getLogger("canopen").setLevel(logging.ERROR)
    robot = json.load(open(args.robot))
    ifaces = args.can.split(",") if args.can else [b["name"] for b in robot["buses"]]
    if len(ifaces) != len(robot["buses"]):
        sys.exit(f"drives: --can names {len(ifaces)} interfaces, the robot has {len(robot['buses'])} buses")
    ident = {}
    for item in args.identity:
        key, _, val = item.partition("=")
        v, p = val.split(",")
        ident[key] = (int(v, 0), int(p, 0))
    args.identity = ident
    aborts = {}
    for item in args.sdo_abort:
        key, _, val = item.partition("=")
        parts = val.split(":")
        aborts[key] = (int(parts[0], 16), int(parts[1], 16), int(parts[2], 0) if len(parts) > 2 else 0x06090030)
    x, y, z = (float(v) for v in args.start.split(","))
    nets, drives = [], []
    period = 1.0 / robot["control"]["rate_hz"]
    for b, iface in enumerate(ifaces):
        net = canopen.Network()
        net.connect(interface="socketcan", channel=iface)
        nets.append(net)
        on_bus = []
        for c in robot["cables"]:
            w = c["winch"]
            if w["bus"] != b:
                continue
            cpm = w["encoder_counts_per_rev"] * w["gear_ratio"] / (2 * math.pi * w["drum_radius_m"])
            length = math.dist(c["base"], (x + c["platform"][0], y + c["platform"][1], z + c["platform"][2]))
            name = f"{iface}:{w['node']}"
            cfg = {"cpm": cpm, "vmax": w["max_speed_mps"] * cpm, "amax": w["max_accel_mps2"] * cpm,
                   "abort": aborts.get(name), "readback_differs": name in args.readback_differs}
            d = Drive(args, iface, w["node"], length * cpm, cfg)
            net.add_node(d.node)
            on_bus.append(d)
            drives.append(d)
        def on_sync(can_id, data, ts, on_bus=on_bus):
            for d in on_bus:
                d.on_sync(period)
        def on_nmt(can_id, data, ts, on_bus=on_bus):
            for d in on_bus:
                if data[1] in (0, d.id):
                    d.on_nmt(data[0])
        net.subscribe(0x80, on_sync)
        net.subscribe(0, on_nmt)  # after each NmtSlave's own handler
    # the consumer listens to every heartbeat id; which one counts is 0x1016:1's
    for net, d in ((n, d) for n in nets for d in drives if d.node.network is n):
        for i in range(1, 128):
            if i != d.id:
                net.subscribe(0x700 + i, d.on_heartbeat)
    # every code path once before the master starts (in the VM the library's modules come
    # over 9p: a first use later would stall the drive mid-cycle)
    for d in drives:
        d.node.rpdo.read()
        d.node.tpdo.read()
        d.statusword()
        d.node.sdo.upload(0x1018, 1)
    # boot-up: INITIALISING -> PRE-OPERATIONAL, boot-up message
    for d in drives:
        d.node.nmt.send_command(0x81)
        d.node.nmt.send_command(0x80)
    print(f"drives: ready, {len(drives)} drives on {','.join(ifaces)} (factory mapping {args.factory})", flush=True)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *a: stop.set())
    signal.signal(signal.SIGINT, lambda *a: stop.set())
    # the heartbeat consumers also run without SYNC (a dead master sends none)
    end = time.monotonic() + args.duration
    while not stop.wait(0.01) and time.monotonic() < end:
        for d in drives:
            with d.lock:
                d.check_heartbeat()
    for d in drives:
        print(d.summary(), flush=True)
    for net in nets:
        net.disconnect()


if __name__ == "__main__":
    main()
