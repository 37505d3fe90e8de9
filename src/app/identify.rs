//! `frictionlab ingest`, `fit` and `identify`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{spec_error, AppError};
use crate::acquire::calibrate::calibrate;
use crate::acquire::ReadOptions;
use crate::identify::chain::{characteristic, states, ChainSettings, States};
use crate::identify::fit::{fit_branch, BranchData, FitOptions, Form};
use crate::identify::model_file::{
    BranchRecord, FitSummary, ModelFile, Provenance, RecordingFit, SegmentSummary, SCHEMA,
};
use crate::identify::segment::{slip_samples, Motion};
use crate::identify::sha256::file_sha256;
use crate::model::rig::{PhysicalRig, RigFile};
use crate::table::{f64_column, read_frame, write_atomically, Column, Table};

/// Settings shared by `ingest`, `fit` and `identify`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IdentifySettings {
    pub tare_s: Option<f64>,
    pub positive: String,
    pub negative: String,
    /// Fit F/N instead of F.
    pub normalise: bool,
    /// Slip samples skipped next to each stick/slip boundary (default from
    /// the filter cutoff).
    pub guard_samples: Option<usize>,
    pub stick_threshold_m_per_s: Option<f64>,
    /// Belt speed of each recording, m/s (one for all, or one per
    /// recording in order); empty: the rig file's.
    pub belt_speeds_m_per_s: Vec<f64>,
    #[serde(skip)]
    pub read: ReadOptions,
}

impl Default for IdentifySettings {
    fn default() -> IdentifySettings {
        IdentifySettings {
            tare_s: None,
            positive: "linear".into(),
            negative: "double-exponential".into(),
            normalise: false,
            guard_samples: None,
            stick_threshold_m_per_s: None,
            belt_speeds_m_per_s: Vec::new(),
            read: ReadOptions::default(),
        }
    }
}

/// The rig for recording `k` of `count`, with its belt speed.
pub(crate) fn rig_for(
    rig: &PhysicalRig,
    settings: &IdentifySettings,
    k: usize,
    count: usize,
) -> Result<PhysicalRig, AppError> {
    let speeds = &settings.belt_speeds_m_per_s;
    let belt = match speeds.len() {
        0 => return Ok(*rig),
        1 => speeds[0],
        n if n == count => speeds[k],
        n => {
            return Err(spec_error(
                "--belt-speed-m-per-s",
                format!("{n} speeds for {count} recordings: give one for all or one per recording"),
            ))
        }
    };
    if !belt.is_finite() || belt == 0.0 {
        return Err(spec_error(
            "--belt-speed-m-per-s",
            format!("{belt}: expected a finite, non-zero speed"),
        ));
    }
    Ok(PhysicalRig {
        belt_speed_m_per_s: belt,
        ..*rig
    })
}

pub(crate) fn load_rig(path: &Path) -> Result<(RigFile, PhysicalRig), AppError> {
    let file = RigFile::read(path)?;
    let physical = file.physical(path)?;
    Ok((file, physical))
}

pub(crate) fn chain_settings(rig: &RigFile, settings: &IdentifySettings) -> ChainSettings {
    let mut chain = ChainSettings::from_rig(rig.conditioning.as_ref());
    chain.segment.threshold_m_per_s = settings.stick_threshold_m_per_s;
    chain
}

/// Ingests one recording: read, calibrate, condition, back-solve, segment.
///
/// # Errors
/// [`AppError`] naming the file, channel or stage at fault.
pub fn ingest_states(
    recording: &Path,
    rig_file: &RigFile,
    rig: &PhysicalRig,
    settings: &IdentifySettings,
    progress: Option<crate::acquire::Progress>,
) -> Result<States, AppError> {
    let rec = crate::acquire::read(recording, &settings.read, progress)?;
    let mut cal = calibrate(&rec, rig_file, settings.tare_s)?;
    // The tare period is the rig at rest with the belt stopped: not part
    // of the motion to identify.
    if let Some(tare) = settings.tare_s {
        cal = cal.skip((tare / cal.dt_s).round() as usize);
    }
    states(&cal, rig, &chain_settings(rig_file, settings))
        .map_err(|e| spec_error(&recording.display().to_string(), e.to_string()))
}

