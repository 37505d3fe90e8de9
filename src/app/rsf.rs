//! `frictionlab rsf simulate | invert`: rate-and-state friction on a
//! spring–slider, and the inversion of velocity steps.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::{Error, Result};
use crate::identify::rsf::{invert as invert_step, InvertOptions, RsfFit, StepData};
use crate::identify::state_law::TwinStart;
use crate::model::rsf::{Evolution, RateState, StateParams};
use crate::simulate::rsf::{run, Protocol, RunSettings, Slider};
use crate::table::{Column, Table};

/// A rate-and-state law from the front ends' keywords: one or two state
/// variables, `b` and `dc_m` of equal length.
///
/// # Errors
/// [`Error::Setting`] naming `dc_m` when the lengths differ (the law's own
/// checks run with the simulation).
pub fn law(
    mu0: f64,
    a: f64,
    b: &[f64],
    dc_m: &[f64],
    v0_m_per_s: f64,
    evolution: Evolution,
    regularised: bool,
) -> Result<RateState> {
    if b.len() != dc_m.len() {
        return Err(Error::setting(
            "dc_m",
            format!("{} values", dc_m.len()),
            format!("as many values as b, the state effects ({})", b.len()),
        ));
    }
    Ok(RateState {
        mu0,
        a,
        v0_m_per_s,
        states: b
            .iter()
            .zip(dc_m)
            .map(|(&b, &dc_m)| StateParams { b, dc_m })
            .collect(),
        evolution,
        regularised,
    })
}

/// The slider of the front ends' keywords: quasi-static with
/// `stiffness_per_m`, or with `mass_kg` (and `stiffness_n_per_m`,
/// `normal_force_n`, whose absence the run then names).
///
/// # Errors
/// [`Error::Setting`] when neither or both kinds are given.
pub fn slider(
    stiffness_per_m: Option<f64>,
    mass_kg: Option<f64>,
    stiffness_n_per_m: Option<f64>,
    normal_force_n: Option<f64>,
) -> Result<Slider> {
    match (stiffness_per_m, mass_kg) {
        (Some(k), None) => Ok(Slider::QuasiStatic { stiffness_per_m: k }),
        (None, Some(m)) => Ok(Slider::Inertial {
            mass_kg: m,
            stiffness_n_per_m: stiffness_n_per_m.unwrap_or(f64::NAN),
            normal_force_n: normal_force_n.unwrap_or(f64::NAN),
        }),
        _ => Err(Error::setting(
            "stiffness_per_m",
            "absent",
            "a slider: stiffness_per_m (quasi-static) or mass_kg with stiffness_n_per_m and normal_force_n",
        )),
    }
}

/// The load-point protocol of the front ends' keywords, exactly one of a
/// velocity step (v1, d1, v2, d2), a slide-hold-slide series (v, slide,
/// hold1, …) or segments (duration s, speed m/s).
///
/// # Errors
/// [`Error::Setting`] for none or several, or a step or series of the
/// wrong length.
pub fn protocol(
    step: Option<&[f64]>,
    shs: Option<&[f64]>,
    segments: Option<Vec<(f64, f64)>>,
) -> Result<Protocol> {
    match (step, shs, segments) {
        (Some(s), None, None) => {
            if s.len() != 4 {
                return Err(Error::setting(
                    "step",
                    format!("{} values", s.len()),
                    "v1, d1, v2, d2",
                ));
            }
            Ok(Protocol::velocity_step(s[0], s[1], s[2], s[3]))
        }
        (None, Some(s), None) => {
            if s.len() < 3 {
                return Err(Error::setting(
                    "shs",
                    format!("{} values", s.len()),
                    "v, slide, hold1[, hold2 …]",
                ));
            }
            Ok(Protocol::slide_hold_slide(s[0], s[1], &s[2..]))
        }
        (None, None, Some(segments)) => Ok(Protocol { segments }),
        _ => Err(Error::setting(
            "step",
            "absent or with shs or segments",
            "exactly one protocol: step, shs or segments",
        )),
    }
}

/// A run to simulate.
#[derive(Debug, Clone)]
pub struct SimulateRequest {
    pub law: RateState,
    pub slider: Slider,
    pub protocol: Protocol,
    pub dt_out_s: f64,
    pub rtol: f64,
    pub out: PathBuf,
}

