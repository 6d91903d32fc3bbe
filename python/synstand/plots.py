"""Static figures (PNG, matplotlib): strategy maps over 2-D slices of a sweep.

A slice of an N-D sweep picks an x and a y axis (and optionally a facet axis); every other
axis is either *fixed* (to one of its values: given, or the one nearest the base model's
nominal value) or *aggregated* (all its values pooled per cell). Axes with many distinct
values (random designs) cannot be fixed: they are always aggregated, and x/y are binned.
Every figure title says which axes were fixed at what and which were aggregated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import polars as pl

from synstand import _core

SynstandError = _core.SynstandError

LABEL_COLOURS = {
    "stood_up": "#2ca02c",
    "fell_forward": "#d62728",
    "fell_backward": "#9467bd",
    "unable_to_lift": "#7f7f7f",
    "diverged": "#000000",
}
STRATEGY_COLOURS = {"momentum": "#ff7f0e", "stabilisation": "#1f77b4", "none": "#dddddd"}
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
        parts = []
        if self.fixed:
            parts.append("fixed: " + ", ".join(f"{k} = {v:g}" for k, v in self.fixed.items()))
        if self.aggregated:
            parts.append("aggregated over: " + ", ".join(self.aggregated))
        if self.binned:
            parts.append("binned: " + ", ".join(self.binned))
        return "; ".join(parts) or "no other axes"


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
                raise SynstandError(f"--fix {a}: a continuous (random-design) axis cannot be fixed; it is aggregated")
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
    for a, name in ((x, "x"), (y, "y")):
        if a is None:
            keys.append(name)
            continue
        if _is_grid(sub, a):
            sub = sub.with_columns(pl.col(a).alias(name))
        else:
            lo, hi = sub[a].min(), sub[a].max()
            w = (hi - lo) / bins if hi > lo else 1.0
            centre = lo + (((pl.col(a) - lo) / w).floor().clip(0, bins - 1) + 0.5) * w
            sub = sub.with_columns(centre.alias(name))
            binned.append(a)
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
            pl.col("strategy").cast(pl.String).filter(pl.col("label") == "stood_up").mode().sort().first().fill_null("none").alias("strategy"),
            (pl.col("strategy") == "momentum").mean().alias("share_momentum"),
        )
        .sort(keys)
    )
    return Slice(x, y, facet, cells, fixed, aggregated, binned, sub.height)


def _edges(v: np.ndarray) -> np.ndarray:
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5]) if v[0] == 0 else np.array([v[0] * 0.95, v[0] * 1.05])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def _grid(cells: pl.DataFrame, column: str, codes: Mapping[str, int] | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    xs = np.sort(cells["x"].unique().to_numpy())
    ys = np.sort(cells["y"].unique().to_numpy())
    z = np.full((len(ys), len(xs)), np.nan)
    xi = {v: i for i, v in enumerate(xs)}
    yi = {v: i for i, v in enumerate(ys)}
    for xv, yv, val in cells.select("x", "y", column).iter_rows():
        z[yi[yv], xi[xv]] = codes[val] if codes is not None else val
    return xs, ys, z


def paper_points(axes: Sequence[str], x: str, y: str | None, sl: Slice, nominal: Mapping[str, float]) -> list[tuple[float, float, str]]:
    """Where the paper's Fig. 8 points (δ3 ∈ {−100…100} ms, all else nominal) lie in the slice.

    A point is shown if its x/y position is inside the slice's range and every fixed axis is
    at the point's value (δ3 for synergy.3.onset_shift_s, nominal otherwise). Aggregated axes
    are pooled, so there the mark is the point's projection."""
    from synstand.sweep import PAPER_AXIS, PAPER_VALUES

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
        cx, cy = sl.cells["x"], sl.cells["y"]
        if cx.min() - 1e-12 <= px <= cx.max() + 1e-12 and cy.min() - 1e-12 <= py <= cy.max() + 1e-12:
            out.append((px, py, f"δ3 {d3 * 1000:g} ms"))
    # The same (x, y) reached by several δ3 (δ3 is not on x or y): one mark, joint label.
    merged: dict[tuple[float, float], list[str]] = {}
    for px, py, lab in out:
        merged.setdefault((px, py), []).append(lab)
    return [(px, py, ", ".join(labs) if len(labs) < 5 else "paper points (δ3 fixed/aggregated)") for (px, py), labs in merged.items()]


