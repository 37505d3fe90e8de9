//! Friction identification (the seed's Sec. 4.2): conditioned states, the
//! friction and normal forces back-solved from the equations of motion,
//! stick/slip segmentation, and fits of the friction–velocity branches.
//!
//! - [`chain`]: conditioning and back-solving.
//! - [`conditioning`]: the low-pass chosen from the recording's noise and slips.
//! - [`slips`]: slips found as the steps of the displacement's staircase
//!   (slips of a handful of samples in noise), and the recording's verdict.
//! - [`conditioning`]: the low-pass chosen from the recording
//!   (`cutoff_hz = "auto"`), and its smear.
//! - [`segment`]: stick/slip classification, period, breakaway forces.
//! - [`slips`]: stick-slip events as the steps of a noisy staircase.
//! - [`fit`]: least-squares fits of the branch forms, standard errors.
//! - [`output_error`]: fits by simulation: the exact simulator, restarted
//!   at every measured stick, against the measured displacement.
//! - [`select`]: the form of each branch chosen by cross-validation by
//!   cycle, and fits that never report undetermined parameters.
//! - [`statics`]: breakaway forces as data, and their ageing with stick
//!   duration.
//! - [`model_file`]: the fitted model ([`FrictionModel`]) and its file.
//!
//! In memory, from a calibrated recording to a model:
//!
//! ```
//! use std::path::Path;
//! use frictionlab::identify::{self, IdentifyOptions, RecordingSetup};
//! use frictionlab::model::rig::RigFile;
//! # fn main() -> frictionlab::Result<()> {
//! let rig_path = Path::new("recordings/rig.toml");
//! let rig_file = RigFile::read(rig_path)?;
//! let rig = rig_file.physical(rig_path)?;
//! let path = Path::new("recordings/belt_positive.lvm");
//! let recording = frictionlab::acquire::read(path, &Default::default(), None)?;
//! // The first second is the rig at rest: the sensors' offsets.
//! let cal = frictionlab::acquire::calibrate::calibrate(&recording, &rig_file, Some(1.0))?;
//! let mut setup = RecordingSetup::new("belt_positive", rig, &rig_file);
//! setup.tare_s = Some(1.0);
//! let states = identify::ingest(&cal, &setup)?;
//! let model = identify::fit_recordings(&[(states, setup)], &IdentifyOptions::default())?;
//! // The emulated recording's true static force is Ts+ = 3.63 N.
//! let ts = model.positive.as_ref().unwrap().params["ts"];
//! assert!((ts - 3.63).abs() < 0.2, "{ts}");
//! # Ok(())
//! # }
//! ```

pub mod chain;
pub mod conditioning;
pub mod dynamic;
pub mod fit;
pub(crate) mod lsq;
pub mod map;
pub mod model_file;
pub mod motions;
pub mod output_error;
mod refine;
pub mod regime;
pub mod rsf;
use refine::*;
pub mod segment;
pub mod select;
pub mod slips;
pub mod state_law;
pub mod statics;

use std::collections::BTreeMap;

use serde::Serialize;

pub use chain::{BranchPoints, ChainError, ChainSettings, States};
pub use fit::{FitError, FitOptions, Form};
pub use map::fit_steady_points;
pub use model_file::{
    FitSummary, FittedBranch, FrictionModel, ModelFile, Provenance, Quantity, RecordingFit,
    SegmentSummary, StaticLimit, StderrKind,
};
pub use select::{FormChoice, Selection};

use crate::acquire::calibrate::Calibrated;
use crate::model::form::Role;
use crate::model::laws::Branch;
use crate::model::rig::{PhysicalRig, RigFile};
use crate::model::Phase;
use fit::{BranchData, BranchFit};

