//! The tribometer kind at the edges: `ingest` and `identify` for a rig
//! file with `kind = "tribometer"`: the motion and the friction force
//! measured directly, a dynamic law identified from them
//! ([`crate::identify::dynamic`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::Observer;
use crate::acquire::calibrate::calibrate_tribometer;
use crate::acquire::ReadOptions;
use crate::error::{Error, Result};
use crate::identify::dynamic::{
    identify as identify_law, DynamicIdentified, DynamicSettings, DynamicSummary,
};
use crate::identify::fit::BranchFit;
use crate::identify::model_file::{
    FitSummary, FittedBranch, Provenance, Quantity, RecordingFit, StderrKind,
};
use crate::identify::FrictionModel;
use crate::model::rig::RigFileKind;
use crate::model::tribometer_rig::TribometerRigFile;
use crate::table::{Column, Table};
use crate::util::sha256::file_sha256;

/// What identifying a tribometer recording needs besides the files.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TribometerRequest {
    pub settings: DynamicSettings,
    /// Fit the coefficient F/N (the normal force measured or given).
    pub coefficient: bool,
    /// Zero the position on the mean of the first `tare_s` seconds.
    pub tare_s: Option<f64>,
    pub read: ReadOptions,
}

impl TribometerRequest {
    fn settings_json(&self) -> serde_json::Value {
        let s = &self.settings;
        serde_json::json!({
            "kind": RigFileKind::Tribometer,
            "law": s.law.to_string(),
            "elements": s.elements,
            "positive": s.positive,
            "negative": s.negative,
            "free": s.free,
            "folds": s.folds,
            "normalise": self.coefficient,
            "tare_s": self.tare_s,
        })
    }
}

/// A tribometer recording calibrated and cut to where its contact is
/// loaded.
#[derive(Debug, Clone)]
pub struct Measured {
    pub name: String,
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    pub friction_n: Vec<f64>,
    pub normal_n: Option<Vec<f64>>,
    /// The friction force, or the coefficient F/N: what is fitted.
    pub fitted: Vec<f64>,
    pub quantity: Quantity,
    /// The window's first and last time, s.
    pub window_s: [f64; 2],
    pub warnings: Vec<String>,
}

/// Reads a tribometer's rig file.
///
/// # Errors
/// [`Error::Rig`] naming the file and key at fault.
pub fn load(path: &Path) -> Result<TribometerRigFile> {
    Ok(TribometerRigFile::read(path)?)
}

/// Reads and calibrates one recording, keeping the samples where the
/// contact is loaded (a normal force above half its 90th percentile, from
/// the first such sample to the last) when the normal force is measured.
///
/// # Errors
/// [`Error`] naming the file at fault; a coefficient asked for without a
/// normal force; a normal force that is never positive.
pub fn measure(
    path: &Path,
    (rig_path, file): (&Path, &TribometerRigFile),
    request: &TribometerRequest,
    progress: Option<crate::acquire::Progress>,
) -> Result<Measured> {
    let rec = crate::acquire::read(path, &request.read, progress)?;
    let cal = calibrate_tribometer(&rec, file, request.tare_s, request.read.repair)?;
    let mut warnings: Vec<String> = cal.out_of_range.iter().map(|r| r.to_string()).collect();
    let n = cal.x_m.len();
    let window = match &cal.normal_n {
        Some(normal) => {
            let p90 = crate::identify::dynamic::strokes::percentile(normal, 0.9);
            if p90.is_nan() || p90 <= 0.0 {
                return Err(Error::setting(
                    "channels.normal",
                    rig_path.display(),
                    "a normal force that is positive while the contact is loaded (check the gain's sign)",
                )
                .at(path));
            }
            let loaded = |i: &usize| normal[*i] > 0.5 * p90;
            let first = (0..n).find(loaded).unwrap_or(0);
            let last = (0..n).rev().find(loaded).unwrap_or(n - 1);
            if first > 0 || last + 1 < n {
                warnings.push(format!(
                    "analysed where the contact is loaded (normal force above {:.4} N): samples {} to {} of {n}",
                    0.5 * p90,
                    first + 1,
                    last + 1
                ));
            }
            first..last + 1
        }
        None => 0..n,
    };
    let t: Vec<f64> = window
        .clone()
        .map(|i| cal.t0_s + i as f64 * cal.dt_s)
        .collect();
    let x = cal.x_m[window.clone()].to_vec();
    let friction_n = cal.friction_n[window.clone()].to_vec();
    let normal_n = cal.normal_n.as_ref().map(|v| v[window.clone()].to_vec());
    let (fitted, quantity) = if request.coefficient {
        let normal: Vec<f64> =
            match (&normal_n, file.rig.normal_force_n) {
                (Some(v), _) => v.clone(),
                (None, Some(c)) => vec![c; t.len()],
                (None, None) => return Err(Error::setting(
                    "coefficient",
                    true,
                    "a normal force: a `[channels.normal]` or `rig.normal_force_n` in the rig file",
                )),
            };
        if let Some(i) = normal.iter().position(|v| v.is_nan() || *v <= 0.0) {
            return Err(Error::setting(
                "coefficient",
                true,
                format!(
                    "a positive normal force at every sample analysed; it is {:.4e} N at t = {:.4} s",
                    normal[i], t[i]
                ),
            )
            .at(path));
        }
        (
            friction_n.iter().zip(&normal).map(|(f, n)| f / n).collect(),
            Quantity::Coefficient,
        )
    } else {
        (friction_n.clone(), Quantity::Force)
    };
    let window_s = [
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(0.0),
    ];
    Ok(Measured {
        name: path.display().to_string(),
        t,
        x,
        friction_n,
        normal_n,
        fitted,
        quantity,
        window_s,
        warnings,
    })
}

