//! Twins: stick–slip recordings simulated with a known rate-and-state law
//! on an inertial spring–slider (the paper-on-paper rig's mass, spring and
//! pulling speed), fitted back.

use super::*;

const RIG: SpringSlider = SpringSlider {
    mass_kg: 0.0307,
    stiffness_n_per_m: 168.0,
    normal_force_n: 0.301167,
    belt_speed_m_per_s: -42e-6,
};

fn truth(evolution: Evolution) -> RateState {
    RateState {
        mu0: 0.35,
        a: 0.006,
        v0_m_per_s: 42e-6,
        states: vec![StateParams {
            b: 0.012,
            dc_m: 2e-6,
        }],
        evolution,
        regularised: true,
    }
}

/// A twin: `seconds` of stick–slip sampled at `rate_hz` after a transient,
/// the displacement x = −s (the spring's stretch; the belt moves at −V),
/// with the stick mask from the true slip rate.
struct Twin {
    x: Vec<f64>,
    v: Vec<f64>,
    stick: Vec<bool>,
    dt: f64,
    threshold: f64,
    /// The true ψ at the first stick onset.
    psi_onset: f64,
}

fn twin(law: &RateState, seconds: f64, rate_hz: f64) -> Twin {
    let v = RIG.pulling_speed();
    let run = RIG
        .twin(
            law,
            (seconds, rate_hz),
            TwinStart::Kicked { warm_s: 20.0 },
            &RunSettings {
                rtol: 1e-10,
                ..RunSettings::default()
            },
        )
        .expect("the twin simulates");
    let threshold = 20.0 * v;
    let stick: Vec<bool> = run
        .slip_rate_m_per_s
        .iter()
        .map(|&w| w.abs() < threshold)
        .collect();
    let onset = (1..stick.len())
        .find(|&k| !stick[k - 1] && stick[k])
        .unwrap_or(0);
    Twin {
        psi_onset: run.psi[0][onset],
        x: run.x_m,
        v: run.v_m_per_s,
        stick,
        dt: 1.0 / rate_hz,
        threshold,
    }
}

impl Twin {
    fn measured(&self) -> Measured<'_> {
        Measured {
            x: &self.x,
            observed: &self.x,
            v: &self.v,
            stick: &self.stick,
            dt_s: self.dt,
            threshold_m_per_s: self.threshold,
            settle: 0,
            measured_rate: true,
        }
    }
}

fn twin_law() -> RateState {
    let mut law = truth(Evolution::Ageing);
    law.a = 0.005;
    law.states[0].b = 0.008;
    law.states[0].dc_m = 0.5e-6;
    law
}

#[test]
fn the_law_restarted_at_each_onset_retraces_its_own_twin() {
    // The twin is one continuous run from steady sliding (`simulate::rsf::
    // run`, rtol 1e-10); the resynchronised run restarts a leg at every
    // stick onset from the twin's stretch and slip rate there, with the
    // state carried over from its own previous leg (`leg`, rtol 1e-10).
    // With the true law and the true state at the first onset the two are
    // one trajectory: they agree to the integrations' tolerance (the
    // restarts add nothing), and so do the cycles' drops and stick times.
    let law = twin_law();
    let t = twin(&law, 20.0, 2000.0);
    let m = t.measured();
    let r = resync(&law, &RIG, &m, t.psi_onset, 1e-10).unwrap();
    assert!(r.legs.len() >= 5, "{} legs", r.legs.len());
    let (rmse, nr) = rmse_nrmse(&t.x, &r.x, &r.scored);
    assert!(nr < 1e-7, "NRMSE {nr:e} (RMSE {rmse:e} m)");
    let (drop, stick) = medians(&RIG, &m, &r);
    assert!(
        (drop.simulated / drop.measured - 1.0).abs() < 1e-6,
        "{drop:?}"
    );
    assert!(
        (stick.simulated - stick.measured).abs() <= t.dt,
        "{stick:?}"
    );
    // The state is carried from leg to leg: a wrong state at the first
    // onset shows in the run (a chain that ignored it would not).
    let wrong = resync(&law, &RIG, &m, t.psi_onset + 2.0, 1e-10).unwrap();
    let (_, off) = rmse_nrmse(&t.x, &wrong.x, &wrong.scored);
    assert!(off > 1e-4, "a wrong state shows: {off:e}");
}

