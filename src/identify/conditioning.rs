//! The conditioning low-pass chosen from the recording: its noise floor,
//! its spectrum and the time scale of its slips.
//!
//! # Rule
//!
//! 1. **Noise floor.** White displacement noise σ (from [`Slips`]) has the
//!    one-sided spectral density 2σ²·dt (m²/Hz). The floor is that or the
//!    measured density over 60–95 % of Nyquist (median of the bins),
//!    whichever is higher: impulses the despiker leaves raise the measured
//!    floor above what the clipped σ sees.
//! 2. **Crossover.** The spectrum is a Welch average (Hann window, half
//!    overlap, plain DFT) of the *first differences* of the recording with
//!    the detector's spikes interpolated and then despiked as the chain
//!    does (Hampel, window 21, 4σ), so that the steps of a staircase
//!    do not leak across the band; the differences of white noise have the
//!    density 2σ²·dt·4·sin²(πf·dt), so the density of x is the difference
//!    spectrum over 4·sin²(πf·dt). The crossover is the highest frequency
//!    at which that density, smoothed over five bins, is at least twice the
//!    floor — where the signal's own power meets the noise's.
//!    Above it a low-pass removes mostly noise.
//! 3. **Slip bandwidth.** A slip of duration T has a velocity pulse close
//!    to a half sine, whose spectrum's main lobe ends at its first zero,
//!    1.5/T. With T the lower quartile of the durations of the well
//!    resolved slips (jump ≥ 10σ; all slips if fewer than three are), a
//!    cutoff below `slip_bandwidth_factor`/T (default 1.5) smears a filtered
//!    slip. The slip bandwidth bounds the cutoff from below and wins over
//!    the crossover: a slip is better kept with some noise than smeared.
//! 4. **Cutoff** = max(crossover, slip bandwidth), at most
//!    `max_cutoff_fraction` of the Nyquist frequency. Without a crossover
//!    (a recording that is white noise, up to a slow trend) the cutoff is
//!    the documented fallback, `fallback_cutoff_fraction` of Nyquist (20 %
//!    by default), raised to the slip bandwidth if there are slips.
//! 5. **Order**: the least elliptic order reaching the attenuation an
//!    octave above the cutoff (`scipy.signal.ellipord`), at most 6, then
//!    lowered (not below 2) while the filter smears a step over more than
//!    half the slips' lower-quartile duration; unless given.
//! 6. **Smear**: [`impulse_halfwidth`] of the designed filter, the samples
//!    on either side of a step that zero-phase filtering disturbs by more
//!    than 1 % of the step.

use std::f64::consts::PI;

use serde::Serialize;

use super::slips::{interpolate_over, Slips, RESOLVED_SLIP};
use crate::condition::hampel::Hampel;
use crate::condition::{DesignError, EllipticSpec, OrderSpec, Sos};
use crate::model::rig::{Auto, FilterSpec};

/// Errors choosing a filter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConditioningError {
    #[error("conditioning: the recording has {len} samples; at least {min} are needed")]
    TooShort { len: usize, min: usize },
    #[error("conditioning: sample {index} is {value}; expected a finite displacement")]
    NonFinite { index: usize, value: f64 },
    #[error("conditioning: `{field}` = {value}: expected {expected}")]
    Invalid {
        field: &'static str,
        value: String,
        expected: &'static str,
    },
    #[error(transparent)]
    Design(#[from] DesignError),
}

/// How the filter is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FilterSettings {
    pub ripple_db: f64,
    pub attenuation_db: f64,
    /// The elliptic order; chosen from the attenuation when `None`.
    pub order: Option<usize>,
    /// The slip bandwidth is this over the slip duration.
    pub slip_bandwidth_factor: f64,
    /// The cutoff never exceeds this fraction of the Nyquist frequency.
    pub max_cutoff_fraction: f64,
    /// The cutoff, as a fraction of Nyquist, when the spectrum shows no
    /// crossover.
    pub fallback_cutoff_fraction: f64,
    /// Welch segment length, samples (a power of two is not required).
    pub segment_samples: usize,
    /// The step-response disturbance that counts as smear.
    pub smear_tolerance: f64,
}

impl Default for FilterSettings {
    fn default() -> FilterSettings {
        FilterSettings {
            ripple_db: 0.1,
            attenuation_db: 60.0,
            order: None,
            slip_bandwidth_factor: 1.5,
            max_cutoff_fraction: 0.9,
            fallback_cutoff_fraction: 0.2,
            segment_samples: 256,
            smear_tolerance: 0.01,
        }
    }
}

