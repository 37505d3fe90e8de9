//! The one least-squares layer of every nonlinear fit: the back-solve's
//! branch fits ([`super::fit`]), output error through the simulator
//! ([`super::output_error`]) and the driven identification
//! ([`crate::driven::identify`]).
//!
//! - [`Coord`]: the internal coordinates, a parameter θ = scale·x or
//!   θ = scale·exp(x) within bounds, so that the solver sees coordinates of
//!   order one whatever the units.
//! - [`Problem`] and [`Normal`]: a problem evaluates its cost ½‖r‖² at a
//!   point and builds its Gauss–Newton normal equations there (gradient
//!   g = Jᵀr and matrix H = JᵀJ); [`Dense`] is the normal equations of a
//!   few parameters, output error brings its own arrow-shaped ones (global
//!   parameters plus per-cycle nuisances).
//! - [`solve`]: Levenberg–Marquardt with Marquardt's diagonal scaling
//!   ((H + λ·diag H)·δ = −g) and Nielsen's damping update (λ falls by up
//!   to three after a good step and doubles its growth after each rejected
//!   one). It stops when the undamped Gauss–Newton step would lower the
//!   cost by at most `tolerance·cost/dof` (the parameters would move by
//!   less than √tolerance standard errors: a test on the step, not on a
//!   relative change of the cost, which in a flat valley stops far from the
//!   optimum), when the cost reaches round-off, optionally after a run of
//!   accepted steps that each gained less than a fraction of the noise
//!   variance (a rough cost: see [`Settled`]), when no step lowers the cost,
//!   or at `max_iters`; the [`Solution`] says which ([`Stop`]).
//! - [`Information`]: the equilibrated information matrix at the optimum,
//!   from the Jacobian (SVD) or from the normal matrix (eigen-
//!   decomposition): its pseudo-inverse over the determined directions,
//!   the undetermined (null) directions and the condition number; and
//!   [`Information::block`], the standard errors, covariance, correlations
//!   and warnings of one branch's parameters, the same for every fit.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector, SymmetricEigen, SVD};

mod coord;

pub(crate) use coord::Coord;

/// Directions whose singular value (of the equilibrated Jacobian) is below
/// this fraction of the largest are undetermined: the condition number of
/// JᵀJ is then above 1e12, where double precision leaves fewer than four
/// significant digits in the solution.
pub(crate) const SINGULAR_CUTOFF: f64 = 1e-6;

/// Jacobian columns (internal coordinates, which share one scale) below
/// this fraction of the largest are round-off and count as zero.
pub(crate) const ZERO_COLUMN: f64 = 1e-10;

/// A parameter takes part in an undetermined direction when its component
/// in the (unit) null vector exceeds this.
pub(crate) const NULL_COMPONENT: f64 = 1e-3;

/// Relative standard error above which a parameter is reported as not
/// identifiable.
pub const MAX_RELATIVE_STDERR: f64 = 0.5;

/// |correlation| above which two parameters are reported as confounded.
pub(crate) const MAX_CORRELATION: f64 = 0.995;

/// The damping after a rejected undamped (λ = 0) step.
const LAMBDA_FROM_ZERO: f64 = 1e-4;

// ---------------------------------------------------------------------------
// Linear algebra
// ---------------------------------------------------------------------------

/// The pseudo-inverse of a small symmetric positive semi-definite matrix,
/// after Jacobi scaling, dropping eigenvalues below `cutoff` of the largest.
/// Zero when the matrix is not finite or the decomposition fails.
pub(crate) fn pinv_symmetric(m: &DMatrix<f64>, cutoff: f64) -> DMatrix<f64> {
    let k = m.nrows();
    if k == 0 {
        return DMatrix::zeros(0, 0);
    }
    let s = DVector::from_fn(k, |i, _| {
        let d = m[(i, i)];
        if d > 0.0 && d.is_finite() {
            1.0 / d.sqrt()
        } else {
            0.0
        }
    });
    let ms = DMatrix::from_fn(k, k, |i, j| s[i] * m[(i, j)] * s[j]);
    let mut out = DMatrix::zeros(k, k);
    if !ms.iter().all(|v| v.is_finite()) {
        return out;
    }
    let Some(eig) = SymmetricEigen::try_new(ms, f64::EPSILON, 1000) else {
        return out;
    };
    let lmax = eig.eigenvalues.iter().fold(0.0f64, |a, &l| a.max(l));
    for (l, q) in eig.eigenvalues.iter().zip(eig.eigenvectors.column_iter()) {
        if *l > cutoff * lmax {
            out += q * q.transpose() / *l;
        }
    }
    DMatrix::from_fn(k, k, |i, j| s[i] * out[(i, j)] * s[j])
}