/// What `rsf simulate` did.
#[derive(Debug, Clone, Serialize)]
pub struct SimulateReport {
    pub out: PathBuf,
    pub samples: usize,
    pub duration_s: f64,
    pub steps_accepted: usize,
    pub steps_rejected: usize,
    pub mu_min: f64,
    pub mu_max: f64,
    /// k/N against the critical (Σb − a)/Dc.
    pub stiffness_per_m: f64,
    pub critical_stiffness_per_m: f64,
}

impl fmt::Display for SimulateReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "wrote {} ({} samples over {:.6e} s; {} steps, {} rejected)",
            self.out.display(),
            self.samples,
            self.duration_s,
            self.steps_accepted,
            self.steps_rejected
        )?;
        writeln!(f, "friction {:.6} … {:.6}", self.mu_min, self.mu_max)?;
        let (k, kc) = (self.stiffness_per_m, self.critical_stiffness_per_m);
        write!(
            f,
            "stiffness k/N = {k:.4e} /m against the critical (b − a)/Dc = {kc:.4e} /m: {}",
            if kc <= 0.0 {
                "velocity strengthening, steady sliding is stable"
            } else if k > kc {
                "above it, steady sliding is stable (quasi-static)"
            } else {
                "below it, steady sliding is unstable: stick–slip"
            }
        )
    }
}

/// `rsf simulate`: the run written as CSV or Parquet (`t_s`,
/// `load_point_m`, `slip_m`, `mu`, `v_m_per_s`, `theta_s`[, `theta2_s`]).
///
/// # Errors
/// [`Error::RateState`] for a law, slider or protocol that is not one or a
/// failed integration; [`Error::Table`] for the output.
pub fn simulate(request: &SimulateRequest) -> Result<SimulateReport> {
    let settings = RunSettings {
        rtol: request.rtol,
        ..RunSettings::default()
    };
    let r = run(
        &request.law,
        &request.slider,
        &request.protocol,
        request.dt_out_s,
        &settings,
    )?;
    let (samples, work) = (r.t_s.len(), r.work);
    let (mu_min, mu_max) =
        r.mu.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &m| {
                (a.min(m), b.max(m))
            });
    r.into_table().write(&request.out)?;
    Ok(SimulateReport {
        out: request.out.clone(),
        samples,
        duration_s: request.protocol.duration_s(),
        steps_accepted: work.accepted,
        steps_rejected: work.rejected,
        mu_min,
        mu_max,
        stiffness_per_m: request.slider.stiffness_per_m(),
        critical_stiffness_per_m: request.law.critical_stiffness_per_m(),
    })
}

/// The columns of a velocity-step record and their units.
#[derive(Debug, Clone)]
pub struct StepColumns {
    pub time: String,
    pub displacement: String,
    pub friction: String,
    /// Metres per unit of the displacement column.
    pub displacement_scale: f64,
}

/// An inversion to make.
#[derive(Debug, Clone)]
pub struct InvertRequest {
    pub input: PathBuf,
    pub columns: StepColumns,
    pub protocol: Option<Protocol>,
    pub options: InvertOptions,
    pub out: PathBuf,
    /// The measured and fitted friction (CSV or Parquet).
    pub overlay: Option<PathBuf>,
}

/// What `rsf invert` did.
#[derive(Debug, Clone, Serialize)]
pub struct InvertReport {
    pub input: PathBuf,
    pub out: PathBuf,
    pub fit: RsfFit,
}

impl fmt::Display for InvertReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let fit = &self.fit;
        writeln!(
            f,
            "{}: {} law, {} state variable(s), {} samples; protocol {}",
            self.input.display(),
            fit.law.evolution.name(),
            fit.law.states.len(),
            fit.n,
            fit.protocol
                .iter()
                .map(|(d, v)| format!("{:.4e} m/s for {d:.4} s", v))
                .collect::<Vec<_>>()
                .join(", then ")
        )?;
        for (name, p) in &fit.params {
            if fit.fitted.contains(name) {
                writeln!(f, "  {name:<16} {:>14.6e} ± {:.3e}", p.value, p.stderr)?;
            } else {
                writeln!(f, "  {name:<16} {:>14.6e} (fixed)", p.value)?;
            }
        }
        writeln!(
            f,
            "  rmse {:.4e}, χ² {:.4e} on {} degrees of freedom (reduced {:.4}), {} iterations{}",
            fit.rmse,
            fit.chi_square,
            fit.dof,
            fit.reduced_chi_square,
            fit.iterations,
            if fit.converged { "" } else { ", NOT converged" }
        )?;
        for w in &fit.warnings {
            writeln!(f, "  warning: {w}")?;
        }
        write!(f, "wrote {}", self.out.display())
    }
}

