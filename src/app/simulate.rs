//! `frictionlab simulate` and `params`: a simulation spec layered from a
//! config file and flags, the run, its tables; a rig's nondimensional
//! parameters.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use super::load_rig;
use crate::error::{read_text, Error, Result};
use crate::model::rig::Scales;
use crate::model::FrictionLaw;
use crate::model::{
    Contact, Conventions, LawKind, Model, ModelError, Params, RigKind, PARAM_NAMES,
};
use crate::simulate::{EventLog, Phase, Settings, Simulator, Stats, Summary, TrajectoryRecorder};
use crate::table::{Column, Table};

/// Everything that defines a simulation; every field optional so that a
/// config file and command-line flags can be layered (flags win).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SimulateSpec {
    pub params: BTreeMap<String, f64>,
    pub law: Option<LawKind>,
    pub conventions: Option<Conventions>,
    pub contact: Option<Contact>,
    pub rig_kind: Option<RigKind>,
    pub x0: Option<Vec<f64>>,
    pub t_start: Option<f64>,
    pub t_end: Option<f64>,
    pub dt_out: Option<f64>,
    pub rtol: Option<f64>,
    pub atol: Option<f64>,
}

/// The keys a config file may hold besides the parameter names.
const SPEC_KEYS: [&str; 10] = [
    "law",
    "conventions",
    "contact",
    "rig_kind",
    "x0",
    "t_start",
    "t_end",
    "dt_out",
    "rtol",
    "atol",
];

impl SimulateSpec {
    /// Reads a `model.toml`: parameter names and the option keys of
    /// [`SimulateSpec`] at the top level. Unknown keys are errors.
    ///
    /// # Errors
    /// [`Error::Io`], or [`Error::Syntax`] naming the file and key.
    pub fn read(path: &Path) -> Result<SimulateSpec> {
        Self::parse(&read_text(path)?, path)
    }

    /// Parses config text; `origin` names it in messages.
    ///
    /// # Errors
    /// [`Error::Syntax`] naming the key at fault.
    pub fn parse(text: &str, origin: &Path) -> Result<SimulateSpec> {
        let spec_error = |message: String| Error::Syntax {
            path: origin.to_path_buf(),
            message,
        };
        let table: toml::Table =
            toml::from_str(text).map_err(|e| spec_error(e.to_string().trim_end().to_string()))?;
        let mut spec = SimulateSpec::default();
        for (key, value) in table {
            let number = || match &value {
                toml::Value::Float(f) => Ok(*f),
                toml::Value::Integer(i) => Ok(*i as f64),
                _ => Err(spec_error(format!("`{key}`: expected a number"))),
            };
            let text = || match &value {
                toml::Value::String(s) => Ok(s.clone()),
                _ => Err(spec_error(format!("`{key}`: expected a string"))),
            };
            let option = |e: ModelError| spec_error(e.to_string());
            match key.as_str() {
                k if PARAM_NAMES.contains(&k) => {
                    spec.params.insert(key.clone(), number()?);
                }
                "law" => spec.law = Some(text()?.parse().map_err(option)?),
                "conventions" => spec.conventions = Some(text()?.parse().map_err(option)?),
                "contact" => spec.contact = Some(text()?.parse().map_err(option)?),
                "rig_kind" => spec.rig_kind = Some(text()?.parse().map_err(option)?),
                "x0" => {
                    let arr = value
                        .as_array()
                        .ok_or_else(|| spec_error("`x0`: expected an array of numbers".into()))?;
                    let mut x0 = Vec::new();
                    for v in arr {
                        x0.push(match v {
                            toml::Value::Float(f) => *f,
                            toml::Value::Integer(i) => *i as f64,
                            _ => return Err(spec_error("`x0`: expected numbers".into())),
                        });
                    }
                    spec.x0 = Some(x0);
                }
                "t_start" => spec.t_start = Some(number()?),
                "t_end" => spec.t_end = Some(number()?),
                "dt_out" => spec.dt_out = Some(number()?),
                "rtol" => spec.rtol = Some(number()?),
                "atol" => spec.atol = Some(number()?),
                _ => {
                    return Err(spec_error(format!(
                        "unknown key `{key}`; expected a parameter ({}) or one of {}",
                        PARAM_NAMES.join(", "),
                        SPEC_KEYS.join(", ")
                    )))
                }
            }
        }
        Ok(spec)
    }

    /// The spec of a named variant of a caption's set: its parameters,
    /// law, conventions, contact and initial state.
    pub fn preset(preset: crate::model::paper::Preset) -> SimulateSpec {
        SimulateSpec {
            params: preset
                .set()
                .iter()
                .map(|(k, v)| ((*k).to_string(), *v))
                .collect(),
            law: Some(preset.law()),
            conventions: Some(preset.conventions()),
            contact: Some(preset.contact()),
            x0: Some(preset.x0().to_vec()),
            ..SimulateSpec::default()
        }
    }

