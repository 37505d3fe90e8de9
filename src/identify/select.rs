//! Which form a branch gets, and never a parameter the data do not
//! determine.
//!
//! **Meaningful fits.** A fit is reported as it is only if every fitted
//! parameter is determined by the data: no undetermined direction (the
//! condition number of JᵀWJ below 1e12, [`BranchFit::null_space`] empty),
//! no force parameter larger than 10 times the largest measured friction
//! force |F|max, no force parameter with a standard error above |F|max, no
//! decay speed with a standard error above its value, and no amplitude of a
//! decaying term (`a1`, `a2`) with a standard error above half its value (a
//! term whose amplitude the data do not tell from zero at two standard
//! errors is a term they do not show). Otherwise the form
//! is refitted with its decay speeds confined to the observed speed range
//! (where an exponential cannot flatten into a straight line that the
//! static value cancels), and if that is not meaningful either, the branch
//! falls back to the next simpler form (double-exponential → Stribeck →
//! linear; negative-slope → linear), saying so.
//!
//! **Choosing a form** (`auto`): every candidate is scored by
//! cross-validation by stick-slip cycle: the slip events are dealt into
//! `K` = min(5, events) folds (event k to fold k mod K, so that every fold
//! spans the recording), each fold's points are predicted by a fit to the
//! other folds, and the score is the RMS of those held-out residuals,
//! with its standard error from the spread of the fold means. Points of one
//! slip are correlated (the same event's noise, the same filter smear), so
//! holding out samples one by one would reward forms that follow that
//! noise; holding out whole cycles does not. Among the candidates whose fit
//! to all the data is meaningful, the one with the least score is the best;
//! the chosen form is the simplest (fewest fitted parameters) whose mean
//! squared held-out residual is within one standard error of the best's
//! (the one-standard-error rule of Breiman et al., Classification and
//! Regression Trees, 1984).

use serde::{Deserialize, Serialize};

use crate::model::form::{Param, Role};

use super::fit::{
    fit_branch, BranchData, BranchFit, FitError, FitOptions, Form, MAX_RELATIVE_STDERR,
};

/// What a branch is to be fitted with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FormChoice {
    /// Choose among the forms by cross-validation by cycle.
    Auto,
    /// This form (with the fallback if its parameters are not determined).
    #[serde(untagged)]
    Form(Form),
}

impl std::fmt::Display for FormChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FormChoice::Auto => f.write_str("auto"),
            FormChoice::Form(form) => f.write_str(form.name()),
        }
    }
}

impl clap::ValueEnum for FormChoice {
    fn value_variants<'a>() -> &'a [Self] {
        // `auto` and every form, kept (leaked) once per set of forms: the
        // list grows only when a form is registered.
        static CHOICES: std::sync::Mutex<&'static [FormChoice]> = std::sync::Mutex::new(&[]);
        let mut kept = CHOICES.lock().unwrap_or_else(|e| e.into_inner());
        let forms = Form::all();
        if kept.len() != forms.len() + 1 {
            let all: Vec<FormChoice> = std::iter::once(FormChoice::Auto)
                .chain(forms.into_iter().map(FormChoice::Form))
                .collect();
            *kept = Box::leak(all.into_boxed_slice());
        }
        *kept
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(match self {
            FormChoice::Auto => clap::builder::PossibleValue::new("auto")
                .help("chosen by cross-validation by stick-slip cycle"),
            FormChoice::Form(f) => clap::builder::PossibleValue::new(f.name()),
        })
    }
}

/// The forms `auto` chooses among, simplest first (the order of
/// [`Form::all`]).
pub fn candidates() -> Vec<Form> {
    Form::all()
        .into_iter()
        .filter(|f| f.def().auto_candidate())
        .collect()
}

/// The forms `auto` chooses among for a friction map, simplest first.
pub fn map_candidates() -> Vec<Form> {
    Form::all()
        .into_iter()
        .filter(|f| f.def().map_candidate())
        .collect()
}

/// A set of forms: those a later stage (output error, the domain check)
/// refused, which `auto` then passes over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FormSet(u64);

