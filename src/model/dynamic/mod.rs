//! Friction laws with an internal state, each defined once: Dahl, LuGre and
//! the generalized Maxwell-slip model.
//!
//! A dynamic law is a presliding part (its [`DynamicDef`]: the bristle or
//! element stiffnesses, damping, shape) on top of a static curve, the
//! steady sliding force s(v) in each direction given by two branches of
//! the branch forms ([`crate::model::form`]), as the memoryless laws are.
//! Its force follows a motion x(t) through its state: the bristle
//! deflection z (LuGre), the force itself (Dahl) or each element's force
//! (GMS). Over each interval of a sampled motion the speed is constant (the
//! motion is piecewise linear between samples), and over such an interval
//! each law here has a closed-form solution, used by
//! [`DynamicLaw::force_along`]: an exponential relaxation (LuGre, Dahl with
//! α = 1, a slipping element), a power law (Dahl with α ≠ 1), a ramp up to
//! a slip force (a sticking element). The update is therefore exact for
//! the piecewise-linear motion and stable at any stiffness: a bristle time
//! constant of a microsecond needs no smaller step.
//!
//! Sign convention: the friction force F is positive when it resists a
//! positive motion (v > 0), as the branches' T+ is; the positive branch
//! gives s(v) for v > 0 and the negative branch (negative values) for
//! v < 0.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::{Branch, ModelError};

pub mod dahl;
pub mod gms;
pub mod lugre;

#[cfg(test)]
mod tests;

/// The built-in dynamic laws, simplest first (the order in which `auto`
/// prefers them when their held-out errors are within one standard error).
pub const BUILT_IN: [Dynamic; 3] = [dahl::LAW, lugre::LAW, gms::LAW];

/// The most elements a generalized Maxwell-slip law may have.
pub const MAX_ELEMENTS: usize = 8;

/// What a parameter of a dynamic law is: its unit, its domain and how a fit
/// moves it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A presliding stiffness, N/m (> 0; spans decades: a log coordinate).
    Stiffness,
    /// A damping of the bristles, N·s/m (≥ 0).
    Damping,
    /// A viscous coefficient acting at once on the speed, N·s/m (≥ 0).
    Viscous,
    /// A dimensionless shape exponent (> 0).
    Exponent,
    /// A rate of the elements' slip, N/s (> 0).
    Rate,
}

impl Kind {
    /// The unit in a fit of forces (`force`) or of the coefficient F/N.
    pub fn unit(self, force: bool) -> &'static str {
        match (self, force) {
            (Kind::Stiffness, true) => "N/m",
            (Kind::Stiffness, false) => "1/m",
            (Kind::Damping | Kind::Viscous, true) => "N·s/m",
            (Kind::Damping | Kind::Viscous, false) => "s/m",
            (Kind::Exponent, _) => "",
            (Kind::Rate, true) => "N/s",
            (Kind::Rate, false) => "1/s",
        }
    }

    /// Whether the value must be positive (otherwise non-negative).
    pub fn positive(self) -> bool {
        matches!(self, Kind::Stiffness | Kind::Exponent | Kind::Rate)
    }

    /// Whether it scales with the force unit (a coefficient fit divides it
    /// by the normal force).
    pub fn is_force_like(self) -> bool {
        !matches!(self, Kind::Exponent)
    }
}

/// A parameter of a dynamic law's presliding part.
#[derive(Debug, Clone, PartialEq)]
pub struct DynParam {
    pub name: String,
    pub kind: Kind,
    pub meaning: String,
    /// The value it is fixed at unless the user frees it (`None`: fitted).
    pub fixed_at: Option<f64>,
}

impl DynParam {
    fn fitted(name: &str, kind: Kind, meaning: &str) -> DynParam {
        DynParam {
            name: name.to_string(),
            kind,
            meaning: meaning.to_string(),
            fixed_at: None,
        }
    }

    fn fixed(name: &str, kind: Kind, at: f64, meaning: &str) -> DynParam {
        DynParam {
            fixed_at: Some(at),
            ..DynParam::fitted(name, kind, meaning)
        }
    }
}

