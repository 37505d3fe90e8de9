//! The report of a tribometer comparison: the verdict first, the dynamic
//! law's parameters with their errors and the candidates' held-out errors,
//! every warning, then the figures: the friction force against time, the
//! hysteresis loops (force against position), the presliding after each
//! reversal (force swing against travel), and the force against speed;
//! measured, the law's along the measured motion, and the static curve
//! alone.

use std::fmt::Write as _;

use super::html::escape;
use super::plot::{decimate, Colour, Figure};
use super::verdict::{self, criterion, overall, Criterion};
use super::{Rendered, Report, ReportContext, ReportError, SQUARE, WIDE};
use crate::compare::tribometer::TribometerComparison;
use crate::identify::dynamic::DynamicSummary;
use crate::identify::model_file::{FrictionModel, Quantity};
use crate::table::{Column, Table};

/// The verdict: the force predicted from the motion, the presliding
/// stiffness and break-away displacement against the measured ones, and
/// how well the law's parameters are determined.
pub fn verdict(model: &FrictionModel, c: &TribometerComparison) -> Vec<Criterion> {
    let m = &c.metrics;
    let missing = |name: &str, why: &str| {
        let mut k = criterion(name, f64::NAN, "%", 10.0, 25.0);
        k.note = Some(why.to_string());
        k
    };
    let mut out = vec![criterion(
        "friction force along the measured motion: NRMSE over the moving samples",
        100.0 * m.force_nrmse,
        "%",
        5.0,
        10.0,
    )];
    let presliding = [
        (
            "presliding stiffness, the law's against the measured",
            m.stiffness_error_percent,
        ),
        (
            "break-away displacement, the law's against the measured",
            m.breakaway_error_percent,
        ),
    ];
    for (name, value) in presliding {
        out.push(match value {
            Some(v) => criterion(name, v, "%", 10.0, 25.0),
            None => missing(
                name,
                "not measured: a memoryless model, or strokes that never reach their sliding level",
            ),
        });
    }
    let fit = model.dynamic.as_ref().and_then(|d| d.fit.as_ref());
    out.push(match fit {
        Some(f) => {
            let (worst, which) = f
                .stderr
                .iter()
                .map(|(k, se)| {
                    let v = f
                        .params
                        .get(k)
                        .copied()
                        .or_else(|| param_of(model, k))
                        .unwrap_or(f64::NAN);
                    let r = se.map_or(f64::INFINITY, |e| 100.0 * e / v.abs());
                    (r, k.clone())
                })
                .fold(
                    (0.0f64, String::new()),
                    |a, b| if b.0 > a.0 { b } else { a },
                );
            let mut k = criterion(
                "worst relative standard error of the fitted parameters (cluster-robust)",
                worst,
                "%",
                10.0,
                50.0,
            );
            k.note = Some(format!("`{which}`"));
            k
        }
        None => missing(
            "worst relative standard error of the fitted parameters",
            "no dynamic law",
        ),
    });
    out
}

/// A static branch's parameter named `positive.tc` and the like.
fn param_of(model: &FrictionModel, key: &str) -> Option<f64> {
    let (branch, name) = key.split_once('.')?;
    let b = match branch {
        "positive" => model.positive.as_ref()?,
        "negative" => model.negative.as_ref()?,
        _ => return None,
    };
    b.params.get(name).copied()
}

/// A figure, its size and caption.
type Captioned = (Figure, (u32, u32), String);

/// The samples of strokes `from..to`.
fn strokes_span(c: &TribometerComparison, from: usize, to: usize) -> std::ops::Range<usize> {
    let first = c.stroke.partition_point(|&s| s < from);
    let last = c.stroke.partition_point(|&s| s < to);
    first..last.max(first + 1).min(c.t.len())
}

