//! Property: whatever bytes a recording, rig or model file holds, its
//! reader returns a value or an error, never panics, and answers within a
//! time bound. Inputs are valid files mutated (bytes changed, special
//! numbers and separators inserted, lines doubled, joined or cut) and plain
//! random bytes. The issue's cases (a NaN X0, a 1e308 sample, two rows run
//! together, a subnormal spacing, overflowing rig values, a negative tmin)
//! are tried on every run as fixed seeds before the random ones.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use proptest::prelude::*;

use crate::common::{repo, scratch};
use frictionlab::acquire::{read, ReadOptions};
use frictionlab::identify::FrictionModel;
use frictionlab::model::rig::RigFile;

/// Longest a reader may take on one of these small inputs (a few kB): far
/// above the milliseconds a valid file takes, far below a hang.
const BOUND: Duration = Duration::from_secs(5);

/// Tokens a corrupt or careless file holds.
const TOKENS: &[&str] = &[
    "NaN",
    "inf",
    "-Inf",
    "1e308",
    "-1e308",
    "1e-320",
    "5e-324",
    "0",
    "-0",
    "\t",
    ",",
    ";",
    "\n",
    "\r\n",
    "\"",
    "***End_of_Header***",
    "X0",
    "Delta_X",
    "true",
    "null",
    "[",
    "]",
    "{",
    "}",
    "=",
    "\u{feff}",
    "\u{ff}",
];

#[derive(Debug, Clone)]
enum Mutation {
    /// Replace the byte at (fraction of the length) with a value.
    Set(f64, u8),
    /// Insert a token at (fraction of the length).
    Insert(f64, usize),
    /// Cut the file at (fraction of the length).
    Truncate(f64),
    /// Double line n (mod the line count).
    Double(usize),
    /// Join line n with the next.
    Join(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (0.0..1.0f64, any::<u8>()).prop_map(|(p, b)| Mutation::Set(p, b)),
        (0.0..1.0f64, 0..TOKENS.len()).prop_map(|(p, t)| Mutation::Insert(p, t)),
        (0.0..1.0f64).prop_map(Mutation::Truncate),
        any::<usize>().prop_map(Mutation::Double),
        any::<usize>().prop_map(Mutation::Join),
    ]
}

fn at(p: f64, len: usize) -> usize {
    ((p * len as f64) as usize).min(len)
}

fn apply(mut bytes: Vec<u8>, mutations: &[Mutation]) -> Vec<u8> {
    for m in mutations {
        match *m {
            Mutation::Set(p, b) => {
                if !bytes.is_empty() {
                    let i = at(p, bytes.len() - 1);
                    bytes[i] = b;
                }
            }
            Mutation::Insert(p, t) => {
                let i = at(p, bytes.len());
                bytes.splice(i..i, TOKENS[t].bytes());
            }
            Mutation::Truncate(p) => bytes.truncate(at(p, bytes.len())),
            Mutation::Double(n) | Mutation::Join(n) => {
                let mut lines: Vec<Vec<u8>> =
                    bytes.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
                let k = n % lines.len();
                if matches!(m, Mutation::Double(_)) {
                    let line = lines[k].clone();
                    lines.insert(k, line);
                } else if k + 1 < lines.len() {
                    let next = lines.remove(k + 1);
                    lines[k].extend(next);
                }
                bytes = lines.join(&b'\n');
            }
        }
    }
    bytes
}

/// The formats and a valid file of each, cut to a few kB.
fn originals() -> Vec<(&'static str, Vec<u8>)> {
    let lvm: Vec<u8> = {
        let text = std::fs::read_to_string(repo("recordings/belt_positive.lvm")).unwrap();
        text.lines()
            .take(120)
            .collect::<Vec<_>>()
            .join("\n")
            .into_bytes()
    };
    let csv = {
        let text =
            std::fs::read_to_string(repo("fixtures/colas2019/k168Nm_v42_first60s.csv")).unwrap();
        text.lines()
            .take(80)
            .collect::<Vec<_>>()
            .join("\n")
            .into_bytes()
    };
    vec![
        ("lvm", lvm),
        (
            "tdms",
            std::fs::read(repo("fixtures/tdms/multi_segment.tdms")).unwrap(),
        ),
        ("csv", csv),
        ("toml", std::fs::read(repo("recordings/rig.toml")).unwrap()),
        ("json", model_text().into_bytes()),
    ]
}

/// A small valid model file, written here (identifying one would take
/// longer than the whole property).
fn model_text() -> String {
    let hash = "0".repeat(64);
    serde_json::json!({
        "schema": "frictionlab.friction-model.v1",
        "quantity": "force",
        "branches": {
            "positive": {
                "form": "linear",
                "params": {"ts": 3.6, "tmin": 1.3, "vmax": 0.23},
                "stderr": {"ts": 0.01, "tmin": 0.02},
                "correlation": {"ts:tmin": -0.5},
                "speed_range": [0.004, 0.23],
                "rmse": 0.1, "n": 7000, "warnings": []
            }
        },
        "fit": {"rmse": 0.1, "n": 7000, "guard_samples": 3, "recordings": [
            {"input": "a.lvm", "weight": 1.0, "positive_points": 7000, "negative_points": 0,
             "tare_s": 1.0, "belt_speed_m_per_s": 0.0333}
        ]},
        "segments": {},
        "provenance": {
            "input": ["a.lvm"], "sha256": [hash], "rig": "rig.toml", "rig_sha256": hash,
            "settings": {"tare_s": 1.0, "belt_speeds_m_per_s": [0.0333]},
            "version": "frictionlab 0.1.0"
        }
    })
    .to_string()
}

