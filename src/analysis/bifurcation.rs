//! Bifurcation diagrams: a parameter swept over a grid, the attractor at
//! each value recorded as its Poincaré points (the seed's Sec. 3.4).
//!
//! `restart` mode starts every value from the same initial state, so the
//! values are independent and run in parallel; `continue` mode starts each
//! value from the previous value's final state (forward or backward along
//! the grid), following one attractor and showing hysteresis, and runs in
//! order. A value whose simulation fails (blows up, exceeds the event
//! budget, is an invalid parameter) gives one row of NaN with the reason;
//! in continue mode the next value then restarts from the initial state.

use rayon::prelude::*;
use serde::Serialize;

use super::poincare::{PoincareRecorder, Section};
use super::AnalysisError;
use crate::model::{Model, ModelError};
use crate::simulate::{EventKind, Settings, Simulator, Summary};

/// How each value starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// From the previous value's final state, following the attractor.
    Continue,
    /// From the initial state, every value independent (in parallel).
    Restart,
}

impl Mode {
    /// `continue` or `restart`.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Continue => "continue",
            Mode::Restart => "restart",
        }
    }
}

/// A sweep: everything but the model, which `model_at` builds per value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sweep {
    pub parameter: String,
    /// The grid, in the order it is swept (descending for a backward
    /// continuation).
    pub values: Vec<f64>,
    pub mode: Mode,
    /// Points are recorded from `transient` to `transient + record`.
    pub transient: f64,
    pub record: f64,
    pub section: Section,
    pub x0: [f64; 4],
    pub rtol: f64,
    pub atol: f64,
    /// Give up on a value after this many events (a Zeno-like run or a
    /// runaway); `None`: no limit.
    pub max_events: Option<u64>,
    /// Keep only the last this many section points of each value (the
    /// seed draws 500); `None`: all.
    pub max_points: Option<usize>,
}

/// A section point: time and state.
pub type Point = (f64, [f64; 4]);

/// The attractor at one value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    pub value: f64,
    /// Section points (time and state), in order.
    pub points: Vec<Point>,
    /// Why the value has no points, when it failed.
    pub failure: Option<String>,
    /// How often the contact opened (N reached 0 under the unilateral
    /// reading) over the whole run, transient included.
    pub contact_openings: u64,
}

/// Whether the section points of one value repeat, and after how many.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Periodicity {
    /// The points repeat after this many crossings.
    Period(usize),
    /// They do not repeat within [`MAX_PERIOD`] crossings (chaotic or
    /// quasi-periodic motion, or a transient not yet over).
    Aperiodic,
    /// The value failed.
    Failed,
}

impl std::fmt::Display for Periodicity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Periodicity::Period(p) => write!(f, "period-{p}"),
            Periodicity::Aperiodic => f.write_str("aperiodic"),
            Periodicity::Failed => f.write_str("failed"),
        }
    }
}

/// The longest period [`repeat_count`] looks for.
pub const MAX_PERIOD: usize = 16;

/// The smallest p ≤ [`MAX_PERIOD`] such that, over the last half of the
/// points, every point is within `tol` (max norm over the state) of the
/// one p crossings later; `None` when there is none or too few points
/// (at least 2p + 1 in the last half).
pub fn repeat_count(points: &[Point], tol: f64) -> Option<usize> {
    let tail = &points[points.len() / 2..];
    (1..=MAX_PERIOD).find(|&p| {
        tail.len() > 2 * p
            && (0..tail.len() - p).all(|i| {
                tail[i]
                    .1
                    .iter()
                    .zip(&tail[i + p].1)
                    .all(|(a, b)| (a - b).abs() <= tol)
            })
    })
}

impl Row {
    /// The periodicity of this value's section points (see
    /// [`repeat_count`]).
    pub fn periodicity(&self, tol: f64) -> Periodicity {
        if self.failure.is_some() {
            Periodicity::Failed
        } else {
            repeat_count(&self.points, tol).map_or(Periodicity::Aperiodic, Periodicity::Period)
        }
    }
}

/// A run of consecutive grid values with the same periodicity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PeriodRun {
    pub from: f64,
    pub to: f64,
    pub values: usize,
    pub periodicity: Periodicity,
}

/// The rows' periodicities, consecutive equal ones joined (in the rows'
/// order).
pub fn period_runs(rows: &[Row], tol: f64) -> Vec<PeriodRun> {
    let mut runs: Vec<PeriodRun> = Vec::new();
    for r in rows {
        let p = r.periodicity(tol);
        match runs.last_mut() {
            Some(last) if last.periodicity == p => {
                last.to = r.value;
                last.values += 1;
            }
            _ => runs.push(PeriodRun {
                from: r.value,
                to: r.value,
                values: 1,
                periodicity: p,
            }),
        }
    }
    runs
}

