//! A real stick-slip recording made by others: the first 60 s of the ENS
//! Lyon paper-on-paper spring–slider (`fixtures/colas2019/`, Colas et al.,
//! Phys. Rev. E 2019, CeCILL-B), a block-only rig seen from the puller.
//! The chain's answers are checked against the raw signal read by an
//! independent route: a running median and force drops, no filter, no
//! differentiation.

use frictionlab::identify::regime::Regime;
use frictionlab::model::form::stribeck;
use std::path::{Path, PathBuf};

use frictionlab::acquire::calibrate::calibrate;
use frictionlab::acquire::{read, ReadOptions};
use frictionlab::identify::chain::{characteristic, states, ChainSettings};
use frictionlab::model::rig::RigFile;
use frictionlab::model::Phase;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/colas2019")
        .join(name)
}

/// Running median of odd width `w` (edges: the window shrinks).
fn running_median(x: &[f64], w: usize) -> Vec<f64> {
    let h = w / 2;
    (0..x.len())
        .map(|i| {
            let mut win: Vec<f64> = x[i.saturating_sub(h)..(i + h + 1).min(x.len())].to_vec();
            win.sort_by(|a, b| a.total_cmp(b));
            win[win.len() / 2]
        })
        .collect()
}

#[test]
fn the_spring_slider_recording_agrees_with_its_raw_signal() {
    let rig_path = fixture("rig.toml");
    let rig = RigFile::read(&rig_path).unwrap();
    let physical = rig.physical(&rig_path).unwrap();
    let options = ReadOptions {
        time_column: Some("t_s".into()),
        ..ReadOptions::default()
    };
    let rec = read(&fixture("k168Nm_v42_first60s.csv"), &options, None).unwrap();
    let cal = calibrate(&rec, &rig, None).unwrap();
    let chain = ChainSettings::from_rig(rig.conditioning.as_ref());
    let s = states(&cal, &physical, &chain).unwrap();
    let seg = &s.segmentation;
    let weight = physical.normal_force_n;

    // The chain: slip events, period, static coefficient (breakaway force
    // over m·g), kinetic coefficient (mean |F|/N over the slip samples).
    let fs = 1.0 / s.dt_s;
    let (_, mu) = characteristic(
        &s,
        Phase::SlipNegative,
        chain.guard_samples(fs),
        frictionlab::identify::Quantity::Coefficient,
    );
    let mu_k = mu.iter().map(|m| m.abs()).sum::<f64>() / mu.len() as f64;
    let b = &seg.breakaway_negative;
    let mu_s = b.iter().map(|f| f.abs()).sum::<f64>() / b.len() as f64 / weight;
    let period = seg.period_s.unwrap();

    // The independent route on force_over_weight itself: a running median
    // against the impulsive noise; a slip is a drop faster than the chain's
    // stick threshold (k/(m·g)·v over 10 ms); μs is the highest level in
    // the 100 ms before a drop, μk the mean of that peak and the trough
    // after it (a spring–slider slips half an oscillation about its kinetic
    // level).
    let raw = &rec.channel("force_over_weight").unwrap().values;
    let fm = running_median(raw, 11);
    let w = 20;
    let drop_min = (physical.k1_n_per_m / weight) * seg.threshold_m_per_s * w as f64 / fs;
    let mut events: Vec<(usize, usize)> = Vec::new();
    for i in 0..fm.len() - w {
        if fm[i] - fm[i + w] > drop_min {
            match events.last_mut() {
                Some(e) if i - e.1 <= 100 => e.1 = i,
                _ => events.push((i, i)),
            }
        }
    }
    let n = events.len();
    let starts: Vec<f64> = events.iter().map(|e| e.0 as f64 / fs).collect();
    let raw_period = (starts[n - 1] - starts[0]) / (n - 1) as f64;
    let peak: Vec<f64> = events
        .iter()
        .map(|&(a, _)| {
            fm[a.saturating_sub(200)..a + w]
                .iter()
                .copied()
                .fold(f64::MIN, f64::max)
        })
        .collect();
    let trough: Vec<f64> = events
        .iter()
        .map(|&(_, e)| {
            fm[e..(e + w + 200).min(fm.len())]
                .iter()
                .copied()
                .fold(f64::MAX, f64::min)
        })
        .collect();
    let raw_mu_s = peak.iter().sum::<f64>() / n as f64;
    let raw_mu_k = peak
        .iter()
        .zip(&trough)
        .map(|(p, t)| 0.5 * (p + t))
        .sum::<f64>()
        / n as f64;

    eprintln!(
        "chain: {} slips, period {period:.3} s, μs {mu_s:.4}, μk {mu_k:.4}; raw: {n} drops, period {raw_period:.3} s, μs {raw_mu_s:.4}, μk {raw_mu_k:.4}",
        seg.slip_events
    );
    // Tolerances: the raw route sees only the large drops (a median-filtered
    // force falling faster than the chain's stick threshold); the chain
    // also finds the small slips between them (the displacement's
    // staircase: events of many sizes), so it finds at least the raw
    // route's drops, and its mean breakaway interval is at most the raw
    // one. The static level is the same quantity both ways: 2 % (measured
    // 0.5 %). The raw kinetic level assumes a symmetric half-oscillation
    // about a constant kinetic force, which the fitted velocity dependence
    // contradicts at the few-percent level, and the chain's mean also holds
    // the small slips, which slip near the static level: 8 % (measured
    // 6.0 %).
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    assert!(
        seg.slip_events as f64 >= 0.9 * n as f64,
        "{} vs {n}",
        seg.slip_events
    );
    assert!(period <= 1.1 * raw_period, "{period} vs {raw_period}");
    assert!(rel(mu_s, raw_mu_s) < 0.02, "μs {mu_s} vs {raw_mu_s}");
    assert!(rel(mu_k, raw_mu_k) < 0.08, "μk {mu_k} vs {raw_mu_k}");
    assert!(mu_s > mu_k, "static above kinetic");
    assert!(
        s.despiked[0] > 0,
        "the recording's impulsive noise is despiked"
    );
}

