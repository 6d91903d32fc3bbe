"""Rerun recordings (`.rrd`) of sit-to-stand runs, with default blueprints.

A recording is a *view* of a run: parquet stays the source of truth, and every recording can
be regenerated from a model and its parameters. Everything is logged in bulk with
`send_columns` on one timeline, ``sim_time`` (a duration, seconds), so a 3 s run (3001 frames)
records in a few tens of milliseconds.

Entity layout of one run (SI units, radians; world y up, x forward, ankle at x = 0):

- ``world/body`` LineStrips2D, one strip per segment (shank, thigh, pelvis, HAT), a colour
  each; ``world/joints`` Points2D (ankle, knee, hip, lumbar, head top); ``world/com`` the CoM;
  ``world/com_path`` the CoM trail up to the current time: a strip through the CoM every
  `TRAIL_STEP_S` (10 ms), updated at those times and at the last frame (its own, smaller row
  count: per-frame trails cost O(T²) points and make `rerun rrd verify` take minutes);
- static ``world/floor``, ``world/chair`` (seat at the chair height and its legs),
  ``world/support_area`` (the feet support area of the success criterion) and
  ``world/height_threshold`` (η);
- ``world/forces/chair`` (at the hip) and ``world/forces/floor`` (at the ankle) Arrows2D, drawn
  at `FORCE_SCALE_M_PER_N` (1 m per 1000 N);
- Scalars ``joints/angle/{ankle,knee,hip,trunk}``, ``joints/reference/{…}``,
  ``joints/torque/muscle/{…}``, ``joints/torque/postural/{…}``, ``joints/torque/impedance/{…}``,
  ``muscles/activation/{TA,…,LD}``, ``synergies/{1..N}`` (α_j c_j(t − δ_j)), ``com/x``, ``com/y``;
- ``outcome`` TextDocument (markdown): label, strategy, stays-up, metrics.

Rerun's 2-D views draw y downwards, so ``world`` carries a static flip transform (y → −y)
for display; the logged positions themselves stay y-up, in metres.

Several runs in one recording (`write_runs`) put the same layout under ``runs/{name}/``, each
run in its own colour, all stick figures and CoM paths overlaid in one 2-D view (the paper's
Fig. 8); the top-level ``outcome`` then holds a table of every run. A sweep selection
(`record_sweep`) adds ``sweep/strategy_map`` (every sweep point coloured by outcome, labelled
with its parameters; the re-simulated points ringed in their run's colour).

`stride` > 1 logs every stride-th frame (and always the last one) for every temporal entity,
so all of them (except the trail, see above) share one frame count: ``len(range(0, T,
stride))`` (+1 if T − 1 is not on it).
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from synstand import _core
from synstand.model import Model
from synstand.simulate import Result, simulate, trajectory_frame  # noqa: F401 (re-exported)

APPLICATION_ID = "synstand"
TIMELINE = "sim_time"
#: Arrow length per newton of force in the 2-D body view (1 m per 1000 N).
FORCE_SCALE_M_PER_N = 1.0e-3
#: Spacing of the CoM trail samples (the current point is always added).
TRAIL_STEP_S = 0.01

SEGMENTS = ("shank", "thigh", "pelvis", "hat")
POINTS = ("ankle", "knee", "hip", "lumbar", "head_top")
JOINTS = tuple(_core.JOINT_NAMES)
MUSCLES = tuple(_core.MUSCLE_NAMES)

Rgb = tuple[int, int, int]

SEGMENT_COLOURS: tuple[Rgb, ...] = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40))
JOINT_COLOURS: tuple[Rgb, ...] = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40))
#: Run colours of multi-run recordings (Tableau 10), in run order.
RUN_COLOURS: tuple[Rgb, ...] = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
)
RUN_COLOUR_NAMES = ("blue", "orange", "green", "red", "purple", "brown", "pink", "grey", "olive", "cyan")
MUSCLE_COLOURS: tuple[Rgb, ...] = (
    (31, 119, 180), (174, 199, 232), (255, 127, 14), (255, 187, 120), (44, 160, 44), (152, 223, 138),
    (214, 39, 40), (255, 152, 150), (148, 103, 189), (197, 176, 213), (140, 86, 75), (227, 119, 194),
)
#: Strategy-map colours by outcome (stood_up split by strategy, as in the paper's maps).
OUTCOME_COLOURS: dict[str, Rgb] = {
    "stood_up/momentum": (0, 114, 178),
    "stood_up/stabilisation": (86, 180, 233),
    "stood_up": (86, 180, 233),
    "fell_forward": (230, 159, 0),
    "fell_backward": (213, 94, 0),
    "unable_to_lift": (150, 150, 150),
    "diverged": (0, 0, 0),
}
FLOOR_COLOUR: Rgb = (90, 90, 90)
CHAIR_COLOUR: Rgb = (140, 100, 60)
SUPPORT_COLOUR: Rgb = (0, 170, 90)
THRESHOLD_COLOUR: Rgb = (170, 170, 170)
CHAIR_FORCE_COLOUR: Rgb = (140, 100, 60)
FLOOR_FORCE_COLOUR: Rgb = (90, 90, 90)

# Display bounds of the body view, in the (y-flipped) view space.
_BODY_X_RANGE = (-0.85, 0.75)
_BODY_Y_RANGE = (-1.95, 0.12)
_FLIP_Y = rr.Transform3D(mat3x3=[[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]])
_NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")

KEY_METRICS = (
    "seat_off_time_s", "com_x_at_seat_off_m", "time_com_reaches_eta_s", "max_com_height_m",
    "feedback_torque_share",
)


# --------------------------------------------------------------------------------------------
# Small helpers


def _shade(c: Rgb, f: float) -> Rgb:
    """Mix colour `c` towards white (f > 0) or black (f < 0) by |f| ∈ [0, 1]."""
    if f >= 0:
        return tuple(int(round(v + (255 - v) * f)) for v in c)  # type: ignore[return-value]
    return tuple(int(round(v * (1 + f))) for v in c)  # type: ignore[return-value]


def run_colours(n: int) -> list[Rgb]:
    """A distinct colour per run: Tableau 10 up to 10 runs, evenly spaced hues beyond."""
    if n <= len(RUN_COLOURS):
        return list(RUN_COLOURS[:n])
    import colorsys

    return [tuple(int(round(255 * c)) for c in colorsys.hsv_to_rgb(i / n, 0.75, 0.95)) for i in range(n)]  # type: ignore[misc]


def frame_indices(n_frames: int, stride: int = 1) -> np.ndarray:
    """The trajectory rows a recording logs: every `stride`-th row and always the last."""
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise ValueError(f"stride must be an integer >= 1, got {stride!r}")
    if n_frames < 1:
        raise ValueError("the trajectory has no frames")
    idx = np.arange(0, n_frames, int(stride))
    if idx[-1] != n_frames - 1:
        idx = np.append(idx, n_frames - 1)
    return idx


def check_run_name(name: str) -> str:
    """A run name becomes one entity-path part, ``runs/<part>/``: any text without "/" and
    control characters. Returns that part: the name itself when made of letters, digits and
    ``_ . -`` (e.g. ``d3_-50ms``), else Rerun's escaped form (``d3_+50ms`` → ``d3_\\+50ms``)."""
    if not isinstance(name, str) or not name.strip() or "/" in name or any(ord(c) < 32 for c in name):
        raise ValueError(f"run name {name!r}: give a non-empty name without '/' (it becomes the entity path runs/<name>/)")
    return name if _NAME_RE.match(name) else rr.escape_entity_path_part(name)


