//! Skeletal model, the paper's eq. (1): I(θ) θ̈ + h(θ, θ̇) + g(θ) = τ for the 4-segment planar
//! chain (shank, thigh, pelvis, HAT) on fixed feet; kinematics of joints and CoM.
//!
//! Derivation (Lagrange, absolute angles φ = A θ, docs/model.md conventions): segment a's CoM is
//! p_i = ankle + Σ_a ℓ_ia u(φ_a), u(φ) = (sin φ, cos φ), with ℓ_ia = L_a (a < i), d_i (a = i),
//! 0 (a > i). Then with G_ab = Σ_i m_i ℓ_ia ℓ_ib and s_a = Σ_i m_i ℓ_ia:
//!   M_φ,ab = G_ab cos(φ_a − φ_b) + δ_ab I_a,
//!   h_φ,a  = Σ_b G_ab sin(φ_a − φ_b) φ̇_b²,
//!   g_φ,a  = −g s_a sin φ_a,
//! and in relative angles (A constant, power τᵀθ̇ = Q_φᵀφ̇): I(θ) = Aᵀ M_φ A, h + g = Aᵀ(h_φ + g_φ).

use crate::fasttrig;
use crate::model::{Model, N_JOINTS};
use nalgebra::{Matrix2x4, Matrix4, Vector2, Vector4};

pub type Vec4 = Vector4<f64>;
pub type Mat4 = Matrix4<f64>;
pub type Vec2 = Vector2<f64>;

/// φ = A θ: φ_shank = θ1, φ_thigh = θ1 − θ2, φ_pelvis = φ_thigh + θ3, φ_HAT = φ_pelvis + θ4.
pub fn absolute_map() -> Mat4 {
    Mat4::new(
        1.0, 0.0, 0.0, 0.0, //
        1.0, -1.0, 0.0, 0.0, //
        1.0, -1.0, 1.0, 0.0, //
        1.0, -1.0, 1.0, 1.0,
    )
}

/// The signs of A's columns: column j of `absolute_map` is SIGMA[j] on rows j…3, 0 above.
const SIGMA: [f64; 4] = [1.0, -1.0, 1.0, 1.0];

/// Constants of the chain derived once from the segment table.
#[derive(Debug, Clone)]
pub struct Chain {
    pub a: Mat4,
    pub g_coupling: Mat4,
    pub s: Vec4,
    pub inertia: Vec4,
    pub length: Vec4,
    pub mass_total_kg: f64,
    pub gravity_mps2: f64,
    pub ankle: Vec2,
}

/// Positions, velocities and trigonometry of one state, shared by all stages.
#[derive(Debug, Clone, Copy, Default)]
pub struct Kinematics {
    pub phi: Vec4,
    pub phid: Vec4,
    pub sin: Vec4,
    pub cos: Vec4,
    pub hip: Vec2,
    pub hip_vel: Vec2,
    /// CoM of the four moving segments.
    pub com: Vec2,
    pub com_vel: Vec2,
}

impl Chain {
    pub fn new(m: &Model) -> Chain {
        let segs = m.segments.arr();
        let mut ell = [[0.0; N_JOINTS]; N_JOINTS]; // ell[i][a]
        for (i, seg_i) in segs.iter().enumerate() {
            for (a, seg_a) in segs.iter().enumerate() {
                ell[i][a] = if a < i {
                    seg_a.length_m
                } else if a == i {
                    seg_i.com_from_distal_m
                } else {
                    0.0
                };
            }
        }
        let mut g = Mat4::zeros();
        let mut s = Vec4::zeros();
        for a in 0..N_JOINTS {
            for i in 0..N_JOINTS {
                s[a] += segs[i].mass_kg * ell[i][a];
                for b in 0..N_JOINTS {
                    g[(a, b)] += segs[i].mass_kg * ell[i][a] * ell[i][b];
                }
            }
        }
        Chain {
            a: absolute_map(),
            g_coupling: g,
            s,
            inertia: Vec4::from_iterator(segs.iter().map(|x| x.inertia_kgm2)),
            length: Vec4::from_iterator(segs.iter().map(|x| x.length_m)),
            mass_total_kg: segs.iter().map(|x| x.mass_kg).sum(),
            gravity_mps2: m.body.gravity_mps2,
            ankle: Vec2::new(m.body.ankle_x_m, m.body.ankle_height_m),
        }
    }

