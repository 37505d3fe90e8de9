//! Rate-and-state friction (Dieterich 1979, Ruina 1983): friction with
//! memory, in physical units.
//!
//! ```text
//! μ = μ0 + a·ln(v/v0) + Σᵢ bᵢ·ln(v0·θᵢ/Dcᵢ)                 (classic)
//! μ = a·asinh(v/(2·v0)·exp(Ψ/a)),  Ψ = μ0 + Σᵢ bᵢ·ln(v0·θᵢ/Dcᵢ)  (regularised)
//! dθᵢ/dt = 1 − |v|·θᵢ/Dcᵢ                                  (ageing, Dieterich)
//! dθᵢ/dt = −(|v|·θᵢ/Dcᵢ)·ln(|v|·θᵢ/Dcᵢ)                    (slip, Ruina)
//! ```
//!
//! with one or two state variables θᵢ (s). The regularised form (Rice,
//! Lapusta and Ranjith 2001) equals the classic one to within
//! exp(−2μ/a) wherever v is not tiny, and is defined at v = 0 (and odd in
//! v), so that sticks become creep; the classic form needs v > 0. At steady
//! sliding θᵢ = Dcᵢ/v and μss = μ0 + (a − Σbᵢ)·ln(v/v0): velocity weakening
//! when Σbᵢ > a.
//!
//! The equations are written in ψᵢ = ln(v0·θᵢ/Dcᵢ), which is of order one
//! where θᵢ spans decades (a hold of 1000 s after sliding at 1 µm/s over
//! Dc = 10 µm: θ from 10 s to 1010 s, ψ from 0 to 4.6):
//!
//! ```text
//! dψᵢ/dt = (v0/Dcᵢ)·exp(−ψᵢ) − |v|/Dcᵢ                      (ageing)
//! dψᵢ/dt = −(|v|/Dcᵢ)·(ψᵢ + ln(|v|/v0))                      (slip)
//! ```

use serde::{Deserialize, Serialize};

/// How a state variable evolves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Evolution {
    /// Dieterich's ageing law: the state grows while the contact is still.
    Ageing,
    /// Ruina's slip law: the state changes only with slip.
    Slip,
}

impl Evolution {
    pub fn name(self) -> &'static str {
        match self {
            Evolution::Ageing => "ageing",
            Evolution::Slip => "slip",
        }
    }
}

/// One state variable's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StateParams {
    /// The state's effect b (dimensionless).
    pub b: f64,
    /// The critical slip distance Dc (m).
    pub dc_m: f64,
}

/// A rate-and-state law.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RateState {
    /// The reference friction μ0 at v0 in steady state.
    pub mu0: f64,
    /// The direct effect a.
    pub a: f64,
    /// The reference speed v0 (m/s).
    pub v0_m_per_s: f64,
    /// One or two state variables.
    pub states: Vec<StateParams>,
    pub evolution: Evolution,
    /// The regularised form (defined at v = 0).
    pub regularised: bool,
}

/// Most state variables of a law.
pub const MAX_STATES: usize = 2;

/// Why a rate-and-state law is not one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RateStateError {
    #[error("rate-and-state `{name}` = {value}: expected {expected}")]
    Parameter {
        name: String,
        value: f64,
        expected: &'static str,
    },
    #[error("a rate-and-state law has 1 or 2 state variables, not {0}")]
    States(usize),
}

/// asinh(u·eˡ) without overflow of eˡ.
fn asinh_scaled(u: f64, l: f64) -> f64 {
    if u == 0.0 {
        return 0.0;
    }
    let log = u.abs().ln() + l;
    if log > 30.0 {
        // asinh(z) = ln(2z) + 1/(4z²) − …: the correction is below e⁻⁶⁰.
        u.signum() * (log + std::f64::consts::LN_2)
    } else {
        (u * l.exp()).asinh()
    }
}

impl RateState {
    /// Checks the parameters: a > 0, v0 > 0, each Dc > 0, finite b and μ0.
    ///
    /// # Errors
    /// [`RateStateError`] naming the parameter and what was expected.
    pub fn validate(&self) -> Result<(), RateStateError> {
        let bad = |name: &str, value: f64, expected| RateStateError::Parameter {
            name: name.to_string(),
            value,
            expected,
        };
        if !(1..=MAX_STATES).contains(&self.states.len()) {
            return Err(RateStateError::States(self.states.len()));
        }
        if !self.mu0.is_finite() {
            return Err(bad("mu0", self.mu0, "a finite number"));
        }
        if !(self.a.is_finite() && self.a > 0.0) {
            return Err(bad("a", self.a, "a > 0 (the direct effect)"));
        }
        if !(self.v0_m_per_s.is_finite() && self.v0_m_per_s > 0.0) {
            return Err(bad("v0_m_per_s", self.v0_m_per_s, "a speed > 0"));
        }
        for (i, s) in self.states.iter().enumerate() {
            if !s.b.is_finite() {
                return Err(bad(&format!("b{}", i + 1), s.b, "a finite number"));
            }
            if !(s.dc_m.is_finite() && s.dc_m > 0.0) {
                return Err(bad(&format!("dc{}_m", i + 1), s.dc_m, "a length > 0"));
            }
        }
        Ok(())
    }

