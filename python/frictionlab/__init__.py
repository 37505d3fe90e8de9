"""frictionlab from Python: recordings of friction rigs to friction models,
checked by exact event-driven stick-slip simulation.

The functions have the command line's names, defaults and units (SI units
for recordings and rigs; the seed paper's nondimensional time for the
model's dynamics). Arrays come and go as numpy arrays; tables as dicts of
equal-length arrays, which ``pandas.DataFrame(d)`` and
``polars.DataFrame(d)`` take as they are. Long calls release the GIL and
stop at Ctrl-C (``KeyboardInterrupt``). Errors are :mod:`frictionlab.errors`
exceptions with the command line's messages.

>>> import frictionlab as fl
>>> sos = fl.ellip(6, 0.1, 60, 50, fs=1000, output="sos")
>>> sos.shape
(3, 6)
"""

from __future__ import annotations

import json
import os
import warnings as _warnings
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Optional, Sequence, Union

import numpy as np

from . import _native
from .errors import (
    AnalysisError,
    CompareError,
    DesignError,
    Error,
    IdentifyError,
    ModelFileError,
    ReadError,
    RigError,
    SettingError,
    SimulationError,
)

__version__ = _native.__version__

PathLike = Union[str, "os.PathLike[str]"]


class FrictionlabWarning(UserWarning):
    """Something about a result the user should know (a fallback form, a
    parameter the data do not determine, repaired readings)."""


def _warn(messages: Iterable[str]) -> None:
    for m in messages:
        _warnings.warn(m, FrictionlabWarning, stacklevel=3)


def _path(p: PathLike) -> str:
    return os.fspath(p)


# ---------------------------------------------------------------------------
# Recordings


@dataclass
class Channel:
    """One uniformly sampled channel: sample ``i`` at ``t0_s + i*dt_s``."""

    name: str
    unit: Optional[str]
    t0_s: float
    dt_s: float
    values: np.ndarray

    @property
    def sample_rate_hz(self) -> float:
        return 1.0 / self.dt_s

    @property
    def times(self) -> np.ndarray:
        """The sample times, seconds."""
        return self.t0_s + self.dt_s * np.arange(len(self.values))

    def __len__(self) -> int:
        return len(self.values)


@dataclass
class Recording:
    """A recording as read: its channels (volts, or the file's units) and,
    when read with a rig file, the calibrated signals in SI units
    (``t, x[, phi, y]`` for belt rigs, ``t, x, force`` for driven rigs)."""

    source: str
    format: str
    segments: int
    metadata: Dict[str, str]
    channels: Dict[str, Channel]
    calibrated: Optional[Dict[str, np.ndarray]] = None
    out_of_range: List[str] = field(default_factory=list)

    def __getitem__(self, name: str) -> np.ndarray:
        """A channel's values by name."""
        try:
            return self.channels[name].values
        except KeyError:
            raise SettingError(
                f"channel: {name!r}: expected one of {', '.join(self.channels)}"
            ) from None

    @property
    def sample_rate_hz(self) -> float:
        """The rate of the first channel, Hz."""
        return next(iter(self.channels.values())).sample_rate_hz

    def to_dict(self) -> Dict[str, np.ndarray]:
        """The channels as a table (``t`` and one column per channel), for
        ``pandas.DataFrame``; channels must share their sampling."""
        chans = list(self.channels.values())
        first = chans[0]
        for c in chans[1:]:
            if len(c) != len(first) or c.dt_s != first.dt_s or c.t0_s != first.t0_s:
                raise SettingError(
                    f"channel: {c.name}: sampled unlike {first.name}; expected channels "
                    "on one time base for a table"
                )
        return {"t": first.times, **{c.name: c.values for c in chans}}


def read(
    path: PathLike,
    rig: Optional[PathLike] = None,
    tare_s: Optional[float] = None,
    *,
    sample_rate_hz: Optional[float] = None,
    time_column: Optional[str] = None,
    repair: str = "refuse",
) -> Recording:
    """Read a recording (``.lvm``, ``.tdms``, ``.csv``, ``.parquet``, ``.mat``).

    With ``rig`` (a ``rig.toml``) the recording is also calibrated: volts to
    metres and radians, offsets from the rig file or measured over the
    first ``tare_s`` seconds. ``repair`` says what calibration does with
    readings outside a channel's ``range_volts``: ``"refuse"`` (the
    default: an error naming the reading), ``"clip"`` or
    ``"drop-outliers"``.

    >>> rec = read("recordings/belt_positive.lvm", rig="recordings/rig.toml", tare_s=1.0)
    >>> sorted(rec.calibrated)
    ['phi', 't', 'x', 'y']
    """
    d = _native.read(
        _path(path),
        None if rig is None else _path(rig),
        tare_s,
        sample_rate_hz,
        time_column,
        repair,
    )
    channels = {
        c["name"]: Channel(c["name"], c["unit"], c["t0_s"], c["dt_s"], c["values"])
        for c in d["channels"]
    }
    rec = Recording(
        source=d["source"],
        format=d["format"],
        segments=d["segments"],
        metadata=d["metadata"],
        channels=channels,
        calibrated=d["calibrated"],
        out_of_range=d.get("out_of_range", []),
    )
    _warn(rec.out_of_range)
    return rec


# ---------------------------------------------------------------------------
# Filters (SciPy's signatures and results)

