//! Rate-and-state friction on a spring–slider, in physical units: a load
//! point driven at a piecewise-constant speed (constant speed, velocity
//! steps, slide-hold-slide) pulls the block through a spring of stiffness
//! k; the normal force N is constant.
//!
//! - **Quasi-static** (no mass): the spring balances friction at every
//!   instant, dμ/dt = (k/N)·(v_lp − v), with v from the law solved for the
//!   speed. Unknowns (μ, ψ₁[, ψ₂]).
//! - **With inertia**: m·dv/dt = k·s − N·μ(v, ψ), ds/dt = v_lp − v with s
//!   the spring's stretch. Unknowns (s, v, ψ₁[, ψ₂]). Sticks are creep, so
//!   the regularised law is needed (the classic one is not defined at
//!   v ≤ 0).
//!
//! ψᵢ = ln(v0·θᵢ/Dcᵢ) ([`crate::model::rsf`]). Both are stiff near v → 0
//! and after holds, and are integrated by the Rosenbrock method of
//! [`super::rosenbrock`] segment by segment (the load point's speed jumps
//! between segments), every output sample a step's end.

use nalgebra::{SMatrix, SVector};

use super::rosenbrock::{integrate, Progress, Stiff, StiffError, Tolerance, Work};
use crate::model::rsf::{RateState, RateStateError};
use crate::table::{Column, Table};

/// A load-point protocol: segments of constant speed.
#[derive(Debug, Clone, PartialEq)]
pub struct Protocol {
    /// (duration s, load-point speed m/s) of each segment.
    pub segments: Vec<(f64, f64)>,
}

impl Protocol {
    /// Sliding at `v1` for `d1` of load-point displacement, then at `v2`
    /// for `d2`.
    pub fn velocity_step(v1: f64, d1: f64, v2: f64, d2: f64) -> Protocol {
        Protocol {
            segments: vec![(d1 / v1, v1), (d2 / v2, v2)],
        }
    }

    /// Sliding at `v` for `slide` of displacement, then for each hold its
    /// duration at rest followed by `slide` again.
    pub fn slide_hold_slide(v: f64, slide: f64, holds_s: &[f64]) -> Protocol {
        let mut segments = vec![(slide / v, v)];
        for &h in holds_s {
            segments.push((h, 0.0));
            segments.push((slide / v, v));
        }
        Protocol { segments }
    }

    /// The total duration.
    pub fn duration_s(&self) -> f64 {
        self.segments.iter().map(|s| s.0).sum()
    }

    /// The load point's displacement at t (from 0 at t = 0).
    pub fn load_point_m(&self, t: f64) -> f64 {
        let (mut start, mut x) = (0.0, 0.0);
        for &(d, v) in &self.segments {
            if t <= start + d {
                return x + v * (t - start);
            }
            start += d;
            x += v * d;
        }
        x
    }

    fn check(&self) -> Result<(), RsfSimError> {
        if self.segments.is_empty() {
            return Err(RsfSimError::Protocol("no segments".to_string()));
        }
        for (i, &(d, v)) in self.segments.iter().enumerate() {
            if !(d.is_finite() && d > 0.0) {
                return Err(RsfSimError::Protocol(format!(
                    "segment {i}: duration {d} s: expected a finite duration > 0"
                )));
            }
            if !(v.is_finite() && v >= 0.0) {
                return Err(RsfSimError::Protocol(format!(
                    "segment {i}: load-point speed {v} m/s: expected a finite speed ≥ 0"
                )));
            }
        }
        if self.segments[0].1 <= 0.0 {
            return Err(RsfSimError::Protocol(
                "the first segment's speed is 0: the run starts in steady sliding at that speed, so it must be > 0".to_string(),
            ));
        }
        Ok(())
    }
}

/// The spring–slider.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Slider {
    /// No mass: stiffness over normal force k/N (1/m).
    QuasiStatic { stiffness_per_m: f64 },
    /// Mass (kg), stiffness (N/m) and normal force (N).
    Inertial {
        mass_kg: f64,
        stiffness_n_per_m: f64,
        normal_force_n: f64,
    },
}

