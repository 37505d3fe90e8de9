//! The fixed part of the fit: internal coordinates of the branches, the
//! recordings and cycles in nondimensional units, and one cycle's
//! simulation and residuals.

use super::*;
pub(super) use crate::identify::lsq::Coord;
use crate::model::form::Role;
use crate::model::laws::{FrictionLaw, Kinetic, Law, StickBand};

// ---------------------------------------------------------------------------
// Internal coordinates
// ---------------------------------------------------------------------------

/// The coordinates of `form`'s fitted parameters: `ts` the signed starting
/// static value, `v` the observed slip-speed scale.
pub(super) fn coords(form: Form, ts: f64, v: f64) -> Vec<Coord> {
    let f = ts.abs();
    let static_value = Coord::log(ts, STATIC_RANGE);
    let level = Coord::bounded(ts, 0.0, FORCE_RANGE);
    let amplitude = Coord::bounded(f, -FORCE_RANGE, FORCE_RANGE);
    let speed = Coord::log(v, TIME_CONSTANT_RANGE);
    form.fitted_specs()
        .iter()
        .map(|spec| match spec.role {
            Role::Static => static_value,
            Role::Level => level,
            Role::Amplitude => amplitude,
            Role::DecaySpeed => speed,
            Role::Shape => Coord::time_constant(1.0, crate::model::form::SHAPE_RANGE),
            Role::PoleRate => Coord::bounded(1.0 / v, MIN_GAMMA_VMAX, TIME_CONSTANT_RANGE),
            Role::Slope => Coord::bounded(f / v, -TIME_CONSTANT_RANGE, TIME_CONSTANT_RANGE),
            Role::Fixed(_) => Coord::bounded(f, -FORCE_RANGE, FORCE_RANGE),
        })
        .collect()
}

// ---------------------------------------------------------------------------
// The problem
// ---------------------------------------------------------------------------

/// A free branch: its slip direction, form, fixed parameters, coordinates
/// and where its parameters sit in the global vector.
#[derive(Debug, Clone)]
pub(super) struct Free {
    pub(super) slip: Direction,
    pub(super) form: Form,
    pub(super) fixed: Vec<f64>,
    pub(super) coords: Vec<Coord>,
    pub(super) offset: usize,
}

impl Free {
    pub(super) fn branch(&self, u: &[f64]) -> Branch {
        let theta: Vec<f64> = self
            .coords
            .iter()
            .zip(&u[self.offset..])
            .map(|(c, &x)| c.theta(x))
            .collect();
        Branch::from_slices(self.form, &theta, &self.fixed)
            .expect("the coordinates match the form's fitted parameters")
    }
}

pub(super) fn direction(slip: Direction) -> &'static str {
    match slip {
        Direction::Positive => "positive",
        Direction::Negative => "negative",
    }
}

/// A cycle in nondimensional units.
#[derive(Debug, Clone, Copy)]
pub(super) struct CycleNd {
    /// Its recording, and its index among the recording's cycles.
    pub(super) rec: usize,
    pub(super) index: usize,
    pub(super) start: usize,
    pub(super) end: usize,
    /// x1, x2 (= vb), y1, y2 as measured.
    pub(super) state: [f64; 4],
    /// The measured breakaway force (nondimensional), when given.
    pub(super) breakaway: Option<f64>,
}

/// One simulated cycle.
#[derive(Debug, Clone)]
pub(super) struct CycleSim {
    /// Weighted, scaled residuals of the counted samples: x then (two-dof)
    /// y, sample by sample.
    pub(super) residuals: Vec<f64>,
    pub(super) x_m: Vec<f64>,
    pub(super) y_m: Vec<f64>,
    /// Per direction (positive, negative): smallest and largest slip speed
    /// at the samples, m/s; `None` when the cycle never slips that way.
    pub(super) speeds: [Option<[f64; 2]>; 2],
}

/// Why a cycle could not be simulated.
#[derive(Debug, Clone)]
pub(super) enum CycleFailure {
    Simulation(SimError),
    /// The parameters do not make a valid model.
    Model(ModelError),
    Short {
        got: usize,
        expected: usize,
    },
}

impl std::fmt::Display for CycleFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CycleFailure::Simulation(e) => write!(f, "{e}"),
            CycleFailure::Model(e) => write!(f, "{e}"),
            CycleFailure::Short { got, expected } => {
                write!(f, "the simulation gave {got} of {expected} samples")
            }
        }
    }
}

