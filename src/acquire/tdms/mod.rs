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
//!
//! [`Channel`]: super::Channel

use std::fs::File;
use std::io;
use std::path::Path;

use super::recording::{AcquireError, Progress, Recording};

mod metadata;
mod raw;
mod reader;
#[cfg(test)]
mod tests;
mod types;
mod writer;

use reader::read_stream;

pub use writer::write_tdms;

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
