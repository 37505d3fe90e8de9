//! Differentiation of uniformly sampled signals.
//!
//! [`real_derivative`] is the "real differentiator", the derivative seen
//! through a first-order lag,
//!
//! ```text
//! H(s) = s / (T·s + 1),      T = time_constant_s,
//! ```
//!
//! a derivative for ω ≪ 1/T whose gain levels off at 1/T above, so that
//! measurement noise is not amplified without bound. It is causal and is
//! discretised by one of the two classical substitutions of
//! [`Discretisation`] (see e.g. Franklin, Powell & Workman, *Digital Control
//! of Dynamic Systems*, ch. 6 "Discrete equivalents").
//!
//! [`central_difference`] is the zero-phase alternative for offline use:
//! second-order central differences, second-order one-sided at the ends.
//!
//! # Which one identification uses
//!
//! Offline identification (`rig.toml`'s default `differentiator = { kind =
//! "central" }`) differentiates the *zero-phase-filtered* signal by central
//! differences. The elliptic filter already removes the noise above its
//! cutoff, so nothing is left for a lag to suppress, and the result has no
//! delay. The real differentiator, being causal, delays the velocity by
//! about T (its phase at ω is −atan(ωT)): plotted against the undelayed
//! force, that delay draws a loop in F(v) — false hysteresis that the
//! friction fit would take for physics. It remains the choice for causal
//! (on-line) use and for comparing with set-ups that used it.
//!
//! # Initial condition
//!
//! The real differentiator starts at rest: x\[−1\] = x\[0\] and y\[−1\] = 0.
//! Hence y\[0\] = 0, a constant signal gives exactly 0 and an offset at
//! the start does not kick the output. A record that does not start at
//! rest (one that starts on a ramp, say) shows a start-up transient: the
//! output starts at 0 and approaches the slope as 1 − e^(−t/T).

/// Errors of the differentiators.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum DifferentiateError {
    /// The sample spacing is not a finite positive number.
    #[error("sample spacing `dt`: expected a finite number of seconds > 0, got {dt}")]
    InvalidSampleSpacing {
        /// The value given.
        dt: f64,
    },
    /// The time constant is out of range.
    #[error("`time_constant_s`: expected {expected}, got {value}")]
    InvalidTimeConstant {
        /// The value given.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// A sample is NaN or infinite.
    #[error("sample {index} is {value}; expected a finite number")]
    NonFiniteSample {
        /// Index of the first non-finite sample.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The signal is too short for the method.
    #[error("{len} samples given; expected at least {min}")]
    TooFewSamples {
        /// Number of samples given.
        len: usize,
        /// The minimum the method needs.
        min: usize,
    },
}

/// How s is mapped to the z-domain in [`real_derivative`].
///
/// Both give y\[n\] = 0 for a constant input and unit area (∑ y·dt = 1)
/// under the response to a unit step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum Discretisation {
    /// Tustin's method, s → (2/dt)·(1 − z⁻¹)/(1 + z⁻¹):
    ///
    /// ```text
    /// (2T + dt)·y[n] + (dt − 2T)·y[n−1] = 2·(x[n] − x[n−1])
    /// y[n] = (x[n] − x[n−1] + (T − dt/2)·y[n−1]) / (T + dt/2)
    /// ```
    ///
    /// Second-order accurate; its frequency response is exactly
    /// H(j·ω_d) with ω_d = (2/dt)·tan(ω·dt/2). The pole
    /// (2T − dt)/(2T + dt) is negative for T < dt/2, so transients then
    /// alternate in sign; at T = 0 it reaches −1 and the output would ring
    /// at the Nyquist frequency forever, so T = 0 is rejected.
    Bilinear,
    /// Backward Euler, s → (1 − z⁻¹)/dt:
    ///
    /// ```text
    /// y[n] = (T·y[n−1] + x[n] − x[n−1]) / (T + dt)
    /// ```
    ///
    /// First-order accurate (about dt/2 of extra delay), with the pole
    /// T/(T + dt) in [0, 1): no ringing for any T ≥ 0. T = 0 is the plain
    /// backward difference (x\[n\] − x\[n−1\])/dt.
    BackwardEuler,
}

