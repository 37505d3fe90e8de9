//! A dynamic friction law on a spring–slider, in physical units: a block
//! of mass m pulled through a spring of stiffness k by a load point moving
//! at a piecewise-constant speed ([`Protocol`]: constant speed, velocity
//! steps, slide-hold-slide), with a law whose equations are a smooth ODE
//! ([`DynamicLaw::rates`]: LuGre):
//!
//! ```text
//! ds/dt = v_lp − v                     (s: the spring's stretch)
//! m·dv/dt = k·s − F
//! dz/dt = v − σ0·|v|·z/g(v),   F = σ0·z + σ1·dz/dt + σ2·v
//! ```
//!
//! The block starts at rest with the spring relaxed and the bristles
//! unloaded. The bristles make the system stiff (σ0 up to 10⁸ N/m: time
//! constants of microseconds beside a period of seconds), so it is
//! integrated by the Rosenbrock method of [`super::rosenbrock`] with the
//! exact Jacobian, segment by segment. There is no stick phase: a stuck
//! block creeps at the bristles' rate, as LuGre says it does. Dahl and GMS
//! are rate-independent hysteresis with corners (GMS switches elements):
//! they are refused here, and simulated along a measured motion instead
//! ([`crate::model::dynamic::DynamicLaw::force_along`]).

use nalgebra::{SMatrix, SVector};

use super::rosenbrock::{integrate, Progress, Stiff, Tolerance, Work};
use super::rsf::Protocol;
use crate::model::dynamic::DynamicLaw;
use crate::table::{Column, Table};

/// Why a run could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicSimError {
    #[error("law: {0}")]
    Law(String),
    #[error("`{name}` = {value}: expected {expected}")]
    Setting {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    #[error("protocol: {0}")]
    Protocol(String),
    #[error("the integration failed: {0}")]
    Integration(#[from] super::rosenbrock::StiffError),
}

/// The spring–slider.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringSlider {
    pub mass_kg: f64,
    pub stiffness_n_per_m: f64,
}

/// A run's output, one entry per sample.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DynamicRun {
    pub t_s: Vec<f64>,
    pub load_point_m: Vec<f64>,
    /// The block's position from its start.
    pub slip_m: Vec<f64>,
    pub v_m_per_s: Vec<f64>,
    pub friction_n: Vec<f64>,
    /// The bristles' deflection.
    pub z_m: Vec<f64>,
    pub work: Work,
}

impl DynamicRun {
    /// The run as a table: `t_s`, `load_point_m`, `slip_m`, `v_m_per_s`,
    /// `friction_n`, `z_m`.
    pub fn into_table(self) -> Table {
        Table::new()
            .with("t_s", Column::F64(self.t_s))
            .with("load_point_m", Column::F64(self.load_point_m))
            .with("slip_m", Column::F64(self.slip_m))
            .with("v_m_per_s", Column::F64(self.v_m_per_s))
            .with("friction_n", Column::F64(self.friction_n))
            .with("z_m", Column::F64(self.z_m))
    }
}

/// The system at one load-point speed: y = (s, v, z).
struct System<'a> {
    law: &'a DynamicLaw,
    slider: SpringSlider,
    v_lp: f64,
}

impl Stiff<3> for System<'_> {
    fn rhs(&self, y: &SVector<f64, 3>) -> Option<SVector<f64, 3>> {
        let (s, v, z) = (y[0], y[1], y[2]);
        let r = self.law.rates(v, z)?;
        let out = SVector::<f64, 3>::new(
            self.v_lp - v,
            (self.slider.stiffness_n_per_m * s - r.force) / self.slider.mass_kg,
            r.rate,
        );
        out.iter().all(|x| x.is_finite()).then_some(out)
    }

    fn jacobian(&self, y: &SVector<f64, 3>) -> SMatrix<f64, 3, 3> {
        let (m, k) = (self.slider.mass_kg, self.slider.stiffness_n_per_m);
        // Where the rates are not defined the step is rejected by `rhs`;
        // a NaN Jacobian says the same.
        let (fv, fz, rv, rz) = self
            .law
            .rates(y[1], y[2])
            .map_or((f64::NAN, f64::NAN, f64::NAN, f64::NAN), |r| {
                (r.force_dv, r.force_dz, r.rate_dv, r.rate_dz)
            });
        SMatrix::<f64, 3, 3>::new(
            0.0,
            -1.0,
            0.0, //
            k / m,
            -fv / m,
            -fz / m, //
            0.0,
            rv,
            rz,
        )
    }
}

