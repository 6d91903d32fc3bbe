"""`synstand sweep` and `synstand map`: run sweeps, draw strategy maps."""

from __future__ import annotations

import math
from pathlib import Path

import click
import polars as pl
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table
from rich.text import Text

from synstand import _core, sweep
from synstand.cli._common import FORCE_OPTION, check_output
from synstand.errors import SynstandError
from synstand.model import Model
from synstand.sweep import maps
from synstand.viz import figures, style


def _fmt_s(s: float) -> str:
    if s != s:  # NaN
        return "?"
    if s < 60:
        return f"{s:.1f} s"
    if s < 3600:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.2f} h"


def _progress():
    class Rate(ProgressColumn):
        def render(self, task):
            s = task.speed
            return Text(f"{s:,.0f} points/s" if s else "… points/s", style="progress.data.speed")

    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        Rate(),
        TextColumn("elapsed"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        speed_estimate_period=60.0,
    )


def _print_summary(report, out: Path) -> None:
    con = Console()
    for c, problem in report.refused_chunks.items():
        click.echo(
            f"refused {sweep.part_path(out, c)}: {problem}; re-ran chunk {c} (old files kept as *.refused)",
            err=True,
        )
    df = sweep.load(out, lazy=True)
    total = df.select(pl.len()).collect().item()
    t = Table(title=f"sweep '{report.name}' → {out}  ({total}/{report.n_points} points stored)")
    t.add_column("label")
    t.add_column("points", justify="right")
    t.add_column("share", justify="right")
    t.add_column("momentum", justify="right")
    t.add_column("stabilisation", justify="right")
    t.add_column("stays_up", justify="right")
    rows = (
        df.group_by("label")
        .agg(
            pl.len().alias("n"),
            (pl.col("strategy") == "momentum").sum().alias("m"),
            (pl.col("strategy") == "stabilisation").sum().alias("s"),
            pl.col("stays_up").sum().alias("u"),
        )
        .sort("label")
        .collect()
    )
    for lab, n, m, s, u in rows.iter_rows():
        t.add_row(lab, f"{n}", f"{n / total:.1%}", f"{m}", f"{s}", f"{u}")
    con.print(t)
    con.print(
        f"this run: {report.points_run} points in {report.chunks_run} chunks, {_fmt_s(report.elapsed_s)}, "
        f"{report.points_per_s:,.0f} points/s ({report.backend}); {report.chunks_done_before} "
        "chunks were already done"
    )


@click.command("sweep")
@click.argument("spec", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--out",
    "out",
    type=click.Path(file_okay=False, path_type=Path),
    help="Output directory (one parquet part per chunk). Re-run to resume.",
)
@click.option(
    "--threads",
    type=click.IntRange(min=1, max=_core.MAX_THREADS),
    default=None,
    help=f"Worker threads, at most {_core.MAX_THREADS} (default: all cores).",
)
@click.option(
    "--chunk-size",
    type=click.IntRange(min=1, max=_core.MAX_POINTS_PER_CALL),
    default=None,
    help="Points per chunk / parquet part (default: the spec's, else 512).",
)
@click.option(
    "--dry-run",
    is_flag=True,
    help="Print the number of points and the estimated time (short timing probe); run nothing.",
)
@click.option(
    "--dask",
    "dask_address",
    default=None,
    metavar="ADDRESS|local:N",
    help="Run the chunks as Dask distributed tasks: a scheduler address (workers need this "
    "synstand build and DIR at the same path), or local:N one-thread worker processes. "
    "--threads is then unused.",
)
@click.option(
    "--allow-large",
    is_flag=True,
    help=f"Allow a sweep of more than {sweep.MAX_SWEEP_POINTS:,} points (run chunk by chunk; "
    "check its time with --dry-run first).",
)
@FORCE_OPTION
def sweep_cmd(
    spec: Path,
    out: Path | None,
    threads: int | None,
    chunk_size: int | None,
    dry_run: bool,
    dask_address: str | None,
    allow_large: bool,
    force: bool,
) -> None:
    """Run the sweep SPEC (TOML) into --out DIR, resumably."""
    s = sweep.load_spec(spec)
    if dry_run:
        est = sweep.estimate(s, threads, allow_large=allow_large)
        cs = chunk_size or s.chunk_size or sweep.DEFAULT_CHUNK_SIZE
        n = est["n_points"]
        click.echo(
            f"sweep '{s.name}': {n} points over {len(s.axis_paths)} axes "
            f"({', '.join(s.axis_paths)}), {-(-n // cs)} chunks of {cs}"
        )
        click.echo(
            f"timing probe: {est['probe_points']} points in {est['probe_s']:.3f} s on "
            f"{est['threads']} threads "
            f"→ {est['points_per_s']:,.0f} points/s; estimated {_fmt_s(est['estimated_s'])}"
        )
        if out is not None and (out / "sweep.json").exists():
            i = sweep.info(out)
            click.echo(f"{out}: {i['chunks_done']}/{i['n_chunks']} chunks already done")
        return
    if out is None:
        raise click.UsageError("--out DIR is required (unless --dry-run)")
    if not (out / "sweep.json").is_file():  # (resuming: the folder is this sweep's)
        check_output(out, [spec], force=force)  # not the spec, not inside another sweep's folder
    # The bar starts at the first progress report, i.e. once the directory checks passed.
    bar: dict = {}

    def update(done: int, total: int) -> None:
        if not bar:
            bar["p"] = _progress()
            bar["p"].start()
            bar["t"] = bar["p"].add_task(s.name, total=total, completed=done)
        bar["p"].update(bar["t"], completed=done, total=total)

    try:
        report = sweep.run(
            s,
            out,
            threads=threads,
            chunk_size=chunk_size,
            dask=dask_address,
            progress=update,
            allow_large=allow_large,
        )
    finally:
        if bar:
            bar["p"].stop()
    _print_summary(report, out)


