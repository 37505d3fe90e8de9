//! The virtual rig: simulates the physical rig of a `rig.toml` with the
//! exact event-driven simulator and writes what its sensors would have
//! recorded — voltages with gain and offset, white noise, mains hum, a slow
//! drift, clipping and ADC quantisation — together with the truth.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::PathBuf;

use serde::Serialize;

use super::{Channel, Recording, SourceFormat};
use crate::model::form;
use crate::model::laws::{Asymmetric, Branch, Direction, FrictionLaw, Kinetic, StickBand};
use crate::model::rig::{PhysicalRig, RigFile, Scales};
use crate::model::{Contact, Conventions, Law, LawKind, Model, ModelError, Params, RigKind};
use crate::simulate::{
    EventKind, Phase, Settings, SimError, Simulator, StepOutcome, Summary, TrajectoryRecorder,
};

/// Errors of the virtual rig.
#[derive(Debug, thiserror::Error)]
pub enum EmulateError {
    #[error("emulate: `{field}` = {value}: expected {expected}")]
    Invalid {
        field: &'static str,
        value: String,
        expected: String,
    },
    #[error("emulate: {0}")]
    Model(#[from] ModelError),
    #[error("emulate: {0}")]
    Sim(#[from] SimError),
}

fn invalid(field: &'static str, value: impl std::fmt::Display, expected: &str) -> EmulateError {
    EmulateError::Invalid {
        field,
        value: value.to_string(),
        expected: expected.to_string(),
    }
}

/// The friction law of the virtual rig.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum EmulatedLaw {
    /// The asymmetric measured law (Eq. 6–8) with physical branches: forces
    /// in N as functions of the slip speed in m/s.
    Measured { positive: Branch, negative: Branch },
    /// μ1, μ2 or Coulomb with the given nondimensional law parameters.
    Coefficient {
        law: String,
        gamma1: f64,
        gamma2: f64,
        mud: f64,
    },
}

impl EmulatedLaw {
    /// The paper's identified branches (Sec. 4.3): T+ linear with Ts = 3.63 N,
    /// Tmin = 0.86 N, vmax = 0.27 m/s; T− double-exponential with
    /// Ts = −5.94 N, A1 = 3.23453 N, t1 = 0.0342 m/s, A2 = 2.87362 N,
    /// t2 = 0.30529 m/s about v_rel,min = −0.28 m/s ("the maximum negative
    /// velocity", signed), which in MODEL.md's form with v0 = 0 folds into
    /// the amplitudes: A·exp(−0.28/t). The printed second term's lost `exp`
    /// is restored. T− then runs from −4.79 N at zero slip to −5.48 N at
    /// 0.28 m/s below the static −5.94 N.
    pub fn paper() -> EmulatedLaw {
        let v_min: f64 = -0.28;
        EmulatedLaw::Measured {
            positive: Branch::new(form::PAPER_POSITIVE, &[3.63, 0.86, 0.27]),
            negative: Branch::new(
                form::PAPER_NEGATIVE,
                &[
                    -5.94,
                    3.23453 * (v_min / 0.0342).exp(),
                    0.0342,
                    2.87362 * (v_min / 0.30529).exp(),
                    0.30529,
                    0.0,
                ],
            ),
        }
    }

    fn law(&self, scales: &Scales) -> Result<Law, EmulateError> {
        match self {
            EmulatedLaw::Measured { positive, negative } => {
                let law = Asymmetric::new(
                    positive.scaled(scales.force_n, scales.velocity_m_per_s),
                    negative.scaled(scales.force_n, scales.velocity_m_per_s),
                );
                law.positive.validate("positive")?;
                law.negative.validate("negative")?;
                Ok(law.into())
            }
            EmulatedLaw::Coefficient { .. } => {
                unreachable!("coefficient laws are built by Model::new")
            }
        }
    }
}

/// Sensor and acquisition imperfections, in volts at the DAQ input.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SensorModel {
    /// White noise, V rms.
    pub noise_volts: f64,
    /// Mains hum amplitude, V.
    pub hum_volts: f64,
    pub hum_hz: f64,
    /// Slow linear drift, V/s.
    pub drift_volts_per_s: f64,
    /// ADC resolution (12 or 16 bits), `None` for no quantisation.
    pub adc_bits: Option<u32>,
    /// ADC input range; readings beyond it clip.
    pub adc_range_volts: [f64; 2],
    /// Impulsive noise: the fraction of samples hit by a spike (0: none) …
    pub spike_fraction: f64,
    /// … and its largest amplitude, V: each spike has a random sign and an
    /// amplitude uniform between half and all of this.
    pub spike_volts: f64,
}

