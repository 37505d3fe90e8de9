//! Poincaré sections: a sink that records where the trajectory crosses a
//! section, each crossing landed on the section with Hénon's method.
//!
//! The seed's Eq. 5 takes the local maxima of x1 (or of y1) and records the
//! other body's state there: a maximum of x1 is where x2 = ẋ1 falls through
//! zero, so it is the section g = x2 = 0 crossed downwards. Any hyperplane
//! n·s = c, crossed in either or both directions, is a section too.
//!
//! Landing (Hénon 1982): when a step of the simulation carries g across
//! zero, the crossing is found by integrating the flow with g as the
//! independent variable, ds/dg = f(s)/ġ(s), dt/dg = 1/ġ(s), from the step's
//! start over Δg = −g(start), so that the last step lands on g = 0 to
//! round-off. A step that fails its error test is split into smaller steps
//! in g.

use serde::Serialize;

use crate::model::Model;
use crate::simulate::rk::{Dop853, Tolerances};
use crate::simulate::{phase_rhs, Phase, Segment, Sink, State};

/// The surface of a section and the direction of crossing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Section {
    /// Local maxima of x1: x2 falls through zero (Eq. 5, block).
    MaxX1,
    /// Local maxima of y1: y2 falls through zero (Eq. 5, angle body).
    MaxY1,
    /// n·s = c; `direction` +1 counts crossings with n·ṡ > 0, −1 with
    /// n·ṡ < 0, 0 both.
    Hyperplane {
        normal: [f64; 4],
        offset: f64,
        direction: i8,
    },
}

impl std::str::FromStr for Section {
    type Err = super::AnalysisError;

    /// `max-x1`, `max-y1` or `plane:N1,N2,N3,N4,C[,up|down|both]`.
    fn from_str(text: &str) -> Result<Section, Self::Err> {
        let bad = |why: String| super::AnalysisError::Section {
            text: text.to_string(),
            why,
        };
        match text {
            "max-x1" => return Ok(Section::MaxX1),
            "max-y1" => return Ok(Section::MaxY1),
            _ => {}
        }
        let Some(rest) = text.strip_prefix("plane:") else {
            return Err(bad(
                "expected max-x1, max-y1 or plane:N1,N2,N3,N4,C[,up|down|both]".into(),
            ));
        };
        let parts: Vec<&str> = rest.split(',').map(str::trim).collect();
        if !(5..=6).contains(&parts.len()) {
            return Err(bad(
                "a plane needs four normal components and an offset".into()
            ));
        }
        let mut v = [0.0; 5];
        for (slot, p) in v.iter_mut().zip(&parts) {
            *slot = p
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(format!("`{p}` is not a finite number")))?;
        }
        let normal = [v[0], v[1], v[2], v[3]];
        if normal.iter().all(|&n| n == 0.0) {
            return Err(bad("the normal is zero".into()));
        }
        let direction = match parts.get(5).copied() {
            None | Some("both") => 0,
            Some("up") => 1,
            Some("down") => -1,
            Some(other) => {
                return Err(bad(format!(
                    "direction `{other}`: expected up, down or both"
                )))
            }
        };
        Ok(Section::Hyperplane {
            normal,
            offset: v[4],
            direction,
        })
    }
}

impl Section {
    /// The signed distance g whose zero is the section, oriented so that a
    /// counted crossing goes from g > 0 to g < 0 (both signs for a
    /// two-way hyperplane).
    fn normal(&self) -> ([f64; 4], f64, i8) {
        match *self {
            Section::MaxX1 => ([0.0, 1.0, 0.0, 0.0], 0.0, -1),
            Section::MaxY1 => ([0.0, 0.0, 0.0, 1.0], 0.0, -1),
            Section::Hyperplane {
                normal,
                offset,
                direction,
            } => (normal, offset, direction),
        }
    }

    /// n·s − c.
    pub fn value(&self, s: &State) -> f64 {
        let (n, c, _) = self.normal();
        n[0] * s[0] + n[1] * s[1] + n[2] * s[2] + n[3] * s[3] - c
    }

    /// Whether a crossing from `g0` to `g1` counts.
    fn counts(&self, g0: f64, g1: f64) -> bool {
        let (_, _, direction) = self.normal();
        let down = g0 > 0.0 && g1 <= 0.0;
        let up = g0 < 0.0 && g1 >= 0.0;
        match direction {
            d if d < 0 => down,
            d if d > 0 => up,
            _ => down || up,
        }
    }
}

