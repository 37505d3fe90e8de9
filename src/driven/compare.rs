//! Validating a driven model on a recording, the two ways IDIM practice
//! does: (1) directly, the drive force predicted from the measured motion
//! (F̂ = m·a − offset − T(v_rel), or with a dynamic law F̂ = m·a − offset +
//! F_law(x_rel), the law run along the measured motion relative to the
//! guide) against the measured force, as a relative error in %; (2) by
//! simulation, the model driven open loop by the
//! recorded force ([`super::motion`]), restarted from the measured state
//! every `restart_s` (an open-loop position drifts without bound), with the
//! position's and velocity's RMSE and NRMSE (RMSE over the measured
//! range). With a dynamic law whose equations are a smooth ODE (LuGre) the
//! open loop integrates the body and the law's state together (implicitly,
//! the shared Rosenbrock method: bristles are stiff), restarted with the
//! state the law has along the measured motion; a law with corners (Dahl,
//! GMS) is not integrated open loop, and the loop then runs the
//! memoryless branches, which the comparison says.

use serde::Serialize;

use super::identify::Conditioned;
use super::motion::{Body, State, Transitions};
use super::DrivenError;
use nalgebra::{SMatrix, SVector};

use crate::model::dynamic::{Along, DynamicLaw, Rates};
use crate::model::laws::Asymmetric;
use crate::simulate::rosenbrock::{integrate, Progress, Stiff, Tolerance};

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
    /// The friction the direct validation predicts with: `branches` (the
    /// memoryless law) or a dynamic law's name.
    pub friction: String,
    /// With a dynamic law: the memoryless branches' relative error beside
    /// it over every sample away from the ends (the reversals included,
    /// where the two differ), %.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force_relative_error_branches_percent: Option<f64>,
    pub restart_s: f64,
    pub restarts: usize,
    /// The friction the open loop runs: `branches`, or the dynamic law
    /// when its equations are a smooth ODE.
    pub open_loop_friction: String,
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
    /// With a dynamic law: the prediction by the memoryless branches.
    pub force_predicted_branches: Option<Vec<f64>>,
    pub x_simulated: Vec<f64>,
    pub v_simulated: Vec<f64>,
    pub warnings: Vec<String>,
}

fn err2(measured: &[f64], simulated: &[f64], keep: &[bool]) -> Error2 {
    let (rmse, nrmse) = crate::util::rmse_nrmse(measured, simulated, keep);
    Error2 { rmse, nrmse }
}

/// A dynamic law fitted to a driven recording's leftover friction
/// (F + offset − m·a)/`scale`, and that scale (1, or the normal force of a
/// coefficient model).
#[derive(Debug, Clone, Copy)]
pub struct DynamicFriction<'a> {
    pub law: &'a DynamicLaw,
    pub scale: f64,
}

impl DynamicFriction<'_> {
    /// The leftover friction the law gives along the recording's motion
    /// relative to the guide, N, from the measured leftover at the first
    /// sample, and the law's state after each sample.
    fn along(&self, rec: &Conditioned, mass_kg: f64, offset_n: f64) -> Along {
        let (t, x) = rec.motion_relative_to_guide(0..rec.v.len());
        let first = (rec.force[0] + offset_n - mass_kg * rec.a[0]) / self.scale;
        let mut along = self.law.along(&t, &x, first);
        along.force.iter_mut().for_each(|f| *f *= self.scale);
        along
    }
}

/// The body and a smooth dynamic law over one sample interval, under a
/// drive force linear in time: y = (x, v, z, t).
struct Loop<'a> {
    friction: DynamicFriction<'a>,
    mass_kg: f64,
    offset_n: f64,
    guide_speed_m_per_s: f64,
    /// The drive force at `t0` and its slope, N and N/s.
    drive: (f64, f64),
    t0: f64,
}

impl Loop<'_> {
    fn rates(&self, y: &SVector<f64, 4>) -> Option<Rates> {
        self.friction
            .law
            .rates(y[1] - self.guide_speed_m_per_s, y[2])
    }
}

