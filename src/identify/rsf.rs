//! Inversion of velocity steps and slide-hold-slide tests for
//! rate-and-state parameters (what xlook's `rsfit` and RSFit3000 do), by
//! the one least-squares layer ([`super::lsq`]) on the exact quasi-static
//! simulation ([`crate::simulate::rsf`]).
//!
//! The data are friction μᵢ at times tᵢ with the load point's
//! displacement; the protocol is the load point's piecewise-constant speed
//! (given, or for a single velocity step found in the data: the
//! displacement's two-line fit with the best breakpoint). The model is the
//! spring–slider from steady sliding at the first speed,
//!
//! ```text
//! μ̂(t) = μ_rsf(t; μ0, a, b₁, Dc₁[, b₂, Dc₂], k) + c·(x_lp(t) − x_lp(t₀))
//! ```
//!
//! with v0 the first segment's speed (so μ0 is the steady friction before
//! the step), μ0 the mean friction before the first change of speed (with
//! a detrend, the intercept of its line against displacement) or fitted, the stiffness k/N (1/m) given or fitted, and the detrend slope c
//! optional. Internal coordinates: a, Dcᵢ and k through their logarithm, bᵢ,
//! μ0 and c linear. The Jacobian is by central differences of simulations
//! at rtol 1e-11. Standard errors are s²·(JᵀJ)⁻¹ with s² the residual
//! variance (the reduced χ² is then 1 by construction; `chi_square` is
//! Σrᵢ²/σ² for a given σ, else with σ = s).
//!
//! The b–Dc valley of these fits is long and flat: the solve stops on the
//! Gauss–Newton step (the parameters would move by less than √tolerance
//! standard errors), never on a relative change of χ².

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::lsq::{self, Coord};
use crate::model::rsf::{Evolution, RateState, StateParams};
use crate::simulate::rsf::{run_at, Protocol, RsfSimError, RunSettings, Slider};

/// What is fitted besides a, b and Dc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InvertOptions {
    pub evolution: Evolution,
    /// 1 or 2 state variables.
    pub states: usize,
    /// k/N (1/m): `None` to fit it.
    pub stiffness_per_m: Option<f64>,
    /// Fit μ0 (else the mean friction before the first change of speed).
    pub fit_mu0: bool,
    /// Fit a linear trend in load-point displacement.
    pub detrend: bool,
    /// The noise σ of μ, for χ² (else the residuals' RMS).
    pub sigma: Option<f64>,
    pub max_iters: u64,
    /// The Gauss–Newton step's gain at which the solve stops (× cost/dof).
    pub tolerance: f64,
}

impl Default for InvertOptions {
    fn default() -> Self {
        InvertOptions {
            evolution: Evolution::Ageing,
            states: 1,
            stiffness_per_m: None,
            fit_mu0: false,
            detrend: false,
            sigma: None,
            max_iters: 100,
            tolerance: 1e-10,
        }
    }
}

/// Why an inversion could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InvertError {
    #[error("{what}: {n} values against {expected} times")]
    Length {
        what: &'static str,
        n: usize,
        expected: usize,
    },
    #[error("{what} at sample {index} is {value}: expected a finite number")]
    NonFinite {
        what: &'static str,
        index: usize,
        value: f64,
    },
    #[error("times must increase: sample {index} at {value} s")]
    Times { index: usize, value: f64 },
    #[error("{n} samples for {p} parameters: at least {needed} are needed")]
    TooFew { n: usize, p: usize, needed: usize },
    #[error("no velocity step in the load-point displacement: {0}")]
    NoStep(String),
    #[error("option `{name}` = {value}: expected {expected}")]
    Option {
        name: &'static str,
        value: String,
        expected: &'static str,
    },
    #[error("the starting model does not simulate: {0}")]
    Start(RsfSimError),
}

