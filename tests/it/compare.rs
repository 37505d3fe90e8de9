//! Simulated versus measured (issue: the Fig. 19 loop): emulated recordings
//! with known laws are compared with the simulation of the true law and of
//! the identified one; the report's figures are checked by content.

use crate::common::{rig_path, scratch, shipped_rig_with_cutoff};
use frictionlab::model::form::{double_exponential, linear};
use std::path::{Path, PathBuf};

use frictionlab::acquire::emulate::{EmulateSpec, EmulatedLaw, SensorModel};
use frictionlab::app::acquire::write_recording;
use frictionlab::app::compare::{compare, CompareRequest};
use frictionlab::app::identify::{identify, ingest_file, IdentifyRequest};
use frictionlab::compare::{compare_law as compare_motion, CompareSettings};
use frictionlab::identify::chain::{ChainSettings, States};
use frictionlab::identify::fit::{fit_branch, BranchData, FitOptions};
use frictionlab::identify::FittedBranch;
use frictionlab::model::laws::Asymmetric;
use frictionlab::model::rig::{PhysicalRig, RigFile};
use frictionlab::report::figures;

/// The paper's measured law in physical units (N, m/s), as the virtual rig
/// has it.
fn paper_law() -> Asymmetric {
    let EmulatedLaw::Measured { positive, negative } = EmulatedLaw::paper() else {
        unreachable!()
    };
    Asymmetric::new(positive, negative)
}

/// Emulates `duration_s` of the shipped rig (0.5 s at rest first), writes it, and
/// returns the recording and rig paths.
fn emulate(
    dir: &Path,
    rig: RigFile,
    sensor: SensorModel,
    fs: f64,
    duration_s: f64,
) -> (PathBuf, PathBuf) {
    let spec = EmulateSpec {
        rig,
        rig_path: rig_path(),
        law: EmulatedLaw::paper(),
        duration_s,
        sample_rate_hz: fs,
        settle_s: 0.0,
        rest_s: 0.5,
        seed: 21,
        sensor,
        belt_speed_m_per_s: Some(0.0333),
        static_spread: 0.0,
    };
    let e = frictionlab::acquire::emulate::emulate(&spec).unwrap();
    let rec = dir.join("rec.csv");
    write_recording(&rec, &e.recording).unwrap();
    let rig_file = dir.join("rig.toml");
    std::fs::write(&rig_file, toml::to_string(&spec.rig).unwrap()).unwrap();
    (rec, rig_file)
}

/// A noise-free 10 s emulation read without a filter: the rig file, the
/// physical rig at the belt speed, and the conditioned states.
fn clean_states(dir: &Path, fs: f64) -> (RigFile, PhysicalRig, States) {
    let mut rig = RigFile::read(&rig_path()).unwrap();
    rig.conditioning = None;
    let (rec, rig_file) = emulate(dir, rig, SensorModel::ideal(), fs, 10.0);
    let file = RigFile::read(&rig_file).unwrap();
    let mut physical = file.physical(&rig_file).unwrap();
    physical.belt_speed_m_per_s = 0.0333;
    let request = settings();
    let setup = request.setup("rec", &file, &physical, 0, 1).unwrap();
    let states = ingest_file(&rec, (&rig_file, &file), &setup, &request.read, None).unwrap();
    (file, physical, states)
}

fn chain(rig: &RigFile) -> ChainSettings {
    ChainSettings::from_rig(rig.conditioning.as_ref())
}

fn settings() -> IdentifyRequest {
    IdentifyRequest {
        tare_s: Some(0.5),
        belt_speeds_m_per_s: vec![0.0333],
        ..IdentifyRequest::default()
    }
}

