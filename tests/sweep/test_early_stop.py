"""Issue 15: early stopping keeps every run's outcome class (label, strategy, stays_up).

Each bundled sweep (sweeps/*.toml) runs on a strided subset of its points twice: as the spec
says, and with `[sweep] early_stop = true` (`outcome.early_stop` after a fall after success,
`outcome.stop_at_unrecoverable_exit` after an exit before success with no recovery possible,
`outcome.stop_when_still` once a run that stood up holds still with every time input over).
Every class must be equal; the early runs must end no later, and some of them at an
unrecoverable exit (else the test proves nothing). `stays_up = false` (the run ends at success)
must keep label and strategy. The subsets are strided (every k-th point, about 300 per sweep)
to keep the test within a minute on two cores; `tools/early_stop_savings.py` runs whole sweeps.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from synstand import _core
from synstand.sweep import load_spec
from synstand.sweep.spec import EARLY_STOP_SWITCHES, NO_STAYS_UP_SWITCHES
from synstand.sweep.store import METRICS, STOP_REASONS

SWEEPS = sorted((Path(__file__).parents[2] / "sweeps").glob("*.toml"))
POINTS_PER_SWEEP = 300


def _run(spec, changes: dict, idx: np.ndarray, duration_s: float | None = None) -> dict:
    m = spec.model().replace(changes) if changes else spec.model()
    return _core.SweepEngine(m.core, spec.blocks, duration_s or spec.duration_s, 2).run_indices(idx)


def _subset(n: int) -> np.ndarray:
    return np.arange(0, n, max(1, n // POINTS_PER_SWEEP), dtype=np.uint64)


@pytest.mark.slow
@pytest.mark.parametrize("path", SWEEPS, ids=[p.stem for p in SWEEPS])
def test_early_stop_keeps_every_class(path: Path) -> None:
    spec = load_spec(path)
    idx = _subset(spec.n_points)
    full = _run(spec, {}, idx)
    early = _run(spec, EARLY_STOP_SWITCHES, idx)
    for k in ("label", "strategy", "stays_up", "fall_direction"):
        np.testing.assert_array_equal(early[k], full[k], err_msg=f"{path.stem}: {k}")
    end = METRICS.index("end_time_s")
    assert np.all(early["metrics"][:, end] <= full["metrics"][:, end])
    # The first exit from the support area and its time are what the label rests on.
    exit_ = METRICS.index("exit_time_s")
    np.testing.assert_array_equal(early["metrics"][:, exit_], full["metrics"][:, exit_])
    # On a grid's subset with falls, early stop ends some of them at the unrecoverable exit (else
    # the test proves nothing). (Not required of paper_fig8's five runs: on engine 0.14 its two
    # falls, +50 and +100 ms, land on the floor, a body contact, within the exit's hold.)
    stops = np.array(STOP_REASONS)[early["stop_reason"]]
    falls = [_core.LABEL_NAMES.index(k) for k in ("fell_forward", "fell_backward")]
    fell = np.isin(full["label"], falls)
    if fell.any() and len(idx) >= 100:
        assert (stops[fell] == "unrecoverable_exit").any(), path.stem


@pytest.mark.parametrize(
    ("sweep", "point"), [("random_onsets_sobol", 2209), ("onset_amplitude_s2_s3", 31483)]
)
def test_recovering_run_is_not_stopped(sweep: str, point: int) -> None:
    """Runs that leave the support area and still stand up: on engine 0.14 the two of the 16
    such runs in the bundled sweeps (all their points run) with the longest time from the exit to
    success in their sweeps, 0.924 s (point 2209 of random_onsets_sobol, the longest of all) and
    0.374 s (point 31483 of onset_amplitude_s2_s3). (Engine 0.13: points 2241 of
    random_onsets_sobol and 383 of onset_amplitude_s2_s3, 0.526 and 0.972 s, of 213 such runs;
    engine 0.12: points 1072 of
    random_onsets_sobol and 46640 of onset_amplitude_s2_s3, 0.457 and 0.843 s, of 601 such runs;
    engine 0.11: points 1983 of
    random_onsets_sobol and 46716 of onset_amplitude_s2_s3, 0.784 and 0.919 s, of 909 such runs;
    engine 0.10: points 112 of
    random_onsets_sobol and 17650 of onset_amplitude_s2_s3, the two that fell out and down the
    longest, 132 and 120 ms, which the hold of 50 ms of engines ≤ 0.9 stopped as falls; engine
    0.9: point 149 of random_onsets_sobol;
    engine 0.8: point 2154 of elderly; engine 0.7: point 205 of onset_d1_d3; engine 0.6: point
    43227 of onset_amplitude_s2_s3; engine 0.5: point 800 of onset_d1_d3; engine 0.4: point 2659
    of elderly; engine 0.3: point 40 of onset_d1_d3.)"""
    spec = load_spec(next(p for p in SWEEPS if p.stem == sweep))
    idx = np.array([point], dtype=np.uint64)
    full = _run(spec, {}, idx)
    early = _run(spec, EARLY_STOP_SWITCHES, idx)
    assert np.isfinite(full["metrics"][0, METRICS.index("exit_time_s")])
    assert _core.LABEL_NAMES[full["label"][0]] == "stood_up"
    assert _core.LABEL_NAMES[early["label"][0]] == "stood_up"
    assert STOP_REASONS[early["stop_reason"][0]] != "unrecoverable_exit"


def test_stop_at_success_keeps_label_and_strategy() -> None:
    spec = load_spec(next(p for p in SWEEPS if p.stem == "onset_d1_d3"))
    idx = _subset(spec.n_points)[::4]
    full = _run(spec, {}, idx)
    short = _run(spec, EARLY_STOP_SWITCHES | NO_STAYS_UP_SWITCHES, idx)
    np.testing.assert_array_equal(short["label"], full["label"])
    np.testing.assert_array_equal(short["strategy"], full["strategy"])
    stood = full["label"] == _core.LABEL_NAMES.index("stood_up")
    assert stood.any()
    stops = np.array(STOP_REASONS)[short["stop_reason"]]
    assert (stops[stood] == "success").all()
    # Stopped at success: never claims to stay up.
    assert not short["stays_up"][stood].any()
    end, succ = METRICS.index("end_time_s"), METRICS.index("success_time_s")
    np.testing.assert_array_equal(short["metrics"][stood, end], full["metrics"][stood, succ])


@pytest.mark.slow
@pytest.mark.parametrize("sweep", ["onset_d1_d3", "random_onsets_sobol"])
def test_still_stop_keeps_every_class_at_the_ten_second_horizon(sweep: str) -> None:
    """`outcome.stop_when_still` (in EARLY_STOP_SWITCHES) matters where a run outlasts its inputs:
    at the model's 10 s horizon (the bundled grids run 3 s, which ends before S4's drive does).
    On a strided subset every class equals the full runs', and every run that stays up ends
    `still`, before the horizon. (All points: docs/performance.md, engine 0.13.)"""
    spec = load_spec(next(p for p in SWEEPS if p.stem == sweep))
    idx = _subset(spec.n_points)
    full, early = _run(spec, {}, idx, 10.0), _run(spec, EARLY_STOP_SWITCHES, idx, 10.0)
    for k in ("label", "strategy", "stays_up", "fall_direction"):
        np.testing.assert_array_equal(early[k], full[k], err_msg=f"{sweep}: {k}")
    up = np.asarray(full["stays_up"], dtype=bool)
    assert up.any(), sweep
    stops = np.array(STOP_REASONS)[early["stop_reason"]]
    assert (stops[up] == "still").all() and not (stops[~up] == "still").any()
    end = METRICS.index("end_time_s")
    assert (early["metrics"][up, end] < 10.0).all()
