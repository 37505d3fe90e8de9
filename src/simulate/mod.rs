//! The event-driven stick-slip integrator.
//!
//! An explicit loop over phases — slip+ (`v_rel > 0`), slip− (`v_rel < 0`),
//! stick (`x2 = vb`) and open contact (`N ≤ 0`, unilateral contact only).
//! Inside a phase the equations are smooth and DOP853 integrates them with
//! error control. Every phase has *guards*, functions `g(s)` that are
//! positive inside the phase; when a step makes one non-positive the
//! crossing is located with Hénon's method (M. Hénon, Physica D 5, 1982):
//! the guard itself becomes the independent variable,
//! `d(s, t)/dg = f(s)/ġ(s)`, and one Runge–Kutta step of size `−g(s_n)`
//! lands on the surface. Runge–Kutta methods preserve affine invariants
//! exactly, and every guard of the built-in laws is affine in the state, so
//! the landed state satisfies `g = 0` to round-off.
//!
//! Decisions at `v_rel = 0` (MODEL.md): the block sticks when the force
//! needed to keep ẋ2 = 0 lies within the static band, otherwise it slips in
//! the direction the net force drives. When a law's kinetic force at zero
//! speed exceeds its static limit (the printed convention with μ0 < 1 does
//! this), slipping that way would stop at once; the consistent (Filippov)
//! reading is that the block stays stuck until the needed force also
//! exceeds the kinetic one, so the band used is the wider of the two. For
//! the derived convention the two coincide.
//!
//! Each call of [`Simulator::step`] returns a [`StepOutcome`]; results go to
//! a [`Sink`] (see [`sink`]).

mod dop853_tableau;
pub mod rk;
pub mod sink;

use std::fmt;

use serde::Serialize;

use crate::model::{FrictionLaw, Model, Slip};
use rk::{DenseStep, Dop853, Tolerances};
pub use sink::{EventLog, Segment, Sink, Summary, TrajectoryRecorder};

/// The state x1, x2, y1, y2 (the block-only rig leaves y1 = y2 = 0).
pub type State = [f64; 4];
/// The state with the time τ appended: what Hénon's steps integrate.
type Timed = [f64; 5];
/// Where a Hénon step landed, (τ, state), and the guard's residual there.
type Landing = ((f64, State), f64);

/// A phase of motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Phase {
    #[serde(rename = "slip+")]
    SlipPositive,
    #[serde(rename = "slip-")]
    SlipNegative,
    #[serde(rename = "stick")]
    Stick,
    #[serde(rename = "open")]
    Open,
}

impl Phase {
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::SlipPositive => "slip+",
            Phase::SlipNegative => "slip-",
            Phase::Stick => "stick",
            Phase::Open => "open",
        }
    }

    fn slip(self) -> Option<Slip> {
        match self {
            Phase::SlipPositive => Some(Slip::Positive),
            Phase::SlipNegative => Some(Slip::Negative),
            _ => None,
        }
    }
}

impl fmt::Display for Phase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A transition between phases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    SlipToStick,
    StickToSlip,
    Reversal,
    ContactOpen,
    ContactClose,
}

impl EventKind {
    pub const ALL: [EventKind; 5] = [
        EventKind::SlipToStick,
        EventKind::StickToSlip,
        EventKind::Reversal,
        EventKind::ContactOpen,
        EventKind::ContactClose,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::SlipToStick => "slip_to_stick",
            EventKind::StickToSlip => "stick_to_slip",
            EventKind::Reversal => "reversal",
            EventKind::ContactOpen => "contact_open",
            EventKind::ContactClose => "contact_close",
        }
    }
}

/// A located transition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Event {
    pub t: f64,
    pub kind: EventKind,
    pub from: Phase,
    pub to: Phase,
    /// x1, x2, y1, y2 at the event (after projection onto the surface).
    pub state: [f64; 4],
    /// The switching function at the landed state, before projection: how
    /// far from the surface Hénon's step ended (round-off when all is well).
    pub residual: f64,
}

