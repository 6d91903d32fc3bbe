# Over 400 lines: the paper's Figs. 4–8 and the strategy map, one function each.
"""The paper's figures (PNG, matplotlib, Agg), drawn from one `synstand reproduce` run.

- Fig. 4: mean R² (± range over trials) versus N, the 95 % line, the chosen N;
- Fig. 5: spatial patterns W (bars) and temporal patterns C (mean ± sd over trials) with their trapezoids;
- Fig. 6: joint torques from the synergies (muscles) vs feedback: postural control and, separately,
  the intrinsic impedance, per joint;
- Fig. 7: simulated vs reference joint angles (with the trials' measured angles), and hip (chair) /
  foot (floor) reaction forces vs the trials' force plates;
- Fig. 8: CoM paths of the onset sweep over the feet support area and η, and stick-figure strips of
  three runs (δ3 = −100, −50, +50 ms: the paper's failure, momentum and stabilisation cases);
- `strategy_map`: a sweep slice's outcome and strategy panels (`synstand map`).

Figures 6–8 are drawn for each synergy set (`extracted`, `nominal`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from synstand._core import JOINT_NAMES, MUSCLE_NAMES
from synstand.data.patterns import trapezoid
from synstand.extras import require
from synstand.sweep.maps import PAPER_AXIS, Slice
from synstand.viz.style import PALETTE, axis_label, axis_scale, hex_colour

# matplotlib is the `plots` extra: without it this module imports, and drawing a figure fails with
# one line naming the extra (`require`).
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch
    from matplotlib.ticker import FuncFormatter
except ModuleNotFoundError as e:
    if e.name != "matplotlib":
        raise

DPI = 110
STRIP_SHIFTS = (-0.10, -0.05, 0.05)
STRIP_TIMES_S = (0.0, 0.5, 0.8, 1.0, 1.2, 1.4, 1.6, 2.0, 2.5, 3.0)


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _synthetic_tag(summary: Mapping[str, Any]) -> str:
    return " — synthetic trials: consistency check, not a validation" if summary["synthetic"] else ""


def fig4(path: Path, summary: Mapping[str, Any]) -> Path:
    """Fig. 4: mean R² vs N with the trials' range, the 95 % line and the chosen N."""
    e = summary["extraction"]
    ns = sorted(int(k) for k in e["r2_mean"])
    mean = np.array([e["r2_mean"][str(n)] for n in ns])
    lo = np.array([e["r2_min"][str(n)] for n in ns])
    hi = np.array([e["r2_max"][str(n)] for n in ns])
    fig, ax = plt.subplots(figsize=(6, 4.2), layout="constrained")
    ax.errorbar(
        ns,
        mean,
        yerr=[mean - lo, hi - mean],
        marker="o",
        capsize=3,
        color="#1f77b4",
        label="mean R² (bars: min–max over trials)",
    )
    ax.axhline(0.95, color="#d62728", ls="--", lw=1, label="95 %")
    k = e["n_chosen"]
    ax.plot(
        [k], [e["r2_mean"][str(k)]], marker="*", ms=16, color="#d62728", ls="none", label=f"chosen N = {k}"
    )
    ax.set_xlabel("number of synergies N")
    ax.set_ylabel("R² (uncentred VAF)")
    ax.set_xticks(ns)
    ax.set_ylim(max(0.0, min(lo.min(), 0.9) - 0.05), 1.005)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(
        f"Fig. 4: R² vs N ({len(summary['trials'])} "
        f"trials){' — synthetic trials' if summary['synthetic'] else ''}",
        fontsize=10,
    )
    return _save(fig, path)


