//! The report of a driven rig's comparison: the verdict first (each
//! criterion with its thresholds), the identified mass, offset and
//! friction parameters with their errors, every warning, then the figures
//! (the drive force measured and predicted, the friction–velocity points
//! with the fitted curve and its 95 % band, the open-loop position, the
//! force residual against speed).

use std::fmt::Write as _;

use super::html::{escape, number};
use super::plot::{decimate, Colour, Figure};
use super::verdict::{self, criterion, determination, overall, Criterion};
use super::{Rendered, Report, ReportContext, ReportError, SQUARE, WIDE};
use crate::driven::compare::DrivenComparison;
use crate::driven::identify::Conditioned;
use crate::identify::model_file::{FittedBranch, FrictionModel};
use crate::table::{Column, Table};

/// The verdict of a driven comparison: direct validation, open-loop
/// position and velocity, and how well the parameters are determined.
pub fn verdict(model: &FrictionModel, c: &DrivenComparison) -> Vec<Criterion> {
    let m = &c.metrics;
    let mut out = vec![
        criterion(
            &if m.friction == "branches" {
                "drive force predicted from the motion: relative error (fitted samples)".to_string()
            } else {
                format!(
                    "drive force predicted from the motion with the dynamic law {}: relative \
                     error (fitted samples)",
                    m.friction
                )
            },
            m.force_relative_error_fitted_percent,
            "%",
            5.0,
            15.0,
        ),
        criterion(
            "open-loop position, restarted every restart interval: NRMSE",
            100.0 * m.position.nrmse,
            "%",
            2.0,
            10.0,
        ),
        criterion(
            "open-loop velocity: NRMSE",
            100.0 * m.velocity.nrmse,
            "%",
            5.0,
            15.0,
        ),
    ];
    out.push(determination(model));
    out
}

/// Indices of at most `max` of the samples `keep` marks, evenly spread.
fn spread(keep: &[bool], max: usize) -> Vec<usize> {
    let all: Vec<usize> = (0..keep.len()).filter(|&i| keep[i]).collect();
    let stride = all.len().div_ceil(max.max(1)).max(1);
    all.into_iter().step_by(stride).collect()
}

/// A branch drawn: speeds (signed), values and the band's edges.
type Curve = (Vec<f64>, Vec<f64>, Option<(Vec<f64>, Vec<f64>)>);

/// A figure, its size and caption.
type Captioned = (Figure, (u32, u32), String);

fn branch_curve(b: &FittedBranch, sign: f64, q: f64) -> Result<Curve, ReportError> {
    let [lo, hi] = b.speed_range;
    let speeds: Vec<f64> = (0..=100)
        .map(|k| lo + (hi - lo) * k as f64 / 100.0)
        .collect();
    let (values, band) = b.curve_with_band(&speeds)?;
    let x = speeds.iter().map(|v| sign * v).collect();
    let y = values.iter().map(|v| q * v).collect();
    let band = band.map(|(l, u)| {
        (
            l.iter().map(|v| q * v).collect(),
            u.iter().map(|v| q * v).collect(),
        )
    });
    Ok((x, y, band))
}

