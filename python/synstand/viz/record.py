"""Rerun recordings (`.rrd`) of sit-to-stand runs, with the default blueprints of `blueprints`.

A recording is a *view* of a run: parquet stays the source of truth, and every recording can
be regenerated from a model and its parameters. Everything is logged in bulk with
`send_columns` on one timeline, ``sim_time`` (a duration, seconds), so a 3 s run (3001 frames)
records in a few tens of milliseconds.

The entity layout of one run is `synstand.viz.entities`' (`log_run`).

Rerun's 2-D views draw y downwards, so ``world`` carries a static flip transform (y → −y)
for display; the logged positions themselves stay y-up, in metres.

Several runs in one recording (`write_runs`) put the same layout under ``runs/{name}/``, each
run in its own colour, all stick figures and CoM paths overlaid in one 2-D view (the paper's
Fig. 8); the top-level ``outcome`` then holds a table of every run. A sweep selection
(`synstand.viz.record_sweep`) adds ``sweep/strategy_map`` (every sweep point coloured by outcome,
labelled with its parameters; the re-simulated points ringed in their run's colour).

`stride` > 1 logs every stride-th frame (and always the last one) for every temporal entity,
so all of them (except the trail, see above) share one frame count: ``len(range(0, T,
stride))`` (+1 if T − 1 is not on it).
"""

from __future__ import annotations

import errno
import os
import re
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import polars as pl
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from synstand._util.atomic import fsync_dir, write_text
from synstand._util.files import read_text_bounded, sha256_file
from synstand._util.pipe_file import PipeFile
from synstand.model import Model
from synstand.simulate import Result
from synstand.viz.blueprints import TIMELINE as TIMELINE_NAME
from synstand.viz.blueprints import blueprint_multi, blueprint_single
from synstand.viz.entities import FORCE_SCALE_M_PER_N, frame_indices, log_run, synergy_names
from synstand.viz.style import PALETTE, Rgb, fmt_value

APPLICATION_ID = "synstand"
_NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")

KEY_METRICS = (
    "seat_off_time_s",
    "com_x_at_seat_off_m",
    "time_com_reaches_eta_s",
    "max_com_height_m",
    "feedback_torque_share",
)


def check_run_name(name: str) -> str:
    """A run name becomes one entity-path part, ``runs/<part>/``: any text without "/" and
    control characters. Returns that part: the name itself when made of letters, digits and
    ``_ . -`` (e.g. ``d3_-50ms``), else Rerun's escaped form (``d3_+50ms`` → ``d3_\\+50ms``)."""
    if not isinstance(name, str) or not name.strip() or "/" in name or any(ord(c) < 32 for c in name):
        raise ValueError(
            f"run name {name!r}: give a non-empty name without '/' (it becomes the entity path runs/<name>/)"
        )
    return name if _NAME_RE.match(name) else rr.escape_entity_path_part(name)


def safe_run_name(text: str) -> str:
    """Turn any text into a plain run name (characters other than letters, digits, `_ . -`
    become `_`)."""
    s = re.sub(r"[^A-Za-z0-9_.\-]+", "_", text).strip("_")
    return s or "run"


def _summary_markdown(runs: Sequence[tuple[str, Model, Result]], colours: Sequence[Rgb], title: str) -> str:
    head = (
        "| run | colour | label | strategy | stays up | seat-off (s) | x_CoM at seat-off (m) "
        "| max CoM height (m) |"
    )
    lines = [f"# {title}", "", head, "|---|---|---|---|---|---|---|---|"]
    for (name, _m, r), c in zip(runs, colours):
        o, mt = r.outcome, r.outcome.metrics
        cname = PALETTE.run_colour_name(c)
        lines.append(
            f"| `{name}` | {cname} | `{o.label}` | `{o.strategy}` | {fmt_value(o.stays_up)} | "
            f"{fmt_value(mt.get('seat_off_time_s', float('nan')))} | "
            f"{fmt_value(mt.get('com_x_at_seat_off_m', float('nan')))} | "
            f"{fmt_value(mt.get('max_com_height_m', float('nan')))} |"
        )
    lines += [
        "",
        f"Force arrows: {FORCE_SCALE_M_PER_N * 1000:g} m per 1000 N. Each run's details: "
        "`runs/<run>/outcome`.",
    ]
    return "\n".join(lines) + "\n"


