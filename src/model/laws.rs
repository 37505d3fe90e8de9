//! Friction laws behind one trait.
//!
//! All values are nondimensional: forces in units of the static limit
//! μ0·N0, velocities in units of L·ω (see `MODEL.md`). A law answers two
//! questions: the kinetic force during slip, and the band of forces the
//! contact can hold without slipping.
//!
//! - [`Mu1`]: the negative-slope law μ1(v) = 1/(1 + γ1·v) (seed Eq. 3).
//! - [`Mu2`]: the Stribeck-type law μ2(v) = μd/μ0 + (1 − μd/μ0)·exp(−γ2·v/(μ0 − μd)) (Eq. 4).
//! - [`Coulomb`]: constant kinetic coefficient μd/μ0 below the static one
//!   (the γ2 → ∞ limit of μ2); the textbook case with a closed-form cycle.
//! - [`Asymmetric`]: the measured law of Eq. 6–8, one [`Branch`] per slip
//!   direction, each with its own static value, forces independent of N.

use std::fmt::Debug;
use std::sync::Arc;

/// Direction of slip: the sign of `v_rel = vb − x2`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Slip {
    /// `v_rel > 0`: the belt runs ahead of the block (branch T+).
    Positive,
    /// `v_rel < 0` (branch T−).
    Negative,
}

impl Slip {
    /// +1 or −1.
    pub fn sign(self) -> f64 {
        match self {
            Slip::Positive => 1.0,
            Slip::Negative => -1.0,
        }
    }
}

/// A kinetic friction force and its partial derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinetic {
    /// Signed friction force on the block.
    pub value: f64,
    /// ∂value/∂speed, with speed = |v_rel|.
    pub d_speed: f64,
    /// ∂value/∂N.
    pub d_normal: f64,
}

/// The band of forces the contact holds while sticking, with the slopes of
/// its ends in the normal force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StickBand {
    pub lower: f64,
    pub upper: f64,
    pub d_lower_d_normal: f64,
    pub d_upper_d_normal: f64,
}

/// A friction law: kinetic force during slip and the static band.
pub trait FrictionLaw: Debug + Send + Sync {
    /// The law's name as the CLI spells it.
    fn name(&self) -> &'static str;
    /// Kinetic force for slip in direction `slip` at `speed = |v_rel| ≥ 0`
    /// under normal force `normal`; at `speed = 0` it is the breakaway limit
    /// of that direction.
    fn kinetic(&self, slip: Slip, speed: f64, normal: f64) -> Kinetic;
    /// Forces `lower ≤ T ≤ upper` keep the block stuck.
    fn stick_band(&self, normal: f64) -> StickBand;
}

/// Coefficient laws (μ1, μ2, Coulomb): `T = sgn(v_rel)·N·μ(|v_rel|)` and the
/// band `±static_factor·N`, where `static_factor` is 1 in the derived
/// convention and μ0 in the printed one.
#[inline]
fn coefficient_kinetic(slip: Slip, normal: f64, mu: f64, dmu: f64) -> Kinetic {
    let s = slip.sign();
    Kinetic {
        value: s * normal * mu,
        d_speed: s * normal * dmu,
        d_normal: s * mu,
    }
}

#[inline]
fn coefficient_band(static_factor: f64, normal: f64) -> StickBand {
    StickBand {
        lower: -static_factor * normal,
        upper: static_factor * normal,
        d_lower_d_normal: -static_factor,
        d_upper_d_normal: static_factor,
    }
}

/// μ1(v) = 1/(1 + γ1·v) (Eq. 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mu1 {
    pub gamma1: f64,
    pub static_factor: f64,
}

impl FrictionLaw for Mu1 {
    fn name(&self) -> &'static str {
        "mu1"
    }
    #[inline]
    fn kinetic(&self, slip: Slip, speed: f64, normal: f64) -> Kinetic {
        let d = 1.0 / (1.0 + self.gamma1 * speed);
        coefficient_kinetic(slip, normal, d, -self.gamma1 * d * d)
    }
    fn stick_band(&self, normal: f64) -> StickBand {
        coefficient_band(self.static_factor, normal)
    }
}

/// μ2(v) = r + (1 − r)·exp(−γ2·v/(μ0 − μd)), r = μd/μ0 (Eq. 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mu2 {
    pub gamma2: f64,
    pub mu0: f64,
    pub mud: f64,
    pub static_factor: f64,
}

