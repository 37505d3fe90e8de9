"""Total-variation denoising from Python: against SciPy's bounded-variable
least squares on the dual (live, and the committed fixture), its closed
forms, and its errors.

Tolerance: the primal is 1-strongly convex in x, so each solution lies
within sqrt(2·gap) of the optimum; two solutions agree to the sum of those
radii (plus rounding).
"""

import json
from pathlib import Path

import numpy as np
import pytest

import frictionlab as fl

ROOT = Path(__file__).resolve().parents[2]


def second_difference(n):
    L = np.zeros((n - 2, n))
    for i in range(n - 2):
        L[i, i:i + 3] = [0.25, -0.5, 0.25]
    return L


def test_matches_scipy_bvls_on_the_dual():
    optimize = pytest.importorskip("scipy.optimize", reason="SciPy is not installed")
    rng = np.random.default_rng(30)
    n, lam = 150, 2.0
    d = np.cumsum(rng.standard_normal(n))
    x, info = fl.tv_denoise(d, lam)
    assert x.shape == d.shape and x.dtype == np.float64
    assert info["relative_gap"] <= 1e-9 and info["iterations"] >= 1
    L = second_difference(n)
    ref = optimize.lsq_linear(L.T, d, bounds=(-lam, lam), method="bvls", tol=1e-15)
    z = np.clip(ref.x, -lam, lam)
    xr = d - L.T @ z
    lx = L @ xr
    gap_ref = np.sum(lam * np.abs(lx) - z * lx)
    bound = np.sqrt(2 * info["duality_gap"]) + np.sqrt(2 * max(gap_ref, 0.0)) + 1e-10
    assert np.linalg.norm(x - xr) <= bound


def test_the_committed_fixture_is_matched():
    data = json.loads((ROOT / "fixtures/scipy/tv/denoise.json").read_text())
    for case in data["cases"]:
        d = np.array(case["d"])
        for s in case["solutions"]:
            x, info = fl.tv_denoise(d, s["lam"])
            bound = np.sqrt(2 * info["duality_gap"]) + np.sqrt(2 * max(s["gap"], 0.0)) + 1e-10
            assert np.linalg.norm(x - np.array(s["x"])) <= bound, (case["name"], s["lam"])


def test_a_straight_line_is_kept_and_a_kink_survives():
    t = np.arange(200.0)
    line = 3.0 - 0.5 * t
    x, info = fl.tv_denoise(line, 10.0)
    np.testing.assert_allclose(x, line, atol=1e-10)
    kinked = np.minimum(t, 100.0)
    x, _ = fl.tv_denoise(kinked, 1e-3)
    bends = np.abs(second_difference(200) @ x)
    assert bends.argmax() == 99 and bends.max() > 0.2


def test_bad_input_raises_setting_errors_naming_the_field():
    with pytest.raises(fl.SettingError, match="lambda"):
        fl.tv_denoise(np.zeros(10), -1.0)
    with pytest.raises(fl.SettingError, match="3 samples"):
        fl.tv_denoise([1.0, 2.0], 1.0)
    with pytest.raises(fl.SettingError, match="sample 2"):
        fl.tv_denoise([1.0, 2.0, np.nan, 1.0], 1.0)
    with pytest.raises(fl.SettingError, match="1-D"):
        fl.tv_denoise(np.zeros((3, 3)), 1.0)
    with pytest.raises(fl.SettingError, match="did not converge"):
        fl.tv_denoise(np.cumsum(np.random.default_rng(1).standard_normal(500)), 1.0, max_iters=2)
