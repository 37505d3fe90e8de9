//! `filter design | order | apply` (elliptic, or `--kind tv`).

use std::path::PathBuf;

use clap::Subcommand;
use frictionlab::app::filter::{
    self as flt, ApplySpec, Derivative, EllipticApply, Method, MotionSpec, TvApply,
};
use frictionlab::condition::differentiate::Discretisation;
use frictionlab::condition::hampel::Hampel;
use frictionlab::condition::tv::TvSettings;
use frictionlab::condition::{Band, EllipticSpec, OrderSpec, PadLen};
use frictionlab::identify::motions::{SpringSlider, Thresholds};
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
    /// CSV or Parquet table, or denoise it by total variation (--kind tv,
    /// with the slider's motions); the new columns are written beside the
    /// original.
    Apply(Box<ApplyArgs>),
}

/// The filter kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Kind {
    /// An elliptic (Cauer) filter.
    Elliptic,
    /// Total-variation denoising into straight pieces (`filter apply`
    /// only; docs/denoise.md).
    Tv,
}

#[derive(clap::Args)]
pub struct DesignArgs {
    /// Filter kind.
    #[arg(long, value_enum, default_value = "elliptic")]
    kind: Kind,
    /// Order, 1 to 20 (elliptic).
    #[arg(long)]
    order: Option<usize>,
    /// Passband ripple, dB (elliptic).
    #[arg(long)]
    ripple_db: Option<f64>,
    /// Stopband attenuation, dB (elliptic).
    #[arg(long)]
    attenuation_db: Option<f64>,
    /// Edge frequency, Hz: F, or F1,F2 for band filters (elliptic).
    #[arg(long, value_delimiter = ',')]
    cutoff_hz: Vec<f64>,
    /// Sample rate of the signal, Hz (filter apply: by default the rate of
    /// the table's time column, which a rate given must agree with).
    #[arg(long)]
    sample_rate_hz: Option<f64>,
    /// The band (elliptic) [default: lowpass].
    #[arg(long, value_enum)]
    band: Option<Band>,
}

impl DesignArgs {
    /// The elliptic design at `sample_rate_hz` (NaN when not given:
    /// `filter apply` resolves it from the table); every elliptic setting
    /// is required.
    fn spec(&self) -> Result<EllipticSpec> {
        if self.kind != Kind::Elliptic {
            return Err(Error::setting(
                "kind",
                "tv",
                "elliptic: total variation has no design (filter apply --kind tv)",
            ));
        }
        let need = |setting, expected: &str| Error::setting(setting, "none", expected);
        if self.cutoff_hz.is_empty() {
            return Err(need("cutoff_hz", "the edge frequency, Hz: F or F1,F2"));
        }
        Ok(EllipticSpec {
            order: self
                .order
                .ok_or_else(|| need("order", "the filter order, 1 to 20"))?,
            ripple_db: self
                .ripple_db
                .ok_or_else(|| need("ripple_db", "the passband ripple, dB"))?,
            attenuation_db: self
                .attenuation_db
                .ok_or_else(|| need("attenuation_db", "the stopband attenuation, dB"))?,
            cutoff_hz: self.cutoff_hz.clone(),
            sample_rate_hz: self.sample_rate_hz.unwrap_or(f64::NAN),
            band: self.band.unwrap_or(Band::Lowpass),
        })
    }

    /// The design, with the sample rate required.
    fn required(&self) -> Result<EllipticSpec> {
        let spec = self.spec()?;
        if self.sample_rate_hz.is_none() {
            return Err(Error::setting(
                "sample_rate_hz",
                "none",
                "the sample rate of the signal, Hz",
            ));
        }
        Ok(spec)
    }

