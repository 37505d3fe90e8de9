//! Total-variation denoising against closed forms, its own optimality
//! conditions and SciPy's bounded-variable least squares
//! (`fixtures/scipy/tv/denoise.json`, `tools/gen_tv_fixtures.py`).

use super::*;

/// Seeded white noise of unit variance (Box–Muller over a 64-bit LCG).
fn noise(n: usize, seed: u64) -> Vec<f64> {
    let mut state = seed;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let (a, b) = (uniform(), uniform());
            (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        })
        .collect()
}

/// A continuous piecewise-linear signal: `slopes[k]` between the kinks.
fn kinked(n: usize, kinks: &[usize], slopes: &[f64]) -> Vec<f64> {
    let mut x = vec![0.0; n];
    let mut piece = 0;
    for i in 1..n {
        if piece < kinks.len() && i > kinks[piece] {
            piece += 1;
        }
        x[i] = x[i - 1] + slopes[piece];
    }
    x
}

fn lx_of(x: &[f64]) -> Vec<f64> {
    let mut lx = vec![0.0; x.len() - 2];
    apply_l(x, &mut lx);
    lx
}

/// Dense Gaussian elimination with partial pivoting: the oracle for the
/// closed forms (independent of the band solver).
fn dense_solve(mut a: Vec<Vec<f64>>, mut r: Vec<f64>) -> Vec<f64> {
    let m = r.len();
    for c in 0..m {
        let p = (c..m)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .expect("a row");
        a.swap(c, p);
        r.swap(c, p);
        let pivot = a[c].clone();
        for i in c + 1..m {
            let f = a[i][c] / pivot[c];
            for (aij, pj) in a[i][c..].iter_mut().zip(&pivot[c..]) {
                *aij -= f * pj;
            }
            r[i] -= f * r[c];
        }
    }
    let mut y = vec![0.0; m];
    for i in (0..m).rev() {
        let s: f64 = (i + 1..m).map(|j| a[i][j] * y[j]).sum();
        y[i] = (r[i] - s) / a[i][i];
    }
    y
}

/// λ_max = ‖(L·Lᵀ)⁻¹L·d‖∞ by a dense solve.
fn lambda_max(d: &[f64]) -> f64 {
    let m = d.len() - 2;
    let q: Vec<Vec<f64>> = (0..m)
        .map(|i| (0..m).map(|j| q_entry(i.abs_diff(j))).collect())
        .collect();
    dense_solve(q, lx_of(d))
        .iter()
        .fold(0.0, |a: f64, v| a.max(v.abs()))
}

