//! Twins of the stiff-spring recordings issue 12 names (the Lyon
//! spring–slider's 30.7 g slider on springs of about 1000 and 2250 N/m,
//! pulled at 42 and 1100 µm/s, seen from the puller): written through the
//! Lyon rig file's own conventions (a `force_over_weight` column, x = −F/k,
//! the surface passing at −V) with the features of the real file measured
//! on `fixtures/colas2019/k168Nm_v42.csv`: a quantum of 5.9e-4 in F/(m·g)
//! (12 bits over ±1.214), white noise of about one quantum, impulsive
//! noise (1.5 % of the differences beyond ten quanta, up to 0.03), a slow
//! drift, and breakaways of many sizes. The truth is the emulator's law
//! and every breakaway's static limit.

use frictionlab::model::form::{double_exponential, negative_slope, stribeck};
use std::path::{Path, PathBuf};

use frictionlab::acquire::emulate::{emulate, EmulateSpec, EmulatedLaw, SensorModel};
use frictionlab::identify;
use frictionlab::model::rig::{Auto, RigFile};

use crate::twin_checks;

const MASS: f64 = 0.0307;
const G: f64 = 9.81;

/// The negative branch in units of the weight m·g: static 0.33, the
/// kinetic coefficient 0.27 at zero slip falling by 0.02 with the slip
/// speed (decay 2 mm/s).
const LAW: (f64, f64, f64, f64, f64) = (0.33, -0.08, 1.0, 0.02, 2e-3);

fn weight() -> f64 {
    MASS * G
}

fn truth_curve(v: f64) -> f64 {
    let (ts, a1, t1, a2, t2) = LAW;
    weight() * (ts + a1 * (-v / t1).exp() + a2 * (-v / t2).exp())
}

fn rig_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/colas2019/rig.toml")
}

/// The Lyon rig file with a stiffer spring and its channel's gain
/// (−k/(m·g) per metre of x) to match, pulled at `v` (m/s).
fn twin_rig(k: f64, v: f64) -> RigFile {
    let mut rig = RigFile::read(&rig_path()).unwrap();
    rig.rig.k1_n_per_m = k;
    rig.rig.belt_speed_m_per_s = -v;
    let d = rig.channels.displacement.as_mut().unwrap();
    d.volts_per_unit = -k / weight();
    rig
}

fn twin(k: f64, v: f64, duration_s: f64, seed: u64) -> frictionlab::acquire::emulate::Emulated {
    let (ts, a1, t1, a2, t2) = LAW;
    let w = weight();
    let branch = |sign: f64| {
        double_exponential::branch(sign * w * ts, sign * w * a1, t1, sign * w * a2, t2, 0.0)
    };
    let spec = EmulateSpec {
        rig: twin_rig(k, v),
        rig_path: rig_path(),
        law: EmulatedLaw::Measured {
            positive: branch(1.0),
            negative: branch(-1.0),
        },
        duration_s,
        sample_rate_hz: 2000.0,
        settle_s: 1.0,
        rest_s: 0.0,
        seed,
        sensor: SensorModel {
            noise_volts: 6e-4,
            hum_volts: 0.0,
            hum_hz: 50.0,
            drift_volts_per_s: 5e-5,
            adc_bits: Some(12),
            adc_range_volts: [-1.2143, 1.2143],
            spike_fraction: 0.01,
            spike_volts: 0.03,
        },
        belt_speed_m_per_s: Some(-v),
        static_spread: 0.05,
    };
    emulate(&spec).unwrap()
}

