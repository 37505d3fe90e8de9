use super::*;
use crate::condition::PadLen;
use crate::identify::slips::twin::{generate, Rng, TwinSpec};
use crate::identify::slips::{detect_slips, SlipDirection, SlipEvent, SlipSettings, Verdict};

fn design(order: usize, cutoff: f64, fs: f64) -> Sos {
    EllipticSpec::lowpass(order, 0.1, 60.0, cutoff, fs)
        .design()
        .unwrap()
        .sos
        .with_unit_dc_gain()
}

/// The smear measured directly: zero-phase filter a unit step and find the
/// nearest samples, before and after it, beyond which the output stays
/// within `tolerance` of 0 and of 1.
fn measured_halfwidth(sos: &Sos, tolerance: f64, half: usize) -> usize {
    let step: Vec<f64> = (0..2 * half)
        .map(|i| f64::from(u8::from(i >= half)))
        .collect();
    let y = sos.filtfilt(&step, PadLen::Decay).unwrap();
    let after = (half..2 * half)
        .rev()
        .find(|&i| (y[i] - 1.0).abs() > tolerance)
        .map_or(0, |i| i + 1 - half);
    let before = (0..half)
        .find(|&i| y[i].abs() > tolerance)
        .map_or(0, |i| half - i);
    after.max(before)
}

#[test]
fn impulse_halfwidth_matches_a_filtered_step() {
    // The autocorrelation of the causal impulse response against
    // sosfiltfilt of a long step: the same number (the step is far from
    // the ends, where the odd extension of a constant is that constant, so
    // the two agree to round-off; a sample could only switch sides if it
    // sat within round-off of the tolerance).
    let fs = 2000.0;
    let mut last = usize::MAX;
    for (order, cutoff) in [
        (4, 20.0),
        (4, 50.0),
        (6, 40.0),
        (4, 150.0),
        (2, 300.0),
        (5, 600.0),
    ] {
        let sos = design(order, cutoff, fs);
        let k = impulse_halfwidth(&sos, 0.01);
        let direct = measured_halfwidth(&sos, 0.01, 4 * k + 4000);
        assert_eq!(k, direct, "order {order} cutoff {cutoff}");
        assert!(k > 0);
        if order == 4 {
            // Lower cutoffs smear more.
            assert!(k < last || last == usize::MAX, "{k} vs {last}");
            last = k;
        }
    }
    // A looser tolerance gives a narrower half-width.
    let sos = design(4, 50.0, fs);
    assert!(impulse_halfwidth(&sos, 0.05) < impulse_halfwidth(&sos, 0.01));
    assert_eq!(
        impulse_halfwidth(&sos, 0.05),
        measured_halfwidth(&sos, 0.05, 8000)
    );
}

#[test]
fn the_welch_density_of_white_noise_is_two_sigma_squared_dt() {
    // Oracle: white noise of variance σ² sampled at fs has the one-sided
    // density 2σ²/fs; a sine of amplitude A on a bin carries A²/2.
    let (fs, n, sigma) = (2000.0, 200_000, 3.0);
    let mut rng = Rng::new(17);
    let x: Vec<f64> = (0..n).map(|_| sigma * rng.normal()).collect();
    let p = welch_density(&x, fs, 256);
    assert_eq!(p.len(), 129);
    assert!((p[10].0 - 10.0 * fs / 256.0).abs() < 1e-9);
    let mean = p[1..128].iter().map(|q| q.1).sum::<f64>() / 127.0;
    // 256 segments × 127 bins: the mean is good to about 1 %.
    assert!(
        (mean / (2.0 * sigma * sigma / fs) - 1.0).abs() < 0.05,
        "{mean}"
    );
    let a = 2.0;
    let f0 = 40.0 * fs / 256.0;
    let s: Vec<f64> = (0..20_000)
        .map(|i| a * (2.0 * PI * f0 * i as f64 / fs).sin())
        .collect();
    let q = welch_density(&s, fs, 256);
    let peak = (0..q.len())
        .max_by(|&i, &j| q[i].1.total_cmp(&q[j].1))
        .unwrap();
    assert_eq!(peak, 40);
    let power: f64 = q.iter().map(|v| v.1).sum::<f64>() * fs / 256.0;
    assert!((power / (a * a / 2.0) - 1.0).abs() < 0.02, "{power}");
}