def safe_run_name(text: str) -> str:
    """Turn any text into a plain run name (characters other than letters, digits, `_ . -`
    become `_`)."""
    s = re.sub(r"[^A-Za-z0-9_.\-]+", "_", text).strip("_")
    return s or "run"


def _fmt(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if math.isnan(x):
            return "–"
        return f"{x:.4g}"
    return str(v)


def outcome_markdown(result: Result, name: str | None = None, params: Mapping[str, Any] | None = None) -> str:
    """The `outcome` text document: label, strategy, stays-up, parameters and every metric."""
    o = result.outcome
    lines = [f"# {name}" if name else "# outcome", ""]
    lines += [
        f"- **label**: `{o.label}`",
        f"- **strategy**: `{o.strategy}`",
        f"- **stays up**: {_fmt(o.stays_up)}" + (f" (later fall: {o.fall_direction})" if o.fall_direction else ""),
    ]
    if params:
        lines += ["", "## parameters", "", "| parameter | value |", "|---|---|"]
        lines += [f"| `{k}` | {_fmt(v)} |" for k, v in params.items()]
    lines += ["", "## metrics", "", "| metric | value |", "|---|---|"]
    lines += [f"| `{k}` | {_fmt(v)} |" for k, v in o.metrics.items()]
    lines += ["", f"Force arrows: {FORCE_SCALE_M_PER_N * 1000:g} m per 1000 N."]
    return "\n".join(lines) + "\n"


def _summary_markdown(runs: Sequence[tuple[str, Model, Result]], colours: Sequence[Rgb], title: str) -> str:
    head = "| run | colour | label | strategy | stays up | seat-off (s) | x_CoM at seat-off (m) | max CoM height (m) |"
    lines = [f"# {title}", "", head, "|---|---|---|---|---|---|---|---|"]
    for (name, _m, r), c in zip(runs, colours):
        o, mt = r.outcome, r.outcome.metrics
        cname = RUN_COLOUR_NAMES[RUN_COLOURS.index(c)] if c in RUN_COLOURS else f"#{c[0]:02x}{c[1]:02x}{c[2]:02x}"
        lines.append(
            f"| `{name}` | {cname} | `{o.label}` | `{o.strategy}` | {_fmt(o.stays_up)} | "
            f"{_fmt(mt.get('seat_off_time_s', float('nan')))} | {_fmt(mt.get('com_x_at_seat_off_m', float('nan')))} | "
            f"{_fmt(mt.get('max_com_height_m', float('nan')))} |"
        )
    lines += ["", f"Force arrows: {FORCE_SCALE_M_PER_N * 1000:g} m per 1000 N. Each run's details: `runs/<run>/outcome`."]
    return "\n".join(lines) + "\n"


def _synergy_names(model: Model) -> list[str]:
    """'S3 (VAS, ES)': each synergy with its main muscles (weights ≥ half its largest)."""
    names = []
    for j, s in enumerate(model.synergies(), start=1):
        w = np.asarray(s["weights"], dtype=float)
        top = [MUSCLES[i] for i in np.argsort(-w) if w.max() > 0 and w[i] >= 0.5 * w.max()][:4]
        names.append(f"S{j} ({', '.join(top)})" if top else f"S{j}")
    return names


# --------------------------------------------------------------------------------------------
# Logging one run


def _trail_rows(t: np.ndarray, step_s: float) -> np.ndarray:
    """Frames at which the CoM trail is updated: the first frame at or after each multiple of
    `step_s`, and the last frame."""
    n = len(t)
    if step_s <= 0 or n == 1:
        return np.arange(n)
    sample_t = t[0] + np.arange(0.0, (t[-1] - t[0]) + 0.5 * step_s, step_s)
    rows = np.unique(np.clip(np.searchsorted(t, sample_t - 1e-9), 0, n - 1))
    return rows if rows[-1] == n - 1 else np.append(rows, n - 1)


def _trail(com: np.ndarray, rows: np.ndarray) -> list[np.ndarray]:
    """The growing CoM trail: at update r, the CoM at updates 0..r (one strip per update)."""
    pts = com[rows]
    return [pts[: r + 1] for r in range(len(rows))]


def _send_scalar(rec: rr.RecordingStream, path: str, times: rr.TimeColumn, values: np.ndarray,
                 colour: Rgb, name: str, width: float = 1.5) -> None:
    rec.log(path, rr.SeriesLines(colors=[colour], names=[name], widths=[width]), static=True)
    rec.send_columns(path, indexes=[times], columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)))


