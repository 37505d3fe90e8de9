//! The driven twin: a body of known mass on a guide with a known friction
//! law and a constant force offset, moved by a position controller that
//! follows a reference of back-and-forth moves at speeds spread
//! geometrically over a range (so that both slip directions and the
//! low-speed region are excited), with a speed ripple during each cruise
//! (so that the body accelerates away from rests and reversals, where the
//! mass is seen) and rests between moves. The drive
//! force is the actuator's first-order-lagged response to the controller's
//! command, held between samples; the recording holds the position
//! sensor's readings and the force sensor's (the force averaged over the
//! sample period centred on each sample, as an integrating ADC reads it,
//! so that the steps of a digital controller do not alias), each with
//! white noise, and the controller reads the same noisy position.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::PathBuf;

use serde::Serialize;

use super::motion::{Body, Motion, State, Transitions};
use super::rig::DrivenRigFile;
use super::DrivenError;
use crate::acquire::emulate::{Noise, SensorModel};
use crate::acquire::{Channel, Origin, Recording, SourceFormat};
use crate::model::laws::{Asymmetric, Branch};
use crate::model::rig::RigFileKind;

/// Everything that defines a driven twin.
#[derive(Debug, Clone, PartialEq)]
pub struct DrivenEmulateSpec {
    pub rig: DrivenRigFile,
    pub rig_path: PathBuf,
    pub mass_kg: f64,
    pub offset_n: f64,
    /// The true friction law (physical units: N against m/s).
    pub law: Asymmetric,
    pub duration_s: f64,
    pub sample_rate_hz: f64,
    /// Recorded at rest (holding position) before the first move, s.
    pub rest_s: f64,
    pub seed: u64,
    /// Position sensor noise, m rms.
    pub position_noise_m: f64,
    /// Force sensor noise, N rms.
    pub force_noise_n: f64,
    /// The reference's slowest and fastest speeds, m/s.
    pub speeds_m_per_s: [f64; 2],
    /// Speed levels between them (geometric).
    pub levels: usize,
    /// Cruise time of each move, s.
    pub cruise_s: f64,
    /// The reference's acceleration, m/s².
    pub acceleration_m_per_s2: f64,
    /// Rest between moves, s.
    pub dwell_s: f64,
    /// Relative amplitude of the speed ripple during each cruise (0 to
    /// 0.9): v = V·(1 + ripple·sin(2π·f·τ)), so that the body accelerates
    /// away from rests and reversals too (the mass needs it).
    pub ripple: f64,
    /// Its frequency, Hz.
    pub ripple_hz: f64,
    /// Closed-loop bandwidth of the position controller, Hz.
    pub bandwidth_hz: f64,
    /// Time constant of the actuator's force response, s.
    pub actuator_lag_s: f64,
    /// The guide's speed, m/s (the rig file's unless overridden).
    pub guide_speed_m_per_s: f64,
}

impl DrivenEmulateSpec {
    /// A twin of `rig` with the defaults: a 95 kg body (or the rig's mass),
    /// Coulomb–viscous friction of 25 N and 150 N·s/m both ways, a 3 N
    /// offset, speeds from 2 mm/s to 0.2 m/s in 8 levels, a 10 Hz
    /// controller and a 1 ms actuator, 1 µm and 0.5 N of sensor noise.
    pub fn new(rig: DrivenRigFile, rig_path: PathBuf) -> DrivenEmulateSpec {
        let positive =
            crate::model::laws::Branch::new(crate::model::form::DRIVEN_DEFAULT, &[25.0, 150.0]);
        DrivenEmulateSpec {
            mass_kg: rig.rig.block_mass_kg.unwrap_or(95.0),
            guide_speed_m_per_s: rig.rig.belt_speed_m_per_s,
            rig,
            rig_path,
            offset_n: 3.0,
            law: Asymmetric::new(positive, positive.mirrored()),
            duration_s: 60.0,
            sample_rate_hz: 1000.0,
            rest_s: 0.5,
            seed: 1,
            position_noise_m: 1e-6,
            force_noise_n: 0.5,
            speeds_m_per_s: [2e-3, 0.2],
            levels: 8,
            cruise_s: 0.6,
            acceleration_m_per_s2: 2.0,
            dwell_s: 0.15,
            ripple: 0.5,
            ripple_hz: 2.5,
            bandwidth_hz: 10.0,
            actuator_lag_s: 1e-3,
        }
    }
}

