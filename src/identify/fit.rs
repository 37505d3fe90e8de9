//! Weighted least-squares fits of one friction branch T(v), a signed force
//! (or normalised coefficient) against the slip speed v = |v_rel| ≥ 0.
//!
//! Forms (`MODEL.md`, "The measured law of the experiment (Eq. 6–8)", and the
//! seed's Eq. 3–4 written in forces):
//!
//! ```text
//! linear              T = ts − v·(ts − tmin)/vmax                        (Eq. 6)
//! double-exponential  T = ts + a1·exp(−(v − v0)/t1) + a2·exp(−(v − v0)/t2) (Eq. 7)
//! negative-slope      T = ts/(1 + gamma·v)                               (Eq. 3)
//! stribeck            T = td + (ts − td)·exp(−v/vs)                      (Eq. 4)
//! coulomb-viscous     T = tc + cv·v
//! ```
//!
//! `vmax` is fixed at the largest speed in the data and `v0` at the smallest
//! (A·exp(v0/t) is one parameter); everything else is fitted, with
//! `vs > 0` and `0 < t1 < t2`.
//!
//! # Method
//!
//! The cost is ½·Σ wᵢ·(T(vᵢ) − Fᵢ)², minimised in internal coordinates
//! scaled by the data — forces by max|F|, speeds by the largest speed (or,
//! for the double exponential, the speed range), time constants through
//! their logarithm — so that the Gauss–Newton matrix is well conditioned
//! whatever the units.
//!
//! - `linear` and `coulomb-viscous` are linear in their parameters and are
//!   solved exactly (SVD of the weighted, column-scaled design matrix).
//! - The others get starting values from the data: a grid and data features
//!   (force at the lowest and highest speeds, speed of the 63 % drop) for
//!   the nonlinear parameters (`gamma`, `vs`, `t1`, `t2`), with the linear
//!   ones (`ts`, `td`, `a1`, `a2`) eliminated by solving for them exactly
//!   (variable projection). argmin's Nelder–Mead refines the three best
//!   seeds on that profiled cost (on at most 4096 points), and argmin's
//!   trust-region method with the Steihaug subproblem finishes on the full
//!   cost, with gradient JᵀW·r and the Gauss–Newton Hessian JᵀWJ. It stops
//!   when the remaining Gauss–Newton step is shorter than √tolerance
//!   standard errors, when the cost reaches round-off, or when no step
//!   lowers it.
//! - `vs`, `t1` and `t2` are kept within a factor 1000 of the speed scale
//!   (beyond that the exponential is a step or a straight line over the
//!   data) and `gamma·vmax > −0.999`; a parameter that ends on such a bound
//!   is reported with a warning.
//!
//! # Uncertainties
//!
//! Covariance s²·(JᵀWJ)⁻¹ at the optimum with s² = Σ wᵢrᵢ²/(n − p), so only
//! the relative weights matter, computed by an SVD of the column-equilibrated
//! weighted Jacobian and transformed to the reported parameters. Directions
//! whose singular value is below 1e-6 of the largest (condition number of
//! JᵀWJ above 1e12) are undetermined: the parameters in them get infinite
//! standard errors and a warning. Further warnings name parameters with a
//! relative standard error above 50 %, pairs with |correlation| > 0.995,
//! parameters at a bound, fits with fewer than 10 degrees of freedom or
//! fewer distinct speeds than parameters + 1, and a solve stopped by
//! `max_iters`.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use argmin::core::{
    CostFunction, Error as ArgminError, Executor, Gradient, Hessian, IterState, Problem, Solver,
    State, TerminationReason, TerminationStatus, KV,
};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::trustregion::{Steihaug, TrustRegion};
use nalgebra::{DMatrix, DVector, SymmetricEigen, SVD};
use serde::{Deserialize, Serialize};

/// Largest number of fitted parameters of any form.
const MAX_FITTED: usize = 5;

/// Directions whose singular value (of the equilibrated weighted Jacobian)
/// is below this fraction of the largest are undetermined: the condition
/// number of JᵀWJ is then above 1e12, where double precision leaves fewer
/// than four significant digits in the solution.
const SINGULAR_CUTOFF: f64 = 1e-6;

/// Jacobian columns (internal coordinates, which share one scale) below
/// this fraction of the largest are round-off and count as zero.
const ZERO_COLUMN: f64 = 1e-10;

/// A parameter takes part in an undetermined direction when its component
/// in the (unit) null vector exceeds this.
const NULL_COMPONENT: f64 = 1e-3;

/// Relative standard error above which a parameter is reported as not
/// identifiable.
const MAX_RELATIVE_STDERR: f64 = 0.5;

/// |correlation| above which two parameters are reported as confounded.
const MAX_CORRELATION: f64 = 0.995;

/// Time constants (`vs`, `t1`, `t2`) are confined to this factor of the
/// speed scale either way: beyond it the exponential is a step at the first
/// point or a straight line over the data, and the parameter is lost.
const TIME_CONSTANT_RANGE: f64 = 1e3;

/// `gamma·vmax` stays above this so that 1 + gamma·v > 0 on the data.
const MIN_GAMMA_VMAX: f64 = -0.999;

/// Starting values are computed on at most this many points (every k-th).
const START_POINTS: usize = 4096;

/// The trust region stops after this many consecutive rejected steps: each
/// rejection shrinks the radius at least fourfold, so by then no step of
/// any useful length lowers the cost.
const MAX_REJECTED: u32 = 30;

// ---------------------------------------------------------------------------
// Forms
// ---------------------------------------------------------------------------

/// The functional form of a friction branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Form {
    /// T = ts − v·(ts − tmin)/vmax (Eq. 6); `vmax` fixed at the largest speed.
    Linear,
    /// T = ts + a1·exp(−(v − v0)/t1) + a2·exp(−(v − v0)/t2) (Eq. 7 with its
    /// lost `exp` restored); `v0` fixed at the smallest speed, 0 < t1 < t2.
    DoubleExponential,
    /// T = ts/(1 + gamma·v) (Eq. 3 in forces).
    NegativeSlope,
    /// T = td + (ts − td)·exp(−v/vs), vs > 0 (Eq. 4 in forces).
    Stribeck,
    /// T = tc + cv·v.
    CoulombViscous,
}

impl Form {
    /// Every form, in a fixed order.
    pub const ALL: [Form; 5] = [
        Form::Linear,
        Form::DoubleExponential,
        Form::NegativeSlope,
        Form::Stribeck,
        Form::CoulombViscous,
    ];

    /// The form's name as the CLI and model files spell it.
    pub fn name(self) -> &'static str {
        match self {
            Form::Linear => "linear",
            Form::DoubleExponential => "double-exponential",
            Form::NegativeSlope => "negative-slope",
            Form::Stribeck => "stribeck",
            Form::CoulombViscous => "coulomb-viscous",
        }
    }

    /// All parameter names, fitted ones first (in the order of
    /// [`Form::fitted`]) then the fixed ones (in the order of
    /// [`Form::fixed`]).
    pub fn params(self) -> &'static [&'static str] {
        match self {
            Form::Linear => &["ts", "tmin", "vmax"],
            Form::DoubleExponential => &["ts", "a1", "t1", "a2", "t2", "v0"],
            Form::NegativeSlope => &["ts", "gamma"],
            Form::Stribeck => &["ts", "td", "vs"],
            Form::CoulombViscous => &["tc", "cv"],
        }
    }

    /// The parameters fixed by the data rather than fitted.
    pub fn fixed(self) -> &'static [&'static str] {
        match self {
            Form::Linear => &["vmax"],
            Form::DoubleExponential => &["v0"],
            _ => &[],
        }
    }

    /// The fitted parameters: the order of `params` slices passed to
    /// [`model_value`] and of [`BranchFit::covariance`].
    pub fn fitted(self) -> &'static [&'static str] {
        let all = self.params();
        &all[..all.len() - self.fixed().len()]
    }

    /// Forms linear in their fitted parameters, solved in closed form.
    fn is_linear(self) -> bool {
        matches!(self, Form::Linear | Form::CoulombViscous)
    }

    fn accepted_names() -> String {
        Form::ALL
            .iter()
            .map(|f| format!("`{}`", f.name()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl fmt::Display for Form {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Form {
    type Err = FitError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Form::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| FitError::UnknownForm {
                name: s.to_string(),
                accepted: Form::accepted_names(),
            })
    }
}

// ---------------------------------------------------------------------------
// Errors, data, options, results
// ---------------------------------------------------------------------------

/// Why a branch could not be fitted (or a model evaluated).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// No data points.
    #[error("no data points to fit")]
    Empty,
    /// A data column's length differs from `speed`'s.
    #[error("`{what}` has {found} values but `speed` has {expected}")]
    LengthMismatch {
        /// The column at fault (`force` or `weight`).
        what: &'static str,
        /// The length of `speed`.
        expected: usize,
        /// The column's length.
        found: usize,
    },
    /// A speed or force is NaN or infinite.
    #[error("`{what}[{index}]` is {value}; expected a finite number")]
    NonFinite {
        /// The column at fault (`speed` or `force`).
        what: &'static str,
        /// Index of the first bad value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A negative slip speed (speeds are |v_rel|).
    #[error("`speed[{index}]` is {value}; expected a slip speed |v_rel| ≥ 0")]
    NegativeSpeed {
        /// Index of the first negative speed.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A weight that is not a positive finite number.
    #[error("`weight[{index}]` is {value}; expected a positive finite 1/σ²")]
    InvalidWeight {
        /// Index of the first bad weight.
        index: usize,
        /// The value.
        value: f64,
    },
    /// Not enough points: at least one more than the fitted parameters.
    #[error("{form}: {n} data points for {fitted} fitted parameters; need at least {needed}")]
    TooFewPoints {
        /// The form being fitted.
        form: Form,
        /// Number of points given.
        n: usize,
        /// Number of fitted parameters.
        fitted: usize,
        /// Minimum number of points.
        needed: usize,
    },
    /// Every speed is the same, so no dependence on speed can be fitted.
    #[error("{form}: every speed equals {speed}; the form needs a range of slip speeds")]
    NoSpeedRange {
        /// The form being fitted.
        form: Form,
        /// The one speed in the data.
        speed: f64,
    },
    /// A parameter slice of the wrong length (in [`model_value`] and
    /// [`model_gradient`]).
    #[error("{form}: {found} {what} values given; expected {expected} ({names})")]
    ParamCount {
        /// The form.
        form: Form,
        /// Which slice (`fitted`, `fixed` or `gradient`).
        what: &'static str,
        /// The expected length.
        expected: usize,
        /// The given length.
        found: usize,
        /// The expected parameter names.
        names: String,
    },
    /// A parameter value outside the form's domain.
    #[error("{form}: parameter `{name}` is {value}; expected {expected}")]
    InvalidParameter {
        /// The form.
        form: Form,
        /// The parameter at fault.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it should be.
        expected: &'static str,
    },
    /// A bad [`FitOptions`] field.
    #[error("fit option `{name}` is {value}; expected {expected}")]
    InvalidOption {
        /// The option at fault.
        name: &'static str,
        /// Its value, as text.
        value: String,
        /// What it should be.
        expected: &'static str,
    },
    /// A form name that is not one of [`Form::ALL`].
    #[error("unknown friction-branch form `{name}`; expected one of {accepted}")]
    UnknownForm {
        /// The name given.
        name: String,
        /// The accepted names.
        accepted: String,
    },
    /// The data's force and speed scales put a parameter beyond the range
    /// of `f64` (e.g. a slope of 1e200 N per 1e-200 m/s).
    #[error("{form}: parameter `{name}` does not fit in f64 for forces of order {force_scale:e} and speeds of order {speed_scale:e}")]
    Unrepresentable {
        /// The form being fitted.
        form: Form,
        /// The parameter at fault.
        name: &'static str,
        /// max |force| in the data.
        force_scale: f64,
        /// The speed scale (largest speed or speed range).
        speed_scale: f64,
    },
    /// The optimiser failed (a bug or a numerically hopeless problem).
    #[error("{form}: least-squares solver failed: {message}")]
    Solver {
        /// The form being fitted.
        form: Form,
        /// What went wrong.
        message: String,
    },
}

/// The points of one branch: slip speeds, signed forces and optional
/// weights, all the same length.
#[derive(Debug, Clone, Copy)]
pub struct BranchData<'a> {
    /// Slip speeds v = |v_rel| ≥ 0.
    pub speed: &'a [f64],
    /// Signed friction forces (or coefficients) at those speeds.
    pub force: &'a [f64],
    /// Weights 1/σᵢ² per point; `None` weighs all points equally. Only
    /// their ratios matter: the noise level is estimated from the residuals.
    pub weight: Option<&'a [f64]>,
}

/// Settings of [`fit_branch`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FitOptions {
    /// Maximum trust-region iterations (default 200). Reaching it gives a
    /// warning, not an error.
    pub max_iters: u64,
    /// Maximum Nelder–Mead iterations per starting seed (default 200).
    pub start_iters: u64,
    /// Convergence tolerance (default 1e-10): the solve stops when a further
    /// Gauss–Newton step would lower the cost by less than
    /// `tolerance · s²/2`, i.e. move the parameters by less than
    /// √tolerance standard errors.
    pub tolerance: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            max_iters: 200,
            start_iters: 200,
            tolerance: 1e-10,
        }
    }
}

