//! The friction-pair model of `MODEL.md`: nondimensional parameters by name,
//! conventions, contact, rig kinds, friction laws, and the equations of
//! motion per phase.
//!
//! Default ("derived") equations, nondimensional (MODEL.md):
//!
//! ```text
//! ẋ1 = x2
//! α1·ẋ2 = −β1·x1 − y1 − η1·(x2 + y2) + T
//! ẏ1 = y2
//! α2·ẏ2 = −β3·y1 − x1 − η12·y2 − η1·x2
//! N = 1 − β2·y1 − η2·y2,   v_rel = vb − x2
//! slip: T = sgn(v_rel)·N·μ(|v_rel|)     stick: |T| ≤ N
//! ```
//!
//! The printed convention (seed Eq. 1–2) replaces the block's coupling by
//! `−α1·x1 + y1` and the static limit by μ0·N. The block-only rig is
//! `ẋ2 = −x1 + T` with N = 1.

pub mod driven_rig;
pub mod dynamic;
pub mod form;
pub mod laws;
pub mod paper;
pub mod rig;
mod rig_templates;
pub mod rsf;
pub mod tribometer_rig;

use std::fmt;
use std::str::FromStr;

use serde::Serialize;

pub use form::Form;
pub use laws::{
    Asymmetric, Branch, Coulomb, Direction, FrictionLaw, Kinetic, Law, Mu1, Mu2, StickBand,
};

/// The phase of motion: of the simulated rig, and of each sample of a
/// recording as segmentation reads it (a recording is never `Open`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Phase {
    /// Slip with v_rel > 0 (the belt faster than the block): branch T+.
    #[serde(rename = "slip+")]
    SlipPositive,
    /// Slip with v_rel < 0: branch T−.
    #[serde(rename = "slip-")]
    SlipNegative,
    #[serde(rename = "stick")]
    Stick,
    /// The contact is open (N ≤ 0 under the unilateral reading).
    #[serde(rename = "open")]
    Open,
}

impl Phase {
    /// `slip+`, `slip-`, `stick` or `open`.
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::SlipPositive => "slip+",
            Phase::SlipNegative => "slip-",
            Phase::Stick => "stick",
            Phase::Open => "open",
        }
    }

    /// The phase named by [`Phase::as_str`].
    pub fn parse(s: &str) -> Option<Phase> {
        match s {
            "slip+" => Some(Phase::SlipPositive),
            "slip-" => Some(Phase::SlipNegative),
            "stick" => Some(Phase::Stick),
            "open" => Some(Phase::Open),
            _ => None,
        }
    }

    /// The direction of a slipping phase; `None` for stick and open
    /// contact.
    pub fn direction(self) -> Option<Direction> {
        match self {
            Phase::SlipPositive => Some(Direction::Positive),
            Phase::SlipNegative => Some(Direction::Negative),
            Phase::Stick | Phase::Open => None,
        }
    }

    /// The phase of a sample with relative velocity `v_rel` when |v_rel| up
    /// to `threshold` counts as sticking.
    pub fn of(v_rel: f64, threshold: f64) -> Phase {
        if v_rel.abs() <= threshold {
            Phase::Stick
        } else if v_rel > 0.0 {
            Phase::SlipPositive
        } else {
            Phase::SlipNegative
        }
    }
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Errors in model parameters and options.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ModelError {
    #[error("parameter `{name}`: expected {expected}")]
    InvalidParameter { name: String, expected: String },
    #[error("unknown parameter `{name}`; known parameters: {known}")]
    UnknownParameter { name: String, known: String },
    #[error("`{option}`: unknown value `{value}`; expected one of {expected}")]
    UnknownOption {
        option: &'static str,
        value: String,
        expected: &'static str,
    },
    #[error("`friction-branch form`: unknown value `{value}`; expected one of {expected}")]
    UnknownForm { value: String, expected: String },
}

fn invalid(name: &str, expected: &str) -> ModelError {
    ModelError::InvalidParameter {
        name: name.to_string(),
        expected: expected.to_string(),
    }
}

/// The names of the nondimensional parameters, in the paper's order.
pub const PARAM_NAMES: [&str; 13] = [
    "alpha1", "alpha2", "beta1", "beta2", "beta3", "eta1", "eta2", "eta12", "gamma1", "gamma2",
    "vb", "mu0", "mud",
];

