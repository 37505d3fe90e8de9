"""Reading, ingesting, identifying, comparing and running on the shipped
recordings, and the errors of bad input."""

import json

import numpy as np
import pytest

import frictionlab as fl


def test_read_gives_channels_and_calibrated_signals(positive, rig):
    raw = fl.read(positive)
    assert raw.format == "lvm" and raw.calibrated is None
    assert set(raw.channels) == {"Laser", "Hall"} and raw.sample_rate_hz == 1000.0
    rec = fl.read(positive, rig=rig, tare_s=1.0)
    cal = rec.calibrated
    assert sorted(cal) == ["phi", "t", "x", "y"]
    assert all(v.dtype == np.float64 and len(v) == len(raw["Laser"]) for v in cal.values())
    # The tare zeroes the displacement over the first second.
    assert abs(np.mean(cal["x"][cal["t"] < cal["t"][0] + 1.0])) < 1e-9
    table = raw.to_dict()
    assert set(table) == {"t", "Laser", "Hall"}


def test_ingest_gives_an_equal_length_states_table(positive, rig):
    s = fl.ingest(positive, rig, tare_s=1.0, belt_speed_m_per_s=0.0333)
    n = len(s["t"])
    assert n > 1000 and all(len(v) == n for v in s.values())
    assert set(np.unique(s["phase"])) <= {"stick", "slip+", "slip-"}
    # v_rel is the belt's speed relative to the block (docs/model.md).
    np.testing.assert_allclose(s["v_rel"], 0.0333 - s["v"], atol=1e-12)


@pytest.fixture(scope="module")
def model():
    from conftest import RECORDINGS

    return fl.identify(
        RECORDINGS / "belt_positive.lvm",
        RECORDINGS / "rig.toml",
        tare_s=1.0,
        belt_speed_m_per_s=0.0333,
    )


def test_identify_save_load_curve_round_trip(model, tmp_path):
    assert model.branches == ["positive"] and model.forms["positive"] == "linear"
    p, se = model.params["positive"], model.stderr["positive"]
    assert all(se[k] is not None and se[k] > 0 for k in se)
    path = tmp_path / "m.json"
    model.save(path)
    back = fl.load(path)
    assert json.loads(back.to_json()) == json.loads(model.to_json())
    assert back.to_json() == model.to_json()
    v = np.linspace(0.001, 0.05, 20)
    np.testing.assert_array_equal(back.curve(v), model.curve(v))
    # The linear form: T(v) = ts - (ts - tmin) * v / vmax (docs/laws.md).
    expected = p["ts"] - (p["ts"] - p["tmin"]) * v / p["vmax"]
    np.testing.assert_allclose(model.curve(v, "positive"), expected, rtol=1e-12)
    lower, upper = model.band(v, "positive")
    assert np.all(lower < model.curve(v)) and np.all(model.curve(v) < upper)
    with pytest.raises(fl.SettingError, match="negative"):
        model.curve([-0.01], "negative")


def test_compare_gives_a_verdict_metrics_and_series(model, positive, rig, tmp_path):
    with pytest.warns(fl.FrictionlabWarning, match="no negative branch"):
        r = fl.compare(model, positive, rig, tmp_path / "report")
    assert r["verdict"] in ("pass", "warn", "fail")
    n = len(r["series"]["t"])
    assert n > 1000 and all(len(v) == n for v in r["series"].values())
    assert (tmp_path / "report" / "report.html").is_file()
    assert r["metrics"]["displacement_resync"]["nrmse"] < 0.05
    on_disk = json.loads((tmp_path / "report" / "metrics.json").read_text())
    assert on_disk["verdict"] == r["verdict"]


def test_errors_name_what_is_wrong(tmp_path, rig):
    with pytest.raises(fl.ReadError, match="no-such.lvm") as e:
        fl.read(tmp_path / "no-such.lvm")
    assert isinstance(e.value, OSError)
    with pytest.raises(TypeError, match="tare"):
        fl.ingest(tmp_path / "x.lvm", rig, tare=1.0)
    with pytest.raises(fl.SettingError, match="positive") as e:
        fl.ingest(tmp_path / "x.lvm", rig, positive="quadratic")
    assert isinstance(e.value, ValueError)
    with pytest.raises(fl.SettingError, match=r"sos.*\(n_sections, 6\)"):
        fl.sosfilt(np.ones((2, 5)), np.ones(10))
    with pytest.raises(fl.SettingError, match="sample 3"):
        fl.sosfiltfilt(fl.ellip(2, 0.1, 40, 0.2, output="sos"), [0, 1, 2, np.nan] + [0] * 50)
    with pytest.raises(fl.SettingError, match="analog"):
        fl.ellip(4, 0.1, 40, 0.2, analog=True)
    with pytest.raises(fl.DesignError, match="cutoff_hz"):
        fl.ellip(4, 0.1, 40, 1.5)
    with pytest.raises(fl.SettingError, match="gamma9"):
        fl.simulate({"gamma9": 1.0})
    with pytest.raises(fl.ModelFileError):
        bad = tmp_path / "bad.json"
        bad.write_text("{}")
        fl.load(bad)
    with pytest.raises(fl.SettingError, match="filter"):
        fl.sosfiltfilt(fl.ellip(4, 0.1, 40, 0.2, output="sos"), np.ones(10))


