"""Provenance: the versions of synstand, its engine and the libraries a result depends on."""

from __future__ import annotations

import platform
from importlib.metadata import PackageNotFoundError, version

from synstand._core import ENGINE_VERSION

#: The package version: the Cargo workspace's, as the engine's and the wheel's (maturin reads it
#: from Cargo.toml): one place.
SYNSTAND_VERSION = ENGINE_VERSION


def versions(*distributions: str, with_platform: bool = False) -> dict[str, str]:
    """{synstand, engine, python, each installed distribution's version (absent ones left out),
    and `platform` if asked}, in that order."""
    out = {"synstand": SYNSTAND_VERSION, "engine": ENGINE_VERSION, "python": platform.python_version()}
    for name in distributions:
        try:
            out[name] = version(name)
        except PackageNotFoundError:  # not installed (e.g. ezc3d when no C3D was read)
            pass
    if with_platform:
        out["platform"] = platform.platform()
    return out
