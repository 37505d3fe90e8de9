//! `frictionlab inspect`, `emulate` and `calibrate`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::acquire::calibrate::{calibrate_with as calibrate_recording, RangeReport};
use crate::acquire::emulate::{emulate as run_emulation, EmulateSpec, Truth};
use crate::acquire::{self, AcquireError, ReadOptions, Recording, SourceFormat};
use crate::error::Result;
use crate::model::rig::RigFile;
use crate::table::{write_atomically, Column, Table};

/// One channel as `inspect` shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelSummary {
    pub name: String,
    pub unit: Option<String>,
    pub samples: usize,
    pub sample_rate_hz: f64,
    pub t0_s: f64,
    pub first: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
}

/// `inspect`: what a recording holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InspectReport {
    pub file: PathBuf,
    pub format: &'static str,
    pub segments: usize,
    pub metadata: BTreeMap<String, String>,
    pub channels: Vec<ChannelSummary>,
}

impl InspectReport {
    pub fn of(rec: &Recording) -> InspectReport {
        let channels = rec
            .channels
            .iter()
            .map(|c| ChannelSummary {
                name: c.name.clone(),
                unit: c.unit.clone(),
                samples: c.len(),
                sample_rate_hz: c.sample_rate_hz(),
                t0_s: c.t0_s,
                first: c.values.first().copied(),
                min: c.values.iter().copied().reduce(f64::min),
                max: c.values.iter().copied().reduce(f64::max),
            })
            .collect();
        InspectReport {
            file: rec.source.clone(),
            format: rec.format.as_str(),
            segments: rec.segments,
            metadata: rec.metadata.clone(),
            channels,
        }
    }

    /// A table for terminals.
    pub fn text(&self) -> String {
        let mut out = format!(
            "{} ({}, {} segment{})\n",
            self.file.display(),
            self.format,
            self.segments,
            if self.segments == 1 { "" } else { "s" }
        );
        out.push_str(&format!(
            "  {:<24} {:<8} {:>10} {:>12} {:>14} {:>14} {:>14}\n",
            "channel", "unit", "samples", "rate Hz", "first", "min", "max"
        ));
        let num = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.6}"));
        for c in &self.channels {
            out.push_str(&format!(
                "  {:<24} {:<8} {:>10} {:>12.3} {:>14} {:>14} {:>14}\n",
                c.name,
                c.unit.as_deref().unwrap_or("-"),
                c.samples,
                c.sample_rate_hz,
                num(c.first),
                num(c.min),
                num(c.max)
            ));
        }
        out
    }
}

/// Reads a recording, with a progress callback when one is given.
///
/// # Errors
/// [`Error::Acquire`] naming the file, line and column.
pub fn read(
    path: &Path,
    options: &ReadOptions,
    progress: Option<acquire::Progress>,
) -> Result<Recording> {
    Ok(acquire::read(path, options, progress)?)
}

/// `inspect FILE`.
///
/// # Errors
/// As [`read`].
pub fn inspect(
    path: &Path,
    options: &ReadOptions,
    progress: Option<acquire::Progress>,
) -> Result<InspectReport> {
    Ok(InspectReport::of(&read(path, options, progress)?))
}

/// Writes a recording by the extension of `path`: `.csv`/`.parquet` (a `t`
/// column and one per channel), `.lvm`, `.tdms`. Atomic.
///
/// # Errors
/// [`Error`] for an unknown extension, channels of different sampling
/// in a table, or I/O failure.
pub fn write_recording(path: &Path, rec: &Recording) -> Result<()> {
    match SourceFormat::of(path) {
        Some(SourceFormat::Csv | SourceFormat::Parquet) => {
            let first = rec
                .channels
                .first()
                .ok_or_else(|| AcquireError::file(path, "a recording without channels"))?;
            for c in &rec.channels {
                if c.len() != first.len() || c.dt_s != first.dt_s || c.t0_s != first.t0_s {
                    return Err(AcquireError::file(
                        path,
                        format!("channel `{}` is sampled differently from `{}`; a table needs one time base", c.name, first.name),
                    )
                    .into());
                }
            }
            let t: Vec<f64> = (0..first.len()).map(|i| first.time(i)).collect();
            let mut table = Table::new().with("t", Column::F64(t));
            for c in &rec.channels {
                table = table.with(&c.name, Column::F64(c.values.clone()));
            }
            Ok(table.write(path)?)
        }
        Some(format @ (SourceFormat::Lvm | SourceFormat::Tdms)) => {
            write_atomically(path, |file| {
                let w = std::io::BufWriter::new(file);
                match format {
                    SourceFormat::Lvm => acquire::lvm::write_lvm(w, rec),
                    _ => acquire::tdms::write_tdms(w, rec),
                }
            })?;
            Ok(())
        }
        Some(SourceFormat::Mat) => Err(AcquireError::file(
            path,
            "frictionlab reads .mat recordings but does not write them; expected .lvm, .tdms, \
             .csv or .parquet",
        )
        .into()),
        None => Err(AcquireError::file(
            path,
            "unsupported extension; expected .lvm, .tdms, .csv or .parquet",
        )
        .into()),
    }
}

