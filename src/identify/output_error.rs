//! Identification by simulation ("output error"): the parameters of the
//! free friction branches are those for which the exact event-driven
//! simulator, restarted at every cycle from a state where the block is
//! known to stick, reproduces the measured displacement (and, on a two-dof
//! rig, the angle body's leg displacement y) sample by sample.
//!
//! # The cost
//!
//! ```text
//! C(θ, w) = ½ Σ_cycles Σ_k∈cycle [ (x̂_k(θ, w_c) − x_k)² + ρ²·(ŷ_k(θ, w_c) − y_k)² ] / L²
//! ```
//!
//! over the samples each [`Cycle`] counts (`start..end`, less any sample
//! [`Measurement::counted`] leaves out), where x̂, ŷ are the simulated
//! motions on the recording's own grid, L the rig's length scale and
//! ρ = σx/σy the ratio of the two channels' noise (estimated from the data
//! by third differences unless given). Only measured displacements enter:
//! no signal is filtered or differentiated, so a slip of a handful of
//! samples, which a low-pass filter would smear into a slower, weaker one,
//! is fitted without that bias.
//!
//! # The restart rule
//!
//! Cycle c is simulated from sample `start` with the block sticking
//! (v = belt speed exactly) at the restart position x0, and on a two-dof
//! rig the angle body at (y0, vy0). The restart must be a sample where the
//! block sticks, normally a measured stick onset (as `compare`'s
//! resynchronised run restarts). A restart later in the stick would let
//! the samples after the slip pin where it ended, but it also lets a trial
//! static value below the force already reached slip at once and slip
//! again in step with the measured slip, a false optimum (seen in trials:
//! 10–90 % errors in Ts from a few starts), so it is not offered. With
//! [`OutputErrorOptions::fit_restarts`] (the default) the restart state is
//! not taken from a single noisy sample but fitted per cycle (x0; and y0,
//! vy0 on a two-dof rig) as nuisance parameters, starting from the given
//! state with x0 re-estimated from the cycle's first quarter (in stick
//! x = x0 + vb·t exactly). That matters: in the breakaway condition
//! k·x = Ts a restart position off by σx moves the simulated breakaway by
//! σx/|vb|, many samples on a slow belt, and would be read as an error in
//! Ts.
//!
//! # The solver
//!
//! Levenberg–Marquardt (Marquardt's diagonal scaling, Nielsen's damping
//! update) written here rather than argmin's trust region, because the
//! normal matrix is an arrow: p global parameters plus q ≤ 3 nuisances
//! per cycle, each coupled only to its own cycle. The nuisances are
//! eliminated cycle by cycle (Schur complement), so a step costs
//! O(C·q³ + p³) whatever the number of cycles C, where argmin's dense
//! Steihaug subproblem would work on (p + qC)² matrices. Each cost
//! evaluation is one simulation per cycle, run in parallel with rayon. The
//! solve stops when the undamped Gauss–Newton step would lower the cost by
//! less than `tolerance·C/dof` (moving the parameters by less than
//! √tolerance standard errors), when no step lowers the cost, or at
//! `max_iters`.
//!
//! Parameters live in internal coordinates scaled as in [`super::fit`]:
//! the static value (`ts`, `tc`) as ts₀·e^u, within a factor 10 of the
//! (scanned) start ts₀ and with its sign (that of its slip direction);
//! kinetic force levels (`tmin`, `td`) between zero and ten times the
//! static value with its sign (friction opposes the slip); amplitudes (`a1`, `a2`) within
//! ±10|ts₀|, decay speeds (`vs`, `t1`, `t2`) through their logarithm
//! within a factor 1000 of the largest slip speed observed in the start's
//! simulation, `gamma·vmax ≥ −0.999`; `0 < t1 < t2` by ordering the terms
//! at the end. Fixed parameters (`vmax`, `v0`) stay as given.
//!
//! Before the first step each free branch's start is scanned on at most
//! four cycles: a grid of its static value (factors 1/1.5 … 1.5 in steps
//! of 5 %, [`OutputErrorOptions::static_scan`]) times its kinetic curve
//! (the ratios `tmin/ts`, `td/ts` from 0.2 to 1.2 in steps of 0.05, so
//! that a start on the wrong side of the static value can cross it; or
//! factors 1/8 … 8 on `gamma`, the amplitudes or `cv`,
//! [`OutputErrorOptions::shape_scan`]), then golden-section search of
//! each in turn on the best bracket. The static value sets *when* each
//! simulated slip happens (δt = δTs/(k·|vb|)), so the cost is flat in it
//! once the simulated slip leaves the cycle, and a 20 % error in a
//! starting Ts would stall any local method; the kinetic curve decides
//! whether a slip happens at all (a linear branch velocity strengthening
//! slides, one 20 % too steep runs away), and without a slip the timing
//! cannot be seen: hence the two-dimensional grid.
//!
//! # Sensitivities
//!
//! The simulator locates every stick/slip event to round-off, so the
//! sampled outputs are piecewise smooth (C¹: position and velocity are
//! continuous through the events) in the parameters. The Jacobian is by
//! central differences with the step
//! `h_j = η·max(1, |u_j|)/max(1, s_j)` in internal coordinates,
//! `η = rtol^(1/3)` (4.6e-4 for the default rtol = 1e-10) and s_j the
//! largest |∂r/∂u_j| of the previous Jacobian (residuals in units of the
//! rig's length L): each perturbation moves the outputs by about η·L at
//! most, balancing the truncation error O(h²) against the simulation's
//! error ~rtol/h. The division matters for the static value and the
//! restart positions, whose unit change moves a breakaway by a whole
//! stick. Where an event passes a sample within ±h the derivative has a
//! kink (the acceleration jumps at a slip's end) and that one entry is
//! off by O(h); the tests check that η and η/4 give the same Jacobian
//! elsewhere to 1e-5 of each column.
//!
//! # Uncertainties
//!
//! As [`super::fit`]: covariance s²·(JᵀJ)⁺ with s² = 2C/(n − p − qC), for
//! the global parameters the Schur complement's inverse (the marginal
//! covariance, the nuisances' uncertainty included), after equilibration;
//! directions with singular value below 1e-6 of the largest are
//! undetermined (infinite standard error, a warning), and the same
//! warnings as the back-solve for large relative errors, correlations and
//! parameters at a bound. In each [`BranchFit`] `rmse` is the
//! **displacement** RMSE (m) of the cycles that slip that way and `n`
//! their number of samples (the back-solve's are forces and force points).
//!
//! # Assumptions
//!
//! The rig's parameters (masses, springs, dampers, belt speed) are exact:
//! every misfit is put on the friction law. Noise is white and independent
//! between samples (estimated per channel from third differences, which
//! the motion barely affects). Each restart sample sticks.
//!
//! # How it differs from the back-solve
//!
//! The back-solve ([`super::chain`], [`super::fit`]) forms the friction
//! force from the equations of motion with filtered, differentiated
//! signals and fits T(v) to (v, F) points: fast and model-free in the time
//! domain, but the filter that tames the differentiated noise also lowers
//! and widens short slips, biasing the kinetic curve and the breakaway,
//! and the noise in v makes it an errors-in-variables fit. Output error
//! needs a start (from the back-solve), and simulations, but its residuals
//! are raw displacement noise.
//!
//! Measured on the tests' twins of a paper-on-paper spring–slider (10 g,
//! 3500 N/m, 2 kHz, −100 µm/s, slips of 13–18 samples, σx = 0.5 µm, so
//! that central-difference velocity noise is half the slip speed; 20
//! cycles; starts 20 % off): output error finds Ts within 0.25 % and the
//! kinetic curve within 1.5 % of |Ts| over all slip speeds, with honest
//! standard errors; the back-solve (elliptic filter at 100–400 Hz,
//! F = m·a + k·x) is 5–18 % off in Ts (its breakaway force; extrapolating
//! its Stribeck fit to v = 0 is useless) and 4–11 % on the curve over
//! the speeds it sees, at its best cutoff.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rayon::prelude::*;
use serde::Serialize;

use super::fit::{BranchFit, Form};
use crate::model::laws::{Asymmetric, Branch, Direction};
use crate::model::rig::PhysicalRig;
use crate::model::{Contact, Conventions, Model, ModelError, Params, RigKind};
use crate::simulate::{Phase, Settings, SimError, Simulator, TrajectoryRecorder};

/// Directions whose singular value (of the equilibrated, nuisance-profiled
/// Jacobian) is below this fraction of the largest are undetermined, as in
/// [`super::fit`].
const SINGULAR_CUTOFF: f64 = 1e-6;

/// A parameter takes part in an undetermined direction when its component
/// in the (unit) null vector exceeds this.
const NULL_COMPONENT: f64 = 1e-3;

/// Relative standard error above which a parameter is reported as not
/// identifiable.
const MAX_RELATIVE_STDERR: f64 = 0.5;

/// |correlation| above which two parameters are reported as confounded.
const MAX_CORRELATION: f64 = 0.995;

/// Decay speeds stay within this factor of the observed slip speed.
const TIME_CONSTANT_RANGE: f64 = 1e3;

/// The static value stays within this factor of its start.
const STATIC_RANGE: f64 = 10.0;

/// Kinetic force levels and amplitudes stay within this multiple of the
/// starting static value.
const FORCE_RANGE: f64 = 10.0;

/// `gamma·vmax` stays above this so that 1 + gamma·v > 0 on the data.
const MIN_GAMMA_VMAX: f64 = -0.999;

/// The scans use at most this many cycles, spread evenly.
const SCAN_CYCLES: usize = 4;

/// Grid points of the static-value scan (steps of 5 % over 1/1.5 … 1.5:
/// the cost grows with the distance between simulated and measured slips,
/// so its grid minimum lies next to the true one).
const SCAN_POINTS: usize = 17;

/// Grid points of the shape scan (ratios 0.2 … 1.2 in steps of 0.05, or
/// factors 1/8 … 8 in steps of 23 %).
const SHAPE_POINTS: usize = 21;

/// The ratios of kinetic level to static value the shape scan covers for
/// the linear and Stribeck forms: from a drop to a fifth of the static
/// value to slight velocity strengthening.
const RATIO_RANGE: [f64; 2] = [0.2, 1.2];

/// Golden-section iterations after the grid (bracket shrinks 0.618¹⁴ ≈
/// 1e-3 of two grid steps).
const SCAN_REFINE: usize = 14;

/// Consecutive rejected steps after which no step lowers the cost.
const MAX_REJECTED: u32 = 25;

/// Why an output-error fit could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OutputErrorError {
    /// A measured channel or mask of the wrong length.
    #[error("`{what}` has {found} samples but `x` has {expected}")]
    LengthMismatch {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// A counted sample that is not a finite number.
    #[error("`{what}[{index}]` is {value}; expected a finite number (or leave the sample out of `counted`)")]
    NonFinite {
        what: &'static str,
        index: usize,
        value: f64,
    },
    /// The sample spacing.
    #[error("sample spacing {dt_s} s: expected a positive finite number")]
    InvalidSpacing { dt_s: f64 },
    /// A two-dof rig without the angle body's displacement.
    #[error("a two-dof rig needs the angle body's displacement `y`")]
    MissingAngle,
    /// No cycles given.
    #[error("no cycles to fit")]
    NoCycles,
    /// A cycle outside the recording or too short.
    #[error("cycle {cycle}: samples {start}..{end} of {samples}: expected start < end ≤ {samples} with at least 3 samples")]
    InvalidCycle {
        cycle: usize,
        start: usize,
        end: usize,
        samples: usize,
    },
    /// Cycles sharing samples (each sample counts once).
    #[error("cycle {cycle} starts at sample {start}, inside cycle {previous} (ends at {previous_end}): cycles must be ordered and must not overlap")]
    OverlappingCycles {
        cycle: usize,
        start: usize,
        previous: usize,
        previous_end: usize,
    },
    /// A restart state that is not finite.
    #[error("cycle {cycle} (sample {sample}): restart state `{component}` is {value}; expected a finite number")]
    InvalidRestart {
        cycle: usize,
        sample: usize,
        component: &'static str,
        value: f64,
    },
    /// Neither branch is free.
    #[error("no branch is free: nothing to fit")]
    NothingToFit,
    /// Both branches are mirrors.
    #[error("both branches are `Mirror`: at least one must be given")]
    MirrorOfMirror,
    /// A branch whose parameters are bad.
    #[error("{direction} branch: {source}")]
    InvalidBranch {
        direction: &'static str,
        #[source]
        source: ModelError,
    },
    /// A free branch whose static value has the wrong sign.
    #[error("{direction} branch: static value {value}: expected a {expected} force (the sign of its slip direction)")]
    StaticSign {
        direction: &'static str,
        value: f64,
        expected: &'static str,
    },
    /// A bad option.
    #[error("option `{name}` is {value}; expected {expected}")]
    InvalidOption {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    /// The rig and law do not make a model.
    #[error("the law cannot be simulated on this rig: {0}")]
    Model(#[from] ModelError),
    /// Every cycle failed to simulate at the start.
    #[error("every cycle failed to simulate at the starting parameters; the first, cycle {cycle} (sample {sample}): {message}")]
    AllCyclesFailed {
        cycle: usize,
        sample: usize,
        message: String,
    },
    /// A start outside the parameter bounds, clamped into them, with a
    /// cycle that does not simulate.
    #[error("cycle {cycle} (sample {sample}) does not simulate at the start clamped into the parameter bounds: {message}")]
    StartFails {
        cycle: usize,
        sample: usize,
        message: String,
    },
    /// A free branch whose direction never slips in any simulated cycle.
    #[error("the {direction} branch never slips in any cycle simulated at the starting parameters (after the static-value scan): its parameters cannot be fitted")]
    NeverSlips { direction: &'static str },
    /// Not more residuals than parameters.
    #[error("{residuals} residuals for {parameters} parameters (branches and restarts): need more samples")]
    TooFewSamples { residuals: usize, parameters: usize },
}

/// The measured signals, on a uniform grid.
#[derive(Debug, Clone, Copy)]
pub struct Measurement<'a> {
    /// Sample spacing, s.
    pub dt_s: f64,
    /// Block displacement, m: calibrated, despiked if need be, but neither
    /// filtered nor differentiated.
    pub x_m: &'a [f64],
    /// The angle body's leg displacement y = r·φ, m (two-dof rigs).
    pub y_m: Option<&'a [f64]>,
    /// Which samples count in the cost (`false`: left out, e.g. despiked
    /// or out of range); `None` counts every sample of every cycle.
    pub counted: Option<&'a [bool]>,
}

/// One cycle of the cost: samples `start..end`, simulated from the restart
/// state at `start`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Cycle {
    /// The restart sample: the block sticks there.
    pub start: usize,
    /// One past the last sample counted (usually the next restart).
    pub end: usize,
    /// The measured state at `start`, SI units: x (m), v (m/s, ignored:
    /// a sticking block moves with the belt exactly), y (m), vy (m/s);
    /// y and vy are ignored on a block-only rig.
    pub state: [f64; 4],
}

impl Cycle {
    /// Cycles between consecutive restarts `(sample, state)`: cycle i
    /// covers `restarts[i].0 .. restarts[i + 1].0`, so the last restart
    /// only closes the cycle before it and every sample counts once.
    pub fn between(restarts: &[(usize, [f64; 4])]) -> Vec<Cycle> {
        restarts
            .windows(2)
            .map(|w| Cycle {
                start: w[0].0,
                end: w[1].0,
                state: w[0].1,
            })
            .collect()
    }
}

/// What to do with a branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BranchRole {
    /// Fitted, starting from this branch (physical units, N and m/s); its
    /// fixed parameters (`vmax`, `v0`) stay as given.
    Free(Branch),
    /// Held at this branch.
    Fixed(Branch),
    /// The other branch mirrored (same magnitudes, opposite sign), as
    /// `ModelFile::law_or_mirror` simulates a model with one branch.
    Mirror,
}

