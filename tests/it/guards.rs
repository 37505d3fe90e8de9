//! No silent wrong numbers: inputs a careless user (or a corrupt file)
//! gives are refused with the source named, and nothing is written, or
//! written whole. Each case asserts the exit status, the source the message
//! names and what is (not) on disk afterwards.

use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

use crate::common::{bin, repo, rig_path, run_ok, scratch};

/// The shipped positive-belt recording with `edit` applied to its lines.
fn edited_recording(dir: &Path, name: &str, mut edit: impl FnMut(&mut Vec<String>)) -> PathBuf {
    let text = std::fs::read_to_string(repo("recordings/belt_positive.lvm")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    edit(&mut lines);
    let path = dir.join(name);
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    path
}

/// The 1-based line of the recording whose first field is `tag`.
fn line_of(lines: &[String], tag: &str) -> usize {
    1 + lines
        .iter()
        .position(|l| l.split('\t').next() == Some(tag))
        .unwrap()
}

/// `ingest` of `recording` into `dir/states.csv`, which must fail: its
/// stderr, after checking that nothing was written.
fn ingest_fails(recording: &Path, rig: &Path, dir: &Path) -> String {
    let out = dir.join("states.csv");
    let run = bin()
        .arg("ingest")
        .arg(recording)
        .arg("--rig")
        .arg(rig)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr).into_owned();
    assert_eq!(run.status.code(), Some(2), "{}: {err}", recording.display());
    assert!(
        !out.exists(),
        "{}: wrote {}",
        recording.display(),
        out.display()
    );
    assert_single_prefixes(&err);
    err
}

/// No message says the same prefix twice (`filter: filter:`).
fn assert_single_prefixes(err: &str) {
    let words: Vec<&str> = err.split_whitespace().collect();
    for pair in words.windows(2) {
        assert!(
            !(pair[0] == pair[1] && pair[0].ends_with(':')),
            "doubled prefix in: {err}"
        );
    }
}

/// `ingest` of the shipped recording with both channels' segment-header
/// `tag` set to `value` (written as `name`), which must fail: its stderr
/// and the header line's number.
fn header_refused(dir: &Path, tag: &str, value: &str, name: &str) -> (String, usize) {
    let mut at = 0;
    let rec = edited_recording(dir, name, |lines| {
        at = line_of(lines, tag);
        lines[at - 1] = format!("{tag}\t{value}\t{value}\t");
    });
    (ingest_fails(&rec, &rig_path(), dir), at)
}

#[test]
fn a_non_finite_x0_is_refused_at_its_line() {
    let dir = scratch("x0");
    for value in ["NaN", "Inf"] {
        let (err, at) = header_refused(&dir, "X0", value, &format!("x0-{value}.lvm"));
        assert!(
            err.contains(&format!("x0-{value}.lvm: line {at}, column 2")),
            "{err}"
        );
        assert!(err.contains("`X0`") && err.contains("finite"), "{err}");
    }
}

#[test]
fn a_spacing_that_gives_an_absurd_rate_is_refused() {
    let dir = scratch("rate");
    for value in ["1e-320", "5000"] {
        let (err, at) = header_refused(&dir, "Delta_X", value, &format!("dt-{value}.lvm"));
        assert!(err.contains(&format!("line {at}, column 2")), "{err}");
        assert!(
            err.contains("`Delta_X`") && err.contains("sample rate"),
            "{err}"
        );
    }
    // A rate given for a table without a time column.
    let csv = dir.join("volts.csv");
    std::fs::write(&csv, "Laser,Hall\n5.0,2.5\n5.1,2.5\n").unwrap();
    let run = bin()
        .arg("inspect")
        .arg(&csv)
        .arg("--sample-rate-hz=5e-324")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(
        err.contains("volts.csv") && err.contains("5e-324 Hz"),
        "{err}"
    );
}

