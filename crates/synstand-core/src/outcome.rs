//! Outcome of a run: label, strategy and metrics, in exactly the order of docs/model.md §6
//! (Section III-A / IV-C of the paper).

use crate::model::{LiftOff, OutcomeCriteria, JOINT_NAMES};
use crate::skeletal::{Vec2, Vec4};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Label {
    StoodUp,
    FellForward,
    FellBackward,
    UnableToLift,
    Diverged,
}

impl Label {
    pub fn as_str(&self) -> &'static str {
        match self {
            Label::StoodUp => "stood_up",
            Label::FellForward => "fell_forward",
            Label::FellBackward => "fell_backward",
            Label::UnableToLift => "unable_to_lift",
            Label::Diverged => "diverged",
        }
    }
    pub const ALL: [Label; 5] = [Label::StoodUp, Label::FellForward, Label::FellBackward, Label::UnableToLift, Label::Diverged];
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    /// Lifts off while the CoM is still behind the support area.
    Momentum,
    /// Lifts off only once the CoM is over the support area.
    Stabilisation,
    None,
}

impl Strategy {
    pub fn as_str(&self) -> &'static str {
        match self {
            Strategy::Momentum => "momentum",
            Strategy::Stabilisation => "stabilisation",
            Strategy::None => "none",
        }
    }
}

/// Why a run ended (issue 15). Only `Horizon`, `Diverged` and `BodyContact` happen with the
/// default switches; the others are the opt-in early stops of `outcome.*`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// Ran to the end of its duration.
    Horizon,
    /// A non-finite or runaway state (`diverged`).
    Diverged,
    /// A body point at the floor or in the chair (`outcome.stop_at_body_contact`).
    BodyContact,
    /// A fall after success (`outcome.early_stop`).
    LaterFall,
    /// An exit before success with no recovery possible (`outcome.stop_at_unrecoverable_exit`).
    UnrecoverableExit,
    /// Success with the strategy decided, `stays_up` not asked for (`outcome.stays_up_needed`).
    Success,
    /// Stood up and holds still with nothing left to change it (`outcome.stop_when_still`).
    Still,
    /// The feet would leave the floor while the body goes over their toes
    /// (`outcome.stop_at_feet_off_floor`, `Tracker::feet_off_floor`).
    FeetOffFloor,
    /// The knee inside the chair after the fall was decided (`outcome.stop_at_fallen_onto_chair`,
    /// `Tracker::fallen_onto_chair`).
    FallenOntoChair,
}

impl StopReason {
    pub fn as_str(&self) -> &'static str {
        match self {
            StopReason::Horizon => "horizon",
            StopReason::Diverged => "diverged",
            StopReason::BodyContact => "body_contact",
            StopReason::LaterFall => "later_fall",
            StopReason::UnrecoverableExit => "unrecoverable_exit",
            StopReason::Success => "success",
            StopReason::Still => "still",
            StopReason::FeetOffFloor => "feet_off_floor",
            StopReason::FallenOntoChair => "fallen_onto_chair",
        }
    }
    pub const ALL: [StopReason; 9] = [
        StopReason::Horizon,
        StopReason::Diverged,
        StopReason::BodyContact,
        StopReason::LaterFall,
        StopReason::UnrecoverableExit,
        StopReason::Success,
        StopReason::Still,
        StopReason::FeetOffFloor,
        StopReason::FallenOntoChair,
    ];
}

/// One recorded sample, as the tracker sees it.
#[derive(Debug, Clone, Copy, Default)]
pub struct Sample {
    pub t: f64,
    pub com: Vec2,
    pub hip_y: f64,
    pub chair_fy: f64,
    pub torque_muscle: Vec4,
    pub torque_postural: Vec4,
    pub torque_impedance: Vec4,
    pub torque_intrinsic: Vec4,
    /// The part of the muscle torque that the stance tone adds.
    pub torque_tone: Vec4,
    pub qd: Vec4,
    /// θ̂ − θ: the tracking error of the reference motion (the subject's measured kinematics).
    pub q_err: Vec4,
    /// Whether t lies within the reference motion (its last sample's time or before).
    pub in_reference: bool,
    /// Σ_i m_i² at this sample.
    pub activation_sq_sum: f64,
    pub activation_max: f64,
    /// (lowest body point's height, the lumbar point or head top inside the chair).
    pub body_clearance: (f64, bool),
    pub postural_clipped: bool,
    /// The floor's vertical reaction on the feet (N).
    pub floor_fy: f64,
    /// The feet stand on the floor (`foot.cop_limit`): it can push them but not pull them. False
    /// for the paper's pinned feet, which the floor may pull.
    pub feet_stand: bool,
    /// The floor's reaction is not one a foot standing on it gives: it pulls, or its CoP lies
    /// beyond the heel or the toe (foot.rs).
    pub cop_off_foot: bool,
    /// The ankle torque the floor could not react (`foot.cop_limit`), N·m.
    pub torque_foot: f64,
    /// The chair's front face's push on the knee (chair.rs), N.
    pub chair_face_fx: f64,
    /// How far the knee is inside the chair behind its front face (`chair::knee_face_depth`), m.
    pub knee_face_depth_m: f64,
    /// How far the knee is inside the chair through its nearest surface (`chair::knee_chair_depth`), m.
    pub knee_chair_depth_m: f64,
    /// How far the joint furthest outside its range (`resistance.range_lo_rad` … `range_hi_rad`,
    /// where eq. (2)'s limit torque sets in) is beyond it, rad (0 inside every range).
    pub range_excursion_rad: f64,
}

