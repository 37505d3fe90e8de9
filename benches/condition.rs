//! Zero-phase filtering speed: 10^7 samples through an 8th-order elliptic
//! low-pass (0.1 dB, 60 dB, 40 Hz at 1 kHz), SciPy's default padding — the
//! issue's case. `benches/scipy_filtfilt.py` times `scipy.signal.sosfiltfilt`
//! on the same array.
//!
//! Run: `cargo bench --bench condition`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

use frictionlab::condition::{EllipticSpec, PadLen};

/// The same deterministic test signal as `scipy_filtfilt.py`: a sine plus
/// a linear-congruential pseudo-noise.
pub fn signal(n: usize) -> Vec<f64> {
    let mut state: u64 = 12345;
    (0..n)
        .map(|i| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let noise = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            (i as f64 * 2e-3).sin() + 0.1 * noise
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let sos = EllipticSpec::lowpass(8, 0.1, 60.0, 40.0, 1000.0)
        .design()
        .expect("valid design")
        .sos;
    let x = signal(10_000_000);
    let mut group = c.benchmark_group("condition");
    group.sample_size(10);
    group.bench_function("sosfiltfilt_1e7_n8", |b| {
        b.iter(|| black_box(sos.filtfilt(black_box(&x), PadLen::Scipy).expect("filters")))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
