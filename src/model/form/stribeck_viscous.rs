//! `stribeck-viscous`: T = td + (ts − td)·exp(−v/vs) + cv·v, the static
//! friction map of motion control (Armstrong-Hélouvry, Dupont and Canudas
//! de Wit, Automatica 30(7), 1994): Stribeck's fall from the static value
//! to the Coulomb level, then the lubricant's viscous rise.

use super::{Dim, Domain, Form, FormDef, Param, Role, Seed, SeedData};

/// The definition.
pub struct StribeckViscous;

/// The form.
pub const FORM: Form = Form::of(&StribeckViscous);

const PARAMS: [Param; 4] = [
    Param::free(
        "ts",
        Dim::Force,
        Role::Static,
        "the force at v = 0; the static value",
    ),
    Param::free(
        "td",
        Dim::Force,
        Role::Level,
        "the Coulomb level the Stribeck term falls to",
    ),
    Param::bounded(
        "vs",
        Dim::Speed,
        Role::DecaySpeed,
        Domain::POSITIVE_SPEED,
        Domain::positive("a decay speed > 0"),
        "the Stribeck speed: the decay speed from ts to td (> 0)",
    ),
    Param::free(
        "cv",
        Dim::ForcePerSpeed,
        Role::Slope,
        "the viscous slope, the rise at speed",
    ),
];

/// The branch of these parameters.
pub fn branch(ts: f64, td: f64, vs: f64, cv: f64) -> crate::model::laws::Branch {
    crate::model::laws::Branch::new(FORM, &[ts, td, vs, cv])
}

impl FormDef for StribeckViscous {
    fn name(&self) -> &'static str {
        "stribeck-viscous"
    }
    fn formula(&self) -> &'static str {
        "td + (ts − td)·exp(−v/vs) + cv·v"
    }
    fn about(&self) -> &'static str {
        "The static friction map of motion control (Armstrong-Hélouvry et al., Automatica 1994): the Stribeck fall from the static value to the Coulomb level, plus viscous friction. For friction maps of constant-speed tests that fall and then rise with the speed; `auto` tries it on friction maps, not on slips (whose speeds rarely reach the viscous rise)."
    }
    fn params(&self) -> &'static [Param] {
        &PARAMS
    }
    #[inline]
    fn value(&self, p: &[f64], v: f64) -> f64 {
        p[1] + (p[0] - p[1]) * (-(v / p[2])).exp() + p[3] * v
    }
    #[inline]
    fn value_log_grad(&self, p: &[f64], v: f64, g: &mut [f64]) -> f64 {
        let (ts, td, vs, cv) = (p[0], p[1], p[2], p[3]);
        let x = v / vs;
        let e = (-x).exp();
        g[0] = e;
        g[1] = -(-x).exp_m1();
        g[2] = (ts - td) * super::x_exp(e, x);
        g[3] = v;
        td + (ts - td) * e + cv * v
    }
    #[inline]
    fn eval(&self, p: &[f64], v: f64) -> (f64, f64) {
        let (ts, td, vs, cv) = (p[0], p[1], p[2], p[3]);
        let e = (-(v / vs)).exp();
        (td + (ts - td) * e + cv * v, -(ts - td) * e / vs + cv)
    }
    fn seeds(&self, s: &SeedData) -> Vec<Vec<Seed>> {
        // The decay speed is the only nonlinear parameter, as Stribeck's.
        super::stribeck::Stribeck.seeds(s)
    }
    fn simpler(&self) -> Option<Form> {
        Some(super::stribeck::FORM)
    }
    fn start_through(&self, t0: f64, t1: f64, vmax: f64) -> Option<Vec<f64>> {
        Some(vec![t0, t1, vmax / 3.0, 0.0])
    }
    fn auto_candidate(&self) -> bool {
        false
    }
    fn map_candidate(&self) -> bool {
        true
    }
}
