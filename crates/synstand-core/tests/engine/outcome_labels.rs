//! Outcome labels on constructed trajectories (docs/model.md §6, in its order):
//! samples fed to `outcome::Tracker` by hand, so every label, strategy and the stays_up /
//! later-fall report can be produced on purpose.

use crate::common;

use synstand_core::chair::{knee_contact_torques, knee_face_depth};
use synstand_core::model::{LiftOff, Model, OutcomeCriteria};
use synstand_core::outcome::{Label, Outcome, Sample, StopReason, Strategy, Tracker};
use synstand_core::sim::{simulate, SimResult, Trajectory};
use synstand_core::skeletal::{Vec2, Vec4};
use synstand_core::Engine;

const DT: f64 = 1e-3;

fn criteria() -> (OutcomeCriteria, f64) {
    let m = Model::default();
    let mut c = m.outcome;
    // The numbers below are relative to these (docs/model.md / the paper's values).
    c.support_x_min_m = -0.10;
    c.support_x_max_m = 0.20;
    c.height_threshold_m = 1.0;
    c.strategy_threshold_x_m = -0.10;
    c.lift_off = LiftOff::SeatOff;
    c.collapse_height_m = 0.8;
    (c, 0.555)
}

/// A piecewise-linear CoM path through `(t, x, y)` knots, sampled every ms; the chair
/// carries the body (hip below H, F_y > 0) until `seat_off_t`.
fn run(c: OutcomeCriteria, chair_h: f64, knots: &[(f64, f64, f64)], seat_off_t: f64, diverge_at: Option<f64>) -> (Outcome, Tracker) {
    let mut tr = Tracker::new(c, chair_h);
    let t_end = knots.last().unwrap().0;
    let n = (t_end / DT).round() as usize;
    for i in 0..=n {
        let t = i as f64 * DT;
        if diverge_at.is_some_and(|td| t >= td) {
            tr.mark_diverged();
            break;
        }
        let j = knots.windows(2).position(|w| t >= w[0].0 && t <= w[1].0).unwrap_or(knots.len() - 2);
        let (a, b) = (knots[j], knots[j + 1]);
        let s = if b.0 > a.0 { (t - a.0) / (b.0 - a.0) } else { 1.0 };
        let com = Vec2::new(a.1 + s * (b.1 - a.1), a.2 + s * (b.2 - a.2));
        let seated = t < seat_off_t;
        let hip_y = if seated { chair_h - 0.06 } else { chair_h - 0.06 + (t - seat_off_t) * 0.5 };
        tr.push(&Sample {
            t,
            com,
            hip_y,
            chair_fy: if seated { 600.0 } else { 0.0 },
            torque_muscle: Vec4::new(10.0, -100.0, -50.0, 20.0),
            torque_postural: Vec4::new(5.0, 0.0, 0.0, -5.0),
            torque_impedance: Vec4::new(0.0, 5.0, 0.0, 0.0),
            activation_sq_sum: 0.5,
            postural_clipped: t > 1.0 && t < 1.5,
            ..Default::default()
        });
    }
    (tr.finish(), tr)
}

fn metric(o: &Outcome, name: &str) -> f64 {
    o.metric(name).unwrap_or_else(|| panic!("no metric {name}"))
}

