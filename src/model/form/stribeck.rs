//! `stribeck`: T = td + (ts − td)·exp(−v/vs), the seed's μ2 (Eq. 4) in
//! forces.

use super::{Dim, Domain, Form, FormDef, Param, Role, Seed, SeedData};

/// The definition.
pub struct Stribeck;

/// The form.
pub const FORM: Form = Form::of(&Stribeck);

/// The parameters (`ts` and `td` are also `stribeck-shape`'s).
pub(super) const PARAMS: [Param; 3] = [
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
        "the dynamic force, the limit as v grows",
    ),
    Param::bounded(
        "vs",
        Dim::Speed,
        Role::DecaySpeed,
        Domain::POSITIVE_SPEED,
        Domain::positive("a decay speed > 0"),
        "the Stribeck speed: the decay speed from ts to td (> 0)",
    ),
];

/// The branch of these parameters.
pub fn branch(ts: f64, td: f64, vs: f64) -> crate::model::laws::Branch {
    crate::model::laws::Branch::new(FORM, &[ts, td, vs])
}

impl FormDef for Stribeck {
    fn name(&self) -> &'static str {
        "stribeck"
    }
    fn formula(&self) -> &'static str {
        "td + (ts − td)·exp(−v/vs)"
    }
    fn about(&self) -> &'static str {
        "The seed's Stribeck-type law μ2 (Eq. 4) in forces: from the static value to a kinetic level, exponentially in the speed."
    }
    fn params(&self) -> &'static [Param] {
        &PARAMS
    }
    #[inline]
    fn value(&self, p: &[f64], v: f64) -> f64 {
        p[1] + (p[0] - p[1]) * (-(v / p[2])).exp()
    }
    #[inline]
    fn value_log_grad(&self, p: &[f64], v: f64, g: &mut [f64]) -> f64 {
        let (ts, td, vs) = (p[0], p[1], p[2]);
        let x = v / vs;
        let e = (-x).exp();
        g[0] = e;
        // 1 − e without cancellation at small v/vs.
        g[1] = -(-x).exp_m1();
        g[2] = (ts - td) * super::x_exp(e, x);
        td + (ts - td) * e
    }
    #[inline]
    fn eval(&self, p: &[f64], v: f64) -> (f64, f64) {
        let (ts, td, vs) = (p[0], p[1], p[2]);
        let e = (-(v / vs)).exp();
        (td + (ts - td) * e, -(ts - td) * e / vs)
    }
    fn seeds(&self, s: &SeedData) -> Vec<Vec<Seed>> {
        let mut out = Vec::new();
        if let Some(v63) = s.v63.filter(|v| *v > 0.0) {
            out.push(vec![Seed::Value(v63)]);
        }
        for r in [1e-3, 3e-3, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0] {
            out.push(vec![Seed::Value(r * s.vmax)]);
        }
        out
    }
    fn simpler(&self) -> Option<Form> {
        Some(super::linear::FORM)
    }
    fn start_through(&self, t0: f64, t1: f64, vmax: f64) -> Option<Vec<f64>> {
        Some(vec![t0, t1, vmax / 3.0])
    }
}