impl FitOptions {
    fn validate(&self) -> Result<(), FitError> {
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(FitError::InvalidOption {
                name: "tolerance",
                value: self.tolerance.to_string(),
                expected: "a finite number ≥ 0",
            });
        }
        Ok(())
    }
}

/// A fitted branch with its uncertainties.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BranchFit {
    /// The form fitted.
    pub form: Form,
    /// Every parameter of the form (fitted and fixed) by name.
    pub params: BTreeMap<String, f64>,
    /// One standard error per fitted parameter; infinite for parameters the
    /// data do not determine (see [`BranchFit::null_space`]).
    pub stderr: BTreeMap<String, f64>,
    /// Covariance of the fitted parameters in the order of
    /// [`Form::fitted`]: s²·(JᵀWJ)⁺, the pseudo-inverse restricted to the
    /// directions the data determine.
    pub covariance: Vec<Vec<f64>>,
    /// Directions in the fitted parameters (order of [`Form::fitted`],
    /// reported units) along which the data do not constrain the fit; empty
    /// for a well-posed fit. The variance along them is unbounded. Each is
    /// `equilibration ∘ v` for a unit vector v.
    pub null_space: Vec<Vec<f64>>,
    /// Per fitted parameter, the unit of the equilibrated coordinates in
    /// which the null space is found (a change in the parameter that moves
    /// the weighted, scaled residuals by a unit norm); 0 for a parameter held
    /// at a bound.
    pub equilibration: Vec<f64>,
    /// Correlation coefficients of the pairs of fitted parameters with
    /// finite standard errors, each pair once in [`Form::fitted`] order.
    pub correlation: Vec<(String, String, f64)>,
    /// Weighted root-mean-square residual √(Σwᵢrᵢ²/Σwᵢ), in force units.
    pub rmse: f64,
    /// Number of data points.
    pub n: usize,
    /// Degrees of freedom n − p (p fitted parameters).
    pub dof: usize,
    /// Trust-region iterations (0 for the linear forms, solved exactly).
    pub iterations: u64,
    /// Smallest and largest speed in the data.
    pub speed_range: [f64; 2],
    /// Problems with the fit that do not prevent a result, each naming the
    /// parameter concerned.
    pub warnings: Vec<String>,
}

impl BranchFit {
    /// T(v) of the fitted branch; NaN if a parameter is missing from
    /// [`BranchFit::params`].
    pub fn eval(&self, v: f64) -> f64 {
        match self.curve() {
            Some(curve) => curve.value(v),
            None => f64::NAN,
        }
    }

    /// T(v) and its standard error by the delta method, √(gᵀ·C·g) with
    /// g = ∂T/∂(fitted parameters) and C = [`BranchFit::covariance`]. The
    /// error is infinite when T(v) depends on an undetermined direction
    /// ([`BranchFit::null_space`]); NaN if a parameter is missing.
    pub fn eval_with_stderr(&self, v: f64) -> (f64, f64) {
        let Some(curve) = self.curve() else {
            return (f64::NAN, f64::NAN);
        };
        let p = self.form.fitted().len();
        let mut g = [0.0; MAX_FITTED];
        let value = curve.value_grad(v, &mut g);
        let g = &g[..p];
        // ∂T/∂(equilibrated coordinates), in which the null vectors are unit
        // vectors: gᵀu = g'ᵀv.
        let norm: f64 = g
            .iter()
            .zip(&self.equilibration)
            .map(|(a, e)| (a * e).powi(2))
            .sum::<f64>()
            .sqrt();
        for u in &self.null_space {
            // A null direction has a variance over 1e12 times that of the
            // best-determined one, so a relative component above 1e-6
            // dominates the band.
            let dot: f64 = g.iter().zip(u).map(|(a, b)| a * b).sum();
            if dot.abs() > 1e-6 * norm {
                return (value, f64::INFINITY);
            }
        }
        let mut var = 0.0;
        for (i, gi) in g.iter().enumerate() {
            for (j, gj) in g.iter().enumerate() {
                let c = self
                    .covariance
                    .get(i)
                    .and_then(|row| row.get(j))
                    .copied()
                    .unwrap_or(f64::NAN);
                var += gi * c * gj;
            }
        }
        // Round-off can leave a tiny negative gᵀCg; NaN stays NaN.
        (value, if var < 0.0 { 0.0 } else { var.sqrt() })
    }

    fn curve(&self) -> Option<Curve> {
        let mut fitted = [0.0; MAX_FITTED];
        for (slot, name) in fitted.iter_mut().zip(self.form.fitted()) {
            *slot = *self.params.get(*name)?;
        }
        let fixed = match self.form.fixed().first() {
            Some(name) => *self.params.get(*name)?,
            None => 0.0,
        };
        Some(Curve::new(self.form, &fitted, fixed))
    }
}

// ---------------------------------------------------------------------------
// The model
// ---------------------------------------------------------------------------

/// One branch with its parameters, in reported units.
#[derive(Debug, Clone, Copy)]
enum Curve {
    Linear {
        ts: f64,
        tmin: f64,
        vmax: f64,
    },
    DoubleExponential {
        ts: f64,
        a1: f64,
        t1: f64,
        a2: f64,
        t2: f64,
        v0: f64,
    },
    NegativeSlope {
        ts: f64,
        gamma: f64,
    },
    Stribeck {
        ts: f64,
        td: f64,
        vs: f64,
    },
    CoulombViscous {
        tc: f64,
        cv: f64,
    },
}

/// x·exp(−x) given e = exp(−x), without 0·∞ when the exponential
/// underflows.
#[inline]
fn x_exp(e: f64, x: f64) -> f64 {
    if e == 0.0 {
        0.0
    } else {
        e * x
    }
}

impl Curve {
    /// `fitted` in [`Form::fitted`] order (at least that long); `fixed` is
    /// `vmax` or `v0`, ignored by the other forms.
    fn new(form: Form, fitted: &[f64], fixed: f64) -> Curve {
        match form {
            Form::Linear => Curve::Linear {
                ts: fitted[0],
                tmin: fitted[1],
                vmax: fixed,
            },
            Form::DoubleExponential => Curve::DoubleExponential {
                ts: fitted[0],
                a1: fitted[1],
                t1: fitted[2],
                a2: fitted[3],
                t2: fitted[4],
                v0: fixed,
            },
            Form::NegativeSlope => Curve::NegativeSlope {
                ts: fitted[0],
                gamma: fitted[1],
            },
            Form::Stribeck => Curve::Stribeck {
                ts: fitted[0],
                td: fitted[1],
                vs: fitted[2],
            },
            Form::CoulombViscous => Curve::CoulombViscous {
                tc: fitted[0],
                cv: fitted[1],
            },
        }
    }

    /// T(v), by the same expressions as [`Curve::value_log_grad`].
    #[inline]
    fn value(&self, v: f64) -> f64 {
        match *self {
            Curve::Linear { ts, tmin, vmax } => {
                let u = v / vmax;
                ts * (1.0 - u) + tmin * u
            }
            Curve::DoubleExponential {
                ts,
                a1,
                t1,
                a2,
                t2,
                v0,
            } => ts + a1 * (-(v - v0) / t1).exp() + a2 * (-(v - v0) / t2).exp(),
            Curve::NegativeSlope { ts, gamma } => ts * (1.0 / (1.0 + gamma * v)),
            Curve::Stribeck { ts, td, vs } => td + (ts - td) * (-(v / vs)).exp(),
            Curve::CoulombViscous { tc, cv } => tc + cv * v,
        }
    }

    /// T(v), and ∂T/∂(fitted parameters) written into `g`.
    #[inline]
    fn value_grad(&self, v: f64, g: &mut [f64; MAX_FITTED]) -> f64 {
        let t = self.value_log_grad(v, g);
        match *self {
            Curve::DoubleExponential { t1, t2, .. } => {
                g[2] /= t1;
                g[4] /= t2;
            }
            Curve::Stribeck { vs, .. } => g[2] /= vs,
            _ => {}
        }
        t
    }

    /// T(v) and its derivatives as the fit uses them: ∂T/∂θ, except for
    /// the time constants (`t1`, `t2`, `vs`), where it is
    /// θ·∂T/∂θ = ∂T/∂ln θ, which stays in range whatever the speed scale.
    #[inline]
    fn value_log_grad(&self, v: f64, g: &mut [f64; MAX_FITTED]) -> f64 {
        match *self {
            Curve::Linear { ts, tmin, vmax } => {
                let u = v / vmax;
                g[0] = 1.0 - u;
                g[1] = u;
                // Exactly ts at v = 0 and tmin at v = vmax.
                ts * (1.0 - u) + tmin * u
            }
            Curve::DoubleExponential {
                ts,
                a1,
                t1,
                a2,
                t2,
                v0,
            } => {
                let x1 = (v - v0) / t1;
                let x2 = (v - v0) / t2;
                let e1 = (-x1).exp();
                let e2 = (-x2).exp();
                g[0] = 1.0;
                g[1] = e1;
                g[2] = a1 * x_exp(e1, x1);
                g[3] = e2;
                g[4] = a2 * x_exp(e2, x2);
                ts + a1 * e1 + a2 * e2
            }
            Curve::NegativeSlope { ts, gamma } => {
                let d = 1.0 / (1.0 + gamma * v);
                g[0] = d;
                g[1] = -ts * v * d * d;
                ts * d
            }
            Curve::Stribeck { ts, td, vs } => {
                let x = v / vs;
                let e = (-x).exp();
                g[0] = e;
                // 1 − e without cancellation at small v/vs.
                g[1] = -(-x).exp_m1();
                g[2] = (ts - td) * x_exp(e, x);
                td + (ts - td) * e
            }
            Curve::CoulombViscous { tc, cv } => {
                g[0] = 1.0;
                g[1] = v;
                tc + cv * v
            }
        }
    }
}