impl FormSet {
    fn bit(form: Form) -> u64 {
        Form::all()
            .iter()
            .position(|&f| f == form)
            .filter(|&k| k < 64)
            .map_or(0, |k| 1 << k)
    }

    /// The set with `form` added.
    pub fn with(self, form: Form) -> FormSet {
        FormSet(self.0 | FormSet::bit(form))
    }

    pub fn contains(self, form: Form) -> bool {
        self.0 & FormSet::bit(form) != 0
    }
}

/// A force parameter may not exceed this many times the largest measured
/// friction force.
pub const MAX_FORCE_RATIO: f64 = 10.0;

/// The warning a branch carries when it is not the form asked for as it
/// was fitted: one line, what was asked, what stands, and where each
/// step's reason is (its `selection.reason`, which can run to several
/// sentences). `by_motion`: output error kept the form asked for where
/// the back-solve had fallen back from it.
pub fn fallback_warning(selection: &Selection, now: Form, by_motion: bool) -> String {
    let requested = &selection.requested;
    let how = "each step's reason is the branch's `selection.reason` in the model file";
    if requested != now.name() {
        return format!("{requested} not determined by the data: fell back to {now} ({how})");
    }
    let what = if by_motion {
        "not determined by the back-solve's slips, kept as output error determined it from the motion"
    } else if !decay_params(now).is_empty() {
        "refitted with its decay speeds within the speeds seen"
    } else {
        // Nothing simpler to fall back to (`fit_meaningful`).
        "not determined by the data and nothing simpler to fall back to: reported as fitted"
    };
    format!("{requested}: {what} ({how})")
}

/// The note of a candidate a later stage refused.
pub const REFUSED_NOTE: &str = "refused by a later stage (see the branch's warnings)";

/// Why a fold of the cross-validation gave no held-out error.
#[derive(Debug, Clone, thiserror::Error)]
pub enum FoldError {
    #[error("fold {fold}: {source}")]
    Fit { fold: usize, source: FitError },
    #[error("fold {fold}: held-out prediction is not finite")]
    NotFinite { fold: usize },
}

/// The most folds of the cross-validation.
const MAX_FOLDS: usize = 5;

/// One candidate's score.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FormScore {
    pub form: Form,
    /// RMS of the held-out residuals (force units); `None` when a fold
    /// could not be fitted.
    pub cv_rmse: Option<f64>,
    /// Standard error of the mean held-out squared residual, as an RMS
    /// difference: √(MSE + se) − √MSE.
    pub cv_rmse_se: Option<f64>,
    /// Whether the form's fit to all the data is meaningful.
    pub meaningful: bool,
    /// Why not, or why a fold failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// How a branch's form was chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// `auto` or the form asked for.
    pub requested: String,
    /// Cross-validation folds (by slip event).
    pub folds: usize,
    pub scores: Vec<FormScore>,
    /// Why the chosen form, in a sentence.
    pub reason: String,
}

/// The force parameters of a form (those the 10·|F|max rule bounds).
fn force_params(form: Form) -> Vec<&'static str> {
    form.names_where(Param::is_force)
}

/// The decay speeds of a form.
fn decay_params(form: Form) -> Vec<&'static str> {
    form.names_where(|p| p.role == Role::DecaySpeed)
}

/// Why `fit` may not be reported as it is, given the largest measured
/// |force| `max_force`; `None` when it is meaningful.
pub fn meaningless(fit: &BranchFit, max_force: f64) -> Option<String> {
    meaningless_held(fit, max_force, false)
}

/// The decay speeds a fit holds at a bound of their range (their
/// equilibration is 0 there, so the data cannot move them).
fn held_at_bound(fit: &BranchFit) -> Vec<&'static str> {
    fit.form
        .fitted()
        .iter()
        .zip(&fit.equilibration)
        .filter(|(name, &e)| e == 0.0 && decay_params(fit.form).contains(name))
        .map(|(name, _)| *name)
        .collect()
}