#[test]
fn the_true_law_reproduces_a_noise_free_recording() {
    // Noise-free, unfiltered, 5 kHz: the measured states are the emulated
    // trajectory up to O(dt²) differencing error (≈1e−6 of the range), so
    // the simulation of the true law from the measured initial state
    // retraces it. The motion is sensitive to its initial state: measured
    // here, the difference grows about tenfold per 1.3 s (2e-6 of the
    // range at 1 s, 6e-5 at 3 s, 5e-4 at 5 s), so the free run must
    // follow for several seconds, and the run restarted at every stick
    // onset (one cycle per leg) must follow over the whole window.
    let dir = scratch("truth");
    let (file, physical, states) = clean_states(&dir, 5000.0);
    let first = CompareSettings {
        duration_s: Some(3.0),
        ..CompareSettings::default()
    };
    let c = compare_motion(&states, &physical, &paper_law(), &chain(&file), &first).unwrap();
    let m = &c.metrics;
    assert!(m.displacement.nrmse < 1e-3, "{:?}", m.displacement);
    assert!(m.velocity.nrmse < 1e-3, "{:?}", m.velocity);
    assert!(m.free_run_horizon_s.is_none(), "{:?}", m.free_run_horizon_s);
    // The same trajectory breaks away at the same samples: the mean
    // interval agrees to about a sample (2e-4 s) over 3 s.
    let (pm, ps) = (m.period_s.measured.unwrap(), m.period_s.simulated.unwrap());
    assert!((ps - pm).abs() < 1e-3 * pm, "period {pm} vs {ps}");
    assert!(m.phase_lag_s.abs() < 2e-4, "lag {}", m.phase_lag_s);
    assert!(m.phase_plane_block < 1e-3, "{}", m.phase_plane_block);
    assert!(m.phase_plane_angle.unwrap() < 1e-3);
    assert!(
        (m.stick_fraction.measured.unwrap() - m.stick_fraction.simulated.unwrap()).abs() < 0.01,
        "{:?}",
        m.stick_fraction
    );
    // In stick the block moves with the belt: both read by the same chain,
    // to the chain's stick threshold.
    for v in [
        m.stick_velocity_m_per_s.simulated.unwrap(),
        m.stick_velocity_m_per_s.measured.unwrap(),
    ] {
        assert!((v - 0.0333).abs() < 1e-3, "{v}");
    }

    let all = compare_motion(
        &states,
        &physical,
        &paper_law(),
        &chain(&file),
        &CompareSettings::default(),
    )
    .unwrap();
    let m = &all.metrics;
    assert!(
        m.free_run_horizon_s.unwrap() > 4.0,
        "{:?}",
        m.free_run_horizon_s
    );
    assert!(m.resync_restarts > 40, "{}", m.resync_restarts);
    assert!(
        m.displacement_resync.nrmse < 1e-3,
        "{:?}",
        m.displacement_resync
    );
    assert!(m.velocity_resync.nrmse < 1e-2, "{:?}", m.velocity_resync);
}

#[test]
fn a_wrong_law_is_seen_by_the_metrics() {
    // The same recording against a law whose static force is 10 % higher:
    // the spring must stretch further before breakaway, so the block
    // sticks longer and the breakaways come later. (The dominant period
    // hardly moves, +0.3 %: the irregular motion's dominant cycle is set
    // by the coupled oscillation of block and angle body, so the period
    // alone cannot validate a law.)
    let dir = scratch("wrong");
    let (file, physical, states) = clean_states(&dir, 2000.0);
    let mut law = paper_law();
    if let [ts, tmin, vmax] = *law.positive.params() {
        assert_eq!(law.positive.form(), linear::FORM);
        law.positive = linear::branch(1.1 * ts, tmin, vmax);
    }
    let c = compare_motion(
        &states,
        &physical,
        &law,
        &chain(&file),
        &CompareSettings::default(),
    )
    .unwrap();
    let m = &c.metrics;
    assert!(
        m.breakaway_interval_s.relative_error.unwrap() > 0.05,
        "{:?}",
        m.breakaway_interval_s
    );
    assert!(
        m.stick_fraction.relative_error.unwrap() > 0.03,
        "{:?}",
        m.stick_fraction
    );
    assert!(
        m.displacement_resync.nrmse > 0.05,
        "{:?}",
        m.displacement_resync
    );
}

