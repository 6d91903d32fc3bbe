//! Delay-free intrinsic muscle impedance: our addition to the paper's model (docs/model.md,
//! "What a feasibility prototype found"). Delayed feedback alone (λ = 100 ms) cannot hold
//! this body: its fastest unstable mode (knee buckling, ≈ 14.7 s⁻¹) breaks the delayed-PD
//! bound aλ < √2. Muscle short-range stiffness and damping act without neural delay; this
//! element stands for them. Its torque is reported separately and counted as feedback.

use crate::model::{Impedance, ImpedanceForm};
use crate::skeletal::Vec4;

/// (τ_imp, dθ_slow/dt).
/// own_posture: τ = −K (θ − θ_slow) − B θ̇, θ̇_slow = (θ − θ_slow)/T (the body's own posture,
///   low-passed with time constant T): stiffness about the recent posture, no reference.
/// reference:   τ = −K (θ − θ̂(t)) − B (θ̇ − θ̂̇(t)).
#[inline(always)]
pub fn impedance_torque(im: &Impedance, q: &Vec4, qd: &Vec4, q_slow: &Vec4, q_ref: &Vec4, qd_ref: &Vec4) -> (Vec4, Vec4) {
    let k = Vec4::from(im.stiffness_nm_per_rad.arr());
    let b = Vec4::from(im.damping_nms_per_rad.arr());
    match im.form {
        ImpedanceForm::None => (Vec4::zeros(), Vec4::zeros()),
        ImpedanceForm::OwnPosture => {
            let dev = q - q_slow;
            (-k.component_mul(&dev) - b.component_mul(qd), dev / im.posture_time_constant_s)
        }
        ImpedanceForm::Reference => (-k.component_mul(&(q - q_ref)) - b.component_mul(&(qd - qd_ref)), Vec4::zeros()),
    }
}