/// Settings of [`fit_output_error`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OutputErrorOptions {
    /// Most Levenberg–Marquardt iterations (Jacobians); reaching it gives a
    /// warning (default 40).
    pub max_iters: u64,
    /// Stop when the Gauss–Newton step would lower the cost by less than
    /// `tolerance·cost/dof` (default 1e-6: steps below 1e-3 standard
    /// errors).
    pub tolerance: f64,
    /// The simulator's relative tolerance (default 1e-10; atol is 1e-3 of
    /// it, in the rig's nondimensional units).
    pub rtol: f64,
    /// Fit each cycle's restart state (x0; and y0, vy0 on a two-dof rig)
    /// as nuisance parameters (default true); otherwise the given states
    /// are used as they are.
    pub fit_restarts: bool,
    /// Scan each free branch's static value over the factors 1/s … s of
    /// its start before the solve (default `Some(1.5)`); `None` skips it.
    pub static_scan: Option<f64>,
    /// Then scan the kinetic curve (the ratios `tmin/ts` and `td/ts` from
    /// 0.2 to 1.2; the factors 1/s … s on `gamma`, `a1` and `a2`, or `cv`;
    /// default `Some(8)`), and the static value again; `None` skips it.
    pub shape_scan: Option<f64>,
    /// Central-difference step η in internal coordinates (default
    /// rtol^(1/3)).
    pub fd_step: Option<f64>,
    /// σy/σx, the noise of the angle channel over the displacement's;
    /// `None` estimates both from the data (third differences).
    pub y_sigma_ratio: Option<f64>,
}

impl Default for OutputErrorOptions {
    fn default() -> Self {
        OutputErrorOptions {
            max_iters: 40,
            tolerance: 1e-6,
            rtol: 1e-10,
            fit_restarts: true,
            static_scan: Some(1.5),
            shape_scan: Some(8.0),
            fd_step: None,
            y_sigma_ratio: None,
        }
    }
}

/// How one cycle fared at the optimum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleReport {
    pub start: usize,
    pub end: usize,
    /// Whether the cycle took part in the fit (it is dropped when its
    /// simulation fails at the start).
    pub used: bool,
    /// Why it was dropped.
    pub failure: Option<String>,
    /// Whether the simulation slipped positive / negative in the cycle.
    pub slips_positive: bool,
    pub slips_negative: bool,
    /// Displacement RMSE over the cycle's counted samples, m.
    pub rmse_m: f64,
}

/// The result of [`fit_output_error`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OutputErrorFit {
    /// The fitted positive branch (`None` unless it was free).
    pub positive: Option<BranchFit>,
    /// The fitted negative branch (`None` unless it was free).
    pub negative: Option<BranchFit>,
    /// The law as simulated at the optimum (physical units), fixed and
    /// mirrored branches included (not serialised: the branches are).
    #[serde(skip)]
    pub law: Asymmetric,
    /// RMS of simulated − measured displacement over the counted samples
    /// of the cycles used, m.
    pub displacement_rmse_m: f64,
    /// The same for the angle body's y (two-dof rigs), m.
    pub angle_rmse_m: Option<f64>,
    /// Noise levels estimated from the data by third differences, m.
    pub x_noise_m: Option<f64>,
    pub y_noise_m: Option<f64>,
    /// Cycles used and samples counted.
    pub cycles: usize,
    pub samples: usize,
    /// Cycle simulations run.
    pub evaluations: u64,
    /// Levenberg–Marquardt iterations (Jacobians).
    pub iterations: u64,
    /// The restart state of each given cycle at the optimum (SI units;
    /// the given one for a dropped cycle).
    pub restart_states: Vec<[f64; 4]>,
    /// The simulated displacement at the optimum on the recording's grid
    /// (NaN outside the cycles used), m.
    pub simulated_x_m: Vec<f64>,
    /// The same for y (two-dof rigs).
    pub simulated_y_m: Option<Vec<f64>>,
    pub cycle_reports: Vec<CycleReport>,
    /// Problems that do not prevent a result: dropped cycles, cycles that
    /// never slip, parameters not determined, the iteration limit.
    pub warnings: Vec<String>,
}

// ---------------------------------------------------------------------------
// Internal coordinates
// ---------------------------------------------------------------------------

/// θ = scale·clamp(u) or θ = scale·exp(clamp(u)) (after `fit.rs`'s private
/// `Coord`, with signed scales for the force levels).
#[derive(Debug, Clone, Copy)]
struct Coord {
    log: bool,
    scale: f64,
    lo: f64,
    hi: f64,
}

impl Coord {
    fn linear(scale: f64, lo: f64, hi: f64) -> Coord {
        Coord {
            log: false,
            scale,
            lo,
            hi,
        }
    }

    fn log(scale: f64, range: f64) -> Coord {
        let r = range.ln();
        Coord {
            log: true,
            scale,
            lo: -r,
            hi: r,
        }
    }

    fn theta(&self, u: f64) -> f64 {
        let c = u.clamp(self.lo, self.hi);
        if self.log {
            self.scale * c.exp()
        } else {
            self.scale * c
        }
    }

    /// dθ/du (inside the bounds, where the solver keeps u).
    fn dtheta(&self, u: f64) -> f64 {
        if self.log {
            self.scale * u.clamp(self.lo, self.hi).exp()
        } else {
            self.scale
        }
    }

    fn internal(&self, theta: f64) -> f64 {
        let u = if self.log {
            (theta / self.scale).ln()
        } else {
            theta / self.scale
        };
        if u.is_nan() {
            0.0
        } else {
            u.clamp(self.lo, self.hi)
        }
    }

    fn at_bound(&self, u: f64) -> Option<&'static str> {
        let tol = 1e-9 * (1.0 + u.abs());
        if u <= self.lo + tol {
            Some("lower")
        } else if u >= self.hi - tol {
            Some("upper")
        } else {
            None
        }
    }
}

/// The coordinates of `form`'s fitted parameters: `ts` the signed starting
/// static value, `v` the observed slip-speed scale.
fn coords(form: Form, ts: f64, v: f64) -> Vec<Coord> {
    let f = ts.abs();
    let static_value = Coord::log(ts, STATIC_RANGE);
    let level = Coord::linear(ts, 0.0, FORCE_RANGE);
    let amplitude = Coord::linear(f, -FORCE_RANGE, FORCE_RANGE);
    let speed = Coord::log(v, TIME_CONSTANT_RANGE);
    match form {
        Form::Linear => vec![static_value, level],
        Form::DoubleExponential => vec![static_value, amplitude, speed, amplitude, speed],
        Form::NegativeSlope => vec![
            static_value,
            Coord::linear(1.0 / v, MIN_GAMMA_VMAX, TIME_CONSTANT_RANGE),
        ],
        Form::Stribeck => vec![static_value, level, speed],
        Form::CoulombViscous => vec![
            static_value,
            Coord::linear(f / v, -TIME_CONSTANT_RANGE, TIME_CONSTANT_RANGE),
        ],
    }
}

// ---------------------------------------------------------------------------
// The problem
// ---------------------------------------------------------------------------

/// A free branch: its slip direction, form, fixed parameters, coordinates
/// and where its parameters sit in the global vector.
#[derive(Debug, Clone)]
struct Free {
    slip: Direction,
    form: Form,
    fixed: Vec<f64>,
    coords: Vec<Coord>,
    offset: usize,
}

impl Free {
    fn branch(&self, u: &[f64]) -> Branch {
        let theta: Vec<f64> = self
            .coords
            .iter()
            .zip(&u[self.offset..])
            .map(|(c, &x)| c.theta(x))
            .collect();
        Branch::from_slices(self.form, &theta, &self.fixed)
            .expect("the coordinates match the form's fitted parameters")
    }
}

fn direction(slip: Direction) -> &'static str {
    match slip {
        Direction::Positive => "positive",
        Direction::Negative => "negative",
    }
}

/// A cycle in nondimensional units.
#[derive(Debug, Clone, Copy)]
struct CycleNd {
    start: usize,
    end: usize,
    /// x1, x2 (= vb), y1, y2 as measured.
    state: [f64; 4],
}

/// One simulated cycle.
#[derive(Debug, Clone)]
struct CycleSim {
    /// Weighted, scaled residuals of the counted samples: x then (two-dof)
    /// y, sample by sample.
    residuals: Vec<f64>,
    x_m: Vec<f64>,
    y_m: Vec<f64>,
    /// Per direction (positive, negative): smallest and largest slip speed
    /// at the samples, m/s; `None` when the cycle never slips that way.
    speeds: [Option<[f64; 2]>; 2],
}

/// Why a cycle could not be simulated.
#[derive(Debug, Clone)]
enum CycleFailure {
    Simulation(SimError),
    /// The parameters do not make a valid model.
    Model(ModelError),
    Short {
        got: usize,
        expected: usize,
    },
}

impl std::fmt::Display for CycleFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CycleFailure::Simulation(e) => write!(f, "{e}"),
            CycleFailure::Model(e) => write!(f, "{e}"),
            CycleFailure::Short { got, expected } => {
                write!(f, "the simulation gave {got} of {expected} samples")
            }
        }
    }
}

type SimResult = Result<CycleSim, CycleFailure>;

/// Everything fixed during the fit.
struct Problem<'a> {
    params: Params,
    kind: RigKind,
    /// Metres per unit of x1, m/s per unit of x2, N per unit of T.
    length: f64,
    speed: f64,
    force: f64,
    dt_tau: f64,
    vb: f64,
    x: &'a [f64],
    y: Option<&'a [f64]>,
    counted: Option<&'a [bool]>,
    /// √weight of the y residuals relative to x (σx/σy).
    y_weight: f64,
    cycles: Vec<CycleNd>,
    roles: [BranchRole; 2],
    free: Vec<Free>,
    /// Global parameters (all free branches).
    p: usize,
    /// Nuisances per cycle (0, 1 or 3).
    q: usize,
    rtol: f64,
}

impl Problem<'_> {
    fn dim(&self) -> usize {
        if self.kind == RigKind::TwoDof {
            4
        } else {
            2
        }
    }

    /// The law (physical units) at the global parameters u.
    fn law(&self, u: &[f64]) -> Asymmetric {
        let mut got: [Option<Branch>; 2] = [None, None];
        for (i, role) in self.roles.iter().enumerate() {
            got[i] = match role {
                BranchRole::Fixed(b) => Some(*b),
                BranchRole::Free(_) => {
                    let slip = if i == 0 {
                        Direction::Positive
                    } else {
                        Direction::Negative
                    };
                    self.free
                        .iter()
                        .find(|f| f.slip == slip)
                        .map(|f| f.branch(u))
                }
                BranchRole::Mirror => None,
            };
        }
        let positive = got[0].unwrap_or_else(|| got[1].expect("one branch is given").mirrored());
        let negative = got[1].unwrap_or_else(|| positive.mirrored());
        Asymmetric { positive, negative }
    }

    fn model(&self, law: &Asymmetric) -> Result<Model, ModelError> {
        let nondim = Asymmetric {
            positive: law.positive.scaled(self.force, self.speed),
            negative: law.negative.scaled(self.force, self.speed),
        };
        nondim.positive.validate("positive")?;
        nondim.negative.validate("negative")?;
        Model::with_law(
            self.params,
            nondim,
            self.kind,
            Conventions::Derived,
            Contact::Unilateral,
        )
    }

    /// The nondimensional restart state of cycle c with nuisances w.
    fn restart(&self, c: usize, w: &[f64]) -> [f64; 4] {
        let mut s = self.cycles[c].state;
        s[1] = self.vb;
        match self.q {
            1 => s[0] += w[0],
            3 => {
                s[0] += w[0];
                s[2] += w[1];
                s[3] += w[2];
            }
            _ => {}
        }
        s
    }

    fn is_counted(&self, k: usize) -> bool {
        self.counted.is_none_or(|m| m[k])
    }

    /// Simulates cycle c under `model` with nuisances w.
    fn simulate(&self, model: &Model, c: usize, w: &[f64]) -> SimResult {
        let cy = self.cycles[c];
        let n = cy.end - cy.start;
        let settings = Settings {
            rtol: self.rtol,
            atol: 1e-3 * self.rtol,
            t_end: (n - 1) as f64 * self.dt_tau,
            // Guards sampled finer than the grid, as `compare` does; on a
            // block-only rig the guards are monotone in stick (the force
            // needed grows linearly) and one-signed in slip, so steps of a
            // few samples cannot miss a crossing, and stick is then cheap.
            max_step: self.dt_tau.clamp(1e-3, 1.0) * if self.y.is_some() { 1.0 } else { 8.0 },
            max_steps: Some(200 * n as u64 + 10_000),
            ..Settings::default()
        };
        let s0 = self.restart(c, w);
        let mut sim = Simulator::new(model.clone(), &s0[..self.dim()], 0.0, settings)
            .map_err(CycleFailure::Simulation)?;
        let mut rec = TrajectoryRecorder::uniform(0.0, self.dt_tau);
        sim.run(&mut rec).map_err(CycleFailure::Simulation)?;
        rec.finish(sim.time(), sim.state(), sim.phase());
        if rec.len() < n {
            return Err(CycleFailure::Short {
                got: rec.len(),
                expected: n,
            });
        }
        let two_dof = self.y.is_some();
        let mut residuals = Vec::with_capacity(if two_dof { 2 * n } else { n });
        let mut x_m = Vec::with_capacity(n);
        let mut y_m = Vec::with_capacity(if two_dof { n } else { 0 });
        let mut speeds: [Option<[f64; 2]>; 2] = [None, None];
        for i in 0..n {
            let s = rec.x[i];
            let k = cy.start + i;
            let xs = s[0] * self.length;
            x_m.push(xs);
            let ys = s[2] * self.length;
            if two_dof {
                y_m.push(ys);
            }
            if self.is_counted(k) {
                residuals.push((xs - self.x[k]) / self.length);
                if let Some(y) = self.y {
                    residuals.push(self.y_weight * (ys - y[k]) / self.length);
                }
            }
            let d = match rec.phase[i] {
                Phase::SlipPositive => 0,
                Phase::SlipNegative => 1,
                _ => continue,
            };
            let v = (self.vb - s[1]).abs() * self.speed;
            let r = speeds[d].get_or_insert([v, v]);
            r[0] = r[0].min(v);
            r[1] = r[1].max(v);
        }
        Ok(CycleSim {
            residuals,
            x_m,
            y_m,
            speeds,
        })
    }

    /// Runs `tasks` (cycle, model index, nuisances) in parallel.
    fn run(&self, models: &[Model], tasks: &[(usize, usize, [f64; 3])]) -> Vec<SimResult> {
        tasks
            .par_iter()
            .map(|&(c, m, w)| self.simulate(&models[m], c, &w))
            .collect()
    }
}

