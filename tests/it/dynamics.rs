//! `poincare` and `bifurcation` end to end.

use crate::common::{bin, scratch, stdout_of};
use std::path::PathBuf;

/// The seed's Fig. 4 set (μ1, periodic stick-slip) as flags.
/// The seed's Fig. 4 set (μ1) as command-line flags.
fn fig4() -> Vec<String> {
    let mut flags = Vec::new();
    for (name, value) in frictionlab::model::paper::FIG4 {
        flags.push("--param".to_string());
        flags.push(format!("{name}={value}"));
    }
    flags.extend(["--law".to_string(), "mu1".to_string()]);
    flags
}

/// The seed's Fig. 2 set without α1 (Fig. 10 sweeps it).
const FIG2: [&str; 14] = [
    "--param",
    "alpha2=1.159",
    "--param",
    "beta2=0.577",
    "--param",
    "beta3=1.825",
    "--param",
    "gamma1=0.203",
    "--param",
    "vb=0.6",
    "--param",
    "mu0=0.7",
    "--law",
    "mu1",
];

fn csv(path: &PathBuf) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.splitn(7, ',').map(String::from).collect())
        .collect();
    (header, rows)
}

#[test]
fn poincare_writes_the_maxima_of_x1_on_the_section() {
    let dir = scratch("poincare");
    let out = dir.join("p.csv");
    let plot = dir.join("p.svg");
    let json = stdout_of(
        bin()
            .arg("poincare")
            .args(fig4())
            .args([
                "--x0=0,-0.1,-0.1,-0.1",
                "--t-start",
                "100",
                "--t-end",
                "400",
                "--json",
            ])
            .arg("--out")
            .arg(&out)
            .arg("--plot")
            .arg(&plot),
    );
    let report: serde_json::Value = serde_json::from_str(&json).unwrap();
    let (header, rows) = csv(&out);
    assert_eq!(header, ["t", "x1", "x2", "y1", "y2", "phase"]);
    assert_eq!(rows.len() as u64, report["points"].as_u64().unwrap());
    assert!(rows.len() > 10);
    for r in &rows {
        let t: f64 = r[0].parse().unwrap();
        let x2: f64 = r[2].parse().unwrap();
        assert!((100.0..=400.0).contains(&t));
        // On the section x2 = 0 to round-off (Hénon's landing).
        assert!(x2.abs() < 1e-12, "x2 {x2}");
    }
    assert!(report["max_residual"].as_f64().unwrap() < 1e-12);
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.matches("<circle").count() >= 1);
}

#[test]
fn bifurcation_restart_and_continue_write_their_rows() {
    let dir = scratch("bifurcation");
    let out = dir.join("b.csv");
    let plot = dir.join("b.svg");
    let common = [
        "--sweep",
        "alpha1",
        "--transient",
        "300",
        "--record",
        "100",
        "--x0=0,0.6,0,0",
    ];
    stdout_of(
        bin()
            .arg("bifurcation")
            .args(FIG2)
            .args(common)
            .args([
                "--from", "2.8", "--to", "3.2", "--steps", "4", "--mode", "restart",
            ])
            .arg("--out")
            .arg(&out)
            .arg("--plot")
            .arg(&plot),
    );
    let (header, rows) = csv(&out);
    assert_eq!(header, ["value", "t", "x1", "x2", "y1", "y2", "status"]);
    let values: Vec<f64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    for v in [2.8, 2.9, 3.0, 3.1, 3.2] {
        assert!(values.iter().any(|&x| (x - v).abs() < 1e-12), "{v} missing");
    }
    assert!(rows.iter().all(|r| r[6] == "ok"));
    // Backward continuation: the values come in descending order.
    let back = dir.join("back.csv");
    stdout_of(
        bin()
            .arg("bifurcation")
            .args(FIG2)
            .args(common)
            .args([
                "--from", "3.2", "--to", "2.8", "--steps", "4", "--mode", "continue",
            ])
            .arg("--out")
            .arg(&back),
    );
    let (_, rows) = csv(&back);
    let values: Vec<f64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    assert!(values.windows(2).all(|w| w[0] >= w[1]));
    assert_eq!((values[0], values[values.len() - 1]), (3.2, 2.8));
    // The plot has a point per row (at most one circle per 2×2 pixels).
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.contains("alpha1") && svg.matches("<circle").count() >= 5);
}