/// Why identification failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IdentifyError {
    /// No recordings to identify from.
    #[error("no recordings given")]
    NoRecordings,
    /// No recording had enough slip samples in either direction.
    #[error("no slip samples in either direction: nothing to fit")]
    NothingToFit,
    /// No recording shows stick-slip, and none has slip samples to fit.
    #[error("no stick-slip to fit: {verdicts}")]
    NoStickSlip {
        /// Each recording's verdict, `name: verdict`, joined by `; `.
        verdicts: String,
    },
    /// A table of steady points too small for a friction map.
    #[error("no friction map: {notes}")]
    NoMap { notes: String },
    /// The output-error fit failed.
    #[error("output error: {0}")]
    OutputError(#[from] output_error::OutputErrorError),
    /// A back-solved branch that cannot start the simulation.
    #[error("the back-solve's branch cannot start the output-error fit: {0}")]
    Start(String),
    /// Output error fits forces on the rig, not coefficients.
    #[error("the output-error method fits forces: it cannot fit the coefficient F/N (quantity = coefficient)")]
    OutputErrorCoefficient,
    /// Fitting a branch failed.
    #[error("fitting the {branch} branch: {source}")]
    Branch {
        /// `positive` or `negative`.
        branch: &'static str,
        source: FitError,
    },
    /// A fitted branch that is not friction (a force that drives the slip
    /// somewhere, a pole): the data do not support its form.
    #[error(
        "the fitted {branch} branch ({form}) is not friction: {source}; the data do not support \
         this form here, so no model is written (choose another form for this branch)"
    )]
    Unphysical {
        branch: &'static str,
        form: Form,
        source: crate::model::laws::DomainError,
    },
}

/// How one recording was made and is to be conditioned.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingSetup {
    /// The recording's name in the model (its path, for a file).
    pub name: String,
    /// The rig, with this recording's belt speed.
    pub rig: PhysicalRig,
    /// Despiking, filter, differentiator, segmentation.
    pub chain: ChainSettings,
    /// The rig at rest for the first `tare_s` seconds: its offsets were
    /// taken there (by calibration), and those samples are not motion.
    pub tare_s: Option<f64>,
}

impl RecordingSetup {
    /// A recording of `rig` conditioned as `rig_file` says, without tare.
    pub fn new(name: impl Into<String>, rig: PhysicalRig, rig_file: &RigFile) -> RecordingSetup {
        RecordingSetup {
            name: name.into(),
            rig,
            chain: ChainSettings::from_rig(rig_file.conditioning.as_ref()),
            tare_s: None,
        }
    }
}

/// Conditions a calibrated recording: skips the tare period, then
/// despikes, filters, differentiates, back-solves and segments.
///
/// # Errors
/// [`ChainError`] naming the stage that failed.
pub fn ingest(cal: &Calibrated, setup: &RecordingSetup) -> Result<States, ChainError> {
    // The tare period is the rig at rest with the belt stopped: not part
    // of the motion to identify.
    let skipped;
    let cal = match setup.tare_s {
        Some(tare) => {
            skipped = cal.skip((tare / cal.dt_s).round() as usize);
            &skipped
        }
        None => cal,
    };
    chain::states(cal, &setup.rig, &setup.chain)
}

/// How the law's parameters are found.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Least squares on the friction force back-solved from the filtered,
    /// differentiated signals.
    #[default]
    BackSolve,
    /// The back-solve's fit refined by simulation: the exact simulator,
    /// restarted at every measured stick onset, against the measured
    /// (unfiltered) displacement ([`output_error`]).
    OutputError,
}

/// What to fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IdentifyOptions {
    /// Back-solve, or output error started from the back-solve.
    pub method: Method,
    /// Form of the positive branch (v_rel > 0), or `auto`.
    pub positive: FormChoice,
    /// Form of the negative branch, or `auto`.
    pub negative: FormChoice,
    /// Fit the force, or the coefficient F/N.
    pub quantity: Quantity,
    /// Slip samples skipped next to each stick/slip boundary (default:
    /// half a period of the filter cutoff).
    pub guard_samples: Option<usize>,
    pub fit: FitOptions,
    /// Per branch (positive, negative), the candidates `auto` passes over:
    /// those a later stage refused ([`fit_recordings`] fills it in).
    #[serde(skip)]
    pub refused: [select::FormSet; 2],
}

impl Default for IdentifyOptions {
    /// The seed's forms: linear T+, double-exponential T−, in forces.
    fn default() -> IdentifyOptions {
        IdentifyOptions {
            method: Method::BackSolve,
            positive: FormChoice::Form(crate::model::form::PAPER_POSITIVE),
            negative: FormChoice::Form(crate::model::form::PAPER_NEGATIVE),
            quantity: Quantity::Force,
            guard_samples: None,
            fit: FitOptions::default(),
            refused: [select::FormSet::default(); 2],
        }
    }
}

