//! The driven fit's least squares: the normal equations (with the
//! errors-in-variables correction of the mass), Levenberg–Marquardt steps,
//! and the residuals' batch-means meat for the standard errors.

use super::*;

/// The normal equations at `theta`: JᵀWJ, JᵀW·r and Σw·r².
pub(super) fn normal(
    layout: &Layout,
    recs: &[Conditioned],
    designs: &[Design],
    weights: &[f64],
    theta: &[f64],
) -> (DMatrix<f64>, DVector<f64>, f64) {
    let p = layout.p;
    let mut h = vec![0.0; p * p];
    let mut g = vec![0.0; p];
    let mut cost = 0.0;
    let mut jac = [0.0; MAX_P];
    for ((rec, d), &w) in recs.iter().zip(designs).zip(weights) {
        for i in (0..rec.v.len()).filter(|&i| rec.used[i]) {
            let r = rec.force_slip[i] - d.pred[i];
            cost += w * r * r;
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
    (
        DMatrix::from_row_slice(p, p, &h),
        DVector::from_vec(g),
        cost,
    )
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

pub(super) fn cost_at(
    layout: &Layout,
    recs: &[Conditioned],
    weights: &[f64],
    theta: &[f64],
) -> f64 {
    // Nonlinear models only: the design filtered again at θ.
    let mut cost = 0.0;
    for (rec, &w) in recs.iter().zip(weights) {
        let Some(d) = layout.design(rec, theta) else {
            return f64::INFINITY;
        };
        for i in (0..rec.v.len()).filter(|&i| rec.used[i]) {
            cost += w * (rec.force_slip[i] - d.pred[i]).powi(2);
        }
    }
    cost
}

/// The step (H + λ·diag H)⁻¹·g, with H equilibrated so that the solve sees
/// a matrix of unit diagonal.
pub(super) fn step(h: &DMatrix<f64>, g: &DVector<f64>, lambda: f64) -> Option<DVector<f64>> {
    let p = h.nrows();
    let d: Vec<f64> = (0..p)
        .map(|j| {
            let v = h[(j, j)];
            if v > 0.0 {
                1.0 / v.sqrt()
            } else {
                1.0
            }
        })
        .collect();
    let mut a = DMatrix::zeros(p, p);
    for j in 0..p {
        for k in 0..p {
            a[(j, k)] = h[(j, k)] * d[j] * d[k];
        }
        a[(j, j)] += lambda;
    }
    let b = DVector::from_iterator(p, (0..p).map(|j| g[j] * d[j]));
    let y = a.cholesky()?.solve(&b);
    Some(DVector::from_iterator(p, (0..p).map(|j| y[j] * d[j])))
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

/// Gauss–Newton with Levenberg–Marquardt damping from `theta`; one exact
/// solve when the model is linear in its parameters.
pub(super) fn solve(
    layout: &Layout,
    recs: &[Conditioned],
    weights: &[f64],
    mut theta: Vec<f64>,
    linear: bool,
    cached: Option<Vec<Design>>,
) -> Result<Solved, SolveError> {
    let domain = SolveError::Domain;
    let mut lambda = 0.0;
    let mut iterations = 0;
    let mut current = match cached {
        Some(d) => d,
        None => designs(layout, recs, &theta).ok_or(domain)?,
    };
    loop {
        if linear {
            repredict(layout, recs, &mut current, &theta);
        }
        let (h, g, cost) = normal(layout, recs, &current, weights, &theta);
        if rcond(&h) < 1e-13 {
            return Err(SolveError::Singular);
        }
        iterations += 1;
        let mut accepted = None;
        while lambda < 1e12 {
            let Some(delta) = step(&h, &g, lambda) else {
                lambda = if lambda == 0.0 { 1e-4 } else { lambda * 10.0 };
                continue;
            };
            let cand: Vec<f64> = theta.iter().zip(delta.iter()).map(|(t, d)| t + d).collect();
            let c = if linear {
                0.0
            } else {
                cost_at(layout, recs, weights, &cand)
            };
            if linear || c <= cost {
                accepted = Some((cand, c));
                lambda *= 0.1;
                if lambda < 1e-10 {
                    lambda = 0.0;
                }
                break;
            }
            lambda = if lambda == 0.0 { 1e-4 } else { lambda * 10.0 };
        }
        let Some((cand, c)) = accepted else {
            return Ok((theta, h, current));
        };
        theta = cand;
        if linear {
            // One exact step; the normal matrix does not depend on θ.
            repredict(layout, recs, &mut current, &theta);
            return Ok((theta, h, current));
        }
        current = designs(layout, recs, &theta).ok_or(domain)?;
        if cost - c <= 1e-12 * cost.max(f64::MIN_POSITIVE) || iterations >= 100 {
            let (h, _, _) = normal(layout, recs, &current, weights, &theta);
            return Ok((theta, h, current));
        }
    }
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
