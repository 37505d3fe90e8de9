//! The dynamic laws against their closed forms and an independent
//! integrator.

use super::*;
use crate::model::form::{coulomb, stribeck};

fn law(kind: Dynamic, elements: usize, params: &[f64], fc: f64) -> DynamicLaw {
    DynamicLaw {
        law: kind,
        elements,
        params: params.to_vec(),
        positive: coulomb::branch(fc),
        negative: coulomb::branch(-fc),
    }
}

/// A motion linear between the turning points `x` at speed `v`, sampled
/// every `dt`.
fn zigzag(turns: &[f64], v: f64, dt: f64) -> (Vec<f64>, Vec<f64>) {
    let (mut t, mut x) = (vec![0.0], vec![turns[0]]);
    for w in turns.windows(2) {
        let steps = ((w[1] - w[0]).abs() / (v * dt)).round().max(1.0) as usize;
        for k in 1..=steps {
            let t0 = *t.last().unwrap();
            t.push(t0 + (w[1] - w[0]).abs() / v / steps as f64);
            x.push(w[0] + (w[1] - w[0]) * k as f64 / steps as f64);
        }
    }
    (t, x)
}

#[test]
fn lugre_slides_at_its_steady_state_g_plus_sigma2_v() {
    // A Stribeck static curve and σ2 > 0: at a constant speed the force
    // settles at g(v) + σ2·v in either direction.
    let mut l = law(lugre::LAW, 1, &[1e5, 50.0, 3.0], 1.0);
    l.positive = stribeck::branch(1.5, 1.0, 0.01);
    l.negative = stribeck::branch(-1.4, -0.9, 0.02);
    for v in [0.003, 0.02, -0.005, -0.05] {
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 1e-3).collect();
        let x: Vec<f64> = t.iter().map(|t| v * t).collect();
        let f = *l.force_along(&t, &x, 0.0).last().unwrap();
        let g = if v > 0.0 {
            l.positive.value(v)
        } else {
            l.negative.value(-v)
        };
        let expected = g + 3.0 * v;
        assert!((f - expected).abs() < 1e-12, "v {v}: {f} vs {expected}");
        assert!((l.steady(v) - expected).abs() < 1e-15);
    }
}

#[test]
fn the_initial_slope_after_a_reversal_is_sigma0() {
    // From rest, the first 1e-9 m of travel: F/x → σ0 for LuGre (σ1 = 0)
    // and Dahl, to the first order in σ0·x/Fc (1e-4 here).
    for (kind, p) in [
        (lugre::LAW, vec![2e5, 0.0, 0.0]),
        (dahl::LAW, vec![2e5, 1.7]),
    ] {
        let l = law(kind, 1, &p, 2.0);
        let f = l.force_along(&[0.0, 1e-3], &[0.0, 1e-9], 0.0)[1];
        let slope = f / 1e-9;
        assert!((slope / 2e5 - 1.0).abs() < 2e-4, "{kind}: {slope}");
    }
}

