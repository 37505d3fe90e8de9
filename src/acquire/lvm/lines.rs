//! The lines of the input, one at a time through one reused buffer.

use std::io::{self, BufRead, Read};
use std::path::Path;

use super::{MAX_FIRST_LINE, MAX_LINE, PROGRESS_STEP};
use crate::acquire::recording::{AcquireError, Progress};

/// The lines of the input, one at a time through one reused buffer.
pub(super) struct Lines<'a, R> {
    reader: R,
    buf: Vec<u8>,
    /// `\n` (also for `\r\n`) or `\r`, found on the first line.
    terminator: u8,
    /// 1-based number of the line last returned (0 before the first).
    pub(super) number: usize,
    consumed: u64,
    next_report: u64,
    progress: Option<Progress<'a>>,
}

impl<'a, R: BufRead> Lines<'a, R> {
    pub(super) fn new(reader: R, progress: Option<Progress<'a>>) -> Self {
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
    pub(super) fn first(&mut self, path: &Path) -> Result<Option<&[u8]>, AcquireError> {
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
    pub(super) fn next(&mut self, path: &Path) -> Result<Option<(usize, &[u8])>, AcquireError> {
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

    pub(super) fn report_end(&mut self) {
        if let Some(progress) = self.progress.as_mut() {
            progress(self.consumed);
        }
    }
}
