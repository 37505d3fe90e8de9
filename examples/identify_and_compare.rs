//! The library without the command line: identify one friction model from
//! the shipped recordings, compare it with each in memory, and print what
//! the comparison found. Nothing is written.
//!
//! ```sh
//! cargo run --release --example identify_and_compare
//! ```

use std::path::{Path, PathBuf};

use frictionlab::app::identify::{identify_files, IdentifyRequest};
use frictionlab::app::Quiet;
use frictionlab::compare::{compare, CompareSettings};

fn main() -> frictionlab::Result<()> {
    let recordings: Vec<PathBuf> = ["belt_positive.lvm", "belt_negative.lvm"]
        .iter()
        .map(|f| Path::new("recordings").join(f))
        .collect();
    let request = IdentifyRequest {
        tare_s: Some(1.0),
        belt_speeds_m_per_s: vec![0.0333, -0.0333],
        ..IdentifyRequest::default()
    };
    // Each recording is read and conditioned once; the model is fitted in
    // memory.
    let id = identify_files(
        &recordings,
        Path::new("recordings/rig.toml"),
        &request,
        &mut Quiet,
    )?;
    for (name, branch) in id.model.branches() {
        let params: Vec<String> = branch
            .params
            .iter()
            .map(|(k, v)| format!("{k} = {v:.4}"))
            .collect();
        println!("{name} ({}): {}", branch.form, params.join(", "));
    }
    for (states, setup) in &id.recordings {
        let c = compare(
            &id.model,
            states,
            &setup.rig,
            &setup.chain,
            &CompareSettings::default(),
        )?;
        let m = &c.metrics;
        println!(
            "{}: dominant period {:.4} s measured, {:.4} s simulated; resynchronised displacement NRMSE {:.2} %",
            setup.name,
            m.period_s.measured.unwrap_or(f64::NAN),
            m.period_s.simulated.unwrap_or(f64::NAN),
            100.0 * m.displacement_resync.nrmse
        );
    }
    Ok(())
}
