use super::*;
use crate::model::rsf::{Evolution, StateParams};

fn law(evolution: Evolution, states: &[(f64, f64)], a: f64) -> RateState {
    RateState {
        mu0: 0.6,
        a,
        v0_m_per_s: 1e-6,
        states: states
            .iter()
            .map(|&(b, dc_m)| StateParams { b, dc_m })
            .collect(),
        evolution,
        regularised: false,
    }
}

fn quasi(k: f64) -> Slider {
    Slider::QuasiStatic { stiffness_per_m: k }
}

#[test]
fn steady_sliding_stays_steady() {
    let l = law(Evolution::Ageing, &[(0.015, 10e-6)], 0.01);
    let p = Protocol {
        segments: vec![(100.0, 1e-6)],
    };
    let r = run(&l, &quasi(1e3), &p, 1.0, &RunSettings::default()).unwrap();
    let mu = l.steady_mu(1e-6);
    assert!(r.mu.iter().all(|m| (m - mu).abs() < 1e-12));
    assert!((r.slip_m[100] - 100e-6).abs() < 1e-15);
    assert_eq!(r.t_s.len(), 101);
}

#[test]
fn a_step_on_a_stiff_spring_shows_the_direct_effect_then_the_new_steady_state() {
    // k·Dc/a = 1e5: the spring takes up the direct effect within a load-
    // point displacement of a·ln(v2/v1)/k = 2.3e-5·Dc, over which the block
    // slips less still and the state barely changes: the peak is
    // a·ln(v2/v1) above the old steady state to within 1e-3 of it (the
    // slip law's state, evolving as v·ln(v/v_ss), loses the most).
    for e in [Evolution::Ageing, Evolution::Slip] {
        let (a, b, dc) = (0.01, 0.015, 10e-6);
        let l = law(e, &[(b, dc)], a);
        let k = 1e5 * a / dc;
        let p = Protocol::velocity_step(1e-6, 20e-6, 10e-6, 200e-6);
        // Samples every 0.1 s, and every 0.1 µs over the first 1 ms after
        // the step (the spring takes up the direct effect in 23 µs).
        let mut times: Vec<f64> = (0..=400).map(|i| 0.1 * i as f64).collect();
        times.extend((1..10_000).map(|i| 20.0 + 1e-7 * i as f64));
        times.sort_by(f64::total_cmp);
        times.dedup();
        let r = run_at(&l, &quasi(k), &p, &times, &RunSettings::default()).unwrap();
        let before = l.steady_mu(1e-6);
        let peak = r.mu.iter().fold(f64::MIN, |m, &x| m.max(x));
        let direct = a * 10f64.ln();
        assert!(
            (peak - before - direct).abs() < 1e-3 * direct,
            "{e:?}: peak {} against {direct}",
            peak - before
        );
        // 200 µm = 20 Dc after the step: the new steady state to e^{-20}.
        let last = *r.mu.last().unwrap();
        assert!((last - l.steady_mu(10e-6)).abs() < 1e-7, "{e:?}: {last}");
        let v_last = *r.v_m_per_s.last().unwrap();
        assert!((v_last / 10e-6 - 1.0).abs() < 1e-5);
    }
}

#[derive(serde::Deserialize)]
struct Reference {
    runs: Vec<RefRun>,
}

#[derive(serde::Deserialize)]
struct RefRun {
    case: RefCase,
    t_s: Vec<f64>,
    mu: Vec<f64>,
    theta_s: Vec<Vec<f64>>,
}

#[derive(serde::Deserialize)]
struct RefCase {
    name: String,
    law: String,
    mu0: f64,
    a: f64,
    v0: f64,
    states: Vec<[f64; 2]>,
    k: f64,
    v1: f64,
    v2: f64,
}

