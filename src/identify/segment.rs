//! Stick/slip classification of a conditioned recording: a velocity
//! threshold derived from the noise floor, minimum durations, the
//! intervals, the stick-slip period and the static force at each
//! breakaway.

use serde::Serialize;

use crate::model::Phase;

/// A run of samples in one phase, `start..end` (sample indices).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    pub motion: Phase,
    pub start: usize,
    pub end: usize,
    pub start_s: f64,
    pub duration_s: f64,
}

/// How samples are classified.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SegmentSettings {
    /// |v_rel| at or below which a sample sticks, m/s; derived from the
    /// noise floor when `None`.
    pub threshold_m_per_s: Option<f64>,
    /// Shorter stick runs are slip, shorter slip runs stick, s.
    pub min_stick_s: f64,
    pub min_slip_s: f64,
    /// Half-width, in samples, of the window about each stick→slip
    /// transition where the breakaway force is the force's extreme in the
    /// direction of the slip (0: the last stick sample). A filtered
    /// velocity crosses the threshold only after the force has begun to
    /// drop, so the last stick sample underestimates the static force.
    pub peak_window: usize,
}

impl Default for SegmentSettings {
    fn default() -> SegmentSettings {
        SegmentSettings {
            threshold_m_per_s: None,
            min_stick_s: 0.005,
            min_slip_s: 0.005,
            peak_window: 0,
        }
    }
}

/// The classification and what it says about the motion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Segmentation {
    #[serde(skip)]
    pub motion: Vec<Phase>,
    pub threshold_m_per_s: f64,
    /// Robust standard deviation of v_rel while sticking, m/s.
    pub noise_floor_m_per_s: f64,
    #[serde(skip)]
    pub intervals: Vec<Interval>,
    pub stick_fraction: f64,
    /// Stick→slip transitions.
    pub slip_events: usize,
    /// Mean and standard deviation of the time between breakaways, s.
    pub period_s: Option<f64>,
    pub period_std_s: Option<f64>,
    /// The friction force at the end of each stick interval followed by
    /// slip, by the direction of that slip.
    pub breakaway_positive: Vec<f64>,
    pub breakaway_negative: Vec<f64>,
    /// The duration of the stick before each of those breakaways, s.
    pub stick_before_positive_s: Vec<f64>,
    pub stick_before_negative_s: Vec<f64>,
    /// The time of each of those breakaways, s on the recording's clock.
    pub breakaway_positive_t_s: Vec<f64>,
    pub breakaway_negative_t_s: Vec<f64>,
    /// Every slip run, in time order.
    #[serde(skip)]
    pub events: Vec<SlipRun>,
}

/// One slip run of a classification.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SlipRun {
    pub start: usize,
    pub end: usize,
    pub phase: Phase,
    /// The whole stick before it, s (`None` when the recording starts in
    /// it or it follows another slip).
    pub stick_before_s: Option<f64>,
    /// The breakaway force into it, N (with the stick before it).
    pub breakaway: Option<f64>,
    /// A slip the displacement's staircase also shows (a step of its
    /// plateaus): a real slip, however short, never a filter's ringing.
    pub confirmed: bool,
}

impl SlipRun {
    /// The samples it gives a fit with a smear of `guard` samples: `guard`
    /// dropped at each end, but for a confirmed slip never more than a
    /// third of it ([`event_guard`]), so that every real slip gives the fit
    /// its middle; an unconfirmed run shorter than both guards gives
    /// nothing (the filter's ringing at a transition).
    pub fn fit_range(&self, guard: usize) -> std::ops::Range<usize> {
        let d = self.end - self.start;
        let g = if self.confirmed {
            event_guard(d, guard)
        } else {
            guard
        };
        let lo = self.start + g;
        lo..self.end.saturating_sub(g).max(lo)
    }

    /// How many samples [`SlipRun::fit_range`] holds.
    pub fn fit_samples(&self, guard: usize) -> usize {
        self.fit_range(guard).len()
    }
}

/// The fit samples of the slip runs in direction `which`, each with the
/// number of its run (its stick-slip cycle), as [`SlipRun::fit_range`].
pub fn fit_samples_by_event(runs: &[SlipRun], which: Phase, guard: usize) -> Vec<(usize, usize)> {
    runs.iter()
        .enumerate()
        .filter(|(_, r)| r.phase == which)
        .flat_map(|(k, r)| r.fit_range(guard).map(move |i| (i, k)))
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    *m
}

