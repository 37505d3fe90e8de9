"""Rate-and-state friction from Python: the steady state after a step
(closed form), and a simulated step inverted back."""
import math

import numpy as np
import pytest

import frictionlab as fl


def test_a_step_ends_at_the_new_steady_state():
    a, b = 0.01, 0.015
    # k/N = 1e4 /m, twenty times the critical (b - a)/Dc: the transient
    # after the step decays within a few Dc.
    r = fl.rsf_simulate(a, b, 10e-6, stiffness_per_m=1e4,
                        step=(1e-6, 20e-6, 10e-6, 300e-6), dt_out=0.5)
    assert set(r) >= {"t_s", "load_point_m", "slip_m", "mu", "v_m_per_s", "theta_s"}
    # 30 Dc after the step: mu_ss(v2) = mu0 + (a - b) ln(v2/v0).
    assert abs(r["mu"][-1] - (0.6 + (a - b) * math.log(10.0))) < 1e-9
    assert abs(r["theta_s"][-1] - 10e-6 / 10e-6) < 1e-6


def test_a_simulated_step_is_inverted_back():
    r = fl.rsf_simulate(0.008, [0.007, 0.005], [5e-6, 80e-6], stiffness_per_m=2e3,
                        evolution="slip", step=(1e-6, 50e-6, 10e-6, 400e-6), dt_out=0.1)
    fit = fl.rsf_invert(r["t_s"], r["load_point_m"], r["mu"], evolution="slip", states=2,
                        stiffness_per_m=2e3, segments=[(50.0, 1e-6), (40.0, 10e-6)])
    for name, want in [("a", 0.008), ("b1", 0.007), ("dc1_m", 5e-6), ("b2", 0.005), ("dc2_m", 80e-6)]:
        assert abs(fit["params"][name]["value"] / want - 1) < 1e-4, name
    assert fit["converged"]
    assert np.max(np.abs(fit["mu_fitted"] - r["mu"])) < 1e-8


def test_bad_input_is_a_setting_error():
    with pytest.raises(fl.SettingError, match="dc_m"):
        fl.rsf_simulate(0.01, [0.01, 0.02], 10e-6, stiffness_per_m=1e3,
                        step=(1e-6, 1e-6, 2e-6, 1e-6), dt_out=1.0)
    with pytest.raises(fl.SimulationError, match="first segment"):
        fl.rsf_simulate(0.01, 0.015, 10e-6, stiffness_per_m=1e3,
                        segments=[(10.0, 0.0), (10.0, 1e-6)], dt_out=1.0)


def test_a_stick_slip_twin_is_emulated_and_fitted_with_its_report(tmp_path):
    # The paper-on-paper rig (fixtures/colas2019): 20 s of a weakening law's
    # stick-slip with 0.5 mV of noise, fitted from its truth for two
    # iterations. The law stays near the truth and reproduces the cycles'
    # median drop and stick time (within 10 %, the report's pass), and the
    # report is written beside the fit.
    from pathlib import Path
    rig = Path(__file__).resolve().parents[2] / "fixtures" / "colas2019" / "rig.toml"
    twin = tmp_path / "twin.csv"
    made = fl.rsf_emulate(rig, twin, a=0.005, b=0.008, dc_m=0.5e-6, mu0=0.35,
                          v0_m_per_s=42e-6, duration_s=20.0, noise_volts=0.0005)
    assert made["samples"] == 20001
    assert made["truth"]["law"]["states"][0]["dc_m"] == 0.5e-6
    with pytest.warns(fl.FrictionlabWarning):
        done = fl.rsf_stick_slip(twin, rig, tmp_path / "fit.json", time_column="t_s",
                                 max_iters=2, start=Path(str(twin) + ".truth.json"),
                                 report=tmp_path / "report")
    fit = done["fit"]
    assert abs(fit["law"]["a"] / 0.005 - 1) < 0.1
    assert abs(fit["law"]["states"][0]["b"] / 0.008 - 1) < 0.1
    for m in (fit["drop"], fit["stick_s"]):
        assert abs(m["simulated"] / m["measured"] - 1) < 0.1, m
    assert fit["stiffness_per_m"] < fit["critical_stiffness_per_m"]
    assert (tmp_path / "report" / "report.html").exists()
    assert (tmp_path / "fit.json").exists()


def test_an_aged_start_gives_a_creep_twin_and_bad_settings_are_named(tmp_path):
    from pathlib import Path
    rig = Path(__file__).resolve().parents[2] / "fixtures" / "colas2019" / "rig.toml"
    made = fl.rsf_emulate(rig, tmp_path / "creep.csv", a=0.008, b=0.005, dc_m=0.5e-6,
                          mu0=0.35, v0_m_per_s=42e-6, duration_s=0.7,
                          start_speed_m_per_s=0.42e-6)
    assert made["truth"]["start"] == {"aged": {"speed_m_per_s": 0.42e-6}}
    assert made["truth"]["stick_onsets_s"] == []
    with pytest.raises(fl.SettingError, match="start_speed_m_per_s"):
        fl.rsf_emulate(rig, tmp_path / "bad.csv", a=0.008, b=0.005, dc_m=0.5e-6,
                       start_speed_m_per_s=-1.0)
    assert not (tmp_path / "bad.csv").exists()
