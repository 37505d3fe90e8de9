//! Synthetic twins of a block-only spring–slider for the tests: exact
//! stick lines and exact slip arcs (constant kinetic friction, a static
//! threshold drawn afresh for every event), then the hard features of real
//! recordings — Gaussian noise, impulsive spikes (some next to slips), slow
//! drift and ADC quantisation.
//!
//! In the puller's frame let `e` be the spring's extension beyond the
//! kinetic equilibrium (Fk/k). While the block sticks, e grows at the
//! puller speed V (x = −e + const falls at the stick velocity −V). A slip
//! starts when e reaches the event's threshold e0 = (Fs − Fk)/k; then
//! m·ü = k·e with u the block's position on the track, so
//!
//! ```text
//! e(τ) = e0·cos ωτ + (V/ω)·sin ωτ,   u̇(τ) = V·(1 − cos ωτ) + e0·ω·sin ωτ
//! ```
//!
//! and the block stops (u̇ = 0 again) at ωτ* = 2π − 2·atan(e0·ω/V), just
//! past π: the half cosine arc about the kinetic equilibrium. Everything
//! is exact, so the true slip samples are known exactly.

use std::f64::consts::PI;

/// xorshift64* with Box–Muller normals: deterministic, no dependency.
pub(crate) struct Rng(u64);

impl Rng {
    pub(crate) fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in (0, 1).
    pub(crate) fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    pub(crate) fn normal(&mut self) -> f64 {
        let (u, w) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * PI * w).cos()
    }

    pub(crate) fn below(&mut self, n: usize) -> usize {
        (self.uniform() * n as f64) as usize % n.max(1)
    }
}

/// What the twin looks like.
#[derive(Debug, Clone)]
pub(crate) struct TwinSpec {
    pub samples: usize,
    pub dt_s: f64,
    /// V > 0: the puller's speed; the surface moves at −V in its frame.
    pub puller_m_per_s: f64,
    /// π/(ω·dt): the duration of a slip, in samples.
    pub slip_samples: f64,
    /// Range of the per-event threshold excess e0 = (Fs − Fk)/k, drawn
    /// log-uniformly; the jump of an event is about 2·e0.
    pub excess_lo_m: f64,
    pub excess_hi_m: f64,
    pub sigma_m: f64,
    pub quantum_m: f64,
    /// Fraction of samples hit by a spike of ±10–50 σ.
    pub spike_fraction: f64,
    /// Amplitude of the slow drift (one period of a sine over the
    /// recording plus its second harmonic: it returns to its start, so it
    /// adds no net trend that would be indistinguishable from the stick
    /// velocity).
    pub drift_m: f64,
    pub seed: u64,
}

impl TwinSpec {
    /// The twin the detection tests use: 2 kHz, V = 200 µm/s; noise set
    /// so that the central-difference velocity noise σ/(√2·dt) equals the
    /// peak slip speed e0·ω of the median event (e0 = 10 µm); excesses
    /// log-uniform from σ/4 (jumps of σ/2, at the detection threshold for
    /// plateaus of a few hundred samples) to (10 µm)²/(σ/4), so the median
    /// stays 10 µm and the jumps span a factor 20 (5-sample slips) to 80
    /// (20-sample slips); spikes on 0.5 % of the samples, a slow drift, a
    /// 16-bit-like quantum of 0.4σ.
    pub(crate) fn hard(slip_samples: f64, samples: usize, seed: u64) -> TwinSpec {
        let dt_s = 5e-4;
        let median = 10e-6;
        let omega = PI / (slip_samples * dt_s);
        let sigma = median * omega * 2f64.sqrt() * dt_s;
        let lo = 0.25 * sigma;
        TwinSpec {
            samples,
            dt_s,
            puller_m_per_s: 2e-4,
            slip_samples,
            excess_lo_m: lo,
            excess_hi_m: median * median / lo,
            sigma_m: sigma,
            quantum_m: 0.4 * sigma,
            spike_fraction: 0.005,
            // Slow compared with a stick: the drift's speed stays below
            // 0.5 % of the stick velocity (4 µm over 100 000 samples of
            // 0.1 µm of stick motion each). A drift as fast as the stick
            // velocity's tolerance cannot be told from it over a stick.
            drift_m: 4e-6 * samples as f64 / 100_000.0,
            seed,
        }
    }
}

