//! Reports: figures as data ([`figures`]), rendered to SVG and PNG
//! ([`plot`]), and the self-contained HTML page ([`html`]); a whole
//! comparison report built in memory ([`Report::build`]) and written at the
//! end ([`Report::write`]).

pub mod driven;
pub mod figures;
pub mod html;
pub mod plot;
pub mod state_law;
pub mod tribometer;
pub mod verdict;

use crate::table::TableError;
use std::path::{Path, PathBuf};

use crate::compare::{Comparison, DEFINITIONS};
use crate::identify::chain::{characteristic, States};
use crate::identify::model_file::{FrictionModel, ModelFileError};
use crate::model::Phase;
use crate::table::{Column, Table};
use figures::SignedCharacteristic;
use html::{Page, PageFigure};
use plot::{Figure, PlotError};

/// Why a report could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// A figure that cannot be drawn.
    #[error("figure {figure}: {source}")]
    Plot { figure: String, source: PlotError },
    /// A fitted branch that cannot be evaluated for its figure.
    #[error("the model's branches: {0}")]
    Model(#[from] ModelFileError),
}

/// Sizes of the drawn figures, pixels.
pub(crate) const WIDE: (u32, u32) = (960, 420);
pub(crate) const SQUARE: (u32, u32) = (640, 520);

/// A figure drawn both ways.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    pub id: String,
    pub svg: String,
    pub png: Vec<u8>,
}

impl Rendered {
    /// Draws `fig` at `size` pixels as SVG and PNG.
    ///
    /// # Errors
    /// [`ReportError::Plot`] naming the figure.
    pub fn of(fig: &Figure, size: (u32, u32)) -> Result<Rendered, ReportError> {
        let err = |source| ReportError::Plot {
            figure: fig.id.clone(),
            source,
        };
        Ok(Rendered {
            id: fig.id.clone(),
            svg: plot::svg(fig, size).map_err(err)?,
            png: plot::png(fig, size).map_err(err)?,
        })
    }

    /// Writes `ID.svg` and `ID.png` into `dir`, atomically each.
    ///
    /// # Errors
    /// [`TableError::Write`] (the atomic writer's error) naming the file.
    pub fn write(&self, dir: &Path) -> Result<[PathBuf; 2], TableError> {
        let svg = dir.join(format!("{}.svg", self.id));
        crate::table::write_bytes(&svg, self.svg.as_bytes())?;
        let png = dir.join(format!("{}.png", self.id));
        crate::table::write_bytes(&png, &self.png)?;
        Ok([svg, png])
    }
}

/// Names a report shows for its inputs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReportContext {
    /// The recording (a path, for a file).
    pub recording: String,
    /// The model (its file, or how it was made).
    pub model: String,
    /// The rig file.
    pub rig: String,
    /// The comparison's settings, recorded in the page and `metrics.json`.
    pub settings: serde_json::Value,
    /// The friction law the recording was made with, when it ships one (a
    /// twin's truth file's `law`): shown beside the fitted parameters.
    pub truth: Option<serde_json::Value>,
    /// What the recording shows (its regime and why), shown at the top.
    pub regime: Option<String>,
}

/// One recording's comparison report, in memory: every figure drawn, the
/// overlay table, `metrics.json` and the page.
#[derive(Debug, Clone)]
pub struct Report {
    pub figures: Vec<Rendered>,
    /// `overlay.csv`: measured, simulated and resynchronised motion.
    pub overlay: Table,
    /// `metrics.json`.
    pub metrics: serde_json::Value,
    /// `report.html`.
    pub html: String,
    /// The comparison's caveats, shown first on the page.
    pub warnings: Vec<String>,
}

/// The dotted paths of the `null` leaves of `value` (a number that was
/// NaN or infinite serialises as `null`).
fn null_fields(value: &serde_json::Value, at: &str) -> Vec<String> {
    let join = |k: &str| {
        if at.is_empty() {
            k.to_string()
        } else {
            format!("{at}.{k}")
        }
    };
    match value {
        serde_json::Value::Null => vec![at.to_string()],
        serde_json::Value::Object(m) => m
            .iter()
            .flat_map(|(k, v)| null_fields(v, &join(k)))
            .collect(),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .flat_map(|(i, v)| null_fields(v, &format!("{at}[{i}]")))
            .collect(),
        _ => Vec::new(),
    }
}

