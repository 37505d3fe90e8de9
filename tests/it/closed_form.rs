//! The block-only rig with constant kinetic friction below the static
//! limit: a piecewise-harmonic stick-slip cycle known in closed form.
//!
//! Nondimensional: ẋ1 = x2, ẋ2 = −x1 + T; stick (x2 = vb) while |x1| ≤ 1;
//! slip with T = k = μd/μ0 < 1. From the breakaway at x1 = 1 the slip is
//! harmonic about x1 = k:
//!
//! ```text
//! x1 − k = (1 − k)·cos τ + vb·sin τ = A·cos(τ − φ),  x2 = −A·sin(τ − φ),
//! A = √((1 − k)² + vb²),  tan φ = vb/(1 − k)
//! ```
//!
//! It ends when x2 returns to vb, at τ = π + 2φ, with x1 = 2k − 1; the block
//! then sticks until x1 = 1 again, for 2(1 − k)/vb. Hence
//! period = π + 2φ + 2(1 − k)/vb, max x1 = k + A, min x2 = −A (at x1 = k).

use frictionlab::model::form::double_exponential;
use frictionlab::model::{Contact, Conventions, LawKind, Model, Params, RigKind};
use frictionlab::simulate::{
    Event, EventKind, EventLog, Phase, Segment, Settings, Simulator, Sink,
};

const K: f64 = 0.4;
const VB: f64 = 0.3;

fn block_model() -> Model {
    let p = Params {
        mu0: 1.0,
        mud: K,
        vb: VB,
        ..Params::default()
    };
    Model::new(
        p,
        LawKind::Coulomb,
        RigKind::BlockOnly,
        Conventions::Derived,
        Contact::Unilateral,
    )
    .unwrap()
}

fn amplitude() -> f64 {
    ((1.0 - K).powi(2) + VB * VB).sqrt()
}
fn slip_duration() -> f64 {
    std::f64::consts::PI + 2.0 * (VB / (1.0 - K)).atan()
}
fn stick_duration() -> f64 {
    2.0 * (1.0 - K) / VB
}

/// Locates, on the dense output, the zero of one state component inside
/// slip segments by bisection, and records another component there.
struct Extremum {
    zero_of: usize,
    offset: f64,
    record: usize,
    found: Vec<f64>,
}

impl Sink for Extremum {
    fn wants_dense(&self, _: f64, _: f64) -> bool {
        true
    }
    fn segment(&mut self, s: &Segment<'_>) {
        if s.phase != Phase::SlipPositive {
            return;
        }
        let g = |t: f64| s.state_at(t).unwrap()[self.zero_of] - self.offset;
        let (mut a, mut b) = (s.t0, s.t1);
        if !(g(a) > 0.0 && g(b) <= 0.0) {
            return;
        }
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if g(m) > 0.0 {
                a = m
            } else {
                b = m
            }
        }
        self.found
            .push(s.state_at(0.5 * (a + b)).unwrap()[self.record]);
    }
}

fn run(settings: Settings) -> (Vec<Event>, Vec<f64>, Vec<f64>) {
    // Start sticking at x1 = 2k − 1, where a slip ends.
    let x0 = [2.0 * K - 1.0, VB];
    let mut sim = Simulator::new(block_model(), &x0, 0.0, settings).unwrap();
    assert_eq!(sim.phase(), Phase::Stick);
    let mut log = EventLog::from(0.0);
    // max x1 where x2 crosses 0 downwards; min x2 where x1 crosses k downwards.
    let mut peak = Extremum {
        zero_of: 1,
        offset: 0.0,
        record: 0,
        found: vec![],
    };
    let mut trough = Extremum {
        zero_of: 0,
        offset: K,
        record: 1,
        found: vec![],
    };
    sim.run(&mut (&mut log, &mut peak, &mut trough)).unwrap();
    (log.events, peak.found, trough.found)
}