fn summary(states: &States) -> SegmentSummary {
    let s = &states.segmentation;
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    SegmentSummary {
        samples: states.len(),
        sample_rate_hz: 1.0 / states.dt_s,
        stick_fraction: s.stick_fraction,
        slip_events: s.slip_events,
        period_s: s.period_s,
        period_std_s: s.period_std_s,
        stick_threshold_m_per_s: s.threshold_m_per_s,
        noise_floor_m_per_s: s
            .noise_floor_m_per_s
            .is_finite()
            .then_some(s.noise_floor_m_per_s),
        breakaway_positive_mean: mean(&s.breakaway_positive),
        breakaway_negative_mean: mean(&s.breakaway_negative),
        breakaway_positive_count: s.breakaway_positive.len(),
        breakaway_negative_count: s.breakaway_negative.len(),
        angle_residual: states.angle_residual,
        despiked_samples: states.despiked.clone(),
    }
}

/// The states table: `t,x,v,a,y,vy,ay,friction,normal,v_rel,phase`
/// (block-only rigs without the y columns).
pub fn states_table(states: &States) -> Table {
    let mut t = Table::new()
        .with("t", Column::F64(states.t.clone()))
        .with("x", Column::F64(states.x.clone()))
        .with("v", Column::F64(states.v.clone()))
        .with("a", Column::F64(states.a.clone()));
    if let (Some(y), Some(vy), Some(ay)) = (&states.y, &states.vy, &states.ay) {
        t = t
            .with("y", Column::F64(y.clone()))
            .with("vy", Column::F64(vy.clone()))
            .with("ay", Column::F64(ay.clone()));
    }
    t.with("friction", Column::F64(states.friction.clone()))
        .with("normal", Column::F64(states.normal.clone()))
        .with("v_rel", Column::F64(states.v_rel.clone()))
        .with(
            "phase",
            Column::Str(
                states
                    .segmentation
                    .motion
                    .iter()
                    .map(|m| m.as_str())
                    .collect(),
            ),
        )
}

/// What `ingest` did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IngestReport {
    pub recording: PathBuf,
    pub output: PathBuf,
    pub segments: SegmentSummary,
    /// Every stick and slip interval (start, duration, sample range).
    pub intervals: Vec<crate::identify::segment::Interval>,
}

/// `ingest RECORDING --rig rig.toml --out states.parquet|.csv`.
///
/// # Errors
/// [`AppError`] naming the file, channel or stage at fault.
pub fn ingest(
    recording: &Path,
    rig_path: &Path,
    settings: &IdentifySettings,
    out: &Path,
    progress: Option<crate::acquire::Progress>,
) -> Result<IngestReport, AppError> {
    crate::table::Format::of(out)?;
    let (file, rig) = load_rig(rig_path)?;
    let rig = rig_for(&rig, settings, 0, 1)?;
    let s = ingest_states(recording, &file, &rig, settings, progress)?;
    states_table(&s).write(out)?;
    Ok(IngestReport {
        recording: recording.to_path_buf(),
        output: out.to_path_buf(),
        segments: summary(&s),
        intervals: s.segmentation.intervals.clone(),
    })
}

/// One recording's slip points for both branches.
struct Points {
    input: String,
    positive: (Vec<f64>, Vec<f64>),
    negative: (Vec<f64>, Vec<f64>),
}

pub(crate) fn guard(rig: &RigFile, settings: &IdentifySettings, sample_rate_hz: f64) -> usize {
    settings
        .guard_samples
        .unwrap_or_else(|| chain_settings(rig, settings).guard_samples(sample_rate_hz))
}

/// A branch needs at least this many points from a recording, and 2 % of
/// that recording's slip points: a few samples of the other direction (the
/// filtered velocity overshooting the belt's at a transition) are ringing,
/// not a branch.
const MIN_BRANCH_POINTS: usize = 50;

fn points_of(states: &States, input: &str, guard: usize, normalise: bool) -> Points {
    let mut positive = characteristic(states, Motion::SlipPositive, guard, normalise);
    let mut negative = characteristic(states, Motion::SlipNegative, guard, normalise);
    let total = positive.0.len() + negative.0.len();
    let enough = |n: usize| n >= MIN_BRANCH_POINTS && 50 * n >= total;
    if !enough(positive.0.len()) {
        positive = (Vec::new(), Vec::new());
    }
    if !enough(negative.0.len()) {
        negative = (Vec::new(), Vec::new());
    }
    Points {
        input: input.to_string(),
        positive,
        negative,
    }
}

