//! The back-solved branches refined by output error through the
//! simulator, and the richer forms tried when the back-solve fell back.

use super::*;

/// The back-solved branches refined by output error over every recording
/// (restarts at every stick onset after a slip; the first stick of a
/// recording, which starts with it, is not a measured onset).
pub(super) fn refine_by_simulation(
    recordings: &[(States, RecordingSetup)],
    segments: &BTreeMap<String, SegmentSummary>,
    options: &IdentifyOptions,
    positive: Option<FittedBranch>,
    negative: Option<FittedBranch>,
    fit: &mut FitSummary,
) -> Result<(Option<FittedBranch>, Option<FittedBranch>), IdentifyError> {
    use output_error::{fit_output_error_many, Measurement, OeRecording};
    if options.quantity == Quantity::Coefficient {
        return Err(IdentifyError::OutputErrorCoefficient);
    }
    // How far the output-error scan looks for the static value from its
    // start.
    let reach = output_error::OutputErrorOptions::default()
        .static_scan
        .unwrap_or(1.0);
    let cycles: Vec<Vec<output_error::Cycle>> =
        recordings.iter().map(|(s, _)| cycles_of(s)).collect();
    let counted: Vec<Option<Vec<bool>>> = recordings.iter().map(|(s, _)| counted_of(s)).collect();
    let oe: Vec<OeRecording<'_>> = recordings
        .iter()
        .zip(&cycles)
        .zip(&counted)
        .map(|(((s, setup), cycles), counted)| OeRecording {
            rig: setup.rig,
            data: Measurement {
                dt_s: s.dt_s,
                x_m: &s.x_raw,
                y_m: s.y_raw.as_deref(),
                counted: counted.as_deref(),
            },
            cycles,
        })
        .collect();
    let spread = breakaways_spread(segments);
    let oe_options = output_error::OutputErrorOptions {
        static_per_cycle: spread,
        ..output_error::OutputErrorOptions::default()
    };
    let roles = [
        role(&positive, true, segments, reach)?,
        role(&negative, false, segments, reach)?,
    ];
    let result = fit_output_error_many(&oe, roles[0], roles[1], &oe_options)?;
    let largest = recordings
        .iter()
        .flat_map(|(s, _)| s.friction.iter())
        .fold(0.0_f64, |m, f| m.max(f.abs()));
    let requested = [options.positive, options.negative];
    let (mut result, notes) =
        richer_by_simulation(&oe, roles, requested, result, &oe_options, largest);
    result.warnings.extend(plateau_warnings(recordings));
    summarise_fit(fit, &result, spread);
    Ok((
        refined(
            result.positive.clone(),
            positive,
            &notes[0],
            &result.warnings,
        ),
        refined(
            result.negative.clone(),
            negative,
            &notes[1],
            &result.warnings,
        ),
    ))
}

/// The role of the back-solved branch `b` of one direction in the
/// output-error fit: free from its law, started where the static scan
/// (`reach` from the start) can find the measured breakaway force (the
/// mean over every recording's sticks), or mirrored when there is none.
fn role(
    b: &Option<FittedBranch>,
    positive: bool,
    segments: &BTreeMap<String, SegmentSummary>,
    reach: f64,
) -> Result<output_error::BranchRole, IdentifyError> {
    use output_error::BranchRole;
    Ok(match b {
        Some(b) => {
            let law = b
                .branch()
                .map_err(|e| IdentifyError::Start(e.to_string()))?;
            BranchRole::Free(
                match measured_breakaways(segments, positive).map(|s| s.mean) {
                    Some(measured) => reachable_start(law, measured, reach),
                    None => law,
                },
            )
        }
        None => BranchRole::Mirror,
    })
}

/// A recording's cycles between its stick onsets after a slip, each with
/// its breakaway: that of the first slip starting in it (the events are in
/// time order).
fn cycles_of(s: &States) -> Vec<output_error::Cycle> {
    let restarts: Vec<(usize, [f64; 4])> = s
        .segmentation
        .intervals
        .iter()
        .filter(|i| i.motion == Phase::Stick && i.start > 0)
        .map(|i| {
            let k = i.start;
            let y = s.y_raw.as_ref().map_or(0.0, |y| y[k]);
            let vy = s.vy.as_ref().map_or(0.0, |v| v[k]);
            (k, [s.x_raw[k], s.v[k], y, vy])
        })
        .collect();
    let mut cycles = output_error::Cycle::between(&restarts);
    let events = &s.segmentation.events;
    for c in &mut cycles {
        let first = events.partition_point(|e| e.start < c.start);
        c.breakaway_n = events
            .get(first)
            .filter(|e| e.start < c.end)
            .and_then(|e| e.breakaway);
    }
    cycles
}