impl SensorModel {
    /// Ideal sensors: no noise, hum, drift or quantisation (a ±10 V range,
    /// never clipping what the rig's gains produce).
    pub fn ideal() -> SensorModel {
        SensorModel {
            noise_volts: 0.0,
            hum_volts: 0.0,
            hum_hz: 50.0,
            drift_volts_per_s: 0.0,
            adc_bits: None,
            adc_range_volts: [-10.0, 10.0],
            spike_fraction: 0.0,
            spike_volts: 0.0,
        }
    }
}

impl Default for SensorModel {
    /// A 16-bit ±10 V DAQ card, 1 mV rms noise, 0.5 mV of 50 Hz hum and
    /// 20 µV/s drift.
    fn default() -> SensorModel {
        SensorModel {
            noise_volts: 1e-3,
            hum_volts: 5e-4,
            hum_hz: 50.0,
            drift_volts_per_s: 2e-5,
            adc_bits: Some(16),
            adc_range_volts: [-10.0, 10.0],
            spike_fraction: 0.0,
            spike_volts: 0.0,
        }
    }
}

/// Everything that defines an emulated recording.
#[derive(Debug, Clone, PartialEq)]
pub struct EmulateSpec {
    pub rig: RigFile,
    pub rig_path: PathBuf,
    pub law: EmulatedLaw,
    /// Recorded duration, s.
    pub duration_s: f64,
    pub sample_rate_hz: f64,
    /// Simulated but not recorded before the recording starts, s (lets the
    /// stick-slip cycle settle, as the experimenters wait before logging).
    pub settle_s: f64,
    /// Recorded at rest before the belt starts, s: the block and angle body
    /// at their zero positions, the sensors reading their offsets (plus
    /// noise), as labs record before starting the belt to tare the sensors.
    pub rest_s: f64,
    pub seed: u64,
    pub sensor: SensorModel,
    /// Overrides the rig's belt speed, m/s (signed).
    pub belt_speed_m_per_s: Option<f64>,
    /// Relative spread of the static limit from one stick to the next (the
    /// standard deviation of a factor of mean 1, drawn at every stick onset
    /// and held to the next): events of many sizes, as a track of uneven
    /// grip gives them. 0: every stick has the law's static value.
    pub static_spread: f64,
}

/// One breakaway of the emulated motion: when, which way, and the static
/// limit the block broke away from (N).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrueBreakaway {
    /// On the recording's clock, s.
    pub t_s: f64,
    /// `positive` (into slip+) or `negative`.
    pub direction: &'static str,
    /// The static limit in that direction, N (signed).
    pub static_force_n: f64,
}

/// The ground truth written beside an emulated recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Truth {
    pub schema: &'static str,
    pub tool: String,
    pub rig_file: PathBuf,
    pub rig: PhysicalRig,
    pub law: EmulatedLaw,
    /// The nondimensional parameters the simulation used.
    pub params: BTreeMap<&'static str, f64>,
    pub scales: Scales,
    pub seed: u64,
    pub duration_s: f64,
    pub sample_rate_hz: f64,
    pub settle_s: f64,
    pub rest_s: f64,
    pub sensor: SensorModel,
    /// Physical initial state of the simulation [x m, ẋ m/s, y m, ẏ m/s].
    pub initial_state: [f64; 4],
    /// Events during the recorded span, by kind.
    pub events: BTreeMap<&'static str, u64>,
    /// Relative spread of the static limit between sticks.
    pub static_spread: f64,
    /// Every breakaway in the recorded span, with its static limit.
    pub breakaways: Vec<TrueBreakaway>,
    /// Samples hit by impulsive noise (any channel).
    pub spikes: usize,
    pub stick_fraction: f64,
    /// The clean physical signals at the first sample.
    pub first_sample: [f64; 4],
}

