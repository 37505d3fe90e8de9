//! CSV and Parquet recordings: one column per channel, sampled uniformly,
//! with a time column or a sample rate given by the user.

use std::collections::BTreeMap;
use std::path::Path;

use super::{AcquireError, Channel, Origin, ReadOptions, Recording, SourceFormat};
use crate::table::{f64_column, TableError};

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

/// The factor to seconds of a time column named `name`, if the name says
/// it is one: `t` or `time` alone (seconds), or with a unit after `_`, or
/// in parentheses or brackets (`t_s`, `time_ms`, `Time (s)`, `t [µs]`),
/// case-insensitive. Units: s, sec, seconds; ms; us, µs; min.
pub fn time_column_scale(name: &str) -> Option<f64> {
    let lower = name.trim().to_lowercase();
    let (base, unit) = if let Some(open) = lower.find(['(', '[']) {
        let close = lower[open + 1..].find([')', ']'])? + open + 1;
        if !lower[close + 1..].trim().is_empty() {
            return None;
        }
        (lower[..open].trim(), Some(lower[open + 1..close].trim()))
    } else if let Some((b, u)) = lower.split_once('_') {
        (b, Some(u))
    } else {
        (lower.as_str(), None)
    };
    if !matches!(base, "t" | "time") {
        return None;
    }
    match unit {
        None => Some(1.0),
        Some("s" | "sec" | "secs" | "second" | "seconds") => Some(1.0),
        Some("ms" | "msec" | "millisecond" | "milliseconds") => Some(1e-3),
        Some("us" | "µs" | "μs" | "microsecond" | "microseconds") => Some(1e-6),
        Some("min" | "minute" | "minutes") => Some(60.0),
        Some(_) => None,
    }
}

/// Reads a CSV (header row) or Parquet recording.
///
/// Time: the column `options.time_column`, else the first whose name says
/// it is one ([`time_column_scale`]: `t`, `time`, `time_s`, `t_ms`,
/// `Time (s)`, …; a unit other than seconds is converted), else samples at
/// `options.sample_rate_hz`. A time column must be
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
    let df = crate::table::read(path).map_err(|e| AcquireError::file(path, e.to_string()))?;
    let names: Vec<String> = df.names().into_iter().map(str::to_string).collect();
    if df.rows() == 0 {
        return Err(AcquireError::file(path, "no data rows"));
    }
    let time_name = time_column(path, options, &names)?;
    let (df, first_row) = match options.from_s {
        None => (df, 0),
        Some(from) => {
            let Some(name) = &time_name else {
                return Err(AcquireError::file(
                    path,
                    "from_s: a time column is needed to read from a time on",
                ));
            };
            let scale = time_column_scale(name).unwrap_or(1.0);
            let t = f64_column(&df, name, path).map_err(|e| from_table_error(path, e, &names))?;
            let Some(a) = t.iter().position(|v| v * scale >= from) else {
                return Err(AcquireError::file(
                    path,
                    format!("from_s = {from} s: the recording ends before it"),
                ));
            };
            (df.rows_from(a), a)
        }
    };
    let grid = time_grid(path, options, &df, &names, time_name.as_ref())?;
    let (channels, skipped) = numeric_columns(path, &df, &names, time_name.as_ref(), grid)?;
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
    // Row r (0-based) of a CSV is on line r + 2, under its header; a
    // Parquet file has no lines, so its samples are named by index.
    let origin = match format {
        SourceFormat::Csv => Origin::Rows {
            runs: vec![(0, first_row + 2)],
            columns: channels
                .iter()
                .map(|c| names.iter().position(|n| *n == c.name).map_or(0, |i| i + 1))
                .collect(),
        },
        _ => Origin::Samples,
    };
    Ok(Recording {
        source: path.to_path_buf(),
        format,
        segments: 1,
        metadata,
        channels,
        origin,
    })
}

