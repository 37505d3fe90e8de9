//! The report of a driven rig's comparison: the verdict first (each
//! criterion with its thresholds), the identified mass, offset and
//! friction parameters with their errors, every warning, then the figures
//! (the drive force measured and predicted, the friction–velocity points
//! with the fitted curve and its 95 % band, the open-loop position, the
//! force residual against speed).

use std::fmt::Write as _;

use super::html::{escape, number, STYLE};
use super::plot::{decimate, Colour, Figure};
use super::{Rendered, Report, ReportContext, ReportError, SQUARE, WIDE};
use crate::driven::compare::DrivenComparison;
use crate::driven::identify::Conditioned;
use crate::identify::model_file::{FittedBranch, FrictionModel};
use crate::table::{Column, Table};

/// A criterion's outcome.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Grade {
    Pass,
    Warn,
    Fail,
}

impl Grade {
    fn of(value: f64, pass: f64, warn: f64) -> Grade {
        if !value.is_finite() || value > warn {
            Grade::Fail
        } else if value > pass {
            Grade::Warn
        } else {
            Grade::Pass
        }
    }

    fn as_str(self) -> &'static str {
        match self {
            Grade::Pass => "pass",
            Grade::Warn => "warn",
            Grade::Fail => "fail",
        }
    }
}

/// One line of the verdict.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Criterion {
    pub name: String,
    pub value: f64,
    pub unit: &'static str,
    pub pass_below: f64,
    pub warn_below: f64,
    pub grade: Grade,
}