/// Reads the named columns of a table (CSV, tab or semicolon separated
/// text, or Parquet) as finite numbers.
fn read_columns(path: &Path, names: &[&str]) -> Result<Vec<Vec<f64>>> {
    let table = crate::table::read(path)?;
    Ok(names
        .iter()
        .map(|n| crate::table::f64_column(&table, n, path))
        .collect::<std::result::Result<_, _>>()?)
}

/// `rsf invert`: the fit written as JSON, and the overlay when asked.
///
/// # Errors
/// A file that cannot be read or lacks the columns (named with the line),
/// [`Error::RateStateInversion`] for data or options the inversion
/// refuses, or a failure to write.
pub fn invert(request: &InvertRequest) -> Result<InvertReport> {
    let c = &request.columns;
    let columns = read_columns(
        &request.input,
        &[
            c.time.as_str(),
            c.displacement.as_str(),
            c.friction.as_str(),
        ],
    )?;
    let displacement: Vec<f64> = columns[1]
        .iter()
        .map(|x| x * c.displacement_scale)
        .collect();
    let data = StepData {
        t_s: &columns[0],
        load_point_m: &displacement,
        mu: &columns[2],
    };
    let fit = invert_step(&data, request.protocol.as_ref(), &request.options)
        .map_err(|e| Error::from(e).at(&request.input))?;
    write_fit(&request.out, &fit)?;
    if let Some(path) = &request.overlay {
        let residual = fit
            .predicted
            .iter()
            .zip(data.mu)
            .map(|(p, m)| m - p)
            .collect();
        Table::new()
            .with("t_s", Column::F64(columns[0].clone()))
            .with("load_point_m", Column::F64(displacement.clone()))
            .with("mu", Column::F64(columns[2].clone()))
            .with("mu_fitted", Column::F64(fit.predicted.clone()))
            .with("residual", Column::F64(residual))
            .write(path)?;
    }
    Ok(InvertReport {
        input: request.input.clone(),
        out: request.out.clone(),
        fit,
    })
}

/// `rsf stick-slip RECORDING --rig rig.toml`: a rate-and-state law fitted
/// to a block-only rig's stick–slip recording by output error through the
/// simulator ([`crate::identify::state_law`]).
#[derive(Debug, Clone)]
pub struct StickSlipRequest {
    pub recording: PathBuf,
    pub rig: PathBuf,
    /// How the recording is read and conditioned (belt speed, cutoff,
    /// time column), as `identify` takes them.
    pub identify: super::identify::IdentifyRequest,
    pub options: crate::identify::state_law::StateLawOptions,
    /// A law to start from instead of the grid of starts: a JSON file
    /// holding a law (`mu0`, `a`, `v0_m_per_s`, `states`, `evolution`), or
    /// an object with one under `law` (a fit, a twin's truth).
    pub start: Option<PathBuf>,
    /// The fit (JSON).
    pub out: PathBuf,
    /// A report directory: verdict, parameters, figures (SVG, PNG),
    /// `overlay.csv`, `metrics.json` and `report.html`.
    pub report: Option<PathBuf>,
}

/// The law a start file holds (see [`StickSlipRequest::start`]).
///
/// # Errors
/// [`Error::Setting`] naming `start` and the file when it is not JSON or
/// holds no law.
fn start_law(path: &Path) -> Result<RateState> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "read", e))?;
    let bad = |why: String| {
        Error::setting(
            "start",
            path.display(),
            format!("a JSON law (mu0, a, v0_m_per_s, states, evolution), or an object with one under `law`: {why}"),
        )
    };
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let law = value.get("law").cloned().unwrap_or(value);
    serde_json::from_value(law).map_err(|e| bad(e.to_string()))
}

