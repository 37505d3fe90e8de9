//! The slider's motions of a spring–slider, found with two thresholds on
//! its velocity (Colas et al., "Nonlinear denoising for solid friction
//! dynamics characterization", Phys. Rev. E 2019):
//!
//! - a *motion* is a run of samples with |v| > `noise` in which |v| ≥
//!   `event` somewhere; it starts at the run's first sample and stops after
//!   its last (where |v| has fallen back to `noise` or below), so the event
//!   threshold decides *whether* the slider moved and the noise threshold
//!   *when*. A run above `noise` that never reaches `event` is not a
//!   motion (creep, or noise).
//! - the published thresholds, for the ENS Lyon paper-on-paper rig, are
//!   noise = 40 µm/s and event = 400 µm/s ([`Thresholds::default`]).
//! - the *stick times* are the gaps between consecutive motions; the time
//!   before the first motion and after the last is cut by the recording's
//!   ends and is not a stick time. A motion that touches either end of the
//!   series is *censored*: it counts in the stick fraction and bounds the
//!   stick times beside it, but its own duration is not a motion time.
//! - the *stick fraction* is the fraction of the series' samples outside
//!   every motion.
//!
//! The velocity of the slider comes from the spring force F (the spring
//! pulled at its far end at the speed V): the spring stretches at
//! V − v, so dF/dt = k·(V − v) and
//!
//! ```text
//! v = V − (1/k)·dF/dt.
//! ```
//!
//! On the raw force dF/dt is noise; on the total-variation denoised force
//! ([`crate::condition::tv`]) the force is piecewise linear and dF/dt
//! piecewise constant, so v is a staircase and the thresholds cut it
//! cleanly. [`motions_from_force`] does the three steps (denoise, velocity,
//! detect); [`detect`] is the detector alone.

use serde::Serialize;

use crate::condition::tv::{denoise, lambda_for_noise, TvDenoised, TvSettings};
use crate::condition::ConditionError;

/// Why motions could not be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MotionError {
    /// A threshold, rig constant or time step out of range.
    #[error("motions `{field}`: expected {expected}, got {got}")]
    InvalidSetting {
        field: &'static str,
        expected: &'static str,
        got: String,
    },
    /// A velocity sample is NaN or infinite.
    #[error("velocity sample {index} is {value}; expected a finite number")]
    NonFiniteSample { index: usize, value: f64 },
    /// The force could not be denoised.
    #[error(transparent)]
    Condition(#[from] ConditionError),
}

/// The two thresholds on |v|, m/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Thresholds {
    /// Below it the slider is at rest (the velocity's noise), > 0.
    pub noise_m_per_s: f64,
    /// A run above `noise` is a motion only if it reaches this, ≥ noise.
    pub event_m_per_s: f64,
}

impl Default for Thresholds {
    /// The published values: 40 µm/s and 400 µm/s (Colas et al. 2019).
    fn default() -> Thresholds {
        Thresholds {
            noise_m_per_s: 40e-6,
            event_m_per_s: 400e-6,
        }
    }
}

/// One motion: samples `start..stop` of the velocity series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Motion {
    /// The first sample above `noise`.
    pub start: usize,
    /// One past the last sample above `noise`.
    pub stop: usize,
    /// t₀ + start·dt, s.
    pub start_s: f64,
    /// t₀ + stop·dt, s.
    pub stop_s: f64,
    /// The largest |v| of the motion, m/s.
    pub peak_m_per_s: f64,
    /// The motion touches the first or last sample: its duration is cut.
    pub censored: bool,
}

/// The motions of a series and their statistics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Motions {
    pub thresholds: Thresholds,
    pub motions: Vec<Motion>,
    /// Durations of the motions that are not censored, s.
    pub motion_times_s: Vec<f64>,
    /// Durations between consecutive motions, s.
    pub stick_times_s: Vec<f64>,
    pub median_motion_s: Option<f64>,
    pub median_stick_s: Option<f64>,
    /// Fraction of the samples outside every motion.
    pub stick_fraction: f64,
}

