//! Nonlinear (total-variation) denoising of a signal into straight pieces:
//!
//! ```text
//! x = argmin ½‖x − d‖² + λ‖L·x‖₁,   (L·x)ᵢ = xᵢ/4 − xᵢ₊₁/2 + xᵢ₊₂/4,  i = 0 … n−3
//! ```
//!
//! the second-order total variation of Colas et al., "Nonlinear denoising
//! for solid friction dynamics characterization", Phys. Rev. E 2019 (and
//! ℓ1 trend filtering, Kim, Koh, Boyd & Gorinevsky, SIAM Review 2009). L
//! has no boundary rows, so straight lines are its null space and cost
//! nothing: the solution is piecewise linear, with kinks where the data
//! bend more than the noise explains.
//!
//! # Method
//!
//! The dual problem is a box-constrained quadratic,
//!
//! ```text
//! z* = argmin ½ zᵀQz − zᵀL·d  subject to |zᵢ| ≤ λ,   Q = L·Lᵀ,   x = d − Lᵀz*
//! ```
//!
//! with Q the Toeplitz pentadiagonal (1, −4, 6, −4, 1)/16. It is solved by
//! a primal–dual interior point with Mehrotra's predictor–corrector: each
//! iteration factors Q + diag(u₁/s₁ + u₂/s₂) (LDLᵀ with two sub-diagonals,
//! [`banded`]) and solves it twice, O(n) in time and memory. Once the
//! interior point's gap is small its active set is final or nearly so,
//! and a *polish* step solves for the dual exactly on it: the free dual
//! variables satisfy Q_FF·z_F = (L·d)_F − Q_FA·z_A, another pentadiagonal
//! system; the result, clamped to the box, is kept when its certificate is
//! the better one.
//!
//! # Convergence test
//!
//! Every dual point z with |zᵢ| ≤ λ certifies its x = d − Lᵀz: the primal
//! objective P(x) minus the dual objective D(z) = ½‖d‖² − ½‖d − Lᵀz‖² is
//!
//! ```text
//! gap = P(x) − D(z) = Σᵢ (λ·|(L·x)ᵢ| − zᵢ·(L·x)ᵢ) ≥ 0,
//! ```
//!
//! (the identity follows from x − d = −Lᵀz), a bound on how far P(x) is
//! above the optimum. The sum of non-negative terms is computed rather
//! than the difference of two objectives, which would lose the gap to
//! cancellation. The run stops when gap ≤ `gap_tolerance`·P(x), or when the
//! gap is below the rounding of evaluating L·x at all (4·m·ε·λ·‖d‖∞, a
//! bound only a signal that is already straight, P ≈ 0, comes near).
//! The data's least-squares straight line is taken out before solving and
//! put back after (the problem is unchanged by adding a line to d), so
//! that the rounding is that of the signal's variations, not its offset.

mod banded;

use banded::{apply_l, apply_lt, apply_q, q_entry, Ldlt, Q_BAND};

/// Why a signal could not be denoised.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TvError {
    /// A setting is out of range.
    #[error("total variation `{field}`: expected {expected}, got {got}")]
    InvalidSetting {
        /// `lambda`, `gap_tolerance` or `max_iters`.
        field: &'static str,
        /// What the setting must be.
        expected: &'static str,
        /// The value given.
        got: String,
    },
    /// Fewer than the three samples of one second difference.
    #[error("total variation needs at least 3 samples, got {samples}")]
    TooShort { samples: usize },
    /// A sample is NaN or infinite.
    #[error("sample {index} is {value}; expected a finite number")]
    NonFiniteSample { index: usize, value: f64 },
    /// The relative duality gap was still above the tolerance after
    /// `max_iters` iterations.
    #[error(
        "total variation did not converge in {iterations} iterations: relative duality gap \
         {relative_gap:e}, tolerance {tolerance:e} (raise max_iters or the tolerance)"
    )]
    NotConverged {
        iterations: usize,
        relative_gap: f64,
        tolerance: f64,
    },
    /// A Newton system lost positive definiteness (rounding at extreme
    /// scales of the data or λ).
    #[error(
        "total variation: the Newton system of iteration {iteration} is not numerically positive \
         definite (row {row}); rescale the data or λ"
    )]
    Singular { iteration: usize, row: usize },
}

