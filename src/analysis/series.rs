//! Lyapunov spectra the seed's way (Sec. 3.5): the variable-step
//! trajectory is resampled onto a uniform grid by Lagrange interpolation,
//! `ratio` grid points per integration step (the seed's R), and the
//! spectrum is estimated from the series alone.
//!
//! The estimate follows Eckmann & Ruelle (1985) and Sano & Sawada (1985):
//! at reference points one evolution time apart along the series, the
//! tangent map over that time is fitted by least squares to how the
//! reference point's neighbours on other passes of the attractor move,
//! and the fitted maps are multiplied with QR re-orthonormalisation. The
//! fit cannot see that a stick forgets the block's velocity, so a
//! nonsmooth system's −∞ comes out as a large negative number: that, and
//! the sensitivity to the neighbourhood, is what comparing with the
//! reference method (variational equations with saltation matrices) shows.

use std::collections::HashMap;

use serde::Serialize;

use super::AnalysisError;
use crate::model::Model;
use crate::simulate::{Settings, Simulator, TrajectoryRecorder};

/// Settings of the series estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeriesSettings {
    /// Uniform points per integration step (the seed's R).
    pub ratio: usize,
    /// Evolution time between reference points, in time units.
    pub evolve: f64,
    /// Neighbours used per fit.
    pub neighbours: usize,
    /// Starting neighbourhood radius, in standard deviations of each
    /// coordinate (widened up to 8 times until enough neighbours).
    pub radius: f64,
    /// Ridge added to the fit's normal matrix, relative to its mean
    /// diagonal.
    pub ridge: f64,
}

impl Default for SeriesSettings {
    fn default() -> SeriesSettings {
        SeriesSettings {
            ratio: 20,
            evolve: 0.5,
            neighbours: 16,
            radius: 0.02,
            ridge: 1e-3,
        }
    }
}

/// The series estimate.
#[derive(Debug, Clone, Serialize)]
pub struct SeriesSpectrum {
    pub exponents: Vec<f64>,
    /// Integration steps and uniform samples.
    pub steps: usize,
    pub samples: usize,
    pub dt: f64,
    /// Reference points used, and skipped for want of neighbours.
    pub fits: usize,
    pub skipped: usize,
}

/// Cubic Lagrange interpolation of the step points `(t, x)` onto
/// `t0 + k·dt`, k = 0 … n − 1 (the four step points about each time).
pub fn lagrange_resample(t: &[f64], x: &[[f64; 4]], t0: f64, dt: f64, n: usize) -> Vec<[f64; 4]> {
    let mut out = Vec::with_capacity(n);
    let mut i = 0;
    let last = t.len() - 1;
    for k in 0..n {
        let tk = t0 + k as f64 * dt;
        while i + 1 < last && t[i + 1] <= tk {
            i += 1;
        }
        let lo = i.saturating_sub(1).min(last.saturating_sub(3));
        let idx: Vec<usize> = (lo..(lo + 4).min(t.len())).collect();
        let mut v = [0.0; 4];
        for &a in &idx {
            let mut w = 1.0;
            for &b in &idx {
                if a != b {
                    w *= (tk - t[b]) / (t[a] - t[b]);
                }
            }
            for c in 0..4 {
                v[c] += w * x[a][c];
            }
        }
        out.push(v);
    }
    out
}

fn solve_normal(m: &[[f64; 4]; 4], dim: usize) -> Option<[[f64; 4]; 4]> {
    // Gauss–Jordan inverse of the leading dim×dim block.
    let mut a = *m;
    let mut inv = [[0.0; 4]; 4];
    for (i, row) in inv.iter_mut().enumerate().take(dim) {
        row[i] = 1.0;
    }
    for c in 0..dim {
        let p = (c..dim).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[p][c].abs() < 1e-300 {
            return None;
        }
        a.swap(p, c);
        inv.swap(p, c);
        let d = a[c][c];
        for k in 0..dim {
            a[c][k] /= d;
            inv[c][k] /= d;
        }
        for r in 0..dim {
            if r != c {
                let f = a[r][c];
                for k in 0..dim {
                    a[r][k] -= f * a[c][k];
                    inv[r][k] -= f * inv[c][k];
                }
            }
        }
    }
    Some(inv)
}

