//! Sharded sweeps: parts merge into exactly the single-process table, bad
//! part sets are refused, and the Slurm scripts say what they should.

use crate::common::{bin, scratch, stdout_of};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A small Fig. 10-like sweep (restart mode, 9 values).
fn sweep_args() -> Vec<&'static str> {
    vec![
        "bifurcation",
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
        "--x0=0,0.6,0,0",
        "--sweep",
        "alpha1",
        "--from",
        "3.8",
        "--to",
        "4.2",
        "--steps",
        "8",
        "--mode",
        "restart",
        "--transient",
        "200",
        "--record",
        "100",
    ]
}

fn shard(dir: &Path, extra: &[&str], i: usize, n: usize, ext: &str) -> PathBuf {
    let out = dir.join(format!("part-{i}.{ext}"));
    stdout_of(
        bin()
            .args(sweep_args())
            .args(extra)
            .args(["--shard", &format!("{i}/{n}")])
            .arg("--out")
            .arg(&out),
    );
    out
}

#[test]
fn merged_shards_equal_the_single_run_byte_for_byte() {
    let dir = scratch("merge");
    let single = dir.join("single.csv");
    stdout_of(bin().args(sweep_args()).arg("--out").arg(&single));
    // Four shards of 9 values, given to merge out of order.
    let parts: Vec<PathBuf> = (1..=4).map(|i| shard(&dir, &[], i, 4, "csv")).collect();
    let merged = dir.join("merged.csv");
    stdout_of(
        bin()
            .args(["sweep", "merge"])
            .args([&parts[2], &parts[0], &parts[3], &parts[1]])
            .arg("--out")
            .arg(&merged),
    );
    let a = std::fs::read(&single).unwrap();
    let b = std::fs::read(&merged).unwrap();
    assert!(a.len() > 1000);
    assert!(a == b, "the merged table differs from the single run's");
    // Each part's sidecar records its block of the grid.
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("part-2.csv.part.json")).unwrap())
            .unwrap();
    assert_eq!(side["shard"]["index"], 2);
    assert_eq!(side["grid_points"], 9);
    assert_eq!(side["grid_range"], serde_json::json!([2, 4]));
    assert_eq!(side["definition"]["parameter"], "alpha1");
}

#[test]
fn merge_refuses_mixed_missing_and_duplicate_parts() {
    let dir = scratch("refuse");
    let p1 = shard(&dir, &[], 1, 2, "csv");
    let p2 = shard(&dir, &[], 2, 2, "csv");
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    // The same grid keeping fewer points per value: another sweep.
    let q2 = shard(&other, &["--max-points", "3"], 2, 2, "csv");
    let out = dir.join("m.csv");
    let merge = |parts: &[&PathBuf]| {
        let mut cmd = bin();
        cmd.args(["sweep", "merge"])
            .args(parts)
            .arg("--out")
            .arg(&out);
        cmd.output().unwrap()
    };
    for (parts, needle) in [
        (vec![&p1, &q2], "another sweep"),
        (vec![&p1], "missing shards 2/2"),
        (vec![&p1, &p2, &p2], "twice"),
    ] {
        let o = merge(&parts);
        assert_eq!(o.status.code(), Some(2), "{parts:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{needle}: {err}");
        assert!(!out.exists(), "nothing is written");
    }
    // An edited definition no longer matches its hash.
    let side = dir.join("part-1.csv.part.json");
    let text = std::fs::read_to_string(&side)
        .unwrap()
        .replace("\"alpha1\"", "\"alpha2\"");
    std::fs::write(&side, text).unwrap();
    let o = merge(&[&p1, &p2]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("hash"));
}

#[test]
fn parquet_parts_merge_to_the_single_table() {
    let dir = scratch("parquet");
    let single = dir.join("single.csv");
    stdout_of(bin().args(sweep_args()).arg("--out").arg(&single));
    let parts: Vec<PathBuf> = (1..=3).map(|i| shard(&dir, &[], i, 3, "parquet")).collect();
    let merged = dir.join("merged.parquet");
    stdout_of(
        bin()
            .args(["sweep", "merge"])
            .args(&parts)
            .arg("--out")
            .arg(&merged),
    );
    // Read back through the library and compare values bit for bit.
    let df = frictionlab::table::read(&merged).unwrap();
    let x1 = frictionlab::table::f64_column(&df, "x1", &merged).unwrap();
    let text = std::fs::read_to_string(&single).unwrap();
    let expect: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(x1.len(), expect.len());
    assert!(x1
        .iter()
        .zip(&expect)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
}

#[test]
fn slurm_scripts_run_the_shards_as_an_array_and_merge_after() {
    let dir = scratch("slurm");
    let mut args = vec![
        "sweep",
        "slurm",
        "--shards",
        "4",
        "--cpus-per-task",
        "2",
        "--out-dir",
    ];
    let d = dir.display().to_string();
    args.push(&d);
    args.push("--");
    let sweep = sweep_args();
    args.extend(sweep.iter().copied());
    stdout_of(bin().args(&args));
    let s = std::fs::read_to_string(dir.join("sweep.sbatch")).unwrap();
    assert!(s.contains("#SBATCH --array=1-4"));
    assert!(s.contains("#SBATCH --cpus-per-task=2"));
    assert!(s.contains("RAYON_NUM_THREADS"));
    assert!(s.contains("--shard \"${SLURM_ARRAY_TASK_ID}/4\""));
    assert!(s.contains("bifurcation") && s.contains("alpha1"));
    let m = std::fs::read_to_string(dir.join("merge.sbatch")).unwrap();
    assert!(m.contains("sweep merge") && m.contains("part-4.csv"));
    let submit = std::fs::read_to_string(dir.join("submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterok:"));
    // The scripts are valid shell.
    for f in ["sweep.sbatch", "merge.sbatch", "submit.sh"] {
        let o = Command::new("bash")
            .arg("-n")
            .arg(dir.join(f))
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{f}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    // --out belongs to the scripts.
    let mut bad = args.clone();
    bad.extend(["--out", "x.csv"]);
    let o = bin().args(&bad).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn continue_mode_shards_warm_up_and_cover_their_blocks() {
    // Each continued shard runs the values before its block unrecorded,
    // then records exactly its block, in grid order.
    let dir = scratch("continue");
    let mut args = sweep_args();
    let mode = args.iter().position(|a| *a == "restart").unwrap();
    args[mode] = "continue";
    let mut values = Vec::new();
    for i in 1..=3 {
        let out = dir.join(format!("c-{i}.csv"));
        stdout_of(
            bin()
                .args(&args)
                .args(["--shard", &format!("{i}/3")])
                .arg("--out")
                .arg(&out),
        );
        let text = std::fs::read_to_string(&out).unwrap();
        let mut vs: Vec<f64> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect();
        vs.dedup();
        values.extend(vs);
    }
    let expect: Vec<f64> = (0..=8)
        .map(|k| {
            if k == 8 {
                4.2
            } else {
                3.8 + (4.2 - 3.8) * (k as f64 / 8.0)
            }
        })
        .collect();
    assert_eq!(values, expect);
}
