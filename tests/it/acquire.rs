//! Recordings: the virtual rig, calibration, tare, range checks and the
//! table reader, end to end through the library.

use crate::common::{rig_path, scratch};
use std::path::{Path, PathBuf};

use frictionlab::acquire::calibrate::{calibrate, calibrate_with, Repair};
use frictionlab::acquire::emulate::{emulate, EmulateSpec, EmulatedLaw, SensorModel};
use frictionlab::acquire::{read, ReadOptions};
use frictionlab::model::rig::RigFile;

fn spec(belt: f64, sensor: SensorModel) -> EmulateSpec {
    EmulateSpec {
        rig: RigFile::read(&rig_path()).unwrap(),
        rig_path: rig_path(),
        law: EmulatedLaw::paper(),
        duration_s: 6.0,
        sample_rate_hz: 1000.0,
        settle_s: 0.0,
        rest_s: 0.0,
        seed: 3,
        sensor,
        belt_speed_m_per_s: Some(belt),
        static_spread: 0.0,
    }
}

#[test]
fn calibrated_emulation_sticks_at_exactly_the_belt_speed() {
    // Independent of the simulator's internals: while the block sticks it
    // moves with the belt, so central differences of the calibrated,
    // noise-free displacement equal the belt speed — which checks the
    // sensor gain, the time base and the scales L·ω together.
    for belt in [0.0333, -0.0333] {
        let e = emulate(&spec(belt, SensorModel::ideal())).unwrap();
        let rig = RigFile::read(&rig_path()).unwrap();
        let cal = calibrate(&e.recording, &rig, None).unwrap();
        let x = &cal.x_m;
        let v: Vec<f64> = (1..x.len() - 1)
            .map(|i| (x[i + 1] - x[i - 1]) / (2.0 * cal.dt_s))
            .collect();
        let sticking = v.iter().filter(|&&vi| (vi - belt).abs() < 1e-9).count();
        let fraction = sticking as f64 / v.len() as f64;
        // Samples next to a transition are not counted: at 1 kHz and ~6
        // cycles per second that is about 1 % of the samples.
        assert!(
            (fraction - e.truth.stick_fraction).abs() < 0.03,
            "belt {belt}: {fraction} sticking samples vs stick fraction {}",
            e.truth.stick_fraction
        );
        assert!(fraction > 0.05, "belt {belt}: stick-slip expected");
        assert!(e.truth.events["stick_to_slip"] >= 5);
        let phi = cal.phi_rad.as_ref().unwrap();
        let y = cal.y_m.as_ref().unwrap();
        assert!((y[100] - 0.05 * phi[100]).abs() < 1e-15, "y = r·φ");
    }
}

#[test]
fn noise_is_reproducible_and_has_its_rms() {
    let sensor = SensorModel {
        noise_volts: 2e-3,
        hum_volts: 0.0,
        drift_volts_per_s: 0.0,
        ..SensorModel::default()
    };
    let mut s = spec(0.0333, sensor);
    s.rest_s = 2.0;
    let a = emulate(&s).unwrap();
    let b = emulate(&s).unwrap();
    assert_eq!(a.recording, b.recording, "same seed, same recording");
    s.seed = 4;
    let c = emulate(&s).unwrap();
    assert_ne!(
        a.recording.channels[0].values,
        c.recording.channels[0].values
    );
    // Rest: offset + noise, quantised to 16 bits over ±10 V.
    let laser = &a.recording.channels[0].values[..2000];
    let mean = laser.iter().sum::<f64>() / laser.len() as f64;
    let rms = (laser.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / laser.len() as f64).sqrt();
    // 2000 samples: the rms estimate has a relative standard error of
    // 1/√(2n) = 1.6 %; quantisation (LSB 0.31 mV) adds LSB²/12 in quadrature.
    let lsb: f64 = 20.0 / 65535.0;
    let expected = (4e-6 + lsb * lsb / 12.0).sqrt();
    assert!(
        (rms / expected - 1.0).abs() < 0.08,
        "rms {rms} vs {expected}"
    );
    assert!(
        (mean - 5.0).abs() < 4.0 * expected / (2000f64).sqrt() + lsb,
        "offset {mean}"
    );
    for v in laser {
        let code = (v + 10.0) / lsb;
        assert!(
            (code - code.round()).abs() < 1e-6,
            "{v} is not on an ADC code"
        );
    }
}

