//! The self-contained HTML report: inline SVG, inline CSS, no script and
//! no network, readable without the tool.

use std::fmt::Write as _;

use crate::compare::{Comparison, Difference, Metrics, Pair, DEFINITIONS};
use crate::identify::model_file::FrictionModel;

/// Escapes text for HTML element content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A figure as the page shows it.
pub struct PageFigure {
    pub id: String,
    /// Caption text, naming the seed figure it reproduces.
    pub caption: String,
    /// The `<svg>` document to inline.
    pub svg: String,
}

/// Everything on one report page.
pub struct Page<'a> {
    pub title: String,
    pub recording: String,
    pub model_path: String,
    pub rig_path: String,
    pub model: &'a FrictionModel,
    pub comparison: &'a Comparison,
    /// (section heading, figures) in order.
    pub sections: Vec<(String, Vec<PageFigure>)>,
    /// Settings of the comparison, as JSON.
    pub settings: serde_json::Value,
    /// Caveats of the comparison, shown first.
    pub warnings: Vec<String>,
    /// The verdict's criteria.
    pub criteria: Vec<super::verdict::Criterion>,
    /// The law the recording was made with, if it ships one.
    pub truth: Option<&'a serde_json::Value>,
    /// The recording's regime and why.
    pub regime: Option<&'a str>,
}

pub(crate) const STYLE: &str = "body{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.4}\
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}\
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:.25em .6em;text-align:right}\
th{background:#f3f3f3}td.l,th.l{text-align:left}\
figure{margin:1.5em 0}figure svg{width:100%;height:auto;max-width:900px;display:block}\
figcaption{font-size:.9em;color:#444;margin-top:.3em}pre{background:#f6f6f6;padding:.6em;overflow:auto;font-size:.85em}\
dl dt{font-weight:bold;margin-top:.4em}dl dd{margin-left:1.5em}";

pub(crate) fn number(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => {
            let a = v.abs();
            if a != 0.0 && !(1e-3..1e4).contains(&a) {
                format!("{v:.4e}")
            } else {
                format!("{v:.5}")
            }
        }
        Some(v) if v.is_infinite() => "∞".into(),
        _ => "—".into(),
    }
}

fn percent(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{:+.2} %", 100.0 * v),
        _ => "—".into(),
    }
}

fn pair_row(out: &mut String, name: &str, unit: &str, p: &Pair) {
    let _ = write!(
        out,
        "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
        escape(name),
        escape(unit),
        number(p.measured),
        number(p.simulated),
        percent(p.relative_error)
    );
}

fn difference_row(out: &mut String, name: &str, unit: &str, d: &Difference) {
    let _ = write!(
        out,
        "<tr><td class=\"l\">{}</td><td>{} {}</td><td>{}</td><td>{}</td></tr>",
        escape(name),
        number(Some(d.rmse)),
        escape(unit),
        percent(Some(d.nrmse)),
        percent(Some(d.aligned_nrmse))
    );
}