/// A velocity-step (or slide-hold-slide) record.
#[derive(Debug, Clone, Copy)]
pub struct StepData<'a> {
    pub t_s: &'a [f64],
    pub load_point_m: &'a [f64],
    pub mu: &'a [f64],
}

/// One fitted parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Fitted {
    pub value: f64,
    pub stderr: f64,
}

/// The result of an inversion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RsfFit {
    /// The fitted law (v0 the first segment's speed).
    pub law: RateState,
    /// Every parameter (μ0, a, b1, dc1_m[, b2, dc2_m], stiffness_per_m,
    /// detrend_per_m), fitted ones with standard errors (0 for fixed ones).
    pub params: BTreeMap<String, Fitted>,
    pub fitted: Vec<String>,
    /// Correlations of the fitted parameters, keyed `p:q`.
    pub correlation: BTreeMap<String, f64>,
    /// The protocol (duration s, load-point speed m/s).
    pub protocol: Vec<(f64, f64)>,
    pub n: usize,
    pub dof: usize,
    pub rmse: f64,
    pub chi_square: f64,
    pub reduced_chi_square: f64,
    pub iterations: u64,
    pub converged: bool,
    /// The residuals' lag-1 autocorrelation r: the standard errors assume
    /// independent noise (r ≈ 0); with AR(1) noise they are too small by
    /// about √((1 + r)/(1 − r)), `stderr_inflation`.
    pub residual_lag1_correlation: f64,
    pub stderr_inflation: f64,
    /// The fitted model at the data's times (detrend included).
    #[serde(skip)]
    pub predicted: Vec<f64>,
    pub warnings: Vec<String>,
}

/// The speeds and breakpoint of a single velocity step in a load-point
/// displacement: the two-line least-squares fit whose breakpoint leaves the
/// smallest residual (each line on at least 10 % of the samples).
///
/// # Errors
/// [`InvertError::NoStep`] when the two speeds are not distinct and
/// positive.
pub fn find_step(t: &[f64], x: &[f64]) -> Result<Protocol, InvertError> {
    let n = t.len();
    if n < 20 {
        return Err(InvertError::NoStep(format!("{n} samples are too few")));
    }
    // Prefix sums for the lines' normal equations.
    let mut s = vec![[0.0f64; 5]; n + 1];
    for i in 0..n {
        let (ti, xi) = (t[i] - t[0], x[i] - x[0]);
        s[i + 1] = [
            s[i][0] + 1.0,
            s[i][1] + ti,
            s[i][2] + ti * ti,
            s[i][3] + xi,
            s[i][4] + ti * xi,
        ];
    }
    let line = |lo: usize, hi: usize| {
        let d: Vec<f64> = (0..5).map(|k| s[hi][k] - s[lo][k]).collect();
        let det = d[0] * d[2] - d[1] * d[1];
        let slope = (d[0] * d[4] - d[1] * d[3]) / det;
        let icpt = (d[3] - slope * d[1]) / d[0];
        let ss: f64 = (lo..hi)
            .map(|i| (x[i] - x[0] - icpt - slope * (t[i] - t[0])).powi(2))
            .sum();
        (slope, icpt, ss)
    };
    let margin = n / 10;
    let stride = (n / 400).max(1);
    let mut best = (f64::INFINITY, 0, [0.0; 4]);
    for k in (margin..n - margin).step_by(stride) {
        let (v1, c1, s1) = line(0, k);
        let (v2, c2, s2) = line(k, n);
        if s1 + s2 < best.0 {
            best = (s1 + s2, k, [v1, c1, v2, c2]);
        }
    }
    let (_, k, [v1, c1, v2, c2]) = best;
    if !(v1 > 0.0 && v2 > 0.0) || (v2 / v1 - 1.0).abs() < 0.2 {
        return Err(InvertError::NoStep(format!(
            "the best two-line fit gives speeds {v1:.4e} and {v2:.4e} m/s (expected two positive speeds at least 20 % apart)"
        )));
    }
    // The lines' intersection: the step to a fraction of a sample, when
    // it lies within a sample of the best breakpoint.
    let cross = (c2 - c1) / (v1 - v2);
    let mid = 0.5 * (t[k - 1] + t[k]) - t[0];
    let t_step = if (cross - mid).abs() <= t[k] - t[k - 1] {
        cross
    } else {
        mid
    };
    Ok(Protocol {
        segments: vec![(t_step, v1), (t[n - 1] - t[0] - t_step, v2)],
    })
}