    /// Sets the parameter `name` (one of [`PARAM_NAMES`]) to `value`.
    ///
    /// # Errors
    /// [`crate::model::ModelError::UnknownParameter`] for a name that is
    /// not a parameter.
    pub fn set_param(&mut self, name: &str, value: f64) -> Result<()> {
        if !PARAM_NAMES.contains(&name) {
            return Err(ModelError::UnknownParameter {
                name: name.to_string(),
                known: PARAM_NAMES.join(", "),
            }
            .into());
        }
        self.params.insert(name.to_string(), value);
        Ok(())
    }

    /// `self` with every field `over` sets replaced by it.
    pub fn overlay(mut self, over: SimulateSpec) -> SimulateSpec {
        self.params.extend(over.params);
        macro_rules! take {
            ($($f:ident),+) => { $( if over.$f.is_some() { self.$f = over.$f; } )+ };
        }
        take!(
            law,
            conventions,
            contact,
            rig_kind,
            x0,
            t_start,
            t_end,
            dt_out,
            rtol,
            atol
        );
        self
    }

    /// The model this spec describes (defaults: Fig. 6 parameters, μ1,
    /// derived, unilateral, two-dof).
    ///
    /// # Errors
    /// [`ModelError`] naming the bad parameter.
    pub fn model(&self) -> Result<Model, ModelError> {
        let mut p = Params::default();
        for (name, value) in &self.params {
            p.set(name, *value)?;
        }
        Model::new(
            p,
            self.law.unwrap_or_default(),
            self.rig_kind.unwrap_or_default(),
            self.conventions.unwrap_or_default(),
            self.contact.unwrap_or_default(),
        )
    }
}

/// How to record a simulation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outputs {
    pub trajectory: Option<PathBuf>,
    pub events: Option<PathBuf>,
    /// Record every step instead of the uniform grid.
    pub every_step: bool,
    /// Most trajectory rows written ([`MAX_SAMPLES`] if not given).
    pub max_samples: Option<u64>,
    /// Most events simulated ([`default_max_events`] if not given).
    pub max_events: Option<u64>,
}

/// Most rows of a trajectory table unless raised: 10⁷ rows are about 0.5 GB
/// in memory and as CSV.
pub const MAX_SAMPLES: u64 = 10_000_000;

/// The event budget of a run over `span` time units unless one is given:
/// 100 events per time unit (a stick-slip cycle of the seed's models has
/// 2–6 events over about 2π), at least 10⁵ and at most 10⁷ (about a minute).
pub fn default_max_events(span: f64) -> u64 {
    (100.0 * span).clamp(1e5, 1e7) as u64
}

/// The `--json` summary of `simulate`.
#[derive(Debug, Clone, Serialize)]
pub struct SimulateReport {
    pub law: &'static str,
    pub conventions: Conventions,
    pub contact: Contact,
    pub rig_kind: RigKind,
    pub t_start: f64,
    pub t_end: f64,
    pub rtol: f64,
    pub atol: f64,
    /// Events per kind within [t_start, t_end].
    pub events: BTreeMap<&'static str, u64>,
    /// Fraction of [t_start, t_end] spent sticking.
    pub stick_fraction: f64,
    pub steps: u64,
    pub rejected_steps: u64,
    pub rhs_evaluations: u64,
    /// Wall time of the integration alone (not of writing files).
    pub wall_time_s: f64,
    pub rows_written: usize,
    /// Where the trajectory and the events went (not in the JSON summary).
    #[serde(skip)]
    pub trajectory: Option<PathBuf>,
    #[serde(skip)]
    pub events_file: Option<PathBuf>,
    pub final_time: f64,
    pub final_state: Vec<f64>,
    pub final_phase: Phase,
}

/// What to keep of a simulation in memory.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    /// Keep the trajectory (on the uniform grid, or every step).
    pub trajectory: bool,
    /// Keep the events.
    pub events: bool,
    /// Record every step instead of the uniform grid.
    pub every_step: bool,
    /// Most trajectory rows ([`MAX_SAMPLES`] if not given).
    pub max_samples: Option<u64>,
    /// Most events simulated ([`default_max_events`] if not given).
    pub max_events: Option<u64>,
}

/// A simulation's summary and what was kept of it.
#[derive(Debug, Clone)]
pub struct Simulated {
    pub report: SimulateReport,
    /// `t, x1, x2[, y1, y2], phase` ([`trajectory_table`]).
    pub trajectory: Option<Table>,
    /// `t, kind, x1, x2[, y1, y2]` ([`events_table`]).
    pub events: Option<Table>,
}

