//! The layer at the edges: what the front ends (the command line, the
//! Python package) call. Its functions take typed requests and paths, read
//! the files, run the library's in-memory stages once each, and write the
//! results; each returns a typed report of what it did (`Display` prints
//! it, [`print`]).

use std::path::Path;

use crate::error::Result;
use crate::model::rig::{PhysicalRig, RigFile};

pub mod acquire;
pub mod compare;
pub mod driven;
pub mod dynamics;
pub mod filter;
pub mod friction_map;
pub mod identify;
pub mod init;
pub mod print;
pub mod reproduce;
pub mod rsf;
pub mod settings;
pub mod simulate;
pub mod sweep;
pub mod tribometer;

pub use simulate::{params, simulate, Outputs, ParamsReport, SimulateReport, SimulateSpec};

/// Every recording is a file that can be opened: a command names a
/// missing recording before anything it would say of the rig file (the
/// recording is what was mistyped; `run` looks for the rig beside it).
///
/// # Errors
/// [`crate::Error::Io`] naming the first recording that cannot be opened.
pub fn recordings_exist(recordings: &[std::path::PathBuf]) -> Result<()> {
    for r in recordings {
        std::fs::File::open(r).map_err(|e| crate::Error::io(r, "read the recording", e))?;
    }
    Ok(())
}

/// What a long job tells its caller as it goes: the stages it starts,
/// the files it reads (for a progress bar), its warnings. Every method
/// has a default that does nothing.
pub trait Observer {
    /// A stage starts (`identifying …`, `comparing …`).
    fn stage(&mut self, _what: &str) {}
    /// A file is about to be read; the callback, if any, gets the bytes
    /// read so far.
    fn reading(&mut self, _path: &Path) -> Option<Box<dyn FnMut(u64)>> {
        None
    }
    /// Something the user should know about a result.
    fn warning(&mut self, _message: &str) {}
    /// Whether the caller asks the work to stop (asked between stages and
    /// between recordings).
    fn interrupted(&mut self) -> bool {
        false
    }
}

/// `Err(Error::Interrupted)` when `observer` asks the work to stop.
///
/// # Errors
/// [`crate::Error::Interrupted`].
pub fn go_on(observer: &mut dyn Observer) -> Result<()> {
    if observer.interrupted() {
        Err(crate::Error::Interrupted)
    } else {
        Ok(())
    }
}

/// An observer that ignores everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct Quiet;

impl Observer for Quiet {}

/// Reads a rig file and checks its physical rig.
///
/// # Errors
/// [`Error::Rig`] naming the file and key.
pub fn load_rig(path: &Path) -> Result<(RigFile, PhysicalRig)> {
    let file = RigFile::read(path)?;
    let physical = file.physical(path)?;
    Ok((file, physical))
}

/// Writes `bytes` to `path` atomically (a temporary name, then a rename).
///
/// # Errors
/// [`Error::Io`] naming the file.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(crate::table::write_bytes(path, bytes)?)
}

/// Refuses a table path without a `.csv` or `.parquet` extension.
///
/// # Errors
/// [`Error::Table`].
pub fn check_table_path(path: &Path) -> Result<()> {
    crate::table::Format::of(path)?;
    Ok(())
}
