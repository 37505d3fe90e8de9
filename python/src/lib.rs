//! `frictionlab._native`: the Python package's bindings over the library's
//! typed API (`frictionlab::app` and the stages under it). The package's
//! Python side (`python/frictionlab/`) gives them their signatures,
//! defaults and docstrings; this side converts arrays (numpy, no copy of
//! a contiguous input, none of an output), releases the GIL for the work,
//! checks for Ctrl-C between steps, and turns every error into one of
//! `frictionlab.errors`' exceptions with the library's message.

use std::collections::BTreeMap;
use std::panic::AssertUnwindSafe;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use clap::ValueEnum;
use numpy::{
    Complex64, IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyKeyboardInterrupt, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use frictionlab::acquire::calibrate::Repair;
use frictionlab::acquire::ReadOptions;
use frictionlab::app::settings::IdentifySettings;
use frictionlab::app::{Observer, SimulateSpec};
use frictionlab::condition::{Band, EllipticSpec, Extension, OrderSpec, PadLen, Sos};
use frictionlab::identify::FormChoice;
use frictionlab::model::rig::Auto;
use frictionlab::table::{Column, Table};
use frictionlab::Error;

mod denoise;
mod friction_map;

// ---------------------------------------------------------------------------
// Errors, the GIL and Ctrl-C

/// The `frictionlab.errors` class for an error of the library.
fn error_class(e: &Error) -> &'static str {
    match e.root() {
        Error::Acquire(_) | Error::Table(_) | Error::Io { .. } | Error::Syntax { .. } => {
            "ReadError"
        }
        Error::Rig(_) => "RigError",
        Error::Design(_) => "DesignError",
        Error::Setting { .. }
        | Error::Model(_)
        | Error::Condition(_)
        | Error::Signal { .. }
        | Error::Motions(_) => "SettingError",
        Error::Simulation(_) | Error::Emulate(_) | Error::RateState(_) => "SimulationError",
        Error::Chain(_)
        | Error::Fit(_)
        | Error::Identify(_)
        | Error::Driven(_)
        | Error::RateStateInversion(_) => "IdentifyError",
        Error::ModelFile(_) => "ModelFileError",
        Error::Compare(_) | Error::Report(_) => "CompareError",
        Error::Analysis(_) | Error::Sweep(_) => "AnalysisError",
        _ => "Error",
    }
}

/// The Python exception of `e`, with the library's message.
fn raise(py: Python<'_>, e: &Error) -> PyErr {
    if matches!(e.root(), Error::Interrupted) {
        return PyKeyboardInterrupt::new_err("interrupted");
    }
    raise_as(py, error_class(e), e.to_string())
}

/// An exception of the class `name` of `frictionlab.errors`.
fn raise_as(py: Python<'_>, name: &str, message: String) -> PyErr {
    let made = py
        .import("frictionlab.errors")
        .and_then(|m| m.getattr(name))
        .and_then(|class| class.call1((message.clone(),)));
    match made {
        Ok(value) => PyErr::from_value(value),
        Err(e) => e,
    }
}

/// A `SettingError` (also a `ValueError`) naming the setting.
fn setting_error(
    py: Python<'_>,
    setting: &str,
    value: impl std::fmt::Display,
    expected: &str,
) -> PyErr {
    raise_as(
        py,
        "SettingError",
        format!("{setting}: {value}: expected {expected}"),
    )
}

/// Runs `work` with the GIL released. `work` gets a probe that says
/// whether Python has a signal pending (Ctrl-C): the probe takes the GIL
/// back at most every 50 ms to ask, and the pending exception is raised
/// when the work stops. A panic becomes `frictionlab.errors.Error`.
fn detached<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&mut dyn FnMut() -> bool) -> frictionlab::Result<T> + Send,
) -> PyResult<T> {
    let pending: Mutex<Option<PyErr>> = Mutex::new(None);
    let outcome = py.detach(|| {
        let mut last = Instant::now();
        let mut interrupted = || {
            if last.elapsed() < Duration::from_millis(50) {
                return false;
            }
            last = Instant::now();
            Python::attach(|py| match py.check_signals() {
                Ok(()) => false,
                Err(e) => {
                    if let Ok(mut p) = pending.lock() {
                        *p = Some(e);
                    }
                    true
                }
            })
        };
        std::panic::catch_unwind(AssertUnwindSafe(|| work(&mut interrupted)))
    });
    match outcome {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(e)) => {
            if let Some(p) = pending.into_inner().ok().flatten() {
                return Err(p);
            }
            Err(raise(py, &e))
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_string()))
                .unwrap_or_else(|| "unknown".into());
            Err(raise_as(
                py,
                "Error",
                format!("internal error (a bug of frictionlab; please report it): {what}"),
            ))
        }
    }
}

/// An observer that keeps the warnings and passes the Ctrl-C probe on.
struct Collect<'a> {
    warnings: Vec<String>,
    interrupted: &'a mut dyn FnMut() -> bool,
}

impl Observer for Collect<'_> {
    fn warning(&mut self, message: &str) {
        self.warnings.push(message.to_string());
    }
    fn interrupted(&mut self) -> bool {
        (self.interrupted)()
    }
}

// ---------------------------------------------------------------------------
// Conversions

/// A table as a dict of equal-length numpy arrays (numbers as float64,
/// text as numpy strings): what `pandas.DataFrame(d)` takes.
fn table_dict<'py>(py: Python<'py>, table: Table) -> PyResult<Bound<'py, PyDict>> {
    let numpy = py.import("numpy")?;
    let d = PyDict::new(py);
    for (name, column) in table.columns {
        match column {
            Column::F64(v) => d.set_item(name, v.into_pyarray(py))?,
            Column::Str(v) => {
                d.set_item(name, numpy.call_method1("asarray", (PyList::new(py, v)?,))?)?
            }
            Column::Text(v) => {
                d.set_item(name, numpy.call_method1("asarray", (PyList::new(py, v)?,))?)?
            }
        }
    }
    Ok(d)
}