/// The series `s` with its first `dim` coordinates in units of their
/// standard deviations.
fn standardised(s: &[[f64; 4]], dim: usize) -> Vec<[f64; 4]> {
    let n = s.len();
    let mut scale = [1.0; 4];
    for (c, sc) in scale.iter_mut().enumerate().take(dim) {
        let mean = s.iter().map(|p| p[c]).sum::<f64>() / n as f64;
        let var = s.iter().map(|p| (p[c] - mean).powi(2)).sum::<f64>() / n as f64;
        *sc = if var > 0.0 { 1.0 / var.sqrt() } else { 1.0 };
    }
    s.iter()
        .map(|p| {
            let mut q = [0.0; 4];
            for c in 0..dim {
                q[c] = p[c] * scale[c];
            }
            q
        })
        .collect()
}

/// The samples of a standardised series on a grid of cubes, for the
/// search of a sample's neighbours.
struct Neighbours {
    /// The cube's side: widening radii share one grid at the largest.
    big: f64,
    dim: usize,
    /// Samples closer in time than this are the same pass of the orbit.
    theiler: usize,
    /// The samples in each cube.
    grid: HashMap<[i64; 4], Vec<u32>>,
    /// The offsets of a cube's neighbours and itself.
    offsets: Vec<[i64; 4]>,
}

impl Neighbours {
    /// The grid of the samples of `z` that have a sample `e` steps later,
    /// of cubes eight times the radius `cell`.
    fn new(z: &[[f64; 4]], e: usize, cell: f64, dim: usize) -> Neighbours {
        let n = z.len();
        let big = cell * 8.0;
        let mut grid: HashMap<[i64; 4], Vec<u32>> = HashMap::new();
        for (i, p) in z.iter().enumerate().take(n.saturating_sub(e)) {
            grid.entry(key(p, big, dim)).or_default().push(i as u32);
        }
        let offsets: Vec<[i64; 4]> = (0..3usize.pow(dim as u32))
            .map(|mut code| {
                let mut o = [0; 4];
                for c in o.iter_mut().take(dim) {
                    *c = (code % 3) as i64 - 1;
                    code /= 3;
                }
                o
            })
            .collect();
        Neighbours {
            big,
            dim,
            theiler: 4 * e,
            grid,
            offsets,
        }
    }

    /// The samples of `z` within the cube's side of sample `k` (another
    /// pass of the orbit), with their squared distances, nearest first.
    fn of(&self, z: &[[f64; 4]], k: usize) -> Vec<(f64, usize)> {
        let (dim, big) = (self.dim, self.big);
        let p = z[k];
        let home = key(&p, big, dim);
        let mut found: Vec<(f64, usize)> = Vec::new();
        for o in &self.offsets {
            let mut kk = home;
            for c in 0..dim {
                kk[c] += o[c];
            }
            if let Some(list) = self.grid.get(&kk) {
                for &m in list {
                    let m = m as usize;
                    if m.abs_diff(k) <= self.theiler {
                        continue;
                    }
                    let d2: f64 = (0..dim).map(|c| (z[m][c] - p[c]).powi(2)).sum();
                    if d2 <= big * big {
                        found.push((d2, m));
                    }
                }
            }
        }
        found.sort_by(|a, b| a.0.total_cmp(&b.0));
        found
    }

    /// The nearest `count` of `found` within the smallest radius, from
    /// `cell` doubling up to the cube's side, that holds enough.
    fn nearest(&self, found: &[(f64, usize)], cell: f64, count: usize) -> Vec<usize> {
        let mut radius = cell;
        loop {
            let inside: Vec<usize> = found
                .iter()
                .take_while(|(d2, _)| *d2 <= radius * radius)
                .take(count)
                .map(|&(_, m)| m)
                .collect();
            if inside.len() >= count || radius >= self.big {
                break inside;
            }
            radius *= 2.0;
        }
    }
}

/// The cube of side `size` that holds `p`.
fn key(p: &[f64; 4], size: f64, dim: usize) -> [i64; 4] {
    let mut k = [0; 4];
    for c in 0..dim {
        k[c] = (p[c] / size).floor() as i64;
    }
    k
}

