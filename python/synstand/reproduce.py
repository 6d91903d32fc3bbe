"""`synstand reproduce`: the paper's study in one step, with its claims checked (issue 6).

Pipeline (`run`):

1. **Trials**: the reference subject (`subject.generate`, synthetic C3D) or the user's C3D trials.
2. **Extraction** (`synergy.from_trials`): EMG, kinematics, inverse dynamics, eq. (15), NMF for
   N = 1 … 8, the paper's choice of N, trapezoids → `synergies.toml`.
3. **Simulations** with two synergy sets, each at the Fig. 8 onset shifts of synergy 3,
   δ3 ∈ {−100, −50, 0, +50, +100} ms (δ3 = 0 is the nominal run):
   - `extracted`: the default model driven by the set just extracted (the paper's chain);
   - `nominal`: the default model with its own nominal synergies (models/).
4. **Outputs** in the output folder: figures (`figures.py`), `results.json` (every number the
   report states), `claims.json`, per-run trajectories (`runs/*.npz`), the extraction's data
   (`extraction.npz`), the trials on the aligned grid (`trials_aligned.npz`), Rerun recordings
   (`paper_fig8.rrd`, `paper_fig8_extracted.rrd`, when `synstand.record` is importable) and
   `report.md`.

Every row of the claim table (`claims`) is computed from `results.json`, which is computed from
this run: nothing in the table is written in. The pass criteria for the qualitative claims
(e.g. "joint angles follow the measured ones") are ours and stated in the table.

The reference subject is synthetic: its trials are built from the default model's synergies, so
the extraction shows that the pipeline recovers what was put in — not the paper's physiology.
"""

from __future__ import annotations

import json
import math
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from synstand import _core
from synstand._core import JOINT_NAMES, MUSCLE_NAMES
from synstand.model import Model
from synstand.simulate import Result, simulate

#: The paper's Fig. 8 onset shifts of synergy 3, s.
D3_S = (-0.10, -0.05, 0.0, 0.05, 0.10)
#: The paper's synergy roles (PAPER.md §9): the muscles that dominate each synergy.
PAPER_ROLES: dict[int, tuple[str, ...]] = {1: ("RA",), 2: ("TA",), 3: ("VAS", "ES"), 4: ("SOL",)}
#: A role muscle "dominates" a synergy when its weight is at least this share of the synergy's largest.
ROLE_WEIGHT_MIN = 0.5
#: Our pass criteria for the paper's qualitative claims (stated in the report).
ANGLE_RMS_MAX_DEG = 5.0
FORCE_RMS_MAX_BW = 0.10
FEEDBACK_SHARE_MAX = 0.5
#: The paper's window of "more trunk inclination" at δ3 = +50 ms (PAPER.md §9), s.
TRUNK_WINDOW_S = (1.0, 1.2)
DURATION_S = 3.0
SETS = ("extracted", "nominal")
#: A diagnostic set (not in the claim table): the extracted W with the sampled mean temporal patterns instead of trapezoids.
DIAGNOSTIC_SET = "extracted_sampled"
SET_TITLES = {"extracted": "extracted synergies (this run's extraction)", "nominal": "nominal synergies (the model's own)",
              DIAGNOSTIC_SET: "extracted W with the sampled mean temporal patterns C (no trapezoids; diagnostic)"}
SYNTHETIC_NOTE = ("The trials are synthetic (synstand's reference subject, generated from the model simulated here and its nominal "
                  "synergies): the extraction recovers what was put in, and the simulated-vs-measured comparisons are consistency "
                  "checks, not a validation. None of this confirms the paper's physiology.")

Progress = Callable[[str, int, int], Any]


def run_name(d3_s: float) -> str:
    """`d3_-100ms`, `d3_0ms`, `d3_+50ms`."""
    ms = int(round(d3_s * 1000))
    return f"d3_{ms:+d}ms" if ms else "d3_0ms"


@dataclass
class SetRuns:
    key: str  # "extracted" | "nominal"
    model: Model
    shifted: int | None  # synergy number shifted in the Fig. 8 sweep (None: the set has fewer than 3)
    runs: dict[float, Result] = field(default_factory=dict)  # δ3 → result

    @property
    def nominal(self) -> Result:
        return self.runs[0.0]


@dataclass
class Reproduction:
    out: Path
    summary: dict[str, Any]  # = results.json
    claims: list[dict[str, Any]]  # = claims.json
    sets: dict[str, SetRuns]
    extraction: Any  # synergy.TrialsExtraction
    figures: dict[str, Path]
    recordings: dict[str, Path]
    report: Path


# Small computations (also used by the tests on the saved outputs) ------------------------------------

def angle_rms_deg(q: np.ndarray, reference_q: np.ndarray) -> list[float]:
    """RMS of q − reference_q per joint over the whole run, degrees."""
    d = np.asarray(q, float) - np.asarray(reference_q, float)
    return [float(np.degrees(np.sqrt(np.mean(d[:, k] ** 2)))) for k in range(d.shape[1])]


def force_rms_n(t_sim: np.ndarray, force: np.ndarray, t_meas: np.ndarray, measured: np.ndarray) -> list[float]:
    """RMS (forward, up) of a simulated force (T, 2) against a measured one on its own grid, over their overlap, N."""
    t_sim, force = np.asarray(t_sim, float), np.asarray(force, float)
    t_meas, measured = np.asarray(t_meas, float), np.asarray(measured, float)
    inside = (t_meas >= t_sim[0]) & (t_meas <= t_sim[-1])
    sim = np.stack([np.interp(t_meas[inside], t_sim, force[:, k]) for k in range(2)], axis=1)
    return [float(np.sqrt(np.mean((sim[:, k] - measured[inside, k]) ** 2))) for k in range(2)]


