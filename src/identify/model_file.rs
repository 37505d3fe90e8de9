//! The fitted friction model file, `models/NAME.json`
//! (schema `frictionlab.friction-model.v1`, SI units: N and m/s, or a
//! normalised coefficient when `quantity` is `coefficient`).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::fit::{BranchFit, Form};
use crate::model::laws::{Asymmetric, Branch};

pub const SCHEMA: &str = "frictionlab.friction-model.v1";

/// One fitted branch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BranchRecord {
    pub form: String,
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
}

impl BranchRecord {
    pub fn of(fit: &BranchFit) -> BranchRecord {
        BranchRecord {
            form: fit.form.name().to_string(),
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
        }
    }

    fn param(&self, name: &str) -> Result<f64, String> {
        self.params
            .get(name)
            .copied()
            .ok_or_else(|| format!("branch `{}` has no parameter `{name}`", self.form))
    }

    /// The branch as the simulator's [`Branch`] (physical units), built by
    /// [`Branch::from_params`] like every other fitted branch.
    ///
    /// # Errors
    /// A message for an unknown form or a missing parameter.
    pub fn branch(&self) -> Result<Branch, String> {
        let form: Form = self
            .form
            .parse()
            .map_err(|e: super::fit::FitError| e.to_string())?;
        // The same message as before for a missing parameter.
        for name in form.params() {
            self.param(name)?;
        }
        Branch::from_params(form, &self.params).map_err(|e| e.to_string())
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
}

/// Where the model came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    pub input: Vec<String>,
    pub sha256: Vec<String>,
    pub rig: String,
    pub rig_sha256: String,
    pub settings: serde_json::Value,
    pub version: String,
}

/// The whole model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    pub schema: String,
    /// `force` (N) or `coefficient` (F/N).
    pub quantity: String,
    pub branches: BTreeMap<String, BranchRecord>,
    pub fit: FitSummary,
    pub segments: BTreeMap<String, SegmentSummary>,
    pub provenance: Provenance,
}

impl ModelFile {
    /// Reads and checks a model file.
    ///
    /// # Errors
    /// A message naming the file and what is wrong.
    pub fn read(path: &Path) -> Result<ModelFile, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let m: ModelFile =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        if m.schema != SCHEMA {
            return Err(format!(
                "{}: schema `{}`, expected `{SCHEMA}`",
                path.display(),
                m.schema
            ));
        }
        Ok(m)
    }

    /// The measured asymmetric law (physical units) from both branches.
    ///
    /// # Errors
    /// A message when a branch is missing or cannot be simulated, or when
    /// the model is of the normalised coefficient.
    pub fn law(&self) -> Result<Asymmetric, String> {
        if self.quantity != "force" {
            return Err(format!(
                "a `{}` model cannot be simulated as forces",
                self.quantity
            ));
        }
        let get = |name: &str| {
            self.branches
                .get(name)
                .ok_or_else(|| format!("the model has no `{name}` branch"))
                .and_then(|b| b.branch())
        };
        Ok(Asymmetric {
            positive: get("positive")?,
            negative: get("negative")?,
        })
    }

    /// The law to simulate, as [`ModelFile::law`], except that a model with
    /// one branch gets the other as its mirror image (same magnitudes,
    /// opposite sign), with a warning saying so: a recording with the belt
    /// running one way rarely slips the other way, but the simulator needs
    /// both static limits.
    ///
    /// # Errors
    /// As [`ModelFile::law`] when neither branch can be simulated.
    pub fn law_or_mirror(&self) -> Result<(Asymmetric, Vec<String>), String> {
        match (
            self.branches.contains_key("positive"),
            self.branches.contains_key("negative"),
        ) {
            (true, true) | (false, false) => self.law().map(|l| (l, Vec::new())),
            (has_positive, _) => {
                let (have, missing) = if has_positive {
                    ("positive", "negative")
                } else {
                    ("negative", "positive")
                };
                let mut with_mirror = self.clone();
                let record = self.branches[have].clone();
                with_mirror.branches.insert(missing.to_string(), record);
                let law = with_mirror.law()?;
                let law = if has_positive {
                    Asymmetric {
                        negative: law.positive.mirrored(),
                        ..law
                    }
                } else {
                    Asymmetric {
                        positive: law.negative.mirrored(),
                        ..law
                    }
                };
                Ok((
                    law,
                    vec![format!(
                        "the model has no {missing} branch: the simulation uses the {have} branch mirrored (same magnitudes, opposite sign)"
                    )],
                ))
            }
        }
    }
}
