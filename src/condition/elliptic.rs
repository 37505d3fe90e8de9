//! Jacobi elliptic functions and the elliptic (Cauer) analog prototype.
//!
//! Everything the design needs is computed here from its definition: the
//! complete integral K(m) by the arithmetic–geometric mean, sn/cn/dn by
//! the descending Landen (AGM) scheme of Abramowitz & Stegun 16.4, the
//! inverse of sc with the complementary parameter by Landen's
//! transformation, and the degree equation through the nome series. The
//! prototype follows the construction of `scipy.signal.ellipap` (Orfanidis,
//! "Lecture notes on elliptic filter design", 2006), so that designs agree
//! with SciPy to round-off; `m` is the parameter (the modulus squared).

use std::f64::consts::{FRAC_PI_2, LN_10, PI};

use super::complex::{product, Complex, ComplexExt};

/// The arithmetic–geometric mean of two non-negative numbers.
fn agm(mut a: f64, mut b: f64) -> f64 {
    // Quadratic convergence: a handful of iterations; the bound only guards
    // against a pathological input such as b = 0.
    for _ in 0..64 {
        if (a - b).abs() <= f64::EPSILON * a {
            break;
        }
        let next = 0.5 * (a + b);
        b = (a * b).sqrt();
        a = next;
    }
    a
}

/// The complete elliptic integral of the first kind K(m), 0 ≤ m ≤ 1
/// (`scipy.special.ellipk`); K(1) = ∞.
pub fn ellipk(m: f64) -> f64 {
    if m >= 1.0 {
        return f64::INFINITY;
    }
    FRAC_PI_2 / agm(1.0, (1.0 - m).sqrt())
}

/// K(1 − p), accurate for small p (`scipy.special.ellipkm1`); K(1) = ∞.
pub fn ellipkm1(p: f64) -> f64 {
    if p <= 0.0 {
        return f64::INFINITY;
    }
    FRAC_PI_2 / agm(1.0, p.sqrt())
}

/// Jacobi's sn, cn and dn of `u` with parameter `m` in [0, 1]
/// (`scipy.special.ellipj`).
pub fn ellipj(u: f64, m: f64) -> (f64, f64, f64) {
    ellipj_pair(u, m, 1.0 - m)
}

/// sn, cn and dn with the parameter given as the pair (m, 1 − m), both
/// accurate: near m = 1 the complement cannot be recovered from m.
pub fn ellipj_pair(u: f64, m: f64, mc: f64) -> (f64, f64, f64) {
    if m <= 0.0 {
        let (s, c) = u.sin_cos();
        return (s, c, 1.0);
    }
    if mc <= 0.0 {
        let sech = 1.0 / u.cosh();
        return (u.tanh(), sech, sech);
    }
    // Descending AGM: a_{n+1} = (a_n + b_n)/2, b_{n+1} = √(a_n b_n),
    // c_{n+1} = (a_n − b_n)/2, until c_n/a_n is below round-off.
    let mut a = [0.0_f64; 16];
    let mut c = [0.0_f64; 16];
    a[0] = 1.0;
    c[0] = m.sqrt();
    let mut b = mc.sqrt();
    let mut n = 0;
    while n + 1 < a.len() && (c[n] / a[n]).abs() > f64::EPSILON {
        a[n + 1] = 0.5 * (a[n] + b);
        c[n + 1] = 0.5 * (a[n] - b);
        b = (a[n] * b).sqrt();
        n += 1;
    }
    // φ_N = 2^N a_N u, then φ_{n−1} = (φ_n + asin(c_n sin φ_n / a_n)) / 2.
    let mut phi = 2f64.powi(n as i32) * a[n] * u;
    let mut previous = phi;
    for k in (1..=n).rev() {
        previous = phi;
        phi = 0.5 * ((c[k] * phi.sin() / a[k]).asin() + phi);
    }
    let (sn, cn) = phi.sin_cos();
    // dn = cos φ0 / cos(φ1 − φ0) keeps its accuracy as m → 1, where
    // √(1 − m sn²) would cancel.
    let dn = if n == 0 {
        1.0
    } else {
        cn / (previous - phi).cos()
    };
    (sn, cn, dn)
}

/// 10^x − 1 without cancellation for small x.
pub(crate) fn pow10m1(x: f64) -> f64 {
    (x * LN_10).exp_m1()
}

