//! Output error as a problem of the shared least-squares layer
//! ([`crate::identify::lsq`]): the arrow-shaped normal equations with the
//! nuisances eliminated cycle by cycle, and the Jacobians by central
//! differences.

use super::problem::*;
use super::*;
use crate::identify::lsq::{self, pinv_symmetric};

/// The models at u and at u ± h_j (or why each is not one), and the steps
/// (h⁺, h⁻) taken.
type Perturbed = (Vec<Result<Models, ModelError>>, Vec<(f64, f64)>);

/// A point of the problem: the global coordinates and each cycle's
/// nuisances.
pub(super) type Point = (Vec<f64>, Vec<[f64; NUISANCES]>);

impl lsq::Problem for Solver<'_, '_> {
    type Point = Point;
    /// The active cycles' simulations.
    type Eval = Vec<SimResult>;
    type Normal = Normal;
    type Error = std::convert::Infallible;

    fn evaluate(&mut self, (u, w): &Point) -> (f64, Vec<SimResult>) {
        let sims = Solver::evaluate(self, u, w);
        (cost_of(&sims), sims)
    }

    fn normal(&mut self, (u, w): &Point, at: &Vec<SimResult>) -> Result<Normal, Self::Error> {
        self.u.clone_from(u);
        self.w.clone_from(w);
        let (normal, warnings) = Solver::normal(self, at);
        self.fd_warnings = warnings;
        Ok(normal)
    }

    fn apply(&self, x: &Point, step: &Step) -> Point {
        Solver::apply(self, x, step)
    }
}

// ---------------------------------------------------------------------------
// Linear algebra
// ---------------------------------------------------------------------------

/// The normal equations of the arrow-shaped problem: global block A, and
/// per cycle its coupling B (p×q), own block D (q×q) and gradient parts.
pub(super) struct Normal {
    pub(super) a: DMatrix<f64>,
    pub(super) g: DVector<f64>,
    pub(super) b: Vec<DMatrix<f64>>,
    pub(super) d: Vec<DMatrix<f64>>,
    pub(super) h: Vec<DVector<f64>>,
}

/// A step: global part and per-cycle nuisance parts.
pub(super) struct Step {
    pub(super) du: DVector<f64>,
    pub(super) dw: Vec<DVector<f64>>,
}

impl lsq::Normal for Normal {
    type Step = Step;

    /// Marquardt's scaling (the diagonal multiplied by 1 + λ), the
    /// nuisances eliminated cycle by cycle.
    fn step(&self, lambda: f64) -> Step {
        let damp = |m: &DMatrix<f64>| {
            let mut m = m.clone();
            for i in 0..m.nrows() {
                m[(i, i)] *= 1.0 + lambda;
            }
            m
        };
        let mut s = damp(&self.a);
        let mut rhs = -self.g.clone();
        let mut dinv = Vec::with_capacity(self.d.len());
        for ((b, d), h) in self.b.iter().zip(&self.d).zip(&self.h) {
            let di = pinv_symmetric(&damp(d), 1e-14);
            s -= b * &di * b.transpose();
            rhs += b * (&di * h);
            dinv.push(di);
        }
        let du = pinv_symmetric(&s, 1e-14) * rhs;
        let dw = self
            .b
            .iter()
            .zip(&self.h)
            .zip(&dinv)
            .map(|((b, h), di)| -(di * (h + b.transpose() * &du)))
            .collect();
        Step { du, dw }
    }

    fn gain(&self, step: &Step) -> f64 {
        let du = &step.du;
        let mut lin = self.g.dot(du);
        let mut quad = du.dot(&(&self.a * du));
        for (((b, d), h), dw) in self.b.iter().zip(&self.d).zip(&self.h).zip(&step.dw) {
            lin += h.dot(dw);
            quad += 2.0 * du.dot(&(b * dw)) + dw.dot(&(d * dw));
        }
        -(lin + 0.5 * quad)
    }
}

impl Normal {
    /// The Schur complement A − Σ B D⁺ Bᵀ: the information on the global
    /// parameters with the nuisances profiled out.
    pub(super) fn schur(&self) -> DMatrix<f64> {
        let mut s = self.a.clone();
        for (b, d) in self.b.iter().zip(&self.d) {
            s -= b * pinv_symmetric(d, 1e-14) * b.transpose();
        }
        s
    }
}

// ---------------------------------------------------------------------------
// The fit
// ---------------------------------------------------------------------------

