//! `gms`: the generalized Maxwell-slip law (Al-Bender, Lampaert and
//! Swevers, IEEE Trans. Automatic Control 50(11), 2005; Lampaert,
//! Al-Bender and Swevers, IEEE TAC 48(10), 2003).
//!
//! N elements in parallel, each a spring of stiffness kᵢ carrying the force
//! Fᵢ and an equal share 1/N of the static curve s(v):
//! a sticking element follows the motion, dFᵢ/dt = kᵢ·v, until
//! |Fᵢ| reaches s(v)/N; a slipping one relaxes to the slip force,
//! dFᵢ/dt = sgn(v)·C·(1/N − Fᵢ/s(v)) with the static curve signed as v, and
//! sticks again when the motion reverses or stops. F = Σ Fᵢ + σ2·v. Each
//! element's equation is solved in closed form over an interval of
//! constant speed (a ramp to the slip force, then an exponential
//! relaxation at the rate C/s), so element switches inside an interval
//! are timed exactly. Equal shares with free stiffnesses: element i breaks
//! away after a travel s/(N·kᵢ), so N elements draw any concave virgin
//! curve with N corners.

use super::{DynParam, Dynamic, DynamicDef, Kind};

/// The definition.
pub struct Gms;

/// The law.
pub const LAW: Dynamic = Dynamic::of(&Gms);

impl DynamicDef for Gms {
    fn name(&self) -> &'static str {
        "gms"
    }
    fn formula(&self) -> &'static str {
        "stick: dFᵢ/dt = kᵢ·v until |Fᵢ| = s(v)/N;  slip: dFᵢ/dt = sgn(v)·C·(1/N − Fᵢ/s(v));  F = Σᵢ Fᵢ + σ2·v"
    }
    fn about(&self) -> &'static str {
        "The generalized Maxwell-slip law (Lampaert et al. 2003, Al-Bender et al. 2005): N elastic elements that each stick and slip, with an equal share of the static curve; the hysteresis with non-local memory of presliding (each element remembers its own reversal). Element stiffnesses k1…kN; the slip rate C (fixed at ∞ unless freed: an element slips at once, Maxwell-slip) and σ2 (fixed at 0 unless freed)."
    }
    fn has_elements(&self) -> bool {
        true
    }
    fn params(&self, elements: usize) -> Vec<DynParam> {
        let mut out: Vec<DynParam> = (1..=elements)
            .map(|i| {
                DynParam::fitted(
                    &format!("k{i}"),
                    Kind::Stiffness,
                    &format!("element {i}'s stiffness (its break-away travel is s/(N·k{i}))"),
                )
            })
            .collect();
        out.push(DynParam::fixed(
            "c",
            Kind::Rate,
            f64::INFINITY,
            "the slip rate: how fast a slipping element's force reaches its share of the static curve (∞ unless freed: elements slip at once, the Maxwell-slip limit)",
        ));
        out.push(DynParam::fixed(
            "sigma2",
            Kind::Viscous,
            0.0,
            "the viscous coefficient, acting on the speed at once",
        ));
        out
    }
    fn states(&self, elements: usize) -> usize {
        2 * elements
    }
    fn state_names(&self, elements: usize) -> Vec<String> {
        (1..=elements)
            .flat_map(|i| [format!("f{i}_n"), format!("slip{i}")])
            .collect()
    }
    fn start(&self, p: &[f64], s: f64, force: f64, state: &mut [f64]) -> f64 {
        // The force spread as the virgin curve would carry it: the stiffest
        // elements first (they break away first), the rest by stiffness.
        let n = state.len() / 2;
        let lim = s / n as f64;
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| p[b].total_cmp(&p[a]));
        let mut left = force;
        for (rank, &i) in order.iter().enumerate() {
            let rest = (n - rank) as f64;
            let f = (left / rest).clamp(-lim, lim);
            state[2 * i] = f;
            state[2 * i + 1] = 0.0;
            left -= f;
        }
        force - left
    }
    #[inline]
    fn step(&self, p: &[f64], s: f64, v: f64, dt: f64, state: &mut [f64]) -> f64 {
        let n = state.len() / 2;
        let (c, sigma2) = (p[n], p[n + 1]);
        let lim = s / n as f64;
        let sg = v.signum();
        let relax = c / s;
        let mut total = 0.0;
        for i in 0..n {
            let (k, f, mode) = (p[i], state[2 * i], state[2 * i + 1]);
            if v == 0.0 {
                state[2 * i + 1] = 0.0;
                total += f;
                continue;
            }
            let mut f = f;
            let mut h = dt;
            let mut slipping = mode == sg;
            if !slipping {
                let ramped = f + k * v * h;
                if sg * ramped < lim {
                    f = ramped;
                } else {
                    // Reaches its slip force after τ, then slips.
                    let tau = ((sg * lim - f) / (k * v)).max(0.0);
                    if tau > 0.0 {
                        f = sg * lim;
                        h -= tau;
                    }
                    slipping = true;
                }
            }
            if slipping && h > 0.0 {
                let target = sg * lim;
                // An infinite rate (the Maxwell-slip limit) is at its
                // target at once (∞·h would be NaN for h = 0).
                f = if relax.is_finite() {
                    target + (f - target) * (-relax * h).exp()
                } else {
                    target
                };
            }
            state[2 * i] = f;
            state[2 * i + 1] = if slipping { sg } else { 0.0 };
            total += f;
        }
        total + sigma2 * v
    }
    fn start_values(&self, elements: usize, k: f64, _s: f64) -> Vec<f64> {
        // Stiffnesses spread over a decade either way, summing to k; the
        // slip rate at its fixed ∞ (a fit that frees it starts there, at
        // the largest value its coordinate allows).
        let n = elements as f64;
        let w: Vec<f64> = (0..elements)
            .map(|i| {
                10f64.powf(if elements > 1 {
                    1.0 - 2.0 * i as f64 / (n - 1.0)
                } else {
                    0.0
                })
            })
            .collect();
        let total: f64 = w.iter().sum();
        let mut out: Vec<f64> = w.iter().map(|wi| k * wi / total).collect();
        out.push(f64::INFINITY);
        out.push(0.0);
        out
    }
}
