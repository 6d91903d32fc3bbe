"""Design of the reference subject's sit-to-stand motion (docs/model.md §5).

Each joint moves from the seated equilibrium to a peak and on to quiet standing in two
minimum-jerk strokes (Flash & Hogan 1985), at rest at both ends and at the peak. The 16
stroke times and peak angles minimise the muscle effort Σ m² of the static optimisation
(eq. 15 with m̂ = 0; a torque miss is penalised) along the motion, with soft targets from
the sit-to-stand literature (Schenkman 1990; Riley 1991; Kawagoe 1993; Yoshioka 2007) as
docs/model.md states them: seat-off at ≈ 35–45 % of the movement with the CoM just behind the
heel, peak hip flexion 100–115°, peak dorsiflexion 15–25° after seat-off, trunk lean 40–50°,
standing CoM ≈ 5 cm in front of the ankle. Hand-keyframed motions are infeasible for the
dorsiflexors (docs/model.md §10), hence the optimisation. Nelder–Mead from a fixed start:
deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from synstand import _core
from synstand.model import Model


@dataclass(frozen=True)
class DesignTargets:
    """What the reference motion is designed to meet (docs/model.md's ranges)."""

    t_start_s: float = 0.3  # seated at rest before (docs/model.md §10 prototype: sit 0–0.3 s)
    t_end_s: float = 2.5  # latest end of the movement (docs/model.md: 1.7–2.3 s of movement)
    duration_s: float = 3.0
    seat_off_s: tuple[float, float] = (1.0, 1.2)  # ≈ 35–45 % of a ≈ 2 s movement
    seat_off_com_x_m: float = -0.09  # CoM just behind the heel edge (−0.10 m) at seat-off
    hip_peak_rad: tuple[float, float] = (1.75, 2.0)  # 100–115°
    ankle_peak_rad: tuple[float, float] = (0.26, 0.44)  # 15–25°, after seat-off
    trunk_lean_peak_rad: tuple[float, float] = (0.70, 0.87)  # HAT 40–50° from vertical
    stand_com_x_m: float = 0.05  # quiet standing CoM in front of the ankle (docs/model.md: 4–6 cm)


def standing_posture(model: Model, com_x_m: float) -> np.ndarray:
    """Quiet standing: knee, hip and trunk straight, the ankle dorsiflexed so that the CoM is
    `com_x_m` in front of the ankle (bisection)."""
    lo, hi = 0.0, 0.2
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if model.com(np.array([mid, 0.0, 0.0, 0.0]))[0] < com_x_m:
            lo = mid
        else:
            hi = mid
    return np.array([0.5 * (lo + hi), 0.0, 0.0, 0.0])


def min_jerk(t: np.ndarray, t0: float, t1: float, y0: float, y1: float):
    """Minimum-jerk stroke from y0 at t0 to y1 at t1, at rest at both ends: (y, ẏ, ÿ)."""
    d = t1 - t0
    s = np.clip((t - t0) / d, 0.0, 1.0)
    inside = (t > t0) & (t < t1)
    dy = y1 - y0
    y = y0 + dy * (10 * s**3 - 15 * s**4 + 6 * s**5)
    yd = dy * (30 * s**2 - 60 * s**3 + 30 * s**4) / d * inside
    ydd = dy * (60 * s - 180 * s**2 + 120 * s**3) / d**2 * inside
    return y, yd, ydd


# Start of the search: per joint (flexion start, peak time, extension end, peak angle).
X0 = np.array(
    [
        0.30,
        1.30,
        2.30,
        0.30,  # ankle
        0.30,
        1.00,
        2.20,
        1.72,  # knee
        0.30,
        1.10,
        2.20,
        2.00,  # hip
        0.30,
        1.10,
        2.30,
        0.20,  # trunk
    ]
)


class ReferenceDesign:
    """The reference motion's parametrisation and its cost against the targets."""

    def __init__(self, model: Model, targets: DesignTargets = DesignTargets(), dt_s: float = 0.02):
        self.model = model
        self.tg = targets
        self.q_start = np.array([model.get(f"initial.q_rad.{j}") for j in _core.JOINT_NAMES])
        self.q_end = standing_posture(model, targets.stand_com_x_m)
        self.t = np.arange(0.0, targets.duration_s + 1e-9, dt_s)

    def strokes(self, x: np.ndarray) -> np.ndarray:
        """(4, 4) stroke parameters, kept in order and inside the movement window."""
        p = np.asarray(x, dtype=float).reshape(4, 4).copy()
        p[:, 0] = np.clip(p[:, 0], self.tg.t_start_s, self.tg.t_end_s - 0.2)
        p[:, 1] = np.clip(p[:, 1], p[:, 0] + 0.1, self.tg.t_end_s - 0.1)
        p[:, 2] = np.clip(p[:, 2], p[:, 1] + 0.1, self.tg.t_end_s)
        return p

    def evaluate(self, x: np.ndarray, t: np.ndarray):
        """(q, qd, qdd), each (T, 4), at times t."""
        q, qd, qdd = (np.zeros((len(t), 4)) for _ in range(3))
        for k, (ts, tp, te, peak) in enumerate(self.strokes(x)):
            a = min_jerk(t, ts, tp, self.q_start[k], peak)
            b = min_jerk(t, tp, te, 0.0, self.q_end[k] - peak)
            q[:, k], qd[:, k], qdd[:, k] = a[0] + b[0], a[1] + b[1], a[2] + b[2]
        return q, qd, qdd

    def effort(self, q, qd, qdd):
        """Static optimisation along (q, qd, qdd): activations, torque miss, chair force."""
        inv = self.model.inverse_dynamics(q, qd, qdd)
        b_map, tau_pe = self.model.muscle_torque_map(q, qd)
        n = len(q)
        m, miss, _ = _core.solve_activation_frames(
            b_map, inv.torque - tau_pe, np.zeros((n, 12)), np.ones(12), np.zeros(12), np.ones(12)
        )
        return m, miss, inv.force_chair

    def cost(self, x: np.ndarray) -> float:
        """The design cost of parameters `x`."""
        tg = self.tg
        q, qd, qdd = self.evaluate(x, self.t)
        m, miss, f_chair = self.effort(q, qd, qdd)
        dt = self.t[1] - self.t[0]
        j = np.sum(m**2) * dt + 30.0 * np.sum(np.minimum(miss**2, 1e8)) * dt
        off = np.flatnonzero(f_chair[:, 1] <= 0.0)
        i = off[0] if len(off) else len(self.t) - 1
        pen = 100.0 * _band(self.t[i], tg.seat_off_s) ** 2
        pen += 300.0 * (self.model.com(q[i])[0] - tg.seat_off_com_x_m) ** 2
        lean = (q[:, 0] - q[:, 1] + q[:, 2] + q[:, 3]).max()
        pen += 30.0 * _band(lean, tg.trunk_lean_peak_rad) ** 2
        pen += 30.0 * _band(q[:, 2].max(), tg.hip_peak_rad) ** 2
        pen += 30.0 * _band(q[i:, 0].max(), tg.ankle_peak_rad) ** 2
        # The hip stays on the seat until seat-off (not past its front edge).
        hip_x = self.model.joint_positions(q[: i + 1])[:, 2, 0]
        pen += 1e3 * np.sum(np.maximum(hip_x - (self.model.get("chair.seat_x_max_m") - 0.02), 0.0) ** 2)
        return float(j + pen)

    def optimise(self, maxfev: int = 4000) -> np.ndarray:
        """Minimise the cost; returns the best parameters."""
        r = minimize(
            self.cost,
            X0,
            method="Nelder-Mead",
            options=dict(maxiter=maxfev, maxfev=maxfev, xatol=1e-5, fatol=1e-8, adaptive=True),
        )
        return self.strokes(r.x).ravel()


def _band(v: float, band: tuple[float, float]) -> float:
    lo, hi = band
    return float(max(lo - v, 0.0, v - hi))
