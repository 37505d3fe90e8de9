#!/usr/bin/env python3
"""Produce the SciPy reference values that tests/condition.rs compares against.

Run once (SciPy >= 1.17) and commit the output:

    python3 tools/gen_signal_fixtures.py fixtures/scipy/signal

Writes designs.json (elliptic designs of every band type, orders 1-12, with
zeros, poles, gain, second-order sections and the frequency response),
filtfilt.json (sosfilt_zi and sosfiltfilt on a noisy signal, several
designs and pad lengths) and ellipord.json (minimum orders).
"""
import json
import sys
from pathlib import Path

import numpy as np
import scipy
from scipy import signal

FS = 1000.0
PAIRS = [(0.1, 60.0), (1.0, 40.0), (0.5, 80.0), (3.0, 30.0)]
CUTOFFS = {
    "lowpass": [[50.0], [200.0]],
    "highpass": [[100.0], [300.0]],
    "bandpass": [[80.0, 160.0], [150.0, 350.0]],
    "bandstop": [[60.0, 140.0], [200.0, 400.0]],
}


def cplx(values):
    return [[float(v.real), float(v.imag)] for v in np.atleast_1d(values)]


def design(order, rp, rs, cutoff, band, fs):
    wn = cutoff[0] if len(cutoff) == 1 else cutoff
    z, p, k = signal.ellip(order, rp, rs, wn, btype=band, fs=fs, output="zpk")
    sos = signal.ellip(order, rp, rs, wn, btype=band, fs=fs, output="sos")
    edges = list(cutoff)
    freqs = np.unique(np.concatenate([np.linspace(0.0, fs / 2, 33), edges]))
    _, h = signal.sosfreqz(sos, worN=freqs, fs=fs)
    return {
        "order": order,
        "ripple_db": rp,
        "attenuation_db": rs,
        "cutoff_hz": cutoff,
        "band": band,
        "sample_rate_hz": fs,
        "zeros": cplx(z),
        "poles": cplx(p),
        "gain": float(k),
        "sos": sos.tolist(),
        "zi": signal.sosfilt_zi(sos).tolist(),
        "response_hz": freqs.tolist(),
        "response": cplx(h),
    }


def designs():
    out = []
    for band, cutoffs in CUTOFFS.items():
        for order in range(1, 13):
            for which in range(2):
                rp, rs = PAIRS[(order + 2 * which) % len(PAIRS)]
                out.append(design(order, rp, rs, cutoffs[which], band, FS))
    return out


def filtfilt():
    rng = np.random.default_rng(20261212)
    n = 2000
    t = np.arange(n) / FS
    x = (
        0.8 * np.sin(2 * np.pi * 3.0 * t)
        + 0.3 * np.sin(2 * np.pi * 120.0 * t)
        + np.cumsum(rng.normal(0.0, 0.02, n))
        + rng.normal(0.0, 0.1, n)
    )
    cases = []
    specs = [
        (8, 0.1, 60.0, [40.0], "lowpass"),
        (6, 0.1, 60.0, [5.0], "lowpass"),
        (3, 1.0, 40.0, [100.0], "lowpass"),
        (5, 1.0, 50.0, [20.0], "highpass"),
        (4, 0.5, 60.0, [50.0, 150.0], "bandpass"),
        (3, 0.5, 50.0, [100.0, 200.0], "bandstop"),
    ]
    for order, rp, rs, cutoff, band in specs:
        wn = cutoff[0] if len(cutoff) == 1 else cutoff
        sos = signal.ellip(order, rp, rs, wn, btype=band, fs=FS, output="sos")
        for padlen in [None, 0, 200]:
            y = signal.sosfiltfilt(sos, x, padlen=padlen)
            cases.append(
                {
                    "order": order,
                    "ripple_db": rp,
                    "attenuation_db": rs,
                    "cutoff_hz": cutoff,
                    "band": band,
                    "sample_rate_hz": FS,
                    "padlen": padlen,
                    "y": y.tolist(),
                }
            )
    causal = signal.sosfilt(signal.ellip(8, 0.1, 60.0, 40.0, fs=FS, output="sos"), x)
    return {"x": x.tolist(), "cases": cases, "sosfilt_n8_fc40": causal.tolist()}


def ellipord():
    cases = []
    args = [
        (40.0, 60.0, 0.1, 60.0, 1000.0),
        (50.0, 60.0, 0.1, 60.0, 1000.0),
        (20.0, 30.0, 0.5, 80.0, 10000.0),
        (100.0, 150.0, 1.0, 40.0, 2000.0),
        (5.0, 8.0, 0.01, 100.0, 1000.0),
        (300.0, 200.0, 0.5, 60.0, 1000.0),
        (120.0, 100.0, 1.0, 70.0, 1000.0),
        ([100.0, 200.0], [80.0, 230.0], 0.5, 60.0, 1000.0),
        ([50.0, 60.0], [40.0, 75.0], 0.1, 50.0, 1000.0),
        ([80.0, 240.0], [100.0, 200.0], 0.5, 60.0, 1000.0),
        ([40.0, 300.0], [60.0, 250.0], 1.0, 40.0, 1000.0),
        (0.2, 0.3, 3.0, 30.0, None),
        ([0.2, 0.5], [0.1, 0.6], 1.0, 45.0, None),
    ]
    for wp, ws, gpass, gstop, fs in args:
        n, wn = signal.ellipord(wp, ws, gpass, gstop, fs=fs)
        cases.append(
            {
                "passband": np.atleast_1d(wp).tolist(),
                "stopband": np.atleast_1d(ws).tolist(),
                "ripple_db": gpass,
                "attenuation_db": gstop,
                "sample_rate_hz": fs,
                "order": int(n),
                "natural": np.atleast_1d(wn).tolist(),
            }
        )
    return cases


def main():
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "fixtures/scipy/signal")
    out.mkdir(parents=True, exist_ok=True)
    meta = {"scipy": scipy.__version__, "numpy": np.__version__}
    for name, value in [
        ("designs", designs()),
        ("filtfilt", filtfilt()),
        ("ellipord", ellipord()),
    ]:
        (out / f"{name}.json").write_text(json.dumps({"made_with": meta, "data": value}))


if __name__ == "__main__":
    main()
