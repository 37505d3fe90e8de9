//! The file header: from `LabVIEW Measurement` to `***End_of_Header***`.

use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::Path;

use super::lines::Lines;
use super::{decode_text, first_field, show, END_OF_HEADER, MAGIC, MAX_FILE_HEADER, X_VALUE};
use crate::acquire::recording::AcquireError;

/// What `X_Columns` says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum XColumns {
    /// `No`: the first column is there but empty.
    No,
    /// `One`: the first column holds X for every channel.
    One,
    /// `Multi`: an X column before every channel.
    Multi,
}

/// The file header, parsed.
pub(super) struct FileHeader {
    pub(super) separator: u8,
    pub(super) decimal_comma: bool,
    pub(super) x_columns: XColumns,
    pub(super) metadata: BTreeMap<String, String>,
    /// Number of its last line (`***End_of_Header***`).
    pub(super) last_line: usize,
}

/// Reads the file header, from `LabVIEW Measurement` to
/// `***End_of_Header***`.
pub(super) fn read_file_header<R: BufRead>(
    lines: &mut Lines<'_, R>,
    path: &Path,
) -> Result<FileHeader, AcquireError> {
    check_first_line(lines, path)?;
    // The separator is only known once its own line is read, so the few
    // header lines are kept until the end of the header.
    let (kept, last_line) = header_lines(lines, path)?;
    let mut separator = b'\t';
    for (number, line) in &kept {
        if let Some(rest) = line.strip_prefix(b"Separator") {
            separator = parse_separator(path, *number, rest)?;
        }
    }
    let mut metadata = BTreeMap::new();
    let mut decimal_comma = false;
    let mut x_columns = XColumns::One;
    for (number, line) in &kept {
        let mut fields: Vec<&[u8]> = line
            .split(|&b| b == separator)
            .map(<[u8]>::trim_ascii)
            .collect();
        while fields.len() > 1 && fields.last().is_some_and(|f| f.is_empty()) {
            fields.pop();
        }
        let (tag, values) = match fields.split_first() {
            Some((tag, values)) if !tag.is_empty() => (*tag, values),
            _ => continue,
        };
        let value = values.join(&separator);
        match tag {
            b"Decimal_Separator" => {
                decimal_comma = parse_decimal_comma(path, *number, line, separator, &value)?;
            }
            b"X_Columns" => x_columns = parse_x_columns(path, *number, &value)?,
            _ => {}
        }
        metadata.insert(decode_text(tag), decode_text(&value));
    }
    Ok(FileHeader {
        separator,
        decimal_comma,
        x_columns,
        metadata,
        last_line,
    })
}

/// Refuses an empty file and one whose first line is not `LabVIEW
/// Measurement`.
fn check_first_line<R: BufRead>(lines: &mut Lines<'_, R>, path: &Path) -> Result<(), AcquireError> {
    let Some(first) = lines.first(path)? else {
        return Err(AcquireError::file(
            path,
            "the file is empty; expected an LVM file starting with `LabVIEW Measurement`",
        ));
    };
    if !first.starts_with(MAGIC) {
        return Err(AcquireError::field(
            path,
            1,
            1,
            format!(
                "not a LabVIEW measurement file: expected `LabVIEW Measurement`, found `{}`",
                show(first)
            ),
        ));
    }
    Ok(())
}

/// Header lines kept until the separator is known: (number, line).
type KeptLines = Vec<(usize, Vec<u8>)>;

/// The file header's lines after the first, with their numbers, and the
/// number of `***End_of_Header***`; refuses a header that does not end,
/// holds segment content, or grows beyond [`MAX_FILE_HEADER`] bytes.
fn header_lines<R: BufRead>(
    lines: &mut Lines<'_, R>,
    path: &Path,
) -> Result<(KeptLines, usize), AcquireError> {
    let mut kept: KeptLines = Vec::new();
    let mut size = 0;
    let last_line = loop {
        let Some((number, line)) = lines.next(path)? else {
            return Err(AcquireError::line(
                path,
                lines.number,
                format!(
                    "the file ends inside its header (lines 1–{}); expected `***End_of_Header***`",
                    lines.number
                ),
            ));
        };
        if line.starts_with(END_OF_HEADER) {
            break number;
        }
        if line.starts_with(b"Channels") || line.starts_with(X_VALUE) {
            return Err(AcquireError::field(
                path,
                number,
                1,
                format!(
                    "segment content `{}` inside the file header (from line 1); expected \
                     `***End_of_Header***` first",
                    show(first_field(line))
                ),
            ));
        }
        size += line.len();
        if size > MAX_FILE_HEADER {
            return Err(AcquireError::line(
                path,
                number,
                format!(
                    "file header longer than {MAX_FILE_HEADER} bytes without \
                     `***End_of_Header***`"
                ),
            ));
        }
        kept.push((number, line.to_vec()));
    };
    Ok((kept, last_line))
}

/// Whether the `Decimal_Separator` line `line` (number `number`, its
/// fields joined `value`) says a decimal comma, read off the raw line:
/// under `Separator Comma` a decimal comma would look like two empty
/// fields.
fn parse_decimal_comma(
    path: &Path,
    number: usize,
    line: &[u8],
    separator: u8,
    value: &[u8],
) -> Result<bool, AcquireError> {
    let mark = line
        .strip_prefix(b"Decimal_Separator")
        .and_then(|rest| rest.get(1..))
        .unwrap_or_default()
        .trim_ascii_start();
    match mark.first() {
        Some(b'.') => Ok(false),
        Some(b',') if separator != b',' => Ok(true),
        Some(b',') => Err(AcquireError::field(
            path,
            number,
            2,
            "decimal separator `,` with separator Comma; expected `.`",
        )),
        _ => Err(AcquireError::field(
            path,
            number,
            2,
            format!(
                "expected the decimal separator `.` or `,`, found `{}`",
                show(value)
            ),
        )),
    }
}

/// What the `X_Columns` line (number `number`) says, from its `value`.
fn parse_x_columns(path: &Path, number: usize, value: &[u8]) -> Result<XColumns, AcquireError> {
    match value {
        b"No" => Ok(XColumns::No),
        b"One" => Ok(XColumns::One),
        b"Multi" => Ok(XColumns::Multi),
        other => Err(AcquireError::field(
            path,
            number,
            2,
            format!(
                "expected X_Columns `No`, `One` or `Multi`, found `{}`",
                show(other)
            ),
        )),
    }
}

/// The separator from what follows `Separator` on its line: the separator
/// itself, then its name.
fn parse_separator(path: &Path, number: usize, rest: &[u8]) -> Result<u8, AcquireError> {
    let expected = "expected `Separator` followed by a tab and `Tab`, a comma and `Comma`, \
                    or a semicolon and `Semicolon`";
    let Some((&sep, value)) = rest.split_first() else {
        return Err(AcquireError::field(path, number, 2, expected));
    };
    let name = value
        .split(|&b| b == sep)
        .next()
        .unwrap_or_default()
        .trim_ascii();
    match (sep, name) {
        (b'\t', b"Tab") | (b',', b"Comma") | (b';', b"Semicolon") => Ok(sep),
        _ => Err(AcquireError::field(
            path,
            number,
            2,
            format!("{expected}; found `{}`", show(rest)),
        )),
    }
}
