//! The equations of each phase (slip, stick, open contact), their
//! Jacobians, and the switching functions (guards) whose zeros are the
//! events.

use super::*;

/// A switching function of a phase, positive inside it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Guard {
    /// ±v_rel, with the sign of the slip phase.
    SlipEnds(i8),
    /// upper limit − needed force.
    StickUpper,
    /// needed force − lower limit.
    StickLower,
    /// N.
    ContactOpens,
    /// −N.
    ContactCloses,
}

impl Guard {
    pub(super) fn name(self) -> &'static str {
        match self {
            Guard::SlipEnds(_) => "v_rel = 0",
            Guard::StickUpper => "upper stick limit",
            Guard::StickLower => "lower stick limit",
            Guard::ContactOpens => "N = 0 (opening)",
            Guard::ContactCloses => "N = 0 (closing)",
        }
    }
}

/// Number of recent events whose time span is watched for accumulation.
pub(super) const ZENO_WINDOW: usize = 64;

/// The right-hand side of `phase` at the state `s` (for sinks that
/// integrate along the flow, such as Poincaré sections landing on their
/// surface with Hénon's method).
pub fn phase_rhs(m: &Model, phase: Phase, s: &State) -> State {
    rhs(m, phase, s)
}

/// The Jacobian ∂f/∂s of `phase`'s right-hand side at `s` (row i, column
/// j: ∂fᵢ/∂sⱼ), for tangent-space propagation. In stick x2 is held at the
/// belt speed, so nothing depends on it.
pub fn phase_jacobian(m: &Model, phase: Phase, s: &State) -> [[f64; 4]; 4] {
    let c = &m.coef;
    let mut j = [[0.0; 4]; 4];
    // The angle body's row (zero on a block-only rig: inv_alpha2 = 0).
    let a2 = c.inv_alpha2;
    j[2][3] = if c.angle_body { 1.0 } else { 0.0 };
    j[3] = [-a2, -c.eta1 * a2, -c.beta3 * a2, -c.eta12 * a2];
    match phase {
        Phase::Stick => {
            j[3][1] = 0.0;
        }
        Phase::Open | Phase::SlipPositive | Phase::SlipNegative => {
            let (ds, dn, sign) = match phase {
                Phase::SlipPositive | Phase::SlipNegative => {
                    let slip = if phase == Phase::SlipPositive {
                        Direction::Positive
                    } else {
                        Direction::Negative
                    };
                    let speed = slip.sign() * m.relative_velocity(s);
                    let k = m.law.kinetic(slip, speed, m.normal(s));
                    (k.d_speed, k.d_normal, slip.sign())
                }
                _ => (0.0, 0.0, 1.0),
            };
            let a1 = c.inv_alpha1;
            j[0][1] = 1.0;
            // T depends on x2 through speed = sign·(vb − x2) and on y1, y2
            // through N = 1 − β2·y1 − η2·y2.
            j[1] = [
                -c.ax * a1,
                (-c.eta1 - sign * ds) * a1,
                (-c.ay - c.beta2 * dn) * a1,
                (-c.eta1 - c.eta2 * dn) * a1,
            ];
        }
    }
    j
}

/// The gradient of the switching surface an event of `kind` from `from`
/// to `to` crossed, at the event state `s` (any non-zero multiple serves
/// the saltation matrix).
pub fn surface_gradient(m: &Model, kind: EventKind, to: Phase, s: &State) -> [f64; 4] {
    let c = &m.coef;
    let normal_gradient = [0.0, 0.0, -c.beta2, -c.eta2];
    match kind {
        EventKind::SlipToStick | EventKind::Reversal => [0.0, 1.0, 0.0, 0.0],
        EventKind::ContactOpen | EventKind::ContactClose => normal_gradient,
        EventKind::StickToSlip => {
            // The band's end (moving with N) against the force needed to
            // stick, ax·x1 + ay·y1 + η1·(vb + y2).
            let (_, _, dlo, dhi) = effective_band(m, m.normal(s));
            let d = if to == Phase::SlipPositive { dhi } else { dlo };
            [
                -c.ax,
                0.0,
                d * normal_gradient[2] - c.ay,
                d * normal_gradient[3] - c.eta1,
            ]
        }
    }
}

