//! `stribeck-shape`: T = td + (ts − td)·exp(−(v/vs)^delta), the Stribeck
//! curve with a shape exponent (Armstrong-Hélouvry, Dupont and Canudas de
//! Wit, Automatica 30(7), 1994; the static curve of LuGre, Canudas de Wit
//! et al., IEEE TAC 40(3), 1995, with δ = 2 a Gaussian fall).

use super::{Dim, Domain, Form, FormDef, Param, Role, Seed, SeedData};

/// The definition.
pub struct StribeckShape;

/// The form.
pub const FORM: Form = Form::of(&StribeckShape);

const PARAMS: [Param; 4] = [
    super::stribeck::PARAMS[0],
    super::stribeck::PARAMS[1],
    Param::bounded(
        "vs",
        Dim::Speed,
        Role::DecaySpeed,
        Domain::POSITIVE_SPEED,
        Domain::positive("a decay speed > 0"),
        "the Stribeck speed: where the fall from ts to td is 63 % done (> 0)",
    ),
    Param::bounded(
        "delta",
        Dim::Dimensionless,
        Role::Shape,
        Domain::positive("a positive exponent"),
        Domain::positive("a shape exponent > 0"),
        "the shape exponent: 1 is `stribeck`'s exponential, 2 a Gaussian fall (fitted within 0.5–5)",
    ),
];

/// The branch of these parameters.
pub fn branch(ts: f64, td: f64, vs: f64, delta: f64) -> crate::model::laws::Branch {
    crate::model::laws::Branch::new(FORM, &[ts, td, vs, delta])
}

/// (v/vs)^δ.
#[inline]
fn power(v: f64, vs: f64, delta: f64) -> f64 {
    (v / vs).powf(delta)
}

impl FormDef for StribeckShape {
    fn name(&self) -> &'static str {
        "stribeck-shape"
    }
    fn formula(&self) -> &'static str {
        "td + (ts − td)·exp(−(v/vs)^delta)"
    }
    fn about(&self) -> &'static str {
        "The Stribeck curve with a shape exponent (Armstrong-Hélouvry et al., Automatica 1994; LuGre's static curve, Canudas de Wit et al., IEEE TAC 1995): from the static value to a kinetic level, as fast as the exponent says. For friction maps of constant-speed tests whose fall is not exponential; `auto` tries it on friction maps, not on slips (whose speeds rarely show the fall's shape)."
    }
    fn params(&self) -> &'static [Param] {
        &PARAMS
    }
    #[inline]
    fn value(&self, p: &[f64], v: f64) -> f64 {
        p[1] + (p[0] - p[1]) * (-power(v, p[2], p[3])).exp()
    }
    #[inline]
    fn value_log_grad(&self, p: &[f64], v: f64, g: &mut [f64]) -> f64 {
        let (ts, td, vs, delta) = (p[0], p[1], p[2], p[3]);
        let u = power(v, vs, delta);
        let e = (-u).exp();
        g[0] = e;
        // 1 − e without cancellation at small (v/vs)^δ.
        g[1] = -(-u).exp_m1();
        // ∂u/∂ln vs = −δ·u and ∂u/∂ln δ = δ·u·ln(v/vs), with u·ln → 0 at v = 0.
        let ue = super::x_exp(e, u);
        g[2] = (ts - td) * delta * ue;
        g[3] = if v > 0.0 {
            -(ts - td) * delta * ue * (v / vs).ln()
        } else {
            0.0
        };
        td + (ts - td) * e
    }
    #[inline]
    fn eval(&self, p: &[f64], v: f64) -> (f64, f64) {
        let (ts, td, vs, delta) = (p[0], p[1], p[2], p[3]);
        let u = power(v, vs, delta);
        let e = (-u).exp();
        // At v = 0 the slope of an exponent below 1 is infinite: it is
        // taken 1e-9·vs above (finite, steeper than any the data resolve;
        // exact for δ = 1, 0 for δ > 1 as the limit).
        let at = v.max(1e-9 * vs);
        let slope = -(ts - td) * e * delta * power(at, vs, delta) / at;
        (td + (ts - td) * e, slope)
    }
    fn seeds(&self, s: &SeedData) -> Vec<Vec<Seed>> {
        // Stribeck's decay speeds, each with a few exponents.
        let mut out = Vec::new();
        for speed in super::stribeck::Stribeck.seeds(s) {
            for delta in [0.7, 1.0, 1.5, 2.5] {
                let mut seed = speed.clone();
                seed.push(Seed::Value(delta));
                out.push(seed);
            }
        }
        out
    }
    fn simpler(&self) -> Option<Form> {
        Some(super::stribeck::FORM)
    }
    fn start_through(&self, t0: f64, t1: f64, vmax: f64) -> Option<Vec<f64>> {
        Some(vec![t0, t1, vmax / 3.0, 1.0])
    }
    fn auto_candidate(&self) -> bool {
        false
    }
    fn map_candidate(&self) -> bool {
        true
    }
}
