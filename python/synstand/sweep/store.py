"""The sweep directory: the one reader and writer of its files.

Output directory::

    DIR/sweep.json      identity (points, model digest, engine version), chunking, progress facts
    DIR/plan.json       everything needed to rebuild the engine (read by Dask workers too)
    DIR/spec.toml       the spec as given
    DIR/model.json      the base model: name, digest, sources, choices, every parameter value
    DIR/versions.json   synstand / engine / polars / numpy / scipy / python versions
    DIR/parts/part-NNNNNN.parquet          one summary row per point, one file per chunk
    DIR/trajectories/traj-NNNNNN.parquet   the selected points' trajectories of that chunk
    DIR/entries/part-NNNNNN.json           that chunk's manifest entry: sweep id, point range,
                                           row counts, size and sha256 of both files

Every file is written to a hidden temporary name in its own folder, fsynced and renamed:
a part is either complete or absent, so an interrupted run (Ctrl-C, kill -9) resumes by
running the chunks whose part is missing. A chunk's entry is written before its part: a resumed
run re-runs, and `load` refuses (naming the file), a part that does not match its entry
(damaged, copied over another, from another sweep).
"""

from __future__ import annotations

import fcntl  # POSIX only (Linux, macOS): the writer lock of a sweep folder (pyproject classifiers)
import itertools
import json
import os
import re
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, overload

import numpy as np
import polars as pl

from synstand import _core
from synstand._util.atomic import atomic_write, write_json, write_text
from synstand._util.files import sha256_file
from synstand._util.provenance import versions
from synstand.errors import SweepDirError, SynstandError
from synstand.model import Model
from synstand.sweep import adaptive
from synstand.sweep.plan import (
    FORMAT_VERSION,
    differences,
    engine_from_plan,
    is_adaptive,
    make_plan,
    model_from_plan,
    model_record,
    sweep_id,
)
from synstand.sweep.spec import Spec, load_spec

LABELS: list[str] = list(_core.LABEL_NAMES)
STRATEGIES: list[str] = list(_core.STRATEGY_NAMES)
FALL_DIRECTIONS: list[str] = list(_core.FALL_DIRECTIONS)
STOP_REASONS: list[str] = list(_core.STOP_REASONS)
METRICS: list[str] = list(_core.METRIC_NAMES)
LABEL_DTYPE = pl.Enum(LABELS)
STRATEGY_DTYPE = pl.Enum(STRATEGIES)
FALL_DTYPE = pl.Enum(FALL_DIRECTIONS)
STOP_DTYPE = pl.Enum(STOP_REASONS)
DEFAULT_CHUNK_SIZE = 512
#: An adaptive map's summary, written when it is complete.
ADAPTIVE_REPORT = "adaptive.json"
#: The libraries versions.json lists.
VERSION_DISTRIBUTIONS = ("polars", "numpy", "scipy")


