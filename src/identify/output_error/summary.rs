//! Uncertainties, per-branch, per-recording and per-cycle reports at the
//! optimum.

use super::problem::*;
use super::solve::*;
use super::*;
use crate::identify::lsq;
use crate::util::first_few;

/// Uncertainties, per-branch results and reports at the optimum.
#[allow(clippy::too_many_arguments)]
pub(super) fn summarise(
    solver: &mut Solver<'_, '_>,
    base: &[SimResult],
    normal: &Normal,
    cost: f64,
    dof: f64,
    iterations: u64,
    mut warnings: Vec<String>,
    given: &[OeRecording<'_>],
) -> Result<OutputErrorFit, OutputErrorError> {
    let pb = solver.pb;
    let two_dof = pb.kind.has_angle_body();
    let law = pb.law(&solver.u);
    let tally = Tally::of(solver, base, given, &law);
    misfit_warnings(pb, solver, base, &tally.per_rec, &mut warnings);
    let listed_cycles = listed_cycles(tally.never, tally.unseen, &mut warnings);
    let static_spread = (tally.factors.len() >= 2).then(|| {
        let n = tally.factors.len() as f64;
        let mean = tally.factors.iter().sum::<f64>() / n;
        let var = tally
            .factors
            .iter()
            .map(|f| (f - mean).powi(2))
            .sum::<f64>()
            / (n - 1.0);
        [mean, var.sqrt()]
    });
    let uncertainty = Uncertainty::of(solver, normal, 2.0 * cost / dof);
    let mut fits: [Option<BranchFit>; 2] = [None, None];
    for f in &pb.free {
        let dir = if f.slip == Direction::Positive { 0 } else { 1 };
        let fit = uncertainty.branch(solver, f, &tally.by_dir[dir], iterations);
        warnings.extend(
            fit.warnings
                .iter()
                .map(|w| format!("{} branch: {w}", direction(f.slip))),
        );
        fits[dir] = Some(fit);
    }
    let [positive, negative] = fits;
    let samples = tally.samples;
    Ok(OutputErrorFit {
        positive,
        negative,
        law,
        displacement_rmse_m: (tally.sum_x / samples.max(1) as f64).sqrt(),
        angle_rmse_m: two_dof.then(|| (tally.sum_y / samples.max(1) as f64).sqrt()),
        x_noise_m: pb.recs[0].x_noise,
        y_noise_m: pb.recs[0].y_noise,
        cycles: solver.active.len(),
        samples,
        evaluations: solver.evaluations,
        iterations,
        static_factors: static_spread,
        recordings: tally.per_rec,
        cycle_reports: tally.cycle_reports,
        listed_cycles,
        warnings,
    })
}

/// Per direction: the squared x residual sum, samples, residual rows,
/// cycles and speed range of the cycles that slip that way.
#[derive(Clone, Copy)]
struct DirectionSums {
    sum_x: f64,
    samples: usize,
    rows: usize,
    cycles: usize,
    range: [f64; 2],
}

/// The per-cycle, per-recording and per-direction statistics of the
/// simulations at the optimum.
struct Tally {
    cycle_reports: Vec<CycleReport>,
    per_rec: Vec<RecordingFit>,
    /// Per recording: squared x and y residual sums (m²).
    rec_sums: Vec<(f64, f64)>,
    sum_x: f64,
    sum_y: f64,
    samples: usize,
    by_dir: [DirectionSums; 2],
    /// The cycles that never slip.
    never: Vec<String>,
    /// The fitted static factors of the cycles that slip.
    factors: Vec<f64>,
    /// The cycles whose static factor the motion does not determine.
    unseen: Vec<String>,
}

impl Tally {
    /// Every cycle's report and the recordings' outputs before any cycle
    /// is counted.
    fn empty(pb: &Problem<'_>, given: &[OeRecording<'_>]) -> Tally {
        let two_dof = pb.kind.has_angle_body();
        let cycle_reports = pb
            .cycles
            .iter()
            .map(|c| CycleReport {
                recording: c.rec,
                cycle: c.index,
                start: c.start,
                end: c.end,
                used: false,
                failure: Some("its simulation failed at the start".to_string()),
                slips_positive: false,
                slips_negative: false,
                rmse_m: f64::NAN,
                static_limit_n: None,
            })
            .collect();
        let per_rec = pb
            .recs
            .iter()
            .zip(given)
            .map(|(rec, g)| RecordingFit {
                belt_speed_m_per_s: rec.belt_speed,
                x_noise_m: rec.x_noise,
                y_noise_m: rec.y_noise,
                weight: rec.x_weight * rec.x_weight,
                displacement_rmse_m: f64::NAN,
                angle_rmse_m: None,
                cycles: 0,
                samples: 0,
                restart_states: g.cycles.iter().map(|c| c.state).collect(),
                simulated_x_m: vec![f64::NAN; rec.x.len()],
                simulated_y_m: two_dof.then(|| vec![f64::NAN; rec.x.len()]),
            })
            .collect();
        let none = DirectionSums {
            sum_x: 0.0,
            samples: 0,
            rows: 0,
            cycles: 0,
            range: [f64::INFINITY, 0.0],
        };
        Tally {
            cycle_reports,
            per_rec,
            rec_sums: vec![(0.0, 0.0); pb.recs.len()],
            sum_x: 0.0,
            sum_y: 0.0,
            samples: 0,
            by_dir: [none; 2],
            never: Vec::new(),
            factors: Vec::new(),
            unseen: Vec::new(),
        }
    }

    /// The statistics of the active cycles' simulations `base` under `law`.
    fn of(
        solver: &Solver<'_, '_>,
        base: &[SimResult],
        given: &[OeRecording<'_>],
        law: &Asymmetric,
    ) -> Tally {
        let pb = solver.pb;
        let two_dof = pb.kind.has_angle_body();
        let stride = if two_dof { 2 } else { 1 };
        let mut t = Tally::empty(pb, given);
        for (ci, &c) in solver.active.iter().enumerate() {
            let sim = base[ci].as_ref().expect("active cycles simulate");
            let cy = pb.cycles[c];
            let rec = &pb.recs[cy.rec];
            let out = &mut t.per_rec[cy.rec];
            out.simulated_x_m[cy.start..cy.end].copy_from_slice(&sim.x_m);
            if let Some(sy) = out.simulated_y_m.as_mut() {
                sy[cy.start..cy.end].copy_from_slice(&sim.y_m);
            }
            let (mut cx, mut cy_sum) = (0.0, 0.0);
            for r in sim.residuals.chunks(stride) {
                cx += (r[0] * pb.length / rec.x_weight).powi(2);
                if two_dof {
                    cy_sum += (r[1] * pb.length / rec.y_weight).powi(2);
                }
            }
            let m = sim.residuals.len() / stride;
            t.sum_x += cx;
            t.sum_y += cy_sum;
            t.samples += m;
            t.rec_sums[cy.rec].0 += cx;
            t.rec_sums[cy.rec].1 += cy_sum;
            out.cycles += 1;
            out.samples += m;
            let s = pb.restart(c, &solver.w[c]);
            out.restart_states[cy.index] = [
                s[0] * pb.length,
                s[1] * pb.speed,
                if two_dof { s[2] * pb.length } else { 0.0 },
                if two_dof { s[3] * pb.speed } else { 0.0 },
            ];
            let report = &mut t.cycle_reports[c];
            report.used = true;
            report.failure = None;
            report.slips_positive = sim.speeds[0].is_some();
            report.slips_negative = sim.speeds[1].is_some();
            report.rmse_m = if m > 0 {
                (cx / m as f64).sqrt()
            } else {
                f64::NAN
            };
            if sim.speeds.iter().all(|s| s.is_none()) {
                t.never.push(pb.cycle_name(c));
            }
            if pb.static_per_cycle {
                t.static_limit(solver, c, law);
            }
            for (dir, sp) in sim.speeds.iter().enumerate() {
                if let Some([lo, hi]) = sp {
                    let e = &mut t.by_dir[dir];
                    e.sum_x += cx;
                    e.samples += m;
                    e.rows += sim.residuals.len();
                    e.cycles += 1;
                    e.range[0] = e.range[0].min(*lo);
                    e.range[1] = e.range[1].max(*hi);
                }
            }
        }
        t.per_rec = per_rec_finished(t.per_rec, &t.rec_sums, two_dof);
        t
    }

    /// Cycle `c`'s static limit, in its report and among the factors (a
    /// static limit per cycle).
    fn static_limit(&mut self, solver: &Solver<'_, '_>, c: usize, law: &Asymmetric) {
        let pb = solver.pb;
        let rec = &pb.recs[pb.cycles[c].rec];
        let report = &mut self.cycle_reports[c];
        // The direction it broke away: the only one it slipped, or the
        // one its belt loads the spring (both: a reversal after).
        let negative = match (report.slips_positive, report.slips_negative) {
            (false, false) => None,
            (true, false) => Some(false),
            (false, true) => Some(true),
            (true, true) => Some(rec.vb < 0.0),
        };
        // A limit the motion does not see (below the kinetic curve's
        // start: the block breaks away at the kinetic level) is not
        // determined: its column of the Jacobian is zero, or round-off against the restart position's.
        let sens = &solver.nuisance_sensitivity[c];
        let reference = if pb.qr > 0 { sens[0] } else { 1.0 };
        let seen = sens[pb.qr] > 1e-6 * reference;
        if let Some(neg) = negative {
            let b = if neg { law.negative } else { law.positive };
            // Where its stick ended: at its limit, or, when that lies
            // below the curve's start, at the curve's force at zero
            // slip (leaving those out would bias the mean upwards).
            let limit = if seen {
                pb.cycle_limit_n(&solver.w[c], neg)
            } else {
                self.unseen.push(pb.cycle_name(c));
                Some(b.eval(0.0).0)
            };
            report.static_limit_n = limit;
            self.factors.extend(limit.map(|l| l / b.static_value()));
        }
    }
}

/// The recordings' outputs with their RMSEs from the residual sums.
fn per_rec_finished(
    mut per_rec: Vec<RecordingFit>,
    rec_sums: &[(f64, f64)],
    two_dof: bool,
) -> Vec<RecordingFit> {
    for (out, (sx, sy)) in per_rec.iter_mut().zip(rec_sums) {
        if out.samples > 0 {
            out.displacement_rmse_m = (sx / out.samples as f64).sqrt();
            out.angle_rmse_m = two_dof.then(|| (sy / out.samples as f64).sqrt());
        }
    }
    per_rec
}

/// The model file's lists of cycles that never slip and of cycles whose
/// static limit the motion cannot show, each with its warning.
fn listed_cycles(
    never: Vec<String>,
    unseen: Vec<String>,
    warnings: &mut Vec<String>,
) -> BTreeMap<String, Vec<String>> {
    let mut listed = BTreeMap::new();
    if !never.is_empty() {
        warnings.push(format!(
            "{} cycle(s) never slip in the simulation at the optimum: {}",
            never.len(),
            first_few(
                &never,
                &format!("the model file's `fit.listed_cycles.{NEVER_SLIP}`")
            )
        ));
        listed.insert(NEVER_SLIP.to_string(), never);
    }
    if !unseen.is_empty() {
        warnings.push(format!(
            "{} cycle(s) break away at the kinetic curve's start, above their static limit, which the motion then cannot show: {}",
            unseen.len(),
            first_few(
                &unseen,
                &format!("the model file's `fit.listed_cycles.{LIMIT_UNSEEN}`")
            )
        ));
        listed.insert(LIMIT_UNSEEN.to_string(), unseen);
    }
    listed
}

/// The information on the global parameters at the optimum, with the
/// nuisances profiled out (the Schur complement), and the noise variance.
struct Uncertainty {
    info: lsq::Information,
    to_theta: Vec<f64>,
    s2: f64,
}

impl Uncertainty {
    fn of(solver: &Solver<'_, '_>, normal: &Normal, s2: f64) -> Uncertainty {
        let info = lsq::Information::of_normal(&normal.schur());
        let dtheta: Vec<f64> = (0..solver.pb.p)
            .map(|j| solver.pb.coord(j).dtheta(solver.u[j]))
            .collect();
        let to_theta = info.to_theta(&dtheta);
        Uncertainty { info, to_theta, s2 }
    }

    /// The fit of free branch `f`, whose cycles' sums are `sums`.
    fn branch(
        &self,
        solver: &Solver<'_, '_>,
        f: &Free,
        sums: &DirectionSums,
        iterations: u64,
    ) -> BranchFit {
        let pb = solver.pb;
        let names = f.form.fitted();
        let k = names.len();
        let idx: Vec<usize> = (f.offset..f.offset + k).collect();
        // Report the faster decay as term 1 (0 < t1 < t2).
        let mut order: Vec<usize> = (0..k).collect();
        let theta: Vec<f64> = idx
            .iter()
            .map(|&j| pb.coord(j).theta(solver.u[j]))
            .collect();
        for &(a, b) in f.form.def().canonical_swaps(&theta) {
            order.swap(a, b);
        }
        let index: Vec<usize> = (0..k).map(|a| idx[order[a]]).collect();
        let mut params = BTreeMap::new();
        for (a, name) in names.iter().enumerate() {
            params.insert(name.to_string(), theta[order[a]]);
        }
        for (name, v) in f.form.fixed().iter().zip(&f.fixed) {
            params.insert(name.to_string(), *v);
        }
        let block = lsq::Block {
            label: f.form.name(),
            names: &names,
            theta: (0..k).map(|a| theta[order[a]]).collect(),
            at_bound: index
                .iter()
                .map(|&j| pb.coord(j).at_bound(solver.u[j]))
                .collect(),
            index,
        };
        let u = self
            .info
            .block(self.s2, &self.to_theta, &block, &lsq::MOTION);
        let p_b = k as f64 + (pb.q * sums.cycles) as f64;
        BranchFit {
            form: f.form,
            params,
            stderr: u.stderr,
            covariance: u.covariance,
            null_space: u.null_space,
            equilibration: u.equilibration,
            correlation: u.correlation,
            rmse: if sums.samples > 0 {
                (sums.sum_x / sums.samples as f64).sqrt()
            } else {
                f64::NAN
            },
            n: sums.samples,
            dof: (sums.rows as f64 - p_b).max(0.0) as usize,
            iterations,
            speed_range: if sums.range[0].is_finite() {
                sums.range
            } else {
                [0.0, 0.0]
            },
            warnings: u.warnings,
        }
    }
}

/// A recording is misfitted when its displacement RMSE exceeds its noise
/// level by this factor (the RMSE of a fit that explains the motion is
/// the noise, to 1/√(2n) on n samples, and the third-difference estimate
/// of the noise is good to about 5 % on a few thousand samples).
const MISFIT_RATIO: f64 = 1.2;

/// A residual beyond this many noise levels is an outlier (for Gaussian
/// noise one in 5e8 samples).
const OUTLIER_SIGMAS: f64 = 6.0;

/// Warnings when the optimum does not explain the motion: a recording
/// whose residuals are well above its noise (the model, the rig's
/// parameters or the restarts are wrong, or the static limit changes from
/// stick to stick: the parameters then describe no motion that was
/// measured), the cycles worst fitted, and residuals that are outliers
/// (impulsive noise the caller did not leave out of `counted`).
fn misfit_warnings(
    pb: &Problem<'_>,
    solver: &Solver<'_, '_>,
    base: &[SimResult],
    per_rec: &[RecordingFit],
    warnings: &mut Vec<String>,
) {
    let stride = if pb.kind.has_angle_body() { 2 } else { 1 };
    let named = |r: usize| {
        if pb.recs.len() > 1 {
            format!("recording {r}: ")
        } else {
            String::new()
        }
    };
    for (r, out) in per_rec.iter().enumerate() {
        let Some(sigma) = out.x_noise_m else { continue };
        let mut outliers = 0usize;
        let mut bad: Vec<(f64, String)> = Vec::new();
        for (ci, &c) in solver.active.iter().enumerate() {
            let cy = pb.cycles[c];
            if cy.rec != r {
                continue;
            }
            let sim = base[ci].as_ref().expect("active cycles simulate");
            let w = pb.recs[r].x_weight;
            let (mut sq, mut m) = (0.0, 0usize);
            for e in sim.residuals.chunks(stride) {
                let e = e[0] * pb.length / w;
                sq += e * e;
                m += 1;
                if e.abs() > OUTLIER_SIGMAS * sigma {
                    outliers += 1;
                }
            }
            let rmse = (sq / m.max(1) as f64).sqrt();
            if rmse > 2.0 * MISFIT_RATIO * sigma {
                // The cycle's index (recording:index with several).
                bad.push((
                    rmse,
                    if pb.recs.len() > 1 {
                        format!("{}:{}", cy.rec, cy.index)
                    } else {
                        cy.index.to_string()
                    },
                ));
            }
        }
        if out.displacement_rmse_m > MISFIT_RATIO * sigma {
            bad.sort_by(|a, b| b.0.total_cmp(&a.0));
            let worst: Vec<String> = bad
                .iter()
                .take(3)
                .map(|(e, name)| format!("{name} ({:.3} µm)", 1e6 * e))
                .collect();
            warnings.push(format!(
                "{}the simulated displacement misses the measured one by {:.3} µm rms, {:.1} times its noise ({:.3} µm): the law, rig or restarts do not explain it: the parameters are not sound; worst cycles: {}",
                named(r),
                1e6 * out.displacement_rmse_m,
                out.displacement_rmse_m / sigma,
                1e6 * sigma,
                if worst.is_empty() { "none stands out".to_string() } else { worst.join(", ") }
            ));
        }
        if outliers > 0 {
            warnings.push(format!(
                "{}{outliers} sample(s) miss the simulation by more than {OUTLIER_SIGMAS} noise levels ({:.3} µm): impulsive noise left in? A lower `conditioning.despike` threshold replaces more (`counted` in the library)",
                named(r),
                1e6 * OUTLIER_SIGMAS * sigma
            ));
        }
    }
}
