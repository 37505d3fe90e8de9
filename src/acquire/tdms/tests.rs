//! Tests against npTDMS's readings of the fixtures, of the writer, and of
//! corrupt and hostile input.

use super::*;
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::PathBuf;

use super::writer::{put_f64_property, put_str, put_u32};
use crate::acquire::recording::{Channel, SourceFormat};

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
        origin: crate::acquire::Origin::Samples,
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
    let path = std::env::temp_dir().join(format!("frictionlab-tdms-{}.tdms", std::process::id()));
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
