use super::twin::{generate, Rng, Twin, TwinSpec};
use super::*;

/// Samples per twin. The stick velocity is the common slope of the
/// plateaus, whose standard error is σ·√12/√(Σ n_p³)/(V·dt); with the
/// hard twins' plateau lengths (a few hundred samples, broadly spread)
/// this is 0.24 % of V for 5-sample slips (the noisiest twin) and 0.02 %
/// for 20-sample ones at 100 000 samples, so the 1 % bound below sits
/// four standard errors out or more.
const SAMPLES: usize = 100_000;
const SEEDS: [u64; 5] = [1, 2, 3, 4, 5];

/// The detection score a true slip has by the module's rule, with the
/// true jump and noise and plateaus bounded by every true neighbour (so
/// never longer than the detector's).
fn true_score(twin: &Twin, k: usize, settings: &SlipSettings) -> f64 {
    let s = &twin.slips;
    let n = twin.x.len();
    let cap = settings.max_window_samples;
    let prev_end = if k == 0 { 0 } else { s[k - 1].end };
    let next_start = if k + 1 < s.len() { s[k + 1].start } else { n };
    let nb = (s[k].start - prev_end.max(s[k].start.saturating_sub(cap))) as f64;
    let na = (next_start.min(s[k].end + cap) - s[k].end) as f64;
    if nb < 1.0 || na < 1.0 {
        return 0.0;
    }
    s[k].jump_m.abs() / (twin.effective_sigma() * (1.0 / nb + 1.0 / na).sqrt())
}

/// Matches detected events one-to-one to true slips: each event, in order
/// of score, takes the nearest unmatched true slip whose centre lies within
/// d/2 + 10 + 25·(σ/J)² samples of its own. A weak slip's location is
/// uncertain by about (σ/J)² samples (the change-point estimate of a step J
/// in noise σ), so the tolerance widens with it; for J ≥ σ it is at most
/// 35 samples past the half-duration, less than the plateaus between the
/// twins' slips. Returns, per event, the matched true slip.
fn match_events(twin: &Twin, events: &[SlipEvent]) -> Vec<Option<usize>> {
    let sigma = twin.effective_sigma();
    let centre = |a: usize, b: usize| 0.5 * (a + b) as f64;
    let mut taken = vec![false; twin.slips.len()];
    let mut out = vec![None; events.len()];
    let mut order: Vec<usize> = (0..events.len()).collect();
    order.sort_by(|&a, &b| events[b].score.total_cmp(&events[a].score));
    for k in order {
        let e = &events[k];
        let c = centre(e.start, e.end);
        let best = twin
            .slips
            .iter()
            .enumerate()
            .filter(|(j, t)| {
                let tol = 0.5 * (t.end - t.start) as f64 + 10.0 + 25.0 * (sigma / t.jump_m).powi(2);
                !taken[*j] && (centre(t.start, t.end) - c).abs() <= tol
            })
            .min_by(|a, b| {
                let da = (centre(a.1.start, a.1.end) - c).abs();
                let db = (centre(b.1.start, b.1.end) - c).abs();
                da.total_cmp(&db)
            })
            .map(|(j, _)| j);
        if let Some(j) = best {
            taken[j] = true;
        }
        out[k] = best;
    }
    out
}

#[derive(Default, Debug)]
struct Tally {
    strong: usize,
    strong_found: usize,
    marginal: usize,
    marginal_found: usize,
    false_events: usize,
    located: usize,
    within_one: usize,
    worst_offset: usize,
}

