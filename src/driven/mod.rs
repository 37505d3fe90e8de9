//! Driven rigs: a body moved along a guide by a measured drive force (a
//! linear axis, a robot joint, a force-sensor tribometer). The recording
//! holds the body's position and the drive force; the model is
//!
//! ```text
//! m·a = F_drive + offset + T(v_rel),   v_rel = v_guide − v
//! ```
//!
//! with T the friction force on the body (the sign of v_rel, MODEL.md's
//! convention) and `offset` a constant force (gravity on an inclined axis,
//! a cable). Identification is inverse-dynamics least squares (IDIM-LS,
//! Gautier and Janot): linear in the mass, the offset and the friction
//! parameters of linear forms ([`identify`]). The rig file is
//! [`rig::DrivenRigFile`]; [`emulate`] is its twin; [`compare`] validates a
//! model directly (the force predicted from the measured motion) and by
//! open-loop simulation under the recorded force ([`motion`]).

pub mod compare;
pub mod emulate;
pub mod identify;
pub mod motion;
pub mod segments;
pub use crate::model::driven_rig as rig;

pub use identify::{DrivenSettings, DrivenSummary, Estimate};
pub use rig::{is_driven, DrivenRig, DrivenRigFile};

/// What can go wrong with a driven rig's data or settings.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DrivenError {
    /// A setting outside what it accepts.
    #[error("`{setting}` = {value}: expected {expected}")]
    Setting {
        setting: &'static str,
        value: String,
        expected: &'static str,
    },
    /// The friction law of a twin is not one.
    #[error("friction law: {message}")]
    Law { message: String },
    /// A recording that cannot support the fit.
    #[error("{input}: {message}")]
    Data { input: String, message: String },
}
