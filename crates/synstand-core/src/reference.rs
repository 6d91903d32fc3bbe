//! The reference joint trajectory θ̂(t), θ̂̇(t) tracked by postural control (the paper's eq. 14).

use crate::model::Reference;
use crate::skeletal::Vec4;

/// Cubic Hermite interpolation of the stored angles and velocities (C¹ in t). Before the
/// first sample the first posture is held, after the last the last one, at zero velocity.
#[inline(always)]
pub fn sample(r: &Reference, t: f64) -> (Vec4, Vec4) {
    let n = r.q_rad.len();
    let x = (t - r.t0_s) / r.dt_s;
    if x <= 0.0 {
        return (Vec4::from(r.q_rad[0]), if x == 0.0 { Vec4::from(r.qd_radps[0]) } else { Vec4::zeros() });
    }
    if x >= (n - 1) as f64 {
        return (Vec4::from(r.q_rad[n - 1]), if x == (n - 1) as f64 { Vec4::from(r.qd_radps[n - 1]) } else { Vec4::zeros() });
    }
    let i = x as usize; // x > 0 here: truncation is floor (and no libm call)
    let s = x - i as f64;
    let h = r.dt_s;
    let (q0, q1) = (Vec4::from(r.q_rad[i]), Vec4::from(r.q_rad[i + 1]));
    let (v0, v1) = (Vec4::from(r.qd_radps[i]), Vec4::from(r.qd_radps[i + 1]));
    let (s2, s3) = (s * s, s * s * s);
    let (h00, h10, h01, h11) = (2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s, -2.0 * s3 + 3.0 * s2, s3 - s2);
    let q = q0 * h00 + v0 * (h10 * h) + q1 * h01 + v1 * (h11 * h);
    let (d00, d10, d01, d11) = (6.0 * s2 - 6.0 * s, 3.0 * s2 - 4.0 * s + 1.0, -6.0 * s2 + 6.0 * s, 3.0 * s2 - 2.0 * s);
    let qd = (q0 * d00 + q1 * d01) / h + v0 * d10 + v1 * d11;
    (q, qd)
}
