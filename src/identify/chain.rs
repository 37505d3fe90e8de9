//! From a calibrated recording to the states of the rig and the forces on
//! the block: conditioning (despiking, zero-phase elliptic filtering,
//! differentiation), back-solving the block's equation for the friction
//! force and the normal force (MODEL.md, physical form), the angle body's
//! residual as a check, and the stick/slip classification.

use serde::Serialize;

use super::conditioning::{ConditioningError, FilterChoice, FilterSettings};
use super::model_file::Quantity;
use super::segment::{classify, summarise, SegmentSettings, Segmentation, SlipRun};
use super::slips::{
    detect_slips, SlipDirection, SlipError, SlipEvent, SlipSettings, Slips, Verdict,
};
use crate::acquire::calibrate::Calibrated;
use crate::condition::ConditionError;
use crate::model::rig::{Auto, Conditioning, Despike, Differentiator, FilterSpec, PhysicalRig};
use crate::model::Phase;

mod filtering;

use filtering::{despike, displacement, Conditioned, ConditionedLeg, Filtered};

/// Errors of the identification chain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ChainError {
    /// Too few samples to condition.
    #[error("{samples} samples are too few to condition; at least {needed} are needed")]
    TooShort { samples: usize, needed: usize },
    /// A two-dof rig recording without its angle channel.
    #[error("a two-dof rig needs the angle channel")]
    NoAngleChannel,
    /// Conditioning one signal failed.
    #[error("conditioning the {signal}: {source}")]
    Condition {
        /// `displacement` or `angle`.
        signal: &'static str,
        source: ConditionError,
    },
    /// Searching the displacement for slips failed.
    #[error(transparent)]
    Slips(#[from] SlipError),
    /// Choosing the filter from the recording failed.
    #[error("choosing the filter: {0}")]
    Conditioning(#[from] ConditioningError),
    /// A reading so far outside the rest of its signal that it cannot be a
    /// measurement (a corrupt sample, a sensor fault).
    #[error(
        "the {signal} at t = {t_s} s is {value:e} m, {ratio:.1e} times the span of the rest of \
         the recording ({lo:e} … {hi:e} m, 0.1st to 99.9th percentile): a corrupt sample or a \
         sensor fault, not motion; give the channel a range_volts in the rig file and drop the \
         readings outside it, or cut the recording"
    )]
    Outlier {
        /// `displacement` or `angle`.
        signal: &'static str,
        t_s: f64,
        value: f64,
        ratio: f64,
        lo: f64,
        hi: f64,
    },
    /// A computed quantity is not finite: the chain does not write it.
    #[error(
        "the {quantity} is {value} at t = {t_s} s ({count} such samples); the recording's \
         values or the rig's constants overflow the computation"
    )]
    NotFinite {
        quantity: &'static str,
        t_s: f64,
        value: f64,
        count: usize,
    },
}

/// How far beyond the 0.1st–99.9th percentile span of its signal a reading
/// may stand: real motion, drift and even spikes of a bad sensor stay
/// within a few spans; a reading 10⁴ spans away is a corrupt sample.
const OUTLIER_SPANS: f64 = 1e4;

/// Refuses a signal with a reading [`OUTLIER_SPANS`] beyond the span of its
/// 0.1st–99.9th percentiles.
fn check_outliers(
    signal: &'static str,
    values: &[f64],
    t0_s: f64,
    dt: f64,
) -> Result<(), ChainError> {
    if values.len() < 1000 {
        return Ok(());
    }
    let mut sorted = values.to_vec();
    let k = sorted.len() / 1000;
    let (_, &mut lo, rest) = sorted.select_nth_unstable_by(k, f64::total_cmp);
    let hi_k = rest.len() - 1 - k;
    let hi = *rest.select_nth_unstable_by(hi_k, f64::total_cmp).1;
    let span = hi - lo;
    if span.is_nan() || span <= 0.0 {
        return Ok(());
    }
    let distance = |v: f64| (v - hi).max(lo - v);
    let (i, &value) = values
        .iter()
        .enumerate()
        .max_by(|a, b| distance(*a.1).total_cmp(&distance(*b.1)))
        .expect("at least 1000 values");
    let ratio = distance(value) / span;
    if ratio > OUTLIER_SPANS {
        return Err(ChainError::Outlier {
            signal,
            t_s: t0_s + i as f64 * dt,
            value,
            ratio,
            lo,
            hi,
        });
    }
    Ok(())
}

