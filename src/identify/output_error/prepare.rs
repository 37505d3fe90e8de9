//! Validation of the inputs, the restart positions, the scans of the
//! starting branches and the internal coordinates: everything before the
//! first Levenberg–Marquardt step.

mod scan;
use super::problem::*;
use super::solve::*;
use super::*;
use crate::model::form::Role;
use scan::*;

/// What [`prepare_many`] hands the solver: the cycles taking part, the
/// start in internal coordinates, counters and warnings so far.
pub(super) struct Prepared {
    pub(super) active: Vec<usize>,
    pub(super) u: Vec<f64>,
    pub(super) w: Vec<[f64; NUISANCES]>,
    pub(super) evaluations: u64,
    pub(super) step: f64,
    pub(super) nuisance_sensitivity: Vec<[f64; NUISANCES]>,
    pub(super) warnings: Vec<String>,
    pub(super) dof: f64,
}

/// [`prepare_many`] for one recording.
#[cfg(test)]
pub(super) fn prepare<'a>(
    rig: &PhysicalRig,
    data: &Measurement<'a>,
    cycles: &'a [Cycle],
    roles: [BranchRole; 2],
    options: &OutputErrorOptions,
) -> Result<(Problem<'a>, Prepared), OutputErrorError> {
    let recording = OeRecording {
        rig: *rig,
        data: *data,
        cycles,
    };
    prepare_many(std::slice::from_ref(&recording), roles, options).map_err(single)
}

/// The error of a one-recording fit: without the recording's index.
pub(super) fn single(e: OutputErrorError) -> OutputErrorError {
    match e {
        OutputErrorError::InRecording { source, .. } => *source,
        e => e,
    }
}

/// The cycles the scans of the branch slipping `slip` use: at most
/// [`SCAN_CYCLES`] (at least one per recording), spread evenly over each
/// recording whose belt runs that way (its stick loads the spring that
/// way, so its slips are of that direction), shared out between those
/// recordings; over every recording when none does.
pub(super) fn scan_pick(pb: &Problem<'_>, slip: Direction) -> Vec<usize> {
    let mut recs: Vec<usize> = (0..pb.recs.len())
        .filter(|&r| pb.recs[r].vb * slip.sign() > 0.0)
        .collect();
    if recs.is_empty() {
        recs = (0..pb.recs.len()).collect();
    }
    let m = recs.len();
    let mut pick = Vec::new();
    for (j, &r) in recs.iter().enumerate() {
        let range = pb.recs[r].cycles.clone();
        let n = range.len();
        let want = (SCAN_CYCLES / m + usize::from(j < SCAN_CYCLES % m)).max(1);
        if n <= want {
            pick.extend(range);
        } else {
            pick.extend((0..want).map(|i| range.start + i * n / want));
        }
    }
    pick
}

