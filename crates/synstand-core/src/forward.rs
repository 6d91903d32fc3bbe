//! The staged derivative of the closed-loop model (the paper's Fig. 1):
//! position → reference → actuation (synergies → muscles, postural control, impedance,
//! joint resistance, chair) → acceleration (eq. 1).

use crate::chair::chair_torques;
use crate::foot::{self, floor_reaction, FootStatics};
use crate::impedance::impedance_torque;
use crate::intrinsic::SrsSet;
use crate::model::{Model, N_MUSCLES};
use crate::muscle::{MuscleSet, Vec12};
use crate::passive::joint_resistance;
use crate::postural::{postural_torque_with, CoupledGains, DelayLine, PosturalOut};
use crate::reference;
use crate::skeletal::{solve_spd4, Chain, Kinematics, Vec2, Vec4};
use crate::stance::{StanceCommand, StanceDesign};
use crate::synergy::activations;
use crate::Isa;
use nalgebra::SVector;

/// ODE state: θ (0..4), θ̇ (4..8), ∫Δq (8..12), filtered Δq̇ (12..16), θ_slow (16..20),
/// the 12 short-range-stiffness stretches s_i in m (20..32), their bond fractions b_i (32..44; 1
/// and constant without the element's history).
pub const STATE_LEN: usize = 44;
/// Where the short-range-stiffness stretches start in the state.
pub const STRETCH_AT: usize = 20;
/// Where the short-range-stiffness bond fractions start in the state.
pub const BOND_AT: usize = 32;
pub type State = SVector<f64, STATE_LEN>;

#[inline]
pub fn part(x: &State, i: usize) -> Vec4 {
    Vec4::new(x[4 * i], x[4 * i + 1], x[4 * i + 2], x[4 * i + 3])
}

/// The model with its derived constants: what the integrator needs.
#[derive(Debug, Clone)]
pub struct Engine {
    pub model: Model,
    pub chain: Chain,
    pub muscles: MuscleSet,
    pub srs: SrsSet,
    /// The stance stage's design (None when it is off or has no stabilising design).
    pub stance: Option<StanceDesign>,
    /// The postural PD's coupled gains (None: per joint, `postural.inertia_gains` off).
    pub postural_gains: Option<CoupledGains>,
    /// The feet's constants for the CoP and its limit (foot.rs).
    pub foot: FootStatics,
}

impl Engine {
    pub fn new(model: Model) -> Engine {
        let chain = Chain::new(&model);
        let muscles = MuscleSet::new(&model);
        let srs = SrsSet::new(&model, &muscles.r);
        let stance = StanceDesign::new(&model, &chain, &muscles);
        let postural_gains = CoupledGains::new(&model.postural, &chain);
        let foot = FootStatics::new(&model);
        Engine { model, chain, muscles, srs, stance, postural_gains, foot }
    }
}

/// The feedback loop's memory that the derivative reads: the delayed postural errors and the
/// stance stage's held command.
#[derive(Debug, Clone, Default)]
pub struct Control {
    pub delay: DelayLine,
    pub stance: StanceCommand,
}

impl Control {
    pub fn new(delay: DelayLine) -> Control {
        Control { delay, stance: StanceCommand::default() }
    }
}

/// Everything computed in one derivative evaluation (recorded at the accepted steps).
#[derive(Debug, Clone, Default)]
pub struct Outputs {
    pub kin: Kinematics,
    pub q_ref: Vec4,
    pub qd_ref: Vec4,
    pub activation: Vec12,
    /// The synergies' share of `activation` (eq. 16, before the stance tone is added; a
    /// time-only input).
    pub activation_synergy: Vec12,
    pub torque_muscle: Vec4,
    pub torque_postural: Vec4,
    pub torque_impedance: Vec4,
    /// Short-range stiffness of active muscle (delay-free feedback).
    pub torque_intrinsic: Vec4,
    /// The part of `torque_muscle` that the stance tone adds (feedback, not synergy).
    pub torque_tone: Vec4,
    /// −D, the torque of the joint resistance.
    pub torque_resistance: Vec4,
    pub torque_chair: Vec4,
    pub force_chair: Vec2,
    /// The push at the hip (N, horizontal).
    pub force_push: f64,
    /// The actuators' ankle joint torque (muscles, control, short-range stiffness, impedance,
    /// resistance): what the foot must react (foot.rs).
    pub torque_ankle: f64,
    /// The part of `torque_ankle` the floor cannot react (`foot.cop_limit`; 0 otherwise).
    pub torque_foot: f64,
    /// The floor's reaction on the feet (foot.rs).
    pub force_floor: Vec2,
    pub qdd: Vec4,
    pub postural_clipped: [bool; 4],
    /// α_j c_j(t − δ_j), one per synergy.
    pub synergy_signals: Vec<f64>,
    /// The time at which q_ref, qd_ref, activation and synergy_signals were computed.
    pub time_inputs_s: Option<f64>,
}

