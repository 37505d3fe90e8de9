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

use std::collections::{BTreeMap, HashSet};
use std::fs::File;
use std::io::{self, BufRead, BufReader, BufWriter, Read, Write};
use std::path::Path;

use super::recording::{AcquireError, Channel, Progress, Recording, SourceFormat};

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

/// Writes `rec` as a standard LVM 2 file: tab separator, decimal point,
/// `X_Columns No`, one segment with `Channels`, `Samples`, `Y_Unit_Label`,
/// `X_Dimension`, `X0` and `Delta_X`, then the column-name row and one row
/// per sample. Values are written in the shortest form that reads back to
/// the same `f64` (`NaN`, `Inf` and `-Inf` as LabVIEW spells them), so
/// [`read_lvm`] returns them bit for bit. The metadata keys `Operator`,
/// `Description`, `Project`, `Date` and `Time` are copied into the file
/// header where present. Text is written as UTF-8. What [`read_lvm`] does
/// to names applies on reading back: surrounding spaces are dropped, an
/// empty name becomes `Untitled N` and a repeated one gets ` 2`, ` 3`, ….
/// Output is buffered here; `w` need not be.
///
/// # Errors
///
/// [`io::ErrorKind::InvalidInput`] if the recording has no channels, its
/// channels differ in length or in `dt_s`, `dt_s` is not finite and > 0, a
/// `t0_s` is not finite, or a name, unit or copied metadata value holds a
/// tab or a line break; otherwise the errors of `w`.
pub fn write_lvm<W: Write>(w: W, rec: &Recording) -> io::Result<()> {
    check_writable(rec)?;
    let mut w = BufWriter::with_capacity(1 << 16, w);
    let n = rec.channels.len();
    w.write_all(b"LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\n")?;
    w.write_all(b"Separator\tTab\nDecimal_Separator\t.\nMulti_Headings\tNo\n")?;
    w.write_all(b"X_Columns\tNo\nTime_Pref\tRelative\n")?;
    for key in COPIED_METADATA {
        if let Some(value) = rec.metadata.get(*key) {
            writeln!(w, "{key}\t{value}")?;
        }
    }
    // The line holding only a separator after each header is what LabVIEW
    // writes (and what lvm_read looks for to start a segment).
    w.write_all(b"***End_of_Header***\t\n\t\n")?;
    write!(w, "Channels\t{n}")?;
    for _ in 0..n {
        w.write_all(b"\t")?;
    }
    w.write_all(b"\nSamples\t")?;
    for c in &rec.channels {
        write!(w, "{}\t", c.values.len())?;
    }
    w.write_all(b"\nY_Unit_Label\t")?;
    for c in &rec.channels {
        write!(w, "{}\t", c.unit.as_deref().unwrap_or(""))?;
    }
    w.write_all(b"\nX_Dimension\t")?;
    for _ in 0..n {
        w.write_all(b"Time\t")?;
    }
    w.write_all(b"\nX0\t")?;
    for c in &rec.channels {
        write_number(&mut w, c.t0_s)?;
        w.write_all(b"\t")?;
    }
    w.write_all(b"\nDelta_X\t")?;
    for c in &rec.channels {
        write_number(&mut w, c.dt_s)?;
        w.write_all(b"\t")?;
    }
    w.write_all(b"\n***End_of_Header***\t")?;
    for _ in 0..n {
        w.write_all(b"\t")?;
    }
    w.write_all(b"\nX_Value\t")?;
    for c in &rec.channels {
        write!(w, "{}\t", c.name)?;
    }
    w.write_all(b"Comment\n")?;
    let len = rec.channels[0].values.len();
    for i in 0..len {
        for c in &rec.channels {
            w.write_all(b"\t")?;
            write_number(&mut w, c.values[i])?;
        }
        w.write_all(b"\n")?;
    }
    w.flush()
}

/// Metadata that [`write_lvm`] copies into the file header.
const COPIED_METADATA: &[&str] = &["Operator", "Description", "Project", "Date", "Time"];

fn check_writable(rec: &Recording) -> io::Result<()> {
    let invalid = |message: String| io::Error::new(io::ErrorKind::InvalidInput, message);
    let Some(first) = rec.channels.first() else {
        return Err(invalid(
            "cannot write an LVM file without channels".to_string(),
        ));
    };
    let plain = |text: &str| !text.contains(['\t', '\r', '\n']);
    for c in &rec.channels {
        if c.values.len() != first.values.len() {
            return Err(invalid(format!(
                "LVM needs channels of one length: `{}` has {} samples, `{}` has {}",
                first.name,
                first.values.len(),
                c.name,
                c.values.len()
            )));
        }
        if !(c.dt_s.is_finite() && c.dt_s > 0.0) {
            return Err(invalid(format!(
                "channel `{}` has dt {} s; expected a finite spacing > 0",
                c.name, c.dt_s
            )));
        }
        if c.dt_s != first.dt_s {
            return Err(invalid(format!(
                "LVM needs channels of one sample spacing: `{}` has dt {:?} s, `{}` has {:?} s",
                first.name, first.dt_s, c.name, c.dt_s
            )));
        }
        if !c.t0_s.is_finite() {
            return Err(invalid(format!(
                "channel `{}` starts at t0 = {} s; expected a finite time",
                c.name, c.t0_s
            )));
        }
        if !plain(&c.name) || !c.unit.as_deref().is_none_or(plain) {
            return Err(invalid(format!(
                "channel `{}`: a name or unit holding a tab or line break would break the LVM rows",
                c.name.escape_debug()
            )));
        }
    }
    for key in COPIED_METADATA {
        if let Some(value) = rec.metadata.get(*key) {
            if !plain(value) {
                return Err(invalid(format!(
                    "metadata `{key}` holds a tab or line break: `{}`",
                    value.escape_debug()
                )));
            }
        }
    }
    Ok(())
}

/// Writes `v` so that it parses back to the same bits (Rust's shortest
/// round-trip form; `NaN`, `Inf`, `-Inf` as LabVIEW writes them).
fn write_number<W: Write>(w: &mut W, v: f64) -> io::Result<()> {
    if v.is_nan() {
        w.write_all(b"NaN")
    } else if v.is_infinite() {
        w.write_all(if v > 0.0 { b"Inf" } else { b"-Inf" })
    } else {
        write!(w, "{v:?}")
    }
}

// ---------------------------------------------------------------- lines --

/// The lines of the input, one at a time through one reused buffer.
struct Lines<'a, R> {
    reader: R,
    buf: Vec<u8>,
    /// `\n` (also for `\r\n`) or `\r`, found on the first line.
    terminator: u8,
    /// 1-based number of the line last returned (0 before the first).
    number: usize,
    consumed: u64,
    next_report: u64,
    progress: Option<Progress<'a>>,
}

impl<'a, R: BufRead> Lines<'a, R> {
    fn new(reader: R, progress: Option<Progress<'a>>) -> Self {
        Lines {
            reader,
            buf: Vec::with_capacity(256),
            terminator: b'\n',
            number: 0,
            consumed: 0,
            next_report: PROGRESS_STEP,
            progress,
        }
    }

    fn read_error(&self, path: &Path, e: &io::Error) -> AcquireError {
        AcquireError::line(path, self.number + 1, format!("cannot read the file: {e}"))
    }

    /// The first line, read up to its line ending (which sets the ending of
    /// every later line) or `MAX_FIRST_LINE` bytes; `None` if the input is
    /// empty.
    fn first(&mut self, path: &Path) -> Result<Option<&[u8]>, AcquireError> {
        let mut seen_any = false;
        let mut ending = None;
        while ending.is_none() && self.buf.len() < MAX_FIRST_LINE {
            let available = match self.reader.fill_buf() {
                Ok(b) => b,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(self.read_error(path, &e)),
            };
            if available.is_empty() {
                break;
            }
            seen_any = true;
            let room = MAX_FIRST_LINE - self.buf.len();
            let (take, used) = match available.iter().position(|&b| b == b'\n' || b == b'\r') {
                Some(i) if i <= room => {
                    ending = Some(available[i]);
                    (i, i + 1)
                }
                _ => (available.len().min(room), available.len().min(room)),
            };
            self.buf.extend_from_slice(&available[..take]);
            self.reader.consume(used);
            self.consumed += used as u64;
        }
        if !seen_any {
            return Ok(None);
        }
        if ending == Some(b'\r') {
            // `\r\n` or a lone `\r`: the next byte decides.
            let next = loop {
                match self.reader.fill_buf() {
                    Ok(b) => break b.first().copied(),
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                    Err(e) => return Err(self.read_error(path, &e)),
                }
            };
            if next == Some(b'\n') {
                self.reader.consume(1);
                self.consumed += 1;
            } else {
                self.terminator = b'\r';
            }
        }
        self.number = 1;
        let line = self.buf.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&self.buf);
        Ok(Some(line))
    }

    /// The next line without its line ending, with its 1-based number;
    /// `None` at the end of the input.
    fn next(&mut self, path: &Path) -> Result<Option<(usize, &[u8])>, AcquireError> {
        self.buf.clear();
        let read = loop {
            let mut limited = (&mut self.reader).take(MAX_LINE as u64);
            match limited.read_until(self.terminator, &mut self.buf) {
                Ok(n) => break n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(self.read_error(path, &e)),
            }
        };
        if read == 0 {
            return Ok(None);
        }
        self.number += 1;
        self.consumed += read as u64;
        if self.consumed >= self.next_report {
            if let Some(progress) = self.progress.as_mut() {
                progress(self.consumed);
            }
            self.next_report = (self.consumed / PROGRESS_STEP + 1) * PROGRESS_STEP;
        }
        let mut line = &self.buf[..];
        if let Some(rest) = line.strip_suffix(&[self.terminator]) {
            line = rest;
        } else if read == MAX_LINE {
            return Err(AcquireError::line(
                path,
                self.number,
                format!("line longer than {MAX_LINE} bytes; expected LVM text lines"),
            ));
        }
        if self.terminator == b'\n' {
            line = line.strip_suffix(b"\r").unwrap_or(line);
        }
        Ok(Some((self.number, line)))
    }

    fn report_end(&mut self) {
        if let Some(progress) = self.progress.as_mut() {
            progress(self.consumed);
        }
    }
}

