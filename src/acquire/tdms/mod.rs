//! NI TDMS files: reading a [`Recording`] from one and writing one.
//!
//! A TDMS file is a sequence of segments (NI, "TDMS File Format Internal
//! Structure"). Each segment is
//!
//! ```text
//! lead-in (28 bytes)  "TDSm" | ToC mask u32 (always little-endian) | version u32 (4712, 4713)
//!                     | next-segment offset u64 | raw-data offset u64
//! metadata            object count u32, then per object: path string,
//!                     raw data index, property count u32, properties
//! raw data            the values of the segment's channels
//! ```
//!
//! Both offsets count from the end of the lead-in: the next segment starts
//! at `lead-in end + next-segment offset`, the raw data at `lead-in end +
//! raw-data offset`. With `kTocBigEndian` every number of the segment but the
//! ToC mask is big-endian. Object paths are `/` (the file), `/'group'` and
//! `/'group'/'channel'`, a `'` inside a name written `''`. A raw data index
//! is `0xFFFFFFFF` (no data in this segment), `0x00000000` (the index this
//! object had last) or a full index: length u32, tdsDataType u32, dimension
//! u32 (= 1), number of values u64 and, for strings only, total bytes u64.
//!
//! Metadata is incremental: a segment without `kTocMetaData` reuses the
//! previous segment's object list unchanged, one with `kTocMetaData` but
//! without `kTocNewObjList` updates it (objects it names change their
//! index, new ones are appended), and only `kTocNewObjList` starts a new
//! list. A property written again overwrites the earlier value. One
//! segment's raw data may hold several chunks, each laid out by the object
//! list: contiguous (the values of each channel in turn) or, with
//! `kTocInterleavedData`, row by row (one value of every channel).
//!
//! # Choices
//!
//! - **Channels.** Channels of the types i8, i16, i32, i64, u8, u16, u32,
//!   u64, f32 and f64 (also "with unit") become [`Channel`]s, their values
//!   converted to f64; i64 and u64 values beyond ±2⁵³ are rounded to the
//!   nearest f64. String, timestamp, boolean and complex channels, and
//!   channels that never carry data, are skipped and listed under
//!   [`SKIPPED_CHANNELS_KEY`] in the metadata. Extended-precision,
//!   fixed-point and DAQmx raw data cannot be read and are an error.
//! - **Order and names.** Channels come group by group (groups in the order
//!   their group objects appear, then groups that only appear in channel
//!   paths) and within a group in order of first appearance, as npTDMS
//!   lists them. A channel is called by its name unless another numeric
//!   channel of the same name sits in another group; then both are called
//!   `group/channel`.
//! - **Sampling.** `dt_s` is the channel's `wf_increment`, `t0_s` its
//!   `wf_start_offset` (0 if absent) and `unit` its `unit_string`. Without
//!   `wf_increment` the caller's fallback sample spacing is used; without
//!   one either, reading fails naming the channel.
//! - **Metadata.** File properties are stored under their own names, group
//!   properties as `group/property`, all as text: integers in decimal,
//!   floats in Rust's shortest round-trip form (`0.1`, `1e-7`), booleans as
//!   `true`/`false`, timestamps in UTC as `2024-01-01T12:34:56.250000000Z`
//!   (nanoseconds rounded down; no fraction when it is zero). The `name`
//!   property does not rename objects (TDMS 2.0 allows that; npTDMS ignores
//!   it too).
//! - **Interrupted writes.** A writer that stops mid-segment leaves the last
//!   segment's next-segment offset at `0xFFFFFFFFFFFFFFFF` or pointing past
//!   the end of the file. Then only the whole values present are read: the
//!   complete chunks, and of the cut chunk the channels in order up to the
//!   last whole value (interleaved: the complete rows). No value is
//!   invented. A file that ends inside the lead-in or the metadata of its
//!   last segment loses that segment. Either case is noted under
//!   [`INCOMPLETE_KEY`]. Anywhere else, raw data that is not a whole number
//!   of chunks is an error.
//! - **Hostile files.** Every count and length is checked against the bytes
//!   that remain (of the metadata, of the segment, of the file) before
//!   anything is allocated or looped over, offsets are checked for overflow,
//!   and each segment moves the reader forward by at least one lead-in, so a
//!   corrupt file gives an error naming the segment and byte, never a panic,
//!   a huge allocation or an endless loop.
//!
//! # Cost
//!
//! The file is streamed through one 64 KiB buffer with seeks, never read
//! whole; memory is the values read (8 bytes each) plus the metadata.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Display;
use std::fs::File;
use std::io::{self, BufReader, Read, Seek, Write};
use std::path::Path;

use super::recording::{AcquireError, Channel, Progress, Recording, SourceFormat};

/// Metadata key listing the channels that were not read because they are
/// not numeric, as `group/channel (type)` separated by `, `.
pub const SKIPPED_CHANNELS_KEY: &str = "tdms_skipped_channels";

/// Metadata key present when the last segment was incomplete (the writer
/// was interrupted); its value says where and what was kept.
pub const INCOMPLETE_KEY: &str = "tdms_incomplete_last_segment";

const TAG: [u8; 4] = *b"TDSm";
const LEAD_IN_LEN: u64 = 28;
const TOC_META_DATA: u32 = 1 << 1;
const TOC_NEW_OBJ_LIST: u32 = 1 << 2;
const TOC_RAW_DATA: u32 = 1 << 3;
const TOC_INTERLEAVED_DATA: u32 = 1 << 5;
const TOC_BIG_ENDIAN: u32 = 1 << 6;
const TOC_DAQMX_RAW_DATA: u32 = 1 << 7;
const INDEX_NO_DATA: u32 = 0xFFFF_FFFF;
const INDEX_SAME_AS_PREVIOUS: u32 = 0x0000_0000;
const INDEX_DAQMX_FORMAT_CHANGING: u32 = 0x0000_1269;
const INDEX_DAQMX_DIGITAL_LINE: u32 = 0x0000_1369;
/// Next-segment offset of a segment whose writer did not finish it.
const UNFINISHED: u64 = u64::MAX;
/// The smallest object in a segment's metadata: path length, raw data
/// index and property count, 4 bytes each.
const MIN_OBJECT_LEN: u64 = 12;
/// The smallest property: name length, type code and a 1-byte value.
const MIN_PROPERTY_LEN: u64 = 9;
/// Read buffer, and the largest piece of raw data read at once.
const BLOCK: usize = 1 << 16;
/// Progress is reported after every this many bytes.
const PROGRESS_STEP: u64 = 1 << 20;

/// Reads a TDMS file into a [`Recording`] (see the module documentation for
/// what becomes a channel, how channels are named and what metadata is kept).
///
/// `fallback_dt_s` is the sample spacing, in seconds, of channels that have
/// no `wf_increment` property. `progress` is called with the number of bytes
/// consumed about every megabyte, and once at the end.
///
/// [`Recording::segments`] counts the segments read, an interrupted last one
/// included if any of its raw data was; texts are UTF-8, invalid bytes
/// replaced by U+FFFD.
///
/// # Errors
///
/// [`AcquireError::File`] naming the file and, for a malformed file, the
/// segment and byte offset and what was expected there: a lead-in without
/// the `TDSm` tag, an unknown version or type code, an offset beyond the end
/// of the file (other than an interrupted last segment), a count or length
/// that cannot fit in what remains, raw data that is not a whole number of
/// chunks, DAQmx raw data; and, naming the channel, a channel without
/// `wf_increment` when no fallback is given, or an invalid `wf_increment`
/// or `wf_start_offset`. Also if `fallback_dt_s` is not a finite number > 0,
/// or the file cannot be opened or read.
pub fn read_tdms(
    path: &Path,
    fallback_dt_s: Option<f64>,
    progress: Option<Progress<'_>>,
) -> Result<Recording, AcquireError> {
    let io_err = |e: io::Error| AcquireError::file(path, format!("cannot read: {e}"));
    let file = File::open(path).map_err(io_err)?;
    let len = file.metadata().map_err(io_err)?.len();
    read_stream(file, len, path, fallback_dt_s, progress)
}

/// Writes `rec` as a TDMS file of one little-endian segment (version 4713):
/// file property `name` (the metadata's `name`, else the source's file
/// stem) followed by the other metadata entries as string properties (but
/// [`SKIPPED_CHANNELS_KEY`] and [`INCOMPLETE_KEY`], which describe the
/// source file), a group `recording`, and per channel an f64 channel with
/// `wf_increment`, `wf_start_offset` and, if the channel has a unit,
/// `unit_string`, its values stored contiguously. [`read_tdms`] reads the
/// result back bit for bit.
///
/// The data is written in blocks of 64 KiB; `w` need not be buffered.
///
/// # Errors
///
/// Any error of `w`, and [`io::ErrorKind::InvalidInput`] if two channels
/// share a name or a name, unit or text is longer than 4 GiB.
pub fn write_tdms<W: Write>(mut w: W, rec: &Recording) -> io::Result<()> {
    let mut names = std::collections::HashSet::new();
    for c in &rec.channels {
        if !names.insert(c.name.as_str()) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("two channels are called `{}`", c.name),
            ));
        }
    }
    let file_name = match rec.metadata.get("name") {
        Some(name) => name.clone(),
        None => rec
            .source
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "recording".to_string()),
    };

    let mut meta = Vec::new();
    put_u32(&mut meta, count_u32(2 + rec.channels.len())?);
    // The file object: name first, then the rest of the metadata.
    put_str(&mut meta, "/")?;
    put_u32(&mut meta, INDEX_NO_DATA);
    let extra: Vec<(&String, &String)> = rec
        .metadata
        .iter()
        .filter(|(k, _)| !matches!(k.as_str(), "name" | SKIPPED_CHANNELS_KEY | INCOMPLETE_KEY))
        .collect();
    put_u32(&mut meta, count_u32(1 + extra.len())?);
    put_string_property(&mut meta, "name", &file_name)?;
    for (key, value) in extra {
        put_string_property(&mut meta, key, value)?;
    }
    put_str(&mut meta, "/'recording'")?;
    put_u32(&mut meta, INDEX_NO_DATA);
    put_u32(&mut meta, 0);
    let mut data_len: u64 = 0;
    for c in &rec.channels {
        put_str(
            &mut meta,
            &format!("/'recording'/'{}'", c.name.replace('\'', "''")),
        )?;
        let n = c.values.len() as u64;
        put_u32(&mut meta, 20); // length of this index, its own 4 bytes included
        put_u32(&mut meta, 10); // tdsTypeDoubleFloat
        put_u32(&mut meta, 1); // dimension
        meta.extend_from_slice(&n.to_le_bytes());
        data_len += 8 * n;
        put_u32(&mut meta, if c.unit.is_some() { 3 } else { 2 });
        put_f64_property(&mut meta, "wf_increment", c.dt_s)?;
        put_f64_property(&mut meta, "wf_start_offset", c.t0_s)?;
        if let Some(unit) = &c.unit {
            put_string_property(&mut meta, "unit_string", unit)?;
        }
    }

    let meta_len = meta.len() as u64;
    let mut lead_in = Vec::with_capacity(LEAD_IN_LEN as usize);
    lead_in.extend_from_slice(&TAG);
    put_u32(
        &mut lead_in,
        TOC_META_DATA | TOC_NEW_OBJ_LIST | TOC_RAW_DATA,
    );
    put_u32(&mut lead_in, 4713);
    lead_in.extend_from_slice(&(meta_len + data_len).to_le_bytes());
    lead_in.extend_from_slice(&meta_len.to_le_bytes());
    w.write_all(&lead_in)?;
    w.write_all(&meta)?;

    let mut buf = Vec::with_capacity(BLOCK);
    for c in &rec.channels {
        for block in c.values.chunks(BLOCK / 8) {
            buf.clear();
            for v in block {
                buf.extend_from_slice(&v.to_le_bytes());
            }
            w.write_all(&buf)?;
        }
    }
    w.flush()
}