/// dx/dt at (t, x). Returns None if the mass matrix is not positive definite (a non-finite state).
///
/// Runs the widest build of the same code the CPU has (`Isa::best`: AVX-512, AVX2 or the
/// portable one; the muscle and resistance loops then take eight or four lanes per
/// instruction). Every build gives bitwise the same result: the code uses no fused
/// multiply-add (Rust never contracts a·b + c) and every other operation (add, mul, div, sqrt,
/// bit operations) is correctly rounded in each (`derivative_on` picks a build, for the test
/// of that).
pub fn derivative(e: &Engine, ctl: &Control, t: f64, x: &State, out: &mut Outputs) -> Option<State> {
    dispatch(Isa::best(), e, ctl, t, x, out, TimeInputs::Compute, Fill::All)
}

/// `derivative` in the build `isa`, or the portable one where this CPU lacks it.
pub fn derivative_on(isa: Isa, e: &Engine, ctl: &Control, t: f64, x: &State, out: &mut Outputs) -> Option<State> {
    dispatch(isa.or_portable(), e, ctl, t, x, out, TimeInputs::Compute, Fill::All)
}

/// Whether the time-only inputs (θ̂(t), θ̂̇(t), the synergy drive at t) are computed, or taken
/// from `out` when `out` already holds them for this very t (RK4's two mid-step stages share
/// t + h/2, and its last stage's t + h is the next step's first: computing each once halves
/// their cost). Only for a sequence of calls on one engine (`sim::simulate`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeInputs {
    Compute,
    ReuseAtSameTime,
}

/// Which of `Outputs` a call fills: all of them, or only the time-only inputs (for a later
/// call at the same time to reuse) where nothing reads the rest (RK4's stages 1–3 in
/// `sim::simulate`: only stage 0's outputs are observed and recorded). The rate is the same.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fill {
    All,
    TimeInputsOnly,
}

