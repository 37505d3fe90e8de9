//! Fits of several recordings of one rig ([`fit_output_error_many`]).

use super::*;

/// The twins' puller speeds: the surface at −42 µm/s, −0.3 mm/s and
/// −1.1 mm/s in the puller's frame (a factor 26 between the slowest and
/// the fastest).
const BELTS: [f64; 3] = [-42e-6, -3e-4, -1.1e-3];

/// Each recording's displacement noise: the slowest the quietest, the
/// fastest twice as noisy as the single-recording twins.
const SIGMAS: [f64; 3] = [0.5e-6, 0.7e-6, 1.0e-6];

fn slider_at(belt: f64) -> PhysicalRig {
    PhysicalRig {
        belt_speed_m_per_s: belt,
        ..slider()
    }
}

/// The exact motion at each belt speed, long enough for `count` cycles
/// after two of transient.
fn speed_twins(truth: Branch, count: usize) -> Vec<Truth> {
    BELTS
        .iter()
        .map(|&belt| {
            // A cycle lasts about 6 µm/|vb| of stick (the spring's
            // stretch from the slip's end to the next breakaway) plus the
            // slip.
            let cycle = 7e-6 / belt.abs() / DT + 25.0;
            let n = ((count + 4) as f64 * cycle) as usize;
            simulate_truth(&slider_at(belt), &block_law(truth), DT, n)
        })
        .collect()
}

#[test]
fn the_speed_twins_stick_slip_at_every_belt_speed() {
    // At every belt speed: stick-slip, slips of 5–20 samples, and the
    // slip speeds grow with the belt speed (so that the recordings
    // together see more of the curve than any one).
    let truth = stribeck_truth();
    let twins = speed_twins(truth, 12);
    let mut peaks = Vec::new();
    for (t, belt) in twins.iter().zip(BELTS) {
        assert!(t.onsets.len() >= 15, "{belt}: {} onsets", t.onsets.len());
        let slips: Vec<usize> = t
            .breakaways
            .iter()
            .zip(t.onsets.iter().skip_while(|&&o| o < t.breakaways[0]))
            .map(|(&b, &o)| o - b)
            .collect();
        let stick = t.breakaways[3] - t.onsets.iter().find(|&&o| o > t.breakaways[2]).unwrap();
        eprintln!(
            "belt {:.0} µm/s: slips of {}–{} samples, sticks of {stick} samples, peak slip speed {:.2} mm/s",
            1e6 * belt,
            slips.iter().min().unwrap(),
            slips.iter().max().unwrap(),
            1e3 * t.peak_speed
        );
        for slip in slips {
            assert!((5..=20).contains(&slip), "{belt}: slip of {slip} samples");
        }
        peaks.push(t.peak_speed);
    }
    assert!(peaks.windows(2).all(|w| w[1] > w[0]), "{peaks:?}");
}

/// The noisy recordings `picks` of the speed twins, their cycles (`count`
/// after two of transient, restarted at the stick onsets) and the largest
/// slip speed over them.
fn speed_recordings(
    twins: &[Truth],
    picks: &[usize],
    count: usize,
    rng: &mut Rng,
) -> (Vec<Vec<f64>>, Vec<Vec<Cycle>>, f64) {
    let mut xs = Vec::new();
    let mut cycles = Vec::new();
    let mut peak = 0.0f64;
    for &i in picks {
        let t = &twins[i];
        let x = noisy(&t.x, SIGMAS[i], rng);
        let points: Vec<(usize, [f64; 4])> = window(t, count)
            .iter()
            .map(|&k| (k, [x[k], BELTS[i], 0.0, 0.0]))
            .collect();
        cycles.push(Cycle::between(&points));
        xs.push(x);
        peak = peak.max(t.peak_speed);
    }
    (xs, cycles, peak)
}

fn recordings<'a>(
    picks: &[usize],
    xs: &'a [Vec<f64>],
    cycles: &'a [Vec<Cycle>],
) -> Vec<OeRecording<'a>> {
    picks
        .iter()
        .zip(xs.iter().zip(cycles))
        .map(|(&i, (x, c))| OeRecording {
            rig: slider_at(BELTS[i]),
            data: Measurement {
                dt_s: DT,
                x_m: x,
                y_m: None,
                counted: None,
            },
            cycles: c,
        })
        .collect()
}

