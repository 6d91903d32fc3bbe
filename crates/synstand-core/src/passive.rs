//! Joint resistance D(θ, θ̇), the paper's eq. (2) (form and values: docs/model.md §2).
//! D sits on the left of eq. (1): the torque it applies to the joints is −D.

use crate::fastexp;
use crate::model::Resistance;
use crate::skeletal::Vec4;

/// D for all four joints.
/// Ankle, knee, hip: D_k = k [e^{a(θ_k − θ_hi,k)} − e^{a(θ_lo,k − θ_k)}] + b_k θ̇_k.
/// Trunk: the same soft limits, and damping b_4 (θ̇_4 ∓ ε) only outside the dead band |θ̇_4| ≤ ε.
#[inline(always)]
pub fn joint_resistance(r: &Resistance, q: &Vec4, qd: &Vec4) -> Vec4 {
    let lo = r.range_lo_rad.arr();
    let hi = r.range_hi_rad.arr();
    let b = r.damping_nms_per_rad.arr();
    let (k, a) = (r.limit_stiffness_nm, r.limit_exponent_per_rad);
    // The soft limits first, as one branch-free loop (it vectorises); e^x below e^-40
    // (≈ 4e-18) is dropped: below the rounding of any torque it is added to.
    let mut limits = [0.0; 4];
    for j in 0..4 {
        let (x_hi, x_lo) = (a * (q[j] - hi[j]), a * (lo[j] - q[j]));
        let (e_hi, e_lo) = (fastexp::exp(x_hi), fastexp::exp(x_lo));
        let e_hi = if x_hi < -40.0 { 0.0 } else { e_hi };
        let e_lo = if x_lo < -40.0 { 0.0 } else { e_lo };
        limits[j] = k * (e_hi - e_lo);
    }
    let mut d = Vec4::zeros();
    for j in 0..4 {
        let damping = if j < 3 {
            b[j] * qd[j]
        } else {
            let eps = r.trunk_dead_band_radps;
            if qd[j] > eps {
                b[j] * (qd[j] - eps)
            } else if qd[j] < -eps {
                b[j] * (qd[j] + eps)
            } else {
                0.0
            }
        };
        d[j] = limits[j] + damping;
    }
    d
}
