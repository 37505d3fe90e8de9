//! The verdict a report opens with: each criterion's value against its
//! stated thresholds (pass below the first, warn below the second, fail
//! above), and the overall grade, the worst of them.

use std::fmt::Write as _;

use super::html::{escape, number};
use crate::compare::Comparison;
use crate::identify::model_file::{FrictionModel, Quantity};

/// A criterion's outcome.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Grade {
    Pass,
    Warn,
    Fail,
}

impl Grade {
    /// The grade of `value` against the thresholds; a value that is not a
    /// number cannot pass.
    pub fn of(value: f64, pass: f64, warn: f64) -> Grade {
        if value.is_nan() {
            Grade::Warn
        } else if value > warn {
            Grade::Fail
        } else if value > pass {
            Grade::Warn
        } else {
            Grade::Pass
        }
    }

    pub fn as_str(self) -> &'static str {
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
    /// Why the value is missing or what it means here.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// A criterion graded by its thresholds.
pub fn criterion(name: &str, value: f64, unit: &'static str, pass: f64, warn: f64) -> Criterion {
    Criterion {
        name: name.to_string(),
        value,
        unit,
        pass_below: pass,
        warn_below: warn,
        grade: Grade::of(value, pass, warn),
        note: None,
    }
}

/// The worst grade of `criteria`.
pub fn overall(criteria: &[Criterion]) -> Grade {
    criteria
        .iter()
        .map(|c| c.grade)
        .max()
        .unwrap_or(Grade::Pass)
}

/// The unit of the parameter `name` of `form` in a model of `quantity`
/// (from its dimension); "" for a name the form does not have.
pub fn param_unit(form: crate::model::Form, name: &str, quantity: Quantity) -> &'static str {
    form.param(name)
        .map_or("", |(_, p)| p.dim.unit_of(quantity == Quantity::Force))
}

/// The largest relative standard error of the model's fitted parameters
/// (an undetermined one counts as infinite), as a criterion.
pub fn determination(model: &FrictionModel) -> Criterion {
    let mut worst: f64 = 0.0;
    let mut which = String::new();
    let mut consider = |name: String, value: f64, se: Option<f64>| {
        let r = match se {
            Some(e) if value != 0.0 => e / value.abs(),
            Some(0.0) => 0.0,
            _ => f64::INFINITY,
        };
        if r > worst || which.is_empty() {
            worst = worst.max(r);
            which = name;
        }
    };
    if let Some(m) = model.mass_kg {
        consider("mass_kg".into(), m.value, m.stderr);
    }
    if let Some(o) = model.offset_n {
        // An offset near zero is determined when its error is small against
        // the Coulomb level, not against itself.
        let level = model
            .positive
            .as_ref()
            .and_then(|b| b.branch().ok())
            .map_or(0.0, |b| b.static_value().abs());
        consider("offset_n".into(), o.value.abs().max(level), o.stderr);
    }
    for (branch, b) in model.branches() {
        for n in b.form.fitted().iter() {
            consider(
                format!("{branch}.{n}"),
                b.params.get(*n).copied().unwrap_or(f64::NAN),
                b.stderr.get(*n).copied().flatten(),
            );
        }
    }
    let mut c = criterion(
        "largest relative standard error of a fitted parameter",
        100.0 * worst,
        "%",
        10.0,
        50.0,
    );
    if worst.is_infinite() {
        c.grade = Grade::Fail;
        c.note = Some(format!("`{which}` is not determined by the data"));
    } else if !which.is_empty() {
        c.note = Some(format!("`{which}`"));
    }
    c
}

