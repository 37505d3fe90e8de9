//! LabVIEW measurement files (`.lvm`, text): every variant LabVIEW writes
//! read into a [`Recording`], and a recording written as a standard LVM.
//!
//! The format is NI's "Specification for the LabVIEW Measurement File
//! (.lvm)" (ni.com tutorial 4139): LVM 1 (`Writer_Version 0.92`) and LVM 2
//! (LabVIEW 8.6 and later, which added `Decimal_Separator`). A file is a
//! file header, then segments, each a segment header, a column-name row and
//! data rows; every line is `tag<sep>value<sep>value…`:
//!
//! ```text
//! LabVIEW Measurement
//! Writer_Version     2
//! Separator          Tab                   Tab, Comma (or Semicolon)
//! Decimal_Separator  ,                     `.` where the line is missing
//! X_Columns          No                    No, One or Multi
//! Date               2013/02/19            … every tag → Recording::metadata
//! ***End_of_Header***
//!
//! Channels      2                          segment header: the value for
//! Samples       10        10               channel j stands in the column
//! Y_Unit_Label  Newtons   m/s^2            of channel j's data
//! X0            0,0E+0    0,0E+0
//! Delta_X       3,90625E-5  3,90625E-5
//! ***End_of_Header***
//! X_Value  Excitation  Response  Comment   column-name row
//!          0,914018    1,204792            data rows
//! ```
//!
//! # Choices
//!
//! - **Lines and columns.** Errors give the 1-based line and the 1-based
//!   column, counting separator-delimited fields (the tag is column 1).
//!   The line ending is taken from the first line: `\n`, `\r\n` or a lone
//!   `\r` (old Mac style); a `\r` before `\n` is dropped on every line. A
//!   UTF-8 byte-order mark before `LabVIEW Measurement` is skipped, and
//!   spaces around a field are ignored.
//! - **Columns of a data row.** With `X_Columns` `No` or `One` the first
//!   column is the X column (empty under `No`) and channel j is column
//!   j + 1; with `Multi` every channel is preceded by its own X column.
//!   Fields after the last channel are the `Comment` column: its text is
//!   free (with_comments.lvm puts `OK` and `LOST COMMUNICATION` there),
//!   may be missing, and is ignored. A missing `X_Columns` tag counts as
//!   `One`.
//! - **X values are checked, not used.** Where present they must be finite
//!   numbers that never decrease within a segment. Ties are allowed because
//!   LabVIEW writes X with six decimals, so above 1 MHz neighbouring X
//!   values can be written equal. Time comes from `X0` and `Delta_X`, so a file whose X
//!   column is irregular (with_comments.lvm logs at uneven times) is read as
//!   uniformly sampled at `Delta_X`.
//! - **Empty fields.** A channel's values in a segment are the leading run
//!   of its non-empty fields: LabVIEW leaves the fields of a shorter channel
//!   empty after its last sample. A value after an empty field of the same
//!   column is an error, since a gap cannot be filled without inventing
//!   data. A column that is empty in every row gives a channel with no
//!   samples, which is kept. A blank line (or one holding only separators)
//!   ends a segment's data; a data row after it is an error.
//! - **Segments** start with a segment-header tag (`Channels`, `Samples`,
//!   `Notes`, …) where a data row could stand; `Recording::segments` counts
//!   them. Each channel's values are appended segment after segment. Every
//!   segment must have the channels of the first, in the same order with the
//!   same names (and units, where it gives `Y_Unit_Label`); a segment whose
//!   header is not followed by a column-name row keeps the previous one.
//!   Time is not re-based: `t0_s` and `dt_s` are the first segment's `X0` and
//!   `Delta_X`, and sample i of the concatenation is taken at t0 + i·dt.
//!   Later segments' `X0` and `Delta_X` are not read, so a pause between
//!   segments, or a changed rate, is not detected.
//! - **`Samples` is not checked.** With LabVIEW's "one header only" option
//!   the header keeps the count of the first write while rows are appended
//!   (long_single_header_multi_ch.lvm: 8192 in the header, 16384 rows), so
//!   every row is read; the count only sizes the first allocation.
//! - **Channel names** come from the column-name row; an empty name becomes
//!   `Untitled N` (N the channel's 1-based position) and a repeated name gets
//!   ` 2`, ` 3`, … appended. Units come from `Y_Unit_Label` (none if empty or
//!   missing). `X0` missing or empty means 0; `Delta_X` is required, finite
//!   and > 0.
//! - **Numbers** use the `Decimal_Separator` mark, in data rows and in
//!   `X0`/`Delta_X` alike; integers, exponents, `NaN`, `Inf` and `-Inf`
//!   are read as well.
//! - **Text encoding.** Numbers must be ASCII (other bytes there, such as
//!   invalid UTF-8, are an error naming line and column). Names, units and header
//!   values are UTF-8 where they are valid UTF-8 and otherwise Windows-1252,
//!   the code page LabVIEW writes on Western Windows systems
//!   (with_comments.lvm has `Temperatura (°C)` with a Latin-1 `°`).
//! - **Special blocks** (`***Start_Special***` … `***End_Special***`) are
//!   skipped wherever they appear.
//!
//! # Cost
//!
//! The file is streamed a line at a time through one reused buffer; fields
//! are split on the separator byte in place and numbers parsed without
//! allocation: plain decimals such as `-0.052530` by Clinger's exact fast
//! path, anything else by `str::parse` (a decimal comma swapped for a point
//! in a stack buffer). Memory is the samples themselves plus `Vec` growth:
//! one hour of three channels at 10 kHz (1 GB of text) peaks at 867 MB
//! resident for its 864 MB of samples.

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;

