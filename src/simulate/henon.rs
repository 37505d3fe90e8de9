//! Hénon's landing on a guard's surface: a Runge–Kutta step in the
//! guard's value instead of time, which ends on the surface exactly.

use super::*;

impl Simulator {
    /// Hénon's classic landing from the step's start, when the guard
    /// approaches its surface there (value and rate `(g0, gd0)`); `None` if
    /// the step fails its error test or leaves the span `h` of the step.
    pub(super) fn henon_from_start(
        &mut self,
        guard: Guard,
        (g0, gd0): (f64, f64),
        phase: Phase,
        h: f64,
    ) -> Option<Landing> {
        if !(g0 > 0.0 && gd0 < 0.0) {
            return None;
        }
        let start = self.s;
        let (landed, err) = self.henon_land(guard, phase, (self.t, &start), -g0, h)?;
        (self.settings.fixed_step.is_some() || err <= 1.0).then_some(landed)
    }

    /// Hénon's landing from `start`, a dense-output state next to the
    /// surface (a step of size −g(start) in g, far below the tolerance's
    /// scale, so its error estimate is not consulted).
    pub(super) fn henon_from(
        &mut self,
        guard: Guard,
        phase: Phase,
        start: (f64, &State),
        h: f64,
    ) -> Result<Landing, SimError> {
        let gs = guard_level(&self.model, guard, start.1);
        match self.henon_land(guard, phase, start, -gs, h) {
            Some((landed, _err)) => Ok(landed),
            None => Err(SimError::EventLocation {
                t: self.t,
                guard: guard.name(),
            }),
        }
    }

    /// A Hénon step of size `dg` from `start` that must end inside the trial
    /// step `[t, t + h]`: the landed time and state with the guard's
    /// residual there, and the step's error norm.
    fn henon_land(
        &mut self,
        guard: Guard,
        phase: Phase,
        start: (f64, &State),
        dg: f64,
        h: f64,
    ) -> Option<(Landing, f64)> {
        let ((t, y), err) = self.henon_step(guard, phase, start, dg)?;
        let t0 = self.t;
        if !(t >= t0 - 1e-12 * h && t <= t0 + h * (1.0 + 1e-9)) {
            return None;
        }
        let residual = guard_level(&self.model, guard, &y);
        Some((((t, y), residual), err))
    }

    /// One Runge–Kutta step in the independent variable g, of size `dg`, on
    /// the state with time appended: `d(s, t)/dg = (f(s), 1)/ġ(s)`.
    fn henon_step(
        &mut self,
        guard: Guard,
        phase: Phase,
        start: (f64, &State),
        dg: f64,
    ) -> Option<((f64, State), f64)> {
        let (t0, x0) = start;
        if dg == 0.0 {
            return Some(((t0, *x0), 0.0));
        }
        let y0: Timed = [x0[0], x0[1], x0[2], x0[3], t0];
        let model = &self.model;
        let a = with_rhs!(model, phase, |f| {
            let mut fg = |y: &Timed| {
                let x = [y[0], y[1], y[2], y[3]];
                let fx = f(&x);
                let gd = guard_rate(model, guard, &x, &fx);
                let inv = 1.0 / gd;
                [fx[0] * inv, fx[1] * inv, fx[2] * inv, fx[3] * inv, inv]
            };
            let f0 = fg(&y0);
            if !f0.iter().all(|v| v.is_finite()) {
                return None;
            }
            self.rk_event.attempt(&mut fg, &y0, &f0, dg, self.tol)
        });
        let y = a.y_new;
        y.iter()
            .all(|v| v.is_finite())
            .then_some(((y[4], [y[0], y[1], y[2], y[3]]), a.error))
    }
}