/// ½‖r‖² of the active cycles; +∞ when one failed.
fn cost_of(results: &[SimResult]) -> f64 {
    let mut sum = 0.0;
    for r in results {
        match r {
            Ok(sim) => sum += sim.residuals.iter().map(|v| v * v).sum::<f64>(),
            Err(_) => return f64::INFINITY,
        }
    }
    let c = 0.5 * sum;
    if c.is_finite() {
        c
    } else {
        f64::INFINITY
    }
}

/// The noise of a signal from its third differences, robustly (median
/// absolute deviation): for white noise of level σ,
/// x[k+2] − 3x[k+1] + 3x[k] − x[k−1] has variance 20σ², and the smooth
/// motion adds only x‴·dt³ (second differences leave ẍ·dt², which for the
/// angle body at 1 kHz is as large as the noise); the few samples around
/// events, where x‴ jumps, the median ignores. `None` for fewer than 10
/// usable samples or zero.
fn noise_level(v: &[f64], counted: Option<&[bool]>, cycles: &[CycleNd]) -> Option<f64> {
    let ok = |k: usize| counted.is_none_or(|m| m[k]);
    let mut d3 = Vec::new();
    for c in cycles {
        for k in c.start + 1..c.end.saturating_sub(2) {
            if ok(k - 1) && ok(k) && ok(k + 1) && ok(k + 2) {
                d3.push(v[k + 2] - 3.0 * v[k + 1] + 3.0 * v[k] - v[k - 1]);
            }
        }
    }
    let mut d2 = d3;
    if d2.len() < 10 {
        return None;
    }
    let median = |x: &mut Vec<f64>| {
        x.sort_by(f64::total_cmp);
        x[x.len() / 2]
    };
    let m = median(&mut d2);
    let mut dev: Vec<f64> = d2.iter().map(|d| (d - m).abs()).collect();
    let mad = median(&mut dev);
    let sigma = 1.4826 * mad / 20f64.sqrt();
    (sigma.is_finite() && sigma > 0.0).then_some(sigma)
}

// ---------------------------------------------------------------------------
// Linear algebra
// ---------------------------------------------------------------------------

/// The pseudo-inverse of a small symmetric positive semi-definite matrix,
/// after Jacobi scaling, dropping eigenvalues below `cutoff` of the largest
/// (after `fit.rs`'s private `solve_symmetric`).
fn pinv_symmetric(m: &DMatrix<f64>, cutoff: f64) -> DMatrix<f64> {
    let k = m.nrows();
    if k == 0 {
        return DMatrix::zeros(0, 0);
    }
    let s = DVector::from_fn(k, |i, _| {
        let d = m[(i, i)];
        if d > 0.0 && d.is_finite() {
            1.0 / d.sqrt()
        } else {
            0.0
        }
    });
    let ms = DMatrix::from_fn(k, k, |i, j| s[i] * m[(i, j)] * s[j]);
    let mut out = DMatrix::zeros(k, k);
    if !ms.iter().all(|v| v.is_finite()) {
        return out;
    }
    let Some(eig) = SymmetricEigen::try_new(ms, f64::EPSILON, 1000) else {
        return out;
    };
    let lmax = eig.eigenvalues.iter().fold(0.0f64, |a, &l| a.max(l));
    for (l, q) in eig.eigenvalues.iter().zip(eig.eigenvectors.column_iter()) {
        if *l > cutoff * lmax {
            out += q * q.transpose() / *l;
        }
    }
    DMatrix::from_fn(k, k, |i, j| s[i] * out[(i, j)] * s[j])
}

/// The normal equations of the arrow-shaped problem: global block A, and
/// per cycle its coupling B (p×q), own block D (q×q) and gradient parts.
struct Normal {
    a: DMatrix<f64>,
    g: DVector<f64>,
    b: Vec<DMatrix<f64>>,
    d: Vec<DMatrix<f64>>,
    h: Vec<DVector<f64>>,
}

/// A step: global part and per-cycle nuisance parts.
struct Step {
    du: DVector<f64>,
    dw: Vec<DVector<f64>>,
}

impl Normal {
    /// The Levenberg–Marquardt step for damping λ (Marquardt's scaling:
    /// the diagonal is multiplied by 1 + λ), nuisances eliminated.
    fn step(&self, lambda: f64) -> Step {
        let damp = |m: &DMatrix<f64>| {
            let mut m = m.clone();
            for i in 0..m.nrows() {
                m[(i, i)] *= 1.0 + lambda;
            }
            m
        };
        let mut s = damp(&self.a);
        let mut rhs = -self.g.clone();
        let mut dinv = Vec::with_capacity(self.d.len());
        for ((b, d), h) in self.b.iter().zip(&self.d).zip(&self.h) {
            let di = pinv_symmetric(&damp(d), 1e-14);
            s -= b * &di * b.transpose();
            rhs += b * (&di * h);
            dinv.push(di);
        }
        let du = pinv_symmetric(&s, 1e-14) * rhs;
        let dw = self
            .b
            .iter()
            .zip(&self.h)
            .zip(&dinv)
            .map(|((b, h), di)| -(di * (h + b.transpose() * &du)))
            .collect();
        Step { du, dw }
    }

    /// The decrease of the Gauss–Newton model −(gᵀδ + ½δᵀHδ) along `step`.
    fn gain(&self, step: &Step) -> f64 {
        let du = &step.du;
        let mut lin = self.g.dot(du);
        let mut quad = du.dot(&(&self.a * du));
        for (((b, d), h), dw) in self.b.iter().zip(&self.d).zip(&self.h).zip(&step.dw) {
            lin += h.dot(dw);
            quad += 2.0 * du.dot(&(b * dw)) + dw.dot(&(d * dw));
        }
        -(lin + 0.5 * quad)
    }

    /// The Schur complement A − Σ B D⁺ Bᵀ: the information on the global
    /// parameters with the nuisances profiled out.
    fn schur(&self) -> DMatrix<f64> {
        let mut s = self.a.clone();
        for (b, d) in self.b.iter().zip(&self.d) {
            s -= b * pinv_symmetric(d, 1e-14) * b.transpose();
        }
        s
    }
}

// ---------------------------------------------------------------------------
// The fit
// ---------------------------------------------------------------------------

/// The solver's state and counters.
struct Solver<'p, 'a> {
    pb: &'p Problem<'a>,
    /// Indices of the cycles taking part.
    active: Vec<usize>,
    u: Vec<f64>,
    /// Nuisances per cycle (all cycles, q used).
    w: Vec<[f64; 3]>,
    evaluations: u64,
    /// η of the step rule (see [`Solver::jacobians`]).
    step: f64,
    /// Per global parameter, the largest |∂r/∂u| of the last Jacobian
    /// (1 before the first).
    sensitivity: Vec<f64>,
    /// The same per cycle and nuisance.
    nuisance_sensitivity: Vec<[f64; 3]>,
}

impl Solver<'_, '_> {
    fn models(&self, laws: &[Asymmetric]) -> Vec<Result<Model, ModelError>> {
        laws.iter().map(|l| self.pb.model(l)).collect()
    }

    /// Simulates the active cycles at (u, w).
    fn evaluate(&mut self, u: &[f64], w: &[[f64; 3]]) -> Vec<SimResult> {
        let model = match self.pb.model(&self.pb.law(u)) {
            Ok(m) => m,
            Err(e) => return vec![Err(CycleFailure::Model(e))],
        };
        let tasks: Vec<_> = self.active.iter().map(|&c| (c, 0, w[c])).collect();
        self.evaluations += tasks.len() as u64;
        self.pb.run(&[model], &tasks)
    }

    /// The normal equations at (u, w), with the base simulations `base`
    /// (one per active cycle).
    fn normal(&mut self, base: &[SimResult]) -> (Normal, Vec<String>) {
        let (p, q) = (self.pb.p, self.pb.q);
        let (jacobians, warnings) = self.jacobians(base);
        let mut normal = Normal {
            a: DMatrix::zeros(p, p),
            g: DVector::zeros(p),
            b: Vec::new(),
            d: Vec::new(),
            h: Vec::new(),
        };
        for (jac, sim) in jacobians.iter().zip(base) {
            let r0 = &sim.as_ref().expect("active cycles simulate").residuals;
            let r = DVector::from_column_slice(r0);
            let jg = jac.columns(0, p);
            let jn = jac.columns(p, q);
            normal.a += jg.transpose() * jg;
            normal.g += jg.transpose() * &r;
            normal.b.push(jg.transpose() * jn);
            normal.d.push(jn.transpose() * jn);
            normal.h.push(jn.transpose() * &r);
        }
        (normal, warnings)
    }

    /// Per active cycle, the Jacobian of its residuals with respect to the
    /// global parameters then its nuisances, by central differences with
    /// the base simulations `base`.
    ///
    /// The step for coordinate j is h_j = η·max(1, |u_j|)/max(1, s_j),
    /// η = rtol^(1/3), s_j the largest |∂r/∂u_j| of the previous Jacobian
    /// (residuals in units of the rig's length L): each perturbation then
    /// moves the simulated outputs by at most about η·L, which balances
    /// the truncation error O(h²) against the simulation's error ~rtol/h in
    /// the outputs' own scale. The scaling matters for the static value
    /// and the restart position: a unit change moves the breakaway by a
    /// whole stick (δt = δTs/(k·|vb|)), so their columns are large and
    /// strongly curved.
    fn jacobians(&mut self, base: &[SimResult]) -> (Vec<DMatrix<f64>>, Vec<String>) {
        let pb = self.pb;
        let (p, q) = (pb.p, pb.q);
        let hs: Vec<f64> = self
            .u
            .iter()
            .zip(&self.sensitivity)
            .map(|(x, s)| self.step * x.abs().max(1.0) / s.max(1.0))
            .collect();
        // Models: base, then u ± h_j (clamped into the bounds).
        let mut laws = vec![pb.law(&self.u)];
        let mut spans = Vec::with_capacity(p);
        for j in 0..p {
            let coord = pb
                .free
                .iter()
                .find(|f| j >= f.offset && j < f.offset + f.coords.len())
                .map(|f| f.coords[j - f.offset])
                .expect("every global parameter belongs to a free branch");
            let plus = (self.u[j] + hs[j]).min(coord.hi);
            let minus = (self.u[j] - hs[j]).max(coord.lo);
            for v in [plus, minus] {
                let mut u = self.u.clone();
                u[j] = v;
                laws.push(pb.law(&u));
            }
            spans.push((plus - self.u[j], minus - self.u[j]));
        }
        let models = self.models(&laws);
        let base_model = models[0].clone().expect("the base point simulated");
        let usable: Vec<Model> = models
            .iter()
            .map(|m| m.clone().unwrap_or_else(|_| base_model.clone()))
            .collect();
        let hq = |c: usize, i: usize| self.step / self.nuisance_sensitivity[c][i].max(1.0);
        let mut tasks = Vec::new();
        for &c in &self.active {
            for j in 0..p {
                for side in 0..2 {
                    tasks.push((c, 1 + 2 * j + side, self.w[c]));
                }
            }
            for i in 0..q {
                for sign in [1.0, -1.0] {
                    let mut w = self.w[c];
                    w[i] += sign * hq(c, i);
                    tasks.push((c, 0, w));
                }
            }
        }
        self.evaluations += tasks.len() as u64;
        let mut results = pb.run(&usable, &tasks);
        // A perturbed law that is not a valid model has no simulation.
        for (t, r) in tasks.iter().zip(results.iter_mut()) {
            if let Err(e) = &models[t.1] {
                *r = Err(CycleFailure::Model(e.clone()));
            }
        }
        let per_cycle = 2 * (p + q);
        let mut warnings = Vec::new();
        let mut jacobians = Vec::with_capacity(self.active.len());
        for (ci, &c) in self.active.iter().enumerate() {
            let r0 = &base[ci].as_ref().expect("active cycles simulate").residuals;
            let rows = r0.len();
            let mut jac = DMatrix::<f64>::zeros(rows, p + q);
            let chunk = &results[ci * per_cycle..(ci + 1) * per_cycle];
            let column = |jac: &mut DMatrix<f64>,
                          col: usize,
                          plus: &SimResult,
                          minus: &SimResult,
                          hp: f64,
                          hm: f64|
             -> bool {
                let (a, ha, b, hb) = match (plus, minus) {
                    (Ok(a), Ok(b)) => (&a.residuals, hp, &b.residuals, hm),
                    (Ok(a), Err(_)) => (&a.residuals, hp, r0, 0.0),
                    (Err(_), Ok(b)) => (r0, 0.0, &b.residuals, hm),
                    (Err(_), Err(_)) => return false,
                };
                let span = ha - hb;
                if span == 0.0 {
                    return false;
                }
                for k in 0..rows {
                    jac[(k, col)] = (a[k] - b[k]) / span;
                }
                true
            };
            for j in 0..p {
                let (hp, hm) = spans[j];
                if !column(&mut jac, j, &chunk[2 * j], &chunk[2 * j + 1], hp, hm) {
                    warnings.push(format!(
                        "cycle {c} (sample {}): no derivative for parameter {j}: both perturbed simulations failed",
                        pb.cycles[c].start
                    ));
                }
            }
            for i in 0..q {
                let at = 2 * p + 2 * i;
                let h = hq(c, i);
                column(&mut jac, p + i, &chunk[at], &chunk[at + 1], h, -h);
            }
            jacobians.push(jac);
        }
        let mut sensitivity = vec![0.0f64; p];
        for (jac, &c) in jacobians.iter().zip(&self.active) {
            for (j, s) in sensitivity.iter_mut().enumerate() {
                *s = s.max(jac.column(j).amax());
            }
            for i in 0..q {
                self.nuisance_sensitivity[c][i] = jac.column(p + i).amax();
            }
        }
        self.sensitivity = sensitivity;
        (jacobians, warnings)
    }