use super::recording::{AcquireError, Progress, Recording};

mod header;
mod lines;
mod number;
mod segments;
#[cfg(test)]
mod tests;
mod writer;

use header::{read_file_header, XColumns};
use lines::Lines;
use segments::Parser;

pub use writer::write_lvm;

const MAGIC: &[u8] = b"LabVIEW Measurement";
const END_OF_HEADER: &[u8] = b"***End_of_Header***";
const START_SPECIAL: &[u8] = b"***Start_Special***";
const END_SPECIAL: &[u8] = b"***End_Special***";
const X_VALUE: &[u8] = b"X_Value";
const COMMENT: &[u8] = b"Comment";
/// The tags of a segment header in the specification; one of them where a
/// data row could stand starts a new segment.
const SEGMENT_TAGS: &[&[u8]] = &[
    b"Channels",
    b"Samples",
    b"Date",
    b"Time",
    b"Y_Unit_Label",
    b"X_Dimension",
    b"X0",
    b"Delta_X",
    b"Notes",
    b"Test_Name",
    b"Test_Numbers",
    b"Test_Series",
    b"UUT_Name",
    b"UUT_M/N",
    b"UUT_S/N",
    END_OF_HEADER,
];
/// Longest line accepted; far beyond any real row, it bounds memory on a
/// file that is not line-structured.
const MAX_LINE: usize = 16 << 20;
/// Longest file header accepted, in bytes.
const MAX_FILE_HEADER: usize = 1 << 20;
/// The first line is scanned at most this far for its line ending.
const MAX_FIRST_LINE: usize = 4096;
/// Progress is reported each time this many more bytes have been read.
const PROGRESS_STEP: u64 = 1 << 20;
/// The header's `Samples` is trusted for the first allocation up to this.
const MAX_RESERVE: usize = 1 << 22;
/// Numbers longer than this are copied to the heap to swap a decimal comma.
const NUMBER_BUF: usize = 64;
/// Bytes of an offending field shown in an error message.
const SHOWN: usize = 40;

