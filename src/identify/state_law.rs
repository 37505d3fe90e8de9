//! Rate-and-state friction fitted to a stick–slip recording by output
//! error through the simulator (a spring–slider with inertia).
//!
//! The recording is cut at its measured stick onsets into legs, one
//! stick–slip cycle each, as the comparison's resynchronised run is, but
//! only at the large slips ([`major_legs`]: a real stick–slip has events
//! of many sizes, and a leg runs on through the small ones). A leg starts
//! the filter's smear after its onset ([`Measured::settle`]), from the
//! measured spring stretch, with the slip rate of the quasi-static balance
//! μ(v, ψ) = k·s/N, and is run on through the first half of the next leg
//! (its overhang, scored too: a leg ends right after its slip, so without
//! it a law that never slips would miss only the slip's few samples).
//!
//! Each leg has its own offset of μ0, a per-cycle nuisance as output
//! error's per-cycle static limit is for the velocity-only laws: a real
//! surface's strength differs from cycle to cycle, and no homogeneous law
//! times every slip. The state at each onset is that of a run with the
//! state carried from leg to leg at the start, and is held: it moves the
//! slip's timing little (θ grows with the stick's age), while the offset
//! shifts the breakaway directly.
//! The law's μ0, a, b, Dc (and b2, Dc2 with two state variables), with v0
//! the pulling speed (μ0 is then the steady friction there), and the
//! offsets minimise the displacement's squared error through the project's
//! one least-squares layer: the law's columns by central differences of
//! every leg, each offset's from its own leg, the normal equations built
//! leg by leg; the starts are a grid on the law's scales with μ0 tuned to
//! the stick time and each leg's offset searched for alone
//! ([`Fit::best_offset`]). Standard errors from its information matrix,
//! statistical only (the residuals of one cycle are correlated).
//!
//! The reported metric is the comparison's: the displacement's NRMSE over
//! the legs (RMSE over their measured range), beside the cycles' median
//! force drop and stick time, measured and simulated.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::lsq::{self, Coord};
use crate::model::rsf::{Evolution, RateState, StateParams, MAX_STATES};
use crate::simulate::rsf::{leg, RsfSimError, RunSettings, Slider, SliderState};
use crate::util::rmse_nrmse;

/// The spring–slider the recording was made on, in SI units; the belt's
/// speed is the surface's speed relative to the spring's far end (the
/// block-only rig's convention: the block sticks at x' = belt speed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringSlider {
    pub mass_kg: f64,
    pub stiffness_n_per_m: f64,
    pub normal_force_n: f64,
    pub belt_speed_m_per_s: f64,
}

impl SpringSlider {
    /// The direction the spring's far end moves relative to the surface.
    fn direction(&self) -> f64 {
        -self.belt_speed_m_per_s.signum()
    }

    /// The pulling speed, > 0.
    pub fn pulling_speed(&self) -> f64 {
        self.belt_speed_m_per_s.abs()
    }

    fn slider(&self) -> Slider {
        Slider::Inertial {
            mass_kg: self.mass_kg,
            stiffness_n_per_m: self.stiffness_n_per_m,
            normal_force_n: self.normal_force_n,
        }
    }

    /// The spring's stretch at block displacement x (m).
    fn stretch(&self, x: f64) -> f64 {
        -self.direction() * x
    }

    /// The slip rate along the pull of a block moving at v (rig frame).
    pub fn slip_rate(&self, v: f64) -> f64 {
        self.direction() * (v - self.belt_speed_m_per_s)
    }

    /// The block's displacement at stretch s, and its velocity at slip
    /// rate w (in the rig's frame, where a sticking block moves at the
    /// belt's speed).
    fn block(&self, s: f64, w: f64) -> (f64, f64) {
        let e = self.direction();
        (-e * s, self.belt_speed_m_per_s + e * w)
    }
}

/// How a twin ([`SpringSlider::twin`]) starts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TwinStart {
    /// From steady sliding at 1.2 times the pulling speed for 50 ms, a kick
    /// that an unstable slider grows into stick–slip, then `warm_s` (≥ the
    /// kick's 50 ms) of transient not returned.
    Kicked { warm_s: f64 },
    /// From steady sliding at `speed_m_per_s` (slower than the pull: a
    /// contact aged at that speed), the load point stepping to the pulling
    /// speed at the first sample: the spring's loading from there is
    /// returned (a contact that creeps before it slides, or slips).
    Aged { speed_m_per_s: f64 },
}