// ----------------------------------------------------------- file header --

/// What `X_Columns` says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum XColumns {
    /// `No`: the first column is there but empty.
    No,
    /// `One`: the first column holds X for every channel.
    One,
    /// `Multi`: an X column before every channel.
    Multi,
}

/// The file header, parsed.
struct FileHeader {
    separator: u8,
    decimal_comma: bool,
    x_columns: XColumns,
    metadata: BTreeMap<String, String>,
    /// Number of its last line (`***End_of_Header***`).
    last_line: usize,
}

/// Reads the file header, from `LabVIEW Measurement` to
/// `***End_of_Header***`.
fn read_file_header<R: BufRead>(
    lines: &mut Lines<'_, R>,
    path: &Path,
) -> Result<FileHeader, AcquireError> {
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
    // The separator is only known once its own line is read, so the few
    // header lines are kept until the end of the header.
    let mut kept: Vec<(usize, Vec<u8>)> = Vec::new();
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
                // Read off the raw line: under `Separator Comma` a decimal
                // comma would look like two empty fields.
                let mark = line
                    .strip_prefix(b"Decimal_Separator")
                    .and_then(|rest| rest.get(1..))
                    .unwrap_or_default()
                    .trim_ascii_start();
                decimal_comma = match mark.first() {
                    Some(b'.') => false,
                    Some(b',') if separator != b',' => true,
                    Some(b',') => {
                        return Err(AcquireError::field(
                            path,
                            *number,
                            2,
                            "decimal separator `,` with separator Comma; expected `.`",
                        ))
                    }
                    _ => {
                        return Err(AcquireError::field(
                            path,
                            *number,
                            2,
                            format!(
                                "expected the decimal separator `.` or `,`, found `{}`",
                                show(&value)
                            ),
                        ))
                    }
                }
            }
            b"X_Columns" => {
                x_columns = match value.as_slice() {
                    b"No" => XColumns::No,
                    b"One" => XColumns::One,
                    b"Multi" => XColumns::Multi,
                    other => {
                        return Err(AcquireError::field(
                            path,
                            *number,
                            2,
                            format!(
                                "expected X_Columns `No`, `One` or `Multi`, found `{}`",
                                show(other)
                            ),
                        ))
                    }
                }
            }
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

// -------------------------------------------------------------- segments --

/// One tag line of a segment header: its number and its fields (the tag is
/// field 0, so field i is column i + 1).
struct TagLine {
    number: usize,
    fields: Vec<Vec<u8>>,
}

impl TagLine {
    /// Field `index` (0-based), trimmed, or empty if the line is shorter.
    fn get(&self, index: usize) -> &[u8] {
        self.fields.get(index).map_or(&[], |f| f.as_slice())
    }
}

/// The segment-header lines the reader uses.
#[derive(Default)]
struct SegmentHeader {
    first_line: usize,
    last_line: usize,
    channels: Option<TagLine>,
    samples: Option<TagLine>,
    units: Option<TagLine>,
    x0: Option<TagLine>,
    delta_x: Option<TagLine>,
}

/// What a column of a data row holds.
#[derive(Debug, Clone, Copy)]
enum Role {
    /// X values; the index of the X column among the X columns.
    X(usize),
    /// The samples of channel j.
    Channel(usize),
}

/// A channel as the first segment defines it.
struct ChannelInfo {
    /// The name in the column-name row, before `Untitled`/dedup renaming.
    raw_name: String,
    name: String,
    unit: Option<String>,
    t0_s: f64,
    dt_s: f64,
    /// 0-based column of its samples.
    column: usize,
}

/// Where the reader is in the file.
enum State {
    /// After the file header, before the first segment header.
    BeforeSegment,
    /// Inside a segment header.
    SegmentHeader(SegmentHeader),
    /// After `***End_of_Header***` of a segment, before its column-name
    /// row or first data row.
    AfterSegmentHeader(SegmentHeader),
    /// Data rows.
    Data,
}

/// The per-segment bookkeeping of data rows.
#[derive(Default)]
struct SegmentRows {
    /// Per X column: the last X value and its line.
    x_last: Vec<Option<(f64, usize)>>,
    /// Per channel: the line of its first empty field in this segment.
    ended: Vec<Option<usize>>,
    /// The first blank line after the data.
    blank_at: Option<usize>,
}

struct Parser<'p> {
    path: &'p Path,
    separator: u8,
    decimal_comma: bool,
    x_columns: XColumns,
    metadata: BTreeMap<String, String>,
    file_header_end: usize,
    state: State,
    /// Line where an unfinished special block started.
    special_since: Option<usize>,
    segments: usize,
    /// Line of the first segment's column-name row (or header end).
    columns_line: usize,
    /// Column roles of a data row, in column order; empty before the first
    /// segment's columns are known.
    roles: Vec<Role>,
    x_count: usize,
    channels: Vec<ChannelInfo>,
    values: Vec<Vec<f64>>,
    rows: SegmentRows,
}

impl<'p> Parser<'p> {
    fn new(path: &'p Path, header: FileHeader) -> Self {
        Parser {
            path,
            separator: header.separator,
            decimal_comma: header.decimal_comma,
            x_columns: header.x_columns,
            metadata: header.metadata,
            file_header_end: header.last_line,
            state: State::BeforeSegment,
            special_since: None,
            segments: 0,
            columns_line: 0,
            roles: Vec::new(),
            x_count: 0,
            channels: Vec::new(),
            values: Vec::new(),
            rows: SegmentRows::default(),
        }
    }

    fn field_error(&self, line: usize, column: usize, message: impl Into<String>) -> AcquireError {
        AcquireError::field(self.path, line, column, message)
    }

    fn is_blank(&self, line: &[u8]) -> bool {
        line.iter()
            .all(|&b| b == self.separator || b.is_ascii_whitespace())
    }

    /// Handles one line after the file header.
    fn line(&mut self, number: usize, line: &[u8]) -> Result<(), AcquireError> {
        if let Some(&b0) = line.first() {
            if b0 == b'*' || b0.is_ascii_alphabetic() {
                let tag = first_field_with(line, self.separator);
                if self.special_since.is_some() {
                    if tag == END_SPECIAL {
                        self.special_since = None;
                    }
                    return Ok(());
                }
                if tag == START_SPECIAL {
                    self.special_since = Some(number);
                    return Ok(());
                }
                if matches!(self.state, State::Data | State::BeforeSegment)
                    && SEGMENT_TAGS.contains(&tag)
                {
                    self.start_segment(number);
                }
            } else if self.special_since.is_some() {
                return Ok(());
            }
        } else if self.special_since.is_some() {
            return Ok(());
        }
        match self.state {
            State::Data => self.data_row(number, line),
            State::BeforeSegment => {
                if self.is_blank(line) {
                    Ok(())
                } else {
                    Err(self.field_error(
                        number,
                        1,
                        format!(
                            "expected a segment header (`Channels`, `Samples`, …) after the file \
                             header (line {}), found `{}`",
                            self.file_header_end,
                            show(first_field_with(line, self.separator))
                        ),
                    ))
                }
            }
            State::SegmentHeader(_) => self.segment_header_line(number, line),
            State::AfterSegmentHeader(_) => {
                if self.is_blank(line) {
                    return Ok(());
                }
                let State::AfterSegmentHeader(header) =
                    std::mem::replace(&mut self.state, State::Data)
                else {
                    unreachable!("matched above")
                };
                let first = first_field_with(line, self.separator);
                if first == X_VALUE {
                    self.column_row(number, line, &header)
                } else if first.is_empty() || parse_number(first, self.decimal_comma).is_some() {
                    self.no_column_row(number, &header)?;
                    self.data_row(number, line)
                } else {
                    Err(self.field_error(
                        number,
                        1,
                        format!(
                            "expected the column-name row (`X_Value`, the channel names, \
                             `Comment`) after the segment header ending at line {}, found `{}`",
                            header.last_line,
                            show(first)
                        ),
                    ))
                }
            }
        }
    }

    fn start_segment(&mut self, number: usize) {
        self.segments += 1;
        self.state = State::SegmentHeader(SegmentHeader {
            first_line: number,
            ..SegmentHeader::default()
        });
    }

    fn segment_header_line(&mut self, number: usize, line: &[u8]) -> Result<(), AcquireError> {
        let separator = self.separator;
        let blank = self.is_blank(line);
        let State::SegmentHeader(header) = &mut self.state else {
            unreachable!("called in the segment-header state")
        };
        if blank {
            return Ok(());
        }
        let tag = first_field_with(line, separator);
        if tag == END_OF_HEADER {
            header.last_line = number;
            let header = std::mem::take(header);
            self.state = State::AfterSegmentHeader(header);
            return Ok(());
        }
        if tag == X_VALUE || tag.is_empty() || parse_number(tag, self.decimal_comma).is_some() {
            let first_line = header.first_line;
            return Err(self.field_error(
                number,
                1,
                format!(
                    "`{}` inside the segment header that starts at line {first_line}; \
                     expected `***End_of_Header***` first",
                    show(line)
                ),
            ));
        }
        let slot = match tag {
            b"Channels" => &mut header.channels,
            b"Samples" => &mut header.samples,
            b"Y_Unit_Label" => &mut header.units,
            b"X0" => &mut header.x0,
            b"Delta_X" => &mut header.delta_x,
            _ => return Ok(()),
        };
        *slot = Some(TagLine {
            number,
            fields: line
                .split(|&b| b == separator)
                .map(|f| f.trim_ascii().to_vec())
                .collect(),
        });
        Ok(())
    }

