//! Total-variation denoising speed: 10⁶ samples of a stick–slip-like
//! force (loading ramps of 500 to 5000 samples cut by drops of 5 samples,
//! plus white noise σ = 1e-3), λ from `lambda_for_noise` over 100 samples
//! (0.27), solved to a relative duality gap of 1e-9 — the case
//! (target: under 5 s). The iterations, gap and whether the active-set
//! polish finished the run are printed once before timing.
//!
//! Run: `cargo bench --bench tv`. Measured on the project's 2-core
//! machine: 2.12 s (2.08 to 2.15 s), 29 iterations, relative gap 1.5e-12,
//! polished.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

use frictionlab::condition::tv::{denoise, lambda_for_noise, TvSettings};

/// A deterministic stick–slip-like signal with a linear-congruential
/// pseudo-noise (uniform, scaled to standard deviation `sigma`).
pub fn signal(n: usize, sigma: f64) -> Vec<f64> {
    let mut state: u64 = 12345;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut out = Vec::with_capacity(n);
    let (mut level, mut until_slip, mut slipping, mut drop) = (0.3, 1000usize, 0usize, 0.0);
    for _ in 0..n {
        if slipping > 0 {
            level -= drop / 5.0;
            slipping -= 1;
        } else if until_slip == 0 {
            slipping = 5;
            drop = 0.005 + 0.025 * uniform();
            until_slip = 500 + (4500.0 * uniform()) as usize;
        } else {
            level += 1.2e-5;
            until_slip -= 1;
        }
        out.push(level + sigma * 12f64.sqrt() * (uniform() - 0.5));
    }
    out
}

fn bench(c: &mut Criterion) {
    let n = 1_000_000;
    let d = signal(n, 1e-3);
    let settings = TvSettings::new(lambda_for_noise(1e-3, 100.0));
    let r = denoise(&d, &settings).expect("converges");
    eprintln!(
        "tv 1e6: λ {:.4}, {} iterations, relative gap {:.3e}, polished {}",
        settings.lambda, r.iterations, r.relative_gap, r.polished
    );
    let mut group = c.benchmark_group("tv");
    group.sample_size(10);
    group.bench_function("denoise_1e6_gap_1e-9", |b| {
        b.iter(|| black_box(denoise(black_box(&d), &settings).expect("converges")))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