impl TwinStart {
    /// A kicked start with `warm_s` of transient, or an aged one from
    /// `aged_at` (m/s) when given.
    pub fn of(aged_at: Option<f64>, warm_s: f64) -> TwinStart {
        match aged_at {
            Some(speed_m_per_s) => TwinStart::Aged { speed_m_per_s },
            None => TwinStart::Kicked { warm_s },
        }
    }

    /// The transient simulated before the first sample, s.
    pub fn warm_s(self) -> f64 {
        match self {
            TwinStart::Kicked { warm_s } => warm_s,
            TwinStart::Aged { .. } => 0.0,
        }
    }
}

/// A stick–slip twin: the slider run with a known law, in the rig's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TwinRun {
    pub t_s: Vec<f64>,
    /// The block's displacement and velocity (rig frame: a sticking block
    /// moves at the belt's speed).
    pub x_m: Vec<f64>,
    pub v_m_per_s: Vec<f64>,
    /// The slip rate (relative to the surface, along the pull).
    pub slip_rate_m_per_s: Vec<f64>,
    /// ψ of each state variable at each sample.
    pub psi: Vec<Vec<f64>>,
}

impl SpringSlider {
    /// The spring–slider of a physical rig.
    ///
    /// # Errors
    /// [`StateLawError::Rig`] for a rig with an angle body (a state law is
    /// fitted and simulated on the block-only rig).
    pub fn of(rig: &crate::model::rig::PhysicalRig) -> Result<SpringSlider, StateLawError> {
        if rig.kind.has_angle_body() {
            return Err(StateLawError::Rig(
                "a state law is fitted on a block-only rig (the spring–slider); this rig has an angle body"
                    .to_string(),
            ));
        }
        Ok(SpringSlider {
            mass_kg: rig.block_mass_kg,
            stiffness_n_per_m: rig.k1_n_per_m,
            normal_force_n: rig.normal_force_n,
            belt_speed_m_per_s: rig.belt_speed_m_per_s,
        })
    }

    /// `seconds` of the slider with `law` at its pulling speed, sampled at
    /// `rate_hz`, from `start` ([`TwinStart`]): after a kick and a
    /// transient not returned, or from an aged contact at the first
    /// sample. Time starts at 0 at the first sample; x is measured from the
    /// spring's unstretched length.
    ///
    /// # Errors
    /// [`RsfSimError`] for a law or settings the simulator refuses.
    pub fn twin(
        &self,
        law: &RateState,
        (seconds, rate_hz): (f64, f64),
        start: TwinStart,
        settings: &RunSettings,
    ) -> Result<TwinRun, RsfSimError> {
        let v = self.pulling_speed();
        let warm_s = start.warm_s();
        let (segments, first) = match start {
            TwinStart::Kicked { .. } => {
                (vec![(0.05, 1.2 * v), (warm_s - 0.05 + seconds, v)], 1.2 * v)
            }
            // The step to the pulling speed right after the first sample.
            TwinStart::Aged { speed_m_per_s } => (
                vec![(1e-9, speed_m_per_s), (seconds - 1e-9, v)],
                speed_m_per_s,
            ),
        };
        let protocol = crate::simulate::rsf::Protocol { segments };
        let out =
            crate::simulate::rsf::run(law, &self.slider(), &protocol, 1.0 / rate_hz, settings)?;
        let s0 = law.steady_mu(first) * self.normal_force_n / self.stiffness_n_per_m;
        let skip = out.t_s.partition_point(|&t| t < warm_s - 1e-9 / rate_hz);
        let mut run = TwinRun {
            t_s: Vec::new(),
            x_m: Vec::new(),
            v_m_per_s: Vec::new(),
            slip_rate_m_per_s: Vec::new(),
            psi: vec![Vec::new(); law.states.len()],
        };
        for k in skip..out.t_s.len() {
            let w = out.v_m_per_s[k];
            let (x, vb) = self.block(s0 + out.load_point_m[k] - out.slip_m[k], w);
            run.t_s.push((k - skip) as f64 / rate_hz);
            run.x_m.push(x);
            run.v_m_per_s.push(vb);
            run.slip_rate_m_per_s.push(w);
            for (i, p) in run.psi.iter_mut().enumerate() {
                p.push(law.psi_of_theta(i, out.theta_s[i][k]));
            }
        }
        Ok(run)
    }
}

