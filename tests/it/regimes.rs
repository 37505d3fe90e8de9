//! Every recording gets an answer: twins of sliding, oscillating and
//! stick–slip recordings on a light spring–slider, their regimes, the
//! sliding friction of those that slide (against the emulator's law, over
//! 20 seeds), and the friction map of sliding recordings at eight speeds.

use frictionlab::acquire::emulate::{emulate, EmulateSpec, Emulated, EmulatedLaw, SensorModel};
use frictionlab::identify::regime::Regime;
use frictionlab::identify::{self, FormChoice, IdentifyOptions, SegmentSummary};
use frictionlab::model::form::{coulomb_viscous, double_exponential, stribeck_viscous};
use frictionlab::model::rig::RigFile;

use crate::common::{rig_path, spring_slider_rig};
use crate::twin_checks;

/// Coulomb level, N: the static limit at zero slip, the kinetic force's
/// intercept.
const TC: f64 = 0.06;
const FS: f64 = 2000.0;
/// Displacement sensor gain, V/m.
const GAIN: f64 = 1e4;
const MASS: f64 = 0.0125;
const K: f64 = 3000.0;

fn rig(belt: f64) -> RigFile {
    spring_slider_rig(MASS, K, belt, GAIN)
}

/// The twins' settings on a surface moving at `belt` m/s: T(v) = TC + v
/// (both directions), 2 s recorded after a settle of 1 s, displacement
/// noise 0.4 µm rms (as the short-slip twins).
fn spec(belt: f64, seed: u64) -> EmulateSpec {
    let branch = |sign: f64| coulomb_viscous::branch(sign * TC, sign);
    EmulateSpec {
        rig: rig(belt),
        rig_path: rig_path(),
        law: EmulatedLaw::Measured {
            positive: branch(1.0),
            negative: branch(-1.0),
        },
        duration_s: 2.0,
        sample_rate_hz: FS,
        settle_s: 1.0,
        rest_s: 0.0,
        seed,
        sensor: SensorModel {
            noise_volts: 0.4e-6 * GAIN,
            ..SensorModel::ideal()
        },
        belt_speed_m_per_s: Some(belt),
        static_spread: 0.0,
    }
}

/// A twin with T(v) = TC + cv·v recorded for `duration_s` after
/// `settle_s`.
fn twin(belt: f64, cv: f64, settle_s: f64, duration_s: f64, seed: u64) -> Emulated {
    let branch = |sign: f64| coulomb_viscous::branch(sign * TC, sign * cv);
    emulate(&EmulateSpec {
        law: EmulatedLaw::Measured {
            positive: branch(1.0),
            negative: branch(-1.0),
        },
        settle_s,
        duration_s,
        ..spec(belt, seed)
    })
    .unwrap()
}

fn summary(
    e: &Emulated,
    belt: f64,
) -> (identify::States, identify::RecordingSetup, SegmentSummary) {
    let (s, setup) = twin_checks::ingest_auto(e, &rig(belt), &rig_path());
    let summary = identify::recording_summary(&s, &setup, 0);
    (s, setup, summary)
}

#[test]
fn a_damped_slider_slides_steadily_and_gives_its_friction() {
    // cv = 2 N·s/m: damping ratio cv/(2√(k·m)) = 0.16, the start's
    // oscillation gone within the 1 s settle. On a surface moving at
    // +5 mm/s the block is still and v_rel = vb − ẋ = +5 mm/s: the positive
    // branch, T = TC + cv·0.005 = 0.07 N.
    let belt = 0.005;
    let (_, _, s) = summary(&twin(belt, 2.0, 1.0, 5.0, 1), belt);
    let ev = s.regime_evidence.as_ref().unwrap();
    assert_eq!(s.regime, Some(Regime::SteadySliding), "{}", ev.reason);
    let truth = TC + 2.0 * belt;
    let f = s.sliding_friction_n.unwrap();
    assert!(
        (f.value - truth).abs() < 0.01 * truth.abs(),
        "{f:?} vs {truth}"
    );
    assert!((s.sliding_speed_m_per_s.unwrap() - belt).abs() < 0.01 * belt);
    let mu = s.sliding_coefficient.unwrap();
    assert!((mu.value - truth / (MASS * 9.81)).abs() < 0.01 * mu.value.abs());
    assert_eq!(ev.sticks, 0);
}

