//! Internal coordinates, the least-squares problem and the trust-region solver on it.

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
pub(super) fn solve_symmetric(m: &DMatrix<f64>, b: &DVector<f64>) -> Option<DVector<f64>> {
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

pub(super) type TrState = IterState<DVector<f64>, DVector<f64>, (), DMatrix<f64>, (), f64>;

/// The full problem for the trust region; gradient and Hessian come from
/// one pass over the data and are cached for the call that follows.
pub(super) struct TrProblem<'p> {
    pub(super) lsq: &'p Lsq,
    /// Factor on the cost (see [`RESCALE_BELOW`]).
    pub(super) scale: f64,
    pub(super) cache: RefCell<Option<(DVector<f64>, DMatrix<f64>)>>,
    pub(super) cached_at: RefCell<Option<DVector<f64>>>,
}

impl TrProblem<'_> {
    pub(super) fn both(
        &self,
        x: &DVector<f64>,
    ) -> Result<(DVector<f64>, DMatrix<f64>), ArgminError> {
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

/// argmin's trust region with stopping rules for least squares (argmin's
/// own `TrustRegion` only stops at `max_iters`).
#[derive(Clone)]
pub(super) struct LsqTrustRegion {
    pub(super) inner: TrustRegion<Steihaug<DVector<f64>, f64>, f64>,
    /// Stop when the Gauss–Newton step would gain less than this × cost/dof.
    pub(super) tolerance: f64,
    pub(super) dof: f64,
    /// Round-off level of the (scaled) cost.
    pub(super) cost_floor: f64,
    pub(super) rejected: u32,
    /// The radius of the last step, to carry over a restart.
    pub(super) radius: f64,
}

/// Steihaug's CG returns a zero step once ‖gradient‖ < 1e-9 (an absolute
/// test inside argmin); before that happens the solve is restarted with the
/// cost rescaled so that ‖gradient‖ = 1.
pub(super) const RESCALE_BELOW: f64 = 1e-8;

/// Most restarts of [`trust_region`] (each gains a factor 1e8 in ‖gradient‖).
pub(super) const MAX_RESTARTS: u32 = 6;

/// Reason for stopping that asks [`trust_region`] to rescale and restart.
pub(super) const RESCALE: &str = "rescale";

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