_PART_NAME = re.compile(r"part-(\d{6,})\.parquet")
#: The most missing chunks `info` lists (it counts them all).
MAX_LISTED_CHUNKS = 10_000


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
    stop = np.array(STOP_REASONS)[result["stop_reason"]]
    # Issue 15: why and when the run ended. A run stopped at success did not follow the body
    # (the spec does not ask for stays_up): its stays_up is unknown, stored as null.
    unknown = stop == "success"
    if unknown.any():
        cols[len(paths) + 3] = pl.Series(
            "stays_up", np.where(unknown, None, result["stays_up"]), dtype=pl.Boolean
        )
    cols += [
        pl.Series("stop_reason", stop, dtype=STOP_DTYPE),
        pl.Series("stop_time_s", metrics[:, METRICS.index("end_time_s")], dtype=pl.Float64),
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


def entry_path(out: Path, chunk: int) -> Path:
    """entries/part-NNNNNN.json: chunk `chunk`'s manifest entry (sweep id, point range, row
    count, size and sha256 of its part and trajectories files)."""
    return out / "entries" / f"part-{chunk:06d}.json"


def _file_facts(path: Path, rows: int) -> dict[str, Any]:
    return {"rows": rows, "bytes": path.stat().st_size, "sha256": sha256_file(path)}


def write_chunk(
    out: Path,
    chunk: int,
    sweep_id: str,
    points: tuple[int, int] | None,
    df: pl.DataFrame,
    tf: pl.DataFrame | None,
) -> None:
    """A chunk's files, each atomically: its trajectories (if any), then its manifest entry
    (with both files' hashes), then its part, whose presence marks the chunk done. `points`: the
    chunk's point range, or None for an adaptive map's chunk (its points are any indices the
    schedule gives it; the part's hash pins them)."""
    entry: dict[str, Any] = {
        "sweep_id": sweep_id,
        "chunk": chunk,
        "points": None if points is None else list(points),
    }
    entry["trajectories"] = None

    def traj(p: Path) -> None:
        tf.write_parquet(p)  # type: ignore[union-attr]
        entry["trajectories"] = _file_facts(p, tf.height)  # type: ignore[union-attr]

    def part(p: Path) -> None:
        df.write_parquet(p)
        entry["part"] = _file_facts(p, df.height)
        write_json(entry_path(out, chunk), entry)

    entry_path(out, chunk).parent.mkdir(exist_ok=True)  # (a folder of an older synstand has none)
    if tf is not None:
        atomic_write(traj_path(out, chunk), traj)
    atomic_write(part_path(out, chunk), part)


def chunk_points(manifest: Mapping[str, Any], chunk: int) -> tuple[int, int]:
    """The point range [start, end) of chunk `chunk`."""
    cs, n = manifest["chunk_size"], manifest["n_points"]
    return chunk * cs, min((chunk + 1) * cs, n)


def _facts_differ(path: Path, facts: Mapping[str, Any] | None) -> str | None:
    if facts is None:
        return f"{path.name} is not in the chunk's manifest entry" if path.exists() else None
    if not path.is_file():
        return f"{path.name} is missing"
    if path.stat().st_size != facts.get("bytes") or sha256_file(path) != facts.get("sha256"):
        return f"{path.name}'s content differs from the one written (damaged or replaced)"
    return None


def check_chunk(out: Path, manifest: Mapping[str, Any], chunk: int) -> str | None:
    """What is wrong with a stored chunk, in words (None: it is the one this sweep wrote).

    With a manifest entry (entries/part-NNNNNN.json): the entry is this sweep's and this chunk's,
    and the part's and trajectories' sizes and sha256 are those recorded. A sweep folder written
    before entries existed (its sweep.json has no "part_entries") has no hashes: its parts are
    checked by their content (readable, the chunk's point range exactly)."""
    adaptive = manifest.get("design", {}).get("kind") == "adaptive"
    start, end = chunk_points(manifest, chunk)
    part = part_path(out, chunk)
    try:
        entry = json.loads(entry_path(out, chunk).read_text())
    except FileNotFoundError:
        if manifest.get("part_entries"):
            return "it has no manifest entry (not written by this sweep)"
        return _check_by_content(part, chunk, start, end)
    except (OSError, ValueError):
        return f"its manifest entry {entry_path(out, chunk).name} is unreadable"
    if not isinstance(entry, dict) or entry.get("sweep_id") != manifest["sweep_id"]:
        return "its manifest entry is of another sweep"
    part_facts = entry.get("part")
    if adaptive:  # the schedule, not a range, gives the chunk's points (replayed at resume)
        if entry.get("chunk") != chunk or entry.get("points") is not None or not isinstance(part_facts, dict):
            return f"its manifest entry is not chunk {chunk}'s of this adaptive map"
        return _facts_differ(part, part_facts)
    if entry.get("chunk") != chunk or entry.get("points") != [start, end]:
        return f"its manifest entry is of points {entry.get('points')}, not chunk {chunk}'s [{start}, {end})"
    if not isinstance(part_facts, dict) or part_facts.get("rows") != end - start:
        return "its manifest entry records the wrong row count"
    return _facts_differ(part, part_facts) or _facts_differ(traj_path(out, chunk), entry.get("trajectories"))


def _check_by_content(part: Path, chunk: int, start: int, end: int) -> str | None:
    try:
        idx = pl.read_parquet(part, columns=["point_index"])["point_index"]
    except Exception as e:  # polars raises several classes for a damaged file
        return f"unreadable ({type(e).__name__})"
    if idx.len() != end - start or not idx.equals(pl.Series("point_index", range(start, end), pl.UInt64)):
        return f"it does not hold exactly chunk {chunk}'s points [{start}, {end})"
    return None


def damaged_chunks(out: Path, manifest: Mapping[str, Any], chunks: set[int]) -> dict[int, str]:
    """{chunk: what is wrong} of the stored `chunks` that `check_chunk` refuses."""
    found = {}
    for c in sorted(chunks):
        problem = check_chunk(out, manifest, c)
        if problem is not None:
            found[c] = problem
    return found


def set_aside(out: Path, chunk: int) -> list[Path]:
    """Rename a refused chunk's files to *.refused (kept, never read again); their new paths."""
    moved = []
    for p in (part_path(out, chunk), traj_path(out, chunk), entry_path(out, chunk)):
        if p.exists():
            q = p.with_name(p.name + ".refused")
            os.replace(p, q)
            moved.append(q)
    return moved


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
_SETUP_NAMES = {
    ".lock",
    "spec.toml",
    "plan.json",
    "model.json",
    "versions.json",
    "parts",
    "trajectories",
    "entries",
}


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
    adaptive = is_adaptive(plan)
    manifest = {
        "format": FORMAT_VERSION,
        "name": spec.name,
        "sweep_id": sid,
        "n_points": n,
        "chunk_size": cs,
        # An adaptive map's chunks are known once it has run (adaptive.json then says).
        "n_chunks": 0 if adaptive else -(-n // cs),
        "axes": spec.axis_paths,
        "duration_s": spec.duration_s,
        "engine_version": _core.ENGINE_VERSION,
        "model_digest": plan["model_digest"],
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        # Every part has a manifest entry entries/part-NNNNNN.json (point range, rows, sha256).
        "part_entries": 1,
    } | ({"design": plan["design"]} if adaptive else {})
    (out / "parts").mkdir(parents=True, exist_ok=True)
    (out / "trajectories").mkdir(exist_ok=True)
    (out / "entries").mkdir(exist_ok=True)
    write_text(out / "spec.toml", spec.text)
    write_json(out / "plan.json", plan)
    write_json(out / "model.json", model_record(model, plan))
    write_json(out / "versions.json", versions(*VERSION_DISTRIBUTIONS, with_platform=True))
    write_json(manifest_path, manifest)  # last: its presence means the directory is set up
    return plan, manifest, model


def clean_temps(out: Path) -> int:
    """Remove temporary files left by an interrupted run; returns how many."""
    n = 0
    for d in (out / "parts", out / "trajectories", out / "entries"):
        if d.is_dir():
            for f in d.glob(".*.tmp"):
                f.unlink(missing_ok=True)
                n += 1
    return n


def done_chunks(out: str | Path, n_chunks: int) -> set[int]:
    """The chunks whose part is stored (from the parts folder's listing: a sweep of 10⁹ chunks
    with a few done costs a few names, not 10⁹ look-ups)."""
    parts = Path(out) / "parts"
    if not parts.is_dir():
        return set()
    done = set()
    for f in os.scandir(parts):
        m = _PART_NAME.fullmatch(f.name)
        if m and int(m[1]) < n_chunks and f.name == part_path(Path(out), int(m[1])).name:
            done.add(int(m[1]))
    return done


def read_manifest(d: Path) -> dict:
    """sweep.json of `d` (an error naming `d` if it is not a sweep directory)."""
    try:
        return json.loads((d / "sweep.json").read_text())
    except FileNotFoundError:
        raise SweepDirError(f"{d}: not a synstand sweep directory (no sweep.json)") from None
    except ValueError as e:
        raise SweepDirError(f"{d}/sweep.json: unreadable ({e})") from None


def missing_chunks(n_chunks: int, done: set[int]) -> Iterator[int]:
    """The chunks not in `done`, in order, lazily."""
    return (c for c in range(n_chunks) if c not in done)


def info(dir: str | Path) -> dict[str, Any]:
    """The manifest plus progress: chunks done, how many are missing (`n_missing_chunks`) and
    which (`missing_chunks`: all of them, or the first `MAX_LISTED_CHUNKS` of a larger sweep)."""
    d = Path(dir)
    m = read_manifest(d)
    if m.get("design", {}).get("kind") == "adaptive":
        # Its chunks are numbered as they are scheduled; adaptive.json marks it complete.
        report = d / ADAPTIVE_REPORT
        n_parts = len(list((d / "parts").glob("part-*.parquet")))
        if report.is_file():
            return m | json.loads(report.read_text()) | {"chunks_done": n_parts, "missing_chunks": []}
        return m | {"n_chunks": n_parts, "chunks_done": n_parts, "complete": False, "missing_chunks": []}
    done = done_chunks(d, m["n_chunks"])
    return m | {
        "chunks_done": len(done),
        "complete": len(done) == m["n_chunks"],
        "n_missing_chunks": m["n_chunks"] - len(done),
        "missing_chunks": list(itertools.islice(missing_chunks(m["n_chunks"], done), MAX_LISTED_CHUNKS)),
    }


def _scan(
    dir: str | Path, folder: str, pattern: str, sort: tuple[str, ...], missing: str, lazy: bool
) -> pl.DataFrame | pl.LazyFrame:
    """The parquet files `folder/pattern` of a sweep directory, sorted by `sort`; `missing` (with the
    directory in front) is the error when there are none."""
    d = Path(dir)
    manifest = read_manifest(d)
    files = sorted((d / folder).glob(pattern))
    if not files:
        raise SweepDirError(f"{d}: {missing}")
    _verify(d, manifest, files)
    lf = pl.scan_parquet(files).sort(*sort)
    if lazy:
        return lf
    try:
        return lf.collect()
    except Exception as e:  # a file changed after it was verified, or polars cannot read it
        raise SweepDirError(f"{d}: cannot read its {folder} ({str(e).splitlines()[0]})") from None


def _verify(d: Path, manifest: Mapping[str, Any], files: list[Path]) -> None:
    """Refuse (naming it) the first stored file whose chunk `check_chunk` refuses."""
    n_chunks = manifest["n_chunks"]
    adaptive = manifest.get("design", {}).get("kind") == "adaptive"  # its chunk count grows as it runs
    for f in files:
        m = re.fullmatch(r"(?:part|traj)-(\d{6,})\.parquet", f.name)
        chunk = int(m[1]) if m else -1
        if chunk < 0 or (not adaptive and chunk >= n_chunks):
            raise SweepDirError(
                f"{f}: not a part of this sweep (it has chunks 0..{n_chunks - 1}); move it out of {d}"
            )
        if f.parent.name == "trajectories" and not part_path(d, chunk).exists():
            continue  # the chunk is unfinished: its part is not written yet
        problem = check_chunk(d, manifest, chunk)
        if problem is not None:
            raise SweepDirError(
                f"{part_path(d, chunk)}: damaged or foreign sweep part: {problem}; re-run `synstand sweep "
                f"SPEC --out {d}` to recompute it (the refused files are kept as *.refused)"
            )


@overload
def load(dir: str | Path, lazy: Literal[False] = False) -> pl.DataFrame: ...
@overload
def load(dir: str | Path, lazy: Literal[True]) -> pl.LazyFrame: ...
def load(dir: str | Path, lazy: bool = False) -> pl.DataFrame | pl.LazyFrame:
    """The sweep's summary rows (one per finished point), ordered by point index. An adaptive
    map's points near a boundary ran twice when screened: its row at the model's step is kept
    (the screened one stays in its part file)."""
    d = Path(dir)
    if read_manifest(d).get("design", {}).get("kind") == "adaptive":
        lf = _scan(d, "parts", "part-*.parquet", ("point_index", "step_s"), "no finished chunks yet", True)
        assert isinstance(lf, pl.LazyFrame)
        lf = lf.unique("point_index", keep="first", maintain_order=True)
        return lf if lazy else lf.collect()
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


def load_filled(dir: str | Path) -> pl.DataFrame:
    """An adaptive map on its whole fine grid: every point's axis values and outcome class
    (label, strategy, stays_up), `filled` where the class comes from the corners of the
    uniform cell holding the point rather than from a run of its own (issue 15)."""
    d = Path(dir)
    plan = json.loads((d / "plan.json").read_text())
    if not is_adaptive(plan):
        raise SynstandError(f"{d}: not an adaptive map (its plan has no adaptive design)")
    rows = load(d)
    assert isinstance(rows, pl.DataFrame)
    shape = tuple(len(b["values"]) for b in plan["blocks"])
    lat = adaptive.Lattice.for_grid(shape, int(plan["design"]["coarse_step"]))
    cls = np.full(shape, adaptive.UNKNOWN, dtype=np.int64)
    cls.reshape(-1)[rows["point_index"].to_numpy().astype(np.int64)] = adaptive.class_codes(rows)
    full = adaptive.fill(lat, cls, int(plan["design"].get("rule", 1))).reshape(-1)
    if (full == adaptive.UNKNOWN).any():
        raise SynstandError(f"{d}: the adaptive map is incomplete (resume it with `synstand sweep`)")
    ran = np.zeros(full.size, dtype=bool)
    ran[rows["point_index"].to_numpy().astype(np.int64)] = True
    idx = np.unravel_index(np.arange(full.size), shape)
    cols: list[pl.Series] = [pl.Series("point_index", np.arange(full.size, dtype=np.uint64))]
    for b, i in zip(plan["blocks"], idx):
        cols.append(pl.Series(b["paths"][0], np.asarray(b["values"], dtype=np.float64).reshape(-1)[i]))
    up = full % 2 == 1
    stays = pl.Series("stays_up", up, dtype=pl.Boolean)
    if rows["stays_up"].null_count() == rows.height:
        stays = pl.Series("stays_up", [None] * full.size, dtype=pl.Boolean)
    cols += [
        pl.Series("label", np.array(LABELS)[full // 8], dtype=LABEL_DTYPE),
        pl.Series("strategy", np.array(STRATEGIES)[(full // 2) % 4], dtype=STRATEGY_DTYPE),
        stays,
        pl.Series("filled", ~ran),
    ]
    return pl.DataFrame(cols)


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
