#!/usr/bin/env python3
"""High-precision elliptic prototypes (mpmath, 40 digits), an independent
reference for src/condition/elliptic.rs: zeros, poles and gain of the
analog low-pass prototype with passband edge 1 rad/s, from the defining
formulas (degree equation by the nome, sn/cn/dn, the incomplete integral
for the inverse of sc). Run once and commit:

    python3 tools/gen_prototype_fixture.py > fixtures/mpmath/elliptic_prototype.json
"""
import json

import mpmath as mp
from scipy import signal

mp.mp.dps = 40

CASES = [(2, 0.5, 40), (3, 0.1, 60), (4, 1, 40), (5, 0.05, 80), (6, 0.1, 60),
         (7, 3, 30), (8, 0.5, 80), (9, 1, 50), (11, 3, 30), (12, 0.1, 60),
         (16, 0.5, 100), (20, 1, 120)]


def prototype(n, rp, rs):
    rp, rs = mp.mpf(rp), mp.mpf(rs)
    eps_sq = mp.power(10, rp / 10) - 1
    eps = mp.sqrt(eps_sq)
    if n == 1:
        p = -1 / eps
        return [], [mp.mpc(p, 0)], -p
    m1 = eps_sq / (mp.power(10, rs / 10) - 1)
    q1 = mp.exp(-mp.pi * mp.ellipk(1 - m1) / mp.ellipk(m1))
    q = mp.power(q1, mp.mpf(1) / n)
    m = mp.kfrom(q=q) ** 2
    capk = mp.ellipk(m)
    r = mp.ellipf(mp.atan(1 / eps), 1 - m1)
    v0 = capk * r / (n * mp.ellipk(m1))
    sv, cv, dv = (mp.ellipfun(f, v0, m=1 - m) for f in ("sn", "cn", "dn"))
    zeros, poles = [], []
    for j in range(1 - n % 2, n, 2):
        u = j * capk / n
        s, c, d = (mp.ellipfun(f, u, m=m) for f in ("sn", "cn", "dn"))
        if j:
            zeros.append(mp.mpc(0, 1 / (mp.sqrt(m) * s)))
        den = 1 - (d * sv) ** 2
        poles.append(mp.mpc(-(c * d * sv * cv) / den, -(s * dv) / den))
    zeros = zeros + [z.conjugate() for z in zeros]
    poles = poles + [p.conjugate() for p in poles if abs(p.imag) > mp.mpf(10) ** -30]
    gain = mp.re(mp.fprod(-p for p in poles) / mp.fprod(-z for z in zeros))
    if n % 2 == 0:
        gain /= mp.sqrt(1 + eps_sq)
    return zeros, poles, gain


def main():
    out = []
    for n, rp, rs in CASES:
        z, p, k = prototype(n, rp, rs)
        sz, sp, sk = signal.ellipap(n, rp, rs)
        out.append({
            "order": n, "ripple_db": rp, "attenuation_db": rs,
            "zeros": [[float(v.real), float(v.imag)] for v in z],
            "poles": [[float(v.real), float(v.imag)] for v in p],
            "gain": float(k),
            "scipy_poles": [[float(v.real), float(v.imag)] for v in sp],
            "scipy_gain": float(sk),
        })
    print(json.dumps({"made_with": {"mpmath": mp.__version__, "dps": 40}, "data": out}))


if __name__ == "__main__":
    main()
