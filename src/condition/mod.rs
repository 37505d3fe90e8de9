//! Signal conditioning: elliptic (Cauer) filter design at SciPy parity,
//! second-order-section cascades and zero-phase filtering, despiking,
//! differentiation and total-variation denoising.
//!
//! - [`elliptic`]: Jacobi elliptic functions and the analog prototype.
//! - [`design`]: digital designs of every band type, second-order
//!   sections, minimum order.
//! - [`sos`]: running cascades, causal and zero-phase.
//! - [`hampel`]: running-median despiking.
//! - [`differentiate`]: the real differentiator and central differences.
//! - [`tv`]: second-order total-variation denoising into straight pieces.

pub mod complex;
pub mod design;
pub mod differentiate;
pub mod elliptic;
pub mod hampel;
pub mod sos;
pub mod spectrum;
pub mod tv;

pub use complex::{Complex, ComplexExt};
pub use design::{Band, Design, DesignError, EllipticSpec, MinimumOrder, OrderSpec};
pub use elliptic::Zpk;
pub use sos::{Extension, FilterError, PadLen, Sos};

/// Why a signal could not be despiked, filtered or differentiated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConditionError {
    #[error("despike: {0}")]
    Despike(#[from] hampel::HampelError),
    #[error(transparent)]
    Design(#[from] DesignError),
    #[error(transparent)]
    Filter(#[from] FilterError),
    #[error("differentiate: {0}")]
    Differentiate(#[from] differentiate::DifferentiateError),
    #[error(transparent)]
    TotalVariation(#[from] tv::TvError),
}