/// The chosen filter and the numbers it was chosen from.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilterChoice {
    pub order: usize,
    pub ripple_db: f64,
    pub attenuation_db: f64,
    pub cutoff_hz: f64,
    /// [`impulse_halfwidth`] of the designed filter, samples.
    pub smear_samples: usize,
    /// σ, and the noise floor of the rule (m²/Hz).
    pub noise_sigma_m: f64,
    pub noise_density_m2_per_hz: f64,
    /// Where the spectrum meets the noise floor; `None` when it never rises
    /// above it.
    pub crossover_hz: Option<f64>,
    /// The slips' bound on the cutoff and the durations behind it.
    pub slip_bandwidth_hz: Option<f64>,
    pub slip_samples_quartile: Option<usize>,
    pub shortest_slip_samples: Option<usize>,
    pub median_slip_samples: Option<usize>,
    /// Why this cutoff, naming the numbers, for a model file's provenance.
    pub reason: String,
}

impl FilterChoice {
    /// The rig file's filter setting.
    pub fn filter_spec(&self) -> FilterSpec {
        FilterSpec::Elliptic {
            order: Auto::Value(self.order),
            ripple_db: self.ripple_db,
            attenuation_db: self.attenuation_db,
            cutoff_hz: Auto::Value(self.cutoff_hz),
        }
    }

    /// The design specification at `sample_rate_hz`.
    pub fn elliptic(&self, sample_rate_hz: f64) -> EllipticSpec {
        EllipticSpec::lowpass(
            self.order,
            self.ripple_db,
            self.attenuation_db,
            self.cutoff_hz,
            sample_rate_hz,
        )
    }
}

/// The half-width, in samples, over which zero-phase filtering with `sos`
/// (forward and backward, as [`Sos::filtfilt`]) smears a step: the least K
/// such that every output sample K or more samples from the step (after it:
/// index ≥ K with the step between −1 and 0; before it: index ≤ −K − 1)
/// lies within `tolerance` of the step's final levels, relative to the
/// step's height. The samples −K … K − 1 are disturbed.
///
/// Computed from the filter itself: the zero-phase impulse response is the
/// autocorrelation r of the causal one h (run until the slowest pole has
/// decayed by 10⁻¹³), and the zero-phase step response after the step is
/// 1 − Σ_{k>n} r\[k\] / Σ r, the same before it by symmetry. An unstable or
/// marginal cascade (a pole on or outside the unit circle) gives
/// `usize::MAX`.
pub fn impulse_halfwidth(sos: &Sos, tolerance: f64) -> usize {
    let radius = sos.max_pole_radius();
    if radius.is_nan() || radius >= 1.0 {
        return usize::MAX;
    }
    let decay = if radius > 0.0 {
        (-13.0 * 10f64.ln() / radius.ln()).ceil()
    } else {
        0.0
    };
    let len = (decay.min((1 << 22) as f64) as usize) + 64;
    let mut impulse = vec![0.0; len];
    impulse[0] = 1.0;
    // Finite input: filtering cannot fail.
    let h = sos.filter(&impulse).unwrap_or_default();
    let reversed: Vec<f64> = h.iter().rev().copied().collect();
    let g = sos.filter(&reversed).unwrap_or_default();
    // g[m] = Σ_j h[j]·h[len − 1 − m + j] = r[len − 1 − m].
    let r: Vec<f64> = (0..len).map(|k| g[len - 1 - k]).collect();
    let total = r[0] + 2.0 * r[1..].iter().sum::<f64>();
    if total == 0.0 || !total.is_finite() {
        return usize::MAX;
    }
    // tail[n] = Σ_{k>n} r[k]; the last n where it exceeds the tolerance.
    let mut tail = 0.0;
    for n in (0..len).rev() {
        if (tail / total).abs() > tolerance {
            return n + 1;
        }
        tail += r[n];
    }
    0
}

