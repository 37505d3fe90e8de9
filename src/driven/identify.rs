//! Inverse-dynamics identification of a driven rig (IDIM-LS, after
//! Gautier and Janot): the position and the drive force filtered by the
//! same zero-phase elliptic low-pass (so that the filter's distortion is
//! the same on both sides of the equation), velocity and acceleration by
//! central differences, and
//!
//! ```text
//! F = m·a − offset − T(v_rel)
//! ```
//!
//! fitted by weighted least squares over the samples where the friction
//! force is a function of the slip speed (below). It is linear in the mass, the
//! offset and the parameters of the linear forms (`coulomb-viscous`,
//! `linear`): those are solved in one normal-equation solve; nonlinear forms
//! (`stribeck`, …) jointly with the mass and offset by Levenberg–Marquardt
//! steps started from the Coulomb–viscous solution and a per-branch fit.
//!
//! **Reversals and sticks.** Near v_rel = 0 the sign of the velocity is
//! uncertain under noise, and a stuck body's friction force is whatever
//! holds it, not a function of speed. Samples with |v_rel| below
//! `band_sigmas` standard deviations of the velocity's noise (measured: the
//! position's noise from its third differences, carried through the filter
//! and differentiator by running them on white noise), or where its sign
//! changes, are taken as stuck, widened by the filter's smear (the
//! half-width of its step response, [`impulse_halfwidth`]: the filtered
//! velocity is smeared across a stick's ends). Their equations are dropped
//! *before* filtering: the model is the parallel-filtered equation of the
//! slipping samples, filt((1 − s)·F) = m·filt((1 − s)·a) −
//! offset·filt(1 − s) − filt((1 − s)·T(v_rel)) with s the stick mask, so
//! the filter's smear of the friction's jumps is modelled, not a bias, and
//! every slipping sample can be fitted (but two at the mask's edges and
//! the filter's end transients).
//!
//! **Standard errors.** Filtering makes neighbouring residuals
//! correlated, so the textbook s²·(JᵀWJ)⁻¹ is too small. The covariance is
//! the sandwich H⁻¹·M·H⁻¹ with M summed over contiguous blocks of samples
//! (batch means) several smear widths long, which is consistent under any
//! correlation shorter than a block.

mod condition;
mod solve;
pub use condition::{condition, filter_spec, Conditioned};
use solve::*;
use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::DrivenError;
use crate::acquire::emulate::Noise;
use crate::condition::differentiate::central_difference;
use crate::condition::{EllipticSpec, PadLen, Sos};
use crate::identify::conditioning::impulse_halfwidth;
use crate::identify::fit::{fit_branch, model_gradient, BranchData, FitOptions, Form};
use crate::identify::lsq;
pub use crate::identify::model_file::driven::{
    DrivenRecording, DrivenSummary, Estimate, FilterUsed,
};
use crate::identify::model_file::{FittedBranch, Quantity};
use crate::model::laws::{Asymmetric, Branch};
use crate::model::rig::{Auto, Conditioning, FilterSpec};

/// How a driven recording is conditioned and fitted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DrivenSettings {
    /// Estimate the mass (else the rig file's is used).
    pub identify_mass: bool,
    /// One curve for both directions, T(−v) = −T(v), and a constant
    /// offset force.
    pub symmetric: bool,
    pub positive: Form,
    pub negative: Form,
    pub quantity: Quantity,
    /// The low-pass cutoff, Hz (default: the rig file's, else a 25th of
    /// the sample rate).
    pub cutoff_hz: Option<f64>,
    /// Samples with |v_rel| below this many velocity-noise deviations are
    /// not fitted.
    pub band_sigmas: f64,
    /// Step-response disturbance that counts as the filter's smear.
    pub smear_tolerance: f64,
}

impl Default for DrivenSettings {
    fn default() -> Self {
        DrivenSettings {
            identify_mass: false,
            symmetric: false,
            positive: crate::model::form::DRIVEN_DEFAULT,
            negative: crate::model::form::DRIVEN_DEFAULT,
            quantity: Quantity::Force,
            cutoff_hz: None,
            band_sigmas: 5.0,
            smear_tolerance: 1e-2,
        }
    }
}

