//! Second-order-section cascades: frequency response, the steady-state
//! initial conditions of `scipy.signal.sosfilt_zi`, causal filtering with
//! `biquad::DirectForm2Transposed`, and zero-phase forward–backward
//! filtering equal to `scipy.signal.sosfiltfilt`.

use std::f64::consts::PI;

use biquad::{Biquad, Coefficients, DirectForm2Transposed};

use super::complex::Complex;
use super::design::DesignError;

/// Errors filtering a signal.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    #[error("filter: sample {index} is {value}; expected a finite number")]
    NonFinite { index: usize, value: f64 },
    #[error(
        "filter: the signal has {len} samples; zero-phase filtering with padlen {padlen} needs more than {padlen}"
    )]
    TooShort { len: usize, padlen: usize },
}

/// A cascade of second-order sections `[b0, b1, b2, 1, a1, a2]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Sos {
    sections: Vec<[f64; 6]>,
}

/// How far zero-phase filtering extends the signal at each end (odd
/// extension) before filtering.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PadLen {
    /// SciPy's default, `3·(2·sections + 1 − trailing zero coefficients)`.
    #[default]
    Scipy,
    /// A given number of samples (0: no extension).
    Samples(usize),
    /// Long enough for the slowest pole to decay, `⌈6/(1 − |p|max)⌉`, never
    /// shorter than SciPy's and at most one less than the signal length.
    /// SciPy's default is too short for low cutoffs: its edge transient
    /// shows in the output.
    Decay,
}

impl Sos {
    /// A cascade from rows `[b0, b1, b2, a0, a1, a2]`, each normalised to
    /// a0 = 1.
    ///
    /// # Errors
    /// [`DesignError::Invalid`] for no sections, a zero a0 or a non-finite
    /// coefficient.
    pub fn new(mut sections: Vec<[f64; 6]>) -> Result<Sos, DesignError> {
        let bad = |what: &str| DesignError::Invalid {
            field: "sos",
            value: what.to_string(),
            expected:
                "at least one section [b0, b1, b2, a0, a1, a2] with finite coefficients and a0 ≠ 0"
                    .into(),
        };
        if sections.is_empty() {
            return Err(bad("no sections"));
        }
        for (i, s) in sections.iter_mut().enumerate() {
            if s.iter().any(|c| !c.is_finite()) || s[3] == 0.0 {
                return Err(bad(&format!("section {i} = {s:?}")));
            }
            if s[3] != 1.0 {
                let a0 = s[3];
                for c in s.iter_mut() {
                    *c /= a0;
                }
            }
        }
        Ok(Sos { sections })
    }

    pub fn sections(&self) -> &[[f64; 6]] {
        &self.sections
    }

    /// The complex response at `f_hz` for sample rate `fs_hz`
    /// (`scipy.signal.sosfreqz`).
    pub fn response(&self, f_hz: f64, fs_hz: f64) -> Complex {
        let w = 2.0 * PI * f_hz / fs_hz;
        let z1 = Complex::cis(-w);
        let z2 = Complex::cis(-2.0 * w);
        self.sections.iter().fold(Complex::ONE, |acc, s| {
            let num = z1.scale(s[1]) + z2.scale(s[2]) + s[0];
            let den = z1.scale(s[4]) + z2.scale(s[5]) + s[3];
            acc * (num / den)
        })
    }

    /// The gain at DC, Π (b0 + b1 + b2)/(1 + a1 + a2).
    pub fn dc_gain(&self) -> f64 {
        self.sections
            .iter()
            .map(|s| (s[0] + s[1] + s[2]) / (s[3] + s[4] + s[5]))
            .product()
    }

    /// The same cascade scaled so that its DC gain is exactly 1. An even
    /// elliptic low-pass sits at −rp dB at DC; conditioning must not turn
    /// that ripple into a scale error (0.1 dB is 2.3 % after forward and
    /// backward passes).
    pub fn with_unit_dc_gain(&self) -> Sos {
        let g = self.dc_gain();
        let mut sections = self.sections.clone();
        for c in &mut sections[0][..3] {
            *c /= g;
        }
        Sos { sections }
    }

    /// The largest pole radius of the cascade.
    pub fn max_pole_radius(&self) -> f64 {
        self.sections
            .iter()
            .map(|s| {
                let (a1, a2) = (s[4], s[5]);
                let disc = a1 * a1 - 4.0 * a2;
                if disc < 0.0 {
                    a2.abs().sqrt()
                } else {
                    let r = disc.sqrt();
                    (0.5 * (-a1 + r)).abs().max((0.5 * (-a1 - r)).abs())
                }
            })
            .fold(0.0, f64::max)
    }

