//! Twin experiments built to look like real spring–slider recordings: a
//! light slider on a stiff spring (slips of a dozen samples at 2 kHz),
//! displacement noise whose differentiated velocity is comparable to the
//! slip speed, impulsive noise, drift, and a static limit that changes
//! from one stick to the next (events of many sizes). The truth is known:
//! the emulator's law and every breakaway's static limit.

use frictionlab::acquire::emulate::{emulate, EmulateSpec, EmulatedLaw, SensorModel};
use frictionlab::identify::{self, FormChoice, IdentifyOptions};
use frictionlab::model::form::double_exponential;
use frictionlab::model::rig::RigFile;

use crate::common::{rig_path, spring_slider_rig};
use crate::twin_checks;

/// Ts, A1, t1, A2, t2 of the twin's positive branch (N, N, m/s, N,
/// m/s), T+(v) = Ts + A1·exp(−v/t1) + A2·exp(−v/t2): the kinetic force at
/// zero slip 20 % below the static limit, falling by another 20 % with
/// the slip speed. The gap is wider than the static spread's range, so
/// every stick ends in a real slip.
const LAW: (f64, f64, f64, f64, f64) = (0.06, -0.022, 1.0, 0.010, 0.002);

fn truth_curve(v: f64) -> f64 {
    let (ts, a1, t1, a2, t2) = LAW;
    ts + a1 * (-v / t1).exp() + a2 * (-v / t2).exp()
}

const BELT: f64 = 1e-4;
const FS: f64 = 2000.0;
/// Displacement sensor gain, V/m.
const GAIN: f64 = 1e4;

fn twin_rig() -> RigFile {
    spring_slider_rig(0.0125, 3000.0, BELT, GAIN)
}

/// The twin at `seed`: 20 s at 2 kHz, noise σx = 0.4 µm (velocity noise
/// of central differences σx/(√2·dt) ≈ 0.57 mm/s against slip speeds of
/// about 2 mm/s), 0.2 % of samples hit by spikes of up to 5 µm, a drift
/// of 0.02 µm/s (0.4 µm over the recording, 2 % of the static
/// deflection Ts/k at its end), a static spread of 5 %.
fn twin(seed: u64) -> frictionlab::acquire::emulate::Emulated {
    let (ts, a1, t1, a2, t2) = LAW;
    let branch =
        |sign: f64| double_exponential::branch(sign * ts, sign * a1, t1, sign * a2, t2, 0.0);
    let spec = EmulateSpec {
        rig: twin_rig(),
        rig_path: rig_path(),
        law: EmulatedLaw::Measured {
            positive: branch(1.0),
            negative: branch(-1.0),
        },
        duration_s: 20.0,
        sample_rate_hz: FS,
        settle_s: 1.0,
        rest_s: 0.0,
        seed,
        sensor: SensorModel {
            noise_volts: 0.4e-6 * GAIN,
            hum_volts: 0.0,
            hum_hz: 50.0,
            drift_volts_per_s: 2e-8 * GAIN,
            adc_bits: None,
            adc_range_volts: [-10.0, 10.0],
            spike_fraction: 0.002,
            spike_volts: 5e-6 * GAIN,
        },
        belt_speed_m_per_s: Some(BELT),
        static_spread: 0.05,
    };
    emulate(&spec).unwrap()
}

#[test]
fn slips_of_a_dozen_samples_in_noise_are_found_and_fitted() {
    let ts = LAW.0;
    for seed in [1, 2, 3] {
        let e = twin(seed);
        let (s, setup) = twin_checks::ingest_auto(&e, &twin_rig(), &rig_path());
        let truth = twin_checks::true_statics(&e);
        let true_mean = truth.iter().sum::<f64>() / truth.len() as f64;
        let found = s.slips.as_ref().unwrap();
        let b = &s.segmentation.breakaway_positive;
        let mean = b.iter().sum::<f64>() / b.len() as f64;
        let model = identify::fit_recordings(
            &[(s.clone(), setup)],
            &IdentifyOptions {
                positive: FormChoice::Auto,
                ..IdentifyOptions::default()
            },
        )
        .unwrap();
        let positive = model.positive.as_ref().unwrap();
        let curve = positive.branch().unwrap();
        let [lo, hi] = positive.speed_range;
        let worst = (0..=10)
            .map(|k| {
                let v = lo + (hi - lo) * k as f64 / 10.0;
                (curve.eval(v).0 - truth_curve(v)).abs() / ts
            })
            .fold(0.0_f64, f64::max);
        let summary = &model.segments["twin"];
        eprintln!(
            "seed {seed}: {} true breakaways, {} staircase slips (durations {:?}), {} slip events; breakaway mean {mean:.5} vs {true_mean:.5} N; curve within {:.1} % of Ts over {:?}; fit samples {:?}; cutoff {:?}",
            truth.len(),
            found.events.len(),
            summary.staircase.as_ref().unwrap().duration_samples,
            s.segmentation.slip_events,
            100.0 * worst,
            positive.speed_range,
            summary.fit_samples,
            s.filter.as_ref().map(|f| (f.cutoff_hz, f.order)),
        );
        // Every true slip is found, and no more (±5 %: a slip at either
        // end of the recording may be cut).
        let ratio = found.events.len() as f64 / truth.len() as f64;
        assert!((ratio - 1.0).abs() < 0.05, "seed {seed}: {ratio}");
        // The plateaus move with the belt, and no warning says otherwise.
        let case = format!("seed {seed}");
        let v = found.stick_velocity_m_per_s / BELT;
        twin_checks::plateaus_move_with_the_belt(v, 0.05, &s.warnings, &case);
        // The static value from the stick extrapolated to each onset:
        // within 3 % of the true mean static limit.
        twin_checks::breakaway_within_3_percent(mean, true_mean, &case);
        // Every confirmed slip gives the fit samples, however short.
        let samples = summary.fit_samples.as_ref().unwrap();
        assert!(samples.min >= 1, "{samples:?}");
        assert!(samples.events + 2 >= truth.len(), "{samples:?}");
        // What the back-solve reaches on the curve (its form chosen by
        // cross-validation): 2.3 %, 2.2 % and 10.2 % of Ts for seeds 1–3
        // (measured; the third chose a form that bends near zero slip,
        // where the guarded slips give few points). The bound is 15 %.
        assert!(worst < 0.15, "seed {seed}: curve off by {worst}");
    }
}