/// The real derivative of `x` (samples `dt` seconds apart) through the lag
/// `time_constant_s`, discretised by `method`; causal, starting at rest
/// (see the module documentation).
///
/// # Errors
///
/// - [`DifferentiateError::InvalidSampleSpacing`] unless `dt` is a finite
///   number of seconds above 0;
/// - [`DifferentiateError::InvalidTimeConstant`] unless `time_constant_s` is
///   finite and ≥ 0, and > 0 for [`Discretisation::Bilinear`];
/// - [`DifferentiateError::TooFewSamples`] for an empty signal;
/// - [`DifferentiateError::NonFiniteSample`] naming the first NaN or
///   infinite sample.
pub fn real_derivative(
    x: &[f64],
    dt: f64,
    time_constant_s: f64,
    method: Discretisation,
) -> Result<Vec<f64>, DifferentiateError> {
    check_dt(dt)?;
    let t = time_constant_s;
    if !(t.is_finite() && t >= 0.0) {
        return Err(DifferentiateError::InvalidTimeConstant {
            value: t,
            expected: "a finite number of seconds ≥ 0",
        });
    }
    if method == Discretisation::Bilinear && t == 0.0 {
        return Err(DifferentiateError::InvalidTimeConstant {
            value: t,
            expected: "a time constant > 0 for the bilinear discretisation \
                       (at 0 its pole sits at z = −1 and the output rings at the \
                       Nyquist frequency forever; use backward Euler for a plain \
                       backward difference)",
        });
    }
    check_samples(x, 1)?;

    // y[n] = (x[n] − x[n−1] + c·y[n−1]) / d
    let (c, d) = match method {
        Discretisation::Bilinear => (t - 0.5 * dt, t + 0.5 * dt),
        Discretisation::BackwardEuler => (t, t + dt),
    };
    let mut y = Vec::with_capacity(x.len());
    let (mut x_prev, mut y_prev) = (x[0], 0.0);
    for &xn in x {
        let yn = (xn - x_prev + c * y_prev) / d;
        y.push(yn);
        (x_prev, y_prev) = (xn, yn);
    }
    Ok(y)
}

/// Zero-phase derivative of `x` (samples `dt` seconds apart), second-order
/// accurate everywhere:
///
/// ```text
/// y[0]   = (−3·x[0] + 4·x[1] − x[2]) / (2·dt)
/// y[i]   = (x[i+1] − x[i−1]) / (2·dt)                  0 < i < n − 1
/// y[n−1] = (3·x[n−1] − 4·x[n−2] + x[n−3]) / (2·dt)
/// ```
///
/// Exact on quadratics. The truncation error is −x‴·dt²/6 inside and
/// +x‴·dt²/3 at the two ends.
///
/// # Errors
///
/// - [`DifferentiateError::InvalidSampleSpacing`] unless `dt` is a finite
///   number of seconds above 0;
/// - [`DifferentiateError::TooFewSamples`] for fewer than 3 samples;
/// - [`DifferentiateError::NonFiniteSample`] naming the first NaN or
///   infinite sample.
pub fn central_difference(x: &[f64], dt: f64) -> Result<Vec<f64>, DifferentiateError> {
    check_dt(dt)?;
    check_samples(x, 3)?;
    let n = x.len();
    let two_dt = 2.0 * dt;
    let mut y = Vec::with_capacity(n);
    // The ends in differences, 3·(x1 − x0) − (x2 − x1) = −3·x0 + 4·x1 − x2,
    // so that a constant gives exactly 0 and a large offset cancels first.
    y.push((3.0 * (x[1] - x[0]) - (x[2] - x[1])) / two_dt);
    y.extend(x.windows(3).map(|w| (w[2] - w[0]) / two_dt));
    y.push((3.0 * (x[n - 1] - x[n - 2]) - (x[n - 2] - x[n - 3])) / two_dt);
    Ok(y)
}

