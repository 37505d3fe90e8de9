//! `frictionlab reproduce`: the seed's Sec. 3 figures and Table 1 from
//! their captions' parameters, with data, SVG and PNG, and the paper's
//! values beside ours. Where our result differs from the paper in kind
//! (periodic against chaotic), the output says so; nothing is tuned.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{write_bytes, SimulateSpec};
use crate::analysis::bifurcation::{self, Mode, Sweep};
use crate::analysis::lyapunov::spectrum;
use crate::analysis::poincare::{PoincareRecorder, Section};
use crate::error::{Error, Result};
use crate::model::paper::{FIG11, FIG2, FIG3, FIG4, FIG5, FIG6, FIG7, FIG8, FIG9, X_FIG6, X_NEG};
use crate::model::LawKind;
use crate::report::plot::{Colour, Figure, Series, SeriesKind};
use crate::simulate::{Settings, Simulator, TrajectoryRecorder};
use crate::table::{Column, Table};

/// What `reproduce` can compute: one of the seed's figures, or Table 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Target {
    Fig2,
    Fig3,
    Fig4,
    Fig5,
    Fig6,
    Fig7,
    Fig8,
    Fig9,
    Fig10,
    Fig11,
    Fig12,
    Table1,
}

impl Target {
    /// Every target, in order.
    pub const ALL: [Target; 12] = [
        Target::Fig2,
        Target::Fig3,
        Target::Fig4,
        Target::Fig5,
        Target::Fig6,
        Target::Fig7,
        Target::Fig8,
        Target::Fig9,
        Target::Fig10,
        Target::Fig11,
        Target::Fig12,
        Target::Table1,
    ];

    /// `fig2` … `fig12`, `table1`.
    pub fn name(self) -> &'static str {
        [
            "fig2", "fig3", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9", "fig10", "fig11",
            "fig12", "table1",
        ][self as usize]
    }
}

impl std::fmt::Display for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A caption's parameter set: (name, value) pairs, law, x0, window.
struct Case {
    params: &'static [(&'static str, f64)],
    law: LawKind,
    x0: [f64; 4],
    window: (f64, f64),
}

fn spec_of(case: &Case, law: LawKind, overrides: &[(&str, f64)]) -> Result<SimulateSpec> {
    let mut s = SimulateSpec {
        law: Some(law),
        x0: Some(case.x0.to_vec()),
        rtol: Some(1e-10),
        atol: Some(1e-13),
        ..SimulateSpec::default()
    };
    for (k, v) in case.params.iter().chain(overrides) {
        s.set_param(k, *v)?;
    }
    Ok(s)
}

/// What one target wrote.
#[derive(Debug, Clone, Serialize)]
pub struct Reproduced {
    pub target: String,
    pub files: Vec<PathBuf>,
    /// Where the result differs from the paper in kind, or other remarks.
    pub remarks: Vec<String>,
}

struct Out<'a> {
    dir: &'a Path,
    files: Vec<PathBuf>,
}

impl Out<'_> {
    fn bytes(&mut self, name: &str, bytes: &[u8]) -> Result<()> {
        let path = self.dir.join(name);
        write_bytes(&path, bytes)?;
        self.files.push(path);
        Ok(())
    }

    fn figure(&mut self, fig: &Figure) -> Result<()> {
        let files = crate::report::Rendered::of(fig, (900, 600))?.write(self.dir)?;
        self.files.extend(files);
        Ok(())
    }

    fn table(&mut self, name: &str, t: &Table) -> Result<()> {
        let path = self.dir.join(name);
        t.write(&path)?;
        self.files.push(path);
        Ok(())
    }
}

