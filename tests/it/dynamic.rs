//! Dynamic friction laws end to end: the real reciprocating tribometer
//! recording (FrictionModels.jl's example data, `fixtures/tribometer/`),
//! a LuGre twin through `run`, and the commands' refusals.

use std::path::{Path, PathBuf};

use frictionlab::app::settings::IdentifySettings;
use frictionlab::app::tribometer::{identify_files, TribometerRequest};
use frictionlab::model::dynamic::{lugre, DynamicLaw};
use frictionlab::model::form::coulomb;

use crate::common::{bin, repo, scratch, stdout_of};

fn recording() -> PathBuf {
    repo("fixtures/tribometer/test_data_2.txt")
}

fn rig() -> PathBuf {
    repo("fixtures/tribometer/tribometer.toml")
}

/// The real recording from t = 3.789 s (its first seconds are sampled at
/// 100 Hz, the rest at 200 Hz).
fn request() -> TribometerRequest {
    IdentifySettings {
        read: frictionlab::acquire::ReadOptions {
            from_s: Some(3.789),
            ..Default::default()
        },
        ..IdentifySettings::default()
    }
    .tribometer()
    .unwrap()
}

#[test]
fn the_real_tribometer_is_far_better_fitted_by_a_dynamic_law() {
    let r = identify_files(
        &[recording()],
        &rig(),
        &request(),
        &mut frictionlab::app::Quiet,
    )
    .unwrap();
    let d = r.model.dynamic.as_ref().unwrap();
    let fit = d.fit.as_ref().expect("a dynamic law is chosen");
    // The static curve alone misses every presliding climb (41 % NRMSE);
    // the chosen law is within 5 % of the force's range.
    assert!(d.static_nrmse > 0.3, "{}", d.static_nrmse);
    assert!(d.nrmse_moving < 0.05, "{}", d.nrmse_moving);
    let score = |name: &str, e: usize| {
        d.candidates
            .iter()
            .find(|c| c.name == name && (c.elements == e || name != "gms"))
            .and_then(|c| c.heldout_rmse.zip(c.heldout_rmse_se))
            .unwrap()
    };
    let (st, _) = score("static", 0);
    let (lg, lg_se) = score("lugre", 1);
    let (dh, _) = score("dahl", 1);
    let (g2, g2_se) = score("gms", 2);
    assert!(dh < st / 10.0 && g2 < st / 10.0, "{st} {dh} {g2}");
    // The climb is straight with a corner: LuGre's exponential approach
    // is more than twice as far off, by many standard errors.
    assert!(
        lg > 2.0 * g2 && lg - g2 > 20.0 * (lg_se + g2_se),
        "{lg} {g2}"
    );
    assert_eq!(
        fit.law,
        frictionlab::model::dynamic::gms::LAW,
        "{}",
        d.reason
    );
    // The law's presliding against the measured: stiffness within 15 %,
    // break-away displacement within 10 %.
    let (m, s) = (d.measured_presliding, d.simulated_presliding.unwrap());
    assert!((s.stiffness_n_per_m / m.stiffness_n_per_m - 1.0).abs() < 0.15);
    assert!((s.breakaway_m / m.breakaway_m - 1.0).abs() < 0.10);
    assert!(m.reversals >= 95, "{}", m.reversals);
    // The window where the contact is loaded, and the sliding levels
    // (about 2.4 N each way, under a 4.8 N load).
    assert!(
        d.window_s[0] > 6.0 && d.window_s[1] < 211.0,
        "{:?}",
        d.window_s
    );
    let tc = |b: &Option<frictionlab::identify::model_file::FittedBranch>| {
        b.as_ref().unwrap().params["tc"]
    };
    assert!((2.2..2.7).contains(&tc(&r.model.positive)));
    assert!((-2.5..-2.0).contains(&tc(&r.model.negative)));
}

