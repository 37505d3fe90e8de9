//! The physical rig (`rig.toml`) and its conversion to and from the
//! nondimensional parameters (MODEL.md):
//!
//! ```text
//! ω² = k1/m,  τ = ω·t,  L = μ0·N0/k2,  force scale μ0·N0,  velocity scale L·ω
//! α1 = k1/k2   α2 = ω²J/(k2·r²)   β1 = (k1+k2)/k2   β2 = μ0·k3/k2
//! β3 = (k2+k3)/k2   η1 = c1·ω/k2   η2 = c2·ω·μ0/k2   η12 = ω·(c1+c2)/k2
//! ```
//!
//! The block-only rig has `L = μ0·N0/k1` and no angle body.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{Params, RigKind};

/// Errors reading or checking a rig description.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error("{path}: cannot read: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: `{field}`: expected {expected}")]
    Invalid {
        path: PathBuf,
        field: String,
        expected: String,
    },
    /// Valid values whose derived scale or nondimensional parameter is not
    /// a finite number above zero (an overflow or underflow).
    #[error(
        "{path}: the rig's {quantity} is {value:e}, from `{keys}`; expected rig values whose \
         scales and nondimensional parameters are finite (and the scales above zero)"
    )]
    Derived {
        path: PathBuf,
        quantity: &'static str,
        value: f64,
        keys: &'static str,
    },
}

/// The whole `rig.toml`: the rig, its channels and conditioning settings.
/// Unknown keys anywhere are errors.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RigFile {
    pub rig: RigSection,
    #[serde(default)]
    pub channels: Channels,
    #[serde(default)]
    pub conditioning: Option<Conditioning>,
}

/// The `[rig]` table: physical parameters with their SI unit in the key.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RigSection {
    pub kind: RigFileKind,
    pub block_mass_kg: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_inertia_kg_m2: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lever_arm_m: Option<f64>,
    pub k1_n_per_m: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k2_n_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k3_n_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c1_n_s_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c2_n_s_per_m: Option<f64>,
    pub normal_force_n: f64,
    pub mu0: f64,
    pub belt_speed_m_per_s: f64,
}

/// Every kind of rig a rig file declares (`[rig] kind`): the one enum of
/// rig kinds, read from the file once ([`RigFileKind::of_file`]) and
/// dispatched on by the commands, `init`, `run` and the Python package.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum RigFileKind {
    /// A block on a belt pressed by an angle body (the seed's rig).
    TwoDof,
    /// A block on a spring over a moving surface (a spring–slider).
    BlockOnly,
    /// A body moved by a measured drive force (a linear axis).
    Driven,
    /// A measured motion and the friction force measured directly (a
    /// tribometer's force sensor), with or without a normal-force channel.
    Tribometer,
}

impl RigFileKind {
    /// Every kind, in the order `init` and the docs list them.
    pub const ALL: [RigFileKind; 4] = [
        RigFileKind::TwoDof,
        RigFileKind::BlockOnly,
        RigFileKind::Driven,
        RigFileKind::Tribometer,
    ];