/// What the displayed start of the window holds, in words: its length
/// and how many measured breakaways (stick → slip) fall in it.
fn shown_span(c: &Comparison, from: usize, to: usize) -> String {
    if to <= from + 1 || to > c.t.len() {
        return "the window".into();
    }
    let (t0, t1) = (c.t[from], c.t[to - 1]);
    let events = c
        .measured
        .breakaways_s
        .iter()
        .filter(|&&b| t0 <= b && b <= t1)
        .count();
    let stick = c.measured.stick[from..to.min(c.measured.stick.len())]
        .iter()
        .filter(|&&s| s)
        .count();
    let what = match (events, stick) {
        (0, 0) => "no stick phase in it: the block slides throughout".to_string(),
        (0, _) => "no breakaway in it".to_string(),
        (1, _) => "one breakaway".to_string(),
        (n, _) => format!("{n} breakaways"),
    };
    format!("{:.2} s from t = {t0:.2} s ({what})", t1 - t0)
}

/// The caption after a figure's title; `first` and `last` say what the
/// window's first and last displayed spans hold.
fn caption(id: &str, first: &str, last: &str) -> String {
    match id {
        "fig14_displacement" | "fig14_velocity" | "fig14_acceleration" => format!(
            "As the seed's Fig. 14: the conditioned measurement (zero-phase elliptic filter, central differences), over {first}; stick phases shaded."
        ),
        "fig14_angle_displacement" => format!("As Fig. 14, the angle body's leg displacement y = r·φ, over {first}; stick phases shaded."),
        "fig15_phase_block" | "fig15_phase_angle" => {
            "As the seed's Fig. 15: measured states (points) and the simulated orbit (line) over the whole window.".into()
        }
        "fig16_characteristic" => {
            "As the seed's Fig. 16: the friction force of every slip sample (away from stick/slip boundaries) against the relative velocity, with both fitted branches; T+ in blue points and a green line, T− in orange points and a reddish-purple line.".into()
        }
        "fig17_branch_positive" => {
            "As the seed's Fig. 17: the T+ branch, its measured points and the 95 % confidence band of the fitted curve (delta method; not drawn when a parameter is undetermined).".into()
        }
        "fig18_branch_negative" => {
            "As the seed's Fig. 18: the T− branch, its measured points and the 95 % confidence band of the fitted curve (delta method; not drawn when a parameter is undetermined).".into()
        }
        "residual_time" | "residual_speed" => {
            "Every fitted slip sample's back-solved friction minus the fitted branch at its speed: a trend in time is drift or wear, a trend in speed a form that does not fit.".into()
        }
        "fig19_resync_displacement" => format!(
            "The window's end, {last}: the free run from the window's start, and the simulation restarted from the measured state at every measured stick onset (one cycle per leg)."
        ),
        _ => format!(
            "As the seed's Fig. 19: the fitted law simulated on the rig, over the measured motion, over {first}; measured stick phases shaded."
        ),
    }
}

/// `overlay.csv`: time, measured and simulated motion, the resynchronised
/// run, and the stick flags of both.
pub fn overlay_table(c: &Comparison) -> Table {
    let (m, s) = (&c.measured, &c.simulated);
    let flag = |v: &[bool]| Column::F64(v.iter().map(|&b| f64::from(u8::from(b))).collect());
    let mut t = Table::new()
        .with("t", Column::F64(c.t.clone()))
        .with("x_measured", Column::F64(m.x.clone()))
        .with("x_simulated", Column::F64(s.x.clone()))
        .with("v_measured", Column::F64(m.v.clone()))
        .with("v_simulated", Column::F64(s.v.clone()))
        .with("a_measured", Column::F64(m.a.clone()))
        .with("a_simulated", Column::F64(s.a.clone()))
        .with("x_resync", Column::F64(c.resync.x.clone()))
        .with("v_resync", Column::F64(c.resync.v.clone()));
    if let (Some(my), Some(sy), Some(mvy), Some(svy)) = (&m.y, &s.y, &m.vy, &s.vy) {
        t = t
            .with("y_measured", Column::F64(my.clone()))
            .with("y_simulated", Column::F64(sy.clone()))
            .with("vy_measured", Column::F64(mvy.clone()))
            .with("vy_simulated", Column::F64(svy.clone()));
    }
    t.with("stick_measured", flag(&m.stick))
        .with("stick_simulated", flag(&s.stick))
}

