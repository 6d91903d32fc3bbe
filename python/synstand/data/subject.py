# Over 400 lines: one generator (`generate`) and the ground-truth helpers it needs.
"""The reference subject (DESIGN.md): synthetic sit-to-stand trials written as C3D files.

**Synthetic.** These trials are built from a model and from known ("ground-truth") synergies. Running
the pipeline on them shows that it recovers what was put in; it does not confirm the paper's
physiology.

Each trial (`generate`):

- **Motion**: the model's reference motion (`Model.reference()`, read at run time), played at a
  trial speed s ~ 1 + N(0, `speed_sd`) (clipped to ±3 sd) about its seat-off, preceded by
  0.5–0.8 s of extra quiet sitting (uniform) and followed by ≥ 0.6 s of quiet standing, with a
  smooth extra hip/trunk flexion of amplitude N(0, `lean_sd`) rad (hip) and half that (trunk) during
  the movement (zero at its start and end). q, q̇, q̈ from a cubic spline at 1 kHz.
- **Markers** at 200 Hz: ankle, knee, hip, lumbar, shoulder (on the HAT line at 80 % of its length),
  head (at the head top) from `Model.joint_positions`, placed in a lab frame (forward = +X,
  up = +Z, ankle at X = 0.5 m, lateral Y = 0.2 m), Gaussian noise `marker_noise_m` per coordinate.
- **Force plates** at 1 kHz (analog channels, force on the body, forward and up): the seat plate
  = the chair force and the feet plate = the floor reaction of `Model.inverse_dynamics`, plus
  Gaussian noise `plate_noise_n`.
- **Ground-truth activations**: the synergy drive m_syn(t) = Σ_j α_ij w_j c_j(t_ref(t) − δ_ij), clipped
  to [0, 1], with per-trial amplitude α_ij ~ 1 + N(0, `amplitude_sd`) and onset jitter
  δ_ij ~ N(0, `onset_sd_s`), from the model's synergies (`Model.synergies()`) or from a set given as
  (W, patterns). For the default model the CLI, `synstand reproduce` and
  `tools/calibration/nominal.py` pass `provisional_model()`: the truth is
  `models/provisional_synergies.toml`, because the default model's own nominal set is extracted
  from this subject. With `torque_consistent` (default) the muscles' true activations are the
  eq. (15) projection of the drive onto the motion's joint torques (the nearest activations, all muscles
  weighted 1, that produce the torques the motion needs less what the model's closed loop adds
  along it, `inverse.closed_loop_torque`, unless `closed_loop=False`); else the drive itself.
- **Closed-loop trials** (`motion="simulated"`, docs/calibration.md H39): instead of the
  reference motion, each trial is the model's own closed-loop run to its horizon with the
  trial's α_ij and δ_ij on its set's scales and shifts (no speed, lean or pad draw; trial time =
  simulation time), redrawn until it stands and stays up (at most `MAX_ATTEMPTS` draws), cut
  `STANDING_TAIL_S` after the movement ends. q, q̇, q̈ are the run's; the muscles' activations
  are the run's (the drive until success, then faded into the stance tone), projected as above.
- **EMG** at 1 kHz for the 11 surface muscles (IL is deep: not recorded): gain_i · (m_i(t) · n(t) +
  `baseline_noise` · n_b(t)) with n a unit-RMS 30–250 Hz band-limited Gaussian carrier, n_b white,
  gain_i ∈ [0.2, 1.0] mV; with probability `artefact_prob` per channel a motion artefact (two
  cycles of a 2–4 Hz sine under a Hann window, 3× gain: mostly removed by the 20 Hz high-pass) and
  with the same probability 1–3 electrical spikes (1 ms, 15× gain).
  The envelope at full activation (an emulated MVC trial, same chain) is written to the mapping's
  [mvc] table.

Files in `out`: trial_01.c3d … , `mapping.toml` (labels, rates, MVC), `ground_truth.npz` (per trial:
time, m_syn, m_true, seat-off, speed, α, δ; W) and `ground_truth_synergies.toml` (the true synergy
set in the synergy-file format, simulation time). Same seed → identical files.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from scipy import signal
from scipy.interpolate import CubicSpline

from synstand import _core
from synstand._core import MUSCLE_NAMES
from synstand.data import c3d, inverse
from synstand.data import emg as emg_mod
from synstand.data.patterns import trapezoid
from synstand.data.synergy_file import write_synergy_toml
from synstand.model import MODELS_DIR, Model

MARKER_RATE_HZ = 200.0
ANALOG_RATE_HZ = 1000.0
LAB_ORIGIN = (0.5, 0.2)  # ankle at X = 0.5 m forward, Y = 0.2 m lateral
SYNTHETIC_NOTE = (
    "synthetic reference subject: trials built from known synergies; recovering them shows the pipeline "
    "recovers what was put in, not the paper's physiology"
)


#: The reference subject's ground truth for the default model: the set that
#: `python -m tools.calibration.nominal` derives by the calibration rule from the torque-aware
#: refit of the reference motion (static optimisation → NMF → trapezoids → refit → the rule; no
#: hand edit, docs/calibration.md H33). The default model's own nominal set is calibrated from the
#: set *extracted* from trials generated with this one, so the truth never depends on the file it
#: regenerates.
PROVISIONAL_SYNERGIES = MODELS_DIR / "provisional_synergies.toml"


def provisional_model(model: Model | None = None) -> Model:
    """`model` (default: the default model) driven by the provisional set (the subject's ground
    truth), as embedded in the core: no source tree needed."""
    base = Model.default() if model is None else model
    return Model(
        base.core.with_synergy_toml(
            _core.embedded_file(PROVISIONAL_SYNERGIES.name), PROVISIONAL_SYNERGIES.name
        )
    )


@dataclass(frozen=True)
class Variability:
    """Trial-to-trial variability and sensor noise of the reference subject."""

    speed_sd: float = 0.05
    lean_sd: float = 0.03  # rad, extra hip flexion during the movement (trunk: half)
    amplitude_sd: float = 0.08
    onset_sd_s: float = 0.015
    marker_noise_m: float = 0.0005
    plate_noise_n: float = 2.0
    baseline_noise: float = 0.01  # fraction of full activation (MVC)
    artefact_prob: float = 0.1


def _pattern_fn(p: Mapping[str, Any]):
    if "onset_s" in p:
        args = (p["onset_s"], p["rise_end_s"], p["plateau_end_s"], p["offset_s"], p["amplitude"])
        return lambda t: trapezoid(t, *args)
    t0, dt, v = float(p["t0_s"]), float(p["dt_s"]), np.asarray(p["values"], float)
    tv = t0 + dt * np.arange(len(v))
    return lambda t: np.interp(t, tv, v, left=0.0, right=0.0)


def model_synergies(model: Model) -> tuple[np.ndarray, list[dict]]:
    """(W (12 × N), patterns) of a model's synergy set, with its onset shifts and scales folded in."""
    syn = model.synergies()
    w = np.stack([np.asarray(s["weights"], float) for s in syn], axis=1)
    pats = []
    for s in syn:
        d, a = float(s["onset_shift_s"]), float(s["amplitude_scale"])
        if s["kind"] == "trapezoid":
            on, re, pe, of, amp = s["trapezoid"]
            pats.append(
                dict(
                    onset_s=on + d,
                    rise_end_s=re + d,
                    plateau_end_s=pe + d,
                    offset_s=of + d,
                    amplitude=amp * a,
                )
            )
        else:
            pats.append(
                dict(t0_s=float(s["t0_s"]) + d, dt_s=float(s["dt_s"]), values=np.asarray(s["values"]) * a)
            )
    return w, pats