fn invalid(field: &'static str, expected: &'static str, got: f64) -> MotionError {
    MotionError::InvalidSetting {
        field,
        expected,
        got: got.to_string(),
    }
}

impl Thresholds {
    fn check(&self) -> Result<(), MotionError> {
        let noise = self.noise_m_per_s;
        if !(noise > 0.0 && noise.is_finite()) {
            return Err(invalid("noise_m_per_s", "a finite speed > 0", noise));
        }
        let event = self.event_m_per_s;
        if !(event >= noise && event.is_finite()) {
            return Err(invalid(
                "event_m_per_s",
                "a finite speed ≥ noise_m_per_s",
                event,
            ));
        }
        Ok(())
    }
}

fn check_time(t0_s: f64, dt_s: f64) -> Result<(), MotionError> {
    if !t0_s.is_finite() {
        return Err(invalid("t0_s", "a finite time", t0_s));
    }
    if !(dt_s > 0.0 && dt_s.is_finite()) {
        return Err(invalid("dt_s", "a finite time step > 0", dt_s));
    }
    Ok(())
}

/// The motions of the velocity series `velocity` (m/s; sample i at
/// `t0_s + i·dt_s`), see the module documentation.
///
/// # Errors
/// [`MotionError::InvalidSetting`] naming a bad threshold, `t0_s` or
/// `dt_s`; [`MotionError::NonFiniteSample`] naming the first NaN or
/// infinite sample.
pub fn detect(
    velocity: &[f64],
    t0_s: f64,
    dt_s: f64,
    thresholds: &Thresholds,
) -> Result<Motions, MotionError> {
    thresholds.check()?;
    check_time(t0_s, dt_s)?;
    if let Some((index, &value)) = velocity.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(MotionError::NonFiniteSample { index, value });
    }
    let n = velocity.len();
    let above = |i: usize| velocity[i].abs() > thresholds.noise_m_per_s;
    let mut motions = Vec::new();
    let mut i = 0;
    while i < n {
        if !above(i) {
            i += 1;
            continue;
        }
        let start = i;
        let mut peak: f64 = 0.0;
        while i < n && above(i) {
            peak = peak.max(velocity[i].abs());
            i += 1;
        }
        if peak >= thresholds.event_m_per_s {
            motions.push(Motion {
                start,
                stop: i,
                start_s: t0_s + start as f64 * dt_s,
                stop_s: t0_s + i as f64 * dt_s,
                peak_m_per_s: peak,
                censored: start == 0 || i == n,
            });
        }
    }
    Ok(statistics(motions, n, dt_s, *thresholds))
}

fn statistics(motions: Vec<Motion>, n: usize, dt_s: f64, thresholds: Thresholds) -> Motions {
    let motion_times_s: Vec<f64> = motions
        .iter()
        .filter(|m| !m.censored)
        .map(|m| (m.stop - m.start) as f64 * dt_s)
        .collect();
    let stick_times_s: Vec<f64> = motions
        .windows(2)
        .map(|w| (w[1].start - w[0].stop) as f64 * dt_s)
        .collect();
    let moving: usize = motions.iter().map(|m| m.stop - m.start).sum();
    Motions {
        thresholds,
        median_motion_s: median(&motion_times_s),
        median_stick_s: median(&stick_times_s),
        stick_fraction: if n == 0 {
            1.0
        } else {
            1.0 - moving as f64 / n as f64
        },
        motions,
        motion_times_s,
        stick_times_s,
    }
}

/// The median (the mean of the middle two of an even count).
pub fn median(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let k = v.len() / 2;
    Some(if v.len() % 2 == 1 {
        v[k]
    } else {
        0.5 * (v[k - 1] + v[k])
    })
}

/// The spring–slider whose spring force is recorded.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpringSlider {
    /// k, N/m (> 0).
    pub stiffness_n_per_m: f64,
    /// V, the speed of the spring's far end, m/s (the sign of the force's
    /// rise while the slider sticks).
    pub puller_speed_m_per_s: f64,
    /// Newtons per unit of the force series (m·g for a force over weight;
    /// 1 for a force in N), > 0.
    pub force_scale_n: f64,
}

