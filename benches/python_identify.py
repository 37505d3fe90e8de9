#!/usr/bin/env python3
"""The Python chain that `frictionlab identify` replaces, for timing:
lvm_read + scipy.signal (elliptic design, sosfiltfilt) + numpy
(calibration, differences, back-solved forces, stick/slip threshold) +
scipy.optimize.curve_fit (linear T+ branch), on the same recording and
rig as

    frictionlab emulate --rig recordings/rig.toml --duration 3600 --sample-rate-hz 1000 --rest 1 --seed 5 --out /tmp/hour.lvm
    time frictionlab identify /tmp/hour.lvm --rig recordings/rig.toml --tare 1 --out /tmp/hour.json

Run: python3 benches/python_identify.py /tmp/hour.lvm   (pip install lvm_read scipy)
"""
import sys
import time

import lvm_read
import numpy as np
from scipy import optimize, signal

# recordings/rig.toml
M, J, R = 0.40, 3.85e-4, 0.05
K1, K2, K3, N0, BELT = 374.0, 200.0, 294.0, 3.3, 0.0333
LASER_GAIN, HALL_GAIN = 200.0, 20.0
FILTER = dict(N=6, rp=0.1, rs=60.0, Wn=40.0)
TARE_S = 1.0


def main(path):
    t0 = time.perf_counter()
    lvm = lvm_read.read(path, read_from_pickle=False, dump_file=False)
    seg = lvm[0]
    data = seg["data"]
    names = seg["Channel names"]
    laser = data[:, names.index("Laser")]
    hall = data[:, names.index("Hall")]
    dt = float(seg["Delta_X"][0])
    fs = 1.0 / dt
    t_read = time.perf_counter()

    n_tare = int(round(TARE_S / dt))
    x = (laser - laser[:n_tare].mean()) / LASER_GAIN
    phi = (hall - hall[:n_tare].mean()) / HALL_GAIN
    x, phi = x[n_tare:], phi[n_tare:]
    sos = signal.ellip(FILTER["N"], FILTER["rp"], FILTER["rs"], FILTER["Wn"], fs=fs, output="sos")
    sos[0, :3] /= np.prod(sos[:, :3].sum(axis=1) / sos[:, 3:].sum(axis=1))
    xf = signal.sosfiltfilt(sos, x)
    yf = signal.sosfiltfilt(sos, R * phi)
    v = np.gradient(xf, dt)
    a = np.gradient(v, dt)
    friction = M * a + K1 * xf + K2 * (xf + yf)
    v_rel = BELT - v
    near = v_rel[np.abs(v_rel) < 0.25 * BELT]
    sigma = 1.4826 * np.median(np.abs(near - np.median(near)))
    slip = v_rel > max(5 * sigma, 0.002 * BELT)
    # Guard half a cutoff period from each boundary.
    guard = int(np.ceil(0.5 * fs / FILTER["Wn"]))
    edges = np.flatnonzero(np.diff(slip.astype(int)) != 0)
    keep = slip.copy()
    for e in edges:
        keep[max(e - guard + 1, 0): e + guard + 1] = False
    speed, force = np.abs(v_rel[keep]), friction[keep]
    vmax = speed.max()

    def linear(v, ts, tmin):
        return ts - v * (ts - tmin) / vmax

    p, cov = optimize.curve_fit(linear, speed, force, p0=[force.max(), force.min()])
    t_end = time.perf_counter()
    print(f"lvm_read {t_read - t0:.2f} s, conditioning and fit {t_end - t_read:.2f} s, total {t_end - t0:.2f} s")
    print(f"ts {p[0]:.5f} ± {np.sqrt(cov[0, 0]):.2e}, tmin {p[1]:.5f} ± {np.sqrt(cov[1, 1]):.2e}, {len(speed)} points")


if __name__ == "__main__":
    main(sys.argv[1])
