//! `ingest`, `fit` and `identify`: recordings to a friction model.

use std::path::PathBuf;

use frictionlab::app::identify::{self as id, IdentifyRequest};
use frictionlab::app::print::ModelSummary;
use frictionlab::identify::{FormChoice, IdentifyOptions, Quantity};
use frictionlab::Result;

use super::args::ReadArgs;
use super::{emit, json_text, out, with_progress, Terminal};

/// Settings of ingest, fit and identify.
#[derive(clap::Args)]
pub struct IdentifyArgs {
    /// The rig description (rig.toml).
    #[arg(long)]
    rig: PathBuf,
    /// Take sensor offsets from the first SECONDS (rig at rest).
    #[arg(long, value_name = "SECONDS")]
    tare: Option<f64>,
    /// Form of the positive branch, or auto (chosen by cross-validation by
    /// stick-slip cycle).
    #[arg(long, value_enum, default_value = "linear")]
    positive: FormChoice,
    /// Form of the negative branch, or auto.
    #[arg(long, value_enum, default_value = "double-exponential")]
    negative: FormChoice,
    /// back-solve (least squares on the back-solved friction force), or
    /// output-error (that fit refined by simulating every stick-slip cycle
    /// from its measured stick onset against the unfiltered displacement).
    #[arg(long, value_enum, default_value = "back-solve")]
    method: frictionlab::identify::Method,
    /// Fit the normalised coefficient F/N instead of the force.
    #[arg(long)]
    coefficient: bool,
    /// Slip samples skipped next to each stick/slip boundary (default: half
    /// a period of the filter cutoff).
    #[arg(long)]
    guard_samples: Option<usize>,
    /// Low-pass cutoff in Hz, or `auto` (chosen from each recording: its
    /// noise floor, its spectrum and its slips); overrides the rig file's
    /// `[conditioning] filter` cutoff (an elliptic filter with 0.1 dB
    /// ripple and 60 dB attenuation when it has none).
    #[arg(long, value_name = "HZ|auto", value_parser = super::args::cutoff)]
    cutoff_hz: Option<frictionlab::model::rig::Auto<f64>>,
    /// |v_rel| below which a sample sticks, m/s (default: 5 robust standard
    /// deviations of the noise floor).
    #[arg(long)]
    stick_threshold_m_per_s: Option<f64>,
    /// Belt speed of the recordings, m/s (signed): one for all, or one per
    /// recording in order (repeat the flag); default the rig file's.
    #[arg(long = "belt-speed-m-per-s", allow_negative_numbers = true)]
    belt_speeds: Vec<f64>,
    #[command(flatten)]
    read: ReadArgs,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

impl IdentifyArgs {
    fn request(&self) -> IdentifyRequest {
        IdentifyRequest {
            tare_s: self.tare,
            belt_speeds_m_per_s: self.belt_speeds.clone(),
            stick_threshold_m_per_s: self.stick_threshold_m_per_s,
            cutoff_hz: self.cutoff_hz,
            options: IdentifyOptions {
                method: self.method,
                positive: self.positive,
                negative: self.negative,
                quantity: if self.coefficient {
                    Quantity::Coefficient
                } else {
                    Quantity::Force
                },
                guard_samples: self.guard_samples,
                ..IdentifyOptions::default()
            },
            read: self.read.options(),
        }
    }
}

#[derive(clap::Args)]
pub struct IngestArgs {
    /// A recording: .lvm, .tdms, .csv or .parquet.
    recording: PathBuf,
    #[command(flatten)]
    identify: IdentifyArgs,
    /// Output table (.csv or .parquet).
    #[arg(long)]
    out: PathBuf,
}

pub fn ingest(a: &IngestArgs) -> Result<()> {
    let report = with_progress(&a.recording, |p| {
        id::ingest(
            &a.recording,
            &a.identify.rig,
            &a.identify.request(),
            &a.out,
            p,
        )
    })?;
    emit(&report, a.identify.json)
}

#[derive(clap::Args)]
pub struct FitArgs {
    /// The states table (.csv or .parquet).
    states: PathBuf,
    #[command(flatten)]
    identify: IdentifyArgs,
    /// The model file to write (models/NAME.json).
    #[arg(long)]
    out: PathBuf,
}

fn print_model(
    model: &frictionlab::identify::FrictionModel,
    to: &std::path::Path,
    json: bool,
) -> Result<()> {
    if json {
        out(json_text(&frictionlab::identify::ModelFile::from(model)))
    } else {
        out(ModelSummary { model, out: to })
    }
}

pub fn fit(a: &FitArgs) -> Result<()> {
    let model = id::fit(&a.states, &a.identify.rig, &a.identify.request(), &a.out)?;
    print_model(&model, &a.out, a.identify.json)
}

#[derive(clap::Args)]
pub struct IdentifyCommandArgs {
    /// Recordings: .lvm, .tdms, .csv or .parquet.
    #[arg(required = true)]
    recordings: Vec<PathBuf>,
    #[command(flatten)]
    identify: IdentifyArgs,
    /// The model file to write (models/NAME.json).
    #[arg(long)]
    out: PathBuf,
}

pub fn identify(a: &IdentifyCommandArgs) -> Result<()> {
    let mut terminal = Terminal {
        command: "identify",
        stages: false,
    };
    let model = id::identify(
        &a.recordings,
        &a.identify.rig,
        &a.identify.request(),
        &a.out,
        &mut terminal,
    )?;
    print_model(&model, &a.out, a.identify.json)
}
