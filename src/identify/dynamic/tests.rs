//! Dynamic-law identification on twins with known truth and on the real
//! tribometer recording.

use super::*;
use crate::model::dynamic::{dahl, gms, lugre};
use crate::model::form::coulomb;

/// A twin of the tribometer: `truth` along a reciprocating motion, the
/// position quantised to 0.1 µm, force noise of `noise` N.
pub(crate) fn twin(truth: &DynamicLaw, seed: u64, noise: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    // 40 strokes (20 periods of 2·(0.885 s + 1 s)), plus a last dwell.
    let (t, x) =
        crate::acquire::emulate::reciprocating_motion(230e-6, 260e-6, 1.0, 200.0, 76.4, 1e-7);
    let force = truth.force_along(&t, &x, 0.0);
    let mut rng = crate::identify::slips::twin::Rng::new(seed);
    let f: Vec<f64> = force.iter().map(|f| f + noise * rng.normal()).collect();
    (t, x, f)
}

fn truth(law: Dynamic, elements: usize, params: &[f64]) -> DynamicLaw {
    DynamicLaw {
        law,
        elements,
        params: params.to_vec(),
        positive: coulomb::branch(2.3),
        negative: coulomb::branch(-2.25),
    }
}

/// Identifies `truth`'s twin with `settings`.
fn identify_twin(truth: &DynamicLaw, seed: u64, settings: &DynamicSettings) -> DynamicIdentified {
    let (t, x, f) = twin(truth, seed, 0.01);
    identify(&t, &x, &f, settings).unwrap()
}

/// Each fitted presliding parameter and static level within `tol` of the
/// truth (relative), σ0 or the stiffnesses within `tol_stiffness`.
fn assert_close(r: &DynamicIdentified, truth: &DynamicLaw, tol: f64, tol_stiffness: f64) {
    let law = r.law.as_ref().expect("a dynamic law");
    assert_eq!(law.law, truth.law);
    let specs = truth.law.def().params(truth.elements);
    for (j, spec) in specs.iter().enumerate() {
        if spec.fixed_at.is_some() {
            assert_eq!(law.params[j], truth.params[j], "{}", spec.name);
            continue;
        }
        let tol = if spec.kind == laws::Kind::Stiffness {
            tol_stiffness
        } else {
            tol
        };
        let rel = (law.params[j] / truth.params[j] - 1.0).abs();
        assert!(
            rel < tol,
            "{}: {} vs {} ({rel:.3})",
            spec.name,
            law.params[j],
            truth.params[j]
        );
    }
    for (fit, b) in [
        (&law.positive, &truth.positive),
        (&law.negative, &truth.negative),
    ] {
        let rel = (fit.value(0.0) / b.value(0.0) - 1.0).abs();
        assert!(
            rel < 0.01,
            "static level {} vs {}",
            fit.value(0.0),
            b.value(0.0)
        );
    }
}

fn one(law: Dynamic, elements: usize) -> DynamicSettings {
    DynamicSettings {
        law: LawChoice::Law(law),
        elements: Some(elements),
        ..DynamicSettings::default()
    }
}

#[test]
fn a_lugre_twin_gives_back_its_parameters_and_auto_picks_lugre() {
    // σ1 = 300 N·s/m adds up to 0.08 N (σ1·v) through each presliding, 8
    // times the noise: determined. Tolerances: the 5 % (10 % on
    // σ0), the truth being a few robust standard errors away at most.
    let truth = truth(lugre::LAW, 1, &[6e4, 300.0, 0.0]);
    let r = identify_twin(&truth, 1, &one(lugre::LAW, 1));
    assert_close(&r, &truth, 0.05, 0.10);
    let fit = r.fit.as_ref().unwrap();
    assert!(fit.warnings.is_empty(), "{:?}", fit.warnings);
    assert!(fit.rmse < 0.0105 && fit.rmse > 0.0095, "{}", fit.rmse);
    let auto = identify_twin(&truth, 2, &DynamicSettings::default());
    assert_eq!(
        auto.law.as_ref().unwrap().law,
        lugre::LAW,
        "{}",
        auto.reason
    );
    // The memoryless static curve predicts the presliding badly.
    let best = auto
        .candidates
        .iter()
        .filter_map(|c| c.heldout_rmse)
        .fold(f64::INFINITY, f64::min);
    assert!(auto.candidates[0].heldout_rmse.unwrap() > 10.0 * best);
}

