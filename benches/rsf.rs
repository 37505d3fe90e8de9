//! Rate-and-state speed: a velocity step over 100 Dc on the quasi-static
//! spring–slider at rtol 1e-10 (1 001 and 101 samples), the target
//! case;
//! a slide-hold-slide series with holds of 1 to 1000 s; and the inversion
//! of an 800-sample velocity step. `benches/rsf_scipy_baseline.py` times
//! SciPy's solve_ivp (LSODA, rtol 1e-10) on the same step.
//!
//! Run: `cargo bench --bench rsf`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

use frictionlab::identify::rsf::{invert, InvertOptions, StepData};
use frictionlab::model::rsf::{Evolution, RateState, StateParams};
use frictionlab::simulate::rsf::{run, Protocol, RunSettings, Slider};

/// The case of `rsf_scipy_baseline.py`: a = 0.01, b = 0.015, Dc = 10 µm,
/// ageing, k/N = 1e3 /m, 1 → 10 µm/s, 100 Dc after the step.
fn law() -> RateState {
    RateState {
        mu0: 0.6,
        a: 0.01,
        v0_m_per_s: 1e-6,
        states: vec![StateParams {
            b: 0.015,
            dc_m: 10e-6,
        }],
        evolution: Evolution::Ageing,
        regularised: false,
    }
}

fn bench(c: &mut Criterion) {
    let l = law();
    let slider = Slider::QuasiStatic {
        stiffness_per_m: 1e3,
    };
    let settings = RunSettings::default();
    let step = Protocol {
        segments: vec![(1e-9, 1e-6), (100.0, 10e-6)],
    };
    let mut group = c.benchmark_group("rsf");
    group.sample_size(30);
    // Every sample is a step's end: 1 001 samples bound the step count
    // from below; 101 samples let the steps follow the solution.
    group.bench_function("velocity_step_100dc_rtol1e-10", |b| {
        b.iter(|| black_box(run(&l, &slider, &step, 0.1, &settings).unwrap().mu.len()))
    });
    group.bench_function("velocity_step_100dc_rtol1e-10_101_samples", |b| {
        b.iter(|| black_box(run(&l, &slider, &step, 1.0, &settings).unwrap().mu.len()))
    });
    let shs = Protocol::slide_hold_slide(1e-6, 50e-6, &[1.0, 10.0, 100.0, 1000.0]);
    group.bench_function("slide_hold_slide_1_to_1000s", |b| {
        b.iter(|| black_box(run(&l, &slider, &shs, 1.0, &settings).unwrap().mu.len()))
    });
    let twin = Protocol::velocity_step(1e-6, 50e-6, 10e-6, 400e-6);
    let r = run(&l, &slider, &twin, twin.duration_s() / 799.0, &settings).unwrap();
    let data = StepData {
        t_s: &r.t_s,
        load_point_m: &r.load_point_m,
        mu: &r.mu,
    };
    group.bench_function("invert_800_samples", |b| {
        b.iter(|| {
            black_box(
                invert(&data, None, &InvertOptions::default())
                    .unwrap()
                    .iterations,
            )
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