/// The parameter with nome q: 16 q (Σ q^{k(k+1)} / (1 + 2 Σ q^{k²}))⁴.
fn parameter_from_nome(q: f64) -> f64 {
    const TERMS: i32 = 7;
    let num: f64 = (0..=TERMS).map(|k| q.powi(k * (k + 1))).sum();
    let den: f64 = 1.0 + 2.0 * (1..=TERMS + 1).map(|k| q.powi(k * k)).sum::<f64>();
    16.0 * q * (num / den).powi(4)
}

/// Solves the degree equation N·K(m1)/K'(m1) = K(m)/K'(m) for m, by the
/// nome: q = q1^{1/N}.
pub fn ellipdeg(n: usize, m1: f64) -> f64 {
    ellipdeg_pair(n, m1).0
}

/// The solution of the degree equation as the pair (m, 1 − m): the
/// smaller of the two from its own nome series (the complement's nome is
/// exp(−π·N·K(m1)/K'(m1))), the other as one minus it, so that both are
/// accurate even when m is within 1e−5 of 1 (high orders, low ripple
/// ratios), where SciPy's `ellipdeg` loses digits.
pub fn ellipdeg_pair(n: usize, m1: f64) -> (f64, f64) {
    let ratio = ellipk(m1) / ellipkm1(m1);
    let log_q = -PI * ratio.recip() / n as f64;
    let log_qc = -PI * ratio * n as f64;
    if log_q <= log_qc {
        let m = parameter_from_nome(log_q.exp());
        (m, 1.0 - m)
    } else {
        let mc = parameter_from_nome(log_qc.exp());
        (1.0 - mc, mc)
    }
}

/// The real u with sc(u, 1 − m) = w, i.e. the imaginary part of
/// sn⁻¹(i·w, m), by Landen's descending transformation.
///
/// With w imaginary every Landen iterate stays imaginary, so the whole
/// computation is real: v_{n+1} = 2 v_n / ((1 + k_{n+1})(1 + √(1 + k_n² v_n²))),
/// u = K·(2/π)·asinh(v_∞), K = (π/2) Π (1 + k_{n+1}).
pub fn arc_sc1(w: f64, m: f64) -> f64 {
    let mut k = m.sqrt();
    let mut v = w;
    let mut capk = FRAC_PI_2;
    // k_{n+1} = (1 − k'_n)/(1 + k'_n) = k_n² / (1 + k'_n)², written so that
    // it never rounds to zero early; it falls quadratically.
    for _ in 0..64 {
        if k < 1e-20 {
            break;
        }
        let kp = ((1.0 - k) * (1.0 + k)).sqrt();
        let next = k * k / ((1.0 + kp) * (1.0 + kp));
        v = 2.0 * v / ((1.0 + next) * (1.0 + (1.0 + k * k * v * v).sqrt()));
        capk *= 1.0 + next;
        k = next;
    }
    capk * 2.0 / PI * v.asinh()
}

/// Zeros, poles and gain of a filter.
#[derive(Debug, Clone, PartialEq)]
pub struct Zpk {
    pub zeros: Vec<Complex>,
    pub poles: Vec<Complex>,
    pub gain: f64,
}

/// Round-off threshold of the prototype (SciPy's `EPSILON`).
const EPSILON: f64 = 2e-16;

