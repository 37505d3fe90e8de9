//! `linear`: T = ts − v·(ts − tmin)/vmax, the paper's T+ (Eq. 6), with
//! `vmax` fixed at the largest speed fitted.

use super::{Dim, Domain, FixedBy, Form, FormDef, Param, Role};

/// The definition.
pub struct Linear;

/// The form.
pub const FORM: Form = Form::of(&Linear);

const PARAMS: [Param; 3] = [
    Param::free(
        "ts",
        Dim::Force,
        Role::Static,
        "the force at v = 0; the static value",
    ),
    Param::free("tmin", Dim::Force, Role::Level, "the force at v = vmax"),
    Param::bounded(
        "vmax",
        Dim::Speed,
        Role::Fixed(FixedBy::LargestSpeed),
        Domain::POSITIVE_SPEED,
        Domain::positive("a speed > 0"),
        "the largest slip speed in the branch's data",
    ),
];

/// The branch of these parameters.
pub fn branch(ts: f64, tmin: f64, vmax: f64) -> crate::model::laws::Branch {
    crate::model::laws::Branch::new(FORM, &[ts, tmin, vmax])
}

impl FormDef for Linear {
    fn name(&self) -> &'static str {
        "linear"
    }
    fn formula(&self) -> &'static str {
        "ts − v·(ts − tmin)/vmax"
    }
    fn about(&self) -> &'static str {
        "The seed paper's positive branch (Eq. 6): a straight line from the static value down (or up) to `tmin` at the largest speed fitted. Linear in its fitted parameters: solved exactly."
    }
    fn params(&self) -> &'static [Param] {
        &PARAMS
    }
    #[inline]
    fn value(&self, p: &[f64], v: f64) -> f64 {
        let u = v / p[2];
        p[0] * (1.0 - u) + p[1] * u
    }
    #[inline]
    fn value_log_grad(&self, p: &[f64], v: f64, g: &mut [f64]) -> f64 {
        let u = v / p[2];
        g[0] = 1.0 - u;
        g[1] = u;
        // Exactly ts at v = 0 and tmin at v = vmax.
        p[0] * (1.0 - u) + p[1] * u
    }
    #[inline]
    fn eval(&self, p: &[f64], v: f64) -> (f64, f64) {
        let slope = -(p[0] - p[1]) / p[2];
        (p[0] + slope * v, slope)
    }
    fn refixed(&self, p: &[f64], fixed: &[f64]) -> Vec<f64> {
        // The same line through (0, ts) at another vmax.
        let (ts, tmin, vmax) = (p[0], p[1], p[2]);
        vec![ts, ts - fixed[0] * (ts - tmin) / vmax, fixed[0]]
    }
}
