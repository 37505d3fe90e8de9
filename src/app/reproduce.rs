//! `frictionlab reproduce`: the seed's Sec. 3 figures and Table 1 from
//! their captions' parameters, under one or both readings of the model
//! ([`Reading`]: the physical one, and the paper's with no contact loss),
//! with data, SVG and PNG, and the paper's values beside ours. Every
//! result that differs from the paper in kind is named, per reading, as a
//! [`Finding`]; nothing is tuned.
//!
//! Files: each reading's figures go to `DIR/physical/` or `DIR/paper/`;
//! Table 1 is one table at `DIR/table1.{csv,md}` with a row per figure and
//! reading, side by side.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{write_bytes, SimulateSpec};
use crate::analysis::bifurcation::{self, Mode, Periodicity, Row, Sweep};
use crate::analysis::confidence::{spectrum_with_confidence, MotionKind, Nearby};
use crate::analysis::lyapunov::Spectrum;
use crate::analysis::poincare::{PoincareRecorder, Section};
use crate::error::{Error, Result};
use crate::model::paper::{
    Preset, Reading, FIG11, FIG2, FIG3, FIG4, FIG5, FIG6, FIG7, FIG8, FIG9, X_FIG6, X_NEG,
};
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

/// What the paper says a motion is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Claim {
    /// Periodic, with this many section points per period when the paper
    /// says (Fig. 6: "1-periodic").
    Periodic(Option<usize>),
    QuasiPeriodic,
    Chaotic,
}

impl Claim {
    fn text(self) -> String {
        match self {
            Claim::Periodic(Some(n)) => format!("{n}-periodic"),
            Claim::Periodic(None) => "periodic".into(),
            Claim::QuasiPeriodic => "quasi-periodic".into(),
            Claim::Chaotic => "chaotic".into(),
        }
    }

    fn kind(self) -> MotionKind {
        match self {
            Claim::Periodic(_) => MotionKind::Periodic,
            Claim::QuasiPeriodic => MotionKind::QuasiPeriodic,
            Claim::Chaotic => MotionKind::Chaotic,
        }
    }
}

/// A figure's law: (label, law, parameter overrides, a preset whose
/// conventions replace the reading's).
type Variant = (
    &'static str,
    LawKind,
    &'static [(&'static str, f64)],
    Option<Preset>,
);

const MU1: &[Variant] = &[("mu1", LawKind::Mu1, &[], None)];
const MU1_MU2: &[Variant] = &[
    ("mu1", LawKind::Mu1, &[], None),
    ("mu2", LawKind::Mu2, &[], None),
];
/// Fig. 8 as the caption and as the closest variant to the paper's
/// quasi-periodic orbit (docs/reproduction.md).
const FIG8_VARIANTS: &[Variant] = &[
    ("mu1", LawKind::Mu1, &[], None),
    ("fig8-printed", LawKind::Mu1, &[], Some(Preset::Fig8Printed)),
];
const FIG4_LAWS: &[Variant] = &[
    ("mu1", LawKind::Mu1, &[], None),
    ("mu2_mud1.25", LawKind::Mu2, &[("mud", 1.25)], None),
    ("mu2_mud0.3", LawKind::Mu2, &[("mud", 0.3)], None),
];

/// A phase-plane or time-history figure of the seed, from its caption.
struct PhaseCase {
    id: &'static str,
    figure: &'static str,
    set: &'static [(&'static str, f64)],
    x0: [f64; 4],
    /// The caption's window (τ0, τk).
    window: (f64, f64),
    variants: &'static [Variant],
    time_history: bool,
    paper: Claim,
    /// Where the kind of motion is judged: Table 1's window for Figs.
    /// 6–9; for the others 8000 time units after the caption's start (or
    /// after τ = 1000, for the time histories that start at 0).
    kind_window: (f64, f64),
}