/// Nondimensional parameters (MODEL.md). `beta1 = None` means α1 + 1.
///
/// The defaults are the seed's Fig. 6 caption (1-periodic stick-slip, μ1),
/// with μd = 0.3 for μ2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Params {
    pub alpha1: f64,
    pub alpha2: f64,
    pub beta1: Option<f64>,
    pub beta2: f64,
    pub beta3: f64,
    pub eta1: f64,
    pub eta2: f64,
    pub eta12: f64,
    pub gamma1: f64,
    pub gamma2: f64,
    pub vb: f64,
    pub mu0: f64,
    pub mud: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            alpha1: 2.4,
            alpha2: 0.927,
            beta1: None,
            beta2: 2.304,
            beta3: 2.8,
            eta1: 0.0,
            eta2: 0.0,
            eta12: 0.0,
            gamma1: 0.289,
            gamma2: 0.999,
            vb: 0.55,
            mu0: 1.28,
            mud: 0.3,
        }
    }
}

impl Params {
    /// β1, defaulting to α1 + 1.
    pub fn beta1(&self) -> f64 {
        self.beta1.unwrap_or(self.alpha1 + 1.0)
    }

    /// Sets a parameter by its name.
    ///
    /// # Errors
    /// [`ModelError::UnknownParameter`] for a name not in [`PARAM_NAMES`].
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ModelError> {
        let slot = match name {
            "alpha1" => &mut self.alpha1,
            "alpha2" => &mut self.alpha2,
            "beta1" => {
                self.beta1 = Some(value);
                return Ok(());
            }
            "beta2" => &mut self.beta2,
            "beta3" => &mut self.beta3,
            "eta1" => &mut self.eta1,
            "eta2" => &mut self.eta2,
            "eta12" => &mut self.eta12,
            "gamma1" => &mut self.gamma1,
            "gamma2" => &mut self.gamma2,
            "vb" => &mut self.vb,
            "mu0" => &mut self.mu0,
            "mud" => &mut self.mud,
            _ => {
                return Err(ModelError::UnknownParameter {
                    name: name.to_string(),
                    known: PARAM_NAMES.join(", "),
                })
            }
        };
        *slot = value;
        Ok(())
    }

    /// A parameter by its name (`beta1` resolved).
    pub fn get(&self, name: &str) -> Option<f64> {
        Some(match name {
            "alpha1" => self.alpha1,
            "alpha2" => self.alpha2,
            "beta1" => self.beta1(),
            "beta2" => self.beta2,
            "beta3" => self.beta3,
            "eta1" => self.eta1,
            "eta2" => self.eta2,
            "eta12" => self.eta12,
            "gamma1" => self.gamma1,
            "gamma2" => self.gamma2,
            "vb" => self.vb,
            "mu0" => self.mu0,
            "mud" => self.mud,
            _ => return None,
        })
    }

    /// All parameters as (name, value) pairs, `beta1` resolved.
    pub fn named(&self) -> Vec<(&'static str, f64)> {
        PARAM_NAMES
            .iter()
            .map(|&n| (n, self.get(n).expect("every listed name resolves")))
            .collect()
    }
}

macro_rules! option_enum {
    ($(#[$m:meta])* $name:ident, $option:literal, { $($(#[$vm:meta])* $variant:ident => $text:literal),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, clap::ValueEnum)]
        pub enum $name { #[default] $($(#[$vm])* #[serde(rename = $text)] #[value(name = $text)] $variant),+ }

        impl $name {
            /// The spelling used by the CLI and the files.
            pub fn as_str(self) -> &'static str {
                match self { $($name::$variant => $text),+ }
            }
        }

        impl FromStr for $name {
            type Err = ModelError;
            fn from_str(s: &str) -> Result<Self, ModelError> {
                match s {
                    $($text => Ok($name::$variant),)+
                    _ => Err(ModelError::UnknownOption {
                        option: $option,
                        value: s.to_string(),
                        expected: concat!($($text, " "),+),
                    }),
                }
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.as_str())
            }
        }
    };
}

option_enum!(
    /// Which form of the equations of motion (MODEL.md).
    Conventions, "conventions", {
        /// Newton's laws for the rig of Fig. 1 (default).
        Derived => "derived",
        /// Eq. (1)–(2) as printed.
        Printed => "printed",
    }
);

