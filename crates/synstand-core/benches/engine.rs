//! Criterion benches: one derivative evaluation, one RK4 step, one full 3 s simulation.
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use synstand_core::forward::{derivative, Outputs};
use synstand_core::integrator::rk4_step;
use synstand_core::postural::DelayLine;
use synstand_core::sim::{initial_state, simulate};
use synstand_core::{Engine, Model};

fn benches(c: &mut Criterion) {
    let e = Engine::new(Model::default());
    let x = initial_state(&e.model);
    let mut delay = DelayLine::new(0.0, e.model.simulation.dt_s, 4);
    delay.push(Default::default(), Default::default());
    let mut out = Outputs { synergy_signals: vec![0.0; e.model.synergies.len()], ..Default::default() };
    c.bench_function("derivative", |b| b.iter(|| derivative(&e, &delay, black_box(0.8), black_box(&x), &mut out)));
    c.bench_function("rk4_step", |b| {
        b.iter(|| rk4_step(0.8, black_box(&x), 1e-3, |_, t, xs| derivative(&e, &delay, t, xs, &mut out)))
    });
    c.bench_function("simulate_3s_no_record", |b| b.iter(|| simulate(black_box(&e), Some(3.0), false)));
    c.bench_function("simulate_3s_record", |b| b.iter(|| simulate(black_box(&e), Some(3.0), true)));
}

criterion_group!(engine, benches);
criterion_main!(engine);
