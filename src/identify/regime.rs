//! What a recording shows, as a regime with its evidence, and the sliding
//! friction of a recording that slides: every recording gets an answer.
//!
//! - `stick-slip`: sticks separated by slips, the sticks (median) at least
//!   as long as the motions;
//! - `intermittent`: sticks and slips, the sticks shorter than the motions;
//! - `steady-sliding`: the block never sticks (it may oscillate about the
//!   steady state: [`Oscillation`]);
//! - `creep`: no slip, the contact slides slowly under a rising load (the
//!   block neither sticks nor slides at the drive's speed);
//! - `stuck`: the block follows the surface throughout (or nothing moves).
//!
//! The sliding friction is the force balance's mean: the mean of the
//! back-solved friction (spring forces less m·a), with its standard error
//! from block averaging (Flyvbjerg and Petersen, J. Chem. Phys. 91, 461,
//! 1989) so that the series' correlation (an oscillation, a filtered noise)
//! widens it as it should.

use serde::{Deserialize, Serialize};

use super::chain::States;
use super::model_file::driven::Estimate;
use super::slips::{self, Verdict, RESOLVED_SLIP};
use crate::model::Phase;

/// A recording's regime.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Regime {
    StickSlip,
    Intermittent,
    SteadySliding,
    Creep,
    Stuck,
}

impl Regime {
    /// The name the model file and the terminal use.
    pub fn as_str(self) -> &'static str {
        match self {
            Regime::StickSlip => "stick-slip",
            Regime::Intermittent => "intermittent",
            Regime::SteadySliding => "steady-sliding",
            Regime::Creep => "creep",
            Regime::Stuck => "stuck",
        }
    }

    /// A regime with sticks and slips, whose slips a branch fit uses.
    pub fn sticks_and_slips(self) -> bool {
        matches!(self, Regime::StickSlip | Regime::Intermittent)
    }
}

impl std::fmt::Display for Regime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The fluctuation of a recording without sticks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Oscillation {
    /// RMS of the back-solved (filtered) friction force about its mean, N.
    pub rms_n: f64,
    /// The displacement's fluctuation beyond its white noise, as the
    /// amplitude of a sine of that variance, m: √(2·(var x − σ²)).
    pub amplitude_m: f64,
    /// The displacement's dominant frequency (the peak of its Welch
    /// spectrum), Hz; `None` when it does not fluctuate beyond its noise.
    pub frequency_hz: Option<f64>,
    /// Whether the displacement fluctuates beyond its white noise (the
    /// staircase detector's block-variance test): an oscillation, not
    /// sensor noise.
    pub beyond_noise: bool,
}

/// Why a recording has its regime.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegimeEvidence {
    /// Share of samples sticking.
    pub stick_fraction: f64,
    /// Whole sticks and motions (runs that start and end inside the
    /// recording).
    pub sticks: usize,
    pub motions: usize,
    pub median_stick_s: Option<f64>,
    pub median_motion_s: Option<f64>,
    /// The block's mean speed over the drive's (surface) speed, in the
    /// lab: 1 sticking, 0 sliding at the drive's speed.
    pub follow_ratio: Option<f64>,
    /// The friction force's fluctuation (recordings without sticks).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub oscillation: Option<Oscillation>,
    /// In words.
    pub reason: String,
}

/// The friction at a sliding recording's speed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlidingFriction {
    /// Mean friction force, N (signed as v_rel), with its block-averaging
    /// standard error.
    pub force_n: Estimate,
    /// The mean sliding speed v_rel, m/s (signed).
    pub speed_m_per_s: f64,
    /// F/N where the normal force is known.
    pub coefficient: Option<Estimate>,
    /// Samples averaged, and how many independent ones they are worth
    /// ((σ/stderr)²).
    pub samples: usize,
    pub effective_samples: f64,
    /// The block length, samples, at which the standard error levelled off.
    pub block_samples: usize,
}

