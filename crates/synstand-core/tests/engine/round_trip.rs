//! Forward ↔ inverse round trips (issue 2, item 8): on the exact states of a simulation of
//! the default model, the inverse dynamics returns the actuator torques the forward pass
//! applied (muscle + postural + impedance, less what the foot could not pass on) to ≤ 1e-9
//! relative; and rigid round trips.

use crate::common;

use synstand_core::forward::{derivative, Outputs, State};
use synstand_core::inverse::inverse_dynamics;
use synstand_core::model::Model;
use synstand_core::postural::DelayLine;
use synstand_core::sim::{floor_force, simulate};
use synstand_core::skeletal::{rigid_forward_dynamics, rigid_inverse_dynamics, Vec2, Vec4};
use synstand_core::Engine;

fn row4(v: &[f64], i: usize) -> Vec4 {
    Vec4::from_column_slice(&v[4 * i..4 * i + 4])
}
fn row2(v: &[f64], i: usize) -> Vec2 {
    Vec2::from_column_slice(&v[2 * i..2 * i + 2])
}

/// Check every recorded row of a run of `m`; returns (rows, max relative error).
fn check_run(m: Model) -> (usize, f64) {
    let e = Engine::new(m);
    let tr = simulate(&e, Some(3.0), true).trajectory.unwrap();
    let mut worst = 0.0f64;
    let mut chair_rows = 0;
    for i in 0..tr.len() {
        let (q, qd, qdd) = (row4(&tr.q, i), row4(&tr.qd, i), row4(&tr.qdd, i));
        let mut applied =
            row4(&tr.torque_muscle, i) + row4(&tr.torque_postural, i) + row4(&tr.torque_impedance, i) + row4(&tr.torque_intrinsic, i);
        // What the foot could not pass on to the floor (foot.rs) is not applied.
        applied[0] += tr.torque_foot[i];
        let inv = inverse_dynamics(&e, &q, &qd, &qdd);
        // Scale: the largest generalised force term in play (actuators, chair torques, inertia).
        let k = e.chain.kinematics(&q, &qd);
        let inertial = e.chain.mass_matrix(&k) * qdd;
        let scale = 1.0
            + applied.abs().max()
            + e.chain.bias_forces(&k).abs().max()
            + inertial.abs().max()
            + row4(&tr.torque_resistance, i).abs().max()
            + 2.0 * row2(&tr.force_chair, i).abs().max();
        let err = (inv.torque - applied).abs().max() / scale;
        assert!(err <= 1e-9, "row {i} (t = {}): inverse {:?} vs applied {:?}", tr.t[i], inv.torque, applied);
        worst = worst.max(err);
        // Chair and floor forces are the recorded ones.
        assert!((inv.force_chair - row2(&tr.force_chair, i)).abs().max() <= 1e-12 * (1.0 + inv.force_chair.abs().max()));
        assert!((inv.force_floor - row2(&tr.force_floor, i)).abs().max() <= 1e-9 * (1.0 + inv.force_floor.abs().max()));
        if inv.force_chair.y > 0.0 {
            chair_rows += 1;
        }
    }
    assert!(chair_rows > 0, "the run must start on the chair");
    (tr.len(), worst)
}

#[test]
fn inverse_returns_the_applied_torques_of_a_default_simulation() {
    let (n, worst) = check_run(Model::default());
    println!("default model: {n} rows, max relative torque error {worst:.2e}");
    assert!(n > 100);
}

#[test]
fn inverse_round_trip_with_each_element_switched() {
    // The variants: the paper's literal structure (no impedance), the reference-tracking
    // impedance, no delay, the scan's passive law, and a synergy shift.
    let mut variants = Vec::new();
    let mut m = Model::default();
    m.set_choice("impedance.form", "none").unwrap();
    variants.push(m);
    let mut m = Model::default();
    m.set_choice("impedance.form", "reference").unwrap();
    variants.push(m);
    let mut m = Model::default();
    m.set_param("postural.delay_s", 0.0).unwrap();
    m.set_param("postural.derivative_filter_hz", 0.0).unwrap();
    variants.push(m);
    let mut m = Model::default();
    m.set_choice("muscle_law.passive_law", "paper_scan").unwrap();
    m.set_param("synergy.1.onset_shift_s", -0.1).unwrap();
    variants.push(m);
    for m in variants {
        let (_, worst) = check_run(m);
        assert!(worst <= 1e-9);
    }
}

