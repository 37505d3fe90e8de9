//! CSV and Parquet recordings: one column per channel, sampled uniformly,
//! with a time column or a sample rate given by the user.

use std::collections::BTreeMap;
use std::path::Path;

use super::{AcquireError, Channel, ReadOptions, Recording, SourceFormat};
use crate::table::{f64_column, read_frame, TableError};

/// Relative tolerance on the sample spacing of a time column: timestamps
/// written with 6 decimals at 10 kHz vary by about 1e−6 s around 1e−4 s.
const SPACING_TOLERANCE: f64 = 2e-2;

fn from_table_error(path: &Path, e: TableError, columns: &[String]) -> AcquireError {
    match e {
        TableError::Value {
            column,
            row,
            message,
            ..
        } => {
            let index = columns
                .iter()
                .position(|c| *c == column)
                .map_or(0, |i| i + 1);
            // Row r (1-based, header excluded) is on line r + 1 of a CSV.
            AcquireError::field(path, row + 1, index, format!("`{column}`: {message}"))
        }
        other => AcquireError::file(path, other.to_string()),
    }
}

/// Reads a CSV (header row) or Parquet recording.
///
/// Time: the column `options.time_column`, else one named `t`, `time` or
/// `time_s`, else samples at `options.sample_rate_hz`. A time column must be
/// finite, strictly increasing and uniform (every step within 2 % of the
/// first; the spacing used is the mean);
/// every other numeric column becomes a channel. Columns with no numeric
/// value at all (labels such as a `phase` column) are skipped and listed in
/// the metadata as `skipped_columns`; a column that is numeric but has an
/// empty or non-numeric field is an error naming its line and column.
///
/// # Errors
/// [`AcquireError`] naming the file, line and column.
pub fn read_table(path: &Path, options: &ReadOptions) -> Result<Recording, AcquireError> {
    let format = SourceFormat::of(path).unwrap_or(SourceFormat::Csv);
    let df = read_frame(path).map_err(|e| AcquireError::file(path, e.to_string()))?;
    let names: Vec<String> = df
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    if df.height() == 0 {
        return Err(AcquireError::file(path, "no data rows"));
    }
    let time_name = match &options.time_column {
        Some(name) => {
            if !names.contains(name) {
                return Err(AcquireError::MissingChannel {
                    path: path.to_path_buf(),
                    name: name.clone(),
                    available: names
                        .iter()
                        .map(|n| format!("`{n}`"))
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
            Some(name.clone())
        }
        None if options.sample_rate_hz.is_some() => None,
        None => names
            .iter()
            .find(|n| matches!(n.as_str(), "t" | "time" | "time_s"))
            .cloned(),
    };
    let (t0_s, dt_s) = match &time_name {
        Some(name) => {
            let t = f64_column(&df, name, path).map_err(|e| from_table_error(path, e, &names))?;
            time_spacing(
                path,
                &t,
                names.iter().position(|n| n == name).map_or(0, |i| i + 1),
            )?
        }
        None => {
            match options.sample_rate_hz {
                Some(fs) => (0.0, 1.0 / fs),
                None => return Err(AcquireError::file(
                    path,
                    "no time column (`t`, `time` or `time_s`); name one or give the sample rate",
                )),
            }
        }
    };

    let mut channels = Vec::new();
    let mut skipped = Vec::new();
    for name in names.iter().filter(|n| Some(*n) != time_name.as_ref()) {
        match f64_column(&df, name, path) {
            Ok(values) => channels.push(Channel {
                name: name.clone(),
                unit: None,
                t0_s,
                dt_s,
                values,
            }),
            Err(e) if is_text_column(&df, name) => {
                let _ = e;
                skipped.push(name.clone());
            }
            Err(e) => return Err(from_table_error(path, e, &names)),
        }
    }
    if channels.is_empty() {
        return Err(AcquireError::file(path, "no numeric channel columns"));
    }
    let mut metadata = BTreeMap::new();
    if let Some(t) = &time_name {
        metadata.insert("time_column".to_string(), t.clone());
    }
    if !skipped.is_empty() {
        metadata.insert("skipped_columns".to_string(), skipped.join(","));
    }
    Ok(Recording {
        source: path.to_path_buf(),
        format,
        segments: 1,
        metadata,
        channels,
    })
}

/// A column none of whose values reads as a number.
fn is_text_column(df: &polars::prelude::DataFrame, name: &str) -> bool {
    use polars::prelude::DataType;
    let Ok(column) = df.column(name) else {
        return false;
    };
    let series = column.as_materialized_series();
    if series.dtype() != &DataType::String {
        return false;
    }
    series
        .cast(&DataType::Float64)
        .map(|s| s.null_count() == s.len())
        .unwrap_or(true)
}

/// t0 and the mean spacing of a time column, checked strictly increasing
/// and uniform (every step within 2 % of the first).
fn time_spacing(path: &Path, t: &[f64], column: usize) -> Result<(f64, f64), AcquireError> {
    if t.len() < 2 {
        return Err(AcquireError::file(
            path,
            "a time column needs at least two rows",
        ));
    }
    for i in 1..t.len() {
        if t[i] <= t[i - 1] {
            return Err(AcquireError::field(
                path,
                i + 2,
                column,
                format!("time {} does not increase (previous {})", t[i], t[i - 1]),
            ));
        }
    }
    let first = t[1] - t[0];
    for i in 2..t.len() {
        let step = t[i] - t[i - 1];
        if (step - first).abs() > SPACING_TOLERANCE * first {
            return Err(AcquireError::field(
                path,
                i + 2,
                column,
                format!("time step {step} s differs from the first step {first} s: not uniformly sampled"),
            ));
        }
    }
    Ok((t[0], (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64))
}
