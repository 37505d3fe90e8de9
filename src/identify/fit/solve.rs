//! Fitting: validation, the exact linear solve, starting values, the least squares, the summary with standard errors and warnings.

use super::*;
use crate::model::form::{Role, Seed, SeedData, SHAPE_RANGE};

/// What validation learns about the data.
pub(super) struct DataSummary {
    pub(super) vmin: f64,
    pub(super) vmax: f64,
    pub(super) distinct: usize,
    pub(super) wmax: f64,
}

pub(super) fn validate(form: Form, data: &BranchData<'_>) -> Result<DataSummary, FitError> {
    let n = data.speed.len();
    if n == 0 {
        return Err(FitError::Empty);
    }
    let mismatch = |what, found| FitError::LengthMismatch {
        what,
        expected: n,
        found,
    };
    if data.force.len() != n {
        return Err(mismatch("force", data.force.len()));
    }
    if let Some(w) = data.weight {
        if w.len() != n {
            return Err(mismatch("weight", w.len()));
        }
    }
    for (what, column) in [("speed", data.speed), ("force", data.force)] {
        if let Some((index, &value)) = column.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(FitError::NonFinite { what, index, value });
        }
    }
    if let Some((index, &value)) = data.speed.iter().enumerate().find(|(_, &v)| v < 0.0) {
        return Err(FitError::NegativeSpeed { index, value });
    }
    let mut wmax = 1.0;
    if let Some(w) = data.weight {
        if let Some((index, &value)) = w
            .iter()
            .enumerate()
            .find(|(_, &v)| !(v.is_finite() && v > 0.0))
        {
            return Err(FitError::InvalidWeight { index, value });
        }
        wmax = w.iter().fold(0.0f64, |a, &b| a.max(b));
    }
    let p = form.fitted().len();
    if n < p + 1 {
        return Err(FitError::TooFewPoints {
            form,
            n,
            fitted: p,
            needed: p + 1,
        });
    }
    let mut sorted = data.speed.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mut distinct = 1;
    for w in sorted.windows(2) {
        if w[1] != w[0] {
            distinct += 1;
        }
    }
    let (vmin, vmax) = (sorted[0], sorted[n - 1]);
    if distinct == 1 {
        return Err(FitError::NoSpeedRange { form, speed: vmin });
    }
    Ok(DataSummary {
        vmin,
        vmax,
        distinct,
        wmax,
    })
}

/// Internal coordinates of a form's fitted parameters, scaled by the
/// data: forces by `f`, speeds by `v` (largest speed) or, for decays from
/// a fixed origin, `r` (speed range).
pub(super) fn coords(form: Form, f: f64, v: f64, r: f64, decay: [f64; 2]) -> Vec<Coord> {
    let decay_scale = if form.has_origin() { r } else { v };
    form.fitted_specs()
        .iter()
        .map(|spec| match spec.role {
            Role::Slope => Coord::linear(f / v),
            Role::PoleRate => Coord {
                lo: MIN_GAMMA_VMAX,
                ..Coord::linear(1.0 / v)
            },
            Role::DecaySpeed => Coord::time_constant(decay_scale, decay),
            Role::Shape => Coord::time_constant(1.0, SHAPE_RANGE),
            Role::Static | Role::Level | Role::Amplitude | Role::Fixed(_) => Coord::linear(f),
        })
        .collect()
}

