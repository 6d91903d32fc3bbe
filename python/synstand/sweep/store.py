"""The sweep directory: the one reader and writer of its files.

Output directory::

    DIR/sweep.json      identity (points, model digest, engine version), chunking, progress facts
    DIR/plan.json       everything needed to rebuild the engine (read by Dask workers too)
    DIR/spec.toml       the spec as given
    DIR/model.json      the base model: name, digest, sources, choices, every parameter value
    DIR/versions.json   synstand / engine / polars / numpy / scipy / python versions
    DIR/parts/part-NNNNNN.parquet          one summary row per point, one file per chunk
    DIR/trajectories/traj-NNNNNN.parquet   the selected points' trajectories of that chunk

Every file is written to a hidden temporary name in its own folder, fsynced and renamed:
a part is either complete or absent, so an interrupted run (Ctrl-C, kill -9) resumes by
running the chunks whose part is missing.
"""

from __future__ import annotations

import fcntl  # POSIX only (Linux, macOS): the writer lock of a sweep folder (pyproject classifiers)
import json
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, overload

import numpy as np
import polars as pl

from synstand import _core
from synstand._util.atomic import atomic_write, write_json, write_text
from synstand._util.provenance import versions
from synstand.errors import SweepDirError, SynstandError
from synstand.model import Model
from synstand.sweep.plan import (
    FORMAT_VERSION,
    differences,
    engine_from_plan,
    make_plan,
    model_from_plan,
    model_record,
    sweep_id,
)
from synstand.sweep.spec import Spec, load_spec

LABELS: list[str] = list(_core.LABEL_NAMES)
STRATEGIES: list[str] = list(_core.STRATEGY_NAMES)
FALL_DIRECTIONS: list[str] = list(_core.FALL_DIRECTIONS)
METRICS: list[str] = list(_core.METRIC_NAMES)
LABEL_DTYPE = pl.Enum(LABELS)
STRATEGY_DTYPE = pl.Enum(STRATEGIES)
FALL_DTYPE = pl.Enum(FALL_DIRECTIONS)
DEFAULT_CHUNK_SIZE = 512
#: The libraries versions.json lists.
VERSION_DISTRIBUTIONS = ("polars", "numpy", "scipy")


def part_path(out: Path, chunk: int) -> Path:
    """parts/part-NNNNNN.parquet of chunk `chunk`."""
    return out / "parts" / f"part-{chunk:06d}.parquet"


def traj_path(out: Path, chunk: int) -> Path:
    """trajectories/traj-NNNNNN.parquet of chunk `chunk`."""
    return out / "trajectories" / f"traj-{chunk:06d}.parquet"


def results_frame(result: Mapping[str, Any], paths: list[str], chunk: int) -> pl.DataFrame:
    """A chunk's results as the parts' table (point index, axes, outcome, metrics, run id)."""
    vals = result["values"]
    metrics = result["metrics"]
    cols: list[pl.Series] = [pl.Series("point_index", result["point_index"], dtype=pl.UInt64)]
    cols += [pl.Series(p, vals[:, i], dtype=pl.Float64) for i, p in enumerate(paths)]
    cols += [
        pl.Series("label", np.array(LABELS)[result["label"]], dtype=LABEL_DTYPE),
        pl.Series("strategy", np.array(STRATEGIES)[result["strategy"]], dtype=STRATEGY_DTYPE),
        pl.Series("stays_up", result["stays_up"], dtype=pl.Boolean),
        pl.Series("fall_direction", np.array(FALL_DIRECTIONS)[result["fall_direction"]], dtype=FALL_DTYPE),
    ]
    cols += [pl.Series(n, metrics[:, i], dtype=pl.Float64) for i, n in enumerate(METRICS)]
    cols += [
        pl.Series("run_id", result["run_id"], dtype=pl.String),
        pl.Series("chunk", np.full(len(result["point_index"]), chunk, dtype=np.uint32), dtype=pl.UInt32),
    ]
    return pl.DataFrame(cols)


def traj_frame(tr: Mapping[str, Any]) -> pl.DataFrame:
    """Trajectories as the trajectories' table: point index, t_s, q_*_rad, com_*_m."""
    q, com = tr["q"], tr["com"]
    cols = {"point_index": pl.Series(tr["point_index"], dtype=pl.UInt64), "t_s": tr["t"]}
    for i, j in enumerate(_core.JOINT_NAMES):
        cols[f"q_{j}_rad"] = q[:, i]
    cols["com_x_m"] = com[:, 0]
    cols["com_y_m"] = com[:, 1]
    return pl.DataFrame(cols)


def write_part(out: Path, chunk: int, df: pl.DataFrame) -> None:
    """A chunk's summary rows → parts/part-NNNNNN.parquet, atomically (its presence marks the chunk done)."""
    atomic_write(part_path(out, chunk), lambda p: df.write_parquet(p))


def write_trajectories(out: Path, chunk: int, tf: pl.DataFrame) -> None:
    """A chunk's selected trajectories → trajectories/traj-NNNNNN.parquet, atomically."""
    atomic_write(traj_path(out, chunk), lambda p: tf.write_parquet(p))