    /// The elliptic settings given (refused with `--kind tv`).
    fn elliptic_given(&self) -> Option<(&'static str, String)> {
        let given = [
            ("order", self.order.map(|v| v.to_string())),
            ("ripple_db", self.ripple_db.map(|v| v.to_string())),
            ("attenuation_db", self.attenuation_db.map(|v| v.to_string())),
            (
                "cutoff_hz",
                (!self.cutoff_hz.is_empty()).then(|| format!("{:?}", self.cutoff_hz)),
            ),
            ("band", self.band.map(|b| b.as_str().to_string())),
        ];
        given.into_iter().find_map(|(s, v)| v.map(|v| (s, v)))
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
    /// without it the filter runs causally (sosfilt) (elliptic).
    #[arg(long)]
    zero_phase: bool,
    /// Zero-phase padding: scipy, decay (long enough for the slowest pole)
    /// or a number of samples (elliptic) [default: scipy].
    #[arg(long, value_parser = padlen)]
    padlen: Option<PadLen>,
    /// Scale the cascade to unit DC gain (an even-order elliptic low-pass
    /// otherwise sits at −ripple dB at DC).
    #[arg(long)]
    unit_dc_gain: bool,
    /// Hampel despiking before filtering: window length in samples (odd)
    /// (elliptic).
    #[arg(long)]
    despike_window: Option<usize>,
    /// Hampel threshold in robust standard deviations [default: 4].
    #[arg(long)]
    despike_threshold: Option<f64>,
    /// Differentiate the filtered column (elliptic).
    #[arg(long, value_enum)]
    derivative: Option<DerivativeArg>,
    /// Time constant of the real differentiator, seconds.
    #[arg(long)]
    time_constant_s: Option<f64>,
    /// Discretisation of the real differentiator [default: bilinear].
    #[arg(long, value_enum)]
    discretisation: Option<Discretisation>,
    #[command(flatten)]
    tv: TvArgs,
    /// Output table (.csv or .parquet): the input's columns plus the new ones.
    #[arg(long, value_name = "FILE")]
    output: PathBuf,
    /// Print a JSON summary.
    #[arg(long)]
    json: bool,
}

/// `filter apply --kind tv`: the denoiser and the slider's motions.
#[derive(clap::Args)]
struct TvArgs {
    /// Total variation: λ ≥ 0, in the column's units (docs/denoise.md
    /// says how to choose it).
    #[arg(long)]
    lambda: Option<f64>,
    /// Total variation: stop at this duality gap relative to the objective
    /// [default: 1e-9].
    #[arg(long)]
    gap_tolerance: Option<f64>,
    /// Total variation: iterations allowed [default: 100].
    #[arg(long)]
    max_iters: Option<usize>,
    /// Motions: the speed V of the spring's far end, m/s (asks for the
    /// slider's motions, v = V − (1/k)·dF/dt).
    #[arg(long)]
    motions_speed_m_per_s: Option<f64>,
    /// Motions: the spring's stiffness k, N/m.
    #[arg(long)]
    motions_stiffness_n_per_m: Option<f64>,
    /// Motions: newtons per unit of the column (m·g for a force over the
    /// slider's weight) [default: 1].
    #[arg(long)]
    force_scale_n: Option<f64>,
    /// Motions: the velocity's noise threshold, m/s [default: 40e-6].
    #[arg(long)]
    noise_m_per_s: Option<f64>,
    /// Motions: the event threshold a motion must reach, m/s [default:
    /// 400e-6].
    #[arg(long)]
    event_m_per_s: Option<f64>,
}

impl TvArgs {
    /// The total-variation settings given (refused with `--kind elliptic`).
    fn given(&self) -> Option<(&'static str, String)> {
        let f = |v: Option<f64>| v.map(|v| v.to_string());
        let given = [
            ("lambda", f(self.lambda)),
            ("gap_tolerance", f(self.gap_tolerance)),
            ("max_iters", self.max_iters.map(|v| v.to_string())),
            ("motions_speed_m_per_s", f(self.motions_speed_m_per_s)),
            (
                "motions_stiffness_n_per_m",
                f(self.motions_stiffness_n_per_m),
            ),
            ("force_scale_n", f(self.force_scale_n)),
            ("noise_m_per_s", f(self.noise_m_per_s)),
            ("event_m_per_s", f(self.event_m_per_s)),
        ];
        given.into_iter().find_map(|(s, v)| v.map(|v| (s, v)))
    }