/// Fits `form` to `data` by weighted least squares.
///
/// A linear branch (Eq. 6) through exact points comes back exactly, with
/// `vmax` fixed at the largest speed:
///
/// ```
/// use frictionlab::identify::fit::{fit_branch, BranchData, FitOptions};
/// use frictionlab::model::form::linear;
/// let speed: Vec<f64> = (0..50).map(|k| 0.01 + 0.005 * k as f64).collect();
/// let force: Vec<f64> = speed.iter().map(|v| 3.63 - v * (3.63 - 0.86) / 0.255).collect();
/// let data = BranchData { speed: &speed, force: &force, weight: None };
/// let fit = fit_branch(linear::FORM, &data, &FitOptions::default())?;
/// assert!((fit.params["ts"] - 3.63).abs() < 1e-9);
/// assert!((fit.params["tmin"] - 0.86).abs() < 1e-9);
/// assert_eq!(fit.params["vmax"], 0.255);
/// # Ok::<(), frictionlab::identify::fit::FitError>(())
/// ```
///
/// # Errors
///
/// Bad data ([`FitError::Empty`], [`FitError::LengthMismatch`],
/// [`FitError::NonFinite`], [`FitError::NegativeSpeed`],
/// [`FitError::InvalidWeight`], [`FitError::TooFewPoints`] when there are
/// not more points than fitted parameters, [`FitError::NoSpeedRange`]), a
/// bad option ([`FitError::InvalidOption`]), or [`FitError::Solver`].
/// Parameters the data do not determine are not errors: they come back with
/// infinite or large standard errors and a warning.
pub fn fit_branch(
    form: Form,
    data: &BranchData<'_>,
    options: &FitOptions,
) -> Result<BranchFit, FitError> {
    options.validate()?;
    let summary = validate(form, data)?;
    let n = data.speed.len();
    let p = form.fitted().len();
    let force_scale = {
        let m = data.force.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
        if m > 0.0 {
            m
        } else {
            1.0
        }
    };
    let sqrt_w = match data.weight {
        Some(w) => w.iter().map(|&wi| (wi / summary.wmax).sqrt()).collect(),
        None => vec![1.0; n],
    };
    let fixed = form.fixed_from_speeds(summary.vmin, summary.vmax);
    let lsq = Lsq {
        form,
        speed: data.speed.to_vec(),
        force: data.force.to_vec(),
        sqrt_w,
        fixed,
        coords: coords(
            form,
            force_scale,
            summary.vmax,
            summary.vmax - summary.vmin,
            options.decay_range,
        ),
        force_scale,
    };
    let unrepresentable = |name| FitError::Unrepresentable {
        form,
        name,
        force_scale,
        speed_scale: summary.vmax,
    };
    for (c, name) in lsq.coords.iter().zip(form.fitted()) {
        if !(c.scale.is_finite() && c.scale > 0.0) {
            return Err(unrepresentable(name));
        }
    }
    let mut warnings = Vec::new();
    let (mut x, iterations) = if form.is_linear() {
        (solve_linear(&lsq)?, 0)
    } else {
        let start = starting_point(&lsq, options);
        let (x, iters, at_max_iters) = least_squares(&lsq, start, options)?;
        if at_max_iters {
            warnings.push(format!(
                "{form}: the solver stopped at max_iters = {} before converging; the parameters may not be at the optimum",
                options.max_iters
            ));
        }
        (x, iters)
    };
    let theta: Vec<f64> = lsq
        .coords
        .iter()
        .zip(&x)
        .map(|(c, &u)| c.theta(u))
        .collect();
    for &(a, b) in form.def().canonical_swaps(&theta) {
        x.swap(a, b);
    }
    let dof = n - p;
    if dof < 10 {
        warnings.push(format!(
            "{form}: only {n} points for {p} fitted parameters ({dof} degrees of freedom): the noise level, and with it every stderr, is uncertain by about {:.0} %",
            100.0 / (2.0 * dof as f64).sqrt()
        ));
    }
    if summary.distinct < p + 1 {
        warnings.push(format!(
            "{form}: only {} distinct speeds for {p} fitted parameters",
            summary.distinct
        ));
    }
    let fit = summarise(&lsq, &x, iterations, warnings, [summary.vmin, summary.vmax]);
    if let Some(name) = form.fitted().iter().find(|n| !fit.params[**n].is_finite()) {
        return Err(unrepresentable(name));
    }
    Ok(fit)
}

/// Exact weighted least squares for the forms linear in their parameters.
pub(super) fn solve_linear(lsq: &Lsq) -> Result<Vec<f64>, FitError> {
    let p = lsq.p();
    let zero = vec![0.0; p];
    // Linear model: J̃ does not depend on x and r̃(0) = −√ŵ·F/F_scale.
    let (jac, r0) = lsq.jacobian(&zero);
    let norms: Vec<f64> = jac.column_iter().map(|c| c.norm()).collect();
    let scaled = DMatrix::from_fn(jac.nrows(), p, |i, j| {
        if norms[j] > 0.0 {
            jac[(i, j)] / norms[j]
        } else {
            0.0
        }
    });
    let svd =
        SVD::try_new(scaled, true, true, f64::EPSILON, 10_000).ok_or_else(|| FitError::Solver {
            form: lsq.form,
            message: "SVD of the design matrix did not converge".to_string(),
        })?;
    let smax = svd.singular_values.max();
    let eps = (smax * lsq::SINGULAR_CUTOFF * lsq::SINGULAR_CUTOFF).max(f64::MIN_POSITIVE);
    let y = svd.solve(&(-r0), eps).map_err(|e| FitError::Solver {
        form: lsq.form,
        message: e.to_string(),
    })?;
    Ok((0..p)
        .map(|j| if norms[j] > 0.0 { y[j] / norms[j] } else { 0.0 })
        .collect())
}

