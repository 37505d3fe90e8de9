//! Lyapunov spectra of the nonsmooth model, the reference method: the
//! variational equations Φ̇ = J(s)·Φ integrated with the trajectory inside
//! each phase, a saltation matrix applied at every event, and Benettin's
//! QR re-orthonormalisation.
//!
//! At an event on the surface h(s) = 0, crossed with the flow f⁻ and left
//! with f⁺, the tangent map jumps by the saltation matrix
//! S = I + (f⁺ − f⁻)·∇hᵀ / (∇h·f⁻) (Müller 1995; Leine & Nijmeijer 2004).
//! At slip → stick f⁺ − f⁻ = −ẋ2⁻·e2 and ∇h = e2, so S = I − e2·e2ᵀ: it
//! annihilates δx2, the block's velocity is forgotten, det S = 0, and the
//! smallest exponent is −∞ — reported as such, not as a large negative
//! number. Sum rule: without such singular events the exponents add up to
//! the mean phase-space contraction, (∫ tr J dt + Σ ln |det S|)/T.

use serde::Serialize;

use super::AnalysisError;
use crate::model::Model;
use crate::simulate::rk::{Dop853, Tolerances};
use crate::simulate::{
    phase_jacobian, phase_rhs, surface_gradient, Event, EventKind, Segment, Settings, Simulator,
    Sink, State,
};

/// Augmented state: s (4), Φ row-major (16), ∫ tr J dt (1).
const AUG: usize = 21;

/// The tangent-space sink.
#[derive(Debug, Clone)]
pub struct TangentPropagator {
    model: Model,
    dim: usize,
    /// Φ, row-major 4×4; only the leading dim×dim block is used.
    phi: [f64; 16],
    log_stretch: [f64; 4],
    /// ∫ tr J dt so far.
    trace_integral: f64,
    /// Σ ln |det S| over events with det S ≠ 0.
    log_det_saltation: f64,
    singular_events: u64,
    events: u64,
    t_start: f64,
    t_now: f64,
    last_qr: f64,
    qr_interval: f64,
    /// (t, running exponent estimates) after each re-orthonormalisation.
    pub history: Vec<(f64, [f64; 4])>,
    history_every: usize,
    qr_count: usize,
    rk: Dop853<AUG>,
    tol: Tolerances,
    /// The first failure of the tangent integration, if any.
    pub failure: Option<AnalysisError>,
    /// Whether a segment has been seen (a start in stick forgets δx2).
    started: bool,
}

impl TangentPropagator {
    /// A propagator starting with Φ = I at `t_start`; re-orthonormalises at
    /// least every `qr_interval` time units and keeps about `history`
    /// points of the convergence history.
    pub fn new(
        model: &Model,
        t_start: f64,
        qr_interval: f64,
        history: usize,
        rtol: f64,
        atol: f64,
    ) -> Self {
        let mut phi = [0.0; 16];
        for i in 0..4 {
            phi[i * 4 + i] = 1.0;
        }
        TangentPropagator {
            model: model.clone(),
            dim: model.dim(),
            phi,
            log_stretch: [0.0; 4],
            trace_integral: 0.0,
            log_det_saltation: 0.0,
            singular_events: 0,
            events: 0,
            t_start,
            t_now: t_start,
            last_qr: t_start,
            qr_interval,
            history: Vec::new(),
            history_every: 1,
            qr_count: 0,
            rk: Dop853::new(20),
            tol: Tolerances { rtol, atol },
            failure: None,
            started: false,
        }
        .with_history(history)
    }

    fn with_history(mut self, history: usize) -> Self {
        self.history_every = history.max(1);
        self
    }

    /// The current tangent map Φ (row-major 4×4).
    pub fn tangent_map(&self) -> [f64; 16] {
        self.phi
    }