fn data_error(name: &str, message: impl Into<String>) -> DrivenError {
    DrivenError::Data {
        input: name.to_string(),
        message: message.into(),
    }
}

/// The result of a driven fit.
#[derive(Debug, Clone, PartialEq)]
pub struct DrivenFit {
    pub positive: FittedBranch,
    pub negative: FittedBranch,
    pub mass_kg: Option<Estimate>,
    pub offset_n: Option<Estimate>,
    pub summary: DrivenSummary,
    pub rmse: f64,
    pub n: usize,
    pub warnings: Vec<String>,
}

/// Where each unknown sits in the parameter vector.
struct Layout {
    mass: Option<usize>,
    offset: Option<usize>,
    positive: (usize, Form, Vec<f64>),
    negative: Option<(usize, Form, Vec<f64>)>,
    p: usize,
    known_mass: f64,
    q: f64,
}

const MAX_P: usize = 16;

/// The filtered model over one recording at θ: the predicted force at
/// every sample and its gradient, one column per parameter.
struct Design {
    pred: Vec<f64>,
    cols: Vec<Vec<f64>>,
}

impl Layout {
    /// The first parameter of the branches.
    fn branch_start(&self) -> usize {
        self.positive
            .0
            .min(self.negative.as_ref().map_or(usize::MAX, |n| n.0))
    }

    /// The raw (unfiltered) friction force q·T(v_rel) of a slipping sample,
    /// its gradient in the branch parameters written into `grad` (indexed
    /// from [`Layout::branch_start`]).
    fn raw_friction(&self, theta: &[f64], v_rel: f64, grad: &mut [f64]) -> Option<f64> {
        grad.fill(0.0);
        let ((start, form, fixed), sign) = match (&self.negative, v_rel > 0.0) {
            (_, true) => (&self.positive, 1.0),
            (Some(neg), false) => (neg, 1.0),
            (None, false) => (&self.positive, -1.0),
        };
        let np = form.fitted().len();
        let mut g = [0.0; 8];
        let t = model_gradient(
            *form,
            &theta[*start..start + np],
            fixed,
            v_rel.abs(),
            &mut g[..np],
        )
        .ok()?;
        let k = self.q * sign;
        let b0 = self.branch_start();
        for (j, gj) in g[..np].iter().enumerate() {
            grad[start + j - b0] = k * gj;
        }
        let value = k * t;
        value.is_finite().then_some(value)
    }

    /// The parallel-filtered model: filt((1 − stick)·F) =
    /// m·filt((1 − stick)·a) − offset·filt(1 − stick) −
    /// filt((1 − stick)·T(v_rel)): the equation of motion of the slipping
    /// samples only (where T is a function of v_rel), each term filtered as
    /// the force was, so that the filter's smear of the friction's jumps at
    /// reversals and sticks is part of the model instead of a bias.
    fn design(&self, rec: &Conditioned, theta: &[f64]) -> Option<Design> {
        let n = rec.v.len();
        let b0 = self.branch_start();
        let nb = self.p - b0;
        let mut t_raw = vec![0.0; n];
        let mut g_raw = vec![vec![0.0; n]; nb];
        let mut g = [0.0; MAX_P];
        for i in (0..n).filter(|&i| !rec.stick[i]) {
            t_raw[i] = self.raw_friction(theta, rec.v_rel(i), &mut g[..nb])?;
            for (col, gj) in g_raw.iter_mut().zip(&g[..nb]) {
                col[i] = *gj;
            }
        }
        use rayon::prelude::*;
        let filt = |x: &[f64]| rec.sos.filtfilt(x, PadLen::Decay).ok();
        // Every column filtered at once, on as many cores as there are.
        let mut raw = g_raw;
        raw.push(t_raw);
        let mut filtered: Vec<Vec<f64>> = raw
            .par_iter()
            .map(|c| filt(c))
            .collect::<Option<Vec<_>>>()?;
        let t_f = filtered.pop()?;
        let mut cols = vec![Vec::new(); self.p];
        let mass = self.mass.map_or(self.known_mass, |j| theta[j]);
        let offset = self.offset.map_or(0.0, |j| theta[j]);
        let pred: Vec<f64> = (0..n)
            .map(|i| mass * rec.accel_slip[i] - offset * rec.slip_weight[i] - t_f[i])
            .collect();
        if let Some(j) = self.mass {
            cols[j] = rec.accel_slip.clone();
        }
        if let Some(j) = self.offset {
            cols[j] = rec.slip_weight.iter().map(|w| -w).collect();
        }
        for (k, col) in filtered.into_iter().enumerate() {
            cols[b0 + k] = col.into_iter().map(|v| -v).collect();
        }
        Some(Design { pred, cols })
    }
}

