//! The two-threshold detector on velocities with known motions, the
//! force-to-velocity step on a clean sawtooth, and the ENS Lyon recordings.

use super::*;

const DT: f64 = 1e-3;

/// A stepped velocity: `(from, to, m/s)` runs on a rest of ±10 µm/s.
fn stepped(n: usize, runs: &[(usize, usize, f64)]) -> Vec<f64> {
    let mut v: Vec<f64> = (0..n)
        .map(|i| if i % 2 == 0 { 10e-6 } else { -10e-6 })
        .collect();
    for &(a, b, speed) in runs {
        v[a..b].fill(speed);
    }
    v
}

#[test]
fn a_stepped_velocity_gives_exactly_its_motions() {
    let v = stepped(
        1000,
        &[
            // A motion: 100 µm/s (above noise) around 1 mm/s (event).
            (98, 100, 100e-6),
            (100, 108, 1e-3),
            (108, 112, 200e-6),
            // A motion backwards (|v| counts): exactly at the event level.
            (300, 305, -400e-6),
            // Above noise for 20 samples but never reaching event: creep.
            (500, 520, 300e-6),
            // A last motion, 700..740.
            (700, 740, 2e-3),
        ],
    );
    let m = detect(&v, 10.0, DT, &Thresholds::default()).expect("valid");
    let spans: Vec<(usize, usize)> = m.motions.iter().map(|m| (m.start, m.stop)).collect();
    assert_eq!(spans, vec![(98, 112), (300, 305), (700, 740)]);
    assert!((m.motions[0].start_s - 10.098).abs() < 1e-12);
    assert!((m.motions[0].stop_s - 10.112).abs() < 1e-12);
    assert_eq!(m.motions[0].peak_m_per_s, 1e-3);
    assert!(m.motions.iter().all(|m| !m.censored));
    let close = |a: &[f64], b: &[f64]| {
        a.len() == b.len() && a.iter().zip(b).all(|(a, b)| (a - b).abs() < 1e-12)
    };
    assert!(
        close(&m.motion_times_s, &[0.014, 0.005, 0.040]),
        "{:?}",
        m.motion_times_s
    );
    assert!(
        close(&m.stick_times_s, &[0.188, 0.395]),
        "{:?}",
        m.stick_times_s
    );
    assert!((m.median_motion_s.expect("motions") - 0.014).abs() < 1e-12);
    assert!((m.median_stick_s.expect("sticks") - 0.2915).abs() < 1e-12);
    assert!((m.stick_fraction - (1.0 - 59.0 / 1000.0)).abs() < 1e-12);
}

#[test]
fn a_run_above_noise_that_never_reaches_event_is_not_a_motion() {
    let v = stepped(300, &[(50, 250, 399e-6)]);
    let m = detect(&v, 0.0, DT, &Thresholds::default()).expect("valid");
    assert!(m.motions.is_empty());
    assert_eq!(m.stick_fraction, 1.0);
    assert_eq!((m.median_motion_s, m.median_stick_s), (None, None));
    // Lower the event threshold below the run: now it is one.
    let t = Thresholds {
        event_m_per_s: 399e-6,
        ..Thresholds::default()
    };
    let m = detect(&v, 0.0, DT, &t).expect("valid");
    assert_eq!(m.motions.len(), 1);
}

#[test]
fn motions_cut_by_the_ends_are_censored() {
    let v = stepped(100, &[(0, 5, 1e-3), (40, 50, 1e-3), (90, 100, 1e-3)]);
    let m = detect(&v, 0.0, DT, &Thresholds::default()).expect("valid");
    let censored: Vec<bool> = m.motions.iter().map(|m| m.censored).collect();
    assert_eq!(censored, vec![true, false, true]);
    assert_eq!(m.motion_times_s.len(), 1);
    assert_eq!(m.stick_times_s.len(), 2);
    assert!((m.stick_fraction - 0.75).abs() < 1e-12);
}