/// Named scalar metrics (NaN where an event did not happen).
pub const METRIC_NAMES: [&str; N_METRICS] = [
    "seat_off_time_s",
    "lift_off_time_s",
    "com_x_at_seat_off_m",
    "com_x_at_lift_off_m",
    "time_com_reaches_eta_s",
    "success_time_s",
    "com_x_at_success_m",
    "max_com_height_m",
    "final_com_x_m",
    "final_com_y_m",
    "peak_torque_muscle_ankle_nm",
    "peak_torque_muscle_knee_nm",
    "peak_torque_muscle_hip_nm",
    "peak_torque_muscle_trunk_nm",
    "peak_torque_postural_ankle_nm",
    "peak_torque_postural_knee_nm",
    "peak_torque_postural_hip_nm",
    "peak_torque_postural_trunk_nm",
    "peak_torque_impedance_ankle_nm",
    "peak_torque_impedance_knee_nm",
    "peak_torque_impedance_hip_nm",
    "peak_torque_impedance_trunk_nm",
    "feedback_torque_share",
    "postural_torque_share",
    "impedance_torque_share",
    "muscle_effort_s",
    "postural_saturation_share",
    "fall_time_s",
    "exit_time_s",
    "end_time_s",
    // Issue 7: the delay-free element, stance, work and contact.
    "peak_torque_intrinsic_ankle_nm",
    "peak_torque_intrinsic_knee_nm",
    "peak_torque_intrinsic_hip_nm",
    "peak_torque_intrinsic_trunk_nm",
    "intrinsic_torque_share",
    "rise_feedback_share_ankle",
    "rise_feedback_share_knee",
    "rise_feedback_share_hip",
    "rise_feedback_share_trunk",
    "rise_muscle_positive_work_j",
    "rise_element_dissipation_j",
    "peak_activation",
    "stance_engaged_time_s",
    "stance_saturation_share",
    "stance_min_support_margin_m",
    "min_body_height_m",
    "body_down_time_s",
    "tracking_rms_rad",
    // The feet on the floor (foot.rs).
    "floor_min_force_y_n",
    "cop_off_foot_share",
    "foot_limit_share",
    "peak_torque_foot_nm",
    // The rise's speed (docs/calibration.md H17).
    "rise_peak_joint_speed_radps",
    // Support the rise takes from the chair's front face on the knee (docs/calibration.md H18).
    "rise_peak_chair_face_force_n",
    // How far a joint goes past its range in the rise (docs/calibration.md H19).
    "rise_peak_range_excursion_rad",
    // The knee's deepest excursion into the chair behind its front face, the whole run (issue 11
    // item 4: no point of the body inside the chair; docs/calibration.md H23).
    "max_knee_face_depth_m",
    // When the feet would leave the floor with the CoM beyond the toes (a fall over them;
    // `Tracker::feet_off_floor`).
    "feet_off_floor_time_s",
    // The knee's deepest point inside the chair through the block's nearest surface (the front
    // face or the seat's top), the whole run (`chair::knee_chair_depth`).
    "max_knee_chair_depth_m",
    // When the knee was first inside the chair after the fall was decided (`Tracker::fallen_onto_chair`).
    "fallen_onto_chair_time_s",
];
pub const N_METRICS: usize = 59;

/// How long the CoM must fall outward and downward after an exit for `Tracker::unrecoverable`.
/// Engine 0.10's recovering runs of the bundled sweeps fall out and down for up to 132 ms before
/// they come back (point 112 of random_onsets_sobol: the body sinks back towards the seat behind
/// the heels and rises again), so 50 ms (engines ≤ 0.9) stopped two of them as falls; 0.25 s
/// keeps a margin of 1.9× over the longest measured (docs/sweeps.md).
pub const NO_RECOVERY_HOLD_S: f64 = 0.25;

/// After success, stance metrics skip this long (the settling of the rise itself).
pub const STANCE_SETTLE_S: f64 = 1.0;

#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub label: Label,
    pub strategy: Strategy,
    /// After success, the body stayed over the feet and above the collapse height to the end.
    pub stays_up: bool,
    /// "forward", "backward", "down" (collapse) or "" (no later fall).
    pub fall_direction: &'static str,
    pub metrics: [f64; N_METRICS],
    /// Why the run ended (its time is `end_time_s`).
    pub stop: StopReason,
}

impl Outcome {
    pub fn metric(&self, name: &str) -> Option<f64> {
        METRIC_NAMES.iter().position(|n| *n == name).map(|i| self.metrics[i])
    }
}