/// Which internal coordinates enter nonlinearly, and which linearly.
pub(super) fn split(form: Form) -> (Vec<usize>, Vec<usize>) {
    (0..form.fitted_specs().len()).partition(|&j| form.fitted_specs()[j].is_nonlinear())
}

/// Features of the data for starting values: mean force at the lowest and
/// highest speeds and the speed where it has fallen 63 % of the way.
pub(super) struct Features {
    pub(super) low: f64,
    pub(super) high: f64,
    pub(super) v_low: f64,
    pub(super) v_high: f64,
    pub(super) v63: Option<f64>,
}

pub(super) fn features(lsq: &Lsq) -> Features {
    let m = lsq.speed.len();
    let mut idx: Vec<usize> = (0..m).collect();
    idx.sort_by(|&a, &b| lsq.speed[a].total_cmp(&lsq.speed[b]));
    let mean = |ids: &[usize]| {
        let (mut sw, mut sf, mut sv) = (0.0, 0.0, 0.0);
        for &i in ids {
            let w = lsq.sqrt_w[i] * lsq.sqrt_w[i];
            sw += w;
            sf += w * lsq.force[i];
            sv += w * lsq.speed[i];
        }
        (sf / sw, sv / sw)
    };
    let k = (m / 20).clamp(3.min(m), m);
    let (low, v_low) = mean(&idx[..k]);
    let (high, v_high) = mean(&idx[m - k..]);
    // Equal-count bins, then the first crossing of the 1/e level.
    let bins = (m / 10).clamp(2, 20).min(m);
    let target = high + (low - high) / std::f64::consts::E;
    let mut v63 = None;
    let mut prev: Option<(f64, f64)> = None;
    for b in 0..bins {
        let ids = &idx[b * m / bins..(b + 1) * m / bins];
        if ids.is_empty() {
            continue;
        }
        let (f, v) = mean(ids);
        if let Some((pf, pv)) = prev {
            if (pf - target) * (f - target) <= 0.0 && pf != f {
                v63 = Some(pv + (v - pv) * (pf - target) / (pf - f));
                break;
            }
        }
        prev = Some((f, v));
    }
    Features {
        low,
        high,
        v_low,
        v_high,
        v63,
    }
}

/// Seeds for the nonlinear internal coordinates: data features plus a grid.
pub(super) fn seeds(lsq: &Lsq) -> Vec<Vec<f64>> {
    let feat = features(lsq);
    let vmax = lsq.speed.iter().fold(0.0f64, |a, &b| a.max(b));
    let (nonlinear, _) = split(lsq.form);
    let decay_scale = nonlinear
        .iter()
        .map(|&j| lsq.coords[j])
        .find(|c| c.log)
        .map_or(vmax, |c| c.scale);
    let data = SeedData {
        low: feat.low,
        v_low: feat.v_low,
        high: feat.high,
        v_high: feat.v_high,
        v63: feat.v63,
        vmax,
        decay_scale,
        origin: lsq.origin(),
    };
    lsq.form
        .def()
        .seeds(&data)
        .into_iter()
        .map(|seed| {
            seed.iter()
                .zip(&nonlinear)
                .map(|(s, &j)| match *s {
                    Seed::Value(theta) => lsq.coords[j].internal(theta),
                    Seed::Internal(u) => u,
                })
                .collect()
        })
        .collect()
}

/// Starting point for the least squares: grid and feature seeds on the
/// profiled cost, the best three refined by Nelder–Mead, the best kept.
pub(super) fn starting_point(lsq: &Lsq, options: &FitOptions) -> Vec<f64> {
    let sample = lsq.subsample(START_POINTS);
    let (nonlinear, linear) = split(lsq.form);
    let profile = ProfileProblem {
        lsq: &sample,
        base: vec![0.0; lsq.p()],
        nonlinear: &nonlinear,
        linear: &linear,
    };
    let mut scored: Vec<(f64, Vec<f64>)> = seeds(&sample)
        .into_iter()
        .map(|z| (profile.full(&z).0, z))
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    scored.dedup_by(|a, b| a.1 == b.1);
    let floor = sample.cost_floor();
    let mut best: Option<(f64, Vec<f64>)> = None;
    for (c0, z0) in scored.into_iter().take(3) {
        let z = nelder_mead(&profile, &z0, c0, floor, options.start_iters).unwrap_or(z0);
        let (c, x) = profile.full(&z);
        if best.as_ref().is_none_or(|(bc, _)| c < *bc) {
            best = Some((c, x));
        }
    }
    // The profile's linear coordinates came from the subsample: project
    // again on the full data.
    let mut x = best.map(|b| b.1).unwrap_or_else(|| vec![0.0; lsq.p()]);
    lsq.project(&mut x, &linear);
    x
}