#[test]
fn a_corrupt_sample_is_named_by_line_and_column_or_as_an_outlier() {
    let dir = scratch("spike");
    // In the laser, whose rig channel has a range: refused at its line.
    let rec = edited_recording(&dir, "laser.lvm", |lines| {
        lines[999] = "\t1e308\t2.5".into()
    });
    let err = ingest_fails(&rec, &rig_path(), &dir);
    assert!(err.contains("laser.lvm: line 1000, column 2"), "{err}");
    assert!(
        err.contains("1e308 V") && err.contains("range_volts"),
        "{err}"
    );
    // In the Hall sensor, which has no range in the rig file: the chain
    // refuses it as an outlier of the angle, at its time.
    let rec = edited_recording(&dir, "hall.lvm", |lines| lines[999] = "\t5.0\t1e300".into());
    let err = ingest_fails(&rec, &rig_path(), &dir);
    assert!(err.contains("hall.lvm") && err.contains("angle"), "{err}");
    assert!(err.contains("corrupt sample"), "{err}");
    // With the repair asked for, the laser's reading is interpolated over
    // and counted.
    let out = dir.join("repaired.csv");
    let run = run_ok(
        bin()
            .arg("ingest")
            .arg(dir.join("laser.lvm"))
            .arg("--rig")
            .arg(rig_path())
            .arg("--drop-outliers")
            .arg("--out")
            .arg(&out),
    );
    let said =
        String::from_utf8_lossy(&run.stdout).into_owned() + &String::from_utf8_lossy(&run.stderr);
    assert!(said.contains("1 readings of `Laser`"), "{said}");
    assert!(said.contains("replaced by interpolation"), "{said}");
    assert!(out.exists());
}

#[test]
fn two_rows_run_together_are_refused() {
    let dir = scratch("merged");
    let rec = edited_recording(&dir, "merged.lvm", |lines| {
        let next = lines.remove(1000);
        lines[999].push_str(&next);
    });
    let err = ingest_fails(&rec, &rig_path(), &dir);
    assert!(err.contains("merged.lvm: line 1000, column 4"), "{err}");
    assert!(err.contains("after the last channel"), "{err}");
}

#[test]
fn rig_values_that_overflow_their_scales_are_refused() {
    let dir = scratch("rig");
    let text = std::fs::read_to_string(rig_path()).unwrap();
    let cases = [
        ("lever_arm_m = 0.05 ", "lever_arm_m = 1e-308 ", "α2"),
        (
            "belt_speed_m_per_s = 0.03330",
            "belt_speed_m_per_s = 1e308",
            "belt speed vb",
        ),
    ];
    for (from, to, quantity) in cases {
        assert!(text.contains(from), "{from}");
        let rig = dir.join("rig.toml");
        std::fs::write(&rig, text.replace(from, to)).unwrap();
        let run = bin().args(["params", "--rig"]).arg(&rig).output().unwrap();
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{to}: {err}");
        assert!(
            err.contains("rig.toml") && err.contains(quantity),
            "{to}: {err}"
        );
        let err = ingest_fails(&repo("recordings/belt_positive.lvm"), &rig, &dir);
        assert!(
            err.contains("rig.toml") && err.contains(quantity),
            "{to}: {err}"
        );
    }
}

/// A model identified from the shipped positive-belt recording, once for
/// this test binary.
fn shipped_model() -> &'static Path {
    static MODEL: OnceLock<PathBuf> = OnceLock::new();
    MODEL.get_or_init(|| {
        let dir = scratch("model");
        let out = dir.join("positive.json");
        run_ok(
            bin()
                .current_dir(repo(""))
                .args(["identify", "recordings/belt_positive.lvm"])
                .args(["--rig", "recordings/rig.toml", "--tare", "1", "--out"])
                .arg(&out),
        );
        out
    })
}

/// The shipped model with `edit` applied to its JSON.
fn edited_model(dir: &Path, edit: impl Fn(&mut serde_json::Value)) -> PathBuf {
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(shipped_model()).unwrap()).unwrap();
    edit(&mut m);
    let path = dir.join("model.json");
    std::fs::write(&path, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    path
}

