"""Strategy maps of a sweep: 2-D slices of its results, per-axis tables and boundaries (the
figure itself is `synstand.viz.figures.strategy_map`).

A slice of an N-D sweep picks an x and a y axis (and optionally a facet axis); every other
axis is either *fixed* (to one of its values: given, or the one nearest the base model's
nominal value) or *aggregated* (all its values pooled per cell). Axes with many distinct
values (random designs) cannot be fixed: they are always aggregated, and x/y are binned.
Every figure title says which axes were fixed at what and which were aggregated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import polars as pl

from synstand.errors import SynstandError

#: The paper's Fig. 8 points: δ3 with every other parameter nominal.
PAPER_AXIS = "synergy.3.onset_shift_s"
PAPER_VALUES = (-0.10, -0.05, 0.0, 0.05, 0.10)
#: An axis with more distinct values than this is continuous: binned, never fixed.
MAX_GRID_VALUES = 60


@dataclass
class Slice:
    """Cells of a 2-D (or faceted) slice and how the other axes were handled."""

    x: str
    y: str | None  # None: a 1-D strip along x
    facet: str | None
    cells: pl.DataFrame  # facet?, x, y, n, share_stood_up, share_stays_up, label, strategy, share_momentum
    fixed: dict[str, float] = field(default_factory=dict)
    aggregated: list[str] = field(default_factory=list)
    binned: list[str] = field(default_factory=list)
    n_points: int = 0

    def describe(self) -> str:
        """How the other axes were handled, in words (for figure titles)."""
        parts = []
        if self.fixed:
            parts.append("fixed: " + ", ".join(f"{k} = {v:g}" for k, v in self.fixed.items()))
        if self.aggregated:
            parts.append("aggregated over: " + ", ".join(self.aggregated))
        if self.binned:
            parts.append("binned: " + ", ".join(self.binned))
        return "; ".join(parts) or "no other axes"


def _bounds(s: pl.Series) -> tuple[Any, Any]:
    """(min, max) of a column (Python scalars, as polars returns them)."""
    return s.min(), s.max()


def _is_grid(df: pl.DataFrame, axis: str) -> bool:
    return df[axis].n_unique() <= MAX_GRID_VALUES


def _nearest(values: np.ndarray, v: float) -> float:
    return float(values[np.argmin(np.abs(values - v))])


def make_slice(
    df: pl.DataFrame,
    axes: Sequence[str],
    x: str,
    y: str | None,
    facet: str | None = None,
    fix: Mapping[str, float] | None = None,
    aggregate: bool = False,
    nominal: Mapping[str, float] | None = None,
    bins: int = 20,
) -> Slice:
    """Cut a 2-D slice. Other axes: `fix` values (nearest existing value), else the value
    nearest `nominal`, or — with `aggregate`, or for continuous axes — pooled."""
    chosen = [a for a in (x, y, facet) if a is not None]
    for a in chosen:
        if a not in axes:
            raise SynstandError(f"axis '{a}' is not in this sweep: its axes are {list(axes)}")
    if len(set(chosen)) != len(chosen):
        raise SynstandError(f"--x, --y and --facet must be different axes (got {chosen})")
    fix = dict(fix or {})
    for a in fix:
        if a not in axes:
            raise SynstandError(f"--fix {a}: not an axis of this sweep ({list(axes)})")
        if a in chosen:
            raise SynstandError(f"--fix {a}: it is already the x, y or facet axis")
    nominal = dict(nominal or {})
    fixed: dict[str, float] = {}
    aggregated: list[str] = []
    for a in axes:
        if a in chosen:
            continue
        vals = np.sort(df[a].unique().to_numpy())
        if a in fix:
            if not _is_grid(df, a):
                raise SynstandError(
                    f"--fix {a}: a continuous (random-design) axis cannot be fixed; it is aggregated"
                )
            fixed[a] = _nearest(vals, float(fix[a]))
        elif aggregate or not _is_grid(df, a):
            aggregated.append(a)
        else:
            fixed[a] = _nearest(vals, nominal.get(a, float(np.median(vals))))
    sub = df
    for a, v in fixed.items():
        sub = sub.filter(pl.col(a) == v)
    binned = []
    keys = []
    if y is None:
        sub = sub.with_columns(pl.lit(0.0).alias("y"))
    for ax, name in ((x, "x"), (y, "y")):
        if ax is None:
            keys.append(name)
            continue
        if _is_grid(sub, ax):
            sub = sub.with_columns(pl.col(ax).alias(name))
        else:
            lo, hi = _bounds(sub[ax])
            w = (hi - lo) / bins if hi > lo else 1.0
            centre = lo + (((pl.col(ax) - lo) / w).floor().clip(0, bins - 1) + 0.5) * w
            sub = sub.with_columns(centre.alias(name))
            binned.append(ax)
        keys.append(name)
    if facet:
        sub = sub.with_columns(pl.col(facet).alias("facet"))
        keys = ["facet", *keys]
    cells = (
        sub.group_by(keys)
        .agg(
            pl.len().alias("n"),
            (pl.col("label") == "stood_up").mean().alias("share_stood_up"),
            pl.col("stays_up").mean().alias("share_stays_up"),
            pl.col("label").cast(pl.String).mode().sort().first().alias("label"),
            pl.col("strategy")
            .cast(pl.String)
            .filter(pl.col("label") == "stood_up")
            .mode()
            .sort()
            .first()
            .fill_null("none")
            .alias("strategy"),
            (pl.col("strategy") == "momentum").mean().alias("share_momentum"),
        )
        .sort(keys)
    )
    return Slice(x, y, facet, cells, fixed, aggregated, binned, sub.height)


def paper_points(
    axes: Sequence[str], x: str, y: str | None, sl: Slice, nominal: Mapping[str, float]
) -> list[tuple[float, float, str]]:
    """Where the paper's Fig. 8 points (δ3 ∈ {−100…100} ms, all else nominal) lie in the slice.

    A point is shown if its x/y position is inside the slice's range and every fixed axis is
    at the point's value (δ3 for synergy.3.onset_shift_s, nominal otherwise). Aggregated axes
    are pooled, so there the mark is the point's projection."""
    out = []
    for d3 in PAPER_VALUES:

        def value(a: str) -> float | None:
            return d3 if a == PAPER_AXIS else nominal.get(a)

        ok = True
        for a, v in sl.fixed.items():
            pv = value(a)
            if pv is None or not np.isclose(v, pv, atol=1e-12):
                ok = False
        if sl.facet is not None:
            ok = ok and value(sl.facet) is not None
        px, py = value(x), (0.0 if y is None else value(y))
        if not ok or px is None or py is None:
            continue
        (x0, x1), (y0, y1) = _bounds(sl.cells["x"]), _bounds(sl.cells["y"])
        if x0 - 1e-12 <= px <= x1 + 1e-12 and y0 - 1e-12 <= py <= y1 + 1e-12:
            out.append((px, py, f"δ3 {d3 * 1000:g} ms"))
    # The same (x, y) reached by several δ3 (δ3 is not on x or y): one mark, joint label.
    merged: dict[tuple[float, float], list[str]] = {}
    for px, py, lab in out:
        merged.setdefault((px, py), []).append(lab)
    return [
        (px, py, ", ".join(labs) if len(labs) < 5 else "paper points (δ3 fixed/aggregated)")
        for (px, py), labs in merged.items()
    ]


