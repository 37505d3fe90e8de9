//! `filter apply --kind tv` end to end: the denoised column beside the
//! original, the certificate in the summary, the motions of a real
//! recording, and the flags each kind refuses.

use std::process::Command;

use crate::common::{bin, repo, run_ok, scratch};
use frictionlab::condition::tv::{denoise, TvSettings};
use frictionlab::identify::motions::{motions_from_force, SpringSlider, Thresholds};

/// Runs `cmd`, insists on exit code 2, returns stderr.
fn refused(cmd: &mut Command) -> String {
    let run = cmd.output().expect("runs");
    assert_eq!(
        run.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    String::from_utf8_lossy(&run.stderr).into_owned()
}

fn apply(input: &std::path::Path, output: &std::path::Path) -> Command {
    let mut c = bin();
    c.args([
        "filter",
        "apply",
        "--column",
        "force_over_weight",
        "--input",
    ])
    .arg(input)
    .arg("--output")
    .arg(output);
    c
}

#[test]
fn tv_writes_the_denoised_column_and_its_gap() {
    let dir = scratch("tv-apply");
    let input = dir.join("in.csv");
    let mut text = String::from("t_s,force_over_weight\n");
    let d: Vec<f64> = (0..400)
        .map(|i| (i as f64 * 0.05).sin() + if i % 7 == 0 { 0.05 } else { -0.01 })
        .collect();
    for (i, v) in d.iter().enumerate() {
        text.push_str(&format!("{:?},{v:?}\n", i as f64 * 5e-4));
    }
    std::fs::write(&input, text).expect("writes");
    let output = dir.join("out.csv");
    let run = run_ok(apply(&input, &output).args(["--kind", "tv", "--lambda", "0.5", "--json"]));
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).expect("JSON");
    assert_eq!(
        report["columns_added"],
        serde_json::json!(["force_over_weight_tv"])
    );
    let tv = &report["total_variation"];
    assert!(tv["relative_gap"].as_f64().expect("gap") <= 1e-9, "{tv}");
    assert!(tv["iterations"].as_u64().expect("iterations") >= 1);
    // The column is the library's solution, bit for bit (CSV round trips).
    let df = frictionlab::table::read(&output).expect("reads");
    let x = frictionlab::table::f64_column(&df, "force_over_weight_tv", &output).expect("column");
    let want = denoise(&d, &TvSettings::new(0.5)).expect("converges");
    assert_eq!(x, want.x);
    // Text summary: the gap and the iterations.
    let run =
        run_ok(apply(&input, &dir.join("out2.csv")).args(["--kind", "tv", "--lambda", "0.5"]));
    let text = String::from_utf8_lossy(&run.stdout);
    assert!(
        text.contains("duality gap") && text.contains("iterations"),
        "{text}"
    );
}

#[test]
fn tv_finds_the_motions_of_a_real_recording() {
    // The 4300 µm/s recording (4 s): the summary's motions are the
    // library's, and the columns mark them.
    let input = repo("fixtures/colas2019/k168Nm_v4300.csv");
    let dir = scratch("tv-motions");
    let output = dir.join("out.parquet");
    let run = run_ok(
        apply(&input, &output)
            .args(["--kind", "tv", "--lambda", "0.1", "--json"])
            .args([
                "--motions-speed-m-per-s",
                "4300e-6",
                "--motions-stiffness-n-per-m",
                "168",
            ])
            .args(["--force-scale-n", "0.301167"]),
    );
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).expect("JSON");
    let df = frictionlab::table::read(&input).expect("reads");
    let f = frictionlab::table::f64_column(&df, "force_over_weight", &input).expect("column");
    let t = frictionlab::table::f64_column(&df, "t_s", &input).expect("time");
    let rig = SpringSlider {
        stiffness_n_per_m: 168.0,
        puller_speed_m_per_s: 4300e-6,
        force_scale_n: 0.301167,
    };
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    let want = motions_from_force(
        &f,
        t[0],
        dt,
        &rig,
        &TvSettings::new(0.1),
        &Thresholds::default(),
    )
    .expect("motions");
    let motions = report["motions"]["motions"].as_array().expect("motions");
    assert!(!motions.is_empty());
    assert_eq!(motions.len(), want.motions.motions.len());
    assert_eq!(
        motions[0]["start"].as_u64(),
        Some(want.motions.motions[0].start as u64)
    );
    let out = frictionlab::table::read(&output).expect("reads");
    let moving = frictionlab::table::f64_column(&out, "force_over_weight_tv_moving", &output)
        .expect("column");
    let counted = moving.iter().filter(|&&m| m == 1.0).count();
    let spans: usize = want.motions.motions.iter().map(|m| m.stop - m.start).sum();
    assert_eq!(counted, spans);
}

#[test]
fn each_kind_refuses_the_others_flags_and_needs_its_own() {
    let input = repo("fixtures/colas2019/k168Nm_v4300.csv");
    let dir = scratch("tv-refused");
    let output = dir.join("out.csv");
    let e = refused(apply(&input, &output).args(["--kind", "tv"]));
    assert!(e.contains("--lambda"), "{e}");
    let e = refused(apply(&input, &output).args(["--kind", "tv", "--lambda", "1", "--order", "4"]));
    assert!(e.contains("--order") && e.contains("--kind tv"), "{e}");
    let e = refused(apply(&input, &output).args(["--kind", "tv", "--lambda", "1", "--zero-phase"]));
    assert!(e.contains("--zero-phase"), "{e}");
    let e = refused(apply(&input, &output).args(["--kind", "tv", "--lambda=-1"]));
    assert!(
        e.contains("lambda") && e.contains("force_over_weight"),
        "{e}"
    );
    let e = refused(apply(&input, &output).args([
        "--kind",
        "tv",
        "--lambda",
        "1",
        "--motions-speed-m-per-s",
        "1e-3",
    ]));
    assert!(e.contains("--motions-stiffness-n-per-m"), "{e}");
    let e = refused(apply(&input, &output).args([
        "--kind",
        "tv",
        "--lambda",
        "1",
        "--noise-m-per-s",
        "1e-5",
    ]));
    assert!(e.contains("--noise-m-per-s"), "{e}");
    // Elliptic: its flags as before, none of tv's.
    let e = refused(apply(&input, &output).args([
        "--ripple-db",
        "0.1",
        "--attenuation-db",
        "60",
        "--cutoff-hz",
        "50",
    ]));
    assert!(e.contains("--order"), "{e}");
    let elliptic = [
        "--order",
        "4",
        "--ripple-db",
        "0.1",
        "--attenuation-db",
        "60",
        "--cutoff-hz",
        "50",
    ];
    let e = refused(
        apply(&input, &output)
            .args(elliptic)
            .args(["--lambda", "1"]),
    );
    assert!(e.contains("--lambda") && e.contains("--kind tv"), "{e}");
    let e = refused(bin().args([
        "filter",
        "design",
        "--kind",
        "tv",
        "--sample-rate-hz",
        "1000",
    ]));
    assert!(e.contains("--kind"), "{e}");
    assert!(!output.exists());
}
