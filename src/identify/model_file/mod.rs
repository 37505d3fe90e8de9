//! The fitted friction model: [`FrictionModel`] in memory and
//! [`ModelFile`], its stored form `models/NAME.json` (schema
//! `frictionlab.friction-model.v1`, SI units: N and m/s, or a normalised
//! coefficient when `quantity` is `coefficient`).
//!
//! The two hold the same values. The file keeps the branches in a map
//! keyed `positive` / `negative` and the quantity as text, as the schema
//! has always had them; [`FrictionModel`] has them as typed fields. Fields
//! added to the schema since its first version have defaults, so older
//! files still read.

pub mod driven;

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::conditioning::FilterChoice;
use super::fit::{model_gradient, model_value, BranchFit, FitError, Form};
use super::statics::{Spread, StaticSummary};
use crate::model::laws::{Asymmetric, Branch};

pub const SCHEMA: &str = "frictionlab.friction-model.v1";

/// A confidence band: its lower and upper edges.
pub type Band = (Vec<f64>, Vec<f64>);

/// Why a model file or a fitted model cannot be read or used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelFileError {
    /// Not JSON of the model file's shape.
    #[error("{message}")]
    Json { message: String },
    /// Another schema.
    #[error("schema `{found}`, expected `{SCHEMA}`")]
    Schema { found: String },
    /// A branch key other than `positive` and `negative`.
    #[error("branch `{name}`: expected `positive` or `negative`")]
    UnknownBranch { name: String },
    /// A branch without one of its form's parameters.
    #[error("branch `{branch}` ({form}) has no parameter `{name}`")]
    MissingParameter {
        branch: String,
        form: Form,
        name: &'static str,
    },
    /// The model has no branch of that name.
    #[error("the model has no `{branch}` branch")]
    MissingBranch { branch: &'static str },
    /// A model of the normalised coefficient asked for as forces.
    #[error("a `coefficient` model cannot be simulated as forces")]
    NotForces,
    /// Parameters a form's simulated branch cannot take.
    #[error("{form}: {source}")]
    Invalid {
        form: Form,
        source: crate::model::ModelError,
    },
    /// A parameter value a form cannot take.
    #[error("branch `{branch}`: {source}")]
    Evaluate { branch: String, source: FitError },
    /// A branch outside the physical domain of friction.
    #[error("branches.{branch}: {source}")]
    Domain {
        branch: &'static str,
        source: crate::model::laws::DomainError,
    },
    /// A field of the wrong type or outside its range.
    #[error("`{field}` is {found}: expected {expected}")]
    Field {
        field: String,
        found: String,
        expected: &'static str,
    },
}

/// What a model's branches are fitted to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Quantity {
    /// The friction force, N.
    #[default]
    Force,
    /// The friction coefficient F/N.
    Coefficient,
}

impl Quantity {
    /// `force` or `coefficient`, as the file spells it.
    pub fn as_str(self) -> &'static str {
        match self {
            Quantity::Force => "force",
            Quantity::Coefficient => "coefficient",
        }
    }

    /// The axis label of the quantity.
    pub fn unit_label(self) -> &'static str {
        match self {
            Quantity::Force => "F (N)",
            Quantity::Coefficient => "F/N",
        }
    }
}

/// One fitted branch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FittedBranch {
    pub form: Form,
    pub params: BTreeMap<String, f64>,
    /// Standard errors of the fitted parameters; `null` where a parameter
    /// is not identifiable (infinite standard error).
    pub stderr: BTreeMap<String, Option<f64>>,
    /// Correlations between fitted parameters, "a:b" → r.
    pub correlation: BTreeMap<String, f64>,
    /// The slip speeds the fit saw, m/s.
    pub speed_range: [f64; 2],
    pub rmse: f64,
    pub n: usize,
    pub warnings: Vec<String>,
    /// How the form was chosen (`auto`), or why it is not the one asked
    /// for (a fallback); absent when the form asked for was fitted as is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub selection: Option<super::select::Selection>,
    /// The stick limit in this branch's direction, the mean of the
    /// measured breakaways (or of output error's per-cycle limits), where
    /// the curve fitted to the slips meets zero slip below it; absent when
    /// the branch's own static value is its stick limit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub static_limit: Option<StaticLimit>,
}

/// A stick limit taken from the static limits the data show (the
/// breakaways, or output error's cycles) instead of the branch's curve
/// (see `docs/laws.md`, "A static limit apart from the curve").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StaticLimit {
    /// The limit, signed as the branch (the model's quantity).
    pub value: f64,
    /// Its standard error: the spread over √count.
    pub stderr: f64,
    /// How many static limits it is the mean of …
    pub count: usize,
    /// … and what they are: `"breakaways"` (measured by segmentation) or
    /// `"output-error cycles"` (each cycle's static limit fitted by
    /// simulation, `fit.cycle_static_limits`).
    pub source: String,
    /// The branch's own static value, which it replaces as the stick limit.
    pub curve_static_value: f64,
    /// Why, in a sentence.
    pub reason: String,
}

