//! Predictive stance control: how a body with a 100 ms nervous delay stands still (issue 7).
//!
//! The paper's delayed PID (eqs. 13–14) cannot hold this body upright at any gain: its fastest
//! unstable mode (knee buckling, ≈ 14.7 s⁻¹) breaks the delayed-PD bound aλ < √2 (docs/model.md
//! §10). Humans stand with 100–200 ms delays by acting on the state
//! *predicted* over the delay from the delayed measurement and a copy of their own motor
//! commands (Kuo 1995; van der Kooij, Jacobs, Koopman & Grootenboer 1999; Gawthrop, Loram &
//! Lakie 2009–2011, predictive control of stance), with tonic muscle activity carrying the
//! static load (Loram & Lakie 2002). This stage is that controller:
//!
//! * **Tone.** At the upright set-point θ_eq (the reference's final posture) the muscle
//!   activations a_tone that hold it against gravity with least Σa² (eq. 15's solver, no
//!   EMG target), ramped in with time constant T_tone once stance is engaged; with
//!   `tone_follows_posture` the tone carries the static load of the *predicted* posture,
//!   a_tone + (∂a_tone/∂θ)(θ̂ − θ_eq) (tonic activity scales with lean, Loram & Lakie 2002),
//!   so the ±50 N·m postural torque is left for the dynamics.
//! * **Internal model.** The body, muscles at tone and joint resistance, linearised about (θ_eq, 0): ẋ = A x + B w, x = (θ − θ_eq, θ̇), w the joint
//!   torques of the motor commands. Discretised exactly for the step h (zero-order hold):
//!   x_{n+1} = Φ x_n + Γ w_n.
//! * **Prediction over the delay** (finite-spectrum assignment; Manitius & Olbrot 1979, the
//!   exact form of a Smith predictor for an unstable plant): with L = λ/h,
//!   x̂_n = Φ^L x_{n−L} + Σ_{j=1..L} Φ^{j−1} Γ w_{n−j},
//!   from the delayed measured state x_{n−L} and the efference copy w (the postural torque
//!   applied plus the joint torques of every activation's deviation from the tone, R·diag(a_F)).
//! * **Nonlinear prediction** (`nonlinear_every_steps`): every that many steps x̂_n is recomputed
//!   by the body's own equations over the window from the measured x_{n−L}, with the short-range
//!   stiffness and its state of step n − L (`srs_in_model`), and advanced in between by the
//!   linear model or by one RK4 step of the nonlinear one per step (`nonlinear_advance`).
//! * **Feedback on the prediction.** u_n = clip(u_eq − K x̂_n, τ_min, τ_max) with K the
//!   discrete LQR gain (Bryson's rule: angle, velocity and torque scales), the paper's clip.
//!
//! * **Hand-over** (`handover`): once engaged, the synergies' drive fades as the tone ramps in,
//!   a = (1 − ℓ(t)) a_syn + ℓ(t) a_tone: the movement program ends, the posture program takes over.
//!
//! The command is computed once per accepted step and held over it (a 1 kHz sampled
//! controller). The stage engages only once the CoM has reached η over the feet (the paper's
//! success), so it holds a body that stood up but cannot rescue a rise that never got there;
//! before that the paper's delayed PID acts alone.

use crate::chair::chair_torques;
use crate::foot::{self, FootStatics};
use crate::intrinsic::SrsSet;
use crate::inverse::solve_activations;
use crate::model::{Model, N_MUSCLES};
use crate::muscle::{Mat4x12, MuscleSet, Vec12};
use crate::passive::joint_resistance;
use crate::skeletal::{solve_spd4, Chain, Vec4};
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};
use std::ops::AddAssign;

pub type Vec8 = SVector<f64, 8>;
pub type Mat8 = SMatrix<f64, 8, 8>;
pub type Mat8x4 = SMatrix<f64, 8, 4>;
pub type Mat4x8 = SMatrix<f64, 4, 8>;
/// The internal model's state with the short-range stiffness: θ, θ̇, the 12 stretches s, the 12
/// bond fractions b (the body's own, forward.rs).
pub type Vec32 = SVector<f64, 32>;

