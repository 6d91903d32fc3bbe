"""A sweep's selection in one recording: the rows matching a Polars SQL condition re-simulated
(`record_sweep`), overlaid as in the paper's Fig. 8, beside the sweep's strategy map (`StrategyMap`)."""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import polars as pl
import rerun as rr

from synstand.model import Model
from synstand.simulate import Result, simulate
from synstand.sweep.store import read_results
from synstand.viz.entities import FLIP_Y
from synstand.viz.record import safe_run_name, write_runs
from synstand.viz.style import (
    MAP_AXES_COLOUR,
    PALETTE,
    Rgb,
    axis_label,
    axis_scale,
    fmt_value,
    parameter_units,
)


@dataclass
class StrategyMap:
    """Every point of a sweep on two of its axes, coloured by outcome class (`PALETTE`, as in
    `synstand map`'s PNG), labelled with its parameters and whether it stays up; `selected`
    {row position: run name} marks the re-simulated points; `units` {axis: unit} names the axes."""

    axes: list[str]
    values: dict[str, list[Any]]  # axis → value per point
    labels: list[str]
    strategies: list[str]
    selected: dict[int, str]
    stays_up: list[bool | None] | None = None
    units: dict[str, str] = field(default_factory=dict)

    def _coords(self, axis: str) -> tuple[np.ndarray, list[tuple[float, str]]]:
        vals = self.values[axis]
        try:
            x = np.asarray([float(v) for v in vals], dtype=np.float64)
            uniq = np.unique(x[np.isfinite(x)])
            lo, hi = (float(uniq.min()), float(uniq.max())) if len(uniq) else (0.0, 1.0)
            span = hi - lo if hi > lo else 1.0
            u = (x - lo) / span if hi > lo else np.full_like(x, 0.5)
            ticks_v = uniq if len(uniq) <= 9 else np.linspace(lo, hi, 5)
            scale = axis_scale(axis)  # ticks in the axis title's unit (onset shifts in ms)
            ticks = [(((v - lo) / span) if hi > lo else 0.5, fmt_value(v * scale)) for v in ticks_v]
        except (TypeError, ValueError):  # categorical (choices, booleans)
            cats = sorted({fmt_value(v) for v in vals})
            pos = {c: (i / (len(cats) - 1) if len(cats) > 1 else 0.5) for i, c in enumerate(cats)}
            u = np.asarray([pos[fmt_value(v)] for v in vals], dtype=np.float64)
            ticks = [(pos[c], c) for c in cats]
        return u, ticks

    def legend_entries(self) -> dict[str, Rgb]:
        """{outcome class: colour} of every class drawn on the map, in `PALETTE`'s order."""
        drawn = {PALETTE.outcome_class(lab, st) for lab, st in zip(self.labels, self.strategies)}
        known = PALETTE.outcome_classes()
        out = {k: c for k, c in known.items() if k in drawn}
        out.update({k: PALETTE.unknown for k in sorted(drawn - set(known))})
        return out

    def log(self, rec: rr.RecordingStream, run_colours: Mapping[str, Rgb]) -> None:
        """Log the map (points, selected rings, axes, ticks, legend) into `rec`."""
        n = len(self.labels)
        x_axis = self.axes[0] if self.axes else None
        y_axis = self.axes[1] if len(self.axes) > 1 else None
        ux, xt = self._coords(x_axis) if x_axis else (np.full(n, 0.5), [])
        uy, yt = self._coords(y_axis) if y_axis else (np.full(n, 0.5), [])
        xy = np.stack([ux, uy], axis=1)
        colours = [PALETTE.outcome(lab, st) for lab, st in zip(self.labels, self.strategies)]
        texts = []
        for i in range(n):
            p = ", ".join(f"{a}={fmt_value(self.values[a][i])}" for a in self.axes)
            up = self.stays_up[i] if self.stays_up is not None else None
            texts.append(
                f"{p}: {self.labels[i]}"
                + (f" ({self.strategies[i]})" if self.strategies[i] != "none" else "")
                + (
                    f", stays up: {fmt_value(bool(up))}"
                    if self.labels[i] == "stood_up" and up is not None
                    else ""
                )
            )
        base = "sweep/strategy_map"
        rec.log(base, FLIP_Y, static=True)
        rec.log(
            f"{base}/points",
            rr.Points2D(xy, colors=colours, radii=[0.02], labels=texts, show_labels=False, draw_order=[10.0]),
            static=True,
        )
        if self.selected:
            sel = sorted(self.selected)
            rec.log(
                f"{base}/selected",
                rr.Points2D(
                    xy[sel],
                    colors=[run_colours.get(self.selected[i], (0, 0, 0)) for i in sel],
                    radii=[0.035],
                    labels=[self.selected[i] for i in sel],
                    show_labels=False,
                    draw_order=[5.0],
                ),
                static=True,
            )
        frame = [[[-0.08, -0.08], [1.08, -0.08]], [[-0.08, -0.08], [-0.08, 1.08]]]
        rec.log(f"{base}/axes", rr.LineStrips2D(frame, colors=[MAP_AXES_COLOUR], radii=[0.003]), static=True)
        tick_pos = [[u, -0.14] for u, _ in xt] + [[-0.2, u] for u, _ in yt]
        tick_lab = [s for _, s in xt] + [s for _, s in yt]
        tick_pos += [[0.5, -0.24]] + ([[-0.2, 1.16]] if y_axis else [])
        tick_lab += [axis_label(x_axis, self.units.get(x_axis)) if x_axis else "point"] + (
            [axis_label(y_axis, self.units.get(y_axis))] if y_axis else []
        )
        rec.log(
            f"{base}/ticks",
            rr.Points2D(tick_pos, radii=[0.001], colors=[MAP_AXES_COLOUR], labels=tick_lab, show_labels=True),
            static=True,
        )
        legend = [
            "# strategy map",
            "",
            f"x: `{x_axis}`" + (f", y: `{y_axis}`" if y_axis else "") + f"; {n} sweep points.",
            "",
        ]
        if len(self.axes) > 2:
            legend += [
                f"Other axes ({', '.join(self.axes[2:])}) overlap on this slice; hover a point "
                "for its parameters.",
                "",
            ]
        legend += ["| colour | outcome |", "|---|---|"]
        legend += [f"| {PALETTE.hex(c)} | `{k}` |" for k, c in self.legend_entries().items()]
        legend += ["", "Large rings: the re-simulated points, in their run's colour."]
        rec.log(
            "sweep/legend",
            rr.TextDocument("\n".join(legend) + "\n", media_type=rr.MediaType.MARKDOWN),
            static=True,
        )