impl FittedBranch {
    /// The stick limit given apart from the curve, if any (the law's
    /// otherwise is the branch's own static value).
    pub fn stick_limit(&self) -> Option<f64> {
        self.static_limit.as_ref().map(|s| s.value)
    }
}

/// The relative standard error above which a fitted parameter counts as
/// not determined by the data (the verdict's fail threshold, 50 %).
pub const UNDETERMINED: f64 = 0.5;

impl FittedBranch {
    /// The stored form of a fit.
    pub fn of(fit: &BranchFit) -> FittedBranch {
        FittedBranch {
            form: fit.form,
            params: fit.params.clone(),
            stderr: fit
                .stderr
                .iter()
                .map(|(k, v)| (k.clone(), v.is_finite().then_some(*v)))
                .collect(),
            correlation: fit
                .correlation
                .iter()
                .map(|(a, b, r)| (format!("{a}:{b}"), *r))
                .collect(),
            speed_range: fit.speed_range,
            rmse: fit.rmse,
            n: fit.n,
            warnings: fit.warnings.clone(),
            selection: None,
            static_limit: None,
        }
    }

    fn param(&self, name: &'static str) -> Result<f64, ModelFileError> {
        self.params
            .get(name)
            .copied()
            .ok_or_else(|| ModelFileError::MissingParameter {
                branch: String::new(),
                form: self.form,
                name,
            })
    }

    /// The fitted and fixed parameters in [`Form::fitted`] and
    /// [`Form::fixed`] order.
    ///
    /// # Errors
    /// [`ModelFileError::MissingParameter`].
    pub fn values(&self) -> Result<(Vec<f64>, Vec<f64>), ModelFileError> {
        let get = |names: &[&'static str]| -> Result<Vec<f64>, ModelFileError> {
            names.iter().map(|n| self.param(n)).collect()
        };
        Ok((get(&self.form.fitted())?, get(&self.form.fixed())?))
    }

    /// T(v) of the branch.
    ///
    /// # Errors
    /// A missing parameter or one outside the form's domain.
    pub fn eval(&self, v: f64) -> Result<f64, ModelFileError> {
        let (fitted, fixed) = self.values()?;
        model_value(self.form, &fitted, &fixed, v).map_err(|source| ModelFileError::Evaluate {
            branch: self.form.to_string(),
            source,
        })
    }

    /// The fitted parameters the data do not determine, with their
    /// relative standard errors: those without a standard error (`None`)
    /// and those whose error is more than [`UNDETERMINED`] of their value
    /// (the verdict's fail threshold).
    pub fn undetermined(&self) -> Vec<(&'static str, Option<f64>)> {
        self.form
            .fitted()
            .iter()
            .filter_map(|n| {
                let value = self.params.get(*n).copied().unwrap_or(f64::NAN);
                match self.stderr.get(*n).copied().flatten() {
                    None => Some((*n, None)),
                    Some(e) if value != 0.0 && e / value.abs() > UNDETERMINED => {
                        Some((*n, Some(e / value.abs())))
                    }
                    Some(e) if value == 0.0 && e > 0.0 => Some((*n, Some(f64::INFINITY))),
                    _ => None,
                }
            })
            .collect()
    }

    /// The curve at `speeds` and its 95 % confidence band (1.96 standard
    /// errors by the delta method, from the standard errors and
    /// correlations). The band is `None` when a parameter is not
    /// determined ([`FittedBranch::undetermined`]): the linearised band of
    /// strongly correlated, undetermined parameters can be far narrower
    /// than their errors, and is not drawn as if it were sound.
    ///
    /// # Errors
    /// A missing parameter or one outside the form's domain.
    pub fn curve_with_band(
        &self,
        speeds: &[f64],
    ) -> Result<(Vec<f64>, Option<Band>), ModelFileError> {
        let form = self.form;
        let (fitted, fixed) = self.values()?;
        let stderr: Option<Vec<f64>> = if self.undetermined().is_empty() {
            form.fitted()
                .iter()
                .map(|n| self.stderr.get(*n).copied().flatten())
                .collect()
        } else {
            None
        };
        let names = form.fitted();
        let corr = |i: usize, j: usize| -> f64 {
            if i == j {
                return 1.0;
            }
            let key = |a: &str, b: &str| format!("{a}:{b}");
            self.correlation
                .get(&key(names[i], names[j]))
                .or_else(|| self.correlation.get(&key(names[j], names[i])))
                .copied()
                .unwrap_or(0.0)
        };
        let mut values = Vec::with_capacity(speeds.len());
        let mut lower = Vec::with_capacity(speeds.len());
        let mut upper = Vec::with_capacity(speeds.len());
        let mut grad = vec![0.0; fitted.len()];
        for &v in speeds {
            let value = model_gradient(form, &fitted, &fixed, v, &mut grad).map_err(|source| {
                ModelFileError::Evaluate {
                    branch: form.to_string(),
                    source,
                }
            })?;
            values.push(value);
            if let Some(se) = &stderr {
                let mut var = 0.0;
                for i in 0..grad.len() {
                    for j in 0..grad.len() {
                        var += grad[i] * se[i] * corr(i, j) * se[j] * grad[j];
                    }
                }
                let half = 1.96 * var.max(0.0).sqrt();
                lower.push(value - half);
                upper.push(value + half);
            }
        }
        Ok((values, stderr.map(|_| (lower, upper))))
    }