/// An emulated recording and its truth.
#[derive(Debug, Clone, PartialEq)]
pub struct Emulated {
    pub recording: Recording,
    pub truth: Truth,
}

/// A small, fast, seedable generator (xoshiro256++, seeded by SplitMix64),
/// so that recordings are reproducible from their seed without a
/// dependency.
pub(crate) struct Noise {
    s: [u64; 4],
    spare: Option<f64>,
}

impl Noise {
    pub(crate) fn new(seed: u64) -> Noise {
        let mut z = seed;
        let mut next = || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        Noise {
            s: [next(), next(), next(), next()],
            spare: None,
        }
    }

    fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in (0, 1].
    pub(crate) fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller, both values used).
    pub(crate) fn gaussian(&mut self) -> f64 {
        if let Some(v) = self.spare.take() {
            return v;
        }
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let theta = 2.0 * PI * self.uniform();
        self.spare = Some(r * theta.sin());
        r * theta.cos()
    }
}

fn check(spec: &EmulateSpec) -> Result<(), EmulateError> {
    let positive = |field, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(invalid(field, v, "a finite number > 0"))
        }
    };
    positive("duration_s", spec.duration_s)?;
    positive("sample_rate_hz", spec.sample_rate_hz)?;
    if !(spec.settle_s.is_finite() && spec.settle_s >= 0.0) {
        return Err(invalid("settle_s", spec.settle_s, "a finite number ≥ 0"));
    }
    if !(spec.rest_s.is_finite() && spec.rest_s >= 0.0) {
        return Err(invalid("rest_s", spec.rest_s, "a finite number ≥ 0"));
    }
    if spec.rest_s > 0.0 && spec.settle_s > 0.0 {
        return Err(invalid(
            "rest_s",
            spec.rest_s,
            "no rest period together with a settling time (the rig cannot be at rest after it has run)",
        ));
    }
    let samples = spec.duration_s * spec.sample_rate_hz;
    if samples > 2e9 {
        return Err(invalid(
            "duration_s",
            spec.duration_s,
            "fewer than 2e9 samples in all",
        ));
    }
    if !(spec.static_spread.is_finite() && (0.0..=0.5).contains(&spec.static_spread)) {
        return Err(invalid(
            "static_spread",
            spec.static_spread,
            "a relative spread from 0 to 0.5",
        ));
    }
    let s = &spec.sensor;
    if !(s.spike_fraction.is_finite() && (0.0..=0.1).contains(&s.spike_fraction)) {
        return Err(invalid(
            "spike_fraction",
            s.spike_fraction,
            "a fraction of samples from 0 to 0.1",
        ));
    }
    for (field, v) in [
        ("noise_volts", s.noise_volts),
        ("hum_volts", s.hum_volts),
        ("hum_hz", s.hum_hz),
        ("spike_volts", s.spike_volts),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(invalid(field, v, "a finite number ≥ 0"));
        }
    }
    if !s.drift_volts_per_s.is_finite() {
        return Err(invalid(
            "drift_volts_per_s",
            s.drift_volts_per_s,
            "a finite number",
        ));
    }
    if let Some(bits) = s.adc_bits {
        if !(2..=24).contains(&bits) {
            return Err(invalid(
                "adc_bits",
                bits,
                "a resolution from 2 to 24 bits (12 and 16 are usual)",
            ));
        }
    }
    let [lo, hi] = s.adc_range_volts;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(invalid(
            "adc_range_volts",
            format!("[{lo}, {hi}]"),
            "an increasing pair of volts",
        ));
    }
    Ok(())
}

