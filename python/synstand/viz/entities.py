"""The entity layout of one run in a Rerun recording (`log_run`). SI units, radians; world y up,
x forward, ankle at x = 0:

- ``world/body`` LineStrips2D, one strip per segment (shank, thigh, pelvis, HAT), a colour
  each; ``world/joints`` Points2D (ankle, knee, hip, lumbar, head top); ``world/com`` the CoM;
  ``world/com_path`` the CoM trail up to the current time: a strip through the CoM every
  `TRAIL_STEP_S` (10 ms), updated at those times and at the last frame (its own, smaller row
  count: per-frame trails cost O(T²) points and make `rerun rrd verify` take minutes);
- static ``world/floor``, ``world/chair`` (seat at the chair height and its legs),
  ``world/support_area`` (the feet support area of the success criterion) and
  ``world/height_threshold`` (η);
- ``world/forces/chair`` (at the hip) and ``world/forces/floor`` (at the floor's centre of
  pressure, held to `COP_DRAW_MARGIN_M` beyond heel and toe; at the ankle where the floor pulls)
  Arrows2D, drawn at `FORCE_SCALE_M_PER_N` (1 m per 1000 N);
- Scalars ``joints/angle/{ankle,knee,hip,trunk}``, ``joints/reference/{…}``,
  ``joints/torque/muscle/{…}``, ``joints/torque/postural/{…}``, ``joints/torque/impedance/{…}``,
  ``joints/torque/intrinsic/{…}``, ``joints/torque/tone/{…}``,
  ``muscles/activation/{TA,…,LD}``, ``synergies/{1..N}`` (α_j c_j(t − δ_j)), ``com/x``, ``com/y``;
- ``outcome`` TextDocument (markdown): label, strategy, stays-up, metrics.

Rerun's 2-D views draw y downwards, so ``world`` carries a static flip transform (y → −y)
for display; the logged positions themselves stay y-up, in metres.

With a `colour` (several runs overlaid, `record.write_runs`) the same layout goes under
``runs/{name}/`` in shades of that colour.

`stride` > 1 logs every stride-th frame (and always the last one) for every temporal entity,
so all of them (except the trail, see above) share one frame count: ``len(range(0, T,
stride))`` (+1 if T − 1 is not on it).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import rerun as rr

from synstand import _core
from synstand.model import Model
from synstand.simulate import Result
from synstand.viz.blueprints import TIMELINE
from synstand.viz.style import (
    CHAIR_COLOUR,
    CHAIR_FORCE_COLOUR,
    COM_COLOUR,
    FLOOR_COLOUR,
    FLOOR_FORCE_COLOUR,
    JOINT_COLOURS,
    JOINT_MARKER_COLOUR,
    MUSCLE_COLOURS,
    RUN_COLOURS,
    SEGMENT_COLOURS,
    SUPPORT_COLOUR,
    THRESHOLD_COLOUR,
    Rgb,
    fmt_value,
    on_dark,
    shade,
)

#: Arrow length per newton of force in the 2-D body view (1 m per 1000 N).
FORCE_SCALE_M_PER_N = 1.0e-3
#: A floor CoP beyond the heel or the toe is drawn at most this far beyond them (m): where the floor
#: barely pushes, the CoP runs off to metres.
COP_DRAW_MARGIN_M = 0.1
#: Spacing of the CoM trail samples (the current point is always added).
TRAIL_STEP_S = 0.01

SEGMENTS = ("shank", "thigh", "pelvis", "hat")
POINTS = ("ankle", "knee", "hip", "lumbar", "head_top")
JOINTS = tuple(_core.JOINT_NAMES)
MUSCLES = tuple(_core.MUSCLE_NAMES)
#: Rerun's 2-D views draw y downwards: `world` carries this static flip (y → −y) for display.
FLIP_Y = rr.Transform3D(mat3x3=[[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]])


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


def outcome_markdown(result: Result, name: str | None = None, params: Mapping[str, Any] | None = None) -> str:
    """The `outcome` text document: label, strategy, stays-up, parameters and every metric."""
    o = result.outcome
    lines = [f"# {name}" if name else "# outcome", ""]
    lines += [
        f"- **label**: `{o.label}`",
        f"- **strategy**: `{o.strategy}`",
        f"- **stays up**: {fmt_value(o.stays_up)}"
        + (f" (later fall: {o.fall_direction})" if o.fall_direction else ""),
    ]
    if params:
        lines += ["", "## parameters", "", "| parameter | value |", "|---|---|"]
        lines += [f"| `{k}` | {fmt_value(v)} |" for k, v in params.items()]
    lines += ["", "## metrics", "", "| metric | value |", "|---|---|"]
    lines += [f"| `{k}` | {fmt_value(v)} |" for k, v in o.metrics.items()]
    lines += ["", f"Force arrows: {FORCE_SCALE_M_PER_N * 1000:g} m per 1000 N."]
    return "\n".join(lines) + "\n"


def synergy_names(model: Model) -> list[str]:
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


def _send_scalar(
    rec: rr.RecordingStream,
    path: str,
    times: rr.TimeColumn,
    values: np.ndarray,
    colour: Rgb,
    name: str,
    width: float = 1.5,
) -> None:
    rec.log(path, rr.SeriesLines(colors=[colour], names=[name], widths=[width]), static=True)
    rec.send_columns(
        path, indexes=[times], columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64))
    )


def _draw_order(x: float) -> Any:
    """A draw order as logged: a one-element batch."""
    return [x]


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
    tint: Rgb = colour if colour is not None else (0, 0, 0)  # used only when multi
    w = f"{prefix}world"
    label = name or ""

    # ---- static scene ----------------------------------------------------------------------
    rec.log(w, FLIP_Y, static=True)
    x_lo, x_hi = -1.0, 0.8
    rec.log(
        f"{w}/floor",
        rr.LineStrips2D(
            [[[x_lo, 0.0], [x_hi, 0.0]]], colors=[FLOOR_COLOUR], radii=[0.004], draw_order=_draw_order(1.0)
        ),
        static=True,
    )
    h = model.get("chair.height_m")
    sx0, sx1 = model.get("chair.seat_x_min_m"), model.get("chair.seat_x_max_m")
    chair = [[[sx0, h], [sx1, h]], [[sx0 + 0.02, h], [sx0 + 0.02, 0.0]], [[sx1 - 0.02, h], [sx1 - 0.02, 0.0]]]
    rec.log(
        f"{w}/chair",
        rr.LineStrips2D(
            chair, colors=[CHAIR_COLOUR], radii=[0.008, 0.006, 0.006], draw_order=_draw_order(2.0)
        ),
        static=True,
    )
    fx0, fx1 = model.get("outcome.support_x_min_m"), model.get("outcome.support_x_max_m")
    rec.log(
        f"{w}/support_area",
        rr.LineStrips2D(
            [[[fx0, 0.0], [fx1, 0.0]]],
            colors=[SUPPORT_COLOUR],
            radii=[0.012],
            labels=["support area"],
            show_labels=False,
            draw_order=_draw_order(3.0),
        ),
        static=True,
    )
    eta = model.get("outcome.height_threshold_m")
    rec.log(
        f"{w}/height_threshold",
        rr.LineStrips2D(
            [[[fx0 - 0.15, eta], [fx1 + 0.15, eta]]],
            colors=[THRESHOLD_COLOUR],
            radii=[0.002],
            labels=["η"],
            show_labels=False,
            draw_order=_draw_order(1.0),
        ),
        static=True,
    )

    # ---- the moving body -------------------------------------------------------------------
    # Everything on the dark body view keeps a 3:1 contrast with it (`style.on_dark`).
    seg_colours = (
        [on_dark(shade(tint, f)) for f in (-0.35, -0.15, 0.1, 0.3)] if multi else list(SEGMENT_COLOURS)
    )
    strips = np.stack([pts[:, :-1, :], pts[:, 1:, :]], axis=2).reshape(n * 4, 2, 2)
    rec.log(
        f"{w}/body",
        rr.LineStrips2D.from_fields(
            colors=seg_colours, radii=[0.012 if multi else 0.016], draw_order=_draw_order(20.0)
        ),
        static=True,
    )
    rec.send_columns(
        f"{w}/body", indexes=[times], columns=rr.LineStrips2D.columns(strips=strips).partition(np.full(n, 4))
    )
    rec.log(
        f"{w}/joints",
        rr.Points2D.from_fields(
            colors=[on_dark(shade(tint, 0.5)) if multi else JOINT_MARKER_COLOUR],
            radii=[0.02 if multi else 0.024],
            draw_order=_draw_order(21.0),
        ),
        static=True,
    )
    rec.send_columns(
        f"{w}/joints",
        indexes=[times],
        columns=rr.Points2D.columns(positions=pts.reshape(n * 5, 2)).partition(np.full(n, 5)),
    )
    # The CoM and its trail: the run's colour (lightened to stay visible) or a bright yellow.
    com_colour = on_dark(tint) if multi else COM_COLOUR
    rec.log(
        f"{w}/com",
        rr.Points2D.from_fields(
            colors=[com_colour],
            radii=[0.03],
            labels=[label or "CoM"],
            show_labels=False,
            draw_order=_draw_order(30.0),
        ),
        static=True,
    )
    rec.send_columns(f"{w}/com", indexes=[times], columns=rr.Points2D.columns(positions=com))
    rows = _trail_rows(t, TRAIL_STEP_S)
    rec.log(
        f"{w}/com_path",
        rr.LineStrips2D.from_fields(colors=[com_colour], radii=[0.006], draw_order=_draw_order(25.0)),
        static=True,
    )
    trail_ns = np.round(t[rows] * 1e9).astype(np.int64).astype("timedelta64[ns]")
    rec.send_columns(
        f"{w}/com_path",
        indexes=[rr.TimeColumn(TIMELINE, duration=trail_ns)],
        columns=rr.LineStrips2D.columns(strips=_trail(com, rows)),
    )

    # ---- forces ----------------------------------------------------------------------------
    # the chair force at the hip (point 2), the floor reaction at its CoP on the floor (a CoP far
    # off the foot, where the floor barely pushes, is drawn at the margin; a pull at the ankle)
    cop = np.asarray(tr.cop_x[idx], dtype=np.float64)
    heel, toe = model.get("foot.heel_x_m"), model.get("foot.toe_x_m")
    lo, hi = heel - COP_DRAW_MARGIN_M, toe + COP_DRAW_MARGIN_M
    ankle = pts[:, 0, :]
    cop_point = np.where(
        np.isfinite(cop)[:, None],
        np.stack([ankle[:, 0] + np.clip(np.nan_to_num(cop), lo, hi), np.zeros(len(cop))], axis=1),
        ankle,
    )
    for kind, force, colour_1, origins in (
        ("chair", tr.force_chair, CHAIR_FORCE_COLOUR, pts[:, 2, :]),
        ("floor", tr.force_floor, FLOOR_FORCE_COLOUR, cop_point),
    ):
        f = np.asarray(force[idx], dtype=np.float64)
        rec.log(
            f"{w}/forces/{kind}",
            rr.Arrows2D.from_fields(
                colors=[colour_1 if not multi else on_dark(shade(tint, 0.3))],
                radii=[0.006],
                draw_order=_draw_order(15.0),
            ),
            static=True,
        )
        rec.send_columns(
            f"{w}/forces/{kind}",
            indexes=[times],
            columns=rr.Arrows2D.columns(vectors=f * FORCE_SCALE_M_PER_N, origins=origins),
        )

    # ---- time series -----------------------------------------------------------------------
    def series_colour(i: int, palette: Sequence[Rgb]) -> Rgb:
        return tint if multi else palette[i % len(palette)]

    def series_name(s: str) -> str:
        return f"{label} {s}".strip() if multi else s

    groups = (
        ("joints/angle", tr.q, "{j} (rad)", 2.0, 0.0),
        ("joints/reference", tr.reference_q, "{j} reference (rad)", 1.0, 0.55),
        ("joints/torque/muscle", tr.torque_muscle, "{j} muscle (N·m)", 1.5, 0.0),
        ("joints/torque/postural", tr.torque_postural, "{j} postural (N·m)", 1.5, 0.0),
        ("joints/torque/impedance", tr.torque_impedance, "{j} impedance (N·m)", 1.5, 0.0),
        ("joints/torque/intrinsic", tr.torque_intrinsic, "{j} short-range stiffness (N·m)", 1.5, 0.0),
        ("joints/torque/tone", tr.torque_tone, "{j} stance tone (N·m)", 1.5, 0.0),
    )
    for base, arr, fmt, width, light in groups:
        a = np.asarray(arr)[idx]
        for k, j in enumerate(JOINTS):
            _send_scalar(
                rec,
                f"{prefix}{base}/{j}",
                times,
                a[:, k],
                shade(series_colour(k, JOINT_COLOURS), light),
                series_name(fmt.format(j=j)),
                width,
            )
    act = np.asarray(tr.activation)[idx]
    for i, mname in enumerate(MUSCLES):
        _send_scalar(
            rec,
            f"{prefix}muscles/activation/{mname}",
            times,
            act[:, i],
            series_colour(i, MUSCLE_COLOURS),
            series_name(mname),
        )
    syn = np.asarray(tr.synergy_activation)[idx]
    syn_names = (
        synergy_names(model)
        if syn.shape[1] == model.n_synergies
        else [f"S{j + 1}" for j in range(syn.shape[1])]
    )
    for js in range(syn.shape[1]):
        _send_scalar(
            rec,
            f"{prefix}synergies/{js + 1}",
            times,
            syn[:, js],
            series_colour(js, RUN_COLOURS),
            series_name(syn_names[js]),
            2.0,
        )
    _send_scalar(
        rec, f"{prefix}com/x", times, com[:, 0], series_colour(0, JOINT_COLOURS), series_name("x_CoM (m)")
    )
    _send_scalar(
        rec, f"{prefix}com/y", times, com[:, 1], series_colour(1, JOINT_COLOURS), series_name("y_CoM (m)")
    )

    rec.log(
        f"{prefix}outcome",
        rr.TextDocument(outcome_markdown(result, name, params), media_type=rr.MediaType.MARKDOWN),
        static=True,
    )
    return n