def fig5(path: Path, summary: Mapping[str, Any], ex: Any) -> Path:
    """Fig. 5: spatial patterns W and temporal patterns C with their trapezoids."""
    a = ex.analysis
    n = a.n
    w = ex.W12
    t = a.t
    mc, sd = a.mean_pattern(), a.C.std(axis=0)
    fig, axes = plt.subplots(
        n,
        2,
        figsize=(10, 1.9 * n + 0.8),
        layout="constrained",
        squeeze=False,
        gridspec_kw={"width_ratios": [1, 1.4]},
    )
    x = np.arange(len(MUSCLE_NAMES))
    for j in range(n):
        axw, axc = axes[j]
        axw.bar(x, w[:, j], color="#1f77b4")
        axw.set_xticks(x, MUSCLE_NAMES if j == n - 1 else [""] * len(x), rotation=90, fontsize=8)
        axw.set_ylim(0, 1.05)
        axw.set_ylabel(f"S{j + 1}")
        axc.fill_between(
            t,
            mc[j] - sd[j],
            mc[j] + sd[j],
            color="#aaaaaa",
            alpha=0.5,
            lw=0,
            label="C: mean ± sd over trials",
        )
        axc.plot(t, mc[j], color="#333333", lw=1)
        tr = a.trapezoids[j]
        axc.plot(
            t,
            trapezoid(
                t, tr["onset_s"], tr["rise_end_s"], tr["plateau_end_s"], tr["offset_s"], tr["amplitude"]
            ),
            color="#d62728",
            lw=1.5,
            label="trapezoid",
        )
        axc.axvline(0.0, color="k", lw=0.6, ls=":")
        axc.set_xlim(t[0], t[-1])
        if j == n - 1:
            axc.set_xlabel("time from seat-off (s)")
        if j == 0:
            axc.legend(fontsize=7, loc="upper right")
            axw.set_title("spatial patterns W (unit max)", fontsize=9)
            axc.set_title("temporal patterns C", fontsize=9)
    fig.suptitle(
        f"Fig. 5: extracted synergies (N = {n}){' — synthetic trials' if summary['synthetic'] else ''}",
        fontsize=10,
    )
    return _save(fig, path)


def fig6(path: Path, key: str, result: Any) -> Path:
    """Fig. 6: joint torques of the synergies vs postural control and impedance (δ3 = 0)."""
    tr = result.trajectory
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), layout="constrained", sharex=True)
    for k, ax in enumerate(axes.flat):
        synergy = tr.torque_muscle[:, k] - tr.torque_tone[:, k]
        ax.plot(tr.t, synergy, color="#1f77b4", lw=1.5, label="synergies (muscles)")
        ax.plot(tr.t, tr.torque_postural[:, k], color="#d62728", lw=1, label="postural / stance control")
        ax.plot(tr.t, tr.torque_intrinsic[:, k], color="#2ca02c", lw=1, label="short-range stiffness")
        ax.plot(tr.t, tr.torque_tone[:, k], color="#9467bd", lw=1, label="stance tone")
        if np.any(tr.torque_impedance[:, k]):
            ax.plot(tr.t, tr.torque_impedance[:, k], color="#ff7f0e", lw=1, label="joint impedance")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_title(JOINT_NAMES[k], fontsize=9)
        ax.set_ylabel("torque (N·m)")
        ax.grid(alpha=0.3)
        if k >= 2:
            ax.set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=7)
    mt = result.outcome.metrics
    fig.suptitle(
        f"Fig. 6: joint torques, {key} synergies, δ3 = 0 ({result.outcome.label}); feedback share "
        f"{mt['feedback_torque_share']:.1%} (postural {mt['postural_torque_share']:.1%}, "
        f"impedance {mt['impedance_torque_share']:.1%}, short-range stiffness "
        f"{mt['intrinsic_torque_share']:.1%})",
        fontsize=10,
    )
    return _save(fig, path)


def fig7(
    path: Path, key: str, result: Any, summary: Mapping[str, Any], trials: Mapping[str, np.ndarray]
) -> Path:
    """Fig. 7: simulated vs reference/measured joint angles and reaction forces (δ3 = 0)."""
    tr = result.trajectory
    fig, axes = plt.subplots(2, 4, figsize=(14, 6.2), layout="constrained")
    ts = trials["t_sim"]
    for k in range(4):
        ax = axes[0, k]
        m, s = np.degrees(trials["q_mean"][:, k]), np.degrees(trials["q_sd"][:, k])
        ax.fill_between(ts, m - s, m + s, color="#bbbbbb", alpha=0.6, lw=0, label="trials (mean ± sd)")
        ax.plot(tr.t, np.degrees(tr.reference_q[:, k]), color="k", ls="--", lw=1, label="reference")
        ax.plot(tr.t, np.degrees(tr.q[:, k]), color="#1f77b4", lw=1.5, label="simulated")
        ax.set_title(f"{JOINT_NAMES[k]} angle", fontsize=9)
        ax.set_ylabel("deg")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    panels = [
        ("seat", "force_chair", 0, "hip (chair) force, forward"),
        ("seat", "force_chair", 1, "hip (chair) force, up"),
        ("feet", "force_floor", 0, "foot (floor) force, forward"),
        ("feet", "force_floor", 1, "foot (floor) force, up"),
    ]
    for ax, (plate, attr, c, title) in zip(axes[1], panels):
        if f"{plate}_mean" in trials:
            m, s = trials[f"{plate}_mean"][:, c], trials[f"{plate}_sd"][:, c]
            ax.fill_between(
                ts, m - s, m + s, color="#bbbbbb", alpha=0.6, lw=0, label="force plate (mean ± sd)"
            )
            ax.plot(ts, m, color="#555555", lw=0.8)
        ax.plot(tr.t, getattr(tr, attr)[:, c], color="#1f77b4", lw=1.2, label="simulated")
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("N")
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
    axes[1, 0].legend(fontsize=7)
    fig.suptitle(
        f"Fig. 7: simulated vs reference/measured, {key} synergies, δ3 = 0 "
        f"({result.outcome.label}){_synthetic_tag(summary)}",
        fontsize=10,
    )
    return _save(fig, path)