class DirectoryLock:
    """An exclusive lock on the directory for the run (released by the OS on kill -9)."""

    def __init__(self, out: Path):
        self.path = out / ".lock"
        self.fd: int | None = None

    def __enter__(self) -> DirectoryLock:
        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self.fd)
            raise SweepDirError(
                f"{self.path.parent}: another synstand sweep is writing into this directory"
            ) from None
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.fd is not None:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)


#: What `prepare` writes before sweep.json (which it writes last): a directory holding only
#: these (e.g. after a kill during set-up) is ours and is set up afresh.
_SETUP_NAMES = {".lock", "spec.toml", "plan.json", "model.json", "versions.json", "parts", "trajectories"}


def is_foreign(out: Path) -> bool:
    """A directory that holds something other than an unfinished set-up of ours."""
    if not out.is_dir():
        return out.exists()
    for f in out.iterdir():
        if f.name in _SETUP_NAMES and (
            not f.is_dir() or not any(x for x in f.iterdir() if not x.name.endswith(".tmp"))
        ):
            continue
        if f.name.startswith(".") and f.name.endswith(".tmp"):
            continue
        return True
    return False


def prepare(spec: Spec, out: str | Path, chunk_size: int | None = None) -> tuple[dict, dict, Model]:
    """Create DIR (or check that it holds this same sweep). Returns (plan, manifest, model)."""
    out = Path(out)
    model = spec.model()
    plan = make_plan(spec, model)
    sid = sweep_id(plan)
    manifest_path = out / "sweep.json"
    if manifest_path.exists():
        try:
            manifest = json.loads(manifest_path.read_text())
            old_plan = json.loads((out / "plan.json").read_text())
        except (OSError, ValueError) as e:
            raise SweepDirError(
                f"{out}: unreadable sweep.json/plan.json ({e}); not a synstand sweep directory?"
            ) from None
        if manifest.get("sweep_id") != sid:
            raise SweepDirError(
                f"{out} holds a different sweep ('{manifest.get('name')}', "
                f"{manifest.get('n_points')} points): "
                f"{differences(old_plan, plan)} differ. Use another --out directory, or delete "
                f"{out} to start over"
            )
        stored = manifest["chunk_size"]
        if chunk_size is not None and chunk_size != stored:
            raise SweepDirError(
                f"{out} was written with chunk size {stored}: resume with --chunk-size {stored} (or omit it)"
            )
        return old_plan, manifest, model
    if is_foreign(out):
        raise SweepDirError(
            f"{out} exists and is not a synstand sweep directory (no sweep.json): choose an "
            "empty or new directory"
        )
    cs = chunk_size or spec.chunk_size or DEFAULT_CHUNK_SIZE
    if cs < 1:
        raise SynstandError(f"chunk size {cs} is out of range: allowed ≥ 1")
    n = spec.n_points
    manifest = {
        "format": FORMAT_VERSION,
        "name": spec.name,
        "sweep_id": sid,
        "n_points": n,
        "chunk_size": cs,
        "n_chunks": -(-n // cs),
        "axes": spec.axis_paths,
        "duration_s": spec.duration_s,
        "engine_version": _core.ENGINE_VERSION,
        "model_digest": plan["model_digest"],
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    (out / "parts").mkdir(parents=True, exist_ok=True)
    (out / "trajectories").mkdir(exist_ok=True)
    write_text(out / "spec.toml", spec.text)
    write_json(out / "plan.json", plan)
    write_json(out / "model.json", model_record(model, plan))
    write_json(out / "versions.json", versions(*VERSION_DISTRIBUTIONS, with_platform=True))
    write_json(manifest_path, manifest)  # last: its presence means the directory is set up
    return plan, manifest, model


def clean_temps(out: Path) -> int:
    """Remove temporary files left by an interrupted run; returns how many."""
    n = 0
    for d in (out / "parts", out / "trajectories"):
        if d.is_dir():
            for f in d.glob(".*.tmp"):
                f.unlink(missing_ok=True)
                n += 1
    return n


def done_chunks(out: str | Path, n_chunks: int) -> set[int]:
    """The chunks whose part is stored."""
    out = Path(out)
    return {c for c in range(n_chunks) if part_path(out, c).exists()}


def read_manifest(d: Path) -> dict:
    """sweep.json of `d` (an error naming `d` if it is not a sweep directory)."""
    try:
        return json.loads((d / "sweep.json").read_text())
    except FileNotFoundError:
        raise SweepDirError(f"{d}: not a synstand sweep directory (no sweep.json)") from None
    except ValueError as e:
        raise SweepDirError(f"{d}/sweep.json: unreadable ({e})") from None


def info(dir: str | Path) -> dict[str, Any]:
    """The manifest plus progress: chunks done / missing."""
    d = Path(dir)
    m = read_manifest(d)
    done = done_chunks(d, m["n_chunks"])
    return m | {
        "chunks_done": len(done),
        "complete": len(done) == m["n_chunks"],
        "missing_chunks": sorted(set(range(m["n_chunks"])) - done),
    }


def _scan(
    dir: str | Path, folder: str, pattern: str, sort: tuple[str, ...], missing: str, lazy: bool
) -> pl.DataFrame | pl.LazyFrame:
    """The parquet files `folder/pattern` of a sweep directory, sorted by `sort`; `missing` (with the
    directory in front) is the error when there are none."""
    d = Path(dir)
    read_manifest(d)
    files = sorted((d / folder).glob(pattern))
    if not files:
        raise SweepDirError(f"{d}: {missing}")
    lf = pl.scan_parquet(files).sort(*sort)
    return lf if lazy else lf.collect()


@overload
def load(dir: str | Path, lazy: Literal[False] = False) -> pl.DataFrame: ...
@overload
def load(dir: str | Path, lazy: Literal[True]) -> pl.LazyFrame: ...
def load(dir: str | Path, lazy: bool = False) -> pl.DataFrame | pl.LazyFrame:
    """The sweep's summary rows (one per finished point), ordered by point index."""
    return _scan(
        dir,
        "parts",
        "part-*.parquet",
        ("point_index",),
        f"no finished chunks yet (run `synstand sweep SPEC --out {Path(dir)}`)",
        lazy,
    )


@overload
def load_trajectories(dir: str | Path, lazy: Literal[False] = False) -> pl.DataFrame: ...
@overload
def load_trajectories(dir: str | Path, lazy: Literal[True]) -> pl.LazyFrame: ...
def load_trajectories(dir: str | Path, lazy: bool = False) -> pl.DataFrame | pl.LazyFrame:
    """Downsampled trajectories of the selected points: point_index, t_s, q_*_rad, com_*_m."""
    return _scan(
        dir,
        "trajectories",
        "traj-*.parquet",
        ("point_index", "t_s"),
        "no trajectories stored (select points in the spec's [trajectories] table)",
        lazy,
    )


def base_model(dir: str | Path) -> Model:
    """The sweep's base model (model file + [set]); raises if it changed since the sweep."""
    d = Path(dir)
    read_manifest(d)
    return model_from_plan(json.loads((d / "plan.json").read_text()))


def point_model(dir: str | Path, point_index: int) -> Model:
    """The exact model of one sweep point (re-simulate it with `synstand.simulate(m,
    duration_s=sweep duration)` to get its row back, bit for bit)."""
    d = Path(dir)
    read_manifest(d)
    plan = json.loads((d / "plan.json").read_text())
    return Model(engine_from_plan(plan, 1).model_at(int(point_index)))


def nominal_values(dir: str | Path) -> dict[str, float]:
    """Each axis's value in the base model (the paper's 'other parameters nominal')."""
    d = Path(dir)
    m = read_manifest(d)
    params = json.loads((d / "model.json").read_text())["params"]
    return {a: params[a] for a in m["axes"] if a in params}


@dataclass
class Results:
    """A folder of sweep results, as `synstand record` re-simulates them: its summary rows, the base
    model, the swept parameters, the run duration and the sweep's name."""

    rows: pl.DataFrame
    base_model: Model
    axes: list[str]
    duration_s: float
    name: str


def _loose_rows(d: Path) -> pl.DataFrame:
    files = sorted(
        p for p in d.rglob("*.parquet") if not any(part.startswith(".") for part in p.relative_to(d).parts)
    )
    if not files:
        raise OSError(f"{d}: no sweep results (no sweep.json and no parquet files)")
    df = pl.concat([pl.read_parquet(f) for f in files], how="diagonal_relaxed")
    return df.sort("point_index") if "point_index" in df.columns else df


def read_results(dir: str | Path) -> Results:
    """The results of a sweep directory (sweep.json: `load`, `base_model`, the manifest's axes and
    duration; the base model is digest-checked), or of any folder of parquet files with the same
    columns (hidden and temporary files skipped; a spec.toml beside them, if any, gives the base
    model, axes, duration and name; else the default model and the columns named like its
    parameters)."""
    d = Path(dir)
    if (d / "sweep.json").is_file():
        df = load(d)
        rows = df.collect() if isinstance(df, pl.LazyFrame) else df
        if rows.height == 0:
            raise ValueError(f"{d}: the sweep has no rows")
        m = read_manifest(d)
        model = base_model(d)
        axes = [a for a in m.get("axes") or [] if a in rows.columns]
        dur = m.get("duration_s")
        duration = float(dur) if isinstance(dur, (int, float)) else model.get("simulation.duration_s")
        return Results(rows, model, axes, duration, str(m.get("name", d.name)))
    rows = _loose_rows(d)
    if rows.height == 0:
        raise ValueError(f"{d}: the sweep has no rows")
    spec = load_spec(d / "spec.toml") if (d / "spec.toml").is_file() else None
    model = spec.model() if spec is not None else Model.default()
    axes = [a for a in spec.axis_paths if a in rows.columns] if spec is not None else []
    if not axes:
        known = {p[0] for p in model.params()} | {c[0] for c in model.choices()}
        axes = [c for c in rows.columns if c in known]
    duration = (
        spec.duration_s
        if spec is not None and spec.duration_s is not None
        else model.get("simulation.duration_s")
    )
    return Results(rows, model, axes, float(duration), spec.name if spec is not None else d.name)