/// The samples of a recording the cost counts; `None` for all of them.
///
/// The despiker's replaced samples are a window's median, not a
/// measurement (and in a slip of a handful of samples, where the median
/// lags, not even near one): left out of the cost. So are the spikes the
/// staircase found (a sample beyond both neighbours, on the displacement
/// less the belt's ramp), which a window's median misses where the sticks
/// ramp by more than the noise per sample.
fn counted_of(s: &States) -> Option<Vec<bool>> {
    let spikes = s.slips.as_ref().map_or(&[][..], |f| &f.spike_samples[..]);
    (!s.replaced.is_empty() || !spikes.is_empty()).then(|| {
        let mut counted = vec![true; s.x_raw.len()];
        for &k in s.replaced.iter().chain(spikes) {
            if let Some(c) = counted.get_mut(k) {
                *c = false;
            }
        }
        counted
    })
}

/// Whether the breakaway forces spread from stick to stick (beyond 2 % of
/// their mean): they are then not one static limit, and each cycle gets
/// its own.
fn breakaways_spread(segments: &BTreeMap<String, SegmentSummary>) -> bool {
    segments.values().any(|seg| {
        [&seg.statics_positive, &seg.statics_negative]
            .into_iter()
            .flatten()
            .any(|st| st.count > 2 && st.std > 0.02 * st.mean.abs())
    })
}

/// Output error puts every misfit on the friction law: a warning for each
/// recording whose plateaus do not move with the belt, which says the rig
/// or the gain is off.
fn plateau_warnings(recordings: &[(States, RecordingSetup)]) -> Vec<String> {
    let mut warnings = Vec::new();
    for (s, setup) in recordings {
        let off = s
            .slips
            .as_ref()
            .filter(|f| f.verdict == slips::Verdict::StickSlip)
            .and_then(|f| {
                chain::plateaus_off_belt(
                    f.stick_velocity_m_per_s,
                    f.stick_velocity_sd_m_per_s,
                    setup.rig.belt_speed_m_per_s,
                )
            });
        if let Some(ratio) = off {
            warnings.push(format!(
                "{}: the plateaus move at {ratio:.3} of the belt speed, but output error takes the rig and the displacement's gain as exact: a misfit is then the calibration's as much as the law's",
                setup.name
            ));
        }
    }
    warnings
}

/// The refined branch `b` of one direction as a model file's record, with
/// the fit's `warnings`, the selection of the back-solved branch it
/// `started` from and output error's `notes` on it.
fn refined(
    b: Option<BranchFit>,
    started: Option<FittedBranch>,
    notes: &[String],
    warnings: &[String],
) -> Option<FittedBranch> {
    b.map(|b| {
        let mut record = FittedBranch::of(&b);
        record.warnings.extend(warnings.iter().cloned());
        // Output error changes a form only by keeping a richer one the
        // back-solve fell back from (`richer_by_simulation`).
        let by_motion = started.as_ref().is_some_and(|s| s.form != b.form);
        record.selection = started.and_then(|s| s.selection);
        if let Some(selection) = record.selection.as_mut() {
            for note in notes {
                selection.reason = format!("{}; {note}", selection.reason);
            }
            // As the back-solve says a fallback (and now what output
            // error made of it).
            if selection.requested != "auto" {
                record
                    .warnings
                    .push(select::fallback_warning(selection, record.form, by_motion));
            }
        }
        record
    })
}

/// The output-error fit `result` in the fit's summary; with a static limit
/// per cycle (`spread`), the limits' spread by the direction each cycle
/// slipped (the sign of its limit).
fn summarise_fit(fit: &mut FitSummary, result: &output_error::OutputErrorFit, spread: bool) {
    fit.method = Some(Method::OutputError);
    fit.displacement_rmse_m = Some(result.displacement_rmse_m);
    fit.cycles = Some(result.cycles);
    fit.listed_cycles = result.listed_cycles.clone();
    if spread {
        let (into_positive, into_negative): (Vec<f64>, Vec<f64>) = result
            .cycle_reports
            .iter()
            .filter(|c| c.used)
            .filter_map(|c| c.static_limit_n)
            .partition(|&l| l > 0.0);
        fit.cycle_static_limits = Some(model_file::CycleStaticLimits {
            positive: statics::Spread::of(&into_positive),
            negative: statics::Spread::of(&into_negative),
        });
    }
}

/// The forms output error tries when the back-solve fell back from the
/// form asked for, `requested`, to `fitted`: those of the fallback chain
/// between them, richest first. Those that cannot start from a simpler
/// curve's two values ([`start_of`]: the double exponential, whose start
/// would need two decays the simpler curve does not show) are passed over
/// by the caller.
pub(super) fn forms_to_try(requested: Form, fitted: Form) -> Vec<Form> {
    let chain = |mut f: Form| {
        let mut all = vec![f];
        while let Some(next) = f.simpler() {
            all.push(next);
            f = next;
        }
        all
    };
    let all = chain(requested);
    match all.iter().position(|&f| f == fitted) {
        Some(at) => all[..at].to_vec(),
        None => Vec::new(),
    }
}