/// The verdict of a belt rig's comparison.
pub fn belt(model: &FrictionModel, c: &Comparison) -> Vec<Criterion> {
    let m = &c.metrics;
    let mut out = vec![criterion(
        "displacement, resynchronised at every measured stick onset: NRMSE",
        100.0 * m.displacement_resync.nrmse,
        "%",
        5.0,
        15.0,
    )];
    // Both motions sliding steadily by the window's end have no cycles to
    // time or measure: the free run's displacement is the comparison.
    let measured_slides = c.measured.settles_into_sliding(&c.t);
    let simulated_slides = c.read.settles_into_sliding(&c.t);
    let both_slide = measured_slides && simulated_slides;
    if both_slide && !c.measured.stick.iter().any(|&s| s) {
        // A recording that slides throughout (no stick at all): its
        // displacement's fluctuation about the steady deflection is the
        // sensor's noise, which an NRMSE would grade; the steady deflection
        // (the steady friction over the spring) is the comparison.
        return vec![steady_deflection(c), determination(model)];
    }
    if both_slide {
        let mut free = criterion(
            "displacement, free run from the window's start: NRMSE",
            100.0 * m.displacement.nrmse,
            "%",
            5.0,
            15.0,
        );
        free.note = Some(
            "both motions settle into steady sliding: no period or cycle amplitude to compare"
                .into(),
        );
        out.push(free);
    }
    let period = period_criterion(m);
    if !both_slide {
        out.push(period);
    }
    out.push(stick_criterion(m, measured_slides, simulated_slides));
    if !both_slide {
        out.push(criterion(
            "displacement amplitude: relative error",
            m.amplitude_m
                .relative_error
                .map_or(f64::NAN, |e| 100.0 * e.abs()),
            "%",
            10.0,
            25.0,
        ));
    }
    out.push(determination(model));
    out
}

/// The steady deflection's relative error over the window's second half:
/// the simulated mean displacement against the measured (both slide
/// steadily there, so the mean is the steady friction over the spring).
fn steady_deflection(c: &Comparison) -> Criterion {
    let n = c.t.len().min(c.measured.x.len()).min(c.read.x.len());
    let half = n / 2;
    let mean = |x: &[f64]| x[half..n].iter().sum::<f64>() / (n - half).max(1) as f64;
    let (measured, simulated) = (mean(&c.measured.x), mean(&c.read.x));
    let mut out = criterion(
        "steady deflection (the steady friction over the spring), second half of the window: relative error",
        100.0 * ((simulated - measured) / measured).abs(),
        "%",
        2.0,
        5.0,
    );
    out.note = Some(format!(
        "the recording slides throughout: measured {measured:.4e} m, simulated {simulated:.4e} m; the displacement's fluctuation is the sensor's noise, so its NRMSE is not graded"
    ));
    out
}

/// The dominant period's relative error, with why there is none when
/// either motion has no dominant period.
fn period_criterion(m: &crate::compare::Metrics) -> Criterion {
    let stick_slip = m.stick_fraction.measured.is_some_and(|f| f > 0.01)
        && m.stick_fraction.measured.is_some_and(|f| f < 0.99);
    let mut period = criterion(
        "dominant period: relative error",
        m.period_s
            .relative_error
            .map_or(f64::NAN, |e| 100.0 * e.abs()),
        "%",
        5.0,
        15.0,
    );
    if m.period_s.relative_error.is_none() {
        period.note = Some(if stick_slip {
            match (m.period_s.measured, m.period_s.simulated) {
                (None, Some(_)) => "the measured motion has no dominant period (its cycles are irregular: read the breakaway interval instead)".into(),
                (Some(_), None) => "the simulated motion has no dominant period".into(),
                _ => "no dominant period in the measured or the simulated motion".into(),
            }
        } else {
            "the recording shows no stick-slip (steady sliding or no motion): no period".into()
        });
    }
    period
}

