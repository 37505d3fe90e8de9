//! `inspect`, `emulate` and `calibrate`: recordings in.

use std::path::PathBuf;

use frictionlab::acquire::emulate::{EmulateSpec, EmulatedLaw, SensorModel};
use frictionlab::app;
use frictionlab::driven::emulate::DrivenEmulateSpec;
use frictionlab::model::form::DRIVEN_DEFAULT;
use frictionlab::model::laws::{Asymmetric, Branch};
use frictionlab::model::rig::RigFile;
use frictionlab::{Error, Result};

use super::args::ReadArgs;
use super::{emit, with_progress};

#[derive(clap::Args)]
pub struct InspectArgs {
    /// A recording: .lvm, .tdms, .csv, .parquet or .mat (MATLAB level 5).
    file: PathBuf,
    #[command(flatten)]
    read: ReadArgs,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn inspect(a: &InspectArgs) -> Result<()> {
    let report = with_progress(&a.file, "summarising the channels", |p| {
        app::acquire::inspect(&a.file, &a.read.options(), p)
    })?;
    emit(&report, a.json)
}

/// The friction law of the virtual rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum EmulatedLawArg {
    /// The paper's identified T+/T− branches.
    Measured,
    /// μ1 of Eq. 3.
    Mu1,
    /// μ2 of Eq. 4.
    Mu2,
    /// A constant kinetic coefficient.
    Coulomb,
}

/// `NAME=VALUE` with NAME one of the coefficient laws' parameters.
fn law_parameter(text: &str) -> std::result::Result<(String, f64), String> {
    let (name, value) = text
        .split_once('=')
        .ok_or_else(|| format!("{text}: expected NAME=VALUE"))?;
    let name = name.trim();
    if !["gamma1", "gamma2", "mud"].contains(&name) {
        return Err(format!("{name}: expected gamma1, gamma2 or mud"));
    }
    let value: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("{text}: `{value}` is not a number"))?;
    Ok((name.to_string(), value))
}

#[derive(clap::Args)]
pub struct EmulateArgs {
    /// The rig description (rig.toml).
    #[arg(long)]
    rig: PathBuf,
    /// Friction law.
    #[arg(long, value_enum, default_value = "measured")]
    law: EmulatedLawArg,
    /// Law parameter for mu1/mu2 (gamma1, gamma2, mud), NAME=VALUE.
    #[arg(long = "param", value_name = "NAME=VALUE", value_parser = law_parameter)]
    params: Vec<(String, f64)>,
    /// Recorded duration, seconds.
    #[arg(long)]
    duration: f64,
    /// Sample rate of the emulated recording, Hz.
    #[arg(long)]
    sample_rate_hz: f64,
    /// Seed of the noise generator.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulated before recording starts, seconds.
    #[arg(long, default_value_t = 0.0)]
    settle: f64,
    /// Recorded at rest before the belt starts, seconds (for --tare).
    #[arg(long, default_value_t = 0.0)]
    rest: f64,
    /// Override the rig's belt speed, m/s (signed).
    #[arg(long, allow_negative_numbers = true)]
    belt_speed_m_per_s: Option<f64>,
    /// White noise, V rms.
    #[arg(long, default_value = "1e-3")]
    noise_volts: f64,
    /// Mains hum amplitude, V.
    #[arg(long, default_value = "5e-4")]
    hum_volts: f64,
    /// Mains hum frequency, Hz.
    #[arg(long, default_value_t = 50.0)]
    hum_hz: f64,
    /// Sensor drift, V/s.
    #[arg(long, default_value = "2e-5", allow_negative_numbers = true)]
    drift_volts_per_s: f64,
    /// ADC resolution in bits (0: no quantisation).
    #[arg(long, default_value_t = 16)]
    adc_bits: u32,
    /// Impulsive noise: the fraction of samples hit by a spike (0 to 0.1).
    #[arg(long, default_value_t = 0.0)]
    spike_fraction: f64,
    /// Largest spike amplitude, V (each of random sign, half to all of it).
    #[arg(long, default_value_t = 0.0)]
    spike_volts: f64,
    /// Relative spread of the static limit between sticks (0 to 0.5; the
    /// standard deviation of a factor of mean 1 drawn at each stick onset):
    /// events of many sizes.
    #[arg(long, default_value_t = 0.0)]
    static_spread: f64,
    /// ADC input range, V: LO,HI.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "-10,10",
        allow_negative_numbers = true
    )]
    adc_range_volts: Vec<f64>,
    #[command(flatten)]
    driven: DrivenTwinArgs,
    /// Output: .lvm, .tdms, .csv or .parquet.
    #[arg(long)]
    out: PathBuf,
    /// Print a JSON summary.
    #[arg(long)]
    json: bool,
}