#[test]
fn a_lightly_damped_slider_oscillates_at_its_natural_frequency() {
    // ζ = 0.0025: the oscillation after the first slip decays as
    // exp(−ζω t) (ω = √(k/m) = 490 rad/s, 78.0 Hz), to ~30 % of the
    // surface's speed after the 1 s settle: it never sticks again and is
    // far beyond the sensor's noise over the 2 s recorded.
    let belt = 0.005;
    let cv = 2.0 * 0.0025 * (K * MASS).sqrt();
    let (_, _, s) = summary(&twin(belt, cv, 1.0, 2.0, 2), belt);
    let ev = s.regime_evidence.as_ref().unwrap();
    assert_eq!(s.regime, Some(Regime::SteadySliding), "{}", ev.reason);
    let o = ev.oscillation.unwrap();
    assert!(o.beyond_noise, "{o:?}");
    let natural = (K / MASS).sqrt() / (2.0 * std::f64::consts::PI);
    let f = o.frequency_hz.unwrap();
    assert!((f - natural).abs() < 0.02 * natural, "{f} vs {natural}");
    // The mean friction of a linear law is the law at the mean speed.
    let truth = TC + cv * belt;
    let fr = s.sliding_friction_n.unwrap();
    assert!(
        (fr.value - truth).abs() < 0.01 * truth.abs(),
        "{fr:?} vs {truth}"
    );
}

#[test]
fn sliding_friction_errors_cover_the_truth_in_most_seeds() {
    // 20 seeds of the damped slider: the friction within 1 % of the law
    // in every seed and within 2 of its standard errors in at least 17
    // (a 2σ interval covers 95 %).
    let belt = 0.005;
    let truth = TC + 2.0 * belt;
    let mut inside = 0;
    for seed in 0..20 {
        let (_, _, s) = summary(&twin(belt, 2.0, 1.0, 2.0, 300 + seed), belt);
        let f = s.sliding_friction_n.unwrap();
        assert!(
            (f.value - truth).abs() < 0.01 * truth.abs(),
            "seed {seed}: {f:?}"
        );
        if (f.value - truth).abs() <= 2.0 * f.stderr.unwrap() {
            inside += 1;
        }
    }
    assert!(inside >= 17, "{inside} of 20");
}

#[test]
fn sliding_recordings_at_eight_speeds_give_the_friction_map() {
    // T = TC + cv·v at 1–30 mm/s: the map's coulomb-viscous fit within
    // 2 % of the true curve over the speeds tested; a model with a branch,
    // never an error.
    let cv = 2.0;
    let speeds = [1e-3, 2e-3, 3e-3, 5e-3, 8e-3, 0.012, 0.02, 0.03];
    let recordings: Vec<_> = speeds
        .iter()
        .enumerate()
        .map(|(k, &belt)| {
            let (s, mut setup, _) = summary(&twin(belt, cv, 1.0, 2.0, 40 + k as u64), belt);
            setup.name = format!("v{belt}");
            (s, setup)
        })
        .collect();
    let options = IdentifyOptions {
        positive: FormChoice::Form(coulomb_viscous::FORM),
        ..IdentifyOptions::default()
    };
    let model = identify::fit_recordings(&recordings, &options).unwrap();
    assert!(model.negative.is_none());
    let b = model.positive.as_ref().unwrap();
    assert_eq!(model.fit.steady_points.len(), 8);
    let curve = b.branch().unwrap();
    for &v in &speeds {
        let truth = TC + cv * v;
        let got = curve.eval(v).0;
        assert!(
            (got - truth).abs() < 0.02 * truth.abs(),
            "{v}: {got} vs {truth}"
        );
    }
    for (name, seg) in &model.segments {
        assert_eq!(seg.regime, Some(Regime::SteadySliding), "{name}");
    }
}

#[test]
fn one_sliding_recording_is_a_model_without_branches_not_an_error() {
    let belt = 0.005;
    let (s, setup, _) = summary(&twin(belt, 2.0, 1.0, 2.0, 5), belt);
    let model = identify::fit_recordings(&[(s, setup)], &IdentifyOptions::default()).unwrap();
    assert!(model.positive.is_none() && model.negative.is_none());
    assert_eq!(model.fit.steady_points.len(), 1);
    assert!(
        model.fit.notes[0].contains("1 speed(s)"),
        "{:?}",
        model.fit.notes
    );
}

#[test]
fn the_short_slip_twin_sticks_and_slips() {
    // The short-slip twins' weakening law (short_slips.rs: the kinetic
    // force 20 % below the static limit at zero slip, 20 % lower still
    // with speed), pulled at 0.1 mm/s: sticks far longer than its slips.
    let belt = 1e-4;
    let branch = |sign: f64| {
        double_exponential::branch(sign * TC, sign * -0.022, 1.0, sign * 0.010, 0.002, 0.0)
    };
    let e = emulate(&EmulateSpec {
        law: EmulatedLaw::Measured {
            positive: branch(1.0),
            negative: branch(-1.0),
        },
        duration_s: 10.0,
        ..spec(belt, 3)
    })
    .unwrap();
    let (_, _, s) = summary(&e, belt);
    let ev = s.regime_evidence.as_ref().unwrap();
    assert_eq!(s.regime, Some(Regime::StickSlip), "{}", ev.reason);
    assert!(ev.median_stick_s.unwrap() > ev.median_motion_s.unwrap());
    assert!(ev.sticks >= 5, "{ev:?}");
    assert!(s.sliding_friction_n.is_none());
}

/// A table of steady points on T = 0.05 + 0.03·exp(−v/0.004) + 1.5·v (a
/// Stribeck curve with a viscous rise, as constant-speed tests of a
/// lubricated contact give), each with a 0.3 % error drawn from a fixed
/// sequence.
fn stribeck_table(dir: &std::path::Path) -> std::path::PathBuf {
    let truth = |v: f64| 0.05 + 0.03 * (-v / 0.004).exp() + 1.5 * v;
    let wobble = [0.7, -1.1, 0.4, 1.6, -0.3, -0.9, 1.2, -0.5, 0.2, -1.4];
    let mut text = String::from("speed_m_per_s,friction_n,stderr_n,normal_n\n");
    for (k, w) in wobble.iter().enumerate() {
        let v = 5e-4 * 1.6f64.powi(k as i32);
        let f = truth(v);
        let se = 0.003 * f;
        text.push_str(&format!("{v},{},{se},0.5\n", f + w * se));
    }
    let path = dir.join("steady.csv");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_table_of_steady_points_gives_a_friction_map_and_its_model_file() {
    use frictionlab::app::friction_map::friction_map;
    let dir = crate::common::scratch("regimes-table");
    let table = stribeck_table(&dir);
    let out = dir.join("map.json");
    let options = IdentifyOptions {
        positive: FormChoice::Auto,
        ..IdentifyOptions::default()
    };
    let model = friction_map(&table, &options, &out).unwrap();
    let b = model.positive.as_ref().unwrap();
    // The map follows the table's points within 3 of their errors (the
    // chosen form need not be the truth's, only describe it).
    let curve = b.branch().unwrap();
    for p in &model.fit.steady_points {
        let r = (curve.eval(p.speed_m_per_s).0 - p.friction) / p.stderr.unwrap();
        assert!(r.abs() < 3.0, "{}: {r} errors off ({})", p.input, b.form);
    }
    assert_eq!(b.form, stribeck_viscous::FORM, "{:?}", b.selection);
    // The truth's parameters within 3 standard errors.
    for (name, truth) in [("ts", 0.08), ("td", 0.05), ("vs", 0.004), ("cv", 1.5)] {
        let (p, se) = (b.params[name], b.stderr[name].unwrap());
        assert!(
            (p - truth).abs() < 3.0 * se,
            "{name} {p} ± {se}, truth {truth}"
        );
    }
    // A form that cannot follow the rise misfits the points beyond their
    // errors, and says so.
    let wrong = IdentifyOptions {
        positive: FormChoice::Form(frictionlab::model::form::stribeck::FORM),
        ..IdentifyOptions::default()
    };
    let m = friction_map(&table, &wrong, &dir.join("wrong.json")).unwrap();
    let w = &m.positive.as_ref().unwrap().warnings;
    assert!(
        w.iter().any(|w| w.contains("misfits the steady points")),
        "{w:?}"
    );
    let back = frictionlab::identify::FrictionModel::parse(&std::fs::read_to_string(&out).unwrap())
        .unwrap();
    assert_eq!(back.fit.steady_points.len(), 10);
    assert!(dir.join("map.map.svg").exists() && dir.join("map.map.png").exists());
    assert_eq!(back.provenance.input, vec![table.display().to_string()]);
}

#[test]
fn a_bad_steady_point_is_named_and_nothing_is_written() {
    use frictionlab::app::friction_map::friction_map;
    let dir = crate::common::scratch("regimes-bad-table");
    let table = dir.join("bad.csv");
    std::fs::write(&table, "speed_m_per_s,friction_n\n0.001,0.1\n0,0.2\n").unwrap();
    let out = dir.join("map.json");
    let e = friction_map(&table, &IdentifyOptions::default(), &out).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("bad.csv") && text.contains("speed_m_per_s") && text.contains("row 2"),
        "{text}"
    );
    assert!(!out.exists());
    // Too few speeds: said, nothing written.
    std::fs::write(&table, "speed_m_per_s,friction_n\n0.001,0.1\n0.002,0.2\n").unwrap();
    let text = friction_map(&table, &IdentifyOptions::default(), &out)
        .unwrap_err()
        .to_string();
    assert!(text.contains("fewer than the 4"), "{text}");
    assert!(!out.exists());
}

