//! The TOML schema of a model file and a synergy file (serde structs, unknown keys rejected),
//! and the conversion of synergy tables into [`Synergy`] values.

use crate::error::{ModelError, Result};
use crate::model::*;
use serde::Deserialize;
use std::collections::BTreeMap;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Meta {
    pub(super) name: String,
    #[serde(default)]
    #[allow(dead_code)]
    pub(super) description: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileRef {
    pub(super) file: String,
    pub(super) sha256: String,
}

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub(super) struct SynergySpec {
    pub(super) weights: BTreeMap<String, f64>,
    pub(super) trapezoid: Option<Trapezoid>,
    pub(super) sampled: Option<SampledPattern>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SynergySource {
    pub(super) file: Option<String>,
    pub(super) sha256: Option<String>,
    pub(super) synergy: Option<Vec<SynergySpec>>,
    pub(super) onset_shift_s: Option<Vec<f64>>,
    pub(super) amplitude_scale: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SynergyFile {
    #[allow(dead_code)]
    pub(super) provenance: Option<toml::Table>,
    pub(super) synergy: Vec<SynergySpec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ModelFile {
    pub(super) model: Meta,
    pub(super) simulation: Simulation,
    pub(super) body: Body,
    pub(super) segments: Segments,
    pub(super) muscles: BTreeMap<String, Muscle>,
    pub(super) muscle_law: MuscleLaw,
    pub(super) resistance: Resistance,
    pub(super) chair: Chair,
    #[serde(default)]
    pub(super) foot: Foot,
    pub(super) postural: Postural,
    pub(super) impedance: Impedance,
    #[serde(default)]
    pub(super) intrinsic: Intrinsic,
    #[serde(default)]
    pub(super) stance: Stance,
    #[serde(default)]
    pub(super) perturbation: Perturbation,
    pub(super) synergies: SynergySource,
    pub(super) reference: FileRef,
    pub(super) initial: Initial,
    pub(super) outcome: OutcomeCriteria,
}

pub(super) fn synergies_from_specs(specs: &[SynergySpec], shifts: Option<&[f64]>, scales: Option<&[f64]>) -> Result<Vec<Synergy>> {
    let n = specs.len();
    for (key, v) in [("synergies.onset_shift_s", shifts), ("synergies.amplitude_scale", scales)] {
        if let Some(v) = v {
            if v.len() != n {
                return Err(ModelError::invalid(key, format!("{} values for {n} synergies", v.len())));
            }
        }
    }
    specs
        .iter()
        .enumerate()
        .map(|(j, s)| {
            let k = j + 1;
            let mut weights = [0.0; N_MUSCLES];
            for (name, w) in &s.weights {
                let i = MUSCLE_NAMES.iter().position(|m| m == name).ok_or_else(|| {
                    ModelError::invalid(format!("synergy.{k}.weight.{name}"), format!("unknown muscle: allowed {MUSCLE_NAMES:?}"))
                })?;
                weights[i] = *w;
            }
            let pattern = match (s.trapezoid, &s.sampled) {
                (Some(t), None) => TemporalPattern::Trapezoid(t),
                (None, Some(sp)) => TemporalPattern::Sampled(sp.clone()),
                _ => {
                    return Err(ModelError::invalid(format!("synergy.{k}"), "give exactly one temporal pattern: `trapezoid` or `sampled`"))
                }
            };
            Ok(Synergy { weights, pattern, onset_shift_s: shifts.map_or(0.0, |v| v[j]), amplitude_scale: scales.map_or(1.0, |v| v[j]) })
        })
        .collect()
}
