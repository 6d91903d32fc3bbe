"""The exception hierarchy. Every error of the Rust core and of the package is a `SynstandError`
(a ValueError, so `except ValueError` keeps working); its message names the field, the value and
what is allowed. The core raises the subclass of its error variant (crates/synstand-core/src/
error.rs → crates/synstand-py/src/lib.rs `err`):

    SynstandError                 invalid input (e.g. an argument's shape); base of all below
    ├── ParameterError            a model parameter: out of range, not finite, unknown, invalid
    ├── ModelFileError            a model or synergy file that cannot be read or parsed
    │   └── ModelFileNotFoundError    ... because it does not exist (also a FileNotFoundError)
    ├── HashMismatchError         a data file whose content differs from its model file's sha256
    ├── TrialError                a trial file (C3D, mapping) that cannot be read as asked
    │   └── TrialNotFoundError        ... because it does not exist (also a FileNotFoundError)
    ├── SweepSpecError            a sweep spec (TOML) that is invalid
    │   └── SweepSpecNotFoundError    ... because it does not exist (also a FileNotFoundError)
    ├── SweepDirError             a sweep output folder that is not, or not this, sweep's
    ├── MissingDependencyError    an optional dependency (an extra) is not installed (an ImportError)
    └── InternalError             a bug in synstand (a panic of the core): please report it

This module imports nothing of the package: the core looks its classes up when it raises.
"""

from __future__ import annotations

__all__ = [
    "HashMismatchError",
    "InternalError",
    "MissingDependencyError",
    "ModelFileError",
    "ModelFileNotFoundError",
    "ParameterError",
    "SweepDirError",
    "SweepSpecError",
    "SweepSpecNotFoundError",
    "SynstandError",
    "TrialError",
    "TrialNotFoundError",
]


class SynstandError(ValueError):
    """Invalid model, parameter or input (the message names the field, value and allowed range)."""


class ParameterError(SynstandError):
    """A model parameter out of range, not finite, unknown, or otherwise invalid."""


class ModelFileError(SynstandError):
    """A model or synergy file that cannot be read or parsed (the message names the file)."""


class ModelFileNotFoundError(ModelFileError, FileNotFoundError):
    """A model or synergy file that does not exist (an OSError as well)."""


class HashMismatchError(SynstandError):
    """A data file whose sha256 differs from the one its model file records."""


class TrialError(SynstandError):
    """A trial file that cannot be read as asked (the message names the file and the problem)."""


class TrialNotFoundError(TrialError, FileNotFoundError):
    """A trial or mapping file that does not exist (an OSError as well)."""


class SweepSpecError(SynstandError):
    """An invalid sweep spec (the message names the table, the key and what is allowed)."""


class SweepSpecNotFoundError(SweepSpecError, FileNotFoundError):
    """A sweep spec file that does not exist (an OSError as well)."""


class SweepDirError(SynstandError):
    """A sweep output folder that is not a sweep's, or holds another sweep."""


class MissingDependencyError(SynstandError, ImportError):
    """An optional dependency is not installed; the message names the extra that installs it."""


class InternalError(SynstandError):
    """A bug in synstand (e.g. a panic of the core); the message asks for a report."""


# Shown as `synstand.ParameterError`, where users import them from.
for _cls in (
    SynstandError,
    ParameterError,
    ModelFileError,
    ModelFileNotFoundError,
    HashMismatchError,
    TrialError,
    TrialNotFoundError,
    SweepSpecError,
    SweepSpecNotFoundError,
    SweepDirError,
    MissingDependencyError,
    InternalError,
):
    _cls.__module__ = "synstand"
del _cls