#[test]
fn two_belt_speeds_fitted_jointly_recover_the_law_over_both() {
    // The slowest and the fastest belt (a factor 26), 10 cycles each, a
    // start 20 % off: the law within 3 % (static) and 5 % (curve) of |Ts|
    // over the union of the slip speeds, the peak of the fast recording's,
    // which the slow one alone never reaches. Measured: Ts 0.006 % and
    // 0.021 %, curve 0.50 % and 0.43 % over 0…3.52 mm/s; the slow
    // recording alone (slips up to 1.33 mm/s) 0.010 % and 0.21 %, curve
    // 0.55 % and 3.5 % over the same speeds.
    let truth = stribeck_truth();
    let twins = speed_twins(truth, 10);
    let picks = [0, 2];
    for seed in [41, 42] {
        let mut rng = Rng(seed);
        let (xs, cycles, peak) = speed_recordings(&twins, &picks, 10, &mut rng);
        let recs = recordings(&picks, &xs, &cycles);
        let start = perturbed(&truth, 0.2, &mut rng);
        let fit = fit_output_error_many(
            &recs,
            BranchRole::Mirror,
            BranchRole::Free(start),
            &OutputErrorOptions::default(),
        )
        .unwrap();
        let b = fit.negative.as_ref().unwrap();
        let (e_ts, e_curve) = errors(&fitted_branch(b), &truth, peak);
        eprintln!(
            "joint fit seed {seed}: Ts error {:.3} %, curve error over 0…{:.2} mm/s {:.3} %, weights {:?}, rmse {:?} µm, warnings {:?}",
            100.0 * e_ts,
            1e3 * peak,
            100.0 * e_curve,
            fit.recordings.iter().map(|r| r.weight).collect::<Vec<_>>(),
            fit.recordings
                .iter()
                .map(|r| 1e6 * r.displacement_rmse_m)
                .collect::<Vec<_>>(),
            fit.warnings
        );
        assert!(e_ts < 0.03 && e_curve < 0.05, "Ts {e_ts}, curve {e_curve}");
        // For the record: the slow recording alone, over the same union.
        let alone = fit_output_error_many(
            &recs[..1],
            BranchRole::Mirror,
            BranchRole::Free(start),
            &OutputErrorOptions::default(),
        )
        .unwrap();
        let (a_ts, a_curve) = errors(
            &fitted_branch(alone.negative.as_ref().unwrap()),
            &truth,
            peak,
        );
        eprintln!(
            "slow recording alone, seed {seed}: Ts error {:.3} %, curve error over 0…{:.2} mm/s {:.3} % (its own slips reach {:.2} mm/s)",
            100.0 * a_ts,
            1e3 * peak,
            100.0 * a_curve,
            1e3 * twins[picks[0]].peak_speed
        );
        // One report per recording, each cycle named by its recording.
        assert_eq!(fit.recordings.len(), 2);
        assert_eq!(fit.cycle_reports.len(), cycles[0].len() + cycles[1].len());
        assert!(fit.cycle_reports[..cycles[0].len()]
            .iter()
            .all(|r| r.recording == 0));
        assert!(fit.cycle_reports[cycles[0].len()..]
            .iter()
            .enumerate()
            .all(|(i, r)| r.recording == 1 && r.cycle == i));
        for (r, i) in fit.recordings.iter().zip(picks) {
            assert_eq!(r.belt_speed_m_per_s, BELTS[i]);
            // Each recording's residuals are its own noise.
            assert!(
                (r.displacement_rmse_m / SIGMAS[i] - 1.0).abs() < 0.15,
                "{}: rmse {}",
                BELTS[i],
                r.displacement_rmse_m
            );
        }
        // The weights are the noise variances' ratios, estimated: the
        // median absolute deviation of the overlapping third differences
        // of the fast recording's 270 samples estimates σ to about 10 %,
        // σ² to 20 % (measured: −26 % and +10 % for the two seeds), so a
        // 2σ bound is 40 %.
        let expected = (SIGMAS[0] / SIGMAS[2]).powi(2);
        assert!(
            (fit.recordings[1].weight / expected - 1.0).abs() < 0.4,
            "{} vs {expected}",
            fit.recordings[1].weight
        );
    }
}

#[test]
fn recordings_of_different_rigs_or_bad_recordings_are_named() {
    let truth = stribeck_truth();
    let x = vec![0.0; 200];
    let good = [Cycle {
        start: 10,
        end: 150,
        state: [0.0, BELT, 0.0, 0.0],
        breakaway_n: None,
    }];
    fn rec<'a>(rig: PhysicalRig, x: &'a [f64], cycles: &'a [Cycle]) -> OeRecording<'a> {
        OeRecording {
            rig,
            data: Measurement {
                dt_s: DT,
                x_m: x,
                y_m: None,
                counted: None,
            },
            cycles,
        }
    }
    let run = |recs: &[OeRecording<'_>]| {
        fit_output_error_many(
            recs,
            BranchRole::Mirror,
            BranchRole::Free(truth),
            &OutputErrorOptions::default(),
        )
        .unwrap_err()
    };
    assert_eq!(run(&[]), OutputErrorError::NoRecordings);
    let stiffer = PhysicalRig {
        k1_n_per_m: 2.0 * SPRING,
        ..slider()
    };
    let e = run(&[rec(slider(), &x, &good), rec(stiffer, &x, &good)]);
    assert!(
        matches!(
            e,
            OutputErrorError::RigMismatch {
                recording: 1,
                field: "k1_n_per_m",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("recording 1"), "{e}");
    // A different belt speed is allowed; a bad cycle in the second
    // recording is named with its recording.
    let late = [Cycle {
        start: 190,
        end: 250,
        ..good[0]
    }];
    let e = run(&[rec(slider(), &x, &good), rec(slider_at(-3e-4), &x, &late)]);
    match &e {
        OutputErrorError::InRecording { recording, source } => {
            assert_eq!(*recording, 1);
            assert!(
                matches!(**source, OutputErrorError::InvalidCycle { cycle: 0, .. }),
                "{source}"
            );
        }
        other => panic!("{other}"),
    }
    assert!(e.to_string().starts_with("recording 1: cycle 0"), "{e}");
}