/// A section of the page: its heading, its figures and their size.
type FigureGroup = (&'static str, Vec<Figure>, (u32, u32));

/// A section as the page shows it: its heading and its captioned figures.
type Section = (String, Vec<PageFigure>);

/// The characteristic's points of both branches, the negative branch's at
/// negative speeds.
fn signed_points(model: &FrictionModel, states: &States, guard: usize) -> SignedCharacteristic {
    let signed = |(speed, force): (Vec<f64>, Vec<f64>), sign: f64| {
        (speed.into_iter().map(|v| sign * v).collect(), force)
    };
    SignedCharacteristic {
        positive: signed(
            characteristic(states, Phase::SlipPositive, guard, model.quantity),
            1.0,
        ),
        negative: signed(
            characteristic(states, Phase::SlipNegative, guard, model.quantity),
            -1.0,
        ),
    }
}

/// The page's figures, section by section.
fn figure_groups(
    model: &FrictionModel,
    states: &States,
    comparison: &Comparison,
    guard: usize,
) -> Result<Vec<FigureGroup>, ReportError> {
    let points = signed_points(model, states, guard);
    Ok(vec![
        (
            "Simulated over measured (Fig. 19)",
            figures::overlays(comparison),
            WIDE,
        ),
        (
            "Measured time histories (Fig. 14)",
            figures::time_histories(comparison),
            WIDE,
        ),
        (
            "Phase planes (Fig. 15)",
            figures::phase_planes(comparison),
            SQUARE,
        ),
        (
            "Friction characteristic (Figs. 16–18)",
            figures::characteristics(model, &points)?,
            SQUARE,
        ),
        (
            "Residuals of the fit",
            figures::residuals(model, states, guard)?,
            WIDE,
        ),
    ])
}

/// The page's sections as drawn: every figure rendered, and each section's
/// heading with its figures captioned for the page.
fn render_sections(
    groups: &[FigureGroup],
    comparison: &Comparison,
) -> Result<(Vec<Rendered>, Vec<Section>), ReportError> {
    let shown = figures::display_samples(comparison);
    let n = comparison.t.len();
    let (first, last) = (
        shown_span(comparison, 0, shown),
        shown_span(comparison, n - shown, n),
    );
    let mut rendered = Vec::new();
    let mut sections = Vec::new();
    for (heading, figs, size) in groups {
        let mut page_figs = Vec::new();
        for f in figs {
            let r = Rendered::of(f, *size)?;
            page_figs.push(PageFigure {
                id: r.id.clone(),
                caption: format!("{} {}", f.title, caption(&f.id, &first, &last)),
                svg: r.svg.clone(),
            });
            rendered.push(r);
        }
        sections.push((heading.to_string(), page_figs));
    }
    Ok((rendered, sections))
}

/// The page's warnings: the comparison's, what conditioning this recording
/// found (a cutoff that smears the slips, plateaus that do not move with
/// the belt, breakaway forces that drift, ageing not determined), the
/// model's own (they belong on every page that uses it), and the metrics
/// without a value.
fn page_warnings(
    model: &FrictionModel,
    states: &States,
    comparison: &Comparison,
    guard: usize,
) -> Vec<String> {
    let mut warnings = comparison.warnings.clone();
    let segment = crate::identify::segment_summary(states, guard);
    warnings.extend(segment.warnings.iter().map(|w| format!("recording: {w}")));
    for st in [&segment.statics_positive, &segment.statics_negative]
        .into_iter()
        .flatten()
    {
        warnings.extend(st.warnings().iter().map(|w| format!("recording: {w}")));
    }
    for (branch, b) in model.branches() {
        warnings.extend(
            b.warnings
                .iter()
                .map(|w| format!("model, {branch} branch: {w}")),
        );
    }
    let empty = null_fields(
        &serde_json::to_value(&comparison.metrics).unwrap_or_default(),
        "",
    );
    if !empty.is_empty() {
        warnings.push(format!(
            "{} metrics have no value (not finite, or not defined for this recording), \
             written as null in metrics.json: {}",
            empty.len(),
            empty.join(", ")
        ));
    }
    warnings
}

/// `metrics.json`: the comparison's metrics with its inputs, the verdict
/// and its `criteria`, the `warnings` and the metrics' definitions.
fn metrics_json(
    context: &ReportContext,
    comparison: &Comparison,
    criteria: &[verdict::Criterion],
    warnings: &[String],
) -> serde_json::Value {
    serde_json::json!({
        "schema": "frictionlab.compare-metrics.v1",
        "recording": context.recording,
        "model": context.model,
        "rig": context.rig,
        "settings": context.settings,
        "initial_state": comparison.initial_state,
        "metrics": comparison.metrics,
        "verdict": verdict::overall(criteria),
        "criteria": criteria,
        "warnings": warnings,
        "definitions": DEFINITIONS
            .iter()
            .map(|(k, v)| (k.to_string(), serde_json::Value::from(*v)))
            .collect::<serde_json::Map<_, _>>(),
    })
}

/// Figures drawn at their sizes, each with its caption.
///
/// # Errors
/// [`ReportError::Plot`] naming a figure that cannot be drawn.
pub(crate) fn render_captioned(
    figures: &[(Figure, (u32, u32), String)],
) -> Result<Vec<(Rendered, String)>, ReportError> {
    figures
        .iter()
        .map(|(f, size, cap)| Ok((Rendered::of(f, *size)?, cap.clone())))
        .collect()
}

impl Report {
    /// A page's report from its figures with their captions (shown in the
    /// page), the overlay table, `metrics.json`, the page and its warnings.
    pub(crate) fn of_page(
        rendered: Vec<(Rendered, String)>,
        overlay: Table,
        metrics: serde_json::Value,
        html: String,
        warnings: Vec<String>,
    ) -> Report {
        Report {
            figures: rendered.into_iter().map(|(r, _)| r).collect(),
            overlay,
            metrics,
            html,
            warnings,
        }
    }

    /// Builds the report of `comparison` (of `model` on the recording whose
    /// conditioned `states` it used; `guard` the samples skipped next to
    /// stick/slip boundaries for the characteristic figures). Nothing is
    /// written.
    ///
    /// # Errors
    /// [`ReportError`] for a figure that cannot be drawn or a branch that
    /// cannot be evaluated.
    pub fn build(
        model: &FrictionModel,
        states: &States,
        comparison: &Comparison,
        guard: usize,
        context: &ReportContext,
    ) -> Result<Report, ReportError> {
        let groups = figure_groups(model, states, comparison, guard)?;
        let (rendered, sections) = render_sections(&groups, comparison)?;
        let warnings = page_warnings(model, states, comparison, guard);
        let criteria = verdict::belt(model, comparison);
        let recording_name = Path::new(&context.recording).file_name().map_or_else(
            || context.recording.clone(),
            |n| n.to_string_lossy().into_owned(),
        );
        let page = Page {
            title: format!("frictionlab: {recording_name} against {}", context.model),
            recording: context.recording.clone(),
            model_path: context.model.clone(),
            rig_path: context.rig.clone(),
            model,
            comparison,
            sections,
            settings: context.settings.clone(),
            warnings: warnings.clone(),
            criteria: criteria.clone(),
            truth: context.truth.as_ref(),
            regime: context.regime.as_deref(),
        };
        let metrics = metrics_json(context, comparison, &criteria, &warnings);
        Ok(Report {
            figures: rendered,
            overlay: overlay_table(comparison),
            metrics,
            html: html::render(&page),
            warnings,
        })
    }

    /// Writes the report into `dir` (created if needed): every figure as
    /// SVG and PNG, `overlay.csv`, `metrics.json`, and `report.html` last;
    /// each file atomically. Returns the files written, the page last.
    ///
    /// # Errors
    /// [`TableError::Write`] naming the directory or file that could not
    /// be written.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, TableError> {
        std::fs::create_dir_all(dir).map_err(|e| TableError::Write {
            path: dir.to_path_buf(),
            message: format!("cannot create: {e}"),
        })?;
        let mut files = Vec::new();
        for r in &self.figures {
            files.extend(r.write(dir)?);
        }
        let overlay = dir.join("overlay.csv");
        self.overlay.write(&overlay)?;
        let metrics = dir.join("metrics.json");
        let text = serde_json::to_string_pretty(&self.metrics).expect("metrics serialise");
        crate::table::write_bytes(&metrics, text.as_bytes())?;
        let page = dir.join("report.html");
        crate::table::write_bytes(&page, self.html.as_bytes())?;
        files.extend([overlay, metrics, page]);
        Ok(files)
    }
}