fn count_u32(n: usize) -> io::Result<u32> {
    u32::try_from(n).map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "too many objects"))
}

fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_str(out: &mut Vec<u8>, s: &str) -> io::Result<()> {
    let len = u32::try_from(s.len()).map_err(|_| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            "a TDMS string is at most 4 GiB long",
        )
    })?;
    put_u32(out, len);
    out.extend_from_slice(s.as_bytes());
    Ok(())
}

fn put_string_property(out: &mut Vec<u8>, name: &str, value: &str) -> io::Result<()> {
    put_str(out, name)?;
    put_u32(out, 0x20); // tdsTypeString
    put_str(out, value)
}

fn put_f64_property(out: &mut Vec<u8>, name: &str, value: f64) -> io::Result<()> {
    put_str(out, name)?;
    put_u32(out, 10); // tdsTypeDoubleFloat
    out.extend_from_slice(&value.to_le_bytes());
    Ok(())
}

// --- Types -----------------------------------------------------------------

/// A tdsDataType.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DataType {
    Void,
    Num(Num),
    Extended,
    String,
    Bool,
    Timestamp,
    FixedPoint,
    ComplexF32,
    ComplexF64,
    DaqmxRaw,
}

/// The numeric tdsDataTypes, which become channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Num {
    I8,
    I16,
    I32,
    I64,
    U8,
    U16,
    U32,
    U64,
    F32,
    F64,
}

impl Num {
    fn size(self) -> usize {
        match self {
            Num::I8 | Num::U8 => 1,
            Num::I16 | Num::U16 => 2,
            Num::I32 | Num::U32 | Num::F32 => 4,
            Num::I64 | Num::U64 | Num::F64 => 8,
        }
    }

    /// The value in `b` (exactly `size()` bytes) as f64.
    fn decode(self, big: bool, b: &[u8]) -> f64 {
        macro_rules! get {
            ($t:ty) => {{
                let mut a = [0u8; std::mem::size_of::<$t>()];
                a.copy_from_slice(b);
                if big {
                    <$t>::from_be_bytes(a)
                } else {
                    <$t>::from_le_bytes(a)
                }
            }};
        }
        match self {
            Num::I8 => f64::from(get!(i8)),
            Num::I16 => f64::from(get!(i16)),
            Num::I32 => f64::from(get!(i32)),
            // Rounds to nearest beyond ±2^53, as documented.
            Num::I64 => get!(i64) as f64,
            Num::U8 => f64::from(get!(u8)),
            Num::U16 => f64::from(get!(u16)),
            Num::U32 => f64::from(get!(u32)),
            Num::U64 => get!(u64) as f64,
            Num::F32 => f64::from(get!(f32)),
            Num::F64 => get!(f64),
        }
    }
}

impl DataType {
    fn from_code(code: u32) -> Option<DataType> {
        Some(match code {
            0 => DataType::Void,
            1 => DataType::Num(Num::I8),
            2 => DataType::Num(Num::I16),
            3 => DataType::Num(Num::I32),
            4 => DataType::Num(Num::I64),
            5 => DataType::Num(Num::U8),
            6 => DataType::Num(Num::U16),
            7 => DataType::Num(Num::U32),
            8 => DataType::Num(Num::U64),
            9 | 0x19 => DataType::Num(Num::F32),
            10 | 0x1A => DataType::Num(Num::F64),
            11 | 0x1B => DataType::Extended,
            0x20 => DataType::String,
            0x21 => DataType::Bool,
            0x44 => DataType::Timestamp,
            0x4F => DataType::FixedPoint,
            0x08_000C => DataType::ComplexF32,
            0x10_000D => DataType::ComplexF64,
            0xFFFF_FFFF => DataType::DaqmxRaw,
            _ => return None,
        })
    }

    fn name(self) -> &'static str {
        match self {
            DataType::Void => "void",
            DataType::Num(n) => match n {
                Num::I8 => "i8",
                Num::I16 => "i16",
                Num::I32 => "i32",
                Num::I64 => "i64",
                Num::U8 => "u8",
                Num::U16 => "u16",
                Num::U32 => "u32",
                Num::U64 => "u64",
                Num::F32 => "f32",
                Num::F64 => "f64",
            },
            DataType::Extended => "extended-precision float",
            DataType::String => "string",
            DataType::Bool => "boolean",
            DataType::Timestamp => "timestamp",
            DataType::FixedPoint => "fixed-point",
            DataType::ComplexF32 => "complex f32",
            DataType::ComplexF64 => "complex f64",
            DataType::DaqmxRaw => "DAQmx raw data",
        }
    }

    /// Bytes per value, for the types of fixed size.
    fn size(self) -> Option<u64> {
        match self {
            DataType::Num(n) => Some(n.size() as u64),
            DataType::Bool => Some(1),
            DataType::ComplexF32 => Some(8),
            DataType::Timestamp | DataType::ComplexF64 => Some(16),
            _ => None,
        }
    }
}

/// A property value.
#[derive(Debug, Clone, PartialEq)]
enum Property {
    Int(i64),
    UInt(u64),
    F32(f32),
    F64(f64),
    Complex(f64, f64),
    Text(String),
    Bool(bool),
    /// Seconds since 1904-01-01 00:00:00 UTC and 2⁻⁶⁴ fractions of a second.
    Time(i64, u64),
}

impl Property {
    fn text(&self) -> String {
        match self {
            Property::Int(v) => v.to_string(),
            Property::UInt(v) => v.to_string(),
            Property::F32(v) => format!("{v:?}"),
            Property::F64(v) => format!("{v:?}"),
            Property::Complex(re, im) => format!("({re:?}, {im:?})"),
            Property::Text(s) => s.clone(),
            Property::Bool(b) => b.to_string(),
            Property::Time(seconds, fractions) => timestamp_text(*seconds, *fractions),
        }
    }

    fn number(&self) -> Option<f64> {
        match *self {
            Property::Int(v) => Some(v as f64),
            Property::UInt(v) => Some(v as f64),
            Property::F32(v) => Some(f64::from(v)),
            Property::F64(v) => Some(v),
            _ => None,
        }
    }
}

/// A TDMS timestamp as UTC text, nanoseconds rounded down.
fn timestamp_text(seconds: i64, fractions: u64) -> String {
    // 1904-01-01 is 24 107 days before 1970-01-01.
    let days = seconds.div_euclid(86_400) - 24_107;
    let in_day = seconds.rem_euclid(86_400);
    let (y, m, d) = civil_from_days(days);
    let nanos = ((u128::from(fractions) * 1_000_000_000) >> 64) as u64;
    let fraction = if nanos == 0 {
        String::new()
    } else {
        format!(".{nanos:09}")
    };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}{fraction}Z",
        in_day / 3600,
        in_day / 60 % 60,
        in_day % 60
    )
}

/// The proleptic Gregorian date of a day counted from 1970-01-01 (Howard
/// Hinnant, "chrono-Compatible Low-Level Date Algorithms", `civil_from_days`).
fn civil_from_days(z: i64) -> (i64, i64, i64) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

/// Where an object sits in the hierarchy.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Kind {
    File,
    Group(String),
    Channel(String, String),
}

/// Splits `/`, `/'group'` or `/'group'/'channel'` (with `''` for `'`).
fn parse_path(path: &str) -> Option<Kind> {
    if path == "/" {
        return Some(Kind::File);
    }
    let mut names = Vec::new();
    let mut chars = path.chars().peekable();
    while chars.peek().is_some() {
        if chars.next() != Some('/') || chars.next() != Some('\'') {
            return None;
        }
        let mut name = String::new();
        loop {
            match chars.next()? {
                '\'' if chars.peek() == Some(&'\'') => {
                    chars.next();
                    name.push('\'');
                }
                '\'' => break,
                c => name.push(c),
            }
        }
        names.push(name);
    }
    let mut names = names.into_iter();
    match (names.next(), names.next(), names.next()) {
        (Some(g), None, None) => Some(Kind::Group(g)),
        (Some(g), Some(c), None) => Some(Kind::Channel(g, c)),
        _ => None,
    }
}

/// Raw data index: what one chunk holds of an object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct RawIndex {
    ty: DataType,
    count: u64,
    /// Bytes of one chunk's values of this object.
    bytes: u64,
}

/// What the file says about one object, gathered over all segments.
#[derive(Debug)]
struct Object {
    path: String,
    kind: Kind,
    properties: BTreeMap<String, Property>,
    /// The index last given, for `0x00000000` ("same as previous").
    last_index: Option<RawIndex>,
    /// The type of its raw data, once it had any.
    data_type: Option<DataType>,
    values: Vec<f64>,
}

/// How reading one segment ended.
enum Outcome {
    /// Read whole.
    Complete,
    /// The last segment, cut short: its whole values were read.
    Partial(String),
    /// The file ends inside this segment's lead-in or metadata: nothing of
    /// it was read.
    Lost(String),
}

// --- Reader ----------------------------------------------------------------

