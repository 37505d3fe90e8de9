//! Validating a driven model on a recording, the two ways IDIM practice
//! does: (1) directly, the drive force predicted from the measured motion
//! (F̂ = m·a − offset − T(v_rel)) against the measured force, as a relative
//! error in %; (2) by simulation, the model driven open loop by the
//! recorded force ([`super::motion`]), restarted from the measured state
//! every `restart_s` (an open-loop position drifts without bound), with the
//! position's and velocity's RMSE and NRMSE (RMSE over the measured
//! range).

use serde::Serialize;

use super::identify::Conditioned;
use super::motion::{Body, State, Transitions};
use super::DrivenError;
use crate::model::laws::Asymmetric;

/// How the comparison runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DrivenCompareSettings {
    /// Restart the open-loop simulation from the measured state every so
    /// many seconds.
    pub restart_s: f64,
    /// RK4 steps per sample interval.
    pub steps_per_sample: usize,
}

impl Default for DrivenCompareSettings {
    fn default() -> Self {
        DrivenCompareSettings {
            restart_s: 1.0,
            steps_per_sample: 4,
        }
    }
}

/// An RMSE and an NRMSE (RMSE over the measured range).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Error2 {
    pub rmse: f64,
    pub nrmse: f64,
}

/// The comparison's numbers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DrivenMetrics {
    pub samples: usize,
    pub window_s: [f64; 2],
    /// ‖F − F̂‖/‖F‖ in %, over every sample away from the ends, and over
    /// the samples the fit may use (away from reversals and rests).
    pub force_relative_error_percent: f64,
    pub force_relative_error_fitted_percent: f64,
    /// RMS of F − F̂ over the fitted samples, N.
    pub force_residual_rms_n: f64,
    pub restart_s: f64,
    pub restarts: usize,
    pub position: Error2,
    pub velocity: Error2,
    /// Transitions of the open-loop simulation.
    pub simulated_sticks: u64,
    pub simulated_reversals: u64,
}

/// The comparison, with its series.
#[derive(Debug, Clone, PartialEq)]
pub struct DrivenComparison {
    pub metrics: DrivenMetrics,
    pub t: Vec<f64>,
    pub force_predicted: Vec<f64>,
    pub x_simulated: Vec<f64>,
    pub v_simulated: Vec<f64>,
    pub warnings: Vec<String>,
}

fn err2(measured: &[f64], simulated: &[f64], keep: &[bool]) -> Error2 {
    let (rmse, nrmse) = crate::util::rmse_nrmse(measured, simulated, keep);
    Error2 { rmse, nrmse }
}

