//! The feet on the floor (foot.rs, docs/model.md §2): the CoP from the static foot's moment
//! balance, and the limit of the ankle torque that holds it at the heel or the toe.

use synstand_core::foot::{cop_x, floor_moment, floor_reaction, limit, on_foot, FootStatics};
use synstand_core::forward::Engine;
use synstand_core::model::Model;
use synstand_core::muscle::Vec12;
use synstand_core::passive::joint_resistance;
use synstand_core::sim::simulate;
use synstand_core::skeletal::{solve_spd4, Chain, Kinematics, Mat4, Vec2, Vec4};
use synstand_core::stance::plant_qdd;

fn statics() -> FootStatics {
    FootStatics::new(&Model::default())
}

#[test]
fn cop_by_hand() {
    let s = statics();
    // x_f m_f g = 0.05 m × 2.19 kg × 9.81 m/s² (models/default.toml [body]).
    assert!((s.weight_moment_nm - 0.05 * 2.19 * 9.81).abs() < 1e-12);
    // A plantarflexor torque of 40 N·m on the shank, floor force (10, 800) N:
    // x_p = (40 − 0.069 × 10 + 1.07420) / 800 = 0.0504803 m.
    let f = Vec2::new(10.0, 800.0);
    let x = cop_x(&s, -40.0, f);
    assert!((x - (40.0 - 0.069 * 10.0 + 0.05 * 2.19 * 9.81) / 800.0).abs() < 1e-15);
    assert!((x - 0.050_480_3).abs() < 1e-7, "{x}");
    assert!(on_foot(&s, -40.0, f));
    // 200 N·m puts it 0.25 m in front of the ankle, past the toe (0.20 m); 100 N·m of
    // dorsiflexion 0.12 m behind, past the heel (−0.10 m).
    assert!(!on_foot(&s, -200.0, f));
    assert!(!on_foot(&s, 100.0, f));
    // A floor that pulls has no CoP, and no foot stands on it.
    assert!(cop_x(&s, -40.0, Vec2::new(0.0, -5.0)).is_nan());
    assert!(!on_foot(&s, 0.0, Vec2::new(0.0, -5.0)));
    assert!(!on_foot(&s, 0.0, Vec2::new(0.0, 0.0)));
}

/// The pinned body at (q, θ̇ = 0) under joint torques `tau`: its accelerations, floor force,
/// inertia matrix, kinematics and eq. (1)'s right-hand side without the ankle torque.
fn pinned(chain: &Chain, m: &Model, q: Vec4, tau: Vec4) -> (Vec4, Vec2, Mat4, Kinematics, Vec4) {
    let k = chain.kinematics(&q, &Vec4::zeros());
    let (mass, bias) = chain.mass_and_bias(&k);
    let qdd = solve_spd4(&mass, &(tau - bias)).unwrap();
    let mut rhs_free = tau - bias;
    rhs_free[0] = -bias[0];
    (qdd, floor_reaction(chain, &k, &qdd, Vec2::zeros(), m.body.feet_mass_kg), mass, k, rhs_free)
}

fn limited(s: &FootStatics, chain: &Chain, m: &Model, q: Vec4, tau: Vec4) -> (f64, Vec4) {
    let (qdd, _, mass, k, rhs_free) = pinned(chain, m, q, tau);
    let (tau_foot, qdd, _) = limit(s, chain, &k, &mass, &rhs_free, tau[0], Vec2::zeros(), m.body.feet_mass_kg, qdd);
    (tau_foot, qdd)
}