impl IdentifyOptions {
    /// The guard for a recording conditioned by `chain` at `sample_rate_hz`.
    pub fn guard(&self, chain: &ChainSettings, sample_rate_hz: f64) -> usize {
        self.guard_samples
            .unwrap_or_else(|| chain.guard_samples(sample_rate_hz))
    }

    /// The guard for conditioned `states`: the option's, or the smear of
    /// the filter they were conditioned with.
    pub fn guard_for(&self, states: &States) -> usize {
        self.guard_samples.unwrap_or(states.smear_samples)
    }
}

/// The friction–velocity points of one recording, both slip directions:
/// (|v_rel|, force or F/N).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Characteristic {
    /// The recording's name.
    pub input: String,
    pub positive: BranchPoints,
    pub negative: BranchPoints,
}

/// A branch needs at least this many points from a recording, and 2 % of
/// that recording's slip points: a few samples of the other direction (the
/// filtered velocity overshooting the belt's at a transition) are ringing,
/// not a branch.
const MIN_BRANCH_POINTS: usize = 50;

impl Characteristic {
    /// The slip points of `states` away from transitions by `guard`
    /// samples; a direction with too few points (ringing at transitions,
    /// not a branch) is left empty.
    pub fn of(states: &States, input: &str, guard: usize, quantity: Quantity) -> Characteristic {
        let mut positive = chain::branch_points(states, Phase::SlipPositive, guard, quantity);
        let mut negative = chain::branch_points(states, Phase::SlipNegative, guard, quantity);
        let total = positive.len() + negative.len();
        let enough = |n: usize| n >= MIN_BRANCH_POINTS && 50 * n >= total;
        if !enough(positive.len()) {
            positive = BranchPoints::default();
        }
        if !enough(negative.len()) {
            negative = BranchPoints::default();
        }
        Characteristic {
            input: input.to_string(),
            positive,
            negative,
        }
    }

    /// No points: a recording that gives none.
    pub fn empty(input: &str) -> Characteristic {
        Characteristic {
            input: input.to_string(),
            positive: BranchPoints::default(),
            negative: BranchPoints::default(),
        }
    }
}

/// Both fitted branches and the fit's statistics.
pub type Branches = (Option<FittedBranch>, Option<FittedBranch>, FitSummary);

/// Fits both branches to the points of several recordings. Each
/// recording's points are weighted by 1/σ², σ its residual RMS about a
/// first unweighted fit (the noise level of that recording).
///
/// # Errors
/// [`IdentifyError::NothingToFit`] when no recording has slip points, or
/// the failure of a branch fit.
pub fn fit_characteristics(
    points: &[Characteristic],
    options: &IdentifyOptions,
    guard_samples: usize,
) -> Result<Branches, IdentifyError> {
    let mut weights = vec![1.0; points.len()];
    let mut fitted: [Option<FittedBranch>; 2] = [None, None];
    let mut total_sq = 0.0;
    let mut total_n = 0;
    for pass in 0..2 {
        let fit = fit_pass(points, options, &weights)?;
        fitted = fit.fitted;
        total_sq = fit.total_sq;
        total_n = fit.total_n;
        if pass == 0 && points.len() > 1 {
            reweight(&mut weights, &fit.residual_sq, &fit.residual_n);
        } else {
            break;
        }
    }
    let [positive, negative] = fitted;
    if positive.is_none() && negative.is_none() {
        return Err(IdentifyError::NothingToFit);
    }
    let recordings = points
        .iter()
        .zip(&weights)
        .map(|(p, &w)| RecordingFit {
            input: p.input.clone(),
            weight: w,
            positive_points: p.positive.len(),
            negative_points: p.negative.len(),
            tare_s: None,
            belt_speed_m_per_s: None,
        })
        .collect();
    Ok((
        positive,
        negative,
        FitSummary::new(
            (total_sq / total_n.max(1) as f64).sqrt(),
            total_n,
            guard_samples,
            recordings,
        ),
    ))
}

/// One pass of the fit of both branches: the branches, and their squared
/// residuals and counts per recording and in all.
struct Pass {
    fitted: [Option<FittedBranch>; 2],
    residual_sq: Vec<f64>,
    residual_n: Vec<usize>,
    total_sq: f64,
    total_n: usize,
}

/// One branch's points of every recording, pooled: speeds, forces, each
/// point's weight (its recording's), its recording and its slip event.
struct Pooled {
    speed: Vec<f64>,
    force: Vec<f64>,
    weight: Vec<f64>,
    owner: Vec<usize>,
    event: Vec<usize>,
}

