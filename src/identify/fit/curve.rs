//! A branch with its parameters (reported units): value and gradient.

use super::*;

/// One branch with its parameters, in reported units.
#[derive(Debug, Clone, Copy)]
pub(super) enum Curve {
    Linear {
        ts: f64,
        tmin: f64,
        vmax: f64,
    },
    DoubleExponential {
        ts: f64,
        a1: f64,
        t1: f64,
        a2: f64,
        t2: f64,
        v0: f64,
    },
    NegativeSlope {
        ts: f64,
        gamma: f64,
    },
    Stribeck {
        ts: f64,
        td: f64,
        vs: f64,
    },
    CoulombViscous {
        tc: f64,
        cv: f64,
    },
}

/// x·exp(−x) given e = exp(−x), without 0·∞ when the exponential
/// underflows.
#[inline]
pub(super) fn x_exp(e: f64, x: f64) -> f64 {
    if e == 0.0 {
        0.0
    } else {
        e * x
    }
}

impl Curve {
    /// `fitted` in [`Form::fitted`] order (at least that long); `fixed` is
    /// `vmax` or `v0`, ignored by the other forms.
    pub(super) fn new(form: Form, fitted: &[f64], fixed: f64) -> Curve {
        match form {
            Form::Linear => Curve::Linear {
                ts: fitted[0],
                tmin: fitted[1],
                vmax: fixed,
            },
            Form::DoubleExponential => Curve::DoubleExponential {
                ts: fitted[0],
                a1: fitted[1],
                t1: fitted[2],
                a2: fitted[3],
                t2: fitted[4],
                v0: fixed,
            },
            Form::NegativeSlope => Curve::NegativeSlope {
                ts: fitted[0],
                gamma: fitted[1],
            },
            Form::Stribeck => Curve::Stribeck {
                ts: fitted[0],
                td: fitted[1],
                vs: fitted[2],
            },
            Form::CoulombViscous => Curve::CoulombViscous {
                tc: fitted[0],
                cv: fitted[1],
            },
        }
    }

    /// T(v), by the same expressions as [`Curve::value_log_grad`].
    #[inline]
    pub(super) fn value(&self, v: f64) -> f64 {
        match *self {
            Curve::Linear { ts, tmin, vmax } => {
                let u = v / vmax;
                ts * (1.0 - u) + tmin * u
            }
            Curve::DoubleExponential {
                ts,
                a1,
                t1,
                a2,
                t2,
                v0,
            } => ts + a1 * (-(v - v0) / t1).exp() + a2 * (-(v - v0) / t2).exp(),
            Curve::NegativeSlope { ts, gamma } => ts * (1.0 / (1.0 + gamma * v)),
            Curve::Stribeck { ts, td, vs } => td + (ts - td) * (-(v / vs)).exp(),
            Curve::CoulombViscous { tc, cv } => tc + cv * v,
        }
    }

    /// T(v), and ∂T/∂(fitted parameters) written into `g`.
    #[inline]
    pub(super) fn value_grad(&self, v: f64, g: &mut [f64; MAX_FITTED]) -> f64 {
        let t = self.value_log_grad(v, g);
        match *self {
            Curve::DoubleExponential { t1, t2, .. } => {
                g[2] /= t1;
                g[4] /= t2;
            }
            Curve::Stribeck { vs, .. } => g[2] /= vs,
            _ => {}
        }
        t
    }

    /// T(v) and its derivatives as the fit uses them: ∂T/∂θ, except for
    /// the time constants (`t1`, `t2`, `vs`), where it is
    /// θ·∂T/∂θ = ∂T/∂ln θ, which stays in range whatever the speed scale.
    #[inline]
    pub(super) fn value_log_grad(&self, v: f64, g: &mut [f64; MAX_FITTED]) -> f64 {
        match *self {
            Curve::Linear { ts, tmin, vmax } => {
                let u = v / vmax;
                g[0] = 1.0 - u;
                g[1] = u;
                // Exactly ts at v = 0 and tmin at v = vmax.
                ts * (1.0 - u) + tmin * u
            }
            Curve::DoubleExponential {
                ts,
                a1,
                t1,
                a2,
                t2,
                v0,
            } => {
                let x1 = (v - v0) / t1;
                let x2 = (v - v0) / t2;
                let e1 = (-x1).exp();
                let e2 = (-x2).exp();
                g[0] = 1.0;
                g[1] = e1;
                g[2] = a1 * x_exp(e1, x1);
                g[3] = e2;
                g[4] = a2 * x_exp(e2, x2);
                ts + a1 * e1 + a2 * e2
            }
            Curve::NegativeSlope { ts, gamma } => {
                let d = 1.0 / (1.0 + gamma * v);
                g[0] = d;
                g[1] = -ts * v * d * d;
                ts * d
            }
            Curve::Stribeck { ts, td, vs } => {
                let x = v / vs;
                let e = (-x).exp();
                g[0] = e;
                // 1 − e without cancellation at small v/vs.
                g[1] = -(-x).exp_m1();
                g[2] = (ts - td) * x_exp(e, x);
                td + (ts - td) * e
            }
            Curve::CoulombViscous { tc, cv } => {
                g[0] = 1.0;
                g[1] = v;
                tc + cv * v
            }
        }
    }
}

/// Checks a parameter set for [`model_value`] and [`model_gradient`].
pub(super) fn checked_curve(form: Form, params: &[f64], fixed: &[f64]) -> Result<Curve, FitError> {
    let count = |what: &'static str, names: &[&str], found: usize| FitError::ParamCount {
        form,
        what,
        expected: names.len(),
        found,
        names: names.join(", "),
    };
    if params.len() != form.fitted().len() {
        return Err(count("fitted", form.fitted(), params.len()));
    }
    if fixed.len() != form.fixed().len() {
        return Err(count("fixed", form.fixed(), fixed.len()));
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
    let positive: &[&'static str] = match form {
        Form::Linear => &["vmax"],
        Form::DoubleExponential => &["t1", "t2"],
        Form::Stribeck => &["vs"],
        _ => &[],
    };
    for (name, &value) in names.iter().zip(params.iter().chain(fixed)) {
        if positive.contains(name) && value <= 0.0 {
            return Err(FitError::InvalidParameter {
                form,
                name,
                value,
                expected: "a positive number",
            });
        }
    }
    let mut all = [0.0; MAX_FITTED];
    all[..params.len()].copy_from_slice(params);
    Ok(Curve::new(
        form,
        &all,
        fixed.first().copied().unwrap_or(0.0),
    ))
}

/// T(v) of `form` with fitted parameters `params` (order of
/// [`Form::fitted`]) and fixed ones `fixed` (order of [`Form::fixed`]).
///
/// # Errors
///
/// [`FitError::ParamCount`] for slices of the wrong length,
/// [`FitError::InvalidParameter`] for a non-finite parameter or a
/// non-positive `vmax`, `t1`, `t2` or `vs`.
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
    let value = curve.value_grad(v, &mut g);
    grad.copy_from_slice(&g[..params.len()]);
    Ok(value)
}
