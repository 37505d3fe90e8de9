//! Tables in and out: result tables (trajectories, events, sweeps) written
//! as CSV or Parquet, chosen by the file's extension, and tables read
//! whole (recordings, states tables, steady points) into the same
//! [`Table`]. Every file is written to a temporary
//! file beside the target and renamed into place, so a failed or
//! interrupted run never leaves a partly written output.

mod parquet;
mod text;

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
            Format::Parquet => parquet::write(self, file),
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

    /// The column names, in order.
    pub fn names(&self) -> Vec<&str> {
        self.columns.iter().map(|(n, _)| n.as_str()).collect()
    }

    /// The column `name`, if there is one.
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns
            .iter()
            .find_map(|(n, c)| (n == name).then_some(c))
    }

    /// The error of a column `name` this table (read from `path`) lacks,
    /// listing the columns it has.
    pub fn missing(&self, name: &str, path: &Path) -> TableError {
        TableError::MissingColumn {
            path: path.to_path_buf(),
            name: name.to_string(),
            available: self
                .names()
                .iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", "),
        }
    }

    /// The rows from `first` on (all columns).
    pub fn rows_from(&self, first: usize) -> Table {
        let tail = |c: &Column| match c {
            Column::F64(v) => Column::F64(v[first.min(v.len())..].to_vec()),
            Column::Str(v) => Column::Str(v[first.min(v.len())..].to_vec()),
            Column::Text(v) => Column::Text(v[first.min(v.len())..].to_vec()),
        };
        Table {
            columns: self
                .columns
                .iter()
                .map(|(n, c)| (n.clone(), tail(c)))
                .collect(),
        }
    }

    /// Appends the rows of `other`, a table of the same columns (names and
    /// kinds, in order).
    ///
    /// # Errors
    /// A sentence naming the first column that differs.
    pub fn append(&mut self, other: Table) -> Result<(), String> {
        if self.names() != other.names() {
            return Err(format!(
                "columns {} instead of {}",
                other.names().join(","),
                self.names().join(",")
            ));
        }
        for ((name, a), (_, b)) in self.columns.iter_mut().zip(other.columns) {
            match (a, b) {
                (Column::F64(a), Column::F64(b)) => a.extend(b),
                (Column::Text(a), Column::Text(b)) => a.extend(b),
                (Column::Str(a), Column::Str(b)) => a.extend(b),
                _ => {
                    return Err(format!(
                        "column `{name}` holds numbers in one part, text in the other"
                    ))
                }
            }
        }
        Ok(())
    }
}