/// A measured motion: the block's displacement and velocity (rig frame),
/// which samples stick, the sampling interval and the velocity threshold
/// that told them apart.
#[derive(Debug, Clone, Copy)]
pub struct Measured<'a> {
    /// The displacement the legs start from and are cut by (filtered).
    pub x: &'a [f64],
    /// The displacement the simulation is scored against: despiked but
    /// not filtered (the filter's smear of a slip is not the block's
    /// motion, and its noise is white), as long as `x`.
    pub observed: &'a [f64],
    pub v: &'a [f64],
    pub stick: &'a [bool],
    pub dt_s: f64,
    pub threshold_m_per_s: f64,
    /// Samples after each stick onset at which a leg starts: the filter's
    /// smear, so that the displacement there is the stuck block's and not
    /// the smeared end of the slip.
    pub settle: usize,
    /// Start each leg at the measured slip rate (a velocity clean enough to
    /// be the block's, as a simulated record's), rather than at the rate
    /// that balances the spring (a stuck block's measured rate is noise).
    pub measured_rate: bool,
}

impl Measured<'_> {
    /// The legs: from each measured stick onset to the next (the last to
    /// the end), as sample ranges.
    pub fn legs(&self) -> Vec<(usize, usize)> {
        let n = self.x.len().min(self.stick.len());
        let onsets: Vec<usize> = (1..n)
            .filter(|&k| !self.stick[k - 1] && self.stick[k])
            .collect();
        let starts: Vec<usize> = onsets
            .iter()
            .map(|&k| k + self.settle)
            .filter(|&k| k < n)
            .collect();
        starts
            .iter()
            .enumerate()
            .map(|(j, &k0)| (k0, starts.get(j + 1).copied().unwrap_or(n)))
            .filter(|(k0, k1)| k1 > k0)
            .collect()
    }
}

/// How the fit runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StateLawOptions {
    pub evolution: Evolution,
    /// State variables, 1 or 2.
    pub states: usize,
    /// Relative tolerance of the simulations.
    pub rtol: f64,
    pub max_iters: u64,
    /// Stop when the Gauss–Newton step would gain at most this × cost/dof.
    pub tolerance: f64,
    /// Start from this law instead of the grid of starts: its parameters
    /// in the fit's order, μ0 at the pulling speed, a, b1, Dc1 (and b2,
    /// Dc2); see [`StateLawOptions::start_at`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start: Option<[f64; 6]>,
}

impl StateLawOptions {
    /// These options starting from `law` (from a velocity-step inversion,
    /// say), its μ0 re-expressed at the pulling speed `v_pull`:
    /// μ0' = μ0 + (a − Σb)·ln(v_pull/v0), the same law.
    ///
    /// # Errors
    /// [`StateLawError::Option`] naming `start` when the law's evolution or
    /// number of states is not the fit's.
    pub fn start_at(mut self, law: &RateState, v_pull: f64) -> Result<Self, StateLawError> {
        if law.evolution != self.evolution || law.states.len() != self.states {
            return Err(StateLawError::Option {
                name: "start",
                value: format!(
                    "a law of {} evolution with {} state(s)",
                    law.evolution.name(),
                    law.states.len()
                ),
                expected: "a law of the fit's evolution and number of states",
            });
        }
        let b: f64 = law.states.iter().map(|s| s.b).sum();
        let mut start = [0.0; 6];
        start[0] = law.mu0 + (law.a - b) * (v_pull / law.v0_m_per_s).ln();
        start[1] = law.a;
        for (i, s) in law.states.iter().enumerate() {
            start[2 + 2 * i] = s.b;
            start[3 + 2 * i] = s.dc_m;
        }
        self.start = Some(start);
        Ok(self)
    }
}

impl Default for StateLawOptions {
    fn default() -> Self {
        StateLawOptions {
            evolution: Evolution::Ageing,
            states: 1,
            rtol: 1e-10,
            max_iters: 60,
            tolerance: 1e-8,
            start: None,
        }
    }
}

/// Why no state law was fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateLawError {
    #[error("the rig: {0}")]
    Rig(String),
    #[error("{legs} stick–slip cycles: a state law's fit needs at least {needed}")]
    TooFewCycles { legs: usize, needed: usize },
    #[error("no starting point simulates: {0}")]
    Start(RsfSimError),
    #[error("option `{name}` = {value}: expected {expected}")]
    Option {
        name: &'static str,
        value: String,
        expected: &'static str,
    },
}