/// A driven fit's solution: the parameters, their standard errors and
/// covariance, and the weighted residual RMS.
struct Solution<'a> {
    theta: &'a [f64],
    se: &'a [f64],
    cov: &'a DMatrix<f64>,
    rmse: f64,
}

/// The correlation of parameters `i` and `j` (0 where a standard error is).
fn correlation_of(se: &[f64], cov: &DMatrix<f64>, i: usize, j: usize) -> f64 {
    let d = se[i] * se[j];
    if d > 0.0 {
        (cov[(i, j)] / d).clamp(-1.0, 1.0)
    } else {
        0.0
    }
}

impl Solution<'_> {
    /// The positive and negative branches: one fitted over both directions'
    /// speeds and its mirror, or each over its own.
    fn branches(&self, layout: &Layout, speeds: &Speeds) -> (FittedBranch, FittedBranch) {
        let Speeds { pos, neg, both } = speeds;
        match &layout.negative {
            None => (
                self.branch(&layout.positive, both, false),
                self.branch(&layout.positive, both, true),
            ),
            Some(neg_layout) => (
                self.branch(&layout.positive, pos, false),
                self.branch(neg_layout, neg, false),
            ),
        }
    }

    /// The fitted branch of the parameters at `slot` (their start, form and
    /// fixed values) over `speeds`; `mirror`: the symmetric fit's curve for
    /// the negative direction (forces negated).
    fn branch(
        &self,
        (start, form, fixed): &(usize, Form, Vec<f64>),
        speeds: &[f64],
        mirror: bool,
    ) -> FittedBranch {
        let fitted = form.fitted();
        let specs = form.fitted_specs();
        let sign = |k: usize| {
            if mirror {
                specs[k].dim.mirrored(1.0)
            } else {
                1.0
            }
        };
        let mut params = BTreeMap::new();
        let mut stderr = BTreeMap::new();
        for (k, n) in fitted.iter().enumerate() {
            params.insert(n.to_string(), sign(k) * self.theta[start + k]);
            stderr.insert(
                n.to_string(),
                Some(self.se[start + k]).filter(|v| v.is_finite()),
            );
        }
        for (n, v) in form.fixed().iter().zip(fixed) {
            params.insert(n.to_string(), *v);
        }
        let mut correlation = BTreeMap::new();
        for (a, na) in fitted.iter().enumerate() {
            for (b, nb) in fitted.iter().enumerate().skip(a + 1) {
                correlation.insert(
                    format!("{na}:{nb}"),
                    sign(a) * sign(b) * correlation_of(self.se, self.cov, start + a, start + b),
                );
            }
        }
        let mut warnings = Vec::new();
        for (k, n) in fitted.iter().enumerate() {
            let (v, e) = (self.theta[start + k], self.se[start + k]);
            if e.is_finite() && v != 0.0 && e > 0.5 * v.abs() {
                warnings.push(format!(
                    "`{n}` = {v:.4e} has a standard error of {:.0} % of its value: the data \
                     barely determine it",
                    100.0 * e / v.abs()
                ));
            }
        }
        FittedBranch {
            form: *form,
            params,
            stderr,
            correlation,
            speed_range: speed_range(speeds),
            rmse: self.rmse,
            n: speeds.len(),
            warnings,
            selection: None,
            static_limit: None,
        }
    }
}

