//! Hill-type muscles, PAPER.md eqs. (3)–(8); lengths and velocities from constant moment
//! arms (MODEL.md "Muscles"): l_i = l_ref,i − Σ_k r_ik (θ_k − θ_ref,k), v_i = −Σ_k r_ik θ̇_k.

use crate::model::{Model, MuscleLaw, PassiveLaw, N_MUSCLES};
use crate::skeletal::Vec4;
use nalgebra::{SMatrix, SVector};

pub type Vec12 = SVector<f64, N_MUSCLES>;
/// Moment-arm matrix, rows = joints, columns = muscles (so τ = R F, eq. (3)).
pub type Mat4x12 = SMatrix<f64, 4, N_MUSCLES>;

/// Per-muscle constants derived once from the model.
#[derive(Debug, Clone)]
pub struct MuscleSet {
    pub r: Mat4x12,
    pub f_max_n: Vec12,
    pub l_ref_m: Vec12,
    pub q_ref_rad: Vec4,
    pub law: MuscleLaw,
}

/// Force–length factor f_l, eq. (6), with width w (MODEL.md: w = 1 as printed).
#[inline]
pub fn force_length(l_norm: f64, width: f64) -> f64 {
    let x = (l_norm - 1.0) / width;
    (-x * x).exp()
}

/// Force–velocity factor f_v = 1 + tanh(ṽ), eq. (7); ṽ > 0 lengthening.
#[inline]
pub fn force_velocity(v_norm: f64) -> f64 {
    1.0 + v_norm.tanh()
}

/// Passive elastic force over F_max, eq. (8).
/// e^5, the normaliser of eq. (8).
const E5: f64 = 148.413_159_102_576_6;

#[inline]
pub fn passive_elastic(l_norm: f64, law: PassiveLaw) -> f64 {
    let e5 = E5;
    match law {
        PassiveLaw::Continuous => {
            if l_norm <= 1.0 {
                0.0
            } else {
                ((10.0 * (l_norm.min(1.5) - 1.0)).exp() - 1.0) / e5
            }
        }
        PassiveLaw::PaperScan => {
            if l_norm < 1.0 {
                0.0
            } else if l_norm <= 1.5 {
                (10.0 * (l_norm - 1.0)).exp() / e5
            } else {
                1.0
            }
        }
    }
}

impl MuscleSet {
    pub fn new(m: &Model) -> MuscleSet {
        let mut r = Mat4x12::zeros();
        let mut f_max = Vec12::zeros();
        let mut l_ref = Vec12::zeros();
        for (i, mu) in m.muscles.iter().enumerate() {
            let arms = mu.moment_arm_m.arr();
            for k in 0..4 {
                r[(k, i)] = arms[k];
            }
            f_max[i] = mu.f_max_n * m.muscle_law.strength_scale;
            l_ref[i] = mu.l_ref_m();
        }
        MuscleSet { r, f_max_n: f_max, l_ref_m: l_ref, q_ref_rad: Vec4::from(m.muscle_law.reference_posture_rad.arr()), law: m.muscle_law }
    }

    /// Normalised lengths l̃ and velocities ṽ = v / (velocity_scale · l_ref).
    pub fn length_velocity(&self, q: &Vec4, qd: &Vec4) -> (Vec12, Vec12) {
        let dq = q - self.q_ref_rad;
        let dl = self.r.tr_mul(&dq); // Σ_k r_ik (θ_k − θ_ref,k)
        let v = -self.r.tr_mul(qd);
        let l_norm = Vec12::from_fn(|i, _| 1.0 - dl[i] / self.l_ref_m[i]);
        let v_norm = Vec12::from_fn(|i, _| v[i] / (self.law.velocity_scale * self.l_ref_m[i]));
        (l_norm, v_norm)
    }

    /// The muscle forces are affine in the activation: F = a ∘ m + p, with
    /// a_i = F_max f_l f_v (eq. 5) and p_i = F_PE (eq. 8). Returns (a, p).
    pub fn force_affine(&self, q: &Vec4, qd: &Vec4) -> (Vec12, Vec12) {
        let (l, v) = self.length_velocity(q, qd);
        let w = self.law.length_width;
        let a = Vec12::from_fn(|i, _| self.f_max_n[i] * force_length(l[i], w) * force_velocity(v[i]));
        let p = Vec12::from_fn(|i, _| self.f_max_n[i] * passive_elastic(l[i], self.law.passive_law));
        (a, p)
    }

    /// Muscle forces F_i, eq. (4), for activations m ∈ [0, 1].
    pub fn forces(&self, q: &Vec4, qd: &Vec4, act: &Vec12) -> Vec12 {
        let (a, p) = self.force_affine(q, qd);
        a.component_mul(act) + p
    }

    /// Joint torques τ = R F, eq. (3).
    pub fn torques(&self, forces: &Vec12) -> Vec4 {
        self.r * forces
    }

    /// τ_mus = B m + τ_PE with B = R diag(a): the linear map the activation optimisation
    /// (eq. 15) constrains.
    pub fn torque_map(&self, q: &Vec4, qd: &Vec4) -> (Mat4x12, Vec4) {
        let (a, p) = self.force_affine(q, qd);
        let mut b = self.r;
        for i in 0..N_MUSCLES {
            for k in 0..4 {
                b[(k, i)] *= a[i];
            }
        }
        (b, self.r * p)
    }
}
