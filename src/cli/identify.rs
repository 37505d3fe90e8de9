//! `ingest`, `fit` and `identify`: recordings to a friction model.

use std::path::PathBuf;

use frictionlab::app::driven::DrivenRequest;
use frictionlab::app::identify::{self as id, IdentifyRequest};
use frictionlab::app::print::ModelSummary;
use frictionlab::driven::DrivenSettings;
use frictionlab::identify::{FormChoice, IdentifyOptions, Quantity};
use frictionlab::model::Form;
use frictionlab::{Error, Result};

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
                positive: self.positive.unwrap_or(FormChoice::Form(Form::Linear)),
                negative: self
                    .negative
                    .unwrap_or(FormChoice::Form(Form::DoubleExponential)),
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

    /// Whether the rig file is a driven rig's; belt-rig-only flags are
    /// refused with one.
    fn driven(&self) -> Result<bool> {
        let driven = frictionlab::driven::is_driven(&self.rig)?;
        if !driven && (self.identify_mass || self.symmetric) {
            return Err(Error::setting(
                "identify_mass",
                "--identify-mass or --symmetric",
                "a rig file with kind = \"driven\" for these flags",
            ));
        }
        if driven {
            let refuse = |name: &'static str, given: bool| {
                if given {
                    Err(Error::setting(
                        name,
                        "given",
                        "nothing on a driven rig (a flag of belt rigs' stick-slip identification)",
                    ))
                } else {
                    Ok(())
                }
            };
            refuse(
                "method",
                self.method != frictionlab::identify::Method::default(),
            )?;
            refuse("guard_samples", self.guard_samples.is_some())?;
            refuse(
                "stick_threshold_m_per_s",
                self.stick_threshold_m_per_s.is_some(),
            )?;
        }
        Ok(driven)
    }

    /// The request of a driven rig.
    fn driven_request(&self) -> Result<DrivenRequest> {
        let form = |choice: Option<FormChoice>, which: &'static str| match choice {
            None => Ok(Form::CoulombViscous),
            Some(FormChoice::Form(f)) => Ok(f),
            Some(FormChoice::Auto) => Err(Error::setting(
                which,
                "auto",
                "a form on a driven rig (coulomb-viscous, linear, stribeck, …): auto chooses by \
                 stick-slip cycle, which a driven recording does not have",
            )),
        };
        let cutoff_hz = match self.cutoff_hz {
            None => None,
            Some(frictionlab::model::rig::Auto::Value(c)) => Some(c),
            Some(frictionlab::model::rig::Auto::Auto) => {
                return Err(Error::setting(
                    "cutoff_hz",
                    "auto",
                    "a cutoff in Hz on a driven rig (default: the rig file's, else a 25th of \
                     the sample rate)",
                ))
            }
        };
        Ok(DrivenRequest {
            settings: DrivenSettings {
                identify_mass: self.identify_mass,
                symmetric: self.symmetric,
                positive: form(self.positive, "positive")?,
                negative: form(self.negative, "negative")?,
                quantity: if self.coefficient {
                    Quantity::Coefficient
                } else {
                    Quantity::Force
                },
                cutoff_hz,
                ..DrivenSettings::default()
            },
            tare_s: self.tare,
            guide_speeds_m_per_s: self.belt_speeds.clone(),
            read: self.read.options(),
        })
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
    if a.identify.driven()? {
        let request = a.identify.driven_request()?;
        let report = with_progress(&a.recording, |p| {
            frictionlab::app::driven::ingest(&a.recording, &a.identify.rig, &request, &a.out, p)
        })?;
        return emit(&report, a.identify.json);
    }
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
    if a.identify.driven()? {
        return Err(Error::setting(
            "rig",
            a.identify.rig.display(),
            "a belt rig: `fit` fits a belt rig's states table; a driven rig's recordings are \
             fitted by `identify`",
        ));
    }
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
    if a.identify.driven()? {
        let request = a.identify.driven_request()?;
        let model = frictionlab::app::driven::identify(
            &a.recordings,
            &a.identify.rig,
            &request,
            &a.out,
            &mut terminal,
        )?;
        return print_model(&model, &a.out, a.identify.json);
    }
    let model = id::identify(
        &a.recordings,
        &a.identify.rig,
        &a.identify.request(),
        &a.out,
        &mut terminal,
    )?;
    print_model(&model, &a.out, a.identify.json)
}