/// The slip speeds |v_rel| of the fitted samples: those moving in the
/// positive direction, in the negative one, and both.
struct Speeds {
    pos: Vec<f64>,
    neg: Vec<f64>,
    both: Vec<f64>,
}

impl Speeds {
    fn of(recs: &[Conditioned]) -> Speeds {
        let (mut pos, mut neg) = (Vec::new(), Vec::new());
        for rec in recs {
            for i in (0..rec.v.len()).filter(|&i| rec.used[i]) {
                let w = rec.v_rel(i);
                if w > 0.0 {
                    pos.push(w);
                } else {
                    neg.push(-w);
                }
            }
        }
        let both: Vec<f64> = pos.iter().chain(&neg).copied().collect();
        Speeds { pos, neg, both }
    }
}

/// The smallest and largest of `s` ([∞, 0] when empty).
fn speed_range(s: &[f64]) -> [f64; 2] {
    s.iter().fold([f64::INFINITY, 0.0f64], |[lo, hi], &v| {
        [lo.min(v), hi.max(v)]
    })
}

/// Where each fitted parameter sits (the mass, the offset, each branch's
/// fitted parameters) and each branch's fixed parameters from its speeds.
///
/// # Errors
/// [`DrivenError`] naming the recordings `all` when a direction has too
/// few samples for its form.
fn layout_of(
    settings: &DrivenSettings,
    identify_mass: bool,
    rig_mass_kg: Option<f64>,
    q: f64,
    speeds: &Speeds,
    all: &str,
) -> Result<Layout, DrivenError> {
    let err = |m: String| data_error(all, m);
    let Speeds { pos, neg, both } = speeds;
    let fixed_of = |form: Form, speeds: &[f64]| -> Vec<f64> {
        let [lo, hi] = speed_range(speeds);
        form.fixed_from_speeds(lo, hi)
    };
    let need = |what: &str, count: usize, form: Form| -> Result<(), DrivenError> {
        let p = form.fitted().len() + 2;
        if count < 10 * p {
            return Err(err(format!(
                "{count} fitted samples with v_rel {what} 0 (at least {} needed for the {form} \
                 branch); the recordings barely move that way{}",
                10 * p,
                if settings.symmetric {
                    ""
                } else {
                    ": fit both directions as one curve with --symmetric, or record moves both ways"
                }
            )));
        }
        Ok(())
    };
    let mut p = 0;
    let mut take = |k: usize| {
        let start = p;
        p += k;
        start
    };
    let mass = identify_mass.then(|| take(1));
    let offset = settings.symmetric.then(|| take(1));
    let (positive, negative) = if settings.symmetric {
        need("of either sign: |v_rel| >", both.len(), settings.positive)?;
        let f = settings.positive;
        ((take(f.fitted().len()), f, fixed_of(f, both)), None)
    } else {
        need(">", pos.len(), settings.positive)?;
        need("<", neg.len(), settings.negative)?;
        let (fp, fnn) = (settings.positive, settings.negative);
        let positive = (take(fp.fitted().len()), fp, fixed_of(fp, pos));
        let negative = (take(fnn.fitted().len()), fnn, fixed_of(fnn, neg));
        (positive, Some(negative))
    };
    Ok(Layout {
        mass,
        offset,
        positive,
        negative,
        p,
        known_mass: rig_mass_kg.unwrap_or(0.0),
        q,
    })
}

/// The name of every fitted parameter, for the correlations: `mass_kg`,
/// `offset_n`, `positive.NAME`, `negative.NAME`.
fn param_names(layout: &Layout) -> Vec<String> {
    let mut names = vec![String::new(); layout.p];
    if let Some(j) = layout.mass {
        names[j] = "mass_kg".into();
    }
    if let Some(j) = layout.offset {
        names[j] = "offset_n".into();
    }
    let (ps, pf, _) = &layout.positive;
    for (k, n) in pf.fitted().iter().enumerate() {
        names[ps + k] = format!("positive.{n}");
    }
    if let Some((ns, nf, _)) = &layout.negative {
        for (k, n) in nf.fitted().iter().enumerate() {
            names[ns + k] = format!("negative.{n}");
        }
    }
    names
}

