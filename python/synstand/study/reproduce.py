# Over 400 lines: the study pipeline, one function per step (claims/report/metrics split off).
"""`synstand reproduce`: the paper's study in one step, with its claims checked (issue 6).

Pipeline (`run`):

1. **Trials**: the reference subject (`data.subject.generate`, synthetic C3D) or the user's C3D trials.
2. **Extraction** (`data.extract.from_trials`): EMG, kinematics, inverse dynamics, eq. (15), NMF for
   N = 1 … 8, the paper's choice of N, trapezoids → `synergies.toml`.
3. **Simulations** with two synergy sets, each at the Fig. 8 onset shifts of synergy 3,
   δ3 ∈ {−100, −50, 0, +50, +100} ms (δ3 = 0 is the nominal run):
   - `extracted`: the default model driven by the set just extracted (the paper's chain);
   - `nominal`: the default model with its own nominal synergies (models/).
4. **Outputs** in the output folder: figures (`viz/figures.py`), `results.json` (every number the
   report states), `claims.json`, per-run trajectories (`runs/*.npz`), the extraction's data
   (`extraction.npz`), the trials on the aligned grid (`trials_aligned.npz`), Rerun recordings
   (`paper_fig8.rrd`, `paper_fig8_extracted.rrd`, `viz/record.py`) and
   `report.md`.

Every row of the claim table (`study/claims.py`) is computed from `results.json`, which is computed from
this run: nothing in the table is written in. The pass criteria for the qualitative claims
(e.g. "joint angles follow the measured ones") are ours and stated in the table.

The reference subject is synthetic: its trials are built from the default model's synergies, so
the extraction shows that the pipeline recovers what was put in — not the paper's physiology.
"""

from __future__ import annotations

import json
import math
import shutil
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from synstand import _core, sweep
from synstand._core import JOINT_NAMES, MUSCLE_NAMES
from synstand._util import toml
from synstand._util.provenance import versions
from synstand.data import c3d, extract, subject
from synstand.data import emg as emg_mod
from synstand.data import kinematics as kin
from synstand.data.synergy_file import PROVENANCE_DISTRIBUTIONS, read_synergy_toml, write_synergy_toml
from synstand.extras import require
from synstand.model import Model
from synstand.simulate import Result, Trajectory, simulate
from synstand.study import boundaries, ensemble, motor_noise
from synstand.study.claims import claims
from synstand.study.metrics import (
    D3_S,
    DIAGNOSTIC_SET,
    DURATION_S,
    SET_TITLES,
    SETS,
    angle_rms_deg,
    body_weight_n,
    dominant_muscles,
    force_rms_n,
    rise_time_s,
    run_name,
    synergy_onsets_s,
    synergy_weights,
    trunk_inclination_deg,
)
from synstand.study.report import write_report
from synstand.sweep.maps import PAPER_AXIS
from synstand.viz import figures
from synstand.viz import record as rec_mod

Progress = Callable[[str, int, int], Any]


@dataclass
class SetRuns:
    """The runs of one synergy set at the Fig. 8 onset shifts of synergy 3."""

    key: str  # "extracted" | "nominal"
    model: Model
    shifted: int | None  # synergy number shifted in the Fig. 8 sweep (None: the set has fewer than 3)
    runs: dict[float, Result] = field(default_factory=dict)  # δ3 → result

    @property
    def nominal(self) -> Result:
        """The run at δ3 = 0."""
        return self.runs[0.0]


@dataclass
class Reproduction:
    """Everything one `reproduce.run` produced (the files in `out`, their data)."""

    out: Path
    summary: dict[str, Any]  # = results.json
    claims: list[dict[str, Any]]  # = claims.json
    sets: dict[str, SetRuns]
    extraction: extract.TrialsExtraction
    figures: dict[str, Path]
    recordings: dict[str, Path]
    report: Path


# Pipeline ---------------------------------------------------------------------------------------------


def _trial_paths(trials_dir: Path) -> list[Path]:
    paths = sorted(trials_dir.glob("trial_*.c3d")) or sorted(trials_dir.glob("*.c3d"))
    if not paths:
        raise ValueError(f"{trials_dir}: no C3D trials (trial_*.c3d or *.c3d) in this folder")
    return paths