def _run_name_for(point: int, row: Mapping[str, Any], axes: Sequence[str]) -> str:
    """e.g. p0003_3.onset_shift_s-0.05_height_m0.5 (point index, then the last two parts of each
    axis path with its value)."""
    parts = []
    for a in axes:
        seg = [x for x in a.split(".") if x]
        short = ".".join(seg[-2:]) if len(seg) > 1 and seg[-2].isdigit() else seg[-1]
        parts.append(f"{short}{fmt_value(row[a])}")
    return safe_run_name(f"p{point:04d}_" + "_".join(parts))


#: The most AND/OR operators of a --where condition: Polars' SQL planner takes time growing
#: steeply with them (64: 0.05 s, 200: 0.7 s, 1000: 77 s measured); a list of values is one
#: `IN (…)` (10,000 values: 0.06 s).
MAX_WHERE_OPERATORS = 64
#: The longest --where condition, characters.
MAX_WHERE_CHARS = 64 << 10
_QUOTED = re.compile(r"'(?:[^']|'')*'|\"(?:[^\"]|\"\")*\"")
_BOOL_OP = re.compile(r"\b(?:AND|OR)\b", re.IGNORECASE)


def check_where(where: str) -> None:
    """Refuse a --where condition beyond `MAX_WHERE_CHARS` or `MAX_WHERE_OPERATORS` (a ValueError
    naming the limit and the IN (…) form), before Polars plans it."""
    if len(where) > MAX_WHERE_CHARS:
        raise ValueError(
            f"--where: {len(where)} characters exceed the limit of {MAX_WHERE_CHARS}: select fewer "
            "rows, or filter the table with Polars first"
        )
    n_ops = len(_BOOL_OP.findall(_QUOTED.sub("''", where)))
    if n_ops > MAX_WHERE_OPERATORS:
        raise ValueError(
            f"--where: {n_ops} AND/OR operators exceed the limit of {MAX_WHERE_OPERATORS}: write a "
            "list of values as one IN (…), e.g. point_index IN (3, 17, 42)"
        )


