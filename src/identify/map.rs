//! Friction maps: a branch form fitted to steady points (the friction at
//! each of several sliding speeds), as constant-speed tests give them —
//! sliding recordings at several speeds, or a table of steady points.
//!
//! Each point is weighted by 1/stderr² (equal weights when a point has no
//! error), the form chosen as for slips (`auto`: cross-validation, here
//! leaving out one point at a time) or given. The fitted branch is the same
//! kind of branch as a fit to slips: it simulates, compares and reports.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::fit::BranchData;
use super::model_file::{
    FitSummary, FittedBranch, FrictionModel, Quantity, RecordingFit, SegmentSummary,
};
use super::{verdict_text, IdentifyError, IdentifyOptions, RecordingSetup, States};

/// The friction at one sliding speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteadyPoint {
    /// Where it comes from: a recording's name, or a table's `file:line`.
    pub input: String,
    /// Sliding speed v_rel, m/s (signed: its sign is the branch's).
    pub speed_m_per_s: f64,
    /// Friction force, N, or coefficient (as the model's quantity), signed
    /// as the speed.
    pub friction: f64,
    /// Its standard error, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stderr: Option<f64>,
}

/// The steady points of the sliding recordings among `segments`, in the
/// model's `quantity`.
pub fn steady_points(
    segments: &BTreeMap<String, SegmentSummary>,
    quantity: Quantity,
) -> Vec<SteadyPoint> {
    segments
        .iter()
        .filter_map(|(name, s)| {
            let speed = s.sliding_speed_m_per_s?;
            let value = match quantity {
                Quantity::Force => s.sliding_friction_n?,
                Quantity::Coefficient => s.sliding_coefficient?,
            };
            Some(SteadyPoint {
                input: name.clone(),
                speed_m_per_s: speed,
                friction: value.value,
                stderr: value.stderr,
            })
        })
        .collect()
}

/// Fewest steady points a branch is fitted to: a form of two or three
/// parameters needs one more point than it has parameters to leave one
/// out and still be fitted.
pub const MIN_POINTS: usize = 4;

/// The positive and negative branches of a map (`None`: too few speeds in
/// that direction), and the notes saying why a branch is missing.
pub type MapFit = (Option<FittedBranch>, Option<FittedBranch>, Vec<String>);

/// The branches fitted to `points`, each direction with at least
/// [`MIN_POINTS`] points of distinct speeds, as `options` ask (the form of
/// each branch by name or `auto`); a direction with fewer gets no branch,
/// and a note says so.
///
/// # Errors
/// [`IdentifyError::Branch`] when the form cannot be fitted to the points.
pub fn fit(points: &[SteadyPoint], options: &IdentifyOptions) -> Result<MapFit, IdentifyError> {
    let mut fitted = [None, None];
    let mut notes = Vec::new();
    for (slot, (name, positive)) in [("positive", true), ("negative", false)]
        .into_iter()
        .enumerate()
    {
        let mine: Vec<&SteadyPoint> = points
            .iter()
            .filter(|p| (p.speed_m_per_s > 0.0) == positive && p.speed_m_per_s != 0.0)
            .collect();
        if mine.is_empty() {
            continue;
        }
        let mut speeds: Vec<f64> = mine.iter().map(|p| p.speed_m_per_s.abs()).collect();
        speeds.sort_by(f64::total_cmp);
        speeds.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs());
        if speeds.len() < MIN_POINTS {
            notes.push(format!(
                "the {name} branch has steady points at {} speed(s), fewer than the {MIN_POINTS} a friction map is fitted to: no {name} branch (give recordings at more speeds, or a table of steady points)",
                speeds.len()
            ));
            continue;
        }
        let speed: Vec<f64> = mine.iter().map(|p| p.speed_m_per_s.abs()).collect();
        let force: Vec<f64> = mine.iter().map(|p| p.friction).collect();
        let weight: Option<Vec<f64>> = mine
            .iter()
            .map(|p| {
                p.stderr
                    .filter(|s| *s > 0.0 && s.is_finite())
                    .map(|s| 1.0 / (s * s))
            })
            .collect();
        let data = BranchData {
            speed: &speed,
            force: &force,
            weight: weight.as_deref(),
        };
        let groups: Vec<usize> = (0..speed.len()).collect();
        let choice = if positive {
            options.positive
        } else {
            options.negative
        };
        let (fit, selection) = super::fit_branch_form(
            &data,
            &groups,
            choice,
            slot,
            options,
            &super::select::map_candidates(),
        )
        .map_err(|source| IdentifyError::Branch {
            branch: name,
            source,
        })?;
        let mut record = FittedBranch::of(&fit);
        if let Some(w) = &weight {
            stated_errors(&mut record, &speed, &force, w, &fit);
            // The errors are the points' own now, not the residuals' scatter
            // of a few degrees of freedom.
            record
                .warnings
                .retain(|w| !w.contains("every stderr, is uncertain by about"));
        }
        record.warnings.insert(
            0,
            format!(
                "fitted to {} steady points (sliding friction at {} speeds from {:.3e} to {:.3e} m/s), not to slips{}",
                speed.len(),
                speeds.len(),
                speeds[0],
                speeds[speeds.len() - 1],
                if weight.is_some() {
                    ", each weighted by 1/stderr²"
                } else {
                    ", equally weighted (not every point has an error)"
                }
            ),
        );
        record.selection = selection;
        fitted[slot] = Some(record);
    }
    let [positive, negative] = fitted;
    Ok((positive, negative, notes))
}

