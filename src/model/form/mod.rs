//! The functional forms of a friction branch, each defined once.
//!
//! A branch is a signed force (or coefficient) T(v) of the slip speed
//! v = |v_rel| ≥ 0. Each form is one module of this folder that implements
//! [`FormDef`]: its name and formula, its parameters with their dimension
//! and role ([`Param`]), its value, slope and parameter gradient, its
//! starting values and, by the roles, everything else the fits, the
//! simulator, the model file and the report need (mirror, scale, domain,
//! internal coordinates, fixed parameters). Nothing outside this folder
//! names a form: the rest of frictionlab reads [`Form`] and the roles.
//!
//! Adding a form is one file here plus one line of [`BUILT_IN`]; a library
//! user (or a test) may add one at run time with [`Form::register`].

use std::fmt;
use std::str::FromStr;
use std::sync::RwLock;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::ModelError;

pub mod coulomb;
pub mod coulomb_viscous;
pub mod double_exponential;
pub mod linear;
pub mod negative_slope;
pub mod stribeck;
pub mod stribeck_shape;
pub mod stribeck_viscous;

/// The most parameters (fitted and fixed) of any form.
pub const MAX_PARAMS: usize = 8;

/// The most fitted parameters of any form.
pub const MAX_FITTED: usize = 6;

/// The built-in forms, simplest first: the order in which `auto` prefers
/// them when their held-out errors are within one standard error.
pub const BUILT_IN: [Form; 8] = [
    coulomb::FORM,
    linear::FORM,
    coulomb_viscous::FORM,
    negative_slope::FORM,
    stribeck::FORM,
    stribeck_viscous::FORM,
    stribeck_shape::FORM,
    double_exponential::FORM,
];

/// The form of the paper's positive branch (Eq. 6): the default T+.
pub const PAPER_POSITIVE: Form = linear::FORM;

/// The form of the paper's negative branch (Eq. 7): the default T−.
pub const PAPER_NEGATIVE: Form = double_exponential::FORM;

/// The form of a curve the same at every speed: a dynamic law's static
/// curve when its recording slides at one speed.
pub const CONSTANT: Form = coulomb::FORM;

/// The default form of a driven rig's branches: Coulomb plus viscous.
pub const DRIVEN_DEFAULT: Form = coulomb_viscous::FORM;

/// The values a fit gives a [`Role::Shape`] exponent: 0.5 (a fall steeper
/// than any exponential at low speed) to 5 (a plateau, then a nearly sudden
/// fall).
pub const SHAPE_RANGE: [f64; 2] = [0.5, 5.0];

/// x·exp(−x) given e = exp(−x), without 0·∞ when the exponential
/// underflows.
#[inline]
pub fn x_exp(e: f64, x: f64) -> f64 {
    if e == 0.0 {
        0.0
    } else {
        e * x
    }
}

/// A level and a slope, linear in its parameters: what the driven rigs'
/// nonlinear fits start from.
pub const LEVEL_AND_SLOPE: Form = coulomb_viscous::FORM;

/// Forms added at run time ([`Form::register`]).
static REGISTERED: RwLock<Vec<Form>> = RwLock::new(Vec::new());

/// The physical dimension of a parameter: how it changes when the forces
/// change sign ([`Dim::mirrored`]) and with the units ([`Dim::scaled`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dim {
    /// A force (or a coefficient, in the units of the branch).
    Force,
    /// A speed.
    Speed,
    /// An inverse speed (a rate per unit of slip speed).
    InverseSpeed,
    /// A force per speed (a damping).
    ForcePerSpeed,
    /// A pure number (an exponent).
    Dimensionless,
}

impl Dim {
    /// The value for the branch of the opposite direction (forces negated).
    pub fn mirrored(self, x: f64) -> f64 {
        match self {
            Dim::Force | Dim::ForcePerSpeed => -x,
            Dim::Speed | Dim::InverseSpeed | Dim::Dimensionless => x,
        }
    }

    /// The value with forces divided by `force` and speeds by `velocity`.
    pub fn scaled(self, x: f64, force: f64, velocity: f64) -> f64 {
        match self {
            Dim::Force => x / force,
            Dim::Speed => x / velocity,
            Dim::InverseSpeed => x * velocity,
            Dim::ForcePerSpeed => x * velocity / force,
            Dim::Dimensionless => x,
        }
    }

