"""Synergy extraction (docs/model.md §5 steps 1–4): `extract` runs NMF for each N, the choice of N,
the shared W and the trapezoid fits on (trials, muscles, samples); `from_trials` is the whole
pipeline from C3D trial files (EMG, kinematics, inverse dynamics, eq. (15), then `extract`), and
`write_extraction` its synergy model file with provenance. The top of the data layer.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from synstand.data import c3d, inverse
from synstand.data.nmf import NChoice, _as_3d, _hals, _nmf_batch, choose_n, nmf, r2
from synstand.data.patterns import fit_trapezoid
from synstand.data.synergy_file import write_synergy_toml
from synstand.model import Model


@dataclass
class SynergyAnalysis:
    """`extract`'s result: chosen N, shared W, per-trial C, R² by N and the trapezoid fits."""

    n: int  # chosen N (paper's rule)
    W: np.ndarray  # muscles × n, unit-max columns, activation order
    C: np.ndarray  # trials × n × samples
    r2: dict[int, np.ndarray]  # N → per-trial R² (NMF of each trial on its own)
    choice: NChoice
    trapezoids: list[dict[str, float]]  # one per synergy, fitted to the mean temporal pattern
    t: np.ndarray  # (samples,) time of the samples (s), as given (default: sample index × 1 s)
    pooled_r2: float  # R² of the shared W, per-trial C model over all trials
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def n_vaf90(self) -> int:
        """N by the common rule (smallest N with mean VAF ≥ 0.90)."""
        return self.choice.n_vaf90

    def mean_pattern(self) -> np.ndarray:
        """Temporal patterns C averaged over trials, (n, samples)."""
        return self.C.mean(axis=0)


