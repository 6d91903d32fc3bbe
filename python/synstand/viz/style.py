"""The one colour and label scheme of every view: the map PNG and the paper's figures (matplotlib,
hex strings), the Rerun recordings and their strategy map (RGB tuples), and how values and axes are
printed in labels.

Everything that colours an outcome or a run goes through `PALETTE`: an outcome class (label, with
`stood_up` split by strategy) and a run index have the same colour in `synstand map`'s PNG, in
`synstand record`'s Rerun map and in the Fig. 8 figure and recording. Outcome colours are the
Okabe–Ito colour-blind-safe set (Okabe & Ito 2008); run colours are Tableau 10.
"""

from __future__ import annotations

import colorsys
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

Rgb = tuple[int, int, int]


def hex_colour(c: Rgb) -> str:
    """'#rrggbb' of an RGB tuple (what matplotlib takes)."""
    return f"#{c[0]:02x}{c[1]:02x}{c[2]:02x}"


def relative_luminance(c: Rgb) -> float:
    """WCAG 2.1 relative luminance of an sRGB colour, in [0, 1]."""

    def lin(v: int) -> float:
        s = v / 255.0
        return s / 12.92 if s <= 0.04045 else ((s + 0.055) / 1.055) ** 2.4

    r, g, b = (lin(v) for v in c)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def contrast_ratio(a: Rgb, b: Rgb) -> float:
    """WCAG 2.1 contrast ratio (1 … 21) between two colours."""
    la, lb = sorted((relative_luminance(a), relative_luminance(b)), reverse=True)
    return (la + 0.05) / (lb + 0.05)


def shade(c: Rgb, f: float) -> Rgb:
    """Mix colour `c` towards white (f > 0) or black (f < 0) by |f| ∈ [0, 1]."""
    if f >= 0:
        return tuple(int(round(v + (255 - v) * f)) for v in c)  # type: ignore[return-value]
    return tuple(int(round(v * (1 + f))) for v in c)  # type: ignore[return-value]


#: The background of the Rerun body and map views (set in their blueprints, so the contrast of
#: what is drawn on it is known): the viewer's dark theme.
VIEW_BACKGROUND: Rgb = (18, 18, 18)
#: Least contrast of a drawing against `VIEW_BACKGROUND` (WCAG 2.1 non-text contrast, 1.4.11).
MIN_CONTRAST = 3.0


def on_dark(c: Rgb, background: Rgb = VIEW_BACKGROUND, min_contrast: float = MIN_CONTRAST) -> Rgb:
    """`c`, lightened in 5 % steps until it has `min_contrast` against `background`."""
    f = 0.0
    out = c
    while contrast_ratio(out, background) < min_contrast and f < 1.0:
        f = min(1.0, f + 0.05)
        out = shade(c, f)
    return out


@dataclass(frozen=True)
class Palette:
    """Colours of outcome classes, strategies, stays-up and runs, shared by every view."""

    #: By label; `stood_up` alone is drawn in its strategy's colour where the strategy is known.
    labels: Mapping[str, Rgb]
    strategies: Mapping[str, Rgb]
    #: After success: stays up / falls later / not applicable (no success).
    stays_up: Mapping[str, Rgb]
    runs: tuple[Rgb, ...]
    run_names: tuple[str, ...]
    unknown: Rgb = (255, 0, 255)
    #: The order of outcome classes in legends (the order of the success criteria).
    class_order: tuple[str, ...] = field(
        default=(
            "stood_up/momentum",
            "stood_up/stabilisation",
            "stood_up",
            "fell_forward",
            "fell_backward",
            "unable_to_lift",
            "diverged",
        )
    )

    def outcome_class(self, label: str, strategy: str | None = None) -> str:
        """'stood_up/momentum', 'stood_up/stabilisation', or the label itself."""
        if label == "stood_up" and strategy in ("momentum", "stabilisation"):
            return f"stood_up/{strategy}"
        return label

    def outcome(self, label: str, strategy: str | None = None) -> Rgb:
        """The colour of an outcome class: a success in its strategy's colour, else its label's."""
        cls = self.outcome_class(label, strategy)
        if cls.startswith("stood_up/"):
            return self.strategies[cls.split("/", 1)[1]]
        return self.labels.get(label, self.unknown)

    def outcome_classes(self) -> dict[str, Rgb]:
        """{outcome class: colour} of every class, in legend order."""
        return {k: self.outcome(*k.split("/", 1)) for k in self.class_order}

    def run_colours(self, n: int) -> list[Rgb]:
        """A distinct colour per run, in run order: Tableau 10 up to 10 runs, even hues beyond."""
        if n <= len(self.runs):
            return list(self.runs[:n])
        return [
            tuple(int(round(255 * c)) for c in colorsys.hsv_to_rgb(i / n, 0.75, 0.95))  # type: ignore[misc]
            for i in range(n)
        ]

    def run_colour_name(self, c: Rgb) -> str:
        """'blue', 'orange', … for a Tableau colour, else its hex code."""
        return self.run_names[self.runs.index(c)] if c in self.runs else hex_colour(c)

    @staticmethod
    def hex(c: Rgb) -> str:
        """'#rrggbb' (matplotlib)."""
        return hex_colour(c)


