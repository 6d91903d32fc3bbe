"""Kinematics of a trial: marker filtering, joint angles (docs/model.md conventions), derivatives,
seat-off detection and alignment on seat-off.

- Markers: 2nd-order Butterworth low-pass 10 Hz, zero lag (docs/model.md §7).
- Joint angles from the segment directions: φ = atan2(Δx, Δy) from the vertical, positive tilted
  forward; shank ankle→knee, thigh knee→hip, pelvis hip→lumbar, HAT lumbar→shoulder (or head);
  θ1 = φ_shank, θ2 = φ_shank − φ_thigh, θ3 = φ_pelvis − φ_thigh, θ4 = φ_HAT − φ_pelvis
  (docs/model.md: φ_thigh = θ1 − θ2, φ_pelvis = θ1 − θ2 + θ3, φ_HAT = φ_pelvis + θ4).
  The pelvis and HAT markers must lie on the model's segment lines (the reference subject's do;
  a lab's marker set needs its own offsets — `angle_offsets_rad`).
- Derivatives: a cubic spline through the filtered angles, differentiated analytically and
  evaluated on the analysis grid.
- Seat-off: the first time after the seated phase that the seat plate's vertical force falls below
  `threshold` (default: 2 % of the seated load, at least 5 N), cross-checked with the hip marker:
  the time the hip marker first rises above the chair height (model `chair.height_m`, expressed
  relative to the ankle marker + the model's ankle height). A disagreement larger than
  `max_disagreement_s` is an error.
- Alignment: the analysis window is seat-off −1.0 … +1.0 s (the paper's) at 1 kHz (2001 samples);
  `window_s` widens it when a movement needs more (the trial must cover it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from scipy import signal
from scipy.interpolate import CubicSpline

MARKER_CUTOFF_HZ = 10.0
WINDOW_S = (-1.0, 1.0)
ANALYSIS_RATE_HZ = 1000.0


def lowpass_markers(x: Any, fs: float, cutoff_hz: float = MARKER_CUTOFF_HZ, order: int = 2) -> np.ndarray:
    """Zero-lag Butterworth low-pass along axis 0 (time) of (T, ...) marker data."""
    x = np.asarray(x, dtype=float)
    if not fs > 2 * cutoff_hz:
        raise ValueError(f"marker low-pass: rate {fs:g} Hz too low for {cutoff_hz:g} Hz")
    if len(x) <= 3 * (2 * order + 1):
        raise ValueError(f"marker low-pass: {len(x)} frames is too short to filter")
    sos = signal.butter(order, cutoff_hz, fs=fs, output="sos")
    return signal.sosfiltfilt(sos, x, axis=0)


def _phi(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = b - a
    return np.arctan2(d[..., 0], d[..., 1])


def joint_angles(markers: Mapping[str, np.ndarray], angle_offsets_rad: Any = None) -> np.ndarray:
    """θ (T, 4) = (ankle, knee, hip, trunk) from sagittal markers (role → (T, 2))."""
    top = markers["shoulder"] if "shoulder" in markers else markers["head"]
    ph_sh = _phi(markers["ankle"], markers["knee"])
    ph_th = _phi(markers["knee"], markers["hip"])
    ph_pe = _phi(markers["hip"], markers["lumbar"])
    ph_hat = _phi(markers["lumbar"], top)
    q = np.stack([ph_sh, ph_sh - ph_th, ph_pe - ph_th, ph_hat - ph_pe], axis=-1)
    q = np.unwrap(q, axis=0)
    if angle_offsets_rad is not None:
        q = q + np.asarray(angle_offsets_rad, dtype=float)
    return q


def derivatives(t: np.ndarray, q: np.ndarray, t_out: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, q̇, q̈) at t_out from a cubic spline through q(t) (not-a-knot ends)."""
    cs = CubicSpline(np.asarray(t, float), np.asarray(q, float), axis=0)
    return cs(t_out), cs(t_out, 1), cs(t_out, 2)


