//! Tests of the output-error fit: twins with known laws.

use super::prepare::prepare;
use super::*;
use crate::condition::{EllipticSpec, PadLen};
use crate::identify::fit::{fit_branch, BranchData, FitOptions};
use crate::model::form::{double_exponential, linear, stribeck};

mod many;
mod twins;

/// SplitMix64 (Steele, Lea & Flood 2014) and Box–Muller: seeded
/// Gaussian noise without a dependency (as in `fit.rs`'s tests).
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn gauss(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
    fn sign(&mut self) -> f64 {
        if self.next_u64() & 1 == 0 {
            1.0
        } else {
            -1.0
        }
    }
}

const G: f64 = 9.81;
/// Paper-on-paper spring–slider: 10 g, 3500 N/m, 2 kHz, the surface
/// at −100 µm/s in the puller's frame.
const MASS: f64 = 0.010;
const SPRING: f64 = 3500.0;
const BELT: f64 = -100e-6;
const DT: f64 = 5e-4;

fn slider() -> PhysicalRig {
    PhysicalRig {
        kind: RigKind::BlockOnly,
        block_mass_kg: MASS,
        angle_inertia_kg_m2: 0.0,
        lever_arm_m: 0.0,
        k1_n_per_m: SPRING,
        k2_n_per_m: 0.0,
        k3_n_per_m: 0.0,
        c1_n_s_per_m: 0.0,
        c2_n_s_per_m: 0.0,
        normal_force_n: MASS * G,
        mu0: 0.4,
        belt_speed_m_per_s: BELT,
    }
}

/// Static 0.4·m·g; the linear branch 20 % lower at 1.1 mm/s (about
/// the peak slip speed), the Stribeck one 25 % lower at high speed.
fn linear_truth() -> Branch {
    let ts = -0.4 * MASS * G;
    linear::branch(ts, ts + 7.0 * 1.1e-3, 1.1e-3)
}

fn stribeck_truth() -> Branch {
    stribeck::branch(-0.4 * MASS * G, -0.3 * MASS * G, 6e-4)
}

/// The exact motion on the grid.
struct Truth {
    x: Vec<f64>,
    y: Vec<f64>,
    /// First sample of each stick and of each slip after it.
    onsets: Vec<usize>,
    breakaways: Vec<usize>,
    /// Largest slip speed at the samples, m/s.
    peak_speed: f64,
}

fn simulate_truth(rig: &PhysicalRig, law: &Asymmetric, dt: f64, n: usize) -> Truth {
    let sc = rig.scales();
    let model = Model::with_law(
        rig.params(),
        Asymmetric::new(
            law.positive.scaled(sc.force_n, sc.velocity_m_per_s),
            law.negative.scaled(sc.force_n, sc.velocity_m_per_s),
        ),
        rig.kind,
        Conventions::Derived,
        Contact::Unilateral,
    )
    .unwrap();
    let dt_tau = sc.omega_rad_per_s * dt;
    let vb = rig.params().vb;
    let settings = Settings {
        rtol: 1e-12,
        atol: 1e-15,
        t_end: (n - 1) as f64 * dt_tau,
        max_step: dt_tau,
        ..Settings::default()
    };
    let x0 = [0.0, vb, 0.0, 0.0];
    let mut sim = Simulator::new(model.clone(), &x0[..model.dim()], 0.0, settings).unwrap();
    let mut rec = TrajectoryRecorder::uniform(0.0, dt_tau);
    sim.run(&mut rec).unwrap();
    rec.finish(sim.time(), sim.state(), sim.phase());
    assert_eq!(rec.len(), n);
    let stick: Vec<bool> = rec.phase.iter().map(|&p| p == Phase::Stick).collect();
    let onsets = (1..n).filter(|&k| stick[k] && !stick[k - 1]).collect();
    let breakaways = (1..n).filter(|&k| !stick[k] && stick[k - 1]).collect();
    let peak_speed = rec
        .x
        .iter()
        .zip(&stick)
        .filter(|(_, &s)| !s)
        .map(|(s, _)| (vb - s[1]).abs() * sc.velocity_m_per_s)
        .fold(0.0, f64::max);
    Truth {
        x: rec.x.iter().map(|s| s[0] * sc.length_m).collect(),
        y: rec.x.iter().map(|s| s[2] * sc.length_m).collect(),
        onsets,
        breakaways,
        peak_speed,
    }
}

fn block_law(negative: Branch) -> Asymmetric {
    Asymmetric::new(negative.mirrored(), negative)
}