/// Checks a parameter set for [`model_value`] and [`model_gradient`].
fn checked_curve(form: Form, params: &[f64], fixed: &[f64]) -> Result<Curve, FitError> {
    let count = |what: &'static str, names: &[&str], found: usize| FitError::ParamCount {
        form,
        what,
        expected: names.len(),
        found,
        names: names.join(", "),
    };
    if params.len() != form.fitted().len() {
        return Err(count("fitted", form.fitted(), params.len()));
    }
    if fixed.len() != form.fixed().len() {
        return Err(count("fixed", form.fixed(), fixed.len()));
    }
    let names = form.params();
    for (name, &value) in names.iter().zip(params.iter().chain(fixed)) {
        if !value.is_finite() {
            return Err(FitError::InvalidParameter {
                form,
                name,
                value,
                expected: "a finite number",
            });
        }
    }
    let positive: &[&'static str] = match form {
        Form::Linear => &["vmax"],
        Form::DoubleExponential => &["t1", "t2"],
        Form::Stribeck => &["vs"],
        _ => &[],
    };
    for (name, &value) in names.iter().zip(params.iter().chain(fixed)) {
        if positive.contains(name) && value <= 0.0 {
            return Err(FitError::InvalidParameter {
                form,
                name,
                value,
                expected: "a positive number",
            });
        }
    }
    let mut all = [0.0; MAX_FITTED];
    all[..params.len()].copy_from_slice(params);
    Ok(Curve::new(
        form,
        &all,
        fixed.first().copied().unwrap_or(0.0),
    ))
}

/// T(v) of `form` with fitted parameters `params` (order of
/// [`Form::fitted`]) and fixed ones `fixed` (order of [`Form::fixed`]).
///
/// # Errors
///
/// [`FitError::ParamCount`] for slices of the wrong length,
/// [`FitError::InvalidParameter`] for a non-finite parameter or a
/// non-positive `vmax`, `t1`, `t2` or `vs`.
pub fn model_value(form: Form, params: &[f64], fixed: &[f64], v: f64) -> Result<f64, FitError> {
    Ok(checked_curve(form, params, fixed)?.value(v))
}

/// T(v) as [`model_value`], with the analytic gradient ∂T/∂params written
/// into `grad` (same length and order as `params`).
///
/// # Errors
///
/// As [`model_value`], and [`FitError::ParamCount`] if `grad` is not as
/// long as `params`.
pub fn model_gradient(
    form: Form,
    params: &[f64],
    fixed: &[f64],
    v: f64,
    grad: &mut [f64],
) -> Result<f64, FitError> {
    let curve = checked_curve(form, params, fixed)?;
    if grad.len() != params.len() {
        return Err(FitError::ParamCount {
            form,
            what: "gradient",
            expected: params.len(),
            found: grad.len(),
            names: form.fitted().join(", "),
        });
    }
    let mut g = [0.0; MAX_FITTED];
    let value = curve.value_grad(v, &mut g);
    grad.copy_from_slice(&g[..params.len()]);
    Ok(value)
}

// ---------------------------------------------------------------------------
// Internal coordinates and the least-squares problem
// ---------------------------------------------------------------------------

/// Map from an internal coordinate x to a reported parameter θ:
/// θ = scale·clamp(x) or θ = scale·exp(clamp(x)).
#[derive(Debug, Clone, Copy)]
struct Coord {
    log: bool,
    scale: f64,
    lo: f64,
    hi: f64,
}

impl Coord {
    fn linear(scale: f64) -> Coord {
        Coord {
            log: false,
            scale,
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
        }
    }

    /// A positive time constant of typical size `scale`.
    fn time_constant(scale: f64) -> Coord {
        let r = TIME_CONSTANT_RANGE.ln();
        Coord {
            log: true,
            scale,
            lo: -r,
            hi: r,
        }
    }

    fn theta(&self, x: f64) -> f64 {
        let c = x.clamp(self.lo, self.hi);
        if self.log {
            self.scale * c.exp()
        } else {
            self.scale * c
        }
    }

    /// The factor from [`Curve::value_log_grad`]'s derivative to ∂T/∂x:
    /// dθ/dx, or d ln θ/dx = 1 for a log coordinate; zero beyond the bounds
    /// (the clamp makes θ flat there).
    fn chain(&self, x: f64) -> f64 {
        if x < self.lo || x > self.hi {
            0.0
        } else if self.log {
            1.0
        } else {
            self.scale
        }
    }

    /// dθ/dx; zero beyond the bounds.
    fn dtheta(&self, x: f64) -> f64 {
        if x < self.lo || x > self.hi {
            0.0
        } else if self.log {
            self.scale * x.exp()
        } else {
            self.scale
        }
    }

    fn internal(&self, theta: f64) -> f64 {
        let x = if self.log {
            (theta / self.scale).ln()
        } else {
            theta / self.scale
        };
        if x.is_nan() {
            0.0
        } else {
            x.clamp(self.lo, self.hi)
        }
    }

    fn at_bound(&self, x: f64) -> Option<&'static str> {
        let tol = 1e-9 * (1.0 + x.abs());
        if x <= self.lo + tol {
            Some("lower")
        } else if x >= self.hi - tol {
            Some("upper")
        } else {
            None
        }
    }
}

/// The weighted least-squares problem in internal coordinates: residuals
/// r̃ᵢ = √ŵᵢ·(T(vᵢ) − Fᵢ)/F_scale with ŵ = w/max(w), cost ½‖r̃‖².
#[derive(Debug, Clone)]
struct Lsq {
    form: Form,
    speed: Vec<f64>,
    force: Vec<f64>,
    sqrt_w: Vec<f64>,
    /// `vmax` (linear) or `v0` (double-exponential).
    fixed: f64,
    coords: Vec<Coord>,
    force_scale: f64,
}

impl Lsq {
    fn p(&self) -> usize {
        self.coords.len()
    }

    fn theta(&self, x: &[f64]) -> [f64; MAX_FITTED] {
        let mut t = [0.0; MAX_FITTED];
        for (j, c) in self.coords.iter().enumerate() {
            t[j] = c.theta(x[j]);
        }
        t
    }

    /// The curve at x and the factors from its derivatives to ∂(T/F_scale)/∂x.
    fn curve(&self, x: &[f64]) -> (Curve, [f64; MAX_FITTED]) {
        let mut d = [0.0; MAX_FITTED];
        for (j, c) in self.coords.iter().enumerate() {
            d[j] = c.chain(x[j]) / self.force_scale;
        }
        (Curve::new(self.form, &self.theta(x), self.fixed), d)
    }

    /// r̃ᵢ, with the row ∂r̃ᵢ/∂x written into `row`.
    #[inline]
    fn row(
        &self,
        curve: &Curve,
        d: &[f64; MAX_FITTED],
        i: usize,
        row: &mut [f64; MAX_FITTED],
    ) -> f64 {
        let mut g = [0.0; MAX_FITTED];
        let t = curve.value_log_grad(self.speed[i], &mut g);
        let s = self.sqrt_w[i];
        for j in 0..self.p() {
            row[j] = s * g[j] * d[j];
        }
        s * (t - self.force[i]) / self.force_scale
    }

    /// ½‖r̃‖², +∞ when not finite (so that solvers reject the point).
    fn cost(&self, x: &[f64]) -> f64 {
        let curve = Curve::new(self.form, &self.theta(x), self.fixed);
        let mut sum = 0.0;
        for ((&v, &f), &s) in self.speed.iter().zip(&self.force).zip(&self.sqrt_w) {
            // The same expression as `row`.
            let r = s * (curve.value(v) - f) / self.force_scale;
            sum += r * r;
        }
        let c = 0.5 * sum;
        if c.is_finite() {
            c
        } else {
            f64::INFINITY
        }
    }

    /// Gradient J̃ᵀr̃ and Gauss–Newton Hessian J̃ᵀJ̃ in one pass; `None` if
    /// not finite.
    fn gradient_hessian(&self, x: &[f64]) -> Option<(DVector<f64>, DMatrix<f64>)> {
        let p = self.p();
        let (curve, d) = self.curve(x);
        let mut g = [0.0; MAX_FITTED];
        let mut h = [[0.0; MAX_FITTED]; MAX_FITTED];
        let mut row = [0.0; MAX_FITTED];
        for i in 0..self.speed.len() {
            let r = self.row(&curve, &d, i, &mut row);
            for j in 0..p {
                g[j] += row[j] * r;
                for k in j..p {
                    h[j][k] += row[j] * row[k];
                }
            }
        }
        let grad = DVector::from_fn(p, |j, _| g[j]);
        let hess = DMatrix::from_fn(p, p, |j, k| if j <= k { h[j][k] } else { h[k][j] });
        (grad.iter().all(|v| v.is_finite()) && hess.iter().all(|v| v.is_finite()))
            .then_some((grad, hess))
    }

    /// The weighted scaled Jacobian J̃ (n × p) and residuals r̃.
    fn jacobian(&self, x: &[f64]) -> (DMatrix<f64>, DVector<f64>) {
        let n = self.speed.len();
        let p = self.p();
        let (curve, d) = self.curve(x);
        let mut jac = DMatrix::zeros(n, p);
        let mut res = DVector::zeros(n);
        let mut row = [0.0; MAX_FITTED];
        for i in 0..n {
            res[i] = self.row(&curve, &d, i, &mut row);
            for j in 0..p {
                jac[(i, j)] = row[j];
            }
        }
        (jac, res)
    }

    /// Round-off level of the cost: every residual 64 ulps of the force
    /// scale. Below it there is nothing left to fit.
    fn cost_floor(&self) -> f64 {
        let sum_w: f64 = self.sqrt_w.iter().map(|s| s * s).sum();
        0.5 * (64.0 * f64::EPSILON).powi(2) * sum_w
    }

    /// Every k-th point, so that at most `max` remain.
    fn subsample(&self, max: usize) -> Lsq {
        let n = self.speed.len();
        if n <= max {
            return self.clone();
        }
        let step = n.div_ceil(max);
        let pick = |v: &[f64]| v.iter().step_by(step).copied().collect::<Vec<_>>();
        Lsq {
            speed: pick(&self.speed),
            force: pick(&self.force),
            sqrt_w: pick(&self.sqrt_w),
            ..self.clone()
        }
    }

    /// The linear coordinates' optimal values for the current nonlinear
    /// ones (variable projection), written into `x`; returns the cost.
    fn project(&self, x: &mut [f64], linear: &[usize]) -> f64 {
        let k = linear.len();
        let (curve, d) = self.curve(x);
        let mut m = DMatrix::<f64>::zeros(k, k);
        let mut b = DVector::<f64>::zeros(k);
        let mut row = [0.0; MAX_FITTED];
        for i in 0..self.speed.len() {
            self.row(&curve, &d, i, &mut row);
            let y = self.sqrt_w[i] * self.force[i] / self.force_scale;
            for (a, &ja) in linear.iter().enumerate() {
                b[a] += row[ja] * y;
                for (c, &jc) in linear.iter().enumerate() {
                    m[(a, c)] += row[ja] * row[jc];
                }
            }
        }
        // The model is linear in these coordinates, so the row entries do
        // not depend on their current values; solve M·c = b.
        let Some(sol) = solve_symmetric(&m, &b) else {
            return f64::INFINITY;
        };
        for (a, &j) in linear.iter().enumerate() {
            x[j] = sol[a];
        }
        self.cost(x)
    }
}