fn check_twin(slip_samples: f64, seed: u64, tally: &mut Tally) {
    let spec = TwinSpec::hard(slip_samples, SAMPLES, seed);
    let twin = generate(&spec);
    // The hard feature: the velocity noise is at least the median event's
    // peak slip speed.
    let omega = PI / (slip_samples * spec.dt_s);
    let median_peak = 10e-6 * omega;
    assert!(spec.sigma_m / (2f64.sqrt() * spec.dt_s) >= 0.99 * median_peak);
    // Nominal belt speed 3 % off the true stick velocity.
    let nominal = 1.03 * twin.stick_m_per_s;
    let settings = SlipSettings::default();
    let slips = detect_slips(&twin.x, spec.dt_s, nominal, &settings).unwrap();
    assert_eq!(slips.verdict, Verdict::StickSlip, "seed {seed}");
    let sigma = twin.effective_sigma();

    // Stick velocity within 1 %; σ within 20 % of the Gaussian σ.
    let v = slips.stick_velocity_m_per_s;
    let err = (v / twin.stick_m_per_s - 1.0).abs();
    assert!(err < 0.01, "d {slip_samples} seed {seed}: v {v} err {err}");

    let sigma_err = (slips.sigma_m / spec.sigma_m - 1.0).abs();
    assert!(sigma_err < 0.2, "σ {} vs {}", slips.sigma_m, spec.sigma_m);

    // Precision: every event is a true slip (none is a spike or noise).
    let matched = match_events(&twin, &slips.events);
    let mut found = vec![false; twin.slips.len()];
    for (e, m) in slips.events.iter().zip(&matched) {
        let Some(k) = *m else {
            tally.false_events += 1;
            eprintln!("d {slip_samples} seed {seed}: false event {e:?}");
            continue;
        };
        found[k] = true;
        assert_eq!(e.direction, SlipDirection::Negative);
        // Location, judged on slips that fix their own bounds: J ≥ 4σ√d,
        // where the Cramér–Rao bound of an onset, σ·√(8d)/(πJ), is below a
        // quarter of a sample; the rest of the ±1 is the rounding of a
        // continuous onset to a sample and the soft start of a half cosine
        // (its first sample moves by J·π²/(4d²)).
        let t = twin.slips[k];
        if t.jump_m.abs() >= 4.0 * sigma * slip_samples.sqrt() {
            let offset = e.start.abs_diff(t.start).max(e.end.abs_diff(t.end));
            tally.located += 1;
            tally.within_one += usize::from(offset <= 1);
            tally.worst_offset = tally.worst_offset.max(offset);
        }
    }
    // Recall: a slip whose true score clears the threshold by 3.5 (its
    // measured score is the true one ± 1 standard normal, so a miss would
    // be a 3.5σ event: 2e−4 each) is always found.
    for (k, t) in twin.slips.iter().enumerate() {
        let z = true_score(&twin, k, &settings);
        if z >= settings.threshold + 3.5 {
            tally.strong += 1;
            tally.strong_found += usize::from(found[k]);
            if !found[k] {
                eprintln!("d {slip_samples} seed {seed}: missed {t:?} score {z:.1}");
            }
        } else if z >= settings.threshold {
            tally.marginal += 1;
            tally.marginal_found += usize::from(found[k]);
        }
    }
    // Spikes: nearly all rejected (a spike inside a fast slip may be taken
    // for a slip sample), and few false alarms.
    let placed = twin.spikes.len();
    let rejected = slips.spikes_rejected();
    assert!(
        rejected as f64 >= 0.9 * placed as f64 && rejected as f64 <= 1.1 * placed as f64 + 5.0,
        "spikes {rejected} of {placed}"
    );
}

/// Without drift, the stick velocity's standard error is honest: the
/// estimate lies within four of them. (A drift is indistinguishable from a
/// stick-velocity offset over a stick; the hard twins' drift shifts the
/// estimate by up to about 0.2 %, more than the statistical error of the
/// longest-plateau twins, so this check runs drift-free.)
fn check_uncertainty(slip_samples: f64) {
    let mut spec = TwinSpec::hard(slip_samples, SAMPLES / 2, 99);
    spec.drift_m = 0.0;
    let twin = generate(&spec);
    let slips = detect_slips(
        &twin.x,
        spec.dt_s,
        1.03 * twin.stick_m_per_s,
        &SlipSettings::default(),
    )
    .unwrap();
    let (v, sd) = (
        slips.stick_velocity_m_per_s,
        slips.stick_velocity_sd_m_per_s,
    );
    assert!(
        (v - twin.stick_m_per_s).abs() < 4.0 * sd,
        "d {slip_samples}: v {v} ± {sd} against {}",
        twin.stick_m_per_s
    );
    // And it is the plateau-slope error, σ·√12/√(Σ n³)/dt, within −20 %
    // (σ and the plateaus are estimates) and a factor 2 (the plateaus are
    // cut where weak slips hide, which shortens them).
    let expected =
        twin.effective_sigma() * 12f64.sqrt() / true_plateau_cubes(&twin).sqrt() / spec.dt_s;
    assert!(
        sd > 0.8 * expected && sd < 2.0 * expected,
        "sd {sd} expected {expected}"
    );
}