#[test]
fn output_error_refines_the_back_solve_on_the_twin() {
    // The same twin, its branch refined by simulating every cycle from its
    // measured stick onset against the unfiltered displacement. The
    // static limit changes from stick to stick (5 %), so each cycle gets
    // its own; their mean is compared with the mean of the true limits.
    for seed in [1, 2, 3] {
        output_error_on_the_twin(seed);
    }
}

fn output_error_on_the_twin(seed: u64) {
    let e = twin(seed);
    let (s, setup) = twin_checks::ingest_auto(&e, &twin_rig(), &rig_path());
    // The twin's law has a gap between the static limit and the kinetic
    // force at zero slip, which of the forms only the double exponential
    // (Ts apart from Ts + A1 + A2) can hold.
    let options = IdentifyOptions {
        method: identify::Method::OutputError,
        positive: FormChoice::Form(double_exponential::FORM),
        ..IdentifyOptions::default()
    };
    let model = identify::fit_recordings(&[(s, setup)], &options).unwrap();
    assert_eq!(model.fit.method, Some(identify::Method::OutputError));
    let positive = model.positive.as_ref().unwrap();
    let curve = positive.branch().unwrap();
    let ts = LAW.0;
    let true_mean = e
        .truth
        .breakaways
        .iter()
        .map(|b| b.static_force_n)
        .sum::<f64>()
        / e.truth.breakaways.len() as f64;
    // Over the speeds the slips spend their time at: the top 90 % of the
    // observed range (near zero slip, at onset and arrest, the law jumps
    // from the static limit to the kinetic force, which no sample resolves).
    let [_, hi] = positive.speed_range;
    let worst = (0..=10)
        .map(|k| {
            let v = hi * (0.1 + 0.9 * k as f64 / 10.0);
            (curve.eval(v).0 - truth_curve(v)).abs() / ts
        })
        .fold(0.0_f64, f64::max);
    // The breakaways spread (5 %), so every cycle has its own static
    // limit; their mean is the static value, the law's `ts` is where its
    // kinetic curve starts at zero slip (the truth's 0.048 N, below every
    // static limit).
    let limits = model
        .fit
        .cycle_static_limits
        .as_ref()
        .expect("a static limit per cycle")
        .positive
        .expect("cycles that slip positive");
    let rmse = model.fit.displacement_rmse_m.unwrap();
    eprintln!(
        "seed {seed}: output error: {} {:?}; cycles' static limits {:.5} ± {:.5} N ({}) vs mean true limit {true_mean:.5}; curve within {:.1} % of Ts over {:?}; displacement rmse {rmse:.3e} m over {:?} cycles; warnings {:?}",
        positive.form,
        positive.params,
        limits.mean,
        limits.std,
        limits.count,
        100.0 * worst,
        positive.speed_range,
        model.fit.cycles,
        positive.warnings,
    );
    assert!(model.fit.cycles.unwrap() > 100);
    // Measured for seeds 1, 2, 3: the cycles' static limits 0.8, 1.1 and
    // 1.0 % above the mean true limit (the lowest limits break away at the
    // kinetic curve's start and count there), the curve within 4.1, 2.0
    // and 1.3 % of Ts (issue 12's 5 %; 4.7, 4.8 and 3.0 % while each
    // cycle's limit scaled the curve's static value and a fit with one
    // limit came first; seed 1 was 6.8 % before the cycles that never
    // slipped were rescanned, and seed 3 did not start: its back-solved
    // static value was a quarter of the breakaways), displacement
    // residuals 0.99 times the noise (0.40 µm; 1.05–1.08 while the
    // staircase's spikes were counted). The back-solve's
    // double exponential was undetermined and fell back to Stribeck, which
    // the simulation refines; the truth, over the slips' speeds, is a
    // Stribeck curve to 0.5 % of Ts (its slow term is all but constant).
    assert!(
        (limits.mean / true_mean - 1.0).abs() < 0.03,
        "static {} vs {true_mean}",
        limits.mean
    );
    // Every cycle that slips has the force its stick ended at (those that
    // break away where the kinetic curve starts, at its force at zero
    // slip: 5, 0 and 0 of about 150 here); at most one never slips.
    assert!(limits.count + 1 >= model.fit.cycles.unwrap(), "{limits:?}");
    assert!(worst < 0.05, "curve off by {worst}");
    // Displacement residuals at the noise: within 1.2 times the noise level
    // the fit estimates (the twin's σx is 0.4 µm).
    assert!(rmse < 1.2 * 0.406e-6, "displacement rmse {rmse}");
    // The twin's impulsive noise (0.2 % of 40 000 samples): the staircase
    // finds the spikes and output error leaves them out of its cost, so
    // few samples miss the simulation by more than 6 noise levels
    // (measured 9; 58–87 while the spikes were counted).
    let count = positive
        .warnings
        .iter()
        .find(|w| w.contains("miss the simulation by more than 6 noise levels"))
        .map_or(0, |w| {
            w.split_whitespace()
                .next()
                .and_then(|n| n.parse::<usize>().ok())
                .unwrap()
        });
    assert!(count < 30, "{count} samples miss the simulation");
}