pub(super) type SimResult = Result<CycleSim, CycleFailure>;

/// One recording, fixed during the fit.
pub(super) struct Rec<'a> {
    /// The nondimensional parameters (only `vb` differs between
    /// recordings).
    pub(super) params: Params,
    /// Belt speed, m/s, and in units of the rig's speed scale.
    pub(super) belt_speed: f64,
    pub(super) vb: f64,
    pub(super) dt_tau: f64,
    pub(super) x: &'a [f64],
    pub(super) y: Option<&'a [f64]>,
    pub(super) counted: Option<&'a [bool]>,
    /// Noise levels estimated from the data, m.
    pub(super) x_noise: Option<f64>,
    pub(super) y_noise: Option<f64>,
    /// √weight of the x residuals (σx of the first recording over this
    /// one's) and of the y residuals (σx of the first over this one's σy).
    pub(super) x_weight: f64,
    pub(super) y_weight: f64,
    /// Its cycles' indices in [`Problem::cycles`].
    pub(super) cycles: std::ops::Range<usize>,
}

/// Everything fixed during the fit.
pub(super) struct Problem<'a> {
    pub(super) kind: RigKind,
    /// Metres per unit of x1, m/s per unit of x2, N per unit of T (the
    /// same for every recording: the scales do not involve the belt).
    pub(super) length: f64,
    pub(super) speed: f64,
    pub(super) force: f64,
    pub(super) recs: Vec<Rec<'a>>,
    /// Every recording's cycles, recording by recording.
    pub(super) cycles: Vec<CycleNd>,
    pub(super) roles: [BranchRole; 2],
    pub(super) free: Vec<Free>,
    /// Global parameters (all free branches).
    pub(super) p: usize,
    /// Nuisances per cycle: the restart's (`qr`: 0, 1 or 3), then the
    /// log of the cycle's static factor when `static_per_cycle`.
    pub(super) q: usize,
    pub(super) qr: usize,
    pub(super) static_per_cycle: bool,
    /// With `static_per_cycle`, the static limits the cycles' factors
    /// scale (nondimensional, [lower, upper]: the negative and the
    /// positive): the mean measured breakaway of each direction, else the
    /// starting law's static value. Fixed during the fit, so that a
    /// cycle's limit does not move with the law's curve.
    pub(super) static_base: [f64; 2],
    pub(super) rtol: f64,
}

/// The law of a positive and a negative branch, a missing one the other
/// mirrored (one is always given: [`BranchRole::Mirror`] is refused for
/// both).
pub(super) fn completed(positive: Option<Branch>, negative: Option<Branch>) -> Asymmetric {
    let positive = positive.unwrap_or_else(|| negative.expect("one branch is given").mirrored());
    let negative = negative.unwrap_or_else(|| positive.mirrored());
    Asymmetric::new(positive, negative)
}

/// One model per recording (they differ in the belt speed).
pub(super) type Models = Vec<Model>;

