//! `rsf simulate | invert | stick-slip | emulate`.

use std::path::PathBuf;

use clap::Subcommand;
use frictionlab::app::rsf::{self as app, InvertRequest, SimulateRequest, StepColumns};
use frictionlab::identify::rsf::InvertOptions;
use frictionlab::model::rsf::{Evolution, RateState};
use frictionlab::simulate::rsf::{Protocol, Slider};
use frictionlab::{Error, Result};

use super::emit;

#[derive(Subcommand)]
pub enum RsfCommand {
    /// Simulate a rate-and-state law on a spring–slider (quasi-static, or
    /// with a mass) through a load-point protocol; writes t_s,
    /// load_point_m, slip_m, mu, v_m_per_s, theta_s[, theta2_s].
    Simulate(Box<SimulateArgs>),
    /// Invert a velocity-step (or slide-hold-slide) record for a, b, Dc
    /// (and b2, Dc2), with the stiffness, μ0 and a detrend optionally
    /// fitted; writes the fit as JSON.
    Invert(Box<InvertArgs>),
    /// Fit a rate-and-state law (regularised, with inertia) to a
    /// block-only rig's stick–slip recording by output error through the
    /// simulator, restarted at every measured stick onset; writes the fit
    /// as JSON.
    StickSlip(Box<StickSlipArgs>),
    /// A block-only rig's stick–slip recording made by a rate-and-state
    /// law on its spring–slider (with the mass; the law regularised): the
    /// rig's displacement channel in volts with noise, `t_s` beside it,
    /// and the truth in FILE.truth.json.
    Emulate(Box<EmulateArgs>),
}