#[test]
fn the_limit_holds_the_cop_at_the_edge_it_passed() {
    let m = Model::default();
    let chain = Chain::new(&m);
    let s = statics();
    let mut pulls = 0;
    for (q, tau) in [
        // Standing, a plantarflexor and a dorsiflexor torque too large for the foot.
        ([0.0, 0.0, 0.0, 0.0], [-300.0, 0.0, 0.0, 0.0]),
        ([0.0, 0.0, 0.0, 0.0], [150.0, 0.0, 0.0, 0.0]),
        // Crouched (seat-off like) and leaning, with knee and hip torques.
        ([0.6, 1.6, 1.7, 0.2], [-500.0, -200.0, -150.0, -50.0]),
        ([0.3, 0.8, 1.0, 0.4], [120.0, -300.0, 100.0, 20.0]),
        // A knee flexor torque that makes the body fall faster than g: the floor pulls.
        ([0.2, 0.6, 0.6, 0.0], [0.0, 300.0, 0.0, 0.0]),
        ([0.2, 0.6, 0.6, 0.0], [-30.0, 300.0, 0.0, 0.0]),
    ] {
        let (q, tau) = (Vec4::from(q), Vec4::from(tau));
        let (_, floor, _, _, _) = pinned(&chain, &m, q, tau);
        assert!(!on_foot(&s, tau[0], floor), "case {q:?} {tau:?} must start off the foot");
        let (delta, qdd_lim) = limited(&s, &chain, &m, q, tau);
        assert!(delta != 0.0);
        // The limited accelerations are those of the ankle torque τ_A + Δ ...
        let (qdd_ref, floor_lim, _, _, _) = pinned(&chain, &m, q, tau + Vec4::new(delta, 0.0, 0.0, 0.0));
        assert!((qdd_lim - qdd_ref).abs().max() < 1e-9 * (1.0 + qdd_ref.abs().max()), "{qdd_lim:?} vs {qdd_ref:?}");
        // ... whose floor reaction has its CoP at the heel or the toe, or no moment at all where
        // the floor pulls.
        let n = floor_moment(&s, tau[0] + delta, floor_lim);
        if floor.y > 0.0 {
            let x = n / floor_lim.y;
            let edge = if x > 0.0 { s.foot.toe_x_m } else { s.foot.heel_x_m };
            assert!((x - edge).abs() < 1e-9, "CoP {x} not at the edge {edge} ({q:?} {tau:?})");
            assert!(on_foot(&s, tau[0] + delta, floor_lim));
        } else {
            pulls += 1;
            assert!(n.abs() < 1e-9 * (1.0 + tau[0].abs()), "moment {n} where the floor pulls");
        }
    }
    assert!(pulls > 0, "no case made the floor pull");
}

#[test]
fn what_passes_does_not_depend_on_how_far_past_the_edge() {
    // Past the ankle's range the soft limit's torque grows without bound: a plantarflexor torque
    // of 300 N·m and one of 10¹² N·m both put the CoP beyond the toe, and the foot passes on the
    // same torque for both, to the bit (it is solved without the demanded torque).
    let m = Model::default();
    let chain = Chain::new(&m);
    let s = statics();
    let q = Vec4::new(0.6, 1.6, 1.7, 0.2);
    let (d1, qdd1) = limited(&s, &chain, &m, q, Vec4::new(-300.0, -200.0, -150.0, -50.0));
    let (d2, qdd2) = limited(&s, &chain, &m, q, Vec4::new(-1e12, -200.0, -150.0, -50.0));
    assert_eq!(qdd1, qdd2);
    // Δ itself carries the demanded torque: τ_A + Δ agrees to its rounding (10¹² ε ≈ 2e-4 N·m).
    assert!(((-300.0 + d1) - (-1e12 + d2)).abs() <= 4.0 * 1e12 * f64::EPSILON);
}

#[test]
fn the_limit_leaves_a_foot_that_stands_alone() {
    // Standing with the CoM in front of the ankle and the ankle holding it: the CoP lies under
    // the CoM, on the foot, and the limit changes no bit.
    let m = Model::default();
    let chain = Chain::new(&m);
    let s = statics();
    let q = Vec4::new(0.05, 0.0, 0.0, 0.0);
    let k = chain.kinematics(&q, &Vec4::zeros());
    let tau = Vec4::new(-m.total_mass_kg() * 9.81 * k.com.x, 0.0, 0.0, 0.0);
    let (qdd, floor, _, _, _) = pinned(&chain, &m, q, tau);
    assert!(on_foot(&s, tau[0], floor));
    let (delta, qdd_lim) = limited(&s, &chain, &m, q, tau);
    assert_eq!(delta, 0.0);
    assert_eq!(qdd_lim, qdd);
}