/// A median measured and simulated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Medians {
    pub measured: f64,
    pub simulated: f64,
}

/// The fitted law and what it reproduces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateLawFit {
    pub law: RateState,
    /// Standard errors by parameter name (statistical only).
    pub stderr: BTreeMap<String, f64>,
    pub correlation: BTreeMap<String, f64>,
    pub iterations: u64,
    pub converged: bool,
    pub stop: String,
    /// Legs simulated, and the samples scored (the legs').
    pub legs: usize,
    pub samples: usize,
    /// The resynchronised displacement's RMSE (m) and NRMSE (RMSE over the
    /// measured range of the scored samples).
    pub rmse_m: f64,
    pub nrmse: f64,
    /// k/N of the rig and the law's critical k_c/N = (b − a)/Dc (1/m):
    /// below k_c steady sliding is unstable and stick–slip is expected.
    pub stiffness_per_m: f64,
    pub critical_stiffness_per_m: f64,
    /// Its standard error from the parameters' errors and correlations
    /// (the delta method; statistical, as theirs): the combination the
    /// cycles determine best where a, b and Dc trade off along a valley.
    pub critical_stiffness_stderr_per_m: f64,
    /// The median force drop (in units of μ, k·Δs/N) and stick time (s) per
    /// cycle, measured and simulated.
    pub drop: Medians,
    pub stick_s: Medians,
    /// The cycles' offsets of μ0 (their mean is in `law.mu0`): their
    /// standard deviation, the spread of the contact's strength from cycle
    /// to cycle that the law does not explain.
    pub cycle_offset_sd: f64,
    /// The NRMSE of a prediction: the fitted law with one μ0 for every
    /// cycle and the state carried from leg to leg (no per-cycle
    /// nuisance), the comparison's resynchronised run for a state law.
    pub nrmse_predicted: f64,
    pub warnings: Vec<String>,
    /// The resynchronised run at the fit (the report's figures); not in
    /// the fit's JSON.
    #[serde(skip)]
    pub run: Option<Resync>,
}

/// A resynchronised run of a state law.
#[derive(Debug, Clone, PartialEq)]
pub struct Resync {
    /// Displacement and velocity (rig frame), θ of the first state (s),
    /// and μ, per sample; NaN before the first onset.
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub theta_s: Vec<f64>,
    pub mu: Vec<f64>,
    /// Samples scored: those of the legs (from the first onset on).
    pub scored: Vec<bool>,
    pub legs: Vec<(usize, usize)>,
    /// Each leg run on past the next onset, through the first half of the
    /// next leg: (sample, displacement) of those overhangs. A leg ends
    /// right after its slip, so a law that never slipped would miss only
    /// the slip's few samples at the leg's end; the overhang holds the
    /// prediction to where the block went after the slip.
    pub overhang: Vec<(usize, f64)>,
    /// ψ₁ at each leg's onset.
    pub psi_onsets: Vec<f64>,
}

/// Where leg `j` of `legs` ends its run: through the first half of the
/// next leg (the last leg as far into the samples after it, at most to
/// the recording's end `n`).
fn leg_end(legs: &[(usize, usize)], j: usize, n: usize) -> usize {
    let (k0, k1) = legs[j];
    legs.get(j + 1)
        .map_or((k1 + (k1 - k0) / 2).min(n), |&(a, b)| a + (b - a) / 2)
}

/// One leg's run from its onset to [`leg_end`]: the block's displacement,
/// velocity, θ₁ and μ per sample, and the state at the next onset.
struct LegRun {
    x: Vec<f64>,
    v: Vec<f64>,
    theta_s: Vec<f64>,
    mu: Vec<f64>,
    psi_next: [f64; MAX_STATES],
}