    #[inline(always)]
    pub fn kinematics(&self, q: &Vec4, qd: &Vec4) -> Kinematics {
        let phi = self.a * q;
        let phid = self.a * qd;
        let (sin, cos) = fasttrig::sin_cos4([phi[0], phi[1], phi[2], phi[3]]);
        let (sin, cos) = (Vec4::from(sin), Vec4::from(cos));
        let l = &self.length;
        let hip = self.ankle + Vec2::new(l[0] * sin[0] + l[1] * sin[1], l[0] * cos[0] + l[1] * cos[1]);
        let hip_vel = Vec2::new(l[0] * cos[0] * phid[0] + l[1] * cos[1] * phid[1], -l[0] * sin[0] * phid[0] - l[1] * sin[1] * phid[1]);
        let mt = self.mass_total_kg;
        let com = self.ankle + Vec2::new(self.s.dot(&sin), self.s.dot(&cos)) / mt;
        let com_vel = Vec2::new(
            (0..4).map(|a| self.s[a] * cos[a] * phid[a]).sum::<f64>(),
            -(0..4).map(|a| self.s[a] * sin[a] * phid[a]).sum::<f64>(),
        ) / mt;
        Kinematics { phi, phid, sin, cos, hip, hip_vel, com, com_vel }
    }

    /// I(θ) of eq. (1).
    #[inline(always)]
    pub fn mass_matrix(&self, k: &Kinematics) -> Mat4 {
        self.mass_from(k)
    }

    /// h(θ, θ̇) + g(θ) of eq. (1), so that I θ̈ + bias = τ.
    #[inline(always)]
    pub fn bias_forces(&self, k: &Kinematics) -> Vec4 {
        self.bias_from(k)
    }

    /// (I(θ), h + g) of eq. (1).
    #[inline(always)]
    pub fn mass_and_bias(&self, k: &Kinematics) -> (Mat4, Vec4) {
        (self.mass_from(k), self.bias_from(k))
    }

    #[inline(always)]
    fn mass_from(&self, k: &Kinematics) -> Mat4 {
        // M_φ,ab = G_ab cos(φa − φb) + δ_ab I_a, with cos(φa − φb) = cos φa cos φb + sin φa sin φb
        // (1 on the diagonal), by columns b over the four lanes a (col[b][a] = M_φ,ab).
        let mut col = [[0.0; 4]; 4];
        for (b, col_b) in col.iter_mut().enumerate() {
            for (a, m_ab) in col_b.iter_mut().enumerate() {
                let cd = if a == b { 1.0 } else { k.cos[a] * k.cos[b] + k.sin[a] * k.sin[b] };
                *m_ab = self.g_coupling[(a, b)] * cd;
            }
            col_b[b] += self.inertia[b];
        }
        // Aᵀ M_φ A without the products: column j of A is σ_j on rows b ≥ j (σ = +1, −1, +1, +1,
        // see `absolute_map`), so (Aᵀ M_φ A)_ij = σ_i σ_j Σ_{a≥i} Σ_{b≥j} M_φ,ab: suffix sums over
        // b (all lanes a at once), then over a; the upper triangle mirrored, so the result is
        // exactly symmetric.
        let mut rows = [[0.0; 4]; 4]; // rows[j][a] = Σ_{b≥j} M_φ,ab
        let mut acc = [0.0; 4];
        for j in (0..4).rev() {
            for a in 0..4 {
                acc[a] += col[j][a];
            }
            rows[j] = acc;
        }
        let mut m = Mat4::zeros();
        for j in 0..4 {
            let mut acc = 0.0;
            for i in (0..4).rev() {
                acc += rows[j][i];
                if i <= j {
                    let v = SIGMA[i] * SIGMA[j] * acc;
                    m[(i, j)] = v;
                    m[(j, i)] = v;
                }
            }
        }
        m
    }

