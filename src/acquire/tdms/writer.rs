//! Writing a recording as a TDMS file.

use std::io::{self, Write};

use super::{
    BLOCK, INCOMPLETE_KEY, INDEX_NO_DATA, LEAD_IN_LEN, SKIPPED_CHANNELS_KEY, TAG, TOC_META_DATA,
    TOC_NEW_OBJ_LIST, TOC_RAW_DATA,
};
use crate::acquire::recording::Recording;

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
///
/// [`read_tdms`]: super::read_tdms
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

pub(super) fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

pub(super) fn put_str(out: &mut Vec<u8>, s: &str) -> io::Result<()> {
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

pub(super) fn put_f64_property(out: &mut Vec<u8>, name: &str, value: f64) -> io::Result<()> {
    put_str(out, name)?;
    put_u32(out, 10); // tdsTypeDoubleFloat
    out.extend_from_slice(&value.to_le_bytes());
    Ok(())
}
