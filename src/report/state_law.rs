//! The report of a rate-and-state law fitted to a stick–slip recording
//! (`rsf stick-slip --report DIR`), verdict first: the cycles' median
//! force drop and stick time simulated against measured, the displacement's
//! NRMSE, and whether the law's stability boundary agrees with the
//! recording's stick–slip (k/N below the law's (b − a)/Dc). Then the
//! parameters (statistical errors), and the figures: the measured
//! displacement beside the law's restarted at every large stick onset (the
//! seed paper's Fig. 19 for a law with memory), the state against time,
//! and the law's steady-state line in the friction–log speed plane with
//! the simulated cycles' path around it.

use std::fmt::Write as _;

use super::html::escape;
use super::plot::{Colour, Figure};
use super::verdict::{criterion, overall, Criterion};
use super::{Rendered, Report, ReportError, SQUARE, WIDE};
use crate::identify::state_law::{Resync, SpringSlider, StateLawFit};
use crate::table::{Column, Table};

/// What the report is of: the recording's names and its measured motion.
pub struct StickSlipContext<'a> {
    pub recording: String,
    pub rig: String,
    pub rig_values: SpringSlider,
    /// Sample times (s) and the displacement the fit was scored against
    /// (despiked, not filtered), m.
    pub t_s: &'a [f64],
    pub x_m: &'a [f64],
    /// The request's settings, in the page and `metrics.json`.
    pub settings: serde_json::Value,
}

/// Cycles' medians within this share (%) pass, within the second warn.
const MEDIANS: (f64, f64) = (10.0, 25.0);

/// The displacement's NRMSE (%, with the per-cycle strengths) that passes
/// and warns.
const NRMSE: (f64, f64) = (5.0, 10.0);

/// The verdict's criteria.
pub fn verdict(fit: &StateLawFit) -> Vec<Criterion> {
    let off =
        |m: &crate::identify::state_law::Medians| 100.0 * (m.simulated / m.measured - 1.0).abs();
    let kc = fit.critical_stiffness_per_m;
    let weakens = kc.is_finite() && kc > 0.0;
    let mut stability = criterion(
        "k/N over the law's critical stiffness (b − a)/Dc",
        if weakens {
            fit.stiffness_per_m / kc
        } else {
            f64::INFINITY
        },
        "",
        1.0,
        1.0,
    );
    stability.note = Some(if !weakens {
        "the law does not weaken (b ≤ a): it never sticks and slips, yet the recording does".into()
    } else if fit.stiffness_per_m < kc {
        "below 1: the law makes this spring stick and slip, as the recording does".into()
    } else {
        "at or above 1: the law says this spring slides steadily, yet the recording sticks and slips".into()
    });
    vec![
        criterion(
            "median force drop, simulated against measured",
            off(&fit.drop),
            "%",
            MEDIANS.0,
            MEDIANS.1,
        ),
        criterion(
            "median stick time, simulated against measured",
            off(&fit.stick_s),
            "%",
            MEDIANS.0,
            MEDIANS.1,
        ),
        criterion(
            "displacement NRMSE, restarted at each large stick (per-cycle strength)",
            100.0 * fit.nrmse,
            "%",
            NRMSE.0,
            NRMSE.1,
        ),
        stability,
    ]
}

/// The parameter rows: the law's, with their statistical errors.
fn params(fit: &StateLawFit) -> String {
    let mut out = String::new();
    let law = &fit.law;
    let mut rows: Vec<(String, &str, f64)> =
        vec![("mu0".into(), "", law.mu0), ("a".into(), "", law.a)];
    for (i, s) in law.states.iter().enumerate() {
        rows.push((format!("b{}", i + 1), "", s.b));
        rows.push((format!("dc{}_m", i + 1), "m", s.dc_m));
    }
    for (name, unit, value) in rows {
        let se = fit.stderr.get(&name).copied().filter(|e| e.is_finite());
        super::verdict::param_row(&mut out, &name, unit, value, se, false, None);
    }
    super::verdict::param_row(
        &mut out,
        "v0_m_per_s (the pulling speed)",
        "m/s",
        law.v0_m_per_s,
        None,
        true,
        None,
    );
    out
}

