//! Tests of the branch fits: closed forms, noise, identifiability, gradients.

use super::*;
use crate::model::form::{coulomb_viscous, double_exponential, linear, negative_slope, stribeck};

/// SplitMix64 (Steele, Lea & Flood 2014) and Box–Muller: deterministic
/// Gaussian noise without a dependency.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform on (0, 1).
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn gauss(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

fn speeds(n: usize, lo: f64, hi: f64) -> Vec<f64> {
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

/// The curve of `form` at `truth` (fitted order) on `v`, fixed parameters
/// taken from the data as `fit_branch` does.
fn synth(form: Form, truth: &[f64], v: &[f64]) -> Vec<f64> {
    let fixed = form.fixed_from_speeds(
        v.iter().cloned().fold(f64::MAX, f64::min),
        v.iter().cloned().fold(f64::MIN, f64::max),
    );
    v.iter()
        .map(|&s| model_value(form, truth, &fixed, s).unwrap())
        .collect()
}

fn fit_plain(form: Form, v: &[f64], f: &[f64]) -> BranchFit {
    let data = BranchData {
        speed: v,
        force: f,
        weight: None,
    };
    fit_branch(form, &data, &FitOptions::default()).unwrap()
}

/// Paper values (MODEL.md) and a double exponential where both terms
/// matter, each over its speed range.
fn cases() -> Vec<(Form, Vec<f64>, f64, f64)> {
    vec![
        (linear::FORM, vec![3.63, 0.86], 0.0, 0.27),
        (
            double_exponential::FORM,
            vec![-5.94, 0.00090, 0.0342, 1.146, 0.30529],
            0.002,
            0.28,
        ),
        (
            double_exponential::FORM,
            vec![-2.0, -1.5, 0.02, -1.0, 0.2],
            0.002,
            0.28,
        ),
        (negative_slope::FORM, vec![1.0, 3.46], 0.0, 0.5),
        (stribeck::FORM, vec![1.2, 0.4, 0.05], 0.0, 0.3),
        (coulomb_viscous::FORM, vec![0.3, 2.0], 0.01, 0.4),
    ]
}

#[test]
fn gradients_match_central_differences() {
    // Richardson-extrapolated central differences with h = 1e-3·|θ|
    // (amplitudes: 1e-3·max(|θ|, 1)) have truncation error O(h⁴), below
    // 1e-8 relative even where (v − v0)/t ≈ 25, so 1e-6 relative is
    // asked of every entry; the quotient's round-off 16ε·max|T|/h is
    // added, which matters only for entries far below T/θ (∂T/∂t1 with
    // a1 = 9e-4 under ts = −5.94).
    for (form, truth, lo, hi) in cases() {
        let fixed = form.fixed_from_speeds(lo, hi);
        let tscale = [lo, hi, 1.7 * hi]
            .iter()
            .map(|&v| model_value(form, &truth, &fixed, v).unwrap().abs())
            .fold(0.0f64, f64::max);
        for &v in &[lo, lo + 0.013, 0.5 * (lo + hi), hi, 1.7 * hi] {
            let p = truth.len();
            let mut grad = vec![0.0; p];
            let t = model_gradient(form, &truth, &fixed, v, &mut grad).unwrap();
            assert_eq!(t, model_value(form, &truth, &fixed, v).unwrap());
            for j in 0..p {
                let at = |dx: f64| {
                    let mut q = truth.clone();
                    q[j] += dx;
                    model_value(form, &q, &fixed, v).unwrap()
                };
                let central = |h: f64| (at(h) - at(-h)) / (2.0 * h);
                // T is linear in the amplitudes, so their step can be
                // large (no truncation error) and must be, or a tiny a1
                // drowns in the rounding of ts.
                let name = form.fitted()[j];
                let nonlinear = ["t1", "t2", "vs", "gamma"].contains(&name);
                let h = 1e-3
                    * if nonlinear {
                        truth[j].abs()
                    } else {
                        truth[j].abs().max(1.0)
                    };
                let fd = (4.0 * central(h / 2.0) - central(h)) / 3.0;
                // 1e-6 relative, plus the difference quotient's own
                // round-off, 16ε·|T|/h, which only matters for entries
                // far below T/θ (a1 = 9e-4 beyond the data range).
                let tol = 1e-6 * grad[j].abs() + 16.0 * f64::EPSILON * tscale / h;
                assert!(
                    (fd - grad[j]).abs() <= tol,
                    "{form} ∂T/∂{} at v = {v}: analytic {} vs FD {fd}",
                    form.fitted()[j],
                    grad[j]
                );
            }
        }
    }
}

#[test]
fn noise_free_data_recover_the_parameters() {
    for (form, truth, lo, hi) in cases() {
        let v = speeds(200, lo, hi);
        let f = synth(form, &truth, &v);
        let fit = fit_plain(form, &v, &f);
        // The curve: 1e-6 of the force scale everywhere in the range.
        let fmax = f.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        for (&s, &y) in v.iter().zip(&f) {
            assert!(
                (fit.eval(s) - y).abs() <= 1e-6 * fmax,
                "{form} curve at {s}"
            );
        }
        // Each parameter to 1e-6 relative, unless a warning says the
        // data cannot determine it.
        for (name, &t) in form.fitted().iter().zip(&truth) {
            let got = fit.params[*name];
            let warned = fit
                .warnings
                .iter()
                .any(|w| w.contains(&format!("`{name}`")));
            assert!(
                (got - t).abs() <= 1e-6 * t.abs() || warned,
                "{form} {name}: {got} vs {t}; warnings {:?}",
                fit.warnings
            );
        }
        assert!(fit.rmse <= 1e-9 * fmax, "{form} rmse {}", fit.rmse);
    }
}

#[test]
fn noisy_estimates_are_within_three_stderr_of_the_truth() {
    // σ = 1 % of the force scale, 400 points; for each parameter
    // |estimate − truth| ≤ 3·stderr (a 3σ event has probability 0.3 %;
    // the noise is seeded, so the outcome is fixed).
    let mut rng = Rng(0x5eed_f00d);
    for (form, truth, lo, hi) in cases() {
        let v = speeds(400, lo, hi);
        let clean = synth(form, &truth, &v);
        let fmax = clean.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        let sigma = 0.01 * fmax;
        let f: Vec<f64> = clean.iter().map(|y| y + sigma * rng.gauss()).collect();
        let fit = fit_plain(form, &v, &f);
        for (name, &t) in form.fitted().iter().zip(&truth) {
            let (got, se) = (fit.params[*name], fit.stderr[*name]);
            assert!(
                (got - t).abs() <= 3.0 * se,
                "{form} {name}: {got} ± {se} vs truth {t}"
            );
        }
        // At least as good as the truth (it is the least-squares optimum).
        assert!(
            fit.rmse <= rmse_of(form, &truth, &v, &f) * (1.0 + 1e-12),
            "{form}"
        );
        // The estimated noise level is σ to within a few percent
        // (relative sampling error of s is 1/√(2·dof) ≈ 3.5 %).
        assert!(
            (fit.rmse / sigma - 1.0).abs() < 0.15,
            "{form} rmse {}",
            fit.rmse
        );
    }
}

/// √(Σ(T(vᵢ) − Fᵢ)²/n) of the true curve: a least-squares fit must do
/// at least as well.
fn rmse_of(form: Form, truth: &[f64], v: &[f64], f: &[f64]) -> f64 {
    let t = synth(form, truth, v);
    (t.iter().zip(f).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn paper_double_exponential_tiny_a1_warns_but_fits_the_curve() {
    // a1 = 9e-4 is 0.015 % of the force: under 1 % noise its term cannot
    // be told from noise, and the five-parameter form is degenerate. The
    // fit must say which parameters the data leave open, not fail, and
    // still follow the curve.
    let (form, truth) = (
        double_exponential::FORM,
        [-5.94, 0.00090, 0.0342, 1.146, 0.30529],
    );
    let v = speeds(300, 0.002, 0.28);
    let clean = synth(form, &truth, &v);
    let mut rng = Rng(7);
    let sigma = 0.01;
    let f: Vec<f64> = clean.iter().map(|y| y + sigma * rng.gauss()).collect();
    let fit = fit_plain(form, &v, &f);
    let named = form
        .fitted()
        .iter()
        .filter(|p| fit.warnings.iter().any(|w| w.contains(&format!("`{p}`"))))
        .count();
    assert!(named > 0, "{:?}", fit.warnings);
    // At least as good as the truth (it is the least-squares optimum).
    assert!(fit.rmse <= rmse_of(form, &truth, &v, &f) * (1.0 + 1e-12));
    // The curve within 4σ/√(n/p) ≈ 0.005 of the truth (the average of
    // ~60 points per parameter).
    for &s in &v {
        let t = fit.eval(s);
        let truth_t = model_value(form, &truth, &[0.002], s).unwrap();
        assert!(
            (t - truth_t).abs() < 0.005,
            "curve at {s}: {t} vs {truth_t}"
        );
    }
}

#[test]
fn reported_stderr_matches_monte_carlo_spread() {
    // 200 replicas of a Stribeck branch with σ = 0.02: the standard
    // deviation of the estimates over the replicas should equal the mean
    // reported stderr. The sampling error of a standard deviation from
    // 200 draws is 1/√398 ≈ 5 %, so 20 % is a 4σ bound.
    let (form, truth) = (stribeck::FORM, [1.2, 0.4, 0.05]);
    let v = speeds(100, 0.0, 0.3);
    let clean = synth(form, &truth, &v);
    let mut rng = Rng(2024);
    let reps = 200;
    let mut est = vec![Vec::new(); 3];
    let mut se = [0.0; 3];
    // The delta-method band of T(v) at a speed inside the decay.
    let v_band = 0.04;
    let mut t_band = Vec::new();
    let mut se_band = 0.0;
    for _ in 0..reps {
        let f: Vec<f64> = clean.iter().map(|y| y + 0.02 * rng.gauss()).collect();
        let fit = fit_plain(form, &v, &f);
        for (j, name) in form.fitted().iter().enumerate() {
            est[j].push(fit.params[*name]);
            se[j] += fit.stderr[*name] / reps as f64;
        }
        let (t, band) = fit.eval_with_stderr(v_band);
        t_band.push(t);
        se_band += band / reps as f64;
    }
    let spread = |x: &[f64]| {
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        let var = x.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (x.len() - 1) as f64;
        (mean, var.sqrt())
    };
    let (_, sd_band) = spread(&t_band);
    assert!(
        (se_band / sd_band - 1.0).abs() < 0.2,
        "band at v = {v_band}: {se_band} vs spread {sd_band}"
    );
    for (j, name) in form.fitted().iter().enumerate() {
        let (mean, sd) = spread(&est[j]);
        assert!(
            (se[j] / sd - 1.0).abs() < 0.2,
            "{name}: stderr {} vs spread {sd}",
            se[j]
        );
        // And no bias beyond the Monte-Carlo error of the mean (4σ).
        assert!(
            (mean - truth[j]).abs() < 4.0 * sd / (reps as f64).sqrt(),
            "{name} bias"
        );
    }
}

#[test]
fn linear_form_is_the_closed_form_weighted_least_squares() {
    // Oracle: the 2×2 normal equations of T = ts·(1 − u) + tmin·u with
    // u = v/vmax, solved by Cramer's rule; and the textbook covariance
    // s²·(XᵀWX)⁻¹. Both are well conditioned here, so 1e-10 relative.
    let mut rng = Rng(99);
    let v = speeds(60, 0.0, 0.27);
    let f: Vec<f64> = v
        .iter()
        .map(|s| 3.63 - s * (3.63 - 0.86) / 0.27 + 0.05 * rng.gauss())
        .collect();
    let w: Vec<f64> = (0..v.len()).map(|i| 0.5 + (i % 7) as f64).collect();
    let data = BranchData {
        speed: &v,
        force: &f,
        weight: Some(&w),
    };
    let fit = fit_branch(linear::FORM, &data, &FitOptions::default()).unwrap();
    let (mut a, mut b, mut c, mut d, mut e) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..v.len() {
        let (x0, x1) = (1.0 - v[i] / 0.27, v[i] / 0.27);
        a += w[i] * x0 * x0;
        b += w[i] * x0 * x1;
        c += w[i] * x1 * x1;
        d += w[i] * x0 * f[i];
        e += w[i] * x1 * f[i];
    }
    let det = a * c - b * b;
    let ts = (d * c - b * e) / det;
    let tmin = (a * e - b * d) / det;
    let rss: f64 = (0..v.len())
        .map(|i| w[i] * (f[i] - ts * (1.0 - v[i] / 0.27) - tmin * v[i] / 0.27).powi(2))
        .sum();
    let s2 = rss / (v.len() - 2) as f64;
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-10 * y.abs();
    assert!(close(fit.params["ts"], ts), "{} vs {ts}", fit.params["ts"]);
    assert!(close(fit.params["tmin"], tmin));
    assert_eq!(fit.params["vmax"], 0.27);
    assert!(close(fit.stderr["ts"], (s2 * c / det).sqrt()));
    assert!(close(fit.stderr["tmin"], (s2 * a / det).sqrt()));
    let r = -b / (a * c).sqrt();
    assert!(close(fit.correlation[0].2, r));
    let sum_w: f64 = w.iter().sum();
    assert!(close(fit.rmse, (rss / sum_w).sqrt()));
    // The band: T(0) = ts and T(vmax) = tmin, so the delta method must
    // return their standard errors there.
    assert!(close(fit.eval_with_stderr(0.0).1, fit.stderr["ts"]));
    assert!(close(fit.eval_with_stderr(0.27).1, fit.stderr["tmin"]));
    assert!(fit.warnings.is_empty(), "{:?}", fit.warnings);
}

#[test]
fn duplicating_a_point_equals_weighting_it_two() {
    // Σwᵢrᵢ² and JᵀWJ are identical, so the estimates and the rmse are;
    // the stderr differ only through s² = RSS/(n − p):
    // by √((n − p)/(n + 1 − p)). Tolerance 0 runs the solver to its
    // round-off limit so that the two optima agree to ~1e-10.
    let mut rng = Rng(3);
    let v = speeds(40, 0.0, 0.3);
    let f: Vec<f64> = synth(stribeck::FORM, &[1.2, 0.4, 0.05], &v)
        .iter()
        .map(|y| y + 0.02 * rng.gauss())
        .collect();
    let k = 5;
    let mut v2 = v.clone();
    let mut f2 = f.clone();
    v2.push(v[k]);
    f2.push(f[k]);
    let mut w = vec![1.0; v.len()];
    w[k] = 2.0;
    let opts = FitOptions {
        tolerance: 0.0,
        ..FitOptions::default()
    };
    let dup = fit_branch(
        stribeck::FORM,
        &BranchData {
            speed: &v2,
            force: &f2,
            weight: None,
        },
        &opts,
    )
    .unwrap();
    let wtd = fit_branch(
        stribeck::FORM,
        &BranchData {
            speed: &v,
            force: &f,
            weight: Some(&w),
        },
        &opts,
    )
    .unwrap();
    let ratio = ((v.len() - 3) as f64 / (v.len() + 1 - 3) as f64).sqrt();
    for name in stribeck::FORM.fitted().iter() {
        let (a, b) = (dup.params[*name], wtd.params[*name]);
        assert!((a - b).abs() <= 1e-8 * b.abs(), "{name}: {a} vs {b}");
        let (sa, sb) = (dup.stderr[*name], wtd.stderr[*name]);
        assert!(
            (sa / sb - ratio).abs() <= 1e-6,
            "{name} stderr {sa} vs {sb}"
        );
    }
    assert!((dup.rmse - wtd.rmse).abs() <= 1e-10 * wtd.rmse);
    assert_eq!((dup.n, wtd.n), (v.len() + 1, v.len()));
}

#[test]
fn units_do_not_change_the_fit() {
    // The same branch in mN and mm/s: parameters scale exactly, which
    // checks the internal scaling (the optimiser sees the same problem).
    let mut rng = Rng(11);
    let truth = [-2.0, -1.5, 0.02, -1.0, 0.2];
    let v = speeds(150, 0.002, 0.28);
    let f: Vec<f64> = synth(double_exponential::FORM, &truth, &v)
        .iter()
        .map(|y| y + 0.01 * rng.gauss())
        .collect();
    let base = fit_plain(double_exponential::FORM, &v, &f);
    let vs: Vec<f64> = v.iter().map(|s| s * 1e3).collect();
    let fs: Vec<f64> = f.iter().map(|y| y * 1e3).collect();
    let scaled = fit_plain(double_exponential::FORM, &vs, &fs);
    for (name, unit) in [
        ("ts", 1e3),
        ("a1", 1e3),
        ("t1", 1e3),
        ("a2", 1e3),
        ("t2", 1e3),
    ] {
        let (a, b) = (scaled.params[name], base.params[name] * unit);
        // Converged to √tolerance = 1e-5 stderr: compare within 1e-3 stderr.
        let se = base.stderr[name] * unit;
        assert!(
            (a - b).abs() <= 1e-3 * se,
            "{name}: {a} vs {b} (stderr {se})"
        );
        assert!(
            (scaled.stderr[name] / se - 1.0).abs() < 1e-4,
            "{name} stderr"
        );
    }
}

#[test]
fn undetermined_parameters_warn_instead_of_failing() {
    // A constant force has no decay: Stribeck's vs and the split between
    // ts and td are undetermined.
    let v = speeds(50, 0.0, 0.3);
    let f = vec![0.7; 50];
    let fit = fit_plain(stribeck::FORM, &v, &f);
    assert!(
        fit.warnings.iter().any(|w| w.contains("`vs`")),
        "{:?}",
        fit.warnings
    );
    assert_eq!(fit.stderr["vs"], f64::INFINITY);
    for &s in &v {
        let (t, band) = fit.eval_with_stderr(s);
        assert!((t - 0.7).abs() < 1e-9);
        // The curve is determined even though vs is not (∂T/∂vs = 0).
        assert!(band < 1e-9, "band {band} at {s}");
    }
    // A single exponential fitted with two terms.
    let truth = [-2.0, 0.0, 0.02, -1.0, 0.2];
    let v = speeds(100, 0.002, 0.28);
    let f = synth(double_exponential::FORM, &truth, &v);
    let fit = fit_plain(double_exponential::FORM, &v, &f);
    assert!(!fit.warnings.is_empty());
    for (&s, &y) in v.iter().zip(&f) {
        assert!((fit.eval(s) - y).abs() < 1e-6 * 3.0, "at {s}");
    }
}

#[test]
fn bad_inputs_give_named_errors() {
    let v = speeds(10, 0.0, 0.3);
    let f = synth(stribeck::FORM, &[1.2, 0.4, 0.05], &v);
    let opts = FitOptions::default();
    let run = |form: Form, speed: &[f64], force: &[f64], weight: Option<&[f64]>| {
        fit_branch(
            form,
            &BranchData {
                speed,
                force,
                weight,
            },
            &opts,
        )
        .unwrap_err()
    };
    assert_eq!(run(linear::FORM, &[], &[], None), FitError::Empty);
    assert_eq!(
        run(linear::FORM, &v, &f[..9], None),
        FitError::LengthMismatch {
            what: "force",
            expected: 10,
            found: 9
        }
    );
    assert_eq!(
        run(linear::FORM, &v, &f, Some(&[1.0; 3])),
        FitError::LengthMismatch {
            what: "weight",
            expected: 10,
            found: 3
        }
    );
    let mut bad = v.clone();
    bad[2] = f64::NAN;
    let e = run(stribeck::FORM, &bad, &f, None);
    assert!(
        matches!(
            e,
            FitError::NonFinite {
                what: "speed",
                index: 2,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("speed[2]"));
    let mut bad = f.clone();
    bad[4] = f64::INFINITY;
    let e = run(stribeck::FORM, &v, &bad, None);
    assert!(
        matches!(
            e,
            FitError::NonFinite {
                what: "force",
                index: 4,
                ..
            }
        ),
        "{e}"
    );
    let mut bad = v.clone();
    bad[7] = -0.01;
    assert_eq!(
        run(stribeck::FORM, &bad, &f, None),
        FitError::NegativeSpeed {
            index: 7,
            value: -0.01
        }
    );
    for (i, w) in [0.0, -1.0, f64::NAN, f64::INFINITY].into_iter().enumerate() {
        let mut weight = vec![1.0; 10];
        weight[i + 3] = w;
        let e = run(stribeck::FORM, &v, &f, Some(&weight));
        assert!(
            matches!(e, FitError::InvalidWeight { index, .. } if index == i + 3),
            "{e}"
        );
        assert!(e.to_string().contains(&format!("weight[{}]", i + 3)));
    }
    assert_eq!(
        run(double_exponential::FORM, &v[..5], &f[..5], None),
        FitError::TooFewPoints {
            form: double_exponential::FORM,
            n: 5,
            fitted: 5,
            needed: 6
        }
    );
    assert_eq!(
        run(
            coulomb_viscous::FORM,
            &[0.1; 4],
            &[1.0, 1.1, 0.9, 1.0],
            None
        ),
        FitError::NoSpeedRange {
            form: coulomb_viscous::FORM,
            speed: 0.1
        }
    );
    let e = fit_branch(
        linear::FORM,
        &BranchData {
            speed: &v,
            force: &f,
            weight: None,
        },
        &FitOptions {
            tolerance: f64::NAN,
            ..opts
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            FitError::InvalidOption {
                name: "tolerance",
                ..
            }
        ),
        "{e}"
    );
    // Just enough points (p + 1) is fine, with a warning.
    let fit = fit_branch(
        stribeck::FORM,
        &BranchData {
            speed: &v[..4],
            force: &f[..4],
            weight: None,
        },
        &opts,
    )
    .unwrap();
    assert!(
        fit.warnings.iter().any(|w| w.contains("4 points")),
        "{:?}",
        fit.warnings
    );
}

#[test]
fn model_functions_check_their_parameters() {
    let e = model_value(stribeck::FORM, &[1.0, 0.5], &[], 0.1).unwrap_err();
    assert!(matches!(
        e,
        FitError::ParamCount {
            what: "fitted",
            expected: 3,
            found: 2,
            ..
        }
    ));
    let e = model_value(linear::FORM, &[1.0, 0.5], &[], 0.1).unwrap_err();
    assert!(matches!(e, FitError::ParamCount { what: "fixed", .. }));
    let e = model_value(stribeck::FORM, &[1.0, 0.5, 0.0], &[], 0.1).unwrap_err();
    assert!(
        matches!(e, FitError::InvalidParameter { name: "vs", .. }),
        "{e}"
    );
    let e = model_value(negative_slope::FORM, &[f64::NAN, 1.0], &[], 0.1).unwrap_err();
    assert!(matches!(e, FitError::InvalidParameter { name: "ts", .. }));
    let mut g = [0.0; 1];
    let e = model_gradient(coulomb_viscous::FORM, &[1.0, 0.5], &[], 0.1, &mut g).unwrap_err();
    assert!(matches!(
        e,
        FitError::ParamCount {
            what: "gradient",
            ..
        }
    ));
    // Eq. 6 reaches tmin at vmax; Eq. 7 at v0 is ts + a1 + a2.
    assert_eq!(
        model_value(linear::FORM, &[3.63, 0.86], &[0.27], 0.27).unwrap(),
        0.86
    );
    let t = model_value(
        double_exponential::FORM,
        &[-5.94, 3.2, 0.03, 2.9, 0.3],
        &[0.01],
        0.01,
    );
    assert!((t.unwrap() - (-5.94 + 3.2 + 2.9)).abs() < 1e-15);
}

#[test]
fn form_names_round_trip() {
    for form in crate::model::form::BUILT_IN {
        assert_eq!(form.name().parse::<Form>().unwrap(), form);
        assert_eq!(form.to_string(), form.name());
        let all = form.params();
        assert_eq!(form.fitted().len() + form.fixed().len(), all.len());
        assert!(form.fixed().iter().all(|f| all.contains(f)));
    }
    let e = "stribek".parse::<Form>().unwrap_err().to_string();
    for form in crate::model::form::BUILT_IN {
        assert!(e.contains(form.name()), "{e}");
    }
}

#[test]
fn double_exponential_orders_its_terms() {
    // Data with the slow term listed first must come back with t1 < t2.
    let truth = [-2.0, -1.0, 0.2, -1.5, 0.02];
    let v = speeds(120, 0.002, 0.28);
    let f = synth(double_exponential::FORM, &truth, &v);
    let fit = fit_plain(double_exponential::FORM, &v, &f);
    assert!(fit.params["t1"] < fit.params["t2"]);
    assert!((fit.params["t1"] - 0.02).abs() < 1e-8 && (fit.params["a1"] + 1.5).abs() < 1e-8);
    assert!((fit.params["t2"] - 0.2).abs() < 1e-8 && (fit.params["a2"] + 1.0).abs() < 1e-8);
}

/// Speeds, forces and optional weights.
type Dataset = (Vec<f64>, Vec<f64>, Option<Vec<f64>>);

#[test]
fn awkward_data_give_results_or_errors_never_panics() {
    // Extreme scales, two distinct speeds, pure noise, a spike, wild
    // weights: every form must return Ok with finite parameters and
    // curve, or an error.
    let mut rng = Rng(42);
    let base = speeds(30, 0.0, 0.3);
    let noise: Vec<f64> = (0..30).map(|_| rng.gauss()).collect();
    let mut datasets: Vec<Dataset> = vec![
        (base.clone(), vec![0.0; 30], None),
        (base.clone(), noise.clone(), None),
        (
            base.iter().map(|v| v * 1e200).collect(),
            noise.iter().map(|f| f * 1e-200).collect(),
            None,
        ),
        (
            base.iter().map(|v| v * 1e-200).collect(),
            noise.iter().map(|f| f * 1e200).collect(),
            None,
        ),
        (
            (0..30).map(|i| (i % 2) as f64 * 0.1).collect(),
            noise.clone(),
            None,
        ),
        (
            base.clone(),
            (0..30).map(|i| if i == 0 { 100.0 } else { 1.0 }).collect(),
            None,
        ),
        (
            base.clone(),
            noise.clone(),
            Some(
                (0..30)
                    .map(|i| 10f64.powi(20 * (i % 3) - 20) * 1e-280)
                    .collect(),
            ),
        ),
    ];
    datasets.push((
        vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1e-300],
        vec![1.0; 7],
        None,
    ));
    for (v, f, w) in &datasets {
        for form in crate::model::form::BUILT_IN {
            let data = BranchData {
                speed: v,
                force: f,
                weight: w.as_deref(),
            };
            if let Ok(fit) = fit_branch(form, &data, &FitOptions::default()) {
                for (name, value) in &fit.params {
                    assert!(value.is_finite(), "{form} {name} = {value}");
                }
                for &s in v {
                    assert!(fit.eval(s).is_finite(), "{form} T({s})");
                }
                assert!(fit.rmse.is_finite());
            }
        }
    }
}

#[test]
fn max_iters_is_a_warning() {
    let v = speeds(100, 0.002, 0.28);
    let f = synth(double_exponential::FORM, &[-2.0, -1.5, 0.02, -1.0, 0.2], &v);
    let data = BranchData {
        speed: &v,
        force: &f,
        weight: None,
    };
    let options = FitOptions {
        max_iters: 0,
        start_iters: 0,
        ..FitOptions::default()
    };
    let fit = fit_branch(double_exponential::FORM, &data, &options).unwrap();
    assert_eq!(fit.iterations, 0);
    assert!(
        fit.warnings.iter().any(|w| w.contains("max_iters")),
        "{:?}",
        fit.warnings
    );
}
