//! Locating a slip (plateau, raised-cosine transition, plateau), scoring
//! and pruning the events, and the stick velocity and noise they imply.

use super::*;

// ---------------------------------------------------------------------------
// Location: plateau, raised-cosine transition, plateau

#[derive(Debug, Clone, Copy)]
pub(super) struct Fit {
    pub(super) t0: f64,
    pub(super) t1: f64,
    pub(super) level: f64,
    pub(super) jump: f64,
    pub(super) sse: f64,
}

pub(super) fn raised_cosine(t: f64, t0: f64, t1: f64) -> f64 {
    if t <= t0 {
        0.0
    } else if t >= t1 {
        1.0
    } else {
        0.5 * (1.0 - (PI * (t - t0) / (t1 - t0)).cos())
    }
}

/// Least-squares plateau–transition–plateau fit of `y` for onset `t0` and
/// arrest `t1` (local sample units); prefix sums `p`, `p2` of y and y².
pub(super) fn transition_sse(y: &[f64], p: &[f64], p2: &[f64], t0: f64, t1: f64) -> Fit {
    let len = y.len();
    let i0 = ((t0.floor() + 1.0).max(0.0) as usize).min(len);
    let i1 = (t1.ceil().max(0.0) as usize).clamp(i0, len);
    let (mut sf, mut sff, mut sfy) = (0.0, 0.0, 0.0);
    if i1 > i0 {
        // cos(π(i − t0)/(t1 − t0)) for consecutive i by rotation: one cos
        // and sin per fit, not one per sample.
        let step = PI / (t1 - t0);
        let (cs, ss) = (step.cos(), step.sin());
        let phase = step * (i0 as f64 - t0);
        let (mut c, mut sn) = (phase.cos(), phase.sin());
        for &yi in &y[i0..i1] {
            let f = 0.5 * (1.0 - c);
            sf += f;
            sff += f * f;
            sfy += f * yi;
            (c, sn) = (c * cs - sn * ss, sn * cs + c * ss);
        }
    }
    let n_right = (len - i1) as f64;
    let sum_right = p[len] - p[i1];
    let n = len as f64;
    let sf = sf + n_right;
    let sff = sff + n_right;
    let sfy = sfy + sum_right;
    let (sy, syy) = (p[len], p2[len]);
    let det = n * sff - sf * sf;
    if det <= 1e-12 * n * n {
        return Fit {
            t0,
            t1,
            level: sy / n,
            jump: 0.0,
            sse: f64::INFINITY,
        };
    }
    let level = (sff * sy - sf * sfy) / det;
    let jump = (n * sfy - sf * sy) / det;
    Fit {
        t0,
        t1,
        level,
        jump,
        sse: syy - level * sy - jump * sfy,
    }
}

/// The best fit with t0, t1 in `[b0, b1]`, `shortest` ≤ t1 − t0 ≤
/// `longest`: a grid, then two finer grids about the best point.
pub(super) fn fit_transition(y: &[f64], b0: f64, b1: f64, shortest: f64, longest: f64) -> Fit {
    let mut p = Vec::with_capacity(y.len() + 1);
    let mut p2 = Vec::with_capacity(y.len() + 1);
    let (mut a, mut a2) = (0.0, 0.0);
    p.push(0.0);
    p2.push(0.0);
    for &v in y {
        a += v;
        a2 += v * v;
        p.push(a);
        p2.push(a2);
    }
    let mut h = ((b1 - b0) / 24.0).max(0.25);
    let mut best = Fit {
        t0: b0,
        t1: b0,
        level: 0.0,
        jump: 0.0,
        sse: f64::INFINITY,
    };
    let (mut lo0, mut hi0, mut lo1, mut hi1) = (b0, b1, b0, b1);
    for _level in 0..3 {
        let mut t0 = lo0;
        while t0 <= hi0 + 1e-9 {
            let mut t1 = (t0 + shortest).max(lo1);
            let top = hi1.min(t0 + longest);
            while t1 <= top + 1e-9 {
                // The grid's round-off must not step past the bounds.
                let f = transition_sse(y, &p, &p2, t0.min(b1), t1.min(b1));
                if f.sse < best.sse {
                    best = f;
                }
                t1 += h;
            }
            t0 += h;
        }
        lo0 = (best.t0 - h).max(b0);
        hi0 = (best.t0 + h).min(b1);
        lo1 = (best.t1 - h).max(b0);
        hi1 = (best.t1 + h).min(b1);
        h /= 4.0;
    }
    best
}