/// Parameters of the stage (`[stance]` in the model file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stance {
    pub enabled: bool,
    /// Predict over the delay (true) or feed back the delayed state as it is (false: for
    /// comparison, the same LQR without prediction).
    pub predictive: bool,
    /// Share of the gravity-balancing tone switched on in stance (1 = all of the static load).
    pub tone_fraction: f64,
    /// Time constant of the tone's ramp after engagement (s).
    pub tone_time_constant_s: f64,
    /// The tone follows the static load of the predicted posture (linearised about θ_eq),
    /// not only of θ_eq.
    pub tone_follows_posture: bool,
    /// Bryson's rule scales of the LQR: Q = diag(1/θ_s², 1/ω_s²), R = I/τ_s².
    pub angle_scale_rad: f64,
    pub velocity_scale_radps: f64,
    pub torque_scale_nm: f64,
    /// Bryson scales of the CoM's horizontal position and velocity (the balance task:
    /// Q += J_xᵀJ_x / x_s² on the angles and / v_s² on the velocities, J_x the CoM's x row).
    pub com_scale_m: f64,
    pub com_velocity_scale_mps: f64,
    /// The clip of the stance command, ±(N·m); 0 = the paper's postural clip ([postural]).
    #[serde(default)]
    pub torque_limit_nm: f64,
    /// Hand over: once engaged, the synergies' drive fades out as the tone ramps in (the movement
    /// program ends, the posture program takes over), instead of running on beside it.
    #[serde(default)]
    pub handover: bool,
    /// Engage this long after the CoM first reached η over the feet (s).
    #[serde(default)]
    pub engage_delay_s: f64,
    /// Bumpless transfer (Åström & Hägglund 1995, §3.5: switching controllers without a jump in
    /// the command): once engaged, the postural torque is (1 − β) τ_PID + β τ_stance with
    /// β = 1 − e^{−(t − t_e)/T}, T this time constant (s); the PID runs on while its share lasts.
    /// 0 = a hard switch at engagement (engine ≤ 0.10), where the saturated stance command
    /// replaces the PID's in one step.
    #[serde(default)]
    pub feedback_ramp_time_constant_s: f64,
    /// Predict with the nonlinear internal model (body, muscles at the copied activations,
    /// resistance, chair) every this many steps; 0 = the linear prediction only.
    #[serde(default)]
    pub nonlinear_every_steps: f64,
    /// The nonlinear model's RK4 step over the delay window, in integration steps; 0 = the same
    /// as `nonlinear_every_steps` (one coarse step per recomputation period, the engine-0.4 form).
    /// Coarse steps make the prediction jump at each recomputation (docs/calibration.md, H7).
    #[serde(default)]
    pub nonlinear_step_steps: f64,
    /// The nonlinear internal model has the feet of the body it controls: with `foot.cop_limit`
    /// its ankle passes on only what keeps the floor's CoP on the foot (foot.rs), as the body's
    /// does; off, the internal model's feet are pinned (engine ≤ 0.7).
    #[serde(default)]
    pub foot_in_model: bool,
    /// The nonlinear internal model has the short-range stiffness of the body's muscles
    /// (intrinsic.rs), started from the element's stretches and bond fractions of the delayed
    /// step: without it the model is softer than the body by the element's stiffness, and quiet
    /// stance settles into a 4 Hz limit cycle whose amplitude is set by the element's yield
    /// (docs/calibration.md, H34); off, the element is left to the measurement (engine ≤ 0.12).
    #[serde(default)]
    pub srs_in_model: bool,
    /// Between the window's predictions, advance the prediction by the nonlinear internal model
    /// (one RK4 step per step with the copied command) instead of the linear one.
    #[serde(default)]
    pub nonlinear_advance: bool,
}

impl Default for Stance {
    /// Off (a model file without a `[stance]` table has no stance stage).
    fn default() -> Self {
        Stance {
            enabled: false,
            predictive: true,
            tone_fraction: 1.0,
            tone_time_constant_s: 0.2,
            tone_follows_posture: true,
            angle_scale_rad: 0.02,
            velocity_scale_radps: 0.2,
            torque_scale_nm: 50.0,
            com_scale_m: 0.01,
            com_velocity_scale_mps: 0.05,
            torque_limit_nm: 0.0,
            nonlinear_every_steps: 0.0,
            nonlinear_step_steps: 0.0,
            engage_delay_s: 0.0,
            feedback_ramp_time_constant_s: 0.0,
            handover: false,
            foot_in_model: false,
            srs_in_model: false,
            nonlinear_advance: false,
        }
    }
}

/// Everything the stage derives once from the model.
#[derive(Debug, Clone)]
pub struct StanceDesign {
    pub q_eq: Vec4,
    pub tone: Vec12,
    /// ∂a_tone/∂θ at θ_eq (zero unless the tone follows the posture).
    pub tone_gain: SMatrix<f64, 12, 4>,
    /// Torque the controller adds at equilibrium (what the tone does not carry).
    pub u_eq: Vec4,
    pub gain: Mat4x8,
    /// Joint torque per unit activation at θ_eq: R diag(F_max f_l f_v).
    pub torque_per_activation: Mat4x12,
    /// L = λ / h (steps of delay).
    pub lag_steps: usize,
    pub phi: Mat8,
    pub phi_lag: Mat8,
    /// Φ^{j−1} Γ for j = 1..L.
    pub input_response: Vec<Mat8x4>,
    pub predictive: bool,
    pub handover: bool,
    /// The nonlinear internal model has the short-range stiffness (`Stance::srs_in_model`).
    pub srs_in_model: bool,
    /// Advance the prediction nonlinearly between windows (`Stance::nonlinear_advance`).
    pub nonlinear_advance: bool,
    /// Steps between nonlinear predictions; 0 = linear.
    pub nonlinear_every: usize,
    /// The nonlinear model's RK4 step over the window, in integration steps (≥ 1).
    pub nonlinear_step: usize,
    pub dt_s: f64,
    pub tone_time_constant_s: f64,
    /// T of the postural command's bumpless transfer (`Stance::feedback_ramp_time_constant_s`).
    pub feedback_ramp_time_constant_s: f64,
    pub torque_min_nm: f64,
    pub torque_max_nm: f64,
}

