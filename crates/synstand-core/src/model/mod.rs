//! `Model`: the immutable parameters of the sit-to-stand model (docs/model.md §2–4, docs/model.md).
//!
//! The parameters come from one TOML file (`models/default.toml` is the default); each value
//! carries its source there. Every numeric parameter has a dotted path
//! (`chair.height_m`, `synergy.3.onset_shift_s`, …), a unit and an allowed range, listed by
//! [`Model::params`]; the same list validates a loaded model and a `set_param`.

mod params;
mod types;
mod validate;

pub use params::{ParamInfo, ParamValue, SWITCH_PATHS};
pub use types::*;
pub use validate::range_text;
