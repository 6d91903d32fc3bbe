"""Default Rerun blueprints: one run (body view beside its time series) and several runs overlaid
(the paper's Fig. 8), optionally with a sweep's strategy map."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import rerun.blueprint as rrb

from synstand import _core
from synstand.viz.style import VIEW_BACKGROUND

TIMELINE = "sim_time"
JOINTS = tuple(_core.JOINT_NAMES)
MUSCLES = tuple(_core.MUSCLE_NAMES)
# Display bounds of the body view, in the (y-flipped) view space.
_BODY_X_RANGE = (-0.85, 0.75)
_BODY_Y_RANGE = (-1.95, 0.12)


def _time_panel() -> rrb.TimePanel:
    return rrb.TimePanel(timeline=TIMELINE, state="collapsed", play_state="playing", loop_mode="all")


def _body_view(contents: list[str], name: str) -> rrb.Spatial2DView:
    return rrb.Spatial2DView(
        origin="/",
        contents=contents,
        name=name,
        visual_bounds=rrb.VisualBounds2D(x_range=list(_BODY_X_RANGE), y_range=list(_BODY_Y_RANGE)),
        background=[*VIEW_BACKGROUND, 255],
    )


#: At most this many series per time-series panel of a single run, so that every legend entry
#: fits its panel (twelve activations in one panel showed seven, eight angles seven).
MAX_LEGEND_ENTRIES = 6
TORQUE_SOURCES = (
    ("muscle", "muscle torque (N·m)"),
    ("postural", "postural torque (N·m)"),
    ("intrinsic", "short-range stiffness torque (N·m)"),
    ("tone", "stance tone torque (N·m)"),
    ("impedance", "impedance torque (N·m)"),
)


def single_run_panels(n_synergies: int) -> dict[str, list[tuple[str, list[str]]]]:
    """The time-series panels of a single-run recording, by row of the layout: "angles",
    "torques" (tabs), "activations", "synergies" → [(panel name, entity paths)]. Each panel
    shows its entities with a legend of them all (at most `MAX_LEGEND_ENTRIES`)."""
    half = [JOINTS[:2], JOINTS[2:]]
    angles = [
        (
            f"{a} & {b} angles (rad), reference lighter",
            [f"/joints/{kind}/{j}" for j in (a, b) for kind in ("angle", "reference")],
        )
        for a, b in half
    ]
    torques = [(title, [f"/joints/torque/{kind}/{j}" for j in JOINTS]) for kind, title in TORQUE_SOURCES]
    torques.append(("CoM (m)", ["/com/x", "/com/y"]))
    groups = (MUSCLES[: len(MUSCLES) // 2], MUSCLES[len(MUSCLES) // 2 :])
    acts = [
        (f"muscle activations ({g[0]} … {g[-1]})", [f"/muscles/activation/{m}" for m in g]) for g in groups
    ]
    syns = [
        (f"synergy activations (N = {n_synergies})", [f"/synergies/{j}" for j in range(1, n_synergies + 1)])
    ]
    if n_synergies > MAX_LEGEND_ENTRIES:
        k = (n_synergies + 1) // 2
        syns = [
            (f"synergy activations {lo}–{hi}", [f"/synergies/{j}" for j in range(lo, hi + 1)])
            for lo, hi in ((1, k), (k + 1, n_synergies))
        ]
    return {"angles": angles, "torques": torques, "activations": acts, "synergies": syns}


def _series_view(name: str, paths: list[str]) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(
        name=name,
        contents=[f"+ {p}" for p in paths],
        plot_legend=rrb.PlotLegend(corner="LeftTop", visible=True),
    )


def blueprint_single(n_synergies: int) -> rrb.Blueprint:
    """Body view (and outcome) beside angles, torques, activations and synergies."""
    panels = single_run_panels(n_synergies)

    def row(key: str) -> Any:
        return rrb.Horizontal(*[_series_view(n, p) for n, p in panels[key]])

    torques = rrb.Tabs(*[_series_view(n, p) for n, p in panels["torques"]], active_tab=0)
    left = rrb.Vertical(
        _body_view(["+ /world/**"], "body"),
        rrb.TextDocumentView(origin="/outcome", name="outcome"),
        row_shares=[3, 1],
    )
    right = rrb.Vertical(row("angles"), torques, row("activations"), row("synergies"))
    return rrb.Blueprint(
        rrb.Horizontal(left, right, column_shares=[2, 3]),
        _time_panel(),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        collapse_panels=False,
    )


def blueprint_multi(
    run_names: Sequence[str],
    n_synergies: int,
    with_strategy_map: bool = False,
    synergy_titles: Sequence[str] | None = None,
) -> rrb.Blueprint:
    """All runs' bodies overlaid beside per-joint / per-muscle / per-synergy comparisons."""

    def each(path: str) -> list[str]:
        return [f"+ /runs/{r}/{path}" for r in run_names]

    # Runs are told apart by colour (the table under the body view); legends would hide the plots.
    no_legend = rrb.PlotLegend(visible=False)

    body = _body_view(each("world/**"), "bodies (all runs)")
    runs_doc = rrb.TextDocumentView(origin="/outcome", name="runs")
    left_views: list[Any] = [body, runs_doc]
    shares = [2.4, 1.2]
    if with_strategy_map:
        smap = rrb.Spatial2DView(
            origin="/sweep",
            contents=["+ /sweep/strategy_map/**"],
            name="strategy map (hover a point)",
            visual_bounds=rrb.VisualBounds2D(x_range=[-0.45, 1.2], y_range=[-1.25, 0.38]),
            background=[*VIEW_BACKGROUND, 255],
        )
        left_views = [
            body,
            smap,
            rrb.Tabs(runs_doc, rrb.TextDocumentView(origin="/sweep/legend", name="map legend")),
        ]
        shares = [3, 2, 1.2]
    angles = rrb.Horizontal(
        *[
            rrb.TimeSeriesView(
                name=f"{j} angle (rad)",
                contents=each(f"joints/angle/{j}") + each(f"joints/reference/{j}"),
                plot_legend=no_legend,
            )
            for j in JOINTS
        ]
    )
    torques = rrb.Tabs(
        *[
            rrb.Horizontal(
                *[
                    rrb.TimeSeriesView(
                        name=f"{j} {kind} torque (N·m)",
                        contents=each(f"joints/torque/{kind}/{j}"),
                        plot_legend=no_legend,
                    )
                    for j in JOINTS
                ],
                name=f"{kind} torque",
            )
            for kind in ("muscle", "postural", "intrinsic", "impedance")
        ],
        active_tab=0,
    )
    titles = list(synergy_titles or [])[:n_synergies]
    titles += [f"synergy {j}" for j in range(len(titles) + 1, n_synergies + 1)]
    acts = rrb.Grid(
        *[
            rrb.TimeSeriesView(name=m, contents=each(f"muscles/activation/{m}"), plot_legend=no_legend)
            for m in MUSCLES
        ],
        grid_columns=6,
    )
    syns = rrb.Horizontal(
        *[
            rrb.TimeSeriesView(name=titles[j - 1], contents=each(f"synergies/{j}"), plot_legend=no_legend)
            for j in range(1, n_synergies + 1)
        ]
    )
    right = rrb.Vertical(angles, torques, acts, syns, row_shares=[1, 1, 1.4, 1])
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(*left_views, row_shares=shares), right, column_shares=[2, 3]),
        _time_panel(),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )
