//! The skeletal model of eq. (1) checked against an independent Lagrangian: kinetic energy
//! summed over the segments (CoM velocity from finite differences of the CoM positions built
//! here from the segment table, plus I_a φ̇_a²), h from d/dt(∂T/∂θ̇) − ∂T/∂θ, g = ∂V/∂θ; the
//! CoM, its Jacobian and the momentum rate; docs/model.md's reference points.

use crate::common;

use synstand_core::model::Model;
use synstand_core::skeletal::{Chain, Mat4, Vec2, Vec4};

fn phi(q: &Vec4) -> [f64; 4] {
    [q[0], q[0] - q[1], q[0] - q[1] + q[2], q[0] - q[1] + q[2] + q[3]]
}

/// Segment CoM positions from the segment table.
fn coms(m: &Model, q: &Vec4) -> [Vec2; 4] {
    let p = phi(q);
    let segs = m.segments.arr();
    let mut base = Vec2::new(m.body.ankle_x_m, m.body.ankle_height_m);
    let mut out = [Vec2::zeros(); 4];
    for a in 0..4 {
        let u = Vec2::new(p[a].sin(), p[a].cos());
        out[a] = base + u * segs[a].com_from_distal_m;
        base += u * segs[a].length_m;
    }
    out
}

/// T(θ, θ̇) = Σ ½ m |ṗ|² + ½ I φ̇², ṗ by central differences along θ̇ (exact for the quadratic form
/// up to O(ε²)).
fn kinetic(m: &Model, q: &Vec4, qd: &Vec4) -> f64 {
    let eps = 1e-6;
    let (cp, cm) = (coms(m, &(q + qd * eps)), coms(m, &(q - qd * eps)));
    let pd = phi(qd);
    m.segments
        .arr()
        .iter()
        .enumerate()
        .map(|(a, s)| {
            let v = (cp[a] - cm[a]) / (2.0 * eps);
            0.5 * s.mass_kg * v.norm_squared() + 0.5 * s.inertia_kgm2 * pd[a] * pd[a]
        })
        .sum()
}