fn phase_case(target: Target) -> Option<PhaseCase> {
    let c = |id, figure, set, x0, window, variants, time_history, paper, kind_window| PhaseCase {
        id,
        figure,
        set,
        x0,
        window,
        variants,
        time_history,
        paper,
        kind_window,
    };
    let periodic = Claim::Periodic(None);
    Some(match target {
        Target::Fig2 => c(
            "fig2",
            "2",
            FIG2,
            [0.0, 0.6, 0.0, 0.0],
            (0.0, 150.0),
            MU1_MU2,
            true,
            periodic,
            (1000.0, 9000.0),
        ),
        Target::Fig3 => c(
            "fig3",
            "3",
            FIG3,
            [0.0, 0.2, 0.0, 0.0],
            (0.0, 150.0),
            MU1_MU2,
            true,
            periodic,
            (1000.0, 9000.0),
        ),
        Target::Fig4 => c(
            "fig4",
            "4",
            FIG4,
            X_NEG,
            (3000.0, 3500.0),
            FIG4_LAWS,
            false,
            periodic,
            (3000.0, 11000.0),
        ),
        Target::Fig5 => c(
            "fig5",
            "5",
            FIG5,
            X_NEG,
            (2000.0, 4000.0),
            MU1,
            false,
            Claim::Chaotic,
            (2000.0, 10000.0),
        ),
        Target::Fig6 => c(
            "fig6",
            "6",
            FIG6,
            X_FIG6,
            (4000.0, 4300.0),
            MU1,
            false,
            Claim::Periodic(Some(1)),
            (3000.0, 12000.0),
        ),
        Target::Fig7 => c(
            "fig7",
            "7",
            FIG7,
            X_FIG6,
            (700.0, 1000.0),
            MU1_MU2,
            false,
            periodic,
            (3000.0, 12000.0),
        ),
        Target::Fig8 => c(
            "fig8",
            "8",
            FIG8,
            [0.0; 4],
            (4000.0, 7000.0),
            FIG8_VARIANTS,
            false,
            Claim::QuasiPeriodic,
            (4000.0, 11000.0),
        ),
        Target::Fig9 => c(
            "fig9",
            "9",
            FIG9,
            X_FIG6,
            (2000.0, 20000.0),
            MU1,
            false,
            Claim::Chaotic,
            (2000.0, 10000.0),
        ),
        _ => return None,
    })
}

/// The paper's Table 1: (figure target, λ1…λ4 as printed).
const TABLE1: [(Target, [f64; 4]); 4] = [
    (Target::Fig6, [-0.0047, -0.0174, -0.0480, -0.4566]),
    (Target::Fig7, [-0.0031, -0.0419, -0.1521, -0.3645]),
    (Target::Fig8, [0.0001, -0.0002, -0.0733, -0.8381]),
    (Target::Fig9, [0.0146, -0.0030, -0.0400, -0.5869]),
];

/// A caption's set under a reading, with a law and overrides (a preset's
/// conventions replace the reading's).
fn spec_of(
    set: &[(&str, f64)],
    x0: [f64; 4],
    (law, overrides, preset): (LawKind, &[(&str, f64)], Option<Preset>),
    reading: Reading,
) -> Result<SimulateSpec> {
    let mut s = SimulateSpec {
        law: Some(law),
        x0: Some(x0.to_vec()),
        rtol: Some(1e-10),
        atol: Some(1e-13),
        contact: Some(reading.contact()),
        conventions: Some(preset.map_or(reading.conventions(), Preset::conventions)),
        ..SimulateSpec::default()
    };
    for (k, v) in set.iter().chain(overrides) {
        s.set_param(k, *v)?;
    }
    Ok(s)
}

/// One comparison of ours with the paper, under one reading.
#[derive(Debug, Clone, Serialize)]
pub struct Finding {
    pub reading: Reading,
    /// What is compared: `Fig. 7 (mu2)`, `Table 1, Fig. 9`, `Fig. 10 near
    /// α1 ≈ 3.1`.
    pub subject: String,
    /// Our result, in words.
    pub ours: String,
    /// The paper's.
    pub paper: String,
    /// Whether they differ in kind.
    pub differs: bool,
    /// The numbers behind ours (exponents with their uncertainties,
    /// periods and their ranges).
    pub detail: String,
}

impl Finding {
    /// `Fig. 9: ours periodic, the paper's chaotic (…)`.
    pub fn text(&self) -> String {
        format!(
            "{}: ours {}, the paper's {} ({})",
            self.subject, self.ours, self.paper, self.detail
        )
    }
}

/// What one target wrote and found.
#[derive(Debug, Clone, Serialize)]
pub struct Reproduced {
    pub target: String,
    pub readings: Vec<Reading>,
    pub files: Vec<PathBuf>,
    /// Every comparison with the paper, per reading.
    pub findings: Vec<Finding>,
    /// Other remarks (how a result was computed).
    pub notes: Vec<String>,
}

