//! The scans of the starting branches: the static value and the kinetic
//! curve's shape on a grid, simulated in parallel.

use super::*;

/// What a scan varies in a starting branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Scan {
    /// The static value (`ts`, `tc`): z is the log of its factor.
    Static,
    /// The kinetic curve: z is the ratio `tmin/ts` or `td/ts` for the
    /// linear and Stribeck forms (so that a start on the wrong side of the
    /// static value, velocity strengthening, can cross it), the log of the
    /// factor on `gamma`, on `a1` and `a2`, or on `cv` for the others.
    Shape,
}

/// Whether the shape coordinate is the ratio of kinetic level to static
/// value (else the log of a factor).
pub(super) fn ratio_shape(form: Form) -> bool {
    !form.fitted_with(Role::Level).is_empty()
}

/// The fitted parameters a shape scan multiplies by its factor (when it
/// is not a ratio): the decaying terms' amplitudes, else the slopes.
pub(super) fn shape_factors(form: Form) -> Vec<usize> {
    let amplitudes = form.fitted_with(Role::Amplitude);
    if !amplitudes.is_empty() {
        return amplitudes;
    }
    let mut slopes = form.fitted_with(Role::Slope);
    slopes.extend(form.fitted_with(Role::PoleRate));
    slopes
}

/// The scan's grid of z: `s` is the option's factor.
pub(super) fn scan_grid(scan: Scan, form: Form, s: f64) -> Vec<f64> {
    let (lo, hi, points) = match scan {
        Scan::Static => (-s.ln(), s.ln(), SCAN_POINTS),
        Scan::Shape if ratio_shape(form) => (RATIO_RANGE[0], RATIO_RANGE[1], SHAPE_POINTS),
        Scan::Shape => (-s.ln(), s.ln(), SHAPE_POINTS),
    };
    (0..points)
        .map(|i| lo + (hi - lo) * i as f64 / (points - 1) as f64)
        .collect()
}

/// `b` moved to the scan's coordinate z (see [`Scan`]).
pub(super) fn rescaled(b: &Branch, scan: Scan, z: f64) -> Branch {
    let (mut p, fixed) = b.slices();
    let form = b.form();
    match scan {
        // The static value is every form's first parameter.
        Scan::Static => p[0] *= z.exp(),
        Scan::Shape if ratio_shape(form) => {
            for j in form.fitted_with(Role::Level) {
                p[j] = z * p[0];
            }
        }
        Scan::Shape => {
            for j in shape_factors(form) {
                p[j] *= z.exp();
            }
        }
    }
    Branch::from_slices(b.form(), &p, &fixed).expect("same form and lengths")
}

/// The scan's cost of each candidate for free branch `k` of `start`, on
/// the cycles `pick`, all simulations in parallel. A failing cycle counts
/// as the worst of the others rather than making the point unusable; a
/// candidate that is not a valid model costs +∞.
pub(super) fn scan_costs(
    solver: &mut Solver<'_, '_>,
    start: &[(Direction, Branch)],
    k: usize,
    candidates: &[Branch],
    pick: &[usize],
) -> Vec<f64> {
    let pb = solver.pb;
    let models: Vec<Option<Models>> = candidates
        .iter()
        .map(|b| {
            let mut trial = start.to_vec();
            trial[k].1 = *b;
            pb.model(&law_with(pb, &trial)).ok()
        })
        .collect();
    let fallback = models.iter().flatten().next().cloned();
    let Some(fallback) = fallback else {
        return vec![f64::INFINITY; candidates.len()];
    };
    let usable: Vec<Models> = models
        .iter()
        .map(|m| m.clone().unwrap_or_else(|| fallback.clone()))
        .collect();
    let tasks: Vec<_> = (0..candidates.len())
        .flat_map(|m| pick.iter().map(move |&c| (c, m)))
        .map(|(c, m)| (c, m, solver.w[c]))
        .collect();
    solver.evaluations += tasks.len() as u64;
    let results = pb.run(&usable, &tasks);
    results
        .chunks(pick.len())
        .zip(&models)
        .map(|(chunk, model)| {
            if model.is_none() {
                return f64::INFINITY;
            }
            let costs: Vec<f64> = chunk
                .iter()
                .map(|r| match r {
                    Ok(sim) => 0.5 * sim.residuals.iter().map(|v| v * v).sum::<f64>(),
                    Err(_) => f64::NAN,
                })
                .collect();
            if costs.iter().all(|c| !c.is_finite()) {
                return f64::INFINITY;
            }
            let worst = costs
                .iter()
                .copied()
                .filter(|c| c.is_finite())
                .fold(0.0, f64::max);
            costs
                .iter()
                .map(|&c| if c.is_finite() { c } else { worst })
                .sum()
        })
        .collect()
}

