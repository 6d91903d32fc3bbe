"""EMG chain (docs/model.md §7, docs/model.md §5), scipy.signal.

raw EMG → spike removal (Hampel filter: a sample more than 8 scaled MADs from the median of its
21-sample neighbourhood is replaced by that median: isolated electrical spikes; on Gaussian EMG it
touches ≈ 0.01 % of the samples and changes the mean rectified value by ≈ 0.01 %) → band-pass 20–450
Hz (4th-order Butterworth, zero-lag `sosfiltfilt`) → full-wave rectification → 2nd-order Butterworth
low-pass 25 Hz applied forwards and backwards (zero lag; the paper's envelope filter; being applied
twice its gain at 25 Hz is 1/2, not 1/√2) → per-muscle normalisation (to an MVC envelope when known,
else to the muscle's peak over all trials of the session) → resampling onto the analysis time grid.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np
from scipy import signal

BAND_HZ = (20.0, 450.0)
BAND_ORDER = 4
ENVELOPE_HZ = 25.0
ENVELOPE_ORDER = 2


def _check_rate(fs: float, top_hz: float, what: str) -> None:
    if not (np.isfinite(fs) and fs > 2.0 * top_hz):
        raise ValueError(
            f"{what}: sampling rate {fs:g} Hz is too low for a {top_hz:g} Hz filter (needs > "
            f"{2 * top_hz:g} Hz)"
        )


def _check_len(x: np.ndarray, order: int, what: str) -> None:
    need = 3 * (2 * order + 1)
    if x.shape[-1] <= need:
        raise ValueError(f"{what}: {x.shape[-1]} samples is too short to filter (needs > {need})")


HAMPEL_WINDOW = 21
HAMPEL_SIGMAS = 8.0


def despike(x: Any, window: int = HAMPEL_WINDOW, n_sigmas: float = HAMPEL_SIGMAS) -> tuple[np.ndarray, int]:
    """Hampel filter along the last axis: (cleaned signal, number of samples replaced)."""
    from scipy.ndimage import median_filter

    x = np.asarray(x, dtype=float)
    size = [1] * x.ndim
    size[-1] = int(window)
    med = median_filter(x, size=size, mode="nearest")
    dev = np.abs(x - med)
    mad = 1.4826 * median_filter(dev, size=size, mode="nearest")
    bad = dev > n_sigmas * np.maximum(mad, 1e-300)
    y = np.where(bad, med, x)
    return y, int(bad.sum())


def bandpass(
    x: Any, fs: float, band_hz: tuple[float, float] = BAND_HZ, order: int = BAND_ORDER
) -> np.ndarray:
    """Zero-lag Butterworth band-pass along the last axis (`order` per pass)."""
    x = np.asarray(x, dtype=float)
    _check_rate(fs, band_hz[1], "band-pass")
    _check_len(x, 2 * order, "band-pass")
    sos = signal.butter(order, band_hz, btype="bandpass", fs=fs, output="sos")
    return signal.sosfiltfilt(sos, x, axis=-1)


def rectify(x: Any) -> np.ndarray:
    """Full-wave rectification."""
    return np.abs(np.asarray(x, dtype=float))


def lowpass(x: Any, fs: float, cutoff_hz: float = ENVELOPE_HZ, order: int = ENVELOPE_ORDER) -> np.ndarray:
    """Butterworth low-pass of `order`, applied forwards and backwards (zero lag), last axis.

    The combined gain is |H(f)|²: exactly 1/2 at the cutoff."""
    x = np.asarray(x, dtype=float)
    _check_rate(fs, cutoff_hz, "low-pass")
    _check_len(x, order, "low-pass")
    sos = signal.butter(order, cutoff_hz, btype="lowpass", fs=fs, output="sos")
    return signal.sosfiltfilt(sos, x, axis=-1)


def envelope(
    raw: Any,
    fs: float,
    band_hz: tuple[float, float] = BAND_HZ,
    cutoff_hz: float = ENVELOPE_HZ,
    remove_spikes: bool = True,
) -> np.ndarray:
    """Linear envelope: (spike removal,) band-pass, rectify, low-pass (all zero lag). Clipped at ≥ 0
    (the low-pass of a non-negative signal can undershoot by a hair)."""
    x = despike(raw)[0] if remove_spikes else raw
    return np.maximum(lowpass(rectify(bandpass(x, fs, band_hz)), fs, cutoff_hz), 0.0)


def normalise(
    envelopes: Sequence[Mapping[str, np.ndarray]], mvc: Mapping[str, float] | None = None
) -> tuple[list[dict[str, np.ndarray]], dict[str, float]]:
    """Per-muscle normalisation of several trials' envelopes (muscle → (S,)).

    Each muscle is divided by its MVC envelope if `mvc` has it, else by its peak over all the given
    trials (so a session keeps the trial-to-trial amplitude differences). Returns the normalised
    envelopes and the divisor used per muscle."""
    mvc = dict(mvc or {})
    muscles = list(envelopes[0]) if envelopes else []
    div = {}
    for mu in muscles:
        if mu in mvc:
            div[mu] = float(mvc[mu])
        else:
            peak = max(float(np.max(e[mu])) for e in envelopes)
            div[mu] = peak if peak > 0 else 1.0
    return [{mu: e[mu] / div[mu] for mu in muscles} for e in envelopes], div


def resample(x: Any, t_in: Any, t_out: Any) -> np.ndarray:
    """Linear interpolation of x(t_in) (last axis) at t_out; t_out must lie inside t_in.

    Meant for envelopes already low-passed far below both rates (25 Hz vs ≥ 200 Hz)."""
    x = np.asarray(x, dtype=float)
    t_in = np.asarray(t_in, dtype=float)
    t_out = np.asarray(t_out, dtype=float)
    if t_out.min() < t_in[0] - 1e-9 or t_out.max() > t_in[-1] + 1e-9:
        raise ValueError(
            f"resample: requested {t_out.min():.3f}…{t_out.max():.3f} s, data cover "
            f"{t_in[0]:.3f}…{t_in[-1]:.3f} s"
        )
    if x.ndim == 1:
        return np.interp(t_out, t_in, x)
    flat = x.reshape(-1, x.shape[-1])
    return np.stack([np.interp(t_out, t_in, r) for r in flat]).reshape(*x.shape[:-1], len(t_out))