#[test]
fn a_leg_that_slips_late_hands_on_a_young_contact() {
    // The law a little stronger than the twin's (μ0 + 0.004, half a drop's
    // tenth): each leg's slip comes late, so at the measured next onset the
    // simulated block still sticks, its contact aged by the whole stick
    // (ψ ≈ ln(V·t_stick/Dc) ≈ 5.7). The state handed on is the one a
    // settle after the leg's own onset: a young contact's, as the measured
    // next leg starts from (the twin's own ψ at its onsets).
    let law = twin_law();
    let t = twin(&law, 20.0, 2000.0);
    let m = t.measured();
    let mut strong = law.clone();
    strong.mu0 += 0.004;
    let r = resync(&strong, &RIG, &m, t.psi_onset, 1e-8).unwrap();
    let truth = resync(&law, &RIG, &m, t.psi_onset, 1e-8).unwrap();
    assert!(r.legs.len() >= 4, "{} legs", r.legs.len());
    let (_, stick) = medians(&RIG, &m, &r);
    assert!(stick.simulated > stick.measured, "{stick:?}");
    for (late, own) in r.psi_onsets.iter().zip(&truth.psi_onsets).skip(1) {
        assert!(
            (late - own).abs() < 1.0,
            "ψ {late} against the twin's {own}"
        );
        assert!(*own < 0.0, "a young contact: ψ {own}");
    }
}

#[test]
fn minor_slips_do_not_end_a_leg() {
    // A sawtooth of loading at the pulling speed: every 1 s a large slip
    // (drop 0.04 in μ), and half-way through each stick a small one
    // (0.004): six onsets of each, legs only at the large ones.
    let k_over_n = RIG.stiffness_n_per_m / RIG.normal_force_n;
    let dt = 1e-3;
    let n = 6000;
    let (mut x, mut stick) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut s = 0.3 / k_over_n;
    for i in 0..n {
        let phase = i % 1000;
        if phase == 0 && i > 0 {
            s -= 0.04 / k_over_n;
        } else if phase == 500 {
            s -= 0.004 / k_over_n;
        } else {
            s += RIG.pulling_speed() * dt;
        }
        x.push(-s);
        stick.push(i == 0 || (phase != 0 && phase != 500));
    }
    let v = vec![RIG.belt_speed_m_per_s; n];
    let m = Measured {
        x: &x,
        observed: &x,
        v: &v,
        stick: &stick,
        dt_s: dt,
        threshold_m_per_s: 1e-3,
        settle: 0,
        measured_rate: false,
    };
    let all = m.legs();
    assert_eq!(all.len(), 11, "{all:?}");
    let major = major_legs(&RIG, &m, &all);
    let starts: Vec<usize> = major.iter().map(|l| l.0).collect();
    // The first onset follows a small slip only (the recording starts in
    // a stick): its state is not a young contact's, and no leg starts
    // there; each leg is one large cycle, and the stick after the last
    // large slip is no leg.
    assert_eq!(starts, vec![1001, 2001, 3001, 4001], "{major:?}");
    assert_eq!(major[0], (1001, 2001));
    assert_eq!(major.last().unwrap().1, 5001);
}

#[test]
fn the_fit_reproduces_a_stick_slip_twin() {
    // 15 s of the twin (4 cycles of 3.6 s at 1 kHz, noise-free, the
    // strength the same every cycle): the fit starts from the grid (μ0
    // tuned to the stick time, each cycle's offset searched) and must
    // reproduce the motion, its drops and stick times and the stick–slip
    // criterion. a, b and Dc are not asserted: on earlier versions of this
    // fit they traded off along a valley (a–Dc correlation −0.98) that the
    // cycles hardly resolve (a = 0.0088 and Dc = 0.30 µm against the
    // truth's 0.005 and 0.5 µm at an NRMSE of 0.05 %).
    let law = twin_law();
    let t = twin(&law, 15.0, 1000.0);
    let options = StateLawOptions {
        max_iters: 20,
        ..StateLawOptions::default()
    };
    let f = fit(&RIG, &t.measured(), &options).unwrap();
    assert!(f.nrmse < 5e-3, "NRMSE {:e}: {f:?}", f.nrmse);
    assert!(
        (f.drop.simulated / f.drop.measured - 1.0).abs() < 0.05,
        "{:?}",
        f.drop
    );
    assert!(
        (f.stick_s.simulated / f.stick_s.measured - 1.0).abs() < 0.02,
        "{:?}",
        f.stick_s
    );
    // The spring is below the fitted law's critical stiffness, as the
    // truth's: the fit says stick–slip is expected.
    assert!(f.stiffness_per_m < f.critical_stiffness_per_m, "{f:?}");
    assert!(law.critical_stiffness_per_m() > f.stiffness_per_m);
    // Every cycle is a leg but the stick after the last slip (no slip
    // ends it: its strength would be free).
    assert_eq!(f.legs, t.measured().legs().len() - 1);
    // μ0, the steady friction at the pulling speed, is pinned by the
    // cycles' mean level.
    assert!(
        (f.law.mu0 - law.mu0).abs() < 0.01,
        "μ0 {} vs {}",
        f.law.mu0,
        law.mu0
    );
}

