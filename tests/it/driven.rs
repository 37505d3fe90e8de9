//! Driven rigs (a measured drive force): the twin identified with its
//! truth recovered to the tolerances, standard errors whose 95 %
//! intervals cover the truth, a moving guide, two directions with
//! different friction, and the binary end to end.

use frictionlab::model::form::{coulomb_viscous, stribeck};
use std::path::PathBuf;

use frictionlab::acquire::calibrate::calibrate_driven;
use frictionlab::acquire::calibrate::Repair;
use frictionlab::driven::emulate::{emulate, DrivenEmulateSpec};
use frictionlab::driven::identify::{condition, filter_spec, fit, Conditioned, DrivenFit};
use frictionlab::driven::{DrivenRigFile, DrivenSettings};
use frictionlab::model::laws::Asymmetric;

use crate::common::{bin, repo, run_ok, scratch, stdout_of};

fn rig() -> DrivenRigFile {
    DrivenRigFile::read(&repo("recordings/driven/rig.toml")).unwrap()
}

/// A 60 s, 1 kHz twin (seed `seed`) of the shipped driven rig.
fn twin(seed: u64) -> DrivenEmulateSpec {
    let mut spec = DrivenEmulateSpec::new(rig(), repo("recordings/driven/rig.toml"));
    spec.seed = seed;
    spec
}

fn conditioned(spec: &DrivenEmulateSpec, settings: &DrivenSettings) -> Conditioned {
    let twin = emulate(spec).unwrap();
    let cal = calibrate_driven(&twin.recording, &spec.rig, None, Repair::Refuse).unwrap();
    let filter = filter_spec(None, None, 1.0 / cal.dt_s).unwrap();
    condition(
        "twin",
        cal.t0_s,
        cal.dt_s,
        cal.x_m,
        cal.force_n,
        spec.guide_speed_m_per_s,
        &filter,
        settings,
    )
    .unwrap()
}

fn identify(spec: &DrivenEmulateSpec, settings: &DrivenSettings) -> DrivenFit {
    let c = conditioned(spec, settings);
    fit(&[c], settings, None, None).unwrap()
}

fn symmetric() -> DrivenSettings {
    DrivenSettings {
        identify_mass: true,
        symmetric: true,
        ..DrivenSettings::default()
    }
}

/// The tolerances: mass within 1 %, Coulomb level within 2 %,
/// viscous coefficient within 3 %, offset within 5 % of the Coulomb level.
#[test]
fn the_twin_gives_back_its_mass_friction_and_offset() {
    let spec = twin(11);
    let f = identify(&spec, &symmetric());
    let m = f.mass_kg.unwrap();
    let o = f.offset_n.unwrap();
    let (tc, cv) = (f.positive.params["tc"], f.positive.params["cv"]);
    assert!((m.value - 95.0).abs() < 0.01 * 95.0, "mass {}", m.value);
    assert!((tc - 25.0).abs() < 0.02 * 25.0, "tc {tc}");
    assert!((cv - 150.0).abs() < 0.03 * 150.0, "cv {cv}");
    assert!((o.value - 3.0).abs() < 0.05 * 25.0, "offset {}", o.value);
    // Mirrored for the other direction.
    assert_eq!(f.negative.params["tc"], -tc);
    assert_eq!(f.negative.params["cv"], -cv);
    // The mass–friction correlations are reported.
    assert!(f.summary.correlation.contains_key("mass_kg:positive.cv"));
    // Samples near reversals and rests are left out, and counted.
    let r = &f.summary.recordings[0];
    assert!(r.excluded > 0 && r.used > r.samples / 3, "{r:?}");
}

/// Over 20 seeds the 95 % intervals (1.96 standard errors) cover the truth
/// of each parameter at least 17 times (85 %). The textbook s²(JᵀJ)⁻¹
/// ignores the filter's correlation of the residuals and is several times
/// too narrow, and without the errors-in-variables correction the noise
/// in the acceleration biases the mass low by about one standard error:
/// either fails this.
#[test]
fn standard_errors_cover_the_truth_over_twenty_seeds() {
    let mut covered = [0usize; 4];
    for seed in 1..=20 {
        let f = identify(&twin(100 + seed), &symmetric());
        let m = f.mass_kg.unwrap();
        let o = f.offset_n.unwrap();
        let b = &f.positive;
        let checks = [
            (m.value, m.stderr.unwrap(), 95.0),
            (o.value, o.stderr.unwrap(), 3.0),
            (b.params["tc"], b.stderr["tc"].unwrap(), 25.0),
            (b.params["cv"], b.stderr["cv"].unwrap(), 150.0),
        ];
        for (k, (v, se, truth)) in checks.into_iter().enumerate() {
            if (v - truth).abs() <= 1.96 * se {
                covered[k] += 1;
            }
        }
    }
    eprintln!("coverage of 20 (mass, offset, tc, cv): {covered:?}");
    for (name, c) in ["mass", "offset", "tc", "cv"].iter().zip(covered) {
        assert!(c >= 17, "{name}: {c} of 20 intervals cover the truth");
    }
}