def strategy_map(
    sl: Slice,
    out: str | Path,
    title: str = "",
    paper: Sequence[tuple[float, float, str]] = (),
    facet_value: float | None = None,
) -> Path:
    """Two panels per facet value: outcome (label, or share stood_up if aggregated) and strategy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    facets: list[float | None] = [None]
    if sl.facet is not None:
        facets = [float(v) for v in np.sort(sl.cells["facet"].unique().to_numpy())]
    pooled = bool(sl.aggregated or sl.binned)
    row_h = 3.8 if sl.y is not None else 2.0
    fig, axs = plt.subplots(len(facets), 2, figsize=(11, row_h * len(facets) + 0.9), squeeze=False)
    labels = list(LABEL_COLOURS)
    strategies = list(STRATEGY_COLOURS)
    for r, fv in enumerate(facets):
        cells = sl.cells if fv is None else sl.cells.filter(pl.col("facet") == fv)
        a0, a1 = axs[r]
        if pooled:
            xs, ys, z = _grid(cells, "share_stood_up", None)
            im = a0.pcolormesh(_edges(xs), _edges(ys), z, cmap="RdYlGn", vmin=0, vmax=1, shading="flat")
            fig.colorbar(im, ax=a0, label="share stood_up")
            a0.set_title("outcome: share stood_up per cell")
        else:
            xs, ys, z = _grid(cells, "label", {k: i for i, k in enumerate(labels)})
            cmap = ListedColormap([LABEL_COLOURS[k] for k in labels])
            a0.pcolormesh(_edges(xs), _edges(ys), z, cmap=cmap, norm=BoundaryNorm(np.arange(len(labels) + 1) - 0.5, len(labels)), shading="flat")
            a0.set_title("outcome (label)")
            present = set(cells["label"].to_list())
            a0.legend(handles=[Patch(color=LABEL_COLOURS[k], label=k) for k in labels if k in present], fontsize=7, loc="best")
        xs, ys, z = _grid(cells, "strategy", {k: i for i, k in enumerate(strategies)})
        cmap = ListedColormap([STRATEGY_COLOURS[k] for k in strategies])
        a1.pcolormesh(_edges(xs), _edges(ys), z, cmap=cmap, norm=BoundaryNorm(np.arange(len(strategies) + 1) - 0.5, len(strategies)), shading="flat")
        a1.set_title("strategy (of stood_up" + (", majority per cell)" if pooled else ")"))
        present = set(cells["strategy"].to_list())
        a1.legend(handles=[Patch(color=STRATEGY_COLOURS[k], label=k) for k in strategies if k in present], fontsize=7, loc="best")
        for a in (a0, a1):
            a.set_xlabel(sl.x)
            if sl.y is None:
                a.set_yticks([])
            else:
                a.set_ylabel(sl.y)
            if fv is not None:
                a.set_title(f"{a.get_title()}\n{sl.facet} = {fv:g}", fontsize=9)
            for px, py, lab in paper:
                if fv is None or sl.facet is None or _paper_in_facet(sl.facet, fv, lab):
                    a.plot(px, py, marker="*", ms=13, mfc="white", mec="black", ls="none")
                    a.annotate(lab, (px, py), textcoords="offset points", xytext=(6, 6), fontsize=7)
    fig.suptitle((title + "\n" if title else "") + sl.describe() + (" — ★ the paper's Fig. 8 points" + (" (projected: pooled axes)" if sl.aggregated else "") if paper else ""), fontsize=9)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def _paper_in_facet(facet: str, fv: float, lab: str) -> bool:
    from synstand.sweep import PAPER_AXIS

    if facet != PAPER_AXIS:
        return True
    return f"δ3 {fv * 1000:g} ms" in lab


def axis_table(df: pl.DataFrame, axis: str) -> pl.DataFrame:
    """Share stood_up / stays_up / momentum per value of one axis (binned if continuous)."""
    col = pl.col(axis)
    if not _is_grid(df, axis):
        lo, hi = df[axis].min(), df[axis].max()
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
