//! `lugre`: the LuGre law (Canudas de Wit, Olsson, Åström and Lischinsky,
//! IEEE Trans. Automatic Control 40(3), 1995).
//!
//! dz/dt = v − σ0·|v|·z / g(v),  F = σ0·z + σ1·dz/dt + σ2·v,
//! with g(v) the static curve s(v) of the direction of v. At a constant
//! speed over an interval the bristle equation is linear with constant
//! coefficients: z relaxes to z∞ = sgn(v)·g/σ0 at the rate σ0·|v|/g, which
//! [`LuGre::step`] solves exactly.

use super::{DynParam, Dynamic, DynamicDef, Kind, Rates};

/// The definition.
pub struct LuGre;

/// The law.
pub const LAW: Dynamic = Dynamic::of(&LuGre);

impl DynamicDef for LuGre {
    fn name(&self) -> &'static str {
        "lugre"
    }
    fn formula(&self) -> &'static str {
        "dz/dt = v − σ0·|v|·z/g(v);  F = σ0·z + σ1·dz/dt + σ2·v;  g(v) = s(v), the static curve"
    }
    fn about(&self) -> &'static str {
        "The LuGre law (Canudas de Wit et al. 1995): bristles of stiffness σ0 and damping σ1 that deflect by z before the contact slides, with the static curve g(v) as their steady force; the standard of motion control. Presliding stiffness σ0, break-away displacement about g/σ0. σ2 (a viscous force acting at once) is fixed at 0 unless freed: at one sliding speed it is the static curve's level again."
    }
    fn params(&self, _elements: usize) -> Vec<DynParam> {
        vec![
            DynParam::fitted(
                "sigma0",
                Kind::Stiffness,
                "the bristles' stiffness: the slope of force against displacement from a relaxed contact (2·σ0 right after a reversal from sliding)",
            ),
            DynParam::fitted(
                "sigma1",
                Kind::Damping,
                "the bristles' damping (micro-viscous)",
            ),
            DynParam::fixed(
                "sigma2",
                Kind::Viscous,
                0.0,
                "the viscous coefficient, acting on the speed at once",
            ),
        ]
    }
    fn states(&self, _elements: usize) -> usize {
        1
    }
    fn state_names(&self, _elements: usize) -> Vec<String> {
        vec!["z_m".into()]
    }
    fn start(&self, p: &[f64], _s: f64, force: f64, state: &mut [f64]) -> f64 {
        state[0] = force / p[0];
        force
    }
    #[inline]
    fn step(&self, p: &[f64], s: f64, v: f64, dt: f64, state: &mut [f64]) -> f64 {
        let (s0, s1, s2) = (p[0], p[1], p[2]);
        let z = state[0];
        if v == 0.0 {
            return s0 * z;
        }
        let rate = s0 * v.abs() / s;
        let z_inf = v.signum() * s / s0;
        let z1 = z_inf + (z - z_inf) * (-rate * dt).exp();
        state[0] = z1;
        let zdot = v - rate * z1;
        s0 * z1 + s1 * zdot + s2 * v
    }
    fn rates(&self, p: &[f64], g: f64, dg: f64, v: f64, z: f64) -> Option<Rates> {
        let (s0, s1, s2) = (p[0], p[1], p[2]);
        // dz/dt = v − σ0·|v|·z/g(v), F = σ0·z + σ1·dz/dt + σ2·v.
        let rate = v - s0 * v.abs() * z / g;
        let sign = if v == 0.0 { 0.0 } else { v.signum() };
        let rate_dz = -s0 * v.abs() / g;
        let rate_dv = 1.0 - s0 * z * (sign / g - v.abs() * dg / (g * g));
        Some(Rates {
            rate,
            force: s0 * z + s1 * rate + s2 * v,
            rate_dv,
            rate_dz,
            force_dv: s1 * rate_dv + s2,
            force_dz: s0 + s1 * rate_dz,
        })
    }
    fn start_values(&self, _elements: usize, k: f64, _s: f64) -> Vec<f64> {
        // After a reversal from sliding the bristles are deflected the
        // other way (z = −g/σ0): the force's slope there is 2·σ0.
        vec![0.5 * k, 0.0, 0.0]
    }
}
