//! Total-variation denoising (docs/denoise.md) for the Python package.

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use frictionlab::Error;

use super::{detached, samples};

/// Total-variation denoising: (x, the solve's certificate: duality_gap,
/// relative_gap, iterations, objective, polished).
#[pyfunction]
#[pyo3(signature = (d, lam, gap_tolerance, max_iters))]
pub(crate) fn tv_denoise<'py>(
    py: Python<'py>,
    d: PyReadonlyArray1<'py, f64>,
    lam: f64,
    gap_tolerance: f64,
    max_iters: usize,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyDict>)> {
    use frictionlab::condition::tv::{denoise, TvSettings};
    let settings = TvSettings {
        lambda: lam,
        gap_tolerance,
        max_iters,
    };
    let mut copy = Vec::new();
    let d = samples(&d, &mut copy);
    let r = detached(py, |_| {
        denoise(d, &settings)
            .map_err(|e| Error::from(frictionlab::condition::ConditionError::from(e)))
    })?;
    let info = PyDict::new(py);
    info.set_item("duality_gap", r.duality_gap)?;
    info.set_item("relative_gap", r.relative_gap)?;
    info.set_item("iterations", r.iterations)?;
    info.set_item("objective", r.objective)?;
    info.set_item("polished", r.polished)?;
    Ok((r.x.into_pyarray(py), info))
}
