//! Dynamics of the model: Poincaré sections and bifurcation diagrams (the
//! seed's Sec. 3.3–3.4), on the event-driven simulator's sinks.

pub mod bifurcation;
pub mod confidence;
pub mod lyapunov;
pub mod map;
pub mod poincare;
pub mod series;

use serde::Serialize;

use crate::model::ModelError;
use crate::simulate::SimError;

/// Why an analysis could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AnalysisError {
    /// A sweep grid that cannot be built.
    #[error("sweep grid from {from} to {to} in {steps} steps: expected finite, different ends and at least one step")]
    Grid { from: f64, to: f64, steps: usize },
    /// A section that does not parse.
    #[error("section `{text}`: {why}")]
    Section { text: String, why: String },
    /// A time window that is empty or not finite.
    #[error("expected 0 ≤ transient < t_end, got {transient} and {t_end}")]
    Window { transient: f64, t_end: f64 },
    /// A setting out of range.
    #[error("`{name}` = {value}: expected {expected}")]
    Setting {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    /// The tangent integration of a Lyapunov spectrum failed.
    #[error("the tangent integration {what} at t = {t}")]
    Tangent { what: &'static str, t: f64 },
    /// A saltation matrix that does not exist: the flow grazes the event
    /// surface.
    #[error("a grazing {event} event at t = {t}")]
    Grazing { event: &'static str, t: f64 },
    /// Too few integration steps for the series method.
    #[error("{steps} integration steps are too few to resample; at least 8 are needed")]
    TooFewSteps { steps: usize },
    /// The motion left the finite numbers.
    #[error("the state is not finite")]
    NonFinite,
    #[error(transparent)]
    Simulation(#[from] SimError),
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// A coordinate of the state (x1, x2, y1, y2: the block's displacement and
/// velocity, the angle body's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Coordinate {
    X1,
    X2,
    Y1,
    Y2,
}

impl Coordinate {
    /// Every coordinate, in state order.
    pub const ALL: [Coordinate; 4] = [
        Coordinate::X1,
        Coordinate::X2,
        Coordinate::Y1,
        Coordinate::Y2,
    ];

    /// Its index in the state.
    pub fn index(self) -> usize {
        self as usize
    }

    /// `x1`, `x2`, `y1` or `y2`.
    pub fn name(self) -> &'static str {
        ["x1", "x2", "y1", "y2"][self.index()]
    }
}

/// The seed's Fig. 4 set (μ1): periodic stick-slip, for the tests.
#[cfg(test)]
pub(crate) fn fig4_model() -> crate::model::Model {
    use crate::model::{paper, Contact, Conventions, LawKind, Model, RigKind};
    Model::new(
        paper::fig4(),
        LawKind::Mu1,
        RigKind::TwoDof,
        Conventions::Derived,
        Contact::Unilateral,
    )
    .expect("valid Fig. 4 parameters")
}