_BANDS = {
    "band": "bandpass",
    "bandpass": "bandpass",
    "pass": "bandpass",
    "bp": "bandpass",
    "bs": "bandstop",
    "bandstop": "bandstop",
    "bands": "bandstop",
    "stop": "bandstop",
    "l": "lowpass",
    "low": "lowpass",
    "lowpass": "lowpass",
    "lp": "lowpass",
    "high": "highpass",
    "highpass": "highpass",
    "h": "highpass",
    "hp": "highpass",
}


def _digital(analog: bool, name: str) -> None:
    if analog:
        raise SettingError(
            f"analog: True: expected analog=False ({name} designs digital filters only)"
        )


def _poly_real(roots: np.ndarray, k: float = 1.0) -> np.ndarray:
    c = k * np.poly(roots) if len(roots) else np.array([k], dtype=float)
    return np.real_if_close(c, tol=1e6).real if np.iscomplexobj(c) else c


def ellip(N, rp, rs, Wn, btype="low", analog=False, output="ba", fs=None):
    """Elliptic (Cauer) digital filter design, as ``scipy.signal.ellip``.

    ``Wn`` is in half-cycles per sample (0 to 1, Nyquist = 1) or, with
    ``fs``, in the units of ``fs``. ``output`` is ``"ba"``, ``"zpk"`` or
    ``"sos"`` (SciPy's layout: rows ``[b0, b1, b2, a0, a1, a2]``).

    >>> sos = ellip(4, 0.1, 60, [10, 40], btype="bandpass", fs=200, output="sos")
    >>> sos.shape
    (4, 6)
    """
    _digital(analog, "ellip")
    try:
        band = _BANDS[btype]
    except KeyError:
        raise SettingError(
            f"btype: {btype!r}: expected one of {', '.join(sorted(_BANDS))}"
        ) from None
    if output not in ("ba", "zpk", "sos"):
        raise SettingError(f"output: {output!r}: expected 'ba', 'zpk' or 'sos'")
    rate = 2.0 if fs is None else float(fs)
    edges = [float(w) for w in np.atleast_1d(Wn)]
    sos, z, p, k = _native.ellip_design(int(N), float(rp), float(rs), edges, rate, band)
    if output == "sos":
        return sos
    if output == "zpk":
        return z, p, k
    return _poly_real(z, k), _poly_real(p)


def ellipord(wp, ws, gpass, gstop, analog=False, fs=None):
    """The lowest elliptic order meeting a specification, as
    ``scipy.signal.ellipord``: ``(order, wn)`` with ``wn`` a float for
    low/high-pass and an array of two for band filters.

    >>> ellipord(40, 60, 0.1, 60, fs=1000)[0]
    6
    """
    _digital(analog, "ellipord")
    rate = 2.0 if fs is None else float(fs)
    wp_, ws_ = np.atleast_1d(wp).astype(float), np.atleast_1d(ws).astype(float)
    order, natural, _band = _native.ellip_order(list(wp_), list(ws_), float(gpass), float(gstop), rate)
    wn = np.array(natural)
    return order, (float(wn[0]) if wn.size == 1 else wn)


def _signal(x) -> np.ndarray:
    if np.iscomplexobj(x):
        raise TypeError("x: complex samples: expected real samples (float or int)")
    return np.asarray(x, dtype=np.float64)


def _sos(sos) -> np.ndarray:
    sos = np.asarray(sos, dtype=np.float64)
    if sos.ndim != 2 or sos.shape[1] != 6:
        raise SettingError(
            f"sos: an array of shape {sos.shape}: expected an array of shape (n_sections, 6)"
        )
    return np.ascontiguousarray(sos)


def _rows(x: np.ndarray, axis: int):
    """x with ``axis`` last, as (rows, n), and how to put it back."""
    moved = np.moveaxis(x, axis, -1)
    shape = moved.shape
    flat = np.ascontiguousarray(moved).reshape(-1, shape[-1])

    def back(rows: np.ndarray) -> np.ndarray:
        return np.moveaxis(rows.reshape(shape[:-1] + (rows.shape[-1],)), -1, axis)

    return flat, back


def sosfilt(sos, x, axis=-1, zi=None):
    """Causal filtering by second-order sections, as
    ``scipy.signal.sosfilt``; with ``zi`` (shape ``(n_sections, ..., 2,
    ...)``, ``x``'s shape with ``axis`` replaced by 2) returns ``(y, zf)``.

    >>> sos = ellip(4, 0.1, 60, 0.2, output="sos")
    >>> y = sosfilt(sos, np.ones(100))
    >>> y.shape
    (100,)
    """
    sos, x = _sos(sos), _signal(x)
    if x.ndim == 1 and zi is None:
        return _native.sosfilt(sos, np.ascontiguousarray(x), None)[0]
    flat, back = _rows(x, axis)
    if zi is None:
        return back(np.stack([_native.sosfilt(sos, r, None)[0] for r in flat]))
    zi = np.asarray(zi, dtype=np.float64)
    want = (sos.shape[0],) + tuple(2 if i == axis % x.ndim else n for i, n in enumerate(x.shape))
    if zi.shape != want:
        raise SettingError(f"zi: an array of shape {zi.shape}: expected shape {want}")
    z_moved = np.moveaxis(zi, axis % x.ndim + 1, -1)
    z_flat = np.ascontiguousarray(z_moved).reshape(sos.shape[0], -1, 2)
    ys, zfs = [], []
    for i, r in enumerate(flat):
        y, zf = _native.sosfilt(sos, r, np.ascontiguousarray(z_flat[:, i, :]))
        ys.append(y)
        zfs.append(zf)
    zf = np.stack(zfs, axis=1).reshape(z_moved.shape)
    return back(np.stack(ys)), np.moveaxis(zf, -1, axis % x.ndim + 1)