/// What the raw force says of a recording, read without the chain: a
/// running median (11 samples) against the impulsive noise, and its peaks
/// and troughs.
pub(crate) struct RawReading {
    drops: usize,
    median_peak: f64,
    /// The 10th percentile of the troughs and the 90th of the peaks:
    /// events of many sizes spread both.
    low_trough: f64,
    high_peak: f64,
    /// The median over the rises (trough to next peak) of the median
    /// force's least-squares slope over the middle three fifths of the
    /// rise, per sample: how fast the force grows while the slider sticks,
    /// away from the slip's tail and the creep before the next slip.
    pub(crate) rise_per_sample: f64,
}

fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn median_of(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

pub(crate) fn raw_reading(force_over_weight: &[f64]) -> RawReading {
    let fm = running_median(force_over_weight, 11);
    // The sensor's noise: what the median removes.
    let r: Vec<f64> = force_over_weight
        .iter()
        .zip(&fm)
        .map(|(x, m)| x - m)
        .collect();
    let m = median_of(r.clone());
    let sigma = 1.4826 * median_of(r.iter().map(|x| (x - m).abs()).collect());
    // Peaks and troughs alternate: a peak is the highest level before the
    // median falls 8σ below it, a trough the lowest before it rises 8σ
    // above it (a zig-zag with hysteresis).
    let h = 8.0 * sigma.max(1e-9);
    let (mut peaks, mut troughs) = (Vec::new(), Vec::new());
    let (mut high, mut low) = (fm[0], fm[0]);
    let (mut high_at, mut low_at) = (0, 0);
    let mut trough_at = None;
    let mut rises = Vec::new();
    let mut falling = false;
    for (i, &f) in fm.iter().enumerate() {
        if falling {
            if f < low {
                (low, low_at) = (f, i);
            }
            if f > low + h {
                troughs.push(low);
                trough_at = Some(low_at);
                (high, high_at) = (f, i);
                falling = false;
            }
        } else {
            if f > high {
                (high, high_at) = (f, i);
            }
            if f < high - h {
                peaks.push(high);
                if let Some(t) = trough_at.take() {
                    rises.push((t, high_at));
                }
                (low, low_at) = (f, i);
                falling = true;
            }
        }
    }
    let slopes = rises
        .iter()
        .filter_map(|&(a, b)| {
            let cut = (b - a) / 5;
            let (lo, hi) = (a + cut, b - cut);
            (hi >= lo + 8).then(|| {
                let n = (hi - lo) as f64;
                let (tbar, ybar) = ((n - 1.0) / 2.0, fm[lo..hi].iter().sum::<f64>() / n);
                let (mut tt, mut ty) = (0.0, 0.0);
                for (j, y) in fm[lo..hi].iter().enumerate() {
                    tt += (j as f64 - tbar).powi(2);
                    ty += (j as f64 - tbar) * (y - ybar);
                }
                ty / tt
            })
        })
        .collect::<Vec<_>>();
    let n = peaks.len();
    assert!(n > 10, "the raw route finds {n} drops");
    RawReading {
        drops: n,
        median_peak: median_of(peaks.clone()),
        low_trough: percentile(troughs, 0.1),
        high_peak: percentile(peaks, 0.9),
        rise_per_sample: median_of(slopes),
    }
}

/// One whole recording at pulling speed `v_um_per_s`, with the cutoff
/// chosen from the data and the negative branch's form chosen by
/// cross-validation: the stick velocity, the breakaway coefficient and the
/// kinetic curve against the raw reading.
/// `regime`: the regimes the recording may be given; `stick_fraction`:
/// the range its stick fraction must lie in (the slider sticks less the
/// faster it is pulled: nearly always at 42 µm/s, three quarters of the
/// time at 1100, about a third at 4300, near the transition to sliding).
fn whole_recording(file: &str, v_um_per_s: f64, regime: &[Regime], stick_fraction: [f64; 2]) {
    use frictionlab::identify::{self, RecordingSetup};
    use frictionlab::model::rig::Auto;
    let rig_path = fixture("rig.toml");
    let rig = RigFile::read(&rig_path).unwrap();
    let mut physical = rig.physical(&rig_path).unwrap();
    physical.belt_speed_m_per_s = -v_um_per_s * 1e-6;
    let options = ReadOptions {
        time_column: Some("t_s".into()),
        ..ReadOptions::default()
    };
    let rec = read(&fixture(file), &options, None).unwrap();
    let cal = calibrate(&rec, &rig, None).unwrap();
    let mut setup = RecordingSetup::new(file, physical, &rig);
    setup.chain = setup.chain.with_cutoff(Auto::Auto);
    let s = identify::ingest(&cal, &setup).unwrap();
    let weight = physical.normal_force_n;
    let raw = raw_reading(&rec.channel("force_over_weight").unwrap().values);

    // The plateaus move with the puller: x changes at −V while sticking.
    let slips = s.slips.as_ref().unwrap();
    let ratio = slips.stick_velocity_m_per_s / physical.belt_speed_m_per_s;
    // The breakaway coefficient: the chain's mean against the raw median
    // peak (a mean over events of many sizes against a median: 5 %).
    let b = &s.segmentation.breakaway_negative;
    let mu_s = b.iter().map(|f| f.abs()).sum::<f64>() / b.len() as f64 / weight;
    let choice = s.filter.as_ref().unwrap();
    let summary = identify::recording_summary(&s, &setup, 0);
    let ev = summary.regime_evidence.as_ref().unwrap();
    eprintln!(
        "{file}: regime {:?}: {} sticks, {} motions (raw drops {}), stick fraction {:.3}, median stick {:?} s, motion {:?} s",
        summary.regime, ev.sticks, ev.motions, raw.drops, ev.stick_fraction, ev.median_stick_s, ev.median_motion_s
    );
    assert!(regime.contains(&summary.regime.unwrap()), "{}", ev.reason);
    assert!(
        ev.stick_fraction >= stick_fraction[0] && ev.stick_fraction <= stick_fraction[1],
        "{}",
        ev.stick_fraction
    );
    // Every whole stick ends in a motion.
    assert!(ev.motions.abs_diff(ev.sticks) <= 1);
    let model =
        identify::fit_recordings(&[(s.clone(), setup)], &crate::twin_checks::auto_forms()).unwrap();
    let negative = model
        .negative
        .as_ref()
        .expect("the pulled slider slips in −");
    let curve = negative.branch().unwrap();
    eprintln!(
        "{file}: {} slips ({} by the staircase), raw {} drops; stick velocity {:.4} of −V; μs {mu_s:.4} vs raw peak {:.4}, troughs and peaks within [{:.4}, {:.4}]; cutoff {:.0} Hz (order {}); {} {:?} over {:?}",
        s.segmentation.slip_events,
        slips.events.len(),
        raw.drops,
        ratio,
        raw.median_peak,
        raw.low_trough,
        raw.high_peak,
        choice.cutoff_hz,
        choice.order,
        negative.form,
        negative.params,
        negative.speed_range,
    );
    // The stick velocity against the raw signal's: the chain's plateau
    // slope and the median rise of the running median between a trough
    // and the next peak (its middle three fifths), both as a fraction of
    // the puller's k·V/(m·g). Within 3 % (measured within 1 %): the two
    // weigh the plateaus differently (the chain pools them by their
    // length, cutting out steps hidden in them; the raw reading takes each
    // rise's median). On the stiff-spring twins, whose block does stick,
    // the raw reading gives 1 (`stiff_twins.rs`).
    let nominal = physical.k1_n_per_m * physical.belt_speed_m_per_s.abs() / weight * s.dt_s;
    let raw_ratio = raw.rise_per_sample / nominal;
    eprintln!("{file}: stick velocity {ratio:.4} of −V, the raw rises {raw_ratio:.4} of k·V/(m·g)");
    assert!(
        (ratio / raw_ratio - 1.0).abs() < 0.03,
        "stick velocity {ratio} of −V, raw rises {raw_ratio}"
    );
    // Issue 12 asks for the stick velocity within 5 % of −V; these files'
    // rises are 5–15 % steeper than the nominal k·V/(m·g) read by the raw
    // route as well (a stuck or creeping slider gives at most 1: a
    // stiffness, gain or speed off by some 10 %, or a rebound after each
    // slip). Beyond 5 % and three standard errors the chain says so,
    // naming the calibration it puts in doubt.
    let warned = s
        .warnings
        .iter()
        .any(|w| w.contains("while it sticks the block moves at") && w.contains("volts_per_unit"));
    let sd = slips.stick_velocity_sd_m_per_s / physical.belt_speed_m_per_s.abs();
    assert_eq!(
        warned,
        (ratio - 1.0).abs() > 0.05 && (ratio - 1.0).abs() > 3.0 * sd,
        "{ratio} ± {sd}: {:?}",
        s.warnings
    );
    assert!(
        (mu_s / raw.median_peak - 1.0).abs() < 0.05,
        "μs {mu_s} vs {}",
        raw.median_peak
    );
    // The kinetic coefficient over the branch's own speeds lies between
    // the troughs (the slip's far end) and the peaks (the static level),
    // their 10th and 90th percentiles.
    let [lo, hi] = negative.speed_range;
    for k in 0..=10 {
        let v = lo + (hi - lo) * k as f64 / 10.0;
        let mu = curve.eval(v).0.abs() / weight;
        assert!(
            mu > raw.low_trough && mu < raw.high_peak,
            "v {v}: μk {mu} outside [{}, {}]",
            raw.low_trough,
            raw.high_peak
        );
    }
    // No parameter means nothing: every force parameter within ten times
    // the largest measured friction force.
    let largest = s.friction.iter().fold(0.0_f64, |m, f| m.max(f.abs()));
    for (name, value) in &negative.params {
        if ["ts", "tmin", "a1", "a2", "tc", "td", "tk"].contains(&name.as_str()) {
            assert!(
                value.abs() < 10.0 * largest,
                "{name} = {value} vs {largest}"
            );
        }
    }
}

#[test]
fn the_whole_recording_at_42_um_per_s_holds() {
    whole_recording("k168Nm_v42.csv", 42.0, &[Regime::StickSlip], [0.95, 1.0]);
}

#[test]
fn the_recording_at_1100_um_per_s_holds() {
    whole_recording("k168Nm_v1100.csv", 1100.0, &[Regime::StickSlip], [0.6, 0.9]);
}

#[test]
fn the_recording_at_4300_um_per_s_holds() {
    // Near the transition: sticks about as long as the motions, either
    // side of the boundary by the filter chosen (the auto cutoff here gives
    // sticks of 21 ms against motions of 41 ms, the rig file's 50 Hz 33 and
    // 33 ms).
    whole_recording(
        "k168Nm_v4300.csv",
        4300.0,
        &[Regime::StickSlip, Regime::Intermittent],
        [0.2, 0.6],
    );
}

/// Identifies the first 60 s of the 42 µm/s recording with the default
/// forms (as `run FILE --rig rig.toml` does) into `dir`.
fn identified_first_minute(dir: &Path) -> frictionlab::identify::FrictionModel {
    use frictionlab::app::identify::{identify, IdentifyRequest};
    let request = IdentifyRequest {
        read: ReadOptions {
            time_column: Some("t_s".into()),
            ..ReadOptions::default()
        },
        ..IdentifyRequest::default()
    };
    identify(
        &[fixture("k168Nm_v42_first60s.csv")],
        &fixture("rig.toml"),
        &request,
        &dir.join("model.json"),
        &mut frictionlab::app::Quiet,
    )
    .unwrap()
}

/// The comparison of `model` with the first minute, over `duration_s`.
fn compare_first_minute(
    model: &frictionlab::identify::FrictionModel,
    duration_s: f64,
) -> (frictionlab::report::Report, frictionlab::compare::Metrics) {
    use frictionlab::app::compare::{compare_model, CompareRequest};
    let request = CompareRequest {
        read: ReadOptions {
            time_column: Some("t_s".into()),
            ..ReadOptions::default()
        },
        compare: frictionlab::compare::CompareSettings {
            duration_s: Some(duration_s),
            ..Default::default()
        },
        ..CompareRequest::default()
    };
    compare_model(
        model,
        "model.json",
        &fixture("k168Nm_v42_first60s.csv"),
        &fixture("rig.toml"),
        &request,
        None,
    )
    .unwrap()
}

/// The criterion called `name` (its start) of a report's verdict.
fn criterion<'a>(report: &'a frictionlab::report::Report, name: &str) -> &'a serde_json::Value {
    report.metrics["criteria"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"].as_str().unwrap().starts_with(name))
        .unwrap_or_else(|| panic!("no criterion {name}"))
}

