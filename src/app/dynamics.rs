//! `frictionlab poincare`, `bifurcation`, `lyapunov` and `map`.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::SimulateSpec;
use crate::analysis::bifurcation::{self, Mode, Row, Sweep};
use crate::analysis::map::Quantity;
use crate::analysis::poincare::{PoincareRecorder, Section};
use crate::analysis::Coordinate;
use crate::error::{Error, Result};
use crate::report::plot::{self, Colour, Figure, Series, SeriesKind};
use crate::simulate::{Settings, Simulator};
use crate::table::{Column, Format, Table};

fn initial_state(spec: &SimulateSpec, dim: usize) -> Result<[f64; 4]> {
    let x0 = spec.x0.clone().unwrap_or_else(|| vec![0.0; dim]);
    if x0.len() != dim || !x0.iter().all(|v| v.is_finite()) {
        return Err(Error::setting(
            "x0",
            format!("{x0:?}"),
            format!("{dim} finite numbers"),
        ));
    }
    let mut s = [0.0; 4];
    s[..dim].copy_from_slice(&x0);
    Ok(s)
}

fn tolerances(spec: &SimulateSpec) -> Result<(f64, f64)> {
    let d = Settings::default();
    let (rtol, atol) = (spec.rtol.unwrap_or(d.rtol), spec.atol.unwrap_or(d.atol));
    for (name, v) in [("rtol", rtol), ("atol", atol)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::setting(name, v, "a positive tolerance"));
        }
    }
    Ok((rtol, atol))
}

fn window(transient: f64, t_end: f64) -> Result<()> {
    if !(transient.is_finite() && t_end.is_finite() && 0.0 <= transient && transient < t_end) {
        return Err(crate::analysis::AnalysisError::Window { transient, t_end }.into());
    }
    Ok(())
}

fn write_svg(path: &Path, fig: &Figure) -> Result<()> {
    let svg = plot::svg(fig, (900, 600)).map_err(|source| crate::report::ReportError::Plot {
        figure: fig.id.clone(),
        source,
    })?;
    super::write_bytes(path, svg.as_bytes())
}

/// What `poincare` found.
#[derive(Debug, Clone, Serialize)]
pub struct PoincareReport {
    pub section: Section,
    pub points: usize,
    pub failed_landings: usize,
    /// Largest |g| at a landed point.
    pub max_residual: f64,
    pub t_start: f64,
    pub t_end: f64,
    pub output: Option<PathBuf>,
    pub plot: Option<PathBuf>,
}

/// The section's crossings from `t_start` to `t_end`, in memory: the
/// report (without files) and the points table `t,x1,x2[,y1,y2],phase`.
///
/// # Errors
/// [`Error`] for bad settings or a failed simulation.
pub fn poincare_points(
    spec: &SimulateSpec,
    section: Section,
    (t_start, t_end): (f64, f64),
) -> Result<(PoincareReport, Table)> {
    if !(t_start.is_finite() && t_end.is_finite() && 0.0 <= t_start && t_start < t_end) {
        return Err(Error::setting(
            "t_start",
            format!("{t_start} (t_end {t_end})"),
            "0 ≤ t_start < t_end",
        ));
    }
    let model = spec.model()?;
    let dim = model.dim();
    let x0 = initial_state(spec, dim)?;
    let (rtol, atol) = tolerances(spec)?;
    let settings = Settings {
        rtol,
        atol,
        t_end,
        ..Settings::default()
    };
    let mut rec = PoincareRecorder::new(&model, section, t_start, rtol, atol);
    let mut sim = Simulator::new(model, &x0[..dim], 0.0, settings)?;
    sim.run(&mut rec)?;
    let col = |i: usize| Column::F64(rec.points.iter().map(|p| p.state[i]).collect());
    let mut table = Table::new().with("t", Column::F64(rec.points.iter().map(|p| p.t).collect()));
    for c in Coordinate::ALL.iter().take(dim) {
        table = table.with(c.name(), col(c.index()));
    }
    table = table.with(
        "phase",
        Column::Str(rec.points.iter().map(|p| p.phase.as_str()).collect()),
    );
    let report = PoincareReport {
        section,
        points: rec.points.len(),
        failed_landings: rec.failed,
        max_residual: rec.points.iter().map(|p| p.residual).fold(0.0, f64::max),
        t_start,
        t_end,
        output: None,
        plot: None,
    };
    Ok((report, table))
}

