//! Simulated versus measured motion (the seed's Sec. 4.3, Fig. 19).
//!
//! The fitted law (physical units) is made nondimensional with the rig's
//! scales (MODEL.md: forces by μ0·N0, velocities by L·ω), simulated on the
//! rig from the measured state at the chosen start sample, sampled on the
//! measurement's own time grid, and compared with the measurement.
//!
//! The simulation is a free run: nothing pulls it back towards the
//! measurement, so a small error in the stick-slip period shows as a phase
//! drift that grows along the window. The metrics therefore give both the
//! raw differences and those after the best constant time shift
//! (the phase lag), and period, amplitude and phase-plane measures that do
//! not depend on phase at all.

pub mod tribometer;

use std::collections::BTreeMap;

use serde::Serialize;

use crate::acquire::calibrate::Calibrated;
use crate::identify::chain::{ChainSettings, States};
use crate::identify::FrictionModel;
use crate::model::laws::Asymmetric;
use crate::model::rig::PhysicalRig;
use crate::model::{Contact, Conventions, Model};
use crate::simulate::{EventKind, EventLog, Phase, Settings, Simulator, TrajectoryRecorder};

/// Why a comparison could not be made.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error("{field}: {value}: expected {expected}")]
    Invalid {
        field: &'static str,
        value: String,
        expected: String,
    },
    #[error("the fitted law cannot be simulated on this rig: {0}")]
    Model(#[from] crate::model::ModelError),
    #[error("the model's law cannot be simulated: {0}")]
    Law(#[from] crate::identify::model_file::ModelFileError),
    #[error("the simulation failed: {0}")]
    Simulation(#[from] crate::simulate::SimError),
}

fn invalid(field: &'static str, value: impl ToString, expected: &str) -> CompareError {
    CompareError::Invalid {
        field,
        value: value.to_string(),
        expected: expected.to_string(),
    }
}

/// What to compare and how finely to simulate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CompareSettings {
    /// Start of the window, s on the recording's clock (default: its first
    /// conditioned sample).
    pub start_s: Option<f64>,
    /// Length of the window, s (default: to the end of the recording).
    pub duration_s: Option<f64>,
    pub rtol: f64,
    pub atol: f64,
}

impl Default for CompareSettings {
    fn default() -> CompareSettings {
        CompareSettings {
            start_s: None,
            duration_s: None,
            rtol: 1e-9,
            atol: 1e-12,
        }
    }
}

/// Motion on the measurement's time grid, SI units.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Trace {
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
    /// The angle body's leg displacement y = r·φ and its derivatives
    /// (two-dof rigs).
    pub y: Option<Vec<f64>>,
    pub vy: Option<Vec<f64>>,
    pub ay: Option<Vec<f64>>,
    /// Whether each sample sticks (measured: the segmentation's reading;
    /// simulated: the simulator's phase).
    pub stick: Vec<bool>,
    /// Times of the breakaways (stick → slip), s.
    pub breakaways_s: Vec<f64>,
}

impl Trace {
    /// Whether the motion slides steadily by the end of the window (times
    /// `t`): it sticks in none of the window's second half, after any
    /// start-up sticks (a transient that dies out, as on a belt whose
    /// law gives stable steady sliding), or practically never (a stick
    /// fraction below 1e-3).
    pub fn settles_into_sliding(&self, t: &[f64]) -> bool {
        let n = self.stick.len().min(t.len());
        if n == 0 {
            return false;
        }
        let sticking = self.stick[..n].iter().filter(|&&s| s).count();
        let half = t[0] + 0.5 * (t[n - 1] - t[0]);
        sticking < n.div_ceil(1000)
            || !self.stick[..n]
                .iter()
                .zip(&t[..n])
                .any(|(&s, &ti)| s && ti >= half)
    }
}

/// A quantity of both motions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pair {
    pub measured: Option<f64>,
    pub simulated: Option<f64>,
    /// (simulated − measured) / |measured|.
    pub relative_error: Option<f64>,
}

impl Pair {
    fn of(measured: Option<f64>, simulated: Option<f64>) -> Pair {
        let relative_error = match (measured, simulated) {
            (Some(m), Some(s)) if m != 0.0 && m.is_finite() && s.is_finite() => {
                Some((s - m) / m.abs())
            }
            _ => None,
        };
        Pair {
            measured: measured.filter(|v| v.is_finite()),
            simulated: simulated.filter(|v| v.is_finite()),
            relative_error,
        }
    }
}

/// Differences of one signal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Difference {
    /// Root-mean-square difference, SI units.
    pub rmse: f64,
    /// RMSE over the measured signal's range (max − min).
    pub nrmse: f64,
    /// The same after shifting the simulation by the phase lag.
    pub aligned_rmse: f64,
    pub aligned_nrmse: f64,
}