/// Validates the inputs, estimates the restart positions, scans the
/// starting branches, drops the cycles that fail at the start and sets up
/// the internal coordinates.
pub(super) fn prepare_many<'a>(
    recordings: &[OeRecording<'a>],
    roles: [BranchRole; 2],
    options: &OutputErrorOptions,
) -> Result<(Problem<'a>, Prepared), OutputErrorError> {
    let (pb, mut warnings) = setup(recordings, roles, options)?;
    let n_cycles = pb.cycles.len();

    let w = starting_nuisances(&pb);
    let mut start = starting_branches(&pb);
    let mut solver = Solver {
        pb: &pb,
        active: (0..n_cycles).collect(),
        u: Vec::new(),
        w,
        evaluations: 0,
        step: options.fd_step.unwrap_or(options.rtol.cbrt()),
        sensitivity: Vec::new(),
        nuisance_sensitivity: vec![[1.0; NUISANCES]; n_cycles],
        fd_warnings: Vec::new(),
    };
    // With a static limit per cycle, the limits first (under the starting
    // law; the law's scans then see each cycle break away in time).
    if pb.static_per_cycle {
        let model = pb.model(&law_with(&pb, &start))?;
        scan_static_factors(&mut solver, &model);
    }
    for k in 0..start.len() {
        let pick = scan_pick(&pb, start[k].0);
        let (branch, edges) = scan_start(&mut solver, &start, k, &pick, options);
        start[k].1 = branch;
        for what in edges {
            warnings.push(format!(
                "the {} branch's {what} scan ended at the edge of its range: the start may be far off",
                direction(start[k].0)
            ));
        }
    }

    // The start's simulation: drop failing cycles; observed slip speeds.
    let start_law = law_with(&pb, &start);
    let model = pb.model(&start_law)?;
    if pb.static_per_cycle {
        scan_static_factors(&mut solver, &model);
    }
    let tasks: Vec<_> = (0..n_cycles).map(|c| (c, 0, solver.w[c])).collect();
    solver.evaluations += tasks.len() as u64;
    let first = pb.run(std::slice::from_ref(&model), &tasks);
    let failures = start_failures(&pb, &first, &mut warnings)?;
    solver.active = (0..n_cycles)
        .filter(|c| !failures.contains_key(c))
        .collect();
    let (free, u) = free_branches(&start, &first)?;
    let Solver {
        active,
        w,
        evaluations,
        step,
        nuisance_sensitivity,
        ..
    } = solver;
    let pb = Problem { free, ..pb };
    let residuals: usize = active
        .iter()
        .map(|&c| first[c].as_ref().map_or(0, |r| r.residuals.len()))
        .sum();
    let parameters = pb.p + pb.q * active.len();
    if residuals <= parameters {
        return Err(OutputErrorError::TooFewSamples {
            residuals,
            parameters,
        });
    }
    let dof = (residuals - parameters) as f64;
    Ok((
        pb,
        Prepared {
            active,
            u,
            w,
            evaluations,
            step,
            nuisance_sensitivity,
            warnings,
            dof,
        },
    ))
}
/// The law with the starting branches `start` in place of the free roles.
pub(super) fn law_with(pb: &Problem<'_>, start: &[(Direction, Branch)]) -> Asymmetric {
    let get = |i: usize| match pb.roles[i] {
        BranchRole::Fixed(b) => Some(b),
        BranchRole::Free(_) => {
            let slip = if i == 0 {
                Direction::Positive
            } else {
                Direction::Negative
            };
            start.iter().find(|(s, _)| *s == slip).map(|(_, b)| *b)
        }
        BranchRole::Mirror => None,
    };
    completed(get(0), get(1))
}

/// Relative difference above which two recordings' rig parameters differ.
pub(super) const RIG_TOLERANCE: f64 = 1e-9;

/// The first of `rig`'s parameters, the belt speed aside, that differs
/// from `first`'s: its name and both values.
pub(super) fn rig_difference(
    first: &PhysicalRig,
    rig: &PhysicalRig,
) -> Option<(&'static str, String, String)> {
    if rig.kind != first.kind {
        return Some((
            "kind",
            format!("{:?}", first.kind),
            format!("{:?}", rig.kind),
        ));
    }
    [
        ("block_mass_kg", first.block_mass_kg, rig.block_mass_kg),
        (
            "angle_inertia_kg_m2",
            first.angle_inertia_kg_m2,
            rig.angle_inertia_kg_m2,
        ),
        ("lever_arm_m", first.lever_arm_m, rig.lever_arm_m),
        ("k1_n_per_m", first.k1_n_per_m, rig.k1_n_per_m),
        ("k2_n_per_m", first.k2_n_per_m, rig.k2_n_per_m),
        ("k3_n_per_m", first.k3_n_per_m, rig.k3_n_per_m),
        ("c1_n_s_per_m", first.c1_n_s_per_m, rig.c1_n_s_per_m),
        ("c2_n_s_per_m", first.c2_n_s_per_m, rig.c2_n_s_per_m),
        ("normal_force_n", first.normal_force_n, rig.normal_force_n),
        ("mu0", first.mu0, rig.mu0),
    ]
    .into_iter()
    .find(|&(_, a, b)| {
        // NaN differs from everything (the comparison is false).
        let same = (a - b).abs() <= RIG_TOLERANCE * a.abs().max(b.abs());
        !same
    })
    .map(|(name, a, b)| (name, a.to_string(), b.to_string()))
}

