use super::*;

/// A least-squares problem given by its residuals and their Jacobian.
struct Residuals<F: Fn(&[f64]) -> (Vec<f64>, DMatrix<f64>)> {
    f: F,
}

impl<F: Fn(&[f64]) -> (Vec<f64>, DMatrix<f64>)> Problem for Residuals<F> {
    type Point = Vec<f64>;
    type Eval = ();
    type Normal = Dense;
    type Error = ();

    fn evaluate(&mut self, x: &Vec<f64>) -> (f64, ()) {
        let (r, _) = (self.f)(x);
        (0.5 * r.iter().map(|v| v * v).sum::<f64>(), ())
    }

    fn normal(&mut self, x: &Vec<f64>, _: &()) -> Result<Dense, ()> {
        let (r, j) = (self.f)(x);
        let r = DVector::from_vec(r);
        Ok(Dense {
            h: j.transpose() * &j,
            g: j.transpose() * r,
        })
    }

    fn apply(&self, x: &Vec<f64>, step: &DVector<f64>) -> Vec<f64> {
        x.iter().zip(step.iter()).map(|(a, b)| a + b).collect()
    }
}

fn options(max_iters: u64, dof: f64) -> Options {
    Options {
        max_iters,
        tolerance: 1e-12,
        dof,
        lambda: 1e-3,
        max_rejected: 30,
        cost_floor: 0.0,
        settled: None,
    }
}

fn run<F: Fn(&[f64]) -> (Vec<f64>, DMatrix<f64>)>(
    f: F,
    x0: Vec<f64>,
    options: &Options,
) -> Solution<Residuals<F>> {
    let mut problem = Residuals { f };
    let start = problem.evaluate(&x0);
    solve(&mut problem, x0, start, options).expect("the test problems build their equations")
}

/// Rosenbrock's valley as least squares, r = (10·(y − x²), 1 − x): a long,
/// curved, flat-bottomed valley whose only minimum is (1, 1) with zero cost,
/// the shape of the b–Dc valley of rate-and-state fits.
fn rosenbrock(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let r = vec![10.0 * (x[1] - x[0] * x[0]), 1.0 - x[0]];
    let j = DMatrix::from_row_slice(2, 2, &[-20.0 * x[0], 10.0, -1.0, 0.0]);
    (r, j)
}

#[test]
fn levenberg_marquardt_follows_rosenbrocks_valley_to_its_end() {
    let s = run(rosenbrock, vec![-1.2, 1.0], &options(200, 1.0));
    // The exact minimum is (1, 1); Gauss–Newton converges quadratically at
    // a zero-residual minimum, so the last step leaves round-off.
    assert!((s.x[0] - 1.0).abs() < 1e-10, "{:?}", s.x);
    assert!((s.x[1] - 1.0).abs() < 1e-10, "{:?}", s.x);
    assert_eq!(s.stop, Stop::Converged);
    assert!(s.iterations < 60, "{} iterations", s.iterations);
}

#[test]
fn max_iters_stops_the_solve_and_says_so() {
    let s = run(rosenbrock, vec![-1.2, 1.0], &options(2, 1.0));
    assert_eq!(s.stop, Stop::MaxIters);
    assert_eq!(s.iterations, 2);
    assert!(
        s.x[0] < 0.9,
        "two iterations do not reach the end: {:?}",
        s.x
    );
}

#[test]
fn a_noisy_decay_converges_to_the_normal_equations_zero() {
    // y = 2·exp(−1.3·t) plus a fixed deterministic perturbation: at the
    // optimum the gradient Jᵀr vanishes, which is checked directly.
    let t: Vec<f64> = (0..40).map(|k| 0.1 * k as f64).collect();
    let y: Vec<f64> = t
        .iter()
        .enumerate()
        .map(|(k, &t)| 2.0 * (-1.3 * t).exp() + 0.01 * ((k as f64) * 1.7).sin())
        .collect();
    let f = |x: &[f64]| {
        let r: Vec<f64> = t
            .iter()
            .zip(&y)
            .map(|(&t, &y)| x[0] * (-x[1] * t).exp() - y)
            .collect();
        let j = DMatrix::from_fn(t.len(), 2, |i, c| {
            let e = (-x[1] * t[i]).exp();
            if c == 0 {
                e
            } else {
                -x[0] * t[i] * e
            }
        });
        (r, j)
    };
    let s = run(f, vec![0.5, 5.0], &options(200, 38.0));
    assert_eq!(s.stop, Stop::Converged);
    let (r, j) = f(&s.x);
    let g = j.transpose() * DVector::from_vec(r);
    // Relative to the gradient's scale at the start (|J|·|r| ~ 1).
    assert!(g.norm() < 1e-7, "gradient {g}");
    assert!(
        (s.x[0] - 2.0).abs() < 0.02 && (s.x[1] - 1.3).abs() < 0.02,
        "{:?}",
        s.x
    );
}

