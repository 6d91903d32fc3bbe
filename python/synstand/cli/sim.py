"""`synstand params` and `synstand fig8`: the model's parameters and the paper's Fig. 8 run."""

from __future__ import annotations

import math

import click
from rich.console import Console
from rich.table import Table

from synstand.cli._common import FORCE_OPTION, check_output, load_model
from synstand.study import boundaries as study_boundaries
from synstand.study import fig8


def _fmt(v: float, digits: int = 3) -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def register(group: click.Group) -> None:
    """Add `params` and `fig8` to the `synstand` group."""

    @group.command("params")
    @click.option(
        "--model",
        "model_path",
        type=click.Path(dir_okay=False),
        help="model TOML (default: the bundled default model)",
    )
    @click.option("--grep", default="", help="only paths containing this text")
    def params_cmd(model_path: str | None, grep: str) -> None:
        """List every model parameter: dotted path, value, unit and allowed range."""
        model = load_model(model_path)
        table = Table("parameter", "value", "unit", "allowed", title=f"{model.name}: parameters")
        for path, value, unit, lo, hi in model.params():
            if grep in path:
                table.add_row(path, f"{value:.6g}", unit, f"[{lo:g}, {hi:g}]")
        for path, choice in model.choices():
            if grep in path:
                table.add_row(path, choice, "choice", "")
        Console(width=max(Console().width, 120)).print(table)

    @group.command("fig8")
    @click.argument("spec", type=click.Path(dir_okay=False), default=fig8.DEFAULT_SPEC)
    @click.option("--out", "out_dir", type=click.Path(file_okay=False), default="out", show_default=True)
    @click.option(
        "--model",
        "model_path",
        type=click.Path(dir_okay=False),
        help="model TOML (default: the bundled default model)",
    )
    @click.option(
        "--synergies", type=click.Path(dir_okay=False), help="synergy TOML replacing the model's nominal set"
    )
    @click.option(
        "--rrd/--no-rrd", default=True, show_default=True, help="also write OUT/paper_fig8.rrd (Rerun)"
    )
    @click.option(
        "--boundaries",
        is_flag=True,
        help="also find the outcome-class boundaries along the axis (−200 … +200 ms, to 0.5 ms) and "
        "the paper's five points' distance to the nearest one",
    )
    @FORCE_OPTION
    def fig8_cmd(
        spec: str,
        out_dir: str,
        model_path: str | None,
        synergies: str | None,
        rrd: bool,
        boundaries: bool,
        force: bool,
    ) -> None:
        """The paper's Figure 8 experiment: shift one synergy's onset, print label, strategy and CoM metrics.

        Each run's trajectory is saved as OUT/fig8_<index>_<value><unit>.parquet (e.g.
        fig8_1_-50ms.parquet); the table as OUT/fig8_summary.parquet.
        """
        check_output(out_dir, [spec, model_path, synergies], force=force)
        res = fig8.run(spec, out_dir, model_path, synergies)
        key, model, rows, out = res.key, res.model, res.rows, res.out
        table = Table(
            title=f"Fig. 8: {key} (λ = {model.get('postural.delay_s') * 1000:.0f} ms, η = "
            f"{model.get('outcome.height_threshold_m')} m)"
        )
        for col in (
            "shift (ms)",
            "label",
            "strategy",
            "seat-off (s)",
            "CoM x at seat-off (m)",
            "CoM reaches η (s)",
            "max CoM y (m)",
            "stays up",
            "later fall",
            "feedback share",
        ):
            table.add_column(col)
        for r in rows:
            table.add_row(
                f"{r[key] * 1000:+.0f}",
                r["label"],
                r["strategy"],
                _fmt(r["seat_off_time_s"]),
                _fmt(r["com_x_at_seat_off_m"]),
                _fmt(r["time_com_reaches_eta_s"]),
                _fmt(r["max_com_height_m"]),
                "yes" if r["stays_up"] else "no",
                (f"{r['fall_direction']} at {r['fall_time_s']:.2f} s" if r["fall_direction"] else "—"),
                _fmt(r["feedback_torque_share"], 2),
            )
        console = Console(width=max(Console().width, 160))
        console.print(table)
        console.print(
            "paper (Fig. 8): at −100 ms the CoM never reaches η (a failure); −50 … +100 ms stand; "
            "−50 ms momentum, +50 ms stabilisation"
        )
        console.print(f"trajectories: {out}/fig8_*.parquet; summary: {out / 'fig8_summary.parquet'}")
        if rrd:
            path = fig8.write_recording(res)
            console.print(f"recording: {path} (open with `synstand view {path}`)")
        if boundaries:
            found = study_boundaries.find(model, key)
            bt = Table("boundary (ms)", "bracket (ms)", "below", "above", title=f"boundaries along {key}")
            for b in found:
                bt.add_row(
                    f"{b.at_s * 1000:+.2f}",
                    f"{b.below_s * 1000:+.2f} … {b.above_s * 1000:+.2f}",
                    b.class_below,
                    b.class_above,
                )
            console.print(bt)
            near = study_boundaries.margins(found)
            console.print(
                "distance of the paper's points to the nearest boundary: "
                + ", ".join(f"{p * 1000:+.0f} ms: {d * 1000:.1f} ms" for p, d in near.items())
            )