/// Σ n³ over the plateaus between the true slips.
fn true_plateau_cubes(twin: &Twin) -> f64 {
    let mut lo = 0;
    let mut sum = 0.0;
    for t in &twin.slips {
        sum += (t.start.saturating_sub(lo) as f64).powi(3);
        lo = t.end;
    }
    sum + ((twin.x.len() - lo) as f64).powi(3)
}

fn check_duration(slip_samples: f64) {
    check_uncertainty(slip_samples);
    let mut tally = Tally::default();
    for seed in SEEDS {
        check_twin(slip_samples, seed, &mut tally);
    }
    eprintln!("d = {slip_samples}: {tally:?}");
    assert_eq!(tally.false_events, 0, "{tally:?}");
    assert_eq!(tally.strong_found, tally.strong, "{tally:?}");
    assert!(tally.strong > 200, "{tally:?}");
    // Near the threshold (true score 5–8.5) a fair share is found, and
    // events of many sizes are present.
    assert!(tally.marginal > 10, "{tally:?}");
    assert!(
        tally.marginal_found as f64 >= 0.4 * tally.marginal as f64,
        "{tally:?}"
    );
    // ±1 sample at both ends for 85 % of the slips that fix their own
    // bounds, never worse than 3.
    assert!(tally.located >= 40, "{tally:?}");
    assert!(
        tally.within_one as f64 >= 0.85 * tally.located as f64,
        "{tally:?}"
    );
    assert!(tally.worst_offset <= 3, "{tally:?}");
}

#[test]
fn twins_with_5_sample_slips() {
    check_duration(5.0);
}

#[test]
fn twins_with_8_sample_slips() {
    check_duration(8.0);
}

#[test]
fn twins_with_12_sample_slips() {
    check_duration(12.0);
}

#[test]
fn twins_with_20_sample_slips() {
    check_duration(20.0);
}

#[test]
fn the_twins_are_exact_and_have_events_of_many_sizes() {
    let twin = generate(&TwinSpec::hard(12.0, SAMPLES, 1));
    // Exact: between slips the noise-free x falls at the stick velocity
    // (the puller speed), and across each slip s = x + V·t rises by the
    // slip's jump, whatever its size (to round-off of a 1e−3 m signal).
    let step = twin.stick_m_per_s * twin.spec.dt_s;
    let s: Vec<f64> = (0..twin.clean.len())
        .map(|i| twin.clean[i] - step * i as f64)
        .collect();
    let mut lo = 0;
    for t in &twin.slips {
        for i in lo..t.start.saturating_sub(1) {
            assert!((s[i + 1] - s[i]).abs() < 1e-15, "{i}");
        }
        let jump = s[t.end] - s[t.start - 1];
        assert!((jump / t.jump_m - 1.0).abs() < 1e-9, "{t:?}: {jump}");
        lo = t.end;
    }
    // The jumps span more than a factor 10, and small ones lie at the
    // detection threshold.
    let jumps: Vec<f64> = twin.slips.iter().map(|s| s.jump_m).collect();
    let (lo, hi) = jumps
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(a, b), &j| (a.min(j), b.max(j)));
    assert!(hi / lo > 10.0, "{lo} {hi}");
    let settings = SlipSettings::default();
    let near = (0..twin.slips.len())
        .filter(|&k| {
            let z = true_score(&twin, k, &settings);
            (3.0..8.0).contains(&z)
        })
        .count();
    assert!(near >= 3, "{near}");
}

fn white(n: usize, sigma: f64, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    (0..n).map(|_| sigma * rng.normal()).collect()
}

