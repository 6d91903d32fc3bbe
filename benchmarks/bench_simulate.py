"""Benchmark: `synstand.simulate` against MuJoCo stepping the same skeleton, in one run.

    python benchmarks/bench_simulate.py                  # table + ratio
    python benchmarks/bench_simulate.py --json out.json  # also write the numbers

What is timed (median wall and CPU time per run, ms, the cases interleaved round-robin;
never asserted: this is not a test):
- synstand: `synstand.simulate(model, duration_s=3.0, record=...)` on the default model (the
  whole closed loop: 12 muscles, synergies, delayed PID, impedance, chair, outcome), with and
  without recording the trajectory; the same without the foot stage (`foot.cop_limit = false`,
  the same synergies: its cost where both runs do the same work); and the same call on the
  passive chain alone (muscles, control, impedance, resistance, chair and foot stage off) for a
  like-for-like skeleton comparison.
- MuJoCo (PyPI `mujoco`), the MJCF files of benchmarks/mjcf/ (written from the default model by
  `python -m benchmarks.mjcf`, which documents them; tests/tools/test_benchmark_mjcf.py keeps them
  up to date): `skeleton.xml`, the same 4-segment skeleton (hinges, feet fixed at the ankle,
  gravity, no contact); `muscles.xml`, + the 12 muscles as `<muscle>` actuators on fixed tendons
  (the model's non-zero moment arms and F_max), controls held at 0.2; `muscles_contact.xml`,
  + joint damping, limited ranges and the chair as a contact. Integrator RK4, timestep 1 ms,
  from the seated posture, stepped by `mujoco.mj_step(m, d, nstep=3000)` (the loop in C), no
  recording.
As a check that it is the same skeleton, synstand's passive chain and `skeleton.xml` are
released from the seated posture and their joint angles compared. Every ratio printed comes
from this one interleaved run, with the CPU model and the load beside it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import synstand
from synstand import _core

DURATION_S = 3.0
DT_S = 1e-3
JOINTS = ("ankle", "knee", "hip", "trunk")
MJCF_DIR = Path(__file__).resolve().parent / "mjcf"
# Case name → MJCF file of benchmarks/mjcf/.
MUJOCO_CASES = {
    "MuJoCo mj_step(nstep=3000), bare skeleton": "skeleton.xml",
    "MuJoCo, skeleton + 12 <muscle> on fixed tendons": "muscles.xml",
    "MuJoCo, + joint damping, limited ranges, chair contact": "muscles_contact.xml",
}
MUJOCO_CTRL = 0.2  # the muscles' control (activation input) in the MuJoCo cases


def passive(model: synstand.Model) -> synstand.Model:
    """No muscle force, control, impedance, resistance or chair: the rigid chain only."""
    return model.passive_chain()


def interleaved_ms(cases, repeats: int, warmup: int = 3) -> list[dict]:
    """Median wall and CPU time (ms) per case. The cases run round-robin, one call each per
    round in a rotating order, so that a change of machine load hits them all alike. Both
    engines run single-threaded in the calling thread, so the thread's CPU time is what a run
    costs even when other processes share the machine (the wall time then includes waiting)."""
    for _, fn in cases:
        for _ in range(warmup):
            fn()
    wall = [[] for _ in cases]
    cpu = [[] for _ in cases]
    for r in range(repeats):
        for j in range(len(cases)):
            k = (j + r) % len(cases)
            fn = cases[k][1]
            c0 = time.thread_time()
            t0 = time.perf_counter()
            fn()
            wall[k].append((time.perf_counter() - t0) * 1e3)
            cpu[k].append((time.thread_time() - c0) * 1e3)
    out = []
    for (name, _), w, c in zip(cases, wall, cpu):
        q1, q3 = np.percentile(w, [25, 75])
        out.append(
            {
                "case": name,
                "median_ms": statistics.median(w),
                "q1_ms": float(q1),
                "q3_ms": float(q3),
                "cpu_median_ms": statistics.median(c),
                "min_ms": min(w),
            }
        )
    return out


def check_same_skeleton(model: synstand.Model, mj, m, d) -> float:
    """Max |Δθ| (rad) over the first 0.5 s of the passive release from the seated posture."""
    p = passive(model)
    tr = synstand.simulate(p, duration_s=0.5).trajectory
    mj.mj_resetData(m, d)
    d.qpos[:] = tr.q[0]
    d.qvel[:] = tr.qd[0]
    qs = [d.qpos.copy()]
    for _ in range(len(tr.t) - 1):
        mj.mj_step(m, d)
        qs.append(d.qpos.copy())
    return float(np.abs(np.array(qs) - tr.q).max())


def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo; the platform's processor string elsewhere)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=100, help="timed runs per case (median reported)")
    ap.add_argument("--json", metavar="PATH", help="also write the results as JSON")
    args = ap.parse_args()

    import mujoco

    model = synstand.Model.default()
    p_model = passive(model)
    own = synstand.Model.variant("own_posture")
    linear = synstand.Model.variant("linear_stance")
    no_foot = model.replace({"foot.cop_limit": False})  # the foot stage off, the same synergies
    q0 = np.array([model.get(f"initial.q_rad.{j}") for j in JOINTS])
    n_steps = int(round(DURATION_S / DT_S))

    def mujoco_case(file: str):
        m = mujoco.MjModel.from_xml_path(str(MJCF_DIR / file))
        d = mujoco.MjData(m)
        if m.opt.timestep != DT_S:
            raise SystemExit(f"{file}: timestep {m.opt.timestep} s, expected {DT_S} s")

        def run():
            mujoco.mj_resetData(m, d)
            d.qpos[:] = q0
            d.ctrl[:] = MUJOCO_CTRL
            mujoco.mj_step(m, d, nstep=n_steps)

        return m, d, run

    # The files are written from the default model: say so if this model no longer gives them.
    sys.path.insert(0, str(MJCF_DIR.parents[1]))
    from benchmarks.mjcf import files

    stale = [name for name, text in files(model).items() if (MJCF_DIR / name).read_text() != text]
    peers = {name: mujoco_case(file) for name, file in MUJOCO_CASES.items()}
    m, d, _ = peers["MuJoCo mj_step(nstep=3000), bare skeleton"]
    max_dq = check_same_skeleton(model, mujoco, m, d)

    outcome = synstand.simulate(model, duration_s=DURATION_S, record=False).outcome
    no_foot_outcome = synstand.simulate(no_foot, duration_s=DURATION_S, record=False).outcome
    cases = [
        (
            "synstand simulate, default model, record=True",
            lambda: synstand.simulate(model, duration_s=DURATION_S, record=True),
        ),
        (
            "synstand simulate, default model, record=False",
            lambda: synstand.simulate(model, duration_s=DURATION_S, record=False),
        ),
        (
            "synstand simulate, own_posture variant (default before issue 7), record=False",
            lambda: synstand.simulate(own, duration_s=DURATION_S, record=False),
        ),
        (
            "synstand simulate, linear_stance variant (the engine-0.4 default), record=False",
            lambda: synstand.simulate(linear, duration_s=DURATION_S, record=False),
        ),
        (
            "synstand simulate, default model with foot.cop_limit = false, record=False",
            lambda: synstand.simulate(no_foot, duration_s=DURATION_S, record=False),
        ),
        (
            "synstand simulate, passive skeleton, record=False",
            lambda: synstand.simulate(p_model, duration_s=DURATION_S, record=False),
        ),
    ] + [(name, run) for name, (_, _, run) in peers.items()]
    results = interleaved_ms(cases, args.repeats)

    n_peers = len(peers)
    bare = results[-n_peers]
    mj_ms, mj_cpu = bare["median_ms"], bare["cpu_median_ms"]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"3 s simulation at 1 ms (3000 RK4 steps), {args.repeats} runs each, median wall and CPU time")
    print(
        f"synstand {synstand.__version__} (engine {synstand.ENGINE_VERSION}, {_core.ENGINE_ISA} build), "
        f"mujoco {mujoco.__version__}, python {platform.python_version()}, {platform.machine()}, "
        f"{os.cpu_count()} CPUs"
    )
    print(f"CPU: {cpu_model()}")
    print(f"default model outcome: {outcome.label} / {outcome.strategy}")
    engaged = "stance_engaged_time_s"
    print(
        f"stance engaged at {outcome.metrics[engaged]:.3f} s; with foot.cop_limit = false: "
        f"{no_foot_outcome.label} / {no_foot_outcome.strategy}, engaged at "
        f"{no_foot_outcome.metrics[engaged]:.3f} s (its path differs, so its ratio is the stage's "
        "cost only where the two runs do the same work)"
    )
    print(
        f"MJCF files of {MJCF_DIR}: "
        + (
            f"OUT OF DATE with the default model: {', '.join(stale)}"
            if stale
            else "up to date with the default model"
        )
    )
    print(f"same-skeleton check: max |Δθ| synstand vs MuJoCo over a 0.5 s passive release = {max_dq:.2e} rad")
    print(
        f"1-min load average during the run: {load:.2f} on {os.cpu_count()} CPUs (wall times "
        "include waiting if it exceeds 1)"
    )
    print()
    w = max(len(r["case"]) for r in results)
    print(
        f"{'case':<{w}}  {'wall ms':>8}  {'wall IQR ms':>15}  {'min ms':>7}  {'CPU ms':>7}  "
        f"{'x real time':>11}  {'bare MuJoCo ÷ this':>18}"
    )
    for r in results:
        rt = DURATION_S * 1e3 / r["median_ms"]
        ratio = mj_ms / r["median_ms"]
        r["x_real_time"] = rt
        r["speed_ratio_vs_mujoco"] = ratio
        r["cpu_speed_ratio_vs_mujoco"] = mj_cpu / r["cpu_median_ms"]
        print(
            f"{r['case']:<{w}}  {r['median_ms']:>8.3f}  {r['q1_ms']:>7.3f}–{r['q3_ms']:<7.3f}  "
            f"{r['min_ms']:>7.3f}  {r['cpu_median_ms']:>7.3f}  {rt:>11.0f}  {ratio:>17.2f}x"
        )
    full, full_cpu = results[1]["median_ms"], results[1]["cpu_median_ms"]
    print()
    print("each MuJoCo peer ÷ synstand's default model (record=False), same run:")
    goals = {0: " (goal ≥ 10x)", 1: " (goal ≥ 20x)"}
    peer_ratios = {}
    for j, r in enumerate(results[-n_peers:]):
        wall, cpu = r["median_ms"] / full, r["cpu_median_ms"] / full_cpu
        peer_ratios[r["case"]] = {"wall": wall, "cpu": cpu}
        print(f"  {r['case']:<{w}}  {wall:6.2f}x wall, {cpu:6.2f}x CPU{goals.get(j, '')}")
    print(f"synstand full 3 s run: {full:.2f} ms wall, {full_cpu:.2f} ms CPU (goal ≤ 3 ms)")
    own_ms, linear_ms, no_foot_ms = (results[k]["median_ms"] for k in (2, 3, 4))
    print(
        f"stages, same run: default ÷ own_posture {full / own_ms:.2f}x (issue 7: ≤ 2x); "
        f"default ÷ linear_stance {full / linear_ms:.2f}x (the stance stage's nonlinear internal model); "
        f"default ÷ foot.cop_limit off {full / no_foot_ms:.2f}x (the foot stage)"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {
                    "duration_s": DURATION_S,
                    "dt_s": DT_S,
                    "repeats": args.repeats,
                    "mujoco_version": mujoco.__version__,
                    "synstand_engine_version": synstand.ENGINE_VERSION,
                    "synstand_engine_isa": _core.ENGINE_ISA,
                    "cpu_count": os.cpu_count(),
                    "same_skeleton_max_dq_rad": max_dq,
                    "results": results,
                    "load_average_1min": load,
                    "cpu_model": cpu_model(),
                    "mjcf_out_of_date": stale,
                    "ratio_mujoco_over_synstand_full": mj_ms / full,
                    "cpu_ratio_mujoco_over_synstand_full": mj_cpu / full_cpu,
                    "peer_ratios_over_synstand_full": peer_ratios,
                },
                f,
                indent=2,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