option_enum!(
    /// What happens when the normal force reaches zero.
    Contact, "contact", {
        /// The contact opens; no friction while N ≤ 0 (default).
        Unilateral => "unilateral",
        /// N may go negative (the paper's literal model).
        Bilateral => "bilateral",
    }
);

option_enum!(
    /// The rig: the 2-DOF friction pair or a plain spring–block–belt.
    RigKind, "rig kind", {
        TwoDof => "two-dof",
        BlockOnly => "block-only",
    }
);

impl RigKind {
    /// Whether the rig has the angle body (a second degree of freedom and
    /// an angle channel).
    pub fn has_angle_body(self) -> bool {
        match self {
            RigKind::TwoDof => true,
            RigKind::BlockOnly => false,
        }
    }

    /// The nondimensional parameters that enter its equations.
    pub fn param_names(self) -> &'static [&'static str] {
        match self {
            RigKind::TwoDof => &[
                "alpha1", "alpha2", "beta1", "beta2", "beta3", "eta1", "eta2", "eta12", "vb", "mu0",
            ],
            RigKind::BlockOnly => &["vb", "mu0"],
        }
    }
}

option_enum!(
    /// The friction laws selectable by name.
    LawKind, "law", {
        /// μ1 of Eq. 3.
        Mu1 => "mu1",
        /// μ2 of Eq. 4.
        Mu2 => "mu2",
        /// Constant kinetic coefficient μd/μ0.
        Coulomb => "coulomb",
    }
);

/// The coefficients of the equations of motion in one common form:
///
/// ```text
/// ẍ1 = (−ax·x1 − ay·y1 − η1·(x2 + y2) + T) / α1
/// ÿ1 = (−β3·y1 − x1 − η12·y2 − η1·x2) / α2        (two-dof only)
/// N  = 1 − β2·y1 − η2·y2
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients {
    pub inv_alpha1: f64,
    pub inv_alpha2: f64,
    pub ax: f64,
    pub ay: f64,
    pub eta1: f64,
    pub eta12: f64,
    pub beta3: f64,
    pub beta2: f64,
    pub eta2: f64,
    pub vb: f64,
    /// False for the block-only rig: the angle body's equation is absent.
    pub angle_body: bool,
}

/// A complete, validated model: parameters, options and law.
#[derive(Debug, Clone)]
pub struct Model {
    pub params: Params,
    pub rig: RigKind,
    pub conventions: Conventions,
    pub contact: Contact,
    pub law: Law,
    pub coef: Coefficients,
}

impl Model {
    /// Builds a model with one of the named laws.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming the first parameter out of range.
    pub fn new(
        params: Params,
        law: LawKind,
        rig: RigKind,
        conventions: Conventions,
        contact: Contact,
    ) -> Result<Model, ModelError> {
        let static_factor = match (rig, conventions) {
            (RigKind::TwoDof, Conventions::Printed) => params.mu0,
            _ => 1.0,
        };
        validate_common(&params, rig)?;
        let law: Law = match law {
            LawKind::Mu1 => {
                check(params.gamma1, "gamma1", |g| g >= 0.0, "γ1 ≥ 0")?;
                Law::Mu1(Mu1 {
                    gamma1: params.gamma1,
                    static_factor,
                })
            }
            LawKind::Mu2 => {
                check(params.gamma2, "gamma2", |g| g >= 0.0, "γ2 ≥ 0")?;
                check(params.mud, "mud", |m| m >= 0.0, "μd ≥ 0")?;
                check(
                    params.mud,
                    "mud",
                    |m| m < params.mu0,
                    "μd < μ0 (μ2 divides by μ0 − μd)",
                )?;
                Law::Mu2(Mu2 {
                    gamma2: params.gamma2,
                    mu0: params.mu0,
                    mud: params.mud,
                    static_factor,
                })
            }
            LawKind::Coulomb => {
                check(params.mud, "mud", |m| m >= 0.0, "μd ≥ 0")?;
                check(params.mud, "mud", |m| m <= params.mu0, "μd ≤ μ0")?;
                Law::Coulomb(Coulomb {
                    mu0: params.mu0,
                    mud: params.mud,
                    static_factor,
                })
            }
        };
        Ok(Self::assemble(params, law, rig, conventions, contact))
    }

