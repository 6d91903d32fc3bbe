# Over 400 lines: the whole calibration chain (steps 1–10) of a design-time tool.
"""Derive the default model's reference motion and nominal synergy set, reproducibly: one chain.

`python -m tools.calibration.nominal --out models` from the repository root (or `make nominal`)
regenerates the reference subject's ground truth `models/provisional_synergies.toml` (step 6b),
its extraction `models/extracted_synergies.toml` (steps 7–9) and the default model's nominal set
`models/nominal_synergies.toml` (step 10) from the shipped reference motion and torque-aware
refit, and updates the hashes in `models/default.toml`; with `--rederive` it first re-derives those
fixed inputs too (steps 1–6, and the variants' sets). The chain (issue 2, item 6; issue 12, item 2:
one rule, no hand edit; docs/model.md §5, docs/calibration.md H33):

1. reference motion: optimised smooth sit-to-stand (`reference_design`);
2. inverse dynamics along it: the joint torques needed, with joint resistance and chair;
3. the torques the closed loop itself adds along the reference are subtracted (intrinsic
   impedance and postural control: zero tracking error on the reference);
4. activations by the static optimisation of eq. (15) (min Σ m², exact torque equality);
5. NMF (scikit-learn) with N synergies → W, C; trapezoid fits of C;
6. a torque-aware refit: W and the trapezoid times adjusted by bounded least squares so that
   the synergies' muscle torques along the reference match the needed ones (trapezoids alone
   miss them by up to ±25 N·m, docs/model.md) — what remains is left to feedback
   (`models/torque_refit_synergies.toml`);
6b. the reference subject's ground truth: the calibration rule (`synstand.study.calibrate`,
   docs/calibration.md) on the default model, started from the refit →
   `models/provisional_synergies.toml`. No hand edit: the role edit of engines ≤ 0.13 is retired
   (H33), and the roles are what the rule finds;
7. the reference subject (`synstand.data.subject.generate`, 17 trials, the seed) is generated from
   that truth on the default model, in a temporary folder;
8. the paper's extraction runs on those C3D files (`synstand.data.extract.from_trials`: EMG chain,
   kinematics, inverse dynamics minus the closed loop, eq. (15), NMF N = 1 … 8 with the paper's
   choice of N, trapezoids), exactly as `synstand extract` does;
9. when four synergies are found they are numbered by the paper's roles (cosine assignment to the
   template roles below) and written, with the extraction's provenance, as
   `models/extracted_synergies.toml`;
10. the calibration rule again turns the extracted set into the default model's nominal set,
   `models/nominal_synergies.toml`, as a lab would calibrate a model to a subject's EMG.

The rule's searches (6b, 10) take most of the time (≈ 80 min each on 2 cores); `--checkpoint DIR`
keeps their state (DIR/truth*.ckpt, DIR/nominal*.ckpt), so an interrupted chain resumes and a
finished one rewrites its files at once. Regenerating gives the same bytes on the same engine
build. Across builds, steps 1–6 do not: their NMF and refit land on another local optimum when
the engine's last bits change (engine 0.2.0: the refit's S1 went from TA 0.99 to 0.73). So steps
1–6 are fixed, versioned inputs and only run on request (`--rederive`).
"""

from __future__ import annotations

import argparse
import hashlib
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares
from sklearn.decomposition import NMF

from synstand import _core
from synstand.data import extract, subject
from synstand.data.inverse import closed_loop_torque
from synstand.model import Model
from synstand.study import calibrate as rule
from tools.calibration.reference_design import DesignTargets, ReferenceDesign

JOINTS = ("ankle", "knee", "hip", "trunk")
# Variant model files (in the models folder) → the synergy file `main` derives for each.
VARIANT_SYNERGIES = {"reference_impedance.toml": "reference_impedance_synergies.toml"}
REF_DT_S = 0.005