/// θ̈ of the linearisation's plant: muscles at `act`, joint resistance, chair, plus the torque
/// `w`. The short-range stiffness is not in it: it yields beyond ≈ 1 % of l_opt (≈ 0.01 rad at
/// the ankle), far inside a sway, so a model that counted on its stiffness alone mispredicts as
/// soon as it yields (measured, engine 0.4: stance alone then fell at 0.7 s). Left to the
/// measurement, though, it makes the body stiffer than the model in small sway, and quiet stance
/// a 4 Hz limit cycle bounded by the yield (docs/calibration.md H34); so the nonlinear model can
/// carry the element with its own state, yield included (`plant_xdot_srs`, `stance.srs_in_model`).
/// With `stance.foot_in_model` (and `foot.cop_limit`) the feet are the body's (foot.rs).
#[inline(always)]
pub fn plant_qdd(m: &Model, chain: &Chain, muscles: &MuscleSet, act: &Vec12, q: &Vec4, qd: &Vec4, w: &Vec4) -> Option<Vec4> {
    let kin = chain.kinematics(q, qd);
    let tau_mus = muscles.torques(&muscles.forces(q, qd, act));
    let tau_res = -joint_resistance(&m.resistance, q, qd);
    let (tau_chair, f_chair) = chair_torques(&m.chair, chain, &kin);
    let (mass, bias) = chain.mass_and_bias(&kin);
    let qdd = solve_spd4(&mass, &(tau_mus + tau_res + tau_chair + w - bias))?;
    if !(m.stance.foot_in_model && m.foot.cop_limit) {
        return Some(qdd);
    }
    // The feet as forward.rs has them (foot.rs; no push: the internal model does not know it).
    let statics = FootStatics::new(m);
    let tau_ankle = tau_mus[0] + tau_res[0] + w[0];
    let mut rhs_free = tau_mus + tau_res + tau_chair + w - bias;
    rhs_free[0] = tau_chair[0] - bias[0];
    Some(foot::limit(&statics, chain, &kin, &mass, &rhs_free, tau_ankle, f_chair, m.body.feet_mass_kg, qdd).1)
}

/// ẋ = (θ̇, θ̈) of the internal model (`plant_qdd`) in its state x = (θ, θ̇).
#[inline(always)]
fn plant_xdot(m: &Model, chain: &Chain, muscles: &MuscleSet, act: &Vec12, tau: &Vec4, x: &Vec8) -> Option<Vec8> {
    let (q, qd) = (x.fixed_rows::<4>(0).into_owned(), x.fixed_rows::<4>(4).into_owned());
    let qdd = plant_qdd(m, chain, muscles, act, &q, &qd, tau)?;
    Some(Vec8::from_fn(|i, _| if i < 4 { qd[i] } else { qdd[i - 4] }))
}

/// ẋ of the internal model with the short-range stiffness (`stance.srs_in_model`), x = (θ, θ̇,
/// s, b): the element's torque enters as in the body (forward.rs, the ankle's share included),
/// its stretches and bond fractions follow intrinsic.rs at the copied activations.
#[inline(always)]
fn plant_xdot_srs(m: &Model, chain: &Chain, muscles: &MuscleSet, srs: &SrsSet, act: &Vec12, tau: &Vec4, x: &Vec32) -> Option<Vec32> {
    let q = Vec4::new(x[0], x[1], x[2], x[3]);
    let qd = Vec4::new(x[4], x[5], x[6], x[7]);
    let stretch = Vec12::from_fn(|i, _| x[8 + i]);
    let bond = Vec12::from_fn(|i, _| x[20 + i]);
    let element = srs.evaluate(act, &stretch, &bond, &qd);
    let qdd = plant_qdd(m, chain, muscles, act, &q, &qd, &(tau + element.torque))?;
    Some(Vec32::from_fn(|i, _| match i {
        0..=3 => qd[i],
        4..=7 => qdd[i - 4],
        8..=19 => element.stretch_rate[i - 8],
        _ => element.bond_rate[i - 20],
    }))
}

