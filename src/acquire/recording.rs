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
    /// MATLAB level-5 `.mat`.
    Mat,
}

impl SourceFormat {
    pub fn as_str(self) -> &'static str {
        match self {
            SourceFormat::Lvm => "lvm",
            SourceFormat::Tdms => "tdms",
            SourceFormat::Csv => "csv",
            SourceFormat::Parquet => "parquet",
            SourceFormat::Mat => "mat",
        }
    }

    /// The format a path's extension names (case-insensitive), if any.
    pub fn of(path: &Path) -> Option<SourceFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "lvm" => Some(SourceFormat::Lvm),
            "tdms" => Some(SourceFormat::Tdms),
            // Delimited text: a comma, or a tab in `.tsv` and `.txt` files.
            "csv" | "tsv" | "txt" => Some(SourceFormat::Csv),
            "parquet" => Some(SourceFormat::Parquet),
            "mat" => Some(SourceFormat::Mat),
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
    /// Where the samples stand in the file, so that a bad sample found
    /// later (out of range, say) is named by its line and column.
    pub origin: Origin,
}

/// Where a recording's samples stand in its file.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum Origin {
    /// Text rows: row r of every channel is on one line. `runs` holds, for
    /// each run of consecutive data lines, its first row and that row's
    /// line (1-based); `columns` each channel's 1-based column.
    Rows {
        runs: Vec<(usize, usize)>,
        columns: Vec<usize>,
    },
    /// Binary or columnar files: samples are named by their index.
    #[default]
    Samples,
}

/// The lowest and highest sample rates accepted, Hz: below one sample in
/// 1000 s or above 1 GHz a rate is a units mistake or a corrupt header,
/// not a friction recording.
pub const SAMPLE_RATE_RANGE_HZ: (f64, f64) = (1e-3, 1e9);

/// A sample rate outside [`SAMPLE_RATE_RANGE_HZ`]; its message
/// (`expected …`) is for the caller to put after the setting or header
/// field and its value.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "expected a finite sample rate from {:e} to {:e} Hz",
    SAMPLE_RATE_RANGE_HZ.0,
    SAMPLE_RATE_RANGE_HZ.1
)]
pub struct RateOutOfRange {
    pub rate_hz: f64,
}

/// Checks a sample rate (or the rate a spacing gives) against
/// [`SAMPLE_RATE_RANGE_HZ`].
///
/// # Errors
/// [`RateOutOfRange`].
pub fn check_rate(rate_hz: f64) -> Result<(), RateOutOfRange> {
    let (lo, hi) = SAMPLE_RATE_RANGE_HZ;
    if rate_hz.is_finite() && (lo..=hi).contains(&rate_hz) {
        Ok(())
    } else {
        Err(RateOutOfRange { rate_hz })
    }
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

    /// The line and column of sample `i` of channel `channel` (its index
    /// in `channels`), for text files.
    pub fn line_of(&self, channel: usize, i: usize) -> Option<(usize, usize)> {
        let Origin::Rows { runs, columns } = &self.origin else {
            return None;
        };
        let run = runs
            .partition_point(|&(first, _)| first <= i)
            .checked_sub(1)?;
        let (first, line) = runs[run];
        Some((line + (i - first), *columns.get(channel)?))
    }

    /// Checks what every stage relies on: each channel's time axis is
    /// finite with a rate in [`SAMPLE_RATE_RANGE_HZ`] (`spacing` names the
    /// header field or setting it came from), and every sample is finite.
    ///
    /// # Errors
    /// [`AcquireError`] naming the file, the field, and for a sample its
    /// line and column (or index) and value.
    pub fn check(&self, spacing: &str) -> Result<(), AcquireError> {
        for (k, c) in self.channels.iter().enumerate() {
            if !c.t0_s.is_finite() {
                return Err(AcquireError::file(
                    &self.source,
                    format!(
                        "channel `{}`: the time of the first sample is {}; expected a finite time",
                        c.name, c.t0_s
                    ),
                ));
            }
            if let Err(e) = check_rate(1.0 / c.dt_s) {
                return Err(AcquireError::file(
                    &self.source,
                    format!(
                        "channel `{}`: {spacing} = {:e} s is a sample rate of {:e} Hz: {e}",
                        c.name,
                        c.dt_s,
                        1.0 / c.dt_s
                    ),
                ));
            }
            let end = c.t0_s + c.len() as f64 * c.dt_s;
            if !end.is_finite() {
                return Err(AcquireError::file(
                    &self.source,
                    format!(
                        "channel `{}`: {} samples from t = {} s at {} s spacing end at {end} s; \
                         expected a finite time",
                        c.name,
                        c.len(),
                        c.t0_s,
                        c.dt_s
                    ),
                ));
            }
            if let Some(i) = c.values.iter().position(|v| !v.is_finite()) {
                return Err(self.sample_error(
                    k,
                    i,
                    format!("the sample is {}; expected a finite number", c.values[i]),
                ));
            }
        }
        Ok(())
    }

    /// An error about sample `i` of channel `channel`, located in the file
    /// by line and column, or by index where the file has no lines.
    pub fn sample_error(&self, channel: usize, i: usize, message: String) -> AcquireError {
        let name = self.channels.get(channel).map_or("?", |c| c.name.as_str());
        match self.line_of(channel, i) {
            Some((line, column)) => {
                AcquireError::field(&self.source, line, column, format!("`{name}`: {message}"))
            }
            None => AcquireError::file(
                &self.source,
                format!("sample {i} of channel `{name}`: {message}"),
            ),
        }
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
