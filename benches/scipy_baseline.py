#!/usr/bin/env python3
"""SciPy baseline / oracle for frictionlab's nondimensional 2-DOF stick-slip model.

Independent implementation used (1) as the speed baseline the Rust simulator is
benchmarked against and (2) as an oracle for event times.  It mirrors
frictionlab's default "derived" convention: the stick force Treq is derived from
the equations of motion (the friction force that keeps dx2/dt = 0), contact is
unilateral (T = 0 while the normal force N <= 0) and the friction law is
mu1(v) = 1 / (1 + gamma1 * v).

State s = (x1, x2, y1, y2), time tau:
    N     = 1 - beta2*y1 - eta2*y2
    Treq  = beta1*x1 + y1 + eta1*(x2 + y2)
    dx1 = x2,  dx2 = (-beta1*x1 - y1 - eta1*(x2 + y2) + T) / alpha1
    dy1 = y2,  dy2 = (-beta3*y1 - x1 - eta12*y2 - eta1*x2) / alpha2
Phases: slip+ (T = +N mu1(vb - x2)), slip- (T = -N mu1(x2 - vb)),
stick (x2 == vb, |Treq| <= N), open (N <= 0, T = 0).  Each phase is integrated
with solve_ivp(DOP853) until a terminal event, then restarted from the event
state in the new phase.  Because solve_ivp only looks for sign changes at step
ends, each event also gets a non-terminal companion at the extrema of its event
function; an extremum on the wrong side (a grazing crossing that fell inside one
step) is located by integrating backwards (disable with --no-graze-check).
The JSON line additionally reports "final_phase".

Usage:
    python3 benches/scipy_baseline.py --case fig9 --t-end 2000 --rtol 1e-9 \
        --atol 1e-12 [--events-out events.csv] [--repeat K]
"""
import argparse
import json
import time

import numpy as np
from scipy.integrate import solve_ivp

CASES = {
    "fig9": dict(alpha1=4.5, alpha2=1.739, beta2=6.766, beta3=3.333,
                 gamma1=0.976, vb=0.689, mu0=2.9),
    "fig6": dict(alpha1=2.4, alpha2=0.927, beta2=2.304, beta3=2.8,
                 gamma1=0.289, vb=0.55, mu0=1.28),
}
X0 = (0.0, -0.1, 0.0, -0.1)
KINDS = ("slip_to_stick", "stick_to_slip", "reversal", "contact_open", "contact_close")
SLIP_P, SLIP_M, STICK, OPEN = "slip+", "slip-", "stick", "open"