#[test]
fn the_identified_model_closes_the_loop_on_a_noisy_recording() {
    // The shipped recordings' sensor model at 1 kHz, 30 s: identify, then
    // compare through the command's library function, files and all. Issue
    // tolerances: displacement NRMSE under 5 % (of the run restarted at
    // every stick onset: a free run of this motion drifts away after about
    // a second even with the true law, see above) and period within 1 %
    // (the mean breakaway interval of a motion sensitive to its initial
    // state is itself a 1 % statistic only over tens of seconds).
    let dir = scratch("loop");
    let rig = RigFile::read(&rig_path()).unwrap();
    let (rec, rig_file) = emulate(&dir, rig, SensorModel::default(), 1000.0, 30.0);
    let model_path = dir.join("model.json");
    identify(
        std::slice::from_ref(&rec),
        &rig_file,
        &settings(),
        &model_path,
        &mut frictionlab::app::Quiet,
    )
    .unwrap();
    let out = dir.join("report");
    let request = CompareRequest::default();
    let r = compare(&model_path, &rec, &rig_file, &out, &request, None).unwrap();
    let m = &r.metrics;
    assert!(
        m.displacement_resync.nrmse < 0.05,
        "{:?}",
        m.displacement_resync
    );
    assert!(
        m.period_s.relative_error.unwrap().abs() < 0.01,
        "{:?}",
        m.period_s
    );
    assert!(
        m.free_run_horizon_s.unwrap() > 0.3,
        "{:?}",
        m.free_run_horizon_s
    );
    // The mean breakaway interval of this irregular motion is a noisier
    // statistic: the true law itself reads 1.7 % off on this recording
    // (the free run's cycles are other cycles of the same attractor).
    assert!(
        m.breakaway_interval_s.relative_error.unwrap().abs() < 0.03,
        "{:?}",
        m.breakaway_interval_s
    );
    // The model has no negative branch (the belt runs positive): the
    // simulation mirrors the positive one and says so.
    assert!(
        r.warnings.iter().any(|w| w.contains("mirrored")),
        "{:?}",
        r.warnings
    );

    // Every figure on the page has its SVG and PNG beside it; no temporary
    // files are left.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    // What the recording shows comes first, before the verdict.
    let regime = html
        .find("<p id=\"regime\"><strong>Regime: ")
        .expect("a regime line");
    assert!(regime < html.find("<section id=\"verdict\"").unwrap());
    assert!(html[regime..].contains("stick fraction"));
    let ids: Vec<&str> = html
        .match_indices("<figure id=\"")
        .map(|(i, _)| {
            let rest = &html[i + 12..];
            &rest[..rest.find('"').unwrap()]
        })
        .collect();
    for want in [
        "fig14_displacement",
        "fig14_velocity",
        "fig14_acceleration",
        "fig15_phase_block",
        "fig15_phase_angle",
        "fig16_characteristic",
        "fig17_branch_positive",
        "fig19_displacement",
        "fig19_velocity",
        "fig19_resync_displacement",
    ] {
        assert!(ids.contains(&want), "{want} missing from {ids:?}");
    }
    for id in &ids {
        let svg = std::fs::read_to_string(out.join(format!("{id}.svg"))).unwrap();
        assert!(svg.starts_with("<svg"), "{id}.svg");
        let png = std::fs::read(out.join(format!("{id}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{id}.png");
    }
    assert!(!html.contains("<script"), "the report runs no script");
    // No resource from the network (the SVG namespace URI is a name, not a
    // fetch).
    for fetch in ["src=\"http", "href=\"http", "url(http", "@import"] {
        assert!(!html.contains(fetch), "the report fetches {fetch}");
    }
    for entry in std::fs::read_dir(&out).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.ends_with(".tmp"), "left behind: {name}");
    }
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(
        metrics["metrics"]["samples"].as_u64().unwrap() as usize,
        m.samples
    );
}

