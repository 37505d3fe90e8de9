//! Dynamic friction laws (Dahl, LuGre, GMS) identified from a measured
//! motion and the friction force measured along it (a tribometer, or a
//! driven axis with its inertia taken out).
//!
//! 1. The motion is cut into strokes at its reversals ([`strokes`]), and
//!    the presliding is measured from the data alone: the initial slope of
//!    force against travel after each reversal and the travel at which the
//!    force reaches its sliding level (the break-away displacement).
//! 2. The static curve s(v) of each direction is fitted to the sliding
//!    samples (moving, and past the travel after a reversal at which the
//!    force has covered 99 % of its swing) with any branch form or `auto` (held-out strokes),
//!    as the memoryless laws are.
//! 3. The presliding part is fitted by output error (the law's force along
//!    the measured motion against the measured force) with the static curve
//!    held, then every parameter together.
//! 4. Standard errors: cluster-robust (the strokes are the clusters: the
//!    residuals of one stroke are correlated, those of different strokes
//!    nearly not), beside the statistical ones, which assume white residuals.
//! 5. Held-out error: the strokes are dealt into folds, each fold refitted
//!    without its strokes and scored on their moving samples; `auto` keeps
//!    the law with the least held-out error (the simplest within one
//!    standard error of it), the static curve alone (a memoryless law)
//!    among the candidates.

use std::collections::BTreeMap;
use std::str::FromStr;

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::identify::fit::{fit_branch, BranchData, BranchFit, FitError, FitOptions};
use crate::identify::lsq::{self, Information};
use crate::identify::select::{self, FormChoice, FormSet, Selection};
use crate::model::dynamic::{self as laws, Dynamic, DynamicLaw};
use crate::model::form::{self, Form};
use crate::model::Branch;

mod solve;
pub mod strokes;

#[cfg(test)]
mod tests;

pub use strokes::{Presliding, Strokes};

/// Which dynamic law to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LawChoice {
    /// The one with the least held-out error (the static curve alone among
    /// the candidates).
    Auto,
    Law(Dynamic),
}

impl FromStr for LawChoice {
    type Err = crate::model::ModelError;
    fn from_str(s: &str) -> Result<LawChoice, Self::Err> {
        if s == "auto" {
            Ok(LawChoice::Auto)
        } else {
            s.parse().map(LawChoice::Law)
        }
    }
}

impl std::fmt::Display for LawChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LawChoice::Auto => f.write_str("auto"),
            LawChoice::Law(l) => f.write_str(l.name()),
        }
    }
}

/// Settings of [`identify`].
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicSettings {
    pub law: LawChoice,
    /// A GMS law's elements (`None`: 1 to 3, by held-out error).
    pub elements: Option<usize>,
    /// The static curve's form in each direction.
    pub positive: FormChoice,
    pub negative: FormChoice,
    /// Parameters fixed by default (σ2) to fit.
    pub free: Vec<String>,
    /// Folds of held-out strokes.
    pub folds: usize,
    pub max_iters: u64,
}

impl Default for DynamicSettings {
    fn default() -> Self {
        DynamicSettings {
            law: LawChoice::Auto,
            elements: None,
            positive: FormChoice::Auto,
            negative: FormChoice::Auto,
            free: Vec::new(),
            folds: 5,
            max_iters: 60,
        }
    }
}

/// Why a dynamic law cannot be identified from the data.
#[derive(Debug, thiserror::Error)]
pub enum DynamicError {
    #[error("{0}")]
    Data(String),
    #[error("the static curve of the {direction} direction: {source}")]
    Static {
        direction: &'static str,
        source: FitError,
    },
    #[error("`{field}`: expected {expected}")]
    Invalid { field: String, expected: String },
    #[error("{law}: {message}")]
    Solve { law: String, message: String },
}