/// The reader's position in the file and everything learnt so far.
struct Reader<'p, 'g, R> {
    input: BufReader<R>,
    path: &'p Path,
    len: u64,
    /// Byte offset of `input`.
    pos: u64,
    reported: u64,
    progress: Option<Progress<'g>>,
    /// Index of the segment being read, for error messages.
    segment: usize,
    /// Endianness of the segment being read.
    big: bool,
    /// Where the current segment's metadata ends (its raw data starts).
    meta_end: u64,
    objects: Vec<Object>,
    by_path: HashMap<String, usize>,
    /// The current object list: object and its index in this segment, if it
    /// has data in it.
    list: Vec<(usize, Option<RawIndex>)>,
    /// Position of each object in `list`.
    in_list: HashMap<usize, usize>,
    buf: Vec<u8>,
}

fn read_stream<R: Read + Seek>(
    inner: R,
    len: u64,
    path: &Path,
    fallback_dt_s: Option<f64>,
    progress: Option<Progress<'_>>,
) -> Result<Recording, AcquireError> {
    if let Some(dt) = fallback_dt_s {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(AcquireError::file(
                path,
                format!("fallback sample spacing {dt} s: expected a finite number > 0"),
            ));
        }
    }
    if len == 0 {
        return Err(AcquireError::file(path, "empty file; expected a TDMS file"));
    }
    let mut r = Reader {
        input: BufReader::with_capacity(BLOCK, inner),
        path,
        len,
        pos: 0,
        reported: 0,
        progress,
        segment: 0,
        big: false,
        meta_end: 0,
        objects: Vec::new(),
        by_path: HashMap::new(),
        list: Vec::new(),
        in_list: HashMap::new(),
        buf: Vec::new(),
    };
    let mut segments = 0;
    let mut incomplete = None;
    while r.pos < r.len {
        r.segment = segments;
        match r.read_segment()? {
            Outcome::Complete => segments += 1,
            Outcome::Partial(note) => {
                segments += 1;
                incomplete = Some(note);
                break;
            }
            Outcome::Lost(note) => {
                incomplete = Some(note);
                break;
            }
        }
    }
    if segments == 0 {
        let why = incomplete.unwrap_or_default();
        return Err(AcquireError::file(
            path,
            format!("no complete segment: {why}"),
        ));
    }
    if let Some(report) = r.progress.as_mut() {
        report(r.len);
    }
    r.finish(segments, incomplete, fallback_dt_s)
}

impl<R: Read + Seek> Reader<'_, '_, R> {
    /// An error at byte `at` of the current segment.
    fn err(&self, at: u64, message: impl Display) -> AcquireError {
        AcquireError::file(
            self.path,
            format!("segment {} at byte {at}: {message}", self.segment),
        )
    }

    fn io_err(&self, e: io::Error) -> AcquireError {
        self.err(self.pos, format!("cannot read: {e}"))
    }

    fn advanced(&mut self, n: u64) {
        self.pos += n;
        if self.pos - self.reported >= PROGRESS_STEP {
            self.reported = self.pos;
            if let Some(report) = self.progress.as_mut() {
                report(self.pos);
            }
        }
    }

    /// Reads exactly `buf.len()` bytes; the callers have checked they exist.
    fn read(&mut self, buf: &mut [u8]) -> Result<(), AcquireError> {
        self.input.read_exact(buf).map_err(|e| self.io_err(e))?;
        self.advanced(buf.len() as u64);
        Ok(())
    }

    fn seek_to(&mut self, at: u64) -> Result<(), AcquireError> {
        if at != self.pos {
            let delta = i64::try_from(i128::from(at) - i128::from(self.pos))
                .map_err(|_| self.err(self.pos, "seek too far"))?;
            self.input
                .seek_relative(delta)
                .map_err(|e| self.io_err(e))?;
            self.pos = at;
            self.advanced(0);
        }
        Ok(())
    }

    /// Reads one segment from `self.pos`.
    fn read_segment(&mut self) -> Result<Outcome, AcquireError> {
        let start = self.pos;
        let left = self.len - start;
        if left < LEAD_IN_LEN {
            let mut tail = [0u8; LEAD_IN_LEN as usize];
            let tail = &mut tail[..left as usize];
            self.read(tail)?;
            let n = tail.len().min(4);
            if tail[..n] != TAG[..n] {
                return Err(self.err(
                    start,
                    format!("expected the tag `TDSm`, found {}", show(tail)),
                ));
            }
            return Ok(Outcome::Lost(format!(
                "segment {} at byte {start}: the file ends inside its lead-in \
                 ({left} of {LEAD_IN_LEN} bytes); nothing of it was read",
                self.segment
            )));
        }
        let mut lead = [0u8; LEAD_IN_LEN as usize];
        self.read(&mut lead)?;
        if lead[..4] != TAG {
            return Err(self.err(
                start,
                format!("expected the tag `TDSm`, found {}", show(&lead[..4])),
            ));
        }
        let toc = u32::from_le_bytes([lead[4], lead[5], lead[6], lead[7]]);
        self.big = toc & TOC_BIG_ENDIAN != 0;
        let version = self.u32_of(&lead[8..12]);
        let next_offset = self.u64_of(&lead[12..20]);
        let raw_offset = self.u64_of(&lead[20..28]);
        if version != 4712 && version != 4713 {
            return Err(self.err(
                start + 8,
                format!("unknown TDMS version {version}; expected 4712 or 4713"),
            ));
        }
        if toc & TOC_DAQMX_RAW_DATA != 0 {
            return Err(self.err(
                start + 4,
                "DAQmx raw data (kTocDAQmxRawData) is not supported; convert the file to \
                 plain TDMS first (LabVIEW, DIAdem or npTDMS can)",
            ));
        }
        let lead_end = start + LEAD_IN_LEN;
        let end = match lead_end.checked_add(next_offset) {
            Some(end) if next_offset != UNFINISHED && end <= self.len => Some(end),
            _ => None,
        };
        if end.is_some() && raw_offset > next_offset {
            return Err(self.err(
                start + 20,
                format!(
                    "raw-data offset {raw_offset} lies beyond the next-segment offset {next_offset}"
                ),
            ));
        }
        let why_incomplete = if next_offset == UNFINISHED {
            "its next-segment offset is 0xFFFFFFFFFFFFFFFF (the writer did not finish it)"
        } else {
            "its next-segment offset points past the end of the file"
        };
        let data_start = match lead_end.checked_add(raw_offset) {
            Some(at) if at <= self.len => at,
            _ => {
                // Only an unfinished segment can get here: a finished one's
                // raw data offset is within its end, checked above.
                return Ok(Outcome::Lost(format!(
                    "segment {} at byte {start}: {why_incomplete}, and the file ends inside \
                     its metadata; nothing of it was read",
                    self.segment
                )));
            }
        };
        self.meta_end = data_start;
        if toc & TOC_META_DATA != 0 {
            self.metadata(toc)?;
        }
        self.seek_to(data_start)?;
        let seg_end = end.unwrap_or(self.len);
        self.raw_data(toc, data_start, seg_end, end.is_none())?;
        self.seek_to(seg_end)?;
        Ok(match end {
            Some(_) => Outcome::Complete,
            None => Outcome::Partial(format!(
                "segment {} at byte {start}: {why_incomplete}; its {} bytes of raw data were \
                 read up to the last whole value",
                self.segment,
                seg_end - data_start
            )),
        })
    }

    fn u32_of(&self, b: &[u8]) -> u32 {
        let a = [b[0], b[1], b[2], b[3]];
        if self.big {
            u32::from_be_bytes(a)
        } else {
            u32::from_le_bytes(a)
        }
    }

    fn u64_of(&self, b: &[u8]) -> u64 {
        let mut a = [0u8; 8];
        a.copy_from_slice(&b[..8]);
        if self.big {
            u64::from_be_bytes(a)
        } else {
            u64::from_le_bytes(a)
        }
    }

    // --- Metadata ---

    /// `N` bytes of metadata, if they lie before its end.
    fn meta<const N: usize>(&mut self, what: &str) -> Result<[u8; N], AcquireError> {
        let left = self.meta_end.saturating_sub(self.pos);
        if N as u64 > left {
            return Err(self.err(
                self.pos,
                format!(
                    "{what} needs {N} bytes, but the metadata ends {left} bytes later \
                     (at the raw-data offset, byte {})",
                    self.meta_end
                ),
            ));
        }
        let mut b = [0u8; N];
        self.read(&mut b)?;
        Ok(b)
    }

    fn meta_u32(&mut self, what: &str) -> Result<u32, AcquireError> {
        let b = self.meta::<4>(what)?;
        Ok(self.u32_of(&b))
    }

    fn meta_u64(&mut self, what: &str) -> Result<u64, AcquireError> {
        let b = self.meta::<8>(what)?;
        Ok(self.u64_of(&b))
    }

    fn meta_string(&mut self, what: &str) -> Result<String, AcquireError> {
        let at = self.pos;
        let len = u64::from(self.meta_u32(what)?);
        let left = self.meta_end - self.pos;
        if len > left {
            return Err(self.err(
                at,
                format!("{what} claims {len} bytes, but only {left} bytes of the metadata remain"),
            ));
        }
        let mut b = vec![0u8; len as usize];
        self.read(&mut b)?;
        Ok(match String::from_utf8(b) {
            Ok(s) => s,
            Err(e) => String::from_utf8_lossy(e.as_bytes()).into_owned(),
        })
    }

    /// Checks that `count` items of at least `min_len` bytes each fit in
    /// the rest of the metadata, so that a corrupt count cannot make the
    /// reader loop or allocate for nothing.
    fn fits(&self, at: u64, count: u32, min_len: u64, what: &str) -> Result<(), AcquireError> {
        let left = self.meta_end - self.pos;
        if u64::from(count) * min_len > left {
            return Err(self.err(
                at,
                format!(
                    "{count} {what} of at least {min_len} bytes each cannot fit in the \
                     {left} bytes left of the metadata"
                ),
            ));
        }
        Ok(())
    }