def _aligned_trials(ex: Any) -> dict[str, np.ndarray]:
    """The trials on the extraction's aligned grid, in simulation time: joint angles and the force
    plates (25 Hz zero-lag low-pass, as the paper filters reaction forces), mean and sd over trials."""
    p = ex.prepared
    mp_path = Path(ex.paths[0]).parent / "mapping.toml"
    mapping = c3d.load_mapping(mp_path if mp_path.is_file() else None)
    seat: list[np.ndarray] = []
    feet: list[np.ndarray] = []
    for k, path in enumerate(ex.paths):
        tr = c3d.read_trial(path, mapping)
        t_abs = p.seat_off_s[k] + p.t_rel
        for name, acc in (("seat", seat), ("feet", feet)):
            if name in tr.plates:
                f = kin.lowpass_markers(tr.plates[name], tr.analog_rate_hz, 25.0)
                acc.append(emg_mod.resample(f.T, tr.analog_time_s, t_abs).T)
    out = {
        "t_sim": p.t_rel + ex.t_seat_off_model_s,
        "t_rel": p.t_rel,
        "q_mean": p.q.mean(axis=0),
        "q_sd": p.q.std(axis=0),
    }
    for name, acc in (("seat", seat), ("feet", feet)):
        if len(acc) == len(ex.paths):
            a = np.stack(acc)
            out[f"{name}_mean"], out[f"{name}_sd"] = a.mean(axis=0), a.std(axis=0)
    return out


def _run_metrics(model: Model, res: Result, trials: Mapping[str, np.ndarray]) -> dict[str, Any]:
    tr = cast(Trajectory, res.trajectory)
    eta = model.get("outcome.height_threshold_m")
    o = res.outcome
    d: dict[str, Any] = {
        "label": o.label,
        "strategy": o.strategy,
        "stays_up": bool(o.stays_up),
        "fall_direction": o.fall_direction,
        "metrics": {k: (None if not math.isfinite(v) else float(v)) for k, v in o.metrics.items()},
        "angle_rms_deg": dict(zip(JOINT_NAMES, angle_rms_deg(tr.q, tr.reference_q))),
        "rise_time_s": rise_time_s(tr.t, tr.com[:, 1], eta),
        "trunk_inclination_deg": trunk_inclination_deg(tr.t, tr.q),
    }
    for plate, key in (("seat", "force_chair"), ("feet", "force_floor")):
        if f"{plate}_mean" in trials:
            fx, fy = force_rms_n(tr.t, getattr(tr, key), trials["t_sim"], trials[f"{plate}_mean"])
            d[f"{key}_rms_n"] = {"forward": fx, "up": fy}
    return d


def _save_run(path: Path, res: Result) -> None:
    tr = res.trajectory
    np.savez_compressed(
        path,
        **{
            k: getattr(tr, k)
            for k in (
                "t",
                "q",
                "reference_q",
                "com",
                "torque_muscle",
                "torque_postural",
                "torque_impedance",
                "force_chair",
                "force_floor",
                "synergy_activation",
            )
        },
    )


