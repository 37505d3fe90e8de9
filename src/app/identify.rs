//! `frictionlab ingest`, `fit` and `identify`: recordings read once,
//! conditioned, and fitted in memory ([`crate::identify`]); the model file
//! written at the end.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{load_rig, Observer};
use crate::acquire::calibrate::calibrate_with;
use crate::acquire::ReadOptions;
use crate::error::{Error, Result};
use crate::identify::chain::States;
use crate::identify::segment::{slip_samples_by_event, Interval};
use crate::identify::{
    self, fit_characteristics, BranchPoints, Characteristic, FrictionModel, IdentifyOptions,
    Provenance, Quantity, RecordingSetup, SegmentSummary,
};
use crate::model::rig::Auto;
use crate::model::rig::{PhysicalRig, RigFile};
use crate::model::Phase;
use crate::table::{f64_column, Column, Table};
use crate::util::sha256::file_sha256;

/// How `ingest`, `fit` and `identify` read and condition recordings, and
/// what they fit.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct IdentifyRequest {
    /// Take sensor offsets from the first `tare_s` seconds (rig at rest).
    pub tare_s: Option<f64>,
    /// Belt speed of each recording, m/s (one for all, or one per
    /// recording in order); empty: the rig file's.
    pub belt_speeds_m_per_s: Vec<f64>,
    /// |v_rel| below which a sample sticks, m/s (default: from the noise
    /// floor).
    pub stick_threshold_m_per_s: Option<f64>,
    /// The filter cutoff, Hz or auto, instead of the rig file's.
    pub cutoff_hz: Option<Auto<f64>>,
    pub options: IdentifyOptions,
    pub read: ReadOptions,
}

impl IdentifyRequest {
    /// The defaults, reading recordings with `time_column` (a CSV's) at
    /// `belt_speed_m_per_s` (the rig file's when `None`): how the commands
    /// that condition one recording as `identify` does (`rsf stick-slip`)
    /// take it.
    pub fn reading(time_column: Option<String>, belt_speed_m_per_s: Option<f64>) -> Self {
        IdentifyRequest {
            belt_speeds_m_per_s: belt_speed_m_per_s.into_iter().collect(),
            read: ReadOptions {
                time_column,
                ..Default::default()
            },
            ..Default::default()
        }
    }

    /// The settings as the model file's provenance has always recorded
    /// them (the keys older readers look for: `tare_s`,
    /// `belt_speeds_m_per_s`, …).
    pub fn settings_json(&self) -> serde_json::Value {
        serde_json::json!({
            "tare_s": self.tare_s,
            "method": self.options.method,
            "positive": self.options.positive,
            "negative": self.options.negative,
            "normalise": self.options.quantity == Quantity::Coefficient,
            "guard_samples": self.options.guard_samples,
            "stick_threshold_m_per_s": self.stick_threshold_m_per_s,
            "belt_speeds_m_per_s": self.belt_speeds_m_per_s,
            "cutoff_hz": self.cutoff_hz,
        })
    }

    /// The rig for recording `k` of `count`, with its belt speed.
    ///
    /// # Errors
    /// [`Error::Setting`] for a number of speeds that is neither one nor
    /// one per recording, or a speed that is zero or not finite.
    pub fn rig_for(&self, rig: &PhysicalRig, k: usize, count: usize) -> Result<PhysicalRig> {
        let Some(belt) = speed_for(&self.belt_speeds_m_per_s, k, count, "speed")? else {
            return Ok(*rig);
        };
        if !belt.is_finite() || belt == 0.0 {
            return Err(Error::setting(
                "belt_speeds_m_per_s",
                belt,
                "a finite, non-zero speed",
            ));
        }
        Ok(PhysicalRig {
            belt_speed_m_per_s: belt,
            ..*rig
        })
    }

    /// The setup of recording `k` of `count` named `name`.
    ///
    /// # Errors
    /// As [`IdentifyRequest::rig_for`].
    pub fn setup(
        &self,
        name: &str,
        rig_file: &RigFile,
        rig: &PhysicalRig,
        k: usize,
        count: usize,
    ) -> Result<RecordingSetup> {
        let mut setup = RecordingSetup::new(name, self.rig_for(rig, k, count)?, rig_file);
        setup.chain.segment.threshold_m_per_s = self.stick_threshold_m_per_s;
        if let Some(cutoff) = self.cutoff_hz {
            setup.chain = setup.chain.with_cutoff(cutoff);
        }
        setup.tare_s = self.tare_s;
        Ok(setup)
    }
}