/// A guide moving at 0.05 m/s: the body's speeds of 2 mm/s to 0.2 m/s
/// give v_rel of both signs, and the friction (a function of v_rel, not
/// of v) comes back.
#[test]
fn a_moving_guide_is_identified_in_relative_velocity() {
    let mut spec = twin(21);
    spec.guide_speed_m_per_s = 0.05;
    let f = identify(&spec, &symmetric());
    let (tc, cv) = (f.positive.params["tc"], f.positive.params["cv"]);
    assert!((tc - 25.0).abs() < 0.02 * 25.0, "tc {tc}");
    assert!((cv - 150.0).abs() < 0.03 * 150.0, "cv {cv}");
    assert!((f.mass_kg.unwrap().value - 95.0).abs() < 0.95);
}

/// Different friction each way (30 N and 120 N·s/m for v_rel > 0, 18 N
/// and 200 N·s/m for v_rel < 0), no offset: each branch fitted on its
/// own, the mass from the rig file.
#[test]
fn two_directions_get_their_own_branches() {
    let mut spec = twin(31);
    spec.offset_n = 0.0;
    spec.law = Asymmetric::new(
        coulomb_viscous::branch(30.0, 120.0),
        coulomb_viscous::branch(-18.0, -200.0),
    );
    let settings = DrivenSettings::default();
    let c = conditioned(&spec, &settings);
    let f = fit(&[c], &settings, Some(95.0), None).unwrap();
    let p = &f.positive.params;
    let n = &f.negative.params;
    assert!(
        (p["tc"] - 30.0).abs() < 0.6 && (p["cv"] - 120.0).abs() < 3.6,
        "{p:?}"
    );
    assert!(
        (n["tc"] + 18.0).abs() < 0.36 && (n["cv"] + 200.0).abs() < 6.0,
        "{n:?}"
    );
    assert!(f.mass_kg.is_none() && f.offset_n.is_none());
}

/// A nonlinear form jointly with the mass: a Stribeck twin (static 40 N
/// falling to 25 N over 10 mm/s) fitted as Stribeck.
#[test]
fn a_stribeck_branch_is_fitted_jointly_with_the_mass() {
    let mut spec = twin(41);
    let positive = stribeck::branch(40.0, 25.0, 0.01);
    spec.law = Asymmetric::new(positive, positive.mirrored());
    let settings = DrivenSettings {
        positive: stribeck::FORM,
        ..symmetric()
    };
    let f = identify(&spec, &settings);
    let p = &f.positive.params;
    assert!((p["td"] - 25.0).abs() < 0.5, "{p:?}");
    assert!((p["ts"] - 40.0).abs() < 2.0, "{p:?}");
    assert!((p["vs"] - 0.01).abs() < 0.002, "{p:?}");
    assert!((f.mass_kg.unwrap().value - 95.0).abs() < 0.95);
}

/// Two recordings fitted together (weighted by their residual variance)
/// give one model; the coefficient F/N (a rig with a normal force) is the
/// force's parameters over N.
#[test]
fn several_recordings_and_the_coefficient() {
    let settings = symmetric();
    let a = conditioned(&twin(61), &settings);
    let mut noisy = twin(62);
    noisy.force_noise_n = 2.0;
    let b = conditioned(&noisy, &settings);
    let f = fit(&[a.clone(), b], &settings, None, None).unwrap();
    let w: Vec<f64> = f.summary.recordings.iter().map(|r| r.weight).collect();
    assert_eq!(w[0], 1.0);
    // Weights 1/σ² normalised to the largest: σ the residual RMS of each
    // (the residuals are dominated by the acceleration's noise, so four
    // times the force noise costs the second about a third of its weight).
    let r: Vec<f64> = f
        .summary
        .recordings
        .iter()
        .map(|r| r.residual_rms_n)
        .collect();
    assert!(w[1] < 0.9, "the noisier recording weighs less: {w:?}");
    assert!((w[1] - (r[0] / r[1]).powi(2)).abs() < 0.05, "{w:?} {r:?}");
    assert!((f.positive.params["tc"] - 25.0).abs() < 0.5);
    assert!((f.mass_kg.unwrap().value - 95.0).abs() < 0.95);

    let coefficient = DrivenSettings {
        quantity: frictionlab::identify::Quantity::Coefficient,
        ..settings
    };
    let e = fit(std::slice::from_ref(&a), &coefficient, None, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("normal_force_n"), "{e}");
    let c = fit(std::slice::from_ref(&a), &coefficient, None, Some(10.0)).unwrap();
    let force = fit(&[a], &settings, None, None).unwrap();
    for n in ["tc", "cv"] {
        let (k, f) = (c.positive.params[n], force.positive.params[n]);
        assert!((k * 10.0 - f).abs() < 1e-9 * f.abs(), "{n}: {k} vs {f}");
    }
}

