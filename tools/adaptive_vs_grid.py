"""Issue 15: an adaptive map against the full grid of the same spec.

    python tools/adaptive_vs_grid.py ADAPTIVE_DIR GRID_DIR

Prints the share of fine cells whose outcome class (label, strategy, stays_up) is identical,
whether every differing cell lies within one fine cell of a boundary of the full grid, and the
simulated time and RK4 steps the adaptive map used against the full grid's.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from synstand.sweep import adaptive, load, load_filled


def main() -> None:
    """Parse the arguments, run, print."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("adaptive_dir", type=Path)
    ap.add_argument("grid_dir", type=Path)
    a = ap.parse_args()
    plan = json.loads((a.adaptive_dir / "plan.json").read_text())
    shape = tuple(len(b["values"]) for b in plan["blocks"])
    filled = load_filled(a.adaptive_dir)
    grid = load(a.grid_dir)
    if grid.height != filled.height:
        raise SystemExit(f"{a.grid_dir}: {grid.height} rows, the map has {filled.height} points")
    need_up = filled["stays_up"].null_count() == 0
    g = grid if need_up else grid.with_columns(stays_up=None)
    mine = adaptive.class_codes(filled).reshape(shape)
    truth = adaptive.class_codes(g).reshape(shape)
    same = mine == truth
    # A cell of the full grid on a boundary: some neighbour (any of the 3^d − 1) differs.
    pad = np.pad(truth, 1, mode="edge")
    on_boundary = np.zeros(shape, dtype=bool)
    for off in np.ndindex(*(3,) * truth.ndim):
        sl = tuple(slice(o, o + n) for o, n in zip(off, shape))
        on_boundary |= pad[sl] != truth
    report = json.loads((a.adaptive_dir / "adaptive.json").read_text())
    t_grid = float(grid["end_time_s"].sum())
    dt = plan_dt(a.grid_dir)
    steps_grid = int(np.round(grid["end_time_s"].to_numpy() / dt).sum())
    differ = int((~same).sum())
    print(f"fine cells: {same.size}; identical in outcome class: {same.mean():.3%} ({differ} differ)")
    off = int((~same & ~on_boundary).sum())
    print(f"differing cells more than one fine cell from a full-grid boundary: {off}")
    print(
        f"runs: {report['runs']} ({report['runs_screened']} screened) at {report['points_run']} points; "
        f"per level {report['runs_per_level']}"
    )
    print(
        f"simulated time: {report['simulated_s']:,.0f} s of the grid's {t_grid:,.0f} s "
        f"({report['simulated_s'] / t_grid:.1%}); RK4 steps {report['rk4_steps']:,} of {steps_grid:,} "
        f"({report['rk4_steps'] / steps_grid:.1%})"
    )


def plan_dt(d: Path) -> float:
    """The model step of a sweep directory's base model."""
    from synstand.sweep import base_model

    return float(base_model(d).get("simulation.dt_s"))


if __name__ == "__main__":
    main()