impl Pooled {
    /// The `positive` (or negative) branch's points of every recording,
    /// with the recordings' `weights`; events numbered across recordings,
    /// so that cross-validation holds out whole cycles of every recording.
    fn of(points: &[Characteristic], weights: &[f64], positive: bool) -> Pooled {
        let (mut speed, mut force, mut weight, mut owner, mut event) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut first_event = 0;
        for (k, p) in points.iter().enumerate() {
            let b = if positive { &p.positive } else { &p.negative };
            speed.extend_from_slice(&b.speed);
            force.extend_from_slice(&b.force);
            weight.extend(std::iter::repeat_n(weights[k], b.len()));
            owner.extend(std::iter::repeat_n(k, b.len()));
            event.extend(b.event.iter().map(|e| first_event + e));
            first_event += b.event.iter().max().map_or(0, |m| m + 1);
        }
        Pooled {
            speed,
            force,
            weight,
            owner,
            event,
        }
    }
}

/// Fits both branches to the points of every recording, weighted by
/// `weights`.
fn fit_pass(
    points: &[Characteristic],
    options: &IdentifyOptions,
    weights: &[f64],
) -> Result<Pass, IdentifyError> {
    let forms = [
        ("positive", options.positive, true),
        ("negative", options.negative, false),
    ];
    let mut pass = Pass {
        fitted: [None, None],
        residual_sq: vec![0.0; points.len()],
        residual_n: vec![0usize; points.len()],
        total_sq: 0.0,
        total_n: 0,
    };
    for (slot, (name, form, positive)) in forms.into_iter().enumerate() {
        let pooled = Pooled::of(points, weights, positive);
        let (speed, force, owner) = (&pooled.speed, &pooled.force, &pooled.owner);
        if speed.is_empty() {
            continue;
        }
        let data = BranchData {
            speed,
            force,
            weight: (points.len() > 1).then_some(pooled.weight.as_slice()),
        };
        let (fit, selection) = fit_branch_form(
            &data,
            &pooled.event,
            form,
            slot,
            options,
            &select::candidates(),
        )
        .map_err(|source| IdentifyError::Branch {
            branch: name,
            source,
        })?;
        for i in 0..speed.len() {
            let r = force[i] - fit.eval(speed[i]);
            pass.residual_sq[owner[i]] += r * r;
            pass.residual_n[owner[i]] += 1;
            pass.total_sq += r * r;
            pass.total_n += 1;
        }
        let mut record = FittedBranch::of(&fit);
        if let Some(sel) = &selection {
            if sel.requested != "auto" {
                record
                    .warnings
                    .push(select::fallback_warning(sel, fit.form, false));
            }
        }
        record.selection = selection;
        pass.fitted[slot] = Some(record);
    }
    Ok(pass)
}

/// The fit of one branch (`slot` 0 positive, 1 negative) to `data`: the
/// form chosen by cross-validation over the slip events `event`, or the
/// form asked for (with its fallbacks' notes as the selection).
pub(super) fn fit_branch_form(
    data: &BranchData<'_>,
    event: &[usize],
    form: FormChoice,
    slot: usize,
    options: &IdentifyOptions,
    candidates: &[Form],
) -> Result<(BranchFit, Option<select::Selection>), FitError> {
    Ok(match form {
        FormChoice::Auto => {
            let (fit, sel) = select::choose_form_from(
                data,
                event,
                &options.fit,
                options.refused[slot],
                candidates,
            )?;
            (fit, Some(sel))
        }
        FormChoice::Form(form) => {
            let (fit, notes) = select::fit_meaningful(form, data, &options.fit)?;
            let selection = (!notes.is_empty()).then(|| select::Selection {
                requested: form.name().to_string(),
                folds: 0,
                scores: Vec::new(),
                reason: notes.join("; "),
            });
            (fit, selection)
        }
    })
}

/// Each recording's weight: 1/σ² relative to the least σ², σ² its mean
/// squared residual (1 for a recording without residuals).
fn reweight(weights: &mut [f64], residual_sq: &[f64], residual_n: &[usize]) {
    let var: Vec<f64> = residual_sq
        .iter()
        .zip(residual_n)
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
}

