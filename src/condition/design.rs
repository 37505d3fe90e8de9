//! Digital elliptic filter design: specification, band transforms, the
//! bilinear transform with prewarping, second-order sections by nearest
//! pole–zero pairing, and minimum-order selection — the steps of
//! `scipy.signal.ellip(…, fs=…)`, `zpk2sos` and `ellipord`, so that
//! designs agree with SciPy to round-off.

use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

use serde::Serialize;

use super::complex::{product, Complex, ComplexExt};
use super::elliptic::{ellipk, ellipkm1, minimise_bounded, pow10m1, prototype, Zpk};
use super::sos::Sos;

/// Highest order designed (the prototype is exact far beyond, but higher
/// orders are numerically meaningless as cascades).
pub const MAX_ORDER: usize = 20;

/// Errors in a filter specification, each naming the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    #[error("filter: `{field}` = {value}: expected {expected}")]
    Invalid {
        field: &'static str,
        value: String,
        expected: String,
    },
    #[error("filter: {0}")]
    Impossible(String),
}

fn invalid(
    field: &'static str,
    value: impl fmt::Display,
    expected: impl Into<String>,
) -> DesignError {
    DesignError::Invalid {
        field,
        value: value.to_string(),
        expected: expected.into(),
    }
}

/// Band type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Band {
    Lowpass,
    Highpass,
    Bandpass,
    Bandstop,
}

impl Band {
    pub const ALL: [Band; 4] = [
        Band::Lowpass,
        Band::Highpass,
        Band::Bandpass,
        Band::Bandstop,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Band::Lowpass => "lowpass",
            Band::Highpass => "highpass",
            Band::Bandpass => "bandpass",
            Band::Bandstop => "bandstop",
        }
    }

    /// Number of edge frequencies the band takes.
    pub fn edges(self) -> usize {
        match self {
            Band::Lowpass | Band::Highpass => 1,
            Band::Bandpass | Band::Bandstop => 2,
        }
    }
}

impl fmt::Display for Band {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Band {
    type Err = DesignError;
    fn from_str(s: &str) -> Result<Band, DesignError> {
        Band::ALL
            .into_iter()
            .find(|b| b.as_str() == s)
            .ok_or_else(|| invalid("band", s, "lowpass, highpass, bandpass or bandstop"))
    }
}

/// A digital elliptic filter specification.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EllipticSpec {
    pub order: usize,
    pub ripple_db: f64,
    pub attenuation_db: f64,
    /// One edge (low/high-pass) or two (band-pass/stop), in Hz.
    pub cutoff_hz: Vec<f64>,
    pub sample_rate_hz: f64,
    pub band: Band,
}

/// A designed digital filter: its zeros, poles and gain, and the
/// second-order sections that run it.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    pub zpk: Zpk,
    pub sos: Sos,
}

fn check_finite_positive(field: &'static str, value: f64) -> Result<(), DesignError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, value, "a finite number > 0"))
    }
}

fn check_sample_rate(fs: f64) -> Result<(), DesignError> {
    check_finite_positive("sample_rate_hz", fs)
}

/// Checks edge frequencies: each in (0, fs/2), and increasing.
fn check_edges(field: &'static str, edges: &[f64], fs: f64) -> Result<(), DesignError> {
    let nyquist = 0.5 * fs;
    for &f in edges {
        if !(f.is_finite() && f > 0.0 && f < nyquist) {
            return Err(invalid(
                field,
                f,
                format!("an edge strictly between 0 and the Nyquist frequency {nyquist} Hz"),
            ));
        }
    }
    if edges.len() == 2 && edges[0] >= edges[1] {
        return Err(invalid(
            field,
            format!("{},{}", edges[0], edges[1]),
            "two increasing edges",
        ));
    }
    Ok(())
}

