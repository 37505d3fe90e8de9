//! `frictionlab compare` (one recording against a fitted model, with its
//! report) and `frictionlab run` (identify, compare and report in one go).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::identify::{
    chain_settings, guard, identify, ingest_states, load_rig, rig_for, IdentifySettings,
};
use super::{spec_error, AppError};
use crate::compare::{compare as compare_motion, CompareSettings, Comparison, Metrics};
use crate::identify::chain::characteristic;
use crate::identify::model_file::ModelFile;
use crate::identify::segment::Motion;
use crate::report::figures::{self, Characteristic};
use crate::report::html::{self, Page, PageFigure};
use crate::report::plot::{self, Figure};
use crate::table::{write_atomically, Column, Table};

/// Sizes of the drawn figures, pixels.
const WIDE: (u32, u32) = (960, 420);
const SQUARE: (u32, u32) = (640, 520);

/// What `compare` needs besides the files.
#[derive(Debug, Clone, Default)]
pub struct CompareRequest {
    /// Tare and belt speed of the recording (one speed) and read options;
    /// tare and speed default to what the model's identification used for
    /// this recording.
    pub identify: IdentifySettings,
    pub compare: CompareSettings,
}

/// What `compare` wrote.
#[derive(Debug, Clone, Serialize)]
pub struct CompareReport {
    pub recording: PathBuf,
    pub out_dir: PathBuf,
    pub report: PathBuf,
    pub files: Vec<PathBuf>,
    pub metrics: Metrics,
    pub warnings: Vec<String>,
}

/// The tare and belt speed the model's identification used for
/// `recording`, if it was one of its inputs.
fn identification_defaults(model: &ModelFile, recording: &Path) -> (Option<f64>, Option<f64>) {
    let settings = &model.provenance.settings;
    let tare = settings.get("tare_s").and_then(|v| v.as_f64());
    let same = |input: &str| {
        let a = Path::new(input);
        a == recording
            || matches!(
                (a.canonicalize(), recording.canonicalize()),
                (Ok(x), Ok(y)) if x == y
            )
    };
    let index = model.provenance.input.iter().position(|i| same(i));
    let speeds: Vec<f64> = settings
        .get("belt_speeds_m_per_s")
        .and_then(|v| v.as_array())
        .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
        .unwrap_or_default();
    let belt = match (index, speeds.len()) {
        (Some(_), 1) => Some(speeds[0]),
        (Some(k), n) if n == model.provenance.input.len() => Some(speeds[k]),
        _ => None,
    };
    (index.and(tare), belt)
}

struct Rendered {
    id: String,
    svg: String,
    png: Vec<u8>,
}

fn render(fig: &Figure, size: (u32, u32)) -> Result<Rendered, AppError> {
    let err = |e: plot::PlotError| spec_error(&format!("figure {}", fig.id), e.to_string());
    Ok(Rendered {
        id: fig.id.clone(),
        svg: plot::svg(fig, size).map_err(err)?,
        png: plot::png(fig, size).map_err(err)?,
    })
}

fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), AppError> {
    write_atomically(path, |mut f| {
        use std::io::Write;
        f.write_all(bytes).map_err(|e| e.to_string())
    })?;
    Ok(())
}