/// The solution of M·y = b for a small symmetric positive semi-definite M
/// through [`pinv_symmetric`]; `None` when M or b is not finite.
pub(crate) fn solve_symmetric(
    m: &DMatrix<f64>,
    b: &DVector<f64>,
    cutoff: f64,
) -> Option<DVector<f64>> {
    (m.iter().all(|v| v.is_finite()) && b.iter().all(|v| v.is_finite()))
        .then(|| pinv_symmetric(m, cutoff) * b)
}

// ---------------------------------------------------------------------------
// The problem and its normal equations
// ---------------------------------------------------------------------------

/// Gauss–Newton normal equations at a point.
pub(crate) trait Normal {
    /// A step from the point.
    type Step;
    /// The Levenberg–Marquardt step for damping λ: (H + λ·diag H)·δ = −g.
    fn step(&self, lambda: f64) -> Self::Step;
    /// The decrease of the Gauss–Newton model −(gᵀδ + ½δᵀHδ) along `step`.
    fn gain(&self, step: &Self::Step) -> f64;
}

/// A least-squares problem: its cost ½‖r‖² and normal equations.
pub(crate) trait Problem {
    /// The unknowns.
    type Point: Clone;
    /// What an evaluation leaves for the normal equations (the predictions,
    /// the simulations).
    type Eval;
    /// The normal equations.
    type Normal: Normal;
    /// Why the normal equations could not be built.
    type Error;
    /// The cost at `x` (+∞ where the model is not defined) and its
    /// evaluation.
    fn evaluate(&mut self, x: &Self::Point) -> (f64, Self::Eval);
    /// The normal equations at `x`, evaluated as `at`.
    fn normal(&mut self, x: &Self::Point, at: &Self::Eval) -> Result<Self::Normal, Self::Error>;
    /// `x` moved by `step`, kept within the coordinates' bounds.
    fn apply(&self, x: &Self::Point, step: &<Self::Normal as Normal>::Step) -> Self::Point;
}

/// The normal equations of a few parameters: H (p × p) and g.
#[derive(Debug, Clone)]
pub(crate) struct Dense {
    pub(crate) h: DMatrix<f64>,
    pub(crate) g: DVector<f64>,
}

impl Normal for Dense {
    type Step = DVector<f64>;

