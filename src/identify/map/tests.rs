use super::*;
use crate::acquire::emulate::Noise;
use crate::identify::FormChoice;
use crate::model::form::stribeck;

/// Steady points on T(v) = td + (ts − td)·exp(−v/vs) at `speeds`, each
/// with Gaussian noise of standard deviation `se` (its stated error): the
/// shaped curve at δ = 1.
fn points(speeds: &[f64], se: f64, seed: u64) -> Vec<SteadyPoint> {
    shaped_points(speeds, 1.0, se, seed)
}

fn stribeck_options() -> IdentifyOptions {
    IdentifyOptions {
        positive: FormChoice::Form(stribeck::FORM),
        negative: FormChoice::Form(stribeck::FORM),
        ..IdentifyOptions::default()
    }
}

const SPEEDS: [f64; 8] = [1e-3, 2e-3, 4e-3, 8e-3, 0.016, 0.032, 0.064, 0.128];

#[test]
fn a_map_of_eight_speeds_recovers_its_stribeck_curve() {
    // With 0.2 % noise on each point the parameters come back within 3 of
    // their standard errors, and those errors are small (vs to ~5 %).
    let (positive, negative, notes) = fit(&points(&SPEEDS, 0.004, 3), &stribeck_options()).unwrap();
    assert!(negative.is_none() && notes.is_empty(), "{notes:?}");
    let b = positive.unwrap();
    for (name, truth) in [("ts", 2.0), ("td", 1.2), ("vs", 0.01)] {
        let (p, se) = (b.params[name], b.stderr[name].unwrap());
        assert!(
            (p - truth).abs() <= 3.0 * se,
            "{name} {p} ± {se}, truth {truth}"
        );
        assert!(se < 0.06 * truth, "{name} ± {se}");
    }
    assert!(
        b.warnings[0].contains("8 steady points"),
        "{:?}",
        b.warnings
    );
}

#[test]
fn map_errors_cover_the_truth_in_most_seeds() {
    // 20 maps of 8 points: every parameter within 2 standard errors in
    // at least 17 (each covers 95 % for a correct error; all three at
    // once, correlated, at least ~88 %).
    let inside = (0..20)
        .filter(|&seed| {
            let (b, _, _) = fit(&points(&SPEEDS, 0.004, 50 + seed), &stribeck_options()).unwrap();
            let b = b.unwrap();
            [("ts", 2.0), ("td", 1.2), ("vs", 0.01)]
                .iter()
                .all(|(k, t)| (b.params[*k] - t).abs() <= 2.0 * b.stderr[*k].unwrap())
        })
        .count();
    assert!(inside >= 17, "{inside} of 20");
}

#[test]
fn negative_speeds_make_the_negative_branch() {
    let mut p = points(&SPEEDS, 0.004, 9);
    for q in &mut p {
        q.speed_m_per_s = -q.speed_m_per_s;
        q.friction = -q.friction;
    }
    let (positive, negative, _) = fit(&p, &stribeck_options()).unwrap();
    assert!(positive.is_none());
    let b = negative.unwrap();
    assert!((b.params["ts"] + 2.0).abs() < 0.05, "{:?}", b.params);
}

#[test]
fn too_few_speeds_give_no_branch_and_say_why() {
    let (positive, negative, notes) =
        fit(&points(&SPEEDS[..3], 0.004, 1), &stribeck_options()).unwrap();
    assert!(positive.is_none() && negative.is_none());
    assert_eq!(notes.len(), 1);
    assert!(notes[0].contains("3 speed(s)"), "{notes:?}");
}

/// Steady points on the shaped Stribeck curve (ts, td, vs) = (2, 1.2,
/// 0.01) with exponent `delta` at `speeds`, noise and stated error `se`.
fn shaped_points(speeds: &[f64], delta: f64, se: f64, seed: u64) -> Vec<SteadyPoint> {
    let truth = crate::model::form::stribeck_shape::branch(2.0, 1.2, 0.01, delta);
    let mut noise = Noise::new(seed);
    speeds
        .iter()
        .map(|&v| SteadyPoint {
            input: format!("v{v}"),
            speed_m_per_s: v,
            friction: truth.eval(v).0 + se * noise.gaussian(),
            stderr: Some(se),
        })
        .collect()
}

/// Twelve speeds from 1 to 100 mm/s, log-spaced.
fn wide_speeds() -> Vec<f64> {
    (0..12).map(|k| 1e-3 * 10f64.powf(k as f64 / 5.5)).collect()
}

#[test]
fn a_shaped_stribeck_map_gives_back_its_exponent_and_auto_keeps_it() {
    use crate::model::form::stribeck_shape;
    let shaped = IdentifyOptions {
        positive: FormChoice::Form(stribeck_shape::FORM),
        ..IdentifyOptions::default()
    };
    // A Gaussian fall (δ = 2) and an exponential one (δ = 1): the exponent
    // within 3 standard errors of its truth, and those errors under 10 %.
    for delta in [2.0, 1.0] {
        let (b, _, _) = fit(&shaped_points(&wide_speeds(), delta, 0.004, 7), &shaped).unwrap();
        let b = b.unwrap();
        assert_eq!(b.form, stribeck_shape::FORM);
        for (name, truth) in [("ts", 2.0), ("td", 1.2), ("vs", 0.01), ("delta", delta)] {
            let (p, se) = (b.params[name], b.stderr[name].unwrap());
            assert!(
                (p - truth).abs() <= 3.0 * se && se < 0.1 * truth,
                "δ = {delta}: {name} {p} ± {se}, truth {truth}"
            );
        }
    }
    // auto on the Gaussian map: the exponent is needed (stribeck's
    // exponential cannot bend so), so it is kept.
    let auto = IdentifyOptions {
        positive: FormChoice::Auto,
        ..IdentifyOptions::default()
    };
    let (b, _, _) = fit(&shaped_points(&wide_speeds(), 2.0, 0.004, 7), &auto).unwrap();
    let b = b.unwrap();
    assert_eq!(b.form, stribeck_shape::FORM, "{:?}", b.selection);
}