/// The driven twin's truth and sensors (a rig file with kind = "driven";
/// the volts-level sensor flags above are for belt rigs).
#[derive(clap::Args)]
#[command(next_help_heading = "Driven rigs (kind = \"driven\")")]
pub struct DrivenTwinArgs {
    /// True moving mass, kg [default: the rig file's, else 95].
    #[arg(long)]
    mass_kg: Option<f64>,
    /// True Coulomb level of the positive branch (v_rel > 0), N [default: 25].
    #[arg(long)]
    coulomb_n: Option<f64>,
    /// True viscous coefficient of the positive branch, N·s/m [default: 150].
    #[arg(long)]
    viscous_n_s_per_m: Option<f64>,
    /// Coulomb level of the negative branch (its magnitude), N [default: as the positive].
    #[arg(long)]
    negative_coulomb_n: Option<f64>,
    /// Viscous coefficient of the negative branch (its magnitude), N·s/m [default: as the positive].
    #[arg(long)]
    negative_viscous_n_s_per_m: Option<f64>,
    /// True constant force on the body (m·a = F + offset + T), N [default: 3].
    #[arg(long, allow_negative_numbers = true)]
    offset_n: Option<f64>,
    /// Position sensor noise, m rms [default: 1e-6].
    #[arg(long)]
    position_noise_m: Option<f64>,
    /// Force sensor noise, N rms [default: 0.5].
    #[arg(long)]
    force_noise_n: Option<f64>,
    /// The reference's slowest and fastest speeds, m/s: LO,HI [default: 0.002,0.2].
    #[arg(long, value_delimiter = ',')]
    speeds_m_per_s: Option<Vec<f64>>,
}

impl DrivenTwinArgs {
    fn given(&self) -> bool {
        self.mass_kg.is_some()
            || self.coulomb_n.is_some()
            || self.viscous_n_s_per_m.is_some()
            || self.negative_coulomb_n.is_some()
            || self.negative_viscous_n_s_per_m.is_some()
            || self.offset_n.is_some()
            || self.position_noise_m.is_some()
            || self.force_noise_n.is_some()
            || self.speeds_m_per_s.is_some()
    }
}

impl EmulateArgs {
    fn driven_spec(&self) -> Result<DrivenEmulateSpec> {
        if !self.params.is_empty() || self.static_spread != 0.0 || self.spike_fraction != 0.0 {
            return Err(Error::setting(
                "param",
                "--param, --static-spread or --spike-fraction",
                "flags of belt rigs only: the rig file is a driven rig (its twin's law is set \
                 by --coulomb-n, --viscous-n-s-per-m, --offset-n, …)",
            ));
        }
        let file = frictionlab::driven::DrivenRigFile::read(&self.rig)?;
        let mut spec = DrivenEmulateSpec::new(file, self.rig.clone());
        let d = &self.driven;
        if let Some(m) = d.mass_kg {
            spec.mass_kg = m;
        }
        let now = &spec.law.positive;
        let (tc, cv) = match (now.form() == DRIVEN_DEFAULT, now.get("tc"), now.get("cv")) {
            (true, Some(tc), Some(cv)) => (tc, cv),
            _ => (25.0, 150.0),
        };
        let tc = d.coulomb_n.unwrap_or(tc);
        let cv = d.viscous_n_s_per_m.unwrap_or(cv);
        spec.law = Asymmetric::new(
            Branch::new(DRIVEN_DEFAULT, &[tc, cv]),
            Branch::new(
                DRIVEN_DEFAULT,
                &[
                    -d.negative_coulomb_n.unwrap_or(tc),
                    -d.negative_viscous_n_s_per_m.unwrap_or(cv),
                ],
            ),
        );
        if let Some(o) = d.offset_n {
            spec.offset_n = o;
        }
        if let Some(v) = d.position_noise_m {
            spec.position_noise_m = v;
        }
        if let Some(v) = d.force_noise_n {
            spec.force_noise_n = v;
        }
        if let Some(v) = &d.speeds_m_per_s {
            let [lo, hi] = v[..] else {
                return Err(Error::setting("speeds_m_per_s", format!("{v:?}"), "LO,HI"));
            };
            spec.speeds_m_per_s = [lo, hi];
        }
        if let Some(v) = self.belt_speed_m_per_s {
            spec.guide_speed_m_per_s = v;
        }
        spec.duration_s = self.duration;
        spec.sample_rate_hz = self.sample_rate_hz;
        spec.rest_s = self.rest;
        spec.seed = self.seed;
        Ok(spec)
    }