/// The analog elliptic low-pass prototype of order `n` with passband edge
/// 1 rad/s, passband ripple `rp` dB and stopband attenuation `rs` dB
/// (`scipy.signal.ellipap`). Even orders have gain −rp dB at DC.
///
/// The caller validates the arguments (1 ≤ n, 0 < rp < rs, all finite);
/// `None` when the specification is numerically impossible (rs so large
/// relative to rp that the discrimination parameter underflows).
pub fn prototype(n: usize, rp: f64, rs: f64) -> Option<Zpk> {
    let eps_sq = pow10m1(0.1 * rp);
    if n == 1 {
        let p = -(1.0 / eps_sq).sqrt();
        return Some(Zpk {
            zeros: Vec::new(),
            poles: vec![Complex::real(p)],
            gain: -p,
        });
    }
    let eps = eps_sq.sqrt();
    let m1 = eps_sq / pow10m1(0.1 * rs);
    if m1 == 0.0 || !m1.is_finite() {
        return None;
    }
    let (m, mc) = ellipdeg_pair(n, m1);
    let capk = ellipkm1(mc);
    let r = arc_sc1(1.0 / eps, m1);
    let v0 = capk * r / (n as f64 * ellipk(m1));
    let (sv, cv, dv) = ellipj_pair(v0, mc, m);

    let mut zeros = Vec::with_capacity(n);
    let mut upper = Vec::with_capacity(n);
    for j in ((1 - n % 2)..n).step_by(2) {
        let (s, c, d) = ellipj_pair(j as f64 * capk / n as f64, m, mc);
        if s.abs() > EPSILON {
            zeros.push(Complex::new(0.0, 1.0 / (m.sqrt() * s)));
        }
        let den = 1.0 - (d * sv) * (d * sv);
        upper.push(Complex::new(-(c * d * sv * cv) / den, -(s * dv) / den));
    }
    let conj: Vec<Complex> = zeros.iter().map(|z| z.conj()).collect();
    zeros.extend(conj);
    let mut poles = upper.clone();
    if n % 2 == 1 {
        let norm = upper.iter().map(|p| p.norm_sqr()).sum::<f64>().sqrt();
        poles.extend(
            upper
                .iter()
                .filter(|p| p.im.abs() > EPSILON * norm)
                .map(|p| p.conj()),
        );
    } else {
        poles.extend(upper.iter().map(|p| p.conj()));
    }
    let neg = |v: &[Complex]| v.iter().map(|&x| -x).collect::<Vec<_>>();
    let mut gain = (product(&neg(&poles)) / product(&neg(&zeros))).re;
    if n % 2 == 0 {
        gain /= (1.0 + eps_sq).sqrt();
    }
    Some(Zpk { zeros, poles, gain })
}

/// A bounded scalar minimiser: golden-section search on `[lo, hi]` to an
/// absolute tolerance `tol`. Used where SciPy's `ellipord` calls
/// `fminbound` (which stops at 1e−5; this goes further).
pub(crate) fn minimise_bounded(f: impl Fn(f64) -> f64, lo: f64, hi: f64, tol: f64) -> f64 {
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (lo, hi);
    let mut x1 = b - ratio * (b - a);
    let mut x2 = a + ratio * (b - a);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..200 {
        if (b - a).abs() <= tol {
            break;
        }
        if f1 <= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - ratio * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + ratio * (b - a);
            f2 = f(x2);
        }
    }
    // The ends are candidates too: the objective is often monotone and the
    // optimum sits on a bound.
    [(lo, f(lo)), (hi, f(hi)), (0.5 * (a + b), f(0.5 * (a + b)))]
        .into_iter()
        .filter(|(_, v)| v.is_finite())
        .min_by(|p, q| p.1.total_cmp(&q.1))
        .map_or(0.5 * (a + b), |(x, _)| x)
}

#[cfg(test)]
mod tests {
    use super::*;

    // Reference values from scipy.special 1.17.1 (ellipk, ellipkm1, ellipj).
    #[test]
    fn complete_integral_matches_scipy() {
        let cases = [
            (0.0, FRAC_PI_2, f64::INFINITY),
            (0.1, 1.6124413487202192, 2.5780921133481733),
            (0.5, 1.8540746773013719, 1.8540746773013719),
            (0.9, 2.5780921133481733, 1.6124413487202192),
            (0.999999, 8.294051463601061, 1.5707967194941992),
            (1e-9, 1.5707963271875955, 11.747927282280077),
        ];
        for (m, k, km1) in cases {
            assert!((ellipk(m) - k).abs() <= 4e-16 * k, "K({m})");
            if km1.is_finite() {
                assert!((ellipkm1(m) - km1).abs() <= 4e-16 * km1, "K(1-{m})");
            } else {
                assert!(ellipkm1(m).is_infinite());
            }
        }
    }

    #[test]
    fn jacobi_functions_match_scipy() {
        let cases = [
            (
                0.5,
                0.3,
                0.47421562271182066,
                0.8804087364264624,
                0.9656789647459512,
            ),
            (
                2.0,
                0.9,
                0.9816158695184938,
                0.19086719128611745,
                0.36439985762690186,
            ),
            (
                1.2,
                0.999999,
                0.8336547239197916,
                0.552285977810605,
                0.5522866069953306,
            ),
            (
                0.7,
                1e-8,
                0.6442176868413592,
                0.7648421876183142,
                0.9999999979249178,
            ),
            (
                3.0,
                0.5,
                0.630028998242033,
                -0.7765716073705891,
                0.8952830450126206,
            ),
        ];
        for (u, m, s, c, d) in cases {
            let (sn, cn, dn) = ellipj(u, m);
            assert!((sn - s).abs() < 2e-15, "sn({u},{m}) = {sn}, want {s}");
            assert!((cn - c).abs() < 2e-15, "cn({u},{m}) = {cn}, want {c}");
            assert!((dn - d).abs() < 2e-15, "dn({u},{m}) = {dn}, want {d}");
        }
    }

