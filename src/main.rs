//! The `frictionlab` command line: parses arguments, calls one library
//! function per subcommand, prints, and maps errors to exit codes.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use frictionlab::app::{self, Outputs, SimulateSpec};

#[derive(Parser)]
#[command(
    name = "frictionlab",
    version,
    about = "Friction rigs: recordings to friction models, checked by exact stick-slip simulation"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate the nondimensional friction-pair model (MODEL.md) with exact
    /// stick/slip event location.
    Simulate(Box<SimulateArgs>),
    /// Print the nondimensional parameters and scales of a physical rig.
    Params {
        /// The rig description (`rig.toml`).
        #[arg(long)]
        rig: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// What a recording holds: format, segments, and per channel its name,
    /// unit, samples, rate, first value, min and max.
    Inspect {
        /// A recording: .lvm, .tdms, .csv or .parquet.
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// The virtual rig: simulate the physical rig of a rig.toml and write
    /// what its sensors would record (noise, hum, drift, ADC), with the truth
    /// beside it (FILE.truth.json).
    Emulate(Box<EmulateArgs>),
    /// Calibrate a recording: volts to metres and radians (t, x, phi, y).
    Calibrate {
        /// A recording: .lvm, .tdms, .csv or .parquet.
        recording: PathBuf,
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
    },
    /// Condition a recording and back-solve the friction and normal forces:
    /// writes t,x,v,a,y,vy,ay,friction,normal,v_rel,phase.
    Ingest {
        /// A recording: .lvm, .tdms, .csv or .parquet.
        recording: PathBuf,
        #[command(flatten)]
        identify: IdentifyArgs,
        /// Output table (.csv or .parquet).
        #[arg(long)]
        out: PathBuf,
    },
    /// Fit the friction branches to a states table written by `ingest`.
    Fit {
        /// The states table (.csv or .parquet).
        states: PathBuf,
        #[command(flatten)]
        identify: IdentifyArgs,
        /// The model file to write (models/NAME.json).
        #[arg(long)]
        out: PathBuf,
    },
    /// Ingest and fit in one go: one or more recordings of one rig (for
    /// example at several belt speeds) into one friction model.
    Identify {
        /// Recordings: .lvm, .tdms, .csv or .parquet.
        #[arg(required = true)]
        recordings: Vec<PathBuf>,
        #[command(flatten)]
        identify: IdentifyArgs,
        /// The model file to write (models/NAME.json).
        #[arg(long)]
        out: PathBuf,
    },
    /// Elliptic (Cauer) filters: design, minimum order, and applying one to
    /// a column of a table.
    #[command(subcommand)]
    Filter(FilterCommand),
    /// Simulate a fitted model on the rig from a recording's measured state
    /// and compare: metrics.json, overlay.csv, figures (SVG, PNG) and a
    /// self-contained report.html in the output directory.
    Compare(Box<CompareArgs>),
    /// Poincaré section of the model's flow: the crossings of a section
    /// (Eq. 5 maxima, or a hyperplane), each landed with Hénon's method.
    Poincare(Box<PoincareArgs>),
    /// Bifurcation diagram: sweep a parameter and record each value's
    /// Poincaré points (restart: in parallel; continue: following the
    /// attractor).
    Bifurcation(Box<BifurcationArgs>),
    /// Lyapunov spectrum: variational equations with saltation matrices at
    /// every event and QR re-orthonormalisation.
    Lyapunov(Box<LyapunovArgs>),
    /// The seed's Sec. 3 figures (fig2 … fig12) and Table 1 from their
    /// captions' parameters: data (CSV), SVG and PNG, Table 1 also as
    /// Markdown with the paper's values beside ours.
    Reproduce {
        /// fig2 … fig12, table1, or all.
        #[arg(required = true)]
        targets: Vec<String>,
        #[arg(long, default_value = "reproduce")]
        out_dir: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Two-parameter map of the largest Lyapunov exponent or the period,
    /// every cell from --x0, in parallel.
    Map(Box<MapArgs>),
    /// Sharded sweeps: join parts, or write Slurm batch scripts.
    #[command(subcommand)]
    Sweep(SweepCommand),
    /// The main job: identify one model from the recordings, compare it
    /// with each and write the reports. With no recordings, processes the
    /// shipped ones as recordings/run.toml describes.
    Run(Box<RunArgs>),
}

#[derive(clap::Args)]
struct CompareArgs {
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
    #[arg(long, default_value_t = 1e-9)]
    rtol: f64,
    #[arg(long, default_value_t = 1e-12)]
    atol: f64,
    #[command(flatten)]
    read: ReadArgs,
    /// Print the metrics as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct RunArgs {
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
    /// Print what was written as JSON.
    #[arg(long)]
    json: bool,
}

/// Settings of ingest, fit and identify.
#[derive(clap::Args)]
struct IdentifyArgs {
    /// The rig description (rig.toml).
    #[arg(long)]
    rig: PathBuf,
    /// Take sensor offsets from the first SECONDS (rig at rest).
    #[arg(long, value_name = "SECONDS")]
    tare: Option<f64>,
    /// Form of the positive branch: linear, double-exponential,
    /// negative-slope, stribeck or coulomb-viscous.
    #[arg(long, default_value = "linear")]
    positive: String,
    /// Form of the negative branch.
    #[arg(long, default_value = "double-exponential")]
    negative: String,
    /// Fit the normalised coefficient F/N instead of the force.
    #[arg(long)]
    coefficient: bool,
    /// Slip samples skipped next to each stick/slip boundary (default: half
    /// a period of the filter cutoff).
    #[arg(long)]
    guard_samples: Option<usize>,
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
    fn settings(&self) -> app::identify::IdentifySettings {
        app::identify::IdentifySettings {
            tare_s: self.tare,
            positive: self.positive.clone(),
            negative: self.negative.clone(),
            normalise: self.coefficient,
            guard_samples: self.guard_samples,
            stick_threshold_m_per_s: self.stick_threshold_m_per_s,
            belt_speeds_m_per_s: self.belt_speeds.clone(),
            read: self.read.options(),
        }
    }
}

fn print_model(
    model: &frictionlab::identify::model_file::ModelFile,
    out: &std::path::Path,
    json: bool,
) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(model)?);
        return Ok(());
    }
    println!(
        "wrote {} ({} points, rmse {:.4})",
        out.display(),
        model.fit.n,
        model.fit.rmse
    );
    for (name, b) in &model.branches {
        let params: Vec<String> = b
            .params
            .iter()
            .map(|(k, v)| match b.stderr.get(k) {
                Some(Some(e)) => format!("{k} {v:.5} ± {e:.2e}"),
                Some(None) => format!("{k} {v:.5} (not identifiable)"),
                None => format!("{k} {v:.5} (fixed)"),
            })
            .collect();
        println!("  {name} ({}): {}", b.form, params.join(", "));
        for w in &b.warnings {
            println!("    warning: {w}");
        }
    }
    for (input, s) in &model.segments {
        println!(
            "  {input}: {} slip events, period {}, stick fraction {:.3}",
            s.slip_events,
            s.period_s.map_or("-".to_string(), |p| format!("{p:.4} s")),
            s.stick_fraction
        );
    }
    Ok(())
}