impl SensorModel {
    /// What the DAQ records for the clean voltage `v` at time `t`, and
    /// whether a spike hit it.
    pub(crate) fn acquire(&self, v: f64, t: f64, hum_phase: f64, noise: &mut Noise) -> (f64, bool) {
        let spike = if self.spike_fraction > 0.0 && noise.uniform() <= self.spike_fraction {
            let sign = if noise.uniform() < 0.5 { -1.0 } else { 1.0 };
            sign * self.spike_volts * (0.5 + 0.5 * noise.uniform())
        } else {
            0.0
        };
        let raw = v
            + self.noise_volts * noise.gaussian()
            + self.hum_volts * (2.0 * PI * self.hum_hz * t + hum_phase).sin()
            + self.drift_volts_per_s * t
            + spike;
        let [lo, hi] = self.adc_range_volts;
        let clipped = raw.clamp(lo, hi);
        let read = match self.adc_bits {
            None => clipped,
            Some(bits) => {
                let levels = ((1u64 << bits) - 1) as f64;
                let lsb = (hi - lo) / levels;
                lo + ((clipped - lo) / lsb).round() * lsb
            }
        };
        (read, spike != 0.0)
    }
}

/// A law whose static band is `factor` times another's, its kinetic part
/// unchanged.
#[derive(Debug)]
struct ScaledStatic {
    law: Law,
    factor: f64,
}

impl FrictionLaw for ScaledStatic {
    fn name(&self) -> &'static str {
        self.law.name()
    }
    fn kinetic(&self, slip: Direction, speed: f64, normal: f64) -> Kinetic {
        self.law.kinetic(slip, speed, normal)
    }
    fn stick_band(&self, normal: f64) -> StickBand {
        let b = self.law.stick_band(normal);
        StickBand {
            lower: self.factor * b.lower,
            upper: self.factor * b.upper,
            d_lower_d_normal: self.factor * b.d_lower_d_normal,
            d_upper_d_normal: self.factor * b.d_upper_d_normal,
        }
    }
}

/// `model` with its static band scaled by `factor` (the model itself when
/// the factor is 1).
fn with_static(model: &Model, factor: f64) -> Model {
    if factor == 1.0 {
        return model.clone();
    }
    Model {
        law: Law::Custom(std::sync::Arc::new(ScaledStatic {
            law: model.law.clone(),
            factor,
        })),
        ..model.clone()
    }
}

/// The rig file's displacement channel, and its angle channel on a
/// two-dof rig: the sensors the twin records.
fn sensor_channels(
    spec: &EmulateSpec,
    rig_file: &RigFile,
    kind: RigKind,
) -> Result<
    (
        crate::model::rig::Channel,
        Option<crate::model::rig::Channel>,
    ),
    EmulateError,
> {
    let displacement = rig_file.channels.displacement.clone().ok_or_else(|| {
        invalid(
            "rig",
            spec.rig_path.display(),
            "a [channels.displacement] table",
        )
    })?;
    let angle = if kind.has_angle_body() {
        Some(rig_file.channels.angle.clone().ok_or_else(|| {
            invalid(
                "rig",
                spec.rig_path.display(),
                "a [channels.angle] table for a two-dof rig",
            )
        })?)
    } else {
        None
    };
    Ok((displacement, angle))
}

/// What the sensors record of the simulated states.
struct Sensed {
    /// The displacement sensor's volts, and the angle sensor's (two-dof).
    laser: Vec<f64>,
    hall: Vec<f64>,
    /// Samples hit by a spike.
    spikes: usize,
}