/// A branch as the truth file holds it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrueBranch {
    pub form: &'static str,
    pub params: BTreeMap<&'static str, f64>,
}

impl TrueBranch {
    fn of(b: &Branch) -> TrueBranch {
        TrueBranch {
            form: b.form().name(),
            params: b.named_params().into_iter().collect(),
        }
    }
}

/// What the twin was, written beside the recording (`FILE.truth.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DrivenTruth {
    pub schema: &'static str,
    pub kind: &'static str,
    pub tool: String,
    pub rig_file: PathBuf,
    pub mass_kg: f64,
    pub offset_n: f64,
    pub guide_speed_m_per_s: f64,
    pub positive: TrueBranch,
    pub negative: TrueBranch,
    pub seed: u64,
    pub duration_s: f64,
    pub sample_rate_hz: f64,
    pub rest_s: f64,
    pub position_noise_m: f64,
    pub force_noise_n: f64,
    pub speeds_m_per_s: [f64; 2],
    pub levels: usize,
    pub ripple: f64,
    pub ripple_hz: f64,
    pub bandwidth_hz: f64,
    pub actuator_lag_s: f64,
    /// Transitions of the true motion.
    pub events: BTreeMap<&'static str, u64>,
    /// Fraction of samples stuck to the guide.
    pub stick_fraction: f64,
}

/// The emulated recording and its truth.
#[derive(Debug, Clone, PartialEq)]
pub struct DrivenEmulated {
    pub recording: Recording,
    pub truth: DrivenTruth,
}

/// One move of the reference: from `x0` at speed `speed` (signed) for
/// `cruise` seconds between ramps of `accel`, with a speed ripple during
/// the cruise, then a dwell.
#[derive(Debug, Clone, Copy)]
struct Move {
    t0: f64,
    x0: f64,
    speed: f64,
    ramp: f64,
    cruise: f64,
    accel: f64,
    ripple: f64,
    /// Angular frequency of the ripple, rad/s; the cruise holds whole
    /// periods so the ripple starts and ends at zero.
    omega: f64,
    end: f64,
}

impl Move {
    fn distance(&self) -> f64 {
        self.speed * (self.ramp + self.cruise)
    }

    /// Displacement, velocity and acceleration of the ripple `u` seconds
    /// into the cruise: v = V·ripple·sin(ωu).
    fn ripple_at(&self, u: f64) -> (f64, f64, f64) {
        let (a, w) = (self.speed * self.ripple, self.omega);
        if w == 0.0 || a == 0.0 {
            return (0.0, 0.0, 0.0);
        }
        (
            a * (1.0 - (w * u).cos()) / w,
            a * (w * u).sin(),
            a * w * (w * u).cos(),
        )
    }

    /// Position, velocity and acceleration of the reference at `t`.
    fn at(&self, t: f64) -> (f64, f64, f64) {
        let s = self.speed.signum();
        let a = s * self.accel;
        let tau = t - self.t0;
        let (r, c) = (self.ramp, self.cruise);
        if tau <= 0.0 {
            (self.x0, 0.0, 0.0)
        } else if tau < r {
            (self.x0 + 0.5 * a * tau * tau, a * tau, a)
        } else if tau < r + c {
            let x_r = 0.5 * a * r * r;
            let (dx, dv, da) = self.ripple_at(tau - r);
            (
                self.x0 + x_r + self.speed * (tau - r) + dx,
                self.speed + dv,
                da,
            )
        } else if tau < 2.0 * r + c {
            let x_r = 0.5 * a * r * r;
            let u = tau - r - c;
            (
                self.x0 + x_r + self.speed * c + self.speed * u - 0.5 * a * u * u,
                self.speed - a * u,
                -a,
            )
        } else {
            (self.x0 + self.distance(), 0.0, 0.0)
        }
    }
}