/// What `rsf stick-slip` did.
#[derive(Debug, Clone, Serialize)]
pub struct StickSlipReport {
    pub recording: PathBuf,
    pub out: PathBuf,
    /// The report's directory, when one was written.
    pub report: Option<PathBuf>,
    pub fit: crate::identify::state_law::StateLawFit,
}

impl fmt::Display for StickSlipReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let fit = &self.fit;
        writeln!(
            f,
            "{}: {} law on {} stick–slip cycles ({} samples), {} after {} iterations",
            self.recording.display(),
            fit.law.evolution.name(),
            fit.legs,
            fit.samples,
            fit.stop,
            fit.iterations
        )?;
        let value = |name: &str| match name {
            "mu0" => fit.law.mu0,
            "a" => fit.law.a,
            "b1" => fit.law.states[0].b,
            "dc1_m" => fit.law.states[0].dc_m,
            "b2" => fit.law.states.get(1).map_or(f64::NAN, |s| s.b),
            "dc2_m" => fit.law.states.get(1).map_or(f64::NAN, |s| s.dc_m),
            _ => f64::NAN,
        };
        for (name, se) in &fit.stderr {
            writeln!(
                f,
                "  {name:<10} {:>13.5e} ± {se:.2e} (statistical)",
                value(name)
            )?;
        }
        writeln!(
            f,
            "  displacement restarted at every large stick onset: NRMSE {:.2} % (RMSE {:.3e} m) with a μ0 offset per cycle (their SD {:.2e}); {} (one μ0, the state carried from cycle to cycle)",
            100.0 * fit.nrmse,
            fit.rmse_m,
            fit.cycle_offset_sd,
            if fit.nrmse_predicted.is_finite() {
                format!("{:.2} % predicted", 100.0 * fit.nrmse_predicted)
            } else {
                "the prediction does not simulate through".to_string()
            }
        )?;
        writeln!(
            f,
            "  median drop {:.4} measured, {:.4} simulated; median stick {:.4} s measured, {:.4} s simulated",
            fit.drop.measured, fit.drop.simulated, fit.stick_s.measured, fit.stick_s.simulated
        )?;
        writeln!(
            f,
            "  k/N = {:.4e} /m against the law's critical (b − a)/Dc = {:.4e} ± {:.2e} /m: stick–slip {}",
            fit.stiffness_per_m,
            fit.critical_stiffness_per_m,
            fit.critical_stiffness_stderr_per_m,
            if fit.stiffness_per_m < fit.critical_stiffness_per_m {
                "expected"
            } else {
                "not expected (the spring is stiffer than critical)"
            }
        )?;
        for w in &fit.warnings {
            writeln!(f, "  warning: {w}")?;
        }
        write!(f, "  fit written to {}", self.out.display())?;
        if let Some(dir) = &self.report {
            write!(f, "; report in {}", dir.join("report.html").display())?;
        }
        Ok(())
    }
}

/// Runs `rsf stick-slip`.
///
/// # Errors
/// [`Error`] naming the recording, the rig file or the fit at fault;
/// nothing is written then.
pub fn stick_slip(request: &StickSlipRequest) -> Result<StickSlipReport> {
    // A bad start file is named before the recording is read.
    let start = match request.start.as_deref() {
        Some(path) => Some((start_law(path)?, path)),
        None => None,
    };
    let (rig_file, rig) = super::load_rig(&request.rig)?;
    let name = request.recording.display().to_string();
    let setup = request.identify.setup(&name, &rig_file, &rig, 0, 1)?;
    let states = super::identify::ingest_file(
        &request.recording,
        (&request.rig, &rig_file),
        &setup,
        &request.identify.read,
        None,
    )?;
    let options = match &start {
        Some((law, path)) => request
            .options
            .start_at(law, setup.rig.belt_speed_m_per_s.abs())
            .map_err(|e| Error::from(e).at(path.display().to_string()))?,
        None => request.options,
    };
    let fit = crate::identify::state_law::fit_states(&states, &setup.rig, &options)
        .map_err(|e| Error::from(e).at(&request.recording))?;
    // The report is built before anything is written: a figure that cannot
    // be drawn leaves no fit behind.
    let report = match (&request.report, &fit.run) {
        (Some(dir), Some(run)) => {
            let context = crate::report::state_law::StickSlipContext {
                recording: name.clone(),
                rig: request.rig.display().to_string(),
                rig_values: crate::identify::state_law::SpringSlider::of(&setup.rig)
                    .map_err(|e| Error::from(e).at(&request.rig))?,
                t_s: &states.t,
                x_m: &states.x_raw,
                settings: serde_json::json!({
                    "options": options,
                    "belt_speed_m_per_s": setup.rig.belt_speed_m_per_s,
                }),
            };
            let r = crate::report::state_law::build(&fit, run, &context)
                .map_err(|e| Error::from(e).at(dir.display().to_string()))?;
            Some((dir, r))
        }
        (Some(dir), None) => {
            return Err(Error::setting(
                "report",
                dir.display(),
                "a fit whose law simulates through its legs at the optimum (it did not: no figures to draw)",
            ))
        }
        (None, _) => None,
    };
    write_fit(&request.out, &fit)?;
    if let Some((dir, r)) = report {
        r.write(dir)?;
    }
    Ok(StickSlipReport {
        recording: request.recording.clone(),
        out: request.out.clone(),
        report: request.report.clone(),
        fit,
    })
}

