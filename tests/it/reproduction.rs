//! Lyapunov spectra with confidence against independent references (a
//! closed form, Floquet multipliers, a two-trajectory estimate), and the
//! two readings of the seed's figures.

use frictionlab::analysis::bifurcation::repeat_count;
use frictionlab::analysis::confidence::{spectrum_with_confidence, MotionKind, Nearby};
use frictionlab::analysis::lyapunov::TangentPropagator;
use frictionlab::analysis::poincare::{PoincareRecorder, Section};
use frictionlab::model::paper::{self, Reading};
use frictionlab::model::{Contact, Conventions, LawKind, Model, Params, RigKind};
use frictionlab::simulate::{phase_jacobian, Phase, Settings, Simulator};
use nalgebra::Matrix4;

fn model(p: Params, law: LawKind, contact: Contact) -> Model {
    Model::new(p, law, RigKind::TwoDof, Conventions::Derived, contact).unwrap()
}

fn settings(t_end: f64) -> Settings {
    Settings {
        rtol: 1e-10,
        atol: 1e-13,
        t_end,
        ..Settings::default()
    }
}

#[test]
fn the_uncertainty_covers_the_error_of_a_linear_spectrum() {
    // Friction off (Coulomb, μd = 0) and a belt far faster than the block:
    // one phase, ṡ = A·s, whose exponents are the real parts of A's
    // eigenvalues (two complex pairs, so two pairs of equal exponents,
    // the case Benettin's estimates converge slowest on: like 1/T).
    let p = Params {
        alpha1: 2.4,
        alpha2: 0.927,
        beta2: 0.5,
        beta3: 2.8,
        eta1: 0.05,
        eta12: 0.12,
        vb: 100.0,
        mu0: 1.0,
        mud: 0.0,
        ..Params::default()
    };
    let m = model(p, LawKind::Coulomb, Contact::Unilateral);
    let s = [0.1, 0.0, 0.05, 0.0];
    let j = phase_jacobian(&m, Phase::SlipPositive, &s);
    let a = Matrix4::from_fn(|r, c| j[r][c]);
    let mut re: Vec<f64> = a.complex_eigenvalues().iter().map(|z| z.re).collect();
    re.sort_by(|x, y| y.total_cmp(x));
    for t_end in [500.0, 2000.0] {
        let sp =
            spectrum_with_confidence(&m, &s, (0.0, t_end), (1e-10, 1e-13), 1.0, Nearby::default())
                .unwrap();
        let c = sp.confidence.as_ref().unwrap();
        for k in 0..4 {
            let err = (sp.exponents[k] - re[k]).abs();
            // Covers the true error …
            assert!(
                err <= c.uncertainty[k],
                "T {t_end}, λ{}: error {err:e} > ± {:e} ({:?} vs {re:?})",
                k + 1,
                c.uncertainty[k],
                sp.exponents
            );
            // … without being vacuous: within a few times the 1/T
            // resolution of the window (the error itself is of that order).
            assert!(c.uncertainty[k] <= 10.0 / t_end, "± {:e}", c.uncertainty[k]);
        }
        // A linear flow's tangent map does not depend on the state: the
        // nearby runs agree to round-off.
        assert!(
            c.nearby_spread.iter().all(|s| *s < 1e-9),
            "{:?}",
            c.nearby_spread
        );
        // Every exponent is negative beyond its uncertainty: a rest point.
        assert_eq!(c.kind, MotionKind::Equilibrium);
    }
}

