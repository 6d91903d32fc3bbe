"""Design of the reference subject's sit-to-stand motion (MODEL.md "The reference subject's motion").

The motion is a smooth quintic B-spline per joint from the seated equilibrium (at rest) to
quiet standing (at rest), whose control points minimise the muscle effort Σ m² of the static
optimisation (eq. 15 with m̂ = 0) along the motion, with soft targets from the
sit-to-stand literature (Schenkman 1990; Riley 1991; Kawagoe 1993; Yoshioka 2007) as MODEL.md
states them: seat-off at ≈ 35–45 % of the movement, peak hip flexion 100–115°, peak
dorsiflexion 15–25° after seat-off, standing CoM ≈ 5 cm in front of the ankle. Hand-keyframed
motions are infeasible for TA (MODEL.md findings), hence the optimisation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline, PchipInterpolator
from scipy.optimize import least_squares

from synstand import _core
from synstand.model import Model

DEGREE = 5
N_CTRL = 14  # control points per joint (3 fixed at each end: rest at start and end)


@dataclass(frozen=True)
class DesignTargets:
    t_start_s: float = 0.3  # seated at rest before (MODEL.md prototype: sit 0–0.3 s)
    t_end_s: float = 2.3  # movement ≈ 2.0 s (MODEL.md: 1.7–2.3 s)
    duration_s: float = 3.0
    seat_off_fraction: tuple[float, float] = (0.35, 0.45)  # of the movement
    hip_peak_rad: tuple[float, float] = (1.75, 2.0)  # 100–115°
    ankle_peak_rad: tuple[float, float] = (0.26, 0.44)  # 15–25°, after seat-off
    stand_com_x_m: float = 0.05  # quiet standing CoM in front of the ankle (MODEL.md: 4–6 cm)
    trunk_lean_peak_rad: tuple[float, float] = (0.70, 0.87)  # HAT 40–50° from vertical
    seat_off_com_x_m: float = -0.09  # CoM just behind the heel edge at seat-off; TA's ≈ 72 N·m caps the static ankle moment at ≈ −0.094 m


def _knots(t0: float, t1: float) -> np.ndarray:
    inner = np.linspace(t0, t1, N_CTRL - DEGREE + 1)
    return np.concatenate([[t0] * DEGREE, inner, [t1] * DEGREE])


def standing_posture(model: Model, com_x_m: float) -> np.ndarray:
    """Quiet standing: knee, hip and trunk straight, the ankle dorsiflexed so that the CoM is
    `com_x_m` in front of the ankle."""
    lo, hi = 0.0, 0.2
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if model.com(np.array([mid, 0.0, 0.0, 0.0]))[0] < com_x_m:
            lo = mid
        else:
            hi = mid
    return np.array([0.5 * (lo + hi), 0.0, 0.0, 0.0])


class ReferenceDesign:
    def __init__(self, model: Model, targets: DesignTargets = DesignTargets(), dt_s: float = 0.01):
        self.model = model
        self.tg = targets
        self.q_start = np.array([model.get(f"initial.q_rad.{j}") for j in ("ankle", "knee", "hip", "trunk")])
        self.q_end = standing_posture(model, targets.stand_com_x_m)
        self.knots = _knots(targets.t_start_s, targets.t_end_s)
        self.t = np.arange(targets.t_start_s, targets.t_end_s + 1e-9, dt_s)
        n_free = N_CTRL - 6
        self.n_free = n_free
        # Initial guess: keyframes shaped on the literature (MODEL.md), PCHIP through them,
        # sampled at the control points' Greville abscissae.
        t0, t1 = targets.t_start_s, targets.t_end_s
        span = t1 - t0
        t_so = t0 + 0.4 * span
        keys_t = [t0, t_so - 0.05 * span, t_so, t_so + 0.15 * span, t1 - 0.05 * span, t1]
        keys = np.array([
            [self.q_start[0], 0.26, 0.28, 0.33, 0.08, self.q_end[0]],
            [self.q_start[1], 1.74, 1.73, 1.00, 0.05, self.q_end[1]],
            [self.q_start[2], 2.02, 2.05, 1.20, 0.05, self.q_end[2]],
            [self.q_start[3], 0.20, 0.22, 0.10, 0.01, self.q_end[3]],
        ])
        greville = np.array([self.knots[i + 1 : i + 1 + DEGREE].mean() for i in range(N_CTRL)])[3:-3]
        guess = np.stack([PchipInterpolator(keys_t, keys[k])(greville) for k in range(4)])
        self.t_seat_off_s = t_so
        self.x0 = guess.ravel()

    def control_points(self, x: np.ndarray) -> np.ndarray:
        free = x.reshape(4, self.n_free)
        c = np.empty((4, N_CTRL))
        for k in range(4):
            c[k] = np.concatenate([[self.q_start[k]] * 3, free[k], [self.q_end[k]] * 3])
        return c

    def evaluate(self, x: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c = self.control_points(x)
        q, qd, qdd = (np.empty((len(t), 4)) for _ in range(3))
        tc = np.clip(t, self.tg.t_start_s, self.tg.t_end_s)
        inside = (t >= self.tg.t_start_s) & (t <= self.tg.t_end_s)
        for k in range(4):
            sp = BSpline(self.knots, c[k], DEGREE)
            q[:, k] = sp(tc)
            qd[:, k] = np.where(inside, sp.derivative(1)(tc), 0.0)
            qdd[:, k] = np.where(inside, sp.derivative(2)(tc), 0.0)
        return q, qd, qdd

    def effort(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        inv = self.model.inverse_dynamics(q, qd, qdd)
        b_map, tau_pe = self.model.muscle_torque_map(q, qd)
        n = len(q)
        m, residual, _ = _core.solve_activation_frames(
            b_map, inv.torque - tau_pe, np.zeros((n, 12)), np.ones(12), np.zeros(12), np.ones(12)
        )
        return m, residual, inv.force_chair

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Least-squares residuals: effort, torque miss, and the literature's soft targets."""
        tg = self.tg
        q, qd, qdd = self.evaluate(x, self.t)
        m, miss, _ = self.effort(q, qd, qdd)
        sdt = np.sqrt(self.t[1] - self.t[0])
        span = tg.t_end_s - tg.t_start_s
        t_so = tg.t_start_s + 0.5 * (tg.seat_off_fraction[0] + tg.seat_off_fraction[1]) * span
        pts = self.model.joint_positions(q)
        hip_x, hip_y = pts[:, 2, 0], pts[:, 2, 1]
        h = self.model.get("chair.height_m")
        before = self.t < tg.t_start_s + tg.seat_off_fraction[0] * span
        after = self.t > tg.t_start_s + tg.seat_off_fraction[1] * span
        seated = self.t < t_so
        i_so = int(np.argmin(np.abs(self.t - t_so)))
        lean = q[:, 0] - q[:, 1] + q[:, 2] + q[:, 3]
        r = [
            sdt * m.ravel(),
            30.0 * sdt * np.clip(miss, -1e4, 1e4).ravel(),
            100.0 * np.maximum(hip_y[before] - (h - 0.005), 0.0),
            100.0 * np.maximum(h + 0.005 - hip_y[after], 0.0),
            100.0 * np.maximum(hip_x[seated] - (self.model.get("chair.seat_x_max_m") - 0.02), 0.0),
            [30.0 * (self.model.com(q[i_so])[0] - tg.seat_off_com_x_m)],
            [10.0 * _band(q[:, 2].max(), tg.hip_peak_rad)],
            [10.0 * _band(q[i_so:, 0].max(), tg.ankle_peak_rad)],
            [10.0 * _band(lean.max(), tg.trunk_lean_peak_rad)],
            0.05 * np.diff(self.control_points(x), n=2, axis=1).ravel(),
        ]
        return np.concatenate([np.asarray(v, dtype=float).ravel() for v in r])

    def optimise(self, max_nfev: int = 200) -> np.ndarray:
        res = least_squares(self.residuals, self.x0, method="trf", diff_step=1e-5, xtol=1e-12, ftol=1e-10, gtol=1e-10, max_nfev=max_nfev)
        return res.x


def _band(v: float, band: tuple[float, float]) -> float:
    lo, hi = band
    return float(max(lo - v, 0.0, v - hi))
