//! Delimited text tables read: a header row, then one record per line,
//! through the `csv` crate's reader (RFC 4180 quoting) with numbers parsed
//! by Eisel–Lemire (`fast-float2`).
//!
//! The delimiter is the one of comma, tab and semicolon that the header
//! line holds most often (the extension's, comma or tab, when it holds
//! none). A column every field of which reads as a number (surrounding
//! blanks allowed) is a column of numbers; any other is text, kept as read
//! so that reading it as numbers names the first field that is not one.

use std::io::{BufRead, BufReader, Read as _};

use super::{Column, Table};

/// A column as it is read.
enum Build {
    Numbers(Vec<f64>),
    Text(Vec<String>),
}

impl Build {
    fn push(&mut self, field: &[u8]) {
        match self {
            Build::Numbers(v) => match number(field) {
                Some(x) => v.push(x),
                None => {
                    let mut text: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
                    text.push(String::from_utf8_lossy(field).into_owned());
                    *self = Build::Text(text);
                }
            },
            Build::Text(t) => t.push(String::from_utf8_lossy(field).into_owned()),
        }
    }

    fn into_column(self) -> Column {
        match self {
            Build::Numbers(v) => Column::F64(v),
            Build::Text(t) => Column::Text(t),
        }
    }
}

/// A field as a number, blanks around it allowed.
pub(super) fn number(field: &[u8]) -> Option<f64> {
    let field = field.trim_ascii();
    if field.is_empty() {
        return None;
    }
    fast_float2::parse(field)
        .ok()
        .or_else(|| std::str::from_utf8(field).ok()?.parse().ok())
}

/// The delimiter of a table whose first line is `header`: the most frequent
/// of comma, tab and semicolon, else `default`.
fn delimiter(header: &[u8], default: u8) -> u8 {
    let count = |d: u8| header.iter().filter(|&&b| b == d).count();
    [b',', b'\t', b';']
        .into_iter()
        .filter(|&d| count(d) > 0)
        .max_by_key(|&d| (count(d), d == default))
        .unwrap_or(default)
}

/// Reads a delimited text table from `file`, `default` the delimiter when
/// the header holds none of the three.
///
/// # Errors
/// The reader's message (it names the line), a line with more fields than
/// the header, or a header that names a column twice.
pub(super) fn read(file: std::fs::File, default: u8) -> Result<Table, String> {
    let mut input = BufReader::with_capacity(1 << 20, file);
    let header = {
        let buffered = input.fill_buf().map_err(|e| e.to_string())?;
        let end = buffered
            .iter()
            .position(|&b| b == b'\n')
            .unwrap_or(buffered.len());
        delimiter(&buffered[..end], default)
    };
    let mut reader = csv::ReaderBuilder::new()
        .delimiter(header)
        .flexible(true)
        .buffer_capacity(1 << 16)
        .from_reader(input.by_ref());
    let names: Vec<String> = reader
        .byte_headers()
        .map_err(|e| e.to_string())?
        .iter()
        .map(|h| String::from_utf8_lossy(h).trim().to_string())
        .collect();
    for (i, n) in names.iter().enumerate() {
        if names[..i].contains(n) {
            return Err(format!("the header names column `{n}` twice"));
        }
    }
    let mut columns: Vec<Build> = names.iter().map(|_| Build::Numbers(Vec::new())).collect();
    let mut record = csv::ByteRecord::new();
    while reader
        .read_byte_record(&mut record)
        .map_err(|e| e.to_string())?
    {
        if record.len() > names.len() {
            let line = record.position().map_or(0, csv::Position::line);
            return Err(format!(
                "line {line} has {} fields; the header has {}",
                record.len(),
                names.len()
            ));
        }
        for (i, column) in columns.iter_mut().enumerate() {
            column.push(record.get(i).unwrap_or(b""));
        }
    }
    Ok(Table {
        columns: names
            .into_iter()
            .zip(columns)
            .map(|(n, c)| (n, c.into_column()))
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_delimiter_is_the_headers_most_frequent() {
        assert_eq!(delimiter(b"t,x,y", b'\t'), b',');
        assert_eq!(delimiter(b"t\tx\ty", b','), b'\t');
        assert_eq!(delimiter(b"t;x;y", b','), b';');
        // A header of one column: the extension's.
        assert_eq!(delimiter(b"x", b'\t'), b'\t');
        // "Time (s), x" with a tab between: two commas lose to three tabs.
        assert_eq!(delimiter(b"a,b\tc\td\te,f", b','), b'\t');
    }

    #[test]
    fn numbers_allow_blanks_and_refuse_text() {
        assert_eq!(number(b" 1.5 "), Some(1.5));
        assert_eq!(number(b"-2e-3"), Some(-2e-3));
        assert_eq!(number(b""), None);
        assert_eq!(number(b"  "), None);
        assert_eq!(number(b"stick"), None);
        assert_eq!(number(b"1.5x"), None);
        assert!(number(b"NaN").is_some_and(f64::is_nan));
    }
}
