//! `ingest`, `fit` and `identify`: recordings to a friction model.

use std::path::PathBuf;

use frictionlab::app::identify as id;
use frictionlab::app::print::ModelSummary;
use frictionlab::app::settings::{IdentifySettings, KindRequest};
use frictionlab::identify::FormChoice;
use frictionlab::{Error, Result};

use super::args::ReadArgs;
use super::{emit, json_text, out, with_progress, Terminal};

/// How ingest, fit and identify read and condition recordings.
#[derive(clap::Args)]
pub struct ConditionArgs {
    /// The rig description (rig.toml).
    #[arg(long)]
    rig: PathBuf,
    /// Take sensor offsets from the first SECONDS (rig at rest).
    #[arg(long, value_name = "SECONDS")]
    tare: Option<f64>,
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

/// What fit and identify fit.
#[derive(clap::Args)]
#[command(next_help_heading = "Fitting")]
pub struct FitFlags {
    /// Form of the positive branch, or auto (chosen by cross-validation by
    /// stick-slip cycle) [default: linear; coulomb-viscous on a driven rig].
    #[arg(long, value_enum)]
    positive: Option<FormChoice>,
    /// Form of the negative branch, or auto [default: double-exponential;
    /// coulomb-viscous on a driven rig].
    #[arg(long, value_enum)]
    negative: Option<FormChoice>,
    /// Driven rigs: estimate the moving mass jointly with the friction (it
    /// is estimated anyway when the rig file gives none).
    #[arg(long)]
    identify_mass: bool,
    /// Driven rigs: one friction curve for both directions, T(−v) = −T(v),
    /// plus a constant offset force.
    #[arg(long)]
    symmetric: bool,
    /// back-solve (least squares on the back-solved friction force), or
    /// output-error (that fit refined by simulating every stick-slip cycle
    /// from its measured stick onset against the unfiltered displacement).
    #[arg(long, value_enum, default_value = "back-solve")]
    method: frictionlab::identify::Method,
    /// Fit the normalised coefficient F/N instead of the force.
    #[arg(long)]
    coefficient: bool,
    /// Tribometers: the dynamic law, dahl, lugre or gms, or auto (chosen by
    /// held-out strokes, the static curve alone among the candidates)
    /// [default: auto].
    #[arg(long, value_parser = parse_law)]
    law: Option<frictionlab::identify::dynamic::LawChoice>,
    /// Tribometers: the elements of a gms law (1 to 8) [default: 1 to 3, by
    /// held-out error].
    #[arg(long)]
    elements: Option<usize>,
    /// Tribometers: fit a parameter the law fixes by default (sigma2 of
    /// lugre and gms, c of gms); repeatable.
    #[arg(long = "free")]
    free: Vec<String>,
}

fn parse_law(s: &str) -> std::result::Result<frictionlab::identify::dynamic::LawChoice, String> {
    s.parse()
        .map_err(|e: frictionlab::model::ModelError| e.to_string())
}

impl ConditionArgs {
    /// The flags as the library's settings (the fit's at their defaults).
    fn settings(&self) -> IdentifySettings {
        IdentifySettings {
            tare_s: self.tare,
            guard_samples: self.guard_samples,
            cutoff_hz: self.cutoff_hz,
            stick_threshold_m_per_s: self.stick_threshold_m_per_s,
            belt_speeds_m_per_s: self.belt_speeds.clone(),
            read: self.read.options(),
            ..IdentifySettings::default()
        }
    }