/// The noise floor of v_rel: the robust standard deviation (1.4826·MAD)
/// of the samples in a window about zero, starting at a quarter of the
/// belt speed and widened until the noise sits well inside it (σ below a
/// third of the window). Rigs whose sensors are noisy compared with the
/// belt speed (a slow puller, fast slips) thus get a floor from their
/// noise, not from the belt.
pub fn noise_floor(v_rel: &[f64], belt: f64) -> f64 {
    let largest = v_rel.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let mut window = 0.25 * belt.abs();
    while window > 0.0 {
        let near: Vec<f64> = v_rel.iter().copied().filter(|v| v.abs() < window).collect();
        if near.len() >= 20 {
            let m = median(near.clone());
            let sigma = 1.4826 * median(near.iter().map(|v| (v - m).abs()).collect());
            if sigma < window / 3.0 {
                return sigma;
            }
        }
        if window > largest {
            break;
        }
        window *= 2.0;
    }
    f64::NAN
}

fn runs(motion: &[Phase]) -> Vec<(Phase, usize, usize)> {
    let mut out: Vec<(Phase, usize, usize)> = Vec::new();
    for (i, &m) in motion.iter().enumerate() {
        match out.last_mut() {
            Some(last) if last.0 == m => last.2 = i + 1,
            _ => out.push((m, i, i + 1)),
        }
    }
    out
}

/// Classifies each sample of `v_rel` (m/s, spacing `dt_s`) as stick or
/// slip, with the belt speed `belt` for the noise-floor estimate, and
/// collects intervals, period and breakaway forces from `friction`.
pub fn segment(
    v_rel: &[f64],
    friction: &[f64],
    t0_s: f64,
    dt_s: f64,
    belt: f64,
    settings: &SegmentSettings,
) -> Segmentation {
    let (motion, threshold, floor) = classify(v_rel, dt_s, belt, settings);
    summarise(
        motion,
        friction,
        t0_s,
        dt_s,
        threshold,
        floor,
        settings,
        &[],
    )
}

/// The per-sample phase by the velocity threshold (with the minimum
/// durations applied), the threshold and the noise floor it came from.
pub fn classify(
    v_rel: &[f64],
    dt_s: f64,
    belt: f64,
    settings: &SegmentSettings,
) -> (Vec<Phase>, f64, f64) {
    let floor = noise_floor(v_rel, belt);
    // Five robust standard deviations, never below 0.2 % of the belt speed.
    let threshold = settings.threshold_m_per_s.unwrap_or_else(|| {
        let derived = if floor.is_finite() {
            5.0 * floor
        } else {
            0.05 * belt.abs()
        };
        derived.max(0.002 * belt.abs())
    });
    let mut motion: Vec<Phase> = v_rel.iter().map(|&v| Phase::of(v, threshold)).collect();
    let min_stick = (settings.min_stick_s / dt_s).round() as usize;
    let min_slip = (settings.min_slip_s / dt_s).round() as usize;
    // Short stick runs inside slip are slip (a velocity zero crossing, not
    // sticking); then short slip runs are stick (noise excursions).
    for (m, start, end) in runs(&motion) {
        if m == Phase::Stick && end - start < min_stick && start > 0 && end < motion.len() {
            for i in start..end {
                motion[i] = if v_rel[i] >= 0.0 {
                    Phase::SlipPositive
                } else {
                    Phase::SlipNegative
                };
            }
        }
    }
    for (m, start, end) in runs(&motion) {
        if m != Phase::Stick && end - start < min_slip && start > 0 && end < motion.len() {
            for x in &mut motion[start..end] {
                *x = Phase::Stick;
            }
        }
    }
    (motion, threshold, floor)
}

/// Intervals, period and breakaway forces of a classification. A slip run
/// that holds one of `onsets` (start, end, force) takes that breakaway
/// force (the stick's force extrapolated to the slip's onset) instead of
/// the extreme of the filtered force about the transition.
#[allow(clippy::too_many_arguments)]
pub fn summarise(
    motion: Vec<Phase>,
    friction: &[f64],
    t0_s: f64,
    dt_s: f64,
    threshold: f64,
    floor: f64,
    settings: &SegmentSettings,
    onsets: &[(usize, usize, f64)],
) -> Segmentation {
    let runs = runs(&motion);
    let intervals: Vec<Interval> = runs
        .iter()
        .map(|&(motion, start, end)| Interval {
            motion,
            start,
            end,
            start_s: t0_s + start as f64 * dt_s,
            duration_s: (end - start) as f64 * dt_s,
        })
        .collect();
    let mut events: Vec<SlipRun> = runs
        .iter()
        .filter(|r| r.0 != Phase::Stick)
        .map(|&(phase, start, end)| SlipRun {
            start,
            end,
            phase,
            stick_before_s: None,
            breakaway: None,
            confirmed: false,
        })
        .collect();
    let b = breakaways(&runs, &mut events, friction, (t0_s, dt_s), settings, onsets);
    let slip_events = runs
        .windows(2)
        .filter(|p| p[0].0 == Phase::Stick && p[1].0 != Phase::Stick)
        .count();
    let (period_s, period_std_s) = period(&b.times);
    let stick = motion.iter().filter(|&&m| m == Phase::Stick).count();
    Segmentation {
        stick_fraction: stick as f64 / motion.len().max(1) as f64,
        motion,
        threshold_m_per_s: threshold,
        noise_floor_m_per_s: floor,
        intervals,
        slip_events,
        period_s,
        period_std_s,
        breakaway_positive: b.positive,
        breakaway_negative: b.negative,
        stick_before_positive_s: b.stick_positive,
        stick_before_negative_s: b.stick_negative,
        breakaway_positive_t_s: b.t_positive,
        breakaway_negative_t_s: b.t_negative,
        events,
    }
}