    /// The number of channels that `Channels` states, if it does.
    fn stated_channels(
        &self,
        header: &SegmentHeader,
    ) -> Result<Option<(usize, usize)>, AcquireError> {
        let Some(tag) = &header.channels else {
            return Ok(None);
        };
        let text = tag.get(1);
        match std::str::from_utf8(text)
            .ok()
            .and_then(|s| s.parse::<usize>().ok())
        {
            Some(n) => Ok(Some((n, tag.number))),
            None => Err(self.field_error(
                tag.number,
                2,
                format!("expected the number of channels, found `{}`", show(text)),
            )),
        }
    }

    /// The column-name row of a segment.
    fn column_row(
        &mut self,
        number: usize,
        line: &[u8],
        header: &SegmentHeader,
    ) -> Result<(), AcquireError> {
        let mut names: Vec<&[u8]> = line
            .split(|&b| b == self.separator)
            .map(<[u8]>::trim_ascii)
            .collect();
        while names.last().is_some_and(|n| n.is_empty()) {
            names.pop();
        }
        if names.len() > 1 && names.last() == Some(&COMMENT) {
            names.pop();
        }
        let channel_count = match self.x_columns {
            // names[0] is `X_Value`: the caller checked.
            XColumns::No | XColumns::One => names.len() - 1,
            XColumns::Multi => {
                if names.len() % 2 != 0 {
                    return Err(self.field_error(
                        number,
                        names.len() + 1,
                        format!(
                            "X_Columns is Multi, so columns come in `X_Value`, channel pairs; \
                             found {} columns before `Comment`, expected the name of channel {}",
                            names.len(),
                            names.len() / 2 + 1
                        ),
                    ));
                }
                for (k, name) in names.iter().enumerate().step_by(2) {
                    if *name != X_VALUE {
                        return Err(self.field_error(
                            number,
                            k + 1,
                            format!(
                                "X_Columns is Multi: expected `X_Value` before channel {}, found `{}`",
                                k / 2 + 1,
                                show(name)
                            ),
                        ));
                    }
                }
                names.len() / 2
            }
        };
        let columns: Vec<(usize, String)> = (0..channel_count)
            .map(|j| {
                let column = self.channel_column(j);
                (column, decode_text(names[column]))
            })
            .collect();
        let stated = self.stated_channels(header)?;
        self.check_stated(stated, columns.len(), number, "the column-name row")?;
        self.define_columns(number, header, columns)
    }

    /// A segment whose header is followed directly by data: later segments
    /// keep the columns they have; the first needs `Channels`.
    fn no_column_row(&mut self, number: usize, header: &SegmentHeader) -> Result<(), AcquireError> {
        let stated = self.stated_channels(header)?;
        let columns: Vec<(usize, String)> = if self.segments > 1 {
            self.channels
                .iter()
                .map(|c| (c.column, c.raw_name.clone()))
                .collect()
        } else {
            let Some((n, _)) = stated else {
                return Err(self.field_error(
                    number,
                    1,
                    format!(
                        "expected the column-name row (`X_Value`, the channel names, `Comment`) \
                         after the segment header ending at line {}, or a `Channels` tag in it",
                        header.last_line
                    ),
                ));
            };
            (0..n)
                .map(|j| (self.channel_column(j), String::new()))
                .collect()
        };
        self.check_stated(
            stated,
            columns.len(),
            header.last_line,
            "the segment header",
        )?;
        self.define_columns(header.last_line, header, columns)
    }

    /// The 0-based column of channel `j`'s samples.
    fn channel_column(&self, j: usize) -> usize {
        match self.x_columns {
            XColumns::Multi => 2 * j + 1,
            XColumns::No | XColumns::One => j + 1,
        }
    }

    /// Checks `Channels` (if stated) against the `found` channel columns.
    fn check_stated(
        &self,
        stated: Option<(usize, usize)>,
        found: usize,
        number: usize,
        source: &str,
    ) -> Result<(), AcquireError> {
        match stated {
            Some((n, tag_line)) if n != found => Err(self.field_error(
                tag_line,
                2,
                format!(
                    "`Channels` is {n}, but {source} at line {number} has {found} channel columns \
                     (X_Columns {}); expected them to agree",
                    x_columns_name(self.x_columns)
                ),
            )),
            _ => Ok(()),
        }
    }

    /// Sets up (first segment) or checks (later segments) the channels;
    /// `columns` holds each channel's 0-based column and its raw name.
    fn define_columns(
        &mut self,
        number: usize,
        header: &SegmentHeader,
        columns: Vec<(usize, String)>,
    ) -> Result<(), AcquireError> {
        if self.segments > 1 {
            return self.check_later_segment(number, header, &columns);
        }
        let unit_of = |column: usize| {
            header
                .units
                .as_ref()
                .map(|t| t.get(column))
                .filter(|u| !u.is_empty())
                .map(decode_text)
        };
        let mut used = HashSet::new();
        let mut channels = Vec::with_capacity(columns.len());
        for (j, (column, raw_name)) in columns.into_iter().enumerate() {
            let base = if raw_name.is_empty() {
                format!("Untitled {}", j + 1)
            } else {
                raw_name.clone()
            };
            let mut name = base.clone();
            let mut k = 2;
            while used.contains(&name) {
                name = format!("{base} {k}");
                k += 1;
            }
            used.insert(name.clone());
            let t0_s = match &header.x0 {
                Some(tag) if !tag.get(column).is_empty() => {
                    self.header_number(tag, column, &name)?
                }
                _ => 0.0,
            };
            let dt_s = self.delta_x(header, column, &name)?;
            channels.push(ChannelInfo {
                raw_name,
                name,
                unit: unit_of(column),
                t0_s,
                dt_s,
                column,
            });
        }
        let reserve = |column: usize| {
            header
                .samples
                .as_ref()
                .and_then(|t| {
                    std::str::from_utf8(t.get(column))
                        .ok()?
                        .parse::<usize>()
                        .ok()
                })
                .unwrap_or(0)
                .min(MAX_RESERVE)
        };
        self.values = channels
            .iter()
            .map(|c| Vec::with_capacity(reserve(c.column)))
            .collect();
        let mut roles = Vec::new();
        match self.x_columns {
            XColumns::No | XColumns::One => {
                roles.push(Role::X(0));
                roles.extend((0..channels.len()).map(Role::Channel));
                self.x_count = 1;
            }
            XColumns::Multi => {
                for j in 0..channels.len() {
                    roles.push(Role::X(j));
                    roles.push(Role::Channel(j));
                }
                self.x_count = channels.len();
            }
        }
        self.roles = roles;
        self.channels = channels;
        self.columns_line = number;
        self.start_rows();
        Ok(())
    }

    fn check_later_segment(
        &mut self,
        number: usize,
        header: &SegmentHeader,
        columns: &[(usize, String)],
    ) -> Result<(), AcquireError> {
        let segment = self.segments;
        if columns.len() != self.channels.len() {
            return Err(AcquireError::line(
                self.path,
                number,
                format!(
                    "segment {segment} has {} channels, the first segment {} (column-name row at \
                     line {}); expected the same channels in every segment",
                    columns.len(),
                    self.channels.len(),
                    self.columns_line
                ),
            ));
        }
        for (c, (column, raw_name)) in self.channels.iter().zip(columns) {
            if *raw_name != c.raw_name {
                return Err(self.field_error(
                    number,
                    column + 1,
                    format!(
                        "segment {segment} names this channel `{raw_name}` where the first \
                         segment has `{}` (line {}); expected the same channels in every segment",
                        c.raw_name, self.columns_line
                    ),
                ));
            }
            if let Some(tag) = &header.units {
                let unit = Some(tag.get(*column))
                    .filter(|u| !u.is_empty())
                    .map(decode_text);
                if unit != c.unit {
                    return Err(self.field_error(
                        tag.number,
                        column + 1,
                        format!(
                            "segment {segment} gives channel `{}` the unit `{}` where the first \
                             segment has `{}`; expected the same unit in every segment",
                            c.name,
                            unit.unwrap_or_default(),
                            c.unit.as_deref().unwrap_or_default()
                        ),
                    ));
                }
            }
        }
        self.start_rows();
        Ok(())
    }

    fn start_rows(&mut self) {
        self.rows = SegmentRows {
            x_last: vec![None; self.x_count],
            ended: vec![None; self.channels.len()],
            blank_at: None,
        };
    }

    fn header_number(
        &self,
        tag: &TagLine,
        column: usize,
        channel: &str,
    ) -> Result<f64, AcquireError> {
        let text = tag.get(column);
        parse_number(text, self.decimal_comma).ok_or_else(|| {
            self.field_error(
                tag.number,
                column + 1,
                format!(
                    "expected a number for channel `{channel}` (decimal separator `{}`), found `{}`",
                    self.decimal_char(),
                    show(text)
                ),
            )
        })
    }