/// The reference's moves covering `[start, end]`: each speed level out and
/// back, the levels from slow to fast and back again, repeated.
fn moves(spec: &DrivenEmulateSpec, start: f64, end: f64) -> Vec<Move> {
    let [lo, hi] = spec.speeds_m_per_s;
    let levels = spec.levels.max(1);
    let speed = |k: usize| {
        if levels == 1 {
            hi
        } else {
            lo * (hi / lo).powf(k as f64 / (levels - 1) as f64)
        }
    };
    // Up and down the levels: 0, 1, …, L−1, L−2, …, 1.
    let order: Vec<usize> = (0..levels)
        .chain((1..levels.saturating_sub(1)).rev())
        .collect();
    let mut out = Vec::new();
    let (mut t, mut x) = (start, 0.0);
    let mut k = 0;
    while t < end {
        let v = speed(order[k % order.len()]);
        for sign in [1.0, -1.0] {
            let ramp = v / spec.acceleration_m_per_s2;
            // Whole ripple periods in the cruise (none if it is shorter
            // than one).
            let periods = (spec.cruise_s * spec.ripple_hz).floor();
            let omega = if periods >= 1.0 {
                2.0 * PI * periods / spec.cruise_s
            } else {
                0.0
            };
            let m = Move {
                t0: t,
                x0: x,
                speed: sign * v,
                ramp,
                cruise: spec.cruise_s,
                accel: spec.acceleration_m_per_s2,
                ripple: spec.ripple,
                omega,
                end: t + 2.0 * ramp + spec.cruise_s + spec.dwell_s,
            };
            x += m.distance();
            t = m.end;
            out.push(m);
        }
        k += 1;
    }
    out
}

fn invalid(field: &'static str, value: f64, expected: &'static str) -> DrivenError {
    DrivenError::Setting {
        setting: field,
        value: value.to_string(),
        expected,
    }
}

fn check(spec: &DrivenEmulateSpec) -> Result<(), DrivenError> {
    let positive = |field, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(invalid(field, v, "a positive finite number"))
        }
    };
    positive("mass_kg", spec.mass_kg)?;
    positive("duration_s", spec.duration_s)?;
    positive("sample_rate_hz", spec.sample_rate_hz)?;
    positive("cruise_s", spec.cruise_s)?;
    positive("acceleration_m_per_s2", spec.acceleration_m_per_s2)?;
    positive("bandwidth_hz", spec.bandwidth_hz)?;
    positive("actuator_lag_s", spec.actuator_lag_s)?;
    for (field, v) in [
        ("rest_s", spec.rest_s),
        ("dwell_s", spec.dwell_s),
        ("ripple_hz", spec.ripple_hz),
        ("position_noise_m", spec.position_noise_m),
        ("force_noise_n", spec.force_noise_n),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(invalid(field, v, "a finite number ≥ 0"));
        }
    }
    if !spec.offset_n.is_finite() {
        return Err(invalid("offset_n", spec.offset_n, "a finite force in N"));
    }
    if !spec.guide_speed_m_per_s.is_finite() {
        return Err(invalid(
            "belt_speed_m_per_s",
            spec.guide_speed_m_per_s,
            "a finite guide speed in m/s",
        ));
    }
    let [lo, hi] = spec.speeds_m_per_s;
    if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= hi) {
        return Err(invalid(
            "speeds_m_per_s",
            lo,
            "a slowest speed > 0 and a fastest speed at least as large",
        ));
    }
    if !(0.0..=0.9).contains(&spec.ripple) {
        return Err(invalid(
            "ripple",
            spec.ripple,
            "a relative speed ripple from 0 to 0.9",
        ));
    }
    if spec.levels == 0 || spec.levels > 1000 {
        return Err(invalid(
            "levels",
            spec.levels as f64,
            "1 to 1000 speed levels",
        ));
    }
    let rows = spec.duration_s * spec.sample_rate_hz;
    if rows > 1e9 {
        return Err(invalid(
            "duration_s",
            spec.duration_s,
            "at most 1e9 samples (duration × sample rate)",
        ));
    }
    if spec.bandwidth_hz > 0.1 * spec.sample_rate_hz {
        return Err(invalid(
            "bandwidth_hz",
            spec.bandwidth_hz,
            "a controller bandwidth at most a tenth of the sample rate",
        ));
    }
    for (name, b) in [
        ("positive", &spec.law.positive),
        ("negative", &spec.law.negative),
    ] {
        b.validate(name).map_err(|e| DrivenError::Law {
            message: e.to_string(),
        })?;
    }
    Ok(())
}