_GROUPS = {
    3: [
        {"RA": 1.0, "TA": 0.8, "IL": 0.5},
        {"VAS": 1.0, "ES": 0.8, "GMA": 0.6, "BFL": 0.4},
        {"SOL": 1.0, "GAS": 0.6, "LD": 0.3},
    ],
    4: [
        {"RA": 1.0, "IL": 0.5, "RF": 0.3},
        {"TA": 1.0, "BFS": 0.3},
        {"VAS": 1.0, "ES": 0.8, "GMA": 0.6, "BFL": 0.4},
        {"SOL": 1.0, "GAS": 0.6, "LD": 0.3},
    ],
    5: [
        {"RA": 1.0, "IL": 0.5},
        {"TA": 1.0, "BFS": 0.3},
        {"VAS": 1.0, "RF": 0.5},
        {"ES": 1.0, "GMA": 0.7, "BFL": 0.5, "LD": 0.3},
        {"SOL": 1.0, "GAS": 0.6},
    ],
}


def constructed_synergies(n: int, t_seat_off_s: float) -> tuple[np.ndarray, list[dict]]:
    """A constructed ground-truth set of n ∈ {3, 4, 5} synergies (for recovery tests): distinct
    muscle groups shaped on the paper's roles, trapezoids activated in order around seat-off
    (`t_seat_off_s`, simulation time), amplitudes 0.35–0.5. Not derived from the model: its drive is
    not torque-consistent with any motion (use `torque_consistent=False`)."""
    if n not in _GROUPS:
        raise ValueError(f"constructed_synergies: n = {n}, available {sorted(_GROUPS)}")
    w = np.zeros((12, n))
    for j, g in enumerate(_GROUPS[n]):
        for mu, v in g.items():
            w[MUSCLE_NAMES.index(mu), j] = v
    starts = np.linspace(-0.85, 0.35, n)
    pats = []
    for j, s0 in enumerate(starts):
        on = t_seat_off_s + s0
        pats.append(
            dict(
                onset_s=on,
                rise_end_s=on + 0.15,
                plateau_end_s=on + 0.4,
                offset_s=on + 0.6,
                amplitude=0.5 - 0.15 * j / max(n - 1, 1),
            )
        )
    return w, pats


