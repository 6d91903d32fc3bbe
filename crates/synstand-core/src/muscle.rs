//! Hill-type muscles, the paper's eqs. (3)–(8); lengths and velocities from constant moment
//! arms (docs/model.md §3): l_i = l_ref,i − Σ_k r_ik (θ_k − θ_ref,k), v_i = −Σ_k r_ik θ̇_k.

use crate::fastexp;
use crate::model::{Model, MuscleLaw, PassiveLaw, VelocityReference, N_MUSCLES};
use crate::skeletal::Vec4;
use nalgebra::{SMatrix, SVector};

pub type Vec12 = SVector<f64, N_MUSCLES>;
/// Moment-arm matrix, rows = joints, columns = muscles (so τ = R F, eq. (3)).
pub type Mat4x12 = SMatrix<f64, 4, N_MUSCLES>;

/// Force–length factor f_l, eq. (6), with width w (docs/model.md: w = 1 as printed).
#[inline(always)]
pub fn force_length(l_norm: f64, width: f64) -> f64 {
    let x = (l_norm - 1.0) / width;
    fastexp::exp(-x * x)
}

/// Force–velocity factor f_v = 1 + tanh(ṽ), eq. (7); ṽ > 0 lengthening.
/// Written as 1 + tanh(ṽ) = 2 / (1 + e^{−2ṽ}): one exponential, no cancellation.
#[inline(always)]
pub fn force_velocity(v_norm: f64) -> f64 {
    2.0 / (1.0 + fastexp::exp(-2.0 * v_norm))
}

/// 1/e^5, the normaliser of eq. (8) (a product, not a division, in the vector loop).
const INV_E5: f64 = 6.737_946_999_085_467e-3;

/// Passive elastic force over F_max, eq. (8). Branch-free (selects), so the muscle loop
/// vectorises.
#[inline(always)]
pub fn passive_elastic(l_norm: f64, law: PassiveLaw) -> f64 {
    let stretch = if l_norm < 1.0 { 1.0 } else { l_norm };
    let stretch = if stretch > 1.5 { 1.5 } else { stretch };
    let e = fastexp::exp(10.0 * (stretch - 1.0));
    match law {
        // (e^{10(l̃−1)} − 1)/e^5 for l̃ > 1 (0 at l̃ ≤ 1: e^0 − 1 = 0 exactly), held above 1.5.
        PassiveLaw::Continuous => (e - 1.0) * INV_E5,
        // The scan's form: 0 below 1, e^{10(l̃−1)}/e^5 on [1, 1.5], 1 above.
        PassiveLaw::PaperScan => {
            if l_norm < 1.0 {
                0.0
            } else if l_norm > 1.5 {
                1.0
            } else {
                e * INV_E5
            }
        }
    }
}

/// Per-muscle constants derived once from the model.
#[derive(Debug, Clone)]
pub struct MuscleSet {
    pub r: Mat4x12,
    pub f_max_n: Vec12,
    pub l_ref_m: Vec12,
    pub q_ref_rad: Vec4,
    pub law: MuscleLaw,
    /// The muscle–joint coupling, only its non-zero moment arms (17 of 48 in the default).
    sparse: Sparse,
}

/// The non-zero moment arms r_ik, listed by muscle (for l̃_i, ṽ_i) and by joint (for τ = R F).
///
/// Bitwise the dense sums: each list keeps the dense order of its terms (joints ascending for
/// a muscle, muscles ascending for a joint, as nalgebra's column-by-column R F), and a dropped
/// term is 0·y, which adds exactly nothing when y is finite (x + ±0 = x for x ≠ 0). The sums
/// start at −0, the exact additive identity (−0 + x = x for every x, zeros included).
#[derive(Debug, Clone, Default)]
struct Sparse {
    /// Per muscle: how many non-zero arms, their joints, r_ik / l_ref,i (so l̃_i = 1 − Σ_k
    /// len_coef (θ_k − θ_ref,k)) and −r_ik / (velocity_scale · l_v,i) (so ṽ_i = Σ_k vel_coef θ̇_k).
    n_of_muscle: [usize; N_MUSCLES],
    joint_of: [[usize; 4]; N_MUSCLES],
    len_coef: [[f64; 4]; N_MUSCLES],
    vel_coef: [[f64; 4]; N_MUSCLES],
    /// Per joint: how many muscles span it, which, and their moment arms.
    n_of_joint: [usize; 4],
    muscle_of: [[usize; N_MUSCLES]; 4],
    arm_m: [[f64; N_MUSCLES]; 4],
}

impl Sparse {
    fn new(r: &Mat4x12, len_coef: &[[f64; N_MUSCLES]; 4], vel_coef: &[[f64; N_MUSCLES]; 4]) -> Sparse {
        let mut s = Sparse::default();
        for i in 0..N_MUSCLES {
            for k in 0..4 {
                if r[(k, i)] != 0.0 {
                    let n = s.n_of_muscle[i];
                    (s.joint_of[i][n], s.len_coef[i][n], s.vel_coef[i][n]) = (k, len_coef[k][i], vel_coef[k][i]);
                    s.n_of_muscle[i] += 1;
                    let n = s.n_of_joint[k];
                    (s.muscle_of[k][n], s.arm_m[k][n]) = (i, r[(k, i)]);
                    s.n_of_joint[k] += 1;
                }
            }
        }
        s
    }
}

