//! Second-order-section cascades: frequency response, the steady-state
//! initial conditions of `scipy.signal.sosfilt_zi`, causal filtering (direct
//! form II transposed, as `scipy.signal.sosfilt`), and zero-phase
//! forward–backward filtering equal to `scipy.signal.sosfiltfilt`.
//!
//! The cascade runs with its coefficients and states in fixed-size arrays
//! for up to eight sections (the loop over sections unrolled), a slice of
//! sections beyond.

use std::f64::consts::PI;

use super::complex::Complex;
use super::design::DesignError;

/// Calls `f(cascade, args…)` with the cascade of `sos` in its fastest
/// form for its number of sections.
macro_rules! with_cascade {
    ($sos:expr, $f:ident ( $($arg:expr),* )) => {
        match $sos.sections.len() {
            1 => $f($sos.fixed::<1>(), $($arg),*),
            2 => $f($sos.fixed::<2>(), $($arg),*),
            3 => $f($sos.fixed::<3>(), $($arg),*),
            4 => $f($sos.fixed::<4>(), $($arg),*),
            5 => $f($sos.fixed::<5>(), $($arg),*),
            6 => $f($sos.fixed::<6>(), $($arg),*),
            7 => $f($sos.fixed::<7>(), $($arg),*),
            8 => $f($sos.fixed::<8>(), $($arg),*),
            _ => $f($sos.dynamic(), $($arg),*),
        }
    };
}

/// Errors filtering a signal.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    #[error("filter: sample {index} is {value}; expected a finite number")]
    NonFinite { index: usize, value: f64 },
    #[error(
        "filter: the signal has {len} samples; zero-phase filtering with padlen {padlen} needs more than {padlen}"
    )]
    TooShort { len: usize, padlen: usize },
    #[error("filter: {given} initial state pair(s) for {sections} section(s); expected one pair per section")]
    States { given: usize, sections: usize },
    #[error("filter: an output of {len} samples for {expected} input samples")]
    Output { len: usize, expected: usize },
}

/// A cascade of second-order sections `[b0, b1, b2, 1, a1, a2]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Sos {
    sections: Vec<[f64; 6]>,
}

/// How zero-phase filtering extends the signal past its ends
/// (`scipy.signal.sosfiltfilt`'s `padtype`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Extension {
    /// Point reflection about the end sample: 2·x\[0\] − x\[i\].
    #[default]
    Odd,
    /// Mirror reflection: x\[i\].
    Even,
    /// The end sample repeated.
    Constant,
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

    /// The coefficients `[b0, b1, b2, a1, a2]` of each section.
    fn coefficients(&self) -> impl Iterator<Item = [f64; 5]> + '_ {
        self.sections.iter().map(|s| [s[0], s[1], s[2], s[4], s[5]])
    }

    /// Causal filtering from zero initial state (`scipy.signal.sosfilt`).
    ///
    /// # Errors
    /// [`FilterError::NonFinite`] naming the first non-finite sample.
    pub fn filter(&self, x: &[f64]) -> Result<Vec<f64>, FilterError> {
        let mut state = vec![[0.0; 2]; self.sections.len()];
        self.filter_from(x, &mut state)
    }

    /// Causal filtering from the section states `state` (one pair per
    /// section, direct form II transposed, as `scipy.signal.sosfilt`'s
    /// `zi`), which are left holding the final states (its `zf`).
    ///
    /// # Errors
    /// [`FilterError::NonFinite`] naming the first non-finite sample;
    /// [`FilterError::States`] unless there is one pair per section.
    pub fn filter_from(&self, x: &[f64], state: &mut [[f64; 2]]) -> Result<Vec<f64>, FilterError> {
        if state.len() != self.sections.len() {
            return Err(FilterError::States {
                given: state.len(),
                sections: self.sections.len(),
            });
        }
        check_finite(x)?;
        fn pass<C: Cascade>(mut c: C, x: &[f64], state: &mut [[f64; 2]]) -> Vec<f64> {
            c.states().copy_from_slice(state);
            let y = x.iter().map(|&v| c.run(v)).collect();
            state.copy_from_slice(c.states());
            y
        }
        Ok(with_cascade!(self, pass(x, state)))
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
        self.filtfilt_extended(x, padlen, Extension::Odd)
    }

    /// Zero-phase filtering with the ends extended by `extension`
    /// (`scipy.signal.sosfiltfilt`'s `padtype`); as [`Sos::filtfilt`]
    /// otherwise.
    ///
    /// # Errors
    /// As [`Sos::filtfilt`].
    pub fn filtfilt_extended(
        &self,
        x: &[f64],
        padlen: PadLen,
        extension: Extension,
    ) -> Result<Vec<f64>, FilterError> {
        let mut out = vec![0.0; x.len()];
        self.filtfilt_into(x, padlen, extension, &mut out)?;
        Ok(out)
    }

    /// [`Sos::filtfilt_extended`] into `out` (as long as `x`), which the
    /// caller allocates: the Python package hands numpy's own buffer (numpy
    /// maps large arrays on huge pages, which the first writes fault in
    /// 512 times less often).
    ///
    /// # Errors
    /// As [`Sos::filtfilt`]; [`FilterError::Output`] for an `out` of
    /// another length.
    pub fn filtfilt_into(
        &self,
        x: &[f64],
        padlen: PadLen,
        extension: Extension,
        out: &mut [f64],
    ) -> Result<(), FilterError> {
        if out.len() != x.len() {
            return Err(FilterError::Output {
                len: out.len(),
                expected: x.len(),
            });
        }
        check_finite(x)?;
        let n = x.len();
        let edge = self.padlen(padlen, n);
        if n <= edge || n == 0 {
            return Err(FilterError::TooShort {
                len: n,
                padlen: edge,
            });
        }
        let zi = self.zi();
        let ends = Ends {
            x,
            edge,
            zi: &zi,
            extension,
        };
        with_cascade!(self, forward_backward(&ends, out));
        Ok(())
    }
}

