//! The driven rig kind at the edges: `emulate`, `ingest`, `identify`,
//! `compare` and `run` for a rig file with `kind = "driven"`
//! ([`crate::driven`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::acquire::EmulateReport;
use super::{write_bytes, Observer};
use crate::acquire::calibrate::calibrate_driven;
use crate::acquire::ReadOptions;
use crate::driven::compare::{compare as compare_motion, DrivenCompareSettings, DrivenMetrics};
use crate::driven::emulate::{emulate as run_twin, DrivenEmulateSpec};
use crate::driven::identify::{condition, filter_spec, fit, law_of, Conditioned, DrivenFit};
use crate::driven::{DrivenError, DrivenRig, DrivenRigFile, DrivenSettings};
use crate::error::{Error, Result};
use crate::identify::model_file::{FitSummary, Provenance, Quantity, RecordingFit};
use crate::identify::FrictionModel;
use crate::report::{driven as page, ReportContext};
use crate::table::{Column, Table};
use crate::util::sha256::file_sha256;

/// What identifying (or comparing) driven recordings needs besides the
/// files.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DrivenRequest {
    pub settings: DrivenSettings,
    /// Zero the position on the mean of the first `tare_s` seconds.
    pub tare_s: Option<f64>,
    /// The guide's speed per recording, m/s (one for all, or one each;
    /// empty: the rig file's).
    pub guide_speeds_m_per_s: Vec<f64>,
    pub read: ReadOptions,
    /// A dynamic law fitted to the friction the driven fit leaves,
    /// F + offset − m·a along the motion relative to the guide (`--law`).
    pub dynamic: Option<crate::identify::dynamic::DynamicSettings>,
}

impl DrivenRequest {
    pub fn guide_for(&self, rig: &DrivenRig, k: usize, count: usize) -> Result<f64> {
        let v = super::identify::speed_for(&self.guide_speeds_m_per_s, k, count, "guide speed")?
            .unwrap_or(rig.guide_speed_m_per_s);
        if !v.is_finite() {
            return Err(Error::setting(
                "belt_speeds_m_per_s",
                v,
                "a finite guide speed",
            ));
        }
        Ok(v)
    }

    fn settings_json(&self) -> serde_json::Value {
        serde_json::json!({
            "kind": crate::model::rig::RigFileKind::Driven,
            "tare_s": self.tare_s,
            "identify_mass": self.settings.identify_mass,
            "symmetric": self.settings.symmetric,
            "positive": self.settings.positive,
            "negative": self.settings.negative,
            "normalise": self.settings.quantity == Quantity::Coefficient,
            "cutoff_hz": self.settings.cutoff_hz,
            "band_sigmas": self.settings.band_sigmas,
            "guide_speeds_m_per_s": self.guide_speeds_m_per_s,
        })
    }
}

/// Reads a driven rig file.
///
/// # Errors
/// [`Error::Rig`] naming the file and key.
pub fn load(path: &Path) -> Result<(DrivenRigFile, DrivenRig)> {
    let file = DrivenRigFile::read(path)?;
    let rig = file.physical(path)?;
    Ok((file, rig))
}

/// Reads, calibrates and conditions one driven recording; the warnings of
/// its calibration (repaired readings) beside it.
///
/// # Errors
/// [`Error`] naming the file at fault.
pub fn condition_file(
    path: &Path,
    (rig_path, file): (&Path, &DrivenRigFile),
    guide_speed_m_per_s: f64,
    request: &DrivenRequest,
    progress: Option<crate::acquire::Progress>,
) -> Result<(Conditioned, Vec<String>)> {
    let rec = crate::acquire::read(path, &request.read, progress)?;
    let cal = calibrate_driven(&rec, file, request.tare_s, request.read.repair)?;
    let spec = filter_spec(
        file.conditioning.as_ref(),
        request.settings.cutoff_hz,
        1.0 / cal.dt_s,
    )
    .map_err(|e| Error::from(e).at(rig_path))?;
    let warnings = cal.out_of_range.iter().map(|r| r.to_string()).collect();
    let c = condition(
        &path.display().to_string(),
        cal.t0_s,
        cal.dt_s,
        cal.x_m,
        cal.force_n,
        guide_speed_m_per_s,
        &spec,
        &request.settings,
    )?;
    Ok((c, warnings))
}