/// A JSON value as Python objects (by `json.loads`).
fn json_value<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| raise_as(py, "Error", format!("internal error: JSON: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A 1-D array as a slice, copied only when it is not contiguous.
fn samples<'a>(x: &'a PyReadonlyArray1<'_, f64>, copy: &'a mut Vec<f64>) -> &'a [f64] {
    match x.as_slice() {
        Ok(s) => s,
        Err(_) => {
            *copy = x.as_array().to_vec();
            copy
        }
    }
}

/// Parses `text` as a clap value enum of the library (the CLI's names).
fn choice<T: ValueEnum>(py: Python<'_>, setting: &str, text: &str) -> PyResult<T> {
    T::from_str(text, false).map_err(|_| {
        let names: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|v| v.to_possible_value().map(|p| p.get_name().to_string()))
            .collect();
        setting_error(py, setting, text, &format!("one of {}", names.join(", ")))
    })
}

fn repair(py: Python<'_>, text: &str) -> PyResult<Repair> {
    match text {
        "refuse" => Ok(Repair::Refuse),
        "clip" => Ok(Repair::Clip),
        "drop-outliers" => Ok(Repair::DropOutliers),
        _ => Err(setting_error(
            py,
            "repair",
            text,
            "refuse, clip or drop-outliers",
        )),
    }
}

/// Refuses keys of `kwargs` outside `known`, as Python does for a
/// function's keywords.
fn check_keys(kwargs: &Bound<'_, PyDict>, function: &str, known: &[&str]) -> PyResult<()> {
    for key in kwargs.keys() {
        let key: String = key.extract()?;
        if !known.contains(&key.as_str()) {
            return Err(PyTypeError::new_err(format!(
                "{function}() got an unexpected keyword argument '{key}'; it takes {}",
                known.join(", ")
            )));
        }
    }
    Ok(())
}

fn get<'py, T: FromPyObjectOwned<'py>>(
    kwargs: &Bound<'py, PyDict>,
    key: &str,
) -> PyResult<Option<T>> {
    match kwargs.get_item(key)? {
        Some(v) if !v.is_none() => Ok(Some(v.extract::<T>().map_err(Into::into)?)),
        _ => Ok(None),
    }
}

// ---------------------------------------------------------------------------
// Reading recordings

fn read_options(
    py: Python<'_>,
    sample_rate_hz: Option<f64>,
    time_column: Option<String>,
    repair_text: &str,
) -> PyResult<ReadOptions> {
    Ok(ReadOptions {
        sample_rate_hz,
        time_column,
        repair: repair(py, repair_text)?,
        from_s: None,
    })
}

/// The recording's channels and, with a rig file, its calibrated signals.
#[pyfunction]
#[pyo3(signature = (path, rig=None, tare_s=None, sample_rate_hz=None, time_column=None, repair="refuse"))]
fn read<'py>(
    py: Python<'py>,
    path: PathBuf,
    rig: Option<PathBuf>,
    tare_s: Option<f64>,
    sample_rate_hz: Option<f64>,
    time_column: Option<String>,
    repair: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let options = read_options(py, sample_rate_hz, time_column, repair)?;
    enum Calibrated {
        None,
        Belt(frictionlab::acquire::calibrate::Calibrated),
        Driven(frictionlab::acquire::calibrate::CalibratedDriven),
    }
    let (rec, cal) = detached(py, |_| {
        let rec = frictionlab::app::acquire::read(&path, &options, None)?;
        let cal = match &rig {
            None => Calibrated::None,
            Some(r) if frictionlab::driven::is_driven(r)? => {
                let (file, _) = frictionlab::app::driven::load(r)?;
                Calibrated::Driven(frictionlab::acquire::calibrate::calibrate_driven(
                    &rec,
                    &file,
                    tare_s,
                    options.repair,
                )?)
            }
            Some(r) => {
                let (file, _) = frictionlab::app::load_rig(r)?;
                Calibrated::Belt(frictionlab::acquire::calibrate::calibrate_with(
                    &rec,
                    &file,
                    tare_s,
                    options.repair,
                )?)
            }
        };
        Ok((rec, cal))
    })?;
    let d = PyDict::new(py);
    d.set_item("source", rec.source.display().to_string())?;
    d.set_item("format", rec.format.as_str())?;
    d.set_item("segments", rec.segments)?;
    d.set_item("metadata", rec.metadata.clone())?;
    let channels = PyList::empty(py);
    for c in rec.channels {
        let ch = PyDict::new(py);
        ch.set_item("name", c.name)?;
        ch.set_item("unit", c.unit)?;
        ch.set_item("t0_s", c.t0_s)?;
        ch.set_item("dt_s", c.dt_s)?;
        ch.set_item("sample_rate_hz", 1.0 / c.dt_s)?;
        ch.set_item("values", c.values.into_pyarray(py))?;
        channels.append(ch)?;
    }
    d.set_item("channels", channels)?;
    let times =
        |t0: f64, dt: f64, n: usize| -> Vec<f64> { (0..n).map(|i| t0 + i as f64 * dt).collect() };
    match cal {
        Calibrated::None => d.set_item("calibrated", py.None())?,
        Calibrated::Belt(c) => {
            let mut t = Table::new()
                .with("t", Column::F64(c.times()))
                .with("x", Column::F64(c.x_m));
            if let (Some(phi), Some(y)) = (c.phi_rad, c.y_m) {
                t = t.with("phi", Column::F64(phi)).with("y", Column::F64(y));
            }
            d.set_item("calibrated", table_dict(py, t)?)?;
            d.set_item(
                "out_of_range",
                c.out_of_range
                    .iter()
                    .map(|r| r.to_string())
                    .collect::<Vec<_>>(),
            )?;
        }
        Calibrated::Driven(c) => {
            let t = Table::new()
                .with("t", Column::F64(times(c.t0_s, c.dt_s, c.x_m.len())))
                .with("x", Column::F64(c.x_m))
                .with("force", Column::F64(c.force_n));
            d.set_item("calibrated", table_dict(py, t)?)?;
            d.set_item(
                "out_of_range",
                c.out_of_range
                    .iter()
                    .map(|r| r.to_string())
                    .collect::<Vec<_>>(),
            )?;
        }
    }
    Ok(d)
}

