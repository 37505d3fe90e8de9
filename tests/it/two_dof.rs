//! The 2-DOF model on the seed's parameter sets: agreement with an
//! independent SciPy implementation, convergence in the tolerance, event
//! states on their switching surfaces, and stick segments on x2 = vb.

use frictionlab::model::{Contact, Conventions, FrictionLaw, LawKind, Model, Params, RigKind};
use frictionlab::simulate::{
    Event, EventKind, EventLog, Phase, Settings, Simulator, Sink, TrajectoryRecorder,
};

/// The seed's Fig. 6 caption: α1 2.4, α2 0.927, β2 2.304, β3 2.8, η 0,
/// γ1 0.289, vb 0.55, μ0 1.28; x0 = (0, −0.1, 0, −0.1).
fn fig6() -> Params {
    frictionlab::model::paper::fig6()
}

const X0: [f64; 4] = [0.0, -0.1, 0.0, -0.1];

fn model(p: Params, law: LawKind, contact: Contact) -> Model {
    Model::new(p, law, RigKind::TwoDof, Conventions::Derived, contact).unwrap()
}

fn run(m: Model, settings: Settings, sink: &mut impl Sink) {
    let mut sim = Simulator::new(m, &X0, 0.0, settings).unwrap();
    sim.run(sink).unwrap();
}

fn events(m: Model, settings: Settings) -> Vec<Event> {
    let mut log = EventLog::from(0.0);
    run(m, settings, &mut log);
    log.events
}

fn slip_to_stick_times(log: &EventLog) -> Vec<f64> {
    log.events
        .iter()
        .filter(|e| e.kind == EventKind::SlipToStick)
        .map(|e| e.t)
        .collect()
}

fn kind_of(s: &str) -> EventKind {
    *EventKind::ALL.iter().find(|k| k.as_str() == s).unwrap()
}

#[test]
fn events_agree_with_an_independent_scipy_solution() {
    // fixtures/scipy/fig6_events.csv: benches/scipy_baseline.py (solve_ivp,
    // DOP853, rtol 1e-12, atol 1e-14, restarted at every terminal event),
    // τ ∈ [0, 300]. The SciPy run itself moves by up to 5e-8 between rtol
    // 1e-10 and 1e-12, so agreement to 1e-7 in time and state is the
    // oracle's own precision over 116 events.
    let text = std::fs::read_to_string("fixtures/scipy/fig6_events.csv").unwrap();
    let reference: Vec<(f64, EventKind, Vec<f64>)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let x = f[2..6].iter().map(|v| v.parse().unwrap()).collect();
            (f[0].parse().unwrap(), kind_of(f[1]), x)
        })
        .collect();
    assert_eq!(reference.len(), 116);
    let ours = events(
        model(fig6(), LawKind::Mu1, Contact::Unilateral),
        Settings {
            rtol: 1e-12,
            atol: 1e-14,
            t_end: 300.0,
            ..Settings::default()
        },
    );
    assert_eq!(ours.len(), reference.len());
    for (i, (e, (t, kind, x))) in ours.iter().zip(&reference).enumerate() {
        assert_eq!(e.kind, *kind, "event {i} at {t}");
        assert!((e.t - t).abs() < 1e-7, "event {i}: τ {} vs {t}", e.t);
        for (c, (ours, theirs)) in e.state.iter().zip(x).enumerate() {
            assert!(
                (ours - theirs).abs() < 1e-7,
                "event {i} component {c}: {ours} vs {theirs}"
            );
        }
    }
}

#[test]
fn results_at_rtol_1e10_and_1e12_agree_to_1e8() {
    let m = model(fig6(), LawKind::Mu1, Contact::Unilateral);
    let at = |rtol: f64| {
        let mut traj = TrajectoryRecorder::uniform(0.0, 0.05);
        let mut log = EventLog::from(0.0);
        let settings = Settings {
            rtol,
            atol: rtol * 1e-2,
            t_end: 100.0,
            ..Settings::default()
        };
        let mut sim = Simulator::new(m.clone(), &X0, 0.0, settings).unwrap();
        sim.run(&mut (&mut traj, &mut log)).unwrap();
        (traj, log.events)
    };
    let (ta, ea) = at(1e-10);
    let (tb, eb) = at(1e-12);
    assert_eq!(ta.len(), tb.len());
    let mut worst: f64 = 0.0;
    for (xa, xb) in ta.x.iter().zip(&tb.x) {
        for c in 0..4 {
            worst = worst.max((xa[c] - xb[c]).abs());
        }
    }
    assert!(worst < 1e-8, "trajectories differ by {worst:e}");
    assert_eq!(ea.len(), eb.len());
    for (a, b) in ea.iter().zip(&eb) {
        assert_eq!(a.kind, b.kind);
        assert!((a.t - b.t).abs() < 1e-8, "{} vs {}", a.t, b.t);
    }
}

