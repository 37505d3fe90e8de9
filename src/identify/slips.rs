//! Stick-slip events found as the steps of a staircase, for recordings in
//! which a slip lasts a handful of samples and the differentiated velocity
//! drowns in noise.
//!
//! # Method
//!
//! The recording is the block's displacement x relative to the puller. In
//! stick the block rides the surface, so x changes at the stick velocity
//! v_s (the belt speed in the puller's frame); in slip it jumps. Its
//! position relative to the surface,
//!
//! ```text
//! s(t) = x(t) − v_s·t,
//! ```
//!
//! is therefore a noisy staircase: constant while sticking, changing
//! quickly in a slip. Finding slips is finding the steps, and a step is
//! judged by the *means* of the plateaus on either side, which average
//! many samples: the noise that swamps a differentiated velocity
//! (σ/(√2·dt) for central differences) is averaged out (σ·√(1/n_L + 1/n_R)
//! for the step). The steps:
//!
//! 1. **Noise.** σ is the robust standard deviation of the first
//!    differences divided by √2 (median absolute deviation, then a
//!    4σ-clipped standard deviation that stays smooth on quantised data).
//!    After the first pass it is taken from differences inside plateaus
//!    only, so slips do not inflate it.
//! 2. **Spikes.** A sample is a spike when it stands more than
//!    `spike_threshold`·σ above both neighbours or below both; a pair of
//!    samples is, when both lie beyond both neighbours by half that and
//!    the pair's mean stands that far from the neighbours' mean. A spike
//!    returns, a slip does not (a slip is monotone, so no slip sample lies
//!    beyond both of its neighbours). Spikes are replaced by linear
//!    interpolation and counted (the impulsive noise of real rigs: Colas et
//!    al., "Nonlinear denoising for solid friction dynamics
//!    characterization", Phys. Rev. E, 2019).
//! 3. **Steps.** For a candidate slip occupying samples `a..a+g`, the
//!    statistic is the difference of the means of `w_L` samples before and
//!    `w_R` samples after it, in units of its standard error
//!    σ·κ·√(1/w_L + 1/w_R). Scales are searched from the fastest (g = 0,
//!    a step between two samples) and the shortest windows up; at each
//!    scale the strongest candidates that do not overlap are accepted, each
//!    is moved to the CUSUM maximum of its own span (with fixed windows the
//!    statistic can peak between two nearby steps; the CUSUM maximum of a
//!    piecewise-constant signal lies on one of them: Venkatraman, 1992; the
//!    narrowest-over-threshold idea of Baranowski, Chen & Fryzlewicz,
//!    JRSS-B 81, 2019), located, and the recording is cut there, so later
//!    windows never straddle a slip already found. Searching small gaps
//!    first keeps two neighbouring slips from being taken as one; short
//!    windows first keeps a large slip from lending its step to windows
//!    that reach it. Once the clear slips (jump ≥ 5σ) are known, gaps
//!    longer than three times their median duration are not searched: a
//!    slow change is drift, not a slip.
//! 4. **Location.** Each step is fitted by a plateau, a raised-cosine
//!    transition `(1 − cos π(t − t0)/(t1 − t0))/2` and a plateau, with the
//!    onset t0 and arrest t1 found to a small fraction of a sample
//!    (coarse-to-fine grid, levels by linear least squares). The raised
//!    cosine is the exact slip of a spring–slider under constant kinetic
//!    friction (x is a half cosine arc about the kinetic equilibrium for
//!    π/ω; Rabinowicz, *Friction and Wear of Materials*, 1965; Baumberger &
//!    Caroli, Adv. Phys. 55, 2006), and a fair shape for any smooth
//!    monotone slip. Samples more than 6σ off the first fit (spikes inside
//!    a fast slip that stand above neither neighbour) are set to the fit
//!    and the fit repeated. A slip whose jump is below 20σ cannot fix its
//!    own duration against the noise; it is held to the clear slips'
//!    median duration within a factor 1.5 (a spring–slider's slips last
//!    about π/ω whatever their size). The event is the samples strictly
//!    between t0 and t1, at least one: a step that falls between two
//!    samples is an event of one sample, the first at the new level.
//! 5. **Stick velocity.** v_s is the common slope of x over the plateaus
//!    between the strong events (score ≥ 20), each with its own level
//!    (least squares; the standard error from the residuals). Plateaus are
//!    first cut wherever they still hold a step of 3 standard errors
//!    (CUSUM binary segmentation): every slip raises s, so a slip missed
//!    inside a plateau, or the part of a weak slip its uncertain location
//!    left at a plateau's end, would tilt the slopes the same way every
//!    time. Cuts are found on s, which depends on v_s, so cutting and
//!    fitting alternate to a fixed point. The nominal belt speed starts
//!    the outer iteration (detection, then the velocity fit) which stops
//!    when the velocity the events were found with is the one they give.
//!    A few per cent of error in the belt speed over a long stick tilts a
//!    plateau by as much as a small slip, which is why it is estimated.
//!    The standard error is statistical: a drift adds its own mean speed
//!    over the plateaus.
//! 6. **Coloured noise and drift.** κ(w) ≥ 1 is the ratio of the measured
//!    scatter of two adjacent w-sample plateau means to its white-noise
//!    value σ·√(2/w), measured inside plateaus (non-decreasing in w). Slow
//!    drift and low-frequency noise raise it and with it the bar for long
//!    windows; windows are also capped at `max_window_samples`, so drift
//!    slow compared with a stick cannot add up to a step.
//!
//! # Detection rule
//!
//! An event is reported when its jump exceeds `threshold` (default 5)
//! standard errors of the difference of the adjacent plateau means:
//!
//! ```text
//! |L_after − L_before| ≥ threshold · κ · σ · √(1/n_before + 1/n_after),
//! ```
//!
//! n counting the plateau samples between the event and its neighbours (or
//! the recording's ends), at most `max_window_samples` on each side, and at
//! least `min_plateau_samples` (8 by default: with fewer, the scan over
//! every position finds pairs of opposite "slips" around short noise
//! excursions at the 5σ level). Weaker events are not reported (and the
//! weakest is removed first, so its neighbours are judged with the longer
//! plateaus). There is no minimum duration that scales with a filter: a
//! step between two samples is an event of one sample.
//!
//! # Assumptions
//!
//! - Uniform sampling; x in metres relative to the puller.
//! - Slips are monotone and fast compared with the sticks around them;
//!   sensor drift is slow compared with a stick. A *linear* drift cannot be
//!   told from a stick velocity offset and is absorbed into v_s.
//! - Sticks last at least `min_plateau_samples` samples; slips at most
//!   `max_slip_samples`.
//!
//! # Verdicts
//!
//! With events and plateaus that move with the belt (v_s within 30 % of
//! the nominal belt speed): [`Verdict::StickSlip`]. An oscillation whose
//! slowest phase comes within 30 % of the belt speed cannot be told from
//! stick-slip with creeping sticks; a nominal speed more than 30 % off is
//! taken for no sticking. Otherwise x that follows the belt without
//! slipping is [`Verdict::Stuck`]; x that does not follow it but steps or
//! fluctuates beyond its white noise (Hadamard variance of block means
//! above 4 times its white-noise value) is [`Verdict::SteadySliding`]; x
//! that is still (|v| < 10 % of the belt speed) and white is
//! [`Verdict::NoMotion`]. A block sliding with perfectly steady friction
//! (no fluctuation above the sensor noise) looks, in x alone, exactly like
//! a rig at rest, and is reported as no motion.
//!
//! # Cost
//!
//! About 150 scans of the recording per detection (17 gaps × up to 9
//! windows, with prefix sums, each O(n)), a few detections per call, and a
//! small least-squares fit per event: a second or two per 10⁵ samples in
//! an unoptimised build.

