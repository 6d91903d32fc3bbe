"""Fig. 8 as a prediction with its boundaries (issue 8): where along an onset shift the outcome
class changes — unable_to_lift / fell_backward / stood_up-momentum / stood_up-stabilisation /
fell_forward, and where `stays_up` begins and ends — found on a coarse grid of the sweep engine
and refined by bisection to a tolerance (0.5 ms by default)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synstand import _core
from synstand.model import Model
from synstand.sweep.spec import EARLY_STOP_SWITCHES

STOOD_UP = list(_core.LABEL_NAMES).index("stood_up")
#: The paper's Fig. 8 points (s).
PAPER_POINTS_S = (-0.10, -0.05, 0.0, 0.05, 0.10)


@dataclass(frozen=True)
class Boundary:
    """A change of outcome class between two values of the axis `tol` or less apart."""

    below_s: float
    above_s: float
    class_below: str
    class_above: str

    @property
    def at_s(self) -> float:
        """The boundary's estimate: the midpoint of its bracket."""
        return 0.5 * (self.below_s + self.above_s)


def classes(
    model: Model, key: str, values: np.ndarray, threads: int = 2, early_stop: bool = True
) -> list[str]:
    """The outcome class at each value of `key`: the label, its strategy if stood up, and
    `/stays_up` when the body stays up to the horizon. With `early_stop` the runs end once their
    class is decided (the sweep's `early_stop = true`, which keeps every class: tested on the
    bundled sweeps, and here against a plain scan; on engine 0.13 the ensemble's boundaries are
    the same to the bit, in 0.46 of the time)."""
    m = model.replace(EARLY_STOP_SWITCHES) if early_stop else model
    eng = _core.SweepEngine(m.core, [([key], np.asarray(values, float)[:, None])], None, threads)
    r = eng.run(0, len(values))
    return [
        f"{_core.LABEL_NAMES[lab]}"
        + (f"-{_core.STRATEGY_NAMES[st]}" if lab == STOOD_UP else "")
        + ("/stays_up" if up else "")
        for lab, st, up in zip(r["label"], r["strategy"], r["stays_up"], strict=True)
    ]


def find(
    model: Model,
    key: str = "synergy.3.onset_shift_s",
    lo_s: float = -0.2,
    hi_s: float = 0.2,
    coarse_step_s: float = 0.005,
    tol_s: float = 0.0005,
    threads: int = 2,
    early_stop: bool = True,
) -> list[Boundary]:
    """Every class boundary of `key` in [lo, hi], each bracketed to ≤ `tol_s` (deterministic:
    the same model gives the same boundaries). A class that lives inside one coarse cell can be
    missed: refine `coarse_step_s` to look closer."""
    if not (hi_s > lo_s and coarse_step_s > 0 and tol_s > 0):
        raise _core.SynstandError(
            f"boundaries: need lo < hi and positive steps, got {lo_s}, {hi_s}, {coarse_step_s}, {tol_s}"
        )
    n = int(round((hi_s - lo_s) / coarse_step_s)) + 1
    grid = np.round(lo_s + coarse_step_s * np.arange(n), 9)
    cls = classes(model, key, grid, threads, early_stop)
    brackets = [(grid[i], grid[i + 1], cls[i], cls[i + 1]) for i in range(n - 1) if cls[i] != cls[i + 1]]
    while any(hi - lo > tol_s for lo, hi, _, _ in brackets):
        done = [b for b in brackets if b[1] - b[0] <= tol_s]
        open_ = [b for b in brackets if b[1] - b[0] > tol_s]
        mids = [0.5 * (lo + hi) for lo, hi, _, _ in open_]
        mid_classes = classes(model, key, np.array(mids), threads, early_stop)
        for (lo, hi, c_lo, c_hi), m, c in zip(open_, mids, mid_classes, strict=True):
            if c == c_lo:
                done.append((m, hi, c_lo, c_hi))
            elif c == c_hi:
                done.append((lo, m, c_lo, c_hi))
            else:  # a third class inside the bracket: two boundaries
                done += [(lo, m, c_lo, c), (m, hi, c, c_hi)]
        brackets = sorted(done)
    return [Boundary(float(b[0]), float(b[1]), str(b[2]), str(b[3])) for b in brackets]


def margins(bounds: list[Boundary], points_s: tuple[float, ...] = PAPER_POINTS_S) -> dict[float, float]:
    """Distance (s) of each point to the nearest boundary (inf where there is none)."""
    return {p: min((abs(b.at_s - p) for b in bounds), default=float("inf")) for p in points_s}


def segments(
    bounds: list[Boundary], lo_s: float, hi_s: float, class_at_lo: str
) -> list[tuple[float, float, str]]:
    """The axis [lo, hi] cut at the boundaries: (start, end, class) per interval."""
    cuts = [lo_s] + [b.at_s for b in bounds] + [hi_s]
    names = [bounds[0].class_below if bounds else class_at_lo] + [b.class_above for b in bounds]
    return [(cuts[i], cuts[i + 1], names[i]) for i in range(len(names))]
