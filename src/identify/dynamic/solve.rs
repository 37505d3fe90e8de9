//! The joint fit of a dynamic law's parameters to a measured force along
//! the measured motion, as a problem of the shared least-squares layer: the
//! force simulated along the motion ([`DynamicLaw::force_along`]) against
//! the measured one, the Jacobian by central differences in the internal
//! coordinates (each evaluation is one pass over the samples).

use nalgebra::{DMatrix, DVector};

use crate::identify::lsq::{self, Coord};
use crate::model::dynamic::{DynamicLaw, Kind};
use crate::model::form::{Dim, Role};
use crate::model::Branch;

/// Where each fitted parameter goes: the presliding part (index into
/// [`DynamicLaw::params`]) or a static branch (positive or negative, index
/// into its fitted parameters).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Slot {
    Presliding(usize),
    Positive(usize),
    Negative(usize),
}

/// The fitted parameters, their names and internal coordinates, around a
/// law whose other parameters stay as they are.
#[derive(Debug, Clone)]
pub(super) struct Layout {
    pub(super) base: DynamicLaw,
    pub(super) slots: Vec<Slot>,
    pub(super) names: Vec<String>,
    pub(super) coords: Vec<Coord>,
}

/// The coordinate of a presliding parameter of kind `kind` starting at
/// `value`, with the force scale `s` and speed scale `vmax`.
fn presliding_coord(kind: Kind, value: f64, s: f64, vmax: f64, stiffness: f64) -> Coord {
    match kind {
        // Anchored at the measured presliding stiffness: 1e-4 to 1e4 times it.
        Kind::Stiffness => Coord::log(stiffness, 1e4),
        // Anchored at 1 whatever the start, so that a refit cannot walk
        // the range away: 0.01 to 100.
        Kind::Exponent => Coord::log(1.0, 100.0),
        // Freed from its fixed ∞: from a rate that relaxes a slipping
        // element within a thousandth of its break-away travel at the top
        // speed.
        Kind::Rate => {
            let start = if value.is_finite() {
                value
            } else {
                1e3 * stiffness * vmax
            };
            Coord::log(start, 1e8)
        }
        Kind::Damping | Kind::Viscous => {
            // Scaled so that one unit is a tenth of the sliding force at
            // the top speed (viscous) or at the bristles' own speed.
            let scale = if kind == Kind::Viscous {
                0.1 * s / vmax
            } else {
                0.1 * s / vmax.max(s / stiffness * 1e-3)
            };
            Coord::bounded(scale, 0.0, f64::INFINITY)
        }
    }
}

/// The coordinate of a static branch's parameter.
fn static_coord(dim: Dim, role: Role, value: f64, s: f64, vmax: f64) -> Coord {
    match (dim, role) {
        (_, Role::DecaySpeed) => Coord::log(value.abs().max(1e-3 * vmax), 1e3),
        (_, Role::Shape) => Coord::time_constant(1.0, crate::model::form::SHAPE_RANGE),
        (Dim::Force, _) => Coord::linear(s),
        (Dim::Speed, _) => Coord::linear(vmax),
        (Dim::InverseSpeed, _) => Coord::linear(1.0 / vmax),
        (Dim::ForcePerSpeed, _) => Coord::linear(s / vmax),
        (Dim::Dimensionless, _) => Coord::linear(1.0),
    }
}

impl Layout {
    /// The fitted parameters of `law`: the presliding ones not fixed (or
    /// freed by name in `free`), then, when `with_static`, the static
    /// branches' fitted parameters.
    pub(super) fn new(
        law: &DynamicLaw,
        free: &[String],
        with_static: bool,
        vmax: f64,
        stiffness: f64,
    ) -> Layout {
        let s = 0.5 * (law.level(1e-300) + law.level(-1e-300));
        let mut slots = Vec::new();
        let mut names = Vec::new();
        let mut coords = Vec::new();
        for (j, spec) in law.law.def().params(law.elements).iter().enumerate() {
            if spec.fixed_at.is_some() && !free.contains(&spec.name) {
                continue;
            }
            slots.push(Slot::Presliding(j));
            names.push(spec.name.clone());
            coords.push(presliding_coord(
                spec.kind,
                law.params[j],
                s,
                vmax,
                stiffness,
            ));
        }
        if with_static {
            for (which, branch) in [("positive", &law.positive), ("negative", &law.negative)] {
                let form = branch.form();
                for (j, spec) in form.fitted_specs().iter().enumerate() {
                    slots.push(if which == "positive" {
                        Slot::Positive(j)
                    } else {
                        Slot::Negative(j)
                    });
                    names.push(format!("{which}.{}", spec.name));
                    coords.push(static_coord(
                        spec.dim,
                        spec.role,
                        branch.params()[j],
                        s,
                        vmax,
                    ));
                }
            }
        }
        Layout {
            base: law.clone(),
            slots,
            names,
            coords,
        }
    }

    /// The parameter values θ of the base law in the layout's order.
    pub(super) fn theta_of(&self, law: &DynamicLaw) -> Vec<f64> {
        self.slots
            .iter()
            .map(|slot| match *slot {
                Slot::Presliding(j) => law.params[j],
                Slot::Positive(j) => law.positive.params()[j],
                Slot::Negative(j) => law.negative.params()[j],
            })
            .collect()
    }

    /// The internal coordinates of `law`.
    pub(super) fn internal(&self, law: &DynamicLaw) -> Vec<f64> {
        self.theta_of(law)
            .iter()
            .zip(&self.coords)
            .map(|(t, c)| c.internal(*t))
            .collect()
    }

