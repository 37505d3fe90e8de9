//! Friction laws behind one trait.
//!
//! All values are nondimensional: forces in units of the static limit
//! μ0·N0, velocities in units of L·ω (see `MODEL.md`). A law answers two
//! questions: the kinetic force during slip, and the band of forces the
//! contact can hold without slipping.
//!
//! - [`Mu1`]: the negative-slope law μ1(v) = 1/(1 + γ1·v) (seed Eq. 3).
//! - [`Mu2`]: the Stribeck-type law μ2(v) = μd/μ0 + (1 − μd/μ0)·exp(−γ2·v/(μ0 − μd)) (Eq. 4).
//! - [`Coulomb`]: constant kinetic coefficient μd/μ0 below the static one
//!   (the γ2 → ∞ limit of μ2); the textbook case with a closed-form cycle.
//! - [`Asymmetric`]: the measured law of Eq. 6–8, one [`Branch`] per slip
//!   direction, each with its own static value, forces independent of N.
//!   A branch has any of the fit module's forms ([`Form`]), with the same
//!   formulas, so that every fitted branch can be simulated.

use std::collections::BTreeMap;
use std::fmt::Debug;
use std::sync::Arc;

use super::form::{Param, MAX_PARAMS};
use super::Form;

/// The direction of a slip: the sign of `v_rel = vb − x2`. Not a phase of
/// its own: a slipping [`super::Phase`] has one ([`super::Phase::direction`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Direction {
    /// `v_rel > 0`: the belt runs ahead of the block (branch T+).
    Positive,
    /// `v_rel < 0` (branch T−).
    Negative,
}

impl Direction {
    /// +1 or −1.
    pub fn sign(self) -> f64 {
        match self {
            Direction::Positive => 1.0,
            Direction::Negative => -1.0,
        }
    }
}

/// A kinetic friction force and its partial derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinetic {
    /// Signed friction force on the block.
    pub value: f64,
    /// ∂value/∂speed, with speed = |v_rel|.
    pub d_speed: f64,
    /// ∂value/∂N.
    pub d_normal: f64,
}

/// The band of forces the contact holds while sticking, with the slopes of
/// its ends in the normal force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StickBand {
    pub lower: f64,
    pub upper: f64,
    pub d_lower_d_normal: f64,
    pub d_upper_d_normal: f64,
}

/// A friction law: kinetic force during slip and the static band.
pub trait FrictionLaw: Debug + Send + Sync {
    /// The law's name as the CLI spells it.
    fn name(&self) -> &'static str;
    /// Kinetic force for slip in direction `slip` at `speed = |v_rel| ≥ 0`
    /// under normal force `normal`; at `speed = 0` it is the breakaway limit
    /// of that direction.
    fn kinetic(&self, slip: Direction, speed: f64, normal: f64) -> Kinetic;
    /// Forces `lower ≤ T ≤ upper` keep the block stuck.
    fn stick_band(&self, normal: f64) -> StickBand;
}

/// Coefficient laws (μ1, μ2, Coulomb): `T = sgn(v_rel)·N·μ(|v_rel|)` and the
/// band `±static_factor·N`, where `static_factor` is 1 in the derived
/// convention and μ0 in the printed one.
#[inline]
fn coefficient_kinetic(slip: Direction, normal: f64, mu: f64, dmu: f64) -> Kinetic {
    let s = slip.sign();
    Kinetic {
        value: s * normal * mu,
        d_speed: s * normal * dmu,
        d_normal: s * mu,
    }
}

#[inline]
fn coefficient_band(static_factor: f64, normal: f64) -> StickBand {
    StickBand {
        lower: -static_factor * normal,
        upper: static_factor * normal,
        d_lower_d_normal: -static_factor,
        d_upper_d_normal: static_factor,
    }
}

/// μ1(v) = 1/(1 + γ1·v) (Eq. 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mu1 {
    pub gamma1: f64,
    pub static_factor: f64,
}

impl FrictionLaw for Mu1 {
    fn name(&self) -> &'static str {
        "mu1"
    }
    #[inline]
    fn kinetic(&self, slip: Direction, speed: f64, normal: f64) -> Kinetic {
        let d = 1.0 / (1.0 + self.gamma1 * speed);
        coefficient_kinetic(slip, normal, d, -self.gamma1 * d * d)
    }
    fn stick_band(&self, normal: f64) -> StickBand {
        coefficient_band(self.static_factor, normal)
    }
}

/// μ2(v) = r + (1 − r)·exp(−γ2·v/(μ0 − μd)), r = μd/μ0 (Eq. 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mu2 {
    pub gamma2: f64,
    pub mu0: f64,
    pub mud: f64,
    pub static_factor: f64,
}