/// A driven model with the recordings it came from, in memory.
#[derive(Debug, Clone)]
pub struct DrivenIdentified {
    pub model: FrictionModel,
    pub recordings: Vec<Conditioned>,
}

fn model_of(
    f: DrivenFit,
    recs: &[Conditioned],
    inputs: &[PathBuf],
    rig_path: &Path,
    request: &DrivenRequest,
    (mut warnings, normal_force_n): (Vec<String>, Option<f64>),
) -> Result<FrictionModel> {
    let hash = |p: &Path| file_sha256(p).map_err(|e| Error::io(p, "read", e));
    warnings.extend(f.warnings.iter().cloned());
    let mut positive = f.positive;
    positive.warnings.extend(warnings);
    let recordings_fit = recs
        .iter()
        .zip(&f.summary.recordings)
        .map(|(r, s)| {
            let (mut pos, mut neg) = (0, 0);
            for i in (0..r.v.len()).filter(|&i| r.used[i]) {
                if r.v_rel(i) > 0.0 {
                    pos += 1;
                } else {
                    neg += 1;
                }
            }
            RecordingFit {
                input: r.name.clone(),
                weight: s.weight,
                positive_points: pos,
                negative_points: neg,
                tare_s: request.tare_s,
                belt_speed_m_per_s: (r.guide_speed_m_per_s != 0.0).then_some(r.guide_speed_m_per_s),
            }
        })
        .collect();
    let steady_points = crate::driven::segments::steady_points(
        recs,
        f.mass_kg.map_or(f.summary.mass_kg, |m| m.value),
        f.offset_n,
        match request.settings.quantity {
            crate::identify::Quantity::Force => 1.0,
            crate::identify::Quantity::Coefficient => normal_force_n.unwrap_or(1.0),
        },
    );
    let fit = FitSummary {
        steady_points,
        ..FitSummary::new(
            f.rmse,
            f.n,
            recs.first().map_or(0, |r| r.filter.smear_samples),
            recordings_fit,
        )
    };
    Ok(FrictionModel {
        quantity: request.settings.quantity,
        positive: Some(positive),
        negative: Some(f.negative),
        fit,
        segments: BTreeMap::new(),
        provenance: Provenance {
            input: inputs.iter().map(|p| p.display().to_string()).collect(),
            sha256: inputs.iter().map(|p| hash(p)).collect::<Result<_>>()?,
            rig: rig_path.display().to_string(),
            rig_sha256: hash(rig_path)?,
            settings: request.settings_json(),
            version: format!("frictionlab {}", env!("CARGO_PKG_VERSION")),
            conditioning: Default::default(),
        },
        mass_kg: f.mass_kg,
        offset_n: f.offset_n,
        driven: Some(f.summary),
        dynamic: None,
    })
}

/// Reads and conditions every recording once and identifies one driven
/// model; nothing is written.
///
/// # Errors
/// [`Error`] naming the file, setting or fit at fault.
pub fn identify_files(
    recordings: &[PathBuf],
    rig_path: &Path,
    request: &DrivenRequest,
    observer: &mut dyn Observer,
) -> Result<DrivenIdentified> {
    if recordings.is_empty() {
        return Err(crate::identify::IdentifyError::NoRecordings.into());
    }
    let (file, rig) = load(rig_path)?;
    let mut recs = Vec::new();
    let mut warnings = Vec::new();
    for (k, path) in recordings.iter().enumerate() {
        let guide = request.guide_for(&rig, k, recordings.len())?;
        super::go_on(observer)?;
        let mut bar = observer.reading(path);
        let progress = bar.as_mut().map(|b| b.as_mut() as &mut dyn FnMut(u64));
        let (c, w) = condition_file(path, (rig_path, &file), guide, request, progress)?;
        warnings.extend(w.into_iter().map(|w| format!("{}: {w}", path.display())));
        recs.push(c);
    }
    let f = fit(&recs, &request.settings, rig.mass_kg, rig.normal_force_n)?;
    for w in &warnings {
        observer.warning(w);
    }
    let mut model = model_of(
        f,
        &recs,
        recordings,
        rig_path,
        request,
        (warnings, rig.normal_force_n),
    )?;
    if let Some(settings) = &request.dynamic {
        // The coefficient F/N: the friction over the rig's normal force.
        let q = match request.settings.quantity {
            Quantity::Coefficient => rig.normal_force_n.unwrap_or(1.0),
            Quantity::Force => 1.0,
        };
        model.dynamic = Some(dynamic_of(&model, &recs, (settings, q), observer)?);
    }
    Ok(DrivenIdentified {
        model,
        recordings: recs,
    })
}