    /// Reads the metadata of the current segment and updates the object
    /// list.
    fn metadata(&mut self, toc: u32) -> Result<(), AcquireError> {
        if toc & TOC_NEW_OBJ_LIST != 0 {
            self.list.clear();
            self.in_list.clear();
        }
        let at = self.pos;
        let count = self.meta_u32("the object count")?;
        self.fits(at, count, MIN_OBJECT_LEN, "objects")?;
        for _ in 0..count {
            let path_at = self.pos;
            let path = self.meta_string("an object path")?;
            let Some(kind) = parse_path(&path) else {
                return Err(self.err(
                    path_at,
                    format!("object path `{path}` is not `/`, `/'group'` or `/'group'/'channel'`"),
                ));
            };
            let id = match self.by_path.get(&path) {
                Some(&id) => id,
                None => {
                    self.by_path.insert(path.clone(), self.objects.len());
                    self.objects.push(Object {
                        path,
                        kind,
                        properties: BTreeMap::new(),
                        last_index: None,
                        data_type: None,
                        values: Vec::new(),
                    });
                    self.objects.len() - 1
                }
            };
            let index = self.raw_index(id)?;
            match self.in_list.get(&id) {
                Some(&k) => self.list[k].1 = index,
                None => {
                    self.in_list.insert(id, self.list.len());
                    self.list.push((id, index));
                }
            }
            let at = self.pos;
            let n = self.meta_u32("a property count")?;
            self.fits(at, n, MIN_PROPERTY_LEN, "properties")?;
            for _ in 0..n {
                let name = self.meta_string("a property name")?;
                let value = self.property(id, &name)?;
                self.objects[id].properties.insert(name, value);
            }
        }
        Ok(())
    }

    /// Reads the raw data index of object `id`: its index in this segment,
    /// or `None` if it has no data here.
    fn raw_index(&mut self, id: usize) -> Result<Option<RawIndex>, AcquireError> {
        let at = self.pos;
        let header = self.meta_u32("a raw data index")?;
        let index = match header {
            INDEX_NO_DATA => return Ok(None),
            INDEX_SAME_AS_PREVIOUS => match self.objects[id].last_index {
                Some(index) => index,
                None => {
                    return Err(self.err(
                        at,
                        format!(
                            "the raw data index of `{}` is \"same as before\", but no earlier \
                             segment gave one",
                            self.objects[id].path
                        ),
                    ))
                }
            },
            INDEX_DAQMX_FORMAT_CHANGING | INDEX_DAQMX_DIGITAL_LINE => {
                return Err(self.daqmx(at, id));
            }
            _ => {
                let ty_at = self.pos;
                let code = self.meta_u32("a raw data type")?;
                let Some(ty) = DataType::from_code(code) else {
                    return Err(self.err(
                        ty_at,
                        format!(
                            "unknown data type code 0x{code:X} for `{}`",
                            self.objects[id].path
                        ),
                    ));
                };
                if ty == DataType::DaqmxRaw {
                    return Err(self.daqmx(ty_at, id));
                }
                let dim_at = self.pos;
                let dimension = self.meta_u32("an array dimension")?;
                if dimension != 1 {
                    return Err(self.err(
                        dim_at,
                        format!(
                            "array dimension {dimension} for `{}`; TDMS allows only 1",
                            self.objects[id].path
                        ),
                    ));
                }
                let count = self.meta_u64("a number of values")?;
                let bytes = match ty {
                    DataType::String => self.meta_u64("a total size of strings")?,
                    DataType::Void if count == 0 => 0,
                    _ => match ty.size() {
                        Some(size) => count.checked_mul(size).ok_or_else(|| {
                            self.err(
                                dim_at + 4,
                                format!("{count} values of {} do not fit in a file", ty.name()),
                            )
                        })?,
                        None => {
                            return Err(self.err(
                                ty_at,
                                format!(
                                    "`{}` holds {} data, which cannot be read",
                                    self.objects[id].path,
                                    ty.name()
                                ),
                            ))
                        }
                    },
                };
                let index = RawIndex { ty, count, bytes };
                self.objects[id].last_index = Some(index);
                index
            }
        };
        let object = &self.objects[id];
        if !matches!(object.kind, Kind::Channel(..)) {
            return Err(self.err(
                at,
                format!("`{}` has raw data, but only channels can", object.path),
            ));
        }
        if index.ty != DataType::Void {
            match object.data_type {
                Some(ty) if ty != index.ty => {
                    return Err(self.err(
                        at,
                        format!(
                            "`{}` changes its data type from {} to {}",
                            object.path,
                            ty.name(),
                            index.ty.name()
                        ),
                    ))
                }
                Some(_) => {}
                None => self.objects[id].data_type = Some(index.ty),
            }
        }
        Ok(Some(index))
    }

    fn daqmx(&self, at: u64, id: usize) -> AcquireError {
        self.err(
            at,
            format!(
                "`{}` holds DAQmx raw data, which is not supported; convert the file \
                 to plain TDMS first (LabVIEW, DIAdem or npTDMS can)",
                self.objects[id].path
            ),
        )
    }

    /// Reads the type code and value of property `name` of object `id`.
    fn property(&mut self, id: usize, name: &str) -> Result<Property, AcquireError> {
        let at = self.pos;
        let code = self.meta_u32("a property type")?;
        let unreadable = |r: &Self, what: &str| {
            r.err(
                at,
                format!(
                    "property `{name}` of `{}` is of type {what}, which cannot be read",
                    r.objects[id].path
                ),
            )
        };
        let Some(ty) = DataType::from_code(code) else {
            return Err(unreadable(self, &format!("0x{code:X} (unknown)")));
        };
        let what = "a property value";
        Ok(match ty {
            DataType::Num(n) => {
                macro_rules! get {
                    ($t:ty, $len:literal) => {{
                        let b = self.meta::<$len>(what)?;
                        if self.big {
                            <$t>::from_be_bytes(b)
                        } else {
                            <$t>::from_le_bytes(b)
                        }
                    }};
                }
                match n {
                    Num::I8 => Property::Int(get!(i8, 1).into()),
                    Num::I16 => Property::Int(get!(i16, 2).into()),
                    Num::I32 => Property::Int(get!(i32, 4).into()),
                    Num::I64 => Property::Int(get!(i64, 8)),
                    Num::U8 => Property::UInt(get!(u8, 1).into()),
                    Num::U16 => Property::UInt(get!(u16, 2).into()),
                    Num::U32 => Property::UInt(get!(u32, 4).into()),
                    Num::U64 => Property::UInt(get!(u64, 8)),
                    Num::F32 => Property::F32(get!(f32, 4)),
                    Num::F64 => Property::F64(get!(f64, 8)),
                }
            }
            DataType::String => Property::Text(self.meta_string(what)?),
            DataType::Bool => Property::Bool(self.meta::<1>(what)?[0] != 0),
            DataType::Timestamp => {
                // One 128-bit fixed-point number: the fractions are the low
                // half, so they come first in a little-endian segment.
                let first = self.meta_u64(what)?;
                let second = self.meta_u64(what)?;
                let (seconds, fractions) = if self.big {
                    (first, second)
                } else {
                    (second, first)
                };
                Property::Time(seconds as i64, fractions)
            }
            DataType::ComplexF32 => {
                let re = f32::from_bits(self.meta_u32(what)?);
                let im = f32::from_bits(self.meta_u32(what)?);
                Property::Complex(re.into(), im.into())
            }
            DataType::ComplexF64 => {
                let re = f64::from_bits(self.meta_u64(what)?);
                let im = f64::from_bits(self.meta_u64(what)?);
                Property::Complex(re, im)
            }
            DataType::Void | DataType::Extended | DataType::FixedPoint | DataType::DaqmxRaw => {
                return Err(unreadable(self, ty.name()))
            }
        })
    }

    // --- Raw data ---

    /// Reads the raw data in `[start, end)` by the current object list.
    /// `cut`: the segment is the interrupted last one, so the data may end
    /// inside a chunk.
    fn raw_data(&mut self, toc: u32, start: u64, end: u64, cut: bool) -> Result<(), AcquireError> {
        let raw_len = end - start;
        let data: Vec<(usize, RawIndex)> = self
            .list
            .iter()
            .filter_map(|&(id, index)| index.map(|i| (id, i)))
            .filter(|(_, i)| i.bytes > 0)
            .collect();
        if toc & TOC_RAW_DATA == 0 || data.is_empty() {
            if raw_len > 0 && !data.is_empty() {
                return Err(self.err(
                    start,
                    format!(
                        "{raw_len} bytes of raw data follow, but the ToC mask lacks kTocRawData"
                    ),
                ));
            }
            if raw_len > 0 && toc & TOC_RAW_DATA != 0 {
                return Err(self.err(
                    start,
                    format!("{raw_len} bytes of raw data, but no channel has data in this segment"),
                ));
            }
            return Ok(());
        }
        let mut chunk: u64 = 0;
        for (_, index) in &data {
            chunk = chunk
                .checked_add(index.bytes)
                .ok_or_else(|| self.err(start, "the chunk size overflows"))?;
        }
        if !cut && raw_len % chunk != 0 {
            return Err(self.err(
                start,
                format!(
                    "{raw_len} bytes of raw data are not a whole number of {chunk}-byte chunks"
                ),
            ));
        }
        if toc & TOC_INTERLEAVED_DATA != 0 && data.len() > 1 {
            self.interleaved(&data, start, raw_len)
        } else {
            self.contiguous(&data, raw_len, chunk)
        }
    }

    fn contiguous(
        &mut self,
        data: &[(usize, RawIndex)],
        raw_len: u64,
        chunk: u64,
    ) -> Result<(), AcquireError> {
        for _ in 0..raw_len / chunk {
            for &(id, index) in data {
                self.values(id, index.ty, index.bytes)?;
            }
        }
        // Only in a cut segment: the whole values of the last chunk.
        let mut rest = raw_len % chunk;
        for &(id, index) in data {
            if rest == 0 {
                break;
            }
            if rest >= index.bytes {
                self.values(id, index.ty, index.bytes)?;
                rest -= index.bytes;
            } else {
                if let Some(size) = index.ty.size() {
                    self.values(id, index.ty, rest / size * size)?;
                }
                break;
            }
        }
        Ok(())
    }

    /// Reads `bytes` bytes of values of object `id` (skips them unless
    /// numeric).
    fn values(&mut self, id: usize, ty: DataType, bytes: u64) -> Result<(), AcquireError> {
        let DataType::Num(num) = ty else {
            return self.seek_to(self.pos + bytes);
        };
        let size = num.size();
        let block = BLOCK / size * size;
        let mut left = bytes;
        let mut buf = std::mem::take(&mut self.buf);
        buf.resize(block, 0);
        while left > 0 {
            let n = left.min(block as u64) as usize;
            if let Err(e) = self.read(&mut buf[..n]) {
                self.buf = buf;
                return Err(e);
            }
            let values = &mut self.objects[id].values;
            values.extend(buf[..n].chunks_exact(size).map(|b| num.decode(self.big, b)));
            left -= n as u64;
        }
        self.buf = buf;
        Ok(())
    }