/// The solver's state and counters.
pub(super) struct Solver<'p, 'a> {
    pub(super) pb: &'p Problem<'a>,
    /// Indices of the cycles taking part.
    pub(super) active: Vec<usize>,
    pub(super) u: Vec<f64>,
    /// Nuisances per cycle (all cycles, q used).
    pub(super) w: Vec<[f64; NUISANCES]>,
    pub(super) evaluations: u64,
    /// η of the step rule (see [`Solver::jacobians`]).
    pub(super) step: f64,
    /// Per global parameter, the largest |∂r/∂u| of the last Jacobian
    /// (1 before the first).
    pub(super) sensitivity: Vec<f64>,
    /// The same per cycle and nuisance.
    pub(super) nuisance_sensitivity: Vec<[f64; NUISANCES]>,
    /// The warnings of the last Jacobian.
    pub(super) fd_warnings: Vec<String>,
}

impl Solver<'_, '_> {
    pub(super) fn models(&self, laws: &[Asymmetric]) -> Vec<Result<Models, ModelError>> {
        laws.iter().map(|l| self.pb.model(l)).collect()
    }

    /// Simulates the active cycles at (u, w).
    pub(super) fn evaluate(&mut self, u: &[f64], w: &[[f64; NUISANCES]]) -> Vec<SimResult> {
        let model = match self.pb.model(&self.pb.law(u)) {
            Ok(m) => m,
            Err(e) => return vec![Err(CycleFailure::Model(e))],
        };
        let tasks: Vec<_> = self.active.iter().map(|&c| (c, 0, w[c])).collect();
        self.evaluations += tasks.len() as u64;
        self.pb.run(&[model], &tasks)
    }

    /// The normal equations at (u, w), with the base simulations `base`
    /// (one per active cycle).
    pub(super) fn normal(&mut self, base: &[SimResult]) -> (Normal, Vec<String>) {
        let (p, q) = (self.pb.p, self.pb.q);
        let (jacobians, warnings) = self.jacobians(base);
        let mut normal = Normal {
            a: DMatrix::zeros(p, p),
            g: DVector::zeros(p),
            b: Vec::new(),
            d: Vec::new(),
            h: Vec::new(),
        };
        for (jac, sim) in jacobians.iter().zip(base) {
            let r0 = &sim.as_ref().expect("active cycles simulate").residuals;
            let r = DVector::from_column_slice(r0);
            let jg = jac.columns(0, p);
            let jn = jac.columns(p, q);
            normal.a += jg.transpose() * jg;
            normal.g += jg.transpose() * &r;
            normal.b.push(jg.transpose() * jn);
            normal.d.push(jn.transpose() * jn);
            normal.h.push(jn.transpose() * &r);
        }
        (normal, warnings)
    }

    /// Per active cycle, the Jacobian of its residuals with respect to the
    /// global parameters then its nuisances, by central differences with
    /// the base simulations `base`.
    ///
    /// The step for coordinate j is h_j = η·max(1, |u_j|)/max(1, s_j),
    /// η = rtol^(1/3), s_j the largest |∂r/∂u_j| of the previous Jacobian
    /// (residuals in units of the rig's length L): each perturbation then
    /// moves the simulated outputs by at most about η·L, which balances
    /// the truncation error O(h²) against the simulation's error ~rtol/h in
    /// the outputs' own scale. The scaling matters for the static value
    /// and the restart position: a unit change moves the breakaway by a
    /// whole stick (δt = δTs/(k·|vb|)), so their columns are large and
    /// strongly curved.
    pub(super) fn jacobians(&mut self, base: &[SimResult]) -> (Vec<DMatrix<f64>>, Vec<String>) {
        let pb = self.pb;
        let (p, q) = (pb.p, pb.q);
        let (models, spans) = self.perturbed_models();
        let base_model = models[0].clone().expect("the base point simulated");
        let usable: Vec<Models> = models
            .iter()
            .map(|m| m.clone().unwrap_or_else(|_| base_model.clone()))
            .collect();
        let hq = |c: usize, i: usize| self.step / self.nuisance_sensitivity[c][i].max(1.0);
        let mut tasks = Vec::new();
        for &c in &self.active {
            for j in 0..p {
                for side in 0..2 {
                    tasks.push((c, 1 + 2 * j + side, self.w[c]));
                }
            }
            for i in 0..q {
                for sign in [1.0, -1.0] {
                    let mut w = self.w[c];
                    w[i] += sign * hq(c, i);
                    tasks.push((c, 0, w));
                }
            }
        }
        self.evaluations += tasks.len() as u64;
        let mut results = pb.run(&usable, &tasks);
        // A perturbed law that is not a valid model has no simulation.
        for (t, r) in tasks.iter().zip(results.iter_mut()) {
            if let Err(e) = &models[t.1] {
                *r = Err(CycleFailure::Model(e.clone()));
            }
        }
        let per_cycle = 2 * (p + q);
        let mut warnings = Vec::new();
        let mut jacobians = Vec::with_capacity(self.active.len());
        for (ci, &c) in self.active.iter().enumerate() {
            let r0 = &base[ci].as_ref().expect("active cycles simulate").residuals;
            let mut jac = DMatrix::<f64>::zeros(r0.len(), p + q);
            let chunk = &results[ci * per_cycle..(ci + 1) * per_cycle];
            for j in 0..p {
                let (hp, hm) = spans[j];
                let sides = [(&chunk[2 * j], hp), (&chunk[2 * j + 1], hm)];
                if !difference_column(&mut jac, j, r0, sides) {
                    warnings.push(format!(
                        "{}: no derivative for parameter {j}: both perturbed simulations failed",
                        pb.cycle_name(c)
                    ));
                }
            }
            for i in 0..q {
                let at = 2 * p + 2 * i;
                let h = hq(c, i);
                let sides = [(&chunk[at], h), (&chunk[at + 1], -h)];
                difference_column(&mut jac, p + i, r0, sides);
            }
            jacobians.push(jac);
        }
        self.remember_sensitivities(&jacobians);
        (jacobians, warnings)
    }