impl Reproduced {
    /// The findings that differ from the paper in kind.
    pub fn differences(&self) -> impl Iterator<Item = &Finding> {
        self.findings.iter().filter(|f| f.differs)
    }
}

struct Out {
    dir: PathBuf,
    files: Vec<PathBuf>,
}

impl Out {
    fn bytes(&mut self, name: &str, bytes: &[u8]) -> Result<()> {
        let path = self.dir.join(name);
        write_bytes(&path, bytes)?;
        self.files.push(path);
        Ok(())
    }

    fn figure(&mut self, fig: &Figure) -> Result<()> {
        let files = crate::report::Rendered::of(fig, (900, 600))?.write(&self.dir)?;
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

/// A motion as we find it: its spectrum with uncertainties, and its
/// section points per period when they repeat.
#[derive(Debug, Clone)]
struct Observed {
    spectrum: Spectrum,
    kind: MotionKind,
    points_per_period: Option<usize>,
}

impl Observed {
    fn text(&self) -> String {
        match (self.kind, self.points_per_period) {
            (MotionKind::Periodic, Some(p)) => format!("{p}-periodic"),
            (k, _) => k.to_string(),
        }
    }

    /// λk ± uk, largest first.
    fn exponents(&self) -> String {
        let u = self
            .spectrum
            .confidence
            .as_ref()
            .map(|c| c.uncertainty.clone());
        self.spectrum
            .exponents
            .iter()
            .enumerate()
            .map(|(k, &l)| pm(l, u.as_ref().map_or(f64::NAN, |u| u[k])))
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn differs_from(&self, claim: Claim) -> bool {
        if self.kind != claim.kind() {
            return true;
        }
        matches!((claim, self.points_per_period), (Claim::Periodic(Some(n)), Some(p)) if n != p)
    }
}

/// `+0.0102 ± 0.0021`, or `−∞`.
fn pm(l: f64, u: f64) -> String {
    if l.is_finite() {
        if u.is_finite() {
            format!("{l:+.4} ± {u:.4}")
        } else {
            format!("{l:+.4}")
        }
    } else {
        "−∞".into()
    }
}

/// Section points repeat when they agree to this (max norm): far above
/// the integration error at rtol 1e-10, far below the distance between
/// the points of a period-n orbit.
const REPEAT_TOLERANCE: f64 = 1e-6;
/// The same for the sweeps (rtol 1e-9, a transient of 1000 that may not
/// have settled a slowly contracting orbit fully).
const SWEEP_REPEAT_TOLERANCE: f64 = 1e-4;
/// How long each value of a sweep is recorded after its transient.
const SWEEP_RECORD: f64 = 10_000.0;

/// A reproduction under some readings into a directory: it keeps the
/// motions it has judged, so that Table 1 and Fig. 12 reuse those of
/// Figs. 6–9.
pub struct Session {
    dir: PathBuf,
    readings: Vec<Reading>,
    observed: HashMap<(Target, usize, Reading), Observed>,
}

impl Session {
    /// A session writing into `dir` under `readings` (each at most once,
    /// in the order given).
    ///
    /// # Errors
    /// [`Error::Setting`] (`reading`) for no reading.
    pub fn new(dir: &Path, readings: &[Reading]) -> Result<Session> {
        let mut list: Vec<Reading> = Vec::new();
        for r in readings {
            if !list.contains(r) {
                list.push(*r);
            }
        }
        if list.is_empty() {
            return Err(Error::setting("reading", "none", "physical, paper or both"));
        }
        Ok(Session {
            dir: dir.to_path_buf(),
            readings: list,
            observed: HashMap::new(),
        })
    }

    fn out(&self, reading: Option<Reading>) -> Result<Out> {
        let dir = match reading {
            Some(r) => self.dir.join(r.name()),
            None => self.dir.clone(),
        };
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, "create", e))?;
        Ok(Out {
            dir,
            files: Vec::new(),
        })
    }

    /// The motion of one variant of a phase case under a reading.
    fn observe(&mut self, target: Target, variant: usize, reading: Reading) -> Result<Observed> {
        if let Some(o) = self.observed.get(&(target, variant, reading)) {
            return Ok(o.clone());
        }
        let case = phase_case(target).expect("a phase figure");
        let (_, law, over, preset) = case.variants[variant];
        let spec = spec_of(case.set, case.x0, (law, over, preset), reading)?;
        let model = spec.model()?;
        let tol = (1e-10, 1e-13);
        let spectrum = spectrum_with_confidence(
            &model,
            &case.x0,
            case.kind_window,
            tol,
            1.0,
            Nearby::default(),
        )?;
        let kind = spectrum
            .confidence
            .as_ref()
            .map_or(MotionKind::Periodic, |c| c.kind);
        let settings = Settings {
            rtol: tol.0,
            atol: tol.1,
            t_end: case.kind_window.1,
            ..Settings::default()
        };
        let mut section =
            PoincareRecorder::new(&model, Section::MaxX1, case.kind_window.0, tol.0, tol.1);
        let mut sim = Simulator::new(model, &case.x0, 0.0, settings)?;
        sim.run(&mut section)?;
        let points: Vec<(f64, [f64; 4])> = section.points.iter().map(|p| (p.t, p.state)).collect();
        let points_per_period = if kind == MotionKind::Periodic {
            bifurcation::repeat_count(&points, REPEAT_TOLERANCE)
        } else {
            None
        };
        let o = Observed {
            spectrum,
            kind,
            points_per_period,
        };
        self.observed.insert((target, variant, reading), o.clone());
        Ok(o)
    }

    /// Reproduces one target under every reading of the session.
    ///
    /// # Errors
    /// [`Error`] for a failed computation or a file that cannot be
    /// written.
    pub fn run(&mut self, target: Target) -> Result<Reproduced> {
        let mut r = Reproduced {
            target: target.name().into(),
            readings: self.readings.clone(),
            files: Vec::new(),
            findings: Vec::new(),
            notes: Vec::new(),
        };
        match target {
            Target::Table1 => self.table1(&mut r)?,
            Target::Fig10 => self.sweep_figure(target, &mut r)?,
            Target::Fig11 => self.sweep_figure(target, &mut r)?,
            Target::Fig12 => {
                for reading in self.readings.clone() {
                    self.fig12(reading, &mut r)?;
                }
            }
            _ => {
                for reading in self.readings.clone() {
                    self.phase_figure(target, reading, &mut r)?;
                }
            }
        }
        Ok(r)
    }

    fn phase_figure(&mut self, target: Target, reading: Reading, r: &mut Reproduced) -> Result<()> {
        let case = phase_case(target).expect("a phase figure");
        let mut all = Vec::new();
        let mut table = Table::new();
        for (i, (label, law, over, preset)) in case.variants.iter().enumerate() {
            let spec = spec_of(case.set, case.x0, (*law, over, *preset), reading)?;
            let (traj, points) = trajectory(&spec, case.window, 0.01)?;
            let x1: Vec<f64> = traj.x.iter().map(|s| s[0]).collect();
            let x2: Vec<f64> = traj.x.iter().map(|s| s[1]).collect();
            let colour = if i == 0 {
                Colour::Measured
            } else {
                Colour::Other(i)
            };
            if case.time_history {
                all.push(Series::line(*label, colour, traj.t.clone(), x1.clone()));
            } else {
                all.push(Series::line(*label, colour, x1.clone(), x2.clone()));
                if !points.is_empty() {
                    all.push(Series::points(
                        format!("{label}: Poincaré (Eq. 5)"),
                        Colour::Simulated,
                        points.iter().map(|p| p[0]).collect::<Vec<_>>(),
                        points.iter().map(|p| p[1]).collect::<Vec<_>>(),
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
            let o = self.observe(target, i, reading)?;
            let subject = if case.variants.len() > 1 {
                format!("Fig. {} ({label})", case.figure)
            } else {
                format!("Fig. {}", case.figure)
            };
            r.findings.push(Finding {
                reading,
                subject,
                ours: o.text(),
                paper: case.paper.text(),
                differs: o.differs_from(case.paper),
                detail: format!(
                    "λ = {} over τ {}–{}",
                    o.exponents(),
                    case.kind_window.0,
                    case.kind_window.1
                ),
            });
        }
        let title = format!(
            "{} ({}), τ from {} to {}, {} reading",
            case.id,
            if case.time_history {
                "x1(τ)"
            } else {
                "(x1, x2)"
            },
            case.window.0,
            case.window.1,
            reading
        );
        let (xl, yl) = if case.time_history {
            ("τ", "x1")
        } else {
            ("x1", "x2")
        };
        let mut fig = Figure::new(case.id, title, xl, yl);
        fig.series = all;
        let mut out = self.out(Some(reading))?;
        out.figure(&fig)?;
        out.table(&format!("{}.csv", case.id), &table)?;
        r.files.extend(out.files);
        Ok(())
    }

    fn fig12(&mut self, reading: Reading, r: &mut Reproduced) -> Result<()> {
        let o = self.observe(Target::Fig9, 0, reading)?;
        let sp = &o.spectrum;
        let t: Vec<f64> = sp.history.iter().map(|h| h.0).collect();
        let mut table = Table::new().with("t", Column::F64(t.clone()));
        let mut fig = Figure::new(
            "fig12",
            format!("fig12: convergence of the Lyapunov exponents (Fig. 9 set, {reading} reading; λ4 = −∞)"),
            "τ",
            "λ",
        );
        for k in 0..3 {
            let l: Vec<f64> = sp.history.iter().map(|h| h.1[k]).collect();
            table = table.with(&format!("lambda{}", k + 1), Column::F64(l.clone()));
            fig = fig.line(format!("λ{}", k + 1), Colour::Other(k), t.clone(), l);
        }
        let mut out = self.out(Some(reading))?;
        out.table("fig12.csv", &table)?;
        out.figure(&fig)?;
        r.files.extend(out.files);
        r.findings.push(Finding {
            reading,
            subject: "Fig. 12 (the Fig. 9 set)".into(),
            ours: o.text(),
            paper: Claim::Chaotic.text(),
            differs: o.differs_from(Claim::Chaotic),
            detail: format!("λ = {}", o.exponents()),
        });
        Ok(())
    }

    fn table1(&mut self, r: &mut Reproduced) -> Result<()> {
        let mut md = String::from(
            "| Fig. | reading | λ1 | λ2 | λ3 | λ4 | τ·10³ | kind | paper λ1 | paper λ2 | paper λ3 | paper λ4 | paper kind |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        let mut figure = Vec::new();
        let mut reading_col = Vec::new();
        let mut kinds = Vec::new();
        let mut paper_kinds = Vec::new();
        let mut lambda: [Vec<f64>; 4] = Default::default();
        let mut unc: [Vec<f64>; 4] = Default::default();
        let mut paper_l: [Vec<f64>; 4] = Default::default();
        for (target, paper) in TABLE1 {
            let case = phase_case(target).expect("a phase figure");
            for reading in self.readings.clone() {
                let o = self.observe(target, 0, reading)?;
                let l = &o.spectrum.exponents;
                let u = o
                    .spectrum
                    .confidence
                    .as_ref()
                    .map_or(vec![f64::NAN; 4], |c| c.uncertainty.clone());
                let _ = writeln!(
                    md,
                    "| {} | {reading} | {} | {} | {} | {} | {}–{} | {} | {:+.4} | {:+.4} | {:+.4} | {:+.4} | {} |",
                    case.figure,
                    pm(l[0], u[0]),
                    pm(l[1], u[1]),
                    pm(l[2], u[2]),
                    pm(l[3], u[3]),
                    case.kind_window.0 / 1000.0,
                    case.kind_window.1 / 1000.0,
                    o.text(),
                    paper[0],
                    paper[1],
                    paper[2],
                    paper[3],
                    case.paper.text()
                );
                figure.push(case.figure.parse().unwrap_or(f64::NAN));
                reading_col.push(reading.name());
                for k in 0..4 {
                    lambda[k].push(l[k]);
                    unc[k].push(u[k]);
                    paper_l[k].push(paper[k]);
                }
                kinds.push(o.text());
                paper_kinds.push(case.paper.text());
                r.findings.push(Finding {
                    reading,
                    subject: format!("Table 1, Fig. {}", case.figure),
                    ours: o.text(),
                    paper: case.paper.text(),
                    differs: o.differs_from(case.paper),
                    detail: format!("λ = {}", o.exponents()),
                });
            }
        }
        md.push_str(
            "\nOurs: the variational equations with saltation matrices (MODEL.md's derived model), \
             under the physical reading (unilateral contact) and the paper's (bilateral: the normal \
             force may change sign). ± is the uncertainty max(spread over the last half of the \
             window, spread over 3 nearby initial states, 1/T); an exponent counts as zero \
             when its uncertainty includes zero; the kind: the exponent nearest zero is the flow \
             direction's, and of the others one positive makes it chaotic, one zero \
             quasi-periodic, none periodic. λ4 = −∞ because every slip → stick annihilates the \
             block's velocity perturbation, where the paper, estimating from a resampled time \
             series, reports a finite value.\n",
        );
        for f in r.differences() {
            let _ = writeln!(md, "\n- {} reading: {}", f.reading, f.text());
        }
        let mut t = Table::new()
            .with("figure", Column::F64(figure))
            .with("reading", Column::Str(reading_col));
        for (k, c) in lambda.into_iter().enumerate() {
            t = t.with(&format!("lambda{}", k + 1), Column::F64(c));
        }
        for (k, c) in unc.into_iter().enumerate() {
            t = t.with(&format!("uncertainty{}", k + 1), Column::F64(c));
        }
        t = t.with("kind", Column::Text(kinds));
        for (k, c) in paper_l.into_iter().enumerate() {
            t = t.with(&format!("paper_lambda{}", k + 1), Column::F64(c));
        }
        t = t.with("paper_kind", Column::Text(paper_kinds));
        let mut out = self.out(None)?;
        out.table("table1.csv", &t)?;
        out.bytes("table1.md", md.as_bytes())?;
        r.files.extend(out.files);
        Ok(())
    }

    fn sweep_figure(&mut self, target: Target, r: &mut Reproduced) -> Result<()> {
        let (id, set, law, x0, range) = match target {
            Target::Fig10 => (
                "fig10",
                FIG2,
                LawKind::Mu1,
                [0.0, 0.6, 0.0, 0.0],
                (2.72, 4.32, 1600),
            ),
            _ => (
                "fig11",
                FIG11,
                LawKind::Mu2,
                [0.0, 0.1, 0.0, 0.0],
                (2.83, 3.58, 750),
            ),
        };
        // Under the unilateral reading a run that never opens the contact
        // keeps N > 0 throughout, where both readings are the same vector
        // field: it is also the bilateral run (uniqueness of solutions),
        // so a sweep without any opening is computed once.
        let mut physical: Option<Vec<Row>> = None;
        for reading in self.readings.clone() {
            let rows = match (reading, &physical) {
                (Reading::Paper, Some(rows))
                    if rows
                        .iter()
                        .all(|row| row.failure.is_none() && row.contact_openings == 0) =>
                {
                    r.notes.push(format!(
                        "{id}: the contact never opens under the physical reading (N > 0 at every value), \
                         so the paper's reading is the same flow; computed once"
                    ));
                    rows.clone()
                }
                _ => {
                    let base = spec_of(set, x0, (law, &[], None), reading)?;
                    sweep_rows(&base, range, x0)?
                }
            };
            let mut out = self.out(Some(reading))?;
            write_sweep(&mut out, id, &rows, reading)?;
            r.files.extend(out.files);
            let runs = bifurcation::period_runs(&rows, SWEEP_REPEAT_TOLERANCE);
            let summary = describe_runs(&runs, (range.1 - range.0) / range.2 as f64);
            if target == Target::Fig10 {
                for (near, lo, hi) in [(3.1, 3.0, 3.2), (4.0, 3.9, 4.1)] {
                    let seen = periods_in(&rows, lo, hi);
                    r.findings.push(Finding {
                        reading,
                        subject: format!("Fig. 10 near α1 ≈ {near}"),
                        ours: seen_text(&seen),
                        paper: "a period tripling".into(),
                        differs: !seen.contains(&Periodicity::Period(3)),
                        detail: format!("over α1 ∈ [{lo}, {hi}]; the whole sweep: {summary}"),
                    });
                }
            } else {
                let seen = periods_in(&rows, 2.85, 2.95);
                r.findings.push(Finding {
                    reading,
                    subject: "Fig. 11 near α1 ≈ 2.9".into(),
                    ours: seen_text(&seen),
                    paper: "chaotic, after period doubling with decreasing α1".into(),
                    differs: !seen.contains(&Periodicity::Aperiodic),
                    detail: format!("over α1 ∈ [2.85, 2.95]; the whole sweep: {summary}"),
                });
                for w in [3.15, 3.05, 2.95] {
                    let seen = periods_in(&rows, w - 0.02, w + 0.02);
                    let periodic = seen.iter().any(|p| matches!(p, Periodicity::Period(_)));
                    r.findings.push(Finding {
                        reading,
                        subject: format!("Fig. 11 near α1 ≈ {w}"),
                        ours: seen_text(&seen),
                        paper: "a period-n window in chaos".into(),
                        differs: !(periodic && seen.contains(&Periodicity::Aperiodic)),
                        detail: format!("over α1 ∈ [{:.2}, {:.2}]", w - 0.02, w + 0.02),
                    });
                }
            }
            physical = physical.or((reading == Reading::Physical).then_some(rows));
        }
        Ok(())
    }
}

/// The distinct periodicities among the rows with values in [lo, hi], in
/// order of first appearance.
fn periods_in(rows: &[Row], lo: f64, hi: f64) -> Vec<Periodicity> {
    let mut seen = Vec::new();
    for row in rows
        .iter()
        .filter(|r| r.value >= lo - 1e-12 && r.value <= hi + 1e-12)
    {
        let p = row.periodicity(SWEEP_REPEAT_TOLERANCE);
        if !seen.contains(&p) {
            seen.push(p);
        }
    }
    seen
}

fn seen_text(seen: &[Periodicity]) -> String {
    if seen.is_empty() {
        return "no values".into();
    }
    let parts: Vec<String> = seen.iter().map(ToString::to_string).collect();
    if parts.len() == 1 {
        format!("{} only", parts[0])
    } else {
        parts.join(", ")
    }
}

/// The runs of a sweep in words, skipping runs of fewer than 3 values
/// (the jitter at a bifurcation) unless nothing else is left.
fn describe_runs(runs: &[bifurcation::PeriodRun], step: f64) -> String {
    let long: Vec<&bifurcation::PeriodRun> = runs.iter().filter(|r| r.values >= 3).collect();
    let shown: Vec<&bifurcation::PeriodRun> = if long.is_empty() {
        runs.iter().collect()
    } else {
        long
    };
    let decimals = if step.abs() >= 0.01 { 2 } else { 3 };
    shown
        .iter()
        .map(|r| {
            format!(
                "{} for α1 {:.*}–{:.*}",
                r.periodicity, decimals, r.from, decimals, r.to
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// The rows of a Fig. 10/11 sweep: α1 over the grid, restart mode, τ
/// 1000–11 000, the last 500 points of each value. The captions record
/// to τ = 51 000 and draw the last 500 points too; these span fewer than
/// 5000 time units (one crossing per oscillation, period ≈ 7), so 10 000
/// recorded time units give the same 500 points of the same attractor at
/// a fifth of the cost (`frictionlab bifurcation --record 50000` runs the
/// caption's window).
fn sweep_rows(
    base: &SimulateSpec,
    (from, to, steps): (f64, f64, usize),
    x0: [f64; 4],
) -> Result<Vec<Row>> {
    let sweep = Sweep {
        parameter: "alpha1".into(),
        values: bifurcation::grid(from, to, steps)?,
        mode: Mode::Restart,
        transient: 1000.0,
        record: SWEEP_RECORD,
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
    Ok(bifurcation::run(&sweep, &model_at, &|| {}))
}

/// The sweep's table and its diagram as the paper draws it: a dot per
/// section point, α1 on the x-axis, x1 on the y-axis.
fn write_sweep(out: &mut Out, id: &str, rows: &[Row], reading: Reading) -> Result<()> {
    let table = super::dynamics::sweep_table(rows, 4);
    let (mut px, mut py) = (Vec::new(), Vec::new());
    for r in rows {
        for (_, s) in &r.points {
            px.push(r.value);
            py.push(s[0]);
        }
    }
    let fig = Figure::new(
        id,
        format!(
            "{id}: maxima of x1 against α1 (the last 500 per value, τ 1000–{}), {reading} reading",
            1000.0 + SWEEP_RECORD
        ),
        "α1",
        "x1",
    )
    .push(Series {
        label: String::new(),
        kind: SeriesKind::Dots,
        colour: Colour::Other(2),
        x: px,
        y: py,
    });
    out.table(&format!("{id}.csv"), &table)?;
    out.figure(&fig)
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

/// Reproduces one target under `readings` into `dir` (a one-target
/// [`Session`]).
///
/// # Errors
/// [`Error`] for no reading, a failed computation or a file that cannot
/// be written.
pub fn reproduce(target: Target, readings: &[Reading], dir: &Path) -> Result<Reproduced> {
    Session::new(dir, readings)?.run(target)
}