def rise_time_s(t: np.ndarray, com_y: np.ndarray, eta: float) -> float:
    """First time the CoM height reaches halfway from its start to η (NaN if never)."""
    level = 0.5 * (float(com_y[0]) + eta)
    i = np.flatnonzero(np.asarray(com_y) >= level)
    return float(t[i[0]]) if len(i) else float("nan")


def trunk_inclination_deg(t: np.ndarray, q: np.ndarray, window: tuple[float, float] = TRUNK_WINDOW_S) -> float:
    """Mean HAT inclination from the vertical (φ_HAT = θ1 − θ2 + θ3 + θ4, forward positive) over `window`, degrees."""
    q = np.asarray(q, float)
    phi = q[:, 0] - q[:, 1] + q[:, 2] + q[:, 3]
    sel = (np.asarray(t) >= window[0]) & (np.asarray(t) <= window[1])
    return float(np.degrees(phi[sel].mean())) if sel.any() else float("nan")


def synergy_onsets_s(model: Model) -> list[float]:
    """Onset of each synergy's temporal pattern (trapezoid onset; sampled: first value above 5 % of the peak), simulation time."""
    out = []
    for s in model.synergies():
        d = float(s["onset_shift_s"])
        if s["kind"] == "trapezoid":
            out.append(float(s["trapezoid"][0]) + d)
        else:
            v = np.asarray(s["values"], float)
            i = np.flatnonzero(v > 0.05 * v.max()) if v.max() > 0 else np.array([0])
            out.append(float(s["t0_s"]) + float(s["dt_s"]) * int(i[0]) + d)
    return out


def synergy_weights(model: Model) -> np.ndarray:
    """W (12 × N), each column scaled to unit maximum."""
    w = np.stack([np.asarray(s["weights"], float) for s in model.synergies()], axis=1)
    return w / np.where(w.max(axis=0) > 0, w.max(axis=0), 1.0)


def dominant_muscles(w_col: np.ndarray, min_share: float = ROLE_WEIGHT_MIN) -> list[tuple[str, float]]:
    """Muscles with weight ≥ min_share of the column's maximum, strongest first."""
    w_col = np.asarray(w_col, float)
    top = w_col.max()
    order = np.argsort(-w_col, kind="stable")
    return [(MUSCLE_NAMES[i], float(w_col[i] / top)) for i in order if top > 0 and w_col[i] >= min_share * top]


def body_weight_n(model: Model) -> float:
    """Weight of the four moving segments (what the model's floor reaction carries standing), N."""
    return float(sum(s.mass_kg for s in model.segments) * model.gravity_mps2)


# Pipeline ---------------------------------------------------------------------------------------------

def _trial_paths(trials_dir: Path) -> list[Path]:
    paths = sorted(trials_dir.glob("trial_*.c3d")) or sorted(trials_dir.glob("*.c3d"))
    if not paths:
        raise ValueError(f"{trials_dir}: no C3D trials (trial_*.c3d or *.c3d) in this folder")
    return paths


def _aligned_trials(ex: Any) -> dict[str, np.ndarray]:
    """The trials on the extraction's aligned grid, in simulation time: joint angles and the force
    plates (25 Hz zero-lag low-pass, as the paper filters reaction forces), mean and sd over trials."""
    from synstand import emg as emg_mod, io as sio, kinematics as kin

    p = ex.prepared
    mp_path = Path(ex.paths[0]).parent / "mapping.toml"
    mapping = sio.load_mapping(mp_path if mp_path.is_file() else None)
    seat, feet = [], []
    for k, path in enumerate(ex.paths):
        tr = sio.read_trial(path, mapping)
        t_abs = p.seat_off_s[k] + p.t_rel
        for name, acc in (("seat", seat), ("feet", feet)):
            if name in tr.plates:
                f = kin.lowpass_markers(tr.plates[name], tr.analog_rate_hz, 25.0)
                acc.append(emg_mod.resample(f.T, tr.analog_time_s, t_abs).T)
    out = {"t_sim": p.t_rel + ex.t_seat_off_model_s, "t_rel": p.t_rel, "q_mean": p.q.mean(axis=0), "q_sd": p.q.std(axis=0)}
    for name, acc in (("seat", seat), ("feet", feet)):
        if len(acc) == len(ex.paths):
            a = np.stack(acc)
            out[f"{name}_mean"], out[f"{name}_sd"] = a.mean(axis=0), a.std(axis=0)
    return out