/// What segmentation found in `states`, as the model file keeps it, with
/// the samples each slip gives a fit guarded by `guard` samples.
pub fn segment_summary(states: &States, guard: usize) -> SegmentSummary {
    let s = &states.segmentation;
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    // The slips the staircase confirms (all runs when it confirms none:
    // a recording of long, smooth slips, or too short to search).
    let any_confirmed = s.events.iter().any(|e| e.confirmed);
    let mut per_event: Vec<usize> = s
        .events
        .iter()
        .filter(|e| e.confirmed || !any_confirmed)
        .map(|e| e.fit_samples(guard))
        .collect();
    per_event.sort_unstable();
    let fit_samples = (!per_event.is_empty()).then(|| model_file::EventSamples {
        events: per_event.len(),
        min: per_event[0],
        median: per_event[per_event.len() / 2],
        max: per_event[per_event.len() - 1],
        total: per_event.iter().sum(),
        unconfirmed: if any_confirmed {
            s.events.iter().filter(|e| !e.confirmed).count()
        } else {
            0
        },
    });
    let staircase = states.slips.as_ref().map(|f| {
        let mut d: Vec<usize> = f.events.iter().map(|e| e.duration()).collect();
        d.sort_unstable();
        model_file::StaircaseSummary {
            events: f.events.len(),
            searched_samples: states.slips_searched,
            spikes: f.spikes_rejected(),
            stick_velocity_m_per_s: f.stick_velocity_m_per_s,
            stick_velocity_sd_m_per_s: f.stick_velocity_sd_m_per_s,
            sigma_m: f.sigma_m,
            duration_samples: if d.is_empty() {
                [0; 3]
            } else {
                [d[0], d[d.len() / 2], d[d.len() - 1]]
            },
        }
    });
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
        verdict: states.slips.as_ref().map(|f| verdict_text(&f.verdict)),
        staircase,
        fit_samples,
        statics_positive: statics::summarise(
            &s.stick_before_positive_s,
            &s.breakaway_positive,
            &s.breakaway_positive_t_s,
        ),
        statics_negative: statics::summarise(
            &s.stick_before_negative_s,
            &s.breakaway_negative,
            &s.breakaway_negative_t_s,
        ),
        warnings: states.warnings.clone(),
        regime: None,
        regime_evidence: None,
        sliding_friction_n: None,
        sliding_speed_m_per_s: None,
        sliding_coefficient: None,
        sliding_averaging: None,
    }
}

/// The regime of a recording made as `setup` says ([`regime::assess`] at
/// its surface's speed, the tare's samples left out).
pub fn assess_recording(states: &States, setup: &RecordingSetup) -> regime::Assessment {
    let start = states.t.first().copied().unwrap_or(0.0);
    let skip = setup.tare_s.map_or(0, |tare| {
        states.t.iter().take_while(|&&t| t < start + tare).count()
    });
    regime::assess(states, setup.rig.belt_speed_m_per_s, skip)
}

/// [`segment_summary`] with the recording's regime and, when it slides,
/// its sliding friction ([`assess_recording`]).
pub fn recording_summary(states: &States, setup: &RecordingSetup, guard: usize) -> SegmentSummary {
    let mut summary = segment_summary(states, guard);
    let a = assess_recording(states, setup);
    summary.regime = Some(a.regime);
    summary.regime_evidence = Some(a.evidence);
    if let Some(s) = a.sliding {
        summary.sliding_friction_n = Some(s.force_n);
        summary.sliding_speed_m_per_s = Some(s.speed_m_per_s);
        summary.sliding_coefficient = s.coefficient;
        summary.sliding_averaging = Some(model_file::Averaging {
            samples: s.samples,
            effective_samples: s.effective_samples,
            block_samples: s.block_samples,
        });
    }
    summary
}

/// A verdict as the model file and the terminal say it.
pub fn verdict_text(verdict: &slips::Verdict) -> String {
    match verdict {
        slips::Verdict::StickSlip => "stick-slip".to_string(),
        slips::Verdict::Stuck { reason } => format!("stuck: {reason}"),
        slips::Verdict::SteadySliding { reason } => format!("steady sliding: {reason}"),
        slips::Verdict::NoMotion { reason } => format!("no motion: {reason}"),
    }
}