#[test]
fn figures_carry_the_comparison_data() {
    // Content, not bytes: the overlay figure's series are the measured and
    // simulated displacement over the displayed samples, and the phase
    // plane's simulated orbit is the whole simulated window.
    let dir = scratch("figs");
    let (file, physical, states) = clean_states(&dir, 1000.0);
    let c = compare_motion(
        &states,
        &physical,
        &paper_law(),
        &chain(&file),
        &CompareSettings::default(),
    )
    .unwrap();
    let k = figures::display_samples(&c);
    let period = c.metrics.period_s.measured.unwrap();
    // Five periods (at least 1 s) of a 1 kHz recording.
    assert_eq!(k, ((5.0 * period).max(1.0) * 1000.0).round() as usize + 1);
    let overlay = &figures::overlays(&c)[0];
    assert_eq!(overlay.id, "fig19_displacement");
    let by = |label: &str| {
        overlay
            .series
            .iter()
            .find(|s| s.label == label)
            .unwrap_or_else(|| panic!("no series {label}"))
    };
    assert_eq!(by("measured").y, c.measured.x[..k]);
    assert_eq!(by("simulated").y, c.simulated.x[..k]);
    assert_eq!(by("measured").x, c.t[..k]);
    // The measured stick phases are shaded, and only they.
    let shade = by("stick (measured)");
    for (i, y) in shade.y.iter().enumerate() {
        assert_eq!(y.is_finite(), c.measured.stick[i], "sample {i}");
    }
    let ((x0, x1), (y0, y1)) = overlay.ranges().unwrap();
    let lo = c.measured.x[..k]
        .iter()
        .chain(&c.simulated.x[..k])
        .fold(f64::INFINITY, |a, &b| a.min(b));
    let hi = c.measured.x[..k]
        .iter()
        .chain(&c.simulated.x[..k])
        .fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    assert!(
        y0 <= lo && y1 >= hi && y1 - y0 < 1.2 * (hi - lo),
        "{y0} {y1} vs {lo} {hi}"
    );
    assert!(x0 <= c.t[0] && x1 >= c.t[k - 1]);
    let phase = &figures::phase_planes(&c)[0];
    assert_eq!(phase.series[1].x, c.simulated.x);
    assert_eq!(phase.series[1].y, c.simulated.v);
}

#[test]
fn the_confidence_band_matches_the_fit_s_own_delta_method() {
    // The report rebuilds the covariance from the model file's standard
    // errors and correlations; the fit computes its band from the full
    // covariance. Both are the delta method on the same matrix, so they
    // agree to round-off of the correlation products (1e-9 relative).
    let speed: Vec<f64> = (0..400).map(|k| 0.005 + 0.3 * k as f64 / 399.0).collect();
    let force: Vec<f64> = speed
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            let wiggle = 0.02 * ((k as f64) * 1.7).sin();
            -2.0 - 1.5 * (-v / 0.03).exp() - 0.8 * (-v / 0.2).exp() + wiggle
        })
        .collect();
    let data = BranchData {
        speed: &speed,
        force: &force,
        weight: None,
    };
    let fit = fit_branch(double_exponential::FORM, &data, &FitOptions::default()).unwrap();
    let record = FittedBranch::of(&fit);
    let probe: Vec<f64> = (0..20).map(|k| 0.01 + 0.28 * k as f64 / 19.0).collect();
    let (values, band) = figures::branch_curve(&record, &probe).unwrap();
    let (lo, hi) = band.expect("all parameters identifiable");
    for (i, &v) in probe.iter().enumerate() {
        let (value, se) = fit.eval_with_stderr(v);
        assert!((values[i] - value).abs() < 1e-12 * value.abs());
        let half = 0.5 * (hi[i] - lo[i]) / 1.96;
        assert!((half - se).abs() < 1e-9 * se, "v {v}: {half} vs {se}");
    }
}