#[test]
fn a_kinked_signal_in_small_noise_comes_back_with_its_kinks() {
    // Kinks at 200, 450 and 700 of bends 0.02 per sample; noise σ = 0.01.
    // λ from the rule of `lambda_for_noise` over 400 samples, longer than
    // the pieces (250 samples), so that noise alone breaks none of them
    // (over 100 samples, a noise kink shows at sample 62); the bends (a
    // change of slope 0.02, i.e. (L·x) = 0.005, summed over a piece of 250
    // samples a departure of 5 from the line against noise 0.01) stand out.
    let n = 1000;
    let kinks = [200, 450, 700];
    let clean = kinked(n, &kinks, &[0.01, -0.01, 0.01, 0.03]);
    let e = noise(n, 7);
    let d: Vec<f64> = clean.iter().zip(&e).map(|(c, e)| c + 0.01 * e).collect();
    let lambda = lambda_for_noise(0.01, 400.0);
    let r = denoise(&d, &TvSettings::new(lambda)).expect("converges");
    assert!(r.relative_gap <= 1e-9, "{}", r.relative_gap);
    let lx = lx_of(&r.x);
    let bend = 0.005;
    // L·x is a handful of nonzero values: the bends, and noise kinks
    // below 2 % of a bend each (the largest found is 0.9 %), 5 % in all;
    // near each kink the bend is found within a few samples.
    let near = |i: usize| kinks.iter().any(|&k| i + 1 + 8 >= k && i < k + 8);
    let mut elsewhere = 0.0;
    for (i, l) in lx.iter().enumerate() {
        if !near(i) {
            assert!(
                l.abs() < 0.02 * bend,
                "L·x[{i}] = {l:e} away from the kinks"
            );
            elsewhere += l.abs();
        }
    }
    assert!(
        elsewhere < 0.05 * bend,
        "Σ|L·x| away from the kinks: {elsewhere:e}"
    );
    let nonzero = lx.iter().filter(|l| l.abs() > 1e-12).count();
    assert!(nonzero < 20, "{nonzero} kinks");
    // Slopes 0.01, −0.01, 0.01, 0.03: bends of (L·x) = −0.005, 0.005, 0.005.
    for (&k, sign) in kinks.iter().zip([-1.0, 1.0, 1.0]) {
        let total: f64 = lx[k - 9..k + 7].iter().sum();
        assert!(
            (total - sign * bend).abs() < 0.05 * bend,
            "bend at {k}: {total:e}"
        );
    }
    // The fit is closer to the clean signal than the data are.
    let rms = |a: &[f64]| (a.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    let err: Vec<f64> = r.x.iter().zip(&clean).map(|(x, c)| x - c).collect();
    assert!(rms(&err) < 0.3 * 0.01, "rms error {}", rms(&err));
}

#[test]
fn lambda_to_zero_returns_the_data() {
    let d: Vec<f64> = noise(200, 3).iter().map(|v| 5.0 + v).collect();
    let r = denoise(&d, &TvSettings::new(0.0)).expect("λ = 0");
    assert_eq!(r.x, d);
    assert_eq!(r.duality_gap, 0.0);
    // ‖x − d‖ ≤ ‖Lᵀz‖ ≤ ‖Lᵀ‖·√m·λ = √m·λ, so λ = 1e-9 moves no sample
    // by more than ~1.5e-8.
    let r = denoise(&d, &TvSettings::new(1e-9)).expect("small λ");
    for (x, d) in r.x.iter().zip(&d) {
        assert!((x - d).abs() < 1.5e-8, "{x} vs {d}");
    }
    assert!(r.x != d, "a positive λ moves the samples");
}

#[test]
fn above_lambda_max_the_solution_is_the_least_squares_line() {
    let n = 80;
    let e = noise(n, 11);
    let d: Vec<f64> = (0..n).map(|i| 2.0 - 0.03 * i as f64 + 0.5 * e[i]).collect();
    let lmax = lambda_max(&d);
    // The least-squares line by its 2×2 normal equations.
    let (s1, st, stt) = (
        n as f64,
        (0..n).map(|i| i as f64).sum::<f64>(),
        (0..n).map(|i| (i * i) as f64).sum::<f64>(),
    );
    let (sd, std_) = (
        d.iter().sum::<f64>(),
        d.iter().enumerate().map(|(i, v)| i as f64 * v).sum::<f64>(),
    );
    let ab = dense_solve(vec![vec![s1, st], vec![st, stt]], vec![sd, std_]);
    let r = denoise(&d, &TvSettings::new(1.0001 * lmax)).expect("converges");
    for (i, x) in r.x.iter().enumerate() {
        let line = ab[0] + ab[1] * i as f64;
        assert!((x - line).abs() < 1e-12, "x[{i}] = {x} vs line {line}");
    }
    // Just below λ_max the solution has a kink: λ_max is sharp.
    let r = denoise(&d, &TvSettings::new(0.98 * lmax)).expect("converges");
    let bent = lx_of(&r.x).iter().fold(0.0, |a: f64, v| a.max(v.abs()));
    assert!(bent > 1e-6, "max |L·x| = {bent:e} below λ_max");
}

/// The optimality conditions at the returned point: x = d − Lᵀz,
/// |zᵢ| ≤ λ, zᵢ = λ·sign((L·x)ᵢ) where (L·x)ᵢ ≠ 0.
fn assert_kkt(d: &[f64], lambda: f64, r: &TvDenoised) {
    let n = d.len();
    let mut ltz = vec![0.0; n];
    apply_lt(&r.dual, &mut ltz);
    let scale = d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for i in 0..n {
        assert!(
            (r.x[i] - (d[i] - ltz[i])).abs() <= 1e-12 * scale,
            "x = d − Lᵀz at {i}"
        );
    }
    let lx = lx_of(&r.x);
    let mut moving = 0;
    for (i, (l, z)) in lx.iter().zip(&r.dual).enumerate() {
        assert!(z.abs() <= lambda, "|z[{i}]| = {} > λ", z.abs());
        // (L·x)ᵢ ≠ 0 beyond the rounding of evaluating L·x.
        if l.abs() > 1e-12 * scale {
            moving += 1;
            let want = lambda * l.signum();
            assert!(
                (z - want).abs() <= 1e-9 * lambda,
                "z[{i}] = {z} vs {want}, L·x {l:e}"
            );
        }
    }
    assert!(moving > 0, "some kinks");
}

#[test]
fn the_optimality_conditions_hold_to_1e_minus_9() {
    for (seed, n, lambda) in [(1, 500, 0.5), (2, 2000, 5.0), (3, 50, 0.05)] {
        // A random walk: kinks everywhere at small λ, few at large.
        let e = noise(n, seed);
        let d: Vec<f64> = e
            .iter()
            .scan(0.0, |s, v| {
                *s += v;
                Some(*s)
            })
            .collect();
        let r = denoise(&d, &TvSettings::new(lambda)).expect("converges");
        assert!(r.relative_gap <= 1e-9, "gap {}", r.relative_gap);
        assert_kkt(&d, lambda, &r);
    }
}

#[test]
fn the_gap_is_the_difference_of_the_objectives() {
    // P(x) − D(z) with D(z) = ½‖d‖² − ½‖d − Lᵀz‖², evaluated naively on a
    // loose solve (large gap, so cancellation does not hide it).
    let d: Vec<f64> = noise(300, 5).iter().map(|v| 0.1 * v).collect();
    let settings = TvSettings {
        gap_tolerance: 1e-2,
        ..TvSettings::new(0.2)
    };
    let r = denoise(&d, &settings).expect("converges");
    let mut ltz = vec![0.0; d.len()];
    apply_lt(&r.dual, &mut ltz);
    let dd: f64 = d.iter().map(|v| v * v).sum();
    let res: f64 = d.iter().zip(&ltz).map(|(d, l)| (d - l) * (d - l)).sum();
    let dual = 0.5 * dd - 0.5 * res;
    let primal = 0.5 * ltz.iter().map(|v| v * v).sum::<f64>()
        + 0.2 * lx_of(&r.x).iter().map(|v| v.abs()).sum::<f64>();
    assert!((r.objective - primal).abs() <= 1e-12 * primal);
    assert!(
        (r.duality_gap - (primal - dual)).abs() <= 1e-12 * dd,
        "{} vs {}",
        r.duality_gap,
        primal - dual
    );
    assert!(r.relative_gap <= 1e-2);
}

#[test]
fn scipy_bvls_reference_solutions_are_matched() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/scipy/tv/denoise.json");
    let text = std::fs::read_to_string(&path).expect("the fixture");
    let v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    let floats = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .expect("array")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect()
    };
    let mut checked = 0;
    for case in v["cases"].as_array().expect("cases") {
        let d = floats(&case["d"]);
        for s in case["solutions"].as_array().expect("solutions") {
            let lambda = s["lam"].as_f64().expect("λ");
            let x_ref = floats(&s["x"]);
            let gap_ref = s["gap"].as_f64().expect("gap");
            let r = denoise(&d, &TvSettings::new(lambda)).expect("converges");
            // P is 1-strongly convex in x, so P(x) − P(x*) ≥ ½‖x − x*‖²
            // and each solution is within √(2·gap) of the optimum: the
            // distance between them is at most the sum, plus the rounding
            // of the gaps themselves (1e-12 of the data's scale per sample).
            let dist = x_ref
                .iter()
                .zip(&r.x)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt();
            let scale = d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let bound = (2.0 * r.duality_gap).sqrt()
                + (2.0 * gap_ref.max(0.0)).sqrt()
                + 1e-12 * scale * (d.len() as f64).sqrt();
            assert!(
                dist <= bound,
                "{} λ {lambda}: ‖x − x_scipy‖ = {dist:e} > {bound:e}",
                case["name"]
            );
            let p_ref = s["objective"].as_f64().expect("objective");
            assert!(
                (r.objective - p_ref).abs() <= 1e-9 * p_ref,
                "{} λ {lambda}: objective {} vs {p_ref}",
                case["name"],
                r.objective
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 8);
}

#[test]
fn bad_input_is_refused_naming_the_field() {
    let d = vec![1.0, 2.0, 4.0, 3.0];
    let field = |s: TvSettings| match denoise(&d, &s) {
        Err(TvError::InvalidSetting { field, .. }) => field,
        other => panic!("{other:?}"),
    };
    assert_eq!(field(TvSettings::new(-1.0)), "lambda");
    assert_eq!(field(TvSettings::new(f64::NAN)), "lambda");
    assert_eq!(field(TvSettings::new(f64::INFINITY)), "lambda");
    assert_eq!(
        field(TvSettings {
            gap_tolerance: 0.0,
            ..TvSettings::new(1.0)
        }),
        "gap_tolerance"
    );
    assert_eq!(
        field(TvSettings {
            gap_tolerance: f64::NAN,
            ..TvSettings::new(1.0)
        }),
        "gap_tolerance"
    );
    assert_eq!(
        field(TvSettings {
            max_iters: 0,
            ..TvSettings::new(1.0)
        }),
        "max_iters"
    );
    assert_eq!(
        denoise(&d[..2], &TvSettings::new(1.0)),
        Err(TvError::TooShort { samples: 2 })
    );
    let mut bad = d.clone();
    bad[2] = f64::NAN;
    assert!(matches!(
        denoise(&bad, &TvSettings::new(1.0)),
        Err(TvError::NonFiniteSample { index: 2, .. })
    ));
    // Three samples: one second difference, solved exactly.
    let r = denoise(&d[..3], &TvSettings::new(0.1)).expect("three samples");
    assert!(r.relative_gap <= 1e-9);
}

#[test]
fn an_unconverged_run_is_an_error() {
    let d: Vec<f64> = noise(500, 9)
        .iter()
        .scan(0.0, |s, v| {
            *s += v;
            Some(*s)
        })
        .collect();
    let settings = TvSettings {
        max_iters: 2,
        ..TvSettings::new(1.0)
    };
    match denoise(&d, &settings) {
        Err(TvError::NotConverged {
            iterations: 2,
            relative_gap,
            ..
        }) => assert!(relative_gap > 1e-9),
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_noise_level_of_white_noise_is_its_sigma() {
    // 20 000 samples: the MAD's relative standard error is ~1.1 %, so 5 %.
    let n = 20_000;
    let d: Vec<f64> = noise(n, 13)
        .iter()
        .enumerate()
        .map(|(i, v)| 0.3 * v + 1e-3 * i as f64)
        .collect();
    let s = noise_level(&d).expect("enough samples");
    assert!((s / 0.3 - 1.0).abs() < 0.05, "{s}");
    assert_eq!(noise_level(&d[..2]), None);
}
