//! MATLAB `.mat` recordings of level 5 (what `save(..., '-v7')` and
//! `scipy.io.savemat` write, compressed or not): every numeric variable is
//! a channel, as a CSV file's columns are.
//!
//! - A vector (1×N or N×1) is a channel named after the variable; an N×k
//!   matrix (N samples in its longer dimension, k ≤ 16) gives the channels
//!   `NAME_1` … `NAME_k`.
//! - Time: the variable `options.time_column`, else the first whose name
//!   says it is one (`t`, `time`, `t_s`, `time_ms`, … as for tables), else
//!   samples at `options.sample_rate_hz`. It must increase uniformly.
//! - Scalars go to the metadata (`fs = 1000`, say); variables that are
//!   neither (complex, text, cells, structures, other lengths) are listed
//!   there as `skipped`.
//!
//! The format (MathWorks, "MAT-File Format", level 5) is read here: the two
//! pure-Rust crates tried could not read files SciPy writes (`matfile` 0.5
//! fails on the 4-byte "small data element" of an int32 scalar, `matrw`
//! 0.1 on SciPy's header). Compressed variables are inflated with `flate2`.
//! MATLAB 7.3 files are HDF5 files: they are refused with how to save a
//! level-5 file instead.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

use super::recording::{AcquireError, Channel, Origin, Recording, SourceFormat};
use super::tabular::{time_column_scale, time_spacing};
use super::ReadOptions;

/// Most columns of a matrix read as channels.
const MAX_COLUMNS: usize = 16;

/// Data types of the format's data elements.
const MI_INT8: u32 = 1;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;

/// One variable of the file, as read.
struct Variable {
    name: String,
    dims: Vec<usize>,
    /// The real part as f64; `None` for a class that is not numeric.
    real: Option<Vec<f64>>,
    complex: bool,
}

/// The data elements of `bytes` from `at` on, little- or big-endian.
struct Elements<'a> {
    bytes: &'a [u8],
    at: usize,
    big: bool,
}

/// A 32-bit word of `b` (at least four bytes).
fn word(b: &[u8], big: bool) -> u32 {
    let b: [u8; 4] = b.get(..4).and_then(|b| b.try_into().ok()).unwrap_or([0; 4]);
    if big {
        u32::from_be_bytes(b)
    } else {
        u32::from_le_bytes(b)
    }
}

/// What is wrong with a level-5 file's elements or variables.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
enum MatFault {
    #[error("byte {at}: a data element's tag is cut short")]
    TagCut { at: usize },
    #[error("byte {at}: a small data element of {n} bytes")]
    SmallElement { at: usize, n: usize },
    #[error("byte {at}: a data element of {n} bytes runs past the end ({len} bytes)")]
    PastEnd { at: usize, n: usize, len: usize },
    #[error("{what}: {fault}")]
    InPart {
        what: &'static str,
        fault: Box<MatFault>,
    },
    #[error("an array ends before its {what}")]
    Ends { what: &'static str },
    #[error("an array's {0}")]
    Shape(&'static str),
    #[error("`{name}`: {fault}")]
    InVariable { name: String, fault: Box<MatFault> },
    #[error("`{name}`: its data are of an unknown type {kind}")]
    UnknownType { name: String, kind: u32 },
    #[error("`{name}`: {count} values for dimensions {dims:?}")]
    Count {
        name: String,
        count: usize,
        dims: Vec<usize>,
    },
}

/// An element: its type, its data and the offset of its tag.
type Element<'a> = (u32, &'a [u8], usize);

impl<'a> Elements<'a> {
    /// The next element, or `None` at the end.
    fn next_element(&mut self) -> Option<Result<Element<'a>, MatFault>> {
        if self.at >= self.bytes.len() {
            return None;
        }
        let start = self.at;
        if start + 8 > self.bytes.len() {
            return Some(Err(MatFault::TagCut { at: start }));
        }
        let kind = word(&self.bytes[start..], self.big);
        if kind >> 16 != 0 {
            // A small data element: type and size in one word, the data in
            // the next four bytes.
            let n = (kind >> 16) as usize;
            if n > 4 {
                return Some(Err(MatFault::SmallElement { at: start, n }));
            }
            self.at = start + 8;
            return Some(Ok((
                kind & 0xffff,
                &self.bytes[start + 4..start + 4 + n],
                start,
            )));
        }
        let n = word(&self.bytes[start + 4..], self.big) as usize;
        let data = start + 8;
        let Some(end) = data.checked_add(n).filter(|&e| e <= self.bytes.len()) else {
            return Some(Err(MatFault::PastEnd {
                at: start,
                n,
                len: self.bytes.len(),
            }));
        };
        // Elements are padded to 8 bytes; compressed ones are not.
        self.at = if kind == MI_COMPRESSED {
            end
        } else {
            (end + 7) & !7
        };
        Some(Ok((kind, &self.bytes[data..end], start)))
    }
}