impl FrictionLaw for Mu2 {
    fn name(&self) -> &'static str {
        "mu2"
    }
    fn kinetic(&self, slip: Direction, speed: f64, normal: f64) -> Kinetic {
        let r = self.mud / self.mu0;
        let rate = self.gamma2 / (self.mu0 - self.mud);
        let e = (-rate * speed).exp();
        coefficient_kinetic(slip, normal, r + (1.0 - r) * e, -(1.0 - r) * rate * e)
    }
    fn stick_band(&self, normal: f64) -> StickBand {
        coefficient_band(self.static_factor, normal)
    }
}

/// Constant kinetic coefficient μd/μ0 (< 1) with the static one 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coulomb {
    pub mu0: f64,
    pub mud: f64,
    pub static_factor: f64,
}

impl FrictionLaw for Coulomb {
    fn name(&self) -> &'static str {
        "coulomb"
    }
    fn kinetic(&self, slip: Direction, _speed: f64, normal: f64) -> Kinetic {
        coefficient_kinetic(slip, normal, self.mud / self.mu0, 0.0)
    }
    fn stick_band(&self, normal: f64) -> StickBand {
        coefficient_band(self.static_factor, normal)
    }
}

/// One branch of the measured law, a signed force as a function of the slip
/// speed v = |v_rel|: a [`Form`] and its parameters (fitted, then fixed, in
/// the order of [`Form::params`]).
#[derive(Clone, Copy)]
pub struct Branch {
    form: Form,
    p: [f64; MAX_PARAMS],
}

impl PartialEq for Branch {
    fn eq(&self, other: &Branch) -> bool {
        self.form == other.form && self.params() == other.params()
    }
}

impl Debug for Branch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut s = f.debug_struct(self.form.name());
        for (name, value) in self.named_params() {
            s.field(name, &value);
        }
        s.finish()
    }
}

/// As the truth file writes a branch: `{"form": name, param: value, …}`.
impl serde::Serialize for Branch {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let named = self.named_params();
        let mut map = s.serialize_map(Some(named.len() + 1))?;
        map.serialize_entry("form", self.form.name())?;
        for (name, value) in named {
            map.serialize_entry(name, &value)?;
        }
        map.end()
    }
}

impl Branch {
    /// The branch of `form` with every parameter `all` (fitted then fixed).
    ///
    /// # Panics
    /// When `all` is not as long as the form's parameters: a form module's
    /// typed constructor is the one caller. Use [`Branch::from_slices`] for
    /// parameters of unknown count.
    pub fn new(form: Form, all: &[f64]) -> Branch {
        assert_eq!(all.len(), form.param_specs().len(), "{form}: parameters");
        let mut p = [0.0; MAX_PARAMS];
        p[..all.len()].copy_from_slice(all);
        Branch { form, p }
    }

