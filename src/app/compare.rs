//! `frictionlab compare` (one recording against a fitted model, with its
//! report) and `frictionlab run` (identify, compare and report in one go,
//! every recording read and conditioned once).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::identify::{identify_files, ingest_file, write_identified, IdentifyRequest};
use super::{load_rig, write_bytes, Observer};
use crate::compare::{compare as compare_motion, CompareError, CompareSettings, Metrics};
use crate::error::{read_text, Error, Result};
use crate::identify::chain::States;
use crate::identify::{FrictionModel, RecordingSetup};
use crate::report::html;
use crate::report::{Report, ReportContext};

/// What `compare` needs besides the files.
#[derive(Debug, Clone, Default)]
pub struct CompareRequest {
    /// Take sensor offsets from the first SECONDS (default: as the model's
    /// identification did for this recording).
    pub tare_s: Option<f64>,
    /// The recording's belt speed, m/s (default: as the model's
    /// identification had it, else the rig file's).
    pub belt_speed_m_per_s: Option<f64>,
    pub read: crate::acquire::ReadOptions,
    pub compare: CompareSettings,
}

/// What `compare` wrote (a belt rig's metrics, or a driven rig's).
#[derive(Debug, Clone, Serialize)]
pub struct CompareReport<M = Metrics> {
    pub recording: PathBuf,
    pub out_dir: PathBuf,
    pub report: PathBuf,
    pub files: Vec<PathBuf>,
    /// `pass`, `warn` or `fail` (the report's verdict).
    pub verdict: serde_json::Value,
    pub metrics: M,
    pub warnings: Vec<String>,
}

impl<M> CompareReport<M> {
    /// What a report written into `out_dir` (as `files`) says.
    pub(crate) fn of(
        recording: PathBuf,
        out_dir: PathBuf,
        files: Vec<PathBuf>,
        report: Report,
        metrics: M,
    ) -> CompareReport<M> {
        CompareReport {
            recording,
            report: out_dir.join("report.html"),
            out_dir,
            files,
            verdict: report.metrics["verdict"].clone(),
            metrics,
            warnings: report.warnings,
        }
    }
}

/// The recording's regime and why, with its sliding friction when it
/// slides, as the report's first line says it.
fn regime_line(states: &States, setup: &RecordingSetup) -> String {
    let a = crate::identify::assess_recording(states, setup);
    let sliding = a.sliding.map_or_else(String::new, |s| {
        format!(
            "; sliding friction {:.5}{} N at {:.4e} m/s",
            s.force_n.value,
            super::print::plus_minus(s.force_n.stderr),
            s.speed_m_per_s
        )
    });
    format!("{}: {}{sliding}", a.regime, a.evidence.reason)
}

/// A comparison of one conditioned recording, compared and reported in
/// memory.
fn report_of(
    model: &FrictionModel,
    model_name: &str,
    rig_name: &str,
    states: &States,
    setup: &RecordingSetup,
    settings: &CompareSettings,
    caveats: Vec<String>,
) -> Result<(Report, Metrics)> {
    // The law and its simulation are the model's; the window and the
    // settings the recording's.
    let comparison =
        compare_motion(model, states, &setup.rig, &setup.chain, settings).map_err(|e| match e {
            CompareError::Invalid { .. } => Error::from(e).at(&setup.name),
            _ => Error::from(e).at(model_name),
        })?;
    let mut comparison = comparison;
    comparison.warnings.splice(0..0, caveats);
    let guard = setup.chain.guard_samples(1.0 / states.dt_s);
    let context = ReportContext {
        recording: setup.name.clone(),
        model: model_name.to_string(),
        rig: rig_name.to_string(),
        settings: serde_json::json!({
            "compare": settings,
            "tare_s": setup.tare_s,
            "belt_speed_m_per_s": setup.rig.belt_speed_m_per_s,
            "guard_samples": guard,
        }),
        truth: truth_law(Path::new(&setup.name)),
        regime: Some(regime_line(states, setup)),
    };
    let report = Report::build(model, states, &comparison, guard, &context)?;
    Ok((report, comparison.metrics))
}

