//! `frictionlab filter design | order | apply` (elliptic, or total
//! variation with the slider's motions).

use std::path::PathBuf;

use serde::Serialize;

use crate::condition::differentiate::{central_difference, real_derivative, Discretisation};
use crate::condition::hampel::Hampel;
use crate::condition::tv::{denoise, TvDenoised, TvSettings};
use crate::condition::ConditionError;
use crate::condition::{Design, EllipticSpec, MinimumOrder, OrderSpec, PadLen};
use crate::error::{Error, Result};
use crate::identify::motions::{
    motions_from_force, MotionError, Motions, SpringSlider, Thresholds,
};
use crate::table::{f64_column, Column, TableError};

/// `filter design --json`: the sections, gain, zeros and poles.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignReport {
    pub sos: Vec<[f64; 6]>,
    pub gain: f64,
    pub zeros: Vec<[f64; 2]>,
    pub poles: Vec<[f64; 2]>,
}

impl DesignReport {
    pub fn of(design: &Design) -> DesignReport {
        let pairs = |v: &[crate::condition::Complex]| v.iter().map(|c| [c.re, c.im]).collect();
        DesignReport {
            sos: design.sos.sections().to_vec(),
            gain: design.zpk.gain,
            zeros: pairs(&design.zpk.zeros),
            poles: pairs(&design.zpk.poles),
        }
    }

    /// A plain-text rendering for terminals.
    pub fn text(&self) -> String {
        let mut out = format!("gain {:e}\nsections [b0 b1 b2 a0 a1 a2]:\n", self.gain);
        for s in &self.sos {
            let row: Vec<String> = s.iter().map(|c| format!("{c:.15e}")).collect();
            out.push_str(&format!("  {}\n", row.join(" ")));
        }
        let roots = |name: &str, v: &[[f64; 2]]| {
            let mut s = format!("{name}:\n");
            for r in v {
                s.push_str(&format!("  {:+.15e} {:+.15e}i\n", r[0], r[1]));
            }
            s
        };
        out.push_str(&roots("zeros", &self.zeros));
        out.push_str(&roots("poles", &self.poles));
        out
    }
}

/// `filter design`.
///
/// # Errors
/// [`Error::Design`] naming the bad field.
pub fn design(spec: &EllipticSpec) -> Result<DesignReport> {
    Ok(DesignReport::of(&spec.design()?))
}

/// `filter order`.
///
/// # Errors
/// [`Error::Design`] naming the bad field.
pub fn order(spec: &OrderSpec) -> Result<MinimumOrder> {
    Ok(spec.minimum_order()?)
}

/// What `filter apply` computes: one column of `input`, through
/// `method`, written with the new columns beside the input's to `output`.
#[derive(Debug, Clone, PartialEq)]
pub struct ApplySpec {
    pub input: PathBuf,
    pub column: String,
    pub method: Method,
    pub output: PathBuf,
}

/// How `filter apply` conditions the column.
#[derive(Debug, Clone, PartialEq)]
pub enum Method {
    /// Despiking, an elliptic filter and a derivative: `NAME_despiked`,
    /// `NAME_filtered`, `NAME_derivative`.
    Elliptic(EllipticApply),
    /// Total-variation denoising (`NAME_tv`), and the slider's motions
    /// from it (`NAME_tv_velocity`, `NAME_tv_moving`).
    TotalVariation(TvApply),
}

/// The elliptic chain of `filter apply`.
#[derive(Debug, Clone, PartialEq)]
pub struct EllipticApply {
    /// The filter; its `sample_rate_hz` is replaced by the rate resolved
    /// from [`EllipticApply::sample_rate_hz`] and the table's time column.
    pub filter: EllipticSpec,
    /// The rate asked for, Hz; by default the rate of the table's time
    /// column (`t`, `time`, `t_s`, `Time (s)`, …), which a rate given must
    /// agree with to 1 %.
    pub sample_rate_hz: Option<f64>,
    pub zero_phase: bool,
    pub padlen: PadLen,
    /// Scale the cascade to unit DC gain (low-pass only).
    pub unit_dc_gain: bool,
    pub despike: Option<Hampel>,
    pub derivative: Option<Derivative>,
}

/// Total-variation denoising in `filter apply`.
#[derive(Debug, Clone, PartialEq)]
pub struct TvApply {
    pub settings: TvSettings,
    /// The slider's motions from the denoised force, if asked for.
    pub motions: Option<MotionSpec>,
    /// The rate asked for, Hz (only the motions need one), checked as
    /// [`EllipticApply::sample_rate_hz`].
    pub sample_rate_hz: Option<f64>,
}

