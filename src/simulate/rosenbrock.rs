//! An implicit, error-controlled integrator for stiff systems of a few
//! unknowns: the Rosenbrock method RODAS4 (6 stages, order 4 with an
//! embedded order-3 estimate, L-stable and stiffly accurate; Hairer and
//! Wanner, *Solving Ordinary Differential Equations II*, 2nd ed. 1996,
//! Sec. IV.7, coefficients of their `rodas.f`), with the step-size control
//! of that book (Sec. IV.8). Each step solves six linear systems with one
//! LU factorisation of I/(hγ) − J, with the system's exact Jacobian J.
//!
//! The rate-and-state laws need it: near v → 0 and after holds their
//! state equations are stiff (time scales from Dc/v over many decades), so
//! explicit methods collapse their steps there. The memoryless laws keep
//! the event-driven explicit integrator of [`crate::simulate`].

use nalgebra::{SMatrix, SVector};

/// An autonomous system y' = f(y) of `N` unknowns with its Jacobian.
pub trait Stiff<const N: usize> {
    /// f(y), or `None` where it is not defined.
    fn rhs(&self, y: &SVector<f64, N>) -> Option<SVector<f64, N>>;
    /// ∂f/∂y at y.
    fn jacobian(&self, y: &SVector<f64, N>) -> SMatrix<f64, N, N>;
}

/// Tolerances and limits of [`integrate`].
#[derive(Debug, Clone, Copy)]
pub struct Tolerance {
    /// Relative tolerance of every component.
    pub rtol: f64,
    /// Absolute tolerance per component.
    pub atol: [f64; 8],
    /// Most steps (accepted and rejected) of one call.
    pub max_steps: usize,
}

/// Why [`integrate`] stopped early.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StiffError {
    #[error("the step size fell to {h:.3e} s at t = {t:.6e} s (below round-off of t): the solution is not smooth there")]
    StepTooSmall { t: f64, h: f64 },
    #[error("more than {max_steps} steps before t = {t:.6e} s")]
    TooManySteps { t: f64, max_steps: usize },
    #[error("the equations are not defined at t = {t:.6e} s (a value overflowed or left the law's domain)")]
    Undefined { t: f64 },
}

/// The work an integration took.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Work {
    pub accepted: usize,
    pub rejected: usize,
}

/// What carries over between calls of [`integrate`]: the next step size
/// to try and the work done.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    pub h: f64,
    pub work: Work,
}

// RODAS4 in the form of Hairer and Wanner's code: with G = I/(hγ) − J,
//   G·kᵢ = f(y + Σⱼ aᵢⱼ kⱼ) + Σⱼ cᵢⱼ kⱼ / h,
//   y₁ = y + Σⱼ₌₁⁴ a₆ⱼ kⱼ + k₅ + k₆ (stiffly accurate: the last stage is
// the solution), and the error estimate is k₆.
const GAMMA: f64 = 0.25;
const A: [[f64; 5]; 6] = [
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1.544, 0.0, 0.0, 0.0, 0.0],
    [
        0.946_678_528_081_582_6,
        0.255_701_169_898_328_4,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.314_825_187_068_521,
        2.896_124_015_972_201,
        0.998_641_913_997_781_7,
        0.0,
        0.0,
    ],
    [
        1.221_224_509_226_641,
        6.019_134_481_288_629,
        12.537_083_329_320_87,
        -0.687_886_036_105_895,
        0.0,
    ],
    [
        1.221_224_509_226_641,
        6.019_134_481_288_629,
        12.537_083_329_320_87,
        -0.687_886_036_105_895,
        1.0,
    ],
];
const C: [[f64; 5]; 6] = [
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [-5.6688, 0.0, 0.0, 0.0, 0.0],
    [
        -2.430_093_356_833_875,
        -0.206_359_915_709_191_5,
        0.0,
        0.0,
        0.0,
    ],
    [
        -0.107_352_905_815_137_5,
        -9.594_562_251_023_355,
        -20.470_286_148_096_16,
        0.0,
        0.0,
    ],
    [
        7.496_443_313_967_647,
        -10.246_804_314_643_52,
        -33.999_903_528_199_05,
        11.708_908_932_061_6,
        0.0,
    ],
    [
        8.083_246_795_921_522,
        -7.981_132_988_064_893,
        -31.521_594_328_743_71,
        16.319_305_431_231_36,
        -6.058_818_238_834_054,
    ],
];

/// The LU factorisation with partial pivoting of a small matrix (nalgebra's
/// needs type-level dimensions, not const generics).
struct Lu<const N: usize> {
    lu: SMatrix<f64, N, N>,
    pivot: [usize; N],
}

impl<const N: usize> Lu<N> {
    /// `None` when the matrix is singular (a zero pivot) or not finite.
    fn factor(mut m: SMatrix<f64, N, N>) -> Option<Lu<N>> {
        let mut pivot = [0; N];
        for k in 0..N {
            let p = (k..N).max_by(|&a, &b| m[(a, k)].abs().total_cmp(&m[(b, k)].abs()))?;
            if !(m[(p, k)] != 0.0 && m[(p, k)].is_finite()) {
                return None;
            }
            pivot[k] = p;
            m.swap_rows(k, p);
            for i in k + 1..N {
                let f = m[(i, k)] / m[(k, k)];
                m[(i, k)] = f;
                for j in k + 1..N {
                    m[(i, j)] -= f * m[(k, j)];
                }
            }
        }
        Some(Lu { lu: m, pivot })
    }

