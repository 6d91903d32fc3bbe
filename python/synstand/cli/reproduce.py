"""`synstand reproduce`: the paper's study in one step, its claims checked (issue 6)."""

from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console
from rich.table import Table

from synstand.cli._common import FORCE_OPTION, check_output, progress_bar, stage_progress
from synstand.study import reproduce
from synstand.study.metrics import SYNTHETIC_NOTE


@click.command("reproduce")
@click.option(
    "--trials",
    "trials_dir",
    type=click.Path(exists=True, file_okay=False, path_type=Path),
    default=None,
    help="folder of C3D trials (trial_*.c3d, else *.c3d; a mapping.toml beside them is used); "
    "default: generate the reference subject",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    required=True,
    help="output folder (report.md, figures, data)",
)
@click.option(
    "--quick",
    is_flag=True,
    help="5 trials, 2 NMF restarts, N ≤ 6, recordings at 10 ms: for tests, not for conclusions",
)
@click.option(
    "--seed",
    type=int,
    default=0,
    show_default=True,
    help="seed of the generated trials and of the NMF restarts",
)
@click.option(
    "--model",
    "model_path",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    default=None,
    help="model TOML (e.g. models/reference_impedance.toml; default: the default model); its "
    "synergies are the nominal set",
)
@click.option("--no-record", is_flag=True, help="do not write the Rerun recordings")
@click.option(
    "--ensemble/--no-ensemble",
    "with_ensemble",
    default=None,
    help="Fig. 8 and its δ3 boundaries over issue 8's ensemble (default: on, off with --quick; "
    "≈ 1–2 min on 2 cores)",
)
@click.option(
    "--motor-noise-draws",
    type=click.IntRange(0, 1_000_000),
    default=None,
    help="runs per mode of both sets under the subject's own trial variability (default: 200, "
    "0 with --quick; 0 = off; ≈ 20 s per set on 2 cores)",
)
@FORCE_OPTION
def reproduce_cmd(
    trials_dir: Path | None,
    out: Path,
    quick: bool,
    seed: int,
    model_path: Path | None,
    no_record: bool,
    with_ensemble: bool | None,
    motor_noise_draws: int | None,
    force: bool,
) -> None:
    """Trials → extraction → simulations → Figure 8 sweep → figures, report.md with the paper's
    claims checked."""
    check_output(out, [trials_dir, model_path], force=force)
    con = Console()
    with progress_bar() as prog:
        cb = stage_progress(prog)

        rep = reproduce.run(
            out,
            trials_dir=trials_dir,
            quick=quick,
            seed=seed,
            record=not no_record,
            model_path=model_path,
            progress=cb,
            with_ensemble=with_ensemble,
            motor_noise_draws=motor_noise_draws,
        )
    t = Table(title="the paper's claims (docs/model.md §9), recomputed by this run", show_lines=True)
    for c in ("claim", "paper", "extracted synergies", "holds", "nominal synergies", "holds"):
        t.add_column(c, overflow="fold")
    colour = {"yes": "green", "no": "red", "n/a": "dim"}
    for r in rep.claims:
        e, n = r["extracted"], r["nominal"]
        t.add_row(
            r["claim"],
            r["paper"],
            e["text"],
            f"[{colour[e['holds']]}]{e['holds']}[/]",
            n["text"],
            f"[{colour[n['holds']]}]{n['holds']}[/]",
        )
    con.print(t)
    if rep.summary["synthetic"]:
        con.print(f"[yellow]{SYNTHETIC_NOTE}[/yellow]", soft_wrap=True)
    sc = rep.summary.get("sweep_check") or {}
    if sc.get("ran") and not sc["agrees"]:
        con.print(
            "[red]the sweep engine disagrees with the direct simulations: "
            f"{'; '.join(sc['differences'])}[/red]"
        )
    con.print(
        f"wrote {rep.report} ({len(rep.figures)} figures, {len(rep.recordings)} recordings) in "
        f"{rep.summary['wall_time_s']:.1f} s"
    )


def register(group: click.Group) -> None:
    """Add `reproduce` to the `synstand` group."""
    group.add_command(reproduce_cmd)
