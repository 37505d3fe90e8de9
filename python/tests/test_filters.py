"""The filter functions against SciPy's, on random designs and signals.

Tolerances: designs agree to 1e-9 relative in the coefficients (both run
the same algorithm in double precision; the elliptic functions differ in
their last digits); filtered signals to 1e-10 of the signal's scale
(rounding through up to 8 cascaded sections).
"""

import numpy as np
import pytest

import frictionlab as fl

signal = pytest.importorskip("scipy.signal", reason="SciPy is not installed: no reference to compare with")

RNG = np.random.default_rng(20261222)


def random_designs(count=12):
    bands = ["lowpass", "highpass", "bandpass", "bandstop"]
    for i in range(count):
        order = int(RNG.integers(1, 9))
        rp = float(RNG.uniform(0.05, 1.0))
        rs = float(RNG.uniform(30, 80))
        band = bands[i % 4]
        if band in ("lowpass", "highpass"):
            wn = float(RNG.uniform(0.05, 0.9))
        else:
            lo = float(RNG.uniform(0.05, 0.5))
            wn = [lo, float(RNG.uniform(lo + 0.05, 0.95))]
        yield order, rp, rs, wn, band


@pytest.mark.parametrize("order,rp,rs,wn,band", list(random_designs()))
def test_ellip_matches_scipy_in_every_output(order, rp, rs, wn, band):
    ours = fl.ellip(order, rp, rs, wn, btype=band, output="sos")
    ref = signal.ellip(order, rp, rs, wn, btype=band, output="sos")
    assert ours.shape == ref.shape and ours.dtype == np.float64
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-12)
    b, a = fl.ellip(order, rp, rs, wn, btype=band)
    rb, ra = signal.ellip(order, rp, rs, wn, btype=band)
    np.testing.assert_allclose(b, rb, rtol=1e-8, atol=1e-14)
    np.testing.assert_allclose(a, ra, rtol=1e-8, atol=1e-14)
    z, p, k = fl.ellip(order, rp, rs, wn, btype=band, output="zpk")
    rz, rp_, rk = signal.ellip(order, rp, rs, wn, btype=band, output="zpk")
    np.testing.assert_allclose(np.sort_complex(p), np.sort_complex(rp_), rtol=1e-9, atol=1e-12)
    assert len(z) == len(rz)
    assert k == pytest.approx(rk, rel=1e-9)


def test_ellip_takes_fs_as_scipy_does():
    ours = fl.ellip(6, 0.1, 60, 50, fs=1000, output="sos")
    ref = signal.ellip(6, 0.1, 60, 50, fs=1000, output="sos")
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize(
    "wp,ws,fs",
    [(40, 60, 1000), (0.2, 0.3, None), (300, 200, 1000), ([100, 200], [80, 240], 1000), ([0.2, 0.5], [0.25, 0.45], None)],
)
def test_ellipord_matches_scipy(wp, ws, fs):
    order, wn = fl.ellipord(wp, ws, 0.5, 50, fs=fs)
    r_order, r_wn = signal.ellipord(wp, ws, 0.5, 50, fs=fs)
    assert order == r_order
    # Band-stop edges: SciPy stops its bounded search at 1e-5.
    np.testing.assert_allclose(wn, r_wn, rtol=1e-4)
    assert np.shape(wn) == np.shape(r_wn)


@pytest.mark.parametrize("order,rp,rs,wn,band", list(random_designs(8)))
def test_sosfilt_and_sosfiltfilt_match_scipy(order, rp, rs, wn, band):
    sos = signal.ellip(order, rp, rs, wn, btype=band, output="sos")
    x = RNG.standard_normal(3000).cumsum()
    scale = np.abs(x).max()
    np.testing.assert_allclose(fl.sosfilt(sos, x), signal.sosfilt(sos, x), atol=1e-10 * scale)
    for padtype in ("odd", "even", "constant", None):
        np.testing.assert_allclose(
            fl.sosfiltfilt(sos, x, padtype=padtype),
            signal.sosfiltfilt(sos, x, padtype=padtype),
            atol=1e-10 * scale,
            err_msg=f"padtype={padtype}",
        )
    np.testing.assert_allclose(
        fl.sosfiltfilt(sos, x, padlen=100), signal.sosfiltfilt(sos, x, padlen=100), atol=1e-10 * scale
    )


def test_sosfilt_initial_states_and_axes_follow_scipy():
    sos = signal.ellip(5, 0.2, 50, 0.3, output="sos")
    x = RNG.standard_normal((3, 400, 2))
    zi = RNG.standard_normal((sos.shape[0], 3, 2, 2))
    y, zf = fl.sosfilt(sos, x, axis=1, zi=zi)
    ry, rzf = signal.sosfilt(sos, x, axis=1, zi=zi)
    np.testing.assert_allclose(y, ry, atol=1e-12)
    np.testing.assert_allclose(zf, rzf, atol=1e-12)
    # Filtering in two pieces through the states is filtering at once.
    x1 = x[0, :, 0]
    z0 = signal.sosfilt_zi(sos) * 0.0
    a, za = fl.sosfilt(sos, x1[:150], zi=z0)
    b, _ = fl.sosfilt(sos, x1[150:], zi=za)
    np.testing.assert_allclose(np.concatenate([a, b]), signal.sosfilt(sos, x1), atol=1e-12)
    np.testing.assert_allclose(fl.sosfiltfilt(sos, x, axis=1), signal.sosfiltfilt(sos, x, axis=1), atol=1e-12)


def test_dtypes_and_shapes():
    sos = fl.ellip(4, 0.1, 60, 0.2, output="sos")
    for x in (np.arange(200, dtype=np.float32), np.arange(200), list(range(200))):
        y = fl.sosfiltfilt(sos, x)
        assert y.dtype == np.float64 and y.shape == (200,)
        np.testing.assert_allclose(y, signal.sosfiltfilt(sos, np.asarray(x, dtype=float)), atol=1e-9)
    strided = np.arange(400.0)[::2]
    np.testing.assert_allclose(fl.sosfilt(sos, strided), signal.sosfilt(sos, strided), atol=1e-10)
    assert fl.sosfilt(sos, np.zeros((2, 3, 50)), axis=2).shape == (2, 3, 50)