fn figures(c: &TribometerComparison, unit: &str) -> Vec<Captioned> {
    let count = c.metrics.strokes;
    let span = strokes_span(c, 1.min(count), (1 + 6).min(count));
    let (tm, fm) = decimate(&c.t[span.clone()], &c.measured[span.clone()], 3000);
    let (ts, fs) = decimate(&c.t[span.clone()], &c.simulated[span.clone()], 3000);
    let finite: Vec<usize> = span
        .clone()
        .filter(|&i| c.static_force[i].is_finite())
        .collect();
    let time = Figure::new(
        "tribometer_force",
        "Friction force: measured, the law's along the measured motion, and the static curve alone",
        "t (s)",
        format!("F ({unit})"),
    )
    .line("measured", Colour::Measured, tm, fm)
    .line(
        "the law along the measured motion",
        Colour::Simulated,
        ts,
        fs,
    )
    .points(
        "static curve alone (memoryless)",
        Colour::Other(0),
        finite.iter().map(|&i| c.t[i]).collect::<Vec<_>>(),
        finite
            .iter()
            .map(|&i| c.static_force[i])
            .collect::<Vec<_>>(),
    );
    let mid = count / 2;
    let loop_span = strokes_span(c, mid.saturating_sub(2).max(1), (mid + 2).min(count));
    let pick: Vec<usize> = loop_span.clone().collect();
    let hysteresis = Figure::new(
        "tribometer_hysteresis",
        "Hysteresis loops: friction force against position",
        "x (m)",
        format!("F ({unit})"),
    )
    .points(
        "measured",
        Colour::Measured,
        pick.iter().map(|&i| c.x[i]).collect::<Vec<_>>(),
        pick.iter().map(|&i| c.measured[i]).collect::<Vec<_>>(),
    )
    .line(
        "the law along the measured motion",
        Colour::Simulated,
        pick.iter().map(|&i| c.x[i]).collect::<Vec<_>>(),
        pick.iter().map(|&i| c.simulated[i]).collect::<Vec<_>>(),
    );
    // The force swing since each reversal against the travel since it.
    let mut travel = Vec::new();
    let (mut swing_m, mut swing_s) = (Vec::new(), Vec::new());
    for w in c.reversals.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (fm0, fs0) = (c.measured[a - 1], c.simulated[a - 1]);
        for i in (a..b).filter(|&i| c.direction[i] != 0) {
            travel.push(c.travel[i]);
            swing_m.push((c.measured[i] - fm0).abs());
            swing_s.push((c.simulated[i] - fs0).abs());
        }
    }
    let stride = travel.len().div_ceil(4000).max(1);
    let take = |v: &[f64]| v.iter().step_by(stride).copied().collect::<Vec<f64>>();
    let mut presliding = Figure::new(
        "tribometer_presliding",
        "Presliding: force swing since each reversal against the travel since it",
        "travel since the reversal (m)",
        format!("|F − F at reversal| ({unit})"),
    )
    .points("measured", Colour::Measured, take(&travel), take(&swing_m))
    .points("the law", Colour::Simulated, take(&travel), take(&swing_s));
    if let Some(p) = c.metrics.measured_presliding {
        let top = swing_m.iter().fold(0.0f64, |a, &b| a.max(b));
        let d = (top / p.stiffness_n_per_m).min(p.breakaway_m);
        presliding = presliding.line(
            "measured initial slope",
            Colour::Fit,
            vec![0.0, d],
            vec![0.0, p.stiffness_n_per_m * d],
        );
    }
    let moving: Vec<usize> = (0..c.t.len()).filter(|&i| c.direction[i] != 0).collect();
    let stride = moving.len().div_ceil(4000).max(1);
    let pick: Vec<usize> = moving.into_iter().step_by(stride).collect();
    let speed = Figure::new(
        "tribometer_speed",
        "Friction force against speed (moving samples)",
        "v (m/s)",
        format!("F ({unit})"),
    )
    .points(
        "measured",
        Colour::Measured,
        pick.iter().map(|&i| c.speed[i]).collect::<Vec<_>>(),
        pick.iter().map(|&i| c.measured[i]).collect::<Vec<_>>(),
    )
    .points(
        "the law",
        Colour::Simulated,
        pick.iter().map(|&i| c.speed[i]).collect::<Vec<_>>(),
        pick.iter().map(|&i| c.simulated[i]).collect::<Vec<_>>(),
    );
    let t_of = |r: &std::ops::Range<usize>| (c.t[r.start], c.t[r.end - 1]);
    let (a, b) = t_of(&span);
    let (la, lb) = t_of(&loop_span);
    vec![
        (time, WIDE, format!("Strokes 2 to 7, t = {a:.2} to {b:.2} s: the measured friction force, the fitted law's force along the measured motion (its state carried from the recording's start), and the static curve alone, which jumps to the sliding level at each reversal.")),
        (hysteresis, SQUARE, format!("Two cycles, t = {la:.2} to {lb:.2} s: force against position. The presliding branch after each reversal, then sliding; a memoryless law would draw a rectangle.")),
        (presliding, SQUARE, format!("Every reversal of the recording: the force's change since the reversal against the travel since it. The straight line is the measured initial slope (the presliding stiffness, median over {} reversals).", c.metrics.measured_presliding.map_or(0, |p| p.reversals))),
        (speed, SQUARE, "Moving samples: the friction force against the speed (smoothed as the identification cuts strokes). Presliding samples fill the band between the branches at every speed.".to_string()),
    ]
}