/// A trajectory on a grid over the case's window, and its section points.
fn trajectory(
    spec: &SimulateSpec,
    window: (f64, f64),
    dt: f64,
) -> Result<(TrajectoryRecorder, Vec<[f64; 4]>)> {
    let model = spec.model()?;
    let x0 = spec.x0.clone().unwrap_or_else(|| vec![0.0; 4]);
    let settings = Settings {
        rtol: spec.rtol.unwrap_or(1e-10),
        atol: spec.atol.unwrap_or(1e-13),
        t_end: window.1,
        ..Settings::default()
    };
    let mut traj = TrajectoryRecorder::uniform(window.0, dt);
    let mut section = PoincareRecorder::new(
        &model,
        Section::MaxX1,
        window.0,
        settings.rtol,
        settings.atol,
    );
    let mut sim = Simulator::new(model, &x0, 0.0, settings)?;
    sim.run(&mut (&mut traj, &mut section))?;
    let (t, x, p) = (sim.time(), sim.state(), sim.phase());
    traj.finish(t, x, p);
    Ok((traj, section.points.iter().map(|c| c.state).collect()))
}

fn series(label: &str, colour: Colour, kind: SeriesKind, x: Vec<f64>, y: Vec<f64>) -> Series {
    Series {
        label: label.into(),
        kind,
        colour,
        x,
        y,
    }
}

fn figure(id: &str, title: &str, x: &str, y: &str, series: Vec<Series>) -> Figure {
    Figure {
        id: id.into(),
        title: title.into(),
        x_label: x.into(),
        y_label: y.into(),
        series,
        x_range: None,
        y_range: None,
    }
}