pub(super) fn nelder_mead(
    profile: &ProfileProblem<'_>,
    z0: &[f64],
    c0: f64,
    floor: f64,
    iters: u64,
) -> Option<Vec<f64>> {
    let k = z0.len();
    let mut simplex = vec![DVector::from_column_slice(z0)];
    for j in 0..k {
        let mut z = DVector::from_column_slice(z0);
        // Log coordinates: a factor 1.65; gamma·vmax: half its size.
        z[j] += 0.5 * z0[j].abs().max(1.0);
        simplex.push(z);
    }
    let tol = if c0.is_finite() {
        (1e-10 * c0).max(floor)
    } else {
        floor
    };
    let solver = NelderMead::new(simplex).with_sd_tolerance(tol).ok()?;
    let result = Executor::new(profile.clone(), solver)
        .configure(|s| s.max_iters(iters))
        .run()
        .ok()?;
    result.state.get_best_param().map(|p| p.as_slice().to_vec())
}

/// The shared Levenberg–Marquardt ([`lsq::solve`]) from `x0`: the optimum,
/// the iterations, and whether `max_iters` stopped it.
pub(super) fn least_squares(
    lsq: &Lsq,
    x0: Vec<f64>,
    options: &FitOptions,
) -> Result<(Vec<f64>, u64, bool), FitError> {
    let mut problem = lsq.clone();
    let settings = lsq::Options {
        max_iters: options.max_iters,
        tolerance: options.tolerance,
        dof: (lsq.speed.len() - lsq.p()).max(1) as f64,
        lambda: 1e-3,
        max_rejected: MAX_REJECTED,
        cost_floor: lsq.cost_floor(),
        settled: None,
    };
    let start = lsq::Problem::evaluate(&mut problem, &x0);
    if !start.0.is_finite() {
        return Err(FitError::Solver {
            form: lsq.form,
            message: "non-finite cost at the starting point".to_string(),
        });
    }
    let solution = lsq::solve(&mut problem, x0, start, &settings)?;
    Ok((
        solution.x,
        solution.iterations,
        solution.stop == lsq::Stop::MaxIters,
    ))
}

/// Parameters, covariance, correlations and warnings at the optimum x.
pub(super) fn summarise(
    lsq: &Lsq,
    x: &[f64],
    iterations: u64,
    mut warnings: Vec<String>,
    speed_range: [f64; 2],
) -> BranchFit {
    let form = lsq.form;
    let names = form.fitted();
    let n = lsq.speed.len();
    let p = lsq.p();
    let dof = n - p;
    let theta = lsq.theta(x);
    let (jac, res) = lsq.jacobian(x);
    let rss = res.norm_squared();
    let sum_w: f64 = lsq.sqrt_w.iter().map(|s| s * s).sum();
    let rmse = lsq.force_scale * (rss / sum_w).sqrt();
    let s2 = rss / dof as f64;

    let info = lsq::Information::of_jacobian(&jac);
    let dtheta: Vec<f64> = (0..p).map(|j| lsq.coords[j].dtheta(x[j])).collect();
    let to_theta = info.to_theta(&dtheta);
    let block = lsq::Block {
        label: form.name(),
        names: &names,
        index: (0..p).collect(),
        theta: theta[..p].to_vec(),
        at_bound: (0..p).map(|j| lsq.coords[j].at_bound(x[j])).collect(),
    };
    let lsq::BlockUncertainty {
        stderr,
        covariance,
        null_space,
        equilibration,
        correlation,
        warnings: found,
    } = info.block(s2, &to_theta, &block, &lsq::DATA);
    warnings.extend(found);
    let mut params = BTreeMap::new();
    for j in 0..p {
        params.insert(names[j].to_string(), theta[j]);
    }
    for (name, &value) in form.fixed().iter().zip(&lsq.fixed) {
        params.insert(name.to_string(), value);
    }

    BranchFit {
        form,
        params,
        stderr,
        covariance,
        null_space,
        equilibration,
        correlation,
        rmse,
        n,
        dof,
        iterations,
        speed_range,
        warnings,
    }
}
