//! The chain's conditioning: despiking, the filter's design (chosen from
//! the staircase's slips in a probe when the cutoff is `auto`), and the
//! filtering and differentiation of the displacement and the angle body's
//! leg.

use super::{Chain, ChainError, ChainSettings};
use crate::condition::differentiate::{central_difference, real_derivative, Discretisation};
use crate::condition::hampel::Hampel;
use crate::condition::{ConditionError, EllipticSpec, PadLen, Sos};
use crate::identify::conditioning::{
    self, choose_filter, smear_warning, FilterChoice, FilterSettings,
};
use crate::identify::slips::{self, detect_slips, Slips};
use crate::model::rig::{Auto, Despike, Differentiator, FilterSpec};

/// A conditioned signal and its first two derivatives.
pub(super) struct Conditioned {
    pub(super) x: Vec<f64>,
    pub(super) v: Vec<f64>,
    pub(super) a: Vec<f64>,
}

/// A conditioning failure of the displacement.
fn angle(source: ConditionError) -> ChainError {
    ChainError::Condition {
        signal: "angle",
        source,
    }
}

pub(super) fn displacement(source: ConditionError) -> ChainError {
    ChainError::Condition {
        signal: "displacement",
        source,
    }
}

/// A despiked signal and the samples replaced (increasing).
pub(super) type DespikedSignal = (Vec<f64>, Vec<usize>);

/// Despikes one signal.
pub(super) fn despike(
    signal: &[f64],
    settings: &ChainSettings,
) -> Result<DespikedSignal, ConditionError> {
    match &settings.despike {
        Some(Despike::Hampel { window, threshold }) => {
            let d = Hampel::new(*window, *threshold)?.apply(signal)?;
            Ok((d.values, d.replaced))
        }
        None => Ok((signal.to_vec(), Vec::new())),
    }
}

/// Filters (zero-phase, when a filter is designed) and differentiates.
fn filter_and_differentiate(
    mut x: Vec<f64>,
    dt: f64,
    sos: Option<&Sos>,
    differentiator: &Differentiator,
) -> Result<Conditioned, ConditionError> {
    if let Some(sos) = sos {
        x = sos.filtfilt(&x, PadLen::Decay)?;
    }
    let diff = |s: &[f64]| -> Result<Vec<f64>, ConditionError> {
        Ok(match differentiator {
            Differentiator::Central => central_difference(s, dt),
            Differentiator::Real { time_constant_s } => {
                real_derivative(s, dt, *time_constant_s, Discretisation::Bilinear)
            }
        }?)
    };
    let v = diff(&x)?;
    let a = diff(&v)?;
    Ok(Conditioned { x, v, a })
}

/// The designed filter, its smear and how it was chosen.
pub(super) struct Design {
    sos: Option<Sos>,
    pub(super) choice: Option<FilterChoice>,
    pub(super) smear_samples: usize,
    pub(super) warning: Option<String>,
}

/// Designs the filter the settings ask for; an `auto` cutoff (or order)
/// is chosen from the despiked displacement `x` and its slips.
fn design(
    x: &[f64],
    dt: f64,
    slips: Option<&Slips>,
    settings: &ChainSettings,
) -> Result<Design, ChainError> {
    let fs = 1.0 / dt;
    let Some(FilterSpec::Elliptic {
        order,
        ripple_db,
        attenuation_db,
        cutoff_hz,
    }) = &settings.filter
    else {
        return Ok(Design {
            sos: None,
            choice: None,
            smear_samples: settings.guard_samples(fs),
            warning: None,
        });
    };
    let filter_settings = FilterSettings {
        ripple_db: *ripple_db,
        attenuation_db: *attenuation_db,
        order: order.value(),
        ..FilterSettings::default()
    };
    match cutoff_hz {
        Auto::Auto => {
            let Some(slips) = slips else {
                return Err(ChainError::TooShort {
                    samples: x.len(),
                    needed: slips::MIN_SAMPLES,
                });
            };
            let choice = choose_filter(x, dt, slips, &filter_settings)?;
            let sos = choice
                .elliptic(fs)
                .design()
                .map_err(|e| displacement(e.into()))?
                .sos
                .with_unit_dc_gain();
            Ok(Design {
                sos: Some(sos),
                smear_samples: choice.smear_samples.max(1),
                choice: Some(choice),
                warning: None,
            })
        }
        Auto::Value(cutoff) => {
            let order = match order {
                Auto::Value(order) => *order,
                Auto::Auto => conditioning::order_for(
                    *cutoff,
                    fs,
                    slips.and_then(conditioning::slip_quartile),
                    &filter_settings,
                )
                .map_err(|e| displacement(e.into()))?,
            };
            let sos = EllipticSpec::lowpass(order, *ripple_db, *attenuation_db, *cutoff, fs)
                .design()
                .map_err(|e| displacement(e.into()))?
                .sos
                .with_unit_dc_gain();
            Ok(Design {
                sos: Some(sos),
                choice: None,
                smear_samples: settings.guard_samples(fs),
                warning: slips.and_then(|s| smear_warning(*cutoff, fs, s)),
            })
        }
    }
}

