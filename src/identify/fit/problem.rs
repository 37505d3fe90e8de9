//! The least-squares problem in internal coordinates, for the shared
//! Levenberg–Marquardt ([`crate::identify::lsq`]), and its profile for the starts.

use super::*;
use crate::model::laws::Branch;

/// The weighted least-squares problem in internal coordinates: residuals
/// r̃ᵢ = √ŵᵢ·(T(vᵢ) − Fᵢ)/F_scale with ŵ = w/max(w), cost ½‖r̃‖².
#[derive(Debug, Clone)]
pub(super) struct Lsq {
    pub(super) form: Form,
    pub(super) speed: Vec<f64>,
    pub(super) force: Vec<f64>,
    pub(super) sqrt_w: Vec<f64>,
    /// The fixed parameters (order of [`Form::fixed`]).
    pub(super) fixed: Vec<f64>,
    pub(super) coords: Vec<Coord>,
    pub(super) force_scale: f64,
}

impl Lsq {
    pub(super) fn p(&self) -> usize {
        self.coords.len()
    }

    pub(super) fn theta(&self, x: &[f64]) -> [f64; MAX_FITTED] {
        let mut t = [0.0; MAX_FITTED];
        for (j, c) in self.coords.iter().enumerate() {
            t[j] = c.theta(x[j]);
        }
        t
    }

    /// The curve at x and the factors from its derivatives to ∂(T/F_scale)/∂x.
    pub(super) fn curve(&self, x: &[f64]) -> (Branch, [f64; MAX_FITTED]) {
        let mut d = [0.0; MAX_FITTED];
        for (j, c) in self.coords.iter().enumerate() {
            d[j] = c.chain(x[j]) / self.force_scale;
        }
        (self.branch(x), d)
    }

    /// The decays' origin: the fixed smallest speed, or 0.
    pub(super) fn origin(&self) -> f64 {
        self.form.origin(&self.fixed).unwrap_or(0.0)
    }

    /// The branch at x.
    pub(super) fn branch(&self, x: &[f64]) -> Branch {
        Branch::from_slices(self.form, &self.theta(x)[..self.p()], &self.fixed)
            .expect("the coordinates and fixed values of the form")
    }

    /// r̃ᵢ, with the row ∂r̃ᵢ/∂x written into `row`.
    #[inline]
    pub(super) fn row(
        &self,
        curve: &Branch,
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
    pub(super) fn cost(&self, x: &[f64]) -> f64 {
        let curve = self.branch(x);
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
    pub(super) fn gradient_hessian(&self, x: &[f64]) -> Option<(DVector<f64>, DMatrix<f64>)> {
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
    pub(super) fn jacobian(&self, x: &[f64]) -> (DMatrix<f64>, DVector<f64>) {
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
    pub(super) fn cost_floor(&self) -> f64 {
        let sum_w: f64 = self.sqrt_w.iter().map(|s| s * s).sum();
        0.5 * (64.0 * f64::EPSILON).powi(2) * sum_w
    }

    /// Every k-th point, so that at most `max` remain.
    pub(super) fn subsample(&self, max: usize) -> Lsq {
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
    pub(super) fn project(&self, x: &mut [f64], linear: &[usize]) -> f64 {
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
        let Some(sol) = lsq::solve_symmetric(&m, &b, 1e-12) else {
            return f64::INFINITY;
        };
        for (a, &j) in linear.iter().enumerate() {
            x[j] = sol[a];
        }
        self.cost(x)
    }
}

// ---------------------------------------------------------------------------
// The least-squares layer's problem
// ---------------------------------------------------------------------------

impl lsq::Problem for Lsq {
    type Point = Vec<f64>;
    type Eval = ();
    type Normal = lsq::Dense;
    type Error = FitError;

    fn evaluate(&mut self, x: &Vec<f64>) -> (f64, ()) {
        (self.cost(x), ())
    }

    fn normal(&mut self, x: &Vec<f64>, _: &()) -> Result<lsq::Dense, FitError> {
        let (g, h) = self.gradient_hessian(x).ok_or_else(|| FitError::Solver {
            form: self.form,
            message: "non-finite gradient or Hessian of the least-squares cost".to_string(),
        })?;
        Ok(lsq::Dense { h, g })
    }

    fn apply(&self, x: &Vec<f64>, step: &DVector<f64>) -> Vec<f64> {
        x.iter()
            .zip(step.iter())
            .zip(&self.coords)
            .map(|((u, d), c)| (u + d).clamp(c.lo, c.hi))
            .collect()
    }
}

/// The cost with the linear coordinates projected out, as a function of
/// the nonlinear ones (for Nelder–Mead).
#[derive(Clone)]
pub(super) struct ProfileProblem<'p> {
    pub(super) lsq: &'p Lsq,
    pub(super) base: Vec<f64>,
    pub(super) nonlinear: &'p [usize],
    pub(super) linear: &'p [usize],
}

impl ProfileProblem<'_> {
    pub(super) fn full(&self, z: &[f64]) -> (f64, Vec<f64>) {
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