/// How to read recordings that do not carry their own sampling.
#[derive(clap::Args)]
struct ReadArgs {
    /// Sample rate for tables without a time column (and TDMS channels
    /// without wf_increment).
    #[arg(long)]
    sample_rate_hz: Option<f64>,
    /// The time column of a CSV/Parquet recording (default t, time or time_s).
    #[arg(long)]
    time_column: Option<String>,
}

impl ReadArgs {
    fn options(&self) -> frictionlab::acquire::ReadOptions {
        frictionlab::acquire::ReadOptions {
            sample_rate_hz: self.sample_rate_hz,
            time_column: self.time_column.clone(),
        }
    }
}

#[derive(clap::Args)]
struct EmulateArgs {
    /// The rig description (rig.toml).
    #[arg(long)]
    rig: PathBuf,
    /// Friction law: measured (the paper's identified T+/T− branches,
    /// default), mu1, mu2 or coulomb.
    #[arg(long, default_value = "measured", value_parser = ["measured", "mu1", "mu2", "coulomb"])]
    law: String,
    /// Law parameter for mu1/mu2 (gamma1, gamma2, mud), NAME=VALUE.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    params: Vec<String>,
    /// Recorded duration, seconds.
    #[arg(long)]
    duration: f64,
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
    #[arg(long, default_value_t = 1e-3)]
    noise_volts: f64,
    /// Mains hum amplitude, V.
    #[arg(long, default_value_t = 5e-4)]
    hum_volts: f64,
    #[arg(long, default_value_t = 50.0)]
    hum_hz: f64,
    /// Sensor drift, V/s.
    #[arg(long, default_value_t = 2e-5, allow_negative_numbers = true)]
    drift_volts_per_s: f64,
    /// ADC resolution in bits (0: no quantisation).
    #[arg(long, default_value_t = 16)]
    adc_bits: u32,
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
    fn spec(&self) -> anyhow::Result<frictionlab::acquire::emulate::EmulateSpec> {
        use frictionlab::acquire::emulate::{EmulateSpec, EmulatedLaw, SensorModel};
        let rig = frictionlab::model::rig::RigFile::read(&self.rig)?;
        let law = if self.law == "measured" {
            if !self.params.is_empty() {
                anyhow::bail!("--param is for --law mu1|mu2|coulomb");
            }
            EmulatedLaw::paper()
        } else {
            let (mut gamma1, mut gamma2, mut mud) = (0.0, 0.0, 0.0);
            for p in &self.params {
                let (name, value) = p
                    .split_once('=')
                    .ok_or_else(|| anyhow::anyhow!("--param {p}: expected NAME=VALUE"))?;
                let value: f64 = value
                    .trim()
                    .parse()
                    .map_err(|_| anyhow::anyhow!("--param {p}: `{value}` is not a number"))?;
                match name.trim() {
                    "gamma1" => gamma1 = value,
                    "gamma2" => gamma2 = value,
                    "mud" => mud = value,
                    other => anyhow::bail!("--param {other}: expected gamma1, gamma2 or mud"),
                }
            }
            EmulatedLaw::Coefficient {
                law: self.law.clone(),
                gamma1,
                gamma2,
                mud,
            }
        };
        let [lo, hi] = self.adc_range_volts[..] else {
            anyhow::bail!("--adc-range-volts: expected LO,HI");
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
            },
            belt_speed_m_per_s: self.belt_speed_m_per_s,
        })
    }
}