#[test]
fn a_static_curve_the_folds_do_not_determine_is_not_scored() {
    // LuGre with a shaped Stribeck curve as its static part: the real
    // tribometer's sliding speeds barely span a fall, and a fold refitted
    // without its strokes has parameters with errors wider than the
    // measured forces (`ts` ± 38 N against forces of 2.6 N). Scored where
    // it extrapolates, such a curve gave a held-out RMS of 1.3e8 N; now the
    // static candidate is left unscored, with the reason.
    use frictionlab::identify::select::FormChoice;
    use frictionlab::model::form::stribeck_shape;
    let settings = IdentifySettings {
        read: frictionlab::acquire::ReadOptions {
            from_s: Some(3.789),
            ..Default::default()
        },
        positive: Some(FormChoice::Form(stribeck_shape::FORM)),
        negative: Some(FormChoice::Form(stribeck_shape::FORM)),
        law: Some("lugre".parse().unwrap()),
        ..IdentifySettings::default()
    };
    let r = identify_files(
        &[recording()],
        &rig(),
        &settings.tribometer().unwrap(),
        &mut frictionlab::app::Quiet,
    )
    .unwrap();
    let d = r.model.dynamic.as_ref().unwrap();
    let st = &d.candidates[0];
    assert_eq!(st.name, "static");
    assert!(st.heldout_rmse.is_none(), "{st:?}");
    let note = st.note.as_deref().unwrap();
    assert!(
        note.contains("not determined") && note.contains("fold"),
        "{note}"
    );
    // The law's own held-out error is a force of the recording's size.
    let lugre = d.candidates.iter().find(|c| c.name == "lugre").unwrap();
    assert!(lugre.heldout_rmse.unwrap() < 2.6, "{lugre:?}");
}

#[test]
fn identify_and_compare_write_a_model_and_a_report_from_the_command_line() {
    let dir = scratch("cli");
    let model = dir.join("tribo.json");
    let text = stdout_of(
        bin()
            .args(["identify"])
            .arg(recording())
            .arg("--rig")
            .arg(rig())
            .args(["--from-s", "3.789", "--law", "lugre", "--out"])
            .arg(&model),
    );
    assert!(
        text.contains("dynamic law lugre") && text.contains("sigma0"),
        "{text}"
    );
    let m = frictionlab::identify::FrictionModel::read(&model).unwrap();
    let law = m.dynamic_law().unwrap().unwrap();
    assert_eq!(law.law, lugre::LAW);
    let report = dir.join("report");
    let text = stdout_of(
        bin()
            .args(["compare", "--model"])
            .arg(&model)
            .arg("--recording")
            .arg(recording())
            .arg("--rig")
            .arg(rig())
            .args(["--from-s", "3.789", "--out-dir"])
            .arg(&report),
    );
    assert!(text.contains("NRMSE"), "{text}");
    let html = std::fs::read_to_string(report.join("report.html")).unwrap();
    for id in [
        "tribometer_force",
        "tribometer_hysteresis",
        "tribometer_presliding",
        "tribometer_speed",
        "candidates",
        "dynamic-params",
    ] {
        assert!(html.contains(&format!("id=\"{id}\"")), "no {id}");
    }
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("metrics.json")).unwrap())
            .unwrap();
    assert_eq!(metrics["kind"], "tribometer");
    assert!(metrics["metrics"]["force_nrmse"].as_f64().unwrap() < 0.1);
    // ingest: the calibrated recording with its strokes.
    let table = dir.join("ingested.csv");
    stdout_of(
        bin()
            .args(["ingest"])
            .arg(recording())
            .arg("--rig")
            .arg(rig())
            .args(["--from-s", "3.789", "--out"])
            .arg(&table),
    );
    let head = std::fs::read_to_string(&table).unwrap();
    assert!(
        head.starts_with("t,x,v,friction_n,normal_n,fitted,direction,stroke,travel_m"),
        "{}",
        &head[..80]
    );
}

/// `identify` of `recording` with `rig` and `flags`, expected to fail
/// without writing `out`: its error message.
fn refused(recording: &Path, rig: &Path, flags: &[&str], out: &Path) -> String {
    let run = bin()
        .arg("identify")
        .arg(recording)
        .arg("--rig")
        .arg(rig)
        .args(flags)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(!run.status.success() && !out.exists());
    String::from_utf8_lossy(&run.stderr).into_owned()
}

#[test]
fn bad_settings_and_files_are_refused_by_name() {
    let out = scratch("refusals").join("m.json");
    let (rec, rig) = (recording(), rig());
    // The recording's start is not uniformly sampled: the error says from
    // where it is.
    let e = refused(&rec, &rig, &[], &out);
    assert!(
        e.contains("--from-s 3.789") && e.contains("line 403"),
        "{e}"
    );
    // A belt rig's setting on a tribometer, a tribometer's on a belt rig.
    let e = refused(
        &rec,
        &rig,
        &["--from-s", "3.789", "--method", "output-error"],
        &out,
    );
    assert!(e.contains("method") && e.contains("tribometer"), "{e}");
    let belt = (
        repo("recordings/belt_positive.lvm"),
        repo("recordings/rig.toml"),
    );
    let e = refused(&belt.0, &belt.1, &["--law", "lugre"], &out);
    assert!(e.contains("law") && e.contains("tribometer"), "{e}");
    let e = refused(&rec, &rig, &["--from-s", "3.789", "--law", "lugree"], &out);
    assert!(e.contains("lugre") && e.contains("gms"), "{e}");
}

