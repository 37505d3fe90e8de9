//! frictionlab: friction rigs from voltage logs to friction models, checked
//! by exact event-driven stick-slip simulation.
//!
//! Stages, one module each, typed in and typed out:
//! [`acquire`] (recordings → [`acquire::Recording`], calibration),
//! [`condition`] (elliptic filters, despiking, differentiation),
//! [`identify`] (conditioned states → [`identify::FrictionModel`]),
//! [`model`] (parameters, laws, the physical rig) and [`simulate`] (the
//! event-driven integrator and its sinks), [`compare`] (simulated against
//! measured) and [`report`] (figures and pages, built in memory),
//! [`analysis`] (Poincaré sections, bifurcations, Lyapunov spectra);
//! [`driven`] is the driven rig kind (a measured drive force) through
//! every stage.
//! [`app`] is the layer at the edges that reads and writes files for the
//! front ends; [`Error`] collects every stage's errors. The layers and
//! the order in which they may use each other are in `docs/architecture.md`.

pub mod acquire;
pub mod analysis;
pub mod app;
pub mod compare;
pub mod condition;
pub mod driven;
pub mod error;
pub mod identify;
pub mod model;
pub mod report;
pub mod simulate;
pub mod table;
pub mod util;

pub use error::{Error, Result};