    /// Solved with H equilibrated to a unit diagonal (so that λ adds λ to
    /// it): Cholesky, or where H is not positive definite its
    /// pseudo-inverse.
    fn step(&self, lambda: f64) -> DVector<f64> {
        let p = self.h.nrows();
        let d: Vec<f64> = (0..p)
            .map(|j| {
                let v = self.h[(j, j)];
                if v > 0.0 {
                    1.0 / v.sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        let mut a = DMatrix::from_fn(p, p, |j, k| self.h[(j, k)] * d[j] * d[k]);
        for j in 0..p {
            a[(j, j)] += lambda;
        }
        let b = DVector::from_iterator(p, (0..p).map(|j| -self.g[j] * d[j]));
        let y = match a.clone().cholesky() {
            Some(c) => c.solve(&b),
            None => pinv_symmetric(&a, 1e-14) * b,
        };
        DVector::from_iterator(p, (0..p).map(|j| y[j] * d[j]))
    }

    fn gain(&self, step: &DVector<f64>) -> f64 {
        -(self.g.dot(step) + 0.5 * step.dot(&(&self.h * step)))
    }
}

// ---------------------------------------------------------------------------
// Levenberg–Marquardt
// ---------------------------------------------------------------------------

/// A run of small accepted steps that ends the solve: where the cost is
/// rough at the model's accuracy (event times in a simulation), the
/// Gauss–Newton prediction never falls under the tolerance, but steps that
/// each lower the cost by less than `fraction` of its noise variance
/// (cost/dof) move the parameters by under √fraction standard errors.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Settled {
    pub(crate) fraction: f64,
    pub(crate) steps: u32,
}

/// How [`solve`] runs.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Options {
    pub(crate) max_iters: u64,
    /// Stop when the Gauss–Newton step would gain at most this × cost/dof.
    pub(crate) tolerance: f64,
    /// Degrees of freedom of the residuals.
    pub(crate) dof: f64,
    /// The damping of the first step (0: the Gauss–Newton step).
    pub(crate) lambda: f64,
    /// Consecutive rejected steps after which no step lowers the cost.
    pub(crate) max_rejected: u32,
    /// Round-off level of the cost: nothing is left to fit below it.
    pub(crate) cost_floor: f64,
    pub(crate) settled: Option<Settled>,
}

/// Why [`solve`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Stop {
    /// The Gauss–Newton step gains less than the tolerance, the cost is at
    /// round-off, or a step gained under 1e-15 of it.
    Converged,
    /// A run of small steps ([`Settled`]).
    Settled,
    /// No step lowers the cost.
    Stalled,
    /// `max_iters` reached.
    MaxIters,
}

/// The last accepted step: ρ (realised over predicted fall) and the
/// Gauss–Newton step's predicted and the step's realised fall, in units of
/// the noise variance (Δχ²).
#[derive(Debug, Clone, Copy)]
pub(crate) struct LastStep {
    pub(crate) rho: f64,
    pub(crate) promised: f64,
    pub(crate) realised: f64,
}

/// The result of [`solve`].
pub(crate) struct Solution<P: Problem> {
    pub(crate) x: P::Point,
    pub(crate) eval: P::Eval,
    pub(crate) cost: f64,
    /// The normal equations at `x` when the last ones built are there.
    pub(crate) normal: Option<P::Normal>,
    /// Normal equations built.
    pub(crate) iterations: u64,
    pub(crate) stop: Stop,
    pub(crate) last_step: Option<LastStep>,
}

/// Levenberg–Marquardt from `x`, evaluated as `start` = (cost, evaluation).
///
/// # Errors
/// The problem's error where its normal equations cannot be built.
pub(crate) fn solve<P: Problem>(
    problem: &mut P,
    mut x: P::Point,
    start: (f64, P::Eval),
    options: &Options,
) -> Result<Solution<P>, P::Error> {
    let (mut cost, mut eval) = start;
    let dof = options.dof;
    let mut lambda = options.lambda;
    let mut nu = 2.0;
    let mut iterations = 0;
    let mut small_steps = 0;
    let mut last_step = None;
    let mut current = None;
    let stop = loop {
        if cost <= options.cost_floor {
            break Stop::Converged;
        }
        if iterations >= options.max_iters {
            break Stop::MaxIters;
        }
        let normal = problem.normal(&x, &eval)?;
        iterations += 1;
        let gn_gain = normal.gain(&normal.step(0.0));
        if gn_gain <= options.tolerance * cost / dof {
            current = Some(normal);
            break Stop::Converged;
        }
        let mut rejected = 0;
        let accepted = loop {
            let step = normal.step(lambda);
            let predicted = normal.gain(&step);
            let trial = problem.apply(&x, &step);
            let (new_cost, new_eval) = problem.evaluate(&trial);
            let rho = if predicted > 0.0 {
                (cost - new_cost) / predicted
            } else {
                -1.0
            };
            if new_cost < cost && rho > 0.0 {
                break Some((trial, new_cost, new_eval, rho));
            }
            lambda = if lambda == 0.0 {
                LAMBDA_FROM_ZERO
            } else {
                lambda * nu
            };
            nu *= 2.0;
            rejected += 1;
            if rejected >= options.max_rejected {
                break None;
            }
        };
        let Some((trial, new_cost, new_eval, rho)) = accepted else {
            current = Some(normal);
            break Stop::Stalled;
        };
        let gained = cost - new_cost;
        x = trial;
        eval = new_eval;
        cost = new_cost;
        lambda *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
        nu = 2.0;
        last_step = Some(LastStep {
            rho,
            promised: gn_gain / (cost / dof),
            realised: gained / (cost / dof),
        });
        if gained <= 1e-15 * cost {
            break Stop::Converged;
        }
        if let Some(s) = options.settled {
            small_steps = if gained <= s.fraction * cost / dof {
                small_steps + 1
            } else {
                0
            };
            if small_steps >= s.steps {
                break Stop::Settled;
            }
        }
    };
    Ok(Solution {
        x,
        eval,
        cost,
        normal: current,
        iterations,
        stop,
        last_step,
    })
}

