//! The predictive stance stage (stance.rs, issue 7): its prediction is exact on its own linear
//! model, its LQR closes a stable loop on that model, the tone holds the set-point, and on the
//! nonlinear body it holds quiet stance from an upright start with a kick.

use crate::common;
use synstand_core::forward::Engine;
use synstand_core::model::Model;
use synstand_core::outcome::Label;
use synstand_core::sim::simulate;
use synstand_core::skeletal::Vec4;
use synstand_core::stance::{StanceMemory, Vec8};

/// The default body with stance control, short-range stiffness and no joint impedance.
fn stance_model() -> Model {
    let mut m = Model::default();
    m.set_param("stance.enabled", 1.0).unwrap();
    m.set_param("intrinsic.enabled", 1.0).unwrap();
    m.set_choice("impedance.form", "none").unwrap();
    m
}

#[test]
fn prediction_is_exact_on_the_linear_model() {
    // Drive the design's own discrete model x_{n+1} = Φ x_n + Γ w_n with arbitrary inputs: the
    // predictor, from x_{n−L} and the inputs since, must give x_n.
    let e = Engine::new(stance_model());
    let d = e.stance.as_ref().expect("the default body has a stance design");
    let mut mem = StanceMemory::new(d);
    let mut rng = common::Rng::new(11);
    let mut x = Vec8::from_fn(|_, _| rng.uniform(-0.02, 0.02));
    let mut worst = 0.0f64;
    for n in 0..400 {
        let q = d.q_eq + Vec4::new(x[0], x[1], x[2], x[3]);
        mem.record_state(d, &q, &Vec4::new(x[4], x[5], x[6], x[7]));
        if n >= d.lag_steps {
            let err = (mem.predict(d) - x).abs().max() / (1e-12 + x.abs().max());
            worst = worst.max(err);
        }
        let w = Vec4::from_fn(|_, _| rng.uniform(-20.0, 20.0));
        mem.record_input(d, &w, &d.tone); // at the tone: the efference copy is w itself
        x = d.phi * x + d.input_response[0] * w;
    }
    assert!(worst < 1e-9, "relative prediction error {worst}");
}

#[test]
fn lqr_stabilises_the_linear_model_and_tone_holds_the_set_point() {
    let e = Engine::new(stance_model());
    let d = e.stance.as_ref().unwrap();
    let closed = d.phi - d.input_response[0] * d.gain;
    let radius = closed.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
    assert!(radius < 1.0, "closed-loop spectral radius {radius}");
    let open = d.phi.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
    assert!(open > 1.0, "upright stance is open-loop unstable (radius {open})");
    // The tone carries the static load: the controller adds (almost) nothing at the set-point.
    assert!(d.u_eq.abs().max() < 1e-6, "u_eq = {:?}", d.u_eq);
    assert!(d.tone.iter().all(|a| (0.0..=1.0).contains(a)) && d.tone.max() > 0.0);
}

fn upright_with_kick(mut m: Model, kick_radps: f64) -> Model {
    let last = m.reference.q_rad.len() - 1;
    let q_end = m.reference.q_rad[last];
    for (k, j) in ["ankle", "knee", "hip", "trunk"].iter().enumerate() {
        m.set_param(&format!("initial.q_rad.{j}"), q_end[k]).unwrap();
        m.set_param(&format!("initial.qd_radps.{j}"), if k < 3 { kick_radps } else { 0.0 }).unwrap();
    }
    for syn in m.synergies.iter_mut() {
        syn.amplitude_scale = 0.0;
    }
    m
}

#[test]
fn quiet_stance_holds_from_an_upright_start_with_a_kick() {
    let m = upright_with_kick(stance_model(), 0.05);
    let r = simulate(&Engine::new(m.clone()), Some(10.0), false).outcome;
    assert!(r.stays_up, "{r:?}");
    assert_eq!(r.metric("end_time_s").unwrap(), 10.0);
    assert!(r.metric("stance_engaged_time_s").unwrap() < 0.01, "engages at once: the CoM starts above η over the feet");
    assert!(r.metric("stance_saturation_share").unwrap() < 0.10);
    assert!(r.metric("stance_min_support_margin_m").unwrap() >= 0.02);
    // The nonlinear internal model, predicting every step, holds it as well.
    let mut nonlinear = m.clone();
    nonlinear.set_param("stance.nonlinear_every_steps", 1.0).unwrap();
    let r = simulate(&Engine::new(nonlinear), Some(10.0), false).outcome;
    assert!(r.stays_up && r.metric("stance_saturation_share").unwrap() < 0.10, "{r:?}");
    // Without prediction (the same LQR on the delayed state) the same stance falls: the delay,
    // not the gains, is what the predictor handles.
    let mut plain = m;
    plain.set_param("stance.predictive", 0.0).unwrap();
    let r = simulate(&Engine::new(plain), Some(10.0), false).outcome;
    assert!(!r.stays_up, "{r:?}");
}