/// A tribometer model with its recording and identification, in memory.
#[derive(Debug, Clone)]
pub struct TribometerIdentified {
    pub model: FrictionModel,
    pub measured: Measured,
    pub result: DynamicIdentified,
}

/// A static branch for the model file: the fit to the sliding samples, its
/// parameters and errors replaced by the joint fit's where a dynamic law
/// refined them (`positive.tc` …).
pub(crate) fn branch_of(fit: &BranchFit, which: &str, r: &DynamicIdentified) -> FittedBranch {
    let mut b = FittedBranch::of(fit);
    let (Some(law), Some(dynfit)) = (&r.law, &r.fit) else {
        return b;
    };
    let branch = if which == "positive" {
        law.positive
    } else {
        law.negative
    };
    for (name, value) in branch.named_params() {
        b.params.insert(name.to_string(), value);
        if let Some(se) = dynfit.stderr.get(&format!("{which}.{name}")) {
            b.stderr.insert(name.to_string(), *se);
        }
    }
    b.correlation.clear();
    b.warnings.push(
        "the static curve fitted to the sliding samples, then refined with the presliding (`dynamic.fit`): its standard errors are the joint fit's, cluster-robust by stroke".into(),
    );
    b
}

/// What a model file holds of the identification `r`: the law, its
/// choice, the presliding, the NRMSE over the moving samples, with
/// `warnings` first; `static_curve` where the model's branches are not
/// the law's.
pub(crate) fn summary_of(
    r: &DynamicIdentified,
    window_s: [f64; 2],
    warnings: &[String],
    static_curve: Option<crate::identify::dynamic::StaticCurve>,
) -> DynamicSummary {
    let mut all = warnings.to_vec();
    all.extend(r.warnings.iter().cloned());
    DynamicSummary {
        fit: r.fit.clone(),
        measured_presliding: r.measured,
        simulated_presliding: r.simulated_presliding,
        candidates: r.candidates.clone(),
        reason: r.reason.clone(),
        window_s,
        strokes: r.strokes,
        moving_samples: r.moving_samples,
        sliding_samples: r.sliding_samples,
        static_rmse: r.static_rmse,
        nrmse_moving: r.moving_rmse / r.force_range,
        static_nrmse: r.static_rmse / r.force_range,
        warnings: all,
        static_curve,
    }
}

