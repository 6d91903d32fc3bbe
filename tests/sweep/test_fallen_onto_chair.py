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

from synstand.sweep.store import METRICS
from tests.sweep.stop_checks import SWEEPS, check_stop


@pytest.mark.slow
@pytest.mark.parametrize("path", SWEEPS, ids=[p.stem for p in SWEEPS])
def test_the_stop_keeps_every_class_and_ends_the_landings(path: Path) -> None:
    _, on, landed = check_stop(
        path, "outcome.stop_at_fallen_onto_chair", "fallen_onto_chair_time_s", "fallen_onto_chair"
    )
    event, end = METRICS.index("fallen_onto_chair_time_s"), METRICS.index("end_time_s")
    np.testing.assert_array_equal(on["metrics"][landed, end], on["metrics"][landed, event])