/// A window of the first legs (about three cycles), as a sample range.
fn first_cycles(run: &Resync, n: usize) -> std::ops::Range<usize> {
    let Some(&(k0, _)) = run.legs.first() else {
        return 0..n;
    };
    let k1 = run.legs.get(2).map_or(n, |l| l.1).min(n);
    k0..k1
}

/// The figures with their sizes and captions.
fn figures(
    fit: &StateLawFit,
    run: &Resync,
    c: &StickSlipContext<'_>,
) -> Vec<(Figure, (u32, u32), String)> {
    let n = c.x_m.len().min(c.t_s.len()).min(run.x.len());
    let um = |v: &[f64], r: std::ops::Range<usize>| -> Vec<f64> {
        v[r].iter().map(|x| x * 1e6).collect()
    };
    let overlay = |id: &str, title: &str, r: std::ops::Range<usize>| {
        Figure::new(id, title, "t (s)", "x (µm)")
            .line(
                "measured",
                Colour::Measured,
                c.t_s[r.clone()].to_vec(),
                um(c.x_m, r.clone()),
            )
            .line(
                "the law, restarted at each large stick onset",
                Colour::Simulated,
                c.t_s[r.clone()].to_vec(),
                um(&run.x, r),
            )
    };
    let window = first_cycles(run, n);
    let (wa, wb) = (
        c.t_s[window.start],
        c.t_s[window.end.max(window.start + 1) - 1],
    );
    let theta = Figure::new(
        "state_law_theta",
        "The law's state against time",
        "t (s)",
        "log10 θ (s)",
    )
    .line(
        "θ of the law along its legs",
        Colour::Simulated,
        c.t_s[..n].to_vec(),
        run.theta_s[..n]
            .iter()
            .map(|t| if *t > 0.0 { t.log10() } else { f64::NAN })
            .collect::<Vec<_>>(),
    );
    // The law's steady state μss = μ0 + (a − Σb)·ln(v/v0) over the speeds
    // the cycles reach, and their path (slip rate, μ) around it.
    let law = &fit.law;
    let rig = &c.rig_values;
    let w: Vec<f64> = run.v[..n].iter().map(|&v| rig.slip_rate(v)).collect();
    let path: Vec<usize> = (0..n)
        .filter(|&k| run.scored[k] && w[k] > 0.0 && run.mu[k].is_finite())
        .collect();
    let stride = path.len().div_ceil(6000).max(1);
    let pick: Vec<usize> = path.into_iter().step_by(stride).collect();
    let (lo, hi) = pick
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |m, &k| {
            (m.0.min(w[k]), m.1.max(w[k]))
        });
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo.log10(), hi.log10())
    } else {
        let v = law.v0_m_per_s.log10();
        (v - 2.0, v + 2.0)
    };
    let speeds: Vec<f64> = (0..=50)
        .map(|i| lo + (hi - lo) * f64::from(i) / 50.0)
        .collect();
    let steady_line: Vec<f64> = speeds
        .iter()
        .map(|&s| law.steady_mu(10f64.powf(s)))
        .collect();
    let steady = Figure::new(
        "state_law_steady_state",
        "Friction against log slip rate: the steady state and the cycles",
        "log10 slip rate (m/s)",
        "μ",
    )
    .points(
        "the law along its legs",
        Colour::Simulated,
        pick.iter().map(|&k| w[k].log10()).collect::<Vec<_>>(),
        pick.iter().map(|&k| run.mu[k]).collect::<Vec<_>>(),
    )
    .line(
        "steady state, slope a − b",
        Colour::Measured,
        speeds,
        steady_line,
    );
    vec![
        (
            overlay("state_law_overlay", "Displacement: measured and the law (first cycles)", window),
            WIDE,
            format!("t = {wa:.2} to {wb:.2} s: the measured displacement (despiked, not filtered) and the fitted law's on the rig with its inertia, restarted at each large stick onset from the measured stretch with the state its previous leg handed on, each cycle with its own strength (μ0 offset)."),
        ),
        (
            overlay("state_law_overlay_whole", "Displacement: the whole recording", 0..n),
            WIDE,
            "The whole recording, as above: samples before the first leg's start are not simulated.".to_string(),
        ),
        (
            theta,
            WIDE,
            "The law's state θ (its first state variable) along its legs: it grows with the stick's age (θ ≈ θ₀ + t in the ageing law) and collapses in each slip.".to_string(),
        ),
        (
            steady,
            SQUARE,
            format!(
                "The law's steady state μss = μ0 + (a − b)·ln(v/v0) (slope a − b = {:.3e} per e-fold) over the slip rates the cycles reach, and the friction the law gives along its legs: after each slip the slip rate falls many decades below the pulling speed; the spring then loads the contact, which creeps faster as its friction rises above the line (the contact has healed), peaks, and slips out to where the path meets the line, then stops.",
                law.a - law.states.iter().map(|s| s.b).sum::<f64>()
            ),
        ),
    ]
}

