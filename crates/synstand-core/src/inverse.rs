//! Inverse dynamics (docs/model.md §5 step 1) and the activation optimisation of eq. (15).

use crate::chair::chair_torques;
use crate::forward::Engine;
use crate::muscle::{Mat4x12, Vec12};
use crate::passive::joint_resistance;
use crate::skeletal::{Vec2, Vec4};
use nalgebra::{Cholesky, Matrix4, SMatrix};

/// What the data pipeline needs at one frame.
#[derive(Debug, Clone, Copy)]
pub struct InverseFrame {
    /// Joint torques the actuators (muscles, postural control, impedance) must supply:
    /// T_jnt = I θ̈ + h + g + D − Φ, eq. (1) solved for T_jnt.
    pub torque: Vec4,
    pub force_chair: Vec2,
    /// Ground reaction on the fixed feet (ankle constraint force + feet weight).
    pub force_floor: Vec2,
}

pub fn inverse_dynamics(e: &Engine, q: &Vec4, qd: &Vec4, qdd: &Vec4) -> InverseFrame {
    let k = e.chain.kinematics(q, qd);
    let d = joint_resistance(&e.model.resistance, q, qd);
    let (tau_chair, f_chair) = chair_torques(&e.model.chair, &e.chain, &k);
    let torque = e.chain.mass_matrix(&k) * qdd + e.chain.bias_forces(&k) + d - tau_chair;
    let g = e.model.body.gravity_mps2;
    let floor = e.chain.momentum_rate(&k, qdd) - f_chair + Vec2::new(0.0, (e.chain.mass_total_kg + e.model.body.feet_mass_kg) * g);
    InverseFrame { torque, force_chair: f_chair, force_floor: floor }
}

/// Result of eq. (15) at one frame.
#[derive(Debug, Clone, Copy)]
pub struct ActivationSolution {
    pub activation: Vec12,
    /// B m − b: the torque miss (N·m); ≈ 0 where the torques are feasible.
    pub residual: Vec4,
    pub feasible: bool,
    pub iterations: usize,
}

/// Eq. (15): min Σ_i w_i (m_i − m̂_i)² subject to B m = b and lo ≤ m ≤ hi.
///
/// Solved exactly on its dual: m(ν) = clip(m̂ − W⁻¹Bᵀν, lo, hi), and Newton's method
/// (semismooth, with backtracking on the concave dual) for B m(ν) = b. Where no m in the box
/// meets B m = b, returns the penalised solution min Σ w (m − m̂)² + ρ‖Bm − b‖² over the box,
/// which approaches the least violation, flagged `feasible = false`.
pub fn solve_activations(b_map: &Mat4x12, b: &Vec4, target: &Vec12, weights: &Vec12, lo: &Vec12, hi: &Vec12) -> ActivationSolution {
    let winv = weights.map(|w| 1.0 / w);
    let m_of = |nu: &Vec4| -> Vec12 {
        let u = b_map.tr_mul(nu);
        Vec12::from_fn(|i, _| (target[i] - winv[i] * u[i]).clamp(lo[i], hi[i]))
    };
    let dual = |nu: &Vec4, m: &Vec12| -> f64 {
        let dm = m - target;
        0.5 * dm.component_mul(&dm).dot(weights) + nu.dot(&(b_map * m - b))
    };
    let scale = 1.0 + b.abs().max();
    let mut nu = Vec4::zeros();
    let mut m = m_of(&nu);
    for it in 0..100 {
        let f = b_map * m - b;
        if f.abs().max() <= 1e-10 * scale {
            return ActivationSolution { activation: m, residual: f, feasible: true, iterations: it };
        }
        // Generalised Hessian of the dual: −B_F W⁻¹ B_Fᵀ over the unclipped muscles (a
        // muscle exactly at a bound counts as free: the other element of the generalised
        // Jacobian, which keeps the start at m̂ on a bound from being degenerate).
        let mut h = Matrix4::<f64>::zeros();
        for i in 0..12 {
            let u = target[i] - winv[i] * b_map.column(i).dot(&nu);
            if u >= lo[i] && u <= hi[i] {
                let c = b_map.column(i);
                h += c * c.transpose() * winv[i];
            }
        }
        h += Matrix4::identity() * (1e-12 * (1.0 + h.diagonal().max()));
        let Some(ch) = Cholesky::new(h) else { break };
        let step = ch.solve(&f);
        let q0 = dual(&nu, &m);
        let mut alpha = 1.0;
        let mut accepted = false;
        for _ in 0..40 {
            let nn = nu + step * alpha;
            let mn = m_of(&nn);
            if dual(&nn, &mn) >= q0 + 1e-4 * alpha * f.dot(&step) {
                nu = nn;
                m = mn;
                accepted = true;
                break;
            }
            alpha *= 0.5;
        }
        if !accepted || nu.abs().max() > 1e12 {
            break;
        }
    }
    let f = b_map * m - b;
    if f.abs().max() <= 1e-8 * scale {
        return ActivationSolution { activation: m, residual: f, feasible: true, iterations: 100 };
    }
    least_violation(b_map, b, target, weights, lo, hi)
}

/// min ½ Σ w (m − m̂)² + ½ ρ ‖B m − b‖² over the box, by projected Newton on the active set.
fn least_violation(b_map: &Mat4x12, b: &Vec4, target: &Vec12, weights: &Vec12, lo: &Vec12, hi: &Vec12) -> ActivationSolution {
    let col_norm = (0..12).map(|i| b_map.column(i).norm_squared()).fold(0.0, f64::max).max(1e-12);
    let rho = 1e8 * weights.max() / col_norm;
    let hess: SMatrix<f64, 12, 12> = SMatrix::from_diagonal(weights) + b_map.transpose() * b_map * rho;
    let mut m = Vec12::from_fn(|i, _| target[i].clamp(lo[i], hi[i]));
    let mut iters = 0;
    for it in 0..200 {
        iters = it;
        let g = weights.component_mul(&(m - target)) + b_map.tr_mul(&(b_map * m - b)) * rho;
        let free: Vec<usize> = (0..12).filter(|&i| !((m[i] <= lo[i] && g[i] > 0.0) || (m[i] >= hi[i] && g[i] < 0.0))).collect();
        if free.is_empty() {
            break;
        }
        let n = free.len();
        let hf = nalgebra::DMatrix::from_fn(n, n, |r, c| hess[(free[r], free[c])]);
        let gf = nalgebra::DVector::from_fn(n, |r, _| g[free[r]]);
        let Some(ch) = hf.cholesky() else { break };
        let d = ch.solve(&gf);
        let mut moved = 0.0f64;
        for (r, &i) in free.iter().enumerate() {
            let new = (m[i] - d[r]).clamp(lo[i], hi[i]);
            moved = moved.max((new - m[i]).abs());
            m[i] = new;
        }
        if moved < 1e-13 {
            break;
        }
    }
    let f = b_map * m - b;
    ActivationSolution { activation: m, residual: f, feasible: false, iterations: iters }
}