impl FrictionLaw for Mu2 {
    fn name(&self) -> &'static str {
        "mu2"
    }
    fn kinetic(&self, slip: Slip, speed: f64, normal: f64) -> Kinetic {
        let r = self.mud / self.mu0;
        let rate = self.gamma2 / (self.mu0 - self.mud);
        let e = (-rate * speed).exp();
        coefficient_kinetic(slip, normal, r + (1.0 - r) * e, -(1.0 - r) * rate * e)
    }
    fn stick_band(&self, normal: f64) -> StickBand {
        coefficient_band(self.static_factor, normal)
    }
}

/// Constant kinetic coefficient μd/μ0 (< 1) with the static one 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coulomb {
    pub mu0: f64,
    pub mud: f64,
    pub static_factor: f64,
}

impl FrictionLaw for Coulomb {
    fn name(&self) -> &'static str {
        "coulomb"
    }
    fn kinetic(&self, slip: Slip, _speed: f64, normal: f64) -> Kinetic {
        coefficient_kinetic(slip, normal, self.mud / self.mu0, 0.0)
    }
    fn stick_band(&self, normal: f64) -> StickBand {
        coefficient_band(self.static_factor, normal)
    }
}

/// One branch of the measured law, a signed force as a function of the slip
/// speed v = |v_rel|.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Branch {
    /// T(v) = ts − v·(ts − tmin)/vmax (Eq. 6).
    Linear { ts: f64, tmin: f64, vmax: f64 },
    /// T(v) = ts + a1·exp(−(v − v0)/t1) + a2·exp(−(v − v0)/t2) (Eq. 7 with its
    /// lost `exp` restored; `v0` is fixed, not fitted).
    DoubleExponential {
        ts: f64,
        a1: f64,
        t1: f64,
        a2: f64,
        t2: f64,
        v0: f64,
    },
}

impl Branch {
    /// The branch's static value `ts` (the stick limit in its direction).
    pub fn static_value(&self) -> f64 {
        match *self {
            Branch::Linear { ts, .. } | Branch::DoubleExponential { ts, .. } => ts,
        }
    }

    /// T(v) and dT/dv.
    pub fn eval(&self, v: f64) -> (f64, f64) {
        match *self {
            Branch::Linear { ts, tmin, vmax } => {
                let slope = -(ts - tmin) / vmax;
                (ts + slope * v, slope)
            }
            Branch::DoubleExponential {
                ts,
                a1,
                t1,
                a2,
                t2,
                v0,
            } => {
                let e1 = a1 * (-(v - v0) / t1).exp();
                let e2 = a2 * (-(v - v0) / t2).exp();
                (ts + e1 + e2, -e1 / t1 - e2 / t2)
            }
        }
    }

    /// The branch of the opposite slip direction with the same magnitude:
    /// every force negated, speeds unchanged.
    pub fn mirrored(&self) -> Branch {
        match *self {
            Branch::Linear { ts, tmin, vmax } => Branch::Linear {
                ts: -ts,
                tmin: -tmin,
                vmax,
            },
            Branch::DoubleExponential {
                ts,
                a1,
                t1,
                a2,
                t2,
                v0,
            } => Branch::DoubleExponential {
                ts: -ts,
                a1: -a1,
                t1,
                a2: -a2,
                t2,
                v0,
            },
        }
    }

    /// The same branch with forces divided by `force` and velocities by
    /// `velocity` (physical → nondimensional with the rig's scales).
    pub fn scaled(&self, force: f64, velocity: f64) -> Branch {
        match *self {
            Branch::Linear { ts, tmin, vmax } => Branch::Linear {
                ts: ts / force,
                tmin: tmin / force,
                vmax: vmax / velocity,
            },
            Branch::DoubleExponential {
                ts,
                a1,
                t1,
                a2,
                t2,
                v0,
            } => Branch::DoubleExponential {
                ts: ts / force,
                a1: a1 / force,
                t1: t1 / velocity,
                a2: a2 / force,
                t2: t2 / velocity,
                v0: v0 / velocity,
            },
        }
    }