/// The right-hand side of a phase.
#[inline]
pub(super) fn rhs(m: &Model, phase: Phase, s: &State) -> State {
    match phase {
        Phase::SlipPositive => slip_rhs(m, &m.law, Direction::Positive, s),
        Phase::SlipNegative => slip_rhs(m, &m.law, Direction::Negative, s),
        Phase::Stick => stick_rhs(m, s),
        Phase::Open => open_rhs(m, s),
    }
}

/// Binds `$f` to the right-hand side of `$phase` and evaluates `$body`.
/// Each arm (phase, and law for the slip phases) gets its own closure type,
/// so the stepper is monomorphised per arm and its stages inline a
/// branch-free right-hand side instead of calling the dispatching [`rhs`].
macro_rules! with_rhs {
    ($model:expr, $phase:expr, |$f:ident| $body:expr) => {{
        let model: &Model = $model;
        match $phase {
            Phase::SlipPositive => with_rhs!(@slip model, Direction::Positive, |$f| $body),
            Phase::SlipNegative => with_rhs!(@slip model, Direction::Negative, |$f| $body),
            Phase::Stick => {
                let $f = &mut |s: &State| stick_rhs(model, s);
                $body
            }
            Phase::Open => {
                let $f = &mut |s: &State| open_rhs(model, s);
                $body
            }
        }
    }};
    (@slip $model:ident, $slip:expr, |$f:ident| $body:expr) => {
        match &$model.law {
            Law::Mu1(law) => with_rhs!(@law $model, law, $slip, |$f| $body),
            Law::Mu2(law) => with_rhs!(@law $model, law, $slip, |$f| $body),
            Law::Coulomb(law) => with_rhs!(@law $model, law, $slip, |$f| $body),
            Law::Asymmetric(law) => with_rhs!(@law $model, law, $slip, |$f| $body),
            Law::Custom(law) => with_rhs!(@law $model, law.as_ref(), $slip, |$f| $body),
        }
    };
    (@law $model:ident, $law:expr, $slip:expr, |$f:ident| $body:expr) => {{
        let law = $law;
        let $f = &mut |s: &State| slip_rhs($model, law, $slip, s);
        $body
    }};
}
pub(super) use with_rhs;

/// Slip in direction `slip` under `law` (the model's), with the phase's
/// smooth extension: speed = ±v_rel even where a stage overshoots the
/// surface, so that the guard is a smooth function.
#[inline(always)]
pub(super) fn slip_rhs<L: FrictionLaw + ?Sized>(
    m: &Model,
    law: &L,
    slip: Direction,
    s: &State,
) -> State {
    let speed = slip.sign() * m.relative_velocity(s);
    let t = law.kinetic(slip, speed, m.normal(s)).value;
    [
        s[1],
        m.block_acceleration(s, t),
        s[3],
        m.angle_acceleration(s, s[1]),
    ]
}

/// The block carried by the belt (x2 = vb).
#[inline(always)]
pub(super) fn stick_rhs(m: &Model, s: &State) -> State {
    let vb = m.coef.vb;
    [vb, 0.0, s[3], m.angle_acceleration(s, vb)]
}

/// Open contact: no friction.
#[inline(always)]
pub(super) fn open_rhs(m: &Model, s: &State) -> State {
    [
        s[1],
        m.block_acceleration(s, 0.0),
        s[3],
        m.angle_acceleration(s, s[1]),
    ]
}

/// The stick band widened by the kinetic forces at zero speed (see the
/// module docs), with the slopes of its ends in N.
pub(super) fn effective_band(m: &Model, n: f64) -> (f64, f64, f64, f64) {
    let band = m.law.stick_band(n);
    let kp = m.law.kinetic(Direction::Positive, 0.0, n);
    let kn = m.law.kinetic(Direction::Negative, 0.0, n);
    let (hi, dhi) = if kp.value > band.upper {
        (kp.value, kp.d_normal)
    } else {
        (band.upper, band.d_upper_d_normal)
    };
    let (lo, dlo) = if kn.value < band.lower {
        (kn.value, kn.d_normal)
    } else {
        (band.lower, band.d_lower_d_normal)
    };
    (lo, hi, dlo, dhi)
}

/// The phase at v_rel = 0: stick within the band, otherwise slip the way the
/// net force drives.
pub(super) fn decide(m: &Model, s: &State) -> Phase {
    if m.contact_open(m.normal(s)) {
        return Phase::Open;
    }
    decide_in_contact(m, s)
}