fn check_ripple(rp: f64, rs: f64) -> Result<(), DesignError> {
    check_finite_positive("ripple_db", rp)?;
    check_finite_positive("attenuation_db", rs)?;
    if rs <= rp {
        return Err(invalid(
            "attenuation_db",
            rs,
            format!("more than the passband ripple ({rp} dB)"),
        ));
    }
    Ok(())
}

impl EllipticSpec {
    /// A low-pass specification.
    pub fn lowpass(
        order: usize,
        ripple_db: f64,
        attenuation_db: f64,
        cutoff_hz: f64,
        sample_rate_hz: f64,
    ) -> EllipticSpec {
        EllipticSpec {
            order,
            ripple_db,
            attenuation_db,
            cutoff_hz: vec![cutoff_hz],
            sample_rate_hz,
            band: Band::Lowpass,
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`DesignError::Invalid`] naming the first bad field.
    pub fn validate(&self) -> Result<(), DesignError> {
        if !(1..=MAX_ORDER).contains(&self.order) {
            return Err(invalid(
                "order",
                self.order,
                format!("an integer from 1 to {MAX_ORDER}"),
            ));
        }
        check_ripple(self.ripple_db, self.attenuation_db)?;
        check_sample_rate(self.sample_rate_hz)?;
        if self.cutoff_hz.len() != self.band.edges() {
            return Err(invalid(
                "cutoff_hz",
                format!("{:?}", self.cutoff_hz),
                format!("{} edge(s) for a {} filter", self.band.edges(), self.band),
            ));
        }
        check_edges("cutoff_hz", &self.cutoff_hz, self.sample_rate_hz)
    }

    /// Designs the filter (`scipy.signal.ellip(order, rp, rs, cutoff,
    /// btype=band, fs=fs)`).
    ///
    /// # Errors
    /// [`DesignError`] for an invalid or numerically impossible specification.
    pub fn design(&self) -> Result<Design, DesignError> {
        self.validate()?;
        let analog = prototype(self.order, self.ripple_db, self.attenuation_db).ok_or_else(|| {
            DesignError::Impossible(format!(
                "ripple {} dB and attenuation {} dB are too far apart to design in double precision",
                self.ripple_db, self.attenuation_db
            ))
        })?;
        // Prewarp the edges for the bilinear transform at fs = 2 (normalised).
        let warped: Vec<f64> = self
            .cutoff_hz
            .iter()
            .map(|&f| 4.0 * (PI * (2.0 * f / self.sample_rate_hz) / 2.0).tan())
            .collect();
        let shifted = match self.band {
            Band::Lowpass => lowpass_to_lowpass(&analog, warped[0]),
            Band::Highpass => lowpass_to_highpass(&analog, warped[0]),
            Band::Bandpass | Band::Bandstop => {
                let bw = warped[1] - warped[0];
                let wo = (warped[0] * warped[1]).sqrt();
                if self.band == Band::Bandpass {
                    lowpass_to_bandpass(&analog, wo, bw)
                } else {
                    lowpass_to_bandstop(&analog, wo, bw)
                }
            }
        };
        let zpk = bilinear(&shifted, 2.0);
        let sos = zpk_to_sos(&zpk)?;
        Ok(Design { zpk, sos })
    }
}

fn relative_degree(zpk: &Zpk) -> usize {
    zpk.poles.len().saturating_sub(zpk.zeros.len())
}

/// s → s/wo (`lp2lp_zpk`).
pub fn lowpass_to_lowpass(zpk: &Zpk, wo: f64) -> Zpk {
    Zpk {
        zeros: zpk.zeros.iter().map(|z| z.scale(wo)).collect(),
        poles: zpk.poles.iter().map(|p| p.scale(wo)).collect(),
        gain: zpk.gain * wo.powi(relative_degree(zpk) as i32),
    }
}

fn negated(v: &[Complex]) -> Vec<Complex> {
    v.iter().map(|&x| -x).collect()
}

/// s → wo/s (`lp2hp_zpk`).
pub fn lowpass_to_highpass(zpk: &Zpk, wo: f64) -> Zpk {
    let w = Complex::real(wo);
    let mut zeros: Vec<Complex> = zpk.zeros.iter().map(|&z| w / z).collect();
    zeros.extend(std::iter::repeat_n(Complex::ZERO, relative_degree(zpk)));
    Zpk {
        zeros,
        poles: zpk.poles.iter().map(|&p| w / p).collect(),
        gain: zpk.gain * (product(&negated(&zpk.zeros)) / product(&negated(&zpk.poles))).re,
    }
}

/// Both roots r ± √(r² − wo²) of each r.
fn split_roots(roots: &[Complex], wo: f64) -> Vec<Complex> {
    let disc: Vec<Complex> = roots
        .iter()
        .map(|&r| (r * r - Complex::real(wo * wo)).principal_sqrt())
        .collect();
    let mut out: Vec<Complex> = roots.iter().zip(&disc).map(|(&r, &d)| r + d).collect();
    out.extend(roots.iter().zip(&disc).map(|(&r, &d)| r - d));
    out
}

/// s → (s² + wo²)/(s·bw) (`lp2bp_zpk`).
pub fn lowpass_to_bandpass(zpk: &Zpk, wo: f64, bw: f64) -> Zpk {
    let half = 0.5 * bw;
    let zl: Vec<Complex> = zpk.zeros.iter().map(|z| z.scale(half)).collect();
    let pl: Vec<Complex> = zpk.poles.iter().map(|p| p.scale(half)).collect();
    let mut zeros = split_roots(&zl, wo);
    zeros.extend(std::iter::repeat_n(Complex::ZERO, relative_degree(zpk)));
    Zpk {
        zeros,
        poles: split_roots(&pl, wo),
        gain: zpk.gain * bw.powi(relative_degree(zpk) as i32),
    }
}

/// s → s·bw/(s² + wo²) (`lp2bs_zpk`).
pub fn lowpass_to_bandstop(zpk: &Zpk, wo: f64, bw: f64) -> Zpk {
    let half = Complex::real(0.5 * bw);
    let zh: Vec<Complex> = zpk.zeros.iter().map(|&z| half / z).collect();
    let ph: Vec<Complex> = zpk.poles.iter().map(|&p| half / p).collect();
    let degree = relative_degree(zpk);
    let mut zeros = split_roots(&zh, wo);
    zeros.extend(std::iter::repeat_n(Complex::new(0.0, wo), degree));
    zeros.extend(std::iter::repeat_n(Complex::new(0.0, -wo), degree));
    Zpk {
        zeros,
        poles: split_roots(&ph, wo),
        gain: zpk.gain * (product(&negated(&zpk.zeros)) / product(&negated(&zpk.poles))).re,
    }
}

/// The bilinear transform s = 2·fs·(z − 1)/(z + 1) (`bilinear_zpk`);
/// zeros at infinity map to z = −1.
pub fn bilinear(zpk: &Zpk, fs: f64) -> Zpk {
    let fs2 = 2.0 * fs;
    let map = |r: &Complex| (*r + fs2) / (fs2 - *r);
    let mut zeros: Vec<Complex> = zpk.zeros.iter().map(map).collect();
    zeros.extend(std::iter::repeat_n(
        Complex::real(-1.0),
        relative_degree(zpk),
    ));
    let num: Vec<Complex> = zpk.zeros.iter().map(|&z| fs2 - z).collect();
    let den: Vec<Complex> = zpk.poles.iter().map(|&p| fs2 - p).collect();
    Zpk {
        zeros,
        poles: zpk.poles.iter().map(map).collect(),
        gain: zpk.gain * (product(&num) / product(&den)).re,
    }
}

/// Splits roots into one representative of each conjugate pair (positive
/// imaginary part, the pair averaged) and the real roots, each sorted, as
/// SciPy's `_cplxreal` (tolerance 100·ε·|z|).
fn conjugate_pairs(roots: &[Complex]) -> Result<(Vec<Complex>, Vec<Complex>), DesignError> {
    let tol = |z: Complex| 100.0 * f64::EPSILON * z.abs();
    let mut reals: Vec<Complex> = roots
        .iter()
        .filter(|z| z.im.abs() <= tol(**z))
        .map(|z| Complex::real(z.re))
        .collect();
    reals.sort_by(|a, b| a.re.total_cmp(&b.re));
    let by_real = |a: &Complex, b: &Complex| {
        a.re.total_cmp(&b.re)
            .then(a.im.abs().total_cmp(&b.im.abs()))
    };
    let mut positive: Vec<Complex> = roots.iter().filter(|z| z.im > tol(**z)).copied().collect();
    let mut negative: Vec<Complex> = roots.iter().filter(|z| z.im < -tol(**z)).copied().collect();
    if positive.len() != negative.len() {
        return Err(DesignError::Impossible(
            "roots do not come in conjugate pairs".into(),
        ));
    }
    positive.sort_by(by_real);
    negative.sort_by(by_real);
    let mut pairs = Vec::with_capacity(positive.len());
    for (p, n) in positive.iter().zip(&negative) {
        if (*p - n.conj()).abs() > tol(*p).max(1e-12) * 1e3 {
            return Err(DesignError::Impossible(
                "roots do not come in conjugate pairs".into(),
            ));
        }
        pairs.push(Complex::new(0.5 * (p.re + n.re), 0.5 * (p.im - n.im)));
    }
    Ok((pairs, reals))
}

/// Index of the root nearest to `to`, restricted to real or to complex
/// roots (`_nearest_real_complex_idx`).
fn nearest(from: &[Complex], to: Complex, which: Which) -> Option<usize> {
    let mut order: Vec<usize> = (0..from.len()).collect();
    order.sort_by(|&a, &b| (from[a] - to).abs().total_cmp(&(from[b] - to).abs()));
    order.into_iter().find(|&i| match which {
        Which::Any => true,
        Which::Real => from[i].is_real(),
        Which::Complex => !from[i].is_real(),
    })
}

#[derive(Clone, Copy)]
enum Which {
    Any,
    Real,
    Complex,
}

/// The pole nearest the unit circle.
fn worst(poles: &[Complex]) -> usize {
    let mut best = 0;
    for (i, p) in poles.iter().enumerate() {
        if (1.0 - p.abs()).abs() < (1.0 - poles[best].abs()).abs() {
            best = i;
        }
    }
    best
}

/// Coefficients of Π (x − r) for up to two roots, highest power first,
/// right-aligned into three slots (`zpk2tf` of one section).
fn quadratic(roots: &[Complex]) -> [f64; 3] {
    match roots {
        [] => [0.0, 0.0, 1.0],
        [r] => [0.0, 1.0, -r.re],
        [a, b] => [1.0, -(*a + *b).re, (*a * *b).re],
        _ => unreachable!("a section has at most two roots"),
    }
}

fn section(zeros: &[Complex], poles: &[Complex]) -> [f64; 6] {
    let b = quadratic(zeros);
    let a = quadratic(poles);
    [b[0], b[1], b[2], a[0], a[1], a[2]]
}

/// Second-order sections from zeros, poles and gain with SciPy's
/// `zpk2sos(pairing='nearest')`: the pole nearest the unit circle goes
/// last, each pole pair takes its nearest zeros, and the gain goes into
/// the first section.
///
/// # Errors
/// [`DesignError::Impossible`] when roots do not come in conjugate pairs.
pub fn zpk_to_sos(zpk: &Zpk) -> Result<Sos, DesignError> {
    let mut z = zpk.zeros.clone();
    let mut p = zpk.poles.clone();
    if z.is_empty() && p.is_empty() {
        return Sos::new(vec![[zpk.gain, 0.0, 0.0, 1.0, 0.0, 0.0]]);
    }
    while p.len() < z.len() {
        p.push(Complex::ZERO);
    }
    while z.len() < p.len() {
        z.push(Complex::ZERO);
    }
    let n_sections = p.len().div_ceil(2);
    if p.len() % 2 == 1 {
        p.push(Complex::ZERO);
        z.push(Complex::ZERO);
    }
    let (zc, zr) = conjugate_pairs(&z)?;
    let (pc, pr) = conjugate_pairs(&p)?;
    let mut z: Vec<Complex> = zc.into_iter().chain(zr).collect();
    let mut p: Vec<Complex> = pc.into_iter().chain(pr).collect();

    let mut sections = vec![[0.0; 6]; n_sections];
    let reals = |v: &[Complex]| v.iter().filter(|r| r.is_real()).count();
    for si in (0..n_sections).rev() {
        let p1 = p.remove(worst(&p));
        let take = |z: &mut Vec<Complex>, which| nearest(z, p1, which).map(|i| z.remove(i));
        if p1.is_real() && reals(&p) == 0 {
            // The last real pole: pair it with the nearest real zero.
            let z1 = take(&mut z, Which::Real).ok_or_else(|| {
                DesignError::Impossible("no real zero left for a real pole".into())
            })?;
            sections[si] = section(&[z1, Complex::ZERO], &[p1, Complex::ZERO]);
        } else if p.len() + 1 == z.len() && !p1.is_real() && reals(&p) == 1 && reals(&z) == 1 {
            // One real pole and one real zero left besides this pair: the
            // pair must take a complex zero.
            let z1 = take(&mut z, Which::Complex)
                .ok_or_else(|| DesignError::Impossible("no complex zero left".into()))?;
            sections[si] = section(&[z1, z1.conj()], &[p1, p1.conj()]);
        } else {
            let p2 = if p1.is_real() {
                let real_idx: Vec<usize> = (0..p.len()).filter(|&i| p[i].is_real()).collect();
                let candidates: Vec<Complex> = real_idx.iter().map(|&i| p[i]).collect();
                p.remove(real_idx[worst(&candidates)])
            } else {
                p1.conj()
            };
            sections[si] = match take(&mut z, Which::Any) {
                None => section(&[], &[p1, p2]),
                Some(z1) if !z1.is_real() => section(&[z1, z1.conj()], &[p1, p2]),
                Some(z1) => match take(&mut z, Which::Real) {
                    Some(z2) => section(&[z1, z2], &[p1, p2]),
                    None => section(&[z1], &[p1, p2]),
                },
            };
        }
    }
    for c in &mut sections[0][..3] {
        *c *= zpk.gain;
    }
    Sos::new(sections)
}

/// A minimum-order request: passband and stopband edges (one each for
/// low/high-pass, two each for band filters), ripple and attenuation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OrderSpec {
    pub passband_hz: Vec<f64>,
    pub stopband_hz: Vec<f64>,
    pub ripple_db: f64,
    pub attenuation_db: f64,
    pub sample_rate_hz: f64,
}

