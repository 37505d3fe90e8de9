//! Parquet tables, column by column through the `parquet` crate's column
//! readers and writers (no Arrow): flat schemas of numbers and text.
//!
//! Read: DOUBLE, FLOAT, INT32 and INT64 columns as numbers, BYTE_ARRAY as
//! text (UTF-8, invalid bytes replaced), BOOLEAN as `true`/`false` text; a
//! numeric column with nulls as text with an empty field at each null (so
//! that reading it as numbers names the row). Nested columns, INT96 and
//! fixed-length byte arrays are refused by name. Written: numbers as
//! required DOUBLE, text as required UTF-8 BYTE_ARRAY, zstd-compressed.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::Arc;

use rayon::prelude::*;

use parquet::basic::{Compression, LogicalType, Repetition, Type as Physical, ZstdLevel};
use parquet::column::reader::{ColumnReader, ColumnReaderImpl};
use parquet::data_type::{ByteArray, ByteArrayType, DataType, DoubleType};
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

use super::{Column, Table};

/// Rows read or written per batch.
const BATCH: usize = 64 * 1024;
/// Rows per row group written.
pub(super) const ROW_GROUP: usize = 1 << 20;

/// A column as it is read: numbers (and the rows of their nulls) or text.
enum Read {
    Numbers(Vec<f64>, Vec<usize>),
    Text(Vec<String>),
}

impl Read {
    fn into_column(self) -> Column {
        match self {
            Read::Numbers(v, nulls) if nulls.is_empty() => Column::F64(v),
            Read::Numbers(v, nulls) => {
                let mut text: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
                nulls.iter().for_each(|&r| text[r].clear());
                Column::Text(text)
            }
            Read::Text(t) => Column::Text(t),
        }
    }

    /// Appends a batch of `values`, with `defs` the definition levels of
    /// a nullable column (0 at a null), `number` and `text` turning a
    /// value into the column's kind.
    fn extend<T>(
        &mut self,
        values: &[T],
        defs: Option<&[i16]>,
        number: impl Fn(&T) -> f64,
        text: impl Fn(&T) -> String,
    ) {
        match (self, defs) {
            (Read::Numbers(v, _), None) => v.extend(values.iter().map(number)),
            (Read::Numbers(v, nulls), Some(defs)) => {
                let mut next = values.iter();
                for &d in defs {
                    match if d > 0 { next.next() } else { None } {
                        Some(x) => v.push(number(x)),
                        None => {
                            nulls.push(v.len());
                            v.push(f64::NAN);
                        }
                    }
                }
            }
            (Read::Text(t), None) => t.extend(values.iter().map(text)),
            (Read::Text(t), Some(defs)) => {
                let mut next = values.iter();
                for &d in defs {
                    t.push(if d > 0 {
                        next.next().map_or_else(String::new, &text)
                    } else {
                        String::new()
                    });
                }
            }
        }
    }
}

/// The text of a value of a numeric column (never asked for).
fn never<T>(_: &T) -> String {
    String::new()
}

/// Reads a column chunk into `column` batch by batch.
fn read_chunk<T: DataType>(
    mut reader: ColumnReaderImpl<T>,
    nullable: bool,
    column: &mut Read,
    number: impl Fn(&T::T) -> f64,
    text: impl Fn(&T::T) -> String,
) -> Result<(), String> {
    let mut values = Vec::with_capacity(BATCH);
    let mut defs = Vec::with_capacity(BATCH);
    loop {
        values.clear();
        defs.clear();
        let (records, _, _) = reader
            .read_records(BATCH, nullable.then_some(&mut defs), None, &mut values)
            .map_err(|e| e.to_string())?;
        if records == 0 {
            return Ok(());
        }
        column.extend(&values, nullable.then_some(&defs[..]), &number, &text);
    }
}