// ---------------------------------------------------------------------------
// Uncertainties
// ---------------------------------------------------------------------------

/// The information matrix at the optimum, equilibrated by `d` (the norms
/// of the Jacobian's columns, √ of its diagonal), decomposed: the
/// pseudo-inverse (equilibrated) over the determined directions, the
/// undetermined (null) directions, the condition number of JᵀJ.
pub(crate) struct Information {
    pub(crate) d: Vec<f64>,
    pub(crate) pinv: DMatrix<f64>,
    pub(crate) null: Vec<DVector<f64>>,
    pub(crate) cond: f64,
    /// Why there are no standard errors (the decomposition failed).
    pub(crate) failed: bool,
}

/// The equilibration of a matrix whose diagonal is `diag` (squared column
/// norms): a column below [`ZERO_COLUMN`] of the largest norm (the
/// coordinates share one scale) is round-off, e.g. ∂T/∂vs when ts − td is
/// a few ulps: it is zeroed (with norm 1), or equilibration would blow it
/// up into a spurious direction.
fn equilibration(norms: &[f64]) -> (Vec<bool>, Vec<f64>) {
    let max = norms.iter().fold(0.0f64, |a, &b| a.max(b));
    let live: Vec<bool> = norms
        .iter()
        .map(|&c| c.is_finite() && c > ZERO_COLUMN * max)
        .collect();
    let d = norms
        .iter()
        .zip(&live)
        .map(|(&c, &l)| if l { c } else { 1.0 })
        .collect();
    (live, d)
}

impl Information {
    /// From the Jacobian J (n × p), by an SVD of its equilibrated columns.
    pub(crate) fn of_jacobian(jac: &DMatrix<f64>) -> Information {
        let (n, p) = jac.shape();
        let norms: Vec<f64> = jac.column_iter().map(|c| c.norm()).collect();
        let (live, d) = equilibration(&norms);
        let scaled = DMatrix::from_fn(n, p, |i, j| if live[j] { jac[(i, j)] / d[j] } else { 0.0 });
        let mut info = Information::empty(d);
        match SVD::try_new(scaled, false, true, f64::EPSILON, 10_000)
            .and_then(|svd| svd.v_t.clone().map(|vt| (svd.singular_values, vt)))
        {
            Some((sv, vt)) => {
                let smax = sv.max();
                let smin = sv.min();
                if smin > 0.0 {
                    info.cond = (smax / smin).powi(2);
                }
                for (k, &s) in sv.iter().enumerate() {
                    let v = vt.row(k).transpose();
                    if smax > 0.0 && s > SINGULAR_CUTOFF * smax {
                        info.pinv += &v * v.transpose() / (s * s);
                    } else {
                        info.null.push(v);
                    }
                }
            }
            None => info.fail(p),
        }
        info
    }

