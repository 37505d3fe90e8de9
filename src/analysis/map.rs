//! Two-parameter maps: the largest Lyapunov exponent or the period of the
//! attractor over a grid of two parameters, every cell from the same
//! initial state, in parallel.

use rayon::prelude::*;
use serde::Serialize;

use super::lyapunov::spectrum;
use super::poincare::{PoincareRecorder, Section};
use super::AnalysisError;
use crate::model::{Model, ModelError};
use crate::simulate::{Settings, Simulator};

/// What each cell holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Quantity {
    /// The largest Lyapunov exponent (variational equations with
    /// saltation matrices).
    Lyapunov,
    /// The attractor's period: the time between repeats of its Eq. 5
    /// section points (x1 maxima); NaN when the points do not repeat
    /// within 16 crossings (chaotic or quasi-periodic motion).
    Period,
}

impl Quantity {
    /// `lyapunov` or `period`: the name of the map's value column.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Lyapunov => "lyapunov",
            Quantity::Period => "period",
        }
    }
}

/// A map's definition, apart from the model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MapSpec {
    pub x_parameter: String,
    pub x_values: Vec<f64>,
    pub y_parameter: String,
    pub y_values: Vec<f64>,
    pub quantity: Quantity,
    pub transient: f64,
    pub t_end: f64,
    pub x0: [f64; 4],
    pub rtol: f64,
    pub atol: f64,
    /// Section points repeat when they agree to this (max norm).
    pub repeat_tolerance: f64,
    /// Only the cells `[lo, hi)` of the x-major grid (a shard); `None`:
    /// all.
    pub subset: Option<[usize; 2]>,
}

/// One cell.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    pub x: f64,
    pub y: f64,
    pub value: f64,
    pub failure: Option<String>,
}

/// The period of a sequence of section points `(t, state)`: the smallest
/// p ≤ 16 with every point within `tol` of the one p later (over the last
/// half of the points, [`super::bifurcation::repeat_count`]), and the mean
/// time over p crossings.
pub fn period_of(points: &[(f64, [f64; 4])], tol: f64) -> Option<f64> {
    let p = super::bifurcation::repeat_count(points, tol)?;
    let tail = &points[points.len() / 2..];
    let n = (tail.len() - 1) / p * p;
    Some((tail[n].0 - tail[0].0) / (n / p) as f64)
}

fn cell_value(model: Model, spec: &MapSpec) -> Result<f64, AnalysisError> {
    let dim = model.dim();
    match spec.quantity {
        Quantity::Lyapunov => {
            let sp = spectrum(
                &model,
                &spec.x0[..dim],
                (spec.transient, spec.t_end),
                (spec.rtol, spec.atol),
                1.0,
            )?;
            Ok(sp.exponents[0])
        }
        Quantity::Period => {
            let settings = Settings {
                rtol: spec.rtol,
                atol: spec.atol,
                t_end: spec.t_end,
                ..Settings::default()
            };
            let mut rec =
                PoincareRecorder::new(&model, Section::MaxX1, spec.transient, spec.rtol, spec.atol);
            let mut sim = Simulator::new(model, &spec.x0[..dim], 0.0, settings)?;
            sim.run(&mut rec)?;
            let points: Vec<(f64, [f64; 4])> = rec.points.iter().map(|p| (p.t, p.state)).collect();
            Ok(period_of(&points, spec.repeat_tolerance).unwrap_or(f64::NAN))
        }
    }
}

/// Runs the map, rows of y for each x (x slowest); `progress()` once per
/// cell.
pub fn run(
    spec: &MapSpec,
    model_at: &(dyn Fn(f64, f64) -> Result<Model, ModelError> + Sync),
    progress: &(dyn Fn() + Sync),
) -> Vec<Cell> {
    let grid: Vec<(f64, f64)> = spec
        .x_values
        .iter()
        .flat_map(|&x| spec.y_values.iter().map(move |&y| (x, y)))
        .collect();
    let grid = match spec.subset {
        Some([lo, hi]) => grid[lo.min(grid.len())..hi.min(grid.len())].to_vec(),
        None => grid,
    };
    grid.par_iter()
        .map(|&(x, y)| {
            let outcome = model_at(x, y)
                .map_err(AnalysisError::from)
                .and_then(|m| cell_value(m, spec));
            progress();
            match outcome {
                Ok(value) => Cell {
                    x,
                    y,
                    value,
                    failure: None,
                },
                Err(e) => Cell {
                    x,
                    y,
                    value: f64::NAN,
                    failure: Some(e.to_string()),
                },
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn period_of_finds_the_smallest_repeat() {
        // A period-3 sequence of points 2.5 time units apart.
        let pts: Vec<(f64, [f64; 4])> = (0..30)
            .map(|i| (2.5 * i as f64, [(i % 3) as f64, 0.0, 0.0, 0.0]))
            .collect();
        assert!((period_of(&pts, 1e-9).unwrap() - 7.5).abs() < 1e-12);
        // Never repeating: no period.
        let drift: Vec<(f64, [f64; 4])> = (0..30)
            .map(|i| (i as f64, [i as f64, 0.0, 0.0, 0.0]))
            .collect();
        assert!(period_of(&drift, 1e-9).is_none());
    }
}