/// A fitted dynamic law with its uncertainties.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DynamicFit {
    pub law: Dynamic,
    pub elements: usize,
    /// Every presliding parameter (fitted and fixed) by name; a parameter
    /// fixed at ∞ (GMS's `c`) is left out (JSON has no ∞): its fixed value.
    pub params: BTreeMap<String, f64>,
    /// The presliding parameters held at their fixed values.
    pub fixed: Vec<String>,
    /// Cluster-robust standard errors (strokes as clusters) of every fitted
    /// parameter, the static curve's as `positive.tc`, …; `null` where the
    /// data do not determine it.
    pub stderr: BTreeMap<String, Option<f64>>,
    /// The same from the residuals' scatter alone (white residuals).
    pub statistical_stderr: BTreeMap<String, Option<f64>>,
    /// Correlations of the fitted parameters, "a:b" → r (robust).
    pub correlation: BTreeMap<String, f64>,
    /// RMS of the residual force over the fitted samples.
    pub rmse: f64,
    /// `rmse` over the measured force's range (1st to 99th percentile).
    pub nrmse: f64,
    pub n: usize,
    /// Strokes, the clusters of the robust errors.
    pub clusters: usize,
    pub iterations: u64,
    pub warnings: Vec<String>,
}

/// One candidate of the choice, scored on held-out strokes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// `static` (the static curve alone, memoryless) or a law's name.
    pub name: String,
    pub elements: usize,
    /// RMS of the force over all samples, fitted to all strokes.
    pub rmse: Option<f64>,
    /// RMS of the held-out residuals over the moving samples.
    pub heldout_rmse: Option<f64>,
    /// Its standard error over the folds.
    pub heldout_rmse_se: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// What a model file holds of a dynamic identification: the law fitted (or
/// none when the static curve alone was chosen), the presliding measured
/// and simulated, the candidates and why the choice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicSummary {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<DynamicFit>,
    pub measured_presliding: Presliding,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub simulated_presliding: Option<Presliding>,
    pub candidates: Vec<Candidate>,
    pub reason: String,
    /// The part of the recording analysed, s (where the contact is loaded).
    pub window_s: [f64; 2],
    pub strokes: usize,
    pub moving_samples: usize,
    pub sliding_samples: usize,
    /// The static curve's RMS over the moving samples.
    pub static_rmse: f64,
    /// The chosen law's NRMSE over the moving samples (the RMS over the
    /// measured force's range), and the static curve's.
    pub nrmse_moving: f64,
    pub static_nrmse: f64,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// The law's own static curve (positive when it resists a positive
    /// motion) when the model's branches are in another convention: a
    /// driven rig's, whose branches are in v_rel. Absent: the branches.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub static_curve: Option<StaticCurve>,
}

/// A dynamic law's static curve in each direction of the motion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StaticCurve {
    pub positive: crate::identify::model_file::FittedBranch,
    pub negative: crate::identify::model_file::FittedBranch,
}

/// What [`identify`] found.
#[derive(Debug, Clone)]
pub struct DynamicIdentified {
    /// The chosen law; `None` when the static curve alone predicts the
    /// held-out strokes as well (a memoryless law).
    pub law: Option<DynamicLaw>,
    pub fit: Option<DynamicFit>,
    /// The static curve fitted to the sliding samples.
    pub positive: BranchFit,
    pub negative: BranchFit,
    pub positive_selection: Option<Selection>,
    pub negative_selection: Option<Selection>,
    /// The presliding measured from the data, and that of the chosen law's
    /// force along the motion.
    pub measured: Presliding,
    pub simulated_presliding: Option<Presliding>,
    pub candidates: Vec<Candidate>,
    /// Why the chosen law, in a sentence.
    pub reason: String,
    /// The force the chosen law (or the static curve) gives along the
    /// motion.
    pub simulated: Vec<f64>,
    pub strokes: usize,
    pub sliding_samples: usize,
    pub moving_samples: usize,
    /// The static curve's RMS over the moving samples (fitted to all).
    pub static_rmse: f64,
    /// The chosen law's (or the static curve's) RMS over the moving
    /// samples.
    pub moving_rmse: f64,
    /// The measured force's range ([`force_range`]).
    pub force_range: f64,
    pub warnings: Vec<String>,
}

/// The forms the static curve chooses among (`auto`): a constant, then
/// those of friction maps.
fn static_candidates() -> Vec<Form> {
    let mut out = vec![form::CONSTANT];
    out.extend(select::map_candidates());
    out
}

/// The measured force's range, 1st to 99th percentile: the scale of
/// every NRMSE of a dynamic law.
pub fn force_range(force: &[f64]) -> f64 {
    strokes::percentile(force, 0.99) - strokes::percentile(force, 0.01)
}

/// A law's force along the motion as the static curve alone gives it: the
/// signed static level where the motion moves, NaN where it stands (a
/// memoryless law does not say what a standing contact carries).
pub fn static_force(st: &Strokes, positive: &Branch, negative: &Branch, i: usize) -> f64 {
    match st.direction[i] {
        1 => positive.value(st.speed[i].abs()),
        -1 => negative.value(st.speed[i].abs()),
        _ => f64::NAN,
    }
}

/// The static curve of one direction fitted to its sliding samples.
fn fit_static(
    choice: FormChoice,
    speed: &[f64],
    force: &[f64],
    groups: &[usize],
    direction: &'static str,
) -> Result<(BranchFit, Option<Selection>), DynamicError> {
    let data = BranchData {
        speed,
        force,
        weight: None,
    };
    let options = FitOptions::default().within_speed_range();
    let wrap = |source| DynamicError::Static { direction, source };
    match choice {
        FormChoice::Form(f) => Ok((fit_branch(f, &data, &options).map_err(wrap)?, None)),
        FormChoice::Auto => {
            let (fit, sel) = select::choose_form_from(
                &data,
                groups,
                &options,
                FormSet::default(),
                &static_candidates(),
            )
            .map_err(wrap)?;
            Ok((fit, Some(sel)))
        }
    }
}

/// The sliding samples of one direction (`sign`), optionally leaving out
/// the strokes of one fold: speeds, forces and strokes.
fn sliding_of(
    st: &Strokes,
    force: &[f64],
    sliding: &[bool],
    sign: i8,
    keep: &dyn Fn(usize) -> bool,
) -> (Vec<f64>, Vec<f64>, Vec<usize>) {
    let idx: Vec<usize> = (0..force.len())
        .filter(|&i| sliding[i] && st.direction[i] == sign && keep(st.stroke[i]))
        .collect();
    (
        idx.iter().map(|&i| st.speed[i].abs()).collect(),
        idx.iter().map(|&i| force[i]).collect(),
        idx.iter().map(|&i| st.stroke[i]).collect(),
    )
}

