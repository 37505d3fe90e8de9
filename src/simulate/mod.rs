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
//! When a guard's value and rate predict its surface within the coming
//! step, that Hénon step from the step's start is tried first: when it
//! passes its error test and no other guard leaves the phase before it, it
//! is the step, and the trial step that would only have found the crossing
//! is saved. The step-size controller predicts too (Gustafsson's controller,
//! taking the smaller step), and the first step after a transition takes the
//! size that suited the previous occurrence of the same transition.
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
pub mod dynamic;
mod equations;
mod henon;
pub mod rk;
pub mod rosenbrock;
pub mod rsf;
pub mod sink;
use equations::*;
pub use equations::{phase_jacobian, phase_rhs, surface_gradient};

use serde::Serialize;

pub use crate::model::Phase;
use crate::model::{Direction, FrictionLaw, Law, Model};
use rk::{DenseStep, Dop853, Tolerances};
pub use sink::{EventLog, Segment, Sink, Summary, TrajectoryRecorder};

/// The state x1, x2, y1, y2 (the block-only rig leaves y1 = y2 = 0).
pub type State = [f64; 4];
/// The state with the time τ appended: what Hénon's steps integrate.
type Timed = [f64; 5];
/// Where a Hénon step landed, (τ, state), and the guard's residual there.
type Landing = ((f64, State), f64);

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

/// The relative tolerances accepted, exclusive: below 1e-14 round-off
/// dominates, above 1e-2 the events depend on the tolerance.
pub const RTOL_RANGE: (f64, f64) = (1e-14, 1e-2);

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
    #[error("event budget of {max} events (max_events) exceeded at τ = {t}")]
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

/// The simulator of one model from one initial state.
///
/// The seed's Fig. 6 set from its caption's initial state: the block
/// sticks and breaks away once per cycle.
///
/// ```
/// use frictionlab::model::{paper, Contact, Conventions, LawKind, Model, RigKind};
/// use frictionlab::simulate::{EventKind, EventLog, Settings, Simulator};
/// let model = Model::new(
///     paper::fig6(),
///     LawKind::Mu1,
///     RigKind::TwoDof,
///     Conventions::Derived,
///     Contact::Unilateral,
/// )?;
/// let settings = Settings { t_end: 300.0, ..Settings::default() };
/// let mut sim = Simulator::new(model, &[0.0, -0.1, 0.0, -0.1], 0.0, settings)?;
/// let mut log = EventLog::from(0.0);
/// sim.run(&mut log)?;
/// let breakaways = log.events.iter().filter(|e| e.kind == EventKind::StickToSlip).count();
/// assert!(breakaways > 10, "{breakaways}");
/// # Ok::<(), frictionlab::Error>(())
/// ```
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
    /// The proposed size of the next step.
    h: f64,
    /// Size and error (at least 0.01) of the last accepted step of this
    /// phase, for the predictive step-size controller; cleared at events.
    last_accepted: Option<(f64, f64)>,
    /// The transition just made, until the first step after it is accepted.
    entered: Option<(Phase, Phase)>,
    /// For each transition (from, to), the size the first step after its
    /// last occurrence should have had (from that step's error). Stick-slip
    /// motion repeats its transitions, so this is a far better first step
    /// than the size left over from the phase before, which fails often
    /// (stick allows much longer steps than the slip that follows).
    first_step: [[Option<f64>; 4]; 4],
    /// The phase's guards at the current state, value and rate, when the
    /// last step computed them at its end.
    guards_here: Option<[(f64, f64); 3]>,
    stats: Stats,
    recent_events: [f64; ZENO_WINDOW],
    finished: bool,
}

/// Refuses an initial state of the wrong length or not finite.
fn check_initial_state(dim: usize, x0: &[f64]) -> Result<(), SimError> {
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
    Ok(())
}