/// `compare` of `model` on the shipped positive-belt recording into
/// `dir/report`.
fn compare(model: &Path, dir: &Path, extra: &[&str]) -> Output {
    bin()
        .current_dir(repo(""))
        .arg("compare")
        .arg("--model")
        .arg(model)
        .args(["--recording", "recordings/belt_positive.lvm"])
        .args(["--rig", "recordings/rig.toml", "--out-dir"])
        .arg(dir.join("report"))
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn model_files_outside_their_domain_are_refused_naming_the_model() {
    let dir = scratch("bad-model");
    type Edit = fn(&mut serde_json::Value);
    let cases: [(Edit, &str); 6] = [
        (
            // A stick limit below the branch's force at zero slip (the
            // shipped T+ meets zero slip at its ts, 3.68 N).
            |m| {
                m["branches"]["positive"]["static_limit"] = serde_json::json!({
                    "value": 1.0, "stderr": 0.01, "count": 10, "source": "breakaways",
                    "curve_static_value": 3.68, "reason": "edited"
                })
            },
            "branches.positive.static_limit.value",
        ),
        (
            |m| m["branches"]["positive"]["params"]["tmin"] = (-1.0).into(),
            "branches.positive: expected a force ≥ 0",
        ),
        (
            |m| m["branches"]["positive"]["params"]["tmin"] = 1e308.into(),
            "tmin",
        ),
        (
            |m| m["provenance"]["settings"]["tare_s"] = true.into(),
            "provenance.settings.tare_s",
        ),
        (
            |m| m["provenance"]["settings"]["belt_speeds_m_per_s"] = serde_json::json!([0]),
            "provenance.settings.belt_speeds_m_per_s",
        ),
        (
            |m| m["provenance"]["sha256"][0] = "not a hash".into(),
            "provenance.sha256[0]",
        ),
    ];
    for (edit, field) in cases {
        let model = edited_model(&dir, edit);
        let run = compare(&model, &dir, &[]);
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{field}: {err}");
        assert!(
            err.contains("model.json") && err.contains(field),
            "{field}: {err}"
        );
        assert!(
            !err.contains("belt_positive.lvm:"),
            "blames the recording: {err}"
        );
        assert!(
            !err.contains("--belt-speed"),
            "names a flag nobody gave: {err}"
        );
        assert_single_prefixes(&err);
        assert!(
            !dir.join("report").exists(),
            "{field}: a report was written"
        );
        assert_no_temporaries(&dir);
    }
}

#[test]
fn a_recording_that_is_not_the_models_input_is_said_to_be_so() {
    let dir = scratch("hash");
    let model = edited_model(&dir, |m| {
        m["provenance"]["sha256"][0] = "0".repeat(64).into();
    });
    let run = compare(&model, &dir, &[]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains("is not the recording the model was identified from"),
        "{err}"
    );
    let page = std::fs::read_to_string(dir.join("report/report.html")).unwrap();
    assert!(page.contains("is not the recording the model was identified from"));
}

/// No `.NAME.PID.tmp` or `.old` residue in `dir`.
fn assert_no_temporaries(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        assert!(
            !(name.starts_with('.') && (name.ends_with(".tmp") || name.ends_with(".old"))),
            "{name} left in {}",
            dir.display()
        );
    }
}

