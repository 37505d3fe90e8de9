//! Dynamics of the model: Poincaré sections and bifurcation diagrams (the
//! seed's Sec. 3.3–3.4), on the event-driven simulator's sinks.

pub mod bifurcation;
pub mod lyapunov;
pub mod map;
pub mod poincare;
pub mod series;

/// The seed's Fig. 4 set (μ1): periodic stick-slip, for the tests.
#[cfg(test)]
pub(crate) fn fig4_model() -> crate::model::Model {
    use crate::model::{Contact, Conventions, LawKind, Model, Params, RigKind};
    let p = Params {
        alpha1: 2.4,
        alpha2: 0.927,
        beta2: 2.304,
        beta3: 2.8,
        gamma1: 0.289,
        vb: 0.55,
        mu0: 1.28,
        ..Params::default()
    };
    Model::new(
        p,
        LawKind::Mu1,
        RigKind::TwoDof,
        Conventions::Derived,
        Contact::Unilateral,
    )
    .expect("valid Fig. 4 parameters")
}