// ---------------------------------------------------------------------------
// Filters

fn band(py: Python<'_>, text: &str) -> PyResult<Band> {
    text.parse::<Band>()
        .map_err(|_| setting_error(py, "btype", text, "lowpass, highpass, bandpass or bandstop"))
}

fn sos_of(py: Python<'_>, sos: &PyReadonlyArray2<'_, f64>) -> PyResult<Sos> {
    let shape = sos.shape();
    if shape.len() != 2 || shape[1] != 6 {
        return Err(setting_error(
            py,
            "sos",
            format!("an array of shape {shape:?}"),
            "an array of shape (n_sections, 6)",
        ));
    }
    let a = sos.as_array();
    let sections = a
        .rows()
        .into_iter()
        .map(|r| [r[0], r[1], r[2], r[3], r[4], r[5]])
        .collect();
    Sos::new(sections).map_err(|e| raise(py, &Error::from(e)))
}

fn sos_array<'py>(py: Python<'py>, sos: &Sos) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = sos.sections().iter().map(|s| s.to_vec()).collect();
    PyArray2::from_vec2(py, &rows)
        .map_err(|e| raise_as(py, "Error", format!("internal error: {e}")))
}

/// A digital elliptic design: (sos, zeros, poles, gain).
#[pyfunction]
#[allow(clippy::type_complexity)]
fn ellip_design<'py>(
    py: Python<'py>,
    order: usize,
    rp: f64,
    rs: f64,
    cutoff_hz: Vec<f64>,
    fs: f64,
    btype: &str,
) -> PyResult<(
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<Complex64>>,
    Bound<'py, PyArray1<Complex64>>,
    f64,
)> {
    let spec = EllipticSpec {
        order,
        ripple_db: rp,
        attenuation_db: rs,
        cutoff_hz,
        sample_rate_hz: fs,
        band: band(py, btype)?,
    };
    let design = spec.design().map_err(|e| raise(py, &Error::from(e)))?;
    Ok((
        sos_array(py, &design.sos)?,
        PyArray1::from_vec(py, design.zpk.zeros.clone()),
        PyArray1::from_vec(py, design.zpk.poles.clone()),
        design.zpk.gain,
    ))
}

/// The lowest elliptic order meeting a specification: (order, natural
/// frequencies in the units of fs, band).
#[pyfunction]
fn ellip_order(
    py: Python<'_>,
    passband_hz: Vec<f64>,
    stopband_hz: Vec<f64>,
    rp: f64,
    rs: f64,
    fs: f64,
) -> PyResult<(usize, Vec<f64>, String)> {
    let spec = OrderSpec {
        passband_hz,
        stopband_hz,
        ripple_db: rp,
        attenuation_db: rs,
        sample_rate_hz: fs,
    };
    let o = spec
        .minimum_order()
        .map_err(|e| raise(py, &Error::from(e)))?;
    Ok((o.order, o.natural_hz, o.band.as_str().to_string()))
}

/// Causal filtering; with `zi` (n_sections × 2) also the final states.
#[pyfunction]
#[pyo3(signature = (sos, x, zi=None))]
#[allow(clippy::type_complexity)]
fn sosfilt<'py>(
    py: Python<'py>,
    sos: PyReadonlyArray2<'py, f64>,
    x: PyReadonlyArray1<'py, f64>,
    zi: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Option<Bound<'py, PyArray2<f64>>>)> {
    let sos = sos_of(py, &sos)?;
    let mut copy = Vec::new();
    let x = samples(&x, &mut copy);
    match zi {
        None => {
            let y = detached(py, |_| Ok(sos.filter(x)?))?;
            Ok((y.into_pyarray(py), None))
        }
        Some(zi) => {
            let z = zi.as_array();
            if z.shape() != [sos.sections().len(), 2] {
                return Err(setting_error(
                    py,
                    "zi",
                    format!("an array of shape {:?}", z.shape()),
                    &format!("shape ({}, 2), one pair per section", sos.sections().len()),
                ));
            }
            let mut state: Vec<[f64; 2]> = z.rows().into_iter().map(|r| [r[0], r[1]]).collect();
            let y = detached(py, |_| Ok(sos.filter_from(x, &mut state)?))?;
            let rows: Vec<Vec<f64>> = state.iter().map(|s| s.to_vec()).collect();
            let zf = PyArray2::from_vec2(py, &rows)
                .map_err(|e| raise_as(py, "Error", format!("internal error: {e}")))?;
            Ok((y.into_pyarray(py), Some(zf)))
        }
    }
}

