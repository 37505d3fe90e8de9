//! `filter design | order | apply`.

use std::path::PathBuf;

use clap::Subcommand;
use frictionlab::app::filter::{self as flt, ApplySpec, Derivative};
use frictionlab::condition::differentiate::Discretisation;
use frictionlab::condition::hampel::Hampel;
use frictionlab::condition::{Band, EllipticSpec, OrderSpec, PadLen};
use frictionlab::{Error, Result};

use super::args::padlen;
use super::emit;

#[derive(Subcommand)]
pub enum FilterCommand {
    /// Design a digital elliptic filter (as scipy.signal.ellip, output
    /// second-order sections).
    Design {
        #[command(flatten)]
        design: DesignArgs,
        /// Print JSON: {"sos", "gain", "zeros", "poles"}.
        #[arg(long)]
        json: bool,
    },
    /// The minimum elliptic order for passband/stopband edges (as
    /// scipy.signal.ellipord).
    Order {
        /// Passband edge(s), Hz: F or F1,F2.
        #[arg(long, value_delimiter = ',', required = true)]
        passband_hz: Vec<f64>,
        /// Stopband edge(s), Hz: F or F1,F2.
        #[arg(long, value_delimiter = ',', required = true)]
        stopband_hz: Vec<f64>,
        /// Maximum passband ripple, dB.
        #[arg(long)]
        ripple_db: f64,
        /// Minimum stopband attenuation, dB.
        #[arg(long)]
        attenuation_db: f64,
        /// Sample rate of the signal, Hz.
        #[arg(long)]
        sample_rate_hz: f64,
        /// Print JSON: {"order", "band", "natural_hz"}.
        #[arg(long)]
        json: bool,
    },
    /// Filter (and optionally despike and differentiate) one column of a
    /// CSV or Parquet table; the new columns are written beside the original.
    Apply(Box<ApplyArgs>),
}

/// The filter kinds (only elliptic).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Kind {
    Elliptic,
}

#[derive(clap::Args)]
pub struct DesignArgs {
    /// Filter kind.
    #[arg(long, value_enum, default_value = "elliptic")]
    kind: Kind,
    /// Order, 1 to 20.
    #[arg(long)]
    order: usize,
    /// Passband ripple, dB.
    #[arg(long)]
    ripple_db: f64,
    /// Stopband attenuation, dB.
    #[arg(long)]
    attenuation_db: f64,
    /// Edge frequency, Hz: F, or F1,F2 for band filters.
    #[arg(long, value_delimiter = ',', required = true)]
    cutoff_hz: Vec<f64>,
    /// Sample rate of the signal, Hz (filter apply: by default the rate of
    /// the table's time column, which a rate given must agree with).
    #[arg(long)]
    sample_rate_hz: Option<f64>,
    /// The band.
    #[arg(long, value_enum, default_value = "lowpass")]
    band: Band,
}

impl DesignArgs {
    /// The design at `sample_rate_hz` (NaN when not given: `filter apply`
    /// resolves it from the table).
    fn spec(&self) -> EllipticSpec {
        let Kind::Elliptic = self.kind;
        EllipticSpec {
            order: self.order,
            ripple_db: self.ripple_db,
            attenuation_db: self.attenuation_db,
            cutoff_hz: self.cutoff_hz.clone(),
            sample_rate_hz: self.sample_rate_hz.unwrap_or(f64::NAN),
            band: self.band,
        }
    }

    /// The design, with the sample rate required.
    fn required(&self) -> Result<EllipticSpec> {
        if self.sample_rate_hz.is_none() {
            return Err(Error::setting(
                "sample_rate_hz",
                "none",
                "the sample rate of the signal, Hz",
            ));
        }
        Ok(self.spec())
    }
}

/// How `filter apply` differentiates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum DerivativeArg {
    /// Zero-phase central differences.
    Central,
    /// The derivative with a first-order lag, s/(T·s + 1).
    Real,
}