class MapLayer(Protocol):
    """Something `write_runs` logs beside the runs (e.g. a sweep's `StrategyMap`)."""

    def log(self, rec: rr.RecordingStream, run_colours: Mapping[str, Rgb]) -> None:
        """Log it into `rec`; `run_colours`: {run name: its colour}."""


# --------------------------------------------------------------------------------------------
# Writing files


def _write_error(path: Path, e: BaseException) -> OSError:
    """A failed write of the recording `path` as one line naming it; its errno (that of an
    OSError, or the `os error N` in the message of Rerun's writer) decides the exit code."""
    if isinstance(e, OSError):
        code, why = e.errno, e.strerror or str(e)
    else:
        found = re.search(r"os error (\d+)", str(e))
        code, why = (
            (int(found.group(1)) if found else errno.EIO),
            str(e).splitlines()[0] if str(e) else repr(e),
        )
    return OSError(code, f"cannot write the recording {path}: {why}")


def _remove(p: Path) -> None:
    """Remove `p` if it is there (a parent that is a file is no error)."""
    try:
        p.unlink(missing_ok=True)
    except OSError:
        pass


class _Recording:
    """A recording stream written to `path` via a temporary file renamed on success, so a reader
    never sees a half-written .rrd. Every failure to write (a folder where the file should be,
    a parent that is a file, read-only, disk full) is one `OSError` naming `path`, and no
    temporary file is left (issue 16).

    Rerun's file sink writes into a pipe (`PipeFile`), never onto the disk: its own writer hung
    on a disk that filled mid-write and logged its own errors. Our thread copies the pipe into
    the temporary file with `os.write`; a failed write is raised here, at the latest after the
    run being logged (`check`). The bytes are the ones Rerun's `save()` writes (same sink,
    footer included), memory as with `save()`."""

    def __init__(self, path: str | Path, name: str, blueprint: rrb.Blueprint):
        self.path = Path(path)
        if self.path.is_dir():
            raise OSError(f"{self.path} is a directory, expected a .rrd file path")
        if self.path.exists() and not self.path.is_file():  # a device, FIFO, socket: never replaced
            raise OSError(errno.EINVAL, f"cannot write the recording {self.path}: not a regular file")
        self.tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # Created here, so that a folder we cannot write fails with its errno, before Rerun.
            self.sink = PipeFile(self.tmp)
        except OSError as e:
            _remove(self.tmp)
            blocking = [a for a in reversed(self.path.parents) if a.exists() and not a.is_dir()]
            # mkdir says "File exists", open "Not a directory": name the culprit.
            cause = OSError(errno.ENOTDIR, f"{blocking[0]} is not a folder") if blocking else e
            raise _write_error(self.path, cause) from None
        self.rec = rr.RecordingStream(APPLICATION_ID, send_properties=True)
        try:
            self.rec.save(self.sink.writer_path, default_blueprint=blueprint)
            self.rec.send_recording_name(name)
        except RuntimeError as e:  # Rerun's writer
            self._release(commit=False)
            raise _write_error(self.path, e) from None

    def _release(self, commit: bool) -> str | None:
        """Flush and disconnect the stream (so Rerun lets go of the pipe), then end the copy.
        Returns the sha256 of the temporary file if `commit` and everything was written; raises
        the first failure if `commit`, else swallows it and removes the temporary file."""
        try:
            try:
                self.rec.flush()
            finally:
                try:
                    self.rec.disconnect()
                finally:
                    digest = self.sink.finish(commit)
        except (OSError, RuntimeError):
            if commit:
                raise
            digest = None
        if not commit:
            _remove(self.tmp)
        return digest

    def check(self) -> None:
        """Raise the failure of writing the file, if writing it failed already."""
        if self.sink.error is not None:
            raise _write_error(self.path, self.sink.error)

    def close(self, ok: bool) -> None:
        """Release the stream; if `ok`, put the recording in place with its hash beside it."""
        if not ok:
            self._release(commit=False)
            return
        try:
            digest = self._release(commit=True)
            # The content hash beside it (`sha256sum -c` format), read by `check_rrd`.
            write_text(hash_path(self.path), f"{digest}  {self.path.name}\n")
            os.replace(self.tmp, self.path)
            fsync_dir(self.path.parent)
        except (OSError, RuntimeError) as e:
            raise _write_error(self.path, e) from None
        finally:
            _remove(self.tmp)

    def write(self, log: Callable[[rr.RecordingStream], object]) -> Path:
        """`log(stream)`, then close: the recording in place, or a one-line error and no temp file
        (Rerun reports a failed encode as a RuntimeError from the logging call or the flush; a
        failed write of the file is an OSError of ours)."""
        try:
            log(self.rec)
        except RuntimeError as e:
            self.close(False)
            raise _write_error(self.path, e) from None
        except BaseException:
            self.close(False)
            raise
        self.close(True)
        return self.path