/// `poincare`: simulate to `t_end` and record the section's crossings from
/// `t_start` on.
///
/// # Errors
/// [`Error`] for bad settings or a failed simulation; nothing is written
/// then.
pub fn poincare(
    spec: &SimulateSpec,
    section: Section,
    window: (f64, f64),
    out: Option<&Path>,
    plot_to: Option<(&Path, [Coordinate; 2])>,
) -> Result<PoincareReport> {
    if let Some(p) = out {
        Format::of(p)?;
    }
    let (mut report, table) = poincare_points(spec, section, window)?;
    if let Some(path) = out {
        table.write(path)?;
    }
    if let Some((path, [ca, cb])) = plot_to {
        // A block-only rig's angle coordinates are zero.
        let column = |c: Coordinate| {
            table
                .f64(c.name())
                .map_or_else(|| vec![0.0; report.points], <[f64]>::to_vec)
        };
        let fig = Figure {
            id: "poincare".into(),
            title: format!("Poincaré section ({} points)", report.points),
            x_label: ca.name().into(),
            y_label: cb.name().into(),
            series: vec![Series {
                label: "section points".into(),
                kind: SeriesKind::Points,
                colour: Colour::Measured,
                x: column(ca),
                y: column(cb),
            }],
            x_range: None,
            y_range: None,
        };
        write_svg(path, &fig)?;
    }
    report.output = out.map(Path::to_path_buf);
    report.plot = plot_to.map(|(p, _)| p.to_path_buf());
    Ok(report)
}

/// What `bifurcation` is asked to do.
#[derive(Debug, Clone)]
pub struct BifurcationRequest {
    pub parameter: String,
    pub from: f64,
    pub to: f64,
    pub steps: usize,
    pub mode: Mode,
    pub transient: f64,
    pub record: f64,
    pub section: Section,
    pub coordinate: Coordinate,
    pub max_events: u64,
    /// Last points kept per value; 0: all.
    pub max_points: usize,
    /// Compute only this contiguous block of the grid (and write the
    /// part's sidecar).
    pub shard: Option<super::sweep::Shard>,
    pub out: PathBuf,
    pub plot: Option<PathBuf>,
    /// Most rows of the table ([`super::simulate::MAX_SAMPLES`] if not
    /// given): values × points kept per value.
    pub max_samples: Option<u64>,
}

/// Refuses a table of more than `max_samples` rows (default
/// [`super::simulate::MAX_SAMPLES`]) before anything is computed.
fn check_rows(rows: f64, max_samples: Option<u64>, what: &str) -> Result<()> {
    let max = max_samples.unwrap_or(super::simulate::MAX_SAMPLES);
    if rows > max as f64 {
        return Err(Error::setting(
            "max_samples",
            max,
            format!("at least the {rows:.0} rows {what} (raise it to write them)"),
        ));
    }
    Ok(())
}

/// What `bifurcation` wrote.
#[derive(Debug, Clone, Serialize)]
pub struct BifurcationReport {
    pub parameter: String,
    pub values: usize,
    pub points: usize,
    pub failed_values: usize,
    /// The first failure's value and reason.
    pub first_failure: Option<(f64, String)>,
    pub output: PathBuf,
    pub plot: Option<PathBuf>,
    pub wall_time_s: f64,
}