impl Stiff<4> for Loop<'_> {
    fn rhs(&self, y: &SVector<f64, 4>) -> Option<SVector<f64, 4>> {
        let r = self.rates(y)?;
        let drive = self.drive.0 + self.drive.1 * (y[3] - self.t0);
        let out = SVector::<f64, 4>::new(
            y[1],
            (drive + self.offset_n - self.friction.scale * r.force) / self.mass_kg,
            r.rate,
            1.0,
        );
        out.iter().all(|x| x.is_finite()).then_some(out)
    }

    fn jacobian(&self, y: &SVector<f64, 4>) -> SMatrix<f64, 4, 4> {
        let (q, m) = (self.friction.scale, self.mass_kg);
        let r = self.rates(y).unwrap_or(Rates {
            rate: f64::NAN,
            force: f64::NAN,
            rate_dv: f64::NAN,
            rate_dz: f64::NAN,
            force_dv: f64::NAN,
            force_dz: f64::NAN,
        });
        #[rustfmt::skip]
        let j = SMatrix::<f64, 4, 4>::new(
            0.0, 1.0, 0.0, 0.0,
            0.0, -q * r.force_dv / m, -q * r.force_dz / m, self.drive.1 / m,
            0.0, r.rate_dv, r.rate_dz, 0.0,
            0.0, 0.0, 0.0, 0.0,
        );
        j
    }
}