/// Zero-phase filtering; `padtype` odd, even, constant or None (no
/// extension), `padlen` None for SciPy's default.
#[pyfunction]
#[pyo3(signature = (sos, x, padtype=Some("odd"), padlen=None))]
fn sosfiltfilt<'py>(
    py: Python<'py>,
    sos: PyReadonlyArray2<'py, f64>,
    x: PyReadonlyArray1<'py, f64>,
    padtype: Option<&str>,
    padlen: Option<usize>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let sos = sos_of(py, &sos)?;
    let extension = match padtype {
        None => None,
        Some("odd") => Some(Extension::Odd),
        Some("even") => Some(Extension::Even),
        Some("constant") => Some(Extension::Constant),
        Some(other) => {
            return Err(setting_error(
                py,
                "padtype",
                other,
                "'odd', 'even', 'constant' or None",
            ))
        }
    };
    let padlen = match (extension, padlen) {
        (None, _) => PadLen::Samples(0),
        (Some(_), Some(n)) => PadLen::Samples(n),
        (Some(_), None) => PadLen::Scipy,
    };
    let mut copy = Vec::new();
    let x = samples(&x, &mut copy);
    // The output in numpy's own buffer (huge pages for large arrays),
    // every element written before it is returned.
    // SAFETY: `filtfilt_into` writes every element, or fails and the
    // array is dropped unseen.
    let y = unsafe { PyArray1::<f64>::new(py, [x.len()], false) };
    {
        let mut w = y.readwrite();
        let out = w
            .as_slice_mut()
            .map_err(|e| raise_as(py, "Error", format!("internal error: {e}")))?;
        detached(py, |_| {
            Ok(sos.filtfilt_into(x, padlen, extension.unwrap_or_default(), out)?)
        })?;
    }
    Ok(y)
}

/// A derivative: `central` (second-order central differences) or the
/// real derivative through the lag `time_constant_s`, `bilinear` or
/// `backward-euler`.
#[pyfunction]
#[pyo3(signature = (x, dt, method="central", time_constant_s=None))]
fn differentiate<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    dt: f64,
    method: &str,
    time_constant_s: Option<f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    use frictionlab::condition::differentiate::{
        central_difference, real_derivative, Discretisation,
    };
    let discretisation = match method {
        "central" => None,
        other => Some(choice::<Discretisation>(py, "method", other).map_err(|_| {
            setting_error(py, "method", other, "central, bilinear or backward-euler")
        })?),
    };
    if discretisation.is_none() && time_constant_s.is_some() {
        return Err(setting_error(
            py,
            "time_constant_s",
            time_constant_s.unwrap_or_default(),
            "no time constant with method='central' (it is the real derivative's)",
        ));
    }
    let mut copy = Vec::new();
    let x = samples(&x, &mut copy);
    let y = detached(py, |_| {
        let d = match discretisation {
            None => central_difference(x, dt),
            Some(m) => real_derivative(x, dt, time_constant_s.unwrap_or(0.0), m),
        };
        d.map_err(|e| Error::from(frictionlab::condition::ConditionError::from(e)))
    })?;
    Ok(y.into_pyarray(py))
}

// ---------------------------------------------------------------------------
// Rate-and-state friction

/// A rate-and-state run on a spring–slider: the table of `rsf simulate`.
#[pyfunction]
#[pyo3(signature = (mu0, a, b, dc_m, v0_m_per_s, evolution, regularised, stiffness_per_m, mass_kg, stiffness_n_per_m, normal_force_n, step, shs, segments, dt_out, rtol))]
#[allow(clippy::too_many_arguments)]
fn rsf_simulate<'py>(
    py: Python<'py>,
    mu0: f64,
    a: f64,
    b: Vec<f64>,
    dc_m: Vec<f64>,
    v0_m_per_s: f64,
    evolution: &str,
    regularised: bool,
    stiffness_per_m: Option<f64>,
    mass_kg: Option<f64>,
    stiffness_n_per_m: Option<f64>,
    normal_force_n: Option<f64>,
    step: Option<Vec<f64>>,
    shs: Option<Vec<f64>>,
    segments: Option<Vec<(f64, f64)>>,
    dt_out: f64,
    rtol: f64,
) -> PyResult<Bound<'py, PyDict>> {
    use frictionlab::app::rsf as app;
    use frictionlab::model::rsf::Evolution;
    use frictionlab::simulate::rsf::{run, RunSettings};
    let raised = |e: Error| raise(py, &e);
    let evolution = choice::<Evolution>(py, "evolution", evolution)?;
    let law = app::law(mu0, a, &b, &dc_m, v0_m_per_s, evolution, regularised).map_err(raised)?;
    let slider =
        app::slider(stiffness_per_m, mass_kg, stiffness_n_per_m, normal_force_n).map_err(raised)?;
    let protocol = app::protocol(step.as_deref(), shs.as_deref(), segments).map_err(raised)?;
    let settings = RunSettings {
        rtol,
        ..RunSettings::default()
    };
    let r = detached(py, |_| {
        run(&law, &slider, &protocol, dt_out, &settings).map_err(Error::from)
    })?;
    let table = r.into_table();
    table_dict(py, table)
}

/// A stick–slip twin of a rate-and-state law on a block-only rig, as
/// `rsf emulate` writes it: the report (files, samples, truth) as JSON.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn rsf_emulate<'py>(
    py: Python<'py>,
    rig: PathBuf,
    out: PathBuf,
    law: (f64, f64, Vec<f64>, Vec<f64>, f64, String),
    belt_speed_m_per_s: Option<f64>,
    duration_s: f64,
    sample_rate_hz: f64,
    warm_s: f64,
    start_speed_m_per_s: Option<f64>,
    noise_volts: f64,
    seed: u64,
) -> PyResult<Bound<'py, PyAny>> {
    use frictionlab::app::rsf as app;
    use frictionlab::model::rsf::Evolution;
    let raised = |e: Error| raise(py, &e);
    let (mu0, a, b, dc_m, v0_m_per_s, evolution) = law;
    let evolution = choice::<Evolution>(py, "evolution", &evolution)?;
    // The slider has a mass: the law must be defined at v = 0.
    let law = app::law(mu0, a, &b, &dc_m, v0_m_per_s, evolution, true).map_err(raised)?;
    let request = app::EmulateRequest {
        rig,
        law,
        belt_speed_m_per_s,
        duration_s,
        sample_rate_hz,
        warm_s,
        start_speed_m_per_s,
        noise_volts,
        seed,
        out,
    };
    let report = detached(py, |_| app::emulate(&request))?;
    json_value(py, &report)
}