/// The sensor voltages of `states` (nondimensional: x, ẋ, y, ẏ in units of
/// `length`; the angle is y·length/r, r the lever arm): each channel's gain and offset,
/// then the sensor model's noise, hum, drift, spikes and quantisation,
/// from the spec's seed.
fn sensed(
    spec: &EmulateSpec,
    states: &[[f64; 4]],
    r: f64,
    length: f64,
    displacement: &crate::model::rig::Channel,
    angle: Option<&crate::model::rig::Channel>,
) -> Sensed {
    let rows = states.len();
    let mut noise = Noise::new(spec.seed);
    let hum_phases = [2.0 * PI * noise.uniform(), 2.0 * PI * noise.uniform()];
    let mut laser = Vec::with_capacity(rows);
    let mut hall = Vec::with_capacity(if angle.is_some() { rows } else { 0 });
    let mut spikes = 0;
    for (i, state) in states.iter().enumerate() {
        let t = i as f64 / spec.sample_rate_hz;
        let x_m = state[0] * length;
        let (v, hit) = spec.sensor.acquire(
            displacement.volts_per_unit * x_m + displacement.offset_volts,
            t,
            hum_phases[0],
            &mut noise,
        );
        laser.push(v);
        spikes += usize::from(hit);
        if let Some(a) = angle {
            let phi = state[2] * length / r;
            let (v, hit) = spec.sensor.acquire(
                a.volts_per_unit * phi + a.offset_volts,
                t,
                hum_phases[1],
                &mut noise,
            );
            hall.push(v);
            spikes += usize::from(hit);
        }
    }
    Sensed {
        laser,
        hall,
        spikes,
    }
}

/// The emulated model on `rig` (scales `scales`) and its parameters: the
/// coefficient law with the spec's constants, or the measured law in
/// nondimensional units.
fn model_of(
    spec: &EmulateSpec,
    rig: &PhysicalRig,
    scales: &Scales,
) -> Result<(Model, Params), EmulateError> {
    let mut params: Params = rig.params();
    let model = match &spec.law {
        EmulatedLaw::Coefficient {
            law,
            gamma1,
            gamma2,
            mud,
        } => {
            params.gamma1 = *gamma1;
            params.gamma2 = *gamma2;
            params.mud = *mud;
            let kind: LawKind = law.parse()?;
            Model::new(
                params,
                kind,
                rig.kind,
                Conventions::Derived,
                Contact::Unilateral,
            )?
        }
        measured => Model::with_law(
            params,
            measured.law(scales)?,
            rig.kind,
            Conventions::Derived,
            Contact::Unilateral,
        )?,
    };
    Ok((model, params))
}

/// The simulated motion: the states on the sample grid, the samples at
/// rest first (nondimensional: x, ẋ, y, ẏ), the simulator's summary and
/// the breakaways with their static limits.
struct Simulated {
    states: Vec<[f64; 4]>,
    summary: Summary,
    breakaways: Vec<TrueBreakaway>,
}

/// Simulates `model` over the spec's duration, sampled at its rate after
/// the settling time; the static limit of each stick is the law's, scaled
/// by a factor drawn at every stick onset (from its own generator, so that
/// the sensor noise of a seed does not depend on the spread).
fn simulate(spec: &EmulateSpec, model: Model, scales: &Scales) -> Result<Simulated, EmulateError> {
    let w = scales.omega_rad_per_s;
    let n = (spec.duration_s * spec.sample_rate_hz).floor() as usize + 1;
    // Samples at rest before the belt starts; the motion starts at the
    // first sample after them.
    let n_rest = ((spec.rest_s * spec.sample_rate_hz).round() as usize).min(n);
    let n_motion = n - n_rest;
    let dt_tau = w / spec.sample_rate_hz;
    let tau_start = w * spec.settle_s;
    let tau_end = tau_start + n_motion.saturating_sub(1) as f64 * dt_tau;
    let x0 = vec![0.0; model.dim()];
    let settings = Settings {
        t_end: tau_end,
        // Guards must be sampled finer than the output grid.
        max_step: dt_tau.clamp(1e-3, 1.0),
        ..Settings::default()
    };
    let mut recorder = TrajectoryRecorder::uniform(tau_start, dt_tau);
    let mut summary = Summary::from(tau_start);
    let mut grip = Noise::new(spec.seed ^ 0x5717_C0DE);
    let mut draw = || {
        if spec.static_spread > 0.0 {
            (1.0 + spec.static_spread * grip.gaussian()).max(0.05)
        } else {
            1.0
        }
    };
    let base = model;
    let mut sim = Simulator::new(with_static(&base, draw()), &x0, 0.0, settings)?;
    let force = scales.force_n;
    let mut breakaways = Vec::new();
    loop {
        match sim.step(&mut (&mut recorder, &mut summary))? {
            StepOutcome::End => break,
            StepOutcome::Continue => {}
            StepOutcome::Event(e) => match e.kind {
                EventKind::StickToSlip if e.t >= tau_start => {
                    let model = sim.model();
                    let band = model.law.stick_band(model.normal(&e.state));
                    let (direction, limit) = if e.to == Phase::SlipPositive {
                        ("positive", band.upper)
                    } else {
                        ("negative", band.lower)
                    };
                    breakaways.push(TrueBreakaway {
                        t_s: spec.rest_s + (e.t - tau_start) / w,
                        direction,
                        static_force_n: limit * force,
                    });
                }
                EventKind::SlipToStick if spec.static_spread > 0.0 => {
                    let state = sim.state();
                    sim = Simulator::new(
                        with_static(&base, draw()),
                        &state[..base.dim()],
                        sim.time(),
                        settings,
                    )?;
                }
                _ => {}
            },
        }
    }
    let (t_end, x_end, phase_end) = (sim.time(), sim.state(), sim.phase());
    recorder.finish(t_end, x_end, phase_end);
    let motion = recorder.x.len().min(n_motion);
    let rest = std::iter::repeat_n([0.0; 4], n_rest);
    let states: Vec<[f64; 4]> = rest
        .chain(recorder.x.iter().take(motion).copied())
        .collect();
    Ok(Simulated {
        states,
        summary,
        breakaways,
    })
}