/// One crossing: time, state and phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Crossing {
    pub t: f64,
    pub state: [f64; 4],
    pub phase: Phase,
    /// |g| at the landed state, before nothing: how far from the section
    /// Hénon's step ended (round-off when all is well).
    pub residual: f64,
}

/// Records the crossings of `section` from `t_start` on.
#[derive(Debug, Clone)]
pub struct PoincareRecorder {
    pub section: Section,
    pub t_start: f64,
    pub points: Vec<Crossing>,
    /// Crossings whose landing failed (a tangency): skipped, counted.
    pub failed: usize,
    model: Model,
    rk: Dop853<5>,
    tol: Tolerances,
}

impl PoincareRecorder {
    /// A recorder for `model`'s flow; landings use `rtol`/`atol`.
    pub fn new(model: &Model, section: Section, t_start: f64, rtol: f64, atol: f64) -> Self {
        PoincareRecorder {
            section,
            t_start,
            points: Vec::new(),
            failed: 0,
            model: model.clone(),
            // The error norm covers the state and the time.
            rk: Dop853::new(5),
            tol: Tolerances { rtol, atol },
        }
    }

    /// Hénon's landing from `(t0, s0)` in `phase` over Δg = −g0, in at most
    /// 64 pieces.
    fn land(&mut self, phase: Phase, t0: f64, s0: &State, g0: f64) -> Option<(f64, State)> {
        let (n, _, _) = self.section.normal();
        let model = &self.model;
        let mut fg = |y: &[f64; 5]| {
            let x = [y[0], y[1], y[2], y[3]];
            let f = phase_rhs(model, phase, &x);
            let gdot = n[0] * f[0] + n[1] * f[1] + n[2] * f[2] + n[3] * f[3];
            let inv = 1.0 / gdot;
            [f[0] * inv, f[1] * inv, f[2] * inv, f[3] * inv, inv]
        };
        let mut y = [s0[0], s0[1], s0[2], s0[3], t0];
        let mut rest = -g0;
        let mut dg = rest;
        let mut pieces = 0;
        while rest != 0.0 {
            if pieces > 64 {
                return None;
            }
            let f0 = fg(&y);
            if !f0.iter().all(|v| v.is_finite()) {
                return None;
            }
            let a = self.rk.attempt(&mut fg, &y, &f0, dg, self.tol);
            if a.error <= 1.0 && a.y_new.iter().all(|v| v.is_finite()) {
                y = a.y_new;
                rest -= dg;
                // The last piece lands exactly: Δg sums to −g0.
                dg = if dg.abs() >= rest.abs() { rest } else { dg };
                pieces += 1;
            } else {
                dg *= 0.25;
                pieces += 1;
            }
        }
        Some((y[4], [y[0], y[1], y[2], y[3]]))
    }
}

