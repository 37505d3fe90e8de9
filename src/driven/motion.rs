//! The driven body's motion: m·dv/dt = F(t) + offset + T(v_rel), with
//! v_rel = v_guide − v and T the friction force on the body (sign of
//! v_rel), stuck to the guide while the force that keeps it there lies in
//! the law's static band.
//!
//! Each call advances over one interval on which the drive force is a
//! known function of time (a recorded force between two samples, or an
//! actuator's lagged response to a held command). Slip phases are stepped
//! with classical Runge–Kutta (fourth order) in the phase's own branch; a
//! step across v_rel = 0 is cut at the crossing exactly to the step's order
//! by Hénon's change of independent variable (one RK4 step in v from the
//! step's start to the guide speed), and the phase after it follows from
//! the force at that moment. A stick ends where the holding force leaves
//! the static band, found by bisection in time to the last representable
//! moment.

use crate::model::laws::{Asymmetric, Branch, FrictionLaw};

/// The body, its law and its guide.
#[derive(Debug, Clone, Copy)]
pub struct Body<'a> {
    pub mass_kg: f64,
    /// A constant force on the body (gravity on an inclined axis, a cable):
    /// m·a = F + offset + T.
    pub offset_n: f64,
    pub guide_speed_m_per_s: f64,
    pub law: &'a Asymmetric,
}

/// Where the body is: slipping with v_rel of sign `+1`/`−1`, or stuck to
/// the guide.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    Stick,
    Slip(f64),
}

/// The body's state at time `t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    pub t: f64,
    pub x: f64,
    pub v: f64,
    pub motion: Motion,
}

/// Transitions counted while advancing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Transitions {
    pub stick: u64,
    pub slip: u64,
    pub reversal: u64,
}