/// The figures of the report.
fn figures(
    model: &FrictionModel,
    rec: &Conditioned,
    c: &DrivenComparison,
    q: f64,
) -> Result<Vec<Captioned>, ReportError> {
    let n = rec.v.len();
    let t = &c.t;
    let window_end = t[0] + 20.0f64.min(t[n - 1] - t[0]);
    let end = t.partition_point(|&s| s <= window_end);
    let (tf, ff) = decimate(&t[..end], &rec.force[..end], 2000);
    let (tp, fp) = decimate(&t[..end], &c.force_predicted[..end], 2000);
    let mut force = Figure::new(
        "driven_force",
        "Drive force, measured and predicted from the motion",
        "t (s)",
        "F (N)",
    )
    .line("measured (filtered)", Colour::Measured, tf, ff);
    force = match &c.force_predicted_branches {
        None => force.line(
            "predicted: m·a − offset − T(v_rel)",
            Colour::Simulated,
            tp,
            fp,
        ),
        Some(branches) => {
            let (tb, fb) = decimate(&t[..end], &branches[..end], 2000);
            force
                .line(
                    format!("predicted: m·a − offset + {}(x_rel)", c.metrics.friction),
                    Colour::Simulated,
                    tp,
                    fp,
                )
                .line(
                    "predicted by the memoryless branches: m·a − offset − T(v_rel)",
                    Colour::Fit,
                    tb,
                    fb,
                )
        }
    };

    let mass = model.driven.as_ref().map_or(0.0, |d| d.mass_kg);
    let offset = model.driven.as_ref().map_or(0.0, |d| d.offset_n);
    let pick = spread(&rec.used, 4000);
    let vr: Vec<f64> = pick.iter().map(|&i| rec.v_rel(i)).collect();
    let tr: Vec<f64> = pick
        .iter()
        .map(|&i| mass * rec.a[i] - offset - rec.force[i])
        .collect();
    let mut friction = Figure::new(
        "driven_friction",
        "Friction force against relative velocity, with the fitted law and its 95 % band",
        "v_rel = v_guide − v (m/s)",
        "T (N)",
    )
    .points(
        "T = m·a − offset − F (fitted samples)",
        Colour::Measured,
        vr.clone(),
        tr,
    );
    for (name, sign, b) in [
        ("positive", 1.0, &model.positive),
        ("negative", -1.0, &model.negative),
    ] {
        if let Some(b) = b {
            let (x, y, band) = branch_curve(b, sign, q)?;
            if let Some((l, u)) = band {
                friction =
                    friction.band(format!("95 % band ({name})"), Colour::Band, x.clone(), l, u);
            }
            friction = friction.line(
                format!("fitted {name} branch ({})", b.form),
                Colour::Fit,
                x,
                y,
            );
        }
    }
    let (xe, ye) = (&rec.x[..end], &c.x_simulated[..end]);
    let (tx, xm) = decimate(&t[..end], xe, 2000);
    let (ts, xs) = decimate(&t[..end], ye, 2000);
    let position = Figure::new(
        "driven_position",
        "Position: measured, and simulated open loop under the recorded force",
        "t (s)",
        "x (m)",
    )
    .line("measured (filtered)", Colour::Measured, tx, xm)
    .line(
        format!("simulated, restarted every {} s", c.metrics.restart_s),
        Colour::Simulated,
        ts,
        xs,
    );
    let res: Vec<f64> = pick
        .iter()
        .map(|&i| rec.force[i] - c.force_predicted[i])
        .collect();
    let residual = Figure::new(
        "driven_residual",
        "Force residual (measured − predicted) against relative velocity",
        "v_rel (m/s)",
        "F − F̂ (N)",
    )
    .points("fitted samples", Colour::Measured, vr, res);
    let span = format!("{:.3} to {:.3} s", t[0], t[end.saturating_sub(1)]);
    Ok(vec![
        (force, WIDE, format!("The drive force over {span}: measured (filtered as in the fit) and predicted from the measured motion by the model (direct validation).")),
        (friction, SQUARE, format!("{} of the {} fitted samples; the band is 1.96 standard errors of the curve by the delta method, from the parameters' standard errors and correlations.", pick.len(), rec.used_count())),
        (position, WIDE, format!("Position over {span}: the model simulated open loop under the recorded force, restarted from the measured state every {} s ({} restarts over the recording).", c.metrics.restart_s, c.metrics.restarts)),
        (residual, SQUARE, "The residual of the direct validation against speed: a trend is a friction law that does not fit; spread near zero speed is the smear of reversals (those samples are not fitted).".to_string()),
    ])
}

/// Builds the report of a driven comparison; nothing is written.
///
/// # Errors
/// [`ReportError`] for a figure that cannot be drawn.
pub fn build(
    model: &FrictionModel,
    rec: &Conditioned,
    c: &DrivenComparison,
    context: &ReportContext,
    q: f64,
) -> Result<Report, ReportError> {
    let criteria = verdict(model, c);
    let figs = figures(model, rec, c, q)?;
    let rendered: Vec<(Rendered, String)> = super::render_captioned(&figs)?;
    let mut warnings = c.warnings.clone();
    for b in [&model.positive, &model.negative].into_iter().flatten() {
        warnings.extend(b.warnings.iter().cloned());
    }
    let grade = overall(&criteria);
    let out = page(model, rec, c, context, &criteria, &warnings, &rendered);
    let overlay = overlay(rec, c);
    let metrics = serde_json::json!({
        "kind": crate::model::rig::RigFileKind::Driven,
        "verdict": grade,
        "criteria": criteria,
        "metrics": c.metrics,
        "mass_kg": model.mass_kg,
        "offset_n": model.offset_n,
        "warnings": warnings,
        "settings": context.settings,
    });
    Ok(Report::of_page(rendered, overlay, metrics, out, warnings))
}

