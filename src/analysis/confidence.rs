//! How far a Lyapunov spectrum can be trusted, and the kind of motion it
//! shows.
//!
//! The uncertainty of a finite exponent λk is
//!
//! ```text
//! uk = max(Hk, Sk, 1/T)
//! ```
//!
//! - Hk, the convergence: the spread (largest minus smallest value) of the
//!   running estimate λk(t) over the last half of the window;
//! - Sk, the attractor: the spread of the final λk over the run from x0 and
//!   `count` runs from nearby initial states x0 + δ·ej (j = 1, 2, … in turn),
//!   each with the same transient and window;
//! - 1/T, the resolution of a window of length T: a direction stretched by
//!   one factor e over the whole window has an exponent of 1/T, and the
//!   initial alignment of Benettin's vectors alone leaves an error of that
//!   order (it decays like 1/T, not faster).
//!
//! The exponents reported are the run's from x0, so that the uncertainty
//! only adds to what [`super::lyapunov::spectrum`] gives. An exponent −∞
//! (the slip → stick projection) has no uncertainty (NaN, `null` in JSON).
//!
//! The kind of motion, from the signs the uncertainties allow: λk counts as
//! positive when λk > uk, negative when λk < −uk (−∞ is negative), and zero
//! otherwise. A bounded orbit of an autonomous flow that is not a rest
//! point has one exponent exactly zero, along the flow; it is taken to be
//! the finite exponent nearest zero, and the others decide:
//!
//! 1. an equilibrium when that exponent is itself negative (every one is);
//! 2. chaotic when another exponent is positive;
//! 3. quasi-periodic when another is zero (motion on a torus);
//! 4. periodic otherwise.
//!
//! So a lone, slightly positive λ1 with every other exponent clearly
//! negative is the flow direction's zero, not chaos.

use rayon::prelude::*;
use serde::Serialize;

use super::lyapunov::{spectrum, Spectrum};
use super::AnalysisError;
use crate::model::Model;

/// The kind of motion a spectrum shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MotionKind {
    /// Every exponent is negative: a rest point.
    Equilibrium,
    /// One exponent is zero (the flow direction), the others negative.
    Periodic,
    /// Another exponent besides the flow's is zero, none positive: motion
    /// on a torus.
    QuasiPeriodic,
    /// An exponent besides the flow's is positive.
    Chaotic,
}

impl MotionKind {
    /// `equilibrium`, `periodic`, `quasi-periodic` or `chaotic`.
    pub fn as_str(self) -> &'static str {
        match self {
            MotionKind::Equilibrium => "equilibrium",
            MotionKind::Periodic => "periodic",
            MotionKind::QuasiPeriodic => "quasi-periodic",
            MotionKind::Chaotic => "chaotic",
        }
    }

    /// The kind by the rule of this module: `exponents` largest first,
    /// `uncertainty` beside them (ignored where an exponent is −∞).
    pub fn of(exponents: &[f64], uncertainty: &[f64]) -> MotionKind {
        let sign = |k: usize| -> i8 {
            let u = uncertainty.get(k).copied().unwrap_or(0.0);
            let (l, u) = (exponents[k], if u.is_nan() { 0.0 } else { u });
            if l == f64::NEG_INFINITY || l < -u {
                -1
            } else if l > u {
                1
            } else {
                0
            }
        };
        let flow = (0..exponents.len())
            .filter(|&k| exponents[k].is_finite())
            .min_by(|&a, &b| exponents[a].abs().total_cmp(&exponents[b].abs()));
        let Some(flow) = flow else {
            return MotionKind::Equilibrium;
        };
        if sign(flow) < 0 {
            return MotionKind::Equilibrium;
        }
        let others: Vec<i8> = (0..exponents.len())
            .filter(|&k| k != flow)
            .map(sign)
            .collect();
        if others.contains(&1) {
            MotionKind::Chaotic
        } else if others.contains(&0) {
            MotionKind::QuasiPeriodic
        } else {
            MotionKind::Periodic
        }
    }
}