/// `window_rk4_step` for the internal model with the short-range stiffness.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn window_rk4_step_srs(
    m: &Model,
    chain: &Chain,
    muscles: &MuscleSet,
    srs: &SrsSet,
    act: &Vec12,
    tau: &Vec4,
    x: &Vec32,
    h: f64,
) -> Option<Vec32> {
    let k1 = plant_xdot_srs(m, chain, muscles, srs, act, tau, x)?;
    let k2 = plant_xdot_srs(m, chain, muscles, srs, act, tau, &(*x + k1 * (0.5 * h)))?;
    let k3 = plant_xdot_srs(m, chain, muscles, srs, act, tau, &(*x + k2 * (0.5 * h)))?;
    let k4 = plant_xdot_srs(m, chain, muscles, srs, act, tau, &(*x + k3 * h))?;
    Some(*x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0))
}

/// One step of `integrator::rk4_step` (the same formula, term for term) for the internal model.
///
/// Written out instead of passing `plant_xdot` to `rk4_step` in a closure: a closure is compiled
/// for the target features of the function it is written in, so it stayed a baseline-SSE2 call
/// from the AVX2 run loop (35 % of a default 3 s run, measured with `perf`); as plain inlined
/// calls the window's 400 plant evaluations per recomputation are built with the loop's AVX2.
/// The same bits either way (no FMA is enabled, so nothing is contracted).
#[inline(always)]
fn window_rk4_step(m: &Model, chain: &Chain, muscles: &MuscleSet, act: &Vec12, tau: &Vec4, x: &Vec8, h: f64) -> Option<Vec8> {
    let k1 = plant_xdot(m, chain, muscles, act, tau, x)?;
    let k2 = plant_xdot(m, chain, muscles, act, tau, &(*x + k1 * (0.5 * h)))?;
    let k3 = plant_xdot(m, chain, muscles, act, tau, &(*x + k2 * (0.5 * h)))?;
    let k4 = plant_xdot(m, chain, muscles, act, tau, &(*x + k3 * h))?;
    Some(*x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0))
}

/// x − (θ_eq, 0) of the full state's first eight components: the prediction as the LQR sees it.
#[inline(always)]
fn relative(d: &StanceDesign, x: &Vec32) -> Vec8 {
    Vec8::from_fn(|i, _| if i < 4 { x[i] - d.q_eq[i] } else { x[i] })
}

/// e^{M} for a small square matrix by scaling and squaring of its Taylor series.
fn expm<const N: usize>(a: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    let norm = a.abs().row_sum().max();
    let squarings = if norm > 0.5 { (norm / 0.5).log2().ceil() as u32 } else { 0 };
    let scaled = a / 2f64.powi(squarings as i32);
    let mut term = SMatrix::<f64, N, N>::identity();
    let mut sum = term;
    for k in 1..=16 {
        term = term * scaled / k as f64;
        sum += term;
    }
    for _ in 0..squarings {
        sum = sum * sum;
    }
    sum
}

/// The stabilising solution P of the discrete algebraic Riccati equation
/// P = Q + ΦᵀPΦ − ΦᵀPΓ(R + ΓᵀPΓ)⁻¹ΓᵀPΦ, by the structure-preserving doubling algorithm
/// (Chu, Fan & Lin 2005; quadratic convergence).
fn dare(phi: &Mat8, gamma: &Mat8x4, q: &Mat8, r: &nalgebra::Matrix4<f64>) -> Option<Mat8> {
    let r_inv = r.try_inverse()?;
    let (mut a, mut g, mut h) = (*phi, gamma * r_inv * gamma.transpose(), *q);
    for _ in 0..100 {
        let w = (Mat8::identity() + g * h).try_inverse()?;
        let a_next = a * w * a;
        let g_next = g + a * w * g * a.transpose();
        let h_next = h + a.transpose() * h * w * a;
        let change = (h_next - h).abs().max();
        (a, g, h) = (a_next, g_next, h_next);
        if !h.iter().all(|v| v.is_finite()) {
            return None;
        }
        if change <= 1e-12 * h.abs().max() {
            return Some((h + h.transpose()) * 0.5);
        }
    }
    None
}