def log_run(
    rec: rr.RecordingStream,
    model: Model,
    result: Result,
    *,
    prefix: str = "",
    name: str | None = None,
    colour: Rgb | None = None,
    stride: int = 1,
    params: Mapping[str, Any] | None = None,
) -> int:
    """Log one run under `prefix` (``""`` or ``"runs/<name>/"``). Returns the frame count.
    `colour` None: a colour per segment/joint/muscle (one run); else every drawing of the run
    in shades of `colour` (several runs overlaid)."""
    tr = result.trajectory
    if tr is None:
        raise _core.SynstandError("this result has no trajectory: simulate with record=True to record it")
    idx = frame_indices(len(tr.t), stride)
    n = len(idx)
    t = np.ascontiguousarray(tr.t[idx], dtype=np.float64)
    # nanoseconds, rounded (Rerun would truncate float seconds: 1.025 s → 1.024999999 s)
    times = rr.TimeColumn(TIMELINE, duration=np.round(t * 1e9).astype(np.int64).astype("timedelta64[ns]"))
    q = np.ascontiguousarray(tr.q[idx])
    pts = model.joint_positions(q)  # (n, 5, 2)
    com = np.ascontiguousarray(tr.com[idx], dtype=np.float64)
    multi = colour is not None
    w = f"{prefix}world"
    label = name or ""

    # ---- static scene ----------------------------------------------------------------------
    rec.log(w, _FLIP_Y, static=True)
    x_lo, x_hi = -1.0, 0.8
    rec.log(f"{w}/floor", rr.LineStrips2D([[[x_lo, 0.0], [x_hi, 0.0]]], colors=[FLOOR_COLOUR], radii=[0.004],
                                         draw_order=[1.0]), static=True)
    h = model.get("chair.height_m")
    sx0, sx1 = model.get("chair.seat_x_min_m"), model.get("chair.seat_x_max_m")
    chair = [[[sx0, h], [sx1, h]], [[sx0 + 0.02, h], [sx0 + 0.02, 0.0]], [[sx1 - 0.02, h], [sx1 - 0.02, 0.0]]]
    rec.log(f"{w}/chair", rr.LineStrips2D(chair, colors=[CHAIR_COLOUR], radii=[0.008, 0.006, 0.006],
                                         draw_order=[2.0]), static=True)
    fx0, fx1 = model.get("outcome.support_x_min_m"), model.get("outcome.support_x_max_m")
    rec.log(f"{w}/support_area", rr.LineStrips2D([[[fx0, 0.0], [fx1, 0.0]]], colors=[SUPPORT_COLOUR], radii=[0.012],
                                                labels=["support area"], show_labels=False, draw_order=[3.0]),
            static=True)
    eta = model.get("outcome.height_threshold_m")
    rec.log(f"{w}/height_threshold", rr.LineStrips2D([[[fx0 - 0.15, eta], [fx1 + 0.15, eta]]], colors=[THRESHOLD_COLOUR],
                                                    radii=[0.002], labels=["η"], show_labels=False, draw_order=[1.0]),
            static=True)

    # ---- the moving body -------------------------------------------------------------------
    seg_colours = [_shade(colour, f) for f in (-0.35, -0.15, 0.1, 0.3)] if multi else list(SEGMENT_COLOURS)
    strips = np.stack([pts[:, :-1, :], pts[:, 1:, :]], axis=2).reshape(n * 4, 2, 2)
    rec.log(f"{w}/body", rr.LineStrips2D.from_fields(colors=seg_colours, radii=[0.012 if multi else 0.016],
                                                     draw_order=[20.0]), static=True)
    rec.send_columns(f"{w}/body", indexes=[times],
                     columns=rr.LineStrips2D.columns(strips=strips).partition(np.full(n, 4)))
    rec.log(f"{w}/joints", rr.Points2D.from_fields(colors=[_shade(colour, -0.5) if multi else (40, 40, 40)],
                                                   radii=[0.02 if multi else 0.024], draw_order=[21.0]), static=True)
    rec.send_columns(f"{w}/joints", indexes=[times],
                     columns=rr.Points2D.columns(positions=pts.reshape(n * 5, 2)).partition(np.full(n, 5)))
    com_colour = colour if multi else (0, 0, 0)
    rec.log(f"{w}/com", rr.Points2D.from_fields(colors=[com_colour], radii=[0.03], labels=[label or "CoM"],
                                                show_labels=False, draw_order=[30.0]), static=True)
    rec.send_columns(f"{w}/com", indexes=[times], columns=rr.Points2D.columns(positions=com))
    rows = _trail_rows(t, TRAIL_STEP_S)
    rec.log(f"{w}/com_path", rr.LineStrips2D.from_fields(colors=[com_colour], radii=[0.006], draw_order=[25.0]),
            static=True)
    trail_ns = np.round(t[rows] * 1e9).astype(np.int64).astype("timedelta64[ns]")
    rec.send_columns(f"{w}/com_path", indexes=[rr.TimeColumn(TIMELINE, duration=trail_ns)],
                     columns=rr.LineStrips2D.columns(strips=_trail(com, rows)))

    # ---- forces ----------------------------------------------------------------------------
    fc = np.asarray(tr.force_chair[idx], dtype=np.float64)
    ff = np.asarray(tr.force_floor[idx], dtype=np.float64)
    rec.log(f"{w}/forces/chair", rr.Arrows2D.from_fields(colors=[CHAIR_FORCE_COLOUR if not multi else _shade(colour, 0.3)],
                                                         radii=[0.006], draw_order=[15.0]), static=True)
    rec.send_columns(f"{w}/forces/chair", indexes=[times],
                     columns=rr.Arrows2D.columns(vectors=fc * FORCE_SCALE_M_PER_N, origins=pts[:, 2, :]))
    rec.log(f"{w}/forces/floor", rr.Arrows2D.from_fields(colors=[FLOOR_FORCE_COLOUR if not multi else _shade(colour, 0.3)],
                                                         radii=[0.006], draw_order=[15.0]), static=True)
    rec.send_columns(f"{w}/forces/floor", indexes=[times],
                     columns=rr.Arrows2D.columns(vectors=ff * FORCE_SCALE_M_PER_N, origins=pts[:, 0, :]))

    # ---- time series -----------------------------------------------------------------------
    def series_colour(i: int, palette: Sequence[Rgb]) -> Rgb:
        return colour if multi else palette[i % len(palette)]

    def series_name(s: str) -> str:
        return f"{label} {s}".strip() if multi else s

    groups = (
        ("joints/angle", tr.q, "{j} (rad)", 2.0, 0.0),
        ("joints/reference", tr.reference_q, "{j} reference (rad)", 1.0, 0.55),
        ("joints/torque/muscle", tr.torque_muscle, "{j} muscle (N·m)", 1.5, 0.0),
        ("joints/torque/postural", tr.torque_postural, "{j} postural (N·m)", 1.5, 0.0),
        ("joints/torque/impedance", tr.torque_impedance, "{j} impedance (N·m)", 1.5, 0.0),
    )
    for base, arr, fmt, width, light in groups:
        a = np.asarray(arr)[idx]
        for k, j in enumerate(JOINTS):
            _send_scalar(rec, f"{prefix}{base}/{j}", times, a[:, k], _shade(series_colour(k, JOINT_COLOURS), light),
                         series_name(fmt.format(j=j)), width)
    act = np.asarray(tr.activation)[idx]
    for i, mname in enumerate(MUSCLES):
        _send_scalar(rec, f"{prefix}muscles/activation/{mname}", times, act[:, i], series_colour(i, MUSCLE_COLOURS),
                     series_name(mname))
    syn = np.asarray(tr.synergy_activation)[idx]
    syn_names = _synergy_names(model) if syn.shape[1] == model.n_synergies else [f"S{j + 1}" for j in range(syn.shape[1])]
    for j in range(syn.shape[1]):
        _send_scalar(rec, f"{prefix}synergies/{j + 1}", times, syn[:, j], series_colour(j, RUN_COLOURS),
                     series_name(syn_names[j]), 2.0)
    _send_scalar(rec, f"{prefix}com/x", times, com[:, 0], series_colour(0, JOINT_COLOURS), series_name("x_CoM (m)"))
    _send_scalar(rec, f"{prefix}com/y", times, com[:, 1], series_colour(1, JOINT_COLOURS), series_name("y_CoM (m)"))

    rec.log(f"{prefix}outcome", rr.TextDocument(outcome_markdown(result, name, params), media_type=rr.MediaType.MARKDOWN),
            static=True)
    return n


