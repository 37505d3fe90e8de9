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
pub mod recording;
pub mod tabular;
pub mod tdms;

use std::path::Path;

pub use recording::{AcquireError, Channel, Progress, Recording, SourceFormat};

/// How to read a recording whose file does not say everything itself.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReadOptions {
    /// Sample rate for tables without a time column (and TDMS channels
    /// without `wf_increment`).
    pub sample_rate_hz: Option<f64>,
    /// The time column of a table (default: `t`, `time` or `time_s` if
    /// present).
    pub time_column: Option<String>,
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
/// # Errors
/// [`AcquireError`] naming the file (and line and column where the format
/// has them).
pub fn read(
    path: &Path,
    options: &ReadOptions,
    progress: Option<Progress>,
) -> Result<Recording, AcquireError> {
    if let Some(fs) = options.sample_rate_hz {
        if !(fs.is_finite() && fs > 0.0) {
            return Err(AcquireError::file(
                path,
                format!("sample rate {fs} Hz: expected a finite rate > 0"),
            ));
        }
    }
    match SourceFormat::of(path) {
        Some(SourceFormat::Csv | SourceFormat::Parquet) => tabular::read_table(path, options),
        Some(SourceFormat::Lvm) => lvm::read_lvm(path, progress),
        Some(SourceFormat::Tdms) => {
            tdms::read_tdms(path, options.sample_rate_hz.map(|fs| 1.0 / fs), progress)
        }
        None => Err(AcquireError::file(
            path,
            "unsupported extension; expected .lvm, .tdms, .csv or .parquet",
        )),
    }
}
