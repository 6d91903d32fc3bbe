"""Sweep benchmark: simulations/s at 1 and 2 threads, per-point overhead, peak RSS.

    python benchmarks/bench_sweep.py                 # everything (the RSS run takes a while)
    python benchmarks/bench_sweep.py --rss-points 0  # skip the big RSS run

Numbers, as measured (never asserted: this is not a test):
- engine rate: `SweepEngine.run` over N full-length simulations (early stop off), 1 and 2 threads;
- sweep rate: `synstand.sweep.run` (engine + parquet parts + checks) on the same points;
- per-point overhead: Python/storage share = 1 − engine time / sweep time; Rust-side
  per-point set-up (model copy + parameter set + validation) from `SweepEngine.check`;
- peak RSS of a `synstand sweep` subprocess over a large sweep (ru_maxrss of the child).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import synstand
from synstand import _core, sweep
from synstand.sweep import store as store_module

GOAL_RATE = 600.0
GOAL_SCALING = 1.8
GOAL_RSS_GIB = 1.0
GOAL_OVERHEAD = 0.05


def grid_spec(n_side: int, duration: float, name: str) -> str:
    return f"""
[sweep]
name = "{name}"
duration_s = {duration}
[set]
"outcome.early_stop" = false
[axes]
"synergy.3.onset_shift_s" = {{ start = -0.15, stop = 0.15, num = {n_side} }}
"synergy.2.amplitude_scale" = {{ start = 0.7, stop = 1.3, num = {n_side} }}
"""


def cpu_s() -> float:
    t = os.times()
    return t.user + t.system


def best_of(f, repeat: int, cpu: list | None = None) -> float:
    """Best wall time of `repeat` runs; the process CPU time of that run goes into `cpu`."""
    best = (float("inf"), 0.0)
    for _ in range(repeat):
        c0, t0 = cpu_s(), time.perf_counter()
        f()
        dt, dc = time.perf_counter() - t0, cpu_s() - c0
        if dt < best[0]:
            best = (dt, dc)
    if cpu is not None:
        cpu.append(best[1])
    return best[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--side",
        type=int,
        default=20,
        help="grid side: side² full 3 s simulations per rate measurement (default 20 → 400)",
    )
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rss-points", type=int, default=100_000, help="points of the RSS run (0 = skip)")
    ap.add_argument(
        "--rss-duration",
        type=float,
        default=0.5,
        help="simulated seconds per point in the RSS run (memory does not grow with it: nothing is recorded)",
    )
    ap.add_argument("--rss-threads", type=int, default=2)
    a = ap.parse_args()

    print(
        f"synstand {synstand.__version__}, engine {_core.ENGINE_VERSION} ({_core.ENGINE_ISA} build), "
        f"{os.cpu_count()} CPUs, load average {os.getloadavg()}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        specp = tmp / "rate.toml"
        specp.write_text(grid_spec(a.side, 3.0, "rate"))
        spec = sweep.load_spec(specp)
        model = spec.model()
        n = spec.n_points

        # Single simulate() calls from Python (the baseline a hand-written loop would get).
        m0 = model.replace({"synergy.3.onset_shift_s": 0.0})
        k = 30
        cpu1: list = []
        t_single = (
            best_of(
                lambda: [synstand.simulate(m0, duration_s=3.0, record=False) for _ in range(k)],
                a.repeat,
                cpu1,
            )
            / k
        )
        c_single = cpu1[0] / k
        print(
            f"\nsingle synstand.simulate (3 s, no record): {t_single * 1e3:.2f} ms wall, "
            f"{c_single * 1e3:.2f} ms CPU "
            f"→ {1 / t_single:.0f} sims/s on one core ({1 / c_single:.0f} uncontended)"
        )

        rates = {}
        for threads in (1, 2):
            eng = _core.SweepEngine(model.core, spec.blocks, 3.0, threads)
            cpu: list = []
            t_eng = best_of(lambda: eng.run(0, n), a.repeat, cpu)
            t_chk = best_of(eng.check, a.repeat)

            def full_sweep() -> None:
                out = tmp / f"out_{threads}_{time.monotonic_ns()}"
                sweep.run(spec, out, threads=threads)

            t_sw = best_of(full_sweep, a.repeat)

            # The Python side alone (rows → Polars frame → atomic parquet part), on stored results:
            # what each chunk adds while the pool waits. Independent of machine load on the pool.
            chunk = sweep.DEFAULT_CHUNK_SIZE
            bounds = [(s0, min(s0 + chunk, n)) for s0 in range(0, n, chunk)]
            results = [(c, (s0, e0), eng.run(s0, e0)) for c, (s0, e0) in enumerate(bounds)]
            store_dir = tmp / f"store_{threads}"
            (store_dir / "parts").mkdir(parents=True)

            def store() -> None:
                # What `sweep.run` does per chunk once the engine returns: the rows' frame, then
                # the part and its manifest entry, each written atomically (store.write_chunk).
                for c, points, res in results:
                    df = store_module.results_frame(res, eng.axis_paths, c)
                    store_module.write_chunk(store_dir, c, "bench", points, df, None)

            t_store = best_of(store, a.repeat)
            sim_wall = cpu[0] / threads  # the simulations' share of wall time on an uncontended machine
            rates[threads] = (n / t_eng, n / t_sw)
            print(
                f"\n{threads} thread{'s' if threads > 1 else ''}: {n} full 3 s simulations\n"
                f"  engine (SweepEngine.run):        {t_eng:.3f} s → {n / t_eng:7.1f} sims/s\n"
                f"  CPU time {cpu[0]:.3f} s = {cpu[0] / n * 1e3:.2f} ms per simulation; cores "
                f"obtained {cpu[0] / t_eng:.2f} of {threads} "
                "(other processes share this machine); uncontended estimate "
                f"{threads * n / cpu[0]:.0f} sims/s\n"
                f"  sweep.run (engine + parquet):    {t_sw:.3f} s → {n / t_sw:7.1f} sims/s\n"
                f"  wall-clock difference sweep.run − engine: {t_sw - t_eng:+.3f} s (noisy under load)\n"
                f"  Python per-point overhead (frame + parquet part, chunks of {chunk}): "
                f"{t_store / n * 1e6:.1f} µs per point = "
                f"{t_store / (t_store + sim_wall):.2%} of the run time at {threads} thread(s) "
                f"(goal < {GOAL_OVERHEAD:.0%})\n"
                "  Rust per-point set-up (model copy + parameter set, from check()): "
                f"{t_chk / n * 1e6 * threads:.1f} µs per point "
                f"({t_chk / t_eng:.2%} of the engine time)\n"
                "  engine CPU per point − single simulate CPU: "
                f"{(cpu[0] / n - c_single) * 1e6:+.0f} µs (run id, engine set-up, collection; noisy)"
            )
        r1, r2 = rates[1][0], rates[2][0]
        print(
            f"\nrate at 2 threads: {rates[2][1]:.0f} sims/s through sweep.run (goal ≥ "
            f"{GOAL_RATE:.0f}: {'met' if rates[2][1] >= GOAL_RATE else 'NOT met'})"
            f"\n1 → 2 threads: ×{r2 / r1:.2f} engine, ×{rates[2][1] / rates[1][1]:.2f} "
            f"sweep.run (goal ≥ ×{GOAL_SCALING}: {'met' if r2 / r1 >= GOAL_SCALING else 'NOT met'})"
        )

        if a.rss_points > 0:
            side = int(np.ceil(np.sqrt(a.rss_points)))
            big = tmp / "big.toml"
            big.write_text(grid_spec(side, a.rss_duration, "rss"))
            npts = side * side
            print(
                f"\nRSS run: `synstand sweep` of {npts} points × {a.rss_duration} s on "
                f"{a.rss_threads} threads (subprocess) …",
                flush=True,
            )
            t0 = time.perf_counter()
            p = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "synstand",
                    "sweep",
                    str(big),
                    "--out",
                    str(tmp / "big"),
                    "--threads",
                    str(a.rss_threads),
                ],
                capture_output=True,
                text=True,
            )
            dt = time.perf_counter() - t0
            if p.returncode != 0:
                print(p.stderr)
                sys.exit("RSS run failed")
            rss_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
            print(
                f"  {dt:.1f} s wall ({npts / dt:.0f} points/s incl. start-up); peak RSS "
                f"{rss_kib / 1024:.0f} MiB "
                f"(goal < {GOAL_RSS_GIB:.0f} GiB: "
                f"{'met' if rss_kib < GOAL_RSS_GIB * 1024 * 1024 else 'NOT met'})"
            )
            stored = sum(f.stat().st_size for f in (tmp / "big" / "parts").iterdir())
            print(f"  stored: {stored / 2**20:.1f} MiB of parquet")


if __name__ == "__main__":
    main()