/// `derivative` in the build `isa` with the choice of `TimeInputs` and `Fill`. The caller
/// guarantees that this CPU runs `isa` (`Isa::is_available`; `Isa::best` always is).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn dispatch(
    isa: Isa,
    e: &Engine,
    ctl: &Control,
    t: f64,
    x: &State,
    out: &mut Outputs,
    time: TimeInputs,
    fill: Fill,
) -> Option<State> {
    match isa {
        // SAFETY: the caller checked that the CPU supports the build (see above).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { derivative_avx512(e, ctl, t, x, out, time, fill) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { derivative_avx2(e, ctl, t, x, out, time, fill) },
        _ => derivative_body(e, ctl, t, x, out, time, fill),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn derivative_avx2(e: &Engine, ctl: &Control, t: f64, x: &State, out: &mut Outputs, time: TimeInputs, fill: Fill) -> Option<State> {
    derivative_body(e, ctl, t, x, out, time, fill)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,avx2")]
#[inline]
unsafe fn derivative_avx512(
    e: &Engine,
    ctl: &Control,
    t: f64,
    x: &State,
    out: &mut Outputs,
    time: TimeInputs,
    fill: Fill,
) -> Option<State> {
    derivative_body(e, ctl, t, x, out, time, fill)
}

/// The baseline build of `derivative` (only its four-lane sin/cos still takes AVX2 where
/// present: `fasttrig::sin_cos4`, tested bitwise against the scalar form on its own).
pub fn derivative_portable(e: &Engine, ctl: &Control, t: f64, x: &State, out: &mut Outputs) -> Option<State> {
    derivative_on(Isa::Portable, e, ctl, t, x, out)
}

/// The paper's delayed PID, eqs. (13)–(14), on the error λ ago (or now, with no delay).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn paper_postural(
    e: &Engine,
    ctl: &Control,
    t: f64,
    q: &Vec4,
    qd: &Vec4,
    q_ref: &Vec4,
    qd_ref: &Vec4,
    integral: &Vec4,
    filtered: &Vec4,
) -> PosturalOut {
    let m = &e.model;
    if !m.postural.enabled {
        // What `postural_torque` returns when off, without the delay line's look-up.
        PosturalOut::default()
    } else if m.postural.delay_s > 0.0 {
        let (dq, dqd) = ctl.delay.at(t - m.postural.delay_s);
        postural_torque_with(&m.postural, e.postural_gains.as_ref(), &dq, &dqd, integral, filtered)
    } else {
        postural_torque_with(&m.postural, e.postural_gains.as_ref(), &(q_ref - q), &(qd_ref - qd), integral, filtered)
    }
}

#[inline(always)]
fn derivative_body(e: &Engine, ctl: &Control, t: f64, x: &State, out: &mut Outputs, time: TimeInputs, fill: Fill) -> Option<State> {
    let m = &e.model;
    let (q, qd, integral, filtered, q_slow) = (part(x, 0), part(x, 1), part(x, 2), part(x, 3), part(x, 4));
    let stretch = Vec12::from_fn(|i, _| x[STRETCH_AT + i]);
    let bond = Vec12::from_fn(|i, _| x[BOND_AT + i]);
    let stance = &ctl.stance;

    // Position stage.
    let kin = e.chain.kinematics(&q, &qd);
    // Time-only inputs: the reference θ̂, θ̂̇ and the synergy drive, eqs. (9)–(12), (16).
    if !(time == TimeInputs::ReuseAtSameTime && out.time_inputs_s == Some(t)) {
        (out.q_ref, out.qd_ref) = reference::sample(&m.reference, t);
        out.activation_synergy = activations(&m.synergies, t, &mut out.synergy_signals);
        out.time_inputs_s = Some(t);
    }
    // The stance tone (held with the step's command, ramped in after engagement).
    let mut act = out.activation_synergy;
    if let Some(d) = &e.stance {
        let level = d.tone_level(stance.engaged_s, t);
        if level > 0.0 {
            // With the hand-over the movement's drive fades as the stance tone comes in.
            let keep = if d.handover { 1.0 - level } else { 1.0 };
            act = (act * keep + stance.tone * level).map(|a| a.min(1.0));
        }
    }
    out.activation = act;
    let (q_ref, qd_ref) = (out.q_ref, out.qd_ref);

    // Actuation: activations → muscle torques, eqs. (3)–(8): F = a_F ∘ m + F_PE.
    // Without any F_max (the passive skeleton) both are exactly +0 at a finite state (see
    // `MuscleSet::exerts_force`): the muscle law's exponentials are skipped. (Only a stage with a
    // non-finite θ̇ can differ, and its θ̇ enters the step's θ: that step is not finite either way.)
    let (force_active, force_passive) =
        if e.muscles.exerts_force() { e.muscles.force_affine(&q, &qd) } else { (Vec12::zeros(), Vec12::zeros()) };
    let tau_mus = e.muscles.torques(&(force_active.component_mul(&act) + force_passive));

    // Postural control: the paper's delayed PID, eqs. (13)–(14), until stance engages; then
    // the predictive stance command held over the step (stance.rs), at once or, with
    // `stance.feedback_ramp_time_constant_s`, ramped in as the PID ramps out (a bumpless
    // transfer). Once the PID's share is gone its own states (∫Δq, filtered Δq̇) are held:
    // nothing reads them.
    let post = if t >= stance.engaged_s {
        let level = e.stance.as_ref().map_or(1.0, |d| d.feedback_level(stance.engaged_s, t));
        if level < 1.0 {
            let pid = paper_postural(e, ctl, t, &q, &qd, &q_ref, &qd_ref, &integral, &filtered);
            PosturalOut { torque: pid.torque * (1.0 - level) + stance.torque * level, clipped: stance.clipped, ..pid }
        } else {
            PosturalOut { torque: stance.torque, clipped: stance.clipped, ..PosturalOut::default() }
        }
    } else {
        paper_postural(e, ctl, t, &q, &qd, &q_ref, &qd_ref, &integral, &filtered)
    };

    // Delay-free elements: short-range stiffness (intrinsic.rs), the older joint impedances
    // (impedance.rs); joint resistance D (eq. 2), chair Φ (eq. 1), a push at the hip.
    let srs = e.srs.evaluate(&act, &stretch, &bond, &qd);
    let (tau_imp, slow_rate) = impedance_torque(&m.impedance, &q, &qd, &q_slow, &q_ref, &qd_ref);
    let tau_res = -joint_resistance(&m.resistance, &q, &qd);
    let (tau_chair, f_chair) = chair_torques(&m.chair, &e.chain, &kin);
    let push = m.perturbation.force_x(t);
    let tau_push = if push != 0.0 { e.chain.hip_force_torques(&kin, Vec2::new(push, 0.0)) } else { Vec4::zeros() };

    // Acceleration stage, eq. (1): I θ̈ = T_mus + T_p + τ_srs + τ_imp − D + Φ + τ_push − h − g.
    let tau = tau_mus + post.torque + srs.torque + tau_imp + tau_res + tau_chair + tau_push;
    let (mass, bias) = e.chain.mass_and_bias(&kin);
    let qdd = solve_spd4(&mass, &(tau - bias))?;
    // The feet stand on the floor (foot.rs): with `foot.cop_limit` the ankle passes on at most
    // the torque that puts the floor's CoP at the heel or the toe.
    let tau_ankle = tau_mus[0] + post.torque[0] + srs.torque[0] + tau_imp[0] + tau_res[0];
    let external = f_chair + Vec2::new(push, 0.0);
    // The limit needs the floor's reaction, so it returns it; without it the reaction is an output
    // only, computed below when the outputs are filled.
    let (tau_foot, qdd, floor) = if m.foot.cop_limit {
        // Eq. (1)'s right-hand side without the ankle's actuator torque (the chair's knee contact
        // and the push act on the shank directly, not through the foot).
        let mut rhs_free = tau - bias;
        rhs_free[0] = tau_chair[0] + tau_push[0] - bias[0];
        let (tau_foot, qdd, floor) = foot::limit(&e.foot, &e.chain, &kin, &mass, &rhs_free, tau_ankle, external, m.body.feet_mass_kg, qdd);
        (tau_foot, qdd, Some(floor))
    } else {
        (0.0, qdd, None)
    };

    let mut dx = State::zeros();
    for k in 0..4 {
        dx[k] = qd[k];
        dx[4 + k] = qdd[k];
        dx[8 + k] = post.integral_rate[k];
        dx[12 + k] = post.filter_rate[k];
        dx[16 + k] = slow_rate[k];
    }
    for i in 0..N_MUSCLES {
        dx[STRETCH_AT + i] = srs.stretch_rate[i];
        dx[BOND_AT + i] = srs.bond_rate[i];
    }
    if fill == Fill::TimeInputsOnly {
        return Some(dx);
    }
    // The part of the muscle torque that the stance tone adds (an output only).
    let tau_tone =
        if t >= stance.engaged_s { e.muscles.torques(&force_active.component_mul(&(act - out.activation_synergy))) } else { Vec4::zeros() };
    out.kin = kin;
    out.torque_muscle = tau_mus;
    out.torque_postural = post.torque;
    out.torque_impedance = tau_imp;
    out.torque_intrinsic = srs.torque;
    out.torque_tone = tau_tone;
    out.torque_resistance = tau_res;
    out.torque_chair = tau_chair;
    out.force_chair = f_chair;
    out.force_push = push;
    out.torque_ankle = tau_ankle;
    out.torque_foot = tau_foot;
    out.force_floor = floor.unwrap_or_else(|| floor_reaction(&e.chain, &kin, &qdd, external, m.body.feet_mass_kg));
    out.qdd = qdd;
    out.postural_clipped = post.clipped;
    Some(dx)
}
