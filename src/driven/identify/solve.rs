//! The driven fit's least squares: the normal equations (with the
//! errors-in-variables correction of the mass) for the shared
//! Levenberg–Marquardt, and the residuals' batch-means meat for the
//! standard errors.

use super::*;
use crate::identify::lsq;

/// The normal equations at `theta`: JᵀWJ and JᵀW·r (r = measured −
/// predicted).
pub(super) fn normal(
    layout: &Layout,
    recs: &[Conditioned],
    designs: &[Design],
    weights: &[f64],
    theta: &[f64],
) -> (DMatrix<f64>, DVector<f64>) {
    let p = layout.p;
    let mut h = vec![0.0; p * p];
    let mut g = vec![0.0; p];
    let mut jac = [0.0; MAX_P];
    for ((rec, d), &w) in recs.iter().zip(designs).zip(weights) {
        for i in (0..rec.v.len()).filter(|&i| rec.used[i]) {
            let r = rec.force_slip[i] - d.pred[i];
            for (jj, col) in jac.iter_mut().zip(&d.cols) {
                *jj = col[i];
            }
            for j in 0..p {
                let wj = w * jac[j];
                g[j] += wj * r;
                for k in j..p {
                    h[j * p + k] += wj * jac[k];
                }
            }
        }
    }
    for j in 0..p {
        for k in 0..j {
            h[j * p + k] = h[k * p + j];
        }
    }
    // Errors in variables: the acceleration column's noise energy is not
    // the mass's information. (JᵀJ − N)·θ = Jᵀy, as a step from θ:
    // (JᵀJ − N)·δ = Jᵀr + N·θ.
    if let Some(j) = layout.mass {
        let energy: f64 = recs
            .iter()
            .zip(weights)
            .map(|(r, w)| w * r.accel_noise_energy)
            .sum();
        h[j * p + j] -= energy;
        g[j] += energy * theta[j];
    }
    (DMatrix::from_row_slice(p, p, &h), DVector::from_vec(g))
}

/// The design of every recording at θ.
pub(super) fn designs(layout: &Layout, recs: &[Conditioned], theta: &[f64]) -> Option<Vec<Design>> {
    recs.iter().map(|r| layout.design(r, theta)).collect()
}

/// A linear model's prediction at θ from its columns (which do not depend
/// on θ): no filtering again.
pub(super) fn repredict(
    layout: &Layout,
    recs: &[Conditioned],
    designs: &mut [Design],
    theta: &[f64],
) {
    for (rec, d) in recs.iter().zip(designs) {
        let known = if layout.mass.is_none() {
            layout.known_mass
        } else {
            0.0
        };
        for i in 0..d.pred.len() {
            d.pred[i] = known * rec.accel_slip[i]
                + d.cols.iter().zip(theta).map(|(c, t)| c[i] * t).sum::<f64>();
        }
    }
}

/// Σw·r² over the used samples of every recording, with the designs at θ.
fn cost_of(recs: &[Conditioned], designs: &[Design], weights: &[f64]) -> f64 {
    let mut cost = 0.0;
    for ((rec, d), &w) in recs.iter().zip(designs).zip(weights) {
        for i in (0..rec.v.len()).filter(|&i| rec.used[i]) {
            cost += w * (rec.force_slip[i] - d.pred[i]).powi(2);
        }
    }
    cost
}

/// Reciprocal condition number of H equilibrated to a unit diagonal.
pub(super) fn rcond(h: &DMatrix<f64>) -> f64 {
    let p = h.nrows();
    let mut a = h.clone();
    for j in 0..p {
        for k in 0..p {
            let s = (h[(j, j)] * h[(k, k)]).sqrt();
            a[(j, k)] = if s > 0.0 { h[(j, k)] / s } else { 0.0 };
        }
    }
    let e = a.symmetric_eigenvalues();
    let (lo, hi) = e.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| {
        (lo.min(v), hi.max(v.abs()))
    });
    if hi > 0.0 {
        lo / hi
    } else {
        0.0
    }
}

/// A solve's parameters, normal matrix and designs at them.
pub(super) type Solved = (Vec<f64>, DMatrix<f64>, Vec<Design>);

/// Why a driven solve has no result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub(super) enum SolveError {
    #[error("a parameter left the form's domain")]
    Domain,
    #[error(
        "the data do not determine the parameters (the normal equations are singular: \
         a parameter has no samples that move it, or two move the force the same way)"
    )]
    Singular,
}

/// Consecutive rejected steps after which no step lowers the cost.
const MAX_REJECTED: u32 = 20;

/// Most Levenberg–Marquardt iterations of a nonlinear model.
const MAX_ITERS: u64 = 100;

/// The solve stops when the Gauss–Newton step would move the parameters by
/// less than √TOLERANCE standard errors.
const TOLERANCE: f64 = 1e-10;

/// The driven fit as a problem of the shared least-squares layer: cost
/// ½Σw·r² (r = predicted − measured force), with the errors-in-variables
/// correction of the mass in its normal equations.
struct Driven<'a> {
    layout: &'a Layout,
    recs: &'a [Conditioned],
    weights: &'a [f64],
}