/// The law's part of the page: the law, its parameters and the candidates.
fn law_section(out: &mut String, d: &DynamicSummary, unit_force: bool) {
    out.push_str("<h2>Dynamic law</h2>");
    match &d.fit {
        Some(f) => {
            let _ = write!(
                out,
                "<p>Law <code>{}</code>{}: {}</p><table id=\"dynamic-params\"><tr><th class=\"l\">parameter</th><th>value</th><th>robust s.e.</th><th>statistical s.e.</th><th class=\"l\">unit</th></tr>",
                escape(f.law.name()),
                if f.law.def().has_elements() {
                    format!(", {} elements", f.elements)
                } else {
                    String::new()
                },
                escape(f.law.def().formula())
            );
            let specs = f.law.def().params(f.elements);
            for s in &specs {
                let value = f.params.get(&s.name).copied();
                let se = |m: &std::collections::BTreeMap<String, Option<f64>>| match m.get(&s.name) {
                    Some(Some(e)) => format!("{e:.3e}"),
                    Some(None) => "not identifiable".into(),
                    None => "fixed".into(),
                };
                let _ = write!(
                    out,
                    "<tr><td class=\"l\"><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td></tr>",
                    escape(&s.name),
                    value.map_or("∞".into(), |v| format!("{v:.5e}")),
                    se(&f.stderr),
                    se(&f.statistical_stderr),
                    s.kind.unit(unit_force)
                );
            }
            out.push_str("</table>");
        }
        None => out.push_str("<p>No dynamic law: the static curve alone predicts the held-out strokes as well (a memoryless model).</p>"),
    }
    out.push_str("<p>Held-out strokes (each fold refitted without its strokes, scored on their moving samples):</p><table id=\"candidates\"><tr><th class=\"l\">candidate</th><th>held-out RMS</th><th>± s.e.</th><th>RMS, all samples</th><th class=\"l\">note</th></tr>");
    for c in &d.candidates {
        let f = |v: Option<f64>| v.map_or("—".into(), |v| format!("{v:.4e}"));
        let _ = write!(
            out,
            "<tr><td class=\"l\">{}{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td></tr>",
            escape(&c.name),
            if c.elements > 1 { format!(" ({})", c.elements) } else { String::new() },
            f(c.heldout_rmse),
            f(c.heldout_rmse_se),
            f(c.rmse),
            escape(c.note.as_deref().unwrap_or(""))
        );
    }
    let _ = write!(out, "</table><p>Chosen: {}.</p>", escape(&d.reason));
}

/// Builds the report of a tribometer comparison; nothing is written.
///
/// # Errors
/// [`ReportError`] for a figure that cannot be drawn.
pub fn build(
    model: &FrictionModel,
    c: &TribometerComparison,
    context: &ReportContext,
) -> Result<Report, ReportError> {
    let criteria = verdict(model, c);
    let unit = match model.quantity {
        Quantity::Force => "N",
        Quantity::Coefficient => "F/N",
    };
    let rendered: Vec<(Rendered, String)> = super::render_captioned(&figures(c, unit))?;
    let mut warnings = c.warnings.clone();
    if let Some(d) = &model.dynamic {
        let fit = d.fit.iter().flat_map(|f| f.warnings.iter());
        for w in d.warnings.iter().chain(fit) {
            if !warnings.contains(w) {
                warnings.push(w.clone());
            }
        }
    }
    let grade = overall(&criteria);
    let title = format!("Tribometer: {}", context.recording);
    let mut out = super::html::opening(
        &title,
        None,
        &criteria,
        (&verdict::param_rows(model, None), false),
        &warnings,
    );
    let m = &c.metrics;
    let _ = writeln!(
        out,
        "<p>Recording <code>{}</code>, model <code>{}</code>, rig <code>{}</code>: {} samples from t = {:.4} s to {:.4} s, {} strokes. \
         The law driven by the measured motion: force RMS {:.4e} {unit} over the {} moving samples, NRMSE {:.2} % (every sample: {:.2} %); \
         the static curve alone: NRMSE {:.2} %.</p>",
        escape(&context.recording),
        escape(&context.model),
        escape(&context.rig),
        m.samples,
        m.window_s[0],
        m.window_s[1],
        m.strokes,
        m.force_rmse,
        m.moving_samples,
        100.0 * m.force_nrmse,
        100.0 * m.force_nrmse_all,
        100.0 * m.static_nrmse,
    );
    if let Some(d) = &model.dynamic {
        law_section(&mut out, d, model.quantity == Quantity::Force);
    }
    super::html::figures_inline(&mut out, &rendered);
    super::html::closing(&mut out, &context.settings);
    let metrics = serde_json::json!({
        "kind": crate::model::rig::RigFileKind::Tribometer,
        "verdict": grade,
        "criteria": criteria,
        "metrics": m,
        "warnings": warnings,
        "settings": context.settings,
    });
    let overlay = Table::new()
        .with("t", Column::F64(c.t.clone()))
        .with("x", Column::F64(c.x.clone()))
        .with("v", Column::F64(c.speed.clone()))
        .with("force_measured", Column::F64(c.measured.clone()))
        .with("force_simulated", Column::F64(c.simulated.clone()))
        .with("force_static", Column::F64(c.static_force.clone()))
        .with(
            "stroke",
            Column::F64(c.stroke.iter().map(|s| *s as f64).collect()),
        );
    Ok(Report::of_page(rendered, overlay, metrics, out, warnings))
}