impl Slider {
    /// k/N (1/m).
    pub fn stiffness_per_m(&self) -> f64 {
        match *self {
            Slider::QuasiStatic { stiffness_per_m } => stiffness_per_m,
            Slider::Inertial {
                stiffness_n_per_m,
                normal_force_n,
                ..
            } => stiffness_n_per_m / normal_force_n,
        }
    }
}

/// Why a rate-and-state run could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RsfSimError {
    #[error(transparent)]
    Law(#[from] RateStateError),
    #[error("protocol: {0}")]
    Protocol(String),
    #[error("slider `{name}` = {value}: expected {expected}")]
    Slider {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    #[error("the classic law is not defined at v ≤ 0, which a slider with inertia reaches: use the regularised law")]
    ClassicWithInertia,
    #[error("output interval {0} s: expected a finite interval > 0")]
    Interval(f64),
    #[error("{samples:.3e} samples at an output interval of {dt_out} s: at most {MAX_SAMPLES} (use a longer interval)")]
    TooManySamples { samples: f64, dt_out: f64 },
    #[error("the integration failed: {0}")]
    Integration(#[from] StiffError),
    #[error(
        "the slip rate grows without bound at t = {t:.6e} s: k/N = {k:.4e} /m is below the critical stiffness (b − a)/Dc = {kc:.4e} /m, where quasi-static sliding is unstable (stick–slip needs the block's mass: give --mass-kg and the regularised law)"
    )]
    Unstable { t: f64, k: f64, kc: f64 },
}

/// Most samples of a run's output (each costs about 50 bytes and at least
/// one step).
pub const MAX_SAMPLES: usize = 20_000_000;

/// Settings of a run.
#[derive(Debug, Clone, Copy)]
pub struct RunSettings {
    /// Relative tolerance of the integration (default 1e-10).
    pub rtol: f64,
    /// Most steps in all (default 10⁷).
    pub max_steps: usize,
}

impl Default for RunSettings {
    fn default() -> Self {
        RunSettings {
            rtol: 1e-10,
            max_steps: 10_000_000,
        }
    }
}

/// A run's output, one entry per sample.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RsfRun {
    pub t_s: Vec<f64>,
    pub load_point_m: Vec<f64>,
    /// The block's slip from its position at t = 0.
    pub slip_m: Vec<f64>,
    pub mu: Vec<f64>,
    pub v_m_per_s: Vec<f64>,
    /// θᵢ (s) per state variable.
    pub theta_s: Vec<Vec<f64>>,
    pub work: Work,
}

impl RsfRun {
    /// The run as a table: `t_s`, `load_point_m`, `slip_m`, `mu`,
    /// `v_m_per_s`, `theta_s`[, `theta2_s`].
    pub fn into_table(self) -> Table {
        let mut table = Table::new()
            .with("t_s", Column::F64(self.t_s))
            .with("load_point_m", Column::F64(self.load_point_m))
            .with("slip_m", Column::F64(self.slip_m))
            .with("mu", Column::F64(self.mu))
            .with("v_m_per_s", Column::F64(self.v_m_per_s));
        for (i, th) in self.theta_s.into_iter().enumerate() {
            let name = if i == 0 {
                "theta_s".to_string()
            } else {
                format!("theta{}_s", i + 1)
            };
            table = table.with(&name, Column::F64(th));
        }
        table
    }
}

/// The quasi-static slider: y = (μ, ψ…), N = 1 + states.
struct QuasiStatic<'a> {
    law: &'a RateState,
    k: f64,
    v_lp: f64,
}

