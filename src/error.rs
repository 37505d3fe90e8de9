//! The library's one error type: every stage's error, joined with
//! `#[from]`, plus the errors of the layer that reads and writes files.
//!
//! Stage errors stay structured (a field, a sample, a line); this type adds
//! where they happened (the recording, the file) without turning them into
//! text. Settings are named by their library names (`belt_speeds_m_per_s`,
//! `t_start`); a front end that spells them differently (the command line's
//! `--belt-speed-m-per-s`) translates them itself, from
//! [`Error::Setting`]'s `setting` field.

use std::path::PathBuf;

use crate::acquire::emulate::EmulateError;
use crate::acquire::AcquireError;
use crate::analysis::AnalysisError;
use crate::compare::CompareError;
use crate::condition::{ConditionError, DesignError};
use crate::driven::DrivenError;
use crate::identify::chain::ChainError;
use crate::identify::fit::FitError;
use crate::identify::model_file::ModelFileError;
use crate::identify::motions::MotionError;
use crate::identify::rsf::InvertError;
use crate::identify::IdentifyError;
use crate::model::rig::RigError;
use crate::model::ModelError;
use crate::report::ReportError;
use crate::simulate::rsf::RsfSimError;
use crate::simulate::SimError;
use crate::table::TableError;

/// The schema of a sweep part's sidecar.
pub const PART_SCHEMA: &str = "frictionlab.sweep-part.v1";

/// Why parts cannot be merged, or batch scripts written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    #[error("`{text}`: expected I/N with 1 ≤ I ≤ N")]
    Shard { text: String },
    #[error("no parts given")]
    NoParts,
    #[error("{}: schema `{found}`, expected `{PART_SCHEMA}`", sidecar.display())]
    Schema { sidecar: PathBuf, found: String },
    #[error("{}: the definition does not match its hash (edited?)", sidecar.display())]
    Edited { sidecar: PathBuf },
    #[error("{}: a part of another sweep than {} (definition {found} against {expected})", part.display(), first.display())]
    OtherSweep {
        part: PathBuf,
        first: PathBuf,
        found: String,
        expected: String,
    },
    #[error("{}: shard {index}/{count} among parts of {expected}", part.display())]
    ShardCount {
        part: PathBuf,
        index: usize,
        count: usize,
        expected: usize,
    },
    #[error("{}: shard {index}/{count} given twice (also {})", part.display(), other.display())]
    Duplicate {
        part: PathBuf,
        other: PathBuf,
        index: usize,
        count: usize,
    },
    #[error("missing shards {}", missing.join(", "))]
    Missing { missing: Vec<String> },
    #[error("{}: parts and output must have the same format", part.display())]
    Format { part: PathBuf },
    #[error("{}: its columns differ from the first part's", part.display())]
    Columns { part: PathBuf },
    #[error("{}: {found} rows, its sidecar says {expected}", part.display())]
    Rows {
        part: PathBuf,
        found: usize,
        expected: usize,
    },
    #[error("{}: {message}", part.display())]
    Join { part: PathBuf, message: String },
    #[error("{message}")]
    Slurm { message: &'static str },
}