    /// The name a rig file gives it.
    pub fn name(self) -> &'static str {
        match self {
            RigFileKind::TwoDof => "two-dof",
            RigFileKind::BlockOnly => "block-only",
            RigFileKind::Driven => "driven",
            RigFileKind::Tribometer => "tribometer",
        }
    }

    /// The simulated belt rig of this kind; `None` for a driven rig or a
    /// tribometer (no belt: the motion is measured, not simulated from the
    /// springs).
    pub fn belt(self) -> Option<RigKind> {
        match self {
            RigFileKind::TwoDof => Some(RigKind::TwoDof),
            RigFileKind::BlockOnly => Some(RigKind::BlockOnly),
            RigFileKind::Driven | RigFileKind::Tribometer => None,
        }
    }

    /// The commented rig file `init` writes for this kind.
    pub fn template(self) -> &'static str {
        match self {
            RigFileKind::TwoDof => super::rig_templates::TWO_DOF,
            RigFileKind::BlockOnly => super::rig_templates::BLOCK_ONLY,
            RigFileKind::Driven => super::rig_templates::DRIVEN,
            RigFileKind::Tribometer => super::rig_templates::TRIBOMETER,
        }
    }

    /// Whether its rig has the angle body (and so an angle channel).
    pub fn has_angle_body(self) -> bool {
        self.belt().is_some_and(RigKind::has_angle_body)
    }

    /// Whether it is the driven kind.
    pub fn is_driven(self) -> bool {
        self == RigFileKind::Driven
    }

    /// Whether it is the tribometer kind (friction measured directly).
    pub fn is_tribometer(self) -> bool {
        self == RigFileKind::Tribometer
    }

    /// The kind `text` (the rig file at `path`) declares, read before the
    /// rest of it, so that each kind is read as itself and a command that
    /// does not take it can say so.
    ///
    /// # Errors
    /// [`RigError::Parse`] for text that is not TOML, [`RigError::Invalid`]
    /// naming `rig.kind` when it is missing or not one of the kinds.
    pub fn declared(path: &Path, text: &str) -> Result<RigFileKind, RigError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| RigError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let kind = table.get("rig").and_then(|r| r.get("kind"));
        let names = RigFileKind::ALL
            .iter()
            .map(|k| format!("\"{}\"", k.name()))
            .collect::<Vec<_>>()
            .join(", ");
        let invalid = |found: String| RigError::Invalid {
            path: path.to_path_buf(),
            field: "rig.kind".into(),
            expected: format!("one of {names}, not {found}"),
        };
        match kind {
            None => Err(invalid("nothing".into())),
            Some(toml::Value::String(s)) => RigFileKind::ALL
                .into_iter()
                .find(|k| k.name() == s)
                .ok_or_else(|| invalid(format!("\"{s}\""))),
            Some(other) => Err(invalid(other.to_string())),
        }
    }

    /// The kind the rig file at `path` declares.
    ///
    /// # Errors
    /// [`RigError::Read`], or as [`RigFileKind::declared`].
    pub fn of_file(path: &Path) -> Result<RigFileKind, RigError> {
        let text = std::fs::read_to_string(path).map_err(|source| RigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        RigFileKind::declared(path, &text)
    }
}

impl From<RigKind> for RigFileKind {
    fn from(k: RigKind) -> RigFileKind {
        match k {
            RigKind::TwoDof => RigFileKind::TwoDof,
            RigKind::BlockOnly => RigFileKind::BlockOnly,
        }
    }
}

impl std::fmt::Display for RigFileKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The sensor channels.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Channels {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub displacement: Option<Channel>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle: Option<Channel>,
}

/// A linear sensor: `volts = volts_per_unit·quantity + offset_volts`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Channel {
    pub column: String,
    pub volts_per_unit: f64,
    #[serde(default)]
    pub offset_volts: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range_volts: Option<[f64; 2]>,
}

/// The `[conditioning]` table.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Conditioning {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub despike: Option<Despike>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub filter: Option<FilterSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub differentiator: Option<Differentiator>,
}

/// Running-median despiking.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "lowercase")]
pub enum Despike {
    Hampel { window: usize, threshold: f64 },
}

/// Low-pass filter settings.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "lowercase")]
pub enum FilterSpec {
    Elliptic {
        /// The order, or `"auto"` (chosen with the cutoff).
        #[serde(default)]
        order: Auto<usize>,
        #[serde(default = "default_ripple_db")]
        ripple_db: f64,
        #[serde(default = "default_attenuation_db")]
        attenuation_db: f64,
        /// Hz, or `"auto"`: chosen from the recording (its noise floor and
        /// spectrum, and the slips' time scale).
        cutoff_hz: Auto<f64>,
    },
}

fn default_ripple_db() -> f64 {
    0.1
}

fn default_attenuation_db() -> f64 {
    60.0
}

/// A setting a rig file may leave to the data: a value, or `"auto"`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Auto<T> {
    /// Chosen from the recording.
    #[default]
    Auto,
    Value(T),
}

impl<T: Copy> Auto<T> {
    /// The value, if one was given.
    pub fn value(self) -> Option<T> {
        match self {
            Auto::Auto => None,
            Auto::Value(v) => Some(v),
        }
    }
}