/// Identifies one friction model from conditioned recordings of one rig,
/// each with its setup (name, rig with its belt speed, tare, chain).
///
/// The model's provenance names the recordings and the options; inputs
/// that came from files get their hashes from the caller
/// ([`crate::app::identify`] fills them in).
///
/// # Errors
/// [`IdentifyError`]: no recordings, no slip points, or a branch fit that
/// failed.
pub fn fit_recordings(
    recordings: &[(States, RecordingSetup)],
    options: &IdentifyOptions,
) -> Result<FrictionModel, IdentifyError> {
    // A form `auto` chose that a later stage refuses (output error or the
    // domain check makes it unphysical) is dropped and the choice made
    // again without it, saying so; a form asked for by name is not
    // replaced.
    let mut options = *options;
    let mut dropped: [Vec<String>; 2] = [Vec::new(), Vec::new()];
    loop {
        match fit_recordings_once(recordings, &options) {
            Err(IdentifyError::Unphysical {
                branch,
                form,
                source,
            }) => {
                let d = usize::from(branch == "negative");
                let choice = if d == 0 {
                    options.positive
                } else {
                    options.negative
                };
                if choice != FormChoice::Auto || options.refused[d].contains(form) {
                    return Err(IdentifyError::Unphysical {
                        branch,
                        form,
                        source,
                    });
                }
                options.refused[d] = options.refused[d].with(form);
                dropped[d].push(format!(
                    "auto: {form} dropped, its fit is not friction ({source}); the next candidate kept"
                ));
            }
            Ok(mut model) => {
                for (d, notes) in dropped.into_iter().enumerate() {
                    let branch = if d == 0 {
                        model.positive.as_mut()
                    } else {
                        model.negative.as_mut()
                    };
                    if let Some(b) = branch {
                        b.warnings.extend(notes);
                    }
                }
                return Ok(model);
            }
            Err(e) => return Err(e),
        }
    }
}

/// [`fit_recordings`] once, with the options' refused candidates.
fn fit_recordings_once(
    recordings: &[(States, RecordingSetup)],
    options: &IdentifyOptions,
) -> Result<FrictionModel, IdentifyError> {
    if recordings.is_empty() {
        return Err(IdentifyError::NoRecordings);
    }
    let mut points = Vec::with_capacity(recordings.len());
    let mut segments = BTreeMap::new();
    let mut guard_used = 0;
    let mut conditioning = BTreeMap::new();
    for (states, setup) in recordings {
        let guard = options.guard_for(states);
        guard_used = guard;
        let summary = recording_summary(states, setup, guard);
        // A recording that slides (or creeps, or sticks) gives its steady
        // point, not slip points: its samples all "slip" at one speed.
        points.push(if summary.regime.is_some_and(|r| r.sticks_and_slips()) {
            Characteristic::of(states, &setup.name, guard, options.quantity)
        } else {
            Characteristic::empty(&setup.name)
        });
        segments.insert(setup.name.clone(), summary);
        if let Some(choice) = &states.filter {
            conditioning.insert(setup.name.clone(), choice.clone());
        }
    }
    let (positive, negative, mut fit) = match fit_characteristics(&points, options, guard_used) {
        Err(IdentifyError::NothingToFit) => {
            let steady = map::steady_points(&segments, options.quantity);
            // Every recording has its answer: its steady point where it
            // slides, else its regime (creep, stuck) in the segments. Only
            // recordings said to stick and slip without slips to fit fail.
            let answered = segments
                .values()
                .all(|s| s.regime.is_some_and(|r| !r.sticks_and_slips()));
            if steady.is_empty() && !answered {
                return Err(map::no_stick_slip(recordings));
            }
            return map::sliding_model(
                recordings,
                &steady,
                segments,
                conditioning,
                options,
                guard_used,
            );
        }
        other => other?,
    };
    let steady = map::steady_points(&segments, options.quantity);
    if !steady.is_empty() {
        fit.notes.push(format!(
            "{} recording(s) slide without sticking: their friction at their speed is a steady point (segments.<recording>.sliding_friction_n), and the branches are fitted to the slips of the others",
            steady.len()
        ));
        fit.steady_points = steady;
    }
    for (r, (_, setup)) in fit.recordings.iter_mut().zip(recordings) {
        r.tare_s = setup.tare_s;
        r.belt_speed_m_per_s = Some(setup.rig.belt_speed_m_per_s);
    }
    let (positive, negative) = match options.method {
        Method::BackSolve => (positive, negative),
        Method::OutputError => {
            refine_by_simulation(recordings, &segments, options, positive, negative, &mut fit)?
        }
    };
    let (positive, negative) = if options.quantity == Quantity::Force {
        (
            with_measured_static(positive, &segments, &fit, true),
            with_measured_static(negative, &segments, &fit, false),
        )
    } else {
        (positive, negative)
    };
    for (branch, sign, b) in [("positive", 1.0, &positive), ("negative", -1.0, &negative)] {
        let Some(b) = b else { continue };
        let law = b
            .branch()
            .map_err(|e| IdentifyError::Start(e.to_string()))?;
        law.check_domain(sign, b.speed_range[1])
            .map_err(|source| IdentifyError::Unphysical {
                branch,
                form: b.form,
                source,
            })?;
    }
    Ok(assemble(
        recordings,
        options,
        [positive, negative],
        fit,
        segments,
        conditioning,
    ))
}