/// The dynamic law of the one recording `recs` holds, fitted to the
/// friction the driven model leaves: F + offset − m·a (filtered, the
/// filter's smear cut at both ends), positive when it resists a positive
/// motion, along the motion relative to the guide.
///
/// # Errors
/// [`Error::Setting`] for several recordings; as
/// [`crate::identify::dynamic::identify`].
fn dynamic_of(
    model: &FrictionModel,
    recs: &[Conditioned],
    (settings, q): (&crate::identify::dynamic::DynamicSettings, f64),
    observer: &mut dyn Observer,
) -> Result<crate::identify::dynamic::DynamicSummary> {
    let [c] = recs else {
        return Err(Error::setting(
            "law",
            format!("{} recordings", recs.len()),
            "one recording: a dynamic law is fitted to one driven recording at a time",
        ));
    };
    let d = model.driven.as_ref().ok_or_else(|| {
        Error::setting("law", "a model", "a driven model with its mass and offset")
    })?;
    let n = c.v.len();
    let edge = c.filter.smear_samples.min(n / 4);
    let range = edge..n - edge;
    let (t, x) = c.motion_relative_to_guide(range.clone());
    let friction: Vec<f64> = range
        .map(|i| (c.force[i] + d.offset_n - d.mass_kg * c.a[i]) / q)
        .collect();
    observer.stage("identifying the dynamic law (held-out strokes)");
    let r = crate::identify::dynamic::identify(&t, &x, &friction, settings)
        .map_err(|e| Error::from(e).at(&c.name))?;
    for w in &r.warnings {
        observer.warning(&format!("{}: {w}", c.name));
    }
    let curve = crate::identify::dynamic::StaticCurve {
        positive: super::tribometer::branch_of(&r.positive, "positive", &r),
        negative: super::tribometer::branch_of(&r.negative, "negative", &r),
    };
    let window = [t[0], t[t.len() - 1]];
    let note = "the friction the driven fit leaves, F + offset − m·a, positive when it resists a positive motion; the law's static curve is `dynamic.static_curve` (the branches are in v_rel)".to_string();
    Ok(super::tribometer::summary_of(
        &r,
        window,
        &[note],
        Some(curve),
    ))
}

/// `identify` on a driven rig: writes the model file.
///
/// # Errors
/// As [`identify_files`], and [`Error::Io`] for the model file.
pub fn identify(
    recordings: &[PathBuf],
    rig_path: &Path,
    request: &DrivenRequest,
    out: &Path,
    observer: &mut dyn Observer,
) -> Result<FrictionModel> {
    let identified = identify_files(recordings, rig_path, request, observer)?;
    super::identify::write_model(out, &identified.model)?;
    Ok(identified.model)
}

/// The conditioned table of a driven recording:
/// `t,x,v,a,force,v_rel,fitted`.
pub fn conditioned_table(c: &Conditioned) -> Table {
    let n = c.v.len();
    Table::new()
        .with(
            "t",
            Column::F64((0..n).map(|i| c.t0_s + i as f64 * c.dt_s).collect()),
        )
        .with("x", Column::F64(c.x.clone()))
        .with("v", Column::F64(c.v.clone()))
        .with("a", Column::F64(c.a.clone()))
        .with("force", Column::F64(c.force.clone()))
        .with("v_rel", Column::F64((0..n).map(|i| c.v_rel(i)).collect()))
        .with(
            "fitted",
            Column::F64(c.used.iter().map(|&u| f64::from(u8::from(u))).collect()),
        )
}