# --------------------------------------------------------------------------------------------
# Blueprints


def _time_panel() -> rrb.TimePanel:
    return rrb.TimePanel(timeline=TIMELINE, state="collapsed", play_state="playing", loop_mode="all")


def _body_view(contents: list[str], name: str) -> rrb.Spatial2DView:
    return rrb.Spatial2DView(
        origin="/", contents=contents, name=name,
        visual_bounds=rrb.VisualBounds2D(x_range=list(_BODY_X_RANGE), y_range=list(_BODY_Y_RANGE)),
    )


def blueprint_single(n_synergies: int) -> rrb.Blueprint:
    """Body view (and outcome) beside angles, torques, activations and synergies."""
    angle = rrb.TimeSeriesView(name="joint angles (rad), reference lighter",
                               contents=["+ /joints/angle/**", "+ /joints/reference/**"])
    torques = rrb.Tabs(
        rrb.TimeSeriesView(origin="/joints/torque/muscle", name="muscle torque (N·m)"),
        rrb.TimeSeriesView(origin="/joints/torque/postural", name="postural torque (N·m)"),
        rrb.TimeSeriesView(origin="/joints/torque/impedance", name="impedance torque (N·m)"),
        rrb.TimeSeriesView(origin="/com", name="CoM (m)"),
        active_tab=0,
    )
    left = rrb.Vertical(
        _body_view(["+ /world/**"], "body"),
        rrb.TextDocumentView(origin="/outcome", name="outcome"),
        row_shares=[3, 1],
    )
    right = rrb.Vertical(
        angle,
        torques,
        rrb.TimeSeriesView(origin="/muscles/activation", name="muscle activations"),
        rrb.TimeSeriesView(origin="/synergies", name=f"synergy activations (N = {n_synergies})"),
    )
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[2, 3]), _time_panel(),
                         rrb.SelectionPanel(state="collapsed"), rrb.BlueprintPanel(state="collapsed"),
                         collapse_panels=False)