def test_run_writes_the_model_and_the_reports(positive, rig, tmp_path):
    out = fl.run(
        [positive],
        rig,
        out_dir=tmp_path / "report",
        models_dir=tmp_path / "models",
        tare_s=1.0,
        belt_speeds_m_per_s=[0.0333],
    )
    assert out["model"] == str(tmp_path / "models" / "model.json")
    assert (tmp_path / "report" / "index.html").is_file()
    (report,) = out["reports"]
    assert report["verdict"] in ("pass", "warn", "fail")
    assert fl.load(out["model"]).branches == ["positive"]
    with pytest.raises(fl.SettingError, match="driven"):
        fl.run([positive], rig, out_dir=tmp_path / "r2", models_dir=tmp_path / "m2", identify_mass=True)


def test_mat_files_read_as_scipy_reads_them():
    from conftest import ROOT

    io = pytest.importorskip("scipy.io", reason="SciPy is not installed: no reference to compare with")
    for name in ("recording.mat", "recording_compressed.mat"):
        path = ROOT / "fixtures" / "mat" / name
        rec = fl.read(path)
        ref = io.loadmat(path)
        assert rec.format == "mat"
        np.testing.assert_array_equal(rec["x"], ref["x"].ravel())
        np.testing.assert_array_equal(rec["force"], ref["force"].ravel())
        np.testing.assert_array_equal(rec["volts_2"], ref["volts"][:, 1])
        t = ref["t"].ravel()
        assert rec.channels["x"].t0_s == t[0]
        assert rec.channels["x"].dt_s == pytest.approx((t[-1] - t[0]) / (len(t) - 1), rel=1e-12)
        assert rec.metadata["fs"] == "2000"


def test_a_static_limit_apart_from_the_curve_is_read_and_simulated(model, positive, rig, tmp_path):
    # The shipped T+ meets zero slip at its ts, 4.6 % below the mean
    # breakaway (short of the 5 % a limit apart needs): the branch keeps
    # its own static value (docs/laws.md).
    assert model.static_limits == {"positive": None}
    ts = model.params["positive"]["ts"]
    data = json.loads(model.to_json())
    data["branches"]["positive"]["static_limit"] = {
        "value": 1.2 * ts,
        "stderr": 0.01,
        "count": 10,
        "source": "breakaways",
        "curve_static_value": ts,
        "reason": "edited: 20 % above the curve",
    }
    path = tmp_path / "limit.json"
    path.write_text(json.dumps(data))
    edited = fl.load(path)
    assert edited.static_limits["positive"]["value"] == 1.2 * ts
    window = {"duration_s": 10.0}
    with pytest.warns(fl.FrictionlabWarning):
        plain = fl.compare(model, positive, rig, **window)
        higher = fl.compare(edited, positive, rig, **window)
    # Sticking up to a higher limit, the simulated block loads the spring
    # further before each breakaway and slips further: its breakaways come
    # less often. (On this rig's attractor 10 % more moves the period by
    # under 1 %; 20 % by a third.)
    interval = lambda r: r["metrics"]["breakaway_interval_s"]["simulated"]
    assert interval(higher) > 1.05 * interval(plain), (interval(plain), interval(higher))
    # Below the curve's force at zero slip it is refused, naming it.
    data["branches"]["positive"]["static_limit"]["value"] = 0.5 * ts
    path.write_text(json.dumps(data))
    with pytest.raises(fl.ModelFileError, match="static_limit"):
        fl.load(path)


def test_each_recording_has_its_regime(model):
    # The shipped recording sticks and slips: a regime with sticks, and no
    # sliding friction (that is for recordings that slide).
    regimes = model.regimes
    assert len(regimes) == 1
    (name, regime), = regimes.items()
    assert regime in ("stick-slip", "intermittent"), regime
    evidence = model.data["segments"][name]["regime_evidence"]
    assert 0.0 < evidence["stick_fraction"] < 1.0
    assert evidence["sticks"] >= 3
    assert model.sliding_friction == {}
    assert model.steady_points == []


def test_a_table_of_steady_points_gives_a_friction_map(tmp_path):
    # Steady points on T = 0.05 + 0.6·v (coulomb-viscous) with 0.2 % errors
    # of a fixed sign pattern: the map gives back tc and cv within 3 of
    # their standard errors, and its figure is written beside the model.
    speeds = 1e-3 * 1.7 ** np.arange(8)
    truth = 0.05 + 0.6 * speeds
    se = 0.002 * truth
    wobble = np.array([0.5, -1.0, 0.3, 1.2, -0.4, -0.8, 0.9, -0.2])
    table = tmp_path / "steady.csv"
    rows = ["speed_m_per_s,friction_n,stderr_n"]
    rows += [f"{v},{f + w * e},{e}" for v, f, w, e in zip(speeds, truth, wobble, se)]
    table.write_text("\n".join(rows) + "\n")
    out = tmp_path / "map.json"
    m = fl.friction_map(table, out, positive="coulomb-viscous")
    assert m.forms["positive"] == "coulomb-viscous"
    for name, value in [("tc", 0.05), ("cv", 0.6)]:
        assert abs(m.params["positive"][name] - value) < 3 * m.stderr["positive"][name]
    assert len(m.steady_points) == 8
    assert (tmp_path / "map.map.svg").exists()
    with pytest.raises(fl.Error, match="positive"):
        fl.friction_map(table, tmp_path / "bad.json", positive="no-such-form")