#[test]
fn dahl_alpha_one_follows_its_closed_form_loop_and_energy() {
    // Between turning points ±A the steady loop of Dahl (α = 1) has the
    // top force Fc·tanh(κA), κ = σ0/Fc, and the dissipated energy per loop
    // 2·[2A·Fc − (Fc + Ft)(1 − e^(−2κA))/κ] (integrating the exponential
    // branches). Fine sampling makes the trapezoid rule's error ~1e-7.
    let (fc, sigma0, a) = (2.0, 4e4, 50e-6);
    let l = law(dahl::LAW, 1, &[sigma0, 1.0], fc);
    let mut turns = vec![0.0];
    turns.extend((0..15).map(|i| if i % 2 == 0 { a } else { -a }));
    let (t, x) = zigzag(&turns, 1e-4, 1e-4);
    let f = l.force_along(&t, &x, 0.0);
    let kappa = sigma0 / fc;
    let top = fc * (kappa * a).tanh();
    // The last turning point is a maximum.
    let last = *f.last().unwrap();
    assert!((last - top).abs() < 1e-9 * fc, "{last} vs {top}");
    // Closed form along the last rising branch, at every sample.
    let branch = 2 * (a / 1e-8).round() as usize;
    let start = x.len() - 1 - branch;
    for i in start..x.len() {
        let d = x[i] + a;
        let expected = fc - (fc + top) * (-kappa * d).exp();
        assert!(
            (f[i] - expected).abs() < 1e-9 * fc,
            "{i}: {} vs {expected}",
            f[i]
        );
    }
    // Energy over the last full loop (samples of the last two branches).
    let loop_start = x.len() - 1 - 2 * branch;
    let work: f64 = (loop_start..x.len() - 1)
        .map(|i| 0.5 * (f[i] + f[i + 1]) * (x[i + 1] - x[i]))
        .sum();
    let e = (-2.0 * kappa * a).exp();
    let expected = 2.0 * (2.0 * a * fc - (fc + top) * (1.0 - e) / kappa);
    assert!((work / expected - 1.0).abs() < 1e-5, "{work} vs {expected}");
}