impl<const N: usize> Stiff<N> for QuasiStatic<'_> {
    fn rhs(&self, y: &SVector<f64, N>) -> Option<SVector<f64, N>> {
        let psi = &y.as_slice()[1..];
        let (v, _, _) = self.law.speed(y[0], psi);
        let mut f = SVector::<f64, N>::zeros();
        f[0] = self.k * (self.v_lp - v);
        for i in 1..N {
            f[i] = self.law.evolution(i - 1, v, y[i]).0;
        }
        f.iter().all(|x| x.is_finite()).then_some(f)
    }

    fn jacobian(&self, y: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let psi = &y.as_slice()[1..];
        let (v, dv_mu, dv_psi) = self.law.speed(y[0], psi);
        let mut j = SMatrix::<f64, N, N>::zeros();
        j[(0, 0)] = -self.k * dv_mu;
        for c in 1..N {
            j[(0, c)] = -self.k * dv_psi[c - 1];
        }
        for r in 1..N {
            let (_, d_psi, d_v) = self.law.evolution(r - 1, v, y[r]);
            j[(r, 0)] = d_v * dv_mu;
            for c in 1..N {
                j[(r, c)] = d_v * dv_psi[c - 1];
            }
            j[(r, r)] += d_psi;
        }
        j
    }
}

/// The slider with inertia: y = (s, v, ψ…), N = 2 + states.
struct Inertial<'a> {
    law: &'a RateState,
    mass: f64,
    k: f64,
    normal: f64,
    v_lp: f64,
}

impl<const N: usize> Stiff<N> for Inertial<'_> {
    fn rhs(&self, y: &SVector<f64, N>) -> Option<SVector<f64, N>> {
        let psi = &y.as_slice()[2..];
        let v = y[1];
        let mut f = SVector::<f64, N>::zeros();
        f[0] = self.v_lp - v;
        f[1] = (self.k * y[0] - self.normal * self.law.mu(v, psi)) / self.mass;
        for i in 2..N {
            f[i] = self.law.evolution(i - 2, v, y[i]).0;
        }
        f.iter().all(|x| x.is_finite()).then_some(f)
    }

    fn jacobian(&self, y: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let psi = &y.as_slice()[2..];
        let v = y[1];
        let (dmu_v, dmu_psi) = self.law.mu_derivatives(v, psi);
        let mut j = SMatrix::<f64, N, N>::zeros();
        j[(0, 1)] = -1.0;
        j[(1, 0)] = self.k / self.mass;
        j[(1, 1)] = -self.normal * dmu_v / self.mass;
        for c in 2..N {
            j[(1, c)] = -self.normal * dmu_psi[c - 2] / self.mass;
        }
        for r in 2..N {
            let (_, d_psi, d_v) = self.law.evolution(r - 2, v, y[r]);
            j[(r, 1)] = d_v;
            j[(r, r)] = d_psi;
        }
        j
    }
}

/// The state of an inertial slider: the spring's stretch s (m), the
/// block's slip rate v (m/s) and ψᵢ of each state variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliderState {
    pub stretch_m: f64,
    pub v_m_per_s: f64,
    pub psi: [f64; crate::model::rsf::MAX_STATES],
}

/// One leg of an inertial `slider` (`Slider::Inertial`) at the constant
/// load-point speed `v_lp` from `start` at t = 0: the state at each of
/// `times` (increasing, ≥ 0), every one a step's end.
///
/// # Errors
/// [`RsfSimError`] for a law or slider that is not one, times that are not
/// increasing from 0, or an integration that fails.
pub fn leg(
    law: &RateState,
    slider: &Slider,
    v_lp: f64,
    start: &SliderState,
    times: &[f64],
    settings: &RunSettings,
) -> Result<Vec<SliderState>, RsfSimError> {
    law.validate()?;
    check_slider(slider, law)?;
    if !matches!(slider, Slider::Inertial { .. }) {
        return Err(RsfSimError::Protocol(
            "a leg from a given state needs a slider with inertia".to_string(),
        ));
    }
    if times.first().is_some_and(|&t| t < 0.0) || !times.windows(2).all(|w| w[1] > w[0]) {
        return Err(RsfSimError::Protocol(format!(
            "{} output times: expected increasing times from 0",
            times.len()
        )));
    }
    match law.states.len() {
        1 => leg_n::<3>(law, slider, v_lp, start, times, settings),
        _ => leg_n::<4>(law, slider, v_lp, start, times, settings),
    }
}

