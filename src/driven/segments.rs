//! Constant-speed segments of a driven recording and their friction: the
//! steady points of a friction map (constant-speed tests of a linear axis,
//! a robot joint, a tribometer; one friction value per speed).
//!
//! A cruise is a run of fitted samples (away from rests and reversals)
//! whose filtered velocity stays within a tolerance of the run's mean,
//! lasting at least [`MIN_CRUISE_S`]; the filter's smear is cut from both
//! ends. Its friction is the force balance's mean,
//! T = m·a − F_drive − offset (the module's model), with the standard error
//! of block averaging and the offset's error in quadrature (a force common
//! to every point).

use crate::identify::map::SteadyPoint;
use crate::identify::regime::block_mean;

use super::identify::Conditioned;
use super::Estimate;

/// The shortest cruise that gives a steady point, s.
pub const MIN_CRUISE_S: f64 = 0.2;

/// A run's speed may wander this fraction of its mean …
const SPEED_TOLERANCE: f64 = 0.02;
/// … or this many of the velocity's noise σ, whichever is larger.
const NOISE_SIGMAS: f64 = 5.0;

/// The cruises of `c`: sample ranges of nearly constant velocity.
pub fn cruises(c: &Conditioned) -> Vec<std::ops::Range<usize>> {
    let min = (MIN_CRUISE_S / c.dt_s).ceil() as usize;
    let trim = c.filter.smear_samples;
    let tol = |mean: f64| (SPEED_TOLERANCE * mean.abs()).max(NOISE_SIGMAS * c.sigma_v_m_per_s);
    let mut out = Vec::new();
    let mut start = None::<usize>;
    let mut sum = 0.0;
    let close = |s: usize, end: usize, out: &mut Vec<std::ops::Range<usize>>| {
        if end > s + 2 * trim && end - s - 2 * trim >= min {
            out.push(s + trim..end - trim);
        }
    };
    for i in 0..c.v.len() {
        let v = c.v[i];
        let usable = c.used[i] && !c.stick[i];
        match start {
            Some(s) if usable && (v - sum / (i - s) as f64).abs() <= tol(sum / (i - s) as f64) => {
                sum += v;
            }
            _ => {
                if let Some(s) = start {
                    close(s, i, &mut out);
                }
                start = usable.then_some(i);
                sum = if usable { v } else { 0.0 };
            }
        }
    }
    if let Some(s) = start {
        close(s, c.v.len(), &mut out);
    }
    out
}

/// The steady points of the recordings' cruises, with the body's mass
/// `mass_kg` and the drive's `offset` (its estimate with its error); `q`
/// divides the friction (1 for forces, the normal force for the
/// coefficient).
pub fn steady_points(
    recs: &[Conditioned],
    mass_kg: f64,
    offset: Option<Estimate>,
    q: f64,
) -> Vec<SteadyPoint> {
    let (offset_n, offset_se) = offset.map_or((0.0, 0.0), |o| (o.value, o.stderr.unwrap_or(0.0)));
    let mut points = Vec::new();
    for c in recs {
        for r in cruises(c) {
            let friction: Vec<f64> = r
                .clone()
                .map(|i| (mass_kg * c.a[i] - c.force[i] - offset_n) / q)
                .collect();
            let Some((value, se, _)) = block_mean(&friction) else {
                continue;
            };
            let speed = r.clone().map(|i| c.v_rel(i)).sum::<f64>() / r.len() as f64;
            let t = c.t0_s + r.start as f64 * c.dt_s;
            points.push(SteadyPoint {
                input: format!("{} at {t:.3} s ({} samples)", c.name, r.len()),
                speed_m_per_s: speed,
                friction: value,
                stderr: Some((se * se + (offset_se / q).powi(2)).sqrt()),
            });
        }
    }
    points
}
