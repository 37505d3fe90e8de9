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
pub(crate) use crate::util::interpolate_over;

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

impl Slips {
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

    let mut sigma = (robust_sd(&differences(&xc)) / 2f64.sqrt()).max(floor);
    let mut kappa = vec![1.0; log2_floor(settings.max_window_samples) + 1];
    let mut v = belt_m_per_s;
    let mut v_sd = f64::INFINITY;
    let mut events: Vec<Scored> = Vec::new();
    let mut typical = None;
    for iteration in 0..MAX_ITERATIONS {
        let s = relative(&xc, v, dt_s);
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
            fit_stick_velocity(&xc, &events, &noise, settings.min_plateau_samples, dt_s, v);
        sigma = plateau_sigma(&xc, &plateaus, &spikes).max(floor);
        let s_new = relative(&xc, v_new, dt_s);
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
        events
            .iter()
            .map(|e| SlipEvent {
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
            })
            .collect()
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
const FLUCTUATION_LIMIT: f64 = 4.0;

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
// Robust statistics

fn median_of(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

/// Standard deviation of N(0, 1) clipped at ±4: √(1 − 8·φ(4)/(2Φ(4) − 1)).
const CLIPPED_SD_AT_4: f64 = 0.999_465;

/// Robust standard deviation: 1.4826·MAD to start (the mean absolute
/// deviation when more than half the values coincide, as on quantised
/// signals), then the standard deviation of the values within 4 of them,
/// corrected for the clipping, to convergence. Smooth in the data, unlike
/// the MAD of quantised values.
fn robust_sd(values: &[f64]) -> f64 {
    if values.len() < 2 {
        return 0.0;
    }
    let mut v = values.to_vec();
    let med = median_of(&mut v);
    let mut dev: Vec<f64> = values.iter().map(|x| (x - med).abs()).collect();
    let mut sd = MAD_TO_SIGMA * median_of(&mut dev);
    if sd == 0.0 {
        sd = dev.iter().sum::<f64>() / dev.len() as f64 * (PI / 2.0).sqrt();
    }
    if sd == 0.0 {
        return 0.0;
    }
    let mut centre = med;
    for _ in 0..20 {
        let (mut k, mut sum, mut sum2) = (0usize, 0.0, 0.0);
        for &x in values {
            let d = x - centre;
            if d.abs() <= 4.0 * sd {
                k += 1;
                sum += d;
                sum2 += d * d;
            }
        }
        if k < 2 {
            break;
        }
        let m = sum / k as f64;
        let next = (sum2 / k as f64 - m * m).max(0.0).sqrt() / CLIPPED_SD_AT_4;
        centre += m;
        let done = (next - sd).abs() <= 1e-9 * sd;
        sd = next;
        if done || sd == 0.0 {
            break;
        }
    }
    sd
}

fn differences(x: &[f64]) -> Vec<f64> {
    x.windows(2).map(|w| w[1] - w[0]).collect()
}

fn log2_floor(w: usize) -> usize {
    (usize::BITS - 1 - w.max(1).leading_zeros()) as usize
}

fn relative(x: &[f64], v: f64, dt: f64) -> Vec<f64> {
    x.iter()
        .enumerate()
        .map(|(i, &xi)| xi - v * dt * i as f64)
        .collect()
}

// ---------------------------------------------------------------------------
// Spikes

/// Marks one- and two-sample excursions that stand more than `limit` above
/// both neighbours or below both.
fn find_spikes(s: &[f64], limit: f64) -> Vec<bool> {
    let n = s.len();
    let mut spike = vec![false; n];
    for i in 1..n - 1 {
        let (l, c, r) = (s[i - 1], s[i], s[i + 1]);
        if c - l.max(r) > limit || l.min(r) - c > limit {
            spike[i] = true;
        }
    }
    // Pairs: both samples beyond both neighbours by half the limit (so that
    // a lone spike does not drag a neighbour in), and the pair's mean beyond
    // the neighbours' by the limit (that difference has the standard
    // deviation σ in white noise).
    for i in 1..n.saturating_sub(2) {
        let (l, a, b, r) = (s[i - 1], s[i], s[i + 1], s[i + 2]);
        let excess = 0.5 * (a + b) - 0.5 * (l + r);
        let above = a.min(b) - l.max(r) > 0.5 * limit;
        let below = l.min(r) - a.max(b) > 0.5 * limit;
        if (above || below) && excess.abs() > limit {
            spike[i] = true;
            spike[i + 1] = true;
        }
    }
    // The ends have one neighbour: judge them against the next two, which
    // must agree with each other.
    for (i, a, b) in [(0, 1, 2), (n - 1, n - 2, n - 3)] {
        let (c, p, q) = (s[i], s[a], s[b]);
        if (p - q).abs() < limit && (c - p.max(q) > limit || p.min(q) - c > limit) {
            spike[i] = true;
        }
    }
    spike
}

// ---------------------------------------------------------------------------
// The noise model of the step statistic

struct Noise {
    sigma: f64,
    /// κ for windows of 2^k … 2^(k+1) − 1 samples.
    kappa: Vec<f64>,
}

impl Noise {
    /// Standard error of the difference of a `wl`- and a `wr`-sample mean.
    fn se(&self, wl: usize, wr: usize) -> f64 {
        let k = log2_floor(wl.min(wr)).min(self.kappa.len() - 1);
        self.sigma * self.kappa[k] * (1.0 / wl as f64 + 1.0 / wr as f64).sqrt()
    }
}

/// Prefix sums of `s` minus a reference level (for precision).
struct Prefix {
    sum: Vec<f64>,
    reference: f64,
}

impl Prefix {
    fn new(s: &[f64]) -> Prefix {
        let mut sum = Vec::with_capacity(s.len() + 1);
        let mut acc = 0.0;
        sum.push(0.0);
        let reference = s[0];
        for &v in s {
            acc += v - reference;
            sum.push(acc);
        }
        Prefix { sum, reference }
    }

    fn len(&self) -> usize {
        self.sum.len() - 1
    }

    /// Mean of `lo..hi` less the reference level.
    fn mean(&self, lo: usize, hi: usize) -> f64 {
        (self.sum[hi] - self.sum[lo]) / (hi - lo) as f64
    }
}

// ---------------------------------------------------------------------------
// Detection

#[derive(Debug, Clone, Copy)]
struct Candidate {
    z: f64,
    a: usize,
    g: usize,
    wl: usize,
    wr: usize,
}

/// The windows searched: 2, 4, … up to the cap, the cap included.
fn window_scales(settings: &SlipSettings) -> Vec<usize> {
    let cap = settings.max_window_samples;
    let mut w = Vec::new();
    let mut k = 2;
    while k < cap {
        if k >= settings.min_plateau_samples {
            w.push(k);
        }
        k *= 2;
    }
    w.push(cap);
    w
}

/// The share of positions at which s steps by the detection threshold
/// between the adjacent windows of the shortest scale (no gap): near 1
/// where s has no plateau at all, about (slip + two windows)/cycle on a
/// staircase.
fn step_density(s: &[f64], noise: &Noise, settings: &SlipSettings) -> f64 {
    let w = window_scales(settings)[0];
    let n = s.len();
    if n < 2 * w + 1 {
        return 0.0;
    }
    let prefix = Prefix::new(s);
    let limit = settings.threshold * noise.se(w, w);
    let stepping = (w..=n - w)
        .filter(|&a| (prefix.mean(a, a + w) - prefix.mean(a - w, a)).abs() >= limit)
        .count();
    stepping as f64 / (n - 2 * w + 1) as f64
}

/// Segments of plateau between sorted events.
fn segments(n: usize, events: &[(usize, usize)]) -> Vec<(usize, usize)> {
    let mut out = Vec::with_capacity(events.len() + 1);
    let mut lo = 0;
    for &(s, e) in events {
        out.push((lo, s));
        lo = e;
    }
    out.push((lo, n));
    out
}

/// Plateaus for slope and noise estimates: the segments, each shrunk by
/// one sample next to an event (whose bounds are known to about a sample).
fn plateaus(n: usize, events: &[(usize, usize)]) -> Vec<(usize, usize)> {
    segments(n, events)
        .into_iter()
        .map(|(lo, hi)| {
            let lo = if lo > 0 { lo + 1 } else { lo };
            let hi = if hi < n { hi.saturating_sub(1) } else { hi };
            (lo, hi.max(lo))
        })
        .collect()
}

/// The duration of the clear slips (|jump| ≥ [`CLEAR_SIGMAS`]·σ; at
/// least three of them): their median, in samples.
fn typical_duration(events: &[Scored], sigma: f64) -> Option<usize> {
    let mut d: Vec<usize> = events
        .iter()
        .filter(|e| e.jump.abs() >= CLEAR_SIGMAS * sigma)
        .map(|e| e.end - e.start)
        .collect();
    if d.len() < 3 {
        return None;
    }
    let mid = d.len() / 2;
    Some(*d.select_nth_unstable(mid).1)
}

fn detect(
    s: &[f64],
    noise: &Noise,
    settings: &SlipSettings,
    typical: Option<usize>,
) -> Vec<(usize, usize)> {
    let n = s.len();
    let prefix = Prefix::new(s);
    let minp = settings.min_plateau_samples;
    // Slips are fast compared with sticks and last about as long as each
    // other: once the strong ones are known, a candidate longer than three
    // of them is a slow drift, not a slip (a strong slow slip is still
    // found at a short gap and located in full).
    let longest_gap = typical.map_or(settings.max_slip_samples, |d| {
        (3 * d).max(8).min(settings.max_slip_samples)
    });
    let gaps: Vec<usize> = GAPS.iter().copied().filter(|&g| g <= longest_gap).collect();
    let windows = window_scales(settings);
    let mut events: Vec<(usize, usize)> = Vec::new();
    let mut core_mark = vec![0u32; n];
    let mut span_mark = vec![0u32; n];
    let mut stamp = 0u32;
    let mut failed: std::collections::HashSet<(usize, usize, usize, usize)> =
        std::collections::HashSet::new();
    for _sweep in 0..MAX_SWEEPS {
        let mut found_in_sweep = 0;
        for &g in &gaps {
            for (wi, &w) in windows.iter().enumerate() {
                let previous_w = if wi == 0 { 0 } else { windows[wi - 1] };
                let mut dirty = segments(n, &events);
                loop {
                    let mut candidates = Vec::new();
                    for &(lo, hi) in &dirty {
                        scan(
                            &prefix,
                            lo,
                            hi,
                            g,
                            w,
                            previous_w,
                            minp,
                            noise,
                            settings,
                            &mut candidates,
                        );
                    }
                    if candidates.is_empty() {
                        break;
                    }
                    candidates.sort_by(|a, b| b.z.abs().total_cmp(&a.z.abs()));
                    stamp += 1;
                    let mut new_events: Vec<(usize, usize)> = Vec::new();
                    for c in &candidates {
                        let core = c.a..c.a + g.max(1);
                        let span = c.a - c.wl..c.a + g + c.wr;
                        if core.clone().any(|i| span_mark[i] == stamp)
                            || span.clone().any(|i| core_mark[i] == stamp)
                        {
                            continue;
                        }
                        let segment = segment_of(&events, n, c.a);
                        let c = &narrowed(&prefix, c, segment, minp);
                        // The fit may not reach into what this round has
                        // already taken.
                        let reach = 4 * settings.max_slip_samples + 512;
                        let left = (segment.0.max(c.a.saturating_sub(reach))..c.a)
                            .rev()
                            .find(|&i| core_mark[i] == stamp)
                            .map_or(segment.0, |i| i + 1);
                        let right = (c.a + c.g..segment.1.min(c.a + c.g + reach))
                            .find(|&i| core_mark[i] == stamp)
                            .unwrap_or(segment.1);
                        let segment = (left, right);
                        // A candidate whose fit failed in this segment fails
                        // again: do not pay for it twice.
                        let key = (c.a, c.g, segment.0, segment.1);
                        if failed.contains(&key) {
                            continue;
                        }
                        let Some(ev) = localise(s, segment, c, noise.sigma, settings, typical)
                        else {
                            failed.insert(key);
                            continue;
                        };

                        // The event and the windows that found it are
                        // taken for this round.
                        core_mark[core.start.min(ev.0)..core.end.max(ev.1)].fill(stamp);
                        span_mark[span.start.min(ev.0)..span.end.max(ev.1)].fill(stamp);
                        new_events.push(ev);
                    }
                    if new_events.is_empty() {
                        break;
                    }
                    found_in_sweep += new_events.len();
                    events.extend(new_events.iter().copied());
                    events.sort_unstable();
                    // Only the segments next to new events changed.
                    dirty = segments(n, &events)
                        .into_iter()
                        .filter(|&(lo, hi)| new_events.iter().any(|&(a, b)| hi == a || lo == b))
                        .collect();
                }
            }
        }
        if found_in_sweep == 0 {
            break;
        }
    }
    events
}

/// The candidate moved to the CUSUM maximum of its span widened by its
/// windows on either side: the two-sample statistic with every sample of
/// that stretch on either side of the gap.
/// With fixed windows the statistic can peak between two steps that both
/// reach into the windows; the CUSUM maximum of a piecewise-constant signal
/// lies at one of its steps (Venkatraman, 1992; the narrowest-over-threshold
/// idea of Baranowski, Chen & Fryzlewicz, JRSS-B 2019).
fn narrowed(
    prefix: &Prefix,
    c: &Candidate,
    (seg_lo, seg_hi): (usize, usize),
    minp: usize,
) -> Candidate {
    // The span and as much again on either side (within the segment): a
    // weak step just outside the windows that found it is still caught.
    let lo = seg_lo.max(c.a.saturating_sub(2 * c.wl));
    let hi = seg_hi.min(c.a + c.g + 2 * c.wr);
    let mut best = *c;
    let mut best_z = 0.0;
    for a in lo + minp..=hi - minp - c.g {
        let (nl, nr) = ((a - lo) as f64, (hi - a - c.g) as f64);
        let d = prefix.mean(a + c.g, hi) - prefix.mean(lo, a);
        let z = d * c.z.signum() / (1.0 / nl + 1.0 / nr).sqrt();
        if z > best_z {
            best_z = z;
            best = Candidate {
                a,
                wl: a - lo,
                wr: hi - a - c.g,
                ..*c
            };
        }
    }
    best
}

/// The segment of plateau holding sample `i`.
fn segment_of(events: &[(usize, usize)], n: usize, i: usize) -> (usize, usize) {
    let k = events.partition_point(|&(s, _)| s <= i);
    let lo = if k == 0 { 0 } else { events[k - 1].1 };
    let hi = if k < events.len() { events[k].0 } else { n };
    (lo, hi)
}

/// Step statistics at gap `g` and window `w` for every position of the
/// segment `lo..hi`; those at or above the threshold go to `out`. Positions
/// whose windows the previous (shorter) window already covered whole are
/// skipped: their statistic is the same.
#[allow(clippy::too_many_arguments)]
fn scan(
    prefix: &Prefix,
    lo: usize,
    hi: usize,
    g: usize,
    w: usize,
    previous_w: usize,
    minp: usize,
    noise: &Noise,
    settings: &SlipSettings,
    out: &mut Vec<Candidate>,
) {
    if hi < lo + 2 * minp + g {
        return;
    }
    let p = &prefix.sum;
    // Full windows on both sides: one standard error for all.
    let full_limit = settings.threshold * noise.se(w, w) * w as f64;
    for a in lo + minp..=hi - minp - g {
        let (left, right) = (a - lo, hi - a - g);
        if previous_w >= left && previous_w >= right {
            continue;
        }
        let (wl, wr) = (w.min(left), w.min(right));
        if wl == w && wr == w {
            // (Σ right − Σ left) against threshold·se·w, no division.
            let d = (p[a + g + w] - p[a + g]) - (p[a] - p[a - w]);
            if d.abs() >= full_limit {
                let z = d / (w as f64 * noise.se(w, w));
                out.push(Candidate { z, a, g, wl, wr });
            }
            continue;
        }
        let d = prefix.mean(a + g, a + g + wr) - prefix.mean(a - wl, a);
        let z = d / noise.se(wl, wr);
        if z.abs() >= settings.threshold {
            out.push(Candidate { z, a, g, wl, wr });
        }
    }
}

// ---------------------------------------------------------------------------
// Location: plateau, raised-cosine transition, plateau

#[derive(Debug, Clone, Copy)]
struct Fit {
    t0: f64,
    t1: f64,
    level: f64,
    jump: f64,
    sse: f64,
}

fn raised_cosine(t: f64, t0: f64, t1: f64) -> f64 {
    if t <= t0 {
        0.0
    } else if t >= t1 {
        1.0
    } else {
        0.5 * (1.0 - (PI * (t - t0) / (t1 - t0)).cos())
    }
}

/// Least-squares plateau–transition–plateau fit of `y` for onset `t0` and
/// arrest `t1` (local sample units); prefix sums `p`, `p2` of y and y².
fn transition_sse(y: &[f64], p: &[f64], p2: &[f64], t0: f64, t1: f64) -> Fit {
    let len = y.len();
    let i0 = ((t0.floor() + 1.0).max(0.0) as usize).min(len);
    let i1 = (t1.ceil().max(0.0) as usize).clamp(i0, len);
    let (mut sf, mut sff, mut sfy) = (0.0, 0.0, 0.0);
    if i1 > i0 {
        // cos(π(i − t0)/(t1 − t0)) for consecutive i by rotation: one cos
        // and sin per fit, not one per sample.
        let step = PI / (t1 - t0);
        let (cs, ss) = (step.cos(), step.sin());
        let phase = step * (i0 as f64 - t0);
        let (mut c, mut sn) = (phase.cos(), phase.sin());
        for &yi in &y[i0..i1] {
            let f = 0.5 * (1.0 - c);
            sf += f;
            sff += f * f;
            sfy += f * yi;
            (c, sn) = (c * cs - sn * ss, sn * cs + c * ss);
        }
    }
    let n_right = (len - i1) as f64;
    let sum_right = p[len] - p[i1];
    let n = len as f64;
    let sf = sf + n_right;
    let sff = sff + n_right;
    let sfy = sfy + sum_right;
    let (sy, syy) = (p[len], p2[len]);
    let det = n * sff - sf * sf;
    if det <= 1e-12 * n * n {
        return Fit {
            t0,
            t1,
            level: sy / n,
            jump: 0.0,
            sse: f64::INFINITY,
        };
    }
    let level = (sff * sy - sf * sfy) / det;
    let jump = (n * sfy - sf * sy) / det;
    Fit {
        t0,
        t1,
        level,
        jump,
        sse: syy - level * sy - jump * sfy,
    }
}

/// The best fit with t0, t1 in `[b0, b1]`, `shortest` ≤ t1 − t0 ≤
/// `longest`: a grid, then two finer grids about the best point.
fn fit_transition(y: &[f64], b0: f64, b1: f64, shortest: f64, longest: f64) -> Fit {
    let mut p = Vec::with_capacity(y.len() + 1);
    let mut p2 = Vec::with_capacity(y.len() + 1);
    let (mut a, mut a2) = (0.0, 0.0);
    p.push(0.0);
    p2.push(0.0);
    for &v in y {
        a += v;
        a2 += v * v;
        p.push(a);
        p2.push(a2);
    }
    let mut h = ((b1 - b0) / 24.0).max(0.25);
    let mut best = Fit {
        t0: b0,
        t1: b0,
        level: 0.0,
        jump: 0.0,
        sse: f64::INFINITY,
    };
    let (mut lo0, mut hi0, mut lo1, mut hi1) = (b0, b1, b0, b1);
    for _level in 0..3 {
        let mut t0 = lo0;
        while t0 <= hi0 + 1e-9 {
            let mut t1 = (t0 + shortest).max(lo1);
            let top = hi1.min(t0 + longest);
            while t1 <= top + 1e-9 {
                // The grid's round-off must not step past the bounds.
                let f = transition_sse(y, &p, &p2, t0.min(b1), t1.min(b1));
                if f.sse < best.sse {
                    best = f;
                }
                t1 += h;
            }
            t0 += h;
        }
        lo0 = (best.t0 - h).max(b0);
        hi0 = (best.t0 + h).min(b1);
        lo1 = (best.t1 - h).max(b0);
        hi1 = (best.t1 + h).min(b1);
        h /= 4.0;
    }
    best
}

/// Locates the slip of candidate `c` in the segment `lo..hi`: the samples
/// strictly between the fitted onset and arrest (at least one), leaving
/// `min_plateau_samples` of plateau on each side. `None` when the fit finds
/// no step in the candidate's direction.
fn localise(
    s: &[f64],
    (lo, hi): (usize, usize),
    c: &Candidate,
    sigma: f64,
    settings: &SlipSettings,
    typical: Option<usize>,
) -> Option<(usize, usize)> {
    let minp = settings.min_plateau_samples;
    let longest = settings.max_slip_samples as f64;
    let mut ext = (2 * c.g).clamp(16, settings.max_slip_samples.max(16));
    // The fit's plateaus end where they stop being plateaus.
    let (mut left, mut right) = (lo, hi);
    for _ in 0..64 {
        if c.a < left + minp || c.a + c.g + minp > right {
            return None;
        }
        // Onset at or after the last plateau sample left + minp − 1,
        // arrest at or before the first plateau sample after, right − minp.
        let (b0_min, b1_max) = ((left + minp - 1) as f64, (right - minp) as f64);
        let b0 = (c.a as f64 - 1.0 - ext as f64).max(b0_min);
        let b1 = ((c.a + c.g) as f64 + ext as f64).min(b1_max);
        // Enough plateau to pin the levels, not so much that the
        // neighbouring slips of short sticks fall into it.
        let pad = (ext / 2).clamp(16, 128);
        let f_lo = (b0.floor() as usize + 1).saturating_sub(pad).max(left);
        let f_hi = (b1.ceil() as usize + pad).min(right);
        if b1 < b0 || f_hi < f_lo + 2 {
            return None;
        }
        let mut y: Vec<f64> = s[f_lo..f_hi].to_vec();
        let reference = y[0];
        for v in &mut y {
            *v -= reference;
        }
        let (l0, l1) = (b0 - f_lo as f64, b1 - f_lo as f64);
        let mut fit = fit_transition(&y, l0, l1, 0.0, longest);
        // Outliers (spikes inside a fast slip stand above neither
        // neighbour and survive despiking): set them to the fit, refit.
        let mut changed = false;
        for (i, v) in y.iter_mut().enumerate() {
            let model = fit.level + fit.jump * raised_cosine(i as f64, fit.t0, fit.t1);
            if (*v - model).abs() > REFIT_SIGMAS * sigma {
                *v = model;
                changed = true;
            }
        }
        if changed {
            fit = fit_transition(&y, l0, l1, 0.0, longest);
        }
        // A weak slip cannot fix its own duration: hold it to that of the
        // strong ones, within a factor 1.5 (a spring–slider's slips last
        // about π/ω whatever their size).
        if let Some(d) = typical {
            if fit.jump.abs() < STRONG_SIGMAS * sigma {
                return localise_weak(s, (left, right), c, sigma, settings, d);
            }
        }
        let at_lo = fit.t0 <= l0 + 0.5 && b0 > b0_min;
        let at_hi = fit.t1 >= l1 - 0.5 && b1 < b1_max;
        if (at_lo || at_hi) && ext < settings.max_slip_samples {
            ext *= 2;
            continue;
        }
        match settle(&fit, c, &y, f_lo, (lo, hi), sigma, settings) {
            Settled::Slip(slip) => return slip,
            Settled::Left(at) => left = at,
            Settled::Right(at) => right = at,
        }
    }
    None
}

/// Locates a weak slip (jump below [`STRONG_SIGMAS`]·σ) of the typical
/// duration `d` (within a factor 1.5): the candidate's own CUSUM position
/// is the better guide, so the onset is sought within 2d of it, with long
/// plateaus (the levels of a weak step need many samples) and no widening.
fn localise_weak(
    s: &[f64],
    (lo, hi): (usize, usize),
    c: &Candidate,
    sigma: f64,
    settings: &SlipSettings,
    d: usize,
) -> Option<(usize, usize)> {
    let minp = settings.min_plateau_samples;
    let reach = 2 * d.max(2);
    let (mut left, mut right) = (lo, hi);
    for _ in 0..16 {
        if c.a < left + minp || c.a + c.g + minp > right {
            return None;
        }
        let (b0_min, b1_max) = ((left + minp - 1) as f64, (right - minp) as f64);
        let b0 = (c.a as f64 - 1.0 - reach as f64).max(b0_min);
        let b1 = ((c.a + c.g) as f64 + reach as f64).min(b1_max);
        let pad = (4 * d).clamp(64, 256);
        let f_lo = (b0.floor() as usize + 1).saturating_sub(pad).max(left);
        let f_hi = (b1.ceil() as usize + pad).min(right);
        if b1 < b0 || f_hi < f_lo + 2 {
            return None;
        }
        let reference = s[f_lo];
        let mut y: Vec<f64> = s[f_lo..f_hi].iter().map(|v| v - reference).collect();
        let (l0, l1) = (b0 - f_lo as f64, b1 - f_lo as f64);
        let dd = d as f64;
        let longest = (1.5 * dd).min(settings.max_slip_samples as f64);
        let mut fit = fit_transition(&y, l0, l1, dd / 1.5, longest);
        let mut changed = false;
        for (i, v) in y.iter_mut().enumerate() {
            let model = fit.level + fit.jump * raised_cosine(i as f64, fit.t0, fit.t1);
            if (*v - model).abs() > REFIT_SIGMAS * sigma {
                *v = model;
                changed = true;
            }
        }
        if changed {
            fit = fit_transition(&y, l0, l1, dd / 1.5, longest);
        }
        match settle(&fit, c, &y, f_lo, (lo, hi), sigma, settings) {
            Settled::Slip(slip) => return slip,
            Settled::Left(at) => left = at,
            Settled::Right(at) => right = at,
        }
    }
    None
}

/// What a fitted transition says of its region ([`localise`],
/// [`localise_weak`]).
enum Settled {
    /// The slip's samples, or none: the fit is not a step of the
    /// candidate's sign, or it ends too near the region's edges.
    Slip(Option<(usize, usize)>),
    /// A plateau of the fit holds a step of its own: it reaches into
    /// another slip (short sticks between long slips), so the region ends
    /// there (its new left or right end) and is fitted again.
    Left(usize),
    Right(usize),
}

/// The slip `fit` (of `y` = the region's samples from `f_lo`, levelled)
/// gives for candidate `c` in the region `(lo, hi)`.
fn settle(
    fit: &Fit,
    c: &Candidate,
    y: &[f64],
    f_lo: usize,
    (lo, hi): (usize, usize),
    sigma: f64,
    settings: &SlipSettings,
) -> Settled {
    let minp = settings.min_plateau_samples;
    if !fit.sse.is_finite() || fit.jump == 0.0 || fit.jump.signum() != c.z.signum() {
        return Settled::Slip(None);
    }
    let i0 = ((fit.t0.floor() + 1.0).max(0.0) as usize).min(y.len());
    let i1 = (fit.t1.ceil().max(0.0) as usize).clamp(i0 + 1, y.len());
    if let Some(k) = inner_step(&y[..i0], sigma, minp, settings.threshold) {
        return Settled::Left(f_lo + k);
    }
    if let Some(k) = inner_step(&y[i1..], sigma, minp, settings.threshold) {
        return Settled::Right(f_lo + i1 + k);
    }
    let (start, end) = (f_lo + i0, f_lo + i1);
    if start < lo + minp || end + minp > hi {
        return Settled::Slip(None);
    }
    Settled::Slip(Some((start, end)))
}

/// The CUSUM maximum of `y` (pieces of at least `minp` samples) if it is a
/// step of at least `threshold` white-noise standard errors: the index of
/// the first sample after it.
fn inner_step(y: &[f64], sigma: f64, minp: usize, threshold: f64) -> Option<usize> {
    let n = y.len();
    if n < 2 * minp || sigma <= 0.0 {
        return None;
    }
    let total: f64 = y.iter().sum();
    let mut head = y[..minp - 1].iter().sum::<f64>();
    let mut best = (0.0, 0);
    for a in minp..=n - minp {
        head += y[a - 1];
        let (nl, nr) = (a as f64, (n - a) as f64);
        let d = (total - head) / nr - head / nl;
        let z = d.abs() / (sigma * (1.0 / nl + 1.0 / nr).sqrt());
        if z > best.0 {
            best = (z, a);
        }
    }
    (best.0 >= threshold).then_some(best.1)
}

// ---------------------------------------------------------------------------
// Scores, pruning

#[derive(Debug, Clone, Copy)]
struct Scored {
    start: usize,
    end: usize,
    before: f64,
    after: f64,
    jump: f64,
    n_before: usize,
    n_after: usize,
    score: f64,
}

fn score(
    prefix: &Prefix,
    events: &[(usize, usize)],
    noise: &Noise,
    settings: &SlipSettings,
) -> Vec<Scored> {
    let n = prefix.len();
    let cap = settings.max_window_samples;
    let reference = prefix.reference;
    (0..events.len())
        .map(|k| {
            let (start, end) = events[k];
            let prev_end = if k == 0 { 0 } else { events[k - 1].1 };
            let next_start = if k + 1 < events.len() {
                events[k + 1].0
            } else {
                n
            };
            let lo = prev_end.max(start.saturating_sub(cap));
            let hi = next_start.min(end + cap);
            let (nb, na) = (start.saturating_sub(lo), hi.saturating_sub(end));
            if nb < settings.min_plateau_samples || na < settings.min_plateau_samples {
                return Scored {
                    start,
                    end,
                    before: f64::NAN,
                    after: f64::NAN,
                    jump: 0.0,
                    n_before: nb,
                    n_after: na,
                    score: 0.0,
                };
            }
            let before = prefix.mean(lo, start) + reference;
            let after = prefix.mean(end, hi) + reference;
            let jump = after - before;
            Scored {
                start,
                end,
                before,
                after,
                jump,
                n_before: nb,
                n_after: na,
                score: jump.abs() / noise.se(nb, na),
            }
        })
        .collect()
}

/// Removes the weakest event while any scores below the threshold; the
/// neighbours of a removed event are then judged with longer plateaus.
fn prune(
    s: &[f64],
    mut events: Vec<(usize, usize)>,
    noise: &Noise,
    settings: &SlipSettings,
) -> Vec<Scored> {
    let prefix = Prefix::new(s);
    loop {
        let scored = score(&prefix, &events, noise, settings);
        let weakest = scored
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.score.total_cmp(&b.1.score));
        match weakest {
            Some((k, e)) if e.score < settings.threshold => {
                events.remove(k);
            }
            _ => return scored,
        }
    }
}

// ---------------------------------------------------------------------------
// Stick velocity, noise, κ

/// The common slope of x over the plateaus, each with its own level, and
/// its standard error, in m/s. Plateaus of fewer than 3 samples are left
/// out; with no plateau left, the slope of the whole recording.
fn stick_velocity(x: &[f64], plateaus: &[(usize, usize)], dt: f64) -> (f64, f64) {
    let (mut stt, mut stx) = (0.0, 0.0);
    let mut parts = Vec::new();
    let mut count = 0usize;
    for &(lo, hi) in plateaus {
        if hi < lo + 3 {
            continue;
        }
        let m = (hi - lo) as f64;
        let tbar = (m - 1.0) / 2.0;
        let xbar = x[lo..hi].iter().sum::<f64>() / m;
        let (mut tt, mut tx, mut xx) = (0.0, 0.0, 0.0);
        for (j, &xi) in x[lo..hi].iter().enumerate() {
            let (dt_, dx) = (j as f64 - tbar, xi - xbar);
            tt += dt_ * dt_;
            tx += dt_ * dx;
            xx += dx * dx;
        }
        stt += tt;
        stx += tx;
        parts.push((tt, tx, xx));
        count += hi - lo;
    }
    if parts.is_empty() || stt == 0.0 {
        return stick_velocity(x, &[(0, x.len())], dt);
    }
    let b = stx / stt;
    let sse: f64 = parts
        .iter()
        .map(|&(tt, tx, xx)| (xx - 2.0 * b * tx + b * b * tt).max(0.0))
        .sum();
    let dof = count.saturating_sub(parts.len() + 1).max(1) as f64;
    let sd = (sse / dof / stt).sqrt();
    (b / dt, sd / dt)
}

/// Plateaus cut wherever they still hold a step of at least
/// [`HIDDEN_STEP_Z`] standard errors (binary segmentation by the CUSUM
/// maximum, pieces of at least `minp` samples; the standard errors carry
/// κ, so slow drift along a long plateau is not taken for a step). Every slip raises s, so a
/// slip missed inside a plateau, or part of a weak slip left at a plateau's
/// end by its uncertain location, would tilt that plateau's slope the same
/// way every time; cut out, it biases nothing.
fn split_hidden_steps(
    s: &[f64],
    plateaus: &[(usize, usize)],
    noise: &Noise,
    minp: usize,
) -> Vec<(usize, usize)> {
    let prefix = Prefix::new(s);
    let mut out = Vec::with_capacity(plateaus.len());
    let mut stack: Vec<(usize, usize)> = plateaus.iter().rev().copied().collect();
    while let Some((lo, hi)) = stack.pop() {
        let mut best = (0.0, 0);
        if hi >= lo + 2 * minp && noise.sigma > 0.0 {
            for a in lo + minp..=hi - minp {
                let d = prefix.mean(a, hi) - prefix.mean(lo, a);
                let z = d.abs() / noise.se(a - lo, hi - a);
                if z > best.0 {
                    best = (z, a);
                }
            }
        }
        if best.0 >= HIDDEN_STEP_Z {
            stack.push((best.1, hi));
            stack.push((lo, best.1));
        } else {
            out.push((lo, hi));
        }
    }
    out
}

/// The stick velocity and its standard error: the common slope of x over
/// the plateaus between the strong events (score ≥
/// [`VELOCITY_BOUND_SCORE`]), each shrunk by a sample next to them and cut
/// at every step it still holds ([`split_hidden_steps`]).
///
/// The cuts are found on s = x − v·t, and a plateau tilted by an error in v
/// is cut where the noise happens to continue the tilt most, which flattens
/// the pieces towards that v; so cutting and fitting alternate until v
/// stands still (cheap: no detection in this loop). Weak events do not
/// bound the plateaus for the same reason (excluding samples chosen on a
/// tilted s flattens it); the cuts take care of them.
fn fit_stick_velocity(
    x: &[f64],
    events: &[Scored],
    noise: &Noise,
    minp: usize,
    dt: f64,
    v_start: f64,
) -> (f64, f64) {
    let strong: Vec<(usize, usize)> = events
        .iter()
        .filter(|e| e.score >= VELOCITY_BOUND_SCORE)
        .map(|e| (e.start, e.end))
        .collect();
    let bounded = plateaus(x.len(), &strong);
    let mut v = v_start;
    let mut sd = f64::INFINITY;
    for _ in 0..VELOCITY_ITERATIONS {
        let s = relative(x, v, dt);
        let pieces = split_hidden_steps(&s, &bounded, noise, minp);
        let (v_new, sd_new) = stick_velocity(x, &pieces, dt);
        let done = (v_new - v).abs() <= 0.01 * sd_new;
        v = v_new;
        sd = sd_new;
        if done {
            break;
        }
    }
    (v, sd)
}

/// σ from the first differences inside plateaus, leaving out differences
/// that touch a despiked sample.
fn plateau_sigma(x: &[f64], plateaus: &[(usize, usize)], spikes: &[bool]) -> f64 {
    let mut d = Vec::new();
    for &(lo, hi) in plateaus {
        for i in lo..hi.saturating_sub(1) {
            if !spikes[i] && !spikes[i + 1] {
                d.push(x[i + 1] - x[i]);
            }
        }
    }
    if d.len() < 8 {
        d = differences(x);
    }
    robust_sd(&d) / 2f64.sqrt()
}

/// κ(w): measured scatter of two adjacent w-sample plateau means over its
/// white-noise value σ·√(2/w), at least 1 and non-decreasing in w; scales
/// with fewer than 40 measurements inherit the last measured value.
fn inflation(s: &[f64], plateaus: &[(usize, usize)], sigma: f64, cap: usize) -> Vec<f64> {
    let prefix = Prefix::new(s);
    let levels = log2_floor(cap) + 1;
    let mut kappa = vec![1.0; levels];
    let mut last = 1.0_f64;
    for (k, slot) in kappa.iter_mut().enumerate() {
        let w = 1usize << k;
        let stride = (w / 4).max(1);
        let mut d = Vec::new();
        for &(lo, hi) in plateaus {
            if hi < lo + 2 * w {
                continue;
            }
            let mut a = lo + w;
            while a + w <= hi {
                d.push(prefix.mean(a, a + w) - prefix.mean(a - w, a));
                a += stride;
            }
        }
        if d.len() >= 40 && sigma > 0.0 {
            let ratio = robust_sd(&d) / (sigma * (2.0 / w as f64).sqrt());
            last = last.max(ratio);
        }
        *slot = last.max(1.0);
    }
    kappa
}

/// The largest ratio of the Hadamard variance of `s` (second differences
/// of non-overlapping block means, robust) to its white-noise value
/// 6σ²/w, over blocks of 4 to 256 samples with at least 18 blocks.
fn hadamard_ratio(s: &[f64], sigma: f64) -> f64 {
    let mut worst = 0.0_f64;
    let mut w = 4;
    while w <= 256 && s.len() / w >= 18 {
        let means: Vec<f64> = s
            .chunks_exact(w)
            .map(|c| c.iter().sum::<f64>() / w as f64)
            .collect();
        let h: Vec<f64> = means.windows(3).map(|m| m[2] - 2.0 * m[1] + m[0]).collect();
        let sd = robust_sd(&h);
        if sigma > 0.0 {
            worst = worst.max(sd * sd / (6.0 * sigma * sigma / w as f64));
        }
        w *= 2;
    }
    worst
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