    fn delta_x(
        &self,
        header: &SegmentHeader,
        column: usize,
        channel: &str,
    ) -> Result<f64, AcquireError> {
        let Some(tag) = &header.delta_x else {
            return Err(AcquireError::line(
                self.path,
                header.last_line,
                format!(
                    "the segment header (lines {}–{}) has no `Delta_X`; expected the sample \
                     spacing of each channel",
                    header.first_line, header.last_line
                ),
            ));
        };
        if tag.get(column).is_empty() {
            return Err(self.field_error(
                tag.number,
                column + 1,
                format!("`Delta_X` is empty; expected the sample spacing of channel `{channel}`"),
            ));
        }
        let dt = self.header_number(tag, column, channel)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(self.field_error(
                tag.number,
                column + 1,
                format!("`Delta_X` of channel `{channel}` is {dt}; expected a finite spacing > 0"),
            ));
        }
        Ok(dt)
    }

    fn decimal_char(&self) -> char {
        if self.decimal_comma {
            ','
        } else {
            '.'
        }
    }

    /// One data row: the hot loop of the reader.
    fn data_row(&mut self, number: usize, line: &[u8]) -> Result<(), AcquireError> {
        if self.is_blank(line) {
            self.rows.blank_at.get_or_insert(number);
            return Ok(());
        }
        if let Some(blank) = self.rows.blank_at {
            return Err(self.field_error(
                number,
                1,
                format!(
                    "data after the blank line {blank}, which ended segment {}; expected a \
                     segment header (`Channels`, …) or the end of the file",
                    self.segments
                ),
            ));
        }
        let separator = self.separator;
        let decimal_comma = self.decimal_comma;
        let mut fields = line.split(|&b| b == separator);
        for (i, &role) in self.roles.iter().enumerate() {
            let Some(field) = fields.next() else {
                return Err(self.truncated(number, i));
            };
            let field = field.trim_ascii();
            match role {
                Role::X(k) => {
                    if field.is_empty() {
                        continue;
                    }
                    let Some(x) = parse_number(field, decimal_comma) else {
                        return Err(self.not_a_number(number, i, field, "an X value"));
                    };
                    if !x.is_finite() {
                        return Err(self.field_error(
                            number,
                            i + 1,
                            format!("expected a finite X value, found `{}`", show(field)),
                        ));
                    }
                    if let Some((previous, previous_line)) = self.rows.x_last[k] {
                        if x < previous {
                            return Err(self.field_error(
                                number,
                                i + 1,
                                format!(
                                    "X value {x} is less than {previous} on line {previous_line}; \
                                     expected X values that never decrease"
                                ),
                            ));
                        }
                    }
                    self.rows.x_last[k] = Some((x, number));
                }
                Role::Channel(j) => {
                    if field.is_empty() {
                        self.rows.ended[j].get_or_insert(number);
                        continue;
                    }
                    if let Some(empty_line) = self.rows.ended[j] {
                        return Err(self.field_error(
                            number,
                            i + 1,
                            format!(
                                "value `{}` of channel `{}` after its empty field on line \
                                 {empty_line}; a gap in the data cannot be filled (a channel's \
                                 values must be its leading non-empty fields)",
                                show(field),
                                self.channels[j].name
                            ),
                        ));
                    }
                    let Some(v) = parse_number(field, decimal_comma) else {
                        let what = format!("a sample of channel `{}`", self.channels[j].name);
                        return Err(self.not_a_number(number, i, field, &what));
                    };
                    self.values[j].push(v);
                }
            }
        }
        Ok(())
    }

    fn truncated(&self, number: usize, fields: usize) -> AcquireError {
        let channels = self.channels.len();
        self.field_error(
            number,
            fields + 1,
            format!(
                "the row ends after {fields} fields; expected {} (X_Columns {}: the column-name \
                 row at line {} has {channels} channels)",
                self.roles.len(),
                x_columns_name(self.x_columns),
                self.columns_line
            ),
        )
    }

    fn not_a_number(&self, number: usize, index: usize, field: &[u8], what: &str) -> AcquireError {
        let found = if std::str::from_utf8(field).is_ok() {
            format!("`{}`", show(field))
        } else {
            format!("bytes that are not UTF-8 text (`{}`)", show(field))
        };
        self.field_error(
            number,
            index + 1,
            format!(
                "expected {what}, a number with decimal separator `{}`; found {found}",
                self.decimal_char()
            ),
        )
    }

    /// The recording, once every line has been handled; `last_line` is the
    /// number of the file's last line.
    fn finish(self, last_line: usize) -> Result<Recording, AcquireError> {
        if let Some(start) = self.special_since {
            return Err(AcquireError::line(
                self.path,
                last_line,
                format!(
                    "the file ends inside the special block starting at line {start}; expected \
                     `***End_Special***`"
                ),
            ));
        }
        match &self.state {
            State::Data => {}
            State::BeforeSegment => {
                return Err(AcquireError::line(
                    self.path,
                    last_line,
                    format!(
                        "no data segment after the file header (line {}); expected a segment \
                         header (`Channels`, `Samples`, …, `***End_of_Header***`)",
                        self.file_header_end
                    ),
                ))
            }
            State::SegmentHeader(header) => {
                return Err(AcquireError::line(
                    self.path,
                    last_line,
                    format!(
                        "the file ends inside the segment header that starts at line {}; \
                         expected `***End_of_Header***`",
                        header.first_line
                    ),
                ))
            }
            State::AfterSegmentHeader(header) => {
                if self.segments == 1 {
                    return Err(AcquireError::line(
                        self.path,
                        last_line,
                        format!(
                            "the file ends after the segment header (line {}); expected the \
                             column-name row (`X_Value`, the channel names, `Comment`)",
                            header.last_line
                        ),
                    ));
                }
            }
        }
        let channels = self
            .channels
            .into_iter()
            .zip(self.values)
            .map(|(info, mut values)| {
                values.shrink_to_fit();
                Channel {
                    name: info.name,
                    unit: info.unit,
                    t0_s: info.t0_s,
                    dt_s: info.dt_s,
                    values,
                }
            })
            .collect();
        Ok(Recording {
            source: self.path.to_path_buf(),
            format: SourceFormat::Lvm,
            segments: self.segments,
            metadata: self.metadata,
            channels,
        })
    }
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

/// Parses a trimmed numeric field without allocating. `None` if the field
/// is not a number (or not UTF-8).
///
/// Plain decimals, which is what LabVIEW writes in data rows
/// (`-0.052530`), take [`parse_plain_decimal`]; anything else (exponents,
/// `NaN`, `Inf`, long mantissas) goes to `str::parse`, after swapping a
/// decimal comma for a point in a stack buffer.
fn parse_number(field: &[u8], decimal_comma: bool) -> Option<f64> {
    let mark = if decimal_comma { b',' } else { b'.' };
    parse_plain_decimal(field, mark).or_else(|| parse_general(field, decimal_comma))
}

/// 10^k for k = 0..=22, all exact in an `f64`.
const POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// `[-]digits[<mark>digits]` by Clinger's fast path (W. D. Clinger, "How to
/// read floating point numbers accurately", PLDI 1990): when the digits
/// without the mark form an integer w ≤ 2^53 and there are k ≤ 22 digits
/// after the mark, w and 10^k are exact doubles, so the one IEEE division
/// w / 10^k is the correctly rounded value, the same as `str::parse`
/// returns. `None` for any other form, which the caller parses in full.
fn parse_plain_decimal(field: &[u8], mark: u8) -> Option<f64> {
    let (negative, digits) = match field.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, field),
    };
    // Digits beyond 19 may wrap `w`; such fields are rejected below.
    let mut w: u64 = 0;
    let mut i = 0;
    while let Some(&b) = digits.get(i).filter(|b| b.is_ascii_digit()) {
        w = w.wrapping_mul(10).wrapping_add(u64::from(b - b'0'));
        i += 1;
    }
    let mut count = i;
    let mut k = 0;
    if digits.get(i) == Some(&mark) {
        i += 1;
        let start = i;
        while let Some(&b) = digits.get(i).filter(|b| b.is_ascii_digit()) {
            w = w.wrapping_mul(10).wrapping_add(u64::from(b - b'0'));
            i += 1;
        }
        k = i - start;
        count += k;
    }
    // 19 digits always fit a u64.
    if i != digits.len() || count == 0 || count > 19 || w > 1 << 53 || k >= POWERS_OF_TEN.len() {
        return None;
    }
    let v = w as f64 / POWERS_OF_TEN[k];
    Some(if negative { -v } else { v })
}