/// A rate-and-state law fitted to a block-only rig's stick–slip recording
/// by output error through the simulator, as `rsf stick-slip`: the fit as
/// JSON (with `report`, a report directory, too).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn rsf_stick_slip<'py>(
    py: Python<'py>,
    recording: PathBuf,
    rig: PathBuf,
    out: PathBuf,
    time_column: Option<String>,
    belt_speed_m_per_s: Option<f64>,
    evolution: &str,
    states: usize,
    max_iters: u64,
    start: Option<PathBuf>,
    report: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    use frictionlab::app::rsf as app;
    use frictionlab::identify::state_law::StateLawOptions;
    use frictionlab::model::rsf::Evolution;
    let request = app::StickSlipRequest {
        recording,
        rig,
        identify: frictionlab::app::identify::IdentifyRequest::reading(
            time_column,
            belt_speed_m_per_s,
        ),
        options: StateLawOptions {
            evolution: choice::<Evolution>(py, "evolution", evolution)?,
            states,
            max_iters,
            ..StateLawOptions::default()
        },
        start,
        out,
        report,
    };
    let done = detached(py, |_| app::stick_slip(&request))?;
    json_value(py, &done)
}

/// The inversion of a velocity step: (the fit as `rsf invert --json`
/// writes it, the fitted friction).
#[pyfunction]
#[pyo3(signature = (t_s, load_point_m, mu, evolution, states, stiffness_per_m, fit_mu0, detrend, sigma, segments, max_iters))]
#[allow(clippy::too_many_arguments)]
fn rsf_invert<'py>(
    py: Python<'py>,
    t_s: PyReadonlyArray1<'py, f64>,
    load_point_m: PyReadonlyArray1<'py, f64>,
    mu: PyReadonlyArray1<'py, f64>,
    evolution: &str,
    states: usize,
    stiffness_per_m: Option<f64>,
    fit_mu0: bool,
    detrend: bool,
    sigma: Option<f64>,
    segments: Option<Vec<(f64, f64)>>,
    max_iters: u64,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyArray1<f64>>)> {
    use frictionlab::identify::rsf::{invert, InvertOptions, StepData};
    use frictionlab::model::rsf::Evolution;
    use frictionlab::simulate::rsf::Protocol;
    let options = InvertOptions {
        evolution: choice::<Evolution>(py, "evolution", evolution)?,
        states,
        stiffness_per_m,
        fit_mu0,
        detrend,
        sigma,
        max_iters,
        ..InvertOptions::default()
    };
    let protocol = segments.map(|segments| Protocol { segments });
    let (mut c1, mut c2, mut c3) = (Vec::new(), Vec::new(), Vec::new());
    let data = StepData {
        t_s: samples(&t_s, &mut c1),
        load_point_m: samples(&load_point_m, &mut c2),
        mu: samples(&mu, &mut c3),
    };
    let fit = detached(py, |_| {
        invert(&data, protocol.as_ref(), &options).map_err(Error::from)
    })?;
    let predicted = fit.predicted.clone();
    Ok((json_value(py, &fit)?, predicted.into_pyarray(py)))
}

// ---------------------------------------------------------------------------
// The model's dynamics

/// The model keywords every dynamics function takes.
const MODEL_KEYS: [&str; 11] = [
    "params",
    "preset",
    "config",
    "law",
    "conventions",
    "contact",
    "rig_kind",
    "x0",
    "rtol",
    "atol",
    "dt_out",
];

/// The simulation spec of the model keywords, layered as the command
/// line's: the preset, then the config file, then the keywords.
fn spec_of(
    py: Python<'_>,
    model: &Bound<'_, PyDict>,
    function: &str,
    extra: &[&str],
) -> PyResult<SimulateSpec> {
    let known: Vec<&str> = MODEL_KEYS.iter().chain(extra).copied().collect();
    check_keys(model, function, &known)?;
    let fail = |e: Error| raise(py, &e);
    let preset: Option<String> = get(model, "preset")?;
    let base = match preset {
        Some(p) => SimulateSpec::preset(choice(py, "preset", &p)?),
        None => SimulateSpec::default(),
    };
    let base = match get::<PathBuf>(model, "config")? {
        Some(path) => base.overlay(SimulateSpec::read(&path).map_err(fail)?),
        None => base,
    };
    let mut flags = SimulateSpec::default();
    if let Some(params) = get::<BTreeMap<String, f64>>(model, "params")? {
        for (name, value) in params {
            flags.set_param(&name, value).map_err(fail)?;
        }
    }
    let parse = |key: &str| -> PyResult<Option<String>> { get(model, key) };
    let option = |e: frictionlab::model::ModelError| raise(py, &Error::from(e));
    if let Some(v) = parse("law")? {
        flags.law = Some(v.parse().map_err(option)?);
    }
    if let Some(v) = parse("conventions")? {
        flags.conventions = Some(v.parse().map_err(option)?);
    }
    if let Some(v) = parse("contact")? {
        flags.contact = Some(v.parse().map_err(option)?);
    }
    if let Some(v) = parse("rig_kind")? {
        flags.rig_kind = Some(v.parse().map_err(option)?);
    }
    flags.x0 = get(model, "x0")?;
    flags.rtol = get(model, "rtol")?;
    flags.atol = get(model, "atol")?;
    flags.dt_out = get(model, "dt_out")?;
    Ok(base.overlay(flags))
}

