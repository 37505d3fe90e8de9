//! Friction maps from tables of steady points (docs/regimes.md) for the
//! Python package.

use std::path::PathBuf;

use pyo3::prelude::*;

use frictionlab::identify::{FormChoice, IdentifyOptions, Quantity};
use frictionlab::Error;

use super::{detached, NativeModel};

/// The form choice a name gives (`auto` or a form's name).
fn choice(name: &str, setting: &'static str) -> frictionlab::Result<FormChoice> {
    serde_json::from_value(serde_json::Value::String(name.to_string()))
        .map_err(|_| Error::setting(setting, name, "auto or a form's name (docs/laws.md)"))
}

/// A friction map from the table of steady points at `table`, written to
/// `out` (with its figure beside it); the model.
#[pyfunction]
#[pyo3(signature = (table, out, positive, negative, coefficient))]
pub(crate) fn friction_map(
    py: Python<'_>,
    table: PathBuf,
    out: PathBuf,
    positive: &str,
    negative: &str,
    coefficient: bool,
) -> PyResult<NativeModel> {
    let inner = detached(py, |_| {
        let options = IdentifyOptions {
            positive: choice(positive, "positive")?,
            negative: choice(negative, "negative")?,
            quantity: if coefficient {
                Quantity::Coefficient
            } else {
                Quantity::Force
            },
            ..IdentifyOptions::default()
        };
        frictionlab::app::recordings_exist(std::slice::from_ref(&table))?;
        frictionlab::app::friction_map::friction_map(&table, &options, &out)
    })?;
    Ok(NativeModel { inner })
}
