//! The staircase's steps: candidates from the two-sample statistic at
//! every gap and window scale, strongest first, each localised where no
//! stronger one of its round was taken, sweep after sweep until none is
//! new.

use super::*;

#[derive(Debug, Clone, Copy)]
pub(super) struct Candidate {
    pub(super) z: f64,
    pub(super) a: usize,
    pub(super) g: usize,
    pub(super) wl: usize,
    pub(super) wr: usize,
}

/// The windows searched: 2, 4, … up to the cap, the cap included.
pub(super) fn window_scales(settings: &SlipSettings) -> Vec<usize> {
    let cap = settings.max_window_samples;
    let mut w = Vec::new();
    let mut k = 2;
    while k < cap {
        if k >= settings.min_plateau_samples {
            w.push(k);
        }
        k *= 2;
    }
    w.push(cap);
    w
}

/// The share of positions at which s steps by the detection threshold
/// between the adjacent windows of the shortest scale (no gap): near 1
/// where s has no plateau at all, about (slip + two windows)/cycle on a
/// staircase.
pub(super) fn step_density(s: &[f64], noise: &Noise, settings: &SlipSettings) -> f64 {
    let w = window_scales(settings)[0];
    let n = s.len();
    if n < 2 * w + 1 {
        return 0.0;
    }
    let prefix = Prefix::new(s);
    let limit = settings.threshold * noise.se(w, w);
    let stepping = (w..=n - w)
        .filter(|&a| (prefix.mean(a, a + w) - prefix.mean(a - w, a)).abs() >= limit)
        .count();
    stepping as f64 / (n - 2 * w + 1) as f64
}

/// Segments of plateau between sorted events.
pub(super) fn segments(n: usize, events: &[(usize, usize)]) -> Vec<(usize, usize)> {
    let mut out = Vec::with_capacity(events.len() + 1);
    let mut lo = 0;
    for &(s, e) in events {
        out.push((lo, s));
        lo = e;
    }
    out.push((lo, n));
    out
}

/// Plateaus for slope and noise estimates: the segments, each shrunk by
/// one sample next to an event (whose bounds are known to about a sample).
pub(super) fn plateaus(n: usize, events: &[(usize, usize)]) -> Vec<(usize, usize)> {
    segments(n, events)
        .into_iter()
        .map(|(lo, hi)| {
            let lo = if lo > 0 { lo + 1 } else { lo };
            let hi = if hi < n { hi.saturating_sub(1) } else { hi };
            (lo, hi.max(lo))
        })
        .collect()
}

/// The duration of the clear slips (|jump| ≥ [`CLEAR_SIGMAS`]·σ; at
/// least three of them): their median, in samples.
pub(super) fn typical_duration(events: &[Scored], sigma: f64) -> Option<usize> {
    let mut d: Vec<usize> = events
        .iter()
        .filter(|e| e.jump.abs() >= CLEAR_SIGMAS * sigma)
        .map(|e| e.end - e.start)
        .collect();
    if d.len() < 3 {
        return None;
    }
    let mid = d.len() / 2;
    Some(*d.select_nth_unstable(mid).1)
}

pub(super) fn detect(
    s: &[f64],
    noise: &Noise,
    settings: &SlipSettings,
    typical: Option<usize>,
) -> Vec<(usize, usize)> {
    let n = s.len();
    let detector = Detector {
        s,
        prefix: Prefix::new(s),
        noise,
        settings,
        typical,
    };
    let gaps = gaps_to_try(settings, typical);
    let windows = window_scales(settings);
    let mut events: Vec<(usize, usize)> = Vec::new();
    let mut taken = Taken {
        core_mark: vec![0u32; n],
        span_mark: vec![0u32; n],
        stamp: 0,
        failed: std::collections::HashSet::new(),
    };
    for _sweep in 0..MAX_SWEEPS {
        let mut found_in_sweep = 0;
        for &g in &gaps {
            for (wi, &w) in windows.iter().enumerate() {
                let previous_w = if wi == 0 { 0 } else { windows[wi - 1] };
                let mut dirty = segments(n, &events);
                loop {
                    let candidates = detector.candidates(&dirty, g, w, previous_w);
                    if candidates.is_empty() {
                        break;
                    }
                    let new_events = detector.round(&mut taken, &events, &candidates, g);
                    if new_events.is_empty() {
                        break;
                    }
                    found_in_sweep += new_events.len();
                    events.extend(new_events.iter().copied());
                    events.sort_unstable();
                    // Only the segments next to new events changed.
                    dirty = segments(n, &events)
                        .into_iter()
                        .filter(|&(lo, hi)| new_events.iter().any(|&(a, b)| hi == a || lo == b))
                        .collect();
                }
            }
        }
        if found_in_sweep == 0 {
            break;
        }
    }
    events
}

