#!/usr/bin/env python3
"""The generated Python types decode an LCM log to the same values as the C++ monitor:
every telemetry message of LOG is compared, field by field, with the row of CSV (written by
`endless monitor --log LOG --csv CSV`). Exit 0 when all agree, 1 otherwise."""
import csv
import struct
import sys

from endless import telemetry_t
from read_log import lcm_log_events

SUFFIX = {"position_cmd_m": "xyz", "position_est_m": "xyz",
          "rpy_cmd_rad": ["roll", "pitch", "yaw"], "rpy_est_rad": ["roll", "pitch", "yaw"]}
# float fields: the CSV has 9 significant digits, which round-trip through float32
FLOAT32 = {"length_cmd_m", "length_meas_m", "cable_speed_mps", "force_n", "f_min_n", "f_max_n"}


def as_f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def main():
    log, csv_path = sys.argv[1], sys.argv[2]
    decoded, malformed = [], 0
    for _, recv_utime, ch, data in lcm_log_events(log):
        if ch != "ENDLESS_TELEMETRY":
            continue
        try:
            decoded.append((recv_utime, telemetry_t.decode(data)))
        except (ValueError, struct.error):
            malformed += 1
    rows = list(csv.DictReader(open(csv_path)))
    errors = []
    if len(rows) != len(decoded):
        errors.append(f"{len(decoded)} decoded, {len(rows)} CSV rows")
    checked = 0
    for (recv, t), row in zip(decoded, rows):
        if int(row["recv_utime"]) != recv:
            errors.append(f"cycle {t.cycle}: recv_utime")
        for name in telemetry_t.__slots__:
            value = getattr(t, name)
            if isinstance(value, (list, tuple)):
                if name in SUFFIX:
                    cols = [f"{name}_{s}" for s in SUFFIX[name]]
                else:
                    cols = [f"{name}_{i + 1}" for i in range(t.n_cables)]
                pairs = zip(cols, value)
            else:
                pairs = [(name, value)]
            for col, v in pairs:
                text = row[col]
                if isinstance(v, int):
                    ok = int(text) == v
                elif name in FLOAT32:
                    ok = as_f32(float(text)) == v
                else:
                    ok = float(text) == v  # doubles: 17 significant digits, exact
                checked += 1
                if not ok:
                    errors.append(f"cycle {t.cycle}: {col}: python {v!r}, CSV {text}")
    for e in errors[:10]:
        print("mismatch:", e)
    print(f"check_python: {len(decoded)} messages, {checked} values compared, {malformed} malformed skipped, "
          f"{len(errors)} mismatches")
    return 0 if not errors and checked > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