/// Everything `metrics.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// The compared window on the recording's clock, s.
    pub window_s: [f64; 2],
    pub samples: usize,
    pub displacement: Difference,
    pub velocity: Difference,
    /// The angle body's leg displacement y (two-dof rigs).
    pub angle_displacement: Option<Difference>,
    pub angle_velocity: Option<Difference>,
    /// The stick-slip period: the displacement's dominant period (the lag
    /// of its autocorrelation's first peak), of the measurement and of the
    /// free run.
    pub period_s: Pair,
    /// Mean time between breakaways, both read by the same chain.
    pub breakaway_interval_s: Pair,
    pub stick_fraction: Pair,
    pub stick_velocity_m_per_s: Pair,
    pub amplitude_m: Pair,
    pub velocity_amplitude_m_per_s: Pair,
    /// The time shift of the simulation that best matches the measured
    /// displacement (positive: the simulation lags), s, and as an angle of
    /// the measured period.
    pub phase_lag_s: f64,
    pub phase_lag_deg: Option<f64>,
    /// RMS distance from the measured phase-plane points (x, v) to the
    /// simulated orbit, each axis over its measured range.
    pub phase_plane_block: f64,
    /// The same for the angle body (y, vy).
    pub phase_plane_angle: Option<f64>,
    /// Differences of the resynchronised run: the simulation restarted
    /// from the measured state at every measured stick onset, each leg one
    /// stick-slip cycle long (its aligned fields equal the plain ones).
    pub displacement_resync: Difference,
    pub velocity_resync: Difference,
    pub resync_restarts: usize,
    /// How long the free run stays within 5 % of the measured range of
    /// the displacement; `None` when it does over the whole window.
    pub free_run_horizon_s: Option<f64>,
    /// The simulator's event counts over the window.
    pub simulated_events: BTreeMap<&'static str, u64>,
}

/// One-line definitions of the metrics, for the report.
pub const DEFINITIONS: &[(&str, &str)] = &[
    ("rmse", "root-mean-square of simulated − measured over the window, sample by sample"),
    ("nrmse", "the RMSE divided by the measured signal's range (max − min) over the window"),
    ("aligned", "the same after shifting the simulation in time by the phase lag"),
    ("period", "the displacement's dominant period: the lag of the first maximum of its autocorrelation (mean removed) after the first zero crossing, refined by a parabola through the peak; a property of the whole motion, stable also when the motion is irregular"),
    ("breakaway interval", "mean time between successive breakaways (stick → slip) over the window; both motions read by the same chain: the simulated displacement is filtered, differentiated and segmented exactly as the recording, at the recording's stick threshold (an irregular motion has short and long cycles, so this differs from the period)"),
    ("stick fraction", "share of the window's samples in stick, both read by the same chain"),
    ("stick velocity", "mean block velocity over the stick samples, both read by the same chain (the belt speed for an ideal stick)"),
    ("amplitude", "half the peak-to-peak displacement (or velocity) of each cycle between breakaways, averaged over the cycles"),
    ("phase lag", "the time shift within ± half a period that maximises the correlation of the mean-free displacements, refined by a parabola through the peak; in degrees: 360° × lag / measured period"),
    ("resynchronised", "the simulation restarted from the measured state (block sticking, angle body as measured) at every measured stick onset and run for one stick-slip cycle, to the next onset: a one-cycle prediction, meaningful also when the motion is sensitive to its initial state and a free run drifts away"),
    ("free-run horizon", "time from the window's start until the free run first differs from the measured displacement by more than 5 % of its range"),
    ("phase plane", "RMS over the measured points of the distance to the nearest simulated point, with each axis divided by its measured range: a distance between orbits, blind to phase"),
];

/// Both motions and the metrics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    pub t: Vec<f64>,
    pub measured: Trace,
    /// The free run from the window's start, exact.
    pub simulated: Trace,
    /// The free run as the measurement chain reads it (conditioned and
    /// segmented like the recording).
    pub read: Trace,
    pub resync: Resync,
    /// The simulation's initial state (x, v, y, vy), SI units.
    pub initial_state: [f64; 4],
    pub metrics: Metrics,
    /// What the reader of the comparison should know (a mirrored branch).
    pub warnings: Vec<String>,
}

