//! Delayed PID postural control, the paper's eqs. (13)–(14):
//!   T_p = clip(K_P Δq + K_I ∫Δq dt + K_D Δq̇, τ_min, τ_max),  Δx(t) = x̂(t − λ) − x(t − λ).
//! The delayed errors come from the stored history of accepted steps, linearly interpolated
//! at t − λ (exact at the RK4 stage times when λ is a multiple of the step); before the
//! start the initial error is held. Optional first-order low-pass on the delayed velocity
//! error (a state), and conditional-integration anti-windup.
//!
//! Gains: per joint (diagonal K_P, K_D from the model), or coupled through the chain's inertia
//! (`postural.inertia_gains`, [`CoupledGains`]).

use crate::model::Postural;
use crate::skeletal::{Chain, Mat4, Vec4};

/// Error samples x̂ − x at the accepted steps t0 + n·dt, in a ring buffer: only the most
/// recent `capacity` samples (rounded up to a power of two) are kept, which is all the
/// controller reads when capacity ≥ λ/dt + 2. A small buffer instead of the whole history
/// keeps a simulation's memory in cache and off the allocator's mmap path (which serialised
/// parallel sweeps on page faults).
#[derive(Debug, Clone, Default)]
pub struct DelayLine {
    pub t0_s: f64,
    pub dt_s: f64,
    /// Samples pushed so far (sample n is at t0 + n·dt).
    len: usize,
    mask: usize,
    q_err: Vec<Vec4>,
    qd_err: Vec<Vec4>,
}

impl DelayLine {
    pub fn new(t0_s: f64, dt_s: f64, capacity: usize) -> Self {
        let cap = capacity.max(2).next_power_of_two();
        DelayLine { t0_s, dt_s, len: 0, mask: cap - 1, q_err: vec![Vec4::zeros(); cap], qd_err: vec![Vec4::zeros(); cap] }
    }

    /// The buffer sized for a delay of `delay_s` at step `dt_s`.
    pub fn for_delay(t0_s: f64, dt_s: f64, delay_s: f64) -> Self {
        let lag_steps = if delay_s > 0.0 { (delay_s / dt_s).ceil() as usize } else { 0 };
        DelayLine::new(t0_s, dt_s, lag_steps + 3)
    }

    pub fn push(&mut self, q_err: Vec4, qd_err: Vec4) {
        let slot = self.len & self.mask;
        self.q_err[slot] = q_err;
        self.qd_err[slot] = qd_err;
        self.len += 1;
    }

    /// Samples pushed so far.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// (Δq, Δq̇) at time t (linear between samples; held before the first and after the last;
    /// before the oldest kept sample, that one is held). Panics if nothing was pushed.
    #[inline(always)]
    pub fn at(&self, t: f64) -> (Vec4, Vec4) {
        let n = self.len;
        assert!(n > 0, "DelayLine::at before the first push");
        let get = |i: usize| (self.q_err[i & self.mask], self.qd_err[i & self.mask]);
        let x = ((t - self.t0_s) / self.dt_s).max(0.0);
        let i = x as usize; // x ≥ 0: truncation is floor (and no libm call)
        if i + 1 >= n {
            return get(n - 1);
        }
        let oldest = n.saturating_sub(self.mask + 1);
        if i < oldest {
            return get(oldest);
        }
        let f = x - i as f64;
        // Snap to the sample when the stage time lands on it up to rounding.
        if f < 1e-9 {
            return get(i);
        }
        let ((q0, qd0), (q1, qd1)) = (get(i), get(i + 1));
        (q0 * (1.0 - f) + q1 * f, qd0 * (1.0 - f) + qd1 * f)
    }
}

/// Output of the controller at one evaluation.
#[derive(Debug, Clone, Copy, Default)]
pub struct PosturalOut {
    pub torque: Vec4,
    /// d/dt of the integral state (0 where anti-windup holds it).
    pub integral_rate: Vec4,
    /// d/dt of the filtered velocity error state.
    pub filter_rate: Vec4,
    pub clipped: [bool; 4],
}