/// The friction law of the recording's truth file (`RECORDING.truth.json`,
/// written beside a twin's recording), if it has one that reads.
fn truth_law(recording: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(super::acquire::truth_path(recording)).ok()?;
    let truth: serde_json::Value = serde_json::from_str(&text).ok()?;
    truth.get("law").filter(|l| l.is_object()).cloned()
}

/// `compare --model M --recording R --rig rig.toml --out-dir DIR`: simulate
/// the fitted law on the rig from the measured initial state, compare, and
/// write `metrics.json`, `overlay.csv`, every figure as SVG and PNG, and
/// `report.html`. Everything is computed before the first file is written,
/// and each file is written to a temporary name and renamed.
///
/// # Errors
/// [`Error`] naming the file, setting or stage at fault.
pub fn compare(
    model_path: &Path,
    recording: &Path,
    rig_path: &Path,
    out_dir: &Path,
    request: &CompareRequest,
    progress: Option<crate::acquire::Progress>,
) -> Result<CompareReport> {
    written(model_path, recording, out_dir, |model, name| {
        compare_model(model, name, recording, rig_path, request, progress)
    })
}

/// The steps `compare` takes for either kind of rig: read the model at
/// `model_path`, `build` its report against `recording` (the model and
/// the name to call it by), and write the report into `out_dir`.
pub(crate) fn written<M>(
    model_path: &Path,
    recording: &Path,
    out_dir: &Path,
    build: impl FnOnce(&FrictionModel, &str) -> Result<(Report, M)>,
) -> Result<CompareReport<M>> {
    let model = FrictionModel::read(model_path)?;
    let (report, metrics) = build(&model, &model_path.display().to_string())?;
    let files = write_report(&report, out_dir)?;
    Ok(CompareReport::of(
        recording.to_path_buf(),
        out_dir.to_path_buf(),
        files,
        report,
        metrics,
    ))
}

/// `compare` in memory: the report (figures, overlay, metrics, page) of
/// `model` (called `model_name` in messages and on the page) against one
/// recording; nothing is written.
///
/// # Errors
/// [`Error`] naming the file, setting or stage at fault.
pub fn compare_model(
    model: &FrictionModel,
    model_name: &str,
    recording: &Path,
    rig_path: &Path,
    request: &CompareRequest,
    progress: Option<crate::acquire::Progress>,
) -> Result<(Report, Metrics)> {
    // Refuse a model that cannot be simulated before reading the recording.
    model
        .law_or_mirror()
        .map_err(|e| Error::from(e).at(model_name))?;
    let (rig_file, rig) = load_rig(rig_path)?;
    let (tare, belt) = model.setup_of(recording).unwrap_or((None, None));
    let identify = IdentifyRequest {
        tare_s: request.tare_s.or(tare),
        belt_speeds_m_per_s: request.belt_speed_m_per_s.or(belt).into_iter().collect(),
        read: request.read.clone(),
        ..IdentifyRequest::default()
    };
    let setup = identify.setup(&recording.display().to_string(), &rig_file, &rig, 0, 1)?;
    let states = ingest_file(
        recording,
        (rig_path, &rig_file),
        &setup,
        &identify.read,
        progress,
    )?;
    report_of(
        model,
        model_name,
        &rig_path.display().to_string(),
        &states,
        &setup,
        &request.compare,
        input_changed(model, recording)?.into_iter().collect(),
    )
}

/// Writes one report as the folder `out_dir` (whole, or not at all; an
/// existing folder is replaced only if it holds an earlier report) and
/// returns the files written.
///
/// # Errors
/// As [`Report::write`], and [`Error::Io`] for the folder.
pub fn write_report(report: &Report, out_dir: &Path) -> Result<Vec<PathBuf>> {
    write_report_dir(out_dir, "report.html", |tmp| {
        write_staged(report, tmp, Path::new(""), out_dir)
    })
}