def blueprint_multi(run_names: Sequence[str], n_synergies: int, with_strategy_map: bool = False,
                    synergy_titles: Sequence[str] | None = None) -> rrb.Blueprint:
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
        smap = rrb.Spatial2DView(origin="/sweep", contents=["+ /sweep/strategy_map/**"], name="strategy map (hover a point)",
                                 visual_bounds=rrb.VisualBounds2D(x_range=[-0.45, 1.2], y_range=[-1.25, 0.38]))
        left_views = [body, smap, rrb.Tabs(runs_doc, rrb.TextDocumentView(origin="/sweep/legend", name="map legend"))]
        shares = [3, 2, 1.2]
    angles = rrb.Horizontal(*[
        rrb.TimeSeriesView(name=f"{j} angle (rad)", contents=each(f"joints/angle/{j}") + each(f"joints/reference/{j}"),
                           plot_legend=no_legend)
        for j in JOINTS
    ])
    torques = rrb.Tabs(*[
        rrb.Horizontal(*[rrb.TimeSeriesView(name=f"{j} {kind} torque (N·m)", contents=each(f"joints/torque/{kind}/{j}"),
                                            plot_legend=no_legend)
                         for j in JOINTS], name=f"{kind} torque")
        for kind in ("muscle", "postural", "impedance")
    ], active_tab=0)
    titles = list(synergy_titles or [])[:n_synergies]
    titles += [f"synergy {j}" for j in range(len(titles) + 1, n_synergies + 1)]
    acts = rrb.Grid(*[rrb.TimeSeriesView(name=m, contents=each(f"muscles/activation/{m}"), plot_legend=no_legend) for m in MUSCLES],
                    grid_columns=6)
    syns = rrb.Horizontal(*[rrb.TimeSeriesView(name=titles[j - 1], contents=each(f"synergies/{j}"), plot_legend=no_legend)
                            for j in range(1, n_synergies + 1)])
    right = rrb.Vertical(angles, torques, acts, syns, row_shares=[1, 1, 1.4, 1])
    return rrb.Blueprint(rrb.Horizontal(rrb.Vertical(*left_views, row_shares=shares), right, column_shares=[2, 3]),
                         _time_panel(), rrb.SelectionPanel(state="collapsed"), rrb.BlueprintPanel(state="collapsed"))


# --------------------------------------------------------------------------------------------
# Writing files


class _Recording:
    """A recording stream saved to `path` via a temporary file renamed on success, so a reader
    never sees a half-written .rrd."""

    def __init__(self, path: str | Path, name: str, blueprint: rrb.Blueprint):
        self.path = Path(path)
        if self.path.is_dir():
            raise OSError(f"{self.path} is a directory, expected a .rrd file path")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        self.rec = rr.RecordingStream(APPLICATION_ID, send_properties=True)
        self.rec.save(self.tmp, default_blueprint=blueprint)
        self.rec.send_recording_name(name)

    def close(self, ok: bool) -> None:
        self.rec.flush()
        self.rec.disconnect()
        if ok:
            os.replace(self.tmp, self.path)
        else:
            self.tmp.unlink(missing_ok=True)