    /// The branch as the simulator's [`Branch`] (physical units), built by
    /// [`Branch::from_params`] like every other fitted branch.
    ///
    /// # Errors
    /// A missing parameter, or one outside the form's domain.
    pub fn branch(&self) -> Result<Branch, ModelFileError> {
        for name in self.form.params() {
            self.param(name)?;
        }
        Branch::from_params(self.form, &self.params).map_err(|source| ModelFileError::Invalid {
            form: self.form,
            source,
        })
    }
}

/// One recording's part in a fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordingFit {
    pub input: String,
    /// Relative weight of its points (1/σ², normalised to the largest).
    pub weight: f64,
    pub positive_points: usize,
    pub negative_points: usize,
    /// The tare the recording was identified with, s (absent in files
    /// written before it was recorded here; see [`FrictionModel::setup_of`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tare_s: Option<f64>,
    /// The recording's belt speed, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub belt_speed_m_per_s: Option<f64>,
}

/// What a model's standard errors hold (`fit.stderr_kind`): today always
/// statistical only. A method that adds a systematic term to them (a bias
/// of the chain, an output-error refinement's) is to say so with a kind of
/// its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StderrKind {
    /// The scatter of the fitted data about the fit: s²·(JᵀWJ)⁻¹ from the
    /// residuals (back-solve, output error), a batch-means sandwich
    /// (driven), the points' stated errors widened by the Birge ratio
    /// (friction map). Not in them: the chain's bias (the filter's smear
    /// near stick/slip transitions) and the misfit of a form that is not
    /// the law's (a fallback); `docs/laws.md`, "Standard errors", gives the
    /// coverage measured on twins.
    Statistical,
    /// A cluster-robust sandwich with the strokes of a reciprocating
    /// motion as clusters (a dynamic law's fit to a tribometer): residuals
    /// correlated within a stroke (the misfit of a law that is not the
    /// contact's) widen them; the bias of that misfit is still not in them.
    ClusterRobust,
}

impl StderrKind {
    /// The sentence the report and `identify` print.
    pub fn describe(self) -> &'static str {
        match self {
            StderrKind::Statistical => {
                "statistical only: the scatter of the data about the fit; the chain's bias \
                 (the filter's smear near stick/slip transitions) and the misfit of a form \
                 that is not the law's (a fallback) are not in them"
            }
            StderrKind::ClusterRobust => {
                "cluster-robust by stroke: the residuals' scatter and their correlation within \
                 each stroke (a law's misfit) are in them; the misfit's bias is not"
            }
        }
    }
}

/// Fit statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSummary {
    pub rmse: f64,
    pub n: usize,
    /// Slip samples skipped next to each stick/slip boundary.
    pub guard_samples: usize,
    pub recordings: Vec<RecordingFit>,
    /// `output-error` when the branches were refined by simulation (absent:
    /// the back-solve's fit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<super::Method>,
    /// The output-error fit's RMS displacement residual, m, and the
    /// stick-slip cycles it simulated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub displacement_rmse_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cycles: Option<usize>,
    /// The output-error fit with a static limit per cycle (breakaway
    /// forces that spread from stick to stick): the cycles' fitted static
    /// limits, N, by the direction each cycle slipped. The law's own
    /// static value is then where its kinetic curve starts at zero slip.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cycle_static_limits: Option<CycleStaticLimits>,
    /// The output-error cycles a warning names only the first few of, all
    /// of them, by what the warning says (`never_slip`, `limit_unseen`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub listed_cycles: BTreeMap<String, Vec<String>>,
    /// The steady points (sliding friction at each speed) a friction map
    /// was fitted to, or that a model without branches holds.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub steady_points: Vec<super::map::SteadyPoint>,
    /// What the fit could not do (a direction with too few speeds, …).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// What the standard errors hold (absent in files written before it
    /// was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stderr_kind: Option<StderrKind>,
}