    /// From the normal matrix JᵀJ (p × p), by an eigen-decomposition of it
    /// equilibrated to a unit diagonal.
    pub(crate) fn of_normal(h: &DMatrix<f64>) -> Information {
        let p = h.nrows();
        let norms: Vec<f64> = (0..p)
            .map(|j| {
                let v = h[(j, j)];
                if v > 0.0 && v.is_finite() {
                    v.sqrt()
                } else {
                    0.0
                }
            })
            .collect();
        let (live, d) = equilibration(&norms);
        let scaled = DMatrix::from_fn(p, p, |i, j| {
            if live[i] && live[j] {
                h[(i, j)] / (d[i] * d[j])
            } else {
                0.0
            }
        });
        let mut info = Information::empty(d);
        match SymmetricEigen::try_new(scaled, f64::EPSILON, 1000) {
            Some(eig) => {
                let lmax = eig.eigenvalues.iter().fold(0.0f64, |a, &l| a.max(l));
                let lmin = eig.eigenvalues.iter().fold(f64::INFINITY, |a, &l| a.min(l));
                if lmin > 0.0 {
                    info.cond = lmax / lmin;
                }
                for (l, v) in eig.eigenvalues.iter().zip(eig.eigenvectors.column_iter()) {
                    if lmax > 0.0 && *l > SINGULAR_CUTOFF * SINGULAR_CUTOFF * lmax {
                        info.pinv += v * v.transpose() / *l;
                    } else {
                        info.null.push(v.into_owned());
                    }
                }
            }
            None => info.fail(p),
        }
        info
    }

    fn empty(d: Vec<f64>) -> Information {
        let p = d.len();
        Information {
            d,
            pinv: DMatrix::zeros(p, p),
            null: Vec::new(),
            cond: f64::INFINITY,
            failed: false,
        }
    }

    /// No decomposition: every direction undetermined.
    fn fail(&mut self, p: usize) {
        self.failed = true;
        self.pinv = DMatrix::zeros(p, p);
        self.null = (0..p)
            .map(|j| DVector::from_fn(p, |i, _| f64::from(u8::from(i == j))))
            .collect();
    }

    /// Whether each parameter takes part in an undetermined direction.
    pub(crate) fn undetermined(&self) -> Vec<bool> {
        (0..self.d.len())
            .map(|j| self.null.iter().any(|v| v[j].abs() > NULL_COMPONENT))
            .collect()
    }

    /// The factors from the equilibrated coordinates to the parameters:
    /// dθⱼ/dxⱼ / dⱼ.
    pub(crate) fn to_theta(&self, dtheta: &[f64]) -> Vec<f64> {
        dtheta.iter().zip(&self.d).map(|(t, d)| t / d).collect()
    }

    /// The pseudo-inverse of the (unequilibrated) information matrix.
    pub(crate) fn inverse(&self) -> DMatrix<f64> {
        let p = self.d.len();
        DMatrix::from_fn(p, p, |i, j| self.pinv[(i, j)] / (self.d[i] * self.d[j]))
    }

    /// The standard errors, covariance, undetermined directions,
    /// correlations and warnings of one branch's parameters, with noise
    /// variance `s2` and `to_theta` from [`Information::to_theta`].
    pub(crate) fn block(
        &self,
        s2: f64,
        to_theta: &[f64],
        block: &Block<'_>,
        wording: &Wording,
    ) -> BlockUncertainty {
        let undetermined = self.undetermined();
        let names = block.names;
        let k = names.len();
        let g = |a: usize| block.index[a];
        let mut stderr = BTreeMap::new();
        for (a, name) in names.iter().enumerate() {
            let j = g(a);
            // √ of each factor separately: θ² alone may overflow.
            let e = if undetermined[j] {
                f64::INFINITY
            } else {
                to_theta[j].abs() * (s2 * self.pinv[(j, j)]).max(0.0).sqrt()
            };
            stderr.insert(name.to_string(), e);
        }
        let covariance: Vec<Vec<f64>> = (0..k)
            .map(|a| {
                (0..k)
                    .map(|b| s2 * to_theta[g(a)] * self.pinv[(g(a), g(b))] * to_theta[g(b)])
                    .collect()
            })
            .collect();
        let null_space: Vec<Vec<f64>> = self
            .null
            .iter()
            .filter(|v| (0..k).any(|a| v[g(a)].abs() > NULL_COMPONENT))
            .map(|v| (0..k).map(|a| to_theta[g(a)] * v[g(a)]).collect())
            .collect();
        let equilibration: Vec<f64> = (0..k).map(|a| to_theta[g(a)]).collect();
        let mut warnings = self.parameter_warnings(&stderr, &undetermined, block, wording);
        let correlation = self.correlations(to_theta, &undetermined, block, wording, &mut warnings);
        BlockUncertainty {
            stderr,
            covariance,
            null_space,
            equilibration,
            correlation,
            warnings,
        }
    }

