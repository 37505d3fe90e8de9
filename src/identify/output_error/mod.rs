//! Identification by simulation ("output error"): the parameters of the
//! free friction branches are those for which the exact event-driven
//! simulator, restarted at every cycle from a state where the block is
//! known to stick, reproduces the measured displacement (and, on a two-dof
//! rig, the angle body's leg displacement y) sample by sample.
//!
//! # The cost
//!
//! ```text
//! C(θ, w) = ½ Σ_recordings i Σ_cycles c of i Σ_k∈c [ aᵢ²·(x̂_k(θ, w_c) − x_k)² + bᵢ²·(ŷ_k(θ, w_c) − y_k)² ] / L²
//! aᵢ = σx,0/σx,i,   bᵢ = σx,0/σy,i
//! ```
//!
//! over the samples each [`Cycle`] counts (`start..end`, less any sample
//! [`Measurement::counted`] leaves out), where x̂, ŷ are the simulated
//! motions on each recording's own grid (sample rates may differ), L the
//! rig's length scale and σx,i, σy,i recording i's noise levels on the two
//! channels (estimated from its own cycles by third differences; for y,
//! σy,i = ρ·σx,i instead when [`OutputErrorOptions::y_sigma_ratio`] gives
//! ρ). Each residual is thus divided by its own recording's noise (in
//! units of the first recording's σx, which leaves one recording's cost
//! as it was: weight 1 on x and σx/σy on y): a noisier recording counts
//! less, in proportion to 1/σ², which makes the cost the negative
//! log-likelihood of independent Gaussian noise and the covariance below
//! honest across recordings. When the displacement noise of some
//! recording cannot be estimated (noise-free or too few samples), all
//! recordings weigh the same on x (a warning). Only measured
//! displacements enter: no signal is filtered or differentiated, so a slip
//! of a handful of samples, which a low-pass filter would smear into a
//! slower, weaker one, is fitted without that bias.
//!
//! # Several recordings
//!
//! [`fit_output_error_many`] fits one law to several recordings of one
//! rig, e.g. at several belt speeds, or a two-dof rig with the belt one
//! way in one recording (its slips exercise T−) and the other way in
//! another (T+). The global parameters (the free branches') are shared;
//! each recording keeps its cycles and their nuisances, and is simulated
//! with its own belt speed (the length, speed and force scales do not
//! involve the belt, so the branches' nondimensional form is the same in
//! every recording). The rigs must agree in everything else (one model is
//! identified for one rig). [`fit_output_error`] is the same fit with one
//! recording.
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
//! The shared Levenberg–Marquardt of [`crate::identify::lsq`] (Marquardt's
//! diagonal scaling, Nielsen's damping update) on normal equations of
//! output error's own: the normal matrix is an arrow, p global parameters
//! plus q ≤ 4 nuisances per cycle, each coupled only to its own cycle. The
//! nuisances are eliminated cycle by cycle (Schur complement), so a step
//! costs O(C·q³ + p³) whatever the number of cycles C, where a dense
//! solve would work on (p + qC)² matrices. Each cost
//! evaluation is one simulation per cycle, run in parallel with rayon. The
//! solve stops when the undamped Gauss–Newton step would lower the cost by
//! less than `tolerance·C/dof` (moving the parameters by less than
//! √tolerance standard errors), after three accepted steps in a row that
//! each lowered it by less than 10⁻³·C/dof (the parameters then move by
//! under 0.03 standard errors a step: the estimate has settled where the
//! event times make the cost rough and the Gauss–Newton prediction does
//! not fall), when no step lowers the cost, or at `max_iters`.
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
//! four cycles (at least one from each recording whose belt runs in the
//! branch's slip direction, spread evenly in each and shared out between
//! them; from every recording when none does): a grid of its static value (factors 1/1.5 … 1.5 in steps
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
//! between samples and recordings (estimated per recording and channel
//! from third differences, which the motion barely affects). Each restart
//! sample sticks. The zero of x is right: an offset d of the displacement
//! is a spring force k·d that no fit of x can tell from friction (the
//! restart positions absorb it, the static value takes k·d), so a sensor
//! that drifts must be tared often enough (k·d small against Ts).
//! Impulsive noise is left out by the caller through
//! [`Measurement::counted`] (a despiker's replaced samples); residuals
//! beyond 6 noise levels at the optimum are reported. The static limit is
//! the law's at every stick, unless
//! [`OutputErrorOptions::static_per_cycle`] fits one per cycle.
//!
//! # A static limit per cycle
//!
//! With [`OutputErrorOptions::static_per_cycle`] cycle c sticks up to
//! `f_c·L_d`, where `L_d` is fixed for the fit: the mean of the cycles'
//! measured breakaways ([`Cycle::breakaway_n`]) of direction d, else the
//! starting law's static value; the factor `f_c` is a nuisance, starting
//! at the cycle's own breakaway over `L_d`. The limits thus stand apart
//! from the law's curve: its zero-slip value may lie below them (paper on
//! paper: the force falls the moment the block breaks away), and moving
//! the curve does not move a breakaway. (Scaling the curve's own static
//! value instead let the factors and the curve trade off: on the
//! stiff-spring twins of `tests/it/stiff_twins.rs` six of twelve fits
//! missed the curve by 8–24 %, two stopped; now sixteen of sixteen are
//! within 3.4 % of Ts and the limits' mean within 0.4 %, with the same
//! forms.) The factors are
//! scanned (1/1.3 … 1.3 of their start) under the starting law before
//! the law's own scans, so that those see every cycle break away in time,
//! and again after. A cycle whose limit lies short of the curve's
//! zero-slip force breaks away at the curve's start: its limit is not
//! determined, and its stick counts as ending there. A cycle whose
//! simulation never slips has a flat cost in its factor, which the solve
//! cannot leave: after the solve the factors are scanned again under the
//! law reached and the solve repeated, while that lowers the cost by half
//! a percent (at most 12 times; on the spring–slider twins 70 of 152
//! cycles never slipped after the first solve, none after four rescans,
//! and the displacement residuals fell from 2.9 to 1.09 times the noise).
//!
//! # Warnings
//!
//! A fit the data cannot support says so in [`OutputErrorFit::warnings`]
//! (each branch's also in its [`BranchFit::warnings`]): parameters not
//! determined (singular directions, stderr above half the value, at a
//! bound, correlations above 0.995), a recording whose residuals exceed
//! 1.2 times its noise (the law, the rig or the restarts do not explain
//! the motion; its worst cycles named), outliers, cycles that never slip,
//! cycles dropped, the iteration limit.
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
//! the speeds it sees, at its best cutoff. On the virtual rig's twins
//! (12 g, 3500 N/m, spikes, drift, hum, 16 bits, 30–40 cycles, started
//! from the back-solve; `tests/twins.rs`): 0.04–0.16 % on Ts and
//! 0.10–0.19 % on the curve with one static limit, 0.2–0.6 % and
//! 1.8–2.5 % when it varies by 2 % from stick to stick, and with a
//! static limit fitted per cycle 0.05–0.4 % and 0.4–1.0 % when it varies
//! by 5 % (the back-solve's best over three cutoffs and two estimates of
//! Ts: 0.3–3.7 % and 1.6–7.6 %).

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;