/// Issue 7's stance criteria on the default model (10 s): the nominal run stands up and stays
/// up, the postural clip is saturated < 10 % of the time from 1 s after success, and the CoM
/// keeps ≥ 2 cm inside the support area; a 60 N, 0.1 s push at the hip at 5 s, forward or
/// backward, does not bring it down.
#[test]
fn default_model_stands_stays_up_and_survives_a_push() {
    let m = Model::default();
    assert_eq!(m.simulation.duration_s, 10.0);
    let r = simulate(&Engine::new(m.clone()), None, false).outcome;
    assert!(r.stays_up, "{r:?}");
    assert!(r.metric("stance_saturation_share").unwrap() < 0.10, "{r:?}");
    assert!(r.metric("stance_min_support_margin_m").unwrap() >= 0.02, "{r:?}");
    for force in [60.0, -60.0] {
        let mut pushed = m.clone();
        pushed.set_param("perturbation.force_x_n", force).unwrap();
        let r = simulate(&Engine::new(pushed), None, false).outcome;
        assert!(r.stays_up, "push {force} N: {r:?}");
    }
}

/// Falls stay physical: a run that falls ends when the body reaches the floor or the chair, so
/// no point of the body is ever more than 1 cm below the floor (issue 7's δ3 ∈ {−150, −100,
/// +150} ms, and −190 and −50 ms; on engine 0.6 the first three fall, +150 ms stays up). A body
/// that never rose and stays seated (engine 0.8's −100 ms), or fell back onto the seat and sits
/// there (engine 0.13's −190 and −150 ms), is not lying down: it may sit to the end.
#[test]
fn fallen_bodies_stop_at_the_floor() {
    let mut fell = 0;
    for shift in [-0.19, -0.15, -0.10, -0.05, 0.15] {
        let mut m = Model::default();
        m.set_param("synergy.3.onset_shift_s", shift).unwrap();
        let r = simulate(&Engine::new(m), None, true);
        let tr = r.trajectory.unwrap();
        let lowest = r.outcome.metric("min_body_height_m").unwrap();
        assert!(lowest >= -0.01, "δ3 = {shift}: lowest point {lowest} m");
        let end = r.outcome.metric("end_time_s").unwrap();
        assert_eq!(tr.t.last().copied(), Some(end));
        let on_the_seat = matches!(r.outcome.label, Label::UnableToLift | Label::FellBackward);
        let seated = on_the_seat && r.outcome.metric("body_down_time_s").unwrap().is_nan();
        if seated {
            assert!(lowest > 0.1, "δ3 = {shift}: a seated body is on the chair ({lowest} m)");
        } else if !r.outcome.stays_up {
            fell += 1;
            assert!(end < 10.0, "δ3 = {shift}: a fallen body is not simulated lying down (ended at {end} s)");
        }
    }
    assert!(fell >= 2, "the falls forward reach the floor ({fell} of 5)");
}

/// The hand-over (`stance.handover`, the default): once engaged, the activation is the
/// synergies' drive faded by the tone's ramp plus the ramped tone, a = (1 − ℓ) a_syn + ℓ a_tone.
#[test]
fn handover_fades_the_synergies_into_the_tone() {
    let m = Model::default();
    assert!(m.stance.handover);
    let e = Engine::new(m);
    let d = e.stance.as_ref().unwrap();
    let r = simulate(&e, None, true);
    let te = r.outcome.metric("stance_engaged_time_s").unwrap();
    let tr = r.trajectory.unwrap();
    let n_syn = tr.n_synergies;
    let mut checked = 0;
    for (i, &t) in tr.t.iter().enumerate() {
        if t < te || (i % 97) != 0 {
            continue;
        }
        let level = d.tone_level(te, t);
        for k in 0..12 {
            // a_syn from the recorded synergy signals and the weights of eq. (16).
            let syn: f64 = (0..n_syn).map(|j| e.model.synergies[j].weights[k] * tr.synergy_activation[i * n_syn + j]).sum();
            let expect = (syn.clamp(0.0, 1.0) * (1.0 - level) + d.tone[k] * level).min(1.0);
            assert!((tr.activation[i * 12 + k] - expect).abs() < 1e-12, "t = {t}, muscle {k}");
        }
        checked += 1;
    }
    assert!(checked > 50);
}