impl FitSummary {
    /// A fit's summary with statistical errors and nothing else of the
    /// refinements' (method, cycles, steady points, notes) filled in.
    pub fn new(rmse: f64, n: usize, guard_samples: usize, recordings: Vec<RecordingFit>) -> Self {
        FitSummary {
            rmse,
            n,
            guard_samples,
            recordings,
            method: None,
            displacement_rmse_m: None,
            cycles: None,
            cycle_static_limits: None,
            listed_cycles: BTreeMap::new(),
            steady_points: Vec::new(),
            notes: Vec::new(),
            stderr_kind: Some(StderrKind::Statistical),
        }
    }
}

/// The static limits an output-error fit gave its cycles, by direction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CycleStaticLimits {
    pub positive: Option<Spread>,
    pub negative: Option<Spread>,
}

/// What segmentation found in one recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentSummary {
    pub samples: usize,
    pub sample_rate_hz: f64,
    pub stick_fraction: f64,
    pub slip_events: usize,
    pub period_s: Option<f64>,
    pub period_std_s: Option<f64>,
    pub stick_threshold_m_per_s: f64,
    pub noise_floor_m_per_s: Option<f64>,
    /// Mean friction force at breakaway into slip+ / slip−, and counts.
    pub breakaway_positive_mean: Option<f64>,
    pub breakaway_negative_mean: Option<f64>,
    pub breakaway_positive_count: usize,
    pub breakaway_negative_count: usize,
    /// Relative RMS residual of the angle body's equation (two-dof rigs).
    pub angle_residual: Option<f64>,
    pub despiked_samples: Vec<usize>,
    /// What the recording shows: `stick-slip`, or why not (`steady
    /// sliding: …`, `no motion: …`, `stuck: …`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verdict: Option<String>,
    /// The slips found as steps of the displacement before filtering.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub staircase: Option<StaircaseSummary>,
    /// Slip samples each event gave the fit (after the guards).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_samples: Option<EventSamples>,
    /// Breakaway forces (N) against the stick durations before them, by
    /// the direction of the slip, with their ageing fit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub statics_positive: Option<StaticSummary>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub statics_negative: Option<StaticSummary>,
    /// What conditioning found doubtful.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// The recording's regime (`stick-slip`, `intermittent`,
    /// `steady-sliding`, `creep`, `stuck`) and why.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub regime: Option<crate::identify::regime::Regime>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub regime_evidence: Option<crate::identify::regime::RegimeEvidence>,
    /// A sliding recording's friction at its speed (the force balance's
    /// mean, N, signed as v_rel, with its block-averaging error), the
    /// speed (m/s, signed), the coefficient F/N where the normal force is
    /// known, and what the average is worth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sliding_friction_n: Option<driven::Estimate>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sliding_speed_m_per_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sliding_coefficient: Option<driven::Estimate>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sliding_averaging: Option<Averaging>,
}

/// What a block average is worth: samples averaged, how many independent
/// ones they are worth ((σ/stderr)²), and the block length, samples, at
/// which the standard error levelled off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Averaging {
    pub samples: usize,
    pub effective_samples: f64,
    pub block_samples: usize,
}

/// The staircase detector's findings ([`super::slips`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StaircaseSummary {
    pub events: usize,
    /// Samples searched: the whole recording, or a probe of its start.
    #[serde(default)]
    pub searched_samples: usize,
    /// Spikes replaced before the search.
    pub spikes: usize,
    /// The displacement's velocity while sticking (the belt's, when the
    /// sensors and the belt speed agree), m/s, and its standard error.
    pub stick_velocity_m_per_s: f64,
    pub stick_velocity_sd_m_per_s: f64,
    /// White displacement noise, m.
    pub sigma_m: f64,
    /// Slip durations, samples: shortest, median, longest.
    pub duration_samples: [usize; 3],
}

/// How many samples the slip events gave the fit: over the slips the
/// displacement's staircase confirms when it confirms any (every such slip
/// gives at least one), else over every slip run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventSamples {
    pub events: usize,
    pub min: usize,
    pub median: usize,
    pub max: usize,
    pub total: usize,
    /// Slip runs of the velocity threshold that the staircase does not
    /// confirm (transients, ringing); they keep the full guard.
    #[serde(default)]
    pub unconfirmed: usize,
}