/// The sweep's table: one row per section point, one NaN row with the
/// reason per failed value.
pub fn sweep_table(rows: &[Row], dim: usize) -> Table {
    let mut value = Vec::new();
    let mut t = Vec::new();
    let mut x: [Vec<f64>; 4] = Default::default();
    let mut status: Vec<String> = Vec::new();
    for r in rows {
        if let Some(reason) = &r.failure {
            value.push(r.value);
            t.push(f64::NAN);
            for c in &mut x {
                c.push(f64::NAN);
            }
            status.push(format!("failed: {reason}"));
            continue;
        }
        for (tp, s) in &r.points {
            value.push(r.value);
            t.push(*tp);
            for (c, v) in x.iter_mut().zip(s) {
                c.push(*v);
            }
            status.push("ok".to_string());
        }
    }
    let mut table = Table::new()
        .with("value", Column::F64(value))
        .with("t", Column::F64(t));
    for (name, c) in Coordinate::ALL.iter().zip(x).take(dim) {
        table = table.with(name.name(), Column::F64(c));
    }
    table.with("status", Column::Text(status))
}

/// A sweep's rows in memory (the shard's values only).
#[derive(Debug, Clone)]
pub struct SweepRows {
    pub rows: Vec<Row>,
    /// The state's dimension (2 on a block-only rig, 4 on a two-dof one).
    pub dim: usize,
    /// The index of the recorded coordinate in the state.
    pub coordinate: usize,
    /// The block of the grid computed, and the grid's length.
    pub grid_range: std::ops::Range<usize>,
    pub grid_len: usize,
}

/// The shard's range of the grid `all_values`, its warm-up and its values
/// with the warm-up's first. A continued shard warms up on the values
/// before its block (see README: its rows match a single run where the
/// followed attractor is the same).
fn shard_values(
    req: &BifurcationRequest,
    all_values: &[f64],
) -> Result<(std::ops::Range<usize>, usize, Vec<f64>)> {
    let (grid_range, warmup) = match req.shard {
        None => (0..all_values.len(), 0),
        Some(shard) => {
            let r = shard.range(all_values.len());
            let w = if req.mode == Mode::Continue {
                r.start.min(20)
            } else {
                0
            };
            (r, w)
        }
    };
    let values = all_values[grid_range.start - warmup..grid_range.end].to_vec();
    if values.is_empty() {
        return Err(Error::setting(
            "shard",
            "a shard with no grid values",
            "at most as many shards as grid values",
        ));
    }
    Ok((grid_range, warmup, values))
}

