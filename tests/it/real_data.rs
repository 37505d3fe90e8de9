//! A real stick-slip recording made by others: the first 60 s of the ENS
//! Lyon paper-on-paper spring–slider (`fixtures/colas2019/`, Colas et al.,
//! Phys. Rev. E 2019, CeCILL-B), a block-only rig seen from the puller.
//! The chain's answers are checked against the raw signal read by an
//! independent route: a running median and force drops, no filter, no
//! differentiation.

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
    // Tolerances: the two routes count the smallest slips differently (a
    // filtered velocity against a median-filtered force drop), so event
    // counts and periods agree to 15 % (measured 8.6 % and 11 %). The static
    // level is the same quantity both ways: 2 % (measured 0.5 %). The raw
    // kinetic level assumes a symmetric half-oscillation about a constant
    // kinetic force, which the fitted velocity dependence contradicts at the
    // few-percent level: 5 % (measured 2.9 %).
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    assert!(
        rel(seg.slip_events as f64, n as f64) < 0.15,
        "{} vs {n}",
        seg.slip_events
    );
    assert!(rel(period, raw_period) < 0.15, "{period} vs {raw_period}");
    assert!(rel(mu_s, raw_mu_s) < 0.02, "μs {mu_s} vs {raw_mu_s}");
    assert!(rel(mu_k, raw_mu_k) < 0.05, "μk {mu_k} vs {raw_mu_k}");
    assert!(mu_s > mu_k, "static above kinetic");
    assert!(
        s.despiked[0] > 0,
        "the recording's impulsive noise is despiked"
    );
}
