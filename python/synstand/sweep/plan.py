"""The plan of a sweep: what its directory holds (plan.json, model.json) and what rebuilds the
engine from it, locally or on a Dask worker; the sweep id (what decides the results)."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from synstand import _core
from synstand.errors import SynstandError
from synstand.model import Model
from synstand.sweep.spec import SWITCHES, Spec

FORMAT_VERSION = 1


def make_plan(spec: Spec, model: Model) -> dict[str, Any]:
    """The plan.json of `spec` on its base `model`: everything that rebuilds the engine."""
    return {
        "format": FORMAT_VERSION,
        "name": spec.name,
        "model_path": str(spec.model_path) if spec.model_path else None,
        "set": spec.set,
        "duration_s": spec.duration_s,
        "blocks": [{"paths": paths, "values": vals.tolist()} for paths, vals in spec.blocks],
        "design": spec.design,
        "model_digest": _core.model_digest(model.core),
        "engine_version": _core.ENGINE_VERSION,
        "traj_points": spec.traj_points,
        "traj_every": spec.traj_every,
        "traj_stride": spec.traj_stride,
    }


def identity(plan: Mapping[str, Any]) -> dict[str, Any]:
    """What decides the results: points, duration, the model's digest, the engine version (and
    an adaptive map's design, which decides which points run)."""
    adaptive = is_adaptive(plan)
    return ({"design": plan["design"]} if adaptive else {}) | {
        k: plan[k]
        for k in (
            "blocks",
            "duration_s",
            "model_digest",
            "engine_version",
            "traj_points",
            "traj_every",
            "traj_stride",
        )
    }


def is_adaptive(plan: Mapping[str, Any]) -> bool:
    """Whether the plan is an adaptive map (issue 15), not a grid or a random design."""
    d = plan.get("design")
    return isinstance(d, Mapping) and d.get("kind") == "adaptive"


def screen_engine_from_plan(plan: Mapping[str, Any], threads: int) -> _core.SweepEngine:
    """An adaptive plan's engine at its screening step (`design.screen_dt_s`)."""
    m = model_from_plan(plan).replace({"simulation.dt_s": plan["design"]["screen_dt_s"]})
    return _core.SweepEngine(m.core, _blocks(plan), plan["duration_s"], threads)


def _blocks(plan: Mapping[str, Any]) -> list[tuple[list[str], np.ndarray]]:
    return [
        (b["paths"], np.array(b["values"], dtype=np.float64).reshape(-1, len(b["paths"])))
        for b in plan["blocks"]
    ]


def sweep_id(plan: Mapping[str, Any]) -> str:
    """SHA-256 of the plan's identity: equal ids, equal results."""
    blob = json.dumps(identity(plan), sort_keys=True, separators=(",", ":")).encode()
    return hashlib.sha256(blob).hexdigest()


def model_from_plan(plan: Mapping[str, Any]) -> Model:
    """The base model (model file + [set]); raises if it changed since the plan was made."""
    base = Model.from_toml(plan["model_path"]) if plan["model_path"] else Model.default()
    m = base.replace(plan["set"]) if plan["set"] else base
    digest = _core.model_digest(m.core)
    if digest != plan["model_digest"]:
        raise SynstandError(
            f"the base model changed since this sweep was planned (digest {digest[:12]}… ≠ "
            f"{plan['model_digest'][:12]}…): "
            "its model file, data files or the engine differ; start a new sweep directory"
        )
    return m


def engine_from_plan(plan: Mapping[str, Any], threads: int) -> _core.SweepEngine:
    """The sweep engine of a plan, on `threads` threads."""
    m = model_from_plan(plan)
    return _core.SweepEngine(m.core, _blocks(plan), plan["duration_s"], threads)


def model_record(model: Model, plan: Mapping[str, Any]) -> dict[str, Any]:
    """model.json: the base model's name, digest, sources, choices and every parameter value."""
    return {
        "name": model.name,
        "file": plan["model_path"] or "models/default.toml (built in)",
        "set": plan["set"],
        "digest": plan["model_digest"],
        "sources": [list(s) for s in model.sources],
        "choices": dict(model.choices()),
        "params": {p[0]: p[1] for p in model.params()} | {s: model.get(s) for s in SWITCHES},
    }


def differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> str:
    """What differs between two plans, in words (for the 'different sweep' error)."""
    what = []
    ob = [(b["paths"], b["values"]) for b in old["blocks"]]
    nb = [(b["paths"], b["values"]) for b in new["blocks"]]
    if [p for p, _ in ob] != [p for p, _ in nb]:
        what.append(f"axes {[p for b, _ in ob for p in b]} → {[p for b, _ in nb for p in b]}")
    elif ob != nb:
        what.append("axis values")
    if old["duration_s"] != new["duration_s"]:
        what.append(f"duration_s {old['duration_s']} → {new['duration_s']}")
    if old["model_digest"] != new["model_digest"]:
        what.append("the base model")
    if is_adaptive(old) != is_adaptive(new) or (is_adaptive(old) and old["design"] != new["design"]):
        what.append(f"the design {old.get('design')} → {new.get('design')}")
    if old["engine_version"] != new["engine_version"]:
        what.append(f"engine version {old['engine_version']} → {new['engine_version']}")
    if (old["traj_points"], old["traj_every"], old["traj_stride"]) != (
        new["traj_points"],
        new["traj_every"],
        new["traj_stride"],
    ):
        what.append("the trajectory selection")
    return ", ".join(what) or "the plan"