#[test]
fn stood_up_with_momentum_and_stays_up() {
    let (c, h) = criteria();
    // Seat-off at 1.0 s with the CoM still behind the feet (x = −0.2), then over them and up.
    let (o, tr) = run(c, h, &[(0.0, -0.34, 0.68), (1.0, -0.2, 0.72), (1.5, 0.0, 0.9), (2.0, 0.0, 1.03), (3.0, 0.0, 1.03)], 1.0, None);
    assert_eq!(o.label, Label::StoodUp);
    assert_eq!(o.strategy, Strategy::Momentum);
    assert!(o.stays_up && o.fall_direction.is_empty());
    assert!(!tr.settled(), "a body still standing may yet fall: not settled");
    assert!((metric(&o, "seat_off_time_s") - 1.0).abs() < 1e-9);
    assert!((metric(&o, "com_x_at_seat_off_m") + 0.2).abs() < 1e-9);
    assert_eq!(metric(&o, "lift_off_time_s"), metric(&o, "seat_off_time_s"));
    // y reaches η = 1.0 at t = 1.5 + 0.5·(0.1/0.13).
    let t_eta = 1.5 + 0.5 * (0.1 / 0.13);
    assert!((metric(&o, "time_com_reaches_eta_s") - t_eta).abs() < 1.5e-3);
    assert!((metric(&o, "success_time_s") - t_eta).abs() < 1.5e-3);
    assert!((metric(&o, "max_com_height_m") - 1.03).abs() < 1e-12);
    assert!(metric(&o, "fall_time_s").is_nan() && metric(&o, "exit_time_s").is_nan());
    // Torque metrics: peaks and shares of the constant torques fed in.
    assert_eq!(metric(&o, "peak_torque_muscle_knee_nm"), 100.0);
    assert_eq!(metric(&o, "peak_torque_postural_trunk_nm"), 5.0);
    assert_eq!(metric(&o, "peak_torque_impedance_knee_nm"), 5.0);
    let (mus, post, imp) = (180.0, 10.0, 5.0);
    assert!((metric(&o, "feedback_torque_share") - (post + imp) / (mus + post + imp)).abs() < 1e-9);
    assert!((metric(&o, "postural_torque_share") - post / (mus + post + imp)).abs() < 1e-9);
    assert!((metric(&o, "impedance_torque_share") - imp / (mus + post + imp)).abs() < 1e-9);
    assert!((metric(&o, "muscle_effort_s") - 0.5 * 3.0).abs() < 1e-9);
    assert!((metric(&o, "postural_saturation_share") - 0.5 / 3.0).abs() < 2e-3);
    assert!((metric(&o, "end_time_s") - 3.0).abs() < 1e-9);
}

#[test]
fn stood_up_with_stabilisation() {
    let (c, h) = criteria();
    // Seat-off only once the CoM is over the feet (x = −0.05 ≥ −0.10).
    let (o, _) = run(c, h, &[(0.0, -0.34, 0.68), (1.2, -0.05, 0.72), (1.8, 0.0, 1.03), (2.5, 0.0, 1.03)], 1.2, None);
    assert_eq!(o.label, Label::StoodUp);
    assert_eq!(o.strategy, Strategy::Stabilisation);
    assert!((metric(&o, "com_x_at_lift_off_m") + 0.05).abs() < 1e-9);
}

#[test]
fn strategy_threshold_and_lift_off_are_parameters() {
    let (mut c, h) = criteria();
    let knots = [(0.0, -0.34, 0.68), (1.2, -0.05, 0.72), (1.8, 0.0, 1.03), (2.5, 0.0, 1.03)];
    c.strategy_threshold_x_m = 0.0; // now −0.05 at lift-off counts as "behind"
    assert_eq!(run(c, h, &knots, 1.2, None).0.strategy, Strategy::Momentum);
    // Lift-off at hip clearance: the hip rises 0.5 m/s from H − 0.06 after seat-off, so it
    // clears H + 0.02 at seat-off + 0.16 s.
    let (mut c, h) = criteria();
    c.lift_off = LiftOff::HipClearance;
    c.hip_clearance_m = 0.02;
    let (o, _) = run(c, h, &knots, 1.2, None);
    assert!((metric(&o, "lift_off_time_s") - 1.36).abs() < 1.5e-3, "{}", metric(&o, "lift_off_time_s"));
    assert!((metric(&o, "seat_off_time_s") - 1.2).abs() < 1e-9);
}

#[test]
fn later_falls_are_reported_beside_the_label() {
    let (c, h) = criteria();
    let up = [(0.0, -0.34, 0.68), (1.0, -0.2, 0.72), (1.5, 0.0, 1.03), (2.0, 0.0, 1.03)];
    for (end, dir) in [((2.5, 0.3, 1.0), "forward"), ((2.5, -0.3, 1.0), "backward"), ((2.5, 0.0, 0.7), "down")] {
        let mut k = up.to_vec();
        k.push(end);
        let (o, tr) = run(c, h, &k, 1.0, None);
        assert_eq!(o.label, Label::StoodUp, "a fall after success stays a success ({dir})");
        assert!(!o.stays_up);
        assert_eq!(o.fall_direction, dir);
        assert!(metric(&o, "fall_time_s") > 2.0);
        assert!(tr.settled());
    }
}