use super::fit::{BranchFit, Form};
use super::lsq;
use crate::model::laws::{Asymmetric, Branch, Direction};
use crate::model::rig::PhysicalRig;
use crate::model::{Contact, Conventions, Model, ModelError, Params, RigKind};
use crate::simulate::{Phase, Settings, SimError, Simulator, TrajectoryRecorder};

mod prepare;
mod problem;
mod solve;
mod summary;
#[cfg(test)]
mod tests;

use prepare::{prepare_many, single, Prepared};
use problem::*;
use solve::*;
use summary::summarise;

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

/// Nuisance parameters per cycle at most: the restart's x0, y0, vy0 and
/// the log of the static factor.
const NUISANCES: usize = 4;

/// Consecutive rejected steps after which no step lowers the cost.
const MAX_REJECTED: u32 = 25;

/// An accepted step that lowers the cost by less than this fraction of
/// its noise variance (cost/dof) is small: the parameters moved by less
/// than √SETTLED = 0.03 standard errors.
const SETTLED: f64 = 1e-3;

/// Consecutive small steps after which the solve has settled.
const SETTLED_STEPS: u32 = 3;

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
    /// A measured breakaway force that is not a finite, non-zero force.
    #[error("cycle {cycle} (sample {sample}): breakaway force is {value} N; expected a finite, non-zero force")]
    InvalidBreakaway {
        cycle: usize,
        sample: usize,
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
    /// No recordings given to [`fit_output_error_many`].
    #[error("no recordings to fit")]
    NoRecordings,
    /// A recording whose rig differs from the first recording's in
    /// something other than the belt speed.
    #[error("recording {recording}: rig `{field}` is {found} where the first recording's is {expected}: one model is identified for one rig, so the recordings may differ only in the belt speed")]
    RigMismatch {
        recording: usize,
        field: &'static str,
        expected: String,
        found: String,
    },
    /// An error in one recording of [`fit_output_error_many`] (its index
    /// in the slice); the cycle and sample indices in `source` are the
    /// recording's own. [`fit_output_error`] returns `source` alone.
    #[error("recording {recording}: {source}")]
    InRecording {
        recording: usize,
        #[source]
        source: Box<OutputErrorError>,
    },
}