/// `str::parse`, after swapping a decimal comma for a point (in a stack
/// buffer unless the field is unusually long).
fn parse_general(field: &[u8], decimal_comma: bool) -> Option<f64> {
    if !decimal_comma {
        return std::str::from_utf8(field).ok()?.parse().ok();
    }
    let swap = |b: &u8| if *b == b',' { b'.' } else { *b };
    if field.len() <= NUMBER_BUF {
        let mut buf = [0u8; NUMBER_BUF];
        for (d, s) in buf.iter_mut().zip(field) {
            *d = swap(s);
        }
        std::str::from_utf8(&buf[..field.len()]).ok()?.parse().ok()
    } else {
        String::from_utf8(field.iter().map(swap).collect())
            .ok()?
            .parse()
            .ok()
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    /// A file of `fixtures/lvm-samples` (real LabVIEW files copied from
    /// `../shared/data/lvm-samples`, MIT, see its README and LICENSE).
    macro_rules! sample {
        ($name:literal) => {
            Path::new(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/fixtures/lvm-samples/",
                $name
            ))
        };
    }

    fn parse(text: &[u8]) -> Result<Recording, AcquireError> {
        parse_lvm(Cursor::new(text), Path::new("mem.lvm"), None)
    }

    /// A tab-separated LVM 2 file header (lines 1–10) with decimal point
    /// and the given `X_Columns`, followed by `rest`.
    fn file(x_columns: &str, rest: &str) -> String {
        format!(
            "LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n\
             Decimal_Separator\t.\nMulti_Headings\tYes\nX_Columns\t{x_columns}\n\
             Time_Pref\tRelative\n***End_of_Header***\t\n\t\n{rest}"
        )
    }

    /// A segment header for channels `force` (N) and `speed` (m/s) at
    /// 1 kHz, lines 11–18 after [`file`]'s header; data rows from line 19.
    const SEGMENT: &str = "Channels\t2\t\t\nSamples\t3\t3\t\nY_Unit_Label\tN\tm/s\t\n\
        X_Dimension\tTime\tTime\t\nX0\t0.5\t0.5\t\nDelta_X\t0.001\t0.001\t\n\
        ***End_of_Header***\t\t\t\nX_Value\tforce\tspeed\tComment\n";

    /// [`SEGMENT`] for `X_Columns Multi`: the same lines, the values of
    /// each channel in the column after its X column.
    fn multi_segment() -> String {
        SEGMENT
            .replace("\t3\t3\t", "\t3\t\t3\t")
            .replace("\tN\tm/s\t", "\tN\t\tm/s\t")
            .replace("\tTime\tTime\t", "\tTime\t\tTime\t")
            .replace("\t0.5\t0.5\t", "\t0.5\t\t0.5\t")
            .replace("\t0.001\t0.001\t", "\t0.001\t\t0.001\t")
            .replace("X_Value\tforce\tspeed", "X_Value\tforce\tX_Value\tspeed")
    }

    /// The error of parsing `text`, which must name `line` and `column`
    /// and contain `needle`.
    fn assert_field_error(text: &str, line: usize, column: usize, needle: &str) {
        let err = parse(text.as_bytes()).expect_err("the input is invalid");
        let message = err.to_string();
        assert!(
            message.contains(&format!("line {line}, column {column}:")),
            "expected line {line}, column {column}: {message}"
        );
        assert!(
            message.contains(needle),
            "expected `{needle}` in: {message}"
        );
        assert!(message.starts_with("mem.lvm: "), "{message}");
    }

    /// The error of parsing `text`, which must name `line` (no column).
    fn assert_line_error(text: &[u8], line: usize, needle: &str) {
        let err = parse(text).expect_err("the input is invalid");
        let message = err.to_string();
        assert!(
            matches!(err, AcquireError::Line { line: l, .. } if l == line),
            "expected line {line}: {message}"
        );
        assert!(
            message.contains(needle),
            "expected `{needle}` in: {message}"
        );
    }

    fn names(rec: &Recording) -> Vec<&str> {
        rec.channels.iter().map(|c| c.name.as_str()).collect()
    }

    fn units(rec: &Recording) -> Vec<Option<&str>> {
        rec.channels.iter().map(|c| c.unit.as_deref()).collect()
    }

    /// FNV-1a (64 bit) over the little-endian bytes of `values`: a checksum
    /// of every bit, computed the same way in the Python cross-check.
    fn fnv1a(values: &[f64]) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for v in values {
            for b in v.to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
        h
    }

    // Reference values. Every array and number below was printed by the
    // Python reader `lvm_read` 1.26 (`lvm_read.read(path,
    // read_from_pickle=False, dump_file=False)`), which parses with
    // `float()`; both it and `str::parse` round correctly, so the values
    // must agree bit for bit and are compared with `==`. Names and units
    // were read off the files byte by byte (`od -c`) where lvm_read
    // differs; each such place is said.

    #[test]
    fn short_lvm_decimal_comma_without_x_values() {
        let rec = read_lvm(sample!("short.lvm"), None).unwrap();
        assert_eq!(rec.format, SourceFormat::Lvm);
        assert_eq!(rec.segments, 1);
        assert_eq!(names(&rec), ["Excitation (Trigger)", "Response (Trigger)"]);
        assert_eq!(units(&rec), [Some("Newtons"), Some("m/s^2")]);
        for c in &rec.channels {
            // `3,906250E-5` with a decimal comma, `0,0000000000000000E+0`.
            assert_eq!(c.dt_s, 3.90625e-5);
            assert_eq!(c.t0_s, 0.0);
        }
        assert_eq!(
            rec.channels[0].values,
            [
                0.914018, 0.537321, 0.616905, 0.895449, 0.57446, 0.516099, 1.046658, 0.39407,
                0.741586, 0.680572
            ]
        );
        assert_eq!(
            rec.channels[1].values,
            [
                1.204792, 1.208403, 1.213915, 1.212205, 1.222088, 1.218223, 1.213408, 1.221011,
                1.211888, 1.212775
            ]
        );
        let meta = |k: &str| rec.metadata.get(k).map(String::as_str);
        assert_eq!(meta("Decimal_Separator"), Some(","));
        assert_eq!(meta("X_Columns"), Some("No"));
        assert_eq!(meta("Writer_Version"), Some("2"));
        assert_eq!(meta("Date"), Some("2013/02/19"));
        assert_eq!(meta("Time"), Some("09:51:39,1970510124996275989"));
        assert_eq!(meta("Operator"), Some("JS"));
    }

    #[test]
    fn short_new_line_end_reads_like_short() {
        // Byte for byte (`cmp`, `od -c`) this file is short.lvm plus one
        // more `\n` at the end, i.e. a trailing empty line; neither file
        // holds a `\r`. Lone-`\r` and `\r\n` endings are tested on
        // generated text below.
        let a = read_lvm(sample!("short.lvm"), None).unwrap();
        let b = read_lvm(sample!("short_new_line_end.lvm"), None).unwrap();
        assert_eq!(a.channels, b.channels);
        assert_eq!(a.metadata, b.metadata);
        assert_eq!(b.segments, 1);
    }

    #[test]
    fn multi_time_column_one_x_column_per_channel() {
        let rec = read_lvm(sample!("multi_time_column.lvm"), None).unwrap();
        assert_eq!(names(&rec), ["Voltage", "Acceleration"]);
        assert_eq!(units(&rec), [Some("Volts"), Some("g")]);
        for c in &rec.channels {
            assert_eq!(c.dt_s, 1.953125e-5);
            assert_eq!(c.t0_s, 0.0);
        }
        // The header says 51200 samples; the file holds 3 rows.
        assert_eq!(rec.channels[0].values, [-0.035229, -0.034882, -0.034191]);
        assert_eq!(rec.channels[1].values, [0.532608, 0.502991, 0.467541]);
    }

    #[test]
    fn no_decimal_separator_line_means_a_point() {
        let rec = read_lvm(sample!("no_decimal_separator.lvm"), None).unwrap();
        assert!(!rec.metadata.contains_key("Decimal_Separator"));
        assert_eq!(rec.metadata["Writer_Version"], "0.92");
        assert_eq!(names(&rec), ["ax", "ay", "az"]);
        assert_eq!(units(&rec), [Some("g"); 3]);
        for c in &rec.channels {
            assert_eq!(c.dt_s, 0.00025);
        }
        assert_eq!(
            rec.channels[0].values,
            [-0.008807, -0.025979, -0.011987, 0.059248]
        );
        assert_eq!(
            rec.channels[1].values,
            [-0.028189, -0.03106, -0.013517, -0.021172]
        );
        assert_eq!(
            rec.channels[2].values,
            [0.021503, -0.005606, 0.007789, -0.009433]
        );
    }

    #[test]
    fn with_comments_comment_column_and_windows_1252_names() {
        let rec = read_lvm(sample!("with_comments.lvm"), None).unwrap();
        // The file is Windows-1252: `Press\xE3o`, `(\xB0C)`. lvm_read opens
        // it as UTF-8 with errors='ignore' and drops those bytes, giving
        // `Presso ABS. (MPa)`, `Temperatura (C)` and the unit `C`.
        assert_eq!(
            names(&rec),
            ["Pressão ABS. (MPa)", "Temperatura (°C)", "Volume (ml)"]
        );
        assert_eq!(units(&rec), [Some("MPa"), Some("°C"), Some("ml")]);
        // Irregular X (0, 0.328878, 1.208397, …) is checked but not used:
        // the channels are uniform at Delta_X = 1.
        for c in &rec.channels {
            assert_eq!(c.dt_s, 1.0);
            assert_eq!(c.t0_s, 0.0);
        }
        // lvm_read returns the Comment column as a fifth, all-NaN data
        // column (and the texts in `comments`); here it is not a channel.
        assert_eq!(rec.channels.len(), 3);
        assert_eq!(
            rec.channels[0].values,
            [
                1.833787, 1.522167, 1.682756, 1.629925, 1.750564, 1.707209, 1.52022, 1.89337,
                1.717152
            ]
        );
        assert_eq!(
            rec.channels[1].values,
            [
                5.479238, 5.310735, 5.359307, 5.407757, 5.546002, 5.363078, 5.373609, 5.619287,
                5.407475
            ]
        );
        assert_eq!(
            rec.channels[2].values,
            [0.0, 89.8214, 89.8215, 89.8218, 89.8219, 89.8217, 89.8216, 89.8215, 89.8217]
        );
    }

    #[test]
    fn with_empty_fields_keeps_channels_without_samples() {
        let rec = read_lvm(sample!("with_empty_fields.lvm"), None).unwrap();
        assert_eq!(
            names(&rec),
            [
                "Dev0/Ai0",
                "Dev0/Ai2",
                "Untitled",
                "Untitled 1",
                "Untitled 2",
                "Untitled 3",
                "Dev0/Ai0 1"
            ]
        );
        // No Y_Unit_Label line in this file.
        assert_eq!(units(&rec), [None; 7]);
        let dts: Vec<f64> = rec.channels.iter().map(|c| c.dt_s).collect();
        assert_eq!(dts, [0.001, 0.001, 1.0, 1.0, 1.0, 1.0, 0.001]);
        // lvm_read fills the four empty columns with NaN (7 rows each);
        // they hold no samples.
        let lens: Vec<usize> = rec.channels.iter().map(Channel::len).collect();
        assert_eq!(lens, [7, 7, 0, 0, 0, 0, 7]);
        let ai0 = [
            -0.011923, -0.009206, -0.01464, -0.01464, -0.01464, -0.01464, -0.020074,
        ];
        assert_eq!(rec.channels[0].values, ai0);
        assert_eq!(
            rec.channels[1].values,
            [7.254639, 7.254639, 7.250977, 7.250977, 7.250977, 7.250977, 7.254639]
        );
        assert_eq!(rec.channels[6].values, ai0);
    }

    #[test]
    fn long_single_header_reads_past_the_header_sample_count() {
        let mut reports = Vec::new();
        let mut progress = |b: u64| reports.push(b);
        let rec = read_lvm(
            sample!("long_single_header_multi_ch.lvm"),
            Some(&mut progress),
        )
        .unwrap();
        assert_eq!(rec.segments, 1);
        assert_eq!(names(&rec), ["F", "m_1", "m_2"]);
        assert_eq!(units(&rec), [Some("g"), Some("m/s^2"), Some("m/s^2")]);
        // The header says 8192 samples, LabVIEW appended 16384 rows; lvm_read
        // returns all 16384 as well (it ignores `Samples`).
        // Checked values, per channel: rows 0, 8191, 8192 (the first past the
        // header's count), 16383; the sequential sum; FNV-1a of all values.
        let expected: [(f64, f64, f64, f64, f64, u64); 3] = [
            (
                0.05253,
                0.052156,
                0.052115,
                0.052073,
                858.7683249999908,
                0xd7b5_8b91_a27d_e6a4,
            ),
            (
                0.234571,
                0.240408,
                0.210231,
                0.235689,
                3777.9621392677122,
                0xe633_1fa7_723d_fb5f,
            ),
            (
                0.24444,
                0.254688,
                0.276808,
                0.263686,
                3986.9599365419517,
                0x7b4f_420f_b4bb_792c,
            ),
        ];
        for (c, &(v0, v8191, v8192, last, sum, hash)) in rec.channels.iter().zip(&expected) {
            assert_eq!(c.len(), 16384, "{}", c.name);
            assert_eq!(c.dt_s, 0.000977);
            assert_eq!(
                (c.values[0], c.values[8191], c.values[8192], c.values[16383]),
                (v0, v8191, v8192, last)
            );
            assert_eq!(c.values.iter().fold(0.0, |s, v| s + v), sum, "{}", c.name);
            assert_eq!(fnv1a(&c.values), hash, "{}", c.name);
        }
        // 461 408 bytes: no megabyte boundary, so one report, at the end.
        assert_eq!(reports, [461_408]);
    }

    #[test]
    fn crlf_and_lone_cr_line_endings_read_like_lf() {
        let text = file("One", &format!("{SEGMENT}0.000\t1\t2\n0.001\t3\t4\n"));
        let lf = parse(text.as_bytes()).unwrap();
        assert_eq!(lf.channels[0].values, [1.0, 3.0]);
        for ending in ["\r\n", "\r"] {
            let other = text.replace('\n', ending);
            let rec = parse(other.as_bytes()).unwrap();
            assert_eq!(rec.channels, lf.channels, "ending {ending:?}");
            assert_eq!(rec.metadata, lf.metadata);
            // Line numbers count the same way.
            let bad = other.replace("0.001\t3", "0.001\tx");
            let message = parse(bad.as_bytes()).unwrap_err().to_string();
            assert!(message.contains("line 20, column 2"), "{message}");
        }
        // A byte-order mark before the first line is skipped.
        let bom = format!("\u{FEFF}{text}");
        assert_eq!(parse(bom.as_bytes()).unwrap().channels, lf.channels);
    }

    #[test]
    fn comma_and_semicolon_separators() {
        let text = file(
            "One",
            &format!("{SEGMENT}0.000\t1.5\t2\t\n0.001\t-3e-3\tNaN\tnote\n"),
        );
        let tab = parse(text.as_bytes()).unwrap();
        assert_eq!(tab.channels[0].values, [1.5, -3e-3]);
        assert!(tab.channels[1].values[1].is_nan());
        let comma = text
            .replace('\t', ",")
            .replace("Separator,Tab", "Separator,Comma");
        let rec = parse(comma.as_bytes()).unwrap();
        assert_eq!(rec.metadata["Separator"], "Comma");
        assert_eq!(names(&rec), names(&tab));
        assert_eq!(rec.channels[0].values, tab.channels[0].values);
        let semicolon = text
            .replace('\t', ";")
            .replace("Separator;Tab", "Separator;Semicolon")
            .replace("Decimal_Separator;.", "Decimal_Separator;,")
            .replace("1.5", "1,5")
            .replace("0.5", "0,5");
        let rec = parse(semicolon.as_bytes()).unwrap();
        assert_eq!(rec.channels[0].values, tab.channels[0].values);
        assert_eq!(rec.channels[0].t0_s, 0.5);
        // A comma cannot be both separator and decimal mark.
        let both = comma.replace("Decimal_Separator,.", "Decimal_Separator,,");
        assert_field_error(&both, 5, 2, "expected `.`");
    }

    #[test]
    fn numbers_as_labview_writes_them() {
        let rows = "0\t12\t-7\n1\t+1.25E+2\tInf\n2\t-Inf\t1e-310\n3\tnan\t.5\n";
        let rec = parse(file("One", &format!("{SEGMENT}{rows}")).as_bytes()).unwrap();
        let force = &rec.channels[0].values;
        let speed = &rec.channels[1].values;
        assert_eq!(force[..3], [12.0, 125.0, f64::NEG_INFINITY]);
        assert!(force[3].is_nan());
        assert_eq!(speed[..], [-7.0, f64::INFINITY, 1e-310, 0.5]);
        // A decimal comma in a field longer than the stack buffer.
        let long = format!("0,{}1", "0".repeat(80));
        assert_eq!(parse_number(long.as_bytes(), true), Some(1e-81));
        assert_eq!(parse_number(b"1,5", true), Some(1.5));
        assert_eq!(parse_number(b"1,5", false), None);
    }

    #[test]
    fn fast_decimal_path_agrees_with_str_parse_bit_for_bit() {
        // The oracle is `str::parse` (correctly rounded). Random digit
        // strings of every length around the fast path's limits (19 digits,
        // 2^53, 22 decimals), with and without sign, and both marks.
        let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = |m: u64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state % m
        };
        let mut fast = 0;
        for _ in 0..200_000 {
            let int_digits = next(12) as usize;
            let frac_digits = next(25) as usize;
            let mut text = String::new();
            if next(2) == 0 {
                text.push('-');
            }
            for _ in 0..int_digits {
                text.push(char::from(b'0' + next(10) as u8));
            }
            if frac_digits > 0 || next(4) == 0 {
                text.push('.');
            }
            for _ in 0..frac_digits {
                text.push(char::from(b'0' + next(10) as u8));
            }
            let expected: Option<f64> = text.parse().ok();
            let got = parse_number(text.as_bytes(), false);
            assert_eq!(got.map(f64::to_bits), expected.map(f64::to_bits), "{text}");
            let comma = text.replace('.', ",");
            let got = parse_number(comma.as_bytes(), true);
            assert_eq!(got.map(f64::to_bits), expected.map(f64::to_bits), "{comma}");
            fast += usize::from(parse_plain_decimal(text.as_bytes(), b'.').is_some());
        }
        // Both paths were exercised.
        assert!((50_000..150_000).contains(&fast), "{fast}");
        // Exactly 2^53 and one above it (9007199254740993 is not a double).
        for text in [
            "9007199254740992",
            "9007199254740993",
            "-0.000000",
            "0.0000000000000000000001",
        ] {
            let expected: f64 = text.parse().unwrap();
            assert_eq!(
                parse_number(text.as_bytes(), false).map(f64::to_bits),
                Some(expected.to_bits())
            );
        }
        for bad in ["", "-", ".", "1.2.3", "1,5", "--1", "1-", "0x10", " 1"] {
            assert_eq!(parse_number(bad.as_bytes(), false), None, "{bad}");
        }
    }

    #[test]
    fn empty_and_repeated_names_are_made_unique() {
        let seg = SEGMENT.replace("Channels\t2", "Channels\t4").replace(
            "X_Value\tforce\tspeed\tComment",
            "X_Value\tforce\t\tforce\tforce\tComment",
        );
        // Delta_X is required for every channel …
        let text = file("No", &format!("{seg}\t1\t2\t3\t4\n"));
        assert_field_error(
            &text,
            16,
            4,
            "`Delta_X` is empty; expected the sample spacing of channel `force 2`",
        );
        let seg = seg.replace(
            "Delta_X\t0.001\t0.001",
            "Delta_X\t0.001\t0.001\t0.001\t0.001",
        );
        let rec = parse(file("No", &format!("{seg}\t1\t2\t3\t4\n")).as_bytes()).unwrap();
        assert_eq!(names(&rec), ["force", "Untitled 2", "force 2", "force 3"]);
        assert_eq!(rec.channels[3].values, [4.0]);
        // … while the channels past Y_Unit_Label's two values have no unit.
        assert_eq!(units(&rec), [Some("N"), Some("m/s"), None, None]);
    }

    #[test]
    fn shorter_channels_end_with_empty_fields() {
        let rows = "0\t1\t10\n1\t2\t\n2\t3\t\n";
        let rec = parse(file("One", &format!("{SEGMENT}{rows}")).as_bytes()).unwrap();
        assert_eq!(rec.channels[0].values, [1.0, 2.0, 3.0]);
        assert_eq!(rec.channels[1].values, [10.0]);
        // Under X_Columns Multi the X column of the shorter channel is
        // empty too.
        let rows = "0\t1\t0\t10\n1\t2\t\t\n";
        let rec = parse(file("Multi", &format!("{}{rows}", multi_segment())).as_bytes()).unwrap();
        assert_eq!(units(&rec), [Some("N"), Some("m/s")]);
        assert_eq!(rec.channels[0].values, [1.0, 2.0]);
        assert_eq!(rec.channels[1].values, [10.0]);
        assert_eq!(rec.channels[1].t0_s, 0.5);
        assert_eq!(rec.channels[1].dt_s, 0.001);
    }

    #[test]
    fn several_segments_are_appended() {
        let second = "\t\nChannels\t2\t\t\nSamples\t2\t2\t\nY_Unit_Label\tN\tm/s\t\n\
            X0\t7.0\t7.0\t\nDelta_X\t0.5\t0.5\t\n***End_of_Header***\t\t\t\n\
            X_Value\tforce\tspeed\tComment\n0.0\t5\t50\n0.001\t6\t60\n";
        let rows = "0.000\t1\t10\n0.001\t2\t20\n0.002\t3\t30\n";
        let text = file("One", &format!("{SEGMENT}{rows}{second}"));
        let rec = parse(text.as_bytes()).unwrap();
        assert_eq!(rec.segments, 2);
        assert_eq!(rec.channels[0].values, [1.0, 2.0, 3.0, 5.0, 6.0]);
        assert_eq!(rec.channels[1].values, [10.0, 20.0, 30.0, 50.0, 60.0]);
        // Times continue from the first segment: its X0 and Delta_X hold,
        // the second segment's (7.0, 0.5) are not read.
        assert_eq!((rec.channels[0].t0_s, rec.channels[0].dt_s), (0.5, 0.001));
        // X restarts at 0 in the second segment: checked per segment.

        // A segment without a column-name row keeps the previous columns;
        // one without a blank line before it is found by its tag.
        let third = "Channels\t2\nDelta_X\t0.001\t0.001\n***End_of_Header***\n0\t7\t70\n";
        let rec = parse(format!("{text}{third}").as_bytes()).unwrap();
        assert_eq!(rec.segments, 3);
        assert_eq!(rec.channels[1].values, [10.0, 20.0, 30.0, 50.0, 60.0, 70.0]);

        // The segment starting at line 22 renames `speed` in its
        // column-name row, line 29.
        let second_names = "force\tspeed\tComment\n0.0\t5";
        let renamed = text.replace(second_names, "force\tvelocity\tComment\n0.0\t5");
        assert_field_error(
            &renamed,
            29,
            3,
            "`velocity` where the first segment has `speed`",
        );
        // … or has another number of channels …
        let more = text
            .replace(second_names, "force\tspeed\tload\tComment\n0.0\t5")
            .replace("Channels\t2\t\t\nSamples\t2", "Channels\t3\t\t\nSamples\t2");
        assert_line_error(
            more.as_bytes(),
            29,
            "segment 2 has 3 channels, the first segment 2",
        );
        // … or another unit (line 25).
        let unit = text.replace(
            "Y_Unit_Label\tN\tm/s\t\nX0\t7",
            "Y_Unit_Label\tkN\tm/s\t\nX0\t7",
        );
        assert_field_error(&unit, 25, 2, "unit `kN` where the first segment has `N`");
    }

    #[test]
    fn first_segment_without_column_row_uses_the_channel_count() {
        let seg = SEGMENT.replace("X_Value\tforce\tspeed\tComment\n", "");
        let rec = parse(file("One", &format!("{seg}0\t1\t2\n")).as_bytes()).unwrap();
        assert_eq!(names(&rec), ["Untitled 1", "Untitled 2"]);
        assert_eq!(rec.channels[1].values, [2.0]);
        // Without `Channels` the columns are unknown.
        let seg = seg.replace("Channels\t2\t\t\n", "");
        assert_field_error(
            &file("One", &format!("{seg}0\t1\t2\n")),
            17,
            1,
            "column-name row",
        );
        // Text where the column-name row should be.
        let seg = SEGMENT.replace("X_Value\tforce", "Time\tforce");
        assert_field_error(&file("One", &seg), 18, 1, "found `Time`");
    }

    #[test]
    fn special_blocks_are_skipped() {
        let special = "***Start_Special***\nanything\t1\t2\n\n***End_Special***\n";
        let rows = format!("0\t1\t2\n{special}1\t3\t4\n");
        let rec = parse(file("One", &format!("{special}{SEGMENT}{rows}")).as_bytes()).unwrap();
        assert_eq!(rec.channels[0].values, [1.0, 3.0]);
        let open = file(
            "One",
            &format!("{SEGMENT}0\t1\t2\n***Start_Special***\n1\t3\t4\n"),
        );
        assert_line_error(open.as_bytes(), 21, "special block starting at line 20");
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let mut state: u64 = 0x2545_F491_4F6C_DD1D;
        let mut random_bits = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            f64::from_bits(state)
        };
        let mut awkward = vec![
            0.0,
            -0.0,
            1.0,
            0.1,
            1.0 / 3.0,
            -2.5e-7,
            1e16,
            123_456_789.123_456_78,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        while awkward.len() < 500 {
            awkward.push(random_bits());
        }
        let n = awkward.len();
        let channel = |name: &str, unit: Option<&str>, values: Vec<f64>| Channel {
            name: name.to_string(),
            unit: unit.map(str::to_string),
            t0_s: 0.125,
            dt_s: 1.0 / 3000.0,
            values,
        };
        let rec = Recording {
            source: "rig.lvm".into(),
            format: SourceFormat::Lvm,
            segments: 1,
            metadata: BTreeMap::from([("Operator".to_string(), "emulator".to_string())]),
            channels: vec![
                channel("belt speed", Some("m/s"), awkward.clone()),
                channel(
                    "force",
                    Some("°C·N"),
                    awkward.iter().rev().copied().collect(),
                ),
                channel("Comment", None, (0..n).map(|i| i as f64 * 1e-3).collect()),
            ],
        };
        let mut bytes = Vec::new();
        write_lvm(&mut bytes, &rec).unwrap();
        let back = parse(&bytes).unwrap();
        assert_eq!(back.segments, 1);
        assert_eq!(back.metadata["Operator"], "emulator");
        assert_eq!(back.metadata["X_Columns"], "No");
        assert_eq!(back.channels.len(), 3);
        for (a, b) in rec.channels.iter().zip(&back.channels) {
            assert_eq!(a.name, b.name);
            assert_eq!(a.unit, b.unit);
            assert_eq!(a.t0_s.to_bits(), b.t0_s.to_bits());
            assert_eq!(a.dt_s.to_bits(), b.dt_s.to_bits());
            assert_eq!(a.len(), b.len());
            for (i, (x, y)) in a.values.iter().zip(&b.values).enumerate() {
                // NaN is written as `NaN`, so only its NaN-ness survives.
                let same = x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan());
                assert!(same, "{} sample {i}: {x:?} read back as {y:?}", a.name);
            }
        }
        // The text is what LabVIEW writes.
        let text = String::from_utf8(bytes).unwrap();
        assert!(text.starts_with("LabVIEW Measurement\t\nWriter_Version\t2\n"));
        assert!(text.contains("\nX_Value\tbelt speed\tforce\tComment\tComment\n\t0.0\t"));
        assert!(text.contains("\nDelta_X\t0.0003333333333333333\t"));
    }

    #[test]
    fn writing_an_unwritable_recording_is_invalid_input() {
        let channel = |name: &str, dt_s: f64, n: usize| Channel {
            name: name.to_string(),
            unit: None,
            t0_s: 0.0,
            dt_s,
            values: vec![1.0; n],
        };
        let rec = |channels| Recording {
            source: "x.lvm".into(),
            format: SourceFormat::Lvm,
            segments: 1,
            metadata: BTreeMap::new(),
            channels,
        };
        let cases = [
            (rec(vec![]), "without channels"),
            (
                rec(vec![channel("a", 0.001, 3), channel("b", 0.001, 4)]),
                "one length",
            ),
            (
                rec(vec![channel("a", 0.001, 3), channel("b", 0.002, 3)]),
                "one sample spacing",
            ),
            (rec(vec![channel("a", 0.0, 3)]), "finite spacing > 0"),
            (rec(vec![channel("a\tb", 0.001, 3)]), "tab or line break"),
        ];
        for (rec, needle) in cases {
            let err = write_lvm(io::sink(), &rec).unwrap_err();
            assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
            assert!(err.to_string().contains(needle), "{err}");
        }
    }

    #[test]
    fn streams_a_long_file_and_reports_progress() {
        let rows = 200_000;
        let mut text = file("No", SEGMENT).into_bytes();
        for i in 0..rows {
            writeln!(text, "\t{:.6}\t{:.6}", i as f64 * 1e-3, -(i as f64) * 1e-6).unwrap();
        }
        let total = text.len() as u64;
        let mut reports = Vec::new();
        let mut progress = |b: u64| reports.push(b);
        let rec = parse_lvm(
            Cursor::new(&text),
            Path::new("long.lvm"),
            Some(&mut progress),
        )
        .unwrap();
        assert_eq!(rec.channels[0].len(), rows);
        assert_eq!(rec.channels[1].values[rows - 1], -0.199999);
        assert_eq!(rec.channels[0].values[123_456], 123.456);
        // About 4.6 MB: a report as each megabyte is passed, then the end.
        assert!(total > 4 << 20, "{total}");
        assert_eq!(
            reports.len() as u64,
            total / PROGRESS_STEP + 1,
            "{reports:?}"
        );
        assert!(reports.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(reports.last(), Some(&total));
    }

    // ------------------------------------------------------ bad input --

    #[test]
    fn empty_file_and_not_an_lvm_file() {
        let err = parse(b"").unwrap_err();
        assert!(matches!(err, AcquireError::File { .. }), "{err}");
        assert!(err.to_string().contains("the file is empty"), "{err}");
        assert_field_error("time,force\n0,1\n", 1, 1, "found `time,force`");
        assert_field_error("\n", 1, 1, "expected `LabVIEW Measurement`");
        let binary = parse(b"\x89PNG\r\n\x1a\n").unwrap_err().to_string();
        assert!(
            binary.contains("line 1, column 1") && binary.contains("PNG"),
            "{binary}"
        );
    }

    #[test]
    fn missing_end_of_header() {
        // The file header runs to the end of the file …
        let text = "LabVIEW Measurement\t\nWriter_Version\t2\nSeparator\tTab\n";
        assert_line_error(text.as_bytes(), 3, "expected `***End_of_Header***`");
        // … or into a segment header.
        let text = file("One", SEGMENT).replace("***End_of_Header***\t\n\t\n", "");
        assert_field_error(&text, 9, 1, "expected `***End_of_Header***` first");
        // A segment header runs into its column-name row …
        let text = file("One", &SEGMENT.replace("***End_of_Header***\t\t\t\n", ""));
        assert_field_error(&text, 17, 1, "segment header that starts at line 11");
        // … or to the end of the file.
        let text = file("One", "Channels\t2\nDelta_X\t1\t1\n");
        assert_line_error(text.as_bytes(), 12, "segment header that starts at line 11");
        // A file header without any segment.
        assert_line_error(file("One", "").as_bytes(), 10, "no data segment");
    }

    #[test]
    fn truncated_row() {
        let text = file("One", &format!("{SEGMENT}0\t1\t2\n1\t3\n"));
        assert_field_error(&text, 20, 3, "the row ends after 2 fields; expected 3");
        let text = file("Multi", &format!("{}0\t1\t0\n", multi_segment()));
        assert_field_error(&text, 19, 4, "expected 4 (X_Columns Multi");
    }

    #[test]
    fn channel_count_that_contradicts_the_columns() {
        let text = file(
            "One",
            &format!("{}0\t1\t2\n", SEGMENT.replace("Channels\t2", "Channels\t3")),
        );
        assert_field_error(
            &text,
            11,
            2,
            "`Channels` is 3, but the column-name row at line 18 has 2",
        );
        let text = file("One", &SEGMENT.replace("Channels\t2", "Channels\ttwo"));
        assert_field_error(&text, 11, 2, "found `two`");
        // X_Columns No read as if it were One would lose a channel; the X
        // column must be named.
        let text = file(
            "One",
            &SEGMENT.replace("X_Value\tforce\tspeed", "X_Value\tforce\tX_Value\tspeed"),
        );
        assert!(parse(text.as_bytes()).is_err());
        // Under Multi, `X_Value force speed` lacks the second X column.
        assert_field_error(
            &file("Multi", SEGMENT),
            18,
            4,
            "expected the name of channel 2",
        );
        let multi = file(
            "Multi",
            &SEGMENT.replace("X_Value\tforce\tspeed", "X_Value\tforce\tTime\tspeed"),
        );
        assert_field_error(
            &multi,
            18,
            3,
            "expected `X_Value` before channel 2, found `Time`",
        );
    }

    #[test]
    fn field_that_is_not_a_number() {
        let text = file("One", &format!("{SEGMENT}0\t1\t2\n1\t0.5 V\t2\n"));
        assert_field_error(
            &text,
            20,
            2,
            "sample of channel `force`, a number with decimal separator `.`; found `0.5 V`",
        );
        // A decimal comma where the header says point.
        let text = file("One", &format!("{SEGMENT}0\t1\t2,5\n"));
        assert_field_error(&text, 19, 3, "found `2,5`");
        let text = file("One", &format!("{SEGMENT}zero\t1\t2\n"));
        assert_field_error(&text, 19, 1, "expected an X value");
        let text = file("One", &SEGMENT.replace("X0\t0.5", "X0\thalf"));
        assert_field_error(&text, 15, 2, "number for channel `force`");
    }

    #[test]
    fn non_utf8_bytes_in_a_number() {
        let mut text = file("One", &format!("{SEGMENT}0\t1\t2\n1\t")).into_bytes();
        text.extend_from_slice(b"3\xFF4\t5\n");
        let message = parse(&text).unwrap_err().to_string();
        assert!(message.contains("line 20, column 2"), "{message}");
        assert!(message.contains("not UTF-8"), "{message}");
    }

    #[test]
    fn x_column_that_decreases() {
        let text = file(
            "One",
            &format!("{SEGMENT}0.000\t1\t2\n0.002\t1\t2\n0.001\t1\t2\n"),
        );
        assert_field_error(&text, 21, 1, "X value 0.001 is less than 0.002 on line 20");
        // Equal X values are allowed (rounding at high rates).
        let text = file("One", &format!("{SEGMENT}0.000\t1\t2\n0.000\t1\t2\n"));
        assert_eq!(parse(text.as_bytes()).unwrap().channels[0].len(), 2);
        let text = file("One", &format!("{SEGMENT}NaN\t1\t2\n"));
        assert_field_error(&text, 19, 1, "finite X value");
    }

    #[test]
    fn gap_in_the_data_is_an_error() {
        let text = file("One", &format!("{SEGMENT}0\t1\t2\n1\t\t2\n2\t3\t2\n"));
        assert_field_error(
            &text,
            21,
            2,
            "channel `force` after its empty field on line 20",
        );
        // A blank line ends the segment's data.
        let text = file("One", &format!("{SEGMENT}0\t1\t2\n\n1\t3\t4\n"));
        assert_field_error(&text, 21, 1, "data after the blank line 20");
        let text = file("One", &format!("{SEGMENT}0\t1\t2\n\t\t\n1\t3\t4\n"));
        assert_field_error(&text, 21, 1, "blank line 20");
    }

    #[test]
    fn header_values_out_of_range() {
        let text = file(
            "One",
            &SEGMENT.replace("Delta_X\t0.001\t0.001", "Delta_X\t0.001\t0"),
        );
        assert_field_error(&text, 16, 3, "`Delta_X` of channel `speed` is 0");
        let text = file(
            "One",
            &SEGMENT.replace("Delta_X\t0.001\t0.001", "Delta_X\t0.001\t"),
        );
        assert_field_error(&text, 16, 3, "`Delta_X` is empty");
        let text = file("One", &SEGMENT.replace("Delta_X\t0.001\t0.001\t\n", ""));
        assert_line_error(text.as_bytes(), 16, "has no `Delta_X`");
        let text = file("One", SEGMENT).replace("Separator\tTab", "Separator\tSpace");
        assert_field_error(&text, 4, 2, "found `\tSpace`");
        let text = file("One", SEGMENT).replace("Decimal_Separator\t.", "Decimal_Separator\t;");
        assert_field_error(&text, 5, 2, "expected the decimal separator `.` or `,`");
        let text = file("Two", SEGMENT);
        assert_field_error(
            &text,
            7,
            2,
            "expected X_Columns `No`, `One` or `Multi`, found `Two`",
        );
        // Header text outside any segment.
        let text = file("One", &format!("X_Value\tforce\n{SEGMENT}"));
        assert_field_error(&text, 11, 1, "expected a segment header");
    }

    /// One hour of three channels at 10 kHz (36 million rows, about 1 GB
    /// of text) generated on the fly, never held as text. Run with
    /// `cargo test --release -- --ignored one_hour`.
    #[test]
    #[ignore = "reads 1 GB; run in release"]
    fn one_hour_three_channels_at_10_khz_in_bounded_memory() {
        struct Rows {
            row: u64,
            rows: u64,
            line: Vec<u8>,
            at: usize,
        }
        impl Read for Rows {
            fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
                let mut filled = 0;
                while filled < out.len() {
                    if self.at == self.line.len() {
                        if self.row == self.rows {
                            break;
                        }
                        self.line.clear();
                        self.at = 0;
                        let i = self.row;
                        let (a, b, c) = (i % 1_000_000, (i * 7) % 1_000_000, (i * 13) % 1_000_000);
                        writeln!(self.line, "\t0.{a:06}\t-0.{b:06}\t0.{c:06}")?;
                        self.row += 1;
                    }
                    let n = (out.len() - filled).min(self.line.len() - self.at);
                    out[filled..filled + n].copy_from_slice(&self.line[self.at..self.at + n]);
                    self.at += n;
                    filled += n;
                }
                Ok(filled)
            }
        }
        let rows = 36_000_000;
        let seg = SEGMENT
            .replace("Channels\t2\t\t", "Channels\t3\t\t\t")
            .replace("Delta_X\t0.001\t0.001", "Delta_X\t0.0001\t0.0001\t0.0001")
            .replace("speed\tComment", "speed\tnormal\tComment");
        let head = file("No", &seg).into_bytes();
        let body = Rows {
            row: 0,
            rows,
            line: Vec::new(),
            at: 0,
        };
        let reader = BufReader::with_capacity(1 << 16, Cursor::new(head).chain(body));
        let mut bytes = 0;
        let mut reports = 0;
        let mut progress = |b: u64| {
            bytes = b;
            reports += 1;
        };
        let start = std::time::Instant::now();
        let rec = parse_lvm(reader, Path::new("hour.lvm"), Some(&mut progress)).unwrap();
        let seconds = start.elapsed().as_secs_f64();
        let n = rows as usize;
        assert!(rec.channels.iter().all(|c| c.len() == n));
        // Last row: `\t0.999999\t-0.999993\t0.999987`.
        let last: Vec<f64> = rec.channels.iter().map(|c| c.values[n - 1]).collect();
        assert_eq!(last, [0.999999, -0.999993, 0.999987]);
        assert!(bytes > 1_000_000_000, "{bytes}");
        assert!(reports > 900, "{reports}");
        let samples_mb = (3 * n * 8) as f64 / 1e6;
        eprintln!(
            "{:.0} MB in {seconds:.2} s ({:.0} MB/s), samples {samples_mb:.0} MB",
            bytes as f64 / 1e6,
            bytes as f64 / 1e6 / seconds
        );
        // Peak resident memory: the samples once, plus the test binary.
        if let Ok(status) = std::fs::read_to_string("/proc/self/status") {
            let peak_kb: f64 = status
                .lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches(" kB").parse().ok())
                .expect("VmHWM in /proc/self/status");
            let peak_mb = peak_kb * 1024.0 / 1e6;
            eprintln!("peak resident {peak_mb:.0} MB");
            assert!(peak_mb < samples_mb * 1.25 + 50.0, "peak {peak_mb:.0} MB");
        }
    }
}
