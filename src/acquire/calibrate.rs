//! Calibration: sensor volts to metres and radians with the rig's linear
//! channels (`volts = volts_per_unit·quantity + offset_volts`), the angle
//! body's leg displacement `y = r·φ`, range checks, and tare.

use std::path::PathBuf;

use serde::Serialize;

use super::{AcquireError, Recording};
use crate::model::rig::{Channel as RigChannel, RigFile};

/// What to do with readings outside a channel's `range_volts` (a clipped
/// or saturated sensor, a corrupt sample).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Repair {
    /// Refuse the recording, naming the first such reading.
    #[default]
    Refuse,
    /// Set each to the range's nearer limit, and count them.
    Clip,
    /// Replace each by the straight line between its nearest readings
    /// inside the range, and count them.
    DropOutliers,
}

/// Readings outside a channel's `range_volts`, repaired as asked.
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
    /// How they were repaired.
    pub repair: Repair,
}

impl std::fmt::Display for RangeReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let how = match self.repair {
            Repair::Refuse => "kept",
            Repair::Clip => "clipped to the range",
            Repair::DropOutliers => "replaced by interpolation between their neighbours",
        };
        write!(
            f,
            "{} readings of `{}` ({}) outside its range_volts [{}, {}] ({} below, {} above, \
             the first at t = {} s) were {how}",
            self.below + self.above,
            self.column,
            self.channel,
            self.range_volts[0],
            self.range_volts[1],
            self.below,
            self.above,
            self.first_time_s
        )
    }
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

/// A reading as text: plain for everyday magnitudes, in exponent form for
/// the absurd ones (a corrupt 1e308 is not printed as 309 digits).
fn show_volts(v: f64) -> String {
    if v != 0.0 && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

/// The index of the recording's channel `column` (0 when it has none).
fn channel_index(rec: &Recording, column: &str) -> usize {
    rec.channels
        .iter()
        .position(|c| c.name == column)
        .unwrap_or(0)
}

/// The channel's volts `data` within the rig channel's `range_volts`, when
/// it has one: readings outside refused, clipped or interpolated over, as
/// `repair` says, and reported in `reports`.
fn within_range<'d>(
    rec: &Recording,
    role: &'static str,
    ch: &RigChannel,
    data: &'d super::Channel,
    repair: Repair,
    reports: &mut Vec<RangeReport>,
) -> Result<std::borrow::Cow<'d, [f64]>, AcquireError> {
    let mut volts = std::borrow::Cow::Borrowed(&data.values[..]);
    let Some([lo, hi]) = ch.range_volts else {
        return Ok(volts);
    };
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(AcquireError::file(
            &rec.source,
            format!(
                "rig channel `{role}`: range_volts = [{lo}, {hi}]: expected two finite \
                 limits, the lower first"
            ),
        ));
    }
    let outside = |v: f64| v < lo || v > hi;
    let Some(first) = data.values.iter().position(|&v| outside(v)) else {
        return Ok(volts);
    };
    let below = data.values.iter().filter(|&&v| v < lo).count();
    let above = data.values.iter().filter(|&&v| v > hi).count();
    match repair {
        Repair::Refuse => {
            return Err(rec.sample_error(
                channel_index(rec, &ch.column),
                first,
                format!(
                    "{} V is outside the rig's range_volts [{lo}, {hi}] for the \
                     {role} channel ({} readings outside: {below} below, {above} \
                     above); expected readings within the sensor's range, or a repair \
                     (clip, or drop outliers) asked for",
                    show_volts(data.values[first]),
                    below + above
                ),
            ));
        }
        Repair::Clip => {
            volts = data.values.iter().map(|v| v.clamp(lo, hi)).collect();
        }
        Repair::DropOutliers => {
            let marked: Vec<bool> = data.values.iter().map(|&v| outside(v)).collect();
            if marked.iter().all(|&m| m) {
                return Err(AcquireError::file(
                    &rec.source,
                    format!(
                        "channel `{}` ({role}): every reading is outside range_volts \
                         [{lo}, {hi}]; nothing is left to interpolate from",
                        ch.column
                    ),
                ));
            }
            volts = std::borrow::Cow::Owned(crate::util::interpolate_over(&data.values, &marked));
        }
    }
    reports.push(RangeReport {
        channel: role,
        column: ch.column.clone(),
        range_volts: [lo, hi],
        below,
        above,
        first_time_s: data.time(first),
        repair,
    });
    Ok(volts)
}