/// Reads `bytes` as a file of `kind`; panics propagate to the property.
fn read_as(dir: &Path, kind: &str, bytes: &[u8]) -> Duration {
    let path: PathBuf = dir.join(format!("input.{kind}"));
    std::fs::write(&path, bytes).unwrap();
    let started = Instant::now();
    match kind {
        "toml" => drop(RigFile::read(&path)),
        "json" => drop(FrictionModel::read(&path)),
        _ => drop(read(
            &path,
            &ReadOptions {
                sample_rate_hz: (kind == "csv").then_some(1000.0),
                ..ReadOptions::default()
            },
            None,
        )),
    }
    started.elapsed()
}

#[test]
fn the_valid_originals_read_and_the_model_is_valid() {
    // The property starts from these: they must be valid, or every mutant
    // would be an error for the same dull reason.
    let dir = scratch("originals");
    for (kind, bytes) in originals() {
        let path = dir.join(format!("input.{kind}"));
        std::fs::write(&path, &bytes).unwrap();
        match kind {
            "toml" => drop(RigFile::read(&path).unwrap()),
            "json" => drop(FrictionModel::read(&path).unwrap()),
            "csv" => drop(
                read(
                    &path,
                    &ReadOptions {
                        time_column: Some("t_s".into()),
                        ..Default::default()
                    },
                    None,
                )
                .unwrap(),
            ),
            _ => drop(read(&path, &ReadOptions::default(), None).unwrap()),
        }
    }
}

#[test]
fn the_issues_cases_are_errors_not_numbers() {
    // Fixed seeds: each of these was once accepted and gave NaN, inf or an
    // absurd result.
    let dir = scratch("seeds");
    let originals = originals();
    let get = |k: &str| originals.iter().find(|(n, _)| *n == k).unwrap().1.clone();
    let text = |k: &str| String::from_utf8(get(k)).unwrap();
    let lvm = text("lvm");
    let lvm_cases = [
        lvm.replace("X0\t0.0\t0.0", "X0\tNaN\tNaN"),
        lvm.replace("X0\t0.0\t0.0", "X0\tInf\tInf"),
        lvm.replace("Delta_X\t0.001\t0.001", "Delta_X\t1e-320\t1e-320"),
        {
            let mut lines: Vec<&str> = lvm.lines().collect();
            let merged = format!("{}{}", lines[40], lines[41]);
            lines.remove(41);
            lines[40] = &merged;
            lines.join("\n")
        },
    ];
    for case in &lvm_cases {
        let path = dir.join("case.lvm");
        std::fs::write(&path, case).unwrap();
        assert!(
            read(&path, &ReadOptions::default(), None).is_err(),
            "{case:.300}"
        );
    }
    let rig = text("toml");
    for case in [
        rig.replace("lever_arm_m = 0.05 ", "lever_arm_m = 1e-308 "),
        rig.replace("belt_speed_m_per_s = 0.03330", "belt_speed_m_per_s = 1e308"),
    ] {
        let path = dir.join("rig.toml");
        std::fs::write(&path, case).unwrap();
        assert!(RigFile::read(&path).is_err());
    }
    let model = text("json");
    for case in [
        model.replace("\"tmin\":1.3", "\"tmin\":-1.3"),
        model.replace("\"tare_s\":1.0}", "\"tare_s\":true}"),
        model.replace(
            "\"belt_speeds_m_per_s\":[0.0333]",
            "\"belt_speeds_m_per_s\":[0]",
        ),
    ] {
        assert_ne!(case, model, "the seed did not apply");
        let path = dir.join("model.json");
        std::fs::write(&path, &case).unwrap();
        assert!(FrictionModel::read(&path).is_err(), "{case}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_files_give_a_value_or_an_error_in_time(
        which in 0..5usize,
        mutations in proptest::collection::vec(mutation(), 1..6),
    ) {
        let dir = scratch("mutants");
        let (kind, bytes) = originals().swap_remove(which);
        let took = read_as(&dir, kind, &apply(bytes, &mutations));
        prop_assert!(took < BOUND, "{kind}: {took:?} for {mutations:?}");
    }

    #[test]
    fn random_bytes_give_an_error_in_time(
        which in 0..5usize,
        bytes in proptest::collection::vec(any::<u8>(), 0..2048),
    ) {
        let dir = scratch("random");
        let kind = ["lvm", "tdms", "csv", "toml", "json"][which];
        let took = read_as(&dir, kind, &bytes);
        prop_assert!(took < BOUND, "{kind}: {took:?}");
    }
}