#[test]
fn fell_forward_and_backward() {
    let (c, h) = criteria();
    // Over the feet after seat-off but below η, then out in front.
    let (o, tr) = run(c, h, &[(0.0, -0.34, 0.68), (1.0, -0.05, 0.72), (1.5, 0.1, 0.9), (2.0, 0.4, 0.8)], 1.0, None);
    assert_eq!(o.label, Label::FellForward);
    assert_eq!(o.strategy, Strategy::None);
    assert!(!o.stays_up);
    assert!(!tr.settled(), "a fall before success is not final: the CoM may still come back and reach η");
    let t_exit = 1.5 + 0.5 * (0.1 / 0.3);
    assert!((metric(&o, "exit_time_s") - t_exit).abs() < 1.5e-3);
    // Out behind.
    let (o, _) = run(c, h, &[(0.0, -0.34, 0.68), (1.0, -0.05, 0.72), (1.5, 0.0, 0.9), (2.0, -0.4, 0.6)], 1.0, None);
    assert_eq!(o.label, Label::FellBackward);
    // Reaching η outside the area (in front) is no success: still a fall forward.
    let (o, _) = run(c, h, &[(0.0, -0.34, 0.68), (1.0, 0.0, 0.72), (1.5, 0.3, 1.05), (2.0, 0.5, 1.0)], 1.0, None);
    assert_eq!(o.label, Label::FellForward);
    assert!(!metric(&o, "time_com_reaches_eta_s").is_nan() && metric(&o, "success_time_s").is_nan());
}

#[test]
fn exits_before_seat_off_do_not_count() {
    let (c, h) = criteria();
    // The CoM passes in and out of the area while still seated, then stays seated, low.
    let (o, _) = run(c, h, &[(0.0, -0.34, 0.68), (0.5, 0.0, 0.7), (1.0, -0.3, 0.68), (3.0, -0.3, 0.68)], 10.0, None);
    assert_eq!(o.label, Label::UnableToLift);
    assert!(metric(&o, "seat_off_time_s").is_nan());
}

#[test]
fn unable_to_lift() {
    let (c, h) = criteria();
    // Seat-off and over the feet, but the CoM never reaches η and never leaves the area.
    let (o, tr) = run(c, h, &[(0.0, -0.34, 0.68), (1.0, -0.05, 0.72), (2.0, 0.0, 0.95), (3.0, 0.0, 0.95)], 1.0, None);
    assert_eq!(o.label, Label::UnableToLift);
    assert_eq!(o.strategy, Strategy::None);
    assert!((metric(&o, "max_com_height_m") - 0.95).abs() < 1e-12);
    assert!(metric(&o, "time_com_reaches_eta_s").is_nan());
    assert!(!tr.settled());
    // Never leaving the chair at all.
    let (o, _) = run(c, h, &[(0.0, -0.34, 0.68), (3.0, -0.3, 0.69)], 10.0, None);
    assert_eq!(o.label, Label::UnableToLift);
}

#[test]
fn diverged_overrides_whatever_came_before() {
    let (c, h) = criteria();
    let up = [(0.0, -0.34, 0.68), (1.0, -0.2, 0.72), (1.5, 0.0, 1.03), (3.0, 0.0, 1.03)];
    let (o, tr) = run(c, h, &up, 1.0, Some(2.0));
    assert_eq!(o.label, Label::Diverged);
    assert_eq!(o.strategy, Strategy::None);
    assert!(!o.stays_up);
    assert!(tr.settled());
    assert!((metric(&o, "end_time_s") - 1.999).abs() < 1e-9, "the last good sample");
}

#[test]
fn runaway_and_non_finite_states_end_a_simulation_as_diverged() {
    // Runaway: an initial joint speed above the limit.
    let mut m = Model::default();
    m.set_param("outcome.runaway_speed_radps", 5.0).unwrap();
    m.set_param("initial.qd_radps.hip", 10.0).unwrap();
    let r = simulate(&Engine::new(m), Some(1.0), true);
    assert_eq!(r.outcome.label, Label::Diverged);
    // Non-finite: a NaN slipped into the state through the initial posture (bypassing validation).
    let mut m = Model::default();
    m.initial.q_rad.knee = f64::NAN;
    let r = simulate(&Engine::new(m), Some(1.0), true);
    assert_eq!(r.outcome.label, Label::Diverged);
    // A run that blows up midway (absurd stiff feedback, no clip, tiny delay).
    let mut m = Model::default();
    m.postural.inertia_gains = false; // the per-joint gains below
    for j in ["ankle", "knee", "hip", "trunk"] {
        m.set_param(&format!("postural.kp_nm_per_rad.{j}"), 1e6).unwrap();
    }
    m.set_param("postural.torque_min_nm", -1e5).unwrap();
    m.set_param("postural.torque_max_nm", 1e5).unwrap();
    m.set_param("outcome.stop_at_body_contact", 0.0).unwrap(); // let it blow up, not land
    let r = simulate(&Engine::new(m), Some(3.0), false);
    assert_eq!(r.outcome.label, Label::Diverged);
    assert!(r.outcome.metric("end_time_s").unwrap() < 3.0);
}

