//! The model's parameter types: joints, segments, muscles, chair, controllers, synergies,
//! reference motion and outcome criteria (one struct per TOML table).

use serde::{Deserialize, Serialize};

pub use crate::foot::Foot;
pub use crate::intrinsic::Intrinsic;
pub use crate::perturbation::Perturbation;
pub use crate::stance::Stance;

pub const N_JOINTS: usize = 4;
pub const N_MUSCLES: usize = 12;
/// Joint names (docs/model.md): relative angles, flexion (dorsiflexion) positive.
pub const JOINT_NAMES: [&str; N_JOINTS] = ["ankle", "knee", "hip", "trunk"];
pub const SEGMENT_NAMES: [&str; N_JOINTS] = ["shank", "thigh", "pelvis", "hat"];
/// Points returned by the kinematics, distal to proximal.
pub const POINT_NAMES: [&str; 5] = ["ankle", "knee", "hip", "lumbar", "head_top"];
/// The paper's 12 muscles (docs/model.md §3), in this fixed order everywhere.
pub const MUSCLE_NAMES: [&str; N_MUSCLES] = ["TA", "SOL", "GAS", "RF", "VAS", "BFL", "BFS", "GMA", "IL", "RA", "ES", "LD"];
/// Most synergies a model may hold (one per muscle).
pub const MAX_SYNERGIES: usize = N_MUSCLES;

/// A value per joint, keyed by joint name in TOML.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerJoint {
    #[serde(default)]
    pub ankle: f64,
    #[serde(default)]
    pub knee: f64,
    #[serde(default)]
    pub hip: f64,
    #[serde(default)]
    pub trunk: f64,
}