impl Problem<'_> {
    /// The internal coordinate of global parameter `j`.
    pub(super) fn coord(&self, j: usize) -> Coord {
        self.free
            .iter()
            .find(|f| j >= f.offset && j < f.offset + f.coords.len())
            .map(|f| f.coords[j - f.offset])
            .expect("every global parameter belongs to a free branch")
    }

    pub(super) fn dim(&self) -> usize {
        if self.kind.has_angle_body() {
            4
        } else {
            2
        }
    }

    /// The law (physical units) at the global parameters u.
    pub(super) fn law(&self, u: &[f64]) -> Asymmetric {
        let mut got: [Option<Branch>; 2] = [None, None];
        for (i, role) in self.roles.iter().enumerate() {
            got[i] = match role {
                BranchRole::Fixed(b) => Some(*b),
                BranchRole::Free(_) => {
                    let slip = if i == 0 {
                        Direction::Positive
                    } else {
                        Direction::Negative
                    };
                    self.free
                        .iter()
                        .find(|f| f.slip == slip)
                        .map(|f| f.branch(u))
                }
                BranchRole::Mirror => None,
            };
        }
        completed(got[0], got[1])
    }

    /// The models of `law` (physical units), one per recording.
    pub(super) fn model(&self, law: &Asymmetric) -> Result<Models, ModelError> {
        let nondim = law.scaled(self.force, self.speed);
        nondim.validate()?;
        self.recs
            .iter()
            .map(|r| {
                Model::with_law(
                    r.params,
                    nondim,
                    self.kind,
                    Conventions::Derived,
                    Contact::Unilateral,
                )
            })
            .collect()
    }

    /// The nondimensional restart state of cycle c with nuisances w.
    pub(super) fn restart(&self, c: usize, w: &[f64]) -> [f64; 4] {
        let mut s = self.cycles[c].state;
        s[1] = self.recs[self.cycles[c].rec].vb;
        match self.qr {
            1 => s[0] += w[0],
            3 => {
                s[0] += w[0];
                s[2] += w[1];
                s[3] += w[2];
            }
            _ => {}
        }
        s
    }

    pub(super) fn is_counted(&self, rec: usize, k: usize) -> bool {
        self.recs[rec].counted.is_none_or(|m| m[k])
    }

    /// Cycle c as messages name it: by its index and first sample, and by
    /// its recording when there are several.
    pub(super) fn cycle_name(&self, c: usize) -> String {
        let cy = self.cycles[c];
        if self.recs.len() > 1 {
            format!(
                "recording {}, cycle {} (sample {})",
                cy.rec, cy.index, cy.start
            )
        } else {
            format!("cycle {} (sample {})", cy.index, cy.start)
        }
    }

    /// The static factor of a cycle with nuisances w (1 unless the static
    /// limit is fitted per cycle).
    pub(super) fn static_factor(&self, w: &[f64]) -> f64 {
        if self.static_per_cycle {
            w[self.qr].exp()
        } else {
            1.0
        }
    }

    /// The stick band of a cycle with nuisances w when the static limit
    /// is fitted per cycle ([`Problem::static_base`] times its factor,
    /// nondimensional), else `None` (the law's own).
    pub(super) fn cycle_band(&self, w: &[f64]) -> Option<[f64; 2]> {
        self.static_per_cycle.then(|| {
            let f = self.static_factor(w);
            [f * self.static_base[0], f * self.static_base[1]]
        })
    }

    /// A cycle's signed static limit in N, the direction `negative` or
    /// not, when the static limit is fitted per cycle.
    pub(super) fn cycle_limit_n(&self, w: &[f64], negative: bool) -> Option<f64> {
        self.cycle_band(w)
            .map(|b| self.force * if negative { b[0] } else { b[1] })
    }

    /// Simulates cycle c under its recording's model of `models` with
    /// nuisances w.
    pub(super) fn simulate(&self, models: &Models, c: usize, w: &[f64]) -> SimResult {
        let cy = self.cycles[c];
        let rec = &self.recs[cy.rec];
        let n = cy.end - cy.start;
        let settings = Settings {
            rtol: self.rtol,
            atol: 1e-3 * self.rtol,
            t_end: (n - 1) as f64 * rec.dt_tau,
            // Guards sampled finer than the grid, as `compare` does; on a
            // block-only rig the guards are monotone in stick (the force
            // needed grows linearly) and one-signed in slip, so steps of a
            // few samples cannot miss a crossing, and stick is then cheap.
            max_step: rec.dt_tau.clamp(1e-3, 1.0) * if rec.y.is_some() { 1.0 } else { 8.0 },
            max_steps: Some(200 * n as u64 + 10_000),
            ..Settings::default()
        };
        let s0 = self.restart(c, w);
        let model = with_static(&models[cy.rec], self.cycle_band(w));
        let mut sim = Simulator::new(model, &s0[..self.dim()], 0.0, settings)
            .map_err(CycleFailure::Simulation)?;
        let mut recorder = TrajectoryRecorder::uniform(0.0, rec.dt_tau);
        sim.run(&mut recorder).map_err(CycleFailure::Simulation)?;
        recorder.finish(sim.time(), sim.state(), sim.phase());
        if recorder.len() < n {
            return Err(CycleFailure::Short {
                got: recorder.len(),
                expected: n,
            });
        }
        let two_dof = rec.y.is_some();
        let mut residuals = Vec::with_capacity(if two_dof { 2 * n } else { n });
        let mut x_m = Vec::with_capacity(n);
        let mut y_m = Vec::with_capacity(if two_dof { n } else { 0 });
        let mut speeds: [Option<[f64; 2]>; 2] = [None, None];
        for i in 0..n {
            let s = recorder.x[i];
            let k = cy.start + i;
            let xs = s[0] * self.length;
            x_m.push(xs);
            let ys = s[2] * self.length;
            if two_dof {
                y_m.push(ys);
            }
            if self.is_counted(cy.rec, k) {
                residuals.push(rec.x_weight * (xs - rec.x[k]) / self.length);
                if let Some(y) = rec.y {
                    residuals.push(rec.y_weight * (ys - y[k]) / self.length);
                }
            }
            let d = match recorder.phase[i] {
                Phase::SlipPositive => 0,
                Phase::SlipNegative => 1,
                _ => continue,
            };
            let v = (rec.vb - s[1]).abs() * self.speed;
            let r = speeds[d].get_or_insert([v, v]);
            r[0] = r[0].min(v);
            r[1] = r[1].max(v);
        }
        Ok(CycleSim {
            residuals,
            x_m,
            y_m,
            speeds,
        })
    }

    /// Runs `tasks` (cycle, model index, nuisances) in parallel.
    pub(super) fn run(
        &self,
        models: &[Models],
        tasks: &[(usize, usize, [f64; NUISANCES])],
    ) -> Vec<SimResult> {
        tasks
            .par_iter()
            .map(|&(c, m, w)| self.simulate(&models[m], c, &w))
            .collect()
    }
}