/// A recording's regime, its evidence and, when it slides, its friction.
#[derive(Debug, Clone, PartialEq)]
pub struct Assessment {
    pub regime: Regime,
    pub evidence: RegimeEvidence,
    pub sliding: Option<SlidingFriction>,
}

/// Fewer whole blocks than this and a block level is not used.
const MIN_BLOCKS: usize = 16;

/// The mean of `x` and its standard error by block averaging: the series
/// is averaged in blocks of 1, 2, 4, … samples, and the standard error of
/// the mean estimated from each level's block means; the estimate grows
/// with the block length until the blocks are longer than the series'
/// correlation, then levels off. The largest estimate over the levels with
/// at least [`MIN_BLOCKS`] blocks is kept (with its block length): a
/// conservative choice where the plateau is noisy. `None` for fewer than
/// 2·[`MIN_BLOCKS`] samples.
pub fn block_mean(x: &[f64]) -> Option<(f64, f64, usize)> {
    if x.len() < 2 * MIN_BLOCKS {
        return None;
    }
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let mut level: Vec<f64> = x.to_vec();
    let mut block = 1usize;
    let mut best = (0.0_f64, 1usize);
    while level.len() >= MIN_BLOCKS {
        let n = level.len();
        let m = level.iter().sum::<f64>() / n as f64;
        let var = level.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64;
        let se = (var / n as f64).sqrt();
        if se > best.0 {
            best = (se, block);
        }
        level = level.chunks_exact(2).map(|p| 0.5 * (p[0] + p[1])).collect();
        block *= 2;
    }
    Some((mean, best.0, best.1))
}

/// The regime of `states` (a recording conditioned on a rig whose surface
/// moves at `belt` m/s), skipping the first `skip` samples (the tare), and
/// its sliding friction when it slides.
pub fn assess(states: &States, belt: f64, skip: usize) -> Assessment {
    let seg = &states.segmentation;
    let runs = whole_runs(&seg.intervals, states.len());
    let (mut sticks, mut motions) = (durations(&runs, true), durations(&runs, false));
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (!v.is_empty()).then(|| v[v.len() / 2])
    };
    let (n_sticks, n_motions) = (sticks.len(), motions.len());
    let follows = sticks_follow(&runs, &states.x_raw, states.dt_s, belt);
    let median_stick_s = median(&mut sticks);
    let median_motion_s = median(&mut motions);
    let follow_ratio = follow_ratio(states, belt);
    let verdict = states.slips.as_ref().map(|s| &s.verdict);
    let beyond_noise = states
        .slips
        .as_ref()
        .is_some_and(|s| s.fluctuation_ratio > slips::FLUCTUATION_LIMIT);
    let window = skip.min(states.len())..states.len();
    // Steps the staircase found that no single sample resolves are a
    // smooth drift read as small steps (creep, a slow start), not slips.
    let unresolved = states
        .slips
        .as_ref()
        .filter(|s| s.verdict == Verdict::StickSlip && s.resolved(RESOLVED_SLIP).next().is_none());
    let (regime, reason, follow_ratio) = match unresolved {
        Some(s) => {
            let r = drift_ratio(&states.x_raw[window.clone()], states.dt_s, belt, s.sigma_m);
            let (regime, reason) = drift(r, s.events.len(), s.sigma_m);
            (regime, reason, r.map(|r| r.0))
        }
        None => {
            let (regime, reason) = classify(
                verdict,
                Runs {
                    stick_fraction: seg.stick_fraction,
                    sticks: n_sticks,
                    sticks_follow: follows,
                    median_stick_s,
                    median_motion_s,
                },
                follow_ratio,
            );
            (regime, reason, follow_ratio)
        }
    };
    let sigma_m = states.slips.as_ref().map_or(0.0, |s| s.sigma_m);
    let oscillation = (!regime.sticks_and_slips()).then(|| {
        oscillation(
            &states.friction[window.clone()],
            &states.x_raw[window.clone()],
            sigma_m,
            states.dt_s,
            beyond_noise,
        )
    });
    let sliding = (regime == Regime::SteadySliding)
        .then(|| sliding_friction(states, window))
        .flatten();
    Assessment {
        regime,
        evidence: RegimeEvidence {
            stick_fraction: seg.stick_fraction,
            sticks: n_sticks,
            motions: n_motions,
            median_stick_s,
            median_motion_s,
            follow_ratio,
            oscillation,
            reason,
        },
        sliding,
    }
}