#[test]
fn tare_takes_offsets_from_the_rest_period() {
    let mut s = spec(
        0.0333,
        SensorModel {
            hum_volts: 0.0,
            drift_volts_per_s: 0.0,
            ..SensorModel::default()
        },
    );
    s.rest_s = 1.0;
    let e = emulate(&s).unwrap();
    // The lab's rig file has stale offsets: 0.05 V off on the laser,
    // −0.02 V on the Hall sensor.
    let mut stale = RigFile::read(&rig_path()).unwrap();
    stale.channels.displacement.as_mut().unwrap().offset_volts += 0.05;
    stale.channels.angle.as_mut().unwrap().offset_volts -= 0.02;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;

    let untared = calibrate(&e.recording, &stale, None).unwrap();
    assert!((mean(&untared.x_m[..1000]) + 0.05 / 200.0).abs() < 1e-6);
    let tared = calibrate(&e.recording, &stale, Some(1.0)).unwrap();
    // Noise 1 mV / 200 V/m over 1000 samples: the mean is good to ~1.6e−7 m.
    assert!(
        mean(&tared.x_m[..1000]).abs() < 1e-9,
        "tare zeroes the rest period exactly"
    );
    assert!((tared.displacement_offset_volts - 5.0).abs() < 1e-3 / 200f64.sqrt());
    assert!((tared.angle_offset_volts.unwrap() - 2.5).abs() < 1e-3 / 10.0);
    let phi = tared.phi_rad.unwrap();
    assert!(mean(&phi[..1000]).abs() < 1e-9);

    assert!(calibrate(&e.recording, &stale, Some(-1.0))
        .unwrap_err()
        .to_string()
        .contains("tare"));
    assert!(calibrate(&e.recording, &stale, Some(100.0))
        .unwrap_err()
        .to_string()
        .contains("tare"));
}

#[test]
fn readings_outside_the_sensor_range_are_refused_or_repaired_and_counted() {
    let e = emulate(&spec(0.0333, SensorModel::ideal())).unwrap();
    let mut rig = RigFile::read(&rig_path()).unwrap();
    rig.channels.displacement.as_mut().unwrap().range_volts = Some([4.0, 6.0]);
    let laser = &e.recording.channels[0].values;
    let above = laser.iter().filter(|&&v| v > 6.0).count();
    let first = laser.iter().position(|&v| v > 6.0).unwrap();
    assert!(above > 0, "the laser must exceed 6 V in this recording");

    // By default: refused, naming the first reading, its value and the count.
    let refused = calibrate(&e.recording, &rig, None).unwrap_err().to_string();
    assert!(
        refused.contains(&format!("sample {first} of channel `Laser`")),
        "{refused}"
    );
    assert!(
        refused.contains(&format!("{} V", laser[first])),
        "{refused}"
    );
    assert!(
        refused.contains(&format!("{above} readings outside")),
        "{refused}"
    );

    // Clipped: every reading above the range becomes its upper limit.
    let clipped = calibrate_with(&e.recording, &rig, None, Repair::Clip).unwrap();
    assert_eq!(clipped.out_of_range.len(), 1);
    let r = &clipped.out_of_range[0];
    assert_eq!((r.channel, r.below, r.above), ("displacement", 0, above));
    assert_eq!(r.first_time_s, first as f64 * 1e-3);
    let gain = rig.channels.displacement.as_ref().unwrap().volts_per_unit;
    let offset = rig.channels.displacement.as_ref().unwrap().offset_volts;
    assert_eq!(clipped.x_m[first], (6.0 - offset) / gain);
    assert!(r.to_string().contains("clipped"), "{r}");

    // Interpolated: a reading outside lies on the line between the nearest
    // readings inside, on either side.
    let dropped = calibrate_with(&e.recording, &rig, None, Repair::DropOutliers).unwrap();
    let before = first - 1;
    let after = first + laser[first..].iter().position(|&v| v <= 6.0).unwrap();
    let w = 1.0 / (after - before) as f64;
    let expected = laser[before] + w * (laser[after] - laser[before]);
    assert!(((dropped.x_m[first] * gain + offset) - expected).abs() < 1e-12);
    assert_eq!(dropped.out_of_range[0].above, above);
}

#[test]
fn a_corrupt_sample_in_a_text_recording_is_named_by_line_and_column() {
    // One reading of 1e308 V in the shipped recording's laser column.
    let dir = scratch("corrupt");
    let text = std::fs::read_to_string("recordings/belt_positive.lvm").unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let line = 1000; // 1-based
    lines[line - 1] = "\t1e308\t2.5".into();
    let path = dir.join("corrupt.lvm");
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let rec = read(&path, &ReadOptions::default(), None).unwrap();
    let rig = RigFile::read(&rig_path()).unwrap();
    let e = calibrate(&rec, &rig, None).unwrap_err().to_string();
    assert!(e.contains(&format!("line {line}, column 2")), "{e}");
    assert!(e.contains("1e308 V"), "{e}");
    assert!(e.contains("range_volts [0, 10]"), "{e}");
}