/// Simulates the model's law on `rig` from the measured state at the
/// window's start and compares with `states` (conditioned by `chain`). A
/// model with one branch is simulated with that branch mirrored for the
/// other direction, with a warning that says so and how many simulated
/// samples slipped that way.
///
/// ```no_run
/// # fn main() -> frictionlab::Result<()> {
/// use frictionlab::app::identify::{identify_files, IdentifyRequest};
/// use frictionlab::compare::{compare, CompareSettings};
/// let recordings = [std::path::PathBuf::from("recordings/belt_positive.lvm")];
/// let rig = std::path::Path::new("recordings/rig.toml");
/// let request = IdentifyRequest { tare_s: Some(1.0), ..Default::default() };
/// let id = identify_files(&recordings, rig, &request, &mut frictionlab::app::Quiet)?;
/// let (states, setup) = &id.recordings[0];
/// let c = compare(&id.model, states, &setup.rig, &setup.chain, &CompareSettings::default())?;
/// println!("period {:?} s", c.metrics.period_s.measured);
/// # Ok(())
/// # }
/// ```
///
/// # Errors
/// [`CompareError`] for a law that cannot be simulated, a window outside
/// the recording, or a failed simulation.
pub fn compare(
    model: &FrictionModel,
    states: &States,
    rig: &PhysicalRig,
    chain: &ChainSettings,
    settings: &CompareSettings,
) -> Result<Comparison, CompareError> {
    let (law, mut warnings) = model.law_or_mirror()?;
    let mut comparison = compare_law(states, rig, &law, chain, settings)?;
    if !warnings.is_empty() {
        // Did the simulation slip in the mirrored direction?
        let mirrored_positive = model.positive.is_none();
        let belt = rig.belt_speed_m_per_s;
        let used = comparison
            .simulated
            .v
            .iter()
            .zip(&comparison.simulated.stick)
            .filter(|(&v, &stick)| !stick && ((belt - v > 0.0) == mirrored_positive))
            .count();
        warnings.push(format!(
            "{used} simulated samples slip in the direction of the mirrored branch"
        ));
    }
    comparison.warnings.extend(warnings);
    Ok(comparison)
}

/// Simulates `law` (physical units) on `rig` from the measured state at
/// the window's start and compares with `states`.
///
/// # Errors
/// [`CompareError`] for a window outside the recording, a law the rig
/// cannot carry, or a failed simulation.
pub fn compare_law(
    states: &States,
    rig: &PhysicalRig,
    law: &Asymmetric,
    chain: &ChainSettings,
    settings: &CompareSettings,
) -> Result<Comparison, CompareError> {
    let (i0, i1) = window(states, settings)?;
    let dt = states.dt_s;
    let n = i1 - i0;
    let two_dof = rig.kind.has_angle_body();

    let sc = rig.scales();
    let (speed, length) = (sc.velocity_m_per_s, sc.length_m);
    let model = nondimensional_model(rig, law)?;

    let initial_state = initial_state(states, rig, i0, two_dof);
    let x0 = [
        initial_state[0] / length,
        initial_state[1] / speed,
        initial_state[2] / length,
        initial_state[3] / speed,
    ];

    let w = sc.omega_rad_per_s;
    let grid = Grid {
        dt_tau: w * dt,
        length,
        speed,
        rtol: settings.rtol,
        atol: settings.atol,
        dim: if two_dof { 4 } else { 2 },
    };
    let t: Vec<f64> = states.t[i0..i1].to_vec();
    let free = grid.run(&model, &x0, n)?;
    let counts = free.event_counts();
    let simulated = free.trace(t[0], w, dt, two_dof);

    let measured = trace_of(states, i0..i1, two_dof);
    let read = read_by_chain(states, rig, chain, &simulated, t[0], n, two_dof)?;
    let resync = grid.resync(&model, &x0, &measured, rig.belt_speed_m_per_s, n)?;

    let metrics = metrics(&t, dt, &measured, &simulated, &read, &resync, counts);
    Ok(Comparison {
        t,
        measured,
        simulated,
        read,
        resync,
        initial_state,
        metrics,
        warnings: Vec::new(),
    })
}

/// The compared window's first sample and the sample after its last, from
/// the settings' start and duration; refuses a recording too short, a
/// window outside it, and tolerances that are not positive.
fn window(states: &States, settings: &CompareSettings) -> Result<(usize, usize), CompareError> {
    let n_all = states.len();
    if n_all < 3 {
        return Err(invalid(
            "recording",
            n_all,
            "at least 3 conditioned samples",
        ));
    }
    let dt = states.dt_s;
    let t_first = states.t[0];
    let t_last = states.t[n_all - 1];
    let start_s = settings.start_s.unwrap_or(t_first);
    if !start_s.is_finite() || start_s < t_first - 0.5 * dt || start_s > t_last - 2.0 * dt {
        return Err(invalid(
            "start_s",
            start_s,
            &format!("a time within the recording, [{t_first}, {t_last}) s"),
        ));
    }
    let i0 = (((start_s - t_first) / dt).round() as usize).min(n_all - 3);
    let i1 = match settings.duration_s {
        None => n_all,
        Some(d) if d.is_finite() && d > 2.0 * dt => (i0 + (d / dt).round() as usize + 1).min(n_all),
        Some(d) => {
            return Err(invalid(
                "duration_s",
                d,
                &format!(
                    "a finite duration of more than two samples ({} s)",
                    2.0 * dt
                ),
            ))
        }
    };
    for (field, v) in [("rtol", settings.rtol), ("atol", settings.atol)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(invalid(field, v, "a positive tolerance"));
        }
    }
    Ok((i0, i1))
}