/// A dynamic friction law's presliding part. `p` holds its parameters in
/// the order of [`DynamicDef::params`]; `state` its [`DynamicDef::states`]
/// numbers.
pub trait DynamicDef: Send + Sync + 'static {
    /// The name the CLI and model files use (kebab-case).
    fn name(&self) -> &'static str;
    /// The equations, in the parameters' names.
    fn formula(&self) -> &'static str;
    /// Where the law comes from and what it holds, for `docs/laws.md`.
    fn about(&self) -> &'static str;
    /// Whether the law is built of elements (GMS) whose number the user or
    /// a selection chooses; others take exactly one.
    fn has_elements(&self) -> bool {
        false
    }
    /// The parameters of a law of `elements` elements.
    fn params(&self, elements: usize) -> Vec<DynParam>;
    /// The number of state variables.
    fn states(&self, elements: usize) -> usize;
    /// The names of the state variables as a trajectory's columns.
    fn state_names(&self, elements: usize) -> Vec<String>;
    /// Sets `state` to a contact at rest carrying the force `force` (within
    /// the static level `s` > 0), and returns the force the law gives there.
    fn start(&self, p: &[f64], s: f64, force: f64, state: &mut [f64]) -> f64;
    /// Advances `state` over `dt` at the constant speed `v` with the static
    /// level `s` = |s(v)| > 0 in the direction of `v`, and returns the
    /// friction force at the end of the interval.
    fn step(&self, p: &[f64], s: f64, v: f64, dt: f64, state: &mut [f64]) -> f64;
    /// The law as a smooth ODE in time of its one state z, at the speed
    /// `v` with the static level `g` = |s(v)| > 0 and its slope `dg` =
    /// dg/dv: the state's rate and the force with their derivatives, for
    /// rigs integrated implicitly. `None` (the default) for a law with
    /// corners (element switches, |u|^α), simulated along a measured
    /// motion only.
    fn rates(&self, _p: &[f64], _g: f64, _dg: f64, _v: f64, _z: f64) -> Option<Rates> {
        None
    }
    /// Starting values of the parameters from the presliding stiffness
    /// `k` (N/m: the initial slope of the force against the displacement
    /// after a reversal) and the static level `s`.
    fn start_values(&self, elements: usize, k: f64, s: f64) -> Vec<f64>;
}

/// A smooth law's state rate dz/dt and force F at (v, z), with their
/// partial derivatives ([`DynamicDef::rates`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rates {
    pub rate: f64,
    pub force: f64,
    pub rate_dv: f64,
    pub rate_dz: f64,
    pub force_dv: f64,
    pub force_dz: f64,
}

/// A dynamic law: a handle on its [`DynamicDef`], compared by name.
#[derive(Clone, Copy)]
pub struct Dynamic(&'static dyn DynamicDef);

impl Dynamic {
    /// The law of a definition.
    pub const fn of(def: &'static dyn DynamicDef) -> Dynamic {
        Dynamic(def)
    }

    /// The definition.
    pub fn def(self) -> &'static dyn DynamicDef {
        self.0
    }

    pub fn name(self) -> &'static str {
        self.0.name()
    }

    /// The number of elements a law of this kind has by default.
    pub fn default_elements(self) -> usize {
        if self.0.has_elements() {
            3
        } else {
            1
        }
    }

    /// The element counts this law may have.
    pub fn element_counts(self) -> std::ops::RangeInclusive<usize> {
        if self.0.has_elements() {
            1..=MAX_ELEMENTS
        } else {
            1..=1
        }
    }

    /// Checks a number of elements.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming `elements`.
    pub fn check_elements(self, elements: usize) -> Result<(), ModelError> {
        let range = self.element_counts();
        if range.contains(&elements) {
            Ok(())
        } else {
            Err(ModelError::InvalidParameter {
                name: format!("{}.elements", self.name()),
                expected: if self.0.has_elements() {
                    format!("1 to {MAX_ELEMENTS} elements, not {elements}")
                } else {
                    format!("1 (the law has no elements), not {elements}")
                },
            })
        }
    }
}

