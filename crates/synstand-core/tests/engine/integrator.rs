//! RK4 (docs/model.md §5) on its own, the floor reaction as the constraint force, determinism.

use crate::common;

use nalgebra::Vector2;
use synstand_core::integrator::rk4_step;
use synstand_core::model::Model;
use synstand_core::sim::simulate;
use synstand_core::skeletal::Vec2;
use synstand_core::Engine;

#[test]
fn rk4_is_the_fourth_order_taylor_step_on_linear_odes() {
    // x' = a x: one RK4 step multiplies by 1 + z + z²/2 + z³/6 + z⁴/24, z = a h.
    for (a, h) in [(-3.0, 0.01), (2.0, 0.05), (-50.0, 1e-3)] {
        let x1 = rk4_step(0.0, &Vector2::new(1.0, 0.0), h, |_, _, x| Some(Vector2::new(a * x[0], 0.0))).unwrap();
        let z: f64 = a * h;
        let poly = 1.0 + z + z * z / 2.0 + z.powi(3) / 6.0 + z.powi(4) / 24.0;
        assert!((x1[0] - poly).abs() < 1e-15 * poly.abs().max(1.0), "{} vs {poly}", x1[0]);
    }
    // Stage times t, t + h/2, t + h/2, t + h (stage numbers 0..3), and x' = t integrates exactly.
    let mut seen = vec![];
    let x1 = rk4_step(1.0, &Vector2::new(0.0, 0.0), 0.2, |s, t, _| {
        seen.push((s, t));
        Some(Vector2::new(t * t * t, 0.0))
    })
    .unwrap();
    assert_eq!(seen, vec![(0, 1.0), (1, 1.1), (2, 1.1), (3, 1.2)]);
    assert!((x1[0] - (1.2f64.powi(4) - 1.0) / 4.0).abs() < 1e-14, "cubic integrand must be exact");
    // A failing stage ends the step.
    assert!(rk4_step(0.0, &Vector2::new(1.0, 0.0), 0.1, |s, _, x| if s == 2 { None } else { Some(*x) }).is_none());
}

#[test]
fn floor_reaction_is_the_ankle_constraint_force() {
    // Passive release with the chair off: the only external forces are gravity and the floor,
    // so F_floor = M_total a_CoM + (M + m_feet) g, with a_CoM by differencing the recorded CoM.
    let m = common::passive_chain();
    let e = Engine::new(m.clone());
    // The first 0.5 s (after ≈ 0.55 s the whirling chain's kilonewton jolts make the
    // difference quotient itself the larger error).
    let tr = simulate(&e, Some(0.5), true).trajectory.unwrap();
    let h = m.simulation.dt_s;
    let (mm, g) = (m.total_mass_kg(), m.body.gravity_mps2);
    let com = |i: usize| Vec2::new(tr.com[2 * i], tr.com[2 * i + 1]);
    let mut worst = 0.0f64;
    for i in 2..tr.len() - 2 {
        // Fourth-order central difference of the recorded CoM.
        let acc = (-com(i + 2) + com(i + 1) * 16.0 - com(i) * 30.0 + com(i - 1) * 16.0 - com(i - 2)) / (12.0 * h * h);
        let expect = acc * mm + Vec2::new(0.0, (mm + m.body.feet_mass_kg) * g);
        let floor = Vec2::new(tr.force_floor[2 * i], tr.force_floor[2 * i + 1]);
        worst = worst.max((floor - expect).norm());
        assert!((floor - expect).norm() < 1e-5 + 1e-6 * expect.norm(), "t = {}: {floor:?} vs {expect:?}", tr.t[i]);
    }
    println!("floor reaction vs M a_CoM + weight: max |Δ| {worst:.3e} N");
    // Released from rest the chain at once accelerates down: the floor carries less than the weight.
    let f0 = Vec2::new(tr.force_floor[0], tr.force_floor[1]);
    assert!(f0.y < (mm + m.body.feet_mass_kg) * g, "released from rest the chain accelerates down");
}

#[test]
fn simulations_are_deterministic() {
    let e = Engine::new(Model::default());
    let a = simulate(&e, Some(3.0), true);
    let b = simulate(&e, Some(3.0), true);
    let (ta, tb) = (a.trajectory.unwrap(), b.trajectory.unwrap());
    assert_eq!(ta.q, tb.q);
    assert_eq!(ta.torque_postural, tb.torque_postural);
    assert_eq!(a.outcome.label, b.outcome.label);
    for (x, y) in a.outcome.metrics.iter().zip(b.outcome.metrics.iter()) {
        assert!(x == y || (x.is_nan() && y.is_nan()));
    }
    // Recording does not change the run.
    let c = simulate(&e, Some(3.0), false);
    assert!(c.trajectory.is_none());
    for (x, y) in a.outcome.metrics.iter().zip(c.outcome.metrics.iter()) {
        assert!(x == y || (x.is_nan() && y.is_nan()));
    }
}