/// The model of `law` on `rig` in nondimensional units.
fn nondimensional_model(rig: &PhysicalRig, law: &Asymmetric) -> Result<Model, CompareError> {
    let sc = rig.scales();
    let (force, speed) = (sc.force_n, sc.velocity_m_per_s);
    let nondim = law.scaled(force, speed);
    nondim.validate()?;
    Ok(Model::with_law(
        rig.params(),
        nondim,
        rig.kind,
        Conventions::Derived,
        Contact::Unilateral,
    )?)
}

/// The measured state (x, v, y, vy) at sample `i0`, SI units; a sticking
/// block moves with the belt exactly, so that the simulator starts in
/// stick too.
fn initial_state(states: &States, rig: &PhysicalRig, i0: usize, two_dof: bool) -> [f64; 4] {
    let sticking = states.segmentation.motion[i0] == Phase::Stick;
    let v0 = if sticking {
        rig.belt_speed_m_per_s
    } else {
        states.v[i0]
    };
    let (y0, vy0) = match (&states.y, &states.vy) {
        (Some(y), Some(vy)) if two_dof => (y[i0], vy[i0]),
        _ => (0.0, 0.0),
    };
    [states.x[i0], v0, y0, vy0]
}

/// The `n` samples of the simulation (`simulated`, from `t0_s`) read by
/// the measurement's own chain (filter, differentiator, segmentation at
/// the measured threshold), so that stick/slip statistics of both come
/// from the same instrument: the exact simulator resolves sticks of a
/// millisecond that a filtered, noisy measurement cannot.
fn read_by_chain(
    states: &States,
    rig: &PhysicalRig,
    chain: &ChainSettings,
    simulated: &Trace,
    t0_s: f64,
    n: usize,
    two_dof: bool,
) -> Result<Trace, CompareError> {
    let mut chain = chain.clone();
    chain.segment.threshold_m_per_s = Some(states.segmentation.threshold_m_per_s);
    // The staircase sees steps against the measurement's noise, not the
    // simulation's round-off; a filter chosen from the recording is the
    // one the simulation is read with (chosen again from a noise-free
    // simulation, it would be another filter).
    chain.slips.noise_floor_m = states.slips.as_ref().map(|s| s.sigma_m);
    if let Some(choice) = &states.filter {
        chain.filter = Some(choice.filter_spec());
    }
    let cal = Calibrated {
        source: std::path::PathBuf::from("simulation"),
        t0_s,
        dt_s: states.dt_s,
        x_m: simulated.x.clone(),
        phi_rad: None,
        y_m: simulated.y.clone(),
        displacement_offset_volts: 0.0,
        angle_offset_volts: None,
        out_of_range: Vec::new(),
    };
    let read_states = crate::identify::chain::states(&cal, rig, &chain)
        .map_err(|e| invalid("simulation", e, "a simulated motion the chain can read"))?;
    Ok(trace_of(&read_states, 0..n, two_dof))
}

/// The samples `range` of `states` as a trace, with the breakaways its
/// segmentation found.
fn trace_of(states: &States, range: std::ops::Range<usize>, two_dof: bool) -> Trace {
    let slice = |v: &Option<Vec<f64>>| v.as_ref().map(|v| v[range.clone()].to_vec());
    let motion = &states.segmentation.motion[range.clone()];
    let t = &states.t[range.clone()];
    let breakaways_s = (1..motion.len())
        .filter(|&k| motion[k - 1] == Phase::Stick && motion[k] != Phase::Stick)
        .map(|k| t[k])
        .collect();
    Trace {
        x: states.x[range.clone()].to_vec(),
        v: states.v[range.clone()].to_vec(),
        a: states.a[range.clone()].to_vec(),
        y: slice(&states.y).filter(|_| two_dof),
        vy: slice(&states.vy).filter(|_| two_dof),
        ay: slice(&states.ay).filter(|_| two_dof),
        stick: motion.iter().map(|&m| m == Phase::Stick).collect(),
        breakaways_s,
    }
}

/// The simulation restarted from the measurement at every stick onset.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Resync {
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    /// Restarts after the first run (the measured stick onsets).
    pub restarts: usize,
}

/// The recording's grid in nondimensional time and the scales back to SI.
struct Grid {
    dt_tau: f64,
    length: f64,
    speed: f64,
    rtol: f64,
    atol: f64,
    dim: usize,
}

/// One simulated run on the grid, SI units.
struct Run {
    x: Vec<f64>,
    v: Vec<f64>,
    y: Vec<f64>,
    vy: Vec<f64>,
    stick: Vec<bool>,
    breakaways_tau: Vec<f64>,
    /// Every event: (τ, kind).
    events: Vec<(f64, EventKind)>,
}

