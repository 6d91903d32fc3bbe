//! Delayed PID postural control, the paper's eqs. (13)–(14): the controller acts exactly λ
//! after a step in the error — on the delay line at RK4 stage times, and end to end in a
//! simulation with λ = 0.1 s and a step in the reference.

use crate::common;
use synstand_core::model::{Model, Reference};
use synstand_core::postural::{postural_torque, DelayLine};
use synstand_core::reference;
use synstand_core::sim::simulate;
use synstand_core::skeletal::Vec4;
use synstand_core::Engine;

const H: f64 = 1e-3;

fn pd_only() -> synstand_core::model::Postural {
    let mut p = Model::default().postural;
    p.enabled = true;
    p.kp_nm_per_rad = synstand_core::model::PerJoint::from_arr([100.0, 200.0, 300.0, 400.0]);
    p.ki_nm_per_rad_s = synstand_core::model::PerJoint::from_arr([0.0; 4]);
    p.kd_nms_per_rad = synstand_core::model::PerJoint::from_arr([0.0; 4]);
    p.derivative_filter_hz = 0.0;
    p.torque_min_nm = -1e5;
    p.torque_max_nm = 1e5;
    p
}

#[test]
fn delay_line_samples_interpolates_and_holds() {
    let mut d = DelayLine::new(0.0, H, 10);
    for n in 0..10 {
        d.push(Vec4::repeat(n as f64), Vec4::repeat(-(n as f64)));
    }
    for n in 0..10 {
        assert_eq!(d.at(n as f64 * H), (Vec4::repeat(n as f64), Vec4::repeat(-(n as f64))));
    }
    let (q, qd) = d.at(3.25 * H);
    assert!((q[0] - 3.25).abs() < 1e-9 && (qd[2] + 3.25).abs() < 1e-9);
    assert_eq!(d.at(-0.05).0, Vec4::repeat(0.0), "before the start: the initial error");
    assert_eq!(d.at(1.0).0, Vec4::repeat(9.0), "after the last sample: the last one");
}

#[test]
fn step_in_the_error_acts_exactly_lambda_later_at_stage_times() {
    // Error samples at the accepted steps: 0 up to t_s − h, Δ from t_s on (the step happens
    // inside (t_s − h, t_s]). λ = 100 steps. The controller's input at a stage time t is the
    // error at t − λ, linear between samples: nothing until t_s − h + λ, all of it from t_s + λ.
    let lambda_steps = 100;
    let lambda = lambda_steps as f64 * H;
    let n_s = 400;
    let t_s = n_s as f64 * H;
    let delta = Vec4::new(0.01, -0.02, 0.03, -0.04);
    let p = pd_only();
    let mut d = DelayLine::new(0.0, H, 1000);
    for n in 0..1000 {
        d.push(if n >= n_s { delta } else { Vec4::zeros() }, Vec4::zeros());
    }
    let kp = Vec4::from(p.kp_nm_per_rad.arr());
    let torque_at = |t: f64| {
        let (dq, dqd) = d.at(t - lambda);
        postural_torque(&p, &dq, &dqd, &Vec4::zeros(), &Vec4::zeros()).torque
    };
    // RK4 stage times of every step n: t_n, t_n + h/2, t_n + h.
    for n in 0..900 {
        let t = n as f64 * H;
        for (s, ts) in [(0.0, t), (0.5, t + 0.5 * H), (1.0, t + H)] {
            let tau = torque_at(ts);
            let k_stage = n as f64 + s; // stage time in steps
            let expect_fraction = ((k_stage - (n_s + lambda_steps - 1) as f64).clamp(0.0, 1.0)).min(1.0);
            let expect = kp.component_mul(&delta) * expect_fraction;
            assert!((tau - expect).abs().max() < 1e-9, "step {n} stage {s}: {tau:?} vs {expect:?}");
        }
    }
    // In particular: unchanged just before t_s + λ − h, the full step exactly at t_s + λ.
    assert_eq!(torque_at(t_s + lambda - H), Vec4::zeros());
    assert_eq!(torque_at(t_s + lambda), kp.component_mul(&delta));
}