/// Uniform noise of width `width` (xorshift from `seed`): a twin's
/// sensor noise, the same on every run.
fn uniform_noise(seed: u64, width: f64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * width
    }
}

/// A LuGre twin of a tribometer written as a CSV recording: strokes of
/// 230 µm at 0.26 mm/s with dwells, the position quantised to 0.1 µm.
fn write_twin(dir: &Path) -> PathBuf {
    let truth = DynamicLaw {
        law: lugre::LAW,
        elements: 1,
        params: vec![6e4, 300.0, 0.0],
        positive: coulomb::branch(2.3),
        negative: coulomb::branch(-2.25),
    };
    // Twenty periods of 2·(0.885 s + 1 s) at 200 Hz.
    let (t, x) =
        frictionlab::acquire::emulate::reciprocating_motion(230e-6, 260e-6, 1.0, 200.0, 75.4, 1e-7);
    let n = t.len();
    let f = truth.force_along(&t, &x, 0.0);
    let mut csv = String::from("t_s,position_m,friction_n\n");
    let mut noise = uniform_noise(7, 0.02);
    for i in 0..n {
        csv.push_str(&format!("{},{},{}\n", t[i], x[i], f[i] + noise()));
    }
    let path = dir.join("twin.csv");
    std::fs::write(&path, csv).unwrap();
    std::fs::write(
        dir.join("rig.toml"),
        "[rig]\nkind = \"tribometer\"\n\n[channels.displacement]\ncolumn = \"position_m\"\nvolts_per_unit = 1.0\n\n[channels.friction]\ncolumn = \"friction_n\"\nvolts_per_unit = 1.0\n",
    )
    .unwrap();
    path
}

#[test]
fn run_on_a_lugre_twin_picks_lugre_and_reports_it() {
    let dir = scratch("run");
    let twin = write_twin(&dir);
    let text = stdout_of(bin().current_dir(&dir).args(["run"]).arg(&twin).args([
        "--models-dir",
        "models",
        "--out-dir",
        "report",
    ]));
    assert!(text.contains("verdict pass"), "{text}");
    let model = frictionlab::identify::FrictionModel::read(&dir.join("models/model.json")).unwrap();
    let law = model.dynamic_law().unwrap().unwrap();
    assert_eq!(
        law.law,
        lugre::LAW,
        "{}",
        model.dynamic.as_ref().unwrap().reason
    );
    assert!(
        (law.params[0] / 6e4 - 1.0).abs() < 0.05,
        "{}",
        law.params[0]
    );
    assert!(dir.join("report/report.html").is_file());
    // The law on a spring–slider: from rest to steady sliding at the
    // positive static level (a constant curve: stable sliding).
    let table = dir.join("slider.csv");
    let text = stdout_of(
        bin()
            .args(["slider", "--model"])
            .arg(dir.join("models/model.json"))
            .args([
                "--mass-kg",
                "0.5",
                "--stiffness-n-per-m",
                "2000",
                "--segments",
                "10:0.001",
                "--dt-out",
                "0.01",
                "--out",
            ])
            .arg(&table),
    );
    assert!(text.contains("1001 samples"), "{text}");
    let csv = std::fs::read_to_string(&table).unwrap();
    assert!(csv.starts_with("t_s,load_point_m,slip_m,v_m_per_s,friction_n,z_m"));
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let tc = model.positive.as_ref().unwrap().params["tc"];
    assert!((last[4] - tc).abs() < 1e-4 * tc, "{} vs {tc}", last[4]);
    // A memoryless model is refused by name.
    let run = bin()
        .args(["slider", "--model"])
        .arg(&twin)
        .args([
            "--mass-kg",
            "1",
            "--stiffness-n-per-m",
            "1",
            "--segments",
            "1:0.001",
            "--dt-out",
            "0.1",
            "--out",
        ])
        .arg(dir.join("no.csv"))
        .output()
        .unwrap();
    assert!(!run.status.success() && !dir.join("no.csv").exists());
}