    /// The unit in a fit of forces (`force`: N, m/s) or of the
    /// coefficient F/N (dimensionless forces).
    pub fn unit_of(self, force: bool) -> &'static str {
        match (self, force) {
            (Dim::Force, true) => "N",
            (Dim::Force, false) => "",
            (Dim::Speed, _) => "m/s",
            (Dim::InverseSpeed, _) => "s/m",
            (Dim::ForcePerSpeed, true) => "N·s/m",
            (Dim::ForcePerSpeed, false) => "s/m",
            (Dim::Dimensionless, _) => "",
        }
    }

    /// The unit as `docs/laws.md` gives it: SI, with the coefficient
    /// fit's (`--coefficient`) in parentheses where it differs.
    pub fn doc_unit(self) -> &'static str {
        match self {
            Dim::Force => "N (or F/N)",
            Dim::Speed => "m/s",
            Dim::InverseSpeed => "s/m",
            Dim::ForcePerSpeed => "N·s/m (or s/m)",
            Dim::Dimensionless => "1",
        }
    }
}

/// What a parameter is to the curve. The fits read their coordinates,
/// bounds and starting scans from the roles, the selection its rules.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The force at zero slip: the stick limit in the branch's direction.
    /// Every form has exactly one, its first parameter.
    Static,
    /// A force the curve reaches at speed (`tmin`, `td`).
    Level,
    /// The amplitude of a decaying term: a term whose amplitude the data
    /// do not tell from zero is a term the data do not show.
    Amplitude,
    /// A decay speed (> 0): kept within a factor of the speed scale, fitted
    /// through its logarithm.
    DecaySpeed,
    /// A force per speed, of either sign (`cv`).
    Slope,
    /// An inverse speed whose negative values put a pole at v = −1/p
    /// (`gamma`): p·vmax is kept above −0.999 over the data.
    PoleRate,
    /// A shape exponent (> 0, `delta`): fitted through its logarithm
    /// within [`SHAPE_RANGE`].
    Shape,
    /// A speed fixed by the data rather than fitted.
    Fixed(FixedBy),
}

/// How a fixed parameter is taken from the data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FixedBy {
    /// The largest slip speed fitted (`vmax`).
    LargestSpeed,
    /// The smallest slip speed fitted (`v0`), the origin of the decays.
    SmallestSpeed,
}

/// A bound on a parameter's values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    Any,
    Positive,
    NonNegative,
}

impl Bound {
    /// Whether `x` is outside the bound (NaN is outside every bound but
    /// [`Bound::Any`]).
    pub fn excludes(self, x: f64) -> bool {
        match self {
            Bound::Any => false,
            Bound::Positive => x.is_nan() || x <= 0.0,
            Bound::NonNegative => x.is_nan() || x < 0.0,
        }
    }
}

/// A bound with what an error says a value must be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Domain {
    pub bound: Bound,
    pub expected: &'static str,
}

impl Domain {
    pub const ANY: Domain = Domain {
        bound: Bound::Any,
        expected: "a finite number",
    };

    /// What a model file may hold for a speed parameter.
    pub const POSITIVE_SPEED: Domain = Domain::positive("a positive velocity");

    /// Positive, with what a message says is expected.
    pub const fn positive(expected: &'static str) -> Domain {
        Domain {
            bound: Bound::Positive,
            expected,
        }
    }
}

/// One parameter of a form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Param {
    /// Its name in the model file, the truth file and the report.
    pub name: &'static str,
    pub dim: Dim,
    pub role: Role,
    /// What a model file may hold ([`crate::model::laws::Branch::validate`]).
    pub valid: Domain,
    /// What friction needs, which a fit must meet
    /// ([`crate::model::laws::Branch::check_domain`]).
    pub physical: Domain,
    /// One line for `docs/laws.md`.
    pub meaning: &'static str,
}

impl Param {
    /// A parameter fitted without bounds.
    pub const fn free(name: &'static str, dim: Dim, role: Role, meaning: &'static str) -> Param {
        Param {
            name,
            dim,
            role,
            valid: Domain::ANY,
            physical: Domain::ANY,
            meaning,
        }
    }

    /// A parameter with the same bound in the model file and in a fit.
    pub const fn bounded(
        name: &'static str,
        dim: Dim,
        role: Role,
        valid: Domain,
        physical: Domain,
        meaning: &'static str,
    ) -> Param {
        Param {
            name,
            dim,
            role,
            valid,
            physical,
            meaning,
        }
    }