/// Locates the slip of candidate `c` in the segment `lo..hi`: the samples
/// strictly between the fitted onset and arrest (at least one), leaving
/// `min_plateau_samples` of plateau on each side. `None` when the fit finds
/// no step in the candidate's direction.
pub(super) fn localise(
    s: &[f64],
    (lo, hi): (usize, usize),
    c: &Candidate,
    sigma: f64,
    settings: &SlipSettings,
    typical: Option<usize>,
) -> Option<(usize, usize)> {
    let minp = settings.min_plateau_samples;
    let longest = settings.max_slip_samples as f64;
    let mut ext = (2 * c.g).clamp(16, settings.max_slip_samples.max(16));
    // The fit's plateaus end where they stop being plateaus.
    let (mut left, mut right) = (lo, hi);
    for _ in 0..64 {
        if c.a < left + minp || c.a + c.g + minp > right {
            return None;
        }
        // Onset at or after the last plateau sample left + minp − 1,
        // arrest at or before the first plateau sample after, right − minp.
        let (b0_min, b1_max) = ((left + minp - 1) as f64, (right - minp) as f64);
        let b0 = (c.a as f64 - 1.0 - ext as f64).max(b0_min);
        let b1 = ((c.a + c.g) as f64 + ext as f64).min(b1_max);
        // Enough plateau to pin the levels, not so much that the
        // neighbouring slips of short sticks fall into it.
        let pad = (ext / 2).clamp(16, 128);
        let f_lo = (b0.floor() as usize + 1).saturating_sub(pad).max(left);
        let f_hi = (b1.ceil() as usize + pad).min(right);
        if b1 < b0 || f_hi < f_lo + 2 {
            return None;
        }
        let mut y: Vec<f64> = s[f_lo..f_hi].to_vec();
        let reference = y[0];
        for v in &mut y {
            *v -= reference;
        }
        let (l0, l1) = (b0 - f_lo as f64, b1 - f_lo as f64);
        let mut fit = fit_transition(&y, l0, l1, 0.0, longest);
        // Outliers (spikes inside a fast slip stand above neither
        // neighbour and survive despiking): set them to the fit, refit.
        let mut changed = false;
        for (i, v) in y.iter_mut().enumerate() {
            let model = fit.level + fit.jump * raised_cosine(i as f64, fit.t0, fit.t1);
            if (*v - model).abs() > REFIT_SIGMAS * sigma {
                *v = model;
                changed = true;
            }
        }
        if changed {
            fit = fit_transition(&y, l0, l1, 0.0, longest);
        }
        // A weak slip cannot fix its own duration: hold it to that of the
        // strong ones, within a factor 1.5 (a spring–slider's slips last
        // about π/ω whatever their size).
        if let Some(d) = typical {
            if fit.jump.abs() < STRONG_SIGMAS * sigma {
                return localise_weak(s, (left, right), c, sigma, settings, d);
            }
        }
        let at_lo = fit.t0 <= l0 + 0.5 && b0 > b0_min;
        let at_hi = fit.t1 >= l1 - 0.5 && b1 < b1_max;
        if (at_lo || at_hi) && ext < settings.max_slip_samples {
            ext *= 2;
            continue;
        }
        match settle(&fit, c, &y, f_lo, (lo, hi), sigma, settings) {
            Settled::Slip(slip) => return slip,
            Settled::Left(at) => left = at,
            Settled::Right(at) => right = at,
        }
    }
    None
}

/// Locates a weak slip (jump below [`STRONG_SIGMAS`]·σ) of the typical
/// duration `d` (within a factor 1.5): the candidate's own CUSUM position
/// is the better guide, so the onset is sought within 2d of it, with long
/// plateaus (the levels of a weak step need many samples) and no widening.
pub(super) fn localise_weak(
    s: &[f64],
    (lo, hi): (usize, usize),
    c: &Candidate,
    sigma: f64,
    settings: &SlipSettings,
    d: usize,
) -> Option<(usize, usize)> {
    let minp = settings.min_plateau_samples;
    let reach = 2 * d.max(2);
    let (mut left, mut right) = (lo, hi);
    for _ in 0..16 {
        if c.a < left + minp || c.a + c.g + minp > right {
            return None;
        }
        let (b0_min, b1_max) = ((left + minp - 1) as f64, (right - minp) as f64);
        let b0 = (c.a as f64 - 1.0 - reach as f64).max(b0_min);
        let b1 = ((c.a + c.g) as f64 + reach as f64).min(b1_max);
        let pad = (4 * d).clamp(64, 256);
        let f_lo = (b0.floor() as usize + 1).saturating_sub(pad).max(left);
        let f_hi = (b1.ceil() as usize + pad).min(right);
        if b1 < b0 || f_hi < f_lo + 2 {
            return None;
        }
        let reference = s[f_lo];
        let mut y: Vec<f64> = s[f_lo..f_hi].iter().map(|v| v - reference).collect();
        let (l0, l1) = (b0 - f_lo as f64, b1 - f_lo as f64);
        let dd = d as f64;
        let longest = (1.5 * dd).min(settings.max_slip_samples as f64);
        let mut fit = fit_transition(&y, l0, l1, dd / 1.5, longest);
        let mut changed = false;
        for (i, v) in y.iter_mut().enumerate() {
            let model = fit.level + fit.jump * raised_cosine(i as f64, fit.t0, fit.t1);
            if (*v - model).abs() > REFIT_SIGMAS * sigma {
                *v = model;
                changed = true;
            }
        }
        if changed {
            fit = fit_transition(&y, l0, l1, dd / 1.5, longest);
        }
        match settle(&fit, c, &y, f_lo, (lo, hi), sigma, settings) {
            Settled::Slip(slip) => return slip,
            Settled::Left(at) => left = at,
            Settled::Right(at) => right = at,
        }
    }
    None
}