impl StanceDesign {
    /// None when the stage is off, or when no stabilising design exists for this body (then
    /// the stage stays off: reported as `stance_engaged_time_s` = NaN).
    pub fn new(m: &Model, chain: &Chain, muscles: &MuscleSet) -> Option<StanceDesign> {
        let p = &m.stance;
        if !p.enabled {
            return None;
        }
        let last = m.reference.q_rad.len() - 1;
        let q_eq = Vec4::from(m.reference.q_rad[last]);
        let zero = Vec4::zeros();

        // Tone: least Σa² holding θ_eq, eq. (15) with no EMG target. The torque the muscles
        // must give is I·0 + h + g + D − Φ at rest, less the passive force.
        let static_tone = |q: &Vec4| -> (Vec12, Vec4, Mat4x12) {
            let kin = chain.kinematics(q, &zero);
            let (_, bias) = chain.mass_and_bias(&kin);
            let (tau_chair, _) = chair_torques(&m.chair, chain, &kin);
            let need = bias + joint_resistance(&m.resistance, q, &zero) - tau_chair;
            let (b_map, tau_passive) = muscles.torque_map(q, &zero);
            let ones = Vec12::repeat(1.0);
            let sol = solve_activations(&b_map, &(need - tau_passive), &Vec12::zeros(), &ones, &Vec12::zeros(), &ones);
            let tone = sol.activation * p.tone_fraction;
            (tone, need - tau_passive - b_map * tone, b_map)
        };
        let (tone, u_eq, b_map) = static_tone(&q_eq);
        // How the static-load tone changes with the posture (central differences).
        let mut tone_gain = SMatrix::<f64, 12, 4>::zeros();
        if p.tone_follows_posture {
            let h = 1e-4;
            for k in 0..4 {
                let mut dq = Vec4::zeros();
                dq[k] = h;
                let col = (static_tone(&(q_eq + dq)).0 - static_tone(&(q_eq - dq)).0) / (2.0 * h);
                tone_gain.set_column(k, &col);
            }
        }
        let tone_at = |q: &Vec4| (tone + tone_gain * (q - q_eq)).map(|a| a.clamp(0.0, 1.0));

        // Linearisation about (θ_eq, 0) with the tone, by central differences.
        let eps = 1e-6;
        let mut a = Mat8::zeros();
        let mut b = Mat8x4::zeros();
        // The tone law is part of the plant the LQR sees (prediction makes θ̂ = θ in the model).
        let f = |q: &Vec4, qd: &Vec4, w: &Vec4| plant_qdd(m, chain, muscles, &tone_at(q), q, qd, w);
        for j in 0..8 {
            let mut dq = Vec4::zeros();
            let mut dqd = Vec4::zeros();
            if j < 4 {
                dq[j] = eps;
            } else {
                dqd[j - 4] = eps;
            }
            let plus = f(&(q_eq + dq), &dqd, &u_eq)?;
            let minus = f(&(q_eq - dq), &(-dqd), &u_eq)?;
            let col = (plus - minus) / (2.0 * eps);
            for k in 0..4 {
                a[(k + 4, j)] = col[k];
            }
            if j >= 4 {
                a[(j - 4, j)] = 1.0;
            }
        }
        for j in 0..4 {
            let mut dw = Vec4::zeros();
            dw[j] = eps;
            let col = (f(&q_eq, &zero, &(u_eq + dw))? - f(&q_eq, &zero, &(u_eq - dw))?) / (2.0 * eps);
            for k in 0..4 {
                b[(k + 4, j)] = col[k];
            }
        }

        // Exact zero-order-hold discretisation: exp([[A, B], [0, 0]] h) = [[Φ, Γ], [0, I]].
        let h = m.simulation.dt_s;
        let mut aug = SMatrix::<f64, 12, 12>::zeros();
        aug.fixed_view_mut::<8, 8>(0, 0).copy_from(&(a * h));
        aug.fixed_view_mut::<8, 4>(0, 8).copy_from(&(b * h));
        let e = expm(&aug);
        let phi: Mat8 = e.fixed_view::<8, 8>(0, 0).into_owned();
        let gamma: Mat8x4 = e.fixed_view::<8, 4>(0, 8).into_owned();

        // LQR by Bryson's rule.
        let mut q = Mat8::zeros();
        for k in 0..4 {
            q[(k, k)] = 1.0 / (p.angle_scale_rad * p.angle_scale_rad);
            q[(k + 4, k + 4)] = 1.0 / (p.velocity_scale_radps * p.velocity_scale_radps);
        }
        let jx = chain.com_jacobian(&chain.kinematics(&q_eq, &zero)).row(0).transpose();
        let balance = jx * jx.transpose();
        q.fixed_view_mut::<4, 4>(0, 0).add_assign(&(balance / (p.com_scale_m * p.com_scale_m)));
        q.fixed_view_mut::<4, 4>(4, 4).add_assign(&(balance / (p.com_velocity_scale_mps * p.com_velocity_scale_mps)));
        let r = nalgebra::Matrix4::identity() / (p.torque_scale_nm * p.torque_scale_nm);
        let pm = dare(&phi, &gamma, &q, &r)?;
        let gain = (r + gamma.transpose() * pm * gamma).try_inverse()? * gamma.transpose() * pm * phi;

        let lag_steps = (m.postural.delay_s / h).round() as usize;
        let mut input_response = Vec::with_capacity(lag_steps);
        let mut power = Mat8::identity();
        for _ in 0..lag_steps {
            input_response.push(power * gamma);
            power *= phi;
        }
        let torque_per_activation = b_map;
        Some(StanceDesign {
            q_eq,
            tone,
            tone_gain,
            u_eq,
            gain,
            torque_per_activation,
            lag_steps,
            phi,
            phi_lag: power,
            input_response,
            predictive: p.predictive,
            handover: p.handover,
            srs_in_model: p.srs_in_model && m.intrinsic.enabled,
            nonlinear_advance: p.nonlinear_advance,
            nonlinear_every: p.nonlinear_every_steps.round() as usize,
            nonlinear_step: (if p.nonlinear_step_steps > 0.0 { p.nonlinear_step_steps } else { p.nonlinear_every_steps }).round().max(1.0)
                as usize,
            dt_s: h,
            tone_time_constant_s: p.tone_time_constant_s,
            feedback_ramp_time_constant_s: p.feedback_ramp_time_constant_s,
            torque_min_nm: if p.torque_limit_nm > 0.0 { -p.torque_limit_nm } else { m.postural.torque_min_nm },
            torque_max_nm: if p.torque_limit_nm > 0.0 { p.torque_limit_nm } else { m.postural.torque_max_nm },
        })
    }

