//! The feet on the floor: where the floor's reaction acts (the centre of pressure, CoP) and, with
//! `foot.cop_limit`, the ankle torque a foot standing on the floor can transmit (docs/model.md §2).
//!
//! The paper fixes the feet to the floor, which makes the ankle a pin: the floor then reacts any
//! ankle torque and any pull. A foot only *stands* on the floor: the floor pushes (F_y ≥ 0) and
//! its resultant acts between the heel and the toe. Moment balance of the static foot about the
//! ankle joint A (counter-clockwise positive; τ_A, the ankle joint torque on the shank, is
//! positive for dorsiflexion, i.e. clockwise, so the foot receives +τ_A counter-clockwise):
//!
//!   τ_A + x_p F_y + h_A F_x − x_f m_f g = 0   ⇒   x_p F_y = −τ_A − h_A F_x + x_f m_f g =: N
//!
//! with F the floor's reaction on the feet, x_p the CoP relative to the ankle, h_A the ankle's
//! height and (x_f, m_f) the feet's CoM offset and mass. The foot stays flat while
//! heel·F_y ≤ N ≤ toe·F_y; a larger plantarflexor torque lifts the heel (the foot rotates about
//! the toe), a larger dorsiflexor torque lifts the toes (about the heel). With the limit on, the
//! ankle joint keeps the paper's fixed position (a heel or toe rise of a few millimetres is not
//! simulated) but the torque the foot passes on to the shank is what a foot tipping about its
//! edge passes on: the torque that puts the CoP at that edge (a massless foot's limit; Winter
//! 2009, ch. 5, for the foot's free-body diagram; Hof, Gazendam & Sinke 2005 for the CoP bound on
//! ankle control). Where the floor would have to pull (F_y < 0) the foot could pass on no moment
//! but its own weight's, so the limit makes N = 0; the pull itself stays (the feet are pinned)
//! and is reported (`floor_min_force_y_n`).

use serde::{Deserialize, Serialize};

use crate::skeletal::{solve_spd4, Chain, Kinematics, Mat4, Vec2, Vec4};

/// `[foot]` in the model file (all defaulted: older files load with the limit off).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Foot {
    /// Limit the ankle torque to what the foot standing on the floor transmits (off: the paper's
    /// pinned feet, engine ≤ 0.6).
    pub cop_limit: bool,
    /// Heel and toe, horizontally from the ankle (the paper's support area −0.10 … 0.20 m).
    pub heel_x_m: f64,
    pub toe_x_m: f64,
}

impl Default for Foot {
    fn default() -> Self {
        Foot { cop_limit: false, heel_x_m: -0.10, toe_x_m: 0.20 }
    }
}

/// The feet's constants for the balance above.
#[derive(Debug, Clone, Copy)]
pub struct FootStatics {
    pub foot: Foot,
    /// h_A, the ankle's height above the floor.
    pub ankle_height_m: f64,
    /// x_f m_f g, the feet's weight's moment arm times their weight.
    pub weight_moment_nm: f64,
}

/// N = x_p F_y, the moment about the ankle the floor must supply for the ankle joint torque
/// `tau_ankle` (N·m) and the floor force `f` on the feet (N).
#[inline(always)]
pub fn floor_moment(s: &FootStatics, tau_ankle: f64, f: Vec2) -> f64 {
    -tau_ankle - s.ankle_height_m * f.x + s.weight_moment_nm
}

/// The CoP relative to the ankle, x_p = N / F_y (m); NaN where the floor does not push.
#[inline(always)]
pub fn cop_x(s: &FootStatics, tau_ankle: f64, f: Vec2) -> f64 {
    if f.y > 0.0 {
        floor_moment(s, tau_ankle, f) / f.y
    } else {
        f64::NAN
    }
}

/// Whether the floor's reaction is one a foot standing on it can give: it pushes, and its CoP
/// lies between heel and toe.
#[inline(always)]
pub fn on_foot(s: &FootStatics, tau_ankle: f64, f: Vec2) -> bool {
    // 1 nm of slack: with the limit on, a CoP held at an edge is there to the last bits.
    let x = cop_x(s, tau_ankle, f);
    x >= s.foot.heel_x_m - 1e-9 && x <= s.foot.toe_x_m + 1e-9
}