/// One true slip: the samples strictly inside the motion (between its
/// onset and arrest), `start..end`, and its jump in s = x − v_stick·t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TrueSlip {
    pub start: usize,
    pub end: usize,
    pub jump_m: f64,
}

#[derive(Debug, Clone)]
pub(crate) struct Twin {
    pub x: Vec<f64>,
    pub clean: Vec<f64>,
    pub slips: Vec<TrueSlip>,
    pub spikes: Vec<usize>,
    /// The true stick velocity, −V.
    pub stick_m_per_s: f64,
    pub spec: TwinSpec,
}

impl Twin {
    /// σ of the recorded noise: the Gaussian part and the quantisation
    /// (Sheppard: q²/12).
    pub(crate) fn effective_sigma(&self) -> f64 {
        (self.spec.sigma_m.powi(2) + self.spec.quantum_m.powi(2) / 12.0).sqrt()
    }
}

enum Phase {
    /// e = e_begin + v·(t − t_begin) until t_end.
    Stick {
        t_end: f64,
        t_begin: f64,
        e_begin: f64,
    },
    /// e = e0·cos ω(t − t_begin) + (v/ω)·sin ω(t − t_begin) until t_end.
    Slip { t_end: f64, t_begin: f64, e0: f64 },
}

/// The puller's motion, stick after slip over the spec's samples (each
/// slip's threshold drawn log-uniformly from `rng`), and the true slips
/// wholly inside the recording.
fn phases(spec: &TwinSpec, rng: &mut Rng) -> (Vec<Phase>, Vec<TrueSlip>) {
    let n = spec.samples;
    let v = spec.puller_m_per_s * spec.dt_s;
    let omega = PI / spec.slip_samples;
    let (ln_lo, ln_hi) = (spec.excess_lo_m.ln(), spec.excess_hi_m.ln());
    let draw = |rng: &mut Rng| (ln_lo + (ln_hi - ln_lo) * rng.uniform()).exp();

    let mut phases = Vec::new();
    let mut slips = Vec::new();
    let mut t = 0.0;
    let first = draw(rng);
    let mut e = first * (2.0 * rng.uniform() - 1.0);
    let mut e0 = first;
    while t < n as f64 {
        let t_hit = t + (e0 - e) / v;
        phases.push(Phase::Stick {
            t_end: t_hit,
            t_begin: t,
            e_begin: e,
        });
        let theta = 2.0 * PI - 2.0 * (e0 * omega / v).atan();
        let tau = theta / omega;
        let e_end = e0 * theta.cos() + (v / omega) * theta.sin();
        phases.push(Phase::Slip {
            t_end: t_hit + tau,
            t_begin: t_hit,
            e0,
        });
        let start = t_hit.floor() + 1.0;
        let end = (t_hit + tau).ceil().max(start + 1.0);
        if start >= 0.0 && end <= n as f64 {
            slips.push(TrueSlip {
                start: start as usize,
                end: end as usize,
                // s = x + V·t and x = offset − e.
                jump_m: e0 - e_end + v * tau,
            });
        }
        e = e_end;
        t = t_hit + tau;
        e0 = draw(rng);
    }
    (phases, slips)
}