impl<T: Serialize> Serialize for Auto<T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Auto::Auto => s.serialize_str("auto"),
            Auto::Value(v) => v.serialize(s),
        }
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Auto<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw<T> {
            Text(String),
            Value(T),
        }
        match Raw::<T>::deserialize(d)? {
            Raw::Value(v) => Ok(Auto::Value(v)),
            Raw::Text(t) if t == "auto" => Ok(Auto::Auto),
            Raw::Text(t) => Err(serde::de::Error::custom(format!(
                "`{t}`: expected a number or \"auto\""
            ))),
        }
    }
}

/// How velocities and accelerations are formed.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "lowercase")]
pub enum Differentiator {
    Central,
    Real { time_constant_s: f64 },
}

/// A validated physical rig in SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PhysicalRig {
    pub kind: RigKind,
    pub block_mass_kg: f64,
    pub angle_inertia_kg_m2: f64,
    pub lever_arm_m: f64,
    pub k1_n_per_m: f64,
    pub k2_n_per_m: f64,
    pub k3_n_per_m: f64,
    pub c1_n_s_per_m: f64,
    pub c2_n_s_per_m: f64,
    pub normal_force_n: f64,
    pub mu0: f64,
    pub belt_speed_m_per_s: f64,
}

/// The scales that make the equations nondimensional.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Scales {
    /// ω = √(k1/m), rad/s; nondimensional time τ = ω·t.
    pub omega_rad_per_s: f64,
    /// 1/ω: seconds per unit of τ.
    pub time_s: f64,
    /// L, metres per unit of x1 and y1.
    pub length_m: f64,
    /// L·ω, m/s per unit of x2 and y2.
    pub velocity_m_per_s: f64,
    /// μ0·N0, newtons per unit of T.
    pub force_n: f64,
}

/// The three physical choices the nondimensional parameters leave free (plus
/// the lever arm, which only fixes the split of J/r²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Anchor {
    pub block_mass_kg: f64,
    pub k1_n_per_m: f64,
    pub normal_force_n: f64,
    pub lever_arm_m: f64,
}

impl RigFile {
    /// The same rig without its angle body: a block-only rig with the
    /// block's mass, k1, normal force, μ0 and belt speed, and no angle
    /// channel (for twins of the one-degree-of-freedom rig).
    pub fn block_only(&self) -> RigFile {
        let mut rig = self.clone();
        rig.rig.kind = RigFileKind::BlockOnly;
        for key in [
            &mut rig.rig.angle_inertia_kg_m2,
            &mut rig.rig.lever_arm_m,
            &mut rig.rig.k2_n_per_m,
            &mut rig.rig.k3_n_per_m,
            &mut rig.rig.c1_n_s_per_m,
            &mut rig.rig.c2_n_s_per_m,
        ] {
            *key = None;
        }
        rig.channels.angle = None;
        rig
    }