    fn apply(&self, step: &Step) -> (Vec<f64>, Vec<[f64; 3]>) {
        let pb = self.pb;
        let mut u = self.u.clone();
        for f in &pb.free {
            for (j, c) in f.coords.iter().enumerate() {
                let i = f.offset + j;
                u[i] = (u[i] + step.du[i]).clamp(c.lo, c.hi);
            }
        }
        let mut w = self.w.clone();
        for (ci, &c) in self.active.iter().enumerate() {
            for (wi, d) in w[c].iter_mut().zip(step.dw[ci].iter()) {
                *wi += d;
            }
        }
        (u, w)
    }
}

/// What [`prepare`] hands the solver: the cycles taking part, the start
/// in internal coordinates, counters and warnings so far.
struct Prepared {
    active: Vec<usize>,
    u: Vec<f64>,
    w: Vec<[f64; 3]>,
    evaluations: u64,
    step: f64,
    nuisance_sensitivity: Vec<[f64; 3]>,
    warnings: Vec<String>,
    dof: f64,
}

/// Validates the inputs, estimates the restart positions, scans the
/// starting branches, drops the cycles that fail at the start and sets up
/// the internal coordinates.
fn prepare<'a>(
    rig: &PhysicalRig,
    data: &Measurement<'a>,
    cycles: &[Cycle],
    roles: [BranchRole; 2],
    options: &OutputErrorOptions,
) -> Result<(Problem<'a>, Prepared), OutputErrorError> {
    let pb = setup(rig, data, cycles, roles, options)?;
    let mut warnings = Vec::new();
    let n_cycles = pb.cycles.len();

    // Restart positions from the first quarter of each cycle (stick:
    // x = x0 + vb·t), averaging the noise of one sample away.
    let mut w = vec![[0.0; 3]; n_cycles];
    if pb.q > 0 {
        for (c, cy) in pb.cycles.iter().enumerate() {
            let quarter = ((cy.end - cy.start) / 4).max(1);
            let (mut sum, mut count) = (0.0, 0usize);
            for k in cy.start..cy.start + quarter {
                if pb.is_counted(k) {
                    let line = cy.state[0] + pb.vb * (k - cy.start) as f64 * pb.dt_tau;
                    sum += pb.x[k] / pb.length - line;
                    count += 1;
                }
            }
            if count > 0 {
                w[c][0] = sum / count as f64;
            }
        }
    }

    // The starting branches, and the static-value scan.
    let mut start: Vec<(Direction, Branch)> = Vec::new();
    for (i, role) in pb.roles.iter().enumerate() {
        if let BranchRole::Free(b) = role {
            start.push((
                if i == 0 {
                    Direction::Positive
                } else {
                    Direction::Negative
                },
                *b,
            ));
        }
    }
    let mut solver = Solver {
        pb: &pb,
        active: (0..n_cycles).collect(),
        u: Vec::new(),
        w,
        evaluations: 0,
        step: options.fd_step.unwrap_or(options.rtol.cbrt()),
        sensitivity: Vec::new(),
        nuisance_sensitivity: vec![[1.0; 3]; n_cycles],
    };
    for k in 0..start.len() {
        let (branch, edges) = scan_start(&mut solver, &start, k, options);
        start[k].1 = branch;
        for what in edges {
            warnings.push(format!(
                "the {} branch's {what} scan ended at the edge of its range: the start may be far off",
                direction(start[k].0)
            ));
        }
    }

    // The start's simulation: drop failing cycles; observed slip speeds.
    let start_law = law_with(&pb, &start);
    let model = pb.model(&start_law)?;
    let tasks: Vec<_> = (0..n_cycles).map(|c| (c, 0, solver.w[c])).collect();
    solver.evaluations += tasks.len() as u64;
    let first = pb.run(std::slice::from_ref(&model), &tasks);
    let mut failures: BTreeMap<usize, String> = BTreeMap::new();
    for (c, r) in first.iter().enumerate() {
        if let Err(e) = r {
            failures.insert(c, e.to_string());
        }
    }
    if failures.len() == n_cycles {
        let (&c, message) = failures.iter().next().expect("at least one cycle");
        return Err(OutputErrorError::AllCyclesFailed {
            cycle: c,
            sample: pb.cycles[c].start,
            message: message.clone(),
        });
    }
    for (&c, message) in &failures {
        warnings.push(format!(
            "cycle {c} (samples {}..{}) left out: its simulation failed at the start: {message}",
            pb.cycles[c].start, pb.cycles[c].end
        ));
    }
    solver.active = (0..n_cycles)
        .filter(|c| !failures.contains_key(c))
        .collect();
    let mut vmax = [0.0f64; 2];
    for r in first.iter().flatten() {
        for (d, s) in r.speeds.iter().enumerate() {
            if let Some([_, hi]) = s {
                vmax[d] = vmax[d].max(*hi);
            }
        }
    }

    // Coordinates from the observed speeds; the starting point.
    let mut free = Vec::new();
    let mut offset = 0;
    let mut u = Vec::new();
    for (slip, b) in &start {
        let d = if *slip == Direction::Positive { 0 } else { 1 };
        if vmax[d] <= 0.0 {
            return Err(OutputErrorError::NeverSlips {
                direction: direction(*slip),
            });
        }
        let (fitted, fixed) = b.slices();
        let cs = coords(b.form(), fitted[0], vmax[d]);
        u.extend(cs.iter().zip(&fitted).map(|(c, &t)| c.internal(t)));
        let len = cs.len();
        free.push(Free {
            slip: *slip,
            form: b.form(),
            fixed,
            coords: cs,
            offset,
        });
        offset += len;
    }
    let Solver {
        active,
        w,
        evaluations,
        step,
        nuisance_sensitivity,
        ..
    } = solver;
    let pb = Problem { free, ..pb };
    let residuals: usize = active
        .iter()
        .map(|&c| first[c].as_ref().map_or(0, |r| r.residuals.len()))
        .sum();
    let parameters = pb.p + pb.q * active.len();
    if residuals <= parameters {
        return Err(OutputErrorError::TooFewSamples {
            residuals,
            parameters,
        });
    }
    let dof = (residuals - parameters) as f64;
    Ok((
        pb,
        Prepared {
            active,
            u,
            w,
            evaluations,
            step,
            nuisance_sensitivity,
            warnings,
            dof,
        },
    ))
}

/// Fits the free branches of a friction law to the measured motion by
/// simulation (see the module docs).
///
/// `rig` carries the belt speed; `positive` and `negative` say which
/// branches are fitted (starting from the branches they hold, e.g. the
/// back-solve's), held, or mirrored.
///
/// # Errors
///
/// [`OutputErrorError`] for bad data, cycles, branches or options (naming
/// the cycle or sample at fault), for a law the rig cannot carry, when no
/// cycle simulates at the start, or when a free branch's direction never
/// slips. Undetermined parameters, dropped cycles and the iteration limit
/// are warnings.
pub fn fit_output_error(
    rig: &PhysicalRig,
    data: &Measurement<'_>,
    cycles: &[Cycle],
    positive: BranchRole,
    negative: BranchRole,
    options: &OutputErrorOptions,
) -> Result<OutputErrorFit, OutputErrorError> {
    let (pb, prep) = prepare(rig, data, cycles, [positive, negative], options)?;
    let Prepared {
        active,
        u,
        w,
        evaluations,
        step,
        nuisance_sensitivity,
        mut warnings,
        dof,
    } = prep;
    let mut solver = Solver {
        pb: &pb,
        sensitivity: vec![1.0; u.len()],
        active,
        u,
        w,
        evaluations,
        step,
        nuisance_sensitivity,
    };

    // Levenberg–Marquardt.
    let mut base = solver.evaluate(&solver.u.clone(), &solver.w.clone());
    let mut cost = cost_of(&base);
    if !cost.is_finite() {
        // The internal coordinates clamped a start outside their bounds
        // into one that does not simulate.
        let (c, e) = solver
            .active
            .iter()
            .zip(&base)
            .find_map(|(&c, r)| r.as_ref().err().map(|e| (c, e.to_string())))
            .unwrap_or((solver.active[0], "a non-finite cost".to_string()));
        return Err(OutputErrorError::StartFails {
            cycle: c,
            sample: pb.cycles[c].start,
            message: e,
        });
    }
    let mut lambda = 1e-3;
    let mut nu = 2.0;
    let mut iterations = 0;
    let mut stop: Option<&'static str> = None;
    let mut fd_warnings = Vec::new();
    // The normal equations at the current point, when still valid.
    let mut current: Option<Normal> = None;
    while cost.is_finite() {
        if iterations >= options.max_iters {
            stop = Some("max_iters");
            break;
        }
        let (normal, warn) = solver.normal(&base);
        fd_warnings = warn;
        iterations += 1;
        let gn = normal.step(0.0);
        if normal.gain(&gn) <= options.tolerance * cost / dof {
            current = Some(normal);
            break;
        }
        let mut rejected = 0;
        loop {
            let step = normal.step(lambda);
            let predicted = normal.gain(&step);
            let (u, w) = solver.apply(&step);
            let trial = solver.evaluate(&u, &w);
            let new_cost = cost_of(&trial);
            let rho = if predicted > 0.0 {
                (cost - new_cost) / predicted
            } else {
                -1.0
            };
            if new_cost < cost && rho > 0.0 {
                let gained = cost - new_cost;
                solver.u = u;
                solver.w = w;
                base = trial;
                cost = new_cost;
                lambda *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
                nu = 2.0;
                if gained <= 1e-15 * cost {
                    stop = Some("converged");
                }
                break;
            }
            lambda *= nu;
            nu *= 2.0;
            rejected += 1;
            if rejected >= MAX_REJECTED {
                stop = Some("stalled");
                break;
            }
        }
        if stop == Some("stalled") {
            current = Some(normal);
        }
        if stop.is_some() {
            break;
        }
    }
    match stop {
        Some("max_iters") => warnings.push(format!(
            "the solver stopped at max_iters = {} before converging; the parameters may not be at the optimum",
            options.max_iters
        )),
        Some("stalled") => warnings.push(
            "the solver stopped: no step lowers the cost further (the optimum is found to the simulation's accuracy, or the cost is not smooth here)".to_string(),
        ),
        _ => {}
    }
    warnings.extend(fd_warnings);

    // The Jacobian at the optimum for the uncertainties.
    let normal = match current {
        Some(n) => n,
        None => solver.normal(&base).0,
    };
    summarise(
        &mut solver,
        &base,
        &normal,
        cost,
        dof,
        iterations,
        warnings,
        cycles,
    )
}

/// The law with the starting branches `start` in place of the free roles.
fn law_with(pb: &Problem<'_>, start: &[(Direction, Branch)]) -> Asymmetric {
    let get = |i: usize| match pb.roles[i] {
        BranchRole::Fixed(b) => Some(b),
        BranchRole::Free(_) => {
            let slip = if i == 0 {
                Direction::Positive
            } else {
                Direction::Negative
            };
            start.iter().find(|(s, _)| *s == slip).map(|(_, b)| *b)
        }
        BranchRole::Mirror => None,
    };
    let (p, n) = (get(0), get(1));
    let positive = p.unwrap_or_else(|| n.expect("one branch is given").mirrored());
    let negative = n.unwrap_or_else(|| positive.mirrored());
    Asymmetric { positive, negative }
}

/// What a scan varies in a starting branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scan {
    /// The static value (`ts`, `tc`): z is the log of its factor.
    Static,
    /// The kinetic curve: z is the ratio `tmin/ts` or `td/ts` for the
    /// linear and Stribeck forms (so that a start on the wrong side of the
    /// static value, velocity strengthening, can cross it), the log of the
    /// factor on `gamma`, on `a1` and `a2`, or on `cv` for the others.
    Shape,
}

/// Whether the shape coordinate is the ratio of kinetic level to static
/// value (else the log of a factor).
fn ratio_shape(form: Form) -> bool {
    matches!(form, Form::Linear | Form::Stribeck)
}

/// The scan's grid of z: `s` is the option's factor.
fn scan_grid(scan: Scan, form: Form, s: f64) -> Vec<f64> {
    let (lo, hi, points) = match scan {
        Scan::Static => (-s.ln(), s.ln(), SCAN_POINTS),
        Scan::Shape if ratio_shape(form) => (RATIO_RANGE[0], RATIO_RANGE[1], SHAPE_POINTS),
        Scan::Shape => (-s.ln(), s.ln(), SHAPE_POINTS),
    };
    (0..points)
        .map(|i| lo + (hi - lo) * i as f64 / (points - 1) as f64)
        .collect()
}

/// `b` moved to the scan's coordinate z (see [`Scan`]).
fn rescaled(b: &Branch, scan: Scan, z: f64) -> Branch {
    let (mut p, fixed) = b.slices();
    match (scan, b.form()) {
        (Scan::Static, _) => p[0] *= z.exp(),
        (Scan::Shape, Form::Linear | Form::Stribeck) => p[1] = z * p[0],
        (Scan::Shape, Form::NegativeSlope | Form::CoulombViscous) => p[1] *= z.exp(),
        (Scan::Shape, Form::DoubleExponential) => {
            p[1] *= z.exp();
            p[3] *= z.exp();
        }
    }
    Branch::from_slices(b.form(), &p, &fixed).expect("same form and lengths")
}

/// The scan's cost of each candidate for free branch `k` of `start`, on
/// the cycles `pick`, all simulations in parallel. A failing cycle counts
/// as the worst of the others rather than making the point unusable; a
/// candidate that is not a valid model costs +∞.
fn scan_costs(
    solver: &mut Solver<'_, '_>,
    start: &[(Direction, Branch)],
    k: usize,
    candidates: &[Branch],
    pick: &[usize],
) -> Vec<f64> {
    let pb = solver.pb;
    let models: Vec<Option<Model>> = candidates
        .iter()
        .map(|b| {
            let mut trial = start.to_vec();
            trial[k].1 = *b;
            pb.model(&law_with(pb, &trial)).ok()
        })
        .collect();
    let fallback = models.iter().flatten().next().cloned();
    let Some(fallback) = fallback else {
        return vec![f64::INFINITY; candidates.len()];
    };
    let usable: Vec<Model> = models
        .iter()
        .map(|m| m.clone().unwrap_or_else(|| fallback.clone()))
        .collect();
    let tasks: Vec<_> = (0..candidates.len())
        .flat_map(|m| pick.iter().map(move |&c| (c, m)))
        .map(|(c, m)| (c, m, solver.w[c]))
        .collect();
    solver.evaluations += tasks.len() as u64;
    let results = pb.run(&usable, &tasks);
    results
        .chunks(pick.len())
        .zip(&models)
        .map(|(chunk, model)| {
            if model.is_none() {
                return f64::INFINITY;
            }
            let costs: Vec<f64> = chunk
                .iter()
                .map(|r| match r {
                    Ok(sim) => 0.5 * sim.residuals.iter().map(|v| v * v).sum::<f64>(),
                    Err(_) => f64::NAN,
                })
                .collect();
            if costs.iter().all(|c| !c.is_finite()) {
                return f64::INFINITY;
            }
            let worst = costs
                .iter()
                .copied()
                .filter(|c| c.is_finite())
                .fold(0.0, f64::max);
            costs
                .iter()
                .map(|&c| if c.is_finite() { c } else { worst })
                .sum()
        })
        .collect()
}