    fn interleaved(
        &mut self,
        data: &[(usize, RawIndex)],
        start: u64,
        raw_len: u64,
    ) -> Result<(), AcquireError> {
        // (object, its offset in a row, its type) and the row width.
        let mut columns = Vec::with_capacity(data.len());
        let mut width = 0usize;
        let count = data[0].1.count;
        for &(id, index) in data {
            let Some(size) = index.ty.size() else {
                return Err(self.err(
                    start,
                    format!(
                        "interleaved raw data holds `{}` of type {}, which has no fixed size",
                        self.objects[id].path,
                        index.ty.name()
                    ),
                ));
            };
            if index.count != count {
                return Err(self.err(
                    start,
                    format!(
                        "interleaved channels must have as many values each; `{}` has {} \
                         and `{}` {}",
                        self.objects[data[0].0].path, count, self.objects[id].path, index.count
                    ),
                ));
            }
            columns.push((id, width, index.ty));
            // The sizes are at most 16 and sum to at most `raw_len`.
            width += size as usize;
        }
        let rows = raw_len / width as u64;
        let per_block = (BLOCK / width).max(1) as u64;
        let mut buf = vec![0u8; (rows.min(per_block) as usize) * width];
        let mut done = 0;
        while done < rows {
            let k = (rows - done).min(per_block) as usize;
            let bytes = &mut buf[..k * width];
            self.read(bytes)?;
            for &(id, offset, ty) in &columns {
                if let DataType::Num(num) = ty {
                    let size = num.size();
                    let big = self.big;
                    self.objects[id].values.extend(
                        bytes
                            .chunks_exact(width)
                            .map(|row| num.decode(big, &row[offset..offset + size])),
                    );
                }
            }
            done += k as u64;
        }
        Ok(())
    }

    // --- Result ---

    fn finish(
        self,
        segments: usize,
        incomplete: Option<String>,
        fallback_dt_s: Option<f64>,
    ) -> Result<Recording, AcquireError> {
        let path = self.path;
        // Groups in npTDMS's order: those with a group object first.
        let mut rank: HashMap<&str, usize> = HashMap::new();
        for o in &self.objects {
            if let Kind::Group(g) = &o.kind {
                let next = rank.len();
                rank.entry(g).or_insert(next);
            }
        }
        for o in &self.objects {
            if let Kind::Channel(g, _) = &o.kind {
                let next = rank.len();
                rank.entry(g).or_insert(next);
            }
        }
        let mut channels: Vec<(&Object, &str, &str)> = self
            .objects
            .iter()
            .filter_map(|o| match &o.kind {
                Kind::Channel(g, c) => Some((o, g.as_str(), c.as_str())),
                _ => None,
            })
            .collect();
        channels.sort_by_key(|&(_, g, _)| rank[g]);

        let mut metadata = BTreeMap::new();
        let mut skipped = Vec::new();
        let mut numeric = Vec::new();
        for &(o, g, c) in &channels {
            match o.data_type {
                Some(DataType::Num(_)) => numeric.push((o, g, c)),
                Some(ty) => skipped.push(format!("{g}/{c} ({})", ty.name())),
                None => skipped.push(format!("{g}/{c} (no data)")),
            }
        }
        let mut uses: HashMap<&str, usize> = HashMap::new();
        for &(_, _, c) in &numeric {
            *uses.entry(c).or_default() += 1;
        }
        let mut out = Vec::with_capacity(numeric.len());
        for (o, g, c) in numeric {
            let name = if uses[c] > 1 {
                format!("{g}/{c}")
            } else {
                c.to_string()
            };
            let number = |key: &str| -> Result<Option<f64>, AcquireError> {
                match o.properties.get(key) {
                    None => Ok(None),
                    Some(p) => match p.number() {
                        Some(v) if v.is_finite() => Ok(Some(v)),
                        _ => Err(AcquireError::file(
                            path,
                            format!(
                                "channel `{name}`: `{key}` is `{}`; expected a finite number",
                                p.text()
                            ),
                        )),
                    },
                }
            };
            let dt_s = match (number("wf_increment")?, fallback_dt_s) {
                (Some(dt), _) if dt > 0.0 => dt,
                (Some(dt), _) => {
                    return Err(AcquireError::file(
                        path,
                        format!(
                            "channel `{name}`: `wf_increment` is {dt:?}; expected a sample \
                             spacing > 0 s"
                        ),
                    ))
                }
                (None, Some(dt)) => dt,
                (None, None) => {
                    return Err(AcquireError::file(
                        path,
                        format!(
                            "channel `{name}` has no `wf_increment` property (its sample \
                             spacing); give a sample rate to read this file"
                        ),
                    ))
                }
            };
            let t0_s = number("wf_start_offset")?.unwrap_or(0.0);
            let unit = o.properties.get("unit_string").map(Property::text);
            out.push(Channel {
                name,
                unit,
                t0_s,
                dt_s,
                values: o.values.clone(),
            });
        }

        for o in &self.objects {
            match &o.kind {
                Kind::File => {
                    for (k, v) in &o.properties {
                        metadata.insert(k.clone(), v.text());
                    }
                }
                Kind::Group(g) => {
                    for (k, v) in &o.properties {
                        metadata.insert(format!("{g}/{k}"), v.text());
                    }
                }
                Kind::Channel(..) => {}
            }
        }
        if !skipped.is_empty() {
            metadata.insert(SKIPPED_CHANNELS_KEY.to_string(), skipped.join(", "));
        }
        if let Some(note) = incomplete {
            metadata.insert(INCOMPLETE_KEY.to_string(), note);
        }
        Ok(Recording {
            source: path.to_path_buf(),
            format: SourceFormat::Tdms,
            segments,
            metadata,
            channels: out,
        })
    }
}

