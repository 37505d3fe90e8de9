//! `simulate`, `params`, `poincare`, `bifurcation`, `lyapunov`, `map` and
//! `reproduce`: the model's dynamics.

use std::path::PathBuf;
use std::time::Instant;

use frictionlab::analysis::bifurcation::Mode;
use frictionlab::analysis::map::Quantity;
use frictionlab::analysis::poincare::Section;
use frictionlab::analysis::Coordinate;
use frictionlab::app::dynamics::{self, BifurcationRequest, MapRequest};
use frictionlab::app::print::{LyapunovSummary, ReproducedSummary};
use frictionlab::app::reproduce::{self, Target};
use frictionlab::app::sweep::Shard;
use frictionlab::app::{self, Outputs, SimulateSpec};
use frictionlab::Result;

use super::args::{axes, section, shard, ModelArgs};
use super::{count_bar, emit, json_text, out};

#[derive(clap::Args)]
pub struct SimulateArgs {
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
    /// Most rows of the trajectory table (default 10 000 000): a grid
    /// beyond it is refused before anything is allocated.
    #[arg(long)]
    max_samples: Option<u64>,
    /// Give up after this many events (default 100 per time unit, from
    /// 100 000 to 10 000 000).
    #[arg(long)]
    max_events: Option<u64>,
}

pub fn simulate(a: &SimulateArgs) -> Result<()> {
    let spec = a.model.spec()?.overlay(SimulateSpec {
        t_end: a.t_end,
        t_start: a.t_start,
        dt_out: a.dt_out,
        ..SimulateSpec::default()
    });
    let outputs = Outputs {
        trajectory: a.out.clone(),
        events: a.events.clone(),
        every_step: a.every_step,
        max_samples: a.max_samples,
        max_events: a.max_events,
    };
    emit(&app::simulate(&spec, &outputs)?, a.json)
}

#[derive(clap::Args)]
pub struct ParamsArgs {
    /// The rig description (`rig.toml`).
    #[arg(long)]
    rig: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn params(a: &ParamsArgs) -> Result<()> {
    emit(&app::params(&a.rig)?, a.json)
}

#[derive(clap::Args)]
pub struct PoincareArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// The section: max-x1 (Eq. 5, local maxima of x1), max-y1, or
    /// plane:N1,N2,N3,N4,C[,up|down|both] (N·s = C; default both ways).
    #[arg(long, default_value = "max-x1", value_parser = section)]
    section: Section,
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
    #[arg(long, default_value = "x1,y1", value_parser = axes)]
    plot_axes: [Coordinate; 2],
    /// Print the report as JSON on stdout.
    #[arg(long)]
    json: bool,
}

pub fn poincare(a: &PoincareArgs) -> Result<()> {
    let report = dynamics::poincare(
        &a.model.spec()?,
        a.section,
        (a.t_start, a.t_end),
        a.out.as_deref(),
        a.plot.as_deref().map(|p| (p, a.plot_axes)),
    )?;
    emit(&report, a.json)
}

#[derive(clap::Args)]
pub struct BifurcationArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// The swept parameter (a name of --param).
    #[arg(long)]
    sweep: String,
    /// First value of the swept parameter.
    #[arg(long, allow_negative_numbers = true)]
    from: f64,
    /// Last value of the swept parameter.
    #[arg(long, allow_negative_numbers = true)]
    to: f64,
    /// Number of steps: steps + 1 values from --from to --to.
    #[arg(long)]
    steps: usize,
    /// How each value starts.
    #[arg(long, value_enum, default_value = "restart")]
    mode: Mode,
    /// Points are recorded from the transient's end …
    #[arg(long)]
    transient: f64,
    /// … for this long.
    #[arg(long)]
    record: f64,
    /// The section (as for poincare).
    #[arg(long, default_value = "max-x1", value_parser = section)]
    section: Section,
    /// The coordinate plotted against the parameter.
    #[arg(long, value_enum, default_value = "x1")]
    coordinate: Coordinate,
    /// Give up on a value after this many events.
    #[arg(long, default_value_t = 10_000_000)]
    max_events: u64,
    /// Keep the last N section points of each value (the seed draws 500);
    /// 0 keeps all.
    #[arg(long, default_value_t = 500)]
    max_points: usize,
    /// Compute only shard I of N (a contiguous block of the grid) and
    /// write OUT.part.json beside the table, for `sweep merge`.
    #[arg(long, value_name = "I/N", value_parser = shard)]
    shard: Option<Shard>,
    /// Rows: value,t,x1,x2,y1,y2,status (.csv or .parquet); a failed value
    /// is one row of NaN with its reason.
    #[arg(long)]
    out: PathBuf,
    /// The diagram as SVG.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    /// Most rows of the output table (default 10 000 000): a larger grid
    /// is refused before anything is computed.
    #[arg(long)]
    max_samples: Option<u64>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    json: bool,
}