    /// The stance command's share β of the postural torque at t ≥ engagement: 1 with no ramp,
    /// else 1 − e^{−(t − t_e)/T} (below 1 for ≈ 37 T, until e^{−(t − t_e)/T} < 2⁻⁵³).
    #[inline(always)]
    pub fn feedback_level(&self, engaged_s: f64, t: f64) -> f64 {
        if self.feedback_ramp_time_constant_s > 0.0 {
            ramp_in(engaged_s, t, self.feedback_ramp_time_constant_s)
        } else {
            1.0
        }
    }

    /// The tone's share at time t (0 before engagement, → 1 after).
    #[inline(always)]
    pub fn tone_level(&self, engaged_s: f64, t: f64) -> f64 {
        if t < engaged_s {
            0.0
        } else {
            ramp_in(engaged_s, t, self.tone_time_constant_s)
        }
    }
}

/// A first-order ramp from 0 at `engaged_s` towards 1, 1 − e^{−(t − t_e)/T}.
#[inline(always)]
fn ramp_in(engaged_s: f64, t: f64, time_constant_s: f64) -> f64 {
    1.0 - crate::fastexp::exp(-(t - engaged_s) / time_constant_s)
}

/// What the derivative needs of the stance stage at a time: when it engaged (∞ before) and
/// the held command.
#[derive(Debug, Clone, Copy)]
pub struct StanceCommand {
    pub engaged_s: f64,
    pub torque: Vec4,
    pub clipped: [bool; 4],
    /// The tone commanded for the step (before the ramp).
    pub tone: Vec12,
}

impl Default for StanceCommand {
    fn default() -> Self {
        StanceCommand { engaged_s: f64::INFINITY, torque: Vec4::zeros(), clipped: [false; 4], tone: Vec12::zeros() }
    }
}

/// The stage's memory over a run: measured states and efference copies of the last L steps.
#[derive(Debug, Clone)]
pub struct StanceMemory {
    states: Vec<Vec8>,
    inputs: Vec<Vec4>,
    /// The raw efference copy for the nonlinear internal model: postural torque, activations.
    torques: Vec<Vec4>,
    acts: Vec<Vec12>,
    /// The short-range stiffness's stretches and bond fractions of each step (with
    /// `srs_in_model`; empty otherwise).
    srs_states: Vec<(Vec12, Vec12)>,
    /// (step of the last nonlinear prediction, step of `x̂`, x̂): the prediction advanced since.
    last_nonlinear: Option<(usize, usize, Vec8)>,
    /// The full state (absolute angles, the element's) of the last prediction, for the nonlinear
    /// advance.
    last_full: Vec32,
    /// Steps pushed so far.
    len: usize,
}

impl StanceMemory {
    pub fn new(d: &StanceDesign) -> StanceMemory {
        let cap = d.lag_steps + 1;
        StanceMemory {
            states: vec![Vec8::zeros(); cap],
            inputs: vec![Vec4::zeros(); cap],
            torques: vec![Vec4::zeros(); cap],
            acts: vec![Vec12::zeros(); cap],
            srs_states: if d.srs_in_model { vec![(Vec12::zeros(), Vec12::zeros()); cap] } else { Vec::new() },
            last_nonlinear: None,
            last_full: Vec32::zeros(),
            len: 0,
        }
    }

    /// Record the measured state at the start of step n (time t0 + n·h).
    #[inline(always)]
    pub fn record_state(&mut self, d: &StanceDesign, q: &Vec4, qd: &Vec4) {
        let slot = self.len % self.states.len();
        let dq = q - d.q_eq;
        self.states[slot] = Vec8::from_fn(|i, _| if i < 4 { dq[i] } else { qd[i - 4] });
        self.len += 1;
    }

