//! The `frictionlab` binary end to end: outputs, summaries and errors.

use crate::common::{bin, run_ok, scratch};
use std::path::PathBuf;
use std::process::Command;

/// Runs the command and insists that it succeeds, showing its stderr if not.

#[test]
fn simulate_writes_trajectory_events_and_a_json_summary() {
    let dir = scratch("sim");
    let out = dir.join("traj.csv");
    let events = dir.join("events.csv");
    let pq = dir.join("traj.parquet");
    let run = run_ok(
        bin()
            .args([
                "simulate",
                "--x0=0,-0.1,0,-0.1",
                "--t-start",
                "10",
                "--t-end",
                "60",
            ])
            .args(["--dt-out", "0.5", "--json", "--out"])
            .arg(&out)
            .arg("--events")
            .arg(&events),
    );
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    // Grid 10, 10.5, …, 60: 101 rows.
    assert_eq!(report["rows_written"], 101);
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,x1,x2,y1,y2,phase"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 101);
    assert!(rows[0].starts_with("10.0,"));
    assert!(rows[100].starts_with("60.0,"));
    let ev = std::fs::read_to_string(&events).unwrap();
    assert!(ev.starts_with("t,kind,x1,x2,y1,y2\n"));
    let n_events = ev.lines().count() - 1;
    let counted: u64 = report["events"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(n_events as u64, counted);
    assert!(counted > 0);
    for line in ev.lines().skip(1) {
        let t: f64 = line.split(',').next().unwrap().parse().unwrap();
        assert!((10.0..=60.0).contains(&t));
    }
    let f = report["stick_fraction"].as_f64().unwrap();
    assert!(f > 0.0 && f < 1.0);

    // Parquet by extension; PAR1 magic at both ends.
    run_ok(bin().args(["simulate", "--t-end", "5", "--out"]).arg(&pq));
    let bytes = std::fs::read(&pq).unwrap();
    assert_eq!(&bytes[..4], b"PAR1");
    assert_eq!(&bytes[bytes.len() - 4..], b"PAR1");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_gives_a_named_error_and_writes_nothing() {
    let dir = scratch("bad");
    let out = dir.join("traj.csv");
    let cases: [&[&str]; 5] = [
        &["simulate", "--param", "alpha1=-1"],
        &["simulate", "--param", "alpha9=1"],
        &[
            "simulate", "--law", "mu2", "--param", "mud=2", "--param", "mu0=1",
        ],
        &["simulate", "--x0=0,0"],
        &["simulate", "--t-end", "nan"],
    ];
    let expect = ["alpha1", "alpha9", "mud", "4 values", "t_end"];
    for (args, word) in cases.iter().zip(expect) {
        let run = bin().args(*args).arg("--out").arg(&out).output().unwrap();
        assert!(!run.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(err.contains(word), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} left an output file");
    }
    let run = bin()
        .args(["simulate", "--out"])
        .arg(dir.join("traj.xlsx"))
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains(".csv or .parquet"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn config_file_and_flags_combine() {
    let dir = scratch("cfg");
    let cfg = dir.join("model.toml");
    std::fs::write(
        &cfg,
        "rig_kind = \"block-only\"\nlaw = \"coulomb\"\nmu0 = 1.0\nmud = 0.4\nvb = 0.3\nx0 = [-0.2, 0.3]\nt_end = 20\n",
    )
    .unwrap();
    let run = run_ok(
        bin()
            .args(["simulate", "--json", "--config"])
            .arg(&cfg)
            .args(["--t-end", "30"]),
    );
    let r: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(r["t_end"], 30.0);
    assert_eq!(r["rig_kind"], "block-only");
    // Closed-form period π + 2·atan(0.3/0.6) + 2·0.6/0.3 ≈ 8.069: four
    // stick→slip transitions by τ = 30 (at 4, 12.07, 20.14, 28.21).
    assert_eq!(r["events"]["stick_to_slip"], 4);
    std::fs::write(&cfg, "alpha1 = 2\nbogus = 1\n").unwrap();
    let run = bin()
        .args(["simulate", "--config"])
        .arg(&cfg)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        !run.status.success() && err.contains("bogus") && err.contains("model.toml"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn params_prints_the_rig_in_nondimensional_form() {
    let run = run_ok(bin().args(["params", "--rig", "recordings/rig.toml", "--json"]));
    let r: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let p = &r["params"];
    assert!((p["alpha1"].as_f64().unwrap() - 1.87).abs() < 1e-12);
    assert!((p["beta3"].as_f64().unwrap() - 2.47).abs() < 1e-12);
    assert!((p["vb"].as_f64().unwrap() - 0.06).abs() < 1e-5);
    assert!((r["scales"]["length_m"].as_f64().unwrap() - 0.01815).abs() < 1e-15);
    let run = bin()
        .args(["params", "--rig", "no/such/rig.toml"])
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("no/such/rig.toml"));
}

fn scipy_fixture(name: &str) -> serde_json::Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/scipy/signal")
        .join(name);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["data"].clone()
}

fn design_flags(case: &serde_json::Value) -> Vec<String> {
    let cutoff: Vec<String> = case["cutoff_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap().to_string())
        .collect();
    vec![
        "--order".into(),
        case["order"].to_string(),
        "--ripple-db".into(),
        case["ripple_db"].to_string(),
        "--attenuation-db".into(),
        case["attenuation_db"].to_string(),
        "--cutoff-hz".into(),
        cutoff.join(","),
        "--sample-rate-hz".into(),
        case["sample_rate_hz"].to_string(),
        "--band".into(),
        case["band"].as_str().unwrap().to_string(),
    ]
}

#[test]
fn filter_design_and_order_print_scipy_values() {
    let designs = scipy_fixture("designs.json");
    // A band-stop design of order 7: 14 poles, 7 sections.
    let case = designs
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["band"] == "bandstop" && c["order"] == 7)
        .unwrap();
    let run = run_ok(
        bin()
            .args(["filter", "design", "--kind", "elliptic", "--json"])
            .args(design_flags(case)),
    );
    let got: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let rows = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .flat_map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
            .collect()
    };
    let (a, b) = (rows(&got["sos"]), rows(&case["sos"]));
    assert_eq!(a.len(), 7 * 6);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() <= 1e-9 * y.abs().max(1.0), "{x} vs {y}");
    }
    assert_eq!(got["poles"].as_array().unwrap().len(), 14);
    assert_eq!(got["zeros"].as_array().unwrap().len(), 14);
    let k = case["gain"].as_f64().unwrap();
    assert!((got["gain"].as_f64().unwrap() - k).abs() <= 1e-12 * k);

    let run = run_ok(bin().args([
        "filter",
        "order",
        "--passband-hz",
        "100,200",
        "--stopband-hz",
        "80,230",
        "--ripple-db",
        "0.5",
        "--attenuation-db",
        "60",
        "--sample-rate-hz",
        "1000",
        "--json",
    ]));
    let got: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(got["order"], 6, "ellipord gives 6");
    assert_eq!(got["band"], "bandpass");
}

#[test]
fn filter_apply_zero_phase_matches_sosfiltfilt_and_adds_columns() {
    let data = scipy_fixture("filtfilt.json");
    let x: Vec<f64> = data["x"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let case = &data["cases"][0];
    assert!(case["padlen"].is_null() && case["order"] == 8);
    let want: Vec<f64> = case["y"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let dir = scratch("apply");
    let input = dir.join("in.csv");
    let mut text = String::from("t,laser\n");
    for (i, v) in x.iter().enumerate() {
        text.push_str(&format!("{:?},{v:?}\n", i as f64 * 1e-3));
    }
    std::fs::write(&input, text).unwrap();
    for ext in ["csv", "parquet"] {
        let output = dir.join(format!("out.{ext}"));
        run_ok(
            bin()
                .args(["filter", "apply", "--column", "laser", "--zero-phase"])
                .args(["--derivative", "central", "--input"])
                .arg(&input)
                .args(design_flags(case))
                .arg("--output")
                .arg(&output),
        );
        let df = frictionlab::table::read(&output).unwrap();
        let names = df.names();
        assert_eq!(names, ["t", "laser", "laser_filtered", "laser_derivative"]);
        let y = frictionlab::table::f64_column(&df, "laser_filtered", &output).unwrap();
        let worst = y
            .iter()
            .zip(&want)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "{ext}: worst {worst:e}");
        // The derivative column is the central difference of the filtered one.
        let d = frictionlab::table::f64_column(&df, "laser_derivative", &output).unwrap();
        let mid = 1000;
        let expected = (y[mid + 1] - y[mid - 1]) / 2e-3;
        assert!((d[mid] - expected).abs() < 1e-9 * expected.abs().max(1.0));
    }
}

#[test]
fn filter_apply_names_bad_rows_and_columns_and_writes_nothing() {
    let dir = scratch("apply-bad");
    let input = dir.join("in.csv");
    let mut text = String::from("t,laser\n");
    for i in 0..200 {
        let v = if i == 120 {
            "abc".to_string()
        } else {
            format!("{}", (i as f64 * 0.1).sin())
        };
        text.push_str(&format!("{},{v}\n", i as f64 * 1e-3));
    }
    std::fs::write(&input, text).unwrap();
    let output = dir.join("out.csv");
    let flags = [
        "--order",
        "4",
        "--ripple-db",
        "0.1",
        "--attenuation-db",
        "60",
    ];
    let base = |column: &str, fs: &str| {
        let mut c = bin();
        c.args(["filter", "apply", "--column", column])
            .args(flags)
            .args([
                "--cutoff-hz",
                "40",
                &format!("--sample-rate-hz={fs}"),
                "--input",
            ])
            .arg(&input)
            .arg("--output")
            .arg(&output);
        c
    };
    let stderr = |mut c: Command| {
        let run = c.output().unwrap();
        assert_eq!(run.status.code(), Some(2));
        String::from_utf8_lossy(&run.stderr).into_owned()
    };
    let e = stderr(base("laser", "1000"));
    assert!(
        e.contains("in.csv") && e.contains("`laser`") && e.contains("row 121"),
        "{e}"
    );
    let e = stderr(base("force", "1000"));
    assert!(
        e.contains("no column `force`") && e.contains("`t`, `laser`"),
        "{e}"
    );
    let e = stderr(base("t", "-5"));
    assert!(e.contains("`sample_rate_hz`"), "{e}");
    assert!(!output.exists());
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        1,
        "no temporary file left"
    );
}

#[test]
fn emulate_inspect_and_calibrate_end_to_end() {
    let dir = scratch("emulate");
    let rig = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("recordings/rig.toml");
    let out = dir.join("rec.csv");
    let run = run_ok(
        bin()
            .args([
                "emulate",
                "--duration",
                "3",
                "--sample-rate-hz",
                "500",
                "--seed",
                "9",
                "--rest",
                "0.5",
                "--json",
            ])
            .arg("--rig")
            .arg(&rig)
            .arg("--out")
            .arg(&out),
    );
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["samples"], 1501);
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("rec.csv.truth.json")).unwrap())
            .unwrap();
    assert_eq!(truth["schema"], "frictionlab.emulate-truth.v1");
    assert_eq!(truth["seed"], 9);
    assert_eq!(truth["law"]["kind"], "measured");
    assert_eq!(truth["law"]["positive"]["form"], "linear");

    let run = run_ok(bin().arg("inspect").arg(&out).arg("--json"));
    let info: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(info["format"], "csv");
    let names: Vec<&str> = info["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["Laser", "Hall"]);
    assert_eq!(info["channels"][0]["samples"], 1501);
    assert!((info["channels"][0]["sample_rate_hz"].as_f64().unwrap() - 500.0).abs() < 1e-9);

    let cal = dir.join("cal.parquet");
    let run = run_ok(
        bin()
            .arg("calibrate")
            .arg(&out)
            .arg("--rig")
            .arg(&rig)
            .args(["--tare", "0.5", "--json", "--out"])
            .arg(&cal),
    );
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert!((report["displacement_offset_volts"].as_f64().unwrap() - 5.0).abs() < 1e-3);
    let df = frictionlab::table::read(&cal).unwrap();
    let cols = df.names();
    assert_eq!(cols, ["t", "x", "phi", "y"]);

    // Bad settings: a named error and no files.
    let bad = dir.join("bad.csv");
    let run = bin()
        .args(["emulate", "--duration", "3", "--sample-rate-hz=-5"])
        .arg("--rig")
        .arg(&rig)
        .arg("--out")
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("`sample_rate_hz`"));
    assert!(!bad.exists() && !dir.join("bad.csv.truth.json").exists());
}