def make_model(alpha1, alpha2, beta2, beta3, gamma1, vb, mu0=None, beta1=None,
               eta1=0.0, eta2=0.0, eta12=0.0):
    """Return (rhs per phase, event specs per phase, N(s), Treq(s), vb).

    Every event function is linear in the phase's state vector, g = c + a.s,
    so it is specified as (c, a, direction); its time derivative is a.rhs.
    """
    if beta1 is None:
        beta1 = alpha1 + 1.0  # mu0 only enters through beta2

    def treq(x1, x2, y1, y2):
        return beta1 * x1 + y1 + eta1 * (x2 + y2)

    def normal(s):
        return 1.0 - beta2 * s[2] - eta2 * s[3]

    def dy2(x1, x2, y1, y2):
        return (-beta3 * y1 - x1 - eta12 * y2 - eta1 * x2) / alpha2

    def slip_rhs(sign):
        def rhs(t, s):
            x1, x2, y1, y2 = s
            n = 1.0 - beta2 * y1 - eta2 * y2
            t_fric = sign * n / (1.0 + gamma1 * sign * (vb - x2))  # +-N mu1(|v_rel|)
            return [x2, (t_fric - treq(x1, x2, y1, y2)) / alpha1, y2, dy2(x1, x2, y1, y2)]
        return rhs

    def open_rhs(t, s):  # no contact: T = 0
        x1, x2, y1, y2 = s
        return [x2, -treq(x1, x2, y1, y2) / alpha1, y2, dy2(x1, x2, y1, y2)]

    def stick_rhs(t, s):  # reduced state (x1, y1, y2); x2 == vb
        x1, y1, y2 = s
        return [vb, y2, dy2(x1, vb, y1, y2)]

    rhs = {SLIP_P: slip_rhs(+1.0), SLIP_M: slip_rhs(-1.0), OPEN: open_rhs, STICK: stick_rhs}
    v_rel = (vb, (0.0, -1.0, 0.0, 0.0))           # vb - x2
    n4 = (1.0, (0.0, 0.0, -beta2, -eta2))         # N on the full state
    # Stick state (x1, y1, y2): N - Treq and Treq + N with x2 = vb.
    g_up = (1.0 - eta1 * vb, (-beta1, -beta2 - 1.0, -eta2 - eta1))
    g_lo = (1.0 + eta1 * vb, (beta1, 1.0 - beta2, eta1 - eta2))
    n3 = (1.0, (0.0, -beta2, -eta2))
    # Directions keep v_rel = 0 from firing at the very start of a slip phase
    # (slip+: only v_rel decreasing through 0, slip-: only increasing).
    specs = {
        SLIP_P: [(*v_rel, -1), (*n4, -1)],         # -> stick/reversal, contact open
        SLIP_M: [(*v_rel, +1), (*n4, -1)],
        STICK: [(*g_up, -1), (*g_lo, -1), (*n3, -1)],  # -> slip+, slip-, open
        OPEN: [(*n4, +1)],                         # contact closes
    }
    return rhs, specs, normal, treq, vb


def lin_event(c, a, direction, rhs=None):
    """Terminal event g = c + a.s, or (rhs given) the non-terminal event dg/dt = 0
    at which g has a local extremum on the side it would cross towards."""
    a = np.asarray(a)
    if rhs is None:
        def ev(t, s): return c + a @ s
        ev.terminal, ev.direction = True, direction
    else:
        def ev(t, s): return a @ rhs(t, s)
        ev.terminal, ev.direction = False, -direction  # min for dir -1, max for +1
    return ev