/// Leg `j` of `legs` from the measured stretch and slip rate at its onset
/// and the state `psi` there.
fn run_leg(
    law: &RateState,
    rig: &SpringSlider,
    measured: &Measured<'_>,
    legs: &[(usize, usize)],
    j: usize,
    psi: [f64; MAX_STATES],
    rtol: f64,
) -> Result<LegRun, RsfSimError> {
    let (k0, k1) = legs[j];
    let end = leg_end(legs, j, measured.x.len()).max(k1);
    // A leg of a sound law takes a few steps per sample and a few hundred
    // per slip; far more is a law whose slips the samples cannot follow.
    let settings = RunSettings {
        rtol,
        max_steps: 500_000,
    };
    let k_over_n = rig.stiffness_n_per_m / rig.normal_force_n;
    let s0 = rig.stretch(measured.x[k0]);
    // The slip rate as measured (where asked and forward), else the
    // quasi-static balance's.
    let w_measured = rig.slip_rate(measured.v[k0]);
    let w0 = if measured.measured_rate && w_measured > 0.0 {
        w_measured
    } else {
        law.speed(k_over_n * s0, &psi[..law.states.len()]).0
    };
    let start = SliderState {
        stretch_m: s0,
        v_m_per_s: w0,
        psi,
    };
    let times: Vec<f64> = (0..(end - k0).max(k1 - k0 + 1))
        .map(|i| i as f64 * measured.dt_s)
        .collect();
    let states = leg(
        law,
        &rig.slider(),
        rig.pulling_speed(),
        &start,
        &times,
        &settings,
    )?;
    let mut out = LegRun {
        x: Vec::with_capacity(states.len()),
        v: Vec::with_capacity(states.len()),
        theta_s: Vec::with_capacity(states.len()),
        mu: Vec::with_capacity(states.len()),
        psi_next: states[next_onset(&states, k1 - k0, measured)].psi,
    };
    for st in states.iter().take(end - k0) {
        let (x, v) = rig.block(st.stretch_m, st.v_m_per_s);
        out.x.push(x);
        out.v.push(v);
        out.theta_s.push(law.theta_of_psi(0, st.psi[0]));
        out.mu
            .push(law.mu(st.v_m_per_s, &st.psi[..law.states.len()]));
    }
    Ok(out)
}

/// Where in a leg's run `states` the next leg's state is taken: the
/// settle after the run's own stick onset nearest the measured one (the
/// next leg starts `next` samples in, a settle after its onset), the
/// run's onsets found as the measured ones are (the slip rate falling
/// below the measured threshold). A run whose slip comes a little early
/// or late then hands on a young contact's state, as the measured next
/// leg starts from one, and not the still-aged or the already-healed
/// state at the measured time; a run that does not slip hands on its
/// state there.
fn next_onset(states: &[SliderState], next: usize, measured: &Measured<'_>) -> usize {
    let last = states.len() - 1;
    let stuck = |st: &SliderState| st.v_m_per_s.abs() < measured.threshold_m_per_s;
    let measured_onset = next.saturating_sub(measured.settle);
    (1..states.len())
        .filter(|&i| !stuck(&states[i - 1]) && stuck(&states[i]))
        .min_by_key(|&i| i.abs_diff(measured_onset))
        .map_or(next, |i| i + measured.settle)
        .min(last)
}

/// `law` on `rig` restarted at every large stick onset of `measured`
/// ([`major_legs`]), the state carried over from the previous leg's
/// simulation (the model's own memory), from `psi_start` at the first
/// onset (see the module's text).
///
/// # Errors
/// [`RsfSimError`] where a leg does not simulate.
pub fn resync(
    law: &RateState,
    rig: &SpringSlider,
    measured: &Measured<'_>,
    psi_start: f64,
    rtol: f64,
) -> Result<Resync, RsfSimError> {
    let legs = major_legs(rig, measured, &measured.legs());
    resync_legs(law, rig, measured, &legs, psi_start, rtol)
}

fn resync_legs(
    law: &RateState,
    rig: &SpringSlider,
    measured: &Measured<'_>,
    legs: &[(usize, usize)],
    psi_start: f64,
    rtol: f64,
) -> Result<Resync, RsfSimError> {
    let mut psi = [psi_start; MAX_STATES];
    let mut runs = Vec::with_capacity(legs.len());
    let mut psi_onsets = Vec::with_capacity(legs.len());
    for j in 0..legs.len() {
        psi_onsets.push(psi[0]);
        let run = run_leg(law, rig, measured, legs, j, psi, rtol)?;
        psi = run.psi_next;
        runs.push(run);
    }
    Ok(assemble(measured.x.len(), legs, &runs, psi_onsets))
}

