//! Errors, the data, the options and the result of a fit.

use super::*;

/// Why a branch could not be fitted (or a model evaluated).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// No data points.
    #[error("no data points to fit")]
    Empty,
    /// A data column's length differs from `speed`'s.
    #[error("`{what}` has {found} values but `speed` has {expected}")]
    LengthMismatch {
        /// The column at fault (`force` or `weight`).
        what: &'static str,
        /// The length of `speed`.
        expected: usize,
        /// The column's length.
        found: usize,
    },
    /// A speed or force is NaN or infinite.
    #[error("`{what}[{index}]` is {value}; expected a finite number")]
    NonFinite {
        /// The column at fault (`speed` or `force`).
        what: &'static str,
        /// Index of the first bad value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A negative slip speed (speeds are |v_rel|).
    #[error("`speed[{index}]` is {value}; expected a slip speed |v_rel| ≥ 0")]
    NegativeSpeed {
        /// Index of the first negative speed.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A weight that is not a positive finite number.
    #[error("`weight[{index}]` is {value}; expected a positive finite 1/σ²")]
    InvalidWeight {
        /// Index of the first bad weight.
        index: usize,
        /// The value.
        value: f64,
    },
    /// `auto` with every candidate refused by a later stage (output error,
    /// the domain check).
    #[error("auto: every candidate form was refused by a later stage")]
    AllRefused,
    /// Not enough points: at least one more than the fitted parameters.
    #[error("{form}: {n} data points for {fitted} fitted parameters; need at least {needed}")]
    TooFewPoints {
        /// The form being fitted.
        form: Form,
        /// Number of points given.
        n: usize,
        /// Number of fitted parameters.
        fitted: usize,
        /// Minimum number of points.
        needed: usize,
    },
    /// Every speed is the same, so no dependence on speed can be fitted.
    #[error("{form}: every speed equals {speed}; the form needs a range of slip speeds")]
    NoSpeedRange {
        /// The form being fitted.
        form: Form,
        /// The one speed in the data.
        speed: f64,
    },
    /// A parameter slice of the wrong length (in [`model_value`] and
    /// [`model_gradient`]).
    #[error("{form}: {found} {what} values given; expected {expected} ({names})")]
    ParamCount {
        /// The form.
        form: Form,
        /// Which slice (`fitted`, `fixed` or `gradient`).
        what: &'static str,
        /// The expected length.
        expected: usize,
        /// The given length.
        found: usize,
        /// The expected parameter names.
        names: String,
    },
    /// A parameter value outside the form's domain.
    #[error("{form}: parameter `{name}` is {value}; expected {expected}")]
    InvalidParameter {
        /// The form.
        form: Form,
        /// The parameter at fault.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it should be.
        expected: &'static str,
    },
    /// A bad [`FitOptions`] field.
    #[error("fit option `{name}` is {value}; expected {expected}")]
    InvalidOption {
        /// The option at fault.
        name: &'static str,
        /// Its value, as text.
        value: String,
        /// What it should be.
        expected: &'static str,
    },
    /// The data's force and speed scales put a parameter beyond the range
    /// of `f64` (e.g. a slope of 1e200 N per 1e-200 m/s).
    #[error("{form}: parameter `{name}` does not fit in f64 for forces of order {force_scale:e} and speeds of order {speed_scale:e}")]
    Unrepresentable {
        /// The form being fitted.
        form: Form,
        /// The parameter at fault.
        name: &'static str,
        /// max |force| in the data.
        force_scale: f64,
        /// The speed scale (largest speed or speed range).
        speed_scale: f64,
    },
    /// The optimiser failed (a bug or a numerically hopeless problem).
    #[error("{form}: least-squares solver failed: {message}")]
    Solver {
        /// The form being fitted.
        form: Form,
        /// What went wrong.
        message: String,
    },
}

/// The points of one branch: slip speeds, signed forces and optional
/// weights, all the same length.
#[derive(Debug, Clone, Copy)]
pub struct BranchData<'a> {
    /// Slip speeds v = |v_rel| ≥ 0.
    pub speed: &'a [f64],
    /// Signed friction forces (or coefficients) at those speeds.
    pub force: &'a [f64],
    /// Weights 1/σᵢ² per point; `None` weighs all points equally. Only
    /// their ratios matter: the noise level is estimated from the residuals.
    pub weight: Option<&'a [f64]>,
}

