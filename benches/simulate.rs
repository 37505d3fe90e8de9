//! Simulation speed on the seed's Fig. 9 parameter set (μ1, derived,
//! unilateral contact): 20 000 time units at rtol 1e-9, atol 1e-12, events
//! located and counted, no trajectory kept — the case the target
//! names. `benches/scipy_baseline.py --case fig9 --t-end 20000 --rtol 1e-9
//! --atol 1e-12` times SciPy's `solve_ivp` (DOP853) on the same case.
//!
//! Run: `cargo bench --bench simulate`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

use frictionlab::model::{paper, Contact, Conventions, LawKind, Model, RigKind};
use frictionlab::simulate::{Settings, Simulator, Summary};

fn fig9() -> Model {
    Model::new(
        paper::fig9(),
        LawKind::Mu1,
        RigKind::TwoDof,
        Conventions::Derived,
        Contact::Unilateral,
    )
    .expect("valid Fig. 9 parameters")
}

fn bench(c: &mut Criterion) {
    let model = fig9();
    let settings = Settings {
        rtol: 1e-9,
        atol: 1e-12,
        t_end: 20_000.0,
        ..Settings::default()
    };
    let mut group = c.benchmark_group("simulate");
    group.sample_size(20);
    group.bench_function("fig9_20000_rtol1e-9", |b| {
        b.iter(|| {
            let mut sim =
                Simulator::new(model.clone(), &[0.0, -0.1, 0.0, -0.1], 0.0, settings).unwrap();
            let mut summary = Summary::from(0.0);
            sim.run(&mut summary).unwrap();
            black_box(summary.stick_fraction())
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