    /// Reads and validates a `rig.toml`.
    ///
    /// # Errors
    /// A [`RigError`] naming the file and the key (or line) at fault.
    pub fn read(path: &Path) -> Result<RigFile, RigError> {
        let text = std::fs::read_to_string(path).map_err(|source| RigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        if RigFileKind::declared(path, &text)?.is_driven() {
            return Err(RigError::Invalid {
                path: path.to_path_buf(),
                field: "rig.kind".into(),
                expected: "\"two-dof\" or \"block-only\": this command does not take a driven \
                           rig (kind = \"driven\" is read by emulate, ingest, identify, compare \
                           and run)"
                    .into(),
            });
        }
        let file: RigFile = toml::from_str(&text).map_err(|e| RigError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        file.physical(path)?;
        Ok(file)
    }

    /// The validated physical rig; `path` is only used in messages.
    ///
    /// # Errors
    /// [`RigError::Invalid`] naming the key at fault.
    pub fn physical(&self, path: &Path) -> Result<PhysicalRig, RigError> {
        let r = &self.rig;
        let check = RigCheck { path };
        let kind = r.kind.belt().ok_or_else(|| {
            check.bad(
                "kind",
                "\"two-dof\" or \"block-only\" (a driven rig is read as a DrivenRigFile)",
            )
        })?;
        check.positive("block_mass_kg", r.block_mass_kg)?;
        check.positive("k1_n_per_m", r.k1_n_per_m)?;
        check.positive("normal_force_n", r.normal_force_n)?;
        check.positive("mu0", r.mu0)?;
        if !r.belt_speed_m_per_s.is_finite() {
            return Err(check.bad("belt_speed_m_per_s", "a finite signed speed"));
        }
        let rig = match kind {
            RigKind::TwoDof => check.two_dof(r)?,
            RigKind::BlockOnly => check.block_only(r)?,
        };
        if rig.kind == RigKind::BlockOnly && self.channels.angle.is_some() {
            return Err(RigError::Invalid {
                path: path.to_path_buf(),
                field: "channels.angle".into(),
                expected: "no angle channel on a block-only rig".into(),
            });
        }
        rig.check_derived()
            .map_err(|(quantity, value, keys)| RigError::Derived {
                path: path.to_path_buf(),
                quantity,
                value,
                keys,
            })?;
        Ok(rig)
    }
}

/// The checks of a rig file's `[rig]` keys; `path` is only used in
/// messages.
struct RigCheck<'p> {
    path: &'p Path,
}

impl RigCheck<'_> {
    /// The key `rig.{field}` is not what is `expected`.
    fn bad(&self, field: &str, expected: &str) -> RigError {
        RigError::Invalid {
            path: self.path.to_path_buf(),
            field: format!("rig.{field}"),
            expected: expected.to_string(),
        }
    }

    /// `v`, a positive finite number.
    fn positive(&self, field: &str, v: f64) -> Result<f64, RigError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.bad(field, "a positive finite number"))
        }
    }

    /// `v`, a finite number ≥ 0 (0 when not given).
    fn non_negative(&self, field: &str, v: Option<f64>) -> Result<f64, RigError> {
        match v {
            None => Ok(0.0),
            Some(v) if v.is_finite() && v >= 0.0 => Ok(v),
            Some(_) => Err(self.bad(field, "a finite number ≥ 0")),
        }
    }

    /// The two-dof rig of `r`: the angle body's keys required.
    fn two_dof(&self, r: &RigSection) -> Result<PhysicalRig, RigError> {
        let need = |field: &str, v: Option<f64>| match v {
            Some(v) => self.positive(field, v),
            None => Err(self.bad(field, "a positive number (required for a two-dof rig)")),
        };
        Ok(PhysicalRig {
            kind: RigKind::TwoDof,
            block_mass_kg: r.block_mass_kg,
            angle_inertia_kg_m2: need("angle_inertia_kg_m2", r.angle_inertia_kg_m2)?,
            lever_arm_m: need("lever_arm_m", r.lever_arm_m)?,
            k1_n_per_m: r.k1_n_per_m,
            k2_n_per_m: need("k2_n_per_m", r.k2_n_per_m)?,
            k3_n_per_m: need("k3_n_per_m", r.k3_n_per_m)?,
            c1_n_s_per_m: self.non_negative("c1_n_s_per_m", r.c1_n_s_per_m)?,
            c2_n_s_per_m: self.non_negative("c2_n_s_per_m", r.c2_n_s_per_m)?,
            normal_force_n: r.normal_force_n,
            mu0: r.mu0,
            belt_speed_m_per_s: r.belt_speed_m_per_s,
        })
    }

    /// The block-only rig of `r`: none of the angle body's keys given.
    fn block_only(&self, r: &RigSection) -> Result<PhysicalRig, RigError> {
        for (field, v) in [
            ("angle_inertia_kg_m2", r.angle_inertia_kg_m2),
            ("lever_arm_m", r.lever_arm_m),
            ("k2_n_per_m", r.k2_n_per_m),
            ("k3_n_per_m", r.k3_n_per_m),
            ("c1_n_s_per_m", r.c1_n_s_per_m),
            ("c2_n_s_per_m", r.c2_n_s_per_m),
        ] {
            if v.is_some() {
                return Err(self.bad(
                    field,
                    "nothing: a block-only rig has no angle body, so this key does not apply",
                ));
            }
        }
        Ok(PhysicalRig {
            kind: RigKind::BlockOnly,
            block_mass_kg: r.block_mass_kg,
            angle_inertia_kg_m2: 0.0,
            lever_arm_m: 0.0,
            k1_n_per_m: r.k1_n_per_m,
            k2_n_per_m: 0.0,
            k3_n_per_m: 0.0,
            c1_n_s_per_m: 0.0,
            c2_n_s_per_m: 0.0,
            normal_force_n: r.normal_force_n,
            mu0: r.mu0,
            belt_speed_m_per_s: r.belt_speed_m_per_s,
        })
    }
}

