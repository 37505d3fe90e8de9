//! `double-exponential`: T = ts + a1·exp(−(v − v0)/t1) + a2·exp(−(v − v0)/t2),
//! the paper's T− (Eq. 7 with its lost `exp` restored), with `v0` fixed at
//! the smallest speed fitted and 0 < t1 < t2.

use super::{Bound, Dim, Domain, FixedBy, Form, FormDef, Param, Role, Seed, SeedData};

/// The definition.
pub struct DoubleExponential;

/// The form.
pub const FORM: Form = Form::of(&DoubleExponential);

const DECAY: Domain = Domain::POSITIVE_SPEED;
const DECAY_PHYSICAL: Domain = Domain::positive("a decay speed > 0");

const PARAMS: [Param; 6] = [
    Param::free(
        "ts",
        Dim::Force,
        Role::Static,
        "the limit as v grows; the static value",
    ),
    Param::free(
        "a1",
        Dim::Force,
        Role::Amplitude,
        "amplitude of the faster decay, at v = v0",
    ),
    Param::bounded(
        "t1",
        Dim::Speed,
        Role::DecaySpeed,
        DECAY,
        DECAY_PHYSICAL,
        "decay speed of the first term (> 0)",
    ),
    Param::free(
        "a2",
        Dim::Force,
        Role::Amplitude,
        "amplitude of the slower decay, at v = v0",
    ),
    Param::bounded(
        "t2",
        Dim::Speed,
        Role::DecaySpeed,
        DECAY,
        DECAY_PHYSICAL,
        "decay speed of the second term (> 0)",
    ),
    Param::bounded(
        "v0",
        Dim::Speed,
        Role::Fixed(FixedBy::SmallestSpeed),
        Domain {
            bound: Bound::NonNegative,
            expected: "a speed ≥ 0",
        },
        Domain {
            bound: Bound::NonNegative,
            expected: "a speed ≥ 0",
        },
        "the smallest slip speed in the branch's data",
    ),
];

/// The branch of these parameters.
pub fn branch(ts: f64, a1: f64, t1: f64, a2: f64, t2: f64, v0: f64) -> crate::model::laws::Branch {
    crate::model::laws::Branch::new(FORM, &[ts, a1, t1, a2, t2, v0])
}

impl FormDef for DoubleExponential {
    fn name(&self) -> &'static str {
        "double-exponential"
    }
    fn formula(&self) -> &'static str {
        "ts + a1·exp(−(v − v0)/t1) + a2·exp(−(v − v0)/t2)"
    }
    fn about(&self) -> &'static str {
        "The seed paper's negative branch (Eq. 7, its lost `exp` restored): two decays from the smallest speed fitted, the faster reported as term 1. `A·exp(v0/t)` is one parameter, so `v0` is fixed by the data."
    }
    fn params(&self) -> &'static [Param] {
        &PARAMS
    }
    #[inline]
    fn value(&self, p: &[f64], v: f64) -> f64 {
        let (ts, a1, t1, a2, t2, v0) = (p[0], p[1], p[2], p[3], p[4], p[5]);
        ts + a1 * (-(v - v0) / t1).exp() + a2 * (-(v - v0) / t2).exp()
    }
    #[inline]
    fn value_log_grad(&self, p: &[f64], v: f64, g: &mut [f64]) -> f64 {
        let (ts, a1, t1, a2, t2, v0) = (p[0], p[1], p[2], p[3], p[4], p[5]);
        let x1 = (v - v0) / t1;
        let x2 = (v - v0) / t2;
        let e1 = (-x1).exp();
        let e2 = (-x2).exp();
        g[0] = 1.0;
        g[1] = e1;
        g[2] = a1 * super::x_exp(e1, x1);
        g[3] = e2;
        g[4] = a2 * super::x_exp(e2, x2);
        ts + a1 * e1 + a2 * e2
    }
    #[inline]
    fn eval(&self, p: &[f64], v: f64) -> (f64, f64) {
        let (ts, a1, t1, a2, t2, v0) = (p[0], p[1], p[2], p[3], p[4], p[5]);
        let e1 = a1 * (-(v - v0) / t1).exp();
        let e2 = a2 * (-(v - v0) / t2).exp();
        (ts + e1 + e2, -e1 / t1 - e2 / t2)
    }
    fn seeds(&self, s: &SeedData) -> Vec<Vec<Seed>> {
        let mut out = Vec::new();
        let ratios = [0.01, 0.03, 0.1, 0.3, 1.0, 3.0];
        for (i, &r1) in ratios.iter().enumerate() {
            for &r2 in &ratios[i + 1..] {
                out.push(vec![
                    Seed::Value(r1 * s.decay_scale),
                    Seed::Value(r2 * s.decay_scale),
                ]);
            }
        }
        if let Some(v63) = s.v63 {
            let t = (v63 - s.origin).max(1e-3 * s.decay_scale);
            out.push(vec![Seed::Value(t / 3.0), Seed::Value(3.0 * t)]);
        }
        out
    }
    fn canonical_swaps(&self, fitted: &[f64]) -> &'static [(usize, usize)] {
        // Report the faster decay as term 1.
        if fitted[2] > fitted[4] {
            &[(1, 3), (2, 4)]
        } else {
            &[]
        }
    }
    fn simpler(&self) -> Option<Form> {
        Some(super::stribeck::FORM)
    }
    fn refixed(&self, p: &[f64], fixed: &[f64]) -> Vec<f64> {
        // The amplitudes move with the origin: a·e^(−Δv0/t).
        let dv0 = fixed[0] - p[5];
        vec![
            p[0],
            p[1] * (-dv0 / p[2]).exp(),
            p[2],
            p[3] * (-dv0 / p[4]).exp(),
            p[4],
            fixed[0],
        ]
    }
}