/// The angle body's leg conditioned, the samples the despiker replaced in
/// it, and the leg despiked but neither filtered nor differentiated.
pub(super) type ConditionedLeg = (Conditioned, Vec<usize>, Vec<f64>);

/// The probe's slips, the filter designed and the signals conditioned with
/// it.
pub(super) struct Filtered {
    pub(super) found: Option<Slips>,
    pub(super) design: Design,
    pub(super) x: Conditioned,
    pub(super) y: Option<ConditionedLeg>,
}

impl Chain<'_> {
    /// The staircase's slips in the first `probe_len` samples of the
    /// despiked displacement; `None` for a recording too short to search.
    fn probe(&self, x_despiked: &[f64], probe_len: usize) -> Result<Option<Slips>, ChainError> {
        if x_despiked.len() < slips::MIN_SAMPLES {
            return Ok(None);
        }
        Ok(Some(detect_slips(
            &x_despiked[..probe_len],
            self.cal.dt_s,
            self.rig.belt_speed_m_per_s,
            &self.settings.slips,
        )?))
    }

    /// The angle body's leg, despiked (two-dof rigs).
    fn despike_leg(&self) -> Result<Option<DespikedSignal>, ChainError> {
        match (self.rig.kind.has_angle_body(), &self.cal.y_m) {
            (true, Some(y_in)) => Ok(Some(despike(y_in, self.settings).map_err(angle)?)),
            (true, None) => Err(ChainError::NoAngleChannel),
            (false, _) => Ok(None),
        }
    }

    /// Filters with the design and differentiates the despiked displacement
    /// and leg `y`, one on each core.
    fn condition(
        &self,
        x_despiked: &[f64],
        design: &Design,
        y: Option<DespikedSignal>,
    ) -> (
        Result<Conditioned, ChainError>,
        Result<Option<ConditionedLeg>, ChainError>,
    ) {
        let (dt, differentiator) = (self.cal.dt_s, &self.settings.differentiator);
        let sos = design.sos.as_ref();
        rayon::join(
            || {
                filter_and_differentiate(x_despiked.to_vec(), dt, sos, differentiator)
                    .map_err(displacement)
            },
            || -> Result<_, ChainError> {
                y.map(|(y_despiked, dy)| {
                    let y = filter_and_differentiate(y_despiked.clone(), dt, sos, differentiator)
                        .map_err(angle)?;
                    Ok((y, dy, y_despiked))
                })
                .transpose()
            },
        )
    }

    /// Searches the probe for slips, designs the filter and conditions the
    /// signals with it.
    ///
    /// A filter of fixed cutoff and order does not depend on the slips
    /// (only its warning does): the probe is searched on one core while the
    /// signals are filtered on the other. The results are the same either
    /// way.
    pub(super) fn probe_and_filter(
        &self,
        x_despiked: &[f64],
        probe_len: usize,
    ) -> Result<Filtered, ChainError> {
        let (dt, settings) = (self.cal.dt_s, self.settings);
        let fixed = match &settings.filter {
            Some(FilterSpec::Elliptic {
                order, cutoff_hz, ..
            }) => matches!((order, cutoff_hz), (Auto::Value(_), Auto::Value(_))),
            _ => true,
        };
        let (found, design, conditioned_x, conditioned_y) = if fixed {
            let (found, rest) = rayon::join(
                || self.probe(x_despiked, probe_len),
                || -> Result<_, ChainError> {
                    let design = design(x_despiked, dt, None, settings)?;
                    let y = self.despike_leg()?;
                    let (cx, cy) = self.condition(x_despiked, &design, y);
                    Ok((design, cx, cy))
                },
            );
            let found = found?;
            let (mut design, cx, cy) = rest?;
            if let (
                Some(FilterSpec::Elliptic {
                    cutoff_hz: Auto::Value(cutoff),
                    ..
                }),
                Some(f),
            ) = (&settings.filter, found.as_ref())
            {
                design.warning = smear_warning(*cutoff, 1.0 / dt, f);
            }
            (found, design, cx, cy)
        } else {
            let found = self.probe(x_despiked, probe_len)?;
            let design = design(x_despiked, dt, found.as_ref(), settings)?;
            let y = self.despike_leg()?;
            let (cx, cy) = self.condition(x_despiked, &design, y);
            (found, design, cx, cy)
        };
        Ok(Filtered {
            found,
            design,
            x: conditioned_x?,
            y: conditioned_y?,
        })
    }
}