    /// Whether the parameter is fixed by the data.
    pub fn is_fixed(&self) -> bool {
        matches!(self.role, Role::Fixed(_))
    }

    /// Whether it enters the curve nonlinearly (the back-solve fit seeds
    /// it on a grid and eliminates the others exactly).
    pub fn is_nonlinear(&self) -> bool {
        matches!(self.role, Role::DecaySpeed | Role::PoleRate | Role::Shape)
    }

    /// Whether the fits move it through its logarithm, so that
    /// [`FormDef::value_log_grad`] gives ∂T/∂ln θ for it.
    pub fn is_log(&self) -> bool {
        matches!(self.role, Role::DecaySpeed | Role::Shape)
    }

    /// Whether it is a force (bounded by ten times the largest force).
    pub fn is_force(&self) -> bool {
        self.dim == Dim::Force
    }
}

/// A starting value of a nonlinear parameter for the back-solve fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Seed {
    /// A value of the parameter.
    Value(f64),
    /// A value of its internal coordinate (in units of the coordinate's
    /// scale, or of its logarithm for a decay speed).
    Internal(f64),
}

/// What the data show, for starting values ([`FormDef::seeds`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedData {
    /// Mean force and speed of the slowest points.
    pub low: f64,
    pub v_low: f64,
    /// Mean force and speed of the fastest points.
    pub high: f64,
    pub v_high: f64,
    /// The speed at which the force has fallen 63 % of the way from `low`
    /// to `high`, if it does.
    pub v63: Option<f64>,
    /// The largest speed of the points seeded on.
    pub vmax: f64,
    /// The scale of the decay speeds' coordinates.
    pub decay_scale: f64,
    /// The decays' origin (the smallest speed; 0 for forms without one).
    pub origin: f64,
}

/// A functional form of a friction branch. `p` holds every parameter in
/// the order of [`FormDef::params`] (fitted, then fixed), and may be longer
/// (a branch passes its whole parameter array).
pub trait FormDef: Send + Sync + 'static {
    /// The name the CLI, model files and truth files use (kebab-case).
    fn name(&self) -> &'static str;
    /// The formula, in the parameters' names.
    fn formula(&self) -> &'static str;
    /// Where the form comes from and when to use it, for `docs/laws.md`.
    fn about(&self) -> &'static str;
    /// The parameters: the fitted ones first, then those fixed by the data.
    fn params(&self) -> &'static [Param];
    /// T(v) as the fits compute it.
    fn value(&self, p: &[f64], v: f64) -> f64;
    /// T(v) by the same expression as [`FormDef::value`], and ∂T/∂p for the
    /// fitted parameters written into `g`: ∂T/∂θ, but θ·∂T/∂θ = ∂T/∂ln θ
    /// for a [`Role::DecaySpeed`] or [`Role::Shape`] ([`Param::is_log`]),
    /// which stays in range whatever the speed scale.
    fn value_log_grad(&self, p: &[f64], v: f64, g: &mut [f64]) -> f64;
    /// T(v) and dT/dv as the simulator computes them.
    fn eval(&self, p: &[f64], v: f64) -> (f64, f64);
    /// Starting values of the nonlinear parameters (in their order), each
    /// a candidate the fit scores.
    fn seeds(&self, _data: &SeedData) -> Vec<Vec<Seed>> {
        Vec::new()
    }
    /// Pairs of fitted parameters to swap so that a fit is reported in the
    /// form's canonical order (the double exponential's faster decay
    /// first), given the fitted values.
    fn canonical_swaps(&self, _fitted: &[f64]) -> &'static [(usize, usize)] {
        &[]
    }
    /// The next simpler form a fit falls back to when the data do not
    /// determine this one's parameters.
    fn simpler(&self) -> Option<Form> {
        None
    }
    /// A start of this form through the force `t0` at zero slip and `t1`
    /// at the speed `vmax` (fitted parameters), for output error to try it
    /// from a simpler curve; `None` when the form cannot start so.
    fn start_through(&self, _t0: f64, _t1: f64, _vmax: f64) -> Option<Vec<f64>> {
        None
    }
    /// The same curve with the fixed parameters `fixed` instead of those
    /// of `p` (every parameter re-expressed, the fixed ones replaced), for
    /// comparing a fit with a truth taken at other fixed values.
    fn refixed(&self, p: &[f64], fixed: &[f64]) -> Vec<f64> {
        let fitted = p.len() - fixed.len();
        p[..fitted].iter().chain(fixed).copied().collect()
    }
    /// Whether `auto` chooses among it for slips.
    fn auto_candidate(&self) -> bool {
        true
    }
    /// Whether `auto` chooses among it for friction maps (steady points
    /// over a wide range of speeds); by default as for slips.
    fn map_candidate(&self) -> bool {
        self.auto_candidate()
    }
}