impl Body<'_> {
    fn branch(&self, sign: f64) -> &Branch {
        if sign > 0.0 {
            &self.law.positive
        } else {
            &self.law.negative
        }
    }

    /// The friction force in slip direction `sign` at body velocity `v`.
    fn friction(&self, sign: f64, v: f64) -> f64 {
        let speed = sign * (self.guide_speed_m_per_s - v);
        self.branch(sign).eval(speed).0
    }

    /// The kinetic friction force at relative velocity `v_rel` (0 at
    /// v_rel = 0, where the force is the holding force instead).
    pub fn kinetic_friction(&self, v_rel: f64) -> f64 {
        if v_rel == 0.0 {
            return 0.0;
        }
        let sign = v_rel.signum();
        self.branch(sign).eval(sign * v_rel).0
    }

    /// The friction force that holds the body on the guide when `force`
    /// drives it (a = 0).
    fn holding(&self, force: f64) -> f64 {
        -(force + self.offset_n)
    }

    /// Whether a holding force is inside the static band.
    fn holds(&self, force: f64) -> Option<f64> {
        let band = self.law.stick_band(0.0);
        let h = self.holding(force);
        if h > band.upper {
            Some(1.0)
        } else if h < band.lower {
            Some(-1.0)
        } else {
            None
        }
    }

    /// The motion at a moment of zero relative velocity under `force`.
    pub fn at_rest(&self, force: f64) -> Motion {
        match self.holds(force) {
            None => Motion::Stick,
            Some(sign) => Motion::Slip(sign),
        }
    }

    /// The motion a state at velocity `v` under `force` is in.
    pub fn motion_of(&self, v: f64, force: f64) -> Motion {
        let v_rel = self.guide_speed_m_per_s - v;
        if v_rel > 0.0 {
            Motion::Slip(1.0)
        } else if v_rel < 0.0 {
            Motion::Slip(-1.0)
        } else {
            self.at_rest(force)
        }
    }

    fn accel(&self, sign: f64, force: f64, v: f64) -> f64 {
        (force + self.offset_n + self.friction(sign, v)) / self.mass_kg
    }

    /// Advances `s` to `t_end` under the drive force `force(t)`, in at least
    /// `steps` steps.
    pub fn advance(
        &self,
        s: &mut State,
        t_end: f64,
        steps: usize,
        force: &impl Fn(f64) -> f64,
        count: &mut Transitions,
    ) {
        let span = t_end - s.t;
        if span <= 0.0 {
            return;
        }
        let h_max = span / steps.max(1) as f64;
        // Every event moves the clock forward, but a degenerate law could
        // chatter at one instant: bound the work.
        let mut budget = 64 * steps.max(1) + 64;
        while s.t < t_end && budget > 0 {
            budget -= 1;
            let h = h_max.min(t_end - s.t);
            match s.motion {
                Motion::Stick => self.stick_step(s, h, force, count),
                Motion::Slip(sign) => self.slip_step(s, sign, h, force, count),
            }
        }
        s.t = t_end;
    }

    fn stick_step(
        &self,
        s: &mut State,
        h: f64,
        force: &impl Fn(f64) -> f64,
        count: &mut Transitions,
    ) {
        let vg = self.guide_speed_m_per_s;
        let t1 = s.t + h;
        match self.holds(force(t1)) {
            None => {
                s.x += vg * h;
                s.t = t1;
                s.v = vg;
            }
            Some(_) => {
                // The first moment the band is left.
                let (mut lo, mut hi) = (s.t, t1);
                // To the last representable time (at most 64 halvings).
                for _ in 0..64 {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    if self.holds(force(mid)).is_some() {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                s.x += vg * (hi - s.t);
                s.t = hi;
                s.v = vg;
                s.motion = Motion::Slip(self.holds(force(hi)).unwrap_or(1.0));
                count.slip += 1;
            }
        }
    }

    fn slip_step(
        &self,
        s: &mut State,
        sign: f64,
        h: f64,
        force: &impl Fn(f64) -> f64,
        count: &mut Transitions,
    ) {
        let vg = self.guide_speed_m_per_s;
        let a = |t: f64, v: f64| self.accel(sign, force(t), v);
        let (t, x, v) = (s.t, s.x, s.v);
        let k1 = a(t, v);
        let k2 = a(t + 0.5 * h, v + 0.5 * h * k1);
        let k3 = a(t + 0.5 * h, v + 0.5 * h * k2);
        let k4 = a(t + h, v + h * k3);
        let v1 = v + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        let x1 =
            x + h / 6.0 * (v + 2.0 * (v + 0.5 * h * k1) + 2.0 * (v + 0.5 * h * k2) + v + h * k3);
        if sign * (vg - v1) > 0.0 {
            *s = State {
                t: t + h,
                x: x1,
                v: v1,
                motion: s.motion,
            };
            return;
        }
        // Crossed v_rel = 0: Hénon's step in v from v to vg, with t and x
        // as the dependent variables (dt/dv = 1/a, dx/dv = v/a).
        let dv = vg - v;
        let rhs = |t: f64, v: f64| {
            let acc = a(t, v);
            if acc.abs() < f64::MIN_POSITIVE {
                (f64::INFINITY, f64::INFINITY)
            } else {
                (1.0 / acc, v / acc)
            }
        };
        let (a1, b1) = rhs(t, v);
        let (a2, b2) = rhs(t + 0.5 * dv * a1, v + 0.5 * dv);
        let (a3, b3) = rhs(t + 0.5 * dv * a2, v + 0.5 * dv);
        let (a4, b4) = rhs(t + dv * a3, v + dv);
        let mut dt = dv / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
        let mut dx = dv / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
        if !(dt.is_finite() && dx.is_finite()) || dt < 0.0 || dt > h {
            // The acceleration vanished or changed sign on the way: the
            // crossing by linear interpolation in the step instead.
            let f = (v - vg) / (v - v1);
            dt = f.clamp(0.0, 1.0) * h;
            dx = (x1 - x) * f.clamp(0.0, 1.0);
        }
        let tc = t + dt;
        s.t = tc;
        s.x = x + dx;
        s.v = vg;
        s.motion = self.at_rest(force(tc));
        match s.motion {
            Motion::Stick => count.stick += 1,
            Motion::Slip(new) if new != sign => count.reversal += 1,
            // Pushed on through zero: the same direction cannot follow a
            // crossing; the force at the crossing points the other way.
            Motion::Slip(_) => {
                s.motion = Motion::Slip(-sign);
                count.reversal += 1;
            }
        }
        if dt == 0.0 {
            // No progress in time: take a sliver of the step in the new
            // phase so the loop moves on.
            s.t += 1e-12 * h;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::form::coulomb_viscous;

    fn coulomb_viscous(tc: f64, cv: f64) -> Asymmetric {
        let positive = coulomb_viscous::branch(tc, cv);
        Asymmetric::new(positive, positive.mirrored())
    }

    /// A body pushed by a constant force larger than the Coulomb level
    /// from rest on a fixed guide: m·dv/dt = F − tc − cv·v, so
    /// v(t) = v∞·(1 − e^(−t/τ)) with v∞ = (F − tc)/cv, τ = m/cv, and
    /// x(t) = v∞·(t − τ·(1 − e^(−t/τ))): the closed form to RK4's
    /// truncation (1e-10 relative at 100 steps per τ).
    #[test]
    fn constant_force_gives_the_closed_form_exponential_approach() {
        let law = coulomb_viscous(20.0, 150.0);
        let body = Body {
            mass_kg: 95.0,
            offset_n: 0.0,
            guide_speed_m_per_s: 0.0,
            law: &law,
        };
        let f = 80.0;
        let mut s = State {
            t: 0.0,
            x: 0.0,
            v: 0.0,
            motion: body.at_rest(f),
        };
        assert_eq!(s.motion, Motion::Slip(-1.0), "pushed forward, v_rel < 0");
        let mut count = Transitions::default();
        let t_end = 2.0;
        body.advance(&mut s, t_end, 1000, &|_| f, &mut count);
        let (v_inf, tau) = ((f - 20.0) / 150.0, 95.0 / 150.0);
        let v = v_inf * (1.0 - (-t_end / tau).exp());
        let x = v_inf * (t_end - tau * (1.0 - (-t_end / tau).exp()));
        assert!((s.v - v).abs() < 1e-10 * v_inf, "{} vs {v}", s.v);
        assert!((s.x - x).abs() < 1e-10 * x, "{} vs {x}", s.x);
        assert_eq!(count, Transitions::default());
    }

    /// Released at speed v0 under a drive force F below the Coulomb level,
    /// m·v' = F − tc − cv·v: v = v∞ + (v0 − v∞)·e^(−t/τ) with
    /// v∞ = (F − tc)/cv < 0, so it stops at t* = τ·ln((v0 − v∞)/(−v∞)),
    /// at x* = v∞·t* + τ·(v0 − v∞)·(1 − e^(−t*/τ)), and stays stuck (F
    /// is inside the band). x* to 1e-9 relative (Hénon's step is RK4 in v).
    #[test]
    fn a_released_body_sticks_where_the_closed_form_says() {
        let (tc, cv, m, v0) = (20.0, 150.0, 95.0, 0.3);
        let law = coulomb_viscous(tc, cv);
        let body = Body {
            mass_kg: m,
            offset_n: 0.0,
            guide_speed_m_per_s: 0.0,
            law: &law,
        };
        let mut s = State {
            t: 0.0,
            x: 0.0,
            v: v0,
            motion: Motion::Slip(-1.0),
        };
        let mut count = Transitions::default();
        body.advance(&mut s, 3.0, 300, &|_| 5.0, &mut count);
        // With F = 5 N pushing on: m·v' = F − tc − cv·v.
        let tau = m / cv;
        let v_inf = (5.0 - tc) / cv;
        let t_star = tau * ((v0 - v_inf) / (-v_inf)).ln();
        let x_star = v_inf * t_star + tau * (v0 - v_inf) * (1.0 - (-t_star / tau).exp());
        assert_eq!(s.motion, Motion::Stick);
        assert_eq!(count.stick, 1);
        assert!((s.x - x_star).abs() < 1e-9 * x_star, "{} vs {x_star}", s.x);
        assert_eq!(s.v, 0.0);
    }

    /// On a moving guide a body held by a force inside the band rides
    /// with the guide, and breaks away once a ramp in the force crosses the
    /// band's edge (F + offset = tc at t = 1.8 s), ahead of the guide.
    #[test]
    fn stick_on_a_moving_guide_ends_where_the_ramp_leaves_the_band() {
        let law = coulomb_viscous(20.0, 150.0);
        let body = Body {
            mass_kg: 10.0,
            offset_n: 2.0,
            guide_speed_m_per_s: 0.01,
            law: &law,
        };
        let ramp = |t: f64| 10.0 * t; // N
        let mut s = State {
            t: 0.0,
            x: 0.0,
            v: 0.01,
            motion: body.at_rest(0.0),
        };
        assert_eq!(s.motion, Motion::Stick);
        let mut count = Transitions::default();
        body.advance(&mut s, 1.0, 10, &ramp, &mut count);
        assert_eq!(s.motion, Motion::Stick);
        assert!((s.x - 0.01).abs() < 1e-15);
        // Breakaway when F + offset = tc: t = 1.8 s.
        body.advance(&mut s, 1.85, 10, &ramp, &mut count);
        assert_eq!(count.slip, 1);
        assert!(matches!(s.motion, Motion::Slip(x) if x < 0.0));
        assert!(s.v > 0.01, "pushed ahead of the guide: {}", s.v);
    }
}