    /// Σbᵢ.
    pub fn b_total(&self) -> f64 {
        self.states.iter().map(|s| s.b).sum()
    }

    /// Ψ = μ0 + Σ bᵢψᵢ.
    fn psi_total(&self, psi: &[f64]) -> f64 {
        self.mu0
            + self
                .states
                .iter()
                .zip(psi)
                .map(|(s, p)| s.b * p)
                .sum::<f64>()
    }

    /// ψᵢ of θᵢ.
    pub fn psi_of_theta(&self, i: usize, theta_s: f64) -> f64 {
        (self.v0_m_per_s * theta_s / self.states[i].dc_m).ln()
    }

    /// θᵢ of ψᵢ.
    pub fn theta_of_psi(&self, i: usize, psi: f64) -> f64 {
        self.states[i].dc_m / self.v0_m_per_s * psi.exp()
    }

    /// The steady state at speed v > 0: each ψᵢ = ln(v0/v).
    pub fn steady_psi(&self, v: f64) -> Vec<f64> {
        vec![(self.v0_m_per_s / v).ln(); self.states.len()]
    }

    /// The steady-state friction μss(v) = μ0 + (a − Σb)·ln(v/v0).
    pub fn steady_mu(&self, v: f64) -> f64 {
        self.mu0 + (self.a - self.b_total()) * (v / self.v0_m_per_s).ln()
    }

    /// The friction at speed v and states ψ (the classic form needs v > 0).
    pub fn mu(&self, v: f64, psi: &[f64]) -> f64 {
        let big = self.psi_total(psi);
        if self.regularised {
            self.a * asinh_scaled(v / (2.0 * self.v0_m_per_s), big / self.a)
        } else {
            big + self.a * (v / self.v0_m_per_s).ln()
        }
    }

    /// ∂μ/∂v and ∂μ/∂ψᵢ at (v, ψ).
    pub fn mu_derivatives(&self, v: f64, psi: &[f64]) -> (f64, [f64; MAX_STATES]) {
        let mut dpsi = [0.0; MAX_STATES];
        if self.regularised {
            let big = self.psi_total(psi);
            // z = v/(2v0)·e^{Ψ/a}; μ = a·asinh z; dμ/dz = a/√(1 + z²).
            let u = v / (2.0 * self.v0_m_per_s);
            let l = big / self.a;
            // a·z/√(1+z²) and a·(dz/dv)/√(1+z²), without overflow.
            let (ratio, dv) = if u.abs().ln() + l > 30.0 {
                (u.signum(), self.a / v.abs())
            } else {
                let z = u * l.exp();
                let root = (1.0 + z * z).sqrt();
                (z / root, self.a * l.exp() / (2.0 * self.v0_m_per_s) / root)
            };
            for (d, s) in dpsi.iter_mut().zip(&self.states) {
                *d = s.b * ratio;
            }
            (dv, dpsi)
        } else {
            for (d, s) in dpsi.iter_mut().zip(&self.states) {
                *d = s.b;
            }
            (self.a / v, dpsi)
        }
    }

    /// The speed at friction μ and states ψ (the law solved for v), with
    /// ∂v/∂μ and ∂v/∂ψᵢ.
    pub fn speed(&self, mu: f64, psi: &[f64]) -> (f64, f64, [f64; MAX_STATES]) {
        let big = self.psi_total(psi);
        let v0 = self.v0_m_per_s;
        let (v, dmu) = if self.regularised {
            // v = 2v0·sinh(μ/a)·e^{−Ψ/a} = v0·(e^{(μ−Ψ)/a} − e^{(−μ−Ψ)/a}).
            let p = ((mu - big) / self.a).exp();
            let m = ((-mu - big) / self.a).exp();
            (v0 * (p - m), v0 * (p + m) / self.a)
        } else {
            let v = v0 * ((mu - big) / self.a).exp();
            (v, v / self.a)
        };
        let mut dpsi = [0.0; MAX_STATES];
        for (d, s) in dpsi.iter_mut().zip(&self.states) {
            *d = -s.b * v / self.a;
        }
        (v, dmu, dpsi)
    }

    /// dψᵢ/dt at speed v, with ∂/∂ψᵢ and ∂/∂v.
    pub fn evolution(&self, i: usize, v: f64, psi: f64) -> (f64, f64, f64) {
        let dc = self.states[i].dc_m;
        let speed = v.abs();
        match self.evolution {
            Evolution::Ageing => {
                let heal = self.v0_m_per_s / dc * (-psi).exp();
                (heal - speed / dc, -heal, -v.signum() / dc)
            }
            Evolution::Slip => {
                if speed == 0.0 {
                    return (0.0, 0.0, 0.0);
                }
                let log = (speed / self.v0_m_per_s).ln();
                (
                    -speed / dc * (psi + log),
                    -speed / dc,
                    -v.signum() / dc * (psi + log + 1.0),
                )
            }
        }
    }

