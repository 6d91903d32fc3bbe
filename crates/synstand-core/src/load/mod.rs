//! Reading a model from TOML (and the data files it references by relative path + sha256).
//!
//! [`embedded`]: the files built into the core; [`schema`]: the TOML structure; [`variants`]:
//! variant files and synergy replacement; [`csv`]: the reference motion.

mod csv;
mod embedded;
mod paths;
mod schema;
mod variants;

pub use csv::parse_reference_csv;
pub use embedded::{embedded_text, DEFAULT_MODEL_TOML, VARIANTS};

use crate::error::{ModelError, Result};
use crate::model::*;
use paths::{Confinement, FileName};
use schema::{synergies_from_specs, FileRef, ModelFile, SynergyFile};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// The deepest allowed `extends` chain: a model file, its base, the base's base, … at most
/// this many files in all. Deeper chains (and any cycle) are refused before they are read.
pub const MAX_EXTENDS_DEPTH: usize = 16;

/// The largest model or data file read (64 MiB); larger files, and anything that is not a
/// regular file (a device, a pipe, a folder), are refused before they are read.
pub const MAX_FILE_BYTES: u64 = 64 << 20;

/// Read a file of at most [`MAX_FILE_BYTES`]; refuse what is not a regular file.
pub fn read_bounded(path: &Path) -> Result<Vec<u8>> {
    use std::io::Read;
    let io = |message: String| ModelError::Io { path: path.display().to_string(), message };
    let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => ModelError::NotFound { path: path.display().to_string(), message: e.to_string() },
        _ => io(e.to_string()),
    })?;
    if !meta.is_file() {
        return Err(io("not a regular file".into()));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(io(format!("{} bytes: larger than the limit of {} MiB for a model or data file", meta.len(), MAX_FILE_BYTES >> 20)));
    }
    let f = std::fs::File::open(path).map_err(|e| io(e.to_string()))?;
    let mut bytes = Vec::new();
    f.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes).map_err(|e| io(e.to_string()))?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(io(format!("larger than the limit of {} MiB for a model or data file", MAX_FILE_BYTES >> 20)));
    }
    Ok(bytes)
}

/// Where a model's files come from: `read` returns a referenced file's bytes, `key` names the
/// file it resolves to (for cycle detection: a canonical path, or the name itself).
pub(super) struct Source<'a> {
    pub(super) read: &'a dyn Fn(&FileName) -> Result<Vec<u8>>,
    pub(super) key: &'a dyn Fn(&FileName) -> Result<String>,
}

/// Read the file `f` names through `src` and check it against the sha256 its model file gives
/// (the mismatch error names the file and the expected hash, never the file's own).
pub(super) fn read_checked(src: &Source, f: &FileName, sha256: &str) -> Result<(Vec<u8>, String)> {
    let bytes = (src.read)(f)?;
    let actual = sha256_hex(&bytes);
    if !sha256.eq_ignore_ascii_case(&actual) {
        return Err(ModelError::HashMismatch {
            path: f.name.into(),
            file: f.file.into(),
            field: f.field.replace(".file", ".sha256"),
            expected: sha256.into(),
        });
    }
    Ok((bytes, actual))
}

/// The files of an `extends` chain so far, outermost first: (name as written, key).
pub(super) type ExtendsChain = [(String, String)];

/// A TOML error without the excerpt of the source that `toml` adds to its message: used for
/// the files an `extends` names, which may be anything (their content is never printed).
pub(super) fn quiet_toml_error(e: &toml::de::Error, text: &str) -> String {
    match e.span() {
        Some(span) => {
            let before = &text.as_bytes()[..span.start.min(text.len())];
            let line = before.iter().filter(|b| **b == b'\n').count() + 1;
            let column = before.iter().rev().take_while(|b| **b != b'\n').count() + 1;
            format!("{} (line {line}, column {column})", e.message().trim_end())
        }
        None => e.message().trim_end().to_string(),
    }
}

impl Model {
    /// Load a model file; the files it names (`extends`, `reference.file`, `synergies.file`)
    /// must be inside its folder (the folder of the file it resolves to), see
    /// [`Model::from_toml_file_with`]. Files are read through [`read_bounded`]; `extends`
    /// cycles and chains deeper than [`MAX_EXTENDS_DEPTH`] are refused.
    pub fn from_toml_file(path: &Path) -> Result<Model> {
        Model::from_toml_file_with(path, &[])
    }

    /// [`Model::from_toml_file`] with data folders besides the model file's own: a relative
    /// name is looked up in the model file's folder, then in each of `data_dirs` in turn; an
    /// absolute one must lie in one of them. A name that leaves them (`..`, an absolute path
    /// elsewhere, a symbolic link whose target is elsewhere) is refused with an error naming the
    /// field and the name as written.
    pub fn from_toml_file_with(path: &Path, data_dirs: &[PathBuf]) -> Result<Model> {
        let bytes = read_bounded(path)?;
        let text = String::from_utf8(bytes)
            .map_err(|_| ModelError::Parse { file: path.display().to_string(), message: "not UTF-8 text".into() })?;
        let confinement = Confinement::new(path, data_dirs)?;
        let read = |f: &FileName| confinement.read(f);
        let key = |f: &FileName| confinement.resolve(f).map(|p| p.display().to_string());
        let top = path.display().to_string();
        let top_key = std::fs::canonicalize(path).map(|c| c.display().to_string()).unwrap_or_else(|_| top.clone());
        Model::from_toml_in(&text, &top, &Source { read: &read, key: &key }, &[(top.clone(), top_key)], false)
    }