/// Refuses a computed quantity with a value that is not finite.
fn check_finite(
    quantity: &'static str,
    values: &[f64],
    t0_s: f64,
    dt: f64,
) -> Result<(), ChainError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(ChainError::NotFinite {
            quantity,
            t_s: t0_s + i as f64 * dt,
            value: values[i],
            count: values.iter().filter(|v| !v.is_finite()).count(),
        }),
    }
}

/// The fewest samples the chain conditions.
const MIN_SAMPLES: usize = 8;

/// Samples of the staircase probe (about 33 s at 1 kHz).
const PROBE_SAMPLES: usize = 1 << 15;

/// How signals are conditioned before differentiation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChainSettings {
    pub despike: Option<Despike>,
    pub filter: Option<FilterSpec>,
    pub differentiator: Differentiator,
    pub segment: SegmentSettings,
    /// Slip detection on the displacement (the staircase detector).
    pub slips: SlipSettings,
}

impl ChainSettings {
    /// The rig file's `[conditioning]` (central differences and no filter
    /// when it has none).
    pub fn from_rig(conditioning: Option<&Conditioning>) -> ChainSettings {
        ChainSettings {
            despike: conditioning.and_then(|c| c.despike.clone()),
            filter: conditioning.and_then(|c| c.filter.clone()),
            differentiator: conditioning
                .and_then(|c| c.differentiator.clone())
                .unwrap_or(Differentiator::Central),
            segment: SegmentSettings::default(),
            slips: SlipSettings::default(),
        }
    }

    /// Samples near a stick/slip boundary that an explicit filter smears:
    /// half a period of the cutoff, at least two samples. A cutoff chosen
    /// from the data brings its own, measured smear
    /// ([`FilterChoice::smear_samples`]), which [`States::smear_samples`]
    /// holds.
    pub fn guard_samples(&self, sample_rate_hz: f64) -> usize {
        let smear = match &self.filter {
            Some(FilterSpec::Elliptic {
                cutoff_hz: Auto::Value(cutoff_hz),
                ..
            }) => 0.5 * sample_rate_hz / cutoff_hz,
            _ => 1.0,
        };
        (smear.ceil() as usize).max(2)
    }

    /// The settings with the filter's cutoff replaced by `cutoff` (an
    /// elliptic low-pass with the default ripple and attenuation when the
    /// rig file has no filter).
    pub fn with_cutoff(mut self, cutoff: Auto<f64>) -> ChainSettings {
        self.filter = Some(match self.filter {
            Some(FilterSpec::Elliptic {
                order,
                ripple_db,
                attenuation_db,
                ..
            }) => FilterSpec::Elliptic {
                order,
                ripple_db,
                attenuation_db,
                cutoff_hz: cutoff,
            },
            None => FilterSpec::Elliptic {
                order: Auto::Auto,
                ripple_db: FilterSettings::default().ripple_db,
                attenuation_db: FilterSettings::default().attenuation_db,
                cutoff_hz: cutoff,
            },
        });
        self
    }
}