@dataclass
class Fit:
    """A derived synergy set: W, trapezoids and the reference motion it fits."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau_needed: np.ndarray  # inverse dynamics (all actuators)
    tau_feedback: np.ndarray  # impedance along the reference
    activation: np.ndarray  # static optimisation (T, 12)
    W: np.ndarray  # (12, N)
    trapezoids: list[dict]


def reference_motion(model: Model, targets: DesignTargets = DesignTargets()):
    """Step 1: the reference motion designed for `targets` (t, q, q̇, q̈)."""
    design = ReferenceDesign(model, targets, dt_s=0.02)
    x = design.optimise()
    t = np.round(np.arange(0.0, targets.duration_s + 1e-9, REF_DT_S), 6)
    q, qd, qdd = design.evaluate(x, t)
    return t, q, qd, qdd


# Template EMG for eq. (15)'s m̂ where no recording exists: muscle activity of sit-to-stand
# as the literature and the paper describe it, built from the paper's four synergy roles
# (docs/model.md §9): S1 trunk flexion (RA, with IL) for momentum; S2 TA pulls the shank and the
# CoM forward; S3 VAS and ES (with GMA, RF, hamstrings) extend the body around seat-off;
# S4 SOL (with GAS) decelerates the CoM and holds quiet standing (also Goulart & Valls-Solé
# 1999; Khemlani et al. 1999). Times (onset, peak, offset) relative to seat-off, s; offset
# None = held to the end. IL is deep (no surface EMG): weight 0.1 in eq. (15).
TEMPLATE_SYNERGIES = (
    ({"RA": 1.0, "IL": 0.6, "TA": 0.3}, (-0.80, -0.55, -0.20), 0.30),
    ({"TA": 1.0, "RA": 0.2}, (-0.55, -0.15, 0.30), 0.30),
    (
        {"VAS": 1.0, "ES": 0.9, "GMA": 0.7, "RF": 0.5, "BFL": 0.4, "BFS": 0.2, "LD": 0.2},
        (-0.25, 0.15, 0.70),
        0.30,
    ),
    ({"SOL": 1.0, "GAS": 0.5, "BFL": 0.2}, (0.20, 0.60, None), 0.20),
)
TEMPLATE_WEIGHTS = {name: (0.1 if name == "IL" else 1.0) for name in _core.MUSCLE_NAMES}


def template_emg(t: np.ndarray, t_seat_off_s: float) -> np.ndarray:
    """m̂(t) (T, 12): the template synergies, triangular bursts (or a held rise)."""
    out = np.zeros((len(t), 12))
    for weights, (on, peak, off), amp in TEMPLATE_SYNERGIES:
        on, peak = t_seat_off_s + on, t_seat_off_s + peak
        rise = np.clip((t - on) / (peak - on), 0.0, 1.0)
        if off is None:
            c = amp * rise
        else:
            off = t_seat_off_s + off
            c = amp * np.where(t < peak, rise, np.clip((off - t) / (off - peak), 0.0, 1.0))
        for name, w in weights.items():
            out[:, _core.MUSCLE_NAMES.index(name)] += w * c
    return np.clip(out, 0.0, 1.0)


def template_synergies(t_seat_off_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The template as (W0 (12, 4), trapezoid parameters (4, 5)) for `refit`."""
    w0 = np.zeros((12, len(TEMPLATE_SYNERGIES)))
    traps = []
    for j, (weights, (on, peak, off), amp) in enumerate(TEMPLATE_SYNERGIES):
        for name, w in weights.items():
            w0[_core.MUSCLE_NAMES.index(name), j] = w
        on, peak = t_seat_off_s + on, t_seat_off_s + peak
        end = 3.5 if off is None else t_seat_off_s + off
        traps.append(
            [
                on,
                peak - on,
                0.01 if off is not None else end - peak,
                max(end - peak, 0.01) if off is not None else 0.5,
                amp,
            ]
        )
    return w0, np.array(traps)


def match_roles(w: np.ndarray, w_roles: np.ndarray) -> np.ndarray:
    """Order of the columns of w that best matches the role columns (cosine, assignment)."""
    from scipy.optimize import linear_sum_assignment

    a = w / np.maximum(np.linalg.norm(w, axis=0), 1e-12)
    b = w_roles / np.maximum(np.linalg.norm(w_roles, axis=0), 1e-12)
    rows, cols = linear_sum_assignment(-(b.T @ a))
    return cols[np.argsort(rows)]