def write_run(path: str | Path, model: Model, result: Result, name: str | None = None, *, stride: int = 1,
              params: Mapping[str, Any] | None = None) -> Path:
    """One run → one .rrd at `path` (parents created) with its default blueprint. Returns the path."""
    frame_indices(len(result.trajectory.t) if result.trajectory is not None else 1, stride)
    out = _Recording(path, name or "synstand run", blueprint_single(model.n_synergies))
    ok = False
    try:
        log_run(out.rec, model, result, name=name, stride=stride, params=params)
        ok = True
    finally:
        out.close(ok)
    return out.path


def write_runs(path: str | Path, runs: Sequence[tuple[str, Model, Result]], *, stride: int = 1,
               title: str | None = None, params: Mapping[str, Mapping[str, Any]] | None = None,
               strategy_map: StrategyMap | None = None) -> Path:
    """Several runs → one .rrd, each under ``runs/<name>/`` in its own colour, overlaid as in the
    paper's Fig. 8. `runs`: [(run name, model, result)], names unique, without "/" (e.g.
    ``d3_-50ms``; see `check_run_name` for other characters). `params`: optional {run name: {parameter: value}} shown in
    each run's outcome document. Returns the path."""
    runs = list(runs)
    if not runs:
        raise ValueError("write_runs: no runs to record")
    names = [check_run_name(r[0]) for r in runs]  # entity-path parts
    dup = sorted({r[0] for r, n in zip(runs, names) if names.count(n) > 1})
    if dup:
        raise ValueError(f"write_runs: duplicate run names {dup}")
    colours = run_colours(len(runs))
    n_syn = max(m.n_synergies for _, m, _ in runs)
    title = title or f"synstand: {len(runs)} runs"
    widest = max((m for _, m, _ in runs), key=lambda m: m.n_synergies)
    out = _Recording(path, title, blueprint_multi(names, n_syn, strategy_map is not None, _synergy_names(widest)))
    ok = False
    try:
        for (name, model, result), part, c in zip(runs, names, colours):
            log_run(out.rec, model, result, prefix=f"runs/{part}/", name=name, colour=c, stride=stride,
                    params=(params or {}).get(name))
        out.rec.log("outcome", rr.TextDocument(_summary_markdown(runs, colours, title), media_type=rr.MediaType.MARKDOWN),
                    static=True)
        if strategy_map is not None:
            strategy_map.log(out.rec, {r[0]: c for r, c in zip(runs, colours)})
        ok = True
    finally:
        out.close(ok)
    return out.path


# --------------------------------------------------------------------------------------------
# Sweeps: strategy map and re-simulation of selected rows


@dataclass
class StrategyMap:
    """Every point of a sweep on two of its axes, coloured by outcome, labelled with its
    parameters; `selected` {row position: run name} marks the re-simulated points."""

    axes: list[str]
    values: dict[str, list[Any]]  # axis → value per point
    labels: list[str]
    strategies: list[str]
    selected: dict[int, str]

    def _coords(self, axis: str) -> tuple[np.ndarray, list[tuple[float, str]]]:
        vals = self.values[axis]
        try:
            x = np.asarray([float(v) for v in vals], dtype=np.float64)
            uniq = np.unique(x[np.isfinite(x)])
            lo, hi = (float(uniq.min()), float(uniq.max())) if len(uniq) else (0.0, 1.0)
            span = hi - lo if hi > lo else 1.0
            u = (x - lo) / span if hi > lo else np.full_like(x, 0.5)
            ticks_v = uniq if len(uniq) <= 9 else np.linspace(lo, hi, 5)
            ticks = [(((v - lo) / span) if hi > lo else 0.5, _fmt(v)) for v in ticks_v]
        except (TypeError, ValueError):  # categorical (choices, booleans)
            cats = sorted({_fmt(v) for v in vals})
            pos = {c: (i / (len(cats) - 1) if len(cats) > 1 else 0.5) for i, c in enumerate(cats)}
            u = np.asarray([pos[_fmt(v)] for v in vals], dtype=np.float64)
            ticks = [(pos[c], c) for c in cats]
        return u, ticks

    def log(self, rec: rr.RecordingStream, run_colours: Mapping[str, Rgb]) -> None:
        n = len(self.labels)
        x_axis = self.axes[0] if self.axes else None
        y_axis = self.axes[1] if len(self.axes) > 1 else None
        ux, xt = self._coords(x_axis) if x_axis else (np.full(n, 0.5), [])
        uy, yt = self._coords(y_axis) if y_axis else (np.full(n, 0.5), [])
        xy = np.stack([ux, uy], axis=1)
        keys = [f"{l}/{s}" if l == "stood_up" and f"{l}/{s}" in OUTCOME_COLOURS else l
                for l, s in zip(self.labels, self.strategies)]
        colours = [OUTCOME_COLOURS.get(k, (255, 0, 255)) for k in keys]
        texts = []
        for i in range(n):
            p = ", ".join(f"{a}={_fmt(self.values[a][i])}" for a in self.axes)
            texts.append(f"{p}: {self.labels[i]}" + (f" ({self.strategies[i]})" if self.strategies[i] != "none" else ""))
        base = "sweep/strategy_map"
        rec.log(base, _FLIP_Y, static=True)
        rec.log(f"{base}/points", rr.Points2D(xy, colors=colours, radii=[0.02], labels=texts, show_labels=False,
                                              draw_order=[10.0]), static=True)
        if self.selected:
            sel = sorted(self.selected)
            rec.log(f"{base}/selected", rr.Points2D(xy[sel], colors=[run_colours.get(self.selected[i], (0, 0, 0)) for i in sel],
                                                    radii=[0.035], labels=[self.selected[i] for i in sel],
                                                    show_labels=False, draw_order=[5.0]), static=True)
        frame = [[[-0.08, -0.08], [1.08, -0.08]], [[-0.08, -0.08], [-0.08, 1.08]]]
        rec.log(f"{base}/axes", rr.LineStrips2D(frame, colors=[(120, 120, 120)], radii=[0.003]), static=True)
        tick_pos = [[u, -0.14] for u, _ in xt] + [[-0.2, u] for u, _ in yt]
        tick_lab = [s for _, s in xt] + [s for _, s in yt]
        tick_pos += [[0.5, -0.24]] + ([[-0.2, 1.16]] if y_axis else [])
        tick_lab += [x_axis or "point"] + ([y_axis] if y_axis else [])
        rec.log(f"{base}/ticks", rr.Points2D(tick_pos, radii=[0.001], colors=[(80, 80, 80)], labels=tick_lab,
                                             show_labels=True), static=True)
        legend = ["# strategy map", "",
                  f"x: `{x_axis}`" + (f", y: `{y_axis}`" if y_axis else "") + f"; {n} sweep points.", ""]
        if len(self.axes) > 2:
            legend += [f"Other axes ({', '.join(self.axes[2:])}) overlap on this slice; hover a point for its parameters.", ""]
        legend += ["| colour | outcome |", "|---|---|"]
        legend += [f"| #{c[0]:02x}{c[1]:02x}{c[2]:02x} | `{k}` |" for k, c in OUTCOME_COLOURS.items() if k != "stood_up"]
        legend += ["", "Large rings: the re-simulated points, in their run's colour."]
        rec.log("sweep/legend", rr.TextDocument("\n".join(legend) + "\n", media_type=rr.MediaType.MARKDOWN), static=True)