    /// Checks the branch's parameters, naming the first bad one.
    pub fn validate(&self, which: &str) -> Result<(), super::ModelError> {
        let bad = |name: &str, why: &str| {
            Err(super::ModelError::InvalidParameter {
                name: format!("{which}.{name}"),
                expected: why.to_string(),
            })
        };
        let finite: &[(&str, f64)] = match self {
            Branch::Linear { ts, tmin, vmax } => &[("ts", *ts), ("tmin", *tmin), ("vmax", *vmax)],
            Branch::DoubleExponential {
                ts,
                a1,
                t1,
                a2,
                t2,
                v0,
            } => &[
                ("ts", *ts),
                ("a1", *a1),
                ("t1", *t1),
                ("a2", *a2),
                ("t2", *t2),
                ("v0", *v0),
            ],
        };
        for (name, v) in finite {
            if !v.is_finite() {
                return bad(name, "a finite number");
            }
        }
        match *self {
            Branch::Linear { vmax, .. } if vmax <= 0.0 => bad("vmax", "a positive velocity"),
            Branch::DoubleExponential { t1, .. } if t1 <= 0.0 => bad("t1", "a positive velocity"),
            Branch::DoubleExponential { t2, .. } if t2 <= 0.0 => bad("t2", "a positive velocity"),
            Branch::DoubleExponential { v0, .. } if v0 < 0.0 => bad("v0", "a speed ≥ 0"),
            _ => Ok(()),
        }
    }
}

/// The measured asymmetric law of Eq. 6–8 (nondimensional): T+ for
/// `v_rel > 0`, T− for `v_rel < 0`, stick while `ts− ≤ T ≤ ts+`. The
/// branches are forces, so N does not enter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Asymmetric {
    pub positive: Branch,
    pub negative: Branch,
}

impl FrictionLaw for Asymmetric {
    fn name(&self) -> &'static str {
        "measured"
    }
    fn kinetic(&self, slip: Slip, speed: f64, _normal: f64) -> Kinetic {
        let (value, d_speed) = match slip {
            Slip::Positive => self.positive.eval(speed),
            Slip::Negative => self.negative.eval(speed),
        };
        Kinetic {
            value,
            d_speed,
            d_normal: 0.0,
        }
    }
    fn stick_band(&self, _normal: f64) -> StickBand {
        StickBand {
            lower: self.negative.static_value(),
            upper: self.positive.static_value(),
            d_lower_d_normal: 0.0,
            d_upper_d_normal: 0.0,
        }
    }
}

/// The law a model holds: the built-in laws by value, so that the
/// integrator's inner loop dispatches with a `match` the compiler inlines;
/// any other law through the trait object.
#[derive(Debug, Clone)]
pub enum Law {
    Mu1(Mu1),
    Mu2(Mu2),
    Coulomb(Coulomb),
    Asymmetric(Asymmetric),
    Custom(Arc<dyn FrictionLaw>),
}

macro_rules! dispatch {
    ($self:ident, $l:ident => $e:expr) => {
        match $self {
            Law::Mu1($l) => $e,
            Law::Mu2($l) => $e,
            Law::Coulomb($l) => $e,
            Law::Asymmetric($l) => $e,
            Law::Custom($l) => $e,
        }
    };
}

impl FrictionLaw for Law {
    fn name(&self) -> &'static str {
        dispatch!(self, l => l.name())
    }
    #[inline]
    fn kinetic(&self, slip: Slip, speed: f64, normal: f64) -> Kinetic {
        dispatch!(self, l => l.kinetic(slip, speed, normal))
    }
    #[inline]
    fn stick_band(&self, normal: f64) -> StickBand {
        dispatch!(self, l => l.stick_band(normal))
    }
}

macro_rules! law_from {
    ($($t:ident),+) => { $( impl From<$t> for Law { fn from(l: $t) -> Law { Law::$t(l) } } )+ };
}
law_from!(Mu1, Mu2, Coulomb, Asymmetric);