/// The rig's states and forces, sample by sample (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct States {
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
    /// Leg displacement of the angle body y = r·φ and its derivatives
    /// (two-dof rigs).
    pub y: Option<Vec<f64>>,
    pub vy: Option<Vec<f64>>,
    pub ay: Option<Vec<f64>>,
    pub friction: Vec<f64>,
    pub normal: Vec<f64>,
    pub v_rel: Vec<f64>,
    pub segmentation: Segmentation,
    /// RMS of the angle body's equation residual relative to the RMS of its
    /// spring force k2·(x + y): small when calibration and rig parameters
    /// are right (the angle body's equation has no friction in it).
    pub angle_residual: Option<f64>,
    /// Samples the despiker replaced, per channel (x, then y).
    pub despiked: Vec<usize>,
    /// Where: the indices of the samples it replaced in either channel,
    /// increasing. Their values in [`States::x_raw`] (and `y_raw`) are a
    /// window's median, not a measurement.
    pub replaced: Vec<usize>,
    pub dt_s: f64,
    /// The slips found as steps of the displacement (before filtering),
    /// with the recording's verdict; `None` for a recording too short to
    /// search.
    pub slips: Option<Slips>,
    /// Samples the staircase searched: the whole recording, or its first
    /// samples (a probe) when the velocity threshold sees the slips and the
    /// rig needs no per-event breakaway.
    pub slips_searched: usize,
    /// The filter chosen from the recording, when the cutoff was `auto`.
    pub filter: Option<FilterChoice>,
    /// Samples on each side of a transition that the filter smears.
    pub smear_samples: usize,
    /// What the conditioning found doubtful (a cutoff that smears the
    /// slips, …), for the user and the model file.
    pub warnings: Vec<String>,
    /// The displacement (and y) despiked but neither filtered nor
    /// differentiated: what an output-error fit compares with.
    pub x_raw: Vec<f64>,
    pub y_raw: Option<Vec<f64>>,
}

impl States {
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v {
        s += x * x;
        n += 1;
    }
    (s / n.max(1) as f64).sqrt()
}

impl States {
    /// Every conditioned and back-solved series finite, or the first
    /// sample that is not (times from `t0_s` at steps of `dt`).
    fn check_finite(&self, t0_s: f64, dt: f64) -> Result<(), ChainError> {
        for (quantity, values) in [
            ("filtered displacement", &self.x),
            ("velocity", &self.v),
            ("acceleration", &self.a),
            ("friction force", &self.friction),
            ("normal force", &self.normal),
        ] {
            check_finite(quantity, values, t0_s, dt)?;
        }
        for (quantity, values) in [
            ("filtered leg displacement", &self.y),
            ("leg velocity", &self.vy),
            ("leg acceleration", &self.ay),
        ] {
            if let Some(values) = values {
                check_finite(quantity, values, t0_s, dt)?;
            }
        }
        Ok(())
    }
}

/// The slips of the whole recording's staircase, `found`, in the motion's
/// classification, and their onsets with the stick force there.
///
/// The staircase's slips that the velocity threshold missed (a slip of
/// a handful of samples, smeared by the filter below the threshold),
/// when it missed most of them: where the filtered velocity shows the
/// slips (long, smooth slips, which the staircase may also cut into
/// several steps), its classification stands as it is.
fn staircase_onsets(
    found: &Slips,
    rig: &PhysicalRig,
    dt: f64,
    smear_samples: usize,
    motion: &mut [Phase],
) -> Vec<(usize, usize, f64)> {
    let belt = rig.belt_speed_m_per_s;
    let n = motion.len();
    let missed = missed_by(&found.events, motion, smear_samples);
    if 2 * missed.len() > found.events.len() {
        for e in missed
            .into_iter()
            .filter(|e| e.direction == natural_slip(belt))
        {
            for p in &mut motion[e.start..e.end.min(n)] {
                *p = e.direction.phase();
            }
        }
    }
    // Stick force at each onset, extrapolated along the stick's plateau
    // (block-only rigs: in stick a = 0 and v is the stick velocity).
    if rig.kind.has_angle_body() {
        return Vec::new();
    }
    let vs = found.stick_velocity_m_per_s;
    found
        .events
        .iter()
        .map(|e| {
            let x_onset = e.level_before_m + vs * dt * e.start as f64;
            (
                e.start,
                e.end,
                rig.k1_n_per_m * x_onset + rig.c1_n_s_per_m * vs,
            )
        })
        .collect()
}