/// Within this share of the surface's speed (or three standard errors of
/// the drift, if more), a drifting block follows it.
const FOLLOWS_WITHIN: f64 = 0.01;

/// The block's mean speed over the surface's, the least-squares slope of
/// `x` (spacing `dt_s`, white noise `sigma_m`) over `belt`, and its
/// standard error; `None` when the surface is still or `x` too short.
fn drift_ratio(x: &[f64], dt_s: f64, belt: f64, sigma_m: f64) -> Option<(f64, f64)> {
    if x.len() < 3 || belt == 0.0 {
        return None;
    }
    let t: Vec<f64> = (0..x.len()).map(|i| i as f64 * dt_s).collect();
    let line = super::statics::Line::fit(&t, x);
    Some((line.slope / belt, sigma_m / line.sxx.sqrt() / belt.abs()))
}

/// The regime of a recording whose staircase steps (`steps` of them) are
/// each below [`RESOLVED_SLIP`] σ (`sigma_m`) of one sample, from its drift
/// ([`drift_ratio`]): it follows the surface (stuck), lags it (creep) or
/// is still (steady sliding).
fn drift(ratio: Option<(f64, f64)>, steps: usize, sigma_m: f64) -> (Regime, String) {
    let why = format!(
        "the staircase's {steps} step(s) are each below {RESOLVED_SLIP} σ of one sample (σ = {sigma_m:.3e} m): a smooth drift read as small steps, not slips"
    );
    match ratio {
        Some((r, se)) if r >= 1.0 - FOLLOWS_WITHIN.max(3.0 * se) => (
            Regime::Stuck,
            format!("{why}; the block follows the surface (at {r:.3} of its speed)"),
        ),
        Some((r, se)) if r > STILL_RATIO => (
            Regime::Creep,
            format!("{why}; the block moves at {r:.3} ± {se:.3} of the surface's speed: the contact slides slowly under a rising load"),
        ),
        Some((r, _)) => (
            Regime::SteadySliding,
            format!("{why}; the block is still (at {r:.3} of the surface's speed): it slides steadily"),
        ),
        None => (Regime::Stuck, format!("{why}; the surface is still")),
    }
}

/// A run of one motion: whether it sticks, its samples and duration, s.
type Run = (bool, usize, usize, f64);

/// The stick runs and the motion runs (slips of either direction,
/// consecutive ones joined) that start after the recording's first sample
/// and end before its last.
fn whole_runs(intervals: &[super::segment::Interval], len: usize) -> Vec<Run> {
    let mut runs: Vec<Run> = Vec::new();
    for iv in intervals {
        let stick = iv.motion == Phase::Stick;
        match runs.last_mut() {
            Some(last) if last.0 == stick && last.2 == iv.start => {
                last.2 = iv.end;
                last.3 += iv.duration_s;
            }
            _ => runs.push((stick, iv.start, iv.end, iv.duration_s)),
        }
    }
    runs.retain(|r| r.1 > 0 && r.2 < len);
    runs
}

/// The durations of the runs that stick (`stick`) or move.
fn durations(runs: &[Run], stick: bool) -> Vec<f64> {
    runs.iter().filter(|r| r.0 == stick).map(|r| r.3).collect()
}

