"""Running a sweep: its chunks on the local rayon pool or as Dask distributed tasks, resumably
(one parquet part per chunk, written by `synstand.sweep.store`), and a run-time estimate."""

from __future__ import annotations

import itertools
import json
import logging
import os
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from synstand import _core
from synstand._util.atomic import write_json
from synstand.errors import SweepDirError, SynstandError
from synstand.extras import require
from synstand.sweep import adaptive, store
from synstand.sweep.plan import engine_from_plan, is_adaptive, screen_engine_from_plan
from synstand.sweep.plan import sweep_id as plan_id
from synstand.sweep.spec import MAX_SWEEP_POINTS, Spec, load_spec
from synstand.sweep.store import (
    LABELS,
    DirectoryLock,
    clean_temps,
    done_chunks,
    is_foreign,
    missing_chunks,
    part_path,
    results_frame,
    traj_frame,
)

#: The most Dask chunk tasks submitted at a time (more are submitted as these finish).
_DASK_WINDOW = 256


def _traj_selected(plan: Mapping[str, Any], start: int, end: int) -> np.ndarray:
    sel = [p for p in plan["traj_points"] if start <= p < end]
    every = plan["traj_every"]
    if every:
        first = -(-start // every) * every
        sel.extend(range(first, end, every))
    return np.array(sorted(set(sel)), dtype=np.uint64)


def default_threads() -> int:
    """The CPUs this process may run on."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    return min(n, _core.MAX_THREADS)


def check_threads(threads: int) -> int:
    """`threads` if it is an int in 1..=`synstand._core.MAX_THREADS`, else a SynstandError."""
    if isinstance(threads, bool) or not isinstance(threads, int) or not 1 <= threads <= _core.MAX_THREADS:
        raise SynstandError(
            f"threads = {threads!r} is out of range: allowed an int in 1..={_core.MAX_THREADS}"
        )
    return threads


def _run_chunk(
    engine: _core.SweepEngine,
    plan: Mapping[str, Any],
    sweep_id: str,
    out: Path,
    chunk: int,
    chunk_size: int,
    live: Callable[[int], Any] | None = None,
) -> pl.DataFrame:
    """Run one chunk and write its files (trajectories, manifest entry, then the part that marks
    it done). `live(points done in this chunk)` is called while the chunk runs."""
    start = chunk * chunk_size
    end = min(start + chunk_size, engine.n_points)
    sel = _traj_selected(plan, start, end)
    tf = traj_frame(engine.trajectories(sel, int(plan["traj_stride"]))) if len(sel) else None
    df = results_frame(engine.run(start, end, live), engine.axis_paths, chunk)
    store.write_chunk(out, chunk, sweep_id, (start, end), df, tf)
    return df


# Dask worker side: one engine per (directory, sweep id) per worker process.
_WORKER_ENGINES: dict[tuple[str, str], tuple[_core.SweepEngine, dict]] = {}


def _dask_chunk_task(out_dir: str, sweep_id: str, chunk: int, chunk_size: int) -> dict[str, int]:
    """A Dask task: run one chunk from the directory's plan and write its part."""
    try:
        return _dask_chunk(out_dir, sweep_id, chunk, chunk_size)
    except SynstandError as e:  # the extension's exception class does not unpickle on the client
        raise ValueError(f"chunk {chunk}: {e}") from None


def _dask_chunk(out_dir: str, sweep_id: str, chunk: int, chunk_size: int) -> dict[str, int]:
    key = (out_dir, sweep_id)
    if key not in _WORKER_ENGINES:
        out = Path(out_dir)
        plan = json.loads((out / "plan.json").read_text())
        if plan_id(plan) != sweep_id:
            raise SweepDirError(f"{out_dir}: plan.json does not match sweep {sweep_id[:12]}…")
        _WORKER_ENGINES[key] = (engine_from_plan(plan, 1), plan)
    engine, plan = _WORKER_ENGINES[key]
    df = _run_chunk(engine, plan, sweep_id, Path(out_dir), chunk, chunk_size)
    return _counts(df)


def _counts(df: pl.DataFrame) -> dict[str, int]:
    c = {k: 0 for k in LABELS}
    for lab, n in df.group_by("label").len().iter_rows():
        c[lab] = n
    c["_points"] = df.height
    return c


@dataclass
class RunReport:
    """What one `run` did: points and chunks, time, label counts, threads, backend."""

    out: Path
    name: str
    n_points: int
    n_chunks: int
    chunks_done_before: int
    chunks_run: int
    points_run: int
    elapsed_s: float
    label_counts: dict[str, int]
    threads: int
    backend: str
    #: {chunk: what was wrong} of stored chunks refused at the start (and re-run).
    refused_chunks: dict[int, str] = field(default_factory=dict)

    @property
    def points_per_s(self) -> float:
        """Points simulated per second in this run."""
        return self.points_run / self.elapsed_s if self.elapsed_s > 0 else float("nan")


def run(
    spec: Spec | str | Path,
    out: str | Path,
    threads: int | None = None,
    chunk_size: int | None = None,
    dask: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    max_chunks: int | None = None,
    allow_large: bool = False,
) -> RunReport:
    """Run (or resume) a sweep into DIR. `progress(points_done, points_total)`: after each chunk
    (and, locally, every 50 ms while a chunk runs; those counts include points not yet stored).

    `dask`: None (local rayon pool), "local:N" (a LocalCluster of N one-thread worker
    processes) or a scheduler address. `max_chunks`: stop after that many chunks (testing).
    `allow_large`: run a sweep of more than `MAX_SWEEP_POINTS` points (chunk by chunk; its
    points' models are then validated as their chunk runs, not all before the first).
    """
    if not isinstance(spec, Spec):
        spec = load_spec(spec)
    n_points = spec.check_size(allow_large)
    out = Path(out)
    threads = check_threads(threads or default_threads())
    if chunk_size is not None and (
        isinstance(chunk_size, bool)
        or not isinstance(chunk_size, int)
        or not 1 <= chunk_size <= _core.MAX_POINTS_PER_CALL
    ):
        raise SynstandError(
            f"chunk_size = {chunk_size!r} is out of range: allowed an int in 1..={_core.MAX_POINTS_PER_CALL}"
        )
    if out.exists() and not (out / "sweep.json").exists() and is_foreign(out):
        raise SweepDirError(
            f"{out} exists and is not a synstand sweep directory (no sweep.json): choose an "
            "empty or new directory"
        )
    out.mkdir(parents=True, exist_ok=True)
    with DirectoryLock(out):
        plan, manifest, _ = store.prepare(spec, out, chunk_size)
        clean_temps(out)
        cs, nc, n = manifest["chunk_size"], manifest["n_chunks"], manifest["n_points"]
        done = done_chunks(out, nc)
        refused = store.damaged_chunks(out, manifest, done)
        for c in refused:  # re-run below; its files are kept aside (*.refused)
            store.set_aside(out, c)
            done.discard(c)
        todo: Iterable[int] = missing_chunks(nc, done)
        if max_chunks is not None:
            todo = itertools.islice(todo, max_chunks)
        done_points = sum(min(cs, n - c * cs) for c in done)
        if progress:
            progress(done_points, n)
        if is_adaptive(plan):
            return _run_adaptive(plan, manifest, out, threads, progress)
        counts = {k: 0 for k in LABELS}
        t0 = time.perf_counter()
        points_run = 0
        # Every point's model is valid, and (resuming) the engine still reproduces what is stored.
        engine = engine_from_plan(plan, threads if dask is None else 1)
        if n_points <= MAX_SWEEP_POINTS:
            engine.check()
        todo = iter(todo)
        first = next(todo, None)
        if first is not None:
            todo = itertools.chain([first], todo)
            if done:
                _check_reproduces(engine, out, min(done), cs)
        chunks_run = 0
        if dask is None:
            backend = f"local, {threads} thread{'s' if threads > 1 else ''}"
            for c in todo:
                chunks_run += 1
                live = (lambda k, base=done_points + points_run: progress(base + k, n)) if progress else None
                df = _run_chunk(engine, plan, manifest["sweep_id"], out, c, cs, live)
                for k, v in _counts(df).items():
                    if k != "_points":
                        counts[k] += v
                points_run += df.height
                if progress:
                    progress(done_points + points_run, n)
        else:
            backend, chunks_run, points_run = _run_dask(
                dask, plan, manifest, out, todo, counts, lambda k: progress and progress(done_points + k, n)
            )
        elapsed = time.perf_counter() - t0
    return RunReport(
        out,
        manifest["name"],
        n,
        nc,
        len(done),
        chunks_run,
        points_run,
        elapsed,
        counts,
        threads,
        backend,
        refused,
    )


def _run_adaptive(
    plan: Mapping[str, Any],
    manifest: Mapping[str, Any],
    out: Path,
    threads: int,
    progress: Callable[[int, int], None] | None,
) -> RunReport:
    """Run (or resume) an adaptive map (`synstand.sweep.adaptive`). The schedule is replayed
    from the stored parts: a chunk whose part exists is read (and must hold the points the
    schedule gives it), any other is run and written."""
    design = plan["design"]
    cs, n = manifest["chunk_size"], manifest["n_points"]
    engine = engine_from_plan(plan, threads)
    engine.check()
    screen = screen_engine_from_plan(plan, threads) if design["screen_dt_s"] is not None else None
    steps = {False: float(store.base_model(out).get("simulation.dt_s")), True: design["screen_dt_s"]}
    lat = adaptive.Lattice.for_grid([len(b["values"]) for b in plan["blocks"]], int(design["coarse_step"]))
    paths = engine.axis_paths
    state = {"chunk": 0, "read": 0, "ran": 0, "points": 0}
    counts = {k: 0 for k in LABELS}
    checked = False
    t0 = time.perf_counter()

    def run_batch(b: adaptive.Batch) -> np.ndarray:
        nonlocal checked
        codes = []
        eng = screen if b.screened else engine
        assert eng is not None
        for k in range(0, len(b.points), cs):
            pts = b.points[k : k + cs]
            c = state["chunk"]
            path = part_path(out, c)
            if path.exists():
                df = pl.read_parquet(path)
                if (
                    not np.array_equal(df["point_index"].to_numpy(), pts)
                    or (df["step_s"] != steps[b.screened]).any()
                ):
                    raise SynstandError(
                        f"{out}: part {c} does not hold the points this adaptive map schedules for it: "
                        "the directory was changed by hand or by another engine; start a new directory"
                    )
                if not checked:
                    again = _adaptive_frame(eng.run_indices(pts[:1]), paths, c, lat, steps[b.screened])
                    if not _bitwise_equal(df.head(1).drop("chunk"), again.drop("chunk")):
                        raise SynstandError(
                            f"{out}: point {int(pts[0])} re-simulated now differs from its stored row: the "
                            "engine's results changed since this map was started; start a new directory"
                        )
                    checked = True
                state["read"] += 1
            else:
                df = _adaptive_frame(eng.run_indices(pts), paths, c, lat, steps[b.screened])
                store.write_part(out, c, df)
                state["ran"] += 1
                for lab, m in df.group_by("label").len().iter_rows():
                    counts[lab] += m
            state["chunk"] += 1
            state["points"] += len(pts)
            if progress:
                progress(min(state["points"], n), n)
            codes.append(adaptive.class_codes(df))
        return np.concatenate(codes)

    adaptive.schedule(lat, int(design["margin"]), screen is not None, run_batch)
    elapsed = time.perf_counter() - t0
    rows = store.load(out)
    assert isinstance(rows, pl.DataFrame)
    every = pl.concat([pl.read_parquet(part_path(out, c)) for c in range(state["chunk"])])
    report = {
        "complete": True,
        "n_chunks": state["chunk"],
        "points_run": rows.height,
        "runs": every.height,
        "runs_screened": int((every["step_s"] != steps[False]).sum()),
        "runs_per_level": {str(k): v for k, v in every.group_by("level").len().sort("level").iter_rows()},
        "simulated_s": float(every["stop_time_s"].sum()),
        "rk4_steps": int((every["stop_time_s"] / every["step_s"]).round().sum()),
    }
    write_json(out / store.ADAPTIVE_REPORT, report)
    return RunReport(
        out,
        manifest["name"],
        n,
        state["chunk"],
        state["read"],
        state["ran"],
        sum(counts.values()),
        elapsed,
        counts,
        threads,
        f"local, {threads} thread{'s' if threads > 1 else ''}, adaptive",
    )


def _adaptive_frame(
    result: Mapping[str, Any], paths: list[str], chunk: int, lat: adaptive.Lattice, step_s: float
) -> pl.DataFrame:
    """An adaptive chunk's rows: the grid's columns, then the point's level and the RK4 step."""
    df = results_frame(result, paths, chunk)
    pts = np.asarray(result["point_index"], dtype=np.uint64)
    return df.with_columns(
        pl.Series("level", adaptive.levels_of(lat, pts), dtype=pl.UInt8),
        pl.Series("step_s", np.full(len(pts), step_s), dtype=pl.Float64),
    )


def _check_reproduces(engine: _core.SweepEngine, out: Path, chunk: int, chunk_size: int) -> None:
    """Before resuming: re-simulate the first stored point and compare it bit for bit.
    Catches an engine whose numerics changed without a version change (the model digest
    covers the model, the version string covers releases, this covers the rest)."""
    p = chunk * chunk_size
    stored = pl.read_parquet(part_path(out, chunk)).filter(pl.col("point_index") == p).drop("chunk")
    again = results_frame(engine.run_indices(np.array([p], dtype=np.uint64)), engine.axis_paths, chunk).drop(
        "chunk"
    )
    if stored.height != 1 or not _bitwise_equal(stored, again):
        raise SweepDirError(
            f"{out}: point {p} re-simulated now differs from its stored row: the engine's "
            "results changed since this "
            "sweep was started. Resuming would mix two engines; start a new sweep directory"
        )


def _bitwise_equal(a: pl.DataFrame, b: pl.DataFrame) -> bool:
    if a.columns != b.columns or a.height != b.height:
        return False
    for c in a.columns:
        if a[c].dtype == pl.Float64:
            if not np.array_equal(a[c].to_numpy().view(np.uint64), b[c].to_numpy().view(np.uint64)):
                return False
        elif not a[c].equals(b[c]):
            return False
    return True


def _run_dask(
    address: str,
    plan: dict,
    manifest: dict,
    out: Path,
    todo: Iterable[int],
    counts: dict,
    progress: Callable[[int], Any],
) -> tuple[str, int, int]:
    """Submit the chunks `todo` as Dask tasks, at most `_DASK_WINDOW` at a time (a large sweep's
    chunks are never all submitted at once); (backend, chunks run, points run)."""
    distributed = require("dask.distributed", "dask", "--dask (distributed sweeps)")
    Client, LocalCluster = distributed.Client, distributed.LocalCluster
    as_completed = distributed.as_completed

    cluster = None
    if address.startswith("local:"):
        try:
            nw = int(address.split(":", 1)[1])
        except ValueError:
            raise SynstandError(
                f"--dask {address}: expected local:N with N the number of worker processes"
            ) from None
        if nw < 1:
            raise SynstandError(f"--dask {address}: N = {nw} is out of range: allowed ≥ 1")
        cluster = LocalCluster(
            n_workers=nw,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
        client = Client(cluster)
        backend = f"dask local cluster, {nw} worker processes"
    else:
        try:
            client = Client(address, timeout="10s")
        except OSError as e:
            raise SynstandError(f"--dask {address}: cannot reach the scheduler ({e})") from None
        backend = f"dask scheduler {address}"
    points = chunks = 0
    todo = iter(todo)

    def submit(c: int) -> Any:
        return client.submit(
            _dask_chunk_task,
            str(out.resolve()),
            manifest["sweep_id"],
            c,
            manifest["chunk_size"],
            key=f"synstand-chunk-{manifest['sweep_id'][:12]}-{c}",
            pure=False,
        )

    try:
        pending = as_completed([submit(c) for c in itertools.islice(todo, _DASK_WINDOW)])
        for fut in pending:
            r = fut.result()
            for k, v in r.items():
                if k != "_points":
                    counts[k] += v
            points += r["_points"]
            chunks += 1
            progress(points)
            nxt = next(todo, None)
            if nxt is not None:
                pending.add(submit(nxt))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return backend, chunks, points


def estimate(
    spec: Spec | str | Path, threads: int | None = None, probe: int | None = None, allow_large: bool = False
) -> dict[str, Any]:
    """Points and estimated run time from a short timing probe of evenly spread points (a sweep
    beyond `MAX_SWEEP_POINTS` needs `allow_large`, as `run` does)."""
    if not isinstance(spec, Spec):
        spec = load_spec(spec)
    n_points = spec.check_size(allow_large)
    threads = check_threads(threads or default_threads())
    model = spec.model()
    engine = _core.SweepEngine(model.core, spec.blocks, spec.duration_s, threads)
    if n_points <= MAX_SWEEP_POINTS:
        engine.check()
    n = engine.n_points
    k = min(n, probe or max(16 * threads, 16))
    idx = np.unique(np.linspace(0, n - 1, k).round().astype(np.uint64))
    t0 = time.perf_counter()
    engine.run_indices(idx)
    dt = time.perf_counter() - t0
    rate = len(idx) / dt if dt > 0 else float("inf")
    return {
        "n_points": n,
        "probe_points": len(idx),
        "probe_s": dt,
        "points_per_s": rate,
        "estimated_s": n / rate,
        "threads": threads,
    }