pub fn bifurcation(a: &BifurcationArgs) -> Result<()> {
    let request = BifurcationRequest {
        parameter: a.sweep.clone(),
        from: a.from,
        to: a.to,
        steps: a.steps,
        mode: a.mode,
        transient: a.transient,
        record: a.record,
        section: a.section,
        coordinate: a.coordinate,
        max_events: a.max_events,
        max_points: a.max_points,
        shard: a.shard,
        out: a.out.clone(),
        plot: a.plot.clone(),
        max_samples: a.max_samples,
    };
    let bar = count_bar(a.steps as u64 + 1, "bifurcation");
    let report = dynamics::bifurcation(&a.model.spec()?, &request, &|| bar.inc(1))?;
    bar.finish_and_clear();
    emit(&report, a.json)
}

/// How `lyapunov` estimates the spectrum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Method {
    /// Variational equations with saltation matrices at every event.
    Saltation,
    /// The seed's: the Lagrange-resampled trajectory, the spectrum
    /// estimated from the series.
    Series,
}

#[derive(clap::Args)]
pub struct LyapunovArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// How to estimate the spectrum.
    #[arg(long, value_enum, default_value = "saltation")]
    method: Method,
    /// series: uniform points per integration step (the seed's R).
    #[arg(long, default_value_t = 20)]
    ratio: usize,
    /// series: evolution time between fits.
    #[arg(long, default_value_t = 0.5)]
    evolve: f64,
    /// Simulate this long before the tangent space is propagated.
    #[arg(long)]
    transient: f64,
    /// End time (nondimensional).
    #[arg(long)]
    t_end: f64,
    /// Re-orthonormalise at least this often.
    #[arg(long, default_value_t = 1.0)]
    qr_interval: f64,
    /// Runs from nearby initial states for the uncertainty (0: none; the
    /// convergence history and the window's resolution remain).
    #[arg(long, default_value_t = 3)]
    nearby: usize,
    /// Their offset from --x0, along one coordinate axis each in turn.
    #[arg(long, default_value = "1e-3")]
    nearby_offset: f64,
    /// Convergence history: t and the running estimates (.csv or .parquet).
    #[arg(long, value_name = "FILE")]
    history: Option<PathBuf>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    json: bool,
}

/// The spectrum's JSON with the wall time added.
fn with_wall_time<T: serde::Serialize>(report: &T, started: Instant) -> String {
    let mut v = serde_json::to_value(report).expect("spectra serialise");
    v["wall_time_s"] = started.elapsed().as_secs_f64().into();
    json_text(&v)
}

pub fn lyapunov(a: &LyapunovArgs) -> Result<()> {
    let spec = a.model.spec()?;
    let started = Instant::now();
    match a.method {
        Method::Series => {
            let settings = frictionlab::analysis::series::SeriesSettings {
                ratio: a.ratio,
                evolve: a.evolve,
                ..Default::default()
            };
            let sp = dynamics::lyapunov_series(&spec, (a.transient, a.t_end), &settings)?;
            if a.json {
                out(with_wall_time(&sp, started))
            } else {
                out(LyapunovSummary {
                    spectrum: &sp,
                    wall_time_s: started.elapsed().as_secs_f64(),
                    ratio: a.ratio,
                })
            }
        }
        Method::Saltation => {
            let nearby = frictionlab::analysis::confidence::Nearby {
                count: a.nearby,
                offset: a.nearby_offset,
            };
            let sp = dynamics::lyapunov(
                &spec,
                (a.transient, a.t_end),
                a.qr_interval,
                nearby,
                a.history.as_deref(),
            )?;
            if a.json {
                out(with_wall_time(&sp, started))
            } else {
                out(LyapunovSummary {
                    spectrum: &sp,
                    wall_time_s: started.elapsed().as_secs_f64(),
                    ratio: a.ratio,
                })
            }
        }
    }
}