use std::f64::consts::PI;
use std::ops::Range;

use serde::Serialize;

use crate::condition::hampel::MAD_TO_SIGMA;
use crate::model::{Direction, Phase};

mod detection;
mod locate;
mod noise;
pub(crate) use crate::util::interpolate_over;
use detection::*;
use locate::*;
use noise::*;

#[cfg(test)]
pub(crate) mod twin;

/// Errors of [`detect_slips`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SlipError {
    #[error("slips: the recording has {len} samples; at least {min} are needed")]
    TooShort { len: usize, min: usize },
    #[error("slips: sample {index} is {value}; expected a finite displacement")]
    NonFinite { index: usize, value: f64 },
    #[error("slips: `{field}` = {value}: expected {expected}")]
    Invalid {
        field: &'static str,
        value: String,
        expected: &'static str,
    },
}

/// The fewest samples [`detect_slips`] accepts.
pub const MIN_SAMPLES: usize = 16;

/// How slips are detected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SlipSettings {
    /// Detection threshold, in standard errors of the difference of the
    /// adjacent plateau means (see the module's detection rule).
    pub threshold: f64,
    /// A sample standing this many σ above (or below) both neighbours is a
    /// spike.
    pub spike_threshold: f64,
    /// Longest slip looked for, samples.
    pub max_slip_samples: usize,
    /// Most plateau samples averaged on each side of a step. Longer
    /// windows see smaller steps but also more drift.
    pub max_window_samples: usize,
    /// Fewest plateau samples an event needs on each side.
    pub min_plateau_samples: usize,
    /// The least noise σ assumed, m (`None`: round-off only). A signal
    /// with less noise than its instrument (a simulation read by the chain
    /// of the recording it is compared with) is searched as that
    /// instrument would see it: without a floor every bend of a noise-free
    /// curve is a step of many standard errors, and a smooth slide is cut
    /// into thousands of "slips", each fitted.
    pub noise_floor_m: Option<f64>,
}

