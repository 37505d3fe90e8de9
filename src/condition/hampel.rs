//! Hampel despiking: a running-median outlier filter.
//!
//! Each sample x\[i\] is judged against a window W(i) of `window` = 2h + 1
//! samples:
//!
//! ```text
//! m   = median{ x[j] : j ∈ W(i) }
//! MAD = median{ |x[j] − m| : j ∈ W(i) }
//! x[i] is a spike, and is replaced by m, when |x[i] − m| > t · 1.4826 · MAD
//! ```
//!
//! 1.4826 ≈ 1/Φ⁻¹(3/4) makes 1.4826·MAD a consistent estimate of the
//! standard deviation of Gaussian noise, so the threshold t counts robust
//! standard deviations (Hampel, "The influence curve and its role in robust
//! estimation", JASA 1974; Pearson et al., "Generalized Hampel filters",
//! EURASIP J. Adv. Signal Process. 2016). The rig file spells it
//! `despike = { kind = "hampel", window = 21, threshold = 4.0 }`.
//!
//! # Choices
//!
//! - **Window placement.** W(i) = \[s, s + 2h\] with s = clamp(i − h, 0,
//!   n − window): centred in the interior; the first h + 1 samples are all
//!   judged against the first `window` samples and the last h + 1 against
//!   the last `window` samples. Every sample is thus tested with a full
//!   window, and a spike at index 0 or n − 1 is found. A signal shorter than
//!   `window` is an error.
//! - **Original samples.** Medians and MADs are taken over the input, never
//!   over samples already replaced, so the result does not depend on the
//!   scan direction.
//! - **MAD = 0** (at least h + 1 samples of the window equal the median):
//!   the limit is 0, so every sample that differs from the median is
//!   replaced. On a coarsely quantised signal that sits mostly on one ADC
//!   code, a one-count excursion is therefore replaced.
//! - **What counts as a spike.** Anything narrower than h + 1 samples that
//!   stands out: a pulse of at most h samples in the interior, and a level
//!   segment of at most h samples at either end (a step within the first h
//!   samples replaces the samples before it by the level after it). A step
//!   with at least h + 1 samples on each side is kept, as is any monotone
//!   stretch in the interior (the centre of a monotone window is its median).
//! - **False alarms.** A MAD over few samples is itself noisy, so on white
//!   Gaussian noise the rule flags far more than the 0.006 % of |z| > 4:
//!   about 0.3 % of samples at window 21, threshold 4 (0.07 % at 51, 0.03 %
//!   at 101). They are replaced by the local median, a change of a few
//!   noise standard deviations.
//! - **Ends of a trend.** On a straight ramp the first and last samples lie
//!   h steps from the median of their window while the MAD is about h/2
//!   steps, so with t < 2/1.4826 ≈ 1.35 the end samples of a ramp are
//!   flagged.
//!
//! # Cost
//!
//! The window is kept as a sorted buffer: sliding it by one sample is a
//! binary search and one `copy_within` of at most `window` values, and the
//! MAD is the (h + 1)-th smallest deviation, read off the sorted buffer by
//! merging outwards from the median in h steps. O(n·w) in the worst case with
//! small constants, no allocation beyond the output and one window buffer.

/// 1/Φ⁻¹(3/4): turns a MAD into a standard deviation for Gaussian noise.
pub const MAD_TO_SIGMA: f64 = 1.4826;

/// Errors of the Hampel filter.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum HampelError {
    /// A filter setting is out of range.
    #[error("hampel `{field}`: expected {expected}, got {got}")]
    InvalidSetting {
        /// `window` or `threshold`.
        field: &'static str,
        /// What the setting must be.
        expected: &'static str,
        /// The value given, as text.
        got: String,
    },
    /// The signal has fewer samples than one window.
    #[error("signal of {len} samples is shorter than the hampel window of {window} samples")]
    TooShort {
        /// Number of samples given.
        len: usize,
        /// The window length.
        window: usize,
    },
    /// A sample is NaN or infinite.
    #[error("sample {index} is {value}; expected a finite number")]
    NonFiniteSample {
        /// Index of the first non-finite sample.
        index: usize,
        /// Its value.
        value: f64,
    },
}

/// Hampel filter settings.
///
/// Build it with [`Hampel::new`]; the fields are public for reading and
/// are checked again by [`Hampel::apply`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hampel {
    /// Full window length in samples: odd and at least 3.
    pub window: usize,
    /// Outlier threshold in robust standard deviations: finite and > 0.
    pub threshold: f64,
}