    /// Integrates s and Φ over one segment of one phase.
    fn propagate(&mut self, seg: &Segment<'_>) -> Result<(), AnalysisError> {
        let (model, dim, phase) = (&self.model, self.dim, seg.phase);
        let mut f = |y: &[f64; AUG]| {
            let s = [y[0], y[1], y[2], y[3]];
            let fs = phase_rhs(model, phase, &s);
            let j = phase_jacobian(model, phase, &s);
            let mut out = [0.0; AUG];
            out[..4].copy_from_slice(&fs);
            for r in 0..dim {
                for c in 0..dim {
                    let mut acc = 0.0;
                    for k in 0..dim {
                        acc += j[r][k] * y[4 + k * 4 + c];
                    }
                    out[4 + r * 4 + c] = acc;
                }
            }
            out[20] = (0..dim).map(|i| j[i][i]).sum();
            out
        };
        let mut y = [0.0; AUG];
        y[..4].copy_from_slice(&seg.start);
        y[4..20].copy_from_slice(&self.phi);
        let (mut t, t1) = (seg.t0, seg.t1);
        let mut h = (t1 - t).min(self.qr_interval.max(1e-3));
        let mut attempts = 0;
        while t < t1 {
            attempts += 1;
            if attempts > 100_000 {
                return Err(AnalysisError::Tangent { what: "stalled", t });
            }
            let h_try = h.min(t1 - t);
            let f0 = f(&y);
            let a = self.rk.attempt(&mut f, &y, &f0, h_try, self.tol);
            if a.error <= 1.0 && a.y_new.iter().all(|v| v.is_finite()) {
                y = a.y_new;
                t = if h_try == t1 - t { t1 } else { t + h_try };
                h = h_try * crate::simulate::rk::step_factor(a.error);
            } else {
                h = h_try * 0.25;
                if h < 1e-14 * t1.abs().max(1.0) {
                    return Err(AnalysisError::Tangent {
                        what: "step underflowed",
                        t,
                    });
                }
            }
        }
        self.phi.copy_from_slice(&y[4..20]);
        self.trace_integral += y[20];
        self.t_now = t1;
        Ok(())
    }