impl Default for SlipSettings {
    fn default() -> SlipSettings {
        SlipSettings {
            threshold: 5.0,
            spike_threshold: 6.0,
            max_slip_samples: 256,
            max_window_samples: 512,
            min_plateau_samples: 8,
            noise_floor_m: None,
        }
    }
}

/// Direction of a slip in the project's convention, v_rel = belt − ẋ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SlipDirection {
    /// v_rel > 0 during the slip: s = x − v_s·t decreases.
    Positive,
    /// v_rel < 0 during the slip: s increases (the block overtakes the
    /// surface; for a puller dragging the block forward this is every slip).
    Negative,
}

impl SlipDirection {
    /// The per-sample phase of a slip in this direction.
    pub fn phase(self) -> Phase {
        match self {
            SlipDirection::Positive => Phase::SlipPositive,
            SlipDirection::Negative => Phase::SlipNegative,
        }
    }

    /// The direction in the model's terms.
    pub fn direction(self) -> Direction {
        match self {
            SlipDirection::Positive => Direction::Positive,
            SlipDirection::Negative => Direction::Negative,
        }
    }
}

/// One slip.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SlipEvent {
    /// First slip sample.
    pub start: usize,
    /// One past the last slip sample (`end > start`).
    pub end: usize,
    pub direction: SlipDirection,
    /// The slip's displacement relative to the surface,
    /// `level_after_m − level_before_m`, m (the jump of x itself is this
    /// plus v_s·(end − start)·dt).
    pub jump_m: f64,
    /// Means of s = x − v_s·i·dt (i the sample index) over the plateaus
    /// before and after, m.
    pub level_before_m: f64,
    pub level_after_m: f64,
    /// Plateau samples each level averages.
    pub plateau_before: usize,
    pub plateau_after: usize,
    /// |jump| in standard errors of the difference of the levels.
    pub score: f64,
}

impl SlipEvent {
    /// Number of slip samples.
    pub fn duration(&self) -> usize {
        self.end - self.start
    }