/// What one call of [`Simulator::step`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepOutcome {
    /// A step inside the current phase.
    Continue,
    /// A step that ended on a switching surface; the phase has changed.
    Event(Event),
    /// The end time is reached.
    End,
}

/// Integrator settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub rtol: f64,
    pub atol: f64,
    pub t_end: f64,
    /// Largest step in τ (keeps guard sampling fine enough to see a guard
    /// dip below zero and back inside one step).
    pub max_step: f64,
    /// Fixed step size instead of error control (for convergence studies).
    pub fixed_step: Option<f64>,
    /// Give up after this many events.
    pub max_events: Option<u64>,
    /// Give up after this many steps.
    pub max_steps: Option<u64>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            rtol: 1e-9,
            atol: 1e-12,
            t_end: 100.0,
            max_step: 1.0,
            fixed_step: None,
            max_events: None,
            max_steps: None,
        }
    }
}

/// Why a simulation stopped early.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum SimError {
    #[error("setting `{name}`: expected {expected}")]
    InvalidSetting {
        name: &'static str,
        expected: String,
    },
    #[error("initial state: expected {expected}")]
    InvalidInitialState { expected: String },
    #[error("step size {h:e} too small at τ = {t} (the tolerance cannot be met)")]
    StepSizeTooSmall { t: f64, h: f64 },
    #[error("the state is no longer finite at τ = {t} (the motion blows up)")]
    NonFinite { t: f64 },
    #[error(
        "events accumulate at τ = {t}: {count} events within {span:e} time units \
         (a Zeno point; the model has no well-defined continuation there)"
    )]
    EventAccumulation { t: f64, count: usize, span: f64 },
    #[error("event budget of {max} exceeded at τ = {t}")]
    EventBudget { t: f64, max: u64 },
    #[error("step budget of {max} exceeded at τ = {t}")]
    StepBudget { t: f64, max: u64 },
    #[error("could not land on the {guard} surface near τ = {t}")]
    EventLocation { t: f64, guard: &'static str },
}

/// Counters of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Stats {
    pub steps: u64,
    pub rejected: u64,
    pub events: u64,
    pub evaluations: u64,
}

/// A switching function of a phase, positive inside it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Guard {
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
    fn name(self) -> &'static str {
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
const ZENO_WINDOW: usize = 64;

/// The simulator of one model from one initial state.
#[derive(Debug, Clone)]
pub struct Simulator {
    model: Model,
    settings: Settings,
    tol: Tolerances,
    rk: Dop853<4>,
    /// A second stepper for Hénon's steps, so that locating an event never
    /// overwrites the stages the trial step's dense output is built from.
    rk_event: Dop853<5>,
    t: f64,
    s: State,
    f: State,
    phase: Phase,
    h: f64,
    stats: Stats,
    recent_events: [f64; ZENO_WINDOW],
    finished: bool,
}