impl OutputErrorError {
    fn in_recording(recording: usize, source: OutputErrorError) -> OutputErrorError {
        OutputErrorError::InRecording {
            recording,
            source: Box::new(source),
        }
    }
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
    /// The measured friction force at which the cycle's stick ended
    /// (signed, N), when known: with
    /// [`OutputErrorOptions::static_per_cycle`] the cycle's static limit
    /// starts there.
    pub breakaway_n: Option<f64>,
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
                breakaway_n: None,
            })
            .collect()
    }
}

/// One recording of the rig for [`fit_output_error_many`]: the rig as it
/// ran (its belt speed is this recording's; everything else must be the
/// first recording's), the measured signals and the cycles to fit.
#[derive(Debug, Clone, Copy)]
pub struct OeRecording<'a> {
    /// The rig, with this recording's belt speed.
    pub rig: PhysicalRig,
    pub data: Measurement<'a>,
    /// The recording's cycles, ordered, not overlapping (as for
    /// [`fit_output_error`]).
    pub cycles: &'a [Cycle],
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
    /// Fit each cycle's static limit for recordings whose grip changes
    /// from stick to stick (default false): a nuisance parameter of its
    /// own, apart from the law's curve (see the module docs, "A static
    /// limit per cycle"). The law's static value is then what the slips'
    /// kinetic curve extrapolates to at zero slip, and each cycle's
    /// breakaway force is in [`CycleReport::static_limit_n`].
    pub static_per_cycle: bool,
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
            static_per_cycle: false,
            y_sigma_ratio: None,
        }
    }
}

/// How one cycle fared at the optimum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleReport {
    /// The recording (its index in the slice given) and the cycle's index
    /// in that recording's cycles.
    pub recording: usize,
    pub cycle: usize,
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
    /// With [`OutputErrorOptions::static_per_cycle`], the force the
    /// cycle's stick ended at (signed, N, in the direction its simulation
    /// slipped first): its fitted static limit, or the kinetic curve's
    /// force at zero slip when the limit lies short of it (the block then
    /// breaks away at the curve's start); `None` when it never slips or the
    /// limit is not fitted.
    pub static_limit_n: Option<f64>,
}

/// The result of [`fit_output_error_many`] (and [`fit_output_error`]).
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
    /// of the cycles used, every recording's, unweighted, m.
    pub displacement_rmse_m: f64,
    /// The same for the angle body's y (two-dof rigs), m.
    pub angle_rmse_m: Option<f64>,
    /// Noise levels estimated from the data by third differences, m: the
    /// first recording's, to which the weights refer (every recording's
    /// are in [`RecordingFit`]).
    pub x_noise_m: Option<f64>,
    pub y_noise_m: Option<f64>,
    /// Cycles used and samples counted, over all recordings.
    pub cycles: usize,
    pub samples: usize,
    /// Cycle simulations run.
    pub evaluations: u64,
    /// Levenberg–Marquardt iterations (Jacobians).
    pub iterations: u64,
    /// With [`OutputErrorOptions::static_per_cycle`], the mean and the
    /// standard deviation of the cycles' static factors (each cycle's
    /// static limit over the law's static value), over the cycles that
    /// slip.
    pub static_factors: Option<[f64; 2]>,
    /// Per recording, in the order given.
    pub recordings: Vec<RecordingFit>,
    /// Every given cycle, recording by recording.
    pub cycle_reports: Vec<CycleReport>,
    /// The cycles a warning speaks of, every one, by what it says of them
    /// ([`NEVER_SLIP`], [`LIMIT_UNSEEN`]): the warning names the first few.
    pub listed_cycles: BTreeMap<String, Vec<String>>,
    /// Problems that do not prevent a result: dropped cycles, cycles that
    /// never slip, parameters not determined, the iteration limit.
    pub warnings: Vec<String>,
}

/// [`OutputErrorFit::listed_cycles`]: the cycles that never slip in the
/// simulation at the optimum.
pub const NEVER_SLIP: &str = "never_slip";
/// [`OutputErrorFit::listed_cycles`]: the cycles whose static limit the
/// motion does not determine (they break away at the kinetic curve's start).
pub const LIMIT_UNSEEN: &str = "limit_unseen";