/// Bytes as text for an error message: printable ASCII as is, the rest as
/// `\xNN`.
fn show(bytes: &[u8]) -> String {
    let mut s = String::from("`");
    for &b in bytes {
        if b.is_ascii_graphic() || b == b' ' {
            s.push(b as char);
        } else {
            s.push_str(&format!("\\x{b:02X}"));
        }
    }
    s.push('`');
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;
    use std::io::Cursor;
    use std::path::PathBuf;

    const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/tdms/");

    /// npTDMS's names of the numeric types, which become channels.
    const NUMERIC: [&str; 12] = [
        "Int8",
        "Int16",
        "Int32",
        "Int64",
        "Uint8",
        "Uint16",
        "Uint32",
        "Uint64",
        "SingleFloat",
        "DoubleFloat",
        "SingleFloatWithUnit",
        "DoubleFloatWithUnit",
    ];

    fn fixture(name: &str) -> PathBuf {
        PathBuf::from(FIXTURES).join(name)
    }

    fn fixture_bytes(name: &str) -> Vec<u8> {
        std::fs::read(fixture(name)).unwrap()
    }

    fn expected() -> Value {
        serde_json::from_str(&std::fs::read_to_string(fixture("EXPECTED.json")).unwrap()).unwrap()
    }

    fn fixture_names() -> Vec<String> {
        expected()["files"]
            .as_object()
            .unwrap()
            .keys()
            .cloned()
            .collect()
    }

    fn read_bytes(bytes: &[u8], fallback_dt_s: Option<f64>) -> Result<Recording, AcquireError> {
        let path = Path::new("memory.tdms");
        read_stream(
            Cursor::new(bytes),
            bytes.len() as u64,
            path,
            fallback_dt_s,
            None,
        )
    }

    fn bits(v: &Value) -> u64 {
        v.as_u64().unwrap()
    }

    fn values_of<'a>(rec: &'a Recording, name: &str) -> &'a [f64] {
        &rec.channel(name).unwrap().values
    }

    // --- Against npTDMS ---

    #[test]
    fn every_fixture_reads_as_nptdms_reads_it() {
        let exp = expected();
        let files = exp["files"].as_object().unwrap();
        assert_eq!(files.len(), 16);
        for (file, e) in files {
            check_fixture(file, e);
        }
    }

    fn check_fixture(file: &str, e: &Value) {
        let channels = e["channels"].as_array().unwrap();
        let is_numeric = |c: &Value| NUMERIC.contains(&c["tds_type"].as_str().unwrap_or("none"));
        let numeric: Vec<&Value> = channels.iter().filter(|c| is_numeric(c)).collect();
        let fallback = numeric
            .iter()
            .any(|c| c.get("wf_increment").is_none())
            .then_some(0.5);
        let rec = read_tdms(&fixture(file), fallback, None).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(rec.format, SourceFormat::Tdms);
        assert_eq!(rec.source, fixture(file));
        assert_eq!(rec.segments as u64, bits(&e["segments"]), "{file}");

        // Names by the documented rule, in npTDMS's order.
        let names: Vec<String> = numeric
            .iter()
            .map(|c| {
                let same = numeric.iter().filter(|d| d["name"] == c["name"]).count();
                let (g, n) = (c["group"].as_str().unwrap(), c["name"].as_str().unwrap());
                if same > 1 {
                    format!("{g}/{n}")
                } else {
                    n.to_string()
                }
            })
            .collect();
        let got: Vec<&str> = rec.channels.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(got, names, "{file}");

        // Values, sampling and unit bit for bit.
        for (ch, c) in rec.channels.iter().zip(&numeric) {
            let want: Vec<u64> = c["values_bits"]
                .as_array()
                .unwrap()
                .iter()
                .map(bits)
                .collect();
            let have: Vec<u64> = ch.values.iter().map(|v| v.to_bits()).collect();
            assert_eq!(have, want, "{file}: {}", ch.name);
            let dt = c.get("wf_increment_bits").map_or(0.5f64.to_bits(), bits);
            assert_eq!(ch.dt_s.to_bits(), dt, "{file}: {}", ch.name);
            let t0 = c.get("wf_start_offset_bits").map_or(0, bits);
            assert_eq!(ch.t0_s.to_bits(), t0, "{file}: {}", ch.name);
            let unit = c.get("unit_string").and_then(Value::as_str);
            assert_eq!(ch.unit.as_deref(), unit, "{file}: {}", ch.name);
        }

        // Metadata: file properties, group properties, the reader's notes
        // and nothing else.
        let mut keys = 0;
        for (k, p) in e["properties"].as_object().unwrap() {
            check_property(file, &rec, k, p);
            keys += 1;
        }
        for g in e["groups"].as_array().unwrap() {
            for (k, p) in g["properties"].as_object().unwrap() {
                check_property(
                    file,
                    &rec,
                    &format!("{}/{k}", g["name"].as_str().unwrap()),
                    p,
                );
                keys += 1;
            }
        }
        let skipped: Vec<String> = channels
            .iter()
            .filter(|c| !is_numeric(c))
            .map(|c| {
                format!(
                    "{}/{} (",
                    c["group"].as_str().unwrap(),
                    c["name"].as_str().unwrap()
                )
            })
            .collect();
        match rec.metadata.get(SKIPPED_CHANNELS_KEY) {
            Some(list) => {
                for s in &skipped {
                    assert!(list.contains(s.as_str()), "{file}: {s} not in {list}");
                }
                assert_eq!(list.matches(" (").count(), skipped.len(), "{file}: {list}");
                keys += 1;
            }
            None => assert!(skipped.is_empty(), "{file}: {skipped:?} not listed"),
        }
        let truncated = file.starts_with("truncated");
        assert_eq!(
            rec.metadata.contains_key(INCOMPLETE_KEY),
            truncated,
            "{file}"
        );
        keys += usize::from(truncated);
        assert_eq!(rec.metadata.len(), keys, "{file}: {:?}", rec.metadata);
    }

    fn check_property(file: &str, rec: &Recording, key: &str, p: &Value) {
        let got = rec
            .metadata
            .get(key)
            .unwrap_or_else(|| panic!("{file}: no metadata `{key}` in {:?}", rec.metadata));
        match p["type"].as_str().unwrap() {
            "int" => assert_eq!(got, &p["value"].to_string(), "{file}: {key}"),
            "float" => {
                // npTDMS widens an f32 property to f64; the text keeps the
                // shortest form of the f32, which reads back to the same.
                let want = bits(&p["bits"]);
                let as_f64 = got.parse::<f64>().map(f64::to_bits);
                let as_f32 = got.parse::<f32>().map(|v| f64::from(v).to_bits());
                assert!(
                    as_f64 == Ok(want) || as_f32 == Ok(want),
                    "{file}: {key} = {got}"
                );
            }
            "string" => assert_eq!(got, p["value"].as_str().unwrap(), "{file}: {key}"),
            "bool" => assert_eq!(got, &p["value"].to_string(), "{file}: {key}"),
            "timestamp" => assert_eq!(got, p["iso"].as_str().unwrap(), "{file}: {key}"),
            other => panic!("{file}: {key}: property type {other}"),
        }
    }

    // --- Layouts, spelled out ---

    #[test]
    fn incremental_metadata_follows_the_spec_example() {
        let rec = read_tdms(&fixture("incremental_metadata.tdms"), None, None).unwrap();
        assert_eq!(rec.segments, 5);
        let ch1: Vec<f64> = [1.0, 2.0, 3.0].repeat(6);
        assert_eq!(values_of(&rec, "channel1"), ch1.as_slice());
        let mut ch2: Vec<f64> = [4.0, 5.0, 6.0].repeat(4);
        ch2.extend((1..=27).map(f64::from));
        assert_eq!(values_of(&rec, "channel2"), ch2.as_slice());
        let volt: Vec<f64> = [7.0, 8.0, 9.0, 10.0, 11.0].repeat(3);
        assert_eq!(values_of(&rec, "voltage"), volt.as_slice());
    }

    #[test]
    fn channels_of_the_same_name_in_two_groups_get_the_group_name() {
        let rec = read_tdms(&fixture("same_name_two_groups.tdms"), None, None).unwrap();
        let names: Vec<&str> = rec.channels.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["left/force", "speed", "right/force"]);
        assert_eq!(values_of(&rec, "right/force"), [-1.0, -2.0, -3.0]);
        assert_eq!(rec.metadata["left/side"], "left");
        assert_eq!(rec.metadata["left/gain"], "2.0");
        assert_eq!(rec.metadata["name"], "same_name_two_groups");
    }

    #[test]
    fn properties_of_every_type_become_text() {
        let rec = read_tdms(&fixture("property_types.tdms"), None, None).unwrap();
        let m = &rec.metadata;
        for (key, text) in [
            ("i8", "-128"),
            ("i64", "-9223372036854775808"),
            ("u64", "18446744073709551615"),
            ("f32", "0.1"),
            ("f64", "-1.5e-300"),
            ("f32 with unit", "2.5"),
            ("f64 with unit", "9.81"),
            ("string", "Ünïcødé, 'quoted'"),
            ("empty string", ""),
            ("true", "true"),
            ("false", "false"),
            ("timestamp", "2024-01-01T12:34:56.250000000Z"),
            ("timestamp whole", "1904-01-01T00:00:00Z"),
            ("timestamp before 1904", "1903-12-31T23:59:59.750000000Z"),
            ("timestamp ns", "2024-01-01T00:00:00.000000001Z"),
            ("props/i8", "-128"),
            ("props/timestamp", "2024-01-01T12:34:56.250000000Z"),
        ] {
            assert_eq!(m.get(key).map(String::as_str), Some(text), "{key}");
        }
        let x = rec.channel("x").unwrap();
        assert_eq!(
            (x.dt_s, x.t0_s, x.unit.as_deref()),
            (0.125, 2.0, Some("kPa"))
        );
        // Channel properties other than the waveform ones are not kept.
        assert!(!m.values().any(|v| v == "channel props"));
    }

    #[test]
    fn big_endian_segments_read_like_little_endian_ones() {
        let rec = read_tdms(&fixture("big_endian.tdms"), None, None).unwrap();
        assert_eq!(values_of(&rec, "i"), [1.0, -2.0, 300000.0, 4.0, -5.0, 6.0]);
        assert_eq!(values_of(&rec, "d"), [1.25, -1e10, 3.0, 2.5e-5, 0.0, -7.75]);
        assert_eq!(rec.metadata["started"], "2024-01-01T01:00:00.500000000Z");
        assert_eq!(rec.metadata["count"], "-123456");
        assert_eq!(rec.metadata["be/rate"], "250.0");
        assert_eq!(rec.channel("d").unwrap().unit.as_deref(), Some("m/s"));
    }

    #[test]
    fn non_numeric_channels_are_skipped_and_listed() {
        let rec = read_tdms(&fixture("non_numeric_channels.tdms"), None, None).unwrap();
        assert_eq!(rec.channel_list(), "`value`");
        assert_eq!(
            rec.metadata[SKIPPED_CHANNELS_KEY],
            "m/label (string), m/time (timestamp), m/flag (boolean)"
        );
    }

    #[test]
    fn an_interrupted_last_segment_keeps_only_whole_values() {
        // Planned: 3 chunks of 4 values of a and b; the file ends after all
        // of a's values and 2.5 of b's in the last chunk.
        let a: Vec<f64> = (0..12).map(f64::from).collect();
        let b: Vec<f64> = (0..10).map(|i| -f64::from(i)).collect();
        for (file, why) in [
            ("truncated_ffff.tdms", "0xFFFFFFFFFFFFFFFF"),
            ("truncated_past_eof.tdms", "past the end of the file"),
        ] {
            let rec = read_tdms(&fixture(file), None, None).unwrap();
            assert_eq!(rec.segments, 2);
            assert_eq!(values_of(&rec, "a"), a.as_slice(), "{file}");
            assert_eq!(values_of(&rec, "b"), b.as_slice(), "{file}");
            let note = &rec.metadata[INCOMPLETE_KEY];
            assert!(
                note.contains("segment 1 at byte 340") && note.contains(why),
                "{note}"
            );
        }
        let rec = read_tdms(&fixture("truncated_in_metadata.tdms"), None, None).unwrap();
        assert_eq!(rec.segments, 1);
        assert_eq!(values_of(&rec, "a"), &a[..4]);
        assert!(rec.metadata[INCOMPLETE_KEY].contains("metadata"));

        let rec = read_tdms(&fixture("truncated_interleaved.tdms"), None, None).unwrap();
        assert_eq!(values_of(&rec, "u"), [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(values_of(&rec, "v"), [0.0, 0.5, 1.0, 1.5, 2.0, 2.5]);
    }

    // --- Sample spacing ---

    #[test]
    fn a_channel_without_wf_increment_needs_a_fallback() {
        let path = fixture("no_waveform_properties.tdms");
        let msg = read_tdms(&path, None, None).unwrap_err().to_string();
        assert!(msg.contains("no_waveform_properties.tdms"), "{msg}");
        assert!(
            msg.contains("`signal`") && msg.contains("sample rate"),
            "{msg}"
        );

        let rec = read_tdms(&path, Some(0.002), None).unwrap();
        let ch = rec.channel("signal").unwrap();
        assert_eq!((ch.dt_s, ch.t0_s), (0.002, 0.0));
        assert_eq!(ch.values, [3.0, 1.0, 4.0, 1.0, 5.0]);

        // wf_increment wins over the fallback.
        let rec = read_tdms(&fixture("contiguous_f64.tdms"), Some(0.5), None).unwrap();
        assert_eq!(rec.channel("force").unwrap().dt_s, 0.001);

        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let msg = read_tdms(&path, Some(bad), None).unwrap_err().to_string();
            assert!(msg.contains("fallback sample spacing"), "{msg}");
        }
    }

    #[test]
    fn an_invalid_wf_increment_is_an_error_naming_the_channel() {
        for (dt, what) in [
            (0.0, "spacing > 0"),
            (-1.0, "spacing > 0"),
            (f64::NAN, "finite"),
        ] {
            let mut meta = Vec::new();
            put_u32(&mut meta, 1);
            put_str(&mut meta, "/'g'/'c'").unwrap();
            index(&mut meta, 10, 2);
            put_u32(&mut meta, 1);
            put_f64_property(&mut meta, "wf_increment", dt).unwrap();
            let file = segment(FULL, &meta, &[0u8; 16]);
            let msg = read_bytes(&file, Some(1.0)).unwrap_err().to_string();
            assert!(
                msg.contains("channel `c`: `wf_increment`") && msg.contains(what),
                "{msg}"
            );
        }
    }

    // --- Writer ---

    fn sample_recording() -> Recording {
        let odd = vec![
            0.0,
            -0.0,
            f64::from_bits(0x7FF8_0000_0000_1234), // NaN with a payload
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE / 8.0, // subnormal
            1e300,
            -std::f64::consts::PI,
        ];
        Recording {
            source: PathBuf::from("runs/emulated.tdms"),
            format: SourceFormat::Tdms,
            segments: 1,
            metadata: BTreeMap::from([("rig".to_string(), "bench 2".to_string())]),
            channels: vec![
                Channel {
                    name: "force".into(),
                    unit: Some("N".into()),
                    t0_s: -0.25,
                    dt_s: 1e-3,
                    values: odd,
                },
                Channel {
                    name: "it's".into(),
                    unit: None,
                    t0_s: 0.0,
                    dt_s: 0.1,
                    values: vec![1.0, 2.0],
                },
                Channel {
                    name: "empty".into(),
                    unit: Some("".into()),
                    t0_s: 0.0,
                    dt_s: 1.0,
                    values: vec![],
                },
                Channel {
                    name: "ünï/cøde".into(),
                    unit: Some("m/s²".into()),
                    t0_s: 1e-9,
                    dt_s: 1.0 / 3.0,
                    values: (0..1000).map(|i| f64::from(i).sqrt()).collect(),
                },
            ],
        }
    }

    fn assert_same_channels(a: &Recording, b: &Recording) {
        assert_eq!(a.channels.len(), b.channels.len());
        for (x, y) in a.channels.iter().zip(&b.channels) {
            assert_eq!(x.name, y.name);
            assert_eq!(x.unit, y.unit, "{}", x.name);
            assert_eq!(x.t0_s.to_bits(), y.t0_s.to_bits(), "{}", x.name);
            assert_eq!(x.dt_s.to_bits(), y.dt_s.to_bits(), "{}", x.name);
            let xb: Vec<u64> = x.values.iter().map(|v| v.to_bits()).collect();
            let yb: Vec<u64> = y.values.iter().map(|v| v.to_bits()).collect();
            assert_eq!(xb, yb, "{}", x.name);
        }
    }

    #[test]
    fn written_files_read_back_bit_for_bit() {
        let rec = sample_recording();
        let mut bytes = Vec::new();
        write_tdms(&mut bytes, &rec).unwrap();
        let back = read_bytes(&bytes, None).unwrap();
        assert_same_channels(&rec, &back);
        assert_eq!(back.segments, 1);
        let mut metadata = rec.metadata.clone();
        metadata.insert("name".into(), "emulated".into());
        assert_eq!(back.metadata, metadata);

        // Reading it and writing it again gives the same bytes.
        let mut again = Vec::new();
        write_tdms(&mut again, &back).unwrap();
        assert_eq!(again, bytes);
    }

    #[test]
    fn the_writer_refuses_two_channels_of_one_name() {
        let mut rec = sample_recording();
        rec.channels[1].name = "force".into();
        let err = write_tdms(Vec::new(), &rec).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(err.to_string().contains("`force`"));
    }

    #[test]
    fn large_files_report_progress_and_read_back() {
        let n = 200_000;
        let mut rec = sample_recording();
        rec.channels = (0..2)
            .map(|k| Channel {
                name: format!("ch{k}"),
                unit: None,
                t0_s: 0.0,
                dt_s: 1e-4,
                values: (0..n).map(|i| f64::from(i) * f64::from(k + 1)).collect(),
            })
            .collect();
        let path =
            std::env::temp_dir().join(format!("frictionlab-tdms-{}.tdms", std::process::id()));
        write_tdms(io::BufWriter::new(File::create(&path).unwrap()), &rec).unwrap();
        let len = std::fs::metadata(&path).unwrap().len();
        let mut calls = Vec::new();
        let mut progress = |bytes: u64| calls.push(bytes);
        let back = read_tdms(&path, None, Some(&mut progress));
        std::fs::remove_file(&path).unwrap();
        let back = back.unwrap();
        assert_same_channels(&rec, &back);
        // 3.2 MB: a call after each MiB and one at the end.
        assert!(calls.len() >= 4, "{calls:?}");
        assert!(calls.windows(2).all(|w| w[0] <= w[1]), "{calls:?}");
        assert!(calls
            .windows(2)
            .all(|w| w[1] - w[0] <= PROGRESS_STEP + BLOCK as u64));
        assert_eq!(calls.last(), Some(&len));
    }

    // --- Corrupt and hostile input ---

    const FULL: u32 = TOC_META_DATA | TOC_NEW_OBJ_LIST | TOC_RAW_DATA;

    /// A little-endian segment: lead-in, `meta`, `raw`.
    fn segment(toc: u32, meta: &[u8], raw: &[u8]) -> Vec<u8> {
        let mut v = TAG.to_vec();
        put_u32(&mut v, toc);
        put_u32(&mut v, 4713);
        v.extend_from_slice(&((meta.len() + raw.len()) as u64).to_le_bytes());
        v.extend_from_slice(&(meta.len() as u64).to_le_bytes());
        v.extend_from_slice(meta);
        v.extend_from_slice(raw);
        v
    }

    /// Object `/'g'/'c'`: an f64 index of `n` values and wf_increment 1.
    fn f64_channel(meta: &mut Vec<u8>, g: &str, c: &str, n: u64) {
        put_str(meta, &format!("/'{g}'/'{c}'")).unwrap();
        index(meta, 10, n);
        put_u32(meta, 1);
        put_f64_property(meta, "wf_increment", 1.0).unwrap();
    }

    fn index(meta: &mut Vec<u8>, code: u32, n: u64) {
        put_u32(meta, 20);
        put_u32(meta, code);
        put_u32(meta, 1);
        meta.extend_from_slice(&n.to_le_bytes());
    }

    /// A valid one-channel file of `n` f64 values 0, 1, …
    fn one_channel(n: u64) -> Vec<u8> {
        let mut meta = Vec::new();
        put_u32(&mut meta, 1);
        f64_channel(&mut meta, "g", "c", n);
        let raw: Vec<u8> = (0..n).flat_map(|i| (i as f64).to_le_bytes()).collect();
        segment(FULL, &meta, &raw)
    }

    fn error_of(bytes: &[u8]) -> String {
        match read_bytes(bytes, Some(1.0)) {
            Ok(rec) => panic!("read {:?}", rec.channels),
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.starts_with("memory.tdms: "), "{msg}");
                msg
            }
        }
    }

    fn assert_error(bytes: &[u8], parts: &[&str]) {
        let msg = error_of(bytes);
        for part in parts {
            assert!(msg.contains(part), "`{part}` not in: {msg}");
        }
    }

    #[test]
    fn the_helpers_build_a_valid_file() {
        let rec = read_bytes(&one_channel(3), None).unwrap();
        assert_eq!(values_of(&rec, "c"), [0.0, 1.0, 2.0]);
    }

    #[test]
    fn a_wrong_tag_names_segment_and_byte() {
        let mut bytes = fixture_bytes("contiguous_f64.tdms");
        bytes[3] = b'h';
        assert_error(&bytes, &["segment 0 at byte 0", "`TDSm`", "`TDSh`"]);

        let mut bytes = one_channel(2);
        let second = bytes.len();
        bytes.extend(one_channel(2));
        bytes[second] = 0;
        assert_error(
            &bytes,
            &[&format!("segment 1 at byte {second}"), "`\\x00DSm`"],
        );

        // Trailing bytes that cannot start a lead-in.
        let mut bytes = one_channel(2);
        bytes.extend_from_slice(b"junk");
        assert_error(&bytes, &["segment 1 at byte", "`junk`"]);
        // A lead-in cut short is an interrupted write.
        let mut bytes = one_channel(2);
        bytes.extend_from_slice(b"TDSm\x0e\x00");
        let rec = read_bytes(&bytes, None).unwrap();
        assert_eq!(rec.segments, 1);
        assert!(rec.metadata[INCOMPLETE_KEY].contains("inside its lead-in"));
        assert_error(b"TDSm\x0e", &["no complete segment", "inside its lead-in"]);
        assert_error(b"", &["empty file"]);
    }

    #[test]
    fn bad_lead_in_fields_are_errors() {
        let mut bytes = one_channel(2);
        bytes[8..12].copy_from_slice(&4711u32.to_le_bytes());
        assert_error(&bytes, &["segment 0 at byte 8", "version 4711"]);

        let mut bytes = one_channel(2);
        let next = u64::from_le_bytes(bytes[12..20].try_into().unwrap());
        bytes[20..28].copy_from_slice(&(next + 1).to_le_bytes());
        assert_error(&bytes, &["segment 0 at byte 20", "raw-data offset"]);

        let mut bytes = one_channel(2);
        bytes[4] |= TOC_DAQMX_RAW_DATA as u8;
        assert_error(&bytes, &["segment 0 at byte 4", "DAQmx", "not supported"]);
    }

    #[test]
    fn absurd_counts_and_lengths_are_errors_not_allocations() {
        // Object count.
        let mut meta = Vec::new();
        put_u32(&mut meta, u32::MAX);
        assert_error(
            &segment(FULL, &meta, &[]),
            &["segment 0 at byte 28", "4294967295 objects"],
        );

        // Object path length.
        let mut meta = Vec::new();
        put_u32(&mut meta, 1);
        put_u32(&mut meta, 0xFFFF_FFF0);
        meta.extend_from_slice(&[0; 12]);
        assert_error(
            &segment(FULL, &meta, &[]),
            &["byte 32", "object path claims 4294967280"],
        );

        // Property count.
        let mut meta = Vec::new();
        put_u32(&mut meta, 1);
        put_str(&mut meta, "/").unwrap();
        put_u32(&mut meta, INDEX_NO_DATA);
        put_u32(&mut meta, 1 << 30);
        assert_error(
            &segment(FULL, &meta, &[]),
            &["byte 41", "1073741824 properties"],
        );

        // String property length.
        let mut meta = Vec::new();
        put_u32(&mut meta, 1);
        put_str(&mut meta, "/").unwrap();
        put_u32(&mut meta, INDEX_NO_DATA);
        put_u32(&mut meta, 1);
        put_str(&mut meta, "author").unwrap();
        put_u32(&mut meta, 0x20);
        put_u32(&mut meta, 1 << 31);
        meta.extend_from_slice(b"x");
        assert_error(&segment(FULL, &meta, &[]), &["byte 59", "2147483648 bytes"]);

        // A number of values whose size overflows.
        let mut meta = Vec::new();
        put_u32(&mut meta, 1);
        put_str(&mut meta, "/'g'/'c'").unwrap();
        index(&mut meta, 10, 1 << 61);
        put_u32(&mut meta, 0);
        assert_error(&segment(FULL, &meta, &[]), &["do not fit"]);

        // 2^40 values promised in an unfinished last segment: only the 24
        // bytes present are read.
        let mut meta = Vec::new();
        put_u32(&mut meta, 1);
        f64_channel(&mut meta, "g", "c", 1 << 40);
        let mut bytes = segment(FULL, &meta, &[0u8; 28]);
        bytes[12..20].copy_from_slice(&UNFINISHED.to_le_bytes());
        let rec = read_bytes(&bytes, None).unwrap();
        assert_eq!(rec.channels[0].values, [0.0; 3]);
    }

    #[test]
    fn unknown_and_unsupported_types_are_errors() {
        let mut meta = Vec::new();
        put_u32(&mut meta, 1);
        put_str(&mut meta, "/'g'/'c'").unwrap();
        index(&mut meta, 0x77, 1);
        put_u32(&mut meta, 0);
        assert_error(
            &segment(FULL, &meta, &[0]),
            &["byte 48", "unknown data type code 0x77"],
        );

        let mut meta = Vec::new();
        put_u32(&mut meta, 1);
        put_str(&mut meta, "/'g'/'c'").unwrap();
        index(&mut meta, 11, 1);
        put_u32(&mut meta, 0);
        assert_error(&segment(FULL, &meta, &[0; 16]), &["extended-precision"]);

        for (code, what) in [
            (0x99, "0x99 (unknown)"),
            (11, "extended-precision"),
            (0x4F, "fixed"),
        ] {
            let mut meta = Vec::new();
            put_u32(&mut meta, 1);
            put_str(&mut meta, "/").unwrap();
            put_u32(&mut meta, INDEX_NO_DATA);
            put_u32(&mut meta, 1);
            put_str(&mut meta, "p").unwrap();
            put_u32(&mut meta, code);
            meta.extend_from_slice(&[0; 16]);
            assert_error(
                &segment(FULL, &meta, &[]),
                &["byte 50", "property `p` of `/`", what],
            );
        }

        // Dimension 2.
        let mut bytes = one_channel(2);
        let at = 28 + 4 + 4 + 8 + 8;
        bytes[at..at + 4].copy_from_slice(&2u32.to_le_bytes());
        assert_error(&bytes, &[&format!("byte {at}"), "array dimension 2"]);

        // DAQmx raw data index.
        let mut bytes = one_channel(2);
        bytes[44..48].copy_from_slice(&INDEX_DAQMX_FORMAT_CHANGING.to_le_bytes());
        assert_error(&bytes, &["byte 44", "DAQmx", "not supported"]);
        let mut bytes = one_channel(2);
        bytes[48..52].copy_from_slice(&0xFFFF_FFFFu32.to_le_bytes());
        assert_error(&bytes, &["byte 48", "DAQmx"]);
    }

    #[test]
    fn inconsistent_structure_is_an_error() {
        // Raw data that is not a whole number of chunks.
        let mut meta = Vec::new();
        put_u32(&mut meta, 1);
        f64_channel(&mut meta, "g", "c", 2);
        assert_error(
            &segment(FULL, &meta, &[0; 24]),
            &["24 bytes", "16-byte chunks"],
        );

        // "Same as before" for an object never seen.
        let mut meta = Vec::new();
        put_u32(&mut meta, 1);
        put_str(&mut meta, "/'g'/'c'").unwrap();
        put_u32(&mut meta, INDEX_SAME_AS_PREVIOUS);
        put_u32(&mut meta, 0);
        assert_error(&segment(FULL, &meta, &[]), &["byte 44", "same as before"]);

        // Raw data without an object list.
        assert_error(
            &segment(TOC_RAW_DATA, &[], &[0; 8]),
            &["no channel has data"],
        );
        // Raw data while the ToC says there is none.
        let mut bytes = one_channel(1);
        bytes[4] &= !(TOC_RAW_DATA as u8);
        assert_error(&bytes, &["lacks kTocRawData"]);

        // A group with raw data; a path of three names.
        let mut meta = Vec::new();
        put_u32(&mut meta, 1);
        put_str(&mut meta, "/'g'").unwrap();
        index(&mut meta, 10, 1);
        put_u32(&mut meta, 0);
        assert_error(&segment(FULL, &meta, &[0; 8]), &["`/'g'` has raw data"]);
        let mut meta = Vec::new();
        put_u32(&mut meta, 1);
        f64_channel(&mut meta, "g", "c'/'d", 1);
        assert_error(&segment(FULL, &meta, &[0; 8]), &["byte 32", "is not `/`"]);

        // A channel changing its type.
        let mut bytes = one_channel(1);
        let mut meta = Vec::new();
        put_u32(&mut meta, 1);
        put_str(&mut meta, "/'g'/'c'").unwrap();
        index(&mut meta, 3, 2);
        put_u32(&mut meta, 0);
        bytes.extend(segment(TOC_META_DATA | TOC_RAW_DATA, &meta, &[0; 8]));
        assert_error(&bytes, &["segment 1", "from f64 to i32"]);

        // Interleaved channels of different lengths.
        let mut meta = Vec::new();
        put_u32(&mut meta, 2);
        f64_channel(&mut meta, "g", "a", 1);
        f64_channel(&mut meta, "g", "b", 2);
        let toc = FULL | TOC_INTERLEAVED_DATA;
        assert_error(
            &segment(toc, &meta, &[0; 24]),
            &["as many values", "`/'g'/'a'` has 1"],
        );
    }

    /// Every fixture cut at every length: never a panic; once the first
    /// segment's metadata is complete, always a recording whose channels
    /// are prefixes of the whole file's (no value invented), before that
    /// always an error.
    #[test]
    fn truncation_anywhere_keeps_a_prefix_or_fails_cleanly() {
        for name in fixture_names() {
            let bytes = fixture_bytes(&name);
            let full = read_bytes(&bytes, Some(1.0)).unwrap();
            let big = bytes[4] & TOC_BIG_ENDIAN as u8 != 0;
            let raw_offset: [u8; 8] = bytes[20..28].try_into().unwrap();
            let raw_offset = if big {
                u64::from_be_bytes(raw_offset)
            } else {
                u64::from_le_bytes(raw_offset)
            };
            let first_data = (LEAD_IN_LEN + raw_offset) as usize;
            for cut in 0..bytes.len() {
                match read_bytes(&bytes[..cut], Some(1.0)) {
                    Ok(rec) => {
                        assert!(cut >= first_data, "{name} cut at {cut}: read {rec:?}");
                        assert!(rec.segments <= full.segments);
                        for ch in &rec.channels {
                            let whole = values_of(&full, &ch.name);
                            let n = ch.values.len();
                            assert!(n <= whole.len(), "{name} cut at {cut}: {}", ch.name);
                            let same = ch
                                .values
                                .iter()
                                .zip(whole)
                                .all(|(a, b)| a.to_bits() == b.to_bits());
                            assert!(same, "{name} cut at {cut}: {} is no prefix", ch.name);
                        }
                    }
                    Err(e) => {
                        assert!(cut < first_data, "{name} cut at {cut}: {e}");
                        assert!(e.to_string().starts_with("memory.tdms: "));
                    }
                }
            }
        }
    }

    /// xorshift64: deterministic pseudo-random numbers without a dependency.
    struct XorShift(u64);

    impl XorShift {
        fn next(&mut self) -> u64 {
            let mut x = self.0;
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            self.0 = x;
            x
        }
    }

    #[test]
    fn random_corruption_never_panics() {
        let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
        let mut errors = 0;
        let mut total = 0;
        for name in fixture_names() {
            let bytes = fixture_bytes(&name);
            for _ in 0..300 {
                let mut bad = bytes.clone();
                for _ in 0..1 + rng.next() % 3 {
                    let at = (rng.next() % bad.len() as u64) as usize;
                    // Half the time a random byte, else one bit flipped:
                    // flips keep lengths plausible and reach deeper.
                    bad[at] = if rng.next() % 2 == 0 {
                        rng.next() as u8
                    } else {
                        bad[at] ^ (1 << (rng.next() % 8))
                    };
                }
                total += 1;
                if let Err(e) = read_bytes(&bad, Some(1.0)) {
                    assert!(e.to_string().starts_with("memory.tdms: "));
                    errors += 1;
                }
            }
        }
        // Most corruptions are caught, some hit values and read fine.
        assert!(errors > total / 4 && errors < total, "{errors} of {total}");
    }

    // --- Pieces ---

    #[test]
    fn timestamps_become_utc_dates() {
        // Unix times from Python's datetime, shifted by the 2 082 844 800 s
        // between 1904 and 1970.
        let shift = 2_082_844_800;
        assert_eq!(timestamp_text(shift, 0), "1970-01-01T00:00:00Z");
        assert_eq!(
            timestamp_text(shift + 951_782_400, 0),
            "2000-02-29T00:00:00Z"
        );
        assert_eq!(
            timestamp_text(shift + 4_107_628_799, 0),
            "2100-03-01T23:59:59Z"
        );
        assert_eq!(
            timestamp_text(shift - 11_670_912_000, 0),
            "1600-03-01T00:00:00Z"
        );
        assert_eq!(
            timestamp_text(0, u64::MAX),
            "1904-01-01T00:00:00.999999999Z"
        );
        assert_eq!(
            timestamp_text(-86_400, 1 << 63),
            "1903-12-31T00:00:00.500000000Z"
        );
        // Extremes do not overflow.
        assert!(timestamp_text(i64::MIN, 0).ends_with('Z'));
        assert!(timestamp_text(i64::MAX, u64::MAX).ends_with('Z'));
    }

    #[test]
    fn object_paths_split_with_quote_escaping() {
        assert_eq!(parse_path("/"), Some(Kind::File));
        assert_eq!(
            parse_path("/'Dr. T''s Events'"),
            Some(Kind::Group("Dr. T's Events".into()))
        );
        assert_eq!(
            parse_path("/'Dr. T''s Events'/'Time'"),
            Some(Kind::Channel("Dr. T's Events".into(), "Time".into()))
        );
        assert_eq!(
            parse_path("/''/''''"),
            Some(Kind::Channel("".into(), "'".into()))
        );
        for bad in ["", "//", "/'a", "/'a'b", "/a", "/'a'/'b'/'c'", "'a'"] {
            assert_eq!(parse_path(bad), None, "{bad}");
        }
    }
}