    pub fn samples(&self) -> Range<usize> {
        self.start..self.end
    }
}

/// What the recording shows.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Verdict {
    /// Plateaus that move with the belt, separated by slips.
    StickSlip,
    /// x follows the belt for the whole recording and nothing slips.
    Stuck { reason: String },
    /// The block moves but never sticks: x does not follow the belt, yet it
    /// steps or fluctuates beyond its white noise.
    SteadySliding { reason: String },
    /// Nothing moved: x is still and its fluctuations are white noise.
    NoMotion { reason: String },
}

impl Verdict {
    /// Why, for every verdict but stick-slip.
    pub fn reason(&self) -> Option<&str> {
        match self {
            Verdict::StickSlip => None,
            Verdict::Stuck { reason }
            | Verdict::SteadySliding { reason }
            | Verdict::NoMotion { reason } => Some(reason),
        }
    }
}

/// The slips of a recording and what was learnt on the way.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Slips {
    /// In time order; empty unless the verdict is stick-slip.
    pub events: Vec<SlipEvent>,
    /// The velocity of x while sticking (the common plateau slope), m/s,
    /// and its standard error. Without plateaus: the slope of the whole
    /// recording.
    pub stick_velocity_m_per_s: f64,
    pub stick_velocity_sd_m_per_s: f64,
    /// Displacement noise σ, m (white part, from first differences).
    pub sigma_m: f64,
    /// Samples replaced as spikes, increasing.
    pub spike_samples: Vec<usize>,
    /// Largest ratio of the variance of x's block means to its white-noise
    /// value (Hadamard variance, blocks of 4–256 samples): 1 for white
    /// noise, large for oscillation or sliding-friction fluctuation.
    pub fluctuation_ratio: f64,
    pub verdict: Verdict,
    pub dt_s: f64,
}

/// A slip moves the block by at least this many standard deviations of
/// one sample's noise: a step the raw samples show. The detector finds
/// steps far below it between long plateaus (their means' errors shrink
/// with √n), which a smooth drift offers too (see
/// [`crate::identify::regime`]).
pub const RESOLVED_SLIP: f64 = 5.0;

impl Slips {
    /// The events whose jump is at least `k` σ of one sample.
    pub fn resolved(&self, k: f64) -> impl Iterator<Item = &SlipEvent> {
        self.events
            .iter()
            .filter(move |e| e.jump_m.abs() >= k * self.sigma_m)
    }

    pub fn spikes_rejected(&self) -> usize {
        self.spike_samples.len()
    }

    /// The per-sample phase of a recording of `len` samples.
    pub fn phases(&self, len: usize) -> Vec<Phase> {
        let mut m = vec![Phase::Stick; len];
        for e in &self.events {
            for v in &mut m[e.start.min(len)..e.end.min(len)] {
                *v = e.direction.phase();
            }
        }
        m
    }
}

/// The samples of `event` that a back-solved friction fit may use when the
/// conditioning filter smears every transition over `smear_samples` on
/// each side.
///
/// With d = the event's duration, `guard = min(smear + ⌈d/10⌉, ⌊d/3⌋)`
/// samples are dropped at each end: the smear (the filtered force there
/// mixes stick and slip) plus a tenth of the slip, where the velocity is
/// near zero and the force is neither static nor kinetic. The guard never
/// exceeds a third of the slip on each side, so the range is never empty:
/// at least the middle third of a short slip (d − 2⌊d/3⌋ ≥ 1 samples)
/// remains, and a one- or two-sample slip is kept whole.
pub fn fit_range(event: &SlipEvent, smear_samples: usize) -> Range<usize> {
    let d = event.duration();
    let guard = (smear_samples.saturating_add(d.div_ceil(10))).min(d / 3);
    event.start + guard..event.end - guard
}