/// `stance.nonlinear_step_steps` = 0 keeps the engine-0.4 form: the window integrated in RK4
/// steps of `nonlinear_every_steps` (the same trajectory, bit for bit, as naming that step).
#[test]
fn nonlinear_step_zero_is_the_recomputation_period() {
    let mut coarse = Model::default();
    coarse.set_param("stance.nonlinear_every_steps", 5.0).unwrap();
    coarse.set_param("stance.nonlinear_step_steps", 0.0).unwrap();
    let mut named = coarse.clone();
    named.set_param("stance.nonlinear_step_steps", 5.0).unwrap();
    let mut fine = coarse.clone();
    fine.set_param("stance.nonlinear_step_steps", 1.0).unwrap();
    let run = |m: Model| simulate(&Engine::new(m), Some(3.0), true).trajectory.unwrap().torque_postural;
    let (a, b, c) = (run(coarse), run(named), run(fine));
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(a.iter().zip(&c).any(|(x, y)| x != y), "a 1 ms step must change the prediction");
}

/// The catch at success (docs/calibration.md, H7–H11): the default's nonlinear internal model
/// over the delay in 1 ms RK4 steps, recomputed every 50 ms, with the stage's own 100 N·m limit,
/// holds a 100 N, 0.1 s push at the hip right at success, forward and backward, without sitting
/// on its clip; the linear prediction (engaged with the rise still in its window; the
/// `linear_stance` variant's stage) with the same synergies drops one of them.
#[test]
fn exact_nonlinear_prediction_catches_a_push_at_success() {
    let exact = Model::default();
    assert_eq!(exact.get_param("stance.nonlinear_step_steps").unwrap(), 1.0);
    let quiet = simulate(&Engine::new(exact.clone()), None, false).outcome;
    assert!(quiet.stays_up && quiet.metric("stance_saturation_share").unwrap() < 0.10, "{quiet:?}");
    let success_s = quiet.metric("success_time_s").unwrap();
    let mut linear = exact.clone();
    for p in ["stance.nonlinear_every_steps", "stance.nonlinear_step_steps", "stance.torque_limit_nm"] {
        linear.set_param(p, 0.0).unwrap();
    }
    let pushed = |m: &Model, force_n: f64| {
        let mut p = m.clone();
        p.set_param("perturbation.force_x_n", force_n).unwrap();
        p.set_param("perturbation.start_s", success_s).unwrap();
        p.set_param("perturbation.duration_s", 0.1).unwrap();
        simulate(&Engine::new(p), None, false).outcome.stays_up
    };
    assert!(pushed(&exact, 100.0) && pushed(&exact, -100.0));
    assert!(
        !(pushed(&linear, 100.0) && pushed(&linear, -100.0)),
        "the linear prediction holds both too: the test no longer tells them apart"
    );
}