/// Runs `law` (LuGre) on `slider` through `protocol`, sampled every
/// `dt_out` s, with relative tolerance `rtol`.
///
/// # Errors
/// [`DynamicSimError`] for another law, a bad slider, protocol or
/// interval, or an integration that fails.
pub fn run(
    law: &DynamicLaw,
    slider: &SpringSlider,
    protocol: &Protocol,
    dt_out: f64,
    rtol: f64,
) -> Result<DynamicRun, DynamicSimError> {
    law.validate()
        .map_err(|e| DynamicSimError::Law(e.to_string()))?;
    if !law.is_smooth() {
        return Err(DynamicSimError::Law(format!(
            "`{}` on a spring–slider: only a law whose equations are a smooth ODE (`lugre`) is simulated on a rig; Dahl and GMS are rate-independent hysteresis with corners, simulated along a measured motion",
            law.law
        )));
    }
    for (name, value, expected) in [
        ("mass_kg", slider.mass_kg, "a positive finite mass"),
        (
            "stiffness_n_per_m",
            slider.stiffness_n_per_m,
            "a positive finite stiffness",
        ),
        ("dt_out_s", dt_out, "a positive finite output interval"),
        ("rtol", rtol, "a relative tolerance in (1e-14, 1e-2)"),
    ] {
        let ok =
            value.is_finite() && value > 0.0 && (name != "rtol" || (1e-14..1e-2).contains(&value));
        if !ok {
            return Err(DynamicSimError::Setting {
                name,
                value,
                expected,
            });
        }
    }
    if protocol.segments.is_empty()
        || protocol
            .segments
            .iter()
            .any(|&(d, v)| !(d.is_finite() && d > 0.0 && v.is_finite() && v >= 0.0))
    {
        return Err(DynamicSimError::Protocol(
            "segments of a finite duration > 0 s at a finite load-point speed ≥ 0 m/s".into(),
        ));
    }
    let end = protocol.duration_s();
    if end / dt_out > super::rsf::MAX_SAMPLES as f64 {
        return Err(DynamicSimError::Setting {
            name: "dt_out_s",
            value: dt_out,
            expected: "an interval giving at most 2·10⁷ samples",
        });
    }
    let count = (end / dt_out).floor() as usize;
    let mut times: Vec<f64> = (0..=count).map(|i| i as f64 * dt_out).collect();
    if end - times[times.len() - 1] > 1e-9 * dt_out {
        times.push(end);
    }
    let vmax = protocol.segments.iter().fold(0.0f64, |m, s| m.max(s.1));
    let s_scale = law.level(1.0e-300) / slider.stiffness_n_per_m;
    let z_scale = law.level(1.0e-300) / law.params[0];
    let tol = Tolerance {
        rtol,
        atol: [
            rtol * s_scale,
            rtol * vmax,
            rtol * z_scale,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        max_steps: 10_000_000,
    };
    let mut out = DynamicRun::default();
    let mut keep = |t: f64, y: &SVector<f64, 3>, x_lp: f64, sys: &System<'_>| {
        let f = sys.law.rates(y[1], y[2]).map_or(f64::NAN, |r| r.force);
        out.t_s.push(t);
        out.load_point_m.push(x_lp);
        // x = x_lp − s: the block's position from its start.
        out.slip_m.push(x_lp - y[0]);
        out.v_m_per_s.push(y[1]);
        out.friction_n.push(f);
        out.z_m.push(y[2]);
    };
    let mut y = SVector::<f64, 3>::zeros();
    let mut progress = Progress {
        h: 1e-6 * dt_out.min(end),
        work: Work::default(),
    };
    let (mut start, mut next) = (0.0, 0usize);
    for &(duration, v_lp) in &protocol.segments {
        let stop = start + duration;
        let sys = System {
            law,
            slider: *slider,
            v_lp,
        };
        if next == 0 {
            keep(0.0, &y, 0.0, &sys);
            next = 1;
        }
        let upto = times.partition_point(|&t| t <= stop * (1.0 + 1e-12));
        let mut targets: Vec<f64> = times[next..upto].to_vec();
        let record_end = targets.last().is_none_or(|&t| t < stop);
        if record_end {
            targets.push(stop);
        }
        let mut samples = Vec::new();
        y = integrate(&sys, start, y, &targets, &tol, &mut progress, |i, t, y| {
            if !(record_end && i == targets.len() - 1) {
                samples.push((t, *y));
            }
        })?;
        for (t, yy) in samples {
            keep(t, &yy, protocol.load_point_m(t), &sys);
        }
        next = upto;
        start = stop;
    }
    out.work = progress.work;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::dynamic::lugre;
    use crate::model::form::{coulomb, stribeck};

    fn lugre_law(params: [f64; 3]) -> DynamicLaw {
        DynamicLaw {
            law: lugre::LAW,
            elements: 1,
            params: params.to_vec(),
            positive: coulomb::branch(2.0),
            negative: coulomb::branch(-2.0),
        }
    }

    #[test]
    fn steady_sliding_settles_at_g_plus_sigma2_v() {
        // A Coulomb curve and viscous damping: sliding is stable, the
        // block follows the load point and the spring carries g + σ2·v.
        let law = lugre_law([1e5, 300.0, 5.0]);
        let slider = SpringSlider {
            mass_kg: 0.5,
            stiffness_n_per_m: 2e3,
        };
        let protocol = Protocol {
            segments: vec![(20.0, 1e-3)],
        };
        let r = run(&law, &slider, &protocol, 0.01, 1e-9).unwrap();
        let n = r.t_s.len();
        let f = r.friction_n[n - 1];
        assert!((f - (2.0 + 5.0 * 1e-3)).abs() < 1e-6, "{f}");
        assert!((r.v_m_per_s[n - 1] / 1e-3 - 1.0).abs() < 1e-5);
        // The spring's stretch holds the same force.
        let stretch = r.load_point_m[n - 1] - r.slip_m[n - 1];
        assert!((2e3 * stretch - f).abs() < 1e-6);
    }

    #[test]
    fn the_rosenbrock_run_matches_an_independent_rk4_integration() {
        // Moderate bristles (σ0 = 1e3 N/m, not stiff), a Stribeck curve:
        // RK4 with a small fixed step against the implicit integrator.
        let mut law = lugre_law([1e3, 5.0, 0.5]);
        law.positive = stribeck::branch(2.5, 2.0, 5e-4);
        law.negative = stribeck::branch(-2.5, -2.0, 5e-4);
        let slider = SpringSlider {
            mass_kg: 0.2,
            stiffness_n_per_m: 500.0,
        };
        let protocol = Protocol {
            segments: vec![(1.0, 2e-3), (0.5, 0.0)],
        };
        let r = run(&law, &slider, &protocol, 0.1, 1e-11).unwrap();
        let mut y = SVector::<f64, 3>::zeros();
        let h = 1e-6;
        let mut step = 0u64;
        for (k, &target) in r.t_s.iter().enumerate().skip(1) {
            // Whole steps of h to each output time (counted, not summed).
            let last = (target / h).round() as u64;
            while step < last {
                let t = step as f64 * h;
                step += 1;
                let v_lp = if t < 1.0 - 0.5 * h { 2e-3 } else { 0.0 };
                let sys = System {
                    law: &law,
                    slider,
                    v_lp,
                };
                let f = |y: &SVector<f64, 3>| sys.rhs(y).unwrap();
                let k1 = f(&y);
                let k2 = f(&(y + k1 * (0.5 * h)));
                let k3 = f(&(y + k2 * (0.5 * h)));
                let k4 = f(&(y + k3 * h));
                y += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            }
            let x = protocol.load_point_m(target) - y[0];
            assert!(
                (r.slip_m[k] - x).abs() < 1e-9,
                "t {target}: {} vs {x}",
                r.slip_m[k]
            );
            assert!((r.z_m[k] - y[2]).abs() < 1e-9 * 2.5 / 1e3 * 1e3);
        }
    }

    #[test]
    fn stiff_bristles_need_no_tiny_steps_and_velocity_weakening_sticks_and_slips() {
        // σ0 = 1e8 N/m (bristle time constants of microseconds) under a
        // Stribeck fall and a soft spring: stick–slip. The friction peaks
        // near the static level ts and the block nearly stops between
        // slips, with far fewer steps than one per bristle time constant.
        let mut law = lugre_law([1e8, 1e4, 0.0]);
        law.positive = stribeck::branch(3.0, 2.0, 1e-3);
        law.negative = stribeck::branch(-3.0, -2.0, 1e-3);
        let slider = SpringSlider {
            mass_kg: 1.0,
            stiffness_n_per_m: 1e3,
        };
        let protocol = Protocol {
            segments: vec![(20.0, 1e-3)],
        };
        let r = run(&law, &slider, &protocol, 1e-3, 1e-8).unwrap();
        let late: Vec<usize> = (0..r.t_s.len()).filter(|&i| r.t_s[i] > 10.0).collect();
        let fmax = late
            .iter()
            .map(|&i| r.friction_n[i])
            .fold(f64::MIN, f64::max);
        let vmin = late
            .iter()
            .map(|&i| r.v_m_per_s[i])
            .fold(f64::MAX, f64::min);
        let vmax = late
            .iter()
            .map(|&i| r.v_m_per_s[i])
            .fold(f64::MIN, f64::max);
        assert!(fmax > 2.9 && fmax <= 3.0 + 1e-3, "{fmax}");
        assert!(vmin < 1e-5 && vmax > 5e-3, "{vmin} {vmax}");
        assert!(r.work.accepted < 2_000_000, "{:?}", r.work);
    }

    #[test]
    fn other_laws_and_bad_settings_are_refused_by_name() {
        let mut law = lugre_law([1e5, 0.0, 0.0]);
        let slider = SpringSlider {
            mass_kg: 1.0,
            stiffness_n_per_m: 1e3,
        };
        let p = Protocol {
            segments: vec![(1.0, 1e-3)],
        };
        let bad = SpringSlider {
            mass_kg: 0.0,
            ..slider
        };
        let e = run(&law, &bad, &p, 0.1, 1e-8).unwrap_err().to_string();
        assert!(e.contains("mass_kg"), "{e}");
        let e = run(&law, &slider, &Protocol { segments: vec![] }, 0.1, 1e-8)
            .unwrap_err()
            .to_string();
        assert!(e.contains("protocol"), "{e}");
        law.law = crate::model::dynamic::gms::LAW;
        law.params = vec![1e4, f64::INFINITY, 0.0];
        let e = run(&law, &slider, &p, 0.1, 1e-8).unwrap_err().to_string();
        assert!(e.contains("gms") && e.contains("lugre"), "{e}");
    }
}