/// As [`meaningless`]; with `allow_held`, decay speeds held at a bound of
/// a range confined to the observed speeds count as constrained, not as
/// undetermined (the other parameters are then determined given them).
fn meaningless_held(fit: &BranchFit, max_force: f64, allow_held: bool) -> Option<String> {
    let held = if allow_held {
        held_at_bound(fit)
    } else {
        Vec::new()
    };
    let undetermined: Vec<&str> = fit
        .form
        .fitted()
        .iter()
        .filter(|n| fit.stderr.get(**n).is_some_and(|s| !s.is_finite()))
        .copied()
        .collect();
    let only_held = !undetermined.is_empty() && undetermined.iter().all(|n| held.contains(n));
    if !fit.null_space.is_empty() && !only_held {
        let names: Vec<&str> = fit
            .form
            .fitted()
            .iter()
            .zip(fit.form.fitted().iter().map(|n| fit.stderr.get(*n)))
            .filter(|(_, se)| se.is_some_and(|s| !s.is_finite()))
            .map(|(n, _)| *n)
            .collect();
        return Some(format!(
            "{}: {} not determined by the data (condition number > 1e12)",
            fit.form,
            if names.is_empty() {
                "a combination of its parameters".to_string()
            } else {
                names.join(", ")
            }
        ));
    }
    for name in force_params(fit.form).iter() {
        let v = fit.params.get(*name).copied().unwrap_or(f64::NAN);
        if !at_most(v.abs(), MAX_FORCE_RATIO * max_force) {
            return Some(format!(
                "{}: `{name}` = {v:.4e} is more than {MAX_FORCE_RATIO} times the largest measured force {max_force:.4e}",
                fit.form
            ));
        }
        if let Some(se) = fit.stderr.get(*name) {
            if !at_most(*se, max_force) {
                return Some(format!(
                    "{}: `{name}` = {v:.4e} ± {se:.2e}: its standard error exceeds the largest measured force {max_force:.4e}",
                    fit.form
                ));
            }
        }
    }
    for name in decay_params(fit.form).iter() {
        let v = fit.params.get(*name).copied().unwrap_or(f64::NAN);
        if held.contains(name) {
            continue;
        }
        if let Some(se) = fit.stderr.get(*name) {
            if !at_most(*se, v.abs()) {
                return Some(format!(
                    "{}: decay speed `{name}` = {v:.4e} ± {se:.2e} m/s is not determined (standard error above its value)",
                    fit.form
                ));
            }
        }
    }
    for name in decay_amplitudes(fit.form).iter() {
        let v = fit.params.get(*name).copied().unwrap_or(f64::NAN);
        if let Some(se) = fit.stderr.get(*name) {
            if !at_most(*se, MAX_RELATIVE_STDERR * v.abs()) {
                return Some(format!(
                    "{}: the amplitude `{name}` = {v:.4e} ± {se:.2e} of a decaying term is not determined (standard error above {:.0} % of its value: the data do not show that term)",
                    fit.form,
                    100.0 * MAX_RELATIVE_STDERR
                ));
            }
        }
    }
    None
}

/// As [`meaningless`], and a fitted parameter whose standard error
/// exceeds [`MAX_RELATIVE_STDERR`] of its value is a fault too (the bound
/// at which a fit reports a parameter as not identifiable): what a richer
/// form must pass to replace a simpler one.
pub(crate) fn meaningless_or_loose(fit: &BranchFit, max_force: f64) -> Option<String> {
    meaningless(fit, max_force).or_else(|| {
        fit.form.fitted().iter().find_map(|name| {
            let (v, se) = (fit.params.get(*name)?, fit.stderr.get(*name)?);
            (!at_most(*se, MAX_RELATIVE_STDERR * v.abs())).then(|| {
                format!(
                    "`{name}` = {v:.4e} ± {se:.2e} is not identifiable (standard error above {:.0} % of its value)",
                    100.0 * MAX_RELATIVE_STDERR
                )
            })
        })
    })
}

/// The amplitudes of a form's decaying terms: a term whose amplitude the
/// data do not tell from zero is a term the data do not show, and the
/// simpler form without it is the one to report.
fn decay_amplitudes(form: Form) -> Vec<&'static str> {
    form.names_where(|p| p.role == Role::Amplitude)
}