/// Laws of a figure: (label, law, overrides).
type Variant = (&'static str, LawKind, &'static [(&'static str, f64)]);

fn phase_figure(
    out: &mut Out<'_>,
    id: &str,
    case: &Case,
    variants: &[Variant],
    time_history: bool,
) -> Result<()> {
    let mut all = Vec::new();
    let mut table = Table::new();
    for (i, (label, law, over)) in variants.iter().enumerate() {
        let spec = spec_of(case, *law, over)?;
        let (traj, points) = trajectory(&spec, case.window, 0.01)?;
        let x1: Vec<f64> = traj.x.iter().map(|s| s[0]).collect();
        let x2: Vec<f64> = traj.x.iter().map(|s| s[1]).collect();
        let colour = if i == 0 {
            Colour::Measured
        } else {
            Colour::Other(i)
        };
        if time_history {
            all.push(series(
                label,
                colour,
                SeriesKind::Line,
                traj.t.clone(),
                x1.clone(),
            ));
        } else {
            all.push(series(
                label,
                colour,
                SeriesKind::Line,
                x1.clone(),
                x2.clone(),
            ));
            if !points.is_empty() {
                all.push(series(
                    &format!("{label}: Poincaré (Eq. 5)"),
                    Colour::Simulated,
                    SeriesKind::Points,
                    points.iter().map(|p| p[0]).collect(),
                    points.iter().map(|p| p[1]).collect(),
                ));
            }
        }
        if table.columns.is_empty() {
            table = table.with("t", Column::F64(traj.t.clone()));
        }
        let n = table.rows();
        let fit = |v: Vec<f64>| {
            Column::F64(
                v.into_iter()
                    .chain(std::iter::repeat(f64::NAN))
                    .take(n)
                    .collect(),
            )
        };
        table = table
            .with(&format!("x1_{label}"), fit(x1))
            .with(&format!("x2_{label}"), fit(x2));
    }
    let title = format!(
        "{} ({}), τ from {} to {}",
        id,
        if time_history { "x1(τ)" } else { "(x1, x2)" },
        case.window.0,
        case.window.1
    );
    let fig = if time_history {
        figure(id, &title, "τ", "x1", all)
    } else {
        figure(id, &title, "x1", "x2", all)
    };
    out.figure(&fig)?;
    out.table(&format!("{id}.csv"), &table)
}

fn bifurcation_figure(
    out: &mut Out<'_>,
    id: &str,
    base: SimulateSpec,
    (from, to, steps): (f64, f64, usize),
    x0: [f64; 4],
) -> Result<()> {
    let sweep = Sweep {
        parameter: "alpha1".into(),
        values: bifurcation::grid(from, to, steps)?,
        mode: Mode::Restart,
        transient: 1000.0,
        record: 50_000.0,
        section: Section::MaxX1,
        x0,
        rtol: 1e-9,
        atol: 1e-12,
        max_events: Some(10_000_000),
        max_points: Some(500),
    };
    let model_at = |v: f64| {
        let mut s = base.clone();
        s.params.insert("alpha1".into(), v);
        s.model()
    };
    let rows = bifurcation::run(&sweep, &model_at, &|| {});
    let table = super::dynamics::sweep_table(&rows, 4);
    let (mut px, mut py) = (Vec::new(), Vec::new());
    for r in &rows {
        for (_, s) in &r.points {
            px.push(r.value);
            py.push(s[0]);
        }
    }
    out.table(&format!("{id}.csv"), &table)?;
    out.figure(&figure(
        id,
        &format!("{id}: maxima of x1 against α1, τ 1000–51000"),
        "alpha1",
        "x1",
        vec![series(
            "section points",
            Colour::Measured,
            SeriesKind::Points,
            px,
            py,
        )],
    ))
}

/// The paper's Table 1: figure, λ1…λ4, kind of motion the paper reports,
/// window (τ), the case.
/// One row of the paper's Table 1 and the case it was computed for.
struct Table1Row {
    figure: &'static str,
    paper: [f64; 4],
    paper_kind: &'static str,
    window: (f64, f64),
    case: Case,
}

fn table1_cases() -> Vec<Table1Row> {
    vec![
        Table1Row {
            figure: "6",
            paper: [-0.0047, -0.0174, -0.0480, -0.4566],
            paper_kind: "periodic",
            window: (3000.0, 12000.0),
            case: Case {
                params: FIG6,
                law: LawKind::Mu1,
                x0: X_FIG6,
                window: (4000.0, 4300.0),
            },
        },
        Table1Row {
            figure: "7",
            paper: [-0.0031, -0.0419, -0.1521, -0.3645],
            paper_kind: "periodic",
            window: (3000.0, 12000.0),
            case: Case {
                params: FIG7,
                law: LawKind::Mu1,
                x0: X_FIG6,
                window: (700.0, 1000.0),
            },
        },
        Table1Row {
            figure: "8",
            paper: [0.0001, -0.0002, -0.0733, -0.8381],
            paper_kind: "quasi-periodic",
            window: (4000.0, 11000.0),
            case: Case {
                params: FIG8,
                law: LawKind::Mu1,
                x0: [0.0; 4],
                window: (4000.0, 7000.0),
            },
        },
        Table1Row {
            figure: "9",
            paper: [0.0146, -0.0030, -0.0400, -0.5869],
            paper_kind: "chaotic",
            window: (2000.0, 10000.0),
            case: Case {
                params: FIG9,
                law: LawKind::Mu1,
                x0: X_FIG6,
                window: (2000.0, 20000.0),
            },
        },
    ]
}

/// The kind of motion a spectrum shows: chaotic when λ1 > tol, quasi-
/// periodic when two exponents are within tol of zero, else periodic.
fn kind_of(l: &[f64], tol: f64) -> &'static str {
    let near_zero = l.iter().filter(|x| x.is_finite() && x.abs() <= tol).count();
    if l[0] > tol {
        "chaotic"
    } else if near_zero >= 2 {
        "quasi-periodic"
    } else {
        "periodic"
    }
}

fn fmt_l(x: f64) -> String {
    if x.is_finite() {
        format!("{x:+.4}")
    } else {
        "−∞".into()
    }
}

/// Reproduces one target into `dir`.
///
/// # Errors
/// [`Error`] for a failed computation or a file that cannot be written.
pub fn reproduce(target: Target, dir: &Path) -> Result<Reproduced> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "create", e))?;
    let mut out = Out {
        dir,
        files: Vec::new(),
    };
    let mut remarks = Vec::new();
    let mu = |label, law| -> Variant { (label, law, &[]) };
    match target {
        Target::Fig2 => phase_figure(
            &mut out,
            "fig2",
            &Case {
                params: FIG2,
                law: LawKind::Mu1,
                x0: [0.0, 0.6, 0.0, 0.0],
                window: (0.0, 150.0),
            },
            &[mu("mu1", LawKind::Mu1), mu("mu2", LawKind::Mu2)],
            true,
        )?,
        Target::Fig3 => phase_figure(
            &mut out,
            "fig3",
            &Case {
                params: FIG3,
                law: LawKind::Mu1,
                x0: [0.0, 0.2, 0.0, 0.0],
                window: (0.0, 150.0),
            },
            &[mu("mu1", LawKind::Mu1), mu("mu2", LawKind::Mu2)],
            true,
        )?,
        Target::Fig4 => phase_figure(
            &mut out,
            "fig4",
            &Case {
                params: FIG4,
                law: LawKind::Mu1,
                x0: X_NEG,
                window: (3000.0, 3500.0),
            },
            &[
                mu("mu1", LawKind::Mu1),
                ("mu2_mud1.25", LawKind::Mu2, &[("mud", 1.25)]),
                ("mu2_mud0.3", LawKind::Mu2, &[("mud", 0.3)]),
            ],
            false,
        )?,
        Target::Fig5 => phase_figure(
            &mut out,
            "fig5",
            &Case {
                params: FIG5,
                law: LawKind::Mu1,
                x0: X_NEG,
                window: (2000.0, 4000.0),
            },
            &[mu("mu1", LawKind::Mu1)],
            false,
        )?,
        Target::Fig6 => phase_figure(
            &mut out,
            "fig6",
            &Case {
                params: FIG6,
                law: LawKind::Mu1,
                x0: X_FIG6,
                window: (4000.0, 4300.0),
            },
            &[mu("mu1", LawKind::Mu1)],
            false,
        )?,
        Target::Fig7 => phase_figure(
            &mut out,
            "fig7",
            &Case {
                params: FIG7,
                law: LawKind::Mu1,
                x0: X_FIG6,
                window: (700.0, 1000.0),
            },
            &[mu("mu1", LawKind::Mu1), mu("mu2", LawKind::Mu2)],
            false,
        )?,
        Target::Fig8 => phase_figure(
            &mut out,
            "fig8",
            &Case {
                params: FIG8,
                law: LawKind::Mu1,
                x0: [0.0; 4],
                window: (4000.0, 7000.0),
            },
            &[mu("mu1", LawKind::Mu1)],
            false,
        )?,
        Target::Fig9 => phase_figure(
            &mut out,
            "fig9",
            &Case {
                params: FIG9,
                law: LawKind::Mu1,
                x0: X_FIG6,
                window: (2000.0, 20000.0),
            },
            &[mu("mu1", LawKind::Mu1)],
            false,
        )?,
        Target::Fig10 => {
            let base = spec_of(
                &Case {
                    params: FIG2,
                    law: LawKind::Mu1,
                    x0: [0.0, 0.6, 0.0, 0.0],
                    window: (0.0, 1.0),
                },
                LawKind::Mu1,
                &[],
            )?;
            bifurcation_figure(
                &mut out,
                "fig10",
                base,
                (2.72, 4.32, 1600),
                [0.0, 0.6, 0.0, 0.0],
            )?;
            remarks.push("the seed reports a period tripling near α1 ≈ 3.1 and again near 4.0; in the derived model the motion stays period-1 up to α1 ≈ 3.95 and doubles there".into());
        }
        Target::Fig11 => {
            let base = spec_of(
                &Case {
                    params: FIG11,
                    law: LawKind::Mu2,
                    x0: [0.0, 0.1, 0.0, 0.0],
                    window: (0.0, 1.0),
                },
                LawKind::Mu2,
                &[],
            )?;
            bifurcation_figure(
                &mut out,
                "fig11",
                base,
                (2.83, 3.58, 750),
                [0.0, 0.1, 0.0, 0.0],
            )?;
        }
        Target::Fig12 => {
            let case = Case {
                params: FIG9,
                law: LawKind::Mu1,
                x0: X_FIG6,
                window: (2000.0, 10000.0),
            };
            let spec = spec_of(&case, LawKind::Mu1, &[])?;
            let sp = spectrum(&spec.model()?, &case.x0, case.window, (1e-10, 1e-13), 1.0)?;
            let t: Vec<f64> = sp.history.iter().map(|h| h.0).collect();
            let mut table = Table::new().with("t", Column::F64(t.clone()));
            let mut lines = Vec::new();
            for k in 0..3 {
                let l: Vec<f64> = sp.history.iter().map(|h| h.1[k]).collect();
                table = table.with(&format!("lambda{}", k + 1), Column::F64(l.clone()));
                lines.push(series(
                    &format!("λ{}", k + 1),
                    Colour::Other(k),
                    SeriesKind::Line,
                    t.clone(),
                    l,
                ));
            }
            out.table("fig12.csv", &table)?;
            out.figure(&figure(
                "fig12",
                "fig12: convergence of the Lyapunov exponents (Fig. 9 set; λ4 = −∞)",
                "τ",
                "λ",
                lines,
            ))?;
        }
        Target::Table1 => {
            let mut md = String::from("| Fig. | λ1 | λ2 | λ3 | λ4 | τ·10³ | kind | paper λ1 | paper λ2 | paper λ3 | paper λ4 | paper kind |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
            let mut cols: Vec<Vec<f64>> = vec![Vec::new(); 9];
            let mut kinds = Vec::new();
            for Table1Row {
                figure: fig,
                paper,
                paper_kind,
                window,
                case,
            } in table1_cases()
            {
                let spec = spec_of(&case, case.law, &[])?;
                let sp = spectrum(&spec.model()?, &case.x0, window, (1e-10, 1e-13), 1.0)?;
                let l = &sp.exponents;
                let kind = kind_of(l, 1e-3);
                let _ = writeln!(
                    md,
                    "| {fig} | {} | {} | {} | {} | {}–{} | {kind} | {:+.4} | {:+.4} | {:+.4} | {:+.4} | {paper_kind} |",
                    fmt_l(l[0]), fmt_l(l[1]), fmt_l(l[2]), fmt_l(l[3]),
                    window.0 / 1000.0, window.1 / 1000.0,
                    paper[0], paper[1], paper[2], paper[3]
                );
                if kind != paper_kind {
                    remarks.push(format!("Fig. {fig}: ours is {kind}, the paper's {paper_kind} (λ1 {} against {:+.4})", fmt_l(l[0]), paper[0]));
                }
                cols[0].push(fig.parse().unwrap_or(f64::NAN));
                for k in 0..4 {
                    cols[1 + k].push(l[k]);
                    cols[5 + k].push(paper[k]);
                }
                kinds.push(kind);
            }
            md.push_str("\nOurs: the variational equations with saltation matrices (MODEL.md's derived model); λ4 = −∞ because every slip → stick annihilates the block's velocity perturbation, where the paper, estimating from a resampled time series, reports a finite value.\n");
            for r in &remarks {
                let _ = writeln!(md, "\n- {r}");
            }
            let names = [
                "figure",
                "lambda1",
                "lambda2",
                "lambda3",
                "lambda4",
                "paper_lambda1",
                "paper_lambda2",
                "paper_lambda3",
                "paper_lambda4",
            ];
            let mut t = Table::new();
            for (n, c) in names.iter().zip(cols) {
                t = t.with(n, Column::F64(c));
            }
            t = t.with("kind", Column::Str(kinds));
            out.table("table1.csv", &t)?;
            out.bytes("table1.md", md.as_bytes())?;
        }
    }
    Ok(Reproduced {
        target: target.name().into(),
        files: out.files,
        remarks,
    })
}
