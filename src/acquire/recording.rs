//! One type for every recording, whatever file it came from.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// Errors reading or checking a recording. Every one names the file, and
/// the line (1-based) and column (1-based) where it has them.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AcquireError {
    #[error("{path}: {message}")]
    File { path: PathBuf, message: String },
    #[error("{path}: line {line}: {message}")]
    Line {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{path}: line {line}, column {column}: {message}")]
    Field {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{path}: no channel `{name}`; the file has {available}")]
    MissingChannel {
        path: PathBuf,
        name: String,
        available: String,
    },
}

impl AcquireError {
    pub fn file(path: &Path, message: impl Into<String>) -> AcquireError {
        AcquireError::File {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    pub fn line(path: &Path, line: usize, message: impl Into<String>) -> AcquireError {
        AcquireError::Line {
            path: path.to_path_buf(),
            line,
            message: message.into(),
        }
    }

    pub fn field(
        path: &Path,
        line: usize,
        column: usize,
        message: impl Into<String>,
    ) -> AcquireError {
        AcquireError::Field {
            path: path.to_path_buf(),
            line,
            column,
            message: message.into(),
        }
    }
}

/// The file format a recording came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceFormat {
    Lvm,
    Tdms,
    Csv,
    Parquet,
}

impl SourceFormat {
    pub fn as_str(self) -> &'static str {
        match self {
            SourceFormat::Lvm => "lvm",
            SourceFormat::Tdms => "tdms",
            SourceFormat::Csv => "csv",
            SourceFormat::Parquet => "parquet",
        }
    }

    /// The format a path's extension names (case-insensitive), if any.
    pub fn of(path: &Path) -> Option<SourceFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "lvm" => Some(SourceFormat::Lvm),
            "tdms" => Some(SourceFormat::Tdms),
            "csv" => Some(SourceFormat::Csv),
            "parquet" => Some(SourceFormat::Parquet),
            _ => None,
        }
    }
}

impl fmt::Display for SourceFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One uniformly sampled channel: sample i was taken at `t0_s + i·dt_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    pub name: String,
    /// The unit the file gives (`Y_Unit_Label`, `unit_string`), if any.
    pub unit: Option<String>,
    /// Time of the first sample, seconds.
    pub t0_s: f64,
    /// Sample spacing, seconds (> 0).
    pub dt_s: f64,
    pub values: Vec<f64>,
}

impl Channel {
    pub fn sample_rate_hz(&self) -> f64 {
        1.0 / self.dt_s
    }

    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The time of sample `i`, seconds.
    pub fn time(&self, i: usize) -> f64 {
        self.t0_s + i as f64 * self.dt_s
    }
}

/// A recording: named channels with their sampling, and what the file says
/// about itself.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub source: PathBuf,
    pub format: SourceFormat,
    /// Segments (LVM, TDMS) or 1.
    pub segments: usize,
    /// File-level properties (LVM header keys, TDMS file properties).
    pub metadata: BTreeMap<String, String>,
    pub channels: Vec<Channel>,
}

impl Recording {
    /// The channel called `name`.
    ///
    /// # Errors
    /// [`AcquireError::MissingChannel`] listing the channels there are.
    pub fn channel(&self, name: &str) -> Result<&Channel, AcquireError> {
        self.channels
            .iter()
            .find(|c| c.name == name)
            .ok_or_else(|| AcquireError::MissingChannel {
                path: self.source.clone(),
                name: name.to_string(),
                available: self.channel_list(),
            })
    }

    /// The channel names, quoted, comma separated.
    pub fn channel_list(&self) -> String {
        if self.channels.is_empty() {
            return "no channels".to_string();
        }
        self.channels
            .iter()
            .map(|c| format!("`{}`", c.name))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Reports progress while a large file is read: called with the number of
/// bytes consumed so far, every megabyte or so.
pub type Progress<'a> = &'a mut dyn FnMut(u64);
