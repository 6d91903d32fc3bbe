//! Muscle law, the paper's eqs. (3)–(8) (docs/model.md §3): limits, symmetry, continuity.

use crate::common;

use synstand_core::model::{Model, PassiveLaw, MUSCLE_NAMES, N_MUSCLES};
use synstand_core::muscle::{force_length, force_velocity, passive_elastic, MuscleSet, Vec12};
use synstand_core::skeletal::Vec4;

#[test]
fn force_length_peak_symmetry_and_width() {
    for w in [0.3, 0.5, 1.0, 2.0] {
        assert_eq!(force_length(1.0, w), 1.0);
        for d in [0.01, 0.1, 0.25, 0.5, 0.9] {
            let (a, b) = (force_length(1.0 + d, w), force_length(1.0 - d, w));
            assert!((a - b).abs() < 1e-15, "asymmetric at ±{d}, w {w}");
            assert!(a < 1.0 && a > 0.0);
            assert!(force_length(1.0 + d * 1.1, w) < a, "f_l must fall away from l̃ = 1");
        }
        // Width: f_l(1 ± w) = e^{-1}.
        assert!((force_length(1.0 + w, w) - (-1.0f64).exp()).abs() < 1e-15);
        assert!((force_length(1.0 - w, w) - (-1.0f64).exp()).abs() < 1e-15);
    }
    // w = 1 as printed: exp(−(l̃ − 1)²).
    assert!((force_length(1.3, 1.0) - (-0.09f64).exp()).abs() < 1e-15);
}

#[test]
fn force_velocity_limits_and_monotone() {
    assert_eq!(force_velocity(0.0), 1.0);
    assert!((force_velocity(-50.0) - 0.0).abs() < 1e-12, "shortening fast → 0");
    assert!((force_velocity(50.0) - 2.0).abs() < 1e-12, "lengthening fast → 2");
    let mut prev = force_velocity(-10.0);
    let mut v = -10.0;
    while v < 10.0 {
        v += 0.01;
        let f = force_velocity(v);
        assert!(f > prev, "not strictly increasing at {v}");
        assert!((0.0..=2.0).contains(&f));
        prev = f;
    }
    // docs/model.md §3: f_v(−1) = 1 − tanh(1) ≈ 0.24 (the 10 l_opt is only a scale).
    assert!((force_velocity(-1.0) - (1.0 - 1.0f64.tanh())).abs() < 1e-15);
}

#[test]
fn passive_continuous_law() {
    let law = PassiveLaw::Continuous;
    let e5 = 5.0f64.exp();
    for l in [0.0, 0.5, 0.9, 0.999_999, 1.0] {
        assert_eq!(passive_elastic(l, law), 0.0, "F_PE must be 0 at l̃ = {l}");
    }
    // Continuous at 1 and at 1.5, and held beyond 1.5.
    let eps = 1e-9;
    assert!(passive_elastic(1.0 + eps, law) < 1e-7);
    let at15 = (5.0f64.exp() - 1.0) / e5;
    assert!((passive_elastic(1.5, law) - at15).abs() < 1e-15);
    assert!((passive_elastic(1.5 - eps, law) - at15).abs() < 1e-6);
    assert!((passive_elastic(1.5 + eps, law) - at15).abs() < 1e-15);
    assert_eq!(passive_elastic(3.0, law), passive_elastic(1.5, law));
    // The formula in between, and monotone.
    assert!((passive_elastic(1.2, law) - ((2.0f64).exp() - 1.0) / e5).abs() < 1e-15);
    let mut prev = 0.0;
    for i in 1..=500 {
        let l = 1.0 + i as f64 * 0.001;
        let f = passive_elastic(l, law);
        assert!(f > prev, "not increasing at {l}");
        prev = f;
    }
}

#[test]
fn passive_paper_scan_law_jumps() {
    let law = PassiveLaw::PaperScan;
    let e5 = 5.0f64.exp();
    assert_eq!(passive_elastic(0.999, law), 0.0);
    // The scan's literal form jumps by e^-5 at l̃ = 1 and from 1 to F_max after 1.5 ... which
    // at 1.5 is e^5/e^5 = 1: the jump at 1.5 is zero, only the one at 1 remains.
    assert!((passive_elastic(1.0, law) - 1.0 / e5).abs() < 1e-15);
    let eps = 1e-12;
    let jump_at_1 = passive_elastic(1.0, law) - passive_elastic(1.0 - eps, law);
    assert!((jump_at_1 - 1.0 / e5).abs() < 1e-12, "jump at 1: {jump_at_1}");
    assert!((passive_elastic(1.5, law) - 1.0).abs() < 1e-15);
    assert_eq!(passive_elastic(1.6, law), 1.0);
    // The continuous law is the scan's minus e^-5 on [1, 1.5].
    for l in [1.0, 1.1, 1.3, 1.5] {
        let d = passive_elastic(l, law) - passive_elastic(l, PassiveLaw::Continuous);
        assert!((d - 1.0 / e5).abs() < 1e-15, "{l}: {d}");
    }
}

fn set_of(m: &Model) -> MuscleSet {
    MuscleSet::new(m)
}

