//! Weighted least-squares fits of one friction branch T(v), a signed force
//! (or normalised coefficient) against the slip speed v = |v_rel| ≥ 0.
//!
//! Forms (`MODEL.md`, "The measured law of the experiment (Eq. 6–8)", and the
//! seed's Eq. 3–4 written in forces):
//!
//! ```text
//! linear              T = ts − v·(ts − tmin)/vmax                        (Eq. 6)
//! double-exponential  T = ts + a1·exp(−(v − v0)/t1) + a2·exp(−(v − v0)/t2) (Eq. 7)
//! negative-slope      T = ts/(1 + gamma·v)                               (Eq. 3)
//! stribeck            T = td + (ts − td)·exp(−v/vs)                      (Eq. 4)
//! coulomb-viscous     T = tc + cv·v
//! ```
//!
//! `vmax` is fixed at the largest speed in the data and `v0` at the smallest
//! (A·exp(v0/t) is one parameter); everything else is fitted, with
//! `vs > 0` and `0 < t1 < t2`.
//!
//! # Method
//!
//! The cost is ½·Σ wᵢ·(T(vᵢ) − Fᵢ)², minimised in internal coordinates
//! scaled by the data — forces by max|F|, speeds by the largest speed (or,
//! for the double exponential, the speed range), time constants through
//! their logarithm — so that the Gauss–Newton matrix is well conditioned
//! whatever the units.
//!
//! - `linear` and `coulomb-viscous` are linear in their parameters and are
//!   solved exactly (SVD of the weighted, column-scaled design matrix).
//! - The others get starting values from the data: a grid and data features
//!   (force at the lowest and highest speeds, speed of the 63 % drop) for
//!   the nonlinear parameters (`gamma`, `vs`, `t1`, `t2`), with the linear
//!   ones (`ts`, `td`, `a1`, `a2`) eliminated by solving for them exactly
//!   (variable projection). argmin's Nelder–Mead refines the three best
//!   seeds on that profiled cost (on at most 4096 points), and the shared
//!   Levenberg–Marquardt ([`crate::identify::lsq`]) finishes on the full
//!   cost, with gradient JᵀW·r and the Gauss–Newton matrix JᵀWJ. It stops
//!   when the remaining Gauss–Newton step would lower the cost by less
//!   than `tolerance`·s²/2 (the parameters move by less than √tolerance
//!   standard errors), when the cost reaches round-off, or when no step
//!   lowers it.
//! - `vs`, `t1` and `t2` are kept within a factor 1000 of the speed scale
//!   (beyond that the exponential is a step or a straight line over the
//!   data) and `gamma·vmax > −0.999`; a parameter that ends on such a bound
//!   is reported with a warning.
//!
//! # Uncertainties
//!
//! Covariance s²·(JᵀWJ)⁻¹ at the optimum with s² = Σ wᵢrᵢ²/(n − p), so only
//! the relative weights matter, computed by an SVD of the column-equilibrated
//! weighted Jacobian and transformed to the reported parameters. Directions
//! whose singular value is below 1e-6 of the largest (condition number of
//! JᵀWJ above 1e12) are undetermined: the parameters in them get infinite
//! standard errors and a warning. Further warnings name parameters with a
//! relative standard error above 50 %, pairs with |correlation| > 0.995,
//! parameters at a bound, fits with fewer than 10 degrees of freedom or
//! fewer distinct speeds than parameters + 1, and a solve stopped by
//! `max_iters`.

use std::collections::BTreeMap;

use argmin::core::{CostFunction, Error as ArgminError, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::{DMatrix, DVector, SVD};
use serde::{Deserialize, Serialize};

use crate::identify::lsq;
pub(super) use crate::identify::lsq::MAX_RELATIVE_STDERR;
pub(super) use crate::model::form::MAX_FITTED;

/// Time constants (`vs`, `t1`, `t2`) are confined to this factor of the
/// speed scale either way: beyond it the exponential is a step at the first
/// point or a straight line over the data, and the parameter is lost.
pub(super) const TIME_CONSTANT_RANGE: f64 = 1e3;

/// `gamma·vmax` stays above this so that 1 + gamma·v > 0 on the data.
pub(super) const MIN_GAMMA_VMAX: f64 = -0.999;

/// Starting values are computed on at most this many points (every k-th).
pub(super) const START_POINTS: usize = 4096;

/// Levenberg–Marquardt stops after this many consecutive rejected steps:
/// the damping then has grown by 2^(30·31/2), and no step of any useful
/// length lowers the cost.
pub(super) const MAX_REJECTED: u32 = 30;

mod curve;
mod problem;
mod result;
mod solve;
#[cfg(test)]
mod tests;

use crate::identify::lsq::Coord;
pub use crate::model::Form;
use curve::*;
pub use curve::{model_gradient, model_value};
use problem::*;
pub use result::{BranchData, BranchFit, FitError, FitOptions};
pub use solve::fit_branch;