    /// The branch of `form` with its fitted parameters `fitted` (order of
    /// [`Form::fitted`]) and fixed ones `fixed` (order of [`Form::fixed`]),
    /// in whatever units they are given. The parameters are not checked
    /// beyond their number: see [`Branch::validate`].
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`](super::ModelError::InvalidParameter)
    /// naming the form when a slice has the wrong length.
    pub fn from_slices(
        form: Form,
        fitted: &[f64],
        fixed: &[f64],
    ) -> Result<Branch, super::ModelError> {
        for (what, names, given) in [
            ("fitted", form.fitted(), fitted),
            ("fixed", form.fixed(), fixed),
        ] {
            if given.len() != names.len() {
                return Err(super::ModelError::InvalidParameter {
                    name: format!("{form}.{what}"),
                    expected: format!(
                        "{} values ({}), got {}",
                        names.len(),
                        names.join(", "),
                        given.len()
                    ),
                });
            }
        }
        let mut p = [0.0; MAX_PARAMS];
        p[..fitted.len()].copy_from_slice(fitted);
        p[fitted.len()..fitted.len() + fixed.len()].copy_from_slice(fixed);
        Ok(Branch { form, p })
    }

    /// The branch of `form` from its parameters by name (every name of
    /// [`Form::params`]; others are ignored), as a model file or a
    /// [`BranchFit`](crate::identify::fit::BranchFit) holds them.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`](super::ModelError::InvalidParameter)
    /// naming the first missing parameter.
    pub fn from_params(
        form: Form,
        params: &BTreeMap<String, f64>,
    ) -> Result<Branch, super::ModelError> {
        let mut p = [0.0; MAX_PARAMS];
        for (slot, spec) in p.iter_mut().zip(form.param_specs()) {
            *slot = params.get(spec.name).copied().ok_or_else(|| {
                super::ModelError::InvalidParameter {
                    name: format!("{form}.{}", spec.name),
                    expected: format!("a value (the form has {})", form.params().join(", ")),
                }
            })?;
        }
        Ok(Branch { form, p })
    }

    /// The branch's form.
    pub fn form(&self) -> Form {
        self.form
    }

    /// Every parameter, fitted then fixed.
    pub fn params(&self) -> &[f64] {
        &self.p[..self.form.param_specs().len()]
    }

    /// The parameter `name`, if the form has it.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.form.param(name).map(|(j, _)| self.p[j])
    }

    /// The fitted and the fixed parameters in the order of [`Form::fitted`]
    /// and [`Form::fixed`]: the inverse of [`Branch::from_slices`].
    pub fn slices(&self) -> (Vec<f64>, Vec<f64>) {
        let fitted = self.form.fitted_specs().len();
        let all = self.params();
        (all[..fitted].to_vec(), all[fitted..].to_vec())
    }

    /// The branch's static value (the stick limit in its direction): its
    /// parameter of [`Role::Static`], the first.
    pub fn static_value(&self) -> f64 {
        self.p[0]
    }

    /// T(v) and dT/dv.
    #[inline]
    pub fn eval(&self, v: f64) -> (f64, f64) {
        // The whole array: the form reads its own parameters by position,
        // and the simulator's inner loop is spared the parameter count.
        self.form.def().eval(&self.p, v)
    }

    /// T(v) as the fits compute it, and ∂T/∂(fitted parameters) into `g`
    /// (∂T/∂ln θ for the decay speeds): [`FormDef::value_log_grad`](super::form::FormDef::value_log_grad).
    #[inline]
    pub fn value_log_grad(&self, v: f64, g: &mut [f64]) -> f64 {
        self.form.def().value_log_grad(&self.p, v, g)
    }

    /// T(v) as the fits compute it.
    #[inline]
    pub fn value(&self, v: f64) -> f64 {
        self.form.def().value(&self.p, v)
    }

    /// The same branch with the parameters `f` gives for each of them.
    fn mapped(&self, f: impl Fn(&Param, f64) -> f64) -> Branch {
        let mut out = *self;
        for (slot, spec) in out.p.iter_mut().zip(self.form.param_specs()) {
            *slot = f(spec, *slot);
        }
        out
    }

    /// The branch of the opposite slip direction with the same magnitude:
    /// every force negated (a force per speed too), speeds unchanged.
    pub fn mirrored(&self) -> Branch {
        self.mapped(|spec, x| spec.dim.mirrored(x))
    }

    /// The same branch with forces divided by `force` and velocities by
    /// `velocity` (physical → nondimensional with the rig's scales).
    pub fn scaled(&self, force: f64, velocity: f64) -> Branch {
        self.mapped(|spec, x| spec.dim.scaled(x, force, velocity))
    }

    /// Checks the branch's parameters, naming the first bad one.
    pub fn validate(&self, which: &str) -> Result<(), super::ModelError> {
        let bad = |name: &str, why: &str| {
            Err(super::ModelError::InvalidParameter {
                name: format!("{which}.{name}"),
                expected: why.to_string(),
            })
        };
        for (name, v) in self.named_params() {
            if !v.is_finite() {
                return bad(name, "a finite number");
            }
        }
        for (spec, &v) in self.form.param_specs().iter().zip(self.params()) {
            if spec.valid.bound.excludes(v) {
                return bad(spec.name, spec.valid.expected);
            }
        }
        Ok(())
    }
}

/// Why a force cannot be a branch's stick limit ([`Branch::static_limit_fault`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StaticLimitFault {
    /// Not finite, or not of the slips' sign.
    Sign,
    /// Below the branch's kinetic force at zero slip, `zero_slip`: a block
    /// that broke away there would stop at once, over and over.
    BelowZeroSlip { zero_slip: f64 },
}

impl Branch {
    /// Why `limit` cannot be this branch's stick limit in the slip
    /// direction `sign` (+1 for T+, −1 for T−), if it cannot: it must be
    /// finite, of the slips' sign, and at least the branch's kinetic force
    /// at zero slip (to 1e-9 of it).
    pub fn static_limit_fault(&self, sign: f64, limit: f64) -> Option<StaticLimitFault> {
        let zero_slip = self.eval(0.0).0;
        if !(limit.is_finite() && sign * limit > 0.0) {
            Some(StaticLimitFault::Sign)
        } else if sign * limit < sign * zero_slip * (1.0 - 1e-9) {
            Some(StaticLimitFault::BelowZeroSlip { zero_slip })
        } else {
            None
        }
    }

