#!/usr/bin/env python3
"""Reference solutions of second-order total-variation denoising, from
SciPy's bounded-variable least squares, for src/condition/tv/tests.rs.
Run once and commit the output:

    python3 tools/gen_tv_fixtures.py fixtures/scipy/tv/denoise.json

Written independently of frictionlab's interior point: the dual problem

    z = argmin ||d - L^T z||^2  subject to  -lam <= z_i <= lam,
    (L x)_i = x_i/4 - x_{i+1}/2 + x_{i+2}/4,  x = d - L^T z,

is handed to scipy.optimize.lsq_linear with method="bvls" (Stark &
Parker's active-set algorithm, exact up to rounding) on the dense n x (n-2)
matrix L^T. Each case records the reference's own duality gap and KKT
residuals, the accuracy the comparison can ask for.
"""
import json
import sys
from pathlib import Path

import numpy as np
import scipy
from scipy.optimize import lsq_linear


def second_difference(n):
    L = np.zeros((n - 2, n))
    for i in range(n - 2):
        L[i, i:i + 3] = [0.25, -0.5, 0.25]
    return L


def kinked(n, kinks, slopes, sigma, rng):
    """A continuous piecewise-linear signal with the given slopes between
    the kinks, plus white noise."""
    t = np.arange(n, dtype=float)
    edges = [0] + list(kinks) + [n]
    clean = np.zeros(n)
    level = 1.0
    for (a, b), s in zip(zip(edges[:-1], edges[1:]), slopes):
        clean[a:b] = level + s * (t[a:b] - a)
        level = level + s * (b - a)
    return clean + sigma * rng.standard_normal(n)


def solve(d, lam):
    n = len(d)
    L = second_difference(n)
    res = lsq_linear(L.T, d, bounds=(-lam, lam), method="bvls", tol=1e-15,
                     max_iter=100 * n)
    z = np.clip(res.x, -lam, lam)
    x = d - L.T @ z
    lx = L @ x
    pobj = 0.5 * np.sum((x - d) ** 2) + lam * np.sum(np.abs(lx))
    gap = float(np.sum(lam * np.abs(lx) - z * lx))
    # Complementarity: z_i = lam sign((Lx)_i) wherever (Lx)_i != 0.
    moving = np.abs(lx) > 1e-12 * np.abs(d).max()
    kkt = float(np.max(np.abs(z[moving] - lam * np.sign(lx[moving])), initial=0.0))
    return dict(lam=lam, x=x.tolist(), z=z.tolist(), objective=float(pobj),
                gap=gap, relative_gap=gap / pobj, kkt_sign_residual=kkt,
                status=int(res.status), kinks=int(np.sum(moving)))


def main():
    out = Path(sys.argv[1])
    rng = np.random.default_rng(20190415)
    cases = []
    d = kinked(300, [80, 170, 240], [0.02, -0.05, 0.01, 0.04], 0.05, rng)
    cases.append(dict(name="three-kinks-noise-0.05", d=d.tolist(),
                      solutions=[solve(d, lam) for lam in (0.3, 3.0, 30.0)]))
    d = np.cumsum(rng.standard_normal(200))
    cases.append(dict(name="random-walk", d=d.tolist(),
                      solutions=[solve(d, lam) for lam in (0.1, 1.0, 10.0)]))
    d = kinked(120, [30, 33, 90], [0.0, -1.0, 0.01, 0.0], 0.01, rng) + 250.0
    cases.append(dict(name="short-slip-on-an-offset", d=d.tolist(),
                      solutions=[solve(d, lam) for lam in (0.05, 0.5)]))
    for c in cases:
        for s in c["solutions"]:
            print(c["name"], s["lam"], "status", s["status"], "rel gap", s["relative_gap"],
                  "kkt", s["kkt_sign_residual"], "kinks", s["kinks"])
    data = dict(scipy=scipy.__version__, numpy=np.__version__,
                method="scipy.optimize.lsq_linear bvls on the dual, tol 1e-15",
                cases=cases)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(data, indent=1))
    print("wrote", out)


if __name__ == "__main__":
    main()