#[derive(clap::Args)]
pub struct ApplyArgs {
    /// Input table (.csv with a header row, or .parquet).
    #[arg(long, value_name = "FILE")]
    input: PathBuf,
    /// The column to filter.
    #[arg(long)]
    column: String,
    #[command(flatten)]
    design: DesignArgs,
    /// Forward–backward (zero-phase) filtering as scipy.signal.sosfiltfilt;
    /// without it the filter runs causally (sosfilt).
    #[arg(long)]
    zero_phase: bool,
    /// Zero-phase padding: scipy (default), decay (long enough for the
    /// slowest pole) or a number of samples.
    #[arg(long, default_value = "scipy", value_parser = padlen)]
    padlen: PadLen,
    /// Scale the cascade to unit DC gain (an even-order elliptic low-pass
    /// otherwise sits at −ripple dB at DC).
    #[arg(long)]
    unit_dc_gain: bool,
    /// Hampel despiking before filtering: window length in samples (odd).
    #[arg(long)]
    despike_window: Option<usize>,
    /// Hampel threshold in robust standard deviations.
    #[arg(long, default_value_t = 4.0)]
    despike_threshold: f64,
    /// Differentiate the filtered column.
    #[arg(long, value_enum)]
    derivative: Option<DerivativeArg>,
    /// Time constant of the real differentiator, seconds.
    #[arg(long)]
    time_constant_s: Option<f64>,
    /// Discretisation of the real differentiator.
    #[arg(long, value_enum, default_value = "bilinear")]
    discretisation: Discretisation,
    /// Output table (.csv or .parquet): the input's columns plus the new ones.
    #[arg(long, value_name = "FILE")]
    output: PathBuf,
    /// Print a JSON summary.
    #[arg(long)]
    json: bool,
}

impl ApplyArgs {
    fn spec(&self) -> Result<ApplySpec> {
        let derivative = match self.derivative {
            None => {
                if let Some(t) = self.time_constant_s {
                    return Err(Error::setting(
                        "time_constant_s",
                        t,
                        "no time constant without --derivative real",
                    ));
                }
                None
            }
            Some(DerivativeArg::Central) => Some(Derivative::Central),
            Some(DerivativeArg::Real) => {
                let time_constant_s = self.time_constant_s.ok_or_else(|| {
                    Error::setting(
                        "time_constant_s",
                        "none",
                        "a time constant for --derivative real",
                    )
                })?;
                Some(Derivative::Real {
                    time_constant_s,
                    method: self.discretisation,
                })
            }
        };
        let despike = self
            .despike_window
            .map(|w| Hampel::new(w, self.despike_threshold))
            .transpose()
            .map_err(frictionlab::condition::ConditionError::from)?;
        Ok(ApplySpec {
            input: self.input.clone(),
            column: self.column.clone(),
            filter: self.design.spec(),
            sample_rate_hz: self.design.sample_rate_hz,
            zero_phase: self.zero_phase,
            padlen: self.padlen,
            unit_dc_gain: self.unit_dc_gain,
            despike,
            derivative,
            output: self.output.clone(),
        })
    }
}

pub fn filter(command: FilterCommand) -> Result<()> {
    match command {
        FilterCommand::Design { design, json } => emit(&flt::design(&design.required()?)?, json),
        FilterCommand::Order {
            passband_hz,
            stopband_hz,
            ripple_db,
            attenuation_db,
            sample_rate_hz,
            json,
        } => {
            let spec = OrderSpec {
                passband_hz,
                stopband_hz,
                ripple_db,
                attenuation_db,
                sample_rate_hz,
            };
            emit(&flt::order(&spec)?, json)
        }
        FilterCommand::Apply(a) => {
            let spec = a.spec()?;
            frictionlab::app::check_table_path(&spec.output)?;
            emit(&flt::apply(&spec)?, a.json)
        }
    }
}