/// Identifies a dynamic law from the motion `x` at times `t` and the
/// friction force `force` (positive when it resists a positive motion).
///
/// # Errors
/// [`DynamicError`] for data that cannot give a law: too short, no
/// reversal, no sliding in a direction, a static curve that cannot be
/// fitted; a named law that cannot be fitted.
pub fn identify(
    t: &[f64],
    x: &[f64],
    force: &[f64],
    settings: &DynamicSettings,
) -> Result<DynamicIdentified, DynamicError> {
    let n = t.len();
    if x.len() != n || force.len() != n {
        return Err(DynamicError::Data(format!(
            "time, position and force differ in length ({n}, {}, {})",
            x.len(),
            force.len()
        )));
    }
    if n < 50 {
        return Err(DynamicError::Data(format!(
            "{n} samples: a dynamic law needs at least 50"
        )));
    }
    if let Some(e) = settings.elements {
        if let LawChoice::Law(l) = settings.law {
            l.check_elements(e).map_err(|e| DynamicError::Invalid {
                field: "elements".into(),
                expected: e.to_string(),
            })?;
        }
    }
    if settings.folds < 2 {
        return Err(DynamicError::Invalid {
            field: "folds".into(),
            expected: format!("at least 2, not {}", settings.folds),
        });
    }
    let st = strokes::strokes(t, x);
    if st.reversals.len() < 2 {
        return Err(DynamicError::Data(format!(
            "the motion reverses {} time(s): a dynamic law's presliding is seen after reversals, and at least two are needed",
            st.reversals.len()
        )));
    }
    let measured = st.presliding(force).ok_or_else(|| {
        DynamicError::Data(
            "no stroke reaches a steady sliding force after its reversal: the strokes are shorter than the presliding (the friction never slides), so the static curve cannot be told from presliding".into(),
        )
    })?;
    let moving: Vec<bool> = st.direction.iter().map(|d| *d != 0).collect();
    // Sliding: beyond the travel where the force has covered 99 % of its
    // swing after a reversal ([`Presliding::sliding_from_m`]), and
    // with the whole speed window inside the motion (not straddling a stop).
    let w = st.half_window;
    let sliding: Vec<bool> = (0..n)
        .map(|i| {
            let window = i.saturating_sub(w)..(i + w + 1).min(n);
            moving[i]
                && st.travel[i] > measured.sliding_from_m
                && st.stroke[i] > 0
                && window.clone().all(|j| st.direction[j] == st.direction[i])
        })
        .collect();
    let all = |_: usize| true;
    let (vp, fp, gp) = sliding_of(&st, force, &sliding, 1, &all);
    let (vn, fn_, gn) = sliding_of(&st, force, &sliding, -1, &all);
    for (dir, v) in [("positive", &vp), ("negative", &vn)] {
        if v.len() < 10 {
            return Err(DynamicError::Data(format!(
                "{} sliding samples in the {dir} direction: at least 10 are needed for its static curve (samples moving farther than {:.3e} m from the last reversal, where the force has covered 99 % of its swing)",
                v.len(),
                measured.sliding_from_m
            )));
        }
    }
    // Sliding at one speed (within a factor 3, 10th to 90th percentile), a
    // static curve's speed dependence is not seen: `auto` keeps a constant,
    // whose level the presliding cannot trade against a slope.
    let mut warnings = Vec::new();
    let mut choice = [settings.positive, settings.negative];
    for ((c, v), dir) in choice
        .iter_mut()
        .zip([&vp, &vn])
        .zip(["positive", "negative"])
    {
        let (lo, hi) = (strokes::percentile(v, 0.1), strokes::percentile(v, 0.9));
        if *c == FormChoice::Auto
            && hi.partial_cmp(&(3.0 * lo)) != Some(std::cmp::Ordering::Greater)
        {
            *c = FormChoice::Form(form::CONSTANT);
            warnings.push(format!(
                "the {dir} direction slides at one speed ({lo:.3e} to {hi:.3e} m/s, 10th to 90th percentile): its static curve is a constant (`{}`); recordings at several speeds give its speed dependence",
                form::CONSTANT.name()
            ));
        }
    }
    let (pos_fit, pos_sel) = fit_static(choice[0], &vp, &fp, &gp, "positive")?;
    let (neg_fit, neg_sel) = fit_static(choice[1], &vn, &fn_, &gn, "negative")?;
    let curve = |f: &BranchFit| {
        f.curve()
            .ok_or_else(|| DynamicError::Data("the static curve has no parameters".into()))
    };
    let (positive, negative) = (curve(&pos_fit)?, curve(&neg_fit)?);
    if positive.value(0.0) <= 0.0 || negative.value(0.0) >= 0.0 {
        return Err(DynamicError::Data(format!(
            "the sliding force is {:.4} N moving positively and {:.4} N moving negatively: a friction force resists the motion, so it should be positive then negative (is the friction channel's gain of the wrong sign?)",
            positive.value(0.0),
            negative.value(0.0)
        )));
    }
    let folds = settings.folds.min(st.count);
    let ctx = Context {
        t,
        x,
        force,
        st: &st,
        moving: &moving,
        sliding: &sliding,
        folds,
        measured,
        settings,
        positive,
        negative,
        static_forms: [pos_fit.form, neg_fit.form],
    };
    let range = force_range(force);
    let static_rmse = {
        let (ss, k) = (0..n)
            .filter(|&i| moving[i])
            .map(|i| (static_force(&st, &positive, &negative, i) - force[i]).powi(2))
            .fold((0.0, 0usize), |(a, k), v| (a + v, k + 1));
        (ss / k.max(1) as f64).sqrt()
    };
    let mut candidates = vec![Candidate {
        name: "static".into(),
        elements: 0,
        rmse: Some(static_rmse),
        heldout_rmse: None,
        heldout_rmse_se: None,
        note: Some("the static curve alone (memoryless), scored on the moving samples".into()),
    }];
    match ctx.static_heldout() {
        Ok(Some((r, se))) => {
            candidates[0].heldout_rmse = Some(r);
            candidates[0].heldout_rmse_se = Some(se);
        }
        Ok(None) => {}
        Err(why) => {
            candidates[0].note = Some(format!(
                "the static curve alone (memoryless): not scored on held-out strokes, a fold's curve is not determined ({why})"
            ));
        }
    }
    let wanted: Vec<(Dynamic, usize)> = match settings.law {
        LawChoice::Law(l) => vec![(l, settings.elements.unwrap_or(l.default_elements()))],
        LawChoice::Auto => laws::BUILT_IN
            .iter()
            .flat_map(|&l| {
                let counts: Vec<usize> = match settings.elements {
                    Some(e) if l.def().has_elements() => vec![e],
                    _ if l.def().has_elements() => vec![1, 2, 3],
                    _ => vec![1],
                };
                counts.into_iter().map(move |e| (l, e))
            })
            .collect(),
    };
    let results: Vec<Result<Fitted, DynamicError>> =
        wanted.par_iter().map(|&(l, e)| ctx.fit_law(l, e)).collect();
    // `fitted[k]` is the fit of `wanted[k]`, candidate k + 1 (the static
    // curve is candidate 0), `None` where it failed.
    let mut fitted: Vec<Option<Fitted>> = Vec::new();
    let mut failures = Vec::new();
    for ((l, e), r) in wanted.iter().zip(results) {
        match r {
            Ok(f) => {
                candidates.push(Candidate {
                    name: l.name().into(),
                    elements: *e,
                    rmse: Some(f.fit.rmse),
                    heldout_rmse: f.heldout.map(|h| h.0),
                    heldout_rmse_se: f.heldout.map(|h| h.1),
                    note: None,
                });
                fitted.push(Some(f));
            }
            Err(err) => {
                candidates.push(Candidate {
                    name: l.name().into(),
                    elements: *e,
                    rmse: None,
                    heldout_rmse: None,
                    heldout_rmse_se: None,
                    note: Some(err.to_string()),
                });
                fitted.push(None);
                failures.push(err);
            }
        }
    }
    if let (LawChoice::Law(_), Some(err)) = (settings.law, failures.pop()) {
        return Err(err);
    }
    let (chosen, reason) = choose(&candidates, settings.law);
    let chosen_fit = chosen
        .and_then(|c| c.checked_sub(1))
        .and_then(|k| fitted.get(k))
        .and_then(Option::as_ref);
    let (law, fit, simulated) = match chosen_fit {
        Some(f) => {
            let sim = f.law.force_along(t, x, force[0]);
            (Some(f.law.clone()), Some(f.fit.clone()), sim)
        }
        _ => {
            warnings.push(
                "no dynamic law predicts the held-out strokes better than the static curve alone: the model is memoryless".into(),
            );
            let sim = (0..n)
                .map(|i| static_force(&st, &positive, &negative, i))
                .collect();
            (None, None, sim)
        }
    };
    let moving_rmse = {
        let (ss, k) = (0..n)
            .filter(|&i| moving[i] && simulated[i].is_finite())
            .map(|i| (simulated[i] - force[i]).powi(2))
            .fold((0.0, 0usize), |(a, k), v| (a + v, k + 1));
        (ss / k.max(1) as f64).sqrt()
    };
    let simulated_presliding = law.as_ref().and_then(|_| st.presliding(&simulated));
    Ok(DynamicIdentified {
        law,
        fit,
        positive: pos_fit,
        negative: neg_fit,
        positive_selection: pos_sel,
        negative_selection: neg_sel,
        measured,
        simulated_presliding,
        candidates,
        reason,
        simulated,
        strokes: st.count,
        sliding_samples: sliding.iter().filter(|s| **s).count(),
        moving_samples: moving.iter().filter(|s| **s).count(),
        static_rmse,
        moving_rmse,
        force_range: range,
        warnings,
    })
}