fn check_dt(dt: f64) -> Result<(), DifferentiateError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(DifferentiateError::InvalidSampleSpacing { dt })
    }
}

fn check_samples(x: &[f64], min: usize) -> Result<(), DifferentiateError> {
    if x.len() < min {
        return Err(DifferentiateError::TooFewSamples { len: x.len(), min });
    }
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(DifferentiateError::NonFiniteSample {
            index,
            value: x[index],
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{E, PI};

    use Discretisation::{BackwardEuler, Bilinear};

    const EPS: f64 = f64::EPSILON;

    fn ramp(n: usize, dt: f64, rate: f64) -> Vec<f64> {
        (0..n).map(|i| rate * i as f64 * dt).collect()
    }

    /// Largest |y − r·(1 − e^(−t/T))| at the times k·coarse_dt, t ≤ 5T.
    fn ramp_error(dt: f64, t: f64, rate: f64, method: Discretisation, coarse_dt: f64) -> f64 {
        let n = (5.0 * t / dt).round() as usize + 1;
        let y = real_derivative(&ramp(n, dt, rate), dt, t, method).unwrap();
        let stride = (coarse_dt / dt).round() as usize;
        (0..n)
            .step_by(stride)
            .map(|i| (y[i] - rate * (1.0 - (-(i as f64) * dt / t).exp())).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn constant_signal_gives_exactly_zero() {
        let x = vec![3.7; 100];
        for method in [Bilinear, BackwardEuler] {
            let y = real_derivative(&x, 1e-3, 0.02, method).unwrap();
            assert!(y.iter().all(|&v| v == 0.0));
        }
        assert!(central_difference(&x, 1e-3)
            .unwrap()
            .iter()
            .all(|&v| v == 0.0));
        assert_eq!(
            real_derivative(&[5.0], 1e-3, 0.0, BackwardEuler).unwrap(),
            vec![0.0]
        );
    }

    #[test]
    fn backward_euler_ramp_solves_its_difference_equation_and_converges_at_order_one() {
        let (t, rate) = (0.1, 2.0);
        // The difference equation's exact solution from rest is
        // y[n] = r·(1 − aⁿ), a = T/(T + dt). The recursion is stable
        // (|a| < 1), so rounding stays at a few ε·r·T/dt ≈ 1e-13.
        let dt = 1e-3;
        let y = real_derivative(&ramp(600, dt, rate), dt, t, BackwardEuler).unwrap();
        let a = t / (t + dt);
        for (n, &v) in y.iter().enumerate() {
            let exact = rate * (1.0 - a.powi(n as i32));
            assert!((v - exact).abs() < 1e-12, "n = {n}: {v} vs {exact}");
        }
        // Against r·(1 − e^(−t/T)): aⁿ = e^(−t/T)·(1 + t·dt/(2T²) + O(dt²)),
        // so the error is r·(t/T)·e^(−t/T)·dt/(2T), largest at t = T:
        // r·dt/(2eT) = 3.68e-3 here. The O(dt²) rest is ~dt/T = 1 %
        // (measured: 0.4 %); allow 2 %.
        let coarse = 2e-3;
        let e1 = ramp_error(dt, t, rate, BackwardEuler, coarse);
        let e2 = ramp_error(dt / 2.0, t, rate, BackwardEuler, coarse);
        let leading = rate * dt / (2.0 * E * t);
        assert!((e1 / leading - 1.0).abs() < 0.02, "{e1} vs {leading}");
        // Halving dt halves the error, up to the same O(dt) relative term
        // (measured: 1.996).
        let ratio = e1 / e2;
        assert!((ratio - 2.0).abs() < 0.02, "ratio {ratio}");
    }

    #[test]
    fn bilinear_ramp_solves_its_difference_equation_and_converges_at_order_two() {
        let (t, rate) = (0.1, 2.0);
        // Exact solution y[n] = r·(1 − pⁿ), p = (2T − dt)/(2T + dt); same
        // rounding argument as for backward Euler.
        let dt = 1e-3;
        let y = real_derivative(&ramp(600, dt, rate), dt, t, Bilinear).unwrap();
        let p = (2.0 * t - dt) / (2.0 * t + dt);
        for (n, &v) in y.iter().enumerate() {
            let exact = rate * (1.0 - p.powi(n as i32));
            assert!((v - exact).abs() < 1e-12, "n = {n}: {v} vs {exact}");
        }
        // ln p = −2·atanh(dt/2T) = −dt/T − dt³/(12T³) − …, so the error is
        // r·(t/T)·e^(−t/T)·dt²/(12T²), largest at t = T: r·dt²/(12eT²) =
        // 6.13e-6 here. The rest is O(dt²/T²) = 1e-4 relative (measured:
        // 1.1e-5); allow 0.1 %.
        let coarse = 2e-3;
        let e1 = ramp_error(dt, t, rate, Bilinear, coarse);
        let e2 = ramp_error(dt / 2.0, t, rate, Bilinear, coarse);
        let leading = rate * dt * dt / (12.0 * E * t * t);
        assert!((e1 / leading - 1.0).abs() < 1e-3, "{e1} vs {leading}");
        // Halving dt quarters the error (measured: 4.00003).
        let ratio = e1 / e2;
        assert!((ratio - 4.0).abs() < 4e-3, "ratio {ratio}");
    }

    /// Unit step at sample `k0` > 0, so that the signal starts at rest.
    fn step(n: usize, k0: usize) -> Vec<f64> {
        (0..n).map(|i| if i < k0 { 0.0 } else { 1.0 }).collect()
    }

    #[test]
    fn step_response_is_the_exact_geometric_sequence() {
        let (dt, t, k0) = (1e-3, 0.02, 10);
        let n = k0 + 1500; // 75 T: the tails a^1500 < 1e-30 are negligible
        let x = step(n, k0);
        // y[k0 + m] = g·q^m: backward Euler g = 1/(T + dt), q = T/(T + dt);
        // bilinear g = 2/(2T + dt), q = (2T − dt)/(2T + dt). Recursion and
        // reference each round once per step, so the relative difference
        // is at most about (m + 2)·ε: below 1e-15 for m ≤ 2, growing
        // linearly after (measured: at most 0.27·(m + 2)·ε).
        for (method, g, q) in [
            (BackwardEuler, 1.0 / (t + dt), t / (t + dt)),
            (
                Bilinear,
                2.0 / (2.0 * t + dt),
                (2.0 * t - dt) / (2.0 * t + dt),
            ),
        ] {
            let y = real_derivative(&x, dt, t, method).unwrap();
            assert!(y[..k0].iter().all(|&v| v == 0.0));
            for (m, &v) in y[k0..].iter().enumerate() {
                let exact = g * q.powi(m as i32);
                let tol = (m as f64 + 2.0) * EPS * exact;
                assert!(
                    (v - exact).abs() <= tol,
                    "{method:?} m = {m}: {v} vs {exact}"
                );
            }
            // ∑ y·dt = g·dt/(1 − q) = 1 exactly in exact arithmetic (the
            // DC gain of the differenced input); summing 1500 positive
            // terms rounds by at most 1500·ε ≈ 3e-13 (measured: 3e-15).
            let area = y.iter().sum::<f64>() * dt;
            assert!((area - 1.0).abs() < 1e-12, "{method:?} area {area}");
        }
    }

    #[test]
    fn backward_euler_step_response_approaches_the_continuous_one() {
        // (1/T)·e^(−(t − t0)/T) versus g·q^m: relative error O(dt/T).
        let (t, k0) = (0.02, 5);
        let err = |dt: f64| {
            let n = k0 + (5.0 * t / dt) as usize;
            let y = real_derivative(&step(n, k0), dt, t, BackwardEuler).unwrap();
            (k0..n)
                .map(|i| (y[i] - (-((i - k0) as f64) * dt / t).exp() / t).abs())
                .fold(0.0, f64::max)
                * t
        };
        // The largest error is at the step: 1 − T/(T + dt) = dt/(T + dt);
        // the ratio is 2 up to O(dt/T) = 0.5 % (measured: 1.995).
        let (e1, e2) = (err(1e-4), err(5e-5));
        assert!((e1 - 1e-4 / (t + 1e-4)).abs() < 1e-12, "{e1}");
        assert!((e1 / e2 - 2.0).abs() < 0.01, "{}", e1 / e2);
    }

    #[test]
    fn bilinear_frequency_response_is_the_warped_continuous_one() {
        let (dt, t) = (1e-3, 0.01);
        // Settle for 2000 samples: the pole (2T − dt)/(2T + dt) = 0.905
        // leaves 0.905^2000 ≈ 1e-87 of the start-up transient. Then
        // project onto sin/cos over 1000 samples, an integer number of
        // periods at each frequency, where the discrete sin/cos are exactly
        // orthogonal. What remains is rounding (measured ≤ 2e-14), so
        // 1e-10 is met with a wide margin.
        let (settle, len) = (2000, 1000);
        for f in [10.0, 50.0, 125.0, 250.0] {
            let w = 2.0 * PI * f;
            let x: Vec<f64> = (0..settle + len)
                .map(|i| (w * i as f64 * dt).sin())
                .collect();
            let y = real_derivative(&x, dt, t, Bilinear).unwrap();
            let (mut a, mut b) = (0.0, 0.0);
            for (i, &v) in y.iter().enumerate().skip(settle) {
                let theta = w * i as f64 * dt;
                a += v * theta.sin();
                b += v * theta.cos();
            }
            let (a, b) = (2.0 * a / len as f64, 2.0 * b / len as f64);
            let (gain, phase) = (a.hypot(b), b.atan2(a));

            // H(jω_d) = jω_d/(1 + jTω_d)
            let wd = 2.0 / dt * (w * dt / 2.0).tan();
            let expected_gain = wd / (1.0 + (t * wd).powi(2)).sqrt();
            let expected_phase = PI / 2.0 - (t * wd).atan();
            assert!(
                (gain / expected_gain - 1.0).abs() < 1e-10,
                "f = {f}: gain {gain} vs {expected_gain}"
            );
            assert!(
                (phase - expected_phase).abs() < 1e-10,
                "f = {f}: phase {phase} vs {expected_phase}"
            );
            if f == 250.0 {
                // The test sees the warping: unwarped, the phase would be
                // π/2 − atan(Tω) = 0.0636 rad instead of 0.0500 rad.
                let unwarped_phase = PI / 2.0 - (t * w).atan();
                assert!((phase - unwarped_phase).abs() > 0.01);
            }
        }
    }

    #[test]
    fn central_difference_is_exact_on_quadratics() {
        // x = 3 − 2t + 5t² on t ∈ [0, 1], dt = 0.01: |x| ≤ 6, |x'| ≤ 8.
        // Rounding of x and of the grid times is ~ε·|x|/dt ≈ 1e-13, so
        // 1e-12 relative to max|x'| is met with margin (measured: 8e-14
        // absolute).
        let dt = 0.01;
        let x: Vec<f64> = (0..=100)
            .map(|i| {
                let s = i as f64 * dt;
                3.0 - 2.0 * s + 5.0 * s * s
            })
            .collect();
        let y = central_difference(&x, dt).unwrap();
        for (i, &v) in y.iter().enumerate() {
            let exact = -2.0 + 10.0 * i as f64 * dt;
            assert!((v - exact).abs() < 1e-12 * 8.0, "i = {i}: {v} vs {exact}");
        }
        // The shortest signal: both ends and one interior point.
        let y = central_difference(&[1.0, 4.0, 9.0], 1.0).unwrap();
        assert_eq!(y, vec![2.0, 4.0, 6.0]); // x = (t + 1)², x' = 2(t + 1)
    }

    #[test]
    fn central_difference_converges_at_order_two_on_a_sine() {
        // x = sin ωt, x‴ = −ω³cos ωt: the error is ω³dt²/6·|cos| inside and
        // ω³dt²/3·|cos| at the ends (cos = 1 at t = 0). The next terms are
        // O((ω·dt)²) ≈ 1e-3 relative at ω·dt ≈ 0.03 (measured: 5e-5 and
        // 3.5e-4); allow 0.5 % on the leading terms and 1e-2 on ratio 4.
        let w = 2.0 * PI * 5.0;
        let errors = |dt: f64| {
            let n = (1.0 / dt).round() as usize + 1;
            let x: Vec<f64> = (0..n).map(|i| (w * i as f64 * dt).sin()).collect();
            let y = central_difference(&x, dt).unwrap();
            let err: Vec<f64> = y
                .iter()
                .enumerate()
                .map(|(i, &v)| (v - w * (w * i as f64 * dt).cos()).abs())
                .collect();
            let inner = err[1..n - 1].iter().copied().fold(0.0, f64::max);
            (inner, err[0])
        };
        let dt = 1e-3;
        let (inner1, end1) = errors(dt);
        let (inner2, end2) = errors(dt / 2.0);
        let lead = w.powi(3) * dt * dt;
        assert!((inner1 / (lead / 6.0) - 1.0).abs() < 5e-3, "{inner1}");
        assert!((end1 / (lead / 3.0) - 1.0).abs() < 5e-3, "{end1}");
        assert!((inner1 / inner2 - 4.0).abs() < 1e-2);
        assert!((end1 / end2 - 4.0).abs() < 1e-2);
    }

    #[test]
    fn zero_time_constant_backward_euler_is_the_backward_difference() {
        let x = [0.0, 1.0, 4.0, 9.0, 7.5];
        let y = real_derivative(&x, 0.5, 0.0, BackwardEuler).unwrap();
        assert_eq!(y, vec![0.0, 2.0, 6.0, 10.0, -3.0]);
    }

    #[test]
    fn bad_input_is_rejected_by_name() {
        let x = [0.0; 10];
        for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
            let e = real_derivative(&x, dt, 0.01, BackwardEuler).unwrap_err();
            assert!(matches!(e, DifferentiateError::InvalidSampleSpacing { .. }));
            assert!(e.to_string().contains("`dt`"), "{e}");
            let e = central_difference(&x, dt).unwrap_err();
            assert!(matches!(e, DifferentiateError::InvalidSampleSpacing { .. }));
        }
        for t in [-1e-3, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for method in [Bilinear, BackwardEuler] {
                let e = real_derivative(&x, 1e-3, t, method).unwrap_err();
                assert!(matches!(e, DifferentiateError::InvalidTimeConstant { .. }));
                assert!(e.to_string().contains("`time_constant_s`"), "{e}");
            }
        }
        let e = real_derivative(&x, 1e-3, 0.0, Bilinear).unwrap_err();
        assert!(e.to_string().contains("z = −1"), "{e}");

        assert_eq!(
            real_derivative(&[], 1e-3, 0.01, Bilinear),
            Err(DifferentiateError::TooFewSamples { len: 0, min: 1 })
        );
        assert_eq!(
            central_difference(&[1.0, 2.0], 1e-3),
            Err(DifferentiateError::TooFewSamples { len: 2, min: 3 })
        );

        let mut bad = vec![0.0; 10];
        bad[4] = f64::NEG_INFINITY;
        bad[6] = f64::NAN;
        let expected = Err(DifferentiateError::NonFiniteSample {
            index: 4,
            value: f64::NEG_INFINITY,
        });
        assert_eq!(real_derivative(&bad, 1e-3, 0.01, Bilinear), expected);
        assert_eq!(central_difference(&bad, 1e-3), expected);
    }
}