/// The despiked signal and where it was changed.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Despiked {
    /// The signal with every spike replaced by its window median.
    pub values: Vec<f64>,
    /// Indices of the replaced samples, increasing.
    pub replaced: Vec<usize>,
}

impl Despiked {
    /// Number of replaced samples.
    pub fn replaced_count(&self) -> usize {
        self.replaced.len()
    }
}

impl Hampel {
    /// Checked settings.
    ///
    /// # Errors
    ///
    /// [`HampelError::InvalidSetting`] naming `window` if it is even or
    /// below 3, or `threshold` if it is not a finite number > 0.
    pub fn new(window: usize, threshold: f64) -> Result<Hampel, HampelError> {
        check_settings(window, threshold)?;
        Ok(Hampel { window, threshold })
    }

    /// Despikes `x` (see the module documentation for the rule and the
    /// treatment of the ends).
    ///
    /// # Errors
    ///
    /// - [`HampelError::InvalidSetting`] if the fields were set out of range;
    /// - [`HampelError::TooShort`] if `x` has fewer than `window` samples;
    /// - [`HampelError::NonFiniteSample`] naming the first NaN or infinite
    ///   sample.
    pub fn apply(&self, x: &[f64]) -> Result<Despiked, HampelError> {
        check_settings(self.window, self.threshold)?;
        let w = self.window;
        let n = x.len();
        if n < w {
            return Err(HampelError::TooShort { len: n, window: w });
        }
        if let Some((index, &value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(HampelError::NonFiniteSample { index, value });
        }

        let h = w / 2;
        let last_start = n - w;
        let mut sorted = x[..w].to_vec();
        sorted.sort_unstable_by(f64::total_cmp);
        let (mut median, mut limit) = median_and_limit(&sorted, self.threshold);
        let mut start = 0;
        let mut values = x.to_vec();
        let mut replaced = Vec::new();
        for (i, &xi) in x.iter().enumerate() {
            // `s` grows by at most one per sample, so one slide suffices.
            let s = i.saturating_sub(h).min(last_start);
            if s != start {
                slide(&mut sorted, x[start], x[start + w]);
                start = s;
                (median, limit) = median_and_limit(&sorted, self.threshold);
            }
            if (xi - median).abs() > limit {
                values[i] = median;
                replaced.push(i);
            }
        }
        Ok(Despiked { values, replaced })
    }
}

fn check_settings(window: usize, threshold: f64) -> Result<(), HampelError> {
    if window < 3 || window % 2 == 0 {
        return Err(HampelError::InvalidSetting {
            field: "window",
            expected: "an odd number of samples ≥ 3",
            got: window.to_string(),
        });
    }
    if !(threshold.is_finite() && threshold > 0.0) {
        return Err(HampelError::InvalidSetting {
            field: "threshold",
            expected: "a finite number of robust standard deviations > 0",
            got: threshold.to_string(),
        });
    }
    Ok(())
}

/// Median of an odd-length sorted window and the outlier limit
/// `threshold · 1.4826 · MAD`.
fn median_and_limit(sorted: &[f64], threshold: f64) -> (f64, f64) {
    let h = sorted.len() / 2;
    let m = sorted[h];
    // The deviations below the median grow leftwards and those above grow
    // rightwards, so merging the two runs outwards from the median yields
    // the deviations in increasing order; the median itself is the 0th,
    // the MAD the h-th. After j < h steps at most j values are taken from
    // either side, so `lo ≥ 1` and `hi ≤ 2h` hold inside the loop.
    let (mut lo, mut hi) = (h, h + 1);
    let mut mad = 0.0;
    for _ in 0..h {
        let below = m - sorted[lo - 1];
        let above = sorted[hi] - m;
        if below <= above {
            mad = below;
            lo -= 1;
        } else {
            mad = above;
            hi += 1;
        }
    }
    (m, threshold * MAD_TO_SIGMA * mad)
}

/// Replaces `old` by `new` in the sorted window, keeping it sorted.
fn slide(sorted: &mut [f64], old: f64, new: f64) {
    // The window holds the very value leaving it, and all values are
    // finite, so `total_cmp` finds it bit for bit.
    let k = match sorted.binary_search_by(|v| v.total_cmp(&old)) {
        Ok(k) => k,
        Err(_) => unreachable!("the outgoing sample is in the window buffer"),
    };
    let p = sorted.partition_point(|v| v.total_cmp(&new).is_lt());
    if p > k {
        // sorted[k + 1..p] < new: shift them down over `old`.
        sorted.copy_within(k + 1..p, k);
        sorted[p - 1] = new;
    } else {
        // sorted[p..k] ≥ new: shift them up over `old`.
        sorted.copy_within(p..k, p + 1);
        sorted[p] = new;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// xorshift64: deterministic pseudo-random numbers without a dependency.
    struct XorShift(u64);

    impl XorShift {
        fn next_u64(&mut self) -> u64 {
            let mut x = self.0;
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            self.0 = x;
            x
        }
        /// Uniform in [0, 1).
        fn uniform(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
        }
        /// Nearly standard normal but bounded by ±6: Irwin–Hall sum of 12
        /// uniforms.
        fn bounded_normal(&mut self) -> f64 {
            (0..12).map(|_| self.uniform()).sum::<f64>() - 6.0
        }
        /// Standard normal (Box–Muller).
        fn normal(&mut self) -> f64 {
            let u = 1.0 - self.uniform(); // (0, 1]: ln u is finite
            let v = self.uniform();
            (-2.0 * u.ln()).sqrt() * (2.0 * PI * v).cos()
        }
    }

    /// Independent oracle: sort every window from scratch.
    fn brute_force(x: &[f64], window: usize, threshold: f64) -> Despiked {
        let n = x.len();
        let h = window / 2;
        let mut out = Despiked {
            values: x.to_vec(),
            replaced: Vec::new(),
        };
        for i in 0..n {
            let s = i.saturating_sub(h).min(n - window);
            let mut win = x[s..s + window].to_vec();
            win.sort_by(|a, b| a.partial_cmp(b).unwrap());
            let m = win[h];
            let mut dev: Vec<f64> = win.iter().map(|v| (v - m).abs()).collect();
            dev.sort_by(|a, b| a.partial_cmp(b).unwrap());
            let limit = threshold * MAD_TO_SIGMA * dev[h];
            if (x[i] - m).abs() > limit {
                out.values[i] = m;
                out.replaced.push(i);
            }
        }
        out
    }

    fn sine(n: usize, period: f64) -> Vec<f64> {
        (0..n)
            .map(|i| (2.0 * PI * i as f64 / period).sin())
            .collect()
    }

    #[test]
    fn isolated_spikes_in_a_sine_are_replaced_and_nothing_else() {
        let clean = sine(2000, 200.0);
        let mut x = clean.clone();
        let spikes = [
            (37, 5.0),
            (250, -3.0),
            (999, 2.0),
            (1500, -8.0),
            (1777, 4.0),
        ];
        for &(i, a) in &spikes {
            x[i] += a;
        }
        let hampel = Hampel::new(21, 4.0).unwrap();
        let out = hampel.apply(&x).unwrap();
        let expected: Vec<usize> = spikes.iter().map(|s| s.0).collect();
        assert_eq!(out.replaced, expected);
        assert_eq!(out.replaced_count(), spikes.len());
        for (i, (&v, &c)) in out.values.iter().zip(&clean).enumerate() {
            if expected.contains(&i) {
                // The median of 21 samples of a sine sampled 200 per period
                // lies within one sample step (2π/200 ≈ 0.031) of the centre.
                assert!((v - c).abs() < 0.04, "sample {i}: {v} vs {c}");
            } else {
                assert_eq!(v, x[i], "sample {i} changed");
            }
        }
        assert!(hampel.apply(&clean).unwrap().replaced.is_empty());
    }

    #[test]
    fn sine_with_small_noise_has_no_replacements_at_threshold_4() {
        // Why zero is guaranteed, not lucky: clean, period 200 and window
        // 21, the smallest MAD is 24a at a crest (a = 1 − cos(2π/200) ≈
        // 4.9e-4 the curvature per sample², MAD ≈ 0.0118) and the largest
        // centre deviation is 25a there. Noise bounded by δ = 6σ = 6e-4
        // (Irwin–Hall) moves the median by ≤ δ and the MAD by ≤ 2δ, so
        // the deviation stays ≤ 25a + 2δ ≈ 0.014 below the limit
        // 4·1.4826·(24a − 2δ) ≈ 0.063.
        let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
        let x: Vec<f64> = sine(20_000, 200.0)
            .into_iter()
            .map(|v| v + 1e-4 * rng.bounded_normal())
            .collect();
        let out = Hampel::new(21, 4.0).unwrap().apply(&x).unwrap();
        assert_eq!(out.replaced, Vec::<usize>::new());
        assert_eq!(out.values, x);
    }

    #[test]
    fn false_alarm_rate_on_white_noise_is_as_documented() {
        // Noise that dominates the window is another matter: a MAD of 21
        // samples is itself noisy, and an independent numpy check (2·10⁶
        // Gaussian samples) flags 0.32 % at window 21, threshold 4. This
        // seed gives 623 of 200 000; the band is ±5 binomial standard
        // deviations (√(n·p) ≈ 25) around 0.32 %.
        let mut rng = XorShift(0x2545_F491_4F6C_DD1D);
        let x: Vec<f64> = (0..200_000).map(|_| rng.normal()).collect();
        let count = Hampel::new(21, 4.0)
            .unwrap()
            .apply(&x)
            .unwrap()
            .replaced_count();
        assert!((515..=765).contains(&count), "{count}");
    }

    #[test]
    fn step_in_the_interior_is_kept() {
        let mut x = vec![0.0; 50];
        x.extend(vec![1.0; 50]);
        let out = Hampel::new(21, 4.0).unwrap().apply(&x).unwrap();
        assert!(out.replaced.is_empty());
        assert_eq!(out.values, x);

        // With noise the MAD is no longer zero, and the samples next to
        // the step stay: each lies in the majority level of its window,
        // whose spread sets the MAD. (Far from the step, white-noise false
        // alarms may occur at the documented rate.)
        for seed in 1..=20 {
            let mut rng = XorShift(seed);
            let noisy: Vec<f64> = x.iter().map(|v| v + 0.01 * rng.normal()).collect();
            let out = Hampel::new(21, 4.0).unwrap().apply(&noisy).unwrap();
            assert!(
                out.replaced.iter().all(|i| !(45..55).contains(i)),
                "seed {seed}: {:?}",
                out.replaced
            );
        }
    }

    #[test]
    fn step_within_half_a_window_of_an_end_is_documented_behaviour() {
        // h = 10; with h + 1 = 11 samples before the step it is kept.
        let hampel = Hampel::new(21, 4.0).unwrap();
        let mut x = vec![0.0; 11];
        x.extend(vec![1.0; 40]);
        assert!(hampel.apply(&x).unwrap().replaced.is_empty());
        // h = 10 samples before the step: replaced by the level after it.
        let mut x = vec![0.0; 10];
        x.extend(vec![1.0; 41]);
        let out = hampel.apply(&x).unwrap();
        assert_eq!(out.replaced, (0..10).collect::<Vec<_>>());
        assert!(out.values.iter().all(|&v| v == 1.0));
        // The same at the end.
        let mut x = vec![0.0; 41];
        x.extend(vec![1.0; 10]);
        let out = hampel.apply(&x).unwrap();
        assert_eq!(out.replaced, (41..51).collect::<Vec<_>>());
    }

    #[test]
    fn interior_pulses_narrower_than_half_a_window_are_spikes() {
        let hampel = Hampel::new(21, 4.0).unwrap();
        let mut x = vec![0.0; 100];
        x[40..50].fill(1.0); // 10 = h samples
        let out = hampel.apply(&x).unwrap();
        assert_eq!(out.replaced, (40..50).collect::<Vec<_>>());
        x[40..51].fill(1.0); // 11 = h + 1 samples
        assert!(hampel.apply(&x).unwrap().replaced.is_empty());
    }

    #[test]
    fn zero_mad_replaces_any_deviation() {
        let mut x = vec![2.0; 30];
        x[15] = 2.0 + 1e-9;
        let out = Hampel::new(5, 4.0).unwrap().apply(&x).unwrap();
        assert_eq!(out.replaced, vec![15]);
        assert_eq!(out.values, vec![2.0; 30]);
    }

    #[test]
    fn spikes_at_both_ends_are_found() {
        let clean = sine(300, 100.0);
        let mut x = clean.clone();
        x[0] += 6.0;
        x[299] -= 6.0;
        let hampel = Hampel::new(21, 4.0).unwrap();
        let out = hampel.apply(&x).unwrap();
        assert_eq!(out.replaced, vec![0, 299]);
        // Edge samples take the median of the first / last window.
        let median_of = |w: &[f64]| {
            let mut w = w.to_vec();
            w.sort_by(|a, b| a.partial_cmp(b).unwrap());
            w[w.len() / 2]
        };
        assert_eq!(out.values[0], median_of(&x[..21]));
        assert_eq!(out.values[299], median_of(&x[279..]));
    }

    #[test]
    fn signal_exactly_one_window_long() {
        let mut x = sine(7, 50.0);
        x[3] = 10.0;
        x[6] = -10.0;
        let out = Hampel::new(7, 3.0).unwrap().apply(&x).unwrap();
        assert_eq!(out, brute_force(&x, 7, 3.0));
        assert_eq!(out.replaced, vec![3, 6]);
    }

    #[test]
    fn matches_brute_force_on_random_signals_with_spikes() {
        let mut rng = XorShift(0x2545_F491_4F6C_DD1D);
        for &(n, window, threshold) in &[
            (5_000, 21, 4.0),
            (3_000, 3, 2.0),
            (2_000, 101, 3.0),
            (400, 9, 0.5),
        ] {
            let mut x: Vec<f64> = (0..n)
                .map(|i| (i as f64 * 0.01).sin() + 0.05 * rng.normal())
                .collect();
            for _ in 0..n / 50 {
                let i = (rng.next_u64() % n as u64) as usize;
                x[i] += 10.0 * (rng.uniform() - 0.5);
            }
            // Quantise a stretch so that ties and zero MADs occur too.
            for v in &mut x[n / 2..n / 2 + n / 10] {
                *v = (*v * 4.0).round() / 4.0;
            }
            let fast = Hampel::new(window, threshold).unwrap().apply(&x).unwrap();
            let slow = brute_force(&x, window, threshold);
            assert_eq!(fast, slow, "n = {n}, window = {window}");
            assert!(fast.replaced_count() > 0);
        }
    }

    #[test]
    fn signed_zeros_and_ties_keep_the_window_consistent() {
        // −0.0 and 0.0 compare equal but are different bit patterns; the
        // sorted buffer must still find each outgoing sample.
        let x: Vec<f64> = (0..200)
            .map(|i| match i % 5 {
                0 => -0.0,
                1 => 0.0,
                2 => 1.0,
                3 => -0.0,
                _ => {
                    if i % 35 == 4 {
                        9.0
                    } else {
                        0.0
                    }
                }
            })
            .collect();
        let out = Hampel::new(7, 3.0).unwrap().apply(&x).unwrap();
        assert_eq!(out, brute_force(&x, 7, 3.0));
        assert!(out.replaced.contains(&39));
    }

    #[test]
    fn bad_settings_are_rejected_by_name() {
        for window in [0, 1, 2, 4, 20] {
            match Hampel::new(window, 4.0) {
                Err(HampelError::InvalidSetting { field, .. }) => assert_eq!(field, "window"),
                other => panic!("window {window}: {other:?}"),
            }
        }
        for threshold in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            match Hampel::new(21, threshold) {
                Err(HampelError::InvalidSetting { field, .. }) => assert_eq!(field, "threshold"),
                other => panic!("threshold {threshold}: {other:?}"),
            }
        }
        // Fields set by hand are checked by `apply` instead of panicking.
        let hand_made = Hampel {
            window: 0,
            threshold: 4.0,
        };
        assert!(matches!(
            hand_made.apply(&[1.0; 10]),
            Err(HampelError::InvalidSetting {
                field: "window",
                ..
            })
        ));
        let msg = Hampel::new(4, 4.0).unwrap_err().to_string();
        assert!(msg.contains("`window`") && msg.contains("odd"), "{msg}");
    }

    #[test]
    fn bad_signals_are_rejected() {
        let hampel = Hampel::new(5, 4.0).unwrap();
        assert_eq!(
            hampel.apply(&[1.0; 4]),
            Err(HampelError::TooShort { len: 4, window: 5 })
        );
        assert!(matches!(
            hampel.apply(&[]),
            Err(HampelError::TooShort { len: 0, .. })
        ));
        let mut x = vec![0.0; 20];
        x[7] = f64::NAN;
        x[9] = f64::INFINITY;
        match hampel.apply(&x) {
            Err(HampelError::NonFiniteSample { index, value }) => {
                assert_eq!(index, 7);
                assert!(value.is_nan());
            }
            other => panic!("{other:?}"),
        }
        x[7] = 0.0;
        assert_eq!(
            hampel.apply(&x),
            Err(HampelError::NonFiniteSample {
                index: 9,
                value: f64::INFINITY
            })
        );
    }
}