/// The grid from `from` to `to` in `steps` equal steps (`steps + 1`
/// values); descending when `to < from`.
///
/// # Errors
/// [`AnalysisError::Grid`] for non-finite ends, equal ends or zero steps.
pub fn grid(from: f64, to: f64, steps: usize) -> Result<Vec<f64>, AnalysisError> {
    if !(from.is_finite() && to.is_finite()) || steps == 0 || from == to {
        return Err(AnalysisError::Grid { from, to, steps });
    }
    // Each value from its index, so that no rounding accumulates and a
    // sharded sweep computes the same values.
    Ok((0..=steps)
        .map(|k| {
            if k == steps {
                to
            } else {
                from + (to - from) * (k as f64 / steps as f64)
            }
        })
        .collect())
}

fn simulate(
    model: Model,
    x0: &[f64; 4],
    sweep: &Sweep,
) -> Result<(Vec<Point>, [f64; 4], u64), AnalysisError> {
    let dim = model.dim();
    let settings = Settings {
        rtol: sweep.rtol,
        atol: sweep.atol,
        t_end: sweep.transient + sweep.record,
        max_events: sweep.max_events,
        ..Settings::default()
    };
    let mut recorder = PoincareRecorder::new(
        &model,
        sweep.section,
        sweep.transient,
        sweep.rtol,
        sweep.atol,
    );
    let mut events = Summary::from(0.0);
    let mut sim = Simulator::new(model, &x0[..dim], 0.0, settings)?;
    sim.run(&mut (&mut recorder, &mut events))?;
    let end = sim.state();
    if !end.iter().all(|v| v.is_finite()) {
        return Err(AnalysisError::NonFinite);
    }
    let skip = sweep
        .max_points
        .map_or(0, |m| recorder.points.len().saturating_sub(m));
    Ok((
        recorder.points[skip..]
            .iter()
            .map(|p| (p.t, p.state))
            .collect(),
        end,
        events.count(EventKind::ContactOpen),
    ))
}

