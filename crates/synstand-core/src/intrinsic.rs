//! Short-range stiffness (SRS) of active muscle: the default delay-free element (issue 7).
//!
//! Stretching an active muscle first meets the stiffness of its attached cross-bridges, before
//! any reflex: k_i = γ F_i / l_opt,i with γ ≈ 23.4 (Cui, Perreault, Maas & Sandercock 2008,
//! J Neurophysiol 99:1737), F_i the muscle's active force. The stiffness holds only over a small
//! stretch, the elastic limit ε·l_opt (≈ 1 % of l_opt and below: Rack & Westbury 1974; Campbell
//! & Moss 2002, Biophys J 82:929); beyond it the bonds break and the force yields, and the element
//! resets to the new length (the history-dependent SRS of De Groote, Allen & Ting 2017, J Biomech
//! 55:71). So it stiffens small, fast deviations about the muscle's current length and lets a
//! large voluntary movement through with at most the yield force γ ε F_i.
//!
//! Per muscle i, with s_i the stretch of the element (state, m) and v_i = −Σ_k r_ik θ̇_k the
//! lengthening velocity of the muscle (docs/model.md §3):
//!   F_srs,i = γ a_i F_max,i · clamp(s_i, −ε l_opt,i, ε l_opt,i) / l_opt,i
//!   ṡ_i     = v_i − (s_i − clamp(s_i, ±ε l_opt,i)) / τ_y
//! i.e. the element follows the muscle's length inside the limit and relaxes to the limit with
//! time constant τ_y (a few ms: the yield) beyond it. τ_srs = R F_srs (eq. 3's moment arms).
//! Its force is linear in the activation a_i and zero at zero activation. It is counted as
//! feedback (not synergy) in every torque share.

use crate::model::{Model, N_MUSCLES};
use crate::muscle::{Mat4x12, Vec12};
use crate::skeletal::Vec4;
use serde::{Deserialize, Serialize};

/// Parameters of the element (`[intrinsic]` in the model file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsic {
    pub enabled: bool,
    /// γ: stiffness per unit active force and per l_opt (Cui et al. 2008: 23.4).
    pub stiffness_per_force_over_l_opt: f64,
    /// ε: elastic limit as a fraction of l_opt.
    pub elastic_limit_per_l_opt: f64,
    /// τ_y: how fast the element resets beyond the elastic limit (s).
    pub yield_time_constant_s: f64,
}

impl Default for Intrinsic {
    /// Off (a model file without an `[intrinsic]` table has no such element).
    fn default() -> Self {
        Intrinsic { enabled: false, stiffness_per_force_over_l_opt: 23.4, elastic_limit_per_l_opt: 0.01, yield_time_constant_s: 0.005 }
    }
}

/// Per-muscle constants of the element, derived once from the model.
#[derive(Debug, Clone)]
pub struct SrsSet {
    pub enabled: bool,
    /// γ F_max,i / l_opt,i: stiffness at full activation (N/m).
    pub stiffness_npm: Vec12,
    /// ε l_opt,i: the elastic limit (m).
    pub limit_m: Vec12,
    pub inv_yield_time_constant: f64,
    /// Moment arms (rows = joints): the muscles' own.
    pub r: Mat4x12,
}

/// What the element gives at one evaluation.
#[derive(Debug, Clone, Copy, Default)]
pub struct SrsOut {
    pub torque: Vec4,
    /// ṡ, the rate of the element's stretch states.
    pub stretch_rate: Vec12,
}

impl SrsSet {
    pub fn new(m: &Model, r: &Mat4x12) -> SrsSet {
        let p = &m.intrinsic;
        let strength = m.muscle_law.strength_scale;
        SrsSet {
            enabled: p.enabled,
            stiffness_npm: Vec12::from_fn(|i, _| p.stiffness_per_force_over_l_opt * m.muscles[i].f_max_n * strength / m.muscles[i].l_opt_m),
            limit_m: Vec12::from_fn(|i, _| p.elastic_limit_per_l_opt * m.muscles[i].l_opt_m),
            inv_yield_time_constant: 1.0 / p.yield_time_constant_s,
            r: *r,
        }
    }

    /// F_srs for activations `act` and stretches `stretch` (N, tension positive).
    #[inline(always)]
    pub fn forces(&self, act: &Vec12, stretch: &Vec12) -> Vec12 {
        Vec12::from_fn(|i, _| self.stiffness_npm[i] * act[i] * stretch[i].clamp(-self.limit_m[i], self.limit_m[i]))
    }

    /// τ_srs and ṡ at joint velocities `qd`.
    #[inline(always)]
    pub fn evaluate(&self, act: &Vec12, stretch: &Vec12, qd: &Vec4) -> SrsOut {
        if !self.enabled {
            return SrsOut::default();
        }
        let torque = self.r * self.forces(act, stretch);
        // v_i = −Σ_k r_ik θ̇_k: lengthening positive.
        let v = -(self.r.transpose() * qd);
        let stretch_rate = Vec12::from_fn(|i, _| {
            let s = stretch[i];
            let over = s - s.clamp(-self.limit_m[i], self.limit_m[i]);
            v[i] - over * self.inv_yield_time_constant
        });
        SrsOut { torque, stretch_rate }
    }

    /// Joint stiffness matrix −∂τ_srs/∂θ inside the elastic range: R diag(k_i a_i) Rᵀ.
    pub fn joint_stiffness(&self, act: &Vec12) -> nalgebra::Matrix4<f64> {
        let mut rk = self.r;
        for i in 0..N_MUSCLES {
            for k in 0..4 {
                rk[(k, i)] *= self.stiffness_npm[i] * act[i];
            }
        }
        rk * self.r.transpose()
    }
}