/// A recording that moves one way only cannot give the other branch: an
/// error that says so and names --symmetric.
#[test]
fn one_direction_only_is_refused_with_the_way_out() {
    let mut spec = twin(51);
    spec.guide_speed_m_per_s = -0.5; // faster than every move: v_rel < 0 always
    let settings = DrivenSettings::default();
    let c = conditioned(&spec, &settings);
    let e = fit(&[c], &settings, Some(95.0), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("v_rel > 0") && e.contains("--symmetric"), "{e}");
}

fn driven_files(dir: &std::path::Path) -> (PathBuf, PathBuf) {
    let rec = dir.join("axis.csv");
    run_ok(
        bin()
            .args(["emulate", "--rig"])
            .arg(repo("recordings/driven/rig.toml"))
            .args([
                "--duration",
                "30",
                "--sample-rate-hz",
                "1000",
                "--seed",
                "3",
            ])
            .arg("--out")
            .arg(&rec),
    );
    (rec, repo("recordings/driven/rig.toml"))
}

/// emulate → identify → compare → run on a driven rig through the binary.
#[test]
fn the_binary_takes_a_driven_rig_through_every_stage() {
    let dir = scratch("cli");
    let (rec, rig) = driven_files(&dir);
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("axis.csv.truth.json")).unwrap())
            .unwrap();
    assert_eq!(truth["kind"], "driven");
    let model = dir.join("axis.json");
    let text = stdout_of(
        bin()
            .arg("identify")
            .arg(&rec)
            .arg("--rig")
            .arg(&rig)
            .args(["--symmetric", "--out"])
            .arg(&model),
    );
    assert!(text.contains("mass:") && text.contains("offset:"), "{text}");
    // ingest writes the conditioned table with the samples a fit may use.
    let table = dir.join("states.csv");
    run_ok(
        bin()
            .arg("ingest")
            .arg(&rec)
            .arg("--rig")
            .arg(&rig)
            .arg("--out")
            .arg(&table),
    );
    let header = std::fs::read_to_string(&table).unwrap();
    assert!(
        header.starts_with("t,x,v,a,force,v_rel,fitted\n"),
        "{}",
        &header[..60]
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    let mass = m["mass_kg"]["value"].as_f64().unwrap();
    assert!((mass - 95.0).abs() < 0.95, "{mass}");
    assert!(m["offset_n"]["stderr"].as_f64().unwrap() > 0.0);
    assert_eq!(m["branches"]["positive"]["form"], "coulomb-viscous");
    // The model file reads back (schema v1 with the driven fields).
    frictionlab::identify::FrictionModel::read(&model).unwrap();

    let out = dir.join("report");
    let run = run_ok(
        bin()
            .args(["compare", "--model"])
            .arg(&model)
            .arg("--recording")
            .arg(&rec)
            .arg("--rig")
            .arg(&rig)
            .arg("--out-dir")
            .arg(&out)
            .arg("--json"),
    );
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["verdict"], "pass", "{report}");
    let err = report["metrics"]["force_relative_error_fitted_percent"]
        .as_f64()
        .unwrap();
    assert!(err < 5.0, "{err}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let verdict = html.find("id=\"verdict\"").unwrap();
    assert!(
        verdict < html.find("<figure").unwrap(),
        "verdict before the figures"
    );
    assert!(html.contains("mass (identified)"));
    for f in [
        "driven_force.svg",
        "driven_friction.png",
        "overlay.csv",
        "metrics.json",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }

    let run_dir = dir.join("run");
    let models = dir.join("models");
    let text = stdout_of(
        bin()
            .arg("run")
            .arg(&rec)
            .arg("--rig")
            .arg(&rig)
            .args(["--symmetric", "--out-dir"])
            .arg(&run_dir)
            .arg("--models-dir")
            .arg(&models),
    );
    assert!(text.contains("verdict pass"), "{text}");
    let index = std::fs::read_to_string(run_dir.join("index.html")).unwrap();
    assert!(index.contains("axis/report.html") && index.contains("Mass:"));
    assert!(models.join("model.json").is_file());
}