fn overlay_table(c: &Comparison) -> Table {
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

/// `compare --model M --recording R --rig rig.toml --out-dir DIR`: simulate
/// the fitted law on the rig from the measured initial state, compare, and
/// write `metrics.json`, `overlay.csv`, every figure as SVG and PNG, and
/// `report.html`. Everything is computed before the first file is written,
/// and each file is written to a temporary name and renamed.
///
/// # Errors
/// [`AppError`] naming the file, setting or stage at fault.
pub fn compare(
    model_path: &Path,
    recording: &Path,
    rig_path: &Path,
    out_dir: &Path,
    request: &CompareRequest,
    progress: Option<crate::acquire::Progress>,
) -> Result<CompareReport, AppError> {
    let model = ModelFile::read(model_path)
        .map_err(|e| spec_error(&model_path.display().to_string(), e))?;
    let (law, mut warnings) = model
        .law_or_mirror()
        .map_err(|e| spec_error(&model_path.display().to_string(), e))?;
    let (rig_file, rig) = load_rig(rig_path)?;
    let (tare, belt) = identification_defaults(&model, recording);
    let mut settings = request.identify.clone();
    if settings.tare_s.is_none() {
        settings.tare_s = tare;
    }
    if settings.belt_speeds_m_per_s.is_empty() {
        settings.belt_speeds_m_per_s.extend(belt);
    }
    let rig = rig_for(&rig, &settings, 0, 1)?;
    let states = ingest_states(recording, &rig_file, &rig, &settings, progress)?;
    let chain = chain_settings(&rig_file, &settings);
    let comparison = compare_motion(&states, &rig, &law, &chain, &request.compare)
        .map_err(|e| spec_error(&recording.display().to_string(), e.to_string()))?;

    if !warnings.is_empty() {
        // Did the simulation slip in the mirrored direction?
        let mirrored_positive = !model.branches.contains_key("positive");
        let belt = rig.belt_speed_m_per_s;
        let used = comparison
            .simulated
            .v
            .iter()
            .zip(&comparison.simulated.stick)
            .filter(|(&v, &stick)| !stick && ((belt - v > 0.0) == mirrored_positive))
            .count();
        warnings.push(format!(
            "{used} simulated samples slip in the direction of the mirrored branch"
        ));
    }
    let g = guard(&rig_file, &settings, 1.0 / states.dt_s);
    let normalise = model.quantity == "coefficient";
    let signed = |(speed, force): (Vec<f64>, Vec<f64>), sign: f64| {
        (speed.into_iter().map(|v| sign * v).collect(), force)
    };
    let points = Characteristic {
        positive: signed(
            characteristic(&states, Motion::SlipPositive, g, normalise),
            1.0,
        ),
        negative: signed(
            characteristic(&states, Motion::SlipNegative, g, normalise),
            -1.0,
        ),
    };

    // Figures, rendered in memory.
    let captions = |id: &str| -> &'static str {
        match id {
            "fig14_displacement" | "fig14_velocity" | "fig14_acceleration" => {
                "As the seed's Fig. 14: the conditioned measurement (zero-phase elliptic filter, central differences), the first five stick-slip periods."
            }
            "fig14_angle_displacement" => "As Fig. 14, the angle body's leg displacement y = r·φ.",
            "fig15_phase_block" | "fig15_phase_angle" => {
                "As the seed's Fig. 15: measured states (points) and the simulated orbit (line) over the whole window."
            }
            "fig16_characteristic" => {
                "As the seed's Fig. 16: the friction force of every slip sample (away from stick/slip boundaries) against the relative velocity, with both fitted branches."
            }
            "fig17_branch_positive" => {
                "As the seed's Fig. 17: the T+ branch, its measured points and the 95 % confidence band of the fitted curve (delta method)."
            }
            "fig18_branch_negative" => {
                "As the seed's Fig. 18: the T− branch, its measured points and the 95 % confidence band of the fitted curve (delta method)."
            }
            "fig19_resync_displacement" => {
                "The last five stick-slip periods of the window: the free run from the window's start, and the simulation restarted from the measured state at every measured stick onset (one cycle per leg)."
            }
            _ => "As the seed's Fig. 19: the fitted law simulated on the rig, over the measured motion; the first five stick-slip periods.",
        }
    };
    let characteristic_figs = figures::characteristics(&model, &points)
        .map_err(|e| spec_error(&model_path.display().to_string(), e))?;
    let groups: Vec<(&str, Vec<Figure>, (u32, u32))> = vec![
        (
            "Simulated over measured (Fig. 19)",
            figures::overlays(&comparison),
            WIDE,
        ),
        (
            "Measured time histories (Fig. 14)",
            figures::time_histories(&comparison),
            WIDE,
        ),
        (
            "Phase planes (Fig. 15)",
            figures::phase_planes(&comparison),
            SQUARE,
        ),
        (
            "Friction characteristic (Figs. 16–18)",
            characteristic_figs,
            SQUARE,
        ),
    ];
    let mut rendered = Vec::new();
    let mut sections = Vec::new();
    for (heading, figs, size) in &groups {
        let mut page_figs = Vec::new();
        for f in figs {
            let r = render(f, *size)?;
            page_figs.push(PageFigure {
                id: r.id.clone(),
                caption: format!("{} {}", f.title, captions(&f.id)),
                svg: r.svg.clone(),
            });
            rendered.push(r);
        }
        sections.push((heading.to_string(), page_figs));
    }
    let compare_settings = serde_json::json!({
        "compare": request.compare,
        "tare_s": settings.tare_s,
        "belt_speed_m_per_s": rig.belt_speed_m_per_s,
        "guard_samples": g,
    });
    let page = Page {
        title: format!(
            "frictionlab: {} against {}",
            recording.file_name().map_or_else(
                || recording.display().to_string(),
                |n| n.to_string_lossy().into_owned()
            ),
            model_path.display()
        ),
        recording: recording.display().to_string(),
        model_path: model_path.display().to_string(),
        rig_path: rig_path.display().to_string(),
        model: &model,
        comparison: &comparison,
        sections,
        settings: compare_settings.clone(),
        warnings: warnings.clone(),
    };
    let page_html = html::render(&page);
    let metrics_json = serde_json::to_string_pretty(&serde_json::json!({
        "schema": "frictionlab.compare-metrics.v1",
        "recording": recording.display().to_string(),
        "model": model_path.display().to_string(),
        "rig": rig_path.display().to_string(),
        "settings": compare_settings,
        "initial_state": comparison.initial_state,
        "metrics": comparison.metrics,
        "warnings": warnings,
        "definitions": crate::compare::DEFINITIONS
            .iter()
            .map(|(k, v)| (k.to_string(), serde_json::Value::from(*v)))
            .collect::<serde_json::Map<_, _>>(),
    }))
    .map_err(|e| spec_error("metrics", e.to_string()))?;

    // Files, each written atomically; the page last.
    std::fs::create_dir_all(out_dir)
        .map_err(|e| spec_error(&out_dir.display().to_string(), e.to_string()))?;
    let mut files = Vec::new();
    for r in &rendered {
        let svg = out_dir.join(format!("{}.svg", r.id));
        write_bytes(&svg, r.svg.as_bytes())?;
        let png = out_dir.join(format!("{}.png", r.id));
        write_bytes(&png, &r.png)?;
        files.extend([svg, png]);
    }
    let overlay = out_dir.join("overlay.csv");
    overlay_table(&comparison).write(&overlay)?;
    let metrics_path = out_dir.join("metrics.json");
    write_bytes(&metrics_path, metrics_json.as_bytes())?;
    let report = out_dir.join("report.html");
    write_bytes(&report, page_html.as_bytes())?;
    files.extend([overlay, metrics_path, report.clone()]);
    Ok(CompareReport {
        recording: recording.to_path_buf(),
        out_dir: out_dir.to_path_buf(),
        report,
        files,
        metrics: comparison.metrics,
        warnings,
    })
}

