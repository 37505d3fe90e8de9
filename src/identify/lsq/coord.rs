//! The internal coordinates of every nonlinear fit (the back-solve's
//! branch fits and output error): a parameter θ = scale·clamp(x), or
//! θ = scale·exp(clamp(x)) for one that is positive and spans decades, so
//! that the solvers see coordinates of order one whatever the units.

/// Map from an internal coordinate x to a reported parameter θ:
/// θ = scale·clamp(x) or θ = scale·exp(clamp(x)).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Coord {
    pub(crate) log: bool,
    pub(crate) scale: f64,
    pub(crate) lo: f64,
    pub(crate) hi: f64,
}

impl Coord {
    pub(crate) fn linear(scale: f64) -> Coord {
        Coord {
            log: false,
            scale,
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
        }
    }

    /// A positive time constant of typical size `scale`, confined to
    /// `range` (factors of the scale).
    pub(crate) fn time_constant(scale: f64, range: [f64; 2]) -> Coord {
        Coord {
            log: true,
            scale,
            lo: range[0].ln(),
            hi: range[1].ln(),
        }
    }

    /// A linear coordinate confined to [lo, hi] (in units of `scale`).
    pub(crate) fn bounded(scale: f64, lo: f64, hi: f64) -> Coord {
        Coord {
            log: false,
            scale,
            lo,
            hi,
        }
    }

    /// A log coordinate confined to a factor `range` of `scale` either way.
    pub(crate) fn log(scale: f64, range: f64) -> Coord {
        let r = range.ln();
        Coord {
            log: true,
            scale,
            lo: -r,
            hi: r,
        }
    }

    pub(crate) fn theta(&self, x: f64) -> f64 {
        let c = x.clamp(self.lo, self.hi);
        if self.log {
            self.scale * c.exp()
        } else {
            self.scale * c
        }
    }

    /// The factor from [`Branch::value_log_grad`]'s derivative to ∂T/∂x:
    /// dθ/dx, or d ln θ/dx = 1 for a log coordinate; zero beyond the bounds
    /// (the clamp makes θ flat there).
    pub(crate) fn chain(&self, x: f64) -> f64 {
        if x < self.lo || x > self.hi {
            0.0
        } else if self.log {
            1.0
        } else {
            self.scale
        }
    }

    /// dθ/dx; zero beyond the bounds.
    pub(crate) fn dtheta(&self, x: f64) -> f64 {
        if x < self.lo || x > self.hi {
            0.0
        } else if self.log {
            self.scale * x.exp()
        } else {
            self.scale
        }
    }

    pub(crate) fn internal(&self, theta: f64) -> f64 {
        let x = if self.log {
            (theta / self.scale).ln()
        } else {
            theta / self.scale
        };
        if x.is_nan() {
            0.0
        } else {
            x.clamp(self.lo, self.hi)
        }
    }

    pub(crate) fn at_bound(&self, x: f64) -> Option<&'static str> {
        let tol = 1e-9 * (1.0 + x.abs());
        if x <= self.lo + tol {
            Some("lower")
        } else if x >= self.hi - tol {
            Some("upper")
        } else {
            None
        }
    }
}
