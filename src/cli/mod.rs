//! The command line: clap types per command family, each turned into the
//! library's typed request before any work; the library's report printed
//! by its `Display` (or as JSON); errors described with flag names.

use std::io::Write as _;
use std::path::Path;

use clap::{Parser, Subcommand};
use frictionlab::{Error, Result};
use serde::Serialize;

mod acquire;
mod args;
mod compare;
mod filter;
mod identify;
mod rsf;
mod simulate;
mod sweep;

#[derive(Parser)]
#[command(
    name = "frictionlab",
    version,
    about = "Friction rigs: recordings to friction models, checked by exact stick-slip simulation"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate the nondimensional friction-pair model (MODEL.md) with exact
    /// stick/slip event location.
    Simulate(Box<simulate::SimulateArgs>),
    /// Print the nondimensional parameters and scales of a physical rig.
    Params(simulate::ParamsArgs),
    /// What a recording holds: format, segments, and per channel its name,
    /// unit, samples, rate, first value, min and max.
    Inspect(acquire::InspectArgs),
    /// The virtual rig: simulate the physical rig of a rig.toml and write
    /// what its sensors would record (noise, hum, drift, ADC), with the truth
    /// beside it (FILE.truth.json).
    Emulate(Box<acquire::EmulateArgs>),
    /// Calibrate a recording: volts to metres and radians (t, x, phi, y).
    Calibrate(acquire::CalibrateArgs),
    /// Condition a recording and back-solve the friction and normal forces:
    /// writes t,x,v,a,y,vy,ay,friction,normal,v_rel,phase.
    Ingest(identify::IngestArgs),
    /// Fit the friction branches to a states table written by `ingest`.
    Fit(identify::FitArgs),
    /// Ingest and fit in one go: one or more recordings of one rig (for
    /// example at several belt speeds) into one friction model.
    Identify(identify::IdentifyCommandArgs),
    /// A friction map from a table of steady points (the friction at each
    /// sliding speed of constant-speed tests): the branch forms fitted to
    /// them, weighted by their errors, into a model file.
    FrictionMap(identify::FrictionMapArgs),
    /// Elliptic (Cauer) filters: design, minimum order, and applying one to
    /// a column of a table.
    #[command(subcommand)]
    Filter(filter::FilterCommand),
    /// Simulate a fitted model on the rig from a recording's measured state
    /// and compare: metrics.json, overlay.csv, figures (SVG, PNG) and a
    /// self-contained report.html in the output directory.
    Compare(Box<compare::CompareArgs>),
    /// Poincaré section of the model's flow: the crossings of a section
    /// (Eq. 5 maxima, or a hyperplane), each landed with Hénon's method.
    Poincare(Box<simulate::PoincareArgs>),
    /// Bifurcation diagram: sweep a parameter and record each value's
    /// Poincaré points (restart: in parallel; continue: following the
    /// attractor).
    Bifurcation(Box<simulate::BifurcationArgs>),
    /// Lyapunov spectrum: variational equations with saltation matrices at
    /// every event and QR re-orthonormalisation.
    Lyapunov(Box<simulate::LyapunovArgs>),
    /// The seed's Sec. 3 figures (fig2 … fig12) and Table 1 from their
    /// captions' parameters: data (CSV), SVG and PNG, Table 1 also as
    /// Markdown with the paper's values beside ours.
    Reproduce(simulate::ReproduceArgs),
    /// Two-parameter map of the largest Lyapunov exponent or the period,
    /// every cell from --x0, in parallel.
    Map(Box<simulate::MapArgs>),
    /// Rate-and-state friction: simulate a spring–slider through velocity
    /// steps and slide-hold-slide, and invert velocity-step records.
    #[command(subcommand)]
    Rsf(rsf::RsfCommand),
    /// A model's dynamic law (LuGre) on a spring–slider of a given mass
    /// and stiffness, driven through a load-point protocol (constant
    /// speed, velocity steps, slide-hold-slide), from rest.
    Slider(Box<rsf::SliderArgs>),
    /// Sharded sweeps: join parts, or write Slurm batch scripts.
    #[command(subcommand)]
    Sweep(sweep::SweepCommand),
    /// The main job: identify one model from the recordings, compare it
    /// with each and write the reports. With no recordings, processes the
    /// shipped ones as recordings/run.toml describes.
    Run(Box<compare::RunArgs>),
    /// Write a commented rig.toml and run.toml to start from, for a two-dof,
    /// block-only or driven rig.
    Init(InitArgs),
    /// Print the shell completion script for SHELL (bash, zsh, fish,
    /// powershell, elvish), e.g. `frictionlab completions bash >
    /// ~/.local/share/bash-completion/completions/frictionlab`.
    Completions(CompletionsArgs),
}

#[derive(clap::Args)]
struct InitArgs {
    /// The folder to write rig.toml and run.toml into (created if needed;
    /// existing files are not overwritten).
    dir: std::path::PathBuf,
    /// The rig kind.
    #[arg(long, value_enum, default_value = "two-dof")]
    kind: frictionlab::model::rig::RigFileKind,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    shell: clap_complete::Shell,
}

