"""`synstand motor-noise`: the nominal rise under the subject's own trial variability
(study/motor_noise.py)."""

from __future__ import annotations

import json
from pathlib import Path

import click
from rich.console import Console
from rich.table import Table

from synstand.cli._common import FORCE_OPTION, MODEL_OPTION, THREADS_OPTION, check_output, load_model
from synstand.data.subject import Variability
from synstand.study import motor_noise


def register(group: click.Group) -> None:
    """Add `motor-noise` to the `synstand` group."""

    @group.command("motor-noise")
    @MODEL_OPTION
    @click.option(
        "--synergies",
        "synergies_path",
        type=click.Path(exists=True, dir_okay=False),
        default=None,
        help="synergy set (default: the model's nominal set)",
    )
    @click.option(
        "--draws",
        "n_draws",
        type=click.IntRange(1, 1_000_000),
        default=motor_noise.DEFAULT_DRAWS,
        show_default=True,
        help="runs per mode",
    )
    @click.option("--seed", type=int, default=0, show_default=True, help="seed of the draws")
    @click.option(
        "--amplitude-sd",
        type=click.FloatRange(0.0, 0.5),
        default=Variability().amplitude_sd,
        show_default=True,
        help="σ of each synergy's amplitude factor (the reference subject's)",
    )
    @click.option(
        "--onset-sd-ms",
        type=click.FloatRange(0.0, 200.0),
        default=Variability().onset_sd_s * 1000,
        show_default=True,
        help="σ of each synergy's onset jitter, ms (the reference subject's)",
    )
    @click.option(
        "--out",
        type=click.Path(dir_okay=False, path_type=Path),
        default=None,
        help="also write the counts as JSON here",
    )
    @THREADS_OPTION
    @FORCE_OPTION
    def motor_noise_cmd(
        model_path: str | None,
        synergies_path: str | None,
        n_draws: int,
        seed: int,
        amplitude_sd: float,
        onset_sd_ms: float,
        out: Path | None,
        threads: int,
        force: bool,
    ) -> None:
        """Count the outcomes of the nominal rise under the subject's own trial-to-trial variability.

        DRAWS runs per mode, each synergy's amplitude ×(1 + N(0, σ_α)) and onset + N(0, σ_δ), in
        three modes (both, amplitudes only, onsets only): how robust the rise is to its own motor
        noise (study/motor_noise.py)."""
        if out is not None:
            check_output(out, [model_path, synergies_path], force=force)
        model = load_model(model_path)
        if synergies_path:
            model = model.with_synergies(synergies_path)
        var = Variability(amplitude_sd=amplitude_sd, onset_sd_s=onset_sd_ms / 1000)
        results = motor_noise.run(model, n_draws, seed, var, threads)
        con = Console()
        t = Table("mode", "stand and stay up", "outcome classes (runs)")
        for r in results:
            share = 100 * r.stand_and_stay_up / r.n_draws
            t.add_row(
                r.mode,
                f"{r.stand_and_stay_up} / {r.n_draws} ({share:.0f} %)",
                "; ".join(f"{k} {v}" for k, v in r.row()["counts"].items()),
            )
        con.print(t)
        con.print(
            f"model '{model.name}', σ_α = {amplitude_sd:g}, σ_δ = {onset_sd_ms:g} ms, seed {seed}",
            soft_wrap=True,
        )
        if out is not None:
            summary = {
                "model": model.name,
                "amplitude_sd": amplitude_sd,
                "onset_sd_s": onset_sd_ms / 1000,
                "seed": seed,
                "modes": [r.row() for r in results],
            }
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(json.dumps(summary, indent=1) + "\n")
            con.print(f"wrote {out}")