def axis_table(df: pl.DataFrame, axis: str) -> pl.DataFrame:
    """Share stood_up / stays_up / momentum per value of one axis (binned if continuous)."""
    col = pl.col(axis)
    if not _is_grid(df, axis):
        lo, hi = _bounds(df[axis])
        w = (hi - lo) / 10 if hi > lo else 1.0
        col = (lo + (((pl.col(axis) - lo) / w).floor().clip(0, 9) + 0.5) * w).alias(axis)
    return (
        df.group_by(col)
        .agg(
            pl.len().alias("n"),
            (pl.col("label") == "stood_up").mean().round(3).alias("share_stood_up"),
            pl.col("stays_up").mean().round(3).alias("share_stays_up"),
            (pl.col("strategy") == "momentum").mean().round(3).alias("share_momentum"),
            (pl.col("strategy") == "stabilisation").mean().round(3).alias("share_stabilisation"),
        )
        .sort(axis)
    )


def boundaries(sl: Slice, column: str = "strategy") -> pl.DataFrame:
    """Where `column` (strategy or label) changes along x, for each y (and facet) in the slice."""
    keys = (["facet"] if sl.facet else []) + ["y"]
    c = sl.cells.sort(*keys, "x")
    prev = pl.col(column).shift(1).over(keys)
    px = pl.col("x").shift(1).over(keys)
    out = (
        c.with_columns(prev.alias("from"), px.alias("x_before"))
        .filter(pl.col("from").is_not_null() & (pl.col("from") != pl.col(column)))
        .select(*keys, pl.col("from"), pl.col(column).alias("to"), "x_before", pl.col("x").alias("x_after"))
    )
    names = {"x_before": f"{sl.x} before", "x_after": f"{sl.x} after"}
    if sl.y is None:
        out = out.drop("y")
    else:
        names["y"] = sl.y
    if sl.facet:
        names["facet"] = sl.facet
    return out.rename(names)


def summary_lines(sl: Slice) -> list[str]:
    """A few lines on a slice: cells per outcome class (stood_up by strategy), how many successes
    stay up, and how many label and strategy boundaries lie along x."""
    c = sl.cells
    pooled = bool(sl.aggregated or sl.binned)
    lines = [
        f"{c.height} cells from {sl.n_points} points" + (" (pooled: majority per cell)" if pooled else "")
    ]
    cls = c.select(
        pl.when(pl.col("label") == "stood_up")
        .then(pl.concat_str([pl.col("label"), pl.col("strategy")], separator="/"))
        .otherwise(pl.col("label"))
        .alias("class")
    )["class"]
    counts = cls.value_counts(sort=True)
    lines.append("outcome: " + ", ".join(f"{k} {n}" for k, n in counts.iter_rows()))
    up = c.filter(pl.col("label") == "stood_up")
    if pooled:
        up_share = float(c["share_stood_up"].to_numpy().mean())
        stays_share = float(c["share_stays_up"].to_numpy().mean())
        lines.append(f"share stood_up {up_share:.2f}, share staying up {stays_share:.2f} (mean over cells)")
    else:
        stays = int((up["share_stays_up"] >= 0.5).sum()) if up.height else 0
        lines.append(f"stays up: {stays} of {up.height} stood_up cells")
    n_label, n_strategy = boundaries(sl, "label").height, boundaries(sl, "strategy").height
    lines.append(f"boundaries along x: {n_label} label, {n_strategy} strategy changes")
    return lines
