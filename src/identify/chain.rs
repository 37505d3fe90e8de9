//! From a calibrated recording to the states of the rig and the forces on
//! the block: conditioning (despiking, zero-phase elliptic filtering,
//! differentiation), back-solving the block's equation for the friction
//! force and the normal force (MODEL.md, physical form), the angle body's
//! residual as a check, and the stick/slip classification.

use serde::Serialize;

use super::model_file::Quantity;
use super::segment::{segment, SegmentSettings, Segmentation};
use crate::acquire::calibrate::Calibrated;
use crate::condition::differentiate::{central_difference, real_derivative, Discretisation};
use crate::condition::hampel::Hampel;
use crate::condition::{ConditionError, EllipticSpec, PadLen};
use crate::model::rig::{Auto, Conditioning, Despike, Differentiator, FilterSpec, PhysicalRig};
use crate::model::Phase;
use crate::model::RigKind;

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
}

/// The fewest samples the chain conditions.
const MIN_SAMPLES: usize = 8;

/// How signals are conditioned before differentiation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChainSettings {
    pub despike: Option<Despike>,
    pub filter: Option<FilterSpec>,
    pub differentiator: Differentiator,
    pub segment: SegmentSettings,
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
        }
    }

    /// Samples near a stick/slip boundary that the filter smears: half a
    /// period of the cutoff, at least two samples.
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
    pub dt_s: f64,
}

impl States {
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// A conditioned signal and its first two derivatives.
struct Conditioned {
    x: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    /// Samples the despiker replaced.
    replaced: usize,
}

/// Despikes, filters and differentiates one signal.
fn condition(
    signal: &[f64],
    dt: f64,
    settings: &ChainSettings,
) -> Result<Conditioned, ConditionError> {
    let mut x = signal.to_vec();
    let mut replaced = 0;
    if let Some(Despike::Hampel { window, threshold }) = &settings.despike {
        let d = Hampel::new(*window, *threshold)?.apply(&x)?;
        replaced = d.replaced_count();
        x = d.values;
    }
    if let Some(FilterSpec::Elliptic {
        order,
        ripple_db,
        attenuation_db,
        cutoff_hz,
    }) = &settings.filter
    {
        let (Some(order), Some(cutoff_hz)) = (order.value(), cutoff_hz.value()) else {
            return Err(crate::condition::DesignError::Invalid {
                field: "cutoff_hz",
                value: "auto".into(),
                expected: "a cutoff in Hz".into(),
            }
            .into());
        };
        let sos = EllipticSpec::lowpass(order, *ripple_db, *attenuation_db, cutoff_hz, 1.0 / dt)
            .design()?
            .sos
            .with_unit_dc_gain();
        x = sos.filtfilt(&x, PadLen::Decay)?;
    }
    let diff = |s: &[f64]| -> Result<Vec<f64>, ConditionError> {
        Ok(match settings.differentiator {
            Differentiator::Central => central_difference(s, dt),
            Differentiator::Real { time_constant_s } => {
                real_derivative(s, dt, time_constant_s, Discretisation::Bilinear)
            }
        }?)
    };
    let v = diff(&x)?;
    let a = diff(&v)?;
    Ok(Conditioned { x, v, a, replaced })
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v {
        s += x * x;
        n += 1;
    }
    (s / n.max(1) as f64).sqrt()
}

/// Runs the chain on a calibrated recording of `rig`.
///
/// # Errors
/// [`ChainError`] naming the stage that failed (a filter the sample rate
/// cannot take, a recording too short to filter, …).
pub fn states(
    cal: &Calibrated,
    rig: &PhysicalRig,
    settings: &ChainSettings,
) -> Result<States, ChainError> {
    let dt = cal.dt_s;
    if cal.len() < MIN_SAMPLES {
        return Err(ChainError::TooShort {
            samples: cal.len(),
            needed: MIN_SAMPLES,
        });
    }
    let Conditioned {
        x,
        v,
        a,
        replaced: dx,
    } = condition(&cal.x_m, dt, settings).map_err(|source| ChainError::Condition {
        signal: "displacement",
        source,
    })?;
    let mut despiked = vec![dx];
    let n = x.len();
    let (m, k1, c1) = (rig.block_mass_kg, rig.k1_n_per_m, rig.c1_n_s_per_m);
    let belt = rig.belt_speed_m_per_s;
    let v_rel: Vec<f64> = v.iter().map(|&vi| belt - vi).collect();
    let (friction, normal, y, vy, ay, residual) = match (rig.kind, &cal.y_m) {
        (RigKind::TwoDof, Some(y_raw)) => {
            let Conditioned {
                x: y,
                v: vy,
                a: ay,
                replaced: dy,
            } = condition(y_raw, dt, settings).map_err(|source| ChainError::Condition {
                signal: "angle",
                source,
            })?;
            despiked.push(dy);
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
            (
                friction,
                normal,
                Some(y),
                Some(vy),
                Some(ay),
                (scale > 0.0).then(|| residual / scale),
            )
        }
        (RigKind::TwoDof, None) => return Err(ChainError::NoAngleChannel),
        (RigKind::BlockOnly, _) => {
            let friction = (0..n).map(|i| m * a[i] + k1 * x[i] + c1 * v[i]).collect();
            (
                friction,
                vec![rig.normal_force_n; n],
                None,
                None,
                None,
                None,
            )
        }
    };
    let mut segment_settings = settings.segment;
    if segment_settings.peak_window == 0 {
        segment_settings.peak_window = settings.guard_samples(1.0 / dt);
    }
    let segmentation = segment(&v_rel, &friction, cal.t0_s, dt, belt, &segment_settings);
    Ok(States {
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
        dt_s: dt,
    })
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
    let idx = super::segment::slip_samples_by_event(&states.segmentation.motion, which, guard);
    BranchPoints {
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