    /// The models at u and at u ± h_j for each global coordinate j
    /// (clamped into its bounds), with the steps (h⁺, h⁻) taken.
    fn perturbed_models(&self) -> Perturbed {
        let pb = self.pb;
        let hs: Vec<f64> = self
            .u
            .iter()
            .zip(&self.sensitivity)
            .map(|(x, s)| self.step * x.abs().max(1.0) / s.max(1.0))
            .collect();
        let mut laws = vec![pb.law(&self.u)];
        let mut spans = Vec::with_capacity(pb.p);
        for j in 0..pb.p {
            let coord = pb.coord(j);
            let plus = (self.u[j] + hs[j]).min(coord.hi);
            let minus = (self.u[j] - hs[j]).max(coord.lo);
            for v in [plus, minus] {
                let mut u = self.u.clone();
                u[j] = v;
                laws.push(pb.law(&u));
            }
            spans.push((plus - self.u[j], minus - self.u[j]));
        }
        (self.models(&laws), spans)
    }

    /// The largest |∂r/∂u_j| and, per cycle, |∂r/∂w_i| of `jacobians`,
    /// for the next steps.
    fn remember_sensitivities(&mut self, jacobians: &[DMatrix<f64>]) {
        let (p, q) = (self.pb.p, self.pb.q);
        let mut sensitivity = vec![0.0f64; p];
        for (jac, &c) in jacobians.iter().zip(&self.active) {
            for (j, s) in sensitivity.iter_mut().enumerate() {
                *s = s.max(jac.column(j).amax());
            }
            for i in 0..q {
                self.nuisance_sensitivity[c][i] = jac.column(p + i).amax();
            }
        }
        self.sensitivity = sensitivity;
    }

    /// `(u, w)` moved by `step`, the global coordinates kept within their
    /// bounds.
    pub(super) fn apply(&self, (u, w): &Point, step: &Step) -> Point {
        let pb = self.pb;
        let mut u = u.clone();
        for f in &pb.free {
            for (j, c) in f.coords.iter().enumerate() {
                let i = f.offset + j;
                u[i] = (u[i] + step.du[i]).clamp(c.lo, c.hi);
            }
        }
        let mut w = w.clone();
        for (ci, &c) in self.active.iter().enumerate() {
            for (wi, d) in w[c].iter_mut().zip(step.dw[ci].iter()) {
                *wi += d;
            }
        }
        (u, w)
    }
}

/// Column `col` of `jac` by the difference of the simulations on either
/// side, each with its step (a failed side is replaced by the base
/// residuals `r0` at step 0); false when both failed or the steps cancel.
fn difference_column(
    jac: &mut DMatrix<f64>,
    col: usize,
    r0: &[f64],
    [(plus, hp), (minus, hm)]: [(&SimResult, f64); 2],
) -> bool {
    let (a, ha, b, hb) = match (plus, minus) {
        (Ok(a), Ok(b)) => (a.residuals.as_slice(), hp, b.residuals.as_slice(), hm),
        (Ok(a), Err(_)) => (a.residuals.as_slice(), hp, r0, 0.0),
        (Err(_), Ok(b)) => (r0, 0.0, b.residuals.as_slice(), hm),
        (Err(_), Err(_)) => return false,
    };
    let span = ha - hb;
    if span == 0.0 {
        return false;
    }
    for k in 0..r0.len() {
        jac[(k, col)] = (a[k] - b[k]) / span;
    }
    true
}