def _stick(ax: plt.Axes, pts: np.ndarray, dx: float, colour: str, alpha: float) -> None:
    ax.plot(pts[:, 0] + dx, pts[:, 1], "-o", color=colour, lw=1.5, ms=2.5, alpha=alpha)


def run_hex_colours(runs: Mapping[float, Any]) -> dict[float, str]:
    """{shift: colour} of the Fig. 8 runs: `PALETTE`'s run colours in order of the shift, as in the
    Fig. 8 recording (`synstand.study.fig8.write_recording` logs the runs in that order)."""
    order = sorted(runs)
    return {d: hex_colour(c) for d, c in zip(order, PALETTE.run_colours(len(order)))}


def fig8(path: Path, key: str, set_runs: Any, summary: Mapping[str, Any]) -> Path:
    """Fig. 8: CoM paths of the onset sweep and stick-figure strips of three runs."""
    model = set_runs.model
    runs = set_runs.runs
    x0, x1 = summary["support_x_m"]
    eta = summary["height_threshold_m"]
    strips = [d for d in STRIP_SHIFTS if d in runs]
    fig = plt.figure(figsize=(13, 4.2 + 2.6 * len(strips)), layout="constrained")
    gs = fig.add_gridspec(1 + len(strips), 3, height_ratios=[1.6] + [1.0] * len(strips))
    ax = fig.add_subplot(gs[0, 0])
    ax.axvspan(x0, x1, color="#2ca02c", alpha=0.12, label="feet support area")
    ax.axhline(eta, color="k", ls="--", lw=1, label=f"η = {eta:g} m")
    axx, axy = fig.add_subplot(gs[0, 1]), fig.add_subplot(gs[0, 2])
    axx.axhspan(x0, x1, color="#2ca02c", alpha=0.12)
    axy.axhline(eta, color="k", ls="--", lw=1)
    colours = run_hex_colours(runs)
    for d, r in runs.items():
        tr, o = r.trajectory, r.outcome
        c = colours[d]
        lab = f"δ3 = {d * 1000:+.0f} ms: {o.label}" + (f", {o.strategy}" if o.strategy != "none" else "")
        ax.plot(tr.com[:, 0], tr.com[:, 1], color=c, lw=1.3, label=lab)
        axx.plot(tr.t, tr.com[:, 0], color=c, lw=1.2)
        axy.plot(tr.t, tr.com[:, 1], color=c, lw=1.2)
        so = o.metrics.get("lift_off_time_s", float("nan"))
        if np.isfinite(so):
            i = min(int(np.searchsorted(tr.t, so)), len(tr.t) - 1)
            ax.plot(tr.com[i, 0], tr.com[i, 1], "o", color=c, ms=5)
    ax.set_xlabel("CoM x (m)")
    ax.set_ylabel("CoM y (m)")
    ax.set_xlim(-0.5, 0.45)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title("CoM paths (dots: lift-off)", fontsize=9)
    axx.set_title("CoM x vs time (band: support area)", fontsize=9)
    axy.set_title("CoM y vs time", fontsize=9)
    for a_ in (axx, axy):
        a_.set_xlabel("time (s)")
        a_.grid(alpha=0.3)
    axx.set_ylim(-0.6, 0.5)
    h = model.get("chair.height_m")
    for row, d in enumerate(strips, start=1):
        sa = fig.add_subplot(gs[row, :])
        tr, o = runs[d].trajectory, runs[d].outcome
        spacing = 0.9
        for k, ts in enumerate(STRIP_TIMES_S):
            i = min(int(np.searchsorted(tr.t, ts)), len(tr.t) - 1)
            pts = model.joint_positions(tr.q[i])
            dx = k * spacing
            sa.plot([dx - 0.6, dx - 0.1], [h, h], color="#8c564b", lw=3, alpha=0.5)
            sa.plot([dx + x0, dx + x1], [0, 0], color="#2ca02c", lw=4, alpha=0.5)
            _stick(sa, pts, dx, colours[d], 1.0)
            sa.plot(tr.com[i, 0] + dx, tr.com[i, 1], "x", color="k", ms=5)
            sa.text(dx, -0.12, f"{tr.t[i]:.1f} s", ha="center", fontsize=7)
        sa.axhline(eta, color="k", ls="--", lw=0.6)
        sa.set_aspect("equal")
        sa.set_xlim(-0.75, spacing * (len(STRIP_TIMES_S) - 1) + 0.6)
        sa.set_ylim(-0.2, 1.9)
        sa.set_yticks([])
        sa.set_xticks([])
        later = f" (falls {o.fall_direction} later)" if o.label == "stood_up" and not o.stays_up else ""
        sa.set_title(
            f"δ3 = {d * 1000:+.0f} ms: {o.label}{later}, strategy {o.strategy}, x_CoM at lift-off "
            f"{o.metrics.get('com_x_at_lift_off_m', float('nan')):+.3f} m (x: CoM; green: "
            "support area; brown: seat)",
            fontsize=9,
        )
    fig.suptitle(f"Fig. 8: onset of synergy {set_runs.shifted} shifted by δ3, {key} synergies", fontsize=10)
    return _save(fig, path)