impl std::fmt::Display for MotionKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Which nearby initial states a spectrum's uncertainty looks at.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Nearby {
    /// How many runs besides the one from x0 (0: none).
    pub count: usize,
    /// The offset δ along each coordinate axis in turn.
    pub offset: f64,
}

impl Default for Nearby {
    /// Three nearby states, 10⁻³ away: far enough that a chaotic
    /// attractor is sampled along different trajectories, near enough to
    /// stay in the basin of a periodic one.
    fn default() -> Self {
        Nearby {
            count: 3,
            offset: 1e-3,
        }
    }
}

/// A spectrum's uncertainty and the kind of motion it shows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Confidence {
    /// ± of each exponent, uk = max(Hk, Sk, 1/T); NaN (`null`) where the
    /// exponent is −∞.
    pub uncertainty: Vec<f64>,
    /// Hk: the running estimate's spread over the last half of the window.
    pub history_spread: Vec<f64>,
    /// Sk: the spread of the final estimates over the nearby runs.
    pub nearby_spread: Vec<f64>,
    /// 1/T.
    pub resolution: f64,
    /// The nearby runs' initial states and exponents.
    pub nearby: Vec<NearbyRun>,
    pub kind: MotionKind,
}

/// One run from a nearby initial state.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NearbyRun {
    pub x0: Vec<f64>,
    #[serde(serialize_with = "super::lyapunov::finite_or_text")]
    pub exponents: Vec<f64>,
}

/// The spread (largest minus smallest) of each finite exponent of the
/// history entries in the last half of `[t0, t1]`; NaN where the final
/// estimate is not finite.
pub fn history_spread(history: &[(f64, [f64; 4])], (t0, t1): (f64, f64), dim: usize) -> Vec<f64> {
    let mid = t0 + 0.5 * (t1 - t0);
    (0..dim)
        .map(|k| {
            let tail: Vec<f64> = history
                .iter()
                .filter(|(t, _)| *t >= mid)
                .map(|(_, l)| l[k])
                .collect();
            if tail.iter().any(|l| !l.is_finite()) {
                return f64::NAN;
            }
            let hi = tail.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let lo = tail.iter().copied().fold(f64::INFINITY, f64::min);
            if tail.is_empty() {
                0.0
            } else {
                hi - lo
            }
        })
        .collect()
}