    /// Checks that the branch is friction in the slip direction `sign`
    /// gives (+1 for T+, −1 for T−) at every speed from 0 to `v_max`
    /// (the speeds it was fitted to): its force on the side of `sign`
    /// (friction opposes the slip, it never drives it), force and slope
    /// finite, decay speeds positive, and no pole at a speed ≥ 0. A force
    /// that falls with speed (velocity weakening) is friction as long as
    /// it keeps its sign. Returns the first parameter (or speed) outside
    /// that domain.
    pub fn check_domain(&self, sign: f64, v_max: f64) -> Result<(), DomainError> {
        let bad = |name: &'static str, value: f64, expected: String| {
            Err(DomainError {
                name,
                value,
                expected,
            })
        };
        for (spec, &v) in self.form.param_specs().iter().zip(self.params()) {
            if spec.physical.bound.excludes(v) {
                return bad(spec.name, v, spec.physical.expected.into());
            }
        }
        let side = if sign > 0.0 { "≥ 0" } else { "≤ 0" };
        let top = if v_max.is_finite() && v_max > 0.0 {
            v_max
        } else {
            0.0
        };
        const POINTS: usize = 64;
        for k in 0..=POINTS {
            let v = top * k as f64 / POINTS as f64;
            let (force, slope) = self.eval(v);
            if !(force.is_finite() && slope.is_finite()) {
                // The parameter of largest magnitude (or smallest speed)
                // is the one that overflows.
                let size = |v: f64| {
                    if v == 0.0 {
                        0.0
                    } else {
                        v.abs().max(1.0 / v.abs())
                    }
                };
                let (name, value) = self
                    .named_params()
                    .into_iter()
                    .max_by(|a, b| size(a.1).total_cmp(&size(b.1)))
                    .unwrap_or(("ts", f64::NAN));
                return bad(
                    name,
                    value,
                    format!("parameters whose force and slope are finite (at v = {v:e} the force is {force:e}, the slope {slope:e})"),
                );
            }
            if sign * force < 0.0 {
                let params = self
                    .named_params()
                    .iter()
                    .map(|(n, v)| format!("{n} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", ");
                return Err(DomainError {
                    name: "",
                    value: force,
                    expected: format!(
                        "a force {side} at every speed from 0 to {top:.4e} (the speeds fitted), \
                         since friction opposes the slip; but T({v:.4e}) = {force:.4e} with {params}"
                    ),
                });
            }
        }
        Ok(())
    }

    /// The branch's parameters by name.
    pub fn named_params(&self) -> Vec<(&'static str, f64)> {
        self.form
            .param_specs()
            .iter()
            .zip(self.params())
            .map(|(spec, &v)| (spec.name, v))
            .collect()
    }
}

/// A branch outside the physical domain of friction
/// ([`Branch::check_domain`]).
#[derive(Debug, Clone, PartialEq)]
pub struct DomainError {
    /// The parameter at fault; empty when the curve as a whole is (a force
    /// of the wrong sign at some speed).
    pub name: &'static str,
    /// The parameter's value, or the force at fault.
    pub value: f64,
    /// What friction needs.
    pub expected: String,
}

impl std::error::Error for DomainError {}

impl std::fmt::Display for DomainError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.name.is_empty() {
            write!(f, "expected {}", self.expected)
        } else {
            write!(
                f,
                "params.{} = {}: expected {}",
                self.name, self.value, self.expected
            )
        }
    }
}

/// The measured asymmetric law of Eq. 6–8 (nondimensional): T+ for
/// `v_rel > 0`, T− for `v_rel < 0`, stick while `ts− ≤ T ≤ ts+`. The
/// branches are forces, so N does not enter.
///
/// A stick limit may be given apart from a branch (`static_limits`): the
/// measured breakaway force, when the branch's curve, fitted to the slips,
/// meets zero slip below it (a static–kinetic gap that the form cannot
/// hold). The block then sticks up to that limit and slips on the curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Asymmetric {
    pub positive: Branch,
    pub negative: Branch,
    /// The stick limits into slip+ (positive) and slip− (negative, signed),
    /// where they are not the branches' own static values.
    pub static_limits: [Option<f64>; 2],
}

impl Asymmetric {
    /// The law of two branches, each with its own static value as its
    /// stick limit.
    pub fn new(positive: Branch, negative: Branch) -> Asymmetric {
        Asymmetric {
            positive,
            negative,
            static_limits: [None, None],
        }
    }

    /// The stick limit into slip+ (the band's upper end).
    pub fn upper(&self) -> f64 {
        self.static_limits[0].unwrap_or_else(|| self.positive.static_value())
    }

    /// The stick limit into slip− (the band's lower end, negative).
    pub fn lower(&self) -> f64 {
        self.static_limits[1].unwrap_or_else(|| self.negative.static_value())
    }

    /// The law in other units: forces divided by `force`, speeds by
    /// `velocity` (as [`Branch::scaled`]).
    pub fn scaled(&self, force: f64, velocity: f64) -> Asymmetric {
        Asymmetric {
            positive: self.positive.scaled(force, velocity),
            negative: self.negative.scaled(force, velocity),
            static_limits: self.static_limits.map(|l| l.map(|v| v / force)),
        }
    }