def _jsonable(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def run(
    out: str | Path,
    trials_dir: str | Path | None = None,
    quick: bool = False,
    seed: int = 0,
    n_trials: int | None = None,
    restarts: int | None = None,
    record: bool = True,
    model_path: str | Path | None = None,
    progress: Progress | None = None,
    with_ensemble: bool | None = None,
    motor_noise_draws: int | None = None,
) -> Reproduction:
    """The whole study into `out` (see the module doc). `quick`: 5 trials, 2 NMF restarts, N ≤ 6,
    recordings at 10 ms (for tests); else 17 trials, 10 restarts, N = 1 … 8, every 1 ms frame.
    `with_ensemble` (default: not `quick`): Fig. 8 and its boundaries over issue 8's ensemble with
    the nominal set (`study/ensemble.py`, ≈ 1–2 min on 2 cores). `motor_noise_draws` (default:
    0 when `quick`, else `motor_noise.DEFAULT_DRAWS`): runs per mode of both sets under the
    subject's own trial variability (`study/motor_noise.py`, ≈ 20 s per set on 2 cores)."""
    t_start = time.perf_counter()
    # Its optional dependencies first, before minutes of work (pyproject.toml's extras).
    require("ezc3d", "c3d", "synstand reproduce (C3D trials)")
    require("matplotlib", "plots", "synstand reproduce (figures)")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "runs").mkdir(exist_ok=True)
    step = progress or (lambda *a: None)
    n_trials = n_trials or (5 if quick else 17)
    restarts = restarts or (2 if quick else 10)
    n_max = 6 if quick else 8
    base = Model.default() if model_path is None else Model.from_toml(model_path)

    # 1. Trials.
    if trials_dir is None:
        tdir = out / "trials"
        step("generating the reference subject's trials", 0, n_trials)
        # The default model's nominal set is extracted from this subject: its ground truth is the
        # provisional set.
        truth = subject.provisional_model(base) if model_path is None else base
        gen = subject.generate(
            tdir,
            n_trials=n_trials,
            seed=seed,
            model=truth,
            progress=lambda d, t: step("generating the reference subject's trials", d, t),
        )
        paths = [Path(p) for p in gen["trials"]]
        source = f"reference subject generated here ({n_trials} trials, seed {seed}) in {tdir}"
    else:
        paths = _trial_paths(Path(trials_dir))
        source = f"{len(paths)} C3D trials from {trials_dir}"

    # 2. Extraction.
    labels = {
        "read": "reading C3D",
        "kinematics": "kinematics, EMG, inverse dynamics, eq. (15)",
        "nmf": f"NMF N = 1 … {n_max}",
    }
    ex = extract.from_trials(
        paths,
        model=base,
        n_range=range(1, n_max + 1),
        restarts=restarts,
        seed=seed,
        progress=lambda s, d, t: step(labels[s], d, t),
    )
    trials_opt = "" if trials_dir is None else f" --trials {trials_dir}"
    syn_path = extract.write_extraction(
        out / "synergies.toml",
        ex,
        extra_provenance={
            "command": f"synstand reproduce{trials_opt} --out {out}{' --quick' if quick else ''}"
        },
    )
    syn_sampled = extract.write_extraction(out / "synergies_sampled.toml", ex, kind="sampled")
    a = ex.analysis
    np.savez_compressed(
        out / "extraction.npz",
        activations=ex.prepared.activations,
        t_rel=a.t,
        W=ex.W12,
        C_mean=a.mean_pattern(),
        C_sd=a.C.std(axis=0),
        restarts=restarts,
        seed=seed,
        n_range=np.array(a.settings["n_range"]),
        muscle_scale=a.settings["muscle_scale"],
        **cast(dict[str, Any], {f"r2_n{k}": v for k, v in a.r2.items()}),
    )
    trials = _aligned_trials(ex)
    np.savez_compressed(out / "trials_aligned.npz", **cast(dict[str, Any], trials))

    # 3. Simulations: both synergy sets × the five onset shifts of synergy 3.
    models = {
        "extracted": base.with_synergies(syn_path),
        "nominal": base,
        DIAGNOSTIC_SET: base.with_synergies(syn_sampled),
    }
    sets: dict[str, SetRuns] = {}
    per_set: dict[str, Any] = {}
    total = len(models) * len(D3_S)
    done = 0
    for key in models:
        m = models[key]
        sr = SetRuns(key, m, 3 if m.n_synergies >= 3 else None)
        shifts = D3_S if sr.shifted else (0.0,)
        runs_info = {}
        for d3 in shifts:
            res = simulate(m, onset_shifts_s={3: d3} if sr.shifted else None, duration_s=DURATION_S)
            sr.runs[d3] = res
            _save_run(out / "runs" / f"{key}_{run_name(d3)}.npz", res)
            runs_info[run_name(d3)] = dict(_run_metrics(m, res, trials), d3_s=d3)
            done += 1
            step("simulating (3 synergy sets × δ3)", done, total)
        sets[key] = sr
        w = synergy_weights(m)
        per_set[key] = {
            "title": SET_TITLES[key],
            "n_synergies": m.n_synergies,
            "shifted_synergy": sr.shifted,
            "onsets_s": synergy_onsets_s(m),
            "weights": {f"S{j + 1}": dict(zip(MUSCLE_NAMES, w[:, j].tolist())) for j in range(w.shape[1])},
            "dominant": {f"S{j + 1}": dominant_muscles(w[:, j]) for j in range(w.shape[1])},
            "runs": runs_info,
        }

    # Diagnostic: which trapezoid fit matters — the extracted set with one synergy's trapezoid
    # replaced by its sampled pattern.
    swaps = _swap_diagnostic(out / "diagnostic", base, ex)
    step("simulating (3 synergy sets × δ3)", total, total)
    # Cross-check: the same Fig. 8 points of the nominal set through the sweep engine (parquet,
    # `synstand map`-ready).
    sweep_check = _sweep_check(out, base, model_path, sets["nominal"], step)
    # Fig. 8 as a prediction: the δ3 boundaries of both sets and, for the nominal set, over the
    # ensemble (issue 8).
    ens = (
        ensemble.run(base, progress=step)
        if (not quick if with_ensemble is None else with_ensemble) and sets["nominal"].shifted == 3
        else []
    )
    bounds = {}
    for key in ("nominal", "extracted"):
        if sets[key].shifted == 3:
            step("δ3 boundaries (bisection to 0.5 ms)", 0, 1)
            # The ensemble's first member is the nominal set's model itself: not evaluated twice.
            found = ens[0] if key == "nominal" and ens else ensemble.evaluate(models[key], synergies=key)
            bounds[key] = {**found.row(), "member": f"{key} set", "synergies": key}
    step("δ3 boundaries (bisection to 0.5 ms)", 1, 1)
    n_noise = (0 if quick else motor_noise.DEFAULT_DRAWS) if motor_noise_draws is None else motor_noise_draws
    noise: dict[str, list[dict[str, Any]]] = {}
    if n_noise > 0:
        for key in ("nominal", "extracted"):
            step("motor noise (the subject's trial variability)", len(noise), 2)
            noise[key] = [r.row() for r in motor_noise.run(models[key], n_noise)]
        step("motor noise (the subject's trial variability)", 2, 2)
    ens_rows = [r.row() for r in ens]
    ens_spread = ensemble.spread(ens) if ens else {}
    if ens:
        (out / "ensemble.md").write_text(ensemble.markdown(ens))

    # 4. Summary (results.json), figures, recordings, claims, report.
    ch = a.choice
    summary: dict[str, Any] = {
        "synthetic": bool(ex.synthetic),
        "trials_source": source,
        "trials": [Path(p).name for p in paths],
        "quick": quick,
        "seed": seed,
        "model": base.name,
        "engine_version": _core.ENGINE_VERSION,
        "support_x_m": [base.get("outcome.support_x_min_m"), base.get("outcome.support_x_max_m")],
        "height_threshold_m": base.get("outcome.height_threshold_m"),
        "strategy_threshold_x_m": base.get("outcome.strategy_threshold_x_m"),
        "postural_delay_s": base.get("postural.delay_s"),
        "impedance_form": dict(base.choices()).get("impedance.form"),
        "body_weight_n": body_weight_n(base),
        "duration_s": DURATION_S,
        "d3_s": list(D3_S),
        "extraction": {
            "restarts": restarts,
            "n_range": list(a.settings["n_range"]),
            "window_s": list(ex.window_s),
            "source": ex.source,
            "r2_mean": {str(k): float(v.mean()) for k, v in a.r2.items()},
            "r2_min": {str(k): float(v.min()) for k, v in a.r2.items()},
            "r2_max": {str(k): float(v.max()) for k, v in a.r2.items()},
            "n_chosen": int(a.n),
            "n_vaf90": int(a.n_vaf90),
            "rule_met": bool(ch.met),
            "rule": ch.rule,
            "anova_f": ch.anova_f,
            "anova_p": ch.anova_p,
            "step_p_holm": {str(k): v for k, v in ch.step_p_holm.items()},
            "pooled_r2": float(a.pooled_r2),
            "t_seat_off_model_s": float(ex.t_seat_off_model_s),
            "trapezoids_rel_seat_off": a.trapezoids,
            "trapezoid_floor": a.settings.get("trapezoid_floor", "none"),
            "infeasible_frames": int(ex.prepared.solution.n_infeasible),
            "frames": int(len(ex.prepared.solution.feasible)),
            "plate_residual_rms_n": {
                k: v.mean(axis=0).tolist() for k, v in ex.prepared.plate_residual_rms_n.items()
            },
        },
        "sets": per_set,
        "swap_diagnostic": swaps,
        "sweep_check": sweep_check,
        "boundaries": bounds,
        "ensemble": {"members": ens_rows, "spread": ens_spread},
        "motor_noise": noise,
        "model_path": None if model_path is None else str(model_path),
    }
    truth_file = Path(paths[0]).parent / "ground_truth_synergies.toml"
    if ex.synthetic and truth_file.is_file():
        gt = read_synergy_toml(truth_file)["W"]
        idx, cos = extract.match(gt, ex.W12)
        summary["extraction"]["recovery"] = {
            "true_n": int(gt.shape[1]),
            "matched": [int(i) + 1 if i >= 0 else None for i in idx],
            "cosine": [float(c) for c in cos],
        }
    summary = _jsonable(summary)
    step("figures", 0, 1)
    figs = figures.all_figures(out, summary, ex, {k: sets[k] for k in SETS}, trials)
    band_rows = list(bounds.values()) + ens_rows[1:]  # the ensemble's first member is the nominal
    if band_rows:
        figs["ensemble"] = figures.ensemble_bands(
            out / "ensemble_bands.png",
            band_rows,
            [p * 1000 for p in boundaries.PAPER_POINTS_S],
            title="Fig. 8 along δ3: both sets, then the ensemble with the nominal set "
            "(✓/✗: the paper's pattern)",
        )
    step("figures", 1, 1)
    recs: dict[str, Path] = {}
    if record:
        stride = 10 if quick else 1
        for key, fname in (("nominal", "paper_fig8.rrd"), ("extracted", "paper_fig8_extracted.rrd")):
            sr = sets[key]
            runs = [(run_name(d3), sr.model, r) for d3, r in sr.runs.items()]
            step(f"recording {fname}", 0, 1)
            recs[key] = rec_mod.write_runs(
                out / fname, runs, stride=stride, title=f"synstand reproduce: Fig. 8, {SET_TITLES[key]}"
            )
            step(f"recording {fname}", 1, 1)
    summary["recordings"] = {k: p.name for k, p in recs.items()}
    summary["wall_time_s"] = time.perf_counter() - t_start
    summary["versions"] = _jsonable(versions(*PROVENANCE_DISTRIBUTIONS, with_platform=True))
    rows = claims(summary)
    (out / "results.json").write_text(json.dumps(summary, indent=1, allow_nan=False) + "\n")
    (out / "claims.json").write_text(json.dumps(rows, indent=1, allow_nan=False) + "\n")
    rep = write_report(out / "report.md", summary, rows, figs)
    return Reproduction(out, summary, rows, sets, ex, figs, recs, rep)


