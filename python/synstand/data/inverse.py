"""Inverse dynamics and the activation optimisation of eq. (15) (docs/model.md §5 steps 1–2), plus
`prepare`: trials → aligned kinematics, EMG targets, joint torques and activations on one grid.

Eq. (15), per frame:  min Σ_i w_i (m_i − m̂_i)²  s.t.  B m + τ_PE = τ_needed − τ_extra,  0 ≤ m ≤ 1,
solved exactly in Rust (`synstand._core.solve_activation_frames`, dual semismooth Newton; where
no m in the box meets the torques it returns the least violation and flags the frame).

- τ_needed: the Rust model's full inverse dynamics (`Model.inverse_dynamics`: rigid body, joint
  resistance, chair), i.e. the torque the actuators must supply.
- τ_extra: optional torques supplied along the motion by something other than the muscles (e.g.
  the closed loop's feedback/impedance torques, when the synergies are to be derived for the
  closed-loop model); default none: the muscles supply everything.
- m̂: the normalised EMG envelopes, clipped to [0, 1]; weight 1 (`emg_weight`).
- Muscles without EMG (IL: deep; or any muscle a lab did not record) are **regularised**: target
  `unmeasured_target` (0) with weight `unmeasured_weight` (0.1), i.e. a small ridge penalty
  0.1·m², so they take the share of the torque the recorded muscles do not explain.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from synstand import _core
from synstand._core import MUSCLE_NAMES
from synstand.data import emg as emg_mod
from synstand.data import kinematics as kin
from synstand.data.c3d import Trial
from synstand.model import Model

EMG_WEIGHT = 1.0
UNMEASURED_WEIGHT = 0.1
UNMEASURED_TARGET = 0.0
RESIDUAL_TOL_NM = 1e-6


@dataclass
class Activations:
    """Eq. (15) over frames: activations, residuals, feasibility and the inverse dynamics."""

    activation: np.ndarray  # (T, 12)
    residual: np.ndarray  # (T, 4) N·m, B m + τ_PE − (τ_needed − τ_extra)
    feasible: np.ndarray  # (T,) bool
    torque: np.ndarray  # (T, 4) N·m needed (inverse dynamics)
    force_chair: np.ndarray  # (T, 2) N
    force_floor: np.ndarray  # (T, 2) N

    @property
    def max_residual_feasible_nm(self) -> float:
        """Largest |residual| over the feasible frames, N·m."""
        r = np.abs(self.residual[self.feasible])
        return float(r.max()) if r.size else 0.0

    @property
    def n_infeasible(self) -> int:
        """Number of frames where no activation in [0, 1] meets the torques."""
        return int((~self.feasible).sum())


def inverse_dynamics(model: Model, q: Any, qd: Any, qdd: Any):
    """Joint torques needed, chair and floor forces (the Rust model's full inverse dynamics)."""
    return model.inverse_dynamics(q, qd, qdd)


def solve_activations(
    model: Model,
    q: Any,
    qd: Any,
    qdd: Any,
    target: Any,
    measured: Sequence[bool] | np.ndarray | None = None,
    extra_torque: Any | None = None,
    emg_weight: float = EMG_WEIGHT,
    unmeasured_weight: float = UNMEASURED_WEIGHT,
    unmeasured_target: float = UNMEASURED_TARGET,
) -> Activations:
    """Eq. (15) over frames (see the module doc). `target` (T, 12): m̂ (ignored where not measured);
    `measured` (12,): which muscles have EMG (default: all but IL)."""
    q = np.ascontiguousarray(q, float)
    qd = np.ascontiguousarray(qd, float)
    qdd = np.ascontiguousarray(qdd, float)
    tg = np.array(target, dtype=float)
    if tg.shape != (len(q), 12):
        raise ValueError(f"target: expected shape ({len(q)}, 12), got {tg.shape}")
    meas = np.array([m != "IL" for m in MUSCLE_NAMES]) if measured is None else np.asarray(measured, bool)
    idd = model.inverse_dynamics(q, qd, qdd)
    bmap, tpe = model.muscle_torque_map(q, qd)
    b = idd.torque - tpe
    if extra_torque is not None:
        b = b - np.asarray(extra_torque, float)
    tg[:, ~meas] = unmeasured_target
    tg = np.clip(np.nan_to_num(tg, nan=unmeasured_target), 0.0, 1.0)
    w = np.where(meas, emg_weight, unmeasured_weight).astype(float)
    lo, hi = np.zeros(12), np.ones(12)
    m, res, feas = _core.solve_activation_frames(
        np.ascontiguousarray(bmap), np.ascontiguousarray(b), np.ascontiguousarray(tg), w, lo, hi
    )
    return Activations(m, res, feas, idd.torque, idd.force_chair, idd.force_floor)


JOINTS = ("ankle", "knee", "hip", "trunk")


def closed_loop_torque(model: Model, t: Any, q: Any, qd: Any) -> np.ndarray:
    """Torque (T, 4) the model's closed loop adds when the body follows (q, q̇) exactly, to be
    counted as τ_extra when synergies are derived for the closed-loop model (issue 2, docs/model.md):

    - intrinsic impedance, form `own_posture`: τ = −K (θ − θ_slow) − B θ̇, with θ_slow the posture
      low-passed with time constant T (θ̇_slow = (θ − θ_slow)/T, started at θ(t0), integrated exactly
      for θ linear between samples); form `reference` or `none`: 0 (no deviation from the reference);
    - delayed postural control: 0 (no tracking error along the reference).
    Mirrors `synstand-core/src/impedance.rs`."""
    t = np.asarray(t, float)
    q = np.asarray(q, float)
    qd = np.asarray(qd, float)
    form = dict(model.choices()).get("impedance.form", "none")
    if form != "own_posture":
        return np.zeros_like(q)
    k = np.array([model.get(f"impedance.stiffness_nm_per_rad.{j}") for j in JOINTS])
    b = np.array([model.get(f"impedance.damping_nms_per_rad.{j}") for j in JOINTS])
    tc = model.get("impedance.posture_time_constant_s")
    slow = np.empty_like(q)
    slow[0] = q[0]
    for i in range(1, len(t)):
        h = t[i] - t[i - 1]
        a = np.exp(-h / tc)
        dq = (q[i] - q[i - 1]) / h
        slow[i] = q[i] - dq * tc + (slow[i - 1] - q[i - 1] + dq * tc) * a
    return -k * (q - slow) - b * qd


def postural_torque_along(model: Model, t_sim: Any, q: Any, qd: Any) -> np.ndarray:
    """The paper's delayed PID (eqs. (13)–(14), `postural.rs`) replayed along a measured motion
    (T, 4 N·m): T_p = clip(K_P Δq + K_D Δq̇_f, τ_min, τ_max), Δx(t) = x̂(t − λ) − x(t − λ), with x̂
    the model's reference motion at simulation time `t_sim` (cubic Hermite, held outside it, as
    `reference.rs`), the error before the first sample held, Δq̇ low-passed at
    `postural.derivative_filter_hz` (first order, from 0, exact for a hold between samples), and
    the coupled gains K = I(θ_d)·(ω_c² cos φ, ω_c sin φ)·scale when `postural.inertia_gains` (else
    per joint). The integral term is not replayed (every K_I is 0 in the bundled models; a
    non-zero one is refused). Once the stance stage engages — the first sample whose CoM is at η
    over the feet, plus `stance.engage_delay_s` — the PID ramps out with the stance stage's
    `feedback_ramp_time_constant_s` (at once when 0); the stance stage's own command is not
    replayed (its prediction needs the motor commands). Docs/calibration.md H41."""
    t = np.asarray(t_sim, float)
    q = np.asarray(q, float)
    qd = np.asarray(qd, float)
    out = np.zeros_like(q)
    if not model.get("postural.enabled"):
        return out
    ki = [model.get(f"postural.ki_nm_per_rad_s.{j}") for j in JOINTS]
    if any(k != 0.0 for k in ki):
        raise ValueError(f"postural.ki_nm_per_rad_s = {ki}: the replay has no integral term (allowed: 0)")
    ref = model.reference()
    spline = CubicHermiteSpline(ref["t"], ref["q"], ref["qd"], axis=0)
    tc = np.clip(t, ref["t"][0], ref["t"][-1])
    inside = (t > ref["t"][0]) & (t < ref["t"][-1])
    eq = spline(tc) - q
    eqd = np.where(inside[:, None], spline(tc, 1), 0.0) - qd
    lam = model.get("postural.delay_s")
    td = t - lam
    dq = np.stack([np.interp(td, t, eq[:, j]) for j in range(4)], axis=1)
    dqd = np.stack([np.interp(td, t, eqd[:, j]) for j in range(4)], axis=1)
    f_hz = model.get("postural.derivative_filter_hz")
    if f_hz > 0.0:
        wc = 2.0 * np.pi * f_hz
        filt = np.zeros_like(dqd)
        for i in range(1, len(t)):
            a = np.exp(-wc * (t[i] - t[i - 1]))
            filt[i] = dqd[i - 1] + (filt[i - 1] - dqd[i - 1]) * a
        dqd = filt
    if model.get("postural.inertia_gains"):
        design = np.array([model.get(f"postural.design_posture_rad.{j}") for j in JOINTS])
        inertia = model.mass_matrix(design)
        scale = model.get("postural.coupled_gain_scale")
        w, lead = model.get("postural.crossover_radps"), np.radians(model.get("postural.lead_deg"))
        raw = dq @ (inertia * scale * w * w * np.cos(lead)).T + dqd @ (inertia * scale * w * np.sin(lead)).T
    else:
        kp = np.array([model.get(f"postural.kp_nm_per_rad.{j}") for j in JOINTS])
        kd = np.array([model.get(f"postural.kd_nms_per_rad.{j}") for j in JOINTS])
        raw = kp * dq + kd * dqd
    tau = np.clip(raw, model.get("postural.torque_min_nm"), model.get("postural.torque_max_nm"))
    if model.get("stance.enabled"):
        com = model.com(q)
        eta = model.get("outcome.height_threshold_m")
        lo, hi = model.get("outcome.support_x_min_m"), model.get("outcome.support_x_max_m")
        up = np.flatnonzero((com[:, 1] >= eta) & (com[:, 0] >= lo) & (com[:, 0] <= hi))
        if len(up):
            t_engaged = t[up[0]] + model.get("stance.engage_delay_s")
            ramp = model.get("stance.feedback_ramp_time_constant_s")
            after = t >= t_engaged
            keep = np.exp(-(t - t_engaged) / ramp) if ramp > 0.0 else np.zeros_like(t)
            tau = np.where(after[:, None], tau * keep[:, None], tau)
    return tau


def reference_seat_off(model: Model) -> float:
    """Seat-off time (s, simulation time) of the model's reference motion: the first time the
    chair force of its inverse dynamics reaches 0 (the hip rises above the chair height)."""
    r = model.reference()
    t, q, qd = r["t"], r["q"], r["qd"]
    qdd = np.gradient(qd, t, axis=0)
    fy = model.inverse_dynamics(q, qd, qdd).force_chair[:, 1]
    loaded = np.flatnonzero(fy > 0)
    if len(loaded) == 0:
        raise ValueError("the reference motion never sits on the chair")
    free = np.flatnonzero((fy <= 0) & (np.arange(len(fy)) > loaded[0]))
    if len(free) == 0:
        raise ValueError("the reference motion never leaves the chair (no seat-off)")
    i = int(free[0])
    return float(t[i - 1] + fy[i - 1] / (fy[i - 1] - fy[i]) * (t[i] - t[i - 1]))


@dataclass
class Prepared:
    """All trials on one aligned grid (seat-off at t_rel = 0)."""

    names: list[str]
    t_rel: np.ndarray  # (S,) s relative to seat-off
    seat_off_s: np.ndarray  # (trials,) in each trial's own time
    seat_off_marker_s: np.ndarray  # (trials,) cross-check
    q: np.ndarray  # (trials, S, 4)
    qd: np.ndarray
    qdd: np.ndarray
    emg: np.ndarray  # (trials, S, 12) normalised envelopes (NaN where not recorded)
    measured: np.ndarray  # (12,) bool
    emg_divisor: dict[str, float]
    normalisation: str  # "mvc" | "peak" | "mixed"
    solution: Activations  # frames of all trials, concatenated
    extra_torque: np.ndarray  # (trials · S, 4) torque not supplied by the muscles (closed loop, given)
    plate_residual_rms_n: dict[str, np.ndarray] = field(default_factory=dict)  # "seat"/"feet" → (trials, 2)

    @property
    def activations(self) -> np.ndarray:
        """(trials, 12, S): for `synergy.extract`."""
        n, s = len(self.names), len(self.t_rel)
        return self.solution.activation.reshape(n, s, 12).transpose(0, 2, 1)

    @property
    def envelopes(self) -> np.ndarray:
        """(trials, muscles recorded, S) normalised EMG envelopes."""
        return np.nan_to_num(self.emg[:, :, self.measured]).transpose(0, 2, 1)

    def per_trial(self, a: np.ndarray) -> np.ndarray:
        """A frames-first array (trials · S, …) reshaped to (trials, S, …)."""
        return a.reshape(len(self.names), len(self.t_rel), *a.shape[1:])


def prepare(
    trials: Sequence[Trial],
    model: Model | None = None,
    window_s: tuple[float, float] = kin.WINDOW_S,
    rate_hz: float = kin.ANALYSIS_RATE_HZ,
    extra_torque: Any | None = None,
    closed_loop: bool = True,
    check_hip_marker: bool = True,
    max_disagreement_s: float = 0.1,
    angle_offsets_rad: Any = None,
    progress: Any | None = None,
    postural_replay: bool = False,
) -> Prepared:
    """Trials → kinematics (10 Hz), seat-off, aligned window, EMG envelopes (normalised per muscle
    over the session), inverse dynamics and eq. (15) activations; plate residuals per trial.

    `closed_loop` (default): the muscles supply the needed torque minus what the model's closed loop
    adds along each trial's motion (`closed_loop_torque`, computed over the window from its start,
    which is quiet sitting); `extra_torque` (T, 4) or (trials, T, 4) is subtracted as well.
    `postural_replay` (off by default; docs/calibration.md H41): the delayed PID's torque along
    each trial (`postural_torque_along`, seat-off at the reference's) is subtracted too."""
    model = Model.default() if model is None else model
    if not trials:
        raise ValueError("no trials given")
    h_chair = model.get("chair.height_m")
    ankle_h = model.ankle_height_m
    muscles_recorded = set(trials[0].emg)
    for tr in trials[1:]:
        if set(tr.emg) != muscles_recorded:
            raise ValueError(
                f"{tr.name}: records EMG of {sorted(tr.emg)}, the first trial of "
                f"{sorted(muscles_recorded)}: all trials need the same muscles"
            )
    measured = np.array([m in muscles_recorded for m in MUSCLE_NAMES])
    names, so, som, qs, qds, qdds, envs, plate_grid = [], [], [], [], [], [], [], []
    for k, tr in enumerate(trials):
        tm = tr.marker_time_s
        ta = tr.analog_time_s
        mk = {r: kin.lowpass_markers(x, tr.marker_rate_hz) for r, x in tr.markers.items()}
        q = kin.joint_angles(mk, angle_offsets_rad)
        hip_y = mk["hip"][:, 1] - mk["ankle"][:, 1] + ankle_h
        s_off = kin.seat_off(
            ta,
            tr.plates["seat"][:, 1],
            hip_y if check_hip_marker else None,
            tm,
            h_chair if check_hip_marker else None,
            max_disagreement_s=max_disagreement_s,
            name=tr.name,
        )
        rel, t_abs = kin.window_grid(s_off.t_s, window_s, rate_hz)
        kin.check_window(t_abs, max(tm[0], ta[0]), min(tm[-1], ta[-1]), tr.name, window_s)
        qq, qqd, qqdd = kin.derivatives(tm, q, t_abs)
        env = {mu: emg_mod.envelope(x, tr.analog_rate_hz) for mu, x in tr.emg.items()}
        envs.append({mu: emg_mod.resample(e, ta, t_abs) for mu, e in env.items()})
        plates = {
            p: emg_mod.resample(kin.lowpass_markers(f, tr.analog_rate_hz, 25.0).T, ta, t_abs).T
            for p, f in tr.plates.items()
        }
        plate_grid.append(plates)
        names.append(tr.name)
        so.append(s_off.t_s)
        som.append(s_off.t_marker_s)
        qs.append(qq)
        qds.append(qqd)
        qdds.append(qqdd)
        if progress is not None:
            progress(k + 1, len(trials))
    mvc = trials[0].mvc
    normed, div = emg_mod.normalise(envs, mvc)
    have_mvc = [mu in mvc for mu in muscles_recorded]
    norm = "mvc" if all(have_mvc) else ("peak" if not any(have_mvc) else "mixed")
    s = len(rel)
    n = len(trials)
    target = np.full((n, s, 12), np.nan)
    for k, e in enumerate(normed):
        for mu, x in e.items():
            target[k, :, MUSCLE_NAMES.index(mu)] = x
    qa, qda, qdda = np.stack(qs), np.stack(qds), np.stack(qdds)
    flat = lambda a: a.reshape(n * s, *a.shape[2:])  # noqa: E731
    extra = (
        np.zeros((n, s, 4))
        if extra_torque is None
        else np.array(np.broadcast_to(np.asarray(extra_torque, float), (n, s, 4)))
    )
    if closed_loop:
        for k in range(n):
            extra[k] += closed_loop_torque(model, rel, qa[k], qda[k])
    if postural_replay:  # seat-off aligned with the reference's: simulation time = rel + its seat-off
        t_so = reference_seat_off(model)
        for k in range(n):
            extra[k] += postural_torque_along(model, rel + t_so, qa[k], qda[k])
    extra = extra.reshape(n * s, 4)
    sol = solve_activations(
        model, flat(qa), flat(qda), flat(qdda), flat(np.nan_to_num(target)), measured, extra
    )
    res = {}
    for p, key in (("seat", "force_chair"), ("feet", "force_floor")):
        if all(p in pg for pg in plate_grid):
            model_f = getattr(sol, key).reshape(n, s, 2)
            meas_f = np.stack([pg[p] for pg in plate_grid])
            res[p] = np.sqrt(np.mean((model_f - meas_f) ** 2, axis=1))
    return Prepared(
        names,
        rel,
        np.asarray(so),
        np.asarray(som),
        qa,
        qda,
        qdda,
        target,
        measured,
        div,
        norm,
        sol,
        extra,
        res,
    )
