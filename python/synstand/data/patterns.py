"""Trapezoid temporal patterns (docs/model.md §5 step 4, eq. (16)): the wave, its main burst and the
bounded least-squares fit of one pattern. Imports nothing from the package."""

from __future__ import annotations

from typing import Any

import numpy as np


def trapezoid(
    t: np.ndarray, onset_s: float, rise_end_s: float, plateau_end_s: float, offset_s: float, amplitude: float
) -> np.ndarray:
    """The trapezoid wave: 0 before onset, linear rise to `amplitude`, plateau, linear fall to 0."""
    t = np.asarray(t, dtype=float)
    rise = np.clip((t - onset_s) / max(rise_end_s - onset_s, 1e-12), 0.0, 1.0)
    fall = np.clip((offset_s - t) / max(offset_s - plateau_end_s, 1e-12), 0.0, 1.0)
    return amplitude * np.minimum(rise, fall)


#: A secondary burst (`main_burst`): beyond a valley below this fraction of the peak, a rise back
#: by at least this fraction of the peak.
SECONDARY_BURST_FRAC = 0.3


def main_burst(c: Any, frac: float = SECONDARY_BURST_FRAC) -> tuple[np.ndarray, list[dict[str, int]]]:
    """The pattern with its secondary bursts clipped: (c_main, bursts).

    Walking out from the peak on each side with the running minimum m: where m < `frac`·peak and c
    then rises back to ≥ m + `frac`·peak, a secondary burst begins beyond the valley; every sample
    beyond the valley is clipped to the valley level m. `bursts`: one dict per side clipped
    {side (−1 before the peak, +1 after), valley (index), peak (index of the secondary maximum)}.
    A trapezoid describes one burst; without the clipping a secondary burst (e.g. a muscle's activity
    during another synergy's burst that NMF put in this one) drags the fitted onset or offset to it."""
    c = np.asarray(c, dtype=float)
    out = c.copy()
    ip = int(np.argmax(c))
    pk = float(c[ip])
    bursts: list[dict[str, int]] = []
    if pk <= 0:
        return out, bursts
    for side in (-1, 1):
        m, im, i = pk, ip, ip
        while 0 <= i + side < len(c):
            i += side
            if c[i] < m:
                m, im = float(c[i]), i
            if m < frac * pk and c[i] >= m + frac * pk:
                sl = slice(0, im) if side < 0 else slice(im + 1, None)
                out[sl] = np.minimum(out[sl], m)
                seg = np.arange(len(c))[sl]
                bursts.append(dict(side=side, valley=im, peak=int(seg[np.argmax(c[sl])])))
                break
    return out, bursts


def fit_trapezoid(
    t: Any, c: Any, min_phase_s: float | None = None, baseline: bool = False, secondary: str = "keep"
) -> dict[str, float]:
    """Bounded least-squares trapezoid fit of one temporal pattern c(t).

    Parameters: onset, rise duration, plateau duration, fall duration (each ≥ `min_phase_s`, default
    one sample) and amplitude ≥ 0, within the sampled window; fitted from several starts (threshold
    crossings at 20/50/80 % of the peak), the best kept. Returns {onset_s, rise_end_s,
    plateau_end_s, offset_s, amplitude, r2} (r2: uncentred VAF of the fit, of the pattern as given).

    `baseline`: fit c(t) ≈ b + trapezoid(t) with a constant floor 0 ≤ b ≤ peak, returned as
    `baseline` (the trapezoid alone is the drive: a synergy file has no floor term).
    `secondary`: "keep" fits the whole pattern; "clip" fits its main burst (`main_burst`: secondary
    bursts beyond a deep valley clipped to the valley level); `secondary_bursts` (count) and, when
    one precedes the peak, `secondary_peak_s` are returned.
    """
    from scipy.optimize import least_squares

    t = np.asarray(t, dtype=float)
    c = np.asarray(c, dtype=float)
    if t.ndim != 1 or c.shape != t.shape or len(t) < 5:
        raise ValueError(
            f"fit_trapezoid: t and c must be 1-D of the same length ≥ 5, got {t.shape}, {c.shape}"
        )
    if secondary not in ("keep", "clip"):
        raise ValueError(f"secondary = {secondary!r}: allowed 'keep' or 'clip'")
    dt = float(np.median(np.diff(t)))
    lo_t, hi_t = float(t[0]), float(t[-1])
    span = hi_t - lo_t
    eps = dt if min_phase_s is None else float(min_phase_s)
    peak = float(c.max())
    extra: dict[str, float] = {}
    if baseline:
        extra["baseline"] = 0.0
    if secondary == "clip":
        extra["secondary_bursts"] = 0
    if peak <= 0:
        mid = lo_t + 0.5 * span
        return dict(
            onset_s=mid - 2 * eps,
            rise_end_s=mid - eps,
            plateau_end_s=mid + eps,
            offset_s=mid + 2 * eps,
            amplitude=0.0,
            r2=1.0,
            **extra,
        )
    c_fit = c
    if secondary == "clip":
        c_fit, bursts = main_burst(c)
        extra["secondary_bursts"] = len(bursts)
        for b in bursts:
            if b["side"] < 0:
                extra["secondary_peak_s"] = float(t[b["peak"]])

    def unpack(p):
        on, dr, dp, df, a = p[:5]
        return (on, on + dr, on + dr + dp, on + dr + dp + df, a), (p[5] if baseline else 0.0)

    def resid(p):
        tp, b = unpack(p)
        return b + trapezoid(t, *tp) - c_fit

    lb = [lo_t - span, eps, 0.0, eps, 0.0] + ([0.0] if baseline else [])
    ub = [hi_t, span, span, span, 2.0 * peak] + ([peak] if baseline else [])
    xs = [span, span, span, span, peak] + ([peak] if baseline else [])
    starts = []
    ipk = int(np.argmax(c_fit))
    b0 = [0.0] if baseline else []
    for frac in (0.2, 0.5, 0.8):
        above = np.flatnonzero(c_fit >= frac * peak)
        a0, a1 = t[above[0]], t[above[-1]]
        ramp = max(min(0.15 * span, 0.5 * (a1 - a0) + eps), 2 * eps)
        starts.append(
            [a0 - ramp / 2, ramp, max(a1 - a0 - ramp, 0.0), ramp, float(np.median(c_fit[above]))] + b0
        )
    starts.append([t[ipk] - 0.1 * span, 0.1 * span, 0.0, 0.1 * span, peak] + b0)
    best: Any = None
    for s in starts:
        s = np.clip(s, np.array(lb) + 1e-12, np.array(ub) - 1e-12)
        r = least_squares(resid, s, bounds=(lb, ub), method="trf", x_scale=xs, diff_step=1e-4, max_nfev=2000)
        if best is None or r.cost < best.cost:
            best = r
    (on, re, pe, of, a), b = unpack(best.x)
    if baseline:
        extra["baseline"] = float(b)
    den = float(np.sum(c * c))
    res_full = b + trapezoid(t, on, re, pe, of, a) - c
    fit_r2 = 1.0 - float(np.sum(res_full * res_full)) / den if den > 0 else 1.0
    return dict(
        onset_s=float(on),
        rise_end_s=float(re),
        plateau_end_s=float(pe),
        offset_s=float(of),
        amplitude=float(a),
        r2=float(fit_r2),
        **extra,
    )