#[test]
fn the_uncertainty_covers_the_floquet_exponents_of_the_fig4_orbit() {
    // The Fig. 4 orbit's exact exponents are its Floquet exponents
    // ln|μk|/P, from the eigenvalues μk of the monodromy matrix: the
    // tangent map over one period from a section point. One μ is 1 (the
    // flow direction), one 0 (slip → stick forgets δx2, the −∞).
    let m = model(paper::fig4(), LawKind::Mu1, Contact::Unilateral);
    let x0 = paper::X_NEG;
    let window = (3000.0, 11000.0);
    let sp =
        spectrum_with_confidence(&m, &x0, window, (1e-10, 1e-13), 1.0, Nearby::default()).unwrap();
    let c = sp.confidence.as_ref().unwrap();
    assert_eq!(
        c.kind,
        MotionKind::Periodic,
        "{:?} ± {:?}",
        sp.exponents,
        c.uncertainty
    );
    assert_eq!(sp.exponents[3], f64::NEG_INFINITY);
    assert!(c.uncertainty[3].is_nan());

    let mut rec = PoincareRecorder::new(&m, Section::MaxX1, 3000.0, 1e-10, 1e-13);
    let mut sim = Simulator::new(m.clone(), &x0, 0.0, settings(3400.0)).unwrap();
    sim.run(&mut rec).unwrap();
    let points: Vec<(f64, [f64; 4])> = rec.points.iter().map(|p| (p.t, p.state)).collect();
    let per = repeat_count(&points, 1e-7).expect("a periodic orbit");
    let (t0, s0) = points[0];
    let period = points[per].0 - t0;
    let mut tangent = TangentPropagator::new(&m, t0, 1e9, 1, 1e-12, 1e-15);
    let set = Settings {
        rtol: 1e-12,
        atol: 1e-15,
        t_end: t0 + period,
        ..Settings::default()
    };
    let mut sim = Simulator::new(m.clone(), &s0, t0, set).unwrap();
    sim.run(&mut tangent).unwrap();
    assert!(tangent.failure.is_none());
    let phi = tangent.tangent_map();
    let mono = Matrix4::from_fn(|r, c| phi[r * 4 + c]);
    let mut moduli: Vec<f64> = mono
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .collect();
    moduli.sort_by(|a, b| b.total_cmp(a));
    // One multiplier 1 to the integration's accuracy, one 0.
    assert!(moduli.iter().any(|m| (m - 1.0).abs() < 1e-6), "{moduli:?}");
    assert!(moduli[3] < 1e-9, "{moduli:?}");
    let floquet: Vec<f64> = moduli[..3].iter().map(|m| m.ln() / period).collect();
    for (k, f) in floquet.iter().enumerate() {
        let err = (sp.exponents[k] - f).abs();
        assert!(
            err <= c.uncertainty[k],
            "λ{}: {} vs Floquet {} (± {:e})",
            k + 1,
            sp.exponents[k],
            f,
            c.uncertainty[k]
        );
        // Not vacuous: each is resolved to better than 10 % of the
        // largest Floquet rate here.
        assert!(c.uncertainty[k] < 2e-3, "± {:e}", c.uncertainty[k]);
    }
}

/// The largest exponent by two trajectories (Benettin et al. 1976, the
/// original form): a reference state and one `d0` away, both restarted from
/// the same states every `dt`, the separation's growth logged and the
/// perturbed state put back at distance `d0` along the separation. No
/// tangent space and no saltation matrix: the events are crossed by each
/// trajectory on its own.
fn two_trajectory_largest(
    m: &Model,
    x0: &[f64; 4],
    (transient, t_end): (f64, f64),
    dt: f64,
    d0: f64,
) -> (f64, Vec<(f64, f64)>) {
    let mut sim = Simulator::new(m.clone(), x0, 0.0, settings(transient)).unwrap();
    sim.run(&mut ()).unwrap();
    let mut x = sim.state();
    // Start along a fixed direction; it aligns with the most expanding
    // one within a few e-folding times.
    let mut dir = [0.5, 0.5, 0.5, 0.5];
    let (mut t, mut sum) = (transient, 0.0);
    let mut history = Vec::new();
    while t < t_end - 1e-9 {
        let run = |s: [f64; 4]| {
            let mut sim = Simulator::new(m.clone(), &s, t, settings(t + dt)).unwrap();
            sim.run(&mut ()).unwrap();
            sim.state()
        };
        let y0: [f64; 4] = std::array::from_fn(|i| x[i] + d0 * dir[i]);
        let (xa, ya) = (run(x), run(y0));
        let sep: [f64; 4] = std::array::from_fn(|i| ya[i] - xa[i]);
        let d = sep.iter().map(|v| v * v).sum::<f64>().sqrt();
        sum += (d / d0).ln();
        dir = sep.map(|v| v / d);
        x = xa;
        t += dt;
        history.push((t, sum / (t - transient)));
    }
    (sum / (t - transient), history)
}