/// Every fitted parameter times 1 ± `by`, the signs drawn from `rng`.
fn perturbed(b: &Branch, by: f64, rng: &mut Rng) -> Branch {
    let (mut p, fixed) = b.slices();
    for v in &mut p {
        *v *= 1.0 + by * rng.sign();
    }
    Branch::from_slices(b.form(), &p, &fixed).unwrap()
}

/// |Ts error|/|Ts| and max over [0, v_peak] of |T error|/|Ts|.
fn errors(fit: &Branch, truth: &Branch, peak: f64) -> (f64, f64) {
    let ts = truth.static_value().abs();
    let curve = (0..=200)
        .map(|i| {
            let v = peak * i as f64 / 200.0;
            (fit.eval(v).0 - truth.eval(v).0).abs()
        })
        .fold(0.0, f64::max);
    (
        (fit.static_value() - truth.static_value()).abs() / ts,
        curve / ts,
    )
}

fn fitted_branch(fit: &BranchFit) -> Branch {
    Branch::from_params(fit.form, &fit.params).unwrap()
}

/// A noisy twin: measured x, cycles restarted at the samples
/// `restarts` (the measured x there, v = belt).
fn cycles_at(x: &[f64], restarts: &[usize]) -> Vec<Cycle> {
    let points: Vec<(usize, [f64; 4])> = restarts
        .iter()
        .map(|&k| (k, [x[k], BELT, 0.0, 0.0]))
        .collect();
    Cycle::between(&points)
}

fn noisy(x: &[f64], sigma: f64, rng: &mut Rng) -> Vec<f64> {
    x.iter().map(|v| v + sigma * rng.gauss()).collect()
}

/// σx such that the central-difference velocity noise σx/(√2·dt) is
/// 0.7 mm/s, about half the peak slip speed.
const SIGMA: f64 = 0.5e-6;

/// The cycles of the twin: `count` of them after two of transient.
fn window(t: &Truth, count: usize) -> Vec<usize> {
    t.onsets[2..3 + count].to_vec()
}

fn fit_block(
    x: &[f64],
    cycles: &[Cycle],
    start: Branch,
    options: &OutputErrorOptions,
) -> OutputErrorFit {
    fit_output_error(
        &slider(),
        &Measurement {
            dt_s: DT,
            x_m: x,
            y_m: None,
            counted: None,
        },
        cycles,
        BranchRole::Mirror,
        BranchRole::Free(start),
        options,
    )
    .unwrap()
}

#[test]
fn the_twins_are_paper_on_paper_stick_slip() {
    // The twins' claims: slips of 5–20 samples, kinetic 15–30 % below
    // static over the slip speeds, velocity noise comparable to them.
    for truth in [linear_truth(), stribeck_truth()] {
        let t = simulate_truth(&slider(), &block_law(truth), DT, 3000);
        assert!(t.onsets.len() > 20, "{} onsets", t.onsets.len());
        for (&b, &o) in t
            .breakaways
            .iter()
            .zip(t.onsets.iter().skip_while(|&&o| o < t.breakaways[0]))
        {
            let slip = o - b;
            assert!(
                (5..=20).contains(&slip),
                "{}: slip of {slip} samples",
                truth.form()
            );
        }
        let ts = truth.static_value();
        let drop = 1.0 - truth.eval(t.peak_speed).0 / ts;
        assert!(
            (0.15..=0.3).contains(&drop),
            "{}: drop {drop}",
            truth.form()
        );
        let sigma_v = SIGMA / (2f64.sqrt() * DT);
        assert!(
            sigma_v > 0.3 * t.peak_speed,
            "{sigma_v} vs {}",
            t.peak_speed
        );
    }
}

