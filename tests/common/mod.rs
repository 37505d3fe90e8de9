//! What the integration tests share: the binary, scratch directories and
//! the shipped files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `frictionlab` binary cargo built for these tests.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_frictionlab"))
}

/// Runs `cmd`, asserting that it succeeds (its stderr in the failure).
pub fn run_ok(cmd: &mut Command) -> Output {
    let run = cmd.output().unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    run
}

/// Runs `cmd`, asserting that it succeeds, and returns its stdout.
pub fn stdout_of(cmd: &mut Command) -> String {
    String::from_utf8(run_ok(cmd).stdout).unwrap()
}

/// A fresh, empty directory for one test: named after the calling test
/// file and `name`, so tests in one process never share one.
#[track_caller]
pub fn scratch(name: &str) -> PathBuf {
    let file = std::panic::Location::caller().file();
    let module = Path::new(file)
        .file_stem()
        .map_or_else(|| "it".into(), |s| s.to_string_lossy().into_owned());
    let dir = std::env::temp_dir().join(format!(
        "frictionlab-{module}-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A file of the repository (`recordings/…`, `fixtures/…`).
pub fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// The shipped rig file of the seed's rig.
pub fn rig_path() -> PathBuf {
    repo("recordings/rig.toml")
}

/// The shipped rig file with a fixed elliptic filter (order 6, 0.1 dB,
/// 60 dB, `cutoff_hz`) instead of its chosen-from-the-data one: for the
/// twins whose tolerances were set with that filter (the shipped file had
/// a fixed 40 Hz cutoff until the filter was chosen from each recording).
pub fn shipped_rig_with_cutoff(cutoff_hz: f64) -> frictionlab::model::rig::RigFile {
    use frictionlab::model::rig::{Auto, FilterSpec, RigFile};
    let mut rig = RigFile::read(&rig_path()).unwrap();
    let conditioning = rig.conditioning.as_mut().expect("[conditioning]");
    conditioning.filter = Some(FilterSpec::Elliptic {
        order: Auto::Value(6),
        ripple_db: 0.1,
        attenuation_db: 60.0,
        cutoff_hz: Auto::Value(cutoff_hz),
    });
    rig
}

/// The shipped rig made a light spring–slider (block-only): a block of
/// `mass_kg` on a spring of `k_n_per_m` (N = m·g, μ0 = 0.5) over a surface
/// at `belt` m/s, its displacement sensor at `gain` V/m without offset or
/// range, no conditioning in the file (chosen from each recording).
pub fn spring_slider_rig(
    mass_kg: f64,
    k_n_per_m: f64,
    belt: f64,
    gain: f64,
) -> frictionlab::model::rig::RigFile {
    let mut rig = frictionlab::model::rig::RigFile::read(&rig_path())
        .unwrap()
        .block_only();
    rig.rig.block_mass_kg = mass_kg;
    rig.rig.k1_n_per_m = k_n_per_m;
    rig.rig.normal_force_n = mass_kg * 9.81;
    rig.rig.mu0 = 0.5;
    rig.rig.belt_speed_m_per_s = belt;
    let d = rig.channels.displacement.as_mut().unwrap();
    d.volts_per_unit = gain;
    d.offset_volts = 0.0;
    d.range_volts = None;
    rig.conditioning = None;
    rig
}