/// The problem's weight and the solver's stopping rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TvSettings {
    /// λ ≥ 0, in the units of the signal (λ‖L·x‖₁ is a squared signal).
    pub lambda: f64,
    /// Stop when the duality gap is at most this fraction of the
    /// objective; finite, in (0, 1).
    pub gap_tolerance: f64,
    /// Interior-point iterations allowed (≥ 1).
    pub max_iters: usize,
}

impl TvSettings {
    /// λ with the default tolerance (1e-9) and iteration limit (100).
    pub fn new(lambda: f64) -> TvSettings {
        TvSettings {
            lambda,
            gap_tolerance: 1e-9,
            max_iters: 100,
        }
    }

    fn check(&self) -> Result<(), TvError> {
        let bad = |field, expected, got: String| {
            Err(TvError::InvalidSetting {
                field,
                expected,
                got,
            })
        };
        if !(self.lambda >= 0.0 && self.lambda.is_finite()) {
            return bad("lambda", "a finite number ≥ 0", self.lambda.to_string());
        }
        if !(self.gap_tolerance > 0.0 && self.gap_tolerance < 1.0) {
            let got = self.gap_tolerance.to_string();
            return bad("gap_tolerance", "a number in (0, 1)", got);
        }
        if self.max_iters == 0 {
            return bad("max_iters", "at least 1", "0".into());
        }
        Ok(())
    }
}

/// The denoised signal and its certificate.
#[derive(Debug, Clone, PartialEq)]
pub struct TvDenoised {
    /// The solution x = d − Lᵀz, piecewise linear.
    pub x: Vec<f64>,
    /// The dual point z (n − 2 values, |zᵢ| ≤ λ) that certifies x.
    pub dual: Vec<f64>,
    /// P(x) − D(z) ≥ 0: how far the objective can be above its minimum.
    pub duality_gap: f64,
    /// `duality_gap` / `objective` (0 when both are 0).
    pub relative_gap: f64,
    /// Interior-point iterations run.
    pub iterations: usize,
    /// P(x) = ½‖x − d‖² + λ‖L·x‖₁.
    pub objective: f64,
    /// Whether the certificate came from the exact solve on the active set.
    pub polished: bool,
}

/// A robust estimate of the standard deviation of white noise on `d`: the
/// median absolute deviation of the second differences, 1.4826·MAD/√6
/// (a second difference of white noise has variance 6σ², and straight
/// pieces add nothing to it). `None` for fewer than 3 samples.
pub fn noise_level(d: &[f64]) -> Option<f64> {
    let mut d2: Vec<f64> = d.windows(3).map(|w| w[0] - 2.0 * w[1] + w[2]).collect();
    let median = |v: &mut Vec<f64>| {
        let k = v.len() / 2;
        v.select_nth_unstable_by(k, f64::total_cmp);
        v[k]
    };
    if d2.is_empty() {
        return None;
    }
    let m = median(&mut d2);
    let mut dev: Vec<f64> = d2.iter().map(|v| (v - m).abs()).collect();
    Some(super::hampel::MAD_TO_SIGMA * median(&mut dev) / 6f64.sqrt())
}

/// λ for which white noise of standard deviation `sigma` over `samples`
/// samples is typically fitted by one straight line: the median of
/// λ_max = ‖Q⁻¹L·e‖∞ over noise e is 0.27·σ·ℓ^{3/2} (Monte Carlo, 200
/// draws each at ℓ = 10 … 1000: 0.25 to 0.28). Noise alone then breaks
/// the signal into pieces of about `samples` samples or more; a real kink
/// shorter than that shows when its bend stands out of the noise.
pub fn lambda_for_noise(sigma: f64, samples: f64) -> f64 {
    0.27 * sigma * samples.powf(1.5)
}