/// Validates the options.
pub(super) fn check_options(options: &OutputErrorOptions) -> Result<(), OutputErrorError> {
    let option = |name, value: f64, ok: bool, expected| {
        if ok {
            Ok(())
        } else {
            Err(OutputErrorError::InvalidOption {
                name,
                value,
                expected,
            })
        }
    };
    option(
        "rtol",
        options.rtol,
        options.rtol.is_finite() && (1e-13..=1e-4).contains(&options.rtol),
        "a tolerance from 1e-13 to 1e-4",
    )?;
    option(
        "tolerance",
        options.tolerance,
        options.tolerance.is_finite() && options.tolerance >= 0.0,
        "a finite number ≥ 0",
    )?;
    if let Some(s) = options.static_scan {
        option(
            "static_scan",
            s,
            s.is_finite() && s > 1.0 && s <= STATIC_RANGE,
            "a factor above 1 and at most 10",
        )?;
    }
    if let Some(s) = options.shape_scan {
        option(
            "shape_scan",
            s,
            s.is_finite() && s > 1.0 && s <= 100.0,
            "a factor above 1 and at most 100",
        )?;
    }
    if let Some(h) = options.fd_step {
        option(
            "fd_step",
            h,
            h.is_finite() && h > 0.0 && h < 0.1,
            "a step in (0, 0.1)",
        )?;
    }
    if let Some(r) = options.y_sigma_ratio {
        option(
            "y_sigma_ratio",
            r,
            r.is_finite() && r > 0.0,
            "a positive finite number",
        )?;
    }
    Ok(())
}

/// Validates one recording's data and cycles (errors in its own indices).
pub(super) fn check_recording(recording: &OeRecording<'_>) -> Result<(), OutputErrorError> {
    let data = &recording.data;
    let cycles = recording.cycles;
    let n = data.x_m.len();
    if !(data.dt_s.is_finite() && data.dt_s > 0.0) {
        return Err(OutputErrorError::InvalidSpacing { dt_s: data.dt_s });
    }
    let two_dof = recording.rig.kind.has_angle_body();
    let y = if two_dof {
        Some(data.y_m.ok_or(OutputErrorError::MissingAngle)?)
    } else {
        None
    };
    if let Some(y) = y {
        if y.len() != n {
            return Err(OutputErrorError::LengthMismatch {
                what: "y",
                expected: n,
                found: y.len(),
            });
        }
    }
    if let Some(m) = data.counted {
        if m.len() != n {
            return Err(OutputErrorError::LengthMismatch {
                what: "counted",
                expected: n,
                found: m.len(),
            });
        }
    }
    if cycles.is_empty() {
        return Err(OutputErrorError::NoCycles);
    }
    let counted = |k: usize| data.counted.is_none_or(|m| m[k]);
    for (i, c) in cycles.iter().enumerate() {
        if !(c.start < c.end && c.end <= n && c.end - c.start >= 3) {
            return Err(OutputErrorError::InvalidCycle {
                cycle: i,
                start: c.start,
                end: c.end,
                samples: n,
            });
        }
        if i > 0 && c.start < cycles[i - 1].end {
            return Err(OutputErrorError::OverlappingCycles {
                cycle: i,
                start: c.start,
                previous: i - 1,
                previous_end: cycles[i - 1].end,
            });
        }
        if let Some(b) = c.breakaway_n.filter(|b| !(b.is_finite() && *b != 0.0)) {
            return Err(OutputErrorError::InvalidBreakaway {
                cycle: i,
                sample: c.start,
                value: b,
            });
        }
        let used = if two_dof { 4 } else { 1 };
        for (j, name) in ["x", "v", "y", "vy"].iter().enumerate().take(used) {
            if j != 1 && !c.state[j].is_finite() {
                return Err(OutputErrorError::InvalidRestart {
                    cycle: i,
                    sample: c.start,
                    component: name,
                    value: c.state[j],
                });
            }
        }
        for k in c.start..c.end {
            if !counted(k) {
                continue;
            }
            if !data.x_m[k].is_finite() {
                return Err(OutputErrorError::NonFinite {
                    what: "x",
                    index: k,
                    value: data.x_m[k],
                });
            }
            if let Some(y) = y {
                if !y[k].is_finite() {
                    return Err(OutputErrorError::NonFinite {
                        what: "y",
                        index: k,
                        value: y[k],
                    });
                }
            }
        }
    }
    Ok(())
}