/// l̃_i and ṽ_i of muscle i from θ − θ_ref and θ̇ (the one definition: kernel and
/// `length_velocity`): l̃_i = 1 − Σ_k (r_ik / l_ref,i)(θ_k − θ_ref,k), ṽ_i = Σ_k vel_coef θ̇_k
/// over the muscle's non-zero arms.
#[inline(always)]
fn length_velocity_of(ms: &MuscleSet, i: usize, dq: &[f64; 4], qd: &[f64; 4]) -> (f64, f64) {
    let s = &ms.sparse;
    let (mut l, mut v) = (-0.0, -0.0);
    for n in 0..s.n_of_muscle[i] {
        let k = s.joint_of[i][n];
        l += s.len_coef[i][n] * dq[k];
        v += s.vel_coef[i][n] * qd[k];
    }
    (1.0 - l, v)
}

/// The muscle law over all muscles as plain arrays: a_i = F_max f_l f_v, p_i = F_max F_PE.
/// The lengths and velocities first (a short scalar pass over the non-zero arms), then the
/// law, branch-free per muscle, so that loop vectorises (with AVX2 inside the dispatched
/// derivative of `forward`, which inlines it).
#[inline(always)]
fn affine_kernel(ms: &MuscleSet, dq: &[f64; 4], qd: &[f64; 4]) -> ([f64; N_MUSCLES], [f64; N_MUSCLES]) {
    let (mut a, mut p) = ([0.0; N_MUSCLES], [0.0; N_MUSCLES]);
    let (mut ls, mut vs) = ([0.0; N_MUSCLES], [0.0; N_MUSCLES]);
    for i in 0..N_MUSCLES {
        (ls[i], vs[i]) = length_velocity_of(ms, i, dq, qd);
    }
    let (w, law) = (ms.law.length_width, ms.law.passive_law);
    for i in 0..N_MUSCLES {
        let (l, v) = (ls[i], vs[i]);
        let f_max = ms.f_max_n[i];
        a[i] = f_max * force_length(l, w) * force_velocity(v);
        p[i] = f_max * passive_elastic(l, law);
    }
    (a, p)
}

impl MuscleSet {
    pub fn new(m: &Model) -> MuscleSet {
        let mut r = Mat4x12::zeros();
        let mut f_max = Vec12::zeros();
        let mut l_ref = Vec12::zeros();
        let mut len_coef = [[0.0; N_MUSCLES]; 4];
        let mut vel_coef = [[0.0; N_MUSCLES]; 4];
        let vs = m.muscle_law.velocity_scale;
        for (i, mu) in m.muscles.iter().enumerate() {
            let arms = mu.moment_arm_m.arr();
            f_max[i] = mu.f_max_n * m.muscle_law.strength_scale;
            l_ref[i] = mu.l_ref_m();
            for k in 0..4 {
                r[(k, i)] = arms[k];
                len_coef[k][i] = arms[k] / l_ref[i];
                // eq. (7)'s normalising length: the whole unit or the fibres (MuscleLaw).
                let l_v = match m.muscle_law.velocity_reference {
                    VelocityReference::Unit => l_ref[i],
                    VelocityReference::Fibre => mu.l_opt_m,
                };
                vel_coef[k][i] = -arms[k] / (vs * l_v);
            }
        }
        MuscleSet {
            sparse: Sparse::new(&r, &len_coef, &vel_coef),
            r,
            f_max_n: f_max,
            l_ref_m: l_ref,
            q_ref_rad: Vec4::from(m.muscle_law.reference_posture_rad.arr()),
            law: m.muscle_law,
        }
    }

    /// (θ − θ_ref, θ̇) as the kernels' plain arrays.
    #[inline(always)]
    fn kernel_inputs(&self, q: &Vec4, qd: &Vec4) -> ([f64; 4], [f64; 4]) {
        let dq = q - self.q_ref_rad;
        ([dq[0], dq[1], dq[2], dq[3]], [qd[0], qd[1], qd[2], qd[3]])
    }

    /// Normalised lengths l̃ and velocities ṽ = v / (velocity_scale · l_ref), computed as in
    /// the force kernel.
    pub fn length_velocity(&self, q: &Vec4, qd: &Vec4) -> (Vec12, Vec12) {
        let (dq, qd) = self.kernel_inputs(q, qd);
        let lv: [(f64, f64); N_MUSCLES] = std::array::from_fn(|i| length_velocity_of(self, i, &dq, &qd));
        (Vec12::from_fn(|i, _| lv[i].0), Vec12::from_fn(|i, _| lv[i].1))
    }

    /// The muscle forces are affine in the activation: F = a ∘ m + p, with
    /// a_i = F_max f_l f_v (eq. 5) and p_i = F_PE (eq. 8). Returns (a, p).
    #[inline(always)]
    pub fn force_affine(&self, q: &Vec4, qd: &Vec4) -> (Vec12, Vec12) {
        let (dq, qd) = self.kernel_inputs(q, qd);
        let (a, p) = affine_kernel(self, &dq, &qd);
        (Vec12::from(a), Vec12::from(p))
    }

    /// Muscle forces F_i, eq. (4), for activations m ∈ [0, 1].
    #[inline(always)]
    pub fn forces(&self, q: &Vec4, qd: &Vec4, act: &Vec12) -> Vec12 {
        let (a, p) = self.force_affine(q, qd);
        a.component_mul(act) + p
    }

    /// Joint torques τ = R F, eq. (3), over the non-zero moment arms (bitwise `self.r * forces`
    /// for finite forces: see `Sparse`).
    #[inline(always)]
    pub fn torques(&self, forces: &Vec12) -> Vec4 {
        let s = &self.sparse;
        Vec4::from_fn(|k, _| {
            let mut tau = -0.0;
            for n in 0..s.n_of_joint[k] {
                tau += s.arm_m[k][n] * forces[s.muscle_of[k][n]];
            }
            tau
        })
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