    /// Φ ← S·Φ for the event `e`.
    fn saltation(&mut self, e: &Event) {
        let m = &self.model;
        let s: State = e.state;
        let f_minus = phase_rhs(m, e.from, &s);
        let f_plus = phase_rhs(m, e.to, &s);
        let grad = surface_gradient(m, e.kind, e.to, &s);
        let denom: f64 = (0..4).map(|i| grad[i] * f_minus[i]).sum();
        self.events += 1;
        if denom == 0.0 || !denom.is_finite() {
            self.failure.get_or_insert(AnalysisError::Grazing {
                event: e.kind.as_str(),
                t: e.t,
            });
            return;
        }
        let mut sm = [[0.0; 4]; 4];
        for (r, row) in sm.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = f64::from(u8::from(r == c)) + (f_plus[r] - f_minus[r]) * grad[c] / denom;
            }
        }
        let dim = self.dim;
        if e.kind == EventKind::SlipToStick {
            // S = I − e2·e2ᵀ exactly: singular by construction.
            self.singular_events += 1;
        } else {
            let det = determinant(&sm, dim);
            if det == 0.0 {
                self.singular_events += 1;
            } else {
                self.log_det_saltation += det.abs().ln();
            }
        }
        let mut out = [0.0; 16];
        for r in 0..dim {
            for c in 0..dim {
                out[r * 4 + c] = (0..dim).map(|k| sm[r][k] * self.phi[k * 4 + c]).sum();
            }
        }
        self.phi = out;
    }

    /// Modified Gram–Schmidt on Φ's columns; adds ln Rₖₖ to the sums.
    ///
    /// A column that collapses into the span of the ones before it (its
    /// remainder below 1e-10 of its length, or zero: after slip → stick,
    /// Φ has rank dim − 1) is dropped and the later columns move up one
    /// place, so that the collapsed direction is always the last, whose
    /// exponent is −∞, wherever Gram–Schmidt met it. The freed places are
    /// filled with unit vectors orthogonal to the others.
    fn reorthonormalise(&mut self) {
        let dim = self.dim;
        let mut kept = 0;
        for k in 0..dim {
            let mut v = [0.0; 4];
            for (r, vr) in v.iter_mut().enumerate().take(dim) {
                *vr = self.phi[r * 4 + k];
            }
            let length = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            for p in 0..kept {
                let dot: f64 = (0..dim).map(|r| v[r] * self.phi[r * 4 + p]).sum();
                for (r, vr) in v.iter_mut().enumerate().take(dim) {
                    *vr -= dot * self.phi[r * 4 + p];
                }
            }
            let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm.is_finite() && norm > 1e-10 * length && norm > 0.0 {
                self.log_stretch[kept] += norm.ln();
                for (r, vr) in v.iter().enumerate().take(dim) {
                    self.phi[r * 4 + kept] = vr / norm;
                }
                kept += 1;
            }
        }
        for k in kept..dim {
            // A collapsed direction: continue with any unit vector
            // orthogonal to the others.
            self.log_stretch[k] = f64::NEG_INFINITY;
            for e in 0..dim {
                let mut v = [0.0; 4];
                v[e] = 1.0;
                for p in 0..k {
                    let dot: f64 = (0..dim).map(|r| v[r] * self.phi[r * 4 + p]).sum();
                    for (r, vr) in v.iter_mut().enumerate().take(dim) {
                        *vr -= dot * self.phi[r * 4 + p];
                    }
                }
                let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
                if n > 1e-8 {
                    for (r, vr) in v.iter().enumerate().take(dim) {
                        self.phi[r * 4 + k] = vr / n;
                    }
                    break;
                }
            }
        }
        self.last_qr = self.t_now;
        self.qr_count += 1;
        if self.qr_count % self.history_every == 0 {
            self.history.push((self.t_now, self.exponents()));
        }
    }

    /// The current estimates, largest first as Benettin's order gives
    /// them; the last is −∞ once a slip → stick event has happened.
    pub fn exponents(&self) -> [f64; 4] {
        let span = self.t_now - self.t_start;
        let mut l = [f64::NAN; 4];
        for (k, lk) in l.iter_mut().enumerate().take(self.dim) {
            *lk = self.log_stretch[k] / span;
        }
        if self.singular_events > 0 {
            l[self.dim - 1] = f64::NEG_INFINITY;
        }
        l
    }

    /// (∫ tr J dt + Σ ln |det S|) / T over the non-singular events: the sum
    /// of the exponents when no event is singular.
    pub fn mean_contraction(&self) -> f64 {
        (self.trace_integral + self.log_det_saltation) / (self.t_now - self.t_start)
    }

    pub fn singular_events(&self) -> u64 {
        self.singular_events
    }

    pub fn events(&self) -> u64 {
        self.events
    }

    /// Closes the estimate with a last re-orthonormalisation.
    pub fn finish(&mut self) {
        if self.t_now > self.last_qr {
            self.reorthonormalise();
        }
    }
}

impl Sink for TangentPropagator {
    fn segment(&mut self, seg: &Segment<'_>) {
        if self.failure.is_some() || seg.t1 <= seg.t0 {
            return;
        }
        if !self.started {
            self.started = true;
            if seg.phase == crate::simulate::Phase::Stick {
                // Starting stuck, a perturbed x2 sticks again at once: the
                // tangent map starts as the projection I − e2·e2ᵀ.
                for c in 0..4 {
                    self.phi[4 + c] = 0.0;
                }
                self.singular_events += 1;
            }
        }
        if let Err(e) = self.propagate(seg) {
            self.failure = Some(e);
            return;
        }
        if self.t_now - self.last_qr >= self.qr_interval {
            self.reorthonormalise();
        }
    }

    fn event(&mut self, e: &Event) {
        if self.failure.is_none() {
            self.saltation(e);
        }
    }
}