#[test]
fn a_body_that_leaves_backward_and_falls_forward_is_a_fall_not_diverged() {
    // Engine 0.13's default (the `role_edit` variant) at δ3 = −58 ms: the CoM leaves behind the
    // heels at 1.61 s, comes back over the feet short of η, the trunk folds forward and the body
    // falls out over the toes from 3.0 s; past the ankle's range its state runs away at 3.54 s.
    // Its fall was decided before that (out, away and down from 3.16 s), so its label is its
    // first exit's.
    let mut m = Model::variant("role_edit").unwrap();
    m.set_param("synergy.3.onset_shift_s", -0.058).unwrap();
    let r = simulate(&Engine::new(m), Some(10.0), false);
    assert_eq!(r.outcome.label, Label::FellBackward);
    let exit = r.outcome.metric("exit_time_s").unwrap();
    assert!((1.5..1.7).contains(&exit), "exit at {exit} s");
}

#[test]
fn a_body_thrown_over_its_toes_ends_when_its_feet_would_leave_the_floor() {
    // A point of onset_amplitude_s2_s3 on engine 0.14 (S3 1.25× as strong, 175 ms early;
    // S2 1.05×, 50 ms late): the CoM leaves over the toes at 1.70 s and, the ankle pinned, the body
    // folds over it until the floor pulls the feet down with ≈ 1 body weight and the state runs
    // away at 2.01 s, 5 ms before the no-recovery hold would have decided the fall (`diverged`).
    let mut m = Model::default();
    for (p, v) in [
        ("synergy.3.amplitude_scale", 1.25),
        ("synergy.3.onset_shift_s", -0.175),
        ("synergy.2.amplitude_scale", 1.05),
        ("synergy.2.onset_shift_s", 0.05),
    ] {
        m.set_param(p, v).unwrap();
    }
    let r = simulate(&Engine::new(m.clone()), Some(3.0), false);
    assert_eq!((r.outcome.label, r.outcome.stop), (Label::FellForward, StopReason::FeetOffFloor));
    let (exit, off, end) =
        (metric(&r.outcome, "exit_time_s"), metric(&r.outcome, "feet_off_floor_time_s"), metric(&r.outcome, "end_time_s"));
    assert!(exit < off && off <= end && end < 2.0, "exit {exit} s, feet off {off} s, end {end} s");
    // Without the stop the same run goes on past the event and runs away; it is labelled by its
    // fall (decided at the event), its stop reason `diverged`.
    m.set_param("outcome.stop_at_feet_off_floor", 0.0).unwrap();
    let r = simulate(&Engine::new(m.clone()), Some(3.0), false);
    assert_eq!((r.outcome.label, r.outcome.stop), (Label::FellForward, StopReason::Diverged));
    assert_eq!(metric(&r.outcome, "feet_off_floor_time_s"), off);
    // With pinned feet (the paper's eq. 1) the floor may pull: no event, so no stop and no fall
    // decided by it.
    m.set_param("outcome.stop_at_feet_off_floor", 1.0).unwrap();
    m.set_param("foot.cop_limit", 0.0).unwrap();
    let pinned = simulate(&Engine::new(m), Some(3.0), false).outcome;
    assert_ne!(pinned.stop, StopReason::FeetOffFloor);
    assert!(metric(&pinned, "feet_off_floor_time_s").is_nan());
}