/// The minimum order and the natural frequencies (Hz) to design with.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MinimumOrder {
    pub order: usize,
    pub band: Band,
    pub natural_hz: Vec<f64>,
}

/// The (fractional) order the degree equation asks for:
/// K(1/nat²)·K'(arg1²) / (K'(1/nat²)·K(arg1²)).
fn order_ratio(nat: f64, arg1_sq: f64) -> f64 {
    let arg0_sq = 1.0 / (nat * nat);
    ellipk(arg0_sq) * ellipkm1(arg1_sq) / (ellipkm1(arg0_sq) * ellipk(arg1_sq))
}

fn bandstop_nat(passb: [f64; 2], stopb: [f64; 2]) -> f64 {
    stopb
        .iter()
        .map(|&s| (s * (passb[0] - passb[1]) / (s * s - passb[0] * passb[1])).abs())
        .fold(f64::INFINITY, f64::min)
}

impl OrderSpec {
    /// The lowest elliptic order meeting the specification
    /// (`scipy.signal.ellipord(wp, ws, rp, rs, fs=fs)`); the band type
    /// follows from the edges as in SciPy. For band-stop filters SciPy
    /// widens the passband edges by a bounded minimisation stopped at
    /// 1e−5; this one converges fully, so its natural frequencies can
    /// differ from SciPy's in the fifth digit (the order does not).
    ///
    /// # Errors
    /// [`DesignError::Invalid`] naming the bad field.
    pub fn minimum_order(&self) -> Result<MinimumOrder, DesignError> {
        check_ripple(self.ripple_db, self.attenuation_db)?;
        check_sample_rate(self.sample_rate_hz)?;
        let n = self.passband_hz.len();
        if !(1..=2).contains(&n) || self.stopband_hz.len() != n {
            return Err(invalid(
                "stopband_hz",
                format!(
                    "{:?} against passband {:?}",
                    self.stopband_hz, self.passband_hz
                ),
                "one passband and one stopband edge, or two of each",
            ));
        }
        check_edges("passband_hz", &self.passband_hz, self.sample_rate_hz)?;
        check_edges("stopband_hz", &self.stopband_hz, self.sample_rate_hz)?;
        let fs = self.sample_rate_hz;
        let band = match (n, self.passband_hz[0] >= self.stopband_hz[0]) {
            (1, false) => Band::Lowpass,
            (1, true) => Band::Highpass,
            (_, false) => Band::Bandstop,
            (_, true) => Band::Bandpass,
        };
        if n == 2 {
            let (p, s) = (&self.passband_hz, &self.stopband_hz);
            let nested = match band {
                Band::Bandpass => s[0] < p[0] && p[1] < s[1],
                _ => p[0] < s[0] && s[1] < p[1],
            };
            if !nested {
                return Err(invalid(
                    "stopband_hz",
                    format!("{s:?} against passband {p:?}"),
                    "band edges that nest (stop < pass < pass < stop for band-pass, the reverse for band-stop)",
                ));
            }
        }
        let warp = |f: f64| (PI * (2.0 * f / fs) / 2.0).tan();
        let mut passb: Vec<f64> = self.passband_hz.iter().map(|&f| warp(f)).collect();
        let stopb: Vec<f64> = self.stopband_hz.iter().map(|&f| warp(f)).collect();
        let arg1_sq = pow10m1(0.1 * self.ripple_db) / pow10m1(0.1 * self.attenuation_db);
        let nat = match band {
            Band::Lowpass => stopb[0] / passb[0],
            Band::Highpass => passb[0] / stopb[0],
            Band::Bandpass => stopb
                .iter()
                .map(|&s| ((s * s - passb[0] * passb[1]) / (s * (passb[0] - passb[1]))).abs())
                .fold(f64::INFINITY, f64::min),
            Band::Bandstop => {
                let s = [stopb[0], stopb[1]];
                let objective = |pb: [f64; 2]| order_ratio(bandstop_nat(pb, s), arg1_sq);
                let p1 = passb[1];
                passb[0] = minimise_bounded(|w| objective([w, p1]), passb[0], s[0] - 1e-12, 1e-12);
                let p0 = passb[0];
                passb[1] = minimise_bounded(|w| objective([p0, w]), s[1] + 1e-12, passb[1], 1e-12);
                bandstop_nat([passb[0], passb[1]], s)
            }
        };
        let ratio = order_ratio(nat, arg1_sq);
        if !ratio.is_finite() {
            return Err(DesignError::Impossible(format!(
                "no finite order meets {} dB ripple and {} dB attenuation with these edges",
                self.ripple_db, self.attenuation_db
            )));
        }
        let order = ratio.ceil() as usize;
        let natural_hz = passb
            .iter()
            .map(|&w| w.atan() * 2.0 / PI * fs / 2.0)
            .collect();
        Ok(MinimumOrder {
            order,
            band,
            natural_hz,
        })
    }
}
