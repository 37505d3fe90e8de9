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
}

#[derive(clap::Args)]
struct SimulateArgs {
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
    /// Relative tolerance (default 1e-9).
    #[arg(long)]
    rtol: Option<f64>,
    /// Absolute tolerance (default 1e-12).
    #[arg(long)]
    atol: Option<f64>,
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

fn simulate_spec(a: &SimulateArgs) -> anyhow::Result<SimulateSpec> {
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
    flags.t_end = a.t_end;
    flags.t_start = a.t_start;
    flags.dt_out = a.dt_out;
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

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("frictionlab: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