/// Writes a fit as pretty JSON to `out`, atomically.
///
/// # Errors
/// [`Error`] naming `out` where the fit does not serialise or the file
/// cannot be written.
fn write_fit(out: &Path, fit: &impl Serialize) -> Result<()> {
    let json = serde_json::to_string_pretty(fit)
        .map_err(|e| Error::setting("out", out.display(), format!("a serialisable fit ({e})")))?;
    crate::table::write_bytes(out, json.as_bytes())?;
    Ok(())
}

/// What `rsf emulate` simulates and writes.
#[derive(Debug, Clone, PartialEq)]
pub struct EmulateRequest {
    /// A block-only rig file: the slider (mass, spring, normal force, belt
    /// speed) and the displacement channel the recording holds.
    pub rig: PathBuf,
    /// The law (regularised: the slider has a mass).
    pub law: RateState,
    /// The belt speed, m/s, instead of the rig file's.
    pub belt_speed_m_per_s: Option<f64>,
    pub duration_s: f64,
    pub sample_rate_hz: f64,
    /// Transient simulated before the recording starts, s (a kicked
    /// start).
    pub warm_s: f64,
    /// Start from steady sliding at this speed (an aged contact), the load
    /// point stepping to the pulling speed at the first sample, instead of
    /// the kick and the transient.
    pub start_speed_m_per_s: Option<f64>,
    /// Gaussian noise on the channel, volts (standard deviation).
    pub noise_volts: f64,
    pub seed: u64,
    /// The recording (.csv or .parquet: `t_s` and the displacement
    /// channel's column, in volts); its truth beside it, FILE.truth.json.
    pub out: PathBuf,
}

/// The truth of an emulated recording: what made it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EmulateTruth {
    pub law: RateState,
    pub mass_kg: f64,
    pub stiffness_n_per_m: f64,
    pub normal_force_n: f64,
    pub belt_speed_m_per_s: f64,
    pub duration_s: f64,
    pub sample_rate_hz: f64,
    pub warm_s: f64,
    /// How the twin started.
    pub start: TwinStart,
    pub noise_volts: f64,
    pub seed: u64,
    /// (v0·θ/Dc of each state) at the first sample.
    pub psi_start: Vec<f64>,
    /// The stick onsets of the noise-free motion (slip rate falling below
    /// 1 % of the pulling speed), s.
    pub stick_onsets_s: Vec<f64>,
}

/// What `rsf emulate` wrote.
#[derive(Debug, Clone, Serialize)]
pub struct EmulateReport {
    pub out: PathBuf,
    pub truth_file: PathBuf,
    pub samples: usize,
    pub truth: EmulateTruth,
}

impl fmt::Display for EmulateReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} samples at {} Hz, {} stick onsets; wrote {} and {}",
            self.samples,
            self.truth.sample_rate_hz,
            self.truth.stick_onsets_s.len(),
            self.out.display(),
            self.truth_file.display()
        )
    }
}

