"""The optional dependencies (pyproject.toml's extras): `require` imports one, or fails with one
line naming the extra that installs it."""

from __future__ import annotations

import importlib
from types import ModuleType

from synstand.errors import MissingDependencyError

#: extra → the distribution it installs (pyproject.toml [project.optional-dependencies]).
EXTRAS = {"dask": "dask[distributed]", "c3d": "ezc3d", "plots": "matplotlib"}


def require(module: str, extra: str, purpose: str) -> ModuleType:
    """Import `module` (of the extra `extra`); if it is not installed, a `MissingDependencyError`
    saying that `purpose` needs it and how to install it."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name is None or e.name.split(".")[0] != module.split(".")[0]:
            raise  # a module missing inside the dependency: its own problem, not the extra's
        raise MissingDependencyError(
            f"{purpose} needs {EXTRAS[extra]}, which is not installed: pip install 'synstand[{extra}]'"
        ) from None