/// Fits both branches to the points of several recordings. Each
/// recording's points are weighted by 1/σ², σ its residual RMS about a
/// first unweighted fit (the noise level of that recording).
fn fit_points(
    points: &[Points],
    settings: &IdentifySettings,
    guard_samples: usize,
) -> Result<(BTreeMap<String, BranchRecord>, FitSummary), AppError> {
    let forms = [
        ("positive", settings.positive.as_str(), true),
        ("negative", settings.negative.as_str(), false),
    ];
    let mut weights = vec![1.0; points.len()];
    let options = FitOptions::default();
    let mut branches = BTreeMap::new();
    let mut total_sq = 0.0;
    let mut total_n = 0;
    for pass in 0..2 {
        branches.clear();
        total_sq = 0.0;
        total_n = 0;
        let mut residual_sq = vec![0.0; points.len()];
        let mut residual_n = vec![0usize; points.len()];
        for (name, form, positive) in forms {
            let form: Form = form.parse().map_err(|e: crate::identify::fit::FitError| {
                spec_error(&format!("--{name}"), e.to_string())
            })?;
            let (mut speed, mut force, mut weight, mut owner) =
                (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            for (k, p) in points.iter().enumerate() {
                let (s, f) = if positive { &p.positive } else { &p.negative };
                speed.extend_from_slice(s);
                force.extend_from_slice(f);
                weight.extend(std::iter::repeat_n(weights[k], s.len()));
                owner.extend(std::iter::repeat_n(k, s.len()));
            }
            if speed.is_empty() {
                continue;
            }
            let data = BranchData {
                speed: &speed,
                force: &force,
                weight: (points.len() > 1).then_some(weight.as_slice()),
            };
            let fit = fit_branch(form, &data, &options)
                .map_err(|e| spec_error(&format!("fitting the {name} branch"), e.to_string()))?;
            for i in 0..speed.len() {
                let r = force[i] - fit.eval(speed[i]);
                residual_sq[owner[i]] += r * r;
                residual_n[owner[i]] += 1;
                total_sq += r * r;
                total_n += 1;
            }
            branches.insert(name.to_string(), BranchRecord::of(&fit));
        }
        if pass == 0 && points.len() > 1 {
            let var: Vec<f64> = residual_sq
                .iter()
                .zip(&residual_n)
                .map(|(s, &n)| if n > 0 { s / n as f64 } else { f64::NAN })
                .collect();
            let best = var
                .iter()
                .copied()
                .filter(|v| v.is_finite() && *v > 0.0)
                .fold(f64::INFINITY, f64::min);
            for (w, v) in weights.iter_mut().zip(&var) {
                *w = if v.is_finite() && *v > 0.0 {
                    best / v
                } else {
                    1.0
                };
            }
        } else {
            break;
        }
    }
    if branches.is_empty() {
        return Err(spec_error(
            "fit",
            "no slip samples in either direction: nothing to fit",
        ));
    }
    let recordings = points
        .iter()
        .zip(&weights)
        .map(|(p, &w)| RecordingFit {
            input: p.input.clone(),
            weight: w,
            positive_points: p.positive.0.len(),
            negative_points: p.negative.0.len(),
        })
        .collect();
    Ok((
        branches,
        FitSummary {
            rmse: (total_sq / total_n.max(1) as f64).sqrt(),
            n: total_n,
            guard_samples,
            recordings,
        },
    ))
}

fn write_model(out: &Path, model: &ModelFile) -> Result<(), AppError> {
    let json =
        serde_json::to_string_pretty(model).map_err(|e| spec_error("model", e.to_string()))?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| spec_error(&dir.display().to_string(), e.to_string()))?;
    }
    write_atomically(out, |mut f| {
        use std::io::Write;
        f.write_all(json.as_bytes()).map_err(|e| e.to_string())
    })?;
    Ok(())
}

fn provenance(
    inputs: &[PathBuf],
    rig: &Path,
    settings: &IdentifySettings,
) -> Result<Provenance, AppError> {
    let hash =
        |p: &Path| file_sha256(p).map_err(|e| spec_error(&p.display().to_string(), e.to_string()));
    Ok(Provenance {
        input: inputs.iter().map(|p| p.display().to_string()).collect(),
        sha256: inputs.iter().map(|p| hash(p)).collect::<Result<_, _>>()?,
        rig: rig.display().to_string(),
        rig_sha256: hash(rig)?,
        settings: serde_json::to_value(settings)
            .map_err(|e| spec_error("settings", e.to_string()))?,
        version: format!("frictionlab {}", env!("CARGO_PKG_VERSION")),
    })
}