/// Reads a whole Parquet file as a table.
///
/// # Errors
/// The reader's message, or a column of a type tables do not hold, named.
pub(super) fn read(path: &Path) -> Result<Table, String> {
    let open = || {
        File::open(path)
            .map_err(|e| e.to_string())
            .and_then(|f| SerializedFileReader::new(f).map_err(|e| e.to_string()))
    };
    let reader = open()?;
    let schema = reader.metadata().file_metadata().schema_descr_ptr();
    let mut columns: Vec<(String, Read)> = Vec::new();
    for c in schema.columns() {
        let name = c.path().string();
        if c.max_rep_level() > 0 || c.path().parts().len() > 1 {
            return Err(format!(
                "column `{name}` is nested; expected a flat table of numbers and text"
            ));
        }
        let read = match c.physical_type() {
            Physical::BOOLEAN | Physical::BYTE_ARRAY => Read::Text(Vec::new()),
            Physical::DOUBLE | Physical::FLOAT | Physical::INT32 | Physical::INT64 => {
                Read::Numbers(Vec::new(), Vec::new())
            }
            other => {
                return Err(format!(
                    "column `{name}` is of type {other}; expected numbers or text"
                ))
            }
        };
        columns.push((name, read));
    }
    // The columns in parallel, each through a reader of its own (a file
    // handle shares its position with its clones).
    columns
        .par_iter_mut()
        .enumerate()
        .try_for_each(|(i, (name, column))| {
            let nullable = schema.column(i).max_def_level() > 0;
            let at = |e: String| format!("column `{name}`: {e}");
            let own = open().map_err(at)?;
            for g in 0..own.num_row_groups() {
                let group = own.get_row_group(g).map_err(|e| at(e.to_string()))?;
                let chunk = group.get_column_reader(i).map_err(|e| at(e.to_string()))?;
                match chunk {
                    ColumnReader::DoubleColumnReader(r) => {
                        read_chunk(r, nullable, column, |&x| x, never)
                    }
                    ColumnReader::FloatColumnReader(r) => {
                        read_chunk(r, nullable, column, |&x| f64::from(x), never)
                    }
                    ColumnReader::Int32ColumnReader(r) => {
                        read_chunk(r, nullable, column, |&x| f64::from(x), never)
                    }
                    ColumnReader::Int64ColumnReader(r) => {
                        read_chunk(r, nullable, column, |&x| x as f64, never)
                    }
                    ColumnReader::ByteArrayColumnReader(r) => read_chunk(
                        r,
                        nullable,
                        column,
                        |_| f64::NAN,
                        |b| String::from_utf8_lossy(b.data()).into_owned(),
                    ),
                    ColumnReader::BoolColumnReader(r) => {
                        read_chunk(r, nullable, column, |_| f64::NAN, ToString::to_string)
                    }
                    _ => Err("a column of a type tables do not hold".to_string()),
                }
                .map_err(at)?;
            }
            Ok::<(), String>(())
        })?;
    Ok(Table {
        columns: columns
            .into_iter()
            .map(|(name, c)| (name, c.into_column()))
            .collect(),
    })
}

/// Writes `table` (checked not ragged) as Parquet into `file`.
///
/// # Errors
/// The writer's message.
pub(super) fn write(table: &Table, file: File) -> Result<(), String> {
    let e = |e: parquet::errors::ParquetError| e.to_string();
    let fields = table
        .columns
        .iter()
        .map(|(name, c)| {
            let builder = match c {
                Column::F64(_) => Type::primitive_type_builder(name, Physical::DOUBLE),
                Column::Str(_) | Column::Text(_) => {
                    Type::primitive_type_builder(name, Physical::BYTE_ARRAY)
                        .with_logical_type(Some(LogicalType::String))
                }
            };
            builder
                .with_repetition(Repetition::REQUIRED)
                .build()
                .map(Arc::new)
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(e)?;
    let schema = Type::group_type_builder("table")
        .with_fields(fields)
        .build()
        .map_err(e)?;
    let properties = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::default()))
        .set_dictionary_enabled(false)
        .build();
    let mut writer =
        SerializedFileWriter::new(BufWriter::new(file), Arc::new(schema), Arc::new(properties))
            .map_err(e)?;
    let rows = table.rows();
    let mut start = 0;
    loop {
        let end = (start + ROW_GROUP).min(rows);
        let mut group = writer.next_row_group().map_err(e)?;
        for (_, c) in &table.columns {
            let mut column = group
                .next_column()
                .map_err(e)?
                .ok_or_else(|| "the writer has fewer columns than the table".to_string())?;
            for a in (start..end).step_by(BATCH) {
                let b = (a + BATCH).min(end);
                match c {
                    Column::F64(v) => {
                        column
                            .typed::<DoubleType>()
                            .write_batch(&v[a..b], None, None)
                    }
                    Column::Str(v) => column.typed::<ByteArrayType>().write_batch(
                        &v[a..b]
                            .iter()
                            .map(|s| ByteArray::from(*s))
                            .collect::<Vec<_>>(),
                        None,
                        None,
                    ),
                    Column::Text(v) => column.typed::<ByteArrayType>().write_batch(
                        &v[a..b]
                            .iter()
                            .map(|s| ByteArray::from(s.as_str()))
                            .collect::<Vec<_>>(),
                        None,
                        None,
                    ),
                }
                .map_err(e)?;
            }
            column.close().map_err(e)?;
        }
        group.close().map_err(e)?;
        if end == rows {
            break;
        }
        start = end;
    }
    writer.close().map_err(e)?;
    Ok(())
}