/// Validates the branch roles; the number of global parameters.
pub(super) fn check_roles(roles: &[BranchRole; 2]) -> Result<usize, OutputErrorError> {
    let mut p = 0;
    for (i, role) in roles.iter().enumerate() {
        let name = if i == 0 { "positive" } else { "negative" };
        match role {
            BranchRole::Free(b) | BranchRole::Fixed(b) => {
                b.validate(name)
                    .map_err(|source| OutputErrorError::InvalidBranch {
                        direction: name,
                        source,
                    })?;
                if let BranchRole::Free(b) = role {
                    let ts = b.static_value();
                    let ok = if i == 0 { ts > 0.0 } else { ts < 0.0 };
                    if !ok {
                        return Err(OutputErrorError::StaticSign {
                            direction: name,
                            value: ts,
                            expected: if i == 0 { "positive" } else { "negative" },
                        });
                    }
                    p += b.form().fitted().len();
                }
            }
            BranchRole::Mirror => {}
        }
    }
    if roles.iter().all(|r| *r == BranchRole::Mirror) {
        return Err(OutputErrorError::MirrorOfMirror);
    }
    if p == 0 {
        return Err(OutputErrorError::NothingToFit);
    }
    Ok(p)
}

/// Validates the inputs and builds the problem (without the free
/// branches' coordinates, which need the observed speeds), with the
/// recordings' noise levels and weights; warnings about the weights.
pub(super) fn setup<'a>(
    recordings: &[OeRecording<'a>],
    roles: [BranchRole; 2],
    options: &OutputErrorOptions,
) -> Result<(Problem<'a>, Vec<String>), OutputErrorError> {
    let first = recordings.first().ok_or(OutputErrorError::NoRecordings)?;
    for (r, recording) in recordings.iter().enumerate().skip(1) {
        if let Some((field, expected, found)) = rig_difference(&first.rig, &recording.rig) {
            return Err(OutputErrorError::RigMismatch {
                recording: r,
                field,
                expected,
                found,
            });
        }
    }
    for (r, recording) in recordings.iter().enumerate() {
        check_recording(recording).map_err(|e| OutputErrorError::in_recording(r, e))?;
    }
    check_options(options)?;
    let p = check_roles(&roles)?;

    let kind = first.rig.kind;
    let two_dof = kind.has_angle_body();
    // The scales are the first rig's, and so are the nondimensional
    // parameters but for the belt speed (the rigs agree to 1e-9).
    let sc = first.rig.scales();
    let base = first.rig.params();
    let (length, speed) = (sc.length_m, sc.velocity_m_per_s);
    let mut cycles = Vec::new();
    let mut recs = Vec::with_capacity(recordings.len());
    for (r, recording) in recordings.iter().enumerate() {
        let vb = recording.rig.belt_speed_m_per_s / speed;
        let from = cycles.len();
        cycles.extend(recording.cycles.iter().enumerate().map(|(i, c)| CycleNd {
            rec: r,
            index: i,
            start: c.start,
            end: c.end,
            state: [
                c.state[0] / length,
                vb,
                if two_dof { c.state[2] / length } else { 0.0 },
                if two_dof { c.state[3] / speed } else { 0.0 },
            ],
            breakaway: c.breakaway_n.map(|b| b / sc.force_n),
        }));
        let data = &recording.data;
        let y = if two_dof { data.y_m } else { None };
        let own = &cycles[from..];
        recs.push(Rec {
            params: Params { vb, ..base },
            belt_speed: recording.rig.belt_speed_m_per_s,
            vb,
            dt_tau: sc.omega_rad_per_s * data.dt_s,
            x: data.x_m,
            y,
            counted: data.counted,
            x_noise: noise_level(data.x_m, data.counted, own),
            y_noise: y.and_then(|y| noise_level(y, data.counted, own)),
            x_weight: 1.0,
            y_weight: 1.0,
            cycles: from..cycles.len(),
        });
    }

    let warnings = weigh(&mut recs, options.y_sigma_ratio);

    let qr = match (options.fit_restarts, two_dof) {
        (false, _) => 0,
        (true, false) => 1,
        (true, true) => 3,
    };
    let q = qr + usize::from(options.static_per_cycle);
    let static_base = static_base(&cycles, &roles, sc.force_n);
    Ok((
        Problem {
            kind,
            length,
            speed,
            force: sc.force_n,
            recs,
            cycles,
            roles,
            free: Vec::new(),
            p,
            q,
            qr,
            static_per_cycle: options.static_per_cycle,
            static_base,
            rtol: options.rtol,
        },
        warnings,
    ))
}