fn leg_n<const N: usize>(
    law: &RateState,
    slider: &Slider,
    v_lp: f64,
    start: &SliderState,
    times: &[f64],
    settings: &RunSettings,
) -> Result<Vec<SliderState>, RsfSimError> {
    let states = N - 2;
    let mut y = SVector::<f64, N>::zeros();
    y[0] = start.stretch_m;
    y[1] = start.v_m_per_s;
    for i in 0..states {
        y[2 + i] = start.psi[i];
    }
    let mut atol = [settings.rtol; 8];
    atol[0] = settings.rtol * start.stretch_m.abs().max(1e-3 * v_lp.abs()).max(1e-300);
    atol[1] = settings.rtol * v_lp.abs().max(1e-300);
    let tol = Tolerance {
        rtol: settings.rtol,
        atol,
        max_steps: settings.max_steps,
    };
    let mut progress = Progress {
        h: times
            .iter()
            .copied()
            .find(|&t| t > 0.0)
            .map_or(1e-6, |t| 0.1 * t),
        work: Work::default(),
    };
    let mut out = Vec::with_capacity(times.len());
    let state_of = |y: &SVector<f64, N>| {
        let mut psi = [0.0; crate::model::rsf::MAX_STATES];
        for (i, p) in psi.iter_mut().enumerate().take(states) {
            *p = y[2 + i];
        }
        SliderState {
            stretch_m: y[0],
            v_m_per_s: y[1],
            psi,
        }
    };
    let targets: Vec<f64> = times.iter().copied().filter(|&t| t > 0.0).collect();
    if times.len() > targets.len() {
        out.push(state_of(&y));
    }
    if targets.is_empty() {
        return Ok(out);
    }
    segment(
        law,
        slider,
        v_lp,
        (0.0, y),
        &targets,
        &tol,
        &mut progress,
        |_, _, y: &SVector<f64, N>| out.push(state_of(y)),
    )?;
    Ok(out)
}

fn check_slider(slider: &Slider, law: &RateState) -> Result<(), RsfSimError> {
    let positive = |name, value: f64| {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(RsfSimError::Slider {
                name,
                value,
                expected: "a finite value > 0",
            })
        }
    };
    match *slider {
        Slider::QuasiStatic { stiffness_per_m } => positive("stiffness_per_m", stiffness_per_m),
        Slider::Inertial {
            mass_kg,
            stiffness_n_per_m,
            normal_force_n,
        } => {
            positive("mass_kg", mass_kg)?;
            positive("stiffness_n_per_m", stiffness_n_per_m)?;
            positive("normal_force_n", normal_force_n)?;
            if law.regularised {
                Ok(())
            } else {
                Err(RsfSimError::ClassicWithInertia)
            }
        }
    }
}

/// Runs `law` on `slider` through `protocol` from steady sliding at the
/// first segment's speed, with output every `dt_out` (from t = 0, and at
/// the end).
///
/// # Errors
/// [`RsfSimError`] for a law, slider or protocol that is not one, or an
/// integration that fails.
pub fn run(
    law: &RateState,
    slider: &Slider,
    protocol: &Protocol,
    dt_out: f64,
    settings: &RunSettings,
) -> Result<RsfRun, RsfSimError> {
    law.validate()?;
    check_slider(slider, law)?;
    protocol.check()?;
    if !(dt_out.is_finite() && dt_out > 0.0) {
        return Err(RsfSimError::Interval(dt_out));
    }
    let end = protocol.duration_s();
    if end / dt_out > MAX_SAMPLES as f64 {
        return Err(RsfSimError::TooManySamples {
            samples: end / dt_out,
            dt_out,
        });
    }
    let count = (end / dt_out).floor() as usize;
    let mut times: Vec<f64> = (0..=count).map(|i| i as f64 * dt_out).collect();
    if end - times[times.len() - 1] > 1e-9 * dt_out {
        times.push(end);
    }
    run_at(law, slider, protocol, &times, settings)
}