/// The coupled PD gains K_P = I(θ_d) ω_c² cos φ, K_D = I(θ_d) ω_c sin φ (I of eq. 1 at the
/// design posture θ_d; both × `coupled_gain_scale`, 1 in the design). On the gravity-free chain
/// I θ̈ = K_P Δq + K_D Δq̇ gives θ̈ = ω_c² cos φ Δq + ω_c sin φ Δq̇ in every mode: each mode's loop
/// crosses over at ω_c with the PD's phase lead φ, and with the delay λ keeps the margin
/// φ − ω_c λ (the per-joint design's, docs/model.md §4, for one joint on 1/(I⁻¹)_jj, which
/// leaves a joint between light segments, the hip and the lumbar, almost no gain). Standard
/// modal (computed-torque) PD design: Craig, *Introduction to Robotics*, §10.5 (the model-based
/// partitioning, here with a constant I).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoupledGains {
    pub kp: Mat4,
    pub kd: Mat4,
}

impl CoupledGains {
    /// The gains of `p` on `chain`, or None when `postural.inertia_gains` is off.
    pub fn new(p: &Postural, chain: &Chain) -> Option<CoupledGains> {
        if !p.inertia_gains {
            return None;
        }
        let q = Vec4::from(p.design_posture_rad.arr());
        let inertia = chain.mass_matrix(&chain.kinematics(&q, &Vec4::zeros()));
        let (s, wc, lead) = (p.coupled_gain_scale, p.crossover_radps, p.lead_deg.to_radians());
        Some(CoupledGains { kp: inertia * (s * wc * wc * lead.cos()), kd: inertia * (s * wc * lead.sin()) })
    }
}

/// T_p from the delayed errors (dq, dqd), the integral state and the filter state, with the
/// per-joint gains of `p`.
#[inline(always)]
pub fn postural_torque(p: &Postural, dq: &Vec4, dqd: &Vec4, integral: &Vec4, filtered: &Vec4) -> PosturalOut {
    postural_torque_with(p, None, dq, dqd, integral, filtered)
}

/// T_p as [`postural_torque`], with the coupled gains when `coupled` is given.
#[inline(always)]
pub fn postural_torque_with(
    p: &Postural,
    coupled: Option<&CoupledGains>,
    dq: &Vec4,
    dqd: &Vec4,
    integral: &Vec4,
    filtered: &Vec4,
) -> PosturalOut {
    let mut out = PosturalOut::default();
    if !p.enabled {
        return out;
    }
    let (kp, ki, kd) = (p.kp_nm_per_rad.arr(), p.ki_nm_per_rad_s.arr(), p.kd_nms_per_rad.arr());
    let (lo, hi) = (p.torque_min_nm, p.torque_max_nm);
    // f64::clamp's own check, once (the loop below clamps as it does, by selects: it vectorises).
    assert!(lo <= hi, "min > max, or either was NaN. min = {lo:?}, max = {hi:?}");
    let wc = 2.0 * std::f64::consts::PI * p.derivative_filter_hz;
    let filter = p.derivative_filter_hz > 0.0;
    if filter {
        out.filter_rate = (dqd - filtered) * wc;
    }
    let vel_err = if filter { filtered } else { dqd };
    // The coupled PD part, K_P Δq + K_D Δq̇ (per joint below when None).
    let coupled_pd = coupled.map(|g| g.kp * dq + g.kd * vel_err);
    for k in 0..4 {
        let raw = match &coupled_pd {
            Some(v) => v[k] + ki[k] * integral[k],
            None => kp[k] * dq[k] + ki[k] * integral[k] + kd[k] * vel_err[k],
        };
        let tau = if raw < lo { lo } else { raw };
        let tau = if tau > hi { hi } else { tau };
        out.torque[k] = tau;
        out.clipped[k] = raw != tau;
        let winding = (raw > hi) & (dq[k] > 0.0) | (raw < lo) & (dq[k] < 0.0);
        out.integral_rate[k] = if p.anti_windup & winding { 0.0 } else { dq[k] };
    }
    out
}