/// Builds the report of `fit` (its resynchronised run `run`) on the
/// recording of `c`; nothing is written.
///
/// # Errors
/// [`ReportError`] for a figure that cannot be drawn.
pub fn build(
    fit: &StateLawFit,
    run: &Resync,
    c: &StickSlipContext<'_>,
) -> Result<Report, ReportError> {
    let criteria = verdict(fit);
    let rendered: Vec<(Rendered, String)> = super::render_captioned(&figures(fit, run, c))?;
    let mut warnings = fit.warnings.clone();
    warnings.push("the standard errors are statistical only: they take the displacement's residuals as white noise and leave out the legs' starts (stretch, state) as the conditioning gives them".into());
    let grade = overall(&criteria);
    let title = format!("Rate-and-state law: {}", c.recording);
    let mut out = super::html::opening(&title, None, &criteria, (&params(fit), false), &warnings);
    let predicted = if fit.nrmse_predicted.is_finite() {
        format!("{:.2} %", 100.0 * fit.nrmse_predicted)
    } else {
        "not simulated through (a leg failed)".into()
    };
    let _ = writeln!(
        out,
        "<p>Recording <code>{}</code>, rig <code>{}</code>: the {} law fitted on {} stick–slip cycles ({} samples) by output error through the simulator with inertia, {} after {} iterations. \
         Displacement RMSE {:.3e} m, NRMSE {:.2} % with a strength (μ0 offset) per cycle, whose spread (SD {:.2e}) the law does not explain; \
         as a prediction (one μ0, the state carried from cycle to cycle) {}. \
         Median force drop {:.4} measured, {:.4} simulated; median stick {:.4} s measured, {:.4} s simulated. \
         k/N = {:.4e} /m against the law's (b − a)/Dc = {:.4e} ± {:.2e} /m (statistical; the combination the cycles determine best).</p>",
        escape(&c.recording),
        escape(&c.rig),
        fit.law.evolution.name(),
        fit.legs,
        fit.samples,
        escape(&fit.stop),
        fit.iterations,
        fit.rmse_m,
        100.0 * fit.nrmse,
        fit.cycle_offset_sd,
        predicted,
        fit.drop.measured,
        fit.drop.simulated,
        fit.stick_s.measured,
        fit.stick_s.simulated,
        fit.stiffness_per_m,
        fit.critical_stiffness_per_m,
        fit.critical_stiffness_stderr_per_m,
    );
    super::html::figures_inline(&mut out, &rendered);
    super::html::closing(&mut out, &c.settings);
    let metrics = serde_json::json!({
        "kind": "rate-and-state stick-slip",
        "verdict": grade,
        "criteria": criteria,
        "fit": fit,
        "warnings": warnings,
        "settings": c.settings,
    });
    let n = c.x_m.len().min(c.t_s.len()).min(run.x.len());
    let overlay = Table::new()
        .with("t_s", Column::F64(c.t_s[..n].to_vec()))
        .with("x_measured_m", Column::F64(c.x_m[..n].to_vec()))
        .with("x_law_m", Column::F64(run.x[..n].to_vec()))
        .with("theta_s", Column::F64(run.theta_s[..n].to_vec()))
        .with("mu_law", Column::F64(run.mu[..n].to_vec()));
    Ok(Report::of_page(rendered, overlay, metrics, out, warnings))
}

#[cfg(test)]
mod tests;