def _run_metrics(model: Model, res: Result, trials: Mapping[str, np.ndarray]) -> dict[str, Any]:
    tr = res.trajectory
    eta = model.get("outcome.height_threshold_m")
    o = res.outcome
    d: dict[str, Any] = {
        "label": o.label, "strategy": o.strategy, "stays_up": bool(o.stays_up), "fall_direction": o.fall_direction,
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
    np.savez_compressed(path, **{k: getattr(tr, k) for k in ("t", "q", "reference_q", "com", "torque_muscle", "torque_postural",
                                                            "torque_impedance", "force_chair", "force_floor", "synergy_activation")})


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
) -> Reproduction:
    """The whole study into `out` (see the module doc). `quick`: 5 trials, 2 NMF restarts, N ≤ 6,
    recordings at 10 ms (for tests); else 17 trials, 10 restarts, N = 1 … 8, every 1 ms frame."""
    from synstand import figures, subject, synergy

    t_start = time.perf_counter()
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
        # The default model's nominal set is extracted from this subject: its ground truth is the provisional set.
        truth = subject.provisional_model(base) if model_path is None else base
        gen = subject.generate(tdir, n_trials=n_trials, seed=seed, model=truth, progress=lambda d, t: step("generating the reference subject's trials", d, t))
        paths = [Path(p) for p in gen["trials"]]
        source = f"reference subject generated here ({n_trials} trials, seed {seed}) in {tdir}"
    else:
        paths = _trial_paths(Path(trials_dir))
        source = f"{len(paths)} C3D trials from {trials_dir}"

    # 2. Extraction.
    labels = {"read": "reading C3D", "kinematics": "kinematics, EMG, inverse dynamics, eq. (15)", "nmf": f"NMF N = 1 … {n_max}"}
    ex = synergy.from_trials(paths, model=base, n_range=range(1, n_max + 1), restarts=restarts, seed=seed,
                             progress=lambda s, d, t: step(labels[s], d, t))
    syn_path = synergy.write_extraction(out / "synergies.toml", ex, extra_provenance={
        "command": f"synstand reproduce{'' if trials_dir is None else f' --trials {trials_dir}'} --out {out}{' --quick' if quick else ''}"})
    syn_sampled = synergy.write_extraction(out / "synergies_sampled.toml", ex, kind="sampled")
    a = ex.analysis
    np.savez_compressed(out / "extraction.npz", activations=ex.prepared.activations, t_rel=a.t, W=ex.W12, C_mean=a.mean_pattern(),
                        C_sd=a.C.std(axis=0), restarts=restarts, seed=seed, n_range=np.array(a.settings["n_range"]),
                        muscle_scale=a.settings["muscle_scale"], **{f"r2_n{k}": v for k, v in a.r2.items()})
    trials = _aligned_trials(ex)
    np.savez_compressed(out / "trials_aligned.npz", **trials)

    # 3. Simulations: both synergy sets × the five onset shifts of synergy 3.
    models = {"extracted": base.with_synergies(syn_path), "nominal": base, DIAGNOSTIC_SET: base.with_synergies(syn_sampled)}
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
            "title": SET_TITLES[key], "n_synergies": m.n_synergies, "shifted_synergy": sr.shifted,
            "onsets_s": synergy_onsets_s(m), "weights": {f"S{j + 1}": dict(zip(MUSCLE_NAMES, w[:, j].tolist())) for j in range(w.shape[1])},
            "dominant": {f"S{j + 1}": dominant_muscles(w[:, j]) for j in range(w.shape[1])},
            "runs": runs_info,
        }

    # Diagnostic: which trapezoid fit matters — the extracted set with one synergy's trapezoid replaced by its sampled pattern.
    swaps = _swap_diagnostic(out / "diagnostic", base, ex)
    step("simulating (3 synergy sets × δ3)", total, total)
    # Cross-check: the same Fig. 8 points of the nominal set through the sweep engine (parquet, `synstand map`-ready).
    sweep_check = _sweep_check(out, base, model_path, sets["nominal"], step)

    # 4. Summary (results.json), figures, recordings, claims, report.
    ch = a.choice
    summary: dict[str, Any] = {
        "synthetic": bool(ex.synthetic), "trials_source": source, "trials": [Path(p).name for p in paths], "quick": quick, "seed": seed,
        "model": base.name, "engine_version": _core.ENGINE_VERSION,
        "support_x_m": [base.get("outcome.support_x_min_m"), base.get("outcome.support_x_max_m")],
        "height_threshold_m": base.get("outcome.height_threshold_m"),
        "strategy_threshold_x_m": base.get("outcome.strategy_threshold_x_m"),
        "postural_delay_s": base.get("postural.delay_s"), "impedance_form": dict(base.choices()).get("impedance.form"),
        "body_weight_n": body_weight_n(base), "duration_s": DURATION_S, "d3_s": list(D3_S),
        "extraction": {
            "restarts": restarts, "n_range": list(a.settings["n_range"]), "window_s": list(ex.window_s), "source": ex.source,
            "r2_mean": {str(k): float(v.mean()) for k, v in a.r2.items()}, "r2_min": {str(k): float(v.min()) for k, v in a.r2.items()},
            "r2_max": {str(k): float(v.max()) for k, v in a.r2.items()},
            "n_chosen": int(a.n), "n_vaf90": int(a.n_vaf90), "rule_met": bool(ch.met), "rule": ch.rule,
            "anova_f": ch.anova_f, "anova_p": ch.anova_p, "step_p_holm": {str(k): v for k, v in ch.step_p_holm.items()},
            "pooled_r2": float(a.pooled_r2), "t_seat_off_model_s": float(ex.t_seat_off_model_s),
            "trapezoids_rel_seat_off": a.trapezoids, "trapezoid_floor": a.settings.get("trapezoid_floor", "none"),
            "infeasible_frames": int(ex.prepared.solution.n_infeasible), "frames": int(len(ex.prepared.solution.feasible)),
            "plate_residual_rms_n": {k: v.mean(axis=0).tolist() for k, v in ex.prepared.plate_residual_rms_n.items()},
        },
        "sets": per_set,
        "swap_diagnostic": swaps,
        "sweep_check": sweep_check,
        "model_path": None if model_path is None else str(model_path),
    }
    truth = Path(paths[0]).parent / "ground_truth_synergies.toml"
    if ex.synthetic and truth.is_file():
        gt = synergy.read_synergy_toml(truth)["W"]
        idx, cos = synergy.match(gt, ex.W12)
        summary["extraction"]["recovery"] = {"true_n": int(gt.shape[1]), "matched": [int(i) + 1 if i >= 0 else None for i in idx],
                                             "cosine": [float(c) for c in cos]}
    summary = _jsonable(summary)
    step("figures", 0, 1)
    figs = figures.all_figures(out, summary, ex, {k: sets[k] for k in SETS}, trials)
    step("figures", 1, 1)
    recs: dict[str, Path] = {}
    if record:
        try:
            from synstand import record as rec_mod
        except Exception as e:  # rerun-sdk missing or the module broken: say so, do not fail the study
            summary["recording_error"] = f"synstand.record not importable ({type(e).__name__}: {e})"
        else:
            stride = 10 if quick else 1
            for key, fname in (("nominal", "paper_fig8.rrd"), ("extracted", "paper_fig8_extracted.rrd")):
                sr = sets[key]
                runs = [(run_name(d3), sr.model, r) for d3, r in sr.runs.items()]
                step(f"recording {fname}", 0, 1)
                recs[key] = rec_mod.write_runs(out / fname, runs, stride=stride, title=f"synstand reproduce: Fig. 8, {SET_TITLES[key]}")
                step(f"recording {fname}", 1, 1)
    summary["recordings"] = {k: p.name for k, p in recs.items()}
    summary["wall_time_s"] = time.perf_counter() - t_start
    summary["versions"] = _jsonable(synergy.versions() | {"platform": platform.platform()})
    rows = claims(summary)
    (out / "results.json").write_text(json.dumps(summary, indent=1, allow_nan=False) + "\n")
    (out / "claims.json").write_text(json.dumps(rows, indent=1, allow_nan=False) + "\n")
    rep = write_report(out / "report.md", summary, rows, figs)
    return Reproduction(out, summary, rows, sets, ex, figs, recs, rep)