#[test]
fn the_damped_step_solves_marquardts_equations() {
    // Independent method: LU of (H + λ·diag H)·δ = −g.
    let a = DMatrix::from_row_slice(
        4,
        3,
        &[
            1.0, 2.0, 0.5, -1.0, 0.3, 4.0, 2.0, -1.0, 1.0, 0.7, 0.2, -3.0,
        ],
    );
    let h = a.transpose() * &a;
    let g = DVector::from_vec(vec![0.3, -1.2, 2.0]);
    let normal = Dense {
        h: h.clone(),
        g: g.clone(),
    };
    for lambda in [0.0, 0.1, 10.0] {
        let mut m = h.clone();
        for j in 0..3 {
            m[(j, j)] *= 1.0 + lambda;
        }
        let direct = m.lu().solve(&(-&g)).expect("regular");
        let step = normal.step(lambda);
        assert!(
            (&step - &direct).norm() < 1e-12 * direct.norm(),
            "λ = {lambda}"
        );
        // The gain is the quadratic model's fall: check it against its
        // definition.
        let gain = -(g.dot(&step) + 0.5 * step.dot(&(&h * &step)));
        assert!((normal.gain(&step) - gain).abs() < 1e-14);
    }
}

/// The straight line y = a + b·x: its textbook covariance
/// s²·(XᵀX)⁻¹, var(b) = s²/Sxx and var(a) = s²·Σx²/(n·Sxx).
#[test]
fn the_covariance_of_a_straight_line_is_the_textbook_one() {
    let x: Vec<f64> = (0..25).map(|k| 0.5 + 0.2 * k as f64).collect();
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mean).powi(2)).sum();
    let sx2: f64 = x.iter().map(|v| v * v).sum();
    let s2 = 0.04;
    let jac = DMatrix::from_fn(x.len(), 2, |i, c| if c == 0 { 1.0 } else { x[i] });
    let block = Block {
        label: "linear",
        names: &["a", "b"],
        index: vec![0, 1],
        theta: vec![1.0, 2.0],
        at_bound: vec![None, None],
    };
    for info in [
        Information::of_jacobian(&jac),
        Information::of_normal(&(jac.transpose() * &jac)),
    ] {
        let to_theta = info.to_theta(&[1.0, 1.0]);
        let u = info.block(s2, &to_theta, &block, &DATA);
        let rel = |a: f64, b: f64| (a - b).abs() / b;
        assert!(rel(u.stderr["b"], (s2 / sxx).sqrt()) < 1e-12);
        assert!(rel(u.stderr["a"], (s2 * sx2 / (n * sxx)).sqrt()) < 1e-12);
        // cov(a, b) = −s²·x̄/Sxx.
        assert!(rel(u.covariance[0][1], -s2 * mean / sxx) < 1e-12);
        let r = u.correlation[0].2;
        let expected = -mean / (sx2 / n).sqrt();
        assert!((r - expected).abs() < 1e-12, "{r} against {expected}");
        assert!(u.warnings.is_empty(), "{:?}", u.warnings);
        assert!(rel(info.inverse()[(1, 1)], 1.0 / sxx) < 1e-12);
    }
}

#[test]
fn an_undetermined_pair_is_named_with_infinite_errors() {
    // Two equal columns: only their sum is determined.
    let jac = DMatrix::from_fn(10, 3, |i, c| if c == 2 { i as f64 } else { 1.0 });
    let block = Block {
        label: "linear",
        names: &["p", "q", "r"],
        index: vec![0, 1, 2],
        theta: vec![1.0, 1.0, 1.0],
        at_bound: vec![None, None, Some("upper")],
    };
    for info in [
        Information::of_jacobian(&jac),
        Information::of_normal(&(jac.transpose() * &jac)),
    ] {
        assert_eq!(info.undetermined(), vec![true, true, false]);
        let u = info.block(1.0, &info.to_theta(&[1.0; 3]), &block, &MOTION);
        assert!(u.stderr["p"].is_infinite() && u.stderr["q"].is_infinite());
        assert!(u.stderr["r"].is_finite());
        assert_eq!(u.null_space.len(), 1);
        let joined = u.warnings.join("\n");
        assert!(
            joined.contains("`p`, `q` are not determined by the motion"),
            "{joined}"
        );
        assert!(
            joined.contains("`r` = 1.000000e0 is at its upper bound"),
            "{joined}"
        );
    }
}