@dataclass(frozen=True)
class SeatOff:
    """Seat-off of one trial: from the seat plate, and the hip marker's cross-check."""

    t_s: float  # from the seat plate (the event used)
    t_marker_s: float  # from the hip marker (cross-check; NaN if not checked)
    threshold_n: float
    seated_load_n: float

    @property
    def disagreement_s(self) -> float:
        """Hip-marker seat-off minus plate seat-off, s."""
        return self.t_marker_s - self.t_s


def seat_off(
    t: np.ndarray,
    seat_fy: np.ndarray,
    hip_y: np.ndarray | None = None,
    t_hip: np.ndarray | None = None,
    chair_height_m: float | None = None,
    threshold_n: float | None = None,
    max_disagreement_s: float = 0.1,
    name: str = "trial",
) -> SeatOff:
    """Seat-off from hip-plate unloading, cross-checked with the hip marker (see module doc).

    `seat_fy`: vertical seat force on the body at times `t` (it is low-passed at 25 Hz here, the
    paper's reaction-force filter). `hip_y`: hip marker height (m above the floor) at `t_hip`."""
    t = np.asarray(t, float)
    f = np.asarray(seat_fy, float)
    fs = 1.0 / float(np.median(np.diff(t)))
    if fs > 50:
        f = lowpass_markers(f, fs, cutoff_hz=25.0)
    n0 = max(1, int(round(0.2 * fs)))
    seated = float(np.median(f[:n0]))
    if not seated > 50.0:
        raise ValueError(
            f"{name}: the seat plate carries {seated:.1f} N at the start: the trial must start "
            "seated (> 50 N)"
        )
    thr = max(5.0, 0.02 * seated) if threshold_n is None else float(threshold_n)
    below = np.flatnonzero(f < thr)
    if len(below) == 0:
        raise ValueError(f"{name}: the seat plate never unloads below {thr:.1f} N: no seat-off")
    i = int(below[0])
    # interpolate the crossing
    ts = t[i] if i == 0 else t[i - 1] + (f[i - 1] - thr) / (f[i - 1] - f[i]) * (t[i] - t[i - 1])
    tm = float("nan")
    if hip_y is not None and chair_height_m is not None:
        th = np.asarray(t_hip, float)
        y = np.asarray(hip_y, float)
        above = np.flatnonzero(y >= chair_height_m)
        if len(above) == 0:
            raise ValueError(
                f"{name}: the hip marker never rises above the chair height {chair_height_m:.3f} m"
            )
        k = int(above[0])
        tm = (
            th[k]
            if k == 0
            else th[k - 1] + (chair_height_m - y[k - 1]) / (y[k] - y[k - 1]) * (th[k] - th[k - 1])
        )
        if abs(tm - ts) > max_disagreement_s:
            raise ValueError(
                f"{name}: seat-off from the seat plate ({ts:.3f} s) and from the hip marker "
                f"({tm:.3f} s) disagree by "
                f"{abs(tm - ts):.3f} s (> {max_disagreement_s:.3f} s): check the plate mapping "
                "and the chair height"
            )
    return SeatOff(float(ts), float(tm), thr, seated)


def window_grid(
    seat_off_s: float, window_s: tuple[float, float] = WINDOW_S, rate_hz: float = ANALYSIS_RATE_HZ
) -> tuple[np.ndarray, np.ndarray]:
    """(time from seat-off, absolute time) of the analysis grid: the window at `rate_hz`, ends included."""
    n = int(round((window_s[1] - window_s[0]) * rate_hz)) + 1
    rel = window_s[0] + np.arange(n) / rate_hz
    return rel, rel + seat_off_s


def check_window(
    t_abs: np.ndarray, t_first: float, t_last: float, name: str, window_s: tuple[float, float]
) -> None:
    """Raise unless the analysis window `t_abs` lies inside the trial's recorded span."""
    if t_abs[0] < t_first - 1e-9 or t_abs[-1] > t_last + 1e-9:
        raise ValueError(
            f"{name}: the analysis window {window_s[0]:+.2f} … {window_s[1]:+.2f} s around seat-off "
            f"({t_abs[0]:.3f} … {t_abs[-1]:.3f} s) is not inside the recording ({t_first:.3f} … "
            f"{t_last:.3f} s)"
        )
