//! Result tables (trajectories, events, sweeps) written as CSV or Parquet,
//! chosen by the file's extension. Every file is written to a temporary
//! file beside the target and renamed into place, so a failed or
//! interrupted run never leaves a partly written output.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Errors writing a table.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error("{path}: unsupported extension; expected .csv or .parquet")]
    Extension { path: PathBuf },
    #[error("{path}: {message}")]
    Write { path: PathBuf, message: String },
    #[error("{path}: cannot read: {message}")]
    Read { path: PathBuf, message: String },
    #[error("{path}: no column `{name}`; the file has {available}")]
    MissingColumn {
        path: PathBuf,
        name: String,
        available: String,
    },
    #[error("{path}: column `{column}`, row {row}: {message}")]
    Value {
        path: PathBuf,
        column: String,
        row: usize,
        message: String,
    },
    #[error("{path}: column `{name}` already exists; choose another output name")]
    Exists { path: PathBuf, name: String },
    #[error("table: column `{name}` has {len} rows, expected {expected}")]
    Ragged {
        name: String,
        len: usize,
        expected: usize,
    },
}

/// One column of a table.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    F64(Vec<f64>),
    Str(Vec<&'static str>),
    /// Free text (quoted in CSV when it needs to be).
    Text(Vec<String>),
}

impl Column {
    fn len(&self) -> usize {
        match self {
            Column::F64(v) => v.len(),
            Column::Str(v) => v.len(),
            Column::Text(v) => v.len(),
        }
    }
}

/// Named columns of equal length.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    pub columns: Vec<(String, Column)>,
}

/// File formats by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Csv,
    Parquet,
}

impl Format {
    /// `csv` or `parquet`.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::Parquet => "parquet",
        }
    }

    /// The format a path's extension names.
    ///
    /// # Errors
    /// [`TableError::Extension`] for anything but `.csv` and `.parquet`.
    pub fn of(path: &Path) -> Result<Format, TableError> {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("csv") => Ok(Format::Csv),
            Some(e) if e.eq_ignore_ascii_case("parquet") => Ok(Format::Parquet),
            _ => Err(TableError::Extension {
                path: path.to_path_buf(),
            }),
        }
    }
}

impl Table {
    pub fn new() -> Table {
        Table::default()
    }

    /// Adds a column (builder style).
    pub fn with(mut self, name: &str, column: Column) -> Table {
        self.columns.push((name.to_string(), column));
        self
    }

