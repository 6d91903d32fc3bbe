"""`synstand ensemble`: Fig. 8 and its boundaries over issue 8's ensemble (study/ensemble.py)."""

from __future__ import annotations

import json
from pathlib import Path

import click
from rich.console import Console
from rich.table import Table

from synstand import _core
from synstand.cli._common import (
    FORCE_OPTION,
    MODEL_OPTION,
    THREADS_OPTION,
    check_output,
    load_model,
    progress_bar,
    stage_progress,
)
from synstand.study import boundaries, ensemble
from synstand.study import calibrate as rule
from synstand.viz import figures

#: The start set of re-derivation when none is given: the reference subject's extracted set (as
#: `make nominal` starts the rule), from the copy embedded in the core.
DEFAULT_START = "extracted_synergies.toml"


def register(group: click.Group) -> None:
    """Add `ensemble` to the `synstand` group."""

    @group.command("ensemble")
    @MODEL_OPTION
    @click.option(
        "--synergies",
        "synergies_path",
        type=click.Path(exists=True, dir_okay=False),
        default=None,
        help="synergy set of every member (default: the model's nominal set)",
    )
    @click.option(
        "--out", type=click.Path(file_okay=False, path_type=Path), required=True, help="output folder"
    )
    @click.option(
        "--rederive",
        is_flag=True,
        help="also run the body members (mass, f_max, chair, SRS) with synergies re-derived by "
        "`synstand calibrate` (two stages of three searches, ≈ 20–30 min each on 2 cores; "
        "checkpointed in OUT/rederive/)",
    )
    @click.option(
        "--start",
        "start_path",
        type=click.Path(exists=True, dir_okay=False),
        default=None,
        help="start set of the re-derivation (default: the reference subject's extracted set)",
    )
    @THREADS_OPTION
    @FORCE_OPTION
    def ensemble_cmd(
        model_path: str | None,
        synergies_path: str | None,
        out: Path,
        rederive: bool,
        start_path: str | None,
        threads: int,
        force: bool,
    ) -> None:
        """The paper's Fig. 8 pattern and the δ3 boundaries (bisection to 0.5 ms) of each ensemble
        member: ensemble.json, ensemble.md and ensemble_bands.png in OUT."""
        check_output(out, [model_path, synergies_path, start_path], force=force)
        model = load_model(model_path)
        if synergies_path:
            model = model.with_synergies(synergies_path)
        out.mkdir(parents=True, exist_ok=True)
        redo = None
        if rederive:
            start = Path(start_path) if start_path else out / DEFAULT_START
            if not start_path:
                start.write_text(_core.embedded_file(DEFAULT_START))
            redo = ensemble.rule_rederiver(start, rule.Settings(), threads, out / "rederive")
        with progress_bar() as prog:
            results = ensemble.run(model, threads=threads, rederive=redo, progress=stage_progress(prog))
        rows = [r.row() for r in results]
        summary = {"model": model.name, "members": rows, "spread": ensemble.spread(results)}
        (out / "ensemble.json").write_text(json.dumps(summary, indent=1, allow_nan=False) + "\n")
        (out / "ensemble.md").write_text(ensemble.markdown(results))
        fig = figures.ensemble_bands(
            out / "ensemble_bands.png", rows, [p * 1000 for p in boundaries.PAPER_POINTS_S]
        )
        con = Console()
        t = Table("member", "synergies", "pattern", "stays up at (ms)", "nearest boundary (ms)")
        for r in results:
            t.add_row(
                r.member.name,
                r.synergies,
                "[green]holds[/]" if r.pattern.holds else "[red]no[/]",
                ", ".join(f"{d:+d}" for d in r.stays_up_at_ms) or "none",
                r.nearest_boundary_text,
            )
        con.print(t)
        nominal = [r for r in results if r.synergies == "nominal"]
        n = sum(r.pattern.holds for r in nominal)
        con.print(f"the paper's pattern holds in {n} of {len(nominal)} members (nominal synergies)")
        con.print(f"wrote {out / 'ensemble.json'}, {out / 'ensemble.md'}, {fig}")