impl Dynamic {
    /// The law's entry in `docs/laws.md`: its equations and its parameter
    /// table (a law of elements shown with two), written from the
    /// definition so that the page cannot drift from the code.
    pub fn doc_entry(self) -> String {
        let elements = if self.0.has_elements() { 2 } else { 1 };
        let mut out = format!(
            "```text\n{}\n```\n\n| Parameter | Unit | Fitted | Meaning |\n|---|---|---|---|\n",
            self.0.formula()
        );
        for p in self.0.params(elements) {
            let fitted = match p.fixed_at {
                None => "yes".to_string(),
                Some(v) if v.is_infinite() => format!("fixed at ∞ unless `--free {}`", p.name),
                Some(v) => format!("fixed at {v} unless `--free {}`", p.name),
            };
            let unit = match (p.kind.unit(true), p.kind.unit(false)) {
                ("", _) => "dimensionless".to_string(),
                (force, coefficient) => format!("{force} (or {coefficient})"),
            };
            out.push_str(&format!(
                "| `{}` | {unit} | {fitted} | {} |\n",
                p.name, p.meaning
            ));
        }
        out
    }
}

impl PartialEq for Dynamic {
    fn eq(&self, other: &Dynamic) -> bool {
        self.name() == other.name()
    }
}

impl Eq for Dynamic {}