/// How one recording fared at the optimum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordingFit {
    /// The recording's belt speed, m/s.
    pub belt_speed_m_per_s: f64,
    /// Its noise levels, estimated by third differences, m.
    pub x_noise_m: Option<f64>,
    pub y_noise_m: Option<f64>,
    /// The factor on its squared displacement residuals in the cost,
    /// relative to the first recording's: (σx,first/σx)², 1 when a noise
    /// level could not be estimated (see the module docs).
    pub weight: f64,
    /// RMS of simulated − measured displacement over its counted samples
    /// of the cycles used, m (NaN when none was used).
    pub displacement_rmse_m: f64,
    /// The same for y (two-dof rigs), m.
    pub angle_rmse_m: Option<f64>,
    /// Cycles used and samples counted.
    pub cycles: usize,
    pub samples: usize,
    /// The restart state of each of its cycles at the optimum (SI units;
    /// the given one for a dropped cycle).
    pub restart_states: Vec<[f64; 4]>,
    /// The simulated displacement at the optimum on the recording's grid
    /// (NaN outside the cycles used), m.
    pub simulated_x_m: Vec<f64>,
    /// The same for y (two-dof rigs).
    pub simulated_y_m: Option<Vec<f64>>,
}

/// Fits the free branches of a friction law to the measured motion by
/// simulation (see the module docs): [`fit_output_error_many`] with one
/// recording.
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
/// are warnings. Never [`OutputErrorError::InRecording`]: with one
/// recording its error is returned as it is.
pub fn fit_output_error(
    rig: &PhysicalRig,
    data: &Measurement<'_>,
    cycles: &[Cycle],
    positive: BranchRole,
    negative: BranchRole,
    options: &OutputErrorOptions,
) -> Result<OutputErrorFit, OutputErrorError> {
    let recording = OeRecording {
        rig: *rig,
        data: *data,
        cycles,
    };
    fit_output_error_many(
        std::slice::from_ref(&recording),
        positive,
        negative,
        options,
    )
    .map_err(single)
}