/// A start of `form` from the curve `b` over slip speeds up to `vmax`:
/// the same force at zero slip and `b`'s force at `vmax`
/// ([`FormDef::start_through`](crate::model::form::FormDef::start_through):
/// Stribeck's level at speed with its decay speed a third of `vmax`, or
/// the negative slope's force there).
pub(super) fn start_of(form: Form, b: &Branch, vmax: f64) -> Option<Branch> {
    let (t0, t1) = (b.eval(0.0).0, b.eval(vmax).0);
    let fitted = form.def().start_through(t0, t1, vmax)?;
    let start = Branch::from_slices(form, &fitted, &[]).ok()?;
    start.validate("start").ok().map(|_| start)
}

/// An output-error fit's branch of side `d` (0 positive, 1 negative).
pub(super) fn side(fit: &output_error::OutputErrorFit, d: usize) -> &Option<BranchFit> {
    if d == 0 {
        &fit.positive
    } else {
        &fit.negative
    }
}

pub(super) fn side_mut(fit: &mut output_error::OutputErrorFit, d: usize) -> &mut Option<BranchFit> {
    if d == 0 {
        &mut fit.positive
    } else {
        &mut fit.negative
    }
}

/// Where the back-solve fell back from the form asked for to a simpler one
/// (its parameters were not determined by the smeared slips), output
/// error tries the richer forms between them from the simpler fit, the
/// other branch held: the motion may determine what the filtered forces
/// did not. The first whose parameters the motion determines
/// ([`select::meaningless_or_loose`], with `largest` the largest measured
/// friction force) and that fits the motion at least as well is kept. The notes say
/// what was tried, per branch.
pub(super) fn richer_by_simulation(
    oe: &[output_error::OeRecording<'_>],
    roles: [output_error::BranchRole; 2],
    requested: [FormChoice; 2],
    mut result: output_error::OutputErrorFit,
    options: &output_error::OutputErrorOptions,
    largest: f64,
) -> (output_error::OutputErrorFit, [Vec<String>; 2]) {
    use output_error::BranchRole;
    let mut notes: [Vec<String>; 2] = [Vec::new(), Vec::new()];
    for d in 0..2 {
        let FormChoice::Form(asked) = requested[d] else {
            continue;
        };
        let Some(fitted) = side(&result, d).clone() else {
            continue;
        };
        let Ok(curve) = Branch::from_params(fitted.form, &fitted.params) else {
            continue;
        };
        for form in forms_to_try(asked, fitted.form) {
            let Some(start) = start_of(form, &curve, fitted.speed_range[1]) else {
                continue;
            };
            let mut trial_roles = roles;
            trial_roles[d] = BranchRole::Free(start);
            if let (BranchRole::Free(_), Some(o)) = (roles[1 - d], side(&result, 1 - d)) {
                if let Ok(b) = Branch::from_params(o.form, &o.params) {
                    trial_roles[1 - d] = BranchRole::Fixed(b);
                }
            }
            // No scans: the start is the simpler form's optimum, already
            // on the motion.
            let unscanned = output_error::OutputErrorOptions {
                static_scan: None,
                shape_scan: None,
                ..*options
            };
            let trial =
                output_error::fit_output_error_many(oe, trial_roles[0], trial_roles[1], &unscanned)
                    .map_err(|e| e.to_string())
                    .and_then(|t| {
                        match side(&t, d)
                            .as_ref()
                            .map(|b| select::meaningless_or_loose(b, largest))
                        {
                            None => Err("no fit".to_string()),
                            Some(Some(why)) => Err(why),
                            Some(None) if t.displacement_rmse_m > result.displacement_rmse_m => {
                                Err(format!(
                                    "it fits the motion worse: {:.3e} m rms against {:.3e} m",
                                    t.displacement_rmse_m, result.displacement_rmse_m
                                ))
                            }
                            Some(None) => Ok(t),
                        }
                    });
            match trial {
                Ok(mut t) => {
                    notes[d].push(format!(
                        "output error determines {form} from the motion (displacement {:.3e} m rms against {:.3e} m with {}): {form} kept",
                        t.displacement_rmse_m, result.displacement_rmse_m, fitted.form
                    ));
                    // The other branch was held at its fit: its record
                    // stays the first solve's.
                    *side_mut(&mut t, 1 - d) = side_mut(&mut result, 1 - d).take();
                    result = t;
                    break;
                }
                Err(why) => notes[d].push(format!(
                    "output error does not determine {form} either ({why}): {} kept",
                    fitted.form
                )),
            }
        }
    }
    (result, notes)
}