/// Steps `sim` to its end, asking `interrupted` every 1024 steps.
fn drive(
    sim: &mut Simulator,
    sink: &mut impl crate::simulate::Sink,
    interrupted: &mut dyn FnMut() -> bool,
) -> Result<Stats> {
    let mut steps = 0u32;
    while sim.step(sink)? != crate::simulate::StepOutcome::End {
        steps = steps.wrapping_add(1);
        if steps % 1024 == 0 && interrupted() {
            return Err(Error::Interrupted);
        }
    }
    Ok(sim.stats())
}

/// Runs a simulation in memory: builds the model, integrates (asking
/// `interrupted` as it goes), and keeps what `record` asks for.
///
/// # Errors
/// Any [`Error`]; [`Error::Interrupted`] when `interrupted` says so.
pub fn simulate_in_memory(
    spec: &SimulateSpec,
    record: &Record,
    interrupted: &mut dyn FnMut() -> bool,
) -> Result<Simulated> {
    let model = spec.model()?;
    let dim = model.dim();
    let x0 = spec.x0.clone().unwrap_or_else(|| vec![0.0; dim]);
    let t_start = spec.t_start.unwrap_or(0.0);
    let dt_out = spec.dt_out.unwrap_or(0.01);
    let settings = run_settings(spec, record, t_start, dt_out)?;
    let mut sim = Simulator::new(model.clone(), &x0, 0.0, settings)?;
    let mut traj = if record.every_step {
        TrajectoryRecorder::every_step(t_start)
    } else {
        TrajectoryRecorder::uniform(t_start, dt_out)
    };
    let mut log = EventLog::from(t_start);
    let mut summary = Summary::from(t_start);
    let started = Instant::now();
    // Only what is kept is recorded: otherwise memory does not grow with
    // the run's length.
    let stats: Stats = match (record.trajectory, record.events) {
        (true, true) => drive(
            &mut sim,
            &mut (&mut traj, &mut log, &mut summary),
            interrupted,
        )?,
        (true, false) => drive(&mut sim, &mut (&mut traj, &mut summary), interrupted)?,
        (false, true) => drive(&mut sim, &mut (&mut log, &mut summary), interrupted)?,
        (false, false) => drive(&mut sim, &mut summary, interrupted)?,
    };
    let wall = started.elapsed().as_secs_f64();
    traj.finish(sim.time(), sim.state(), sim.phase());
    let report = SimulateReport {
        law: model.law.name(),
        conventions: model.conventions,
        contact: model.contact,
        rig_kind: model.rig,
        t_start,
        t_end: settings.t_end,
        rtol: settings.rtol,
        atol: settings.atol,
        events: summary.counts(),
        stick_fraction: summary.stick_fraction(),
        steps: stats.steps,
        rejected_steps: stats.rejected,
        rhs_evaluations: stats.evaluations,
        wall_time_s: wall,
        rows_written: if record.trajectory { traj.len() } else { 0 },
        trajectory: None,
        events_file: None,
        final_time: sim.time(),
        final_state: sim.state()[..dim].to_vec(),
        final_phase: sim.phase(),
    };
    Ok(Simulated {
        report,
        trajectory: record.trajectory.then(|| trajectory_table(&traj, dim)),
        events: record.events.then(|| events_table(&log, dim)),
    })
}

/// The simulator's settings for the spec and what is recorded: the spec's
/// tolerances and end time, a step budget when every step is a row, and
/// an event budget; refuses a start outside [0, t_end], an output step
/// that is not positive, and a trajectory of more rows than allowed.
fn run_settings(
    spec: &SimulateSpec,
    record: &Record,
    t_start: f64,
    dt_out: f64,
) -> Result<Settings> {
    let defaults = Settings::default();
    let settings = Settings {
        rtol: spec.rtol.unwrap_or(defaults.rtol),
        atol: spec.atol.unwrap_or(defaults.atol),
        t_end: spec.t_end.unwrap_or(defaults.t_end),
        ..defaults
    };
    if !(t_start.is_finite() && t_start >= 0.0 && t_start <= settings.t_end) {
        return Err(Error::setting(
            "t_start",
            t_start,
            format!("0 ≤ t_start ≤ t_end = {}", settings.t_end),
        ));
    }
    if !(dt_out.is_finite() && dt_out > 0.0) {
        return Err(Error::setting("dt_out", dt_out, "a positive step"));
    }
    let max_samples = record.max_samples.unwrap_or(MAX_SAMPLES);
    if record.trajectory && !record.every_step {
        let rows = ((settings.t_end - t_start) / dt_out).floor() + 2.0;
        if rows > max_samples as f64 {
            return Err(Error::setting(
                "max_samples",
                max_samples,
                format!(
                    "at least the {rows:.0} rows the trajectory would have from t_start = \
                     {t_start} to t_end = {} at dt_out = {dt_out} (raise it to write them)",
                    settings.t_end
                ),
            ));
        }
    }
    Ok(Settings {
        // Every step is a row: the step budget bounds the table.
        max_steps: (record.trajectory && record.every_step).then_some(max_samples),
        max_events: Some(
            record
                .max_events
                .unwrap_or_else(|| default_max_events(settings.t_end)),
        ),
        ..settings
    })
}