/// Anything that can go wrong in frictionlab.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Reading or checking a recording.
    #[error(transparent)]
    Acquire(#[from] AcquireError),
    /// The virtual rig.
    #[error(transparent)]
    Emulate(#[from] EmulateError),
    /// A rig file.
    #[error(transparent)]
    Rig(#[from] RigError),
    /// A driven rig's data or settings.
    #[error(transparent)]
    Driven(#[from] DrivenError),
    #[error(transparent)]
    Dynamic(#[from] crate::identify::dynamic::DynamicError),
    #[error(transparent)]
    DynamicSim(#[from] crate::simulate::dynamic::DynamicSimError),
    /// Model parameters and options.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A simulation.
    #[error(transparent)]
    Simulation(#[from] SimError),
    /// A table (CSV, Parquet).
    #[error(transparent)]
    Table(#[from] TableError),
    /// A filter design.
    #[error(transparent)]
    Design(#[from] DesignError),
    /// Despiking, filtering or differentiating a signal.
    #[error(transparent)]
    Condition(#[from] ConditionError),
    /// The conditioning chain of a recording.
    #[error(transparent)]
    Chain(#[from] ChainError),
    /// A branch fit outside identification (`fit_branch`).
    #[error(transparent)]
    Fit(#[from] FitError),
    /// A rate-and-state run.
    #[error(transparent)]
    RateState(#[from] RsfSimError),
    /// A rate-and-state inversion.
    #[error(transparent)]
    RateStateInversion(#[from] InvertError),
    /// A rate-and-state law fitted to stick–slip.
    #[error(transparent)]
    StateLaw(#[from] crate::identify::state_law::StateLawError),
    /// Identification.
    #[error(transparent)]
    Identify(#[from] IdentifyError),
    /// Finding a slider's motions.
    #[error(transparent)]
    Motions(#[from] MotionError),
    /// A model file.
    #[error(transparent)]
    ModelFile(#[from] ModelFileError),
    /// Simulated against measured.
    #[error(transparent)]
    Compare(#[from] CompareError),
    /// Figures and reports.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// Poincaré sections, bifurcation sweeps, Lyapunov spectra, maps.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// Sharded sweeps.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// A file that cannot be read, written or created.
    #[error("{}: cannot {action}: {source}", path.display())]
    Io {
        path: PathBuf,
        /// `read`, `write`, `create` …
        action: &'static str,
        source: std::io::Error,
    },
    /// A column of a table that cannot be despiked, filtered or
    /// differentiated.
    #[error("{}: column `{column}`: {source}", path.display())]
    Signal {
        path: PathBuf,
        column: String,
        source: ConditionError,
    },
    /// A configuration file (TOML, JSON) that does not parse.
    #[error("{}: {message}", path.display())]
    Syntax { path: PathBuf, message: String },
    /// An error in (or while processing) the file `path`: a recording, a
    /// model file, a rig file.
    #[error("{}: {source}", path.display())]
    In { path: PathBuf, source: Box<Error> },
    /// The caller asked the work to stop (Ctrl-C in the Python package).
    #[error("interrupted")]
    Interrupted,
    /// A setting outside what it accepts.
    #[error("{setting}: {value}: expected {expected}")]
    Setting {
        /// The library's name of the setting (`t_start`, `belt_speeds_m_per_s`).
        setting: &'static str,
        /// The value given, as text.
        value: String,
        /// What is accepted.
        expected: String,
    },
}

impl Error {
    /// A setting outside what it accepts.
    pub fn setting(
        setting: &'static str,
        value: impl std::fmt::Display,
        expected: impl Into<String>,
    ) -> Error {
        Error::Setting {
            setting,
            value: value.to_string(),
            expected: expected.into(),
        }
    }

    /// An I/O failure on `path`.
    pub fn io(path: impl Into<PathBuf>, action: &'static str, source: std::io::Error) -> Error {
        Error::Io {
            path: path.into(),
            action,
            source,
        }
    }

    /// This error, said to have happened in (or while processing) the
    /// file `path`, unless it names a file already.
    pub fn at(self, path: impl Into<PathBuf>) -> Error {
        match self {
            // These name their file already.
            Error::Acquire(_)
            | Error::Rig(_)
            | Error::Table(_)
            | Error::Io { .. }
            | Error::Syntax { .. }
            | Error::In { .. } => self,
            other => Error::In {
                path: path.into(),
                source: Box::new(other),
            },
        }
    }

    /// The innermost error, past the files it happened in.
    pub fn root(&self) -> &Error {
        match self {
            Error::In { source, .. } => source.root(),
            other => other,
        }
    }
}

impl From<crate::condition::FilterError> for Error {
    fn from(e: crate::condition::FilterError) -> Error {
        Error::Condition(e.into())
    }
}

/// Results of frictionlab.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Reads a text file, naming it when it cannot be read.
///
/// # Errors
/// [`Error::Io`].
pub fn read_text(path: &std::path::Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::io(path, "read", e))
}