/// The emulated recording: the displacement sensor's volts `laser` and,
/// on a two-dof rig, the angle sensor's `hall` as channels, with the
/// emulation's metadata.
fn recording_of(
    spec: &EmulateSpec,
    displacement: &crate::model::rig::Channel,
    angle: Option<&crate::model::rig::Channel>,
    laser: Vec<f64>,
    hall: Vec<f64>,
) -> Recording {
    let dt_s = 1.0 / spec.sample_rate_hz;
    let volts = |name: &str, values| Channel {
        name: name.to_string(),
        unit: Some("V".to_string()),
        t0_s: 0.0,
        dt_s,
        values,
    };
    let mut channels = vec![volts(&displacement.column, laser)];
    if let Some(a) = angle {
        channels.push(volts(&a.column, hall));
    }
    let mut metadata = BTreeMap::new();
    metadata.insert(
        "emulated_by".to_string(),
        format!("frictionlab {}", env!("CARGO_PKG_VERSION")),
    );
    metadata.insert("seed".to_string(), spec.seed.to_string());
    Recording {
        source: PathBuf::new(),
        format: SourceFormat::Csv,
        segments: 1,
        metadata,
        channels,
        origin: crate::acquire::Origin::Samples,
    }
}

/// Runs the virtual rig.
///
/// # Errors
/// [`EmulateError`] for invalid settings, an unrealisable rig or law, or a
/// failed simulation.
pub fn emulate(spec: &EmulateSpec) -> Result<Emulated, EmulateError> {
    check(spec)?;
    let mut rig_file = spec.rig.clone();
    if let Some(v) = spec.belt_speed_m_per_s {
        if !v.is_finite() {
            return Err(invalid("belt_speed_m_per_s", v, "a finite speed"));
        }
        rig_file.rig.belt_speed_m_per_s = v;
    }
    let rig = rig_file
        .physical(&spec.rig_path)
        .map_err(|e| invalid("rig", e, "a valid rig"))?;
    let (displacement, angle) = sensor_channels(spec, &rig_file, rig.kind)?;
    let scales = rig.scales();
    let (model, params) = model_of(spec, &rig, &scales)?;
    let Simulated {
        states,
        summary,
        breakaways,
    } = simulate(spec, model, &scales)?;

    // Physical signals and sensor voltages.
    let length = scales.length_m;
    let Sensed {
        laser,
        hall,
        spikes,
    } = sensed(
        spec,
        &states,
        rig.lever_arm_m,
        length,
        &displacement,
        angle.as_ref(),
    );
    let recording = recording_of(spec, &displacement, angle.as_ref(), laser, hall);

    let first = states.first().copied().unwrap_or([0.0; 4]);
    let v = scales.velocity_m_per_s;
    let truth = Truth {
        schema: "frictionlab.emulate-truth.v1",
        tool: format!("frictionlab {}", env!("CARGO_PKG_VERSION")),
        rig_file: spec.rig_path.clone(),
        rig,
        law: spec.law.clone(),
        params: params.named().into_iter().collect(),
        scales,
        seed: spec.seed,
        duration_s: spec.duration_s,
        sample_rate_hz: spec.sample_rate_hz,
        settle_s: spec.settle_s,
        rest_s: spec.rest_s,
        sensor: spec.sensor,
        initial_state: [0.0; 4],
        events: summary.counts(),
        static_spread: spec.static_spread,
        breakaways,
        spikes,
        stick_fraction: summary.stick_fraction(),
        first_sample: [
            first[0] * length,
            first[1] * v,
            first[2] * length,
            first[3] * v,
        ],
    };
    Ok(Emulated { recording, truth })
}

