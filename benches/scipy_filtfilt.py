#!/usr/bin/env python3
"""SciPy baseline for benches/condition.rs: sosfiltfilt of 10^7 samples
through ellip(8, 0.1, 60, 40, fs=1000, output='sos'), best of --repeat runs.

    python3 benches/scipy_filtfilt.py --repeat 5
"""
import argparse
import time

import numpy as np
from scipy import signal


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    sos = signal.ellip(8, 0.1, 60, 40, fs=1000, output="sos")
    rng = np.random.default_rng(12345)
    x = np.sin(np.arange(args.n) * 2e-3) + 0.1 * (rng.random(args.n) - 0.5)
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        signal.sosfiltfilt(sos, x)
        times.append(time.perf_counter() - t0)
    print(f"sosfiltfilt n={args.n}: best {min(times):.4f} s, median {sorted(times)[len(times)//2]:.4f} s over {args.repeat}")


if __name__ == "__main__":
    main()