    #[inline(always)]
    fn bias_from(&self, k: &Kinematics) -> Vec4 {
        // h_φ,a = Σ_c G_ac sin(φa − φc) φ̇_c², g_φ,a = −g s_a sin φa; by c over the four lanes a,
        // with sin(φa − φc) = sin φa cos φc − cos φa sin φc (an exact 0 for c = a; for c < a it
        // may differ from −sin(φc − φa) in the sign of an exact 0 only, which the sum, started at
        // +0, never keeps).
        let w2 = [k.phid[0] * k.phid[0], k.phid[1] * k.phid[1], k.phid[2] * k.phid[2], k.phid[3] * k.phid[3]];
        let mut h = [0.0; 4];
        // Indices as in the formula (c the column, a the lane).
        #[allow(clippy::needless_range_loop)]
        for c in 0..4 {
            for a in 0..4 {
                let sd = k.sin[a] * k.cos[c] - k.cos[a] * k.sin[c];
                h[a] += self.g_coupling[(a, c)] * sd * w2[c];
            }
        }
        let mut b = [0.0; 4];
        for a in 0..4 {
            b[a] = h[a] - self.gravity_mps2 * self.s[a] * k.sin[a];
        }
        // Aᵀ b = σ_i Σ_{a≥i} b_a (suffix sums, as in `mass_from`).
        let mut out = Vec4::zeros();
        let mut acc = 0.0;
        for i in (0..4).rev() {
            acc += b[i];
            out[i] = SIGMA[i] * acc;
        }
        out
    }

    /// Generalised joint torques of a force F applied at the hip joint: Jᵀ F.
    pub fn hip_force_torques(&self, k: &Kinematics, f: Vec2) -> Vec4 {
        let mut q_phi = Vec4::zeros();
        for a in 0..2 {
            // ∂hip/∂φ_a = L_a (cos φa, −sin φa)
            q_phi[a] = self.length[a] * (k.cos[a] * f.x - k.sin[a] * f.y);
        }
        self.a.transpose() * q_phi
    }

    /// Σ m_i p̈_i: the total force on the chain (for the floor reaction at the ankle).
    #[inline(always)]
    pub fn momentum_rate(&self, k: &Kinematics, qdd: &Vec4) -> Vec2 {
        let phidd = self.a * qdd;
        let mut f = Vec2::zeros();
        for a in 0..4 {
            let w2 = k.phid[a] * k.phid[a];
            f.x += self.s[a] * (k.cos[a] * phidd[a] - k.sin[a] * w2);
            f.y += self.s[a] * (-k.sin[a] * phidd[a] - k.cos[a] * w2);
        }
        f
    }

    /// The part of `momentum_rate` linear in θ̈ (the rate for θ̈ = `qdd` at zero velocity):
    /// how the floor's reaction changes with the accelerations (foot.rs).
    pub fn momentum_rate_linear(&self, k: &Kinematics, qdd: &Vec4) -> Vec2 {
        let phidd = self.a * qdd;
        let mut f = Vec2::zeros();
        for a in 0..4 {
            f.x += self.s[a] * k.cos[a] * phidd[a];
            f.y -= self.s[a] * k.sin[a] * phidd[a];
        }
        f
    }

    /// Joint and head-top positions (ankle, knee, hip, lumbar, head_top).
    pub fn joint_positions(&self, q: &Vec4) -> [Vec2; 5] {
        let phi = self.a * q;
        let mut pts = [self.ankle; 5];
        for a in 0..4 {
            let (s, c) = fasttrig::sin_cos(phi[a]);
            pts[a + 1] = pts[a] + self.length[a] * Vec2::new(s, c);
        }
        pts
    }

    /// Kinetic and potential energy (floor at y = 0).
    pub fn energy(&self, q: &Vec4, qd: &Vec4) -> (f64, f64) {
        let k = self.kinematics(q, qd);
        let ke = 0.5 * qd.dot(&(self.mass_matrix(&k) * qd));
        let pe = self.gravity_mps2 * self.mass_total_kg * k.com.y;
        (ke, pe)
    }

    /// Jacobian of the moving-segment CoM (2×4), used in tests and by the data side.
    pub fn com_jacobian(&self, k: &Kinematics) -> Matrix2x4<f64> {
        let mut jphi = Matrix2x4::zeros();
        for a in 0..4 {
            jphi[(0, a)] = self.s[a] * k.cos[a] / self.mass_total_kg;
            jphi[(1, a)] = -self.s[a] * k.sin[a] / self.mass_total_kg;
        }
        jphi * self.a
    }
}

/// Rigid-body forward dynamics: θ̈ = I⁻¹ (τ − h − g). Returns None if I is not positive definite.
pub fn rigid_forward_dynamics(chain: &Chain, q: &Vec4, qd: &Vec4, tau: &Vec4) -> Option<Vec4> {
    let k = chain.kinematics(q, qd);
    let (m, bias) = chain.mass_and_bias(&k);
    solve_spd4(&m, &(tau - bias))
}