/// The parameters' layout in the internal coordinates.
#[derive(Debug, Clone)]
struct Layout {
    names: Vec<&'static str>,
    coords: Vec<Coord>,
}

/// The least-squares problem.
struct Inversion<'a> {
    data: StepData<'a>,
    protocol: Protocol,
    times: Vec<f64>,
    options: InvertOptions,
    layout: Layout,
    mu0_fixed: f64,
    v0: f64,
    settings: RunSettings,
}

const NAMES: [&str; 8] = [
    "mu0",
    "a",
    "b1",
    "dc1_m",
    "b2",
    "dc2_m",
    "stiffness_per_m",
    "detrend_per_m",
];

impl Inversion<'_> {
    /// Every parameter's value at x (fixed ones included), in `NAMES` order.
    fn values(&self, x: &[f64]) -> [f64; 8] {
        let mut v = [
            self.mu0_fixed,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            self.options.stiffness_per_m.unwrap_or(0.0),
            0.0,
        ];
        for (j, name) in self.layout.names.iter().enumerate() {
            let k = NAMES.iter().position(|n| n == name).expect("a known name");
            v[k] = self.layout.coords[j].theta(x[j]);
        }
        v
    }

    fn law(&self, v: &[f64; 8]) -> RateState {
        let mut states = vec![StateParams {
            b: v[2],
            dc_m: v[3],
        }];
        if self.options.states == 2 {
            states.push(StateParams {
                b: v[4],
                dc_m: v[5],
            });
        }
        RateState {
            mu0: v[0],
            a: v[1],
            v0_m_per_s: self.v0,
            states,
            evolution: self.options.evolution,
            regularised: false,
        }
    }

    /// The model at the data's times, or why it does not simulate.
    fn predict(&self, x: &[f64]) -> Result<Vec<f64>, RsfSimError> {
        let v = self.values(x);
        let law = self.law(&v);
        let slider = Slider::QuasiStatic {
            stiffness_per_m: v[6],
        };
        let run = run_at(&law, &slider, &self.protocol, &self.times, &self.settings)?;
        let x0 = self.data.load_point_m[0];
        Ok(run
            .mu
            .iter()
            .zip(self.data.load_point_m)
            .map(|(m, xl)| m + v[7] * (xl - x0))
            .collect())
    }

    fn residuals(&self, x: &[f64]) -> Option<Vec<f64>> {
        let p = self.predict(x).ok()?;
        Some(p.iter().zip(self.data.mu).map(|(a, b)| a - b).collect())
    }

    /// The Jacobian by central differences (the simulations in parallel).
    fn jacobian(&self, x: &[f64]) -> Option<DMatrix<f64>> {
        use rayon::prelude::*;
        let p = x.len();
        let h = 1e-5;
        let columns: Vec<Option<Vec<f64>>> = (0..p)
            .into_par_iter()
            .map(|j| {
                let mut xp = x.to_vec();
                let mut xm = x.to_vec();
                xp[j] += h;
                xm[j] -= h;
                let (rp, rm) = (self.predict(&xp).ok()?, self.predict(&xm).ok()?);
                Some(
                    rp.iter()
                        .zip(&rm)
                        .map(|(a, b)| (a - b) / (2.0 * h))
                        .collect(),
                )
            })
            .collect();
        let n = self.times.len();
        let mut jac = DMatrix::zeros(n, p);
        for (j, c) in columns.into_iter().enumerate() {
            let c = c?;
            for i in 0..n {
                jac[(i, j)] = c[i];
            }
        }
        Some(jac)
    }
}