/// The breakaways of whole stick intervals: their times, and by the
/// direction of the slip that follows, their forces, the sticks'
/// durations and the times.
struct Breakaways {
    times: Vec<f64>,
    positive: Vec<f64>,
    negative: Vec<f64>,
    stick_positive: Vec<f64>,
    stick_negative: Vec<f64>,
    t_positive: Vec<f64>,
    t_negative: Vec<f64>,
}

/// The breakaway at the end of every stick interval that starts after the
/// recording does (so that it is a whole interval) and ends in slip, each
/// also recorded on its slip run in `events`: the force extrapolated to
/// the slip's onset in `onsets` when there is one, else the friction's peak
/// next to it.
fn breakaways(
    runs: &[(Phase, usize, usize)],
    events: &mut [SlipRun],
    friction: &[f64],
    (t0_s, dt_s): (f64, f64),
    settings: &SegmentSettings,
    onsets: &[(usize, usize, f64)],
) -> Breakaways {
    let mut b = Breakaways {
        times: Vec::new(),
        positive: Vec::new(),
        negative: Vec::new(),
        stick_positive: Vec::new(),
        stick_negative: Vec::new(),
        t_positive: Vec::new(),
        t_negative: Vec::new(),
    };
    let mut next_onset = 0;
    // The slip runs in order: runs[r] is slip run number `slip` below.
    let mut slip = 0;
    for (r, pair) in runs.windows(2).enumerate() {
        let ((m0, s0, e0), (m1, _, e1)) = (pair[0], pair[1]);
        if r == 0 && m0 != Phase::Stick {
            slip += 1;
        }
        if m1 == Phase::Stick {
            continue;
        }
        let this = slip;
        slip += 1;
        if m0 == Phase::Stick && s0 > 0 {
            let at = t0_s + e0 as f64 * dt_s;
            b.times.push(at);
            while next_onset < onsets.len() && onsets[next_onset].1 <= e0 {
                next_onset += 1;
            }
            let extrapolated = onsets.get(next_onset).filter(|o| o.0 < e1).map(|o| o.2);
            let f =
                extrapolated.unwrap_or_else(|| peak_force(friction, e0, m1, settings.peak_window));
            let stick_s = (e0 - s0) as f64 * dt_s;
            events[this].stick_before_s = Some(stick_s);
            events[this].breakaway = Some(f);
            if m1 == Phase::SlipPositive {
                b.positive.push(f);
                b.stick_positive.push(stick_s);
                b.t_positive.push(at);
            } else {
                b.negative.push(f);
                b.stick_negative.push(stick_s);
                b.t_negative.push(at);
            }
        }
    }
    b
}