/// What the two passes of zero-phase filtering need of the signal.
struct Ends<'a> {
    x: &'a [f64],
    edge: usize,
    zi: &'a [[f64; 2]],
    extension: Extension,
}

impl Extension {
    /// The extension's sample mirrored from `xi` about the end sample `at`.
    fn sample(self, at: f64, xi: f64) -> f64 {
        match self {
            Extension::Odd => 2.0 * at - xi,
            Extension::Even => xi,
            Extension::Constant => at,
        }
    }
}

fn set_level<C: Cascade>(c: &mut C, zi: &[[f64; 2]], level: f64) {
    for (s, z) in c.states().iter_mut().zip(zi) {
        *s = [z[0] * level, z[1] * level];
    }
}

fn forward_backward<C: Cascade>(mut c: C, e: &Ends<'_>, out: &mut [f64]) {
    let (x, n, edge) = (e.x, e.x.len(), e.edge);
    let (first, last) = (x[0], x[n - 1]);
    // The steady state of the extended signal's first sample.
    let start = if edge > 0 {
        e.extension.sample(first, x[edge])
    } else {
        first
    };
    set_level(&mut c, e.zi, start);
    for i in (1..=edge).rev() {
        c.run(e.extension.sample(first, x[i]));
    }
    for (o, &v) in out.iter_mut().zip(x) {
        *o = c.run(v);
    }
    let tail: Vec<f64> = (0..edge)
        .map(|j| c.run(e.extension.sample(last, x[n - 2 - j])))
        .collect();
    let end = tail.last().copied().unwrap_or(out[n - 1]);
    set_level(&mut c, e.zi, end);
    for &v in tail.iter().rev() {
        c.run(v);
    }
    for v in out.iter_mut().rev() {
        *v = c.run(*v);
    }
}

/// A cascade of direct-form-II-transposed sections:
/// y = b0·x + s0; s0 ← (b1·x + s1) − a1·y; s1 ← b2·x − a2·y.
trait Cascade {
    fn run(&mut self, x: f64) -> f64;
    fn states(&mut self) -> &mut [[f64; 2]];
}

/// One section's step on `v`.
#[inline(always)]
fn section(c: &[f64; 5], s: &mut [f64; 2], v: f64) -> f64 {
    let [b0, b1, b2, a1, a2] = *c;
    let y = b0 * v + s[0];
    // (b1·v + s1) − a1·y: the state's recursion waits on y for one
    // multiply and one subtraction only.
    s[0] = (b1 * v + s[1]) - a1 * y;
    s[1] = b2 * v - a2 * y;
    y
}