/// The page: the verdict and its `criteria`, the `warnings`, what was
/// compared and how well, the `rendered` figures with their captions, and
/// the settings.
fn page(
    model: &FrictionModel,
    rec: &Conditioned,
    c: &DrivenComparison,
    context: &ReportContext,
    criteria: &[Criterion],
    warnings: &[String],
    rendered: &[(Rendered, String)],
) -> String {
    let title = format!("Driven rig: {}", context.recording);
    let mut out = super::html::opening(
        &title,
        None,
        criteria,
        (&verdict::param_rows(model, None), false),
        warnings,
    );
    summary(&mut out, rec, c, context);
    super::html::figures_inline(&mut out, rendered);
    super::html::closing(&mut out, &context.settings);
    out
}

/// What was compared, the direct validation's errors and the open loop's.
fn summary(out: &mut String, rec: &Conditioned, c: &DrivenComparison, context: &ReportContext) {
    let m = &c.metrics;
    let _ = writeln!(
        out,
        "<p>Recording <code>{}</code>, model <code>{}</code>, rig <code>{}</code>: {} samples from t = {:.4} s to {:.4} s. \
         Direct validation: ‖F − F̂‖/‖F‖ = {:.3} % over every sample away from the ends, {:.3} % over the {} fitted samples \
         (away from reversals and rests), residual RMS {:.4} N. Open loop under the recorded force, restarted every {} s \
         from the measured state ({} restarts): position RMSE {} m (NRMSE {:.3} %), velocity RMSE {} m/s (NRMSE {:.3} %).</p>",
        escape(&context.recording),
        escape(&context.model),
        escape(&context.rig),
        m.samples,
        m.window_s[0],
        m.window_s[1],
        m.force_relative_error_percent,
        m.force_relative_error_fitted_percent,
        rec.used_count(),
        m.force_residual_rms_n,
        m.restart_s,
        m.restarts,
        number(Some(m.position.rmse)),
        100.0 * m.position.nrmse,
        number(Some(m.velocity.rmse)),
        100.0 * m.velocity.nrmse,
    );
    if let Some(b) = m.force_relative_error_branches_percent {
        let _ = writeln!(
            out,
            "<p>The force is predicted with the dynamic law <code>{}</code> run along the measured motion relative \
             to the guide: {:.3} % over every sample away from the ends, where the memoryless branches alone give \
             {:.3} %. The open loop runs {}.</p>",
            escape(&m.friction),
            m.force_relative_error_percent,
            b,
            if m.open_loop_friction == "branches" {
                "the memoryless branches (a law with corners is simulated along a measured motion only)".to_string()
            } else {
                "the body with the law's state, integrated together (Rosenbrock), restarted with the state the law has along the measured motion".to_string()
            }
        );
    }
}

/// `overlay.csv`: measured and simulated motion, measured and predicted
/// force, and which samples were fitted.
fn overlay(rec: &Conditioned, c: &DrivenComparison) -> Table {
    let used: Vec<f64> = rec.used.iter().map(|&u| f64::from(u8::from(u))).collect();
    let table = Table::new()
        .with("t", Column::F64(c.t.clone()))
        .with("x_measured", Column::F64(rec.x.clone()))
        .with("x_simulated", Column::F64(c.x_simulated.clone()))
        .with("v_measured", Column::F64(rec.v.clone()))
        .with("v_simulated", Column::F64(c.v_simulated.clone()))
        .with("force_measured", Column::F64(rec.force.clone()))
        .with("force_predicted", Column::F64(c.force_predicted.clone()));
    match &c.force_predicted_branches {
        // With a dynamic law, the memoryless branches' prediction beside.
        Some(b) => table.with("force_predicted_branches", Column::F64(b.clone())),
        None => table,
    }
    .with("fitted", Column::F64(used))
}