/// The files of a report folder, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_killed_compare_never_leaves_an_incomplete_report() {
    // SIGKILL at 12 moments spread over a compare's run: afterwards the report
    // folder is absent or complete (the earlier report, or the new one),
    // and the next compare leaves no temporary behind.
    let dir = scratch("kill");
    let model = shipped_model();
    let started = std::time::Instant::now();
    let full = compare(model, &dir, &[]);
    assert!(
        full.status.success(),
        "{}",
        String::from_utf8_lossy(&full.stderr)
    );
    let took = started.elapsed();
    let complete = listing(&dir.join("report"));
    assert!(complete.len() > 20, "{complete:?}");
    std::fs::remove_dir_all(dir.join("report")).unwrap();
    let kills = 12;
    let (mut landed, mut interrupted) = (0, 0);
    for k in 0..kills {
        // Every fourth run starts without a report; the others replace the
        // report a completed (or killed) earlier run left.
        let fresh = k % 4 == 0;
        if fresh {
            let _ = std::fs::remove_dir_all(dir.join("report"));
        }
        let had_report = dir.join("report").exists();
        let stamp = |d: &Path| {
            std::fs::metadata(d.join("report/report.html"))
                .and_then(|m| m.modified())
                .ok()
        };
        let before = stamp(&dir);
        let mut child = bin()
            .current_dir(repo(""))
            .arg("compare")
            .arg("--model")
            .arg(model)
            .args(["--recording", "recordings/belt_positive.lvm"])
            .args(["--rig", "recordings/rig.toml", "--out-dir"])
            .arg(dir.join("report"))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Moments from early in a run to well past its end (runs vary in
        // length on a loaded machine: the late ones must land, the early
        // ones be interrupted, whatever the load).
        let at = took.mul_f64(0.15 + 1.85 * k as f64 / kills as f64);
        std::thread::sleep(at);
        let _ = child.kill();
        let _ = child.wait();
        let report = dir.join("report");
        if report.exists() {
            assert_eq!(listing(&report), complete, "kill {k} at {at:?}");
        } else {
            assert!(
                !had_report,
                "kill {k} at {at:?}: the earlier report is gone"
            );
        }
        if stamp(&dir) != before {
            landed += 1;
        } else {
            interrupted += 1;
        }
    }
    // The moments must have caught runs both before and after their report
    // was put in place, or the test would prove nothing.
    assert!(
        landed > 0 && interrupted > 0,
        "{landed} landed, {interrupted} interrupted"
    );
    let last = compare(model, &dir, &[]);
    assert!(last.status.success());
    assert_eq!(listing(&dir.join("report")), complete);
    assert_no_temporaries(&dir);
}

#[test]
fn simulate_refuses_budgets_it_cannot_keep_before_allocating() {
    let dir = scratch("budget");
    let out = dir.join("traj.csv");
    let refuse = |args: &[&str], word: &str| {
        let started = std::time::Instant::now();
        let run = bin().arg("simulate").args(args).output().unwrap();
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(word), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
        started.elapsed()
    };
    let out_arg = out.to_str().unwrap();
    // 10⁹ rows: refused at once (before, 4 GB were allocated and the
    // process aborted).
    let took = refuse(
        &["--dt-out", "1e-9", "--t-end", "1", "--out", out_arg],
        "--max-samples",
    );
    assert!(took.as_secs() < 10, "{took:?}");
    refuse(&["--t-end", "1e5", "--max-events", "1000"], "max_events");
    refuse(&["--rtol", "1"], "relative tolerance");
    refuse(&["--rtol", "10"], "relative tolerance");
    refuse(&["--rtol", "1e-15"], "relative tolerance");
    refuse(&["--atol", "0.5"], "absolute tolerance");
    // Grids of maps and bifurcation sweeps too, before any cell is run.
    let map = dir.join("map.csv");
    let run = bin()
        .args([
            "map",
            "--x",
            "alpha1",
            "--x-from",
            "3",
            "--x-to",
            "4",
            "--x-steps",
            "100000",
        ])
        .args([
            "--y",
            "vb",
            "--y-from",
            "0.1",
            "--y-to",
            "0.5",
            "--y-steps",
            "100000",
        ])
        .args(["--transient", "10", "--t-end", "20", "--out"])
        .arg(&map)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--max-samples") && err.contains("10000200001"),
        "{err}"
    );
    assert!(!map.exists());
    let run = bin()
        .args([
            "bifurcation",
            "--sweep",
            "alpha1",
            "--from",
            "3",
            "--to",
            "4",
        ])
        .args([
            "--steps",
            "1000000",
            "--transient",
            "10",
            "--record",
            "10",
            "--out",
        ])
        .arg(&map)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(err.contains("--max-samples"), "{err}");
    assert!(!map.exists());
    // Raised, the same grid is written.
    run_ok(bin().args([
        "simulate",
        "--dt-out",
        "1e-3",
        "--t-end",
        "20",
        "--max-samples",
        "20002",
        "--out",
        out_arg,
    ]));
    assert!(out.exists());
}