def all_figures(
    out: Path, summary: Mapping[str, Any], ex: Any, sets: Mapping[str, Any], trials: Mapping[str, np.ndarray]
) -> dict[str, Path]:
    """Figures 4–8 of one reproduction into `out`: {figure key: path}."""
    require("matplotlib", "plots", "drawing the figures")
    figs = {"fig4": fig4(out / "fig4_r2.png", summary), "fig5": fig5(out / "fig5_synergies.png", summary, ex)}
    for key, sr in sets.items():
        figs[f"fig6_{key}"] = fig6(out / f"fig6_torques_{key}.png", key, sr.nominal)
        figs[f"fig7_{key}"] = fig7(out / f"fig7_angles_forces_{key}.png", key, sr.nominal, summary, trials)
        figs[f"fig8_{key}"] = fig8(out / f"fig8_onset_sweep_{key}.png", key, sr, summary)
    return figs


# Strategy maps of a sweep (`synstand map`) ---------------------------------------------------------


def _edges(v: np.ndarray) -> np.ndarray:
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5]) if v[0] == 0 else np.array([v[0] * 0.95, v[0] * 1.05])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def _grid(
    cells: pl.DataFrame, column: str, codes: Mapping[str, int] | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    xs = np.sort(cells["x"].unique().to_numpy())
    ys = np.sort(cells["y"].unique().to_numpy())
    z = np.full((len(ys), len(xs)), np.nan)
    xi = {v: i for i, v in enumerate(xs)}
    yi = {v: i for i, v in enumerate(ys)}
    for xv, yv, val in cells.select("x", "y", column).iter_rows():
        z[yi[yv], xi[xv]] = codes[val] if codes is not None else val
    return xs, ys, z


def _categories(
    ax: plt.Axes, cells: pl.DataFrame, column: str, colours: Mapping[str, str], title: str
) -> list[str]:
    """One categorical panel: each cell coloured by its `column` value, a legend entry for every
    value drawn (in `colours`' order). Returns the legend's entries."""
    names = list(colours)
    unknown = sorted(set(cells[column].to_list()) - set(names))
    if unknown:
        raise ValueError(f"no colour for {column} value(s) {unknown}")
    xs, ys, z = _grid(cells, column, {k: i for i, k in enumerate(names)})
    ax.pcolormesh(
        _edges(xs),
        _edges(ys),
        z,
        cmap=ListedColormap([colours[k] for k in names]),
        norm=BoundaryNorm(np.arange(len(names) + 1) - 0.5, len(names)),
        shading="flat",
    )
    ax.set_title(title)
    present = set(cells[column].to_list())
    entries = [k for k in names if k in present]
    ax.legend(
        handles=[Patch(color=colours[k], label=k) for k in entries],
        fontsize=7,
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        borderaxespad=0.0,
    )
    return entries


def _stays_up_class(share: float, label: str) -> str:
    if label != "stood_up":
        return "no success"
    return "yes" if share >= 0.5 else "falls later"


def _with_classes(cells: pl.DataFrame) -> pl.DataFrame:
    """The cells with their outcome class and stays-up class (`PALETTE`'s keys)."""
    return cells.with_columns(
        pl.struct("label", "strategy")
        .map_elements(lambda r: PALETTE.outcome_class(r["label"], r["strategy"]), return_dtype=pl.Utf8)
        .alias("outcome_class"),
        pl.struct("share_stays_up", "label")
        .map_elements(lambda r: _stays_up_class(r["share_stays_up"], r["label"]), return_dtype=pl.Utf8)
        .alias("stays_up_class"),
    )


def _label_axis(ax: plt.Axes, which: str, path: str, units: Mapping[str, str]) -> None:
    """Name the axis with the parameter's meaning and unit; ticks in the display unit (e.g. ms)."""
    scale = axis_scale(path)
    (ax.set_xlabel if which == "x" else ax.set_ylabel)(axis_label(path, units.get(path)))
    if scale != 1.0:
        axis = ax.xaxis if which == "x" else ax.yaxis
        axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v * scale:g}"))


