//! A push: a horizontal force pulse at the hip joint (issue 7), for push-recovery maps.
//! F_x(t) = force_x_n for start_s ≤ t < start_s + duration_s, else 0 (forward positive, docs/model.md
//! conventions); applied as the generalised torques Jᵀ F of the hip point, like the chair's Φ.

use serde::{Deserialize, Serialize};

/// Parameters of the pulse (`[perturbation]` in the model file; off by default: 0 N).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Perturbation {
    pub force_x_n: f64,
    pub start_s: f64,
    pub duration_s: f64,
}

impl Default for Perturbation {
    fn default() -> Self {
        Perturbation { force_x_n: 0.0, start_s: 5.0, duration_s: 0.1 }
    }
}

impl Perturbation {
    /// F_x at time t (N).
    #[inline(always)]
    pub fn force_x(&self, t: f64) -> f64 {
        if self.force_x_n != 0.0 && t >= self.start_s && t < self.start_s + self.duration_s {
            self.force_x_n
        } else {
            0.0
        }
    }
}