/// The numbers of an element of type `kind` as f64.
fn numbers(kind: u32, data: &[u8], big: bool) -> Option<Vec<f64>> {
    macro_rules! conv {
        ($t:ty, $w:expr) => {
            data.chunks_exact($w)
                .map(|c| {
                    let b: [u8; $w] = c.try_into().unwrap_or([0; $w]);
                    (if big {
                        <$t>::from_be_bytes(b)
                    } else {
                        <$t>::from_le_bytes(b)
                    }) as f64
                })
                .collect()
        };
    }
    Some(match kind {
        1 => conv!(i8, 1),
        2 => conv!(u8, 1),
        3 => conv!(i16, 2),
        4 => conv!(u16, 2),
        5 => conv!(i32, 4),
        6 => conv!(u32, 4),
        7 => conv!(f32, 4),
        9 => conv!(f64, 8),
        12 => conv!(i64, 8),
        13 => conv!(u64, 8),
        _ => return None,
    })
}

/// The variable of one `miMATRIX` element's contents.
fn variable(contents: &[u8], big: bool) -> Result<Variable, MatFault> {
    let mut e = Elements {
        bytes: contents,
        at: 0,
        big,
    };
    let mut part = |what: &'static str| -> Result<(u32, &[u8]), MatFault> {
        match e.next_element() {
            Some(Ok((kind, data, _))) => Ok((kind, data)),
            Some(Err(fault)) => Err(MatFault::InPart {
                what,
                fault: Box::new(fault),
            }),
            None => Err(MatFault::Ends { what }),
        }
    };
    let (kind, flags) = part("array flags")?;
    if kind != MI_UINT32 || flags.len() < 8 {
        return Err(MatFault::Shape("flags are not two 32-bit words"));
    }
    let flags = word(flags, big);
    let class = flags & 0xff;
    let complex = flags & 0x0800 != 0;
    let (kind, dims) = part("dimensions")?;
    if kind != MI_INT32 {
        return Err(MatFault::Shape("dimensions are not 32-bit integers"));
    }
    let dims: Vec<usize> = dims
        .chunks_exact(4)
        .map(|c| word(c, big).min(i32::MAX as u32) as usize)
        .collect();
    let (kind, name) = part("name")?;
    if kind != MI_INT8 {
        return Err(MatFault::Shape("name is not 8-bit text"));
    }
    let name = String::from_utf8_lossy(name).into_owned();
    // Numeric classes: double (6) … uint64 (15).
    let real = if (6..=15).contains(&class) {
        let (kind, data) = part("real part").map_err(|fault| MatFault::InVariable {
            name: name.clone(),
            fault: Box::new(fault),
        })?;
        let values = numbers(kind, data, big).ok_or_else(|| MatFault::UnknownType {
            name: name.clone(),
            kind,
        })?;
        let count: usize = dims.iter().product();
        if values.len() != count {
            return Err(MatFault::Count {
                name,
                count: values.len(),
                dims,
            });
        }
        Some(values)
    } else {
        None
    };
    Ok(Variable {
        name,
        dims,
        real,
        complex,
    })
}

/// Every variable of a level-5 file (its data after the 128-byte header).
fn variables(path: &Path, bytes: &[u8], big: bool) -> Result<Vec<Variable>, AcquireError> {
    let mut out = Vec::new();
    let mut e = Elements {
        bytes,
        at: 128,
        big,
    };
    while let Some(element) = e.next_element() {
        let (kind, data, at) = element.map_err(|m| AcquireError::file(path, m.to_string()))?;
        let fail = |m: MatFault| AcquireError::file(path, format!("byte {at}: {m}"));
        match kind {
            MI_MATRIX => out.push(variable(data, big).map_err(fail)?),
            MI_COMPRESSED => {
                let mut inflated = Vec::new();
                flate2::read::ZlibDecoder::new(data)
                    .read_to_end(&mut inflated)
                    .map_err(|x| {
                        AcquireError::file(
                            path,
                            format!("byte {at}: a compressed variable does not inflate: {x}"),
                        )
                    })?;
                let mut inner = Elements {
                    bytes: &inflated,
                    at: 0,
                    big,
                };
                while let Some(element) = inner.next_element() {
                    let (kind, data, _) = element.map_err(&fail)?;
                    if kind == MI_MATRIX {
                        out.push(variable(data, big).map_err(&fail)?);
                    }
                }
            }
            _ => {}
        }
    }
    Ok(out)
}