def simulate(params, t_end, rtol, atol, x0=X0, graze_check=True):
    """Integrate phase by phase; return (event list, nfev, stick time, final state, phase)."""
    rhs, specs, normal, treq, vb = make_model(**params)
    opts = dict(method="DOP853", rtol=rtol, atol=atol)
    events = {ph: [lin_event(*sp) for sp in specs[ph]]
              + ([lin_event(*sp, rhs=rhs[ph]) for sp in specs[ph]] if graze_check else [])
              for ph in specs}

    def decide(s):
        """Phase at v_rel == 0 (x2 already set to vb) with contact closed."""
        n, tr = normal(s), treq(*s)
        if tr > n:
            return SLIP_P
        if tr < -n:
            return SLIP_M
        return STICK

    s = list(x0)
    if normal(s) <= 0.0:
        phase = OPEN
    elif vb - s[1] > 0.0:
        phase = SLIP_P
    elif vb - s[1] < 0.0:
        phase = SLIP_M
    else:
        phase = decide(s)

    t, nfev, t_stick, log = 0.0, 0, 0.0, []
    t_last, stalled = 0.0, 0
    while t < t_end:
        y0 = [s[0], s[2], s[3]] if phase == STICK else s
        sol = solve_ivp(rhs[phase], (t, t_end), y0, events=events[phase], **opts)
        nfev += sol.nfev
        if sol.status == -1:
            raise RuntimeError(f"solve_ivp failed at t={t}: {sol.message}")
        k = len(specs[phase])
        # Candidates (time, state, event index); index None means t_end reached.
        cands = [(sol.t[-1], sol.y[:, -1], None)]
        fired = [i for i in range(k) if len(sol.t_events[i])]
        if sol.status == 1 and fired:
            i = min(fired, key=lambda j: sol.t_events[j][0])
            cands = [(sol.t_events[i][0], sol.y_events[i][0], i)]
        if graze_check:
            # solve_ivp only sees sign changes at step ends, so a grazing crossing
            # inside one step is missed.  If g has an extremum on the wrong side,
            # the crossing lies just before it: integrate back to locate it.
            for i, (c, a, d) in enumerate(specs[phase]):
                for te, ye in zip(sol.t_events[k + i], sol.y_events[k + i]):
                    if te - t > 1e-9 and d * (c + np.dot(a, ye)) > 0.0:
                        back = solve_ivp(rhs[phase], (te, t), ye, **opts,
                                         events=[lin_event(c, a, -d)])
                        nfev += back.nfev
                        if not len(back.t_events[0]):
                            raise RuntimeError(f"graze refinement failed at t={te}")
                        cands.append((back.t_events[0][0], back.y_events[0][0], i))
                        break
        t_new, y, idx = min(cands, key=lambda cand: cand[0])
        y = [float(v) for v in y]
        s = [y[0], vb, y[1], y[2]] if phase == STICK else y
        if phase == STICK:
            t_stick += t_new - t
        t = t_new
        if idx is None:
            break

        # Transition logic.
        kind = None
        if phase in (SLIP_P, SLIP_M):
            if idx == 0:  # v_rel == 0
                s[1] = vb
                new = decide(s)
                kind = ("slip_to_stick" if new == STICK
                        else "reversal" if new != phase else None)
            else:         # N == 0 while slipping
                new, kind = OPEN, "contact_open"
        elif phase == STICK:
            if idx == 2:
                new, kind = OPEN, "contact_open"
            else:
                new, kind = (SLIP_P if idx == 0 else SLIP_M), "stick_to_slip"
        else:             # contact closes
            kind = "contact_close"
            v_rel = vb - s[1]
            new = SLIP_P if v_rel > 0 else SLIP_M if v_rel < 0 else decide(s)
        phase = new
        if kind is not None:
            log.append((t, kind, *s))

        # Guard against event loops without time advancing.
        if t - t_last > 1e-12:
            t_last, stalled = t, 0
        else:
            stalled += 1
            if stalled > 1000:
                raise RuntimeError(f"event loop: >1000 events without progress at t={t}")
    return log, nfev, t_stick, s, phase


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=sorted(CASES), required=True)
    ap.add_argument("--t-end", type=float, required=True)
    ap.add_argument("--rtol", type=float, required=True)
    ap.add_argument("--atol", type=float, required=True)
    ap.add_argument("--events-out", default=None, help="CSV file for all events")
    ap.add_argument("--repeat", type=int, default=1, help="runs; best wall time kept")
    ap.add_argument("--no-graze-check", action="store_true",
                    help="plain solve_ivp events only (may miss grazing crossings)")
    a = ap.parse_args()

    best = float("inf")
    for _ in range(max(1, a.repeat)):
        t0 = time.perf_counter()
        log, nfev, t_stick, final, phase = simulate(CASES[a.case], a.t_end, a.rtol, a.atol,
                                                      graze_check=not a.no_graze_check)
        best = min(best, time.perf_counter() - t0)

    counts = {k: 0 for k in KINDS}
    for ev in log:
        counts[ev[1]] += 1
    print(json.dumps({
        "case": a.case, "t_end": a.t_end, "rtol": a.rtol, "atol": a.atol,
        "wall_s": best, "events": counts, "nfev": nfev,
        "stick_fraction": t_stick / a.t_end,
        "final_state": [float(v) for v in final], "final_phase": phase,
    }))
    if a.events_out:
        with open(a.events_out, "w") as f:
            f.write("t,kind,x1,x2,y1,y2\n")
            for t, kind, *s in log:
                f.write(",".join([repr(float(t)), kind] + [repr(float(v)) for v in s]) + "\n")


if __name__ == "__main__":
    main()