/// A warning when `recording` is one of the model's inputs (by name or as
/// the same file) but its contents are not those the model recorded.
fn input_changed(model: &FrictionModel, recording: &Path) -> Result<Option<String>> {
    let Some(i) = model.input_index(recording) else {
        return Ok(None);
    };
    let Some(recorded) = model.provenance.sha256.get(i) else {
        return Ok(None);
    };
    let now =
        crate::util::sha256::file_sha256(recording).map_err(|e| Error::io(recording, "read", e))?;
    Ok((!now.eq_ignore_ascii_case(recorded)).then(|| {
        format!(
            "{} is not the recording the model was identified from: its SHA-256 is {now}, the \
             model's provenance records {recorded} for it; the comparison is of another (or a \
             changed) recording, and the tare and belt speed taken from the model may not apply",
            recording.display()
        )
    }))
}

/// Writes `report` into `tmp/dir` (a folder [`write_report_dir`] is
/// filling) and names its files where they will be once `tmp` is moved to
/// `out_dir`.
///
/// # Errors
/// As [`Report::write`].
pub(crate) fn write_staged(
    report: &Report,
    tmp: &Path,
    dir: &Path,
    out_dir: &Path,
) -> Result<Vec<PathBuf>> {
    Ok(report
        .write(&tmp.join(dir))?
        .iter()
        .map(|f| out_dir.join(f.strip_prefix(tmp).unwrap_or(f)))
        .collect())
}