pub(super) fn decide_in_contact(m: &Model, s: &State) -> Phase {
    let (lo, hi, _, _) = effective_band(m, m.normal(s));
    let need = m.required_force(s);
    match (need > hi, need < lo) {
        (false, false) => Phase::Stick,
        (true, false) => Phase::SlipPositive,
        (false, true) => Phase::SlipNegative,
        // An empty band (only with a negative normal force, bilateral
        // contact): slip the way the friction-free force drives.
        (true, true) => {
            if need >= 0.0 {
                Phase::SlipPositive
            } else {
                Phase::SlipNegative
            }
        }
    }
}

/// A guard's value and its rate along the flow `f`.
#[inline]
pub(super) fn guard_value(m: &Model, g: Guard, s: &[f64], f: &[f64]) -> (f64, f64) {
    match g {
        Guard::StickUpper | Guard::StickLower => stick_guard(m, g, s, f),
        _ => (guard_level(m, g, s), guard_rate(m, g, s, f)),
    }
}

/// A guard's value at `s` (no right-hand side needed).
#[inline]
pub(super) fn guard_level(m: &Model, g: Guard, s: &[f64]) -> f64 {
    match g {
        Guard::SlipEnds(sign) => f64::from(sign) * m.relative_velocity(s),
        Guard::ContactOpens => m.normal(s),
        Guard::ContactCloses => -m.normal(s),
        Guard::StickUpper | Guard::StickLower => {
            let (lo, hi, _, _) = effective_band(m, m.normal(s));
            let need = m.required_force(s);
            if g == Guard::StickUpper {
                hi - need
            } else {
                need - lo
            }
        }
    }
}

/// A guard's rate along the flow `f` at `s`: what Hénon's right-hand side
/// divides by, so the affine guards are written out to stay inlined there.
#[inline(always)]
pub(super) fn guard_rate(m: &Model, g: Guard, s: &[f64], f: &[f64]) -> f64 {
    let c = &m.coef;
    match g {
        Guard::SlipEnds(sign) => -f64::from(sign) * f[1],
        Guard::ContactOpens => -c.beta2 * f[2] - c.eta2 * f[3],
        Guard::ContactCloses => c.beta2 * f[2] + c.eta2 * f[3],
        Guard::StickUpper | Guard::StickLower => stick_guard(m, g, s, f).1,
    }
}

/// The stick guards' value and rate: the band's end against the force
/// needed to stick, both moving with the state.
pub(super) fn stick_guard(m: &Model, g: Guard, s: &[f64], f: &[f64]) -> (f64, f64) {
    let c = &m.coef;
    let n_rate = -c.beta2 * f[2] - c.eta2 * f[3];
    let (lo, hi, dlo, dhi) = effective_band(m, m.normal(s));
    let need = m.required_force(s);
    let need_rate = c.ax * f[0] + c.ay * f[2] + c.eta1 * f[3];
    if g == Guard::StickUpper {
        (hi - need, dhi * n_rate - need_rate)
    } else {
        (need - lo, need_rate - dlo * n_rate)
    }
}

/// The minimum over θ ∈ (0, 1) of the cubic Hermite interpolant with values
/// `p0, p1` and scaled slopes `d0 = h·ġ0, d1 = h·ġ1`, if it is interior.
pub(super) fn hermite_minimum(p0: f64, d0: f64, p1: f64, d1: f64) -> Option<(f64, f64)> {
    // p(θ) = a θ³ + b θ² + d0 θ + p0
    let a = 2.0 * p0 + d0 - 2.0 * p1 + d1;
    let b = -3.0 * p0 - 2.0 * d0 + 3.0 * p1 - d1;
    let eval = |t: f64| ((a * t + b) * t + d0) * t + p0;
    // p'(θ) = 3a θ² + 2b θ + d0 = 0
    let mut best: Option<(f64, f64)> = None;
    let mut consider = |t: f64| {
        if t > 1e-9 && t < 1.0 - 1e-9 {
            let v = eval(t);
            if best.is_none_or(|(_, bv)| v < bv) {
                best = Some((t, v));
            }
        }
    };
    if a.abs() < 1e-300 {
        if b.abs() > 1e-300 {
            consider(-d0 / (2.0 * b));
        }
    } else {
        let disc = b * b - 3.0 * a * d0;
        if disc >= 0.0 {
            let r = disc.sqrt();
            consider((-b + r) / (3.0 * a));
            consider((-b - r) / (3.0 * a));
        }
    }
    best
}