#[test]
fn jacobian_steps_agree() {
    // The step rule (η = rtol^(1/3), scaled by each column's
    // sensitivity, see `Solver::jacobians`) against η/4: both
    // approximate the
    // same derivative, with truncation error O(η²) (16× smaller for
    // η/4) and simulation noise ~rtol/η (4× larger), ~1e-7 of a
    // column's scale each. The outputs are C¹, not C², in the
    // parameters: where an event (a slip's end, where the acceleration
    // jumps) passes a sample within the step, the central difference
    // is off by O(η)·Δẍ·(∂t_event/∂θ)², which for ts is a few 1e-3 of
    // the column at that one sample. So: every entry to 1e-5 of its
    // column's largest, but for at most 2 samples per column and
    // cycle, and the columns to 1e-4 in the 2-norm (measured: 1e-6,
    // and the median entry to 1e-12).
    let truth = stribeck_truth();
    let t = simulate_truth(&slider(), &block_law(truth), DT, 1200);
    let mut rng = Rng(5);
    let x = noisy(&t.x, SIGMA, &mut rng);
    let cycles = cycles_at(&x, &window(&t, 4));
    let options = OutputErrorOptions {
        static_scan: None,
        shape_scan: None,
        ..OutputErrorOptions::default()
    };
    let data = Measurement {
        dt_s: DT,
        x_m: &x,
        y_m: None,
        counted: None,
    };
    let (pb, prep) = prepare(
        &slider(),
        &data,
        &cycles,
        [BranchRole::Mirror, BranchRole::Free(truth)],
        &options,
    )
    .unwrap();
    let eta = options.rtol.cbrt();
    let mut solver = Solver {
        pb: &pb,
        sensitivity: vec![1.0; prep.u.len()],
        active: prep.active,
        u: prep.u,
        w: prep.w,
        evaluations: 0,
        step: eta,
        nuisance_sensitivity: prep.nuisance_sensitivity,
        fd_warnings: Vec::new(),
    };
    let base = solver.evaluate(&solver.u.clone(), &solver.w.clone());
    // The first Jacobian sets the sensitivities of the step rule.
    solver.jacobians(&base);
    let (s1, n1) = (
        solver.sensitivity.clone(),
        solver.nuisance_sensitivity.clone(),
    );
    let (j1, w1) = solver.jacobians(&base);
    (solver.sensitivity, solver.nuisance_sensitivity) = (s1, n1);
    solver.step = eta / 4.0;
    let (j2, w2) = solver.jacobians(&base);
    assert!(w1.is_empty() && w2.is_empty());
    let cols = pb.p + pb.q;
    assert_eq!(cols, 4);
    let (mut median, mut worst) = (0.0f64, 0.0f64);
    for (a, b) in j1.iter().zip(&j2) {
        for c in 0..cols {
            let (ca, cb) = (a.column(c), b.column(c));
            let scale = ca.amax();
            assert!(scale > 0.0, "column {c} is zero");
            let mut d: Vec<f64> = (0..ca.len())
                .map(|i| (ca[i] - cb[i]).abs() / scale)
                .collect();
            let off = d.iter().filter(|&&v| v > 1e-5).count();
            assert!(
                off <= 2,
                "column {c}: {off} samples differ by more than 1e-5"
            );
            let rel = (ca - cb).norm() / ca.norm();
            assert!(rel <= 1e-4, "column {c}: relative difference {rel:e}");
            d.sort_by(f64::total_cmp);
            median = median.max(d[d.len() / 2]);
            worst = worst.max(rel);
        }
    }
    eprintln!(
        "Jacobian η vs η/4: median entry difference {median:.2e} of the column's largest, worst column 2-norm difference {worst:.2e}"
    );
}

/// Fits `truth` on `seeds` twins from starts perturbed by ±20 %; returns
/// the worst static and curve errors.
fn recover(truth: Branch, seeds: std::ops::Range<u64>, cycles: usize) -> (f64, f64) {
    let t = simulate_truth(&slider(), &block_law(truth), DT, 3600);
    let restarts = window(&t, cycles);
    let mut worst = (0.0f64, 0.0f64);
    for seed in seeds {
        let mut rng = Rng(seed);
        let x = noisy(&t.x, SIGMA, &mut rng);
        let start = perturbed(&truth, 0.2, &mut rng);
        let fit = fit_block(
            &x,
            &cycles_at(&x, &restarts),
            start,
            &OutputErrorOptions::default(),
        );
        let b = fit.negative.as_ref().unwrap();
        let (e_ts, e_curve) = errors(&fitted_branch(b), &truth, t.peak_speed);
        eprintln!(
            "{} seed {seed}: Ts error {:.3} %, curve error {:.3} %, rmse {:.3} µm, {} iterations, {} simulations, warnings {:?}",
            truth.form(),
            100.0 * e_ts,
            100.0 * e_curve,
            1e6 * fit.displacement_rmse_m,
            fit.iterations,
            fit.evaluations,
            fit.warnings
        );
        // The residuals are the noise: the fit explains the motion.
        assert!(
            (fit.displacement_rmse_m / SIGMA - 1.0).abs() < 0.1,
            "rmse {}",
            fit.displacement_rmse_m
        );
        worst = (worst.0.max(e_ts), worst.1.max(e_curve));
    }
    worst
}