/// A simulation: (trajectory table, events table, summary).
#[pyfunction]
#[pyo3(signature = (model, t_start, t_end, every_step, trajectory, events, max_samples, max_events))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    model: Bound<'py, PyDict>,
    t_start: Option<f64>,
    t_end: Option<f64>,
    every_step: bool,
    trajectory: bool,
    events: bool,
    max_samples: Option<u64>,
    max_events: Option<u64>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let spec = spec_of(py, &model, "simulate", &[])?.overlay(SimulateSpec {
        t_start,
        t_end,
        ..SimulateSpec::default()
    });
    let record = frictionlab::app::simulate::Record {
        trajectory,
        events,
        every_step,
        max_samples,
        max_events,
    };
    let done = detached(py, |interrupted| {
        frictionlab::app::simulate::simulate_in_memory(&spec, &record, interrupted)
    })?;
    let table = |t: Option<Table>| -> PyResult<Bound<'py, PyAny>> {
        match t {
            Some(t) => Ok(table_dict(py, t)?.into_any()),
            None => Ok(py.None().into_bound(py)),
        }
    };
    Ok((
        table(done.trajectory)?,
        table(done.events)?,
        json_value(py, &done.report)?,
    ))
}

/// A Poincaré section: (points table, summary).
#[pyfunction]
fn poincare<'py>(
    py: Python<'py>,
    model: Bound<'py, PyDict>,
    section: &str,
    t_start: f64,
    t_end: f64,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyAny>)> {
    let spec = spec_of(py, &model, "poincare", &[])?;
    let section: frictionlab::analysis::poincare::Section = section
        .parse()
        .map_err(|e: frictionlab::analysis::AnalysisError| raise(py, &Error::from(e)))?;
    let (report, table) = detached(py, |_| {
        frictionlab::app::dynamics::poincare_points(&spec, section, (t_start, t_end))
    })?;
    Ok((table_dict(py, table)?, json_value(py, &report)?))
}

/// A bifurcation sweep: the table `value, t, x1, x2[, y1, y2], status`.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn bifurcation<'py>(
    py: Python<'py>,
    model: Bound<'py, PyDict>,
    sweep: String,
    from_: f64,
    to: f64,
    steps: usize,
    mode: &str,
    transient: f64,
    record: f64,
    section: &str,
    coordinate: &str,
    max_events: u64,
    max_points: usize,
) -> PyResult<Bound<'py, PyDict>> {
    use frictionlab::app::dynamics::{bifurcation_rows, sweep_table, BifurcationRequest};
    let spec = spec_of(py, &model, "bifurcation", &[])?;
    let request = BifurcationRequest {
        parameter: sweep,
        from: from_,
        to,
        steps,
        mode: choice(py, "mode", mode)?,
        transient,
        record,
        section: section
            .parse()
            .map_err(|e: frictionlab::analysis::AnalysisError| raise(py, &Error::from(e)))?,
        coordinate: choice(py, "coordinate", coordinate)?,
        max_events,
        max_points,
        shard: None,
        out: PathBuf::new(),
        plot: None,
        max_samples: None,
    };
    let table = detached(py, |_| {
        let rows = bifurcation_rows(&spec, &request, &|| {})?;
        Ok(sweep_table(&rows.rows, rows.dim))
    })?;
    table_dict(py, table)
}

/// The Lyapunov spectrum: (summary, convergence history table or None).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn lyapunov<'py>(
    py: Python<'py>,
    model: Bound<'py, PyDict>,
    transient: f64,
    t_end: f64,
    method: &str,
    qr_interval: f64,
    nearby: usize,
    nearby_offset: f64,
    ratio: usize,
    evolve: f64,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let spec = spec_of(py, &model, "lyapunov", &[])?;
    match method {
        "saltation" => {
            let near = frictionlab::analysis::confidence::Nearby {
                count: nearby,
                offset: nearby_offset,
            };
            let sp = detached(py, |_| {
                frictionlab::app::dynamics::lyapunov(
                    &spec,
                    (transient, t_end),
                    qr_interval,
                    near,
                    None,
                )
            })?;
            let dim = sp.exponents.len();
            let mut history =
                Table::new().with("t", Column::F64(sp.history.iter().map(|h| h.0).collect()));
            for k in 0..dim {
                history = history.with(
                    &format!("lambda{}", k + 1),
                    Column::F64(sp.history.iter().map(|h| h.1[k]).collect()),
                );
            }
            Ok((json_value(py, &sp)?, table_dict(py, history)?.into_any()))
        }
        "series" => {
            let settings = frictionlab::analysis::series::SeriesSettings {
                ratio,
                evolve,
                ..Default::default()
            };
            let sp = detached(py, |_| {
                frictionlab::app::dynamics::lyapunov_series(&spec, (transient, t_end), &settings)
            })?;
            Ok((json_value(py, &sp)?, py.None().into_bound(py)))
        }
        other => Err(setting_error(py, "method", other, "saltation or series")),
    }
}

// ---------------------------------------------------------------------------
// Identification, comparison, run

/// The identification keywords (the CLI's flags, by the library's names).
const IDENTIFY_KEYS: [&str; 19] = [
    "tare_s",
    "positive",
    "negative",
    "identify_mass",
    "symmetric",
    "method",
    "coefficient",
    "guard_samples",
    "cutoff_hz",
    "stick_threshold_m_per_s",
    "belt_speed_m_per_s",
    "belt_speeds_m_per_s",
    "sample_rate_hz",
    "time_column",
    "repair",
    "law",
    "elements",
    "free",
    "from_s",
];