/// `N` sections in arrays: the loop over them unrolls.
struct Fixed<const N: usize> {
    c: [[f64; 5]; N],
    s: [[f64; 2]; N],
}

impl<const N: usize> Cascade for Fixed<N> {
    #[inline(always)]
    fn run(&mut self, x: f64) -> f64 {
        let mut v = x;
        for k in 0..N {
            v = section(&self.c[k], &mut self.s[k], v);
        }
        v
    }
    fn states(&mut self) -> &mut [[f64; 2]] {
        &mut self.s
    }
}

/// Any number of sections.
struct Dynamic {
    c: Vec<[f64; 5]>,
    s: Vec<[f64; 2]>,
}

impl Cascade for Dynamic {
    #[inline(always)]
    fn run(&mut self, x: f64) -> f64 {
        self.c
            .iter()
            .zip(self.s.iter_mut())
            .fold(x, |v, (c, s)| section(c, s, v))
    }
    fn states(&mut self) -> &mut [[f64; 2]] {
        &mut self.s
    }
}

impl Sos {
    fn fixed<const N: usize>(&self) -> Fixed<N> {
        let mut c = [[0.0; 5]; N];
        for (to, from) in c.iter_mut().zip(self.coefficients()) {
            *to = from;
        }
        Fixed {
            c,
            s: [[0.0; 2]; N],
        }
    }

    fn dynamic(&self) -> Dynamic {
        Dynamic {
            c: self.coefficients().collect(),
            s: vec![[0.0; 2]; self.sections.len()],
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::condition::EllipticSpec;

    fn signal(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64;
                (0.013 * t).sin() + 0.3 * (0.41 * t).cos() + 1e-3 * t
            })
            .collect()
    }

    fn cascade(order: usize) -> Sos {
        EllipticSpec::lowpass(order, 0.5, 50.0, 40.0, 1000.0)
            .design()
            .unwrap()
            .sos
    }

    #[test]
    fn filtering_in_pieces_through_the_states_is_filtering_at_once() {
        let sos = cascade(6);
        let x = signal(1000);
        let whole = sos.filter(&x).unwrap();
        let mut state = vec![[0.0; 2]; 3];
        let mut pieces = sos.filter_from(&x[..377], &mut state).unwrap();
        pieces.extend(sos.filter_from(&x[377..], &mut state).unwrap());
        assert_eq!(pieces, whole);
        let e = sos.filter_from(&x, &mut [[0.0; 2]; 2]).unwrap_err();
        assert!(e
            .to_string()
            .contains("2 initial state pair(s) for 3 section(s)"));
    }

    #[test]
    fn a_long_cascade_is_its_halves_in_turn() {
        // Ten sections run as a slice; five as fixed arrays: filtering by
        // the ten is filtering by the first five, then by the last five.
        let five = cascade(10);
        let mut rows = five.sections().to_vec();
        rows.extend(cascade(9).sections().iter().take(5));
        let ten = Sos::new(rows.clone()).unwrap();
        let last = Sos::new(rows[5..].to_vec()).unwrap();
        let x = signal(2000);
        let direct = ten.filter(&x).unwrap();
        let in_turn = last.filter(&five.filter(&x).unwrap()).unwrap();
        for (a, b) in direct.iter().zip(&in_turn) {
            assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "{a} {b}");
        }
    }

    #[test]
    fn even_and_constant_ends_are_explicit_extensions() {
        let sos = cascade(4);
        let x = signal(500);
        let p = 30;
        let n = x.len();
        for (ext, left, right) in [
            (
                Extension::Even,
                (1..=p).rev().map(|i| x[i]).collect::<Vec<_>>(),
                (0..p).map(|j| x[n - 2 - j]).collect::<Vec<_>>(),
            ),
            (Extension::Constant, vec![x[0]; p], vec![x[n - 1]; p]),
        ] {
            let padded: Vec<f64> = left.iter().chain(&x).chain(&right).copied().collect();
            let explicit = sos.filtfilt(&padded, PadLen::Samples(0)).unwrap();
            let ours = sos.filtfilt_extended(&x, PadLen::Samples(p), ext).unwrap();
            for (a, b) in ours.iter().zip(&explicit[p..p + n]) {
                assert!((a - b).abs() < 1e-12, "{ext:?}: {a} {b}");
            }
        }
    }
}
