//! The report's figures, as data: the seed's Figs. 14–19 from a comparison
//! and a fitted model.

use super::plot::{Colour, Figure, Series, SeriesKind};
use crate::compare::Comparison;
use crate::identify::model_file::{FittedBranch, FrictionModel, ModelFileError};

/// The friction–velocity points of one recording: signed v_rel and the
/// friction force, per slip direction.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SignedCharacteristic {
    pub positive: (Vec<f64>, Vec<f64>),
    pub negative: (Vec<f64>, Vec<f64>),
}

/// At most `max` evenly spaced points of a scatter, so that plots stay
/// small; every point when there are fewer.
fn thin(x: &[f64], y: &[f64], max: usize) -> (Vec<f64>, Vec<f64>) {
    let step = x.len().div_ceil(max.max(1)).max(1);
    (
        x.iter().step_by(step).copied().collect(),
        y.iter().step_by(step).copied().collect(),
    )
}

fn line(label: &str, colour: Colour, x: Vec<f64>, y: Vec<f64>) -> Series {
    Series {
        label: label.to_string(),
        kind: SeriesKind::Line,
        colour,
        x,
        y,
    }
}

fn points(label: &str, colour: Colour, x: Vec<f64>, y: Vec<f64>) -> Series {
    Series {
        label: label.to_string(),
        kind: SeriesKind::Points,
        colour,
        x,
        y,
    }
}

fn figure(id: &str, title: &str, x_label: &str, y_label: &str, series: Vec<Series>) -> Figure {
    Figure {
        id: id.to_string(),
        title: title.to_string(),
        x_label: x_label.to_string(),
        y_label: y_label.to_string(),
        series,
        x_range: None,
        y_range: None,
    }
}

/// The samples shown in time histories: the first five measured periods
/// (at least 1 s, at most the whole window), so that single cycles are
/// readable; the metrics cover the whole window.
pub fn display_samples(c: &Comparison) -> usize {
    let n = c.t.len();
    if n < 2 {
        return n;
    }
    let dt = (c.t[n - 1] - c.t[0]) / (n - 1) as f64;
    let span = c
        .metrics
        .period_s
        .measured
        .map_or(1.0, |p| (5.0 * p).max(1.0));
    ((span / dt).round() as usize + 1).min(n)
}

/// Fig. 14: measured time histories of displacement, velocity and
/// acceleration (block; the angle body's leg displacement on two-dof rigs).
pub fn time_histories(c: &Comparison) -> Vec<Figure> {
    let k = display_samples(c);
    let t = c.t[..k].to_vec();
    let m = &c.measured;
    let mut figs = vec![
        figure(
            "fig14_displacement",
            "Block displacement (measured)",
            "t (s)",
            "x (m)",
            vec![line(
                "measured",
                Colour::Measured,
                t.clone(),
                m.x[..k].to_vec(),
            )],
        ),
        figure(
            "fig14_velocity",
            "Block velocity (measured)",
            "t (s)",
            "v (m/s)",
            vec![line(
                "measured",
                Colour::Measured,
                t.clone(),
                m.v[..k].to_vec(),
            )],
        ),
        figure(
            "fig14_acceleration",
            "Block acceleration (measured)",
            "t (s)",
            "a (m/s²)",
            vec![line(
                "measured",
                Colour::Measured,
                t.clone(),
                m.a[..k].to_vec(),
            )],
        ),
    ];
    if let Some(y) = &m.y {
        figs.push(figure(
            "fig14_angle_displacement",
            "Angle body, y = r·φ (measured)",
            "t (s)",
            "y (m)",
            vec![line("measured", Colour::Measured, t, y[..k].to_vec())],
        ));
    }
    // The measured stick phases shaded behind each history.
    let stick = &m.stick[..k.min(m.stick.len())];
    for f in &mut figs {
        let ys: Vec<f64> = f.series.iter().flat_map(|s| s.y.iter().copied()).collect();
        if let Some(shade) = stick_shading(&c.t[..k], stick, &[&ys]) {
            f.series.insert(0, shade);
        }
    }
    figs
}