/// The index into `candidates` of the chosen one and why: the least
/// held-out error, or the simplest (earliest) within one standard error
/// of it; a named law is chosen when it was fitted.
fn choose(candidates: &[Candidate], choice: LawChoice) -> (Option<usize>, String) {
    if let LawChoice::Law(l) = choice {
        let i = candidates.iter().position(|c| c.name == l.name());
        return (i, format!("`{l}` asked for"));
    }
    let scored: Vec<(usize, f64, f64)> = candidates
        .iter()
        .enumerate()
        .filter_map(|(i, c)| Some((i, c.heldout_rmse?, c.heldout_rmse_se.unwrap_or(0.0))))
        .collect();
    let Some(&(best, best_rmse, best_se)) = scored.iter().min_by(|a, b| a.1.total_cmp(&b.1)) else {
        return (
            None,
            "no candidate could be scored on held-out strokes".into(),
        );
    };
    let pick = scored
        .iter()
        .find(|(_, r, _)| *r <= best_rmse + best_se)
        .map_or(best, |s| s.0);
    let name = |i: usize| {
        let c = &candidates[i];
        if c.elements > 1 {
            format!("{} ({} elements)", c.name, c.elements)
        } else {
            c.name.clone()
        }
    };
    let reason = if pick == best {
        format!(
            "{}: the least held-out error ({best_rmse:.4e} ± {best_se:.1e})",
            name(best)
        )
    } else {
        format!(
            "{}: the simplest within one standard error of the least held-out error ({}, {best_rmse:.4e} ± {best_se:.1e})",
            name(pick),
            name(best)
        )
    };
    (Some(pick), reason)
}