/// Pseudo-inverse solution of a small symmetric positive semi-definite
/// system, after Jacobi scaling, dropping eigenvalues below 1e-12 of the
/// largest.
fn solve_symmetric(m: &DMatrix<f64>, b: &DVector<f64>) -> Option<DVector<f64>> {
    let k = m.nrows();
    if !(m.iter().all(|v| v.is_finite()) && b.iter().all(|v| v.is_finite())) {
        return None;
    }
    let s = DVector::from_fn(k, |i, _| {
        let d = m[(i, i)];
        if d > 0.0 {
            1.0 / d.sqrt()
        } else {
            1.0
        }
    });
    let ms = DMatrix::from_fn(k, k, |i, j| s[i] * m[(i, j)] * s[j]);
    let bs = b.component_mul(&s);
    let eig = SymmetricEigen::try_new(ms, f64::EPSILON, 1000)?;
    let lmax = eig.eigenvalues.iter().fold(0.0f64, |a, &l| a.max(l));
    let mut y = DVector::zeros(k);
    for (l, q) in eig.eigenvalues.iter().zip(eig.eigenvectors.column_iter()) {
        if *l > 1e-12 * lmax {
            y += q * (q.dot(&bs) / l);
        }
    }
    Some(y.component_mul(&s))
}

// ---------------------------------------------------------------------------
// argmin glue
// ---------------------------------------------------------------------------

type TrState = IterState<DVector<f64>, DVector<f64>, (), DMatrix<f64>, (), f64>;

/// The full problem for the trust region; gradient and Hessian come from
/// one pass over the data and are cached for the call that follows.
struct TrProblem<'p> {
    lsq: &'p Lsq,
    /// Factor on the cost (see [`RESCALE_BELOW`]).
    scale: f64,
    cache: RefCell<Option<(DVector<f64>, DMatrix<f64>)>>,
    cached_at: RefCell<Option<DVector<f64>>>,
}

impl TrProblem<'_> {
    fn both(&self, x: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>), ArgminError> {
        if self.cached_at.borrow().as_ref() == Some(x) {
            if let Some(c) = self.cache.borrow().as_ref() {
                return Ok(c.clone());
            }
        }
        let (g, h) = self.lsq.gradient_hessian(x.as_slice()).ok_or_else(|| {
            ArgminError::msg("non-finite gradient or Hessian of the least-squares cost")
        })?;
        let gh = (g * self.scale, h * self.scale);
        *self.cache.borrow_mut() = Some(gh.clone());
        *self.cached_at.borrow_mut() = Some(x.clone());
        Ok(gh)
    }
}

impl CostFunction for TrProblem<'_> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, x: &Self::Param) -> Result<f64, ArgminError> {
        Ok(self.scale * self.lsq.cost(x.as_slice()))
    }
}

impl Gradient for TrProblem<'_> {
    type Param = DVector<f64>;
    type Gradient = DVector<f64>;
    fn gradient(&self, x: &Self::Param) -> Result<DVector<f64>, ArgminError> {
        Ok(self.both(x)?.0)
    }
}

impl Hessian for TrProblem<'_> {
    type Param = DVector<f64>;
    type Hessian = DMatrix<f64>;
    fn hessian(&self, x: &Self::Param) -> Result<DMatrix<f64>, ArgminError> {
        Ok(self.both(x)?.1)
    }
}

/// The cost with the linear coordinates projected out, as a function of
/// the nonlinear ones (for Nelder–Mead).
#[derive(Clone)]
struct ProfileProblem<'p> {
    lsq: &'p Lsq,
    base: Vec<f64>,
    nonlinear: &'p [usize],
    linear: &'p [usize],
}

impl ProfileProblem<'_> {
    fn full(&self, z: &[f64]) -> (f64, Vec<f64>) {
        let mut x = self.base.clone();
        for (&j, &zj) in self.nonlinear.iter().zip(z) {
            x[j] = zj;
        }
        let c = self.lsq.project(&mut x, self.linear);
        (if c.is_nan() { f64::INFINITY } else { c }, x)
    }
}

impl CostFunction for ProfileProblem<'_> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, z: &Self::Param) -> Result<f64, ArgminError> {
        Ok(self.full(z.as_slice()).0)
    }
}

/// argmin's trust region with stopping rules for least squares (argmin's
/// own `TrustRegion` only stops at `max_iters`).
#[derive(Clone)]
struct LsqTrustRegion {
    inner: TrustRegion<Steihaug<DVector<f64>, f64>, f64>,
    /// Stop when the Gauss–Newton step would gain less than this × cost/dof.
    tolerance: f64,
    dof: f64,
    /// Round-off level of the (scaled) cost.
    cost_floor: f64,
    rejected: u32,
    /// The radius of the last step, to carry over a restart.
    radius: f64,
}

/// Steihaug's CG returns a zero step once ‖gradient‖ < 1e-9 (an absolute
/// test inside argmin); before that happens the solve is restarted with the
/// cost rescaled so that ‖gradient‖ = 1.
const RESCALE_BELOW: f64 = 1e-8;

/// Most restarts of [`trust_region`] (each gains a factor 1e8 in ‖gradient‖).
const MAX_RESTARTS: u32 = 6;

/// Reason for stopping that asks [`trust_region`] to rescale and restart.
const RESCALE: &str = "rescale";

impl<'p> Solver<TrProblem<'p>, TrState> for LsqTrustRegion {
    fn name(&self) -> &str {
        "trust region (Steihaug) on the least-squares cost"
    }

    fn init(
        &mut self,
        problem: &mut Problem<TrProblem<'p>>,
        state: TrState,
    ) -> Result<(TrState, Option<KV>), ArgminError> {
        self.inner.init(problem, state)
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<TrProblem<'p>>,
        state: TrState,
    ) -> Result<(TrState, Option<KV>), ArgminError> {
        let before = state.get_param().cloned();
        let (state, kv) = self.inner.next_iter(problem, state)?;
        if state.get_param() == before.as_ref() {
            self.rejected += 1;
        } else {
            self.rejected = 0;
        }
        if let Some(r) = kv.as_ref().and_then(|kv| kv.get("radius")?.get_float()) {
            self.radius = r;
        }
        Ok((state, kv))
    }

    fn terminate(&mut self, state: &TrState) -> TerminationStatus {
        let cost = state.get_cost();
        if cost <= self.cost_floor {
            return TerminationStatus::Terminated(TerminationReason::SolverConverged);
        }
        if self.rejected >= MAX_REJECTED {
            return TerminationStatus::Terminated(TerminationReason::SolverExit(
                "no step lowers the cost".to_string(),
            ));
        }
        if let (Some(g), Some(h)) = (state.get_gradient(), state.get_hessian()) {
            if let Some(step) = solve_symmetric(h, g) {
                // Decrease of the quadratic model along the Gauss–Newton step.
                let gain = 0.5 * g.dot(&step);
                if gain <= self.tolerance * cost / self.dof {
                    return TerminationStatus::Terminated(TerminationReason::SolverConverged);
                }
            }
            if g.norm() < RESCALE_BELOW {
                return TerminationStatus::Terminated(TerminationReason::SolverExit(
                    RESCALE.to_string(),
                ));
            }
        }
        TerminationStatus::NotTerminated
    }
}

// ---------------------------------------------------------------------------
// Fitting
// ---------------------------------------------------------------------------

/// What validation learns about the data.
struct DataSummary {
    vmin: f64,
    vmax: f64,
    distinct: usize,
    wmax: f64,
}

fn validate(form: Form, data: &BranchData<'_>) -> Result<DataSummary, FitError> {
    let n = data.speed.len();
    if n == 0 {
        return Err(FitError::Empty);
    }
    let mismatch = |what, found| FitError::LengthMismatch {
        what,
        expected: n,
        found,
    };
    if data.force.len() != n {
        return Err(mismatch("force", data.force.len()));
    }
    if let Some(w) = data.weight {
        if w.len() != n {
            return Err(mismatch("weight", w.len()));
        }
    }
    for (what, column) in [("speed", data.speed), ("force", data.force)] {
        if let Some((index, &value)) = column.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(FitError::NonFinite { what, index, value });
        }
    }
    if let Some((index, &value)) = data.speed.iter().enumerate().find(|(_, &v)| v < 0.0) {
        return Err(FitError::NegativeSpeed { index, value });
    }
    let mut wmax = 1.0;
    if let Some(w) = data.weight {
        if let Some((index, &value)) = w
            .iter()
            .enumerate()
            .find(|(_, &v)| !(v.is_finite() && v > 0.0))
        {
            return Err(FitError::InvalidWeight { index, value });
        }
        wmax = w.iter().fold(0.0f64, |a, &b| a.max(b));
    }
    let p = form.fitted().len();
    if n < p + 1 {
        return Err(FitError::TooFewPoints {
            form,
            n,
            fitted: p,
            needed: p + 1,
        });
    }
    let mut sorted = data.speed.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mut distinct = 1;
    for w in sorted.windows(2) {
        if w[1] != w[0] {
            distinct += 1;
        }
    }
    let (vmin, vmax) = (sorted[0], sorted[n - 1]);
    if distinct == 1 {
        return Err(FitError::NoSpeedRange { form, speed: vmin });
    }
    Ok(DataSummary {
        vmin,
        vmax,
        distinct,
        wmax,
    })
}

/// Internal coordinates of each form, scaled by the data: forces by
/// `f`, speeds by `v` (largest speed) or `r` (speed range).
fn coords(form: Form, f: f64, v: f64, r: f64) -> Vec<Coord> {
    match form {
        Form::Linear => vec![Coord::linear(f), Coord::linear(f)],
        Form::CoulombViscous => vec![Coord::linear(f), Coord::linear(f / v)],
        Form::NegativeSlope => vec![
            Coord::linear(f),
            Coord {
                lo: MIN_GAMMA_VMAX,
                ..Coord::linear(1.0 / v)
            },
        ],
        Form::Stribeck => vec![Coord::linear(f), Coord::linear(f), Coord::time_constant(v)],
        Form::DoubleExponential => vec![
            Coord::linear(f),
            Coord::linear(f),
            Coord::time_constant(r),
            Coord::linear(f),
            Coord::time_constant(r),
        ],
    }
}

/// Fits `form` to `data` by weighted least squares.
///
/// # Errors
///
/// Bad data ([`FitError::Empty`], [`FitError::LengthMismatch`],
/// [`FitError::NonFinite`], [`FitError::NegativeSpeed`],
/// [`FitError::InvalidWeight`], [`FitError::TooFewPoints`] when there are
/// not more points than fitted parameters, [`FitError::NoSpeedRange`]), a
/// bad option ([`FitError::InvalidOption`]), or [`FitError::Solver`].
/// Parameters the data do not determine are not errors: they come back with
/// infinite or large standard errors and a warning.
pub fn fit_branch(
    form: Form,
    data: &BranchData<'_>,
    options: &FitOptions,
) -> Result<BranchFit, FitError> {
    options.validate()?;
    let summary = validate(form, data)?;
    let n = data.speed.len();
    let p = form.fitted().len();
    let force_scale = {
        let m = data.force.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
        if m > 0.0 {
            m
        } else {
            1.0
        }
    };
    let sqrt_w = match data.weight {
        Some(w) => w.iter().map(|&wi| (wi / summary.wmax).sqrt()).collect(),
        None => vec![1.0; n],
    };
    let fixed = match form {
        Form::Linear => summary.vmax,
        Form::DoubleExponential => summary.vmin,
        _ => 0.0,
    };
    let lsq = Lsq {
        form,
        speed: data.speed.to_vec(),
        force: data.force.to_vec(),
        sqrt_w,
        fixed,
        coords: coords(form, force_scale, summary.vmax, summary.vmax - summary.vmin),
        force_scale,
    };
    let unrepresentable = |name| FitError::Unrepresentable {
        form,
        name,
        force_scale,
        speed_scale: summary.vmax,
    };
    for (c, name) in lsq.coords.iter().zip(form.fitted()) {
        if !(c.scale.is_finite() && c.scale > 0.0) {
            return Err(unrepresentable(name));
        }
    }
    let mut warnings = Vec::new();
    let (mut x, iterations) = if form.is_linear() {
        (solve_linear(&lsq)?, 0)
    } else {
        let start = starting_point(&lsq, options);
        let (x, iters, reason) = trust_region(&lsq, start, options)?;
        if matches!(reason, Some(TerminationReason::MaxItersReached)) {
            warnings.push(format!(
                "{form}: the solver stopped at max_iters = {} before converging; the parameters may not be at the optimum",
                options.max_iters
            ));
        }
        (x, iters)
    };
    if form == Form::DoubleExponential && lsq.coords[2].theta(x[2]) > lsq.coords[4].theta(x[4]) {
        // Report the faster decay as term 1.
        x.swap(1, 3);
        x.swap(2, 4);
    }
    let dof = n - p;
    if dof < 10 {
        warnings.push(format!(
            "{form}: only {n} points for {p} fitted parameters ({dof} degrees of freedom): the noise level, and with it every stderr, is uncertain by about {:.0} %",
            100.0 / (2.0 * dof as f64).sqrt()
        ));
    }
    if summary.distinct < p + 1 {
        warnings.push(format!(
            "{form}: only {} distinct speeds for {p} fitted parameters",
            summary.distinct
        ));
    }
    let fit = summarise(&lsq, &x, iterations, warnings, [summary.vmin, summary.vmax]);
    if let Some(name) = form.fitted().iter().find(|n| !fit.params[**n].is_finite()) {
        return Err(unrepresentable(name));
    }
    Ok(fit)
}