/// Where the model came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    pub input: Vec<String>,
    /// SHA-256 of each input file (empty for inputs that were not files).
    pub sha256: Vec<String>,
    pub rig: String,
    pub rig_sha256: String,
    pub settings: serde_json::Value,
    pub version: String,
    /// The filter chosen from each recording (`cutoff_hz = "auto"`), with
    /// the numbers it was chosen from and why.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub conditioning: BTreeMap<String, FilterChoice>,
}

/// The stored form of [`FrictionModel`]: the model file as it is on disk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    pub schema: String,
    /// `force` (N) or `coefficient` (F/N).
    pub quantity: Quantity,
    pub branches: BTreeMap<String, FittedBranch>,
    pub fit: FitSummary,
    pub segments: BTreeMap<String, SegmentSummary>,
    pub provenance: Provenance,
    /// A driven rig's identified mass, kg (absent: not identified).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<driven::Estimate>,
    /// A driven rig's constant force offset, N (`--symmetric`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset_n: Option<driven::Estimate>,
    /// What a driven rig's identification found (absent for belt rigs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub driven: Option<driven::DrivenSummary>,
    /// A dynamic law (Dahl, LuGre, GMS) on the branches' static curve, and
    /// how it was chosen (absent for memoryless models).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic: Option<crate::identify::dynamic::DynamicSummary>,
}

impl ModelFile {
    /// Parses a model file's text and checks its schema.
    ///
    /// # Errors
    /// [`ModelFileError::Json`] or [`ModelFileError::Schema`].
    pub fn parse(text: &str) -> Result<ModelFile, ModelFileError> {
        let m: ModelFile = serde_json::from_str(text).map_err(|e| ModelFileError::Json {
            message: e.to_string(),
        })?;
        if m.schema != SCHEMA {
            return Err(ModelFileError::Schema { found: m.schema });
        }
        Ok(m)
    }

    /// The file's text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a model file always serialises")
    }
}

/// A fitted friction model: one branch per slip direction that the data
/// had, the fit's statistics, what segmentation found in each recording,
/// and where it came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrictionModel {
    pub quantity: Quantity,
    /// T+ (v_rel > 0).
    pub positive: Option<FittedBranch>,
    /// T− (v_rel < 0).
    pub negative: Option<FittedBranch>,
    pub fit: FitSummary,
    pub segments: BTreeMap<String, SegmentSummary>,
    pub provenance: Provenance,
    /// A driven rig's identified mass and offset, and what its
    /// identification found (all absent for belt rigs).
    pub mass_kg: Option<driven::Estimate>,
    pub offset_n: Option<driven::Estimate>,
    pub driven: Option<driven::DrivenSummary>,
    /// A tribometer's dynamic law and its choice.
    pub dynamic: Option<crate::identify::dynamic::DynamicSummary>,
}

impl From<&FrictionModel> for ModelFile {
    fn from(m: &FrictionModel) -> ModelFile {
        let mut branches = BTreeMap::new();
        for (name, b) in m.branches() {
            branches.insert(name.to_string(), b.clone());
        }
        ModelFile {
            schema: SCHEMA.to_string(),
            quantity: m.quantity,
            branches,
            fit: m.fit.clone(),
            segments: m.segments.clone(),
            provenance: m.provenance.clone(),
            mass_kg: m.mass_kg,
            offset_n: m.offset_n,
            driven: m.driven.clone(),
            dynamic: m.dynamic.clone(),
        }
    }
}

impl TryFrom<ModelFile> for FrictionModel {
    type Error = ModelFileError;

    fn try_from(mut f: ModelFile) -> Result<FrictionModel, ModelFileError> {
        if f.schema != SCHEMA {
            return Err(ModelFileError::Schema { found: f.schema });
        }
        if let Some(name) = f
            .branches
            .keys()
            .find(|k| *k != "positive" && *k != "negative")
        {
            return Err(ModelFileError::UnknownBranch { name: name.clone() });
        }
        let mut take = |name: &str| -> Result<Option<FittedBranch>, ModelFileError> {
            let Some(b) = f.branches.remove(name) else {
                return Ok(None);
            };
            b.values().map_err(|e| match e {
                ModelFileError::MissingParameter { form, name: p, .. } => {
                    ModelFileError::MissingParameter {
                        branch: name.to_string(),
                        form,
                        name: p,
                    }
                }
                other => other,
            })?;
            Ok(Some(b))
        };
        let positive = take("positive")?;
        let negative = take("negative")?;
        for (branch, sign, b) in [("positive", 1.0, &positive), ("negative", -1.0, &negative)] {
            if let Some(b) = b {
                check_branch(branch, sign, b)?;
            }
        }
        check_fields(&f.fit, &f.provenance)?;
        let model = FrictionModel {
            quantity: f.quantity,
            positive,
            negative,
            fit: f.fit,
            segments: f.segments,
            provenance: f.provenance,
            mass_kg: f.mass_kg,
            offset_n: f.offset_n,
            driven: f.driven,
            dynamic: f.dynamic,
        };
        if model.dynamic.as_ref().is_some_and(|d| d.fit.is_some()) {
            model.dynamic_law().map_err(|e| ModelFileError::Json {
                message: format!("`dynamic`: {e}"),
            })?;
        }
        Ok(model)
    }
}