/// Fig. 15: phase planes of the block and the angle body, measured points
/// with the simulated orbit over them.
pub fn phase_planes(c: &Comparison) -> Vec<Figure> {
    let (m, s) = (&c.measured, &c.simulated);
    let (mx, mv) = thin(&m.x, &m.v, 4000);
    let mut figs = vec![figure(
        "fig15_phase_block",
        "Phase plane of the block",
        "x (m)",
        "v (m/s)",
        vec![
            points("measured", Colour::Measured, mx, mv),
            line("simulated", Colour::Simulated, s.x.clone(), s.v.clone()),
        ],
    )];
    if let (Some(my), Some(mvy), Some(sy), Some(svy)) = (&m.y, &m.vy, &s.y, &s.vy) {
        let (my, mvy) = thin(my, mvy, 4000);
        figs.push(figure(
            "fig15_phase_angle",
            "Phase plane of the angle body",
            "y (m)",
            "dy/dt (m/s)",
            vec![
                points("measured", Colour::Measured, my, mvy),
                line("simulated", Colour::Simulated, sy.clone(), svy.clone()),
            ],
        ));
    }
    figs
}

/// A shaded span over the height of `values` wherever `stick` holds: the
/// measured stick phases behind a time history (NaN breaks the band
/// between them).
fn stick_shading(t: &[f64], stick: &[bool], values: &[&[f64]]) -> Option<Series> {
    let (lo, hi) = values
        .iter()
        .flat_map(|v| v.iter())
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    // lo < hi fails for an empty or flat (or NaN) history: no shading.
    if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) || !stick.iter().any(|&s| s) {
        return None;
    }
    let at = |want: f64| -> Vec<f64> {
        stick
            .iter()
            .map(|&s| if s { want } else { f64::NAN })
            .collect()
    };
    Some(Series {
        label: "stick (measured)".into(),
        kind: SeriesKind::Band {
            upper: at(hi)[..stick.len().min(t.len())].to_vec(),
        },
        colour: Colour::Band,
        x: t[..stick.len().min(t.len())].to_vec(),
        y: at(lo)[..stick.len().min(t.len())].to_vec(),
    })
}

/// Fig. 19: simulated over measured displacement and velocity, the
/// measured stick phases shaded.
pub fn overlays(c: &Comparison) -> Vec<Figure> {
    let k = display_samples(c);
    let t = c.t[..k].to_vec();
    let (m, s) = (&c.measured, &c.simulated);
    let pair = |id: &str, title: &str, y_label: &str, mv: &[f64], sv: &[f64]| {
        let mut series: Vec<Series> =
            stick_shading(&t, &m.stick[..k.min(m.stick.len())], &[&mv[..k], &sv[..k]])
                .into_iter()
                .collect();
        series.push(line(
            "measured",
            Colour::Measured,
            t.clone(),
            mv[..k].to_vec(),
        ));
        series.push(line(
            "simulated",
            Colour::Simulated,
            t.clone(),
            sv[..k].to_vec(),
        ));
        figure(id, title, "t (s)", y_label, series)
    };
    let mut figs = vec![
        pair(
            "fig19_displacement",
            "Displacement: simulated over measured",
            "x (m)",
            &m.x,
            &s.x,
        ),
        pair(
            "fig19_velocity",
            "Velocity: simulated over measured",
            "v (m/s)",
            &m.v,
            &s.v,
        ),
    ];
    // The resynchronised run over the window's last displayed span, where
    // a free run of a motion sensitive to its initial state has drifted.
    let n = c.t.len();
    let from = n - k;
    let tail = c.t[from..].to_vec();
    figs.push(figure(
        "fig19_resync_displacement",
        "Displacement at the window's end: restarted at each stick onset",
        "t (s)",
        "x (m)",
        vec![
            line(
                "measured",
                Colour::Measured,
                tail.clone(),
                m.x[from..].to_vec(),
            ),
            line(
                "free run",
                Colour::Other(0),
                tail.clone(),
                s.x[from..].to_vec(),
            ),
            line(
                "resynchronised",
                Colour::Simulated,
                tail,
                c.resync.x[from..].to_vec(),
            ),
        ],
    ));
    if let (Some(my), Some(sy)) = (&m.y, &s.y) {
        figs.push(pair(
            "fig19_angle_displacement",
            "Angle body y: simulated over measured",
            "y (m)",
            my,
            sy,
        ));
    }
    figs
}

/// A confidence band: lower and upper edges.
pub use crate::identify::model_file::Band;

