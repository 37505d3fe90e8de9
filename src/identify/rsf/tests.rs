use super::*;
use crate::simulate::rsf::run;

/// Deterministic Gaussian noise (SplitMix64 and Box–Muller).
fn noise(seed: u64, n: usize, sigma: f64) -> Vec<f64> {
    let mut s = seed;
    let mut next = || {
        s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let (u, v) = (next().max(1e-300), next());
            sigma * (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
        })
        .collect()
}

fn truth(evolution: Evolution) -> RateState {
    RateState {
        mu0: 0.6,
        a: 0.008,
        v0_m_per_s: 1e-6,
        states: vec![StateParams {
            b: 0.011,
            dc_m: 20e-6,
        }],
        evolution,
        regularised: false,
    }
}

/// A velocity-step twin: 1 → 10 µm/s after 50 µm, 400 µm after, 800
/// samples, noise σ on μ, stiffness k/N.
fn twin(
    law: &RateState,
    k: f64,
    sigma: f64,
    seed: u64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>, Protocol) {
    let p = Protocol::velocity_step(1e-6, 50e-6, 10e-6, 400e-6);
    let dt = p.duration_s() / 799.0;
    let r = run(
        law,
        &Slider::QuasiStatic { stiffness_per_m: k },
        &p,
        dt,
        &RunSettings::default(),
    )
    .unwrap();
    let e = noise(seed, r.mu.len(), sigma);
    let mu = r.mu.iter().zip(&e).map(|(m, e)| m + e).collect();
    (r.t_s, r.load_point_m, mu, p)
}

#[test]
fn the_step_is_found_in_the_load_point_displacement() {
    let (t, x, _, p) = twin(&truth(Evolution::Ageing), 1e3, 0.0, 1);
    let found = find_step(&t, &x).unwrap();
    assert!((found.segments[0].1 / 1e-6 - 1.0).abs() < 1e-3, "{found:?}");
    assert!((found.segments[1].1 / 10e-6 - 1.0).abs() < 1e-3);
    // The breakpoint within one sample of the truth.
    let dt = t[1] - t[0];
    assert!((found.segments[0].0 - p.segments[0].0).abs() <= dt);
    let flat: Vec<f64> = t.iter().map(|t| 1e-6 * t).collect();
    assert!(matches!(find_step(&t, &flat), Err(InvertError::NoStep(_))));
}

#[test]
fn a_noise_free_step_is_inverted_exactly() {
    for e in [Evolution::Ageing, Evolution::Slip] {
        let law = truth(e);
        let k = 1e3;
        let (t, x, mu, p) = twin(&law, k, 0.0, 1);
        let data = StepData {
            t_s: &t,
            load_point_m: &x,
            mu: &mu,
        };
        let options = InvertOptions {
            evolution: e,
            ..InvertOptions::default()
        };
        let fit = invert(&data, Some(&p), &options).unwrap();
        // The simulations agree to ~1e-11: the parameters to ~1e-6.
        for (name, want) in [
            ("a", 0.008),
            ("b1", 0.011),
            ("dc1_m", 20e-6),
            ("stiffness_per_m", k),
        ] {
            let got = fit.params[name].value;
            assert!(
                (got / want - 1.0).abs() < 1e-5,
                "{e:?} {name}: {got} against {want}"
            );
        }
        assert!(fit.converged, "{:?}", fit.warnings);
        assert!(fit.rmse < 1e-9, "{}", fit.rmse);
    }
}

/// The twin test: with noise, a and b within 3 %, Dc within 5 %,
/// and the standard errors covering the truth (within 2 standard errors,
/// 95 % for a Gaussian estimate) in at least 17 of 20 seeds.
#[test]
fn noisy_twins_recover_the_law_and_their_errors_cover_the_truth() {
    let law = truth(Evolution::Ageing);
    let k = 1e3;
    let sigma = 2e-4;
    let mut covered = BTreeMap::<&str, usize>::new();
    for seed in 0..20u64 {
        let (t, x, mu, _) = twin(&law, k, sigma, 100 + seed);
        let data = StepData {
            t_s: &t,
            load_point_m: &x,
            mu: &mu,
        };
        // The protocol found in the data, the stiffness fitted.
        let fit = invert(&data, None, &InvertOptions::default()).unwrap();
        assert!(fit.converged, "seed {seed}: {:?}", fit.warnings);
        for (name, want, tol) in [
            ("a", 0.008, 0.03),
            ("b1", 0.011, 0.03),
            ("dc1_m", 20e-6, 0.05),
        ] {
            let f = fit.params[name];
            assert!(
                (f.value / want - 1.0).abs() < tol,
                "seed {seed} {name}: {} ± {} against {want}",
                f.value,
                f.stderr
            );
            if (f.value - want).abs() <= 2.0 * f.stderr {
                *covered.entry(name).or_default() += 1;
            }
        }
        // White noise: no warning about correlated residuals.
        assert!(
            fit.residual_lag1_correlation.abs() < 0.2,
            "{}",
            fit.residual_lag1_correlation
        );
        assert!(fit.warnings.is_empty(), "{:?}", fit.warnings);
        // χ² with the true σ is n − p on average, within a few √(2n).
        let chi = fit.rmse.powi(2) * fit.n as f64 / (sigma * sigma);
        assert!(
            (chi - fit.dof as f64).abs() < 5.0 * (2.0 * fit.n as f64).sqrt(),
            "χ² {chi}"
        );
    }
    for (name, c) in &covered {
        assert!(
            *c >= 17,
            "{name}: the truth within 2 standard errors in {c} of 20 seeds"
        );
    }
}