/// The open loop with a smooth dynamic law: the body and the law's state
/// integrated together under the recorded force, restarted every `every`
/// samples from the measured position and velocity and the state the law
/// has along the measured motion (`along`).
///
/// # Errors
/// [`DrivenError::Data`] when the integration fails, with where.
fn open_loop_dynamic(
    rec: &Conditioned,
    friction: DynamicFriction<'_>,
    (mass_kg, offset_n): (f64, f64),
    along: &Along,
    (edge, every): (usize, usize),
) -> Result<OpenLoop, DrivenError> {
    let n = rec.v.len();
    let dt = rec.dt_s;
    let (mut xs, mut vs) = (vec![0.0; n], vec![0.0; n]);
    let span = |v: &[f64]| {
        v.iter()
            .fold(0.0f64, |m, x| m.max(x.abs()))
            .max(f64::MIN_POSITIVE)
    };
    let rtol = 1e-8;
    let level = friction.law.level(1e-300);
    let tol = Tolerance {
        rtol,
        atol: [
            rtol * span(&rec.x),
            rtol * span(&rec.v),
            rtol * level / friction.law.params[0],
            f64::INFINITY,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        max_steps: 100_000,
    };
    let mut progress = Progress {
        h: dt / 4.0,
        work: Default::default(),
    };
    let t_at = |k: usize| rec.t0_s + k as f64 * dt;
    let schedule = restarts(n, edge, every);
    for &(k0, k1) in &schedule {
        let mut y = SVector::<f64, 4>::new(rec.x[k0], rec.v[k0], along.states[0][k0], t_at(k0));
        xs[k0] = y[0];
        vs[k0] = y[1];
        for k in k0..k1 - 1 {
            let system = Loop {
                friction,
                mass_kg,
                offset_n,
                guide_speed_m_per_s: rec.guide_speed_m_per_s,
                drive: (rec.force[k], (rec.force[k + 1] - rec.force[k]) / dt),
                t0: t_at(k),
            };
            y = integrate(
                &system,
                t_at(k),
                y,
                &[t_at(k + 1)],
                &tol,
                &mut progress,
                |_, _, _| {},
            )
            .map_err(|e| DrivenError::Data {
                input: format!("the open loop with the dynamic law {}", friction.law.law),
                message: e.to_string(),
            })?;
            xs[k + 1] = y[0];
            vs[k + 1] = y[1];
        }
    }
    Ok(OpenLoop {
        xs,
        vs,
        transitions: Transitions::default(),
        restarts: schedule.len(),
    })
}

/// Compares the model (`law` in N against m/s, its mass and offset, and
/// its dynamic law if it has one) with a conditioned recording.
///
/// # Errors
/// [`DrivenError::Setting`] for a restart interval that is not positive.
pub fn compare(
    rec: &Conditioned,
    law: &Asymmetric,
    (mass_kg, offset_n): (f64, f64),
    dynamic: Option<DynamicFriction<'_>>,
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
    let by_branches: Vec<f64> = (0..n)
        .map(|i| mass_kg * rec.a[i] - offset_n - body.kinetic_friction(rec.v_rel(i)))
        .collect();
    let along = dynamic.map(|d| d.along(rec, mass_kg, offset_n));
    let (force_predicted, force_predicted_branches) = match &along {
        None => (by_branches, None),
        Some(along) => {
            let predicted = (0..n)
                .map(|i| mass_kg * rec.a[i] - offset_n + along.force[i])
                .collect();
            (predicted, Some(by_branches))
        }
    };
    let edge = 3 * rec.filter.smear_samples.max(1);
    let inner: Vec<bool> = (0..n).map(|i| i >= edge && i + edge < n).collect();
    let all = relative_error(rec, &force_predicted, &|i| inner[i]);
    let fitted = relative_error(rec, &force_predicted, &|i| rec.used[i]);
    let all_branches = force_predicted_branches
        .as_ref()
        .map(|b| relative_error(rec, b, &|i| inner[i]));
    let (mut ss, mut count) = (0.0, 0usize);
    for i in (0..n).filter(|&i| rec.used[i]) {
        ss += (rec.force[i] - force_predicted[i]).powi(2);
        count += 1;
    }

    let every = ((settings.restart_s / dt).round() as usize).max(2);
    let smooth = dynamic.filter(|d| d.law.is_smooth());
    let OpenLoop {
        xs,
        vs,
        transitions,
        restarts,
    } = match (smooth, &along) {
        (Some(d), Some(along)) => {
            open_loop_dynamic(rec, d, (mass_kg, offset_n), along, (edge, every))?
        }
        _ => open_loop(rec, &body, edge, every, settings.steps_per_sample),
    };
    let position = err2(&rec.x, &xs, &inner);
    let velocity = err2(&rec.v, &vs, &inner);
    let mut warnings = Vec::new();
    if let Some(d) = dynamic.filter(|d| !d.law.is_smooth()) {
        warnings.push(format!(
            "the drive force is predicted with the dynamic law `{}`; the open-loop simulation \
             runs the memoryless branches (a law with corners is simulated along a measured \
             motion only)",
            d.law.law
        ));
    }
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
            friction: dynamic.map_or_else(|| "branches".to_string(), |d| d.law.law.to_string()),
            open_loop_friction: smooth
                .map_or_else(|| "branches".to_string(), |d| d.law.law.to_string()),
            force_relative_error_branches_percent: all_branches,
            restart_s: settings.restart_s,
            restarts,
            position,
            velocity,
            simulated_sticks: transitions.stick,
            simulated_reversals: transitions.reversal,
        },
        t,
        force_predicted,
        force_predicted_branches,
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

/// The open loop's runs over `n` samples: [k0, k1) of `every` samples
/// (the last shorter), `edge` samples away from both ends; each restarts
/// from the measured state at k0.
fn restarts(n: usize, edge: usize, every: usize) -> Vec<(usize, usize)> {
    let end = n.saturating_sub(edge);
    (edge.min(n)..end)
        .step_by(every)
        .map(|k0| (k0, (k0 + every).min(end)))
        .collect()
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
    let schedule = restarts(n, edge, every);
    for &(k0, k1) in &schedule {
        let mut s = State {
            t: k0 as f64 * dt,
            x: rec.x[k0],
            v: rec.v[k0],
            motion: body.motion_of(rec.v[k0], rec.force[k0]),
        };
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
    }
    OpenLoop {
        xs,
        vs,
        transitions,
        restarts: schedule.len(),
    }
}