/// The ankle torque the floor cannot react (N·m, added to the ankle's joint torque; 0 while the
/// CoP is on the foot), and the accelerations and the floor force (`floor_reaction`) with it.
///
/// `qdd` are the accelerations for the full ankle torque `tau_ankle`, `external` the other forces
/// on the body (chair, push); `mass` is the inertia matrix and `rhs_free` the right-hand side of eq. (1)
/// without `tau_ankle` (every other torque minus h + g). An ankle torque τ moves the accelerations
/// along u = I⁻¹ e₁ and the floor force along s = the momentum rate of u, so with the body's
/// accelerations `qdd_free` and floor force `F_free` at zero ankle torque,
/// N(τ) = −τ − h_A (F_free,x + s_x τ) + x_f m_f g and F_y(τ) = F_free,y + s_y τ are affine, and the edge condition
/// N(τ) = edge · F_y(τ) is one linear equation for the transmitted τ. It is solved from the
/// zero-ankle-torque state, not as a correction of `tau_ankle`: past the ankle's range the soft
/// limit's torque grows without bound (10¹⁰ N·m in a forward fall over the toes), and a
/// difference of it with its own cancellation would keep only its rounding.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn limit(
    s: &FootStatics,
    chain: &Chain,
    k: &Kinematics,
    mass: &Mat4,
    rhs_free: &Vec4,
    tau_ankle: f64,
    external: Vec2,
    feet_mass_kg: f64,
    qdd: Vec4,
) -> (f64, Vec4, Vec2) {
    let floor = floor_reaction(chain, k, &qdd, external, feet_mass_kg);
    let n0 = floor_moment(s, tau_ankle, floor);
    let fy = floor.y.max(0.0);
    if n0 >= s.foot.heel_x_m * fy && n0 <= s.foot.toe_x_m * fy {
        return (0.0, qdd, floor);
    }
    let (Some(u), Some(qdd_free)) = (solve_spd4(mass, &Vec4::new(1.0, 0.0, 0.0, 0.0)), solve_spd4(mass, rhs_free)) else {
        return (0.0, qdd, floor);
    };
    let sens = chain.momentum_rate_linear(k, &u);
    let free = floor_reaction(chain, k, &qdd_free, external, feet_mass_kg);
    // The edge the CoP is held at (heel or toe); no moment where the floor would pull.
    let edge = if floor.y <= 0.0 {
        0.0
    } else if n0 > s.foot.toe_x_m * fy {
        s.foot.toe_x_m
    } else {
        s.foot.heel_x_m
    };
    // τ (1 + h_A s_x + edge s_y) = x_f m_f g − h_A F_free,x − edge F_free,y.
    let slope = 1.0 + s.ankle_height_m * sens.x + edge * sens.y;
    if !(slope > 0.0) {
        // Not met for the body's inertias (the slope is ≈ 1: tests/engine/foot.rs); a degenerate
        // state is left to the divergence test rather than divided by zero.
        return (0.0, qdd, floor);
    }
    let tau = (s.weight_moment_nm - s.ankle_height_m * free.x - edge * free.y) / slope;
    let qdd = qdd_free + u * tau;
    (tau - tau_ankle, qdd, floor_reaction(chain, k, &qdd, external, feet_mass_kg))
}

impl FootStatics {
    pub fn new(m: &crate::model::Model) -> FootStatics {
        let b = &m.body;
        FootStatics { foot: m.foot, ankle_height_m: b.ankle_height_m, weight_moment_nm: b.feet_com_x_m * b.feet_mass_kg * b.gravity_mps2 }
    }
}

/// The floor's reaction on the pinned feet (what a force plate under them reads): Newton's law
/// for the chain and the feet, F = Σ m_i p̈_i − F_external + (M + m_f) g ŷ, with F_external the
/// other forces on the body (the chair's, a push). The ankle's constraint force of docs/model.md
/// §2, plus the feet's weight.
#[inline(always)]
pub fn floor_reaction(chain: &Chain, k: &Kinematics, qdd: &Vec4, external: Vec2, feet_mass_kg: f64) -> Vec2 {
    chain.momentum_rate(k, qdd) - external + Vec2::new(0.0, (chain.mass_total_kg + feet_mass_kg) * chain.gravity_mps2)
}
