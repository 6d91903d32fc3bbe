"""The study's fixed facts (the Fig. 8 shifts, the synergy sets, our pass criteria) and the small
computations behind its numbers (also used by the tests on the saved outputs)."""

from __future__ import annotations

import numpy as np

from synstand._core import MUSCLE_NAMES
from synstand.model import Model
from synstand.sweep.maps import PAPER_VALUES

#: The paper's Fig. 8 onset shifts of synergy 3, s.
D3_S = PAPER_VALUES
#: The paper's synergy roles (docs/model.md §9): the muscles that dominate each synergy.
PAPER_ROLES: dict[int, tuple[str, ...]] = {1: ("RA",), 2: ("TA",), 3: ("VAS", "ES"), 4: ("SOL",)}
#: A role muscle "dominates" a synergy when its weight is at least this share of the synergy's largest.
ROLE_WEIGHT_MIN = 0.5
#: Our pass criteria for the paper's qualitative claims (stated in the report).
ANGLE_RMS_MAX_DEG = 5.0
FORCE_RMS_MAX_BW = 0.10
FEEDBACK_SHARE_MAX = 0.5
#: The paper's window of "more trunk inclination" at δ3 = +50 ms (docs/model.md §9), s.
TRUNK_WINDOW_S = (1.0, 1.2)
DURATION_S = 3.0
SETS = ("extracted", "nominal")
#: A diagnostic set (not in the claim table): the extracted W with the sampled mean temporal
#: patterns instead of trapezoids.
DIAGNOSTIC_SET = "extracted_sampled"
SET_TITLES = {
    "extracted": "extracted synergies (this run's extraction)",
    "nominal": "nominal synergies (the model's own)",
    DIAGNOSTIC_SET: "extracted W with the sampled mean temporal patterns C (no trapezoids; diagnostic)",
}
SYNTHETIC_NOTE = (
    "The trials are synthetic (synstand's reference subject, generated from the model simulated "
    "here and its nominal "
    "synergies): the extraction recovers what was put in, and the simulated-vs-measured "
    "comparisons are consistency "
    "checks, not a validation. None of this confirms the paper's physiology."
)


def run_name(d3_s: float) -> str:
    """`d3_-100ms`, `d3_0ms`, `d3_+50ms`."""
    ms = int(round(d3_s * 1000))
    return f"d3_{ms:+d}ms" if ms else "d3_0ms"


def angle_rms_deg(q: np.ndarray, reference_q: np.ndarray) -> list[float]:
    """RMS of q − reference_q per joint over the whole run, degrees."""
    d = np.asarray(q, float) - np.asarray(reference_q, float)
    return [float(np.degrees(np.sqrt(np.mean(d[:, k] ** 2)))) for k in range(d.shape[1])]


def force_rms_n(
    t_sim: np.ndarray, force: np.ndarray, t_meas: np.ndarray, measured: np.ndarray
) -> list[float]:
    """RMS (forward, up) of a simulated force (T, 2) vs a measured one (own grid) over the overlap, N."""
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


def trunk_inclination_deg(
    t: np.ndarray, q: np.ndarray, window: tuple[float, float] = TRUNK_WINDOW_S
) -> float:
    """Mean HAT inclination from the vertical (φ_HAT = θ1 − θ2 + θ3 + θ4, forward +) over `window`, deg."""
    q = np.asarray(q, float)
    phi = q[:, 0] - q[:, 1] + q[:, 2] + q[:, 3]
    sel = (np.asarray(t) >= window[0]) & (np.asarray(t) <= window[1])
    return float(np.degrees(phi[sel].mean())) if sel.any() else float("nan")


def synergy_onsets_s(model: Model) -> list[float]:
    """Each synergy's onset (trapezoid onset; sampled: first value above 5 % of the peak), simulation time."""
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
    return [
        (MUSCLE_NAMES[i], float(w_col[i] / top)) for i in order if top > 0 and w_col[i] >= min_share * top
    ]


def body_weight_n(model: Model) -> float:
    """Weight of the four moving segments (what the model's floor reaction carries standing), N."""
    return float(sum(s.mass_kg for s in model.segments) * model.gravity_mps2)