/// Refuses tolerances outside their ranges, an end time before the start
/// `t0`, and step sizes that are not positive.
fn check_settings(settings: &Settings, t0: f64) -> Result<(), SimError> {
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
    if settings.rtol <= RTOL_RANGE.0 || settings.rtol >= RTOL_RANGE.1 {
        return Err(SimError::InvalidSetting {
            name: "rtol",
            expected: format!(
                "a relative tolerance between {:e} and {:e}, got {:e} (below, round-off \
                 dominates; above, the error control no longer locates events and \
                 the events change with the tolerance)",
                RTOL_RANGE.0, RTOL_RANGE.1, settings.rtol
            ),
        });
    }
    if settings.atol >= RTOL_RANGE.1 {
        return Err(SimError::InvalidSetting {
            name: "atol",
            expected: format!(
                "an absolute tolerance below {:e} (or 0), got {:e}",
                RTOL_RANGE.1, settings.atol
            ),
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
    Ok(())
}

/// The step under way: its phase, the phase's guards, and their values and
/// rates at the step's start.
struct StepStart<'g> {
    phase: Phase,
    guards: &'g [Guard],
    at_start: &'g [(f64, f64)],
}

/// A trial step that passed its error test: its size, its end time (the
/// run's end when it reaches it) and the state and derivative there.
struct Trial {
    h: f64,
    t1: f64,
    y1: State,
    f1: State,
    reaches_end: bool,
}

/// The guards a trial step crossed: (index of the guard, θ by which it is
/// negative), the first `n` of `crossed`; and every guard's value and rate
/// at the step's end.
struct Crossings {
    crossed: [(usize, f64); 3],
    n: usize,
    at_end: [(f64, f64); 3],
}

impl Simulator {
    /// A simulator starting at time `t0` from `x0` = (x1, x2, y1, y2), or
    /// (x1, x2) for the block-only rig.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] / [`SimError::InvalidInitialState`].
    pub fn new(model: Model, x0: &[f64], t0: f64, settings: Settings) -> Result<Self, SimError> {
        let dim = model.dim();
        check_initial_state(dim, x0)?;
        check_settings(&settings, t0)?;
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
            last_accepted: None,
            entered: None,
            first_step: [[None; 4]; 4],
            guards_here: None,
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
        let at_start = self.guards_at_start(guards);
        let at_start = &at_start[..n_guards];

        // 1. A guard heading for its surface within the coming step: try
        //    Hénon's classic landing from here before any trial step. When it
        //    passes, it is the step; otherwise the trial step below decides
        //    (and does not repeat a landing that failed its error test).
        let mut failed_classic = None;
        if let Some(i) = self.predicted_crossing(at_start, t_end) {
            let h = self.proposed_step(t_end);
            match self.henon_from_start(guards[i], at_start[i], phase, h) {
                Some(landing) if self.lands_first(i, phase, guards, at_start, &landing) => {
                    self.report_landing_span(sink, phase, &landing);
                    return self.land(sink, phase, guards[i], landing);
                }
                Some(_) => {}
                None => failed_classic = Some(guards[i]),
            }
        }

        // 2. An accepted trial step inside the phase.
        let (h, y1) = self.accepted_trial(t_end)?;
        let reaches_end = t + h >= t_end;
        let trial = Trial {
            h,
            t1: if reaches_end { t_end } else { t + h },
            y1,
            f1: self.rk.last_derivative(),
            reaches_end,
        };

        // 3. Which guards crossed?
        let start = StepStart {
            phase,
            guards,
            at_start,
        };
        let mut dense: Option<DenseStep<4>> = None;
        let crossings = self.crossings(&start, &trial, &mut dense);
        if crossings.n == 0 {
            return Ok(self.accept(sink, phase, &trial, crossings.at_end, &mut dense));
        }

        // 4. Land on the first crossing.
        self.land_on_first(sink, &start, &trial, &crossings, failed_classic, &mut dense)
    }

    /// The guards' values and rates at the current state: those the last
    /// step computed at its end, or computed here.
    fn guards_at_start(&mut self, guards: &[Guard]) -> [(f64, f64); 3] {
        match self.guards_here.take() {
            Some(values) => values,
            None => {
                let mut values = [(0.0, 0.0); 3];
                for (v, &g) in values.iter_mut().zip(guards) {
                    *v = guard_value(&self.model, g, &self.s, &self.f);
                }
                values
            }
        }
    }

    /// The guards the trial step crossed: endpoint sign changes, plus dips
    /// found by the cubic Hermite interpolant of g and confirmed on the
    /// dense output (computed into `dense` when needed).
    fn crossings(
        &mut self,
        start: &StepStart<'_>,
        trial: &Trial,
        dense: &mut Option<DenseStep<4>>,
    ) -> Crossings {
        let (h, y1, f1) = (trial.h, &trial.y1, &trial.f1);
        let mut crossed = [(0, 1.0); 3];
        let mut n_crossed = 0;
        let mut at_end = [(0.0, 0.0); 3];
        for (i, &g) in start.guards.iter().enumerate() {
            let (g0, gd0) = start.at_start[i];
            let (g1, gd1) = guard_value(&self.model, g, y1, f1);
            at_end[i] = (g1, gd1);
            let theta_hi = if g1 < 0.0 {
                Some(1.0)
            } else {
                match hermite_minimum(g0, h * gd0, g1, h * gd1) {
                    Some((theta, value)) if value < 0.0 => {
                        let d = self.dense_for(start.phase, y1, h, dense);
                        let gm = guard_level(&self.model, g, &d.at(theta));
                        (gm < 0.0).then_some(theta)
                    }
                    _ => None,
                }
            };
            if let Some(theta_hi) = theta_hi {
                crossed[n_crossed] = (i, theta_hi);
                n_crossed += 1;
            }
        }
        Crossings {
            crossed,
            n: n_crossed,
            at_end,
        }
    }

    /// No event: accepts the trial step, reports its segment and keeps the
    /// guards' values `at_end` for the next step.
    fn accept(
        &mut self,
        sink: &mut impl Sink,
        phase: Phase,
        trial: &Trial,
        at_end: [(f64, f64); 3],
        dense: &mut Option<DenseStep<4>>,
    ) -> StepOutcome {
        let (t, t1, h) = (self.t, trial.t1, trial.h);
        if sink.wants_dense(t, t1) {
            self.dense_for(phase, &trial.y1, h, dense);
        }
        sink.segment(&Segment::new(
            phase,
            (t, &self.s),
            (t1, &trial.y1),
            dense.as_ref(),
            h,
        ));
        self.s = trial.y1;
        self.t = t1;
        self.f = trial.f1;
        self.guards_here = Some(at_end);
        self.stats.steps += 1;
        if trial.reaches_end {
            self.finished = true;
            return StepOutcome::End;
        }
        StepOutcome::Continue
    }

    /// Lands on the trial step's first crossing with Hénon's step: straight
    /// from the step's start when a single guard crossed by the step's end
    /// (the classic method, unless it `failed_classic` before the trial),
    /// otherwise — or when that step fails its error test — from the
    /// dense-output state at the first root.
    fn land_on_first(
        &mut self,
        sink: &mut impl Sink,
        start: &StepStart<'_>,
        trial: &Trial,
        crossings: &Crossings,
        failed_classic: Option<Guard>,
        dense: &mut Option<DenseStep<4>>,
    ) -> Result<StepOutcome, SimError> {
        let StepStart {
            phase,
            guards,
            at_start,
        } = *start;
        let (t, h, y1) = (self.t, trial.h, &trial.y1);
        let n_crossed = crossings.n;
        let (i, theta_hi) = crossings.crossed[0];
        let classic = if n_crossed == 1 && theta_hi == 1.0 && failed_classic != Some(guards[i]) {
            self.henon_from_start(guards[i], at_start[i], phase, h)
        } else {
            None
        };
        let (guard, landing) = match classic {
            Some(landing) => (guards[i], landing),
            None => {
                let d = self.dense_for(phase, y1, h, dense);
                let (guard, theta) = crossings.crossed[..n_crossed]
                    .iter()
                    .map(|&(i, hi)| {
                        let g = guards[i];
                        (g, self.first_root(g, &d, at_start[i].0, hi))
                    })
                    .fold(None, |best: Option<(Guard, f64)>, c| match best {
                        Some(b) if b.1 <= c.1 => Some(b),
                        _ => Some(c),
                    })
                    .expect("at least one crossing");
                let landing = self.henon_from(guard, phase, (t + theta * h, &d.at(theta)), h)?;
                (guard, landing)
            }
        };
        let (t_event, landed) = landing.0;
        if dense.is_none() && sink.wants_dense(t, t_event) {
            self.dense_for(phase, y1, h, dense);
        }
        sink.segment(&Segment::new(
            phase,
            (t, &self.s),
            (t_event, &landed),
            dense.as_ref(),
            h,
        ));
        self.land(sink, phase, guard, landing)
    }

    /// The size of the coming trial step.
    fn proposed_step(&self, t_end: f64) -> f64 {
        let h = match self.settings.fixed_step {
            Some(fixed) => fixed,
            None => self.h.min(self.settings.max_step),
        };
        let t = self.t;
        if t + h > t_end || (t_end - (t + h)) < 1e-12 * h {
            t_end - t
        } else {
            h
        }
    }

    /// Which guard (index) is predicted, linearly from its value and rate
    /// `at_start`, to reach its surface first within the coming step.
    fn predicted_crossing(&self, at_start: &[(f64, f64)], t_end: f64) -> Option<usize> {
        if self.settings.fixed_step.is_some() {
            // Convergence studies take the steps they are given.
            return None;
        }
        let h = self.proposed_step(t_end);
        let mut first: Option<(usize, f64)> = None;
        for (i, &(g0, gd0)) in at_start.iter().enumerate() {
            if g0 > 0.0 && gd0 < 0.0 {
                let tau = -g0 / gd0;
                if tau <= h && first.is_none_or(|(_, best)| tau < best) {
                    first = Some((i, tau));
                }
            }
        }
        first.map(|(i, _)| i)
    }

    /// Whether `landing`, on guard `index` and made without a trial step, is
    /// the first crossing: that guard arrives transversally, and every other
    /// guard stays positive over the span (at its end, and on the cubic
    /// Hermite interpolant in between, as the trial step checks).
    fn lands_first(
        &self,
        index: usize,
        phase: Phase,
        guards: &[Guard],
        at_start: &[(f64, f64)],
        landing: &Landing,
    ) -> bool {
        let ((t_event, landed), _) = *landing;
        let h = t_event - self.t;
        if h <= 0.0 {
            return false;
        }
        let f1 = self.rhs(phase, &landed);
        guards.iter().enumerate().all(|(i, &g)| {
            let (g1, gd1) = guard_value(&self.model, g, &landed, &f1);
            if i == index {
                return gd1 < 0.0;
            }
            let (g0, gd0) = at_start[i];
            g1 >= 0.0
                && !matches!(hermite_minimum(g0, h * gd0, g1, h * gd1), Some((_, v)) if v < 0.0)
        })
    }

    /// Reports the segment from the current state to a landing made without
    /// a trial step. A sink that wants dense output gets it from one step
    /// over the segment (no longer than the step the controller proposed),
    /// or from several sub-segments if that one fails its error test; the
    /// stepping itself never depends on the sink.
    fn report_landing_span(&mut self, sink: &mut impl Sink, phase: Phase, landing: &Landing) {
        let ((t_event, landed), _) = *landing;
        if !sink.wants_dense(self.t, t_event) {
            let segment = Segment::new(phase, (self.t, &self.s), (t_event, &landed), None, 0.0);
            sink.segment(&segment);
            return;
        }
        let (mut t0, mut y, mut fy) = (self.t, self.s, self.f);
        let mut h = t_event - t0;
        loop {
            let rest = t_event - t0;
            let a = with_rhs!(&self.model, phase, |f| self
                .rk
                .attempt(f, &y, &fy, h, self.tol));
            let passes = a.error <= 1.0 && a.y_new.iter().all(|v| v.is_finite());
            if !passes && h > 1e-3 * (t_event - self.t) {
                h *= rk::step_factor(a.error).min(0.9);
                continue;
            }
            let d = with_rhs!(&self.model, phase, |f| self.rk.dense(f, &y, &a.y_new, h));
            let last = h == rest;
            let (t1, y1) = if last {
                (t_event, landed)
            } else {
                (t0 + h, a.y_new)
            };
            sink.segment(&Segment::new(phase, (t0, &y), (t1, &y1), Some(&d), h));
            if last {
                return;
            }
            (t0, y, fy) = (t1, y1, self.rk.last_derivative());
            h = t_event - t0;
        }
    }

    /// Ends the step on `guard`'s surface (its segment already reported)
    /// and moves into the next phase.
    fn land(
        &mut self,
        sink: &mut impl Sink,
        phase: Phase,
        guard: Guard,
        ((t_event, landed), residual): Landing,
    ) -> Result<StepOutcome, SimError> {
        self.stats.steps += 1;

        // Decide the next phase.
        let mut s = landed;
        let (to, kind) = self.transition(phase, guard, &mut s);
        self.s = s;
        self.t = t_event;
        self.phase = to;
        self.guards_here = None;
        self.f = self.rhs(to, &self.s);
        self.last_accepted = None;
        if to != phase {
            self.entered = Some((phase, to));
            if let Some(h) = self.first_step[phase as usize][to as usize] {
                self.h = h;
            }
        }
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
        let mut rejected = false;
        loop {
            let h = self.proposed_step(t_end);
            let a = with_rhs!(&self.model, phase, |f| self
                .rk
                .attempt(f, &self.s, &self.f, h, self.tol));
            if !a.y_new.iter().all(|v| v.is_finite()) {
                if self.settings.fixed_step.is_some() {
                    return Err(SimError::NonFinite { t });
                }
                self.h = h * 0.2;
            } else if self.settings.fixed_step.is_some() || a.error <= 1.0 {
                if self.settings.fixed_step.is_none() {
                    if let Some((from, to)) = self.entered.take() {
                        self.first_step[from as usize][to as usize] =
                            Some(h * rk::step_factor(a.error));
                    }
                    let grow = rk::predictive_factor(a.error, h, self.last_accepted);
                    self.last_accepted = Some((h, a.error.max(0.01)));
                    // As in Hairer's code: no growth right after a rejection.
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
        let d = with_rhs!(&self.model, phase, |f| self.rk.dense(f, &self.s, y1, h));
        *slot = Some(d);
        d
    }

    /// The first θ in (0, θ_hi] where the guard vanishes on the dense
    /// output (bracketed: g ≥ 0 at 0, g < 0 at θ_hi); Illinois regula falsi.
    fn first_root(&self, g: Guard, d: &DenseStep<4>, g0: f64, theta_hi: f64) -> f64 {
        let value = |th: f64| guard_level(&self.model, g, &d.at(th));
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
    #[test]
    fn asking_for_dense_output_does_not_change_the_stepping() {
        // Landings made without a trial step compute dense output only for
        // the sink; events and step counts must come out bit for bit the
        // same whether or not a sink wants it.
        let model = Model::new(
            crate::model::Params::default(),
            crate::model::LawKind::Mu1,
            crate::model::RigKind::TwoDof,
            crate::model::Conventions::Derived,
            crate::model::Contact::Unilateral,
        )
        .unwrap();
        let settings = Settings {
            t_end: 200.0,
            ..Settings::default()
        };
        let x0 = [0.0, -0.1, 0.0, -0.1];
        let run = |dense: bool| {
            let mut sim = Simulator::new(model.clone(), &x0, 0.0, settings).unwrap();
            let mut log = EventLog::from(0.0);
            let mut traj = TrajectoryRecorder::uniform(0.0, 0.01);
            let stats = if dense {
                sim.run(&mut (&mut log, &mut traj)).unwrap()
            } else {
                sim.run(&mut log).unwrap()
            };
            (log.events, stats.steps, stats.rejected, traj)
        };
        let (plain, steps, rejected, _) = run(false);
        let (with_dense, steps_dense, rejected_dense, traj) = run(true);
        assert!(plain.len() > 50, "{} events", plain.len());
        assert_eq!(plain, with_dense);
        assert_eq!((steps, rejected), (steps_dense, rejected_dense));
        // The samples are continuous across the landings: no sample lies
        // more than a step's motion from its neighbours.
        assert_eq!(traj.len(), 20_000);
        for w in traj.x.windows(2) {
            assert!((w[1][0] - w[0][0]).abs() < 0.05, "{w:?}");
        }
    }
}