/// The column names, quoted and listed for a message.
fn listed(names: &[String]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The time column: the one the options name, none when they give the
/// sample rate, else the first column whose name says time.
fn time_column(
    path: &Path,
    options: &ReadOptions,
    names: &[String],
) -> Result<Option<String>, AcquireError> {
    Ok(match &options.time_column {
        Some(name) => {
            if !names.contains(name) {
                return Err(AcquireError::MissingChannel {
                    path: path.to_path_buf(),
                    name: name.clone(),
                    available: listed(names),
                });
            }
            Some(name.clone())
        }
        None if options.sample_rate_hz.is_some() => None,
        None => names
            .iter()
            .find(|n| time_column_scale(n).is_some())
            .cloned(),
    })
}

/// The sample grid (t0, dt), s: the time column's, or the options' sample
/// rate from t = 0.
fn time_grid(
    path: &Path,
    options: &ReadOptions,
    df: &crate::table::Table,
    names: &[String],
    time_name: Option<&String>,
) -> Result<(f64, f64), AcquireError> {
    Ok(match time_name {
        Some(name) => {
            let scale = time_column_scale(name).unwrap_or(1.0);
            let mut t = f64_column(df, name, path).map_err(|e| from_table_error(path, e, names))?;
            if scale != 1.0 {
                t.iter_mut().for_each(|v| *v *= scale);
            }
            let column = names.iter().position(|n| n == name).map_or(0, |i| i + 1);
            time_spacing(&t).map_err(|(i, m)| match i {
                Some(i) => AcquireError::field(path, i + 2, column, m),
                None => AcquireError::file(path, m),
            })?
        }
        None => match options.sample_rate_hz {
            Some(fs) => (0.0, 1.0 / fs),
            None => {
                return Err(AcquireError::file(
                    path,
                    format!(
                        "no time column (`t`, `time`, `t_s`, `Time (s)`, …) among its columns {}; \
                         name the time column (time_column) or give the sample rate \
                         (sample_rate_hz)",
                        listed(names)
                    ),
                ))
            }
        },
    })
}

/// Every column but the time as a channel on the grid `(t0_s, dt_s)`, and
/// the text columns skipped.
fn numeric_columns(
    path: &Path,
    df: &crate::table::Table,
    names: &[String],
    time_name: Option<&String>,
    (t0_s, dt_s): (f64, f64),
) -> Result<(Vec<Channel>, Vec<String>), AcquireError> {
    let mut channels = Vec::new();
    let mut skipped = Vec::new();
    for name in names.iter().filter(|n| Some(*n) != time_name) {
        match f64_column(df, name, path) {
            Ok(values) => channels.push(Channel {
                name: name.clone(),
                unit: None,
                t0_s,
                dt_s,
                values,
            }),
            Err(_) if df.column(name).is_some_and(crate::table::Column::is_text) => {
                skipped.push(name.clone());
            }
            Err(e) => return Err(from_table_error(path, e, names)),
        }
    }
    Ok((channels, skipped))
}

/// t0 and the mean spacing of a time column, checked strictly increasing
/// and uniform (every step within 2 % of the first); the error names the
/// 0-based sample at fault, if one is.
/// Where the steps of `t` are uniform from some row to the end (over at
/// least half the rows), a hint to read from there.
fn uniform_tail_hint(t: &[f64]) -> String {
    let n = t.len();
    let last = t[n - 1] - t[n - 2];
    let mut start = n - 2;
    while start > 0 && ((t[start] - t[start - 1]) - last).abs() <= SPACING_TOLERANCE * last {
        start -= 1;
    }
    if start > 0 && n - start >= n / 2 {
        format!(
            "; from t = {} s on the steps are uniform ({} of the {n} rows): read from there with `from_s` (`--from-s {}`)",
            t[start],
            n - start,
            t[start]
        )
    } else {
        String::new()
    }
}

pub(crate) fn time_spacing(t: &[f64]) -> Result<(f64, f64), (Option<usize>, String)> {
    if t.len() < 2 {
        return Err((None, "a time column needs at least two rows".into()));
    }
    for i in 1..t.len() {
        if t[i] <= t[i - 1] {
            return Err((
                Some(i),
                format!("time {} does not increase (previous {})", t[i], t[i - 1]),
            ));
        }
    }
    let first = t[1] - t[0];
    for i in 2..t.len() {
        let step = t[i] - t[i - 1];
        if (step - first).abs() > SPACING_TOLERANCE * first {
            return Err((
                Some(i),
                format!(
                    "time step {step} s differs from the first step {first} s: not uniformly sampled{}",
                    uniform_tail_hint(t)
                ),
            ));
        }
    }
    Ok((t[0], (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_columns_are_recognised_with_their_units() {
        for (name, scale) in [
            ("t", 1.0),
            ("time", 1.0),
            ("Time", 1.0),
            ("t_s", 1.0),
            ("time_s", 1.0),
            ("Time (s)", 1.0),
            ("time(s)", 1.0),
            ("t [s]", 1.0),
            ("Time (sec)", 1.0),
            ("t_ms", 1e-3),
            ("Time (ms)", 1e-3),
            ("t [µs]", 1e-6),
            ("time_min", 60.0),
        ] {
            assert_eq!(time_column_scale(name), Some(scale), "{name}");
        }
        for name in [
            "force_over_weight",
            "timestamp",
            "t_x",
            "Time (V)",
            "tension",
            "time (s) 2",
        ] {
            assert_eq!(time_column_scale(name), None, "{name}");
        }
    }

    #[test]
    fn a_time_column_in_milliseconds_gives_the_rate_in_hertz() {
        let dir = std::env::temp_dir().join(format!("frictionlab-tab-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("ms.csv");
        let mut text = String::from("Time (ms),force\n");
        for k in 0..100 {
            text.push_str(&format!("{},{}\n", 10.0 + 0.5 * k as f64, (k as f64).sin()));
        }
        std::fs::write(&path, text).unwrap();
        let rec = read_table(&path, &ReadOptions::default()).unwrap();
        let c = rec.channel("force").unwrap();
        // 0.5 ms spacing is 2 kHz; the clock starts at 10 ms.
        assert!((c.dt_s - 5e-4).abs() < 1e-12, "{}", c.dt_s);
        assert!((c.t0_s - 0.01).abs() < 1e-12, "{}", c.t0_s);
        assert_eq!(rec.metadata["time_column"], "Time (ms)");
        std::fs::remove_dir_all(&dir).ok();
    }
}
