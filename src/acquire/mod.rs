//! Recordings in: LabVIEW LVM and TDMS, CSV and Parquet, read into one
//! [`Recording`]; calibration from volts to metres and radians; and a
//! virtual rig that writes realistic recordings with known truth.
//!
//! - [`recording`]: the [`Recording`] type and [`AcquireError`].
//! - [`lvm`]: LabVIEW measurement files (text), read streaming and written.
//! - [`tdms`]: NI TDMS files (binary), read streaming and written.
//! - [`tabular`]: CSV and Parquet recordings (a time column or a given rate).
//! - [`calibrate`]: volts → physical units with the rig's channels, range
//!   checks, tare.
//! - [`emulate`]: the virtual rig.

pub mod calibrate;
pub mod emulate;
pub mod lvm;
pub mod mat;
pub mod recording;
pub mod tabular;
pub mod tdms;

use std::path::Path;

pub use recording::{
    check_rate, AcquireError, Channel, Origin, Progress, Recording, SourceFormat,
    SAMPLE_RATE_RANGE_HZ,
};

/// How to read a recording whose file does not say everything itself.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReadOptions {
    /// Sample rate for tables without a time column (and TDMS channels
    /// without `wf_increment`).
    pub sample_rate_hz: Option<f64>,
    /// The time column of a table (default: `t`, `time` or `time_s` if
    /// present).
    pub time_column: Option<String>,
    /// What calibration does with readings outside a channel's
    /// `range_volts`.
    pub repair: calibrate::Repair,
    /// Tables: read the rows from this time on, s (the time column's), for
    /// a recording whose start is not uniformly sampled or not wanted.
    pub from_s: Option<f64>,
}

/// Reads a recording, choosing the reader by the file's extension
/// (`.lvm`, `.tdms`, `.csv`, `.parquet`).
///
/// ```
/// use frictionlab::acquire::{read, ReadOptions};
/// let path = std::path::Path::new("recordings/belt_positive.lvm");
/// let rec = read(path, &ReadOptions::default(), None)?;
/// let laser = rec.channel("Laser")?;
/// assert_eq!(laser.len(), rec.channels[0].len());
/// println!("{} samples at {} Hz", laser.len(), 1.0 / laser.dt_s);
/// # Ok::<(), frictionlab::acquire::AcquireError>(())
/// ```
///
/// Every recording it returns has passed [`Recording::check`]: finite
/// time axes with a plausible rate and finite samples.
///
/// # Errors
/// [`AcquireError`] naming the file (and line and column where the format
/// has them).
pub fn read(
    path: &Path,
    options: &ReadOptions,
    progress: Option<Progress>,
) -> Result<Recording, AcquireError> {
    if let Some(fs) = options.sample_rate_hz {
        if let Err(e) = check_rate(fs) {
            return Err(AcquireError::file(
                path,
                format!("sample rate {fs:e} Hz asked for: {e}"),
            ));
        }
    }
    if options.from_s.is_some()
        && !matches!(
            SourceFormat::of(path),
            Some(SourceFormat::Csv | SourceFormat::Parquet)
        )
    {
        return Err(AcquireError::file(
            path,
            "from_s applies to tables (.csv, .tsv, .txt, .parquet) with a time column",
        ));
    }
    if let Some(from) = options.from_s.filter(|f| !f.is_finite()) {
        return Err(AcquireError::file(
            path,
            format!("from_s = {from}: expected a finite time in s"),
        ));
    }
    let (recording, spacing) = match SourceFormat::of(path) {
        Some(SourceFormat::Csv | SourceFormat::Parquet) => (
            tabular::read_table(path, options)?,
            if options.sample_rate_hz.is_some() {
                "the spacing of the sample rate given"
            } else {
                "the time column's spacing"
            },
        ),
        Some(SourceFormat::Lvm) => (lvm::read_lvm(path, progress)?, "`Delta_X`"),
        Some(SourceFormat::Mat) => (
            mat::read_mat(path, options)?,
            if options.sample_rate_hz.is_some() {
                "the spacing of the sample rate given"
            } else {
                "the time variable's spacing"
            },
        ),
        Some(SourceFormat::Tdms) => (
            tdms::read_tdms(path, options.sample_rate_hz.map(|fs| 1.0 / fs), progress)?,
            "`wf_increment`",
        ),
        None => {
            return Err(AcquireError::file(
                path,
                "unsupported extension; expected .lvm, .tdms, .csv (or tab-separated .tsv, .txt), .parquet or .mat",
            ))
        }
    };
    recording.check(spacing)?;
    Ok(recording)
}