#[test]
fn a_rig_at_rest_is_no_motion() {
    // x constant + white noise, quantisation, spikes and a slow drift; the
    // belt's nominal speed says 1.1 mm/s.
    let n = 30_000;
    let sigma = 1e-6;
    let mut rng = Rng::new(11);
    let mut x: Vec<f64> = white(n, sigma, 7)
        .iter()
        .enumerate()
        .map(|(i, w)| -4e-4 + w + 2e-6 * (2.0 * PI * i as f64 / n as f64).sin())
        .collect();
    for _ in 0..150 {
        let i = rng.below(n);
        x[i] += 30.0 * sigma * if rng.uniform() < 0.5 { 1.0 } else { -1.0 };
    }
    for v in &mut x {
        *v = 0.5e-6 * (*v / 0.5e-6).round();
    }
    let slips = detect_slips(&x, 5e-4, -1.1e-3, &SlipSettings::default()).unwrap();
    assert!(
        matches!(slips.verdict, Verdict::NoMotion { .. }),
        "{:?}",
        slips.verdict
    );
    let reason = slips.verdict.reason().unwrap();
    assert!(reason.contains("nothing moved"), "{reason}");
    assert!(slips.events.is_empty());
    assert!(slips.stick_velocity_m_per_s.abs() < 1e-5);
    assert!((slips.sigma_m / sigma - 1.0).abs() < 0.2);
    assert!(slips.spikes_rejected() >= 140);
}

#[test]
fn steady_sliding_is_steady_sliding() {
    // The block slides at the belt speed without sticking: x is the
    // kinetic-equilibrium constant plus the spring–mass's response to the
    // fluctuating friction of a rough track (a resonance at ω, here a
    // 40-sample period, about 5 σ rms) plus sensor noise.
    let n = 30_000;
    let sigma = 1e-6;
    let noise = white(n, sigma, 3);
    let mut rng = Rng::new(5);
    let (r, theta) = (0.98_f64, 2.0 * PI / 40.0);
    let (a1, a2) = (2.0 * r * theta.cos(), -r * r);
    let (mut y1, mut y2) = (0.0, 0.0);
    // AR(2) variance σ_e²·(1 − a2)/((1 + a2)·((1 − a2)² − a1²)).
    let drive = 5.0 * sigma * ((1.0 + a2) * ((1.0 - a2).powi(2) - a1 * a1) / (1.0 - a2)).sqrt();
    let x: Vec<f64> = (0..n)
        .map(|i| {
            let y = a1 * y1 + a2 * y2 + drive * rng.normal();
            y2 = y1;
            y1 = y;
            -4e-4 + y + noise[i]
        })
        .collect();
    let slips = detect_slips(&x, 5e-4, -1.1e-3, &SlipSettings::default()).unwrap();
    assert!(
        matches!(slips.verdict, Verdict::SteadySliding { .. }),
        "{:?}",
        slips.verdict
    );
    assert!(slips
        .verdict
        .reason()
        .unwrap()
        .contains("slides without sticking"));
    assert!(slips.events.is_empty());
    assert!(slips.fluctuation_ratio > FLUCTUATION_LIMIT);
}

#[test]
fn a_harmonic_oscillation_that_never_sticks_is_steady_sliding() {
    // x oscillates about the kinetic equilibrium with amplitude A and
    // A·ω = V/2: the block's velocity on the track, V + ẋ, never falls
    // below V/2, so x never moves with the belt.
    let (n, dt, v) = (20_000, 5e-4, 1.1e-3);
    let omega = 2.0 * PI / (100.0 * dt);
    let amplitude = 0.5 * v / omega;
    let noise = white(n, 0.5e-6, 9);
    let x: Vec<f64> = (0..n)
        .map(|i| -4e-4 + amplitude * (omega * i as f64 * dt).sin() + noise[i])
        .collect();
    let slips = detect_slips(&x, dt, -v, &SlipSettings::default()).unwrap();
    assert!(
        matches!(slips.verdict, Verdict::SteadySliding { .. }),
        "{:?}",
        slips.verdict
    );
}

#[test]
fn a_block_stuck_throughout_is_stuck() {
    let (n, dt, belt) = (10_000, 5e-4, -1e-3);
    let noise = white(n, 1e-6, 4);
    let x: Vec<f64> = (0..n).map(|i| belt * dt * i as f64 + noise[i]).collect();
    let slips = detect_slips(&x, dt, 0.97 * belt, &SlipSettings::default()).unwrap();
    assert!(
        matches!(slips.verdict, Verdict::Stuck { .. }),
        "{:?}",
        slips.verdict
    );
    assert!((slips.stick_velocity_m_per_s / belt - 1.0).abs() < 1e-3);
}