impl Simulator {
    /// A simulator starting at time `t0` from `x0` = (x1, x2, y1, y2), or
    /// (x1, x2) for the block-only rig.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] / [`SimError::InvalidInitialState`].
    pub fn new(model: Model, x0: &[f64], t0: f64, settings: Settings) -> Result<Self, SimError> {
        let dim = model.dim();
        if x0.len() != dim {
            return Err(SimError::InvalidInitialState {
                expected: format!(
                    "{dim} values ({}), got {}",
                    if dim == 4 { "x1,x2,y1,y2" } else { "x1,x2" },
                    x0.len()
                ),
            });
        }
        if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
            return Err(SimError::InvalidInitialState {
                expected: format!("finite numbers, component {} is {}", i + 1, x0[i]),
            });
        }
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SimError::InvalidSetting {
                    name,
                    expected: format!("a positive number, got {v}"),
                })
            }
        };
        positive("rtol", settings.rtol)?;
        if !(settings.atol.is_finite() && settings.atol >= 0.0) {
            return Err(SimError::InvalidSetting {
                name: "atol",
                expected: format!("a number ≥ 0, got {}", settings.atol),
            });
        }
        if settings.rtol < 1e-14 {
            return Err(SimError::InvalidSetting {
                name: "rtol",
                expected: "at least 1e-14 (below that round-off dominates)".into(),
            });
        }
        if !(t0.is_finite() && settings.t_end.is_finite() && settings.t_end >= t0) {
            return Err(SimError::InvalidSetting {
                name: "t_end",
                expected: format!("a finite end time ≥ the start time {t0}"),
            });
        }
        if settings.max_step.is_nan() || settings.max_step <= 0.0 {
            return Err(SimError::InvalidSetting {
                name: "max_step",
                expected: "a positive step".into(),
            });
        }
        if let Some(h) = settings.fixed_step {
            positive("fixed_step", h)?;
        }
        let mut s = [0.0; 4];
        s[..dim].copy_from_slice(x0);
        let mut sim = Simulator {
            tol: Tolerances {
                rtol: settings.rtol,
                atol: settings.atol,
            },
            rk: Dop853::new(dim),
            rk_event: Dop853::new(dim),
            t: t0,
            model,
            settings,
            s,
            f: [0.0; 4],
            phase: Phase::Open,
            h: 0.0,
            stats: Stats::default(),
            recent_events: [f64::NEG_INFINITY; ZENO_WINDOW],
            finished: false,
        };
        sim.phase = sim.initial_phase();
        if sim.phase == Phase::Stick {
            sim.s[1] = sim.model.coef.vb;
        }
        sim.f = sim.rhs(sim.phase, &sim.s);
        sim.h = match settings.fixed_step {
            Some(h) => h,
            None => {
                let phase = sim.phase;
                let model = &sim.model;
                let mut f = |y: &State| rhs(model, phase, y);
                rk::initial_step(&mut f, &sim.s, &sim.f, dim, sim.tol, settings.max_step)
            }
        };
        Ok(sim)
    }

    pub fn model(&self) -> &Model {
        &self.model
    }
    pub fn settings(&self) -> &Settings {
        &self.settings
    }
    /// Current time τ.
    pub fn time(&self) -> f64 {
        self.t
    }
    /// Current x1, x2, y1, y2.
    pub fn state(&self) -> State {
        self.s
    }
    pub fn phase(&self) -> Phase {
        self.phase
    }
    pub fn stats(&self) -> Stats {
        Stats {
            evaluations: self.rk.evaluations + self.rk_event.evaluations,
            ..self.stats
        }
    }

    fn rhs(&self, phase: Phase, s: &State) -> State {
        rhs(&self.model, phase, s)
    }

    fn initial_phase(&self) -> Phase {
        let n = self.model.normal(&self.s);
        if self.model.contact_open(n) {
            return Phase::Open;
        }
        let v = self.model.relative_velocity(&self.s);
        if v > 0.0 {
            Phase::SlipPositive
        } else if v < 0.0 {
            Phase::SlipNegative
        } else {
            decide(&self.model, &self.s)
        }
    }

    fn guards(&self, phase: Phase) -> ([Guard; 3], usize) {
        let opens = self.model.contact == crate::model::Contact::Unilateral;
        let mut g = [Guard::ContactOpens; 3];
        let mut n = 0;
        let mut push = |x: Guard| {
            g[n] = x;
            n += 1;
        };
        match phase {
            Phase::SlipPositive => push(Guard::SlipEnds(1)),
            Phase::SlipNegative => push(Guard::SlipEnds(-1)),
            Phase::Stick => {
                push(Guard::StickUpper);
                push(Guard::StickLower);
            }
            Phase::Open => push(Guard::ContactCloses),
        }
        if opens && phase != Phase::Open {
            push(Guard::ContactOpens);
        }
        (g, n)
    }

    /// Advances by one step (or to the next event) and reports it to `sink`.
    ///
    /// # Errors
    /// A [`SimError`] when the tolerance cannot be met, the state blows up,
    /// events accumulate or a budget is exhausted.
    pub fn step(&mut self, sink: &mut impl Sink) -> Result<StepOutcome, SimError> {
        let t_end = self.settings.t_end;
        let t = self.t;
        if self.finished || t >= t_end {
            self.finished = true;
            return Ok(StepOutcome::End);
        }
        if let Some(max) = self.settings.max_steps {
            if self.stats.steps >= max {
                return Err(SimError::StepBudget { t, max });
            }
        }
        let phase = self.phase;
        let (guards, n_guards) = self.guards(phase);
        let guards = &guards[..n_guards];

        // 1. An accepted trial step inside the phase.
        let (h, y1) = self.accepted_trial(t_end)?;
        let reaches_end = t + h >= t_end;
        let t1 = if reaches_end { t_end } else { t + h };
        let f1 = self.rk.last_derivative();

        // 2. Which guards crossed? Endpoint sign changes, plus dips found by
        //    the cubic Hermite interpolant of g and confirmed on the dense output.
        let mut dense: Option<DenseStep<4>> = None;
        // (guard, g at the step's start, θ by which it is negative)
        let mut crossed: [(Guard, f64, f64); 3] = [(Guard::ContactOpens, 0.0, 1.0); 3];
        let mut n_crossed = 0;
        for &g in guards {
            let (g0, gd0) = guard_value(&self.model, g, &self.s, &self.f);
            let (g1, gd1) = guard_value(&self.model, g, &y1, &f1);
            let theta_hi = if g1 < 0.0 {
                Some(1.0)
            } else {
                match hermite_minimum(g0, h * gd0, g1, h * gd1) {
                    Some((theta, value)) if value < 0.0 => {
                        let d = self.dense_for(phase, &y1, h, &mut dense);
                        let (gm, _) = self.guard_at(g, phase, &d.at(theta));
                        (gm < 0.0).then_some(theta)
                    }
                    _ => None,
                }
            };
            if let Some(theta_hi) = theta_hi {
                crossed[n_crossed] = (g, g0, theta_hi);
                n_crossed += 1;
            }
        }

        if n_crossed == 0 {
            // No event: accept the step.
            if sink.wants_dense(t, t1) {
                self.dense_for(phase, &y1, h, &mut dense);
            }
            sink.segment(&Segment::new(
                phase,
                (t, &self.s),
                (t1, &y1),
                dense.as_ref(),
                h,
            ));
            self.s = y1;
            self.t = t1;
            self.f = f1;
            self.stats.steps += 1;
            if reaches_end {
                self.finished = true;
                return Ok(StepOutcome::End);
            }
            return Ok(StepOutcome::Continue);
        }

        // 3. Land on the first crossing with Hénon's step: straight from the
        //    step's start when a single guard crossed by the step's end (the
        //    classic method), otherwise — or when that step fails its error
        //    test — from the dense-output state at the first root.
        let classic = if n_crossed == 1 && crossed[0].2 == 1.0 {
            self.henon_from_start(crossed[0].0, phase, h)
        } else {
            None
        };
        let (guard, (t_event, landed), residual) = match classic {
            Some((y, r)) => (crossed[0].0, y, r),
            None => {
                let d = self.dense_for(phase, &y1, h, &mut dense);
                let (guard, theta) = crossed[..n_crossed]
                    .iter()
                    .map(|&(g, g0, hi)| (g, self.first_root(g, phase, &d, g0, hi)))
                    .fold(None, |best: Option<(Guard, f64)>, c| match best {
                        Some(b) if b.1 <= c.1 => Some(b),
                        _ => Some(c),
                    })
                    .expect("at least one crossing");
                let (y, r) = self.henon_from(guard, phase, (t + theta * h, &d.at(theta)), h)?;
                (guard, y, r)
            }
        };
        if dense.is_none() && sink.wants_dense(t, t_event) {
            self.dense_for(phase, &y1, h, &mut dense);
        }
        sink.segment(&Segment::new(
            phase,
            (t, &self.s),
            (t_event, &landed),
            dense.as_ref(),
            h,
        ));
        self.stats.steps += 1;

        // 4. Decide the next phase.
        let mut s = landed;
        let (to, kind) = self.transition(phase, guard, &mut s);
        self.s = s;
        self.t = t_event;
        self.phase = to;
        self.f = self.rhs(to, &self.s);
        let Some(kind) = kind else {
            // A grazing touch that keeps the phase: not an event.
            return Ok(StepOutcome::Continue);
        };
        let event = Event {
            t: t_event,
            kind,
            from: phase,
            to,
            state: s,
            residual,
        };
        self.register_event(t_event)?;
        sink.event(&event);
        Ok(StepOutcome::Event(event))
    }

    /// Runs to the end time.
    ///
    /// # Errors
    /// As [`Simulator::step`].
    pub fn run(&mut self, sink: &mut impl Sink) -> Result<Stats, SimError> {
        while self.step(sink)? != StepOutcome::End {}
        Ok(self.stats())
    }

    /// Tries steps until one passes the error test; returns its size and end
    /// state (and leaves its stages in the stepper).
    fn accepted_trial(&mut self, t_end: f64) -> Result<(f64, State), SimError> {
        let t = self.t;
        let phase = self.phase;
        let model = &self.model;
        let mut f = |y: &State| rhs(model, phase, y);
        let mut rejected = false;
        loop {
            let mut h = self.h.min(self.settings.max_step);
            if let Some(fixed) = self.settings.fixed_step {
                h = fixed;
            }
            if t + h > t_end || (t_end - (t + h)) < 1e-12 * h {
                h = t_end - t;
            }
            let a = self.rk.attempt(&mut f, &self.s, &self.f, h, self.tol);
            if !a.y_new.iter().all(|v| v.is_finite()) {
                if self.settings.fixed_step.is_some() {
                    return Err(SimError::NonFinite { t });
                }
                self.h = h * 0.2;
            } else if self.settings.fixed_step.is_some() || a.error <= 1.0 {
                if self.settings.fixed_step.is_none() {
                    // As in Hairer's code: no growth right after a rejection.
                    let grow = rk::step_factor(a.error);
                    self.h = h * if rejected { grow.min(1.0) } else { grow };
                }
                return Ok((h, a.y_new));
            } else {
                self.stats.rejected += 1;
                rejected = true;
                self.h = h * rk::step_factor(a.error).min(0.9);
            }
            if self.h < 1e-14 * t.abs().max(1.0) {
                return Err(SimError::StepSizeTooSmall { t, h: self.h });
            }
        }
    }

    fn dense_for(
        &mut self,
        phase: Phase,
        y1: &State,
        h: f64,
        slot: &mut Option<DenseStep<4>>,
    ) -> DenseStep<4> {
        if let Some(d) = slot {
            return *d;
        }
        let model = &self.model;
        let mut f = |y: &State| rhs(model, phase, y);
        let d = self.rk.dense(&mut f, &self.s, y1, h);
        *slot = Some(d);
        d
    }

    fn guard_at(&self, g: Guard, phase: Phase, s: &State) -> (f64, f64) {
        let f = self.rhs(phase, s);
        guard_value(&self.model, g, s, &f)
    }

    /// The first θ in (0, θ_hi] where the guard vanishes on the dense
    /// output (bracketed: g ≥ 0 at 0, g < 0 at θ_hi); Illinois regula falsi.
    fn first_root(&self, g: Guard, phase: Phase, d: &DenseStep<4>, g0: f64, theta_hi: f64) -> f64 {
        let value = |th: f64| self.guard_at(g, phase, &d.at(th)).0;
        let (mut a, mut fa) = (0.0, g0.max(0.0));
        let (mut b, mut fb) = (theta_hi, value(theta_hi));
        if fa == 0.0 {
            // The guard starts on its surface (the phase began there); the
            // crossing we want is the later one, so bracket away from 0.
            let mut lo = theta_hi;
            for _ in 0..60 {
                let mid = 0.5 * lo;
                let v = value(mid);
                if v > 0.0 {
                    (a, fa) = (mid, v);
                    break;
                }
                lo = mid;
            }
            if fa == 0.0 {
                return 0.0;
            }
        }
        let mut side = 0;
        for _ in 0..100 {
            let c = (a * fb - b * fa) / (fb - fa);
            if !(c > a && c < b) || (b - a) < 1e-15 {
                break;
            }
            let fc = value(c);
            if fc >= 0.0 {
                a = c;
                fa = fc;
                if side == 1 {
                    fb *= 0.5;
                }
                side = 1;
            } else {
                b = c;
                fb = fc;
                if side == -1 {
                    fa *= 0.5;
                }
                side = -1;
            }
            if fc.abs() < 1e-15 {
                break;
            }
        }
        b
    }

    /// Hénon's classic landing from the step's start, when the guard
    /// approaches its surface there; `None` if the step fails its error test
    /// or leaves the trial step's time span.
    fn henon_from_start(&mut self, guard: Guard, phase: Phase, h: f64) -> Option<Landing> {
        let (g0, gd0) = guard_value(&self.model, guard, &self.s, &self.f);
        if !(g0 > 0.0 && gd0 < 0.0) {
            return None;
        }
        let start = self.s;
        let (landed, err) = self.henon_land(guard, phase, (self.t, &start), -g0, h)?;
        (self.settings.fixed_step.is_some() || err <= 1.0).then_some(landed)
    }

    /// Hénon's landing from `start`, a dense-output state next to the
    /// surface (a step of size −g(start) in g, far below the tolerance's
    /// scale, so its error estimate is not consulted).
    fn henon_from(
        &mut self,
        guard: Guard,
        phase: Phase,
        start: (f64, &State),
        h: f64,
    ) -> Result<Landing, SimError> {
        let (gs, _) = self.guard_at(guard, phase, start.1);
        match self.henon_land(guard, phase, start, -gs, h) {
            Some((landed, _err)) => Ok(landed),
            None => Err(SimError::EventLocation {
                t: self.t,
                guard: guard.name(),
            }),
        }
    }

    /// A Hénon step of size `dg` from `start` that must end inside the trial
    /// step `[t, t + h]`: the landed time and state with the guard's
    /// residual there, and the step's error norm.
    fn henon_land(
        &mut self,
        guard: Guard,
        phase: Phase,
        start: (f64, &State),
        dg: f64,
        h: f64,
    ) -> Option<(Landing, f64)> {
        let ((t, y), err) = self.henon_step(guard, phase, start, dg)?;
        let t0 = self.t;
        if !(t >= t0 - 1e-12 * h && t <= t0 + h * (1.0 + 1e-9)) {
            return None;
        }
        let residual = self.guard_at(guard, phase, &y).0;
        Some((((t, y), residual), err))
    }

    /// One Runge–Kutta step in the independent variable g, of size `dg`, on
    /// the state with time appended: `d(s, t)/dg = (f(s), 1)/ġ(s)`.
    fn henon_step(
        &mut self,
        guard: Guard,
        phase: Phase,
        start: (f64, &State),
        dg: f64,
    ) -> Option<((f64, State), f64)> {
        let (t0, x0) = start;
        if dg == 0.0 {
            return Some(((t0, *x0), 0.0));
        }
        let model = &self.model;
        let mut fg = |y: &Timed| {
            let x = [y[0], y[1], y[2], y[3]];
            let f = rhs(model, phase, &x);
            let (_, gd) = guard_value(model, guard, &x, &f);
            let inv = 1.0 / gd;
            [f[0] * inv, f[1] * inv, f[2] * inv, f[3] * inv, inv]
        };
        let y0: Timed = [x0[0], x0[1], x0[2], x0[3], t0];
        let f0 = fg(&y0);
        if !f0.iter().all(|v| v.is_finite()) {
            return None;
        }
        let a = self.rk_event.attempt(&mut fg, &y0, &f0, dg, self.tol);
        let y = a.y_new;
        y.iter()
            .all(|v| v.is_finite())
            .then_some(((y[4], [y[0], y[1], y[2], y[3]]), a.error))
    }

    /// The phase after landing on `guard`, with the state projected onto the
    /// surface where the surface is a coordinate (x2 = vb).
    fn transition(&self, from: Phase, guard: Guard, s: &mut State) -> (Phase, Option<EventKind>) {
        let m = &self.model;
        match guard {
            Guard::SlipEnds(_) => {
                s[1] = m.coef.vb;
                let to = decide(m, s);
                let kind = match to {
                    Phase::Stick => Some(EventKind::SlipToStick),
                    Phase::Open => Some(EventKind::ContactOpen),
                    p if p == from => None,
                    _ => Some(EventKind::Reversal),
                };
                (to, kind)
            }
            Guard::StickUpper => (Phase::SlipPositive, Some(EventKind::StickToSlip)),
            Guard::StickLower => (Phase::SlipNegative, Some(EventKind::StickToSlip)),
            Guard::ContactOpens => (Phase::Open, Some(EventKind::ContactOpen)),
            Guard::ContactCloses => {
                let v = m.relative_velocity(s);
                let to = if v > 0.0 {
                    Phase::SlipPositive
                } else if v < 0.0 {
                    Phase::SlipNegative
                } else {
                    decide_in_contact(m, s)
                };
                if to == Phase::Stick {
                    s[1] = m.coef.vb;
                }
                (to, Some(EventKind::ContactClose))
            }
        }
    }

    fn register_event(&mut self, t: f64) -> Result<(), SimError> {
        self.stats.events += 1;
        if let Some(max) = self.settings.max_events {
            if self.stats.events > max {
                return Err(SimError::EventBudget { t, max });
            }
        }
        let i = (self.stats.events as usize) % ZENO_WINDOW;
        let oldest = self.recent_events[i];
        self.recent_events[i] = t;
        let span = t - oldest;
        if span <= 1e-9 * t.abs().max(1.0) {
            return Err(SimError::EventAccumulation {
                t,
                count: ZENO_WINDOW,
                span,
            });
        }
        Ok(())
    }
}