/// How far the raw displacement moves with the surface over the whole
/// sticks: Σ Δx / (belt · Σ Δt) over them, ≈ 1 for real sticks (the block
/// rides on the surface), ≈ 0 for a still block whose filtered velocity's
/// noise dips below the threshold. `None` when the sticks hold fewer than
/// [`MIN_STICK_SAMPLES`] samples or the surface is still.
fn sticks_follow(runs: &[Run], x_raw: &[f64], dt_s: f64, belt: f64) -> Option<f64> {
    let (mut dx, mut n) = (0.0, 0usize);
    for &(stick, start, end, _) in runs {
        if stick && end > start + 1 && end <= x_raw.len() {
            dx += x_raw[end - 1] - x_raw[start];
            n += end - 1 - start;
        }
    }
    (n >= MIN_STICK_SAMPLES && belt != 0.0).then(|| dx / (belt * n as f64 * dt_s))
}

/// The fewest samples of whole sticks whose motion tells real sticks from
/// noise.
const MIN_STICK_SAMPLES: usize = 20;

/// Above this share of the surface's motion over the sticks, the
/// threshold's sticks are real.
const STICKS_FOLLOW: f64 = 0.5;

/// The block's mean speed over the surface's, from the staircase's plateau
/// velocity (the whole recording's slope without plateaus).
fn follow_ratio(states: &States, belt: f64) -> Option<f64> {
    let s = states.slips.as_ref()?;
    (belt != 0.0).then(|| s.stick_velocity_m_per_s / belt)
}

/// Below this follow ratio the block slides at about the drive's speed
/// (the staircase detector's "still").
const STILL_RATIO: f64 = 0.1;

/// What the velocity threshold's classification found.
struct Runs {
    stick_fraction: f64,
    /// Whole sticks (that start and end inside the recording).
    sticks: usize,
    /// How far the raw displacement moves with the surface over them
    /// ([`sticks_follow`]).
    sticks_follow: Option<f64>,
    median_stick_s: Option<f64>,
    median_motion_s: Option<f64>,
}

/// The regime from the staircase detector's verdict and the velocity
/// threshold's runs: sticks and slips when the threshold finds a whole
/// stick or the staircase its plateaus (either sees what the other may
/// miss: long smooth slips leave no staircase, slips of a few samples in
/// noise no threshold crossing), else as the verdict says.
fn classify(verdict: Option<&Verdict>, runs: Runs, follow_ratio: Option<f64>) -> (Regime, String) {
    let Runs {
        stick_fraction,
        sticks,
        sticks_follow,
        median_stick_s,
        median_motion_s,
    } = runs;
    let times = match (median_stick_s, median_motion_s) {
        (Some(s), Some(m)) => format!("median stick {s:.4} s, median motion {m:.4} s"),
        _ => "no whole stick and motion to time".to_string(),
    };
    let sticks_and_slips = |why: &str| {
        let shorter = matches!((median_stick_s, median_motion_s), (Some(s), Some(m)) if s < m);
        let regime = if shorter {
            Regime::Intermittent
        } else {
            Regime::StickSlip
        };
        let which = if shorter {
            "the sticks are shorter than the motions"
        } else {
            "the sticks last at least as long as the motions"
        };
        let close = match (median_stick_s, median_motion_s) {
            (Some(s), Some(m)) if (s - m).abs() <= 0.1 * s.max(m) => {
                " (within 10 % of each other: at the boundary of stick-slip and intermittent)"
            }
            _ => "",
        };
        (
            regime,
            format!("{why}; stick fraction {stick_fraction:.3}, {times}: {which}{close}"),
        )
    };
    // The threshold's sticks count where the raw displacement rides on the
    // surface over them; a still block's velocity noise dips below the
    // threshold too, and those dips are not sticks.
    let real = sticks_follow.filter(|f| *f > STICKS_FOLLOW);
    if let (true, Some(f)) = (sticks > 0, real) {
        if !matches!(verdict, Some(Verdict::StickSlip)) {
            return sticks_and_slips(&format!(
                "{sticks} whole stick(s) below the velocity threshold, between slips, over which the block moves with the surface ({f:.2} of its motion)"
            ));
        }
    }
    let ratio = follow_ratio.map_or(String::new(), |r| {
        format!(" (the block moves at {r:.3} of the surface's speed)")
    });
    match verdict {
        Some(Verdict::StickSlip) => sticks_and_slips("plateaus that move with the surface, separated by slips"),
        Some(Verdict::Stuck { .. }) => (
            Regime::Stuck,
            format!("the block follows the surface for the whole recording and nothing slips{ratio}"),
        ),
        Some(Verdict::NoMotion { .. }) => match follow_ratio {
            Some(_) => (
                Regime::SteadySliding,
                format!("the block is still while the surface moves: it slides steadily{ratio}, with no fluctuation beyond the sensor's noise"),
            ),
            None => (
                Regime::Stuck,
                "nothing moves: the surface is at rest and the block still".to_string(),
            ),
        },
        Some(Verdict::SteadySliding { reason }) => match follow_ratio {
            Some(r) if r.abs() > STILL_RATIO => (
                Regime::Creep,
                format!("no slip, and the block moves at {r:.3} of the surface's speed: the contact slides slowly under a rising load ({reason})"),
            ),
            _ => (
                Regime::SteadySliding,
                format!("the block never sticks{ratio}: {reason}"),
            ),
        },
        None if stick_fraction <= 0.0 => (
            Regime::SteadySliding,
            "no sample sticks (the recording was too short for the staircase detector)".to_string(),
        ),
        None if stick_fraction >= 1.0 => (
            Regime::Stuck,
            "every sample sticks (the recording was too short for the staircase detector)".to_string(),
        ),
        None => sticks_and_slips("sticks and slips by the velocity threshold (the recording was too short for the staircase detector)"),
    }
}