/// The model of `recordings` from its parts, with its provenance.
pub(super) fn assemble(
    recordings: &[(States, RecordingSetup)],
    options: &IdentifyOptions,
    [positive, negative]: [Option<FittedBranch>; 2],
    fit: FitSummary,
    segments: BTreeMap<String, SegmentSummary>,
    conditioning: BTreeMap<String, conditioning::FilterChoice>,
) -> FrictionModel {
    FrictionModel {
        quantity: options.quantity,
        positive,
        negative,
        fit,
        segments,
        provenance: Provenance {
            input: recordings.iter().map(|(_, s)| s.name.clone()).collect(),
            sha256: Vec::new(),
            rig: String::new(),
            rig_sha256: String::new(),
            settings: serde_json::to_value(options).unwrap_or_default(),
            version: format!("frictionlab {}", env!("CARGO_PKG_VERSION")),
            conditioning,
        },
        mass_kg: None,
        offset_n: None,
        driven: None,
        dynamic: None,
    }
}

/// The breakaways of one direction over every recording's sticks.
fn measured_breakaways(
    segments: &BTreeMap<String, SegmentSummary>,
    positive: bool,
) -> Option<statics::Spread> {
    statics::pooled(segments.values().filter_map(|seg| {
        if positive {
            seg.statics_positive.as_ref()
        } else {
            seg.statics_negative.as_ref()
        }
    }))
}

/// The fewest breakaways whose mean may stand for a branch's stick limit.
const MIN_BREAKAWAYS_FOR_LIMIT: usize = 3;

/// The branch with what the static limits of its direction say of its
/// static value ([`statics::check_static`]): a stick limit of its own when
/// the curve meets zero slip short of them, a warning when beyond them.
/// The static limits are the cycles' that output error fitted when it
/// fitted one per cycle (what its simulations stuck up to), else the
/// measured breakaways.
fn with_measured_static(
    branch: Option<FittedBranch>,
    segments: &BTreeMap<String, SegmentSummary>,
    fit: &FitSummary,
    positive: bool,
) -> Option<FittedBranch> {
    let mut b = branch?;
    let cycles =
        fit.cycle_static_limits
            .as_ref()
            .and_then(|c| if positive { c.positive } else { c.negative });
    let (limits, source) = match cycles {
        Some(c) => (Some(c), "output-error cycles"),
        None => (measured_breakaways(segments, positive), "breakaways"),
    };
    let (Some(limits), Ok(law)) = (limits, b.branch()) else {
        return Some(b);
    };
    if limits.count < MIN_BREAKAWAYS_FOR_LIMIT {
        return Some(b);
    }
    let sign = if positive { 1.0 } else { -1.0 };
    match statics::check_static(&law, sign, &limits, source) {
        statics::StaticCheck::Agrees => {}
        statics::StaticCheck::Gap(limit) => b.static_limit = Some(limit),
        statics::StaticCheck::Above(warning) => b.warnings.push(warning),
    }
    Some(b)
}