/// The page's "Fitted parameters" section: the quantity and overall fit,
/// then per branch its parameters with standard errors, its static limit,
/// its fit and warnings, and its correlations.
fn parameters_section(out: &mut String, model: &FrictionModel) {
    out.push_str("<h2 id=\"parameters\">Fitted parameters</h2>\n");
    let _ = writeln!(
        out,
        "<p>Quantity: {} (SI units: N and m/s). Overall fit RMSE {} over {} points; {} samples skipped next to each stick/slip boundary.</p>",
        escape(model.quantity.as_str()),
        number(Some(model.fit.rmse)),
        model.fit.n,
        model.fit.guard_samples
    );
    for (name, b) in model.branches() {
        let _ = write!(
            out,
            "<h3>{} branch: {}</h3>\n<table class=\"params\"><tr><th class=\"l\">parameter</th><th>value</th><th>standard error</th></tr>",
            escape(name),
            escape(b.form.name())
        );
        for (p, v) in &b.params {
            let se = match b.stderr.get(p) {
                Some(Some(s)) => number(Some(*s)),
                Some(None) => "not identifiable".into(),
                None => "fixed".into(),
            };
            let _ = write!(
                out,
                "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td></tr>",
                escape(p),
                number(Some(*v)),
                escape(&se)
            );
        }
        if let Some(l) = &b.static_limit {
            let _ = write!(
                out,
                "<tr><td class=\"l\">static limit (mean of {} {})</td><td>{}</td><td>{}</td></tr>",
                l.count,
                escape(&l.source),
                number(Some(l.value)),
                number(Some(l.stderr))
            );
        }
        let _ = writeln!(
            out,
            "</table>\n{}<p>RMSE {}, {} points, slip speeds {} – {} m/s.{}</p>",
            b.static_limit.as_ref().map_or(String::new(), |l| format!(
                "<p>Static limit: {}.</p>\n",
                escape(&l.reason)
            )),
            number(Some(b.rmse)),
            b.n,
            number(Some(b.speed_range[0])),
            number(Some(b.speed_range[1])),
            if b.warnings.is_empty() {
                String::new()
            } else {
                format!(" Warnings: {}", escape(&b.warnings.join("; ")))
            }
        );
        if !b.correlation.is_empty() {
            let _ = writeln!(
                out,
                "<p>Correlations: {}.</p>",
                escape(
                    &b.correlation
                        .iter()
                        .map(|(k, r)| format!("{k} {r:+.3}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            );
        }
    }
}

/// The opening of every report page: its head and title, the regime
/// line (where there is one), the verdict with `criteria` and the
/// parameter rows `params`, and the warnings.
pub(crate) fn opening(
    title: &str,
    regime: Option<&str>,
    criteria: &[super::verdict::Criterion],
    (params, with_truth): (&str, bool),
    warnings: &[String],
) -> String {
    let mut out = String::with_capacity(1 << 20);
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}{}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        escape(title),
        super::verdict::STYLE,
        escape(title)
    );
    if let Some(r) = regime {
        let (name, why) = r.split_once(": ").unwrap_or((r, ""));
        let _ = writeln!(
            out,
            "<p id=\"regime\"><strong>Regime: {}.</strong> {}</p>",
            escape(name),
            escape(why)
        );
    }
    out.push_str(&super::verdict::html(criteria, params, with_truth));
    if !warnings.is_empty() {
        out.push_str("<h2>Warnings</h2><ul id=\"warnings\">");
        for w in warnings {
            let _ = write!(out, "<li>{}</li>", escape(w));
        }
        out.push_str("</ul>\n");
    }
    out
}

/// Figures inline with their captions.
pub(crate) fn figures_inline(out: &mut String, rendered: &[(super::Rendered, String)]) {
    for (r, cap) in rendered {
        let _ = writeln!(
            out,
            "<figure id=\"{}\">{}<figcaption>{}</figcaption></figure>",
            escape(&r.id),
            r.svg,
            escape(cap)
        );
    }
}

/// The settings and the page's end.
pub(crate) fn closing(out: &mut String, settings: &serde_json::Value) {
    let _ = write!(
        out,
        "<h2>Settings</h2><pre>{}</pre>\n</body>\n</html>\n",
        escape(&serde_json::to_string_pretty(settings).unwrap_or_default())
    );
}

/// The page's head and title, the verdict and the warnings.
fn head(out: &mut String, page: &Page<'_>) {
    out.push_str(&opening(
        &page.title,
        page.regime,
        &page.criteria,
        (
            &super::verdict::param_rows(page.model, page.truth),
            page.truth.is_some(),
        ),
        &page.warnings,
    ));
}

/// What was simulated from which state, and how it was sampled.
fn introduction(out: &mut String, page: &Page<'_>) {
    let c = page.comparison;
    let m = &c.metrics;
    let _ = writeln!(
        out,
        "<p>Recording <code>{}</code>, model <code>{}</code>, rig <code>{}</code>. \
         The fitted law was simulated on the rig from the measured state at t = {:.4} s \
         (x = {}, v = {}, y = {}, dy/dt = {}, SI units) for {} samples, to t = {:.4} s, \
         and sampled on the recording's own time grid. The simulation runs free: \
         nothing pulls it towards the measurement.</p>",
        escape(&page.recording),
        escape(&page.model_path),
        escape(&page.rig_path),
        m.window_s[0],
        number(Some(c.initial_state[0])),
        number(Some(c.initial_state[1])),
        number(Some(c.initial_state[2])),
        number(Some(c.initial_state[3])),
        m.samples,
        m.window_s[1],
    );
}

/// The agreement's tables: the metrics of both motions, and the signals'
/// differences.
fn agreement_tables(out: &mut String, m: &Metrics) {
    out.push_str("<h2 id=\"metrics\">Agreement</h2>\n<table id=\"metrics-table\"><tr><th class=\"l\">quantity</th><th class=\"l\">unit</th><th>measured</th><th>simulated</th><th>error</th></tr>");
    pair_row(out, "stick-slip period", "s", &m.period_s);
    pair_row(out, "breakaway interval", "s", &m.breakaway_interval_s);
    pair_row(out, "stick fraction", "", &m.stick_fraction);
    pair_row(out, "stick velocity", "m/s", &m.stick_velocity_m_per_s);
    pair_row(out, "displacement amplitude", "m", &m.amplitude_m);
    pair_row(
        out,
        "velocity amplitude",
        "m/s",
        &m.velocity_amplitude_m_per_s,
    );
    out.push_str("</table>\n<table id=\"differences-table\"><tr><th class=\"l\">signal</th><th>RMSE</th><th>NRMSE</th><th>NRMSE aligned</th></tr>");
    difference_row(out, "block displacement x", "m", &m.displacement);
    difference_row(out, "block velocity v", "m/s", &m.velocity);
    if let Some(d) = &m.angle_displacement {
        difference_row(out, "angle body y", "m", d);
    }
    if let Some(d) = &m.angle_velocity {
        difference_row(out, "angle body dy/dt", "m/s", d);
    }
    let _ = write!(
        out,
        "<tr><td class=\"l\">x, resynchronised ({} restarts)</td><td>{} m</td><td>{}</td><td>—</td></tr>\
         <tr><td class=\"l\">v, resynchronised</td><td>{} m/s</td><td>{}</td><td>—</td></tr>",
        m.resync_restarts,
        number(Some(m.displacement_resync.rmse)),
        percent(Some(m.displacement_resync.nrmse)),
        number(Some(m.velocity_resync.rmse)),
        percent(Some(m.velocity_resync.nrmse)),
    );
    out.push_str("</table>\n");
}

/// What the free run's difference says: a motion that settles into
/// sliding, or how long the free run stays close.
fn horizon(out: &mut String, c: &Comparison) {
    let m = &c.metrics;
    let _ = writeln!(
        out,
        "<p>{}</p>",
        match (m.free_run_horizon_s, c.measured.settles_into_sliding(&c.t), c.read.settles_into_sliding(&c.t)) {
            (_, true, true) => "The measurement and the simulation both settle into steady sliding (neither sticks in the window's second half): the free run is the comparison, and its difference is not a sensitivity to the initial state.".to_string(),
            (_, false, true) => "The simulation settles into steady sliding (it sticks nowhere in the window's second half) where the measurement sticks and slips: the fitted law does not reproduce the stick-slip, and the difference of the free run is that, not a sensitivity to the initial state.".to_string(),
            (_, true, false) => "The measurement settles into steady sliding where the simulation sticks and slips: the fitted law predicts a stick-slip the rig does not show.".to_string(),
            (Some(h), _, _) => format!(
                "The free run stays within 5 % of the measured displacement range for the first {h:.3} s of the window, then drifts away: the motion is sensitive to its initial state (the seed's Sec. 3), so over longer spans the resynchronised run, the period, the amplitudes and the phase-plane distance are the measures of agreement."
            ),
            (None, _, _) => "The free run stays within 5 % of the measured displacement range over the whole window.".to_string(),
        }
    );
}

/// The phase lag, the phase-plane distances, the simulated events and the
/// metrics' definitions.
fn lag_and_definitions(out: &mut String, m: &Metrics) {
    let _ = writeln!(
        out,
        "<p>Phase lag {} s ({} °); phase-plane distance, block {}{}. Simulated events: {}.</p>",
        number(Some(m.phase_lag_s)),
        number(m.phase_lag_deg),
        number(Some(m.phase_plane_block)),
        m.phase_plane_angle
            .map(|d| format!(", angle body {}", number(Some(d))))
            .unwrap_or_default(),
        escape(
            &m.simulated_events
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    );
    out.push_str("<dl id=\"definitions\">");
    for (name, text) in DEFINITIONS {
        let _ = write!(out, "<dt>{}</dt><dd>{}</dd>", escape(name), escape(text));
    }
    out.push_str("</dl>\n");
}

/// The figures, section by section.
fn figure_sections(out: &mut String, page: &Page<'_>) {
    for (heading, figs) in &page.sections {
        let _ = writeln!(out, "<h2>{}</h2>", escape(heading));
        for f in figs {
            let id = escape(&f.id);
            let _ = write!(
                out,
                "<figure id=\"{id}\" class=\"plot\">\n{}\n<figcaption>{} Files: <a href=\"{id}.svg\">SVG</a>, <a href=\"{id}.png\">PNG</a>.</figcaption>\n</figure>\n",
                f.svg,
                escape(&f.caption)
            );
        }
    }
}

/// Where the model and the report come from, and their settings.
fn provenance(out: &mut String, page: &Page<'_>) {
    out.push_str("<h2 id=\"provenance\">Provenance</h2>\n<table class=\"provenance\">");
    let p = &page.model.provenance;
    for (input, sha) in p.input.iter().zip(&p.sha256) {
        let _ = write!(
            out,
            "<tr><td class=\"l\">model input</td><td class=\"l\"><code>{}</code> sha256 <code>{}</code></td></tr>",
            escape(input),
            escape(sha)
        );
    }
    let _ = writeln!(
        out,
        "<tr><td class=\"l\">rig</td><td class=\"l\"><code>{}</code> sha256 <code>{}</code></td></tr><tr><td class=\"l\">fitted by</td><td class=\"l\">{}</td></tr><tr><td class=\"l\">report by</td><td class=\"l\">frictionlab {}</td></tr></table>",
        escape(&p.rig),
        escape(&p.rig_sha256),
        escape(&p.version),
        env!("CARGO_PKG_VERSION")
    );
    let pretty = |v: &serde_json::Value| serde_json::to_string_pretty(v).unwrap_or_default();
    let _ = write!(
        out,
        "<p>Identification settings:</p><pre>{}</pre><p>Comparison settings:</p><pre>{}</pre>\n</body>\n</html>\n",
        escape(&pretty(&p.settings)),
        escape(&pretty(&page.settings))
    );
}

/// The page as one HTML document.
pub fn render(page: &Page<'_>) -> String {
    let mut out = String::with_capacity(1 << 20);
    head(&mut out, page);
    introduction(&mut out, page);
    agreement_tables(&mut out, &page.comparison.metrics);
    horizon(&mut out, page.comparison);
    lag_and_definitions(&mut out, &page.comparison.metrics);
    figure_sections(&mut out, page);
    parameters_section(&mut out, page.model);
    provenance(&mut out, page);
    out
}

#[cfg(test)]
mod tests {
    use super::escape;

    #[test]
    fn escape_covers_markup_characters() {
        assert_eq!(
            escape("a<b & \"c\" 'd'>"),
            "a&lt;b &amp; &quot;c&quot; &#39;d&#39;&gt;"
        );
    }
}