/// The spring–slider and thresholds of the motions (docs/denoise.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionSpec {
    pub rig: SpringSlider,
    pub thresholds: Thresholds,
}

/// How `filter apply` differentiates the filtered column.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Derivative {
    Central,
    Real {
        time_constant_s: f64,
        method: Discretisation,
    },
}

/// What `filter apply` did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ApplyReport {
    pub input: PathBuf,
    pub output: PathBuf,
    pub samples: usize,
    pub columns_added: Vec<String>,
    pub despiked: Option<usize>,
    pub padlen: Option<usize>,
    /// The total-variation solve, with `--kind tv`.
    pub total_variation: Option<TvSummary>,
    /// The slider's motions, when asked for.
    pub motions: Option<Motions>,
}

/// A total-variation solve's certificate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TvSummary {
    pub lambda: f64,
    pub duality_gap: f64,
    pub relative_gap: f64,
    pub iterations: usize,
    pub objective: f64,
    pub polished: bool,
}

impl TvSummary {
    fn of(lambda: f64, r: &TvDenoised) -> TvSummary {
        TvSummary {
            lambda,
            duality_gap: r.duality_gap,
            relative_gap: r.relative_gap,
            iterations: r.iterations,
            objective: r.objective,
            polished: r.polished,
        }
    }
}

/// A table's time column, the first whose name says it is one, and the
/// scale of its unit to seconds.
fn time_column(df: &crate::table::Table) -> Option<(String, f64)> {
    use crate::acquire::tabular::time_column_scale;
    df.names()
        .into_iter()
        .find_map(|n| time_column_scale(n).map(|scale| (n.to_string(), scale)))
}

/// The sample rate of a table: `given`, checked against the table's time
/// column when it has one, or the time column's.
fn table_rate(
    df: &crate::table::Table,
    input: &std::path::Path,
    given: Option<f64>,
) -> Result<f64> {
    let time = time_column(df);
    let measured = match &time {
        Some((name, scale)) => {
            let t = f64_column(df, name, input)?;
            (t.len() >= 2 && t[t.len() - 1] > t[0])
                .then(|| (t.len() - 1) as f64 / ((t[t.len() - 1] - t[0]) * scale))
                .map(|rate| (name.as_str(), rate))
        }
        None => None,
    };
    match (given, measured) {
        (Some(g), Some((name, m))) if g > 0.0 && g.is_finite() && (g / m - 1.0).abs() > 0.01 => {
            Err(Error::setting(
                "sample_rate_hz",
                g,
                format!(
                "the rate of the table's time column `{name}`, {m:.6} Hz (give no rate to take it \
                 from there)"
            ),
            ))
        }
        (Some(g), _) => Ok(g),
        (None, Some((_, m))) => Ok(m),
        (None, None) => Err(Error::setting(
            "sample_rate_hz",
            "none",
            "the sample rate: the table has no time column (`t`, `time`, `t_s`, `Time (s)`, …)",
        )),
    }
}

/// The time of a table's first row, s (0 without a time column).
fn table_start(df: &crate::table::Table, input: &std::path::Path) -> Result<f64> {
    match time_column(df) {
        Some((name, scale)) => Ok(f64_column(df, &name, input)?
            .first()
            .map_or(0.0, |t| t * scale)),
        None => Ok(0.0),
    }
}

/// The columns `filter apply` adds, and what it says of them.
#[derive(Default)]
struct Added {
    columns: Vec<(String, Vec<f64>)>,
    despiked: Option<usize>,
    padlen: Option<usize>,
    total_variation: Option<TvSummary>,
    motions: Option<Motions>,
}

/// `filter apply`: reads the column, conditions it by `spec.method` and
/// writes the input with the new columns beside the original (elliptic:
/// `NAME_despiked`, `NAME_filtered`, `NAME_derivative`; total variation:
/// `NAME_tv`, with motions `NAME_tv_velocity` and `NAME_tv_moving`).
///
/// # Errors
/// [`Error`] naming the file, column, row or setting at fault; the output
/// is not touched on error.
pub fn apply(spec: &ApplySpec) -> Result<ApplyReport> {
    let input = spec.input.as_path();
    let mut df = crate::table::read(input)?;
    let x = f64_column(&df, &spec.column, input)?;
    let added = match &spec.method {
        Method::Elliptic(e) => elliptic(spec, e, &df, x)?,
        Method::TotalVariation(tv) => total_variation(spec, tv, &df, x)?,
    };
    let names: Vec<String> = added.columns.iter().map(|(n, _)| n.clone()).collect();
    for (name, values) in added.columns {
        if df.column(&name).is_some() {
            return Err(TableError::Exists {
                path: input.to_path_buf(),
                name,
            }
            .into());
        }
        df.columns.push((name, Column::F64(values)));
    }
    df.write(&spec.output)?;
    Ok(ApplyReport {
        input: input.to_path_buf(),
        output: spec.output.clone(),
        samples: df.rows(),
        columns_added: names,
        despiked: added.despiked,
        padlen: added.padlen,
        total_variation: added.total_variation,
        motions: added.motions,
    })
}