/// One twin through `ingest` and the back-solve with the forms chosen by
/// cross-validation, as `identify --negative auto` runs it.
fn identify_twin(k: f64, v: f64, duration_s: f64, seed: u64) {
    let e = twin(k, v, duration_s, seed);
    let (s, setup) = twin_checks::ingest_auto(&e, &twin_rig(k, v), &rig_path());
    let physical = setup.rig;
    let truth = twin_checks::true_statics(&e);
    let true_mean = truth.iter().sum::<f64>() / truth.len() as f64;
    let b = &s.segmentation.breakaway_negative;
    let mean = b.iter().sum::<f64>() / b.len() as f64;
    let stick = s.slips.as_ref().unwrap().stick_velocity_m_per_s / physical.belt_speed_m_per_s;
    // The raw route of `real_data.rs` (a running median, its rises from
    // trough to peak) reads the same plateaus at k·V/(m·g): within 2 %
    // (it fits each rise's middle over 8 samples and up, at the quantum's
    // resolution). On the Lyon files it reads 1.05–1.15.
    let raw =
        crate::real_data::raw_reading(&e.recording.channel("force_over_weight").unwrap().values);
    let raw_ratio = raw.rise_per_sample / (k * v / weight() * s.dt_s);
    // The despiker's replaced samples are named (output error leaves them
    // out): exactly the samples whose despiked value differs from the
    // calibrated one.
    let cal =
        frictionlab::acquire::calibrate::calibrate(&e.recording, &twin_rig(k, v), None).unwrap();
    let changed: Vec<usize> = (0..cal.x_m.len())
        .filter(|&i| cal.x_m[i] != s.x_raw[i])
        .collect();
    assert_eq!(s.despiked, [changed.len()]);
    assert_eq!(s.replaced, changed);
    let model = identify::fit_recordings(&[(s.clone(), setup)], &twin_checks::auto_forms())
        .unwrap_or_else(|err| panic!("k {k} V {v} seed {seed}: {err}"));
    let negative = model
        .negative
        .as_ref()
        .expect("the pulled slider slips in −");
    let curve = negative.branch().unwrap();
    let [lo, hi] = negative.speed_range;
    let ts = weight() * LAW.0;
    let worst = (0..=10)
        .map(|j| {
            let v = lo + (hi - lo) * j as f64 / 10.0;
            (curve.eval(v).0.abs() - truth_curve(v.abs())).abs() / ts
        })
        .fold(0.0_f64, f64::max);
    let samples = model.segments["twin"].fit_samples.clone().unwrap();
    let case = format!("k {k} N/m, V {:.0} µm/s, seed {seed}", v * 1e6);
    eprintln!(
        "{case}: {} true breakaways, {} slip events ({} fitted, {}–{} samples each); stick {stick:.4} of −V (raw rises {raw_ratio:.4}); breakaway {mean:.5} vs {true_mean:.5} N; cutoff {:?}; {} {:?}, curve within {:.1} % of Ts",
        truth.len(),
        s.segmentation.slip_events,
        samples.events,
        samples.min,
        samples.max,
        s.filter.as_ref().map(|f| (f.cutoff_hz, f.order)),
        negative.form,
        negative.params,
        100.0 * worst
    );
    // Every true slip is found, and no more (±5 %: a slip at either end of
    // the recording may be cut; measured within 1.3 %).
    let ratio = s.segmentation.slip_events as f64 / truth.len() as f64;
    assert!((ratio - 1.0).abs() < 0.05, "{case}: {ratio}");
    // Every found slip gives the fit samples, however short it is.
    assert!(
        samples.min >= 1 && samples.events + 2 >= truth.len(),
        "{case}: {samples:?}"
    );
    // The twin's block does stick, so its plateaus move at −V: within 1 %
    // (each plateau's slope is fitted over tens to hundreds of samples;
    // measured within 0.05 %), and nothing says otherwise.
    twin_checks::plateaus_move_with_the_belt(stick, 0.01, &s.warnings, &case);
    assert!(
        (raw_ratio - 1.0).abs() < 0.02,
        "{case}: raw rises {raw_ratio} of k·V/(m·g)"
    );
    // Issue 12's targets: the static value within 3 % (measured within
    // 1.9 %: the onsets are extrapolated from the stick), the kinetic curve
    // within 5 % of Ts over the observed speeds (measured within 2.7 %).
    twin_checks::breakaway_within_3_percent(mean, true_mean, &case);
    assert!(worst < 0.05, "{case}: curve off by {worst}");
    // No parameter means nothing.
    let largest = s.friction.iter().fold(0.0_f64, |m, f| m.max(f.abs()));
    for (name, value) in &negative.params {
        if ["ts", "tmin", "a1", "a2", "tc", "td", "tk"].contains(&name.as_str()) {
            assert!(value.abs() < 10.0 * largest, "{case}: {name} = {value}");
        }
    }
}