#[test]
fn event_time_error_shrinks_with_the_tolerance() {
    // Error of the event times against an rtol 1e-13 run: each factor 100
    // in rtol must cut it by well over 10 (DOP853's global error scales
    // roughly like rtol).
    let m = model(fig6(), LawKind::Mu1, Contact::Unilateral);
    let run_at = |rtol: f64| {
        events(
            m.clone(),
            Settings {
                rtol,
                atol: rtol * 1e-2,
                t_end: 60.0,
                ..Settings::default()
            },
        )
    };
    let reference = run_at(1e-13);
    let err = |rtol: f64| {
        let ev = run_at(rtol);
        assert_eq!(ev.len(), reference.len());
        ev.iter()
            .zip(&reference)
            .map(|(a, b)| (a.t - b.t).abs())
            .fold(0.0, f64::max)
    };
    let (e6, e8, e10) = (err(1e-6), err(1e-8), err(1e-10));
    assert!(e6 / e8 > 10.0 && e8 / e10 > 10.0, "{e6:e} {e8:e} {e10:e}");
}

#[test]
fn every_event_state_satisfies_its_switching_condition() {
    for (law, contact) in [
        (LawKind::Mu1, Contact::Unilateral),
        (LawKind::Mu2, Contact::Unilateral),
        (LawKind::Mu1, Contact::Bilateral),
    ] {
        let m = model(fig6(), law, contact);
        let ev = events(
            m.clone(),
            Settings {
                t_end: 400.0,
                ..Settings::default()
            },
        );
        assert!(ev.len() > 20, "{law:?} {contact:?}: {} events", ev.len());
        for e in &ev {
            assert!(e.residual.abs() < 1e-12, "{law:?}: {e:?}");
            let s = e.state;
            let n = m.normal(&s);
            match e.kind {
                EventKind::SlipToStick | EventKind::Reversal => {
                    assert_eq!(s[1], m.coef.vb)
                }
                EventKind::StickToSlip => {
                    let need = m.required_force(&s);
                    let band = m.law.stick_band(n);
                    let limit = if e.to == Phase::SlipPositive {
                        band.upper
                    } else {
                        band.lower
                    };
                    assert!((need - limit).abs() < 1e-12, "{e:?}");
                }
                EventKind::ContactOpen | EventKind::ContactClose => {
                    assert!(n.abs() < 1e-12, "{e:?}")
                }
            }
        }
    }
}

#[test]
fn fig6_settles_on_periodic_stick_slip_with_stick_on_the_belt() {
    // In the derived model the Fig. 6 parameters settle (after τ ≈ 1000) on
    // a periodic orbit with stick segments, contact loss and reversals; the
    // SciPy oracle finds its period 6.786556125332 (spread 4e-12).
    let m = model(fig6(), LawKind::Mu1, Contact::Unilateral);
    let mut traj = TrajectoryRecorder::uniform(2000.0, 0.01);
    let mut log = EventLog::from(2000.0);
    let settings = Settings {
        rtol: 1e-11,
        atol: 1e-13,
        t_end: 2300.0,
        ..Settings::default()
    };
    run(m, settings, &mut (&mut traj, &mut log));
    let starts = slip_to_stick_times(&log);
    assert!(starts.len() > 30);
    for w in starts.windows(2) {
        // One stick per period; periods repeat to 1e-8.
        assert!(
            (w[1] - w[0] - 6.786556125332).abs() < 1e-8,
            "{}",
            w[1] - w[0]
        );
    }
    let mut stuck = 0;
    for (x, p) in traj.x.iter().zip(&traj.phase) {
        if *p == Phase::Stick {
            stuck += 1;
            assert_eq!(x[1], 0.55, "stick sample off the belt speed");
        }
    }
    assert!(stuck > 100, "{stuck} stick samples");
}