def hash_path(rrd: Path) -> Path:
    """X.rrd.sha256 beside X.rrd: the recording's sha256, written with it."""
    return rrd.with_name(rrd.name + ".sha256")


def write_run(
    path: str | Path,
    model: Model,
    result: Result,
    name: str | None = None,
    *,
    stride: int = 1,
    params: Mapping[str, Any] | None = None,
) -> Path:
    """One run → one .rrd at `path` (parents created) with its default blueprint. Returns the path."""
    frame_indices(len(result.trajectory.t) if result.trajectory is not None else 1, stride)
    out = _Recording(path, name or "synstand run", blueprint_single(model.n_synergies))
    return out.write(lambda rec: log_run(rec, model, result, name=name, stride=stride, params=params))


def write_runs(
    path: str | Path,
    runs: Sequence[tuple[str, Model, Result]],
    *,
    stride: int = 1,
    title: str | None = None,
    params: Mapping[str, Mapping[str, Any]] | None = None,
    strategy_map: MapLayer | None = None,
) -> Path:
    """Several runs → one .rrd, each under ``runs/<name>/`` in its own colour, overlaid as in the
    paper's Fig. 8. `runs`: [(run name, model, result)], names unique, without "/" (e.g.
    ``d3_-50ms``; see `check_run_name` for other characters). `params`: optional {run name:
    {parameter: value}} shown in each run's outcome document. Returns the path."""
    runs = list(runs)
    if not runs:
        raise ValueError("write_runs: no runs to record")
    names = [check_run_name(r[0]) for r in runs]  # entity-path parts
    dup = sorted({r[0] for r, n in zip(runs, names) if names.count(n) > 1})
    if dup:
        raise ValueError(f"write_runs: duplicate run names {dup}")
    colours = PALETTE.run_colours(len(runs))
    n_syn = max(m.n_synergies for _, m, _ in runs)
    title = title or f"synstand: {len(runs)} runs"
    widest = max((m for _, m, _ in runs), key=lambda m: m.n_synergies)
    out = _Recording(
        path, title, blueprint_multi(names, n_syn, strategy_map is not None, synergy_names(widest))
    )

    def log(rec: rr.RecordingStream) -> None:
        for (name, model, result), part, c in zip(runs, names, colours):
            log_run(
                rec,
                model,
                result,
                prefix=f"runs/{part}/",
                name=name,
                colour=c,
                stride=stride,
                params=(params or {}).get(name),
            )
            out.check()  # a full disk stops the recording here, not after every run
        rec.log(
            "outcome",
            rr.TextDocument(_summary_markdown(runs, colours, title), media_type=rr.MediaType.MARKDOWN),
            static=True,
        )
        if strategy_map is not None:
            strategy_map.log(rec, {r[0]: c for r, c in zip(runs, colours)})

    return out.write(log)