def _read_json(p: Path) -> dict:
    import json

    try:
        return json.loads(p.read_text())
    except (OSError, ValueError) as e:
        raise OSError(f"{p}: unreadable ({e})") from None


def _sweep_load(sweep_dir: Path):
    """The sweep's summary rows: `synstand.sweep.load` for a sweep directory (sweep.json),
    else every parquet file under DIR (hidden and temporary files skipped)."""
    import polars as pl

    if (sweep_dir / "sweep.json").is_file():
        from synstand import sweep as sweep_mod

        df = sweep_mod.load(sweep_dir)
        return df.collect() if isinstance(df, pl.LazyFrame) else df
    files = sorted(p for p in sweep_dir.rglob("*.parquet")
                   if not any(part.startswith(".") for part in p.relative_to(sweep_dir).parts))
    if not files:
        raise OSError(f"{sweep_dir}: no sweep results (no sweep.json and no parquet files)")
    df = pl.concat([pl.read_parquet(f) for f in files], how="diagonal_relaxed")
    return df.sort("point_index") if "point_index" in df.columns else df


def _sweep_spec(sweep_dir: Path) -> dict:
    p = sweep_dir / "spec.toml"
    if not p.is_file():
        return {}
    try:
        return tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{p}: not valid TOML: {e}") from None


def _sweep_base_model(sweep_dir: Path, spec: dict) -> Model:
    """The sweep's base model (before its axes): `synstand.sweep.base_model` for a sweep
    directory (digest-checked: raises if the model changed since the sweep), else from
    spec.toml, else the default."""
    if (sweep_dir / "sweep.json").is_file():
        from synstand import sweep as sweep_mod

        return sweep_mod.base_model(sweep_dir)
    sec = spec.get("sweep", {}) if isinstance(spec.get("sweep"), dict) else {}
    ref = sec.get("model")
    base = Model.default()
    if isinstance(ref, str):
        for root in (sweep_dir, Path.cwd()):
            if (root / ref).is_file():
                base = Model.from_toml(root / ref)
                break
        else:
            raise OSError(f"{sweep_dir / 'spec.toml'}: base model file {ref!r} not found")
    fixed = spec.get("set")
    return base.replace(fixed) if isinstance(fixed, dict) and fixed else base


def _axis_names(sweep_dir: Path, spec: dict, columns: Sequence[str], model: Model) -> list[str]:
    """The swept parameters: sweep.json's axes, else spec.toml's [axes], else the columns named
    like model parameters."""
    if (sweep_dir / "sweep.json").is_file():
        axes = _read_json(sweep_dir / "sweep.json").get("axes")
        if isinstance(axes, list) and axes:
            return [a for a in axes if a in columns]
    axes = spec.get("axes")
    if isinstance(axes, dict) and axes:
        names = [a for a in axes if a in columns]
        if names:
            return names
    known = {p[0] for p in model.params()} | {c[0] for c in model.choices()}
    return [c for c in columns if c in known]