def _parse_fix(values: tuple[str, ...]) -> dict[str, float]:
    out = {}
    for v in values:
        if "=" not in v:
            raise click.BadParameter(f"{v!r}: expected AXIS=VALUE", param_hint="--fix")
        k, x = v.split("=", 1)
        try:
            out[k.strip()] = float(x)
        except ValueError:
            raise click.BadParameter(f"{v!r}: {x!r} is not a number", param_hint="--fix") from None
        if not math.isfinite(out[k.strip()]):
            raise click.BadParameter(f"{v!r}: {x!r} is not a finite number", param_hint="--fix")
    return out


@click.command("map")
@click.argument("dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--x", "x", required=True, help="Axis (dotted path) on the horizontal.")
@click.option(
    "--y", "y", default=None, help="Axis (dotted path) on the vertical (omit for a 1-D strip along --x)."
)
@click.option("--facet", default=None, help="Axis drawn as one row of panels per value.")
@click.option(
    "--fix",
    "fix",
    multiple=True,
    metavar="AXIS=VALUE",
    help="Fix another axis at (the nearest stored value to) VALUE.",
)
@click.option(
    "--aggregate",
    is_flag=True,
    help="Pool all other axes per cell (default: fix each at the value nearest nominal).",
)
@click.option(
    "--bins", type=click.IntRange(min=2), default=20, help="Bins per continuous (random-design) axis."
)
@click.option(
    "--out",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="PNG file (default DIR/map_<x>_<y>.png).",
)
@click.option(
    "--table",
    is_flag=True,
    help="Also print the tables: outcome shares per axis value and every boundary in the slice.",
)
@FORCE_OPTION
def map_cmd(
    dir: Path,
    x: str,
    y: str | None,
    facet: str | None,
    fix: tuple[str, ...],
    aggregate: bool,
    bins: int,
    out: Path | None,
    table: bool,
    force: bool,
) -> None:
    """Strategy map of a 2-D slice of the sweep in DIR (PNG) and a short summary (--table: tables)."""
    if out is not None:
        check_output(out, [dir], force=force, sweep=dir)
    info = sweep.info(dir)
    df = sweep.load(dir)
    nominal = sweep.nominal_values(dir)
    sl = maps.make_slice(df, info["axes"], x, y, facet, _parse_fix(fix), aggregate, nominal, bins)
    if sl.cells.height == 0:
        raise SynstandError("the slice is empty (no stored points at the fixed values)")
    paper = maps.paper_points(info["axes"], x, y, sl, nominal)
    out = out or dir / f"map_{x}{'_' + y if y else ''}{'_' + facet if facet else ''}.png"
    title = f"{info['name']}: {sl.n_points} points in the slice" + (
        "" if info["complete"] else f" (incomplete: {info['chunks_done']}/{info['n_chunks']} chunks)"
    )
    figures.strategy_map(sl, out, title, paper, units=style.parameter_units(Model.default()))
    click.echo(f"slice: {sl.describe()}")
    for line in maps.summary_lines(sl):
        click.echo(line)
    if table:
        with pl.Config(tbl_rows=200, tbl_cols=20, tbl_width_chars=160, fmt_str_lengths=40):
            for a in [a for a in (x, y, facet) if a]:
                click.echo(f"\nper value of {a} (over all {df.height} stored points):")
                click.echo(maps.axis_table(df, a))
            click.echo("\nstrategy boundaries in the slice (along x):")
            click.echo(maps.boundaries(sl, "strategy"))
            click.echo("\nlabel boundaries in the slice (along x):")
            click.echo(maps.boundaries(sl, "label"))
    else:
        click.echo("(--table: outcome shares per axis value and every boundary)")
    if paper:
        click.echo(
            "\npaper's Fig. 8 points marked: " + "; ".join(f"({px:g}, {py:g}) {lab}" for px, py, lab in paper)
        )
    else:
        click.echo(
            "\npaper's Fig. 8 points: not in this slice (fixed axes away from nominal, or δ3 off the slice)"
        )
    click.echo(f"wrote {out}")


def register(group: click.Group) -> None:
    """Add `sweep` and `map` to the `synstand` group."""
    group.add_command(sweep_cmd)
    group.add_command(map_cmd)