#[test]
fn bad_input_is_an_error_naming_the_sample() {
    let s = SlipSettings::default();
    assert_eq!(
        detect_slips(&[], 1e-3, -1e-3, &s),
        Err(SlipError::TooShort {
            len: 0,
            min: MIN_SAMPLES
        })
    );
    assert_eq!(
        detect_slips(&[0.0; 15], 1e-3, -1e-3, &s),
        Err(SlipError::TooShort {
            len: 15,
            min: MIN_SAMPLES
        })
    );
    let mut x = vec![0.0; 100];
    x[37] = f64::NAN;
    let e = detect_slips(&x, 1e-3, -1e-3, &s).unwrap_err();
    assert!(matches!(e, SlipError::NonFinite { index: 37, .. }), "{e:?}");
    assert!(e.to_string().contains("sample 37"), "{e}");
    x[37] = 0.0;
    x[3] = f64::INFINITY;
    assert!(matches!(
        detect_slips(&x, 1e-3, -1e-3, &s),
        Err(SlipError::NonFinite { index: 3, .. })
    ));
    x[3] = 0.0;
    let e = detect_slips(&x, 0.0, -1e-3, &s).unwrap_err();
    assert!(e.to_string().contains("dt_s"), "{e}");
    let e = detect_slips(&x, 1e-3, f64::NAN, &s).unwrap_err();
    assert!(e.to_string().contains("belt_m_per_s"), "{e}");
    let bad = SlipSettings {
        threshold: -1.0,
        ..s
    };
    let e = detect_slips(&x, 1e-3, -1e-3, &bad).unwrap_err();
    assert!(e.to_string().contains("threshold"), "{e}");
}

fn event(start: usize, duration: usize) -> SlipEvent {
    SlipEvent {
        start,
        end: start + duration,
        direction: SlipDirection::Negative,
        jump_m: 1e-5,
        level_before_m: 0.0,
        level_after_m: 1e-5,
        plateau_before: 100,
        plateau_after: 100,
        score: 50.0,
    }
}

#[test]
fn fit_range_is_never_empty() {
    for d in 1..=400 {
        for smear in (0..=64).chain([100, 1000, usize::MAX / 2, usize::MAX]) {
            let e = event(1000, d);
            let r = fit_range(&e, smear);
            assert!(!r.is_empty(), "d {d} smear {smear}");
            assert!(r.start >= e.start && r.end <= e.end);
            // Symmetric, and at least the middle third.
            assert_eq!(r.start - e.start, e.end - r.end);
            assert!(3 * r.len() >= d, "d {d} smear {smear}: {r:?}");
        }
    }
    // A long slip loses the smear plus a tenth of itself at each end.
    assert_eq!(fit_range(&event(0, 100), 5), 15..85);
    // A short slip under a wide smear keeps its middle third.
    assert_eq!(fit_range(&event(0, 9), 20), 3..6);
    assert_eq!(fit_range(&event(0, 1), 20), 0..1);
    assert_eq!(fit_range(&event(0, 2), 20), 0..2);
}

#[test]
fn spikes_are_one_or_two_samples_that_return_and_slips_are_not() {
    // A plateau, a 1-sample step, a fast 4-sample ramp, a plateau; spikes
    // of one and two samples, one of them right before the ramp.
    let mut s = vec![0.0; 60];
    for v in &mut s[20..] {
        *v = 10.0;
    }
    for (k, v) in s[40..44].iter_mut().enumerate() {
        *v = 10.0 + 10.0 * (k + 1) as f64 / 5.0;
    }
    for v in &mut s[44..] {
        *v = 20.0;
    }
    let mut x = s.clone();
    x[5] += 8.0;
    x[30] -= 7.0;
    x[31] -= 9.0;
    // Right before the ramp, whose first sample is 12: 19 stands 7 above
    // both neighbours.
    x[39] += 9.0;
    let marked = find_spikes(&x, 6.0);
    let got: Vec<usize> = (0..x.len()).filter(|&i| marked[i]).collect();
    assert_eq!(got, vec![5, 30, 31, 39]);
    // Replaced by the line between the samples around them.
    let clean = interpolate_over(&x, &marked);
    for (i, expected) in [(5, 0.0), (30, 10.0), (31, 10.0), (39, 11.0)] {
        assert!((clean[i] - expected).abs() < 1e-12, "{i}: {}", clean[i]);
    }
    assert!(find_spikes(&s, 6.0).iter().all(|&m| !m));
}