/// The exact displacement x = offset − e of every sample through the
/// `phases`.
fn clean_signal(spec: &TwinSpec, phases: &[Phase]) -> Vec<f64> {
    let n = spec.samples;
    let v = spec.puller_m_per_s * spec.dt_s;
    let omega = PI / spec.slip_samples;
    let offset = -5e-4;
    let mut clean = Vec::with_capacity(n);
    let mut k = 0;
    for i in 0..n {
        let ti = i as f64;
        while k + 1 < phases.len()
            && match phases[k] {
                Phase::Stick { t_end, .. } | Phase::Slip { t_end, .. } => ti >= t_end,
            }
        {
            k += 1;
        }
        let ei = match phases[k] {
            Phase::Stick {
                t_begin, e_begin, ..
            } => e_begin + v * (ti - t_begin),
            Phase::Slip { t_begin, e0, .. } => {
                let w = omega * (ti - t_begin);
                e0 * w.cos() + (v / omega) * w.sin()
            }
        };
        clean.push(offset - ei);
    }
    clean
}

/// The `clean` displacement with a slow drift of random phases and
/// Gaussian noise added.
fn with_noise(spec: &TwinSpec, clean: &[f64], rng: &mut Rng) -> Vec<f64> {
    let n = spec.samples;
    let sigma = spec.sigma_m;
    let phi = 2.0 * PI * rng.uniform();
    let psi = 2.0 * PI * rng.uniform();
    let drift: Vec<f64> = (0..n)
        .map(|i| {
            let w = 2.0 * PI * i as f64 / n as f64;
            spec.drift_m * ((w + phi).sin() - phi.sin() + 0.5 * ((2.0 * w + psi).sin() - psi.sin()))
        })
        .collect();
    clean
        .iter()
        .zip(&drift)
        .map(|(&c, &d)| c + d + sigma * rng.normal())
        .collect()
}

/// Adds spikes to `x`: 70 % anywhere, 30 % on the sample just before a
/// slip or just after it; a third of them two samples wide. Returns the
/// samples hit, increasing.
fn add_spikes(spec: &TwinSpec, x: &mut [f64], slips: &[TrueSlip], rng: &mut Rng) -> Vec<usize> {
    let n = spec.samples;
    let sigma = spec.sigma_m;
    let count = (spec.spike_fraction * n as f64).round() as usize;
    let mut hit = vec![false; n];
    let mut spikes = Vec::new();
    let mut placed = 0;
    let mut tries = 0;
    while placed < count && tries < 100 * count.max(1) {
        tries += 1;
        let i = if rng.uniform() < 0.3 && !slips.is_empty() {
            let s = slips[rng.below(slips.len())];
            if rng.uniform() < 0.5 {
                s.start.saturating_sub(1)
            } else {
                s.end
            }
        } else {
            rng.below(n)
        };
        let wide = rng.uniform() < 1.0 / 3.0;
        let last = if wide { i + 1 } else { i };
        if last + 1 >= n || i == 0 || (i.saturating_sub(1)..=last + 1).any(|j| hit[j]) {
            continue;
        }
        let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
        let amplitude = sign * (10.0 + 40.0 * rng.uniform()) * sigma;
        x[i] += amplitude;
        hit[i] = true;
        spikes.push(i);
        if wide {
            x[last] += amplitude * (0.5 + 0.5 * rng.uniform());
            hit[last] = true;
            spikes.push(last);
        }
        placed += 1;
    }
    spikes.sort_unstable();
    spikes
}

/// Builds the twin. Times are in samples, speeds in m per sample.
pub(crate) fn generate(spec: &TwinSpec) -> Twin {
    let mut rng = Rng::new(spec.seed);
    let (phases, slips) = phases(spec, &mut rng);
    let clean = clean_signal(spec, &phases);
    let mut x = with_noise(spec, &clean, &mut rng);
    let spikes = add_spikes(spec, &mut x, &slips, &mut rng);
    if spec.quantum_m > 0.0 {
        for xi in &mut x {
            *xi = spec.quantum_m * (*xi / spec.quantum_m).round();
        }
    }
    Twin {
        x,
        clean,
        slips,
        spikes,
        stick_m_per_s: -spec.puller_m_per_s,
        spec: spec.clone(),
    }
}
