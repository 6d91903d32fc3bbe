//! Chair reaction Φ(θ, θ̇), applied at the hip joint, the paper's eq. (1) and §8
//! (values and the horizontal law: docs/model.md §2).

use crate::model::Chair;
use crate::skeletal::{Chain, Kinematics, Vec2, Vec4};

/// The chair force on the hip (world frame, N). Contact while the hip is below the seat
/// height H and above the seat (x in [seat_x_min, seat_x_max]).
/// Vertical: F_y = max(0, k (H − y_hip) − c ẏ_hip). Horizontal: F_x = −c_x ẋ_hip, |F_x| ≤ μ F_y
/// (the paper's damper); with `static_friction`, F_x = −(c_x + μ F_y / v_t) ẋ_hip, |F_x| ≤ μ F_y:
/// Coulomb friction regularised below the transition speed v_t (the viscous regularisation of the
/// friction survey of Armstrong-Hélouvry, Dupont & Canudas de Wit 1994; Simbody's and OpenSim's
/// contact friction uses a transition velocity the same way, Sherman et al. 2011), so a load below
/// μ F_y makes the hip creep at most |F_x| / (μ F_y / v_t) instead of sliding at |F_x| / c_x.
#[inline(always)]
pub fn chair_force(c: &Chair, k: &Kinematics) -> Vec2 {
    let (x, y) = (k.hip.x, k.hip.y);
    if !c.enabled || y >= c.height_m || x < c.seat_x_min_m || x > c.seat_x_max_m {
        return Vec2::zeros();
    }
    let fy = (c.stiffness_npm * (c.height_m - y) - c.damping_nspm * k.hip_vel.y).max(0.0);
    let limit = c.friction_coefficient * fy;
    let slope = if c.static_friction { c.horizontal_damping_nspm + limit / c.friction_transition_mps } else { c.horizontal_damping_nspm };
    // max/min, not clamp: the same for a finite limit, and no panic when a diverging state makes
    // it NaN (the run is then labelled diverged).
    let fx = (-slope * k.hip_vel.x).max(-limit).min(limit);
    Vec2::new(fx, fy)
}

/// Φ as joint torques (Jᵀ F at the hip, plus the front face's push on the knee), and the
/// chair's whole force on the body (seat + front face).
#[inline(always)]
pub fn chair_torques(c: &Chair, chain: &Chain, k: &Kinematics) -> (Vec4, Vec2) {
    let f = chair_force(c, k);
    let knee = knee_contact(c, chain, k);
    if f == Vec2::zeros() {
        // Off the seat: the front face's push, if any (else exactly what the sum below gives).
        return match knee {
            Some((tau_knee, fx_knee)) => (tau_knee, Vec2::new(fx_knee, 0.0)),
            None => (Vec4::zeros(), Vec2::zeros()),
        };
    }
    match knee {
        Some((tau_knee, fx_knee)) => (chain.hip_force_torques(k, f) + tau_knee, f + Vec2::new(fx_knee, 0.0)),
        // The knee's zero push still added (+0 turns a −0 into +0, as the sum with it did).
        None => (chain.hip_force_torques(k, f) + Vec4::zeros(), f + Vec2::zeros()),
    }
}

/// The chair's front face on the knee (issue 7): a standing body whose knee swings back to the
/// seat's front edge (x = seat_x_max, below the seat height) meets the chair. A penalty
/// spring–damper like the seat's, horizontal only, with the face's own k_f and c_f
/// (`chair.face_stiffness_npm`, `chair.face_damping_nspm`):
/// F_x = max(0, k_f (x_edge − x_knee) − c_f ẋ_knee) while the knee is inside the chair's block.
/// With a frame behind the padding (`chair.face_frame_stiffness_npm` k_frame > 0, padding p =
/// `chair.face_padding_m`; our addition, docs/model.md §2 and docs/calibration.md H47) a bilinear
/// spring where the face is the block's nearest surface: F_x = max(0, k_f δ + k_frame (δ − p)⁺ −
/// c_f ẋ_knee), δ = x_edge − x_knee.
/// Returns (joint torques, F_x).
#[inline(always)]
pub fn knee_contact_torques(c: &Chair, chain: &Chain, k: &Kinematics) -> (Vec4, f64) {
    knee_contact(c, chain, k).unwrap_or((Vec4::zeros(), 0.0))
}

/// How far the knee is inside the chair's block behind the front face, x_edge − x_knee (m; 0
/// outside the block): what a face that holds must keep small (issue 11 item 4).
#[inline(always)]
pub fn knee_face_depth(c: &Chair, chain: &Chain, k: &Kinematics) -> f64 {
    knee_in_block(c, chain, k).map_or(0.0, |knee| c.seat_x_max_m - knee.x)
}

/// How far the knee is inside the chair's block through its nearest surface, min(x_edge − x_knee,
/// H − y_knee) (m; 0 outside): the depth issue 11 item 4 bounds. It equals `knee_face_depth` for a
/// knee pressed back against the front face; a knee that drops onto the seat from above on a
/// low chair is barely inside (the seat's top is its nearest surface) while it lies far behind
/// the face. An output only: the face's law (`knee_contact`) pushes horizontally either way.
#[inline(always)]
pub fn knee_chair_depth(c: &Chair, chain: &Chain, k: &Kinematics) -> f64 {
    knee_in_block(c, chain, k).map_or(0.0, |knee| (c.seat_x_max_m - knee.x).min(c.height_m - knee.y))
}

/// The knee's position while it is inside the chair's block (below the seat, within its span),
/// else None.
#[inline(always)]
fn knee_in_block(c: &Chair, chain: &Chain, k: &Kinematics) -> Option<Vec2> {
    let l0 = chain.length[0];
    let knee = chain.ankle + Vec2::new(l0 * k.sin[0], l0 * k.cos[0]);
    // Tested as "outside", so that a non-finite position is not silently taken as no contact.
    let outside = !c.enabled || knee.y >= c.height_m || knee.x >= c.seat_x_max_m || knee.x < c.seat_x_min_m;
    (!outside).then_some(knee)
}

/// `knee_contact_torques` while the knee is inside the chair's block, else None.
#[inline(always)]
fn knee_contact(c: &Chair, chain: &Chain, k: &Kinematics) -> Option<(Vec4, f64)> {
    let knee = knee_in_block(c, chain, k)?;
    let l0 = chain.length[0];
    let knee_vx = l0 * k.cos[0] * k.phid[0];
    let depth_x = c.seat_x_max_m - knee.x;
    let mut push = c.face_stiffness_npm * depth_x;
    // The frame behind the padding, only where the face is the block's nearest surface (a knee
    // nearer the seat's top has not gone through the face; its horizontal push there would throw
    // it forward). Skipped without a frame, so that engines ≤ 0.16 keep every bit.
    if c.face_frame_stiffness_npm > 0.0 && depth_x <= c.height_m - knee.y {
        push += c.face_frame_stiffness_npm * (depth_x - c.face_padding_m).max(0.0);
    }
    let fx = (push - c.face_damping_nspm * knee_vx).max(0.0);
    // ∂knee/∂φ_shank = L_shank (cos φ, −sin φ), and φ_shank = θ_ankle.
    Some((Vec4::new(l0 * k.cos[0] * fx, 0.0, 0.0, 0.0), fx))
}