def strategy_map(
    sl: Slice,
    out: str | Path,
    title: str = "",
    paper: Sequence[tuple[float, float, str]] = (),
    facet_value: float | None = None,
    units: Mapping[str, str] | None = None,
) -> Path:
    """`strategy_map_figure` saved as a PNG at `out` (parents created). Returns the path."""
    fig = strategy_map_figure(sl, title, paper, units)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def strategy_map_figure(
    sl: Slice,
    title: str = "",
    paper: Sequence[tuple[float, float, str]] = (),
    units: Mapping[str, str] | None = None,
) -> plt.Figure:
    """The panels of a slice, a row per facet value. One cell per grid point: outcome class (label,
    a success split by strategy: `PALETTE`, as in the Rerun map) and whether a success stays up;
    pooled cells (aggregated or binned): share stood_up, majority strategy, share staying up.
    Axes are named with their meaning and unit (`units`: {parameter path: unit})."""
    require("matplotlib", "plots", "drawing the strategy map")
    units = units or {}
    facets: list[float | None] = [None]
    if sl.facet is not None:
        facets = [float(v) for v in np.sort(sl.cells["facet"].unique().to_numpy())]
    pooled = bool(sl.aggregated or sl.binned)
    n_panels = 3 if pooled else 2
    row_h = 3.8 if sl.y is not None else 2.0
    fig, axs = plt.subplots(
        len(facets), n_panels, figsize=(6.2 * n_panels, row_h * len(facets) + 0.9), squeeze=False
    )
    outcome_colours = {k: hex_colour(c) for k, c in PALETTE.outcome_classes().items()}
    strategy_colours = {k: hex_colour(c) for k, c in PALETTE.strategies.items()}
    stays_colours = {k: hex_colour(c) for k, c in PALETTE.stays_up.items()}
    for r, fv in enumerate(facets):
        cells = _with_classes(sl.cells if fv is None else sl.cells.filter(pl.col("facet") == fv))
        row = list(axs[r])
        if pooled:
            for a, col, label in (
                (row[0], "share_stood_up", "share stood_up"),
                (row[2], "share_stays_up", "share staying up (of all runs)"),
            ):
                xs, ys, z = _grid(cells, col, None)
                im = a.pcolormesh(_edges(xs), _edges(ys), z, cmap="RdYlGn", vmin=0, vmax=1, shading="flat")
                fig.colorbar(im, ax=a, label=label)
                a.set_title(f"outcome: {label} per cell")
            _categories(
                row[1], cells, "strategy", strategy_colours, "strategy (of stood_up, majority per cell)"
            )
        else:
            _categories(
                row[0], cells, "outcome_class", outcome_colours, "outcome (label; stood_up by strategy)"
            )
            _categories(row[1], cells, "stays_up_class", stays_colours, "after success: stays up to the end")
        for a in row:
            _label_axis(a, "x", sl.x, units)
            if sl.y is None:
                a.set_yticks([])
            else:
                _label_axis(a, "y", sl.y, units)
            if fv is not None:
                fs = axis_scale(sl.facet or "")
                a.set_title(
                    f"{a.get_title()}\n{axis_label(sl.facet or '', units.get(sl.facet or ''))} = {fv * fs:g}",
                    fontsize=9,
                )
            for px, py, lab in paper:
                if fv is None or sl.facet is None or _paper_in_facet(sl.facet, fv, lab):
                    a.plot(px, py, marker="*", ms=13, mfc="white", mec="black", ls="none")
                    a.annotate(lab, (px, py), textcoords="offset points", xytext=(6, 6), fontsize=7)
    fig.suptitle(
        (title + "\n" if title else "")
        + sl.describe()
        + (
            " — ★ the paper's Fig. 8 points" + (" (projected: pooled axes)" if sl.aggregated else "")
            if paper
            else ""
        ),
        fontsize=9,
    )
    fig.tight_layout()
    return fig


