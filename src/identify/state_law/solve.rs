//! The fit's problem: the law's parameters and the cycles' offsets, their
//! normal equations leg by leg, the starts and the summary.

use super::*;

/// The law's parameters' names in the order of the fit's vector (each
/// leg's offset of μ0 follows them).
fn names(states: usize) -> &'static [&'static str] {
    if states == 2 {
        &["mu0", "a", "b1", "dc1_m", "b2", "dc2_m"]
    } else {
        &["mu0", "a", "b1", "dc1_m"]
    }
}

/// The fit: the law's parameters (`coords`), then each leg's offset of
/// μ0 (`offset`): the contact's strength differs from cycle to cycle (a
/// real surface is not homogeneous), as output error's per-cycle static
/// limit does for the velocity-only laws. The state at each onset (`psi0`)
/// is the start's chained run's and is held: it moves a slip's timing
/// little (θ grows with the stick's age), while the offset shifts the
/// breakaway directly.
pub(super) struct Fit<'a> {
    pub(super) rig: SpringSlider,
    pub(super) measured: Measured<'a>,
    pub(super) legs: Vec<(usize, usize)>,
    pub(super) options: StateLawOptions,
    pub(super) coords: Vec<Coord>,
    pub(super) offset: Coord,
    pub(super) psi0: Vec<f64>,
    /// The measured range of the legs' samples (residuals are divided by
    /// it, so that the cost is ½·n·NRMSE²).
    pub(super) range: f64,
}

/// Central differences' step in the internal coordinates.
const STEP: f64 = 1e-5;