/// The one-sided power spectral density of `x` (units²/Hz) by Welch's
/// method: Hann-windowed segments of `segment` samples overlapping by half
/// (at most 256 of them, evenly spread), each with its mean removed, a
/// plain DFT, bins 0 … segment/2. Returns (frequency in Hz, density).
pub fn welch_density(x: &[f64], sample_rate_hz: f64, segment: usize) -> Vec<(f64, f64)> {
    let l = segment.min(x.len());
    if l < 4 {
        return Vec::new();
    }
    let window: Vec<f64> = (0..l)
        .map(|j| 0.5 * (1.0 - (2.0 * PI * j as f64 / l as f64).cos()))
        .collect();
    let u: f64 = window.iter().map(|w| w * w).sum();
    let (cos, sin): (Vec<f64>, Vec<f64>) = (0..l)
        .map(|m| {
            let a = 2.0 * PI * m as f64 / l as f64;
            (a.cos(), a.sin())
        })
        .unzip();
    let step = (l / 2).max(1);
    let available = (x.len() - l) / step + 1;
    let count = available.min(256);
    let bins = l / 2 + 1;
    let mut power = vec![0.0; bins];
    let mut y = vec![0.0; l];
    for c in 0..count {
        let start = if count == 1 {
            0
        } else {
            c * (available - 1) / (count - 1) * step
        };
        let seg = &x[start..start + l];
        let mean = seg.iter().sum::<f64>() / l as f64;
        for j in 0..l {
            y[j] = (seg[j] - mean) * window[j];
        }
        for (k, p) in power.iter_mut().enumerate() {
            let (mut re, mut im) = (0.0, 0.0);
            let mut m = 0;
            for &yj in &y {
                re += yj * cos[m];
                im -= yj * sin[m];
                m += k;
                if m >= l {
                    m -= l;
                }
            }
            *p += re * re + im * im;
        }
    }
    power
        .iter()
        .enumerate()
        .map(|(k, &p)| {
            let one_sided = if k == 0 || 2 * k == l { 1.0 } else { 2.0 };
            (
                k as f64 * sample_rate_hz / l as f64,
                one_sided * p / (count as f64 * sample_rate_hz * u),
            )
        })
        .collect()
}

/// The slips' time scale: the lower quartile, the shortest and the median
/// of the durations (samples) of the well-resolved slips (|jump| ≥ 10σ;
/// when fewer than three are, of those one sample resolves, |jump| ≥
/// [`RESOLVED_SLIP`] σ: steps below it are no slips).
fn slip_durations(slips: &Slips) -> Option<(usize, usize, usize)> {
    let above = |k: f64| -> Vec<usize> { slips.resolved(k).map(|e| e.duration()).collect() };
    let mut d = above(10.0);
    if d.len() < 3 {
        d = above(RESOLVED_SLIP);
    }
    if d.is_empty() {
        return None;
    }
    d.sort_unstable();
    Some((d[(d.len() - 1) / 4], d[0], d[d.len() / 2]))
}

/// The lower-quartile duration of the well-resolved slips, samples.
pub fn slip_quartile(slips: &Slips) -> Option<usize> {
    slip_durations(slips).map(|(q, _, _)| q)
}

/// The order for a given cutoff: the least elliptic order that reaches the
/// attenuation an octave above the cutoff (2 to 6), lowered while its
/// smear exceeds half the lower-quartile slip `slip_quartile`.
///
/// # Errors
/// [`DesignError`] for a cutoff the sample rate cannot take.
pub fn order_for(
    cutoff_hz: f64,
    sample_rate_hz: f64,
    slip_quartile: Option<usize>,
    settings: &FilterSettings,
) -> Result<usize, DesignError> {
    match settings.order {
        Some(order) => Ok(order),
        None => choose_order(cutoff_hz, sample_rate_hz, slip_quartile, settings),
    }
}

/// The slips' bandwidth, `factor`/T for T the lower-quartile duration of
/// the well-resolved slips (see the module's rule), in Hz.
pub fn slip_bandwidth_hz(slips: &Slips, sample_rate_hz: f64, factor: f64) -> Option<f64> {
    slip_durations(slips).map(|(q, _, _)| factor * sample_rate_hz / q as f64)
}

/// A warning when an explicit `cutoff_hz` lies below the slips' bandwidth
/// (1.5/T, see the module's rule), naming the better value (bounded below
/// Nyquist). `None` when the cutoff is high enough or there are no slips.
pub fn smear_warning(cutoff_hz: f64, sample_rate_hz: f64, slips: &Slips) -> Option<String> {
    let settings = FilterSettings::default();
    let (q, shortest, median) = slip_durations(slips)?;
    let bandwidth = settings.slip_bandwidth_factor * sample_rate_hz / q as f64;
    if cutoff_hz >= bandwidth {
        return None;
    }
    let cap = settings.max_cutoff_fraction * 0.5 * sample_rate_hz;
    let better = bandwidth.min(cap);
    Some(format!(
        "the {cutoff_hz} Hz cutoff is below the slips' bandwidth of {bandwidth:.0} Hz \
         ({} over the lower-quartile slip of {q} samples at {sample_rate_hz} Hz; shortest {shortest}, \
         median {median}): filtering smears every slip over more than its own duration; \
         use a cutoff of at least {better:.0} Hz",
        settings.slip_bandwidth_factor
    ))
}