#[test]
fn inverse_matches_the_forward_derivative_on_random_states() {
    // Random states (many on the chair), random times: the forward pass's θ̈ fed back
    // gives the actuator torques it used.
    let e = Engine::new(Model::default());
    let mut delay = DelayLine::new(0.0, 1e-3, 100);
    let mut rng = common::Rng::new(29);
    for _ in 0..100 {
        delay.push(rng.vec4(-0.2, 0.2), rng.vec4(-1.0, 1.0));
    }
    let ctl = synstand_core::forward::Control::new(delay.clone());
    let mut out = Outputs { synergy_signals: vec![0.0; e.model.synergies.len()], ..Default::default() };
    let mut on_chair = 0;
    for _ in 0..2000 {
        let mut x = State::zeros();
        let q = Vec4::new(rng.uniform(-0.4, 0.5), rng.uniform(0.0, 2.2), rng.uniform(0.0, 2.2), rng.uniform(-0.4, 0.8));
        let qd = rng.vec4(-2.0, 2.0);
        for k in 0..4 {
            x[k] = q[k];
            x[4 + k] = qd[k];
            x[8 + k] = rng.uniform(-0.1, 0.1);
            x[12 + k] = rng.uniform(-0.5, 0.5);
            x[16 + k] = q[k] + rng.uniform(-0.1, 0.1);
        }
        for i in 0..12 {
            x[synstand_core::forward::STRETCH_AT + i] = rng.uniform(-0.002, 0.002);
            x[synstand_core::forward::BOND_AT + i] = rng.uniform(0.0, 1.0);
        }
        let t = rng.uniform(0.0, 3.0);
        derivative(&e, &ctl, t, &x, &mut out).unwrap();
        let inv = inverse_dynamics(&e, &q, &qd, &out.qdd);
        let mut applied = out.torque_muscle + out.torque_postural + out.torque_impedance + out.torque_intrinsic;
        applied[0] += out.torque_foot;
        let scale = 1.0 + applied.abs().max() + out.torque_chair.abs().max() + out.torque_resistance.abs().max();
        assert!((inv.torque - applied).abs().max() <= 1e-9 * scale, "{:?} vs {applied:?}", inv.torque);
        assert_eq!(inv.force_chair, out.force_chair);
        assert!((floor_force(&e, &out) - inv.force_floor).abs().max() <= 1e-9 * (1.0 + inv.force_floor.abs().max()));
        if out.force_chair.y > 0.0 {
            on_chair += 1;
        }
    }
    assert!(on_chair > 50, "too few states on the chair ({on_chair})");
}

#[test]
fn rigid_forward_inverse_round_trips() {
    let e = Engine::new(Model::default());
    let mut rng = common::Rng::new(31);
    for _ in 0..2000 {
        let q = rng.vec4(-3.2, 3.2);
        let qd = rng.vec4(-10.0, 10.0);
        let tau = rng.vec4(-300.0, 300.0);
        let qdd = rigid_forward_dynamics(&e.chain, &q, &qd, &tau).unwrap();
        let back = rigid_inverse_dynamics(&e.chain, &q, &qd, &qdd);
        let scale = 1.0 + tau.abs().max() + e.chain.bias_forces(&e.chain.kinematics(&q, &qd)).abs().max();
        assert!((back - tau).abs().max() <= 1e-10 * scale, "{back:?} vs {tau:?}");
        let qdd2 = rng.vec4(-50.0, 50.0);
        let tau2 = rigid_inverse_dynamics(&e.chain, &q, &qd, &qdd2);
        let fwd = rigid_forward_dynamics(&e.chain, &q, &qd, &tau2).unwrap();
        assert!((fwd - qdd2).abs().max() <= 1e-8 * (1.0 + qdd2.abs().max()), "{fwd:?} vs {qdd2:?}");
    }
}