/// Writes a report folder whole ([`crate::util::staged::write_dir`]): an
/// existing `out_dir` is replaced only if it is empty or holds `marker`
/// (an earlier report of the same kind).
pub(crate) fn write_report_dir<T>(
    out_dir: &Path,
    marker: &str,
    fill: impl FnOnce(&Path) -> Result<T>,
) -> Result<T> {
    crate::util::staged::write_dir(
        out_dir,
        |d| d.join(marker).is_file(),
        |p, action, e| Error::io(p, action, e),
        fill,
    )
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
    /// [`Error`] naming the file and what is wrong.
    pub fn read(path: &Path) -> Result<Manifest> {
        let syntax = |message: String| Error::Syntax {
            path: path.to_path_buf(),
            message,
        };
        let text = read_text(path)?;
        let m: Manifest =
            toml::from_str(&text).map_err(|e| syntax(e.to_string().trim_end().to_string()))?;
        if m.recording.is_empty() {
            return Err(syntax("no [[recording]] tables".into()));
        }
        if m.model.is_empty() || m.model.contains(['/', '\\']) {
            return Err(syntax(format!(
                "model = {:?}: expected a plain file stem",
                m.model
            )));
        }
        let given = m
            .recording
            .iter()
            .filter(|r| r.belt_speed_m_per_s.is_some())
            .count();
        if given != 0 && given != m.recording.len() {
            return Err(syntax(
                "give belt_speed_m_per_s for every recording or for none".into(),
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
    pub request: IdentifyRequest,
}

impl RunPlan {
    /// The plan of `run`: `recordings` of the rig file `rig` (default:
    /// `rig.toml` beside the first recording) into `model.json` in
    /// `models_dir`, or, with no recordings, the manifest's.
    ///
    /// # Errors
    /// As [`RunPlan::from_manifest`].
    pub fn of(
        recordings: &[PathBuf],
        rig: Option<&Path>,
        (manifest, models_dir, out_dir): (&Path, &Path, &Path),
        tare_s: Option<f64>,
        belt_speeds_m_per_s: &[f64],
    ) -> Result<RunPlan> {
        let Some(first) = recordings.first() else {
            return RunPlan::from_manifest(manifest, models_dir, out_dir);
        };
        super::recordings_exist(recordings)?;
        let rig = match rig {
            Some(r) => r.to_path_buf(),
            None => first.parent().unwrap_or(Path::new(".")).join("rig.toml"),
        };
        Ok(RunPlan {
            recordings: recordings.to_vec(),
            rig,
            model_out: models_dir.join("model.json"),
            out_dir: out_dir.to_path_buf(),
            request: IdentifyRequest {
                tare_s,
                belt_speeds_m_per_s: belt_speeds_m_per_s.to_vec(),
                ..IdentifyRequest::default()
            },
        })
    }

    /// The plan of a manifest: its recordings and rig (relative to it),
    /// `models/NAME.json` and `out_dir`.
    ///
    /// # Errors
    /// As [`Manifest::read`].
    pub fn from_manifest(path: &Path, models_dir: &Path, out_dir: &Path) -> Result<RunPlan> {
        let m = Manifest::read(path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        let request = IdentifyRequest {
            tare_s: m.tare_s,
            belt_speeds_m_per_s: m
                .recording
                .iter()
                .filter_map(|r| r.belt_speed_m_per_s)
                .collect(),
            ..IdentifyRequest::default()
        };
        let recordings: Vec<PathBuf> = m.recording.iter().map(|r| base.join(&r.file)).collect();
        super::recordings_exist(&recordings).map_err(|e| e.at(path))?;
        Ok(RunPlan {
            recordings,
            rig: base.join(&m.rig),
            model_out: models_dir.join(format!("{}.json", m.model)),
            out_dir: out_dir.to_path_buf(),
            request,
        })
    }
}

/// Whether a report's warning is the model's own (the same on every
/// report of a run), not its recording's.
fn is_model_warning(w: &str) -> bool {
    w.starts_with("model, ")
}

/// A directory name for a recording's report: its file stem, made unique.
pub(crate) fn report_dir_name(recording: &Path, taken: &[String]) -> String {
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

/// The friction map's size on the index page, pixels.
const MAP_SIZE: (u32, u32) = (900, 500);

/// The index's rows of recordings without a comparison (the model has no
/// branch to simulate), and the friction map when the model has steady
/// points.
fn steady_sections(model: &FrictionModel, map_svg: Option<&str>) -> String {
    use std::fmt::Write as _;
    let e = html::escape;
    let mut out = String::new();
    if model.positive.is_none() && model.negative.is_none() {
        out.push_str("<h2 id=\"not-compared\">Recordings without a comparison</h2><p>The model has no branch to simulate: the recordings slide without sticking, at too few speeds for a friction map (four at least in a direction).</p><table id=\"regimes\"><tr><th class=\"l\">recording</th><th class=\"l\">regime</th><th>sliding friction</th><th>speed (m/s)</th><th class=\"l\">why</th></tr>");
        for (name, seg) in &model.segments {
            let friction = seg.sliding_friction_n.map_or("—".into(), |f| {
                format!("{:.5}{}", f.value, super::print::plus_minus(f.stderr))
            });
            let _ = write!(
                out,
                "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{friction}</td><td>{}</td><td class=\"l\">{}</td></tr>",
                e(name),
                seg.regime.map_or("—".into(), |r| r.to_string()),
                seg.sliding_speed_m_per_s.map_or("—".into(), |v| format!("{v:.4e}")),
                e(seg.regime_evidence.as_ref().map_or("", |r| r.reason.as_str())),
            );
        }
        out.push_str("</table>\n");
        for n in &model.fit.notes {
            let _ = write!(out, "<p class=\"note\">{}</p>", e(n));
        }
    }
    if let Some(svg) = map_svg {
        let _ = writeln!(
            out,
            "<h2 id=\"friction-map\">Friction map</h2><p>{} steady point(s): the friction at each sliding speed (the force balance's mean, its error by block averaging), and the branches fitted to them where there are enough speeds (<a href=\"friction_map.svg\">SVG</a>, <a href=\"friction_map.png\">PNG</a>).</p><figure id=\"friction_map\">{svg}</figure>",
            model.fit.steady_points.len()
        );
    }
    out
}

fn index_html(
    plan: &RunPlan,
    reports: &[(String, CompareReport)],
    model: &FrictionModel,
    map_svg: Option<&str>,
) -> String {
    use std::fmt::Write as _;
    let e = html::escape;
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>frictionlab run</title>\n<style>{}{}img{{display:block}}body{{max-width:1400px}}</style>\n</head>\n<body>\n<h1>frictionlab run</h1>\n<p>One friction model, <code>{}</code>, identified from {} recording(s) of the rig <code>{}</code>, then simulated on the rig and compared with each recording. Each report opens with its verdict and the thresholds behind it.</p>\n<table id=\"runs\"><tr><th class=\"l\">recording</th><th>verdict</th><th>displacement error, resynchronised at each stick (NRMSE)</th><th>displacement error, free run (NRMSE)</th><th>dominant period, measured / simulated (s)</th><th>stick fraction, measured / simulated</th><th>simulated over measured</th></tr>",
        html::STYLE,
        crate::report::verdict::STYLE,
        e(&plan.model_out.display().to_string()),
        reports.len(),
        e(&plan.rig.display().to_string())
    );
    // The model's own warnings once, above the table; each row its own.
    let is_model = |w: &&String| is_model_warning(w);
    let model_warnings: Vec<&String> = reports
        .first()
        .map(|(_, r)| r.warnings.iter().filter(is_model).collect())
        .unwrap_or_default();
    let table_at = out.find("<table id=\"runs\">").unwrap_or(out.len());
    if !model_warnings.is_empty() {
        let list: String = model_warnings
            .iter()
            .map(|w| format!("<li>{}</li>", e(w)))
            .collect();
        out.insert_str(
            table_at,
            &format!("<h2>Warnings about the model</h2><ul id=\"warnings\">{list}</ul>\n"),
        );
    }
    let num = |v: Option<f64>| v.map_or("—".into(), |v| format!("{v:.4}"));
    let pct = |v: f64| {
        if v.is_finite() {
            format!("{:.2} %", 100.0 * v)
        } else {
            "—".into()
        }
    };
    for (dir, r) in reports {
        let m = &r.metrics;
        let verdict = r.verdict.as_str().unwrap_or("—");
        let own: Vec<&String> = r.warnings.iter().filter(|w| !is_model(w)).collect();
        // The recording's warnings in a full-width row under its numbers:
        // as a column of their own they widened the table past the window.
        let warnings = if own.is_empty() {
            String::new()
        } else {
            format!(
                "<tr class=\"{verdict}\"><td class=\"l\" colspan=\"7\">Warnings of {}:<ul id=\"warnings\">{}</ul></td></tr>",
                e(&r.recording.display().to_string()),
                own.iter()
                    .map(|w| format!("<li>{}</li>", e(w)))
                    .collect::<String>()
            )
        };
        let _ = write!(
            out,
            "<tr class=\"{verdict}\"><td class=\"l\"><a href=\"{0}/report.html\">{1}</a></td><td>{verdict}</td><td>{2}</td><td>{3}</td><td>{4} / {5}</td><td>{6} / {7}</td><td><a href=\"{0}/report.html\"><img src=\"{0}/fig19_displacement.png\" width=\"240\" alt=\"{1}: simulated over measured displacement\"></a></td></tr>{warnings}",
            e(dir),
            e(&r.recording.display().to_string()),
            pct(m.displacement_resync.nrmse),
            pct(m.displacement.nrmse),
            num(m.period_s.measured),
            num(m.period_s.simulated),
            num(m.stick_fraction.measured),
            num(m.stick_fraction.simulated),
        );
    }
    out.push_str("</table>\n");
    out.push_str(&steady_sections(model, map_svg));
    out.push_str("</body>\n</html>\n");
    out
}

/// `run`: identify one model from all recordings, then compare and report
/// each. Every recording is read and conditioned once; the model is
/// compared in memory. Writes each report into `OUT/NAME/`, then
/// `OUT/index.html`, then the model.
///
/// # Errors
/// [`Error`] from the first stage that fails; nothing is written when a
/// stage before the writing fails.
pub fn run(plan: &RunPlan, observer: &mut dyn Observer) -> Result<RunReport> {
    if plan.recordings.is_empty() {
        return Err(crate::identify::IdentifyError::NoRecordings.into());
    }
    super::go_on(observer)?;
    observer.stage(&format!(
        "identifying {} from {} recording(s)",
        plan.model_out.display(),
        plan.recordings.len()
    ));
    let identified = identify_files(&plan.recordings, &plan.rig, &plan.request, observer)?;
    let model_name = plan.model_out.display().to_string();
    let rig_name = plan.rig.display().to_string();
    let mut built = Vec::new();
    let mut taken: Vec<String> = Vec::new();
    // A model without branches (recordings that slide, at too few speeds
    // for a map) has nothing to simulate: the index gives each recording's
    // regime and sliding friction instead of a comparison.
    let simulable = identified.model.positive.is_some() || identified.model.negative.is_some();
    for (states, setup) in identified.recordings.iter().filter(|_| simulable) {
        let recording = PathBuf::from(&setup.name);
        let dir = report_dir_name(&recording, &taken);
        taken.push(dir.clone());
        super::go_on(observer)?;
        observer.stage(&format!(
            "comparing {} → {}",
            recording.display(),
            plan.out_dir.join(&dir).display()
        ));
        let (report, metrics) = report_of(
            &identified.model,
            &model_name,
            &rig_name,
            states,
            setup,
            &CompareSettings::default(),
            Vec::new(),
        )?;
        // The model's own warnings once (every report repeats them), each
        // recording's under its name.
        for w in &report.warnings {
            if !is_model_warning(w) {
                observer.warning(&format!("{}: {w}", recording.display()));
            } else if built.is_empty() {
                observer.warning(w);
            }
        }
        built.push((recording, dir, report, metrics));
    }
    // The reports are written whole into a temporary folder beside the
    // output folder; the model is written once they are complete, and the
    // folder is put in place last (the model removed again if that fails).
    let model_written = std::cell::Cell::new(false);
    let reports = write_report_dir(&plan.out_dir, "index.html", |tmp| {
        let mut reports = Vec::new();
        for (recording, dir, report, metrics) in built {
            let files = write_staged(&report, tmp, Path::new(&dir), &plan.out_dir)?;
            let out_dir = plan.out_dir.join(&dir);
            reports.push((
                dir,
                CompareReport::of(recording, out_dir, files, report, metrics),
            ));
        }
        let map = crate::report::figures::friction_map(&identified.model)
            .map_err(crate::report::ReportError::from)?;
        let map = map
            .map(|fig| crate::report::Rendered::of(&fig, MAP_SIZE))
            .transpose()?;
        if let Some(r) = &map {
            r.write(tmp)?;
        }
        let map_svg = map.as_ref().map(|r| r.svg.as_str());
        write_bytes(
            &tmp.join("index.html"),
            index_html(plan, &reports, &identified.model, map_svg).as_bytes(),
        )?;
        write_identified(&plan.model_out, &identified, &plan.request.options)?;
        model_written.set(true);
        Ok(reports)
    })
    .inspect_err(|_| {
        if model_written.get() {
            let _ = std::fs::remove_file(&plan.model_out);
            let _ = std::fs::remove_file(crate::app::identify::events_path(&plan.model_out));
        }
    })?;
    let index = plan.out_dir.join("index.html");
    Ok(RunReport {
        model: plan.model_out.clone(),
        index,
        reports: reports.into_iter().map(|(_, r)| r).collect(),
    })
}