/// The model of an identification.
fn model_of(
    r: &DynamicIdentified,
    m: &Measured,
    input: &Path,
    rig_path: &Path,
    request: &TribometerRequest,
) -> Result<FrictionModel> {
    let hash = |p: &Path| file_sha256(p).map_err(|e| Error::io(p, "read", e));
    let summary = summary_of(r, m.window_s, &m.warnings, None);
    let (rmse, n) = match &r.fit {
        Some(f) => (f.rmse, f.n),
        None => (r.static_rmse, r.moving_samples),
    };
    let mut fit = FitSummary::new(
        rmse,
        n,
        0,
        vec![RecordingFit {
            input: m.name.clone(),
            weight: 1.0,
            positive_points: r.positive.n,
            negative_points: r.negative.n,
            tare_s: request.tare_s,
            belt_speed_m_per_s: None,
        }],
    );
    fit.stderr_kind = Some(if r.fit.is_some() {
        StderrKind::ClusterRobust
    } else {
        StderrKind::Statistical
    });
    Ok(FrictionModel {
        quantity: m.quantity,
        positive: Some(branch_of(&r.positive, "positive", r)),
        negative: Some(branch_of(&r.negative, "negative", r)),
        fit,
        segments: BTreeMap::new(),
        provenance: Provenance {
            input: vec![input.display().to_string()],
            sha256: vec![hash(input)?],
            rig: rig_path.display().to_string(),
            rig_sha256: hash(rig_path)?,
            settings: request.settings_json(),
            version: format!("frictionlab {}", env!("CARGO_PKG_VERSION")),
            conditioning: Default::default(),
        },
        mass_kg: None,
        offset_n: None,
        driven: None,
        dynamic: Some(summary),
    })
}

/// Reads one tribometer recording and identifies its dynamic law; nothing
/// is written.
///
/// # Errors
/// [`Error`] naming the file, setting or fit at fault; more than one
/// recording (one law per recording).
pub fn identify_files(
    recordings: &[PathBuf],
    rig_path: &Path,
    request: &TribometerRequest,
    observer: &mut dyn Observer,
) -> Result<TribometerIdentified> {
    let [path] = recordings else {
        return Err(Error::setting(
            "recordings",
            recordings.len(),
            "one recording: a tribometer's dynamic law is identified from one recording at a time",
        ));
    };
    let file = load(rig_path)?;
    super::go_on(observer)?;
    let mut bar = observer.reading(path);
    let progress = bar.as_mut().map(|b| b.as_mut() as &mut dyn FnMut(u64));
    let measured = measure(path, (rig_path, &file), request, progress)?;
    observer.stage("identifying the dynamic law (held-out strokes)");
    let result = identify_law(
        &measured.t,
        &measured.x,
        &measured.fitted,
        &request.settings,
    )
    .map_err(|e| Error::from(e).at(path))?;
    let model = model_of(&result, &measured, path, rig_path, request)?;
    for w in measured.warnings.iter().chain(&result.warnings) {
        observer.warning(&format!("{}: {w}", path.display()));
    }
    if let Some(f) = &result.fit {
        for w in &f.warnings {
            observer.warning(&format!("{}: {}: {w}", path.display(), f.law));
        }
    }
    Ok(TribometerIdentified {
        model,
        measured,
        result,
    })
}

/// `identify` on a tribometer: writes the model file.
///
/// # Errors
/// As [`identify_files`], and [`Error::Io`] for the model file.
pub fn identify(
    recordings: &[PathBuf],
    rig_path: &Path,
    request: &TribometerRequest,
    out: &Path,
    observer: &mut dyn Observer,
) -> Result<FrictionModel> {
    let identified = identify_files(recordings, rig_path, request, observer)?;
    super::identify::write_model(out, &identified.model)?;
    Ok(identified.model)
}

/// The measured recording as `ingest` writes it:
/// `t,x,v,friction_n[,normal_n],fitted,direction,stroke,travel_m`, with
/// its strokes `st` (the speed and strokes as the identification cuts
/// them).
pub fn measured_table(m: &Measured, st: &crate::identify::dynamic::Strokes) -> Table {
    let mut table = Table::new()
        .with("t", Column::F64(m.t.clone()))
        .with("x", Column::F64(m.x.clone()))
        .with("v", Column::F64(st.speed.clone()))
        .with("friction_n", Column::F64(m.friction_n.clone()));
    if let Some(n) = &m.normal_n {
        table = table.with("normal_n", Column::F64(n.clone()));
    }
    table
        .with("fitted", Column::F64(m.fitted.clone()))
        .with(
            "direction",
            Column::F64(st.direction.iter().map(|d| f64::from(*d)).collect()),
        )
        .with(
            "stroke",
            Column::F64(st.stroke.iter().map(|s| *s as f64).collect()),
        )
        .with("travel_m", Column::F64(st.travel.clone()))
}