impl PhysicalRig {
    /// Every scale finite and above zero, every nondimensional parameter
    /// finite: else the first that is not, its value and the rig keys it
    /// comes from.
    pub fn check_derived(&self) -> Result<(), (&'static str, f64, &'static str)> {
        let sc = self.scales();
        let length_keys = match self.kind {
            RigKind::TwoDof => "mu0, normal_force_n, k2_n_per_m",
            RigKind::BlockOnly => "mu0, normal_force_n, k1_n_per_m",
        };
        for (quantity, value, keys) in [
            (
                "angular frequency ω = √(k1/m)",
                sc.omega_rad_per_s,
                "k1_n_per_m, block_mass_kg",
            ),
            ("force scale μ0·N0", sc.force_n, "mu0, normal_force_n"),
            ("length scale", sc.length_m, length_keys),
            ("velocity scale", sc.velocity_m_per_s, length_keys),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err((quantity, value, keys));
            }
        }
        let p = self.params();
        let two_dof = "k1_n_per_m, k2_n_per_m, k3_n_per_m, mu0";
        for (quantity, value, keys) in [
            (
                "belt speed vb (nondimensional)",
                p.vb,
                "belt_speed_m_per_s and the velocity scale",
            ),
            ("α1 = k1/k2", p.alpha1, two_dof),
            (
                "α2 = ω²J/(k2 r²)",
                p.alpha2,
                "angle_inertia_kg_m2, lever_arm_m, k2_n_per_m, k1_n_per_m, block_mass_kg",
            ),
            ("β1 = (k1 + k2)/k2", p.beta1(), two_dof),
            ("β2 = μ0 k3/k2", p.beta2, two_dof),
            ("β3 = (k2 + k3)/k2", p.beta3, two_dof),
            ("η1 = c1 ω/k2", p.eta1, "c1_n_s_per_m, k2_n_per_m"),
            ("η2 = c2 ω μ0/k2", p.eta2, "c2_n_s_per_m, k2_n_per_m, mu0"),
            (
                "η12 = ω (c1 + c2)/k2",
                p.eta12,
                "c1_n_s_per_m, c2_n_s_per_m, k2_n_per_m",
            ),
        ] {
            if !value.is_finite() {
                return Err((quantity, value, keys));
            }
        }
        Ok(())
    }

    /// The nondimensionalising scales.
    pub fn scales(&self) -> Scales {
        let omega = (self.k1_n_per_m / self.block_mass_kg).sqrt();
        let force = self.mu0 * self.normal_force_n;
        let length = match self.kind {
            RigKind::TwoDof => force / self.k2_n_per_m,
            RigKind::BlockOnly => force / self.k1_n_per_m,
        };
        Scales {
            omega_rad_per_s: omega,
            time_s: 1.0 / omega,
            length_m: length,
            velocity_m_per_s: length * omega,
            force_n: force,
        }
    }

    /// The rig's nondimensional parameters. The law's own parameters
    /// (γ1, γ2, μd) are not properties of the rig and are left at zero.
    pub fn params(&self) -> Params {
        let sc = self.scales();
        let w = sc.omega_rad_per_s;
        let mut p = Params {
            alpha1: 1.0,
            alpha2: 0.0,
            beta1: None,
            beta2: 0.0,
            beta3: 0.0,
            eta1: 0.0,
            eta2: 0.0,
            eta12: 0.0,
            gamma1: 0.0,
            gamma2: 0.0,
            vb: self.belt_speed_m_per_s / sc.velocity_m_per_s,
            mu0: self.mu0,
            mud: 0.0,
        };
        if self.kind == RigKind::TwoDof {
            let (k1, k2, k3) = (self.k1_n_per_m, self.k2_n_per_m, self.k3_n_per_m);
            let (c1, c2) = (self.c1_n_s_per_m, self.c2_n_s_per_m);
            let r = self.lever_arm_m;
            p.alpha1 = k1 / k2;
            p.alpha2 = w * w * self.angle_inertia_kg_m2 / (k2 * r * r);
            p.beta1 = Some((k1 + k2) / k2);
            p.beta2 = self.mu0 * k3 / k2;
            p.beta3 = (k2 + k3) / k2;
            p.eta1 = c1 * w / k2;
            p.eta2 = c2 * w * self.mu0 / k2;
            p.eta12 = w * (c1 + c2) / k2;
        }
        p
    }

    /// The physical rig with nondimensional parameters `p`, given the
    /// physical choices the parameters leave free.
    ///
    /// # Errors
    /// [`super::ModelError::InvalidParameter`] when `p` is not realisable by
    /// a rig: β1 ≠ α1 + 1, β2 ≠ μ0·(β3 − 1), η2 ≠ μ0·(η12 − η1) or a
    /// negative stiffness, inertia or damper. The relative tolerance is 5e-3,
    /// since the paper prints three significant digits.
    pub fn from_params(
        p: &Params,
        kind: RigKind,
        anchor: Anchor,
    ) -> Result<PhysicalRig, super::ModelError> {
        let invalid = |name: &str, expected: String| super::ModelError::InvalidParameter {
            name: name.to_string(),
            expected,
        };
        let close = |a: f64, b: f64| (a - b).abs() <= 5e-3 * a.abs().max(b.abs()).max(1e-12);
        let m = anchor.block_mass_kg;
        let k1 = anchor.k1_n_per_m;
        let n0 = anchor.normal_force_n;
        for (name, v) in [
            ("block_mass_kg", m),
            ("k1_n_per_m", k1),
            ("normal_force_n", n0),
            ("mu0", p.mu0),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(name, "a positive finite number".into()));
            }
        }
        let w = (k1 / m).sqrt();
        let mut rig = PhysicalRig {
            kind,
            block_mass_kg: m,
            angle_inertia_kg_m2: 0.0,
            lever_arm_m: 0.0,
            k1_n_per_m: k1,
            k2_n_per_m: 0.0,
            k3_n_per_m: 0.0,
            c1_n_s_per_m: 0.0,
            c2_n_s_per_m: 0.0,
            normal_force_n: n0,
            mu0: p.mu0,
            belt_speed_m_per_s: 0.0,
        };
        if kind == RigKind::TwoDof {
            let r = anchor.lever_arm_m;
            if !(r.is_finite() && r > 0.0) {
                return Err(invalid("lever_arm_m", "a positive finite number".into()));
            }
            if !(p.alpha1 > 0.0 && p.alpha2 > 0.0) {
                return Err(invalid("alpha1", "α1 > 0 and α2 > 0".into()));
            }
            if !close(p.beta1(), p.alpha1 + 1.0) {
                return Err(invalid(
                    "beta1",
                    format!("α1 + 1 = {} for a physical rig", p.alpha1 + 1.0),
                ));
            }
            if !close(p.beta2, p.mu0 * (p.beta3 - 1.0)) {
                return Err(invalid(
                    "beta2",
                    format!(
                        "μ0·(β3 − 1) = {} for a physical rig",
                        p.mu0 * (p.beta3 - 1.0)
                    ),
                ));
            }
            let k2 = k1 / p.alpha1;
            let k3 = k2 * (p.beta3 - 1.0);
            let c1 = p.eta1 * k2 / w;
            let c2 = (p.eta12 - p.eta1) * k2 / w;
            if k3.is_nan() || k3 <= 0.0 {
                return Err(invalid("beta3", "β3 > 1 (k3 > 0)".into()));
            }
            if c1 < 0.0 || c2 < 0.0 {
                return Err(invalid("eta12", "η12 ≥ η1 ≥ 0 (c1, c2 ≥ 0)".into()));
            }
            if !close(p.eta2, p.mu0 * (p.eta12 - p.eta1)) && (p.eta2 != 0.0 || c2 != 0.0) {
                return Err(invalid(
                    "eta2",
                    format!(
                        "μ0·(η12 − η1) = {} for a physical rig",
                        p.mu0 * (p.eta12 - p.eta1)
                    ),
                ));
            }
            rig.lever_arm_m = r;
            rig.k2_n_per_m = k2;
            rig.k3_n_per_m = k3;
            rig.c1_n_s_per_m = c1;
            rig.c2_n_s_per_m = c2;
            rig.angle_inertia_kg_m2 = p.alpha2 * k2 * r * r / (w * w);
        }
        rig.belt_speed_m_per_s = p.vb * rig.scales().velocity_m_per_s;
        Ok(rig)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SEED_RIG: &str = r#"
