//! Identification twin experiments: emulated recordings with known branches
//! go through the whole chain (calibrate, condition, back-solve, segment,
//! fit) and the fitted model is compared with the truth.

use crate::common::{rig_path, scratch, shipped_rig_with_cutoff};
use frictionlab::model::form::{double_exponential, linear};
use std::path::Path;

use frictionlab::acquire::emulate::{EmulateSpec, EmulatedLaw, SensorModel};
use frictionlab::app::acquire::write_recording;
use frictionlab::app::identify::{identify, IdentifyRequest};
use frictionlab::identify::FrictionModel;
use frictionlab::model::rig::RigFile;

/// Emulates, writes the recording, and identifies it.
fn twin(
    dir: &Path,
    rig: RigFile,
    law: EmulatedLaw,
    sensor: SensorModel,
    belt: f64,
    fs: f64,
) -> FrictionModel {
    let spec = EmulateSpec {
        rig,
        rig_path: rig_path(),
        law,
        duration_s: 10.0,
        sample_rate_hz: fs,
        settle_s: 0.0,
        rest_s: 0.5,
        seed: 11,
        sensor,
        belt_speed_m_per_s: Some(belt),
        static_spread: 0.0,
    };
    let e = frictionlab::acquire::emulate::emulate(&spec).unwrap();
    let rec = dir.join("rec.csv");
    write_recording(&rec, &e.recording).unwrap();
    let rig_file = dir.join("rig.toml");
    std::fs::write(&rig_file, toml::to_string(&spec.rig).unwrap()).unwrap();
    let settings = IdentifyRequest {
        tare_s: Some(0.5),
        belt_speeds_m_per_s: vec![belt],
        ..IdentifyRequest::default()
    };
    identify(
        &[rec],
        &rig_file,
        &settings,
        &dir.join("model.json"),
        &mut frictionlab::app::Quiet,
    )
    .unwrap()
}

fn paper_positive() -> (f64, f64, f64) {
    (3.63, 0.86, 0.27)
}

#[test]
fn noise_free_emulation_recovers_the_linear_branch_to_1e4() {
    // Without noise no filter is needed: central differences at 5 kHz are
    // accurate to O(dt²) ≈ 1e−5 of the force on the smooth slip phases.
    let dir = scratch("clean");
    let mut rig = RigFile::read(&rig_path()).unwrap();
    rig.conditioning = None;
    let model = twin(
        &dir,
        rig,
        EmulatedLaw::paper(),
        SensorModel::ideal(),
        0.0333,
        5000.0,
    );
    let b = model.positive.as_ref().unwrap();
    let (ts, tmin, vmax) = paper_positive();
    let truth = |v: f64| ts - v * (ts - tmin) / vmax;
    assert!(
        (b.params["ts"] - ts).abs() < 1e-4 * ts,
        "ts {}",
        b.params["ts"]
    );
    let (lo, hi) = (b.speed_range[0], b.speed_range[1]);
    assert!(hi > 0.15, "the slips reach {hi} m/s");
    let law = b.branch().unwrap();
    for k in 0..=20 {
        let v = lo + (hi - lo) * k as f64 / 20.0;
        let (f, _) = law.eval(v);
        assert!(
            (f - truth(v)).abs() < 1e-4 * ts,
            "v {v}: {f} vs {}",
            truth(v)
        );
    }
    let seg = &model.segments.values().next().unwrap();
    assert!(seg.slip_events >= 50);
    // Breakaway happens where the needed force reaches Ts+ = 3.63 N.
    let breakaway = seg.breakaway_positive_mean.unwrap();
    assert!((breakaway - ts).abs() < 5e-3 * ts, "breakaway {breakaway}");
    assert!(
        seg.angle_residual.unwrap() < 1e-3,
        "angle residual {:?}",
        seg.angle_residual
    );
}

#[test]
fn noisy_emulation_meets_the_issue_tolerances() {
    // The shipped recordings' sensor model (1 mV noise, hum, drift, 16-bit
    // ADC) at 1 kHz with the rig's 40 Hz elliptic filter: static value
    // within 2 %, fitted curve within 3 % of |Ts| over the observed speeds.
    let dir = scratch("noisy");
    let rig = RigFile::read(&rig_path()).unwrap();
    let model = twin(
        &dir,
        rig,
        EmulatedLaw::paper(),
        SensorModel::default(),
        0.0333,
        1000.0,
    );
    let b = model.positive.as_ref().unwrap();
    let (ts, tmin, vmax) = paper_positive();
    assert!(
        (b.params["ts"] - ts).abs() < 0.02 * ts,
        "ts {}",
        b.params["ts"]
    );
    let law = b.branch().unwrap();
    let (lo, hi) = (b.speed_range[0], b.speed_range[1]);
    for k in 0..=20 {
        let v = lo + (hi - lo) * k as f64 / 20.0;
        let truth = ts - v * (ts - tmin) / vmax;
        let (f, _) = law.eval(v);
        assert!((f - truth).abs() < 0.03 * ts, "v {v}: {f} vs {truth}");
    }
    assert!(
        model.negative.is_none(),
        "no negative slip on a positive belt"
    );
}