    fn spec(&self) -> Result<EmulateSpec> {
        let rig = RigFile::read(&self.rig)?;
        let law = match self.law {
            EmulatedLawArg::Measured => {
                if !self.params.is_empty() {
                    return Err(Error::setting(
                        "param",
                        "a law parameter with the measured law",
                        "--param only with --law mu1|mu2|coulomb",
                    ));
                }
                EmulatedLaw::paper()
            }
            other => {
                let (mut gamma1, mut gamma2, mut mud) = (0.0, 0.0, 0.0);
                for (name, value) in &self.params {
                    match name.as_str() {
                        "gamma1" => gamma1 = *value,
                        "gamma2" => gamma2 = *value,
                        _ => mud = *value,
                    }
                }
                let law = match other {
                    EmulatedLawArg::Mu1 => "mu1",
                    EmulatedLawArg::Mu2 => "mu2",
                    _ => "coulomb",
                };
                EmulatedLaw::Coefficient {
                    law: law.to_string(),
                    gamma1,
                    gamma2,
                    mud,
                }
            }
        };
        let [lo, hi] = self.adc_range_volts[..] else {
            return Err(Error::setting(
                "adc_range_volts",
                format!("{:?}", self.adc_range_volts),
                "LO,HI",
            ));
        };
        Ok(EmulateSpec {
            rig,
            rig_path: self.rig.clone(),
            law,
            duration_s: self.duration,
            sample_rate_hz: self.sample_rate_hz,
            settle_s: self.settle,
            rest_s: self.rest,
            seed: self.seed,
            sensor: SensorModel {
                noise_volts: self.noise_volts,
                hum_volts: self.hum_volts,
                hum_hz: self.hum_hz,
                drift_volts_per_s: self.drift_volts_per_s,
                adc_bits: (self.adc_bits > 0).then_some(self.adc_bits),
                adc_range_volts: [lo, hi],
                spike_fraction: self.spike_fraction,
                spike_volts: self.spike_volts,
            },
            belt_speed_m_per_s: self.belt_speed_m_per_s,
            static_spread: self.static_spread,
        })
    }
}

pub fn emulate(a: &EmulateArgs) -> Result<()> {
    if frictionlab::driven::is_driven(&a.rig)? {
        return emit(&app::driven::emulate(&a.driven_spec()?, &a.out)?, a.json);
    }
    if a.driven.given() {
        return Err(Error::setting(
            "mass_kg",
            "a driven twin's flag (--mass-kg, --coulomb-n, …)",
            "a rig file with kind = \"driven\" for these flags",
        ));
    }
    emit(&app::acquire::emulate(&a.spec()?, &a.out)?, a.json)
}

#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// A recording: .lvm, .tdms, .csv, .parquet or .mat (MATLAB level 5).
    recording: PathBuf,
    /// The rig description (rig.toml): its channels calibrate the recording.
    #[arg(long)]
    rig: PathBuf,
    /// Take the offsets from the mean of the first SECONDS (the rig at
    /// rest) instead of the rig file's offset_volts.
    #[arg(long, value_name = "SECONDS")]
    tare: Option<f64>,
    #[command(flatten)]
    read: ReadArgs,
    /// Output table (.csv or .parquet).
    #[arg(long)]
    out: PathBuf,
    /// Print a JSON summary.
    #[arg(long)]
    json: bool,
}

pub fn calibrate(a: &CalibrateArgs) -> Result<()> {
    frictionlab::app::recordings_exist(std::slice::from_ref(&a.recording))?;
    let report = with_progress(&a.recording, "calibrating", |p| {
        app::acquire::calibrate(&a.recording, &a.rig, a.tare, &a.read.options(), &a.out, p)
    })?;
    emit(&report, a.json)?;
    if !a.json {
        for w in report.warnings() {
            eprintln!("warning: {w}");
        }
    }
    Ok(())
}
