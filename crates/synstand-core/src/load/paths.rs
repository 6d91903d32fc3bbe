//! Where the files a model file names may be (issue 16): inside the model file's folder, or
//! inside one of the data folders its caller allows. `..` that leaves them, absolute paths
//! outside them and symbolic links whose target lies outside them are refused, naming the
//! field and the path as written, never what it points to.

use super::read_bounded;
use crate::error::{ModelError, Result};
use std::path::{Component, Path, PathBuf};

/// A file named in a model file: the model file (as the user or an `extends` named it), the
/// field (`reference.file`, `synergies.file`, `extends`) and the name as written.
pub(crate) struct FileName<'a> {
    pub(crate) file: &'a str,
    pub(crate) field: &'a str,
    pub(crate) name: &'a str,
}

/// The folders a model's files may come from, canonical (symbolic links resolved): the model
/// file's own folder first, then the allowed data folders in order.
pub(super) struct Confinement {
    roots: Vec<PathBuf>,
    n_data: usize,
}

/// `p` with `.` dropped and each `..` applied to the component before it, without asking the
/// file system (so a path that leaves a folder on paper is refused before it is looked at).
fn lexical(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

impl Confinement {
    /// The roots of a model file at `model_file` (the folder of the file it resolves to) and of
    /// the `data_dirs`; a data folder that cannot be resolved is refused.
    pub(super) fn new(model_file: &Path, data_dirs: &[PathBuf]) -> Result<Confinement> {
        let own = std::fs::canonicalize(model_file).ok().and_then(|p| p.parent().map(Path::to_path_buf));
        let own = match own {
            Some(d) => d,
            // Unreadable model file: its read reports it; the folder as written stands in.
            None => model_file.parent().map(Path::to_path_buf).unwrap_or_default(),
        };
        let mut roots = vec![own];
        for d in data_dirs {
            let c = std::fs::canonicalize(d).map_err(|e| {
                ModelError::invalid("data folder", format!("{:?}: {e} (a data folder must be an existing folder)", d.display().to_string()))
            })?;
            if !c.is_dir() {
                return Err(ModelError::invalid("data folder", format!("{:?}: not a folder", d.display().to_string())));
            }
            roots.push(c);
        }
        Ok(Confinement { n_data: roots.len() - 1, roots })
    }

    fn inside(&self, p: &Path) -> bool {
        self.roots.iter().any(|r| p.starts_with(r))
    }

    fn refused(&self, f: &FileName, what: &str) -> ModelError {
        let folders = if self.n_data == 0 { "the model file's folder" } else { "the model file's folder or a data folder" };
        ModelError::PathRefused {
            file: f.file.into(),
            field: f.field.into(),
            name: f.name.into(),
            message: format!(
                "{what} {folders} ({}): a model's files must be inside it (allow others with SYNSTAND_DATA_PATH \
                 or the data_path argument)",
                self.roots.iter().map(|r| r.display().to_string()).collect::<Vec<_>>().join(", ")
            ),
        }
    }

    /// The canonical path of the file `f` names: a relative name is looked up in each root in
    /// turn (the first that has it), an absolute one must lie in a root. Refused: a name that
    /// leaves the roots on paper (`..`, absolute elsewhere), or whose real location (after
    /// symbolic links) is outside them.
    pub(super) fn resolve(&self, f: &FileName) -> Result<PathBuf> {
        let written = Path::new(f.name);
        if f.name.is_empty() {
            return Err(ModelError::invalid(f.field, "empty: a file name is needed"));
        }
        let candidates: Vec<PathBuf> =
            if written.is_absolute() { vec![lexical(written)] } else { self.roots.iter().map(|r| lexical(&r.join(written))).collect() };
        let candidates: Vec<PathBuf> = candidates.into_iter().filter(|p| self.inside(p)).collect();
        if candidates.is_empty() {
            return Err(self.refused(f, "is outside"));
        }
        let Some(found) = candidates.iter().find(|p| std::fs::symlink_metadata(p).is_ok()) else {
            let also = match candidates.len() {
                1 => String::new(),
                _ => format!(", nor {}", candidates[1..].iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")),
            };
            return Err(ModelError::NotFound {
                path: candidates[0].display().to_string(),
                message: format!("no such file{also} ({}'s {} = {:?})", f.file, f.field, f.name),
            });
        };
        let real = std::fs::canonicalize(found).map_err(|e| ModelError::NotFound {
            path: found.display().to_string(),
            message: format!("{e}: a symbolic link to a missing file ({}'s {} = {:?})", f.file, f.field, f.name),
        })?;
        if !self.inside(&real) {
            return Err(self.refused(f, "is a symbolic link (or goes through one) leading out of"));
        }
        Ok(real)
    }

    /// The bytes of the file `f` names ([`read_bounded`] after [`Confinement::resolve`]).
    pub(super) fn read(&self, f: &FileName) -> Result<Vec<u8>> {
        read_bounded(&self.resolve(f)?)
    }
}