/// The speed of recording `k` of `count` from `speeds` (none: the rig
/// file's; one: for all; else one per recording), `noun` naming it in the
/// error.
///
/// # Errors
/// [`Error::Setting`] for a number of speeds that is neither.
pub(crate) fn speed_for(speeds: &[f64], k: usize, count: usize, noun: &str) -> Result<Option<f64>> {
    match speeds.len() {
        0 => Ok(None),
        1 => Ok(Some(speeds[0])),
        n if n == count => Ok(Some(speeds[k])),
        n => Err(Error::setting(
            "belt_speeds_m_per_s",
            format!("{n} speeds for {count} recordings"),
            format!("one {noun} for all recordings or one per recording"),
        )),
    }
}

/// Reads, calibrates and conditions one recording file.
///
/// # Errors
/// [`Error`] naming the file, channel or stage at fault.
pub fn ingest_file(
    path: &Path,
    (rig_path, rig_file): (&Path, &RigFile),
    setup: &RecordingSetup,
    read: &ReadOptions,
    progress: Option<crate::acquire::Progress>,
) -> Result<States> {
    use crate::condition::ConditionError;
    use crate::identify::chain::ChainError;
    let rec = crate::acquire::read(path, read, progress)?;
    let cal = calibrate_with(&rec, rig_file, setup.tare_s, read.repair)?;
    identify::ingest(&cal, setup).map_err(|e| {
        // A filter the rig file asks for that this recording's rate cannot
        // take: the rig file's setting is at fault, for this recording.
        let rig_at_fault = matches!(
            &e,
            ChainError::Condition {
                source: ConditionError::Design(_),
                ..
            }
        );
        let e = Error::from(e);
        let e = if rig_at_fault {
            Error::In {
                path: rig_path.to_path_buf(),
                source: Box::new(e),
            }
        } else {
            e
        };
        Error::In {
            path: path.to_path_buf(),
            source: Box::new(e),
        }
    })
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
    pub intervals: Vec<Interval>,
}

/// `ingest RECORDING --rig rig.toml --out states.parquet|.csv`.
///
/// # Errors
/// [`Error`] naming the file, channel or stage at fault.
pub fn ingest(
    recording: &Path,
    rig_path: &Path,
    request: &IdentifyRequest,
    out: &Path,
    progress: Option<crate::acquire::Progress>,
) -> Result<IngestReport> {
    crate::table::Format::of(out)?;
    let (file, rig) = load_rig(rig_path)?;
    let setup = request.setup(&recording.display().to_string(), &file, &rig, 0, 1)?;
    let s = ingest_file(
        recording,
        (rig_path, &file),
        &setup,
        &request.read,
        progress,
    )?;
    states_table(&s).write(out)?;
    Ok(IngestReport {
        recording: recording.to_path_buf(),
        output: out.to_path_buf(),
        segments: identify::recording_summary(&s, &setup, request.options.guard_for(&s)),
        intervals: s.segmentation.intervals.clone(),
    })
}

/// Writes a model file atomically, creating its directory.
///
/// # Errors
/// [`Error::Io`] naming the directory or file.
pub fn write_model(out: &Path, model: &FrictionModel) -> Result<()> {
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "create", e))?;
    }
    super::write_bytes(out, model.to_json().as_bytes())
}

/// The slip events beside a model file `models/NAME.json`:
/// `models/NAME.events.csv`.
pub fn events_path(model_out: &Path) -> PathBuf {
    let stem = model_out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "model".into());
    model_out.with_file_name(format!("{stem}.events.csv"))
}