/// At 42 µm/s a cycle lasts about 1.1 s (1000 N/m) and 0.46 s (2250 N/m);
/// the fit gets 8–15 samples of each slip.
#[test]
fn stiff_spring_twins_at_42_um_per_s() {
    for k in [1000.0, 2250.0] {
        for seed in [1, 2, 3] {
            identify_twin(k, 42e-6, 30.0, seed);
        }
    }
}

/// At 1100 µm/s a cycle lasts 126 samples (1000 N/m) and 66 (2250 N/m), a
/// slip giving the fit 8–19.
#[test]
fn stiff_spring_twins_at_1100_um_per_s() {
    for k in [1000.0, 2250.0] {
        for seed in [1, 2, 3] {
            identify_twin(k, 1100e-6, 10.0, seed);
        }
    }
}

/// The twin at 2250 N/m and 42 µm/s written to a file with its rig file,
/// identified with the forms chosen by cross-validation and compared as
/// `run` does: the fitted law, sticking up to the measured breakaways, is
/// simulated on the stiff rig, sticks and slips, and breaks away as often
/// as the recording.
#[test]
fn a_stiff_twin_runs_end_to_end() {
    use frictionlab::acquire::ReadOptions;
    use frictionlab::app::compare::{compare_model, CompareRequest};
    use frictionlab::app::identify::{identify, IdentifyRequest};
    let (k, v) = (2250.0, 42e-6);
    let dir = crate::common::scratch("stiff_end_to_end");
    let rig_text = std::fs::read_to_string(rig_path()).unwrap();
    let rig_text = rig_text
        .replace("k1_n_per_m = 168.0", &format!("k1_n_per_m = {k:.1}"))
        .replace(
            "volts_per_unit = -557.8317",
            &format!("volts_per_unit = {:.4}", -k / weight()),
        );
    let rig = dir.join("rig.toml");
    std::fs::write(&rig, rig_text).unwrap();
    assert_eq!(RigFile::read(&rig).unwrap().rig.k1_n_per_m, k);
    let recording = dir.join("twin.lvm");
    let e = twin(k, v, 30.0, 1);
    frictionlab::app::acquire::write_recording(&recording, &e.recording).unwrap();
    let truth: Vec<f64> = e
        .truth
        .breakaways
        .iter()
        .map(|b| b.static_force_n)
        .collect();
    let true_mean = truth.iter().sum::<f64>() / truth.len() as f64;
    let request = IdentifyRequest {
        cutoff_hz: Some(Auto::Auto),
        options: twin_checks::auto_forms(),
        ..IdentifyRequest::default()
    };
    let model = identify(
        std::slice::from_ref(&recording),
        &rig,
        &request,
        &dir.join("model.json"),
        &mut frictionlab::app::Quiet,
    )
    .unwrap();
    let (report, m) = compare_model(
        &model,
        "model.json",
        &recording,
        &rig,
        &CompareRequest {
            read: ReadOptions::default(),
            ..CompareRequest::default()
        },
        None,
    )
    .unwrap();
    let measured = m.breakaway_interval_s.measured.unwrap();
    let simulated = m
        .breakaway_interval_s
        .simulated
        .expect("the simulated slider sticks and slips");
    let negative = model.negative.as_ref().unwrap();
    // The curve fitted to the slips meets zero slip at the kinetic level,
    // some 20 % below the breakaways (the twin's law has that gap); the
    // law sticks up to the measured mean breakaway instead, within 3 % of
    // the true mean static limit.
    let limit = negative
        .static_limit
        .as_ref()
        .expect("a static limit from the breakaways");
    eprintln!(
        "{} {:?}, static limit {:.5} N (true mean {true_mean:.5}; the curve's {:.5}): breakaway interval {simulated:.3} s simulated, {measured:.3} s measured; verdict {}",
        negative.form,
        negative.params,
        limit.value,
        limit.curve_static_value,
        report.metrics["verdict"]
    );
    assert!((limit.value / true_mean - 1.0).abs() < 0.03, "{limit:?}");
    assert!(limit.curve_static_value.abs() < 0.9 * limit.value.abs());
    // Simulated, the block breaks away as often as the recorded one:
    // within 10 % (measured 0.462 s against 0.462 s; with the curve's own
    // static value it broke away every 0.024 s).
    assert!(
        (simulated / measured - 1.0).abs() < 0.1,
        "{simulated} vs {measured}"
    );
    // The report's law table holds the limit, and the model file read back
    // gives the law its stick limit (the positive one, mirrored, too).
    assert!(report.html.contains(&format!(
        "static limit (mean of {} breakaways)",
        limit.count
    )));
    let back = frictionlab::identify::FrictionModel::read(&dir.join("model.json")).unwrap();
    assert_eq!(
        back.negative.as_ref().unwrap().static_limit.as_ref(),
        Some(limit)
    );
    let (law, _) = back.law_or_mirror().unwrap();
    assert_eq!(law.lower(), limit.value);
    assert_eq!(law.upper(), -limit.value);
}