/// Checks the fitted branches: friction at every fitted speed, and no
/// force parameter beyond ten times the largest drive force measured.
///
/// # Errors
/// [`DrivenError`] naming the recordings `all` and the branch at fault.
fn check_branches(
    recs: &[Conditioned],
    q: f64,
    [positive, negative]: [&FittedBranch; 2],
    all: &str,
) -> Result<(), DrivenError> {
    let err = |m: String| data_error(all, m);
    let largest = recs
        .iter()
        .flat_map(|r| r.force.iter())
        .fold(0.0f64, |m, f| m.max(f.abs()))
        / q;
    for (name, sign, b) in [("positive", 1.0, positive), ("negative", -1.0, negative)] {
        let law = b.branch().map_err(|e| err(format!("{name} branch: {e}")))?;
        law.check_domain(sign, b.speed_range[1]).map_err(|e| {
            err(format!(
                "the fitted {name} branch is not friction: {e}; the data do not support the \
                 {} form (try coulomb-viscous, or --symmetric)",
                b.form
            ))
        })?;
        let is_force = |n: &str| b.form.param(n).is_some_and(|(_, p)| p.is_force());
        for (n, v) in &b.params {
            if is_force(n) && v.abs() > 10.0 * largest {
                return Err(err(format!(
                    "the fitted {name} branch's `{n}` = {v:.4e} is more than ten times the \
                     largest measured force ({largest:.4e}): the data do not determine the {} \
                     form",
                    b.form
                )));
            }
        }
    }
    Ok(())
}