/// The forces the equations of motion give from the conditioned motion
/// (docs/model.md): the friction force on the block, the normal force, and
/// for a two-dof rig the angle body's equation's relative residual.
struct BackSolved {
    friction: Vec<f64>,
    normal: Vec<f64>,
    residual: Option<f64>,
}

/// The back-solve of the block's (`[x, v, a]`) and, on a two-dof rig, the
/// angle body's leg's (`angle`: `[y, vy, ay]`) conditioned motion.
fn back_solve(
    rig: &PhysicalRig,
    [x, v, a]: [&[f64]; 3],
    angle: Option<&[Vec<f64>; 3]>,
) -> BackSolved {
    let n = x.len();
    let (m, k1, c1) = (rig.block_mass_kg, rig.k1_n_per_m, rig.c1_n_s_per_m);
    match angle {
        Some([y, vy, ay]) => {
            let (k2, k3, c2) = (rig.k2_n_per_m, rig.k3_n_per_m, rig.c2_n_s_per_m);
            let jr2 = rig.angle_inertia_kg_m2 / (rig.lever_arm_m * rig.lever_arm_m);
            let friction: Vec<f64> = (0..n)
                .map(|i| m * a[i] + k1 * x[i] + k2 * (x[i] + y[i]) + c1 * (v[i] + vy[i]))
                .collect();
            let normal: Vec<f64> = (0..n)
                .map(|i| rig.normal_force_n - k3 * y[i] - c2 * vy[i])
                .collect();
            let residual = rms((0..n).map(|i| {
                jr2 * ay[i] + k2 * (x[i] + y[i]) + k3 * y[i] + c1 * (v[i] + vy[i]) + c2 * vy[i]
            }));
            let scale = rms((0..n).map(|i| k2 * (x[i] + y[i])));
            BackSolved {
                friction,
                normal,
                residual: (scale > 0.0).then(|| residual / scale),
            }
        }
        None => BackSolved {
            friction: (0..n).map(|i| m * a[i] + k1 * x[i] + c1 * v[i]).collect(),
            normal: vec![rig.normal_force_n; n],
            residual: None,
        },
    }
}

/// The despiker's work on both channels and the leg's motion (two-dof
/// rigs).
struct Despiked {
    /// Samples replaced, per channel (x, then y).
    counts: Vec<usize>,
    /// The samples replaced in either channel, increasing.
    replaced: Vec<usize>,
    /// The leg's conditioned motion `[y, vy, ay]`.
    angle: Option<[Vec<f64>; 3]>,
    /// The leg despiked but neither filtered nor differentiated.
    y_raw: Option<Vec<f64>>,
}

impl Despiked {
    /// The displacement's replaced samples `dx` merged with the leg's.
    fn of(dx: Vec<usize>, leg: Option<ConditionedLeg>) -> Despiked {
        let mut counts = vec![dx.len()];
        let mut replaced = dx;
        let (angle, y_raw) = match leg {
            Some((Conditioned { x: y, v: vy, a: ay }, dy, y_despiked)) => {
                counts.push(dy.len());
                replaced.extend(dy);
                replaced.sort_unstable();
                replaced.dedup();
                (Some([y, vy, ay]), Some(y_despiked))
            }
            None => (None, None),
        };
        Despiked {
            counts,
            replaced,
            angle,
            y_raw,
        }
    }
}

/// What the chain runs on: a calibrated recording, its rig and the
/// chain's settings.
struct Chain<'a> {
    cal: &'a Calibrated,
    rig: &'a PhysicalRig,
    settings: &'a ChainSettings,
}