/// The gaps tried, from [`GAPS`]. Slips are fast compared with sticks and
/// last about as long as each other: once the strong ones are known (their
/// `typical` duration), a candidate longer than three of them is a slow
/// drift, not a slip (a strong slow slip is still found at a short gap and
/// located in full).
pub(super) fn gaps_to_try(settings: &SlipSettings, typical: Option<usize>) -> Vec<usize> {
    let longest_gap = typical.map_or(settings.max_slip_samples, |d| {
        (3 * d).max(8).min(settings.max_slip_samples)
    });
    GAPS.iter().copied().filter(|&g| g <= longest_gap).collect()
}

/// A detection's inputs: the relative displacement `s` and its prefix
/// sums, the noise, the settings and the slips' typical duration.
pub(super) struct Detector<'a> {
    s: &'a [f64],
    prefix: Prefix,
    noise: &'a Noise,
    settings: &'a SlipSettings,
    typical: Option<usize>,
}

/// What a detection has taken: the samples of each round's events and
/// their windows' cores (`core_mark`) and spans (`span_mark`), marked with
/// the round's `stamp`; and the candidates whose fit failed in a segment.
pub(super) struct Taken {
    core_mark: Vec<u32>,
    span_mark: Vec<u32>,
    stamp: u32,
    failed: std::collections::HashSet<(usize, usize, usize, usize)>,
}

impl Detector<'_> {
    /// The candidates of gap `g` and window `w` (the scale before it
    /// `previous_w`) in the `dirty` segments, strongest first.
    fn candidates(
        &self,
        dirty: &[(usize, usize)],
        g: usize,
        w: usize,
        previous_w: usize,
    ) -> Vec<Candidate> {
        let mut candidates = Vec::new();
        for &(lo, hi) in dirty {
            scan(
                &self.prefix,
                lo,
                hi,
                g,
                w,
                previous_w,
                self.settings.min_plateau_samples,
                self.noise,
                self.settings,
                &mut candidates,
            );
        }
        candidates.sort_by(|a, b| b.z.abs().total_cmp(&a.z.abs()));
        candidates
    }

    /// One round over the `candidates` of gap `g`, strongest first: each
    /// localised within its segment of `events`, unless the round has
    /// already taken its place; returns the new events.
    fn round(
        &self,
        taken: &mut Taken,
        events: &[(usize, usize)],
        candidates: &[Candidate],
        g: usize,
    ) -> Vec<(usize, usize)> {
        let (s, settings) = (self.s, self.settings);
        let n = s.len();
        let minp = settings.min_plateau_samples;
        taken.stamp += 1;
        let stamp = taken.stamp;
        let mut new_events: Vec<(usize, usize)> = Vec::new();
        for c in candidates {
            let core = c.a..c.a + g.max(1);
            let span = c.a - c.wl..c.a + g + c.wr;
            if core.clone().any(|i| taken.span_mark[i] == stamp)
                || span.clone().any(|i| taken.core_mark[i] == stamp)
            {
                continue;
            }
            let segment = segment_of(events, n, c.a);
            let c = &narrowed(&self.prefix, c, segment, minp);
            // The fit may not reach into what this round has
            // already taken.
            let reach = 4 * settings.max_slip_samples + 512;
            let left = (segment.0.max(c.a.saturating_sub(reach))..c.a)
                .rev()
                .find(|&i| taken.core_mark[i] == stamp)
                .map_or(segment.0, |i| i + 1);
            let right = (c.a + c.g..segment.1.min(c.a + c.g + reach))
                .find(|&i| taken.core_mark[i] == stamp)
                .unwrap_or(segment.1);
            let segment = (left, right);
            // A candidate whose fit failed in this segment fails
            // again: do not pay for it twice.
            let key = (c.a, c.g, segment.0, segment.1);
            if taken.failed.contains(&key) {
                continue;
            }
            let Some(ev) = localise(s, segment, c, self.noise.sigma, settings, self.typical) else {
                taken.failed.insert(key);
                continue;
            };

            // The event and the windows that found it are
            // taken for this round.
            taken.core_mark[core.start.min(ev.0)..core.end.max(ev.1)].fill(stamp);
            taken.span_mark[span.start.min(ev.0)..span.end.max(ev.1)].fill(stamp);
            new_events.push(ev);
        }
        new_events
    }
}