/// The linearised map over `e` steps at sample `k`, fitted to its
/// neighbours `chosen` by ridge-regularised least squares: A = (Σ Δ'Δᵀ)(Σ
/// ΔΔᵀ)⁻¹ in the scaled coordinates; `None` with too few neighbours or a
/// singular fit.
fn local_map(
    z: &[[f64; 4]],
    k: usize,
    e: usize,
    chosen: &[usize],
    dim: usize,
    ridge: f64,
) -> Option<[[f64; 4]; 4]> {
    if chosen.len() <= dim {
        return None;
    }
    let mut xx = [[0.0; 4]; 4];
    let mut yx = [[0.0; 4]; 4];
    for &m in chosen {
        let mut d = [0.0; 4];
        let mut d1 = [0.0; 4];
        for c in 0..dim {
            d[c] = z[m][c] - z[k][c];
            d1[c] = z[m + e][c] - z[k + e][c];
        }
        for r in 0..dim {
            for c in 0..dim {
                xx[r][c] += d[r] * d[c];
                yx[r][c] += d1[r] * d[c];
            }
        }
    }
    // Ridge regularisation: the neighbours of a limit cycle or a
    // thin attractor span fewer directions than the state has, and
    // an unregularised fit would amplify noise in the others.
    let ridge = ridge * (0..dim).map(|i| xx[i][i]).sum::<f64>() / dim as f64;
    for (i, row) in xx.iter_mut().enumerate().take(dim) {
        row[i] += ridge;
    }
    solve_normal(&xx, dim).map(|inv| {
        let mut a = [[0.0; 4]; 4];
        for r in 0..dim {
            for c in 0..dim {
                a[r][c] = (0..dim).map(|j| yx[r][j] * inv[j][c]).sum();
            }
        }
        a
    })
}

/// Q ← A·Q, then Gram–Schmidt: `q` becomes the orthonormalised product
/// and each `logs[c]` gains the log of its column's stretch.
fn advance(a: &[[f64; 4]; 4], q: &mut [[f64; 4]; 4], logs: &mut [f64], dim: usize) {
    let mut w = [[0.0; 4]; 4];
    for r in 0..dim {
        for c in 0..dim {
            w[r][c] = (0..dim).map(|j| a[r][j] * q[j][c]).sum();
        }
    }
    for c in 0..dim {
        for p2 in 0..c {
            let dot: f64 = (0..dim).map(|r| w[r][c] * w[r][p2]).sum();
            for row in w.iter_mut().take(dim) {
                row[c] -= dot * row[p2];
            }
        }
        let norm = (0..dim).map(|r| w[r][c].powi(2)).sum::<f64>().sqrt();
        logs[c] += norm.max(1e-300).ln();
        for row in w.iter_mut().take(dim) {
            row[c] /= norm.max(1e-300);
        }
    }
    *q = w;
}

/// Estimates the spectrum from a uniformly sampled series `s` (spacing
/// `dt`, `dim` coordinates).
pub fn estimate(
    s: &[[f64; 4]],
    dim: usize,
    dt: f64,
    settings: &SeriesSettings,
) -> (Vec<f64>, usize, usize) {
    let n = s.len();
    let e = ((settings.evolve / dt).round() as usize).max(1);
    let z = standardised(s, dim);
    let cell = settings.radius;
    let neighbours = Neighbours::new(&z, e, cell, dim);
    let mut q = [[0.0; 4]; 4];
    for (i, row) in q.iter_mut().enumerate().take(dim) {
        row[i] = 1.0;
    }
    let mut logs = vec![0.0; dim];
    let (mut fits, mut skipped) = (0, 0);
    let mut k = 0;
    while k + e < n {
        let found = neighbours.of(&z, k);
        let chosen = neighbours.nearest(&found, cell, settings.neighbours);
        match local_map(&z, k, e, &chosen, dim, settings.ridge) {
            Some(a) => {
                advance(&a, &mut q, &mut logs, dim);
                fits += 1;
            }
            None => skipped += 1,
        }
        k += e;
    }
    let span = (fits.max(1) * e) as f64 * dt;
    (logs.iter().map(|l| l / span).collect(), fits, skipped)
}

