//! Static friction as data: the breakaway force of every stick, with the
//! stick's duration, their statistics, and the fit of breakaway force
//! against stick duration (ageing).
//!
//! Paper-on-paper and many other interfaces grow stronger while they stick:
//! the static coefficient rises with the logarithm of the contact's age,
//!
//! ```text
//! Fs(t) = s0 + B·ln(1 + t/t0)
//! ```
//!
//! (Heslot, Baumberger, Perrin, Caroli and Caroli, Phys. Rev. E 49, 4973,
//! 1994; the `1 +` keeps it finite for sticks shorter than the cut-off
//! t0). For a fixed t0 the form is linear in (s0, B); the fit profiles t0
//! over a logarithmic grid spanning the observed stick durations, refines
//! it by golden-section search on ln t0, and takes standard errors from the
//! Jacobian in (s0, B, ln t0) at the optimum, s²·(JᵀJ)⁻¹ with s² the
//! residual variance. When every stick is much longer than t0 the data only
//! see B·ln t: t0 and s0 are then confounded, and t0 is reported as not
//! determined (no standard error; the rule: JᵀJ conditioned worse than
//! 1e12, or ln t0 uncertain by more than 1, a factor e) with a warning that
//! says so, s0 and B with their errors at the fitted t0.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::lsq;

/// Why ageing cannot be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StaticsError {
    #[error("{n} breakaways are too few to fit ageing; at least {needed} are needed")]
    TooFew { n: usize, needed: usize },
    #[error("breakaway {index}: stick duration {value} s and force {force}: expected a finite duration > 0 and a finite force")]
    Invalid {
        index: usize,
        value: f64,
        force: f64,
    },
    #[error("every stick lasts {value} s: ageing needs a range of stick durations")]
    NoRange { value: f64 },
}

/// The least breakaways an ageing fit takes.
const MIN_AGEING: usize = 8;

/// Stick durations must span at least this factor for ageing to be
/// fitted at all (a decade would be better; below a factor 2 the slope is
/// a difference of nearly equal forces).
const MIN_DURATION_RATIO: f64 = 2.0;

/// A fitted ageing law Fs(t) = s0 + B·ln(1 + t/t0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ageing {
    pub s0: f64,
    pub b: f64,
    pub t0_s: f64,
    /// Standard errors of s0, B and t0 (`None`: not determined by the data).
    pub s0_stderr: Option<f64>,
    pub b_stderr: Option<f64>,
    pub t0_stderr_s: Option<f64>,
    /// Correlation of s0 and B.
    pub s0_b_correlation: Option<f64>,
    /// RMS residual about the fit (the event-to-event scatter ageing does
    /// not explain).
    pub rmse: f64,
    pub n: usize,
    /// The shortest and longest stick, s.
    pub duration_range_s: [f64; 2],
    pub warnings: Vec<String>,
}

impl Ageing {
    /// Fs(t).
    pub fn eval(&self, t_s: f64) -> f64 {
        self.s0 + self.b * (t_s / self.t0_s).ln_1p()
    }
}

/// The breakaway forces of one slip direction: how many, their mean,
/// spread and range, and the ageing fit when the data allow one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StaticSummary {
    pub count: usize,
    pub mean: f64,
    /// Sample standard deviation (event-to-event spread).
    pub std: f64,
    /// Standard error of the mean, std/√count.
    pub mean_stderr: f64,
    pub median: f64,
    pub min: f64,
    pub max: f64,
    /// The fit against stick duration; `None` with the reason in
    /// `ageing_note` when it cannot be made.
    pub ageing: Option<Ageing>,
    pub ageing_note: Option<String>,
    /// How the breakaway force moves over the recording (a straight line
    /// against the time of each breakaway); `None` for fewer than
    /// [`MIN_TREND_EVENTS`] breakaways.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trend: Option<Trend>,
}

/// The breakaway force against time: a sensor's drift moves it (the zero
/// of a displacement is a spring force), and so do wear and running-in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trend {
    /// Slope of the force against time and its standard error, N/s.
    pub slope_n_per_s: f64,
    pub slope_stderr_n_per_s: f64,
    /// From the first breakaway to the last, s.
    pub span_s: f64,
    /// slope × span over |mean|: the change over the recording, relative
    /// (positive when the force grows towards positive values).
    pub change: f64,
    /// Said when the change exceeds [`TREND_TOLERANCE`] and five standard
    /// errors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warning: Option<String>,
}