/// ½‖r‖² of the active cycles; +∞ when one failed.
pub(super) fn cost_of(results: &[SimResult]) -> f64 {
    let mut sum = 0.0;
    for r in results {
        match r {
            Ok(sim) => sum += sim.residuals.iter().map(|v| v * v).sum::<f64>(),
            Err(_) => return f64::INFINITY,
        }
    }
    let c = 0.5 * sum;
    if c.is_finite() {
        c
    } else {
        f64::INFINITY
    }
}

/// The noise of a signal from its third differences, robustly (median
/// absolute deviation): for white noise of level σ,
/// x[k+2] − 3x[k+1] + 3x[k] − x[k−1] has variance 20σ², and the smooth
/// motion adds only x‴·dt³ (second differences leave ẍ·dt², which for the
/// angle body at 1 kHz is as large as the noise); the few samples around
/// events, where x‴ jumps, the median ignores. `None` for fewer than 10
/// usable samples or zero.
pub(super) fn noise_level(v: &[f64], counted: Option<&[bool]>, cycles: &[CycleNd]) -> Option<f64> {
    let ok = |k: usize| counted.is_none_or(|m| m[k]);
    let mut d3 = Vec::new();
    for c in cycles {
        for k in c.start + 1..c.end.saturating_sub(2) {
            if ok(k - 1) && ok(k) && ok(k + 1) && ok(k + 2) {
                d3.push(v[k + 2] - 3.0 * v[k + 1] + 3.0 * v[k] - v[k - 1]);
            }
        }
    }
    let mut d2 = d3;
    if d2.len() < 10 {
        return None;
    }
    let median = |x: &mut Vec<f64>| {
        x.sort_by(f64::total_cmp);
        x[x.len() / 2]
    };
    let m = median(&mut d2);
    let mut dev: Vec<f64> = d2.iter().map(|d| (d - m).abs()).collect();
    let mad = median(&mut dev);
    let sigma = 1.4826 * mad / 20f64.sqrt();
    (sigma.is_finite() && sigma > 0.0).then_some(sigma)
}

/// A law with a stick band of its own (constant, nondimensional) and
/// another's kinetic part: the static limit of one stick when it varies
/// from stick to stick (as the virtual rig's `static_spread` makes it),
/// apart from the kinetic curve the slips follow.
#[derive(Debug)]
pub(super) struct CycleStatic {
    pub(super) law: Law,
    /// [lower, upper].
    pub(super) band: [f64; 2],
}

impl FrictionLaw for CycleStatic {
    fn name(&self) -> &'static str {
        self.law.name()
    }
    fn kinetic(&self, slip: Direction, speed: f64, normal: f64) -> Kinetic {
        self.law.kinetic(slip, speed, normal)
    }
    fn stick_band(&self, _normal: f64) -> StickBand {
        StickBand {
            lower: self.band[0],
            upper: self.band[1],
            d_lower_d_normal: 0.0,
            d_upper_d_normal: 0.0,
        }
    }
}

/// `model` with the stick band `band` (a copy of it when `None`).
pub(super) fn with_static(model: &Model, band: Option<[f64; 2]>) -> Model {
    let Some(band) = band else {
        return model.clone();
    };
    Model {
        law: Law::Custom(std::sync::Arc::new(CycleStatic {
            law: model.law.clone(),
            band,
        })),
        ..model.clone()
    }
}