/// Whether `a ≤ b`, false when either is NaN (a bound a NaN cannot meet).
fn at_most(a: f64, b: f64) -> bool {
    matches!(
        a.partial_cmp(&b),
        Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
    )
}

/// The largest |force| of the data.
pub fn max_force(data: &BranchData<'_>) -> f64 {
    data.force.iter().fold(0.0, |m, f| m.max(f.abs()))
}

/// Fits `form`, or what it falls back to when its parameters are not
/// determined (see the module doc): the fit reported, and the notes that
/// say what was done instead of the plain fit.
///
/// # Errors
/// The error of the plain fit of `form` when no form gives a result.
pub fn fit_meaningful(
    form: Form,
    data: &BranchData<'_>,
    options: &FitOptions,
) -> Result<(BranchFit, Vec<String>), FitError> {
    let fmax = max_force(data);
    let mut notes = Vec::new();
    let mut current = form;
    let mut first_error = None;
    let mut last_fit = None;
    loop {
        match fit_branch(current, data, options) {
            Ok(fit) => match meaningless(&fit, fmax) {
                None => return Ok((fit, notes)),
                Some(why) => {
                    let mut why = why;
                    if !decay_params(current).is_empty() {
                        let confined = options.within_speed_range();
                        if let Ok(fit2) = fit_branch(current, data, &confined) {
                            match meaningless_held(&fit2, fmax, true) {
                                None => {
                                    let held = held_at_bound(&fit2);
                                    notes.push(format!(
                                        "{why}; refitted with its decay speeds within the speeds seen{}",
                                        if held.is_empty() {
                                            String::new()
                                        } else {
                                            format!(
                                                " ({} held at the range's edge: the data reach no further)",
                                                held.join(", ")
                                            )
                                        }
                                    ));
                                    return Ok((fit2, notes));
                                }
                                Some(w2) => {
                                    // The same form: its name once.
                                    let w2 =
                                        w2.strip_prefix(&format!("{current}: ")).unwrap_or(&w2);
                                    why = format!("{why}; within the speed range too ({w2})")
                                }
                            }
                        }
                    }
                    match current.simpler() {
                        Some(next) => {
                            notes.push(format!("{why}; fell back to {next}"));
                            last_fit = Some(fit);
                            current = next;
                        }
                        None => {
                            notes.push(format!(
                                "{why}; no simpler form to fall back to: reported with this warning"
                            ));
                            let mut fit = fit;
                            fit.warnings.extend(notes.iter().cloned());
                            return Ok((fit, notes));
                        }
                    }
                }
            },
            Err(e) => {
                if first_error.is_none() {
                    first_error = Some(e.clone());
                }
                match current.simpler() {
                    Some(next) => {
                        notes.push(format!("{current}: {e}; fell back to {next}"));
                        current = next;
                    }
                    None => {
                        return match last_fit {
                            Some(mut fit) => {
                                fit.warnings.extend(notes.iter().cloned());
                                Ok((fit, notes))
                            }
                            None => Err(first_error.unwrap_or(e)),
                        }
                    }
                }
            }
        }
    }
}

/// The subset of `data` at `idx`.
fn subset(data: &BranchData<'_>, idx: &[usize]) -> (Vec<f64>, Vec<f64>, Option<Vec<f64>>) {
    (
        idx.iter().map(|&i| data.speed[i]).collect(),
        idx.iter().map(|&i| data.force[i]).collect(),
        data.weight.map(|w| idx.iter().map(|&i| w[i]).collect()),
    )
}

