//! Dynamic friction laws' speed: LuGre (and Dahl, GMS with 3 elements)
//! along 10⁶ samples of a measured-like reciprocating motion (target: under
//! 1 s), and the LuGre fit of the real tribometer recording, 42,000
//! samples read from t = 3.789 s (target: under 10 s), with its held-out
//! folds. The first run prints what the fit found.
//!
//! Run: `cargo bench --bench dynamic`. Measured on the project's 2-core
//! machine (AMD EPYC): LuGre along 10⁶ samples 13.2 ms (12.9 to 13.4),
//! Dahl 26.6 ms, GMS with 3 elements 9.3 ms; the LuGre fit of the real
//! recording with its five held-out folds 0.99 s (0.92 to 1.06), 93
//! iterations.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

use frictionlab::identify::dynamic::{identify, DynamicSettings, LawChoice};
use frictionlab::model::dynamic::{dahl, gms, lugre, Dynamic, DynamicLaw};
use frictionlab::model::form::coulomb;

/// A reciprocating motion of 230 µm strokes at 0.26 mm/s with 1 s dwells,
/// sampled at 200 Hz, quantised to 0.1 µm: `n` samples.
fn motion(n: usize) -> (Vec<f64>, Vec<f64>) {
    frictionlab::acquire::emulate::reciprocating_motion(
        230e-6,
        260e-6,
        1.0,
        200.0,
        n as f64 / 200.0,
        1e-7,
    )
}

fn law(kind: Dynamic, elements: usize, params: &[f64]) -> DynamicLaw {
    DynamicLaw {
        law: kind,
        elements,
        params: params.to_vec(),
        positive: coulomb::branch(2.3),
        negative: coulomb::branch(-2.25),
    }
}

/// The real recording: time, position (m) and friction (N, signed as the
/// model's), from t = 3.789 s where the contact is loaded.
fn tribometer() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fixtures/tribometer/test_data_2.txt"
    );
    let text = std::fs::read_to_string(path).expect("the fixture");
    let (mut t, mut x, mut f) = (Vec::new(), Vec::new(), Vec::new());
    for line in text.lines().skip(1) {
        let c: Vec<f64> = line
            .split('\t')
            .map(|v| v.parse().expect("a number"))
            .collect();
        if c[0] >= 6.8 && c[0] <= 210.7 {
            t.push(c[0]);
            x.push(c[2] * 1e-3);
            f.push(-c[3] * 1e-6);
        }
    }
    (t, x, f)
}

fn bench(c: &mut Criterion) {
    let (t, x) = motion(1_000_000);
    for (name, l) in [
        (
            "lugre along 1e6 samples",
            law(lugre::LAW, 1, &[6e4, 300.0, 0.0]),
        ),
        ("dahl along 1e6 samples", law(dahl::LAW, 1, &[6e4, 0.7])),
        (
            "gms(3) along 1e6 samples",
            law(gms::LAW, 3, &[1e5, 3e4, 1e4, f64::INFINITY, 0.0]),
        ),
    ] {
        c.bench_function(name, |b| b.iter(|| black_box(l.force_along(&t, &x, 0.0))));
    }
    let (t, x, f) = tribometer();
    let settings = DynamicSettings {
        law: LawChoice::Law(lugre::LAW),
        ..DynamicSettings::default()
    };
    let r = identify(&t, &x, &f, &settings).expect("a LuGre fit");
    let fit = r.fit.expect("the fit");
    println!(
        "LuGre fit of {} samples: {:?}, rmse {:.4} N, {} iterations",
        t.len(),
        fit.params,
        fit.rmse,
        fit.iterations
    );
    let mut group = c.benchmark_group("tribometer");
    group.sample_size(10);
    group.bench_function("lugre fit of the real recording", |b| {
        b.iter(|| black_box(identify(&t, &x, &f, &settings).expect("a fit")))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