/// `run` on sliding twins at `speeds` written as LVM files with their rig
/// file: the run's index page.
fn run_sliding(name: &str, speeds: &[f64]) -> (String, std::path::PathBuf) {
    use frictionlab::app::compare::{run, RunPlan};
    let dir = crate::common::scratch(name);
    let rig_file = dir.join("rig.toml");
    std::fs::write(&rig_file, toml::to_string(&rig(speeds[0])).unwrap()).unwrap();
    let mut recordings = Vec::new();
    for (k, &belt) in speeds.iter().enumerate() {
        let e = twin(belt, 2.0, 1.0, 2.0, 70 + k as u64);
        let path = dir.join(format!("v{k}.lvm"));
        let file = std::fs::File::create(&path).unwrap();
        frictionlab::acquire::lvm::write_lvm(std::io::BufWriter::new(file), &e.recording).unwrap();
        recordings.push(path);
    }
    let out = dir.join("report");
    let plan = RunPlan::of(
        &recordings,
        Some(&rig_file),
        (&dir.join("run.toml"), &dir.join("models"), &out),
        None,
        speeds,
    )
    .unwrap();
    let report = run(&plan, &mut frictionlab::app::Quiet).unwrap();
    // A sliding recording compared with its map is graded on its steady
    // deflection (the map reproduces the friction within its errors), not
    // on the sensor's noise about it.
    for r in &report.reports {
        assert_eq!(
            r.verdict.as_str(),
            Some("pass"),
            "{}: {:?}",
            r.recording.display(),
            r.warnings
        );
    }
    (
        std::fs::read_to_string(out.join("index.html")).unwrap(),
        out,
    )
}

#[test]
fn run_on_one_sliding_recording_reports_its_regime_and_friction() {
    let (html, _) = run_sliding("run-one", &[0.005]);
    assert!(html.contains("id=\"not-compared\""), "{html}");
    assert!(html.contains("steady-sliding"));
    // T = TC + 2·0.005 = 0.07 N.
    assert!(html.contains("0.0700"), "{html}");
}

#[test]
fn run_on_sliding_recordings_at_four_speeds_draws_their_map() {
    let (html, out) = run_sliding("run-four", &[0.002, 0.004, 0.008, 0.016]);
    assert!(html.contains("id=\"friction-map\""), "{html}");
    assert!(out.join("friction_map.svg").exists() && out.join("friction_map.png").exists());
    // Four steady points, each drawn with its bar.
    assert!(html.contains("4 steady point(s)"));
}

/// The speed target, measured (not asserted: a timed unit test
/// would fail on a loaded machine): a friction map from 20 sliding
/// recordings of 10⁵ samples each (50 s at 2 kHz), read and conditioned
/// from LVM files by `identify` as the command line does it. Run with
/// `cargo test --release --test it -- --ignored a_map_of_twenty
/// --nocapture`.
#[test]
#[ignore]
fn a_map_of_twenty_recordings_of_1e5_samples_timed() {
    use frictionlab::app::identify::identify_files;
    let dir = crate::common::scratch("map-twenty");
    let rig_file = dir.join("rig.toml");
    let speeds: Vec<f64> = (0..20).map(|k| 1e-3 * 1.2f64.powi(k)).collect();
    std::fs::write(&rig_file, toml::to_string(&rig(speeds[0])).unwrap()).unwrap();
    let mut paths = Vec::new();
    for (k, &belt) in speeds.iter().enumerate() {
        let e = twin(belt, 2.0, 1.0, 50.0, 900 + k as u64);
        let path = dir.join(format!("v{k:02}.lvm"));
        let file = std::fs::File::create(&path).unwrap();
        frictionlab::acquire::lvm::write_lvm(std::io::BufWriter::new(file), &e.recording).unwrap();
        paths.push(path);
    }
    let frictionlab::app::settings::KindRequest::Belt(request) =
        frictionlab::app::settings::IdentifySettings {
            positive: Some(FormChoice::Auto),
            belt_speeds_m_per_s: speeds.clone(),
            ..Default::default()
        }
        .for_rig(&rig_file)
        .unwrap()
    else {
        panic!("a belt rig")
    };
    let start = std::time::Instant::now();
    let id = identify_files(&paths, &rig_file, &request, &mut frictionlab::app::Quiet).unwrap();
    let total = start.elapsed();
    eprintln!(
        "20 recordings of {} samples: read, conditioned and mapped ({}) in {:.2} s",
        id.recordings[0].0.len(),
        id.model.positive.as_ref().unwrap().form,
        total.as_secs_f64()
    );
    assert_eq!(id.model.fit.steady_points.len(), 20);
}