    /// Builds a model with any law (for example a fitted [`Asymmetric`] one,
    /// already in nondimensional units).
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] for bad rig parameters or an empty
    /// stick band.
    pub fn with_law(
        params: Params,
        law: impl Into<Law>,
        rig: RigKind,
        conventions: Conventions,
        contact: Contact,
    ) -> Result<Model, ModelError> {
        validate_common(&params, rig)?;
        let law = law.into();
        let band = law.stick_band(1.0);
        if band.lower.is_nan() || band.upper.is_nan() || band.lower > band.upper {
            return Err(invalid(
                "law.stick_band",
                "a lower static limit below the upper one",
            ));
        }
        Ok(Self::assemble(params, law, rig, conventions, contact))
    }

    fn assemble(
        params: Params,
        law: Law,
        rig: RigKind,
        conventions: Conventions,
        contact: Contact,
    ) -> Model {
        let coef = match rig {
            RigKind::BlockOnly => Coefficients {
                inv_alpha1: 1.0,
                inv_alpha2: 0.0,
                ax: 1.0,
                ay: 0.0,
                eta1: 0.0,
                eta12: 0.0,
                beta3: 0.0,
                beta2: 0.0,
                eta2: 0.0,
                vb: params.vb,
                angle_body: false,
            },
            RigKind::TwoDof => {
                let (ax, ay) = match conventions {
                    Conventions::Derived => (params.beta1(), 1.0),
                    Conventions::Printed => (params.alpha1, -1.0),
                };
                Coefficients {
                    inv_alpha1: 1.0 / params.alpha1,
                    inv_alpha2: 1.0 / params.alpha2,
                    ax,
                    ay,
                    eta1: params.eta1,
                    eta12: params.eta12,
                    beta3: params.beta3,
                    beta2: params.beta2,
                    eta2: params.eta2,
                    vb: params.vb,
                    angle_body: true,
                }
            }
        };
        Model {
            params,
            rig,
            conventions,
            contact,
            law,
            coef,
        }
    }

    /// Number of state components: 4 (x1, x2, y1, y2) or 2 (x1, x2).
    pub fn dim(&self) -> usize {
        if self.coef.angle_body {
            4
        } else {
            2
        }
    }

    /// The normal force N = 1 − β2·y1 − η2·y2.
    #[inline]
    pub fn normal(&self, s: &[f64]) -> f64 {
        1.0 - self.coef.beta2 * s[2] - self.coef.eta2 * s[3]
    }

    /// The friction force that keeps ẋ2 = 0 at the state `s`, with the
    /// block moving with the belt (x2 = vb).
    #[inline]
    pub fn required_force(&self, s: &[f64]) -> f64 {
        let c = &self.coef;
        c.ax * s[0] + c.ay * s[2] + c.eta1 * (c.vb + s[3])
    }

    /// v_rel = vb − x2.
    #[inline]
    pub fn relative_velocity(&self, s: &[f64]) -> f64 {
        self.coef.vb - s[1]
    }

    /// ẍ1 under friction force `t`.
    #[inline]
    pub fn block_acceleration(&self, s: &[f64], t: f64) -> f64 {
        let c = &self.coef;
        (-c.ax * s[0] - c.ay * s[2] - c.eta1 * (s[1] + s[3]) + t) * c.inv_alpha1
    }

    /// ÿ1 with the block at velocity `x2`.
    #[inline]
    pub fn angle_acceleration(&self, s: &[f64], x2: f64) -> f64 {
        let c = &self.coef;
        if c.angle_body {
            (-c.beta3 * s[2] - s[0] - c.eta12 * s[3] - c.eta1 * x2) * c.inv_alpha2
        } else {
            0.0
        }
    }

    /// Whether the contact is open at normal force `n`.
    #[inline]
    pub fn contact_open(&self, n: f64) -> bool {
        self.contact == Contact::Unilateral && n <= 0.0
    }
}

fn check(
    value: f64,
    name: &str,
    ok: impl Fn(f64) -> bool,
    expected: &str,
) -> Result<(), ModelError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(invalid(name, expected))
    }
}

