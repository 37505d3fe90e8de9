use super::*;

/// y' = λ·y: exact e^{λt}.
struct Linear(f64);

impl Stiff<1> for Linear {
    fn rhs(&self, y: &SVector<f64, 1>) -> Option<SVector<f64, 1>> {
        Some(y * self.0)
    }
    fn jacobian(&self, _: &SVector<f64, 1>) -> SMatrix<f64, 1, 1> {
        SMatrix::<f64, 1, 1>::new(self.0)
    }
}

/// Prothero and Robinson's stiff problem, autonomous with t as y₂:
/// y₁' = λ·(y₁ − cos y₂) − sin y₂, y₂' = 1; exact y₁ = cos t from y₁(0) = 1.
struct Prothero(f64);

impl Stiff<2> for Prothero {
    fn rhs(&self, y: &SVector<f64, 2>) -> Option<SVector<f64, 2>> {
        Some(SVector::<f64, 2>::new(
            self.0 * (y[0] - y[1].cos()) - y[1].sin(),
            1.0,
        ))
    }
    fn jacobian(&self, y: &SVector<f64, 2>) -> SMatrix<f64, 2, 2> {
        SMatrix::<f64, 2, 2>::new(self.0, self.0 * y[1].sin() - y[1].cos(), 0.0, 0.0)
    }
}

/// A nonlinear problem with a closed form: y' = −y² from 1, y = 1/(1 + t);
/// with a second component z' = y, z = ln(1 + t).
struct Riccati;

impl Stiff<2> for Riccati {
    fn rhs(&self, y: &SVector<f64, 2>) -> Option<SVector<f64, 2>> {
        Some(SVector::<f64, 2>::new(-y[0] * y[0], y[0]))
    }
    fn jacobian(&self, y: &SVector<f64, 2>) -> SMatrix<f64, 2, 2> {
        SMatrix::<f64, 2, 2>::new(-2.0 * y[0], 0.0, 1.0, 0.0)
    }
}

fn tol(rtol: f64) -> Tolerance {
    Tolerance {
        rtol,
        atol: [rtol; 8],
        max_steps: 1_000_000,
    }
}

#[test]
fn one_step_has_local_error_of_order_five() {
    // The local error of an order-4 method is C·h⁵: halving h divides it
    // by 32. A wrong coefficient in the tableau breaks an order condition
    // and the ratio with it.
    let y0 = SVector::<f64, 2>::new(1.0, 0.0);
    let f0 = Riccati.rhs(&y0).unwrap();
    let j0 = Riccati.jacobian(&y0);
    let err = |h: f64| {
        let (y1, _) = step(&Riccati, &y0, &f0, &j0, h).unwrap();
        ((y1[0] - 1.0 / (1.0 + h)).powi(2) + (y1[1] - (1.0 + h).ln()).powi(2)).sqrt()
    };
    let (e1, e2, e3) = (err(0.1), err(0.05), err(0.025));
    let (r1, r2) = (e1 / e2, e2 / e3);
    assert!(
        (r1.log2() - 5.0).abs() < 0.3 && (r2.log2() - 5.0).abs() < 0.3,
        "ratios {r1} {r2}"
    );
}

#[test]
fn the_embedded_estimate_is_of_order_four() {
    // k₆ estimates the error of the order-3 solution: O(h⁴).
    let y0 = SVector::<f64, 2>::new(1.0, 0.0);
    let f0 = Riccati.rhs(&y0).unwrap();
    let j0 = Riccati.jacobian(&y0);
    let est = |h: f64| step(&Riccati, &y0, &f0, &j0, h).unwrap().1.norm();
    let r = est(0.05) / est(0.025);
    assert!((r.log2() - 4.0).abs() < 0.35, "ratio {r}");
}

#[test]
fn the_tolerance_is_met_on_a_nonlinear_problem() {
    for rtol in [1e-6, 1e-10] {
        let times: Vec<f64> = (1..=10).map(|k| k as f64).collect();
        let mut progress = Progress {
            h: 1e-3,
            work: Work::default(),
        };
        let mut worst = 0.0f64;
        integrate(
            &Riccati,
            0.0,
            SVector::<f64, 2>::new(1.0, 0.0),
            &times,
            &tol(rtol),
            &mut progress,
            |_, t, y| {
                worst = worst.max((y[0] * (1.0 + t) - 1.0).abs());
                worst = worst.max((y[1] - (1.0 + t).ln()).abs() / (1.0 + t).ln());
            },
        )
        .unwrap();
        // Global error within a small multiple of the local tolerance.
        assert!(worst < 20.0 * rtol, "rtol {rtol}: relative error {worst}");
        assert!(progress.work.accepted < 2000, "{progress:?}");
    }
}

#[test]
fn a_stiff_problem_takes_few_steps_and_stays_on_the_slow_solution() {
    // λ = −1e6: an explicit method needs |hλ| < ~3, i.e. over 10⁷ steps
    // on [0, 10]; an L-stable method follows cos t with steps set by its
    // accuracy alone.
    let times: Vec<f64> = (1..=100).map(|k| 0.1 * k as f64).collect();
    let mut progress = Progress {
        h: 1e-3,
        work: Work::default(),
    };
    let mut worst = 0.0f64;
    integrate(
        &Prothero(-1e6),
        0.0,
        SVector::<f64, 2>::new(1.0, 0.0),
        &times,
        &tol(1e-8),
        &mut progress,
        |_, t, y| worst = worst.max((y[0] - t.cos()).abs()),
    )
    .unwrap();
    assert!(worst < 1e-7, "error {worst}");
    assert!(
        progress.work.accepted + progress.work.rejected < 3000,
        "{progress:?}"
    );
}

#[test]
fn a_decay_hits_every_output_time_exactly() {
    let times = [0.5, 1.0, 1.5, 2.0];
    let mut progress = Progress {
        h: 0.01,
        work: Work::default(),
    };
    let mut seen = Vec::new();
    let y = integrate(
        &Linear(-2.0),
        0.0,
        SVector::<f64, 1>::new(1.0),
        &times,
        &tol(1e-12),
        &mut progress,
        |i, t, y| seen.push((i, t, y[0])),
    )
    .unwrap();
    assert_eq!(seen.iter().map(|s| s.1).collect::<Vec<_>>(), times.to_vec());
    for (_, t, v) in &seen {
        assert!((v - (-2.0 * t).exp()).abs() < 1e-11, "t {t}: {v}");
    }
    assert!((y[0] - (-4.0f64).exp()).abs() < 1e-11);
}

#[test]
fn an_undefined_right_hand_side_is_an_error() {
    struct Blows;
    impl Stiff<1> for Blows {
        fn rhs(&self, y: &SVector<f64, 1>) -> Option<SVector<f64, 1>> {
            (y[0] < 2.0).then(|| SVector::<f64, 1>::new(1.0))
        }
        fn jacobian(&self, _: &SVector<f64, 1>) -> SMatrix<f64, 1, 1> {
            SMatrix::<f64, 1, 1>::zeros()
        }
    }
    let mut progress = Progress {
        h: 0.1,
        work: Work::default(),
    };
    let r = integrate(
        &Blows,
        0.0,
        SVector::<f64, 1>::new(0.0),
        &[5.0],
        &tol(1e-8),
        &mut progress,
        |_, _, _| {},
    );
    assert!(
        matches!(r, Err(StiffError::Undefined { t }) if (t - 2.0).abs() < 1e-6),
        "{r:?}"
    );
}