/// The motion of a reciprocating tribometer, for its twins: from rest at
/// 0, strokes to `stroke_m` and back at `speed_m_per_s`, each followed by
/// a dwell of `dwell_s`, sampled at `fs_hz` for `duration_s`, the
/// position rounded to the encoder's `resolution_m` (0: exact). Returns
/// (t, x).
pub fn reciprocating_motion(
    stroke_m: f64,
    speed_m_per_s: f64,
    dwell_s: f64,
    fs_hz: f64,
    duration_s: f64,
    resolution_m: f64,
) -> (Vec<f64>, Vec<f64>) {
    let ramp = stroke_m / speed_m_per_s;
    let period = 2.0 * (ramp + dwell_s);
    let n = (duration_s * fs_hz).max(0.0) as usize;
    let t: Vec<f64> = (0..n).map(|i| i as f64 / fs_hz).collect();
    let x = t
        .iter()
        .map(|&t| {
            let u = t % period;
            let x = if u < ramp {
                stroke_m * u / ramp
            } else if u < ramp + dwell_s {
                stroke_m
            } else if u < 2.0 * ramp + dwell_s {
                stroke_m * (1.0 - (u - ramp - dwell_s) / ramp)
            } else {
                0.0
            };
            if resolution_m > 0.0 {
                (x / resolution_m).round() * resolution_m
            } else {
                x
            }
        })
        .collect();
    (t, x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_noise_has_unit_variance_and_is_reproducible() {
        let mut a = Noise::new(7);
        let xs: Vec<f64> = (0..200_000).map(|_| a.gaussian()).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        // Standard errors: mean 1/√n = 2.2e−3, variance √(2/n) = 3.2e−3.
        assert!(mean.abs() < 1e-2, "{mean}");
        assert!((var - 1.0).abs() < 1.6e-2, "{var}");
        let mut b = Noise::new(7);
        assert_eq!(b.gaussian(), xs[0]);
        let mut c = Noise::new(8);
        assert_ne!(c.gaussian(), xs[0]);
    }

    #[test]
    fn quantisation_and_clipping_follow_the_adc() {
        let sensor = SensorModel {
            noise_volts: 0.0,
            hum_volts: 0.0,
            hum_hz: 50.0,
            drift_volts_per_s: 0.0,
            adc_bits: Some(12),
            adc_range_volts: [0.0, 10.0],
            ..SensorModel::ideal()
        };
        let mut noise = Noise::new(1);
        let lsb = 10.0 / 4095.0;
        let (v, _) = sensor.acquire(3.3, 0.0, 0.0, &mut noise);
        assert!((v - 3.3).abs() <= 0.5 * lsb + 1e-12);
        assert!(((v / lsb) - (v / lsb).round()).abs() < 1e-9, "on a code");
        assert_eq!(sensor.acquire(12.0, 0.0, 0.0, &mut noise).0, 10.0);
        assert_eq!(sensor.acquire(-1.0, 0.0, 0.0, &mut noise).0, 0.0);
    }
}