/// x = M⁻¹ b for a symmetric positive definite 4×4 M, by the adjugate: x = adj(M) b / det M
/// from the twelve 2×2 minors of the top and bottom row pairs (Laplace expansion along them).
/// Why not a Cholesky factorisation: its square roots and divisions form one serial chain
/// (≈ 25 % of a derivative evaluation measured); here everything but the one division is
/// independent products. M is well conditioned (segment inertias), so the adjugate loses
/// nothing measurable (tested against nalgebra's Cholesky). None unless M passes Sylvester's
/// criterion (all leading minors > 0; false for NaN), i.e. is positive definite.
#[inline(always)]
pub fn solve_spd4(m: &Mat4, b: &Vec4) -> Option<Vec4> {
    let a = |r: usize, c: usize| m[(r, c)];
    // 2×2 minor of rows (r0, r1), columns (i, j).
    let minor = |r0: usize, r1: usize, i: usize, j: usize| a(r0, i) * a(r1, j) - a(r1, i) * a(r0, j);
    // Of rows 0–1 (s) and rows 2–3 (c).
    let (s0, s1, s2, s3, s4, s5) =
        (minor(0, 1, 0, 1), minor(0, 1, 0, 2), minor(0, 1, 0, 3), minor(0, 1, 1, 2), minor(0, 1, 1, 3), minor(0, 1, 2, 3));
    let (c0, c1, c2, c3, c4, c5) =
        (minor(2, 3, 0, 1), minor(2, 3, 0, 2), minor(2, 3, 0, 3), minor(2, 3, 1, 2), minor(2, 3, 1, 3), minor(2, 3, 2, 3));
    let det = s0 * c5 - s1 * c4 + s2 * c3 + s3 * c2 - s4 * c1 + s5 * c0;
    // Leading 3×3 minor, by the first row.
    let minor3 = a(0, 0) * minor(1, 2, 1, 2) - a(0, 1) * minor(1, 2, 0, 2) + a(0, 2) * minor(1, 2, 0, 1);
    // det > 0 && det < ∞: det positive and finite (one comparison, not `is_finite`'s bit tests).
    if !(a(0, 0) > 0.0 && s0 > 0.0 && minor3 > 0.0 && det > 0.0 && det < f64::INFINITY) {
        return None;
    }
    let inv_det = 1.0 / det;
    // Rows of adj(M).
    let adj = [
        [
            a(1, 1) * c5 - a(1, 2) * c4 + a(1, 3) * c3,
            -a(0, 1) * c5 + a(0, 2) * c4 - a(0, 3) * c3,
            a(3, 1) * s5 - a(3, 2) * s4 + a(3, 3) * s3,
            -a(2, 1) * s5 + a(2, 2) * s4 - a(2, 3) * s3,
        ],
        [
            -a(1, 0) * c5 + a(1, 2) * c2 - a(1, 3) * c1,
            a(0, 0) * c5 - a(0, 2) * c2 + a(0, 3) * c1,
            -a(3, 0) * s5 + a(3, 2) * s2 - a(3, 3) * s1,
            a(2, 0) * s5 - a(2, 2) * s2 + a(2, 3) * s1,
        ],
        [
            a(1, 0) * c4 - a(1, 1) * c2 + a(1, 3) * c0,
            -a(0, 0) * c4 + a(0, 1) * c2 - a(0, 3) * c0,
            a(3, 0) * s4 - a(3, 1) * s2 + a(3, 3) * s0,
            -a(2, 0) * s4 + a(2, 1) * s2 - a(2, 3) * s0,
        ],
        [
            -a(1, 0) * c3 + a(1, 1) * c1 - a(1, 2) * c0,
            a(0, 0) * c3 - a(0, 1) * c1 + a(0, 2) * c0,
            -a(3, 0) * s3 + a(3, 1) * s1 - a(3, 2) * s0,
            a(2, 0) * s3 - a(2, 1) * s1 + a(2, 2) * s0,
        ],
    ];
    let row = |i: usize| (adj[i][0] * b[0] + adj[i][1] * b[1] + adj[i][2] * b[2] + adj[i][3] * b[3]) * inv_det;
    Some(Vec4::new(row(0), row(1), row(2), row(3)))
}

/// Rigid-body inverse dynamics: τ = I θ̈ + h + g.
pub fn rigid_inverse_dynamics(chain: &Chain, q: &Vec4, qd: &Vec4, qdd: &Vec4) -> Vec4 {
    let k = chain.kinematics(q, qd);
    chain.mass_matrix(&k) * qdd + chain.bias_forces(&k)
}