/// What `ingest` wrote for a driven recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DrivenIngestReport {
    pub recording: PathBuf,
    pub out: PathBuf,
    pub samples: usize,
    /// Samples a fit may use (away from reversals, rests and the ends).
    pub fitted_samples: usize,
    pub cutoff_hz: f64,
    pub smear_samples: usize,
    pub noise_position_m: f64,
    pub reversal_band_m_per_s: f64,
    pub warnings: Vec<String>,
}

/// `ingest` on a driven rig: the conditioned table.
///
/// # Errors
/// [`Error`] naming the file at fault.
pub fn ingest(
    recording: &Path,
    rig_path: &Path,
    request: &DrivenRequest,
    out: &Path,
    progress: Option<crate::acquire::Progress>,
) -> Result<DrivenIngestReport> {
    super::check_table_path(out)?;
    let (file, rig) = load(rig_path)?;
    let guide = request.guide_for(&rig, 0, 1)?;
    let (c, warnings) = condition_file(recording, (rig_path, &file), guide, request, progress)?;
    conditioned_table(&c).write(out)?;
    Ok(DrivenIngestReport {
        recording: recording.to_path_buf(),
        out: out.to_path_buf(),
        samples: c.v.len(),
        fitted_samples: c.used_count(),
        cutoff_hz: c.filter.cutoff_hz,
        smear_samples: c.filter.smear_samples,
        noise_position_m: c.sigma_x_m,
        reversal_band_m_per_s: c.band_m_per_s,
        warnings,
    })
}

/// What `compare` wrote for a driven recording.
pub type DrivenCompareReport = super::compare::CompareReport<DrivenMetrics>;

/// The model's law in newtons, its mass and its offset.
fn simulated_law(
    model: &FrictionModel,
    normal_force_n: Option<f64>,
) -> Result<(crate::model::laws::Asymmetric, f64, f64, f64)> {
    let d = model.driven.as_ref().ok_or_else(|| {
        Error::from(DrivenError::Setting {
            setting: "model",
            value: "a belt rig's model".into(),
            expected: "a model identified from a driven rig (its file has `driven`)",
        })
    })?;
    let q = match model.quantity {
        Quantity::Force => 1.0,
        Quantity::Coefficient => normal_force_n.ok_or_else(|| {
            Error::from(DrivenError::Setting {
                setting: "normal_force_n",
                value: "absent".into(),
                expected: "`rig.normal_force_n` in the rig file: the model fits F/N",
            })
        })?,
    };
    let (Some(p), Some(n)) = (&model.positive, &model.negative) else {
        return Err(DrivenError::Setting {
            setting: "model",
            value: "one branch".into(),
            expected: "a driven model with both branches",
        }
        .into());
    };
    Ok((law_of(p, n, q)?, d.mass_kg, d.offset_n, q))
}

fn build_report(
    model: &FrictionModel,
    model_name: &str,
    rig_name: &str,
    c: &Conditioned,
    settings: &DrivenCompareSettings,
    normal_force_n: Option<f64>,
    mut caveats: Vec<String>,
) -> Result<(crate::report::Report, DrivenMetrics)> {
    let (law, mass, offset, q) =
        simulated_law(model, normal_force_n).map_err(|e| e.at(model_name))?;
    let dynamic = model
        .dynamic_law()
        .map_err(|e| Error::from(e).at(model_name))?;
    let dynamic = dynamic
        .as_ref()
        .map(|law| crate::driven::compare::DynamicFriction { law, scale: q });
    let mut comparison = compare_motion(c, &law, (mass, offset), dynamic, settings)?;
    caveats.append(&mut comparison.warnings);
    comparison.warnings = caveats;
    let context = ReportContext {
        recording: c.name.clone(),
        model: model_name.to_string(),
        rig: rig_name.to_string(),
        settings: serde_json::json!({
            "compare": settings,
            "cutoff_hz": c.filter.cutoff_hz,
            "guide_speed_m_per_s": c.guide_speed_m_per_s,
        }),
        truth: None,
        regime: None,
    };
    let report = page::build(model, c, &comparison, &context, q)?;
    Ok((report, comparison.metrics))
}