/// What a fitted transition says of its region ([`localise`],
/// [`localise_weak`]).
pub(super) enum Settled {
    /// The slip's samples, or none: the fit is not a step of the
    /// candidate's sign, or it ends too near the region's edges.
    Slip(Option<(usize, usize)>),
    /// A plateau of the fit holds a step of its own: it reaches into
    /// another slip (short sticks between long slips), so the region ends
    /// there (its new left or right end) and is fitted again.
    Left(usize),
    Right(usize),
}

/// The slip `fit` (of `y` = the region's samples from `f_lo`, levelled)
/// gives for candidate `c` in the region `(lo, hi)`.
pub(super) fn settle(
    fit: &Fit,
    c: &Candidate,
    y: &[f64],
    f_lo: usize,
    (lo, hi): (usize, usize),
    sigma: f64,
    settings: &SlipSettings,
) -> Settled {
    let minp = settings.min_plateau_samples;
    if !fit.sse.is_finite() || fit.jump == 0.0 || fit.jump.signum() != c.z.signum() {
        return Settled::Slip(None);
    }
    let i0 = ((fit.t0.floor() + 1.0).max(0.0) as usize).min(y.len());
    let i1 = (fit.t1.ceil().max(0.0) as usize).clamp(i0 + 1, y.len());
    if let Some(k) = inner_step(&y[..i0], sigma, minp, settings.threshold) {
        return Settled::Left(f_lo + k);
    }
    if let Some(k) = inner_step(&y[i1..], sigma, minp, settings.threshold) {
        return Settled::Right(f_lo + i1 + k);
    }
    let (start, end) = (f_lo + i0, f_lo + i1);
    if start < lo + minp || end + minp > hi {
        return Settled::Slip(None);
    }
    Settled::Slip(Some((start, end)))
}

/// The CUSUM maximum of `y` (pieces of at least `minp` samples) if it is a
/// step of at least `threshold` white-noise standard errors: the index of
/// the first sample after it.
pub(super) fn inner_step(y: &[f64], sigma: f64, minp: usize, threshold: f64) -> Option<usize> {
    let n = y.len();
    if n < 2 * minp || sigma <= 0.0 {
        return None;
    }
    let total: f64 = y.iter().sum();
    let mut head = y[..minp - 1].iter().sum::<f64>();
    let mut best = (0.0, 0);
    for a in minp..=n - minp {
        head += y[a - 1];
        let (nl, nr) = (a as f64, (n - a) as f64);
        let d = (total - head) / nr - head / nl;
        let z = d.abs() / (sigma * (1.0 / nl + 1.0 / nr).sqrt());
        if z > best.0 {
            best = (z, a);
        }
    }
    (best.0 >= threshold).then_some(best.1)
}

// ---------------------------------------------------------------------------
// Scores, pruning

#[derive(Debug, Clone, Copy)]
pub(super) struct Scored {
    pub(super) start: usize,
    pub(super) end: usize,
    pub(super) before: f64,
    pub(super) after: f64,
    pub(super) jump: f64,
    pub(super) n_before: usize,
    pub(super) n_after: usize,
    pub(super) score: f64,
}