impl fmt::Debug for Dynamic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Display for Dynamic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Dynamic {
    type Err = ModelError;
    fn from_str(s: &str) -> Result<Dynamic, ModelError> {
        BUILT_IN
            .iter()
            .copied()
            .find(|d| d.name() == s)
            .ok_or_else(|| ModelError::UnknownForm {
                value: s.to_string(),
                expected: BUILT_IN
                    .iter()
                    .map(|d| format!("`{}`", d.name()))
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }
}

impl Serialize for Dynamic {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Dynamic {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Dynamic, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// The friction force along a motion and the law's state after each
/// sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Along {
    pub force: Vec<f64>,
    /// `states[j][i]`: state variable j after sample i.
    pub states: Vec<Vec<f64>>,
}

/// A dynamic law with its parameters: the presliding part and the static
/// curve in each direction.
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicLaw {
    pub law: Dynamic,
    pub elements: usize,
    /// In the order of [`DynamicDef::params`].
    pub params: Vec<f64>,
    /// s(v) for v > 0 (positive values).
    pub positive: Branch,
    /// s(v) for v < 0 (negative values).
    pub negative: Branch,
}

impl DynamicLaw {
    /// Checks the parameters: their number, their domains, and static
    /// curves of the right signs.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming the parameter at fault.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.law.check_elements(self.elements)?;
        let specs = self.law.def().params(self.elements);
        if specs.len() != self.params.len() {
            return Err(ModelError::InvalidParameter {
                name: format!("{}.params", self.law),
                expected: format!("{} values, got {}", specs.len(), self.params.len()),
            });
        }
        for (spec, &v) in specs.iter().zip(&self.params) {
            // A rate may be infinite (instant slip); nothing else may.
            let finite = v.is_finite() || (spec.kind == Kind::Rate && v == f64::INFINITY);
            let ok = finite
                && if spec.kind.positive() {
                    v > 0.0
                } else {
                    v >= 0.0
                };
            if !ok {
                return Err(ModelError::InvalidParameter {
                    name: format!("{}.{}", self.law, spec.name),
                    expected: format!(
                        "a {} finite number, not {v}",
                        if spec.kind.positive() {
                            "positive"
                        } else {
                            "non-negative"
                        }
                    ),
                });
            }
        }
        self.positive.validate("positive")?;
        self.negative.validate("negative")?;
        if self.positive.value(0.0) <= 0.0 || self.negative.value(0.0) >= 0.0 {
            return Err(ModelError::InvalidParameter {
                name: "static curve".into(),
                expected: "a positive branch above zero and a negative one below zero at v = 0"
                    .into(),
            });
        }
        Ok(())
    }

    /// The static level |s(v)| in the direction of `v` (the positive
    /// branch's at v = 0).
    #[inline]
    pub fn level(&self, v: f64) -> f64 {
        if v < 0.0 {
            -self.negative.value(-v)
        } else {
            self.positive.value(v)
        }
    }

    /// The static level |s(v)| in the direction of `v` and its slope
    /// d|s|/dv.
    fn level_and_slope(&self, v: f64) -> (f64, f64) {
        if v < 0.0 {
            let (t, dt) = self.negative.eval(-v);
            (-t, dt)
        } else {
            self.positive.eval(v)
        }
    }

    /// The law's rates at (v, z) ([`DynamicDef::rates`]); `None` for a law
    /// with corners or where the static level is not positive.
    pub fn rates(&self, v: f64, z: f64) -> Option<Rates> {
        let (g, dg) = self.level_and_slope(v);
        if g.is_nan() || g <= 0.0 {
            return None;
        }
        self.law.def().rates(&self.params, g, dg, v, z)
    }

    /// Whether the law is a smooth ODE ([`DynamicDef::rates`]): what a
    /// rig integrated implicitly can take.
    pub fn is_smooth(&self) -> bool {
        self.rates(0.0, 0.0).is_some()
    }

    /// The steady sliding force at speed `v` ≠ 0: the signed static curve
    /// (every law here slides on it, with its viscous part).
    pub fn steady(&self, v: f64) -> f64 {
        let viscous = self
            .law
            .def()
            .params(self.elements)
            .iter()
            .zip(&self.params)
            .filter(|(s, _)| s.kind == Kind::Viscous)
            .map(|(_, p)| p * v)
            .sum::<f64>();
        v.signum() * self.level(v) + viscous
    }

    /// The friction force along the motion `x` sampled at times `t`,
    /// starting at rest with the force `force0` (clamped to the static
    /// level): the force after each sample. The motion is linear between
    /// samples. A NaN where the static level is not positive (a curve the
    /// data should not give).
    pub fn force_along(&self, t: &[f64], x: &[f64], force0: f64) -> Vec<f64> {
        self.run(t, x, force0, None)
    }

    /// [`DynamicLaw::force_along`] with the state after each sample.
    pub fn along(&self, t: &[f64], x: &[f64], force0: f64) -> Along {
        let def = self.law.def();
        let mut states = vec![Vec::with_capacity(t.len()); def.states(self.elements)];
        let force = self.run(t, x, force0, Some(&mut states));
        Along { force, states }
    }

    fn run(
        &self,
        t: &[f64],
        x: &[f64],
        force0: f64,
        mut record: Option<&mut Vec<Vec<f64>>>,
    ) -> Vec<f64> {
        let def = self.law.def();
        let n = t.len().min(x.len());
        let mut out = Vec::with_capacity(n);
        if n == 0 {
            return out;
        }
        let mut state = [0.0; 2 * MAX_ELEMENTS];
        let state = &mut state[..def.states(self.elements)];
        // The static level at rest in the direction of the initial force.
        let s0 = if force0 < 0.0 {
            -self.negative.value(0.0)
        } else {
            self.positive.value(0.0)
        }
        .max(f64::MIN_POSITIVE);
        out.push(def.start(&self.params, s0, force0.clamp(-s0, s0), state));
        let keep = |rec: &mut Option<&mut Vec<Vec<f64>>>, state: &[f64]| {
            if let Some(r) = rec.as_deref_mut() {
                for (col, v) in r.iter_mut().zip(state) {
                    col.push(*v);
                }
            }
        };
        keep(&mut record, state);
        for i in 1..n {
            let dt = t[i] - t[i - 1];
            let v = if dt > 0.0 {
                (x[i] - x[i - 1]) / dt
            } else {
                0.0
            };
            let s = self.level(v);
            let f = if s > 0.0 && dt > 0.0 {
                def.step(&self.params, s, v, dt, state)
            } else if dt > 0.0 {
                f64::NAN
            } else {
                *out.last().unwrap_or(&0.0)
            };
            out.push(f);
            keep(&mut record, state);
        }
        out
    }
}
