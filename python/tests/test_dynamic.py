"""Dynamic friction laws from Python: the real tribometer recording
(fixtures/tribometer, FrictionModels.jl's example data)."""

import numpy as np
import pytest

import frictionlab as fl
from conftest import ROOT

TRIBO = ROOT / "fixtures" / "tribometer"


@pytest.fixture(scope="module")
def lugre():
    with pytest.warns(fl.FrictionlabWarning):
        return fl.identify(
            TRIBO / "test_data_2.txt", TRIBO / "tribometer.toml", from_s=3.789, law="lugre"
        )


def test_a_lugre_law_from_the_real_tribometer(lugre):
    d = lugre.dynamic
    assert d["law"] == "lugre"
    assert d["params"]["sigma0"] > 1e4
    assert d["stderr"]["sigma0"] < 0.05 * d["params"]["sigma0"]
    # The presliding the law draws against the static curve alone.
    assert d["nrmse"] < d["static_nrmse"] / 5
    names = {c["name"] for c in d["candidates"]}
    assert {"static", "lugre"} <= names


def test_force_along_a_motion_reaches_the_sliding_level(lugre):
    # A ramp of 2 mm at 0.26 mm/s from rest: the force climbs with
    # initial slope sigma0 and settles at the positive static level.
    t = np.arange(0, 8.0, 0.005)
    x = 0.26e-3 * t
    f, states = lugre.force_along(t, x)
    tc = lugre.params["positive"]["tc"]
    assert abs(f[-1] - tc) < 1e-6 * tc
    slope = (f[1] - f[0]) / (x[1] - x[0])
    assert abs(slope / lugre.dynamic["params"]["sigma0"] - 1) < 0.05
    assert set(states) == {"z_m"} and len(states["z_m"]) == len(t)


def test_a_memoryless_model_has_no_dynamic_law():
    m = fl.identify(
        ROOT / "recordings" / "belt_positive.lvm",
        ROOT / "recordings" / "rig.toml",
        tare_s=1.0,
        belt_speed_m_per_s=0.0333,
    )
    assert m.dynamic is None
    with pytest.raises(fl.SettingError, match="dynamic law"):
        m.force_along([0.0, 1.0], [0.0, 1e-6])


def test_law_settings_are_refused_on_a_belt_rig():
    with pytest.raises(fl.SettingError, match="tribometer"):
        fl.identify(ROOT / "recordings" / "belt_positive.lvm", ROOT / "recordings" / "rig.toml", law="lugre")
