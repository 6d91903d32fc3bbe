"""`synstand params` and `synstand fig8`: the model's parameters and the paper's Fig. 8 run."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import click
import numpy as np
import polars as pl
from rich.console import Console
from rich.table import Table

from synstand import _core
from synstand.model import Model
from synstand.simulate import simulate, trajectory_frame

JOINTS = _core.JOINT_NAMES


def _load_model(path: str | None) -> Model:
    return Model.from_toml(path) if path else Model.default()


def _fmt(v: float, digits: int = 3) -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def _read_fig8_axis(spec: Path) -> tuple[str, list[float], float]:
    try:
        doc = tomllib.loads(spec.read_text())
    except OSError as e:
        raise click.ClickException(f"cannot read {spec}: {e.strerror}") from None
    except tomllib.TOMLDecodeError as e:
        raise click.ClickException(f"{spec}: not valid TOML: {e}") from None
    axes = doc.get("axes", {})
    if len(axes) != 1:
        raise click.ClickException(f"{spec}: [axes] must hold exactly one axis (an onset shift), found {len(axes)}")
    (key, values), = axes.items()
    if not isinstance(values, list) or not values or not all(isinstance(v, (int, float)) for v in values):
        raise click.ClickException(f"{spec}: axis '{key}' must be a non-empty list of numbers")
    return key, [float(v) for v in values], float(doc.get("sweep", {}).get("duration_s", 3.0))


def register(group: click.Group) -> None:
    @group.command("params")
    @click.option("--model", "model_path", type=click.Path(dir_okay=False), help="model TOML (default: the bundled default model)")
    @click.option("--grep", default="", help="only paths containing this text")
    def params_cmd(model_path: str | None, grep: str) -> None:
        """List every model parameter: dotted path, value, unit and allowed range."""
        model = _load_model(model_path)
        table = Table("parameter", "value", "unit", "allowed", title=f"{model.name}: parameters")
        for path, value, unit, lo, hi in model.params():
            if grep in path:
                table.add_row(path, f"{value:.6g}", unit, f"[{lo:g}, {hi:g}]")
        for path, value in model.choices():
            if grep in path:
                table.add_row(path, value, "choice", "")
        Console(width=max(Console().width, 120)).print(table)

    @group.command("fig8")
    @click.argument("spec", type=click.Path(dir_okay=False), default="sweeps/paper_fig8.toml")
    @click.option("--out", "out_dir", type=click.Path(file_okay=False), default="out", show_default=True)
    @click.option("--model", "model_path", type=click.Path(dir_okay=False), help="model TOML (default: the bundled default model)")
    @click.option("--synergies", type=click.Path(dir_okay=False), help="synergy TOML replacing the model's nominal set")
    @click.option("--rrd/--no-rrd", default=True, show_default=True, help="also write OUT/paper_fig8.rrd (Rerun)")
    def fig8_cmd(spec: str, out_dir: str, model_path: str | None, synergies: str | None, rrd: bool) -> None:
        """The paper's Figure 8 experiment: shift one synergy's onset, print label, strategy and CoM metrics.

        Each run's trajectory is saved as OUT/fig8_<shift>.parquet; the table as OUT/fig8_summary.parquet.
        """
        key, shifts, duration = _read_fig8_axis(Path(spec))
        model = _load_model(model_path)
        if synergies:
            model = model.with_synergies(synergies)
        model.get(key)  # unknown path → a clear error before any run
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        rows, runs = [], []
        for shift in shifts:
            m = model.replace({key: shift})
            res = simulate(m, duration_s=duration)
            name = f"d3_{shift * 1000:+.0f}ms".replace("+", "") if key == "synergy.3.onset_shift_s" else f"{key}={shift:g}"
            trajectory_frame(res).write_parquet(out / f"fig8_{shift * 1000:+.0f}ms.parquet")
            o, mt = res.outcome, res.outcome.metrics
            rows.append({
                key: shift, "label": o.label, "strategy": o.strategy, "stays_up": o.stays_up,
                "fall_direction": o.fall_direction, **{k: mt[k] for k in _core.METRIC_NAMES},
            })
            runs.append((name, m, res))
        summary = pl.DataFrame(rows)
        summary.write_parquet(out / "fig8_summary.parquet")

        table = Table(title=f"Fig. 8: {key} (λ = {model.get('postural.delay_s') * 1000:.0f} ms, η = {model.get('outcome.height_threshold_m')} m)")
        for col in ("shift (ms)", "label", "strategy", "seat-off (s)", "CoM x at seat-off (m)", "CoM reaches η (s)",
                    "max CoM y (m)", "stays up", "later fall", "feedback share"):
            table.add_column(col)
        for r in rows:
            table.add_row(
                f"{r[key] * 1000:+.0f}", r["label"], r["strategy"], _fmt(r["seat_off_time_s"]), _fmt(r["com_x_at_seat_off_m"]),
                _fmt(r["time_com_reaches_eta_s"]), _fmt(r["max_com_height_m"]), "yes" if r["stays_up"] else "no",
                (f"{r['fall_direction']} at {r['fall_time_s']:.2f} s" if r["fall_direction"] else "—"), _fmt(r["feedback_torque_share"], 2),
            )
        console = Console(width=max(Console().width, 160))
        console.print(table)
        console.print("paper (Fig. 8): −100 ms fails to lift; −50 … +100 ms stand; −50 ms momentum, +50 ms stabilisation")
        console.print(f"trajectories: {out}/fig8_*.parquet; summary: {out / 'fig8_summary.parquet'}")
        if rrd:
            try:
                from synstand import record
            except ImportError:
                console.print("[yellow]Rerun recording skipped: synstand.record is not available[/]")
                return
            path = out / "paper_fig8.rrd"
            record.write_runs(path, runs)
            console.print(f"recording: {path} (open with `synstand view {path}`)")