/// The fitted branch's curve and its 95 % confidence band (1.96 standard
/// errors by the delta method, from the model file's standard errors and
/// correlations) at the slip speeds `speeds`. The band is `None` when a
/// parameter has no standard error (not identifiable).
///
/// # Errors
/// A missing parameter or one outside the form's domain.
pub fn branch_curve(
    branch: &FittedBranch,
    speeds: &[f64],
) -> Result<(Vec<f64>, Option<Band>), ModelFileError> {
    branch.curve_with_band(speeds)
}

fn speeds_over(range: [f64; 2], count: usize) -> Vec<f64> {
    (0..count)
        .map(|k| range[0] + (range[1] - range[0]) * k as f64 / (count - 1) as f64)
        .collect()
}

/// Figs. 16–18: the measured friction–velocity points of both slip
/// directions with both fitted branches (Fig. 16), and each branch alone
/// with its 95 % confidence band (Figs. 17, 18). The horizontal axis is
/// the signed relative velocity v_rel = belt − block.
///
/// # Errors
/// A branch whose form or parameters cannot be evaluated.
pub fn characteristics(
    model: &FrictionModel,
    points_of: &SignedCharacteristic,
) -> Result<Vec<Figure>, ModelFileError> {
    let unit = model.quantity.unit_label();
    let mut all = Vec::new();
    let mut single = Vec::new();
    // Fig. 16 tells the branches apart by colour: blue points and green fit
    // for T+, orange points and reddish-purple fit for T−.
    for (name, sign, pts, record, fig_id, title, colours) in [
        (
            "positive",
            1.0,
            &points_of.positive,
            &model.positive,
            "fig17_branch_positive",
            "T+ (v_rel > 0): fitted branch and 95 % band",
            (Colour::Measured, Colour::Fit),
        ),
        (
            "negative",
            -1.0,
            &points_of.negative,
            &model.negative,
            "fig18_branch_negative",
            "T− (v_rel < 0): fitted branch and 95 % band",
            (Colour::Other(0), Colour::Other(1)),
        ),
    ] {
        let (px, py) = thin(&pts.0, &pts.1, 3000);
        let label = format!("measured {name}");
        if !px.is_empty() {
            all.push(points(&label, colours.0, px.clone(), py.clone()));
        }
        let Some(record) = record else {
            continue;
        };
        let speeds = speeds_over(record.speed_range, 200);
        let (values, band) = branch_curve(record, &speeds)?;
        let signed: Vec<f64> = speeds.iter().map(|v| sign * v).collect();
        let undetermined = record.undetermined();
        let fit_label = if undetermined.is_empty() {
            format!("fit {} ({})", name, record.form)
        } else {
            format!("fit {} ({}), undetermined", name, record.form)
        };
        // An undetermined fit is said so in its figure's title, with the
        // parameters at fault, and drawn without a band.
        let title = if undetermined.is_empty() {
            title.to_string()
        } else {
            let which: Vec<String> = undetermined
                .iter()
                .map(|(n, r)| match r {
                    Some(r) if r.is_finite() => format!("{n} ± {:.0} %", 100.0 * r),
                    _ => format!("{n} without an error"),
                })
                .collect();
            format!(
                "{}: undetermined ({}), no band drawn",
                title.split(':').next().unwrap_or(title),
                which.join(", ")
            )
        };
        all.push(line(&fit_label, colours.1, signed.clone(), values.clone()));
        let mut series = Vec::new();
        if let Some((lo, hi)) = band {
            series.push(Series {
                label: "95 % band".into(),
                kind: SeriesKind::Band { upper: hi },
                colour: Colour::Band,
                x: signed.clone(),
                y: lo,
            });
        }
        if !px.is_empty() {
            series.push(points("measured", Colour::Measured, px, py));
        }
        series.push(line(&fit_label, Colour::Fit, signed, values));
        single.push(figure(fig_id, &title, "v_rel (m/s)", unit, series));
    }
    let mut figs = vec![figure(
        "fig16_characteristic",
        "Friction characteristic: measured points and fitted branches",
        "v_rel (m/s)",
        unit,
        all,
    )];
    figs.extend(single);
    Ok(figs)
}