#[test]
fn a_fall_that_lands_against_the_chair_ends_there() {
    // The default at δ3 = +13 ms (engine 0.15): it stands up by momentum, sinks below the
    // collapse height at 2.31 s (a later fall, "down"), goes back towards the chair, and its knee
    // hits the chair's front face at 3.08 s with 4.2 kN, 1.11 cm deep (the deepest knee of a 1 ms
    // δ3 line over ±200 ms).
    let mut m = Model::default();
    m.set_param("synergy.3.onset_shift_s", 0.013).unwrap();
    let r = simulate(&Engine::new(m.clone()), Some(10.0), false).outcome;
    assert_eq!((r.label, r.stays_up, r.fall_direction, r.stop), (Label::StoodUp, false, "down", StopReason::FallenOntoChair));
    let (fall, landing, end) = (metric(&r, "fall_time_s"), metric(&r, "fallen_onto_chair_time_s"), metric(&r, "end_time_s"));
    assert!(fall < landing && landing == end, "fall {fall} s, landing {landing} s, end {end} s");
    let depth = metric(&r, "max_knee_chair_depth_m");
    assert!(depth > 0.0 && depth <= 0.01, "the knee {depth} m inside the chair");
    // Without the stop the same run goes on into the chair, with the same outcome.
    m.set_param("outcome.stop_at_fallen_onto_chair", 0.0).unwrap();
    let on = simulate(&Engine::new(m), Some(10.0), false).outcome;
    assert_eq!((on.label, on.strategy, on.stays_up), (r.label, r.strategy, r.stays_up));
    assert_eq!(metric(&on, "fallen_onto_chair_time_s"), landing);
    assert!(metric(&on, "max_knee_chair_depth_m") > 0.01 && metric(&on, "end_time_s") > end);
}

#[test]
fn early_stop_ends_a_settled_run() {
    // A passive body standing with a slight forward lean, no chair: the CoM starts over the
    // feet above η (success at t = 0), then the chain buckles or topples (a later fall), after
    // which nothing can change and early stop ends the run.
    let mut m = common::passive_chain();
    m.set_param("initial.q_rad.ankle", 0.05).unwrap();
    for j in ["knee", "hip", "trunk"] {
        m.set_param(&format!("initial.q_rad.{j}"), 0.0).unwrap();
    }
    let full = simulate(&Engine::new(m.clone()), Some(3.0), true);
    assert_eq!(full.outcome.label, Label::StoodUp);
    assert!(!full.outcome.stays_up);
    // The fall reported is the first recorded sample that is out of the area or collapsed.
    let tr = full.trajectory.as_ref().unwrap();
    let c = m.outcome;
    let i = (0..tr.len())
        .find(|&i| {
            let (x, y) = (tr.com[2 * i], tr.com[2 * i + 1]);
            x < c.support_x_min_m || x > c.support_x_max_m || y < c.collapse_height_m
        })
        .expect("the passive chain falls");
    let (x, y) = (tr.com[2 * i], tr.com[2 * i + 1]);
    let dir = if x > c.support_x_max_m {
        "forward"
    } else if x < c.support_x_min_m {
        "backward"
    } else {
        "down"
    };
    assert!(y < c.collapse_height_m || dir != "down");
    assert_eq!(full.outcome.fall_direction, dir);
    let fall_t = full.outcome.metric("fall_time_s").unwrap();
    assert_eq!(fall_t, tr.t[i]);
    assert!(fall_t > 0.0 && fall_t < 3.0);
    m.set_param("outcome.early_stop", 1.0).unwrap();
    let early = simulate(&Engine::new(m), Some(3.0), true);
    assert_eq!(early.outcome.label, full.outcome.label);
    assert_eq!(early.outcome.fall_direction, dir);
    let end = early.outcome.metric("end_time_s").unwrap();
    assert!((end - fall_t).abs() < 1.5e-3, "stopped at {end}, the fall was at {fall_t}");
    assert!(early.trajectory.unwrap().len() < full.trajectory.unwrap().len());
}

