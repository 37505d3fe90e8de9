//! `frictionlab filter design | order | apply`.

use std::path::PathBuf;

use polars::prelude::{Column as PColumn, NamedFrom, Series};
use serde::Serialize;

use crate::condition::differentiate::{central_difference, real_derivative, Discretisation};
use crate::condition::hampel::Hampel;
use crate::condition::ConditionError;
use crate::condition::{Design, EllipticSpec, MinimumOrder, OrderSpec, PadLen};
use crate::error::{Error, Result};
use crate::table::{f64_column, read_frame, write_frame, TableError};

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

/// What `filter apply` computes.
#[derive(Debug, Clone, PartialEq)]
pub struct ApplySpec {
    pub input: PathBuf,
    pub column: String,
    /// The filter; its `sample_rate_hz` is replaced by the rate resolved
    /// from [`ApplySpec::sample_rate_hz`] and the table's time column.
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
    pub output: PathBuf,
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
}

/// The sample rate of a table: `given`, checked against the table's time
/// column when it has one, or the time column's.
fn table_rate(
    df: &polars::prelude::DataFrame,
    input: &std::path::Path,
    given: Option<f64>,
) -> Result<f64> {
    use crate::acquire::tabular::time_column_scale;
    let time = df
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .find_map(|n| time_column_scale(&n).map(|scale| (n, scale)));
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

/// `filter apply`: reads the column, despikes, filters (causal or zero
/// phase) and differentiates it, and writes the input with the new
/// columns `NAME_despiked`, `NAME_filtered`, `NAME_derivative` beside the
/// original.
///
/// # Errors
/// [`Error`] naming the file, column, row or setting at fault; the output
/// is not touched on error.
pub fn apply(spec: &ApplySpec) -> Result<ApplyReport> {
    let input = spec.input.as_path();
    let mut df = read_frame(input)?;
    let mut filter = spec.filter.clone();
    filter.sample_rate_hz = table_rate(&df, input, spec.sample_rate_hz)?;
    let mut design = filter.design()?;
    if spec.unit_dc_gain {
        if spec.filter.band != crate::condition::Band::Lowpass {
            return Err(Error::setting(
                "unit_dc_gain",
                spec.filter.band.as_str(),
                "a low-pass filter: only it has a pass band at DC",
            ));
        }
        design.sos = design.sos.with_unit_dc_gain();
    }
    let x = f64_column(&df, &spec.column, input)?;
    let at = |e: ConditionError| Error::Signal {
        path: input.to_path_buf(),
        column: spec.column.clone(),
        source: e,
    };

    let mut added: Vec<(String, Vec<f64>)> = Vec::new();
    let mut despiked = None;
    let mut signal = x;
    if let Some(hampel) = &spec.despike {
        let d = hampel
            .apply(&signal)
            .map_err(|e| at(ConditionError::from(e)))?;
        despiked = Some(d.replaced_count());
        signal = d.values;
        added.push((format!("{}_despiked", spec.column), signal.clone()));
    }
    let (filtered, padlen) = if spec.zero_phase {
        let n = design.sos.padlen(spec.padlen, signal.len());
        let y = design
            .sos
            .filtfilt(&signal, spec.padlen)
            .map_err(|e| at(e.into()))?;
        (y, Some(n))
    } else {
        let y = design.sos.filter(&signal).map_err(|e| at(e.into()))?;
        (y, None)
    };
    let dt = 1.0 / spec.filter.sample_rate_hz;
    if let Some(derivative) = spec.derivative {
        let d = match derivative {
            Derivative::Central => central_difference(&filtered, dt),
            Derivative::Real {
                time_constant_s,
                method,
            } => real_derivative(&filtered, dt, time_constant_s, method),
        }
        .map_err(|e| at(e.into()))?;
        added.push((format!("{}_filtered", spec.column), filtered));
        added.push((format!("{}_derivative", spec.column), d));
    } else {
        added.push((format!("{}_filtered", spec.column), filtered));
    }

    let names: Vec<String> = added.iter().map(|(n, _)| n.clone()).collect();
    for (name, values) in added {
        if df.column(&name).is_ok() {
            return Err(TableError::Exists {
                path: input.to_path_buf(),
                name,
            }
            .into());
        }
        let series = Series::new(name.as_str().into(), values);
        df.with_column(PColumn::from(series))
            .map_err(|e| TableError::Write {
                path: spec.output.clone(),
                message: format!("adding column `{name}`: {e}"),
            })?;
    }
    write_frame(&spec.output, &mut df)?;
    Ok(ApplyReport {
        input: input.to_path_buf(),
        output: spec.output.clone(),
        samples: df.height(),
        columns_added: names,
        despiked,
        padlen,
    })
}