/// The right-hand side of a phase.
#[inline]
fn rhs(m: &Model, phase: Phase, s: &State) -> State {
    let vb = m.coef.vb;
    match phase {
        Phase::Stick => [vb, 0.0, s[3], m.angle_acceleration(s, vb)],
        Phase::Open => [
            s[1],
            m.block_acceleration(s, 0.0),
            s[3],
            m.angle_acceleration(s, s[1]),
        ],
        Phase::SlipPositive | Phase::SlipNegative => {
            let slip = phase.slip().expect("slip phase");
            // The phase's smooth extension: speed = ±v_rel even where a stage
            // overshoots the surface, so that the guard is a smooth function.
            let speed = slip.sign() * m.relative_velocity(s);
            let t = m.law.kinetic(slip, speed, m.normal(s)).value;
            [
                s[1],
                m.block_acceleration(s, t),
                s[3],
                m.angle_acceleration(s, s[1]),
            ]
        }
    }
}

/// The stick band widened by the kinetic forces at zero speed (see the
/// module docs), with the slopes of its ends in N.
fn effective_band(m: &Model, n: f64) -> (f64, f64, f64, f64) {
    let band = m.law.stick_band(n);
    let kp = m.law.kinetic(Slip::Positive, 0.0, n);
    let kn = m.law.kinetic(Slip::Negative, 0.0, n);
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
fn decide(m: &Model, s: &State) -> Phase {
    if m.contact_open(m.normal(s)) {
        return Phase::Open;
    }
    decide_in_contact(m, s)
}

fn decide_in_contact(m: &Model, s: &State) -> Phase {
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
fn guard_value(m: &Model, g: Guard, s: &[f64], f: &[f64]) -> (f64, f64) {
    let c = &m.coef;
    let n_rate = || -c.beta2 * f[2] - c.eta2 * f[3];
    match g {
        Guard::SlipEnds(sign) => {
            let sg = f64::from(sign);
            (sg * (c.vb - s[1]), -sg * f[1])
        }
        Guard::ContactOpens => (m.normal(s), n_rate()),
        Guard::ContactCloses => (-m.normal(s), -n_rate()),
        Guard::StickUpper | Guard::StickLower => {
            let n = m.normal(s);
            let (lo, hi, dlo, dhi) = effective_band(m, n);
            let need = m.required_force(s);
            let need_rate = c.ax * f[0] + c.ay * f[2] + c.eta1 * f[3];
            if g == Guard::StickUpper {
                (hi - need, dhi * n_rate() - need_rate)
            } else {
                (need - lo, need_rate - dlo * n_rate())
            }
        }
    }
}

/// The minimum over θ ∈ (0, 1) of the cubic Hermite interpolant with values
/// `p0, p1` and scaled slopes `d0 = h·ġ0, d1 = h·ġ1`, if it is interior.
fn hermite_minimum(p0: f64, d0: f64, p1: f64, d1: f64) -> Option<(f64, f64)> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accumulating_events_stop_the_run_with_an_error() {
        // 65 events within 1e-9 time units are a Zeno point, not a motion.
        let model = Model::new(
            crate::model::Params::default(),
            crate::model::LawKind::Mu1,
            crate::model::RigKind::TwoDof,
            crate::model::Conventions::Derived,
            crate::model::Contact::Unilateral,
        )
        .unwrap();
        let mut sim = Simulator::new(model, &[0.0; 4], 0.0, Settings::default()).unwrap();
        // Events spread out are fine…
        for i in 0..200 {
            sim.register_event(f64::from(i) * 0.1).unwrap();
        }
        // …but a burst at one instant is refused once the window fills.
        let mut result = Ok(());
        for i in 0..=ZENO_WINDOW {
            result = sim.register_event(30.0 + i as f64 * 1e-12);
            if result.is_err() {
                break;
            }
        }
        assert!(matches!(result, Err(SimError::EventAccumulation { .. })));
        let budget = Settings {
            max_events: Some(3),
            ..Settings::default()
        };
        let model = sim.model().clone();
        let mut sim = Simulator::new(model, &[0.0; 4], 0.0, budget).unwrap();
        for i in 0..3 {
            sim.register_event(f64::from(i)).unwrap();
        }
        assert!(matches!(
            sim.register_event(4.0),
            Err(SimError::EventBudget { max: 3, .. })
        ));
    }

    #[test]
    fn hermite_minimum_finds_a_dip() {
        // g(θ) = (θ − 0.5)² − 0.01 sampled at the ends: p0 = p1 = 0.24,
        // slopes −1 and +1; the cubic equals the parabola (a = 0), minimum
        // −0.01 at θ = 0.5.
        let (t, v) = hermite_minimum(0.24, -1.0, 0.24, 1.0).unwrap();
        assert!((t - 0.5).abs() < 1e-12 && (v + 0.01).abs() < 1e-12);
        // A monotone guard has no interior minimum.
        assert!(hermite_minimum(1.0, -0.5, 0.5, -0.5).is_none());
    }
}
