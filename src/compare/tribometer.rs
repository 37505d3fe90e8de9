//! A tribometer model against a recording: the law's friction force along
//! the measured motion (the model is driven by the motion, so this is the
//! direct validation and the simulation at once), against the measured
//! force; the presliding after each reversal, measured and simulated; the
//! static curve alone beside it.

use serde::Serialize;

use crate::identify::dynamic::strokes::{strokes, Presliding};
use crate::identify::dynamic::{force_range, static_force};
use crate::model::dynamic::DynamicLaw;
use crate::model::Branch;

/// The numbers of a tribometer comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TribometerMetrics {
    pub samples: usize,
    pub moving_samples: usize,
    pub strokes: usize,
    pub window_s: [f64; 2],
    /// RMS of measured − simulated force over the moving samples, and the
    /// same over the force's range (1st to 99th percentile).
    pub force_rmse: f64,
    pub force_nrmse: f64,
    /// The same over every sample (the dwells too).
    pub force_nrmse_all: f64,
    /// The static curve alone over the moving samples.
    pub static_nrmse: f64,
    pub measured_presliding: Option<Presliding>,
    pub simulated_presliding: Option<Presliding>,
    /// |simulated − measured| / measured of the presliding stiffness and
    /// of the break-away displacement, %.
    pub stiffness_error_percent: Option<f64>,
    pub breakaway_error_percent: Option<f64>,
}

/// The comparison: the samples and what was computed along them.
#[derive(Debug, Clone)]
pub struct TribometerComparison {
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    /// The measured friction force (or coefficient).
    pub measured: Vec<f64>,
    /// The model's force along the motion.
    pub simulated: Vec<f64>,
    /// The static curve alone (NaN where the motion stands).
    pub static_force: Vec<f64>,
    pub speed: Vec<f64>,
    pub direction: Vec<i8>,
    pub stroke: Vec<usize>,
    pub travel: Vec<f64>,
    pub reversals: Vec<usize>,
    pub metrics: TribometerMetrics,
    pub warnings: Vec<String>,
}

fn rms_over(a: &[f64], b: &[f64], keep: impl Fn(usize) -> bool) -> f64 {
    let (ss, k) = (0..a.len())
        .filter(|&i| keep(i) && a[i].is_finite() && b[i].is_finite())
        .map(|i| (a[i] - b[i]).powi(2))
        .fold((0.0, 0usize), |(s, k), v| (s + v, k + 1));
    if k == 0 {
        f64::NAN
    } else {
        (ss / k as f64).sqrt()
    }
}

fn relative_percent(sim: f64, measured: f64) -> f64 {
    100.0 * (sim - measured).abs() / measured.abs()
}

/// Compares `law` (or, when `None`, the static curve `positive`,
/// `negative` alone) with the force `measured` along the motion `x` at
/// times `t`.
pub fn compare(
    law: Option<&DynamicLaw>,
    positive: &Branch,
    negative: &Branch,
    t: &[f64],
    x: &[f64],
    measured: &[f64],
) -> TribometerComparison {
    let st = strokes(t, x);
    let n = t.len();
    let static_force: Vec<f64> = (0..n)
        .map(|i| static_force(&st, positive, negative, i))
        .collect();
    let simulated = match law {
        Some(l) => l.force_along(t, x, measured.first().copied().unwrap_or(0.0)),
        None => static_force.clone(),
    };
    let range = force_range(measured);
    let moving = |i: usize| st.direction[i] != 0;
    let force_rmse = rms_over(measured, &simulated, moving);
    let measured_presliding = st.presliding(measured);
    let simulated_presliding = law.and_then(|_| st.presliding(&simulated));
    let mut warnings = Vec::new();
    if law.is_none() {
        warnings.push(
            "the model is memoryless (no dynamic law): its force is the static curve where the motion moves, and undefined where it stands".into(),
        );
    }
    if measured_presliding.is_none() {
        warnings.push(
            "no stroke of this recording reaches a steady sliding force: its presliding cannot be measured".into(),
        );
    }
    let both = measured_presliding.zip(simulated_presliding);
    let metrics = TribometerMetrics {
        samples: n,
        moving_samples: (0..n).filter(|&i| moving(i)).count(),
        strokes: st.count,
        window_s: [
            t.first().copied().unwrap_or(0.0),
            t.last().copied().unwrap_or(0.0),
        ],
        force_rmse,
        force_nrmse: force_rmse / range,
        force_nrmse_all: rms_over(measured, &simulated, |_| true) / range,
        static_nrmse: rms_over(measured, &static_force, moving) / range,
        measured_presliding,
        simulated_presliding,
        stiffness_error_percent: both
            .map(|(m, s)| relative_percent(s.stiffness_n_per_m, m.stiffness_n_per_m)),
        breakaway_error_percent: both.map(|(m, s)| relative_percent(s.breakaway_m, m.breakaway_m)),
    };
    TribometerComparison {
        t: t.to_vec(),
        x: x.to_vec(),
        measured: measured.to_vec(),
        simulated,
        static_force,
        speed: st.speed,
        direction: st.direction,
        stroke: st.stroke,
        travel: st.travel,
        reversals: st.reversals,
        metrics,
        warnings,
    }
}