#[test]
fn failed_values_are_nan_rows_with_their_reason() {
    // α1 ≤ 0 is not a rig: those values fail, the sweep goes on.
    let dir = scratch("failed");
    let out = dir.join("f.csv");
    let json = stdout_of(
        bin()
            .arg("bifurcation")
            .args(FIG2)
            .args([
                "--sweep", "alpha1", "--from", "-1", "--to", "3", "--steps", "4",
            ])
            .args([
                "--transient",
                "100",
                "--record",
                "50",
                "--x0=0,0.6,0,0",
                "--json",
            ])
            .arg("--out")
            .arg(&out),
    );
    let report: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(report["failed_values"], 2);
    let (_, rows) = csv(&out);
    let failed: Vec<&Vec<String>> = rows.iter().filter(|r| r[6].starts_with("failed")).collect();
    assert_eq!(failed.len(), 2);
    for r in failed {
        assert_eq!(r[2], "NaN");
        assert!(r[6].contains("alpha1"), "{}", r[6]);
    }
    assert!(rows.iter().any(|r| r[0] == "3.0" && r[6] == "ok"));
}

#[test]
fn bad_sweep_flags_are_refused_and_nothing_is_written() {
    let dir = scratch("bad");
    let out = dir.join("bad.csv");
    for (flags, needle) in [
        (vec!["--mode", "sideways"], "--mode"),
        (vec!["--coordinate", "z9"], "--coordinate"),
        (vec!["--section", "plane:1,0,0"], "--section"),
        (vec!["--sweep", "alpha9"], "alpha9"),
    ] {
        let mut cmd = bin();
        cmd.arg("bifurcation").args(FIG2);
        let mut base = vec!["--from", "2.8", "--to", "3.0", "--steps", "2"];
        base.extend(["--transient", "10", "--record", "10"]);
        if !flags.contains(&"--sweep") {
            base.extend(["--sweep", "alpha1"]);
        }
        let o = cmd
            .args(base)
            .args(&flags)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{flags:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{flags:?}: {err}");
        assert!(!out.exists());
    }
}

#[test]
fn lyapunov_reports_minus_infinity_for_stick_slip_and_both_methods_run() {
    let dir = scratch("lyapunov");
    let history = dir.join("h.csv");
    let json = stdout_of(
        bin()
            .arg("lyapunov")
            .args(fig4())
            .args([
                "--x0=0,-0.1,-0.1,-0.1",
                "--transient",
                "3000",
                "--t-end",
                "5000",
                "--json",
            ])
            .arg("--history")
            .arg(&history),
    );
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let l = v["exponents"].as_array().unwrap();
    assert_eq!(l.len(), 4);
    assert_eq!(l[3], "-inf");
    // A periodic orbit: the largest exponent is the flow direction's zero.
    assert!(l[0].as_f64().unwrap().abs() < 1e-3, "{l:?}");
    let (header, rows) = csv(&history);
    assert_eq!(header, ["t", "lambda1", "lambda2", "lambda3", "lambda4"]);
    assert!(rows.len() > 100);
    let o = bin()
        .arg("lyapunov")
        .args(fig4())
        .args(["--method", "wolf", "--transient", "0", "--t-end", "10"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--method"));
    // The seed's method runs from the same flags and reports four numbers.
    let json = stdout_of(bin().arg("lyapunov").args(fig4()).args([
        "--method",
        "series",
        "--x0=0,-0.1,-0.1,-0.1",
        "--transient",
        "3000",
        "--t-end",
        "3500",
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let l = v["exponents"].as_array().unwrap();
    assert_eq!(l.len(), 4);
    assert!(l[0].as_f64().unwrap().abs() < 0.02, "{l:?}");
    assert!(v["fits"].as_u64().unwrap() > 100);
}

#[test]
fn reproduce_writes_each_reading_and_table1_side_by_side() {
    let dir = scratch("reproduce");
    let json = stdout_of(
        bin()
            .args(["reproduce", "fig2", "table1", "--json", "--out-dir"])
            .arg(&dir),
    );
    let done: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(done.as_array().unwrap().len(), 2);
    // Both readings by default, each in its directory.
    for reading in ["physical", "paper"] {
        for ext in ["svg", "png", "csv"] {
            let f = dir.join(reading).join(format!("fig2.{ext}"));
            assert!(f.exists(), "{}", f.display());
        }
        // Fig. 2: both laws' x1 over τ ∈ [0, 150] on the 0.01 grid.
        let (header, rows) = csv(&dir.join(reading).join("fig2.csv"));
        assert_eq!(header, ["t", "x1_mu1", "x2_mu1", "x1_mu2", "x2_mu2"]);
        assert_eq!(rows.len(), 15_001);
    }
    // Table 1: a row per figure and reading, the paper's values as
    // printed beside ours, ours with their uncertainties.
    let text = std::fs::read_to_string(dir.join("table1.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    assert_eq!(rows.len(), 8);
    let fig9_paper = rows
        .iter()
        .find(|r| r[col("figure")] == "9.0" && r[col("reading")] == "paper")
        .unwrap();
    let printed: Vec<f64> = (1..=4)
        .map(|k| {
            fig9_paper[col(&format!("paper_lambda{k}"))]
                .parse()
                .unwrap()
        })
        .collect();
    assert_eq!(printed, [0.0146, -0.0030, -0.0400, -0.5869]);
    // Every finite exponent has a positive uncertainty; −∞ has none.
    for r in &rows {
        for k in 1..=4 {
            let l: f64 = r[col(&format!("lambda{k}"))]
                .parse()
                .unwrap_or(f64::NEG_INFINITY);
            let u: f64 = r[col(&format!("uncertainty{k}"))]
                .parse()
                .unwrap_or(f64::NAN);
            assert_eq!(l.is_finite(), u.is_finite() && u > 0.0, "{r:?}");
        }
    }
    let md = std::fs::read_to_string(dir.join("table1.md")).unwrap();
    assert!(md.contains("−∞") && md.contains(" ± "));
    // Every row whose kind differs from the paper's is a finding that
    // differs, under its reading, and no other.
    let findings = done[1]["findings"].as_array().unwrap();
    let mut rows_seen = 0;
    for line in md
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| Fig."))
    {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let (fig, reading, ours, paper) = (cells[1], cells[2], cells[8], cells[13]);
        let finding = findings
            .iter()
            .find(|f| {
                f["subject"] == format!("Table 1, Fig. {fig}").as_str() && f["reading"] == reading
            })
            .unwrap();
        assert_eq!(finding["ours"], ours);
        // "2-periodic" is of the kind "periodic" (Table 1's claims name
        // no period).
        let kind = match ours.split_once('-') {
            Some((n, "periodic")) if n.parse::<usize>().is_ok() => "periodic",
            _ => ours,
        };
        assert_eq!(
            finding["differs"].as_bool().unwrap(),
            kind != paper,
            "{line}"
        );
        rows_seen += 1;
    }
    assert_eq!(rows_seen, 8);
    // The physical reading is the model's default: its Fig. 9 exponents
    // are those of `lyapunov` without any contact flag, bit for bit.
    let mut flags = Vec::new();
    for (name, value) in frictionlab::model::paper::FIG9 {
        flags.push("--param".to_string());
        flags.push(format!("{name}={value}"));
    }
    let single = stdout_of(bin().arg("lyapunov").args(&flags).args([
        "--law",
        "mu1",
        "--x0=0,-0.1,0,-0.1",
        "--rtol",
        "1e-10",
        "--atol",
        "1e-13",
        "--transient",
        "2000",
        "--t-end",
        "10000",
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_str(&single).unwrap();
    let fig9_physical = rows
        .iter()
        .find(|r| r[col("figure")] == "9.0" && r[col("reading")] == "physical")
        .unwrap();
    for k in 0..3 {
        let cell: f64 = fig9_physical[col(&format!("lambda{}", k + 1))]
            .parse()
            .unwrap();
        assert_eq!(cell, v["exponents"][k].as_f64().unwrap(), "λ{}", k + 1);
    }
}

#[test]
fn reproduce_refuses_an_unknown_reading() {
    let dir = scratch("reading");
    let o = bin()
        .args(["reproduce", "fig2", "--reading", "literal", "--out-dir"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--reading"));
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
}

#[test]
fn map_cells_equal_the_single_runs_at_their_parameters() {
    // A 2×2 map around the Fig. 4 set: each cell's largest exponent is the
    // `lyapunov` command's at the same parameters (bit for bit: the same
    // computation, whichever thread ran it), and the period map gives the
    // period of the repeating section points.
    let dir = scratch("map");
    let out = dir.join("m.csv");
    let grid = [
        "--x",
        "alpha1",
        "--x-from",
        "2.4",
        "--x-to",
        "2.5",
        "--x-steps",
        "1",
        "--y",
        "beta2",
        "--y-from",
        "2.3",
        "--y-to",
        "2.4",
        "--y-steps",
        "1",
    ];
    let all = fig4();
    let base: Vec<&str> = all
        .iter()
        .map(String::as_str)
        .filter(|a| !a.starts_with("alpha1=") && !a.starts_with("beta2="))
        .collect();
    // Drop the dangling `--param` flags of the removed entries.
    let mut flags: Vec<&str> = Vec::new();
    for (i, a) in base.iter().enumerate() {
        if *a == "--param" && base.get(i + 1).is_some_and(|n| n.starts_with("--")) {
            continue;
        }
        flags.push(a);
    }
    stdout_of(
        bin()
            .arg("map")
            .args(&flags)
            .args(grid)
            .args([
                "--x0=0,-0.1,-0.1,-0.1",
                "--transient",
                "1000",
                "--t-end",
                "2000",
            ])
            .arg("--out")
            .arg(&out),
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 4);
    for r in &rows {
        let json = stdout_of(
            bin()
                .arg("lyapunov")
                .args(&flags)
                .args([
                    "--param",
                    &format!("alpha1={}", r[0]),
                    "--param",
                    &format!("beta2={}", r[1]),
                ])
                .args([
                    "--x0=0,-0.1,-0.1,-0.1",
                    "--transient",
                    "1000",
                    "--t-end",
                    "2000",
                    "--json",
                ]),
        );
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        let single = v["exponents"][0].as_f64().unwrap();
        let cell: f64 = r[2].parse().unwrap();
        assert_eq!(cell, single, "cell {r:?}");
    }
    let period = dir.join("p.csv");
    stdout_of(
        bin()
            .arg("map")
            .args(&flags)
            .args(grid)
            .args([
                "--quantity",
                "period",
                "--x0=0,-0.1,-0.1,-0.1",
                "--transient",
                "1000",
                "--t-end",
                "2000",
            ])
            .arg("--out")
            .arg(&period),
    );
    let text = std::fs::read_to_string(&period).unwrap();
    let first: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
    let p: f64 = first[2].parse().unwrap();
    // Next to the Fig. 4 set the orbit is periodic (its spectrum above has
    // the flow's zero exponent and −∞): the period map gives a finite
    // period of the order of the stick-slip cycle.
    assert!(p.is_finite() && p > 1.0 && p < 100.0, "period {p}");
}

#[test]
fn map_draws_a_heat_map_and_refuses_other_plot_files() {
    // A 3×2 period map around the Fig. 4 set, drawn as SVG and PNG.
    let dir = scratch("heat");
    let out = dir.join("m.csv");
    let mut flags: Vec<String> = Vec::new();
    for (name, value) in frictionlab::model::paper::FIG4 {
        if *name != "alpha1" && *name != "beta2" {
            flags.push("--param".into());
            flags.push(format!("{name}={value}"));
        }
    }
    let grid = [
        "--x",
        "alpha1",
        "--x-from",
        "2.4",
        "--x-to",
        "2.5",
        "--x-steps",
        "2",
        "--y",
        "beta2",
        "--y-from",
        "2.3",
        "--y-to",
        "2.4",
        "--y-steps",
        "1",
        "--quantity",
        "period",
        "--x0=0,-0.1,-0.1,-0.1",
        "--transient",
        "500",
        "--t-end",
        "1000",
    ];
    for ext in ["svg", "png"] {
        let plot = dir.join(format!("m.{ext}"));
        let json = stdout_of(
            bin()
                .arg("map")
                .args(&flags)
                .args(grid)
                .arg("--out")
                .arg(&out)
                .arg("--plot")
                .arg(&plot)
                .arg("--json"),
        );
        let report: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(report["cells"], 6);
        let bytes = std::fs::read(&plot).unwrap();
        if ext == "svg" {
            let svg = String::from_utf8(bytes).unwrap();
            // Six cells and the colour bar's 128 steps, at least.
            assert!(
                svg.matches("<rect").count() >= 6 + 128,
                "{}",
                svg.matches("<rect").count()
            );
            assert!(svg.contains("period") && svg.contains("beta2") && svg.contains("NaN"));
        } else {
            assert_eq!(&bytes[1..4], b"PNG");
        }
    }
    // A plot that is neither: refused, naming the flag, and nothing written.
    let bad_out = dir.join("bad.csv");
    let o = bin()
        .arg("map")
        .args(&flags)
        .args(grid)
        .arg("--out")
        .arg(&bad_out)
        .args(["--plot"])
        .arg(dir.join("m.pdf"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--plot") && err.contains(".svg or .png"),
        "{err}"
    );
    assert!(!bad_out.exists() && !dir.join("m.pdf").exists());
}

#[test]
fn the_fig8_preset_is_quasi_periodic_where_the_derived_model_is_not() {
    // The paper's Fig. 8 and Table 1: quasi-periodic. With Eq. (1)–(2) as
    // printed (the preset) two exponents are zero within their
    // uncertainties; the same set in the derived model (the preset with
    // its conventions overridden) is periodic, one exponent zero and the
    // others clearly negative.
    let kind = |extra: &[&str]| -> (String, Vec<serde_json::Value>) {
        let json = stdout_of(
            bin()
                .args(["lyapunov", "--preset", "fig8-printed"])
                .args(extra)
                .args(["--rtol", "1e-10", "--atol", "1e-13"])
                .args(["--transient", "4000", "--t-end", "11000", "--json"]),
        );
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        (
            v["confidence"]["kind"].as_str().unwrap().to_string(),
            v["exponents"].as_array().unwrap().clone(),
        )
    };
    let (printed, l) = kind(&[]);
    assert_eq!(printed, "quasi-periodic", "{l:?}");
    let (derived, l) = kind(&["--conventions", "derived"]);
    assert_eq!(derived, "periodic", "{l:?}");
    assert!(l[1].as_f64().unwrap() < -0.04, "{l:?}");
}