impl From<Arc<dyn FrictionLaw>> for Law {
    fn from(l: Arc<dyn FrictionLaw>) -> Law {
        Law::Custom(l)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central difference of a scalar function.
    fn fd(f: impl Fn(f64) -> f64, x: f64) -> f64 {
        let h = 1e-6 * (1.0 + x.abs());
        (f(x + h) - f(x - h)) / (2.0 * h)
    }

    fn laws() -> Vec<Box<dyn FrictionLaw>> {
        vec![
            Box::new(Mu1 {
                gamma1: 0.289,
                static_factor: 1.0,
            }),
            Box::new(Mu2 {
                gamma2: 0.813,
                mu0: 0.7,
                mud: 0.18,
                static_factor: 1.0,
            }),
            Box::new(Coulomb {
                mu0: 1.0,
                mud: 0.4,
                static_factor: 1.0,
            }),
            Box::new(Asymmetric {
                positive: Branch::Linear {
                    ts: 3.63,
                    tmin: 0.86,
                    vmax: 0.27,
                },
                negative: Branch::DoubleExponential {
                    ts: -5.94,
                    a1: 3.23453,
                    t1: 0.0342,
                    a2: 2.87362,
                    t2: 0.30529,
                    v0: 0.01,
                },
            }),
        ]
    }

    #[test]
    fn derivatives_match_finite_differences() {
        // Central differences with h ≈ 1e-6 are accurate to ~1e-10 for these
        // smooth functions; 1e-7 relative leaves room for the exponentials.
        for law in laws() {
            for slip in [Slip::Positive, Slip::Negative] {
                for &v in &[0.0, 0.05, 0.3, 1.7] {
                    let n = 0.8;
                    let k = law.kinetic(slip, v, n);
                    let dv = fd(|s| law.kinetic(slip, s, n).value, v.max(1e-5));
                    let k_at = law.kinetic(slip, v.max(1e-5), n);
                    assert!(
                        (k_at.d_speed - dv).abs() <= 1e-7 * (1.0 + dv.abs()),
                        "{} d_speed {} vs {}",
                        law.name(),
                        k_at.d_speed,
                        dv
                    );
                    let dn = fd(|m| law.kinetic(slip, v, m).value, n);
                    assert!((k.d_normal - dn).abs() <= 1e-7 * (1.0 + dn.abs()));
                }
            }
            let b = law.stick_band(0.8);
            let dl = fd(|m| law.stick_band(m).lower, 0.8);
            let du = fd(|m| law.stick_band(m).upper, 0.8);
            assert!((b.d_lower_d_normal - dl).abs() < 1e-7);
            assert!((b.d_upper_d_normal - du).abs() < 1e-7);
        }
    }

    #[test]
    fn coefficient_laws_equal_one_at_zero_slip_and_have_the_right_sign() {
        let mu1 = Mu1 {
            gamma1: 0.5,
            static_factor: 1.0,
        };
        assert_eq!(mu1.kinetic(Slip::Positive, 0.0, 0.7).value, 0.7);
        assert_eq!(mu1.kinetic(Slip::Negative, 0.0, 0.7).value, -0.7);
        // μ1(2) = 1/(1 + 0.5·2) = 0.5.
        assert_eq!(mu1.kinetic(Slip::Positive, 2.0, 1.0).value, 0.5);
        let mu2 = Mu2 {
            gamma2: 0.813,
            mu0: 0.7,
            mud: 0.18,
            static_factor: 1.0,
        };
        assert!((mu2.kinetic(Slip::Positive, 0.0, 1.0).value - 1.0).abs() < 1e-15);
        // Far from zero μ2 tends to μd/μ0.
        assert!((mu2.kinetic(Slip::Positive, 100.0, 1.0).value - 0.18 / 0.7).abs() < 1e-12);
    }

    #[test]
    fn measured_branches_reproduce_eq6_and_eq7() {
        let lin = Branch::Linear {
            ts: 3.63,
            tmin: 0.86,
            vmax: 0.27,
        };
        // Eq. 6 reaches tmin exactly at vmax.
        assert!((lin.eval(0.27).0 - 0.86).abs() < 1e-14);
        let de = Branch::DoubleExponential {
            ts: -5.94,
            a1: 3.23453,
            t1: 0.0342,
            a2: 2.87362,
            t2: 0.30529,
            v0: 0.0,
        };
        // At v = v0 both exponentials are 1.
        assert!((de.eval(0.0).0 - (-5.94 + 3.23453 + 2.87362)).abs() < 1e-14);
        // Scaling then evaluating at a scaled speed is the scaled force.
        let s = de.scaled(2.0, 0.5);
        assert!((s.eval(0.1 / 0.5).0 - de.eval(0.1).0 / 2.0).abs() < 1e-14);
    }
}