    /// Parse model TOML text. `read` returns the bytes of a referenced data file.
    ///
    /// A variant file instead names a base model and what it changes:
    /// `extends = "default.toml"`, `[model] name = "…"`, `[set] "dotted.path" = value …`
    /// (numbers, booleans for the switches, text choices) and optionally
    /// `[synergies] file, sha256`. The `extends` chain is at most [`MAX_EXTENDS_DEPTH`] files
    /// and has no cycle (files are told apart by the name given to `read`).
    pub fn from_toml_str(text: &str, file: &str, read: &dyn Fn(&str) -> Result<Vec<u8>>) -> Result<Model> {
        Model::from_toml_in(
            text,
            file,
            &Source { read: &|f: &FileName| read(f.name), key: &|f: &FileName| Ok(f.name.to_string()) },
            &[(file.to_string(), file.to_string())],
            false,
        )
    }

    /// `from_toml_str` within an `extends` chain (`chain` ends with this file). `quiet`: this
    /// file was named by an `extends`, so parse errors do not quote its text.
    pub(super) fn from_toml_in(text: &str, file: &str, src: &Source, chain: &ExtendsChain, quiet: bool) -> Result<Model> {
        let parse_err = |e: toml::de::Error| ModelError::Parse {
            file: file.into(),
            message: if quiet { format!("{} (not a model file?)", quiet_toml_error(&e, text)) } else { e.to_string() },
        };
        let table: toml::Table = toml::from_str(text).map_err(&parse_err)?;
        if quiet && !table.contains_key("extends") && !table.contains_key("model") {
            // Some other TOML file: say so, without its keys or values.
            return Err(ModelError::Parse { file: file.into(), message: "not a model file (no [model] table, no `extends`)".into() });
        }
        if table.contains_key("extends") {
            return Model::from_variant(table, file, src, chain);
        }
        let mf: ModelFile = toml::from_str(text).map_err(&parse_err)?;
        let mut sources = Vec::new();

        let mut read_checked = |field: &str, r: &FileRef| -> Result<Vec<u8>> {
            let (bytes, actual) = read_checked(src, &FileName { file, field, name: &r.file }, &r.sha256)?;
            sources.push((r.file.clone(), actual));
            Ok(bytes)
        };

        let mut muscles_in = mf.muscles;
        let mut muscles = Vec::with_capacity(N_MUSCLES);
        for name in MUSCLE_NAMES {
            let m = muscles_in.remove(name).ok_or_else(|| {
                ModelError::invalid(format!("muscles.{name}"), format!("missing: the model needs all 12 muscles {MUSCLE_NAMES:?}"))
            })?;
            muscles.push(m);
        }
        if let Some(extra) = muscles_in.keys().next() {
            return Err(ModelError::invalid(format!("muscles.{extra}"), format!("unknown muscle: allowed {MUSCLE_NAMES:?}")));
        }

        let specs = match (&mf.synergies.file, &mf.synergies.synergy) {
            (Some(f), None) => {
                let sha = mf
                    .synergies
                    .sha256
                    .clone()
                    .ok_or_else(|| ModelError::invalid("synergies.sha256", "missing: a referenced file needs its content hash"))?;
                let bytes = read_checked("synergies.file", &FileRef { file: f.clone(), sha256: sha })?;
                let text = String::from_utf8(bytes).map_err(|_| ModelError::Parse { file: f.clone(), message: "not UTF-8 text".into() })?;
                let sf: SynergyFile = toml::from_str(&text).map_err(|e| ModelError::Parse { file: f.clone(), message: e.to_string() })?;
                sf.synergy
            }
            (None, Some(s)) => s.clone(),
            _ => {
                return Err(ModelError::invalid(
                    "synergies",
                    "give either `file` (+ `sha256`) or inline `[[synergies.synergy]]` tables, not both",
                ))
            }
        };
        let synergies = synergies_from_specs(&specs, mf.synergies.onset_shift_s.as_deref(), mf.synergies.amplitude_scale.as_deref())?;

        let ref_bytes = read_checked("reference.file", &mf.reference)?;
        let reference = parse_reference_csv(&ref_bytes, &mf.reference.file)?;

        let model = Model {
            name: mf.model.name,
            simulation: mf.simulation,
            body: mf.body,
            segments: mf.segments,
            muscles: muscles.try_into().expect("12 muscles collected above"),
            muscle_law: mf.muscle_law,
            resistance: mf.resistance,
            chair: mf.chair,
            foot: mf.foot,
            postural: mf.postural,
            impedance: mf.impedance,
            intrinsic: mf.intrinsic,
            stance: mf.stance,
            perturbation: mf.perturbation,
            synergies,
            reference,
            initial: mf.initial,
            outcome: mf.outcome,
            sources,
        };
        model.validate()?;
        Ok(model)
    }
}