/// The stick fractions' difference, with both fractions, and failed when
/// the recording has stick-slip cycles and the simulation none (either
/// motion settling into sliding: `measured_slides`, `simulated_slides`).
fn stick_criterion(
    m: &crate::compare::Metrics,
    measured_slides: bool,
    simulated_slides: bool,
) -> Criterion {
    let mut stick = criterion(
        "stick fraction: simulated − measured",
        match (m.stick_fraction.measured, m.stick_fraction.simulated) {
            (Some(a), Some(b)) => (b - a).abs(),
            _ => f64::NAN,
        },
        "",
        0.05,
        0.15,
    );
    if let (Some(a), Some(b)) = (m.stick_fraction.measured, m.stick_fraction.simulated) {
        stick.note = Some(format!("measured {a:.3}, simulated {b:.3}"));
        // A recording with breakaways against a simulation with none fails
        // whatever the fractions: a block sliding steadily slower than the
        // stick threshold reads as stuck, so the fractions can agree while
        // the motions do not.
        let measured_cycles = m.breakaway_interval_s.measured.is_some() && !measured_slides;
        let simulated_cycles = m.breakaway_interval_s.simulated.is_some() && !simulated_slides;
        if measured_cycles && !simulated_cycles {
            stick.grade = Grade::Fail;
            stick.note = Some(format!(
                "measured {a:.3}, simulated {b:.3}: the recording has stick-slip cycles and the simulation none (it {})",
                if b > 0.99 {
                    "sticks, or slides steadily slower than the stick threshold"
                } else {
                    "settles into steady sliding"
                }
            ));
        } else if b > 0.99 && a < 0.99 {
            stick.note = Some(format!(
                "measured {a:.3}, simulated {b:.3}: the simulated block never slips"
            ));
        } else if b < 0.01 && a > 0.01 {
            stick.note = Some(format!(
                "measured {a:.3}, simulated {b:.3}: the simulation settles into steady sliding"
            ));
        }
    }
    stick
}

/// The CSS of the verdict block and of warnings.
pub const STYLE: &str = ".pass{background:#e3f4e3}.warn{background:#fff2cc}.fail{background:#f8d7d7}\
#verdict{border:2px solid #888;padding:.5em 1em;margin:1em 0}#verdict h2{margin-top:0;border:none}\
ul#warnings{padding-left:0}ul#warnings li{background:#fff2cc;border-left:4px solid #e0a800;padding:.2em .5em;margin:.2em 0;list-style:none}";

/// The verdict block: the overall grade, the criteria, and `params` (rows
/// already rendered: name, unit, value, standard error, relative).
pub fn html(criteria: &[Criterion], params: &str, with_truth: bool) -> String {
    let grade = overall(criteria);
    let mut out = String::new();
    let _ = write!(
        out,
        "<section id=\"verdict\" class=\"{0}\"><h2>Verdict: {0}</h2>\
         <table><tr><th class=\"l\">criterion</th><th>value</th><th>pass below</th><th>warn below</th><th>grade</th><th class=\"l\">note</th></tr>",
        grade.as_str()
    );
    for k in criteria {
        let _ = write!(
            out,
            "<tr class=\"{}\"><td class=\"l\">{}</td><td>{} {}</td><td>{} {}</td><td>{} {}</td><td>{}</td><td class=\"l\">{}</td></tr>",
            k.grade.as_str(),
            escape(&k.name),
            if k.value.is_nan() { "—".to_string() } else { number(Some(k.value)) },
            k.unit,
            k.pass_below,
            k.unit,
            k.warn_below,
            k.unit,
            k.grade.as_str(),
            escape(k.note.as_deref().unwrap_or(""))
        );
    }
    out.push_str("</table>\n<table id=\"parameter-summary\"><tr><th class=\"l\">parameter</th><th class=\"l\">unit</th><th>value</th><th>standard error</th><th>relative</th>");
    if with_truth {
        out.push_str(
            "<th>truth (the recording's own law, at the fit's fixed parameters; — for another form)</th>",
        );
    }
    out.push_str("</tr>");
    out.push_str(params);
    out.push_str("</table></section>\n");
    out
}