    /// The request for the rig file's kind.
    fn request(&self) -> Result<KindRequest> {
        self.settings().for_rig(&self.rig)
    }
}

/// Settings of fit and identify: the conditioning and the fit.
#[derive(clap::Args)]
pub struct IdentifyArgs {
    #[command(flatten)]
    condition: ConditionArgs,
    #[command(flatten)]
    fit: FitFlags,
}

impl IdentifyArgs {
    /// The request for the rig file's kind.
    fn request(&self) -> Result<KindRequest> {
        let f = &self.fit;
        IdentifySettings {
            positive: f.positive,
            negative: f.negative,
            identify_mass: f.identify_mass,
            symmetric: f.symmetric,
            method: f.method,
            coefficient: f.coefficient,
            law: f.law,
            elements: f.elements,
            free: f.free.clone(),
            ..self.condition.settings()
        }
        .for_rig(&self.condition.rig)
    }
}

#[derive(clap::Args)]
pub struct IngestArgs {
    /// A recording: .lvm, .tdms, .csv, .parquet or .mat (MATLAB level 5).
    recording: PathBuf,
    #[command(flatten)]
    identify: ConditionArgs,
    /// Output table (.csv or .parquet).
    #[arg(long)]
    out: PathBuf,
}

pub fn ingest(a: &IngestArgs) -> Result<()> {
    let (recording, rig) = (&a.recording, &a.identify.rig);
    frictionlab::app::recordings_exist(std::slice::from_ref(recording))?;
    match a.identify.request()? {
        KindRequest::Driven(r) => {
            let report = with_progress(
                recording,
                "conditioning (filtering, differentiating, segmenting)",
                |p| frictionlab::app::driven::ingest(recording, rig, &r, &a.out, p),
            )?;
            emit(&report, a.identify.json)
        }
        KindRequest::Belt(r) => {
            let report = with_progress(
                recording,
                "conditioning (filtering, differentiating, segmenting)",
                |p| id::ingest(recording, rig, &r, &a.out, p),
            )?;
            emit(&report, a.identify.json)
        }
        KindRequest::Tribometer(r) => {
            let report = with_progress(recording, "calibrating, cutting into strokes", |p| {
                frictionlab::app::tribometer::ingest(recording, rig, &r, &a.out, p)
            })?;
            emit(&report, a.identify.json)
        }
    }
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
    let KindRequest::Belt(request) = a.identify.request()? else {
        return Err(Error::setting(
            "rig",
            a.identify.condition.rig.display(),
            "a belt rig: `fit` fits a belt rig's states table; a driven rig's recordings are \
             fitted by `identify`",
        ));
    };
    let model = id::fit(&a.states, &a.identify.condition.rig, &request, &a.out)?;
    print_model(&model, &a.out, a.identify.condition.json)
}

#[derive(clap::Args)]
pub struct IdentifyCommandArgs {
    /// Recordings: .lvm, .tdms, .csv, .parquet or .mat (MATLAB level 5).
    #[arg(required = true)]
    recordings: Vec<PathBuf>,
    #[command(flatten)]
    identify: IdentifyArgs,
    /// The model file to write (models/NAME.json).
    #[arg(long)]
    out: PathBuf,
}

pub fn identify(a: &IdentifyCommandArgs) -> Result<()> {
    frictionlab::app::recordings_exist(&a.recordings)?;
    let mut terminal = Terminal {
        command: "identify",
        stages: false,
    };
    let (recordings, rig) = (&a.recordings, &a.identify.condition.rig);
    let model = match a.identify.request()? {
        KindRequest::Driven(r) => {
            frictionlab::app::driven::identify(recordings, rig, &r, &a.out, &mut terminal)?
        }
        KindRequest::Belt(r) => id::identify(recordings, rig, &r, &a.out, &mut terminal)?,
        KindRequest::Tribometer(r) => {
            frictionlab::app::tribometer::identify(recordings, rig, &r, &a.out, &mut terminal)?
        }
    };
    print_model(&model, &a.out, a.identify.condition.json)
}

#[derive(clap::Args)]
pub struct FrictionMapArgs {
    /// A table of steady points (.csv with a header row, or .parquet):
    /// `speed_m_per_s` and `friction_n` (signed as the speed), optionally
    /// `stderr_n` and `normal_n`.
    table: PathBuf,
    /// Form of the positive branch, or auto (chosen by leaving out one
    /// point at a time) [default: auto].
    #[arg(long, value_enum, default_value = "auto")]
    positive: FormChoice,
    /// Form of the negative branch, or auto [default: auto].
    #[arg(long, value_enum, default_value = "auto")]
    negative: FormChoice,
    /// Fit the coefficient F/N (the table needs `normal_n`).
    #[arg(long)]
    coefficient: bool,
    /// The model file to write (models/NAME.json).
    #[arg(long)]
    out: PathBuf,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

pub fn friction_map(a: &FrictionMapArgs) -> Result<()> {
    frictionlab::app::recordings_exist(std::slice::from_ref(&a.table))?;
    let options = frictionlab::identify::IdentifyOptions {
        positive: a.positive,
        negative: a.negative,
        quantity: if a.coefficient {
            frictionlab::identify::Quantity::Coefficient
        } else {
            frictionlab::identify::Quantity::Force
        },
        ..Default::default()
    };
    let model = frictionlab::app::friction_map::friction_map(&a.table, &options, &a.out)?;
    print_model(&model, &a.out, a.json)
}
