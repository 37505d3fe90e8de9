//! What a driven rig's model file holds beside its branches (filled by
//! `driven::identify`): the schema's types live with the model file, so
//! that the model file does not import the layer that fills it.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// The filter a recording was conditioned with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilterUsed {
    pub order: usize,
    pub ripple_db: f64,
    pub attenuation_db: f64,
    pub cutoff_hz: f64,
    /// The step response's half-width, samples.
    pub smear_samples: usize,
}

/// A value with its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Estimate {
    pub value: f64,
    pub stderr: Option<f64>,
}

/// One recording's part in a driven fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrivenRecording {
    pub input: String,
    pub samples: usize,
    /// Samples fitted, and those left out near reversals and at rest (and
    /// the ends).
    pub used: usize,
    pub excluded: usize,
    pub guide_speed_m_per_s: f64,
    pub filter: FilterUsed,
    /// The position's white noise, m rms, and the velocity noise after
    /// conditioning, m/s rms.
    pub noise_position_m: f64,
    pub noise_velocity_m_per_s: f64,
    /// |v_rel| below which samples are not fitted, m/s.
    pub reversal_band_m_per_s: f64,
    /// RMS of the filtered drive force, and of the fit's residual over the
    /// fitted samples, N.
    pub force_rms_n: f64,
    pub residual_rms_n: f64,
    /// Relative weight (1/σ², the largest 1).
    pub weight: f64,
}

/// What a driven model holds beside its branches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrivenSummary {
    /// The mass the model uses, kg (identified, or the rig file's).
    pub mass_kg: f64,
    pub mass_identified: bool,
    pub symmetric: bool,
    /// The offset force the model uses, N (0 when not identified).
    pub offset_n: f64,
    /// Correlations between every pair of fitted parameters, named
    /// `mass_kg`, `offset_n`, `positive.NAME`, `negative.NAME`.
    pub correlation: BTreeMap<String, f64>,
    /// How the standard errors were computed.
    pub standard_errors: String,
    pub recordings: Vec<DrivenRecording>,
}