/// The legs' runs as one resynchronised run of `n` samples.
fn assemble(n: usize, legs: &[(usize, usize)], runs: &[LegRun], psi_onsets: Vec<f64>) -> Resync {
    let mut out = Resync {
        x: vec![f64::NAN; n],
        v: vec![f64::NAN; n],
        theta_s: vec![f64::NAN; n],
        mu: vec![f64::NAN; n],
        scored: vec![false; n],
        legs: legs.to_vec(),
        overhang: Vec::new(),
        psi_onsets,
    };
    for (run, &(k0, k1)) in runs.iter().zip(legs) {
        for (i, &x) in run.x.iter().enumerate() {
            let k = k0 + i;
            if k >= k1 {
                out.overhang.push((k, x));
                continue;
            }
            out.x[k] = x;
            out.v[k] = run.v[i];
            out.theta_s[k] = run.theta_s[i];
            out.mu[k] = run.mu[i];
            out.scored[k] = true;
        }
    }
    out
}

/// Per leg, the spring's force drop (in μ: k·Δs/N, the largest stretch
/// less the smallest after it) and the time to that largest stretch (s:
/// the stick's length up to the leg's large slip, through any small ones).
fn cycle_features(
    rig: &SpringSlider,
    x: &[f64],
    legs: &[(usize, usize)],
    dt: f64,
) -> (Vec<f64>, Vec<f64>) {
    let k_over_n = rig.stiffness_n_per_m / rig.normal_force_n;
    let mut drops = Vec::new();
    let mut sticks = Vec::new();
    for &(k0, k1) in legs {
        let s: Vec<f64> = (k0..k1).map(|k| rig.stretch(x[k])).collect();
        let (peak, top) =
            s.iter().enumerate().fold(
                (0, f64::NEG_INFINITY),
                |m, (i, &v)| if v > m.1 { (i, v) } else { m },
            );
        let low = s[peak..].iter().copied().fold(f64::INFINITY, f64::min);
        drops.push(k_over_n * (top - low));
        sticks.push(peak as f64 * dt);
    }
    (drops, sticks)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The measured and the law's median drop and stick time over the scored
/// legs of `run`.
fn medians(rig: &SpringSlider, measured: &Measured<'_>, run: &Resync) -> (Medians, Medians) {
    let dt = measured.dt_s;
    let (drop_m, stick_m) = cycle_features(rig, measured.x, &run.legs, dt);
    let (drop_s, stick_s) = cycle_features(rig, &run.x, &run.legs, dt);
    (
        Medians {
            measured: median(drop_m),
            simulated: median(drop_s),
        },
        Medians {
            measured: median(stick_m),
            simulated: median(stick_s),
        },
    )
}

/// A slip whose drop is below this fraction of the recording's large drops
/// (their 90th percentile) does not end a leg: the leg runs on through it
/// to the next large slip. A real stick–slip has events of many sizes; a
/// homogeneous law predicts the large cycle, and the small slips within it
/// are part of what it must reproduce (as creep or as small slips).
pub const MINOR_SLIP: f64 = 0.25;

/// ∂k_c/∂θ of `law`'s critical stiffness (b_total − a)/Dc_min over the
/// fit's parameters `names` (`mu0`, `a`, `b1`, `dc1_m`, `b2`, `dc2_m`):
/// its standard error is the fit's covariance along it (the delta method).
pub fn critical_stiffness_gradient(law: &RateState, names: &[&str]) -> Vec<f64> {
    let (j, dc) = law
        .states
        .iter()
        .enumerate()
        .fold((0, f64::INFINITY), |m, (i, s)| {
            if s.dc_m < m.1 {
                (i, s.dc_m)
            } else {
                m
            }
        });
    let weakening = law.b_total() - law.a;
    let dc_name = format!("dc{}_m", j + 1);
    names
        .iter()
        .map(|&n| match n {
            "a" => -1.0 / dc,
            _ if n == dc_name => -weakening / (dc * dc),
            _ if n.starts_with('b') => 1.0 / dc,
            _ => 0.0,
        })
        .collect()
}

/// The legs of `legs` merged across minor slips ([`MINOR_SLIP`]).
pub fn major_legs(
    rig: &SpringSlider,
    measured: &Measured<'_>,
    legs: &[(usize, usize)],
) -> Vec<(usize, usize)> {
    let (drops, _) = cycle_features(rig, measured.x, legs, measured.dt_s);
    let mut sorted: Vec<f64> = drops.iter().copied().filter(|d| d.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let Some(&large) =
        sorted.get(((sorted.len() as f64 * 0.9) as usize).min(sorted.len().saturating_sub(1)))
    else {
        return legs.to_vec();
    };
    let mut out: Vec<(usize, usize)> = Vec::new();
    let mut start = None;
    for (&(k0, k1), &d) in legs.iter().zip(&drops) {
        let s = *start.get_or_insert(k0);
        if d >= MINOR_SLIP * large {
            out.push((s, k1));
            start = None;
        }
    }
    // A leg starts where a large slip ended and ends with the next. The
    // first onset has no slip of the legs' before it: it is kept only if
    // the recording's start holds one (else it is a flicker of the
    // stick's creep, and its state is not a young contact's). The samples
    // after the last large slip are no leg (a stick without its slip
    // leaves the leg's strength free): they are the last leg's overhang.
    let (before, _) = cycle_features(rig, measured.x, &[(0, legs[0].0)], measured.dt_s);
    if before[0] < MINOR_SLIP * large && out.len() > 1 {
        out.remove(0);
    }
    out
}

/// Dc's range, in units of the median slip distance.
pub const DC_RANGE: [f64; 2] = [1e-3, 10.0];

/// A cycle's offset of μ0 at most, in median drops.
const OFFSET_RANGE: f64 = 10.0;

/// The fewest cycles a fit takes.
pub const MIN_LEGS: usize = 3;

/// Fits a rate-and-state law to `measured` on `rig` (see the module's
/// text).
///
/// # Errors
/// [`StateLawError`] for a rig or options that are not one, too few
/// cycles, or no starting point that simulates.
pub fn fit(
    rig: &SpringSlider,
    measured: &Measured<'_>,
    options: &StateLawOptions,
) -> Result<StateLawFit, StateLawError> {
    check(rig, options)?;
    let legs = major_legs(rig, measured, &measured.legs());
    if legs.len() < MIN_LEGS {
        return Err(StateLawError::TooFewCycles {
            legs: legs.len(),
            needed: MIN_LEGS,
        });
    }
    let scored: Vec<usize> = legs.iter().flat_map(|&(a, b)| a..b).collect();
    let (lo, hi) = scored
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |m, &k| {
            (m.0.min(measured.x[k]), m.1.max(measured.x[k]))
        });
    let k_over_n = rig.stiffness_n_per_m / rig.normal_force_n;
    let mu_mean = scored
        .iter()
        .map(|&k| k_over_n * rig.stretch(measured.x[k]))
        .sum::<f64>()
        / scored.len() as f64;
    let (drops, _) = cycle_features(rig, measured.x, &legs, measured.dt_s);
    let drop = median(drops).max(1e-6);
    // The slip distance of a median drop.
    let slip = drop / k_over_n;
    // Dc between a thousandth of the median slip and ten slips: below, the
    // state follows the slip within a fraction of a sample (the law is
    // velocity-only there, and its simulation needlessly stiff); above,
    // the state does not change within a cycle.
    let dc = Coord::time_constant(slip, [DC_RANGE[0], DC_RANGE[1]]);
    let mut coords = vec![
        Coord::linear(mu_mean.abs().max(1e-3)),
        Coord::log(drop, 1e4),
        Coord::bounded(drop, -100.0, 100.0),
        dc,
    ];
    if options.states == 2 {
        coords.push(Coord::bounded(drop, -100.0, 100.0));
        coords.push(dc);
    }
    let mut problem = Fit {
        rig: *rig,
        measured: *measured,
        legs,
        options: *options,
        coords,
        offset: Coord::bounded(drop, -OFFSET_RANGE, OFFSET_RANGE),
        psi0: Vec::new(),
        range: (hi - lo).max(f64::MIN_POSITIVE),
    };
    // With iterations to spare, the best few starts are scouted.
    let scouting = options.max_iters > SCOUT_ITERS;
    let wanted = if scouting { SCOUTED } else { 1 };
    let starts = starting_point(&mut problem, (mu_mean, drop, slip), wanted)?;
    // The residuals: the legs' samples and their overhangs.
    let n = starts[0]
        .eval
        .1
        .as_ref()
        .map_or(scored.len(), |b| b.iter().map(Vec::len).sum());
    let p = starts[0].x.len();
    let mut settings = lsq::Options {
        max_iters: options.max_iters,
        tolerance: options.tolerance,
        dof: (n.saturating_sub(p)).max(1) as f64,
        lambda: 1e-3,
        max_rejected: 30,
        cost_floor: 0.5 * n as f64 * (10.0 * options.rtol).powi(2),
        settled: None,
    };
    let unbuilt = |()| {
        StateLawError::Start(RsfSimError::Protocol(
            "the normal equations could not be built at the start".to_string(),
        ))
    };
    // Each start solved a few iterations, the best solved on.
    let mut best: Option<(lsq::Solution<Fit<'_>>, Vec<f64>)> = None;
    let scouting = scouting && starts.len() > 1;
    for start in starts {
        problem.psi0 = start.psi0;
        let solution = if scouting {
            settings.max_iters = SCOUT_ITERS;
            match lsq::solve(&mut problem, start.x, start.eval, &settings) {
                Ok(s) => s,
                Err(()) => continue,
            }
        } else {
            lsq::solve(&mut problem, start.x, start.eval, &settings).map_err(unbuilt)?
        };
        if best.as_ref().is_none_or(|b| solution.cost < b.0.cost) {
            best = Some((solution, problem.psi0.clone()));
        }
        if !scouting {
            break;
        }
    }
    let (mut solution, psi0) = best.ok_or(()).map_err(unbuilt)?;
    problem.psi0 = psi0;
    if scouting && solution.stop == lsq::Stop::MaxIters {
        settings.max_iters = options.max_iters - SCOUT_ITERS;
        let scouted = solution.iterations;
        solution = lsq::solve(
            &mut problem,
            solution.x,
            (solution.cost, solution.eval),
            &settings,
        )
        .map_err(unbuilt)?;
        solution.iterations += scouted;
    }
    Ok(summarise(&problem, &solution, n))
}

fn check(rig: &SpringSlider, options: &StateLawOptions) -> Result<(), StateLawError> {
    for (name, v) in [
        ("block_mass_kg", rig.mass_kg),
        ("k1_n_per_m", rig.stiffness_n_per_m),
        ("normal_force_n", rig.normal_force_n),
        ("|belt_speed_m_per_s|", rig.belt_speed_m_per_s.abs()),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(StateLawError::Rig(format!(
                "`{name}` = {v}: a state law's simulation needs a finite value > 0"
            )));
        }
    }
    if !(1..=MAX_STATES).contains(&options.states) {
        return Err(StateLawError::Option {
            name: "states",
            value: options.states.to_string(),
            expected: "1 or 2 state variables",
        });
    }
    if !(options.rtol > 0.0 && options.rtol < 1e-3) {
        return Err(StateLawError::Option {
            name: "rtol",
            value: options.rtol.to_string(),
            expected: "a relative tolerance in (0, 1e-3)",
        });
    }
    Ok(())
}

/// [`fit`] on a conditioned recording of a block-only rig: the chain's
/// displacement, velocity, stick samples and threshold, the rig's mass,
/// spring, normal force and belt speed.
///
/// # Errors
/// [`StateLawError::Rig`] for a rig with an angle body, and as [`fit`].
pub fn fit_states(
    states: &super::chain::States,
    rig: &crate::model::rig::PhysicalRig,
    options: &StateLawOptions,
) -> Result<StateLawFit, StateLawError> {
    let slider = SpringSlider::of(rig)?;
    // The slips found as steps of the unfiltered displacement where the
    // chain searched for them (a filtered velocity's threshold splits a
    // noisy stick into many), else the velocity's segmentation.
    let phases = match &states.slips {
        Some(slips) if states.slips_searched >= states.x.len() => slips.phases(states.x.len()),
        _ => states.segmentation.motion.clone(),
    };
    let stick: Vec<bool> = phases
        .iter()
        .map(|&m| m == crate::model::Phase::Stick)
        .collect();
    let measured = Measured {
        x: &states.x,
        observed: &states.x_raw,
        v: &states.v,
        stick: &stick,
        dt_s: states.dt_s,
        threshold_m_per_s: states.segmentation.threshold_m_per_s,
        settle: states.smear_samples,
        measured_rate: false,
    };
    fit(&slider, &measured, options)
}

mod solve;

use solve::{starting_point, summarise, Fit, SCOUTED, SCOUT_ITERS};

#[cfg(test)]
mod tests;