/// The still stop (`outcome.stop_when_still`, issue 15): a run that stood up ends once every
/// time input is over (here S4's offset, after the reference's end) and every joint has been
/// within `still_speed_radps` for `still_hold_s`; label, strategy and stays_up are the full
/// run's. A push still to come, a body that moves, or a fall keep it going.
#[test]
fn still_stop_ends_a_run_that_holds_still_and_nothing_else() {
    let mut m = Model::default();
    m.set_param("outcome.stop_when_still", 1.0).unwrap();
    let drive_end =
        (1..=m.synergies.len()).map(|k| m.get_param(&format!("synergy.{k}.offset_s")).unwrap()).fold(f64::NEG_INFINITY, f64::max);
    let hold = m.outcome.still_hold_s;
    let full = simulate(&Engine::new(Model::default()), Some(10.0), true);
    let still = simulate(&Engine::new(m.clone()), Some(10.0), true);
    assert_eq!(still.outcome.stop, StopReason::Still);
    assert_eq!(
        (still.outcome.label, still.outcome.strategy, still.outcome.stays_up),
        (full.outcome.label, full.outcome.strategy, full.outcome.stays_up)
    );
    assert!(full.outcome.stays_up);
    // It ends one hold after the last of: the drive's end, the stance stage's engagement, the
    // last step at which a joint of the (identical) full run moved faster than the bound.
    let end = still.outcome.metric("end_time_s").unwrap();
    let tr = full.trajectory.unwrap();
    let bound = m.outcome.still_speed_radps;
    let moving = |i: usize| (0..4).any(|j| tr.qd[4 * i + j].abs() > bound);
    let last_moving_s = (0..tr.len()).filter(|&i| tr.t[i] < end && moving(i)).map(|i| tr.t[i]).fold(f64::NEG_INFINITY, f64::max);
    let engaged = full.outcome.metric("stance_engaged_time_s").unwrap();
    let from = drive_end.max(engaged).max(last_moving_s);
    assert!(end >= from + hold && end < from + hold + 2e-3, "ended at {end} s (still from {from} s, drive over at {drive_end} s)");
    // From there on the full run does not move: every joint within the bound to the horizon.
    let i0 = tr.t.iter().position(|&t| t >= end - hold).unwrap();
    assert!((i0..tr.len()).all(|i| !moving(i)));
    // A push at 5 s: the run goes on past it, and still stops only once it is over.
    let mut pushed = m.clone();
    for (p, v) in [("perturbation.force_x_n", 60.0), ("perturbation.start_s", 5.0), ("perturbation.duration_s", 0.1)] {
        pushed.set_param(p, v).unwrap();
    }
    let r = simulate(&Engine::new(pushed), Some(10.0), false).outcome;
    assert_eq!(r.stop, StopReason::Still);
    assert!(r.stays_up && r.metric("end_time_s").unwrap() >= 5.1 + hold);
    // A hold longer than what is left of the run never stops it; a fall never does.
    let mut long_hold = m.clone();
    long_hold.set_param("outcome.still_hold_s", 10.0 - drive_end + 0.01).unwrap();
    assert_eq!(simulate(&Engine::new(long_hold), Some(10.0), false).outcome.stop, StopReason::Horizon);
    let mut early_s3 = m;
    early_s3.set_param("synergy.3.onset_shift_s", -0.10).unwrap();
    assert_ne!(simulate(&Engine::new(early_s3), Some(10.0), false).outcome.stop, StopReason::Still);
}

#[test]
fn an_exit_that_recovers_is_a_success_and_not_settled() {
    // docs/model.md (Fig. 8 prototype, −100 ms): after seat-off the CoM dips 9 mm behind the feet
    // for 47 ms, then recovers over them and reaches η: by the paper's criterion a success.
    let (c, h) = criteria();
    let knots = [(0.0, -0.34, 0.68), (1.0, -0.09, 0.75), (1.05, -0.109, 0.8), (1.1, -0.05, 0.85), (1.7, 0.0, 1.03), (2.5, 0.0, 1.03)];
    let mut tr = Tracker::new(c, h);
    let mut settled_before_success = false;
    for i in 0..=2500 {
        let t = i as f64 * DT;
        let j = knots.windows(2).position(|w| t >= w[0].0 && t <= w[1].0).unwrap();
        let (a, b) = (knots[j], knots[j + 1]);
        let s = (t - a.0) / (b.0 - a.0);
        let seated = t < 0.9;
        tr.push(&Sample {
            t,
            com: Vec2::new(a.1 + s * (b.1 - a.1), a.2 + s * (b.2 - a.2)),
            hip_y: if seated { h - 0.06 } else { h },
            chair_fy: if seated { 600.0 } else { 0.0 },
            ..Default::default()
        });
        if tr.finish().success_time().is_none() && tr.settled() {
            settled_before_success = true;
        }
    }
    let o = tr.finish();
    assert!(!metric(&o, "exit_time_s").is_nan(), "the dip is an exit");
    assert_eq!(o.label, Label::StoodUp, "success comes first in the criteria's order");
    assert!(!settled_before_success, "an exit before success must not settle the run: early stop would label it a fall");
}

trait SuccessTime {
    fn success_time(&self) -> Option<f64>;
}
impl SuccessTime for Outcome {
    fn success_time(&self) -> Option<f64> {
        self.metric("success_time_s").filter(|v| !v.is_nan())
    }
}

/// Where the span of the `rise_peak_*` metrics ends: `STANCE_SETTLE_S` after success, or never.
fn rise_end_s(o: &Outcome) -> f64 {
    o.success_time().map_or(f64::INFINITY, |ts| ts + synstand_core::outcome::STANCE_SETTLE_S)
}