def shape_report(model: Model) -> dict[str, float]:
    """The reference motion's shape against docs/model.md's literature ranges (read at run time).

    Moments per leg are half the model's lumped ankle/knee/hip torques (needed, with the chair),
    divided by the body mass (the segments' plus the fixed feet)."""
    r = model.reference()
    t, q, qd = np.asarray(r["t"]), np.asarray(r["q"]), np.asarray(r["qd"])
    qdd = np.gradient(qd, t, axis=0)
    idd = model.inverse_dynamics(q, qd, qdd)
    mass = sum(sg.mass_kg for sg in model.segments) + (
        model.get("body.feet_mass_kg") if _has(model, "body.feet_mass_kg") else 0.0
    )
    bw = mass * model.gravity_mps2
    t0, t1 = _movement_span(t, qd)
    so = inverse.reference_seat_off(model)
    com = model.com(q)
    vy = np.gradient(com[:, 1], t)
    per_leg = np.abs(idd.torque[:, :3]).max(axis=0) / 2.0 / mass
    return {
        "movement_s": t1 - t0,
        "seat_off_pct_of_movement": 100 * (so - t0) / (t1 - t0),
        "start_knee_deg": float(np.degrees(q[0, 1])),
        "start_hip_deg": float(np.degrees(q[0, 2])),
        "peak_hip_flexion_deg": float(np.degrees(q[:, 2].max())),
        "peak_dorsiflexion_deg": float(np.degrees(q[:, 0].max())),
        "final_com_x_m": float(com[-1, 0]),
        "peak_moment_ankle_nm_per_kg_leg": float(per_leg[0]),
        "peak_moment_knee_nm_per_kg_leg": float(per_leg[1]),
        "peak_moment_hip_nm_per_kg_leg": float(per_leg[2]),
        "peak_foot_reaction_bw": float(idd.force_floor[:, 1].max() / bw),
        "peak_vertical_com_speed_mps": float(vy.max()),
    }