/// What every candidate's fit shares.
struct Context<'a> {
    t: &'a [f64],
    x: &'a [f64],
    force: &'a [f64],
    st: &'a Strokes,
    moving: &'a [bool],
    sliding: &'a [bool],
    folds: usize,
    measured: Presliding,
    settings: &'a DynamicSettings,
    positive: Branch,
    negative: Branch,
    static_forms: [Form; 2],
}

/// A candidate law fitted, with its held-out error.
struct Fitted {
    law: DynamicLaw,
    fit: DynamicFit,
    heldout: Option<(f64, f64)>,
}

/// The held-out RMS and its standard error from per-fold sums of squares
/// and counts.
fn heldout_of(folds: &[(f64, usize)]) -> Option<(f64, f64)> {
    let used: Vec<(f64, usize)> = folds.iter().copied().filter(|f| f.1 > 0).collect();
    if used.len() < 2 {
        return None;
    }
    let (ss, k) = used.iter().fold((0.0, 0), |(a, k), f| (a + f.0, k + f.1));
    let mse = ss / k as f64;
    let per: Vec<f64> = used.iter().map(|f| f.0 / f.1 as f64).collect();
    let m = per.iter().sum::<f64>() / per.len() as f64;
    let var = per.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (per.len() - 1) as f64;
    let se_mse = (var / per.len() as f64).sqrt();
    Some((mse.sqrt(), (mse + se_mse).sqrt() - mse.sqrt()))
}