/// Output error on the twin at 2250 N/m and 42 µm/s (seed 1) with the
/// negative-slope form: the static limit varies from stick to stick, so
/// each cycle's limit is fitted, and the law then sticks up to their mean
/// (`source` "output-error cycles"), not to the curve's zero-slip value.
/// (How close output error comes on these twins:
/// `output_error_holds_on_the_stiff_twins`.)
#[test]
fn output_error_sticks_up_to_the_cycles_fitted_limits() {
    let (k, v) = (2250.0, 42e-6);
    let e = twin(k, v, 30.0, 1);
    let (s, setup) = twin_checks::ingest_auto(&e, &twin_rig(k, v), &rig_path());
    let truth = twin_checks::true_statics(&e);
    let true_mean = truth.iter().sum::<f64>() / truth.len() as f64;
    let options = identify::IdentifyOptions {
        method: identify::Method::OutputError,
        negative: identify::FormChoice::Form(negative_slope::FORM),
        ..identify::IdentifyOptions::default()
    };
    let model = identify::fit_recordings(&[(s, setup)], &options).unwrap();
    let cycles = model
        .fit
        .cycle_static_limits
        .as_ref()
        .and_then(|c| c.negative)
        .expect("a static limit per cycle");
    let negative = model.negative.as_ref().unwrap();
    let limit = negative.static_limit.as_ref().expect("a limit apart");
    eprintln!(
        "{:?}: cycles' limits {:.5} ± {:.1e} N (true mean {true_mean:.5}), the curve's {:.5}",
        negative.params, cycles.mean, cycles.std, limit.curve_static_value
    );
    assert_eq!(limit.source, "output-error cycles");
    assert_eq!((limit.value, limit.count), (cycles.mean, cycles.count));
    assert!(
        limit.reason.contains("output-error cycles"),
        "{}",
        limit.reason
    );
    // The cycles' mean within 3 % of the true mean static limit (issue
    // 12's target; measured 0.26 %), the curve's value at zero slip well
    // below it (the twin's gap is 18 %).
    twin_checks::breakaway_within_3_percent(cycles.mean, true_mean, "output error");
    assert!(limit.curve_static_value.abs() < 0.9 * cycles.mean.abs());
}

/// The largest distance between a fitted branch and the twin's kinetic
/// curve over the branch's own speed range, in units of the true static
/// value (issue 12's measure: within 5 % of |Ts| over the observed
/// speeds).
fn curve_error(negative: &identify::FittedBranch) -> f64 {
    let curve = negative.branch().unwrap();
    let [lo, hi] = negative.speed_range;
    (0..=10)
        .map(|j| {
            let v = lo + (hi - lo) * j as f64 / 10.0;
            (curve.eval(v).0.abs() - truth_curve(v.abs())).abs() / (weight() * LAW.0)
        })
        .fold(0.0_f64, f64::max)
}