def sosfiltfilt(sos, x, axis=-1, padtype="odd", padlen=None):
    """Zero-phase filtering (forward and backward), as
    ``scipy.signal.sosfiltfilt``: the ends extended by ``padtype``
    (``"odd"``, ``"even"``, ``"constant"`` or None) over ``padlen``
    samples (default SciPy's, ``3*(2*n_sections + 1 - ...)``).

    >>> sos = ellip(6, 0.1, 60, 0.1, output="sos")
    >>> t = np.linspace(0, 1, 2000)
    >>> y = sosfiltfilt(sos, np.sin(2 * np.pi * 3 * t))
    >>> float(abs(y - np.sin(2 * np.pi * 3 * t))[200:-200].max()) < 0.02
    True
    """
    sos, x = _sos(sos), _signal(x)
    if padtype not in ("odd", "even", "constant", None):
        raise SettingError(f"padtype: {padtype!r}: expected 'odd', 'even', 'constant' or None")
    if x.ndim == 1:
        return _native.sosfiltfilt(sos, np.ascontiguousarray(x), padtype, padlen)
    flat, back = _rows(x, axis)
    return back(np.stack([_native.sosfiltfilt(sos, r, padtype, padlen) for r in flat]))


def differentiate(x, dt=None, *, fs=None, method="central", time_constant_s=None, axis=-1):
    """The derivative of samples ``dt`` seconds apart (or at ``fs`` Hz).

    ``method="central"``: second-order central differences (one-sided at
    the ends), exact on quadratics. ``"bilinear"`` or ``"backward-euler"``:
    the real derivative s/(1 + T·s) through the lag ``time_constant_s``
    (causal, from rest), as the command line's ``filter apply``.

    >>> differentiate(np.arange(5.0) ** 2, dt=1.0)
    array([0., 2., 4., 6., 8.])
    """
    if (dt is None) == (fs is None):
        raise SettingError("dt: give the sample spacing dt (seconds) or the rate fs (Hz), one of them")
    step = float(dt) if dt is not None else 1.0 / float(fs)
    x = _signal(x)
    if x.ndim == 1:
        return _native.differentiate(np.ascontiguousarray(x), step, method, time_constant_s)
    flat, back = _rows(x, axis)
    return back(np.stack([_native.differentiate(r, step, method, time_constant_s) for r in flat]))


def tv_denoise(data, lam, *, gap_tolerance=1e-9, max_iters=100):
    """Second-order total-variation denoising (docs/denoise.md):
    ``x = argmin ½‖x − d‖² + lam·‖L x‖₁`` with ``(L x)_i = x_i/4 − x_{i+1}/2 +
    x_{i+2}/4``, a piecewise-linear fit of ``data`` (1-D). Solved until the
    duality gap is at most ``gap_tolerance`` of the objective (an error,
    never an unconverged result, after ``max_iters`` iterations).

    Returns ``(x, info)``: the denoised array and a dict with
    ``duality_gap``, ``relative_gap``, ``iterations``, ``objective`` and
    ``polished`` (whether the exact active-set solve finished the run).

    >>> x, info = tv_denoise([0.0, 1.0, 2.0, 3.0, 4.0], 1.0)
    >>> bool(np.allclose(x, [0, 1, 2, 3, 4])) and info["relative_gap"] <= 1e-9
    True
    """
    d = _signal(data)
    if d.ndim != 1:
        raise SettingError(f"data: an array of shape {d.shape}: expected a 1-D array")
    return _native.tv_denoise(np.ascontiguousarray(d), float(lam), float(gap_tolerance), int(max_iters))


# ---------------------------------------------------------------------------
# The model's dynamics

_MODEL_DOC = """Model keywords (as the command line's): ``params`` (a dict of
    parameter names to values; unset ones take the seed's Fig. 6 values),
    ``preset`` (a caption's set), ``config`` (a model.toml), ``law``
    (default ``"mu1"``), ``conventions``, ``contact``, ``rig_kind``
    (``"two-dof"`` or ``"block-only"``), ``x0`` (the initial state),
    ``rtol``, ``atol``."""


def _model(params, model: Dict[str, Any]) -> Dict[str, Any]:
    m = {k: v for k, v in model.items() if v is not None}
    if params is not None:
        m["params"] = {str(k): float(v) for k, v in dict(params).items()}
    if "x0" in m:
        m["x0"] = [float(v) for v in m["x0"]]
    if "config" in m:
        m["config"] = _path(m["config"])
    return m


@dataclass
class Simulation:
    """A simulation's trajectory (``t, x1, x2[, y1, y2], phase``), its
    events (``t, kind, x1, ...``) and its summary (event counts, stick
    fraction, steps, final state)."""

    trajectory: Optional[Dict[str, np.ndarray]]
    events: Optional[Dict[str, np.ndarray]]
    summary: Dict[str, Any]


