//! A measured reciprocating motion cut into strokes: where it moves, in
//! which direction, where it reverses, how far it has travelled since, and
//! how far the friction takes to reach its sliding level after a reversal
//! (the break-away displacement) and how steeply it starts (the presliding
//! stiffness), measured from the data alone.

use serde::{Deserialize, Serialize};

/// The strokes of a motion.
#[derive(Debug, Clone)]
pub struct Strokes {
    /// The speed smoothed over ±`half_window` samples (central difference).
    pub speed: Vec<f64>,
    pub half_window: usize,
    /// +1, −1 where the motion moves, 0 where it stands.
    pub direction: Vec<i8>,
    /// The stroke each sample belongs to (a stroke runs from the first
    /// moving sample of a direction to the next in the other one; samples
    /// before the first motion are in stroke 0).
    pub stroke: Vec<usize>,
    /// |x − x at the stroke's reversal|.
    pub travel: Vec<f64>,
    /// The first sample of each stroke after the first (each reversal).
    pub reversals: Vec<usize>,
    pub count: usize,
    /// The largest speed (the 99th percentile of |speed|).
    pub top_speed: f64,
    /// The position's resolution (the smallest step it takes).
    pub resolution: f64,
}

/// What the force does after each reversal, measured.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Presliding {
    /// The median initial slope of force against travel after a reversal,
    /// over the first 30 % of the swing to the sliding level, N/m.
    pub stiffness_n_per_m: f64,
    /// The median travel after a reversal at which the force has covered
    /// 95 % of its swing to the sliding level, m.
    pub breakaway_m: f64,
    /// The median travel after a reversal at which the force has covered
    /// 99 % of its swing: where sliding starts, m.
    pub sliding_from_m: f64,
    /// Reversals measured (those whose stroke reaches its sliding level).
    pub reversals: usize,
}

/// A percentile (`q` in [0, 1]) of `v` (not empty).
pub(crate) fn percentile(v: &[f64], q: f64) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return f64::NAN;
    }
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * q).round() as usize]
}

/// The strokes of the motion `x` sampled at `t` (uniform).
pub fn strokes(t: &[f64], x: &[f64]) -> Strokes {
    let n = t.len().min(x.len());
    let dt = if n > 1 {
        (t[n - 1] - t[0]) / (n - 1) as f64
    } else {
        1.0
    };
    let steps: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    let nonzero: Vec<f64> = steps.iter().copied().filter(|s| *s > 0.0).collect();
    let resolution = if nonzero.is_empty() {
        0.0
    } else {
        percentile(&nonzero, 0.02)
    };
    let raw_top = if steps.is_empty() {
        0.0
    } else {
        percentile(&steps, 0.99) / dt
    };
    // A half window that brings the resolution's speed noise under 2 % of
    // the top speed.
    let half_window = if raw_top > 0.0 {
        ((resolution / (2.0 * dt * 0.02 * raw_top)).ceil() as usize).clamp(1, 50)
    } else {
        1
    };
    let speed: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(half_window), (i + half_window).min(n - 1));
            if b > a {
                (x[b] - x[a]) / (t[b] - t[a])
            } else {
                0.0
            }
        })
        .collect();
    let abs: Vec<f64> = speed.iter().map(|v| v.abs()).collect();
    let top_speed = if n > 0 { percentile(&abs, 0.99) } else { 0.0 };
    let noise = resolution / (2.0 * half_window as f64 * dt);
    let threshold = (0.05 * top_speed).max(2.0 * noise);
    let direction: Vec<i8> = speed
        .iter()
        .map(|&v| {
            if v.abs() <= threshold || top_speed == 0.0 {
                0
            } else if v > 0.0 {
                1
            } else {
                -1
            }
        })
        .collect();
    let mut stroke = vec![0; n];
    let mut travel = vec![0.0; n];
    let mut reversals = Vec::new();
    let mut current = 0i8;
    let mut id = 0usize;
    let mut origin = if n > 0 { x[0] } else { 0.0 };
    for i in 0..n {
        let d = direction[i];
        if d != 0 && d != current {
            if current != 0 {
                id += 1;
                reversals.push(i);
            }
            current = d;
            // The reversal point: the extreme of x since the last stroke's
            // end, the sample before this first moving one.
            origin = x[i.saturating_sub(1)];
        }
        stroke[i] = id;
        travel[i] = (x[i] - origin).abs();
    }
    Strokes {
        speed,
        half_window,
        direction,
        stroke,
        travel,
        reversals,
        count: id + 1,
        top_speed,
        resolution,
    }
}

impl Strokes {
    /// The force's presliding after each reversal, measured from `force`;
    /// `None` when no stroke reaches its sliding level.
    pub fn presliding(&self, force: &[f64]) -> Option<Presliding> {
        let mut stiffness = Vec::new();
        let mut breakaway = Vec::new();
        let mut settled_at = Vec::new();
        let bounds: Vec<usize> = self
            .reversals
            .iter()
            .copied()
            .chain(std::iter::once(self.stroke.len()))
            .collect();
        for w in bounds.windows(2) {
            let (a, b) = (w[0], w[1]);
            // The stroke's moving samples; its sliding level is the median
            // force over the last fifth of its travel.
            let moving: Vec<usize> = (a..b).filter(|&i| self.direction[i] != 0).collect();
            let Some(&last) = moving.last() else { continue };
            let length = self.travel[last];
            if length <= 0.0 {
                continue;
            }
            let end: Vec<f64> = moving
                .iter()
                .filter(|&&i| self.travel[i] >= 0.8 * length)
                .map(|&i| force[i])
                .collect();
            let level = percentile(&end, 0.5);
            let start = force[a.saturating_sub(1)];
            let swing = level - start;
            if swing == 0.0 || !swing.is_finite() {
                continue;
            }
            let frac = |i: usize| (force[i] - start) / swing;
            let Some(&reach) = moving.iter().find(|&&i| frac(i) >= 0.95) else {
                continue;
            };
            if self.travel[reach] >= 0.8 * length {
                // Never settles before the end: no sliding level.
                continue;
            }
            breakaway.push(self.travel[reach]);
            if let Some(&settled) = moving.iter().find(|&&i| frac(i) >= 0.99) {
                if self.travel[settled] < 0.9 * length {
                    settled_at.push(self.travel[settled]);
                }
            }
            let (mut sxy, mut sxx) = (0.0, 0.0);
            for i in (a..b).take_while(|&i| frac(i) <= 0.3) {
                let d = self.travel[i];
                sxy += d * (force[i] - start).abs();
                sxx += d * d;
            }
            if sxx > 0.0 {
                stiffness.push(sxy / sxx);
            }
        }
        if breakaway.is_empty() || stiffness.is_empty() {
            return None;
        }
        let breakaway_m = percentile(&breakaway, 0.5);
        Some(Presliding {
            stiffness_n_per_m: percentile(&stiffness, 0.5),
            breakaway_m,
            // Where no stroke settles to 1 %, 1.5 break-away displacements.
            sliding_from_m: if settled_at.is_empty() {
                1.5 * breakaway_m
            } else {
                percentile(&settled_at, 0.5)
            },
            reversals: breakaway.len(),
        })
    }
}