/// Reads the LVM file at `path` (see the module documentation for what is
/// accepted), calling `progress` with the bytes read so far about every
/// megabyte and once at the end.
///
/// # Errors
///
/// [`AcquireError`] naming the file, and the line and column where the
/// content is at fault: a file that cannot be opened or read, is empty or
/// does not start with `LabVIEW Measurement`; a header without
/// `***End_of_Header***`; a row with fewer fields than the column-name row
/// needs; a field that is not a number; an X column that decreases; a value
/// after a gap; a `Channels` count, or a later segment's channels, that
/// contradict the column-name row; a missing or non-positive `Delta_X`.
pub fn read_lvm(path: &Path, progress: Option<Progress>) -> Result<Recording, AcquireError> {
    let file = File::open(path)
        .map_err(|e| AcquireError::file(path, format!("cannot open the file: {e}")))?;
    parse_lvm(BufReader::with_capacity(1 << 16, file), path, progress)
}

/// Parses LVM text from `reader` as [`read_lvm`] does; `path_for_errors`
/// is only used to name the source in errors and in
/// [`Recording::source`].
///
/// # Errors
///
/// As [`read_lvm`].
pub fn parse_lvm<R: BufRead>(
    reader: R,
    path_for_errors: &Path,
    progress: Option<Progress>,
) -> Result<Recording, AcquireError> {
    let path = path_for_errors;
    let mut lines = Lines::new(reader, progress);
    let header = read_file_header(&mut lines, path)?;
    let mut parser = Parser::new(path, header);
    while let Some((number, line)) = lines.next(path)? {
        parser.line(number, line)?;
    }
    let recording = parser.finish(lines.number)?;
    lines.report_end();
    Ok(recording)
}

// --------------------------------------------------------------- helpers --

fn x_columns_name(x: XColumns) -> &'static str {
    match x {
        XColumns::No => "No",
        XColumns::One => "One",
        XColumns::Multi => "Multi",
    }
}

/// The first field of a header line whose separator is not yet known.
fn first_field(line: &[u8]) -> &[u8] {
    let end = line
        .iter()
        .position(|&b| matches!(b, b'\t' | b',' | b';'))
        .unwrap_or(line.len());
    line[..end].trim_ascii()
}

fn first_field_with(line: &[u8], separator: u8) -> &[u8] {
    let end = line
        .iter()
        .position(|&b| b == separator)
        .unwrap_or(line.len());
    line[..end].trim_ascii()
}

/// Text from the file: UTF-8 where valid, else Windows-1252.
fn decode_text(bytes: &[u8]) -> String {
    match std::str::from_utf8(bytes) {
        Ok(s) => s.to_string(),
        Err(_) => bytes.iter().map(|&b| windows_1252(b)).collect(),
    }
}

/// The character of a Windows-1252 byte (the five undefined bytes map to
/// the C1 control of the same value, as Latin-1 does).
fn windows_1252(b: u8) -> char {
    const HIGH: [char; 32] = [
        '\u{20AC}', '\u{81}', '\u{201A}', '\u{192}', '\u{201E}', '\u{2026}', '\u{2020}',
        '\u{2021}', '\u{2C6}', '\u{2030}', '\u{160}', '\u{2039}', '\u{152}', '\u{8D}', '\u{17D}',
        '\u{8F}', '\u{90}', '\u{2018}', '\u{2019}', '\u{201C}', '\u{201D}', '\u{2022}', '\u{2013}',
        '\u{2014}', '\u{2DC}', '\u{2122}', '\u{161}', '\u{203A}', '\u{153}', '\u{9D}', '\u{17E}',
        '\u{178}',
    ];
    match b {
        0x80..=0x9F => HIGH[usize::from(b - 0x80)],
        _ => char::from(b),
    }
}

/// A field for an error message: lossy text, shortened.
fn show(field: &[u8]) -> String {
    let text = String::from_utf8_lossy(&field[..field.len().min(SHOWN)]);
    if field.len() > SHOWN {
        format!("{text}…")
    } else {
        text.into_owned()
    }
}