    /// The critical stiffness over normal force k_c/N = (Σb − a)/Dc of a
    /// quasi-static spring–slider with one state variable (Ruina 1983;
    /// Rice and Ruina 1983): steady sliding is stable above it. With two
    /// state variables, the one of the shorter Dc (an upper bound).
    pub fn critical_stiffness_per_m(&self) -> f64 {
        let dc = self
            .states
            .iter()
            .map(|s| s.dc_m)
            .fold(f64::INFINITY, f64::min);
        (self.b_total() - self.a) / dc
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(evolution: Evolution, regularised: bool) -> RateState {
        RateState {
            mu0: 0.6,
            a: 0.01,
            v0_m_per_s: 1e-6,
            states: vec![StateParams {
                b: 0.015,
                dc_m: 10e-6,
            }],
            evolution,
            regularised,
        }
    }

    #[test]
    fn the_steady_state_is_mu0_plus_a_minus_b_times_the_log_speed() {
        for regularised in [false, true] {
            let l = law(Evolution::Ageing, regularised);
            for v in [1e-7, 1e-6, 3e-5] {
                let psi = l.steady_psi(v);
                // The regularised form differs by O(e^{−2μ/a}) = e^{−120}.
                assert!((l.mu(v, &psi) - l.steady_mu(v)).abs() < 1e-14);
                for e in [Evolution::Ageing, Evolution::Slip] {
                    let l = law(e, regularised);
                    assert!(l.evolution(0, v, psi[0]).0.abs() < 1e-9 * v / 10e-6);
                }
                let (back, _, _) = l.speed(l.mu(v, &psi), &psi);
                assert!((back - v).abs() < 1e-12 * v);
            }
        }
    }

    #[test]
    fn derivatives_agree_with_differences() {
        for regularised in [false, true] {
            for e in [Evolution::Ageing, Evolution::Slip] {
                let l = law(e, regularised);
                let (v, psi) = (2.3e-6, [0.7]);
                let h = 1e-6;
                let (dv, dp) = l.mu_derivatives(v, &psi);
                let num_v = (l.mu(v * (1.0 + h), &psi) - l.mu(v * (1.0 - h), &psi)) / (2.0 * h * v);
                let num_p = (l.mu(v, &[psi[0] + h]) - l.mu(v, &[psi[0] - h])) / (2.0 * h);
                assert!((dv - num_v).abs() < 1e-6 * dv.abs(), "{dv} {num_v}");
                assert!((dp[0] - num_p).abs() < 1e-6 * dp[0].abs());
                let mu = 0.61;
                let (s, smu, sp) = l.speed(mu, &psi);
                let nmu = (l.speed(mu + h, &psi).0 - l.speed(mu - h, &psi).0) / (2.0 * h);
                let np = (l.speed(mu, &[psi[0] + h]).0 - l.speed(mu, &[psi[0] - h]).0) / (2.0 * h);
                assert!((smu - nmu).abs() < 1e-6 * smu.abs() && s > 0.0);
                assert!((sp[0] - np).abs() < 1e-6 * sp[0].abs());
                let (_, dpsi, dvv) = l.evolution(0, v, psi[0]);
                let f = |v: f64, p: f64| l.evolution(0, v, p).0;
                let np = (f(v, psi[0] + h) - f(v, psi[0] - h)) / (2.0 * h);
                let nv = (f(v * (1.0 + h), psi[0]) - f(v * (1.0 - h), psi[0])) / (2.0 * h * v);
                assert!((dpsi - np).abs() < 1e-6 * dpsi.abs());
                assert!((dvv - nv).abs() < 1e-6 * dvv.abs());
            }
        }
    }

    #[test]
    fn the_regularised_law_is_odd_and_defined_at_rest() {
        let l = law(Evolution::Ageing, true);
        let psi = [1.3];
        assert_eq!(l.mu(0.0, &psi), 0.0);
        assert!((l.mu(-1e-6, &psi) + l.mu(1e-6, &psi)).abs() < 1e-15);
        // Far from rest it is the classic law.
        let c = law(Evolution::Ageing, false);
        assert!((l.mu(1e-6, &psi) - c.mu(1e-6, &psi)).abs() < 1e-15);
    }

    #[test]
    fn bad_parameters_are_named() {
        let mut l = law(Evolution::Slip, false);
        l.states[0].dc_m = 0.0;
        let e = l.validate().unwrap_err().to_string();
        assert!(e.contains("dc1_m") && e.contains("length > 0"), "{e}");
        l.states.clear();
        assert_eq!(l.validate(), Err(RateStateError::States(0)));
    }
}
