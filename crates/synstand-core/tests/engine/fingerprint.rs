//! A fingerprint of the engine's numbers: the SHA-256 of the full recorded trajectories and the
//! outcomes (label, strategy, stays_up, every metric, where and why the run stopped) of a handful
//! of runs, and of the muscle maps over a set of states, pinned. An optimisation of the
//! derivative must leave every bit of it unchanged (issue 15 item 3); a deliberate change of the
//! model, its data files or the outcome logic changes it, and then the new hash (printed on
//! failure) is pinned with that change.

use synstand_core::forward::Engine;
use synstand_core::model::Model;
use synstand_core::sim::{simulate, Trajectory};
use synstand_core::skeletal::Vec4;

/// The pinned fingerprint (see the module doc for when to change it).
const PINNED: &str = "bd3bb535933aee7bf7b89deafc0006106f86934ebd3d4b756abeae05d0c23eb5";

fn push_f64s(bytes: &mut Vec<u8>, xs: &[f64]) {
    for x in xs {
        bytes.extend_from_slice(&x.to_bits().to_le_bytes());
    }
}

fn push_trajectory(bytes: &mut Vec<u8>, tr: &Trajectory) {
    bytes.extend_from_slice(&(tr.n_synergies as u64).to_le_bytes());
    for col in tr.columns() {
        bytes.extend_from_slice(&(col.len() as u64).to_le_bytes());
        push_f64s(bytes, col);
    }
}

/// The runs: the default model, the named variants, and the default at a few δ3 (the third
/// synergy's onset shift, Fig. 8's axis: stands, falls, never lifts).
fn runs() -> Vec<(String, Model)> {
    let mut out = vec![("default".to_string(), Model::default())];
    for v in ["own_posture", "reference_impedance", "paper_literal"] {
        out.push((v.to_string(), Model::variant(v).unwrap()));
    }
    for d3 in [-0.1, -0.05, 0.05, 0.1] {
        let mut m = Model::default();
        m.set_param("synergy.3.onset_shift_s", d3).unwrap();
        out.push((format!("default, δ3 = {d3} s"), m));
    }
    out
}

#[test]
fn engine_fingerprint_is_pinned() {
    let mut bytes = Vec::new();
    let mut summary = String::new();
    for (name, model) in runs() {
        let e = Engine::new(model);
        let r = simulate(&e, None, true);
        // Debug of f64 is the shortest text that reads back as the same bits: exact.
        let o = format!("{:?}", r.outcome);
        bytes.extend_from_slice(o.as_bytes());
        push_trajectory(&mut bytes, r.trajectory.as_ref().unwrap());
        summary.push_str(&format!("{name}: {:?} / {:?}, stop {:?}\n", r.outcome.label, r.outcome.strategy, r.outcome.stop));
        // The muscle maps that are not on a trajectory (Python's muscle_torque_map, the stance
        // design) over states spread over the range of the motion (a fixed LCG, no crate).
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..50 {
            let q = Vec4::from_fn(|_, _| -0.5 + 2.5 * next());
            let qd = Vec4::from_fn(|_, _| -8.0 + 16.0 * next());
            let (b, tau_pe) = e.muscles.torque_map(&q, &qd);
            let (l, v) = e.muscles.length_velocity(&q, &qd);
            let (a, p) = e.muscles.force_affine(&q, &qd);
            for m in [b.as_slice(), tau_pe.as_slice(), l.as_slice(), v.as_slice(), a.as_slice(), p.as_slice()] {
                push_f64s(&mut bytes, m);
            }
        }
    }
    let hash = synstand_core::load::sha256_hex(&bytes);
    assert_eq!(
        hash,
        PINNED,
        "engine fingerprint changed ({} bytes hashed): an optimisation must not change it; a deliberate change of \
         the model or the outcome logic pins the new hash (left) in PINNED. Runs:\n{summary}",
        bytes.len()
    );
}