/// The spectrum of [`spectrum`] with its [`Confidence`]: the run from `x0`
/// and `nearby.count` runs from nearby states, in parallel.
///
/// # Errors
/// [`AnalysisError`] as [`spectrum`] (for any of the runs), or
/// [`AnalysisError::Setting`] for an offset that is not positive and
/// finite.
pub fn spectrum_with_confidence(
    model: &Model,
    x0: &[f64],
    window: (f64, f64),
    tol: (f64, f64),
    qr_interval: f64,
    nearby: Nearby,
) -> Result<Spectrum, AnalysisError> {
    if nearby.count > 0 && !(nearby.offset.is_finite() && nearby.offset > 0.0) {
        return Err(AnalysisError::Setting {
            name: "nearby_offset",
            value: nearby.offset,
            expected: "a positive, finite offset",
        });
    }
    let dim = model.dim();
    let starts: Vec<Vec<f64>> = (0..=nearby.count)
        .map(|j| {
            let mut s = x0[..dim].to_vec();
            if j > 0 {
                s[(j - 1) % dim] += nearby.offset;
            }
            s
        })
        .collect();
    let runs: Vec<Result<Spectrum, AnalysisError>> = starts
        .par_iter()
        .map(|s| spectrum(model, s, window, tol, qr_interval))
        .collect();
    let mut runs = runs.into_iter().collect::<Result<Vec<_>, _>>()?;
    let mut base = runs.remove(0);
    let history = history_spread(&base.history, window, dim);
    let resolution = 1.0 / (window.1 - window.0);
    let nearby_spread: Vec<f64> = (0..dim)
        .map(|k| {
            let all = std::iter::once(base.exponents[k]).chain(runs.iter().map(|r| r.exponents[k]));
            let values: Vec<f64> = all.collect();
            if values.iter().any(|l| !l.is_finite()) {
                if base.exponents[k].is_finite() {
                    // A nearby run lost this direction (it stuck where
                    // the run from x0 did not): the exponent is not
                    // resolved at all.
                    f64::INFINITY
                } else {
                    f64::NAN
                }
            } else {
                let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
                hi - lo
            }
        })
        .collect();
    let uncertainty: Vec<f64> = (0..dim)
        .map(|k| {
            if base.exponents[k].is_finite() {
                history[k].max(nearby_spread[k]).max(resolution)
            } else {
                f64::NAN
            }
        })
        .collect();
    let kind = MotionKind::of(&base.exponents, &uncertainty);
    base.confidence = Some(Confidence {
        uncertainty,
        history_spread: history,
        nearby_spread,
        resolution,
        nearby: starts
            .into_iter()
            .skip(1)
            .zip(runs)
            .map(|(x0, r)| NearbyRun {
                x0,
                exponents: r.exponents,
            })
            .collect(),
        kind,
    });
    Ok(base)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kind_follows_the_signs_the_uncertainties_allow() {
        let u = [1e-3, 1e-3, 1e-3, f64::NAN];
        let ninf = f64::NEG_INFINITY;
        assert_eq!(
            MotionKind::of(&[0.01, 0.0, -0.04, ninf], &u),
            MotionKind::Chaotic
        );
        // Positive, but not beyond its uncertainty: zero.
        assert_eq!(
            MotionKind::of(&[0.0009, -0.07, -0.15, ninf], &u),
            MotionKind::Periodic
        );
        assert_eq!(
            MotionKind::of(&[0.0002, -0.0005, -0.1, ninf], &u),
            MotionKind::QuasiPeriodic
        );
        assert_eq!(
            MotionKind::of(&[-0.01, -0.02, -0.1, -0.2], &u),
            MotionKind::Equilibrium
        );
        // The same exponents with a wide uncertainty: two zeros.
        assert_eq!(
            MotionKind::of(&[0.0009, -0.015, -0.15, ninf], &[0.02, 0.02, 0.02, 0.0]),
            MotionKind::QuasiPeriodic
        );
        // A lone positive exponent beyond its uncertainty, the others
        // clearly negative: the flow direction's zero, badly resolved.
        assert_eq!(
            MotionKind::of(
                &[0.0012, -0.005, -0.16, ninf],
                &[1e-4, 3e-4, 1e-4, f64::NAN]
            ),
            MotionKind::Periodic
        );
        // The flow's zero is the exponent nearest zero, wherever it is.
        assert_eq!(
            MotionKind::of(
                &[0.0103, -0.0003, -0.049, ninf],
                &[0.0015, 0.0006, 0.006, f64::NAN]
            ),
            MotionKind::Chaotic
        );
        assert_eq!(
            MotionKind::of(&[ninf; 4], &[f64::NAN; 4]),
            MotionKind::Equilibrium
        );
        assert_eq!(MotionKind::QuasiPeriodic.to_string(), "quasi-periodic");
    }

    #[test]
    fn the_history_spread_covers_only_the_last_half() {
        // λ(t) = 1/t over [0, 100]: the last half runs from 1/50 to 1/100.
        let h: Vec<(f64, [f64; 4])> = (1..=100)
            .map(|i| {
                let t = i as f64;
                (t, [1.0 / t, -1.0, f64::NEG_INFINITY, 0.0])
            })
            .collect();
        let s = history_spread(&h, (0.0, 100.0), 4);
        assert!((s[0] - (1.0 / 50.0 - 1.0 / 100.0)).abs() < 1e-15);
        assert_eq!(s[1], 0.0);
        assert!(s[2].is_nan());
    }
}
