//! The DOP853 embedded Runge–Kutta pair (Dormand & Prince; Hairer, Nørsett &
//! Wanner, *Solving Ordinary Differential Equations I*, 2nd ed., Sec. II.10)
//! with its 7th-order dense output, for autonomous systems `y' = f(y)` on
//! fixed-size states `[f64; N]`.
//!
//! Hénon's change of independent variable is just another right-hand side
//! on the state with time appended, `d(y, t)/dg = (f(y), 1)/ġ`; the error
//! norm covers the first `norm_len` components, so it can leave time out.

use super::dop853_tableau as tab;

/// Relative and absolute tolerances of the local error test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    pub rtol: f64,
    pub atol: f64,
}

/// One attempted step: the new state and the scaled error norm (accept when ≤ 1).
#[derive(Debug, Clone, Copy)]
pub struct Attempt<const N: usize> {
    pub y_new: [f64; N],
    pub error: f64,
}

/// The stepper: owns its stage buffer so a tight loop never allocates.
#[derive(Debug, Clone)]
pub struct Dop853<const N: usize> {
    k: [[f64; N]; tab::STAGES_EXTENDED],
    /// Number of right-hand-side evaluations so far.
    pub evaluations: u64,
    /// Components that enter the error norm (the first `norm_len`).
    norm_len: usize,
}

impl<const N: usize> Dop853<N> {
    /// A stepper whose error norm covers the first `norm_len` components.
    pub fn new(norm_len: usize) -> Self {
        Dop853 {
            k: [[0.0; N]; tab::STAGES_EXTENDED],
            evaluations: 0,
            norm_len: norm_len.clamp(1, N),
        }
    }

    /// Attempts one step of size `h` from `y`, whose derivative `f0 = f(y)` the
    /// caller supplies (first-same-as-last). After an accepted attempt,
    /// [`Dop853::last_derivative`] returns `f(y_new)`.
    pub fn attempt(
        &mut self,
        f: &mut impl FnMut(&[f64; N]) -> [f64; N],
        y: &[f64; N],
        f0: &[f64; N],
        h: f64,
        tol: Tolerances,
    ) -> Attempt<N> {
        self.k[0] = *f0;
        // Unrolled so that every stage's coefficients are literals.
        macro_rules! stages {
            ($($s:literal)+) => { $( let ys = tab::stage_input($s, y, h, &self.k); self.k[$s] = f(&ys); )+ };
        }
        stages!(1 2 3 4 5 6 7 8 9 10 11);
        // Row 12 of the stage matrix is the 8th-order solution (FSAL).
        let y_new = tab::stage_input(12, y, h, &self.k);
        self.k[tab::STAGES] = f(&y_new);
        self.evaluations += tab::STAGES as u64;

        // Hairer's error estimate: the 5th-order estimate damped by the
        // 3rd-order one, err = |h|·e5² / sqrt((e5² + 0.01·e3²)·n).
        // Stage-major sums, so that the components are summed side by side.
        let mut d5 = [0.0; N];
        for &(j, c) in tab::E5 {
            for (d, k) in d5.iter_mut().zip(&self.k[j]) {
                *d += c * k;
            }
        }
        let mut d3 = [0.0; N];
        for &(j, c) in tab::E3 {
            for (d, k) in d3.iter_mut().zip(&self.k[j]) {
                *d += c * k;
            }
        }
        let mut e5 = 0.0;
        let mut e3 = 0.0;
        for i in 0..self.norm_len {
            let scale = tol.atol + tol.rtol * y[i].abs().max(y_new[i].abs());
            e5 += (d5[i] / scale).powi(2);
            e3 += (d3[i] / scale).powi(2);
        }
        let error = if e5 == 0.0 && e3 == 0.0 {
            0.0
        } else {
            h.abs() * e5 / ((e5 + 0.01 * e3) * self.norm_len as f64).sqrt()
        };
        Attempt { y_new, error }
    }

    /// `f(y_new)` of the last attempt.
    pub fn last_derivative(&self) -> [f64; N] {
        self.k[tab::STAGES]
    }

    /// The dense output of the last attempted step from `y` to `y_new` of size
    /// `h` (three more evaluations of `f`).
    pub fn dense(
        &mut self,
        f: &mut impl FnMut(&[f64; N]) -> [f64; N],
        y: &[f64; N],
        y_new: &[f64; N],
        h: f64,
    ) -> DenseStep<N> {
        for s in [13, 14, 15] {
            let ys = tab::stage_input(s, y, h, &self.k);
            self.k[s] = f(&ys);
        }
        self.evaluations += 3;
        let mut coef = [[0.0; N]; 7];
        for i in 0..N {
            let dy = y_new[i] - y[i];
            let bspl = h * self.k[0][i] - dy;
            coef[0][i] = dy;
            coef[1][i] = bspl;
            coef[2][i] = dy - h * self.k[tab::STAGES][i] - bspl;
            for (r, row) in tab::D.iter().enumerate() {
                let mut d = 0.0;
                for &(j, c) in *row {
                    d += c * self.k[j][i];
                }
                coef[3 + r][i] = h * d;
            }
        }
        DenseStep { y0: *y, coef }
    }
}