#[test]
fn pid_terms_clip_and_anti_windup() {
    let mut p = pd_only();
    p.ki_nm_per_rad_s = synstand_core::model::PerJoint::from_arr([10.0, 20.0, 30.0, 40.0]);
    p.kd_nms_per_rad = synstand_core::model::PerJoint::from_arr([1.0, 2.0, 3.0, 4.0]);
    let (dq, dqd, integ) = (Vec4::new(0.1, -0.1, 0.2, 0.0), Vec4::new(1.0, 2.0, -1.0, 0.5), Vec4::new(0.01, 0.02, -0.03, 0.04));
    let o = postural_torque(&p, &dq, &dqd, &integ, &Vec4::zeros());
    for k in 0..4 {
        let expect = p.kp_nm_per_rad.arr()[k] * dq[k] + p.ki_nm_per_rad_s.arr()[k] * integ[k] + p.kd_nms_per_rad.arr()[k] * dqd[k];
        assert!((o.torque[k] - expect).abs() < 1e-12);
        assert_eq!(o.integral_rate[k], dq[k]);
        assert!(!o.clipped[k]);
    }
    // Clipped to [τ_min, τ_max]; while clipped in the direction of the error, the integral stops.
    p.torque_min_nm = -5.0;
    p.torque_max_nm = 5.0;
    p.anti_windup = true;
    let dq = Vec4::new(1.0, -1.0, 0.001, -1.0);
    let o = postural_torque(&p, &dq, &Vec4::zeros(), &Vec4::zeros(), &Vec4::zeros());
    assert_eq!(o.torque, Vec4::new(5.0, -5.0, 0.3, -5.0));
    assert_eq!(o.clipped, [true, true, false, true]);
    assert_eq!(o.integral_rate, Vec4::new(0.0, 0.0, 0.001, 0.0));
    p.anti_windup = false;
    let o = postural_torque(&p, &dq, &Vec4::zeros(), &Vec4::zeros(), &Vec4::zeros());
    assert_eq!(o.integral_rate, dq);
    // Disabled: nothing.
    p.enabled = false;
    let o = postural_torque(&p, &dq, &Vec4::repeat(1.0), &Vec4::repeat(1.0), &Vec4::zeros());
    assert_eq!(o.torque, Vec4::zeros());
    assert_eq!(o.integral_rate, Vec4::zeros());
}

#[test]
fn derivative_filter_is_first_order() {
    let mut p = pd_only();
    p.kd_nms_per_rad = synstand_core::model::PerJoint::from_arr([10.0; 4]);
    p.derivative_filter_hz = 5.0;
    let wc = 2.0 * std::f64::consts::PI * 5.0;
    let (dqd, filt) = (Vec4::new(1.0, -1.0, 0.5, 0.0), Vec4::new(0.2, 0.1, 0.5, -0.3));
    let o = postural_torque(&p, &Vec4::zeros(), &dqd, &Vec4::zeros(), &filt);
    for k in 0..4 {
        assert!((o.filter_rate[k] - wc * (dqd[k] - filt[k])).abs() < 1e-12);
        assert!((o.torque[k] - 10.0 * filt[k]).abs() < 1e-12, "the D term uses the filtered error");
    }
}

/// The model's reference resampled at the simulation step, optionally with a step of
/// `delta` in the knee angle from sample `n_s` on (velocities unchanged: a pure angle step).
fn resampled_reference(m: &Model, n_s: Option<usize>, delta: f64) -> Reference {
    let n = 3501;
    let mut r = Reference { t0_s: 0.0, dt_s: H, q_rad: Vec::with_capacity(n), qd_radps: Vec::with_capacity(n) };
    for i in 0..n {
        let (q, qd) = reference::sample(&m.reference, i as f64 * H);
        let mut q: [f64; 4] = q.into();
        if n_s.is_some_and(|s| i >= s) {
            q[1] += delta;
        }
        r.q_rad.push(q);
        r.qd_radps.push(qd.into());
    }
    r
}

#[test]
fn end_to_end_the_postural_torque_changes_exactly_lambda_after_a_reference_step() {
    step_response_after_lambda(false);
}