impl Fit<'_> {
    fn globals(&self) -> usize {
        self.coords.len()
    }

    fn law(&self, x: &[f64]) -> RateState {
        let th: Vec<f64> = self
            .coords
            .iter()
            .zip(x)
            .map(|(c, &u)| c.theta(u))
            .collect();
        let mut states = vec![StateParams {
            b: th[2],
            dc_m: th[3],
        }];
        if self.options.states == 2 {
            states.push(StateParams {
                b: th[4],
                dc_m: th[5],
            });
        }
        RateState {
            mu0: th[0],
            a: th[1],
            v0_m_per_s: self.rig.pulling_speed(),
            states,
            evolution: self.options.evolution,
            regularised: true,
        }
    }

    fn offsets_of(&self, x: &[f64]) -> Vec<f64> {
        x[self.globals()..]
            .iter()
            .map(|&u| self.offset.theta(u))
            .collect()
    }

    /// The law of a leg whose μ0 is offset by `offset`.
    fn leg_law(law: &RateState, offset: f64) -> RateState {
        RateState {
            mu0: law.mu0 + offset,
            ..law.clone()
        }
    }

    fn leg_run(&self, law: &RateState, j: usize, offset: f64) -> Result<LegRun, RsfSimError> {
        run_leg(
            &Self::leg_law(law, offset),
            &self.rig,
            &self.measured,
            &self.legs,
            j,
            [self.psi0[j]; MAX_STATES],
            self.options.rtol,
        )
    }

    fn run(&self, x: &[f64]) -> Result<Resync, RsfSimError> {
        use rayon::prelude::*;
        let law = self.law(x);
        law.validate()?;
        let offsets = self.offsets_of(x);
        let runs = (0..self.legs.len())
            .into_par_iter()
            .map(|j| self.leg_run(&law, j, offsets[j]))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(assemble(
            self.measured.x.len(),
            &self.legs,
            &runs,
            self.psi0.clone(),
        ))
    }

    /// Leg `j`'s residuals (its samples, then its overhang) with its μ0
    /// offset by `offset`.
    fn block(&self, law: &RateState, j: usize, offset: f64) -> Option<Vec<f64>> {
        let run = self.leg_run(law, j, offset).ok()?;
        let k0 = self.legs[j].0;
        let r: Vec<f64> = run
            .x
            .iter()
            .enumerate()
            .map(|(i, xs)| (xs - self.measured.observed[k0 + i]) / self.range)
            .collect();
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    /// The residuals, leg after leg.
    fn blocks(&self, x: &[f64]) -> Option<Vec<Vec<f64>>> {
        use rayon::prelude::*;
        let law = self.law(x);
        law.validate().ok()?;
        let offsets = self.offsets_of(x);
        (0..self.legs.len())
            .into_par_iter()
            .map(|j| self.block(&law, j, offsets[j]))
            .collect()
    }

    fn residuals(&self, x: &[f64]) -> Option<Vec<f64>> {
        Some(self.blocks(x)?.concat())
    }

    /// The normal equations at x from the residual blocks `base`: the
    /// law's columns by central differences of every leg, each leg's
    /// offset column from its own leg (one-sided where a side does not simulate,
    /// zero where neither does: the parameter is held this step).
    fn normal_equations(&self, x: &[f64], base: &[Vec<f64>]) -> lsq::Dense {
        use rayon::prelude::*;
        let g = self.globals();
        let legs = self.legs.len();
        let p = g + legs;
        let diff = |plus: Option<Vec<f64>>,
                    minus: Option<Vec<f64>>,
                    at: &[f64]|
         -> Option<Vec<f64>> {
            match (plus, minus) {
                (Some(a), Some(b)) => Some(
                    a.iter()
                        .zip(&b)
                        .map(|(u, v)| (u - v) / (2.0 * STEP))
                        .collect(),
                ),
                (Some(a), None) => Some(a.iter().zip(at).map(|(u, v)| (u - v) / STEP).collect()),
                (None, Some(b)) => Some(at.iter().zip(&b).map(|(u, v)| (u - v) / STEP).collect()),
                (None, None) => None,
            }
        };
        let flat = base.concat();
        // The law's columns over all the residuals.
        let global: Vec<Option<Vec<f64>>> = (0..g)
            .map(|c| {
                let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
                xp[c] += STEP;
                xm[c] -= STEP;
                diff(self.residuals(&xp), self.residuals(&xm), &flat)
            })
            .collect();
        // Each leg's own offset column.
        let law = self.law(x);
        let local: Vec<Option<Vec<f64>>> = (0..legs)
            .into_par_iter()
            .map(|j| {
                let u = x[g + j];
                let plus = self.block(&law, j, self.offset.theta(u + STEP));
                let minus = self.block(&law, j, self.offset.theta(u - STEP));
                diff(plus, minus, &base[j])
            })
            .collect();
        let mut h = DMatrix::zeros(p, p);
        let mut grad = DVector::zeros(p);
        let zero = vec![0.0; flat.len()];
        let gc: Vec<&[f64]> = global
            .iter()
            .map(|c| c.as_deref().unwrap_or(&zero))
            .collect();
        for a in 0..g {
            grad[a] = gc[a].iter().zip(&flat).map(|(u, r)| u * r).sum();
            for b in 0..=a {
                let v: f64 = gc[a].iter().zip(gc[b]).map(|(u, w)| u * w).sum();
                h[(a, b)] = v;
                h[(b, a)] = v;
            }
        }
        let mut offset = 0;
        for (j, block) in base.iter().enumerate() {
            let len = block.len();
            if let Some(col) = &local[j] {
                let q = g + j;
                h[(q, q)] = col.iter().map(|u| u * u).sum();
                grad[q] = col.iter().zip(block).map(|(u, r)| u * r).sum();
                for a in 0..g {
                    let v: f64 = gc[a][offset..offset + len]
                        .iter()
                        .zip(col)
                        .map(|(u, w)| u * w)
                        .sum();
                    h[(a, q)] = v;
                    h[(q, a)] = v;
                }
            }
            offset += len;
        }
        lsq::Dense { h, g: grad }
    }

    /// Leg `j`'s offset of μ0 that fits it best under `law`: a scan of
    /// ± one median drop in sixteenths (a larger offset holds the block
    /// longer), then golden-section search between the best's neighbours.
    /// Each leg's slip timed first, the law is fitted from there: from one
    /// μ0 for all the slips are mistimed, and the cost's slope points to
    /// laws that do not slip at all.
    fn best_offset(&self, law: &RateState, j: usize) -> f64 {
        let cost = |offset: f64| {
            self.block(law, j, offset)
                .map_or(f64::INFINITY, |r| r.iter().map(|v| v * v).sum::<f64>())
        };
        let unit = self.offset.scale;
        let grid: Vec<f64> = (-16..=16).map(|i| unit * f64::from(i) / 16.0).collect();
        let costs: Vec<f64> = grid.iter().map(|&p| cost(p)).collect();
        let best = (0..grid.len())
            .min_by(|&a, &b| costs[a].total_cmp(&costs[b]))
            .unwrap_or(16);
        if !costs[best].is_finite() {
            return 0.0;
        }
        let (lo, hi) = (
            grid[best.saturating_sub(1)],
            grid[(best + 1).min(grid.len() - 1)],
        );
        let mid = crate::condition::elliptic::minimise_bounded(cost, lo, hi, 1e-3 * (hi - lo));
        if cost(mid) <= costs[best] {
            mid
        } else {
            grid[best]
        }
    }

    /// The coordinate of parameter `j`: the law's, or a leg's offset.
    fn coord(&self, j: usize) -> &Coord {
        self.coords.get(j).unwrap_or(&self.offset)
    }

    /// The internal coordinate's dθ/dx of every parameter at x.
    fn dtheta(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .enumerate()
            .map(|(j, &u)| self.coord(j).dtheta(u))
            .collect()
    }
}