#[test]
fn bad_settings_and_samples_are_refused_naming_them() {
    let v = vec![0.0; 10];
    let field = |r: Result<Motions, MotionError>| match r {
        Err(MotionError::InvalidSetting { field, .. }) => field,
        other => panic!("{other:?}"),
    };
    let t = |noise, event| Thresholds {
        noise_m_per_s: noise,
        event_m_per_s: event,
    };
    assert_eq!(field(detect(&v, 0.0, DT, &t(0.0, 1.0))), "noise_m_per_s");
    assert_eq!(
        field(detect(&v, 0.0, DT, &t(f64::NAN, 1.0))),
        "noise_m_per_s"
    );
    assert_eq!(field(detect(&v, 0.0, DT, &t(1.0, 0.5))), "event_m_per_s");
    assert_eq!(field(detect(&v, 0.0, 0.0, &Thresholds::default())), "dt_s");
    assert_eq!(
        field(detect(&v, f64::INFINITY, DT, &Thresholds::default())),
        "t0_s"
    );
    let mut bad = v.clone();
    bad[3] = f64::NAN;
    assert!(matches!(
        detect(&bad, 0.0, DT, &Thresholds::default()),
        Err(MotionError::NonFiniteSample { index: 3, .. })
    ));
    let rig = |k, s| SpringSlider {
        stiffness_n_per_m: k,
        puller_speed_m_per_s: 1e-4,
        force_scale_n: s,
    };
    let tv = TvSettings::new(1e-3);
    let th = Thresholds::default();
    assert_eq!(
        field_of(motions_from_force(&v, 0.0, DT, &rig(-1.0, 1.0), &tv, &th)),
        "stiffness_n_per_m"
    );
    assert_eq!(
        field_of(motions_from_force(&v, 0.0, DT, &rig(1.0, 0.0), &tv, &th)),
        "force_scale_n"
    );
    assert!(matches!(
        motions_from_force(&v, 0.0, DT, &rig(1.0, 1.0), &TvSettings::new(-1.0), &th),
        Err(MotionError::Condition(_))
    ));
}

fn field_of(r: Result<ForceMotions, MotionError>) -> &'static str {
    match r {
        Err(MotionError::InvalidSetting { field, .. }) => field,
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_clean_sawtooth_force_gives_its_slips_as_motions() {
    // k = 100 N/m pulled at 1 mm/s: sticking, F rises by k·V·dt = 1e-4 N a
    // sample; a slip drops it by 0.02 N over 4 samples, v = V + 0.005/(k·dt)
    // = 51 mm/s. Slips start at samples 300, 800 and 1300.
    let rig = SpringSlider {
        stiffness_n_per_m: 100.0,
        puller_speed_m_per_s: 1e-3,
        force_scale_n: 1.0,
    };
    let n = 1600;
    let mut f = vec![1.0; n];
    for i in 1..n {
        let slipping = [300, 800, 1300].iter().any(|&s| i > s && i <= s + 4);
        f[i] = f[i - 1] + if slipping { -0.005 } else { 1e-4 };
    }
    // λ tiny: the denoised force is the force (to 1e-8, well inside the
    // slips' 5e-3 per sample), so the motions are the slips' intervals.
    let r = motions_from_force(
        &f,
        0.0,
        DT,
        &rig,
        &TvSettings::new(1e-9),
        &Thresholds::default(),
    )
    .expect("clean force");
    let spans: Vec<(usize, usize)> = r
        .motions
        .motions
        .iter()
        .map(|m| (m.start, m.stop))
        .collect();
    assert_eq!(spans, vec![(300, 304), (800, 804), (1300, 1304)]);
    assert_eq!(r.velocity_m_per_s.len(), n - 1);
    assert!(
        (r.velocity_m_per_s[100]).abs() < 1e-9,
        "sticking: {}",
        r.velocity_m_per_s[100]
    );
    assert!((r.velocity_m_per_s[301] - 0.051).abs() < 1e-6);
    assert!(r.denoised.relative_gap <= 1e-9);
}

/// A recording of `fixtures/colas2019/` (t_s, force_over_weight).
fn recording(name: &str) -> (Vec<f64>, Vec<f64>) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/colas2019")
        .join(name);
    let text = std::fs::read_to_string(&path).expect("the recording");
    let mut t = Vec::new();
    let mut f = Vec::new();
    for line in text.lines().skip(1) {
        let (a, b) = line.split_once(',').expect("two columns");
        t.push(a.parse::<f64>().expect("time"));
        f.push(b.parse::<f64>().expect("force"));
    }
    (t, f)
}

