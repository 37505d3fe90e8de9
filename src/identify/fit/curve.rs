//! A branch with its parameters (reported units): value and gradient.

use super::*;
use crate::model::form::Role;
use crate::model::laws::Branch;

/// T(v), and ∂T/∂(fitted parameters) written into `g` (the decay speeds'
/// too, not their logarithms).
#[inline]
pub(super) fn value_grad(curve: &Branch, v: f64, g: &mut [f64; MAX_FITTED]) -> f64 {
    let t = curve.value_log_grad(v, g);
    for j in curve.form().fitted_with(Role::DecaySpeed) {
        g[j] /= curve.params()[j];
    }
    t
}

/// Checks a parameter set for [`model_value`] and [`model_gradient`].
pub(super) fn checked_curve(form: Form, params: &[f64], fixed: &[f64]) -> Result<Branch, FitError> {
    let count = |what: &'static str, names: &[&str], found: usize| FitError::ParamCount {
        form,
        what,
        expected: names.len(),
        found,
        names: names.join(", "),
    };
    if params.len() != form.fitted().len() {
        return Err(count("fitted", &form.fitted(), params.len()));
    }
    if fixed.len() != form.fixed().len() {
        return Err(count("fixed", &form.fixed(), fixed.len()));
    }
    let names = form.params();
    for (name, &value) in names.iter().zip(params.iter().chain(fixed)) {
        if !value.is_finite() {
            return Err(FitError::InvalidParameter {
                form,
                name,
                value,
                expected: "a finite number",
            });
        }
    }
    for (spec, &value) in form.param_specs().iter().zip(params.iter().chain(fixed)) {
        if spec.valid.bound.excludes(value) {
            return Err(FitError::InvalidParameter {
                form,
                name: spec.name,
                value,
                expected: spec.valid.expected,
            });
        }
    }
    Ok(Branch::from_slices(form, params, fixed).expect("lengths checked above"))
}

/// T(v) of `form` with fitted parameters `params` (order of
/// [`Form::fitted`]) and fixed ones `fixed` (order of [`Form::fixed`]).
///
/// # Errors
///
/// [`FitError::ParamCount`] for slices of the wrong length,
/// [`FitError::InvalidParameter`] for a non-finite parameter or a
/// parameter outside its form's domain (a non-positive `vmax`, `t1`, `t2`
/// or `vs`, a negative `v0`).
pub fn model_value(form: Form, params: &[f64], fixed: &[f64], v: f64) -> Result<f64, FitError> {
    Ok(checked_curve(form, params, fixed)?.value(v))
}

/// T(v) as [`model_value`], with the analytic gradient ∂T/∂params written
/// into `grad` (same length and order as `params`).
///
/// # Errors
///
/// As [`model_value`], and [`FitError::ParamCount`] if `grad` is not as
/// long as `params`.
pub fn model_gradient(
    form: Form,
    params: &[f64],
    fixed: &[f64],
    v: f64,
    grad: &mut [f64],
) -> Result<f64, FitError> {
    let curve = checked_curve(form, params, fixed)?;
    if grad.len() != params.len() {
        return Err(FitError::ParamCount {
            form,
            what: "gradient",
            expected: params.len(),
            found: grad.len(),
            names: form.fitted().join(", "),
        });
    }
    let mut g = [0.0; MAX_FITTED];
    let value = value_grad(&curve, v, &mut g);
    grad.copy_from_slice(&g[..params.len()]);
    Ok(value)
}