/// The bumpless transfer (`stance.feedback_ramp_time_constant_s`, 0.2 s in the default since
/// engine 0.11): the run is bitwise the same up to engagement; with a hard switch (0, engine
/// ≤ 0.10, the `hard_switch` variant) the saturated stance command replaces
/// the PID's in one step (a jump of ≥ 100 N·m at some joint on the nominal run), while with
/// T = 0.2 s no step of the first 50 ms of stance changes the postural torque by a tenth of that
/// (β grows by ≈ h/T = 0.5 % a step); β is 0 at engagement and 1, to the last bit, long after.
#[test]
fn feedback_ramp_hands_the_postural_torque_over_without_a_jump() {
    let ramp = Model::default();
    assert_eq!(ramp.get_param("stance.feedback_ramp_time_constant_s").unwrap(), 0.2);
    let mut hard = ramp.clone();
    hard.set_param("stance.feedback_ramp_time_constant_s", 0.0).unwrap();
    let run = |m: Model| simulate(&Engine::new(m), Some(3.0), true);
    let (a, b) = (run(hard), run(ramp));
    let te = a.outcome.metric("stance_engaged_time_s").unwrap();
    assert_eq!(te.to_bits(), b.outcome.metric("stance_engaged_time_s").unwrap().to_bits());
    let (ta, tb) = (a.trajectory.unwrap(), b.trajectory.unwrap());
    let k = ta.t.iter().position(|&t| t >= te).unwrap();
    let before = 4 * k;
    assert!(ta.torque_postural[..before].iter().zip(&tb.torque_postural[..before]).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(ta.q[..before].iter().zip(&tb.q[..before]).all(|(x, y)| x.to_bits() == y.to_bits()));
    let largest_step =
        |p: &[f64]| (k..k + 50).flat_map(|i| (0..4).map(move |j| (p[4 * i + j] - p[4 * (i - 1) + j]).abs())).fold(0.0, f64::max);
    let (jump_hard, jump_ramp) = (largest_step(&ta.torque_postural), largest_step(&tb.torque_postural));
    assert!(jump_hard >= 100.0, "hard switch: largest step {jump_hard} N·m");
    assert!(jump_ramp < 0.1 * jump_hard, "ramp: largest step {jump_ramp} N·m (hard switch {jump_hard})");
    // β: 1 − e^{−h/T} ≈ 0.5 % of the gap in the first step.
    let e = Engine::new(Model::default());
    let mut d = e.stance.clone().unwrap();
    d.feedback_ramp_time_constant_s = 0.2;
    assert!((d.feedback_level(1.0, 1.001) - (1.0 - (-0.005f64).exp())).abs() < 1e-9);
    assert_eq!(d.feedback_level(1.0, 1.0), 0.0);
    assert_eq!(d.feedback_level(1.0, 9.0), 1.0);
    d.feedback_ramp_time_constant_s = 0.0;
    assert_eq!(d.feedback_level(1.0, 1.0), 1.0);
}

/// Peak-to-peak excursion of each joint (rad) and of the floor's horizontal force (N) over the
/// recorded samples at t ≥ `from_s`.
fn excursions(m: &Model, from_s: f64) -> ([f64; 4], f64) {
    let tr = simulate(&Engine::new(m.clone()), Some(10.0), true).trajectory.expect("recorded");
    let (mut lo, mut hi) = ([f64::INFINITY; 5], [f64::NEG_INFINITY; 5]);
    for (i, t) in tr.t.iter().enumerate() {
        if *t < from_s {
            continue;
        }
        for k in 0..4 {
            lo[k] = lo[k].min(tr.q[4 * i + k]);
            hi[k] = hi[k].max(tr.q[4 * i + k]);
        }
        lo[4] = lo[4].min(tr.force_floor[2 * i]);
        hi[4] = hi[4].max(tr.force_floor[2 * i]);
    }
    (std::array::from_fn(|k| hi[k] - lo[k]), hi[4] - lo[4])
}

/// Quiet stance is still (docs/calibration.md H34): with the short-range stiffness in the
/// internal model and the prediction advanced by that model between windows, the nominal run
/// holds every joint within 1 mrad and the floor's horizontal force within 5 N from 5 to 10 s.
/// With the element left out of the internal model (engine ≤ 0.12) the same run settles into a
/// 4 Hz limit cycle of the knee (> 10 mrad; 21–23 mrad measured, with ±0.27 body weight on the
/// floor): the body is stiffer than the model, and the element's yield bounds the cycle.
#[test]
fn quiet_stance_is_still_with_the_element_in_the_internal_model() {
    let mut still = Model::default();
    still.set_param("stance.srs_in_model", 1.0).unwrap();
    still.set_param("stance.nonlinear_advance", 1.0).unwrap();
    still.set_param("stance.nonlinear_every_steps", 100.0).unwrap();
    let (joints, floor_x) = excursions(&still, 5.0);
    assert!(joints.iter().all(|pp| *pp < 1e-3), "joints peak to peak {joints:?} rad");
    assert!(floor_x < 5.0, "floor's horizontal force peak to peak {floor_x} N");

    let mut blind = still.clone();
    blind.set_param("stance.srs_in_model", 0.0).unwrap();
    blind.set_param("stance.nonlinear_advance", 0.0).unwrap();
    blind.set_param("stance.nonlinear_every_steps", 50.0).unwrap();
    let (joints, floor_x) = excursions(&blind, 5.0);
    assert!(joints[1] > 10e-3 && floor_x > 100.0, "the limit cycle: knee {} rad, floor {floor_x} N", joints[1]);
}