/// The output-error start from the back-solved `law`: as it is, unless
/// its static value is outside the reach (a factor `reach`, the scan's) of
/// the `measured` mean breakaway force (same sign); then with the measured
/// value as its static value. A
/// back-solve that bends its curve near zero slip, where the guarded slips
/// give few points, can put the static value far from any breakaway, and
/// a start that never breaks away has no gradient to follow.
///
/// A double exponential's decay speeds below its offset `v0` are raised to
/// `v0` first (its value at `v0` kept): the back-solve saw no speed below
/// `v0`, and the simulated slips start from zero slip, where such a decay
/// puts the curve e^(v0/t) times its amplitude away, beyond any breakaway
/// (seen: e^23 on a stiff twin, whose simulated block then never slips).
fn reachable_start(law: Branch, measured: f64, reach: f64) -> Branch {
    let form = law.form();
    let law = match form.origin(&law.slices().1) {
        Some(v0) if v0 > 0.0 => {
            let (mut fitted, fixed) = law.slices();
            for t in form.fitted_with(Role::DecaySpeed) {
                fitted[t] = fitted[t].max(v0);
            }
            Branch::from_slices(form, &fitted, &fixed).unwrap_or(law)
        }
        _ => law,
    };
    let ts = law.static_value();
    let ratio = ts / measured;
    if ratio.is_finite() && ratio > 0.0 && (1.0 / reach..=reach).contains(&ratio) {
        return law;
    }
    // Every form's static value is its first fitted parameter.
    let (mut fitted, fixed) = law.slices();
    fitted[0] = measured;
    Branch::from_slices(law.form(), &fitted, &fixed).unwrap_or(law)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::form::{double_exponential, linear, stribeck};

    /// The back-solve's double exponential of a stiff twin (its fast decay
    /// 23 times below its offset v0): as output error's start, its decay
    /// speeds are raised to v0, its value at v0 kept, and at zero slip it
    /// is then within e (2.72) times its amplitudes of ts, where before it
    /// was e^23 times.
    #[test]
    fn a_start_has_no_decay_below_its_offset() {
        let (ts, a1, t1, a2, t2, v0) = (-0.0746, -0.0038, 4.57e-5, -0.0042, 3.0e-3, 1.063e-3);
        let law = double_exponential::branch(ts, a1, t1, a2, t2, v0);
        assert!(law.eval(0.0).0.abs() > 1e6);
        let start = reachable_start(law, -0.099, 1.5);
        let (Some(s1), Some(s2)) = (start.get("t1"), start.get("t2")) else {
            panic!("{start:?}");
        };
        assert_eq!((s1, s2), (v0, t2));
        let at_v0 = ts + a1 + a2;
        assert!((start.eval(v0).0 - at_v0).abs() < 1e-15);
        let at_zero = ts + a1 * std::f64::consts::E + a2 * (v0 / t2).exp();
        assert!((start.eval(0.0).0 - at_zero).abs() < 1e-15);
        // Its static value (ts) is within the scan's reach of the
        // breakaways, so it is kept; one beyond is replaced by the mean
        // breakaway.
        assert_eq!(start.static_value(), ts);
        let far = reachable_start(law, -0.2, 1.5);
        assert_eq!(far.static_value(), -0.2);
    }

    #[test]
    fn richer_forms_are_tried_between_the_one_asked_for_and_the_fallback() {
        use crate::model::form::negative_slope;
        let (de, st, ns, li) = (
            double_exponential::FORM,
            stribeck::FORM,
            negative_slope::FORM,
            linear::FORM,
        );
        // The double exponential is in the chain, but cannot start from
        // the simpler curve's two values: the caller passes it over.
        assert_eq!(forms_to_try(de, li), [de, st]);
        assert!(start_of(de, &linear::branch(1.0, 0.5, 1.0), 1.0).is_none());
        assert!(start_of(st, &linear::branch(1.0, 0.5, 1.0), 1.0).is_some());
        assert_eq!(forms_to_try(st, li), [st]);
        assert_eq!(forms_to_try(ns, li), [ns]);
        assert_eq!(forms_to_try(de, st), [de]);
        assert!(forms_to_try(li, li).is_empty());
        // Not a fallback of the form asked for (`auto` chose it, say).
        assert!(forms_to_try(st, ns).is_empty());
        // The starts keep the line's force at zero slip and at its top
        // speed (the negative slope exactly; Stribeck as its level).
        let line = linear::branch(-1.0, -0.8, 0.01);
        let s = start_of(st, &line, 0.01).unwrap();
        assert_eq!(s, stribeck::branch(-1.0, -0.8, 0.01 / 3.0));
        let n = start_of(ns, &line, 0.01).unwrap();
        assert!((n.eval(0.0).0 + 1.0).abs() < 1e-15);
        assert!((n.eval(0.01).0 + 0.8).abs() < 1e-12);
        assert!(start_of(li, &line, 0.01).is_none());
    }
}
