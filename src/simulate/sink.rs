//! Where a simulation's results go. The simulator hands every step (as a
//! [`Segment`] with optional dense output) and every [`Event`] to a
//! [`Sink`]; analyses add sinks (Poincaré sections, tangent propagation)
//! instead of re-implementing the stepping. Tuples of sinks are sinks.

use std::collections::BTreeMap;

use super::rk::DenseStep;
use super::{Event, EventKind, Phase, State};

/// One step of the trajectory inside one phase, from `t0` to `t1`.
#[derive(Debug, Clone, Copy)]
pub struct Segment<'a> {
    pub phase: Phase,
    pub t0: f64,
    pub t1: f64,
    pub start: [f64; 4],
    pub end: [f64; 4],
    dense: Option<&'a DenseStep<4>>,
    /// Start and length of the step the dense output belongs to.
    dense_t0: f64,
    dense_h: f64,
}

impl<'a> Segment<'a> {
    /// A segment from `start` to `end` (each a time and a state); `dense`,
    /// when given, belongs to a step that starts at `start` and has length
    /// `dense_h` (the segment may end earlier, at an event).
    pub(crate) fn new(
        phase: Phase,
        start: (f64, &State),
        end: (f64, &State),
        dense: Option<&'a DenseStep<4>>,
        dense_h: f64,
    ) -> Segment<'a> {
        Segment {
            phase,
            t0: start.0,
            t1: end.0,
            start: *start.1,
            end: *end.1,
            dense,
            dense_t0: start.0,
            dense_h,
        }
    }

    /// The state at `t ∈ [t0, t1]` from the 7th-order dense output, when the
    /// sink asked for it (see [`Sink::wants_dense`]). The ends are exact.
    pub fn state_at(&self, t: f64) -> Option<[f64; 4]> {
        if t == self.t0 {
            return Some(self.start);
        }
        if t == self.t1 {
            return Some(self.end);
        }
        let d = self.dense?;
        Some(d.at((t - self.dense_t0) / self.dense_h))
    }
}

/// A consumer of simulation results.
pub trait Sink {
    /// Whether the coming segment from `t0` to `t1` needs dense output
    /// (it costs three more evaluations of the right-hand side).
    fn wants_dense(&self, _t0: f64, _t1: f64) -> bool {
        false
    }
    /// One step of the trajectory.
    fn segment(&mut self, _segment: &Segment<'_>) {}
    /// One event, after the segment that ends on it.
    fn event(&mut self, _event: &Event) {}
}

impl Sink for () {}

impl<S: Sink + ?Sized> Sink for &mut S {
    fn wants_dense(&self, t0: f64, t1: f64) -> bool {
        (**self).wants_dense(t0, t1)
    }
    fn segment(&mut self, s: &Segment<'_>) {
        (**self).segment(s)
    }
    fn event(&mut self, e: &Event) {
        (**self).event(e)
    }
}

macro_rules! tuple_sink {
    ($($name:ident . $idx:tt),+) => {
        impl<$($name: Sink),+> Sink for ($($name,)+) {
            fn wants_dense(&self, t0: f64, t1: f64) -> bool {
                false $(|| self.$idx.wants_dense(t0, t1))+
            }
            fn segment(&mut self, s: &Segment<'_>) {
                $(self.$idx.segment(s);)+
            }
            fn event(&mut self, e: &Event) {
                $(self.$idx.event(e);)+
            }
        }
    };
}
tuple_sink!(A.0);
tuple_sink!(A.0, B.1);
tuple_sink!(A.0, B.1, C.2);
tuple_sink!(A.0, B.1, C.2, D.3);

/// Records the trajectory from `t_start` on: on a uniform grid
/// `t_start + k·dt` by dense output, or at every step end.
#[derive(Debug, Clone)]
pub struct TrajectoryRecorder {
    t_start: f64,
    dt: Option<f64>,
    next_k: u64,
    pub t: Vec<f64>,
    pub x: Vec<[f64; 4]>,
    pub phase: Vec<Phase>,
}

impl TrajectoryRecorder {
    /// A recorder on the grid `t_start + k·dt`, k = 0, 1, …
    pub fn uniform(t_start: f64, dt: f64) -> Self {
        TrajectoryRecorder {
            t_start,
            dt: Some(dt),
            next_k: 0,
            t: Vec::new(),
            x: Vec::new(),
            phase: Vec::new(),
        }
    }