#: docs/model.md §5: literature ranges for `shape_report`'s numbers.
SHAPE_RANGES = {
    "movement_s": (1.7, 2.3),
    "seat_off_pct_of_movement": (35.0, 45.0),
    "start_knee_deg": (90.0, 100.0),
    "start_hip_deg": (85.0, 95.0),
    "peak_hip_flexion_deg": (100.0, 115.0),
    "peak_dorsiflexion_deg": (15.0, 25.0),
    "final_com_x_m": (0.04, 0.06),
    "peak_moment_ankle_nm_per_kg_leg": (0.2, 0.5),
    "peak_moment_knee_nm_per_kg_leg": (0.8, 1.2),
    "peak_moment_hip_nm_per_kg_leg": (0.8, 1.1),
    "peak_foot_reaction_bw": (1.1, 1.3),
    "peak_vertical_com_speed_mps": (0.5, 0.8),
}


def _has(model: Model, key: str) -> bool:
    try:
        model.get(key)
        return True
    except Exception:
        return False


def _movement_span(t: np.ndarray, qd: np.ndarray) -> tuple[float, float]:
    speed = np.abs(qd).max(axis=1)
    moving = np.flatnonzero(speed > 0.02 * speed.max())
    return float(t[moving[0]]), float(t[moving[-1]])


def _carrier(rng: np.random.Generator, n: int, fs: float) -> np.ndarray:
    sos = signal.butter(4, (30.0, 250.0), btype="bandpass", fs=fs, output="sos")
    x = signal.sosfilt(sos, rng.standard_normal(n + 2000))[2000:]
    return x / np.sqrt(np.mean(x * x))


def mvc_envelope(seed: int = 12345, seconds: float = 5.0) -> float:
    """Mean envelope of the EMG model at full activation (gain 1) through the pipeline's EMG chain."""
    rng = np.random.default_rng(seed)
    n = int(seconds * ANALOG_RATE_HZ)
    x = _carrier(rng, n, ANALOG_RATE_HZ)
    env = emg_mod.envelope(x, ANALOG_RATE_HZ)
    return float(np.mean(env[500:-500]))


#: `generate`'s trial motions: the model's reference motion re-timed and bent, or the model's own
#: closed-loop runs (docs/calibration.md H39).
MOTIONS = ("reference", "simulated")
#: Closed-loop trials: draws of (α, δ) tried per trial before the subject is declared unable to stand.
MAX_ATTEMPTS = 20
#: Closed-loop trials end this long after the movement ends (quiet standing), as the reference's.
STANDING_TAIL_S = 0.6


def _reference_trial(rng, var, n_syn, t_ref, cs_ref, t_so_ref, mv0, mv1):
    """One trial on the reference motion: (τ, q, q̇, q̈, t_ref(τ), speed, pad, lean, α, δ)."""
    per = int(ANALOG_RATE_HZ / MARKER_RATE_HZ)
    speed = float(
        np.clip(1.0 + var.speed_sd * rng.standard_normal(), 1 - 3 * var.speed_sd, 1 + 3 * var.speed_sd)
    )
    pad = float(rng.uniform(0.5, 0.8))
    lean = float(var.lean_sd * rng.standard_normal())
    alpha = 1.0 + var.amplitude_sd * rng.standard_normal(n_syn)
    delta = var.onset_sd_s * rng.standard_normal(n_syn)
    # Trial time τ (starts at 0, seated) → reference time: t_ref = t_so_ref + (τ − τ_so)·speed.
    tau_so = pad + t_so_ref / speed
    duration = tau_so + max((mv1 - t_so_ref) / speed + 0.6, 1.6)
    n_frames = int(np.ceil(duration * MARKER_RATE_HZ))
    tau = np.arange(n_frames * per) / ANALOG_RATE_HZ
    tr = t_so_ref + (tau - tau_so) * speed
    trc = np.clip(tr, t_ref[0], t_ref[-1])
    inside = (tr > t_ref[0]) & (tr < t_ref[-1])
    q = cs_ref(trc)
    qd = np.where(inside[:, None], cs_ref(trc, 1) * speed, 0.0)
    qdd = np.where(inside[:, None], cs_ref(trc, 2) * speed**2, 0.0)
    # Extra flexion hump over the movement span (smooth, zero velocity at both ends).
    u = np.clip((tr - mv0) / (mv1 - mv0), 0.0, 1.0)
    hump = np.sin(np.pi * u) ** 2
    dh = 2 * np.sin(np.pi * u) * np.cos(np.pi * u) * np.pi / (mv1 - mv0) * speed * ((u > 0) & (u < 1))
    ddh = 2 * np.pi**2 * np.cos(2 * np.pi * u) / (mv1 - mv0) ** 2 * speed**2 * ((u > 0) & (u < 1))
    shape = np.array([0.0, 0.0, 1.0, 0.5]) * lean
    return (
        tau,
        q + hump[:, None] * shape,
        qd + dh[:, None] * shape,
        qdd + ddh[:, None] * shape,
        tr,
        speed,
        pad,
        lean,
        alpha,
        delta,
    )