pub(super) fn score(
    prefix: &Prefix,
    events: &[(usize, usize)],
    noise: &Noise,
    settings: &SlipSettings,
) -> Vec<Scored> {
    let n = prefix.len();
    let cap = settings.max_window_samples;
    let reference = prefix.reference;
    (0..events.len())
        .map(|k| {
            let (start, end) = events[k];
            let prev_end = if k == 0 { 0 } else { events[k - 1].1 };
            let next_start = if k + 1 < events.len() {
                events[k + 1].0
            } else {
                n
            };
            let lo = prev_end.max(start.saturating_sub(cap));
            let hi = next_start.min(end + cap);
            let (nb, na) = (start.saturating_sub(lo), hi.saturating_sub(end));
            if nb < settings.min_plateau_samples || na < settings.min_plateau_samples {
                return Scored {
                    start,
                    end,
                    before: f64::NAN,
                    after: f64::NAN,
                    jump: 0.0,
                    n_before: nb,
                    n_after: na,
                    score: 0.0,
                };
            }
            let before = prefix.mean(lo, start) + reference;
            let after = prefix.mean(end, hi) + reference;
            let jump = after - before;
            Scored {
                start,
                end,
                before,
                after,
                jump,
                n_before: nb,
                n_after: na,
                score: jump.abs() / noise.se(nb, na),
            }
        })
        .collect()
}

/// Removes the weakest event while any scores below the threshold; the
/// neighbours of a removed event are then judged with longer plateaus.
pub(super) fn prune(
    s: &[f64],
    mut events: Vec<(usize, usize)>,
    noise: &Noise,
    settings: &SlipSettings,
) -> Vec<Scored> {
    let prefix = Prefix::new(s);
    loop {
        let scored = score(&prefix, &events, noise, settings);
        let weakest = scored
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.score.total_cmp(&b.1.score));
        match weakest {
            Some((k, e)) if e.score < settings.threshold => {
                events.remove(k);
            }
            _ => return scored,
        }
    }
}

// ---------------------------------------------------------------------------
// Stick velocity, noise, κ

/// The common slope of x over the plateaus, each with its own level, and
/// its standard error, in m/s. Plateaus of fewer than 3 samples are left
/// out; with no plateau left, the slope of the whole recording.
pub(super) fn stick_velocity(x: &[f64], plateaus: &[(usize, usize)], dt: f64) -> (f64, f64) {
    let (mut stt, mut stx) = (0.0, 0.0);
    let mut parts = Vec::new();
    let mut count = 0usize;
    for &(lo, hi) in plateaus {
        if hi < lo + 3 {
            continue;
        }
        let m = (hi - lo) as f64;
        let tbar = (m - 1.0) / 2.0;
        let xbar = x[lo..hi].iter().sum::<f64>() / m;
        let (mut tt, mut tx, mut xx) = (0.0, 0.0, 0.0);
        for (j, &xi) in x[lo..hi].iter().enumerate() {
            let (dt_, dx) = (j as f64 - tbar, xi - xbar);
            tt += dt_ * dt_;
            tx += dt_ * dx;
            xx += dx * dx;
        }
        stt += tt;
        stx += tx;
        parts.push((tt, tx, xx));
        count += hi - lo;
    }
    if parts.is_empty() || stt == 0.0 {
        return stick_velocity(x, &[(0, x.len())], dt);
    }
    let b = stx / stt;
    let sse: f64 = parts
        .iter()
        .map(|&(tt, tx, xx)| (xx - 2.0 * b * tx + b * b * tt).max(0.0))
        .sum();
    let dof = count.saturating_sub(parts.len() + 1).max(1) as f64;
    let sd = (sse / dof / stt).sqrt();
    (b / dt, sd / dt)
}

/// Plateaus cut wherever they still hold a step of at least
/// [`HIDDEN_STEP_Z`] standard errors (binary segmentation by the CUSUM
/// maximum, pieces of at least `minp` samples; the standard errors carry
/// κ, so slow drift along a long plateau is not taken for a step). Every slip raises s, so a
/// slip missed inside a plateau, or part of a weak slip left at a plateau's
/// end by its uncertain location, would tilt that plateau's slope the same
/// way every time; cut out, it biases nothing.
pub(super) fn split_hidden_steps(
    s: &[f64],
    plateaus: &[(usize, usize)],
    noise: &Noise,
    minp: usize,
) -> Vec<(usize, usize)> {
    let prefix = Prefix::new(s);
    let mut out = Vec::with_capacity(plateaus.len());
    let mut stack: Vec<(usize, usize)> = plateaus.iter().rev().copied().collect();
    while let Some((lo, hi)) = stack.pop() {
        let mut best = (0.0, 0);
        if hi >= lo + 2 * minp && noise.sigma > 0.0 {
            for a in lo + minp..=hi - minp {
                let d = prefix.mean(a, hi) - prefix.mean(lo, a);
                let z = d.abs() / noise.se(a - lo, hi - a);
                if z > best.0 {
                    best = (z, a);
                }
            }
        }
        if best.0 >= HIDDEN_STEP_Z {
            stack.push((best.1, hi));
            stack.push((lo, best.1));
        } else {
            out.push((lo, hi));
        }
    }
    out
}