#[test]
fn a_stribeck_branch_is_recovered_from_noisy_displacement() {
    let (ts, curve) = recover(stribeck_truth(), 1..6, 20);
    assert!(ts < 0.03 && curve < 0.05, "Ts {ts}, curve {curve}");
}

#[test]
fn a_linear_branch_is_recovered_from_noisy_displacement() {
    let (ts, curve) = recover(linear_truth(), 11..16, 20);
    assert!(ts < 0.03 && curve < 0.05, "Ts {ts}, curve {curve}");
}

#[test]
fn restarts_off_by_a_sample_or_by_sigma_are_harmless() {
    // The restart detection (someone else's) will be off by a sample
    // now and then, and its position is one noisy sample: restarts
    // moved by ±1 sample and positions by a further ±σ; with the
    // restart states fitted (the default) and, for the record, not.
    let truth = stribeck_truth();
    let t = simulate_truth(&slider(), &block_law(truth), DT, 3600);
    let restarts = window(&t, 20);
    for seed in [21, 22] {
        let mut rng = Rng(seed);
        let x = noisy(&t.x, SIGMA, &mut rng);
        let start = perturbed(&truth, 0.2, &mut rng);
        let moved: Vec<usize> = restarts
            .iter()
            .map(|&k| if rng.sign() > 0.0 { k + 1 } else { k - 1 })
            .collect();
        let mut cycles = cycles_at(&x, &moved);
        for c in &mut cycles {
            c.state[0] += SIGMA * rng.sign();
        }
        let mut variants = vec![("onsets ±1, x0 ± σ", OutputErrorOptions::default())];
        if seed == 21 {
            variants.push((
                "onsets ±1, x0 ± σ, restarts not fitted",
                OutputErrorOptions {
                    fit_restarts: false,
                    ..OutputErrorOptions::default()
                },
            ));
        }
        for (what, options) in variants {
            let fit = fit_block(&x, &cycles, start, &options);
            let b = fit.negative.as_ref().unwrap();
            let (e_ts, e_curve) = errors(&fitted_branch(b), &truth, t.peak_speed);
            eprintln!(
                "seed {seed}, {what}: Ts error {:.3} % (± {:.3} %), curve error {:.3} %, rmse {:.3} µm",
                100.0 * e_ts,
                100.0 * b.stderr["ts"] / truth.static_value().abs(),
                100.0 * e_curve,
                1e6 * fit.displacement_rmse_m
            );
            if options.fit_restarts {
                assert!(
                    e_ts < 0.03 && e_curve < 0.05,
                    "{what}: Ts {e_ts}, curve {e_curve}"
                );
            }
        }
    }
}

