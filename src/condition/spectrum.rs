//! The dominant frequency of a signal: Welch's averaged periodogram (Hann
//! windows, half overlap; Welch, IEEE Trans. Audio Electroacoust. 15, 70,
//! 1967) and the peak refined by a parabola through the log power of the
//! three bins about it (Gaussian interpolation, accurate to a few
//! hundredths of a bin for a Hann window).

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

/// The longest segment, samples.
const MAX_SEGMENT: usize = 1 << 16;

/// Welch's power estimate of `x` (its mean removed per segment) at the
/// bins k·fs/len of segments of `len` samples, k = 0..len/2.
pub fn welch(x: &[f64], len: usize) -> Vec<f64> {
    let mut power = vec![0.0; len / 2 + 1];
    if len < 4 || x.len() < len {
        return power;
    }
    let fft = FftPlanner::<f64>::new().plan_fft_forward(len);
    let window: Vec<f64> = (0..len)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / len as f64).cos())
        .collect();
    let mut buf = vec![Complex::new(0.0, 0.0); len];
    let step = len / 2;
    let mut start = 0;
    while start + len <= x.len() {
        let seg = &x[start..start + len];
        let mean = seg.iter().sum::<f64>() / len as f64;
        for ((b, &v), &w) in buf.iter_mut().zip(seg).zip(&window) {
            *b = Complex::new((v - mean) * w, 0.0);
        }
        fft.process(&mut buf);
        for (p, b) in power.iter_mut().zip(&buf) {
            *p += b.norm_sqr();
        }
        start += step;
    }
    power
}

/// The frequency, Hz, of the largest peak of `x`'s Welch spectrum above
/// the lowest bins (a drift's), for samples `dt_s` apart: segments of the
/// largest power of two that gives at least 8 of them (at most 2¹⁶
/// samples). `None` for fewer than 64 samples or a flat signal.
pub fn dominant_frequency(x: &[f64], dt_s: f64) -> Option<f64> {
    if x.len() < 64 || dt_s.is_nan() || dt_s <= 0.0 {
        return None;
    }
    let mut len = 16usize;
    while len * 2 <= x.len() / 4 && len * 2 <= MAX_SEGMENT {
        len *= 2;
    }
    let p = welch(x, len);
    // Bins 0–2 hold the mean and a drift's leakage through the window.
    let (k, &peak) = p
        .iter()
        .enumerate()
        .skip(3)
        .take(p.len().saturating_sub(4))
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    if peak.is_nan() || peak <= 0.0 {
        return None;
    }
    let (a, b, c) = (
        p[k - 1].max(1e-300).ln(),
        peak.ln(),
        p[k + 1].max(1e-300).ln(),
    );
    let denom = a - 2.0 * b + c;
    let shift = if denom < 0.0 {
        0.5 * (a - c) / denom
    } else {
        0.0
    };
    Some((k as f64 + shift.clamp(-0.5, 0.5)) / (len as f64 * dt_s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sine_in_noise_has_its_frequency() {
        // 78.3 Hz (between bins) at 2 kHz, buried in white noise of twice
        // its amplitude, over a slow drift: within 0.2 % (the bin is
        // 2000/4096 = 0.49 Hz, 0.6 % of the frequency; the interpolation
        // does better).
        let mut noise = crate::acquire::emulate::Noise::new(4);
        let dt = 5e-4;
        let x: Vec<f64> = (0..40_000)
            .map(|i| {
                let t = i as f64 * dt;
                (2.0 * std::f64::consts::PI * 78.3 * t).sin() + 2.0 * noise.gaussian() + 0.5 * t
            })
            .collect();
        let f = dominant_frequency(&x, dt).unwrap();
        assert!((f - 78.3).abs() < 0.002 * 78.3, "{f}");
    }

    #[test]
    fn welch_keeps_the_power_of_a_sine_in_its_bin() {
        // A sine on bin 8 exactly: all its power in bins 7–9 (Hann).
        let len = 256;
        let x: Vec<f64> = (0..4 * len)
            .map(|i| (2.0 * std::f64::consts::PI * 8.0 * i as f64 / len as f64).sin())
            .collect();
        let p = welch(&x, len);
        let total: f64 = p.iter().sum();
        assert!((p[7] + p[8] + p[9]) / total > 0.999999, "{:?}", &p[..12]);
    }

    #[test]
    fn too_short_or_flat_has_no_frequency() {
        assert!(dominant_frequency(&[1.0; 63], 1e-3).is_none());
        assert!(dominant_frequency(&[1.0; 1000], 1e-3).is_none());
    }
}
