//! `dahl`: the Dahl law (Dahl, "A solid friction model", Aerospace Corp.
//! TOR-0158(3107-18)-1, 1968).
//!
//! dF/dx = σ0·|1 − F·sgn(v)/Fc|^α·sgn(1 − F·sgn(v)/Fc), with Fc the static
//! curve s(v) of the direction of v. Along a travel d = |Δx| in one
//! direction, u = 1 − F·sgn(v)/Fc obeys du/dd = −(σ0/Fc)·|u|^α·sgn u, whose
//! solution is closed: u = u0·exp(−σ0·d/Fc) for α = 1, and
//! |u|^(1−α) = |u0|^(1−α) − (1−α)·σ0·d/Fc otherwise (reaching 0 in a finite
//! travel for α < 1).

use super::{DynParam, Dynamic, DynamicDef, Kind};

/// The definition.
pub struct Dahl;

/// The law.
pub const LAW: Dynamic = Dynamic::of(&Dahl);

/// |u| after a travel `d` from |u0| = `u0`, for `kappa` = σ0/Fc.
#[inline]
pub fn decay(u0: f64, kappa: f64, alpha: f64, d: f64) -> f64 {
    if u0 == 0.0 {
        return 0.0;
    }
    if (alpha - 1.0).abs() < 1e-12 {
        return u0 * (-kappa * d).exp();
    }
    let e = 1.0 - alpha;
    let w = u0.powf(e) - e * kappa * d;
    if e > 0.0 && w <= 0.0 {
        0.0
    } else {
        w.powf(1.0 / e)
    }
}

impl DynamicDef for Dahl {
    fn name(&self) -> &'static str {
        "dahl"
    }
    fn formula(&self) -> &'static str {
        "dF/dx = σ0·|1 − F·sgn(v)/Fc|^α·sgn(1 − F·sgn(v)/Fc);  Fc = s(v), the static curve"
    }
    fn about(&self) -> &'static str {
        "The Dahl law (Dahl 1968): the force is a function of the travel since the last reversal, rising with slope σ0 from rest (σ0·2^α after a reversal from sliding) to the sliding level Fc; α shapes the approach (α = 1: exponential, break-away displacement about 3·Fc/σ0). Rate-independent hysteresis: no damping, no Stribeck effect in presliding."
    }
    fn params(&self, _elements: usize) -> Vec<DynParam> {
        vec![
            DynParam::fitted(
                "sigma0",
                Kind::Stiffness,
                "the presliding stiffness: the slope of force against displacement from a relaxed contact (σ0·2^α right after a reversal from sliding)",
            ),
            DynParam::fitted(
                "alpha",
                Kind::Exponent,
                "the shape exponent of the approach to the sliding level",
            ),
        ]
    }
    fn states(&self, _elements: usize) -> usize {
        1
    }
    fn state_names(&self, _elements: usize) -> Vec<String> {
        vec!["f_n".into()]
    }
    fn start(&self, _p: &[f64], _s: f64, force: f64, state: &mut [f64]) -> f64 {
        state[0] = force;
        force
    }
    #[inline]
    fn step(&self, p: &[f64], s: f64, v: f64, dt: f64, state: &mut [f64]) -> f64 {
        if v == 0.0 {
            return state[0];
        }
        let sg = v.signum();
        let u0 = 1.0 - state[0] * sg / s;
        let u = u0.signum() * decay(u0.abs(), p[0] / s, p[1], (v * dt).abs());
        state[0] = sg * s * (1.0 - u);
        state[0]
    }
    fn start_values(&self, _elements: usize, k: f64, _s: f64) -> Vec<f64> {
        // After a reversal from sliding (F = −Fc) the slope is σ0·2^α.
        vec![0.5 * k, 1.0]
    }
}