impl Context<'_> {
    fn fold_of(&self, i: usize) -> usize {
        self.st.stroke[i] % self.folds
    }

    /// The static curve's held-out error: refitted without each fold's
    /// sliding samples, scored on the fold's moving samples; `Err` with
    /// the reason where a fold's curve is not determined (its parameters
    /// beyond the measured forces or its errors wider than them: scored
    /// where it extrapolates, such a curve gives numbers that mean
    /// nothing), `Ok(None)` where it cannot be scored.
    fn static_heldout(&self) -> Result<Option<(f64, f64)>, String> {
        let mut per = Vec::new();
        for f in 0..self.folds {
            let keep = |s: usize| s % self.folds != f;
            let mut curves = Vec::new();
            for (sign, form) in [(1i8, self.static_forms[0]), (-1, self.static_forms[1])] {
                let (v, fo, _) = sliding_of(self.st, self.force, self.sliding, sign, &keep);
                let data = BranchData {
                    speed: &v,
                    force: &fo,
                    weight: None,
                };
                let Ok(fit) = fit_branch(form, &data, &FitOptions::default().within_speed_range())
                else {
                    return Ok(None);
                };
                if let Some(why) = select::meaningless(&fit, select::max_force(&data)) {
                    return Err(format!("fold {} of {}: {why}", f + 1, self.folds));
                }
                let Some(curve) = fit.curve() else {
                    return Ok(None);
                };
                curves.push(curve);
            }
            let (ss, k) = (0..self.force.len())
                .filter(|&i| self.moving[i] && self.fold_of(i) == f)
                .map(|i| (static_force(self.st, &curves[0], &curves[1], i) - self.force[i]).powi(2))
                .fold((0.0, 0usize), |(a, k), v| (a + v, k + 1));
            per.push((ss, k));
        }
        Ok(heldout_of(&per))
    }

    /// Fits `law` with `elements` elements, its uncertainties and its
    /// held-out error.
    fn fit_law(&self, kind: Dynamic, elements: usize) -> Result<Fitted, DynamicError> {
        let fail = |message: String| DynamicError::Solve {
            law: kind.name().into(),
            message,
        };
        kind.check_elements(elements)
            .map_err(|e| fail(e.to_string()))?;
        let def = kind.def();
        let s = 0.5 * (self.positive.value(0.0) - self.negative.value(0.0));
        let start = DynamicLaw {
            law: kind,
            elements,
            params: def.start_values(elements, self.measured.stiffness_n_per_m, s),
            positive: self.positive,
            negative: self.negative,
        };
        for name in &self.settings.free {
            if !def.params(elements).iter().any(|p| p.name == *name) {
                return Err(DynamicError::Invalid {
                    field: "free".into(),
                    expected: format!(
                        "a parameter of {kind} ({}), not `{name}`",
                        def.params(elements)
                            .iter()
                            .map(|p| p.name.clone())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                });
            }
        }
        let vmax = self.st.top_speed.max(f64::MIN_POSITIVE);
        let k = self.measured.stiffness_n_per_m;
        let n = self.force.len();
        let used: Vec<bool> = (0..n).map(|i| i > 0).collect();
        let data = solve::Data {
            t: self.t,
            x: self.x,
            force: self.force,
            used: &used,
        };
        let error = |e: solve::SolveError| fail(e.to_string());
        // Presliding first, the static curve held; then everything.
        let first = solve::Layout::new(&start, &self.settings.free, false, vmax, k);
        let a = solve::solve(
            &first,
            &data,
            first.internal(&start),
            self.settings.max_iters,
        )
        .map_err(error)?;
        let after = first.law(&a.x);
        let joint = solve::Layout::new(&after, &self.settings.free, true, vmax, k);
        let b = solve::solve(
            &joint,
            &data,
            joint.internal(&after),
            self.settings.max_iters,
        )
        .map_err(error)?;
        let law = joint.law(&b.x);
        let fit = self.uncertainties(&joint, &data, &b, a.iterations + b.iterations)?;
        // Held-out strokes: refit without each fold, from the optimum.
        let per: Vec<(f64, usize)> = (0..self.folds)
            .into_par_iter()
            .map(|f| {
                let train: Vec<bool> = (0..n).map(|i| i > 0 && self.fold_of(i) != f).collect();
                let d = solve::Data {
                    t: self.t,
                    x: self.x,
                    force: self.force,
                    used: &train,
                };
                let Ok(r) = solve::solve(&joint, &d, b.x.clone(), 30) else {
                    return (f64::NAN, 0);
                };
                let sim = joint.law(&r.x).force_along(self.t, self.x, self.force[0]);
                (0..n)
                    .filter(|&i| self.moving[i] && self.fold_of(i) == f)
                    .map(|i| (sim[i] - self.force[i]).powi(2))
                    .fold((0.0, 0usize), |(a, k), v| (a + v, k + 1))
            })
            .collect();
        let heldout = if per.iter().all(|p| p.0.is_finite()) {
            heldout_of(&per)
        } else {
            None
        };
        Ok(Fitted { law, fit, heldout })
    }

    /// The fit's standard errors (robust and statistical), correlations and
    /// warnings at the solution `b` of `layout`.
    fn uncertainties(
        &self,
        layout: &solve::Layout,
        data: &solve::Data<'_>,
        b: &solve::Solved,
        iterations: u64,
    ) -> Result<DynamicFit, DynamicError> {
        let law = layout.law(&b.x);
        let fail = |message: &str| DynamicError::Solve {
            law: law.law.name().into(),
            message: message.into(),
        };
        let problem = solve::Problem { layout, data };
        let jac = problem
            .jacobian(&b.x)
            .ok_or_else(|| fail("the Jacobian at the optimum is not finite"))?;
        let r = data
            .residuals(&law)
            .ok_or_else(|| fail("the optimum is outside the law's domain"))?;
        let (m, p) = jac.shape();
        let info = Information::of_jacobian(&jac);
        let hinv = info.inverse();
        let undetermined = info.undetermined();
        let s2 = 2.0 * b.cost / m.saturating_sub(p).max(1) as f64;
        // Cluster scores: Σ over each stroke's samples of Jᵢ·rᵢ.
        let index: Vec<usize> = (0..data.used.len()).filter(|&i| data.used[i]).collect();
        let mut scores: BTreeMap<usize, DVector<f64>> = BTreeMap::new();
        for (row, &i) in index.iter().enumerate() {
            let e = scores
                .entry(self.st.stroke[i])
                .or_insert_with(|| DVector::zeros(p));
            for j in 0..p {
                e[j] += jac[(row, j)] * r[row];
            }
        }
        let clusters = scores.len();
        let mut meat = DMatrix::zeros(p, p);
        for g in scores.values() {
            meat += g * g.transpose();
        }
        let correction = clusters as f64 / (clusters.max(2) - 1) as f64;
        let robust = &hinv * meat * &hinv * correction;
        let dtheta = layout.dtheta(&b.x);
        let mut stderr = BTreeMap::new();
        let mut statistical = BTreeMap::new();
        let mut warnings = Vec::new();
        let theta = layout.theta_of(&law);
        for j in 0..p {
            let name = layout.names[j].clone();
            let (se_r, se_s) = if undetermined[j] {
                (None, None)
            } else {
                (
                    Some(dtheta[j].abs() * robust[(j, j)].max(0.0).sqrt()),
                    Some(dtheta[j].abs() * (s2 * hinv[(j, j)]).max(0.0).sqrt()),
                )
            };
            match se_r {
                None => warnings.push(format!(
                    "`{name}` is not determined by the data (it moves the force along no direction the others do not)"
                )),
                Some(se) if se > lsq::MAX_RELATIVE_STDERR * theta[j].abs() => warnings.push(format!(
                    "`{name}` = {:.4e} ± {se:.2e}: not identifiable from these data (standard error above half its value)",
                    theta[j]
                )),
                _ => {}
            }
            if let Some(which) = layout.coords[j].at_bound(b.x[j]) {
                warnings.push(format!("`{name}` is at its {which} bound"));
            }
            stderr.insert(name.clone(), se_r);
            statistical.insert(name, se_s);
        }
        let mut correlation = BTreeMap::new();
        for i in 0..p {
            for j in i + 1..p {
                let d = (robust[(i, i)] * robust[(j, j)]).sqrt();
                if d > 0.0 && !undetermined[i] && !undetermined[j] {
                    let c = robust[(i, j)] / d;
                    correlation.insert(format!("{}:{}", layout.names[i], layout.names[j]), c);
                }
            }
        }
        if b.stop == lsq::Stop::MaxIters {
            warnings.push(format!(
                "the solver stopped at max_iters = {} before converging",
                self.settings.max_iters
            ));
        }
        if clusters < 5 * p {
            warnings.push(format!(
                "the robust standard errors rest on {clusters} strokes for {p} parameters (fewer than five per parameter): they are rough"
            ));
        }
        let specs = law.law.def().params(law.elements);
        let params = specs
            .iter()
            .zip(&law.params)
            .filter(|(_, v)| v.is_finite())
            .map(|(s, v)| (s.name.clone(), *v))
            .collect();
        let fixed = specs
            .iter()
            .filter(|s| s.fixed_at.is_some() && !self.settings.free.contains(&s.name))
            .map(|s| s.name.clone())
            .collect();
        let rmse = (2.0 * b.cost / m.max(1) as f64).sqrt();
        Ok(DynamicFit {
            law: law.law,
            elements: law.elements,
            params,
            fixed,
            stderr,
            statistical_stderr: statistical,
            correlation,
            rmse,
            nrmse: rmse / force_range(self.force),
            n: m,
            clusters,
            iterations,
            warnings,
        })
    }
}