#[test]
fn fig4_parameters_give_periodic_stick_slip() {
    // Fig. 4 caption (μ1): α1 2.4, α2 0.927, β2 2.304, β3 2.8, γ1 0.289,
    // vb 0.55, μ0 1.28, x0 = (0, −0.1, −0.1, −0.1); recorded τ 3000–3500.
    let p = fig6();
    let m = model(p, LawKind::Mu1, Contact::Unilateral);
    let mut log = EventLog::from(3000.0);
    let mut traj = TrajectoryRecorder::uniform(3000.0, 0.01);
    let mut sim = Simulator::new(
        m,
        &[0.0, -0.1, -0.1, -0.1],
        0.0,
        Settings {
            rtol: 1e-11,
            atol: 1e-13,
            t_end: 3500.0,
            ..Settings::default()
        },
    )
    .unwrap();
    sim.run(&mut (&mut log, &mut traj)).unwrap();
    let starts = slip_to_stick_times(&log);
    assert!(starts.len() > 30);
    let period = starts[1] - starts[0];
    for w in starts.windows(2) {
        assert!((w[1] - w[0] - period).abs() < 1e-8);
    }
    for (x, p) in traj.x.iter().zip(&traj.phase) {
        if *p == Phase::Stick {
            assert_eq!(x[1], 0.55);
        }
    }
}

#[test]
fn bad_inputs_are_refused_with_named_errors() {
    let m = model(fig6(), LawKind::Mu1, Contact::Unilateral);
    let e = Simulator::new(m.clone(), &[0.0, 0.0], 0.0, Settings::default()).unwrap_err();
    assert!(e.to_string().contains("4 values"), "{e}");
    let e = Simulator::new(
        m.clone(),
        &[0.0, f64::NAN, 0.0, 0.0],
        0.0,
        Settings::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("finite"), "{e}");
    let bad = Settings {
        rtol: -1.0,
        ..Settings::default()
    };
    let e = Simulator::new(m.clone(), &X0, 0.0, bad).unwrap_err();
    assert!(e.to_string().contains("rtol"), "{e}");
    let bad = Settings {
        t_end: f64::NAN,
        ..Settings::default()
    };
    assert!(Simulator::new(m, &X0, 0.0, bad).is_err());
}

#[test]
fn printed_convention_with_mu0_below_one_sticks_until_the_kinetic_limit() {
    // Fig. 2 caption (μ1): α1 3, α2 1.159, β2 0.577, β3 1.825, γ1 0.203,
    // vb 0.6, μ0 0.7, x0 = (0, 0.6, 0, 0). In the printed convention the
    // static limit μ0·N = 0.7·N is below the kinetic force at zero speed,
    // N·μ1(0) = N, so breaking away at 0.7·N would stop at once. The
    // simulator must neither chatter nor stop: it holds the block until the
    // needed force reaches N, and every breakaway happens exactly there.
    let p = frictionlab::model::paper::fig2();
    let m = Model::new(
        p,
        LawKind::Mu1,
        RigKind::TwoDof,
        Conventions::Printed,
        Contact::Unilateral,
    )
    .unwrap();
    let mut log = EventLog::from(0.0);
    let mut sim = Simulator::new(
        m.clone(),
        &[0.0, 0.6, 0.0, 0.0],
        0.0,
        Settings {
            t_end: 150.0,
            ..Settings::default()
        },
    )
    .unwrap();
    sim.run(&mut log).unwrap();
    let breakaways: Vec<_> = log
        .events
        .iter()
        .filter(|e| e.kind == EventKind::StickToSlip)
        .collect();
    // The printed model leaves stick-slip after its first breakaway (it
    // keeps slipping with reversals and contact loss), so one is all there is.
    assert!(!breakaways.is_empty());
    for e in breakaways {
        let n = m.normal(&e.state);
        let need = m.required_force(&e.state);
        assert!((need.abs() - n).abs() < 1e-12, "{e:?}: need {need}, N {n}");
        assert!(need.abs() > 0.7 * n);
    }
}