@dataclass
class SweepRecording:
    """What `record_sweep` wrote: path, rows matched and recorded, run names."""

    path: Path
    n_matched: int
    n_recorded: int
    run_names: list[str]


def record_sweep(
    sweep_dir: str | Path,
    where: str | None,
    out: str | Path,
    *,
    limit: int = 50,
    stride: int = 1,
    duration_s: float | None = None,
) -> SweepRecording:
    """Re-simulate the sweep rows matching the Polars SQL condition `where` (None: all rows) into
    one recording at `out`, with the sweep's strategy map. At most `limit` rows (in sweep order)
    are re-simulated; the rest are counted in the result and shown on the map only."""
    d = Path(sweep_dir)
    if not d.is_dir():
        raise OSError(f"{d}: not a sweep directory")
    if not isinstance(limit, int) or limit < 1:
        raise ValueError(f"limit must be a positive integer, got {limit!r}")
    results = read_results(d)
    df, model, axes = results.rows, results.base_model, results.axes
    if not axes:
        raise ValueError(
            f"{d}: cannot tell the sweep's axes (no sweep.json, no spec.toml [axes], no "
            "parameter-named columns)"
        )
    dur = float(duration_s) if duration_s is not None else results.duration_s

    df = df.with_row_index("__row")
    if where is not None and where.strip():
        check_where(where)
        try:
            cond = pl.sql_expr(where)
            sel = df.filter(cond)
        except Exception as e:  # polars raises several SQL/column/type error classes
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            if "; valid columns" in first:  # polars lists every column: name the useful ones
                first = (
                    first.split("; valid columns")[0]
                    + f"; columns include point_index, {', '.join(axes)}, label, strategy, "
                    "stays_up and every metric"
                )
            raise ValueError(
                f"--where {where!r}: {first} (Polars SQL; quote dotted column names, e.g. "
                f"'\"{axes[0]}\" < 0')"
            ) from None
    else:
        sel = df
    n_matched = sel.height
    if n_matched == 0:
        raise ValueError(f"--where {where!r}: no sweep row matches (the sweep has {df.height} rows)")
    take = sel.head(limit)
    rows = take.to_dicts()
    runs: list[tuple[str, Model, Result]] = []
    params: dict[str, dict[str, Any]] = {}
    selected: dict[int, str] = {}
    for row in rows:
        point = int(row["point_index"]) if row.get("point_index") is not None else int(row["__row"])
        name = _run_name_for(point, row, axes)
        changes = {a: (v.item() if hasattr(v, "item") else v) for a, v in ((a, row[a]) for a in axes)}
        m = model.replace(changes)
        res = simulate(m, duration_s=dur)
        stored = {k: row[k] for k in ("label", "strategy", "run_id") if k in row}
        if "label" in stored and stored["label"] != res.outcome.label:
            stored["note"] = (
                f"re-simulated label {res.outcome.label} differs from the stored {stored['label']}"
            )
        runs.append((name, m, res))
        params[name] = {**changes, **{f"sweep {k}": v for k, v in stored.items()}}
        selected[int(row["__row"])] = name
    smap = StrategyMap(
        axes=axes,
        values={a: df[a].to_list() for a in axes},
        labels=[str(x) for x in (df["label"].to_list() if "label" in df.columns else ["?"] * df.height)],
        strategies=[
            str(x) for x in (df["strategy"].to_list() if "strategy" in df.columns else ["none"] * df.height)
        ],
        selected=selected,
        stays_up=[None if v is None else bool(v) for v in df["stays_up"].to_list()]
        if "stays_up" in df.columns
        else None,
        units=parameter_units(model),
    )
    title = f"sweep {results.name}: {len(runs)} of {n_matched} matching rows" + (
        f" where {where}" if where else ""
    )
    path = write_runs(out, runs, stride=stride, title=title, params=params, strategy_map=smap)
    return SweepRecording(path, n_matched, len(runs), [r[0] for r in runs])