impl lsq::Problem for Fit<'_> {
    type Point = Vec<f64>;
    type Eval = Option<Vec<Vec<f64>>>;
    type Normal = lsq::Dense;
    type Error = ();

    fn evaluate(&mut self, x: &Vec<f64>) -> (f64, Option<Vec<Vec<f64>>>) {
        match self.blocks(x) {
            Some(b) => (
                0.5 * b.iter().flatten().map(|v| v * v).sum::<f64>(),
                Some(b),
            ),
            None => (f64::INFINITY, None),
        }
    }

    fn normal(&mut self, x: &Vec<f64>, at: &Option<Vec<Vec<f64>>>) -> Result<lsq::Dense, ()> {
        let base = at.as_ref().ok_or(())?;
        Ok(self.normal_equations(x, base))
    }

    fn apply(&self, x: &Vec<f64>, step: &DVector<f64>) -> Vec<f64> {
        x.iter()
            .zip(step.iter())
            .enumerate()
            .map(|(j, (u, d))| {
                let c = self.coord(j);
                (u + d).clamp(c.lo, c.hi)
            })
            .collect()
    }
}

/// The starts: on a grid of the law's scales (the direct effect a and the
/// weakening b − a as fractions of the median drop, Dc as fractions of its
/// slip distance), each run with the state chained from leg to leg and μ0
/// tuned by bisection so that the first legs' median stick time is the
/// measured one (a larger μ0 holds the block longer). A slip mistimed by a
/// fraction of the cycle costs more than no slip at all, so the cost alone
/// would prefer laws that never slip: among the starts whose median drop is
/// within 25 % of the measured one the cost ranks them, the others follow
/// by their drop. The `wanted` best that simulate are returned, each with
/// its chained run's ψ at every leg's onset and its full evaluation.
pub(super) fn starting_point(
    problem: &mut Fit<'_>,
    (mu0, drop, slip): (f64, f64, f64),
    wanted: usize,
) -> Result<Vec<Start>, StateLawError> {
    use lsq::Problem;
    use rayon::prelude::*;
    let mut candidates = Vec::new();
    // A start given (a law from velocity steps, say) instead of the grid.
    let given = problem.options.start;
    if let Some(start) = given {
        candidates.push(start[..2 + 2 * problem.options.states].to_vec());
    }
    let grid: &[f64] = if given.is_some() {
        &[]
    } else {
        &[0.03, 0.1, 0.3]
    };
    for &a in grid {
        for weakening in [0.03, 0.1, 0.3] {
            for dc in [1e-3, 1e-2, 0.1] {
                let mut theta = vec![mu0, a * drop, (a + weakening) * drop, dc * slip];
                if problem.options.states == 2 {
                    theta.push(0.3 * weakening * drop);
                    theta.push(10.0 * dc * slip);
                }
                candidates.push(theta);
            }
        }
    }
    let first = START_LEGS.min(problem.legs.len());
    let tuned: Vec<(f64, Vec<f64>)> = {
        let p: &Fit<'_> = problem;
        candidates
            .par_iter()
            .filter_map(|theta| tune_mu0(p, theta, drop, first))
            .collect()
    };
    // A given start whose μ0 the stick time does not tune is taken as it
    // is.
    let tuned = match (given, tuned.is_empty()) {
        (Some(_), true) => vec![(
            f64::INFINITY,
            problem
                .coords
                .iter()
                .zip(&candidates[0])
                .map(|(c, &v)| c.internal(v))
                .collect(),
        )],
        _ => tuned,
    };
    let mut first_error = None;
    let mut starts = Vec::new();
    let mut ranked = tuned;
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (_, globals) in ranked {
        let law = problem.law(&globals);
        let chained = resync_legs(
            &law,
            &problem.rig,
            &problem.measured,
            &problem.legs,
            problem.young_psi(&law),
            problem.options.rtol,
        );
        let run = match chained {
            Ok(run) => run,
            Err(e) => {
                first_error.get_or_insert(e);
                continue;
            }
        };
        let mut x = globals;
        problem.psi0.clone_from(&run.psi_onsets);
        let psi: Vec<f64> = {
            let p: &Fit<'_> = problem;
            (0..p.legs.len())
                .into_par_iter()
                .map(|j| p.best_offset(&law, j))
                .collect()
        };
        x.extend(psi.iter().map(|&p| problem.offset.internal(p)));
        let eval = problem.evaluate(&x);
        if eval.0.is_finite() {
            starts.push(Start {
                x,
                eval,
                psi0: problem.psi0.clone(),
            });
            if starts.len() == wanted {
                break;
            }
        }
    }
    if !starts.is_empty() {
        return Ok(starts);
    }
    Err(StateLawError::Start(first_error.unwrap_or_else(|| {
        RsfSimError::Protocol(
            "no start on the grid of a, b − a and Dc simulates stick–slip with the measured stick time"
                .to_string(),
        )
    })))
}

