//! Chair reaction Φ at the hip (the paper's eq. 1, §8; docs/model.md §2): zero above H and
//! outside the seat span; spring/damper; horizontal damping limited by friction; J^T F torques.

use crate::common;

use synstand_core::chair::{chair_force, chair_torques};
use synstand_core::model::{Chair, Model};
use synstand_core::skeletal::{Chain, Kinematics, Vec2, Vec4};

fn chair() -> Chair {
    Model::default().chair
}

fn at(hip: Vec2, hip_vel: Vec2) -> Kinematics {
    Kinematics { hip, hip_vel, ..Default::default() }
}

#[test]
fn zero_above_the_seat_height() {
    let c = chair();
    let x = 0.5 * (c.seat_x_min_m + c.seat_x_max_m);
    for dy in [0.0, 1e-9, 0.01, 0.3] {
        for v in [Vec2::zeros(), Vec2::new(1.0, -2.0), Vec2::new(-1.0, 2.0)] {
            assert_eq!(chair_force(&c, &at(Vec2::new(x, c.height_m + dy), v)), Vec2::zeros(), "dy {dy}");
        }
    }
    // Just below H it pushes (at rest).
    assert!(chair_force(&c, &at(Vec2::new(x, c.height_m - 1e-3), Vec2::zeros())).y > 0.0);
}

#[test]
fn zero_outside_the_seat_span() {
    let c = chair();
    let y = c.height_m - 0.05;
    for x in [c.seat_x_min_m - 1e-6, c.seat_x_min_m - 0.2, c.seat_x_max_m + 1e-6, c.seat_x_max_m + 0.3] {
        assert_eq!(chair_force(&c, &at(Vec2::new(x, y), Vec2::zeros())), Vec2::zeros(), "x {x}");
    }
    for x in [c.seat_x_min_m, c.seat_x_max_m, 0.5 * (c.seat_x_min_m + c.seat_x_max_m)] {
        assert!(chair_force(&c, &at(Vec2::new(x, y), Vec2::zeros())).y > 0.0, "x {x} is on the seat");
    }
}

#[test]
fn disabled_chair_gives_nothing() {
    let mut c = chair();
    c.enabled = false;
    assert_eq!(chair_force(&c, &at(Vec2::new(-0.4, 0.3), Vec2::new(0.5, -0.5))), Vec2::zeros());
}

#[test]
fn spring_damper_and_friction_values() {
    let c = chair();
    let x = -0.4;
    let mut rng = common::Rng::new(17);
    for _ in 0..500 {
        let depth = rng.uniform(0.0, 0.1);
        let v = Vec2::new(rng.uniform(-2.0, 2.0), rng.uniform(-1.0, 1.0));
        let f = chair_force(&c, &at(Vec2::new(x, c.height_m - depth), v));
        // F_y = max(0, k (H − y) − c ẏ).
        let fy = (c.stiffness_npm * depth - c.damping_nspm * v.y).max(0.0);
        assert!((f.y - fy).abs() < 1e-9 * (1.0 + fy), "{} vs {fy}", f.y);
        // F_x = −c_x ẋ, limited to |F_x| ≤ μ F_y.
        let fx = (-c.horizontal_damping_nspm * v.x).clamp(-c.friction_coefficient * fy, c.friction_coefficient * fy);
        assert!((f.x - fx).abs() < 1e-9 * (1.0 + fx.abs()), "{} vs {fx}", f.x);
        assert!(f.x.abs() <= c.friction_coefficient * f.y * (1.0 + 1e-12));
        assert!(f.y >= 0.0, "the seat never pulls");
    }
    // Spot values with the paper's constants: 6 cm deep at rest → k · 0.06.
    let f = chair_force(&c, &at(Vec2::new(x, c.height_m - 0.06), Vec2::zeros()));
    assert!((f.y - c.stiffness_npm * 0.06).abs() < 1e-9);
    // Rising fast enough, the damper cancels the spring: no pull.
    let f = chair_force(&c, &at(Vec2::new(x, c.height_m - 0.01), Vec2::new(0.0, 10.0)));
    assert_eq!(f, Vec2::zeros());
    // Sliding at 0.1 m/s on a loaded seat: viscous, inside the friction cone.
    let f = chair_force(&c, &at(Vec2::new(x, c.height_m - 0.05), Vec2::new(0.1, 0.0)));
    assert!((f.x + c.horizontal_damping_nspm * 0.1).abs() < 1e-12);
    // Sliding fast on a barely loaded seat: limited by friction.
    let f = chair_force(&c, &at(Vec2::new(x, c.height_m - 1e-4), Vec2::new(3.0, 0.0)));
    assert!((f.x + c.friction_coefficient * f.y).abs() < 1e-12 && f.y > 0.0);
}

#[test]
fn chair_torques_are_the_hip_jacobian_transpose() {
    // Virtual work: τ = J_hipᵀ F_seat + J_kneeᵀ F_front, with J by finite differences of the
    // hip and knee positions (the seat acts on the hip, the chair's front face on the knee).
    let m = Model::default();
    let chain = Chain::new(&m);
    let mut rng = common::Rng::new(23);
    let (mut hits, mut knee_hits) = (0, 0);
    for _ in 0..2000 {
        let q = Vec4::new(rng.uniform(-0.3, 0.4), rng.uniform(1.2, 2.0), rng.uniform(0.5, 2.2), rng.uniform(-0.3, 0.5));
        let qd = rng.vec4(-1.0, 1.0);
        let k = chain.kinematics(&q, &qd);
        let (tau, f) = chair_torques(&m.chair, &chain, &k);
        let f_seat = synstand_core::chair::chair_force(&m.chair, &k);
        let f_front = Vec2::new(synstand_core::chair::knee_contact_torques(&m.chair, &chain, &k).1, 0.0);
        assert_eq!(f, f_seat + f_front);
        if f_front != Vec2::zeros() {
            knee_hits += 1;
        }
        if f == Vec2::zeros() {
            assert_eq!(tau, Vec4::zeros());
            continue;
        }
        hits += 1;
        let h = 1e-6;
        for j in 0..4 {
            let mut qp = q;
            let mut qm = q;
            qp[j] += h;
            qm[j] -= h;
            let dhip = (chain.joint_positions(&qp)[2] - chain.joint_positions(&qm)[2]) / (2.0 * h);
            let dknee = (chain.joint_positions(&qp)[1] - chain.joint_positions(&qm)[1]) / (2.0 * h);
            let expect = dhip.dot(&f_seat) + dknee.dot(&f_front);
            assert!((tau[j] - expect).abs() < 1e-5 * (1.0 + expect.abs()), "joint {j}: {} vs {expect}", tau[j]);
        }
        // The hip velocity in the kinematics is J θ̇.
        let mut v = Vec2::zeros();
        for j in 0..4 {
            let mut qp = q;
            let mut qm = q;
            qp[j] += 1e-6;
            qm[j] -= 1e-6;
            v += (chain.joint_positions(&qp)[2] - chain.joint_positions(&qm)[2]) / 2e-6 * qd[j];
        }
        assert!((k.hip_vel - v).norm() < 1e-6);
    }
    assert!(hits > 100, "too few samples in contact ({hits})");
    assert!(knee_hits > 20, "too few samples with the knee at the chair's front ({knee_hits})");
}