/// `identify RECORDING… --rig rig.toml --out models/NAME.json`.
///
/// # Errors
/// [`AppError`] naming the file, stage or fit at fault; the model file is
/// not written then.
pub fn identify(
    recordings: &[PathBuf],
    rig_path: &Path,
    settings: &IdentifySettings,
    out: &Path,
    mut progress: impl FnMut(&Path) -> Option<Box<dyn FnMut(u64)>>,
) -> Result<ModelFile, AppError> {
    if recordings.is_empty() {
        return Err(spec_error("identify", "no recordings given"));
    }
    let (file, rig) = load_rig(rig_path)?;
    // Hashing the inputs for provenance reads every byte again: do it on a
    // second thread while the chain runs.
    let hashing = {
        let (inputs, rig_path) = (recordings.to_vec(), rig_path.to_path_buf());
        let settings = settings.clone();
        std::thread::spawn(move || provenance(&inputs, &rig_path, &settings))
    };
    let mut points = Vec::new();
    let mut segments = BTreeMap::new();
    let mut guard_used = 0;
    for (k, path) in recordings.iter().enumerate() {
        let mut bar = progress(path);
        let rig_k = rig_for(&rig, settings, k, recordings.len())?;
        let s = ingest_states(
            path,
            &file,
            &rig_k,
            settings,
            bar.as_mut().map(|b| b.as_mut() as &mut dyn FnMut(u64)),
        )?;
        let g = guard(&file, settings, 1.0 / s.dt_s);
        guard_used = g;
        points.push(points_of(
            &s,
            &path.display().to_string(),
            g,
            settings.normalise,
        ));
        segments.insert(path.display().to_string(), summary(&s));
    }
    let (branches, fit) = fit_points(&points, settings, guard_used)?;
    let model = ModelFile {
        schema: SCHEMA.to_string(),
        quantity: if settings.normalise {
            "coefficient"
        } else {
            "force"
        }
        .to_string(),
        branches,
        fit,
        segments,
        provenance: hashing
            .join()
            .map_err(|_| spec_error("provenance", "the hashing thread panicked"))??,
    };
    write_model(out, &model)?;
    Ok(model)
}

/// `fit STATES --rig rig.toml --out models/NAME.json`: fits a states table
/// written by `ingest`.
///
/// # Errors
/// [`AppError`] naming the file, column or fit at fault.
pub fn fit(
    states_path: &Path,
    rig_path: &Path,
    settings: &IdentifySettings,
    out: &Path,
) -> Result<ModelFile, AppError> {
    let (file, _rig) = load_rig(rig_path)?;
    let df = read_frame(states_path)?;
    let col = |name: &str| f64_column(&df, name, states_path);
    let t = col("t")?;
    let friction = col("friction")?;
    let normal = col("normal")?;
    let v_rel = col("v_rel")?;
    let phase_col = df
        .column("phase")
        .map_err(|_| spec_error(&states_path.display().to_string(), "no column `phase`"))?
        .as_materialized_series()
        .clone();
    let phase_str = phase_col.str().map_err(|_| {
        spec_error(
            &states_path.display().to_string(),
            "column `phase` is not text",
        )
    })?;
    let mut motion = Vec::with_capacity(t.len());
    for (i, p) in phase_str.iter().enumerate() {
        let m = p.and_then(Motion::parse).ok_or_else(|| {
            spec_error(
                &format!("{}: row {}", states_path.display(), i + 1),
                format!(
                    "phase {:?}: expected stick, slip+ or slip-",
                    p.unwrap_or("")
                ),
            )
        })?;
        motion.push(m);
    }
    if t.len() < 2 {
        return Err(spec_error(
            &states_path.display().to_string(),
            "fewer than two rows",
        ));
    }
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    let g = guard(&file, settings, 1.0 / dt);
    let pick = |which| {
        let idx = slip_samples(&motion, which, g);
        let speed: Vec<f64> = idx.iter().map(|&i| v_rel[i].abs()).collect();
        let force: Vec<f64> = idx
            .iter()
            .map(|&i| {
                if settings.normalise {
                    friction[i] / normal[i]
                } else {
                    friction[i]
                }
            })
            .collect();
        (speed, force)
    };
    let points = [Points {
        input: states_path.display().to_string(),
        positive: pick(Motion::SlipPositive),
        negative: pick(Motion::SlipNegative),
    }];
    let (branches, fit) = fit_points(&points, settings, g)?;
    let model = ModelFile {
        schema: SCHEMA.to_string(),
        quantity: if settings.normalise {
            "coefficient"
        } else {
            "force"
        }
        .to_string(),
        branches,
        fit,
        segments: BTreeMap::new(),
        provenance: provenance(&[states_path.to_path_buf()], rig_path, settings)?,
    };
    write_model(out, &model)?;
    Ok(model)
}