    /// Record the short-range stiffness's state at the start of step n, the newest state's
    /// step (with `srs_in_model`; a no-op otherwise).
    #[inline(always)]
    pub fn record_srs(&mut self, stretch: &Vec12, bond: &Vec12) {
        if !self.srs_states.is_empty() {
            let slot = (self.len - 1) % self.srs_states.len();
            self.srs_states[slot] = (*stretch, *bond);
        }
    }

    /// Record the efference copy held over step n (the newest state's step): the postural
    /// torque applied plus the joint torques of the activations' deviation from the tone.
    #[inline(always)]
    pub fn record_input(&mut self, d: &StanceDesign, postural: &Vec4, act: &Vec12) {
        let slot = (self.len - 1) % self.inputs.len();
        let mut w = *postural;
        let dact = act - d.tone;
        for i in 0..N_MUSCLES {
            // A muscle at its tone adds nothing: −0, which leaves every w_k as it is (+0 included),
            // in place of its product; branch-free, so the loop vectorises.
            let col = d.torque_per_activation.column(i);
            for k in 0..4 {
                w[k] += if dact[i] != 0.0 { col[k] * dact[i] } else { -0.0 };
            }
        }
        self.inputs[slot] = w;
        self.torques[slot] = *postural;
        self.acts[slot] = *act;
    }

    /// x̂_n by the nonlinear internal model: from the measured x_{n−L}, RK4 steps of k·h with the
    /// copied postural torques and activations held over each (a push is not in the model; the
    /// short-range stiffness is, with `srs_in_model`, from its state of step n − L). The state
    /// is in absolute angles, with the element's stretches and bond fractions (zero when the
    /// model has no element).
    #[inline(always)]
    fn window_end(&self, d: &StanceDesign, m: &Model, chain: &Chain, muscles: &MuscleSet, srs: &SrsSet) -> Option<Vec32> {
        let cap = self.states.len();
        let n = self.len - 1;
        let l = d.lag_steps.min(n);
        let k = d.nonlinear_step;
        // Integrated in absolute angles (θ, θ̇), each step the engine's RK4 (integrator.rs).
        let x0 = self.states[(n - l) % cap];
        let (stretch, bond) = if d.srs_in_model { self.srs_states[(n - l) % cap] } else { (Vec12::zeros(), Vec12::zeros()) };
        let mut x = Vec32::from_fn(|i, _| match i {
            0..=3 => d.q_eq[i] + x0[i],
            4..=7 => x0[i],
            8..=19 => stretch[i - 8],
            _ => bond[i - 20],
        });
        let mut j = n - l;
        while j < n {
            let steps = k.min(n - j);
            x = self.model_step(d, m, chain, muscles, srs, j, &x, steps as f64 * d.dt_s)?;
            j += steps;
        }
        Some(x)
    }

