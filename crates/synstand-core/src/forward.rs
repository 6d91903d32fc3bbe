//! The staged derivative of the closed-loop model (PAPER.md Fig. 1):
//! position → reference → actuation (synergies → muscles, postural control, impedance,
//! joint resistance, chair) → acceleration (eq. 1).

use crate::chair::chair_torques;
use crate::impedance::impedance_torque;
use crate::model::Model;
use crate::muscle::{MuscleSet, Vec12};
use crate::passive::joint_resistance;
use crate::postural::{postural_torque, DelayLine};
use crate::reference;
use crate::skeletal::{solve_spd4, Chain, Kinematics, Vec2, Vec4};
use crate::synergy::activations;
use nalgebra::SVector;

/// ODE state: θ (0..4), θ̇ (4..8), ∫Δq (8..12), filtered Δq̇ (12..16), θ_slow (16..20).
pub const STATE_LEN: usize = 20;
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
}

impl Engine {
    pub fn new(model: Model) -> Engine {
        let chain = Chain::new(&model);
        let muscles = MuscleSet::new(&model);
        Engine { model, chain, muscles }
    }
}

/// Everything computed in one derivative evaluation (recorded at the accepted steps).
#[derive(Debug, Clone, Default)]
pub struct Outputs {
    pub kin: Kinematics,
    pub q_ref: Vec4,
    pub qd_ref: Vec4,
    pub activation: Vec12,
    pub torque_muscle: Vec4,
    pub torque_postural: Vec4,
    pub torque_impedance: Vec4,
    /// −D, the torque of the joint resistance.
    pub torque_resistance: Vec4,
    pub torque_chair: Vec4,
    pub force_chair: Vec2,
    pub qdd: Vec4,
    pub postural_clipped: [bool; 4],
    /// α_j c_j(t − δ_j), one per synergy.
    pub synergy_signals: Vec<f64>,
    /// The time at which q_ref, qd_ref, activation and synergy_signals were computed.
    pub time_inputs_s: Option<f64>,
}

/// dx/dt at (t, x). Returns None if the mass matrix is not positive definite (a non-finite state).
///
/// Runs the AVX2 build of the same code where the CPU has AVX2 (the muscle and resistance
/// loops then take four lanes per instruction). Both builds give bitwise the same result:
/// the code uses no fused multiply-add (Rust never contracts a·b + c) and every other
/// operation (add, mul, div, sqrt, bit operations) is correctly rounded in both
/// (`derivative_portable` is the baseline build, for the test of that).
pub fn derivative(e: &Engine, delay: &DelayLine, t: f64, x: &State, out: &mut Outputs) -> Option<State> {
    dispatch(e, delay, t, x, out, TimeInputs::Compute)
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

/// `derivative` with the choice of `TimeInputs`.
#[inline(always)]
pub fn dispatch(e: &Engine, delay: &DelayLine, t: f64, x: &State, out: &mut Outputs, time: TimeInputs) -> Option<State> {
    #[cfg(target_arch = "x86_64")]
    if crate::has_avx2() {
        // SAFETY: the CPU supports AVX2 (checked at run time).
        return unsafe { derivative_avx2(e, delay, t, x, out, time) };
    }
    derivative_body(e, delay, t, x, out, time)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn derivative_avx2(e: &Engine, delay: &DelayLine, t: f64, x: &State, out: &mut Outputs, time: TimeInputs) -> Option<State> {
    derivative_body(e, delay, t, x, out, time)
}

/// The baseline (no AVX2) build of `derivative` (only its four-lane sin/cos still takes AVX2
/// where present: `fasttrig::sin_cos4`, tested bitwise against the scalar form on its own).
pub fn derivative_portable(e: &Engine, delay: &DelayLine, t: f64, x: &State, out: &mut Outputs) -> Option<State> {
    derivative_body(e, delay, t, x, out, TimeInputs::Compute)
}

#[inline(always)]
fn derivative_body(e: &Engine, delay: &DelayLine, t: f64, x: &State, out: &mut Outputs, time: TimeInputs) -> Option<State> {
    let m = &e.model;
    let (q, qd, integral, filtered, q_slow) = (part(x, 0), part(x, 1), part(x, 2), part(x, 3), part(x, 4));

    // Position stage.
    let kin = e.chain.kinematics(&q, &qd);
    // Time-only inputs: the reference θ̂, θ̂̇ and the synergy drive, eqs. (9)–(12), (16).
    if !(time == TimeInputs::ReuseAtSameTime && out.time_inputs_s == Some(t)) {
        (out.q_ref, out.qd_ref) = reference::sample(&m.reference, t);
        out.activation = activations(&m.synergies, t, &mut out.synergy_signals);
        out.time_inputs_s = Some(t);
    }
    let (q_ref, qd_ref, act) = (out.q_ref, out.qd_ref, out.activation);

    // Actuation: activations → muscle torques, eqs. (3)–(8).
    let tau_mus = e.muscles.torques(&e.muscles.forces(&q, &qd, &act));

    // Delayed postural control, eqs. (13)–(14).
    let (dq, dqd) = if m.postural.delay_s > 0.0 { delay.at(t - m.postural.delay_s) } else { (q_ref - q, qd_ref - qd) };
    let post = postural_torque(&m.postural, &dq, &dqd, &integral, &filtered);

    // Intrinsic impedance (no delay), joint resistance D (eq. 2), chair Φ (eq. 1).
    let (tau_imp, slow_rate) = impedance_torque(&m.impedance, &q, &qd, &q_slow, &q_ref, &qd_ref);
    let tau_res = -joint_resistance(&m.resistance, &q, &qd);
    let (tau_chair, f_chair) = chair_torques(&m.chair, &e.chain, &kin);

    // Acceleration stage, eq. (1): I θ̈ = T_mus + T_p + τ_imp − D + Φ − h − g.
    let tau = tau_mus + post.torque + tau_imp + tau_res + tau_chair;
    let (mass, bias) = e.chain.mass_and_bias(&kin);
    let qdd = solve_spd4(&mass, &(tau - bias))?;

    let mut dx = State::zeros();
    for k in 0..4 {
        dx[k] = qd[k];
        dx[4 + k] = qdd[k];
        dx[8 + k] = post.integral_rate[k];
        dx[12 + k] = post.filter_rate[k];
        dx[16 + k] = slow_rate[k];
    }
    out.kin = kin;
    out.torque_muscle = tau_mus;
    out.torque_postural = post.torque;
    out.torque_impedance = tau_imp;
    out.torque_resistance = tau_res;
    out.torque_chair = tau_chair;
    out.force_chair = f_chair;
    out.qdd = qdd;
    out.postural_clipped = post.clipped;
    Some(dx)
}