def static_activations(model: Model, q, qd, tau_muscle, target=None, weights=None):
    """Eq. (15): min Σ w (m − m̂)² with the muscle torques equal to tau_muscle, 0 ≤ m ≤ 1."""
    b_map, tau_pe = model.muscle_torque_map(q, qd)
    n = len(q)
    target = np.zeros((n, 12)) if target is None else target
    w = np.ones(12) if weights is None else np.array([weights[m] for m in _core.MUSCLE_NAMES])
    return _core.solve_activation_frames(b_map, tau_muscle - tau_pe, target, w, np.zeros(12), np.ones(12))


def trapezoid(t: np.ndarray, onset, rise_end, plateau_end, offset, amplitude) -> np.ndarray:
    """Same law as the Rust core (synergy.rs)."""
    c = np.zeros_like(t)
    rise = (t >= onset) & (t < rise_end)
    c[rise] = amplitude * (t[rise] - onset) / max(rise_end - onset, 1e-12)
    c[(t >= rise_end) & (t <= plateau_end)] = amplitude
    fall = (t > plateau_end) & (t < offset)
    c[fall] = amplitude * (offset - t[fall]) / max(offset - plateau_end, 1e-12)
    return c


def _trap_from(p: np.ndarray) -> tuple[float, float, float, float]:
    onset, rise, plateau, fall = p
    return onset, onset + rise, onset + rise + plateau, onset + rise + plateau + fall