    /// The warnings on a block's parameters: no decomposition, the
    /// undetermined ones, those at a bound, those not identifiable.
    fn parameter_warnings(
        &self,
        stderr: &BTreeMap<String, f64>,
        undetermined: &[bool],
        block: &Block<'_>,
        wording: &Wording,
    ) -> Vec<String> {
        let (form, names) = (block.label, block.names);
        let g = |a: usize| block.index[a];
        let mut warnings = Vec::new();
        if self.failed {
            warnings.push(format!("{form}: {}", wording.failed));
        }
        let which: Vec<String> = (0..names.len())
            .filter(|&a| undetermined[g(a)])
            .map(|a| format!("`{}`", names[a]))
            .collect();
        if !which.is_empty() {
            warnings.push(format!(
                "{form}: {} is singular or ill-conditioned (condition number {:.3e} > 1e12): {} not determined by {}; stderr reported as infinite",
                wording.matrix,
                self.cond,
                if which.len() == 1 {
                    format!("{} is", which[0])
                } else {
                    format!("{} are", which.join(", "))
                },
                wording.source
            ));
        }
        for (a, name) in names.iter().enumerate() {
            if let Some(side) = block.at_bound[a] {
                warnings.push(format!(
                    "{form}: parameter `{name}` = {:.6e} is at its {side} bound: {} it",
                    block.theta[a], wording.does_not_determine
                ));
            }
        }
        for (a, name) in names.iter().enumerate() {
            let (e, v) = (stderr[*name], block.theta[a]);
            if e.is_finite() && e > MAX_RELATIVE_STDERR * v.abs() {
                warnings.push(format!(
                    "{form}: parameter `{name}` = {v:.6e} ± {e:.3e} ({:.0} %) is not identifiable from {}",
                    100.0 * e / v.abs(),
                    wording.source
                ));
            }
        }
        warnings
    }

    /// The correlations of a block's determined parameters, with a warning
    /// for each pair above [`MAX_CORRELATION`].
    fn correlations(
        &self,
        to_theta: &[f64],
        undetermined: &[bool],
        block: &Block<'_>,
        wording: &Wording,
        warnings: &mut Vec<String>,
    ) -> Vec<(String, String, f64)> {
        let (form, names) = (block.label, block.names);
        let k = names.len();
        let g = |a: usize| block.index[a];
        let mut correlation = Vec::new();
        for a in 0..k {
            for b in a + 1..k {
                let (i, j) = (g(a), g(b));
                if undetermined[i] || undetermined[j] {
                    continue;
                }
                let den = (self.pinv[(i, i)] * self.pinv[(j, j)]).sqrt();
                if !(den > 0.0 && den.is_finite()) {
                    continue;
                }
                // dθ/dx has the sign of the coordinate's scale.
                let sign = (to_theta[i] * to_theta[j]).signum();
                let r = (sign * self.pinv[(i, j)] / den).clamp(-1.0, 1.0);
                if r.abs() > MAX_CORRELATION {
                    warnings.push(format!(
                        "{form}: parameters `{}` and `{}` are correlated (r = {r:.5}): {} only a combination of them",
                        names[a], names[b], wording.determines
                    ));
                }
                correlation.push((names[a].to_string(), names[b].to_string(), r));
            }
        }
        correlation
    }
}