/// A progress bar on stderr for reading `path`, when stderr is a terminal.
fn progress_bar(path: &std::path::Path) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let size = std::fs::metadata(path).ok()?.len();
    let bar = indicatif::ProgressBar::new(size);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {bytes}/{total_bytes} ({eta})")
            .ok()?
            .progress_chars("=> "),
    );
    bar.set_message(format!("reading {}", path.display()));
    Some(bar)
}

/// Runs `f` with a progress callback feeding a bar (if any).
fn with_progress<T>(
    path: &std::path::Path,
    f: impl FnOnce(Option<frictionlab::acquire::Progress>) -> T,
) -> T {
    match progress_bar(path) {
        None => f(None),
        Some(bar) => {
            let mut update = |bytes: u64| bar.set_position(bytes);
            let out = f(Some(&mut update));
            bar.finish_and_clear();
            out
        }
    }
}

#[derive(Subcommand)]
enum FilterCommand {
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

#[derive(clap::Args)]
struct DesignArgs {
    /// Filter kind (only elliptic).
    #[arg(long, default_value = "elliptic", value_parser = ["elliptic"])]
    kind: String,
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
    #[arg(long)]
    sample_rate_hz: f64,
    /// lowpass, highpass, bandpass or bandstop.
    #[arg(long, default_value = "lowpass")]
    band: String,
}

impl DesignArgs {
    fn spec(&self) -> anyhow::Result<frictionlab::condition::EllipticSpec> {
        Ok(frictionlab::condition::EllipticSpec {
            order: self.order,
            ripple_db: self.ripple_db,
            attenuation_db: self.attenuation_db,
            cutoff_hz: self.cutoff_hz.clone(),
            sample_rate_hz: self.sample_rate_hz,
            band: self.band.parse()?,
        })
    }
}

#[derive(clap::Args)]
struct ApplyArgs {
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
    #[arg(long, default_value = "scipy", value_parser = app::filter::parse_padlen)]
    padlen: frictionlab::condition::PadLen,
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
    /// Differentiate the filtered column: central (zero-phase central
    /// differences) or real (derivative with a first-order lag).
    #[arg(long, value_parser = ["central", "real"])]
    derivative: Option<String>,
    /// Time constant of the real differentiator, seconds.
    #[arg(long)]
    time_constant_s: Option<f64>,
    /// Discretisation of the real differentiator: bilinear or backward-euler.
    #[arg(long, default_value = "bilinear", value_parser = ["bilinear", "backward-euler"])]
    discretisation: String,
    /// Output table (.csv or .parquet): the input's columns plus the new ones.
    #[arg(long, value_name = "FILE")]
    output: PathBuf,
    /// Print a JSON summary.
    #[arg(long)]
    json: bool,
}

impl ApplyArgs {
    fn spec(&self) -> anyhow::Result<app::filter::ApplySpec> {
        use frictionlab::condition::differentiate::Discretisation;
        let derivative = match self.derivative.as_deref() {
            None => {
                if self.time_constant_s.is_some() {
                    anyhow::bail!("--time-constant-s is for --derivative real");
                }
                None
            }
            Some("central") => Some(app::filter::Derivative::Central),
            Some(_) => {
                let time_constant_s = self
                    .time_constant_s
                    .ok_or_else(|| anyhow::anyhow!("--derivative real needs --time-constant-s"))?;
                let method = if self.discretisation == "bilinear" {
                    Discretisation::Bilinear
                } else {
                    Discretisation::BackwardEuler
                };
                Some(app::filter::Derivative::Real {
                    time_constant_s,
                    method,
                })
            }
        };
        let despike = self
            .despike_window
            .map(|w| frictionlab::condition::hampel::Hampel::new(w, self.despike_threshold))
            .transpose()?;
        Ok(app::filter::ApplySpec {
            input: self.input.clone(),
            column: self.column.clone(),
            filter: self.design.spec()?,
            zero_phase: self.zero_phase,
            padlen: self.padlen,
            unit_dc_gain: self.unit_dc_gain,
            despike,
            derivative,
            output: self.output.clone(),
        })
    }
}

#[derive(clap::Args)]
struct SimulateArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Nondimensional end time (default 100).
    #[arg(long)]
    t_end: Option<f64>,
    /// Recording (output, events, summary) starts at this time (default 0).
    #[arg(long)]
    t_start: Option<f64>,
    /// Spacing of the output grid (default 0.01).
    #[arg(long)]
    dt_out: Option<f64>,
    /// Record every integration step instead of the uniform grid.
    #[arg(long)]
    every_step: bool,
    /// Trajectory table: columns t,x1,x2,y1,y2,phase (.csv or .parquet).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Event table: columns t,kind,x1,x2,y1,y2 (.csv or .parquet).
    #[arg(long, value_name = "FILE")]
    events: Option<PathBuf>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

/// The model flags shared by simulate, poincare and bifurcation.
#[derive(clap::Args)]
struct ModelArgs {
    /// A parameter, NAME=VALUE (repeatable); names: alpha1 alpha2 beta1
    /// beta2 beta3 eta1 eta2 eta12 gamma1 gamma2 vb mu0 mud. Unset ones take
    /// the seed's Fig. 6 values (beta1 = alpha1 + 1).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    params: Vec<String>,
    /// A TOML file with the same names (and law, conventions, contact,
    /// rig_kind, x0, t_start, t_end, dt_out, rtol, atol); flags override it.
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// Friction law: mu1 (Eq. 3), mu2 (Eq. 4) or coulomb.
    #[arg(long)]
    law: Option<String>,
    /// derived (default) or printed.
    #[arg(long)]
    conventions: Option<String>,
    /// unilateral (default) or bilateral.
    #[arg(long)]
    contact: Option<String>,
    /// two-dof (default) or block-only.
    #[arg(long)]
    rig_kind: Option<String>,
    /// Initial state x1,x2,y1,y2 (block-only: x1,x2); default all zero.
    #[arg(long, value_name = "x1,x2,y1,y2", allow_hyphen_values = true)]
    x0: Option<String>,
    /// Relative tolerance (default 1e-9).
    #[arg(long)]
    rtol: Option<f64>,
    /// Absolute tolerance (default 1e-12).
    #[arg(long)]
    atol: Option<f64>,
}

#[derive(clap::Args)]
struct PoincareArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// The section: max-x1 (Eq. 5, local maxima of x1), max-y1, or
    /// plane:N1,N2,N3,N4,C[,up|down|both] (N·s = C; default both ways).
    #[arg(long, default_value = "max-x1")]
    section: String,
    /// Record crossings from this time on (the transient before it).
    #[arg(long, default_value_t = 0.0)]
    t_start: f64,
    /// End time.
    #[arg(long)]
    t_end: f64,
    /// Points table: t,x1,x2,y1,y2,phase (.csv or .parquet).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Plot the points (with the coordinates of --plot-axes) as SVG.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    /// The plot's axes, two of x1,x2,y1,y2.
    #[arg(long, default_value = "x1,y1")]
    plot_axes: String,
    #[arg(long)]
    json: bool,
}

