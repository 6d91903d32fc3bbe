//! Chair reaction Φ(θ, θ̇), applied at the hip joint, PAPER.md eq. (1) and §8
//! (values and the horizontal law: MODEL.md "Chair").

use crate::model::Chair;
use crate::skeletal::{Chain, Kinematics, Vec2, Vec4};

/// The chair force on the hip (world frame, N). Contact while the hip is below the seat
/// height H and above the seat (x in [seat_x_min, seat_x_max]).
/// Vertical: F_y = max(0, k (H − y_hip) − c ẏ_hip). Horizontal: F_x = −c_x ẋ_hip, |F_x| ≤ μ F_y.
#[inline(always)]
pub fn chair_force(c: &Chair, k: &Kinematics) -> Vec2 {
    let (x, y) = (k.hip.x, k.hip.y);
    if !c.enabled || y >= c.height_m || x < c.seat_x_min_m || x > c.seat_x_max_m {
        return Vec2::zeros();
    }
    let fy = (c.stiffness_npm * (c.height_m - y) - c.damping_nspm * k.hip_vel.y).max(0.0);
    let limit = c.friction_coefficient * fy;
    let fx = (-c.horizontal_damping_nspm * k.hip_vel.x).clamp(-limit, limit);
    Vec2::new(fx, fy)
}

/// Φ as joint torques (Jᵀ F at the hip), and the force itself.
#[inline(always)]
pub fn chair_torques(c: &Chair, chain: &Chain, k: &Kinematics) -> (Vec4, Vec2) {
    let f = chair_force(c, k);
    if f == Vec2::zeros() {
        return (Vec4::zeros(), f);
    }
    (chain.hip_force_torques(k, f), f)
}