fn settings_of(
    py: Python<'_>,
    kw: &Bound<'_, PyDict>,
    function: &str,
) -> PyResult<IdentifySettings> {
    check_keys(kw, function, &IDENTIFY_KEYS)?;
    let form = |key: &str| -> PyResult<Option<FormChoice>> {
        get::<String>(kw, key)?
            .map(|t| choice::<FormChoice>(py, key, &t))
            .transpose()
    };
    let cutoff_hz = match kw.get_item("cutoff_hz")? {
        Some(v) if v.is_none() => None,
        Some(v) => match v.extract::<f64>() {
            Ok(hz) => Some(Auto::Value(hz)),
            Err(_) => match v.extract::<String>() {
                Ok(s) if s == "auto" => Some(Auto::Auto),
                _ => {
                    return Err(setting_error(
                        py,
                        "cutoff_hz",
                        v.repr()?,
                        "a cutoff in Hz or 'auto'",
                    ))
                }
            },
        },
        None => None,
    };
    let mut speeds: Vec<f64> = get::<Vec<f64>>(kw, "belt_speeds_m_per_s")?.unwrap_or_default();
    if let Some(v) = get::<f64>(kw, "belt_speed_m_per_s")? {
        if !speeds.is_empty() {
            return Err(setting_error(
                py,
                "belt_speed_m_per_s",
                v,
                "either belt_speed_m_per_s (one for all) or belt_speeds_m_per_s (one per recording)",
            ));
        }
        speeds.push(v);
    }
    let repair_text: String = get(kw, "repair")?.unwrap_or_else(|| "refuse".into());
    Ok(IdentifySettings {
        tare_s: get(kw, "tare_s")?,
        positive: form("positive")?,
        negative: form("negative")?,
        identify_mass: get(kw, "identify_mass")?.unwrap_or(false),
        symmetric: get(kw, "symmetric")?.unwrap_or(false),
        method: match get::<String>(kw, "method")? {
            Some(m) => choice(py, "method", &m)?,
            None => Default::default(),
        },
        coefficient: get(kw, "coefficient")?.unwrap_or(false),
        guard_samples: get(kw, "guard_samples")?,
        cutoff_hz,
        stick_threshold_m_per_s: get(kw, "stick_threshold_m_per_s")?,
        belt_speeds_m_per_s: speeds,
        read: ReadOptions {
            from_s: get(kw, "from_s")?,
            ..read_options(
                py,
                get(kw, "sample_rate_hz")?,
                get(kw, "time_column")?,
                &repair_text,
            )?
        },
        law: match get::<String>(kw, "law")? {
            Some(text) => {
                Some(text.parse().map_err(|_| {
                    setting_error(py, "law", &text, "one of auto, dahl, lugre, gms")
                })?)
            }
            None => None,
        },
        elements: get(kw, "elements")?,
        free: get::<Vec<String>>(kw, "free")?.unwrap_or_default(),
    })
}

/// The conditioned table `ingest` writes.
#[pyfunction]
fn ingest<'py>(
    py: Python<'py>,
    path: PathBuf,
    rig: PathBuf,
    settings: Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    let settings = settings_of(py, &settings, "ingest")?;
    let table = detached(py, |_| {
        frictionlab::app::settings::ingest_table(&path, &rig, &settings, None)
    })?;
    table_dict(py, table)
}

/// A fitted friction model (a model file in memory).
#[pyclass(name = "NativeModel", module = "frictionlab._native", frozen)]
struct NativeModel {
    inner: frictionlab::identify::FrictionModel,
}

#[pymethods]
impl NativeModel {
    /// Reads a model file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<NativeModel> {
        frictionlab::identify::FrictionModel::read(&path)
            .map(|inner| NativeModel { inner })
            .map_err(|e| raise(py, &e))
    }

    /// Parses a model file's JSON.
    #[staticmethod]
    fn from_json(py: Python<'_>, text: &str) -> PyResult<NativeModel> {
        frictionlab::identify::FrictionModel::parse(text)
            .map(|inner| NativeModel { inner })
            .map_err(|e| raise(py, &Error::from(e)))
    }

    /// The model file's JSON.
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    /// Writes the model file atomically.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        frictionlab::app::identify::write_model(&path, &self.inner).map_err(|e| raise(py, &e))
    }

    /// The branch `branch` at the relative speeds `v`, with its 95 % band
    /// (None when a parameter has no standard error).
    #[allow(clippy::type_complexity)]
    fn curve<'py>(
        &self,
        py: Python<'py>,
        v: PyReadonlyArray1<'py, f64>,
        branch: &str,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Option<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)>,
    )> {
        let fitted = self
            .inner
            .branches()
            .find(|(name, _)| *name == branch)
            .map(|(_, b)| b)
            .ok_or_else(|| {
                let have: Vec<&str> = self.inner.branches().map(|(n, _)| n).collect();
                setting_error(
                    py,
                    "branch",
                    branch,
                    &format!("a branch of the model: {}", have.join(", ")),
                )
            })?;
        let mut copy = Vec::new();
        let speeds = samples(&v, &mut copy);
        let (values, band) = fitted
            .curve_with_band(speeds)
            .map_err(|e| raise(py, &Error::from(e)))?;
        Ok((
            values.into_pyarray(py),
            band.map(|(lo, hi)| (lo.into_pyarray(py), hi.into_pyarray(py))),
        ))
    }

    /// The model's dynamic law along the motion `x` (m) sampled at `t`
    /// (s), from rest with the force `force0`: (force, states by name).
    fn force_along<'py>(
        &self,
        py: Python<'py>,
        t: PyReadonlyArray1<'py, f64>,
        x: PyReadonlyArray1<'py, f64>,
        force0: f64,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyDict>)> {
        let law = self
            .inner
            .dynamic_law()
            .map_err(|e| raise(py, &Error::from(e)))?
            .ok_or_else(|| {
                setting_error(
                    py,
                    "model",
                    "memoryless",
                    "a model with a dynamic law (a tribometer's, identified with law=)",
                )
            })?;
        let (mut ct, mut cx) = (Vec::new(), Vec::new());
        let (t, x) = (samples(&t, &mut ct), samples(&x, &mut cx));
        if t.len() != x.len() {
            return Err(setting_error(
                py,
                "x",
                x.len(),
                &format!("as many positions as times ({})", t.len()),
            ));
        }
        let along = law.along(t, x, force0);
        let states = PyDict::new(py);
        for (name, values) in law
            .law
            .def()
            .state_names(law.elements)
            .into_iter()
            .zip(along.states)
        {
            states.set_item(name, values.into_pyarray(py))?;
        }
        Ok((along.force.into_pyarray(py), states))
    }
}

