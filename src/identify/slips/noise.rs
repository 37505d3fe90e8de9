//! Robust statistics, spikes and the noise model of the step statistic.

use super::*;

// ---------------------------------------------------------------------------
// Robust statistics

pub(super) fn median_of(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

/// Standard deviation of N(0, 1) clipped at ±4: √(1 − 8·φ(4)/(2Φ(4) − 1)).
pub(super) const CLIPPED_SD_AT_4: f64 = 0.999_465;

/// Robust standard deviation: 1.4826·MAD to start (the mean absolute
/// deviation when more than half the values coincide, as on quantised
/// signals), then the standard deviation of the values within 4 of them,
/// corrected for the clipping, to convergence. Smooth in the data, unlike
/// the MAD of quantised values.
pub(super) fn robust_sd(values: &[f64]) -> f64 {
    if values.len() < 2 {
        return 0.0;
    }
    let mut v = values.to_vec();
    let med = median_of(&mut v);
    let mut dev: Vec<f64> = values.iter().map(|x| (x - med).abs()).collect();
    let mut sd = MAD_TO_SIGMA * median_of(&mut dev);
    if sd == 0.0 {
        sd = dev.iter().sum::<f64>() / dev.len() as f64 * (PI / 2.0).sqrt();
    }
    if sd == 0.0 {
        return 0.0;
    }
    let mut centre = med;
    for _ in 0..20 {
        let (mut k, mut sum, mut sum2) = (0usize, 0.0, 0.0);
        for &x in values {
            let d = x - centre;
            if d.abs() <= 4.0 * sd {
                k += 1;
                sum += d;
                sum2 += d * d;
            }
        }
        if k < 2 {
            break;
        }
        let m = sum / k as f64;
        let next = (sum2 / k as f64 - m * m).max(0.0).sqrt() / CLIPPED_SD_AT_4;
        centre += m;
        let done = (next - sd).abs() <= 1e-9 * sd;
        sd = next;
        if done || sd == 0.0 {
            break;
        }
    }
    sd
}

pub(super) fn differences(x: &[f64]) -> Vec<f64> {
    x.windows(2).map(|w| w[1] - w[0]).collect()
}

pub(super) fn log2_floor(w: usize) -> usize {
    (usize::BITS - 1 - w.max(1).leading_zeros()) as usize
}

pub(super) fn relative(x: &[f64], v: f64, dt: f64) -> Vec<f64> {
    x.iter()
        .enumerate()
        .map(|(i, &xi)| xi - v * dt * i as f64)
        .collect()
}

// ---------------------------------------------------------------------------
// Spikes

/// Marks one- and two-sample excursions that stand more than `limit` above
/// both neighbours or below both.
pub(super) fn find_spikes(s: &[f64], limit: f64) -> Vec<bool> {
    let n = s.len();
    let mut spike = vec![false; n];
    for i in 1..n - 1 {
        let (l, c, r) = (s[i - 1], s[i], s[i + 1]);
        if c - l.max(r) > limit || l.min(r) - c > limit {
            spike[i] = true;
        }
    }
    // Pairs: both samples beyond both neighbours by half the limit (so that
    // a lone spike does not drag a neighbour in), and the pair's mean beyond
    // the neighbours' by the limit (that difference has the standard
    // deviation σ in white noise).
    for i in 1..n.saturating_sub(2) {
        let (l, a, b, r) = (s[i - 1], s[i], s[i + 1], s[i + 2]);
        let excess = 0.5 * (a + b) - 0.5 * (l + r);
        let above = a.min(b) - l.max(r) > 0.5 * limit;
        let below = l.min(r) - a.max(b) > 0.5 * limit;
        if (above || below) && excess.abs() > limit {
            spike[i] = true;
            spike[i + 1] = true;
        }
    }
    // The ends have one neighbour: judge them against the next two, which
    // must agree with each other.
    for (i, a, b) in [(0, 1, 2), (n - 1, n - 2, n - 3)] {
        let (c, p, q) = (s[i], s[a], s[b]);
        if (p - q).abs() < limit && (c - p.max(q) > limit || p.min(q) - c > limit) {
            spike[i] = true;
        }
    }
    spike
}

// ---------------------------------------------------------------------------
// The noise model of the step statistic

pub(super) struct Noise {
    pub(super) sigma: f64,
    /// κ for windows of 2^k … 2^(k+1) − 1 samples.
    pub(super) kappa: Vec<f64>,
}

impl Noise {
    /// Standard error of the difference of a `wl`- and a `wr`-sample mean.
    pub(super) fn se(&self, wl: usize, wr: usize) -> f64 {
        let k = log2_floor(wl.min(wr)).min(self.kappa.len() - 1);
        self.sigma * self.kappa[k] * (1.0 / wl as f64 + 1.0 / wr as f64).sqrt()
    }
}

/// Prefix sums of `s` minus a reference level (for precision).
pub(super) struct Prefix {
    pub(super) sum: Vec<f64>,
    pub(super) reference: f64,
}

impl Prefix {
    pub(super) fn new(s: &[f64]) -> Prefix {
        let mut sum = Vec::with_capacity(s.len() + 1);
        let mut acc = 0.0;
        sum.push(0.0);
        let reference = s[0];
        for &v in s {
            acc += v - reference;
            sum.push(acc);
        }
        Prefix { sum, reference }
    }

    pub(super) fn len(&self) -> usize {
        self.sum.len() - 1
    }

    /// Mean of `lo..hi` less the reference level.
    pub(super) fn mean(&self, lo: usize, hi: usize) -> f64 {
        (self.sum[hi] - self.sum[lo]) / (hi - lo) as f64
    }
}