    /// A recorder of every step end (and every event point) from `t_start`.
    pub fn every_step(t_start: f64) -> Self {
        TrajectoryRecorder {
            dt: None,
            ..Self::uniform(t_start, 1.0)
        }
    }

    fn next_time(&self) -> f64 {
        let dt = self.dt.unwrap_or(0.0);
        self.t_start + self.next_k as f64 * dt
    }

    fn push(&mut self, t: f64, x: [f64; 4], phase: Phase) {
        self.t.push(t);
        self.x.push(x);
        self.phase.push(phase);
    }

    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

impl Sink for TrajectoryRecorder {
    fn wants_dense(&self, _t0: f64, t1: f64) -> bool {
        self.dt.is_some() && self.next_time() < t1
    }

    fn segment(&mut self, s: &Segment<'_>) {
        if self.dt.is_none() {
            if self.t.is_empty() && s.t0 >= self.t_start {
                self.push(s.t0, s.start, s.phase);
            }
            if s.t1 >= self.t_start && s.t1 > s.t0 {
                self.push(s.t1, s.end, s.phase);
            }
            return;
        }
        // Grid points in [t0, t1); the one at the very end comes from `finish`.
        loop {
            let t = self.next_time();
            if t >= s.t1 {
                break;
            }
            if t >= s.t0 {
                match s.state_at(t) {
                    Some(x) => self.push(t, x, s.phase),
                    None => break,
                }
            }
            self.next_k += 1;
        }
    }
}

impl TrajectoryRecorder {
    /// Records the final state at `t` when `t` is the next grid point (to
    /// 1e-9 of the spacing); call once after the run.
    pub fn finish(&mut self, t: f64, x: [f64; 4], phase: Phase) {
        if let Some(dt) = self.dt {
            if t >= self.t_start && (self.next_time() - t).abs() <= 1e-9 * dt {
                self.push(t, x, phase);
                self.next_k += 1;
            }
        }
    }
}

/// Keeps every event from `t_start` on.
#[derive(Debug, Clone, Default)]
pub struct EventLog {
    pub t_start: f64,
    pub events: Vec<Event>,
}

impl EventLog {
    pub fn from(t_start: f64) -> Self {
        EventLog {
            t_start,
            events: Vec::new(),
        }
    }
}

impl Sink for EventLog {
    fn event(&mut self, e: &Event) {
        if e.t >= self.t_start {
            self.events.push(*e);
        }
    }
}

/// Time spent per phase and events counted per kind, over `[t_start, ∞)`.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    pub t_start: f64,
    time_in: [f64; 4],
    events: [u64; 5],
}

impl Summary {
    pub fn from(t_start: f64) -> Self {
        Summary {
            t_start,
            ..Default::default()
        }
    }

    /// Time spent in `phase`.
    pub fn time_in(&self, phase: Phase) -> f64 {
        self.time_in[phase as usize]
    }

    /// Events of `kind`.
    pub fn count(&self, kind: EventKind) -> u64 {
        self.events[kind as usize]
    }

    /// Event counts by kind name.
    pub fn counts(&self) -> BTreeMap<&'static str, u64> {
        EventKind::ALL
            .iter()
            .map(|&k| (k.as_str(), self.count(k)))
            .collect()
    }

    /// Fraction of the recorded time spent sticking.
    pub fn stick_fraction(&self) -> f64 {
        let total: f64 = self.time_in.iter().sum();
        if total > 0.0 {
            self.time_in(Phase::Stick) / total
        } else {
            0.0
        }
    }
}

impl Sink for Summary {
    fn segment(&mut self, s: &Segment<'_>) {
        let dt = s.t1 - s.t0.max(self.t_start);
        if dt > 0.0 {
            self.time_in[s.phase as usize] += dt;
        }
    }
    fn event(&mut self, e: &Event) {
        if e.t >= self.t_start {
            self.events[e.kind as usize] += 1;
        }
    }
}