/// Whether the level-5 file `bytes` is big-endian, from its header's
/// endian indicator; refuses a MATLAB 7.3 (HDF5) file and a file that is
/// not a `.mat` file.
fn big_endian(path: &Path, bytes: &[u8]) -> Result<bool, AcquireError> {
    let header = String::from_utf8_lossy(&bytes[..bytes.len().min(116)]).into_owned();
    if header.starts_with("MATLAB 7.3 MAT-file") {
        return Err(AcquireError::file(
            path,
            "a MATLAB 7.3 (HDF5) .mat file, which frictionlab does not read; save it as a \
             level-5 file (`save(FILE, VARIABLES..., '-v7')`) or as CSV",
        ));
    }
    if !header.starts_with("MATLAB 5.0 MAT-file") {
        return Err(AcquireError::file(
            path,
            "not a MATLAB .mat file (its header does not start with `MATLAB 5.0 MAT-file`)",
        ));
    }
    match bytes.get(126..128) {
        Some(b"IM") => Ok(false),
        Some(b"MI") => Ok(true),
        _ => Err(AcquireError::file(
            path,
            "not a readable level-5 .mat file: no endian indicator (`IM` or `MI`) at byte 126",
        )),
    }
}

/// A file's variables by what they are to a recording.
struct Contents {
    /// The scalars, as text.
    metadata: BTreeMap<String, String>,
    /// What is neither a scalar nor a series, and why.
    skipped: Vec<String>,
    /// (name, values) of every vector, and of every column of a matrix.
    series: Vec<(String, Vec<f64>)>,
}

impl Contents {
    /// Sorts the variables into scalars, series and the skipped.
    fn of(variables: Vec<Variable>) -> Contents {
        let mut metadata = BTreeMap::new();
        let mut skipped = Vec::new();
        let mut series: Vec<(String, Vec<f64>)> = Vec::new();
        for a in variables {
            let size = &a.dims;
            let Some(values) = a.real.filter(|_| !a.complex) else {
                let why = if a.complex { "complex" } else { "not numeric" };
                skipped.push(format!("{} ({why})", a.name));
                continue;
            };
            let count: usize = size.iter().product();
            let long = size.iter().copied().max().unwrap_or(0);
            if count == 1 {
                metadata.insert(a.name.clone(), values[0].to_string());
            } else if size.len() == 2 && count == long {
                series.push((a.name.clone(), values));
            } else if size.len() == 2 && count > 0 && size[0].min(size[1]) <= MAX_COLUMNS {
                // Column-major: an N×k matrix's column j is values[j·N..(j+1)·N];
                // a k×N one's row j is every k-th value from j.
                let (rows, cols) = (size[0], size[1]);
                for j in 0..rows.min(cols) {
                    let column: Vec<f64> = if rows >= cols {
                        values[j * rows..(j + 1) * rows].to_vec()
                    } else {
                        (0..cols).map(|c| values[c * rows + j]).collect()
                    };
                    series.push((format!("{}_{}", a.name, j + 1), column));
                }
            } else {
                skipped.push(format!("{} ({size:?})", a.name));
            }
        }
        Contents {
            metadata,
            skipped,
            series,
        }
    }