/// A quiet twin (σ a fortieth of the hard twin's) of 10-sample slips: its
/// slips stand above the noise well beyond their bandwidth.
fn quiet_twin(seed: u64) -> (Vec<f64>, Vec<f64>, f64, f64) {
    let mut spec = TwinSpec::hard(10.0, 40_000, seed);
    spec.sigma_m /= 40.0;
    spec.quantum_m /= 40.0;
    let twin = generate(&spec);
    let sigma = twin.effective_sigma();
    (twin.x, twin.clean, sigma, spec.dt_s)
}

/// The true crossover: the highest frequency at which the clean twin's
/// spectrum (of differences, five-bin smoothing, as the rule) reaches the
/// true white-noise floor.
fn true_crossover(clean: &[f64], sigma: f64, dt: f64) -> f64 {
    let d: Vec<f64> = clean.windows(2).map(|w| w[1] - w[0]).collect();
    let p = welch_density(&d, 1.0 / dt, 256);
    let r: Vec<f64> = p
        .iter()
        .map(|&(f, q)| q / (2.0 * sigma * sigma * dt * 4.0 * (PI * f * dt).sin().powi(2)))
        .collect();
    for k in (2..r.len()).rev() {
        let (lo, hi) = (k - 2, (k + 3).min(r.len()));
        // Signal plus noise at twice the floor: signal equals noise.
        if r[lo..hi].iter().sum::<f64>() / (hi - lo) as f64 >= 1.0 {
            return p[k].0;
        }
    }
    0.0
}

#[test]
fn the_cutoff_lies_between_the_slip_bandwidth_and_the_noise_crossover() {
    for seed in [1, 2, 3] {
        let (x, clean, sigma, dt) = quiet_twin(seed);
        let slips = detect_slips(&x, dt, -2e-4, &SlipSettings::default()).unwrap();
        assert_eq!(slips.verdict, Verdict::StickSlip);
        let choice = choose_filter(&x, dt, &slips, &FilterSettings::default()).unwrap();
        // 10-sample slips at 2 kHz: 1.5/5 ms = 300 Hz (the detected
        // durations scatter by a sample).
        let bandwidth = choice.slip_bandwidth_hz.unwrap();
        assert!((250.0..=340.0).contains(&bandwidth), "{bandwidth}");
        let crossover = true_crossover(&clean, sigma, dt);
        assert!(crossover > bandwidth * 1.2, "{crossover} {bandwidth}");
        // Below the crossover up to its estimation error: the measured
        // floor (the spectrum above 60 % of Nyquist, which holds what the
        // despikers leave) and the Welch scatter (3 % after five bins of
        // 256 segments) move the last bin above twice the floor by a few
        // 7.8 Hz bins on a spectrum falling as steeply as f⁻⁴.
        assert!(
            choice.cutoff_hz >= bandwidth && choice.cutoff_hz <= 1.15 * crossover,
            "seed {seed}: {} not in [{bandwidth}, {crossover}]: {}",
            choice.cutoff_hz,
            choice.reason
        );
        // The measured crossover is near the true one.
        let measured = choice.crossover_hz.unwrap();
        assert!(
            (measured / crossover - 1.0).abs() < 0.2,
            "{measured} vs {crossover}"
        );
        assert!(
            choice.reason.contains("meets the noise floor"),
            "{}",
            choice.reason
        );
        assert!(choice.reason.contains("median"), "{}", choice.reason);
        assert!(smear_warning(choice.cutoff_hz, 1.0 / dt, &slips).is_none());
        // The smear is that of the designed filter.
        let sos = choice
            .elliptic(1.0 / dt)
            .design()
            .unwrap()
            .sos
            .with_unit_dc_gain();
        assert_eq!(choice.smear_samples, impulse_halfwidth(&sos, 0.01));
    }
}