/// `rise_peak_joint_speed_radps` (docs/calibration.md H17) is max_j |θ̇_j| over the recorded
/// trajectory from t = 0 to `STANCE_SETTLE_S` after success, and the whole run without success:
/// checked on a run that stands (the nominal) and on one that never lifts (δ3 = −100 ms).
#[test]
fn rise_peak_joint_speed_is_the_largest_joint_speed_of_the_rise() {
    for shift in [0.0, -0.1] {
        let mut m = Model::default();
        m.set_param("synergy.3.onset_shift_s", shift).unwrap();
        let r = simulate(&Engine::new(m), None, true);
        let tr = r.trajectory.unwrap();
        let until = rise_end_s(&r.outcome);
        let by_hand =
            tr.t.iter()
                .enumerate()
                .filter(|(_, &t)| t < until)
                .flat_map(|(i, _)| tr.qd[4 * i..4 * i + 4].iter().map(|v| v.abs()))
                .fold(0.0, f64::max);
        let speed = metric(&r.outcome, "rise_peak_joint_speed_radps");
        assert_eq!(speed, by_hand, "δ3 = {shift}");
        assert!(speed > 0.5, "δ3 = {shift}: the body moves ({speed} rad/s)");
    }
}

/// The nominal run (face `None`) and one on a chair whose front face stands 2 cm in front of
/// the seated knee (so the knee starts inside the chair's block), recorded.
fn nominal_and_knee_inside_the_chair() -> Vec<(Option<f64>, Engine, SimResult)> {
    [None, Some(0.02)]
        .into_iter()
        .map(|face_x_m| {
            let mut m = Model::default();
            if let Some(x) = face_x_m {
                m.set_param("chair.seat_x_max_m", x).unwrap();
            }
            let e = Engine::new(m);
            let r = simulate(&e, None, true);
            (face_x_m, e, r)
        })
        .collect()
}

/// `rise_peak_chair_face_force_n` (docs/calibration.md H18) is the largest push of the chair's
/// front face on the knee (chair.rs) over the span of `rise_peak_joint_speed_radps`, recomputed
/// here from the recorded θ, θ̇: on the nominal, and on a chair whose front face stands 2 cm in
/// front of the seated knee (so the knee starts inside the chair's block and the face pushes).
#[test]
fn rise_peak_chair_face_force_is_the_largest_push_of_the_front_face_in_the_rise() {
    for (face_x_m, e, r) in nominal_and_knee_inside_the_chair() {
        let tr = r.trajectory.unwrap();
        let until = rise_end_s(&r.outcome);
        let by_hand = (0..tr.len()).filter(|&i| tr.t[i] < until).fold(0.0, |a: f64, i| {
            let q = Vec4::from_column_slice(&tr.q[4 * i..4 * i + 4]);
            let qd = Vec4::from_column_slice(&tr.qd[4 * i..4 * i + 4]);
            a.max(knee_contact_torques(&e.model.chair, &e.chain, &e.chain.kinematics(&q, &qd)).1)
        });
        let face = metric(&r.outcome, "rise_peak_chair_face_force_n");
        assert_eq!(face, by_hand, "face at {face_x_m:?}");
        if face_x_m.is_some() {
            assert!(face > 100.0, "the knee starts 2 cm inside the face ({face} N)");
        }
    }
}

/// The largest `depth(x_knee, y_knee)` over the recorded run while the knee is inside the chair's
/// block (below the seat, within its span), 0 outside: the knee by hand at the ankle +
/// L_shank (sin θ_ankle, cos θ_ankle).
fn deepest_knee_in_chair(e: &Engine, tr: &Trajectory, depth: impl Fn(f64, f64) -> f64) -> f64 {
    let c = &e.model.chair;
    let l0 = e.chain.length[0];
    (0..tr.len()).fold(0.0, |a: f64, i| {
        let th = tr.q[4 * i];
        let (x, y) = (e.chain.ankle.x + l0 * th.sin(), e.chain.ankle.y + l0 * th.cos());
        let inside = y < c.height_m && x < c.seat_x_max_m && x >= c.seat_x_min_m;
        a.max(if inside { depth(x, y) } else { 0.0 })
    })
}