#[test]
fn too_few_cycles_and_bad_options_are_refused() {
    let law = twin_law();
    let t = twin(&law, 6.0, 1000.0);
    let e = fit(&RIG, &t.measured(), &StateLawOptions::default()).unwrap_err();
    assert!(
        matches!(
            e,
            StateLawError::TooFewCycles {
                needed: MIN_LEGS,
                ..
            }
        ),
        "{e}"
    );
    let bad = StateLawOptions {
        states: 3,
        ..StateLawOptions::default()
    };
    let e = fit(&RIG, &t.measured(), &bad).unwrap_err();
    assert!(e.to_string().contains("`states` = 3"), "{e}");
    let massless = SpringSlider {
        mass_kg: 0.0,
        ..RIG
    };
    let e = fit(&massless, &t.measured(), &StateLawOptions::default()).unwrap_err();
    assert!(e.to_string().contains("block_mass_kg"), "{e}");
}

#[test]
fn a_fit_started_at_the_truth_stays_there_and_a_start_of_another_law_is_refused() {
    // The twin's own law as the start (μ0 given at v0 = the pulling speed
    // and re-expressed there: the same number): the grid is skipped, and
    // the fit stays at the truth (a, b, Dc within 2 %, the motion to
    // 1e-3), where the grid's start lands elsewhere in the valley.
    let law = twin_law();
    let t = twin(&law, 15.0, 1000.0);
    let options = StateLawOptions {
        max_iters: 5,
        ..StateLawOptions::default()
    }
    .start_at(&law, RIG.pulling_speed())
    .unwrap();
    assert_eq!(options.start.unwrap()[..4], [law.mu0, 0.005, 0.008, 0.5e-6]);
    let f = fit(&RIG, &t.measured(), &options).unwrap();
    assert!(f.nrmse < 1e-3, "NRMSE {:e}", f.nrmse);
    for (fitted, truth) in [
        (f.law.a, law.a),
        (f.law.states[0].b, law.states[0].b),
        (f.law.states[0].dc_m, law.states[0].dc_m),
    ] {
        assert!((fitted / truth - 1.0).abs() < 0.02, "{fitted} vs {truth}");
    }
    // μ0 given at another reference speed is the same law at the pull.
    let mut at_1um = law.clone();
    at_1um.v0_m_per_s = 1e-6;
    at_1um.mu0 = law.mu0 - (law.a - law.states[0].b) * (42.0f64).ln();
    let moved = StateLawOptions::default()
        .start_at(&at_1um, RIG.pulling_speed())
        .unwrap();
    assert!((moved.start.unwrap()[0] - law.mu0).abs() < 1e-12);
    let mut slip = law.clone();
    slip.evolution = Evolution::Slip;
    let e = StateLawOptions::default()
        .start_at(&slip, RIG.pulling_speed())
        .unwrap_err()
        .to_string();
    assert!(e.contains("start") && e.contains("slip evolution"), "{e}");
}

#[test]
fn the_critical_stiffness_error_is_the_delta_methods() {
    // k_c = (b − a)/Dc at a = 0.005, b = 0.008, Dc = 0.5 µm: gradient
    // (0, −2e6, 2e6, −1.2e10) in (mu0, a, b1, dc1_m); with errors (1, 1e-4,
    // 2e-4, 1e-8) and correlations a:b1 0.9, a:dc1_m −0.5, b1:dc1_m 0.2
    // (μ0 uncorrelated) the variance is, term by term, 4e4 + 1.6e5 +
    // 1.44e4 − 1.44e5 − 2.4e4 − 1.92e4 = 27 200 (/m)².
    let law = twin_law();
    let names = ["mu0", "a", "b1", "dc1_m"];
    let g = critical_stiffness_gradient(&law, &names);
    let want = [0.0, -2e6, 2e6, -1.2e10];
    for (got, want) in g.iter().zip(want) {
        assert!((got - want).abs() <= 1e-12 * want.abs(), "{g:?}");
    }
    let se = [1.0, 1e-4, 2e-4, 1e-8];
    let r = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.9, -0.5],
        [0.0, 0.9, 1.0, 0.2],
        [0.0, -0.5, 0.2, 1.0],
    ];
    let cov: Vec<Vec<f64>> = (0..4)
        .map(|i| (0..4).map(|j| r[i][j] * se[i] * se[j]).collect())
        .collect();
    let equilibration = se.to_vec();
    let e = crate::identify::lsq::stderr_along(&g, &cov, &[], &equilibration);
    assert!((e / 27_200f64.sqrt() - 1.0).abs() < 1e-12, "{e}");
    // An undetermined a (a null direction along it) gives no finite error.
    let null = vec![vec![0.0, se[1], 0.0, 0.0]];
    let e = crate::identify::lsq::stderr_along(&g, &cov, &null, &equilibration);
    assert!(!e.is_finite(), "{e}");
}