[rig]
kind = "two-dof"
block_mass_kg = 0.40
angle_inertia_kg_m2 = 3.85e-4
lever_arm_m = 0.05
k1_n_per_m = 374.0
k2_n_per_m = 200.0
k3_n_per_m = 294.0
c1_n_s_per_m = 0.0
c2_n_s_per_m = 0.0
normal_force_n = 3.3
mu0 = 1.1
belt_speed_m_per_s = 0.033

[channels.displacement]
column = "Laser"
volts_per_unit = 200.0
offset_volts = 5.0
range_volts = [0.0, 10.0]
[channels.angle]
column = "Hall"
volts_per_unit = 20.0
offset_volts = 2.5

[conditioning]
despike = { kind = "hampel", window = 21, threshold = 4.0 }
filter = { kind = "elliptic", order = 6, ripple_db = 0.1, attenuation_db = 60.0, cutoff_hz = 40.0 }
differentiator = { kind = "central" }
"#;

    fn parse(text: &str) -> Result<RigFile, String> {
        let f: RigFile = toml::from_str(text).map_err(|e| e.to_string())?;
        f.physical(Path::new("rig.toml"))
            .map_err(|e| e.to_string())?;
        Ok(f)
    }

    #[test]
    fn the_kind_is_read_once_and_a_missing_or_unknown_one_is_named() {
        let path = Path::new("r.toml");
        for kind in RigFileKind::ALL {
            let text = format!("[rig]\nkind = \"{kind}\"\n");
            assert_eq!(RigFileKind::declared(path, &text).unwrap(), kind);
            // The belt kinds are the simulator's; the driven kind and the
            // tribometer have none.
            assert_eq!(
                kind.belt().map(RigFileKind::from),
                (!kind.is_driven() && !kind.is_tribometer()).then_some(kind)
            );
        }
        for (text, found) in [
            ("[rig]\nk1_n_per_m = 1.0\n", "not nothing"),
            ("[rig]\nkind = \"pin-on-disc\"\n", "not \"pin-on-disc\""),
            ("[rig]\nkind = 3\n", "not 3"),
        ] {
            let e = RigFileKind::declared(path, text).unwrap_err().to_string();
            assert!(
                e.contains("rig.kind") && e.contains("\"block-only\"") && e.contains(found),
                "{e}"
            );
        }
        // A driven rig file is not read as a belt rig, nor a belt rig as a
        // driven one, whoever built it.
        let mut belt = parse(SEED_RIG).unwrap();
        belt.rig.kind = RigFileKind::Driven;
        let e = belt.physical(path).unwrap_err().to_string();
        assert!(e.contains("rig.kind"), "{e}");
    }

    #[test]
    fn architecture_example_is_the_fig19_parameter_set() {
        // ARCHITECTURE.md's example rig; its nondimensional parameters are
        // the seed's Fig. 19 set (α1 1.87, α2 0.72, β1 2.87, β2 1.62,
        // β3 2.47, vb 0.06) to the printed precision.
        let f = parse(SEED_RIG).unwrap();
        let p = f.physical(Path::new("rig.toml")).unwrap().params();
        let fig19 = crate::model::paper::params(crate::model::paper::FIG19);
        for name in ["alpha1", "alpha2", "beta1", "beta2", "beta3"] {
            let (got, want) = (p.get(name).unwrap(), fig19.get(name).unwrap());
            assert!((got - want).abs() < 5e-3, "{name}: {got} vs {want}");
        }
        // The example's belt speed 0.033 m/s has two digits: 0.0595.
        assert!((p.vb - fig19.vb).abs() < 1e-3);
        assert_eq!(p.eta12, 0.0);
    }

    #[test]
    fn conversions_round_trip() {
        let rig = parse(SEED_RIG)
            .unwrap()
            .physical(Path::new("rig.toml"))
            .unwrap();
        let mut with_damping = rig;
        with_damping.c1_n_s_per_m = 0.3;
        with_damping.c2_n_s_per_m = 0.7;
        for r in [rig, with_damping] {
            let p = r.params();
            let anchor = Anchor {
                block_mass_kg: r.block_mass_kg,
                k1_n_per_m: r.k1_n_per_m,
                normal_force_n: r.normal_force_n,
                lever_arm_m: r.lever_arm_m,
            };
            let back = PhysicalRig::from_params(&p, RigKind::TwoDof, anchor).unwrap();
            for (a, b) in [
                (back.k2_n_per_m, r.k2_n_per_m),
                (back.k3_n_per_m, r.k3_n_per_m),
                (back.angle_inertia_kg_m2, r.angle_inertia_kg_m2),
                (back.c1_n_s_per_m, r.c1_n_s_per_m),
                (back.c2_n_s_per_m, r.c2_n_s_per_m),
                (back.belt_speed_m_per_s, r.belt_speed_m_per_s),
            ] {
                assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} vs {b}");
            }
        }
    }

    #[test]
    fn scales_follow_model_md() {
        let rig = parse(SEED_RIG)
            .unwrap()
            .physical(Path::new("rig.toml"))
            .unwrap();
        let s = rig.scales();
        // ω = √(374/0.4), L = 1.1·3.3/200, force 1.1·3.3.
        assert!((s.omega_rad_per_s - (935.0f64).sqrt()).abs() < 1e-12);
        assert!((s.length_m - 0.01815).abs() < 1e-15);
        assert!((s.force_n - 3.63).abs() < 1e-14);
        assert!((s.velocity_m_per_s - 0.01815 * 935f64.sqrt()).abs() < 1e-14);
    }

    #[test]
    fn unknown_and_misplaced_keys_are_rejected() {
        let typo = SEED_RIG.replace("k3_n_per_m", "k3_n_per_mm");
        let e = parse(&typo).unwrap_err();
        assert!(e.contains("k3_n_per_mm"), "{e}");
        let block = r#"
[rig]
kind = "block-only"
block_mass_kg = 0.0307
k1_n_per_m = 168.0
k2_n_per_m = 10.0
normal_force_n = 0.301
mu0 = 0.4
belt_speed_m_per_s = -4.2e-5
"#;
        let e = parse(block).unwrap_err();
        assert!(e.contains("rig.k2_n_per_m"), "{e}");
        let neg = SEED_RIG.replace("block_mass_kg = 0.40", "block_mass_kg = -0.40");
        assert!(parse(&neg).unwrap_err().contains("rig.block_mass_kg"));
        let missing = SEED_RIG.replace("k2_n_per_m = 200.0\n", "");
        assert!(parse(&missing).unwrap_err().contains("rig.k2_n_per_m"));
    }

    #[test]
    fn unrealisable_parameters_are_refused() {
        let mut p = crate::model::paper::params(crate::model::paper::FIG19);
        let anchor = Anchor {
            block_mass_kg: 0.4,
            k1_n_per_m: 374.0,
            normal_force_n: 3.3,
            lever_arm_m: 0.05,
        };
        assert!(PhysicalRig::from_params(&p, RigKind::TwoDof, anchor).is_ok());
        p.beta2 = 2.0;
        let e = PhysicalRig::from_params(&p, RigKind::TwoDof, anchor).unwrap_err();
        assert!(e.to_string().contains("beta2"), "{e}");
    }
}