#[test]
fn every_build_of_the_derivative_gives_the_portable_bits() {
    // `derivative` runs the widest build the CPU has (AVX-512, AVX2); each build must give the
    // portable build's bits (no FMA, correctly rounded operations only), else results would
    // depend on the machine. States from a default run plus random ones far from it (limits,
    // chair), in every build this CPU runs.
    use synstand_core::forward::{derivative_on, derivative_portable, Outputs, State};
    use synstand_core::postural::DelayLine;
    use synstand_core::sim::initial_state;
    use synstand_core::Isa;
    let e = Engine::new(Model::default());
    let run = simulate(&e, Some(1.5), true).trajectory.unwrap();
    let mut delay = DelayLine::new(0.0, e.model.simulation.dt_s, run.len());
    for i in 0..run.len() {
        let r = |v: &Vec<f64>| synstand_core::skeletal::Vec4::from_column_slice(&v[4 * i..4 * i + 4]);
        delay.push(r(&run.reference_q) - r(&run.q), r(&run.reference_qd) - r(&run.qd));
    }
    let ctl = synstand_core::forward::Control::new(delay.clone());
    let mut rng = common::Rng::new(7);
    let n_syn = e.model.synergies.len();
    let (mut o1, mut o2) = (
        Outputs { synergy_signals: vec![0.0; n_syn], ..Default::default() },
        Outputs { synergy_signals: vec![0.0; n_syn], ..Default::default() },
    );
    let mut compared = 0;
    for i in (0..run.len()).step_by(7) {
        let mut x: State = initial_state(&e.model);
        for k in 0..4 {
            x[k] = run.q[4 * i + k];
            x[4 + k] = run.qd[4 * i + k];
        }
        for j in 0..3 {
            let mut y = x;
            if j > 0 {
                for v in y.iter_mut() {
                    *v += rng.uniform(-1.5, 1.5);
                }
            }
            let t = run.t[i];
            let b = derivative_portable(&e, &ctl, t, &y, &mut o2);
            for isa in Isa::available() {
                match (derivative_on(isa, &e, &ctl, t, &y, &mut o1), b) {
                    (Some(a), Some(b)) => {
                        for (u, v) in a.iter().zip(b.iter()) {
                            assert_eq!(u.to_bits(), v.to_bits(), "{isa:?}: t = {t}, state {y:?}");
                        }
                        assert_eq!(o1.torque_muscle, o2.torque_muscle, "{isa:?}");
                        compared += 1;
                    }
                    (None, None) => {}
                    _ => panic!("the {isa:?} and portable builds disagree on validity at t = {t}"),
                }
            }
        }
    }
    assert!(compared > 500, "{compared}");
}

/// A whole run (the loop, the stance stage's internal model, the outcome) in every build this
/// CPU runs gives the portable build's bits in every recorded column and outcome metric: the
/// default model through a rise, stance engagement and quiet stance, and a push variant.
#[test]
fn every_build_of_a_whole_run_gives_the_portable_bits() {
    use synstand_core::sim::simulate_on;
    use synstand_core::Isa;
    let mut pushed = Model::default();
    pushed.perturbation.force_x_n = 60.0;
    pushed.perturbation.start_s = 2.5;
    for (name, model) in [("default", Model::default()), ("pushed", pushed)] {
        let e = Engine::new(model);
        let portable = simulate_on(Isa::Portable, &e, Some(3.0), true);
        let reference = portable.trajectory.as_ref().unwrap();
        assert!(portable.outcome.metric("stance_engaged_time_s").is_some_and(|t| t < 2.5), "{name}: the run reaches quiet stance");
        for isa in Isa::available() {
            let run = simulate_on(isa, &e, Some(3.0), true);
            for (k, (a, b)) in run.trajectory.as_ref().unwrap().columns().iter().zip(reference.columns()).enumerate() {
                assert_eq!(a.len(), b.len(), "{name}, {isa:?}: column {k}");
                assert!(a.iter().zip(b.iter()).all(|(u, v)| u.to_bits() == v.to_bits()), "{name}, {isa:?}: column {k} differs");
            }
            for (u, v) in run.outcome.metrics.iter().zip(portable.outcome.metrics.iter()) {
                assert_eq!(u.to_bits(), v.to_bits(), "{name}, {isa:?}: outcome metrics");
            }
        }
    }
    assert_eq!(Isa::available().first(), Some(&Isa::Portable));
    assert!(Isa::best().is_available());
}