/// Follows a run sample by sample and classifies it.
#[derive(Debug, Clone)]
pub struct Tracker {
    c: OutcomeCriteria,
    chair_height_m: f64,
    had_contact: bool,
    seat_off: Option<(f64, f64)>,
    lift_off: Option<(f64, f64)>,
    eta_time: Option<f64>,
    success: Option<(f64, f64)>,
    exit: Option<(f64, Label)>,
    later_fall: Option<(f64, &'static str)>,
    was_inside: bool,
    diverged: bool,
    max_com_y: f64,
    last: Sample,
    dt_sum: f64,
    /// Peak |τ| per joint and ∫Σ|τ| dt, by source: muscle, postural, impedance, intrinsic.
    peak: [[f64; 4]; 4],
    abs_sum: [f64; 4],
    effort: f64,
    clipped_time: f64,
    prev_t: Option<f64>,
    /// Per joint, from t = 0 to success: ∫|synergy muscle torque|, ∫|feedback torque|.
    rise_synergy: [f64; 4],
    rise_feedback: [f64; 4],
    rise_positive_work: f64,
    rise_dissipation: f64,
    peak_activation: f64,
    stance_engaged_s: Option<f64>,
    stance_time: f64,
    stance_clipped_time: f64,
    stance_margin: f64,
    min_body_y: f64,
    body_down: Option<f64>,
    tracking_sq: f64,
    tracking_time: f64,
    floor_min_fy: f64,
    cop_off_foot_time: f64,
    foot_limit_time: f64,
    peak_torque_foot: f64,
    /// max_j |θ̇_j| from t = 0 to `STANCE_SETTLE_S` after success (the whole run without one).
    rise_peak_speed: f64,
    /// The chair front face's largest push on the knee over the same span.
    rise_peak_face_force: f64,
    /// The largest `Sample::range_excursion_rad` over the same span.
    rise_peak_excursion: f64,
    /// The largest `Sample::knee_face_depth_m` and `knee_chair_depth_m` of the run.
    max_knee_face_depth: f64,
    max_knee_chair_depth: f64,
    stop: StopReason,
    /// Since when the CoM, after an exit before success, has been outside the support area
    /// (on either side), moving away from it and down (reset when any of these stops holding).
    falling_out_since: Option<f64>,
    /// When the fall became unrecoverable ([`OutcomeTracker::unrecoverable`]) first held: a run
    /// that diverges after it is labelled by its fall, not `diverged`.
    fall_decided_s: Option<f64>,
    /// With `stop_when_still`: since when every joint's |θ̇| has been at most `still_speed_radps`
    /// (reset when one is not).
    still_since: Option<f64>,
    /// When the floor first had to pull the feet down while the CoM was beyond the toes after an
    /// exit or a later fall ([`Tracker::feet_off_floor`]).
    feet_off_floor: Option<f64>,
    /// When [`Tracker::fallen_onto_chair`] first held.
    fallen_onto_chair: Option<f64>,
}

impl Tracker {
    pub fn new(c: OutcomeCriteria, chair_height_m: f64) -> Self {
        Tracker {
            c,
            chair_height_m,
            had_contact: false,
            seat_off: None,
            lift_off: None,
            eta_time: None,
            success: None,
            exit: None,
            later_fall: None,
            was_inside: false,
            diverged: false,
            max_com_y: f64::NEG_INFINITY,
            last: Sample::default(),
            dt_sum: 0.0,
            peak: [[0.0; 4]; 4],
            abs_sum: [0.0; 4],
            effort: 0.0,
            clipped_time: 0.0,
            prev_t: None,
            rise_synergy: [0.0; 4],
            rise_feedback: [0.0; 4],
            rise_positive_work: 0.0,
            rise_dissipation: 0.0,
            peak_activation: 0.0,
            stance_engaged_s: None,
            stance_time: 0.0,
            stance_clipped_time: 0.0,
            stance_margin: f64::INFINITY,
            min_body_y: f64::INFINITY,
            body_down: None,
            tracking_sq: 0.0,
            tracking_time: 0.0,
            floor_min_fy: f64::INFINITY,
            cop_off_foot_time: 0.0,
            foot_limit_time: 0.0,
            peak_torque_foot: 0.0,
            rise_peak_speed: 0.0,
            rise_peak_face_force: 0.0,
            rise_peak_excursion: 0.0,
            max_knee_face_depth: 0.0,
            max_knee_chair_depth: 0.0,
            stop: StopReason::Horizon,
            falling_out_since: None,
            fall_decided_s: None,
            still_since: None,
            feet_off_floor: None,
            fallen_onto_chair: None,
        }
    }

    fn inside(&self, x: f64) -> bool {
        x >= self.c.support_x_min_m && x <= self.c.support_x_max_m
    }

