"""Engine 0.16: a run ends when a decided fall lands against the chair (the knee inside the
chair's block after a later fall or an exit that cannot recover; `outcome.stop_at_fallen_onto_chair`,
docs/sweeps.md), and that keeps every run's outcome class.

Each bundled sweep runs on a strided subset of its points (about 300) at its own horizon with the
stop off and on: label, strategy and stays_up must be equal, the event's time must be the same
both ways, the event must happen in some runs of the grids (else the test proves nothing), and a
run that lands ends there. (How deep its knee got is not asserted: over the full grids 2 of the
1,197 landings had it deeper than 1 cm before the fall was decided, docs/sweeps.md.)
`tools/stop_scan.py` runs whole sweeps.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from synstand import _core
from synstand.sweep import load_spec
from synstand.sweep.store import METRICS, STOP_REASONS

SWEEPS = sorted((Path(__file__).parents[2] / "sweeps").glob("*.toml"))
POINTS_PER_SWEEP = 300
EVENT = METRICS.index("fallen_onto_chair_time_s")
END = METRICS.index("end_time_s")


def _run(spec, stop: bool, idx: np.ndarray) -> dict:
    m = spec.model().replace({"outcome.stop_at_fallen_onto_chair": stop})
    return _core.SweepEngine(m.core, spec.blocks, spec.duration_s, 2).run_indices(idx)


@pytest.mark.slow
@pytest.mark.parametrize("path", SWEEPS, ids=[p.stem for p in SWEEPS])
def test_the_stop_keeps_every_class_and_ends_the_landings(path: Path) -> None:
    spec = load_spec(path)
    idx = np.arange(0, spec.n_points, max(1, spec.n_points // POINTS_PER_SWEEP), dtype=np.uint64)
    off, on = _run(spec, False, idx), _run(spec, True, idx)
    for k in ("label", "strategy", "stays_up"):
        np.testing.assert_array_equal(on[k], off[k], err_msg=f"{path.stem}: {k}")
    event = np.isfinite(off["metrics"][:, EVENT])
    np.testing.assert_array_equal(on["metrics"][:, EVENT], off["metrics"][:, EVENT])
    stops = np.array(STOP_REASONS)[on["stop_reason"]]
    assert np.all(stops[event] == "fallen_onto_chair"), path.stem
    assert not np.any(stops[~event] == "fallen_onto_chair"), path.stem
    np.testing.assert_array_equal(on["metrics"][event, END], on["metrics"][event, EVENT])
    if len(idx) >= 100:
        assert event.any(), path.stem