    /// The series' names, quoted and listed for a message.
    fn listed(&self) -> String {
        self.series
            .iter()
            .map(|(n, _)| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The time variable: the one the options name, none when they give
    /// the sample rate, else the first series whose name says time.
    fn time_name(
        &self,
        path: &Path,
        options: &ReadOptions,
    ) -> Result<Option<String>, AcquireError> {
        let names: Vec<&str> = self.series.iter().map(|(n, _)| n.as_str()).collect();
        Ok(match &options.time_column {
            Some(name) if !names.contains(&name.as_str()) => {
                return Err(AcquireError::MissingChannel {
                    path: path.to_path_buf(),
                    name: name.clone(),
                    available: self.listed(),
                })
            }
            Some(name) => Some(name.clone()),
            None if options.sample_rate_hz.is_some() => None,
            None => names
                .iter()
                .find(|n| time_column_scale(n).is_some())
                .map(|n| n.to_string()),
        })
    }

    /// The sample grid (t0, dt), s: the time variable's, or the options'
    /// sample rate from t = 0.
    fn grid(
        &self,
        path: &Path,
        options: &ReadOptions,
        time_name: Option<&String>,
    ) -> Result<(f64, f64), AcquireError> {
        Ok(match time_name {
            Some(name) => {
                let scale = time_column_scale(name).unwrap_or(1.0);
                let t: Vec<f64> = self
                    .series
                    .iter()
                    .find(|(n, _)| n == name)
                    .map(|(_, v)| v.iter().map(|x| x * scale).collect())
                    .unwrap_or_default();
                time_spacing(&t).map_err(|(i, m)| match i {
                    Some(i) => AcquireError::file(
                        path,
                        format!("variable `{name}`, sample {}: {m}", i + 1),
                    ),
                    None => AcquireError::file(path, format!("variable `{name}`: {m}")),
                })?
            }
            None => match options.sample_rate_hz {
                Some(fs) => (0.0, 1.0 / fs),
                None => {
                    return Err(AcquireError::file(
                        path,
                        format!(
                            "no time variable (`t`, `time`, `t_s`, …) among its variables {}; name the \
                             time variable (time_column) or give the sample rate (sample_rate_hz)",
                            self.listed()
                        ),
                    ))
                }
            },
        })
    }

    /// The channels: every series but the time of the time variable's
    /// length (or the longest series' without one) on the grid
    /// `(t0_s, dt_s)`; the series of another length are skipped.
    fn channels(
        &mut self,
        time_name: Option<&String>,
        (t0_s, dt_s): (f64, f64),
    ) -> (Vec<Channel>, usize) {
        let length = match time_name {
            Some(name) => self
                .series
                .iter()
                .find(|(n, _)| n == name)
                .map_or(0, |(_, v)| v.len()),
            None => self.series.iter().map(|(_, v)| v.len()).max().unwrap_or(0),
        };
        let mut channels = Vec::new();
        for (name, values) in std::mem::take(&mut self.series) {
            if Some(&name) == time_name {
                continue;
            }
            if values.len() != length {
                self.skipped
                    .push(format!("{name} ({} samples, not {length})", values.len()));
                continue;
            }
            channels.push(Channel {
                name,
                unit: None,
                t0_s,
                dt_s,
                values,
            });
        }
        (channels, length)
    }
}

/// Reads a level-5 `.mat` recording.
///
/// # Errors
/// [`AcquireError`] naming the file and the variable at fault.
pub fn read_mat(path: &Path, options: &ReadOptions) -> Result<Recording, AcquireError> {
    let bytes =
        std::fs::read(path).map_err(|e| AcquireError::file(path, format!("cannot read: {e}")))?;
    let big = big_endian(path, &bytes)?;
    let mut contents = Contents::of(variables(path, &bytes, big)?);
    if contents.series.is_empty() {
        return Err(AcquireError::file(
            path,
            format!(
                "no numeric vector among its variables (scalars: {}; skipped: {})",
                contents
                    .metadata
                    .keys()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", "),
                contents.skipped.join(", ")
            ),
        ));
    }
    let time_name = contents.time_name(path, options)?;
    let grid = contents.grid(path, options, time_name.as_ref())?;
    let (channels, length) = contents.channels(time_name.as_ref(), grid);
    let Contents {
        mut metadata,
        skipped,
        ..
    } = contents;
    if channels.is_empty() {
        return Err(AcquireError::file(
            path,
            format!(
                "no channel of {length} samples besides the time (skipped: {})",
                skipped.join(", ")
            ),
        ));
    }
    if let Some(t) = &time_name {
        metadata.insert("time_column".to_string(), t.clone());
    }
    if !skipped.is_empty() {
        metadata.insert("skipped".to_string(), skipped.join(", "));
    }
    Ok(Recording {
        source: path.to_path_buf(),
        format: SourceFormat::Mat,
        segments: 1,
        metadata,
        channels,
        origin: Origin::Samples,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn fixture(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("fixtures/mat")
            .join(name)
    }

    /// `expected.csv`: t, x, force as SciPy wrote them.
    fn expected() -> Vec<[f64; 3]> {
        std::fs::read_to_string(fixture("expected.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
                [v[0], v[1], v[2]]
            })
            .collect()
    }

    #[test]
    fn variables_are_channels_on_the_time_variable() {
        let want = expected();
        for name in ["recording.mat", "recording_compressed.mat"] {
            let rec = crate::acquire::read(&fixture(name), &ReadOptions::default(), None).unwrap();
            assert_eq!(rec.format, SourceFormat::Mat);
            let names: Vec<&str> = rec.channels.iter().map(|c| c.name.as_str()).collect();
            for n in ["x", "force", "volts_1", "volts_2"] {
                assert!(names.contains(&n), "{name}: {n} missing from {names:?}");
            }
            let x = rec.channel("x").unwrap();
            let force = rec.channel("force").unwrap();
            assert_eq!(x.len(), 500);
            assert_eq!(x.t0_s, 0.25);
            assert!((x.dt_s - 1.0 / 2000.0).abs() < 1e-15);
            for (i, w) in want.iter().enumerate() {
                // Doubles stored as doubles: read back bit for bit.
                assert_eq!(x.values[i], w[1]);
                assert_eq!(force.values[i], w[2]);
                assert_eq!(rec.channel("volts_1").unwrap().values[i], w[1] * 100.0);
            }
            assert_eq!(rec.metadata["fs"], "2000");
            assert_eq!(rec.metadata["label_count"], "3");
            assert!(rec.metadata["skipped"].contains("z (complex)"));
            assert_eq!(rec.metadata["time_column"], "t");
        }
    }

    #[test]
    fn without_a_time_variable_the_rate_is_asked_for() {
        let e = read_mat(&fixture("no_time.mat"), &ReadOptions::default()).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("sample_rate_hz") && m.contains("`x`") && m.contains("`force`"),
            "{m}"
        );
        let rec = read_mat(
            &fixture("no_time.mat"),
            &ReadOptions {
                sample_rate_hz: Some(2000.0),
                ..ReadOptions::default()
            },
        )
        .unwrap();
        assert_eq!(rec.channels[0].t0_s, 0.0);
        assert_eq!(rec.channels[0].dt_s, 1.0 / 2000.0);
    }

    #[test]
    fn time_units_and_bad_time_are_read_as_for_tables() {
        let rec = read_mat(&fixture("time_ms.mat"), &ReadOptions::default()).unwrap();
        assert!((rec.channels[0].dt_s - 5e-4).abs() < 1e-12);
        assert!((rec.channels[0].t0_s - 0.25).abs() < 1e-12);
        let m = read_mat(&fixture("time_stalls.mat"), &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            m.contains("variable `t`, sample 101") && m.contains("does not increase"),
            "{m}"
        );
        let m = read_mat(
            &fixture("recording.mat"),
            &ReadOptions {
                time_column: Some("clock".into()),
                ..ReadOptions::default()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(m.contains("no channel `clock`") && m.contains("`t`"), "{m}");
    }

    #[test]
    fn version_7_3_files_are_refused_with_what_to_do() {
        let m = read_mat(&fixture("v73_header.mat"), &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(m.contains("7.3") && m.contains("'-v7'"), "{m}");
        let m = read_mat(&fixture("expected.csv"), &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(m.contains("not a MATLAB .mat file"), "{m}");
    }

    #[test]
    fn a_cut_or_damaged_file_is_an_error_not_a_panic() {
        let whole = std::fs::read(fixture("recording_compressed.mat")).unwrap();
        let dir = std::env::temp_dir().join(format!("frictionlab-mat-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("cut.mat");
        let mut errors = 0;
        for len in (0..whole.len()).step_by(97) {
            std::fs::write(&path, &whole[..len]).unwrap();
            match read_mat(&path, &ReadOptions::default()) {
                Err(e) => {
                    errors += 1;
                    assert!(e.to_string().contains("cut.mat"), "{e}");
                }
                // A cut between two variables leaves a readable file.
                Ok(rec) => assert!(!rec.channels.is_empty()),
            }
        }
        assert!(errors > 0);
        let mut flipped = whole.clone();
        for b in flipped.iter_mut().skip(200).step_by(61) {
            *b ^= 0x5a;
        }
        std::fs::write(&path, &flipped).unwrap();
        assert!(read_mat(&path, &ReadOptions::default()).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