impl FrictionModel {
    /// The model's dynamic law (its presliding part on the branches' static
    /// curve), `None` for a memoryless model.
    ///
    /// # Errors
    /// [`crate::identify::dynamic::DynamicError::Invalid`] for a dynamic part
    /// that does not make a law (a parameter missing or out of its domain,
    /// a branch missing).
    pub fn dynamic_law(
        &self,
    ) -> Result<Option<crate::model::dynamic::DynamicLaw>, crate::identify::dynamic::DynamicError>
    {
        let Some(fit) = self.dynamic.as_ref().and_then(|d| d.fit.as_ref()) else {
            return Ok(None);
        };
        let own = self.dynamic.as_ref().and_then(|d| d.static_curve.as_ref());
        let (positive, negative) = match own {
            Some(c) => (Some(c.positive.clone()), Some(c.negative.clone())),
            None => (self.positive.clone(), self.negative.clone()),
        };
        let branch = |b: &Option<FittedBranch>, name: &str| {
            b.as_ref().and_then(|b| b.branch().ok()).ok_or_else(|| {
                crate::identify::dynamic::DynamicError::Invalid {
                    field: format!("branches.{name}"),
                    expected: "the static curve of the dynamic law".into(),
                }
            })
        };
        let part = crate::identify::dynamic::DynamicPart {
            law: fit.law,
            elements: fit.elements,
            params: fit.params.clone(),
        };
        part.law(
            branch(&positive, "positive")?,
            branch(&negative, "negative")?,
        )
        .map(Some)
    }
}

/// A stored branch inside the physical domain of its form
/// ([`Branch::check_domain`]), every parameter finite.
fn check_branch(branch: &'static str, sign: f64, b: &FittedBranch) -> Result<(), ModelFileError> {
    let law = b.branch()?;
    law.validate(branch)
        .map_err(|source| ModelFileError::Invalid {
            form: b.form,
            source,
        })?;
    law.check_domain(sign, b.speed_range[1])
        .map_err(|source| ModelFileError::Domain { branch, source })?;
    // A stick limit given apart: of the branch's sign and not below its
    // force at zero slip (where a block that broke away would stop at once).
    if let Some(l) = &b.static_limit {
        if law.static_limit_fault(sign, l.value).is_some() {
            return Err(ModelFileError::Field {
                field: format!("branches.{branch}.static_limit.value"),
                found: l.value.to_string(),
                expected: "a force of the branch's sign, at least its force at zero slip",
            });
        }
    }
    Ok(())
}

/// The fit's per-recording setup and the provenance's fields that later
/// commands read: of the right type and range.
fn check_fields(fit: &FitSummary, p: &Provenance) -> Result<(), ModelFileError> {
    let field = |field: String, found: String, expected: &'static str| ModelFileError::Field {
        field,
        found,
        expected,
    };
    for (i, r) in fit.recordings.iter().enumerate() {
        if let Some(t) = r.tare_s.filter(|t| !(t.is_finite() && *t >= 0.0)) {
            return Err(field(
                format!("fit.recordings[{i}].tare_s"),
                t.to_string(),
                "a rest period ≥ 0 s",
            ));
        }
        if let Some(v) = r
            .belt_speed_m_per_s
            .filter(|v| !(v.is_finite() && *v != 0.0))
        {
            return Err(field(
                format!("fit.recordings[{i}].belt_speed_m_per_s"),
                v.to_string(),
                "a finite, non-zero belt speed in m/s",
            ));
        }
    }
    if p.sha256.len() != p.input.len() {
        return Err(field(
            "provenance.sha256".into(),
            format!("{} hashes for {} inputs", p.sha256.len(), p.input.len()),
            "one SHA-256 per input",
        ));
    }
    let is_hash = |h: &str| h.len() == 64 && h.bytes().all(|b| b.is_ascii_hexdigit());
    for (i, h) in p.sha256.iter().enumerate() {
        if !is_hash(h) {
            return Err(field(
                format!("provenance.sha256[{i}]"),
                format!("`{h}`"),
                "64 hexadecimal digits",
            ));
        }
    }
    // A friction map of a table of steady points has no rig: both empty.
    let no_rig = p.rig.is_empty() && p.rig_sha256.is_empty();
    if !no_rig && !is_hash(&p.rig_sha256) {
        return Err(field(
            "provenance.rig_sha256".into(),
            format!("`{}`", p.rig_sha256),
            "64 hexadecimal digits (or empty with an empty `rig`: a map of steady points)",
        ));
    }
    let settings = &p.settings;
    if !(settings.is_object() || settings.is_null()) {
        return Err(field(
            "provenance.settings".into(),
            settings.to_string(),
            "an object",
        ));
    }
    if let Some(t) = settings.get("tare_s").filter(|t| !t.is_null()) {
        if !t.as_f64().is_some_and(|t| t.is_finite() && t >= 0.0) {
            return Err(field(
                "provenance.settings.tare_s".into(),
                t.to_string(),
                "a rest period ≥ 0 s, or null",
            ));
        }
    }
    if let Some(speeds) = settings.get("belt_speeds_m_per_s").filter(|v| !v.is_null()) {
        let ok = speeds.as_array().is_some_and(|a| {
            a.iter()
                .all(|v| v.as_f64().is_some_and(|v| v.is_finite() && v != 0.0))
        });
        if !ok {
            return Err(field(
                "provenance.settings.belt_speeds_m_per_s".into(),
                speeds.to_string(),
                "a list of finite, non-zero belt speeds in m/s",
            ));
        }
    }
    Ok(())
}