/// χ²/dof above which a form is said to misfit its points: the 99.9 %
/// point of χ²/dof for a few degrees of freedom is 3–4; 3 flags a misfit a
/// user should see without crying wolf at every map.
const MISFIT_CHI2_PER_DOF: f64 = 3.0;

/// The branch's standard errors from the points' stated errors (weights
/// `w` = 1/stderr²) instead of the residuals' scatter: the fit's errors,
/// which scale with √(χ²/dof), divided by it, then widened by the Birge
/// ratio max(1, √(χ²/dof)) so that a form that misfits its points beyond
/// their errors has errors that say so. With a few points the residuals'
/// own scatter is itself uncertain (5 degrees of freedom: ±30 %), and the
/// points' errors are the better measure.
fn stated_errors(
    record: &mut FittedBranch,
    speed: &[f64],
    force: &[f64],
    w: &[f64],
    fit: &super::fit::BranchFit,
) {
    let dof = speed.len().saturating_sub(fit.params.len());
    if dof == 0 {
        return;
    }
    let chi2: f64 = speed
        .iter()
        .zip(force)
        .zip(w)
        .map(|((&v, &f), &w)| w * (f - fit.eval(v)).powi(2))
        .sum();
    let reduced = chi2 / dof as f64;
    if !(reduced.is_finite() && reduced > 0.0) {
        return;
    }
    let factor = reduced.sqrt().max(1.0) / reduced.sqrt();
    for se in record.stderr.values_mut().flatten() {
        *se *= factor;
    }
    if reduced > MISFIT_CHI2_PER_DOF {
        record.warnings.push(format!(
            "the form misfits the steady points beyond their errors (χ²/dof = {reduced:.2} over {dof} degrees of freedom): its errors are widened by √(χ²/dof) = {:.2}; another form may describe the map better",
            reduced.sqrt()
        ));
    }
}

/// Why recordings without slips or steady points give no model: each
/// recording's verdict.
pub(super) fn no_stick_slip(recordings: &[(States, RecordingSetup)]) -> IdentifyError {
    let verdicts: Vec<String> = recordings
        .iter()
        .filter_map(|(states, setup)| {
            let v = &states.slips.as_ref()?.verdict;
            v.reason()
                .map(|_| format!("{}: {}", setup.name, verdict_text(v)))
        })
        .collect();
    if verdicts.is_empty() {
        IdentifyError::NothingToFit
    } else {
        IdentifyError::NoStickSlip {
            verdicts: verdicts.join("; "),
        }
    }
}

/// The model of recordings that slide without sticking: their steady
/// points in the segments and, with enough speeds, the friction map's
/// branches fitted to them ([`fit`]); a model without branches
/// otherwise, which says why.
pub(super) fn sliding_model(
    recordings: &[(States, RecordingSetup)],
    steady: &[SteadyPoint],
    segments: BTreeMap<String, SegmentSummary>,
    conditioning: BTreeMap<String, super::conditioning::FilterChoice>,
    options: &IdentifyOptions,
    guard: usize,
) -> Result<FrictionModel, IdentifyError> {
    let (positive, negative, notes) = fit(steady, options)?;
    let (mut sq, mut n) = (0.0, 0usize);
    for b in [&positive, &negative].into_iter().flatten() {
        sq += b.rmse * b.rmse * b.n as f64;
        n += b.n;
    }
    let recordings_fit = recordings
        .iter()
        .map(|(_, setup)| RecordingFit {
            input: setup.name.clone(),
            weight: 1.0,
            positive_points: 0,
            negative_points: 0,
            tare_s: setup.tare_s,
            belt_speed_m_per_s: Some(setup.rig.belt_speed_m_per_s),
        })
        .collect();
    // No point, no residual: 0 with n = 0 (a model file holds numbers).
    let rmse = if n > 0 { (sq / n as f64).sqrt() } else { 0.0 };
    let fit = FitSummary {
        steady_points: steady.to_vec(),
        notes,
        ..FitSummary::new(rmse, n, guard, recordings_fit)
    };
    Ok(super::assemble(
        recordings,
        options,
        [positive, negative],
        fit,
        segments,
        conditioning,
    ))
}

/// A friction map from a table of steady points (no recordings): the
/// branches fitted to `points` as [`fit`] does, the points kept in
/// the model's fit summary. The caller fills in the provenance's input.
///
/// # Errors
/// [`IdentifyError::NothingToFit`] when no direction has enough speeds;
/// [`IdentifyError::Branch`] when a form cannot be fitted.
pub fn fit_steady_points(
    points: &[SteadyPoint],
    options: &IdentifyOptions,
) -> Result<FrictionModel, IdentifyError> {
    let model = sliding_model(&[], points, BTreeMap::new(), BTreeMap::new(), options, 0)?;
    if model.positive.is_none() && model.negative.is_none() {
        return Err(IdentifyError::NoMap {
            notes: model.fit.notes.join("; "),
        });
    }
    Ok(model)
}

#[cfg(test)]
mod tests;
