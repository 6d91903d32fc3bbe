"""The sweep benchmark still runs against today's API (a tiny configuration; nothing is timed).

`benchmarks/bench_sweep.py` drives internals of `synstand.sweep` (the per-chunk store) to
measure the Python side's cost; when those move, the benchmark must move with them. Its
numbers are never asserted here: speed goals are measured by the benchmark itself.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_sweep.py"


@pytest.mark.skipif(not BENCH.exists(), reason="benchmarks/ is part of the source tree, not of the wheel")
def test_bench_sweep_runs_to_the_end_on_a_tiny_grid() -> None:
    p = subprocess.run(
        [sys.executable, str(BENCH), "--side", "2", "--repeat", "1", "--rss-points", "4"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    # Every section printed: both thread counts, the scaling line and the RSS run.
    expected = (
        "1 thread: 4 full 3 s simulations",
        "2 threads: 4 full 3 s simulations",
        "1 → 2 threads:",
        "peak RSS",
    )
    for line in expected:
        assert line in p.stdout, f"missing {line!r} in the benchmark's output"