def _paper_in_facet(facet: str, fv: float, lab: str) -> bool:
    if facet != PAPER_AXIS:
        return True
    return f"δ3 {fv * 1000:g} ms" in lab


def _band_colour(cls: str) -> str:
    """The `PALETTE` colour of a boundary class ("stood_up-momentum/stays_up", "fell_backward", …)."""
    label, _, rest = cls.split("/")[0].partition("-")
    return hex_colour(PALETTE.outcome(label, rest or None))


def ensemble_bands(
    path: Path, rows: Sequence[Mapping[str, Any]], paper_points_ms: Sequence[float], title: str = ""
) -> Path:
    """Issue 8's ensemble figure: one row of coloured bands along δ3 per member (outcome class:
    label, and strategy if stood up; hatched where the body stays up to the horizon), the
    paper's five points marked. `rows` are `study.ensemble.MemberResult.row()` dicts."""
    require("matplotlib", "plots", "drawing the ensemble figure")
    fig, ax = plt.subplots(figsize=(10, max(4.0, 0.42 * len(rows) + 1.6)))
    for i, r in enumerate(rows):
        y = len(rows) - 1 - i
        for seg in r["segments"]:
            a, b, cls = seg["from_ms"], seg["to_ms"], seg["class"]
            ax.barh(y, b - a, left=a, height=0.8, color=_band_colour(cls), edgecolor="none")
            if cls.endswith("/stays_up"):
                ax.barh(y, b - a, left=a, height=0.8, color="none", edgecolor="black", hatch="////", lw=0)
        mark = "✓" if r["pattern_holds"] else "✗"
        ax.text(1.01, y, mark, transform=ax.get_yaxis_transform(), va="center", fontsize=10)
    names = [r["member"] + (" (re-derived)" if r["synergies"] == "re-derived" else "") for r in rows]
    ax.set_yticks(range(len(rows)), names[::-1])
    for p in paper_points_ms:
        ax.axvline(p, color="black", lw=1, ls="--")
    lo = min(s["from_ms"] for r in rows for s in r["segments"])
    hi = max(s["to_ms"] for r in rows for s in r["segments"])
    ax.set_xlim(lo, hi)
    ax.set_xlabel("δ3, onset shift of synergy 3 (ms); dashed: the paper's five points")
    legend_names = {
        "stood_up/momentum": "stood up, momentum",
        "stood_up/stabilisation": "stood up, stabilisation",
        "fell_forward": "fell forward",
        "fell_backward": "fell backward",
        "unable_to_lift": "unable to lift",
    }
    handles = [
        Patch(color=hex_colour(PALETTE.outcome(*k.split("/", 1))), label=v) for k, v in legend_names.items()
    ]
    handles.append(Patch(facecolor="white", edgecolor="black", hatch="////", label="stays up to the horizon"))
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8)
    ax.set_title(title or "Fig. 8 over the ensemble (✓/✗: the paper's pattern at its five points)")
    fig.tight_layout(rect=(0, 0.8 / fig.get_figheight(), 1, 1))
    return _save(fig, path)