/// The residuals of the fit, measured minus fitted friction at every
/// fitted slip sample, against time and against the signed relative
/// velocity, one colour per branch (as Fig. 16).
///
/// # Errors
/// A branch whose form or parameters cannot be evaluated.
pub fn residuals(
    model: &FrictionModel,
    states: &crate::identify::chain::States,
    guard: usize,
) -> Result<Vec<Figure>, ModelFileError> {
    use crate::identify::chain::branch_points;
    use crate::simulate::Phase;
    let unit = model.quantity.unit_label();
    let mut in_time = Vec::new();
    let mut in_speed = Vec::new();
    for (name, sign, phase, record, colour) in [
        (
            "T+",
            1.0,
            Phase::SlipPositive,
            &model.positive,
            Colour::Measured,
        ),
        (
            "T−",
            -1.0,
            Phase::SlipNegative,
            &model.negative,
            Colour::Other(0),
        ),
    ] {
        let Some(branch) = record else {
            continue;
        };
        let p = branch_points(states, phase, guard, model.quantity);
        if p.is_empty() {
            continue;
        }
        let residual = p
            .speed
            .iter()
            .zip(&p.force)
            .map(|(&v, &f)| Ok(f - branch.eval(v)?))
            .collect::<Result<Vec<f64>, ModelFileError>>()?;
        let signed: Vec<f64> = p.speed.iter().map(|v| sign * v).collect();
        let (tx, ty) = thin(&p.time, &residual, 3000);
        let (sx, sy) = thin(&signed, &residual, 3000);
        let label = format!("{name} ({})", branch.form);
        in_time.push(points(&label, colour, tx, ty));
        in_speed.push(points(&label, colour, sx, sy));
    }
    if in_time.is_empty() {
        return Ok(Vec::new());
    }
    Ok(vec![
        figure(
            "residual_time",
            "Residual of the fit against time: measured − fitted friction",
            "t (s)",
            unit,
            in_time,
        ),
        figure(
            "residual_speed",
            "Residual of the fit against speed: measured − fitted friction",
            "v_rel (m/s)",
            unit,
            in_speed,
        ),
    ])
}

/// The friction map: every steady point (the friction at a sliding speed)
/// with its standard error as a bar, and each fitted branch's curve over
/// its points' speeds, |friction| against log₁₀ |v| (both directions on one
/// plot). `None` when the model holds no steady point.
///
/// # Errors
/// A branch whose form or parameters cannot be evaluated.
pub fn friction_map(model: &FrictionModel) -> Result<Option<Figure>, ModelFileError> {
    let points = &model.fit.steady_points;
    if points.is_empty() {
        return Ok(None);
    }
    let unit = match model.quantity {
        crate::identify::Quantity::Force => "|F| (N)",
        crate::identify::Quantity::Coefficient => "|F/N|",
    };
    let mut fig = Figure::new(
        "friction_map",
        "Friction map: steady points (bars: one standard error) and the fitted branches",
        "log10 |v_rel| (m/s)",
        unit,
    );
    for (k, (name, positive)) in [("positive", true), ("negative", false)]
        .into_iter()
        .enumerate()
    {
        let mine: Vec<_> = points
            .iter()
            .filter(|p| (p.speed_m_per_s > 0.0) == positive)
            .collect();
        if mine.is_empty() {
            continue;
        }
        let colour = if positive {
            Colour::Measured
        } else {
            Colour::Other(k)
        };
        let x: Vec<f64> = mine.iter().map(|p| p.speed_m_per_s.abs().log10()).collect();
        let y: Vec<f64> = mine.iter().map(|p| p.friction.abs()).collect();
        let (mut bx, mut by) = (Vec::new(), Vec::new());
        for (p, &xi) in mine.iter().zip(&x) {
            if let Some(se) = p.stderr {
                let f = p.friction.abs();
                bx.extend([xi, xi, f64::NAN]);
                by.extend([f - se, f + se, f64::NAN]);
            }
        }
        fig = fig.points(
            format!(
                "steady points, v_rel {}",
                if positive { "> 0" } else { "< 0" }
            ),
            colour,
            x.clone(),
            y,
        );
        if !bx.is_empty() {
            fig = fig.line("", colour, bx, by);
        }
        let branch = if positive {
            &model.positive
        } else {
            &model.negative
        };
        if let Some(b) = branch {
            let lo = x.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let grid: Vec<f64> = (0..=100)
                .map(|i| lo + (hi - lo) * i as f64 / 100.0)
                .collect();
            let speeds: Vec<f64> = grid.iter().map(|l| 10f64.powf(*l)).collect();
            let (curve, _) = b.curve_with_band(&speeds)?;
            fig = fig.line(
                format!("{name} branch ({})", b.form),
                Colour::Fit,
                grid,
                curve.iter().map(|f| f.abs()).collect::<Vec<_>>(),
            );
        }
    }
    Ok(Some(fig))
}