    #[inline(always)]
    pub fn push(&mut self, s: &Sample) {
        let first = self.prev_t.is_none();
        let dt = self.prev_t.map_or(0.0, |p| s.t - p);
        self.prev_t = Some(s.t);
        let (x, y) = (s.com.x, s.com.y);
        let inside = self.inside(x);
        if self.c.stop_when_still {
            if s.qd.iter().all(|v| v.abs() <= self.c.still_speed_radps) {
                self.still_since.get_or_insert(s.t);
            } else {
                self.still_since = None;
            }
        }

        // Seat-off: the chair force reaches zero (after contact, or at once if never seated).
        if self.seat_off.is_none() {
            if s.chair_fy > 0.0 {
                self.had_contact = true;
            } else if self.had_contact || first {
                self.seat_off = Some((s.t, x));
            }
        }
        if self.lift_off.is_none() {
            let lifted = match self.c.lift_off {
                LiftOff::SeatOff => self.seat_off.is_some(),
                LiftOff::HipClearance => s.hip_y >= self.chair_height_m + self.c.hip_clearance_m,
            };
            if lifted {
                self.lift_off = Some((s.t, x));
            }
        }
        if self.eta_time.is_none() && y >= self.c.height_threshold_m {
            self.eta_time = Some(s.t);
        }
        if self.success.is_none() && y >= self.c.height_threshold_m && inside {
            self.success = Some((s.t, x));
        } else if self.success.is_some() && self.later_fall.is_none() {
            if !inside {
                self.later_fall = Some((s.t, if x > self.c.support_x_max_m { "forward" } else { "backward" }));
            } else if y < self.c.collapse_height_m {
                self.later_fall = Some((s.t, "down"));
            }
        }
        // A fall without success: after seat-off the CoM crosses out of the support area.
        if self.success.is_none() && self.exit.is_none() && self.seat_off.is_some() && self.was_inside && !inside {
            let dir = if x > self.c.support_x_max_m { Label::FellForward } else { Label::FellBackward };
            self.exit = Some((s.t, dir));
        }
        self.was_inside = inside;
        if let (Some(_), None, true) = (self.exit, self.success, dt > 0.0) {
            // The CoM's velocity as the backward difference over the step. Either side: a body
            // that left backward may come back over the feet and fall forward (engine 0.13's
            // δ3 ≈ −58 ms: out behind the heels at 1.6 s, folded forward over the toes at
            // 3.2 s); its label stays the first exit's (the paper's rule), but its fall is as
            // decided as one on the exit side.
            let (vx, vy) = ((x - self.last.com.x) / dt, (y - self.last.com.y) / dt);
            let out_away = (x > self.c.support_x_max_m && vx > 0.0) || (x < self.c.support_x_min_m && vx < 0.0);
            if out_away && vy < 0.0 {
                self.falling_out_since.get_or_insert(s.t);
            } else {
                self.falling_out_since = None;
            }
            if self.fall_decided_s.is_none() && self.unrecoverable() {
                self.fall_decided_s = Some(s.t);
            }
        }
        self.max_com_y = self.max_com_y.max(y);
        // The feet stand on the floor (foot.rs): a pull (F_y < 0) means they would leave it. With
        // the CoM beyond the toes, the body is going over them.
        if self.feet_off_floor.is_none()
            && s.feet_stand
            && s.floor_fy < 0.0
            && x > self.c.support_x_max_m
            && (self.exit.is_some() || self.later_fall.is_some())
        {
            self.feet_off_floor = Some(s.t);
            if self.success.is_none() {
                self.fall_decided_s.get_or_insert(s.t);
            }
        }
        // A body whose fall is decided (before success or after it) with its knee inside the
        // chair's block: it has fallen back against the chair.
        if self.fallen_onto_chair.is_none() && (self.fall_decided_s.is_some() || self.later_fall.is_some()) && s.knee_chair_depth_m > 0.0 {
            self.fallen_onto_chair = Some(s.t);
        }

        for (k, tau) in [s.torque_muscle, s.torque_postural, s.torque_impedance, s.torque_intrinsic].iter().enumerate() {
            for j in 0..4 {
                self.peak[k][j] = self.peak[k][j].max(tau[j].abs());
                self.abs_sum[k] += tau[j].abs() * dt;
            }
        }
        if self.success.is_none() {
            // The rise: synergy-driven muscle torque against every feedback torque (postural,
            // the delay-free elements, the stance tone); the elements' dissipation against the
            // muscles' positive work, Σ_joints ∫ max(0, ∓τ θ̇) dt.
            for j in 0..4 {
                let feedback = s.torque_postural[j] + s.torque_impedance[j] + s.torque_intrinsic[j] + s.torque_tone[j];
                self.rise_synergy[j] += (s.torque_muscle[j] - s.torque_tone[j]).abs() * dt;
                self.rise_feedback[j] += feedback.abs() * dt;
                self.rise_positive_work += (s.torque_muscle[j] * s.qd[j]).max(0.0) * dt;
                let element = s.torque_impedance[j] + s.torque_intrinsic[j];
                self.rise_dissipation += (-element * s.qd[j]).max(0.0) * dt;
            }
        }
        self.peak_activation = self.peak_activation.max(s.activation_max);
        self.floor_min_fy = self.floor_min_fy.min(s.floor_fy);
        if s.cop_off_foot {
            self.cop_off_foot_time += dt;
        }
        if s.torque_foot != 0.0 {
            self.foot_limit_time += dt;
        }
        self.peak_torque_foot = self.peak_torque_foot.max(s.torque_foot.abs());
        if self.success.is_some_and(|(ts, _)| s.t >= ts + STANCE_SETTLE_S) {
            self.stance_time += dt;
            if s.postural_clipped {
                self.stance_clipped_time += dt;
            }
            self.stance_margin = self.stance_margin.min((x - self.c.support_x_min_m).min(self.c.support_x_max_m - x));
        } else {
            // The rise and its settling: the speed of a kick at its end counts too.
            self.rise_peak_speed = s.qd.iter().fold(self.rise_peak_speed, |a, v| a.max(v.abs()));
            self.rise_peak_face_force = self.rise_peak_face_force.max(s.chair_face_fx);
            self.rise_peak_excursion = self.rise_peak_excursion.max(s.range_excursion_rad);
        }
        if s.in_reference {
            // RMS over the joints and the reference's span (a run that ends early counts the
            // time it ran).
            self.tracking_sq += s.q_err.norm_squared() / 4.0 * dt;
            self.tracking_time += dt;
        }
        self.max_knee_face_depth = self.max_knee_face_depth.max(s.knee_face_depth_m);
        self.max_knee_chair_depth = self.max_knee_chair_depth.max(s.knee_chair_depth_m);
        let (lowest, in_chair) = s.body_clearance;
        self.min_body_y = self.min_body_y.min(lowest);
        if self.body_down.is_none() && (lowest < 0.0 || in_chair) {
            self.body_down = Some(s.t);
        }
        self.effort += s.activation_sq_sum * dt;
        if s.postural_clipped {
            self.clipped_time += dt;
        }
        self.dt_sum += dt;
        self.last = *s;
    }