impl Chain<'_> {
    /// Refuses a recording too short to condition, or with a displacement
    /// that is not finite or has outliers.
    fn check_recording(&self) -> Result<(), ChainError> {
        let (cal, dt) = (self.cal, self.cal.dt_s);
        if cal.len() < MIN_SAMPLES {
            return Err(ChainError::TooShort {
                samples: cal.len(),
                needed: MIN_SAMPLES,
            });
        }
        check_finite("displacement", &cal.x_m, cal.t0_s, dt)?;
        check_outliers("displacement", &cal.x_m, cal.t0_s, dt)?;
        if let Some(y) = &cal.y_m {
            check_finite("angle body's leg displacement", y, cal.t0_s, dt)?;
            check_outliers("angle", y, cal.t0_s, dt)?;
        }
        Ok(())
    }

    /// The staircase's slips, `probe` (those of the first `probe_len`
    /// samples) or, when its events are needed, the whole recording's
    /// (`x_raw`), and the samples searched. They are needed on a block-only
    /// rig (the breakaway forces) and where the velocity threshold's
    /// classification `motion` misses most slips.
    fn search_whole(
        &self,
        probe: Option<Slips>,
        probe_len: usize,
        motion: &[Phase],
        x_raw: &[f64],
        smear_samples: usize,
    ) -> Result<(Option<Slips>, usize), ChainError> {
        if let Some(found) = probe.as_ref() {
            let missed = missed_by(&found.events, motion, smear_samples).len();
            let needed = !self.rig.kind.has_angle_body() || 2 * missed > found.events.len();
            if needed && probe_len < x_raw.len() {
                let whole = detect_slips(
                    x_raw,
                    self.cal.dt_s,
                    self.rig.belt_speed_m_per_s,
                    &self.settings.slips,
                )?;
                return Ok((Some(whole), x_raw.len()));
            }
        }
        Ok((probe, probe_len))
    }

    /// The segmentation of the velocity threshold's classification `motion`
    /// (its `threshold` and noise `floor`), with the staircase's slips in
    /// the `whole` recording that it missed added, their onsets' stick
    /// forces (block-only rigs), and the slip runs the staircase confirms.
    fn segment(
        &self,
        mut motion: Vec<Phase>,
        (threshold, floor): (f64, f64),
        friction: &[f64],
        segment_settings: &SegmentSettings,
        whole: Option<&Slips>,
        smear_samples: usize,
    ) -> Segmentation {
        let (rig, dt) = (self.rig, self.cal.dt_s);
        let onsets = match whole.filter(|f| f.verdict == Verdict::StickSlip) {
            Some(found) => staircase_onsets(found, rig, dt, smear_samples, &mut motion),
            None => Vec::new(),
        };
        let mut segmentation = summarise(
            motion,
            friction,
            self.cal.t0_s,
            dt,
            threshold,
            floor,
            segment_settings,
            &onsets,
        );
        if let Some(found) = whole.filter(|f| f.verdict == Verdict::StickSlip) {
            confirm(
                &mut segmentation.events,
                &found.events,
                natural_slip(rig.belt_speed_m_per_s),
            );
        }
        segmentation
    }

    /// The warnings for the user and the model file: the calibration's
    /// readings out of range, the filter's `design_warning`, and the stick
    /// velocity's disagreement with the belt speed in the `whole`
    /// recording's slips.
    fn warnings(&self, design_warning: Option<String>, whole: Option<&Slips>) -> Vec<String> {
        let mut warnings: Vec<String> = self
            .cal
            .out_of_range
            .iter()
            .map(|r| r.to_string())
            .collect();
        warnings.extend(design_warning);
        if let Some(f) = whole.filter(|f| f.verdict == Verdict::StickSlip) {
            warnings.extend(stick_velocity_warning(
                f.stick_velocity_m_per_s,
                f.stick_velocity_sd_m_per_s,
                self.rig.belt_speed_m_per_s,
            ));
        }
        warnings
    }
}