/// The slip events of every recording as CSV, one row per slip run:
/// where it is, how many samples it gave the fit (guarded by the model's
/// guard), the stick before it and its breakaway force.
pub fn events_csv(recordings: &[(States, RecordingSetup)], options: &IdentifyOptions) -> String {
    use std::fmt::Write;
    let mut out = String::from(
        "recording,event,direction,start_s,end_s,slip_samples,fit_samples,stick_before_s,breakaway_n\n",
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
    for (states, setup) in recordings {
        let guard = options.guard_for(states);
        let name = setup.name.replace(['"', ','], "_");
        for (k, e) in states.segmentation.events.iter().enumerate() {
            let time = |i: usize| states.t.get(i).copied().unwrap_or(f64::NAN);
            let _ = writeln!(
                out,
                "{name},{k},{},{},{},{},{},{},{}",
                e.phase.as_str(),
                time(e.start),
                time(e.end - 1),
                e.end - e.start,
                e.fit_samples(guard),
                opt(e.stick_before_s),
                opt(e.breakaway),
            );
        }
    }
    out
}

/// Writes the events beside the model, then the model (the model last: a
/// model file on disk always has its events).
///
/// # Errors
/// [`Error::Io`] naming the directory or file.
pub fn write_identified(
    out: &Path,
    identified: &Identified,
    options: &IdentifyOptions,
) -> Result<()> {
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "create", e))?;
    }
    super::write_bytes(
        &events_path(out),
        events_csv(&identified.recordings, options).as_bytes(),
    )?;
    write_model(out, &identified.model)
}

fn provenance(inputs: &[PathBuf], rig: &Path, request: &IdentifyRequest) -> Result<Provenance> {
    let hash = |p: &Path| file_sha256(p).map_err(|e| Error::io(p, "read", e));
    Ok(Provenance {
        input: inputs.iter().map(|p| p.display().to_string()).collect(),
        sha256: inputs.iter().map(|p| hash(p)).collect::<Result<_>>()?,
        rig: rig.display().to_string(),
        rig_sha256: hash(rig)?,
        settings: request.settings_json(),
        version: format!("frictionlab {}", env!("CARGO_PKG_VERSION")),
        conditioning: Default::default(),
    })
}

/// One model identified from recording files, with what it was fitted to.
#[derive(Debug, Clone)]
pub struct Identified {
    pub model: FrictionModel,
    pub rig_file: RigFile,
    /// Each recording's conditioned states and setup, in input order.
    pub recordings: Vec<(States, RecordingSetup)>,
}

/// Reads and conditions every recording once and identifies one model
/// from them; nothing is written.
///
/// # Errors
/// [`Error`] naming the file, stage or fit at fault.
pub fn identify_files(
    recordings: &[PathBuf],
    rig_path: &Path,
    request: &IdentifyRequest,
    observer: &mut dyn Observer,
) -> Result<Identified> {
    if recordings.is_empty() {
        return Err(identify::IdentifyError::NoRecordings.into());
    }
    let (rig_file, rig) = load_rig(rig_path)?;
    // Hashing the inputs for provenance reads every byte again: do it on a
    // second thread while the chain runs.
    let hashing = {
        let (inputs, rig_path) = (recordings.to_vec(), rig_path.to_path_buf());
        let request = request.clone();
        std::thread::spawn(move || provenance(&inputs, &rig_path, &request))
    };
    let setups = recordings
        .iter()
        .enumerate()
        .map(|(k, path)| {
            request.setup(
                &path.display().to_string(),
                &rig_file,
                &rig,
                k,
                recordings.len(),
            )
        })
        .collect::<Result<Vec<_>>>()?;
    let mut ingested = Vec::with_capacity(recordings.len());
    if recordings.len() == 1 {
        // One recording: read with its progress bar.
        super::go_on(observer)?;
        let mut bar = observer.reading(&recordings[0]);
        let states = ingest_file(
            &recordings[0],
            (rig_path, &rig_file),
            &setups[0],
            &request.read,
            bar.as_mut().map(|b| b.as_mut() as &mut dyn FnMut(u64)),
        )?;
        if let Some(setup) = setups.into_iter().next() {
            ingested.push((states, setup));
        }
    } else {
        // Several: conditioned in parallel (each recording's chain is its
        // own; the results are the same as one after the other), the first
        // error in input order reported.
        use rayon::prelude::*;
        super::go_on(observer)?;
        observer.stage(&format!(
            "conditioning {} recordings in parallel",
            recordings.len()
        ));
        let states = recordings
            .par_iter()
            .zip(&setups)
            .map(|(path, setup)| {
                ingest_file(path, (rig_path, &rig_file), setup, &request.read, None)
            })
            .collect::<Vec<Result<States>>>();
        for (s, setup) in states.into_iter().zip(setups) {
            ingested.push((s?, setup));
        }
        super::go_on(observer)?;
    }
    let mut model = identify::fit_recordings(&ingested, &request.options)?;
    let conditioning = std::mem::take(&mut model.provenance.conditioning);
    model.provenance = hashing.join().expect("the hashing thread does not panic")?;
    model.provenance.conditioning = conditioning;
    Ok(Identified {
        model,
        rig_file,
        recordings: ingested,
    })
}