/// One parameter row of the verdict block.
pub fn param_row(
    out: &mut String,
    name: &str,
    unit: &str,
    value: f64,
    se: Option<f64>,
    fixed: bool,
    truth: Option<Option<f64>>,
) {
    let rel = match se {
        Some(e) if value != 0.0 => format!("{:.2} %", 100.0 * e / value.abs()),
        _ => "—".into(),
    };
    let se_text = if fixed {
        "fixed".to_string()
    } else {
        se.map_or("not determined".to_string(), |s| number(Some(s)))
    };
    let class = if !fixed && se.is_none() {
        " class=\"fail\""
    } else {
        ""
    };
    let _ = write!(
        out,
        "<tr{class}><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td>{}</tr>",
        escape(name),
        escape(unit),
        number(Some(value)),
        se_text,
        rel,
        truth.map_or(String::new(), |t| format!("<td>{}</td>", number(t)))
    );
}

/// The parameter rows of a model: mass and offset (driven rigs), then
/// every branch parameter with its unit.
pub fn param_rows(model: &FrictionModel, truth: Option<&serde_json::Value>) -> String {
    let mut out = String::new();
    // A truth column when there is a truth of the branch's form: the
    // truth's parameter, re-expressed at the fit's fixed parameters when
    // they differ (the same curve: the linear form's tmin is the truth at
    // the fit's vmax, the double exponential's amplitudes move with v0 as
    // a·e^(−Δv0/t)); a fixed parameter's own truth, so that a difference
    // in it shows; "—" for another form.
    let truth_of = |branch: &str, b: &crate::identify::model_file::FittedBranch, name: &str| {
        let law = truth?;
        let t = &law[branch];
        if t["form"].as_str() != Some(b.form.to_string().as_str()) {
            return Some(None);
        }
        let of = |n: &str| t[n].as_f64();
        let value = if b.form.fixed().contains(&name) {
            of(name)
        } else {
            // The truth's curve at the fit's fixed parameters.
            (|| {
                let truth: Vec<f64> = b
                    .form
                    .params()
                    .iter()
                    .map(|n| of(n))
                    .collect::<Option<_>>()?;
                let fixed: Vec<f64> = b
                    .form
                    .fixed()
                    .iter()
                    .map(|n| b.params.get(*n).copied())
                    .collect::<Option<_>>()?;
                let at = b.form.def().refixed(&truth, &fixed);
                let j = b.form.params().iter().position(|n| *n == name)?;
                Some(at[j])
            })()
        };
        Some(value)
    };
    let none = truth.map(|_| None);
    if let Some(m) = model.mass_kg {
        param_row(
            &mut out,
            "mass (identified)",
            "kg",
            m.value,
            m.stderr,
            false,
            none,
        );
    } else if let Some(d) = &model.driven {
        param_row(
            &mut out,
            "mass (from the rig file)",
            "kg",
            d.mass_kg,
            None,
            true,
            none,
        );
    }
    if let Some(o) = model.offset_n {
        param_row(
            &mut out,
            "offset force",
            "N",
            o.value,
            o.stderr,
            false,
            none,
        );
    }
    for (branch, b) in model.branches() {
        for n in b.form.params().iter() {
            let fixed = b.form.fixed().contains(n);
            param_row(
                &mut out,
                &format!("{branch} branch ({}): {n}", b.form),
                param_unit(b.form, n, model.quantity),
                b.params.get(*n).copied().unwrap_or(f64::NAN),
                b.stderr.get(*n).copied().flatten(),
                fixed,
                truth_of(branch, b, n),
            );
        }
    }
    // What the errors hold, under the rows they qualify.
    if let Some(kind) = model.fit.stderr_kind {
        let _ = write!(
            out,
            "<tr class=\"stderr-kind\"><td class=\"l\" colspan=\"{}\">standard errors: {}</td></tr>",
            5 + usize::from(truth.is_some()),
            escape(kind.describe())
        );
    }
    out
}