/// Runs the chain on a calibrated recording of `rig`.
///
/// The displacement is despiked, then searched for slips as the steps of a
/// staircase ([`detect_slips`]: slips of a handful of samples that
/// a differentiated velocity cannot show), then filtered (the cutoff
/// chosen from the recording when it is `auto`) and differentiated. The
/// stick/slip classification is the velocity threshold's, with every slip
/// the staircase found and the velocity missed added; on a block-only rig
/// the breakaway force of such a slip is the stick's spring force
/// extrapolated to the slip's onset (the filtered force there is smeared).
///
/// # Errors
/// [`ChainError`] naming the stage that failed (a filter the sample rate
/// cannot take, a recording too short to filter, …).
pub fn states(
    cal: &Calibrated,
    rig: &PhysicalRig,
    settings: &ChainSettings,
) -> Result<States, ChainError> {
    let chain = Chain { cal, rig, settings };
    let dt = cal.dt_s;
    chain.check_recording()?;
    let (x_despiked, dx) = despike(&cal.x_m, settings).map_err(displacement)?;
    let belt = rig.belt_speed_m_per_s;
    // The staircase is searched over a probe first (its first
    // PROBE_SAMPLES): enough slips for the verdict, the slips' time scale
    // and whether the velocity threshold sees them. The whole recording is
    // searched only when its events are needed: on a block-only rig (the
    // breakaway forces) or where the velocity threshold misses most slips.
    let probe_len = x_despiked.len().min(PROBE_SAMPLES);
    let Filtered {
        found,
        design,
        x: Conditioned { x, v, a },
        y: conditioned_y,
    } = chain.probe_and_filter(&x_despiked, probe_len)?;
    let x_raw = x_despiked;
    let v_rel: Vec<f64> = v.iter().map(|&vi| belt - vi).collect();
    let Despiked {
        counts: despiked,
        replaced,
        angle,
        y_raw,
    } = Despiked::of(dx, conditioned_y);
    let BackSolved {
        friction,
        normal,
        residual,
    } = back_solve(rig, [&x, &v, &a], angle.as_ref());
    let [y, vy, ay] = match angle {
        Some([y, vy, ay]) => [Some(y), Some(vy), Some(ay)],
        None => [None, None, None],
    };
    let mut segment_settings = settings.segment;
    if segment_settings.peak_window == 0 {
        segment_settings.peak_window = design.smear_samples.max(2);
    }
    let (motion, threshold, floor) = classify(&v_rel, dt, belt, &segment_settings);
    let (found, searched) =
        chain.search_whole(found, probe_len, &motion, &x_raw, design.smear_samples)?;
    // Events that stand for the whole recording, when it was all searched.
    let whole = found.as_ref().filter(|_| searched == x_raw.len());
    let segmentation = chain.segment(
        motion,
        (threshold, floor),
        &friction,
        &segment_settings,
        whole,
        design.smear_samples,
    );
    let warnings = chain.warnings(design.warning, whole);
    let states = States {
        t: cal.times(),
        x,
        v,
        a,
        y,
        vy,
        ay,
        friction,
        normal,
        v_rel,
        segmentation,
        angle_residual: residual,
        despiked,
        replaced,
        dt_s: dt,
        slips: found,
        slips_searched: searched,
        filter: design.choice,
        smear_samples: design.smear_samples,
        warnings,
        x_raw,
        y_raw,
    };
    states.check_finite(cal.t0_s, dt)?;
    Ok(states)
}

/// The plateaus' velocity `v` (standard error `sd`) against the belt speed
/// `belt` given, when they differ by more than [`STICK_VELOCITY_TOLERANCE`]
/// and three standard errors. A block that sticks moves with the belt, so
/// a calibration that is right makes the two agree; the friction forces
/// scale with the gain and the stiffness, so a disagreement is said.
fn stick_velocity_warning(v: f64, sd: f64, belt: f64) -> Option<String> {
    plateaus_off_belt(v, sd, belt).map(|ratio| {
        format!(
            "while it sticks the block moves at {v:.4e} m/s, {ratio:.3} of the belt speed {belt:.4e} m/s given: \
             the displacement's gain (volts_per_unit), the spring's stiffness or the belt speed is off by \
             about {:.0} %, or the block {} while it sticks; the breakaway and kinetic forces scale with the \
             gain and the stiffness",
            100.0 * (ratio - 1.0).abs(),
            if ratio < 1.0 { "creeps" } else { "moves back (a rebound after each slip)" }
        )
    })
}