def extract(
    activations: Any,
    n_range: Sequence[int] = range(1, 9),
    restarts: int = 10,
    seed: int = 0,
    t: Any | None = None,
    n: int | None = None,
    max_iter: int = 500,
    tol: float = 1e-6,
    solver: str = "hals",
    max_nmf_samples: int | None = 500,
    muscle_scale: str = "none",
    secondary: str = "keep",
    floor: str = "none",
    progress: Any | None = None,
) -> SynergyAnalysis:
    """Synergy analysis of activations (trials, muscles, samples) or (muscles, samples).

    1. R² per N per trial from NMF of each trial alone (the paper's practice), best of `restarts`;
    2. N chosen by `choose_n` (or forced by `n`);
    3. one W shared by all trials with per-trial C (NMF of the concatenated trials);
    4. trapezoid fits of the mean temporal patterns over `t` (s; default the sample index); the
       whole pattern by default (`secondary`, see `fit_trapezoid`). `floor`: "none" fits
       c ≈ trapezoid; "subtract" fits c ≈ b + trapezoid with a constant floor b ≥ 0 and keeps the
       trapezoid as the pattern (the floor is the EMG baseline noise that rectification leaves in
       every envelope: the paper's trapezoids are there "to suppress EMG artefacts and noise", and
       a fit without the floor turns a small floor under a late burst into a long early ramp).
       Each fit also carries two diagnostics that are not part of the drive: `floor`, the b of
       the c ≈ b + trapezoid fit, and the main burst's fit (`main_burst_onset_s`, `secondary_bursts`, and
       `secondary_peak_s` when a secondary burst precedes the main one). On the reference subject
       the floor is 0.01–0.05 (the EMG baseline noise; the true patterns have none).

    `max_nmf_samples`: the NMFs of steps 1 and 3 run on every k-th sample so that a trial has at most
    this many (None: all). The activations are 25 Hz envelopes, so 2001 samples over 2 s decimated to
    401 (200 Hz) lose nothing the fit can see; C is then computed at every sample by non-negative
    projection on the fitted W. `progress(done, total)` is called after each N.

    `muscle_scale`: "none" (default) factorises the activations as given; "peak" divides each
    muscle by its peak over all trials and samples before steps 1–3 (common synergy practice: a
    muscle's variance then counts on its own scale, so a weakly activated muscle such as SOL in
    quiet standing is not drowned by the strongly activated ones). R² and the choice of N then
    refer to the scaled data; W is mapped back to activation units (W ← diag(peak) W, columns
    renormalised to unit max, C rescaled), so W C still approximates the activations.
    """
    a = _as_3d(activations)
    if muscle_scale not in ("none", "peak"):
        raise ValueError(f"muscle_scale = {muscle_scale!r}: allowed 'none' or 'peak'")
    if floor not in ("none", "subtract"):
        raise ValueError(f"floor = {floor!r}: allowed 'none' or 'subtract'")
    peak = a.max(axis=(0, 2)) if muscle_scale == "peak" else np.ones(a.shape[1])
    peak = np.where(peak > 0, peak, 1.0)
    a = a / peak[None, :, None]
    n_trials, n_muscles, n_samples = a.shape
    ns = sorted({int(k) for k in n_range})
    if not ns or ns[0] < 1 or ns[-1] > n_muscles:
        raise ValueError(f"n_range: must lie in 1..{n_muscles}, got {list(n_range)}")
    tt = np.arange(n_samples, dtype=float) if t is None else np.asarray(t, dtype=float)
    if tt.shape != (n_samples,):
        raise ValueError(f"t: expected {n_samples} samples, got shape {tt.shape}")
    step = 1 if not max_nmf_samples else max(1, math.ceil(n_samples / int(max_nmf_samples)))
    ad = a[:, :, ::step]
    total = len(ns) + 1
    r2_by_n: dict[int, np.ndarray] = {}
    for k, nk in enumerate(ns):
        w, c = _nmf_batch(ad, nk, restarts, seed, max_iter, tol, solver)
        r = ad - w @ c
        num = np.einsum("bij,bij->b", r, r)
        den = np.einsum("bij,bij->b", ad, ad)
        r2_by_n[nk] = 1.0 - num / np.where(den > 0, den, 1.0)
        if progress is not None:
            progress(k + 1, total)
    choice = choose_n(r2_by_n)
    chosen = choice.n if n is None else int(n)
    w, _ = nmf(ad, chosen, restarts=restarts, seed=seed, max_iter=max_iter, tol=tol, solver=solver)
    # Full-resolution C: non-negative projection of every trial on W (C-only HALS from a random start).
    rng = np.random.default_rng([seed, 99])
    wb = np.repeat(w[None], n_trials, axis=0)
    _, c = _hals(a, chosen, rng, 2000, 1e-10, w0=wb, fix_w=True)
    if progress is not None:
        progress(total, total)
    pooled = r2(np.concatenate(list(a), axis=1), w, np.concatenate(list(c), axis=1))
    if muscle_scale != "none":  # back to activation units: W ← diag(peak) W, unit-max columns, C rescaled
        w = w * peak[:, None]
        s_w = w.max(axis=0)
        s_w = np.where(s_w > 0, s_w, 1.0)
        w, c = w / s_w, c * s_w[None, :, None]
    mean_c = c.mean(axis=0)
    traps = []
    for j in range(chosen):
        with_floor = fit_trapezoid(tt, mean_c[j], secondary=secondary, baseline=True)
        b = with_floor.pop("baseline")
        tr = with_floor if floor == "subtract" else fit_trapezoid(tt, mean_c[j], secondary=secondary)
        tr.pop("secondary_bursts", None)
        tr.pop("secondary_peak_s", None)
        tr["floor"] = b
        mb = fit_trapezoid(tt, mean_c[j], secondary="clip")
        tr["main_burst_onset_s"] = mb["onset_s"]
        tr["secondary_bursts"] = mb["secondary_bursts"]
        if "secondary_peak_s" in mb:
            tr["secondary_peak_s"] = mb["secondary_peak_s"]
        traps.append(tr)
    settings = dict(
        n_range=ns,
        restarts=int(restarts),
        seed=int(seed),
        max_iter=int(max_iter),
        tol=float(tol),
        solver=solver,
        init="random uniform",
        nmf_sample_step=int(step),
        w_normalisation="unit max",
        n_rule=choice.rule,
        n_forced=n is not None,
        muscle_scale=muscle_scale,
        trapezoid_secondary_bursts=secondary,
        trapezoid_floor=floor,
        trapezoid_diagnostics="floor (c ≈ b + trapezoid) and main-burst onset: reported, not in the drive",
    )
    return SynergyAnalysis(chosen, w, c, r2_by_n, choice, traps, tt, pooled, settings)