impl Run {
    /// The simulator's event counts, every kind (zero or more).
    fn event_counts(&self) -> BTreeMap<&'static str, u64> {
        let mut counts = BTreeMap::new();
        for kind in EventKind::ALL {
            counts.insert(kind.as_str(), 0);
        }
        for &(_, kind) in &self.events {
            *counts.entry(kind.as_str()).or_insert(0) += 1;
        }
        counts
    }

    /// The run as a trace on the recording's clock (from `t0_s`, at steps
    /// of `dt`; `w` the rig's angular frequency), its accelerations by
    /// [`gradient`].
    fn trace(self, t0_s: f64, w: f64, dt: f64, two_dof: bool) -> Trace {
        let breakaways: Vec<f64> = self
            .breakaways_tau
            .iter()
            .map(|&tau| t0_s + tau / w)
            .collect();
        Trace {
            a: gradient(&self.v, dt),
            ay: two_dof.then(|| gradient(&self.vy, dt)),
            y: two_dof.then(|| self.y.clone()),
            vy: two_dof.then(|| self.vy.clone()),
            x: self.x,
            v: self.v,
            stick: self.stick,
            breakaways_s: breakaways,
        }
    }
}

impl Grid {
    /// The resynchronised run: the `n` samples simulated from `x0` and
    /// restarted from the `measured` state (the block sticking at the belt
    /// speed `belt`) at every measured stick onset, each leg one cycle long.
    fn resync(
        &self,
        model: &Model,
        x0: &[f64; 4],
        measured: &Trace,
        belt: f64,
        n: usize,
    ) -> Result<Resync, CompareError> {
        let onsets: Vec<usize> = (1..n)
            .filter(|&k| !measured.stick[k - 1] && measured.stick[k])
            .collect();
        let mut starts = vec![0];
        starts.extend(onsets.iter().copied().filter(|&k| k > 0));
        let mut resync = Resync {
            x: Vec::with_capacity(n),
            v: Vec::with_capacity(n),
            restarts: starts.len() - 1,
        };
        for (j, &k0) in starts.iter().enumerate() {
            let k1 = starts.get(j + 1).copied().unwrap_or(n);
            let state = if k0 == 0 {
                *x0
            } else {
                let (y, vy) = match (&measured.y, &measured.vy) {
                    (Some(y), Some(vy)) => (y[k0], vy[k0]),
                    _ => (0.0, 0.0),
                };
                [
                    measured.x[k0] / self.length,
                    belt / self.speed,
                    y / self.length,
                    vy / self.speed,
                ]
            };
            let leg = self.run(model, &state, k1 - k0)?;
            resync.x.extend_from_slice(&leg.x);
            resync.v.extend_from_slice(&leg.v);
        }
        Ok(resync)
    }

    /// Simulates `n` samples from the nondimensional state `x0`.
    fn run(&self, model: &Model, x0: &[f64; 4], n: usize) -> Result<Run, CompareError> {
        let settings = Settings {
            rtol: self.rtol,
            atol: self.atol,
            t_end: n.saturating_sub(1) as f64 * self.dt_tau,
            // Guards must be sampled finer than the output grid.
            max_step: self.dt_tau.clamp(1e-3, 1.0),
            ..Settings::default()
        };
        let mut sim = Simulator::new(model.clone(), &x0[..self.dim], 0.0, settings)?;
        let mut recorder = TrajectoryRecorder::uniform(0.0, self.dt_tau);
        let mut log = EventLog::from(0.0);
        sim.run(&mut (&mut recorder, &mut log))?;
        let (t_end, x_end, phase_end) = (sim.time(), sim.state(), sim.phase());
        recorder.finish(t_end, x_end, phase_end);
        if recorder.len() < n {
            return Err(invalid(
                "simulation",
                recorder.len(),
                &format!("{n} samples on the recording's grid"),
            ));
        }
        let column = |i: usize, scale: f64| -> Vec<f64> {
            recorder.x[..n].iter().map(|s| s[i] * scale).collect()
        };
        Ok(Run {
            x: column(0, self.length),
            v: column(1, self.speed),
            y: column(2, self.length),
            vy: column(3, self.speed),
            stick: recorder.phase[..n]
                .iter()
                .map(|&p| p == Phase::Stick)
                .collect(),
            breakaways_tau: log
                .events
                .iter()
                .filter(|e| e.kind == EventKind::StickToSlip)
                .map(|e| e.t)
                .collect(),
            events: log.events.iter().map(|e| (e.t, e.kind)).collect(),
        })
    }
}

/// The derivative on a uniform grid: central differences inside, one-sided
/// at the ends (as `numpy.gradient`).
pub fn gradient(v: &[f64], dt: f64) -> Vec<f64> {
    let n = v.len();
    if n < 2 {
        return vec![0.0; n];
    }
    let mut d = Vec::with_capacity(n);
    d.push((v[1] - v[0]) / dt);
    for k in 1..n - 1 {
        d.push((v[k + 1] - v[k - 1]) / (2.0 * dt));
    }
    d.push((v[n - 1] - v[n - 2]) / dt);
    d
}

