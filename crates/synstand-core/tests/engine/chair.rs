//! Chair reaction Φ at the hip (the paper's eq. 1, §8; docs/model.md §2): zero above H and
//! outside the seat span; spring/damper; horizontal damping limited by friction; J^T F torques.

use crate::common;

use synstand_core::chair::{chair_force, chair_torques};
use synstand_core::forward::Engine;
use synstand_core::model::{Chair, Model};
use synstand_core::sim::{simulate, Trajectory};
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

/// The paper's seat (the default): its damper alone horizontally.
fn paper_chair() -> Chair {
    assert!(!chair().static_friction, "the default seat is the paper's");
    chair()
}

/// The seat with static friction (`chair.static_friction`, the `static_seat` variant).
fn static_chair() -> Chair {
    Chair { static_friction: true, ..chair() }
}

#[test]
fn spring_damper_and_friction_values() {
    let c = paper_chair();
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
fn static_friction_against_a_hand_calculation() {
    // F_x = −(c_x + μ F_y / v_t) ẋ, limited to |F_x| ≤ μ F_y (chair.rs).
    let c = static_chair();
    let (x, depth) = (-0.4, 0.06);
    // At rest vertically F_y = 600 N, so μ F_y = 480 N.
    let fy = c.stiffness_npm * depth;
    let limit = c.friction_coefficient * fy;
    // Creeping at 2 mm/s: (40 + 480 / 0.01) · 0.002 = 96.08 N backwards, by hand.
    let f = chair_force(&c, &at(Vec2::new(x, c.height_m - depth), Vec2::new(0.002, 0.0)));
    assert!((f.y - 600.0).abs() < 1e-9);
    assert!((f.x + (40.0 + 480.0 / 0.01) * 0.002).abs() < 1e-9, "{}", f.x);
    assert!((f.x + 96.08).abs() < 1e-9, "{}", f.x);
    // At and above the transition speed the full Coulomb force μ F_y, in either direction.
    for v in [c.friction_transition_mps, 0.05, 0.5, 3.0] {
        let f = chair_force(&c, &at(Vec2::new(x, c.height_m - depth), Vec2::new(v, 0.0)));
        assert_eq!(f.x, -limit, "v {v}");
        let f = chair_force(&c, &at(Vec2::new(x, c.height_m - depth), Vec2::new(-v, 0.0)));
        assert_eq!(f.x, limit, "v {v}");
    }
    // At rest no horizontal force; an unloaded seat holds nothing.
    assert_eq!(chair_force(&c, &at(Vec2::new(x, c.height_m - depth), Vec2::zeros())).x, 0.0);
    let f = chair_force(&c, &at(Vec2::new(x, c.height_m - 1e-3), Vec2::new(0.0, 10.0)));
    assert_eq!(f, Vec2::zeros());
    // Far stronger than the paper's damper at the same slide (0.1 m/s): μ F_y against c_x · 0.1.
    let p = chair_force(&paper_chair(), &at(Vec2::new(x, c.height_m - depth), Vec2::new(0.1, 0.0)));
    let s = chair_force(&c, &at(Vec2::new(x, c.height_m - depth), Vec2::new(0.1, 0.0)));
    assert!((p.x + 4.0).abs() < 1e-12 && s.x == -limit);
    // Switched off, the law is the paper's, bit for bit.
    let mut rng = common::Rng::new(29);
    for _ in 0..200 {
        let k = at(Vec2::new(x, c.height_m - rng.uniform(0.0, 0.1)), Vec2::new(rng.uniform(-2.0, 2.0), rng.uniform(-1.0, 1.0)));
        let fy = (c.stiffness_npm * (c.height_m - k.hip.y) - c.damping_nspm * k.hip_vel.y).max(0.0);
        let lim = c.friction_coefficient * fy;
        let fx = (-c.horizontal_damping_nspm * k.hip_vel.x).max(-lim).min(lim);
        assert_eq!(chair_force(&paper_chair(), &k), Vec2::new(fx, fy));
    }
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

/// The hip joint's position in frame `i` of a recorded run.
fn hip_at(chain: &Chain, tr: &Trajectory, i: usize) -> Vec2 {
    chain.joint_positions(&Vec4::from_column_slice(&tr.q[4 * i..4 * i + 4]))[2]
}

/// The seated body, silent (no synergy, no postural or stance control), pushed forward at the
/// hip by 100 N for 1 s — a fifth of the friction limit μ F_y ≈ 480 N: static friction holds it
/// (a creep of millimetres); on the paper's damper alone only the passive legs hold the hip back.
#[test]
fn a_seated_body_pushed_below_the_friction_limit_does_not_slide() {
    let slide = |static_friction: bool| {
        let mut m = Model::default();
        m.chair.static_friction = static_friction;
        for k in 1..=m.synergies.len() {
            m.set_param(&format!("synergy.{k}.amplitude_scale"), 0.0).unwrap();
        }
        for (p, v) in [
            ("postural.enabled", 0.0),
            ("stance.enabled", 0.0),
            ("outcome.early_stop", 0.0),
            ("perturbation.force_x_n", 100.0),
            ("perturbation.start_s", 0.5),
            ("perturbation.duration_s", 1.0),
        ] {
            m.set_param(p, v).unwrap();
        }
        let chain = Chain::new(&m);
        let tr = simulate(&Engine::new(m), Some(1.5), true).trajectory.unwrap();
        hip_at(&chain, &tr, tr.t.len() - 1).x - hip_at(&chain, &tr, 500).x
    };
    let held = slide(true);
    let slid = slide(false);
    eprintln!("hip moved {held} m with static friction, {slid} m on the paper's damper");
    assert!(held.abs() < 0.005, "static friction: the hip moved {held} m");
    assert!(slid > 0.02 && slid > 10.0 * held.abs(), "the paper's damper: the hip slid only {slid} m");
}

/// A backward fall (default model, δ3 = −200 ms) carries the hip behind the seat's back edge
/// below its height and back into the seat's span from behind, ≈ 0.37 m under its surface: the
/// hip is then inside the chair, not on it, and the run ends there (`outcome.seat_depth_limit_m`)
/// instead of the seat's spring pushing it out with kilonewtons.
#[test]
fn a_hip_back_in_the_seat_from_behind_ends_the_run() {
    // Engine 0.6's default (pinned feet): its δ3 = −200 ms fall carries the hip behind the seat
    // and back into it from below.
    let deepest = |limit_m: f64| {
        let mut m = Model::variant("pinned_feet").unwrap();
        m.set_param("synergy.3.onset_shift_s", -0.2).unwrap();
        m.set_param("outcome.seat_depth_limit_m", limit_m).unwrap();
        // (Its knee lands against the chair's face first, which engine 0.16's stop would end.)
        m.set_param("outcome.stop_at_fallen_onto_chair", 0.0).unwrap();
        let (c, chain) = (m.chair, Chain::new(&m));
        let r = simulate(&Engine::new(m), None, true);
        let tr = r.trajectory.unwrap();
        let depth: Vec<f64> = (0..tr.t.len())
            .map(|i| {
                let hip = hip_at(&chain, &tr, i);
                let on_span = hip.x >= c.seat_x_min_m && hip.x <= c.seat_x_max_m;
                if on_span {
                    c.height_m - hip.y
                } else {
                    0.0
                }
            })
            .collect();
        (r.outcome, depth)
    };
    let (stopped, depth) = deepest(0.2);
    assert_eq!(stopped.label, synstand_core::outcome::Label::FellBackward, "{stopped:?}");
    let (last, before) = depth.split_last().unwrap();
    assert!(before.iter().all(|d| *d <= 0.2), "the hip went deeper than 0.2 m before the end");
    assert!(*last > 0.2, "the run ends on the hip's entry into the chair ({last} m)");
    // Without the limit the run goes on with the hip deep inside the chair.
    let (_, depth) = deepest(1.0);
    assert!(depth.iter().cloned().fold(0.0, f64::max) > 0.3);
}

/// The default model with the front face of the hand calculations below: k_f = 50 kN/m,
/// c_f = 1,000 N·s/m, and a frame of `frame_npm` behind the padding (0 = none).
fn face_model(frame_npm: f64) -> Model {
    let mut m = Model::default();
    m.chair.face_stiffness_npm = 50_000.0;
    m.chair.face_damping_nspm = 1_000.0;
    m.chair.face_frame_stiffness_npm = frame_npm;
    m
}

#[test]
fn front_face_push_against_a_hand_calculation_with_its_own_constants() {
    // The knee 3 cm behind the face (x_edge = −0.10 m), below the seat, moving back at
    // L cos θ θ̇: F_x = k_f (x_edge − x_knee) − c_f ẋ_knee, τ_ankle = L cos θ F_x (chair.rs);
    // the seat's own k and c play no part.
    let mut m = face_model(0.0);
    m.chair.stiffness_npm = 1.0;
    m.chair.damping_nspm = 1.0;
    let chain = Chain::new(&m);
    let l = chain.length[0];
    let theta = (-0.13f64 / l).asin();
    let q = Vec4::new(theta, 1.6, 1.0, 0.0);
    let qd = Vec4::new(-0.5, 0.0, 0.0, 0.0);
    let k = chain.kinematics(&q, &qd);
    let (tau, fx) = synstand_core::chair::knee_contact_torques(&m.chair, &chain, &k);
    let knee_vx = l * theta.cos() * -0.5;
    let expect = 50_000.0 * (-0.10 - l * theta.sin()) - 1_000.0 * knee_vx;
    assert!((expect - (1500.0 + 1000.0 * 0.5 * l * theta.cos())).abs() < 1e-9, "hand value {expect}");
    assert!((fx - expect).abs() < 1e-9 * expect, "F_x {fx} against {expect}");
    assert_eq!(tau.fixed_rows::<3>(1).into_owned(), nalgebra::Vector3::zeros());
    assert!((tau[0] - l * theta.cos() * fx).abs() < 1e-9 * fx);
    // Moving out of the face faster than the spring pushes: no pull (F_x ≥ 0).
    let k_out = chain.kinematics(&q, &Vec4::new(10.0, 0.0, 0.0, 0.0));
    assert_eq!(synstand_core::chair::knee_contact_torques(&m.chair, &chain, &k_out).1, 0.0);
}

#[test]
fn the_frame_behind_the_padding_against_a_hand_calculation() {
    // chair.rs: beyond the padding p, where the face is the block's nearest surface, the frame's
    // spring adds k_frame (x_edge − x_knee − p): F_x = k_f δ + k_frame (δ − p)⁺ − c_f ẋ_knee.
    let mut m = face_model(2.0e6);
    m.chair.face_padding_m = 0.005;
    let chain = Chain::new(&m);
    let l = chain.length[0];
    let qd = Vec4::new(-0.5, 0.0, 0.0, 0.0);
    // The knee `depth` behind the face (x_edge = −0.10 m), moving back.
    let push = |m: &Model, depth: f64| {
        let theta = ((-0.10 - depth) / l).asin();
        let k = chain.kinematics(&Vec4::new(theta, 1.6, 1.0, 0.0), &qd);
        let (tau, fx) = synstand_core::chair::knee_contact_torques(&m.chair, &chain, &k);
        assert!((tau[0] - l * theta.cos() * fx).abs() < 1e-9 * fx.abs().max(1.0));
        (fx, l * theta.cos() * -0.5, chain.ankle.y + l * theta.cos())
    };
    // 3 cm deep, 2.5 cm past the padding; the seat's top 13 cm above the knee.
    let (fx, knee_vx, knee_y) = push(&m, 0.03);
    assert!(m.chair.height_m - knee_y > 0.03, "the face is the nearest surface here");
    let expect = 50_000.0 * 0.03 + 2.0e6 * 0.025 - 1_000.0 * knee_vx;
    assert!((fx - expect).abs() < 1e-6 * expect, "F_x {fx} against {expect}");
    assert!(fx > 50_000.0, "the frame carries most of it ({fx} N)");
    // Inside the padding (4 mm) the frame plays no part: the face's law alone, to the bit.
    let mut no_frame = m.clone();
    no_frame.chair.face_frame_stiffness_npm = 0.0;
    let (fx_padding, vx_padding, _) = push(&m, 0.004);
    assert_eq!(fx_padding, push(&no_frame, 0.004).0);
    assert!((fx_padding - (50_000.0 * 0.004 - 1_000.0 * vx_padding)).abs() < 1e-6);
    // A knee nearer the seat's top than the face (the seat 1 cm above it, 3 cm behind the face)
    // has not gone through the face: no frame, however deep behind it.
    let mut low_seat = m.clone();
    low_seat.chair.height_m = knee_y + 0.01;
    let mut low_seat_no_frame = low_seat.clone();
    low_seat_no_frame.chair.face_frame_stiffness_npm = 0.0;
    let fx_low_seat = push(&low_seat, 0.03).0;
    assert_eq!(fx_low_seat, push(&low_seat_no_frame, 0.03).0);
    assert!((fx_low_seat - (50_000.0 * 0.03 - 1_000.0 * knee_vx)).abs() < 1e-6);
}