def match(w_true: np.ndarray, w_found: np.ndarray) -> tuple[list[int], np.ndarray]:
    """Best one-to-one matching of true to found synergies by cosine similarity (Hungarian).

    Returns (index in `w_found` for each true synergy, or -1 when there are fewer found, and the
    cosine similarity of each matched pair)."""
    from scipy.optimize import linear_sum_assignment

    a = w_true / np.maximum(np.linalg.norm(w_true, axis=0), 1e-300)
    b = w_found / np.maximum(np.linalg.norm(w_found, axis=0), 1e-300)
    sim = a.T @ b
    rows, cols = linear_sum_assignment(-sim)
    idx = [-1] * w_true.shape[1]
    cos = np.zeros(w_true.shape[1])
    for r_, c_ in zip(rows, cols):
        idx[r_] = int(c_)
        cos[r_] = sim[r_, c_]
    return idx, cos


# From trial files to a synergy model -----------------------------------------------------------

#: The analysis window used by default, s around seat-off. The paper's is −1.0 … +1.0 s
#: (`kinematics.WINDOW_S`); the reference subject's movement ends ≈ 1.3 s after seat-off and its
#: plantarflexor (S4) activity continues into quiet standing, so the default is widened to +1.5 s.
DEFAULT_WINDOW_S = (-1.0, 1.5)
#: Trapezoid fits of recorded trials: without the EMG baseline floor (`extract`'s `floor`).
TRIALS_FLOOR = "subtract"


@dataclass
class TrialsExtraction:
    """`from_trials`' result: the prepared trials, the analysis and the map to simulation time."""

    prepared: Any  # inverse.Prepared
    analysis: SynergyAnalysis
    source: str  # "activations" (eq. 15) | "emg" (normalised envelopes of the recorded muscles)
    W12: np.ndarray  # (12, n): W with zero rows for muscles not in the analysed set
    t_seat_off_model_s: float  # the model reference's seat-off (simulation time)
    synthetic: bool
    paths: list[str]
    window_s: tuple[float, float]
    model_info: dict[str, Any] = field(default_factory=dict)
    reference_movement_s: tuple[float, float] = (
        float("nan"),
        float("nan"),
    )  # reference motion's movement span, relative to its seat-off

    @property
    def window_cuts_movement(self) -> bool:
        """Whether the analysis window cuts off part of the reference movement."""
        a, b = self.reference_movement_s
        return bool(a < self.window_s[0] or b > self.window_s[1])

    def patterns_sim(self, kind: str = "trapezoid") -> list[dict]:
        """Temporal patterns in simulation time (seat-off ↦ the reference motion's seat-off).

        Trapezoids may extend beyond the analysis window (a fitted offset after its end); sampled
        patterns are the mean C over the window and are zero outside it."""
        off = self.t_seat_off_model_s
        if kind == "trapezoid":
            return [
                {k: (v + off if k.endswith("_s") else v) for k, v in tr.items()}
                for tr in self.analysis.trapezoids
            ]
        if kind == "sampled":
            t = self.analysis.t
            mc = self.analysis.mean_pattern()
            return [
                dict(t0_s=float(t[0] + off), dt_s=float(np.median(np.diff(t))), values=mc[j].tolist())
                for j in range(self.analysis.n)
            ]
        raise ValueError(f"pattern kind {kind!r}: allowed 'trapezoid' or 'sampled'")