/// The same with the coupled gains: at t_step + λ every joint's torque moves by its entry of
/// K_P's knee column times Δ.
#[test]
fn end_to_end_the_coupled_torque_changes_exactly_lambda_after_a_reference_step() {
    step_response_after_lambda(true);
}

fn step_response_after_lambda(coupled: bool) {
    let mut base = Model::default();
    base.postural.inertia_gains = coupled;
    base.set_param("postural.delay_s", 0.1).unwrap();
    base.set_param("postural.enabled", 1.0).unwrap();
    // Unclipped, so that the step shows in the torque whatever the run does.
    base.set_param("postural.torque_min_nm", -1e5).unwrap();
    base.set_param("postural.torque_max_nm", 1e5).unwrap();
    // The impedance must not see the reference (the default form does not; force it).
    base.set_choice("impedance.form", "own_posture").unwrap();
    let (n_s, delta) = (300usize, 0.05); // still seated: whatever the synergies do later
    let t_step = n_s as f64 * H;
    let mut a = base.clone();
    a.reference = resampled_reference(&base, None, 0.0);
    let mut b = base.clone();
    b.reference = resampled_reference(&base, Some(n_s), delta);
    let (ea, eb) = (Engine::new(a), Engine::new(b));
    let ta = simulate(&ea, Some(0.5), true).trajectory.unwrap();
    let tb = simulate(&eb, Some(0.5), true).trajectory.unwrap();
    let lambda_rows = 100;
    let first = n_s + lambda_rows; // row at t_step + λ
    assert!(ta.len() > first + 1 && tb.len() > first + 1, "the runs must last past t_step + λ");
    // The reference itself steps at t_step (seen by the recorded reference, no delay).
    assert_eq!(tb.reference_q[4 * (n_s - 1) + 1], ta.reference_q[4 * (n_s - 1) + 1]);
    assert!((tb.reference_q[4 * n_s + 1] - ta.reference_q[4 * n_s + 1] - delta).abs() < 1e-12);
    // Everything is bitwise unchanged until t_step + λ …
    for i in 0..first {
        for k in 0..4 {
            assert_eq!(ta.torque_postural[4 * i + k], tb.torque_postural[4 * i + k], "row {i} (t = {}) joint {k}", ta.t[i]);
            assert_eq!(ta.q[4 * i + k], tb.q[4 * i + k], "row {i}");
        }
    }
    // … and at t_step + λ the knee torque has moved by K_P,knee · Δ (the other joints by
    // next to nothing: the body has only just started to feel the half-step of the last stages).
    assert!((ta.t[first] - (t_step + 0.1)).abs() < 1e-12);
    // The knee column of K_P (per joint: K_P,knee at the knee, 0 elsewhere).
    let column: [f64; 4] = match &eb.postural_gains {
        Some(g) => [g.kp[(0, 1)], g.kp[(1, 1)], g.kp[(2, 1)], g.kp[(3, 1)]],
        None => [0.0, eb.model.postural.kp_nm_per_rad.knee, 0.0, 0.0],
    };
    assert_eq!(eb.postural_gains.is_some(), coupled);
    let kp_knee = column[1];
    for (k, kp_k) in column.iter().enumerate() {
        let d = tb.torque_postural[4 * first + k] - ta.torque_postural[4 * first + k];
        println!("Δτ joint {k} at t_step + λ: {d} (K_P Δ = {})", kp_k * delta);
        assert!((d - kp_k * delta).abs() < 0.01 * kp_knee * delta, "joint {k}: Δτ {d} vs K_P Δ {}", kp_k * delta);
    }
}