fn range(v: &[f64]) -> f64 {
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    hi - lo
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, count) = v.fold((0.0, 0usize), |(s, c), x| (s + x, c + 1));
    (count > 0).then(|| sum / count as f64)
}

/// RMS of a − b shifted by `shift` samples (b[k + shift] against a[k]),
/// over the overlap.
fn rms_shifted(a: &[f64], b: &[f64], shift: isize) -> f64 {
    let n = a.len() as isize;
    let (lo, hi) = (0.max(-shift), n.min(n - shift));
    if hi <= lo {
        return f64::NAN;
    }
    let sum: f64 = (lo..hi)
        .map(|k| {
            let d = b[(k + shift) as usize] - a[k as usize];
            d * d
        })
        .sum();
    (sum / (hi - lo) as f64).sqrt()
}

fn difference(measured: &[f64], simulated: &[f64], shift: isize) -> Difference {
    let scale = range(measured);
    let rmse = rms_shifted(measured, simulated, 0);
    let aligned = rms_shifted(measured, simulated, shift);
    let over = |r: f64| if scale > 0.0 { r / scale } else { f64::NAN };
    Difference {
        rmse,
        nrmse: over(rmse),
        aligned_rmse: aligned,
        aligned_nrmse: over(aligned),
    }
}

/// The dominant period of a signal: the lag of the autocorrelation's
/// first maximum after its first zero crossing (mean removed), refined by
/// a parabola through the peak; `None` when the signal does not oscillate
/// within `max_lag` samples.
pub fn dominant_period(v: &[f64], dt: f64, max_lag: usize) -> Option<f64> {
    let n = v.len();
    let m = mean(v.iter().copied())?;
    let d: Vec<f64> = v.iter().map(|x| x - m).collect();
    let max_lag = max_lag.min(n / 2);
    let acf = |lag: usize| -> f64 {
        d[..n - lag]
            .iter()
            .zip(&d[lag..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / (n - lag) as f64
    };
    let values: Vec<f64> = (0..=max_lag).map(acf).collect();
    let zero = values.iter().position(|&c| c < 0.0)?;
    let peak = (zero + 1..max_lag)
        .find(|&k| values[k] >= values[k - 1] && values[k] > values[k + 1] && values[k] > 0.0)?;
    let (l, c, r) = (values[peak - 1], values[peak], values[peak + 1]);
    let denom = l - 2.0 * c + r;
    let offset = if denom < 0.0 {
        0.5 * (l - r) / denom
    } else {
        0.0
    };
    Some((peak as f64 + offset) * dt)
}

/// Mean interval between breakaways.
fn period(breakaways: &[f64]) -> Option<f64> {
    (breakaways.len() >= 2)
        .then(|| (breakaways[breakaways.len() - 1] - breakaways[0]) / (breakaways.len() - 1) as f64)
}

/// Half the peak-to-peak of `v` in each cycle between successive
/// breakaways, averaged; the whole window when there is no full cycle.
fn amplitude(t: &[f64], v: &[f64], breakaways: &[f64]) -> f64 {
    let half_range = |lo: usize, hi: usize| 0.5 * range(&v[lo..hi]);
    if breakaways.len() < 2 {
        return 0.5 * range(v);
    }
    let t0 = t[0];
    let dt = (t[t.len() - 1] - t0) / (t.len() - 1) as f64;
    let index = |s: f64| (((s - t0) / dt).round().max(0.0) as usize).min(t.len());
    let cycles: Vec<f64> = breakaways
        .windows(2)
        .map(|w| (index(w[0]), index(w[1])))
        .filter(|(lo, hi)| hi > lo)
        .map(|(lo, hi)| half_range(lo, hi))
        .collect();
    mean(cycles.into_iter()).unwrap_or(0.5 * range(v))
}

/// The shift, in samples, within ±`max_shift`, that maximises the
/// correlation of the mean-free signals, with its parabolic refinement.
fn best_shift(a: &[f64], b: &[f64], max_shift: usize) -> (isize, f64) {
    let ma = mean(a.iter().copied()).unwrap_or(0.0);
    let mb = mean(b.iter().copied()).unwrap_or(0.0);
    let n = a.len() as isize;
    let corr = |shift: isize| {
        let (lo, hi) = (0.max(-shift), n.min(n - shift));
        if hi - lo < 2 {
            return f64::NEG_INFINITY;
        }
        (lo..hi)
            .map(|k| (a[k as usize] - ma) * (b[(k + shift) as usize] - mb))
            .sum::<f64>()
            / (hi - lo) as f64
    };
    let m = max_shift.min(a.len() / 2) as isize;
    let values: Vec<f64> = (-m..=m).map(corr).collect();
    let (best, _) = values
        .iter()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |(bi, bv), (i, &v)| {
            if v > bv {
                (i, v)
            } else {
                (bi, bv)
            }
        });
    let shift = best as isize - m;
    let refined = if best > 0 && best + 1 < values.len() {
        let (l, c, r) = (values[best - 1], values[best], values[best + 1]);
        let denom = l - 2.0 * c + r;
        if denom < 0.0 {
            shift as f64 + 0.5 * (l - r) / denom
        } else {
            shift as f64
        }
    } else {
        shift as f64
    };
    (shift, refined)
}

/// RMS distance of the measured points to the simulated orbit (the
/// polyline through its samples), each axis over its measured range. The
/// measured points are thinned to at most 20 000 and the orbit to at most
/// 5 000 segments, bounding the search at 10⁸ segment distances.
fn orbit_distance(mx: &[f64], mv: &[f64], sx: &[f64], sv: &[f64]) -> f64 {
    let (rx, rv) = (range(mx), range(mv));
    if !(rx > 0.0 && rv > 0.0) || sx.is_empty() {
        return f64::NAN;
    }
    let step_m = mx.len().div_ceil(20_000).max(1);
    let step_s = sx.len().div_ceil(5_000).max(1);
    // Thinning the orbit keeps every step_s-th sample: the chords then
    // differ from the orbit by the curvature over step_s samples only.
    let mut orbit: Vec<(f64, f64)> = sx
        .iter()
        .zip(sv)
        .step_by(step_s)
        .map(|(&x, &v)| (x / rx, v / rv))
        .collect();
    orbit.push((sx[sx.len() - 1] / rx, sv[sv.len() - 1] / rv));
    let segment_distance = |p: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        let (dx, dv) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dv * dv;
        let u = if len2 > 0.0 {
            (((p.0 - a.0) * dx + (p.1 - a.1) * dv) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (qx, qv) = (a.0 + u * dx - p.0, a.1 + u * dv - p.1);
        qx * qx + qv * qv
    };
    let squares = mx.iter().zip(mv).step_by(step_m).map(|(&x, &v)| {
        let p = (x / rx, v / rv);
        if orbit.len() == 1 {
            return segment_distance(p, orbit[0], orbit[0]);
        }
        orbit
            .windows(2)
            .map(|w| segment_distance(p, w[0], w[1]))
            .fold(f64::INFINITY, f64::min)
    });
    mean(squares).map_or(f64::NAN, f64::sqrt)
}

fn metrics(
    t: &[f64],
    dt: f64,
    measured: &Trace,
    simulated: &Trace,
    read: &Trace,
    resync: &Resync,
    simulated_events: BTreeMap<&'static str, u64>,
) -> Metrics {
    let n = t.len();
    let interval_m = period(&measured.breakaways_s);
    let interval_s = period(&read.breakaways_s);
    // The autocorrelation is searched up to eight breakaway intervals (an
    // irregular motion's dominant cycle spans several), at most 5000 lags.
    let max_lag = interval_m
        .map_or(n / 2, |p| (8.0 * p / dt).round() as usize)
        .min(5000);
    let period_m = dominant_period(&measured.x, dt, max_lag);
    let period_sim = dominant_period(&simulated.x, dt, max_lag);
    // Search the lag within half a period (the whole window's half when
    // there is no period).
    let max_shift = match period_m {
        Some(p) => (0.5 * p / dt).round() as usize,
        None => n / 2,
    };
    let (shift, refined) = best_shift(&measured.x, &simulated.x, max_shift);
    let phase_lag_s = refined * dt;
    let stick_fraction = |s: &[bool]| s.iter().filter(|&&b| b).count() as f64 / s.len() as f64;
    let stick_velocity = |tr: &Trace| {
        mean(
            tr.v.iter()
                .zip(&tr.stick)
                .filter(|(_, &s)| s)
                .map(|(&v, _)| v),
        )
    };
    let both = |m: &Option<Vec<f64>>, s: &Option<Vec<f64>>| match (m, s) {
        (Some(m), Some(s)) => Some(difference(m, s, shift)),
        _ => None,
    };
    Metrics {
        window_s: [t[0], t[n - 1]],
        samples: n,
        displacement: difference(&measured.x, &simulated.x, shift),
        velocity: difference(&measured.v, &simulated.v, shift),
        angle_displacement: both(&measured.y, &simulated.y),
        angle_velocity: both(&measured.vy, &simulated.vy),
        period_s: Pair::of(period_m, period_sim),
        breakaway_interval_s: Pair::of(interval_m, interval_s),
        stick_fraction: Pair::of(
            Some(stick_fraction(&measured.stick)),
            Some(stick_fraction(&read.stick)),
        ),
        stick_velocity_m_per_s: Pair::of(stick_velocity(measured), stick_velocity(read)),
        amplitude_m: Pair::of(
            Some(amplitude(t, &measured.x, &measured.breakaways_s)),
            Some(amplitude(t, &read.x, &read.breakaways_s)),
        ),
        velocity_amplitude_m_per_s: Pair::of(
            Some(amplitude(t, &measured.v, &measured.breakaways_s)),
            Some(amplitude(t, &read.v, &read.breakaways_s)),
        ),
        phase_lag_s,
        phase_lag_deg: period_m.map(|p| 360.0 * phase_lag_s / p),
        phase_plane_block: orbit_distance(&measured.x, &measured.v, &simulated.x, &simulated.v),
        phase_plane_angle: match (&measured.y, &measured.vy, &simulated.y, &simulated.vy) {
            (Some(my), Some(mvy), Some(sy), Some(svy)) => Some(orbit_distance(my, mvy, sy, svy)),
            _ => None,
        },
        displacement_resync: difference(&measured.x, &resync.x, 0),
        velocity_resync: difference(&measured.v, &resync.v, 0),
        resync_restarts: resync.restarts,
        free_run_horizon_s: horizon(&measured.x, &simulated.x, 0.05).map(|k| k as f64 * dt),
        simulated_events,
    }
}

/// The first sample at which |b − a| exceeds `fraction` of a's range.
fn horizon(a: &[f64], b: &[f64], fraction: f64) -> Option<usize> {
    let limit = fraction * range(a);
    a.iter().zip(b).position(|(x, y)| (y - x).abs() > limit)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_is_exact_for_quadratics_inside() {
        // Central differences are exact for a parabola; the one-sided ends
        // are off by exactly h·f''/2.
        let dt = 0.1;
        let v: Vec<f64> = (0..11).map(|k| (k as f64 * dt).powi(2)).collect();
        let d = gradient(&v, dt);
        for (k, dk) in d.iter().enumerate().take(10).skip(1) {
            assert!((dk - 2.0 * k as f64 * dt).abs() < 1e-12);
        }
        assert!((d[0] - dt).abs() < 1e-12);
    }

    #[test]
    fn best_shift_finds_a_known_delay_to_a_fraction_of_a_sample() {
        // A sine delayed by 7.3 samples: the integer peak is 7, and the
        // parabola through three samples of a cosine-shaped correlation
        // peak finds 7.3 exactly; what is left comes from the overlap's
        // partial period, of relative size period/(2π·n) ≈ 1e-3 here,
        // which moves the peak by a few hundredths of a sample.
        let period = 100.0;
        let a: Vec<f64> = (0..20_000)
            .map(|k| (2.0 * std::f64::consts::PI * k as f64 / period).sin())
            .collect();
        let b: Vec<f64> = (0..20_000)
            .map(|k| (2.0 * std::f64::consts::PI * (k as f64 - 7.3) / period).sin())
            .collect();
        let (shift, refined) = best_shift(&a, &b, 50);
        assert_eq!(shift, 7);
        assert!((refined - 7.3).abs() < 0.05, "{refined}");
        assert!(rms_shifted(&a, &b, 7) < rms_shifted(&a, &b, 0));
    }

    #[test]
    fn period_and_amplitude_of_a_sawtooth() {
        // Breakaways every 0.5 s, displacement a sawtooth from −1 to 1.
        let dt = 0.001;
        let t: Vec<f64> = (0..5000).map(|k| k as f64 * dt).collect();
        let x: Vec<f64> = t.iter().map(|&s| 4.0 * (s % 0.5) - 1.0).collect();
        let breakaways: Vec<f64> = (0..10).map(|k| k as f64 * 0.5).collect();
        assert!((period(&breakaways).unwrap() - 0.5).abs() < 1e-12);
        // Each cycle spans −1 … 1 − 4·dt: half range 1 − 2·dt.
        let amp = amplitude(&t, &x, &breakaways);
        assert!((amp - (1.0 - 2.0 * dt)).abs() < 1e-9, "{amp}");
    }

    #[test]
    fn orbit_distance_is_blind_to_phase_and_sees_a_larger_orbit() {
        let circle = |r: f64, phase: f64| -> (Vec<f64>, Vec<f64>) {
            (0..1000)
                .map(|k| {
                    let a = 2.0 * std::f64::consts::PI * k as f64 / 1000.0 + phase;
                    (r * a.cos(), r * a.sin())
                })
                .unzip()
        };
        let (mx, mv) = circle(1.0, 0.0);
        let (sx, sv) = circle(1.0, 1.0);
        assert!(orbit_distance(&mx, &mv, &sx, &sv) < 1e-4);
        // Radius 1.1 against 1: distance 0.1 in units of the range 2.
        let (bx, bv) = circle(1.1, 0.3);
        let d = orbit_distance(&mx, &mv, &bx, &bv);
        assert!((d - 0.05).abs() < 1e-3, "{d}");
    }
}