/// [`run`] with output at the given times (increasing, from 0, at most the
/// protocol's duration).
///
/// # Errors
/// As [`run`], and [`RsfSimError::Interval`] for times that are not so.
pub fn run_at(
    law: &RateState,
    slider: &Slider,
    protocol: &Protocol,
    times: &[f64],
    settings: &RunSettings,
) -> Result<RsfRun, RsfSimError> {
    law.validate()?;
    check_slider(slider, law)?;
    protocol.check()?;
    let end = protocol.duration_s();
    let ordered = times.windows(2).all(|w| w[1] > w[0]);
    if times.is_empty()
        || !ordered
        || times[0] < 0.0
        || times[times.len() - 1] > end * (1.0 + 1e-12)
    {
        return Err(RsfSimError::Protocol(format!(
            "{} output times: expected increasing times within the protocol's 0 … {end} s",
            times.len()
        )));
    }
    let result = match (slider, law.states.len()) {
        (Slider::QuasiStatic { .. }, 1) => solve::<2>(law, slider, protocol, times, settings),
        (Slider::QuasiStatic { .. }, _) => solve::<3>(law, slider, protocol, times, settings),
        (Slider::Inertial { .. }, 1) => solve::<3>(law, slider, protocol, times, settings),
        (Slider::Inertial { .. }, _) => solve::<4>(law, slider, protocol, times, settings),
    };
    // Quasi-static sliding below the critical stiffness runs away to
    // infinite slip rate in finite time: say so rather than that the steps
    // collapsed.
    let (k, kc) = (slider.stiffness_per_m(), law.critical_stiffness_per_m());
    match result {
        Err(RsfSimError::Integration(
            StiffError::StepTooSmall { t, .. }
            | StiffError::Undefined { t }
            | StiffError::TooManySteps { t, .. },
        )) if matches!(slider, Slider::QuasiStatic { .. }) && k < kc => {
            Err(RsfSimError::Unstable { t, k, kc })
        }
        other => other,
    }
}

/// Steady sliding at the first segment's speed, and the absolute
/// tolerances of the unknowns (the spring's stretch and the speed in their
/// own scales).
fn initial_state<const N: usize>(
    law: &RateState,
    slider: &Slider,
    protocol: &Protocol,
    rtol: f64,
) -> (SVector<f64, N>, [f64; 8]) {
    let v_start = protocol.segments[0].1;
    let psi0 = law.steady_psi(v_start);
    let mu_start = law.steady_mu(v_start);
    let inertial = matches!(slider, Slider::Inertial { .. });
    let offset = if inertial { 2 } else { 1 };
    let mut y = SVector::<f64, N>::zeros();
    let mut atol = [rtol; 8];
    let vmax = protocol.segments.iter().fold(0.0f64, |m, s| m.max(s.1));
    match *slider {
        Slider::QuasiStatic { .. } => y[0] = mu_start,
        Slider::Inertial {
            stiffness_n_per_m,
            normal_force_n,
            ..
        } => {
            // The spring holds the steady friction.
            y[0] = mu_start * normal_force_n / stiffness_n_per_m;
            y[1] = v_start;
            atol[0] = rtol * y[0].abs().max(f64::MIN_POSITIVE);
            atol[1] = rtol * vmax;
        }
    }
    for (i, p) in psi0.iter().enumerate() {
        y[offset + i] = *p;
    }
    (y, atol)
}