/// The scans of free branch `k` of `start` on the cycles `pick` (see the
/// module docs): the grid of static value × kinetic curve, then
/// golden-section refinement of each in turn on the best bracket. Returns
/// the branch and the names of the scans whose best grid point lies at an
/// end of its range.
pub(super) fn scan_start(
    solver: &mut Solver<'_, '_>,
    start: &[(Direction, Branch)],
    k: usize,
    pick: &[usize],
    options: &OutputErrorOptions,
) -> (Branch, Vec<&'static str>) {
    let base = start[k].1;
    let form = base.form();
    let zs = options
        .static_scan
        .map_or_else(|| vec![0.0], |s| scan_grid(Scan::Static, form, s));
    let zr: Vec<Option<f64>> = match options.shape_scan {
        Some(s) => scan_grid(Scan::Shape, form, s)
            .into_iter()
            .map(Some)
            .collect(),
        None => vec![None],
    };
    if zs.len() == 1 && zr.len() == 1 {
        return (base, Vec::new());
    }
    let at = |a: f64, r: Option<f64>| {
        let b = rescaled(&base, Scan::Static, a);
        match r {
            Some(r) => rescaled(&b, Scan::Shape, r),
            None => b,
        }
    };
    let mut candidates = Vec::with_capacity(zs.len() * zr.len());
    for &a in &zs {
        for &r in &zr {
            candidates.push(at(a, r));
        }
    }
    let costs = scan_costs(solver, start, k, &candidates, pick);
    let Some((ia, ir, best, edges)) = grid_best(&costs, zs.len(), zr.len()) else {
        return (base, Vec::new());
    };
    // Golden section of one coordinate around the best grid point.
    let mut a = zs[ia];
    let mut r = zr[ir];
    let mut cost = best;
    let step = |z: &[f64]| if z.len() > 1 { z[1] - z[0] } else { 0.0 };
    let (da, dr) = (step(&zs), {
        let v: Vec<f64> = zr.iter().flatten().copied().collect();
        step(&v)
    });
    let refine = |solver: &mut Solver<'_, '_>,
                  which: Scan,
                  a: &mut f64,
                  r: &mut Option<f64>,
                  cost: &mut f64| {
        let (centre, width) = match which {
            Scan::Static => (*a, da),
            Scan::Shape => (r.unwrap_or(0.0), dr),
        };
        if width == 0.0 {
            return;
        }
        let point = |z: f64| match which {
            Scan::Static => at(z, *r),
            Scan::Shape => at(*a, Some(z)),
        };
        let (z, fz) = golden_section(centre, width, |zs| {
            let points: Vec<Branch> = zs.iter().map(|&z| point(z)).collect();
            scan_costs(solver, start, k, &points, pick)
        });
        if fz < *cost {
            *cost = fz;
            match which {
                Scan::Static => *a = z,
                Scan::Shape => *r = Some(z),
            }
        }
    };
    refine(solver, Scan::Static, &mut a, &mut r, &mut cost);
    if r.is_some() {
        refine(solver, Scan::Shape, &mut a, &mut r, &mut cost);
        refine(solver, Scan::Static, &mut a, &mut r, &mut cost);
    }
    (at(a, r), edges)
}

/// Golden-section search over [centre − width, centre + width] in
/// [`SCAN_REFINE`] steps, `costs` evaluating a batch of points (the first
/// two together): the best point and its cost.
fn golden_section(
    centre: f64,
    width: f64,
    mut costs: impl FnMut(&[f64]) -> Vec<f64>,
) -> (f64, f64) {
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let (mut lo, mut hi) = (centre - width, centre + width);
    let mut x1 = hi - phi * (hi - lo);
    let mut x2 = lo + phi * (hi - lo);
    let f = costs(&[x1, x2]);
    let (mut f1, mut f2) = (f[0], f[1]);
    for _ in 0..SCAN_REFINE {
        if f1 <= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - phi * (hi - lo);
            f1 = costs(&[x1])[0];
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + phi * (hi - lo);
            f2 = costs(&[x2])[0];
        }
    }
    if f1 <= f2 {
        (x1, f1)
    } else {
        (x2, f2)
    }
}

/// The best point of the grid scan's `costs` (static values by `ns`
/// shapes, row-major): its indices, its cost, and which scans ended at the
/// edge of their range; `None` when no point simulates.
fn grid_best(
    costs: &[f64],
    ns: usize,
    nr: usize,
) -> Option<(usize, usize, f64, Vec<&'static str>)> {
    let best =
        costs.iter().enumerate().fold(
            (0, f64::INFINITY),
            |(bi, bc), (i, &c)| if c < bc { (i, c) } else { (bi, bc) },
        );
    if !best.1.is_finite() {
        return None;
    }
    let (ia, ir) = (best.0 / nr, best.0 % nr);
    let mut edges = Vec::new();
    if ns > 1 && (ia == 0 || ia == ns - 1) {
        edges.push("static value");
    }
    if nr > 1 && (ir == 0 || ir == nr - 1) {
        edges.push("kinetic curve");
    }
    Some((ia, ir, best.1, edges))
}