/// The candidate moved to the CUSUM maximum of its span widened by its
/// windows on either side: the two-sample statistic with every sample of
/// that stretch on either side of the gap.
/// With fixed windows the statistic can peak between two steps that both
/// reach into the windows; the CUSUM maximum of a piecewise-constant signal
/// lies at one of its steps (Venkatraman, 1992; the narrowest-over-threshold
/// idea of Baranowski, Chen & Fryzlewicz, JRSS-B 2019).
pub(super) fn narrowed(
    prefix: &Prefix,
    c: &Candidate,
    (seg_lo, seg_hi): (usize, usize),
    minp: usize,
) -> Candidate {
    // The span and as much again on either side (within the segment): a
    // weak step just outside the windows that found it is still caught.
    let lo = seg_lo.max(c.a.saturating_sub(2 * c.wl));
    let hi = seg_hi.min(c.a + c.g + 2 * c.wr);
    let mut best = *c;
    let mut best_z = 0.0;
    for a in lo + minp..=hi - minp - c.g {
        let (nl, nr) = ((a - lo) as f64, (hi - a - c.g) as f64);
        let d = prefix.mean(a + c.g, hi) - prefix.mean(lo, a);
        let z = d * c.z.signum() / (1.0 / nl + 1.0 / nr).sqrt();
        if z > best_z {
            best_z = z;
            best = Candidate {
                a,
                wl: a - lo,
                wr: hi - a - c.g,
                ..*c
            };
        }
    }
    best
}

/// The segment of plateau holding sample `i`.
pub(super) fn segment_of(events: &[(usize, usize)], n: usize, i: usize) -> (usize, usize) {
    let k = events.partition_point(|&(s, _)| s <= i);
    let lo = if k == 0 { 0 } else { events[k - 1].1 };
    let hi = if k < events.len() { events[k].0 } else { n };
    (lo, hi)
}

/// Step statistics at gap `g` and window `w` for every position of the
/// segment `lo..hi`; those at or above the threshold go to `out`. Positions
/// whose windows the previous (shorter) window already covered whole are
/// skipped: their statistic is the same.
#[allow(clippy::too_many_arguments)]
pub(super) fn scan(
    prefix: &Prefix,
    lo: usize,
    hi: usize,
    g: usize,
    w: usize,
    previous_w: usize,
    minp: usize,
    noise: &Noise,
    settings: &SlipSettings,
    out: &mut Vec<Candidate>,
) {
    if hi < lo + 2 * minp + g {
        return;
    }
    let p = &prefix.sum;
    // Full windows on both sides: one standard error for all.
    let full_limit = settings.threshold * noise.se(w, w) * w as f64;
    for a in lo + minp..=hi - minp - g {
        let (left, right) = (a - lo, hi - a - g);
        if previous_w >= left && previous_w >= right {
            continue;
        }
        let (wl, wr) = (w.min(left), w.min(right));
        if wl == w && wr == w {
            // (Σ right − Σ left) against threshold·se·w, no division.
            let d = (p[a + g + w] - p[a + g]) - (p[a] - p[a - w]);
            if d.abs() >= full_limit {
                let z = d / (w as f64 * noise.se(w, w));
                out.push(Candidate { z, a, g, wl, wr });
            }
            continue;
        }
        let d = prefix.mean(a + g, a + g + wr) - prefix.mean(a - wl, a);
        let z = d / noise.se(wl, wr);
        if z.abs() >= settings.threshold {
            out.push(Candidate { z, a, g, wl, wr });
        }
    }
}
