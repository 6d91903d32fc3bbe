"""What a stop (or any parameter change) does to the bundled sweeps: classes, the knee in the chair, time.

    python tools/stop_scan.py sweeps/*.toml --set outcome.stop_at_fallen_onto_chair=0 [--set P=V …]
        [--stride K] [--threads N]

Runs every K-th point of each spec at its own horizon twice, as the spec gives it and with the
changes, and prints per spec: points, runs whose label, strategy or stays_up differ (a stop is kept
only if this is 0), the knee's deepest point inside the chair (`max_knee_chair_depth_m`) and the
runs deeper than 1 cm, both ways, the stop reasons that the changes add, the runs that end
`diverged`, both ways, and the simulated seconds of both (docs/sweeps.md, "The feet leaving the
floor" with `--set outcome.stop_at_feet_off_floor=0`, "A fall that lands against the chair").
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from synstand import _core
from synstand.sweep import load_spec
from synstand.sweep.store import METRICS, STOP_REASONS


def _change(text: str) -> tuple[str, float]:
    path, _, value = text.partition("=")
    return path, float(value)


def main() -> None:
    """Parse the arguments, run, print."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("specs", nargs="+")
    ap.add_argument("--set", dest="changes", type=_change, action="append", required=True, help="P=V")
    ap.add_argument("--stride", type=int, default=1, help="run every K-th point (default 1: all)")
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    depth, end = METRICS.index("max_knee_chair_depth_m"), METRICS.index("end_time_s")
    diverged = STOP_REASONS.index("diverged")
    print(
        "| spec | points | classes differing | knee depth max (cm), off / on | > 1 cm, off / on "
        "| stops added | diverged, off / on | simulated s, off / on | saved |"
    )
    print("|---|---:|---:|---:|---:|---|---:|---:|---:|")
    for path in a.specs:
        spec = load_spec(path)
        idx = np.arange(0, spec.n_points, a.stride, dtype=np.uint64)
        off, on = (
            _core.SweepEngine(model.core, spec.blocks, spec.duration_s, a.threads).run_indices(idx)
            for model in (spec.model(), spec.model().replace(dict(a.changes)))
        )
        differ = np.zeros(len(idx), dtype=bool)
        for k in ("label", "strategy", "stays_up"):
            differ |= off[k] != on[k]
        d_off, d_on = (r["metrics"][:, depth] for r in (off, on))
        changed = off["stop_reason"] != on["stop_reason"]
        added = Counter(STOP_REASONS[i] for i in on["stop_reason"][changed])
        t_off, t_on = (float(r["metrics"][:, end].sum()) for r in (off, on))
        n_div = [int((r["stop_reason"] == diverged).sum()) for r in (off, on)]
        print(
            f"| {spec.name} | {len(idx)} | {int(differ.sum())} | "
            f"{100 * d_off.max():.2f} / {100 * d_on.max():.2f} | "
            f"{int((d_off > 0.01).sum())} / {int((d_on > 0.01).sum())} | "
            f"{', '.join(f'{k} {v}' for k, v in sorted(added.items()))} | {n_div[0]} / {n_div[1]} | "
            f"{t_off:,.0f} / {t_on:,.0f} | {1 - t_on / t_off:.1%} |",
            flush=True,
        )
        if differ.any():
            print("  differing points:", idx[differ][:20].tolist(), flush=True)


if __name__ == "__main__":
    main()