/// The condition layer's error, said to be of the column of the file.
fn signal_error(spec: &ApplySpec) -> impl Fn(ConditionError) -> Error + '_ {
    |e| Error::Signal {
        path: spec.input.clone(),
        column: spec.column.clone(),
        source: e,
    }
}

/// Despiking, the elliptic filter (causal or zero phase), the derivative.
fn elliptic(
    spec: &ApplySpec,
    e: &EllipticApply,
    df: &crate::table::Table,
    x: Vec<f64>,
) -> Result<Added> {
    let input = spec.input.as_path();
    let mut filter = e.filter.clone();
    filter.sample_rate_hz = table_rate(df, input, e.sample_rate_hz)?;
    let mut design = filter.design()?;
    if e.unit_dc_gain {
        if e.filter.band != crate::condition::Band::Lowpass {
            return Err(Error::setting(
                "unit_dc_gain",
                e.filter.band.as_str(),
                "a low-pass filter: only it has a pass band at DC",
            ));
        }
        design.sos = design.sos.with_unit_dc_gain();
    }
    let at = signal_error(spec);
    let mut added = Added::default();
    let mut signal = x;
    if let Some(hampel) = &e.despike {
        let d = hampel
            .apply(&signal)
            .map_err(|err| at(ConditionError::from(err)))?;
        added.despiked = Some(d.replaced_count());
        signal = d.values;
        added
            .columns
            .push((format!("{}_despiked", spec.column), signal.clone()));
    }
    let filtered = if e.zero_phase {
        added.padlen = Some(design.sos.padlen(e.padlen, signal.len()));
        design
            .sos
            .filtfilt(&signal, e.padlen)
            .map_err(|err| at(err.into()))?
    } else {
        design.sos.filter(&signal).map_err(|err| at(err.into()))?
    };
    let dt = 1.0 / filter.sample_rate_hz;
    let derivative = match e.derivative {
        None => None,
        Some(Derivative::Central) => Some(central_difference(&filtered, dt)),
        Some(Derivative::Real {
            time_constant_s,
            method,
        }) => Some(real_derivative(&filtered, dt, time_constant_s, method)),
    };
    let derivative = derivative.transpose().map_err(|err| at(err.into()))?;
    added
        .columns
        .push((format!("{}_filtered", spec.column), filtered));
    if let Some(d) = derivative {
        added
            .columns
            .push((format!("{}_derivative", spec.column), d));
    }
    Ok(added)
}

/// Total-variation denoising, and the motions from the denoised force.
fn total_variation(
    spec: &ApplySpec,
    tv: &TvApply,
    df: &crate::table::Table,
    x: Vec<f64>,
) -> Result<Added> {
    let input = spec.input.as_path();
    let mut added = Added::default();
    let name = format!("{}_tv", spec.column);
    let Some(m) = &tv.motions else {
        let r = denoise(&x, &tv.settings).map_err(|e| signal_error(spec)(e.into()))?;
        added.total_variation = Some(TvSummary::of(tv.settings.lambda, &r));
        added.columns.push((name, r.x));
        return Ok(added);
    };
    let dt = 1.0 / table_rate(df, input, tv.sample_rate_hz)?;
    let t0 = table_start(df, input)?;
    let found = motions_from_force(&x, t0, dt, &m.rig, &tv.settings, &m.thresholds).map_err(
        |e| match e {
            MotionError::Condition(c) => signal_error(spec)(c),
            other => Error::from(other),
        },
    )?;
    added.total_variation = Some(TvSummary::of(tv.settings.lambda, &found.denoised));
    // The velocity over interval i at row i; the last row repeats the last
    // interval's.
    let mut v = found.velocity_m_per_s;
    v.push(v.last().copied().unwrap_or(m.rig.puller_speed_m_per_s));
    let mut moving = vec![0.0; v.len()];
    for motion in &found.motions.motions {
        moving[motion.start..motion.stop].fill(1.0);
    }
    added.columns.push((name.clone(), found.denoised.x));
    added.columns.push((format!("{name}_velocity"), v));
    added.columns.push((format!("{name}_moving"), moving));
    added.motions = Some(found.motions);
    Ok(added)
}