/// Compares the model (`law` in N against m/s, its mass and offset) with a
/// conditioned recording.
///
/// # Errors
/// [`DrivenError::Setting`] for a restart interval that is not positive.
pub fn compare(
    rec: &Conditioned,
    law: &Asymmetric,
    mass_kg: f64,
    offset_n: f64,
    settings: &DrivenCompareSettings,
) -> Result<DrivenComparison, DrivenError> {
    if !(settings.restart_s.is_finite() && settings.restart_s > 0.0) {
        return Err(DrivenError::Setting {
            setting: "restart_s",
            value: settings.restart_s.to_string(),
            expected: "a restart interval > 0 s",
        });
    }
    let n = rec.v.len();
    let dt = rec.dt_s;
    let body = Body {
        mass_kg,
        offset_n,
        guide_speed_m_per_s: rec.guide_speed_m_per_s,
        law,
    };
    let force_predicted: Vec<f64> = (0..n)
        .map(|i| mass_kg * rec.a[i] - offset_n - body.kinetic_friction(rec.v_rel(i)))
        .collect();
    let edge = 3 * rec.filter.smear_samples.max(1);
    let inner: Vec<bool> = (0..n).map(|i| i >= edge && i + edge < n).collect();
    let all = relative_error(rec, &force_predicted, &|i| inner[i]);
    let fitted = relative_error(rec, &force_predicted, &|i| rec.used[i]);
    let (mut ss, mut count) = (0.0, 0usize);
    for i in (0..n).filter(|&i| rec.used[i]) {
        ss += (rec.force[i] - force_predicted[i]).powi(2);
        count += 1;
    }

    let every = ((settings.restart_s / dt).round() as usize).max(2);
    let OpenLoop {
        xs,
        vs,
        transitions,
        restarts,
    } = open_loop(rec, &body, edge, every, settings.steps_per_sample);
    let position = err2(&rec.x, &xs, &inner);
    let velocity = err2(&rec.v, &vs, &inner);
    let mut warnings = Vec::new();
    if rec.used_count() < n / 10 {
        warnings.push(format!(
            "only {} of {n} samples are away from reversals and rests: the recording barely \
             slides, and the direct validation rests on few samples",
            rec.used_count()
        ));
    }
    let t: Vec<f64> = (0..n).map(|i| rec.t0_s + i as f64 * dt).collect();
    Ok(DrivenComparison {
        metrics: DrivenMetrics {
            samples: n,
            window_s: [t[0], t[n - 1]],
            force_relative_error_percent: all,
            force_relative_error_fitted_percent: fitted,
            force_residual_rms_n: (ss / count.max(1) as f64).sqrt(),
            restart_s: settings.restart_s,
            restarts,
            position,
            velocity,
            simulated_sticks: transitions.stick,
            simulated_reversals: transitions.reversal,
        },
        t,
        force_predicted,
        x_simulated: xs,
        v_simulated: vs,
        warnings,
    })
}

/// The RMS of the predicted force's error over the RMS of the measured
/// force, %, over the samples `keep` keeps.
fn relative_error(rec: &Conditioned, force_predicted: &[f64], keep: &dyn Fn(usize) -> bool) -> f64 {
    let n = rec.v.len();
    let (mut num, mut den) = (0.0, 0.0);
    for i in (0..n).filter(|&i| keep(i)) {
        num += (rec.force[i] - force_predicted[i]).powi(2);
        den += rec.force[i].powi(2);
    }
    100.0 * (num / den.max(f64::MIN_POSITIVE)).sqrt()
}

/// The open loop's motion, sample by sample (zero within `edge` of the
/// ends), its transitions and its restarts.
struct OpenLoop {
    xs: Vec<f64>,
    vs: Vec<f64>,
    transitions: Transitions,
    restarts: usize,
}

/// The body run open loop under the recorded (filtered) force, restarted
/// from the measured state every `every` samples, `edge` samples away from
/// both ends; `steps_per_sample` steps per sample.
fn open_loop(
    rec: &Conditioned,
    body: &Body<'_>,
    edge: usize,
    every: usize,
    steps_per_sample: usize,
) -> OpenLoop {
    let n = rec.v.len();
    let dt = rec.dt_s;
    let (mut xs, mut vs) = (vec![0.0; n], vec![0.0; n]);
    let mut transitions = Transitions::default();
    let mut restarts = 0;
    let mut k0 = edge.min(n);
    while k0 < n.saturating_sub(edge) {
        let k1 = (k0 + every).min(n - edge);
        let mut s = State {
            t: k0 as f64 * dt,
            x: rec.x[k0],
            v: rec.v[k0],
            motion: body.motion_of(rec.v[k0], rec.force[k0]),
        };
        restarts += 1;
        xs[k0] = s.x;
        vs[k0] = s.v;
        for k in k0..k1 - 1 {
            let (f0, f1) = (rec.force[k], rec.force[k + 1]);
            let t0 = k as f64 * dt;
            let drive = move |t: f64| f0 + (f1 - f0) * (t - t0) / dt;
            body.advance(&mut s, t0 + dt, steps_per_sample, &drive, &mut transitions);
            xs[k + 1] = s.x;
            vs[k + 1] = s.v;
        }
        k0 = k1;
    }
    OpenLoop {
        xs,
        vs,
        transitions,
        restarts,
    }
}