def simulate(
    params: Optional[Dict[str, float]] = None,
    *,
    t_end: Optional[float] = None,
    t_start: Optional[float] = None,
    dt_out: Optional[float] = None,
    every_step: bool = False,
    trajectory: bool = True,
    events: bool = True,
    max_samples: Optional[int] = None,
    max_events: Optional[int] = None,
    **model,
) -> Simulation:
    """Simulate the two-degree-of-freedom friction model exactly (the
    event-driven stick-slip integrator), nondimensional time.

    ``t_end`` defaults to 100, ``t_start`` (where recording starts) to 0,
    ``dt_out`` (the output grid) to 0.01; ``every_step`` records every
    integration step instead. ``trajectory``/``events`` False keep only
    the summary (memory then does not grow with the run).

    {model}

    >>> sim = simulate({{"gamma1": 0.5}}, t_end=10)
    >>> sorted(sim.trajectory)[:3]
    ['phase', 't', 'x1']
    """
    m = _model(params, model)
    if dt_out is not None:
        m["dt_out"] = float(dt_out)
    traj, ev, summary = _native.simulate(
        m, t_start, t_end, bool(every_step), bool(trajectory), bool(events), max_samples, max_events
    )
    return Simulation(traj, ev, summary)


simulate.__doc__ = simulate.__doc__.format(model=_MODEL_DOC)


@dataclass
class Section:
    """A Poincaré section's points (``t, x1, x2[, y1, y2], phase``) and
    its summary (points, failed landings, largest residual)."""

    points: Dict[str, np.ndarray]
    summary: Dict[str, Any]


def poincare(
    params: Optional[Dict[str, float]] = None,
    *,
    t_end: float,
    section: str = "max-x1",
    t_start: float = 0.0,
    **model,
) -> Section:
    """The crossings of a Poincaré section from ``t_start`` to ``t_end``:
    ``"max-x1"`` (local maxima of x1, the seed's Eq. 5), ``"max-y1"``, or
    ``"plane:N1,N2,N3,N4,C[,up|down|both]"``.

    {model}

    >>> s = poincare(t_end=200, t_start=100)
    >>> s.summary["points"] == len(s.points["t"])
    True
    """
    s = Section(*_native.poincare(_model(params, model), section, float(t_start), float(t_end)))
    if s.summary.get("failed_landings"):
        _warn([f"{s.summary['failed_landings']} crossing(s) could not be landed on the section"])
    return s


poincare.__doc__ = poincare.__doc__.format(model=_MODEL_DOC)


def bifurcation(
    params: Optional[Dict[str, float]] = None,
    *,
    sweep: str,
    from_: float,
    to: float,
    steps: int,
    transient: float,
    record: float,
    mode: str = "restart",
    section: str = "max-x1",
    coordinate: str = "x1",
    max_events: int = 10_000_000,
    max_points: int = 500,
    **model,
) -> Dict[str, np.ndarray]:
    """A bifurcation diagram: ``sweep`` (a parameter name) over ``steps +
    1`` values from ``from_`` to ``to``; for each, simulate ``transient``
    then record the section's ``coordinate`` for ``record`` time units
    (the last ``max_points`` kept). ``mode``: ``"restart"`` (every value
    from x0, in parallel) or ``"continue"`` (from the previous value's
    state). A value that fails is a row with ``status`` saying why.

    {model}

    >>> d = bifurcation(sweep="gamma1", from_=0.4, to=0.6, steps=2, transient=50, record=50)
    >>> sorted(set(d["value"]))
    [0.4, 0.5, 0.6]
    """
    table = _native.bifurcation(
        _model(params, model),
        sweep,
        float(from_),
        float(to),
        int(steps),
        mode,
        float(transient),
        float(record),
        section,
        coordinate,
        int(max_events),
        int(max_points),
    )
    failed = [s for s in table["status"] if s != "ok"]
    if failed:
        _warn([f"{len(failed)} value(s) failed; the first: {failed[0]}"])
    return table


bifurcation.__doc__ = bifurcation.__doc__.format(model=_MODEL_DOC)


def lyapunov(
    params: Optional[Dict[str, float]] = None,
    *,
    transient: float,
    t_end: float,
    method: str = "saltation",
    qr_interval: float = 1.0,
    nearby: int = 3,
    nearby_offset: float = 1e-3,
    ratio: int = 20,
    evolve: float = 0.5,
    **model,
) -> Dict[str, Any]:
    """The Lyapunov spectrum after ``transient`` up to ``t_end``:
    ``"saltation"`` (variational equations with saltation matrices at
    every event; with the uncertainty from ``nearby`` runs offset by
    ``nearby_offset``) or ``"series"`` (the seed's estimate from the
    resampled trajectory; ``ratio`` points per step, ``evolve`` time
    between fits). The dict has ``exponents`` and, for ``"saltation"``,
    ``history`` (the running estimates, a table).

    {model}

    >>> sp = lyapunov(transient=50, t_end=300, nearby=0)
    >>> len(sp["exponents"])
    4
    """
    summary, history = _native.lyapunov(
        _model(params, model),
        float(transient),
        float(t_end),
        method,
        float(qr_interval),
        int(nearby),
        float(nearby_offset),
        int(ratio),
        float(evolve),
    )
    summary["exponents"] = [float(v) if not isinstance(v, str) else float(v) for v in summary["exponents"]]
    if history is not None:
        summary["history"] = history
    return summary


