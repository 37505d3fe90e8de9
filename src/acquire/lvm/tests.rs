//! Tests of the reader and the round trip through the writer.

use super::*;
use std::collections::BTreeMap;
use std::io::{self, Cursor, Read, Write};

use super::number::parse_number;
use crate::acquire::recording::{Channel, SourceFormat};

/// A file of `fixtures/lvm-samples` (real LabVIEW files made by others,
/// MIT: see that folder's README and LICENSE).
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
            0.914018, 0.537321, 0.616905, 0.895449, 0.57446, 0.516099, 1.046658, 0.39407, 0.741586,
            0.680572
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
        [1.833787, 1.522167, 1.682756, 1.629925, 1.750564, 1.707209, 1.52022, 1.89337, 1.717152]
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
        origin: crate::acquire::Origin::Samples,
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
/// of text) generated on the fly, never held as text. Run alone (its
/// memory bound is the process's peak, which other tests would raise):
/// `cargo test --workspace -- --ignored one_hour` (9 s in the test
/// profile; --workspace as in `.ci/run`, so that it reuses that build).
#[test]
#[ignore = "reads 1 GB and bounds the process's peak memory: run alone"]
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
