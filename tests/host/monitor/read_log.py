#!/usr/bin/env python3
"""Print endless-fw telemetry from an LCM log file (written by lcm-logger) with the
Python types that lcm-gen generates at build time; no LCM Python module is needed.

    PYTHONPATH=build/release/common/lcmtypes/generated/python \
        python3 tests/host/monitor/read_log.py run.lcm [CHANNEL]
"""
import struct
import sys

from endless import telemetry_t

LOG_SYNC = 0xEDA1DA01


def lcm_log_events(path):
    """Yield (event number, receive utime [us], channel, data) of each event of an LCM log:
    sync word, event number, timestamp, channel length, data length (big-endian), channel,
    data."""
    with open(path, "rb") as f:
        while True:
            header = f.read(28)
            if not header:
                return
            if len(header) < 28:
                raise ValueError(f"{path}: truncated event header")
            sync, number, utime, chan_len, data_len = struct.unpack(">Iqqii", header)
            if sync != LOG_SYNC:
                raise ValueError(f"{path}: bad sync word at event {number}")
            channel = f.read(chan_len).decode("utf-8")
            data = f.read(data_len)
            if len(data) != data_len:
                raise ValueError(f"{path}: truncated event {number}")
            yield number, utime, channel, data


def main():
    path = sys.argv[1]
    channel = sys.argv[2] if len(sys.argv) > 2 else "ENDLESS_TELEMETRY"
    for number, recv_utime, ch, data in lcm_log_events(path):
        if ch != channel:
            continue
        try:
            t = telemetry_t.decode(data)
        except (ValueError, struct.error) as e:  # wrong fingerprint or truncated
            print(f"event {number}: not a telemetry_t ({e})")
            continue
        n = t.n_cables
        forces = " ".join(f"{f:.2f}" for f in t.force_n[:n])
        print(f"cycle {t.cycle} state {t.state} t {t.t_traj_s:.3f} s "
              f"latency {(recv_utime - t.utime) / 1000:.1f} ms forces [N] {forces}")


if __name__ == "__main__":
    main()