/// `recordings/run.toml`: what `run` does with no arguments.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The rig file, relative to the manifest.
    pub rig: PathBuf,
    /// The model's name: `models/NAME.json`.
    pub model: String,
    pub tare_s: Option<f64>,
    pub recording: Vec<ManifestRecording>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestRecording {
    /// The recording, relative to the manifest.
    pub file: PathBuf,
    pub belt_speed_m_per_s: Option<f64>,
}

impl Manifest {
    /// Reads a manifest.
    ///
    /// # Errors
    /// [`AppError`] naming the file and what is wrong.
    pub fn read(path: &Path) -> Result<Manifest, AppError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| spec_error(&origin, format!("cannot read: {e}")))?;
        let m: Manifest =
            toml::from_str(&text).map_err(|e| spec_error(&origin, e.to_string().trim_end()))?;
        if m.recording.is_empty() {
            return Err(spec_error(&origin, "no [[recording]] tables"));
        }
        if m.model.is_empty() || m.model.contains(['/', '\\']) {
            return Err(spec_error(
                &origin,
                format!("model = {:?}: expected a plain file stem", m.model),
            ));
        }
        let given = m
            .recording
            .iter()
            .filter(|r| r.belt_speed_m_per_s.is_some())
            .count();
        if given != 0 && given != m.recording.len() {
            return Err(spec_error(
                &origin,
                "give belt_speed_m_per_s for every recording or for none",
            ));
        }
        Ok(m)
    }
}

/// What `run` did.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    pub model: PathBuf,
    pub index: PathBuf,
    pub reports: Vec<CompareReport>,
}

/// What `run` processes.
#[derive(Debug, Clone)]
pub struct RunPlan {
    pub recordings: Vec<PathBuf>,
    pub rig: PathBuf,
    pub model_out: PathBuf,
    pub out_dir: PathBuf,
    pub settings: IdentifySettings,
}