/// Identifies one model from recordings: (model, warnings).
#[pyfunction]
fn identify<'py>(
    py: Python<'py>,
    paths: Vec<PathBuf>,
    rig: PathBuf,
    settings: Bound<'py, PyDict>,
) -> PyResult<(NativeModel, Vec<String>)> {
    let settings = settings_of(py, &settings, "identify")?;
    let (inner, warnings) = detached(py, |interrupted| {
        let mut observer = Collect {
            warnings: Vec::new(),
            interrupted,
        };
        let model =
            frictionlab::app::settings::identify_model(&paths, &rig, &settings, &mut observer)?;
        Ok((model, observer.warnings))
    })?;
    Ok((NativeModel { inner }, warnings))
}

/// Compares a model with one recording: a dict of the verdict, metrics,
/// warnings and series; with `out_dir`, the report folder too.
#[pyfunction]
#[pyo3(signature = (model, recording, rig, out_dir, compare, settings))]
fn compare<'py>(
    py: Python<'py>,
    model: &NativeModel,
    recording: PathBuf,
    rig: PathBuf,
    out_dir: Option<PathBuf>,
    compare: Bound<'py, PyDict>,
    settings: Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    check_keys(
        &compare,
        "compare",
        &["start_s", "duration_s", "rtol", "atol", "restart_s"],
    )?;
    let settings = settings_of(py, &settings, "compare")?;
    let default = frictionlab::app::settings::CompareWindow::default();
    let window = frictionlab::app::settings::CompareWindow {
        belt: frictionlab::compare::CompareSettings {
            start_s: get(&compare, "start_s")?,
            duration_s: get(&compare, "duration_s")?,
            rtol: get(&compare, "rtol")?.unwrap_or(default.belt.rtol),
            atol: get(&compare, "atol")?.unwrap_or(default.belt.atol),
        },
        restart_s: get(&compare, "restart_s")?.unwrap_or(default.restart_s),
    };
    let name = "(in memory)";
    let model = &model.inner;
    let (report, metrics, files) = detached(py, |_| {
        let (report, metrics) = frictionlab::app::settings::compare_model(
            model, name, &recording, &rig, &settings, &window, None,
        )?;
        let files = match &out_dir {
            Some(dir) => frictionlab::app::compare::write_report(&report, dir)?,
            None => Vec::new(),
        };
        Ok((report, metrics, files))
    })?;
    let d = PyDict::new(py);
    d.set_item("verdict", json_value(py, &report.metrics["verdict"])?)?;
    d.set_item("metrics", json_value(py, &metrics)?)?;
    d.set_item("report_metrics", json_value(py, &report.metrics)?)?;
    d.set_item("warnings", report.warnings.clone())?;
    d.set_item("series", table_dict(py, report.overlay)?)?;
    d.set_item(
        "files",
        files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>(),
    )?;
    Ok(d)
}

/// `run`: identify, compare and report, as the command line's.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn run<'py>(
    py: Python<'py>,
    recordings: Vec<PathBuf>,
    rig: Option<PathBuf>,
    manifest: PathBuf,
    out_dir: PathBuf,
    models_dir: PathBuf,
    tare_s: Option<f64>,
    belt_speeds_m_per_s: Vec<f64>,
    identify_mass: bool,
    symmetric: bool,
) -> PyResult<(Bound<'py, PyAny>, Vec<String>)> {
    let (outcome, warnings) = detached(py, |interrupted| {
        let plan = frictionlab::app::compare::RunPlan::of(
            &recordings,
            rig.as_deref(),
            (&manifest, &models_dir, &out_dir),
            tare_s,
            &belt_speeds_m_per_s,
        )?;
        let mut observer = Collect {
            warnings: Vec::new(),
            interrupted,
        };
        let outcome =
            frictionlab::app::settings::run_any(&plan, identify_mass, symmetric, &mut observer)?;
        Ok((outcome, observer.warnings))
    })?;
    Ok((json_value(py, &outcome)?, warnings))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(ellip_design, m)?)?;
    m.add_function(wrap_pyfunction!(ellip_order, m)?)?;
    m.add_function(wrap_pyfunction!(sosfilt, m)?)?;
    m.add_function(wrap_pyfunction!(sosfiltfilt, m)?)?;
    m.add_function(wrap_pyfunction!(differentiate, m)?)?;
    m.add_function(wrap_pyfunction!(denoise::tv_denoise, m)?)?;
    m.add_function(wrap_pyfunction!(friction_map::friction_map, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(poincare, m)?)?;
    m.add_function(wrap_pyfunction!(bifurcation, m)?)?;
    m.add_function(wrap_pyfunction!(lyapunov, m)?)?;
    m.add_function(wrap_pyfunction!(ingest, m)?)?;
    m.add_function(wrap_pyfunction!(identify, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(rsf_simulate, m)?)?;
    m.add_function(wrap_pyfunction!(rsf_invert, m)?)?;
    m.add_function(wrap_pyfunction!(rsf_emulate, m)?)?;
    m.add_function(wrap_pyfunction!(rsf_stick_slip, m)?)?;
    m.add_class::<NativeModel>()?;
    Ok(())
}
