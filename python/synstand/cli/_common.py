"""What the command modules share: the model a `--model` option names, the check that an output
is not an input (`check_output`, with the `--force` option), the progress bar of the data
commands and its per-stage tasks."""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TaskID, TextColumn, TimeElapsedColumn

from synstand import _core
from synstand.errors import SynstandError
from synstand.model import Model

#: What a sweep folder (one holding sweep.json) owns: its files, and everything in its folders.
SWEEP_FILES = {"sweep.json", "plan.json", "spec.toml", "model.json", "versions.json", ".lock"}
SWEEP_FOLDERS = {"parts", "trajectories", "entries"}

#: `--model FILE` of the commands that take a model file (default: the bundled default model).
MODEL_OPTION = click.option(
    "--model",
    "model_path",
    type=click.Path(exists=True, dir_okay=False),
    default=None,
    help="model TOML (default: the bundled default model)",
)
#: `--threads N` of the commands that run the sweep engine.
THREADS_OPTION = click.option(
    "--threads",
    type=click.IntRange(1, _core.MAX_THREADS),
    default=2,
    show_default=True,
    help=f"threads of the sweep engine, at most {_core.MAX_THREADS}",
)

#: The `--force` option of every command that writes an --out.
FORCE_OPTION = click.option(
    "--force",
    is_flag=True,
    help="Write --out even where it is one of the inputs or inside a sweep folder this command "
    "does not own (the file there is replaced).",
)


def _sweep_folder(p: Path) -> Path | None:
    """The sweep folder `p` is, or is inside of (the nearest with a sweep.json)."""
    for a in (p, *p.parents):
        if (a / "sweep.json").is_file():
            return a
    return None


def _same(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def check_output(
    out: str | Path,
    inputs: Iterable[str | Path | None] = (),
    *,
    force: bool = False,
    sweep: str | Path | None = None,
    option: str = "--out",
) -> None:
    """Refuse (unless `force`) an output that is one of `inputs` (the same path, or the same file
    through a link) or inside a sweep folder: a command that reads the sweep folder `sweep` may
    write beside its files there (a map, a recording), never over them nor into its parts;
    every other command writes nowhere in a sweep folder."""
    if force:
        return
    o = Path(out)
    for i in inputs:
        if i is not None and _same(o, Path(i)):
            raise SynstandError(
                f"{option} {o}: it is one of this command's inputs and would be overwritten; choose "
                "another path (or pass --force)"
            )
    s = _sweep_folder(o.resolve())
    if s is None:
        return
    rel = o.resolve().relative_to(s).parts
    owned = not rel or rel[0] in SWEEP_FOLDERS or (len(rel) == 1 and rel[0] in SWEEP_FILES)
    if owned or sweep is None or not _same(s, Path(sweep)):
        raise SynstandError(
            f"{option} {o}: inside the sweep folder {s}, "
            + ("over its own files" if owned else "which this command does not own")
            + "; choose a path outside it (or pass --force)"
        )


def load_model(path: str | None) -> Model:
    """The model file at `path`, or the bundled default model."""
    return Model.from_toml(path) if path else Model.default()


def progress_bar() -> Progress:
    """A progress display on stderr: description, bar, done/total, elapsed time."""
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=Console(stderr=True),
        transient=False,
    )


def stage_progress(
    prog: Progress, labels: Mapping[str, str] | None = None
) -> Callable[[str, int, int], None]:
    """A `progress(stage, done, total)` callback: one task of `prog` per stage, titled
    `labels[stage]` (the stage itself without `labels`)."""
    tasks: dict[str, TaskID] = {}

    def update(stage: str, done: int, total: int) -> None:
        label = labels[stage] if labels is not None else stage
        if stage not in tasks:
            tasks[stage] = prog.add_task(label, total=total)
        prog.update(tasks[stage], completed=done, total=total)

    return update


class FiniteFloat(click.ParamType):
    """A float option that refuses NaN and infinities (click's FLOAT takes "nan" and "inf")."""

    name = "float"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> float:
        """The value as a finite float, or a usage error naming it."""
        try:
            x = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number", param, ctx)
        if not math.isfinite(x):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return x


#: The click type of every float option.
FINITE_FLOAT = FiniteFloat()