#[test]
fn dahl_twins_give_back_their_parameters_and_auto_picks_dahl() {
    for alpha in [1.0, 0.5] {
        let truth = truth(dahl::LAW, 1, &[1e5, alpha]);
        let r = identify_twin(&truth, 3, &one(dahl::LAW, 1));
        assert_close(&r, &truth, 0.05, 0.10);
        let auto = identify_twin(&truth, 4, &DynamicSettings::default());
        assert_eq!(
            auto.law.as_ref().unwrap().law,
            dahl::LAW,
            "α {alpha}: {}",
            auto.reason
        );
    }
}

#[test]
fn a_gms_twin_gives_back_its_elements_and_auto_picks_gms() {
    // Two elements breaking away after 11.5 µm and 58 µm (twice that
    // after a reversal).
    let truth = truth(gms::LAW, 2, &[1e5, 2e4, f64::INFINITY, 0.0]);
    let r = identify_twin(&truth, 5, &one(gms::LAW, 2));
    assert_close(&r, &truth, 0.05, 0.10);
    let auto = identify_twin(&truth, 6, &DynamicSettings::default());
    let law = auto.law.as_ref().unwrap();
    assert_eq!((law.law, law.elements), (gms::LAW, 2), "{}", auto.reason);
}

#[test]
fn the_robust_errors_cover_the_truth() {
    // Twenty seeds of the LuGre twin: σ0 and σ1 within two robust standard
    // errors in at least 17 (a 95 % interval covers 19 of 20 on average; 17
    // or more happens with probability 0.98).
    let truth = truth(lugre::LAW, 1, &[6e4, 300.0, 0.0]);
    let mut inside = [0; 2];
    for seed in 0..20 {
        let r = identify_twin(&truth, 100 + seed, &one(lugre::LAW, 1));
        let fit = r.fit.unwrap();
        for (k, (name, v)) in [("sigma0", 6e4), ("sigma1", 300.0)].iter().enumerate() {
            let se = fit.stderr[*name].unwrap();
            if (fit.params[*name] - v).abs() <= 2.0 * se {
                inside[k] += 1;
            }
        }
    }
    assert!(inside.iter().all(|&k| k >= 17), "{inside:?}");
}

#[test]
fn data_that_cannot_give_a_law_are_refused_with_the_reason() {
    let truth = truth(lugre::LAW, 1, &[6e4, 300.0, 0.0]);
    let (t, x, f) = twin(&truth, 7, 0.01);
    // One stroke: no reversal.
    let e = identify(&t[..150], &x[..150], &f[..150], &DynamicSettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("reverses"), "{e}");
    // Strokes shorter than the presliding: never slides.
    let short: Vec<f64> = x.iter().map(|v| v * 0.05).collect();
    let fs = truth.force_along(&t, &short, 0.0);
    let e = identify(&t, &short, &fs, &DynamicSettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("never slides"), "{e}");
    // The friction signed the wrong way.
    let flipped: Vec<f64> = f.iter().map(|v| -v).collect();
    let e = identify(&t, &x, &flipped, &DynamicSettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("wrong sign"), "{e}");
    let bad = DynamicSettings {
        free: vec!["sigma9".into()],
        ..one(lugre::LAW, 1)
    };
    let e = identify(&t, &x, &f, &bad).unwrap_err().to_string();
    assert!(e.contains("sigma9") && e.contains("sigma2"), "{e}");
}

#[test]
fn a_candidate_that_fails_does_not_shift_the_choice_onto_another_law() {
    // `choose` indexes the candidates (the static curve first); a failed
    // fit still takes its place, so the chosen candidate's fit is its own.
    let truth = truth(lugre::LAW, 1, &[6e4, 300.0, 0.0]);
    let (t, x, f) = twin(&truth, 8, 0.01);
    // An unknown free parameter fails every candidate but lugre's, which
    // has sigma2; auto then has lugre only, after a failed dahl.
    let settings = DynamicSettings {
        free: vec!["sigma2".into()],
        ..DynamicSettings::default()
    };
    let r = identify(&t, &x, &f, &settings).unwrap();
    let names: Vec<(&str, bool)> = r
        .candidates
        .iter()
        .map(|c| (c.name.as_str(), c.heldout_rmse.is_some()))
        .collect();
    assert_eq!(names[1], ("dahl", false), "{names:?}");
    assert_eq!(r.law.as_ref().unwrap().law, lugre::LAW, "{}", r.reason);
    assert_eq!(r.fit.as_ref().unwrap().law, lugre::LAW);
}