def _swap_diagnostic(folder: Path, base: Model, ex: Any) -> dict[str, dict[str, str]]:
    """Labels per δ3 of the extracted set with synergy j's trapezoid replaced by its sampled pattern."""
    folder.mkdir(exist_ok=True)
    trap, samp = ex.patterns_sim("trapezoid"), ex.patterns_sim("sampled")
    out: dict[str, dict[str, str]] = {}
    if ex.analysis.n < 3:
        return out
    for j in range(ex.analysis.n):
        pats = [samp[k] if k == j else trap[k] for k in range(ex.analysis.n)]
        path = write_synergy_toml(
            folder / f"extracted_S{j + 1}_sampled.toml",
            ex.W12,
            pats,
            {
                "note": f"diagnostic: the extracted set with S{j + 1}'s trapezoid replaced by "
                "its sampled mean pattern"
            },
        )
        m = base.with_synergies(path)
        out[f"S{j + 1}"] = {
            run_name(d): simulate(m, onset_shifts_s={3: d}, duration_s=DURATION_S, record=False).outcome.label
            for d in D3_S
        }
    return out


def _sweep_check(
    out: Path, base: Model, model_path: str | Path | None, nominal: SetRuns, step: Progress
) -> dict[str, Any]:
    """The nominal set's Fig. 8 points through `synstand.sweep`, compared with the direct runs."""
    if nominal.shifted is None:
        return {"ran": False, "error": "the nominal set has no synergy 3"}
    spec = out / "fig8_sweep.toml"
    lines = [
        "# Written by synstand reproduce: the paper's Fig. 8 points of the nominal set",
        "[sweep]",
        'name = "reproduce_fig8"',
        f"duration_s = {toml.literal(DURATION_S)}",
    ]
    if model_path is not None:
        lines.append(f"model = {toml.literal(str(Path(model_path).resolve()))}")
    lines += ["", "[axes]", f"{toml.key(PAPER_AXIS)} = {toml.literal(list(D3_S))}", ""]
    spec.write_text("\n".join(lines))
    sdir = out / "sweep_fig8"
    if sdir.exists():
        shutil.rmtree(sdir)  # our own output of an earlier run: re-run from scratch
    try:
        step("Fig. 8 points through the sweep engine", 0, 1)
        sweep.run(spec, sdir, threads=1)
        df = sweep.load(sdir).sort("synergy.3.onset_shift_s")
        step("Fig. 8 points through the sweep engine", 1, 1)
    except Exception as e:  # report, do not fail the study
        return {"ran": False, "error": f"{type(e).__name__}: {e}"}
    rows = df.to_dicts()
    diffs = []
    for r in rows:
        d = float(r["synergy.3.onset_shift_s"])
        o = nominal.runs[min(nominal.runs, key=lambda x: abs(x - d))].outcome
        for k, a, b in (
            ("label", r["label"], o.label),
            ("strategy", r["strategy"], o.strategy),
            ("seat_off_time_s", r["seat_off_time_s"], o.metrics["seat_off_time_s"]),
            ("max_com_height_m", r["max_com_height_m"], o.metrics["max_com_height_m"]),
        ):
            if not (
                a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))
            ):
                diffs.append(f"{run_name(d)} {k}: sweep {a!r}, simulate {b!r}")
    return {
        "ran": True,
        "points": len(rows),
        "dir": sdir.name,
        "spec": spec.name,
        "agrees": not diffs,
        "differences": diffs,
    }
