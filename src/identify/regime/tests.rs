use super::*;
use crate::acquire::emulate::Noise;

/// An AR(1) series x_{i+1} = φ·x_i + e_i (e white, σ_e = 1) about `mean`,
/// started in its stationary distribution.
fn ar1(n: usize, phi: f64, mean: f64, seed: u64) -> Vec<f64> {
    let mut noise = Noise::new(seed);
    let mut x = noise.gaussian() / (1.0 - phi * phi).sqrt();
    (0..n)
        .map(|_| {
            x = phi * x + noise.gaussian();
            mean + x
        })
        .collect()
}

#[test]
fn block_averaging_gives_the_white_noise_error_of_the_mean() {
    // σ/√n for white noise: 1/√4096 = 0.015625; the largest level's
    // estimate is kept, so it lies a little above, within the spread of
    // a variance estimated from 16–4096 blocks (≈ 1/√(2·16) = 18 % at
    // worst).
    let x = ar1(4096, 0.0, 3.0, 1);
    let (m, se, _) = block_mean(&x).unwrap();
    assert!((m - 3.0).abs() < 4.0 * 0.015625, "{m}");
    assert!(se > 0.015625 * 0.9 && se < 0.015625 * 1.4, "{se}");
}

#[test]
fn block_averaging_widens_the_error_of_a_correlated_series() {
    // AR(1) with φ = 0.9: the error of the mean is σ_x/√n·√((1+φ)/(1−φ))
    // = (1/√(1−φ²))/√n·√19 (Priestley 1981, the long-run variance); the
    // naive σ_x/√n is √19 = 4.4 times too small.
    let (n, phi) = (1 << 16, 0.9_f64);
    let sd = 1.0 / (1.0 - phi * phi).sqrt();
    let truth = sd / (n as f64).sqrt() * ((1.0 + phi) / (1.0 - phi)).sqrt();
    let x = ar1(n, phi, 0.0, 7);
    let (_, se, block) = block_mean(&x).unwrap();
    assert!(se > 0.85 * truth && se < 1.35 * truth, "{se} vs {truth}");
    assert!(block >= 16, "{block}");
}

#[test]
fn block_averaging_errors_cover_the_mean_in_most_seeds() {
    // 20 correlated series: the mean lies within 2 errors in at least 17
    // (a 2σ interval covers 95 %; 17 of 20 fails with probability < 2 %
    // for a correct error).
    let inside = (0..20)
        .filter(|&seed| {
            let x = ar1(1 << 14, 0.8, 1.5, 100 + seed);
            let (m, se, _) = block_mean(&x).unwrap();
            (m - 1.5).abs() <= 2.0 * se
        })
        .count();
    assert!(inside >= 17, "{inside} of 20");
}

#[test]
fn too_short_a_series_has_no_block_error() {
    assert!(block_mean(&[1.0; 31]).is_none());
    assert!(block_mean(&[1.0; 32]).is_some());
}

#[test]
fn a_sine_has_its_frequency_rms_and_amplitude() {
    // 7 Hz: friction of amplitude 2 N (RMS 2/√2), displacement of
    // amplitude 3 µm in white noise of 1 µm (σ given): the amplitude
    // comes back within 2 % (10 000 samples: the noise variance's own
    // scatter is 1.4 %·σ²).
    let dt = 1e-3;
    let mut noise = Noise::new(2);
    let sine = |i: usize| (2.0 * std::f64::consts::PI * 7.0 * i as f64 * dt).sin();
    let f: Vec<f64> = (0..10_000).map(|i| 5.0 + 2.0 * sine(i)).collect();
    let x: Vec<f64> = (0..10_000)
        .map(|i| 3e-6 * sine(i) + 1e-6 * noise.gaussian())
        .collect();
    let o = oscillation(&f, &x, 1e-6, dt, true);
    assert!((o.rms_n - 2.0 / 2f64.sqrt()).abs() < 1e-3, "{}", o.rms_n);
    assert!(
        (o.amplitude_m - 3e-6).abs() < 0.02 * 3e-6,
        "{}",
        o.amplitude_m
    );
    assert!(
        (o.frequency_hz.unwrap() - 7.0).abs() < 0.05,
        "{:?}",
        o.frequency_hz
    );
    assert!(oscillation(&f, &x, 1e-6, dt, false).frequency_hz.is_none());
}

fn runs(stick_fraction: f64, sticks: usize, stick_s: f64, motion_s: f64) -> Runs {
    Runs {
        stick_fraction,
        sticks,
        sticks_follow: Some(1.0),
        median_stick_s: Some(stick_s),
        median_motion_s: Some(motion_s),
    }
}

fn none() -> Runs {
    Runs {
        stick_fraction: 0.0,
        sticks: 0,
        sticks_follow: None,
        median_stick_s: None,
        median_motion_s: None,
    }
}

