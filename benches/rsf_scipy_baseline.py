#!/usr/bin/env python3
"""SciPy's time for the velocity step of benches/rsf.rs: solve_ivp (LSODA,
rtol 1e-10, atol 1e-12) on the quasi-static spring-slider with the ageing
law, a = 0.01, b = 0.015, Dc = 10 um, k/N = 1e3 /m, 1 -> 10 um/s, 100 Dc
after the step, 1001 and 101 samples. Prints the best of 5 runs.

    python3 benches/rsf_scipy_baseline.py
"""
import time

import numpy as np
from scipy.integrate import solve_ivp

a, b, dc, mu0, v0, k, v1, v2 = 0.01, 0.015, 10e-6, 0.6, 1e-6, 1e3, 1e-6, 10e-6


def rhs(t, y):
    mu, theta = y
    v = v0 * np.exp((mu - mu0 - b * np.log(v0 * theta / dc)) / a)
    return [k * (v2 - v), 1.0 - v * theta / dc]


y0 = [mu0 + (a - b) * np.log(v1 / v0), dc / v1]
for samples in [1001, 101]:
    t = np.linspace(0.0, 100.0, samples)
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        sol = solve_ivp(rhs, (0.0, 100.0), y0, method="LSODA", t_eval=t, rtol=1e-10, atol=1e-12)
        best = min(best, time.perf_counter() - start)
        assert sol.success
    print(f"LSODA rtol 1e-10, {samples} samples: best of 5 {best * 1e3:.2f} ms, "
          f"{sol.nfev} evaluations, final mu {sol.y[0][-1]:.12f}")