def _sweep_duration(sweep_dir: Path, spec: dict, model: Model) -> float:
    if (sweep_dir / "sweep.json").is_file():
        d = _read_json(sweep_dir / "sweep.json").get("duration_s")
        if isinstance(d, (int, float)):
            return float(d)
    sec = spec.get("sweep", {}) if isinstance(spec.get("sweep"), dict) else {}
    return float(sec.get("duration_s", model.get("simulation.duration_s")))


def _run_name_for(point: int, row: Mapping[str, Any], axes: Sequence[str]) -> str:
    """e.g. p0003_3.onset_shift_s-0.05_height_m0.5 (point index, then the last two parts of each
    axis path with its value)."""
    parts = []
    for a in axes:
        seg = [x for x in a.split(".") if x]
        short = ".".join(seg[-2:]) if len(seg) > 1 and seg[-2].isdigit() else seg[-1]
        parts.append(f"{short}{_fmt(row[a])}")
    return safe_run_name(f"p{point:04d}_" + "_".join(parts))


@dataclass
class SweepRecording:
    path: Path
    n_matched: int
    n_recorded: int
    run_names: list[str]


def record_sweep(sweep_dir: str | Path, where: str | None, out: str | Path, *, limit: int = 50,
                 stride: int = 1, duration_s: float | None = None) -> SweepRecording:
    """Re-simulate the sweep rows matching the Polars SQL condition `where` (None: all rows) into
    one recording at `out`, with the sweep's strategy map. At most `limit` rows (in sweep order)
    are re-simulated; the rest are counted in the result and shown on the map only."""
    import polars as pl

    d = Path(sweep_dir)
    if not d.is_dir():
        raise OSError(f"{d}: not a sweep directory")
    if not isinstance(limit, int) or limit < 1:
        raise ValueError(f"limit must be a positive integer, got {limit!r}")
    df = _sweep_load(d)
    if df.height == 0:
        raise ValueError(f"{d}: the sweep has no rows")
    spec = _sweep_spec(d)
    model = _sweep_base_model(d, spec)
    axes = _axis_names(d, spec, df.columns, model)
    if not axes:
        raise ValueError(f"{d}: cannot tell the sweep's axes (no sweep.json, no spec.toml [axes], no parameter-named columns)")
    sec = spec.get("sweep", {}) if isinstance(spec.get("sweep"), dict) else {}
    dur = float(duration_s) if duration_s is not None else _sweep_duration(d, spec, model)

    df = df.with_row_index("__row")
    if where is not None and where.strip():
        try:
            cond = pl.sql_expr(where)
            sel = df.filter(cond)
        except Exception as e:  # polars raises several SQL/column/type error classes
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            if "; valid columns" in first:  # polars lists every column: name the useful ones
                first = first.split("; valid columns")[0] + f"; columns include point_index, {', '.join(axes)}, label, strategy, stays_up and every metric"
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
            stored["note"] = f"re-simulated label {res.outcome.label} differs from the stored {stored['label']}"
        runs.append((name, m, res))
        params[name] = {**changes, **{f"sweep {k}": v for k, v in stored.items()}}
        selected[int(row["__row"])] = name
    smap = StrategyMap(
        axes=axes,
        values={a: df[a].to_list() for a in axes},
        labels=[str(x) for x in (df["label"].to_list() if "label" in df.columns else ["?"] * df.height)],
        strategies=[str(x) for x in (df["strategy"].to_list() if "strategy" in df.columns else ["none"] * df.height)],
        selected=selected,
    )
    title = f"sweep {sec.get('name', d.name)}: {len(runs)} of {n_matched} matching rows" + (f" where {where}" if where else "")
    path = write_runs(out, runs, stride=stride, title=title, params=params, strategy_map=smap)
    return SweepRecording(path, n_matched, len(runs), [r[0] for r in runs])


# --------------------------------------------------------------------------------------------
# Reading back (validation for `synstand view`)


def check_rrd(path: str | Path) -> dict[str, Any]:
    """Open `path` with Rerun's reader and read every chunk. Returns {"entities": sorted paths,
    "chunks": count, "recordings": count}. Raises OSError / ValueError with a one-line message if
    the file is missing, empty or not a readable recording."""
    from rerun.chunk import RrdReader

    p = Path(path)
    if not p.exists():
        raise OSError(f"{p}: no such file")
    if not p.is_file():
        raise OSError(f"{p}: not a file")
    if p.stat().st_size == 0:
        raise ValueError(f"{p}: empty file, not a Rerun recording")
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # e.g. "no footer": the stream below decides
            reader = RrdReader(p)
        recs = reader.recordings()
        if not recs:
            raise ValueError("it holds no recording")
        entities: set[str] = set()
        chunks = 0
        for ch in reader.stream():
            entities.add(ch.entity_path)
            chunks += 1
    except ValueError as e:
        raise ValueError(f"{p}: not a readable Rerun recording: {str(e).strip().splitlines()[0] if str(e).strip() else e}") from None
    except Exception as e:  # the reader's own error types (format, decoding, version)
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ValueError(f"{p}: not a readable Rerun recording ({msg})") from None
    if chunks == 0:
        raise ValueError(f"{p}: the recording holds no data")
    return {"entities": sorted(entities), "chunks": chunks, "recordings": len(recs)}