#[test]
fn bad_emulation_settings_name_the_field() {
    type Change = fn(&mut EmulateSpec);
    let cases: Vec<(Change, &str)> = vec![
        (|s| s.sample_rate_hz = -1000.0, "sample_rate_hz"),
        (|s| s.duration_s = f64::NAN, "duration_s"),
        (|s| s.sensor.adc_bits = Some(40), "adc_bits"),
        (
            |s| s.sensor.adc_range_volts = [5.0, -5.0],
            "adc_range_volts",
        ),
        (|s| s.sensor.noise_volts = -1.0, "noise_volts"),
        (
            |s| {
                s.rest_s = 1.0;
                s.settle_s = 1.0;
            },
            "rest_s",
        ),
    ];
    for (change, field) in cases {
        let mut s = spec(0.0333, SensorModel::ideal());
        change(&mut s);
        let e = emulate(&s).unwrap_err().to_string();
        assert!(e.contains(&format!("`{field}`")), "{e}");
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn tables_read_with_a_time_column_or_a_rate_and_name_bad_fields() {
    let dir = scratch("tables");
    let ok = write(
        &dir,
        "ok.csv",
        "time,Laser,phase\n0.0,1.5,stick\n0.001,1.6,slip+\n0.002,1.7,slip+\n",
    );
    let rec = read(&ok, &ReadOptions::default(), None).unwrap();
    assert_eq!(rec.channels.len(), 1, "the text column is skipped");
    assert_eq!(rec.metadata["skipped_columns"], "phase");
    let laser = rec.channel("Laser").unwrap();
    assert_eq!(laser.values, [1.5, 1.6, 1.7]);
    assert!((laser.dt_s - 1e-3).abs() < 1e-15);
    let err = rec.channel("Hall").unwrap_err().to_string();
    assert!(
        err.contains("no channel `Hall`") && err.contains("`Laser`"),
        "{err}"
    );

    let no_time = write(&dir, "nt.csv", "a,b\n1,2\n3,4\n");
    let e = read(&no_time, &ReadOptions::default(), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("nt.csv") && e.contains("sample rate"), "{e}");
    let rec = read(
        &no_time,
        &ReadOptions {
            sample_rate_hz: Some(500.0),
            ..Default::default()
        },
        None,
    )
    .unwrap();
    assert_eq!(rec.channels.len(), 2);
    assert_eq!(rec.channels[0].dt_s, 2e-3);

    let back = write(&dir, "back.csv", "t,x\n0.0,1\n0.001,2\n0.0005,3\n");
    let e = read(&back, &ReadOptions::default(), None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 4, column 1") && e.contains("does not increase"),
        "{e}"
    );
    let text = write(&dir, "text.csv", "t,x\n0.0,1\n0.001,oops\n0.002,3\n");
    let e = read(&text, &ReadOptions::default(), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 3, column 2") && e.contains("oops"), "{e}");
    let gap = write(&dir, "gap.csv", "t,x\n0.0,1\n0.001,\n0.002,3\n");
    let e = read(&gap, &ReadOptions::default(), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 3, column 2") && e.contains("empty"), "{e}");
    let uneven = write(&dir, "uneven.csv", "t,x\n0.0,1\n0.001,2\n0.005,3\n");
    let e = read(&uneven, &ReadOptions::default(), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 4") && e.contains("uniformly"), "{e}");
    let e = read(
        &ok,
        &ReadOptions {
            sample_rate_hz: Some(-5.0),
            ..Default::default()
        },
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("sample rate"), "{e}");
}

#[test]
fn emulated_recordings_read_back_identically_from_every_format() {
    let e = emulate(&spec(0.0333, SensorModel::default())).unwrap();
    let dir = scratch("formats");
    for ext in ["lvm", "tdms", "csv", "parquet"] {
        let path = dir.join(format!("rec.{ext}"));
        frictionlab::app::acquire::write_recording(&path, &e.recording).unwrap();
        let back = read(&path, &ReadOptions::default(), None).unwrap();
        assert_eq!(back.channels.len(), 2, "{ext}");
        for (a, b) in back.channels.iter().zip(&e.recording.channels) {
            assert_eq!(a.name, b.name, "{ext}");
            assert_eq!(a.values, b.values, "{ext}: values bit for bit");
            assert!((a.dt_s - b.dt_s).abs() < 1e-15, "{ext}: dt");
        }
    }
}