    fn spec(&self, sample_rate_hz: Option<f64>) -> Result<TvApply> {
        let lambda = self
            .lambda
            .ok_or_else(|| Error::setting("lambda", "none", "λ for --kind tv (docs/denoise.md)"))?;
        let defaults = TvSettings::new(lambda);
        let settings = TvSettings {
            lambda,
            gap_tolerance: self.gap_tolerance.unwrap_or(defaults.gap_tolerance),
            max_iters: self.max_iters.unwrap_or(defaults.max_iters),
        };
        let motions = match (self.motions_speed_m_per_s, self.motions_stiffness_n_per_m) {
            (Some(v), Some(k)) => {
                let published = Thresholds::default();
                Some(MotionSpec {
                    rig: SpringSlider {
                        stiffness_n_per_m: k,
                        puller_speed_m_per_s: v,
                        force_scale_n: self.force_scale_n.unwrap_or(1.0),
                    },
                    thresholds: Thresholds {
                        noise_m_per_s: self.noise_m_per_s.unwrap_or(published.noise_m_per_s),
                        event_m_per_s: self.event_m_per_s.unwrap_or(published.event_m_per_s),
                    },
                })
            }
            (None, None) => {
                let only = [
                    ("force_scale_n", self.force_scale_n),
                    ("noise_m_per_s", self.noise_m_per_s),
                    ("event_m_per_s", self.event_m_per_s),
                ];
                if let Some((s, Some(v))) = only.into_iter().find(|(_, v)| v.is_some()) {
                    return Err(Error::setting(s, v, "motions asked for: --motions-speed-m-per-s and --motions-stiffness-n-per-m"));
                }
                None
            }
            (Some(_), None) => {
                return Err(Error::setting(
                    "motions_stiffness_n_per_m",
                    "none",
                    "the spring's stiffness, N/m, with --motions-speed-m-per-s",
                ));
            }
            (None, Some(_)) => {
                return Err(Error::setting(
                    "motions_speed_m_per_s",
                    "none",
                    "the puller's speed, m/s, with --motions-stiffness-n-per-m",
                ));
            }
        };
        Ok(TvApply {
            settings,
            motions,
            sample_rate_hz,
        })
    }
}

impl ApplyArgs {
    /// The elliptic-only flags given (refused with `--kind tv`).
    fn elliptic_given(&self) -> Option<(&'static str, String)> {
        if let Some(g) = self.design.elliptic_given() {
            return Some(g);
        }
        let flag = |on: bool| on.then(|| "given".to_string());
        let given = [
            ("zero_phase", flag(self.zero_phase)),
            ("padlen", self.padlen.map(|p| format!("{p:?}"))),
            ("unit_dc_gain", flag(self.unit_dc_gain)),
            ("despike_window", self.despike_window.map(|v| v.to_string())),
            (
                "despike_threshold",
                self.despike_threshold.map(|v| v.to_string()),
            ),
            (
                "derivative",
                self.derivative.map(|d| format!("{d:?}").to_lowercase()),
            ),
            (
                "time_constant_s",
                self.time_constant_s.map(|v| v.to_string()),
            ),
            (
                "discretisation",
                self.discretisation.map(|d| format!("{d:?}").to_lowercase()),
            ),
        ];
        given.into_iter().find_map(|(s, v)| v.map(|v| (s, v)))
    }

    fn spec(&self) -> Result<ApplySpec> {
        let method = match self.design.kind {
            Kind::Elliptic => {
                if let Some((setting, value)) = self.tv.given() {
                    return Err(Error::setting(setting, value, "no total-variation or motion settings with --kind elliptic (use --kind tv)"));
                }
                Method::Elliptic(self.elliptic()?)
            }
            Kind::Tv => {
                if let Some((setting, value)) = self.elliptic_given() {
                    return Err(Error::setting(
                        setting,
                        value,
                        "no elliptic-filter settings with --kind tv",
                    ));
                }
                Method::TotalVariation(self.tv.spec(self.design.sample_rate_hz)?)
            }
        };
        Ok(ApplySpec {
            input: self.input.clone(),
            column: self.column.clone(),
            method,
            output: self.output.clone(),
        })
    }

    fn elliptic(&self) -> Result<EllipticApply> {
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
                    method: self.discretisation.unwrap_or(Discretisation::Bilinear),
                })
            }
        };
        let despike = self
            .despike_window
            .map(|w| Hampel::new(w, self.despike_threshold.unwrap_or(4.0)))
            .transpose()
            .map_err(frictionlab::condition::ConditionError::from)?;
        Ok(EllipticApply {
            filter: self.design.spec()?,
            sample_rate_hz: self.design.sample_rate_hz,
            zero_phase: self.zero_phase,
            padlen: self.padlen.unwrap_or(PadLen::Scipy),
            unit_dc_gain: self.unit_dc_gain,
            despike,
            derivative,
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
