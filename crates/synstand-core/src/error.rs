//! Errors of the core. Every message names the field (dotted path), the value and what is
//! allowed, so that Python and the CLI can show it to the user as it is.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    #[error("{key} = {value} is out of range: allowed {allowed}")]
    OutOfRange { key: String, value: f64, allowed: String },

    #[error("{key} = {value} is not a finite number: allowed {allowed}")]
    NotFinite { key: String, value: f64, allowed: String },

    #[error("{key}: {message}")]
    Invalid { key: String, message: String },

    #[error("unknown parameter '{key}'{hint}")]
    UnknownKey { key: String, hint: String },

    #[error("cannot parse {file}: {message}")]
    Parse { file: String, message: String },

    #[error("cannot read {path}: {message}")]
    Io { path: String, message: String },

    /// A file that does not exist (Python: `ModelFileNotFoundError`, also an OSError).
    #[error("cannot read {path}: {message}")]
    NotFound { path: String, message: String },

    /// A data file whose content differs from the sha256 its model file gives. Only the model
    /// file's hash is shown: the file may be anything, its own hash is not printed.
    #[error(
        "{path}: content hash mismatch ({file} gives {field} sha256 {expected}; the file's content differs): \
         regenerate the file or update the hash"
    )]
    HashMismatch { path: String, file: String, field: String, expected: String },

    /// A file named in a model file that lies outside the folders it may come from (Python:
    /// `ModelFileError`). `name` is the path as written; what it resolves to is not shown.
    #[error("{file}: {field} = {name:?} {message}")]
    PathRefused { file: String, field: String, name: String, message: String },
}

impl ModelError {
    pub fn invalid(key: impl Into<String>, message: impl Into<String>) -> Self {
        ModelError::Invalid { key: key.into(), message: message.into() }
    }
}

pub type Result<T> = std::result::Result<T, ModelError>;