/// A cost and the residual blocks it was evaluated from.
type Evaluation = (f64, Option<Vec<Vec<f64>>>);

/// A start of the solve: the point (the law's internal coordinates, then
/// each leg's offset), its evaluation and each leg's ψ at its onset.
pub(super) struct Start {
    pub(super) x: Vec<f64>,
    pub(super) eval: Evaluation,
    pub(super) psi0: Vec<f64>,
}

/// The best-ranked starts that are solved a few iterations each
/// ([`SCOUT_ITERS`]) before the best of them is solved on: the ranking
/// by a chained run with one μ0 is rough, and the b–Dc and a–b valleys
/// hold local minima (on a twin the best-ranked start ended at a = 5
/// times the truth's, at 7000 more in χ² than the third's solve).
pub(super) const SCOUTED: usize = 3;

/// Iterations of each scouted start.
pub(super) const SCOUT_ITERS: u64 = 8;

/// Legs the starts are scored on.
const START_LEGS: usize = 8;

impl Fit<'_> {
    /// ψ at the first leg's start under `law`: a young contact, its state
    /// in balance with the slip rate at which the onset is declared (θ =
    /// Dc/w, w the stick threshold: the slip renewed it, and below w it
    /// lags the stopping block) and aged by the settle since the onset.
    fn young_psi(&self, law: &RateState) -> f64 {
        let m = &self.measured;
        let w = m.threshold_m_per_s.max(self.rig.pulling_speed());
        let dc = law.states[0].dc_m;
        let theta = dc / w + m.settle as f64 * m.dt_s;
        (law.v0_m_per_s * theta / dc).ln()
    }
}

