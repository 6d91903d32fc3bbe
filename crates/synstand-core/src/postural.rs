//! Delayed PID postural control, PAPER.md eqs. (13)–(14):
//!   T_p = clip(K_P Δq + K_I ∫Δq dt + K_D Δq̇, τ_min, τ_max),  Δx(t) = x̂(t − λ) − x(t − λ).
//! The delayed errors come from the stored history of accepted steps, linearly interpolated
//! at t − λ (exact at the RK4 stage times when λ is a multiple of the step); before the
//! start the initial error is held. Optional first-order low-pass on the delayed velocity
//! error (a state), and conditional-integration anti-windup.

use crate::model::Postural;
use crate::skeletal::Vec4;

/// Error samples x̂ − x at the accepted steps t0 + n·dt.
#[derive(Debug, Clone, Default)]
pub struct DelayLine {
    pub t0_s: f64,
    pub dt_s: f64,
    pub q_err: Vec<Vec4>,
    pub qd_err: Vec<Vec4>,
}

impl DelayLine {
    pub fn new(t0_s: f64, dt_s: f64, capacity: usize) -> Self {
        DelayLine { t0_s, dt_s, q_err: Vec::with_capacity(capacity), qd_err: Vec::with_capacity(capacity) }
    }

    pub fn push(&mut self, q_err: Vec4, qd_err: Vec4) {
        self.q_err.push(q_err);
        self.qd_err.push(qd_err);
    }

    /// (Δq, Δq̇) at time t (linear between samples; held before the first and after the last).
    pub fn at(&self, t: f64) -> (Vec4, Vec4) {
        let n = self.q_err.len();
        let x = ((t - self.t0_s) / self.dt_s).max(0.0);
        let i = x as usize; // x ≥ 0: truncation is floor (and no libm call)
        if i + 1 >= n {
            return (self.q_err[n - 1], self.qd_err[n - 1]);
        }
        let f = x - i as f64;
        // Snap to the sample when the stage time lands on it up to rounding.
        if f < 1e-9 {
            return (self.q_err[i], self.qd_err[i]);
        }
        (self.q_err[i] * (1.0 - f) + self.q_err[i + 1] * f, self.qd_err[i] * (1.0 - f) + self.qd_err[i + 1] * f)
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

/// T_p from the delayed errors (dq, dqd), the integral state and the filter state.
#[inline(always)]
pub fn postural_torque(p: &Postural, dq: &Vec4, dqd: &Vec4, integral: &Vec4, filtered: &Vec4) -> PosturalOut {
    let mut out = PosturalOut::default();
    if !p.enabled {
        return out;
    }
    let (kp, ki, kd) = (p.kp_nm_per_rad.arr(), p.ki_nm_per_rad_s.arr(), p.kd_nms_per_rad.arr());
    let wc = 2.0 * std::f64::consts::PI * p.derivative_filter_hz;
    for k in 0..4 {
        let vel_err = if p.derivative_filter_hz > 0.0 {
            out.filter_rate[k] = wc * (dqd[k] - filtered[k]);
            filtered[k]
        } else {
            dqd[k]
        };
        let raw = kp[k] * dq[k] + ki[k] * integral[k] + kd[k] * vel_err;
        let tau = raw.clamp(p.torque_min_nm, p.torque_max_nm);
        out.torque[k] = tau;
        out.clipped[k] = raw != tau;
        let winding = (raw > p.torque_max_nm && dq[k] > 0.0) || (raw < p.torque_min_nm && dq[k] < 0.0);
        out.integral_rate[k] = if p.anti_windup && winding { 0.0 } else { dq[k] };
    }
    out
}