/// The static limits the cycles' factors scale ([`Problem::static_base`],
/// nondimensional with the force scale `force_n`): per direction the mean
/// of the cycles' measured breakaways of that sign, else the starting
/// law's static value.
fn static_base(cycles: &[CycleNd], roles: &[BranchRole; 2], force_n: f64) -> [f64; 2] {
    let start = |i: usize| match roles[i] {
        BranchRole::Free(b) | BranchRole::Fixed(b) => Some(b),
        BranchRole::Mirror => None,
    };
    let law = completed(start(0), start(1));
    let mean = |negative: bool| {
        let got: Vec<f64> = cycles
            .iter()
            .filter_map(|c| c.breakaway)
            .filter(|b| (*b < 0.0) == negative)
            .collect();
        (!got.is_empty()).then(|| got.iter().sum::<f64>() / got.len() as f64)
    };
    [
        mean(true).unwrap_or(law.lower() / force_n),
        mean(false).unwrap_or(law.upper() / force_n),
    ]
}

/// The static factors of the cycles' scan: 1/1.3 … 1.3 in steps of 1 %.
const FACTOR_SCAN: (f64, usize) = (1.3, 53);

/// Each cycle's static factor scanned on its own under the starting law
/// `models` (the cycles are independent given the law): the grid of
/// [`FACTOR_SCAN`], then golden-section search on the best bracket, as
/// the scans of the law's static value (a factor 5 % off moves the
/// breakaway by a sixth of a stick, where a local method stalls).
fn scan_static_factors(solver: &mut Solver<'_, '_>, models: &Models) {
    let pb = solver.pb;
    let n_cycles = pb.cycles.len();
    let at = pb.qr;
    let cost = |r: &SimResult| match r {
        Ok(sim) => 0.5 * sim.residuals.iter().map(|v| v * v).sum::<f64>(),
        Err(_) => f64::INFINITY,
    };
    let (range, points) = FACTOR_SCAN;
    let grid: Vec<f64> = (0..points)
        .map(|i| range.ln() * (2.0 * i as f64 / (points - 1) as f64 - 1.0))
        .collect();
    let mut tasks = Vec::with_capacity(n_cycles * points);
    for c in 0..n_cycles {
        for &z in &grid {
            let mut w = solver.w[c];
            w[at] += z;
            tasks.push((c, 0, w));
        }
    }
    solver.evaluations += tasks.len() as u64;
    let models = std::slice::from_ref(models);
    let results = pb.run(models, &tasks);
    let step = grid[1] - grid[0];
    let mut brackets: Vec<(f64, f64, f64)> = Vec::with_capacity(n_cycles);
    for (c, chunk) in results.chunks(points).enumerate() {
        // Ties go to the factor nearest the start: below the kinetic
        // curve's start a static limit makes no difference to the motion
        // (the block breaks away when the force reaches the kinetic
        // level), and the cost is flat there.
        let costs: Vec<f64> = chunk.iter().map(cost).collect();
        let lowest = costs.iter().copied().fold(f64::INFINITY, f64::min);
        let best = (0..points)
            .filter(|&i| costs[i] <= lowest * (1.0 + 1e-9))
            .min_by(|&a, &b| grid[a].abs().total_cmp(&grid[b].abs()))
            .unwrap_or(points / 2);
        let best_cost = costs[best];
        let z = tasks[c * points + best].2[at];
        if best_cost.is_finite() {
            solver.w[c][at] = z;
        }
        brackets.push((z - step, z + step, best_cost));
    }
    // Golden section, every cycle's step in one parallel batch.
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let mut lo: Vec<f64> = brackets.iter().map(|b| b.0).collect();
    let mut hi: Vec<f64> = brackets.iter().map(|b| b.1).collect();
    let mut best: Vec<f64> = brackets.iter().map(|b| b.2).collect();
    for _ in 0..SCAN_REFINE {
        let mut tasks = Vec::with_capacity(2 * n_cycles);
        for c in 0..n_cycles {
            for z in [hi[c] - phi * (hi[c] - lo[c]), lo[c] + phi * (hi[c] - lo[c])] {
                let mut w = solver.w[c];
                w[at] = z;
                tasks.push((c, 0, w));
            }
        }
        solver.evaluations += tasks.len() as u64;
        let results = pb.run(models, &tasks);
        for c in 0..n_cycles {
            let (z1, z2) = (tasks[2 * c].2[at], tasks[2 * c + 1].2[at]);
            let (f1, f2) = (cost(&results[2 * c]), cost(&results[2 * c + 1]));
            if f1 <= f2 {
                hi[c] = z2;
            } else {
                lo[c] = z1;
            }
            let (z, f) = if f1 <= f2 { (z1, f1) } else { (z2, f2) };
            if f < best[c] {
                best[c] = f;
                solver.w[c][at] = z;
            }
        }
    }
}