/// What the emulated sensors recorded of the controlled motion, and what
/// the motion did.
struct Run {
    /// The position sensor's volts, one per sample.
    position_volts: Vec<f64>,
    /// The force sensor's volts, one per sample.
    force_volts: Vec<f64>,
    /// The motion's transitions.
    count: Transitions,
    /// Samples in stick.
    stuck: usize,
}

/// Runs the controlled motion for `n` samples: the body at rest on the
/// guide under the holding force the offset needs, driven through a lagged
/// actuator by a PD controller that reads the noisy position and follows
/// the spec's moves; both sensors sampled with their noise.
fn run(spec: &DrivenEmulateSpec, n: usize) -> Run {
    let ch = &spec.rig.channels;
    let fs = spec.sample_rate_hz;
    let dt = 1.0 / fs;
    let body = Body {
        mass_kg: spec.mass_kg,
        offset_n: spec.offset_n,
        guide_speed_m_per_s: spec.guide_speed_m_per_s,
        law: &spec.law,
    };
    let reference = moves(spec, spec.rest_s, spec.duration_s + 1.0);
    let w = 2.0 * PI * spec.bandwidth_hz;
    let (kp, kd) = (spec.mass_kg * w * w, 2.0 * 0.8 * spec.mass_kg * w);
    let sensor = |noise_volts: f64| SensorModel {
        noise_volts,
        hum_volts: 0.0,
        drift_volts_per_s: 0.0,
        adc_bits: None,
        adc_range_volts: [-1e12, 1e12],
        ..SensorModel::ideal()
    };
    let position_sensor = sensor(spec.position_noise_m * ch.displacement.volts_per_unit.abs());
    let force_sensor = sensor(spec.force_noise_n * ch.force.volts_per_unit.abs());
    let mut noise = Noise::new(spec.seed);

    // At rest on the guide under the holding force the offset needs.
    let mut force = -spec.offset_n;
    let v0 = spec.guide_speed_m_per_s;
    let mut s = State {
        t: 0.0,
        x: 0.0,
        v: v0,
        motion: body.motion_of(v0, force),
    };
    let mut count = Transitions::default();
    let (mut position_volts, mut force_volts) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut previous_x: Option<f64> = None;
    let mut current = 0;
    let mut stuck = 0usize;
    let lag = spec.actuator_lag_s;
    let mut earlier: Option<f64> = None;
    for k in 0..n {
        let t = k as f64 * dt;
        let (xv, _) = position_sensor.acquire(
            ch.displacement.volts_per_unit * s.x + ch.displacement.offset_volts,
            t,
            0.0,
            &mut noise,
        );
        position_volts.push(xv);
        stuck += usize::from(s.motion == Motion::Stick);
        // The controller reads the noisy position.
        let x_meas = (xv - ch.displacement.offset_volts) / ch.displacement.volts_per_unit;
        let v_meas = previous_x.map_or(0.0, |p| (x_meas - p) * fs);
        previous_x = Some(x_meas);
        while current + 1 < reference.len() && reference[current].end <= t {
            current += 1;
        }
        let (x_ref, v_ref, a_ref) = reference[current].at(t);
        let command = spec.mass_kg * a_ref + kp * (x_ref - x_meas) + kd * (v_ref - v_meas);
        let f0 = force;
        let drive = move |tt: f64| command + (f0 - command) * (-(tt - t) / lag).exp();
        // The force channel averages the force over the sample period
        // centred on its sample (an integrating, anti-aliased ADC): the
        // half period before it was kept from the last interval.
        let half = 0.5 * dt;
        let later = command * half + (f0 - command) * lag * (1.0 - (-half / lag).exp());
        let read = (earlier.unwrap_or(f0 * half) + later) / dt;
        let (fv, _) = force_sensor.acquire(
            ch.force.volts_per_unit * read + ch.force.offset_volts,
            t,
            0.0,
            &mut noise,
        );
        force_volts.push(fv);
        body.advance(&mut s, t + dt, 4, &drive, &mut count);
        force = drive(t + dt);
        // ∫ f over (t + dt/2, t + dt], for the next sample.
        let f_mid = drive(t + half);
        earlier = Some(command * half + (f_mid - command) * lag * (1.0 - (-half / lag).exp()));
    }
    Run {
        position_volts,
        force_volts,
        count,
        stuck,
    }
}