/// A friction-branch form: a handle on its [`FormDef`], compared by name.
#[derive(Clone, Copy)]
pub struct Form(&'static dyn FormDef);

impl Form {
    /// The form of a definition (not registered: see [`Form::register`]).
    pub const fn of(def: &'static dyn FormDef) -> Form {
        Form(def)
    }

    /// Every form: the built-in ones ([`BUILT_IN`]) then the registered.
    pub fn all() -> Vec<Form> {
        let mut all = BUILT_IN.to_vec();
        all.extend(registered().iter().copied());
        all
    }

    /// Adds a form at run time, so that names parse to it (CLI, model
    /// files, Python). Registering the same definition again is a no-op.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] when the name is taken by another
    /// form, or its parameters break the rules of [`Param`]: one
    /// [`Role::Static`] first, fixed ones last, at most [`MAX_PARAMS`]
    /// (and [`MAX_FITTED`] fitted), distinct names.
    pub fn register(def: &'static dyn FormDef) -> Result<Form, ModelError> {
        let form = Form(def);
        form.check_definition()?;
        let mut list = REGISTERED.write().unwrap_or_else(|e| e.into_inner());
        if let Some(other) = BUILT_IN
            .iter()
            .chain(list.iter())
            .find(|f| f.name() == def.name())
        {
            // The same definition (by what it says: references to a unit
            // struct need not share an address).
            if other.0.formula() == def.formula() && other.param_specs() == def.params() {
                return Ok(*other);
            }
            return Err(ModelError::InvalidParameter {
                name: format!("form {}", def.name()),
                expected: "a name no other form has".into(),
            });
        }
        list.push(form);
        Ok(form)
    }

    /// The definition's rules (see [`Form::register`]).
    pub fn check_definition(self) -> Result<(), ModelError> {
        let params = self.param_specs();
        let bad = |why: &str| {
            Err(ModelError::InvalidParameter {
                name: format!("form {}", self.name()),
                expected: why.to_string(),
            })
        };
        if params.first().map(|p| p.role) != Some(Role::Static)
            || params.iter().filter(|p| p.role == Role::Static).count() != 1
        {
            return bad("one parameter of role Static, the first");
        }
        if params.len() > MAX_PARAMS || self.fitted().len() > MAX_FITTED {
            return bad("at most 8 parameters, 6 of them fitted");
        }
        let fitted = self.fitted().len();
        if params[fitted..].iter().any(|p| !p.is_fixed()) {
            return bad("the fixed parameters after the fitted ones");
        }
        for (i, p) in params.iter().enumerate() {
            if params[..i].iter().any(|q| q.name == p.name) {
                return bad("distinct parameter names");
            }
        }
        Ok(())
    }

    /// The form of this name, if any.
    pub fn named(name: &str) -> Option<Form> {
        Form::all().into_iter().find(|f| f.name() == name)
    }

    /// Its definition.
    pub fn def(self) -> &'static dyn FormDef {
        self.0
    }

    /// The form's name as the CLI and model files spell it.
    pub fn name(self) -> &'static str {
        self.0.name()
    }

    /// All parameters, fitted first then fixed.
    pub fn param_specs(self) -> &'static [Param] {
        self.0.params()
    }

    /// All parameter names, fitted ones first (in the order of
    /// [`Form::fitted`]) then the fixed ones (in the order of
    /// [`Form::fixed`]).
    pub fn params(self) -> Vec<&'static str> {
        self.param_specs().iter().map(|p| p.name).collect()
    }

    /// The parameters fixed by the data rather than fitted.
    pub fn fixed(self) -> Vec<&'static str> {
        self.fixed_specs().iter().map(|p| p.name).collect()
    }

    /// The fitted parameters: the order of the fitted slices and of the
    /// fits' covariances.
    pub fn fitted(self) -> Vec<&'static str> {
        self.fitted_specs().iter().map(|p| p.name).collect()
    }

    /// The fitted parameters' definitions.
    pub fn fitted_specs(self) -> &'static [Param] {
        let all = self.param_specs();
        let fixed = all.iter().filter(|p| p.is_fixed()).count();
        &all[..all.len() - fixed]
    }

    /// The fixed parameters' definitions.
    pub fn fixed_specs(self) -> &'static [Param] {
        &self.param_specs()[self.fitted_specs().len()..]
    }

    /// The fixed parameters' values for data whose slip speeds run from
    /// `lo` to `hi`.
    pub fn fixed_from_speeds(self, lo: f64, hi: f64) -> Vec<f64> {
        self.fixed_specs()
            .iter()
            .map(|p| match p.role {
                Role::Fixed(FixedBy::LargestSpeed) => hi,
                _ => lo,
            })
            .collect()
    }

    /// Whether the decays run from a fixed origin (the smallest speed).
    pub fn has_origin(self) -> bool {
        self.fixed_specs()
            .iter()
            .any(|p| p.role == Role::Fixed(FixedBy::SmallestSpeed))
    }

    /// The decays' origin among the fixed values `fixed` (order of
    /// [`Form::fixed`]), if the form has one.
    pub fn origin(self, fixed: &[f64]) -> Option<f64> {
        self.fixed_specs()
            .iter()
            .zip(fixed)
            .find(|(spec, _)| spec.role == Role::Fixed(FixedBy::SmallestSpeed))
            .map(|(_, &v)| v)
    }

    /// The parameter `name` and its position in [`Form::params`], if the
    /// form has it.
    pub fn param(self, name: &str) -> Option<(usize, &'static Param)> {
        self.param_specs()
            .iter()
            .enumerate()
            .find(|(_, p)| p.name == name)
    }

    /// The indices of the fitted parameters of `role`.
    pub fn fitted_with(self, role: Role) -> Vec<usize> {
        (0..self.fitted_specs().len())
            .filter(|&j| self.fitted_specs()[j].role == role)
            .collect()
    }

    /// The names of the parameters that satisfy `pick`.
    pub fn names_where(self, pick: impl Fn(&Param) -> bool) -> Vec<&'static str> {
        self.param_specs()
            .iter()
            .filter(|p| pick(p))
            .map(|p| p.name)
            .collect()
    }

    /// Forms linear in their fitted parameters, solved in closed form.
    pub fn is_linear(self) -> bool {
        !self.fitted_specs().iter().any(Param::is_nonlinear)
    }

    /// The next simpler form to fall back to.
    pub fn simpler(self) -> Option<Form> {
        self.0.simpler()
    }

    /// The form's entry in `docs/laws.md`: its formula and the table of
    /// its parameters with their units, whether fitted, and meaning.
    pub fn doc_entry(self) -> String {
        let mut out = format!(
            "```text\nT(v) = {}\n```\n\n| Parameter | Unit | Fitted | Meaning |\n|---|---|---|---|\n",
            self.0.formula()
        );
        for p in self.param_specs() {
            out.push_str(&format!(
                "| `{}` | {} | {} | {} |\n",
                p.name,
                p.dim.doc_unit(),
                if p.is_fixed() { "fixed" } else { "yes" },
                p.meaning
            ));
        }
        out
    }
}

fn registered() -> Vec<Form> {
    REGISTERED.read().unwrap_or_else(|e| e.into_inner()).clone()
}

impl PartialEq for Form {
    fn eq(&self, other: &Form) -> bool {
        self.name() == other.name()
    }
}

impl Eq for Form {}

impl std::hash::Hash for Form {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.name().hash(state)
    }
}

impl fmt::Debug for Form {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Display for Form {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Form {
    type Err = ModelError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Form::named(s).ok_or_else(|| ModelError::UnknownForm {
            value: s.to_string(),
            expected: Form::all()
                .iter()
                .map(|f| f.name())
                .collect::<Vec<_>>()
                .join(", "),
        })
    }
}

impl Serialize for Form {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Form {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Form, D::Error> {
        let name = String::deserialize(d)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}

impl clap::ValueEnum for Form {
    fn value_variants<'a>() -> &'a [Self] {
        &BUILT_IN
    }

    fn from_str(input: &str, _ignore_case: bool) -> Result<Self, String> {
        input.parse().map_err(|e: ModelError| e.to_string())
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.name()))
    }
}

#[cfg(test)]
mod tests;