#[test]
fn lengths_are_one_at_the_reference_posture_and_follow_the_moment_arms() {
    let m = Model::default();
    let ms = set_of(&m);
    let q_ref = Vec4::from(m.muscle_law.reference_posture_rad.arr());
    let (l, v) = ms.length_velocity(&q_ref, &Vec4::zeros());
    for i in 0..N_MUSCLES {
        assert!((l[i] - 1.0).abs() < 1e-15, "{}: l̃ = {}", MUSCLE_NAMES[i], l[i]);
        assert_eq!(v[i], 0.0);
    }
    // l_i = l_ref − Σ r_ik (θ_k − θ_ref,k); v_i = −Σ r_ik θ̇_k; ṽ = v/(scale · L), L = l_ref
    // (velocity_reference "unit") or l_opt ("fibre", the default).
    for reference in ["unit", "fibre"] {
        let mut m = m.clone();
        m.set_choice("muscle_law.velocity_reference", reference).unwrap();
        let ms = set_of(&m);
        let mut rng = common::Rng::new(3);
        for _ in 0..50 {
            let (q, qd) = (rng.vec4(-1.0, 2.0), rng.vec4(-3.0, 3.0));
            let (l, v) = ms.length_velocity(&q, &qd);
            for (i, mu) in m.muscles.iter().enumerate() {
                let r = mu.moment_arm_m.arr();
                let lref = mu.l_opt_m + mu.l_slack_m;
                let l_v = if reference == "unit" { lref } else { mu.l_opt_m };
                let len = lref - (0..4).map(|k| r[k] * (q[k] - q_ref[k])).sum::<f64>();
                let vel = -(0..4).map(|k| r[k] * qd[k]).sum::<f64>();
                assert!((l[i] - len / lref).abs() < 1e-14);
                assert!((v[i] - vel / (m.muscle_law.velocity_scale * l_v)).abs() < 1e-14, "{reference}");
            }
        }
    }
}

#[test]
fn force_is_affine_in_activation_and_torque_is_r_times_f() {
    let mut m = Model::default();
    m.set_param("muscle_law.strength_scale", 0.7).unwrap();
    let ms = set_of(&m);
    let mut rng = common::Rng::new(5);
    for _ in 0..50 {
        let (q, qd) = (rng.vec4(-0.5, 2.0), rng.vec4(-2.0, 2.0));
        let a1 = Vec12::from_fn(|_, _| rng.uniform(0.0, 1.0));
        let a2 = Vec12::from_fn(|_, _| rng.uniform(0.0, 1.0));
        let s = rng.uniform(0.0, 1.0);
        let mix = a1 * s + a2 * (1.0 - s);
        let (f1, f2, fm) = (ms.forces(&q, &qd, &a1), ms.forces(&q, &qd, &a2), ms.forces(&q, &qd, &mix));
        let f0 = ms.forces(&q, &qd, &Vec12::zeros());
        let (l, v) = ms.length_velocity(&q, &qd);
        for i in 0..N_MUSCLES {
            assert!((fm[i] - (f1[i] * s + f2[i] * (1.0 - s))).abs() < 1e-9 * (1.0 + fm[i].abs()), "not affine");
            // F = F_max·strength·(f_l f_v m + F_PE/F_max), eqs. (4)–(8).
            let fmax = m.muscles[i].f_max_n * 0.7;
            let expect = fmax * (force_length(l[i], 1.0) * force_velocity(v[i]) * a1[i] + passive_elastic(l[i], PassiveLaw::Continuous));
            assert!((f1[i] - expect).abs() < 1e-9 * (1.0 + expect.abs()));
            assert!((f0[i] - fmax * passive_elastic(l[i], PassiveLaw::Continuous)).abs() < 1e-9 * (1.0 + f0[i]));
        }
        // τ_k = Σ_i r_ik F_i, eq. (3), and the torque map B m + τ_PE gives the same.
        let tau = ms.torques(&f1);
        let (b, tpe) = ms.torque_map(&q, &qd);
        let tau_map = b * a1 + tpe;
        for k in 0..4 {
            let expect: f64 = (0..N_MUSCLES).map(|i| m.muscles[i].moment_arm_m.arr()[k] * f1[i]).sum();
            assert!((tau[k] - expect).abs() < 1e-9 * (1.0 + expect.abs()));
            assert!((tau_map[k] - expect).abs() < 1e-9 * (1.0 + expect.abs()));
        }
    }
}

#[test]
fn strength_zero_means_no_force() {
    let mut m = Model::default();
    m.set_param("muscle_law.strength_scale", 0.0).unwrap();
    let ms = set_of(&m);
    let f = ms.forces(&Vec4::new(0.3, 2.0, 2.0, 0.5), &Vec4::new(1.0, -1.0, 2.0, 0.0), &Vec12::repeat(1.0));
    assert_eq!(f.abs().max(), 0.0);
}

#[test]
fn muscle_signs_follow_the_moment_arms() {
    // An active flexor gives a positive torque at each joint it crosses with r > 0.
    let m = Model::default();
    let ms = set_of(&m);
    let q = Vec4::from(m.muscle_law.reference_posture_rad.arr());
    for i in 0..N_MUSCLES {
        let mut a = Vec12::zeros();
        a[i] = 1.0;
        let tau = ms.torques(&ms.forces(&q, &Vec4::zeros(), &a)) - ms.torques(&ms.forces(&q, &Vec4::zeros(), &Vec12::zeros()));
        let r = m.muscles[i].moment_arm_m.arr();
        for k in 0..4 {
            assert!((tau[k] - r[k] * m.muscles[i].f_max_n).abs() < 1e-9, "{} joint {k}", MUSCLE_NAMES[i]);
        }
    }
}