impl RunPlan {
    /// The plan of a manifest: its recordings and rig (relative to it),
    /// `models/NAME.json` and `out_dir`.
    ///
    /// # Errors
    /// As [`Manifest::read`].
    pub fn from_manifest(
        path: &Path,
        models_dir: &Path,
        out_dir: &Path,
    ) -> Result<RunPlan, AppError> {
        let m = Manifest::read(path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        let settings = IdentifySettings {
            tare_s: m.tare_s,
            belt_speeds_m_per_s: m
                .recording
                .iter()
                .filter_map(|r| r.belt_speed_m_per_s)
                .collect(),
            ..IdentifySettings::default()
        };
        Ok(RunPlan {
            recordings: m.recording.iter().map(|r| base.join(&r.file)).collect(),
            rig: base.join(&m.rig),
            model_out: models_dir.join(format!("{}.json", m.model)),
            out_dir: out_dir.to_path_buf(),
            settings,
        })
    }
}

/// A directory name for a recording's report: its file stem, made unique.
fn report_dir_name(recording: &Path, taken: &[String]) -> String {
    let stem: String = recording
        .file_stem()
        .map_or_else(|| "recording".into(), |s| s.to_string_lossy().into_owned())
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let mut name = stem.clone();
    let mut k = 2;
    while taken.contains(&name) {
        name = format!("{stem}_{k}");
        k += 1;
    }
    name
}

fn index_html(plan: &RunPlan, reports: &[(String, CompareReport)]) -> String {
    use std::fmt::Write as _;
    let e = html::escape;
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>frictionlab run</title>\n<style>body{{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;max-width:1000px;margin:2em auto;padding:0 1em}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:.25em .6em;text-align:right}}td.l,th.l{{text-align:left}}</style>\n</head>\n<body>\n<h1>frictionlab run</h1>\n<p>One friction model, <code>{}</code>, identified from {} recording(s) of the rig <code>{}</code>, then simulated on the rig and compared with each recording.</p>\n<table id=\"runs\"><tr><th class=\"l\">recording</th><th>period measured (s)</th><th>period simulated (s)</th><th>displacement NRMSE, free run</th><th>resynchronised</th><th>free-run horizon (s)</th><th>stick fraction measured</th><th>simulated</th></tr>",
        e(&plan.model_out.display().to_string()),
        reports.len(),
        e(&plan.rig.display().to_string())
    );
    let num = |v: Option<f64>| v.map_or("—".into(), |v| format!("{v:.5}"));
    let pct = |v: f64| {
        if v.is_finite() {
            format!("{:.2} %", 100.0 * v)
        } else {
            "—".into()
        }
    };
    for (dir, r) in reports {
        let m = &r.metrics;
        let _ = write!(
            out,
            "<tr><td class=\"l\"><a href=\"{}/report.html\">{}</a></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            e(dir),
            e(&r.recording.display().to_string()),
            num(m.period_s.measured),
            num(m.period_s.simulated),
            pct(m.displacement.nrmse),
            pct(m.displacement_resync.nrmse),
            m.free_run_horizon_s.map_or("whole window".into(), |h| format!("{h:.3}")),
            num(m.stick_fraction.measured),
            num(m.stick_fraction.simulated),
        );
    }
    out.push_str("</table>\n</body>\n</html>\n");
    out
}

/// `run`: identify one model from all recordings, then compare and report
/// each; writes the model, `OUT/NAME/…` per recording and `OUT/index.html`.
///
/// # Errors
/// [`AppError`] from the first stage that fails; files of earlier stages
/// stay (each is complete).
pub fn run(
    plan: &RunPlan,
    mut say: impl FnMut(&str),
    mut progress: impl FnMut(&Path) -> Option<Box<dyn FnMut(u64)>>,
) -> Result<RunReport, AppError> {
    if plan.recordings.is_empty() {
        return Err(spec_error("run", "no recordings"));
    }
    say(&format!(
        "identifying {} from {} recording(s)",
        plan.model_out.display(),
        plan.recordings.len()
    ));
    identify(
        &plan.recordings,
        &plan.rig,
        &plan.settings,
        &plan.model_out,
        &mut progress,
    )?;
    let (_, rig) = load_rig(&plan.rig)?;
    let mut reports: Vec<(String, CompareReport)> = Vec::new();
    for (k, recording) in plan.recordings.iter().enumerate() {
        let taken: Vec<String> = reports.iter().map(|(d, _)| d.clone()).collect();
        let dir = report_dir_name(recording, &taken);
        say(&format!(
            "comparing {} → {}",
            recording.display(),
            plan.out_dir.join(&dir).display()
        ));
        let belt = rig_for(&rig, &plan.settings, k, plan.recordings.len())?.belt_speed_m_per_s;
        let request = CompareRequest {
            identify: IdentifySettings {
                belt_speeds_m_per_s: vec![belt],
                ..plan.settings.clone()
            },
            compare: CompareSettings::default(),
        };
        let mut bar = progress(recording);
        let report = compare(
            &plan.model_out,
            recording,
            &plan.rig,
            &plan.out_dir.join(&dir),
            &request,
            bar.as_mut().map(|b| b.as_mut() as &mut dyn FnMut(u64)),
        )?;
        reports.push((dir, report));
    }
    let index = plan.out_dir.join("index.html");
    write_bytes(&index, index_html(plan, &reports).as_bytes())?;
    Ok(RunReport {
        model: plan.model_out.clone(),
        index,
        reports: reports.into_iter().map(|(_, r)| r).collect(),
    })
}