/// Exact weighted least squares for the forms linear in their parameters.
fn solve_linear(lsq: &Lsq) -> Result<Vec<f64>, FitError> {
    let p = lsq.p();
    let zero = vec![0.0; p];
    // Linear model: J̃ does not depend on x and r̃(0) = −√ŵ·F/F_scale.
    let (jac, r0) = lsq.jacobian(&zero);
    let norms: Vec<f64> = jac.column_iter().map(|c| c.norm()).collect();
    let scaled = DMatrix::from_fn(jac.nrows(), p, |i, j| {
        if norms[j] > 0.0 {
            jac[(i, j)] / norms[j]
        } else {
            0.0
        }
    });
    let svd =
        SVD::try_new(scaled, true, true, f64::EPSILON, 10_000).ok_or_else(|| FitError::Solver {
            form: lsq.form,
            message: "SVD of the design matrix did not converge".to_string(),
        })?;
    let smax = svd.singular_values.max();
    let eps = (smax * SINGULAR_CUTOFF * SINGULAR_CUTOFF).max(f64::MIN_POSITIVE);
    let y = svd.solve(&(-r0), eps).map_err(|e| FitError::Solver {
        form: lsq.form,
        message: e.to_string(),
    })?;
    Ok((0..p)
        .map(|j| if norms[j] > 0.0 { y[j] / norms[j] } else { 0.0 })
        .collect())
}

/// Which internal coordinates enter nonlinearly, and which linearly.
fn split(form: Form) -> (&'static [usize], &'static [usize]) {
    match form {
        Form::NegativeSlope => (&[1], &[0]),
        Form::Stribeck => (&[2], &[0, 1]),
        Form::DoubleExponential => (&[2, 4], &[0, 1, 3]),
        Form::Linear | Form::CoulombViscous => (&[], &[0, 1]),
    }
}

/// Features of the data for starting values: mean force at the lowest and
/// highest speeds and the speed where it has fallen 63 % of the way.
struct Features {
    low: f64,
    high: f64,
    v_low: f64,
    v_high: f64,
    v63: Option<f64>,
}

fn features(lsq: &Lsq) -> Features {
    let m = lsq.speed.len();
    let mut idx: Vec<usize> = (0..m).collect();
    idx.sort_by(|&a, &b| lsq.speed[a].total_cmp(&lsq.speed[b]));
    let mean = |ids: &[usize]| {
        let (mut sw, mut sf, mut sv) = (0.0, 0.0, 0.0);
        for &i in ids {
            let w = lsq.sqrt_w[i] * lsq.sqrt_w[i];
            sw += w;
            sf += w * lsq.force[i];
            sv += w * lsq.speed[i];
        }
        (sf / sw, sv / sw)
    };
    let k = (m / 20).clamp(3.min(m), m);
    let (low, v_low) = mean(&idx[..k]);
    let (high, v_high) = mean(&idx[m - k..]);
    // Equal-count bins, then the first crossing of the 1/e level.
    let bins = (m / 10).clamp(2, 20).min(m);
    let target = high + (low - high) / std::f64::consts::E;
    let mut v63 = None;
    let mut prev: Option<(f64, f64)> = None;
    for b in 0..bins {
        let ids = &idx[b * m / bins..(b + 1) * m / bins];
        if ids.is_empty() {
            continue;
        }
        let (f, v) = mean(ids);
        if let Some((pf, pv)) = prev {
            if (pf - target) * (f - target) <= 0.0 && pf != f {
                v63 = Some(pv + (v - pv) * (pf - target) / (pf - f));
                break;
            }
        }
        prev = Some((f, v));
    }
    Features {
        low,
        high,
        v_low,
        v_high,
        v63,
    }
}

/// Seeds for the nonlinear internal coordinates: data features plus a grid.
fn seeds(lsq: &Lsq) -> Vec<Vec<f64>> {
    let feat = features(lsq);
    let vmax = lsq.speed.iter().fold(0.0f64, |a, &b| a.max(b));
    let mut out = Vec::new();
    match lsq.form {
        Form::NegativeSlope => {
            // ts/(1 + γ·v) through the low- and high-speed means.
            let den = feat.high * feat.v_high - feat.low * feat.v_low;
            let gamma = (feat.low - feat.high) / den;
            let c = lsq.coords[1];
            if gamma.is_finite() {
                out.push(vec![c.internal(gamma)]);
            }
            for u in [-0.9, -0.5, 0.0, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 1000.0] {
                out.push(vec![u]);
            }
        }
        Form::Stribeck => {
            let c = lsq.coords[2];
            if let Some(v63) = feat.v63.filter(|v| *v > 0.0) {
                out.push(vec![c.internal(v63)]);
            }
            for r in [1e-3, 3e-3, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0] {
                out.push(vec![c.internal(r * vmax)]);
            }
        }
        Form::DoubleExponential => {
            let c = lsq.coords[2];
            let ratios = [0.01, 0.03, 0.1, 0.3, 1.0, 3.0];
            for (i, &r1) in ratios.iter().enumerate() {
                for &r2 in &ratios[i + 1..] {
                    out.push(vec![c.internal(r1 * c.scale), c.internal(r2 * c.scale)]);
                }
            }
            if let Some(v63) = feat.v63 {
                let t = (v63 - lsq.fixed).max(1e-3 * c.scale);
                out.push(vec![c.internal(t / 3.0), c.internal(3.0 * t)]);
            }
        }
        Form::Linear | Form::CoulombViscous => {}
    }
    out
}

/// Starting point for the trust region: grid and feature seeds on the
/// profiled cost, the best three refined by Nelder–Mead, the best kept.
fn starting_point(lsq: &Lsq, options: &FitOptions) -> Vec<f64> {
    let sample = lsq.subsample(START_POINTS);
    let (nonlinear, linear) = split(lsq.form);
    let profile = ProfileProblem {
        lsq: &sample,
        base: vec![0.0; lsq.p()],
        nonlinear,
        linear,
    };
    let mut scored: Vec<(f64, Vec<f64>)> = seeds(&sample)
        .into_iter()
        .map(|z| (profile.full(&z).0, z))
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    scored.dedup_by(|a, b| a.1 == b.1);
    let floor = sample.cost_floor();
    let mut best: Option<(f64, Vec<f64>)> = None;
    for (c0, z0) in scored.into_iter().take(3) {
        let z = nelder_mead(&profile, &z0, c0, floor, options.start_iters).unwrap_or(z0);
        let (c, x) = profile.full(&z);
        if best.as_ref().is_none_or(|(bc, _)| c < *bc) {
            best = Some((c, x));
        }
    }
    // The profile's linear coordinates came from the subsample: project
    // again on the full data.
    let mut x = best.map(|b| b.1).unwrap_or_else(|| vec![0.0; lsq.p()]);
    lsq.project(&mut x, linear);
    x
}

fn nelder_mead(
    profile: &ProfileProblem<'_>,
    z0: &[f64],
    c0: f64,
    floor: f64,
    iters: u64,
) -> Option<Vec<f64>> {
    let k = z0.len();
    let mut simplex = vec![DVector::from_column_slice(z0)];
    for j in 0..k {
        let mut z = DVector::from_column_slice(z0);
        // Log coordinates: a factor 1.65; gamma·vmax: half its size.
        z[j] += 0.5 * z0[j].abs().max(1.0);
        simplex.push(z);
    }
    let tol = if c0.is_finite() {
        (1e-10 * c0).max(floor)
    } else {
        floor
    };
    let solver = NelderMead::new(simplex).with_sd_tolerance(tol).ok()?;
    let result = Executor::new(profile.clone(), solver)
        .configure(|s| s.max_iters(iters))
        .run()
        .ok()?;
    result.state.get_best_param().map(|p| p.as_slice().to_vec())
}

type TrResult = (Vec<f64>, u64, Option<TerminationReason>);

fn trust_region(lsq: &Lsq, x0: Vec<f64>, options: &FitOptions) -> Result<TrResult, FitError> {
    let fail = |message: String| FitError::Solver {
        form: lsq.form,
        message,
    };
    let floor = lsq.cost_floor();
    let dof = (lsq.speed.len() - lsq.p()).max(1) as f64;
    let mut x = x0;
    let mut used = 0;
    let mut radius = 1.0;
    // Each restart starts from ‖gradient‖ = 1 and ends below 1e-8: a few
    // are more than double precision can use.
    let mut restarts = 0;
    loop {
        let (g, _) = lsq
            .gradient_hessian(&x)
            .ok_or_else(|| fail("non-finite gradient at the starting point".to_string()))?;
        let norm = g.norm();
        let scale = if norm.is_normal() { 1.0 / norm } else { 1.0 };
        let steihaug = Steihaug::new().with_max_iters(4 * lsq.p() as u64 + 10);
        let inner = TrustRegion::new(steihaug)
            .with_radius(radius)
            .map_err(|e| fail(e.to_string()))?;
        let solver = LsqTrustRegion {
            inner,
            tolerance: options.tolerance,
            dof,
            cost_floor: floor * scale,
            rejected: 0,
            radius,
        };
        let problem = TrProblem {
            lsq,
            scale,
            cache: RefCell::new(None),
            cached_at: RefCell::new(None),
        };
        let result = Executor::new(problem, solver)
            .configure(|s| {
                s.param(DVector::from_vec(x.clone()))
                    .max_iters(options.max_iters - used)
            })
            .run()
            .map_err(|e| fail(e.to_string()))?;
        let state = result.state;
        x = state
            .get_best_param()
            .or(state.get_param())
            .ok_or_else(|| fail("no parameters after the solve".to_string()))?
            .as_slice()
            .to_vec();
        used += state.get_iter();
        let reason = state.get_termination_reason().cloned();
        match &reason {
            Some(TerminationReason::SolverExit(why))
                if why == RESCALE && used < options.max_iters && restarts < MAX_RESTARTS =>
            {
                restarts += 1;
                let r = result.solver.radius;
                radius = if r.is_finite() && r > 0.0 { r } else { 1.0 };
            }
            _ => return Ok((x, used, reason)),
        }
    }
}

