"""Engine 0.15: a run ends when its feet would leave the floor as the body goes over its toes
(`outcome.stop_at_feet_off_floor`, docs/sweeps.md), and that keeps every run's outcome class.

Each bundled sweep runs on a strided subset of its points (about 300) at its own horizon with the
stop off and on: label, strategy and stays_up must be equal, the event must happen in some runs
of the grids (else the test proves nothing), and with the stop no run that went over its toes
ends `diverged` (tests/sweep/stop_checks.py). `tools/stop_scan.py --set
outcome.stop_at_feet_off_floor=0` runs whole sweeps.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from synstand import _core
from synstand.sweep.store import METRICS, STOP_REASONS
from tests.sweep.stop_checks import SWEEPS, check_stop, run_with

SWITCH = "outcome.stop_at_feet_off_floor"
EVENT = METRICS.index("feet_off_floor_time_s")


@pytest.mark.slow
@pytest.mark.parametrize("path", SWEEPS, ids=[p.stem for p in SWEEPS])
def test_the_stop_keeps_every_class_and_ends_the_runaways(path: Path) -> None:
    off, _, event = check_stop(path, SWITCH, "feet_off_floor_time_s", "feet_off_floor")
    # A run that ran away after the event is labelled by its fall even without the stop.
    ran_away = event & (np.array(STOP_REASONS)[off["stop_reason"]] == "diverged")
    assert not np.any(off["label"][ran_away] == _core.LABEL_NAMES.index("diverged")), path.stem


def test_a_pull_behind_the_heels_is_not_a_fall() -> None:
    """Point 7139 of onset_amplitude_s2_s3 (engine 0.15): the CoM leaves behind the heels at
    1.50 s, the floor pulls the feet (up to 223 N), and the body comes back over them, stands at
    1.74 s and stays up to 3 s. The stop watches the toes only (docs/sweeps.md)."""
    path = next(p for p in SWEEPS if p.stem == "onset_amplitude_s2_s3")
    r = run_with(path, SWITCH, True, np.array([7139], dtype=np.uint64))
    assert r["metrics"][0, METRICS.index("floor_min_force_y_n")] < 0.0
    assert np.isfinite(r["metrics"][0, METRICS.index("exit_time_s")])
    assert _core.LABEL_NAMES[r["label"][0]] == "stood_up" and bool(r["stays_up"][0])
    assert not np.isfinite(r["metrics"][0, EVENT])