#[test]
fn stick_slip_cycle_matches_the_closed_form() {
    let settings = Settings {
        rtol: 1e-12,
        atol: 1e-14,
        t_end: 5.5 * (slip_duration() + stick_duration()),
        ..Settings::default()
    };
    let (events, peaks, troughs) = run(settings);
    let period = slip_duration() + stick_duration();
    // Five full cycles: stick→slip and slip→stick alternate.
    assert!(events.len() >= 10, "{} events", events.len());
    for (i, e) in events.iter().enumerate() {
        let cycle = (i / 2) as f64;
        let (kind, t) = if i % 2 == 0 {
            (EventKind::StickToSlip, stick_duration() + cycle * period)
        } else {
            (EventKind::SlipToStick, period + cycle * period)
        };
        assert_eq!(e.kind, kind, "event {i}");
        // At rtol 1e-12 each cycle contributes ~1e-12 of phase error; five
        // cycles stay well inside 1e-9.
        assert!((e.t - t).abs() < 1e-9, "event {i}: {} vs {t}", e.t);
        let x1 = if i % 2 == 0 { 1.0 } else { 2.0 * K - 1.0 };
        assert!(
            (e.state[0] - x1).abs() < 1e-9,
            "event {i} x1 {}",
            e.state[0]
        );
        assert_eq!(e.state[1], VB);
    }
    assert!(peaks.len() >= 5 && troughs.len() >= 5);
    for p in &peaks {
        assert!((p - (K + amplitude())).abs() < 1e-9, "max x1 {p}");
    }
    for t in &troughs {
        assert!((t + amplitude()).abs() < 1e-9, "min x2 {t}");
    }
}

#[test]
fn fixed_step_event_times_converge_at_eighth_order() {
    // With fixed steps the error of the first slip→stick time falls as h^8:
    // halving the step divides it by ~256. Steps are large enough that the
    // errors (~1e-8, ~4e-11) are far above round-off.
    let exact = stick_duration() + slip_duration();
    let err = |h: f64| {
        let settings = Settings {
            fixed_step: Some(h),
            t_end: exact + 1.0,
            ..Settings::default()
        };
        let (events, _, _) = run(settings);
        let e = events
            .iter()
            .find(|e| e.kind == EventKind::SlipToStick)
            .unwrap();
        (e.t - exact).abs()
    };
    let (e1, e2) = (err(0.5), err(0.25));
    let ratio = e1 / e2;
    assert!(
        e2 > 1e-14,
        "error {e2} is round-off: the test would not see the order"
    );
    assert!(
        ratio > 2f64.powf(6.5) && ratio < 2f64.powf(9.5),
        "ratio {ratio} ({e1:e} → {e2:e}); expected ≈ 2^8"
    );
}

#[test]
fn event_states_lie_on_their_switching_surfaces() {
    let settings = Settings {
        t_end: 200.0,
        ..Settings::default()
    };
    let (events, _, _) = run(settings);
    assert!(events.len() > 20);
    for e in &events {
        // Hénon's step lands on the surface to round-off.
        assert!(e.residual.abs() < 1e-12, "{:?}", e);
        if e.kind == EventKind::StickToSlip {
            assert!((e.state[0] - 1.0).abs() < 1e-12);
        }
    }
}

#[test]
fn measured_branch_law_runs_the_same_cycle_in_either_direction() {
    use frictionlab::model::Asymmetric;
    // A double-exponential branch with t1 → ∞ is a constant kinetic force
    // ts + a1; with ts = ±1, a1 = ∓0.6 it is Coulomb's k = 0.4 with static
    // limits ±1, so the closed-form cycle must come out, for a belt moving
    // either way (the negative branch mirrors the positive one).
    let branch = |sign: f64| double_exponential::branch(sign, -0.6 * sign, 1e300, 0.0, 1.0, 0.0);
    let law = Asymmetric::new(branch(1.0), branch(-1.0));
    for sign in [1.0, -1.0] {
        let p = Params {
            vb: sign * VB,
            ..Params::default()
        };
        let m = Model::with_law(
            p,
            law,
            RigKind::BlockOnly,
            Conventions::Derived,
            Contact::Unilateral,
        )
        .unwrap();
        let settings = Settings {
            rtol: 1e-12,
            atol: 1e-14,
            t_end: 3.5 * (slip_duration() + stick_duration()),
            ..Settings::default()
        };
        let mut sim =
            Simulator::new(m, &[sign * (2.0 * K - 1.0), sign * VB], 0.0, settings).unwrap();
        let mut log = EventLog::from(0.0);
        sim.run(&mut log).unwrap();
        let period = slip_duration() + stick_duration();
        assert!(log.events.len() >= 6);
        for (i, e) in log.events.iter().enumerate() {
            let cycle = (i / 2) as f64;
            let t = if i % 2 == 0 {
                stick_duration() + cycle * period
            } else {
                period + cycle * period
            };
            assert!(
                (e.t - t).abs() < 1e-9,
                "vb sign {sign}, event {i}: {} vs {t}",
                e.t
            );
            let to = if i % 2 == 0 {
                if sign > 0.0 {
                    Phase::SlipPositive
                } else {
                    Phase::SlipNegative
                }
            } else {
                Phase::Stick
            };
            assert_eq!(e.to, to);
        }
    }
}