/// The friction's peak within `peak_window` samples of the stick's end
/// `e0`, in the direction of the slip `m1` that follows.
fn peak_force(friction: &[f64], e0: usize, m1: Phase, peak_window: usize) -> f64 {
    let (lo, hi) = (
        e0.saturating_sub(peak_window.max(1)),
        (e0 + peak_window).min(friction.len()),
    );
    let window = &friction[lo..hi];
    if m1 == Phase::SlipPositive {
        window.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    } else {
        window.iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// The mean time between successive breakaways and its standard
/// deviation; `None` for fewer than two.
fn period(breakaway_times: &[f64]) -> (Option<f64>, Option<f64>) {
    let gaps: Vec<f64> = breakaway_times.windows(2).map(|w| w[1] - w[0]).collect();
    if gaps.is_empty() {
        (None, None)
    } else {
        let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
        let var = gaps.iter().map(|g| (g - mean).powi(2)).sum::<f64>()
            / gaps.len().max(2).saturating_sub(1) as f64;
        (Some(mean), Some(var.sqrt()))
    }
}

/// Samples of slip in direction `which` at least `guard` samples away from
/// any stick/slip boundary and from both ends of the recording: the filter
/// smears transitions (and its start-up and run-out) over about that many
/// samples, and the force there is neither static nor kinetic.
pub fn slip_samples(motion: &[Phase], which: Phase, guard: usize) -> Vec<usize> {
    slip_samples_by_event(motion, which, guard)
        .into_iter()
        .map(|(i, _)| i)
        .collect()
}

/// The samples dropped at each end of a slip of `duration` samples for a
/// filter smear of `guard`: the smear, but never more than a third of the
/// slip, so that every slip keeps at least its middle third (a one- or
/// two-sample slip is kept whole).
pub fn event_guard(duration: usize, guard: usize) -> usize {
    guard.min(duration / 3)
}

/// As [`slip_samples`], each sample with the number of its slip run (its
/// stick-slip cycle), counted from 0 over the recording.
pub fn slip_samples_by_event(motion: &[Phase], which: Phase, guard: usize) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for (k, (m, start, end)) in runs(motion)
        .into_iter()
        .filter(|r| r.0 != Phase::Stick)
        .enumerate()
    {
        if m != which {
            continue;
        }
        let lo = start + guard;
        let hi = end.saturating_sub(guard);
        out.extend((lo..hi.max(lo)).map(|i| (i, k)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_square_wave_of_velocity_segments_exactly() {
        // 1 kHz, belt 0.03 m/s: 100 ms stick (v_rel = 0 ± tiny noise), 50 ms
        // slip+ (v_rel = 0.05), repeated 10 times.
        let mut v_rel = Vec::new();
        let mut friction = Vec::new();
        for c in 0..10 {
            for i in 0..100 {
                v_rel.push(1e-5 * (((c * 100 + i) * 7919 % 13) as f64 - 6.0));
                friction.push(i as f64 * 0.01);
            }
            for _ in 0..50 {
                v_rel.push(0.05);
                friction.push(-1.0);
            }
        }
        let s = segment(
            &v_rel,
            &friction,
            0.0,
            1e-3,
            0.03,
            &SegmentSettings::default(),
        );
        assert_eq!(s.slip_events, 10);
        // Breakaways at 0.1, 0.25, …: the first stick starts at sample 0 and
        // is not a whole interval, so 9 breakaways, period 0.15 s exactly.
        assert_eq!(s.breakaway_positive.len(), 9);
        assert!((s.period_s.unwrap() - 0.15).abs() < 1e-12);
        assert!(s.period_std_s.unwrap() < 1e-12);
        assert!(s
            .breakaway_positive
            .iter()
            .all(|&f| (f - 0.99).abs() < 1e-12));
        assert!((s.stick_fraction - 1000.0 / 1500.0).abs() < 1e-12);
        assert!(s.threshold_m_per_s < 0.01 && s.threshold_m_per_s >= 6e-5);
        let used = slip_samples(&s.motion, Phase::SlipPositive, 5);
        assert_eq!(used.len(), 10 * 50 - 10 * 10);
    }

    #[test]
    fn the_noise_floor_comes_from_the_noise_when_it_exceeds_the_belt_speed() {
        // A slow puller (42 µm/s) with velocity noise σ = 3e−5 m/s: the
        // window widens until it holds the noise. Deterministic Gaussian
        // samples by Box–Muller from a fixed sequence.
        let sigma = 3e-5;
        let mut v = Vec::new();
        let mut state: u64 = 0x2545_F491_4F6C_DD1D;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        for _ in 0..20_000 {
            let (u, w) = (uniform(), uniform());
            v.push(sigma * (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * w).cos());
        }
        let floor = noise_floor(&v, -42e-6);
        assert!((floor / sigma - 1.0).abs() < 0.1, "floor {floor}");
        // A belt rig with tiny noise keeps the first window.
        let quiet: Vec<f64> = v.iter().map(|x| x * 1e-3).collect();
        assert!((noise_floor(&quiet, 0.0333) / (sigma * 1e-3) - 1.0).abs() < 0.1);
    }

    #[test]
    fn short_runs_are_merged() {
        // A 2-sample slip blip inside stick and a 2-sample stick blip inside
        // slip, with 5 ms minimum durations at 1 kHz.
        let mut v_rel = vec![0.0; 100];
        v_rel.extend(vec![0.05; 100]);
        v_rel[40] = 0.05;
        v_rel[41] = 0.05;
        v_rel[150] = 0.0;
        v_rel[151] = 0.0;
        let s = segment(
            &v_rel,
            &vec![0.0; 200],
            0.0,
            1e-3,
            0.03,
            &SegmentSettings::default(),
        );
        assert_eq!(s.intervals.len(), 2, "{:?}", s.intervals);
        assert_eq!(s.intervals[0].end, 100);
    }
}
