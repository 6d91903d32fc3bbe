"""Benchmark: `synstand calibrate` on the default model from the reference subject's extracted set
(`make nominal`'s step 10), as the README states it (issue 8's goal: ≤ 10 min on 2 cores).

Reports the wall time, the time per generation and the simulated seconds per wall second, with the
CPU model and thread count; the result's cost shows it is the same search as `make nominal`'s.

    python benchmarks/bench_calibrate.py [--generations 200] [--restarts N] [--threads 2]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from bench_simulate import cpu_model  # the same folder: the scripts run from it

import synstand
from synstand.study import calibrate as rule

START = Path(__file__).resolve().parents[1] / "models" / "extracted_synergies.toml"


def main() -> None:
    """Time one calibration."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--generations", type=int, default=rule.Settings.generations)
    ap.add_argument("--restarts", type=int, default=rule.Settings.restarts, help="independent searches")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    start = synstand.Model.default().with_synergies(START)
    settings = rule.Settings(generations=args.generations, restarts=args.restarts)
    runs_per_candidate = len(rule.scenarios(start, settings)) + len(rule.success_pushes(settings))
    runs_per_gen = settings.population * runs_per_candidate
    t0 = time.perf_counter()
    res = rule.calibrate(start, settings, threads=args.threads)
    wall = time.perf_counter() - t0
    horizon = start.get("simulation.duration_s")
    gens = args.generations * args.restarts
    sim_rate = gens * runs_per_gen * horizon / wall
    print(f"CPU: {cpu_model()} ({os.cpu_count()} logical), {args.threads} threads")
    print(
        f"calibrate: {args.restarts} × {args.generations} generations × {runs_per_gen} runs "
        f"of ≤ {horizon:g} s in {wall:.1f} s ({wall / gens:.2f} s per generation; {sim_rate:.0f} simulated s "
        f"per wall s at most, early stop shortens runs); cost {res.cost:.4f} "
        f"(seed {res.seed}, generation {res.generation + 1})"
    )


if __name__ == "__main__":
    main()