    /// The law at internal coordinates `x`.
    pub(super) fn law(&self, x: &[f64]) -> DynamicLaw {
        let mut law = self.base.clone();
        let mut pos = law.positive.params().to_vec();
        let mut neg = law.negative.params().to_vec();
        for ((slot, c), &xi) in self.slots.iter().zip(&self.coords).zip(x) {
            let theta = c.theta(xi);
            match *slot {
                Slot::Presliding(j) => law.params[j] = theta,
                Slot::Positive(j) => pos[j] = theta,
                Slot::Negative(j) => neg[j] = theta,
            }
        }
        law.positive = Branch::new(law.positive.form(), &pos);
        law.negative = Branch::new(law.negative.form(), &neg);
        law
    }

    /// dθ/dx at `x`.
    pub(super) fn dtheta(&self, x: &[f64]) -> Vec<f64> {
        self.coords
            .iter()
            .zip(x)
            .map(|(c, &xi)| c.dtheta(xi))
            .collect()
    }
}

/// The measured motion and force, and which samples the cost counts.
pub(super) struct Data<'a> {
    pub(super) t: &'a [f64],
    pub(super) x: &'a [f64],
    pub(super) force: &'a [f64],
    /// Samples in the cost (the first, the initial state, never is).
    pub(super) used: &'a [bool],
}

impl Data<'_> {
    /// The residuals (simulated − measured) of the used samples, `None`
    /// where the law is not defined (a non-finite force).
    pub(super) fn residuals(&self, law: &DynamicLaw) -> Option<Vec<f64>> {
        if law.validate().is_err() {
            return None;
        }
        let f = law.force_along(self.t, self.x, self.force[0]);
        let r: Vec<f64> = (0..f.len())
            .filter(|&i| self.used[i])
            .map(|i| f[i] - self.force[i])
            .collect();
        r.iter().all(|v| v.is_finite()).then_some(r)
    }
}

/// The problem: its layout and data.
pub(super) struct Problem<'a> {
    pub(super) layout: &'a Layout,
    pub(super) data: &'a Data<'a>,
}

/// The step of the central differences in internal coordinates.
const DIFF_STEP: f64 = 1e-5;

impl Problem<'_> {
    /// The Jacobian of the residuals at `x` (central differences; one-sided
    /// where a coordinate sits at its bound).
    pub(super) fn jacobian(&self, x: &[f64]) -> Option<DMatrix<f64>> {
        let p = x.len();
        let mut columns = Vec::with_capacity(p);
        for j in 0..p {
            let c = &self.layout.coords[j];
            let (lo, hi) = ((x[j] - DIFF_STEP).max(c.lo), (x[j] + DIFF_STEP).min(c.hi));
            if hi <= lo {
                return None;
            }
            let at = |v: f64| {
                let mut y = x.to_vec();
                y[j] = v;
                self.data.residuals(&self.layout.law(&y))
            };
            let (a, b) = (at(lo)?, at(hi)?);
            columns.push(
                a.iter()
                    .zip(&b)
                    .map(|(a, b)| (b - a) / (hi - lo))
                    .collect::<Vec<f64>>(),
            );
        }
        let n = columns.first().map_or(0, Vec::len);
        Some(DMatrix::from_fn(n, p, |i, j| columns[j][i]))
    }
}

impl lsq::Problem for Problem<'_> {
    type Point = Vec<f64>;
    type Eval = Option<Vec<f64>>;
    type Normal = lsq::Dense;
    type Error = SolveError;

    fn evaluate(&mut self, x: &Vec<f64>) -> (f64, Option<Vec<f64>>) {
        match self.data.residuals(&self.layout.law(x)) {
            Some(r) => (0.5 * r.iter().map(|v| v * v).sum::<f64>(), Some(r)),
            None => (f64::INFINITY, None),
        }
    }

    fn normal(&mut self, x: &Vec<f64>, at: &Option<Vec<f64>>) -> Result<lsq::Dense, SolveError> {
        let r = at.as_ref().ok_or(SolveError::Domain)?;
        let jac = self.jacobian(x).ok_or(SolveError::Domain)?;
        let rv = DVector::from_column_slice(r);
        Ok(lsq::Dense {
            h: jac.transpose() * &jac,
            g: jac.transpose() * rv,
        })
    }

    fn apply(&self, x: &Vec<f64>, step: &DVector<f64>) -> Vec<f64> {
        x.iter()
            .zip(step.iter())
            .zip(&self.layout.coords)
            .map(|((xi, d), c)| (xi + d).clamp(c.lo, c.hi))
            .collect()
    }
}

/// Why a dynamic solve has no result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub(super) enum SolveError {
    #[error("a parameter left the law's domain")]
    Domain,
}

/// The result of a solve.
pub(super) struct Solved {
    pub(super) x: Vec<f64>,
    pub(super) cost: f64,
    pub(super) iterations: u64,
    pub(super) stop: lsq::Stop,
}

/// Levenberg–Marquardt from `x0`.
pub(super) fn solve(
    layout: &Layout,
    data: &Data<'_>,
    x0: Vec<f64>,
    max_iters: u64,
) -> Result<Solved, SolveError> {
    let mut problem = Problem { layout, data };
    let n = data.used.iter().filter(|u| **u).count();
    let start = lsq::Problem::evaluate(&mut problem, &x0);
    if !start.0.is_finite() {
        return Err(SolveError::Domain);
    }
    let options = lsq::Options {
        max_iters,
        tolerance: 1e-8,
        dof: n.saturating_sub(x0.len()).max(1) as f64,
        lambda: 1e-3,
        max_rejected: 20,
        cost_floor: 0.0,
        settled: Some(lsq::Settled {
            fraction: 1e-6,
            steps: 4,
        }),
    };
    let solution = lsq::solve(&mut problem, x0, start, &options)?;
    Ok(Solved {
        x: solution.x,
        cost: solution.cost,
        iterations: solution.iterations,
        stop: solution.stop,
    })
}