lyapunov.__doc__ = lyapunov.__doc__.format(model=_MODEL_DOC)


# ---------------------------------------------------------------------------
# Identification

_IDENTIFY_DOC = """Settings (as the command line's flags): ``tare_s``,
    ``positive``/``negative`` (a form such as ``"linear"``,
    ``"double-exponential"``, ``"stribeck"``, or ``"auto"``),
    ``method`` (``"back-solve"`` or ``"output-error"``), ``coefficient``
    (fit F/N), ``guard_samples``, ``cutoff_hz`` (Hz or ``"auto"``),
    ``stick_threshold_m_per_s``, ``belt_speed_m_per_s`` (one for all) or
    ``belt_speeds_m_per_s`` (one per recording); driven rigs:
    ``identify_mass``, ``symmetric``; tribometers: ``law``
    (``"auto"``, ``"dahl"``, ``"lugre"``, ``"gms"``), ``elements``,
    ``free`` (a list of parameters to fit that the law fixes); reading:
    ``sample_rate_hz``, ``time_column``, ``repair``, ``from_s`` (tables:
    the rows from this time on)."""


def _settings(settings: Dict[str, Any]) -> Dict[str, Any]:
    s = {k: v for k, v in settings.items() if v is not None}
    if "belt_speeds_m_per_s" in s:
        s["belt_speeds_m_per_s"] = [float(v) for v in np.atleast_1d(s["belt_speeds_m_per_s"])]
    return s


def ingest(path: PathLike, rig: PathLike, **settings) -> Dict[str, np.ndarray]:
    """Read, calibrate and condition one recording: the states table
    ``ingest`` writes (``t, x, v, a[, y, vy, ay], friction, normal, v_rel,
    phase`` for belt rigs; ``t, x, v, a, force, v_rel, fitted`` for driven
    rigs), SI units.

    {settings}

    >>> s = ingest("recordings/belt_positive.lvm", "recordings/rig.toml", tare_s=1.0)
    >>> set(s["phase"]) <= {{"stick", "slip+", "slip-"}}
    True
    """
    return _native.ingest(_path(path), _path(rig), _settings(settings))


ingest.__doc__ = ingest.__doc__.format(settings=_IDENTIFY_DOC)