/// The scans of free branch `k` of `start` (see the module docs): the
/// grid of static value × kinetic curve, then golden-section refinement
/// of each in turn on the best bracket. Returns the branch and the names
/// of the scans whose best grid point lies at an end of its range.
fn scan_start(
    solver: &mut Solver<'_, '_>,
    start: &[(Direction, Branch)],
    k: usize,
    options: &OutputErrorOptions,
) -> (Branch, Vec<&'static str>) {
    let pb = solver.pb;
    let n = pb.cycles.len();
    let pick: Vec<usize> = if n <= SCAN_CYCLES {
        (0..n).collect()
    } else {
        (0..SCAN_CYCLES).map(|i| i * n / SCAN_CYCLES).collect()
    };
    let base = start[k].1;
    let form = base.form();
    let zs = options
        .static_scan
        .map_or_else(|| vec![0.0], |s| scan_grid(Scan::Static, form, s));
    let zr: Vec<Option<f64>> = match options.shape_scan {
        Some(s) => scan_grid(Scan::Shape, form, s)
            .into_iter()
            .map(Some)
            .collect(),
        None => vec![None],
    };
    if zs.len() == 1 && zr.len() == 1 {
        return (base, Vec::new());
    }
    let at = |a: f64, r: Option<f64>| {
        let b = rescaled(&base, Scan::Static, a);
        match r {
            Some(r) => rescaled(&b, Scan::Shape, r),
            None => b,
        }
    };
    let mut candidates = Vec::with_capacity(zs.len() * zr.len());
    for &a in &zs {
        for &r in &zr {
            candidates.push(at(a, r));
        }
    }
    let costs = scan_costs(solver, start, k, &candidates, &pick);
    let best =
        costs.iter().enumerate().fold(
            (0, f64::INFINITY),
            |(bi, bc), (i, &c)| {
                if c < bc {
                    (i, c)
                } else {
                    (bi, bc)
                }
            },
        );
    if !best.1.is_finite() {
        return (base, Vec::new());
    }
    let (ia, ir) = (best.0 / zr.len(), best.0 % zr.len());
    let mut edges = Vec::new();
    if zs.len() > 1 && (ia == 0 || ia == zs.len() - 1) {
        edges.push("static value");
    }
    if zr.len() > 1 && (ir == 0 || ir == zr.len() - 1) {
        edges.push("kinetic curve");
    }
    // Golden section of one coordinate around the best grid point.
    let mut a = zs[ia];
    let mut r = zr[ir];
    let mut cost = best.1;
    let step = |z: &[f64]| if z.len() > 1 { z[1] - z[0] } else { 0.0 };
    let (da, dr) = (step(&zs), {
        let v: Vec<f64> = zr.iter().flatten().copied().collect();
        step(&v)
    });
    let refine = |solver: &mut Solver<'_, '_>,
                  which: Scan,
                  a: &mut f64,
                  r: &mut Option<f64>,
                  cost: &mut f64| {
        let (centre, width) = match which {
            Scan::Static => (*a, da),
            Scan::Shape => (r.unwrap_or(0.0), dr),
        };
        if width == 0.0 {
            return;
        }
        let point = |z: f64| match which {
            Scan::Static => at(z, *r),
            Scan::Shape => at(*a, Some(z)),
        };
        let phi = 0.5 * (5f64.sqrt() - 1.0);
        let (mut lo, mut hi) = (centre - width, centre + width);
        let mut x1 = hi - phi * (hi - lo);
        let mut x2 = lo + phi * (hi - lo);
        let mut f = scan_costs(solver, start, k, &[point(x1), point(x2)], &pick);
        let (mut f1, mut f2) = (f[0], f[1]);
        for _ in 0..SCAN_REFINE {
            if f1 <= f2 {
                hi = x2;
                x2 = x1;
                f2 = f1;
                x1 = hi - phi * (hi - lo);
                f = scan_costs(solver, start, k, &[point(x1)], &pick);
                f1 = f[0];
            } else {
                lo = x1;
                x1 = x2;
                f1 = f2;
                x2 = lo + phi * (hi - lo);
                f = scan_costs(solver, start, k, &[point(x2)], &pick);
                f2 = f[0];
            }
        }
        let (z, fz) = if f1 <= f2 { (x1, f1) } else { (x2, f2) };
        if fz < *cost {
            *cost = fz;
            match which {
                Scan::Static => *a = z,
                Scan::Shape => *r = Some(z),
            }
        }
    };
    refine(solver, Scan::Static, &mut a, &mut r, &mut cost);
    if r.is_some() {
        refine(solver, Scan::Shape, &mut a, &mut r, &mut cost);
        refine(solver, Scan::Static, &mut a, &mut r, &mut cost);
    }
    (at(a, r), edges)
}

/// Validates the inputs and builds the problem (without the free
/// branches' coordinates, which need the observed speeds).
fn setup<'a>(
    rig: &PhysicalRig,
    data: &Measurement<'a>,
    cycles: &[Cycle],
    roles: [BranchRole; 2],
    options: &OutputErrorOptions,
) -> Result<Problem<'a>, OutputErrorError> {
    let n = data.x_m.len();
    if !(data.dt_s.is_finite() && data.dt_s > 0.0) {
        return Err(OutputErrorError::InvalidSpacing { dt_s: data.dt_s });
    }
    let two_dof = rig.kind == RigKind::TwoDof;
    let y = if two_dof {
        Some(data.y_m.ok_or(OutputErrorError::MissingAngle)?)
    } else {
        None
    };
    if let Some(y) = y {
        if y.len() != n {
            return Err(OutputErrorError::LengthMismatch {
                what: "y",
                expected: n,
                found: y.len(),
            });
        }
    }
    if let Some(m) = data.counted {
        if m.len() != n {
            return Err(OutputErrorError::LengthMismatch {
                what: "counted",
                expected: n,
                found: m.len(),
            });
        }
    }
    let option = |name, value: f64, ok: bool, expected| {
        if ok {
            Ok(())
        } else {
            Err(OutputErrorError::InvalidOption {
                name,
                value,
                expected,
            })
        }
    };
    option(
        "rtol",
        options.rtol,
        options.rtol.is_finite() && (1e-13..=1e-4).contains(&options.rtol),
        "a tolerance from 1e-13 to 1e-4",
    )?;
    option(
        "tolerance",
        options.tolerance,
        options.tolerance.is_finite() && options.tolerance >= 0.0,
        "a finite number ≥ 0",
    )?;
    if let Some(s) = options.static_scan {
        option(
            "static_scan",
            s,
            s.is_finite() && s > 1.0 && s <= STATIC_RANGE,
            "a factor above 1 and at most 10",
        )?;
    }
    if let Some(s) = options.shape_scan {
        option(
            "shape_scan",
            s,
            s.is_finite() && s > 1.0 && s <= 100.0,
            "a factor above 1 and at most 100",
        )?;
    }
    if let Some(h) = options.fd_step {
        option(
            "fd_step",
            h,
            h.is_finite() && h > 0.0 && h < 0.1,
            "a step in (0, 0.1)",
        )?;
    }
    if let Some(r) = options.y_sigma_ratio {
        option(
            "y_sigma_ratio",
            r,
            r.is_finite() && r > 0.0,
            "a positive finite number",
        )?;
    }
    if cycles.is_empty() {
        return Err(OutputErrorError::NoCycles);
    }
    let counted = |k: usize| data.counted.is_none_or(|m| m[k]);
    for (i, c) in cycles.iter().enumerate() {
        if !(c.start < c.end && c.end <= n && c.end - c.start >= 3) {
            return Err(OutputErrorError::InvalidCycle {
                cycle: i,
                start: c.start,
                end: c.end,
                samples: n,
            });
        }
        if i > 0 && c.start < cycles[i - 1].end {
            return Err(OutputErrorError::OverlappingCycles {
                cycle: i,
                start: c.start,
                previous: i - 1,
                previous_end: cycles[i - 1].end,
            });
        }
        let used = if two_dof { 4 } else { 1 };
        for (j, name) in ["x", "v", "y", "vy"].iter().enumerate().take(used) {
            if j != 1 && !c.state[j].is_finite() {
                return Err(OutputErrorError::InvalidRestart {
                    cycle: i,
                    sample: c.start,
                    component: name,
                    value: c.state[j],
                });
            }
        }
        for k in c.start..c.end {
            if !counted(k) {
                continue;
            }
            if !data.x_m[k].is_finite() {
                return Err(OutputErrorError::NonFinite {
                    what: "x",
                    index: k,
                    value: data.x_m[k],
                });
            }
            if let Some(y) = y {
                if !y[k].is_finite() {
                    return Err(OutputErrorError::NonFinite {
                        what: "y",
                        index: k,
                        value: y[k],
                    });
                }
            }
        }
    }
    // Branches.
    let mut p = 0;
    for (i, role) in roles.iter().enumerate() {
        let name = if i == 0 { "positive" } else { "negative" };
        match role {
            BranchRole::Free(b) | BranchRole::Fixed(b) => {
                b.validate(name)
                    .map_err(|source| OutputErrorError::InvalidBranch {
                        direction: name,
                        source,
                    })?;
                if let BranchRole::Free(b) = role {
                    let ts = b.static_value();
                    let ok = if i == 0 { ts > 0.0 } else { ts < 0.0 };
                    if !ok {
                        return Err(OutputErrorError::StaticSign {
                            direction: name,
                            value: ts,
                            expected: if i == 0 { "positive" } else { "negative" },
                        });
                    }
                    p += b.form().fitted().len();
                }
            }
            BranchRole::Mirror => {}
        }
    }
    if roles.iter().all(|r| *r == BranchRole::Mirror) {
        return Err(OutputErrorError::MirrorOfMirror);
    }
    if p == 0 {
        return Err(OutputErrorError::NothingToFit);
    }
    let sc = rig.scales();
    let params = rig.params();
    let (length, speed) = (sc.length_m, sc.velocity_m_per_s);
    let cycles_nd: Vec<CycleNd> = cycles
        .iter()
        .map(|c| CycleNd {
            start: c.start,
            end: c.end,
            state: [
                c.state[0] / length,
                params.vb,
                if two_dof { c.state[2] / length } else { 0.0 },
                if two_dof { c.state[3] / speed } else { 0.0 },
            ],
        })
        .collect();
    let y_weight = match (y, options.y_sigma_ratio) {
        (None, _) => 1.0,
        (Some(_), Some(r)) => 1.0 / r,
        (Some(y), None) => {
            match (
                noise_level(data.x_m, data.counted, &cycles_nd),
                noise_level(y, data.counted, &cycles_nd),
            ) {
                (Some(sx), Some(sy)) => sx / sy,
                _ => 1.0,
            }
        }
    };
    let q = match (options.fit_restarts, two_dof) {
        (false, _) => 0,
        (true, false) => 1,
        (true, true) => 3,
    };
    Ok(Problem {
        params,
        kind: rig.kind,
        length,
        speed,
        force: sc.force_n,
        dt_tau: sc.omega_rad_per_s * data.dt_s,
        vb: params.vb,
        x: data.x_m,
        y,
        counted: data.counted,
        y_weight,
        cycles: cycles_nd,
        roles,
        free: Vec::new(),
        p,
        q,
        rtol: options.rtol,
    })
}