#[test]
fn a_run_that_cannot_write_its_reports_keeps_no_model_and_no_foreign_folder_is_replaced() {
    // The output folder exists and holds someone's files: `run` refuses to
    // replace it, touches nothing in it, and writes no model.
    let dir = scratch("foreign");
    let out = dir.join("thesis");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("chapter1.tex"), "precious").unwrap();
    let run = bin()
        .current_dir(repo(""))
        .arg("run")
        .arg("--out-dir")
        .arg(&out)
        .arg("--models-dir")
        .arg(dir.join("models"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(
        err.contains("thesis") && err.contains("not an earlier output"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("chapter1.tex")).unwrap(),
        "precious"
    );
    assert_eq!(listing(&out), ["chapter1.tex"]);
    assert!(!dir.join("models/paper.json").exists(), "a model was kept");
    assert!(!dir.join("models/paper.events.csv").exists());
    assert_no_temporaries(&dir);
}

#[test]
fn a_tdms_increment_that_gives_an_absurd_rate_or_a_nan_sample_is_refused() {
    use frictionlab::acquire::tdms::write_tdms;
    use frictionlab::acquire::{read, Channel, Origin, ReadOptions, Recording, SourceFormat};
    let dir = scratch("tdms");
    let recording = |dt_s: f64, values: Vec<f64>| Recording {
        source: "x.tdms".into(),
        format: SourceFormat::Tdms,
        segments: 1,
        metadata: Default::default(),
        channels: vec![Channel {
            name: "Laser".into(),
            unit: Some("V".into()),
            t0_s: 0.0,
            dt_s,
            values,
        }],
        origin: Origin::Samples,
    };
    let cases = [
        (recording(1e-320, vec![5.0; 8]), "`wf_increment`"),
        (
            recording(1e-3, vec![5.0, 5.0, f64::NAN, 5.0]),
            "sample 2 of channel `Laser`",
        ),
    ];
    for (k, (rec, named)) in cases.into_iter().enumerate() {
        let path = dir.join(format!("case{k}.tdms"));
        write_tdms(std::fs::File::create(&path).unwrap(), &rec).unwrap();
        let e = read(&path, &ReadOptions::default(), None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("case{k}.tdms")) && e.contains(named),
            "{e}"
        );
    }
}

#[test]
fn a_gain_that_overflows_the_calibration_is_refused_at_the_first_sample() {
    let dir = scratch("gain");
    let text = std::fs::read_to_string(rig_path()).unwrap();
    let from = "volts_per_unit = 200.0";
    assert!(text.contains(from));
    let rig = dir.join("rig.toml");
    std::fs::write(&rig, text.replace(from, "volts_per_unit = 1e-320")).unwrap();
    let err = ingest_fails(&repo("recordings/belt_positive.lvm"), &rig, &dir);
    // The first data row of the shipped recording is line 19.
    assert!(
        err.contains("belt_positive.lvm: line 19, column 2"),
        "{err}"
    );
    assert!(err.contains("calibrates to -inf"), "{err}");
}

#[test]
fn a_filter_the_recording_cannot_take_names_the_rig_file_and_its_key() {
    let dir = scratch("cutoff");
    let text = std::fs::read_to_string(rig_path()).unwrap();
    let rig = dir.join("rig.toml");
    let fixed = text.replace(
        r#"filter = { kind = "elliptic", order = "auto", cutoff_hz = "auto" }"#,
        r#"filter = { kind = "elliptic", order = 6, cutoff_hz = 600.0 }"#,
    );
    assert_ne!(fixed, text, "the shipped filter line changed");
    std::fs::write(&rig, fixed).unwrap();
    let err = ingest_fails(&repo("recordings/belt_positive.lvm"), &rig, &dir);
    assert!(
        err.contains("belt_positive.lvm: ") && err.contains("rig.toml: "),
        "{err}"
    );
    assert!(
        err.contains("`cutoff_hz` = 600") && err.contains("Nyquist"),
        "{err}"
    );
}

