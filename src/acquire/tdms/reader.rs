//! The reader: segment after segment, from the lead-in, and the
//! recording built from what was read.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Display;
use std::io::{self, BufReader, Read, Seek};
use std::path::Path;

use super::types::{DataType, Kind, Object, Outcome, Property, RawIndex};
use super::{
    show, BLOCK, INCOMPLETE_KEY, LEAD_IN_LEN, PROGRESS_STEP, SKIPPED_CHANNELS_KEY, TAG,
    TOC_BIG_ENDIAN, TOC_DAQMX_RAW_DATA, TOC_META_DATA, UNFINISHED,
};
use crate::acquire::recording::{AcquireError, Channel, Progress, Recording, SourceFormat};

/// The reader's position in the file and everything learnt so far.
pub(super) struct Reader<'p, 'g, R> {
    input: BufReader<R>,
    path: &'p Path,
    len: u64,
    /// Byte offset of `input`.
    pub(super) pos: u64,
    reported: u64,
    progress: Option<Progress<'g>>,
    /// Index of the segment being read, for error messages.
    segment: usize,
    /// Endianness of the segment being read.
    pub(super) big: bool,
    /// Where the current segment's metadata ends (its raw data starts).
    pub(super) meta_end: u64,
    pub(super) objects: Vec<Object>,
    pub(super) by_path: HashMap<String, usize>,
    /// The current object list: object and its index in this segment, if it
    /// has data in it.
    pub(super) list: Vec<(usize, Option<RawIndex>)>,
    /// Position of each object in `list`.
    pub(super) in_list: HashMap<usize, usize>,
    pub(super) buf: Vec<u8>,
}

pub(super) fn read_stream<R: Read + Seek>(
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
    pub(super) fn err(&self, at: u64, message: impl Display) -> AcquireError {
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
    pub(super) fn read(&mut self, buf: &mut [u8]) -> Result<(), AcquireError> {
        self.input.read_exact(buf).map_err(|e| self.io_err(e))?;
        self.advanced(buf.len() as u64);
        Ok(())
    }

    pub(super) fn seek_to(&mut self, at: u64) -> Result<(), AcquireError> {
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

    pub(super) fn u32_of(&self, b: &[u8]) -> u32 {
        let a = [b[0], b[1], b[2], b[3]];
        if self.big {
            u32::from_be_bytes(a)
        } else {
            u32::from_le_bytes(a)
        }
    }

    pub(super) fn u64_of(&self, b: &[u8]) -> u64 {
        let mut a = [0u8; 8];
        a.copy_from_slice(&b[..8]);
        if self.big {
            u64::from_be_bytes(a)
        } else {
            u64::from_le_bytes(a)
        }
    }

    // --- Result ---

    fn finish(
        self,
        segments: usize,
        incomplete: Option<String>,
        fallback_dt_s: Option<f64>,
    ) -> Result<Recording, AcquireError> {
        let path = self.path;
        let channels = channels_in_order(&self.objects);
        let (numeric, skipped) = numeric_channels(&channels);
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
            out.push(channel_of(path, o, name, fallback_dt_s)?);
        }
        let mut metadata = metadata_of(&self.objects);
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
            origin: crate::acquire::Origin::Samples,
        })
    }
}

/// The channel objects, (object, group, channel), with their groups in
/// npTDMS's order: those with a group object first.
fn channels_in_order(objects: &[Object]) -> Vec<(&Object, &str, &str)> {
    let mut rank: HashMap<&str, usize> = HashMap::new();
    for o in objects {
        if let Kind::Group(g) = &o.kind {
            let next = rank.len();
            rank.entry(g).or_insert(next);
        }
    }
    for o in objects {
        if let Kind::Channel(g, _) = &o.kind {
            let next = rank.len();
            rank.entry(g).or_insert(next);
        }
    }
    let mut channels: Vec<(&Object, &str, &str)> = objects
        .iter()
        .filter_map(|o| match &o.kind {
            Kind::Channel(g, c) => Some((o, g.as_str(), c.as_str())),
            _ => None,
        })
        .collect();
    channels.sort_by_key(|&(_, g, _)| rank[g]);
    channels
}

/// The numeric channels, and the others as `group/channel (why)`.
fn numeric_channels<'o>(
    channels: &[(&'o Object, &'o str, &'o str)],
) -> (Vec<(&'o Object, &'o str, &'o str)>, Vec<String>) {
    let mut skipped = Vec::new();
    let mut numeric = Vec::new();
    for &(o, g, c) in channels {
        match o.data_type {
            Some(DataType::Num(_)) => numeric.push((o, g, c)),
            Some(ty) => skipped.push(format!("{g}/{c} ({})", ty.name())),
            None => skipped.push(format!("{g}/{c} (no data)")),
        }
    }
    (numeric, skipped)
}

/// The numeric channel object `o` as the channel `name`, on the time grid
/// of its `wf_increment` (or `fallback_dt_s`) and `wf_start_offset`.
fn channel_of(
    path: &Path,
    o: &Object,
    name: String,
    fallback_dt_s: Option<f64>,
) -> Result<Channel, AcquireError> {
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
    Ok(Channel {
        name,
        unit,
        t0_s,
        dt_s,
        values: o.values.clone(),
    })
}

/// The file's and the groups' properties (a group's as `group/key`).
fn metadata_of(objects: &[Object]) -> BTreeMap<String, String> {
    let mut metadata = BTreeMap::new();
    for o in objects {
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
    metadata
}
