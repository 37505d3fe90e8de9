#!/usr/bin/env python3
"""Which model variants give a quasi-periodic Fig. 8 and period-3 windows in
Fig. 10 (issue 18)? Runs the release binary over the variants and prints
Markdown tables (docs/reproduction.md, "Figs. 8 and 10, looked into").

    cargo build --release
    python3 tools/explore_fig8_fig10.py [--bin target/release/frictionlab] > explore.md

Fig. 8: the caption's set over Table 1's window (τ 4000–11000), the kind
of motion from the spectrum with its uncertainty (`lyapunov`, three nearby
states) and the section's repeat count (`poincare`, τ 4000–7000, points
equal to 1e-6). Fig. 10: α1 from 2.72 to 4.32 in steps of 0.01, transient
1000 and 10 000 time units recorded per value (the caption records 50 000;
a period needs far fewer), each value's period the smallest p ≤ 16 with the
last half of its section points repeating to 1e-4.

Nothing is fitted: every variant is a reading of the captions (contact,
conventions, the β1 rule, law, initial state, sweep direction).
"""

import argparse
import csv
import io
import itertools
import json
import os
import subprocess
import sys
import tempfile

FIG8 = dict(alpha1=2.874, alpha2=1.111, beta2=0.412, beta3=2.472, gamma1=0.035,
            gamma2=0.141, vb=0.1, mu0=0.28)
FIG2 = dict(alpha2=1.159, beta2=0.577, beta3=1.825, gamma1=0.203, gamma2=0.813,
            vb=0.6, mu0=0.7, mud=0.18)


def params(d):
    out = []
    for k, v in d.items():
        out += ["--param", f"{k}={v}"]
    return out


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        return None, r.stderr.strip().splitlines()[-1] if r.stderr else "failed"
    return r.stdout, None


def repeat_count(points, tol):
    tail = points[len(points) // 2:]
    for p in range(1, 17):
        if len(tail) <= 2 * p:
            return None
        if all(max(abs(a - b) for a, b in zip(tail[i], tail[i + p])) <= tol
               for i in range(len(tail) - p)):
            return p
    return None


def fig8(binary, tmp):
    rows = []
    x0s = {"0,0,0,0 (caption)": "0,0,0,0", "0,-0.1,0,-0.1": "0,-0.1,0,-0.1",
           "0,0.1,0,0": "0,0.1,0,0"}
    for contact, conv, beta1, (x0_name, x0) in itertools.product(
            ["unilateral", "bilateral"], ["derived", "printed"],
            ["α1 + 1", "α1"], x0s.items()):
        p = dict(FIG8)
        if beta1 == "α1":
            p["beta1"] = FIG8["alpha1"]
            if conv == "printed":
                continue  # the printed form has no β1
        flags = params(p) + ["--law", "mu1", "--contact", contact,
                             "--conventions", conv, f"--x0={x0}",
                             "--rtol", "1e-10", "--atol", "1e-13"]
        out, err = run([binary, "lyapunov", *flags, "--transient", "4000",
                        "--t-end", "11000", "--json"])
        if err:
            rows.append((contact, conv, beta1, x0_name, "-", "-", f"fails: {err}"))
            continue
        v = json.loads(out)
        c = v["confidence"]
        exps = ", ".join(
            f"{l:+.4f} ± {u:.4f}" if isinstance(l, float) else "−∞"
            for l, u in zip(v["exponents"], c["uncertainty"]))
        sec = os.path.join(tmp, "s.csv")
        run([binary, "poincare", *flags, "--t-start", "4000", "--t-end", "7000",
             "--out", sec])
        with open(sec) as f:
            pts = [[float(r[k]) for k in ("x1", "x2", "y1", "y2")]
                   for r in csv.DictReader(f)]
        p = repeat_count(pts, 1e-6)
        rows.append((contact, conv, beta1, x0_name, exps,
                     f"{p}" if p else f"none ({len(pts)} points)", c["kind"]))
    print("| contact | conventions | β1 | x0 | λ ± u | section repeats after | kind |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")


def runs_of(values, periods):
    out = []
    for v, p in zip(values, periods):
        if out and out[-1][2] == p:
            out[-1][1] = v
            out[-1][3] += 1
        else:
            out.append([v, v, p, 1])
    return out


def fig10(binary, tmp):
    rows = []
    x0s = {"0,0.6,0,0 (caption)": "0,0.6,0,0", "0,0,0,0": "0,0,0,0",
           "0,-0.1,0,-0.1": "0,-0.1,0,-0.1"}
    sweeps = [("restart", x, "2.72", "4.32") for x in x0s] + [
        ("continue ↑", "0,0.6,0,0 (caption)", "2.72", "4.32"),
        ("continue ↓", "0,0.6,0,0 (caption)", "4.32", "2.72")]
    for contact, conv, beta1, law in itertools.product(
            ["unilateral", "bilateral"], ["derived", "printed"],
            ["α1 + 1", "4 (fixed)"], ["mu1", "mu2"]):
        if conv == "printed" and beta1 != "α1 + 1":
            continue  # the printed form has no β1
        for mode, x0_name, lo, hi in sweeps:
            p = dict(FIG2)
            if beta1 != "α1 + 1":
                p["beta1"] = 4.0
            out = os.path.join(tmp, "b.csv")
            _, err = run([binary, "bifurcation", *params(p), "--law", law,
                          "--contact", contact, "--conventions", conv,
                          f"--x0={x0s[x0_name]}", "--sweep", "alpha1",
                          "--from", lo, "--to", hi, "--steps", "160",
                          "--mode", mode.split()[0], "--transient", "1000",
                          "--record", "10000", "--max-points", "0",
                          "--out", out])
            if err:
                rows.append((contact, conv, beta1, law, mode, x0_name,
                             f"fails: {err}", "-", "-"))
                continue
            by_value = {}
            order = []
            with open(out) as f:
                for r in csv.DictReader(f):
                    v = float(r["value"])
                    if v not in by_value:
                        by_value[v] = []
                        order.append(v)
                    if r["status"] == "ok":
                        by_value[v].append([float(r[k]) for k in ("x1", "x2", "y1", "y2")])
            periods = [repeat_count(by_value[v], 1e-4) if by_value[v] else "failed"
                       for v in order]
            runs = runs_of(order, periods)
            text = "; ".join(
                f"{'P' + str(p) if isinstance(p, int) else ('aperiodic' if p is None else p)} "
                f"{a:.2f}–{b:.2f}" for a, b, p, n in runs if n >= 2) or "-"
            p3 = [v for v, p in zip(order, periods) if p == 3]
            near = lambda c: any(abs(v - c) <= 0.1 for v in p3)
            rows.append((contact, conv, beta1, law, mode, x0_name, text,
                         "yes" if near(3.1) else "no", "yes" if near(4.0) else "no"))
            print(f"fig10 {rows[-1]}", file=sys.stderr)
    print("| contact | conventions | β1 | law | sweep | x0 | periods (runs of ≥ 2 values) "
          "| P3 near 3.1 | P3 near 4.0 |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/release/frictionlab")
    ap.add_argument("--only", choices=["fig8", "fig10"])
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if a.only in (None, "fig8"):
            print("### Fig. 8\n")
            fig8(a.bin, tmp)
            print()
        if a.only in (None, "fig10"):
            print("### Fig. 10\n")
            fig10(a.bin, tmp)


if __name__ == "__main__":
    main()