/// Parameters, covariance, correlations and warnings at the optimum x.
fn summarise(
    lsq: &Lsq,
    x: &[f64],
    iterations: u64,
    mut warnings: Vec<String>,
    speed_range: [f64; 2],
) -> BranchFit {
    let form = lsq.form;
    let names = form.fitted();
    let n = lsq.speed.len();
    let p = lsq.p();
    let dof = n - p;
    let theta = lsq.theta(x);
    let (jac, res) = lsq.jacobian(x);
    let rss = res.norm_squared();
    let sum_w: f64 = lsq.sqrt_w.iter().map(|s| s * s).sum();
    let rmse = lsq.force_scale * (rss / sum_w).sqrt();
    let s2 = rss / dof as f64;

    // Equilibrate the columns, then SVD: the condition number is then that
    // of the problem, not of the units.
    // A column 1e-10 below the largest (the internal coordinates share one
    // scale) is round-off, e.g. ∂T/∂vs when ts − td is a few ulps: zero it,
    // or equilibration would blow it up into a spurious direction.
    let norms: Vec<f64> = jac.column_iter().map(|c| c.norm()).collect();
    let cmax = norms.iter().fold(0.0f64, |a, &b| a.max(b));
    let live: Vec<bool> = norms.iter().map(|&c| c > ZERO_COLUMN * cmax).collect();
    let d: Vec<f64> = (0..p)
        .map(|j| if live[j] { norms[j] } else { 1.0 })
        .collect();
    let scaled = DMatrix::from_fn(n, p, |i, j| if live[j] { jac[(i, j)] / d[j] } else { 0.0 });
    let dtheta: Vec<f64> = (0..p).map(|j| lsq.coords[j].dtheta(x[j])).collect();

    let mut pinv = DMatrix::<f64>::zeros(p, p);
    let mut null = Vec::new();
    let mut cond = f64::INFINITY;
    match SVD::try_new(scaled, false, true, f64::EPSILON, 10_000)
        .and_then(|svd| svd.v_t.clone().map(|vt| (svd.singular_values, vt)))
    {
        Some((sv, vt)) => {
            let smax = sv.max();
            let smin = sv.min();
            if smin > 0.0 {
                cond = (smax / smin).powi(2);
            }
            for (k, &s) in sv.iter().enumerate() {
                let v = vt.row(k).transpose();
                if smax > 0.0 && s > SINGULAR_CUTOFF * smax {
                    pinv += &v * v.transpose() / (s * s);
                } else {
                    null.push(v);
                }
            }
        }
        None => {
            warnings.push(format!(
                "{form}: the SVD of the Jacobian did not converge; no standard errors"
            ));
            null.extend((0..p).map(|j| DVector::from_fn(p, |i, _| f64::from(u8::from(i == j)))));
        }
    }

    // Covariance of θ = θ(x): Dθ·D⁻¹·s²(J'ᵀJ')⁺·D⁻¹·Dθ.
    let to_theta: Vec<f64> = (0..p).map(|j| dtheta[j] / d[j]).collect();
    let covariance: Vec<Vec<f64>> = (0..p)
        .map(|i| {
            (0..p)
                .map(|j| s2 * to_theta[i] * pinv[(i, j)] * to_theta[j])
                .collect()
        })
        .collect();
    let undetermined: Vec<bool> = (0..p)
        .map(|j| null.iter().any(|v| v[j].abs() > NULL_COMPONENT))
        .collect();
    let null_space: Vec<Vec<f64>> = null
        .iter()
        .map(|v| (0..p).map(|j| to_theta[j] * v[j]).collect())
        .collect();

    let mut params = BTreeMap::new();
    let mut stderr = BTreeMap::new();
    for j in 0..p {
        params.insert(names[j].to_string(), theta[j]);
        // √ of each factor separately: θ² alone may overflow.
        let se = if undetermined[j] {
            f64::INFINITY
        } else {
            to_theta[j].abs() * (s2 * pinv[(j, j)]).max(0.0).sqrt()
        };
        stderr.insert(names[j].to_string(), se);
    }
    if let Some(name) = form.fixed().first() {
        params.insert(name.to_string(), lsq.fixed);
    }

    if !null.is_empty() {
        let which: Vec<String> = (0..p)
            .filter(|&j| undetermined[j])
            .map(|j| format!("`{}`", names[j]))
            .collect();
        warnings.push(format!(
            "{form}: JᵀWJ is singular or ill-conditioned (condition number {cond:.3e} > 1e12): {} not determined by the data; stderr reported as infinite",
            match which.len() {
                0 => "some parameter combinations are".to_string(),
                1 => format!("{} is", which[0]),
                _ => format!("{} are", which.join(", ")),
            }
        ));
    }
    for j in 0..p {
        if let Some(side) = lsq.coords[j].at_bound(x[j]) {
            warnings.push(format!(
                "{form}: parameter `{}` = {:.6e} is at its {side} bound: the data do not determine it",
                names[j], theta[j]
            ));
        }
    }
    for j in 0..p {
        let se = stderr[names[j]];
        if se.is_finite() && se > MAX_RELATIVE_STDERR * theta[j].abs() {
            warnings.push(format!(
                "{form}: parameter `{}` = {:.6e} ± {:.3e} ({:.0} %) is not identifiable from the data",
                names[j],
                theta[j],
                se,
                100.0 * se / theta[j].abs()
            ));
        }
    }
    let mut correlation = Vec::new();
    for i in 0..p {
        for j in i + 1..p {
            if undetermined[i] || undetermined[j] {
                continue;
            }
            // From the scale-free (J'ᵀJ')⁺: dθ/dx > 0, so the signs agree.
            let den = (pinv[(i, i)] * pinv[(j, j)]).sqrt();
            if !(den > 0.0 && den.is_finite()) {
                continue;
            }
            let r = (pinv[(i, j)] / den).clamp(-1.0, 1.0);
            if r.abs() > MAX_CORRELATION {
                warnings.push(format!(
                    "{form}: parameters `{}` and `{}` are correlated (r = {r:.5}): the data determine only a combination of them",
                    names[i], names[j]
                ));
            }
            correlation.push((names[i].to_string(), names[j].to_string(), r));
        }
    }

    BranchFit {
        form,
        params,
        stderr,
        covariance,
        null_space,
        equilibration: to_theta,
        correlation,
        rmse,
        n,
        dof,
        iterations,
        speed_range,
        warnings,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 (Steele, Lea & Flood 2014) and Box–Muller: deterministic
    /// Gaussian noise without a dependency.
    struct Rng(u64);

    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        }
        /// Uniform on (0, 1).
        fn uniform(&mut self) -> f64 {
            ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn gauss(&mut self) -> f64 {
            let (u1, u2) = (self.uniform(), self.uniform());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        }
    }

    fn speeds(n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n)
            .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
            .collect()
    }

    /// The curve of `form` at `truth` (fitted order) on `v`, fixed parameters
    /// taken from the data as `fit_branch` does.
    fn synth(form: Form, truth: &[f64], v: &[f64]) -> Vec<f64> {
        let fixed: Vec<f64> = match form {
            Form::Linear => vec![v.iter().cloned().fold(f64::MIN, f64::max)],
            Form::DoubleExponential => vec![v.iter().cloned().fold(f64::MAX, f64::min)],
            _ => vec![],
        };
        v.iter()
            .map(|&s| model_value(form, truth, &fixed, s).unwrap())
            .collect()
    }

    fn fit_plain(form: Form, v: &[f64], f: &[f64]) -> BranchFit {
        let data = BranchData {
            speed: v,
            force: f,
            weight: None,
        };
        fit_branch(form, &data, &FitOptions::default()).unwrap()
    }

    /// Paper values (MODEL.md) and a double exponential where both terms
    /// matter, each over its speed range.
    fn cases() -> Vec<(Form, Vec<f64>, f64, f64)> {
        vec![
            (Form::Linear, vec![3.63, 0.86], 0.0, 0.27),
            (
                Form::DoubleExponential,
                vec![-5.94, 0.00090, 0.0342, 1.146, 0.30529],
                0.002,
                0.28,
            ),
            (
                Form::DoubleExponential,
                vec![-2.0, -1.5, 0.02, -1.0, 0.2],
                0.002,
                0.28,
            ),
            (Form::NegativeSlope, vec![1.0, 3.46], 0.0, 0.5),
            (Form::Stribeck, vec![1.2, 0.4, 0.05], 0.0, 0.3),
            (Form::CoulombViscous, vec![0.3, 2.0], 0.01, 0.4),
        ]
    }

    #[test]
    fn gradients_match_central_differences() {
        // Richardson-extrapolated central differences with h = 1e-3·|θ|
        // (amplitudes: 1e-3·max(|θ|, 1)) have truncation error O(h⁴), below
        // 1e-8 relative even where (v − v0)/t ≈ 25, so 1e-6 relative is
        // asked of every entry; the quotient's round-off 16ε·max|T|/h is
        // added, which matters only for entries far below T/θ (∂T/∂t1 with
        // a1 = 9e-4 under ts = −5.94).
        for (form, truth, lo, hi) in cases() {
            let fixed: Vec<f64> = match form {
                Form::Linear => vec![hi],
                Form::DoubleExponential => vec![lo],
                _ => vec![],
            };
            let tscale = [lo, hi, 1.7 * hi]
                .iter()
                .map(|&v| model_value(form, &truth, &fixed, v).unwrap().abs())
                .fold(0.0f64, f64::max);
            for &v in &[lo, lo + 0.013, 0.5 * (lo + hi), hi, 1.7 * hi] {
                let p = truth.len();
                let mut grad = vec![0.0; p];
                let t = model_gradient(form, &truth, &fixed, v, &mut grad).unwrap();
                assert_eq!(t, model_value(form, &truth, &fixed, v).unwrap());
                for j in 0..p {
                    let at = |dx: f64| {
                        let mut q = truth.clone();
                        q[j] += dx;
                        model_value(form, &q, &fixed, v).unwrap()
                    };
                    let central = |h: f64| (at(h) - at(-h)) / (2.0 * h);
                    // T is linear in the amplitudes, so their step can be
                    // large (no truncation error) and must be, or a tiny a1
                    // drowns in the rounding of ts.
                    let name = form.fitted()[j];
                    let nonlinear = ["t1", "t2", "vs", "gamma"].contains(&name);
                    let h = 1e-3
                        * if nonlinear {
                            truth[j].abs()
                        } else {
                            truth[j].abs().max(1.0)
                        };
                    let fd = (4.0 * central(h / 2.0) - central(h)) / 3.0;
                    // 1e-6 relative, plus the difference quotient's own
                    // round-off, 16ε·|T|/h, which only matters for entries
                    // far below T/θ (a1 = 9e-4 beyond the data range).
                    let tol = 1e-6 * grad[j].abs() + 16.0 * f64::EPSILON * tscale / h;
                    assert!(
                        (fd - grad[j]).abs() <= tol,
                        "{form} ∂T/∂{} at v = {v}: analytic {} vs FD {fd}",
                        form.fitted()[j],
                        grad[j]
                    );
                }
            }
        }
    }

    #[test]
    fn noise_free_data_recover_the_parameters() {
        for (form, truth, lo, hi) in cases() {
            let v = speeds(200, lo, hi);
            let f = synth(form, &truth, &v);
            let fit = fit_plain(form, &v, &f);
            // The curve: 1e-6 of the force scale everywhere in the range.
            let fmax = f.iter().fold(0.0f64, |a, b| a.max(b.abs()));
            for (&s, &y) in v.iter().zip(&f) {
                assert!(
                    (fit.eval(s) - y).abs() <= 1e-6 * fmax,
                    "{form} curve at {s}"
                );
            }
            // Each parameter to 1e-6 relative, unless a warning says the
            // data cannot determine it.
            for (name, &t) in form.fitted().iter().zip(&truth) {
                let got = fit.params[*name];
                let warned = fit
                    .warnings
                    .iter()
                    .any(|w| w.contains(&format!("`{name}`")));
                assert!(
                    (got - t).abs() <= 1e-6 * t.abs() || warned,
                    "{form} {name}: {got} vs {t}; warnings {:?}",
                    fit.warnings
                );
            }
            assert!(fit.rmse <= 1e-9 * fmax, "{form} rmse {}", fit.rmse);
        }
    }

    #[test]
    fn noisy_estimates_are_within_three_stderr_of_the_truth() {
        // σ = 1 % of the force scale, 400 points; for each parameter
        // |estimate − truth| ≤ 3·stderr (a 3σ event has probability 0.3 %;
        // the noise is seeded, so the outcome is fixed).
        let mut rng = Rng(0x5eed_f00d);
        for (form, truth, lo, hi) in cases() {
            let v = speeds(400, lo, hi);
            let clean = synth(form, &truth, &v);
            let fmax = clean.iter().fold(0.0f64, |a, b| a.max(b.abs()));
            let sigma = 0.01 * fmax;
            let f: Vec<f64> = clean.iter().map(|y| y + sigma * rng.gauss()).collect();
            let fit = fit_plain(form, &v, &f);
            for (name, &t) in form.fitted().iter().zip(&truth) {
                let (got, se) = (fit.params[*name], fit.stderr[*name]);
                assert!(
                    (got - t).abs() <= 3.0 * se,
                    "{form} {name}: {got} ± {se} vs truth {t}"
                );
            }
            // At least as good as the truth (it is the least-squares optimum).
            assert!(
                fit.rmse <= rmse_of(form, &truth, &v, &f) * (1.0 + 1e-12),
                "{form}"
            );
            // The estimated noise level is σ to within a few percent
            // (relative sampling error of s is 1/√(2·dof) ≈ 3.5 %).
            assert!(
                (fit.rmse / sigma - 1.0).abs() < 0.15,
                "{form} rmse {}",
                fit.rmse
            );
        }
    }

    /// √(Σ(T(vᵢ) − Fᵢ)²/n) of the true curve: a least-squares fit must do
    /// at least as well.
    fn rmse_of(form: Form, truth: &[f64], v: &[f64], f: &[f64]) -> f64 {
        let t = synth(form, truth, v);
        (t.iter().zip(f).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    }

    #[test]
    fn paper_double_exponential_tiny_a1_warns_but_fits_the_curve() {
        // a1 = 9e-4 is 0.015 % of the force: under 1 % noise its term cannot
        // be told from noise, and the five-parameter form is degenerate. The
        // fit must say which parameters the data leave open, not fail, and
        // still follow the curve.
        let (form, truth) = (
            Form::DoubleExponential,
            [-5.94, 0.00090, 0.0342, 1.146, 0.30529],
        );
        let v = speeds(300, 0.002, 0.28);
        let clean = synth(form, &truth, &v);
        let mut rng = Rng(7);
        let sigma = 0.01;
        let f: Vec<f64> = clean.iter().map(|y| y + sigma * rng.gauss()).collect();
        let fit = fit_plain(form, &v, &f);
        let named = form
            .fitted()
            .iter()
            .filter(|p| fit.warnings.iter().any(|w| w.contains(&format!("`{p}`"))))
            .count();
        assert!(named > 0, "{:?}", fit.warnings);
        // At least as good as the truth (it is the least-squares optimum).
        assert!(fit.rmse <= rmse_of(form, &truth, &v, &f) * (1.0 + 1e-12));
        // The curve within 4σ/√(n/p) ≈ 0.005 of the truth (the average of
        // ~60 points per parameter).
        for &s in &v {
            let t = fit.eval(s);
            let truth_t = model_value(form, &truth, &[0.002], s).unwrap();
            assert!(
                (t - truth_t).abs() < 0.005,
                "curve at {s}: {t} vs {truth_t}"
            );
        }
    }

    #[test]
    fn reported_stderr_matches_monte_carlo_spread() {
        // 200 replicas of a Stribeck branch with σ = 0.02: the standard
        // deviation of the estimates over the replicas should equal the mean
        // reported stderr. The sampling error of a standard deviation from
        // 200 draws is 1/√398 ≈ 5 %, so 20 % is a 4σ bound.
        let (form, truth) = (Form::Stribeck, [1.2, 0.4, 0.05]);
        let v = speeds(100, 0.0, 0.3);
        let clean = synth(form, &truth, &v);
        let mut rng = Rng(2024);
        let reps = 200;
        let mut est = vec![Vec::new(); 3];
        let mut se = [0.0; 3];
        // The delta-method band of T(v) at a speed inside the decay.
        let v_band = 0.04;
        let mut t_band = Vec::new();
        let mut se_band = 0.0;
        for _ in 0..reps {
            let f: Vec<f64> = clean.iter().map(|y| y + 0.02 * rng.gauss()).collect();
            let fit = fit_plain(form, &v, &f);
            for (j, name) in form.fitted().iter().enumerate() {
                est[j].push(fit.params[*name]);
                se[j] += fit.stderr[*name] / reps as f64;
            }
            let (t, band) = fit.eval_with_stderr(v_band);
            t_band.push(t);
            se_band += band / reps as f64;
        }
        let spread = |x: &[f64]| {
            let mean = x.iter().sum::<f64>() / x.len() as f64;
            let var = x.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (x.len() - 1) as f64;
            (mean, var.sqrt())
        };
        let (_, sd_band) = spread(&t_band);
        assert!(
            (se_band / sd_band - 1.0).abs() < 0.2,
            "band at v = {v_band}: {se_band} vs spread {sd_band}"
        );
        for (j, name) in form.fitted().iter().enumerate() {
            let (mean, sd) = spread(&est[j]);
            assert!(
                (se[j] / sd - 1.0).abs() < 0.2,
                "{name}: stderr {} vs spread {sd}",
                se[j]
            );
            // And no bias beyond the Monte-Carlo error of the mean (4σ).
            assert!(
                (mean - truth[j]).abs() < 4.0 * sd / (reps as f64).sqrt(),
                "{name} bias"
            );
        }
    }

    #[test]
    fn linear_form_is_the_closed_form_weighted_least_squares() {
        // Oracle: the 2×2 normal equations of T = ts·(1 − u) + tmin·u with
        // u = v/vmax, solved by Cramer's rule; and the textbook covariance
        // s²·(XᵀWX)⁻¹. Both are well conditioned here, so 1e-10 relative.
        let mut rng = Rng(99);
        let v = speeds(60, 0.0, 0.27);
        let f: Vec<f64> = v
            .iter()
            .map(|s| 3.63 - s * (3.63 - 0.86) / 0.27 + 0.05 * rng.gauss())
            .collect();
        let w: Vec<f64> = (0..v.len()).map(|i| 0.5 + (i % 7) as f64).collect();
        let data = BranchData {
            speed: &v,
            force: &f,
            weight: Some(&w),
        };
        let fit = fit_branch(Form::Linear, &data, &FitOptions::default()).unwrap();
        let (mut a, mut b, mut c, mut d, mut e) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..v.len() {
            let (x0, x1) = (1.0 - v[i] / 0.27, v[i] / 0.27);
            a += w[i] * x0 * x0;
            b += w[i] * x0 * x1;
            c += w[i] * x1 * x1;
            d += w[i] * x0 * f[i];
            e += w[i] * x1 * f[i];
        }
        let det = a * c - b * b;
        let ts = (d * c - b * e) / det;
        let tmin = (a * e - b * d) / det;
        let rss: f64 = (0..v.len())
            .map(|i| w[i] * (f[i] - ts * (1.0 - v[i] / 0.27) - tmin * v[i] / 0.27).powi(2))
            .sum();
        let s2 = rss / (v.len() - 2) as f64;
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-10 * y.abs();
        assert!(close(fit.params["ts"], ts), "{} vs {ts}", fit.params["ts"]);
        assert!(close(fit.params["tmin"], tmin));
        assert_eq!(fit.params["vmax"], 0.27);
        assert!(close(fit.stderr["ts"], (s2 * c / det).sqrt()));
        assert!(close(fit.stderr["tmin"], (s2 * a / det).sqrt()));
        let r = -b / (a * c).sqrt();
        assert!(close(fit.correlation[0].2, r));
        let sum_w: f64 = w.iter().sum();
        assert!(close(fit.rmse, (rss / sum_w).sqrt()));
        // The band: T(0) = ts and T(vmax) = tmin, so the delta method must
        // return their standard errors there.
        assert!(close(fit.eval_with_stderr(0.0).1, fit.stderr["ts"]));
        assert!(close(fit.eval_with_stderr(0.27).1, fit.stderr["tmin"]));
        assert!(fit.warnings.is_empty(), "{:?}", fit.warnings);
    }

    #[test]
    fn duplicating_a_point_equals_weighting_it_two() {
        // Σwᵢrᵢ² and JᵀWJ are identical, so the estimates and the rmse are;
        // the stderr differ only through s² = RSS/(n − p):
        // by √((n − p)/(n + 1 − p)). Tolerance 0 runs the solver to its
        // round-off limit so that the two optima agree to ~1e-10.
        let mut rng = Rng(3);
        let v = speeds(40, 0.0, 0.3);
        let f: Vec<f64> = synth(Form::Stribeck, &[1.2, 0.4, 0.05], &v)
            .iter()
            .map(|y| y + 0.02 * rng.gauss())
            .collect();
        let k = 5;
        let mut v2 = v.clone();
        let mut f2 = f.clone();
        v2.push(v[k]);
        f2.push(f[k]);
        let mut w = vec![1.0; v.len()];
        w[k] = 2.0;
        let opts = FitOptions {
            tolerance: 0.0,
            ..FitOptions::default()
        };
        let dup = fit_branch(
            Form::Stribeck,
            &BranchData {
                speed: &v2,
                force: &f2,
                weight: None,
            },
            &opts,
        )
        .unwrap();
        let wtd = fit_branch(
            Form::Stribeck,
            &BranchData {
                speed: &v,
                force: &f,
                weight: Some(&w),
            },
            &opts,
        )
        .unwrap();
        let ratio = ((v.len() - 3) as f64 / (v.len() + 1 - 3) as f64).sqrt();
        for name in Form::Stribeck.fitted() {
            let (a, b) = (dup.params[*name], wtd.params[*name]);
            assert!((a - b).abs() <= 1e-8 * b.abs(), "{name}: {a} vs {b}");
            let (sa, sb) = (dup.stderr[*name], wtd.stderr[*name]);
            assert!(
                (sa / sb - ratio).abs() <= 1e-6,
                "{name} stderr {sa} vs {sb}"
            );
        }
        assert!((dup.rmse - wtd.rmse).abs() <= 1e-10 * wtd.rmse);
        assert_eq!((dup.n, wtd.n), (v.len() + 1, v.len()));
    }

    #[test]
    fn units_do_not_change_the_fit() {
        // The same branch in mN and mm/s: parameters scale exactly, which
        // checks the internal scaling (the optimiser sees the same problem).
        let mut rng = Rng(11);
        let truth = [-2.0, -1.5, 0.02, -1.0, 0.2];
        let v = speeds(150, 0.002, 0.28);
        let f: Vec<f64> = synth(Form::DoubleExponential, &truth, &v)
            .iter()
            .map(|y| y + 0.01 * rng.gauss())
            .collect();
        let base = fit_plain(Form::DoubleExponential, &v, &f);
        let vs: Vec<f64> = v.iter().map(|s| s * 1e3).collect();
        let fs: Vec<f64> = f.iter().map(|y| y * 1e3).collect();
        let scaled = fit_plain(Form::DoubleExponential, &vs, &fs);
        for (name, unit) in [
            ("ts", 1e3),
            ("a1", 1e3),
            ("t1", 1e3),
            ("a2", 1e3),
            ("t2", 1e3),
        ] {
            let (a, b) = (scaled.params[name], base.params[name] * unit);
            // Converged to √tolerance = 1e-5 stderr: compare within 1e-3 stderr.
            let se = base.stderr[name] * unit;
            assert!(
                (a - b).abs() <= 1e-3 * se,
                "{name}: {a} vs {b} (stderr {se})"
            );
            assert!(
                (scaled.stderr[name] / se - 1.0).abs() < 1e-4,
                "{name} stderr"
            );
        }
    }

    #[test]
    fn undetermined_parameters_warn_instead_of_failing() {
        // A constant force has no decay: Stribeck's vs and the split between
        // ts and td are undetermined.
        let v = speeds(50, 0.0, 0.3);
        let f = vec![0.7; 50];
        let fit = fit_plain(Form::Stribeck, &v, &f);
        assert!(
            fit.warnings.iter().any(|w| w.contains("`vs`")),
            "{:?}",
            fit.warnings
        );
        assert_eq!(fit.stderr["vs"], f64::INFINITY);
        for &s in &v {
            let (t, band) = fit.eval_with_stderr(s);
            assert!((t - 0.7).abs() < 1e-9);
            // The curve is determined even though vs is not (∂T/∂vs = 0).
            assert!(band < 1e-9, "band {band} at {s}");
        }
        // A single exponential fitted with two terms.
        let truth = [-2.0, 0.0, 0.02, -1.0, 0.2];
        let v = speeds(100, 0.002, 0.28);
        let f = synth(Form::DoubleExponential, &truth, &v);
        let fit = fit_plain(Form::DoubleExponential, &v, &f);
        assert!(!fit.warnings.is_empty());
        for (&s, &y) in v.iter().zip(&f) {
            assert!((fit.eval(s) - y).abs() < 1e-6 * 3.0, "at {s}");
        }
    }

    #[test]
    fn bad_inputs_give_named_errors() {
        let v = speeds(10, 0.0, 0.3);
        let f = synth(Form::Stribeck, &[1.2, 0.4, 0.05], &v);
        let opts = FitOptions::default();
        let run = |form: Form, speed: &[f64], force: &[f64], weight: Option<&[f64]>| {
            fit_branch(
                form,
                &BranchData {
                    speed,
                    force,
                    weight,
                },
                &opts,
            )
            .unwrap_err()
        };
        assert_eq!(run(Form::Linear, &[], &[], None), FitError::Empty);
        assert_eq!(
            run(Form::Linear, &v, &f[..9], None),
            FitError::LengthMismatch {
                what: "force",
                expected: 10,
                found: 9
            }
        );
        assert_eq!(
            run(Form::Linear, &v, &f, Some(&[1.0; 3])),
            FitError::LengthMismatch {
                what: "weight",
                expected: 10,
                found: 3
            }
        );
        let mut bad = v.clone();
        bad[2] = f64::NAN;
        let e = run(Form::Stribeck, &bad, &f, None);
        assert!(
            matches!(
                e,
                FitError::NonFinite {
                    what: "speed",
                    index: 2,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("speed[2]"));
        let mut bad = f.clone();
        bad[4] = f64::INFINITY;
        let e = run(Form::Stribeck, &v, &bad, None);
        assert!(
            matches!(
                e,
                FitError::NonFinite {
                    what: "force",
                    index: 4,
                    ..
                }
            ),
            "{e}"
        );
        let mut bad = v.clone();
        bad[7] = -0.01;
        assert_eq!(
            run(Form::Stribeck, &bad, &f, None),
            FitError::NegativeSpeed {
                index: 7,
                value: -0.01
            }
        );
        for (i, w) in [0.0, -1.0, f64::NAN, f64::INFINITY].into_iter().enumerate() {
            let mut weight = vec![1.0; 10];
            weight[i + 3] = w;
            let e = run(Form::Stribeck, &v, &f, Some(&weight));
            assert!(
                matches!(e, FitError::InvalidWeight { index, .. } if index == i + 3),
                "{e}"
            );
            assert!(e.to_string().contains(&format!("weight[{}]", i + 3)));
        }
        assert_eq!(
            run(Form::DoubleExponential, &v[..5], &f[..5], None),
            FitError::TooFewPoints {
                form: Form::DoubleExponential,
                n: 5,
                fitted: 5,
                needed: 6
            }
        );
        assert_eq!(
            run(Form::CoulombViscous, &[0.1; 4], &[1.0, 1.1, 0.9, 1.0], None),
            FitError::NoSpeedRange {
                form: Form::CoulombViscous,
                speed: 0.1
            }
        );
        let e = fit_branch(
            Form::Linear,
            &BranchData {
                speed: &v,
                force: &f,
                weight: None,
            },
            &FitOptions {
                tolerance: f64::NAN,
                ..opts
            },
        )
        .unwrap_err();
        assert!(
            matches!(
                e,
                FitError::InvalidOption {
                    name: "tolerance",
                    ..
                }
            ),
            "{e}"
        );
        // Just enough points (p + 1) is fine, with a warning.
        let fit = fit_branch(
            Form::Stribeck,
            &BranchData {
                speed: &v[..4],
                force: &f[..4],
                weight: None,
            },
            &opts,
        )
        .unwrap();
        assert!(
            fit.warnings.iter().any(|w| w.contains("4 points")),
            "{:?}",
            fit.warnings
        );
    }

    #[test]
    fn model_functions_check_their_parameters() {
        let e = model_value(Form::Stribeck, &[1.0, 0.5], &[], 0.1).unwrap_err();
        assert!(matches!(
            e,
            FitError::ParamCount {
                what: "fitted",
                expected: 3,
                found: 2,
                ..
            }
        ));
        let e = model_value(Form::Linear, &[1.0, 0.5], &[], 0.1).unwrap_err();
        assert!(matches!(e, FitError::ParamCount { what: "fixed", .. }));
        let e = model_value(Form::Stribeck, &[1.0, 0.5, 0.0], &[], 0.1).unwrap_err();
        assert!(
            matches!(e, FitError::InvalidParameter { name: "vs", .. }),
            "{e}"
        );
        let e = model_value(Form::NegativeSlope, &[f64::NAN, 1.0], &[], 0.1).unwrap_err();
        assert!(matches!(e, FitError::InvalidParameter { name: "ts", .. }));
        let mut g = [0.0; 1];
        let e = model_gradient(Form::CoulombViscous, &[1.0, 0.5], &[], 0.1, &mut g).unwrap_err();
        assert!(matches!(
            e,
            FitError::ParamCount {
                what: "gradient",
                ..
            }
        ));
        // Eq. 6 reaches tmin at vmax; Eq. 7 at v0 is ts + a1 + a2.
        assert_eq!(
            model_value(Form::Linear, &[3.63, 0.86], &[0.27], 0.27).unwrap(),
            0.86
        );
        let t = model_value(
            Form::DoubleExponential,
            &[-5.94, 3.2, 0.03, 2.9, 0.3],
            &[0.01],
            0.01,
        );
        assert!((t.unwrap() - (-5.94 + 3.2 + 2.9)).abs() < 1e-15);
    }

    #[test]
    fn form_names_round_trip() {
        for form in Form::ALL {
            assert_eq!(form.name().parse::<Form>().unwrap(), form);
            assert_eq!(form.to_string(), form.name());
            let all = form.params();
            assert_eq!(form.fitted().len() + form.fixed().len(), all.len());
            assert!(form.fixed().iter().all(|f| all.contains(f)));
        }
        let e = "stribek".parse::<Form>().unwrap_err().to_string();
        for form in Form::ALL {
            assert!(e.contains(form.name()), "{e}");
        }
    }

    #[test]
    fn double_exponential_orders_its_terms() {
        // Data with the slow term listed first must come back with t1 < t2.
        let truth = [-2.0, -1.0, 0.2, -1.5, 0.02];
        let v = speeds(120, 0.002, 0.28);
        let f = synth(Form::DoubleExponential, &truth, &v);
        let fit = fit_plain(Form::DoubleExponential, &v, &f);
        assert!(fit.params["t1"] < fit.params["t2"]);
        assert!((fit.params["t1"] - 0.02).abs() < 1e-8 && (fit.params["a1"] + 1.5).abs() < 1e-8);
        assert!((fit.params["t2"] - 0.2).abs() < 1e-8 && (fit.params["a2"] + 1.0).abs() < 1e-8);
    }

    /// Speeds, forces and optional weights.
    type Dataset = (Vec<f64>, Vec<f64>, Option<Vec<f64>>);

    #[test]
    fn awkward_data_give_results_or_errors_never_panics() {
        // Extreme scales, two distinct speeds, pure noise, a spike, wild
        // weights: every form must return Ok with finite parameters and
        // curve, or an error.
        let mut rng = Rng(42);
        let base = speeds(30, 0.0, 0.3);
        let noise: Vec<f64> = (0..30).map(|_| rng.gauss()).collect();
        let mut datasets: Vec<Dataset> = vec![
            (base.clone(), vec![0.0; 30], None),
            (base.clone(), noise.clone(), None),
            (
                base.iter().map(|v| v * 1e200).collect(),
                noise.iter().map(|f| f * 1e-200).collect(),
                None,
            ),
            (
                base.iter().map(|v| v * 1e-200).collect(),
                noise.iter().map(|f| f * 1e200).collect(),
                None,
            ),
            (
                (0..30).map(|i| (i % 2) as f64 * 0.1).collect(),
                noise.clone(),
                None,
            ),
            (
                base.clone(),
                (0..30).map(|i| if i == 0 { 100.0 } else { 1.0 }).collect(),
                None,
            ),
            (
                base.clone(),
                noise.clone(),
                Some(
                    (0..30)
                        .map(|i| 10f64.powi(20 * (i % 3) - 20) * 1e-280)
                        .collect(),
                ),
            ),
        ];
        datasets.push((
            vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1e-300],
            vec![1.0; 7],
            None,
        ));
        for (v, f, w) in &datasets {
            for form in Form::ALL {
                let data = BranchData {
                    speed: v,
                    force: f,
                    weight: w.as_deref(),
                };
                if let Ok(fit) = fit_branch(form, &data, &FitOptions::default()) {
                    for (name, value) in &fit.params {
                        assert!(value.is_finite(), "{form} {name} = {value}");
                    }
                    for &s in v {
                        assert!(fit.eval(s).is_finite(), "{form} T({s})");
                    }
                    assert!(fit.rmse.is_finite());
                }
            }
        }
    }

    #[test]
    fn max_iters_is_a_warning() {
        let v = speeds(100, 0.002, 0.28);
        let f = synth(Form::DoubleExponential, &[-2.0, -1.5, 0.02, -1.0, 0.2], &v);
        let data = BranchData {
            speed: &v,
            force: &f,
            weight: None,
        };
        let options = FitOptions {
            max_iters: 0,
            start_iters: 0,
            ..FitOptions::default()
        };
        let fit = fit_branch(Form::DoubleExponential, &data, &options).unwrap();
        assert_eq!(fit.iterations, 0);
        assert!(
            fit.warnings.iter().any(|w| w.contains("max_iters")),
            "{:?}",
            fit.warnings
        );
    }
}