/// One branch's (or law's) parameters among a fit's: their names, their columns
/// (`index[a]` for the a-th name), values and bounds reached.
pub(crate) struct Block<'a> {
    /// What the warnings name: the branch's form, or the law.
    pub(crate) label: &'a str,
    pub(crate) names: &'a [&'static str],
    pub(crate) index: Vec<usize>,
    pub(crate) theta: Vec<f64>,
    pub(crate) at_bound: Vec<Option<&'static str>>,
}

/// How a fit's warnings name its evidence.
pub(crate) struct Wording {
    pub(crate) matrix: &'static str,
    pub(crate) source: &'static str,
    pub(crate) does_not_determine: &'static str,
    pub(crate) determines: &'static str,
    pub(crate) failed: &'static str,
}

/// A fit of measured forces against speed.
pub(crate) const DATA: Wording = Wording {
    matrix: "JᵀWJ",
    source: "the data",
    does_not_determine: "the data do not determine",
    determines: "the data determine",
    failed: "the SVD of the Jacobian did not converge; no standard errors",
};

/// A fit of simulated motion to the measured one.
pub(crate) const MOTION: Wording = Wording {
    matrix: "JᵀJ",
    source: "the motion",
    does_not_determine: "the motion does not determine",
    determines: "the motion determines",
    failed: "the eigen-decomposition of JᵀJ did not converge; no standard errors",
};

/// [`Information::block`]'s result.
pub(crate) struct BlockUncertainty {
    pub(crate) stderr: BTreeMap<String, f64>,
    pub(crate) covariance: Vec<Vec<f64>>,
    pub(crate) null_space: Vec<Vec<f64>>,
    pub(crate) equilibration: Vec<f64>,
    pub(crate) correlation: Vec<(String, String, f64)>,
    pub(crate) warnings: Vec<String>,
}

/// The standard error of gᵀθ, a linear combination of a block's
/// parameters θ, by the delta method: √(gᵀ·C·g) with C the block's
/// `covariance`; infinite when g meets an undetermined direction (a
/// vector of `null_space`, in the parameters: `equilibration ∘ v` for a
/// unit vector v); NaN where C lacks an entry.
pub(crate) fn stderr_along(
    g: &[f64],
    covariance: &[Vec<f64>],
    null_space: &[Vec<f64>],
    equilibration: &[f64],
) -> f64 {
    // ∂T/∂(equilibrated coordinates), in which the null vectors are unit
    // vectors: gᵀu = g'ᵀv.
    let norm: f64 = g
        .iter()
        .zip(equilibration)
        .map(|(a, e)| (a * e).powi(2))
        .sum::<f64>()
        .sqrt();
    for u in null_space {
        // A null direction has a variance over 1e12 times that of the
        // best-determined one, so a relative component above 1e-6
        // dominates the band.
        let dot: f64 = g.iter().zip(u).map(|(a, b)| a * b).sum();
        if dot.abs() > 1e-6 * norm {
            return f64::INFINITY;
        }
    }
    let mut var = 0.0;
    for (i, gi) in g.iter().enumerate() {
        for (j, gj) in g.iter().enumerate() {
            let c = covariance
                .get(i)
                .and_then(|row| row.get(j))
                .copied()
                .unwrap_or(f64::NAN);
            var += gi * c * gj;
        }
    }
    // Round-off can leave a tiny negative gᵀCg; NaN stays NaN.
    if var < 0.0 {
        0.0
    } else {
        var.sqrt()
    }
}

impl BlockUncertainty {
    /// [`stderr_along`] this block's parameters.
    pub(crate) fn stderr_along(&self, g: &[f64]) -> f64 {
        stderr_along(g, &self.covariance, &self.null_space, &self.equilibration)
    }

    /// The correlations keyed `a:b` by their parameters' names.
    pub(crate) fn correlation_by_pair(&self) -> BTreeMap<String, f64> {
        self.correlation
            .iter()
            .map(|(a, b, r)| (format!("{a}:{b}"), *r))
            .collect()
    }
}

#[cfg(test)]
mod tests;