/// The ENS Lyon rig (k = 168 N/m, m = 30.7 g, force over weight) at
/// `speed`, with λ from the recording's noise by `lambda_for_motions`.
fn colas(name: &str, speed: f64) -> (f64, f64, ForceMotions) {
    let (t, f) = recording(name);
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    let rig = SpringSlider {
        stiffness_n_per_m: 168.0,
        puller_speed_m_per_s: speed,
        force_scale_n: 0.0307 * 9.81,
    };
    let thresholds = Thresholds::default();
    let sigma = crate::condition::tv::noise_level(&f).expect("samples");
    let lambda = lambda_for_motions(sigma, dt, &rig, &thresholds);
    let found = motions_from_force(&f, t[0], dt, &rig, &TvSettings::new(lambda), &thresholds)
        .expect("motions");
    (sigma, lambda, found)
}

/// What the method gives on a recording: (motions, censored, stick
/// fraction, median stick s, median motion s).
struct Found {
    motions: usize,
    censored: usize,
    stick_fraction: f64,
    median_stick_s: f64,
    median_motion_s: f64,
}

fn check(name: &str, speed: f64, want: Found) {
    let (sigma, lambda, r) = colas(name, speed);
    let m = &r.motions;
    let got = format!(
        "{name}: σ {sigma:.4e}, λ {lambda:.4}, {} iterations, gap {:.1e}, {} motions ({} censored), \
         stick fraction {:.4}, median stick {:?} s, median motion {:?} s",
        r.denoised.iterations,
        r.denoised.relative_gap,
        m.motions.len(),
        m.motions.iter().filter(|m| m.censored).count(),
        m.stick_fraction,
        m.median_stick_s,
        m.median_motion_s
    );
    assert!(r.denoised.relative_gap <= 1e-9, "{got}");
    // Counts within 2 and times within 5 %: a threshold crossing at the
    // edge of rounding may move one motion, while a wrong velocity (sign,
    // scale, an off-by-one interval) or a detector that did not widen the
    // runs to the noise threshold changes these by far more.
    assert!(m.motions.len().abs_diff(want.motions) <= 2, "{got}");
    let censored = m.motions.iter().filter(|m| m.censored).count();
    assert_eq!(censored, want.censored, "{got}");
    assert!(
        (m.stick_fraction - want.stick_fraction).abs() < 0.005,
        "{got}"
    );
    let near = |a: Option<f64>, b: f64| a.is_some_and(|a| (a / b - 1.0).abs() < 0.05);
    assert!(near(m.median_stick_s, want.median_stick_s), "{got}");
    assert!(near(m.median_motion_s, want.median_motion_s), "{got}");
}

#[test]
fn the_ens_lyon_recording_at_42_um_per_s_sticks_96_percent_of_the_time() {
    // σ = 7.18e-4 (of the force over weight), λ = 0.173; stick–slip: 42
    // motions in 60 s, a median stick of 1.35 s (the spring loads by
    // k·V·1.35 s = 9.5 mN, 3 % of the weight) and a median motion of 60 ms.
    check(
        "k168Nm_v42_first60s.csv",
        42e-6,
        Found {
            motions: 42,
            censored: 1,
            stick_fraction: 0.9556,
            median_stick_s: 1.347,
            median_motion_s: 0.0605,
        },
    );
}

#[test]
fn the_ens_lyon_recording_at_4300_um_per_s_nearly_slides() {
    // σ = 1.08e-3, λ = 0.389: near the transition to steady sliding the
    // slider stops for a few milliseconds between motions of 0.26 to 1 s;
    // it sticks 1.3 % of the time.
    check(
        "k168Nm_v4300.csv",
        4300e-6,
        Found {
            motions: 8,
            censored: 2,
            stick_fraction: 0.0133,
            median_stick_s: 0.006,
            median_motion_s: 0.40375,
        },
    );
}

#[test]
fn the_ens_lyon_recording_at_1100_um_per_s_sticks_7_percent_of_the_time() {
    check(
        "k168Nm_v1100.csv",
        1100e-6,
        Found {
            motions: 59,
            censored: 2,
            stick_fraction: 0.0702,
            median_stick_s: 0.01075,
            median_motion_s: 0.1685,
        },
    );
}