#[test]
fn two_state_variables_and_a_detrend_are_recovered() {
    let mut law = truth(Evolution::Ageing);
    law.states = vec![
        StateParams {
            b: 0.007,
            dc_m: 5e-6,
        },
        StateParams {
            b: 0.005,
            dc_m: 80e-6,
        },
    ];
    let k = 2e3;
    let (t, x, mu, p) = twin(&law, k, 0.0, 1);
    // A linear trend in displacement (wear, gouge thickening).
    let c = 20.0;
    let mu: Vec<f64> = mu
        .iter()
        .zip(&x)
        .map(|(m, xl)| m + c * (xl - x[0]))
        .collect();
    let data = StepData {
        t_s: &t,
        load_point_m: &x,
        mu: &mu,
    };
    let options = InvertOptions {
        states: 2,
        stiffness_per_m: Some(k),
        detrend: true,
        ..InvertOptions::default()
    };
    let fit = invert(&data, Some(&p), &options).unwrap();
    for (name, want) in [
        ("a", 0.008),
        ("b1", 0.007),
        ("dc1_m", 5e-6),
        ("b2", 0.005),
        ("dc2_m", 80e-6),
        ("detrend_per_m", c),
    ] {
        let got = fit.params[name].value;
        assert!(
            (got / want - 1.0).abs() < 1e-3,
            "{name}: {got} against {want}"
        );
    }
}

#[test]
fn bad_records_are_named() {
    let t = vec![0.0, 1.0, 1.0];
    let data = StepData {
        t_s: &t,
        load_point_m: &[0.0, 1.0, 2.0],
        mu: &[0.6, 0.6, 0.6],
    };
    let e = invert(&data, None, &InvertOptions::default()).unwrap_err();
    assert_eq!(
        e,
        InvertError::Times {
            index: 2,
            value: 1.0
        }
    );
    let data = StepData {
        t_s: &[0.0, 1.0],
        load_point_m: &[0.0],
        mu: &[0.6, 0.6],
    };
    assert!(matches!(
        invert(&data, None, &InvertOptions::default()),
        Err(InvertError::Length {
            what: "load point",
            ..
        })
    ));
}

#[test]
fn a_slide_hold_slide_series_is_inverted_with_its_protocol() {
    // Holds of 10, 100 and 1000 s between slides of 100 µm at 1 µm/s: the
    // healing on reloading carries b and Dc; the protocol is given.
    let law = truth(Evolution::Ageing);
    let k = 2e3;
    let p = Protocol::slide_hold_slide(1e-6, 100e-6, &[10.0, 100.0, 1000.0]);
    let r = run(
        &law,
        &Slider::QuasiStatic { stiffness_per_m: k },
        &p,
        0.5,
        &RunSettings::default(),
    )
    .unwrap();
    let e = noise(7, r.mu.len(), 1e-4);
    let mu: Vec<f64> = r.mu.iter().zip(&e).map(|(m, e)| m + e).collect();
    let data = StepData {
        t_s: &r.t_s,
        load_point_m: &r.load_point_m,
        mu: &mu,
    };
    let fit = invert(&data, Some(&p), &InvertOptions::default()).unwrap();
    assert!(fit.converged, "{:?}", fit.warnings);
    for (name, want) in [
        ("a", 0.008),
        ("b1", 0.011),
        ("dc1_m", 20e-6),
        ("stiffness_per_m", k),
    ] {
        let f = fit.params[name];
        // Within 3 standard errors and 3 % (σ = 1e-4 on ~2 900 samples).
        assert!(
            (f.value - want).abs() < 3.0 * f.stderr && (f.value / want - 1.0).abs() < 0.03,
            "{name}: {} ± {} against {want}",
            f.value,
            f.stderr
        );
    }
}