/// One channel's volts with its range report, offset and quantity.
fn convert(
    rec: &Recording,
    role: &'static str,
    ch: &RigChannel,
    tare_samples: Option<usize>,
    repair: Repair,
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
    let volts = within_range(rec, role, ch, data, repair, reports)?;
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
            volts[..n].iter().sum::<f64>() / n as f64
        }
    };
    let q: Vec<f64> = volts
        .iter()
        .map(|&v| (v - offset) / ch.volts_per_unit)
        .collect();
    if let Some(i) = q.iter().position(|v| !v.is_finite()) {
        return Err(rec.sample_error(
            channel_index(rec, &ch.column),
            i,
            format!(
                "{} V calibrates to {} with volts_per_unit = {:e} and offset {offset} V; \
                 expected a finite quantity (is the rig's gain in V per metre, or radian?)",
                show_volts(volts[i]),
                q[i],
                ch.volts_per_unit
            ),
        ));
    }
    Ok((q, offset, data.t0_s, data.dt_s))
}

/// The samples of a tare of `tare_s` seconds, at the spacing of `column`.
fn tare_samples(
    rec: &Recording,
    column: &str,
    tare_s: Option<f64>,
) -> Result<Option<usize>, AcquireError> {
    match tare_s {
        None => Ok(None),
        Some(s) if s.is_finite() && s > 0.0 => {
            let dt = rec.channel(column)?.dt_s;
            Ok(Some(((s / dt).round() as usize).max(1)))
        }
        Some(s) => Err(AcquireError::file(
            &rec.source,
            format!("tare {s} s: expected a rest period > 0 seconds"),
        )),
    }
}

/// Two calibrated channels (column, samples, t0, spacing) on one time base.
fn check_together(
    rec: &Recording,
    (a, len_a, t0_a, dt_a): (&str, usize, f64, f64),
    (b, len_b, t0_b, dt_b): (&str, usize, f64, f64),
) -> Result<(), AcquireError> {
    if len_b != len_a || (dt_b - dt_a).abs() > 1e-9 * dt_a || (t0_b - t0_a).abs() > 0.5 * dt_a {
        return Err(AcquireError::file(
            &rec.source,
            format!(
                "channels `{a}` ({len_a} samples, {dt_a} s spacing) and `{b}` ({len_b} samples, \
                 {dt_b} s) are not sampled together"
            ),
        ));
    }
    Ok(())
}

/// Calibrates `rec` with the rig's channels. With `tare_s`, each channel's
/// offset is the mean of its first `tare_s` seconds (the rig at rest before
/// the belt starts) instead of `offset_volts`.
///
/// # Errors
/// [`AcquireError`] for a missing rig channel or recording column, a zero
/// gain, channels with different sampling, a tare period that is not
/// positive or longer than the recording, or a reading outside a channel's
/// `range_volts`.
pub fn calibrate(
    rec: &Recording,
    rig: &RigFile,
    tare_s: Option<f64>,
) -> Result<Calibrated, AcquireError> {
    calibrate_with(rec, rig, tare_s, Repair::Refuse)
}