/// Scores `form` by cross-validation by cycle: the RMS held-out residual
/// and the standard error of the mean squared one.
fn cross_validate(
    form: Form,
    data: &BranchData<'_>,
    groups: &[usize],
    folds: usize,
    options: &FitOptions,
) -> Result<(f64, f64), FoldError> {
    let mut fold_mse = Vec::with_capacity(folds);
    let (mut total, mut total_w) = (0.0, 0.0);
    for k in 0..folds {
        let (train, test): (Vec<usize>, Vec<usize>) =
            (0..data.speed.len()).partition(|&i| groups[i] % folds != k);
        if test.is_empty() {
            continue;
        }
        let (s, f, w) = subset(data, &train);
        let fit = fit_branch(
            form,
            &BranchData {
                speed: &s,
                force: &f,
                weight: w.as_deref(),
            },
            options,
        )
        .map_err(|source| FoldError::Fit {
            fold: k + 1,
            source,
        })?;
        let (mut sq, mut sw) = (0.0, 0.0);
        for &i in &test {
            let w = data.weight.map_or(1.0, |w| w[i]);
            let r = data.force[i] - fit.eval(data.speed[i]);
            sq += w * r * r;
            sw += w;
        }
        if !sq.is_finite() {
            return Err(FoldError::NotFinite { fold: k + 1 });
        }
        fold_mse.push(sq / sw);
        total += sq;
        total_w += sw;
    }
    let mse = total / total_w;
    let m = fold_mse.len() as f64;
    let mean = fold_mse.iter().sum::<f64>() / m;
    let var = fold_mse.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (m - 1.0).max(1.0);
    Ok((mse, (var / m).sqrt()))
}

/// Chooses the form of one branch by cross-validation by cycle (see the
/// module doc) and fits it to all the data. `groups[i]` is the slip event
/// (cycle) of point `i`.
///
/// # Errors
/// [`FitError`] when no candidate can be fitted to all the data.
pub fn choose_form(
    data: &BranchData<'_>,
    groups: &[usize],
    options: &FitOptions,
) -> Result<(BranchFit, Selection), FitError> {
    choose_form_among(data, groups, options, FormSet::default())
}

/// A candidate's fit to all the data, when it succeeded, and its
/// cross-validated mean held-out squared residual and standard error.
type Scored = (Option<BranchFit>, Option<(f64, f64)>);

/// The number of folds and each point's cycle, the events of `groups`
/// renumbered 0, 1, … in order so that folds interleave.
fn folds_by_cycle(groups: &[usize]) -> (usize, Vec<usize>) {
    let mut events: Vec<usize> = groups.to_vec();
    events.sort_unstable();
    events.dedup();
    let folds = events.len().clamp(1, MAX_FOLDS);
    let rank: std::collections::HashMap<usize, usize> =
        events.iter().enumerate().map(|(k, &e)| (e, k)).collect();
    let cycle: Vec<usize> = groups.iter().map(|g| rank[g]).collect();
    (folds, cycle)
}

/// Scores the candidate `form`: its fit to all the data, whether that is
/// meaningful (`fmax` the largest force), and its held-out residual over
/// `folds` folds by `cycle` (two at least).
fn score(
    form: Form,
    data: &BranchData<'_>,
    cycle: &[usize],
    folds: usize,
    options: &FitOptions,
    fmax: f64,
) -> (FormScore, Scored) {
    let full = fit_branch(form, data, options);
    let (meaningful, mut note) = match &full {
        Ok(fit) => match meaningless(fit, fmax) {
            None => (true, None),
            Some(why) => (false, Some(why)),
        },
        Err(e) => (false, Some(e.to_string())),
    };
    let cv = if folds >= 2 {
        match cross_validate(form, data, cycle, folds, options) {
            Ok(v) => Some(v),
            Err(e) => {
                note.get_or_insert(e.to_string());
                None
            }
        }
    } else {
        None
    };
    let score = FormScore {
        form,
        cv_rmse: cv.map(|(mse, _)| mse.sqrt()),
        cv_rmse_se: cv.map(|(mse, se)| (mse + se).sqrt() - mse.sqrt()),
        meaningful,
        note,
    };
    (score, (full.ok(), cv))
}