impl PerJoint {
    pub fn arr(&self) -> [f64; N_JOINTS] {
        [self.ankle, self.knee, self.hip, self.trunk]
    }
    pub fn from_arr(a: [f64; N_JOINTS]) -> Self {
        PerJoint { ankle: a[0], knee: a[1], hip: a[2], trunk: a[3] }
    }
    pub(super) fn fields_mut(&mut self) -> [&mut f64; N_JOINTS] {
        [&mut self.ankle, &mut self.knee, &mut self.hip, &mut self.trunk]
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    pub length_m: f64,
    pub mass_kg: f64,
    /// Distance of the segment's CoM from its distal joint, along the segment.
    pub com_from_distal_m: f64,
    /// Moment of inertia about the segment's own CoM.
    pub inertia_kgm2: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segments {
    pub shank: Segment,
    pub thigh: Segment,
    pub pelvis: Segment,
    pub hat: Segment,
}

impl Segments {
    pub fn arr(&self) -> [Segment; N_JOINTS] {
        [self.shank, self.thigh, self.pelvis, self.hat]
    }
    pub(super) fn arr_mut(&mut self) -> [&mut Segment; N_JOINTS] {
        [&mut self.shank, &mut self.thigh, &mut self.pelvis, &mut self.hat]
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    pub gravity_mps2: f64,
    /// Ankle joint position; the feet are fixed, the ankle is the chain's base.
    pub ankle_x_m: f64,
    pub ankle_height_m: f64,
    /// Fixed feet (not simulated): counted in the floor reaction and the whole-body CoM.
    pub feet_mass_kg: f64,
    /// Feet CoM, relative to the ankle (for the whole-body CoM option).
    pub feet_com_x_m: f64,
    pub feet_com_y_m: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Muscle {
    pub f_max_n: f64,
    pub l_opt_m: f64,
    pub l_slack_m: f64,
    /// Constant moment arms, + for flexors (dorsiflexors), − for extensors (docs/model.md).
    #[serde(default)]
    pub moment_arm_m: PerJoint,
}

impl Muscle {
    /// Whole muscle–tendon length at the reference posture (docs/model.md: l_ref = l_opt + l_slack).
    pub fn l_ref_m(&self) -> f64 {
        self.l_opt_m + self.l_slack_m
    }
}

/// Passive elastic branch of the muscle law, the paper's eq. (8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PassiveLaw {
    /// F_PE = F_max (e^{10(l̃−1)} − 1)/e^5 on [1, 1.5], held beyond: continuous (docs/model.md).
    Continuous,
    /// The scan's literal form: F_max e^{10(l̃−1)}/e^5 on [1, 1.5], F_max beyond (jumps at 1 and 1.5).
    PaperScan,
}

/// The length that normalises the muscle's velocity in eq. (7), ṽ = v / (velocity_scale · L).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum VelocityReference {
    /// L = l_ref = l_opt + l_slack, the whole unit (docs/model.md's first choice, like the length).
    #[default]
    Unit,
    /// L = l_opt: the fibres' maximum shortening velocity ≈ 10 l_opt/s (Hill 1938; Zajac 1989).
    /// With a rigid tendon the fibres move at the unit's speed; normalised by the whole unit, a
    /// vastus would still pull at half force while shortening at 14 l_opt/s (issue 7).
    Fibre,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuscleLaw {
    /// Width w of f_l = exp(−((l̃ − 1)/w)²), eq. (6); 1 as printed.
    pub length_width: f64,
    /// ṽ = v / (velocity_scale · L), eq. (7) (the paper's 10).
    pub velocity_scale: f64,
    /// L of eq. (7): the whole unit's l_ref or the fibres' l_opt.
    #[serde(default)]
    pub velocity_reference: VelocityReference,
    pub passive_law: PassiveLaw,
    /// Multiplies every F_max (all-muscle strength, e.g. for an elderly model).
    pub strength_scale: f64,
    /// Posture at which every muscle has l̃ = 1.
    pub reference_posture_rad: PerJoint,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Resistance {
    /// D_k = k [e^{a(θ − θ_hi)} − e^{a(θ_lo − θ)}] + b θ̇ (ankle, knee, hip), the paper's eq. (2).
    pub limit_stiffness_nm: f64,
    pub limit_exponent_per_rad: f64,
    pub range_lo_rad: PerJoint,
    pub range_hi_rad: PerJoint,
    pub damping_nms_per_rad: PerJoint,
    /// Trunk: the damping acts only outside this dead band of |θ̇_4| (paper: 0.0314 rad/s).
    pub trunk_dead_band_radps: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Chair {
    pub enabled: bool,
    pub height_m: f64,
    pub stiffness_npm: f64,
    pub damping_nspm: f64,
    pub horizontal_damping_nspm: f64,
    pub friction_coefficient: f64,
    pub seat_x_min_m: f64,
    pub seat_x_max_m: f64,
    /// Static friction of the seat (chair.rs): the horizontal force reaches μ F_y once the hip
    /// slides at `friction_transition_mps`, so a load below μ F_y only makes it creep.
    /// Off (the default): the paper's damper alone; on in the `static_seat` variant.
    #[serde(default)]
    pub static_friction: bool,
    /// v_t of the regularised Coulomb friction: the sliding speed at which it saturates.
    #[serde(default = "default_friction_transition_mps")]
    pub friction_transition_mps: f64,
    /// The chair's front face on the knee (chair.rs `knee_contact`): its own penalty spring and
    /// damper. Absent from a model file: the paper's seat values (10,000 N/m, 300 N·s/m), which
    /// the face shared before it had its own.
    #[serde(default = "default_face_stiffness_npm")]
    pub face_stiffness_npm: f64,
    #[serde(default = "default_face_damping_nspm")]
    pub face_damping_nspm: f64,
    /// The chair's frame behind the face's padding (chair.rs `knee_contact`): a second spring
    /// k_frame that a knee meets once it is `face_padding_m` inside the front face, where the
    /// face is the block's nearest surface. Absent from a model file: 0, no frame (engines ≤ 0.16).
    #[serde(default)]
    pub face_frame_stiffness_npm: f64,
    #[serde(default = "default_face_padding_m")]
    pub face_padding_m: f64,
}

fn default_face_padding_m() -> f64 {
    0.005
}

fn default_friction_transition_mps() -> f64 {
    0.01
}

fn default_face_stiffness_npm() -> f64 {
    10_000.0
}

fn default_face_damping_nspm() -> f64 {
    300.0
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Postural {
    pub enabled: bool,
    /// Nervous delay λ, the paper's eq. (14): 0 or at least one integration step.
    pub delay_s: f64,
    pub kp_nm_per_rad: PerJoint,
    pub ki_nm_per_rad_s: PerJoint,
    pub kd_nms_per_rad: PerJoint,
    pub torque_min_nm: f64,
    pub torque_max_nm: f64,
    /// First-order low-pass of the delayed velocity error; 0 = unfiltered.
    pub derivative_filter_hz: f64,
    /// Stop integrating a joint's error while its torque is clipped in the same direction.
    pub anti_windup: bool,
    /// Coupled gains from the chain's inertia (postural.rs): K_P = I(θ_d) ω_c² cos φ,
    /// K_D = I(θ_d) ω_c sin φ in place of the per-joint K_P, K_D (K_I stays per joint).
    #[serde(default)]
    pub inertia_gains: bool,
    /// ω_c of the coupled design: every mode of the chain crosses over here.
    #[serde(default = "default_crossover_radps")]
    pub crossover_radps: f64,
    /// φ, the PD's phase lead at ω_c.
    #[serde(default = "default_lead_deg")]
    pub lead_deg: f64,
    /// θ_d, the posture whose inertia I(θ_d) the coupled design uses.
    #[serde(default = "default_design_posture_rad")]
    pub design_posture_rad: PerJoint,
    /// A factor on the coupled K_P and K_D (1: the design; the ensemble's ±20 %).
    #[serde(default = "default_coupled_gain_scale")]
    pub coupled_gain_scale: f64,
}

fn default_coupled_gain_scale() -> f64 {
    1.0
}

fn default_crossover_radps() -> f64 {
    5.0
}
fn default_lead_deg() -> f64 {
    70.0
}
/// The seat-off posture of the per-joint design (models/default.toml).
fn default_design_posture_rad() -> PerJoint {
    PerJoint { ankle: 0.3, knee: 1.7, hip: 1.5, trunk: 0.6 }
}

/// The delay-free intrinsic muscle impedance (our addition, docs/model.md §10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImpedanceForm {
    /// Off: the paper's literal structure.
    None,
    /// τ = −K (θ − θ_slow) − B (θ̇ − θ̇_slow), θ_slow the body's own posture low-passed:
    /// resists fast deviations about the current operating point, tracks no reference.
    OwnPosture,
    /// τ = −K (θ − θ̂(t)) − B (θ̇ − θ̂̇(t)): about the reference on the simulation clock.
    Reference,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Impedance {
    pub form: ImpedanceForm,
    pub stiffness_nm_per_rad: PerJoint,
    pub damping_nms_per_rad: PerJoint,
    /// Time constant of the low-passed own posture θ_slow (form `own_posture`).
    pub posture_time_constant_s: f64,
}

/// Trapezoid temporal pattern c_j(t), docs/model.md §5 step 4 and eq. (16).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trapezoid {
    pub onset_s: f64,
    pub rise_end_s: f64,
    pub plateau_end_s: f64,
    pub offset_s: f64,
    pub amplitude: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampledPattern {
    pub t0_s: f64,
    pub dt_s: f64,
    pub values: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum TemporalPattern {
    Trapezoid(Trapezoid),
    Sampled(SampledPattern),
}

/// One synergy: spatial weights w_j (per muscle) and temporal pattern c_j, with the onset
/// shift δ_j and amplitude scale α_j of eq. (16).
#[derive(Debug, Clone, PartialEq)]
pub struct Synergy {
    pub weights: [f64; N_MUSCLES],
    pub pattern: TemporalPattern,
    pub onset_shift_s: f64,
    pub amplitude_scale: f64,
}

/// Reference joint trajectory θ̂(t), θ̂̇(t), sampled uniformly, cubic Hermite between samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    pub t0_s: f64,
    pub dt_s: f64,
    pub q_rad: Vec<[f64; N_JOINTS]>,
    pub qd_radps: Vec<[f64; N_JOINTS]>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    pub q_rad: PerJoint,
    pub qd_radps: PerJoint,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LiftOff {
    /// The chair force first reaches zero.
    SeatOff,
    /// The hip joint first rises `hip_clearance_m` above the chair height.
    HipClearance,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ComBody {
    /// The four simulated segments (docs/model.md default).
    MovingSegments,
    /// The four segments plus the fixed feet.
    WholeBody,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutcomeCriteria {
    /// Feet support area (x, relative to the world origin at the ankle), docs/model.md §8.
    pub support_x_min_m: f64,
    pub support_x_max_m: f64,
    /// Height threshold η.
    pub height_threshold_m: f64,
    pub com: ComBody,
    /// momentum if x_CoM at lift-off < this, else stabilisation (docs/model.md).
    pub strategy_threshold_x_m: f64,
    pub lift_off: LiftOff,
    pub hip_clearance_m: f64,
    /// After success, a CoM below this height also counts as a later fall (collapse).
    pub collapse_height_m: f64,
    /// |θ̇| above this, or a non-finite state, ends the run as `diverged`.
    pub runaway_speed_radps: f64,
    /// End the run once label and stays_up can no longer change.
    pub early_stop: bool,
    /// End the run when a point of the body other than the feet and the hip's seat contact
    /// reaches the floor or the chair (issue 7: the model has no contact there).
    #[serde(default = "yes")]
    pub stop_at_body_contact: bool,
    /// End the run when the feet would leave the floor while the body goes over their toes
    /// (`outcome::Tracker::feet_off_floor`; with `foot.cop_limit` only: pinned feet may be pulled).
    #[serde(default)]
    pub stop_at_feet_off_floor: bool,
    /// End the run when the knee is inside the chair's block after the fall is decided
    /// (`outcome::Tracker::fallen_onto_chair`): a fallen body landing against the chair, an
    /// impact the knee's face contact (chair.rs) is not built to hold.
    #[serde(default)]
    pub stop_at_fallen_onto_chair: bool,
    /// Issue 15: end the run after a first exit from the support area before success once no
    /// recovery is possible (`outcome::Tracker::unrecoverable`, proven on the bundled sweeps).
    #[serde(default)]
    pub stop_at_unrecoverable_exit: bool,
    /// Issue 15: whether the run must follow the body after success (`stays_up`, later falls);
    /// false ends it at success (once the strategy is decided) and leaves `stays_up` unknown.
    #[serde(default = "yes")]
    pub stays_up_needed: bool,
    /// Issue 15: end a run that stood up once it holds still — the stance stage engaged, the
    /// synergies' drive, the reference and any push over, and every joint's |θ̇| at most
    /// `still_speed_radps` for `still_hold_s` (`outcome::Tracker::still`, proven on the bundled
    /// sweeps); it stays up (stop reason `still`).
    #[serde(default)]
    pub stop_when_still: bool,
    #[serde(default = "default_still_speed_radps")]
    pub still_speed_radps: f64,
    #[serde(default = "default_still_hold_s")]
    pub still_hold_s: f64,
    /// With `stop_at_body_contact`: the hip deeper than this under the seat's surface, inside
    /// its span, is inside the chair, not on it (a seated body compresses the seat ≤ 0.09 m; a
    /// backward fall brings the hip back into the span from behind, 0.30–0.42 m deep).
    #[serde(default = "default_seat_depth_limit_m")]
    pub seat_depth_limit_m: f64,
}

fn yes() -> bool {
    true
}

fn default_still_speed_radps() -> f64 {
    1e-3
}

fn default_still_hold_s() -> f64 {
    0.5
}

fn default_seat_depth_limit_m() -> f64 {
    0.2
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Simulation {
    /// RK4 step, docs/model.md §5 (1 ms).
    pub dt_s: f64,
    pub duration_s: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub name: String,
    pub simulation: Simulation,
    pub body: Body,
    pub segments: Segments,
    pub muscles: [Muscle; N_MUSCLES],
    pub muscle_law: MuscleLaw,
    pub resistance: Resistance,
    pub chair: Chair,
    /// The feet on the floor: heel, toe and the CoP limit of the ankle torque (`foot.rs`).
    pub foot: Foot,
    pub postural: Postural,
    pub impedance: Impedance,
    /// Short-range stiffness of active muscle (`intrinsic.rs`).
    pub intrinsic: Intrinsic,
    /// Predictive stance control (`stance.rs`).
    pub stance: Stance,
    /// A push at the hip (`perturbation.rs`).
    pub perturbation: Perturbation,
    pub synergies: Vec<Synergy>,
    pub reference: Reference,
    pub initial: Initial,
    pub outcome: OutcomeCriteria,
    /// Where the synergies and reference came from (file names and hashes), for provenance.
    pub sources: Vec<(String, String)>,
}

impl Model {
    pub fn total_mass_kg(&self) -> f64 {
        self.segments.arr().iter().map(|s| s.mass_kg).sum()
    }

    /// This body with every actuator and passive element off: no muscle force (strength 0,
    /// which also removes F_PE), no postural or stance control, no impedance, no short-range
    /// stiffness, no joint resistance, no chair, no body contact. What is left is the rigid
    /// chain under gravity (Python's `Model.passive_chain`).
    pub fn passive_chain(&self) -> crate::error::Result<Model> {
        let mut m = self.clone();
        m.set_param("muscle_law.strength_scale", 0.0)?;
        m.set_param("postural.enabled", 0.0)?;
        m.set_choice("impedance.form", "none")?;
        m.set_param("resistance.limit_stiffness_nm", 0.0)?;
        for j in ["ankle", "knee", "hip", "trunk"] {
            m.set_param(&format!("resistance.damping_nms_per_rad.{j}"), 0.0)?;
        }
        m.set_param("chair.enabled", 0.0)?;
        m.set_param("foot.cop_limit", 0.0)?; // the chain's base pinned, as eq. (1) has it
        m.set_param("outcome.runaway_speed_radps", 1e4)?;
        m.set_param("intrinsic.enabled", 0.0)?;
        m.set_param("stance.enabled", 0.0)?;
        m.set_param("outcome.stop_at_body_contact", 0.0)?; // a free chain: no contact
        m.validate()?;
        Ok(m)
    }
}
