//! Static equilibrium (issue 2, item 8): the seated posture on the chair (docs/model.md §2:
//! ≈ 604 N on a seat compressed ≈ 0.060 m, hip at ≈ 0.495 m) and standing postures, whose
//! gravity torques must match the analytic moments m g Δx of the segments above each joint.

use crate::common;

use synstand_core::inverse::inverse_dynamics;
use synstand_core::model::Model;
use synstand_core::skeletal::{Vec2, Vec4};
use synstand_core::Engine;

/// docs/model.md's seated posture: shank vertical, thigh horizontal-ish, trunk upright.
const SEATED: [f64; 4] = [0.0, 1.607, 1.607, 0.0];

/// Segment CoMs and joint points computed here from the segment table (not the engine).
fn segment_coms(m: &Model, q: &Vec4) -> ([Vec2; 4], [Vec2; 5]) {
    let phi = [q[0], q[0] - q[1], q[0] - q[1] + q[2], q[0] - q[1] + q[2] + q[3]];
    let segs = m.segments.arr();
    let mut joints = [Vec2::new(m.body.ankle_x_m, m.body.ankle_height_m); 5];
    let mut coms = [Vec2::zeros(); 4];
    for a in 0..4 {
        let u = Vec2::new(phi[a].sin(), phi[a].cos());
        coms[a] = joints[a] + u * segs[a].com_from_distal_m;
        joints[a + 1] = joints[a] + u * segs[a].length_m;
    }
    (coms, joints)
}

/// Static actuator torques from virtual work: τ_k = ∂V/∂θ_k with V = Σ m_i g y_i, i.e.
/// ankle −g Σ m (x − x_ankle), knee +g Σ_{above} m (x − x_knee), hip −g Σ_{pelvis, HAT} m (x − x_hip),
/// trunk −g m_HAT (x − x_lumbar) (a forward tilt dφ moves a point at offset Δx down by Δx dφ).
fn analytic_gravity_torques(m: &Model, q: &Vec4) -> Vec4 {
    let (coms, joints) = segment_coms(m, q);
    let masses: Vec<f64> = m.segments.arr().iter().map(|s| s.mass_kg).collect();
    let g = m.body.gravity_mps2;
    let moment = |from: usize, pivot: Vec2| -> f64 { (from..4).map(|i| masses[i] * (coms[i].x - pivot.x)).sum::<f64>() * g };
    Vec4::new(-moment(0, joints[0]), moment(1, joints[1]), -moment(2, joints[2]), -moment(3, joints[3]))
}

fn no_chair_no_resistance() -> Model {
    let mut m = Model::default();
    m.set_param("chair.enabled", 0.0).unwrap();
    m.set_param("resistance.limit_stiffness_nm", 0.0).unwrap();
    m
}

#[test]
fn upright_standing_needs_no_torque() {
    let e = Engine::new(no_chair_no_resistance());
    let f = inverse_dynamics(&e, &Vec4::zeros(), &Vec4::zeros(), &Vec4::zeros());
    assert!(f.torque.abs().max() < 1e-12, "upright: {:?}", f.torque);
    // All the weight (moving segments and feet) goes through the floor.
    let w = (e.model.total_mass_kg() + e.model.body.feet_mass_kg) * e.model.body.gravity_mps2;
    assert!((f.force_floor.y - w).abs() < 1e-9 && f.force_floor.x.abs() < 1e-9, "{:?} vs {w}", f.force_floor);
}

#[test]
fn standing_gravity_torques_match_the_analytic_moments() {
    let e = Engine::new(no_chair_no_resistance());
    let mut rng = common::Rng::new(11);
    for trial in 0..100 {
        // Standing-like postures (and beyond): each joint within ±0.6 rad of upright.
        let q = rng.vec4(-0.6, 0.6);
        let tau = inverse_dynamics(&e, &q, &Vec4::zeros(), &Vec4::zeros()).torque;
        let expect = analytic_gravity_torques(&e.model, &q);
        for k in 0..4 {
            assert!((tau[k] - expect[k]).abs() < 1e-9 * (1.0 + expect[k].abs()), "trial {trial}, joint {k}: {} vs {}", tau[k], expect[k]);
        }
    }
    // A forward lean at the ankle only: the whole body's weight times its CoM x.
    let q = Vec4::new(0.1, 0.0, 0.0, 0.0);
    let tau = inverse_dynamics(&e, &q, &Vec4::zeros(), &Vec4::zeros()).torque;
    let com = e.chain.kinematics(&q, &Vec4::zeros()).com;
    let mg = e.model.total_mass_kg() * e.model.body.gravity_mps2;
    assert!(tau[0] < 0.0, "holding a forward lean takes plantarflexion torque");
    assert!((tau[0] + mg * com.x).abs() < 1e-9);
}

#[test]
fn seated_posture_is_in_equilibrium_on_the_chair() {
    let m = Model::default();
    let e = Engine::new(m.clone());
    let q = Vec4::from(SEATED);
    let f = inverse_dynamics(&e, &q, &Vec4::zeros(), &Vec4::zeros());
    let (_, joints) = segment_coms(&m, &q);
    let hip = joints[2];
    let com = e.chain.kinematics(&q, &Vec4::zeros()).com;
    let mg = m.total_mass_kg() * m.body.gravity_mps2;
    println!("seated: hip {hip:?}, com {com:?}, chair {:?}, torque {:?}, floor {:?}", f.force_chair, f.torque, f.force_floor);
    // docs/model.md: seated CoM ≈ (−0.339, 0.685) m, hip ≈ 0.495 m, seat compressed ≈ 0.060 m, ≈ 604 N.
    assert!((com.x + 0.339).abs() < 1e-3 && (com.y - 0.685).abs() < 1e-3, "{com:?}");
    assert!((hip.y - 0.495).abs() < 1e-3, "hip {hip:?}");
    assert!((m.chair.height_m - hip.y - 0.060).abs() < 1e-3);
    assert!((f.force_chair.y - 604.0).abs() < 5.0, "chair {:?}", f.force_chair);
    assert_eq!(f.force_chair.x, 0.0, "no horizontal force at rest");
    // The chair force is the one that balances the body about the ankle: F_y x_hip = m g x_CoM.
    let balancing = mg * com.x / hip.x;
    assert!((f.force_chair.y - balancing).abs() < 0.01 * balancing, "{} vs {balancing}", f.force_chair.y);
    // So the joints need next to no torque (≤ 1 % of the seated gravity moment m g |x_CoM|).
    let scale = mg * com.x.abs();
    assert!(f.torque.abs().max() < 0.01 * scale, "seated torques {:?} (scale {scale})", f.torque);
    // Floor + chair carry the weight.
    let w = (m.total_mass_kg() + m.body.feet_mass_kg) * m.body.gravity_mps2;
    assert!((f.force_floor.y + f.force_chair.y - w).abs() < 1e-9);
}

#[test]
fn seated_passive_torques_are_moderate() {
    // docs/model.md: with whole-unit normalisation the passive muscle torques at the seated
    // posture stay at a few tens of N·m (not the ≈ 250 N·m of fibre-length normalisation).
    let e = Engine::new(Model::default());
    let q = Vec4::from(SEATED);
    let (_, p) = e.muscles.force_affine(&q, &Vec4::zeros());
    let tau_pe = e.muscles.torques(&p);
    println!("seated passive muscle torques {tau_pe:?}");
    assert!(tau_pe.abs().max() < 60.0, "{tau_pe:?}");
}