/// Settings of [`fit_branch`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FitOptions {
    /// Maximum Levenberg–Marquardt iterations (default 200). Reaching it gives a
    /// warning, not an error.
    pub max_iters: u64,
    /// Maximum Nelder–Mead iterations per starting seed (default 200).
    pub start_iters: u64,
    /// Convergence tolerance (default 1e-10): the solve stops when a further
    /// Gauss–Newton step would lower the cost by less than
    /// `tolerance · s²/2`, i.e. move the parameters by less than
    /// √tolerance standard errors.
    pub tolerance: f64,
    /// The decay speeds (`vs`, `t1`, `t2`) are confined to this range of
    /// factors of the data's speed scale (default 1e-3 to 1e3: beyond, the
    /// exponential is a step at the first point or a straight line over the
    /// data). [`FitOptions::within_speed_range`] narrows it to the speeds
    /// the data span, where a decay cannot turn into a straight line that
    /// the static value cancels.
    pub decay_range: [f64; 2],
}

impl FitOptions {
    /// These options with the decay speeds confined to the observed speed
    /// range (1 % of it to all of it).
    pub fn within_speed_range(self) -> FitOptions {
        FitOptions {
            decay_range: [1e-2, 1.0],
            ..self
        }
    }
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            max_iters: 200,
            start_iters: 200,
            tolerance: 1e-10,
            decay_range: [1.0 / TIME_CONSTANT_RANGE, TIME_CONSTANT_RANGE],
        }
    }
}

impl FitOptions {
    pub(super) fn validate(&self) -> Result<(), FitError> {
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(FitError::InvalidOption {
                name: "tolerance",
                value: self.tolerance.to_string(),
                expected: "a finite number ≥ 0",
            });
        }
        let [lo, hi] = self.decay_range;
        if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi) {
            return Err(FitError::InvalidOption {
                name: "decay_range",
                value: format!("[{lo}, {hi}]"),
                expected: "an increasing pair of positive factors",
            });
        }
        Ok(())
    }
}

/// A fitted branch with its uncertainties.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BranchFit {
    /// The form fitted.
    pub form: Form,
    /// Every parameter of the form (fitted and fixed) by name.
    pub params: BTreeMap<String, f64>,
    /// One standard error per fitted parameter; infinite for parameters the
    /// data do not determine (see [`BranchFit::null_space`]).
    pub stderr: BTreeMap<String, f64>,
    /// Covariance of the fitted parameters in the order of
    /// [`Form::fitted`]: s²·(JᵀWJ)⁺, the pseudo-inverse restricted to the
    /// directions the data determine.
    pub covariance: Vec<Vec<f64>>,
    /// Directions in the fitted parameters (order of [`Form::fitted`],
    /// reported units) along which the data do not constrain the fit; empty
    /// for a well-posed fit. The variance along them is unbounded. Each is
    /// `equilibration ∘ v` for a unit vector v.
    pub null_space: Vec<Vec<f64>>,
    /// Per fitted parameter, the unit of the equilibrated coordinates in
    /// which the null space is found (a change in the parameter that moves
    /// the weighted, scaled residuals by a unit norm); 0 for a parameter held
    /// at a bound.
    pub equilibration: Vec<f64>,
    /// Correlation coefficients of the pairs of fitted parameters with
    /// finite standard errors, each pair once in [`Form::fitted`] order.
    pub correlation: Vec<(String, String, f64)>,
    /// Weighted root-mean-square residual √(Σwᵢrᵢ²/Σwᵢ), in force units.
    pub rmse: f64,
    /// Number of data points.
    pub n: usize,
    /// Degrees of freedom n − p (p fitted parameters).
    pub dof: usize,
    /// Trust-region iterations (0 for the linear forms, solved exactly).
    pub iterations: u64,
    /// Smallest and largest speed in the data.
    pub speed_range: [f64; 2],
    /// Problems with the fit that do not prevent a result, each naming the
    /// parameter concerned.
    pub warnings: Vec<String>,
}

impl BranchFit {
    /// T(v) of the fitted branch; NaN if a parameter is missing from
    /// [`BranchFit::params`].
    pub fn eval(&self, v: f64) -> f64 {
        match self.curve() {
            Some(curve) => curve.value(v),
            None => f64::NAN,
        }
    }

    /// T(v) and its standard error by the delta method, √(gᵀ·C·g) with
    /// g = ∂T/∂(fitted parameters) and C = [`BranchFit::covariance`]. The
    /// error is infinite when T(v) depends on an undetermined direction
    /// ([`BranchFit::null_space`]); NaN if a parameter is missing.
    pub fn eval_with_stderr(&self, v: f64) -> (f64, f64) {
        let Some(curve) = self.curve() else {
            return (f64::NAN, f64::NAN);
        };
        let p = self.form.fitted().len();
        let mut g = [0.0; MAX_FITTED];
        let value = value_grad(&curve, v, &mut g);
        let g = &g[..p];
        (
            value,
            lsq::stderr_along(g, &self.covariance, &self.null_space, &self.equilibration),
        )
    }

    pub(crate) fn curve(&self) -> Option<crate::model::laws::Branch> {
        crate::model::laws::Branch::from_params(self.form, &self.params).ok()
    }
}