/// What `ingest` wrote for a tribometer recording.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TribometerIngestReport {
    pub recording: PathBuf,
    pub out: PathBuf,
    pub samples: usize,
    pub window_s: [f64; 2],
    pub strokes: usize,
    pub resolution_m: f64,
    pub top_speed_m_per_s: f64,
    pub warnings: Vec<String>,
}

/// `ingest` on a tribometer: the calibrated recording with its strokes.
///
/// # Errors
/// [`Error`] naming the file at fault.
pub fn ingest(
    recording: &Path,
    rig_path: &Path,
    request: &TribometerRequest,
    out: &Path,
    progress: Option<crate::acquire::Progress>,
) -> Result<TribometerIngestReport> {
    super::check_table_path(out)?;
    let file = load(rig_path)?;
    let m = measure(recording, (rig_path, &file), request, progress)?;
    let st = crate::identify::dynamic::strokes::strokes(&m.t, &m.x);
    measured_table(&m, &st).write(out)?;
    Ok(TribometerIngestReport {
        recording: recording.to_path_buf(),
        out: out.to_path_buf(),
        samples: m.t.len(),
        window_s: m.window_s,
        strokes: st.count,
        resolution_m: st.resolution,
        top_speed_m_per_s: st.top_speed,
        warnings: m.warnings,
    })
}

/// What `compare` wrote for a tribometer recording.
pub type TribometerCompareReport =
    super::compare::CompareReport<crate::compare::tribometer::TribometerMetrics>;

/// The report of `model` against the measured recording `m`.
fn build_report(
    model: &FrictionModel,
    model_name: &str,
    rig_name: &str,
    m: &Measured,
    request: &TribometerRequest,
) -> Result<(
    crate::report::Report,
    crate::compare::tribometer::TribometerMetrics,
)> {
    let law = model
        .dynamic_law()
        .map_err(|e| Error::from(e).at(model_name))?;
    let (Some(p), Some(n)) = (&model.positive, &model.negative) else {
        return Err(Error::setting(
            "model",
            model_name,
            "a tribometer's model, with a static curve in both directions",
        ));
    };
    let branch = |b: &FittedBranch| b.branch().map_err(|e| Error::from(e).at(model_name));
    let (positive, negative) = (branch(p)?, branch(n)?);
    if model.quantity != m.quantity {
        return Err(Error::setting(
            "coefficient",
            request.coefficient,
            format!(
                "the model's quantity ({:?}): the comparison fits what the model holds",
                model.quantity
            ),
        ));
    }
    let mut c = crate::compare::tribometer::compare(
        law.as_ref(),
        &positive,
        &negative,
        &m.t,
        &m.x,
        &m.fitted,
    );
    let mut warnings = m.warnings.clone();
    warnings.append(&mut c.warnings);
    c.warnings = warnings;
    let context = crate::report::ReportContext {
        recording: m.name.clone(),
        model: model_name.to_string(),
        rig: rig_name.to_string(),
        settings: request.settings_json(),
        truth: None,
        regime: None,
    };
    let report = crate::report::tribometer::build(model, &c, &context)?;
    Ok((report, c.metrics))
}

/// `compare` on a tribometer in memory: the report of `model` against one
/// recording; nothing is written.
///
/// # Errors
/// [`Error`] naming the file, setting or stage at fault.
pub fn compare_model(
    model: &FrictionModel,
    model_name: &str,
    recording: &Path,
    rig_path: &Path,
    request: &TribometerRequest,
    progress: Option<crate::acquire::Progress>,
) -> Result<(
    crate::report::Report,
    crate::compare::tribometer::TribometerMetrics,
)> {
    let file = load(rig_path)?;
    let mut request = request.clone();
    request.coefficient = model.quantity == Quantity::Coefficient;
    if request.tare_s.is_none() {
        request.tare_s = model.setup_of(recording).and_then(|(t, _)| t);
    }
    let m = measure(recording, (rig_path, &file), &request, progress)?;
    build_report(
        model,
        model_name,
        &rig_path.display().to_string(),
        &m,
        &request,
    )
}

/// `compare` on a tribometer: the report folder.
///
/// # Errors
/// As [`compare_model`]; nothing is written then.
pub fn compare(
    model_path: &Path,
    recording: &Path,
    rig_path: &Path,
    out_dir: &Path,
    request: &TribometerRequest,
    progress: Option<crate::acquire::Progress>,
) -> Result<TribometerCompareReport> {
    super::compare::written(model_path, recording, out_dir, |model, name| {
        compare_model(model, name, recording, rig_path, request, progress)
    })
}