#[test]
fn identify_on_the_shipped_recordings_writes_a_model_file() {
    // The README's first command, with the model written to a scratch dir.
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let out = scratch("identify").join("paper.json");
    run_ok(
        bin()
            .current_dir(&root)
            .args([
                "identify",
                "recordings/belt_positive.lvm",
                "recordings/belt_negative.lvm",
            ])
            .args(["--rig", "recordings/rig.toml", "--tare", "1"])
            .args([
                "--belt-speed-m-per-s",
                "0.0333",
                "--belt-speed-m-per-s=-0.0333",
                "--out",
            ])
            .arg(&out),
    );
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(model["schema"], "frictionlab.friction-model.v1");
    assert_eq!(model["branches"]["positive"]["form"], "linear");
    // The negative belt settles into steady sliding over a narrow band of
    // speeds, which does not determine the double exponential's decay
    // speeds: the requested form stays the default, and a fit that cannot
    // be reported as it is falls back to a simpler form, saying so.
    let negative = &model["branches"]["negative"];
    let form = negative["form"].as_str().unwrap();
    if form != "double-exponential" {
        let warnings = negative["warnings"].to_string();
        assert!(
            warnings.contains("double-exponential")
                && warnings.contains(&format!("fell back to {form}")),
            "{form}: {warnings}"
        );
    }
    // The truth of the shipped recordings: Ts+ = 3.63 N (recordings/README.md).
    let ts = model["branches"]["positive"]["params"]["ts"]
        .as_f64()
        .unwrap();
    assert!((ts - 3.63).abs() < 0.02 * 3.63, "ts+ {ts}");
    let hashes = model["provenance"]["sha256"].as_array().unwrap();
    assert_eq!(hashes.len(), 2);
    assert_eq!(hashes[0].as_str().unwrap().len(), 64);
    assert!(model["fit"]["recordings"].as_array().unwrap().len() == 2);
}

