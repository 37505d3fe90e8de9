//! `negative-slope`: T = ts/(1 + gamma·v), the seed's μ1 (Eq. 3) in forces.

use super::{Bound, Dim, Domain, Form, FormDef, Param, Role, Seed, SeedData};

/// The definition.
pub struct NegativeSlope;

/// The form.
pub const FORM: Form = Form::of(&NegativeSlope);

const PARAMS: [Param; 2] = [
    Param::free(
        "ts",
        Dim::Force,
        Role::Static,
        "the force at v = 0; the static value",
    ),
    Param::bounded(
        "gamma",
        Dim::InverseSpeed,
        Role::PoleRate,
        Domain::ANY,
        Domain {
            bound: Bound::NonNegative,
            expected: "γ ≥ 0 (a negative γ puts a pole at v = −1/γ)",
        },
        "how fast the force falls with speed",
    ),
];

/// The branch of these parameters.
pub fn branch(ts: f64, gamma: f64) -> crate::model::laws::Branch {
    crate::model::laws::Branch::new(FORM, &[ts, gamma])
}

impl FormDef for NegativeSlope {
    fn name(&self) -> &'static str {
        "negative-slope"
    }
    fn formula(&self) -> &'static str {
        "ts/(1 + gamma·v)"
    }
    fn about(&self) -> &'static str {
        "The seed's negative-slope law μ1 (Eq. 3) in forces: velocity weakening without a floor. A negative `gamma` puts a pole at v = −1/γ: the fit keeps γ·vmax > −0.999 over its data."
    }
    fn params(&self) -> &'static [Param] {
        &PARAMS
    }
    #[inline]
    fn value(&self, p: &[f64], v: f64) -> f64 {
        p[0] * (1.0 / (1.0 + p[1] * v))
    }
    #[inline]
    fn value_log_grad(&self, p: &[f64], v: f64, g: &mut [f64]) -> f64 {
        let d = 1.0 / (1.0 + p[1] * v);
        g[0] = d;
        g[1] = -p[0] * v * d * d;
        p[0] * d
    }
    #[inline]
    fn eval(&self, p: &[f64], v: f64) -> (f64, f64) {
        let d = 1.0 / (1.0 + p[1] * v);
        (p[0] * d, -p[0] * p[1] * d * d)
    }
    fn seeds(&self, s: &SeedData) -> Vec<Vec<Seed>> {
        let mut out = Vec::new();
        // ts/(1 + γ·v) through the low- and high-speed means.
        let den = s.high * s.v_high - s.low * s.v_low;
        let gamma = (s.low - s.high) / den;
        if gamma.is_finite() {
            out.push(vec![Seed::Value(gamma)]);
        }
        for u in [-0.9, -0.5, 0.0, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 1000.0] {
            out.push(vec![Seed::Internal(u)]);
        }
        out
    }
    fn simpler(&self) -> Option<Form> {
        Some(super::linear::FORM)
    }
    fn start_through(&self, t0: f64, t1: f64, vmax: f64) -> Option<Vec<f64>> {
        Some(vec![t0, ((t0 / t1 - 1.0) / vmax).max(-0.5 / vmax)])
    }
}