#[test]
fn sticks_shorter_than_motions_are_intermittent() {
    let (r, why) = classify(
        Some(&Verdict::StickSlip),
        runs(0.3, 4, 0.01, 0.05),
        Some(1.0),
    );
    assert_eq!(r, Regime::Intermittent, "{why}");
    let (r, _) = classify(
        Some(&Verdict::StickSlip),
        runs(0.7, 4, 0.05, 0.01),
        Some(1.0),
    );
    assert_eq!(r, Regime::StickSlip);
    // Long smooth slips leave no staircase: the threshold's whole sticks
    // decide.
    let sliding = Verdict::SteadySliding {
        reason: "no plateau".into(),
    };
    let (r, _) = classify(Some(&sliding), runs(0.6, 3, 0.05, 0.01), Some(0.2));
    assert_eq!(r, Regime::StickSlip);
    // … but not where the block stays still over them: the velocity's
    // noise dipping below the threshold.
    let noise = Runs {
        sticks_follow: Some(0.03),
        ..runs(0.7, 1600, 0.015, 0.0075)
    };
    let still = Verdict::NoMotion {
        reason: "still".into(),
    };
    assert_eq!(
        classify(Some(&still), noise, Some(0.0)).0,
        Regime::SteadySliding
    );
}

#[test]
fn a_slow_drift_without_slips_is_creep_and_a_still_block_slides() {
    let drift = Verdict::SteadySliding {
        reason: "a steady drift".into(),
    };
    assert_eq!(classify(Some(&drift), none(), Some(0.5)).0, Regime::Creep);
    assert_eq!(
        classify(Some(&drift), none(), Some(0.02)).0,
        Regime::SteadySliding
    );
    let still = Verdict::NoMotion {
        reason: "still".into(),
    };
    assert_eq!(
        classify(Some(&still), none(), Some(0.0)).0,
        Regime::SteadySliding
    );
    assert_eq!(classify(Some(&still), none(), None).0, Regime::Stuck);
}

#[test]
fn a_drift_ratio_is_a_lines_slope_with_its_white_noise_error() {
    // x = 0.8·belt·t exactly: the slope's ratio is 0.8; its standard error
    // is σ/√Σ(tᵢ − t̄)² over belt, Σ(i − ī)² = n(n² − 1)/12 in samples.
    let (dt, belt, sigma, n) = (1e-3, -42e-6, 1e-6, 701usize);
    let x: Vec<f64> = (0..n).map(|i| 0.8 * belt * i as f64 * dt).collect();
    let (r, se) = drift_ratio(&x, dt, belt, sigma).unwrap();
    assert!((r - 0.8).abs() < 1e-12, "{r}");
    let sxx = (n * (n * n - 1)) as f64 / 12.0;
    let want = sigma / sxx.sqrt() / (dt * belt.abs());
    assert!((se / want - 1.0).abs() < 1e-12, "{se} against {want}");
    assert!(drift_ratio(&x, dt, 0.0, sigma).is_none());
    assert!(drift_ratio(&x[..2], dt, belt, sigma).is_none());
}

#[test]
fn unresolved_steps_are_a_drift_named_by_how_far_it_follows() {
    // A block that lags the surface by 4 % (± 0.4 %) creeps; within 1 %
    // (or three of its errors) it follows (stuck); still, it slides.
    let creep = drift(Some((0.958, 0.004)), 2, 9e-7);
    assert_eq!(creep.0, Regime::Creep, "{}", creep.1);
    assert!(
        creep.1.contains("2 step(s)") && creep.1.contains("0.958"),
        "{}",
        creep.1
    );
    assert_eq!(drift(Some((0.995, 0.001)), 2, 9e-7).0, Regime::Stuck);
    // A noisy drift 3 % short of the surface's speed follows it within 3 σ.
    assert_eq!(drift(Some((0.97, 0.011)), 2, 9e-7).0, Regime::Stuck);
    assert_eq!(drift(Some((0.03, 0.004)), 2, 9e-7).0, Regime::SteadySliding);
    assert_eq!(drift(None, 2, 9e-7).0, Regime::Stuck);
}

#[test]
fn runs_at_the_ends_are_not_timed_and_slips_in_a_row_are_one_motion() {
    use super::super::segment::Interval;
    let iv = |motion, start, end| Interval {
        motion,
        start,
        end,
        start_s: start as f64,
        duration_s: (end - start) as f64,
    };
    let intervals = [
        iv(Phase::Stick, 0, 10),
        iv(Phase::SlipPositive, 10, 12),
        iv(Phase::SlipNegative, 12, 15),
        iv(Phase::Stick, 15, 30),
        iv(Phase::SlipPositive, 30, 40),
    ];
    let runs = whole_runs(&intervals, 40);
    assert_eq!(durations(&runs, true), vec![15.0]);
    assert_eq!(durations(&runs, false), vec![5.0]);
    // x rides on a surface at 2 per sample over the stick (samples 15–29):
    // it follows; a still x does not.
    let riding: Vec<f64> = (0..40).map(|i| 2.0 * i as f64).collect();
    assert_eq!(
        sticks_follow(&runs, &riding, 1.0, 2.0),
        None,
        "14 samples: too few"
    );
    let long = [
        iv(Phase::SlipPositive, 0, 5),
        iv(Phase::Stick, 5, 35),
        iv(Phase::SlipPositive, 35, 40),
    ];
    let runs = whole_runs(&long, 40);
    assert!((sticks_follow(&runs, &riding, 1.0, 2.0).unwrap() - 1.0).abs() < 1e-12);
    assert_eq!(sticks_follow(&runs, &[0.0; 40], 1.0, 2.0), Some(0.0));
}