#[test]
fn a_noise_free_raised_cosine_is_located_exactly() {
    // Onset 200.3, arrest 207.8 (samples 201..=207 slip), jump 50σ.
    let (t0, t1) = (200.3, 207.8);
    let n = 500;
    let noise = white(n, 1e-9, 2);
    let x: Vec<f64> = (0..n)
        .map(|i| -3e-4 + 5e-8 * raised_cosine(i as f64, t0, t1) + noise[i])
        .collect();
    let noise = Noise {
        sigma: 1e-9,
        kappa: vec![1.0; 10],
    };
    let s: Vec<f64> = x.clone();
    let found = detect(&s, &noise, &SlipSettings::default(), None);
    assert_eq!(found, vec![(201, 208)]);
}

#[test]
fn a_step_between_two_samples_is_a_one_sample_slip() {
    let n = 4000;
    let sigma = 1e-6;
    let (dt, belt) = (5e-4, -2e-4);
    let noise = white(n, sigma, 8);
    let steps = [700, 1500, 2600, 3300];
    let x: Vec<f64> = (0..n)
        .map(|i| {
            let up = steps.iter().filter(|&&k| i >= k).count() as f64;
            belt * dt * i as f64 + 20.0 * sigma * up + noise[i]
        })
        .collect();
    let slips = detect_slips(&x, dt, belt, &SlipSettings::default()).unwrap();
    assert_eq!(slips.verdict, Verdict::StickSlip);
    assert_eq!(slips.events.len(), steps.len(), "{:?}", slips.events);
    // The step lies between k − 1 and k; the event is the first sample at
    // the new level, or the last at the old one when the noise makes that
    // sample look a hair's breadth into the step (±1, as everywhere).
    for (e, &k) in slips.events.iter().zip(&steps) {
        assert!(
            e.start.abs_diff(k) <= 1 && e.duration() <= 2,
            "{e:?} for {k}"
        );
    }
    for e in &slips.events {
        assert!((e.jump_m / (20.0 * sigma) - 1.0).abs() < 0.1, "{e:?}");
        assert_eq!(e.direction, SlipDirection::Negative);
    }
}

#[test]
fn the_detection_threshold_is_the_stated_rule() {
    // Steps of k standard errors of the plateau means between plateaus of
    // 400 samples (SE = σ·√(2/400)): 3 SE is never reported, 10 SE always,
    // and the reported score is the step in standard errors (± the noise
    // of one standard normal, and κ ≥ 1 can only lower it).
    let sigma = 1e-6;
    let (dt, belt) = (5e-4, -2e-4);
    let se = sigma * (2.0f64 / 400.0).sqrt();
    for (seed, k, expect) in [
        (1, 3.0, false),
        (2, 3.0, false),
        (3, 10.0, true),
        (4, 10.0, true),
    ] {
        let n = 8 * 400;
        let noise = white(n, sigma, seed);
        // Large steps at 800, 1600, 2400 (100σ) fence plateaus of 400
        // samples around a small step at 1200.
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let big = [800, 1600, 2400].iter().filter(|&&b| i >= b).count() as f64;
                let small = if i >= 1200 { k * se } else { 0.0 };
                belt * dt * i as f64 + 100.0 * sigma * big + small + noise[i]
            })
            .collect();
        let slips = detect_slips(&x, dt, belt, &SlipSettings::default()).unwrap();
        let small = slips.events.iter().find(|e| e.start.abs_diff(1200) <= 3);
        assert_eq!(
            small.is_some(),
            expect,
            "k {k} seed {seed}: {:?}",
            slips.events
        );
        if let Some(e) = small {
            assert!((e.score - k).abs() < 3.0, "{e:?}");
            // The big steps are one-sample slips (their sample is the
            // first at the new level), so the plateaus hold 399 samples.
            assert!((398..=400).contains(&e.plateau_before), "{e:?}");
            assert!((398..=400).contains(&e.plateau_after), "{e:?}");
        }
        assert_eq!(slips.events.len(), 3 + usize::from(expect));
    }
}

