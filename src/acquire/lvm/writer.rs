//! Writing a recording as a standard LVM 2 file.

use std::io::{self, BufWriter, Write};

use crate::acquire::recording::Recording;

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
///
/// [`read_lvm`]: super::read_lvm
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    use crate::acquire::recording::{Channel, SourceFormat};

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
            origin: crate::acquire::Origin::Samples,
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
}