/// Velocity steps against SciPy's solve_ivp (Radau, rtol 1e-12) in the
/// unknowns (μ, θ): one and two state variables, both laws, steps up and
/// down (fixtures/scipy/rsf, tools/gen_rsf_fixtures.py).
#[test]
fn velocity_steps_agree_with_scipy_to_1e_9() {
    let text = include_str!("../../../fixtures/scipy/rsf/velocity_steps.json");
    let reference: Reference = serde_json::from_str(text).unwrap();
    assert_eq!(reference.runs.len(), 6);
    for r in &reference.runs {
        let c = &r.case;
        let evolution = if c.law == "ageing" {
            Evolution::Ageing
        } else {
            Evolution::Slip
        };
        let l = RateState {
            mu0: c.mu0,
            a: c.a,
            v0_m_per_s: c.v0,
            states: c
                .states
                .iter()
                .map(|s| StateParams {
                    b: s[0],
                    dc_m: s[1],
                })
                .collect(),
            evolution,
            regularised: false,
        };
        // A very short slide at v1 (steady: nothing happens), then the step.
        let pre = 1e-9;
        let end = r.t_s[r.t_s.len() - 1];
        let p = Protocol {
            segments: vec![(pre, c.v1), (end, c.v2)],
        };
        let times: Vec<f64> = r.t_s.iter().map(|t| t + pre).collect();
        let out = run_at(&l, &quasi(c.k), &p, &times, &RunSettings::default()).unwrap();
        let mut worst = 0.0f64;
        for (m, e) in out.mu.iter().zip(&r.mu) {
            worst = worst.max((m - e).abs());
        }
        // The bound is 1e-6 in μ; both integrators are at 1e-10
        // to 1e-12, so agreement to 1e-9 is expected.
        assert!(worst < 1e-9, "{}: |Δμ| up to {worst:e}", c.name);
        for (i, th) in out.theta_s.iter().enumerate() {
            for (x, e) in th.iter().zip(&r.theta_s[i]) {
                assert!(
                    (x / e - 1.0).abs() < 1e-7,
                    "{}: θ{} {x} against {e}",
                    c.name,
                    i + 1
                );
            }
        }
    }
}

/// The amplitude of μ's oscillation about the new steady state in the
/// first and the last quarter of a run.
fn envelope(r: &RsfRun, mu_ss: f64) -> (f64, f64) {
    let n = r.mu.len();
    let amp = |s: &[f64]| s.iter().fold(0.0f64, |m, &x| m.max((x - mu_ss).abs()));
    (amp(&r.mu[n / 8..n / 4]), amp(&r.mu[3 * n / 4..]))
}

#[test]
fn steady_sliding_is_stable_above_the_critical_stiffness_and_not_below() {
    // Ruina's law, one state: k_c/N = (b − a)/Dc (Ruina 1983). A small
    // velocity step excites the oscillation; at 1.02·k_c it decays, at
    // 0.98·k_c it grows.
    let (a, b, dc) = (0.01, 0.015, 10e-6);
    let l = law(Evolution::Slip, &[(b, dc)], a);
    let kc = l.critical_stiffness_per_m();
    assert!((kc - (b - a) / dc).abs() < 1e-9 * kc);
    for (factor, grows) in [(1.02, false), (0.98, true)] {
        let p = Protocol::velocity_step(1e-6, 10e-6, 1.05e-6, 3000e-6);
        let r = run(&l, &quasi(factor * kc), &p, 1.0, &RunSettings::default()).unwrap();
        let (early, late) = envelope(&r, l.steady_mu(1.05e-6));
        assert_eq!(
            late > early,
            grows,
            "k = {factor}·k_c: early {early:e}, late {late:e}"
        );
    }
}

#[test]
fn the_ageing_law_heals_as_b_times_the_log_of_the_hold() {
    // Slide-hold-slide on a stiff machine: the peak friction on reloading
    // above the steady state before the hold grows by about b·ln(t_h) at
    // long holds (Beeler, Tullis and Weeks 1994; Marone 1998: slightly
    // less than b, the block creeping during the hold). Here the slope
    // between 100 s and 1000 s holds lies within 20 % of b.
    let (a, b, dc) = (0.008, 0.01, 5e-6);
    let l = law(Evolution::Ageing, &[(b, dc)], a);
    let k = 50.0 * (b - a) / dc;
    let v = 1e-6;
    let mut peaks = Vec::new();
    for hold in [100.0, 1000.0] {
        let p = Protocol::slide_hold_slide(v, 100e-6, &[hold]);
        let r = run(&l, &quasi(k), &p, 0.05, &RunSettings::default()).unwrap();
        let start = ((100.0 + hold) / 0.05) as usize;
        let peak = r.mu[start..].iter().fold(f64::MIN, |m, &x| m.max(x));
        peaks.push(peak - l.steady_mu(v));
    }
    let slope = (peaks[1] - peaks[0]) / 10f64.ln();
    assert!(
        (slope / b - 1.0).abs() < 0.2 && slope < b * 1.01,
        "healing slope {slope} against b = {b}"
    );
}