/// Fits the free branches of a friction law to several recordings of one
/// rig at once, by simulation (see the module docs): one least-squares
/// problem in the branches' parameters, shared by every recording, and
/// each cycle's restart state, each recording's residuals weighted by its
/// own noise level.
///
/// The recordings' rigs must agree in everything but the belt speed (a
/// relative 1e-9); sample rates may differ. `positive` and `negative` are
/// as for [`fit_output_error`].
///
/// # Errors
///
/// [`OutputErrorError::NoRecordings`] for an empty slice,
/// [`OutputErrorError::RigMismatch`] naming the recording and the rig's
/// field that differs, and [`OutputErrorError::InRecording`] naming the
/// recording around an error of its data or cycles (whose cycle and
/// sample indices are the recording's own), or around the first failing
/// cycle when no cycle of any recording simulates at the start; otherwise
/// as [`fit_output_error`].
pub fn fit_output_error_many(
    recordings: &[OeRecording<'_>],
    positive: BranchRole,
    negative: BranchRole,
    options: &OutputErrorOptions,
) -> Result<OutputErrorFit, OutputErrorError> {
    // With a limit per cycle, no fit with one static limit comes first:
    // the limits stand apart from the curve, so the law's scans and the
    // limits do not trade off, and such a fit, which must put one limit on
    // cycles whose limits spread, bends the curve to do so and leaves the
    // per-cycle solve in the wrong valley (on the stiff-spring twins it
    // ended 8–24 % off the curve, where started from the back-solve it
    // ends within 3.4 %).
    let mut fit = fit_once(recordings, [positive, negative], options)?;
    if !options.static_per_cycle {
        return Ok(fit);
    }
    let refit = |role: BranchRole, fit: &Option<BranchFit>| match (role, fit) {
        (BranchRole::Free(b), Some(f)) => {
            BranchRole::Free(Branch::from_params(f.form, &f.params).unwrap_or(b))
        }
        (role, _) => role,
    };
    let per_cycle = OutputErrorOptions {
        static_scan: None,
        shape_scan: None,
        ..*options
    };
    // A cycle that never slips in its simulation has a flat cost in its
    // static factor (every nearby factor also never slips), so the solve
    // cannot bring it back: its factors were scanned under the starting
    // law, and the law has moved since. Rescanned under the law reached,
    // then solved again, while that lowers the cost by [`RESCAN_GAIN`].
    for _ in 0..RESCAN_ROUNDS {
        let stuck = fit
            .cycle_reports
            .iter()
            .filter(|c| c.used && !c.slips_positive && !c.slips_negative)
            .count();
        if stuck == 0 {
            break;
        }
        let Ok(again) = fit_once(
            recordings,
            [
                refit(positive, &fit.positive),
                refit(negative, &fit.negative),
            ],
            &per_cycle,
        ) else {
            break;
        };
        let evaluations = fit.evaluations + again.evaluations;
        if again.displacement_rmse_m >= (1.0 - RESCAN_GAIN) * fit.displacement_rmse_m {
            fit.evaluations = evaluations;
            break;
        }
        fit = again;
        fit.evaluations = evaluations;
    }
    Ok(fit)
}

/// Most rescans of the cycles' static factors after the per-cycle solve.
const RESCAN_ROUNDS: usize = 12;

/// The least relative fall of the displacement RMSE for a rescan to be
/// kept and another tried.
const RESCAN_GAIN: f64 = 0.005;

/// [`fit_output_error_many`] for given roles and options: the scans, the
/// Levenberg–Marquardt solve, the summary.
fn fit_once(
    recordings: &[OeRecording<'_>],
    [positive, negative]: [BranchRole; 2],
    options: &OutputErrorOptions,
) -> Result<OutputErrorFit, OutputErrorError> {
    let (pb, prep) = prepare_many(recordings, [positive, negative], options)?;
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
        fd_warnings: Vec::new(),
    };

    // Levenberg–Marquardt.
    let base = solver.evaluate(&solver.u.clone(), &solver.w.clone());
    let cost = cost_of(&base);
    if !cost.is_finite() {
        return Err(start_fails(&solver, &base));
    }
    let settings = lsq::Options {
        max_iters: options.max_iters,
        tolerance: options.tolerance,
        dof,
        lambda: 1e-3,
        max_rejected: MAX_REJECTED,
        cost_floor: 0.0,
        settled: Some(lsq::Settled {
            fraction: SETTLED,
            steps: SETTLED_STEPS,
        }),
    };
    let x0 = (solver.u.clone(), solver.w.clone());
    let Ok(lsq::Solution {
        x: (u, w),
        eval: base,
        cost,
        normal: current,
        iterations,
        stop,
        last_step,
    }) = lsq::solve(&mut solver, x0, (cost, base), &settings);
    (solver.u, solver.w) = (u, w);
    warnings.extend(stop_warning(stop, last_step, options.max_iters));
    warnings.extend(std::mem::take(&mut solver.fd_warnings));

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
        recordings,
    )
}

/// Why the start does not simulate: the internal coordinates clamped a
/// start outside their bounds into one that does not simulate.
fn start_fails(solver: &Solver<'_, '_>, base: &[SimResult]) -> OutputErrorError {
    let (c, e) = solver
        .active
        .iter()
        .zip(base)
        .find_map(|(&c, r)| r.as_ref().err().map(|e| (c, e.to_string())))
        .unwrap_or((solver.active[0], "a non-finite cost".to_string()));
    let cy = solver.pb.cycles[c];
    OutputErrorError::in_recording(
        cy.rec,
        OutputErrorError::StartFails {
            cycle: cy.index,
            sample: cy.start,
            message: e,
        },
    )
}

/// The warning of a solve that did not converge.
fn stop_warning(
    stop: lsq::Stop,
    last_step: Option<lsq::LastStep>,
    max_iters: u64,
) -> Option<String> {
    match stop {
        lsq::Stop::MaxIters => Some(match last_step {
            // Steps that keep realising a fraction of the fall the local
            // model predicts: the model (the Jacobian by differences of
            // simulations) does not describe the cost there.
            Some(lsq::LastStep {
                rho,
                promised,
                realised,
            }) if rho < 0.5 => format!(
                "the solver stopped at max_iters = {max_iters} with Δχ² {promised:.2e} still predicted, its steps realising {:.0} % of their predicted fall (last {realised:.2e}): the cost is rough where the events move; the parameters may not be at the optimum",
                100.0 * rho
            ),
            _ => format!(
                "the solver stopped at max_iters = {max_iters} before converging; the parameters may not be at the optimum"
            ),
        }),
        lsq::Stop::Stalled => Some(
            "the solver stopped: no step lowers the cost further (the optimum is found to the simulation's accuracy, or the cost is not smooth here)".to_string(),
        ),
        lsq::Stop::Converged | lsq::Stop::Settled => None,
    }
}