impl Sink for PoincareRecorder {
    fn segment(&mut self, s: &Segment<'_>) {
        if s.t1 < self.t_start || s.t1 <= s.t0 {
            return;
        }
        let g0 = self.section.value(&s.start);
        let g1 = self.section.value(&s.end);
        if !self.section.counts(g0, g1) {
            return;
        }
        match self.land(s.phase, s.t0, &s.start, g0) {
            Some((t, state))
                if t >= self.t_start && t >= s.t0 && t <= s.t1 + 1e-9 * (s.t1 - s.t0) =>
            {
                let residual = self.section.value(&state).abs();
                self.points.push(Crossing {
                    t,
                    state,
                    phase: s.phase,
                    residual,
                });
            }
            Some(_) => {}
            None => self.failed += 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::{Settings, Simulator, TrajectoryRecorder};

    fn fig4() -> Model {
        crate::analysis::fig4_model()
    }

    fn run(
        model: &Model,
        section: Section,
        t_start: f64,
        t_end: f64,
        rtol: f64,
    ) -> PoincareRecorder {
        let settings = Settings {
            rtol,
            atol: 1e-3 * rtol,
            t_end,
            ..Settings::default()
        };
        let mut sim =
            Simulator::new(model.clone(), &[0.0, -0.1, -0.1, -0.1], 0.0, settings).unwrap();
        let mut rec = PoincareRecorder::new(model, section, t_start, rtol, 1e-3 * rtol);
        sim.run(&mut rec).unwrap();
        rec
    }

    #[test]
    fn maxima_of_x1_land_on_the_section_and_are_maxima() {
        let model = fig4();
        let rec = run(&model, Section::MaxX1, 100.0, 400.0, 1e-10);
        assert!(rec.points.len() > 10, "{} points", rec.points.len());
        assert_eq!(rec.failed, 0);
        for p in &rec.points {
            // On the section to round-off: Hénon's last step lands there.
            assert!(p.residual < 1e-13, "residual {}", p.residual);
            // A maximum: x2 falls through zero, so ẋ2 < 0 there.
            let f = phase_rhs(&model, p.phase, &p.state);
            assert!(f[1] < 0.0);
        }
    }

    #[test]
    fn crossings_agree_with_a_root_of_the_dense_output() {
        // An independent route: bisect x2 on the trajectory recorded on a
        // fine grid by dense output, then compare x1 at the maxima. The
        // dense output is 7th order and the trajectory at rtol 1e-11 is
        // accurate to ~1e-10, so the two agree to 1e-8.
        let model = fig4();
        let settings = Settings {
            rtol: 1e-11,
            atol: 1e-14,
            t_end: 200.0,
            ..Settings::default()
        };
        let mut sim =
            Simulator::new(model.clone(), &[0.0, -0.1, -0.1, -0.1], 0.0, settings).unwrap();
        let mut rec = PoincareRecorder::new(&model, Section::MaxX1, 50.0, 1e-11, 1e-14);
        let mut traj = TrajectoryRecorder::uniform(50.0, 1e-3);
        sim.run(&mut (&mut rec, &mut traj)).unwrap();
        let mut found = 0;
        for w in 1..traj.len() {
            let (a, b) = (traj.x[w - 1], traj.x[w]);
            if a[1] > 0.0 && b[1] <= 0.0 {
                // Linear interpolation in a 1e-3 grid: x1 is at a maximum
                // there, so its error is second order, ~ (1e-3)²·|ẍ1|.
                let u = a[1] / (a[1] - b[1]);
                let t = traj.t[w - 1] + u * 1e-3;
                let x1 = a[0] + u * (b[0] - a[0]);
                let p = rec
                    .points
                    .iter()
                    .min_by(|p, q| (p.t - t).abs().total_cmp(&(q.t - t).abs()))
                    .unwrap();
                assert!((p.t - t).abs() < 1e-6, "t {} vs {t}", p.t);
                assert!((p.state[0] - x1).abs() < 1e-6, "x1 {} vs {x1}", p.state[0]);
                found += 1;
            }
        }
        assert_eq!(found, rec.points.len());
    }

    #[test]
    fn points_of_a_periodic_orbit_repeat_to_1e10() {
        // After a long transient the Fig. 4 orbit is periodic: its section
        // points repeat with the orbit's period (in crossings) to 1e-10.
        let model = fig4();
        let rec = run(&model, Section::MaxX1, 3000.0, 3500.0, 1e-12);
        let pts: Vec<[f64; 4]> = rec.points.iter().map(|p| p.state).collect();
        assert!(pts.len() > 20);
        let dist = |a: &[f64; 4], b: &[f64; 4]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        };
        let period = (1..10)
            .find(|&p| dist(&pts[0], &pts[p]) < 1e-8)
            .expect("a periodic orbit");
        for i in 0..pts.len() - period {
            let d = dist(&pts[i], &pts[i + period]);
            assert!(d < 1e-10, "point {i}: {d:e} (period {period})");
        }
    }

    #[test]
    fn a_hyperplane_counts_its_directions() {
        let model = fig4();
        let plane = |direction| Section::Hyperplane {
            normal: [1.0, 0.0, 0.0, 0.0],
            offset: 0.5,
            direction,
        };
        let up = run(&model, plane(1), 100.0, 300.0, 1e-10).points;
        let down = run(&model, plane(-1), 100.0, 300.0, 1e-10).points;
        let both = run(&model, plane(0), 100.0, 300.0, 1e-10).points;
        assert!(!up.is_empty());
        assert_eq!(both.len(), up.len() + down.len());
        // Up and down alternate on a closed orbit.
        assert!((up.len() as i64 - down.len() as i64).abs() <= 1);
        for p in &both {
            assert!((p.state[0] - 0.5).abs() < 1e-13);
        }
    }
}