    pub fn mark_diverged(&mut self) {
        self.diverged = true;
        self.stop = StopReason::Diverged;
    }

    /// Record why the run ends (the simulation loop's stop tests).
    pub fn mark_stop(&mut self, why: StopReason) {
        self.stop = why;
    }

    /// Success reached and the strategy decided (lift-off seen): what a run that does not ask
    /// for `stays_up` needs to know.
    pub fn success_decided(&self) -> bool {
        self.success.is_some() && self.lift_off.is_some()
    }

    /// When the CoM first reached η over the feet.
    pub fn success_time(&self) -> Option<f64> {
        self.success.map(|s| s.0)
    }

    pub fn mark_stance_engaged(&mut self, t: f64) {
        self.stance_engaged_s = Some(t);
    }

    /// Some point of the body went below the floor or into the chair: the run ends.
    pub fn body_down(&self) -> bool {
        self.body_down.is_some()
    }

    /// The feet would leave the floor while the body goes over their toes: after an exit (before
    /// success) or a later fall, with the CoM beyond the toes, the floor would have to pull the
    /// feet down (F_y < 0). Feet that stand on the floor (`foot.cop_limit`) cannot be pulled: the
    /// foot tips about its toe and the body falls (no step is modelled). From here on a model that
    /// keeps the ankle pinned follows no physical motion: the ankle folds past its range and the
    /// state runs away (engine 0.14, full-length runs of the bundled sweeps: 2,474 `diverged`). A
    /// test proven on the bundled sweeps, not a theorem: no run in which it holds changes label,
    /// strategy or stays_up when it ends there (docs/sweeps.md). Behind the heels it is not a
    /// fall: 15 such runs of the bundled sweeps come back over the feet and stand.
    pub fn feet_off_floor(&self) -> bool {
        self.feet_off_floor.is_some()
    }

    /// The knee is inside the chair's block (`chair::knee_chair_depth` > 0) after the fall is
    /// decided: a later fall after success, or an exit before it that cannot recover
    /// (`unrecoverable`) or whose feet left the floor. The body has fallen back against the
    /// chair. The face's penalty law (chair.rs) is a contact for a knee that rests or pushes on
    /// it; a falling body lands on it with the momentum of the whole body behind the shank
    /// (engine 0.15, δ3 = +13 ms: below the collapse height at 2.31 s, the knee hits the face
    /// with 4.2 kN at 3.08 s and sinks 1.11 cm, the deepest of the δ3 line). The face's law is
    /// no model of that impact, so the run ends at its first sample, with its outcome decided as
    /// the early stop decides it (`settled`, `unrecoverable`, `feet_off_floor`). Tested on the bundled
    /// sweeps: no run changes label, strategy or stays_up when it ends there (docs/sweeps.md).
    pub fn fallen_onto_chair(&self) -> bool {
        self.fallen_onto_chair.is_some()
    }

    /// The opt-in early stops of issue 15 that apply now, if any (checked after every step).
    pub fn decided(&self, c: &OutcomeCriteria) -> Option<StopReason> {
        if c.stop_at_unrecoverable_exit && self.unrecoverable() {
            Some(StopReason::UnrecoverableExit)
        } else if !c.stays_up_needed && self.success_decided() {
            Some(StopReason::Success)
        } else {
            None
        }
    }

    /// The body stood up and holds still, with nothing left that could move it: the stance stage
    /// engaged, every time input constant from `inputs_constant_from_s` on (the synergies' drive,
    /// the reference, a push), and every joint's |θ̇| at most `still_speed_radps` for
    /// `still_hold_s`. What remains of the stance stage's ramps decays as e^(−t/T) (T = 0.2 s);
    /// a still body under constant inputs at a stable equilibrium stays there. Not a theorem: a
    /// test proven on the bundled sweeps (tests/sweep/test_early_stop.py: every label, strategy
    /// and stays_up unchanged).
    pub fn still(&self, inputs_constant_from_s: f64) -> bool {
        match (self.still_since, self.prev_t, self.stance_engaged_s) {
            (Some(since), Some(t), Some(engaged)) => {
                let from = since.max(engaged).max(inputs_constant_from_s);
                self.success.is_some() && self.later_fall.is_none() && self.body_down.is_none() && t - from >= self.c.still_hold_s
            }
            _ => false,
        }
    }