/// A servo axis's twin: a 2 kg body driven along a sine of 1 mm at 0.5 Hz
/// (reversals every second) against a LuGre contact with damping (σ1 ≠ 0:
/// without it LuGre on a Coulomb curve is Dahl with α = 1), the drive force
/// m·a + F recorded with 10 mN of noise and the position at 0.1 µm, 1 kHz.
fn write_servo_twin(dir: &Path) -> PathBuf {
    let truth = DynamicLaw {
        law: lugre::LAW,
        elements: 1,
        params: vec![1e5, 100.0, 0.0],
        positive: coulomb::branch(2.0),
        negative: coulomb::branch(-1.8),
    };
    let (fs, mass, amp, w) = (1000.0, 2.0, 1e-3, std::f64::consts::PI);
    let t: Vec<f64> = (0..20_000).map(|i| i as f64 / fs).collect();
    let x: Vec<f64> = t.iter().map(|t| amp * (w * t).sin()).collect();
    let friction = truth.force_along(&t, &x, 0.0);
    let mut csv = String::from("t_s,position_m,force_n\n");
    let mut noise = uniform_noise(11, 0.035);
    for i in 0..t.len() {
        let e = noise();
        let a = -amp * w * w * (w * t[i]).sin();
        let xq = (x[i] / 1e-7).round() * 1e-7;
        csv.push_str(&format!("{},{},{}\n", t[i], xq, mass * a + friction[i] + e));
    }
    let path = dir.join("servo.csv");
    std::fs::write(&path, csv).unwrap();
    std::fs::write(
        dir.join("rig.toml"),
        "[rig]\nkind = \"driven\"\nblock_mass_kg = 2.0\n\n[channels.displacement]\ncolumn = \"position_m\"\nvolts_per_unit = 1.0\n\n[channels.force]\ncolumn = \"force_n\"\nvolts_per_unit = 1.0\n",
    )
    .unwrap();
    path
}

#[test]
fn a_servo_axis_twin_gives_back_its_lugre_law_through_the_driven_rig() {
    let dir = scratch("servo");
    let twin = write_servo_twin(&dir);
    let model_path = dir.join("servo.json");
    let text = stdout_of(
        bin()
            .arg("identify")
            .arg(&twin)
            .arg("--rig")
            .arg(dir.join("rig.toml"))
            .args(["--law", "auto", "--cutoff-hz", "400", "--out"])
            .arg(&model_path),
    );
    assert!(text.contains("dynamic law lugre"), "{text}");
    let model = frictionlab::identify::FrictionModel::read(&model_path).unwrap();
    let law = model.dynamic_law().unwrap().unwrap();
    assert_eq!(law.law, lugre::LAW);
    // σ0 and σ1 within 10 %, the static levels within 2 %. σ1 acts
    // through dz/dt, the fastest part of the force: the driven chain's
    // low-pass smears it, so the cutoff is set well above the presliding's
    // bandwidth (at the default 40 Hz σ1 comes out at half, 49 N·s/m).
    assert!(
        (law.params[0] / 1e5 - 1.0).abs() < 0.10,
        "{}",
        law.params[0]
    );
    assert!(
        (law.params[1] / 100.0 - 1.0).abs() < 0.10,
        "{}",
        law.params[1]
    );
    assert!((law.positive.value(0.0) / 2.0 - 1.0).abs() < 0.02);
    assert!((law.negative.value(0.0) / -1.8 - 1.0).abs() < 0.02);
    // The static curve alone misses the presliding by far.
    let d = model.dynamic.as_ref().unwrap();
    assert!(
        d.static_nrmse > 3.0 * d.nrmse_moving,
        "{} {}",
        d.static_nrmse,
        d.nrmse_moving
    );
    assert!(d.static_curve.is_some());
    // compare predicts the drive force with the law along the measured
    // motion: near the reversals the memoryless branches jump between
    // ±Coulomb where the contact's presliding force turns smoothly, so the
    // law's error is well below theirs (both stated), and the overlay has
    // both predictions.
    let report = dir.join("report");
    stdout_of(
        bin()
            .args(["compare", "--model"])
            .arg(&model_path)
            .arg("--recording")
            .arg(&twin)
            .arg("--rig")
            .arg(dir.join("rig.toml"))
            .arg("--out-dir")
            .arg(&report),
    );
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("metrics.json")).unwrap())
            .unwrap();
    let m = &metrics["metrics"];
    assert_eq!(m["friction"], "lugre", "{m}");
    assert_eq!(m["open_loop_friction"], "lugre", "{m}");
    // The open loop integrates the body with the law's state under the
    // recorded force: it tracks the 1 mm sine within 3 % (the memoryless
    // branches' loop, which the model also has, was measured at 12 %).
    assert!(m["position"]["nrmse"].as_f64().unwrap() < 0.03, "{m}");
    let law_error = m["force_relative_error_percent"].as_f64().unwrap();
    let branches_error = m["force_relative_error_branches_percent"].as_f64().unwrap();
    assert!(
        law_error < 0.5 * branches_error,
        "{law_error} vs {branches_error}"
    );
    let overlay = frictionlab::table::read(&report.join("overlay.csv")).unwrap();
    assert!(overlay.column("force_predicted_branches").is_some());
    let html = std::fs::read_to_string(report.join("report.html")).unwrap();
    assert!(
        html.contains("with the dynamic law lugre"),
        "no dynamic-law criterion"
    );
}