/// The best meaningful candidate by held-out residual, then the simplest
/// within one standard error of it, and why; `None` when no meaningful
/// candidate was cross-validated.
fn pick_by_residual(
    candidates: &[Form],
    scores: &[FormScore],
    fits: &[Scored],
    folds: usize,
) -> Option<(usize, String)> {
    let usable: Vec<usize> = (0..candidates.len())
        .filter(|&k| scores[k].meaningful && fits[k].1.is_some())
        .collect();
    let best = usable
        .iter()
        .copied()
        .min_by(|&a, &b| fits[a].1.unwrap().0.total_cmp(&fits[b].1.unwrap().0))?;
    let (best_mse, best_se) = fits[best].1.unwrap();
    let pick = usable
        .iter()
        .copied()
        .filter(|&k| fits[k].1.unwrap().0 <= best_mse + best_se)
        .min_by(|&a, &b| {
            candidates[a]
                .fitted()
                .len()
                .cmp(&candidates[b].fitted().len())
                .then(fits[a].1.unwrap().0.total_cmp(&fits[b].1.unwrap().0))
        })
        .unwrap_or(best);
    let reason = if pick == best {
        format!(
            "{} has the least held-out residual ({:.4e}) over {folds} folds by cycle",
            candidates[best],
            best_mse.sqrt()
        )
    } else {
        format!(
            "{} is the simplest form within one standard error of the best, {} ({:.4e} against {:.4e} over {folds} folds by cycle)",
            candidates[pick],
            candidates[best],
            fits[pick].1.unwrap().0.sqrt(),
            best_mse.sqrt()
        )
    };
    Some((pick, reason))
}

/// [`choose_form`] passing over the candidates in `refused`: they are
/// scored as not meaningful, with the reason, and never chosen (nor the
/// fallback's linear form when it is refused too).
///
/// # Errors
/// [`FitError`] when no candidate that is not refused can be fitted.
pub fn choose_form_among(
    data: &BranchData<'_>,
    groups: &[usize],
    options: &FitOptions,
    refused: FormSet,
) -> Result<(BranchFit, Selection), FitError> {
    choose_form_from(data, groups, options, refused, &candidates())
}

