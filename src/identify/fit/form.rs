//! The functional forms of a branch: names, parameters, fitted and fixed.

use super::*;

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
    pub(super) fn is_linear(self) -> bool {
        matches!(self, Form::Linear | Form::CoulombViscous)
    }

    pub(super) fn accepted_names() -> String {
        Form::ALL
            .iter()
            .map(|f| format!("`{}`", f.name()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl fmt::Display for Form {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Form {
    type Err = FitError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Form::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| FitError::UnknownForm {
                name: s.to_string(),
                accepted: Form::accepted_names(),
            })
    }
}
