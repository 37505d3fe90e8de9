//! Twins made by the virtual rig ([`crate::acquire::emulate`]) to look like
//! the paper-on-paper recordings of issue 12: a 12 g slider on a 3500 N/m
//! spring at 2 kHz, slips of 5–20 samples, white noise whose
//! central-difference velocity is half the peak slip speed, impulsive
//! noise, drift, hum, 16-bit quantisation, and a static limit drawn anew
//! at every stick (events of many sizes). Each twin is identified as a
//! user would: despiked (Hampel) to find the samples the cost leaves out,
//! back-solved for the starting branch, then fitted by output error.

use super::*;
use crate::acquire::emulate::{emulate, EmulateSpec, EmulatedLaw, SensorModel};
use crate::condition::hampel::Hampel;
use crate::model::form::linear;
use crate::model::rig::RigFile;

const FS: f64 = 2000.0;
const TWIN_MASS: f64 = 0.012;
const TWIN_SPRING: f64 = 3500.0;
const TWIN_BELT: f64 = -100e-6;
/// The laser's gain, V/m (10 V/mm).
const GAIN: f64 = 1e4;
/// White noise of the displacement, m (5 mV at the gain).
const TWIN_SIGMA: f64 = 0.5e-6;

fn twin_rig() -> RigFile {
    let text = format!(
        "[rig]\nkind = \"block-only\"\nblock_mass_kg = {TWIN_MASS}\nk1_n_per_m = {TWIN_SPRING}\n\
         normal_force_n = {}\nmu0 = 0.4\nbelt_speed_m_per_s = {TWIN_BELT}\n\n\
         [channels.displacement]\ncolumn = \"x\"\nvolts_per_unit = {GAIN}\noffset_volts = 0.0\n",
        TWIN_MASS * G
    );
    toml::from_str(&text).unwrap()
}

/// The twins' law: static 0.4·m·g, linear weakening to 84 % of it at
/// 1.1 mm/s (about the peak slip speed).
fn twin_truth() -> Branch {
    let ts = -0.4 * TWIN_MASS * G;
    linear::branch(ts, 0.84 * ts, 1.1e-3)
}

/// The sensors: 5 mV (0.5 µm) of white noise, 0.5 mV of hum, 0.2 mV/s
/// (20 nm/s) of drift, 16 bits over ±10 V, and spikes on 0.3 % of the
/// samples of 15–30 µm (30–60 σ). The drift is ten times the default
/// sensor's: an offset d of the displacement is a spring force k·d that
/// no fit of x can tell from friction (the zero of x sets the force), here
/// 3500 N/m · 30 nm = 0.2 % of Ts at the end of the recording.
fn twin_sensor() -> SensorModel {
    SensorModel {
        noise_volts: TWIN_SIGMA * GAIN,
        drift_volts_per_s: 2e-4,
        spike_fraction: 3e-3,
        spike_volts: 30e-6 * GAIN,
        ..SensorModel::default()
    }
}

/// A twin: the measured displacement (m), the samples the despiker
/// flags, and the clean motion's stick onsets.
struct Twin {
    x: Vec<f64>,
    counted: Vec<bool>,
    onsets: Vec<usize>,
    /// Largest slip speed of the clean motion, m/s.
    peak_speed: f64,
    slips: Vec<usize>,
    /// The static limits of the recorded breakaways, N.
    statics: Vec<f64>,
}