def from_trials(
    paths: Sequence[str | Path],
    mapping: Any = None,
    model: Any = None,
    window_s: tuple[float, float] = DEFAULT_WINDOW_S,
    n_range: Sequence[int] = range(1, 9),
    restarts: int = 10,
    seed: int = 0,
    n: int | None = None,
    source: str = "activations",
    closed_loop: bool = True,
    muscle_scale: str = "peak",
    floor: str = TRIALS_FLOOR,
    progress: Any | None = None,
    postural_replay: bool = False,
) -> TrialsExtraction:
    """C3D trials → EMG envelopes, kinematics, inverse dynamics, eq. (15) → synergy analysis.

    `mapping`: a label-mapping file or dict (default: `mapping.toml` beside the first trial if there
    is one, else `io.DEFAULT_MAPPING`). `source`: analyse the eq. (15) activations (12 muscles, the
    paper's pipeline) or the normalised EMG envelopes of the recorded muscles only. `muscle_scale`
    (`extract`): "peak" (default) factorises each muscle scaled to its peak over the session, "none"
    the activations in activation units. `floor` (`extract`): "subtract" (default) fits each
    temporal pattern as floor + trapezoid and drives with the trapezoid, "none" fits the
    trapezoid alone. `postural_replay` (`inverse.prepare`): also subtract the delayed PID's
    torque replayed along each trial. `progress(stage, done, total)`."""
    if source not in ("activations", "emg"):
        raise ValueError(f"source = {source!r}: allowed 'activations' or 'emg'")
    files = [Path(p) for p in paths]
    if not files:
        raise ValueError("no trial files given")
    if mapping is None:
        cand = files[0].parent / "mapping.toml"
        mapping = cand if cand.is_file() else None
    mp = mapping if isinstance(mapping, Mapping) else c3d.load_mapping(mapping)
    model = Model.default() if model is None else model
    trials = []
    for k, p in enumerate(files):
        trials.append(c3d.read_trial(p, mp))
        if progress:
            progress("read", k + 1, len(files))
    prep = inverse.prepare(
        trials,
        model,
        window_s=window_s,
        closed_loop=closed_loop,
        progress=(lambda d, t: progress("kinematics", d, t)) if progress else None,
        postural_replay=postural_replay,
    )
    data = prep.activations if source == "activations" else prep.envelopes
    ana = extract(
        data,
        n_range=[k for k in n_range if k <= data.shape[1]],
        restarts=restarts,
        seed=seed,
        t=prep.t_rel,
        n=n,
        muscle_scale=muscle_scale,
        floor=floor,
        progress=(lambda d, t: progress("nmf", d, t)) if progress else None,
    )
    if source == "activations":
        w12 = ana.W
    else:
        w12 = np.zeros((12, ana.n))
        w12[prep.measured] = ana.W
    synthetic = any(tr.meta.get("SYNTHETIC", "").lower() == "true" for tr in trials)
    info = {"name": model.name, "sources": {f: h for f, h in model.sources}}
    t_so = inverse.reference_seat_off(model)
    ref = model.reference()
    speed = np.abs(np.asarray(ref["qd"])).max(axis=1)
    moving = np.flatnonzero(speed > 0.02 * speed.max())
    span = (
        (float(ref["t"][moving[0]] - t_so), float(ref["t"][moving[-1]] - t_so))
        if len(moving)
        else (float("nan"), float("nan"))
    )
    return TrialsExtraction(
        prep,
        ana,
        source,
        w12,
        t_so,
        synthetic,
        [str(p) for p in files],
        (window_s[0], window_s[1]),
        info,
        span,
    )


def write_extraction(
    path: str | Path,
    ex: TrialsExtraction,
    kind: str = "trapezoid",
    extra_provenance: Mapping[str, Any] | None = None,
) -> Path:
    """The synergy model file of an extraction, with provenance (inputs' SHA-256, settings, versions)."""
    a, p = ex.analysis, ex.prepared
    prov: dict[str, Any] = {
        "generator": "synstand extract (synstand.synergy.from_trials)",
        "synthetic_inputs": ex.synthetic,
    }
    if ex.synthetic:
        prov["note"] = (
            "extracted from synthetic trials (the reference subject): they show the pipeline "
            "recovers what was put "
            "in, not the paper's physiology"
        )
    prov["model"] = ex.model_info
    prov["inputs"] = {Path(f).name: hashlib.sha256(Path(f).read_bytes()).hexdigest() for f in ex.paths}
    prov["settings"] = dict(
        a.settings,
        source=ex.source,
        window_s=list(ex.window_s),
        pattern_kind=kind,
        emg_normalisation=p.normalisation,
        closed_loop_torque_subtracted=bool(np.any(p.extra_torque != 0)),
        seat_off_mapped_to_s=ex.t_seat_off_model_s,
        reference_movement_from_seat_off_s=[round(x, 4) for x in ex.reference_movement_s],
    )
    prov["result"] = {
        "n": a.n,
        "n_vaf90": a.n_vaf90,
        "mean_r2_by_n": {str(k): round(float(v), 6) for k, v in a.choice.mean_r2.items()},
        "pooled_r2": round(float(a.pooled_r2), 6),
        "infeasible_frames": p.solution.n_infeasible,
        "frames": int(len(p.solution.feasible)),
    }
    diag = {}
    for j, tr in enumerate(ex.patterns_sim("trapezoid")):
        d = {
            k: round(float(tr[k]), 6) for k in ("floor", "main_burst_onset_s", "secondary_peak_s") if k in tr
        }
        if "secondary_bursts" in tr:
            d["secondary_bursts"] = int(tr["secondary_bursts"])
        diag[f"S{j + 1}"] = d
    if any(diag.values()):
        prov["result"]["trapezoid_diagnostics"] = diag  # not in the drive (simulation time)
    if extra_provenance:
        prov.update(extra_provenance)
    return write_synergy_toml(path, ex.W12, ex.patterns_sim(kind), prov)