class FrictionModel:
    """A fitted friction model: what a model file (``models/NAME.json``)
    holds, with its branches' curves.

    ``params``, ``stderr`` and ``correlation`` are dicts by branch
    (``"positive"`` for v_rel > 0, ``"negative"``); ``warnings`` every
    warning of the fit; ``data`` the whole model file.

    >>> m = load("models/belt.json")  # doctest: +SKIP
    >>> m.curve([0.01, 0.02])         # doctest: +SKIP
    """

    def __init__(self, native: "_native.NativeModel", warnings: Sequence[str] = ()):
        self._native = native
        self.data: Dict[str, Any] = json.loads(native.to_json())
        self._extra = list(warnings)

    @property
    def branches(self) -> List[str]:
        """The fitted branches, ``"positive"`` first."""
        return [b for b in ("positive", "negative") if b in self.data.get("branches", {})]

    def _per_branch(self, key: str) -> Dict[str, Any]:
        return {b: self.data["branches"][b].get(key) for b in self.branches}

    @property
    def forms(self) -> Dict[str, str]:
        return self._per_branch("form")

    @property
    def params(self) -> Dict[str, Dict[str, float]]:
        return self._per_branch("params")

    @property
    def stderr(self) -> Dict[str, Dict[str, Optional[float]]]:
        """Standard errors (None where the data do not determine one)."""
        return self._per_branch("stderr")

    @property
    def correlation(self) -> Dict[str, Dict[str, float]]:
        return self._per_branch("correlation")

    @property
    def speed_range(self) -> Dict[str, Any]:
        return self._per_branch("speed_range")

    @property
    def static_limits(self) -> Dict[str, Optional[Dict[str, Any]]]:
        """The stick limit each branch takes from the static limits the
        data show (``value``, ``stderr``, ``count`` and ``source``: the mean
        of how many breakaways or output-error cycles, ``curve_static_value``,
        ``reason``), or None where the branch's own static value is its
        stick limit (docs/laws.md)."""
        return self._per_branch("static_limit")

    @property
    def quantity(self) -> str:
        """``"force"`` (newtons) or ``"coefficient"`` (F/N)."""
        return self.data.get("quantity", "force")

    @property
    def regimes(self) -> Dict[str, Optional[str]]:
        """Each recording's regime: ``stick-slip``, ``intermittent``,
        ``steady-sliding``, ``creep`` or ``stuck`` (docs/regimes.md); its
        evidence is in ``data["segments"][name]["regime_evidence"]``."""
        return {k: s.get("regime") for k, s in self.data.get("segments", {}).items()}

    @property
    def sliding_friction(self) -> Dict[str, Dict[str, Any]]:
        """The recordings that slide: their friction ``value`` and
        ``stderr`` (N, signed as v_rel), ``speed_m_per_s`` and, where the
        normal force is known, ``coefficient``."""
        out = {}
        for k, s in self.data.get("segments", {}).items():
            f = s.get("sliding_friction_n")
            if f is not None:
                out[k] = {
                    **f,
                    "speed_m_per_s": s.get("sliding_speed_m_per_s"),
                    "coefficient": s.get("sliding_coefficient"),
                }
        return out

    @property
    def steady_points(self) -> List[Dict[str, Any]]:
        """The steady points a friction map was fitted to (``input``,
        ``speed_m_per_s``, ``friction``, ``stderr``)."""
        return list(self.data.get("fit", {}).get("steady_points", []))

    @property
    def dynamic(self) -> Optional[Dict[str, Any]]:
        """A tribometer's dynamic law (docs/laws.md, "Dynamic laws"):
        ``law``, ``elements``, ``params``, ``stderr`` (cluster-robust by
        stroke), ``statistical_stderr``, ``nrmse`` over the moving samples
        and the static curve's ``static_nrmse``, the presliding measured
        and the law's, every candidate's held-out error and why the choice;
        None for a memoryless model."""
        d = self.data.get("dynamic")
        if d is None:
            return None
        fit = d.get("fit") or {}
        return {
            "law": fit.get("law"),
            "elements": fit.get("elements"),
            "params": dict(fit.get("params", {})),
            "stderr": dict(fit.get("stderr", {})),
            "statistical_stderr": dict(fit.get("statistical_stderr", {})),
            "nrmse": d.get("nrmse_moving"),
            "static_nrmse": d.get("static_nrmse"),
            "measured_presliding": d.get("measured_presliding"),
            "simulated_presliding": d.get("simulated_presliding"),
            "candidates": list(d.get("candidates", [])),
            "reason": d.get("reason"),
        }

    def force_along(self, t, x, force0: float = 0.0):
        """The dynamic law's friction force along the motion ``x`` (m)
        sampled at ``t`` (s), from rest with the force ``force0``, and its
        state variables by name (``z_m`` for LuGre, ``f_n`` for Dahl,
        ``f1_n``, ``slip1``, … for GMS)."""
        t = np.ascontiguousarray(t, dtype=float)
        x = np.ascontiguousarray(x, dtype=float)
        return self._native.force_along(t, x, float(force0))

    @property
    def warnings(self) -> List[str]:
        out = list(self._extra)
        for b in self.branches:
            out.extend(w for w in self.data["branches"][b].get("warnings", []) if w not in out)
        return out

    def _branch_of(self, v: np.ndarray, branch: Optional[str]) -> str:
        if branch is not None:
            return branch
        if np.all(v >= 0) and "positive" in self.branches:
            return "positive"
        if np.all(v <= 0) and "negative" in self.branches:
            return "negative"
        return ""

    def curve(self, v, branch: Optional[str] = None) -> np.ndarray:
        """The friction T(v) at relative speeds ``v`` (m/s): of ``branch``,
        or of the branch each speed's sign selects.

        >>> m.curve(np.linspace(0.001, 0.05, 50), "positive")  # doctest: +SKIP
        """
        v = np.asarray(v, dtype=np.float64)
        flat = np.ascontiguousarray(v.ravel())
        b = self._branch_of(flat, branch)
        if b:
            return self._native.curve(flat, b)[0].reshape(v.shape)
        out = np.empty_like(flat)
        for name, mask in (("positive", flat > 0), ("negative", flat < 0)):
            if mask.any():
                out[mask] = self._native.curve(np.ascontiguousarray(flat[mask]), name)[0]
        out[flat == 0] = np.nan
        return out.reshape(v.shape)

    def band(self, v, branch: str):
        """The 95 % confidence band ``(lower, upper)`` of ``branch`` at
        ``v``, or None when a parameter has no standard error (the fit is
        undetermined)."""
        v = np.ascontiguousarray(np.asarray(v, dtype=np.float64).ravel())
        return self._native.curve(v, branch)[1]

    def save(self, path: PathLike) -> None:
        """Write the model file (atomically)."""
        self._native.save(_path(path))

    def to_json(self) -> str:
        return self._native.to_json()

    def __repr__(self) -> str:
        parts = [f"{b}: {self.forms[b]} {self.params[b]}" for b in self.branches]
        return f"FrictionModel({'; '.join(parts)})"


def load(path: PathLike) -> FrictionModel:
    """Read a model file.

    >>> m = load("models/belt.json")  # doctest: +SKIP
    """
    return FrictionModel(_native.NativeModel.load(_path(path)))


def identify(paths: Union[PathLike, Sequence[PathLike]], rig: PathLike, **settings) -> FrictionModel:
    """Identify one friction model from recordings of one rig (belt rigs:
    the stick-slip back-solve or output-error fit; driven rigs: inverse
    dynamics). Warnings go to :class:`FrictionlabWarning` and
    ``model.warnings``.

    {settings}

    >>> m = identify("recordings/belt_positive.lvm", "recordings/rig.toml", tare_s=1.0, negative=None)  # doctest: +SKIP
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    native, warnings = _native.identify([_path(p) for p in paths], _path(rig), _settings(settings))
    model = FrictionModel(native, warnings)
    _warn(model.warnings)
    return model


identify.__doc__ = identify.__doc__.format(settings=_IDENTIFY_DOC)


def friction_map(
    table: PathLike,
    out: PathLike,
    *,
    positive: str = "auto",
    negative: str = "auto",
    coefficient: bool = False,
) -> FrictionModel:
    """A friction map from a table of steady points (constant-speed
    tests: ``speed_m_per_s``, ``friction_n``, optionally ``stderr_n`` and
    ``normal_n``; docs/regimes.md), written to ``out`` with its figure
    beside it (``NAME.map.svg``, ``.png``), as ``frictionlab friction-map``
    does. ``positive``/``negative``: ``"auto"`` or a form's name."""
    native = _native.friction_map(_path(table), _path(out), positive, negative, coefficient)
    model = FrictionModel(native)
    _warn(model.warnings)
    return model


