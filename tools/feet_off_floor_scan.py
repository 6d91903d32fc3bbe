"""Engine 0.15: what ending a run when its feet would leave the floor over the toes changes.

    python tools/feet_off_floor_scan.py sweeps/*.toml [--stride K] [--threads N]

Runs every K-th point of each spec at its own horizon twice, with `outcome.stop_at_feet_off_floor`
off and on, and prints per spec: points, runs in which the event happens, runs whose label,
strategy or stays_up differ (the stop is kept only if this is 0), runs that end `diverged` off and
on, and the simulated seconds of both (docs/sweeps.md, "The feet leaving the floor").
"""

from __future__ import annotations

import argparse

import numpy as np

from synstand import _core
from synstand.sweep import load_spec
from synstand.sweep.store import METRICS, STOP_REASONS


def main() -> None:
    """Parse the arguments, run, print."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("specs", nargs="+")
    ap.add_argument("--stride", type=int, default=1, help="run every K-th point (default 1: all)")
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    event, end = METRICS.index("feet_off_floor_time_s"), METRICS.index("end_time_s")
    diverged = STOP_REASONS.index("diverged")
    print(
        "| spec | points | event | classes differing | diverged, off / on | simulated s, off / on | saved |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    for path in a.specs:
        spec = load_spec(path)
        idx = np.arange(0, spec.n_points, a.stride, dtype=np.uint64)
        off, on = (
            _core.SweepEngine(
                spec.model().replace({"outcome.stop_at_feet_off_floor": v}).core,
                spec.blocks,
                spec.duration_s,
                a.threads,
            ).run_indices(idx)
            for v in (False, True)
        )
        differ = np.zeros(len(idx), dtype=bool)
        for k in ("label", "strategy", "stays_up"):
            differ |= off[k] != on[k]
        t_off, t_on = (float(r["metrics"][:, end].sum()) for r in (off, on))
        n_event = int(np.isfinite(off["metrics"][:, event]).sum())
        n_div = [int((r["stop_reason"] == diverged).sum()) for r in (off, on)]
        print(
            f"| {spec.name} | {len(idx)} | {n_event} | {int(differ.sum())} | {n_div[0]} / {n_div[1]} | "
            f"{t_off:,.0f} / {t_on:,.0f} | {1 - t_on / t_off:.1%} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
