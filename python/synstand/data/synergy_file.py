"""The synergy model file (TOML) that `Model.with_synergies` reads: writing (with provenance) and
reading back as data."""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from synstand._core import MUSCLE_NAMES
from synstand._util import toml
from synstand._util.files import read_text_bounded
from synstand._util.provenance import versions
from synstand.errors import ModelFileError, ModelFileNotFoundError

#: The libraries a synergy file's provenance lists (`provenance.versions`).
PROVENANCE_DISTRIBUTIONS = ("numpy", "scipy", "scikit-learn", "ezc3d")


def write_synergy_toml(
    path: str | Path,
    W: Any,
    patterns: Sequence[Mapping[str, Any]],
    provenance: Mapping[str, Any] | None = None,
    muscle_names: Sequence[str] = MUSCLE_NAMES,
    min_weight: float = 0.0,
) -> Path:
    """Write a synergy model file (the format `Model.with_synergies` reads).

    W: (muscles × N) non-negative; patterns: one per synergy, either a trapezoid dict (onset_s,
    rise_end_s, plateau_end_s, offset_s, amplitude; extra keys such as r2 are ignored) or a sampled
    dict (t0_s, dt_s, values). Times are simulation time (s). Weights ≤ `min_weight` are left out
    (absent = 0). `provenance` goes into the `[provenance]` table (nested mappings become subtables);
    library versions are added under `provenance.versions` unless given.
    """
    w = np.asarray(W, dtype=float)
    if w.ndim != 2 or w.shape[0] != len(muscle_names):
        raise ValueError(f"W: expected shape ({len(muscle_names)}, N), got {w.shape}")
    if w.shape[1] != len(patterns):
        raise ValueError(f"W has {w.shape[1]} synergies but {len(patterns)} patterns were given")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("W: weights must be finite and ≥ 0")
    prov = dict(provenance or {})
    prov.setdefault("versions", versions(*PROVENANCE_DISTRIBUTIONS))
    lines = ["# Synergy model file: written by synstand.synergy.write_synergy_toml", ""]
    lines += toml.table_lines("provenance", prov)
    for j, p in enumerate(patterns):
        weights = {m: float(w[i, j]) for i, m in enumerate(muscle_names) if w[i, j] > min_weight}
        if not weights:
            weights = {muscle_names[int(np.argmax(w[:, j]))]: 0.0}
        lines += ["", "[[synergy]]", f"weights = {toml.literal(weights)}"]
        keys_t = ("onset_s", "rise_end_s", "plateau_end_s", "offset_s", "amplitude")
        if all(k in p for k in keys_t):
            lines.append(f"trapezoid = {toml.literal({k: float(p[k]) for k in keys_t})}")
        elif all(k in p for k in ("t0_s", "dt_s", "values")):
            vals = [float(x) for x in np.asarray(p["values"], dtype=float)]
            sampled = {"t0_s": float(p["t0_s"]), "dt_s": float(p["dt_s"]), "values": vals}
            lines.append(f"sampled = {toml.literal(sampled)}")
        else:
            raise ValueError(
                f"pattern {j + 1}: give trapezoid keys {keys_t} or sampled keys (t0_s, dt_s, values)"
            )
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    return out


def read_synergy_toml(path: str | Path) -> dict[str, Any]:
    """The file as data: {provenance, W (12 × N), patterns (list of dicts)}."""
    d = tomllib.loads(
        read_text_bounded(path, "synergy file", errors=(ModelFileError, ModelFileNotFoundError))
    )
    syn = d.get("synergy", [])
    w = np.zeros((len(MUSCLE_NAMES), len(syn)))
    pats = []
    for j, s in enumerate(syn):
        for m, v in s.get("weights", {}).items():
            w[MUSCLE_NAMES.index(m), j] = v
        pats.append(dict(s["trapezoid"]) if "trapezoid" in s else dict(s["sampled"]))
    return {"provenance": d.get("provenance", {}), "W": w, "patterns": pats}