impl FrictionModel {
    /// Parses a model file's text.
    ///
    /// # Errors
    /// [`ModelFileError`] for text that is not a valid model file.
    pub fn parse(text: &str) -> Result<FrictionModel, ModelFileError> {
        FrictionModel::try_from(ModelFile::parse(text)?)
    }

    /// The model file's text.
    pub fn to_json(&self) -> String {
        ModelFile::from(self).to_json()
    }

    /// The branches the model has, by name (`positive` first).
    pub fn branches(&self) -> impl Iterator<Item = (&'static str, &FittedBranch)> {
        [("positive", &self.positive), ("negative", &self.negative)]
            .into_iter()
            .filter_map(|(n, b)| b.as_ref().map(|b| (n, b)))
    }

    /// The measured asymmetric law (physical units) from both branches.
    ///
    /// # Errors
    /// A missing branch, one that cannot be simulated, or a model of the
    /// normalised coefficient.
    pub fn law(&self) -> Result<Asymmetric, ModelFileError> {
        if self.quantity != Quantity::Force {
            return Err(ModelFileError::NotForces);
        }
        let get = |name: &'static str, b: &Option<FittedBranch>| {
            b.as_ref()
                .ok_or(ModelFileError::MissingBranch { branch: name })?
                .branch()
        };
        let mut law = Asymmetric::new(
            get("positive", &self.positive)?,
            get("negative", &self.negative)?,
        );
        law.static_limits = [&self.positive, &self.negative]
            .map(|b| b.as_ref().and_then(FittedBranch::stick_limit));
        Ok(law)
    }

    /// The law to simulate, as [`FrictionModel::law`], except that a model
    /// with one branch gets the other as its mirror image (same
    /// magnitudes, opposite sign), with a warning saying so: a recording
    /// with the belt running one way rarely slips the other way, but the
    /// simulator needs both static limits.
    ///
    /// # Errors
    /// As [`FrictionModel::law`] when neither branch can be simulated.
    pub fn law_or_mirror(&self) -> Result<(Asymmetric, Vec<String>), ModelFileError> {
        if self.quantity != Quantity::Force {
            return Err(ModelFileError::NotForces);
        }
        match (&self.positive, &self.negative) {
            (Some(_), Some(_)) | (None, None) => self.law().map(|l| (l, Vec::new())),
            (Some(p), None) => {
                let positive = p.branch()?;
                let mut law = Asymmetric::new(positive, positive.mirrored());
                law.static_limits = [p.stick_limit(), p.stick_limit().map(|v| -v)];
                Ok((law, vec![mirror_warning("negative", "positive")]))
            }
            (None, Some(n)) => {
                let negative = n.branch()?;
                let mut law = Asymmetric::new(negative.mirrored(), negative);
                law.static_limits = [n.stick_limit().map(|v| -v), n.stick_limit()];
                Ok((law, vec![mirror_warning("positive", "negative")]))
            }
        }
    }

    /// The tare and belt speed the model's identification used for the
    /// input named `input` (matched by name, or as the same file), if it
    /// was one of its inputs. Models written before these were recorded per
    /// recording give them from the provenance's settings.
    pub fn setup_of(&self, input: &Path) -> Option<(Option<f64>, Option<f64>)> {
        let same = |name: &str| same_input(name, input);
        if let Some(r) = self.fit.recordings.iter().find(|r| same(&r.input)) {
            if r.tare_s.is_some() || r.belt_speed_m_per_s.is_some() {
                return Some((r.tare_s, r.belt_speed_m_per_s));
            }
        }
        let p = &self.provenance;
        let index = self.input_index(input)?;
        let settings = &p.settings;
        let tare = settings.get("tare_s").and_then(|v| v.as_f64());
        let speeds: Vec<f64> = settings
            .get("belt_speeds_m_per_s")
            .and_then(|v| v.as_array())
            .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
            .unwrap_or_default();
        let belt = match speeds.len() {
            1 => Some(speeds[0]),
            n if n == p.input.len() => Some(speeds[index]),
            _ => None,
        };
        Some((tare, belt))
    }
}

