"""What every stop of the outcome logic must keep on the bundled sweeps (engine 0.15's feet leaving
the floor, engine 0.16's fall landing against the chair): shared by their tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from synstand import _core
from synstand.sweep import load_spec
from synstand.sweep.store import METRICS, STOP_REASONS

SWEEPS = sorted((Path(__file__).parents[2] / "sweeps").glob("*.toml"))
POINTS_PER_SWEEP = 300


def run_with(path: Path, switch: str, on: bool, idx: np.ndarray) -> dict:
    """The points `idx` of the spec at `path`, at its own horizon, with `switch` set to `on`."""
    spec = load_spec(path)
    m = spec.model().replace({switch: on})
    return _core.SweepEngine(m.core, spec.blocks, spec.duration_s, 2).run_indices(idx)


def check_stop(path: Path, switch: str, event: str, reason: str) -> tuple[dict, dict, np.ndarray]:
    """Run a strided subset of the spec (about `POINTS_PER_SWEEP` points) with `switch` off and on.
    Label, strategy and stays_up must be equal; the event's time (metric `event`) the same both
    ways; the runs with the event, and only they, end with stop reason `reason`; and a grid
    (≥ 100 points run) has the event somewhere, else the check proves nothing. Returns (off, on,
    the runs with the event)."""
    n = load_spec(path).n_points
    idx = np.arange(0, n, max(1, n // POINTS_PER_SWEEP), dtype=np.uint64)
    off, on = run_with(path, switch, False, idx), run_with(path, switch, True, idx)
    for k in ("label", "strategy", "stays_up"):
        np.testing.assert_array_equal(on[k], off[k], err_msg=f"{path.stem}: {k}")
    col = METRICS.index(event)
    happened = np.isfinite(off["metrics"][:, col])
    np.testing.assert_array_equal(on["metrics"][:, col], off["metrics"][:, col])
    stops = np.array(STOP_REASONS)[on["stop_reason"]]
    assert np.all(stops[happened] == reason), path.stem
    assert not np.any(stops[~happened] == reason), path.stem
    if len(idx) >= 100:
        assert happened.any(), path.stem
    return off, on, happened
