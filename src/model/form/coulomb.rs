//! `coulomb`: T = tc, a constant sliding force.

use super::{Dim, Form, FormDef, Param, Role};

/// The definition.
pub struct Coulomb;

/// The form.
pub const FORM: Form = Form::of(&Coulomb);

const PARAMS: [Param; 1] = [Param::free(
    "tc",
    Dim::Force,
    Role::Static,
    "the Coulomb force, the same at every speed",
)];

/// The branch of this force.
pub fn branch(tc: f64) -> crate::model::laws::Branch {
    crate::model::laws::Branch::new(FORM, &[tc])
}

impl FormDef for Coulomb {
    fn name(&self) -> &'static str {
        "coulomb"
    }
    fn formula(&self) -> &'static str {
        "tc"
    }
    fn about(&self) -> &'static str {
        "A constant sliding force (Coulomb 1785): the static curve of a dynamic law fitted to a recording that slides at one speed (a reciprocating tribometer), where no speed dependence can be told. Not tried by `auto` on slips or maps, whose speeds vary."
    }
    fn params(&self) -> &'static [Param] {
        &PARAMS
    }
    #[inline]
    fn value(&self, p: &[f64], _v: f64) -> f64 {
        p[0]
    }
    #[inline]
    fn value_log_grad(&self, p: &[f64], _v: f64, g: &mut [f64]) -> f64 {
        g[0] = 1.0;
        p[0]
    }
    #[inline]
    fn eval(&self, p: &[f64], _v: f64) -> (f64, f64) {
        (p[0], 0.0)
    }
    fn auto_candidate(&self) -> bool {
        false
    }
}