    #[test]
    fn jacobi_identities_and_limits() {
        for &m in &[0.0, 1e-12, 0.2, 0.7, 0.99, 1.0 - 1e-10, 1.0] {
            for &u in &[-2.5, -0.3, 0.0, 0.4, 1.1, 3.7] {
                let (s, c, d) = ellipj(u, m);
                assert!((s * s + c * c - 1.0).abs() < 1e-15);
                assert!((d * d + m * s * s - 1.0).abs() < 1e-14, "m {m} u {u}");
            }
            if m < 1.0 {
                // sn(K) = 1, cn(K) = 0: the quarter period.
                let (s, c, _) = ellipj(ellipk(m), m);
                assert!((s - 1.0).abs() < 1e-14 && c.abs() < 1e-7, "m {m}");
            }
        }
        let (s, _, _) = ellipj(0.8, 0.0);
        assert_eq!(s, 0.8f64.sin());
        let (s, _, _) = ellipj(0.8, 1.0);
        assert_eq!(s, 0.8f64.tanh());
    }

    #[test]
    fn degree_equation_holds() {
        for &(n, m1) in &[(2, 1e-4), (5, 2.3e-8), (9, 1e-12), (12, 3e-3)] {
            let (m, mc) = ellipdeg_pair(n, m1);
            assert!((m + mc - 1.0).abs() < 1e-16);
            let lhs = n as f64 * ellipk(m1) / ellipkm1(m1);
            let rhs = ellipkm1(mc) / ellipkm1(m);
            assert!((lhs - rhs).abs() < 1e-14 * rhs, "n {n}: {lhs} vs {rhs}");
        }
    }

    #[test]
    fn inverse_sc_inverts() {
        // sc(u, 1 − m) = sn/cn with parameter 1 − m.
        for &(w, m) in &[(0.5, 0.01), (3.0, 1e-6), (20.0, 0.3)] {
            let u = arc_sc1(w, m);
            let (s, c, _) = ellipj(u, 1.0 - m);
            assert!((s / c - w).abs() < 1e-12 * w, "w {w} m {m}");
        }
    }

    #[test]
    fn prototype_meets_ripple_and_attenuation() {
        // |H(j)| at the passband edge is exactly −rp dB; the minimum over the
        // stopband is exactly −rs dB; even orders sit at −rp dB at DC.
        for &(n, rp, rs) in &[
            (2, 0.5, 40.0),
            (3, 0.1, 60.0),
            (6, 1.0, 80.0),
            (7, 0.01, 50.0),
        ] {
            let zpk = prototype(n, rp, rs).unwrap();
            let h = |w: f64| {
                let s = Complex::new(0.0, w);
                let num = product(&zpk.zeros.iter().map(|&z| s - z).collect::<Vec<_>>());
                let den = product(&zpk.poles.iter().map(|&p| s - p).collect::<Vec<_>>());
                (num / den).scale(zpk.gain).abs()
            };
            let db = |g: f64| 20.0 * g.log10();
            assert!((db(h(1.0)) + rp).abs() < 1e-9, "edge n {n}");
            let dc = if n % 2 == 0 { -rp } else { 0.0 };
            assert!((db(h(0.0)) - dc).abs() < 1e-9, "dc n {n}");
            // Stopband edge: 1/√m of the degree equation.
            let m = ellipdeg(n, pow10m1(0.1 * rp) / pow10m1(0.1 * rs));
            let ws = 1.0 / m.sqrt();
            let worst = (0..2000)
                .map(|i| h(ws * (1.0 + i as f64 * 0.01)))
                .fold(0.0, f64::max);
            assert!((db(worst) + rs).abs() < 1e-3, "stop n {n}: {}", db(worst));
        }
    }

    #[test]
    fn golden_section_finds_interior_and_boundary_minima() {
        let x = minimise_bounded(|x| (x - 0.3).powi(2), 0.0, 1.0, 1e-12);
        assert!((x - 0.3).abs() < 1e-6);
        let x = minimise_bounded(|x| x, 2.0, 5.0, 1e-12);
        assert_eq!(x, 2.0);
    }
}
