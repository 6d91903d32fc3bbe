//! Muscle synergies, the paper's eqs. (9)–(12) and (16): m(t) = Σ_j α_j w_j c_j(t − δ_j),
//! with trapezoid (§5 step 4) or sampled temporal patterns c_j.

use crate::model::{SampledPattern, Synergy, TemporalPattern, Trapezoid, N_MUSCLES};
use crate::muscle::Vec12;

/// Trapezoid wave: 0 before onset, linear rise to the amplitude at rise_end, plateau until
/// plateau_end, linear fall to 0 at offset.
pub fn trapezoid(tr: &Trapezoid, t: f64) -> f64 {
    let Trapezoid { onset_s, rise_end_s, plateau_end_s, offset_s, amplitude } = *tr;
    if t < onset_s || t >= offset_s {
        0.0
    } else if t < rise_end_s {
        amplitude * (t - onset_s) / (rise_end_s - onset_s)
    } else if t <= plateau_end_s {
        amplitude
    } else {
        amplitude * (offset_s - t) / (offset_s - plateau_end_s)
    }
}

/// Sampled pattern, linear between samples, 0 outside the sampled span.
pub fn sampled(s: &SampledPattern, t: f64) -> f64 {
    let x = (t - s.t0_s) / s.dt_s;
    let last = (s.values.len() - 1) as f64;
    if !(0.0..=last).contains(&x) {
        return 0.0;
    }
    let i = (x as usize).min(s.values.len() - 2); // x ≥ 0: truncation is floor
    let f = x - i as f64;
    s.values[i] * (1.0 - f) + s.values[i + 1] * f
}

/// c_j(t − δ_j) scaled by α_j.
pub fn synergy_signal(syn: &Synergy, t: f64) -> f64 {
    let tau = t - syn.onset_shift_s;
    let c = match &syn.pattern {
        TemporalPattern::Trapezoid(tr) => trapezoid(tr, tau),
        TemporalPattern::Sampled(s) => sampled(s, tau),
    };
    syn.amplitude_scale * c
}

/// The time from which `synergy_signal` is 0 for good: the pattern's end (a trapezoid's offset,
/// a sampled pattern's last sample) plus the onset shift δ_j.
pub fn signal_end_s(syn: &Synergy) -> f64 {
    syn.onset_shift_s
        + match &syn.pattern {
            TemporalPattern::Trapezoid(tr) => tr.offset_s,
            TemporalPattern::Sampled(s) => s.t0_s + (s.values.len() - 1) as f64 * s.dt_s,
        }
}

/// Muscle activations at time t, eq. (16), clipped to the muscle law's [0, 1]; writes the
/// synergy signals into `signals` (one per synergy).
#[inline(always)]
pub fn activations(synergies: &[Synergy], t: f64, signals: &mut [f64]) -> Vec12 {
    let mut m = Vec12::zeros();
    for (j, syn) in synergies.iter().enumerate() {
        let c = synergy_signal(syn, t);
        signals[j] = c;
        if c != 0.0 {
            for i in 0..N_MUSCLES {
                m[i] += syn.weights[i] * c;
            }
        }
    }
    m.map(|x| x.clamp(0.0, 1.0))
}