/// Denoises `d` (see the module documentation).
///
/// # Errors
/// - [`TvError::InvalidSetting`] naming `lambda`, `gap_tolerance` or
///   `max_iters`;
/// - [`TvError::TooShort`] below 3 samples, [`TvError::NonFiniteSample`]
///   naming the first NaN or infinite sample;
/// - [`TvError::NotConverged`] if the relative gap is still above the
///   tolerance after `max_iters` iterations (never an unconverged result).
pub fn denoise(d: &[f64], settings: &TvSettings) -> Result<TvDenoised, TvError> {
    settings.check()?;
    if d.len() < 3 {
        return Err(TvError::TooShort { samples: d.len() });
    }
    if let Some((index, &value)) = d.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(TvError::NonFiniteSample { index, value });
    }
    let line = Line::fit(d);
    let centred: Vec<f64> = d.iter().enumerate().map(|(i, v)| v - line.at(i)).collect();
    let mut solver = Solver::new(&centred, settings.lambda);
    let outcome = solver.run(settings)?;
    let Certificate {
        gap,
        objective,
        x: mut xc,
        ..
    } = outcome.certificate;
    for (i, v) in xc.iter_mut().enumerate() {
        *v += line.at(i);
    }
    Ok(TvDenoised {
        x: xc,
        dual: outcome.z,
        duality_gap: gap,
        relative_gap: relative(gap, objective),
        iterations: outcome.iterations,
        objective,
        polished: outcome.polished,
    })
}

fn relative(gap: f64, objective: f64) -> f64 {
    if gap == 0.0 {
        0.0
    } else {
        gap / objective
    }
}

/// The least-squares line through (i, dᵢ), about the middle index.
#[derive(Debug, Clone, Copy)]
struct Line {
    mid: f64,
    mean: f64,
    slope: f64,
}

impl Line {
    fn fit(d: &[f64]) -> Line {
        let n = d.len() as f64;
        let mid = (n - 1.0) / 2.0;
        let mean = d.iter().sum::<f64>() / n;
        let (mut num, mut den) = (0.0, 0.0);
        for (i, v) in d.iter().enumerate() {
            let t = i as f64 - mid;
            num += t * (v - mean);
            den += t * t;
        }
        Line {
            mid,
            mean,
            slope: num / den,
        }
    }

    fn at(&self, i: usize) -> f64 {
        self.mean + self.slope * (i as f64 - self.mid)
    }
}

/// A dual point's primal x = d − Lᵀz, objective and gap.
#[derive(Debug, Clone)]
struct Certificate {
    x: Vec<f64>,
    gap: f64,
    objective: f64,
}

/// The gap and objective of the (feasible) dual point `z`, with `x` and
/// `lx` as work space (lengths n and m).
fn certify(d: &[f64], z: &[f64], lambda: f64, x: &mut [f64], lx: &mut [f64]) -> (f64, f64) {
    apply_lt(z, x);
    let mut fit = 0.0;
    for (xi, di) in x.iter_mut().zip(d) {
        fit += *xi * *xi;
        *xi = di - *xi;
    }
    apply_l(x, lx);
    let (mut gap, mut tv) = (0.0, 0.0);
    for (l, zi) in lx.iter().zip(z) {
        let a = l.abs();
        tv += a;
        gap += (lambda * a - zi * l).max(0.0);
    }
    (gap, 0.5 * fit + lambda * tv)
}

/// What the solver returns: the best certificate and its dual point.
struct Outcome {
    certificate: Certificate,
    z: Vec<f64>,
    iterations: usize,
    polished: bool,
}

/// The interior point's state: z strictly inside the box, the multipliers
/// u₁ (of z ≤ λ) and u₂ (of −z ≤ λ), and work space.
struct Solver<'a> {
    d: &'a [f64],
    lambda: f64,
    /// L·d.
    b: Vec<f64>,
    z: Vec<f64>,
    u1: Vec<f64>,
    u2: Vec<f64>,
    /// Dual residual Q·z − b + u₁ − u₂, then work space.
    rd: Vec<f64>,
    dz_aff: Vec<f64>,
    dz: Vec<f64>,
    du1: Vec<f64>,
    du2: Vec<f64>,
    x: Vec<f64>,
    lx: Vec<f64>,
    ldlt: Ldlt,
    polish_ldlt: Ldlt,
    /// max |dᵢ|.
    scale: f64,
    /// The rounding floor of the gap (module documentation).
    floor: f64,
}

