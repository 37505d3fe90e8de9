//! Segments: segment headers, column-name rows and data rows.

use std::collections::{BTreeMap, HashSet};
use std::path::Path;

use super::header::{FileHeader, XColumns};
use super::number::parse_number;
use super::{
    decode_text, first_field_with, show, x_columns_name, COMMENT, END_OF_HEADER, END_SPECIAL,
    MAX_RESERVE, SEGMENT_TAGS, START_SPECIAL, X_VALUE,
};
use crate::acquire::recording::{AcquireError, Channel, Origin, Recording, SourceFormat};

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

pub(super) struct Parser<'p> {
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
    /// Data rows read so far, the line of the last one, and each run of
    /// consecutive data lines as (first row, its line): `Origin::Rows`.
    row_count: usize,
    last_row_line: usize,
    row_runs: Vec<(usize, usize)>,
}

impl<'p> Parser<'p> {
    pub(super) fn new(path: &'p Path, header: FileHeader) -> Self {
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
            row_count: 0,
            last_row_line: 0,
            row_runs: Vec::new(),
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
    pub(super) fn line(&mut self, number: usize, line: &[u8]) -> Result<(), AcquireError> {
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
                    let x0 = self.header_number(tag, column, &name)?;
                    if !x0.is_finite() {
                        return Err(self.field_error(
                            tag.number,
                            column + 1,
                            format!(
                                "`X0` of channel `{name}` is {x0}; expected the finite time of \
                                 its first sample"
                            ),
                        ));
                    }
                    x0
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
        if let Err(e) = crate::acquire::recording::check_rate(1.0 / dt) {
            return Err(self.field_error(
                tag.number,
                column + 1,
                format!(
                    "`Delta_X` of channel `{channel}` is {dt:e} s, a sample rate of {:e} Hz: {e}",
                    1.0 / dt
                ),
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
        if number != self.last_row_line + 1 || self.row_runs.is_empty() {
            self.row_runs.push((self.row_count, number));
        }
        self.last_row_line = number;
        self.row_count += 1;
        let separator = self.separator;
        let mut fields = line.split(|&b| b == separator);
        for i in 0..self.roles.len() {
            let role = self.roles[i];
            let Some(field) = fields.next() else {
                return Err(self.truncated(number, i));
            };
            let field = field.trim_ascii();
            match role {
                Role::X(k) => self.x_field(number, i, k, field)?,
                Role::Channel(j) => self.channel_field(number, i, j, field)?,
            }
        }
        self.check_comment(number, fields)
    }

    /// The row's field `i` (on line `number`), X column `k`'s: empty, or
    /// a finite number no less than the column's last.
    fn x_field(
        &mut self,
        number: usize,
        i: usize,
        k: usize,
        field: &[u8],
    ) -> Result<(), AcquireError> {
        if field.is_empty() {
            return Ok(());
        }
        let Some(x) = parse_number(field, self.decimal_comma) else {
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
        Ok(())
    }

    /// The row's field `i` (on line `number`), channel `j`'s: a sample, or
    /// empty for a channel that has ended (and stays so).
    fn channel_field(
        &mut self,
        number: usize,
        i: usize,
        j: usize,
        field: &[u8],
    ) -> Result<(), AcquireError> {
        if field.is_empty() {
            self.rows.ended[j].get_or_insert(number);
            return Ok(());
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
        let Some(v) = parse_number(field, self.decimal_comma) else {
            let what = format!("a sample of channel `{}`", self.channels[j].name);
            return Err(self.not_a_number(number, i, field, &what));
        };
        self.values[j].push(v);
        Ok(())
    }

    /// What follows the last channel (on line `number`) is the Comment
    /// column's free text; a number there is a value the column-name row
    /// has no channel for.
    fn check_comment<'l>(
        &self,
        number: usize,
        fields: impl Iterator<Item = &'l [u8]>,
    ) -> Result<(), AcquireError> {
        let decimal_comma = self.decimal_comma;
        for (k, field) in fields.enumerate() {
            let field = field.trim_ascii();
            if !field.is_empty() && parse_number(field, decimal_comma).is_some() {
                return Err(self.field_error(
                    number,
                    self.roles.len() + k + 1,
                    format!(
                        "the number `{}` stands after the last channel's column, where only the \
                         Comment column's text may; the column-name row (line {}) names {} \
                         fields per row (rows run together, or a channel missing from the \
                         column-name row?)",
                        show(field),
                        self.columns_line,
                        self.roles.len()
                    ),
                ));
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
    pub(super) fn finish(self, last_line: usize) -> Result<Recording, AcquireError> {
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
        let columns = (0..self.channels.len())
            .map(|j| {
                self.roles
                    .iter()
                    .position(|r| matches!(r, Role::Channel(c) if *c == j))
                    .map_or(0, |i| i + 1)
            })
            .collect();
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
            origin: Origin::Rows {
                runs: self.row_runs,
                columns,
            },
        })
    }
}