fn make_twin(seed: u64, spread: f64, duration_s: f64) -> Twin {
    let truth = twin_truth();
    let spec = |sensor| EmulateSpec {
        rig: twin_rig(),
        rig_path: "twin.toml".into(),
        law: EmulatedLaw::Measured {
            positive: branch_spec(truth.mirrored()),
            negative: branch_spec(truth),
        },
        duration_s,
        sample_rate_hz: FS,
        settle_s: 0.25,
        rest_s: 0.0,
        seed,
        sensor,
        belt_speed_m_per_s: None,
        static_spread: spread,
    };
    let measured = emulate(&spec(twin_sensor())).unwrap();
    // The same seed draws the same static limits whatever the sensors: the
    // ideal recording is the motion itself.
    let clean = emulate(&spec(SensorModel::ideal())).unwrap();
    let x: Vec<f64> = measured.recording.channels[0]
        .values
        .iter()
        .map(|v| v / GAIN)
        .collect();
    let xc: Vec<f64> = clean.recording.channels[0]
        .values
        .iter()
        .map(|v| v / GAIN)
        .collect();
    let dt = 1.0 / FS;
    // Sticking: moving with the belt, to round-off.
    let step = TWIN_BELT * dt;
    let stick: Vec<bool> = (0..xc.len() - 1)
        .map(|k| (xc[k + 1] - xc[k] - step).abs() < 1e-6 * step.abs())
        .collect();
    let onsets: Vec<usize> = (1..stick.len())
        .filter(|&k| stick[k] && !stick[k - 1])
        .collect();
    let breakaways: Vec<usize> = (1..stick.len())
        .filter(|&k| !stick[k] && stick[k - 1])
        .collect();
    let slips: Vec<usize> = breakaways
        .iter()
        .filter_map(|&b| onsets.iter().find(|&&o| o > b).map(|&o| o - b))
        .collect();
    let peak_speed = (0..xc.len() - 1)
        .filter(|&k| !stick[k])
        .map(|k| ((xc[k + 1] - xc[k]) / dt - TWIN_BELT).abs())
        .fold(0.0, f64::max);
    let despiked = Hampel::new(7, 4.0).unwrap().apply(&x).unwrap();
    let mut counted = vec![true; x.len()];
    for &k in &despiked.replaced {
        counted[k] = false;
    }
    Twin {
        x,
        counted,
        onsets,
        peak_speed,
        slips,
        statics: measured
            .truth
            .breakaways
            .iter()
            .map(|b| b.static_force_n)
            .collect(),
    }
}

fn branch_spec(b: Branch) -> Branch {
    assert_eq!(b.form(), linear::FORM, "the twins' law is linear");
    b
}

fn twin_slider() -> PhysicalRig {
    twin_rig()
        .physical(std::path::Path::new("twin.toml"))
        .unwrap()
}

/// The plain back-solve of a twin (as [`back_solve`] of the tests above,
/// on this rig): the despiked x filtered (4th-order elliptic, zero phase),
/// differentiated twice, F = m·a + k·x on the samples slipping negative by
/// more than 3 noise levels, a linear branch fitted; its breakaway force
/// (F at the sample before each slip, averaged). Returns the fit, the
/// breakaway estimate and the speed threshold.
fn twin_back_solve(x: &[f64], cutoff_hz: f64) -> Option<(BranchFit, f64, f64)> {
    let dt = 1.0 / FS;
    let design = EllipticSpec::lowpass(4, 0.1, 60.0, cutoff_hz, FS)
        .design()
        .ok()?;
    let xf = design
        .sos
        .with_unit_dc_gain()
        .filtfilt(x, PadLen::Decay)
        .ok()?;
    let v = crate::compare::gradient(&xf, dt);
    let a = crate::compare::gradient(&v, dt);
    let mut dev: Vec<f64> = v.iter().map(|s| (s - TWIN_BELT).abs()).collect();
    dev.sort_by(f64::total_cmp);
    let threshold = 3.0 * 1.4826 * dev[dev.len() / 2];
    let (mut speed, mut force, mut breakaway) = (Vec::new(), Vec::new(), Vec::new());
    let mut slipping = false;
    for k in 10..x.len() - 10 {
        let v_rel = TWIN_BELT - v[k];
        let f = TWIN_MASS * a[k] + TWIN_SPRING * xf[k];
        if v_rel < -threshold {
            if !slipping {
                breakaway.push(TWIN_MASS * a[k - 1] + TWIN_SPRING * xf[k - 1]);
            }
            slipping = true;
            speed.push(-v_rel);
            force.push(f);
        } else {
            slipping = false;
        }
    }
    let ts = breakaway.iter().sum::<f64>() / breakaway.len().max(1) as f64;
    let fit = fit_branch(
        linear::FORM,
        &BranchData {
            speed: &speed,
            force: &force,
            weight: None,
        },
        &FitOptions::default(),
    )
    .ok()?;
    Some((fit, ts, threshold))
}

/// |Ts error| and the largest |T error| over [0, peak], both over |Ts|.
fn twin_errors(b: &Branch, peak: f64) -> (f64, f64) {
    errors(b, &twin_truth(), peak)
}