/// [`calibrate`], with readings outside a channel's `range_volts`
/// refused, clipped or interpolated over as `repair` says (and counted in
/// [`Calibrated::out_of_range`]).
///
/// # Errors
/// As [`calibrate`]; with [`Repair::Refuse`] also the first reading
/// outside a range, named by line and column (or sample index).
pub fn calibrate_with(
    rec: &Recording,
    rig: &RigFile,
    tare_s: Option<f64>,
    repair: Repair,
) -> Result<Calibrated, AcquireError> {
    let displacement = rig.channels.displacement.as_ref().ok_or_else(|| {
        AcquireError::file(&rec.source, "the rig file has no [channels.displacement]")
    })?;
    let two_dof = rig.rig.kind.has_angle_body();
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
    let tare_samples = tare_samples(rec, &displacement.column, tare_s)?;
    let mut reports = Vec::new();
    let (x_m, x_offset, t0_s, dt_s) = convert(
        rec,
        "displacement",
        displacement,
        tare_samples,
        repair,
        &mut reports,
    )?;
    let (phi_rad, y_m, angle_offset) = match angle {
        None => (None, None, None),
        Some(a) => {
            let (phi, offset, t0, dt) =
                convert(rec, "angle", a, tare_samples, repair, &mut reports)?;
            check_together(
                rec,
                (&displacement.column, x_m.len(), t0_s, dt_s),
                (&a.column, phi.len(), t0, dt),
            )?;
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

/// A position channel (tared over `tare_s`) and a force channel on one
/// time base: (x, force, t0, dt).
fn position_and_force(
    rec: &Recording,
    displacement: &RigChannel,
    (role, force): (&'static str, &RigChannel),
    tare_s: Option<f64>,
    repair: Repair,
    reports: &mut Vec<RangeReport>,
) -> Result<(Vec<f64>, Vec<f64>, f64, f64), AcquireError> {
    let tare = tare_samples(rec, &displacement.column, tare_s)?;
    let (x, _, t0_s, dt_s) = convert(rec, "displacement", displacement, tare, repair, reports)?;
    let (f, _, t0, dt) = convert(rec, role, force, None, repair, reports)?;
    check_together(
        rec,
        (&displacement.column, x.len(), t0_s, dt_s),
        (&force.column, f.len(), t0, dt),
    )?;
    Ok((x, f, t0_s, dt_s))
}

/// A tribometer's recording calibrated: position (m), friction force (N)
/// and, where a channel measures it, normal force (N), on one time base.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibratedTribometer {
    pub t0_s: f64,
    pub dt_s: f64,
    pub x_m: Vec<f64>,
    pub friction_n: Vec<f64>,
    pub normal_n: Option<Vec<f64>>,
    pub out_of_range: Vec<RangeReport>,
}

/// Calibrates a tribometer's recording. The tare (`tare_s`) zeroes the
/// position only.
///
/// # Errors
/// As [`calibrate_with`].
pub fn calibrate_tribometer(
    rec: &Recording,
    rig: &crate::model::tribometer_rig::TribometerRigFile,
    tare_s: Option<f64>,
    repair: Repair,
) -> Result<CalibratedTribometer, AcquireError> {
    let ch = &rig.channels;
    let mut reports = Vec::new();
    let (x_m, friction_n, t0_s, dt_s) = position_and_force(
        rec,
        &ch.displacement,
        ("friction", &ch.friction),
        tare_s,
        repair,
        &mut reports,
    )?;
    let normal_n = match &ch.normal {
        None => None,
        Some(n) => {
            let (v, _, t0, dt) = convert(rec, "normal", n, None, repair, &mut reports)?;
            check_together(
                rec,
                (&ch.displacement.column, x_m.len(), t0_s, dt_s),
                (&n.column, v.len(), t0, dt),
            )?;
            Some(v)
        }
    };
    Ok(CalibratedTribometer {
        t0_s,
        dt_s,
        x_m,
        friction_n,
        normal_n,
        out_of_range: reports,
    })
}

/// A driven rig's recording calibrated: position (m) and drive force (N)
/// on one time base.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibratedDriven {
    pub t0_s: f64,
    pub dt_s: f64,
    pub x_m: Vec<f64>,
    pub force_n: Vec<f64>,
    pub out_of_range: Vec<RangeReport>,
}

/// Calibrates a driven rig's recording. The tare (`tare_s`) zeroes the
/// position only: a drive force at rest is whatever holds the body, not a
/// sensor offset.
///
/// # Errors
/// As [`calibrate_with`].
pub fn calibrate_driven(
    rec: &Recording,
    rig: &crate::model::driven_rig::DrivenRigFile,
    tare_s: Option<f64>,
    repair: Repair,
) -> Result<CalibratedDriven, AcquireError> {
    let ch = &rig.channels;
    let mut reports = Vec::new();
    let (x_m, force_n, t0_s, dt_s) = position_and_force(
        rec,
        &ch.displacement,
        ("force", &ch.force),
        tare_s,
        repair,
        &mut reports,
    )?;
    Ok(CalibratedDriven {
        t0_s,
        dt_s,
        x_m,
        force_n,
        out_of_range: reports,
    })
}