def compare(
    model: Union[FrictionModel, PathLike],
    recording: PathLike,
    rig: PathLike,
    out_dir: Optional[PathLike] = None,
    *,
    start_s: Optional[float] = None,
    duration_s: Optional[float] = None,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    restart_s: float = 1.0,
    **settings,
) -> Dict[str, Any]:
    """Simulate the model on the rig from the recording's measured state
    and compare: a dict of ``verdict`` (``"pass"``, ``"warn"`` or
    ``"fail"``), ``metrics``, ``warnings`` and ``series`` (the overlay
    table: measured and simulated motion); with ``out_dir``, the report
    folder (``report.html``, figures, ``metrics.json``) is written and
    ``files`` lists it. Settings: ``tare_s``, ``belt_speed_m_per_s``,
    ``sample_rate_hz``, ``time_column``, ``repair``; ``start_s`` and
    ``duration_s`` choose the window; ``restart_s`` is a driven rig's.

    >>> r = compare(m, "recordings/belt_positive.lvm", "recordings/rig.toml")  # doctest: +SKIP
    >>> r["verdict"]  # doctest: +SKIP
    'pass'
    """
    if not isinstance(model, FrictionModel):
        model = load(model)
    window = {"start_s": start_s, "duration_s": duration_s, "rtol": rtol, "atol": atol, "restart_s": restart_s}
    result = _native.compare(
        model._native,
        _path(recording),
        _path(rig),
        None if out_dir is None else _path(out_dir),
        {k: v for k, v in window.items() if v is not None},
        _settings(settings),
    )
    _warn(result["warnings"])
    return result


def run(
    recordings: Optional[Sequence[PathLike]] = None,
    rig: Optional[PathLike] = None,
    *,
    manifest: PathLike = "recordings/run.toml",
    out_dir: PathLike = "report",
    models_dir: PathLike = "models",
    tare_s: Optional[float] = None,
    belt_speeds_m_per_s: Optional[Sequence[float]] = None,
    identify_mass: bool = False,
    symmetric: bool = False,
) -> Dict[str, Any]:
    """``frictionlab run``: identify one model from the recordings (or the
    manifest's), compare and report each; returns what was written (the
    model file, ``index.html``, each report with its verdict).

    >>> out = run(out_dir="/tmp/report", models_dir="/tmp/models")  # doctest: +SKIP
    """
    outcome, warnings = _native.run(
        [_path(r) for r in (recordings or [])],
        None if rig is None else _path(rig),
        _path(manifest),
        _path(out_dir),
        _path(models_dir),
        tare_s,
        [float(v) for v in (belt_speeds_m_per_s or [])],
        bool(identify_mass),
        bool(symmetric),
    )
    _warn(warnings)
    return outcome


__all__ = [
    "AnalysisError",
    "Channel",
    "CompareError",
    "DesignError",
    "Error",
    "FrictionModel",
    "FrictionlabWarning",
    "IdentifyError",
    "ModelFileError",
    "ReadError",
    "Recording",
    "RigError",
    "Section",
    "SettingError",
    "Simulation",
    "SimulationError",
    "bifurcation",
    "compare",
    "differentiate",
    "ellip",
    "ellipord",
    "identify",
    "ingest",
    "load",
    "lyapunov",
    "poincare",
    "read",
    "rsf_emulate",
    "rsf_invert",
    "rsf_simulate",
    "rsf_stick_slip",
    "run",
    "simulate",
    "sosfilt",
    "sosfiltfilt",
    "tv_denoise",
]


# ---------------------------------------------------------------------------
# Rate-and-state friction (docs/rsf.md)


def rsf_simulate(
    a: float,
    b,
    dc_m,
    *,
    dt_out: float,
    mu0: float = 0.6,
    v0_m_per_s: float = 1e-6,
    evolution: str = "ageing",
    regularised: bool = False,
    stiffness_per_m: Optional[float] = None,
    mass_kg: Optional[float] = None,
    stiffness_n_per_m: Optional[float] = None,
    normal_force_n: Optional[float] = None,
    segments=None,
    step=None,
    shs=None,
    rtol: float = 1e-10,
) -> Dict[str, np.ndarray]:
    """Rate-and-state friction on a spring-slider through a load-point
    protocol, as ``frictionlab rsf simulate``: a table (dict of arrays)
    ``t_s, load_point_m, slip_m, mu, v_m_per_s, theta_s[, theta2_s]``.

    ``b`` and ``dc_m`` are a number or two (one or two state variables);
    the slider is quasi-static (``stiffness_per_m`` = k/N in 1/m) or has a
    mass (``mass_kg``, ``stiffness_n_per_m``, ``normal_force_n``, with
    ``regularised=True``); the protocol is ``step=(v1, d1, v2, d2)``,
    ``shs=(v, slide, hold1, ...)`` or ``segments=[(duration_s, speed), ...]``.

    >>> r = rsf_simulate(0.01, 0.015, 10e-6, stiffness_per_m=1e4,
    ...                  step=(1e-6, 20e-6, 10e-6, 300e-6), dt_out=0.5)
    >>> round(float(r["mu"][-1]), 6)  # the new steady state, 0.6 + (a - b) ln 10
    0.588487
    """
    bs = [float(b)] if np.ndim(b) == 0 else [float(x) for x in b]
    dcs = [float(dc_m)] if np.ndim(dc_m) == 0 else [float(x) for x in dc_m]
    return _native.rsf_simulate(
        float(mu0), float(a), bs, dcs, float(v0_m_per_s), evolution, bool(regularised),
        stiffness_per_m, mass_kg, stiffness_n_per_m, normal_force_n,
        None if step is None else [float(x) for x in step],
        None if shs is None else [float(x) for x in shs],
        None if segments is None else [(float(d), float(v)) for d, v in segments],
        float(dt_out), float(rtol),
    )