/// Uncertainties, per-branch results and reports at the optimum.
#[allow(clippy::too_many_arguments)]
fn summarise(
    solver: &mut Solver<'_, '_>,
    base: &[SimResult],
    normal: &Normal,
    cost: f64,
    dof: f64,
    iterations: u64,
    mut warnings: Vec<String>,
    given: &[Cycle],
) -> Result<OutputErrorFit, OutputErrorError> {
    let pb = solver.pb;
    let p = pb.p;
    let s2 = 2.0 * cost / dof;

    // Equilibrated profiled information matrix and its eigen-decomposition.
    let s = normal.schur();
    let d: Vec<f64> = (0..p)
        .map(|j| {
            let v = s[(j, j)];
            if v > 0.0 && v.is_finite() {
                v.sqrt()
            } else {
                0.0
            }
        })
        .collect();
    let dmax = d.iter().fold(0.0f64, |a, &b| a.max(b));
    let live: Vec<bool> = d.iter().map(|&x| x > 1e-10 * dmax).collect();
    let se = DMatrix::from_fn(p, p, |i, j| {
        if live[i] && live[j] {
            s[(i, j)] / (d[i] * d[j])
        } else {
            0.0
        }
    });
    let mut pinv = DMatrix::<f64>::zeros(p, p);
    let mut null: Vec<DVector<f64>> = Vec::new();
    let mut cond = f64::INFINITY;
    match SymmetricEigen::try_new(se, f64::EPSILON, 1000) {
        Some(eig) => {
            let lmax = eig.eigenvalues.iter().fold(0.0f64, |a, &l| a.max(l));
            let lmin = eig.eigenvalues.iter().fold(f64::INFINITY, |a, &l| a.min(l));
            if lmin > 0.0 {
                cond = lmax / lmin;
            }
            for (l, v) in eig.eigenvalues.iter().zip(eig.eigenvectors.column_iter()) {
                if lmax > 0.0 && *l > SINGULAR_CUTOFF * SINGULAR_CUTOFF * lmax {
                    pinv += v * v.transpose() / *l;
                } else {
                    null.push(v.into_owned());
                }
            }
        }
        None => {
            warnings.push(
                "the eigen-decomposition of JᵀJ did not converge; no standard errors".to_string(),
            );
            null.extend((0..p).map(|j| DVector::from_fn(p, |i, _| f64::from(u8::from(i == j)))));
        }
    }
    let coord_of = |j: usize| {
        pb.free
            .iter()
            .find(|f| j >= f.offset && j < f.offset + f.coords.len())
            .map(|f| f.coords[j - f.offset])
            .expect("every global parameter belongs to a free branch")
    };
    let to_theta: Vec<f64> = (0..p)
        .map(|j| {
            let dt = coord_of(j).dtheta(solver.u[j]);
            if live[j] {
                dt / d[j]
            } else {
                0.0
            }
        })
        .collect();
    let undetermined: Vec<bool> = (0..p)
        .map(|j| !live[j] || null.iter().any(|v| v[j].abs() > NULL_COMPONENT))
        .collect();

    // Per-cycle and per-direction statistics.
    let mut cycle_reports: Vec<CycleReport> = given
        .iter()
        .map(|c| CycleReport {
            start: c.start,
            end: c.end,
            used: false,
            failure: Some("its simulation failed at the start".to_string()),
            slips_positive: false,
            slips_negative: false,
            rmse_m: f64::NAN,
        })
        .collect();
    let n_all = pb.x.len();
    let two_dof = pb.y.is_some();
    let mut simulated_x = vec![f64::NAN; n_all];
    let mut simulated_y = two_dof.then(|| vec![f64::NAN; n_all]);
    let (mut sum_x, mut sum_y, mut samples) = (0.0, 0.0, 0usize);
    // Per direction: squared x residual sum, samples, residual rows,
    // cycles, speed range.
    let mut by_dir = [(0.0, 0usize, 0usize, 0usize, [f64::INFINITY, 0.0f64]); 2];
    let mut never = Vec::new();
    let stride = if two_dof { 2 } else { 1 };
    for (ci, &c) in solver.active.iter().enumerate() {
        let sim = base[ci].as_ref().expect("active cycles simulate");
        let cy = pb.cycles[c];
        simulated_x[cy.start..cy.end].copy_from_slice(&sim.x_m);
        if let Some(sy) = simulated_y.as_mut() {
            sy[cy.start..cy.end].copy_from_slice(&sim.y_m);
        }
        let (mut cx, mut cy_sum) = (0.0, 0.0);
        for r in sim.residuals.chunks(stride) {
            cx += (r[0] * pb.length).powi(2);
            if two_dof {
                cy_sum += (r[1] * pb.length / pb.y_weight).powi(2);
            }
        }
        let m = sim.residuals.len() / stride;
        sum_x += cx;
        sum_y += cy_sum;
        samples += m;
        let report = &mut cycle_reports[c];
        report.used = true;
        report.failure = None;
        report.slips_positive = sim.speeds[0].is_some();
        report.slips_negative = sim.speeds[1].is_some();
        report.rmse_m = if m > 0 {
            (cx / m as f64).sqrt()
        } else {
            f64::NAN
        };
        if sim.speeds.iter().all(|s| s.is_none()) {
            never.push(format!("{c} (sample {})", cy.start));
        }
        for (dir, sp) in sim.speeds.iter().enumerate() {
            if let Some([lo, hi]) = sp {
                let e = &mut by_dir[dir];
                e.0 += cx;
                e.1 += m;
                e.2 += sim.residuals.len();
                e.3 += 1;
                e.4[0] = e.4[0].min(*lo);
                e.4[1] = e.4[1].max(*hi);
            }
        }
    }
    if !never.is_empty() {
        warnings.push(format!(
            "{} cycle(s) never slip in the simulation at the optimum: {}",
            never.len(),
            never.join(", ")
        ));
    }
    let mut restart_states: Vec<[f64; 4]> = given.iter().map(|c| c.state).collect();
    for &c in &solver.active {
        let s = pb.restart(c, &solver.w[c]);
        restart_states[c] = [
            s[0] * pb.length,
            s[1] * pb.speed,
            if two_dof { s[2] * pb.length } else { 0.0 },
            if two_dof { s[3] * pb.speed } else { 0.0 },
        ];
    }

    let law = pb.law(&solver.u);
    let mut fits: [Option<BranchFit>; 2] = [None, None];
    for f in &pb.free {
        let dir = if f.slip == Direction::Positive { 0 } else { 1 };
        let names = f.form.fitted();
        let k = names.len();
        let idx: Vec<usize> = (f.offset..f.offset + k).collect();
        // Report the faster decay as term 1 (0 < t1 < t2).
        let mut order: Vec<usize> = (0..k).collect();
        let theta: Vec<f64> = idx
            .iter()
            .map(|&j| coord_of(j).theta(solver.u[j]))
            .collect();
        if f.form == Form::DoubleExponential && theta[2] > theta[4] {
            order.swap(1, 3);
            order.swap(2, 4);
        }
        let g = |a: usize| idx[order[a]];
        let mut bw = Vec::new();
        let mut params = BTreeMap::new();
        let mut stderr = BTreeMap::new();
        for a in 0..k {
            let j = g(a);
            let th = theta[order[a]];
            params.insert(names[a].to_string(), th);
            let e = if undetermined[j] {
                f64::INFINITY
            } else {
                to_theta[j].abs() * (s2 * pinv[(j, j)]).max(0.0).sqrt()
            };
            stderr.insert(names[a].to_string(), e);
        }
        for (name, v) in f.form.fixed().iter().zip(&f.fixed) {
            params.insert(name.to_string(), *v);
        }
        let covariance: Vec<Vec<f64>> = (0..k)
            .map(|a| {
                (0..k)
                    .map(|b| s2 * to_theta[g(a)] * pinv[(g(a), g(b))] * to_theta[g(b)])
                    .collect()
            })
            .collect();
        let null_space: Vec<Vec<f64>> = null
            .iter()
            .filter(|v| (0..k).any(|a| v[g(a)].abs() > NULL_COMPONENT))
            .map(|v| (0..k).map(|a| to_theta[g(a)] * v[g(a)]).collect())
            .collect();
        let equilibration: Vec<f64> = (0..k).map(|a| to_theta[g(a)]).collect();
        let form = f.form;
        let which: Vec<String> = (0..k)
            .filter(|&a| undetermined[g(a)])
            .map(|a| format!("`{}`", names[a]))
            .collect();
        if !which.is_empty() {
            bw.push(format!(
                "{form}: JᵀJ is singular or ill-conditioned (condition number {cond:.3e} > 1e12): {} not determined by the motion; stderr reported as infinite",
                if which.len() == 1 {
                    format!("{} is", which[0])
                } else {
                    format!("{} are", which.join(", "))
                }
            ));
        }
        for a in 0..k {
            let j = g(a);
            if let Some(side) = coord_of(j).at_bound(solver.u[j]) {
                bw.push(format!(
                    "{form}: parameter `{}` = {:.6e} is at its {side} bound: the motion does not determine it",
                    names[a], params[names[a]]
                ));
            }
            let e = stderr[names[a]];
            let v = params[names[a]];
            if e.is_finite() && e > MAX_RELATIVE_STDERR * v.abs() {
                bw.push(format!(
                    "{form}: parameter `{}` = {v:.6e} ± {e:.3e} ({:.0} %) is not identifiable from the motion",
                    names[a],
                    100.0 * e / v.abs()
                ));
            }
        }
        let mut correlation = Vec::new();
        for a in 0..k {
            for b in a + 1..k {
                let (i, j) = (g(a), g(b));
                if undetermined[i] || undetermined[j] {
                    continue;
                }
                let den = (pinv[(i, i)] * pinv[(j, j)]).sqrt();
                if !(den > 0.0 && den.is_finite()) {
                    continue;
                }
                // dθ/du has the sign of the scale: correct the sign of r.
                let sign = (to_theta[i] * to_theta[j]).signum();
                let r = (sign * pinv[(i, j)] / den).clamp(-1.0, 1.0);
                if r.abs() > MAX_CORRELATION {
                    bw.push(format!(
                        "{form}: parameters `{}` and `{}` are correlated (r = {r:.5}): the motion determines only a combination of them",
                        names[a], names[b]
                    ));
                }
                correlation.push((names[a].to_string(), names[b].to_string(), r));
            }
        }
        let (sx, m, rows, cyc, range) = by_dir[dir];
        let p_b = k as f64 + (pb.q * cyc) as f64;
        fits[dir] = Some(BranchFit {
            form,
            params,
            stderr,
            covariance,
            null_space,
            equilibration,
            correlation,
            rmse: if m > 0 {
                (sx / m as f64).sqrt()
            } else {
                f64::NAN
            },
            n: m,
            dof: (rows as f64 - p_b).max(0.0) as usize,
            iterations,
            speed_range: if range[0].is_finite() {
                range
            } else {
                [0.0, 0.0]
            },
            warnings: bw,
        });
    }
    let [positive, negative] = fits;
    Ok(OutputErrorFit {
        positive,
        negative,
        law,
        displacement_rmse_m: (sum_x / samples.max(1) as f64).sqrt(),
        angle_rmse_m: two_dof.then(|| (sum_y / samples.max(1) as f64).sqrt()),
        x_noise_m: noise_level(pb.x, pb.counted, &pb.cycles),
        y_noise_m: pb.y.and_then(|y| noise_level(y, pb.counted, &pb.cycles)),
        cycles: solver.active.len(),
        samples,
        evaluations: solver.evaluations,
        iterations,
        restart_states,
        simulated_x_m: simulated_x,
        simulated_y_m: simulated_y,
        cycle_reports,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::condition::{EllipticSpec, PadLen};
    use crate::identify::fit::{fit_branch, BranchData, FitOptions};

    /// SplitMix64 (Steele, Lea & Flood 2014) and Box–Muller: seeded
    /// Gaussian noise without a dependency (as in `fit.rs`'s tests).
    struct Rng(u64);

    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        }
        fn uniform(&mut self) -> f64 {
            ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn gauss(&mut self) -> f64 {
            let (u1, u2) = (self.uniform(), self.uniform());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        }
        fn sign(&mut self) -> f64 {
            if self.next_u64() & 1 == 0 {
                1.0
            } else {
                -1.0
            }
        }
    }

    const G: f64 = 9.81;
    /// Paper-on-paper spring–slider: 10 g, 3500 N/m, 2 kHz, the surface
    /// at −100 µm/s in the puller's frame.
    const MASS: f64 = 0.010;
    const SPRING: f64 = 3500.0;
    const BELT: f64 = -100e-6;
    const DT: f64 = 5e-4;

    fn slider() -> PhysicalRig {
        PhysicalRig {
            kind: RigKind::BlockOnly,
            block_mass_kg: MASS,
            angle_inertia_kg_m2: 0.0,
            lever_arm_m: 0.0,
            k1_n_per_m: SPRING,
            k2_n_per_m: 0.0,
            k3_n_per_m: 0.0,
            c1_n_s_per_m: 0.0,
            c2_n_s_per_m: 0.0,
            normal_force_n: MASS * G,
            mu0: 0.4,
            belt_speed_m_per_s: BELT,
        }
    }

    /// Static 0.4·m·g; the linear branch 20 % lower at 1.1 mm/s (about
    /// the peak slip speed), the Stribeck one 25 % lower at high speed.
    fn linear_truth() -> Branch {
        let ts = -0.4 * MASS * G;
        Branch::Linear {
            ts,
            tmin: ts + 7.0 * 1.1e-3,
            vmax: 1.1e-3,
        }
    }

    fn stribeck_truth() -> Branch {
        Branch::Stribeck {
            ts: -0.4 * MASS * G,
            td: -0.3 * MASS * G,
            vs: 6e-4,
        }
    }

    /// The exact motion on the grid.
    struct Truth {
        x: Vec<f64>,
        y: Vec<f64>,
        /// First sample of each stick and of each slip after it.
        onsets: Vec<usize>,
        breakaways: Vec<usize>,
        /// Largest slip speed at the samples, m/s.
        peak_speed: f64,
    }

    fn simulate_truth(rig: &PhysicalRig, law: &Asymmetric, dt: f64, n: usize) -> Truth {
        let sc = rig.scales();
        let model = Model::with_law(
            rig.params(),
            Asymmetric {
                positive: law.positive.scaled(sc.force_n, sc.velocity_m_per_s),
                negative: law.negative.scaled(sc.force_n, sc.velocity_m_per_s),
            },
            rig.kind,
            Conventions::Derived,
            Contact::Unilateral,
        )
        .unwrap();
        let dt_tau = sc.omega_rad_per_s * dt;
        let vb = rig.params().vb;
        let settings = Settings {
            rtol: 1e-12,
            atol: 1e-15,
            t_end: (n - 1) as f64 * dt_tau,
            max_step: dt_tau,
            ..Settings::default()
        };
        let x0 = [0.0, vb, 0.0, 0.0];
        let mut sim = Simulator::new(model.clone(), &x0[..model.dim()], 0.0, settings).unwrap();
        let mut rec = TrajectoryRecorder::uniform(0.0, dt_tau);
        sim.run(&mut rec).unwrap();
        rec.finish(sim.time(), sim.state(), sim.phase());
        assert_eq!(rec.len(), n);
        let stick: Vec<bool> = rec.phase.iter().map(|&p| p == Phase::Stick).collect();
        let onsets = (1..n).filter(|&k| stick[k] && !stick[k - 1]).collect();
        let breakaways = (1..n).filter(|&k| !stick[k] && stick[k - 1]).collect();
        let peak_speed = rec
            .x
            .iter()
            .zip(&stick)
            .filter(|(_, &s)| !s)
            .map(|(s, _)| (vb - s[1]).abs() * sc.velocity_m_per_s)
            .fold(0.0, f64::max);
        Truth {
            x: rec.x.iter().map(|s| s[0] * sc.length_m).collect(),
            y: rec.x.iter().map(|s| s[2] * sc.length_m).collect(),
            onsets,
            breakaways,
            peak_speed,
        }
    }

    fn block_law(negative: Branch) -> Asymmetric {
        Asymmetric {
            positive: negative.mirrored(),
            negative,
        }
    }

    /// Every fitted parameter times 1 ± `by`, the signs drawn from `rng`.
    fn perturbed(b: &Branch, by: f64, rng: &mut Rng) -> Branch {
        let (mut p, fixed) = b.slices();
        for v in &mut p {
            *v *= 1.0 + by * rng.sign();
        }
        Branch::from_slices(b.form(), &p, &fixed).unwrap()
    }

    /// |Ts error|/|Ts| and max over [0, v_peak] of |T error|/|Ts|.
    fn errors(fit: &Branch, truth: &Branch, peak: f64) -> (f64, f64) {
        let ts = truth.static_value().abs();
        let curve = (0..=200)
            .map(|i| {
                let v = peak * i as f64 / 200.0;
                (fit.eval(v).0 - truth.eval(v).0).abs()
            })
            .fold(0.0, f64::max);
        (
            (fit.static_value() - truth.static_value()).abs() / ts,
            curve / ts,
        )
    }

    fn fitted_branch(fit: &BranchFit) -> Branch {
        Branch::from_params(fit.form, &fit.params).unwrap()
    }

    /// A noisy twin: measured x, cycles restarted at the samples
    /// `restarts` (the measured x there, v = belt).
    fn cycles_at(x: &[f64], restarts: &[usize]) -> Vec<Cycle> {
        let points: Vec<(usize, [f64; 4])> = restarts
            .iter()
            .map(|&k| (k, [x[k], BELT, 0.0, 0.0]))
            .collect();
        Cycle::between(&points)
    }

    fn noisy(x: &[f64], sigma: f64, rng: &mut Rng) -> Vec<f64> {
        x.iter().map(|v| v + sigma * rng.gauss()).collect()
    }

    /// σx such that the central-difference velocity noise σx/(√2·dt) is
    /// 0.7 mm/s, about half the peak slip speed.
    const SIGMA: f64 = 0.5e-6;

    /// The cycles of the twin: `count` of them after two of transient.
    fn window(t: &Truth, count: usize) -> Vec<usize> {
        t.onsets[2..3 + count].to_vec()
    }

    fn fit_block(
        x: &[f64],
        cycles: &[Cycle],
        start: Branch,
        options: &OutputErrorOptions,
    ) -> OutputErrorFit {
        fit_output_error(
            &slider(),
            &Measurement {
                dt_s: DT,
                x_m: x,
                y_m: None,
                counted: None,
            },
            cycles,
            BranchRole::Mirror,
            BranchRole::Free(start),
            options,
        )
        .unwrap()
    }

    #[test]
    fn the_twins_are_paper_on_paper_stick_slip() {
        // The twins' claims: slips of 5–20 samples, kinetic 15–30 % below
        // static over the slip speeds, velocity noise comparable to them.
        for truth in [linear_truth(), stribeck_truth()] {
            let t = simulate_truth(&slider(), &block_law(truth), DT, 3000);
            assert!(t.onsets.len() > 20, "{} onsets", t.onsets.len());
            for (&b, &o) in t
                .breakaways
                .iter()
                .zip(t.onsets.iter().skip_while(|&&o| o < t.breakaways[0]))
            {
                let slip = o - b;
                assert!(
                    (5..=20).contains(&slip),
                    "{}: slip of {slip} samples",
                    truth.form()
                );
            }
            let ts = truth.static_value();
            let drop = 1.0 - truth.eval(t.peak_speed).0 / ts;
            assert!(
                (0.15..=0.3).contains(&drop),
                "{}: drop {drop}",
                truth.form()
            );
            let sigma_v = SIGMA / (2f64.sqrt() * DT);
            assert!(
                sigma_v > 0.3 * t.peak_speed,
                "{sigma_v} vs {}",
                t.peak_speed
            );
        }
    }

    #[test]
    fn jacobian_steps_agree() {
        // The step rule (η = rtol^(1/3), scaled by each column's
        // sensitivity, see `Solver::jacobians`) against η/4: both
        // approximate the
        // same derivative, with truncation error O(η²) (16× smaller for
        // η/4) and simulation noise ~rtol/η (4× larger), ~1e-7 of a
        // column's scale each. The outputs are C¹, not C², in the
        // parameters: where an event (a slip's end, where the acceleration
        // jumps) passes a sample within the step, the central difference
        // is off by O(η)·Δẍ·(∂t_event/∂θ)², which for ts is a few 1e-3 of
        // the column at that one sample. So: every entry to 1e-5 of its
        // column's largest, but for at most 2 samples per column and
        // cycle, and the columns to 1e-4 in the 2-norm (measured: 1e-6,
        // and the median entry to 1e-12).
        let truth = stribeck_truth();
        let t = simulate_truth(&slider(), &block_law(truth), DT, 1200);
        let mut rng = Rng(5);
        let x = noisy(&t.x, SIGMA, &mut rng);
        let cycles = cycles_at(&x, &window(&t, 4));
        let options = OutputErrorOptions {
            static_scan: None,
            shape_scan: None,
            ..OutputErrorOptions::default()
        };
        let data = Measurement {
            dt_s: DT,
            x_m: &x,
            y_m: None,
            counted: None,
        };
        let (pb, prep) = prepare(
            &slider(),
            &data,
            &cycles,
            [BranchRole::Mirror, BranchRole::Free(truth)],
            &options,
        )
        .unwrap();
        let eta = options.rtol.cbrt();
        let mut solver = Solver {
            pb: &pb,
            sensitivity: vec![1.0; prep.u.len()],
            active: prep.active,
            u: prep.u,
            w: prep.w,
            evaluations: 0,
            step: eta,
            nuisance_sensitivity: prep.nuisance_sensitivity,
        };
        let base = solver.evaluate(&solver.u.clone(), &solver.w.clone());
        // The first Jacobian sets the sensitivities of the step rule.
        solver.jacobians(&base);
        let (s1, n1) = (
            solver.sensitivity.clone(),
            solver.nuisance_sensitivity.clone(),
        );
        let (j1, w1) = solver.jacobians(&base);
        (solver.sensitivity, solver.nuisance_sensitivity) = (s1, n1);
        solver.step = eta / 4.0;
        let (j2, w2) = solver.jacobians(&base);
        assert!(w1.is_empty() && w2.is_empty());
        let cols = pb.p + pb.q;
        assert_eq!(cols, 4);
        let (mut median, mut worst) = (0.0f64, 0.0f64);
        for (a, b) in j1.iter().zip(&j2) {
            for c in 0..cols {
                let (ca, cb) = (a.column(c), b.column(c));
                let scale = ca.amax();
                assert!(scale > 0.0, "column {c} is zero");
                let mut d: Vec<f64> = (0..ca.len())
                    .map(|i| (ca[i] - cb[i]).abs() / scale)
                    .collect();
                let off = d.iter().filter(|&&v| v > 1e-5).count();
                assert!(
                    off <= 2,
                    "column {c}: {off} samples differ by more than 1e-5"
                );
                let rel = (ca - cb).norm() / ca.norm();
                assert!(rel <= 1e-4, "column {c}: relative difference {rel:e}");
                d.sort_by(f64::total_cmp);
                median = median.max(d[d.len() / 2]);
                worst = worst.max(rel);
            }
        }
        eprintln!(
            "Jacobian η vs η/4: median entry difference {median:.2e} of the column's largest, worst column 2-norm difference {worst:.2e}"
        );
    }

    /// Fits `truth` on `seeds` twins from starts perturbed by ±20 %; returns
    /// the worst static and curve errors.
    fn recover(truth: Branch, seeds: std::ops::Range<u64>, cycles: usize) -> (f64, f64) {
        let t = simulate_truth(&slider(), &block_law(truth), DT, 3600);
        let restarts = window(&t, cycles);
        let mut worst = (0.0f64, 0.0f64);
        for seed in seeds {
            let mut rng = Rng(seed);
            let x = noisy(&t.x, SIGMA, &mut rng);
            let start = perturbed(&truth, 0.2, &mut rng);
            let fit = fit_block(
                &x,
                &cycles_at(&x, &restarts),
                start,
                &OutputErrorOptions::default(),
            );
            let b = fit.negative.as_ref().unwrap();
            let (e_ts, e_curve) = errors(&fitted_branch(b), &truth, t.peak_speed);
            eprintln!(
                "{} seed {seed}: Ts error {:.3} %, curve error {:.3} %, rmse {:.3} µm, {} iterations, {} simulations, warnings {:?}",
                truth.form(),
                100.0 * e_ts,
                100.0 * e_curve,
                1e6 * fit.displacement_rmse_m,
                fit.iterations,
                fit.evaluations,
                fit.warnings
            );
            // The residuals are the noise: the fit explains the motion.
            assert!(
                (fit.displacement_rmse_m / SIGMA - 1.0).abs() < 0.1,
                "rmse {}",
                fit.displacement_rmse_m
            );
            worst = (worst.0.max(e_ts), worst.1.max(e_curve));
        }
        worst
    }

    #[test]
    fn a_stribeck_branch_is_recovered_from_noisy_displacement() {
        let (ts, curve) = recover(stribeck_truth(), 1..6, 20);
        assert!(ts < 0.03 && curve < 0.05, "Ts {ts}, curve {curve}");
    }

    #[test]
    fn a_linear_branch_is_recovered_from_noisy_displacement() {
        let (ts, curve) = recover(linear_truth(), 11..16, 20);
        assert!(ts < 0.03 && curve < 0.05, "Ts {ts}, curve {curve}");
    }

    #[test]
    fn restarts_off_by_a_sample_or_by_sigma_are_harmless() {
        // The restart detection (someone else's) will be off by a sample
        // now and then, and its position is one noisy sample: restarts
        // moved by ±1 sample and positions by a further ±σ; with the
        // restart states fitted (the default) and, for the record, not.
        let truth = stribeck_truth();
        let t = simulate_truth(&slider(), &block_law(truth), DT, 3600);
        let restarts = window(&t, 20);
        for seed in [21, 22] {
            let mut rng = Rng(seed);
            let x = noisy(&t.x, SIGMA, &mut rng);
            let start = perturbed(&truth, 0.2, &mut rng);
            let moved: Vec<usize> = restarts
                .iter()
                .map(|&k| if rng.sign() > 0.0 { k + 1 } else { k - 1 })
                .collect();
            let mut cycles = cycles_at(&x, &moved);
            for c in &mut cycles {
                c.state[0] += SIGMA * rng.sign();
            }
            let mut variants = vec![("onsets ±1, x0 ± σ", OutputErrorOptions::default())];
            if seed == 21 {
                variants.push((
                    "onsets ±1, x0 ± σ, restarts not fitted",
                    OutputErrorOptions {
                        fit_restarts: false,
                        ..OutputErrorOptions::default()
                    },
                ));
            }
            for (what, options) in variants {
                let fit = fit_block(&x, &cycles, start, &options);
                let b = fit.negative.as_ref().unwrap();
                let (e_ts, e_curve) = errors(&fitted_branch(b), &truth, t.peak_speed);
                eprintln!(
                    "seed {seed}, {what}: Ts error {:.3} % (± {:.3} %), curve error {:.3} %, rmse {:.3} µm",
                    100.0 * e_ts,
                    100.0 * b.stderr["ts"] / truth.static_value().abs(),
                    100.0 * e_curve,
                    1e6 * fit.displacement_rmse_m
                );
                if options.fit_restarts {
                    assert!(
                        e_ts < 0.03 && e_curve < 0.05,
                        "{what}: Ts {e_ts}, curve {e_curve}"
                    );
                }
            }
        }
    }

    /// Spread of the estimates against the mean reported stderr, and the
    /// share of 95 % intervals that cover the truth, over `seeds` twins.
    fn coverage(seeds: u64) -> Vec<(String, f64, f64, f64)> {
        let truth = stribeck_truth();
        let t = simulate_truth(&slider(), &block_law(truth), DT, 3600);
        let restarts = window(&t, 20);
        let names = Form::Stribeck.fitted();
        let mut est = vec![Vec::new(); names.len()];
        let mut se = vec![Vec::new(); names.len()];
        for seed in 0..seeds {
            let mut rng = Rng(1000 + seed);
            let x = noisy(&t.x, SIGMA, &mut rng);
            // From the truth, without the scans: this is about the
            // optimum's statistics, not about finding it.
            let options = OutputErrorOptions {
                static_scan: None,
                shape_scan: None,
                ..OutputErrorOptions::default()
            };
            let fit = fit_block(&x, &cycles_at(&x, &restarts), truth, &options);
            let b = fit.negative.unwrap();
            for (j, name) in names.iter().enumerate() {
                est[j].push(b.params[*name]);
                se[j].push(b.stderr[*name]);
            }
        }
        let (fitted, _) = truth.slices();
        names
            .iter()
            .enumerate()
            .map(|(j, name)| {
                let n = est[j].len() as f64;
                let mean = est[j].iter().sum::<f64>() / n;
                let sd =
                    (est[j].iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
                let mean_se = se[j].iter().sum::<f64>() / n;
                let covered = est[j]
                    .iter()
                    .zip(&se[j])
                    .filter(|(e, s)| (*e - fitted[j]).abs() <= 1.96 * *s)
                    .count() as f64
                    / n;
                (name.to_string(), sd, mean_se, covered)
            })
            .collect()
    }

    #[test]
    fn standard_errors_are_honest() {
        // Over 24 seeds the sample standard deviation of each estimate has
        // a relative sampling error of 1/√46 ≈ 15 %, so a factor 1.5 is a
        // 3σ bound; 95 % intervals cover the truth in 22.8 of 24 seeds on
        // average, and in at least 21 (87.5 %) with probability 0.97.
        for (name, sd, se, covered) in coverage(24) {
            eprintln!(
                "{name}: spread {sd:.4e}, mean stderr {se:.4e}, ratio {:.3}, coverage {:.1} %",
                sd / se,
                100.0 * covered
            );
            assert!(
                sd / se < 1.5 && se / sd < 1.5,
                "{name}: spread {sd} vs stderr {se}"
            );
            assert!(covered >= 0.85, "{name}: coverage {covered}");
        }
    }

    #[test]
    fn a_noise_free_twin_is_recovered_exactly() {
        // Without noise the optimum is the truth: what is left is the
        // simulations' error (rtol 1e-10) and the stopping rule.
        let truth = stribeck_truth();
        let t = simulate_truth(&slider(), &block_law(truth), DT, 1600);
        let mut rng = Rng(3);
        let start = perturbed(&truth, 0.2, &mut rng);
        let fit = fit_block(
            &t.x,
            &cycles_at(&t.x, &window(&t, 8)),
            start,
            &OutputErrorOptions::default(),
        );
        let b = fit.negative.unwrap();
        let (fitted, _) = truth.slices();
        for (j, name) in Form::Stribeck.fitted().iter().enumerate() {
            let got = b.params[*name];
            assert!(
                (got - fitted[j]).abs() <= 1e-6 * fitted[j].abs(),
                "{name}: {got} vs {}",
                fitted[j]
            );
        }
        assert!(
            fit.displacement_rmse_m < 1e-6 * SIGMA,
            "{}",
            fit.displacement_rmse_m
        );
    }

    #[test]
    fn a_two_dof_rig_recovers_the_seed_linear_branch() {
        // The seed's rig (recordings/rig.toml) and its measured law, T+
        // linear (Ts 3.63 N, Tmin 0.86 N at 0.27 m/s) fitted with T− held
        // at the seed's double exponential; 1 kHz, the laser's 5 µm and the
        // Hall sensor's 2.5 µm (of y = r·φ) of noise, vy for the restarts
        // from central differences of the noisy y.
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/rig.toml");
        let rig = crate::model::rig::RigFile::read(&path)
            .unwrap()
            .physical(&path)
            .unwrap();
        let truth = Branch::Linear {
            ts: 3.63,
            tmin: 0.86,
            vmax: 0.27,
        };
        let negative = Branch::DoubleExponential {
            ts: -5.94,
            a1: 8.96e-4,
            t1: 0.0342,
            a2: 1.146,
            t2: 0.30529,
            v0: 0.0,
        };
        let law = Asymmetric {
            positive: truth,
            negative,
        };
        let dt = 1e-3;
        let t = simulate_truth(&rig, &law, dt, 4000);
        let mut rng = Rng(77);
        let (sx, sy) = (5e-6, 2.5e-6);
        let x = noisy(&t.x, sx, &mut rng);
        let y = noisy(&t.y, sy, &mut rng);
        let vy = crate::compare::gradient(&y, dt);
        let restarts = t.onsets[2..t.onsets.len().min(17)].to_vec();
        assert!(restarts.len() >= 10, "{} onsets", t.onsets.len());
        let points: Vec<(usize, [f64; 4])> = restarts
            .iter()
            .map(|&k| (k, [x[k], rig.belt_speed_m_per_s, y[k], vy[k]]))
            .collect();
        let cycles = Cycle::between(&points);
        let start = perturbed(&truth, 0.2, &mut rng);
        let fit = fit_output_error(
            &rig,
            &Measurement {
                dt_s: dt,
                x_m: &x,
                y_m: Some(&y),
                counted: None,
            },
            &cycles,
            BranchRole::Free(start),
            BranchRole::Fixed(negative),
            &OutputErrorOptions::default(),
        )
        .unwrap();
        let b = fit.positive.as_ref().unwrap();
        let (e_ts, e_curve) = errors(&fitted_branch(b), &truth, t.peak_speed);
        eprintln!(
            "two-dof: Ts+ error {:.3} % (± {:.3} %), curve error {:.3} %, rmse x {:.2} µm, y {:.2} µm, noise estimates {:?} {:?}, {} iterations, {} simulations, warnings {:?}",
            100.0 * e_ts,
            100.0 * b.stderr["ts"] / 3.63,
            100.0 * e_curve,
            1e6 * fit.displacement_rmse_m,
            1e6 * fit.angle_rmse_m.unwrap(),
            fit.x_noise_m,
            fit.y_noise_m,
            fit.iterations,
            fit.evaluations,
            fit.warnings
        );
        assert!(fit.negative.is_none());
        assert!(e_ts < 0.03 && e_curve < 0.05, "Ts {e_ts}, curve {e_curve}");
    }

    /// The simple back-solve of the same twin: x filtered (elliptic, 4th
    /// order, zero phase), differentiated twice by central differences,
    /// F = m·a + k·x on the samples slipping negative by more than 3 noise
    /// levels of the filtered velocity, fitted by `fit_branch`; and its
    /// breakaway force, F at the last sample before each slip, averaged.
    /// Returns the fit, the breakaway estimate of Ts and the slip-speed
    /// threshold.
    fn back_solve(x: &[f64], form: Form, cutoff_hz: f64) -> Option<(BranchFit, f64, f64)> {
        let design = EllipticSpec::lowpass(4, 0.1, 60.0, cutoff_hz, 1.0 / DT)
            .design()
            .ok()?;
        let xf = design.sos.filtfilt(x, PadLen::Decay).ok()?;
        let v = crate::compare::gradient(&xf, DT);
        let a = crate::compare::gradient(&v, DT);
        let mut dev: Vec<f64> = v.iter().map(|s| (s - BELT).abs()).collect();
        dev.sort_by(f64::total_cmp);
        let threshold = 3.0 * 1.4826 * dev[dev.len() / 2];
        let (mut speed, mut force, mut breakaway) = (Vec::new(), Vec::new(), Vec::new());
        let mut slipping = false;
        for k in 10..x.len() - 10 {
            let v_rel = BELT - v[k];
            let f = MASS * a[k] + SPRING * xf[k];
            if v_rel < -threshold {
                if !slipping {
                    breakaway.push(MASS * a[k - 1] + SPRING * xf[k - 1]);
                }
                slipping = true;
                speed.push(-v_rel);
                force.push(f);
            } else {
                slipping = false;
            }
        }
        let ts = breakaway.iter().sum::<f64>() / breakaway.len().max(1) as f64;
        let fit = fit_branch(
            form,
            &BranchData {
                speed: &speed,
                force: &force,
                weight: None,
            },
            &FitOptions::default(),
        )
        .ok()?;
        Some((fit, ts, threshold))
    }

    #[test]
    fn output_error_against_the_back_solve() {
        // The back-solve's bias from filtering the short slips against
        // output error on the same twins (printed; asserted only that
        // output error does much better). Errors
        // in % of |Ts|: the fitted branch's static value, the breakaway
        // force, and the curve over the speeds the back-solve saw
        // (threshold … peak) and over all slip speeds (0 … peak).
        for truth in [stribeck_truth(), linear_truth()] {
            let t = simulate_truth(&slider(), &block_law(truth), DT, 3600);
            let restarts = window(&t, 20);
            let lo = restarts[0];
            let hi = restarts[restarts.len() - 1];
            let ts = truth.static_value().abs();
            let curve_between = |b: &Branch, v0: f64| {
                (0..=200)
                    .map(|i| {
                        let v = v0 + (t.peak_speed - v0) * i as f64 / 200.0;
                        (b.eval(v).0 - truth.eval(v).0).abs()
                    })
                    .fold(0.0, f64::max)
                    / ts
            };
            for seed in [31, 32] {
                let mut rng = Rng(seed);
                let x = noisy(&t.x, SIGMA, &mut rng);
                // The back-solve's best static value (fitted or breakaway)
                // and curve over its own speeds, over the cutoffs.
                let (mut best_ts, mut best_curve) = (f64::INFINITY, f64::INFINITY);
                for cutoff in [100.0, 200.0, 400.0] {
                    match back_solve(&x[lo..hi], truth.form(), cutoff) {
                        Some((fit, breakaway, threshold)) => {
                            let b = fitted_branch(&fit);
                            best_ts = best_ts
                                .min((b.static_value() - truth.static_value()).abs() / ts)
                                .min((breakaway - truth.static_value()).abs() / ts);
                            best_curve = best_curve.min(curve_between(&b, threshold));
                            eprintln!(
                                "back-solve {} seed {seed} at {cutoff} Hz: Ts (fit) {:.1} %, Ts (breakaway) {:.1} %, curve over {:.2}…{:.2} mm/s {:.1} %, over 0…peak {:.1} %",
                                truth.form(),
                                100.0 * (b.static_value() - truth.static_value()).abs() / ts,
                                100.0 * (breakaway - truth.static_value()).abs() / ts,
                                1e3 * threshold,
                                1e3 * t.peak_speed,
                                100.0 * curve_between(&b, threshold),
                                100.0 * curve_between(&b, 0.0)
                            );
                        }
                        None => eprintln!(
                            "back-solve {} seed {seed} at {cutoff} Hz: no fit",
                            truth.form()
                        ),
                    }
                }
                let start = perturbed(&truth, 0.2, &mut rng);
                let fit = fit_block(
                    &x,
                    &cycles_at(&x, &restarts),
                    start,
                    &OutputErrorOptions::default(),
                );
                let b = fitted_branch(fit.negative.as_ref().unwrap());
                let (oe_ts, oe_curve) = (
                    (b.static_value() - truth.static_value()).abs() / ts,
                    curve_between(&b, 0.0),
                );
                eprintln!(
                    "output error {} seed {seed}: Ts {:.2} %, curve over 0…peak {:.2} %",
                    truth.form(),
                    100.0 * oe_ts,
                    100.0 * oe_curve
                );
                // Measured: a tenth of the back-solve's best Ts error and
                // under half its curve error (which is over fewer speeds).
                assert!(oe_ts < 0.5 * best_ts, "Ts: {oe_ts} vs {best_ts}");
                assert!(
                    oe_curve < 0.5 * best_curve,
                    "curve: {oe_curve} vs {best_curve}"
                );
            }
        }
    }

    #[test]
    fn what_the_motion_cannot_tell_is_a_warning() {
        // A Stribeck drop over 10 µm/s, a hundredth of the slip speeds, is
        // a step for the motion: vs is not determined (at a bound, or with
        // a huge or infinite stderr), and the fit says so by name. A cycle
        // cut to its first 20 samples of stick never slips; a solve limited
        // to 2 iterations says that it stopped early.
        let truth = Branch::Stribeck {
            ts: -0.4 * MASS * G,
            td: -0.3 * MASS * G,
            vs: 1e-5,
        };
        let t = simulate_truth(&slider(), &block_law(truth), DT, 1800);
        let mut rng = Rng(8);
        let x = noisy(&t.x, SIGMA, &mut rng);
        let restarts = window(&t, 8);
        let mut cycles = cycles_at(&x, &restarts);
        let last = cycles.pop().unwrap();
        let cut = last.start + 20;
        cycles.push(Cycle { end: cut, ..last });
        cycles.push(Cycle {
            start: cut,
            state: [x[cut], BELT, 0.0, 0.0],
            ..last
        });
        let fit = fit_block(&x, &cycles, truth, &OutputErrorOptions::default());
        let b = fit.negative.as_ref().unwrap();
        assert!(
            b.warnings.iter().any(|w| w.contains("`vs`")),
            "{:?}",
            b.warnings
        );
        assert!(
            fit.warnings
                .iter()
                .any(|w| w.contains("never slip") && w.contains(&format!("sample {}", last.start))),
            "{:?}",
            fit.warnings
        );
        let report = &fit.cycle_reports[cycles.len() - 2];
        assert!(report.used && !report.slips_negative && !report.slips_positive);
        // The static value and the kinetic level are still determined.
        assert!((b.params["ts"] / truth.static_value() - 1.0).abs() < 0.01);
        assert!((b.params["td"] / -0.3 / MASS / G - 1.0).abs() < 0.03);
        let short = fit_block(
            &x,
            &cycles,
            perturbed(&truth, 0.2, &mut rng),
            &OutputErrorOptions {
                max_iters: 2,
                ..OutputErrorOptions::default()
            },
        );
        assert_eq!(short.iterations, 2);
        assert!(
            short.warnings.iter().any(|w| w.contains("max_iters")),
            "{:?}",
            short.warnings
        );
    }

    #[test]
    fn bad_inputs_give_named_errors() {
        let truth = stribeck_truth();
        let x = vec![0.0; 100];
        let good = [Cycle {
            start: 10,
            end: 50,
            state: [0.0, BELT, 0.0, 0.0],
        }];
        let run = |x: &[f64],
                   cycles: &[Cycle],
                   pos: BranchRole,
                   neg: BranchRole,
                   options: OutputErrorOptions| {
            fit_output_error(
                &slider(),
                &Measurement {
                    dt_s: DT,
                    x_m: x,
                    y_m: None,
                    counted: None,
                },
                cycles,
                pos,
                neg,
                &options,
            )
            .unwrap_err()
        };
        let free = BranchRole::Free(truth);
        let opts = OutputErrorOptions::default();
        assert_eq!(
            run(&x, &[], BranchRole::Mirror, free, opts),
            OutputErrorError::NoCycles
        );
        let e = run(
            &x,
            &[Cycle {
                start: 90,
                end: 120,
                ..good[0]
            }],
            BranchRole::Mirror,
            free,
            opts,
        );
        assert!(
            matches!(
                e,
                OutputErrorError::InvalidCycle {
                    cycle: 0,
                    start: 90,
                    end: 120,
                    samples: 100
                }
            ),
            "{e}"
        );
        let e = run(
            &x,
            &[
                good[0],
                Cycle {
                    start: 40,
                    end: 60,
                    ..good[0]
                },
            ],
            BranchRole::Mirror,
            free,
            opts,
        );
        assert!(
            matches!(
                e,
                OutputErrorError::OverlappingCycles {
                    cycle: 1,
                    start: 40,
                    previous: 0,
                    previous_end: 50
                }
            ),
            "{e}"
        );
        let mut bad = x.clone();
        bad[33] = f64::NAN;
        let e = run(&bad, &good, BranchRole::Mirror, free, opts);
        assert!(
            matches!(
                e,
                OutputErrorError::NonFinite {
                    what: "x",
                    index: 33,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("x[33]"), "{e}");
        let e = run(
            &x,
            &[Cycle {
                state: [f64::INFINITY, 0.0, 0.0, 0.0],
                ..good[0]
            }],
            BranchRole::Mirror,
            free,
            opts,
        );
        assert!(
            matches!(
                e,
                OutputErrorError::InvalidRestart {
                    cycle: 0,
                    sample: 10,
                    component: "x",
                    ..
                }
            ),
            "{e}"
        );
        let e = run(&x, &good, BranchRole::Free(truth), BranchRole::Mirror, opts);
        assert!(
            matches!(
                e,
                OutputErrorError::StaticSign {
                    direction: "positive",
                    ..
                }
            ),
            "{e}"
        );
        let e = run(
            &x,
            &good,
            BranchRole::Mirror,
            BranchRole::Fixed(truth),
            opts,
        );
        assert_eq!(e, OutputErrorError::NothingToFit);
        let e = run(&x, &good, BranchRole::Mirror, BranchRole::Mirror, opts);
        assert_eq!(e, OutputErrorError::MirrorOfMirror);
        let bad_branch = Branch::Stribeck {
            ts: -0.04,
            td: -0.03,
            vs: -1.0,
        };
        let e = run(
            &x,
            &good,
            BranchRole::Mirror,
            BranchRole::Free(bad_branch),
            opts,
        );
        assert!(
            matches!(
                e,
                OutputErrorError::InvalidBranch {
                    direction: "negative",
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("negative.vs"), "{e}");
        let e = run(
            &x,
            &good,
            BranchRole::Mirror,
            free,
            OutputErrorOptions { rtol: 0.0, ..opts },
        );
        assert!(
            matches!(e, OutputErrorError::InvalidOption { name: "rtol", .. }),
            "{e}"
        );
        let e = run(
            &x,
            &good,
            BranchRole::Mirror,
            free,
            OutputErrorOptions {
                static_scan: Some(0.5),
                ..opts
            },
        );
        assert!(
            matches!(
                e,
                OutputErrorError::InvalidOption {
                    name: "static_scan",
                    ..
                }
            ),
            "{e}"
        );
        // A motion that never slips: x = 0 sticks at any static value.
        let e = run(&x, &good, BranchRole::Mirror, free, opts);
        assert_eq!(
            e,
            OutputErrorError::NeverSlips {
                direction: "negative"
            }
        );
        // A two-dof rig needs y.
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/rig.toml");
        let rig = crate::model::rig::RigFile::read(&path)
            .unwrap()
            .physical(&path)
            .unwrap();
        let e = fit_output_error(
            &rig,
            &Measurement {
                dt_s: 1e-3,
                x_m: &x,
                y_m: None,
                counted: None,
            },
            &good,
            BranchRole::Free(truth.mirrored()),
            BranchRole::Mirror,
            &opts,
        )
        .unwrap_err();
        assert_eq!(e, OutputErrorError::MissingAngle);
        let e = fit_output_error(
            &rig,
            &Measurement {
                dt_s: 1e-3,
                x_m: &x,
                y_m: Some(&x[..50]),
                counted: None,
            },
            &good,
            BranchRole::Free(truth.mirrored()),
            BranchRole::Mirror,
            &opts,
        )
        .unwrap_err();
        assert!(
            matches!(
                e,
                OutputErrorError::LengthMismatch {
                    what: "y",
                    expected: 100,
                    found: 50
                }
            ),
            "{e}"
        );
    }
}