#[test]
fn run_with_no_arguments_reports_the_shipped_recordings() {
    // The README's first command (`run`), with models/ and report/ in a
    // scratch dir: one model from both recordings, one report per
    // recording, an index linking them, and on the positive belt (sustained
    // stick-slip) the agreement: displacement NRMSE of the
    // resynchronised run under 5 %, period within 1 %.
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = scratch("run");
    let out = run_ok(
        bin()
            .current_dir(&root)
            .arg("run")
            .arg("--out-dir")
            .arg(dir.join("report"))
            .arg("--models-dir")
            .arg(dir.join("models")),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("report: "), "{stdout}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("identifying") && stderr.contains("comparing"),
        "{stderr}"
    );
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("models/paper.json")).unwrap())
            .unwrap();
    assert_eq!(model["provenance"]["input"].as_array().unwrap().len(), 2);
    let index = std::fs::read_to_string(dir.join("report/index.html")).unwrap();
    for name in ["belt_positive", "belt_negative"] {
        assert!(
            index.contains(&format!("href=\"{name}/report.html\"")),
            "{name}"
        );
        let m: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("report/{name}/metrics.json"))).unwrap(),
        )
        .unwrap();
        assert!(m["metrics"]["samples"].as_u64().unwrap() > 20_000);
    }
    let m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("report/belt_positive/metrics.json")).unwrap(),
    )
    .unwrap();
    let nrmse = m["metrics"]["displacement_resync"]["nrmse"]
        .as_f64()
        .unwrap();
    assert!(nrmse < 0.05, "resynchronised NRMSE {nrmse}");
    let period = m["metrics"]["period_s"]["relative_error"].as_f64().unwrap();
    assert!(period.abs() < 0.01, "period error {period}");
    // The names: stdout's summary speaks of the dominant period, and
    // nothing is called a bare "period".
    assert!(stdout.contains("dominant period"), "{stdout}");
    assert!(!stdout.contains("; period"), "{stdout}");

    // Every warning of a report is on stderr, in its metrics.json and in
    // the index (the model's once, above the table); none is hidden. No
    // progress line reaches a stderr that is not a terminal.
    assert!(
        !stderr.contains('\r'),
        "a progress line on a pipe: {stderr:?}"
    );
    let escape = frictionlab::report::html::escape;
    let mut seen = 0;
    for name in ["belt_positive", "belt_negative"] {
        let m: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("report/{name}/metrics.json"))).unwrap(),
        )
        .unwrap();
        for w in m["warnings"].as_array().unwrap() {
            let w = w.as_str().unwrap();
            // The model's warnings once, unprefixed; a recording's under
            // its name.
            let line = if w.starts_with("model, ") {
                format!("frictionlab run: warning: {w}\n")
            } else {
                format!("frictionlab run: warning: recordings/{name}.lvm: {w}\n")
            };
            assert!(stderr.contains(&line), "{name}: {w} not on stderr");
            assert_eq!(stderr.matches(&line).count(), 1, "{name}: {w} said twice");
            assert!(index.contains(&escape(w)), "{name}: {w} not in the index");
            seen += 1;
        }
    }
    // The negative belt's double exponential falls back, which is said;
    // the shipped example's own settings (the filter chosen from each
    // recording, as `init` writes it) draw no warning.
    assert!(seen > 0, "no warning at all: {stderr}");
    // Every warning reads on one line of at most 300 characters.
    for line in stderr.lines().filter(|l| l.contains("warning: ")) {
        assert!(
            line.chars().count() <= 300,
            "{} characters: {line}",
            line.chars().count()
        );
    }
    assert!(!stderr.contains("cutoff is below"), "{stderr}");
    assert!(!stderr.contains("cutoff_hz"), "{stderr}");

    // The negative belt settles into steady sliding, and its report says
    // so instead of calling the motion sensitive to its initial state; its
    // verdict compares the free run and grades neither a period nor a
    // cycle amplitude.
    let page = std::fs::read_to_string(dir.join("report/belt_negative/report.html")).unwrap();
    assert!(page.contains("both settle into steady sliding"));
    assert!(!page.contains("drifts away: the motion is sensitive to its initial state"));
    let m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("report/belt_negative/metrics.json")).unwrap(),
    )
    .unwrap();
    let names: Vec<&str> = m["criteria"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert!(names.iter().any(|n| n.contains("free run")), "{names:?}");
    assert!(
        !names
            .iter()
            .any(|n| n.contains("amplitude") || n.contains("period")),
        "{names:?}"
    );
    // The positive belt sticks and slips throughout: its page keeps the
    // paragraph on the sensitivity to the initial state.
    let page = std::fs::read_to_string(dir.join("report/belt_positive/report.html")).unwrap();
    assert!(page.contains("drifts away: the motion is sensitive to its initial state"));
}