/// Finds the slips of `x` (m relative to the puller, spacing `dt_s`);
/// `belt_m_per_s` is the nominal signed belt speed in the puller's frame,
/// the velocity of x while the block sticks. See the module documentation
/// for the method and the detection rule.
///
/// # Errors
/// [`SlipError::TooShort`] for fewer than [`MIN_SAMPLES`] samples,
/// [`SlipError::NonFinite`] naming the first non-finite sample,
/// [`SlipError::Invalid`] naming a bad `dt_s`, `belt_m_per_s` or setting.
pub fn detect_slips(
    x: &[f64],
    dt_s: f64,
    belt_m_per_s: f64,
    settings: &SlipSettings,
) -> Result<Slips, SlipError> {
    check(x, dt_s, belt_m_per_s, settings)?;
    let n = x.len();
    let scale = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    // Round-off floor: a noise-free signal still has a σ to divide by;
    // the instrument's, when the settings give one.
    let floor = (1e-12 * scale.max(f64::MIN_POSITIVE)).max(settings.noise_floor_m.unwrap_or(0.0));

    let nominal_s: Vec<f64> = (0..n)
        .map(|i| x[i] - belt_m_per_s * dt_s * i as f64)
        .collect();
    let sigma0 = (robust_sd(&differences(&nominal_s)) / 2f64.sqrt()).max(floor);
    let spikes = find_spikes(&nominal_s, settings.spike_threshold * sigma0);
    let xc = interpolate_over(x, &spikes);
    let spike_samples: Vec<usize> = (0..n).filter(|&i| spikes[i]).collect();

    let Staircase {
        events,
        sigma,
        kappa,
        v,
        v_sd,
    } = staircase(&xc, &spikes, dt_s, belt_m_per_s, settings, floor);
    // Levels and scores with the final stick velocity.
    let s = relative(&xc, v, dt_s);
    let noise = Noise { sigma, kappa };
    let bounds: Vec<(usize, usize)> = events.iter().map(|e| (e.start, e.end)).collect();
    let events = prune(&s, bounds, &noise, settings);
    let fluctuation_ratio = hadamard_ratio(&s, sigma);

    let verdict = verdict(
        &events,
        v,
        v_sd,
        belt_m_per_s,
        sigma,
        fluctuation_ratio,
        settings,
    );
    let events = if verdict == Verdict::StickSlip {
        events.iter().map(slip_event).collect()
    } else {
        Vec::new()
    };
    Ok(Slips {
        events,
        stick_velocity_m_per_s: v,
        stick_velocity_sd_m_per_s: v_sd,
        sigma_m: sigma,
        spike_samples,
        fluctuation_ratio,
        verdict,
        dt_s,
    })
}

/// The staircase's events as last detected, with the noise (σ and the
/// windows' inflation κ) and the stick velocity (and its standard error)
/// they were found with and give.
struct Staircase {
    events: Vec<Scored>,
    sigma: f64,
    kappa: Vec<f64>,
    v: f64,
    v_sd: f64,
}