#[test]
fn a_velocity_weakening_negative_branch_is_recovered() {
    // A double-exponential T− whose magnitude falls with speed (both terms
    // matter), on a negative belt: sustained stick-slip covers the branch.
    let law = EmulatedLaw::Measured {
        positive: linear::branch(3.63, 0.86, 0.27),
        negative: double_exponential::branch(-2.0, -1.5, 0.02, -1.0, 0.2, 0.0),
    };
    let dir = scratch("weak");
    let mut rig = RigFile::read(&rig_path()).unwrap();
    rig.conditioning = None;
    let model = twin(&dir, rig, law, SensorModel::ideal(), -0.0333, 5000.0);
    let b = model.negative.as_ref().unwrap();
    let fitted = b.branch().unwrap();
    let truth = |v: f64| -2.0 - 1.5 * (-v / 0.02).exp() - 1.0 * (-v / 0.2).exp();
    let (lo, hi) = (b.speed_range[0], b.speed_range[1]);
    assert!(hi - lo > 0.05, "speeds {lo}..{hi}");
    for k in 0..=20 {
        let v = lo + (hi - lo) * k as f64 / 20.0;
        let (f, _) = fitted.eval(v);
        // 3e−4 of |T(0)| = 4.5 N: near zero slip the truth falls by 75 N per
        // m/s (t1 = 0.02 m/s), where differencing errors are largest.
        assert!(
            (f - truth(v)).abs() < 3e-4 * 4.5,
            "v {v}: {f} vs {}",
            truth(v)
        );
    }
}

#[test]
fn the_coefficient_mode_recovers_mu_on_a_block_only_rig() {
    // Block-only: N = N0 exactly, so μ = F/N0 and the fitted coefficient
    // branch is the force branch divided by N0 = 3.3 N.
    let mut rig = RigFile::read(&rig_path()).unwrap().block_only();
    rig.conditioning = None;
    let dir = scratch("coefficient");
    let spec = EmulateSpec {
        rig: rig.clone(),
        rig_path: rig_path(),
        law: EmulatedLaw::paper(),
        duration_s: 10.0,
        sample_rate_hz: 5000.0,
        settle_s: 0.0,
        rest_s: 0.0,
        seed: 1,
        sensor: SensorModel::ideal(),
        belt_speed_m_per_s: Some(0.0333),
        static_spread: 0.0,
    };
    let e = frictionlab::acquire::emulate::emulate(&spec).unwrap();
    assert!(
        e.truth.events["stick_to_slip"] > 10,
        "block-only stick-slip"
    );
    let rec = dir.join("rec.csv");
    write_recording(&rec, &e.recording).unwrap();
    let rig_file = dir.join("rig.toml");
    std::fs::write(&rig_file, toml::to_string(&rig).unwrap()).unwrap();
    let settings = IdentifyRequest {
        belt_speeds_m_per_s: vec![0.0333],
        options: frictionlab::identify::IdentifyOptions {
            quantity: frictionlab::identify::Quantity::Coefficient,
            ..Default::default()
        },
        ..IdentifyRequest::default()
    };
    let model = identify(
        &[rec],
        &rig_file,
        &settings,
        &dir.join("m.json"),
        &mut frictionlab::app::Quiet,
    )
    .unwrap();
    assert_eq!(model.quantity, frictionlab::identify::Quantity::Coefficient);
    assert!(
        model.law().is_err(),
        "a coefficient model is not simulated as forces"
    );
    let b = model.positive.as_ref().unwrap();
    let (ts, tmin, vmax) = paper_positive();
    let fitted = b.branch().unwrap();
    for k in 0..=10 {
        let v = b.speed_range[0] + (b.speed_range[1] - b.speed_range[0]) * k as f64 / 10.0;
        let truth = (ts - v * (ts - tmin) / vmax) / 3.3;
        let (mu, _) = fitted.eval(v);
        assert!(
            (mu - truth).abs() < 1e-4 * ts / 3.3,
            "v {v}: μ {mu} vs {truth}"
        );
    }
}

#[test]
fn a_drifting_sensor_is_seen_in_the_breakaway_forces() {
    // The shipped recordings' sensor model over 10 s, once with its own
    // drift (2e-5 V/s: 1 µm of the laser's 200 V/m by the end, a spring
    // force of 0.4 mN, 0.01 % of Ts) and once with 250 times that (5e-3
    // V/s: 0.25 mm, 94 mN on k1 = 374 N/m, 2.6 % of Ts, with the Hall
    // channel's drift on top). The breakaway forces rise with the drift,
    // and the fit says so; without it, nothing is said. At the 40 Hz
    // filter: the filter chosen from the data leaves the breakaways
    // noisier, and the trend at 2.1 standard errors is not called.
    let rig = shipped_rig_with_cutoff(40.0);
    for (drift, said) in [(2e-5, false), (5e-3, true)] {
        let dir = scratch(&format!("drift_{drift}"));
        let sensor = SensorModel {
            drift_volts_per_s: drift,
            ..SensorModel::default()
        };
        let model = twin(
            &dir,
            rig.clone(),
            EmulatedLaw::paper(),
            sensor,
            0.0333,
            1000.0,
        );
        let statics = model
            .segments
            .values()
            .next()
            .unwrap()
            .statics_positive
            .as_ref()
            .unwrap();
        let trend = statics.trend.as_ref().unwrap();
        assert_eq!(trend.warning.is_some(), said, "drift {drift}: {trend:?}");
        if said {
            // The spring force's drift alone is 94 mN/9.5 s ≈ 1e-2 N/s
            // over a breakaway of 3.63 N; the angle channel's adds to it.
            assert!(trend.slope_n_per_s > 5e-3, "{trend:?}");
            assert!(trend.warning.as_ref().unwrap().contains("rises by"));
        }
    }
}