def _swap_diagnostic(folder: Path, base: Model, ex: Any) -> dict[str, dict[str, str]]:
    """Labels per δ3 of the extracted set with synergy j's trapezoid replaced by its sampled mean pattern (j = 1 … N)."""
    from synstand import synergy

    folder.mkdir(exist_ok=True)
    trap, samp = ex.patterns_sim("trapezoid"), ex.patterns_sim("sampled")
    out: dict[str, dict[str, str]] = {}
    if ex.analysis.n < 3:
        return out
    for j in range(ex.analysis.n):
        pats = [samp[k] if k == j else trap[k] for k in range(ex.analysis.n)]
        path = synergy.write_synergy_toml(folder / f"extracted_S{j + 1}_sampled.toml", ex.W12, pats,
                                          {"note": f"diagnostic: the extracted set with S{j + 1}'s trapezoid replaced by its sampled mean pattern"})
        m = base.with_synergies(path)
        out[f"S{j + 1}"] = {run_name(d): simulate(m, onset_shifts_s={3: d}, duration_s=DURATION_S, record=False).outcome.label for d in D3_S}
    return out


def _sweep_check(out: Path, base: Model, model_path: str | Path | None, nominal: SetRuns, step: Progress) -> dict[str, Any]:
    """Run the nominal set's Fig. 8 points through `synstand.sweep` and compare with the direct simulations."""
    import shutil

    try:
        from synstand import sweep
    except Exception as e:  # the sweep module missing or broken: say so
        return {"ran": False, "error": f"synstand.sweep not importable ({type(e).__name__}: {e})"}
    if nominal.shifted is None:
        return {"ran": False, "error": "the nominal set has no synergy 3"}
    spec = out / "fig8_sweep.toml"
    lines = ["# Written by synstand reproduce: the paper's Fig. 8 points of the nominal set", "[sweep]", 'name = "reproduce_fig8"',
             f"duration_s = {DURATION_S}"]
    if model_path is not None:
        lines.append(f"model = {json.dumps(str(Path(model_path).resolve()))}")
    lines += ["", "[axes]", '"synergy.3.onset_shift_s" = [' + ", ".join(repr(d) for d in D3_S) + "]", ""]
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
        for k, a, b in (("label", r["label"], o.label), ("strategy", r["strategy"], o.strategy),
                        ("seat_off_time_s", r["seat_off_time_s"], o.metrics["seat_off_time_s"]),
                        ("max_com_height_m", r["max_com_height_m"], o.metrics["max_com_height_m"])):
            if not (a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))):
                diffs.append(f"{run_name(d)} {k}: sweep {a!r}, simulate {b!r}")
    return {"ran": True, "points": len(rows), "dir": sdir.name, "spec": spec.name, "agrees": not diffs, "differences": diffs}


# Claims -----------------------------------------------------------------------------------------------

def _f(x: Any, fmt: str = ".3f") -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def _yn(ok: bool | None) -> str:
    return "n/a" if ok is None else ("yes" if ok else "no")


def _cell(text: str, ok: bool | None) -> dict[str, Any]:
    return {"text": text, "holds": _yn(ok)}


def _na(reason: str) -> dict[str, Any]:
    return {"text": reason, "holds": "n/a"}


def _run(s: Mapping[str, Any], d3: float) -> Mapping[str, Any] | None:
    return s["runs"].get(run_name(d3))


def _order_cell(s: Mapping[str, Any]) -> dict[str, Any]:
    on = s["onsets_s"]
    order = sorted(range(len(on)), key=lambda j: on[j])
    txt = ("onsets " + ", ".join(f"S{j + 1} {on[j]:.3f} s" for j in range(len(on))) + " → order " + "→".join(str(j + 1) for j in order))
    return _cell(txt, order == list(range(len(on))) and len(on) == 4)


def _roles_cell(s: Mapping[str, Any]) -> dict[str, Any]:
    if s["n_synergies"] < 4:
        return _cell(f"only {s['n_synergies']} synergies", False)
    parts, ok = [], True
    for j, muscles in PAPER_ROLES.items():
        w = s["weights"][f"S{j}"]
        dom = ", ".join(m for m, _ in s["dominant"][f"S{j}"])
        good = all(w[m] >= ROLE_WEIGHT_MIN for m in muscles)
        ok &= good
        parts.append(f"S{j}: " + ", ".join(f"{m} {w[m]:.2f}" for m in muscles) + f" (dominant: {dom})" + ("" if good else " ✗"))
    return _cell("; ".join(parts), ok)