/// The determinant of the leading `dim`×`dim` block (Gaussian elimination
/// with partial pivoting).
fn determinant(a: &[[f64; 4]; 4], dim: usize) -> f64 {
    let mut m = *a;
    let mut det = 1.0;
    for c in 0..dim {
        let p = (c..dim)
            .max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))
            .unwrap_or(c);
        if m[p][c] == 0.0 {
            return 0.0;
        }
        if p != c {
            m.swap(p, c);
            det = -det;
        }
        det *= m[c][c];
        let pivot = m[c];
        for row in m.iter_mut().take(dim).skip(c + 1) {
            let factor = row[c] / pivot[c];
            for (x, p) in row.iter_mut().zip(&pivot).take(dim).skip(c) {
                *x -= factor * p;
            }
        }
    }
    det
}

/// A Lyapunov spectrum and its diagnostics.
#[derive(Debug, Clone, Serialize)]
pub struct Spectrum {
    /// Largest first; `-inf` (JSON: the string) after a slip → stick event.
    #[serde(serialize_with = "finite_or_text")]
    pub exponents: Vec<f64>,
    pub sum_of_finite: f64,
    /// (∫ tr J dt + Σ ln|det S|)/T: equals the sum when no event is
    /// singular.
    pub mean_contraction: f64,
    pub events: u64,
    pub singular_events: u64,
    pub transient: f64,
    pub t_end: f64,
    /// (t, exponents) along the run.
    #[serde(skip)]
    pub history: Vec<(f64, [f64; 4])>,
    /// The uncertainty of each exponent and the kind of motion, when
    /// estimated ([`super::confidence::spectrum_with_confidence`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub confidence: Option<super::confidence::Confidence>,
}

pub(super) fn finite_or_text<S: serde::Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(v.len()))?;
    for x in v {
        if x.is_finite() {
            seq.serialize_element(x)?;
        } else {
            seq.serialize_element(&format!("{x}"))?;
        }
    }
    seq.end()
}