#[test]
fn dahl_power_law_matches_its_ode_by_an_independent_integrator() {
    // α = 0.5 and α = 2: the closed form against RK4 in the travel.
    for alpha in [0.5, 2.0] {
        let (fc, sigma0) = (1.0, 1e4);
        let l = law(dahl::LAW, 1, &[sigma0, alpha], fc);
        let d = 3e-4;
        let f = l.force_along(&[0.0, 1.0], &[0.0, d], -0.3)[1];
        let rhs = |f: f64| {
            let u: f64 = 1.0 - f / fc;
            sigma0 * u.abs().powf(alpha) * u.signum()
        };
        let (mut y, n) = (-0.3, 200_000);
        let h = d / n as f64;
        for _ in 0..n {
            let k1 = rhs(y);
            let k2 = rhs(y + 0.5 * h * k1);
            let k3 = rhs(y + 0.5 * h * k2);
            let k4 = rhs(y + h * k3);
            y += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        assert!((f - y).abs() < 1e-9, "α {alpha}: {f} vs {y}");
    }
}

#[test]
fn lugre_matches_an_independent_integrator_with_damping() {
    // A zigzag at 1 mm/s with σ1 > 0: the exact steps against RK4 with
    // 1000 substeps per sample on the same piecewise-linear motion.
    let p = [1e5, 300.0, 0.0];
    let l = law(lugre::LAW, 1, &p, 1.2);
    let (t, x) = zigzag(&[0.0, 40e-6, -30e-6, 10e-6], 1e-3, 2e-4);
    let f = l.force_along(&t, &x, 0.0);
    let mut z: f64 = 0.0;
    for i in 1..t.len() {
        let dt = t[i] - t[i - 1];
        let v = (x[i] - x[i - 1]) / dt;
        let zdot = |z: f64| v - p[0] * v.abs() * z / 1.2;
        let h = dt / 1000.0;
        for _ in 0..1000 {
            let k1 = zdot(z);
            let k2 = zdot(z + 0.5 * h * k1);
            let k3 = zdot(z + 0.5 * h * k2);
            let k4 = zdot(z + h * k3);
            z += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        let expected = p[0] * z + p[1] * zdot(z);
        assert!(
            (f[i] - expected).abs() < 1e-9,
            "{i}: {} vs {expected}",
            f[i]
        );
    }
}

#[test]
fn gms_of_one_stiff_element_is_a_maxwell_element_with_a_slip_force() {
    // C → ∞: the element's force is clamp(F + k·Δx, ±s), whatever the
    // sampling (switches inside an interval are timed exactly).
    let (k, s) = (3e4, 0.8);
    let l = law(gms::LAW, 1, &[k, 1e15, 0.0], s);
    let (t, x) = zigzag(&[0.0, 50e-6, 20e-6, 45e-6, -60e-6, 0.0], 2e-4, 3e-3);
    let f = l.force_along(&t, &x, 0.0);
    let mut m = 0.0f64;
    for i in 1..x.len() {
        m = (m + k * (x[i] - x[i - 1])).clamp(-s, s);
        assert!((f[i] - m).abs() < 1e-9, "{i}: {} vs {m}", f[i]);
    }
}

#[test]
fn gms_elements_remember_their_own_reversals() {
    // Two elements of very different stiffness: after a small reversal
    // inside a large loop the soft element is still stuck where the stiff
    // one slips. The force is the sum of two clamped springs (C → ∞),
    // each with its own memory.
    let (k1, k2, s) = (1e5, 5e3, 1.0);
    let l = law(gms::LAW, 2, &[k1, k2, 1e15, 0.0], s);
    let (t, x) = zigzag(&[0.0, 200e-6, 180e-6, 210e-6, -10e-6], 1e-4, 1e-3);
    let f = l.force_along(&t, &x, 0.0);
    let (mut a, mut b) = (0.0f64, 0.0f64);
    for i in 1..x.len() {
        let dx = x[i] - x[i - 1];
        a = (a + k1 * dx).clamp(-s / 2.0, s / 2.0);
        b = (b + k2 * dx).clamp(-s / 2.0, s / 2.0);
        assert!((f[i] - a - b).abs() < 1e-9, "{i}");
    }
}

#[test]
fn refining_the_samples_of_a_linear_motion_changes_nothing() {
    // Each interval is solved exactly, so splitting it in ten gives the
    // same forces at the common samples (to rounding), for every law and
    // a finite GMS slip rate.
    let laws = [
        law(dahl::LAW, 1, &[4e4, 0.6], 1.0),
        law(lugre::LAW, 1, &[4e4, 20.0, 0.5], 1.0),
        law(gms::LAW, 3, &[8e4, 2e4, 5e3, 40.0, 0.5], 1.0),
    ];
    let (tc, xc) = zigzag(&[0.0, 80e-6, -40e-6, 60e-6], 5e-4, 4e-3);
    let (tf, xf) = zigzag(&[0.0, 80e-6, -40e-6, 60e-6], 5e-4, 4e-4);
    assert_eq!((tf.len() - 1), 10 * (tc.len() - 1));
    for l in &laws {
        let fc = l.force_along(&tc, &xc, 0.0);
        let ff = l.force_along(&tf, &xf, 0.0);
        for i in 0..tc.len() {
            assert!((fc[i] - ff[10 * i]).abs() < 1e-9, "{}: {i}", l.law);
        }
    }
}

#[test]
fn a_bristle_time_constant_of_a_nanosecond_needs_no_small_step() {
    // σ0 = 1e8 N/m at 1 m/s over a 1 N curve: a relaxation time of 1e-8 s,
    // sampled at 1 ms. The force is finite and at the steady state.
    let l = law(lugre::LAW, 1, &[1e8, 1e4, 0.0], 1.0);
    let t: Vec<f64> = (0..10).map(|i| i as f64 * 1e-3).collect();
    let x: Vec<f64> = t.iter().map(|t| t * 1.0).collect();
    let f = l.force_along(&t, &x, 0.0);
    assert!(f.iter().all(|v| v.is_finite()));
    assert!((f[9] - 1.0).abs() < 1e-12);
}

#[test]
fn names_parse_and_bad_parameters_are_refused_by_name() {
    for kind in BUILT_IN {
        assert_eq!(kind.name().parse::<Dynamic>().unwrap(), kind);
        let json = serde_json::to_string(&kind).unwrap();
        assert_eq!(serde_json::from_str::<Dynamic>(&json).unwrap(), kind);
        let n = kind.default_elements();
        assert_eq!(kind.def().state_names(n).len(), kind.def().states(n));
    }
    let e = "lugree".parse::<Dynamic>().unwrap_err().to_string();
    assert!(e.contains("`lugre`") && e.contains("`gms`"), "{e}");
    let bad = law(lugre::LAW, 1, &[-1.0, 0.0, 0.0], 1.0);
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("lugre.sigma0"), "{e}");
    let few = law(gms::LAW, 2, &[1.0, 1.0, 0.0], 1.0);
    assert!(few
        .validate()
        .unwrap_err()
        .to_string()
        .contains("gms.params"));
    assert!(gms::LAW.check_elements(9).is_err() && lugre::LAW.check_elements(2).is_err());
    let mut upside = law(dahl::LAW, 1, &[1.0, 1.0], 1.0);
    upside.negative = coulomb::branch(1.0);
    assert!(upside.validate().is_err());
}

#[test]
fn an_infinite_slip_rate_is_the_maxwell_slip_limit_even_when_a_switch_ends_a_step() {
    // One element reaching its slip force exactly at the end of a step
    // (τ = Δt, no time left to relax): the force is the slip force, not
    // NaN (∞·0).
    let l = law(gms::LAW, 1, &[1e4, f64::INFINITY, 0.0], 1.0);
    let f = l.force_along(&[0.0, 1.0, 2.0], &[0.0, 1e-4, 2e-4], 0.0);
    assert_eq!(f, vec![0.0, 1.0, 1.0]);
}

#[test]
fn right_after_a_reversal_from_sliding_the_slope_is_twice_sigma0() {
    // LuGre and Dahl (α = 1) at −Fc moving positively: dF/dx = 2·σ0.
    for (kind, p) in [
        (lugre::LAW, vec![2e5, 0.0, 0.0]),
        (dahl::LAW, vec![2e5, 1.0]),
    ] {
        let l = law(kind, 1, &p, 2.0);
        let f = l.force_along(&[0.0, 1e-3], &[0.0, 1e-9], -2.0);
        let slope = (f[1] + 2.0) / 1e-9;
        assert!((slope / 4e5 - 1.0).abs() < 2e-4, "{kind}: {slope}");
    }
}

#[test]
fn lugre_rates_have_their_derivatives_and_the_others_are_not_smooth() {
    // ∂/∂v and ∂/∂z of dz/dt and F against central differences, on a
    // Stribeck curve (dg/dv ≠ 0), in both directions.
    let mut l = law(lugre::LAW, 1, &[1e5, 50.0, 3.0], 1.0);
    l.positive = stribeck::branch(1.5, 1.0, 0.01);
    l.negative = stribeck::branch(-1.4, -0.9, 0.02);
    for (v, z) in [(0.004, 3e-6), (-0.007, -1e-5), (0.02, -8e-6)] {
        let r = l.rates(v, z).unwrap();
        let (hv, hz) = (1e-7, 1e-11);
        let d = |a: Rates, b: Rates, h: f64| {
            (
                (b.rate - a.rate) / (2.0 * h),
                (b.force - a.force) / (2.0 * h),
            )
        };
        let (rv, fv) = d(l.rates(v - hv, z).unwrap(), l.rates(v + hv, z).unwrap(), hv);
        let (rz, fz) = d(l.rates(v, z - hz).unwrap(), l.rates(v, z + hz).unwrap(), hz);
        for (exact, fd) in [
            (r.rate_dv, rv),
            (r.force_dv, fv),
            (r.rate_dz, rz),
            (r.force_dz, fz),
        ] {
            assert!(
                (exact - fd).abs() <= 1e-6 * exact.abs().max(1.0),
                "{exact} vs {fd}"
            );
        }
    }
    assert!(l.is_smooth());
    assert!(!law(dahl::LAW, 1, &[1e5, 1.0], 1.0).is_smooth());
    assert!(!law(gms::LAW, 1, &[1e5, f64::INFINITY, 0.0], 1.0).is_smooth());
}
