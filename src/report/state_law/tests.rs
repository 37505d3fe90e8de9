//! The stick–slip report's verdict against hand-computed values, and its
//! page, figures and overlay on a small synthetic fit.

use super::*;
use crate::identify::state_law::Medians;
use crate::model::rsf::{Evolution, RateState, StateParams};

const RIG: SpringSlider = SpringSlider {
    mass_kg: 0.0307,
    stiffness_n_per_m: 168.0,
    normal_force_n: 0.301167,
    belt_speed_m_per_s: -42e-6,
};

/// A fit of the twin's law with the given medians and stiffness ratio.
fn fit(drop_sim: f64, stick_sim: f64, nrmse: f64, b: f64) -> StateLawFit {
    let law = RateState {
        mu0: 0.35,
        a: 0.005,
        v0_m_per_s: 42e-6,
        states: vec![StateParams { b, dc_m: 0.5e-6 }],
        evolution: Evolution::Ageing,
        regularised: true,
    };
    StateLawFit {
        critical_stiffness_per_m: law.critical_stiffness_per_m(),
        critical_stiffness_stderr_per_m: 10.0,
        law,
        stderr: [("a".to_string(), 1e-4), ("b1".to_string(), 1e-4)]
            .into_iter()
            .collect(),
        correlation: Default::default(),
        iterations: 12,
        converged: true,
        stop: "converged".into(),
        legs: 3,
        samples: 9,
        rmse_m: 1e-7,
        nrmse,
        stiffness_per_m: RIG.stiffness_n_per_m / RIG.normal_force_n,
        drop: Medians {
            measured: 0.08,
            simulated: drop_sim,
        },
        stick_s: Medians {
            measured: 3.5,
            simulated: stick_sim,
        },
        cycle_offset_sd: 1e-4,
        nrmse_predicted: f64::NAN,
        warnings: vec!["a warning of the fit".into()],
        run: None,
    }
}

#[test]
fn the_verdict_grades_the_medians_the_motion_and_the_stability() {
    // Drop 5 % off (pass below 10), stick 20 % off (warn below 25), NRMSE
    // 12 % (fail above 10); k/N = 557.8 /m against (0.008 − 0.005)/0.5 µm
    // = 6000 /m: 0.0930, below 1, passes.
    let c = verdict(&fit(0.084, 4.2, 0.12, 0.008));
    let grades: Vec<&str> = c.iter().map(|c| c.grade.as_str()).collect();
    assert_eq!(grades, ["pass", "warn", "fail", "pass"], "{c:?}");
    assert!((c[0].value - 5.0).abs() < 1e-9 && (c[1].value - 20.0).abs() < 1e-9);
    assert!(
        (c[3].value - 557.83 / 6000.0).abs() < 1e-4,
        "{}",
        c[3].value
    );
    // A law that does not weaken enough for this spring (b − a = 1e-4:
    // k_c = 200 /m < 557.8 /m) is refuted by a recording that sticks and
    // slips, and says so.
    let stable = verdict(&fit(0.08, 3.5, 0.01, 0.0051));
    assert_eq!(stable[3].grade.as_str(), "fail");
    assert!(stable[3]
        .note
        .as_deref()
        .unwrap()
        .contains("slides steadily"));
    // A law without weakening has no critical stiffness at all.
    let none = verdict(&fit(0.08, 3.5, 0.01, 0.004));
    assert_eq!(none[3].grade.as_str(), "fail", "{:?}", none[3]);
    assert!(none[3].note.as_deref().unwrap().contains("does not weaken"));
}

#[test]
fn the_page_holds_the_verdict_the_figures_and_the_overlay() {
    let n = 3000;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
    // A sawtooth of three cycles and the law's run beside it.
    let x: Vec<f64> = t.iter().map(|&t| -1e-4 * (t % 1.0)).collect();
    let run = Resync {
        x: x.iter().map(|v| v * 1.01).collect(),
        v: t.iter()
            .map(|&t| if t % 1.0 < 0.95 { -42e-6 } else { 2e-3 })
            .collect(),
        theta_s: t.iter().map(|&t| 0.01 + t % 1.0).collect(),
        mu: t.iter().map(|&t| 0.33 + 0.04 * (t % 1.0)).collect(),
        scored: vec![true; n],
        legs: vec![(0, 1000), (1000, 2000), (2000, 3000)],
        overhang: Vec::new(),
        psi_onsets: vec![0.0; 3],
    };
    let f = fit(0.084, 3.6, 0.02, 0.008);
    let c = StickSlipContext {
        recording: "twin.csv".into(),
        rig: "rig.toml".into(),
        rig_values: RIG,
        t_s: &t,
        x_m: &x,
        settings: serde_json::json!({"max_iters": 12}),
    };
    let r = build(&f, &run, &c).unwrap();
    let ids: Vec<&str> = r.figures.iter().map(|f| f.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "state_law_overlay",
            "state_law_overlay_whole",
            "state_law_theta",
            "state_law_steady_state"
        ]
    );
    for id in &ids {
        assert!(r.html.contains(&format!("id=\"{id}\"")), "{id}");
    }
    assert!(r.html.contains("Rate-and-state law: twin.csv"));
    assert!(r.html.contains("a warning of the fit") && r.html.contains("statistical only"));
    assert!(r.html.contains("not simulated through"));
    assert_eq!(r.metrics["verdict"], "pass");
    assert_eq!(
        r.overlay.names(),
        ["t_s", "x_measured_m", "x_law_m", "theta_s", "mu_law"]
    );
}