# --------------------------------------------------------------------------------------------
# Reading back (validation for `synstand view`)


def check_rrd(path: str | Path) -> dict[str, Any]:
    """Check the content hash written beside `path` (X.rrd.sha256, if there is one), open it
    with Rerun's reader and read every chunk. Returns {"entities": sorted paths, "chunks": count,
    "recordings": count, "hash": "verified" or "none beside it"}. Raises OSError / ValueError with
    a one-line message if the file is missing, empty, altered or not a readable recording."""
    p = Path(path)
    if not p.exists():
        raise OSError(f"{p}: no such file")
    if not p.is_file():
        raise OSError(f"{p}: not a file")
    if p.stat().st_size == 0:
        raise ValueError(f"{p}: empty file, not a Rerun recording")
    hp = hash_path(p)
    hash_state = "none beside it"
    if hp.is_file():
        recorded = read_text_bounded(hp, "content hash", 4096).split()
        if not recorded or recorded[0] != sha256_file(p):
            raise ValueError(
                f"{p}: its content differs from the hash written beside it ({hp.name}): altered "
                "since it was written (or its writing was interrupted); regenerate it"
            )
        hash_state = "verified"
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            reader = RrdReader(p)
        # Our writer always closes a file with its footer (manifest); a file cut short exactly at
        # a message boundary still streams, and only the missing footer tells it is truncated.
        if any("no footer" in str(w.message) for w in caught):
            raise ValueError(
                "no footer: the file ends early (an interrupted write, a partial copy); regenerate it"
            )
        recs = reader.recordings()
        if not recs:
            raise ValueError("it holds no recording")
        entities: set[str] = set()
        chunks = 0
        for ch in reader.stream():
            entities.add(ch.entity_path)
            chunks += 1
    except ValueError as e:
        raise ValueError(
            f"{p}: not a readable Rerun recording: {str(e).strip().splitlines()[0] if str(e).strip() else e}"
        ) from None
    except Exception as e:  # the reader's own error types (format, decoding, version)
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ValueError(f"{p}: not a readable Rerun recording ({msg})") from None
    if chunks == 0:
        raise ValueError(f"{p}: the recording holds no data")
    return {"entities": sorted(entities), "chunks": chunks, "recordings": len(recs), "hash": hash_state}


def read_scalars(path: str | Path, prefix: str = "/") -> pl.DataFrame:
    """Every time series (Rerun `Scalars`) of a recording under the entity path `prefix`, in long
    form: columns `entity` (e.g. "/joints/angle/knee"), `sim_time_s` and `value`, sorted by entity
    and time. A one-line `ValueError`/`OSError` if the file is not a readable recording."""
    check_rrd(path)
    frames = []
    for ch in RrdReader(Path(path)).stream():
        if ch.is_static or not ch.entity_path.startswith(prefix):
            continue
        rb = ch.to_record_batch()
        if "Scalars:scalars" not in rb.schema.names or TIMELINE_NAME not in rb.schema.names:
            continue
        t_ns = rb.column(TIMELINE_NAME).cast("int64").to_numpy()
        values = [v[0] if v else float("nan") for v in rb.column("Scalars:scalars").to_pylist()]
        frames.append(
            pl.DataFrame(
                {"entity": [ch.entity_path] * len(values), "sim_time_s": t_ns / 1e9, "value": values}
            )
        )
    if not frames:
        return pl.DataFrame(schema={"entity": pl.Utf8, "sim_time_s": pl.Float64, "value": pl.Float64})
    return pl.concat(frames).sort("entity", "sim_time_s")