/// Fewest breakaways a trend is fitted to.
pub const MIN_TREND_EVENTS: usize = 8;

/// A change of the breakaway force over the recording beyond this share
/// of its mean (and five standard errors) is said.
pub const TREND_TOLERANCE: f64 = 0.02;

/// The straight line through `force` against `t_s` (see [`Trend`]).
pub fn trend(t_s: &[f64], force: &[f64]) -> Option<Trend> {
    let n = force.len().min(t_s.len());
    if n < MIN_TREND_EVENTS {
        return None;
    }
    let (t, f) = (&t_s[..n], &force[..n]);
    let line = Line::fit(t, f);
    if line.sxx.is_nan() || line.sxx <= 0.0 {
        return None;
    }
    let (slope, mf) = (line.slope, line.mean);
    let se = (line.rss / (n - 2) as f64 / line.sxx).sqrt();
    let span = t[n - 1] - t[0];
    let change = slope * span / mf.abs();
    let warning = (change.abs() > TREND_TOLERANCE && slope.abs() > 5.0 * se).then(|| {
        format!(
            "the breakaway force's magnitude {} by {:.1} % over the recording's {span:.0} s ({:.3e} ± {:.1e} N/s): \
             a sensor that drifts (tare it again, or more often) or a contact that wears or runs in; \
             a mean over the recording mixes the two ends",
            if slope * mf > 0.0 { "rises" } else { "falls" },
            100.0 * change.abs(),
            slope,
            se
        )
    });
    Some(Trend {
        slope_n_per_s: slope,
        slope_stderr_n_per_s: se,
        span_s: span,
        change,
        warning,
    })
}

/// Count, mean and sample standard deviation of some values (0 for one).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spread {
    pub count: usize,
    pub mean: f64,
    pub std: f64,
}

impl Spread {
    /// The spread of `values`; `None` when there are none.
    pub fn of(values: &[f64]) -> Option<Spread> {
        if values.is_empty() {
            return None;
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        Some(Spread {
            count: values.len(),
            mean,
            std: var.sqrt(),
        })
    }
}

impl StaticSummary {
    /// What the summary warns of: the ageing fit's warnings (prefixed
    /// "ageing: ") and the trend's.
    pub fn warnings(&self) -> Vec<String> {
        let ageing = self.ageing.iter().flat_map(|a| &a.warnings);
        let trend = self.trend.iter().filter_map(|t| t.warning.as_ref());
        ageing
            .map(|w| format!("ageing: {w}"))
            .chain(trend.cloned())
            .collect()
    }
}

/// The breakaways of one direction pooled over recordings: their count,
/// mean and sample standard deviation (the spread within and between the
/// recordings); `None` when there are none.
pub fn pooled<'a>(summaries: impl IntoIterator<Item = &'a StaticSummary>) -> Option<Spread> {
    let parts: Vec<&StaticSummary> = summaries.into_iter().filter(|s| s.count > 0).collect();
    let n: usize = parts.iter().map(|s| s.count).sum();
    if n == 0 {
        return None;
    }
    let mean = parts.iter().map(|s| s.mean * s.count as f64).sum::<f64>() / n as f64;
    let ss: f64 = parts
        .iter()
        .map(|s| {
            (s.count as f64 - 1.0).max(0.0) * s.std * s.std
                + s.count as f64 * (s.mean - mean).powi(2)
        })
        .sum();
    Some(Spread {
        count: n,
        mean,
        std: (ss / (n as f64 - 1.0).max(1.0)).sqrt(),
    })
}

/// How far beyond the curve's own static value (a fraction of the mean
/// breakaway) the mean breakaway must lie before the law sticks up to the measured one …
pub const GAP_TOLERANCE: f64 = 0.05;
/// … and by how many of its standard errors.
pub const GAP_Z: f64 = 3.0;