/// `rsf emulate`: a block-only rig's stick–slip recording made by a
/// rate-and-state law on the inertial spring–slider (from steady sliding
/// kicked to 1.2 times the pulling speed, after a transient), written as
/// the rig's displacement channel in volts with Gaussian noise, and the
/// truth beside it.
///
/// # Errors
/// [`Error`] naming the rig key, setting or law parameter at fault, or the
/// file that cannot be written; nothing is written then.
pub fn emulate(request: &EmulateRequest) -> Result<EmulateReport> {
    let (rig_file, rig) = super::load_rig(&request.rig)?;
    let mut slider = crate::identify::state_law::SpringSlider::of(&rig)
        .map_err(|e| Error::from(e).at(request.rig.display().to_string()))?;
    if let Some(v) = request.belt_speed_m_per_s {
        if !(v.is_finite() && v != 0.0) {
            return Err(Error::setting(
                "belt_speed_m_per_s",
                v,
                "a finite, non-zero speed",
            ));
        }
        slider.belt_speed_m_per_s = v;
    }
    for (name, value, ok, expected) in [
        (
            "duration_s",
            request.duration_s,
            request.duration_s > 0.0,
            "a duration > 0 s",
        ),
        (
            "sample_rate_hz",
            request.sample_rate_hz,
            request.sample_rate_hz > 0.0,
            "a rate > 0 Hz",
        ),
        (
            "warm_s",
            request.warm_s,
            request.start_speed_m_per_s.is_some() || request.warm_s >= 0.05,
            "a transient of at least 0.05 s (the kick)",
        ),
        (
            "noise_volts",
            request.noise_volts,
            request.noise_volts >= 0.0,
            "a standard deviation ≥ 0 V",
        ),
    ] {
        if !(value.is_finite() && ok) {
            return Err(Error::setting(name, value, expected));
        }
    }
    if let Some(v) = request.start_speed_m_per_s {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::setting(
                "start_speed_m_per_s",
                v,
                "a speed > 0 m/s (the steady sliding the contact aged at)",
            ));
        }
    }
    let channel = rig_file.channels.displacement.as_ref().ok_or_else(|| {
        Error::setting(
            "channels.displacement",
            "absent",
            "the displacement channel the recording holds",
        )
    })?;
    let start = TwinStart::of(request.start_speed_m_per_s, request.warm_s);
    let run = slider.twin(
        &request.law,
        (request.duration_s, request.sample_rate_hz),
        start,
        &RunSettings::default(),
    )?;
    let mut noise = crate::acquire::emulate::Noise::new(request.seed);
    let volts: Vec<f64> = run
        .x_m
        .iter()
        .map(|x| {
            channel.volts_per_unit * x
                + channel.offset_volts
                + request.noise_volts * noise.gaussian()
        })
        .collect();
    let threshold = 0.01 * slider.pulling_speed();
    let stick_onsets_s = (1..run.t_s.len())
        .filter(|&k| {
            run.slip_rate_m_per_s[k - 1].abs() >= threshold
                && run.slip_rate_m_per_s[k].abs() < threshold
        })
        .map(|k| run.t_s[k])
        .collect();
    let truth = EmulateTruth {
        law: request.law.clone(),
        mass_kg: slider.mass_kg,
        stiffness_n_per_m: slider.stiffness_n_per_m,
        normal_force_n: slider.normal_force_n,
        belt_speed_m_per_s: slider.belt_speed_m_per_s,
        duration_s: request.duration_s,
        sample_rate_hz: request.sample_rate_hz,
        warm_s: start.warm_s(),
        start,
        noise_volts: request.noise_volts,
        seed: request.seed,
        psi_start: run.psi.iter().map(|p| p[0]).collect(),
        stick_onsets_s,
    };
    let samples = run.t_s.len();
    let table = Table::new()
        .with("t_s", Column::F64(run.t_s))
        .with(&channel.column, Column::F64(volts));
    let truth_file = PathBuf::from(format!("{}.truth.json", request.out.display()));
    table.write(&request.out)?;
    if let Err(e) = write_fit(&truth_file, &truth) {
        // Not one without the other.
        let _ = std::fs::remove_file(&request.out);
        return Err(e);
    }
    Ok(EmulateReport {
        out: request.out.clone(),
        truth_file,
        samples,
        truth,
    })
}