/// Attempt the polish once the interior point's relative gap is below
/// this: earlier its active set is too rough for the exact solve to land
/// near the optimum (on 2·10⁵ samples of a stick–slip force the polish
/// first succeeds at a gap of 5e-9, and fails at every gap above 4e-8).
const POLISH_BELOW: f64 = 1e-6;
/// The fraction of the way to the boundary a step may go.
const STEP_FRACTION: f64 = 0.995;
/// Active-set rounds of one polish (more rarely help: from a rough active
/// set the rounds wander rather than converge).
const POLISH_ROUNDS: usize = 3;

impl<'a> Solver<'a> {
    fn new(d: &'a [f64], lambda: f64) -> Solver<'a> {
        let n = d.len();
        let m = n - 2;
        let mut b = vec![0.0; m];
        apply_l(d, &mut b);
        let scale = d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        // Start at z = 0 with multipliers that zero the dual residual,
        // u₁ − u₂ = b, both at least the data's scale of L·d.
        let delta = b
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()))
            .max(f64::MIN_POSITIVE);
        let u1 = b.iter().map(|v| v.max(0.0) + delta).collect();
        let u2 = b.iter().map(|v| (-v).max(0.0) + delta).collect();
        Solver {
            d,
            lambda,
            b,
            z: vec![0.0; m],
            u1,
            u2,
            rd: vec![0.0; m],
            dz_aff: vec![0.0; m],
            dz: vec![0.0; m],
            du1: vec![0.0; m],
            du2: vec![0.0; m],
            x: vec![0.0; n],
            lx: vec![0.0; m],
            ldlt: Ldlt::default(),
            polish_ldlt: Ldlt::default(),
            scale,
            floor: 4.0 * m as f64 * f64::EPSILON * lambda * scale,
        }
    }

    fn converged(&self, gap: f64, objective: f64, tolerance: f64) -> bool {
        gap <= (tolerance * objective).max(self.floor)
    }

    fn run(&mut self, settings: &TvSettings) -> Result<Outcome, TvError> {
        let m = self.z.len();
        if self.lambda == 0.0 {
            // The box is a point: z = 0, x = d.
            let (gap, objective) = certify(self.d, &self.z, 0.0, &mut self.x, &mut self.lx);
            return Ok(self.outcome(gap, objective, 0, false));
        }
        let mut best = (f64::INFINITY, f64::INFINITY);
        let mut best_z = vec![0.0; m];
        let mut polished = false;
        for iteration in 1..=settings.max_iters {
            self.step()
                .map_err(|row| TvError::Singular { iteration, row })?;
            let (gap, objective) = certify(self.d, &self.z, self.lambda, &mut self.x, &mut self.lx);
            if gap < best.0 {
                best = (gap, objective);
                best_z.copy_from_slice(&self.z);
                polished = false;
            }
            if relative(gap, objective) < POLISH_BELOW
                && !self.converged(best.0, best.1, settings.gap_tolerance)
            {
                if let Some((pgap, pobj, pz)) = self.polish() {
                    if pgap < best.0 {
                        best = (pgap, pobj);
                        best_z = pz;
                        polished = true;
                    }
                }
            }
            if self.converged(best.0, best.1, settings.gap_tolerance) {
                self.z = best_z;
                let (gap, objective) =
                    certify(self.d, &self.z, self.lambda, &mut self.x, &mut self.lx);
                return Ok(self.outcome(gap, objective, iteration, polished));
            }
        }
        Err(TvError::NotConverged {
            iterations: settings.max_iters,
            relative_gap: relative(best.0, best.1),
            tolerance: settings.gap_tolerance,
        })
    }

    fn outcome(&mut self, gap: f64, objective: f64, iterations: usize, polished: bool) -> Outcome {
        Outcome {
            certificate: Certificate {
                x: std::mem::take(&mut self.x),
                gap,
                objective,
            },
            z: std::mem::take(&mut self.z),
            iterations,
            polished,
        }
    }

    /// One predictor–corrector step. `Err(row)` if the Newton matrix is
    /// not numerically positive definite.
    fn step(&mut self) -> Result<(), usize> {
        let lambda = self.lambda;
        let m = self.z.len();
        apply_q(&self.z, &mut self.rd);
        let mut mu = 0.0;
        for i in 0..m {
            self.rd[i] += self.u1[i] - self.u2[i] - self.b[i];
            mu += self.u1[i] * (lambda - self.z[i]) + self.u2[i] * (lambda + self.z[i]);
        }
        mu /= 2.0 * m as f64;
        {
            let (z, u1, u2) = (&self.z, &self.u1, &self.u2);
            let [q0, q1, q2] = Q_BAND;
            self.ldlt.factor(m, |i| {
                (
                    q0 + u1[i] / (lambda - z[i]) + u2[i] / (lambda + z[i]),
                    q1,
                    q2,
                )
            })?;
        }
        // Predictor (affine scaling): complementarity targets −u·s, so the
        // right-hand side −r_d − c₁/s₁ + c₂/s₂ is −r_d + u₁ − u₂.
        for i in 0..m {
            self.dz_aff[i] = -self.rd[i] + self.u1[i] - self.u2[i];
        }
        self.ldlt.solve(&mut self.dz_aff);
        for i in 0..m {
            let (s1, s2, dz) = (lambda - self.z[i], lambda + self.z[i], self.dz_aff[i]);
            self.du1[i] = -self.u1[i] + self.u1[i] * dz / s1;
            self.du2[i] = -self.u2[i] - self.u2[i] * dz / s2;
        }
        let alpha = self.max_step(&self.dz_aff, 1.0);
        let mut mu_aff = 0.0;
        for i in 0..m {
            let dz = alpha * self.dz_aff[i];
            mu_aff += (self.u1[i] + alpha * self.du1[i]) * (lambda - self.z[i] - dz)
                + (self.u2[i] + alpha * self.du2[i]) * (lambda + self.z[i] + dz);
        }
        mu_aff /= 2.0 * m as f64;
        let target = (mu_aff / mu).powi(3) * mu;
        self.corrector(target);
        let alpha = self.max_step(&self.dz, STEP_FRACTION);
        for i in 0..m {
            self.z[i] += alpha * self.dz[i];
            self.u1[i] += alpha * self.du1[i];
            self.u2[i] += alpha * self.du2[i];
        }
        Ok(())
    }

    /// Mehrotra's corrector: complementarity targets σμ minus the
    /// predictor's second-order term, into `dz`, `du1`, `du2`.
    fn corrector(&mut self, target: f64) {
        let lambda = self.lambda;
        let m = self.z.len();
        let c = |i: usize, s: &Self| {
            let dza = s.dz_aff[i];
            // Δs₁ = −Δz, Δs₂ = Δz.
            let c1 = target - s.u1[i] * (lambda - s.z[i]) + dza * s.du1[i];
            let c2 = target - s.u2[i] * (lambda + s.z[i]) - dza * s.du2[i];
            (c1, c2)
        };
        for i in 0..m {
            let (c1, c2) = c(i, self);
            self.dz[i] = -self.rd[i] - c1 / (lambda - self.z[i]) + c2 / (lambda + self.z[i]);
        }
        self.ldlt.solve(&mut self.dz);
        for i in 0..m {
            let (c1, c2) = c(i, self);
            let (s1, s2, dz) = (lambda - self.z[i], lambda + self.z[i], self.dz[i]);
            self.du1[i] = (c1 + self.u1[i] * dz) / s1;
            self.du2[i] = (c2 - self.u2[i] * dz) / s2;
        }
    }

    /// The largest step ≤ 1 along (dz, du1, du2) that keeps s and u
    /// positive, times `fraction` when the boundary is within reach.
    fn max_step(&self, dz: &[f64], fraction: f64) -> f64 {
        let lambda = self.lambda;
        let mut alpha = f64::INFINITY;
        let mut limit = |v: f64, dv: f64| {
            if dv < 0.0 {
                alpha = alpha.min(-v / dv);
            }
        };
        for (i, &dzi) in dz.iter().enumerate() {
            limit(lambda - self.z[i], -dzi);
            limit(lambda + self.z[i], dzi);
            limit(self.u1[i], self.du1[i]);
            limit(self.u2[i], self.du2[i]);
        }
        (fraction * alpha).min(1.0)
    }

    /// The exact dual on the interior point's active set, refined: zᵢ = λ
    /// where u₁ > s₁, −λ where u₂ > s₂, the rest solved for exactly; then
    /// (a primal–dual active-set step, Hintermüller, Ito & Kunisch, SIAM J.
    /// Optim. 2002) free values beyond the box are fixed at its face and
    /// fixed values whose (L·x)ᵢ has the wrong sign are freed, and the
    /// system solved again, up to `POLISH_ROUNDS` times or until nothing
    /// changes (then z is optimal to rounding). The best certificate of
    /// the rounds (z clamped to the box), or `None` if a system is not
    /// positive definite.
    fn polish(&mut self) -> Option<(f64, f64, Vec<f64>)> {
        let lambda = self.lambda;
        let m = self.z.len();
        // A bound is active when its slack, relative to λ, is below its
        // multiplier relative to the largest, U = max |u₁ − u₂| (≈ max |L·x|):
        // with u·s ≈ μ that is s < √(μ·λ/U), the geometric mean of an
        // active slack (μ/|L·x|) and an inactive one (~λ).
        let big = (0..m).fold(0.0f64, |a, i| a.max((self.u1[i] - self.u2[i]).abs()));
        let ratio = if big > 0.0 { lambda / big } else { 1.0 };
        let mut face: Vec<i8> = (0..m)
            .map(|i| {
                if self.u1[i] * ratio > lambda - self.z[i] {
                    1
                } else if self.u2[i] * ratio > lambda + self.z[i] {
                    -1
                } else {
                    0
                }
            })
            .collect();
        let mut best: Option<(f64, f64, Vec<f64>)> = None;
        // Rounding of L·x (a sign within it is no sign).
        let lx_rounding = 4.0 * f64::EPSILON * self.scale;
        for _ in 0..POLISH_ROUNDS {
            let mut z = self.solve_on(&face)?;
            let mut changed = false;
            for (zi, f) in z.iter_mut().zip(face.iter_mut()) {
                if *f == 0 && zi.abs() > lambda {
                    *f = if *zi > 0.0 { 1 } else { -1 };
                    *zi = zi.clamp(-lambda, lambda);
                    changed = true;
                }
            }
            let (gap, objective) = certify(self.d, &z, lambda, &mut self.x, &mut self.lx);
            for (f, l) in face.iter_mut().zip(&self.lx) {
                if *f != 0 && f64::from(*f) * l < -lx_rounding {
                    *f = 0;
                    changed = true;
                }
            }
            if best.as_ref().is_none_or(|b| gap < b.0) {
                best = Some((gap, objective, z));
            }
            if !changed {
                break;
            }
        }
        best
    }

    /// z with zᵢ = `face[i]`·λ where `face[i]` ≠ 0 and the free values
    /// solving Q_FF·z_F = b_F − Q_FA·z_A (not clamped).
    fn solve_on(&mut self, face: &[i8]) -> Option<Vec<f64>> {
        let lambda = self.lambda;
        let mut z: Vec<f64> = face.iter().map(|&f| f64::from(f) * lambda).collect();
        let free: Vec<usize> = (0..z.len()).filter(|&i| face[i] == 0).collect();
        apply_q(&z, &mut self.rd);
        let mut r: Vec<f64> = free.iter().map(|&i| self.b[i] - self.rd[i]).collect();
        // Q_FF is pentadiagonal in the free set's own numbering: free
        // indices k apart are at least k apart in z.
        let at = |k: usize, back: usize| q_entry(free[k] - free[k - back]);
        let entry = |k: usize| {
            let a1 = if k >= 1 { at(k, 1) } else { 0.0 };
            let a2 = if k >= 2 { at(k, 2) } else { 0.0 };
            (Q_BAND[0], a1, a2)
        };
        self.polish_ldlt.factor(free.len(), entry).ok()?;
        self.polish_ldlt.solve(&mut r);
        for (k, &i) in free.iter().enumerate() {
            z[i] = r[k];
        }
        Some(z)
    }
}

#[cfg(test)]
mod tests;