/// Dense output over one step, evaluated at the fraction `theta ∈ [0, 1]`.
#[derive(Debug, Clone, Copy)]
pub struct DenseStep<const N: usize> {
    y0: [f64; N],
    coef: [[f64; N]; 7],
}

impl<const N: usize> DenseStep<N> {
    /// The state at fraction `theta` of the step (7th order in the step size).
    pub fn at(&self, theta: f64) -> [f64; N] {
        let u = 1.0 - theta;
        let mut out = self.y0;
        for (i, o) in out.iter_mut().enumerate() {
            let c = |r: usize| self.coef[r][i];
            let p = c(3) + theta * (c(4) + u * (c(5) + theta * c(6)));
            *o += theta * (c(0) + u * (c(1) + theta * (c(2) + u * p)));
        }
        out
    }
}

/// Hairer's starting step: a small explicit Euler probe of the local scale.
pub fn initial_step<const N: usize>(
    f: &mut impl FnMut(&[f64; N]) -> [f64; N],
    y: &[f64; N],
    f0: &[f64; N],
    norm_len: usize,
    tol: Tolerances,
    h_max: f64,
) -> f64 {
    let norm = |v: &[f64; N], y: &[f64; N]| {
        let mut s = 0.0;
        for i in 0..norm_len {
            let sc = tol.atol + tol.rtol * y[i].abs();
            s += (v[i] / sc).powi(2);
        }
        (s / norm_len as f64).sqrt()
    };
    let d0 = norm(y, y);
    let d1 = norm(f0, y);
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    let mut y1 = *y;
    for i in 0..N {
        y1[i] += h0 * f0[i];
    }
    let f1 = f(&y1);
    let mut diff = [0.0; N];
    for i in 0..N {
        diff[i] = f1[i] - f0[i];
    }
    let d2 = norm(&diff, y) / h0;
    let h1 = if d1 <= 1e-15 && d2 <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(1.0 / 8.0)
    };
    (100.0 * h0).min(h1).min(h_max)
}

/// Hairer's safety factor and bounds of the step-size factor.
const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 6.0;

/// `x^(1/8)` by three square roots: much cheaper than `powf`.
fn eighth_root(x: f64) -> f64 {
    x.sqrt().sqrt().sqrt()
}

/// Step-size factor from the error norm of an attempt (order 8 → exponent
/// 1/8), with Hairer's safety factor and bounds. (A PI controller was tried
/// on the Fig. 9 case: it trades rejected steps for more accepted ones and
/// never lowered the number of evaluations.)
pub fn step_factor(error: f64) -> f64 {
    if error == 0.0 {
        FAC_MAX
    } else {
        (SAFETY / eighth_root(error)).clamp(FAC_MIN, FAC_MAX)
    }
}

