//! The model files embedded in the core at build time: the default model, its variants and
//! their data files. They live in the crate (`assets/`, the repository's `models/` links there),
//! so `cargo package` ships them (tests/package.rs checks the list).

use crate::error::{ModelError, Result};
use crate::model::Model;

/// The repository's default model and its data files, embedded at build time so that the
/// core needs no files at run time.
pub const DEFAULT_MODEL_TOML: &str = include_str!("../../assets/default.toml");
const EMBEDDED_FILES: [(&str, &str); 30] = [
    ("default.toml", DEFAULT_MODEL_TOML),
    ("nominal_synergies.toml", include_str!("../../assets/nominal_synergies.toml")),
    ("reference_motion.csv", include_str!("../../assets/reference_motion.csv")),
    ("reference_impedance.toml", include_str!("../../assets/reference_impedance.toml")),
    ("reference_impedance_synergies.toml", include_str!("../../assets/reference_impedance_synergies.toml")),
    ("paper_literal.toml", include_str!("../../assets/paper_literal.toml")),
    ("own_posture.toml", include_str!("../../assets/own_posture.toml")),
    ("yield_brake.toml", include_str!("../../assets/yield_brake.toml")),
    ("yield_brake_synergies.toml", include_str!("../../assets/yield_brake_synergies.toml")),
    ("linear_stance.toml", include_str!("../../assets/linear_stance.toml")),
    ("linear_stance_synergies.toml", include_str!("../../assets/linear_stance_synergies.toml")),
    ("per_joint_pd.toml", include_str!("../../assets/per_joint_pd.toml")),
    ("per_joint_pd_synergies.toml", include_str!("../../assets/per_joint_pd_synergies.toml")),
    ("static_seat.toml", include_str!("../../assets/static_seat.toml")),
    ("static_seat_synergies.toml", include_str!("../../assets/static_seat_synergies.toml")),
    ("pinned_feet.toml", include_str!("../../assets/pinned_feet.toml")),
    ("pinned_feet_synergies.toml", include_str!("../../assets/pinned_feet_synergies.toml")),
    ("hard_switch.toml", include_str!("../../assets/hard_switch.toml")),
    ("hard_switch_synergies.toml", include_str!("../../assets/hard_switch_synergies.toml")),
    ("soft_face.toml", include_str!("../../assets/soft_face.toml")),
    ("soft_face_synergies.toml", include_str!("../../assets/soft_face_synergies.toml")),
    ("srs_blind.toml", include_str!("../../assets/srs_blind.toml")),
    ("srs_blind_synergies.toml", include_str!("../../assets/srs_blind_synergies.toml")),
    ("role_edit.toml", include_str!("../../assets/role_edit.toml")),
    ("role_edit_synergies.toml", include_str!("../../assets/role_edit_synergies.toml")),
    ("chair_frame.toml", include_str!("../../assets/chair_frame.toml")),
    ("chair_frame_synergies.toml", include_str!("../../assets/chair_frame_synergies.toml")),
    ("own_posture_synergies.toml", include_str!("../../assets/own_posture_synergies.toml")),
    // The reference subject's extracted set: the start set of `synstand ensemble --rederive`.
    ("extracted_synergies.toml", include_str!("../../assets/extracted_synergies.toml")),
    // Not referenced by a model file; embedded so an installed wheel has it (issue 13): the
    // reference subject's ground truth.
    ("provisional_synergies.toml", include_str!("../../assets/provisional_synergies.toml")),
];

/// The text of an embedded file (`assets/*`, i.e. `models/*`, by file name).
pub fn embedded_text(name: &str) -> Result<&'static str> {
    EMBEDDED_FILES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t).ok_or_else(|| ModelError::Io {
        path: name.into(),
        message: format!("not embedded in the core: one of {:?}", EMBEDDED_FILES.iter().map(|(n, _)| *n).collect::<Vec<_>>()),
    })
}

/// Named variants of the default model shipped with the core (models/<name>.toml).
pub const VARIANTS: [&str; 13] = [
    "reference_impedance",
    "paper_literal",
    "own_posture",
    "yield_brake",
    "linear_stance",
    "per_joint_pd",
    "static_seat",
    "pinned_feet",
    "hard_switch",
    "soft_face",
    "srs_blind",
    "role_edit",
    "chair_frame",
];

pub(super) fn embedded(name: &str) -> Result<Vec<u8>> {
    EMBEDDED_FILES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| text.as_bytes().to_vec())
        .ok_or_else(|| ModelError::Io { path: name.into(), message: "not embedded in the core".into() })
}

impl Default for Model {
    /// The repository's default model (`models/default.toml`).
    fn default() -> Self {
        Model::from_toml_str(DEFAULT_MODEL_TOML, "models/default.toml", &embedded)
            .expect("the embedded default model is valid (checked by tests)")
    }
}

impl Model {
    /// A named variant of the default model, embedded at build time (`VARIANTS`).
    pub fn variant(name: &str) -> Result<Model> {
        if !VARIANTS.contains(&name) {
            return Err(ModelError::invalid("variant", format!("'{name}' is not a model variant: one of {VARIANTS:?}")));
        }
        let file = format!("{name}.toml");
        let text =
            String::from_utf8(embedded(&file)?).map_err(|_| ModelError::Parse { file: file.clone(), message: "not UTF-8 text".into() })?;
        Model::from_toml_str(&text, &format!("models/{file}"), &embedded)
    }
}