/// The verdict of a driven comparison: direct validation, open-loop
/// position and velocity, and how well the parameters are determined.
pub fn verdict(model: &FrictionModel, c: &DrivenComparison) -> Vec<Criterion> {
    let m = &c.metrics;
    let mut out = vec![
        criterion(
            "drive force predicted from the motion: relative error (fitted samples)",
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
    let mut worst: f64 = 0.0;
    let mut relative = |v: f64, e: Option<f64>| {
        let r = match e {
            Some(e) if v != 0.0 => e / v.abs(),
            _ => f64::INFINITY,
        };
        worst = worst.max(r);
    };
    if let Some(m) = model.mass_kg {
        relative(m.value, m.stderr);
    }
    if let Some(o) = model.offset_n {
        // An offset near zero is determined when its error is small
        // against the Coulomb level, not against itself.
        let level = model
            .positive
            .as_ref()
            .and_then(|b| b.branch().ok())
            .map_or(0.0, |b| b.static_value().abs());
        relative(o.value.abs().max(level), o.stderr);
    }
    for b in [&model.positive, &model.negative].into_iter().flatten() {
        for n in b.form.fitted() {
            relative(b.params[*n], b.stderr.get(*n).copied().flatten());
        }
    }
    out.push(criterion(
        "largest relative standard error of a fitted parameter",
        100.0 * worst,
        "%",
        10.0,
        50.0,
    ));
    out
}

fn criterion(name: &str, value: f64, unit: &'static str, pass: f64, warn: f64) -> Criterion {
    Criterion {
        name: name.to_string(),
        value,
        unit,
        pass_below: pass,
        warn_below: warn,
        grade: Grade::of(value, pass, warn),
    }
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
    let force = Figure::new(
        "driven_force",
        "Drive force, measured and predicted from the motion",
        "t (s)",
        "F (N)",
    )
    .line("measured (filtered)", Colour::Measured, tf, ff)
    .line(
        "predicted: m·a − offset − T(v_rel)",
        Colour::Simulated,
        tp,
        fp,
    );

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

fn estimate_row(out: &mut String, name: &str, unit: &str, value: f64, se: Option<f64>) {
    let rel = match se {
        Some(e) if value != 0.0 => format!("{:.2} %", 100.0 * e / value.abs()),
        _ => "—".into(),
    };
    let _ = write!(
        out,
        "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
        escape(name),
        escape(unit),
        number(Some(value)),
        number(se),
        rel
    );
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
    let rendered: Vec<(Rendered, String)> = figs
        .iter()
        .map(|(f, size, cap)| Ok((Rendered::of(f, *size)?, cap.clone())))
        .collect::<Result<_, ReportError>>()?;
    let mut warnings = c.warnings.clone();
    for b in [&model.positive, &model.negative].into_iter().flatten() {
        warnings.extend(b.warnings.iter().cloned());
    }
    let overall = criteria
        .iter()
        .map(|c| c.grade)
        .max_by_key(|g| *g as u8)
        .unwrap_or(Grade::Pass);
    let mut out = String::with_capacity(1 << 20);
    let title = format!("Driven rig: {}", context.recording);
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}\
         .pass{{background:#e3f4e3}}.warn{{background:#fff2cc}}.fail{{background:#f8d7d7}}\
         #verdict{{border:2px solid #888;padding:.5em 1em;margin:1em 0}}\
         ul#warnings li{{background:#fff2cc;border-left:4px solid #e0a800;padding:.2em .5em;margin:.2em 0;list-style:none}}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        escape(&title),
        escape(&title)
    );
    let _ = write!(
        out,
        "<section id=\"verdict\" class=\"{}\"><h2 style=\"margin-top:0\">Verdict: {}</h2>\
         <table><tr><th class=\"l\">criterion</th><th>value</th><th>pass below</th><th>warn below</th><th>grade</th></tr>",
        overall.as_str(),
        overall.as_str()
    );
    for k in &criteria {
        let _ = write!(
            out,
            "<tr class=\"{}\"><td class=\"l\">{}</td><td>{} {}</td><td>{} {}</td><td>{} {}</td><td>{}</td></tr>",
            k.grade.as_str(),
            escape(&k.name),
            number(Some(k.value)),
            k.unit,
            k.pass_below,
            k.unit,
            k.warn_below,
            k.unit,
            k.grade.as_str()
        );
    }
    out.push_str("</table>\n<table><tr><th class=\"l\">parameter</th><th class=\"l\">unit</th><th>value</th><th>standard error</th><th>relative</th></tr>");
    let d = model.driven.as_ref();
    match model.mass_kg {
        Some(m) => estimate_row(&mut out, "mass (identified)", "kg", m.value, m.stderr),
        None => estimate_row(
            &mut out,
            "mass (from the rig file)",
            "kg",
            d.map_or(f64::NAN, |d| d.mass_kg),
            None,
        ),
    }
    if let Some(o) = model.offset_n {
        estimate_row(&mut out, "offset force", "N", o.value, o.stderr);
    }
    let unit = |n: &str| match n {
        "cv" => "N·s/m",
        "vs" | "t1" | "t2" | "vmax" | "v0" => "m/s",
        "gamma" => "s/m",
        _ => "N",
    };
    let unit_of = |n: &str| {
        if q == 1.0 {
            unit(n).to_string()
        } else {
            format!("{} / N", unit(n))
        }
    };
    for (name, b) in [("positive", &model.positive), ("negative", &model.negative)] {
        if let Some(b) = b {
            for n in b.form.params() {
                estimate_row(
                    &mut out,
                    &format!("{name} branch ({}): {n}", b.form),
                    &unit_of(n),
                    b.params[*n],
                    b.stderr.get(*n).copied().flatten(),
                );
            }
        }
    }
    out.push_str("</table></section>\n");
    if !warnings.is_empty() {
        out.push_str("<h2>Warnings</h2><ul id=\"warnings\">");
        for w in &warnings {
            let _ = write!(out, "<li>{}</li>", escape(w));
        }
        out.push_str("</ul>\n");
    }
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
    for (r, cap) in &rendered {
        let _ = writeln!(
            out,
            "<figure id=\"{}\">{}<figcaption>{}</figcaption></figure>",
            escape(&r.id),
            r.svg,
            escape(cap)
        );
    }
    let _ = write!(
        out,
        "<h2>Settings</h2><pre>{}</pre>\n</body>\n</html>\n",
        escape(&serde_json::to_string_pretty(&context.settings).unwrap_or_default())
    );
    let used: Vec<f64> = rec.used.iter().map(|&u| f64::from(u8::from(u))).collect();
    let overlay = Table::new()
        .with("t", Column::F64(c.t.clone()))
        .with("x_measured", Column::F64(rec.x.clone()))
        .with("x_simulated", Column::F64(c.x_simulated.clone()))
        .with("v_measured", Column::F64(rec.v.clone()))
        .with("v_simulated", Column::F64(c.v_simulated.clone()))
        .with("force_measured", Column::F64(rec.force.clone()))
        .with("force_predicted", Column::F64(c.force_predicted.clone()))
        .with("fitted", Column::F64(used));
    let metrics = serde_json::json!({
        "kind": "driven",
        "verdict": overall,
        "criteria": criteria,
        "metrics": c.metrics,
        "mass_kg": model.mass_kg,
        "offset_n": model.offset_n,
        "warnings": warnings,
        "settings": context.settings,
    });
    Ok(Report {
        figures: rendered.into_iter().map(|(r, _)| r).collect(),
        overlay,
        metrics,
        html: out,
        warnings,
    })
}