    /// One RK4 step of the internal model over h from x with the copy of step j's command.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn model_step(
        &self,
        d: &StanceDesign,
        m: &Model,
        chain: &Chain,
        muscles: &MuscleSet,
        srs: &SrsSet,
        j: usize,
        x: &Vec32,
        h: f64,
    ) -> Option<Vec32> {
        let cap = self.states.len();
        let (act, tau) = (self.acts[j % cap], self.torques[j % cap]);
        if d.srs_in_model {
            return window_rk4_step_srs(m, chain, muscles, srs, &act, &tau, x, h);
        }
        let x8 = window_rk4_step(m, chain, muscles, &act, &tau, &x.fixed_rows::<8>(0).into_owned(), h)?;
        Some(Vec32::from_fn(|i, _| if i < 8 { x8[i] } else { 0.0 }))
    }

    /// The stance command with the nonlinear prediction every `nonlinear_every` steps and, in
    /// between, that prediction advanced one step at a time with the copied inputs: by the
    /// linear model (x̂_{n+1} = Φ x̂_n + Γ w_n) or, with `nonlinear_advance`, by one RK4 step of
    /// the nonlinear internal model (the Smith form between corrections: the prediction moves
    /// as the model does, and the window's measurement corrects it every `nonlinear_every` steps).
    #[inline(always)]
    pub fn command_with(
        &mut self,
        d: &StanceDesign,
        m: &Model,
        chain: &Chain,
        muscles: &MuscleSet,
        srs: &SrsSet,
    ) -> (Vec4, [bool; 4], Vec12) {
        // Without a delay (L = 0) there is nothing to predict: x̂_n = x_n, as `command` gives (the
        // linear advance below needs Γ from a delay of at least one step).
        if d.nonlinear_every == 0 || !d.predictive || d.lag_steps == 0 {
            return self.command(d);
        }
        let n = self.len - 1;
        let cap = self.states.len();
        let advanced = match self.last_nonlinear {
            Some((n0, at, x)) if at + 1 == n && n - n0 < d.nonlinear_every => {
                if d.nonlinear_advance {
                    self.model_step(d, m, chain, muscles, srs, at, &self.last_full, d.dt_s).map(|full| {
                        self.last_full = full;
                        (n0, relative(d, &full))
                    })
                } else {
                    Some((n0, d.phi * x + d.input_response[0] * self.inputs[at % cap]))
                }
            }
            _ => None,
        };
        let x_hat = match advanced {
            Some((n0, next)) => {
                self.last_nonlinear = Some((n0, n, next));
                next
            }
            None => {
                let x = match self.window_end(d, m, chain, muscles, srs) {
                    Some(full) => {
                        self.last_full = full;
                        relative(d, &full)
                    }
                    None => self.predict(d),
                };
                self.last_nonlinear = Some((n, n, x));
                x
            }
        };
        self.command_from(d, &x_hat)
    }

    /// The command for step n, the newest state pushed (its input slot is overwritten by the
    /// next push): u_n = clip(u_eq − K x̂_n). Returns the torque and which joints are clipped.
    #[inline(always)]
    pub fn command(&self, d: &StanceDesign) -> (Vec4, [bool; 4], Vec12) {
        let x_hat = if d.predictive { self.predict(d) } else { self.delayed(d) };
        self.command_from(d, &x_hat)
    }

    /// u = clip(u_eq − K x̂) and the tone for the predicted state x̂.
    #[inline(always)]
    pub fn command_from(&self, d: &StanceDesign, x_hat: &Vec8) -> (Vec4, [bool; 4], Vec12) {
        let dq = Vec4::new(x_hat[0], x_hat[1], x_hat[2], x_hat[3]);
        let tone = (d.tone + d.tone_gain * dq).map(|a| a.clamp(0.0, 1.0));
        let raw = d.u_eq - d.gain * x_hat;
        let mut torque = Vec4::zeros();
        let mut clipped = [false; 4];
        for k in 0..4 {
            torque[k] = raw[k].clamp(d.torque_min_nm, d.torque_max_nm);
            clipped[k] = torque[k] != raw[k];
        }
        (torque, clipped, tone)
    }

    /// The measured state L steps back, x_{n−L} (x_0 while fewer than L steps exist).
    pub fn delayed(&self, d: &StanceDesign) -> Vec8 {
        let n = self.len - 1;
        self.states[(n - d.lag_steps.min(n)) % self.states.len()]
    }

    /// x̂_n = Φ^l x_{n−l} + Σ_{j=1..l} Φ^{j−1} Γ w_{n−j}, l = min(L, n): the state now,
    /// predicted from the delayed measurement and the efference copy (exact for the linear model).
    ///
    /// Inlined into the run's loop (`sim::simulate`), so that it is built for AVX2 with it.
    #[inline(always)]
    pub fn predict(&self, d: &StanceDesign) -> Vec8 {
        let cap = self.states.len();
        let n = self.len - 1;
        let l = d.lag_steps.min(n);
        // Φ^l: the stored Φ^L, or (in the first L steps of a run) Φ^n by products.
        let phi_l = if l == d.lag_steps { d.phi_lag } else { (0..l).fold(Mat8::identity(), |p, _| p * d.phi) };
        let mut x = phi_l * self.states[(n - l) % cap];
        // The sum in the order of j = 1..l; w_{n−j} walks the ring buffer back from slot
        // (n − 1) mod cap: first the slots below n mod cap, then from the top after the wrap
        // (two plain runs instead of a division per term).
        let responses = &d.input_response[..l];
        let (below, above) = self.inputs.split_at(n % cap);
        let first = l.min(below.len());
        for (response, w) in responses[..first].iter().zip(below.iter().rev()) {
            x += response * w;
        }
        for (response, w) in responses[first..].iter().zip(above.iter().rev()) {
            x += response * w;
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `window_rk4_step` is `integrator::rk4_step` written out: the same bits, from a state in a
    /// rise (joints away from the set-point, moving) with activations and a postural torque on.
    #[test]
    fn window_rk4_step_is_the_integrators_rk4_bit_for_bit() {
        let m = Model::default();
        let (chain, muscles) = (Chain::new(&m), MuscleSet::new(&m));
        let act = Vec12::from_fn(|i, _| 0.05 + 0.07 * i as f64);
        let tau = Vec4::new(12.0, -30.0, 8.0, -5.0);
        let x = Vec8::from_column_slice(&[0.1, 0.9, 1.2, 0.3, 0.4, -2.0, -1.5, 0.6]);
        for h in [1e-3, 5e-3] {
            let written_out = window_rk4_step(&m, &chain, &muscles, &act, &tau, &x, h).unwrap();
            let general =
                crate::integrator::rk4_step(0.0, &x, h, |_, _, xs: &Vec8| plant_xdot(&m, &chain, &muscles, &act, &tau, xs)).unwrap();
            assert!(written_out != x, "the step moved the state");
            for i in 0..8 {
                assert_eq!(written_out[i].to_bits(), general[i].to_bits(), "component {i} at h = {h} s");
            }
        }
    }
}