#[derive(clap::Args)]
pub struct MapArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// The first parameter and its grid.
    #[arg(long = "x")]
    x_name: String,
    /// First value of the first parameter.
    #[arg(long, allow_negative_numbers = true)]
    x_from: f64,
    /// Last value of the first parameter.
    #[arg(long, allow_negative_numbers = true)]
    x_to: f64,
    /// Steps of the first parameter: steps + 1 values.
    #[arg(long)]
    x_steps: usize,
    /// The second parameter and its grid.
    #[arg(long = "y")]
    y_name: String,
    /// First value of the second parameter.
    #[arg(long, allow_negative_numbers = true)]
    y_from: f64,
    /// Last value of the second parameter.
    #[arg(long, allow_negative_numbers = true)]
    y_to: f64,
    /// Steps of the second parameter: steps + 1 values.
    #[arg(long)]
    y_steps: usize,
    /// What each cell holds.
    #[arg(long, value_enum, default_value = "lyapunov")]
    quantity: Quantity,
    /// Time left out before each cell is measured (nondimensional).
    #[arg(long)]
    transient: f64,
    /// End time (nondimensional).
    #[arg(long)]
    t_end: f64,
    /// Compute only shard I of N of the cells (x-major order).
    #[arg(long, value_name = "I/N", value_parser = shard)]
    shard: Option<Shard>,
    /// One row per cell: X,Y,QUANTITY,status (.csv or .parquet).
    #[arg(long)]
    out: PathBuf,
    /// The map as a heat map with a colour scale, NaN cells marked (.svg
    /// or .png).
    #[arg(long, value_name = "FILE.svg|png")]
    plot: Option<PathBuf>,
    /// Most rows of the output table (default 10 000 000): a larger grid
    /// is refused before anything is computed.
    #[arg(long)]
    max_samples: Option<u64>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    json: bool,
}

pub fn map(a: &MapArgs) -> Result<()> {
    let request = MapRequest {
        x: (a.x_name.clone(), a.x_from, a.x_to, a.x_steps),
        y: (a.y_name.clone(), a.y_from, a.y_to, a.y_steps),
        quantity: a.quantity,
        transient: a.transient,
        t_end: a.t_end,
        shard: a.shard,
        out: a.out.clone(),
        plot: a.plot.clone(),
        max_samples: a.max_samples,
    };
    let cells = (a.x_steps as u64 + 1).saturating_mul(a.y_steps as u64 + 1);
    let bar = count_bar(cells, "map");
    let report = dynamics::map(&a.model.spec()?, &request, &|| bar.inc(1))?;
    bar.finish_and_clear();
    emit(&report, a.json)
}

/// A target of `reproduce`, or all of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum TargetArg {
    Fig2,
    Fig3,
    Fig4,
    Fig5,
    Fig6,
    Fig7,
    Fig8,
    Fig9,
    Fig10,
    Fig11,
    Fig12,
    Table1,
    All,
}

/// Which readings `reproduce` computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ReadingArg {
    /// Unilateral contact: no friction while the normal force is ≤ 0.
    Physical,
    /// The paper's: the normal force may change sign (bilateral contact).
    Paper,
    /// Both, side by side.
    Both,
}

#[derive(clap::Args)]
pub struct ReproduceArgs {
    /// fig2 … fig12, table1, or all.
    #[arg(required = true, value_enum)]
    targets: Vec<TargetArg>,
    /// The reading of the model: figures go to OUT_DIR/physical/ and
    /// OUT_DIR/paper/, Table 1 to OUT_DIR/table1.{csv,md} with a row per
    /// figure and reading.
    #[arg(long, value_enum, default_value = "both")]
    reading: ReadingArg,
    /// Where the figures and tables go (one folder per reading).
    #[arg(long, default_value = "reproduce")]
    out_dir: PathBuf,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    json: bool,
}

pub fn reproduce(a: &ReproduceArgs) -> Result<()> {
    use frictionlab::model::paper::Reading;
    let list: Vec<Target> = if a.targets.contains(&TargetArg::All) {
        Target::ALL.to_vec()
    } else {
        a.targets.iter().map(|t| Target::ALL[*t as usize]).collect()
    };
    let readings: &[Reading] = match a.reading {
        ReadingArg::Physical => &[Reading::Physical],
        ReadingArg::Paper => &[Reading::Paper],
        ReadingArg::Both => &Reading::ALL,
    };
    let mut session = reproduce::Session::new(&a.out_dir, readings)?;
    let mut done = Vec::new();
    let bar = count_bar(list.len() as u64, "reproduce {msg}");
    for t in list {
        bar.set_message(t.to_string());
        let r = session.run(t)?;
        bar.inc(1);
        if !a.json {
            bar.suspend(|| {
                out(ReproducedSummary {
                    reproduced: &r,
                    dir: &a.out_dir,
                })
            })?;
        }
        done.push(r);
    }
    bar.finish_and_clear();
    if a.json {
        out(json_text(&done))?;
    }
    Ok(())
}
