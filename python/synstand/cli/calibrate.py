"""`synstand calibrate`: the calibration rule (synstand.study.calibrate) from the command line."""

from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console

from synstand.cli._common import (
    FORCE_OPTION,
    MODEL_OPTION,
    THREADS_OPTION,
    check_output,
    load_model,
    progress_bar,
)
from synstand.study import calibrate as rule


def register(group: click.Group) -> None:
    """Add `calibrate` to the `synstand` group."""

    @group.command("calibrate")
    @MODEL_OPTION
    @click.option(
        "--synergies",
        "synergies_path",
        type=click.Path(exists=True, dir_okay=False),
        default=None,
        help="start set, e.g. a subject's extracted synergies (default: the model's own)",
    )
    @click.option(
        "--out", type=click.Path(dir_okay=False, path_type=Path), required=True, help="synergy TOML to write"
    )
    @click.option("--seed", type=int, default=0, show_default=True, help="seed of the CMA-ES search")
    @click.option(
        "--generations",
        type=click.IntRange(1, 100_000),
        default=rule.Settings.generations,
        show_default=True,
        help="CMA-ES generations of each search (at most, with --stall-generations)",
    )
    @click.option(
        "--stall-generations",
        type=click.IntRange(0, 100_000),
        default=rule.Settings.stall_generations,
        show_default=True,
        help="a search stops once its best improved by less than "
        f"{rule.Settings.stall_tolerance:g} over this many generations; 0 = run every generation",
    )
    @click.option(
        "--restarts",
        type=click.IntRange(1, 100),
        default=rule.Settings.restarts,
        show_default=True,
        help="independent CMA-ES searches (seeds SEED, SEED+1, …); the lowest cost is kept",
    )
    @click.option(
        "--feasible-restarts",
        type=click.IntRange(0, 100),
        default=rule.Settings.feasible_restarts,
        show_default=True,
        help="first stage: add searches while none has risen on its feet (stood, stayed up, the "
        "chair face within its limit), up to this many in all; 0 = exactly --restarts",
    )
    @THREADS_OPTION
    @click.option(
        "--checkpoint",
        type=click.Path(dir_okay=False, path_type=Path),
        default=None,
        help="search state saved after every generation; an existing one is resumed "
        "(one file per stage and search: STEM.stageN.seedS.SUFFIX)",
    )
    @FORCE_OPTION
    def calibrate_cmd(
        model_path: str | None,
        synergies_path: str | None,
        out: Path,
        seed: int,
        generations: int,
        stall_generations: int,
        restarts: int,
        feasible_restarts: int,
        threads: int,
        checkpoint: Path | None,
        force: bool,
    ) -> None:
        """Derive the nominal synergies of the closed-loop model by the calibration rule."""
        check_output(out, [model_path, synergies_path, checkpoint], force=force)
        if checkpoint is not None:
            check_output(checkpoint, [model_path, synergies_path], force=force, option="--checkpoint")
        model = load_model(model_path)
        if synergies_path:
            model = model.with_synergies(synergies_path)
        settings = rule.Settings(
            generations=generations,
            stall_generations=stall_generations,
            seed=seed,
            restarts=restarts,
            feasible_restarts=feasible_restarts,
        )
        with progress_bar() as prog:
            # With --feasible-restarts the total is the most the searches can take; the bar's
            # total becomes what they took once they end.
            task = prog.add_task("calibrate (CMA-ES generations)", total=rule.total_generations(settings))
            res = rule.calibrate(
                model,
                settings,
                threads=threads,
                checkpoint=checkpoint,
                progress=lambda g, _n, _b: prog.update(task, completed=g),
            )
            prog.update(task, total=prog.tasks[0].completed)
        start = synergies_path or "the model's own synergies"
        rule.write(out, model, res, settings, start)
        Console().print(
            f"{out}: cost {res.cost:.2f} (seed {res.seed}, best at generation {res.generation + 1}; "
            f"searches of at most {generations})"
        )