/// What `emulate` wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EmulateReport {
    pub recording: PathBuf,
    pub truth: PathBuf,
    pub samples: usize,
    pub channels: Vec<String>,
    pub events: BTreeMap<&'static str, u64>,
    pub stick_fraction: f64,
}

/// The truth file beside `out`: `FILE.truth.json`.
pub fn truth_path(out: &Path) -> PathBuf {
    let mut name = out
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".truth.json");
    out.with_file_name(name)
}

/// `emulate`: runs the virtual rig and writes the recording and its truth.
///
/// # Errors
/// [`Error`] for bad settings, a failed simulation or I/O; nothing is
/// written then.
pub fn emulate(spec: &EmulateSpec, out: &Path) -> Result<EmulateReport> {
    check_recording_path(out)?;
    let emulated = run_emulation(spec)?;
    let Truth {
        ref events,
        stick_fraction,
        ..
    } = emulated.truth;
    write_emulated(
        out,
        &emulated.recording,
        &emulated.truth,
        events.clone(),
        stick_fraction,
    )
}

/// Refuses an output path that is not a recording format.
///
/// # Errors
/// [`Error::Acquire`] naming the file.
pub(crate) fn check_recording_path(out: &Path) -> Result<()> {
    if SourceFormat::of(out).is_none() {
        return Err(AcquireError::file(
            out,
            "unsupported extension; expected .lvm, .tdms, .csv or .parquet",
        )
        .into());
    }
    Ok(())
}

/// Writes an emulated recording and its truth beside it, and says so.
///
/// # Errors
/// [`Error`] for I/O.
pub(crate) fn write_emulated(
    out: &Path,
    recording: &Recording,
    truth: &impl Serialize,
    events: BTreeMap<&'static str, u64>,
    stick_fraction: f64,
) -> Result<EmulateReport> {
    let truth_file = truth_path(out);
    let json = serde_json::to_string_pretty(truth).expect("the truth serialises");
    write_recording(out, recording)?;
    super::write_bytes(&truth_file, json.as_bytes())?;
    Ok(EmulateReport {
        recording: out.to_path_buf(),
        truth: truth_file,
        samples: recording.channels[0].len(),
        channels: recording.channels.iter().map(|c| c.name.clone()).collect(),
        events,
        stick_fraction,
    })
}

/// What `calibrate` wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrateReport {
    pub recording: PathBuf,
    pub output: PathBuf,
    pub samples: usize,
    pub sample_rate_hz: f64,
    pub displacement_offset_volts: f64,
    pub angle_offset_volts: Option<f64>,
    pub out_of_range: Vec<RangeReport>,
}

/// `calibrate`: volts to `t, x, phi, y` (SI units) with the rig's channels.
///
/// # Errors
/// [`Error`] naming the file, channel or rig field at fault.
pub fn calibrate(
    recording: &Path,
    rig_path: &Path,
    tare_s: Option<f64>,
    options: &ReadOptions,
    output: &Path,
    progress: Option<acquire::Progress>,
) -> Result<CalibrateReport> {
    crate::table::Format::of(output)?;
    let rig = RigFile::read(rig_path)?;
    rig.physical(rig_path)?;
    let rec = read(recording, options, progress)?;
    let cal = calibrate_recording(&rec, &rig, tare_s, options.repair)?;
    let mut table = Table::new()
        .with("t", Column::F64(cal.times()))
        .with("x", Column::F64(cal.x_m.clone()));
    if let (Some(phi), Some(y)) = (&cal.phi_rad, &cal.y_m) {
        table = table
            .with("phi", Column::F64(phi.clone()))
            .with("y", Column::F64(y.clone()));
    }
    table.write(output)?;
    Ok(CalibrateReport {
        recording: recording.to_path_buf(),
        output: output.to_path_buf(),
        samples: cal.len(),
        sample_rate_hz: 1.0 / cal.dt_s,
        displacement_offset_volts: cal.displacement_offset_volts,
        angle_offset_volts: cal.angle_offset_volts,
        out_of_range: cal.out_of_range,
    })
}