def _simulated_trial(model: Model, rng, var, n_syn: int):
    """One trial that is the model's own closed-loop run with per-trial α_j ~ 1 + N(0, amplitude_sd)
    and δ_j ~ N(0, onset_sd_s) on top of its set's own scales and shifts: (τ, q, q̇, q̈, t_sim(τ), c,
    the run's muscle activations (12, T), α, δ, attempts). A draw that does not stand and stay up
    to the model's horizon is redrawn, as a lab repeats a failed trial; the trial ends
    `STANDING_TAIL_S` after the movement ends."""
    syn = model.synergies()
    shift0 = np.array([float(s["onset_shift_s"]) for s in syn])
    scale0 = np.array([float(s["amplitude_scale"]) for s in syn])
    per = int(ANALOG_RATE_HZ / MARKER_RATE_HZ)
    for attempt in range(1, MAX_ATTEMPTS + 1):
        alpha = 1.0 + var.amplitude_sd * rng.standard_normal(n_syn)
        delta = var.onset_sd_s * rng.standard_normal(n_syn)
        # the core's run (the data layer sits below synstand.simulate): the model's own horizon
        traj, outcome = _core.simulate(
            model.core,
            [float(x) for x in shift0 + delta],
            [float(x) for x in scale0 * alpha],
            model.get("simulation.duration_s"),
            True,
        )
        if outcome["label"] == "stood_up" and outcome["stays_up"]:
            break
    else:
        raise ValueError(
            f"motion = 'simulated': model '{model.name}' did not stand and stay up in {MAX_ATTEMPTS} "
            f"draws of its synergies' variability (amplitude_sd {var.amplitude_sd}, onset_sd_s "
            f"{var.onset_sd_s}); only a model that stands can be a subject"
        )
    assert traj is not None  # recorded: the last argument of _core.simulate
    t = np.asarray(traj["t"])
    if abs(float(t[1] - t[0]) - 1.0 / ANALOG_RATE_HZ) > 1e-12:
        raise ValueError(
            f"motion = 'simulated': the model records every {t[1] - t[0]} s; trials need "
            f"{1.0 / ANALOG_RATE_HZ} s (simulation.dt_s)"
        )
    qd = np.asarray(traj["qd"])
    _, t_end = _movement_span(t, qd)
    n = min(int(np.ceil((t_end + STANDING_TAIL_S) * MARKER_RATE_HZ)) * per, len(t) // per * per)
    return (
        t[:n] - t[0],
        np.asarray(traj["q"])[:n],
        qd[:n],
        np.asarray(traj["qdd"])[:n],
        t[:n],
        np.asarray(traj["synergy_activation"])[:n].T,
        np.asarray(traj["activation"])[:n].T,
        alpha,
        delta,
        attempt,
    )


def generate(
    out: str | Path,
    n_trials: int = 17,
    seed: int = 0,
    model: Model | None = None,
    synergies: tuple[np.ndarray, Sequence[Mapping[str, Any]]] | None = None,
    variability: Variability = Variability(),
    torque_consistent: bool = True,
    closed_loop: bool = True,
    progress: Any | None = None,
    motion: str = "reference",
) -> dict[str, Any]:
    """Write `n_trials` synthetic trials (C3D), the mapping and the ground truth into `out`.

    Returns a summary dict (paths, seat-off times, the true W; for `motion="simulated"` the
    attempts per trial). See the module doc."""
    if motion not in MOTIONS:
        raise ValueError(f"motion = {motion!r}: expected one of {', '.join(MOTIONS)}")
    model = Model.default() if model is None else model
    if motion == "simulated" and synergies is not None:
        raise ValueError(
            "synergies: with motion = 'simulated' the trials are the model's own closed-loop runs, so "
            "the ground truth is the model's synergy set; pass a model carrying the set instead"
        )
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    var = variability
    w_true, pats = (
        model_synergies(model)
        if synergies is None
        else (np.asarray(synergies[0], float), [dict(p) for p in synergies[1]])
    )
    if w_true.shape[0] != 12 or w_true.shape[1] != len(pats):
        raise ValueError(f"synergies: W must be (12, N) with N patterns, got {w_true.shape} and {len(pats)}")
    fns = [_pattern_fn(p) for p in pats]
    ref = model.reference()
    t_ref, q_ref = np.asarray(ref["t"]), np.asarray(ref["q"])
    cs_ref = CubicSpline(t_ref, q_ref, axis=0)
    t_so_ref = inverse.reference_seat_off(model)
    mv0, mv1 = _movement_span(t_ref, np.asarray(ref["qd"]))
    segs = model.segments
    hat_len = segs[3].length_m
    mapping = c3d.load_mapping(None)
    mvc_unit = mvc_envelope()
    gains = rng.uniform(0.2e-3, 1.0e-3, size=12)
    mapping["mvc"] = {
        m: float(gains[i] * mvc_unit) for i, m in enumerate(MUSCLE_NAMES) if m in mapping["emg"]
    }
    mapping["rates"] = {"markers_hz": MARKER_RATE_HZ, "analog_hz": ANALOG_RATE_HZ}
    c3d.write_mapping(out / "mapping.toml", mapping)

    per = int(ANALOG_RATE_HZ / MARKER_RATE_HZ)
    truth: dict[str, Any] = {
        "W": w_true,
        "muscles": np.array(MUSCLE_NAMES),
        "seed": seed,
        "t_seat_off_reference_s": t_so_ref,
        "motion": motion,
    }
    summary: dict[str, Any] = {"trials": [], "seat_off_s": [], "W": w_true, "attempts": []}
    for k in range(n_trials):
        if motion == "simulated":
            tau, q, qd, qdd, tr, c, act, alpha, delta, attempts = _simulated_trial(model, rng, var, len(pats))
            speed, pad, lean = 1.0, 0.0, 0.0
            summary["attempts"].append(attempts)
            idd = model.inverse_dynamics(q, qd, qdd)
        else:
            tau, q, qd, qdd, tr, speed, pad, lean, alpha, delta = _reference_trial(
                rng, var, len(pats), t_ref, cs_ref, t_so_ref, mv0, mv1
            )
            idd = model.inverse_dynamics(q, qd, qdd)
            c = np.stack([alpha[j] * fns[j](tr - delta[j]) for j in range(len(pats))])
        # Ground-truth activations: the synergy drive; the muscles' own are the drive, or in a
        # closed-loop trial the run's activations (after success the hand-over fades the drive
        # into the stance tone).
        m_syn = np.clip(w_true @ c, 0.0, 1.0)
        m_muscles = act if motion == "simulated" else m_syn
        if torque_consistent:
            extra = inverse.closed_loop_torque(model, tau, q, qd) if closed_loop else None
            sol = inverse.solve_activations(
                model, q, qd, qdd, m_muscles.T, measured=np.ones(12, bool), extra_torque=extra
            )
            m_true = sol.activation.T
        else:
            m_true = m_muscles
        # Markers (200 Hz) in the lab frame.
        jp = model.joint_positions(q[::per])
        ank, kne, hip, lum, top = (jp[:, i] for i in range(5))
        d_hat = (top - lum) / np.linalg.norm(top - lum, axis=1, keepdims=True)
        mk = {
            "ankle": ank,
            "knee": kne,
            "hip": hip,
            "lumbar": lum,
            "shoulder": lum + 0.8 * hat_len * d_hat,
            "head": top,
        }
        mk = {
            r: x + np.array([LAB_ORIGIN[0], 0.0]) + var.marker_noise_m * rng.standard_normal(x.shape)
            for r, x in mk.items()
        }
        # Force plates (1 kHz), force on the body.
        plates = {
            "seat": idd.force_chair + var.plate_noise_n * rng.standard_normal((len(tau), 2)),
            "feet": idd.force_floor + var.plate_noise_n * rng.standard_normal((len(tau), 2)),
        }
        # EMG.
        emg = {}
        for i, mu in enumerate(MUSCLE_NAMES):
            if mu not in mapping["emg"]:
                continue
            x = m_true[i] * _carrier(
                rng, len(tau), ANALOG_RATE_HZ
            ) + var.baseline_noise * rng.standard_normal(len(tau))
            if rng.random() < var.artefact_prob:
                f = rng.uniform(2.0, 4.0)
                t0 = rng.uniform(0.2, tau[-1] - 0.5)
                span = 2.0 / f  # two cycles under a Hann window: movement artefact, mostly below 10 Hz
                seg = (tau >= t0) & (tau < t0 + span)
                u = (tau[seg] - t0) / span
                x[seg] += 3.0 * np.sin(np.pi * u) ** 2 * np.sin(2 * np.pi * f * (tau[seg] - t0))
            if rng.random() < var.artefact_prob:
                for _ in range(int(rng.integers(1, 4))):
                    x[int(rng.integers(0, len(tau)))] += 15.0 * rng.choice([-1.0, 1.0])
            emg[mu] = gains[i] * x
        name = f"trial_{k + 1:02d}"
        meta = {"synthetic": "true", "note": SYNTHETIC_NOTE, "seed": str(seed), "trial": str(k + 1)}
        trial = c3d.Trial(name, MARKER_RATE_HZ, ANALOG_RATE_HZ, mk, emg, plates, {}, meta)
        c3d.write_trial(out / f"{name}.c3d", trial, mapping)
        i_so = np.flatnonzero(idd.force_chair[:, 1] <= 0)
        truth[f"{name}/t_s"] = tau
        truth[f"{name}/m_syn"] = m_syn.astype(np.float32)
        truth[f"{name}/m_true"] = m_true.astype(np.float32)
        truth[f"{name}/c"] = c.astype(np.float32)
        truth[f"{name}/seat_off_s"] = float(tau[i_so[i_so > 0][0]]) if len(i_so) else np.nan
        truth[f"{name}/speed"] = speed
        truth[f"{name}/alpha"] = alpha
        truth[f"{name}/delta_s"] = delta
        truth[f"{name}/lean_rad"] = lean
        if motion == "simulated":
            truth[f"{name}/attempts"] = summary["attempts"][-1]
        summary["trials"].append(out / f"{name}.c3d")
        summary["seat_off_s"].append(truth[f"{name}/seat_off_s"])
        if progress is not None:
            progress(k + 1, n_trials)
    np.savez_compressed(out / "ground_truth.npz", **truth)
    write_synergy_toml(
        out / "ground_truth_synergies.toml",
        w_true,
        pats,
        {
            "note": "ground truth of a synthetic reference subject (" + SYNTHETIC_NOTE + ")",
            "generator": "synstand.subject.generate",
            "seed": seed,
            "n_trials": n_trials,
            "torque_consistent": torque_consistent,
            "closed_loop": closed_loop,
            "motion": motion,
            "model": model.name,
            "model_sources": {f: h for f, h in model.sources},
            "variability": {k: float(v) for k, v in var.__dict__.items()},
            "reference_shape": {k: round(v, 4) for k, v in shape_report(model).items()},
        },
    )
    return summary