impl SpringSlider {
    fn check(&self) -> Result<(), MotionError> {
        let k = self.stiffness_n_per_m;
        if !(k > 0.0 && k.is_finite()) {
            return Err(invalid("stiffness_n_per_m", "a finite stiffness > 0", k));
        }
        let v = self.puller_speed_m_per_s;
        if !v.is_finite() {
            return Err(invalid("puller_speed_m_per_s", "a finite speed", v));
        }
        let s = self.force_scale_n;
        if !(s > 0.0 && s.is_finite()) {
            return Err(invalid("force_scale_n", "a finite scale > 0", s));
        }
        Ok(())
    }

    /// v = V − (1/k)·dF/dt over each interval of the force series: n − 1
    /// values, value i over samples i to i + 1 (forward differences, so a
    /// piecewise-linear force gives exactly its pieces' slopes).
    pub fn velocity(&self, force: &[f64], dt_s: f64) -> Vec<f64> {
        let per = self.force_scale_n / (self.stiffness_n_per_m * dt_s);
        force
            .windows(2)
            .map(|w| self.puller_speed_m_per_s - per * (w[1] - w[0]))
            .collect()
    }
}

/// λ for the motions of a force series with white noise `sigma` (in units
/// of the force series; [`crate::condition::tv::noise_level`] estimates
/// it), sampled every `dt_s`: a straight piece of ℓ samples fitted to noise
/// alone has a slope error of σ·√12/ℓ^{3/2} per sample, a velocity error
/// δv = (S/k)·σ·√12/(ℓ^{3/2}·dt); ℓ is chosen so that δv is a quarter of
/// the noise threshold, and λ = [`lambda_for_noise`]`(σ, ℓ)`, the weight at
/// which noise alone typically makes no piece shorter than ℓ. The
/// velocity of the denoised force then stays below the noise threshold
/// wherever the slider sticks, without smoothing the slips more than
/// needed.
pub fn lambda_for_motions(
    sigma: f64,
    dt_s: f64,
    rig: &SpringSlider,
    thresholds: &Thresholds,
) -> f64 {
    let per_sample = rig.force_scale_n / (rig.stiffness_n_per_m * dt_s);
    let samples =
        (4.0 * per_sample * sigma * 12f64.sqrt() / thresholds.noise_m_per_s).powf(2.0 / 3.0);
    lambda_for_noise(sigma, samples)
}

/// A force series' motions, with the steps that found them.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceMotions {
    /// The denoised force, with its duality gap.
    pub denoised: TvDenoised,
    /// The slider's velocity over each interval (n − 1 values), m/s.
    pub velocity_m_per_s: Vec<f64>,
    /// Motion `start..stop` spans force samples `start` to `stop`.
    pub motions: Motions,
}

/// The motions of the slider from its spring's force series `force`
/// (sample i at `t0_s + i·dt_s`, in units of `rig.force_scale_n`):
/// total-variation denoising with `tv`, the velocity
/// [`SpringSlider::velocity`], then [`detect`].
///
/// # Errors
/// [`MotionError::InvalidSetting`] naming a bad rig constant, threshold or
/// time; [`MotionError::Condition`] if the force cannot be denoised (bad
/// samples, settings, or no convergence).
pub fn motions_from_force(
    force: &[f64],
    t0_s: f64,
    dt_s: f64,
    rig: &SpringSlider,
    tv: &TvSettings,
    thresholds: &Thresholds,
) -> Result<ForceMotions, MotionError> {
    rig.check()?;
    thresholds.check()?;
    check_time(t0_s, dt_s)?;
    let denoised = denoise(force, tv).map_err(ConditionError::from)?;
    let velocity_m_per_s = rig.velocity(&denoised.x, dt_s);
    let motions = detect(&velocity_m_per_s, t0_s, dt_s, thresholds)?;
    Ok(ForceMotions {
        denoised,
        velocity_m_per_s,
        motions,
    })
}

#[cfg(test)]
mod tests;