/// `compare` on a driven rig: direct validation and the open-loop
/// simulation, written as a report folder.
///
/// # Errors
/// [`Error`] naming the file, setting or stage at fault; nothing is written
/// then.
pub fn compare(
    model_path: &Path,
    recording: &Path,
    rig_path: &Path,
    out_dir: &Path,
    request: &DrivenRequest,
    settings: &DrivenCompareSettings,
    progress: Option<crate::acquire::Progress>,
) -> Result<DrivenCompareReport> {
    super::compare::written(model_path, recording, out_dir, |model, name| {
        compare_model(
            model, name, recording, rig_path, request, settings, progress,
        )
    })
}

/// `compare` on a driven rig in memory: the report of `model` (called
/// `model_name` in messages) against one recording; nothing is written.
///
/// # Errors
/// [`Error`] naming the file, setting or stage at fault.
pub fn compare_model(
    model: &FrictionModel,
    model_name: &str,
    recording: &Path,
    rig_path: &Path,
    request: &DrivenRequest,
    settings: &DrivenCompareSettings,
    progress: Option<crate::acquire::Progress>,
) -> Result<(crate::report::Report, DrivenMetrics)> {
    let (file, rig) = load(rig_path)?;
    simulated_law(model, rig.normal_force_n).map_err(|e| e.at(model_name))?;
    // The model's own conditioning of this recording when it is one of its
    // inputs: its cutoff and guide speed.
    let mut request = request.clone();
    let known = model.driven.as_ref().and_then(|d| {
        d.recordings
            .iter()
            .find(|r| Path::new(&r.input) == recording)
    });
    if let Some(r) = known {
        request.settings.cutoff_hz = request.settings.cutoff_hz.or(Some(r.filter.cutoff_hz));
        if request.guide_speeds_m_per_s.is_empty() {
            request.guide_speeds_m_per_s = vec![r.guide_speed_m_per_s];
        }
        if request.tare_s.is_none() {
            request.tare_s = model.setup_of(recording).and_then(|(t, _)| t);
        }
    }
    let guide = request.guide_for(&rig, 0, 1)?;
    let (c, warnings) = condition_file(recording, (rig_path, &file), guide, &request, progress)?;
    build_report(
        model,
        model_name,
        &rig_path.display().to_string(),
        &c,
        settings,
        rig.normal_force_n,
        warnings,
    )
}

/// What `run` wrote for a driven rig.
#[derive(Debug, Clone, Serialize)]
pub struct DrivenRunReport {
    pub model: PathBuf,
    pub index: PathBuf,
    pub reports: Vec<DrivenCompareReport>,
}

