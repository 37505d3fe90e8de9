//! Calibration: sensor volts to metres and radians with the rig's linear
//! channels (`volts = volts_per_unit·quantity + offset_volts`), the angle
//! body's leg displacement `y = r·φ`, range checks, and tare.

use std::path::PathBuf;

use serde::Serialize;

use super::{AcquireError, Recording};
use crate::model::rig::{Channel as RigChannel, RigFile, RigKindName};

/// Readings outside a channel's `range_volts` (clipped or saturated
/// sensor): reported, not removed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RangeReport {
    /// `displacement` or `angle`.
    pub channel: &'static str,
    pub column: String,
    pub range_volts: [f64; 2],
    pub below: usize,
    pub above: usize,
    /// Time of the first reading outside the range, seconds.
    pub first_time_s: f64,
}

/// A calibrated recording in SI units on one uniform time base.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibrated {
    pub source: PathBuf,
    pub t0_s: f64,
    pub dt_s: f64,
    /// Block displacement x, metres.
    pub x_m: Vec<f64>,
    /// Angle φ of the angle body, radians (two-dof rigs).
    pub phi_rad: Option<Vec<f64>>,
    /// Leg displacement y = r·φ, metres (two-dof rigs).
    pub y_m: Option<Vec<f64>>,
    /// The offsets used: from the rig file, or measured by tare.
    pub displacement_offset_volts: f64,
    pub angle_offset_volts: Option<f64>,
    pub out_of_range: Vec<RangeReport>,
}

impl Calibrated {
    pub fn len(&self) -> usize {
        self.x_m.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x_m.is_empty()
    }

    /// The same recording without its first `n` samples (the rest period
    /// used for tare, during which the belt does not run).
    pub fn skip(&self, n: usize) -> Calibrated {
        let n = n.min(self.len());
        let cut = |v: &Vec<f64>| v[n..].to_vec();
        Calibrated {
            t0_s: self.t0_s + n as f64 * self.dt_s,
            x_m: cut(&self.x_m),
            phi_rad: self.phi_rad.as_ref().map(cut),
            y_m: self.y_m.as_ref().map(cut),
            out_of_range: self.out_of_range.clone(),
            source: self.source.clone(),
            ..*self
        }
    }

    /// Sample times, seconds.
    pub fn times(&self) -> Vec<f64> {
        (0..self.len())
            .map(|i| self.t0_s + i as f64 * self.dt_s)
            .collect()
    }
}

fn check_gain(rec: &Recording, role: &str, ch: &RigChannel) -> Result<(), AcquireError> {
    if !(ch.volts_per_unit.is_finite() && ch.volts_per_unit != 0.0) {
        return Err(AcquireError::file(
            &rec.source,
            format!(
                "rig channel `{role}`: volts_per_unit = {}: expected a finite, non-zero gain",
                ch.volts_per_unit
            ),
        ));
    }
    if !ch.offset_volts.is_finite() {
        return Err(AcquireError::file(
            &rec.source,
            format!("rig channel `{role}`: offset_volts must be finite"),
        ));
    }
    Ok(())
}