    fn solve(&self, mut b: SVector<f64, N>) -> SVector<f64, N> {
        for k in 0..N {
            b.swap_rows(k, self.pivot[k]);
        }
        for i in 0..N {
            for j in 0..i {
                b[i] -= self.lu[(i, j)] * b[j];
            }
        }
        for i in (0..N).rev() {
            for j in i + 1..N {
                b[i] -= self.lu[(i, j)] * b[j];
            }
            b[i] /= self.lu[(i, i)];
        }
        b
    }
}

/// One RODAS4 step of size h from y (with f(y) = `f0`): the new value and
/// the error estimate, or `None` where the equations are not defined.
fn step<const N: usize, S: Stiff<N>>(
    system: &S,
    y: &SVector<f64, N>,
    f0: &SVector<f64, N>,
    jac: &SMatrix<f64, N, N>,
    h: f64,
) -> Option<(SVector<f64, N>, SVector<f64, N>)> {
    let g = SMatrix::<f64, N, N>::identity() / (h * GAMMA) - jac;
    let lu = Lu::factor(g)?;
    let mut k = [SVector::<f64, N>::zeros(); 6];
    for i in 0..6 {
        let mut yi = *y;
        let mut corr = SVector::<f64, N>::zeros();
        for j in 0..i {
            yi += k[j] * A[i][j];
            corr += k[j] * (C[i][j] / h);
        }
        let fi = if i == 0 { *f0 } else { system.rhs(&yi)? };
        k[i] = lu.solve(fi + corr);
    }
    let mut y1 = *y;
    for j in 0..4 {
        y1 += k[j] * A[5][j];
    }
    y1 += k[4] + k[5];
    let finite = y1.iter().all(|v| v.is_finite()) && k[5].iter().all(|v| v.is_finite());
    finite.then_some((y1, k[5]))
}

/// The error norm: RMS of eᵢ/(atolᵢ + rtol·max(|yᵢ|, |y₁ᵢ|)).
fn norm<const N: usize>(
    e: &SVector<f64, N>,
    y: &SVector<f64, N>,
    y1: &SVector<f64, N>,
    tol: &Tolerance,
) -> f64 {
    let mut sum = 0.0;
    for i in 0..N {
        let sc = tol.atol[i] + tol.rtol * y[i].abs().max(y1[i].abs());
        sum += (e[i] / sc).powi(2);
    }
    (sum / N as f64).sqrt()
}

/// Integrates from (t0, y0) and records the solution at each of `times`
/// (increasing, ≥ t0; steps end on them exactly, so no interpolation
/// error is added). `progress.h` is the first step to try; it and the work
/// carry over between calls. Returns y at the last time.
///
/// # Errors
/// [`StiffError`] when the step size collapses, the step budget is spent
/// or the equations leave their domain.
pub fn integrate<const N: usize, S: Stiff<N>>(
    system: &S,
    t0: f64,
    y0: SVector<f64, N>,
    times: &[f64],
    tol: &Tolerance,
    progress: &mut Progress,
    mut record: impl FnMut(usize, f64, &SVector<f64, N>),
) -> Result<SVector<f64, N>, StiffError> {
    let Progress { h, work } = progress;
    let (mut t, mut y) = (t0, y0);
    let mut steps = 0;
    // Whether the last rejection was a step into where f is not defined.
    let mut undefined = false;
    for (index, &target) in times.iter().enumerate() {
        while t < target {
            // A rejected step keeps f(y) and J.
            let f0 = system.rhs(&y).ok_or(StiffError::Undefined { t })?;
            let jac = system.jacobian(&y);
            loop {
                steps += 1;
                if steps > tol.max_steps {
                    return Err(StiffError::TooManySteps {
                        t,
                        max_steps: tol.max_steps,
                    });
                }
                let last = t + *h >= target;
                let hh = if last { target - t } else { *h };
                if hh <= 4.0 * f64::EPSILON * t.abs().max(f64::MIN_POSITIVE) || hh.is_nan() {
                    // The remaining interval is round-off: take it as done.
                    if target - t <= 4.0 * f64::EPSILON * t.abs() {
                        t = target;
                        break;
                    }
                    return Err(if undefined {
                        StiffError::Undefined { t }
                    } else {
                        StiffError::StepTooSmall { t, h: hh }
                    });
                }
                let Some((y1, e)) = step(system, &y, &f0, &jac, hh) else {
                    work.rejected += 1;
                    undefined = true;
                    *h = 0.25 * hh;
                    continue;
                };
                undefined = false;
                let err = norm(&e, &y, &y1, tol);
                // Hairer and Wanner's controller: order 4 estimate of order 3.
                let fac = (0.9 * err.max(1e-10).powf(-0.25)).clamp(0.2, 6.0);
                if err <= 1.0 {
                    work.accepted += 1;
                    t = if last { target } else { t + hh };
                    y = y1;
                    // A shortened last step does not set the next size.
                    if !last || hh >= *h {
                        *h = hh * fac;
                    }
                    break;
                }
                work.rejected += 1;
                *h = hh * fac.min(1.0);
            }
        }
        record(index, t, &y);
    }
    Ok(y)
}

#[cfg(test)]
mod tests;