#[test]
fn run_refuses_a_bad_manifest_and_writes_nothing() {
    let dir = scratch("bad-run");
    let manifest = dir.join("run.toml");
    std::fs::write(
        &manifest,
        "rig = \"rig.toml\"\nmodel = \"m\"\n[[recording]]\nfile = \"a.lvm\"\nbelt_speed = 1.0\n",
    )
    .unwrap();
    let out = bin()
        .arg("run")
        .arg("--manifest")
        .arg(&manifest)
        .arg("--out-dir")
        .arg(dir.join("report"))
        .arg("--models-dir")
        .arg(dir.join("models"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("run.toml") && stderr.contains("belt_speed"),
        "{stderr}"
    );
    assert!(!dir.join("report").exists() && !dir.join("models").exists());
}

/// `init` writes a rig file and a manifest that `params --rig` and `run`
/// take as they are (once the recording they name is there), refuses to
/// overwrite them, and `completions` prints a script.
#[test]
fn init_templates_are_accepted_by_params_and_run() {
    let dir = scratch("init");
    for (kind, emulate) in [
        ("two-dof", vec!["--rest", "1", "--duration", "12"]),
        ("driven", vec!["--duration", "12"]),
    ] {
        let d = dir.join(kind);
        let text = String::from_utf8(
            run_ok(crate::common::bin().args(["init", "--kind", kind]).arg(&d)).stdout,
        )
        .unwrap();
        assert!(text.contains("run.toml"), "{text}");
        let rig = d.join("rig.toml");
        if kind != "driven" {
            run_ok(crate::common::bin().args(["params", "--rig"]).arg(&rig));
        }
        run_ok(
            crate::common::bin()
                .args(["emulate", "--rig"])
                .arg(&rig)
                .args(["--sample-rate-hz", "1000"])
                .args(&emulate)
                .arg("--out")
                .arg(d.join("recording.lvm")),
        );
        let run = run_ok(
            crate::common::bin()
                .args(["run", "--manifest"])
                .arg(d.join("run.toml"))
                .arg("--out-dir")
                .arg(d.join("report"))
                .arg("--models-dir")
                .arg(d.join("models")),
        );
        assert!(d.join("report/index.html").is_file(), "{run:?}");
        assert!(d.join("models/model.json").is_file());
        let again = crate::common::bin()
            .args(["init", "--kind", kind])
            .arg(&d)
            .output()
            .unwrap();
        assert!(!again.status.success());
        assert!(String::from_utf8_lossy(&again.stderr).contains("does not overwrite"));
    }
    let script =
        String::from_utf8(run_ok(crate::common::bin().args(["completions", "bash"])).stdout)
            .unwrap();
    assert!(script.contains("frictionlab") && script.contains("--identify-mass"));
}

#[test]
fn a_closed_stdout_ends_the_program_quietly() {
    // The reader goes away before the first line is written (`| head -0`):
    // the program ends with 141, as a shell reports a pipe's reader gone,
    // or 0 if it finished first, and never panics.
    let mut child = bin()
        .args(["simulate", "--t-end", "10", "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let code = out.status.code();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(matches!(code, Some(0 | 141)), "{code:?}: {err}");
    assert!(
        !err.contains("panicked") && !err.contains("Broken pipe"),
        "{err}"
    );
}

#[test]
fn run_without_a_rig_file_names_the_file_and_the_flag() {
    let dir = scratch("norig");
    let rec = dir.join("rec.lvm");
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/recordings/belt_positive.lvm"),
        &rec,
    )
    .unwrap();
    let out = bin()
        .arg("run")
        .arg(&rec)
        .arg("--out-dir")
        .arg(dir.join("report"))
        .arg("--models-dir")
        .arg(dir.join("models"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("rig.toml") && err.contains("--rig"), "{err}");
    // Refused before any stage starts, and nothing written.
    assert!(!err.contains("identifying"), "{err}");
    assert!(!dir.join("models").exists() && !dir.join("report").exists());
}

#[test]
fn every_help_entry_says_what_it_does_in_plain_numbers() {
    let top = run_ok(bin().arg("--help"));
    let top = String::from_utf8_lossy(&top.stdout).into_owned();
    let commands: Vec<String> = top
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|c| c != "help")
        .collect();
    assert!(commands.len() > 15, "{commands:?}");
    let mut subs = Vec::new();
    for c in &commands {
        subs.push(vec![c.clone()]);
        if c == "filter" || c == "sweep" {
            for s in ["design", "order", "apply", "join", "slurm"] {
                if bin()
                    .args([c.as_str(), s, "--help"])
                    .output()
                    .unwrap()
                    .status
                    .success()
                {
                    subs.push(vec![c.clone(), s.to_string()]);
                }
            }
        }
    }
    for args in &subs {
        let out = run_ok(bin().args(args).arg("--help"));
        let help = String::from_utf8_lossy(&out.stdout).into_owned();
        let lines: Vec<&str> = help.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            let t = l.trim_start();
            // Flags (`-h, --help`, `--rig <RIG>`), not the `- value: …`
            // lists of possible values.
            if !t.starts_with('-') || t.starts_with("- ") {
                continue;
            }
            // `--flag <VALUE>  What it does`, or the text on the next line.
            let spec_end = t.find("  ").unwrap_or(t.len());
            let said_here = !t[spec_end..].trim().is_empty();
            let said_below = lines
                .get(i + 1)
                .is_some_and(|n| n.starts_with("          ") && !n.trim().is_empty());
            assert!(said_here || said_below, "{args:?}: `{t}` says nothing");
        }
        assert!(
            !help.contains("0.000000001"),
            "{args:?}: a tolerance in long form"
        );
    }
    // ingest conditions; the fit's flags are identify's and fit's.
    let ingest = run_ok(bin().args(["ingest", "--help"]));
    let ingest = String::from_utf8_lossy(&ingest.stdout).into_owned();
    for fit_flag in [
        "--positive",
        "--negative",
        "--method",
        "--coefficient",
        "--symmetric",
    ] {
        assert!(!ingest.contains(fit_flag), "ingest --help lists {fit_flag}");
    }
    let identify = run_ok(bin().args(["identify", "--help"]));
    assert!(String::from_utf8_lossy(&identify.stdout).contains("--positive"));
}

#[test]
fn a_twin_s_report_shows_its_truth_beside_the_fit_and_names_the_period() {
    // An emulated recording has its truth beside it (FILE.truth.json):
    // the report's parameter table gives the truth beside each fitted
    // parameter, re-expressed at the fit's own fixed vmax (the linear
    // branch's tmin is the true line at the fit's vmax).
    let dir = scratch("truth_column");
    let rig = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("recordings/rig.toml");
    let rec = dir.join("rec.csv");
    run_ok(
        bin()
            .args(["emulate", "--duration", "8", "--sample-rate-hz", "1000"])
            .args(["--seed", "4", "--rest", "0.5", "--rig"])
            .arg(&rig)
            .arg("--out")
            .arg(&rec),
    );
    // `ingest` names its period for what it is.
    let run = run_ok(
        bin()
            .arg("ingest")
            .arg(&rec)
            .arg("--rig")
            .arg(&rig)
            .args(["--tare", "0.5", "--out"])
            .arg(dir.join("states.csv")),
    );
    let text =
        String::from_utf8_lossy(&run.stdout).into_owned() + &String::from_utf8_lossy(&run.stderr);
    assert!(text.contains("mean breakaway interval"), "{text}");
    assert!(!text.contains(" period "), "{text}");
    run_ok(
        bin()
            .arg("run")
            .arg(&rec)
            .arg("--rig")
            .arg(&rig)
            .args(["--tare", "0.5", "--out-dir"])
            .arg(dir.join("report"))
            .arg("--models-dir")
            .arg(dir.join("models")),
    );
    let page = std::fs::read_to_string(dir.join("report/rec/report.html")).unwrap();
    assert!(
        page.contains("truth (the recording's own law"),
        "no truth column"
    );
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("models/model.json")).unwrap())
            .unwrap();
    let vmax = model["branches"]["positive"]["params"]["vmax"]
        .as_f64()
        .unwrap();
    let (ts, tmin, vmax_truth) = (3.63, 0.86, 0.27);
    let tmin_at_fit = ts - vmax * (ts - tmin) / vmax_truth;
    // The rows of the parameter summary: the truth is the row's last cell.
    let row = |name: &str| {
        let at = page
            .find(&format!(
                "<td class=\"l\">positive branch (linear): {name}</td>"
            ))
            .unwrap_or_else(|| panic!("no row positive.{name}"));
        let end = at + page[at..].find("</tr>").unwrap();
        let cells: Vec<&str> = page[at..end].split("<td>").skip(1).collect();
        cells.last().unwrap().trim_end_matches("</td>").to_string()
    };
    let number = |s: String| {
        s.parse::<f64>()
            .unwrap_or_else(|_| panic!("not a number: {s}"))
    };
    assert!((number(row("ts")) - ts).abs() < 1e-3, "{}", row("ts"));
    assert!(
        (number(row("tmin")) - tmin_at_fit).abs() < 1e-3 * tmin_at_fit,
        "{} vs {tmin_at_fit}",
        row("tmin")
    );
    assert!(
        (number(row("vmax")) - vmax_truth).abs() < 1e-9,
        "{}",
        row("vmax")
    );
}
