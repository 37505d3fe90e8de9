"""What calling frictionlab from Python costs, measured in one run.

1. ``frictionlab.sosfiltfilt`` against ``scipy.signal.sosfiltfilt`` on
   10^7 samples (an order-6 elliptic low-pass, SciPy's default padding),
   best of 5 each.
2. ``frictionlab.simulate`` of the seed's Fig. 9 set over 20 000 time
   units (rtol 1e-9, atol 1e-12, events counted, nothing kept: the case of
   ``cargo bench --bench simulate``) against the same integration run by
   the command line's release binary (its ``wall_time_s``, the
   integration alone), best of 5 each.

Run on a release install (``pip install ./python``), from the repository
root after ``cargo build --release``:

    python benches/python_bindings.py
"""

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import frictionlab as fl

FIG9 = {
    "alpha1": 4.5,
    "alpha2": 1.739,
    "beta2": 6.766,
    "beta3": 3.333,
    "gamma1": 0.976,
    "gamma2": 3.551,
    "vb": 0.689,
    "mu0": 2.9,
}
X0 = [0.0, -0.1, 0.0, -0.1]


def best(f, repeat=5):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def main():
    x = np.random.default_rng(1).standard_normal(10_000_000).cumsum()
    sos = fl.ellip(6, 0.1, 60, 0.04, output="sos")
    ours = best(lambda: fl.sosfiltfilt(sos, x))
    try:
        import scipy.signal as signal

        theirs = best(lambda: signal.sosfiltfilt(sos, x))
        print(f"sosfiltfilt, 1e7 samples: frictionlab {ours:.3f} s, SciPy {theirs:.3f} s, ratio {theirs / ours:.2f}x")
    except ImportError:
        print(f"sosfiltfilt, 1e7 samples: frictionlab {ours:.3f} s (SciPy not installed)")

    def sim():
        return fl.simulate(FIG9, x0=X0, t_end=20000, rtol=1e-9, atol=1e-12, trajectory=False, events=False)

    py = best(sim)
    inner = min(sim().summary["wall_time_s"] for _ in range(5))
    print(f"simulate Fig. 9, 20000 time units: Python call {py:.4f} s, its integration {inner:.4f} s")
    binary = Path("target/release/frictionlab")
    if binary.exists():
        args = [str(binary), "simulate", "--t-end", "20000", "--rtol", "1e-9", "--atol", "1e-12", "--json", "--x0", "0,-0.1,0,-0.1"]
        for k, v in FIG9.items():
            args += ["--param", f"{k}={v}"]
        cli = min(json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)["wall_time_s"] for _ in range(5))
        print(f"  the command line's integration {cli:.4f} s: Python / Rust = {py / cli:.3f}")
    else:
        print("  (no target/release/frictionlab: build it for the command line's figure)", file=sys.stderr)


if __name__ == "__main__":
    main()