    /// No recovery is possible after an exit before success: the CoM has been outside the
    /// support area (either side), moving away from it and downward, for
    /// [`NO_RECOVERY_HOLD_S`] without a break. Success needs the CoM back over the feet *and*
    /// up at η; the runs that recover (MODEL.md's −100 ms run dips behind the feet) are mostly
    /// still rising or already coming back while outside. Not a theorem: a test proven on the
    /// bundled sweeps (tests/sweep/test_early_stop.py: every label, strategy and stays_up
    /// unchanged; on engine 0.13, in all 213 of their recovering runs, the longest spell out,
    /// away and down is 156 ms, docs/sweeps.md).
    pub fn unrecoverable(&self) -> bool {
        match (self.exit, self.falling_out_since, self.prev_t) {
            (Some(_), Some(since), Some(t)) => self.success.is_none() && t - since >= NO_RECOVERY_HOLD_S,
            _ => false,
        }
    }

    /// Label and stays_up can no longer change. An exit before success does not settle the
    /// run: the CoM may come back over the feet and reach η, which is a success (success
    /// comes first in the criteria's order; docs/model.md's −100 ms run dips behind the feet and
    /// recovers), so stopping there would turn a success into a fall.
    pub fn settled(&self) -> bool {
        self.diverged || self.later_fall.is_some()
    }

    /// The outcome label. `diverged` only when the state ran away before the outcome was
    /// decided: a body that has already fallen past recovery (what `unrecoverable` tests, the
    /// early stop's criterion) and then runs away — a backward fall that drives the knee deep
    /// into the chair's front face — is labelled by its fall, as the early-stopped run is; its
    /// stop reason stays `diverged`.
    pub fn label(&self) -> Label {
        if self.diverged && self.fall_decided_s.is_none() {
            Label::Diverged
        } else if self.success.is_some() {
            Label::StoodUp
        } else if let Some((_, l)) = self.exit {
            l
        } else {
            Label::UnableToLift
        }
    }

