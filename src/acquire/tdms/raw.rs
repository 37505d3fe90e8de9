//! Raw data: chunks of contiguous or interleaved values, either
//! endianness.

use std::io::{Read, Seek};

use super::reader::Reader;
use super::types::{DataType, RawIndex};
use super::{BLOCK, TOC_INTERLEAVED_DATA, TOC_RAW_DATA};
use crate::acquire::recording::AcquireError;

impl<R: Read + Seek> Reader<'_, '_, R> {
    /// Reads the raw data in `[start, end)` by the current object list.
    /// `cut`: the segment is the interrupted last one, so the data may end
    /// inside a chunk.
    pub(super) fn raw_data(
        &mut self,
        toc: u32,
        start: u64,
        end: u64,
        cut: bool,
    ) -> Result<(), AcquireError> {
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
}