#[test]
fn without_delay_the_controller_acts_at_once() {
    let mut base = Model::default();
    base.postural.inertia_gains = false; // per joint: a knee step moves the knee torque by K_P,knee Δ
    base.set_param("postural.delay_s", 0.0).unwrap();
    // P only: the D term would also see the reference's Hermite slope inside the step interval.
    for j in ["ankle", "knee", "hip", "trunk"] {
        base.set_param(&format!("postural.kd_nms_per_rad.{j}"), 0.0).unwrap();
        base.set_param(&format!("postural.ki_nm_per_rad_s.{j}"), 0.0).unwrap();
    }
    base.set_param("postural.torque_min_nm", -1e5).unwrap();
    base.set_param("postural.torque_max_nm", 1e5).unwrap();
    base.set_choice("impedance.form", "own_posture").unwrap();
    let n_s = 300usize;
    let mut a = base.clone();
    a.reference = resampled_reference(&base, None, 0.0);
    let mut b = base.clone();
    b.reference = resampled_reference(&base, Some(n_s), 0.05);
    let ta = simulate(&Engine::new(a), Some(0.4), true).trajectory.unwrap();
    let tb = simulate(&Engine::new(b), Some(0.4), true).trajectory.unwrap();
    for i in 0..n_s - 1 {
        assert_eq!(ta.torque_postural[4 * i + 1], tb.torque_postural[4 * i + 1], "row {i}");
    }
    let d = tb.torque_postural[4 * n_s + 1] - ta.torque_postural[4 * n_s + 1];
    let kp = base.postural.kp_nm_per_rad.knee;
    println!("no delay: Δτ_knee at t_step: {d} (K_P Δ = {})", kp * 0.05);
    assert!((d - kp * 0.05).abs() < 0.01 * kp * 0.05, "{d} vs {}", kp * 0.05);
}

#[test]
fn a_delay_between_steps_is_interpolated_linearly() {
    // λ = 100.5 steps: at the row t_step + λ − h/2 the controller sees the error half-way
    // between the samples at t_step − h and t_step, i.e. half the step; a row later, all of it.
    let mut base = Model::default();
    base.postural.inertia_gains = false; // per joint: a knee step moves the knee torque by K_P,knee Δ
    base.set_param("postural.delay_s", 0.1005).unwrap();
    base.set_param("postural.torque_min_nm", -1e5).unwrap();
    base.set_param("postural.torque_max_nm", 1e5).unwrap();
    base.set_choice("impedance.form", "own_posture").unwrap();
    let (n_s, delta) = (300usize, 0.05); // still seated: whatever the synergies do later
    let mut a = base.clone();
    a.reference = resampled_reference(&base, None, 0.0);
    let mut b = base.clone();
    b.reference = resampled_reference(&base, Some(n_s), delta);
    let ta = simulate(&Engine::new(a), Some(0.5), true).trajectory.unwrap();
    let tb = simulate(&Engine::new(b), Some(0.5), true).trajectory.unwrap();
    let kp = base.postural.kp_nm_per_rad.knee;
    let d = |i: usize| tb.torque_postural[4 * i + 1] - ta.torque_postural[4 * i + 1];
    let half = n_s + 100; // t = t_step + 0.1 = t_step + λ − h/2
    for i in 0..half {
        assert_eq!(d(i), 0.0, "row {i}");
    }
    println!("λ = 100.5 steps: Δτ_knee {} then {} (K_P Δ = {})", d(half), d(half + 1), kp * delta);
    assert!((d(half) - 0.5 * kp * delta).abs() < 0.01 * kp * delta, "half-way: {}", d(half));
    assert!((d(half + 1) - kp * delta).abs() < 0.01 * kp * delta, "full: {}", d(half + 1));
}

#[test]
fn ring_buffer_reads_what_the_whole_history_reads_within_its_span() {
    // The simulation keeps only ≈ λ/dt samples; reading at t − λ must equal a line that kept
    // everything, bitwise, at every stage time (on, between and beyond samples).
    let mut rng = common::Rng::new(3);
    let (mut short, mut whole) = (DelayLine::for_delay(0.0, H, 0.1), DelayLine::new(0.0, H, 5000));
    for n in 0..4000 {
        let (a, b) = (rng.vec4(-1.0, 1.0), rng.vec4(-5.0, 5.0));
        short.push(a, b);
        whole.push(a, b);
        let t = n as f64 * H;
        for stage_t in [t, t + 0.5 * H, t + H] {
            assert_eq!(short.at(stage_t - 0.1), whole.at(stage_t - 0.1), "n = {n}");
        }
    }
    assert_eq!(short.len(), 4000);
    // Older than the kept span: the oldest kept sample is held (never read by the simulation).
    assert_eq!(short.at(0.5), short.at(3.999 - 0.127));
}