/// One segment of the protocol at load-point speed `v_lp` from (t, y)
/// through `targets`, each reported to `keep`.
#[allow(clippy::too_many_arguments)]
fn segment<const N: usize>(
    law: &RateState,
    slider: &Slider,
    v_lp: f64,
    (t, y): (f64, SVector<f64, N>),
    targets: &[f64],
    tol: &Tolerance,
    progress: &mut Progress,
    keep: impl FnMut(usize, f64, &SVector<f64, N>),
) -> Result<SVector<f64, N>, StiffError> {
    match *slider {
        Slider::Inertial {
            mass_kg,
            stiffness_n_per_m,
            normal_force_n,
        } => {
            let system = Inertial {
                law,
                mass: mass_kg,
                k: stiffness_n_per_m,
                normal: normal_force_n,
                v_lp,
            };
            integrate(&system, t, y, targets, tol, progress, keep)
        }
        Slider::QuasiStatic { .. } => {
            let system = QuasiStatic {
                law,
                k: slider.stiffness_per_m(),
                v_lp,
            };
            integrate(&system, t, y, targets, tol, progress, keep)
        }
    }
}

fn solve<const N: usize>(
    law: &RateState,
    slider: &Slider,
    protocol: &Protocol,
    times: &[f64],
    settings: &RunSettings,
) -> Result<RsfRun, RsfSimError> {
    let v_start = protocol.segments[0].1;
    let mu_start = law.steady_mu(v_start);
    let k_per_m = slider.stiffness_per_m();
    let inertial = matches!(slider, Slider::Inertial { .. });
    let offset = if inertial { 2 } else { 1 };
    let (mut y, atol) = initial_state::<N>(law, slider, protocol, settings.rtol);
    let s_start = y[0];
    let tol = Tolerance {
        rtol: settings.rtol,
        atol,
        max_steps: settings.max_steps,
    };
    let n_states = law.states.len();
    let mut out = RsfRun {
        theta_s: vec![Vec::with_capacity(times.len()); n_states],
        ..RsfRun::default()
    };
    let record = |t: f64, y: &SVector<f64, N>, out: &mut RsfRun| {
        let x_lp = protocol.load_point_m(t);
        let psi = &y.as_slice()[offset..offset + n_states];
        let (mu, v, slip) = if inertial {
            let v = y[1];
            (law.mu(v, psi), v, x_lp - (y[0] - s_start))
        } else {
            let v = law.speed(y[0], psi).0;
            (y[0], v, x_lp - (y[0] - mu_start) / k_per_m)
        };
        out.t_s.push(t);
        out.load_point_m.push(x_lp);
        out.slip_m.push(slip);
        out.mu.push(mu);
        out.v_m_per_s.push(v);
        for (i, th) in out.theta_s.iter_mut().enumerate() {
            th.push(law.theta_of_psi(i, psi[i]));
        }
    };
    let mut t = 0.0;
    let mut progress = Progress {
        h: 1e-3 * protocol.segments[0].0,
        work: Work::default(),
    };
    let mut next = 0;
    if times[0] == 0.0 {
        record(0.0, &y, &mut out);
        next = 1;
    }
    for (index, &(duration, v_lp)) in protocol.segments.iter().enumerate() {
        let last = index + 1 == protocol.segments.len();
        let end = if last {
            times[times.len() - 1].max(t)
        } else {
            t + duration
        };
        // The samples inside this segment, then its end.
        let mut targets: Vec<f64> = Vec::new();
        while next < times.len() && (times[next] <= end || last) {
            targets.push(times[next]);
            next += 1;
        }
        let recorded = targets.len();
        if targets.last().is_none_or(|&l| l < end) {
            targets.push(end);
        }
        let mut samples: Vec<(f64, SVector<f64, N>)> = Vec::with_capacity(recorded);
        let keep = |i: usize, t: f64, y: &SVector<f64, N>| {
            if i < recorded {
                samples.push((t, *y));
            }
        };
        y = segment(
            law,
            slider,
            v_lp,
            (t, y),
            &targets,
            &tol,
            &mut progress,
            keep,
        )?;
        for (ts, ys) in &samples {
            record(*ts, ys, &mut out);
        }
        t = end;
        if next >= times.len() {
            break;
        }
    }
    out.work = progress.work;
    Ok(out)
}

#[cfg(test)]
mod tests;