#[test]
fn a_table_without_a_recognised_time_column_lists_its_columns_and_the_flags() {
    let dir = scratch("no-time");
    let csv = dir.join("odd.csv");
    std::fs::write(&csv, "when,Laser\n0,1\n1,2\n2,3\n").unwrap();
    let run = bin().arg("inspect").arg(&csv).output().unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(err.contains("`when`, `Laser`"), "{err}");
    assert!(
        err.contains("--time-column") && err.contains("--sample-rate-hz"),
        "{err}"
    );
    let run = run_ok(
        bin()
            .arg("inspect")
            .arg(&csv)
            .args(["--time-column", "when", "--json"]),
    );
    assert!(String::from_utf8_lossy(&run.stdout).contains("Laser"));
}

#[test]
fn filter_apply_takes_the_rate_from_the_time_column_and_refuses_a_wrong_one() {
    let dir = scratch("apply-rate");
    let input = dir.join("in.csv");
    // 2 kHz, as the spring–slider recordings.
    let mut text = String::from("t_s,force\n");
    for i in 0..4000 {
        text.push_str(&format!(
            "{:?},{:?}\n",
            i as f64 * 5e-4,
            (i as f64 * 0.01).sin()
        ));
    }
    std::fs::write(&input, text).unwrap();
    let output = dir.join("out.csv");
    let apply = |rate: Option<&str>| {
        let mut cmd = bin();
        cmd.args([
            "filter",
            "apply",
            "--column",
            "force",
            "--order",
            "4",
            "--ripple-db",
            "0.1",
        ])
        .args([
            "--attenuation-db",
            "60",
            "--cutoff-hz",
            "50",
            "--zero-phase",
            "--input",
        ])
        .arg(&input)
        .arg("--output")
        .arg(&output);
        if let Some(r) = rate {
            cmd.args(["--sample-rate-hz", r]);
        }
        cmd.output().unwrap()
    };
    let wrong = apply(Some("1000"));
    let err = String::from_utf8_lossy(&wrong.stderr);
    assert_eq!(wrong.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--sample-rate-hz: 1000") && err.contains("`t_s`, 2000"),
        "{err}"
    );
    assert!(!output.exists());
    let taken = apply(None);
    assert!(
        taken.status.success(),
        "{}",
        String::from_utf8_lossy(&taken.stderr)
    );
    let given = std::fs::read_to_string(&output).unwrap();
    std::fs::remove_file(&output).unwrap();
    assert!(apply(Some("2000")).status.success());
    // The rate taken from the time column designs the same filter.
    assert_eq!(std::fs::read_to_string(&output).unwrap(), given);
}

#[test]
fn a_missing_recording_is_named_first_by_every_command() {
    // Neither the recording nor a rig file exists: the recording is what
    // the user mistyped, so it is named, not the rig file it would sit by.
    let dir = scratch("missing_recording");
    let recording = dir.join("nonexistent.lvm");
    let rig = dir.join("nowhere/rig.toml");
    let model = dir.join("model.json");
    let recording_s = recording.to_str().unwrap();
    let rig_s = rig.to_str().unwrap();
    let out_s = dir.join("out");
    let out_s = out_s.to_str().unwrap();
    let model_s = model.to_str().unwrap();
    let cases: [Vec<&str>; 6] = [
        vec!["run", recording_s],
        vec!["identify", "--rig", rig_s, "--out", model_s, recording_s],
        vec!["ingest", "--rig", rig_s, "--out", out_s, recording_s],
        vec![
            "compare",
            "--model",
            model_s,
            "--rig",
            rig_s,
            "--out-dir",
            out_s,
            "--recording",
            recording_s,
        ],
        vec!["calibrate", recording_s, "--rig", rig_s, "--out", out_s],
        vec!["inspect", recording_s],
    ];
    for args in cases {
        let out = bin().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        let first = err.lines().next().unwrap_or("");
        assert!(
            first.contains("nonexistent.lvm") && !first.contains("rig"),
            "{args:?}: the first line should name the recording only: {err}"
        );
    }
    assert!(!model.exists() && !dir.join("out").exists());
}