/// The coupled design (`postural.inertia_gains`): K_P = I(θ_d) ω_c² cos φ and K_D = I(θ_d) ω_c sin φ,
/// so I⁻¹K_P and I⁻¹K_D are scalar at θ_d (every mode of the gravity-free chain has the same
/// loop); that loop, L(s) = (ω_c² cos φ + ω_c sin φ s) e^{−sλ} / s², crosses over at ω_c with the
/// margin φ − ω_c λ. The torque is the matrix PD, clipped per joint.
#[test]
fn coupled_gains_put_every_mode_at_the_crossover() {
    let mut m = Model::default();
    m.postural.inertia_gains = true;
    m.postural.coupled_gain_scale = 1.0;
    let e = Engine::new(m.clone());
    let g = e.postural_gains.expect("inertia_gains on: coupled gains");
    let p = &m.postural;
    let (wc, phi) = (p.crossover_radps, p.lead_deg.to_radians());
    let q = Vec4::from(p.design_posture_rad.arr());
    let inertia = e.chain.mass_matrix(&e.chain.kinematics(&q, &Vec4::zeros()));
    let inv = inertia.try_inverse().unwrap();
    let (a, b) = (inv * g.kp, inv * g.kd);
    for i in 0..4 {
        for j in 0..4 {
            let (ea, eb) = if i == j { (wc * wc * phi.cos(), wc * phi.sin()) } else { (0.0, 0.0) };
            assert!((a[(i, j)] - ea).abs() < 1e-9 && (b[(i, j)] - eb).abs() < 1e-9, "I⁻¹K at ({i},{j})");
        }
    }
    // |L(iω_c)| = 1 and the phase margin at the model's delay is positive (≈ 41°).
    let (re, im) = (wc * wc * phi.cos(), wc * wc * phi.sin());
    assert!(((re * re + im * im).sqrt() / (wc * wc) - 1.0).abs() < 1e-12);
    let margin_deg = (phi - wc * p.delay_s).to_degrees();
    assert!(margin_deg > 30.0, "phase margin {margin_deg}°");
    // The hip and the lumbar joint get the slow modes' gains, not the free pelvis's ≈ 2 N·m/rad.
    assert!(g.kp[(2, 2)] > 20.0 * p.kp_nm_per_rad.hip && g.kp[(3, 3)] > 10.0 * p.kp_nm_per_rad.trunk);

    // The torque: K_P Δq + K_D Δq̇ (+ K_I ∫Δq per joint), clipped per joint.
    let mut p = pd_only();
    p.inertia_gains = true;
    let (dq, dqd) = (Vec4::new(0.01, -0.02, 0.03, 0.01), Vec4::new(0.1, 0.0, -0.1, 0.2));
    let o = synstand_core::postural::postural_torque_with(&p, Some(&g), &dq, &dqd, &Vec4::zeros(), &Vec4::zeros());
    let expect = g.kp * dq + g.kd * dqd;
    assert!((o.torque - expect).norm() < 1e-12);
    p.torque_min_nm = -1.0;
    p.torque_max_nm = 1.0;
    let o = synstand_core::postural::postural_torque_with(&p, Some(&g), &(dq * 100.0), &dqd, &Vec4::zeros(), &Vec4::zeros());
    let raw = g.kp * (dq * 100.0) + g.kd * dqd;
    for k in 0..4 {
        assert_eq!(o.torque[k], raw[k].clamp(-1.0, 1.0));
        assert_eq!(o.clipped[k], raw[k].abs() > 1.0);
    }
    // `coupled_gain_scale` scales both.
    let mut m2 = m.clone();
    m2.postural.coupled_gain_scale = 1.2;
    let g2 = Engine::new(m2).postural_gains.unwrap();
    assert!((g2.kp - g.kp * 1.2).norm() < 1e-9 && (g2.kd - g.kd * 1.2).norm() < 1e-9);
    // Off: no coupled gains, the per-joint PD.
    m.postural.inertia_gains = false;
    assert!(Engine::new(m).postural_gains.is_none());
}