#[test]
fn a_window_outside_the_recording_is_refused_and_nothing_is_written() {
    let dir = scratch("bad");
    let mut rig = RigFile::read(&rig_path()).unwrap();
    rig.conditioning = None;
    let (rec, rig_file) = emulate(&dir, rig, SensorModel::ideal(), 1000.0, 10.0);
    let model_path = dir.join("model.json");
    identify(
        std::slice::from_ref(&rec),
        &rig_file,
        &settings(),
        &model_path,
        &mut frictionlab::app::Quiet,
    )
    .unwrap();
    let out = dir.join("report");
    let request = CompareRequest {
        compare: CompareSettings {
            start_s: Some(99.0),
            ..CompareSettings::default()
        },
        ..CompareRequest::default()
    };
    let err = compare(&model_path, &rec, &rig_file, &out, &request, None).unwrap_err();
    assert!(err.to_string().contains("start_s"), "{err}");
    assert!(!out.exists(), "nothing is written on error");
    // A coefficient model cannot be simulated as forces.
    let mut model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model_path).unwrap()).unwrap();
    model["quantity"] = "coefficient".into();
    let coefficient = dir.join("coefficient.json");
    std::fs::write(&coefficient, model.to_string()).unwrap();
    let err = compare(
        &coefficient,
        &rec,
        &rig_file,
        &out,
        &CompareRequest::default(),
        None,
    )
    .unwrap_err();
    assert!(err.to_string().contains("coefficient"), "{err}");
    assert!(!out.exists());
}

#[test]
fn on_a_periodic_rig_the_free_run_keeps_the_period() {
    // A block-only rig (one degree of freedom: its stick-slip cycle is a
    // stable limit cycle, not an irregular motion) with the shipped sensor
    // model, conditioning and the paper's law: identify, then simulate
    // freely over the whole 10 s. The free run keeps the period within
    // 1 % (measured: 0.9 %) and the stick fraction; but even here a free
    // run cannot keep the displacement NRMSE under 5 % over 23 cycles: a
    // 0.9 % period error accumulates to a fifth of a cycle by the end
    // (measured NRMSE 22 %), so the 5 % is met by the
    // resynchronised run, as on the two-dof rig.
    // At the 40 Hz filter these tolerances were set with: the filter
    // chosen from this twin's data reads the breakaways 7 % high (issue 28's
    // closing note) and misses the period by 9 %.
    let rig = shipped_rig_with_cutoff(40.0).block_only();
    let dir = scratch("block-only");
    let (rec, rig_file) = emulate(&dir, rig, SensorModel::default(), 1000.0, 10.0);
    let model_path = dir.join("model.json");
    identify(
        std::slice::from_ref(&rec),
        &rig_file,
        &settings(),
        &model_path,
        &mut frictionlab::app::Quiet,
    )
    .unwrap();
    let r = compare(
        &model_path,
        &rec,
        &rig_file,
        &dir.join("report"),
        &CompareRequest::default(),
        None,
    )
    .unwrap();
    let m = &r.metrics;
    assert!(
        m.period_s.relative_error.unwrap().abs() < 0.01,
        "{:?}",
        m.period_s
    );
    assert!(
        m.stick_fraction.relative_error.unwrap().abs() < 0.02,
        "{:?}",
        m.stick_fraction
    );
    assert!(
        m.displacement_resync.nrmse < 0.05,
        "{:?}",
        m.displacement_resync
    );
    // The drift is a phase drift: the phase-blind orbit distance is small.
    assert!(m.phase_plane_block < 0.05, "{}", m.phase_plane_block);
    assert!(m.angle_displacement.is_none() && m.phase_plane_angle.is_none());
    let html = std::fs::read_to_string(dir.join("report/report.html")).unwrap();
    assert!(!html.contains("fig15_phase_angle"), "no angle body to plot");
}