#[derive(Subcommand)]
enum SweepCommand {
    /// Join the parts written with --shard into the table one process
    /// would have written; refuses parts of different sweeps and missing
    /// or duplicate shards.
    Merge {
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Write sweep.sbatch (a job array over the shards), merge.sbatch and
    /// submit.sh for a sweep given after `--` (bifurcation … or map …,
    /// without --out and --shard).
    Slurm {
        #[arg(long)]
        shards: usize,
        /// CPUs per array task (also rayon's threads).
        #[arg(long, default_value_t = 1)]
        cpus_per_task: usize,
        #[arg(long)]
        out_dir: PathBuf,
        /// csv or parquet.
        #[arg(long, default_value = "csv")]
        format: String,
        #[arg(long)]
        partition: Option<String>,
        /// Slurm time limit per task, e.g. 01:00:00.
        #[arg(long)]
        time: Option<String>,
        /// The sweep: `-- bifurcation --sweep alpha1 …`.
        #[arg(last = true, required = true)]
        command: Vec<String>,
    },
}

#[derive(clap::Args)]
struct MapArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// The first parameter and its grid.
    #[arg(long = "x")]
    x_name: String,
    #[arg(long, allow_negative_numbers = true)]
    x_from: f64,
    #[arg(long, allow_negative_numbers = true)]
    x_to: f64,
    #[arg(long)]
    x_steps: usize,
    /// The second parameter and its grid.
    #[arg(long = "y")]
    y_name: String,
    #[arg(long, allow_negative_numbers = true)]
    y_from: f64,
    #[arg(long, allow_negative_numbers = true)]
    y_to: f64,
    #[arg(long)]
    y_steps: usize,
    /// lyapunov (the largest exponent) or period.
    #[arg(long, default_value = "lyapunov")]
    quantity: String,
    #[arg(long)]
    transient: f64,
    #[arg(long)]
    t_end: f64,
    /// Compute only shard I of N of the cells (x-major order).
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// One row per cell: X,Y,QUANTITY,status (.csv or .parquet).
    #[arg(long)]
    out: PathBuf,
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct LyapunovArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// saltation (variational equations with saltation matrices) or
    /// series (the seed's: Lagrange-resampled trajectory, spectrum
    /// estimated from the series).
    #[arg(long, default_value = "saltation")]
    method: String,
    /// series: uniform points per integration step (the seed's R).
    #[arg(long, default_value_t = 20)]
    ratio: usize,
    /// series: evolution time between fits.
    #[arg(long, default_value_t = 0.5)]
    evolve: f64,
    /// Simulate this long before the tangent space is propagated.
    #[arg(long)]
    transient: f64,
    #[arg(long)]
    t_end: f64,
    /// Re-orthonormalise at least this often.
    #[arg(long, default_value_t = 1.0)]
    qr_interval: f64,
    /// Convergence history: t and the running estimates (.csv or .parquet).
    #[arg(long, value_name = "FILE")]
    history: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct BifurcationArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// The swept parameter (a name of --param).
    #[arg(long)]
    sweep: String,
    #[arg(long, allow_negative_numbers = true)]
    from: f64,
    #[arg(long, allow_negative_numbers = true)]
    to: f64,
    /// Number of steps: steps + 1 values from --from to --to.
    #[arg(long)]
    steps: usize,
    /// continue (each value from the previous one's final state) or
    /// restart (every value from --x0, in parallel).
    #[arg(long, default_value = "restart")]
    mode: String,
    /// Points are recorded from the transient's end …
    #[arg(long)]
    transient: f64,
    /// … for this long.
    #[arg(long)]
    record: f64,
    /// The section (as for poincare).
    #[arg(long, default_value = "max-x1")]
    section: String,
    /// The coordinate plotted against the parameter.
    #[arg(long, default_value = "x1")]
    coordinate: String,
    /// Give up on a value after this many events.
    #[arg(long, default_value_t = 10_000_000)]
    max_events: u64,
    /// Keep the last N section points of each value (the seed draws 500);
    /// 0 keeps all.
    #[arg(long, default_value_t = 500)]
    max_points: usize,
    /// Compute only shard I of N (a contiguous block of the grid) and
    /// write OUT.part.json beside the table, for `sweep merge`.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Rows: value,t,x1,x2,y1,y2,status (.csv or .parquet); a failed value
    /// is one row of NaN with its reason.
    #[arg(long)]
    out: PathBuf,
    /// The diagram as SVG.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

fn simulate_spec(a: &SimulateArgs) -> anyhow::Result<SimulateSpec> {
    let mut spec = model_spec(&a.model)?;
    let flags = SimulateSpec {
        t_end: a.t_end,
        t_start: a.t_start,
        dt_out: a.dt_out,
        ..SimulateSpec::default()
    };
    spec = spec.overlay(flags);
    Ok(spec)
}

fn model_spec(a: &ModelArgs) -> anyhow::Result<SimulateSpec> {
    let base = match &a.config {
        Some(path) => SimulateSpec::read(path)?,
        None => SimulateSpec::default(),
    };
    let mut flags = SimulateSpec::default();
    for p in &a.params {
        flags.set_param(p)?;
    }
    flags.law = a.law.as_deref().map(str::parse).transpose()?;
    flags.conventions = a.conventions.as_deref().map(str::parse).transpose()?;
    flags.contact = a.contact.as_deref().map(str::parse).transpose()?;
    flags.rig_kind = a.rig_kind.as_deref().map(str::parse).transpose()?;
    if let Some(x0) = &a.x0 {
        let values: Result<Vec<f64>, _> = x0.split(',').map(|v| v.trim().parse::<f64>()).collect();
        flags.x0 = Some(values.map_err(|_| {
            anyhow::anyhow!("--x0: `{x0}` is not a comma-separated list of numbers")
        })?);
    }
    flags.rtol = a.rtol;
    flags.atol = a.atol;
    Ok(base.overlay(flags))
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Simulate(a) => {
            let spec = simulate_spec(&a)?;
            let outputs = Outputs {
                trajectory: a.out.clone(),
                events: a.events.clone(),
                every_step: a.every_step,
            };
            let report = app::simulate(&spec, &outputs)?;
            if a.json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!(
                    "simulated τ ∈ [{}, {}] ({} law, {} conventions, {} contact, {})",
                    report.t_start,
                    report.t_end,
                    report.law,
                    report.conventions,
                    report.contact,
                    report.rig_kind
                );
                for (kind, n) in &report.events {
                    println!("  {kind:<14} {n}");
                }
                println!(
                    "  stick fraction {:.4}, {} steps ({} rejected), {:.3} ms",
                    report.stick_fraction,
                    report.steps,
                    report.rejected_steps,
                    report.wall_time_s * 1e3
                );
                if let Some(p) = &a.out {
                    println!(
                        "  trajectory: {} ({} rows)",
                        p.display(),
                        report.rows_written
                    );
                }
                if let Some(p) = &a.events {
                    println!("  events: {}", p.display());
                }
            }
        }
        Command::Filter(command) => filter(command)?,
        Command::Ingest {
            recording,
            identify,
            out,
        } => {
            let report = with_progress(&recording, |p| {
                app::identify::ingest(&recording, &identify.rig, &identify.settings(), &out, p)
            })?;
            if identify.json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                let s = &report.segments;
                println!(
                    "{}: {} samples -> {}; {} slip events, stick fraction {:.3}, period {}",
                    report.recording.display(),
                    s.samples,
                    report.output.display(),
                    s.slip_events,
                    s.stick_fraction,
                    s.period_s.map_or("-".to_string(), |p| format!("{p:.4} s"))
                );
            }
        }
        Command::Fit {
            states,
            identify,
            out,
        } => {
            let model = app::identify::fit(&states, &identify.rig, &identify.settings(), &out)?;
            print_model(&model, &out, identify.json)?;
        }
        Command::Identify {
            recordings,
            identify,
            out,
        } => {
            let model = app::identify::identify(
                &recordings,
                &identify.rig,
                &identify.settings(),
                &out,
                |path| {
                    progress_bar(path).map(|bar| {
                        Box::new(move |b: u64| bar.set_position(b)) as Box<dyn FnMut(u64)>
                    })
                },
            )?;
            print_model(&model, &out, identify.json)?;
        }
        Command::Compare(a) => {
            let request = app::compare::CompareRequest {
                identify: app::identify::IdentifySettings {
                    tare_s: a.tare,
                    belt_speeds_m_per_s: a.belt_speed.into_iter().collect(),
                    read: a.read.options(),
                    ..Default::default()
                },
                compare: frictionlab::compare::CompareSettings {
                    start_s: a.start_s,
                    duration_s: a.duration_s,
                    rtol: a.rtol,
                    atol: a.atol,
                },
            };
            let report = with_progress(&a.recording, |p| {
                app::compare::compare(&a.model, &a.recording, &a.rig, &a.out_dir, &request, p)
            })?;
            if a.json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                print_comparison(&report);
            }
        }
        Command::Run(a) => {
            let plan = if a.recordings.is_empty() {
                app::compare::RunPlan::from_manifest(&a.manifest, &a.models_dir, &a.out_dir)?
            } else {
                let rig = match &a.rig {
                    Some(r) => r.clone(),
                    None => a.recordings[0]
                        .parent()
                        .unwrap_or(std::path::Path::new("."))
                        .join("rig.toml"),
                };
                app::compare::RunPlan {
                    recordings: a.recordings.clone(),
                    rig,
                    model_out: a.models_dir.join("model.json"),
                    out_dir: a.out_dir.clone(),
                    settings: app::identify::IdentifySettings {
                        tare_s: a.tare,
                        belt_speeds_m_per_s: a.belt_speeds.clone(),
                        ..Default::default()
                    },
                }
            };
            let started = std::time::Instant::now();
            let report = app::compare::run(
                &plan,
                |line| eprintln!("frictionlab run: {line}"),
                |path| {
                    progress_bar(path).map(|bar| {
                        Box::new(move |b: u64| bar.set_position(b)) as Box<dyn FnMut(u64)>
                    })
                },
            )?;
            if a.json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!("model: {}", report.model.display());
                for r in &report.reports {
                    print_comparison(r);
                }
                println!(
                    "report: {} ({:.1} s)",
                    report.index.display(),
                    started.elapsed().as_secs_f64()
                );
            }
        }
        Command::Poincare(a) => {
            let spec = model_spec(&a.model)?;
            let section = app::dynamics::parse_section(&a.section)?;
            let axes: Vec<&str> = a.plot_axes.split(',').map(str::trim).collect();
            let index = |name: &str| ["x1", "x2", "y1", "y2"].iter().position(|c| *c == name);
            let plot_axes = match axes.as_slice() {
                [x, y] => match (index(x), index(y)) {
                    (Some(i), Some(j)) => [i, j],
                    _ => {
                        anyhow::bail!("--plot-axes `{}`: expected two of x1,x2,y1,y2", a.plot_axes)
                    }
                },
                _ => anyhow::bail!("--plot-axes `{}`: expected two of x1,x2,y1,y2", a.plot_axes),
            };
            let report = app::dynamics::poincare(
                &spec,
                section,
                (a.t_start, a.t_end),
                a.out.as_deref(),
                a.plot.as_deref().map(|p| (p, plot_axes)),
            )?;
            if a.json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!(
                    "{} section points from t = {} to {} (largest residual {:.1e}, {} failed landings)",
                    report.points, report.t_start, report.t_end, report.max_residual, report.failed_landings
                );
            }
        }
        Command::Reproduce {
            targets,
            out_dir,
            json,
        } => {
            let list: Vec<String> = if targets.iter().any(|t| t == "all") {
                app::reproduce::TARGETS
                    .iter()
                    .map(|t| t.to_string())
                    .collect()
            } else {
                targets
            };
            for t in &list {
                if !app::reproduce::TARGETS.contains(&t.as_str()) {
                    anyhow::bail!(
                        "reproduce: `{t}`: expected one of {} or all",
                        app::reproduce::TARGETS.join(", ")
                    );
                }
            }
            let mut done = Vec::new();
            for t in &list {
                eprintln!("frictionlab reproduce: {t}");
                let r = app::reproduce::reproduce(t, &out_dir)?;
                if !json {
                    println!("{t}: {} files in {}", r.files.len(), out_dir.display());
                    for remark in &r.remarks {
                        println!("  differs from the paper: {remark}");
                    }
                }
                done.push(r);
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&done)?);
            }
        }
        Command::Sweep(SweepCommand::Merge { parts, out, json }) => {
            let r = app::sweep::merge(&parts, &out)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                println!(
                    "merged {} parts, {} rows of sweep {}: {}",
                    r.parts,
                    r.rows,
                    &r.definition_sha256[..12],
                    r.output.display()
                );
            }
        }
        Command::Sweep(SweepCommand::Slurm {
            shards,
            cpus_per_task,
            out_dir,
            format,
            partition,
            time,
            command,
        }) => {
            let files = app::sweep::slurm(&app::sweep::SlurmRequest {
                shards,
                cpus_per_task,
                out_dir,
                format,
                partition,
                time_limit: time,
                binary: std::env::current_exe()?,
                command,
            })?;
            for f in &files {
                println!("wrote {}", f.display());
            }
        }
        Command::Map(a) => {
            let spec = model_spec(&a.model)?;
            let request = app::dynamics::MapRequest {
                x: (a.x_name.clone(), a.x_from, a.x_to, a.x_steps),
                y: (a.y_name.clone(), a.y_from, a.y_to, a.y_steps),
                quantity: a.quantity.clone(),
                transient: a.transient,
                t_end: a.t_end,
                shard: a
                    .shard
                    .as_deref()
                    .map(app::sweep::Shard::parse)
                    .transpose()?,
                out: a.out.clone(),
            };
            let bar = count_bar(((a.x_steps + 1) * (a.y_steps + 1)) as u64, "map");
            let report = app::dynamics::map(&spec, &request, &|| bar.inc(1))?;
            bar.finish_and_clear();
            if a.json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!(
                    "{} cells ({} failed) in {:.1} s: {}",
                    report.cells,
                    report.failed_cells,
                    report.wall_time_s,
                    report.output.display()
                );
            }
        }
        Command::Lyapunov(a) if a.method == "series" => {
            let spec = model_spec(&a.model)?;
            let started = std::time::Instant::now();
            let settings = frictionlab::analysis::series::SeriesSettings {
                ratio: a.ratio,
                evolve: a.evolve,
                ..Default::default()
            };
            let sp = app::dynamics::lyapunov_series(&spec, (a.transient, a.t_end), &settings)?;
            if a.json {
                let mut v = serde_json::to_value(&sp)?;
                v["wall_time_s"] = started.elapsed().as_secs_f64().into();
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                let l: Vec<String> = sp.exponents.iter().map(|x| format!("{x:.6}")).collect();
                println!(
                    "Lyapunov exponents (series, R = {}): {} ({} fits, {} skipped, {} samples) in {:.2} s",
                    a.ratio,
                    l.join(", "),
                    sp.fits,
                    sp.skipped,
                    sp.samples,
                    started.elapsed().as_secs_f64()
                );
            }
        }
        Command::Lyapunov(a) => {
            let spec = model_spec(&a.model)?;
            let started = std::time::Instant::now();
            let sp = app::dynamics::lyapunov(
                &spec,
                &a.method,
                (a.transient, a.t_end),
                a.qr_interval,
                a.history.as_deref(),
            )?;
            if a.json {
                let mut v = serde_json::to_value(&sp)?;
                v["wall_time_s"] = started.elapsed().as_secs_f64().into();
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                let l: Vec<String> = sp.exponents.iter().map(|x| format!("{x:.6}")).collect();
                println!(
                    "Lyapunov exponents: {} (sum of the finite ones {:.6}; mean contraction {:.6}; {} events, {} singular) in {:.2} s",
                    l.join(", "),
                    sp.sum_of_finite,
                    sp.mean_contraction,
                    sp.events,
                    sp.singular_events,
                    started.elapsed().as_secs_f64()
                );
            }
        }
        Command::Bifurcation(a) => {
            let spec = model_spec(&a.model)?;
            let request = app::dynamics::BifurcationRequest {
                parameter: a.sweep.clone(),
                from: a.from,
                to: a.to,
                steps: a.steps,
                mode: a.mode.clone(),
                transient: a.transient,
                record: a.record,
                section: app::dynamics::parse_section(&a.section)?,
                coordinate: a.coordinate.clone(),
                max_events: a.max_events,
                max_points: a.max_points,
                shard: a
                    .shard
                    .as_deref()
                    .map(app::sweep::Shard::parse)
                    .transpose()?,
                out: a.out.clone(),
                plot: a.plot.clone(),
            };
            let bar = count_bar(a.steps as u64 + 1, "bifurcation");
            let report = app::dynamics::bifurcation(&spec, &request, &|| bar.inc(1))?;
            bar.finish_and_clear();
            if a.json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!(
                    "{} values of {}, {} section points, {} failed values, {:.1} s: {}",
                    report.values,
                    report.parameter,
                    report.points,
                    report.failed_values,
                    report.wall_time_s,
                    report.output.display()
                );
                if let Some((v, why)) = &report.first_failure {
                    println!("first failure at {} = {v}: {why}", report.parameter);
                }
            }
        }
        Command::Inspect { file, read, json } => {
            let report =
                with_progress(&file, |p| app::acquire::inspect(&file, &read.options(), p))?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                print!("{}", report.text());
            }
        }
        Command::Emulate(a) => {
            let spec = a.spec()?;
            let report = app::acquire::emulate(&spec, &a.out)?;
            if a.json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!(
                    "wrote {} ({} samples of {}) and {}",
                    report.recording.display(),
                    report.samples,
                    report.channels.join(", "),
                    report.truth.display()
                );
                let events: Vec<String> = report
                    .events
                    .iter()
                    .map(|(k, n)| format!("{k} {n}"))
                    .collect();
                println!(
                    "  events: {}; stick fraction {:.3}",
                    events.join(", "),
                    report.stick_fraction
                );
            }
        }
        Command::Calibrate {
            recording,
            rig,
            tare,
            read,
            out,
            json,
        } => {
            let report = with_progress(&recording, |p| {
                app::acquire::calibrate(&recording, &rig, tare, &read.options(), &out, p)
            })?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!(
                    "{}: {} samples at {} Hz -> {}",
                    report.recording.display(),
                    report.samples,
                    report.sample_rate_hz,
                    report.output.display()
                );
                for r in &report.out_of_range {
                    eprintln!(
                        "warning: {} channel `{}`: {} readings below and {} above its range [{}, {}] V, first at {} s",
                        r.channel, r.column, r.below, r.above, r.range_volts[0], r.range_volts[1], r.first_time_s
                    );
                }
            }
        }
        Command::Params { rig, json } => {
            let report = app::params(&rig)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!("{} ({})", report.rig.display(), report.kind);
                for (name, v) in &report.params {
                    println!("  {name:<8} {v:.6}");
                }
                let s = &report.scales;
                println!("scales");
                println!(
                    "  omega    {:.6} rad/s (time unit {:.6e} s)",
                    s.omega_rad_per_s, s.time_s
                );
                println!("  length   {:.6e} m", s.length_m);
                println!("  velocity {:.6e} m/s", s.velocity_m_per_s);
                println!("  force    {:.6} N", s.force_n);
            }
        }
    }
    Ok(())
}