/// The order: the least meeting the attenuation an octave above the cutoff
/// (at most 6), lowered while the filter smears a step over more than half
/// the slips' lower-quartile duration (a lower order rings for less), down
/// to 2.
fn choose_order(
    cutoff: f64,
    fs: f64,
    slip_quartile: Option<usize>,
    settings: &FilterSettings,
) -> Result<usize, DesignError> {
    let mut order = octave_order(cutoff, fs, settings)?;
    if let Some(q) = slip_quartile {
        while order > 2 {
            let sos = EllipticSpec::lowpass(
                order,
                settings.ripple_db,
                settings.attenuation_db,
                cutoff,
                fs,
            )
            .design()?
            .sos
            .with_unit_dc_gain();
            if 2 * impulse_halfwidth(&sos, settings.smear_tolerance) <= q {
                break;
            }
            order -= 1;
        }
    }
    Ok(order)
}

/// The least order meeting the attenuation an octave above the cutoff,
/// between 2 and 6.
fn octave_order(cutoff: f64, fs: f64, settings: &FilterSettings) -> Result<usize, DesignError> {
    let stop = (2.0 * cutoff).min(0.495 * fs);
    if stop <= 1.05 * cutoff {
        return Ok(2);
    }
    let spec = OrderSpec {
        passband_hz: vec![cutoff],
        stopband_hz: vec![stop],
        ripple_db: settings.ripple_db,
        attenuation_db: settings.attenuation_db,
        sample_rate_hz: fs,
    };
    Ok(spec.minimum_order()?.order.clamp(2, 6))
}

/// Rounds down to three significant digits (dividing by an exact power of
/// ten, so that 78.1 prints as 78.1).
fn round_down(f: f64) -> f64 {
    if f <= 0.0 || !f.is_finite() {
        return f;
    }
    let digits = 2 - f.log10().floor() as i32;
    if digits >= 0 {
        let p = 10f64.powi(digits);
        (f * p).floor() / p
    } else {
        let p = 10f64.powi(-digits);
        (f / p).floor() * p
    }
}

/// Refuses fewer than 64 samples, a non-finite sample (named), a sample
/// spacing that is not positive, and cutoff fractions outside (0, 1).
fn check_input(x: &[f64], dt_s: f64, settings: &FilterSettings) -> Result<(), ConditioningError> {
    const MIN: usize = 64;
    if x.len() < MIN {
        return Err(ConditioningError::TooShort {
            len: x.len(),
            min: MIN,
        });
    }
    if let Some(index) = x.iter().position(|v| !v.is_finite()) {
        return Err(ConditioningError::NonFinite {
            index,
            value: x[index],
        });
    }
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(ConditioningError::Invalid {
            field: "dt_s",
            value: dt_s.to_string(),
            expected: "a finite sample spacing > 0 s",
        });
    }
    let fraction_ok = |f: f64| f.is_finite() && f > 0.0 && f < 1.0;
    if !fraction_ok(settings.max_cutoff_fraction) || !fraction_ok(settings.fallback_cutoff_fraction)
    {
        return Err(ConditioningError::Invalid {
            field: "max_cutoff_fraction",
            value: format!(
                "{} (fallback {})",
                settings.max_cutoff_fraction, settings.fallback_cutoff_fraction
            ),
            expected: "fractions of the Nyquist frequency strictly between 0 and 1",
        });
    }
    Ok(())
}

/// The displacement's spectrum: Welch's density of its differences, the
/// density of `x` itself, and the Welch segment's samples.
struct Spectrum {
    /// (frequency, density) of the differences.
    bins: Vec<(f64, f64)>,
    /// The density of `x` at each bin.
    density: Vec<f64>,
    segment: usize,
}