#[test]
fn holds_from_1_to_1000_s_do_not_collapse_the_step() {
    let l = law(Evolution::Ageing, &[(0.012, 10e-6), (0.004, 100e-6)], 0.01);
    let p = Protocol::slide_hold_slide(1e-6, 50e-6, &[1.0, 10.0, 100.0, 1000.0]);
    let r = run(&l, &quasi(500.0), &p, 1.0, &RunSettings::default()).unwrap();
    assert!(r.work.accepted < 20_000, "{:?}", r.work);
    // During a hold the slip creeps on but the state heals: θ grows by
    // about the hold.
    let i = ((50.0 + 1.0 + 50.0 + 10.0 + 50.0 + 100.0 + 50.0 + 999.0) / 1.0) as usize;
    assert!(
        r.theta_s[0][i] > 500.0,
        "θ after 1000 s at rest {}",
        r.theta_s[0][i]
    );
}

#[test]
fn a_light_block_with_inertia_moves_as_the_quasi_static_one() {
    // m·ω² ≪ k: the inertial time √(m/k) is 1e-5 s against slip times of
    // Dc/v = 1 s, so inertia changes μ by O(m·v̇/N) ≈ 1e-10.
    let mut l = law(Evolution::Ageing, &[(0.015, 1e-6)], 0.01);
    l.regularised = true;
    let normal = 100.0;
    // Above k_c = (b − a)/Dc = 5e3 /m: steady sliding is stable.
    let k_per_m = 2e4;
    let inertial = Slider::Inertial {
        mass_kg: 1e-3,
        stiffness_n_per_m: k_per_m * normal,
        normal_force_n: normal,
    };
    let p = Protocol::velocity_step(1e-6, 5e-6, 3e-6, 30e-6);
    let s = RunSettings::default();
    let a = run(&l, &quasi(k_per_m), &p, 0.1, &s).unwrap();
    let b = run(&l, &inertial, &p, 0.1, &s).unwrap();
    let worst =
        a.mu.iter()
            .zip(&b.mu)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(worst < 1e-8, "|Δμ| {worst:e}");
    let dslip = (a.slip_m.last().unwrap() - b.slip_m.last().unwrap()).abs();
    assert!(dslip < 1e-11, "slip differs by {dslip:e} m");
}

#[test]
fn bad_inputs_are_named() {
    let l = law(Evolution::Ageing, &[(0.015, 10e-6)], 0.01);
    let s = RunSettings::default();
    let e = run(
        &l,
        &quasi(-1.0),
        &Protocol::velocity_step(1e-6, 1e-6, 2e-6, 1e-6),
        1.0,
        &s,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("stiffness_per_m"), "{e}");
    let hold_first = Protocol {
        segments: vec![(10.0, 0.0), (10.0, 1e-6)],
    };
    let e = run(&l, &quasi(1e3), &hold_first, 1.0, &s)
        .unwrap_err()
        .to_string();
    assert!(e.contains("first segment"), "{e}");
    let inertial = Slider::Inertial {
        mass_kg: 1.0,
        stiffness_n_per_m: 1e5,
        normal_force_n: 100.0,
    };
    let e = run(
        &l,
        &inertial,
        &Protocol::velocity_step(1e-6, 1e-6, 2e-6, 1e-6),
        1.0,
        &s,
    )
    .unwrap_err();
    assert_eq!(e, RsfSimError::ClassicWithInertia);
}

#[test]
fn quasi_static_sliding_far_below_the_critical_stiffness_runs_away_and_says_so() {
    let l = law(Evolution::Ageing, &[(0.015, 10e-6)], 0.01);
    let kc = l.critical_stiffness_per_m();
    let p = Protocol::velocity_step(1e-6, 10e-6, 10e-6, 2000e-6);
    let e = run(&l, &quasi(0.3 * kc), &p, 1.0, &RunSettings::default()).unwrap_err();
    assert!(
        matches!(e, RsfSimError::Unstable { k, kc: c, .. } if k < c),
        "{e:?}"
    );
    assert!(e.to_string().contains("--mass-kg"), "{e}");
}