#[test]
fn the_emulated_twins_look_like_the_real_recordings() {
    let t = make_twin(1, 0.02, 1.5);
    let (lo, hi) = (
        *t.slips.iter().min().unwrap(),
        *t.slips.iter().max().unwrap(),
    );
    let spikes = t.counted.iter().filter(|c| !**c).count();
    let (smin, smax) = t.statics.iter().fold((f64::INFINITY, 0.0f64), |(a, b), s| {
        (a.min(s.abs()), b.max(s.abs()))
    });
    eprintln!(
        "twin: {} onsets, slips of {lo}–{hi} samples, peak slip speed {:.2} mm/s, velocity noise {:.2} mm/s, {spikes} samples despiked, static limits {:.4}…{:.4} N",
        t.onsets.len(),
        1e3 * t.peak_speed,
        1e3 * TWIN_SIGMA / (2f64.sqrt() / FS),
        smin,
        smax
    );
    assert!(t.onsets.len() >= 20, "{} onsets", t.onsets.len());
    assert!(lo >= 5 && hi <= 20, "slips of {lo}–{hi} samples");
    let sigma_v = TWIN_SIGMA * FS / 2f64.sqrt();
    assert!(
        sigma_v > 0.25 * t.peak_speed,
        "{sigma_v} vs {}",
        t.peak_speed
    );
    assert!(spikes > 0);
    assert!(smax > 1.05 * smin, "events of one size");
}

/// The output-error fit of twin `seed` from the back-solve's branch, the
/// restarts the clean motion's stick onsets moved by ±1 sample (a
/// segmentation right to a sample). Returns (static, curve) errors of
/// output error, and of the back-solve at its best cutoff.
fn identify_twin(seed: u64, spread: f64, per_cycle: bool) -> ((f64, f64), (f64, f64)) {
    let t = make_twin(seed, spread, 1.5);
    let ts = twin_truth().static_value().abs();
    let mut rng = Rng(100 + seed);
    let restarts: Vec<usize> = t.onsets[1..]
        .iter()
        .map(|&k| if rng.sign() > 0.0 { k + 1 } else { k - 1 })
        .collect();
    let points: Vec<(usize, [f64; 4])> = restarts
        .iter()
        .map(|&k| (k, [t.x[k], TWIN_BELT, 0.0, 0.0]))
        .collect();
    let cycles = Cycle::between(&points);
    let despiked = Hampel::new(7, 4.0).unwrap().apply(&t.x).unwrap().values;
    let mut back = (f64::INFINITY, f64::INFINITY);
    let mut start = None;
    for cutoff in [100.0, 200.0, 400.0] {
        let Some((fit, breakaway, threshold)) = twin_back_solve(&despiked, cutoff) else {
            eprintln!("seed {seed}: back-solve at {cutoff} Hz: no fit");
            continue;
        };
        let b = fitted_branch(&fit);
        let e_fit = twin_errors(&b, t.peak_speed).0;
        let e_break = (breakaway - twin_truth().static_value()).abs() / ts;
        // Over the speeds it saw (none when its threshold is above the
        // peak: the filter then smears every slip below it).
        let curve = if threshold < t.peak_speed {
            (0..=200)
                .map(|i| {
                    let v = threshold + (t.peak_speed - threshold) * i as f64 / 200.0;
                    (b.eval(v).0 - twin_truth().eval(v).0).abs()
                })
                .fold(0.0, f64::max)
                / ts
        } else {
            f64::INFINITY
        };
        eprintln!(
            "seed {seed}: back-solve at {cutoff} Hz: Ts (fit) {:.1} %, Ts (breakaway) {:.1} %, curve over {:.2}…{:.2} mm/s {:.1} %",
            100.0 * e_fit,
            100.0 * e_break,
            1e3 * threshold,
            1e3 * t.peak_speed,
            100.0 * curve
        );
        back = (back.0.min(e_fit).min(e_break), back.1.min(curve));
        if cutoff == 200.0 {
            start = Some(b);
        }
    }
    let start = start.expect("the back-solve at 200 Hz fits");
    let fit = fit_output_error(
        &twin_slider(),
        &Measurement {
            dt_s: 1.0 / FS,
            x_m: &t.x,
            y_m: None,
            counted: Some(&t.counted),
        },
        &cycles,
        BranchRole::Mirror,
        BranchRole::Free(start),
        &OutputErrorOptions {
            static_per_cycle: per_cycle,
            ..OutputErrorOptions::default()
        },
    )
    .unwrap();
    let b = fitted_branch(fit.negative.as_ref().unwrap());
    if per_cycle {
        // The fitted static limits against the emulator's.
        let limits: Vec<f64> = fit
            .cycle_reports
            .iter()
            .filter_map(|r| r.static_limit_n)
            .collect();
        let mean = limits.iter().sum::<f64>() / limits.len() as f64;
        let truth_mean = t.statics.iter().sum::<f64>() / t.statics.len() as f64;
        eprintln!(
            "seed {seed}: {} static limits fitted, mean {:.5} N against the emulator's {:.5} N, factors {:?}",
            limits.len(),
            mean,
            truth_mean,
            fit.static_factors
        );
    }
    let oe = twin_errors(&b, t.peak_speed);
    eprintln!(
        "seed {seed}, spread {spread}, per cycle {per_cycle}: output error Ts {:.2} % (± {:.2} %), curve {:.2} %, rmse {:.3} µm (noise {:.3} µm), {} cycles, {} iterations, warnings {:?}",
        100.0 * oe.0,
        100.0 * fit.negative.as_ref().unwrap().stderr["ts"] / ts,
        100.0 * oe.1,
        1e6 * fit.displacement_rmse_m,
        1e6 * fit.x_noise_m.unwrap_or(f64::NAN),
        fit.cycles,
        fit.iterations,
        fit.warnings
    );
    (oe, back)
}