/// The model's dimension at the first of `values` where it is valid: a
/// typo in a fixed parameter (every value fails alike) is an error, not a
/// sweep of NaN rows.
fn sweep_dim(spec: &SimulateSpec, parameter: &str, values: &[f64]) -> Result<usize> {
    let mut first_error = None;
    let mut dim = None;
    for &v in values {
        let mut probe = spec.clone();
        probe.set_param(parameter, v)?;
        match probe.model() {
            Ok(m) => {
                dim = Some(m.dim());
                break;
            }
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    match (dim, first_error) {
        (Some(d), _) => Ok(d),
        (None, Some(e)) => Err(e.into()),
        (None, None) => unreachable!("the grid has values"),
    }
}

/// `bifurcation`'s sweep without writing anything; `progress` is called
/// once per value.
///
/// # Errors
/// [`Error`] for bad settings (before anything runs); failed values are
/// rows, not errors.
pub fn bifurcation_rows(
    spec: &SimulateSpec,
    req: &BifurcationRequest,
    progress: &(dyn Fn() + Sync),
) -> Result<SweepRows> {
    check_rows(
        (req.steps as f64 + 1.0) * req.max_points.max(1) as f64,
        req.max_samples,
        "the sweep's values would give at max_points per value",
    )?;
    let all_values = bifurcation::grid(req.from, req.to, req.steps)?;
    if req.shard.is_some() && req.plot.is_some() {
        return Err(Error::setting(
            "plot",
            "a plot of one shard",
            "no plot with a shard: plot the merged table",
        ));
    }
    let mode = req.mode;
    let (grid_range, warmup, values) = shard_values(req, &all_values)?;
    if !(req.transient.is_finite() && req.transient >= 0.0) {
        return Err(Error::setting(
            "transient",
            req.transient,
            "a finite time ≥ 0",
        ));
    }
    if !(req.record.is_finite() && req.record > 0.0) {
        return Err(Error::setting(
            "record",
            req.record,
            "a positive, finite recording time",
        ));
    }
    let coordinate = req.coordinate.index();
    let dim = sweep_dim(spec, &req.parameter, &values)?;
    if coordinate >= dim {
        return Err(Error::setting(
            "coordinate",
            req.coordinate.name(),
            "x1 or x2: a block-only rig has no angle body",
        ));
    }
    let x0 = initial_state(spec, dim)?;
    let (rtol, atol) = tolerances(spec)?;
    let sweep = Sweep {
        parameter: req.parameter.clone(),
        values,
        mode,
        transient: req.transient,
        record: req.record,
        section: req.section,
        x0,
        rtol,
        atol,
        max_events: Some(req.max_events),
        max_points: (req.max_points > 0).then_some(req.max_points),
    };
    let model_at = |v: f64| -> Result<crate::model::Model, crate::model::ModelError> {
        let mut s = spec.clone();
        s.params.insert(req.parameter.clone(), v);
        s.model()
    };
    let mut rows = bifurcation::run(&sweep, &model_at, progress);
    rows.drain(..warmup);
    Ok(SweepRows {
        rows,
        dim,
        coordinate,
        grid_range,
        grid_len: all_values.len(),
    })
}

/// `bifurcation`: sweep a parameter, record each value's section points.
///
/// # Errors
/// [`Error`] for bad settings (before anything runs); failed values are
/// rows, not errors.
pub fn bifurcation(
    spec: &SimulateSpec,
    req: &BifurcationRequest,
    progress: &(dyn Fn() + Sync),
) -> Result<BifurcationReport> {
    let started = std::time::Instant::now();
    Format::of(&req.out)?;
    let SweepRows {
        rows,
        dim,
        coordinate,
        grid_range,
        grid_len,
    } = bifurcation_rows(spec, req, progress)?;
    let table = sweep_table(&rows, dim);
    // Render before writing anything.
    let svg = match &req.plot {
        Some(_) => {
            let (mut px, mut py) = (Vec::new(), Vec::new());
            for r in &rows {
                for (_, s) in &r.points {
                    px.push(r.value);
                    py.push(s[coordinate]);
                }
            }
            let fig = Figure {
                id: "bifurcation".into(),
                title: format!(
                    "Bifurcation diagram: {} at the section",
                    req.coordinate.name()
                ),
                x_label: req.parameter.clone(),
                y_label: req.coordinate.name().into(),
                series: vec![Series {
                    label: "section points".into(),
                    kind: SeriesKind::Points,
                    colour: Colour::Measured,
                    x: px,
                    y: py,
                }],
                x_range: None,
                y_range: None,
            };
            Some(fig)
        }
        None => None,
    };
    table.write(&req.out)?;
    if let Some(shard) = req.shard {
        let definition = serde_json::json!({
            "command": "bifurcation",
            "model": super::sweep::spec_definition(spec),
            "parameter": req.parameter,
            "from": req.from,
            "to": req.to,
            "steps": req.steps,
            "mode": req.mode.name(),
            "transient": req.transient,
            "record": req.record,
            "section": req.section,
            "coordinate": req.coordinate.name(),
            "max_events": req.max_events,
            "max_points": req.max_points,
        });
        super::sweep::write_part(
            &req.out,
            &super::sweep::PartFile::new(definition, shard, grid_range, grid_len, table.rows()),
        )?;
    }
    if let (Some(path), Some(fig)) = (&req.plot, &svg) {
        write_svg(path, fig)?;
    }
    let failed: Vec<&Row> = rows.iter().filter(|r| r.failure.is_some()).collect();
    Ok(BifurcationReport {
        parameter: req.parameter.clone(),
        values: rows.len(),
        points: rows.iter().map(|r| r.points.len()).sum(),
        failed_values: failed.len(),
        first_failure: failed
            .first()
            .map(|r| (r.value, r.failure.clone().unwrap_or_default())),
        output: req.out.clone(),
        plot: req.plot.clone(),
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}

/// `lyapunov`: the spectrum by the variational equations with saltation
/// matrices, with the uncertainty of every finite exponent and the kind of
/// motion ([`crate::analysis::confidence`]: the runs from `nearby` states
/// add to the run from x0); `history` gets the convergence history (t and
/// the running estimates) of the run from x0.
///
/// # Errors
/// [`Error`] for bad settings or a failed run; nothing is written then.
pub fn lyapunov(
    spec: &SimulateSpec,
    (transient, t_end): (f64, f64),
    qr_interval: f64,
    nearby: crate::analysis::confidence::Nearby,
    history: Option<&Path>,
) -> Result<crate::analysis::lyapunov::Spectrum> {
    if let Some(p) = history {
        Format::of(p)?;
    }
    let model = spec.model()?;
    let dim = model.dim();
    let x0 = initial_state(spec, dim)?;
    let tol = tolerances(spec)?;
    let sp = crate::analysis::confidence::spectrum_with_confidence(
        &model,
        &x0[..dim],
        (transient, t_end),
        tol,
        qr_interval,
        nearby,
    )?;
    if let Some(path) = history {
        let mut t = Table::new().with("t", Column::F64(sp.history.iter().map(|h| h.0).collect()));
        for k in 0..dim {
            t = t.with(
                &format!("lambda{}", k + 1),
                Column::F64(sp.history.iter().map(|h| h.1[k]).collect()),
            );
        }
        t.write(path)?;
    }
    Ok(sp)
}

/// What `map` is asked to do.
#[derive(Debug, Clone)]
pub struct MapRequest {
    pub x: (String, f64, f64, usize),
    pub y: (String, f64, f64, usize),
    pub quantity: Quantity,
    pub transient: f64,
    pub t_end: f64,
    pub shard: Option<super::sweep::Shard>,
    pub out: PathBuf,
    /// The map as a heat map (`.svg` or `.png`).
    pub plot: Option<PathBuf>,
    /// Most cells ([`super::simulate::MAX_SAMPLES`] if not given).
    pub max_samples: Option<u64>,
}

/// What `map` wrote.
#[derive(Debug, Clone, Serialize)]
pub struct MapReport {
    pub cells: usize,
    pub failed_cells: usize,
    /// Cells whose value is NaN (failed, or no period within 16
    /// crossings).
    pub nan_cells: usize,
    pub output: PathBuf,
    pub plot: Option<PathBuf>,
    pub wall_time_s: f64,
}

/// Whether a plot goes to SVG (`true`) or PNG (`false`).
fn plot_format(path: &Path) -> Result<bool> {
    match path.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("svg") => Ok(true),
        Some(e) if e.eq_ignore_ascii_case("png") => Ok(false),
        _ => Err(Error::setting(
            "plot",
            path.display(),
            "a file ending in .svg or .png",
        )),
    }
}

/// The heat map of a map's cells: a cell per grid point, coloured by its
/// value, NaN cells marked.
pub fn map_figure(
    cells: &[crate::analysis::map::Cell],
    (x_name, x_values): (&str, &[f64]),
    (y_name, y_values): (&str, &[f64]),
    quantity: Quantity,
) -> Figure {
    let step = |v: &[f64]| {
        if v.len() >= 2 {
            (v[v.len() - 1] - v[0]).abs() / (v.len() - 1) as f64
        } else {
            1.0
        }
    };
    let (dx, dy) = (step(x_values), step(y_values));
    let z: Vec<f64> = cells.iter().map(|c| c.value).collect();
    let label = match quantity {
        Quantity::Lyapunov => "λ1",
        Quantity::Period => "period (τ)",
    };
    let scale = plot::ColourScale::over(label, &z);
    let edge = |v: &[f64], d: f64| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (lo - 0.5 * d, hi + 0.5 * d)
    };
    let (xr, yr) = (edge(x_values, dx), edge(y_values, dy));
    let nan = z.iter().filter(|v| v.is_nan()).count();
    Figure::new(
        "map",
        format!(
            "{} over ({x_name}, {y_name}); {nan} NaN cells marked ×",
            match quantity {
                Quantity::Lyapunov => "Largest Lyapunov exponent",
                Quantity::Period => "Period",
            }
        ),
        x_name,
        y_name,
    )
    .push(Series {
        label: String::new(),
        kind: SeriesKind::Heat {
            z,
            cell: (dx, dy),
            scale,
        },
        colour: Colour::Measured,
        x: cells.iter().map(|c| c.x).collect(),
        y: cells.iter().map(|c| c.y).collect(),
    })
    .with_x_range(xr.0, xr.1)
    .with_y_range(yr.0, yr.1)
}

/// Checks the map's request before anything runs: the table's and the
/// plot's formats (whether the plot is SVG), no plot of a shard, the time
/// window and the grid's size.
fn check_map_request(req: &MapRequest) -> Result<Option<bool>> {
    Format::of(&req.out)?;
    let svg_plot = req.plot.as_deref().map(plot_format).transpose()?;
    if req.shard.is_some() && req.plot.is_some() {
        return Err(Error::setting(
            "plot",
            "a plot of one shard",
            "no plot with a shard: plot the merged table",
        ));
    }
    window(req.transient, req.t_end)?;
    check_rows(
        (req.x.3 as f64 + 1.0) * (req.y.3 as f64 + 1.0),
        req.max_samples,
        "of the map's grid",
    )?;
    Ok(svg_plot)
}

/// The map of the request over the whole grid (no subset yet): both axes'
/// values (each parameter checked at its first value), the initial state
/// and the tolerances.
fn map_spec(spec: &SimulateSpec, req: &MapRequest) -> Result<crate::analysis::map::MapSpec> {
    let axis = |(name, from, to, steps): &(String, f64, f64, usize)| -> Result<Vec<f64>> {
        let mut probe = spec.clone();
        probe.set_param(name, *from)?;
        Ok(bifurcation::grid(*from, *to, *steps)?)
    };
    let xs = axis(&req.x)?;
    let ys = axis(&req.y)?;
    let dim = spec.model().map(|m| m.dim()).unwrap_or(4);
    let x0 = initial_state(spec, dim)?;
    let (rtol, atol) = tolerances(spec)?;
    Ok(crate::analysis::map::MapSpec {
        x_parameter: req.x.0.clone(),
        x_values: xs,
        y_parameter: req.y.0.clone(),
        y_values: ys,
        quantity: req.quantity,
        transient: req.transient,
        t_end: req.t_end,
        x0,
        rtol,
        atol,
        repeat_tolerance: 1e-6,
        subset: None,
    })
}

/// The map's plot as SVG (`svg`) or PNG bytes, rendered before anything
/// is written.
fn render_map(
    req: &MapRequest,
    cells: &[crate::analysis::map::Cell],
    map_spec: &crate::analysis::map::MapSpec,
    svg: bool,
) -> Result<Vec<u8>> {
    let fig = map_figure(
        cells,
        (&req.x.0, &map_spec.x_values),
        (&req.y.0, &map_spec.y_values),
        req.quantity,
    );
    let plot_error = |source| crate::report::ReportError::Plot {
        figure: fig.id.clone(),
        source,
    };
    Ok(if svg {
        plot::svg(&fig, (900, 700))
            .map_err(plot_error)?
            .into_bytes()
    } else {
        plot::png(&fig, (900, 700)).map_err(plot_error)?
    })
}

/// The map's table: one row per cell (`x,y,value,status`).
fn map_table(req: &MapRequest, cells: &[crate::analysis::map::Cell]) -> Table {
    Table::new()
        .with(&req.x.0, Column::F64(cells.iter().map(|c| c.x).collect()))
        .with(&req.y.0, Column::F64(cells.iter().map(|c| c.y).collect()))
        .with(
            req.quantity.name(),
            Column::F64(cells.iter().map(|c| c.value).collect()),
        )
        .with(
            "status",
            Column::Text(
                cells
                    .iter()
                    .map(|c| match &c.failure {
                        Some(f) => format!("failed: {f}"),
                        None => "ok".into(),
                    })
                    .collect(),
            ),
        )
}

/// `map`: a two-parameter map of the largest exponent or the period; one
/// row per cell (`x,y,value,status`).
///
/// # Errors
/// [`Error`] for bad settings; failed cells are rows of NaN with reasons.
pub fn map(
    spec: &SimulateSpec,
    req: &MapRequest,
    progress: &(dyn Fn() + Sync),
) -> Result<MapReport> {
    use crate::analysis::map::{self as pmap, MapSpec};
    let started = std::time::Instant::now();
    let svg_plot = check_map_request(req)?;
    let map_spec = map_spec(spec, req)?;
    let total = map_spec.x_values.len() * map_spec.y_values.len();
    let grid_range = req.shard.map_or(0..total, |sh| sh.range(total));
    if grid_range.is_empty() {
        return Err(Error::setting(
            "shard",
            "a shard with no cells",
            "at most as many shards as cells",
        ));
    }
    let map_spec = MapSpec {
        subset: Some([grid_range.start, grid_range.end]),
        ..map_spec
    };
    let model_at = |x: f64, y: f64| -> Result<crate::model::Model, crate::model::ModelError> {
        let mut s = spec.clone();
        s.params.insert(req.x.0.clone(), x);
        s.params.insert(req.y.0.clone(), y);
        s.model()
    };
    let cells = pmap::run(&map_spec, &model_at, progress);
    // Render before writing anything.
    let rendered = match (&req.plot, svg_plot) {
        (Some(_), Some(svg)) => Some(render_map(req, &cells, &map_spec, svg)?),
        _ => None,
    };
    let table = map_table(req, &cells);
    table.write(&req.out)?;
    if let Some(shard) = req.shard {
        let definition = serde_json::json!({
            "command": "map",
            "model": super::sweep::spec_definition(spec),
            "x": req.x,
            "y": req.y,
            "quantity": req.quantity.name(),
            "transient": req.transient,
            "t_end": req.t_end,
        });
        super::sweep::write_part(
            &req.out,
            &super::sweep::PartFile::new(definition, shard, grid_range, total, table.rows()),
        )?;
    }
    if let (Some(path), Some(bytes)) = (&req.plot, &rendered) {
        super::write_bytes(path, bytes)?;
    }
    Ok(MapReport {
        cells: cells.len(),
        failed_cells: cells.iter().filter(|c| c.failure.is_some()).count(),
        nan_cells: cells.iter().filter(|c| c.value.is_nan()).count(),
        output: req.out.clone(),
        plot: req.plot.clone(),
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}

/// `lyapunov --method series`: the seed's method, the trajectory resampled
/// by Lagrange interpolation (`ratio` points per step) and the spectrum
/// estimated from the series.
///
/// # Errors
/// [`Error`] for bad settings or a failed run.
pub fn lyapunov_series(
    spec: &SimulateSpec,
    (transient, t_end): (f64, f64),
    settings: &crate::analysis::series::SeriesSettings,
) -> Result<crate::analysis::series::SeriesSpectrum> {
    window(transient, t_end)?;
    let model = spec.model()?;
    let dim = model.dim();
    let x0 = initial_state(spec, dim)?;
    let tol = tolerances(spec)?;
    Ok(crate::analysis::series::spectrum(
        &model,
        &x0[..dim],
        (transient, t_end),
        tol,
        settings,
    )?)
}