impl Spectrum {
    /// The spectrum of `x` without the spikes the detector rejected,
    /// despiked as the chain does.
    fn of(x: &[f64], dt_s: f64, slips: &Slips, settings: &FilterSettings) -> Spectrum {
        let fs = 1.0 / dt_s;
        // The spikes the detector rejected, then despiking as the chain does;
        // difference; Welch.
        let mut marked = vec![false; x.len()];
        for &i in slips.spike_samples.iter().filter(|&&i| i < x.len()) {
            marked[i] = true;
        }
        let cleaned = interpolate_over(x, &marked);
        let despiked = match Hampel::new(21, 4.0).and_then(|h| h.apply(&cleaned)) {
            Ok(d) => d.values,
            Err(_) => cleaned,
        };
        let d: Vec<f64> = despiked.windows(2).map(|w| w[1] - w[0]).collect();
        let segment = settings.segment_samples.clamp(16, d.len());
        let spectrum = welch_density(&d, fs, segment);
        // The density of x itself: differencing multiplies by 4·sin²(πf·dt).
        let density: Vec<f64> = spectrum
            .iter()
            .map(|&(f, p)| {
                let gain = 4.0 * (PI * f * dt_s).sin().powi(2);
                if gain > 0.0 {
                    p / gain
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        Spectrum {
            bins: spectrum,
            density,
            segment,
        }
    }
}

/// The noise floor of a spectrum and where the signal meets it.
struct NoiseFloor {
    /// White noise of the staircase's σ: 2σ²·dt, m²/Hz.
    white: f64,
    /// The median density over 60–95 % of Nyquist, m²/Hz.
    measured: f64,
    /// The larger of the two, m²/Hz.
    floor: f64,
    /// The highest frequency at which the density, averaged over five
    /// bins, is at least twice the floor.
    crossover: Option<f64>,
}

impl NoiseFloor {
    /// The floor of `spectrum`, sampled at `fs`, with white noise of
    /// density `white`.
    fn of(spectrum: &Spectrum, fs: f64, white: f64) -> NoiseFloor {
        let nyquist = 0.5 * fs;
        let (spectrum, density) = (&spectrum.bins, &spectrum.density);
        // The measured floor: the median density over 60–95 % of Nyquist, where
        // a slip's spectrum has long fallen off. It exceeds 2σ²·dt when the
        // noise has heavier tails than the clipped σ sees (impulses the
        // despiker left) and then sets the floor.
        let mut high: Vec<f64> = spectrum
            .iter()
            .zip(density)
            .filter(|((f, _), _)| *f >= 0.6 * nyquist && *f <= 0.95 * nyquist)
            .map(|(_, &q)| q)
            .collect();
        high.sort_by(f64::total_cmp);
        let measured = high.get(high.len() / 2).copied().unwrap_or(0.0);
        let floor = white.max(measured);
        let ratio: Vec<f64> = density
            .iter()
            .map(|&q| if floor > 0.0 { q / floor } else { 0.0 })
            .collect();
        let bins = ratio.len();
        let mut crossover = None;
        if floor > 0.0 {
            for k in (2..bins).rev() {
                let lo = k.saturating_sub(2).max(1);
                let hi = (k + 3).min(bins);
                let smooth = ratio[lo..hi].iter().sum::<f64>() / (hi - lo) as f64;
                if smooth >= 2.0 {
                    crossover = Some(spectrum[k].0);
                    break;
                }
            }
        }
        NoiseFloor {
            white,
            measured,
            floor,
            crossover,
        }
    }
}

/// The cutoff and what set it.
struct Cutoff {
    /// The slips' lower-quartile, shortest and median durations, samples.
    durations: Option<(usize, usize, usize)>,
    /// The bandwidth the slips need, Hz.
    bandwidth: Option<f64>,
    /// The noise crossover, or the fallback without one, Hz.
    base: f64,
    /// The larger of the base and the slips' bandwidth, Hz.
    wanted: f64,
    /// The bound: the largest fraction of Nyquist allowed, Hz.
    cap: f64,
    /// The wanted cutoff, bounded and rounded down, Hz.
    hz: f64,
}

impl Cutoff {
    /// The cutoff from the noise `crossover` and the `slips`, sampled at
    /// `fs`.
    fn of(crossover: Option<f64>, slips: &Slips, fs: f64, settings: &FilterSettings) -> Cutoff {
        let nyquist = 0.5 * fs;
        let durations = slip_durations(slips);
        let bandwidth = durations.map(|(q, _, _)| settings.slip_bandwidth_factor * fs / q as f64);
        let cap = settings.max_cutoff_fraction * nyquist;
        let base = crossover.unwrap_or(settings.fallback_cutoff_fraction * nyquist);
        let wanted = bandwidth.map_or(base, |b| base.max(b));
        Cutoff {
            durations,
            bandwidth,
            base,
            wanted,
            cap,
            hz: round_down(wanted.min(cap)),
        }
    }
}

/// Why the cutoff is where it is, one clause per consideration: the noise
/// floor (from the staircase's noise `sigma`), where the spectrum meets it,
/// the slips' bandwidth and the bound.
fn why(
    noise: &NoiseFloor,
    sigma: f64,
    cut: &Cutoff,
    fs: f64,
    segment: usize,
    settings: &FilterSettings,
) -> Vec<String> {
    let nyquist = 0.5 * fs;
    let NoiseFloor {
        white,
        measured,
        floor,
        crossover,
    } = *noise;
    let mut why = Vec::new();
    why.push(format!(
        "noise floor {floor:.3e} m²/Hz (white noise of σ = {sigma:.3e} m gives {white:.3e}, the spectrum above 60 % of Nyquist {measured:.3e})"
    ));
    match crossover {
        Some(c) if c >= nyquist - fs / segment as f64 => why.push(format!(
            "the spectrum stays above the noise floor up to Nyquist ({nyquist} Hz)"
        )),
        Some(c) => why.push(format!(
            "the spectrum meets the noise floor at {c:.1} Hz"
        )),
        None => why.push(format!(
            "the spectrum never rises above the noise floor, so the fallback of {:.0} % of Nyquist ({:.1} Hz) applies",
            100.0 * settings.fallback_cutoff_fraction,
            settings.fallback_cutoff_fraction * nyquist
        )),
    }
    match (cut.durations, cut.bandwidth) {
        (Some((q, shortest, median)), Some(b)) => why.push(format!(
            "the slips (shortest {shortest}, lower quartile {q}, median {median} samples) need at least {b:.1} Hz ({} / {q} samples){}",
            settings.slip_bandwidth_factor,
            if b > cut.base { ", which sets the cutoff" } else { "" }
        )),
        _ => why.push("there are no slips to protect".to_string()),
    }
    if cut.wanted > cut.cap {
        why.push(format!(
            "bounded at {:.0} % of Nyquist ({:.1} Hz)",
            100.0 * settings.max_cutoff_fraction,
            cut.cap
        ));
    }
    why
}

/// Picks the elliptic low-pass for `x` (m, spacing `dt_s`) whose slips are
/// `slips`; see the module documentation for the rule.
///
/// # Errors
/// [`ConditioningError`] for fewer than 64 samples, a non-finite sample
/// (named), bad settings, or a design that fails.
pub fn choose_filter(
    x: &[f64],
    dt_s: f64,
    slips: &Slips,
    settings: &FilterSettings,
) -> Result<FilterChoice, ConditioningError> {
    check_input(x, dt_s, settings)?;
    let fs = 1.0 / dt_s;
    let sigma = slips.sigma_m;
    let white = 2.0 * sigma * sigma * dt_s;
    let spectrum = Spectrum::of(x, dt_s, slips, settings);
    let noise = NoiseFloor::of(&spectrum, fs, white);

    let cut = Cutoff::of(noise.crossover, slips, fs, settings);
    let (durations, cutoff) = (cut.durations, cut.hz);
    let order = match settings.order {
        Some(o) => o,
        None => choose_order(cutoff, fs, durations.map(|d| d.0), settings)?,
    };
    let design = EllipticSpec::lowpass(
        order,
        settings.ripple_db,
        settings.attenuation_db,
        cutoff,
        fs,
    )
    .design()?;
    let smear = impulse_halfwidth(&design.sos.with_unit_dc_gain(), settings.smear_tolerance);

    let why = why(&noise, sigma, &cut, fs, spectrum.segment, settings);
    let reason = format!(
        "cutoff {cutoff} Hz (elliptic order {order}, {} dB ripple, {} dB attenuation; smears a step over ±{smear} samples): {}",
        settings.ripple_db,
        settings.attenuation_db,
        why.join("; ")
    );
    Ok(FilterChoice {
        order,
        ripple_db: settings.ripple_db,
        attenuation_db: settings.attenuation_db,
        cutoff_hz: cutoff,
        smear_samples: smear,
        noise_sigma_m: sigma,
        noise_density_m2_per_hz: noise.floor,
        crossover_hz: noise.crossover,
        slip_bandwidth_hz: cut.bandwidth,
        slip_samples_quartile: durations.map(|d| d.0),
        shortest_slip_samples: durations.map(|d| d.1),
        median_slip_samples: durations.map(|d| d.2),
        reason,
    })
}

#[cfg(test)]
mod tests;