/// Output error on the stiff-spring twins (1000 and 2250 N/m at 42 and
/// 1100 µm/s, two seeds each, the double exponential, the negative-slope
/// and the Stribeck form requested): every run finishes, the kinetic curve
/// within 5 % of Ts over the observed speeds and the cycles' mean static
/// limit within 3 % of the twin's true mean (issue 12's targets).
/// Measured: curve within 0.1–3.8 % (Stribeck 0.1–3.8 %, negative slope
/// 1.3–3.3 %), static within 0.1–0.4 %. Before each
/// cycle's limit started at its measured breakaway and stood apart from
/// the curve (it scaled the curve's own static value, and a fit with one
/// limit for every cycle came first), two of twelve such runs stopped with
/// an error and six missed the curve by 8–24 %.
#[test]
fn output_error_holds_on_the_stiff_twins() {
    let mut worst = (0.0_f64, 0.0_f64);
    let mut promoted = 0;
    for (k, v, duration) in [
        (1000.0, 42e-6, 30.0),
        (2250.0, 42e-6, 30.0),
        (1000.0, 1100e-6, 10.0),
        (2250.0, 1100e-6, 10.0),
    ] {
        for seed in [1, 2] {
            let e = twin(k, v, duration, seed);
            let (s, setup) = twin_checks::ingest_auto(&e, &twin_rig(k, v), &rig_path());
            let truth = twin_checks::true_statics(&e);
            let true_mean = truth.iter().sum::<f64>() / truth.len() as f64;
            for form in [
                double_exponential::FORM,
                negative_slope::FORM,
                stribeck::FORM,
            ] {
                let case = format!("k {k} N/m, V {:.0} µm/s, seed {seed}, {form}", v * 1e6);
                let options = identify::IdentifyOptions {
                    method: identify::Method::OutputError,
                    negative: identify::FormChoice::Form(form),
                    ..identify::IdentifyOptions::default()
                };
                let model = identify::fit_recordings(&[(s.clone(), setup.clone())], &options)
                    .unwrap_or_else(|err| panic!("{case}: {err}"));
                // Readable warnings: a long list gives its first few and
                // the count, and each fits a line with its prefix
                // ("frictionlab run: warning: model, negative branch: ").
                for w in model
                    .positive
                    .iter()
                    .chain(&model.negative)
                    .flat_map(|b| &b.warnings)
                {
                    let n = w.chars().count();
                    assert!(n <= 240, "{case}: a warning of {n} characters: {w}");
                    // Where the solve does not converge it says why.
                    if w.contains("max_iters") {
                        assert!(w.contains("the cost is rough"), "{case}: {w}");
                    }
                }
                let negative = model.negative.as_ref().unwrap();
                let cycles = model
                    .fit
                    .cycle_static_limits
                    .as_ref()
                    .and_then(|c| c.negative)
                    .unwrap_or_else(|| panic!("{case}: a static limit per cycle"));
                let curve = curve_error(negative);
                let statics = (cycles.mean / true_mean - 1.0).abs();
                eprintln!(
                    "{case}: {} {:?}, curve within {:.1} %, cycles' static limits {:.5} N ({} cycles) vs {true_mean:.5} N",
                    negative.form,
                    negative.params,
                    100.0 * curve,
                    cycles.mean,
                    cycles.count
                );
                assert!(curve < 0.05, "{case}: curve off by {curve}");
                // At 1000 N/m and 1100 µm/s the sticks ramp by 3 noise
                // levels a sample, so the despiker's window median sees
                // none of the twin's ~210 spikes; the staircase's
                // neighbour test finds 193–211, and output error leaves
                // them out: 23–24 samples then miss the simulation by more
                // than 6 noise levels, 208 with them counted.
                if k == 1000.0 && v > 1e-3 {
                    let missed = negative
                        .warnings
                        .iter()
                        .find(|w| w.contains("miss the simulation by more than"))
                        .and_then(|w| w.split_whitespace().next()?.parse::<usize>().ok())
                        .unwrap_or(0);
                    assert!(missed < 60, "{case}: {missed} samples miss");
                }
                // Stribeck's decay speed is not determined by the
                // back-solve's smeared slips here, which fall back to a
                // line; by the motion it is, and output error keeps it,
                // saying so.
                let back = identify::fit_recordings(
                    &[(s.clone(), setup.clone())],
                    &identify::IdentifyOptions {
                        method: identify::Method::BackSolve,
                        ..options
                    },
                )
                .unwrap();
                let fell_back = back.negative.as_ref().unwrap().form != form;
                if form == stribeck::FORM && fell_back {
                    promoted += 1;
                    assert_eq!(negative.form, stribeck::FORM, "{case}");
                    let why = &negative.selection.as_ref().unwrap().reason;
                    assert!(
                        why.contains("output error determines stribeck"),
                        "{case}: {why}"
                    );
                    // On stderr too, in one line (a branch's warnings are
                    // printed), pointing to the reason.
                    assert!(
                        negative.warnings.iter().any(|w| w
                            .contains("kept as output error determined it from the motion")
                            && w.contains("selection.reason")),
                        "{case}: {:?}",
                        negative.warnings
                    );
                }
                twin_checks::breakaway_within_3_percent(cycles.mean, true_mean, &case);
                worst = (worst.0.max(curve), worst.1.max(statics));
            }
        }
    }
    eprintln!(
        "output error on the stiff twins: curve within {:.1} %, static within {:.1} %; {promoted} Stribeck fits kept where the back-solve fell back",
        100.0 * worst.0,
        100.0 * worst.1
    );
    assert!(promoted > 0);
}