/// What `run` wrote for a tribometer.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TribometerRunReport {
    pub model: PathBuf,
    pub report: TribometerCompareReport,
}

/// `run` on a tribometer: identify the law from the one recording, then
/// report it; the report written whole, then the model.
///
/// # Errors
/// [`Error`] from the first stage that fails; nothing is written then.
pub fn run(
    recordings: &[PathBuf],
    rig_path: &Path,
    model_out: &Path,
    out_dir: &Path,
    request: &TribometerRequest,
    observer: &mut dyn Observer,
) -> Result<TribometerRunReport> {
    super::go_on(observer)?;
    observer.stage(&format!(
        "identifying {} from {} (tribometer)",
        model_out.display(),
        recordings
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    ));
    let identified = identify_files(recordings, rig_path, request, observer)?;
    super::go_on(observer)?;
    observer.stage(&format!("reporting → {}", out_dir.display()));
    let (report, metrics) = build_report(
        &identified.model,
        &model_out.display().to_string(),
        &rig_path.display().to_string(),
        &identified.measured,
        request,
    )?;
    // The report folder and the model together: the model is written
    // last inside the staged folder's fill, and removed if the folder
    // cannot be moved into place.
    let model_written = std::cell::Cell::new(false);
    let files = super::compare::write_report_dir(out_dir, "report.html", |tmp| {
        let files = super::compare::write_staged(&report, tmp, Path::new(""), out_dir)?;
        super::identify::write_model(model_out, &identified.model)?;
        model_written.set(true);
        Ok(files)
    })
    .inspect_err(|_| {
        if model_written.get() {
            let _ = std::fs::remove_file(model_out);
        }
    })?;
    Ok(TribometerRunReport {
        model: model_out.to_path_buf(),
        report: TribometerCompareReport::of(
            recordings[0].clone(),
            out_dir.to_path_buf(),
            files,
            report,
            metrics,
        ),
    })
}

/// What `slider` wrote: a model's dynamic law on a spring–slider.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SliderReport {
    pub out: PathBuf,
    pub samples: usize,
    pub duration_s: f64,
    pub steps_accepted: usize,
    pub steps_rejected: usize,
    pub friction_min_n: f64,
    pub friction_max_n: f64,
}

impl std::fmt::Display for SliderReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "wrote {} ({} samples over {} s; {} steps, {} rejected; friction {:.4} to {:.4} N)",
            self.out.display(),
            self.samples,
            self.duration_s,
            self.steps_accepted,
            self.steps_rejected,
            self.friction_min_n,
            self.friction_max_n
        )
    }
}

/// The dynamic law of the model at `model_path` on a spring–slider driven
/// through `protocol`, written as a table (`t_s`, `load_point_m`,
/// `slip_m`, `v_m_per_s`, `friction_n`, `z_m`) to `out`.
///
/// # Errors
/// [`Error`] for a model without a dynamic law (or of the coefficient F/N:
/// the slider's forces are newtons), bad settings, an integration that
/// fails; nothing is written then.
pub fn simulate_slider(
    model_path: &Path,
    slider: &crate::simulate::dynamic::SpringSlider,
    protocol: &crate::simulate::rsf::Protocol,
    dt_out_s: f64,
    rtol: f64,
    out: &Path,
) -> Result<SliderReport> {
    super::check_table_path(out)?;
    let model = FrictionModel::read(model_path)?;
    if model.quantity != Quantity::Force {
        return Err(Error::setting(
            "model",
            model_path.display(),
            "a model of the force (N): a coefficient model needs the normal force to act on a slider",
        ));
    }
    let law = model
        .dynamic_law()
        .map_err(|e| Error::from(e).at(model_path))?
        .ok_or_else(|| {
            Error::setting(
                "model",
                model_path.display(),
                "a model with a dynamic law (identified from a tribometer with --law)",
            )
        })?;
    let run = crate::simulate::dynamic::run(&law, slider, protocol, dt_out_s, rtol)?;
    let (lo, hi) = run
        .friction_n
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let report = SliderReport {
        out: out.to_path_buf(),
        samples: run.t_s.len(),
        duration_s: protocol.duration_s(),
        steps_accepted: run.work.accepted,
        steps_rejected: run.work.rejected,
        friction_min_n: lo,
        friction_max_n: hi,
    };
    run.into_table().write(out)?;
    Ok(report)
}