/// What the static limits the data show (the breakaways, or output
/// error's per-cycle limits) say of a fitted branch's static value (`sign`
/// +1 for slip+, −1 for slip−; forces signed as the branch).
#[derive(Debug, Clone, PartialEq)]
pub enum StaticCheck {
    /// Within [`GAP_TOLERANCE`] or [`GAP_Z`] standard errors: the branch's
    /// own static value stands.
    Agrees,
    /// The limits lie beyond the curve's static value and its kinetic
    /// force at zero slip: the curve, fitted to the slips, does not reach
    /// the static level (a static–kinetic gap its form cannot hold). The
    /// law sticks up to their mean.
    Gap(super::model_file::StaticLimit),
    /// The curve's static value lies beyond the limits: the simulated
    /// block sticks longer than the measured one (said as a warning; a
    /// limit below the curve cannot be used, the block would stop at once).
    Above(String),
}

/// Compares a branch's static value with the static limits `measured` in
/// its direction (`source` says what they are, for the messages; see
/// `docs/laws.md`, "A static limit apart from the curve").
pub fn check_static(
    branch: &crate::model::Branch,
    sign: f64,
    measured: &Spread,
    source: &str,
) -> StaticCheck {
    let own = branch.static_value();
    let m = measured.mean;
    let se = measured.std / (measured.count as f64).sqrt();
    let gap = sign * (m - own);
    let beyond = |d: f64| d > GAP_TOLERANCE * m.abs() && d > GAP_Z * se;
    let pct = 100.0 * gap.abs() / m.abs();
    if beyond(gap) && branch.static_limit_fault(sign, m).is_none() {
        StaticCheck::Gap(super::model_file::StaticLimit {
            value: m,
            stderr: se,
            count: measured.count,
            source: source.to_string(),
            curve_static_value: own,
            reason: format!(
                "the curve fitted to the slips meets zero slip at {own:.4e}, {pct:.0} % below the mean of {} {source}, {m:.4e} ± {se:.1e}: the law sticks up to that mean and slips on the curve",
                measured.count
            ),
        })
    } else if beyond(-gap) {
        StaticCheck::Above(format!(
            "the static value {own:.4e} is {pct:.0} % above the mean of {} {source}, {m:.4e} ± {se:.1e}: simulated, the block sticks longer than the measured one",
            measured.count
        ))
    } else {
        StaticCheck::Agrees
    }
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// The summary of breakaway forces `force` (signed) after sticks lasting
/// `stick_s`, at times `t_s`; `None` when there are none.
pub fn summarise(stick_s: &[f64], force: &[f64], t_s: &[f64]) -> Option<StaticSummary> {
    let Spread {
        count: n,
        mean,
        std,
    } = Spread::of(force)?;
    let (ageing, ageing_note) = match fit_ageing(stick_s, force) {
        Ok(a) => (Some(a), None),
        Err(e) => (None, Some(e.to_string())),
    };
    Some(StaticSummary {
        count: n,
        mean,
        std,
        mean_stderr: std / (n as f64).sqrt(),
        median: median(force),
        min: force.iter().copied().fold(f64::INFINITY, f64::min),
        max: force.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ageing,
        ageing_note,
        trend: trend(t_s, force),
    })
}

/// The least-squares line f ≈ intercept + slope·x.
pub(crate) struct Line {
    pub(crate) intercept: f64,
    pub(crate) slope: f64,
    /// The mean of f.
    pub(crate) mean: f64,
    /// Σ(x − x̄)²; 0 when x does not vary (the slope is then 0).
    pub(crate) sxx: f64,
    /// The residual sum of squares.
    pub(crate) rss: f64,
}

impl Line {
    pub(crate) fn fit(x: &[f64], f: &[f64]) -> Line {
        let n = x.len() as f64;
        let (mx, mf) = (x.iter().sum::<f64>() / n, f.iter().sum::<f64>() / n);
        let sxx: f64 = x.iter().map(|xi| (xi - mx).powi(2)).sum();
        let sxf: f64 = x.iter().zip(f).map(|(xi, fi)| (xi - mx) * (fi - mf)).sum();
        let slope = if sxx > 0.0 { sxf / sxx } else { 0.0 };
        let intercept = mf - slope * mx;
        let rss = x
            .iter()
            .zip(f)
            .map(|(xi, fi)| (fi - intercept - slope * xi).powi(2))
            .sum();
        Line {
            intercept,
            slope,
            mean: mf,
            sxx,
            rss,
        }
    }
}

/// Least squares of (s0, B) at a fixed t0: the residual sum of squares and
/// the pair.
fn linear_at(t: &[f64], f: &[f64], t0: f64) -> (f64, f64, f64) {
    let g: Vec<f64> = t.iter().map(|&ti| (ti / t0).ln_1p()).collect();
    let line = Line::fit(&g, f);
    (line.rss, line.intercept, line.slope)
}

/// The number of breakaways fitted and the shortest and longest sticks;
/// refuses fewer than [`MIN_AGEING`] breakaways, a non-finite or
/// non-positive duration, and durations spanning less than
/// [`MIN_DURATION_RATIO`].
fn check_sticks(stick_s: &[f64], force: &[f64]) -> Result<(usize, f64, f64), StaticsError> {
    let n = stick_s.len().min(force.len());
    if n < MIN_AGEING {
        return Err(StaticsError::TooFew {
            n,
            needed: MIN_AGEING,
        });
    }
    for (i, (&t, &f)) in stick_s.iter().zip(force).enumerate() {
        if !(t.is_finite() && t > 0.0 && f.is_finite()) {
            return Err(StaticsError::Invalid {
                index: i,
                value: t,
                force: f,
            });
        }
    }
    let t = &stick_s[..n];
    let lo = t.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = t.iter().copied().fold(0.0, f64::max);
    if hi < MIN_DURATION_RATIO * lo {
        return Err(StaticsError::NoRange { value: lo });
    }
    Ok((n, lo, hi))
}

/// The ln t0 of least residual from `a` to `z`: the first least of a grid
/// of 60 steps (its costs in parallel), refined by golden section about it.
fn profile_ln_t0(t: &[f64], f: &[f64], a: f64, z: f64) -> f64 {
    let grid = 60;
    let cost = |u: f64| linear_at(t, f, u.exp()).0;
    // The grid's costs in parallel; the first least one, as in order.
    use rayon::prelude::*;
    let costs: Vec<(f64, f64)> = (0..=grid)
        .into_par_iter()
        .map(|k| {
            let u = a + (z - a) * k as f64 / grid as f64;
            (cost(u), u)
        })
        .collect();
    let mut best = (f64::INFINITY, a);
    for &(c, u) in &costs {
        if c < best.0 {
            best = (c, u);
        }
    }
    // Golden section about the best grid point.
    let h = (z - a) / grid as f64;
    let (mut l, mut r) = ((best.1 - h).max(a), (best.1 + h).min(z));
    // Each step keeps one interior point and its cost, so one new cost is
    // computed per step; 60 steps shrink the bracket by 0.618^60 ≈ 3e-13.
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let (mut m1, mut m2) = (r - phi * (r - l), l + phi * (r - l));
    let (mut c1, mut c2) = (cost(m1), cost(m2));
    for _ in 0..60 {
        if c1 < c2 {
            (r, m2, c2) = (m2, m1, c1);
            m1 = r - phi * (r - l);
            c1 = cost(m1);
        } else {
            (l, m1, c1) = (m1, m2, c2);
            m2 = l + phi * (r - l);
            c2 = cost(m2);
        }
    }
    0.5 * (l + r)
}

/// JᵀJ of the fit at the sticks `t`, with J the Jacobian in (s0, B,
/// ln t0): 1, ln(1 + t/t0), −B·t/(t0 + t).
fn normal_matrix(t: &[f64], t0: f64, b: f64) -> [[f64; 3]; 3] {
    let mut jtj = [[0.0; 3]; 3];
    for &ti in t {
        let row = [1.0, (ti / t0).ln_1p(), -b * ti / (t0 + ti)];
        for i in 0..3 {
            for j in 0..3 {
                jtj[i][j] += row[i] * row[j];
            }
        }
    }
    jtj
}

/// The standard errors of s0, B and t0 and the correlation of s0 and B,
/// from the normal matrix `jtj` and the residual variance `s2` at the
/// fitted `t0`: the full covariance when the problem is well conditioned
/// and ln t0 is known to better than a factor e, else (with a warning
/// that t0 is not determined) those of the two-parameter problem at t0.
fn standard_errors(
    jtj: &[[f64; 3]; 3],
    s2: f64,
    t0: f64,
    warnings: &mut Vec<String>,
) -> (Option<f64>, Option<f64>, Option<f64>, Option<f64>) {
    // The one least-squares layer's information matrix: equilibrated, a
    // direction undetermined beyond a condition number of 1e12, as in
    // every fit.
    let h = DMatrix::from_fn(3, 3, |i, j| jtj[i][j]);
    let info = lsq::Information::of_normal(&h);
    let full = (!info.failed && !info.undetermined().contains(&true))
        .then(|| info.inverse())
        .filter(|c| s2 * c[(2, 2)] <= 1.0);
    if let Some(c) = full {
        let se = |i: usize| (s2 * c[(i, i)]).max(0.0).sqrt();
        (
            Some(se(0)),
            Some(se(1)),
            Some(t0 * se(2)),
            Some(c[(0, 1)] / (c[(0, 0)] * c[(1, 1)]).sqrt()),
        )
    } else {
        // t0 is not determined: standard errors of (s0, B) at the fitted
        // t0 from the two-parameter problem.
        warnings.push(format!(
            "t0 is not determined: every stick is much longer than the fitted t0 = {t0:.3e} s, so the data show only B·ln(t); s0 is given at that t0"
        ));
        let two = lsq::Information::of_normal(&h.view((0, 0), (2, 2)).into_owned());
        if two.failed || two.undetermined().contains(&true) {
            return (None, None, None, None);
        }
        let c = two.inverse();
        (
            Some((s2 * c[(0, 0)]).max(0.0).sqrt()),
            Some((s2 * c[(1, 1)]).max(0.0).sqrt()),
            None,
            Some(c[(0, 1)] / (c[(0, 0)] * c[(1, 1)]).sqrt()),
        )
    }
}

/// Fits Fs(t) = s0 + B·ln(1 + t/t0) to breakaway forces `force` after
/// sticks of `stick_s` seconds.
///
/// # Errors
/// [`StaticsError`]: fewer than 8 breakaways, a non-finite or non-positive
/// duration, or durations spanning less than a factor 2.
pub fn fit_ageing(stick_s: &[f64], force: &[f64]) -> Result<Ageing, StaticsError> {
    let (n, lo, hi) = check_sticks(stick_s, force)?;
    let (t, f) = (&stick_s[..n], &force[..n]);
    // Profile ln t0 from 1e-3 of the shortest stick to 10 times the
    // longest: below, ln(1 + t/t0) is ln t − ln t0 for every stick; above,
    // it is t/t0, a straight line.
    let (a, z) = ((1e-3 * lo).ln(), (10.0 * hi).ln());
    let u = profile_ln_t0(t, f, a, z);
    let t0 = u.exp();
    let (rss, s0, b) = linear_at(t, f, t0);
    let dof = (n - 3).max(1) as f64;
    let s2 = rss / dof;
    let jtj = normal_matrix(t, t0, b);
    let mut warnings = Vec::new();
    let (s0_se, b_se, t0_se, corr) = standard_errors(&jtj, s2, t0, &mut warnings);
    if u <= a + 1e-9 || u >= z - 1e-9 {
        warnings.push(format!(
            "t0 = {t0:.3e} s lies at the end of the range searched ([{:.3e}, {:.3e}] s)",
            a.exp(),
            z.exp()
        ));
    }
    if let Some(se) = b_se {
        if b.abs() < 2.0 * se {
            warnings.push(format!(
                "no significant ageing: B = {b:.3e} ± {se:.1e} is within two standard errors of zero"
            ));
        }
    }
    if hi < 10.0 * lo {
        warnings.push(format!(
            "stick durations span only a factor {:.1} (less than a decade): the logarithmic slope is weakly determined",
            hi / lo
        ));
    }
    Ok(Ageing {
        s0,
        b,
        t0_s: t0,
        s0_stderr: s0_se,
        b_stderr: b_se,
        t0_stderr_s: t0_se,
        s0_b_correlation: corr,
        rmse: (rss / n as f64).sqrt(),
        n,
        duration_range_s: [lo, hi],
        warnings,
    })
}

#[cfg(test)]
mod tests {

    /// A straight line with alternating ±e scatter: the least-squares line
    /// is the line itself (the scatter is orthogonal to a line over
    /// evenly spaced pairs), its standard error the closed form
    /// √(Σr²/(n − 2)/Σ(t − t̄)²).
    #[test]
    fn the_trend_is_the_least_squares_line_and_is_said_when_it_matters() {
        let n = 40;
        let t: Vec<f64> = (0..n).map(|i| 10.0 * i as f64).collect();
        let scatter = |i: usize| if (i / 2) % 2 == 0 { 1e-3 } else { -1e-3 } * if i % 2 == 0 { 1.0 } else { -1.0 };
        for (slope, said) in [(0.0, false), (1e-5, false), (2e-4, true), (-2e-4, true)] {
            let f: Vec<f64> = (0..n).map(|i| 1.0 + slope * t[i] + scatter(i)).collect();
            let tr = super::trend(&t, &f).unwrap();
            let mt = t.iter().sum::<f64>() / n as f64;
            let stt: f64 = t.iter().map(|v| (v - mt).powi(2)).sum();
            let fitted_slope = tr.slope_n_per_s;
            let rss: f64 = (0..n)
                .map(|i| {
                    let mf = f.iter().sum::<f64>() / n as f64;
                    (f[i] - mf - fitted_slope * (t[i] - mt)).powi(2)
                })
                .sum();
            assert!(
                (fitted_slope - slope).abs() < 1e-7,
                "{fitted_slope} vs {slope}"
            );
            assert!((tr.slope_stderr_n_per_s - (rss / (n - 2) as f64 / stt).sqrt()).abs() < 1e-15);
            assert!((tr.span_s - 390.0).abs() < 1e-12);
            // 2e-4 N/s over 390 s is 7.8 % of 1 N: said; 1e-5 N/s is 0.4 %.
            assert_eq!(tr.warning.is_some(), said, "{slope}: {:?}", tr.warning);
            if slope < 0.0 {
                assert!(tr.warning.unwrap().contains("falls by"));
            }
        }
        // The same for negative forces: a magnitude that grows rises.
        let f: Vec<f64> = (0..n).map(|i| -1.0 - 2e-4 * t[i]).collect();
        let w = super::trend(&t, &f).unwrap().warning.unwrap();
        assert!(w.contains("rises by 7.5 %"), "{w}"); // 0.078 N over a mean of 1.039 N
        assert!(super::trend(&t[..7], &f[..7]).is_none());
    }
    use super::*;

    /// Deterministic Gaussian noise (SplitMix64 and Box–Muller).
    struct Rng(u64);

    impl Rng {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 + 1e-18
        }
        fn gaussian(&mut self) -> f64 {
            (-2.0 * self.uniform().ln()).sqrt()
                * (2.0 * std::f64::consts::PI * self.uniform()).cos()
        }
    }

    /// Stick durations log-uniform over three decades about t0.
    fn durations(n: usize, rng: &mut Rng) -> Vec<f64> {
        (0..n)
            .map(|_| 10f64.powf(-2.0 + 3.0 * rng.uniform()))
            .collect()
    }

    #[test]
    fn exact_ageing_is_recovered_with_its_cutoff() {
        // s0 = 0.30, B = 0.012, t0 = 0.05 s; durations from 10 ms to 10 s
        // straddle t0, so all three parameters are determined: the fit is
        // exact to the golden search's resolution (ln t0 to ~1e-12).
        let mut rng = Rng(3);
        let t = durations(200, &mut rng);
        let f: Vec<f64> = t
            .iter()
            .map(|&ti| 0.30 + 0.012 * (ti / 0.05).ln_1p())
            .collect();
        let a = fit_ageing(&t, &f).unwrap();
        assert!((a.s0 - 0.30).abs() < 1e-9, "{a:?}");
        assert!((a.b - 0.012).abs() < 1e-9, "{a:?}");
        assert!((a.t0_s / 0.05 - 1.0).abs() < 1e-6, "{a:?}");
        assert!(a.rmse < 1e-10 && a.t0_stderr_s.is_some(), "{a:?}");
        assert!(a.warnings.is_empty(), "{:?}", a.warnings);
    }

    #[test]
    fn standard_errors_cover_the_truth_over_many_seeds() {
        // Scatter σ = 0.004 (a third of B); 40 seeds of 150 breakaways.
        // The 95 % interval of B (±1.96 standard errors) must cover the
        // truth in at least 85 % of them (binomial: the expected 38/40
        // falls below 34 with probability < 1 %), and the spread of the
        // estimates must match the mean standard error within 30 %.
        let (s0, b, t0) = (0.30, 0.012, 0.05);
        let mut covered = 0;
        let (mut est, mut ses) = (Vec::new(), Vec::new());
        for seed in 0..40 {
            let mut rng = Rng(100 + seed);
            let t = durations(150, &mut rng);
            let f: Vec<f64> = t
                .iter()
                .map(|&ti| s0 + b * (ti / t0).ln_1p() + 0.004 * rng.gaussian())
                .collect();
            let a = fit_ageing(&t, &f).unwrap();
            let se = a.b_stderr.unwrap();
            covered += usize::from((a.b - b).abs() <= 1.96 * se);
            est.push(a.b);
            ses.push(se);
        }
        assert!(covered >= 34, "coverage {covered}/40");
        let m = est.iter().sum::<f64>() / est.len() as f64;
        let spread = (est.iter().map(|e| (e - m).powi(2)).sum::<f64>() / 39.0).sqrt();
        let mean_se = ses.iter().sum::<f64>() / ses.len() as f64;
        assert!(
            (spread / mean_se - 1.0).abs() < 0.3,
            "spread {spread} vs stderr {mean_se}"
        );
    }

    #[test]
    fn a_cutoff_below_every_stick_is_reported_as_undetermined() {
        // t0 = 1e-4 s but the sticks last 0.1–10 s: ln(1 + t/t0) ≈ ln t −
        // ln t0, so only B is seen; s0 and t0 trade off along a line.
        let mut rng = Rng(9);
        let t: Vec<f64> = (0..100)
            .map(|_| 10f64.powf(-1.0 + 2.0 * rng.uniform()))
            .collect();
        let f: Vec<f64> = t
            .iter()
            .map(|&ti| 0.3 + 0.01 * (ti / 1e-4).ln_1p() + 1e-3 * rng.gaussian())
            .collect();
        let a = fit_ageing(&t, &f).unwrap();
        assert!(a.t0_stderr_s.is_none(), "{a:?}");
        assert!(
            a.warnings
                .iter()
                .any(|w| w.contains("t0 is not determined")),
            "{:?}",
            a.warnings
        );
        // The slope is still measured: B within 5 standard errors.
        assert!((a.b - 0.01).abs() < 5.0 * a.b_stderr.unwrap(), "{a:?}");
        // And the curve over the data is right whatever t0.
        for &ti in &[0.2f64, 1.0, 5.0] {
            let truth = 0.3 + 0.01 * (ti / 1e-4).ln_1p();
            assert!((a.eval(ti) - truth).abs() < 2e-3, "{ti}");
        }
    }

    #[test]
    fn no_ageing_and_bad_inputs_are_said_plainly() {
        let mut rng = Rng(21);
        let t = durations(60, &mut rng);
        let f: Vec<f64> = t.iter().map(|_| 0.33 + 0.005 * rng.gaussian()).collect();
        let a = fit_ageing(&t, &f).unwrap();
        assert!(
            a.warnings
                .iter()
                .any(|w| w.contains("no significant ageing")),
            "{:?}",
            a.warnings
        );
        assert!(matches!(
            fit_ageing(&t[..5], &f[..5]),
            Err(StaticsError::TooFew { n: 5, .. })
        ));
        let flat = vec![0.5; 20];
        assert!(matches!(
            fit_ageing(&flat, &f[..20]),
            Err(StaticsError::NoRange { .. })
        ));
        let mut bad = t.clone();
        bad[3] = -1.0;
        assert!(matches!(
            fit_ageing(&bad, &f),
            Err(StaticsError::Invalid { index: 3, .. })
        ));
        let s = summarise(&t, &f, &t).unwrap();
        assert_eq!(s.count, 60);
        assert!((s.mean - 0.33).abs() < 3.0 * s.mean_stderr + 1e-12);
        assert!(s.min <= s.median && s.median <= s.max);
        assert!(summarise(&[], &[], &[]).is_none());
    }

    fn summary(values: &[f64]) -> StaticSummary {
        let t: Vec<f64> = (0..values.len()).map(|i| 0.1 * (i + 1) as f64).collect();
        summarise(&t, values, &t).unwrap()
    }

    #[test]
    fn pooled_breakaways_are_the_mean_and_spread_of_all_of_them() {
        // Two recordings pooled give exactly what one list of all their
        // breakaways gives (the within- and between-recording sums of
        // squares add up to the total).
        let a = [0.30, 0.32, 0.31, 0.35];
        let b = [0.40, 0.38, 0.41];
        let all: Vec<f64> = a.iter().chain(&b).copied().collect();
        let p = pooled([&summary(&a), &summary(&b)]).unwrap();
        let direct = Spread::of(&all).unwrap();
        assert_eq!(p.count, 7);
        assert!((p.mean - direct.mean).abs() < 1e-15, "{p:?} {direct:?}");
        assert!((p.std - direct.std).abs() < 1e-14, "{p:?} {direct:?}");
        assert!(pooled(std::iter::empty()).is_none());
    }

    #[test]
    fn a_curve_that_meets_zero_slip_below_the_breakaways_gets_their_limit() {
        use crate::model::form::{double_exponential, negative_slope};
        // 40 breakaways at −0.099 ± 0.004 N (standard error 6.3e-4).
        let measured = Spread {
            count: 40,
            mean: -0.099,
            std: 0.004,
        };
        let se = 0.004 / 40f64.sqrt();
        // A negative-slope curve meeting zero slip at −0.079 N: 20 % short.
        let gap = negative_slope::branch(-0.079, 8.0);
        match check_static(&gap, -1.0, &measured, "breakaways") {
            StaticCheck::Gap(l) => {
                assert_eq!(l.value, -0.099);
                assert!((l.stderr - se).abs() < 1e-15);
                assert_eq!((l.count, l.curve_static_value), (40, -0.079));
                assert_eq!(l.source, "breakaways");
                assert!(l.reason.contains("20 % below"), "{}", l.reason);
            }
            other => panic!("{other:?}"),
        }
        // Within 5 %: the curve's own value stands, however many standard
        // errors away (4.5 % here is 7 standard errors).
        let close = negative_slope::branch(-0.0945, 8.0);
        assert_eq!(
            check_static(&close, -1.0, &measured, "breakaways"),
            StaticCheck::Agrees
        );
        // Beyond 5 % but within 3 standard errors of a widely spread mean.
        let spread = Spread {
            std: 0.05,
            ..measured
        };
        assert_eq!(
            check_static(&gap, -1.0, &spread, "breakaways"),
            StaticCheck::Agrees
        );
        // A curve above the breakaways: said, not replaced.
        let above = negative_slope::branch(-0.115, 8.0);
        match check_static(&above, -1.0, &measured, "breakaways") {
            StaticCheck::Above(w) => assert!(w.contains("16 % above"), "{w}"),
            other => panic!("{other:?}"),
        }
        // A double exponential whose kinetic force at zero slip (ts + a1 +
        // a2 = −0.105 N) lies beyond the breakaways: a limit there would
        // sit below the kinetic force, so none is given.
        let de = double_exponential::branch(-0.08, -0.02, 1e-3, -0.005, 1e-2, 0.0);
        assert!(!matches!(
            check_static(&de, -1.0, &measured, "breakaways"),
            StaticCheck::Gap(_)
        ));
        // The positive direction mirrors it.
        let mirrored = Spread {
            mean: 0.099,
            ..measured
        };
        assert!(matches!(
            check_static(&gap.mirrored(), 1.0, &mirrored, "breakaways"),
            StaticCheck::Gap(l) if l.value == 0.099
        ));
    }
}
