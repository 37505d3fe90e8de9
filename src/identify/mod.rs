//! Friction identification (the seed's Sec. 4.2): conditioned states, the
//! friction and normal forces back-solved from the equations of motion,
//! stick/slip segmentation, and fits of the friction–velocity branches.
//!
//! - [`chain`]: conditioning and back-solving.
//! - [`conditioning`]: the low-pass chosen from the recording's noise and slips.
//! - [`segment`]: stick/slip classification, period, breakaway forces.
//! - [`slips`]: stick-slip events as the steps of a noisy staircase.
//! - [`fit`]: least-squares fits of the branch forms, standard errors.
//! - [`model_file`]: the fitted model file and its provenance.
//! - [`sha256`]: input hashes for provenance.

pub mod chain;
pub mod conditioning;
pub mod fit;
pub mod model_file;
pub mod segment;
pub mod sha256;
pub mod slips;