/// One channel's volts with its range report, offset and quantity.
fn convert(
    rec: &Recording,
    role: &'static str,
    ch: &RigChannel,
    tare_samples: Option<usize>,
    reports: &mut Vec<RangeReport>,
) -> Result<(Vec<f64>, f64, f64, f64), AcquireError> {
    check_gain(rec, role, ch)?;
    let data = rec.channel(&ch.column)?;
    if data.is_empty() {
        return Err(AcquireError::file(
            &rec.source,
            format!("channel `{}` ({role}) has no samples", ch.column),
        ));
    }
    if let Some([lo, hi]) = ch.range_volts {
        let below = data.values.iter().filter(|&&v| v < lo).count();
        let above = data.values.iter().filter(|&&v| v > hi).count();
        if below + above > 0 {
            let first = data
                .values
                .iter()
                .position(|&v| v < lo || v > hi)
                .unwrap_or(0);
            reports.push(RangeReport {
                channel: role,
                column: ch.column.clone(),
                range_volts: [lo, hi],
                below,
                above,
                first_time_s: data.time(first),
            });
        }
    }
    let offset = match tare_samples {
        None => ch.offset_volts,
        Some(n) => {
            if n > data.len() {
                return Err(AcquireError::file(
                    &rec.source,
                    format!(
                        "tare: {n} samples asked for, channel `{}` has {}",
                        ch.column,
                        data.len()
                    ),
                ));
            }
            data.values[..n].iter().sum::<f64>() / n as f64
        }
    };
    let q = data
        .values
        .iter()
        .map(|&v| (v - offset) / ch.volts_per_unit)
        .collect();
    Ok((q, offset, data.t0_s, data.dt_s))
}

/// Calibrates `rec` with the rig's channels. With `tare_s`, each channel's
/// offset is the mean of its first `tare_s` seconds (the rig at rest before
/// the belt starts) instead of `offset_volts`.
///
/// # Errors
/// [`AcquireError`] for a missing rig channel or recording column, a zero
/// gain, channels with different sampling, or a tare period that is not
/// positive or longer than the recording.
pub fn calibrate(
    rec: &Recording,
    rig: &RigFile,
    tare_s: Option<f64>,
) -> Result<Calibrated, AcquireError> {
    let displacement = rig.channels.displacement.as_ref().ok_or_else(|| {
        AcquireError::file(&rec.source, "the rig file has no [channels.displacement]")
    })?;
    let two_dof = rig.rig.kind == RigKindName::TwoDof;
    let angle = match (two_dof, rig.channels.angle.as_ref()) {
        (true, None) => {
            return Err(AcquireError::file(
                &rec.source,
                "a two-dof rig needs [channels.angle] (the Hall sensor)",
            ))
        }
        (true, Some(a)) => Some(a),
        (false, _) => None,
    };
    let tare_samples = match tare_s {
        None => None,
        Some(s) if s.is_finite() && s > 0.0 => {
            let dt = rec.channel(&displacement.column)?.dt_s;
            Some(((s / dt).round() as usize).max(1))
        }
        Some(s) => {
            return Err(AcquireError::file(
                &rec.source,
                format!("tare {s} s: expected a rest period > 0 seconds"),
            ))
        }
    };
    let mut reports = Vec::new();
    let (x_m, x_offset, t0_s, dt_s) = convert(
        rec,
        "displacement",
        displacement,
        tare_samples,
        &mut reports,
    )?;
    let (phi_rad, y_m, angle_offset) = match angle {
        None => (None, None, None),
        Some(a) => {
            let (phi, offset, t0, dt) = convert(rec, "angle", a, tare_samples, &mut reports)?;
            if phi.len() != x_m.len()
                || (dt - dt_s).abs() > 1e-9 * dt_s
                || (t0 - t0_s).abs() > 0.5 * dt_s
            {
                return Err(AcquireError::file(
                    &rec.source,
                    format!(
                        "channels `{}` ({} samples, {} s spacing) and `{}` ({} samples, {} s) are not sampled together",
                        displacement.column,
                        x_m.len(),
                        dt_s,
                        a.column,
                        phi.len(),
                        dt
                    ),
                ));
            }
            let r = rig.rig.lever_arm_m.ok_or_else(|| {
                AcquireError::file(&rec.source, "a two-dof rig needs `lever_arm_m` for y = r·φ")
            })?;
            let y = phi.iter().map(|p| r * p).collect();
            (Some(phi), Some(y), Some(offset))
        }
    };
    Ok(Calibrated {
        source: rec.source.clone(),
        t0_s,
        dt_s,
        x_m,
        phi_rad,
        y_m,
        displacement_offset_volts: x_offset,
        angle_offset_volts: angle_offset,
        out_of_range: reports,
    })
}