impl lsq::Problem for Inversion<'_> {
    type Point = Vec<f64>;
    type Eval = Option<Vec<f64>>;
    type Normal = lsq::Dense;
    type Error = ();

    fn evaluate(&mut self, x: &Vec<f64>) -> (f64, Option<Vec<f64>>) {
        match self.residuals(x) {
            Some(r) => (0.5 * r.iter().map(|v| v * v).sum::<f64>(), Some(r)),
            None => (f64::INFINITY, None),
        }
    }

    fn normal(&mut self, x: &Vec<f64>, at: &Option<Vec<f64>>) -> Result<lsq::Dense, ()> {
        let r = at.as_ref().ok_or(())?;
        let jac = self.jacobian(x).ok_or(())?;
        Ok(lsq::Dense {
            h: jac.transpose() * &jac,
            g: jac.transpose() * DVector::from_column_slice(r),
        })
    }

    fn apply(&self, x: &Vec<f64>, step: &DVector<f64>) -> Vec<f64> {
        x.iter()
            .zip(step.iter())
            .zip(&self.layout.coords)
            .map(|((u, d), c)| (u + d).clamp(c.lo, c.hi))
            .collect()
    }
}

fn check(data: &StepData<'_>, options: &InvertOptions) -> Result<(), InvertError> {
    let n = data.t_s.len();
    for (what, col) in [("load point", data.load_point_m), ("friction", data.mu)] {
        if col.len() != n {
            return Err(InvertError::Length {
                what,
                n: col.len(),
                expected: n,
            });
        }
    }
    for (what, col) in [
        ("time", data.t_s),
        ("load point", data.load_point_m),
        ("friction", data.mu),
    ] {
        if let Some((index, &value)) = col.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(InvertError::NonFinite { what, index, value });
        }
    }
    if let Some(i) = (1..n).find(|&i| data.t_s[i] <= data.t_s[i - 1]) {
        return Err(InvertError::Times {
            index: i,
            value: data.t_s[i],
        });
    }
    if !(1..=2).contains(&options.states) {
        return Err(InvertError::Option {
            name: "states",
            value: options.states.to_string(),
            expected: "1 or 2",
        });
    }
    if let Some(k) = options.stiffness_per_m {
        if !(k.is_finite() && k > 0.0) {
            return Err(InvertError::Option {
                name: "stiffness_per_m",
                value: k.to_string(),
                expected: "a stiffness over normal force > 0 (1/m)",
            });
        }
    }
    if let Some(s) = options.sigma {
        if !(s.is_finite() && s > 0.0) {
            return Err(InvertError::Option {
                name: "sigma",
                value: s.to_string(),
                expected: "a noise level > 0",
            });
        }
    }
    Ok(())
}

/// Starting values of a slide-hold-slide record from its first hold
/// (segment `hold`): the stiffness from the reloading slope after it (the
/// block still stuck, dμ/dx_lp ≈ k), Dc a twentieth of the slide before
/// it, b from the peak's rise over the steady friction before the hold,
/// Δμ ≈ b·ln(t_h·v/Dc) (ageing, stiff machine), and a = 0.8·b.
fn starts_after_hold(data: &StepData<'_>, protocol: &Protocol, hold: usize, mu0: f64) -> [f64; 5] {
    let t0 = data.t_s[0];
    let n = data.t_s.len();
    let start_of = |i: usize| protocol.segments[..i].iter().map(|s| s.0).sum::<f64>();
    let (t_hold, v) = (
        protocol.segments[hold].0,
        protocol.segments[hold.saturating_sub(1)].1,
    );
    let slide = protocol.segments[hold.saturating_sub(1)].0 * v;
    let reload = start_of(hold + 1);
    let next_end = start_of(hold + 2);
    let after: Vec<usize> = (0..n)
        .filter(|&i| data.t_s[i] - t0 > reload && data.t_s[i] - t0 <= next_end)
        .collect();
    let peak = after
        .iter()
        .copied()
        .max_by(|&i, &j| data.mu[i].total_cmp(&data.mu[j]));
    let dc = (slide / 20.0).max(1e-9);
    let (rise, k) = match (peak, after.first()) {
        (Some(p), Some(&f)) => {
            let rise = (data.mu[p] - mu0).max(1e-6);
            // The first fifth of the climb to the peak.
            let target = data.mu[f] + 0.2 * (data.mu[p] - data.mu[f]);
            let q = after
                .iter()
                .copied()
                .find(|&i| data.mu[i] >= target)
                .unwrap_or(p);
            let dx = data.load_point_m[q] - data.load_point_m[f];
            let k = if dx > 0.0 {
                (data.mu[q] - data.mu[f]) / dx
            } else {
                100.0 / dc
            };
            (rise, k.max(1e-3 / dc))
        }
        _ => (1e-3, 100.0 / dc),
    };
    let b = rise / (t_hold * v / dc).max(2.0).ln();
    [0.8 * b, b, dc, k, mu0]
}