    pub fn finish(&self) -> Outcome {
        let label = self.label();
        let strategy = match (label, self.lift_off) {
            (Label::StoodUp, Some((_, x))) => {
                if x < self.c.strategy_threshold_x_m {
                    Strategy::Momentum
                } else {
                    Strategy::Stabilisation
                }
            }
            _ => Strategy::None,
        };
        let nan = f64::NAN;
        let mut m = [nan; N_METRICS];
        m[0] = self.seat_off.map_or(nan, |v| v.0);
        m[1] = self.lift_off.map_or(nan, |v| v.0);
        m[2] = self.seat_off.map_or(nan, |v| v.1);
        m[3] = self.lift_off.map_or(nan, |v| v.1);
        m[4] = self.eta_time.unwrap_or(nan);
        m[5] = self.success.map_or(nan, |v| v.0);
        m[6] = self.success.map_or(nan, |v| v.1);
        m[7] = self.max_com_y;
        m[8] = self.last.com.x;
        m[9] = self.last.com.y;
        for k in 0..3 {
            for j in 0..JOINT_NAMES.len() {
                m[10 + 4 * k + j] = self.peak[k][j];
            }
        }
        let total: f64 = self.abs_sum.iter().sum();
        let share = |v: f64| if total > 0.0 { v / total } else { 0.0 };
        m[22] = share(self.abs_sum[1] + self.abs_sum[2] + self.abs_sum[3]);
        m[23] = share(self.abs_sum[1]);
        m[24] = share(self.abs_sum[2]);
        m[25] = self.effort;
        m[26] = if self.dt_sum > 0.0 { self.clipped_time / self.dt_sum } else { 0.0 };
        m[27] = self.later_fall.map_or(nan, |v| v.0);
        m[28] = self.exit.map_or(nan, |v| v.0);
        m[29] = self.last.t;
        for j in 0..4 {
            m[30 + j] = self.peak[3][j];
            let rise = self.rise_synergy[j] + self.rise_feedback[j];
            m[35 + j] = if rise > 0.0 { self.rise_feedback[j] / rise } else { 0.0 };
        }
        m[34] = share(self.abs_sum[3]);
        m[39] = self.rise_positive_work;
        m[40] = self.rise_dissipation;
        m[41] = self.peak_activation;
        m[42] = self.stance_engaged_s.unwrap_or(nan);
        m[43] = if self.stance_time > 0.0 { self.stance_clipped_time / self.stance_time } else { nan };
        m[44] = if self.stance_margin.is_finite() { self.stance_margin } else { nan };
        m[45] = self.min_body_y;
        m[46] = self.body_down.map_or(nan, |t| t);
        m[47] = if self.tracking_time > 0.0 { (self.tracking_sq / self.tracking_time).sqrt() } else { nan };
        let time_share = |v: f64| if self.dt_sum > 0.0 { v / self.dt_sum } else { 0.0 };
        m[48] = if self.floor_min_fy.is_finite() { self.floor_min_fy } else { nan };
        m[49] = time_share(self.cop_off_foot_time);
        m[50] = time_share(self.foot_limit_time);
        m[51] = self.peak_torque_foot;
        m[52] = self.rise_peak_speed;
        m[53] = self.rise_peak_face_force;
        m[54] = self.rise_peak_excursion;
        m[55] = self.max_knee_face_depth;
        m[56] = self.feet_off_floor.unwrap_or(nan);
        m[57] = self.max_knee_chair_depth;
        m[58] = self.fallen_onto_chair.unwrap_or(nan);
        Outcome {
            label,
            strategy,
            // A body that touched the floor or fell into the chair did not stay up, even where
            // its CoM never left the support area first.
            // A run stopped at success has not followed the body: `stays_up` is not known and
            // is never claimed.
            stays_up: label == Label::StoodUp && self.later_fall.is_none() && self.body_down.is_none() && self.stop != StopReason::Success,
            fall_direction: match (self.later_fall, self.body_down, label) {
                (Some(v), _, _) => v.1,
                (None, Some(_), Label::StoodUp) => "down",
                _ => "",
            },
            metrics: m,
            stop: self.stop,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;

    /// A CoM path sampled every 1 ms: seated (chair force), then off the seat along `path`.
    fn track(path: impl Fn(f64) -> (f64, f64), until_s: f64) -> Tracker {
        track_with(path, |_, s| s, until_s)
    }

    /// `track` with each sample's other fields set by `more(t, sample)`.
    fn track_with(path: impl Fn(f64) -> (f64, f64), more: impl Fn(f64, Sample) -> Sample, until_s: f64) -> Tracker {
        let m = Model::default();
        let mut tr = Tracker::new(m.outcome, m.chair.height_m);
        let n = (until_s / 1e-3).round() as usize;
        for i in 0..=n {
            let t = i as f64 * 1e-3;
            let (x, y) = path(t);
            let chair_fy = if t < 0.1 { 100.0 } else { 0.0 };
            tr.push(&more(t, Sample { t, com: Vec2::new(x, y), chair_fy, ..Default::default() }));
        }
        tr
    }

    #[test]
    fn falling_out_and_down_is_unrecoverable_after_the_hold() {
        // Inside until 0.2 s, then forward out of the support area (x_max = 0.2 m) and down.
        let path = |t: f64| if t < 0.2 { (0.0, 0.8) } else { (0.21 + (t - 0.2), 0.8 - (t - 0.2)) };
        assert!(!track(path, 0.2 + 0.8 * NO_RECOVERY_HOLD_S).unrecoverable());
        let tr = track(path, 0.2 + 1.2 * NO_RECOVERY_HOLD_S);
        assert!(tr.unrecoverable());
        assert_eq!(tr.label(), Label::FellForward);
    }

    #[test]
    fn a_fall_over_the_other_side_is_decided_and_keeps_the_first_exits_label() {
        // Out behind the heels (x_min = −0.1 m) at 0.2 s, back over the feet, then out over the
        // toes (x_max = 0.2 m) and down from 0.5 s.
        let path = |t: f64| match t {
            t if t < 0.2 => (0.0, 0.8),
            t if t < 0.3 => (-0.11, 0.8),
            t if t < 0.5 => (0.0, 0.8),
            t => (0.21 + (t - 0.5), 0.8 - (t - 0.5)),
        };
        assert!(!track(path, 0.5 + 0.8 * NO_RECOVERY_HOLD_S).unrecoverable());
        let tr = track(path, 0.5 + 1.2 * NO_RECOVERY_HOLD_S);
        assert!(tr.unrecoverable());
        assert_eq!(tr.label(), Label::FellBackward);
    }

    #[test]
    fn rising_or_returning_outside_is_not() {
        // Behind the heels (x_min = −0.1 m) but rising, then coming back: MODEL.md's recovery.
        let rising = |t: f64| if t < 0.2 { (0.0, 0.8) } else { (-0.11 - (t - 0.2), 0.8 + 0.1 * (t - 0.2)) };
        assert!(!track(rising, 1.0).unrecoverable());
        let back = |t: f64| if t < 0.2 { (0.0, 0.8) } else { (-0.3 + 0.01 * (t - 0.2), 0.8 - (t - 0.2)) };
        assert!(!track(back, 1.0).unrecoverable());
        // A break in the fall restarts the hold.
        let wobble = |t: f64| {
            if t < 0.2 {
                (0.0, 0.8)
            } else {
                let k = ((t - 0.2) / (0.5 * NO_RECOVERY_HOLD_S)) as i64;
                (-0.11 - (t - 0.2), 0.8 + if k % 2 == 0 { -(t - 0.2) } else { 0.0 })
            }
        };
        assert!(!track(wobble, 1.0).unrecoverable());
    }

    /// `track` with the floor's vertical reaction `floor_fy(t)` (N), the feet standing on it.
    fn track_floor(path: impl Fn(f64) -> (f64, f64), floor_fy: impl Fn(f64) -> f64, until_s: f64) -> Tracker {
        track_with(path, |t, s| Sample { floor_fy: floor_fy(t), feet_stand: true, ..s }, until_s)
    }

    #[test]
    fn feet_pulled_with_the_com_beyond_the_toes_end_as_the_exits_fall() {
        // Out over the toes (x_max = 0.2 m) at 0.2 s; the floor pulls from 0.3 s, before the
        // no-recovery hold (0.25 s) has passed.
        let over = |t: f64| if t < 0.2 { (0.0, 0.8) } else { (0.21 + (t - 0.2), 0.8) };
        let pull = |t: f64| if t < 0.3 { 600.0 } else { -1.0 };
        let tr = track_floor(over, pull, 0.35);
        assert!(tr.feet_off_floor() && !tr.unrecoverable());
        assert_eq!(tr.finish().metric("feet_off_floor_time_s"), Some(0.3));
        // A run that runs away after it is labelled by its fall, not `diverged`.
        let mut gone = tr.clone();
        gone.mark_diverged();
        assert_eq!(gone.label(), Label::FellForward);
        // Without the pull, or before it, nothing is decided.
        assert!(!track_floor(over, |_| 600.0, 0.35).feet_off_floor());
        assert!(!track_floor(over, pull, 0.299).feet_off_floor());
    }

    #[test]
    fn feet_pulled_behind_the_heels_or_over_the_feet_are_not_a_fall() {
        // The bundled sweeps' backward pulls recover (docs/sweeps.md); over the feet, a pull in
        // the rise is the rule's bound (floor_min_force_y_n), not a fall.
        let behind = |t: f64| if t < 0.2 { (0.0, 0.8) } else { (-0.11 - (t - 0.2), 0.8) };
        let pull = |t: f64| if t < 0.3 { 600.0 } else { -1.0 };
        assert!(!track_floor(behind, pull, 0.5).feet_off_floor());
        assert!(!track_floor(|_| (0.0, 0.8), pull, 0.5).feet_off_floor());
        let mut gone = track_floor(behind, pull, 0.3);
        gone.mark_diverged();
        assert_eq!(gone.label(), Label::Diverged);
    }

    /// `track` with the knee `knee_depth_m(t)` inside the chair's block.
    fn track_knee(path: impl Fn(f64) -> (f64, f64), knee_depth_m: impl Fn(f64) -> f64, until_s: f64) -> Tracker {
        track_with(path, |t, s| Sample { knee_chair_depth_m: knee_depth_m(t), ..s }, until_s)
    }

    #[test]
    fn a_knee_in_the_chair_after_a_decided_fall_is_a_landing() {
        // Out behind the heels (x_min = −0.1 m) at 0.2 s, away and down from the next step:
        // decided at 0.451 s (the 0.25 s hold); the knee enters the chair at 0.6 s.
        let back = |t: f64| if t < 0.2 { (0.0, 0.8) } else { (-0.11 - (t - 0.2), 0.8 - (t - 0.2)) };
        let knee = |t: f64| if t < 0.6 { 0.0 } else { 1e-3 };
        let tr = track_knee(back, knee, 0.7);
        assert!(tr.unrecoverable() && tr.fallen_onto_chair());
        assert_eq!(tr.finish().metric("fallen_onto_chair_time_s"), Some(0.6));
        assert_eq!(tr.label(), Label::FellBackward);
        // A knee in the chair before the fall is decided is a seated or rising knee: not yet.
        let early = |t: f64| if t < 0.3 { 0.0 } else { 1e-3 };
        let tr = track_knee(back, early, 0.4);
        assert!(!tr.unrecoverable() && !tr.fallen_onto_chair());
        // … and it counts once the fall is decided.
        assert_eq!(track_knee(back, early, 0.5).finish().metric("fallen_onto_chair_time_s"), Some(0.451));
        // A body that never falls never lands, whatever its knee does.
        assert!(!track_knee(|_| (0.0, 0.8), |_| 1e-3, 1.0).fallen_onto_chair());
    }

    #[test]
    fn a_knee_in_the_chair_after_a_later_fall_is_a_landing() {
        // Up at η over the feet at 0.3 s (success), out behind the heels at 0.5 s (a later fall),
        // the knee in the chair from 0.55 s.
        let path = |t: f64| match t {
            t if t < 0.3 => (0.0, 0.8),
            t if t < 0.5 => (0.0, 1.05),
            t => (-0.11 - (t - 0.5), 1.05 - (t - 0.5)),
        };
        let knee = |t: f64| if t < 0.55 { 0.0 } else { 1e-3 };
        let tr = track_knee(path, knee, 0.6);
        assert!(tr.fallen_onto_chair());
        let o = tr.finish();
        assert_eq!((o.label, o.stays_up, o.fall_direction), (Label::StoodUp, false, "backward"));
        assert_eq!(o.metric("fallen_onto_chair_time_s"), Some(0.55));
    }

    #[test]
    fn decided_follows_the_switches() {
        let mut c = Model::default().outcome;
        let path = |t: f64| if t < 0.2 { (0.0, 0.8) } else { (0.21 + (t - 0.2), 0.8 - (t - 0.2)) };
        let tr = track(path, 0.5);
        assert_eq!(tr.decided(&c), None, "off by default");
        c.stop_at_unrecoverable_exit = true;
        assert_eq!(tr.decided(&c), Some(StopReason::UnrecoverableExit));
        // Success (η = 1 m over the feet) with lift-off seen: decided only if stays_up is not needed.
        let up = track(|t: f64| (0.0, 0.8 + t), 0.5);
        assert!(up.success_decided());
        assert_eq!(up.decided(&c), None);
        c.stays_up_needed = false;
        assert_eq!(up.decided(&c), Some(StopReason::Success));
    }
}