/// The friction force's RMS about its mean, and the raw displacement's
/// fluctuation beyond its white noise `sigma_m` and its dominant frequency
/// (from the unfiltered displacement: a low-pass chosen for slips may
/// remove a sliding block's oscillation from the forces).
fn oscillation(
    friction: &[f64],
    x_raw: &[f64],
    sigma_m: f64,
    dt_s: f64,
    beyond_noise: bool,
) -> Oscillation {
    let rms = |v: &[f64]| {
        let n = v.len().max(1) as f64;
        let mean = v.iter().sum::<f64>() / n;
        (v.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / n).sqrt()
    };
    let var_x = rms(x_raw).powi(2);
    Oscillation {
        rms_n: rms(friction),
        amplitude_m: (2.0 * (var_x - sigma_m * sigma_m).max(0.0)).sqrt(),
        frequency_hz: beyond_noise
            .then(|| crate::condition::spectrum::dominant_frequency(x_raw, dt_s))
            .flatten(),
        beyond_noise,
    }
}

/// The mean friction over `window` with its block-averaging error, the
/// mean sliding speed and, where the normal force is known, the
/// coefficient.
fn sliding_friction(states: &States, window: std::ops::Range<usize>) -> Option<SlidingFriction> {
    let friction = &states.friction[window.clone()];
    let (value, stderr, block) = block_mean(friction)?;
    let n = friction.len();
    let sd = {
        let var = friction.iter().map(|f| (f - value).powi(2)).sum::<f64>() / (n - 1) as f64;
        var.sqrt()
    };
    let speed = states.v_rel[window.clone()].iter().sum::<f64>() / n as f64;
    let normal = &states.normal[window.clone()];
    let coefficient = normal
        .iter()
        .all(|v| v.is_finite() && *v > 0.0)
        .then(|| {
            let mu: Vec<f64> = friction.iter().zip(normal).map(|(f, n)| f / n).collect();
            block_mean(&mu).map(|(m, se, _)| Estimate {
                value: m,
                stderr: Some(se),
            })
        })
        .flatten();
    Some(SlidingFriction {
        force_n: Estimate {
            value,
            stderr: Some(stderr),
        },
        speed_m_per_s: speed,
        coefficient,
        samples: n,
        effective_samples: if stderr > 0.0 {
            (sd / stderr).powi(2)
        } else {
            n as f64
        },
        block_samples: block,
    })
}

#[cfg(test)]
mod tests;