/// Each cycle's nuisances at the start: the restart position from the
/// first quarter of the cycle (stick: x = x0 + vb·t), the median of the
/// offsets from that line, so that the noise of one sample averages away
/// and a spike the caller did not leave out cannot move it; and with a
/// static limit per cycle, its factor from the measured breakaway.
fn starting_nuisances(pb: &Problem<'_>) -> Vec<[f64; NUISANCES]> {
    let mut w = vec![[0.0; NUISANCES]; pb.cycles.len()];
    if pb.qr > 0 {
        for (c, cy) in pb.cycles.iter().enumerate() {
            let rec = &pb.recs[cy.rec];
            let quarter = ((cy.end - cy.start) / 4).max(1);
            let mut offsets: Vec<f64> = (cy.start..cy.start + quarter)
                .filter(|&k| pb.is_counted(cy.rec, k))
                .map(|k| {
                    let line = cy.state[0] + rec.vb * (k - cy.start) as f64 * rec.dt_tau;
                    rec.x[k] / pb.length - line
                })
                .collect();
            if !offsets.is_empty() {
                offsets.sort_by(f64::total_cmp);
                let m = offsets.len();
                w[c][0] = 0.5 * (offsets[(m - 1) / 2] + offsets[m / 2]);
            }
        }
    }
    if pb.static_per_cycle {
        for (c, cy) in pb.cycles.iter().enumerate() {
            let base = pb.static_base[usize::from(cy.breakaway.is_some_and(|b| b > 0.0))];
            if let Some(ratio) = cy.breakaway.map(|b| b / base).filter(|r| *r > 0.0) {
                w[c][pb.qr] = ratio.ln();
            }
        }
    }
    w
}

/// The free branches' starting values, with their slip directions.
fn starting_branches(pb: &Problem<'_>) -> Vec<(Direction, Branch)> {
    let mut start = Vec::new();
    for (i, role) in pb.roles.iter().enumerate() {
        if let BranchRole::Free(b) = role {
            start.push((
                if i == 0 {
                    Direction::Positive
                } else {
                    Direction::Negative
                },
                *b,
            ));
        }
    }
    start
}