def _share_cell(s: Mapping[str, Any]) -> dict[str, Any]:
    r = _run(s, 0.0)
    mt = r["metrics"]
    fb, po, im = mt.get("feedback_torque_share"), mt.get("postural_torque_share"), mt.get("impedance_torque_share")
    txt = f"feedback {_f(fb, '.1%')} (postural {_f(po, '.1%')}, impedance {_f(im, '.1%')}); synergies {_f(None if fb is None else 1 - fb, '.1%')}"
    return _cell(txt, None if fb is None else fb < FEEDBACK_SHARE_MAX)


def _angles_cell(s: Mapping[str, Any]) -> dict[str, Any]:
    r = _run(s, 0.0)["angle_rms_deg"]
    txt = ", ".join(f"{j} {r[j]:.2f}°" for j in JOINT_NAMES) + f" (label {_run(s, 0.0)['label']})"
    return _cell(txt, max(r.values()) <= ANGLE_RMS_MAX_DEG)


def _forces_cell(s: Mapping[str, Any], bw: float) -> dict[str, Any]:
    r = _run(s, 0.0)
    if "force_chair_rms_n" not in r or "force_floor_rms_n" not in r:
        return _na("no seat and feet plates in the trials")
    vals = [r["force_chair_rms_n"]["up"], r["force_chair_rms_n"]["forward"], r["force_floor_rms_n"]["up"], r["force_floor_rms_n"]["forward"]]
    txt = (f"hip (chair) up {vals[0]:.0f} N, fwd {vals[1]:.0f} N; foot (floor) up {vals[2]:.0f} N, fwd {vals[3]:.0f} N "
           f"(max {max(vals) / bw:.1%} BW)")
    return _cell(txt, max(vals) <= FORCE_RMS_MAX_BW * bw)


def _fig8_cells(s: Mapping[str, Any], eta: float) -> dict[str, dict[str, Any]]:
    if s["shifted_synergy"] is None:
        na = _na(f"the set has {s['n_synergies']} synergies: no synergy 3 to shift")
        return {k: na for k in ("m100_fails", "m100_eta", "others", "rise", "liftoff_x", "m50", "p50", "trunk")}
    r = {d: _run(s, d) for d in D3_S}
    lab = lambda d: r[d]["label"]  # noqa: E731
    mt = lambda d, k: r[d]["metrics"].get(k)  # noqa: E731
    c: dict[str, dict[str, Any]] = {}
    c["m100_fails"] = _cell(f"{lab(-0.1)} (max CoM height {_f(mt(-0.1, 'max_com_height_m'))} m)", lab(-0.1) != "stood_up")
    c["m100_eta"] = _cell(f"{lab(-0.1)}; max CoM height {_f(mt(-0.1, 'max_com_height_m'))} m vs η = {eta:g} m",
                          (mt(-0.1, "max_com_height_m") or 0.0) < eta)
    others = [d for d in D3_S if d != -0.1]
    c["others"] = _cell(", ".join(f"{int(round(d * 1000)):+d}: {lab(d)}" + ("" if r[d]["stays_up"] or lab(d) != "stood_up" else " (falls later)")
                                  for d in others), all(lab(d) == "stood_up" for d in others))
    rise = [r[d]["rise_time_s"] for d in D3_S]
    ok = all(x is not None for x in rise) and all(a < b for a, b in zip(rise, rise[1:]))
    eta_t = [mt(d, "time_com_reaches_eta_s") for d in D3_S]
    c["rise"] = _cell("CoM halfway to η at " + ", ".join(f"{int(round(d * 1000)):+d}: {_f(x)} s" for d, x in zip(D3_S, rise))
                      + " (reaches η at " + ", ".join(_f(x) for x in eta_t) + " s)", ok)
    xs = [mt(d, "com_x_at_lift_off_m") for d in D3_S]
    ok = all(x is not None for x in xs) and all(a < b for a, b in zip(xs, xs[1:]))
    c["liftoff_x"] = _cell("x_CoM at lift-off " + ", ".join(f"{int(round(d * 1000)):+d}: {_f(x)} m" for d, x in zip(D3_S, xs)), ok)
    c["m50"] = _cell(f"{lab(-0.05)}, strategy {r[-0.05]['strategy']}, x_CoM at lift-off {_f(mt(-0.05, 'com_x_at_lift_off_m'))} m",
                     lab(-0.05) == "stood_up" and r[-0.05]["strategy"] == "momentum")
    c["p50"] = _cell(f"{lab(0.05)}, strategy {r[0.05]['strategy']}, x_CoM at lift-off {_f(mt(0.05, 'com_x_at_lift_off_m'))} m",
                     lab(0.05) == "stood_up" and r[0.05]["strategy"] == "stabilisation")
    t50, t0 = r[0.05]["trunk_inclination_deg"], r[0.0]["trunk_inclination_deg"]
    c["trunk"] = _cell(f"mean HAT inclination {TRUNK_WINDOW_S[0]:g}–{TRUNK_WINDOW_S[1]:g} s: +50 {_f(t50, '.1f')}°, 0 {_f(t0, '.1f')}°",
                       None if t50 is None or t0 is None else t50 > t0)
    return c