/// The serialisable form of a [`DynamicLaw`] for a model file: the law,
/// its elements and its presliding parameters (the static curve is the
/// model's branches).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicPart {
    pub law: Dynamic,
    pub elements: usize,
    pub params: BTreeMap<String, f64>,
}

impl DynamicPart {
    /// The law with the static curve `positive`, `negative`.
    ///
    /// # Errors
    /// [`DynamicError::Invalid`] naming a missing or unknown parameter, or
    /// one outside its domain.
    pub fn law(&self, positive: Branch, negative: Branch) -> Result<DynamicLaw, DynamicError> {
        let specs = self.law.def().params(self.elements);
        let invalid = |field: String, expected: String| DynamicError::Invalid { field, expected };
        if let Some(k) = self
            .params
            .keys()
            .find(|k| !specs.iter().any(|s| s.name == **k))
        {
            return Err(invalid(
                format!("dynamic.params.{k}"),
                format!(
                    "a parameter of {} ({})",
                    self.law,
                    specs
                        .iter()
                        .map(|s| s.name.clone())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        let params = specs
            .iter()
            .map(|s| {
                self.params
                    .get(&s.name)
                    .copied()
                    .or(s.fixed_at)
                    .ok_or_else(|| invalid(format!("dynamic.params.{}", s.name), "a value".into()))
            })
            .collect::<Result<Vec<f64>, _>>()?;
        let law = DynamicLaw {
            law: self.law,
            elements: self.elements,
            params,
            positive,
            negative,
        };
        law.validate()
            .map_err(|e| invalid("dynamic".into(), e.to_string()))?;
        Ok(law)
    }
}