#[derive(clap::Args)]
pub struct EmulateArgs {
    #[command(flatten)]
    law: LawArgs,
    /// The rig file (kind = "block-only").
    #[arg(long)]
    rig: PathBuf,
    /// The belt speed, m/s, instead of the rig file's.
    #[arg(long = "belt-speed-m-per-s", allow_negative_numbers = true)]
    belt_speed_m_per_s: Option<f64>,
    /// Recorded duration, s (after the transient).
    #[arg(long, default_value_t = 60.0)]
    duration_s: f64,
    #[arg(long, default_value_t = 1000.0)]
    sample_rate_hz: f64,
    /// Transient simulated first and not recorded, s (stick–slip grows
    /// from a kick out of steady sliding).
    #[arg(long, default_value_t = 20.0)]
    warm_s: f64,
    /// Start instead from steady sliding at this speed, m/s (slower than
    /// the pull: a contact aged there), the load point stepping to the
    /// pulling speed at the first sample; the loading is recorded (creep,
    /// then sliding or a slip), with no transient.
    #[arg(long = "start-speed-m-per-s", conflicts_with = "warm_s")]
    start_speed_m_per_s: Option<f64>,
    /// Gaussian noise on the channel, volts (standard deviation).
    #[arg(long, default_value_t = 0.0)]
    noise_volts: f64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The recording (.csv or .parquet).
    #[arg(long)]
    out: PathBuf,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
pub struct StickSlipArgs {
    /// The recording.
    recording: PathBuf,
    /// The rig file (kind = "block-only").
    #[arg(long)]
    rig: PathBuf,
    /// The time column of a CSV recording.
    #[arg(long)]
    time_column: Option<String>,
    /// The belt speed, m/s, instead of the rig file's.
    #[arg(long = "belt-speed-m-per-s", allow_negative_numbers = true)]
    belt_speed_m_per_s: Option<f64>,
    /// State evolution.
    #[arg(long, value_enum, default_value = "ageing")]
    evolution: Evolution,
    /// State variables: 1 or 2.
    #[arg(long, default_value_t = 1)]
    states: usize,
    /// Most iterations.
    #[arg(long, default_value_t = 60)]
    max_iters: u64,
    /// Start from the law in this JSON file (a law, or an object with one
    /// under `law`: an `rsf invert` fit, a twin's truth) instead of the
    /// grid of starts.
    #[arg(long, value_name = "FILE")]
    start: Option<PathBuf>,
    /// Also write a report into this directory: the verdict, the
    /// parameters, the measured and simulated motion, the state and the
    /// steady-state line (SVG, PNG, overlay.csv, metrics.json, report.html).
    #[arg(long)]
    report: Option<PathBuf>,
    /// The fit (JSON).
    #[arg(long)]
    out: PathBuf,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
pub struct LawArgs {
    /// Reference friction μ0 (steady state at v0).
    #[arg(long, default_value_t = 0.6)]
    mu0: f64,
    /// Direct effect a.
    #[arg(long)]
    a: f64,
    /// State effect b, or b1,b2 for two state variables.
    #[arg(long, value_delimiter = ',', required = true)]
    b: Vec<f64>,
    /// Critical slip distance Dc (m), or Dc1,Dc2.
    #[arg(long, value_delimiter = ',', required = true)]
    dc_m: Vec<f64>,
    /// Reference speed v0 (m/s).
    #[arg(long, default_value_t = 1e-6)]
    v0_m_per_s: f64,
    /// State evolution.
    #[arg(long, value_enum, default_value = "ageing")]
    evolution: Evolution,
    /// The regularised law (defined at v = 0; needed with a mass).
    #[arg(long)]
    regularised: bool,
}

#[derive(clap::Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    law: LawArgs,
    /// Stiffness over normal force k/N (1/m), quasi-static.
    #[arg(long, conflicts_with = "mass_kg")]
    stiffness_per_m: Option<f64>,
    /// Mass (kg): the slider with inertia (with --stiffness-n-per-m and
    /// --normal-force-n).
    #[arg(long, requires_all = ["stiffness_n_per_m", "normal_force_n"])]
    mass_kg: Option<f64>,
    /// Spring stiffness (N/m), with --mass-kg.
    #[arg(long)]
    stiffness_n_per_m: Option<f64>,
    /// Normal force (N), with --mass-kg.
    #[arg(long)]
    normal_force_n: Option<f64>,
    #[command(flatten)]
    protocol: ProtocolArgs,
    /// Output interval (s).
    #[arg(long)]
    dt_out: f64,
    /// Relative tolerance of the integration.
    #[arg(long, default_value_t = 1e-10)]
    rtol: f64,
    /// Output table (.csv or .parquet).
    #[arg(long)]
    out: PathBuf,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

/// A load-point protocol: one of a velocity step, slide-hold-slide or
/// segments.
#[derive(clap::Args)]
pub struct ProtocolArgs {
    /// A velocity step: V1,D1,V2,D2 (m/s, m of load-point displacement).
    #[arg(long, value_delimiter = ',', group = "protocol")]
    step: Option<Vec<f64>>,
    /// Slide-hold-slide: V,SLIDE,HOLD1[,HOLD2…] (m/s, m, s).
    #[arg(long, value_delimiter = ',', group = "protocol")]
    shs: Option<Vec<f64>>,
    /// Segments DURATION:SPEED (s, m/s), comma separated.
    #[arg(long, value_delimiter = ',', group = "protocol")]
    segments: Option<Vec<String>>,
}

impl ProtocolArgs {
    fn protocol(&self) -> Result<Protocol> {
        let segments = self.segments.as_deref().map(segments).transpose()?;
        app::protocol(self.step.as_deref(), self.shs.as_deref(), segments)
    }
}

/// A model's dynamic law (LuGre) on a spring–slider.
#[derive(clap::Args)]
pub struct SliderArgs {
    /// The model file (a tribometer's, with a dynamic law).
    #[arg(long)]
    model: PathBuf,
    /// The block's mass, kg.
    #[arg(long)]
    mass_kg: f64,
    /// The spring's stiffness, N/m.
    #[arg(long)]
    stiffness_n_per_m: f64,
    #[command(flatten)]
    protocol: ProtocolArgs,
    /// Output interval (s).
    #[arg(long)]
    dt_out: f64,
    /// Relative tolerance of the integration.
    #[arg(long, default_value_t = 1e-8)]
    rtol: f64,
    /// Output table (.csv or .parquet).
    #[arg(long)]
    out: PathBuf,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

pub fn slider_command(a: &SliderArgs) -> Result<()> {
    let protocol = a.protocol.protocol()?;
    let slider = frictionlab::simulate::dynamic::SpringSlider {
        mass_kg: a.mass_kg,
        stiffness_n_per_m: a.stiffness_n_per_m,
    };
    emit(
        &frictionlab::app::tribometer::simulate_slider(
            &a.model, &slider, &protocol, a.dt_out, a.rtol, &a.out,
        )?,
        a.json,
    )
}

#[derive(clap::Args)]
pub struct InvertArgs {
    /// The record: a table with a header line (.csv, .tsv or .txt, comma,
    /// tab or semicolon separated; or .parquet).
    input: PathBuf,
    /// The time column (s).
    #[arg(long, default_value = "Time(s)")]
    time_column: String,
    /// The load-point displacement column.
    #[arg(long, default_value = "Displ(microns)")]
    displacement_column: String,
    /// Metres per unit of the displacement column (1e-6 for µm).
    #[arg(long, default_value_t = 1e-6)]
    displacement_scale: f64,
    /// The friction column.
    #[arg(long, default_value = "Friction")]
    friction_column: String,
    /// State evolution.
    #[arg(long, value_enum, default_value = "ageing")]
    evolution: Evolution,
    /// State variables: 1 or 2.
    #[arg(long, default_value_t = 1)]
    states: usize,
    /// Stiffness over normal force k/N (1/m); fitted when not given.
    #[arg(long)]
    stiffness_per_m: Option<f64>,
    /// Fit μ0 (else the steady friction before the step).
    #[arg(long)]
    fit_mu0: bool,
    /// Fit a linear trend in load-point displacement.
    #[arg(long)]
    detrend: bool,
    /// The noise σ of the friction, for χ².
    #[arg(long)]
    sigma: Option<f64>,
    /// The protocol DURATION:SPEED,… (s, m/s from the first sample); found
    /// in the displacement (one velocity step) when not given.
    #[arg(long, value_delimiter = ',')]
    segments: Option<Vec<String>>,
    /// Most iterations.
    #[arg(long, default_value_t = 100)]
    max_iters: u64,
    /// The fit (JSON).
    #[arg(long)]
    out: PathBuf,
    /// The measured and fitted friction (.csv or .parquet).
    #[arg(long)]
    overlay: Option<PathBuf>,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

fn law(a: &LawArgs) -> Result<RateState> {
    app::law(
        a.mu0,
        a.a,
        &a.b,
        &a.dc_m,
        a.v0_m_per_s,
        a.evolution,
        a.regularised,
    )
}

/// Segments DURATION:SPEED as (s, m/s) pairs.
fn segments(list: &[String]) -> Result<Vec<(f64, f64)>> {
    list.iter()
        .map(|s| {
            let parse = |x: &str| x.trim().parse::<f64>().ok();
            match s.split_once(':') {
                Some((d, v)) => parse(d).zip(parse(v)),
                None => None,
            }
            .ok_or_else(|| Error::setting("segments", s, "DURATION:SPEED in s and m/s"))
        })
        .collect()
}

fn slider(a: &SimulateArgs) -> Result<Slider> {
    app::slider(
        a.stiffness_per_m,
        a.mass_kg,
        a.stiffness_n_per_m,
        a.normal_force_n,
    )
}

pub fn rsf(command: RsfCommand) -> Result<()> {
    match command {
        RsfCommand::Simulate(a) => {
            let request = SimulateRequest {
                law: law(&a.law)?,
                slider: slider(&a)?,
                protocol: a.protocol.protocol()?,
                dt_out_s: a.dt_out,
                rtol: a.rtol,
                out: a.out.clone(),
            };
            emit(&app::simulate(&request)?, a.json)
        }
        RsfCommand::Invert(a) => {
            let request = InvertRequest {
                input: a.input.clone(),
                columns: StepColumns {
                    time: a.time_column.clone(),
                    displacement: a.displacement_column.clone(),
                    friction: a.friction_column.clone(),
                    displacement_scale: a.displacement_scale,
                },
                protocol: a
                    .segments
                    .as_deref()
                    .map(segments)
                    .transpose()?
                    .map(|segments| Protocol { segments }),
                options: InvertOptions {
                    evolution: a.evolution,
                    states: a.states,
                    stiffness_per_m: a.stiffness_per_m,
                    fit_mu0: a.fit_mu0,
                    detrend: a.detrend,
                    sigma: a.sigma,
                    max_iters: a.max_iters,
                    ..InvertOptions::default()
                },
                out: a.out.clone(),
                overlay: a.overlay.clone(),
            };
            emit(&app::invert(&request)?, a.json)
        }
        RsfCommand::StickSlip(a) => {
            let request = app::StickSlipRequest {
                recording: a.recording.clone(),
                rig: a.rig.clone(),
                identify: frictionlab::app::identify::IdentifyRequest::reading(
                    a.time_column.clone(),
                    a.belt_speed_m_per_s,
                ),
                options: frictionlab::identify::state_law::StateLawOptions {
                    evolution: a.evolution,
                    states: a.states,
                    max_iters: a.max_iters,
                    ..Default::default()
                },
                start: a.start.clone(),
                out: a.out.clone(),
                report: a.report.clone(),
            };
            emit(&app::stick_slip(&request)?, a.json)
        }
        RsfCommand::Emulate(a) => {
            let mut rate_state = law(&a.law)?;
            // The slider has a mass: the law must be defined at v = 0.
            rate_state.regularised = true;
            let request = app::EmulateRequest {
                rig: a.rig.clone(),
                law: rate_state,
                belt_speed_m_per_s: a.belt_speed_m_per_s,
                duration_s: a.duration_s,
                sample_rate_hz: a.sample_rate_hz,
                warm_s: a.warm_s,
                start_speed_m_per_s: a.start_speed_m_per_s,
                noise_volts: a.noise_volts,
                seed: a.seed,
                out: a.out.clone(),
            };
            emit(&app::emulate(&request)?, a.json)
        }
    }
}