/// `identify RECORDING… --rig rig.toml --out models/NAME.json`.
///
/// # Errors
/// [`Error`] naming the file, stage or fit at fault; the model file is not
/// written then.
pub fn identify(
    recordings: &[PathBuf],
    rig_path: &Path,
    request: &IdentifyRequest,
    out: &Path,
    observer: &mut dyn Observer,
) -> Result<FrictionModel> {
    let identified = identify_files(recordings, rig_path, request, observer)?;
    write_identified(out, &identified, &request.options)?;
    Ok(identified.model)
}

/// `fit STATES --rig rig.toml --out models/NAME.json`: fits a states table
/// written by `ingest`.
///
/// # Errors
/// [`Error`] naming the file, column or fit at fault.
pub fn fit(
    states_path: &Path,
    rig_path: &Path,
    request: &IdentifyRequest,
    out: &Path,
) -> Result<FrictionModel> {
    let (file, rig) = load_rig(rig_path)?;
    let df = crate::table::read(states_path)?;
    let col = |name: &str| f64_column(&df, name, states_path);
    let t = col("t")?;
    let friction = col("friction")?;
    let normal = col("normal")?;
    let v_rel = col("v_rel")?;
    let bad_phase = |row: usize, found: String| crate::table::TableError::Value {
        path: states_path.to_path_buf(),
        column: "phase".into(),
        row,
        message: format!("{found}: expected stick, slip+ or slip-"),
    };
    let phases: Vec<&str> = match df.column("phase") {
        None => return Err(df.missing("phase", states_path).into()),
        Some(Column::Text(v)) => v.iter().map(String::as_str).collect(),
        Some(Column::Str(v)) => v.clone(),
        Some(Column::F64(_)) => return Err(bad_phase(1, "a column that is not text".into()).into()),
    };
    let mut motion = Vec::with_capacity(t.len());
    for (i, p) in phases.into_iter().enumerate() {
        let m = Phase::parse(p)
            .filter(|m| *m != Phase::Open)
            .ok_or_else(|| bad_phase(i + 1, format!("{p:?}")))?;
        motion.push(m);
    }
    if t.len() < 2 {
        return Err(crate::table::TableError::Value {
            path: states_path.to_path_buf(),
            column: "t".into(),
            row: t.len(),
            message: "fewer than two rows".into(),
        }
        .into());
    }
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    let setup = request.setup(&states_path.display().to_string(), &file, &rig, 0, 1)?;
    let g = request.options.guard(&setup.chain, 1.0 / dt);
    let normalise = request.options.quantity == Quantity::Coefficient;
    let pick = |which| {
        let idx = slip_samples_by_event(&motion, which, g);
        BranchPoints {
            time: idx.iter().map(|&(i, _)| t[i]).collect(),
            speed: idx.iter().map(|&(i, _)| v_rel[i].abs()).collect(),
            force: idx
                .iter()
                .map(|&(i, _)| {
                    if normalise {
                        friction[i] / normal[i]
                    } else {
                        friction[i]
                    }
                })
                .collect(),
            event: idx.iter().map(|&(_, e)| e).collect(),
        }
    };
    let points = [Characteristic {
        input: states_path.display().to_string(),
        positive: pick(Phase::SlipPositive),
        negative: pick(Phase::SlipNegative),
    }];
    let (positive, negative, fit) = fit_characteristics(&points, &request.options, g)?;
    let model = FrictionModel {
        quantity: request.options.quantity,
        positive,
        negative,
        fit,
        segments: Default::default(),
        provenance: provenance(&[states_path.to_path_buf()], rig_path, request)?,
        mass_kg: None,
        offset_n: None,
        driven: None,
        dynamic: None,
    };
    write_model(out, &model)?;
    Ok(model)
}

/// Reading a model file from disk with the crate's errors is the
/// application's (the model file's layer parses text, [`FrictionModel::parse`]).
impl FrictionModel {
    /// Reads a model file.
    ///
    /// # Errors
    /// [`crate::Error`]: the file cannot be read, or is not a valid model
    /// file (named by its path).
    pub fn read(path: &Path) -> crate::Result<FrictionModel> {
        let text = crate::error::read_text(path)?;
        FrictionModel::parse(&text).map_err(|e| crate::Error::from(e).at(path))
    }
}