/// The start `theta` (the law's parameters) with μ0 bisected, within two
/// median drops `drop`, to the measured median stick time over `fit`'s
/// first `legs` legs, the state chained: (its rank, the law's internal
/// coordinates), or `None` where no μ0 there simulates a slip.
fn tune_mu0(fit: &Fit<'_>, theta: &[f64], drop: f64, legs: usize) -> Option<(f64, Vec<f64>)> {
    let internal = |mu0: f64| -> Vec<f64> {
        let mut t = theta.to_vec();
        t[0] = mu0;
        fit.coords
            .iter()
            .zip(&t)
            .map(|(c, &v)| c.internal(v))
            .collect()
    };
    let run = |mu0: f64| -> Option<Resync> {
        let law = fit.law(&internal(mu0));
        law.validate().ok()?;
        resync_legs(
            &law,
            &fit.rig,
            &fit.measured,
            &fit.legs[..legs],
            fit.young_psi(&law),
            fit.options.rtol,
        )
        .ok()
    };
    let (mut lo, mut hi) = (theta[0] - 2.0 * drop, theta[0] + 2.0 * drop);
    let mut best: Option<(f64, f64, f64)> = None;
    for _ in 0..10 {
        let mid = 0.5 * (lo + hi);
        let Some(r) = run(mid) else {
            hi = mid;
            continue;
        };
        let (d, s) = medians(&fit.rig, &fit.measured, &r);
        let slips = d.simulated > 0.2 * d.measured;
        if slips {
            let score = (d.simulated / d.measured).ln().abs();
            let (_, cost) = rmse_nrmse(fit.measured.observed, &r.x, &r.scored);
            if best.is_none_or(|b| score < b.0) {
                best = Some((score, mid, cost));
            }
        }
        // Within 2 % of the measured stick time is as close as a start
        // needs.
        if slips && (s.simulated / s.measured - 1.0).abs() < 0.02 {
            break;
        }
        if s.simulated < s.measured {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let (score, mu0, cost) = best?;
    // Starts whose drop is within 25 % rank by their cost (an NRMSE below
    // 1), the others after them by their drop.
    let rank = if score < 0.25 {
        cost.min(0.999)
    } else {
        1.0 + score
    };
    Some((rank, internal(mu0)))
}

pub(super) fn summarise(fit: &Fit<'_>, solution: &lsq::Solution<Fit<'_>>, n: usize) -> StateLawFit {
    let x = &solution.x;
    let mut law = fit.law(x);
    let offsets = fit.offsets_of(x);
    let mean_offset = offsets.iter().sum::<f64>() / offsets.len().max(1) as f64;
    let cycle_offset_sd = (offsets
        .iter()
        .map(|o| (o - mean_offset).powi(2))
        .sum::<f64>()
        / (offsets.len().saturating_sub(1)).max(1) as f64)
        .sqrt();
    let names = names(fit.options.states);
    let p = names.len();
    let mut warnings = Vec::new();
    let total = x.len();
    let s2 = 2.0 * solution.cost / (n.saturating_sub(total)).max(1) as f64;
    let (stderr, correlation, kc_stderr) = match &solution.eval {
        Some(base) => {
            // The solver's last normal equations where they were built at
            // the optimum (it converged or stalled there), else anew.
            let normal = solution
                .normal
                .clone()
                .unwrap_or_else(|| fit.normal_equations(x, base));
            let info = lsq::Information::of_normal(&normal.h);
            let to_theta = info.to_theta(&fit.dtheta(x));
            let block = lsq::Block {
                label: "rate-and-state",
                names,
                index: (0..p).collect(),
                theta: (0..p).map(|j| fit.coords[j].theta(x[j])).collect(),
                at_bound: (0..p).map(|j| fit.coords[j].at_bound(x[j])).collect(),
            };
            let u = info.block(s2, &to_theta, &block, &lsq::MOTION);
            let correlation = u.correlation_by_pair();
            let kc_stderr = u.stderr_along(&super::critical_stiffness_gradient(&law, names));
            warnings.extend(u.warnings);
            (u.stderr, correlation, kc_stderr)
        }
        None => {
            warnings.push(
                "the residuals at the optimum could not be computed: no standard errors"
                    .to_string(),
            );
            (
                names
                    .iter()
                    .map(|n| (n.to_string(), f64::INFINITY))
                    .collect(),
                BTreeMap::new(),
                f64::NAN,
            )
        }
    };
    let stop = match solution.stop {
        lsq::Stop::Converged => "converged",
        lsq::Stop::Settled => "settled",
        lsq::Stop::Stalled => "stalled",
        lsq::Stop::MaxIters => "max_iters",
    };
    if stop != "converged" {
        warnings.push(format!(
            "the state law's solve stopped ({stop}) after {} iterations",
            solution.iterations
        ));
    }
    let run = fit.run(x).ok();
    let (rmse_m, nrmse_v) = run.as_ref().map_or((f64::NAN, f64::NAN), |r| {
        rmse_nrmse(fit.measured.observed, &r.x, &r.scored)
    });
    let (drop, stick_s) = run.as_ref().map_or(
        (
            Medians {
                measured: f64::NAN,
                simulated: f64::NAN,
            },
            Medians {
                measured: f64::NAN,
                simulated: f64::NAN,
            },
        ),
        |r| medians(&fit.rig, &fit.measured, r),
    );
    // μ0 and the cycles' mean offset are one level: report it in μ0, and
    // its error as that of the mean level (the offsets' spread over √L)
    // rather than along the degenerate direction.
    law.mu0 += mean_offset;
    let mut stderr = stderr;
    stderr.insert(
        "mu0".to_string(),
        cycle_offset_sd / (offsets.len().max(1) as f64).sqrt(),
    );
    warnings.retain(|w| !w.contains("`mu0`"));
    let nrmse_predicted = resync_legs(
        &law,
        &fit.rig,
        &fit.measured,
        &fit.legs,
        fit.psi0
            .first()
            .copied()
            .unwrap_or_else(|| fit.young_psi(&law)),
        fit.options.rtol,
    )
    .map_or(f64::NAN, |r| {
        rmse_nrmse(fit.measured.observed, &r.x, &r.scored).1
    });
    StateLawFit {
        run,
        nrmse_predicted,
        cycle_offset_sd,
        critical_stiffness_per_m: law.critical_stiffness_per_m(),
        critical_stiffness_stderr_per_m: kc_stderr,
        law,
        stderr,
        correlation,
        iterations: solution.iterations,
        converged: stop == "converged",
        stop: stop.to_string(),
        legs: fit.legs.len(),
        samples: n,
        rmse_m,
        nrmse: nrmse_v,
        stiffness_per_m: fit.rig.stiffness_n_per_m / fit.rig.normal_force_n,
        drop,
        stick_s,
        warnings,
    }
}