def fit_trapezoid_times(t: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Bounded least squares of a trapezoid to c: (onset, rise, plateau, fall durations, amplitude)."""
    amp0 = c.max()
    above = np.flatnonzero(c > 0.5 * amp0)
    t_on, t_off = t[above[0]], t[above[-1]]
    x0 = np.array([t_on - 0.1, 0.2, max(t_off - t_on - 0.2, 0.05), 0.2, amp0])
    span = t[-1] - t[0]

    def res(p):
        return trapezoid(t, *_trap_from(p[:4]), p[4]) - c

    lo = [t[0] - 2.0, 0.01, 0.0, 0.01, 0.0]
    hi = [t[-1], span, span + 4.0, span, 10.0]
    x0 = np.clip(x0, np.array(lo) + 1e-6, np.array(hi) - 1e-6)
    return least_squares(res, x0, bounds=(lo, hi)).x


def nmf(m: np.ndarray, n: int, seed: int, restarts: int = 20) -> tuple[np.ndarray, np.ndarray, float]:
    """W (12, n) with unit-max columns, C (n, T), R² (uncentred VAF); best of `restarts`."""
    best = None
    for r in range(restarts):
        model = NMF(n_components=n, init="random", random_state=seed + r, max_iter=20000, tol=1e-6)
        w = model.fit_transform(m)  # m: (muscles, samples)
        err = np.sum((m - w @ model.components_) ** 2)
        if best is None or err < best[0]:
            best = (err, w, model.components_)
    err, w, c = best
    scale = w.max(axis=0)
    scale[scale == 0] = 1.0
    return w / scale, c * scale[:, None], 1.0 - err / np.sum(m**2)


def refit(
    model: Model,
    t,
    q,
    qd,
    tau_target,
    W,
    traps,
    effort_weight=0.02,
    torque_scale=(10.0, 30.0, 30.0, 15.0),
    prior_weight=0.0,
    max_nfev=20000,
):
    """Adjust W and trapezoids so that muscle torques along the reference match tau_target;
    `prior_weight` pulls W towards the starting W (keeps the synergies' structure)."""
    b_map, tau_pe = model.muscle_torque_map(q, qd)
    n = W.shape[1]
    scale = np.asarray(torque_scale)

    def unpack(x):
        w = x[: 12 * n].reshape(12, n)
        p = x[12 * n :].reshape(n, 5)
        return w, p

    def activations(x):
        w, p = unpack(x)
        c = np.stack([trapezoid(t, *_trap_from(p[j, :4]), p[j, 4]) for j in range(n)])
        return np.clip(w @ c, 0.0, 1.0)

    def res(x):
        m = activations(x)
        tau = np.einsum("tkm,mt->tk", b_map, m) + tau_pe
        w, _ = unpack(x)
        return np.concatenate(
            [((tau - tau_target) / scale).ravel(), effort_weight * m.ravel(), prior_weight * (w - W).ravel()]
        )

    x0 = np.concatenate([W.ravel(), np.asarray(traps).ravel()])
    lo = np.concatenate([np.zeros(12 * n), np.tile([t[0] - 2.0, 0.01, 0.0, 0.01, 0.0], n)])
    hi = np.concatenate([np.full(12 * n, 2.0), np.tile([t[-1], 3.0, 8.0, 3.0, 10.0], n)])
    x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    sol = least_squares(res, x0, bounds=(lo, hi), x_scale="jac", max_nfev=max_nfev)
    w, p = unpack(sol.x)
    return w, p, activations(sol.x)


def derive(
    model: Model, n_synergies: int = 4, seed: int = 0, reference=None, prior_weight: float = 0.3
) -> Fit:
    """Steps 2–6: static optimisation → NMF → trapezoids → torque-aware refit."""
    t, q, qd, qdd = reference_motion(model) if reference is None else reference
    inv = model.inverse_dynamics(q, qd, qdd)
    tau_fb = closed_loop_torque(model, t, q, qd)
    tau_target = inv.torque - tau_fb
    t_seat_off = t[np.flatnonzero(inv.force_chair[:, 1] <= 0.0)[0]]
    step = int(round(0.01 / REF_DT_S))  # NMF and fits on 10 ms samples
    ts, qs, qds, taus = t[::step], q[::step], qd[::step], tau_target[::step]
    # m̂ of eq. (15): the role template, made consistent with the torques (structure kept).
    w0, p0 = template_synergies(t_seat_off)
    _, _, m_hat = refit(model, ts, qs, qds, taus, w0, p0, prior_weight=1.0)
    m_hat_full = np.stack([np.interp(t, ts, m_hat[i]) for i in range(12)], axis=1)
    w_eq = np.array([TEMPLATE_WEIGHTS[n] for n in _core.MUSCLE_NAMES])
    m, residual, feasible = static_activations(
        model, q, qd, tau_target, m_hat_full, dict(zip(_core.MUSCLE_NAMES, w_eq))
    )
    W, C, r2 = nmf(m[::step].T, n_synergies, seed)
    traps = [fit_trapezoid_times(ts, C[j]) for j in range(n_synergies)]
    if n_synergies == w0.shape[1]:
        order = match_roles(W, w0)  # the paper's numbering: S1 RA, S2 TA, S3 VAS+ES, S4 SOL
    else:
        order = np.argsort([p[0] for p in traps])  # otherwise in activation order
    W, traps = W[:, order], [traps[j] for j in order]
    W2, P2, _ = refit(model, ts, qs, qds, taus, W, traps, prior_weight=prior_weight)
    trapezoids = []
    for j in range(n_synergies):
        on, re_, pe, off = _trap_from(P2[j, :4])
        amp = P2[j, 4] * W2[:, j].max()
        trapezoids.append(dict(onset_s=on, rise_end_s=re_, plateau_end_s=pe, offset_s=off, amplitude=amp))
        if W2[:, j].max() > 0:
            W2[:, j] /= W2[:, j].max()
    return Fit(t, q, qd, qdd, inv.torque, tau_fb, m, W2, trapezoids)


def write_reference_csv(path: Path, t, q, qd) -> None:
    """The reference motion as models/reference_motion.csv."""
    cols = ["t_s"] + [f"q_{j}_rad" for j in JOINTS] + [f"qd_{j}_radps" for j in JOINTS]
    lines = [",".join(cols)]
    for i in range(len(t)):
        lines.append(",".join([f"{t[i]:.3f}"] + [f"{v:.9f}" for v in q[i]] + [f"{v:.9f}" for v in qd[i]]))
    path.write_text(
        "# reference sit-to-stand motion of the synstand reference subject (synstand.nominal)\n"
        + "\n".join(lines)
        + "\n"
    )


def write_refit_toml(path: Path, W: np.ndarray, trapezoids: list[dict], provenance: dict) -> None:
    """A fitted trapezoid set in the refit files' layout (6 decimals; the refit and the variants' sets)."""
    out = ["[provenance]"]
    for k, v in provenance.items():
        out.append(f"{k} = {v!r}" if not isinstance(v, str) else f'{k} = "{v}"')
    for j, tr in enumerate(trapezoids):
        weights = ", ".join(
            f"{name} = {W[i, j]:.6f}" for i, name in enumerate(_core.MUSCLE_NAMES) if W[i, j] > 1e-6
        )
        trap = ", ".join(
            f"{k} = {tr[k]:.6f}" for k in ("onset_s", "rise_end_s", "plateau_end_s", "offset_s", "amplitude")
        )
        out += ["", f"[[synergy]]  # S{j + 1}", f"weights = {{ {weights} }}", f"trapezoid = {{ {trap} }}"]
    path.write_text("\n".join(out) + "\n")


def update_hashes(model_toml: Path, names=("nominal_synergies.toml", "reference_motion.csv")) -> None:
    """Rewrite the sha256 of the named data files in a model TOML."""
    text = model_toml.read_text()
    for name in names:
        h = hashlib.sha256((model_toml.parent / name).read_bytes()).hexdigest()
        text = re.sub(r'(file = "%s"\nsha256 = )"[^"]*"' % re.escape(name), r'\g<1>"%s"' % h, text)
    model_toml.write_text(text)


def calibrated(
    start: Model, path: Path, start_name: str, seed: int, checkpoint: Path | None, threads: int = 2
) -> Path:
    """Steps 6b and 10: the calibration rule (default settings, `seed`) from `start`'s synergies,
    written to `path`; `checkpoint` is the search's state (resumed when it exists)."""
    settings = rule.Settings(seed=seed)
    res = rule.calibrate(start, settings, threads=threads, checkpoint=checkpoint)
    rule.write(path, start, res, settings, start_name)
    print(f"wrote {path} (the calibration rule from {start_name}, cost {res.cost:.2f})")
    return path


def extract_nominal(
    model_provisional: Model,
    path: Path,
    seed: int = 0,
    n_trials: int = 17,
    restarts: int = 10,
    motion: str = "reference",
    n_synergies: int | None = None,
    window_s: tuple[float, float] = extract.DEFAULT_WINDOW_S,
):
    """Steps 7–9: the reference subject from the provisional set → extraction → role numbering →
    the synergy file at `path`. Returns the extraction (`extract.TrialsExtraction`). `motion`:
    the subject's trials (`subject.generate`); `n_synergies`: N fixed instead of chosen (a
    diagnostic, docs/calibration.md H39); `window_s`: the extraction's window around seat-off
    (H42)."""
    with tempfile.TemporaryDirectory() as tmp:
        s = subject.generate(tmp, n_trials=n_trials, seed=seed, model=model_provisional, motion=motion)
        ex = extract.from_trials(
            s["trials"],
            model=model_provisional,
            restarts=restarts,
            seed=seed,
            n=n_synergies,
            window_s=window_s,
        )
        a = ex.analysis
        numbering = "activation order (N ≠ 4)"
        if a.n == len(TEMPLATE_SYNERGIES):
            w0, _ = template_synergies(ex.t_seat_off_model_s)
            order = match_roles(ex.W12, w0)
            a.W, a.C, a.trapezoids = a.W[:, order], a.C[:, order], [a.trapezoids[j] for j in order]
            ex.W12 = ex.W12[:, order]
            numbering = (
                "paper roles (cosine assignment to the template roles S1 RA, S2 TA, S3 "
                f"VAS+ES, S4 SOL); activation-order index {order.tolist()}"
            )
        extract.write_extraction(
            path,
            ex,
            extra_provenance={
                "generator": "tools.calibration.nominal steps 7-9: synstand extract of the "
                "reference subject (the start set of step 10, the calibration rule)",
                "ground_truth": "models/provisional_synergies.toml (tools.calibration.nominal step 6b)",
                "subject": {
                    "n_trials": n_trials,
                    "seed": seed,
                    "nmf_restarts": restarts,
                    "motion": motion,
                    "n_synergies": "chosen" if n_synergies is None else n_synergies,
                    "window_s": list(window_s),
                },
                "numbering": numbering,
                "refit": "none (the extracted set as extracted)",
                "command": "python -m tools.calibration.nominal --out models",
            },
        )
    return ex


def main(argv: list[str] | None = None) -> None:
    """The command line (see the module doc)."""
    ap = argparse.ArgumentParser(
        prog="python -m tools.calibration.nominal", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--out", default="models", help="folder of default.toml (written in place)")
    ap.add_argument("--synergies", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--trials", type=int, default=17, help="reference subject trials for the extraction")
    ap.add_argument("--restarts", type=int, default=10, help="NMF restarts of the extraction")
    ap.add_argument(
        "--checkpoint",
        type=Path,
        default=None,
        help="folder of the calibration rule's search states (steps 6b and 10: truth*.ckpt, "
        "nominal*.ckpt); existing ones are resumed",
    )
    ap.add_argument(
        "--rederive",
        action="store_true",
        help="also re-derive the fixed inputs (reference motion, torque-aware refit, variant "
        "sets: steps 1–6); "
        "sensitive to last-bit changes of the engine, check Fig. 8 afterwards",
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    model = Model.from_toml(out / "default.toml")
    if args.rederive:
        fit = derive(model, args.synergies, args.seed)
        write_reference_csv(out / "reference_motion.csv", fit.t, fit.q, fit.qd)
        prov = {
            "generator": "synstand.nominal (provisional set: static optimisation → NMF → "
            "trapezoids → torque-aware refit)",
            "role": "torque-aware refit (steps 1-6); the reference subject's ground truth is "
            "the calibration rule from it (step 6b, provisional_synergies.toml)",
            "source": "reference subject motion (synthetic; not the paper's recordings)",
            "n_synergies": args.synergies,
            "seed": args.seed,
            "impedance_form": dict(model.choices())["impedance.form"],
        }
        write_refit_toml(out / "torque_refit_synergies.toml", fit.W, fit.trapezoids, prov)
        update_hashes(out / "default.toml", ("reference_motion.csv",))
        print(f"wrote {out / 'reference_motion.csv'} and {out / 'torque_refit_synergies.toml'}")
    if args.rederive:  # default.toml's hash of the new reference motion: load it again
        model = Model.from_toml(out / "default.toml")
    ckpt = args.checkpoint
    if ckpt is not None:
        ckpt.mkdir(parents=True, exist_ok=True)
    # Step 6b: the reference subject's ground truth, by the rule from the torque-aware refit.
    truth = calibrated(
        model.with_synergies(out / "torque_refit_synergies.toml"),
        out / "provisional_synergies.toml",
        "models/torque_refit_synergies.toml",
        args.seed,
        ckpt / "truth.ckpt" if ckpt else None,
    )
    # Steps 7–9: the reference subject generated from the truth and extracted, on the default model.
    ex = extract_nominal(
        model.with_synergies(truth), out / "extracted_synergies.toml", args.seed, args.trials, args.restarts
    )
    r2 = {k: round(float(v.mean()), 4) for k, v in ex.analysis.r2.items()}
    print(
        f"wrote {out / 'extracted_synergies.toml'} (extracted from the reference subject: N = "
        f"{ex.analysis.n}, mean R² by N {r2})"
    )
    # Step 10: the rule again, from the extracted set: the default model's nominal set.
    calibrated(
        model.with_synergies(out / "extracted_synergies.toml"),
        out / "nominal_synergies.toml",
        "models/extracted_synergies.toml",
        args.seed,
        ckpt / "nominal.ckpt" if ckpt else None,
    )
    update_hashes(out / "default.toml")
    if args.rederive:
        rederive_variants(out, fit, prov, args.synergies, args.seed)


def rederive_variants(out: Path, fit: Fit, prov: dict, n_synergies: int, seed: int) -> None:
    """Variants with another impedance get their own synergies, fitted with that impedance in
    the loop, on the same reference motion (provisional-type derivation, steps 1–6)."""
    for variant_file, synergy_file in VARIANT_SYNERGIES.items():
        update_hashes(out / variant_file, (synergy_file,))  # the variant loads with its old set
        variant = Model.from_toml(out / variant_file)
        vfit = derive(variant, n_synergies, seed, reference=(fit.t, fit.q, fit.qd, fit.qdd))
        prov["impedance_form"] = dict(variant.choices())["impedance.form"]
        prov["role"] = "the variant's nominal set (derived in closed loop with its impedance; steps 1–6)"
        write_refit_toml(out / synergy_file, vfit.W, vfit.trapezoids, prov)
        update_hashes(out / variant_file, (synergy_file,))
        print(f"wrote {out / synergy_file}")


if __name__ == "__main__":
    main()