def claims(summary: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The claim table: one row per claim of PAPER.md §9, cells for each synergy set, all computed from `summary`."""
    e = summary["extraction"]
    eta = summary["height_threshold_m"]
    bw = summary["body_weight_n"]
    ns = sorted(int(k) for k in e["r2_mean"])
    r2 = [e["r2_mean"][str(n)] for n in ns]
    na = _na("extraction only")
    rows: list[dict[str, Any]] = []

    def row(key: str, claim: str, paper: str, extracted: dict, nominal: dict, criterion: str = "") -> None:
        rows.append({"key": key, "claim": claim, "paper": paper, "criterion": criterion, "extracted": extracted, "nominal": nominal})

    up_to = [n for n in ns if n <= 4]
    rising = all(e["r2_mean"][str(a)] < e["r2_mean"][str(b)] for a, b in zip(up_to, up_to[1:])) and len(up_to) == 4
    step45 = (e["r2_mean"]["5"] - e["r2_mean"]["4"]) if "5" in e["r2_mean"] and "4" in e["r2_mean"] else None
    row("r2_rises", "R² rises with N up to four synergies", "rises to N = 4, then levels off",
        _cell("mean R² " + ", ".join(f"N={n}: {v:.4f}" for n, v in zip(ns, r2)) + f"; ΔR² 4→5 = {_f(step45, '+.4f')}",
              rising and step45 is not None and step45 < 0.01), na, "rises 1→4 and ΔR²(4→5) < 0.01")
    r4 = e["r2_mean"].get("4")
    row("r2_four", "Four synergies explain > 95 % of the activations", "R²(4) > 95 %",
        _cell(f"R²(4) = {_f(r4, '.2%')} (trials: {_f(e['r2_min'].get('4'), '.2%')} … {_f(e['r2_max'].get('4'), '.2%')})",
              None if r4 is None else r4 > 0.95), na)
    row("n_chosen", "N chosen by R² > 95 % + ANOVA/post-hoc is four", "N = 4",
        _cell(f"N = {e['n_chosen']}" + ("" if e["rule_met"] else " (rule not met: largest N)") + f"; VAF ≥ 90 % rule: N = {e['n_vaf90']}",
              e["n_chosen"] == 4), na)
    S = summary["sets"]
    row("order", "Synergies activate in order 1 → 4", "S1 → S2 → S3 → S4", _order_cell(S["extracted"]), _order_cell(S["nominal"]),
        "trapezoid onsets strictly increasing (the extraction numbers synergies by the peak time of C)")
    row("roles", "Synergy roles: S1 RA, S2 TA, S3 VAS + ES, S4 SOL", "S1 RA; S2 TA; S3 VAS, ES; S4 SOL",
        _roles_cell(S["extracted"]), _roles_cell(S["nominal"]), f"each role muscle's weight ≥ {ROLE_WEIGHT_MIN:g} × the synergy's largest")
    row("torque_share", "Joint torques come mainly from the synergies, not postural control (Fig. 6)", "mainly synergies",
        _share_cell(S["extracted"]), _share_cell(S["nominal"]),
        f"δ3 = 0; feedback (postural + impedance) share < {FEEDBACK_SHARE_MAX:.0%} of Σ|τ|")
    row("angles", "Simulated joint angles follow the measured ones (Fig. 7)", "follow", _angles_cell(S["extracted"]), _angles_cell(S["nominal"]),
        f"δ3 = 0; RMS(θ − θ_ref) over 0–{summary['duration_s']:g} s ≤ {ANGLE_RMS_MAX_DEG:g}° at every joint")
    row("forces", "Simulated hip/foot reaction forces follow the force plates (Fig. 7)", "follow",
        _forces_cell(S["extracted"], bw), _forces_cell(S["nominal"], bw),
        f"δ3 = 0; RMS vs the trials' mean plate force ≤ {FORCE_RMS_MAX_BW:.0%} of body weight ({bw:.0f} N)")
    f8 = {k: _fig8_cells(S[k], eta) for k in SETS}
    for key, claim, paper, crit in (
        ("m100_fails", "Fig. 8: δ3 = −100 ms fails", "fails", "label ≠ stood_up"),
        ("m100_eta", "Fig. 8: … because the CoM never reaches η", "CoM never reaches η (unable to lift)", "max CoM height < η"),
        ("others", "Fig. 8: δ3 = −50, 0, +50, +100 ms stand up", "all four stand up", "label = stood_up (the paper's criterion)"),
        ("rise", "Fig. 8: earlier S3 → the CoM rises earlier", "earlier onset, earlier rise",
         "time the CoM is halfway from its start to η strictly increases with δ3"),
        ("liftoff_x", "Fig. 8: earlier S3 → lifts with the CoM further back", "−50 lifts behind the feet, +50 over them",
         "x_CoM at lift-off strictly increases with δ3"),
        ("m50", "Fig. 8: δ3 = −50 ms: momentum strategy", "lifts with the CoM behind the feet (momentum)",
         f"stood_up and x_CoM at lift-off < {summary['strategy_threshold_x_m']:g} m"),
        ("p50", "Fig. 8: δ3 = +50 ms: stabilisation strategy", "lifts once the CoM is over the feet (stabilisation)",
         f"stood_up and x_CoM at lift-off ≥ {summary['strategy_threshold_x_m']:g} m"),
        ("trunk", "Fig. 8: δ3 = +50 ms: more trunk inclination around 1.0–1.2 s", "more than the nominal",
         "mean HAT inclination over 1.0–1.2 s (simulation time) at +50 > at 0"),
    ):
        row(key, claim, paper, f8["extracted"][key], f8["nominal"][key], crit)
    return rows


# Report -----------------------------------------------------------------------------------------------

def _md_escape(s: str) -> str:
    return str(s).replace("|", "\\|")


def claims_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    head = ("| claim (PAPER.md §9) | paper | synstand: extracted synergies | holds | synstand: nominal synergies | holds | our criterion |\n"
            "|---|---|---|---|---|---|---|\n")
    body = "".join(f"| {_md_escape(r['claim'])} | {_md_escape(r['paper'])} | {_md_escape(r['extracted']['text'])} | "
                   f"**{r['extracted']['holds']}** | {_md_escape(r['nominal']['text'])} | **{r['nominal']['holds']}** | "
                   f"{_md_escape(r['criterion'])} |\n" for r in rows)
    return head + body


def _runs_markdown(summary: Mapping[str, Any], key: str) -> str:
    s = summary["sets"][key]
    head = ("| δ3 | label | strategy | stays up | seat-off (s) | x_CoM at lift-off (m) | CoM reaches η (s) | max CoM height (m) | "
            "feedback share | postural | impedance | postural clipped | angle RMS max (°) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    out = []
    for name, r in s["runs"].items():
        mt = r["metrics"]
        stays = "yes" if r["stays_up"] else (f"no ({r['fall_direction']})" if r["label"] == "stood_up" else "—")
        out.append(f"| {int(round(r['d3_s'] * 1000)):+d} ms | {r['label']} | {r['strategy']} | {stays} | {_f(mt.get('seat_off_time_s'))} | "
                   f"{_f(mt.get('com_x_at_lift_off_m'))} | {_f(mt.get('time_com_reaches_eta_s'))} | {_f(mt.get('max_com_height_m'))} | "
                   f"{_f(mt.get('feedback_torque_share'), '.1%')} | {_f(mt.get('postural_torque_share'), '.1%')} | "
                   f"{_f(mt.get('impedance_torque_share'), '.1%')} | {_f(mt.get('postural_saturation_share'), '.0%')} | "
                   f"{max(r['angle_rms_deg'].values()):.2f} |\n")
    return head + "".join(out)


def _synergies_markdown(summary: Mapping[str, Any]) -> str:
    e = summary["extraction"]
    off = e["t_seat_off_model_s"]
    floor = e.get("trapezoid_floor", "none")
    head = ("| synergy | dominant muscles (weight ≥ 0.5 of max) | onset | rise end | plateau end | offset (s, from seat-off) | amplitude | fit R² "
            "| floor b | main-burst onset | secondary burst peak |\n|---|---|---|---|---|---|---|---|---|---|---|\n")
    rows = []
    for j, tr in enumerate(e["trapezoids_rel_seat_off"]):
        dom = ", ".join(f"{m} {w:.2f}" for m, w in summary["sets"]["extracted"]["dominant"][f"S{j + 1}"])
        mb = tr.get("main_burst_onset_s")
        sp = tr.get("secondary_peak_s")
        rows.append(f"| S{j + 1} | {dom} | {tr['onset_s']:+.3f} | {tr['rise_end_s']:+.3f} | {tr['plateau_end_s']:+.3f} | "
                    f"{tr['offset_s']:+.3f} | {tr['amplitude']:.3f} | {tr['r2']:.3f} | {_f(tr.get('floor'), '.3f')} | "
                    f"{'—' if mb is None else f'{mb:+.3f}'} | {'—' if sp is None else f'{sp:+.3f}'} |\n")
    return head + "".join(rows) + (
        f"\nTimes relative to seat-off; in simulation time add {off:.3f} s (the reference motion's seat-off). The drive is the trapezoid "
        "fitted to the whole mean pattern"
        + (" above its floor b (fit c ≈ b + trapezoid; b, the EMG baseline noise, is not in the drive)" if floor == "subtract" else
           "; floor b (fit c ≈ b + trapezoid) is a diagnostic, not in the drive")
        + "; the main-burst onset (secondary bursts beyond a valley below 30 % of the peak clipped) is a diagnostic. A secondary burst before the main one means the synergy is "
        "also active earlier: the trapezoid onset then lies before it, and it is the onset the order claim uses.\n")


def _r2_markdown(summary: Mapping[str, Any]) -> str:
    e = summary["extraction"]
    head = "| N | mean R² | min | max | Holm p, N vs N+1 |\n|---|---|---|---|---|\n"
    rows = []
    for k in sorted(e["r2_mean"], key=int):
        p = e["step_p_holm"].get(k)
        rows.append(f"| {k}{' ←' if int(k) == e['n_chosen'] else ''} | {e['r2_mean'][k]:.4f} | {e['r2_min'][k]:.4f} | {e['r2_max'][k]:.4f} | "
                    f"{'' if p is None else f'{p:.2g}'} |\n")
    return head + "".join(rows)


def write_report(path: Path, summary: Mapping[str, Any], rows: Sequence[Mapping[str, Any]], figs: Mapping[str, Path]) -> Path:
    e = summary["extraction"]
    fig = lambda k, alt: f"![{alt}]({figs[k].name})\n" if k in figs else f"*(figure {k} not drawn)*\n"  # noqa: E731
    model_file = f" from `{summary['model_path']}`" if summary.get("model_path") else " (the default model)"
    n_hold = {k: sum(r[k]["holds"] == "yes" for r in rows) for k in SETS}
    n_rows = {k: sum(r[k]["holds"] != "n/a" for r in rows) for k in SETS}
    lines = [
        "# synstand reproduce: the paper's claims, recomputed",
        "",
        f"Trials: {summary['trials_source']}. Model `{summary['model']}`{model_file}, engine {summary['engine_version']}, postural delay "
        f"{summary['postural_delay_s'] * 1000:.0f} ms, impedance form `{summary['impedance_form']}`, {summary['duration_s']:g} s runs at 1 ms (RK4). "
        f"{'Quick mode (fewer trials and NMF restarts: for tests, not for conclusions). ' if summary['quick'] else ''}"
        f"Whole run {summary['wall_time_s']:.1f} s.",
        "",
    ]
    if summary["synthetic"]:
        lines += [f"> **Synthetic trials.** {SYNTHETIC_NOTE}", ""]
    lines += [
        "Two synergy sets drive the same default model: the set **extracted** here from the trials (the paper's chain: EMG → inverse "
        "dynamics → eq. (15) → NMF → trapezoids) and the model's own **nominal** set (for the default model: models/nominal_synergies.toml, "
        "derived from the reference motion by `synstand.nominal`). Every number below is computed by this run (results.json); the criterion column "
        "says how a qualitative claim was judged.",
        "",
        "## Claims",
        "",
        claims_markdown(rows),
        f"Claims holding: extracted set {n_hold['extracted']}/{n_rows['extracted']}, nominal set {n_hold['nominal']}/{n_rows['nominal']} "
        "(n/a rows excluded).",
        "",
        "## Fig. 4 — R² versus the number of synergies",
        "",
        fig("fig4", "Fig. 4"),
        _r2_markdown(summary),
        f"One-way ANOVA across N: F = {_f(e['anova_f'], '.4g')}, p = {_f(e['anova_p'], '.3g')}. Chosen N = **{e['n_chosen']}** "
        f"({e['rule']}); the VAF ≥ 90 % rule gives N = {e['n_vaf90']}. NMF per trial, {e['restarts']} restarts; pooled R² of the shared W "
        f"{e['pooled_r2']:.4f}. Eq. (15): {e['infeasible_frames']} of {e['frames']} frames infeasible (least violation).",
        "",
    ]
    if "recovery" in e:
        rc = e["recovery"]
        lines += ["Recovery of the generator's synergies (synthetic trials; cosine of W): " + ", ".join(
            f"T{j + 1}→{'—' if m is None else f'S{m}'} {c:.3f}" for j, (m, c) in enumerate(zip(rc["matched"], rc["cosine"]))) + ".", ""]
    lines += ["## Fig. 5 — spatial patterns W and temporal patterns C with their trapezoids", "", fig("fig5", "Fig. 5"),
              _synergies_markdown(summary), ""]
    for key in SETS:
        s = summary["sets"][key]
        lines += [f"## Simulations with the {s['title']}", ""]
        if s["shifted_synergy"] is None:
            lines += [f"The set has {s['n_synergies']} synergies: no synergy 3, so no Fig. 8 sweep; the nominal run only.", ""]
        lines += [_runs_markdown(summary, key), "",
                  "Feedback share = (postural + impedance) share of Σ|τ| over the run; *stays up* is reported beside the paper's label, never inside it.",
                  "", f"### Fig. 6 — joint torques, synergies vs feedback ({key}, δ3 = 0)", "", fig(f"fig6_{key}", f"Fig. 6 {key}"),
                  f"### Fig. 7 — joint angles and reaction forces vs the trials ({key}, δ3 = 0)", "", fig(f"fig7_{key}", f"Fig. 7 {key}")]
        if summary["synthetic"]:
            lines += ["*On the synthetic subject this is a consistency check, not a validation: the trials were built from this model.*", ""]
        lines += [f"### Fig. 8 — the onset sweep of synergy 3 ({key})", "", fig(f"fig8_{key}", f"Fig. 8 {key}")]
    if DIAGNOSTIC_SET in summary["sets"]:
        d = summary["sets"][DIAGNOSTIC_SET]
        cells = _fig8_cells(d, summary["height_threshold_m"])
        lines += ["## Diagnostic: the extracted set without its trapezoids", "",
                  "The extracted W driven by its sampled mean temporal patterns C instead of their trapezoids (`synergies_sampled.toml`), "
                  "to separate the trapezoid fits from the rest of the extraction. Not part of the claim table.", "",
                  _runs_markdown(summary, DIAGNOSTIC_SET), "",
                  "Fig. 8 claims with this set: " + "; ".join(f"{k} **{c['holds']}**" for k, c in (
                      ("−100 fails", cells["m100_fails"]), ("the others stand", cells["others"]), ("−50 momentum", cells["m50"]),
                      ("+50 stabilisation", cells["p50"]))) + ".", ""]
    sw = summary.get("swap_diagnostic") or {}
    if sw:
        names = [run_name(d) for d in D3_S]
        lines += ["Which trapezoid matters: the extracted set with **one** synergy's trapezoid replaced by its sampled pattern "
                  "(files in `diagnostic/`), label per δ3:", "",
                  "| sampled instead of its trapezoid | " + " | ".join(f"{int(round(d * 1000)):+d} ms" for d in D3_S) + " |",
                  "|---|" + "---|" * len(D3_S)]
        base_row = {n: summary["sets"]["extracted"]["runs"][n]["label"] for n in names}
        lines.append("| none (the extracted set) | " + " | ".join(base_row[n] for n in names) + " |")
        lines += [f"| {j} | " + " | ".join(v[n] for n in names) + " |" for j, v in sw.items()]
        lines.append("")
    sc = summary.get("sweep_check") or {}
    if sc:
        if sc.get("ran"):
            lines += ["## Cross-check with the sweep engine", "",
                      f"The nominal set's {sc['points']} Fig. 8 points run through `synstand.sweep` (`{sc['spec']}` → `{sc['dir']}/`, "
                      f"ready for `synstand map {sc['dir']} --x synergy.3.onset_shift_s`): "
                      + ("label, strategy, seat-off time and max CoM height identical to the direct simulations."
                         if sc["agrees"] else "**differences**: " + "; ".join(sc["differences"])), ""]
        else:
            lines += ["## Cross-check with the sweep engine", "", f"Not run: {sc.get('error')}", ""]
    lines += ["## Recordings", ""]
    if summary.get("recordings"):
        lines += [f"- `{p}`: the {k} set's five Fig. 8 runs overlaid (open with `synstand view {p}`)" for k, p in summary["recordings"].items()]
    else:
        lines += [f"- none written: {summary.get('recording_error', 'recording switched off')}"]
    lines += ["", "## Files", "",
              "`results.json` (every number above), `claims.json` (the table), `synergies.toml` (the extracted set, with provenance), "
              "`extraction.npz` (eq. (15) activations, W, C, per-trial R²), `trials_aligned.npz` (the trials' angles and plates on the "
              "aligned grid), `runs/*.npz` (trajectories), `fig*.png`.", ""]
    path.write_text("\n".join(lines))
    return path
