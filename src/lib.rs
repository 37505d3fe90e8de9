//! frictionlab: friction rigs from voltage logs to friction models, checked
//! by exact event-driven stick-slip simulation.
//!
//! Stages, one module each: [`model`] (parameters, laws, conventions, the
//! physical rig) and [`simulate`] (the event-driven integrator and its
//! sinks); [`table`] writes result tables; [`app`] holds what the CLI
//! subcommands do, so that `main.rs` only parses arguments.

pub mod acquire;
pub mod analysis;
pub mod app;
pub mod compare;
pub mod condition;
pub mod identify;
pub mod model;
pub mod report;
pub mod simulate;
pub mod table;
