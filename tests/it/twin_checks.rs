//! Checks the twin experiments share (`short_slips.rs`, `stiff_twins.rs`).

use frictionlab::identify::{FormChoice, IdentifyOptions};

/// Identification with both branches' forms chosen by cross-validation by
/// cycle, as `identify --positive auto --negative auto` runs it.
pub fn auto_forms() -> IdentifyOptions {
    IdentifyOptions {
        positive: FormChoice::Auto,
        negative: FormChoice::Auto,
        ..IdentifyOptions::default()
    }
}

/// A twin's block does stick: its plateaus move at the belt's speed
/// (`ratio`, the stick velocity over the belt's, within `tolerance`) and no
/// warning of the chain says otherwise.
#[track_caller]
pub fn plateaus_move_with_the_belt(ratio: f64, tolerance: f64, warnings: &[String], case: &str) {
    assert!(
        (ratio - 1.0).abs() < tolerance,
        "{case}: stick velocity {ratio} of the belt's"
    );
    assert!(
        !warnings.iter().any(|w| w.contains("while it sticks")),
        "{case}: {warnings:?}"
    );
}

/// The mean breakaway against the twin's true mean static limit: within
/// 3 %, issue 12's target for the static value.
#[track_caller]
pub fn breakaway_within_3_percent(mean: f64, true_mean: f64, case: &str) {
    assert!(
        (mean / true_mean - 1.0).abs() < 0.03,
        "{case}: breakaway {mean} vs {true_mean}"
    );
}

/// The twin `e` of the rig `rig` (read from `rig_path`) calibrated and
/// ingested with the cutoff chosen from the data, as `identify
/// --cutoff-hz auto` does; the setup is named "twin".
pub fn ingest_auto(
    e: &frictionlab::acquire::emulate::Emulated,
    rig: &frictionlab::model::rig::RigFile,
    rig_path: &std::path::Path,
) -> (
    frictionlab::identify::States,
    frictionlab::identify::RecordingSetup,
) {
    use frictionlab::identify::{self, RecordingSetup};
    let physical = rig.physical(rig_path).unwrap();
    let cal = frictionlab::acquire::calibrate::calibrate(&e.recording, rig, None).unwrap();
    let mut setup = RecordingSetup::new("twin", physical, rig);
    setup.chain = setup.chain.with_cutoff(frictionlab::model::rig::Auto::Auto);
    (identify::ingest(&cal, &setup).unwrap(), setup)
}

/// The twin's true static limits, one a breakaway (signed, N).
pub fn true_statics(e: &frictionlab::acquire::emulate::Emulated) -> Vec<f64> {
    e.truth
        .breakaways
        .iter()
        .map(|b| b.static_force_n)
        .collect()
}