impl FrictionModel {
    /// The position in the provenance's inputs of the recording `input`
    /// (named alike, or the same file).
    pub fn input_index(&self, input: &Path) -> Option<usize> {
        self.provenance
            .input
            .iter()
            .position(|name| same_input(name, input))
    }
}

/// Whether the model's input `name` is the recording at `path`: the same
/// name, or the same file.
fn same_input(name: &str, path: &Path) -> bool {
    let a = Path::new(name);
    a == path || matches!((a.canonicalize(), path.canonicalize()), (Ok(x), Ok(y)) if x == y)
}

fn mirror_warning(missing: &str, have: &str) -> String {
    format!(
        "the model has no {missing} branch: the simulation uses the {have} branch mirrored (same magnitudes, opposite sign)"
    )
}

#[cfg(test)]
mod tests {
    /// A model file read back holds the numbers written, bit for bit:
    /// serde_json's default parser is off by one ulp on some (these three
    /// came out of a fit of recordings/belt_positive.lvm).
    #[test]
    fn model_files_read_back_the_numbers_they_wrote() {
        for v in [
            3.6756220540487283_f64,
            5.2852330987083044e-6,
            -0.18142993035640662,
        ] {
            let text = serde_json::to_string(&v).unwrap();
            let back: f64 = serde_json::from_str(&text).unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{text}");
        }
    }

    /// A linear branch T = ts − v·(ts − tmin)/vmax with the given standard
    /// errors and no correlation.
    fn linear(se_ts: Option<f64>, se_tmin: Option<f64>) -> super::FittedBranch {
        super::FittedBranch {
            form: crate::model::form::linear::FORM,
            params: [("ts", 3.0), ("tmin", 2.0), ("vmax", 0.5)]
                .map(|(k, v)| (k.to_string(), v))
                .into(),
            stderr: [("ts", se_ts), ("tmin", se_tmin)]
                .map(|(k, v)| (k.to_string(), v))
                .into(),
            correlation: Default::default(),
            speed_range: [0.0, 0.5],
            rmse: 0.1,
            n: 100,
            warnings: Vec::new(),
            selection: None,
            static_limit: None,
        }
    }

    #[test]
    fn the_band_is_the_delta_method_and_is_not_drawn_for_an_undetermined_fit() {
        // Closed form: ∂T/∂ts = 1 − v/vmax, ∂T/∂tmin = v/vmax, so with no
        // correlation the half-width is 1.96·√((1 − u)²σts² + u²σtmin²),
        // u = v/vmax.
        let speeds = [0.0, 0.1, 0.25, 0.5];
        let (curve, band) = linear(Some(0.03), Some(0.04))
            .curve_with_band(&speeds)
            .unwrap();
        let (lower, upper) = band.expect("a determined fit has its band");
        for (k, &v) in speeds.iter().enumerate() {
            let u = v / 0.5;
            let half =
                1.96 * ((1.0 - u).powi(2) * 0.03_f64.powi(2) + u * u * 0.04_f64.powi(2)).sqrt();
            assert!((curve[k] - (3.0 - u)).abs() < 1e-12);
            assert!((upper[k] - curve[k] - half).abs() < 1e-12, "v {v}");
            assert!((curve[k] - lower[k] - half).abs() < 1e-12, "v {v}");
        }
        // tmin known to 60 % (above the 50 % of UNDETERMINED), or not at
        // all: no band, and the parameter is named with its relative error.
        let vague = linear(Some(0.03), Some(1.2));
        assert_eq!(vague.undetermined(), vec![("tmin", Some(0.6))]);
        assert!(vague.curve_with_band(&speeds).unwrap().1.is_none());
        let unknown = linear(Some(0.03), None);
        assert_eq!(unknown.undetermined(), vec![("tmin", None)]);
        assert!(unknown.curve_with_band(&speeds).unwrap().1.is_none());
    }
}