/// The spectrum of `model` from `x0`: simulate to `transient`, then
/// propagate the tangent space to `t_end`.
///
/// # Errors
/// [`AnalysisError`]: a bad window or interval, a failed simulation, or
/// a failed tangent integration.
pub fn spectrum(
    model: &Model,
    x0: &[f64],
    (transient, t_end): (f64, f64),
    (rtol, atol): (f64, f64),
    qr_interval: f64,
) -> Result<Spectrum, AnalysisError> {
    if !(transient.is_finite() && t_end.is_finite() && 0.0 <= transient && transient < t_end) {
        return Err(AnalysisError::Window { transient, t_end });
    }
    if !(qr_interval.is_finite() && qr_interval > 0.0) {
        return Err(AnalysisError::Setting {
            name: "qr_interval",
            value: qr_interval,
            expected: "a positive time",
        });
    }
    let settings = |end: f64| Settings {
        rtol,
        atol,
        t_end: end,
        ..Settings::default()
    };
    let dim = model.dim();
    let start = if transient > 0.0 {
        let mut sim = Simulator::new(model.clone(), x0, 0.0, settings(transient))?;
        sim.run(&mut ())?;
        sim.state()
    } else {
        let mut s = [0.0; 4];
        s[..dim].copy_from_slice(&x0[..dim]);
        s
    };
    let mut sim = Simulator::new(model.clone(), &start[..dim], transient, settings(t_end))?;
    let mut tangent = TangentPropagator::new(model, transient, qr_interval, 1, rtol, atol);
    let expected_qr = ((t_end - transient) / qr_interval).ceil() as usize;
    tangent.history_every = (expected_qr / 500).max(1);
    sim.run(&mut tangent)?;
    tangent.finish();
    if let Some(f) = tangent.failure.take() {
        return Err(f);
    }
    let exponents = tangent.exponents()[..dim].to_vec();
    Ok(Spectrum {
        sum_of_finite: exponents.iter().filter(|x| x.is_finite()).sum(),
        exponents,
        mean_contraction: tangent.mean_contraction(),
        events: tangent.events(),
        singular_events: tangent.singular_events(),
        transient,
        t_end,
        history: tangent.history.clone(),
        confidence: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Contact, Conventions, LawKind, Params, RigKind};
    use nalgebra::Matrix4;

    fn model(p: Params, law: LawKind) -> Model {
        Model::new(
            p,
            law,
            RigKind::TwoDof,
            Conventions::Derived,
            Contact::Unilateral,
        )
        .unwrap()
    }

    fn damped() -> Params {
        // Friction off (Coulomb with μd = 0) and a belt far faster than the
        // block: one phase, slip+, and a linear damped system ṡ = A·s + b.
        Params {
            alpha1: 2.4,
            alpha2: 0.927,
            beta2: 0.5,
            beta3: 2.8,
            eta1: 0.05,
            eta2: 0.0,
            eta12: 0.12,
            vb: 100.0,
            mu0: 1.0,
            mud: 0.0,
            ..Params::default()
        }
    }

    #[test]
    fn a_linear_damped_system_has_the_real_parts_of_its_eigenvalues() {
        let m = model(damped(), LawKind::Coulomb);
        let s = [0.1, 0.0, 0.05, 0.0];
        let j = phase_jacobian(&m, crate::simulate::Phase::SlipPositive, &s);
        let a = Matrix4::from_fn(|r, c| j[r][c]);
        let mut re: Vec<f64> = a.complex_eigenvalues().iter().map(|z| z.re).collect();
        re.sort_by(|x, y| y.total_cmp(x));
        let sp = spectrum(&m, &s, (0.0, 2000.0), (1e-10, 1e-13), 1.0).unwrap();
        assert_eq!(sp.events, 0);
        // Benettin's estimates converge like 1/T (the initial alignment);
        // over 2000 time units that is a few 1e-4 for pairs of equal real
        // parts.
        for (l, r) in sp.exponents.iter().zip(&re) {
            assert!((l - r).abs() < 2e-3, "{:?} vs {re:?}", sp.exponents);
        }
        // The sum rule holds exactly for a linear flow: tr A.
        let trace: f64 = (0..4).map(|i| j[i][i]).sum();
        assert!(
            (sp.sum_of_finite - trace).abs() < 1e-9,
            "{} vs {trace}",
            sp.sum_of_finite
        );
        assert!((sp.mean_contraction - trace).abs() < 1e-9);
    }

    #[test]
    fn tangent_propagation_matches_finite_differences_of_the_flow_map() {
        // Across stick-slip events (the Fig. 4 set): Φ·e_k against central
        // differences of the flow map with ε = 1e-6, valid while the
        // perturbed runs see the same events; the difference is O(ε²) plus
        // the integration error amplified by 1/ε, about 1e-4 at rtol 1e-12.
        let m = crate::analysis::fig4_model();
        let (t0, t1) = (0.0, 20.0);
        let x0 = [0.3, 0.55, -0.1, 0.1];
        let settings = Settings {
            rtol: 1e-12,
            atol: 1e-15,
            t_end: t1,
            ..Settings::default()
        };
        let mut sim = Simulator::new(m.clone(), &x0, t0, settings).unwrap();
        let mut tangent = TangentPropagator::new(&m, t0, 1e9, 1, 1e-12, 1e-15);
        let mut log = crate::simulate::EventLog::from(0.0);
        sim.run(&mut (&mut tangent, &mut log)).unwrap();
        assert!(tangent.failure.is_none(), "{:?}", tangent.failure);
        assert!(log.events.len() >= 2, "events {:?}", log.events);
        for kind in [EventKind::StickToSlip, EventKind::SlipToStick] {
            assert!(log.events.iter().any(|e| e.kind == kind), "no {kind:?}");
        }
        let phi = tangent.tangent_map();
        let flow = |x: [f64; 4]| {
            let mut sim = Simulator::new(m.clone(), &x, t0, settings).unwrap();
            sim.run(&mut ()).unwrap();
            sim.state()
        };
        let eps = 1e-6;
        for k in 0..4 {
            let (mut a, mut b) = (x0, x0);
            a[k] += eps;
            b[k] -= eps;
            let (fa, fb) = (flow(a), flow(b));
            for r in 0..4 {
                let fd = (fa[r] - fb[r]) / (2.0 * eps);
                let tg = phi[r * 4 + k];
                assert!(
                    (fd - tg).abs() < 1e-4 * (1.0 + fd.abs()),
                    "∂s{r}/∂s{k}: fd {fd} vs tangent {tg}"
                );
            }
        }
    }

    #[test]
    fn a_periodic_stick_slip_orbit_has_a_zero_and_a_minus_infinite_exponent() {
        // The Fig. 4 set after its transient: periodic stick-slip. The flow
        // direction gives one exponent zero; every stick forgets the
        // block's velocity, so the smallest is −∞.
        let m = crate::analysis::fig4_model();
        let sp = spectrum(
            &m,
            &[0.0, -0.1, -0.1, -0.1],
            (3000.0, 13000.0),
            (1e-10, 1e-13),
            1.0,
        )
        .unwrap();
        assert!(sp.singular_events > 0);
        assert_eq!(sp.exponents[3], f64::NEG_INFINITY);
        let nearest_zero = sp.exponents[..3]
            .iter()
            .fold(f64::INFINITY, |a, &l| a.min(l.abs()));
        assert!(nearest_zero < 1e-4, "{:?}", sp.exponents);
        assert!(
            sp.exponents[0] < 1e-4,
            "a periodic orbit: {:?}",
            sp.exponents
        );
        let json = serde_json::to_value(&sp).unwrap();
        assert_eq!(json["exponents"][3], "-inf");
    }

    #[test]
    fn the_sum_rule_holds_for_a_nonlinear_flow() {
        // μ1 friction with a belt the block never reaches: one smooth,
        // nonlinear phase. Σ ln Rₖₖ = ln |det Φ| = ∫ tr J dt (Liouville), so
        // the exponents sum to the mean contraction at any T, to the
        // integration's accuracy.
        let p = Params {
            gamma1: 0.3,
            eta12: 0.05,
            ..damped()
        };
        let m = model(p, LawKind::Mu1);
        let sp = spectrum(
            &m,
            &[0.1, 0.0, 0.05, 0.0],
            (0.0, 500.0),
            (1e-10, 1e-13),
            1.0,
        )
        .unwrap();
        assert_eq!(sp.events, 0);
        assert!(sp.exponents.iter().all(|l| l.is_finite()));
        assert!(
            (sp.sum_of_finite - sp.mean_contraction).abs() < 1e-8,
            "{} vs {}",
            sp.sum_of_finite,
            sp.mean_contraction
        );
        assert!(sp.mean_contraction < 0.0, "damped: {}", sp.mean_contraction);
    }

    #[test]
    fn saltation_determinants_close_liouville_across_events() {
        // Between two sticks of the Fig. 9 set the block slips, reverses
        // and loses and regains contact: every event is non-singular, and
        // ln |det Φ| = ∫ tr J dt + Σ ln |det S| (Liouville with jumps) must
        // hold to the integration's accuracy — the sum rule's content.
        let m = model(crate::model::paper::fig9(), LawKind::Mu1);
        let settings = |t_end| Settings {
            rtol: 1e-11,
            atol: 1e-14,
            t_end,
            ..Settings::default()
        };
        // Find a breakaway and the next stick after it.
        let mut sim =
            Simulator::new(m.clone(), &[0.0, -0.1, 0.0, -0.1], 0.0, settings(3000.0)).unwrap();
        let mut log = crate::simulate::EventLog::from(2000.0);
        sim.run(&mut log).unwrap();
        let (i, start) = log
            .events
            .iter()
            .enumerate()
            .find(|(_, e)| e.kind == EventKind::StickToSlip)
            .map(|(i, e)| (i, *e))
            .unwrap();
        let stick = log.events[i + 1..]
            .iter()
            .find(|e| e.kind == EventKind::SlipToStick)
            .unwrap();
        let between = log.events[i + 1..]
            .iter()
            .take_while(|e| e.t < stick.t)
            .count();
        assert!(between >= 2, "{between} events between the sticks");
        let t_end = 0.5 * (stick.t + log.events[i + between].t);
        let mut sim = Simulator::new(m.clone(), &start.state, start.t, settings(t_end)).unwrap();
        let mut tangent = TangentPropagator::new(&m, start.t, 1e9, 1, 1e-11, 1e-14);
        sim.run(&mut tangent).unwrap();
        assert!(tangent.failure.is_none());
        assert_eq!(tangent.singular_events(), 0);
        assert!(tangent.events() >= 2);
        let phi = tangent.tangent_map();
        let mut a = [[0.0; 4]; 4];
        for r in 0..4 {
            for c in 0..4 {
                a[r][c] = phi[r * 4 + c];
            }
        }
        let lhs = determinant(&a, 4).abs().ln();
        let rhs = tangent.trace_integral + tangent.log_det_saltation;
        assert!(
            (lhs - rhs).abs() < 1e-6 * (1.0 + rhs.abs()),
            "{lhs} vs {rhs}"
        );
        assert!(tangent.log_det_saltation != 0.0, "the events contribute");
    }

    #[test]
    fn a_direction_collapsed_anywhere_goes_last() {
        // Φ with its second column equal to its first (rank 3): the
        // collapse is met at Gram–Schmidt's second place, but the −∞
        // belongs to the last exponent. The others are the stretches of
        // the independent columns, in order: ln 2, ln 3, ln 0.5.
        let m = model(damped(), LawKind::Coulomb);
        let mut tp = TangentPropagator::new(&m, 0.0, 1.0, 1, 1e-10, 1e-13);
        let cols = [
            [2.0, 0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0, 0.0],
            [0.0, 3.0, 0.0, 0.0],
            [0.0, 0.0, 0.5, 0.0],
        ];
        for (c, col) in cols.iter().enumerate() {
            for (r, v) in col.iter().enumerate() {
                tp.phi[r * 4 + c] = *v;
            }
        }
        tp.t_now = 1.0;
        tp.reorthonormalise();
        assert_eq!(tp.log_stretch[0], 2f64.ln());
        assert_eq!(tp.log_stretch[1], 3f64.ln());
        assert_eq!(tp.log_stretch[2], 0.5f64.ln());
        assert_eq!(tp.log_stretch[3], f64::NEG_INFINITY);
        // Φ is orthonormal again, the filled-in column e4.
        let q = Matrix4::from_fn(|r, c| tp.phi[r * 4 + c]);
        assert!((q.transpose() * q - Matrix4::identity()).norm() < 1e-15);
        assert_eq!(
            q.column(3).iter().copied().collect::<Vec<_>>(),
            [0.0, 0.0, 0.0, 1.0]
        );
    }

    #[test]
    fn determinant_by_elimination() {
        let a = [
            [2.0, 1.0, 0.0, 0.0],
            [1.0, 3.0, 1.0, 0.0],
            [0.0, 1.0, 4.0, 1.0],
            [0.0, 0.0, 1.0, 5.0],
        ];
        // Tridiagonal: D4 = 5·D3 − D2, D3 = 4·D2 − D1, D2 = 3·2 − 1 = 5, D1 = 2.
        assert!((determinant(&a, 4) - (5.0 * (4.0 * 5.0 - 2.0) - 5.0)).abs() < 1e-12);
        assert!((determinant(&a, 2) - 5.0).abs() < 1e-12);
    }
}