    /// Checks both branches ([`Branch::validate`]) and the stick limits
    /// given apart: finite, of their direction's sign, and not below the
    /// branch's kinetic force at zero slip (a block that broke away below
    /// its kinetic force would stop at once, over and over).
    ///
    /// # Errors
    /// [`super::ModelError::InvalidParameter`] naming `positive.static_limit`
    /// or `negative.static_limit` and what it must be.
    pub fn validate(&self) -> Result<(), super::ModelError> {
        self.positive.validate("positive")?;
        self.negative.validate("negative")?;
        for (limit, branch, name, sign) in [
            (self.static_limits[0], &self.positive, "positive", 1.0),
            (self.static_limits[1], &self.negative, "negative", -1.0),
        ] {
            let Some(limit) = limit else { continue };
            let expected = match branch.static_limit_fault(sign, limit) {
                None => continue,
                Some(StaticLimitFault::Sign) => {
                    format!("a finite force of the {name} slips' sign, not {limit}")
                }
                Some(StaticLimitFault::BelowZeroSlip { zero_slip }) => format!(
                    "at least the branch's kinetic force at zero slip, {zero_slip}, not {limit} (a block that broke away below it would stop at once)"
                ),
            };
            return Err(super::ModelError::InvalidParameter {
                name: format!("{name}.static_limit"),
                expected,
            });
        }
        Ok(())
    }
}

impl FrictionLaw for Asymmetric {
    fn name(&self) -> &'static str {
        "measured"
    }
    fn kinetic(&self, slip: Direction, speed: f64, _normal: f64) -> Kinetic {
        let (value, d_speed) = match slip {
            Direction::Positive => self.positive.eval(speed),
            Direction::Negative => self.negative.eval(speed),
        };
        Kinetic {
            value,
            d_speed,
            d_normal: 0.0,
        }
    }
    fn stick_band(&self, _normal: f64) -> StickBand {
        StickBand {
            lower: self.lower(),
            upper: self.upper(),
            d_lower_d_normal: 0.0,
            d_upper_d_normal: 0.0,
        }
    }
}

/// The law a model holds: the built-in laws by value, so that the
/// integrator's inner loop dispatches with a `match` the compiler inlines;
/// any other law through the trait object.
#[derive(Debug, Clone)]
pub enum Law {
    Mu1(Mu1),
    Mu2(Mu2),
    Coulomb(Coulomb),
    Asymmetric(Asymmetric),
    Custom(Arc<dyn FrictionLaw>),
}

macro_rules! dispatch {
    ($self:ident, $l:ident => $e:expr) => {
        match $self {
            Law::Mu1($l) => $e,
            Law::Mu2($l) => $e,
            Law::Coulomb($l) => $e,
            Law::Asymmetric($l) => $e,
            Law::Custom($l) => $e,
        }
    };
}

impl FrictionLaw for Law {
    fn name(&self) -> &'static str {
        dispatch!(self, l => l.name())
    }
    #[inline]
    fn kinetic(&self, slip: Direction, speed: f64, normal: f64) -> Kinetic {
        dispatch!(self, l => l.kinetic(slip, speed, normal))
    }
    #[inline]
    fn stick_band(&self, normal: f64) -> StickBand {
        dispatch!(self, l => l.stick_band(normal))
    }
}

macro_rules! law_from {
    ($($t:ident),+) => { $( impl From<$t> for Law { fn from(l: $t) -> Law { Law::$t(l) } } )+ };
}
law_from!(Mu1, Mu2, Coulomb, Asymmetric);