/// Starting values from the record's features: the direct effect (the
/// peak after the first change of speed), the evolution (the friction at
/// the end against before), the decay distance (the slip to 63 % of the
/// way from the peak to the end), and the stiffness from the loading slope
/// right after the change.
fn starts(data: &StepData<'_>, protocol: &Protocol, mu0: f64) -> [f64; 5] {
    let (d1, v1) = protocol.segments[0];
    let v2 = protocol.segments[1].1;
    let t0 = data.t_s[0];
    let n = data.t_s.len();
    let after: Vec<usize> = (0..n).filter(|&i| data.t_s[i] - t0 > d1).collect();
    let ln = (v2 / v1).ln();
    let up = ln > 0.0;
    let extreme = after
        .iter()
        .copied()
        .max_by(|&i, &j| {
            let (a, b) = (data.mu[i], data.mu[j]);
            if up {
                a.total_cmp(&b)
            } else {
                b.total_cmp(&a)
            }
        })
        .unwrap_or(n - 1);
    let tail = &data.mu[n - (n / 20).max(1)..];
    let end = tail.iter().sum::<f64>() / tail.len() as f64;
    let a = ((data.mu[extreme] - mu0) / ln).abs().max(1e-4);
    let b = (a - (end - mu0) / ln).max(0.1 * a);
    let target = end + (data.mu[extreme] - end) / std::f64::consts::E;
    let decay = after
        .iter()
        .copied()
        .filter(|&i| i > extreme)
        .find(|&i| (data.mu[i] - target) * (data.mu[extreme] - target) <= 0.0)
        .unwrap_or(n - 1);
    let dc = (data.load_point_m[decay] - data.load_point_m[extreme])
        .abs()
        .max(1e-3 * (data.load_point_m[n - 1] - data.load_point_m[0]).abs());
    // Loading: dμ/dx_lp ≈ k·(1 − v1/v2) before the slip catches up.
    let first = after.first().copied().unwrap_or(0);
    let dx = (data.load_point_m[extreme] - data.load_point_m[first]).abs();
    let k = if dx > 0.0 {
        ((data.mu[extreme] - data.mu[first]).abs() / dx / (1.0 - v1 / v2).abs()).max(1e-3 / dc)
    } else {
        10.0 * b / dc
    };
    [a, b, dc, k, end]
}