fn filter(command: FilterCommand) -> anyhow::Result<()> {
    match command {
        FilterCommand::Design { design, json } => {
            let report = app::filter::design(&design.spec()?)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                print!("{}", report.text());
            }
        }
        FilterCommand::Order {
            passband_hz,
            stopband_hz,
            ripple_db,
            attenuation_db,
            sample_rate_hz,
            json,
        } => {
            let spec = frictionlab::condition::OrderSpec {
                passband_hz,
                stopband_hz,
                ripple_db,
                attenuation_db,
                sample_rate_hz,
            };
            let result = app::filter::order(&spec)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&result)?);
            } else {
                let natural: Vec<String> =
                    result.natural_hz.iter().map(|f| format!("{f}")).collect();
                println!(
                    "order {} ({}, natural frequency {} Hz)",
                    result.order,
                    result.band,
                    natural.join(",")
                );
            }
        }
        FilterCommand::Apply(a) => {
            let spec = a.spec()?;
            app::filter::check_table_path(&spec.output)?;
            let report = app::filter::apply(&spec)?;
            if a.json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!(
                    "{}: {} samples, wrote {} ({})",
                    report.input.display(),
                    report.samples,
                    report.output.display(),
                    report.columns_added.join(", ")
                );
                if let Some(n) = report.despiked {
                    println!("  despiking replaced {n} samples");
                }
            }
        }
    }
    Ok(())
}

/// A bar counting finished items on a terminal (hidden otherwise).
fn count_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    let bar = indicatif::ProgressBar::new(len);
    if std::io::stderr().is_terminal() {
        if let Ok(style) = indicatif::ProgressStyle::with_template(&format!(
            "{what} [{{bar:40}}] {{pos}}/{{len}} ({{eta}})"
        )) {
            bar.set_style(style.progress_chars("=> "));
        }
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar
}

fn print_comparison(r: &app::compare::CompareReport) {
    let m = &r.metrics;
    let num = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.4}"));
    println!(
        "{}: period {} s measured, {} s simulated; displacement NRMSE {:.2} % resynchronised, {:.2} % free run (within 5 % for {}); stick fraction {} / {}; report {}",
        r.recording.display(),
        num(m.period_s.measured),
        num(m.period_s.simulated),
        100.0 * m.displacement_resync.nrmse,
        100.0 * m.displacement.nrmse,
        m.free_run_horizon_s
            .map_or("the whole window".to_string(), |h| format!("{h:.3} s")),
        num(m.stick_fraction.measured),
        num(m.stick_fraction.simulated),
        r.report.display()
    );
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("frictionlab: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