#[test]
fn white_noise_and_a_slow_ramp_get_the_fallback() {
    let (n, dt) = (20_000, 5e-4);
    let mut rng = Rng::new(23);
    let x: Vec<f64> = (0..n)
        .map(|i| 1e-6 * rng.normal() + 3e-5 * i as f64 / n as f64)
        .collect();
    let slips = detect_slips(&x, dt, -1e-3, &SlipSettings::default()).unwrap();
    assert!(slips.events.is_empty(), "{:?}", slips.verdict);
    let choice = choose_filter(&x, dt, &slips, &FilterSettings::default()).unwrap();
    assert_eq!(choice.crossover_hz, None);
    assert_eq!(choice.slip_bandwidth_hz, None);
    assert_eq!(choice.cutoff_hz, 200.0);
    assert!(choice.reason.contains("fallback"), "{}", choice.reason);
    assert!(choice.reason.contains("no slips"), "{}", choice.reason);
}

fn slips_of(durations: &[usize], sigma: f64) -> Slips {
    let mut start = 100;
    let events = durations
        .iter()
        .map(|&d| {
            let e = SlipEvent {
                start,
                end: start + d,
                direction: SlipDirection::Negative,
                jump_m: 100.0 * sigma,
                level_before_m: 0.0,
                level_after_m: 100.0 * sigma,
                plateau_before: 200,
                plateau_after: 200,
                score: 300.0,
            };
            start += d + 200;
            e
        })
        .collect();
    Slips {
        events,
        stick_velocity_m_per_s: -1e-3,
        stick_velocity_sd_m_per_s: 1e-6,
        sigma_m: sigma,
        spike_samples: Vec::new(),
        fluctuation_ratio: 50.0,
        verdict: Verdict::StickSlip,
        dt_s: 5e-4,
    }
}

#[test]
fn a_cutoff_below_the_slip_bandwidth_is_warned_about() {
    let slips = slips_of(&[10; 12], 1e-6);
    let w = smear_warning(50.0, 2000.0, &slips).expect("50 Hz smears 10-sample slips");
    assert!(w.contains("at least 300 Hz"), "{w}");
    assert!(w.contains("10 samples"), "{w}");
    assert!(smear_warning(400.0, 2000.0, &slips).is_none());
    assert!(smear_warning(300.0, 2000.0, &slips).is_none());
    // Slips too short for any cutoff below Nyquist: the bound is named.
    let w = smear_warning(50.0, 2000.0, &slips_of(&[1; 5], 1e-6)).unwrap();
    assert!(w.contains("at least 900 Hz"), "{w}");
    assert!(smear_warning(50.0, 2000.0, &slips_of(&[], 1e-6)).is_none());
}

#[test]
fn short_slips_set_the_cutoff_over_the_crossover() {
    // Slips of 4 samples ask for 750 Hz; on a white recording the
    // crossover is absent, so the slips set the cutoff.
    let (n, dt) = (10_000, 5e-4);
    let mut rng = Rng::new(3);
    let x: Vec<f64> = (0..n).map(|_| 1e-6 * rng.normal()).collect();
    let slips = slips_of(&[4; 9], 1e-6);
    let choice = choose_filter(&x, dt, &slips, &FilterSettings::default()).unwrap();
    assert_eq!(choice.cutoff_hz, 750.0);
    assert!(
        choice.reason.contains("which sets the cutoff"),
        "{}",
        choice.reason
    );
}

#[test]
fn bad_recordings_are_errors() {
    let slips = slips_of(&[10], 1e-6);
    assert_eq!(
        choose_filter(&[0.0; 10], 5e-4, &slips, &FilterSettings::default()),
        Err(ConditioningError::TooShort { len: 10, min: 64 })
    );
    let mut x = vec![0.0; 100];
    x[42] = f64::NAN;
    let e = choose_filter(&x, 5e-4, &slips, &FilterSettings::default()).unwrap_err();
    assert!(e.to_string().contains("sample 42"), "{e}");
}