/// The steady friction before the first change of speed (at duration
/// `d1`): its mean, or with a detrend the intercept at the first sample of
/// its line against load-point displacement, with that line's slope (the
/// trend's start).
fn before_the_change(data: &StepData<'_>, d1: f64, detrend: bool) -> (f64, f64) {
    let t0 = data.t_s[0];
    let idx: Vec<usize> = (0..data.t_s.len())
        .filter(|&i| data.t_s[i] - t0 <= d1)
        .collect();
    if idx.len() < 2 {
        return (data.mu[0], 0.0);
    }
    let m = idx.len() as f64;
    let x0 = data.load_point_m[0];
    let mean_x = idx.iter().map(|&i| data.load_point_m[i] - x0).sum::<f64>() / m;
    let mean_mu = idx.iter().map(|&i| data.mu[i]).sum::<f64>() / m;
    if !detrend {
        return (mean_mu, 0.0);
    }
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &i in &idx {
        let dx = data.load_point_m[i] - x0 - mean_x;
        sxy += dx * (data.mu[i] - mean_mu);
        sxx += dx * dx;
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (mean_mu - slope * mean_x, slope)
}

/// The fitted parameters' names, internal coordinates and starting values.
fn layout_and_start(
    data: &StepData<'_>,
    protocol: &Protocol,
    mu0: f64,
    trend: f64,
    options: &InvertOptions,
) -> (Layout, Vec<f64>) {
    let hold = protocol.segments.iter().position(|s| s.1 == 0.0);
    let [a, b, dc, k, _] = match hold {
        Some(h) => starts_after_hold(data, protocol, h, mu0),
        None => starts(data, protocol, mu0),
    };
    let mut names = vec!["a", "b1", "dc1_m"];
    let mut coords = vec![Coord::log(a, 1e3), Coord::linear(a), Coord::log(dc, 1e4)];
    let mut start = vec![a, b, dc];
    if options.states == 2 {
        names.extend(["b2", "dc2_m"]);
        coords.extend([Coord::linear(a), Coord::log(10.0 * dc, 1e4)]);
        start[1] = 0.5 * b;
        start.extend([0.5 * b, 10.0 * dc]);
    }
    if options.fit_mu0 {
        names.push("mu0");
        coords.push(Coord::linear(a));
        start.push(mu0);
    }
    if options.stiffness_per_m.is_none() {
        names.push("stiffness_per_m");
        coords.push(Coord::log(k, 1e4));
        start.push(k);
    }
    if options.detrend {
        let span = (data.load_point_m[data.t_s.len() - 1] - data.load_point_m[0]).abs();
        names.push("detrend_per_m");
        coords.push(Coord::linear(a / span.max(f64::MIN_POSITIVE)));
        start.push(trend);
    }
    (Layout { names, coords }, start)
}

/// The start `x0`, or when it runs away (a stiffness below the critical
/// one from the features) the first of stiffer springs, then smaller state
/// effects, that simulates; with its evaluation.
fn first_start_that_runs(
    problem: &mut Inversion<'_>,
    x0: Vec<f64>,
) -> (Vec<f64>, (f64, Option<Vec<f64>>)) {
    let mut x0 = x0;
    let mut start_eval = lsq::Problem::evaluate(problem, &x0);
    if !start_eval.0.is_finite() {
        let k_at = problem
            .layout
            .names
            .iter()
            .position(|n| *n == "stiffness_per_m");
        let b_at = problem.layout.names.iter().position(|n| *n == "b1");
        let mut tries: Vec<Vec<f64>> = Vec::new();
        for factor in [3.0f64, 10.0, 30.0, 100.0] {
            if let Some(j) = k_at {
                let mut x = x0.clone();
                x[j] += factor.ln();
                tries.push(x);
            }
        }
        for factor in [0.5, 0.2] {
            if let Some(j) = b_at {
                let mut x = x0.clone();
                x[j] *= factor;
                tries.push(x);
            }
        }
        for x in tries {
            let e = lsq::Problem::evaluate(problem, &x);
            if e.0.is_finite() {
                (x0, start_eval) = (x, e);
                break;
            }
        }
    }
    (x0, start_eval)
}

/// Inverts a velocity-step (or slide-hold-slide) record for rate-and-state
/// parameters; `protocol` is found with [`find_step`] when not given.
///
/// # Errors
/// [`InvertError`] for bad data or options, a record without a step, or a
/// start that does not simulate.
pub fn invert(
    data: &StepData<'_>,
    protocol: Option<&Protocol>,
    options: &InvertOptions,
) -> Result<RsfFit, InvertError> {
    check(data, options)?;
    let protocol = match protocol {
        Some(p) => p.clone(),
        None => find_step(data.t_s, data.load_point_m)?,
    };
    if protocol.segments.len() < 2 {
        return Err(InvertError::NoStep(
            "the protocol has one speed: nothing to invert".to_string(),
        ));
    }
    let t0 = data.t_s[0];
    let (d1, v0) = protocol.segments[0];
    let (mu0, trend) = before_the_change(data, d1, options.detrend);
    let (layout, start) = layout_and_start(data, &protocol, mu0, trend, options);
    let names = &layout.names;
    let n = data.t_s.len();
    let p = names.len();
    if n < 2 * p + 2 {
        return Err(InvertError::TooFew {
            n,
            p,
            needed: 2 * p + 2,
        });
    }
    let x0: Vec<f64> = layout
        .coords
        .iter()
        .zip(&start)
        .map(|(c, &v)| c.internal(v))
        .collect();
    let end = protocol.duration_s();
    let times: Vec<f64> = data.t_s.iter().map(|t| (t - t0).min(end)).collect();
    let mut problem = Inversion {
        data: *data,
        protocol,
        times,
        options: *options,
        layout,
        mu0_fixed: mu0,
        v0,
        settings: RunSettings {
            rtol: 1e-11,
            ..RunSettings::default()
        },
    };
    let (x0, start_eval) = first_start_that_runs(&mut problem, x0);
    if !start_eval.0.is_finite() {
        let e = problem
            .predict(&x0)
            .err()
            .unwrap_or(RsfSimError::Protocol("a non-finite friction".to_string()));
        return Err(InvertError::Start(e));
    }
    // The simulations' accuracy (rtol 1e-11 of μ) bounds what can be
    // fitted: residuals of 1e-10·|μ| are round-off.
    let mean_mu = data.mu.iter().map(|m| m.abs()).sum::<f64>() / n as f64;
    let settings = lsq::Options {
        max_iters: options.max_iters,
        tolerance: options.tolerance,
        dof: (n - p) as f64,
        lambda: 1e-3,
        max_rejected: 30,
        cost_floor: 0.5 * n as f64 * (1e-10 * mean_mu).powi(2),
        settled: None,
    };
    let solution = match lsq::solve(&mut problem, x0.clone(), start_eval, &settings) {
        Ok(s) => s,
        Err(()) => {
            return Err(InvertError::Start(RsfSimError::Protocol(
                "the Jacobian could not be computed at the start".to_string(),
            )))
        }
    };
    Ok(summarise(&problem, &solution))
}

/// A lag-1 autocorrelation of the residuals above this is warned about:
/// the standard errors are then too small by more than √3.
const RESIDUALS_CORRELATED: f64 = 0.5;

/// The lag-1 autocorrelation of a series (0 for fewer than 3 values).
fn lag1_correlation(r: &[f64]) -> f64 {
    let n = r.len();
    if n < 3 {
        return 0.0;
    }
    let m = r.iter().sum::<f64>() / n as f64;
    let var: f64 = r.iter().map(|x| (x - m).powi(2)).sum();
    if var <= 0.0 {
        return 0.0;
    }
    r.windows(2).map(|w| (w[0] - m) * (w[1] - m)).sum::<f64>() / var
}

/// The standard errors and correlations of the fitted parameters at x
/// (with the warnings of the layer's information matrix).
fn uncertainty(
    problem: &Inversion<'_>,
    x: &[f64],
    s2: f64,
    warnings: &mut Vec<String>,
) -> (BTreeMap<String, f64>, BTreeMap<String, f64>) {
    let names = &problem.layout.names;
    let p = names.len();
    match problem.jacobian(x) {
        Some(jac) => {
            let info = lsq::Information::of_jacobian(&jac);
            let dtheta: Vec<f64> = (0..p)
                .map(|j| problem.layout.coords[j].dtheta(x[j]))
                .collect();
            let to_theta = info.to_theta(&dtheta);
            let values = problem.values(x);
            let block = lsq::Block {
                label: "rate-and-state",
                names,
                index: (0..p).collect(),
                theta: names
                    .iter()
                    .map(|nm| values[NAMES.iter().position(|q| q == nm).expect("known")])
                    .collect(),
                at_bound: (0..p)
                    .map(|j| problem.layout.coords[j].at_bound(x[j]))
                    .collect(),
            };
            let u = info.block(s2, &to_theta, &block, &lsq::DATA);
            let correlation = u.correlation_by_pair();
            warnings.extend(u.warnings);
            (u.stderr, correlation)
        }
        None => {
            warnings.push(
                "the Jacobian at the optimum could not be computed: no standard errors".to_string(),
            );
            (
                names
                    .iter()
                    .map(|n| (n.to_string(), f64::INFINITY))
                    .collect(),
                BTreeMap::new(),
            )
        }
    }
}

/// The fit's parameters, errors, correlations and warnings at the optimum.
fn summarise(problem: &Inversion<'_>, solution: &lsq::Solution<Inversion<'_>>) -> RsfFit {
    let x = &solution.x;
    let names = &problem.layout.names;
    let p = names.len();
    let n = problem.times.len();
    let dof = n - p;
    let residuals = solution.eval.clone().unwrap_or_default();
    let rss: f64 = residuals.iter().map(|r| r * r).sum();
    let s2 = rss / dof as f64;
    let mut warnings = Vec::new();
    let (stderr, correlation) = uncertainty(problem, x, s2, &mut warnings);
    if solution.stop == lsq::Stop::MaxIters {
        warnings.push(format!(
            "the solver stopped at max_iters = {} before converging; the parameters may not be at the optimum",
            problem.options.max_iters
        ));
    }
    if solution.stop == lsq::Stop::Stalled {
        warnings.push("the solver stopped: no step lowers the cost further".to_string());
    }
    let values = problem.values(x);
    let law = problem.law(&values);
    let mut params = BTreeMap::new();
    for (k, name) in NAMES.iter().enumerate() {
        let relevant = match *name {
            "b2" | "dc2_m" => problem.options.states == 2,
            "detrend_per_m" => problem.options.detrend,
            _ => true,
        };
        if relevant {
            params.insert(
                name.to_string(),
                Fitted {
                    value: values[k],
                    stderr: stderr.get(*name).copied().unwrap_or(0.0),
                },
            );
        }
    }
    let sigma2 = problem.options.sigma.map_or(s2, |s| s * s);
    let predicted = problem.predict(x).unwrap_or_default();
    let r1 = lag1_correlation(&residuals);
    let inflation = ((1.0 + r1.max(0.0)) / (1.0 - r1.max(0.0)).max(1e-12)).sqrt();
    if r1 > RESIDUALS_CORRELATED {
        warnings.push(format!(
            "the residuals are correlated from sample to sample (lag-1 r = {r1:.3}): the model leaves structure in the record, and the standard errors, which assume independent noise (statistical only), are too small by about a factor {inflation:.1}"
        ));
    }
    RsfFit {
        law,
        params,
        fitted: names.iter().map(|s| s.to_string()).collect(),
        correlation,
        protocol: problem.protocol.segments.clone(),
        n,
        dof,
        rmse: (rss / n as f64).sqrt(),
        chi_square: rss / sigma2,
        reduced_chi_square: rss / sigma2 / dof as f64,
        iterations: solution.iterations,
        converged: matches!(solution.stop, lsq::Stop::Converged | lsq::Stop::Settled),
        residual_lag1_correlation: r1,
        stderr_inflation: inflation,
        predicted,
        warnings,
    }
}

#[cfg(test)]
mod tests;
