"""Issue 15: how much simulated time early stopping saves, and that it keeps every class.

    python tools/early_stop_savings.py sweeps/*.toml [--stride K] [--threads N]

Runs every K-th point of each spec twice (as the spec says; with `[sweep] early_stop = true`)
and prints per spec: points, points whose label, strategy or stays_up differ (must be 0),
simulated seconds of both and the share saved, and how the early runs ended.
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from synstand import _core
from synstand.sweep import load_spec
from synstand.sweep.spec import EARLY_STOP_SWITCHES
from synstand.sweep.store import METRICS, STOP_REASONS


def main() -> None:
    """Parse the arguments, run, print."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("specs", nargs="+")
    ap.add_argument("--stride", type=int, default=1, help="run every K-th point (default 1: all)")
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    end = METRICS.index("end_time_s")
    print("| spec | points | classes differing | simulated s, full | early | saved | early runs ended by |")
    print("|---|---:|---:|---:|---:|---:|---|")
    for path in a.specs:
        spec = load_spec(path)
        idx = np.arange(0, spec.n_points, a.stride, dtype=np.uint64)
        runs = []
        for changes in ({}, EARLY_STOP_SWITCHES):
            m = spec.model().replace(changes) if changes else spec.model()
            runs.append(_core.SweepEngine(m.core, spec.blocks, spec.duration_s, a.threads).run_indices(idx))
        full, early = runs
        differ = np.zeros(len(idx), dtype=bool)
        for k in ("label", "strategy", "stays_up"):
            differ |= early[k] != full[k]
        t_full = float(full["metrics"][:, end].sum())
        t_early = float(early["metrics"][:, end].sum())
        why = Counter(STOP_REASONS[i] for i in early["stop_reason"])
        print(
            f"| {spec.name} | {len(idx)} | {int(differ.sum())} | {t_full:,.0f} | {t_early:,.0f} | "
            f"{1 - t_early / t_full:.1%} | {', '.join(f'{k} {v}' for k, v in why.most_common())} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