/// Detects the staircase's steps in the despiked displacement `xc` (its
/// `spikes` marked) and fits the stick velocity to its plateaus, from the
/// belt speed, until the velocity the events were found with is the one
/// they give (at most [`MAX_ITERATIONS`] passes); `floor` bounds σ below.
fn staircase(
    xc: &[f64],
    spikes: &[bool],
    dt_s: f64,
    belt_m_per_s: f64,
    settings: &SlipSettings,
    floor: f64,
) -> Staircase {
    let n = xc.len();
    let mut sigma = (robust_sd(&differences(xc)) / 2f64.sqrt()).max(floor);
    let mut kappa = vec![1.0; log2_floor(settings.max_window_samples) + 1];
    let mut v = belt_m_per_s;
    let mut v_sd = f64::INFINITY;
    let mut events: Vec<Scored> = Vec::new();
    let mut typical = None;
    for iteration in 0..MAX_ITERATIONS {
        let s = relative(xc, v, dt_s);
        let noise = Noise {
            sigma,
            kappa: kappa.clone(),
        };
        // Where s steps at nearly every position it has no plateau at
        // this velocity (x slides past it): there is no staircase to cut,
        // and cutting one would localise a "slip" at every few samples.
        // The velocity fit below then starts from the data alone.
        let found = if step_density(&s, &noise, settings) > NO_PLATEAU_DENSITY {
            Vec::new()
        } else {
            detect(&s, &noise, settings, typical)
        };
        events = prune(&s, found, &noise, settings);
        typical = typical_duration(&events, sigma);
        let bounds: Vec<(usize, usize)> = events.iter().map(|e| (e.start, e.end)).collect();
        let plateaus = plateaus(n, &bounds);
        let (v_new, sd_new) =
            fit_stick_velocity(xc, &events, &noise, settings.min_plateau_samples, dt_s, v);
        sigma = plateau_sigma(xc, &plateaus, spikes).max(floor);
        let s_new = relative(xc, v_new, dt_s);
        kappa = inflation(&s_new, &plateaus, sigma, settings.max_window_samples);
        // Settled when the velocity the events were found with is the one
        // they give (to a tenth of its standard error): another detection
        // would find the same events up to the noise of their bounds. The
        // first pass is never final: it ran without the measured κ.
        let settled = iteration > 0 && (v_new - v).abs() <= 0.1 * sd_new;
        v = v_new;
        v_sd = sd_new;
        if settled {
            break;
        }
    }
    Staircase {
        events,
        sigma,
        kappa,
        v,
        v_sd,
    }
}

/// A scored step of the staircase as a slip event (a step up is a slip
/// in the negative direction).
fn slip_event(e: &Scored) -> SlipEvent {
    SlipEvent {
        start: e.start,
        end: e.end,
        direction: if e.jump > 0.0 {
            SlipDirection::Negative
        } else {
            SlipDirection::Positive
        },
        jump_m: e.jump,
        level_before_m: e.before,
        level_after_m: e.after,
        plateau_before: e.n_before,
        plateau_after: e.n_after,
        score: e.score,
    }
}

const MAX_ITERATIONS: usize = 8;
/// Passes over all scales: a later pass sees the cuts of the earlier ones.
const MAX_SWEEPS: usize = 10;
/// Candidate slip durations, samples (g = 0: a step between two samples).
const GAPS: [usize; 17] = [
    0, 1, 2, 3, 4, 6, 8, 11, 16, 23, 32, 45, 64, 91, 128, 181, 256,
];
/// Slips whose jump is at least this many σ locate their own duration;
/// weaker ones are held to the typical duration within a factor 1.5.
const STRONG_SIGMAS: f64 = 20.0;
/// Slips whose jump is at least this many σ set the typical duration (the
/// median of many noisy durations is still sound).
const CLEAR_SIGMAS: f64 = 5.0;
/// Rounds of cutting and fitting in the stick-velocity fit.
const VELOCITY_ITERATIONS: usize = 40;
/// Events this strong bound the plateaus of the stick-velocity fit.
const VELOCITY_BOUND_SCORE: f64 = 20.0;
/// Steps this large (in standard errors) left inside a plateau are cut out
/// of the stick-velocity fit.
const HIDDEN_STEP_Z: f64 = 3.0;
/// Residuals beyond this many σ are set to the fit and the fit repeated.
const REFIT_SIGMAS: f64 = 6.0;
/// x follows the belt when its plateau velocity lies within this fraction
/// of the nominal belt speed.
const FOLLOW_TOLERANCE: f64 = 0.3;
/// The share of positions stepping at the shortest window above which s
/// has no plateau: a staircase steps only within a window of its slips,
/// so only sticks shorter than a tenth of the cycle come near it.
const NO_PLATEAU_DENSITY: f64 = 0.9;
/// The fluctuation ratio above which x is taken to move.
pub(crate) const FLUCTUATION_LIMIT: f64 = 4.0;

