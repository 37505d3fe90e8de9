//! Dynamics of the model: Poincaré sections and bifurcation diagrams (the
//! seed's Sec. 3.3–3.4), on the event-driven simulator's sinks.

pub mod bifurcation;
pub mod lyapunov;
pub mod map;
pub mod poincare;
pub mod series;