/// Reads a whole CSV (header row; comma, tab or semicolon separated, from
/// the header; tab by default for `.tsv` and `.txt`) or Parquet file: a
/// column every value of which is a number as numbers, any other as text.
///
/// # Errors
/// [`TableError`] naming the file (and the line or column at fault).
pub fn read(path: &Path) -> Result<Table, TableError> {
    let err = |message: String| TableError::Read {
        path: path.to_path_buf(),
        message,
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let tab_separated = matches!(ext.as_deref(), Some("tsv" | "txt"));
    let format = if tab_separated {
        Format::Csv
    } else {
        Format::of(path)?
    };
    match format {
        Format::Csv => File::open(path)
            .map_err(|e| e.to_string())
            .and_then(|file| text::read(file, if tab_separated { b'\t' } else { b',' })),
        Format::Parquet => parquet::read(path),
    }
    .map_err(err)
}

/// One column of `table` (read from `path`) as finite f64 values.
///
/// # Errors
/// [`TableError::MissingColumn`] listing the columns there are;
/// [`TableError::Value`] naming the row (1-based, header excluded) of the
/// first empty, non-numeric or non-finite value.
pub fn f64_column(table: &Table, name: &str, path: &Path) -> Result<Vec<f64>, TableError> {
    let Some(column) = table.column(name) else {
        return Err(table.missing(name, path));
    };
    let value_err = |row: usize, message: String| TableError::Value {
        path: path.to_path_buf(),
        column: name.to_string(),
        row: row + 1,
        message,
    };
    let finite = |row: usize, x: f64| {
        if x.is_finite() {
            Ok(x)
        } else {
            Err(value_err(row, format!("{x} is not a finite number")))
        }
    };
    let parse = |row: usize, raw: &str| match text::number(raw.as_bytes()) {
        Some(x) => finite(row, x),
        None if raw.trim().is_empty() => {
            Err(value_err(row, "empty field; expected a number".to_string()))
        }
        None => Err(value_err(row, format!("{raw} is not a number"))),
    };
    match column {
        Column::F64(v) => v.iter().enumerate().map(|(r, &x)| finite(r, x)).collect(),
        Column::Str(v) => v.iter().enumerate().map(|(r, s)| parse(r, s)).collect(),
        Column::Text(v) => v.iter().enumerate().map(|(r, s)| parse(r, s)).collect(),
    }
}

impl Column {
    /// A column of text none of whose values reads as a number (labels
    /// such as a `phase` column).
    pub fn is_text(&self) -> bool {
        let none = |s: &str| text::number(s.as_bytes()).is_none();
        match self {
            Column::F64(_) => false,
            Column::Str(v) => v.iter().all(|s| none(s)),
            Column::Text(v) => v.iter().all(|s| none(s)),
        }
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

    /// Past one row group of the Parquet writer.
    const ROWS_PAST_A_GROUP: usize = parquet::ROW_GROUP + 1000;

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

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("fl-table-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Files of pyarrow and polars (fixtures/parquet/README: row i holds
    /// t = i/4, x = i/8, count = i², phase cycling, y = i/2 with a null at
    /// row 2): every value exact, whatever the codec, encoding or grouping.
    #[test]
    fn parquet_of_other_writers_reads_exactly() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/parquet");
        let phases = ["stick", "slip+", "slip-"];
        for file in [
            "pyarrow_snappy.parquet",
            "pyarrow_gzip_groups.parquet",
            "pyarrow_lz4.parquet",
            "polars_zstd.parquet",
        ] {
            let path = dir.join(file);
            let t = read(&path).unwrap();
            assert_eq!(t.rows(), 250, "{file}");
            let col = |name| f64_column(&t, name, &path).unwrap();
            let want = |k: f64| (0..250).map(|i| f64::from(i) / k).collect::<Vec<_>>();
            assert_eq!(col("t"), want(4.0), "{file}");
            let Some(Column::Text(phase)) = t.column("phase") else {
                panic!("{file}: phase is not text");
            };
            assert!(phase.iter().enumerate().all(|(i, p)| p == phases[i % 3]));
            assert!(t.column("phase").unwrap().is_text());
            if file.starts_with("pyarrow") {
                assert_eq!(col("x"), want(8.0), "{file}");
                let squares: Vec<f64> = (0..250).map(|i| f64::from(i * i)).collect();
                assert_eq!(col("count"), squares, "{file}");
            }
        }
        // The null of a numeric column is named by its row (1-based).
        let path = dir.join("pyarrow_snappy.parquet");
        let t = read(&path).unwrap();
        let e = f64_column(&t, "y", &path).unwrap_err().to_string();
        assert!(e.contains("row 3") && e.contains("empty field"), "{e}");
        assert!(!t.column("y").unwrap().is_text());
    }

    /// Our Parquet writer's tables read back bit for bit, over several
    /// row groups, and a table without rows keeps its columns.
    #[test]
    fn parquet_round_trips_bit_for_bit() {
        let dir = scratch("pq");
        let path = dir.join("t.parquet");
        let n = ROWS_PAST_A_GROUP;
        let x: Vec<f64> = (0..n)
            .map(|i| match i % 4 {
                0 => -0.0,
                1 => 1.0 / 3.0 * i as f64,
                2 => 5e-324,
                _ => -1.7976931348623157e308,
            })
            .collect();
        let text: Vec<String> = (0..n)
            .map(|i| ["a,b", "é \"q\"", ""][i % 3].into())
            .collect();
        let table = Table::new()
            .with("x", Column::F64(x.clone()))
            .with("label", Column::Text(text.clone()))
            .with("phase", Column::Str(vec!["stick"; n]));
        table.write(&path).unwrap();
        let back = read(&path).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(back.f64("x").unwrap()), bits(&x));
        assert_eq!(back.column("label"), Some(&Column::Text(text)));
        assert_eq!(back.names(), ["x", "label", "phase"]);
        let empty = Table::new().with("x", Column::F64(vec![]));
        empty.write(&path).unwrap();
        let back = read(&path).unwrap();
        assert_eq!((back.names(), back.rows()), (vec!["x"], 0));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Delimiters from the header, text kept, and every bad table refused
    /// naming its line or row.
    #[test]
    fn csv_tables_read_with_their_delimiter_and_named_errors() {
        let dir = scratch("csv");
        let write = |name: &str, text: &str| {
            let p = dir.join(name);
            std::fs::write(&p, text).unwrap();
            p
        };
        let p = write("semi.csv", "t;x\n0;1.5\n0.5; -2e-3 \n");
        let t = read(&p).unwrap();
        assert_eq!(f64_column(&t, "x", &p).unwrap(), [1.5, -2e-3]);
        let p = write("tabs.tsv", "x\n1\n2\n");
        assert_eq!(f64_column(&read(&p).unwrap(), "x", &p).unwrap(), [1.0, 2.0]);
        // Numbers first, then a label: text, its numbers readable.
        let p = write("mixed.csv", "x,phase\n1,0\n2,\"stick, held\"\n3,slip+\n");
        let t = read(&p).unwrap();
        assert_eq!(
            t.column("phase"),
            Some(&Column::Text(vec![
                "0.0".into(),
                "stick, held".into(),
                "slip+".into()
            ]))
        );
        assert!(!t.column("phase").unwrap().is_text());
        let e = f64_column(&t, "phase", &p).unwrap_err().to_string();
        assert!(
            e.contains("row 2") && e.contains("stick, held is not a number"),
            "{e}"
        );
        let p = write("empty.csv", "x,y\n1,2\n3,\n");
        let e = f64_column(&read(&p).unwrap(), "y", &p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("row 2") && e.contains("empty field"), "{e}");
        let e = f64_column(&read(&p).unwrap(), "z", &p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no column `z`") && e.contains("`x`, `y`"), "{e}");
        let p = write("nan.csv", "x\n1\nNaN\n");
        let e = f64_column(&read(&p).unwrap(), "x", &p)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("row 2") && e.contains("not a finite number"),
            "{e}"
        );
        let p = write("long.csv", "x,y\n1,2\n3,4,5\n");
        let e = read(&p).unwrap_err().to_string();
        assert!(e.contains("line 3 has 3 fields; the header has 2"), "{e}");
        let p = write("twice.csv", "x,x\n1,2\n");
        let e = read(&p).unwrap_err().to_string();
        assert!(e.contains("names column `x` twice"), "{e}");
        assert!(read(&dir.join("none.csv"))
            .unwrap_err()
            .to_string()
            .contains("none.csv"));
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