fn check(x: &[f64], dt_s: f64, belt: f64, settings: &SlipSettings) -> Result<(), SlipError> {
    if x.len() < MIN_SAMPLES {
        return Err(SlipError::TooShort {
            len: x.len(),
            min: MIN_SAMPLES,
        });
    }
    if let Some(index) = x.iter().position(|v| !v.is_finite()) {
        return Err(SlipError::NonFinite {
            index,
            value: x[index],
        });
    }
    let invalid = |field: &'static str, value: String, expected: &'static str| {
        Err(SlipError::Invalid {
            field,
            value,
            expected,
        })
    };
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return invalid("dt_s", dt_s.to_string(), "a finite sample spacing > 0 s");
    }
    if !belt.is_finite() {
        return invalid("belt_m_per_s", belt.to_string(), "a finite speed");
    }
    let s = settings;
    if !(s.threshold.is_finite() && s.threshold > 0.0) {
        return invalid("threshold", s.threshold.to_string(), "a finite number > 0");
    }
    if !(s.spike_threshold.is_finite() && s.spike_threshold > 0.0) {
        return invalid(
            "spike_threshold",
            s.spike_threshold.to_string(),
            "a finite number > 0",
        );
    }
    if s.max_slip_samples == 0 {
        return invalid("max_slip_samples", "0".into(), "at least 1");
    }
    if s.min_plateau_samples == 0 {
        return invalid("min_plateau_samples", "0".into(), "at least 1");
    }
    if s.max_window_samples < s.min_plateau_samples.max(2) {
        return invalid(
            "max_window_samples",
            s.max_window_samples.to_string(),
            "at least 2 and at least min_plateau_samples",
        );
    }
    if let Some(f) = s.noise_floor_m {
        if !(f.is_finite() && f >= 0.0) {
            return invalid("noise_floor_m", f.to_string(), "a finite σ ≥ 0 m");
        }
    }
    Ok(())
}
// ---------------------------------------------------------------------------
// Verdict

fn verdict(
    events: &[Scored],
    v: f64,
    v_sd: f64,
    belt: f64,
    sigma: f64,
    ratio: f64,
    settings: &SlipSettings,
) -> Verdict {
    let follows = belt != 0.0 && (v - belt).abs() <= FOLLOW_TOLERANCE * belt.abs();
    let still = if belt != 0.0 {
        v.abs() <= 0.1 * belt.abs()
    } else {
        v.abs() <= 3.0 * v_sd
    };
    let speeds = format!(
        "x moves at {v:.4e} ± {v_sd:.1e} m/s where the nominal belt speed is {belt:.4e} m/s"
    );
    let rule = format!(
        "{} σ of the plateau means (σ = {sigma:.3e} m)",
        settings.threshold
    );
    if follows && !events.is_empty() {
        return Verdict::StickSlip;
    }
    if follows {
        return Verdict::Stuck {
            reason: format!(
                "{speeds}: it follows the belt for the whole recording and no step exceeds {rule}, so the block sticks throughout"
            ),
        };
    }
    let fluctuates = ratio > FLUCTUATION_LIMIT;
    if still && events.is_empty() && !fluctuates {
        return Verdict::NoMotion {
            reason: format!(
                "{speeds}: x is still, no step exceeds {rule} and its fluctuations are white noise (block-mean variance at most {ratio:.1} times the white-noise value, limit {FLUCTUATION_LIMIT}), so nothing moved; from x alone a block sliding with perfectly steady friction would look the same"
            ),
        };
    }
    let evidence = if !events.is_empty() {
        format!(
            "{} level change(s) above {rule} with no plateau moving with the belt between them",
            events.len()
        )
    } else if fluctuates {
        format!(
            "fluctuations beyond white noise (block-mean variance {ratio:.1} times the white-noise value, limit {FLUCTUATION_LIMIT})"
        )
    } else {
        "a steady drift that is neither still nor the belt's".to_string()
    };
    Verdict::SteadySliding {
        reason: format!(
            "{speeds}: it never follows the belt, so the block does not stick, yet it shows {evidence}: the block slides without sticking"
        ),
    }
}

#[cfg(test)]
mod tests;