#[test]
fn emulated_twins_are_identified_within_3_and_5_percent() {
    // Static and curve errors in % of |Ts| (curve: the largest error over
    // 0 … the peak slip speed for output error; over the back-solve's own
    // speeds, threshold … peak, for it), output error started from the
    // back-solve at 200 Hz; the back-solve's best of its fitted static
    // value and breakaway force, and of 100, 200 and 400 Hz (a choice made
    // with the truth, which a user cannot make). Measured:
    //
    //   spread  seed  per cycle  output error     back-solve (best)
    //   0       1     no         0.16 / 0.16      3.4 / 2.1
    //   0       2     no         0.15 / 0.19      3.7 / 2.1
    //   0       3     no         0.04 / 0.10      3.6 / 1.7
    //   2 %     1     no         0.29 / 1.80      0.8 / 7.6
    //   2 %     2     no         0.23 / 1.78      0.8 / 6.9
    //   2 %     3     no         0.59 / 2.45      0.6 / 3.3
    //   5 %     1     yes        0.05 / 1.00      0.5 / 1.6
    //   5 %     2     yes        0.40 / 0.59      0.3 / 3.5
    //   5 %     3     yes        0.29 / 0.42      3.1 / 4.4
    //   5 %     1     no         1.67 / 18.4      (flagged: residuals 1.2 σ)
    //
    // The back-solve at one fixed cutoff is far worse than its best: at
    // 200 Hz its fitted Ts is 6–10 % off and its breakaway 10–13 %, at
    // 400 Hz the breakaway 32–40 %. With a 5 % spread one static limit
    // cannot fit every cycle: the fit says so (its residuals are 1.2 times
    // the noise) and `static_per_cycle` fits one per cycle.
    for (seed, spread, per_cycle) in [
        (1, 0.05, true),
        (2, 0.05, true),
        (3, 0.05, true),
        (1, 0.05, false),
        (1, 0.0, false),
        (2, 0.0, false),
        (3, 0.0, false),
        (1, 0.02, false),
        (2, 0.02, false),
        (3, 0.02, false),
    ] {
        let ((ts, curve), (bts, bcurve)) = identify_twin(seed, spread, per_cycle);
        eprintln!(
            "seed {seed}: output error {:.2} % / {:.2} %, back-solve {:.1} % / {:.1} %",
            100.0 * ts,
            100.0 * curve,
            100.0 * bts,
            100.0 * bcurve
        );
        if per_cycle || spread < 0.05 {
            assert!(
                ts < 0.03 && curve < 0.05,
                "seed {seed}: Ts {ts}, curve {curve}"
            );
        }
    }
}