    /// The numbers of column `name`, if it is a column of numbers.
    pub fn f64(&self, name: &str) -> Option<&[f64]> {
        self.columns.iter().find_map(|(n, c)| match c {
            Column::F64(v) if n == name => Some(v.as_slice()),
            _ => None,
        })
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |(_, c)| c.len())
    }

    fn check(&self) -> Result<(), TableError> {
        let n = self.rows();
        for (name, c) in &self.columns {
            if c.len() != n {
                return Err(TableError::Ragged {
                    name: name.clone(),
                    len: c.len(),
                    expected: n,
                });
            }
        }
        Ok(())
    }

    /// Writes the table to `path` (CSV or Parquet by extension), atomically.
    ///
    /// # Errors
    /// [`TableError`] for an unknown extension, ragged columns or I/O failure.
    pub fn write(&self, path: &Path) -> Result<(), TableError> {
        let format = Format::of(path)?;
        self.check()?;
        write_atomically(path, |file| match format {
            Format::Csv => self.write_csv(file).map_err(|e| e.to_string()),
            Format::Parquet => self.write_parquet(file).map_err(|e| e.to_string()),
        })
    }

    /// The one CSV writer of frictionlab: a header row, then one record per
    /// row; numbers in the shortest form that reads back to the same f64
    /// (`{:?}`, with an exponent when that is shorter), text quoted where
    /// it needs to be (the `csv` crate's rules, RFC 4180).
    fn write_csv(&self, file: File) -> Result<(), csv::Error> {
        let mut w = csv::WriterBuilder::new().from_writer(BufWriter::new(file));
        w.write_record(self.columns.iter().map(|(n, _)| n.as_str()))?;
        let mut number = String::new();
        for r in 0..self.rows() {
            for (_, c) in &self.columns {
                match c {
                    Column::F64(v) => {
                        use std::fmt::Write as _;
                        number.clear();
                        let _ = write!(number, "{:?}", v[r]);
                        w.write_field(&number)?;
                    }
                    Column::Str(v) => w.write_field(v[r])?,
                    Column::Text(v) => w.write_field(&v[r])?,
                }
            }
            w.write_record(None::<&[u8]>)?;
        }
        w.flush()?;
        Ok(())
    }

    /// The table of a polars frame: its `f64` columns as numbers (a null
    /// as NaN), every other column as text (a null as an empty field).
    ///
    /// # Errors
    /// [`TableError::Write`] naming `path` (the file it is for) when a
    /// column cannot be read.
    pub fn from_frame(df: &polars::prelude::DataFrame, path: &Path) -> Result<Table, TableError> {
        use polars::prelude::{AnyValue, DataType};
        let err = |name: &str, e: &dyn std::fmt::Display| TableError::Write {
            path: path.to_path_buf(),
            message: format!("column `{name}`: {e}"),
        };
        let mut table = Table::new();
        for col in df.columns() {
            let name = col.name().as_str();
            let column = if col.dtype() == &DataType::Float64 {
                let values = col.f64().map_err(|e| err(name, &e))?;
                Column::F64(values.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
            } else {
                let mut text = Vec::with_capacity(col.len());
                for i in 0..col.len() {
                    let value = col.get(i).map_err(|e| err(name, &e))?;
                    text.push(match value {
                        AnyValue::Null => String::new(),
                        v => v.get_str().map_or_else(|| v.to_string(), str::to_string),
                    });
                }
                Column::Text(text)
            };
            table.columns.push((name.to_string(), column));
        }
        Ok(table)
    }

    fn write_parquet(&self, file: File) -> Result<(), polars::prelude::PolarsError> {
        use polars::prelude::{Column as PColumn, DataFrame, ParquetWriter};
        let cols: Vec<PColumn> = self
            .columns
            .iter()
            .map(|(name, c)| match c {
                Column::F64(v) => PColumn::new(name.as_str().into(), v.as_slice()),
                Column::Str(v) => PColumn::new(name.as_str().into(), v.as_slice()),
                Column::Text(v) => PColumn::new(name.as_str().into(), v.as_slice()),
            })
            .collect();
        let mut df = DataFrame::new(self.rows(), cols)?;
        ParquetWriter::new(BufWriter::new(file))
            .finish(&mut df)
            .map(|_| ())
    }
}

/// Reads a whole CSV (header row, comma separated; tab separated for `.tsv`
/// and `.txt`) or Parquet file.
///
/// # Errors
/// [`TableError`] naming the file.
pub fn read_frame(path: &Path) -> Result<polars::prelude::DataFrame, TableError> {
    use polars::prelude::{CsvReadOptions, ParquetReader, SerReader};
    let err = |e: &dyn std::fmt::Display| TableError::Read {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if matches!(ext.as_deref(), Some("tsv" | "txt")) {
        // Tab-separated text (a DAQ's or LabVIEW's export, say).
        return CsvReadOptions::default()
            .with_has_header(true)
            .with_infer_schema_length(None)
            .map_parse_options(|o| o.with_separator(b'\t'))
            .try_into_reader_with_file_path(Some(path.to_path_buf()))
            .and_then(|r| r.finish())
            .map_err(|e| err(&e));
    }
    match Format::of(path)? {
        Format::Csv => CsvReadOptions::default()
            .with_has_header(true)
            .with_infer_schema_length(None)
            .try_into_reader_with_file_path(Some(path.to_path_buf()))
            .and_then(|r| r.finish())
            .map_err(|e| err(&e)),
        Format::Parquet => {
            let file = File::open(path).map_err(|e| err(&e))?;
            ParquetReader::new(file).finish().map_err(|e| err(&e))
        }
    }
}

/// One column of `df` (read from `path`) as finite f64 values.
///
/// # Errors
/// [`TableError::MissingColumn`] listing the columns there are;
/// [`TableError::Value`] naming the row (1-based, header excluded) of the
/// first empty, non-numeric or non-finite value.
pub fn f64_column(
    df: &polars::prelude::DataFrame,
    name: &str,
    path: &Path,
) -> Result<Vec<f64>, TableError> {
    use polars::prelude::DataType;
    let column = df.column(name).map_err(|_| TableError::MissingColumn {
        path: path.to_path_buf(),
        name: name.to_string(),
        available: df
            .get_column_names()
            .iter()
            .map(|n| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", "),
    })?;
    let value_err = |row: usize, message: String| TableError::Value {
        path: path.to_path_buf(),
        column: name.to_string(),
        row: row + 1,
        message,
    };
    let original = column.as_materialized_series();
    let cast = original
        .cast(&DataType::Float64)
        .map_err(|e| value_err(0, e.to_string()))?;
    let values = cast.f64().map_err(|e| value_err(0, e.to_string()))?;
    let mut out = Vec::with_capacity(values.len());
    for (row, v) in values.iter().enumerate() {
        match v {
            Some(x) if x.is_finite() => out.push(x),
            Some(x) => return Err(value_err(row, format!("{x} is not a finite number"))),
            None => {
                let raw = original.get(row).map(|a| a.to_string()).unwrap_or_default();
                let message = if raw == "null" || raw.is_empty() {
                    "empty field; expected a number".to_string()
                } else {
                    format!("{raw} is not a number")
                };
                return Err(value_err(row, message));
            }
        }
    }
    Ok(out)
}

/// Writes a polars frame to `path` (CSV or Parquet by extension),
/// atomically: CSV through [`Table`]'s writer (the one CSV writer),
/// Parquet through polars'.
///
/// # Errors
/// [`TableError`] for an unknown extension or I/O failure.
pub fn write_frame(path: &Path, df: &mut polars::prelude::DataFrame) -> Result<(), TableError> {
    use polars::prelude::ParquetWriter;
    match Format::of(path)? {
        Format::Csv => Table::from_frame(df, path)?.write(path),
        Format::Parquet => write_atomically(path, |file| {
            ParquetWriter::new(BufWriter::new(file))
                .finish(df)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }),
    }
}

/// Writes `bytes` to `path` atomically (a temporary name, then a rename).
///
/// # Errors
/// [`TableError::Write`] naming `path`.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), TableError> {
    write_atomically(path, |mut f| {
        use std::io::Write;
        f.write_all(bytes)
    })
}