/// Runs the sweep; `model_at(value)` builds the model at a value (or says
/// why it cannot); `progress()` is called once per finished value.
pub fn run(
    sweep: &Sweep,
    model_at: &(dyn Fn(f64) -> Result<Model, ModelError> + Sync),
    progress: &(dyn Fn() + Sync),
) -> Vec<Row> {
    let row = |value: f64, x0: &[f64; 4]| -> (Row, Option<[f64; 4]>) {
        let outcome = model_at(value)
            .map_err(AnalysisError::from)
            .and_then(|m| simulate(m, x0, sweep));
        progress();
        match outcome {
            Ok((points, end, contact_openings)) => (
                Row {
                    value,
                    points,
                    failure: None,
                    contact_openings,
                },
                Some(end),
            ),
            Err(reason) => (
                Row {
                    value,
                    points: Vec::new(),
                    failure: Some(reason.to_string()),
                    contact_openings: 0,
                },
                None,
            ),
        }
    };
    match sweep.mode {
        Mode::Restart => sweep
            .values
            .par_iter()
            .map(|&v| row(v, &sweep.x0).0)
            .collect(),
        Mode::Continue => {
            let mut x = sweep.x0;
            sweep
                .values
                .iter()
                .map(|&v| {
                    let (r, end) = row(v, &x);
                    x = end.unwrap_or(sweep.x0);
                    r
                })
                .collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Contact, Conventions, LawKind, Params, RigKind};

    fn fig2(alpha1: f64) -> Result<Model, ModelError> {
        let p = Params {
            alpha1,
            ..crate::model::paper::fig2()
        };
        Model::new(
            p,
            LawKind::Mu1,
            RigKind::TwoDof,
            Conventions::Derived,
            Contact::Unilateral,
        )
    }

    fn sweep(values: Vec<f64>, mode: Mode) -> Sweep {
        Sweep {
            parameter: "alpha1".into(),
            values,
            mode,
            transient: 200.0,
            record: 100.0,
            section: Section::MaxX1,
            x0: [0.0, 0.6, 0.0, 0.0],
            rtol: 1e-9,
            atol: 1e-12,
            max_events: Some(100_000),
            max_points: None,
        }
    }

    #[test]
    fn the_grid_hits_both_ends_exactly_in_either_direction() {
        let g = grid(2.72, 4.32, 1600).unwrap();
        assert_eq!(g.len(), 1601);
        assert_eq!((g[0], g[1600]), (2.72, 4.32));
        assert!((g[800] - 3.52).abs() < 1e-15);
        let back = grid(4.32, 2.72, 1600).unwrap();
        assert_eq!((back[0], back[1600]), (4.32, 2.72));
        assert!(grid(1.0, 1.0, 10).is_err() && grid(0.0, 1.0, 0).is_err());
        assert!(grid(f64::NAN, 1.0, 10).is_err());
    }

    #[test]
    fn restart_rows_equal_single_runs_and_failures_are_rows() {
        // Each restart row is exactly the single simulation at its value,
        // whatever thread ran it; an invalid value (α1 ≤ 0) is a row with
        // its reason, not an abort.
        let values = vec![2.8, 3.0, -1.0, 3.2];
        let s = sweep(values.clone(), Mode::Restart);
        let rows = run(&s, &fig2, &|| {});
        assert_eq!(rows.len(), 4);
        for (row, &v) in rows.iter().zip(&values) {
            assert_eq!(row.value, v);
            if v < 0.0 {
                assert!(row.points.is_empty());
                assert!(
                    row.failure.as_deref().unwrap().contains("alpha1"),
                    "{:?}",
                    row.failure
                );
            } else {
                let (single, _, _) = simulate(fig2(v).unwrap(), &s.x0, &s).unwrap();
                assert_eq!(row.points, single);
                assert!(!single.is_empty());
                assert!(single.iter().all(|(t, _)| *t >= 200.0 && *t <= 300.0));
            }
        }
    }

    #[test]
    fn periods_are_counted_and_joined_into_runs() {
        // Synthetic rows: period 1, period 3 (with noise below the
        // tolerance), a drifting sequence, and a failure.
        let row = |value: f64, f: &dyn Fn(usize) -> f64| Row {
            value,
            points: (0..40).map(|i| (i as f64, [f(i), 0.0, 0.0, 0.0])).collect(),
            failure: None,
            contact_openings: 0,
        };
        let rows = vec![
            row(1.0, &|_| 2.0),
            row(1.1, &|_| 2.0),
            row(1.2, &|i| [1.0, 2.0, 3.0][i % 3] + 1e-9 * (i % 2) as f64),
            row(1.3, &|i| i as f64 * 0.01),
            Row {
                value: 1.4,
                points: vec![],
                failure: Some("blew up".into()),
                contact_openings: 0,
            },
        ];
        assert_eq!(repeat_count(&rows[2].points, 1e-6), Some(3));
        // Period 6 is not reported for a period-3 sequence: the smallest.
        let runs = period_runs(&rows, 1e-6);
        let kinds: Vec<(f64, f64, Periodicity)> =
            runs.iter().map(|r| (r.from, r.to, r.periodicity)).collect();
        assert_eq!(
            kinds,
            [
                (1.0, 1.1, Periodicity::Period(1)),
                (1.2, 1.2, Periodicity::Period(3)),
                (1.3, 1.3, Periodicity::Aperiodic),
                (1.4, 1.4, Periodicity::Failed),
            ]
        );
        assert_eq!(runs[0].values, 2);
        // Too few points to tell: not periodic.
        assert_eq!(repeat_count(&rows[0].points[..2], 1e-6), None);
    }

    #[test]
    fn contact_openings_are_counted_over_the_whole_run() {
        // The Fig. 9 set loses contact (N = 1 − β2·y1 changes sign) under
        // the unilateral reading; the Fig. 2 set at α1 = 3 does not.
        let fig9 = |_: f64| {
            Model::new(
                crate::model::paper::fig9(),
                LawKind::Mu1,
                RigKind::TwoDof,
                Conventions::Derived,
                Contact::Unilateral,
            )
        };
        let mut s = sweep(vec![4.5], Mode::Restart);
        s.x0 = [0.0, -0.1, 0.0, -0.1];
        assert!(run(&s, &fig9, &|| {})[0].contact_openings > 0);
        let s = sweep(vec![3.0], Mode::Restart);
        assert_eq!(run(&s, &fig2, &|| {})[0].contact_openings, 0);
    }

    #[test]
    fn max_points_keeps_the_last_points() {
        let mut s = sweep(vec![3.0], Mode::Restart);
        let all = run(&s, &fig2, &|| {}).remove(0).points;
        s.max_points = Some(5);
        let last = run(&s, &fig2, &|| {}).remove(0).points;
        assert!(all.len() > 5);
        assert_eq!(last, all[all.len() - 5..]);
    }

    #[test]
    fn continue_starts_each_value_where_the_last_ended() {
        let values = vec![2.8, 2.9, 3.0];
        let s = sweep(values.clone(), Mode::Continue);
        let rows = run(&s, &fig2, &|| {});
        let (_, end0, _) = simulate(fig2(2.8).unwrap(), &s.x0, &s).unwrap();
        let (second, _, _) = simulate(fig2(2.9).unwrap(), &end0, &s).unwrap();
        assert_eq!(rows[1].points, second);
    }
}