PALETTE = Palette(
    labels={
        "stood_up": (0, 158, 115),  # bluish green
        "fell_forward": (230, 159, 0),  # orange
        "fell_backward": (213, 94, 0),  # vermillion
        "unable_to_lift": (150, 150, 150),  # grey
        "diverged": (204, 121, 167),  # reddish purple (visible on dark and light backgrounds)
    },
    strategies={
        "momentum": (0, 114, 178),  # blue
        "stabilisation": (86, 180, 233),  # sky blue
        "none": (221, 221, 221),
    },
    stays_up={"yes": (0, 158, 115), "falls later": (240, 228, 66), "no success": (221, 221, 221)},
    runs=(
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ),
    run_names=("blue", "orange", "green", "red", "purple", "brown", "pink", "grey", "olive", "cyan"),
)

# Names kept for existing callers; all derived from `PALETTE`.
RUN_COLOURS: tuple[Rgb, ...] = PALETTE.runs
RUN_COLOUR_NAMES: tuple[str, ...] = PALETTE.run_names
OUTCOME_COLOURS: dict[str, Rgb] = PALETTE.outcome_classes()
LABEL_COLOURS: dict[str, str] = {k: hex_colour(v) for k, v in PALETTE.labels.items()}
STRATEGY_COLOURS: dict[str, str] = {k: hex_colour(v) for k, v in PALETTE.strategies.items()}
STAYS_UP_COLOURS: dict[str, str] = {k: hex_colour(v) for k, v in PALETTE.stays_up.items()}

# Colours of the body view and the time series (not outcomes or runs).
SEGMENT_COLOURS: tuple[Rgb, ...] = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40))
JOINT_COLOURS: tuple[Rgb, ...] = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40))
MUSCLE_COLOURS: tuple[Rgb, ...] = (
    (31, 119, 180),
    (174, 199, 232),
    (255, 127, 14),
    (255, 187, 120),
    (44, 160, 44),
    (152, 223, 138),
    (214, 39, 40),
    (255, 152, 150),
    (148, 103, 189),
    (197, 176, 213),
    (140, 86, 75),
    (227, 119, 194),
)
#: The CoM of a single run: a bright yellow that stands out on the dark view and from the segments.
COM_COLOUR: Rgb = (255, 221, 51)
#: Joint markers of a single run.
JOINT_MARKER_COLOUR: Rgb = (220, 220, 220)
FLOOR_COLOUR: Rgb = (130, 130, 130)
CHAIR_COLOUR: Rgb = (160, 115, 70)
SUPPORT_COLOUR: Rgb = (0, 170, 90)
THRESHOLD_COLOUR: Rgb = (170, 170, 170)
CHAIR_FORCE_COLOUR: Rgb = (160, 115, 70)
FLOOR_FORCE_COLOUR: Rgb = (130, 130, 130)
#: Axis frame and tick labels of the Rerun strategy map.
MAP_AXES_COLOUR: Rgb = (150, 150, 150)


#: Parameters named by their meaning on figure axes; the unit (s) is shown in ms for onset times.
_SYNERGY_AXES = {
    "onset_shift_s": ("δ{j}, onset shift of synergy {j}", "ms", 1000.0),
    "amplitude_scale": ("α{j}, amplitude scale of synergy {j}", "", 1.0),
    "onset_s": ("onset of synergy {j}", "ms", 1000.0),
    "amplitude": ("amplitude of synergy {j}", "", 1.0),
}
_SYNERGY_RE = re.compile(r"^synergy\.(\d+)\.([a-z_]+)$")
#: Unit suffixes of parameter names (`height_m`), removed when the unit is shown beside the name.
_UNIT_SUFFIX_RE = re.compile(r"_(s|m|n|nm|kg|rad|radps|hz|mps2|npm|nspm|kgm2|nm_per_rad|nms_per_rad)$")


def axis_scale(path: str) -> float:
    """Factor from the parameter's SI value to its display unit on an axis (1000 for s → ms)."""
    m = _SYNERGY_RE.match(path)
    if m and m.group(2) in _SYNERGY_AXES:
        return _SYNERGY_AXES[m.group(2)][2]
    return 1.0


def axis_label(path: str, unit: str | None = None) -> str:
    """An axis name with its unit, e.g. "δ3, onset shift of synergy 3 (ms)" for
    `synergy.3.onset_shift_s`, "chair height (m)" for `chair.height_m` (`unit`: the parameter
    registry's, `Model.params()`); a dimensionless unit ("1") or none shows no brackets."""
    m = _SYNERGY_RE.match(path)
    if m and m.group(2) in _SYNERGY_AXES:
        text, display_unit, _ = _SYNERGY_AXES[m.group(2)]
        name = text.format(j=m.group(1))
        return f"{name} ({display_unit})" if display_unit else name
    has_unit = bool(unit) and unit != "1"
    parts = [_UNIT_SUFFIX_RE.sub("", p) if has_unit else p for p in path.split(".")]
    name = " ".join(parts).replace("_", " ")
    return f"{name} ({str(unit).replace('*', '·')})" if has_unit else name


def parameter_units(model: Any) -> dict[str, str]:
    """{parameter path: unit} of a `Model`'s registry."""
    return {p: u for p, _v, u, _lo, _hi in model.params()}


def run_colours(n: int) -> list[Rgb]:
    """A distinct colour per run (`PALETTE.run_colours`)."""
    return PALETTE.run_colours(n)


def fmt_value(v: Any) -> str:
    """A value as labels show it: booleans as true/false, floats to 4 significant digits (NaN "–")."""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if math.isnan(x):
            return "–"
        return f"{x:.4g}"
    return str(v)