/// Fits a driven model to conditioned recordings.
///
/// # Errors
/// [`DrivenError`] for settings the rig cannot support (no mass and none to
/// identify, `--coefficient` without a normal force), a direction without
/// samples, or parameters the data do not determine.
pub fn fit(
    recs: &[Conditioned],
    settings: &DrivenSettings,
    rig_mass_kg: Option<f64>,
    normal_force_n: Option<f64>,
) -> Result<DrivenFit, DrivenError> {
    let all = recs
        .iter()
        .map(|r| r.name.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    let err = |m: String| data_error(&all, m);
    let identify_mass = settings.identify_mass || rig_mass_kg.is_none();
    let q = match settings.quantity {
        Quantity::Force => 1.0,
        Quantity::Coefficient => normal_force_n.ok_or_else(|| DrivenError::Setting {
            setting: "normal_force_n",
            value: "absent".into(),
            expected: "`rig.normal_force_n` in the rig file to fit the coefficient F/N",
        })?,
    };
    let speeds = Speeds::of(recs);
    let layout = layout_of(settings, identify_mass, rig_mass_kg, q, &speeds, &all)?;
    let (p, mass, offset) = (layout.p, layout.mass, layout.offset);
    let linear =
        settings.positive.is_linear() && (settings.symmetric || settings.negative.is_linear());
    let mut weights = vec![1.0; recs.len()];
    let start = if linear {
        vec![0.0; p]
    } else {
        start_values(&layout, recs, settings, rig_mass_kg, normal_force_n)?
    };
    let (mut theta, mut h, mut design) =
        solve(&layout, recs, &weights, start, linear, None).map_err(|e| err(e.to_string()))?;
    let block = block_lengths(recs);
    let (mut rms, mut meat, mut blocks) =
        residuals_and_meat(&layout, recs, &design, &weights, &block);
    if recs.len() > 1 {
        // Weighted by each recording's residual variance, then solved again.
        let worst = rms.iter().fold(f64::INFINITY, |m, (r, _)| m.min(*r));
        weights = rms
            .iter()
            .map(|(r, _)| if *r > 0.0 { (worst / r).powi(2) } else { 1.0 })
            .collect();
        let cached = linear.then_some(design);
        (theta, h, design) = solve(&layout, recs, &weights, theta, linear, cached)
            .map_err(|e| err(e.to_string()))?;
        (rms, meat, blocks) = residuals_and_meat(&layout, recs, &design, &weights, &block);
    }
    let (cov, warnings) = sandwich(&h, &meat, blocks)
        .ok_or_else(|| err("the normal equations are singular".into()))?;
    let se: Vec<f64> = (0..p).map(|j| cov[(j, j)].max(0.0).sqrt()).collect();
    let correlation = correlations(&layout, &se, &cov);
    let total_n: usize = rms.iter().map(|(_, n)| n).sum();
    let rmse = weighted_rmse(&rms, &weights);

    let solution = Solution {
        theta: &theta,
        se: &se,
        cov: &cov,
        rmse,
    };
    let (positive, negative) = solution.branches(&layout, &speeds);
    check_branches(recs, q, [&positive, &negative], &all)?;
    let estimate = |j: Option<usize>| {
        j.map(|j| Estimate {
            value: theta[j],
            stderr: Some(se[j]).filter(|v| v.is_finite()),
        })
    };
    let mass_kg = estimate(mass);
    let offset_n = estimate(offset);
    let recordings = recordings_of(recs, &rms, &weights);
    let summary = DrivenSummary {
        mass_kg: mass_kg.map_or(layout.known_mass, |m| m.value),
        mass_identified: mass.is_some(),
        symmetric: settings.symmetric,
        offset_n: offset_n.map_or(0.0, |o| o.value),
        correlation,
        standard_errors: format!(
            "sandwich covariance H⁻¹·M·H⁻¹, M summed over {blocks} blocks of {} samples \
             (batch means: residuals correlated by the filter)",
            block
                .iter()
                .map(|b| b.to_string())
                .collect::<Vec<_>>()
                .join("/")
        ),
        recordings,
    };
    Ok(DrivenFit {
        positive,
        negative,
        mass_kg,
        offset_n,
        summary,
        rmse,
        n: total_n,
        warnings,
    })
}

/// Starting values for nonlinear forms: the Coulomb–viscous solution's
/// mass and offset, and each branch fitted alone to the friction force
/// they imply (T = m·a − offset − F).
fn start_values(
    layout: &Layout,
    recs: &[Conditioned],
    settings: &DrivenSettings,
    rig_mass_kg: Option<f64>,
    normal_force_n: Option<f64>,
) -> Result<Vec<f64>, DrivenError> {
    let linear = DrivenSettings {
        positive: crate::model::form::LEVEL_AND_SLOPE,
        negative: crate::model::form::LEVEL_AND_SLOPE,
        ..*settings
    };
    let first = fit(recs, &linear, rig_mass_kg, normal_force_n)?;
    let (m, off) = (first.summary.mass_kg, first.summary.offset_n);
    let mut theta = vec![0.0; layout.p];
    if let Some(j) = layout.mass {
        theta[j] = m;
    }
    if let Some(j) = layout.offset {
        theta[j] = off;
    }
    let mut branches = vec![(layout.positive.clone(), 1.0)];
    if let Some(neg) = &layout.negative {
        branches.push((neg.clone(), -1.0));
    }
    let symmetric = layout.negative.is_none();
    for ((start, form, _), side) in branches {
        let (mut speed, mut force) = (Vec::new(), Vec::new());
        for rec in recs {
            for i in (0..rec.v.len()).filter(|&i| rec.used[i]) {
                let w = rec.v_rel(i);
                let t = (m * rec.a[i] - off - rec.force[i]) / layout.q;
                if symmetric {
                    speed.push(w.abs());
                    force.push(t * w.signum());
                } else if w * side > 0.0 {
                    speed.push(w.abs());
                    force.push(t);
                }
            }
        }
        let data = BranchData {
            speed: &speed,
            force: &force,
            weight: None,
        };
        let f =
            fit_branch(form, &data, &FitOptions::default().within_speed_range()).map_err(|e| {
                data_error(
                    &recs[0].name,
                    format!("starting values for the {form} branch: {e}"),
                )
            })?;
        for (k, n) in form.fitted().iter().enumerate() {
            theta[start + k] = f.params[*n];
        }
    }
    Ok(theta)
}

/// The fitted law in newtons against m/s, for simulation.
///
/// # Errors
/// A branch whose parameters do not make a law.
pub fn law_of(
    positive: &FittedBranch,
    negative: &FittedBranch,
    q: f64,
) -> Result<Asymmetric, crate::identify::model_file::ModelFileError> {
    let scale = |b: Branch| if q == 1.0 { b } else { b.scaled(1.0 / q, 1.0) };
    Ok(Asymmetric::new(
        scale(positive.branch()?),
        scale(negative.branch()?),
    ))
}

/// The batch-means blocks' length per recording: ten filter smears (at
/// least 32 samples), and at least 30 blocks where the recording allows.
fn block_lengths(recs: &[Conditioned]) -> Vec<usize> {
    recs.iter()
        .map(|r| {
            let len = (10 * r.filter.smear_samples).max(32);
            len.min((r.v.len() / 30).max(1))
        })
        .collect()
}

/// The sandwich covariance H⁻¹·M·H⁻¹ with the batch-means meat `meat` of
/// `blocks` blocks (and the small-sample factor B/(B − 1)), with a warning
/// when the blocks are too few; `None` when H is singular.
fn sandwich(
    h: &DMatrix<f64>,
    meat: &DMatrix<f64>,
    blocks: usize,
) -> Option<(DMatrix<f64>, Vec<String>)> {
    let information = lsq::Information::of_normal(h);
    if information.failed || information.undetermined().contains(&true) {
        return None;
    }
    let hinv = information.inverse();
    let correction = if blocks > 1 {
        blocks as f64 / (blocks - 1) as f64
    } else {
        1.0
    };
    let cov = &hinv * meat * &hinv * correction;
    let mut warnings = Vec::new();
    if blocks < 20 {
        warnings.push(format!(
            "standard errors from {blocks} blocks of samples only (20 or more are needed for \
             them to be reliable): record longer"
        ));
    }
    Some((cov, warnings))
}

/// The RMS of the residuals over all recordings, each recording's samples
/// with its weight.
fn weighted_rmse(rms: &[(f64, usize)], weights: &[f64]) -> f64 {
    let total_ss: f64 = rms
        .iter()
        .zip(weights)
        .map(|((r, n), w)| w * r * r * *n as f64)
        .sum();
    let total_w: f64 = rms
        .iter()
        .zip(weights)
        .map(|((_, n), w)| w * *n as f64)
        .sum();
    (total_ss / total_w.max(f64::MIN_POSITIVE)).sqrt()
}

/// Each recording's part of the fit's summary.
fn recordings_of(
    recs: &[Conditioned],
    rms: &[(f64, usize)],
    weights: &[f64],
) -> Vec<DrivenRecording> {
    recs.iter()
        .zip(rms)
        .zip(weights)
        .map(|((r, (res, used)), w)| DrivenRecording {
            input: r.name.clone(),
            samples: r.v.len(),
            used: *used,
            excluded: r.v.len() - used,
            guide_speed_m_per_s: r.guide_speed_m_per_s,
            filter: r.filter,
            noise_position_m: r.sigma_x_m,
            noise_velocity_m_per_s: r.sigma_v_m_per_s,
            reversal_band_m_per_s: r.band_m_per_s,
            force_rms_n: (r.force.iter().map(|f| f * f).sum::<f64>() / r.force.len() as f64).sqrt(),
            residual_rms_n: *res,
            weight: *w,
        })
        .collect()
}

/// The correlation of every pair of parameters, keyed `a:b`.
fn correlations(layout: &Layout, se: &[f64], cov: &DMatrix<f64>) -> BTreeMap<String, f64> {
    let names = param_names(layout);
    let mut correlation = BTreeMap::new();
    for i in 0..layout.p {
        for j in i + 1..layout.p {
            correlation.insert(
                format!("{}:{}", names[i], names[j]),
                correlation_of(se, cov, i, j),
            );
        }
    }
    correlation
}