/// The emulated recording: the position and force sensors' volts as
/// channels, with the emulation's metadata.
fn recording_of(
    spec: &DrivenEmulateSpec,
    position_volts: Vec<f64>,
    force_volts: Vec<f64>,
) -> Recording {
    let ch = &spec.rig.channels;
    let dt = 1.0 / spec.sample_rate_hz;
    let volts = |name: &str, values| Channel {
        name: name.to_string(),
        unit: Some("V".to_string()),
        t0_s: 0.0,
        dt_s: dt,
        values,
    };
    let mut metadata = BTreeMap::new();
    metadata.insert(
        "emulated_by".to_string(),
        format!("frictionlab {}", env!("CARGO_PKG_VERSION")),
    );
    metadata.insert("seed".to_string(), spec.seed.to_string());
    metadata.insert(
        "rig_kind".to_string(),
        RigFileKind::Driven.name().to_string(),
    );
    Recording {
        source: PathBuf::new(),
        format: SourceFormat::Csv,
        segments: 1,
        metadata,
        channels: vec![
            volts(&ch.displacement.column, position_volts),
            volts(&ch.force.column, force_volts),
        ],
        origin: Origin::Samples,
    }
}

/// Runs the twin.
///
/// # Errors
/// [`DrivenError::Setting`] naming the first bad setting.
pub fn emulate(spec: &DrivenEmulateSpec) -> Result<DrivenEmulated, DrivenError> {
    check(spec)?;
    let fs = spec.sample_rate_hz;
    let n = (spec.duration_s * fs).round() as usize;
    let Run {
        position_volts,
        force_volts,
        count,
        stuck,
    } = run(spec, n);
    let recording = recording_of(spec, position_volts, force_volts);
    let truth = DrivenTruth {
        schema: "frictionlab.emulate-truth.v1",
        kind: RigFileKind::Driven.name(),
        tool: format!("frictionlab {}", env!("CARGO_PKG_VERSION")),
        rig_file: spec.rig_path.clone(),
        mass_kg: spec.mass_kg,
        offset_n: spec.offset_n,
        guide_speed_m_per_s: spec.guide_speed_m_per_s,
        positive: TrueBranch::of(&spec.law.positive),
        negative: TrueBranch::of(&spec.law.negative),
        seed: spec.seed,
        duration_s: spec.duration_s,
        sample_rate_hz: fs,
        rest_s: spec.rest_s,
        position_noise_m: spec.position_noise_m,
        force_noise_n: spec.force_noise_n,
        speeds_m_per_s: spec.speeds_m_per_s,
        levels: spec.levels,
        ripple: spec.ripple,
        ripple_hz: spec.ripple_hz,
        bandwidth_hz: spec.bandwidth_hz,
        actuator_lag_s: spec.actuator_lag_s,
        events: [
            ("stick", count.stick),
            ("slip", count.slip),
            ("reversal", count.reversal),
        ]
        .into_iter()
        .collect(),
        stick_fraction: stuck as f64 / n.max(1) as f64,
    };
    Ok(DrivenEmulated { recording, truth })
}
