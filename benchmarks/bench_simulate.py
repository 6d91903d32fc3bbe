"""Benchmark: `synstand.simulate` against MuJoCo stepping the same skeleton, in one run.

    python benchmarks/bench_simulate.py                  # table + ratio
    python benchmarks/bench_simulate.py --json out.json  # also write the numbers

What is timed (median wall and CPU time per run, ms, the cases interleaved round-robin;
never asserted: this is not a test):
- synstand: `synstand.simulate(model, duration_s=3.0, record=...)` on the default model (the
  whole closed loop: 12 muscles, synergies, delayed PID, impedance, chair, outcome), with and
  without recording the trajectory; and the same call on the passive chain alone (muscles,
  control, impedance, resistance and chair off) for a like-for-like skeleton comparison.
- MuJoCo (PyPI `mujoco`): the same 4-segment skeleton (lengths, masses, CoM positions and
  inertias of `synstand.Model.default().segments`), hinge joints, feet fixed at the ankle,
  gravity, no muscles, no contact, integrator RK4, timestep 1 ms, stepped by
  `mujoco.mj_step(m, d, nstep=3000)` (the loop in C), no recording.
The MJCF is built here from the model (no files fetched). As a check that it is the same
skeleton, both are released from the seated posture and their joint angles compared.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

import synstand

DURATION_S = 3.0
DT_S = 1e-3
JOINTS = ("ankle", "knee", "hip", "trunk")


def passive(model: synstand.Model) -> synstand.Model:
    """No muscle force, control, impedance, resistance or chair: the rigid chain only."""
    return model.passive_chain()


def mjcf(model: synstand.Model) -> str:
    """The skeleton as MJCF: x forward, z up (synstand's y), hinges about y.

    A positive rotation about +y tilts a z-up segment toward +x, i.e. forward, as synstand's
    absolute angles φ. Relative angles (docs/model.md): φ_thigh = θ1 − θ2, so the knee hinge turns
    about −y; ankle, hip and trunk about +y.
    """
    axes = {"ankle": "0 1 0", "knee": "0 -1 0", "hip": "0 1 0", "trunk": "0 1 0"}
    segs = model.segments
    x0 = model.get("body.ankle_x_m")
    body = ""
    close = ""
    pos = f"{x0} 0 {model.ankle_height_m}"
    for joint, s in zip(JOINTS, segs):
        i = s.inertia_kgm2
        body += (
            f'<body name="{s.name}" pos="{pos}">'
            f'<joint name="{joint}" type="hinge" axis="{axes[joint]}" pos="0 0 0"/>'
            f'<inertial pos="0 0 {s.com_from_distal_m}" mass="{s.mass_kg}" diaginertia="{i} {i} {i}"/>'
        )
        close += "</body>"
        pos = f"0 0 {s.length_m}"
    return f"""<mujoco model="synstand_skeleton">
  <option timestep="{DT_S}" integrator="RK4" gravity="0 0 {-model.gravity_mps2}">
    <flag contact="disable"/>
  </option>
  <worldbody>{body}{close}</worldbody>
</mujoco>"""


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
    m = mujoco.MjModel.from_xml_string(mjcf(model))
    d = mujoco.MjData(m)
    q0 = np.array([model.get(f"initial.q_rad.{j}") for j in JOINTS])
    n_steps = int(round(DURATION_S / DT_S))

    max_dq = check_same_skeleton(model, mujoco, m, d)

    def run_mujoco():
        mujoco.mj_resetData(m, d)
        d.qpos[:] = q0
        mujoco.mj_step(m, d, nstep=n_steps)

    outcome = synstand.simulate(model, duration_s=DURATION_S, record=False).outcome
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
            "synstand simulate, passive skeleton, record=False",
            lambda: synstand.simulate(p_model, duration_s=DURATION_S, record=False),
        ),
        ("MuJoCo mj_step(nstep=3000), skeleton, RK4 1 ms", run_mujoco),
    ]
    results = interleaved_ms(cases, args.repeats)

    mj_ms = results[-1]["median_ms"]
    mj_cpu = results[-1]["cpu_median_ms"]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"3 s simulation at 1 ms (3000 RK4 steps), {args.repeats} runs each, median wall and CPU time")
    print(
        f"synstand {synstand.__version__} (engine {synstand.ENGINE_VERSION}), mujoco {mujoco.__version__}, "
        f"python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} CPUs"
    )
    print(f"CPU: {cpu_model()}")
    print(f"default model outcome: {outcome.label} / {outcome.strategy}")
    print(f"same-skeleton check: max |Δθ| synstand vs MuJoCo over a 0.5 s passive release = {max_dq:.2e} rad")
    print(
        f"1-min load average during the run: {load:.2f} on {os.cpu_count()} CPUs (wall times "
        "include waiting if it exceeds 1)"
    )
    print()
    w = max(len(r["case"]) for r in results)
    print(
        f"{'case':<{w}}  {'wall ms':>8}  {'wall IQR ms':>15}  {'min ms':>7}  {'CPU ms':>7}  "
        f"{'x real time':>11}  {'vs MuJoCo':>9}"
    )
    for r in results:
        rt = DURATION_S * 1e3 / r["median_ms"]
        ratio = mj_ms / r["median_ms"]
        r["x_real_time"] = rt
        r["speed_ratio_vs_mujoco"] = ratio
        r["cpu_speed_ratio_vs_mujoco"] = mj_cpu / r["cpu_median_ms"]
        print(
            f"{r['case']:<{w}}  {r['median_ms']:>8.3f}  {r['q1_ms']:>7.3f}–{r['q3_ms']:<7.3f}  "
            f"{r['min_ms']:>7.3f}  {r['cpu_median_ms']:>7.3f}  {rt:>11.0f}  {ratio:>8.2f}x"
        )
    full, full_cpu = results[1]["median_ms"], results[1]["cpu_median_ms"]
    print()
    print(
        f"speed ratio, MuJoCo skeleton-only / synstand full model (no recording): {mj_ms / full:.2f}x wall, "
        f"{mj_cpu / full_cpu:.2f}x CPU (goal ≥ 10x)"
    )
    print(f"synstand full 3 s run: {full:.2f} ms wall, {full_cpu:.2f} ms CPU (goal ≤ 3 ms)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {
                    "duration_s": DURATION_S,
                    "dt_s": DT_S,
                    "repeats": args.repeats,
                    "mujoco_version": mujoco.__version__,
                    "synstand_engine_version": synstand.ENGINE_VERSION,
                    "cpu_count": os.cpu_count(),
                    "same_skeleton_max_dq_rad": max_dq,
                    "results": results,
                    "load_average_1min": load,
                    "ratio_mujoco_over_synstand_full": mj_ms / full,
                    "cpu_ratio_mujoco_over_synstand_full": mj_cpu / full_cpu,
                },
                f,
                indent=2,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
