//! The functional forms of a friction branch (the seed's Eq. 3, 4, 6, 7 in
//! forces, and Coulomb–viscous): names, parameters, which are fitted and
//! which fixed by the data. The simulator's [`super::laws::Branch`] has one
//! variant per form; identification fits them.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::ModelError;

/// The functional form of a friction branch.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Form {
    /// T = ts − v·(ts − tmin)/vmax (Eq. 6); `vmax` fixed at the largest speed.
    Linear,
    /// T = ts + a1·exp(−(v − v0)/t1) + a2·exp(−(v − v0)/t2) (Eq. 7 with its
    /// lost `exp` restored); `v0` fixed at the smallest speed, 0 < t1 < t2.
    DoubleExponential,
    /// T = ts/(1 + gamma·v) (Eq. 3 in forces).
    NegativeSlope,
    /// T = td + (ts − td)·exp(−v/vs), vs > 0 (Eq. 4 in forces).
    Stribeck,
    /// T = tc + cv·v.
    CoulombViscous,
}

impl Form {
    /// Every form, in a fixed order.
    pub const ALL: [Form; 5] = [
        Form::Linear,
        Form::DoubleExponential,
        Form::NegativeSlope,
        Form::Stribeck,
        Form::CoulombViscous,
    ];

    /// The form's name as the CLI and model files spell it.
    pub fn name(self) -> &'static str {
        match self {
            Form::Linear => "linear",
            Form::DoubleExponential => "double-exponential",
            Form::NegativeSlope => "negative-slope",
            Form::Stribeck => "stribeck",
            Form::CoulombViscous => "coulomb-viscous",
        }
    }

    /// All parameter names, fitted ones first (in the order of
    /// [`Form::fitted`]) then the fixed ones (in the order of
    /// [`Form::fixed`]).
    pub fn params(self) -> &'static [&'static str] {
        match self {
            Form::Linear => &["ts", "tmin", "vmax"],
            Form::DoubleExponential => &["ts", "a1", "t1", "a2", "t2", "v0"],
            Form::NegativeSlope => &["ts", "gamma"],
            Form::Stribeck => &["ts", "td", "vs"],
            Form::CoulombViscous => &["tc", "cv"],
        }
    }

    /// The parameters fixed by the data rather than fitted.
    pub fn fixed(self) -> &'static [&'static str] {
        match self {
            Form::Linear => &["vmax"],
            Form::DoubleExponential => &["v0"],
            _ => &[],
        }
    }

    /// The fitted parameters: the order of `params` slices passed to
    /// [`model_value`] and of [`BranchFit::covariance`].
    pub fn fitted(self) -> &'static [&'static str] {
        let all = self.params();
        &all[..all.len() - self.fixed().len()]
    }

    /// Forms linear in their fitted parameters, solved in closed form.
    pub(crate) fn is_linear(self) -> bool {
        matches!(self, Form::Linear | Form::CoulombViscous)
    }
}

impl fmt::Display for Form {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Form {
    type Err = ModelError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Form::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| ModelError::UnknownOption {
                option: "friction-branch form",
                value: s.to_string(),
                expected: "linear, double-exponential, negative-slope, stribeck, coulomb-viscous",
            })
    }
}