fn index_html(
    model_out: &Path,
    rig: &Path,
    model: &FrictionModel,
    reports: &[(String, DrivenCompareReport)],
) -> String {
    use std::fmt::Write as _;
    let e = crate::report::html::escape;
    let mut out = String::new();
    let est = |v: Option<crate::driven::Estimate>, unit: &str| {
        v.map_or("not identified".into(), |v| {
            format!(
                "{:.5} ± {} {unit}",
                v.value,
                v.stderr.map_or("—".into(), |s| format!("{s:.2e}"))
            )
        })
    };
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>frictionlab run (driven rig)</title>\n<style>{}\
         .pass{{background:#e3f4e3}}.warn{{background:#fff2cc}}.fail{{background:#f8d7d7}}</style>\n</head>\n<body>\n<h1>frictionlab run: driven rig</h1>\n\
         <p>One model, <code>{}</code>, identified from {} recording(s) of the rig <code>{}</code> by inverse-dynamics least squares, \
         then validated on each: the drive force predicted from the measured motion, and the model simulated open loop under the recorded force.</p>\n\
         <p>Mass: {}. Offset force: {}.</p>\n\
         <table id=\"runs\"><tr><th class=\"l\">recording</th><th>verdict</th><th>force error, predicted vs measured</th><th>position NRMSE, open loop</th><th>velocity NRMSE</th><th class=\"l\">warnings</th><th>open-loop position</th></tr>",
        crate::report::html::STYLE,
        e(&model_out.display().to_string()),
        reports.len(),
        e(&rig.display().to_string()),
        est(model.mass_kg, "kg"),
        est(model.offset_n, "N"),
    );
    for (dir, r) in reports {
        let m = &r.metrics;
        let verdict = r.verdict.as_str().unwrap_or("—");
        let _ = write!(
            out,
            "<tr class=\"{verdict}\"><td class=\"l\"><a href=\"{0}/report.html\">{1}</a></td><td>{verdict}</td><td>{2:.3} %</td><td>{3:.3} %</td><td>{4:.3} %</td><td class=\"l\">{5}</td><td><img src=\"{0}/driven_position.png\" width=\"240\" alt=\"open-loop position\"></td></tr>",
            e(dir),
            e(&r.recording.display().to_string()),
            m.force_relative_error_fitted_percent,
            100.0 * m.position.nrmse,
            100.0 * m.velocity.nrmse,
            e(&r.warnings.join("; ")),
        );
    }
    out.push_str("</table>\n</body>\n</html>\n");
    out
}

/// `run` on a driven rig: identify one model from every recording, then
/// compare and report each; the reports written whole, then the model.
///
/// # Errors
/// [`Error`] from the first stage that fails; nothing is written then.
pub fn run(
    recordings: &[PathBuf],
    rig_path: &Path,
    model_out: &Path,
    out_dir: &Path,
    request: &DrivenRequest,
    observer: &mut dyn Observer,
) -> Result<DrivenRunReport> {
    super::go_on(observer)?;
    observer.stage(&format!(
        "identifying {} from {} recording(s) (driven rig)",
        model_out.display(),
        recordings.len()
    ));
    let identified = identify_files(recordings, rig_path, request, observer)?;
    let (_, rig) = load(rig_path)?;
    let model_name = model_out.display().to_string();
    let rig_name = rig_path.display().to_string();
    let mut built = Vec::new();
    let mut taken = Vec::new();
    for c in &identified.recordings {
        let recording = PathBuf::from(&c.name);
        let dir = super::compare::report_dir_name(&recording, &taken);
        taken.push(dir.clone());
        super::go_on(observer)?;
        observer.stage(&format!(
            "comparing {} → {}",
            recording.display(),
            out_dir.join(&dir).display()
        ));
        let (report, metrics) = build_report(
            &identified.model,
            &model_name,
            &rig_name,
            c,
            &DrivenCompareSettings::default(),
            rig.normal_force_n,
            Vec::new(),
        )?;
        for w in &report.warnings {
            observer.warning(&format!("{}: {w}", recording.display()));
        }
        built.push((recording, dir, report, metrics));
    }
    let model_written = std::cell::Cell::new(false);
    let reports = super::compare::write_report_dir(out_dir, "index.html", |tmp| {
        let mut reports = Vec::new();
        for (recording, dir, report, metrics) in built {
            let files = super::compare::write_staged(&report, tmp, Path::new(&dir), out_dir)?;
            let dir_out = out_dir.join(&dir);
            reports.push((
                dir,
                DrivenCompareReport::of(recording, dir_out, files, report, metrics),
            ));
        }
        write_bytes(
            &tmp.join("index.html"),
            index_html(model_out, rig_path, &identified.model, &reports).as_bytes(),
        )?;
        super::identify::write_model(model_out, &identified.model)?;
        model_written.set(true);
        Ok(reports)
    })
    .inspect_err(|_| {
        if model_written.get() {
            let _ = std::fs::remove_file(model_out);
        }
    })?;
    Ok(DrivenRunReport {
        model: model_out.to_path_buf(),
        index: out_dir.join("index.html"),
        reports: reports.into_iter().map(|(_, r)| r).collect(),
    })
}

/// `emulate` on a driven rig: the twin's recording and its truth.
///
/// # Errors
/// [`Error`] for bad settings or I/O; nothing is written then.
pub fn emulate(spec: &DrivenEmulateSpec, out: &Path) -> Result<EmulateReport> {
    super::acquire::check_recording_path(out)?;
    let twin = run_twin(spec)?;
    super::acquire::write_emulated(
        out,
        &twin.recording,
        &twin.truth,
        twin.truth.events.clone(),
        twin.truth.stick_fraction,
    )
}