/// `max_knee_face_depth_m` (docs/calibration.md H23) is the knee's deepest excursion behind the
/// chair's front face over the whole recorded run, recomputed here from the recorded θ: by hand
/// x_edge − x_knee, the knee at the ankle + L_shank (sin θ_ankle, cos θ_ankle), while it is below
/// the seat and within the seat's span. On the nominal (never there) and on a chair whose front
/// face stands 2 cm in front of the seated knee (so the knee starts inside the block).
#[test]
fn max_knee_face_depth_is_the_deepest_knee_inside_the_chair() {
    for (face_x_m, e, r) in nominal_and_knee_inside_the_chair() {
        let tr = r.trajectory.unwrap();
        let c = &e.model.chair;
        let by_hand = deepest_knee_in_chair(&e, &tr, |x, _| c.seat_x_max_m - x);
        let depth = metric(&r.outcome, "max_knee_face_depth_m");
        assert!((depth - by_hand).abs() <= 1e-12, "depth at {face_x_m:?}: {depth} against {by_hand}");
        let q0 = Vec4::from_column_slice(&tr.q[..4]);
        let at_start = knee_face_depth(c, &e.chain, &e.chain.kinematics(&q0, &Vec4::zeros()));
        if face_x_m.is_some() {
            assert!(at_start > 0.01 && depth >= at_start, "the knee starts inside ({at_start} m; deepest {depth} m)");
        } else {
            assert_eq!(depth, 0.0, "the nominal knee never reaches the face");
        }
    }
}

/// `max_knee_chair_depth_m` is the knee's deepest point inside the chair's block through its
/// nearest surface, min(x_edge − x_knee, H − y_knee), recomputed by hand from the recorded θ: on
/// the runs above, where the front face is the nearer surface (the same as the face depth), and
/// on a 0.45 m chair, where the default's knee (0.51 m high when seated) drops onto the seat behind
/// the face: far behind the face, barely under the seat's top.
#[test]
fn max_knee_chair_depth_is_the_depth_through_the_nearest_surface() {
    let mut low = Model::default();
    low.set_param("chair.height_m", 0.45).unwrap();
    let low = Engine::new(low);
    let low_run = simulate(&low, None, true);
    let mut runs: Vec<(Engine, SimResult)> = nominal_and_knee_inside_the_chair().into_iter().map(|(_, e, r)| (e, r)).collect();
    runs.push((low, low_run));
    for (i, (e, r)) in runs.into_iter().enumerate() {
        let tr = r.trajectory.unwrap();
        let c = &e.model.chair;
        let by_hand = deepest_knee_in_chair(&e, &tr, |x, y| (c.seat_x_max_m - x).min(c.height_m - y));
        let (depth, face) = (metric(&r.outcome, "max_knee_chair_depth_m"), metric(&r.outcome, "max_knee_face_depth_m"));
        assert!((depth - by_hand).abs() <= 1e-12, "run {i}: {depth} against {by_hand}");
        assert!(depth <= face, "run {i}: through the nearest surface {depth} m, behind the face {face} m");
        if i == 2 {
            assert!(face > 0.05 && depth < 0.01, "the low chair's knee: {face} m behind the face, {depth} m inside");
        }
    }
}

/// `rise_peak_range_excursion_rad` (docs/calibration.md H19) is how far the joint furthest
/// outside its range (eq. (2)'s θ_lo … θ_hi) goes beyond it over the span of
/// `rise_peak_joint_speed_radps`, recomputed here from the recorded θ: on the nominal, and with
/// the knee's range ending at 1.0 rad, so the seated knee (1.6 rad) is past it from the start.
#[test]
fn rise_peak_range_excursion_is_the_largest_excursion_past_a_joint_range_in_the_rise() {
    for knee_hi_rad in [None, Some(1.0)] {
        let mut m = Model::default();
        if let Some(hi) = knee_hi_rad {
            m.set_param("resistance.range_hi_rad.knee", hi).unwrap();
        }
        let (lo, hi) = (m.resistance.range_lo_rad.arr(), m.resistance.range_hi_rad.arr());
        let r = simulate(&Engine::new(m), None, true);
        let tr = r.trajectory.unwrap();
        let until = rise_end_s(&r.outcome);
        let by_hand = (0..tr.len())
            .filter(|&i| tr.t[i] < until)
            .fold(0.0, |a: f64, i| (0..4).fold(a, |a, j| a.max(lo[j] - tr.q[4 * i + j]).max(tr.q[4 * i + j] - hi[j])));
        let excursion = metric(&r.outcome, "rise_peak_range_excursion_rad");
        assert_eq!(excursion, by_hand, "knee range end {knee_hi_rad:?}");
        if knee_hi_rad.is_some() {
            assert!(excursion > 0.5, "the seated knee is 0.6 rad past 1.0 rad ({excursion} rad)");
        }
    }
}