def rsf_invert(
    t_s,
    load_point_m,
    mu,
    *,
    evolution: str = "ageing",
    states: int = 1,
    stiffness_per_m: Optional[float] = None,
    fit_mu0: bool = False,
    detrend: bool = False,
    sigma: Optional[float] = None,
    segments=None,
    max_iters: int = 100,
) -> Dict[str, Any]:
    """Invert a velocity-step record for rate-and-state parameters, as
    ``frictionlab rsf invert``: the fit (``params`` with ``value`` and
    ``stderr``, ``correlation``, ``chi_square``, ``iterations``,
    ``converged``, ``warnings``, ...) with ``mu_fitted`` the fitted friction.
    The protocol ``segments=[(duration_s, speed), ...]`` from the first
    sample, or found in the load-point displacement (one velocity step).
    Warnings are also issued as Python warnings.
    """
    fit, fitted = _native.rsf_invert(
        np.ascontiguousarray(t_s, dtype=float),
        np.ascontiguousarray(load_point_m, dtype=float),
        np.ascontiguousarray(mu, dtype=float),
        evolution, int(states), stiffness_per_m, bool(fit_mu0), bool(detrend), sigma,
        None if segments is None else [(float(d), float(v)) for d, v in segments],
        int(max_iters),
    )
    fit["mu_fitted"] = fitted
    _warn(fit["warnings"])
    return fit


def rsf_emulate(
    rig,
    out,
    *,
    a: float,
    b,
    dc_m,
    mu0: float = 0.6,
    v0_m_per_s: float = 1e-6,
    evolution: str = "ageing",
    belt_speed_m_per_s: Optional[float] = None,
    duration_s: float = 60.0,
    sample_rate_hz: float = 1000.0,
    warm_s: float = 20.0,
    start_speed_m_per_s: Optional[float] = None,
    noise_volts: float = 0.0,
    seed: int = 1,
) -> Dict[str, Any]:
    """A block-only rig's recording made by a (regularised) rate-and-state
    law on its inertial spring-slider, as ``frictionlab rsf emulate``:
    ``out`` (``t_s`` and the displacement channel in volts, with seeded
    Gaussian noise) and ``out.truth.json`` beside it. From steady sliding
    kicked to 1.2 times the pulling speed after ``warm_s`` of transient, or,
    with ``start_speed_m_per_s``, from a contact aged at that speed, the
    loading recorded (creep twins). Returns what was written (``samples``,
    ``truth``, the files).
    """
    bs = [float(b)] if np.ndim(b) == 0 else [float(x) for x in b]
    dcs = [float(dc_m)] if np.ndim(dc_m) == 0 else [float(x) for x in dc_m]
    return _native.rsf_emulate(
        _path(rig), _path(out),
        (float(mu0), float(a), bs, dcs, float(v0_m_per_s), evolution),
        belt_speed_m_per_s, float(duration_s), float(sample_rate_hz), float(warm_s),
        start_speed_m_per_s, float(noise_volts), int(seed),
    )


def rsf_stick_slip(
    recording,
    rig,
    out,
    *,
    time_column: Optional[str] = None,
    belt_speed_m_per_s: Optional[float] = None,
    evolution: str = "ageing",
    states: int = 1,
    max_iters: int = 60,
    start=None,
    report=None,
) -> Dict[str, Any]:
    """Fit a rate-and-state law to a block-only rig's stick-slip recording
    by output error through the simulator with inertia, as ``frictionlab
    rsf stick-slip`` (docs/rsf.md): returns ``{"fit": ..., "out": ...,
    "report": ...}``, the fit with ``law``, ``stderr`` (statistical),
    ``nrmse``, ``drop`` and ``stick_s`` (measured and simulated medians),
    ``critical_stiffness_per_m``, ``warnings``. ``start`` is a JSON file
    holding a law (a twin's truth, an ``rsf invert`` fit) to start from;
    ``report`` a directory for the report. Warnings are also issued as
    Python warnings.
    """
    done = _native.rsf_stick_slip(
        _path(recording), _path(rig), _path(out), time_column, belt_speed_m_per_s,
        evolution, int(states), int(max_iters),
        None if start is None else _path(start), None if report is None else _path(report),
    )
    _warn(done["fit"]["warnings"])
    return done
