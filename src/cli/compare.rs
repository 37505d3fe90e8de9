//! `compare` and `run`: the fitted law simulated against the recordings.

use std::path::PathBuf;

use frictionlab::app::compare::RunPlan;
use frictionlab::app::print::RunSummary;
use frictionlab::app::settings::{self, run_any, CompareWindow, IdentifySettings, RunOutcome};
use frictionlab::compare::CompareSettings;
use frictionlab::Result;

use super::args::ReadArgs;
use super::{emit, json_text, out, with_progress, Terminal};

#[derive(clap::Args)]
pub struct CompareArgs {
    /// The fitted model (models/NAME.json).
    #[arg(long)]
    model: PathBuf,
    /// The recording to compare with.
    #[arg(long)]
    recording: PathBuf,
    /// The rig description (rig.toml).
    #[arg(long)]
    rig: PathBuf,
    /// Where to write the report.
    #[arg(long)]
    out_dir: PathBuf,
    /// Take sensor offsets from the first SECONDS (default: as the model's
    /// identification did for this recording).
    #[arg(long, value_name = "SECONDS")]
    tare: Option<f64>,
    /// The recording's belt speed, m/s (signed; default: as the model's
    /// identification had it, else the rig file's).
    #[arg(long = "belt-speed-m-per-s", allow_negative_numbers = true)]
    belt_speed: Option<f64>,
    /// Start of the compared window, s on the recording's clock (default:
    /// its first sample after the tare).
    #[arg(long)]
    start_s: Option<f64>,
    /// Length of the compared window, s (default: to the end).
    #[arg(long)]
    duration_s: Option<f64>,
    /// Relative tolerance of the simulation (between 1e-14 and 1e-2).
    #[arg(long, default_value = "1e-9")]
    rtol: f64,
    /// Absolute tolerance of the simulation (below 1e-2).
    #[arg(long, default_value = "1e-12")]
    atol: f64,
    /// Driven rigs: restart the open-loop simulation from the measured
    /// state every SECONDS.
    #[arg(long, value_name = "SECONDS", default_value_t = 1.0)]
    restart_s: f64,
    #[command(flatten)]
    read: ReadArgs,
    /// Print the metrics as JSON.
    #[arg(long)]
    json: bool,
}

pub fn compare(a: &CompareArgs) -> Result<()> {
    frictionlab::app::recordings_exist(std::slice::from_ref(&a.recording))?;
    let settings = IdentifySettings {
        tare_s: a.tare,
        belt_speeds_m_per_s: a.belt_speed.into_iter().collect(),
        read: a.read.options(),
        ..IdentifySettings::default()
    };
    let window = CompareWindow {
        belt: CompareSettings {
            start_s: a.start_s,
            duration_s: a.duration_s,
            rtol: a.rtol,
            atol: a.atol,
        },
        restart_s: a.restart_s,
    };
    let report = with_progress(
        &a.recording,
        "simulating the model on the rig and building the report",
        |p| {
            settings::compare(
                &a.model,
                &a.recording,
                &a.rig,
                &a.out_dir,
                &settings,
                &window,
                p,
            )
        },
    )?;
    for w in report.warnings() {
        eprintln!("frictionlab compare: warning: {w}");
    }
    emit(&report, a.json)
}

#[derive(clap::Args)]
pub struct RunArgs {
    /// Recordings of one rig; none: those of --manifest.
    recordings: Vec<PathBuf>,
    /// The rig description (default: rig.toml beside the first recording).
    #[arg(long)]
    rig: Option<PathBuf>,
    /// What to run with no recordings given.
    #[arg(long, default_value = "recordings/run.toml")]
    manifest: PathBuf,
    /// Where the reports go.
    #[arg(long, default_value = "report")]
    out_dir: PathBuf,
    /// Where the model goes (NAME.json; with recordings given, model.json).
    #[arg(long, default_value = "models")]
    models_dir: PathBuf,
    /// Take sensor offsets from the first SECONDS (rig at rest).
    #[arg(long, value_name = "SECONDS")]
    tare: Option<f64>,
    /// Belt speed of the recordings, m/s (signed): one for all, or one per
    /// recording in order (repeat the flag); default the rig file's.
    #[arg(long = "belt-speed-m-per-s", allow_negative_numbers = true)]
    belt_speeds: Vec<f64>,
    /// Driven rigs: estimate the moving mass jointly with the friction.
    #[arg(long)]
    identify_mass: bool,
    /// Driven rigs: one friction curve for both directions plus a constant
    /// offset force.
    #[arg(long)]
    symmetric: bool,
    /// Print what was written as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: &RunArgs) -> Result<()> {
    let plan = RunPlan::of(
        &a.recordings,
        a.rig.as_deref(),
        (&a.manifest, &a.models_dir, &a.out_dir),
        a.tare,
        &a.belt_speeds,
    )?;
    if a.rig.is_none() && !a.recordings.is_empty() && !plan.rig.exists() {
        return Err(frictionlab::Error::setting(
            "rig",
            plan.rig.display(),
            "a rig file: none is beside the first recording; name it with --rig",
        ));
    }
    let started = std::time::Instant::now();
    let mut terminal = Terminal {
        command: "run",
        stages: true,
    };
    let outcome = run_any(&plan, a.identify_mass, a.symmetric, &mut terminal)?;
    match outcome {
        _ if a.json => out(json_text(&outcome)),
        RunOutcome::Driven(report) => out(format!(
            "{report} ({:.1} s)",
            started.elapsed().as_secs_f64()
        )),
        RunOutcome::Tribometer(r) => out(format!(
            "wrote {}\n{} ({:.1} s)",
            r.model.display(),
            r.report,
            started.elapsed().as_secs_f64()
        )),
        RunOutcome::Belt(report) => out(RunSummary {
            run: &report,
            wall_time_s: started.elapsed().as_secs_f64(),
        }),
    }
}