/// Runs `simulate`: builds the model, integrates, writes the outputs.
///
/// # Errors
/// Any [`Error`]; no output file is left half written.
pub fn simulate(spec: &SimulateSpec, outputs: &Outputs) -> Result<SimulateReport> {
    for path in [&outputs.trajectory, &outputs.events].into_iter().flatten() {
        crate::table::Format::of(path)?;
    }
    let record = Record {
        trajectory: outputs.trajectory.is_some(),
        events: outputs.events.is_some(),
        every_step: outputs.every_step,
        max_samples: outputs.max_samples,
        max_events: outputs.max_events,
    };
    let mut done = simulate_in_memory(spec, &record, &mut || false)?;
    if let (Some(path), Some(table)) = (&outputs.trajectory, &done.trajectory) {
        table.write(path)?;
    }
    if let (Some(path), Some(table)) = (&outputs.events, &done.events) {
        table.write(path)?;
    }
    done.report.trajectory = outputs.trajectory.clone();
    done.report.events_file = outputs.events.clone();
    Ok(done.report)
}

const STATE_NAMES: [&str; 4] = ["x1", "x2", "y1", "y2"];

/// Columns `t, x1, x2[, y1, y2], phase`.
pub fn trajectory_table(traj: &TrajectoryRecorder, dim: usize) -> Table {
    let mut t = Table::new().with("t", Column::F64(traj.t.clone()));
    for (i, name) in STATE_NAMES.iter().enumerate().take(dim) {
        t = t.with(name, Column::F64(traj.x.iter().map(|x| x[i]).collect()));
    }
    t.with(
        "phase",
        Column::Str(traj.phase.iter().map(|p| p.as_str()).collect()),
    )
}

/// Columns `t, kind, x1, x2[, y1, y2]`.
pub fn events_table(log: &EventLog, dim: usize) -> Table {
    let ev = &log.events;
    let mut t = Table::new()
        .with("t", Column::F64(ev.iter().map(|e| e.t).collect()))
        .with(
            "kind",
            Column::Str(ev.iter().map(|e| e.kind.as_str()).collect()),
        );
    for (i, name) in STATE_NAMES.iter().enumerate().take(dim) {
        t = t.with(name, Column::F64(ev.iter().map(|e| e.state[i]).collect()));
    }
    t
}

/// What `params --rig` reports.
#[derive(Debug, Clone, Serialize)]
pub struct ParamsReport {
    pub rig: PathBuf,
    pub kind: RigKind,
    /// Nondimensional parameters of the rig (law parameters are not the
    /// rig's and are omitted).
    pub params: BTreeMap<&'static str, f64>,
    pub scales: Scales,
}

/// Runs `params --rig FILE`.
///
/// # Errors
/// [`Error::Rig`] naming the file and key.
pub fn params(rig_path: &Path) -> Result<ParamsReport> {
    let (_, rig) = load_rig(rig_path)?;
    let p = rig.params();
    let names = rig.kind.param_names();
    let params = names
        .iter()
        .map(|&n| (n, p.get(n).expect("known parameter")))
        .collect();
    Ok(ParamsReport {
        rig: rig_path.to_path_buf(),
        kind: rig.kind,
        params,
        scales: rig.scales(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_keys_are_checked_and_flags_win() {
        let spec = SimulateSpec::parse(
            "alpha1 = 3\nlaw = \"mu2\"\nx0 = [0, 0.6, 0, 0]\nt_end = 150\n",
            Path::new("model.toml"),
        )
        .unwrap();
        assert_eq!(spec.params["alpha1"], 3.0);
        assert_eq!(spec.law, Some(LawKind::Mu2));
        let mut flags = SimulateSpec::default();
        flags.set_param("alpha1", 2.5).unwrap();
        let merged = spec.overlay(flags);
        assert_eq!(merged.params["alpha1"], 2.5);
        assert_eq!(merged.t_end, Some(150.0));

        let e = SimulateSpec::parse("alpha_1 = 3\n", Path::new("model.toml")).unwrap_err();
        assert!(e.to_string().contains("model.toml") && e.to_string().contains("alpha_1"));
        let e = SimulateSpec::parse("law = \"mu7\"\n", Path::new("model.toml")).unwrap_err();
        assert!(e.to_string().contains("mu7"), "{e}");
        let mut s = SimulateSpec::default();
        assert!(s.set_param("gamma9", 1.0).is_err());
        assert!(s.set_param("gamma1", 1.0).is_ok());
    }
}