/// Spread of the estimates against the mean reported stderr, and the
/// share of 95 % intervals that cover the truth, over `seeds` twins.
fn coverage(seeds: u64) -> Vec<(String, f64, f64, f64)> {
    let truth = stribeck_truth();
    let t = simulate_truth(&slider(), &block_law(truth), DT, 3600);
    let restarts = window(&t, 20);
    let names = stribeck::FORM.fitted();
    let mut est = vec![Vec::new(); names.len()];
    let mut se = vec![Vec::new(); names.len()];
    for seed in 0..seeds {
        let mut rng = Rng(1000 + seed);
        let x = noisy(&t.x, SIGMA, &mut rng);
        // From the truth, without the scans: this is about the
        // optimum's statistics, not about finding it.
        let options = OutputErrorOptions {
            static_scan: None,
            shape_scan: None,
            ..OutputErrorOptions::default()
        };
        let fit = fit_block(&x, &cycles_at(&x, &restarts), truth, &options);
        let b = fit.negative.unwrap();
        for (j, name) in names.iter().enumerate() {
            est[j].push(b.params[*name]);
            se[j].push(b.stderr[*name]);
        }
    }
    let (fitted, _) = truth.slices();
    names
        .iter()
        .enumerate()
        .map(|(j, name)| {
            let n = est[j].len() as f64;
            let mean = est[j].iter().sum::<f64>() / n;
            let sd = (est[j].iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            let mean_se = se[j].iter().sum::<f64>() / n;
            let covered = est[j]
                .iter()
                .zip(&se[j])
                .filter(|(e, s)| (*e - fitted[j]).abs() <= 1.96 * *s)
                .count() as f64
                / n;
            (name.to_string(), sd, mean_se, covered)
        })
        .collect()
}

#[test]
fn standard_errors_are_honest() {
    // Over 24 seeds the sample standard deviation of each estimate has
    // a relative sampling error of 1/√46 ≈ 15 %, so a factor 1.5 is a
    // 3σ bound; 95 % intervals cover the truth in 22.8 of 24 seeds on
    // average, and in at least 21 (87.5 %) with probability 0.97.
    for (name, sd, se, covered) in coverage(24) {
        eprintln!(
            "{name}: spread {sd:.4e}, mean stderr {se:.4e}, ratio {:.3}, coverage {:.1} %",
            sd / se,
            100.0 * covered
        );
        assert!(
            sd / se < 1.5 && se / sd < 1.5,
            "{name}: spread {sd} vs stderr {se}"
        );
        assert!(covered >= 0.85, "{name}: coverage {covered}");
    }
}

#[test]
fn a_noise_free_twin_is_recovered_exactly() {
    // Without noise the optimum is the truth: what is left is the
    // simulations' error (rtol 1e-10) and the stopping rule.
    let truth = stribeck_truth();
    let t = simulate_truth(&slider(), &block_law(truth), DT, 1600);
    let mut rng = Rng(3);
    let start = perturbed(&truth, 0.2, &mut rng);
    let fit = fit_block(
        &t.x,
        &cycles_at(&t.x, &window(&t, 8)),
        start,
        &OutputErrorOptions::default(),
    );
    let b = fit.negative.unwrap();
    let (fitted, _) = truth.slices();
    for (j, name) in stribeck::FORM.fitted().iter().enumerate() {
        let got = b.params[*name];
        assert!(
            (got - fitted[j]).abs() <= 1e-6 * fitted[j].abs(),
            "{name}: {got} vs {}",
            fitted[j]
        );
    }
    assert!(
        fit.displacement_rmse_m < 1e-6 * SIGMA,
        "{}",
        fit.displacement_rmse_m
    );
}

#[test]
fn a_two_dof_rig_recovers_the_seed_linear_branch() {
    // The seed's rig (recordings/rig.toml) and its measured law, T+
    // linear (Ts 3.63 N, Tmin 0.86 N at 0.27 m/s) fitted with T− held
    // at the seed's double exponential; 1 kHz, the laser's 5 µm and the
    // Hall sensor's 2.5 µm (of y = r·φ) of noise, vy for the restarts
    // from central differences of the noisy y.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/rig.toml");
    let rig = crate::model::rig::RigFile::read(&path)
        .unwrap()
        .physical(&path)
        .unwrap();
    let truth = linear::branch(3.63, 0.86, 0.27);
    let negative = double_exponential::branch(-5.94, 8.96e-4, 0.0342, 1.146, 0.30529, 0.0);
    let law = Asymmetric::new(truth, negative);
    let dt = 1e-3;
    let t = simulate_truth(&rig, &law, dt, 4000);
    let mut rng = Rng(77);
    let (sx, sy) = (5e-6, 2.5e-6);
    let x = noisy(&t.x, sx, &mut rng);
    let y = noisy(&t.y, sy, &mut rng);
    let vy = crate::compare::gradient(&y, dt);
    let restarts = t.onsets[2..t.onsets.len().min(17)].to_vec();
    assert!(restarts.len() >= 10, "{} onsets", t.onsets.len());
    let points: Vec<(usize, [f64; 4])> = restarts
        .iter()
        .map(|&k| (k, [x[k], rig.belt_speed_m_per_s, y[k], vy[k]]))
        .collect();
    let cycles = Cycle::between(&points);
    let start = perturbed(&truth, 0.2, &mut rng);
    let fit = fit_output_error(
        &rig,
        &Measurement {
            dt_s: dt,
            x_m: &x,
            y_m: Some(&y),
            counted: None,
        },
        &cycles,
        BranchRole::Free(start),
        BranchRole::Fixed(negative),
        &OutputErrorOptions::default(),
    )
    .unwrap();
    let b = fit.positive.as_ref().unwrap();
    let (e_ts, e_curve) = errors(&fitted_branch(b), &truth, t.peak_speed);
    eprintln!(
        "two-dof: Ts+ error {:.3} % (± {:.3} %), curve error {:.3} %, rmse x {:.2} µm, y {:.2} µm, noise estimates {:?} {:?}, {} iterations, {} simulations, warnings {:?}",
        100.0 * e_ts,
        100.0 * b.stderr["ts"] / 3.63,
        100.0 * e_curve,
        1e6 * fit.displacement_rmse_m,
        1e6 * fit.angle_rmse_m.unwrap(),
        fit.x_noise_m,
        fit.y_noise_m,
        fit.iterations,
        fit.evaluations,
        fit.warnings
    );
    assert!(fit.negative.is_none());
    assert!(e_ts < 0.03 && e_curve < 0.05, "Ts {e_ts}, curve {e_curve}");
}

/// The simple back-solve of the same twin: x filtered (elliptic, 4th
/// order, zero phase), differentiated twice by central differences,
/// F = m·a + k·x on the samples slipping negative by more than 3 noise
/// levels of the filtered velocity, fitted by `fit_branch`; and its
/// breakaway force, F at the last sample before each slip, averaged.
/// Returns the fit, the breakaway estimate of Ts and the slip-speed
/// threshold.
fn back_solve(x: &[f64], form: Form, cutoff_hz: f64) -> Option<(BranchFit, f64, f64)> {
    let design = EllipticSpec::lowpass(4, 0.1, 60.0, cutoff_hz, 1.0 / DT)
        .design()
        .ok()?;
    let xf = design.sos.filtfilt(x, PadLen::Decay).ok()?;
    let v = crate::compare::gradient(&xf, DT);
    let a = crate::compare::gradient(&v, DT);
    let mut dev: Vec<f64> = v.iter().map(|s| (s - BELT).abs()).collect();
    dev.sort_by(f64::total_cmp);
    let threshold = 3.0 * 1.4826 * dev[dev.len() / 2];
    let (mut speed, mut force, mut breakaway) = (Vec::new(), Vec::new(), Vec::new());
    let mut slipping = false;
    for k in 10..x.len() - 10 {
        let v_rel = BELT - v[k];
        let f = MASS * a[k] + SPRING * xf[k];
        if v_rel < -threshold {
            if !slipping {
                breakaway.push(MASS * a[k - 1] + SPRING * xf[k - 1]);
            }
            slipping = true;
            speed.push(-v_rel);
            force.push(f);
        } else {
            slipping = false;
        }
    }
    let ts = breakaway.iter().sum::<f64>() / breakaway.len().max(1) as f64;
    let fit = fit_branch(
        form,
        &BranchData {
            speed: &speed,
            force: &force,
            weight: None,
        },
        &FitOptions::default(),
    )
    .ok()?;
    Some((fit, ts, threshold))
}

#[test]
fn output_error_against_the_back_solve() {
    // The back-solve's bias from filtering the short slips against
    // output error on the same twins (printed; asserted only that
    // output error does much better). Errors
    // in % of |Ts|: the fitted branch's static value, the breakaway
    // force, and the curve over the speeds the back-solve saw
    // (threshold … peak) and over all slip speeds (0 … peak).
    for truth in [stribeck_truth(), linear_truth()] {
        let t = simulate_truth(&slider(), &block_law(truth), DT, 3600);
        let restarts = window(&t, 20);
        let lo = restarts[0];
        let hi = restarts[restarts.len() - 1];
        let ts = truth.static_value().abs();
        let curve_between = |b: &Branch, v0: f64| {
            (0..=200)
                .map(|i| {
                    let v = v0 + (t.peak_speed - v0) * i as f64 / 200.0;
                    (b.eval(v).0 - truth.eval(v).0).abs()
                })
                .fold(0.0, f64::max)
                / ts
        };
        for seed in [31, 32] {
            let mut rng = Rng(seed);
            let x = noisy(&t.x, SIGMA, &mut rng);
            // The back-solve's best static value (fitted or breakaway)
            // and curve over its own speeds, over the cutoffs.
            let (mut best_ts, mut best_curve) = (f64::INFINITY, f64::INFINITY);
            for cutoff in [100.0, 200.0, 400.0] {
                match back_solve(&x[lo..hi], truth.form(), cutoff) {
                    Some((fit, breakaway, threshold)) => {
                        let b = fitted_branch(&fit);
                        best_ts = best_ts
                            .min((b.static_value() - truth.static_value()).abs() / ts)
                            .min((breakaway - truth.static_value()).abs() / ts);
                        best_curve = best_curve.min(curve_between(&b, threshold));
                        eprintln!(
                            "back-solve {} seed {seed} at {cutoff} Hz: Ts (fit) {:.1} %, Ts (breakaway) {:.1} %, curve over {:.2}…{:.2} mm/s {:.1} %, over 0…peak {:.1} %",
                            truth.form(),
                            100.0 * (b.static_value() - truth.static_value()).abs() / ts,
                            100.0 * (breakaway - truth.static_value()).abs() / ts,
                            1e3 * threshold,
                            1e3 * t.peak_speed,
                            100.0 * curve_between(&b, threshold),
                            100.0 * curve_between(&b, 0.0)
                        );
                    }
                    None => eprintln!(
                        "back-solve {} seed {seed} at {cutoff} Hz: no fit",
                        truth.form()
                    ),
                }
            }
            let start = perturbed(&truth, 0.2, &mut rng);
            let fit = fit_block(
                &x,
                &cycles_at(&x, &restarts),
                start,
                &OutputErrorOptions::default(),
            );
            let b = fitted_branch(fit.negative.as_ref().unwrap());
            let (oe_ts, oe_curve) = (
                (b.static_value() - truth.static_value()).abs() / ts,
                curve_between(&b, 0.0),
            );
            eprintln!(
                "output error {} seed {seed}: Ts {:.2} %, curve over 0…peak {:.2} %",
                truth.form(),
                100.0 * oe_ts,
                100.0 * oe_curve
            );
            // Measured: a tenth of the back-solve's best Ts error and
            // under half its curve error (which is over fewer speeds).
            assert!(oe_ts < 0.5 * best_ts, "Ts: {oe_ts} vs {best_ts}");
            assert!(
                oe_curve < 0.5 * best_curve,
                "curve: {oe_curve} vs {best_curve}"
            );
        }
    }
}

#[test]
fn what_the_motion_cannot_tell_is_a_warning() {
    // A Stribeck drop over 10 µm/s, a hundredth of the slip speeds, is
    // a step for the motion: vs is not determined (at a bound, or with
    // a huge or infinite stderr), and the fit says so by name. A cycle
    // cut to its first 20 samples of stick never slips; a solve limited
    // to 2 iterations says that it stopped early.
    let truth = stribeck::branch(-0.4 * MASS * G, -0.3 * MASS * G, 1e-5);
    let t = simulate_truth(&slider(), &block_law(truth), DT, 1800);
    let mut rng = Rng(8);
    let x = noisy(&t.x, SIGMA, &mut rng);
    let restarts = window(&t, 8);
    let mut cycles = cycles_at(&x, &restarts);
    let last = cycles.pop().unwrap();
    let cut = last.start + 20;
    cycles.push(Cycle { end: cut, ..last });
    cycles.push(Cycle {
        start: cut,
        state: [x[cut], BELT, 0.0, 0.0],
        ..last
    });
    let fit = fit_block(&x, &cycles, truth, &OutputErrorOptions::default());
    let b = fit.negative.as_ref().unwrap();
    assert!(
        b.warnings.iter().any(|w| w.contains("`vs`")),
        "{:?}",
        b.warnings
    );
    assert!(
        fit.warnings
            .iter()
            .any(|w| w.contains("never slip") && w.contains(&format!("sample {}", last.start))),
        "{:?}",
        fit.warnings
    );
    let report = &fit.cycle_reports[cycles.len() - 2];
    assert!(report.used && !report.slips_negative && !report.slips_positive);
    // The static value and the kinetic level are still determined.
    assert!((b.params["ts"] / truth.static_value() - 1.0).abs() < 0.01);
    assert!((b.params["td"] / -0.3 / MASS / G - 1.0).abs() < 0.03);
    let short = fit_block(
        &x,
        &cycles,
        perturbed(&truth, 0.2, &mut rng),
        &OutputErrorOptions {
            max_iters: 2,
            ..OutputErrorOptions::default()
        },
    );
    assert_eq!(short.iterations, 2);
    assert!(
        short.warnings.iter().any(|w| w.contains("max_iters")),
        "{:?}",
        short.warnings
    );
}

#[test]
fn bad_inputs_give_named_errors() {
    let truth = stribeck_truth();
    let x = vec![0.0; 100];
    let good = [Cycle {
        start: 10,
        end: 50,
        state: [0.0, BELT, 0.0, 0.0],
        breakaway_n: None,
    }];
    let run = |x: &[f64],
               cycles: &[Cycle],
               pos: BranchRole,
               neg: BranchRole,
               options: OutputErrorOptions| {
        fit_output_error(
            &slider(),
            &Measurement {
                dt_s: DT,
                x_m: x,
                y_m: None,
                counted: None,
            },
            cycles,
            pos,
            neg,
            &options,
        )
        .unwrap_err()
    };
    let free = BranchRole::Free(truth);
    let opts = OutputErrorOptions::default();
    assert_eq!(
        run(&x, &[], BranchRole::Mirror, free, opts),
        OutputErrorError::NoCycles
    );
    let e = run(
        &x,
        &[Cycle {
            start: 90,
            end: 120,
            ..good[0]
        }],
        BranchRole::Mirror,
        free,
        opts,
    );
    assert!(
        matches!(
            e,
            OutputErrorError::InvalidCycle {
                cycle: 0,
                start: 90,
                end: 120,
                samples: 100
            }
        ),
        "{e}"
    );
    let e = run(
        &x,
        &[
            good[0],
            Cycle {
                start: 40,
                end: 60,
                ..good[0]
            },
        ],
        BranchRole::Mirror,
        free,
        opts,
    );
    assert!(
        matches!(
            e,
            OutputErrorError::OverlappingCycles {
                cycle: 1,
                start: 40,
                previous: 0,
                previous_end: 50
            }
        ),
        "{e}"
    );
    let mut bad = x.clone();
    bad[33] = f64::NAN;
    let e = run(&bad, &good, BranchRole::Mirror, free, opts);
    assert!(
        matches!(
            e,
            OutputErrorError::NonFinite {
                what: "x",
                index: 33,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("x[33]"), "{e}");
    let e = run(
        &x,
        &[Cycle {
            state: [f64::INFINITY, 0.0, 0.0, 0.0],
            ..good[0]
        }],
        BranchRole::Mirror,
        free,
        opts,
    );
    assert!(
        matches!(
            e,
            OutputErrorError::InvalidRestart {
                cycle: 0,
                sample: 10,
                component: "x",
                ..
            }
        ),
        "{e}"
    );
    for value in [f64::NAN, 0.0] {
        let e = run(
            &x,
            &[Cycle {
                breakaway_n: Some(value),
                ..good[0]
            }],
            BranchRole::Mirror,
            free,
            opts,
        );
        assert!(
            matches!(
                e,
                OutputErrorError::InvalidBreakaway {
                    cycle: 0,
                    sample: 10,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("breakaway force"), "{e}");
    }
    let e = run(&x, &good, BranchRole::Free(truth), BranchRole::Mirror, opts);
    assert!(
        matches!(
            e,
            OutputErrorError::StaticSign {
                direction: "positive",
                ..
            }
        ),
        "{e}"
    );
    let e = run(
        &x,
        &good,
        BranchRole::Mirror,
        BranchRole::Fixed(truth),
        opts,
    );
    assert_eq!(e, OutputErrorError::NothingToFit);
    let e = run(&x, &good, BranchRole::Mirror, BranchRole::Mirror, opts);
    assert_eq!(e, OutputErrorError::MirrorOfMirror);
    let bad_branch = stribeck::branch(-0.04, -0.03, -1.0);
    let e = run(
        &x,
        &good,
        BranchRole::Mirror,
        BranchRole::Free(bad_branch),
        opts,
    );
    assert!(
        matches!(
            e,
            OutputErrorError::InvalidBranch {
                direction: "negative",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("negative.vs"), "{e}");
    let e = run(
        &x,
        &good,
        BranchRole::Mirror,
        free,
        OutputErrorOptions { rtol: 0.0, ..opts },
    );
    assert!(
        matches!(e, OutputErrorError::InvalidOption { name: "rtol", .. }),
        "{e}"
    );
    let e = run(
        &x,
        &good,
        BranchRole::Mirror,
        free,
        OutputErrorOptions {
            static_scan: Some(0.5),
            ..opts
        },
    );
    assert!(
        matches!(
            e,
            OutputErrorError::InvalidOption {
                name: "static_scan",
                ..
            }
        ),
        "{e}"
    );
    // A motion that never slips: x = 0 sticks at any static value.
    let e = run(&x, &good, BranchRole::Mirror, free, opts);
    assert_eq!(
        e,
        OutputErrorError::NeverSlips {
            direction: "negative"
        }
    );
    // A two-dof rig needs y.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/rig.toml");
    let rig = crate::model::rig::RigFile::read(&path)
        .unwrap()
        .physical(&path)
        .unwrap();
    let e = fit_output_error(
        &rig,
        &Measurement {
            dt_s: 1e-3,
            x_m: &x,
            y_m: None,
            counted: None,
        },
        &good,
        BranchRole::Free(truth.mirrored()),
        BranchRole::Mirror,
        &opts,
    )
    .unwrap_err();
    assert_eq!(e, OutputErrorError::MissingAngle);
    let e = fit_output_error(
        &rig,
        &Measurement {
            dt_s: 1e-3,
            x_m: &x,
            y_m: Some(&x[..50]),
            counted: None,
        },
        &good,
        BranchRole::Free(truth.mirrored()),
        BranchRole::Mirror,
        &opts,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            OutputErrorError::LengthMismatch {
                what: "y",
                expected: 100,
                found: 50
            }
        ),
        "{e}"
    );
}