#[test]
fn robust_sd_is_smooth_on_quantised_noise_and_ignores_outliers() {
    // Gaussian noise quantised at 1σ: the MAD is a multiple of the
    // quantum, the clipped standard deviation follows √(σ² + q²/12).
    let mut v = white(20_000, 1.0, 6);
    for x in &mut v {
        *x = x.round();
    }
    for x in v.iter_mut().step_by(100) {
        *x = 40.0;
    }
    let sd = robust_sd(&v);
    let expected = (1.0f64 + 1.0 / 12.0).sqrt();
    assert!((sd / expected - 1.0).abs() < 0.03, "{sd}");
}

#[test]
fn the_no_plateau_guard_tells_a_staircase_from_a_slide() {
    // The guard skips detection where s steps at nearly every position.
    // On the hard twins (slips of 1 to 40 samples, a 3 % error in the
    // nominal speed) s must stay well below it, or the slips would go
    // unsearched; on a slide past the belt it must be far above it.
    let settings = SlipSettings::default();
    for slip_samples in [1.0, 5.0, 20.0, 40.0] {
        let twin = generate(&TwinSpec::hard(slip_samples, 30_000, 7));
        let dt = twin.spec.dt_s;
        let s = relative(&twin.x, 1.03 * twin.stick_m_per_s, dt);
        let noise = Noise {
            sigma: twin.effective_sigma(),
            kappa: vec![1.0; 10],
        };
        let density = step_density(&s, &noise, &settings);
        assert!(
            density < 0.6 * NO_PLATEAU_DENSITY,
            "slips of {slip_samples} samples: density {density}"
        );
    }
    // The shipped negative-belt recording's case: the block stays put
    // (σ = 5 µm) while the nominal belt runs at 33 µm per sample.
    let (n, dt, sigma) = (30_000, 1e-3, 5e-6);
    let x = white(n, sigma, 11);
    let s = relative(&x, -0.0333, dt);
    let noise = Noise {
        sigma,
        kappa: vec![1.0; 10],
    };
    let density = step_density(&s, &noise, &settings);
    assert!(density > 0.99, "density {density}");
    // And detection still says what it is.
    let slips = detect_slips(&x, dt, -0.0333, &settings).unwrap();
    assert!(
        matches!(slips.verdict, Verdict::NoMotion { .. }),
        "{:?}",
        slips.verdict
    );
    assert!(slips.stick_velocity_m_per_s.abs() < 1e-5);
}

#[test]
fn a_noise_free_curve_is_read_against_the_instruments_noise_floor() {
    // A simulation has no noise: with the instrument's σ as the floor,
    // its smooth oscillation is searched as that instrument would see it
    // (no steps, σ the floor); a floor that is not a σ is refused.
    let (n, dt, v) = (20_000, 5e-4, 1.1e-3);
    let omega = 2.0 * PI / (100.0 * dt);
    let amplitude = 0.5 * v / omega;
    let x: Vec<f64> = (0..n)
        .map(|i| -4e-4 + amplitude * (omega * i as f64 * dt).sin())
        .collect();
    let floor = 0.5e-6;
    let settings = SlipSettings {
        noise_floor_m: Some(floor),
        ..SlipSettings::default()
    };
    let slips = detect_slips(&x, dt, -v, &settings).unwrap();
    assert_eq!(slips.sigma_m, floor);
    assert!(slips.events.is_empty());
    assert!(
        matches!(slips.verdict, Verdict::SteadySliding { .. }),
        "{:?}",
        slips.verdict
    );
    for bad in [-1e-6, f64::NAN, f64::INFINITY] {
        let bad = SlipSettings {
            noise_floor_m: Some(bad),
            ..SlipSettings::default()
        };
        let e = detect_slips(&x, dt, -v, &bad).unwrap_err();
        assert!(e.to_string().contains("noise_floor_m"), "{e}");
    }
}