fn potential(m: &Model, q: &Vec4) -> f64 {
    coms(m, q).iter().zip(m.segments.arr()).map(|(c, s)| s.mass_kg * m.body.gravity_mps2 * c.y).sum()
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_gives_the_kinetic_energy() {
    let m = Model::default();
    let chain = Chain::new(&m);
    let mut rng = common::Rng::new(41);
    for _ in 0..300 {
        let q = rng.vec4(-3.2, 3.2);
        let qd = rng.vec4(-5.0, 5.0);
        let k = chain.kinematics(&q, &qd);
        let mm = chain.mass_matrix(&k);
        assert!((mm - mm.transpose()).abs().max() < 1e-14);
        let eig = mm.symmetric_eigenvalues();
        assert!(eig.min() > 0.0, "not positive definite: {eig:?}");
        let t_engine = 0.5 * qd.dot(&(mm * qd));
        let t_ref = kinetic(&m, &q, &qd);
        assert!((t_engine - t_ref).abs() < 1e-6 * (1.0 + t_ref), "{t_engine} vs {t_ref}");
        let (ke, pe) = chain.energy(&q, &qd);
        assert!((ke - t_engine).abs() < 1e-12 * (1.0 + ke));
        assert!((pe - potential(&m, &q)).abs() < 1e-9 * (1.0 + pe.abs()));
    }
}

#[test]
fn bias_forces_are_the_lagrangian_ones() {
    // Euler–Lagrange with τ on the right: M θ̈ + Ṁ θ̇ − ∂T/∂θ + ∂V/∂θ = τ, so
    // bias = Ṁ θ̇ − ∂T/∂θ + ∂V/∂θ, every derivative by central differences of the engine's M
    // (checked against the segment sum above) and of V built here.
    let m = Model::default();
    let chain = Chain::new(&m);
    let mass = |q: &Vec4| chain.mass_matrix(&chain.kinematics(q, &Vec4::zeros()));
    let mut rng = common::Rng::new(43);
    let h = 1e-5;
    for _ in 0..300 {
        let q = rng.vec4(-3.2, 3.2);
        let qd = rng.vec4(-5.0, 5.0);
        let mut mdot = Mat4::zeros();
        let mut dt_dq = Vec4::zeros();
        let mut dv_dq = Vec4::zeros();
        for k in 0..4 {
            let mut e = Vec4::zeros();
            e[k] = h;
            let dm = (mass(&(q + e)) - mass(&(q - e))) / (2.0 * h);
            mdot += dm * qd[k];
            dt_dq[k] = 0.5 * qd.dot(&(dm * qd));
            dv_dq[k] = (potential(&m, &(q + e)) - potential(&m, &(q - e))) / (2.0 * h);
        }
        let expect = mdot * qd - dt_dq + dv_dq;
        let bias = chain.bias_forces(&chain.kinematics(&q, &qd));
        assert!((bias - expect).abs().max() < 1e-5 * (1.0 + expect.abs().max()), "{bias:?} vs {expect:?}");
        // Gravity alone (θ̇ = 0) is ∂V/∂θ.
        let g = chain.bias_forces(&chain.kinematics(&q, &Vec4::zeros()));
        assert!((g - dv_dq).abs().max() < 1e-5 * (1.0 + dv_dq.abs().max()));
    }
}

#[test]
fn com_jacobian_and_momentum_rate() {
    let m = Model::default();
    let chain = Chain::new(&m);
    let total = m.total_mass_kg();
    let mut rng = common::Rng::new(47);
    let com_at = |q: &Vec4| chain.kinematics(q, &Vec4::zeros()).com;
    for _ in 0..200 {
        let q = rng.vec4(-3.2, 3.2);
        let qd = rng.vec4(-5.0, 5.0);
        let qdd = rng.vec4(-30.0, 30.0);
        let k = chain.kinematics(&q, &qd);
        // CoM = mass-weighted segment CoMs.
        let c: Vec2 = coms(&m, &q).iter().zip(m.segments.arr()).map(|(c, s)| c * s.mass_kg).sum::<Vec2>() / total;
        assert!((k.com - c).norm() < 1e-12);
        // Jacobian and CoM velocity.
        let j = chain.com_jacobian(&k);
        for a in 0..4 {
            let mut e = Vec4::zeros();
            e[a] = 1e-6;
            let col = (com_at(&(q + e)) - com_at(&(q - e))) / 2e-6;
            assert!((j.column(a) - col).norm() < 1e-7);
        }
        assert!((k.com_vel - j * qd).norm() < 1e-12);
        // Σ m p̈ = M_total (J θ̈ + J̇ θ̇), J̇ θ̇ by differencing the CoM velocity along θ̇.
        let eps = 1e-6;
        let v = |q: &Vec4| chain.kinematics(q, &qd).com_vel;
        let jdot_qd = (v(&(q + qd * eps)) - v(&(q - qd * eps))) / (2.0 * eps);
        let expect = (j * qdd + jdot_qd) * total;
        let rate = chain.momentum_rate(&k, &qdd);
        assert!((rate - expect).norm() < 1e-5 * (1.0 + expect.norm()), "{rate:?} vs {expect:?}");
    }
}

#[test]
fn model_md_reference_points() {
    let m = Model::default();
    let chain = Chain::new(&m);
    // Seated (shank vertical, trunk upright, knee = hip = 1.607 rad): CoM ≈ (−0.339, 0.685) m.
    let seated = chain.kinematics(&Vec4::new(0.0, 1.607, 1.607, 0.0), &Vec4::zeros()).com;
    assert!((seated - Vec2::new(-0.339, 0.685)).norm() < 1e-3, "{seated:?}");
    // Standing upright: the moving segments' CoM ≈ 1.037 m above the floor, over the ankle.
    let standing = chain.kinematics(&Vec4::zeros(), &Vec4::zeros()).com;
    assert!((standing.y - 1.037).abs() < 1e-3 && standing.x.abs() < 1e-12, "{standing:?}");
    // Points: ankle at the base, head top at stature.
    let p = chain.joint_positions(&Vec4::zeros());
    assert_eq!(p[0], Vec2::new(m.body.ankle_x_m, m.body.ankle_height_m));
    let stature: f64 = m.body.ankle_height_m + m.segments.arr().iter().map(|s| s.length_m).sum::<f64>();
    assert!((p[4].y - stature).abs() < 1e-12 && (stature - 1.77).abs() < 1e-3, "stature {stature}");
    // Kinematics hip = joint_positions hip.
    let mut rng = common::Rng::new(53);
    for _ in 0..50 {
        let q = rng.vec4(-3.0, 3.0);
        let k = chain.kinematics(&q, &Vec4::zeros());
        assert!((k.hip - chain.joint_positions(&q)[2]).norm() < 1e-14);
    }
}

#[test]
fn whole_body_com_option_adds_the_fixed_feet() {
    use synstand_core::sim::criteria_com;
    use synstand_core::Engine;
    let mut m = Model::default();
    m.set_choice("outcome.com", "whole_body").unwrap();
    let e = Engine::new(m.clone());
    let mut rng = common::Rng::new(59);
    for _ in 0..20 {
        let q = rng.vec4(-1.0, 2.0);
        let moving = e.chain.kinematics(&q, &Vec4::zeros()).com;
        let feet = Vec2::new(m.body.ankle_x_m + m.body.feet_com_x_m, m.body.ankle_height_m + m.body.feet_com_y_m);
        let (mm, mf) = (m.total_mass_kg(), m.body.feet_mass_kg);
        let expect = (moving * mm + feet * mf) / (mm + mf);
        assert!((criteria_com(&e, moving) - expect).norm() < 1e-14);
    }
    // docs/model.md: standing, the whole-body CoM ≈ 1.009 m (1.037 m for the moving segments).
    let standing = criteria_com(&e, e.chain.kinematics(&Vec4::zeros(), &Vec4::zeros()).com);
    assert!((standing.y - 1.009).abs() < 2e-3, "{standing:?}");
    let e2 = Engine::new(Model::default());
    let c = e2.chain.kinematics(&Vec4::zeros(), &Vec4::zeros()).com;
    assert_eq!(criteria_com(&e2, c), c, "the default tests the moving segments' CoM");
}

#[test]
fn adjugate_solve_matches_nalgebra_cholesky_and_refuses_indefinite_matrices() {
    use synstand_core::skeletal::{solve_spd4, Mat4};
    let mut rng = common::Rng::new(5);
    for _ in 0..500 {
        let a = Mat4::from_fn(|_, _| rng.uniform(-2.0, 2.0));
        let m = a * a.transpose() + Mat4::identity() * 0.1;
        let b = rng.vec4(-10.0, 10.0);
        let x = solve_spd4(&m, &b).expect("SPD");
        let x_ref = m.cholesky().unwrap().solve(&b);
        assert!((x - x_ref).norm() <= 1e-11 * (1.0 + x_ref.norm()), "{x} vs {x_ref}");
        assert!((m * x - b).norm() <= 1e-10 * (1.0 + b.norm()));
    }
    let mut indefinite = Mat4::identity();
    indefinite[(2, 2)] = -1.0;
    assert!(solve_spd4(&indefinite, &Vec4::repeat(1.0)).is_none());
    let mut nan = Mat4::identity();
    nan[(1, 0)] = f64::NAN;
    nan[(0, 1)] = f64::NAN;
    assert!(solve_spd4(&nan, &Vec4::repeat(1.0)).is_none());
}