impl lsq::Problem for Driven<'_> {
    type Point = Vec<f64>;
    /// The designs at the point; `None` outside the forms' domain.
    type Eval = Option<Vec<Design>>;
    type Normal = lsq::Dense;
    type Error = SolveError;

    fn evaluate(&mut self, theta: &Vec<f64>) -> (f64, Option<Vec<Design>>) {
        match designs(self.layout, self.recs, theta) {
            Some(d) => (0.5 * cost_of(self.recs, &d, self.weights), Some(d)),
            None => (f64::INFINITY, None),
        }
    }

    fn normal(
        &mut self,
        theta: &Vec<f64>,
        at: &Option<Vec<Design>>,
    ) -> Result<lsq::Dense, SolveError> {
        let designs = at.as_ref().ok_or(SolveError::Domain)?;
        dense(self.layout, self.recs, designs, self.weights, theta)
    }

    fn apply(&self, theta: &Vec<f64>, step: &DVector<f64>) -> Vec<f64> {
        theta.iter().zip(step.iter()).map(|(t, d)| t + d).collect()
    }
}

/// The normal equations in the layer's convention (g = Jᵀ·W·(predicted −
/// measured)); singular ones are refused.
fn dense(
    layout: &Layout,
    recs: &[Conditioned],
    designs: &[Design],
    weights: &[f64],
    theta: &[f64],
) -> Result<lsq::Dense, SolveError> {
    let (h, g) = normal(layout, recs, designs, weights, theta);
    if rcond(&h) < 1e-13 {
        return Err(SolveError::Singular);
    }
    Ok(lsq::Dense { h, g: -g })
}

/// The least squares from `theta`: one exact solve of the normal equations
/// when the model is linear in its parameters (its columns, `cached` or
/// computed at `theta`, do not depend on them), the shared
/// Levenberg–Marquardt otherwise.
pub(super) fn solve(
    layout: &Layout,
    recs: &[Conditioned],
    weights: &[f64],
    theta: Vec<f64>,
    linear: bool,
    cached: Option<Vec<Design>>,
) -> Result<Solved, SolveError> {
    let domain = SolveError::Domain;
    let mut current = match cached {
        Some(d) => d,
        None => designs(layout, recs, &theta).ok_or(domain)?,
    };
    if linear {
        repredict(layout, recs, &mut current, &theta);
        let normal = dense(layout, recs, &current, weights, &theta)?;
        let step = lsq::Normal::step(&normal, 0.0);
        let theta: Vec<f64> = theta.iter().zip(step.iter()).map(|(t, d)| t + d).collect();
        repredict(layout, recs, &mut current, &theta);
        return Ok((theta, normal.h, current));
    }
    let mut problem = Driven {
        layout,
        recs,
        weights,
    };
    let n: usize = recs.iter().map(|r| r.used_count()).sum();
    let options = lsq::Options {
        max_iters: MAX_ITERS,
        tolerance: TOLERANCE,
        dof: n.saturating_sub(layout.p).max(1) as f64,
        lambda: 0.0,
        max_rejected: MAX_REJECTED,
        cost_floor: 0.0,
        settled: None,
    };
    let start = (0.5 * cost_of(recs, &current, weights), Some(current));
    let solution = lsq::solve(&mut problem, theta, start, &options)?;
    let designs = solution.eval.ok_or(domain)?;
    let h = match solution.normal {
        Some(normal) => normal.h,
        None => dense(layout, recs, &designs, weights, &solution.x)?.h,
    };
    Ok((solution.x, h, designs))
}

/// Per recording its residuals' RMS and count; the meat; the blocks.
pub(super) type Residuals = (Vec<(f64, usize)>, DMatrix<f64>, usize);

/// Residuals' RMS per recording, and the batch-means meat Σ_b s_b·s_bᵀ
/// over blocks of `block` samples, with the number of blocks.
pub(super) fn residuals_and_meat(
    layout: &Layout,
    recs: &[Conditioned],
    designs: &[Design],
    weights: &[f64],
    block: &[usize],
) -> Residuals {
    let p = layout.p;
    let mut meat = DMatrix::zeros(p, p);
    let mut blocks = 0;
    let mut rms = Vec::new();
    for (((rec, d), &w), &len) in recs.iter().zip(designs).zip(weights).zip(block) {
        let (mut ss, mut n) = (0.0, 0usize);
        let mut score = DVector::zeros(p);
        let mut current = None;
        for i in (0..rec.v.len()).filter(|&i| rec.used[i]) {
            let b = i / len;
            if current != Some(b) {
                if current.is_some() {
                    meat += &score * score.transpose();
                    blocks += 1;
                }
                score.fill(0.0);
                current = Some(b);
            }
            let r = rec.force_slip[i] - d.pred[i];
            ss += r * r;
            n += 1;
            for j in 0..p {
                score[j] += w * d.cols[j][i] * r;
            }
        }
        if current.is_some() {
            meat += &score * score.transpose();
            blocks += 1;
        }
        rms.push(((ss / n.max(1) as f64).sqrt(), n));
    }
    (rms, meat, blocks)
}