fn validate_common(p: &Params, rig: RigKind) -> Result<(), ModelError> {
    for (name, v) in [
        ("alpha1", p.alpha1),
        ("alpha2", p.alpha2),
        ("beta2", p.beta2),
        ("beta3", p.beta3),
        ("eta1", p.eta1),
        ("eta2", p.eta2),
        ("eta12", p.eta12),
        ("gamma1", p.gamma1),
        ("gamma2", p.gamma2),
        ("vb", p.vb),
        ("mu0", p.mu0),
        ("mud", p.mud),
    ] {
        if !v.is_finite() {
            return Err(invalid(name, "a finite number"));
        }
    }
    if let Some(b) = p.beta1 {
        check(b, "beta1", |b| b > 0.0, "β1 > 0")?;
    }
    check(p.mu0, "mu0", |m| m > 0.0, "μ0 > 0")?;
    if rig == RigKind::TwoDof {
        check(p.alpha1, "alpha1", |a| a > 0.0, "α1 > 0")?;
        check(p.alpha2, "alpha2", |a| a > 0.0, "α2 > 0")?;
        check(p.eta1, "eta1", |e| e >= 0.0, "η1 ≥ 0 (a damper)")?;
        check(p.eta2, "eta2", |e| e >= 0.0, "η2 ≥ 0 (a damper)")?;
        check(p.eta12, "eta12", |e| e >= 0.0, "η12 ≥ 0 (a damper)")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn build(p: Params, law: LawKind) -> Result<Model, ModelError> {
        Model::new(
            p,
            law,
            RigKind::TwoDof,
            Conventions::Derived,
            Contact::Unilateral,
        )
    }

    #[test]
    fn invalid_parameters_are_named() {
        let p = Params {
            alpha1: 0.0,
            ..Params::default()
        };
        let e = build(p, LawKind::Mu1).unwrap_err();
        assert!(matches!(&e, ModelError::InvalidParameter { name, .. } if name == "alpha1"));

        let p = Params {
            mud: 1.5,
            mu0: 1.2,
            ..Params::default()
        };
        let e = build(p, LawKind::Mu2).unwrap_err();
        assert!(matches!(&e, ModelError::InvalidParameter { name, .. } if name == "mud"));
        assert!(e.to_string().contains("μd < μ0"), "{e}");

        let p = Params {
            beta2: f64::NAN,
            ..Params::default()
        };
        let e = build(p, LawKind::Mu1).unwrap_err();
        assert!(matches!(&e, ModelError::InvalidParameter { name, .. } if name == "beta2"));

        let p = Params {
            gamma1: -0.1,
            ..Params::default()
        };
        assert!(build(p, LawKind::Mu1).is_err());
        // μ2 does not use γ1, so a negative γ1 is no reason to refuse it.
        assert!(build(p, LawKind::Mu2).is_ok());

        let mut p = Params::default();
        assert!(matches!(
            p.set("alpha3", 1.0),
            Err(ModelError::UnknownParameter { .. })
        ));
        assert!("mu3".parse::<LawKind>().is_err());
    }

    #[test]
    fn beta1_defaults_to_alpha1_plus_one() {
        let mut p = Params {
            alpha1: 1.87,
            ..Params::default()
        };
        assert!((p.beta1() - 2.87).abs() < 1e-15);
        p.set("beta1", 3.0).unwrap();
        assert_eq!(p.get("beta1"), Some(3.0));
    }

    #[test]
    fn conventions_differ_in_coupling_and_static_limit() {
        let p = Params::default();
        let d = build(p, LawKind::Mu1).unwrap();
        let pr = Model::new(
            p,
            LawKind::Mu1,
            RigKind::TwoDof,
            Conventions::Printed,
            Contact::Unilateral,
        )
        .unwrap();
        let s = [0.3, 0.0, 0.1, 0.0];
        // derived: T_req = β1·x1 + y1; printed: α1·x1 − y1.
        assert!((d.required_force(&s) - (3.4 * 0.3 + 0.1)).abs() < 1e-15);
        assert!((pr.required_force(&s) - (2.4 * 0.3 - 0.1)).abs() < 1e-15);
        assert_eq!(d.law.stick_band(0.5).upper, 0.5);
        assert!((pr.law.stick_band(0.5).upper - 1.28 * 0.5).abs() < 1e-15);
    }
}
