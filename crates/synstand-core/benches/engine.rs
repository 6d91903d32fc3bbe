//! Criterion benches (issue 2, item 9): one derivative evaluation, one RK4 step, one full 3 s
//! simulation (with and without recording); and the stages of the derivative, to see where
//! its time goes. `cargo bench -p synstand-core --bench engine` (add `-- --quick` for a fast pass).
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use synstand_core::forward::{derivative, part, Outputs};
use synstand_core::integrator::rk4_step;
use synstand_core::model::ParamValue;
use synstand_core::muscle::Vec12;
use synstand_core::passive::joint_resistance;
use synstand_core::postural::{postural_torque, DelayLine};
use synstand_core::reference;
use synstand_core::sim::{initial_state, simulate};
use synstand_core::skeletal::{solve_spd4, Vec4};
use synstand_core::synergy::activations;
use synstand_core::{Engine, Model};

fn benches(c: &mut Criterion) {
    let e = Engine::new(Model::default());
    let h = e.model.simulation.dt_s;
    // A mid-motion state (t = 0.8 s of a default run) and a full delay line behind it.
    let run = simulate(&e, Some(0.8), true).trajectory.unwrap();
    let mut x = initial_state(&e.model);
    let last = run.len() - 1;
    for k in 0..4 {
        x[k] = run.q[4 * last + k];
        x[4 + k] = run.qd[4 * last + k];
    }
    let mut delay = DelayLine::new(0.0, h, run.len());
    for i in 0..run.len() {
        let r = |v: &Vec<f64>| Vec4::from_column_slice(&v[4 * i..4 * i + 4]);
        delay.push(r(&run.reference_q) - r(&run.q), r(&run.reference_qd) - r(&run.qd));
    }
    let ctl = synstand_core::forward::Control::new(delay.clone());
    let t = run.t[last];
    let mut out = Outputs { synergy_signals: vec![0.0; e.model.synergies.len()], ..Default::default() };
    c.bench_function("derivative", |b| b.iter(|| derivative(&e, &ctl, black_box(t), black_box(&x), &mut out)));
    c.bench_function("rk4_step", |b| {
        b.iter(|| rk4_step(black_box(t), black_box(&x), h, |_, ts, xs| derivative(&e, &ctl, ts, xs, &mut out)))
    });
    c.bench_function("simulate_3s_no_record", |b| b.iter(|| simulate(black_box(&e), Some(3.0), false)));
    c.bench_function("simulate_3s_record", |b| b.iter(|| simulate(black_box(&e), Some(3.0), true)));

    // What each of issue 7's stages costs in a whole 3 s run: the default with one stage (or both)
    // switched off, beside the default above. (Switched off, the run is also another motion: the
    // cost difference is the stage's arithmetic plus how long the run lasts, all 3 s here.)
    let mut g = c.benchmark_group("simulate_3s_without");
    for (name, switches) in [
        ("intrinsic", &["intrinsic.enabled"][..]),
        ("stance", &["stance.enabled"][..]),
        ("intrinsic_and_stance", &["intrinsic.enabled", "stance.enabled"][..]),
    ] {
        let m = e.model.with_changes(switches.iter().map(|p| (*p, ParamValue::Bool(false)))).expect("known switches");
        let es = Engine::new(m);
        g.bench_function(name, |b| b.iter(|| simulate(black_box(&es), Some(3.0), false)));
    }
    g.finish();

    // Stages of one derivative.
    let (q, qd) = (part(&x, 0), part(&x, 1));
    let mut g = c.benchmark_group("stage");
    g.bench_function("skeletal_kinematics_mass_bias_solve", |b| {
        b.iter(|| {
            let k = e.chain.kinematics(black_box(&q), black_box(&qd));
            let (m, bias) = e.chain.mass_and_bias(&k);
            solve_spd4(&m, &(-bias))
        })
    });
    g.bench_function("reference_sample", |b| b.iter(|| reference::sample(&e.model.reference, black_box(t))));
    let mut sig = vec![0.0; e.model.synergies.len()];
    g.bench_function("synergy_activations", |b| b.iter(|| activations(&e.model.synergies, black_box(t), &mut sig)));
    let act = Vec12::repeat(0.3);
    g.bench_function("muscle_forces_torques", |b| {
        b.iter(|| e.muscles.torques(&e.muscles.forces(black_box(&q), black_box(&qd), black_box(&act))))
    });
    g.bench_function("joint_resistance", |b| b.iter(|| joint_resistance(&e.model.resistance, black_box(&q), black_box(&qd))));
    g.bench_function("delay_line_and_postural", |b| {
        b.iter(|| {
            let (dq, dqd) = delay.at(black_box(t) - e.model.postural.delay_s);
            postural_torque(&e.model.postural, &dq, &dqd, &part(&x, 2), &part(&x, 3))
        })
    });
    g.finish();
}

criterion_group!(engine, benches);
criterion_main!(engine);