    /// Steady-state states of each section for a unit step input
    /// (`scipy.signal.sosfilt_zi`): filtering a constant c from states
    /// c·zi gives the constant c·DC-gain at once.
    pub fn zi(&self) -> Vec<[f64; 2]> {
        let mut scale = 1.0;
        self.sections
            .iter()
            .map(|s| {
                let (b0, b1, b2, a1, a2) = (s[0], s[1], s[2], s[4], s[5]);
                // (I − Aᵀ) z = b[1:] − a[1:]·b0 with the companion matrix
                // of [1, a1, a2]: [[1 + a1, −1], [a2, 1]].
                let r0 = b1 - a1 * b0;
                let r1 = b2 - a2 * b0;
                let z0 = (r0 + r1) / (1.0 + a1 + a2);
                let z1 = r1 - a2 * z0;
                let zi = [scale * z0, scale * z1];
                scale *= (b0 + b1 + b2) / (1.0 + a1 + a2);
                zi
            })
            .collect()
    }

    /// SciPy's default pad length for `sosfiltfilt`.
    pub fn scipy_padlen(&self) -> usize {
        let trailing_b = self.sections.iter().filter(|s| s[2] == 0.0).count();
        let trailing_a = self.sections.iter().filter(|s| s[5] == 0.0).count();
        3 * (2 * self.sections.len() + 1 - trailing_b.min(trailing_a))
    }

    /// The pad length `padlen` resolves to for a signal of `len` samples.
    pub fn padlen(&self, padlen: PadLen, len: usize) -> usize {
        match padlen {
            PadLen::Scipy => self.scipy_padlen(),
            PadLen::Samples(n) => n,
            PadLen::Decay => {
                let gap = 1.0 - self.max_pole_radius();
                let decay = if gap > 0.0 {
                    (6.0 / gap).ceil().min(usize::MAX as f64 / 2.0) as usize
                } else {
                    usize::MAX / 2
                };
                decay.max(self.scipy_padlen()).min(len.saturating_sub(1))
            }
        }
    }

    fn cascade(&self) -> Vec<DirectForm2Transposed<f64>> {
        self.sections
            .iter()
            .map(|s| {
                DirectForm2Transposed::<f64>::new(Coefficients {
                    a1: s[4],
                    a2: s[5],
                    b0: s[0],
                    b1: s[1],
                    b2: s[2],
                })
            })
            .collect()
    }

    fn set_state(&self, cascade: &mut [DirectForm2Transposed<f64>], level: f64) {
        for (section, zi) in cascade.iter_mut().zip(self.zi()) {
            section.s1 = zi[0] * level;
            section.s2 = zi[1] * level;
        }
    }

    /// Causal filtering from zero initial state (`scipy.signal.sosfilt`).
    ///
    /// # Errors
    /// [`FilterError::NonFinite`] naming the first non-finite sample.
    pub fn filter(&self, x: &[f64]) -> Result<Vec<f64>, FilterError> {
        check_finite(x)?;
        let mut cascade = self.cascade();
        Ok(x.iter().map(|&v| run(&mut cascade, v)).collect())
    }

    /// Zero-phase filtering (`scipy.signal.sosfiltfilt` with odd
    /// extension): the signal extended by `padlen` samples at each end by
    /// point reflection, filtered forward from the steady state of its first
    /// sample, then backward from the steady state of the last output.
    ///
    /// The output is the only signal-sized allocation: the forward pass
    /// writes into it, the backward pass overwrites it in place, and only
    /// the right extension's forward output is buffered.
    ///
    /// # Errors
    /// [`FilterError::NonFinite`] for a non-finite sample,
    /// [`FilterError::TooShort`] when the signal is not longer than the
    /// pad length.
    pub fn filtfilt(&self, x: &[f64], padlen: PadLen) -> Result<Vec<f64>, FilterError> {
        check_finite(x)?;
        let n = x.len();
        let edge = self.padlen(padlen, n);
        if n <= edge || n == 0 {
            return Err(FilterError::TooShort {
                len: n,
                padlen: edge,
            });
        }
        let (first, last) = (x[0], x[n - 1]);
        let left = (1..=edge).rev().map(|i| 2.0 * first - x[i]);
        let right = (0..edge).map(|j| 2.0 * last - x[n - 2 - j]);

        let mut cascade = self.cascade();
        let start = if edge > 0 {
            2.0 * first - x[edge]
        } else {
            first
        };
        self.set_state(&mut cascade, start);
        for v in left {
            run(&mut cascade, v);
        }
        let mut out: Vec<f64> = x.iter().map(|&v| run(&mut cascade, v)).collect();
        let tail: Vec<f64> = right.map(|v| run(&mut cascade, v)).collect();

        let end = tail.last().copied().unwrap_or(out[n - 1]);
        self.set_state(&mut cascade, end);
        for &v in tail.iter().rev() {
            run(&mut cascade, v);
        }
        for v in out.iter_mut().rev() {
            *v = run(&mut cascade, *v);
        }
        Ok(out)
    }
}

#[inline(always)]
fn run(cascade: &mut [DirectForm2Transposed<f64>], x: f64) -> f64 {
    cascade.iter_mut().fold(x, |v, s| s.run(v))
}

fn check_finite(x: &[f64]) -> Result<(), FilterError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(FilterError::NonFinite {
            index,
            value: x[index],
        }),
        None => Ok(()),
    }
}