#[test]
fn the_law_fitted_to_the_real_spring_slider_sticks_and_slips_when_simulated() {
    // With the default forms the double exponential's fast term was not
    // shown by these data (a1 = 3.9e-3 ± 3.6e-3 N, t1 = 0.48 ± 0.47 mm/s)
    // and gave the law a rise below 1 mm/s on which the simulated slider
    // slid steadily at the puller's speed: a stick fraction of 1.000 and
    // no period. A branch reported as its form now has every decaying
    // term determined, and the simulation of the fitted law sticks and
    // slips as the recording does.
    let dir = crate::common::scratch("spring_slider_compare");
    let model = identified_first_minute(&dir);
    let negative = model.negative.as_ref().unwrap();
    for w in &negative.warnings {
        assert!(!w.contains("not identifiable"), "{w}");
    }
    let (report, m) = compare_first_minute(&model, 20.0);
    let measured = m.breakaway_interval_s.measured.unwrap();
    let simulated = m
        .breakaway_interval_s
        .simulated
        .expect("the simulated slider sticks and slips");
    assert!(simulated > 0.0, "{simulated}");
    // The breakaway interval is the one `identify` reports (the model's
    // `period_s`, over the whole minute: the 20 s window is a third of
    // it, so within 20 %).
    let interval = model.segments.values().next().unwrap().period_s.unwrap();
    assert!(
        (measured / interval - 1.0).abs() < 0.2,
        "{measured} vs {interval}"
    );
    // Irregular cycles have no dominant period: the verdict says which
    // motion lacks it and what to read instead.
    if m.period_s.measured.is_none() {
        let note = criterion(&report, "dominant period")["note"]
            .as_str()
            .unwrap()
            .to_string();
        assert!(
            note.contains("measured motion has no dominant period"),
            "{note}"
        );
        assert!(note.contains("breakaway interval"), "{note}");
    }
    // The captions count the breakaways of the window they show: the
    // measured stick → slip transitions of the overlay's first second.
    let t = report.overlay.f64("t").unwrap();
    let stick = report.overlay.f64("stick_measured").unwrap();
    let shown = t.iter().take_while(|&&ti| ti <= t[0] + 1.0 + 1e-9).count();
    let onsets = (1..shown)
        .filter(|&i| stick[i - 1] == 1.0 && stick[i] == 0.0)
        .count();
    let want = match onsets {
        1 => "(1 breakaway)".to_string(),
        n => format!("({n} breakaways)"),
    };
    assert!(
        report
            .html
            .contains(&format!("over 1.00 s from t = {:.2} s {want}", t[0])),
        "{want} not in the Fig. 19 caption"
    );
}

