"""Differentiation against closed forms, and the dynamics' outputs
against their own summaries (which the Rust tests check against the
paper and SciPy)."""

import threading
import time

import numpy as np
import pytest

import frictionlab as fl


def test_central_differences_are_exact_on_quadratics():
    t = np.linspace(0, 2, 201)
    x = 3 * t**2 - t + 1
    np.testing.assert_allclose(fl.differentiate(x, dt=t[1] - t[0]), 6 * t - 1, atol=1e-9)
    np.testing.assert_allclose(fl.differentiate(x, fs=100.0), 6 * t - 1, atol=1e-9)


def test_the_real_derivative_of_a_ramp_settles_to_its_slope():
    # s/(1 + T s) of a ramp of slope 2: 2 (1 - exp(-t/T)), to O(dt) (backward Euler).
    dt, T = 1e-4, 0.01
    t = np.arange(0, 0.2, dt)
    y = fl.differentiate(2 * t, dt=dt, method="backward-euler", time_constant_s=T)
    exact = 2 * (1 - np.exp(-t / T))
    assert np.abs(y - exact).max() < 2 * 2 * dt / T


def test_a_simulation_returns_what_its_summary_counts():
    sim = fl.simulate(t_end=50)
    traj, ev, s = sim.trajectory, sim.events, sim.summary
    n = len(traj["t"])
    assert all(len(v) == n for v in traj.values())
    assert n == s["rows_written"] and traj["t"][0] == 0.0 and traj["t"][-1] == pytest.approx(50)
    kinds, counts = np.unique(ev["kind"], return_counts=True)
    assert dict(zip(kinds, counts)) == {k: v for k, v in s["events"].items() if v}
    np.testing.assert_allclose([traj[c][-1] for c in ("x1", "x2", "y1", "y2")], s["final_state"], atol=1e-12)
    # The stick fraction of the grid agrees with the exact one to the grid's resolution.
    grid = np.mean(traj["phase"] == "stick")
    assert abs(grid - s["stick_fraction"]) < 0.01


def test_block_only_and_presets_change_the_state():
    sim = fl.simulate(rig_kind="block-only", t_end=5)
    assert sorted(sim.trajectory) == ["phase", "t", "x1", "x2"]
    assert len(sim.summary["final_state"]) == 2


def test_poincare_bifurcation_lyapunov():
    s = fl.poincare(t_end=300, t_start=100)
    assert s.summary["points"] == len(s.points["t"]) > 0
    # max-x1: each point is a local maximum, where x2 = dx1/dt is zero.
    np.testing.assert_allclose(s.points["x2"], 0, atol=1e-8)
    d = fl.bifurcation(sweep="gamma1", from_=0.4, to=0.6, steps=2, transient=50, record=50)
    assert sorted(set(d["value"])) == [0.4, 0.5, 0.6] and set(d["status"]) == {"ok"}
    sp = fl.lyapunov(transient=50, t_end=300, nearby=0)
    assert len(sp["exponents"]) == 4 and len(sp["history"]["t"]) > 0
    assert sp["history"]["lambda1"][-1] == pytest.approx(sp["exponents"][0], abs=1e-9)


def test_long_simulations_release_the_gil():
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    other = threading.Thread(target=count)
    other.start()
    started = time.perf_counter()
    # 2e5 time units: about 0.35 s with either build profile on a 2-core
    # machine (2e4 took 0.04 s, too short to count ticks in).
    fl.simulate(t_end=200000, trajectory=False, events=False)
    ended = time.perf_counter()
    stop.set()
    other.join()
    during = [t for t in ticks if started < t < ended]
    # With the GIL held the other thread would not run at all during the call.
    assert ended - started > 0.05, "the simulation was too short to tell"
    assert len(during) >= 10


def test_ctrl_c_stops_a_long_simulation():
    import _thread
    import signal

    # A process started in the background by a shell without job control
    # ignores SIGINT, and interrupt_main then does nothing: Python's own
    # handler is put back for the test.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        timer = threading.Timer(0.2, _thread.interrupt_main)
        timer.start()
        started = time.perf_counter()
        with pytest.raises(KeyboardInterrupt):
            fl.simulate(t_end=1e7, trajectory=False, events=False, max_events=10**9)
        timer.cancel()
        assert time.perf_counter() - started < 5
    finally:
        signal.signal(signal.SIGINT, previous)