/// Runs `write` on a temporary file beside `path` and renames it into place
/// when it succeeds; removes it otherwise.
///
/// # Errors
/// [`TableError::Write`] naming `path`.
pub fn write_atomically<E: std::fmt::Display>(
    path: &Path,
    write: impl FnOnce(File) -> Result<(), E>,
) -> Result<(), TableError> {
    let err = |message: String| TableError::Write {
        path: path.to_path_buf(),
        message,
    };
    use crate::util::staged;
    let (dir, name) = staged::split(path).map_err(|e| err(e.to_string()))?;
    staged::clean(&dir, &name);
    let tmp = staged::temporary(&dir, &name, "tmp");
    let file = File::create(&tmp).map_err(|e| err(format!("cannot create: {e}")))?;
    let result = write(file).map_err(|e| e.to_string()).and_then(|()| {
        File::open(&tmp)
            .and_then(|f| f.sync_all())
            .map_err(|e| e.to_string())
    });
    match result {
        Ok(()) => std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            err(format!("cannot move into place: {e}"))
        }),
        Err(m) => {
            let _ = std::fs::remove_file(&tmp);
            Err(err(m))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trips_floats_exactly() {
        let dir = std::env::temp_dir().join(format!("fl-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.csv");
        let values = vec![0.1, 1.0 / 3.0, -2.5e-300, 12345.678];
        Table::new()
            .with("x", Column::F64(values.clone()))
            .with(
                "phase",
                Column::Str(vec!["stick", "slip+", "slip-", "open"]),
            )
            .write(&path)
            .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("x,phase"));
        for (line, v) in lines.zip(&values) {
            let x: f64 = line.split(',').next().unwrap().parse().unwrap();
            assert_eq!(x.to_bits(), v.to_bits());
        }
        // No temporary file is left behind.
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .ends_with(".tmp")
            })
            .collect();
        assert!(leftovers.is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_extension_and_ragged_tables_are_refused_before_writing() {
        let dir = std::env::temp_dir().join(format!("fl-table-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let t = Table::new().with("x", Column::F64(vec![1.0]));
        assert!(matches!(
            t.write(&dir.join("t.xlsx")),
            Err(TableError::Extension { .. })
        ));
        let ragged = t.with("y", Column::F64(vec![]));
        assert!(matches!(
            ragged.write(&dir.join("t.csv")),
            Err(TableError::Ragged { .. })
        ));
        assert!(!dir.join("t.csv").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
