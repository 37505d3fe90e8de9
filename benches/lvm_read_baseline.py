#!/usr/bin/env python3
"""Python baseline for benches/lvm.rs: times lvm_read.read on the 1-hour,
2-channel, 1 kHz LVM file (3.6 million rows), best of --repeat runs.

By default it reads the file that `cargo bench --bench lvm` wrote,
$TMPDIR/frictionlab-bench/lvm_1h_2ch_1khz.lvm; if that file is missing it
writes it with the bench's generator (integer arithmetic only, so the bytes
are the same; the SHA-256 printed lets you compare). lvm_read caches what it
reads in a .pkl beside the file unless told not to: every run here passes
read_from_pickle=False, dump_file=False, so each run parses the text.

    pip install lvm_read
    cargo bench --bench lvm
    python3 benches/lvm_read_baseline.py --repeat 3
    python3 benches/lvm_read_baseline.py --file other.lvm
"""
import argparse
import hashlib
import os
import tempfile
import time

import lvm_read

ROWS = 3_600_000
MASK = (1 << 64) - 1


def default_file():
    return os.path.join(tempfile.gettempdir(), "frictionlab-bench", "lvm_1h_2ch_1khz.lvm")


def micro(m):
    """`m` millionths as LabVIEW's %.6f writes them."""
    sign = "-" if m < 0 else ""
    m = abs(m)
    return f"{sign}{m // 1_000_000}.{m % 1_000_000:06d}"


def generate(path):
    """The generator of benches/lvm.rs, line for line."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    partial = path + ".partial"
    with open(partial, "w", newline="\n") as f:
        f.write(
            "LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n"
            "Decimal_Separator\t.\nMulti_Headings\tNo\nX_Columns\tNo\nTime_Pref\tAbsolute\n"
            "Operator\tfrictionlab\nDate\t2024/05/17\nTime\t10:00:00.000000\n"
            "***End_of_Header***\t\n\t\n"
        )
        f.write(
            "Channels\t2\t\t\nSamples\t3600000\t3600000\t\nDate\t2024/05/17\t2024/05/17\t\n"
            "Time\t10:00:00.000000\t10:00:00.000000\t\nY_Unit_Label\tN\tm/s\t\n"
            "X_Dimension\tTime\tTime\t\nX0\t0.0000000000000000E+0\t0.0000000000000000E+0\t\n"
            "Delta_X\t0.001000\t0.001000\t\n***End_of_Header***\t\t\t\n"
            "X_Value\tfriction force\tbelt speed\tComment\n"
        )
        state = 0x9E3779B97F4A7C15
        rows = []
        for i in range(ROWS):
            state ^= (state << 13) & MASK
            state ^= state >> 7
            state ^= (state << 17) & MASK
            noise_force = (state >> 40) % 2001 - 1000
            noise_speed = (state >> 20) % 2001 - 1000
            phase = i % 4000
            triangle = phase if phase < 2000 else 4000 - phase
            force = 52_530 + triangle + noise_force
            speed = (i % 10_000) * 50 - 250_000 + noise_speed
            rows.append(f"\t{micro(force)}\t{micro(speed)}\n")
            if len(rows) == 100_000:
                f.write("".join(rows))
                rows.clear()
        f.write("".join(rows))
    os.replace(partial, path)


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--file", default=None, help="LVM file to read (default: the bench's)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    path = args.file or default_file()
    if not os.path.exists(path):
        if args.file:
            raise SystemExit(f"{path}: no such file")
        print(f"writing {path}")
        generate(path)
    print(f"{path}: {os.path.getsize(path)} bytes, sha256 {sha256(path)}")
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        lvm = lvm_read.read(path, read_from_pickle=False, dump_file=False)
        times.append(time.perf_counter() - t0)
    data = lvm[0]["data"]
    print(f"lvm_read {lvm_read.__version__}: {data.shape[0]} rows x {data.shape[1]} channels")
    print(
        f"lvm_read.read: best {min(times):.3f} s, median {sorted(times)[len(times) // 2]:.3f} s "
        f"over {args.repeat}"
    )


if __name__ == "__main__":
    main()