/// Flags of one rig kind on the other are refused by name.
#[test]
fn flags_of_the_other_rig_kind_are_refused() {
    let dir = scratch("kinds");
    let (rec, rig) = driven_files(&dir);
    let fail = |cmd: &mut std::process::Command| {
        let o = cmd.output().unwrap();
        assert!(!o.status.success());
        String::from_utf8(o.stderr).unwrap()
    };
    let e = fail(
        bin()
            .arg("identify")
            .arg(&rec)
            .arg("--rig")
            .arg(&rig)
            .args(["--positive", "auto", "--out"])
            .arg(dir.join("m.json")),
    );
    assert!(e.contains("--positive") && e.contains("auto"), "{e}");
    let e = fail(
        bin()
            .arg("identify")
            .arg(repo("recordings/belt_positive.lvm"))
            .arg("--rig")
            .arg(repo("recordings/rig.toml"))
            .args(["--symmetric", "--out"])
            .arg(dir.join("m.json")),
    );
    assert!(
        e.contains("--identify-mass or --symmetric") && e.contains("driven"),
        "{e}"
    );
    let e = fail(
        bin()
            .arg("calibrate")
            .arg(&rec)
            .arg("--rig")
            .arg(&rig)
            .arg("--out")
            .arg(dir.join("c.csv")),
    );
    assert!(e.contains("rig.kind") && e.contains("driven"), "{e}");
}

/// The twin's reference without its speed ripple: constant-speed moves at
/// 8 speeds from 2 mm/s to 0.2 m/s, both ways, as constant-speed friction
/// tests are run.
#[test]
fn a_twin_stepping_through_eight_constant_speeds_gives_its_friction_map() {
    use frictionlab::identify::{map, FormChoice, IdentifyOptions};
    let mut spec = twin(21);
    spec.ripple = 0.0;
    let settings = symmetric();
    let c = conditioned(&spec, &settings);
    let f = fit(std::slice::from_ref(&c), &settings, None, None).unwrap();
    let mass = f.mass_kg.unwrap().value;
    let points = frictionlab::driven::segments::steady_points(&[c], mass, f.offset_n, 1.0);
    // T(v_rel) = ±(25 + 150·|v_rel|): the emulator's law.
    let truth = |v: f64| v.signum() * (25.0 + 150.0 * v.abs());
    let mut speeds: Vec<f64> = points.iter().map(|p| p.speed_m_per_s).collect();
    speeds.sort_by(f64::total_cmp);
    eprintln!("{} cruises at {speeds:?}", points.len());
    // Every level in both directions: 16 speeds at least (each move's
    // cruise is one point).
    let levels = |sign: f64| {
        let mut l: Vec<f64> = speeds
            .iter()
            .filter(|v| v.signum() == sign)
            .map(|v| v.abs())
            .collect();
        l.dedup_by(|a, b| (*a / *b - 1.0).abs() < 0.1);
        l.len()
    };
    assert!(levels(1.0) >= 8 && levels(-1.0) >= 8, "{speeds:?}");
    let mut inside = 0;
    for p in &points {
        let t = truth(p.speed_m_per_s);
        assert!(
            (p.friction - t).abs() < 0.01 * t.abs(),
            "{}: {} vs {t}",
            p.input,
            p.friction
        );
        if (p.friction - t).abs() <= 2.0 * p.stderr.unwrap() {
            inside += 1;
        }
    }
    // The errors cover the truth as 2σ intervals should (95 %; at least
    // 85 % of the points, a margin for the points' count).
    assert!(
        inside as f64 >= 0.85 * points.len() as f64,
        "{inside} of {}",
        points.len()
    );
    // The map of those points: within 2 % of the true curve over the
    // speeds tested.
    let options = IdentifyOptions {
        positive: FormChoice::Form(coulomb_viscous::FORM),
        negative: FormChoice::Form(coulomb_viscous::FORM),
        ..IdentifyOptions::default()
    };
    let (positive, negative, notes) = map::fit(&points, &options).unwrap();
    assert!(notes.is_empty(), "{notes:?}");
    for (b, sign) in [(positive.unwrap(), 1.0), (negative.unwrap(), -1.0)] {
        let curve = b.branch().unwrap();
        for &v in &[2e-3, 0.02, 0.2] {
            let (got, want) = (curve.eval(v).0, truth(sign * v));
            assert!(
                (got - want).abs() < 0.02 * want.abs(),
                "{sign}·{v}: {got} vs {want}"
            );
        }
    }
}