/// [`choose_form_among`] over the forms `candidates` (simplest first).
///
/// # Errors
/// [`FitError`] when no candidate that is not refused can be fitted.
pub fn choose_form_from(
    data: &BranchData<'_>,
    groups: &[usize],
    options: &FitOptions,
    refused: FormSet,
    candidates: &[Form],
) -> Result<(BranchFit, Selection), FitError> {
    let fmax = max_force(data);
    let (folds, cycle) = folds_by_cycle(groups);
    let mut scores = Vec::new();
    let mut fits = Vec::new();
    let candidates = candidates.to_vec();
    for &form in &candidates {
        if refused.contains(form) {
            scores.push(FormScore {
                form,
                cv_rmse: None,
                cv_rmse_se: None,
                meaningful: false,
                note: Some(REFUSED_NOTE.to_string()),
            });
            fits.push((None, None));
            continue;
        }
        let (score, fit) = score(form, data, &cycle, folds, options, fmax);
        scores.push(score);
        fits.push(fit);
    }
    let (chosen, reason) = match pick_by_residual(&candidates, &scores, &fits, folds) {
        Some(picked) => picked,
        None => {
            // No cross-validation possible (one event) or no meaningful
            // candidate: the simplest meaningful fit, else linear with its
            // fallbacks.
            match (0..candidates.len()).find(|&k| scores[k].meaningful) {
                Some(k) => (
                    k,
                    format!(
                        "{}: the simplest meaningful form (too few slip events to cross-validate)",
                        candidates[k]
                    ),
                ),
                None => {
                    let simplest = candidates[0];
                    if refused.contains(simplest) {
                        return Err(FitError::AllRefused);
                    }
                    let (fit, notes) = fit_meaningful(simplest, data, options)?;
                    let selection = Selection {
                        requested: "auto".into(),
                        folds,
                        scores,
                        reason: format!(
                            "no candidate's fit is meaningful; linear with its warnings ({})",
                            notes.join("; ")
                        ),
                    };
                    return Ok((fit, selection));
                }
            }
        }
    };
    let fit = fits[chosen]
        .0
        .clone()
        .expect("a usable candidate has a full fit");
    Ok((
        fit,
        Selection {
            requested: "auto".into(),
            folds,
            scores,
            reason,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::form::{double_exponential, linear, negative_slope, stribeck};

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

    /// `events` slips of `per` points each over speeds 0.2–3 mm/s, forces
    /// from `law` with noise σ and a per-event offset σ_e (events differ).
    fn branch(
        law: impl Fn(f64) -> f64,
        events: usize,
        per: usize,
        sigma: f64,
        sigma_event: f64,
        seed: u64,
    ) -> (Vec<f64>, Vec<f64>, Vec<usize>) {
        let mut rng = Rng(seed);
        let (mut s, mut f, mut g) = (Vec::new(), Vec::new(), Vec::new());
        for e in 0..events {
            let offset = sigma_event * rng.gaussian();
            for _ in 0..per {
                let v = 2e-4 + 2.8e-3 * rng.uniform();
                s.push(v);
                f.push(law(v) + offset + sigma * rng.gaussian());
                g.push(e);
            }
        }
        (s, f, g)
    }

    #[test]
    fn a_straight_branch_chooses_a_two_parameter_form() {
        // F = −0.10 + 8·v (N, m/s): a straight line; every curved form fits
        // it no better out of sample, so the one-standard-error rule must
        // keep a two-parameter form.
        let (s, f, g) = branch(|v| -0.10 + 8.0 * v, 40, 10, 2e-3, 1e-3, 1);
        let data = BranchData {
            speed: &s,
            force: &f,
            weight: None,
        };
        let (fit, sel) = choose_form(&data, &g, &FitOptions::default()).unwrap();
        assert_eq!(fit.form.fitted().len(), 2, "{sel:?}");
        assert_eq!(sel.folds, 5);
        assert!(sel.scores.iter().all(|s| s.cv_rmse.is_some()), "{sel:?}");
        // The held-out RMS is the noise level (σ² + σ_e²)^½ ≈ 2.2e-3 to
        // 20 %: cross-validation does not flatter the fit.
        let lin = sel.scores.iter().find(|s| s.form == linear::FORM).unwrap();
        let r = lin.cv_rmse.unwrap();
        assert!((r / 2.24e-3 - 1.0).abs() < 0.2, "{r}");
    }

    /// Stribeck: td = −0.08, ts = −0.12, vs = 0.6 mm/s; the drop is ten
    /// times the noise, so a straight line is clearly worse held out.
    fn stribeck_drop(v: f64) -> f64 {
        -0.08 - 0.04 * (-v / 6e-4).exp()
    }

    #[test]
    fn a_velocity_weakening_drop_chooses_a_curved_form() {
        let law = stribeck_drop;
        let (s, f, g) = branch(law, 40, 12, 2e-3, 5e-4, 2);
        let data = BranchData {
            speed: &s,
            force: &f,
            weight: None,
        };
        let (fit, sel) = choose_form(&data, &g, &FitOptions::default()).unwrap();
        assert!(
            [
                stribeck::FORM,
                negative_slope::FORM,
                double_exponential::FORM
            ]
            .contains(&fit.form),
            "{sel:?}"
        );
        let score = |form| {
            sel.scores
                .iter()
                .find(|s| s.form == form)
                .unwrap()
                .cv_rmse
                .unwrap()
        };
        assert!(score(linear::FORM) > 1.2 * score(stribeck::FORM), "{sel:?}");
        // The chosen curve is within 5 % of |Ts| of the truth over the
        // speeds of the data.
        for k in 0..=20 {
            let v = 2e-4 + 2.8e-3 * k as f64 / 20.0;
            assert!((fit.eval(v) - law(v)).abs() < 0.05 * 0.12, "v {v}");
        }
    }

    #[test]
    fn a_fallback_warning_says_what_was_done_in_one_line() {
        let selection = |requested: &str| Selection {
            requested: requested.into(),
            folds: 0,
            scores: Vec::new(),
            reason: "a long narrative".into(),
        };
        let fell = fallback_warning(&selection("double-exponential"), stribeck::FORM, false);
        assert!(
            fell.starts_with(
                "double-exponential not determined by the data: fell back to stribeck"
            ),
            "{fell}"
        );
        let kept = fallback_warning(&selection("stribeck"), stribeck::FORM, true);
        assert!(
            kept.contains("kept as output error determined it"),
            "{kept}"
        );
        let confined = fallback_warning(&selection("stribeck"), stribeck::FORM, false);
        assert!(
            confined.contains("decay speeds within the speeds seen"),
            "{confined}"
        );
        // A form with no decay speed and nothing simpler is not said to be
        // refitted within the speeds seen.
        let as_is = fallback_warning(&selection("linear"), linear::FORM, false);
        assert!(as_is.contains("nothing simpler to fall back to"), "{as_is}");
        for w in [fell, kept, confined, as_is] {
            assert!(
                w.contains("selection.reason") && w.chars().count() < 200,
                "{w}"
            );
        }
    }

    #[test]
    fn a_refused_candidate_is_passed_over_for_the_next() {
        // The Stribeck drop above: refusing each chosen form in turn, auto
        // keeps choosing among the rest, scores the refused ones as not
        // meaningful with the reason, and never returns one of them; with
        // every candidate refused it is an error, not a refused form.
        let (s, f, g) = branch(stribeck_drop, 40, 12, 2e-3, 5e-4, 2);
        let data = BranchData {
            speed: &s,
            force: &f,
            weight: None,
        };
        let options = FitOptions::default();
        let mut refused = FormSet::default();
        let mut chosen = Vec::new();
        loop {
            match choose_form_among(&data, &g, &options, refused) {
                Ok((fit, sel)) => {
                    assert!(!refused.contains(fit.form), "{:?} chosen again", fit.form);
                    for score in &sel.scores {
                        if refused.contains(score.form) {
                            assert!(!score.meaningful);
                            assert_eq!(score.note.as_deref(), Some(REFUSED_NOTE));
                        }
                    }
                    chosen.push(fit.form);
                    refused = refused.with(fit.form);
                }
                Err(e) => {
                    assert_eq!(e, FitError::AllRefused);
                    break;
                }
            }
            assert!(chosen.len() <= candidates().len(), "{chosen:?}");
        }
        // The curved forms come first, and some form is kept while one
        // that is not refused remains.
        assert!(
            [
                stribeck::FORM,
                negative_slope::FORM,
                double_exponential::FORM
            ]
            .contains(&chosen[0]),
            "{chosen:?}"
        );
        assert!(chosen.contains(&linear::FORM), "{chosen:?}");
    }

    #[test]
    fn an_undetermined_double_exponential_falls_back_and_says_so() {
        // Straight data: two exponentials cannot be told apart, and with
        // decays of any length the static value cancels an amplitude (the
        // failure seen on a real 376 s recording: ts = 1058 N against
        // forces near 0.1 N). The result must be meaningful and say why.
        let (s, f, _) = branch(|v| -0.10 + 8.0 * v, 30, 10, 2e-3, 0.0, 3);
        let data = BranchData {
            speed: &s,
            force: &f,
            weight: None,
        };
        let (fit, notes) =
            fit_meaningful(double_exponential::FORM, &data, &FitOptions::default()).unwrap();
        assert!(meaningless(&fit, max_force(&data)).is_none(), "{fit:?}");
        assert!(!notes.is_empty(), "the fallback is said");
        for p in ["ts", "tmin", "td", "a1", "a2", "tc"] {
            if let Some(v) = fit.params.get(p) {
                assert!(v.abs() <= MAX_FORCE_RATIO * max_force(&data), "{p} = {v}");
            }
        }
        // Over the data the reported curve is the line.
        for &v in &[3e-4, 1.5e-3, 2.9e-3] {
            assert!((fit.eval(v) - (-0.10 + 8.0 * v)).abs() < 2e-3, "v {v}");
        }
    }

    #[test]
    fn meaningless_names_the_rule_broken() {
        let (s, f, _) = branch(|v| -0.10 + 8.0 * v, 20, 10, 2e-3, 0.0, 4);
        let data = BranchData {
            speed: &s,
            force: &f,
            weight: None,
        };
        let mut fit = fit_branch(linear::FORM, &data, &FitOptions::default()).unwrap();
        assert!(meaningless(&fit, max_force(&data)).is_none());
        fit.params.insert("ts".into(), 1058.0);
        let why = meaningless(&fit, max_force(&data)).unwrap();
        assert!(why.contains("`ts`") && why.contains("10 times"), "{why}");
    }
}