/// The cycles whose simulation fails at the start, each with a warning
/// (they are left out); an error when every cycle fails.
fn start_failures(
    pb: &Problem<'_>,
    first: &[SimResult],
    warnings: &mut Vec<String>,
) -> Result<BTreeMap<usize, String>, OutputErrorError> {
    let n_cycles = pb.cycles.len();
    let mut failures: BTreeMap<usize, String> = BTreeMap::new();
    for (c, r) in first.iter().enumerate() {
        if let Err(e) = r {
            failures.insert(c, e.to_string());
        }
    }
    if failures.len() == n_cycles {
        let (&c, message) = failures.iter().next().expect("at least one cycle");
        let cy = pb.cycles[c];
        return Err(OutputErrorError::in_recording(
            cy.rec,
            OutputErrorError::AllCyclesFailed {
                cycle: cy.index,
                sample: cy.start,
                message: message.clone(),
            },
        ));
    }
    for (&c, message) in &failures {
        warnings.push(format!(
            "{} (samples {}..{}) left out: its simulation failed at the start: {message}",
            pb.cycle_name(c),
            pb.cycles[c].start,
            pb.cycles[c].end
        ));
    }
    if pb.recs.len() > 1 {
        for (r, rec) in pb.recs.iter().enumerate() {
            if rec.cycles.clone().all(|c| failures.contains_key(&c)) {
                warnings.push(format!(
                    "recording {r}: every cycle failed to simulate at the start: the recording takes no part in the fit"
                ));
            }
        }
    }
    Ok(failures)
}

/// The free branches' coordinates, scaled by the slip speeds the start's
/// simulations `first` show, and the starting point in them.
fn free_branches(
    start: &[(Direction, Branch)],
    first: &[SimResult],
) -> Result<(Vec<Free>, Vec<f64>), OutputErrorError> {
    let mut vmax = [0.0f64; 2];
    for r in first.iter().flatten() {
        for (d, s) in r.speeds.iter().enumerate() {
            if let Some([_, hi]) = s {
                vmax[d] = vmax[d].max(*hi);
            }
        }
    }
    // Coordinates from the observed speeds; the starting point.
    let mut free = Vec::new();
    let mut offset = 0;
    let mut u = Vec::new();
    for (slip, b) in start {
        let d = if *slip == Direction::Positive { 0 } else { 1 };
        if vmax[d] <= 0.0 {
            return Err(OutputErrorError::NeverSlips {
                direction: direction(*slip),
            });
        }
        let (fitted, fixed) = b.slices();
        let cs = coords(b.form(), fitted[0], vmax[d]);
        u.extend(cs.iter().zip(&fitted).map(|(c, &t)| c.internal(t)));
        let len = cs.len();
        free.push(Free {
            slip: *slip,
            form: b.form(),
            fixed,
            coords: cs,
            offset,
        });
        offset += len;
    }
    Ok((free, u))
}

/// The recordings' weights: each recording's residuals over its own noise
/// levels, in units of the first recording's σx (so one recording keeps
/// weight 1 on x, and σx/σy on y as the ratio of its own channels, or the
/// given `y_sigma_ratio`); a warning when a noise level is missing.
fn weigh(recs: &mut [Rec<'_>], y_sigma_ratio: Option<f64>) -> Vec<String> {
    let mut warnings = Vec::new();
    let reference = recs[0].x_noise;
    let missing: Vec<usize> = (0..recs.len())
        .filter(|&r| recs[r].x_noise.is_none())
        .collect();
    if recs.len() > 1 && !missing.is_empty() {
        warnings.push(format!(
            "no displacement noise level could be estimated for recording(s) {:?} (too few usable samples, or noise-free): the recordings are weighted equally",
            missing
        ));
    }
    let equal = recs.len() == 1 || !missing.is_empty();
    for rec in recs.iter_mut() {
        if !equal {
            if let (Some(s0), Some(sx)) = (reference, rec.x_noise) {
                rec.x_weight = s0 / sx;
            }
        }
        rec.y_weight = match (rec.y, y_sigma_ratio) {
            (None, _) => 1.0,
            (Some(_), Some(ratio)) => rec.x_weight / ratio,
            (Some(_), None) => match (rec.x_noise, rec.y_noise) {
                (Some(sx), Some(sy)) => rec.x_weight * sx / sy,
                _ => rec.x_weight,
            },
        };
    }
    warnings
}
