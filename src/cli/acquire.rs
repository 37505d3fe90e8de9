//! `inspect`, `emulate` and `calibrate`: recordings in.

use std::path::PathBuf;

use frictionlab::acquire::emulate::{EmulateSpec, EmulatedLaw, SensorModel};
use frictionlab::app;
use frictionlab::model::rig::RigFile;
use frictionlab::{Error, Result};

use super::args::ReadArgs;
use super::{emit, with_progress};

#[derive(clap::Args)]
pub struct InspectArgs {
    /// A recording: .lvm, .tdms, .csv or .parquet.
    file: PathBuf,
    #[command(flatten)]
    read: ReadArgs,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn inspect(a: &InspectArgs) -> Result<()> {
    let report = with_progress(&a.file, |p| {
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
    /// Output: .lvm, .tdms, .csv or .parquet.
    #[arg(long)]
    out: PathBuf,
    /// Print a JSON summary.
    #[arg(long)]
    json: bool,
}

impl EmulateArgs {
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
    emit(&app::acquire::emulate(&a.spec()?, &a.out)?, a.json)
}

#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// A recording: .lvm, .tdms, .csv or .parquet.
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
    let report = with_progress(&a.recording, |p| {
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