/// The stick velocity and its standard error: the common slope of x over
/// the plateaus between the strong events (score ≥
/// [`VELOCITY_BOUND_SCORE`]), each shrunk by a sample next to them and cut
/// at every step it still holds ([`split_hidden_steps`]).
///
/// The cuts are found on s = x − v·t, and a plateau tilted by an error in v
/// is cut where the noise happens to continue the tilt most, which flattens
/// the pieces towards that v; so cutting and fitting alternate until v
/// stands still (cheap: no detection in this loop). Weak events do not
/// bound the plateaus for the same reason (excluding samples chosen on a
/// tilted s flattens it); the cuts take care of them.
pub(super) fn fit_stick_velocity(
    x: &[f64],
    events: &[Scored],
    noise: &Noise,
    minp: usize,
    dt: f64,
    v_start: f64,
) -> (f64, f64) {
    let strong: Vec<(usize, usize)> = events
        .iter()
        .filter(|e| e.score >= VELOCITY_BOUND_SCORE)
        .map(|e| (e.start, e.end))
        .collect();
    let bounded = plateaus(x.len(), &strong);
    let mut v = v_start;
    let mut sd = f64::INFINITY;
    for _ in 0..VELOCITY_ITERATIONS {
        let s = relative(x, v, dt);
        let pieces = split_hidden_steps(&s, &bounded, noise, minp);
        let (v_new, sd_new) = stick_velocity(x, &pieces, dt);
        let done = (v_new - v).abs() <= 0.01 * sd_new;
        v = v_new;
        sd = sd_new;
        if done {
            break;
        }
    }
    (v, sd)
}

/// σ from the first differences inside plateaus, leaving out differences
/// that touch a despiked sample.
pub(super) fn plateau_sigma(x: &[f64], plateaus: &[(usize, usize)], spikes: &[bool]) -> f64 {
    let mut d = Vec::new();
    for &(lo, hi) in plateaus {
        for i in lo..hi.saturating_sub(1) {
            if !spikes[i] && !spikes[i + 1] {
                d.push(x[i + 1] - x[i]);
            }
        }
    }
    if d.len() < 8 {
        d = differences(x);
    }
    robust_sd(&d) / 2f64.sqrt()
}

/// κ(w): measured scatter of two adjacent w-sample plateau means over its
/// white-noise value σ·√(2/w), at least 1 and non-decreasing in w; scales
/// with fewer than 40 measurements inherit the last measured value.
pub(super) fn inflation(
    s: &[f64],
    plateaus: &[(usize, usize)],
    sigma: f64,
    cap: usize,
) -> Vec<f64> {
    let prefix = Prefix::new(s);
    let levels = log2_floor(cap) + 1;
    let mut kappa = vec![1.0; levels];
    let mut last = 1.0_f64;
    for (k, slot) in kappa.iter_mut().enumerate() {
        let w = 1usize << k;
        let stride = (w / 4).max(1);
        let mut d = Vec::new();
        for &(lo, hi) in plateaus {
            if hi < lo + 2 * w {
                continue;
            }
            let mut a = lo + w;
            while a + w <= hi {
                d.push(prefix.mean(a, a + w) - prefix.mean(a - w, a));
                a += stride;
            }
        }
        if d.len() >= 40 && sigma > 0.0 {
            let ratio = robust_sd(&d) / (sigma * (2.0 / w as f64).sqrt());
            last = last.max(ratio);
        }
        *slot = last.max(1.0);
    }
    kappa
}

/// The largest ratio of the Hadamard variance of `s` (second differences
/// of non-overlapping block means, robust) to its white-noise value
/// 6σ²/w, over blocks of 4 to 256 samples with at least 18 blocks.
pub(super) fn hadamard_ratio(s: &[f64], sigma: f64) -> f64 {
    let mut worst = 0.0_f64;
    let mut w = 4;
    while w <= 256 && s.len() / w >= 18 {
        let means: Vec<f64> = s
            .chunks_exact(w)
            .map(|c| c.iter().sum::<f64>() / w as f64)
            .collect();
        let h: Vec<f64> = means.windows(3).map(|m| m[2] - 2.0 * m[1] + m[0]).collect();
        let sd = robust_sd(&h);
        if sigma > 0.0 {
            worst = worst.max(sd * sd / (6.0 * sigma * sigma / w as f64));
        }
        w *= 2;
    }
    worst
}