#[test]
fn the_metrics_follow_the_recorded_floor_force() {
    // floor_min_force_y_n is the recorded floor force's minimum; without the limit nothing is
    // limited, with it the ankle torque is limited some of the time and the CoP is off the foot
    // less often than without it (only where the floor pulls).
    let mut m = Model::default();
    m.set_param("foot.cop_limit", 0.0).unwrap();
    let r = simulate(&Engine::new(m.clone()), Some(3.0), true);
    let tr = r.trajectory.unwrap();
    let fy_min = tr.force_floor.chunks(2).map(|f| f[1]).fold(f64::INFINITY, f64::min);
    assert_eq!(r.outcome.metric("floor_min_force_y_n").unwrap(), fy_min);
    assert_eq!(r.outcome.metric("foot_limit_share").unwrap(), 0.0);
    assert_eq!(r.outcome.metric("peak_torque_foot_nm").unwrap(), 0.0);
    let off = r.outcome.metric("cop_off_foot_share").unwrap();
    let mut ml = m.clone();
    ml.set_param("foot.cop_limit", 1.0).unwrap();
    let rl = simulate(&Engine::new(ml), Some(3.0), false).outcome;
    assert!(rl.metric("foot_limit_share").unwrap() > 0.0);
    assert!(rl.metric("peak_torque_foot_nm").unwrap() > 0.0);
    assert!(rl.metric("cop_off_foot_share").unwrap() < off);
}

#[test]
fn heel_behind_and_toe_in_front_of_the_ankle() {
    for (key, v) in [("foot.heel_x_m", 0.05), ("foot.toe_x_m", -0.01)] {
        let mut m = Model::default();
        let err = m.set_param(key, v).unwrap_err().to_string();
        assert!(err.contains(key), "{err}");
    }
}

/// The stance stage's internal model (`stance::plant_qdd`) has the body's feet with
/// `stance.foot_in_model`: where the limit acts its accelerations are the limited body's, and
/// without the switch they are the pinned body's.
#[test]
fn the_internal_model_has_the_bodys_feet() {
    let mut m = Model::default();
    m.set_param("chair.enabled", 0.0).unwrap(); // the body's torques alone, as `limited` has them
    m.set_param("stance.foot_in_model", 0.0).unwrap();
    let e = Engine::new(m.clone());
    let s = statics();
    let act = Vec12::zeros();
    let mut acted = 0;
    for (q, w) in [
        ([0.0, 0.0, 0.0, 0.0], [-300.0, 0.0, 0.0, 0.0]),
        ([0.05, 0.1, 0.1, 0.0], [250.0, 20.0, -10.0, 5.0]),
        ([0.1, 0.2, 0.3, 0.1], [10.0, 0.0, 0.0, 0.0]),
    ] {
        let (q, w) = (Vec4::from(q), Vec4::from(w));
        let qd = Vec4::zeros();
        // plant_qdd's joint torques, summed in its order: muscles (passive at a = 0), resistance,
        // the chair (off: zero), then w.
        let tau_mus = e.muscles.torques(&e.muscles.forces(&q, &qd, &act));
        let tau = tau_mus + (-joint_resistance(&m.resistance, &q, &qd)) + w;
        let (tau_foot, qdd_limited) = limited(&s, &e.chain, &m, q, tau);
        let (qdd_pinned, ..) = pinned(&e.chain, &m, q, tau);
        let mut with_foot = m.clone();
        with_foot.set_param("stance.foot_in_model", 1.0).unwrap();
        let got_foot = plant_qdd(&with_foot, &e.chain, &e.muscles, &act, &q, &qd, &w).unwrap();
        let got_pinned = plant_qdd(&m, &e.chain, &e.muscles, &act, &q, &qd, &w).unwrap();
        let close = |a: Vec4, b: Vec4| (a - b).abs().max() <= 1e-9 * (1.0 + b.abs().max());
        assert!(close(got_foot, qdd_limited), "{got_foot} vs {qdd_limited}");
        assert!(close(got_pinned, qdd_pinned), "{got_pinned} vs {qdd_pinned}");
        if tau_foot != 0.0 {
            acted += 1;
            assert!(!close(got_foot, qdd_pinned), "the limit acted ({tau_foot} N·m) but changed nothing");
        }
    }
    assert!(acted >= 2, "the cases should take the CoP off the foot");
}