/// The plateaus' velocity `v` (standard error `sd`) over the belt speed
/// `belt`, when they differ by more than [`STICK_VELOCITY_TOLERANCE`] and
/// three standard errors.
pub(crate) fn plateaus_off_belt(v: f64, sd: f64, belt: f64) -> Option<f64> {
    let ratio = v / belt;
    let off = (ratio - 1.0).abs() > STICK_VELOCITY_TOLERANCE && (v - belt).abs() > 3.0 * sd;
    (ratio.is_finite() && off).then_some(ratio)
}

/// How far the plateaus' velocity may be from the belt speed before
/// [`stick_velocity_warning`] says so.
const STICK_VELOCITY_TOLERANCE: f64 = 0.05;

/// The direction of a stick-slip rig's slips: the block, carried along by
/// the belt while it sticks, slips back against the belt's motion. A
/// staircase step the other way is noise (or, on a two-dof rig, a rare
/// reverse slip that the velocity threshold sees for itself).
fn natural_slip(belt: f64) -> SlipDirection {
    if belt >= 0.0 {
        SlipDirection::Positive
    } else {
        SlipDirection::Negative
    }
}

/// The staircase's slips in which, and within `reach` samples of which,
/// the velocity threshold sees no slip.
fn missed_by<'a>(events: &'a [SlipEvent], motion: &[Phase], reach: usize) -> Vec<&'a SlipEvent> {
    events
        .iter()
        .filter(|e| {
            let lo = e.start.saturating_sub(reach);
            let hi = (e.end + reach).min(motion.len());
            motion[lo..hi].iter().all(|&p| p == Phase::Stick)
        })
        .collect()
}

/// Marks the slip runs in the `natural` direction that overlap a staircase
/// slip of that direction (both in time order).
fn confirm(runs: &mut [SlipRun], events: &[SlipEvent], natural: SlipDirection) {
    let mut k = 0;
    for run in runs.iter_mut() {
        while k < events.len() && events[k].end <= run.start {
            k += 1;
        }
        // Overlapping and in the same direction (a run of the other
        // direction beside a slip is the filter's ringing).
        run.confirmed = events[k..]
            .iter()
            .take_while(|e| e.start < run.end)
            .any(|e| e.direction == natural && e.direction.phase() == run.phase);
    }
}

/// The friction–velocity characteristic of one slip direction: slip speeds
/// |v_rel| and the signed friction force (or F/N), away from transitions
/// by `guard` samples.
pub fn characteristic(
    states: &States,
    which: Phase,
    guard: usize,
    quantity: Quantity,
) -> (Vec<f64>, Vec<f64>) {
    let p = branch_points(states, which, guard, quantity);
    (p.speed, p.force)
}

/// The points of one slip direction: slip speed, force (or F/N) and the
/// slip event (stick-slip cycle) each belongs to.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BranchPoints {
    /// The sample's time, s.
    pub time: Vec<f64>,
    pub speed: Vec<f64>,
    pub force: Vec<f64>,
    pub event: Vec<usize>,
}

impl BranchPoints {
    pub fn len(&self) -> usize {
        self.speed.len()
    }

    pub fn is_empty(&self) -> bool {
        self.speed.is_empty()
    }
}

/// As [`characteristic`], with each point's slip event.
pub fn branch_points(
    states: &States,
    which: Phase,
    guard: usize,
    quantity: Quantity,
) -> BranchPoints {
    let normalise = quantity == Quantity::Coefficient;
    let idx = super::segment::fit_samples_by_event(&states.segmentation.events, which, guard);
    BranchPoints {
        time: idx.iter().map(|&(i, _)| states.t[i]).collect(),
        speed: idx.iter().map(|&(i, _)| states.v_rel[i].abs()).collect(),
        force: idx
            .iter()
            .map(|&(i, _)| {
                if normalise {
                    states.friction[i] / states.normal[i]
                } else {
                    states.friction[i]
                }
            })
            .collect(),
        event: idx.iter().map(|&(_, e)| e).collect(),
    }
}