/// The seed's method on `model` from `x0`: simulate to `transient`, record
/// every step to `t_end`, resample and estimate.
///
/// # Errors
/// A message for bad settings or a failed simulation.
pub fn spectrum(
    model: &Model,
    x0: &[f64],
    (transient, t_end): (f64, f64),
    (rtol, atol): (f64, f64),
    settings: &SeriesSettings,
) -> Result<SeriesSpectrum, AnalysisError> {
    let bad = |name: &'static str, value: f64, expected: &'static str| {
        Err(AnalysisError::Setting {
            name,
            value,
            expected,
        })
    };
    if settings.ratio == 0 {
        return bad("ratio", 0.0, "at least 1 point per step");
    }
    if settings.neighbours == 0 {
        return bad("neighbours", 0.0, "at least 1");
    }
    if settings.evolve.is_nan() || settings.evolve <= 0.0 {
        return bad("evolve", settings.evolve, "a positive time");
    }
    if settings.radius.is_nan() || settings.radius <= 0.0 {
        return bad("radius", settings.radius, "a positive distance");
    }
    let sim_settings = Settings {
        rtol,
        atol,
        t_end,
        ..Settings::default()
    };
    let mut rec = TrajectoryRecorder::every_step(transient);
    let mut sim = Simulator::new(model.clone(), x0, 0.0, sim_settings)?;
    sim.run(&mut rec)?;
    if rec.len() < 8 {
        return Err(AnalysisError::TooFewSteps { steps: rec.len() });
    }
    let steps = rec.len();
    let (t0, t1) = (rec.t[0], rec.t[steps - 1]);
    let dt = (t1 - t0) / (steps - 1) as f64 / settings.ratio as f64;
    let samples = ((t1 - t0) / dt).floor() as usize + 1;
    let series = lagrange_resample(&rec.t, &rec.x, t0, dt, samples);
    let dim = model.dim();
    let (exponents, fits, skipped) = estimate(&series, dim, dt, settings);
    Ok(SeriesSpectrum {
        exponents,
        steps,
        samples,
        dt,
        fits,
        skipped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lagrange_is_exact_for_cubics() {
        let t: Vec<f64> = vec![0.0, 0.3, 0.7, 1.2, 1.5, 2.2];
        let f = |t: f64| 1.0 - 2.0 * t + 0.5 * t * t - 0.25 * t * t * t;
        let x: Vec<[f64; 4]> = t.iter().map(|&s| [f(s), 0.0, 0.0, 0.0]).collect();
        let out = lagrange_resample(&t, &x, 0.0, 0.1, 23);
        for (k, v) in out.iter().enumerate() {
            let tk = k as f64 * 0.1;
            assert!(
                (v[0] - f(tk)).abs() < 1e-12,
                "t {tk}: {} vs {}",
                v[0],
                f(tk)
            );
        }
    }

    #[test]
    fn a_periodic_stick_slip_orbit_has_a_zero_largest_exponent_both_ways() {
        // The Fig. 4 set after its transient: the reference method gives
        // λ1 ≈ 0 (the flow direction); the series estimate of λ1 must agree
        // to 0.01 (its spread over windows, measured).
        let m = super::super::fig4_model();
        let x0 = [0.0, -0.1, -0.1, -0.1];
        let series = spectrum(
            &m,
            &x0,
            (3000.0, 4000.0),
            (1e-10, 1e-13),
            &SeriesSettings::default(),
        )
        .unwrap();
        let reference =
            super::super::lyapunov::spectrum(&m, &x0, (3000.0, 4000.0), (1e-10, 1e-13), 1.0)
                .unwrap();
        assert!(
            reference.exponents[0].abs() < 2e-3,
            "{:?}",
            reference.exponents
        );
        assert!(
            (series.exponents[0] - reference.exponents[0]).abs() < 0.01,
            "series {:?} reference {:?}",
            series.exponents,
            reference.exponents
        );
    }

    #[test]
    fn the_henon_map_s_largest_exponent_is_recovered_from_its_series() {
        // The Hénon map (a = 1.4, b = 0.3) as a series with unit spacing:
        // its exponents are 0.4192 and −1.6232 per iteration (Sprott,
        // Chaos and Time-Series Analysis, 2003). Local fits recover the
        // largest to a few thousandths (measured 0.4176); the smaller one
        // is set by the fit's ridge across the thin attractor (measured
        // −1.93), so only its sign and order are checked.
        let mut p = (0.1, 0.1);
        for _ in 0..1000 {
            p = (1.0 - 1.4 * p.0 * p.0 + p.1, 0.3 * p.0);
        }
        let s: Vec<[f64; 4]> = (0..50_000)
            .map(|_| {
                p = (1.0 - 1.4 * p.0 * p.0 + p.1, 0.3 * p.0);
                [p.0, p.1, 0.0, 0.0]
            })
            .collect();
        let settings = SeriesSettings {
            evolve: 1.0,
            ..SeriesSettings::default()
        };
        let (l, fits, _) = estimate(&s, 2, 1.0, &settings);
        assert!(fits > 40_000, "{fits} fits");
        assert!((l[0] - 0.4192).abs() < 0.01, "{l:?}");
        assert!(l[1] < -1.0, "{l:?}");
    }
}