impl From<Arc<dyn FrictionLaw>> for Law {
    fn from(l: Arc<dyn FrictionLaw>) -> Law {
        Law::Custom(l)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::form::{
        coulomb_viscous, double_exponential, linear, negative_slope, stribeck,
    };

    /// Central difference of a scalar function.
    fn fd(f: impl Fn(f64) -> f64, x: f64) -> f64 {
        let h = 1e-6 * (1.0 + x.abs());
        (f(x + h) - f(x - h)) / (2.0 * h)
    }

    fn laws() -> Vec<Box<dyn FrictionLaw>> {
        vec![
            Box::new(Mu1 {
                gamma1: 0.289,
                static_factor: 1.0,
            }),
            Box::new(Mu2 {
                gamma2: 0.813,
                mu0: 0.7,
                mud: 0.18,
                static_factor: 1.0,
            }),
            Box::new(Coulomb {
                mu0: 1.0,
                mud: 0.4,
                static_factor: 1.0,
            }),
            Box::new(Asymmetric::new(
                linear::branch(3.63, 0.86, 0.27),
                double_exponential::branch(-5.94, 3.23453, 0.0342, 2.87362, 0.30529, 0.01),
            )),
        ]
    }

    #[test]
    fn derivatives_match_finite_differences() {
        // Central differences with h ≈ 1e-6 are accurate to ~1e-10 for these
        // smooth functions; 1e-7 relative leaves room for the exponentials.
        for law in laws() {
            for slip in [Direction::Positive, Direction::Negative] {
                for &v in &[0.0, 0.05, 0.3, 1.7] {
                    let n = 0.8;
                    let k = law.kinetic(slip, v, n);
                    let dv = fd(|s| law.kinetic(slip, s, n).value, v.max(1e-5));
                    let k_at = law.kinetic(slip, v.max(1e-5), n);
                    assert!(
                        (k_at.d_speed - dv).abs() <= 1e-7 * (1.0 + dv.abs()),
                        "{} d_speed {} vs {}",
                        law.name(),
                        k_at.d_speed,
                        dv
                    );
                    let dn = fd(|m| law.kinetic(slip, v, m).value, n);
                    assert!((k.d_normal - dn).abs() <= 1e-7 * (1.0 + dn.abs()));
                }
            }
            let b = law.stick_band(0.8);
            let dl = fd(|m| law.stick_band(m).lower, 0.8);
            let du = fd(|m| law.stick_band(m).upper, 0.8);
            assert!((b.d_lower_d_normal - dl).abs() < 1e-7);
            assert!((b.d_upper_d_normal - du).abs() < 1e-7);
        }
    }

    #[test]
    fn coefficient_laws_equal_one_at_zero_slip_and_have_the_right_sign() {
        let mu1 = Mu1 {
            gamma1: 0.5,
            static_factor: 1.0,
        };
        assert_eq!(mu1.kinetic(Direction::Positive, 0.0, 0.7).value, 0.7);
        assert_eq!(mu1.kinetic(Direction::Negative, 0.0, 0.7).value, -0.7);
        // μ1(2) = 1/(1 + 0.5·2) = 0.5.
        assert_eq!(mu1.kinetic(Direction::Positive, 2.0, 1.0).value, 0.5);
        let mu2 = Mu2 {
            gamma2: 0.813,
            mu0: 0.7,
            mud: 0.18,
            static_factor: 1.0,
        };
        assert!((mu2.kinetic(Direction::Positive, 0.0, 1.0).value - 1.0).abs() < 1e-15);
        // Far from zero μ2 tends to μd/μ0.
        assert!((mu2.kinetic(Direction::Positive, 100.0, 1.0).value - 0.18 / 0.7).abs() < 1e-12);
    }

    #[test]
    fn measured_branches_reproduce_eq6_and_eq7() {
        let lin = linear::branch(3.63, 0.86, 0.27);
        // Eq. 6 reaches tmin exactly at vmax.
        assert!((lin.eval(0.27).0 - 0.86).abs() < 1e-14);
        let de = double_exponential::branch(-5.94, 3.23453, 0.0342, 2.87362, 0.30529, 0.0);
        // At v = v0 both exponentials are 1.
        assert!((de.eval(0.0).0 - (-5.94 + 3.23453 + 2.87362)).abs() < 1e-14);
        // Scaling then evaluating at a scaled speed is the scaled force.
        let s = de.scaled(2.0, 0.5);
        assert!((s.eval(0.1 / 0.5).0 - de.eval(0.1).0 / 2.0).abs() < 1e-14);
    }

    /// One branch of every form with typical values (signed forces, speeds
    /// in the same units), velocity weakening except the last.
    fn every_form() -> Vec<Branch> {
        vec![
            linear::branch(1.0, 0.7, 0.4),
            double_exponential::branch(0.6, 0.25, 0.03, 0.15, 0.3, 0.0),
            negative_slope::branch(1.0, 2.5),
            stribeck::branch(1.0, 0.7, 0.05),
            coulomb_viscous::branch(1.0, 0.3),
        ]
    }

    #[test]
    fn every_form_evaluates_as_the_fit_module_does() {
        use crate::identify::fit::{model_gradient, model_value};
        // Values: the new forms use the fit module's expressions, so they
        // agree bit for bit; Linear and DoubleExponential predate that and
        // are written differently (ts + slope·v against ts·(1 − u) +
        // tmin·u), so 4 ulps of the force scale.
        // Slopes: each form is a function of v/vs (Stribeck; the
        // exponentials of (v − v0)/t) or of gamma·v, or linear in v, so
        // v·∂T/∂v = −vs·∂T/∂vs, = gamma·∂T/∂gamma, = cv·∂T/∂cv: identities
        // that hold exactly and leave round-off of a few ulps.
        let ulps = |a: f64, b: f64| (a - b).abs() / f64::EPSILON;
        for b in every_form() {
            let form = b.form();
            let (fitted, fixed) = b.slices();
            assert_eq!(Branch::from_slices(form, &fitted, &fixed).unwrap(), b);
            for &v in &[0.0, 1e-4, 0.013, 0.05, 0.2, 0.4, 1.3] {
                let (t, slope) = b.eval(v);
                let mut g = vec![0.0; fitted.len()];
                let t_fit = model_gradient(form, &fitted, &fixed, v, &mut g).unwrap();
                assert_eq!(t_fit, model_value(form, &fitted, &fixed, v).unwrap());
                let exact = ![linear::FORM, double_exponential::FORM].contains(&form);
                if exact {
                    assert_eq!(t, t_fit, "{form} at {v}");
                } else {
                    assert!(ulps(t, t_fit) <= 4.0, "{form} at {v}: {t} vs {t_fit}");
                }
                // v·dT/dv from the parameter gradient.
                let p = |n: &str| b.get(n).unwrap();
                let v_slope = if form == linear::FORM {
                    -(p("ts") - p("tmin")) / p("vmax") * v
                } else if form == double_exponential::FORM {
                    if v == p("v0") {
                        continue;
                    }
                    (-p("t1") * g[2] - p("t2") * g[4]) * v / (v - p("v0"))
                } else if form == negative_slope::FORM {
                    p("gamma") * g[1]
                } else if form == stribeck::FORM {
                    -p("vs") * g[2]
                } else {
                    p("cv") * g[1]
                };
                assert!(
                    ulps(v * slope, v_slope) <= 8.0,
                    "{form} slope at {v}: {} vs {v_slope}",
                    v * slope
                );
                // And against a central difference (one-sided at v = 0):
                // h = 1e-6 leaves truncation ~1e-12·|T'''| and round-off
                // ~1e-10, one-sided truncation ~1e-6·|T''|.
                let h = 1e-6;
                let lo = (v - h).max(0.0);
                let fd = (b.eval(v + h).0 - b.eval(lo).0) / (v + h - lo);
                let tol = if v < h { 1e-4 } else { 1e-7 };
                assert!(
                    (slope - fd).abs() <= tol * (1.0 + fd.abs()),
                    "{form} slope at {v}: {slope} vs FD {fd}"
                );
            }
        }
    }

    #[test]
    fn scaling_mirroring_and_parameters_round_trip() {
        let (force, speed) = (0.047, 3.1e-3);
        for b in every_form() {
            let form = b.form();
            // Nondimensional: T'(v/V) = T(v)/F and dT'/dv' = dT/dv·V/F.
            let s = b.scaled(force, speed);
            assert_eq!(s.form(), form);
            for &v in &[0.0, 0.3e-3, 1.7e-3] {
                let (t, d) = b.eval(v);
                let (t_s, d_s) = s.eval(v / speed);
                let (t_want, d_want) = (t / force, d * speed / force);
                assert!(
                    (t_s - t_want).abs() <= 1e-14 * t_want.abs().max(1.0),
                    "{form}"
                );
                assert!(
                    (d_s - d_want).abs() <= 1e-13 * d_want.abs().max(1.0),
                    "{form}"
                );
            }
            // Back to physical units: the same parameters to round-off.
            let back = s.scaled(1.0 / force, 1.0 / speed);
            let ((p0, f0), (p1, f1)) = (b.slices(), back.slices());
            for (a, c) in p0.iter().chain(&f0).zip(p1.iter().chain(&f1)) {
                assert!(
                    (a - c).abs() <= 4.0 * f64::EPSILON * a.abs(),
                    "{form}: {a} vs {c}"
                );
            }
            // The mirror image: every force negated, speeds unchanged, and
            // mirroring twice is the identity.
            let m = b.mirrored();
            assert_eq!(m.mirrored(), b);
            assert_eq!(m.static_value(), -b.static_value());
            for &v in &[0.0, 0.05, 0.3, 1.7] {
                let (t, d) = b.eval(v);
                assert_eq!(m.eval(v), (-t, -d), "{form} mirrored at {v}");
            }
            // By name, as a model file holds them.
            let (fitted, fixed) = b.slices();
            let named: BTreeMap<String, f64> = form
                .fitted()
                .iter()
                .chain(form.fixed().iter())
                .zip(fitted.iter().chain(&fixed))
                .map(|(n, v)| (n.to_string(), *v))
                .collect();
            assert_eq!(Branch::from_params(form, &named).unwrap(), b);
            let mut missing = named.clone();
            let last = form.params()[form.params().len() - 1];
            missing.remove(last);
            let e = Branch::from_params(form, &missing).unwrap_err();
            assert!(e.to_string().contains(last), "{e}");
            let e = Branch::from_slices(form, &fitted[1..], &fixed).unwrap_err();
            assert!(e.to_string().contains("fitted"), "{e}");
            assert!(b.validate("positive").is_ok());
            assert!(s.validate("positive").is_ok());
        }
        let e = stribeck::branch(1.0, 0.7, 0.0)
            .validate("negative")
            .unwrap_err();
        assert!(e.to_string().contains("negative.vs"), "{e}");
        let e = coulomb_viscous::branch(1.0, f64::NAN)
            .validate("positive")
            .unwrap_err();
        assert!(e.to_string().contains("positive.cv"), "{e}");
        assert_eq!(coulomb_viscous::branch(0.4, 2.0).static_value(), 0.4);
    }

    #[test]
    fn every_form_simulates_on_a_block_only_rig() {
        use crate::model::{Contact, Conventions, Model, Params, RigKind};
        use crate::simulate::{EventKind, EventLog, Settings, Simulator};
        // ẋ2 = −x1 + T on the block-only rig: the block sticks while
        // |x1| ≤ the static value, breaks away exactly there (the force
        // needed is x1), slips, and sticks again when x2 = vb.
        let vb = 0.05;
        for b in every_form() {
            let form = b.form();
            let law = Asymmetric::new(b, b.mirrored());
            let params = Params {
                vb,
                ..Params::default()
            };
            let model = Model::with_law(
                params,
                law,
                RigKind::BlockOnly,
                Conventions::Derived,
                Contact::Unilateral,
            )
            .unwrap();
            let settings = Settings {
                t_end: 300.0,
                rtol: 1e-10,
                atol: 1e-13,
                ..Settings::default()
            };
            let mut sim = Simulator::new(model, &[0.0, vb], 0.0, settings).unwrap();
            let mut log = EventLog::from(0.0);
            sim.run(&mut log).unwrap();
            // The breakaway level: the static value, or the kinetic force at
            // zero speed where that is larger (the simulator's Filippov
            // reading; the double exponential here has T(0) = 1 > ts).
            let ts = b.static_value().max(b.eval(0.0).0);
            let of = |kind| {
                log.events
                    .iter()
                    .filter(|e| e.kind == kind)
                    .copied()
                    .collect::<Vec<_>>()
            };
            let breakaways = of(EventKind::StickToSlip);
            let sticks = of(EventKind::SlipToStick);
            assert!(!breakaways.is_empty(), "{form}: never slipped");
            for e in &breakaways {
                // Hénon's step lands on the affine guard x1 = ts to round-off.
                assert!(
                    (e.state[0] - ts).abs() < 1e-9,
                    "{form}: breakaway at {}",
                    e.state[0]
                );
            }
            for e in &sticks {
                assert!((e.state[1] - vb).abs() < 1e-12);
                // Sticks again inside the band, below the breakaway point.
                assert!(
                    e.state[0] < ts && e.state[0] > -ts,
                    "{form}: sticks at {}",
                    e.state[0]
                );
            }
            if let Some((tc, cv)) = coulomb_viscous::parts(&b) {
                // Velocity strengthening: one breakaway, then slip damped by
                // cv into steady sliding at x1 = tc + cv·vb, x2 = 0 (decay
                // e^(−cv·τ/2) ≈ 3e-20 by τ = 300).
                assert_eq!((breakaways.len(), sticks.len()), (1, 0), "{form}");
                let s = sim.state();
                assert!(
                    (s[0] - (tc + cv * vb)).abs() < 1e-8 && s[1].abs() < 1e-8,
                    "{form}: {s:?}"
                );
            } else {
                // Velocity weakening: sustained, periodic stick-slip; the
                // late breakaway intervals agree to the tolerance.
                assert!(
                    breakaways.len() >= 5,
                    "{form}: {} breakaways",
                    breakaways.len()
                );
                let k = breakaways.len();
                let i1 = breakaways[k - 1].t - breakaways[k - 2].t;
                let i2 = breakaways[k - 2].t - breakaways[k - 3].t;
                assert!(
                    (i1 - i2).abs() < 1e-6 * i1,
                    "{form}: intervals {i1} and {i2}"
                );
            }
        }
    }

    #[test]
    fn a_static_limit_given_apart_sets_the_stick_band_and_is_checked() {
        let curve = negative_slope::branch(0.8, 2.0);
        let mut law = Asymmetric::new(curve, curve.mirrored());
        let band = law.stick_band(1.0);
        assert_eq!((band.lower, band.upper), (-0.8, 0.8));
        law.static_limits = [Some(1.0), None];
        let band = law.stick_band(1.0);
        assert_eq!((band.lower, band.upper), (-0.8, 1.0));
        // Slipping, the curve is unchanged: 0.8/(1 + 2·0.5) at v = 0.5.
        assert_eq!(law.kinetic(Direction::Positive, 0.5, 1.0).value, 0.4);
        assert!(law.validate().is_ok());
        // Scaled with the forces, not the speeds.
        let s = law.scaled(2.0, 10.0);
        assert_eq!(s.static_limits, [Some(0.5), None]);
        assert_eq!((s.upper(), s.lower()), (0.5, -0.4));
        // A limit below the kinetic force at zero slip, of the wrong sign
        // or not finite is refused, naming it.
        for (bad, upper) in [
            (Some(0.7), true),
            (Some(0.9), false),
            (Some(f64::NAN), true),
        ] {
            let mut l = law;
            l.static_limits = if upper { [bad, None] } else { [None, bad] };
            let e = l.validate().unwrap_err().to_string();
            let name = if upper { "positive" } else { "negative" };
            assert!(e.contains(&format!("{name}.static_limit")), "{e}");
        }
    }
}