#[test]
fn fig9_under_the_papers_reading_is_chaotic_beyond_its_uncertainty() {
    // The seed's Fig. 9 set under the bilateral (paper's) reading, over
    // Table 1's window.
    let m = model(paper::fig9(), LawKind::Mu1, Reading::Paper.contact());
    let x0 = paper::X_FIG6;
    let window = (2000.0, 10000.0);
    let sp =
        spectrum_with_confidence(&m, &x0, window, (1e-10, 1e-13), 1.0, Nearby::default()).unwrap();
    let c = sp.confidence.as_ref().unwrap();
    let (l, u) = (&sp.exponents, &c.uncertainty);
    assert!(l[0] - u[0] > 0.0, "λ1 {} ± {}", l[0], u[0]);
    assert_eq!(c.kind, MotionKind::Chaotic);
    // An autonomous flow's exponent along the flow: one of λ2, λ3 is zero
    // within its uncertainty, the other negative beyond it.
    let zeros = (1..3).filter(|&k| l[k].abs() <= u[k]).count();
    assert_eq!(zeros, 1, "{l:?} ± {u:?}");
    assert_eq!(l[3], f64::NEG_INFINITY);

    // The independent estimate: separations of 1e-7 renormalised every 5
    // time units (growth per interval e^{0.05}: linear throughout).
    let (tt, history) = two_trajectory_largest(&m, &x0, window, 5.0, 1e-7);
    let mid = window.0 + 0.5 * (window.1 - window.0);
    let tail: Vec<f64> = history.iter().filter(|h| h.0 >= mid).map(|h| h.1).collect();
    let spread = tail.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - tail.iter().copied().fold(f64::INFINITY, f64::min);
    // Two estimates of one number, each with its own finite-time
    // fluctuation: they agree within the sum of their uncertainties.
    assert!(
        (tt - l[0]).abs() <= u[0] + spread,
        "two-trajectory {tt} (spread {spread}) vs λ1 {} ± {}",
        l[0],
        u[0]
    );
    assert!(tt > 0.0);
    eprintln!(
        "Fig. 9, paper's reading: λ1 {:.4} ± {:.4}; two-trajectory {tt:.4} (spread {spread:.4})",
        l[0], u[0]
    );
}

#[test]
fn fig2_is_the_same_under_both_readings_when_the_contact_never_opens() {
    // Where N stays positive the two readings are one vector field: the
    // spectra agree to the integration's accuracy. The Fig. 2 set keeps
    // its contact (no contact_open event; the Fig. 4 set, for one, does
    // not).
    let x0 = [0.0, 0.6, 0.0, 0.0];
    let run = |contact| {
        let m = model(paper::fig2(), LawKind::Mu1, contact);
        let mut log = frictionlab::simulate::Summary::from(0.0);
        let mut sim = Simulator::new(m.clone(), &x0, 0.0, settings(5000.0)).unwrap();
        sim.run(&mut log).unwrap();
        (
            log.count(frictionlab::simulate::EventKind::ContactOpen),
            frictionlab::analysis::lyapunov::spectrum(
                &m,
                &x0,
                (1000.0, 5000.0),
                (1e-10, 1e-13),
                1.0,
            )
            .unwrap()
            .exponents,
        )
    };
    let (open_u, lu) = run(Contact::Unilateral);
    let (_, lb) = run(Contact::Bilateral);
    assert_eq!(open_u, 0);
    for (a, b) in lu.iter().zip(&lb) {
        assert!(a == b || (a - b).abs() < 1e-6, "{lu:?} vs {lb:?}");
    }
}