/// Runs one parsed command line.
///
/// # Errors
/// The library's error, or a failure to write the output.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Simulate(a) => simulate::simulate(&a),
        Command::Params(a) => simulate::params(&a),
        Command::Inspect(a) => acquire::inspect(&a),
        Command::Emulate(a) => acquire::emulate(&a),
        Command::Calibrate(a) => acquire::calibrate(&a),
        Command::Ingest(a) => identify::ingest(&a),
        Command::Fit(a) => identify::fit(&a),
        Command::Identify(a) => identify::identify(&a),
        Command::FrictionMap(a) => identify::friction_map(&a),
        Command::Filter(c) => filter::filter(c),
        Command::Compare(a) => compare::compare(&a),
        Command::Poincare(a) => simulate::poincare(&a),
        Command::Bifurcation(a) => simulate::bifurcation(&a),
        Command::Lyapunov(a) => simulate::lyapunov(&a),
        Command::Reproduce(a) => simulate::reproduce(&a),
        Command::Map(a) => simulate::map(&a),
        Command::Sweep(c) => sweep::sweep(c),
        Command::Rsf(c) => rsf::rsf(c),
        Command::Slider(a) => rsf::slider_command(&a),
        Command::Run(a) => compare::run(&a),
        Command::Init(a) => emit(&frictionlab::app::init::init(&a.dir, a.kind)?, a.json),
        Command::Completions(a) => {
            use clap::CommandFactory;
            let mut text = Vec::new();
            clap_complete::generate(a.shell, &mut Cli::command(), "frictionlab", &mut text);
            out(String::from_utf8_lossy(&text))
        }
    }
}

/// The flag a library setting is given by on the command line.
fn flag(setting: &str) -> String {
    let special = [
        ("belt_speeds_m_per_s", "--belt-speed-m-per-s"),
        ("tare_s", "--tare"),
        ("param", "--param"),
    ];
    special.iter().find(|(s, _)| *s == setting).map_or_else(
        || format!("--{}", setting.replace('_', "-")),
        |(_, f)| f.to_string(),
    )
}

/// The error as the command line says it: library settings named by
/// their flags.
pub fn describe(e: &Error) -> String {
    match e {
        Error::In { path, source } => format!("{}: {}", path.display(), describe(source)),
        Error::Setting {
            setting,
            value,
            expected,
        } => format!("{}: {value}: expected {expected}", flag(setting)),
        Error::Driven(frictionlab::driven::DrivenError::Setting {
            setting,
            value,
            expected,
        }) => format!("{}: {value}: expected {expected}", flag(setting)),
        other => other
            .to_string()
            .replace("(time_column)", "(--time-column)")
            .replace("(sample_rate_hz)", "(--sample-rate-hz)"),
    }
}

/// Whether the error is stdout closed under us (`| head`).
pub fn is_broken_pipe(e: &Error) -> bool {
    matches!(e.root(), Error::Io { source, .. } if source.kind() == std::io::ErrorKind::BrokenPipe)
}

/// Writes a line to stdout; a closed stdout is an error the caller ends
/// quietly on.
fn out(text: impl std::fmt::Display) -> Result<()> {
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{text}")
        .and_then(|()| stdout.flush())
        .map_err(|e| Error::io("stdout", "write", e))
}

/// Prints a report: pretty JSON with `json`, else its text.
fn emit<T: Serialize + std::fmt::Display>(report: &T, json: bool) -> Result<()> {
    if json {
        out(json_text(report))
    } else {
        out(report)
    }
}

fn json_text<T: Serialize>(value: &T) -> String {
    serde_json::to_string_pretty(value).expect("reports serialise")
}

/// A progress bar on stderr for reading `path`, when stderr is a terminal.
fn progress_bar(path: &Path) -> Option<indicatif::ProgressBar> {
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

/// Runs `f` with a progress callback feeding a bar (if any); once the file
/// is read, the bar turns into a spinner saying `then` (what `f` does
/// after reading), with the time it has taken.
fn with_progress<T>(
    path: &Path,
    then: &str,
    f: impl FnOnce(Option<frictionlab::acquire::Progress>) -> T,
) -> T {
    match progress_bar(path) {
        None => f(None),
        Some(bar) => {
            let total = bar.length().unwrap_or(u64::MAX);
            let mut turned = false;
            let mut update = |bytes: u64| {
                bar.set_position(bytes);
                if bytes >= total && !turned {
                    turned = true;
                    if let Ok(style) =
                        indicatif::ProgressStyle::with_template("{spinner} {msg} ({elapsed})")
                    {
                        bar.set_style(style);
                    }
                    bar.set_message(then.to_string());
                    bar.enable_steady_tick(std::time::Duration::from_millis(120));
                }
            };
            let out = f(Some(&mut update));
            bar.finish_and_clear();
            out
        }
    }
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

/// The terminal as an observer: stages and warnings on stderr, progress
/// bars while reading.
struct Terminal {
    command: &'static str,
    /// Stages are announced (run); other commands only warn.
    stages: bool,
}

impl frictionlab::app::Observer for Terminal {
    fn stage(&mut self, what: &str) {
        if self.stages {
            eprintln!("frictionlab {}: {what}", self.command);
        }
    }

    fn reading(&mut self, path: &Path) -> Option<Box<dyn FnMut(u64)>> {
        progress_bar(path).map(|bar| Box::new(move |b: u64| bar.set_position(b)) as Box<_>)
    }

    fn warning(&mut self, message: &str) {
        eprintln!("frictionlab {}: warning: {message}", self.command);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_are_named_by_their_flags() {
        assert_eq!(flag("belt_speeds_m_per_s"), "--belt-speed-m-per-s");
        assert_eq!(flag("t_start"), "--t-start");
        assert_eq!(flag("tare_s"), "--tare");
        let e = Error::setting("dt_out", -1, "a positive step").at("model.toml");
        assert_eq!(
            describe(&e),
            "model.toml: --dt-out: -1: expected a positive step"
        );
    }

    #[test]
    fn a_closed_stdout_is_recognised_through_context() {
        let e = Error::io(
            "stdout",
            "write",
            std::io::Error::from(std::io::ErrorKind::BrokenPipe),
        );
        assert!(is_broken_pipe(&e));
        assert!(!is_broken_pipe(&Error::setting("x0", "[]", "numbers")));
    }

    #[test]
    fn the_command_line_is_well_formed() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
