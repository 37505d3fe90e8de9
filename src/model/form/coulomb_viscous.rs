//! `coulomb-viscous`: T = tc + cv·v.

use super::{Dim, Form, FormDef, Param, Role};

/// The definition.
pub struct CoulombViscous;

/// The form.
pub const FORM: Form = Form::of(&CoulombViscous);

const PARAMS: [Param; 2] = [
    Param::free(
        "tc",
        Dim::Force,
        Role::Static,
        "the Coulomb force, at v = 0; the static value",
    ),
    Param::free("cv", Dim::ForcePerSpeed, Role::Slope, "the viscous slope"),
];

/// The branch of these parameters.
pub fn branch(tc: f64, cv: f64) -> crate::model::laws::Branch {
    crate::model::laws::Branch::new(FORM, &[tc, cv])
}

/// `(tc, cv)` of a branch of this form.
pub fn parts(b: &crate::model::laws::Branch) -> Option<(f64, f64)> {
    (b.form() == FORM).then(|| (b.params()[0], b.params()[1]))
}

impl FormDef for CoulombViscous {
    fn name(&self) -> &'static str {
        "coulomb-viscous"
    }
    fn formula(&self) -> &'static str {
        "tc + cv·v"
    }
    fn about(&self) -> &'static str {
        "Coulomb friction plus viscous damping: the driven rigs' default. Linear in its parameters: solved exactly."
    }
    fn params(&self) -> &'static [Param] {
        &PARAMS
    }
    #[inline]
    fn value(&self, p: &[f64], v: f64) -> f64 {
        p[0] + p[1] * v
    }
    #[inline]
    fn value_log_grad(&self, p: &[f64], v: f64, g: &mut [f64]) -> f64 {
        g[0] = 1.0;
        g[1] = v;
        p[0] + p[1] * v
    }
    #[inline]
    fn eval(&self, p: &[f64], v: f64) -> (f64, f64) {
        (p[0] + p[1] * v, p[1])
    }
}
