#!/usr/bin/env python3
"""Reference velocity steps of rate-and-state friction on a quasi-static
spring-slider, from SciPy's solve_ivp (Radau, rtol 1e-12), for
tests/rsf.rs. Run once and commit the output:

    python3 tools/gen_rsf_fixtures.py fixtures/scipy/rsf/velocity_steps.json

Written independently of frictionlab's formulation: the unknowns are the
friction mu and the states theta_i themselves (frictionlab integrates
ln(v0*theta/Dc)), the speed from the classic law solved for v,

    mu = mu0 + a ln(v/v0) + sum b_i ln(v0 theta_i / Dc_i)
    dmu/dt = k (v_lp - v)
    dtheta_i/dt = 1 - v theta_i / Dc_i                  (ageing)
    dtheta_i/dt = -(v theta_i / Dc_i) ln(v theta_i / Dc_i)  (slip)

from steady sliding at v1, the load point stepping to v2 at t = 0.
"""
import json
import sys
from pathlib import Path

import numpy as np
import scipy
from scipy.integrate import solve_ivp

CASES = []
for law in ["ageing", "slip"]:
    CASES.append(dict(name=f"{law}-one-state", law=law, mu0=0.6, a=0.01, v0=1e-6,
                      states=[[0.015, 10e-6]], k=1e3, v1=1e-6, v2=10e-6, slip=100 * 10e-6))
    CASES.append(dict(name=f"{law}-two-states", law=law, mu0=0.6, a=0.011, v0=1e-6,
                      states=[[0.009, 5e-6], [0.006, 40e-6]], k=2e3, v1=3e-6, v2=30e-6,
                      slip=400e-6))
    CASES.append(dict(name=f"{law}-step-down", law=law, mu0=0.7, a=0.005, v0=1e-6,
                      states=[[0.004, 20e-6]], k=300.0, v1=10e-6, v2=1e-6, slip=200e-6))


def run(c):
    a, mu0, v0, k = c["a"], c["mu0"], c["v0"], c["k"]
    b = np.array([s[0] for s in c["states"]])
    dc = np.array([s[1] for s in c["states"]])

    def speed(mu, theta):
        return v0 * np.exp((mu - mu0 - np.sum(b * np.log(v0 * theta / dc))) / a)

    def rhs(t, y):
        mu, theta = y[0], y[1:]
        v = speed(mu, theta)
        if c["law"] == "ageing":
            dth = 1.0 - v * theta / dc
        else:
            x = v * theta / dc
            dth = -x * np.log(x)
        return np.concatenate([[k * (c["v2"] - v)], dth])

    v1 = c["v1"]
    theta0 = dc / v1
    mu_start = mu0 + (a - b.sum()) * np.log(v1 / v0)
    t_end = c["slip"] / c["v2"]
    t = np.linspace(0.0, t_end, 201)
    sol = solve_ivp(rhs, (0.0, t_end), np.concatenate([[mu_start], theta0]),
                    method="Radau", t_eval=t, rtol=1e-12, atol=1e-16 * np.ones(1 + len(b)) + 1e-14)
    assert sol.success, sol.message
    return dict(case=c, t_s=t.tolist(), mu=sol.y[0].tolist(),
                theta_s=[row.tolist() for row in sol.y[1:]])


def main():
    out = Path(sys.argv[1])
    out.parent.mkdir(parents=True, exist_ok=True)
    data = dict(scipy=scipy.__version__, method="solve_ivp Radau rtol 1e-12",
                runs=[run(c) for c in CASES])
    out.write_text(json.dumps(data, indent=1))
    print("wrote", out, len(data["runs"]), "runs")


if __name__ == "__main__":
    main()