/// The factor after an accepted step of size `h` with error norm `error`:
/// the smaller of [`step_factor`] and Gustafsson's predictive factor, as in
/// Hairer's RADAU5. `previous` is the size and error (at least 0.01) of the
/// accepted step before. When the error grows from step to step faster than
/// the step sizes explain (the error constant rises, as when a slip phase
/// nears its end), the prediction cuts the next step before it fails;
/// otherwise the standard factor stands.
pub fn predictive_factor(error: f64, h: f64, previous: Option<(f64, f64)>) -> f64 {
    let standard = step_factor(error);
    let Some((h_prev, error_prev)) = previous else {
        return standard;
    };
    let predicted = SAFETY * (h / h_prev) * eighth_root(error_prev / (error * error));
    if predicted.is_nan() {
        return standard;
    }
    standard.min(predicted.clamp(FAC_MIN, FAC_MAX))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Harmonic oscillator y'' = −y with time as the last component:
    /// exact solution (cos t, −sin t).
    fn osc(y: &[f64; 3]) -> [f64; 3] {
        [y[1], -y[0], 1.0]
    }

    fn run_fixed(h: f64, t_end: f64) -> [f64; 3] {
        let tol = Tolerances {
            rtol: 1.0,
            atol: 1.0,
        };
        let mut rk = Dop853::<3>::new(2);
        let mut y = [1.0, 0.0, 0.0];
        let n = (t_end / h).round() as usize;
        let mut f = osc;
        for _ in 0..n {
            let f0 = osc(&y);
            y = rk.attempt(&mut f, &y, &f0, h, tol).y_new;
        }
        y
    }

    #[test]
    fn fixed_step_error_falls_at_eighth_order() {
        // Global error of an order-8 method scales as h^8: halving h divides
        // it by 256. Step sizes are chosen so the errors (≈1e-7 … 1e-10) sit
        // far above round-off; the ratio must lie within [2^7.5, 2^8.5].
        let t_end = 20.0;
        let err = |h: f64| {
            let y = run_fixed(h, t_end);
            ((y[0] - t_end.cos()).powi(2) + (y[1] + t_end.sin()).powi(2)).sqrt()
        };
        let e1 = err(0.8);
        let e2 = err(0.4);
        let ratio = e1 / e2;
        assert!(e2 > 1e-13, "errors must be above round-off: {e2}");
        assert!(
            ratio > 2f64.powf(7.5) && ratio < 2f64.powf(8.5),
            "ratio {ratio}, e1 {e1}, e2 {e2}"
        );
    }

    #[test]
    fn dense_output_is_seventh_order_inside_a_step() {
        // At the midpoint of a step of size h the dense error must scale as
        // h^8 (local error of a 7th-order interpolant); compare h and h/2.
        let tol = Tolerances {
            rtol: 1.0,
            atol: 1.0,
        };
        let mid_err = |h: f64| {
            let mut rk = Dop853::<3>::new(2);
            let y = [1.0, 0.0, 0.0];
            let f0 = osc(&y);
            let mut f = osc;
            let a = rk.attempt(&mut f, &y, &f0, h, tol);
            let d = rk.dense(&mut f, &y, &a.y_new, h);
            let ym = d.at(0.37);
            let t = 0.37 * h;
            ((ym[0] - t.cos()).powi(2) + (ym[1] + t.sin()).powi(2)).sqrt()
        };
        let (e1, e2) = (mid_err(1.0), mid_err(0.5));
        let ratio = e1 / e2;
        assert!(ratio > 2f64.powf(7.0) && ratio < 2f64.powf(9.0), "{ratio}");
        // And the ends reproduce the step exactly.
        let mut rk = Dop853::<3>::new(2);
        let y = [1.0, 0.0, 0.0];
        let f0 = osc(&y);
        let mut f = osc;
        let a = rk.attempt(&mut f, &y, &f0, 0.3, tol);
        let d = rk.dense(&mut f, &y, &a.y_new, 0.3);
        assert_eq!(d.at(0.0), y);
        for i in 0..3 {
            assert!((d.at(1.0)[i] - a.y_new[i]).abs() < 1e-15);
        }
    }

    #[test]
    fn predictive_factor_cuts_only_a_growing_error_constant() {
        // err = C·h^8. With C constant the prediction equals the standard
        // factor; when C doubles from one step to the next, the prediction
        // expects it to double again and cuts the step by a further 2^(1/8).
        let err = |c: f64, h: f64| c * h.powi(8);
        let (h1, h2) = (0.3, 0.25);
        let steady = predictive_factor(err(1e4, h2), h2, Some((h1, err(1e4, h1))));
        assert!((steady - step_factor(err(1e4, h2))).abs() < 1e-12);
        let growing = predictive_factor(err(2e4, h2), h2, Some((h1, err(1e4, h1))));
        let expected = step_factor(err(2e4, h2)) / 2f64.powf(0.125);
        assert!(
            (growing - expected).abs() < 1e-12,
            "{growing} vs {expected}"
        );
        // A shrinking constant keeps the standard factor, as does a first step.
        let shrinking = predictive_factor(err(1e4, h2), h2, Some((h1, err(2e4, h1))));
        assert_eq!(shrinking, step_factor(err(1e4, h2)));
        assert_eq!(predictive_factor(0.5, h2, None), step_factor(0.5));
    }

    #[test]
    fn linear_invariants_are_preserved_to_round_off() {
        // Any Runge–Kutta method preserves linear invariants; Hénon's landing
        // relies on it. Here y0 + t is constant for y0' = −1.
        let tol = Tolerances {
            rtol: 1.0,
            atol: 1.0,
        };
        let mut rk = Dop853::<2>::new(1);
        let mut f = |y: &[f64; 2]| [-1.0 - 0.0 * y[0], 1.0];
        let y = [3.0, 0.0];
        let f0 = f(&y);
        let a = rk.attempt(&mut f, &y, &f0, 0.7, tol);
        assert!((a.y_new[0] + a.y_new[1] - 3.0).abs() < 1e-15);
    }
}