/// A twin pulled at 42 µm/s whose rig file says 37 µm/s (as the Lyon
/// files' plateaus move some 10 % faster than their nominal k·V/(m·g)):
/// output error, which takes the rig as exact, says that its misfit may be
/// the calibration's.
#[test]
fn output_error_says_when_the_plateaus_do_not_move_with_the_belt() {
    let (k, v) = (2250.0, 42e-6);
    let e = twin(k, v, 10.0, 1);
    let (s, setup) = twin_checks::ingest_auto(&e, &twin_rig(k, 0.88 * v), &rig_path());
    assert!(
        s.warnings.iter().any(|w| w.contains("while it sticks")),
        "{:?}",
        s.warnings
    );
    let options = identify::IdentifyOptions {
        method: identify::Method::OutputError,
        ..identify::IdentifyOptions::default()
    };
    let model = identify::fit_recordings(&[(s, setup)], &options).unwrap();
    let negative = model.negative.as_ref().unwrap();
    let said = negative
        .warnings
        .iter()
        .find(|w| w.contains("output error takes the rig"))
        .unwrap_or_else(|| panic!("{:?}", negative.warnings));
    // 1/0.88 = 1.136.
    assert!(said.contains("1.13") || said.contains("1.14"), "{said}");
    // The same twin with its own belt speed gets no such warning.
    let (s, setup) = twin_checks::ingest_auto(&e, &twin_rig(k, v), &rig_path());
    let model = identify::fit_recordings(&[(s, setup)], &options).unwrap();
    assert!(!model
        .negative
        .as_ref()
        .unwrap()
        .warnings
        .iter()
        .any(|w| w.contains("output error takes the rig")));
}

/// `auto` with output error on the twins at 1000 N/m and 42 µm/s (the
/// rig and speed of a real recording on which `auto` once ended without a
/// model: output error made its chosen form unphysical): every seed ends
/// with a model, and a form dropped on the way is named in the branch's
/// warnings and scored as refused.
#[test]
fn auto_with_output_error_ends_with_a_model() {
    let (k, v) = (1000.0, 42e-6);
    for seed in [1, 2] {
        let e = twin(k, v, 30.0, seed);
        let (s, setup) = twin_checks::ingest_auto(&e, &twin_rig(k, v), &rig_path());
        let options = identify::IdentifyOptions {
            method: identify::Method::OutputError,
            negative: identify::FormChoice::Auto,
            ..identify::IdentifyOptions::default()
        };
        let model = identify::fit_recordings(&[(s, setup)], &options)
            .unwrap_or_else(|err| panic!("seed {seed}: {err}"));
        let negative = model.negative.as_ref().expect("a negative branch");
        let selection = negative.selection.as_ref().expect("auto's selection");
        let refused: Vec<_> = selection
            .scores
            .iter()
            .filter(|s| s.note.as_deref() == Some(identify::select::REFUSED_NOTE))
            .map(|s| s.form)
            .collect();
        eprintln!("seed {seed}: {} kept, refused {refused:?}", negative.form);
        assert!(!refused.contains(&negative.form));
        for form in &refused {
            assert!(
                negative
                    .warnings
                    .iter()
                    .any(|w| w.starts_with(&format!("auto: {form} dropped"))),
                "seed {seed}: {form} refused without a word: {:?}",
                negative.warnings
            );
        }
    }
}