#[test]
fn a_law_that_never_slips_fails_the_verdict_whatever_the_stick_fractions() {
    // A law whose static force is ten times the measured breakaway
    // (Stribeck, 1.0 N falling to 0.9 N) simulated on the recording: the
    // slider sticks through the whole 20 s window, a stick fraction of
    // 1.000 against the recording's 0.95, a difference under the 0.05
    // pass threshold. (A slider sliding steadily at the puller's 42 µm/s,
    // thirty times slower than the stick threshold, reads the same: this
    // is how the double exponential once fitted to these data passed.)
    // The verdict must fail it: the recording has cycles and the
    // simulation none.
    use frictionlab::identify::FittedBranch;
    let dir = crate::common::scratch("spring_slider_stuck");
    let mut model = identified_first_minute(&dir);
    let n = model.negative.clone().unwrap();
    let params: std::collections::BTreeMap<String, f64> =
        [("ts", -1.0), ("td", -0.9), ("vs", 1e-3)]
            .map(|(k, v)| (k.to_string(), v))
            .into();
    model.negative = Some(FittedBranch {
        form: stribeck::FORM,
        stderr: params.keys().map(|k| (k.clone(), Some(1e-6))).collect(),
        params,
        correlation: Default::default(),
        warnings: Vec::new(),
        selection: None,
        static_limit: None,
        ..n
    });
    let (report, m) = compare_first_minute(&model, 20.0);
    let (a, b) = (
        m.stick_fraction.measured.unwrap(),
        m.stick_fraction.simulated.unwrap(),
    );
    assert!(b > 0.99 && (b - a).abs() < 0.05, "{a} vs {b}");
    assert!(m.breakaway_interval_s.measured.is_some());
    assert!(
        m.breakaway_interval_s.simulated.is_none(),
        "{:?}",
        m.breakaway_interval_s
    );
    let stick = criterion(&report, "stick fraction");
    assert_eq!(stick["grade"], "fail", "{stick}");
    assert!(
        stick["note"]
            .as_str()
            .unwrap()
            .contains("the simulation none"),
        "{stick}"
    );
    assert_eq!(report.metrics["verdict"], "fail");
}
