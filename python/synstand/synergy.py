"""Muscle synergies from activations (PAPER.md §5 steps 3–4, MODEL.md "EMG and synergy practice").

- `nmf`: non-negative matrix factorisation M ≈ W C (scikit-learn, coordinate descent), best of
  several seeded restarts. **W columns are normalised to unit maximum** (the strongest muscle of
  each synergy has weight 1; C carries the activation scale), so a synergy file's weights are in
  [0, 1] and a trapezoid amplitude is the activation of that synergy's strongest muscle.
- `r2`: the coefficient of determination as uncentred VAF, R² = 1 − ‖M − WC‖² / ‖M‖².
- `choose_n`: the paper's choice of N (MODEL.md): NMF per trial for N = 1…8; the smallest N whose
  mean R² ≥ 0.95 and whose step to N + 1 is either not significant (one-way ANOVA of the per-trial
  R² across N, then post-hoc paired t-tests between neighbouring N with Holm's correction over the
  neighbour pairs, α = 0.05) or smaller than ΔR² = 0.01. The common rule (smallest N with mean
  VAF ≥ 0.90) is reported beside it.
- `fit_trapezoid`: onset, rise end, plateau end, offset and amplitude of one temporal pattern by
  bounded least squares (scipy.optimize.least_squares, several starts).
- `extract`: all of the above on (trials, muscles, samples) or (muscles, samples).
- `write_synergy_toml`: the synergy model file that `Model.with_synergies` reads, with provenance.
"""

from __future__ import annotations

import math
import platform
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

#: Muscle order everywhere (the Rust core's).
from synstand._core import MUSCLE_NAMES

R2_THRESHOLD = 0.95
DELTA_R2 = 0.01
ALPHA = 0.05
VAF_COMMON = 0.90


# NMF -----------------------------------------------------------------------------------------

def _as_3d(m: Any) -> np.ndarray:
    a = np.asarray(m, dtype=np.float64)
    if a.ndim == 2:
        a = a[None]
    if a.ndim != 3:
        raise ValueError(f"activations: expected (muscles, samples) or (trials, muscles, samples), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("activations: contain NaN or inf")
    if np.any(a < 0):
        if a.min() < -1e-9:
            raise ValueError(f"activations: must be non-negative (min {a.min():.3g})")
        a = np.clip(a, 0.0, None)
    return a


def r2(m: np.ndarray, w: np.ndarray, c: np.ndarray) -> float:
    """Uncentred VAF of M ≈ W C (M: muscles × samples)."""
    den = float(np.sum(m * m))
    if den == 0.0:
        return 1.0
    return 1.0 - float(np.sum((m - w @ c) ** 2)) / den


def _hals(x: np.ndarray, n: int, rng: np.random.Generator, max_iter: int, tol: float,
          w0: np.ndarray | None = None, fix_w: bool = False, c0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Batched HALS NMF (Cichocki & Phan 2009): x (B, m, S) ≈ W (B, m, n) C (B, n, S).

    Every 10 iterations, a batch member whose squared error fell by no more than tol·‖x‖² over
    those 10 iterations is converged and leaves the batch (its factors are final); the rest go on
    until `max_iter`. With `fix_w`, only C is updated (projection of x on the given W)."""
    bn, m, s = x.shape
    scale = np.sqrt(np.maximum(x.mean(axis=(1, 2)), 1e-300) / n)[:, None, None]
    w_all = rng.random((bn, m, n)) * scale if w0 is None else np.array(w0, dtype=float)
    c_all = rng.random((bn, n, s)) * scale if c0 is None else np.array(c0, dtype=float)
    nx_all = np.einsum("bij,bij->b", x, x)
    active = np.arange(bn)
    xa, w, c, nx = x, w_all.copy(), c_all.copy(), nx_all
    prev = None
    for it in range(max_iter):
        if not fix_w:
            a = xa @ c.transpose(0, 2, 1)
            bm = c @ c.transpose(0, 2, 1)
            for j in range(n):
                upd = w[:, :, j] + (a[:, :, j] - (w @ bm[:, :, j:j + 1])[:, :, 0]) / np.maximum(bm[:, j, j], 1e-300)[:, None]
                w[:, :, j] = np.maximum(upd, 1e-12)
        p = w.transpose(0, 2, 1) @ xa
        q = w.transpose(0, 2, 1) @ w
        for j in range(n):
            upd = c[:, j, :] + (p[:, j, :] - (q[:, j:j + 1, :] @ c)[:, 0]) / np.maximum(q[:, j, j], 1e-300)[:, None]
            c[:, j, :] = np.maximum(upd, 0.0)
        if it % 10 == 9:
            err = nx - 2.0 * np.einsum("bjs,bjs->b", p, c) + np.einsum("bjk,bjk->b", q, c @ c.transpose(0, 2, 1))
            if prev is not None:
                done = prev - err <= tol * nx
                if done.any():
                    w_all[active[done]] = w[done]
                    c_all[active[done]] = c[done]
                    keep = ~done
                    active, xa, w, c, nx, err = active[keep], xa[keep], w[keep], c[keep], nx[keep], err[keep]
                    if len(active) == 0:
                        break
            prev = err
    if len(active):
        w_all[active] = w
        c_all[active] = c
    return w_all, c_all


def _sk_once(x: np.ndarray, n: int, seed: int, max_iter: int, tol: float) -> tuple[np.ndarray, np.ndarray]:
    from sklearn.decomposition import NMF

    model = NMF(n_components=n, init="random", solver="cd", beta_loss="frobenius", max_iter=max_iter, tol=tol, random_state=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ConvergenceWarning on max_iter: the best restart is kept anyway
        ct = model.fit_transform(x.T)  # samples × n
    return model.components_.T, ct.T


def _nmf_batch(xs: np.ndarray, n: int, restarts: int, seed: int, max_iter: int, tol: float, solver: str) -> tuple[np.ndarray, np.ndarray]:
    """Best of `restarts` NMFs for each matrix of xs (B, m, S): W (B, m, n), C (B, n, S)."""
    bn = xs.shape[0]
    if solver == "hals":
        rng = np.random.default_rng([seed, n])
        x = np.repeat(xs, restarts, axis=0)
        w, c = _hals(x, n, rng, max_iter, tol)
        r = x - w @ c
        err = np.einsum("bij,bij->b", r, r).reshape(bn, restarts)
        idx = np.arange(bn) * restarts + err.argmin(axis=1)
        return w[idx], c[idx]
    if solver == "sklearn":
        ws, cs = [], []
        for b in range(bn):
            best = None
            for k in range(restarts):
                w, c = _sk_once(xs[b], n, seed * 1000 + 17 * n + k, max_iter, tol)
                e = float(np.sum((xs[b] - w @ c) ** 2))
                if best is None or e < best[0]:
                    best = (e, w, c)
            ws.append(best[1])
            cs.append(best[2])
        return np.stack(ws), np.stack(cs)
    raise ValueError(f"solver = {solver!r}: allowed 'hals' (batched numpy HALS) or 'sklearn' (scikit-learn NMF, cd)")


def _order_and_normalise(w: np.ndarray, c3: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = w.max(axis=0)
    s = np.where(s > 0, s, 1.0)
    w, c3 = w / s, c3 * s[None, :, None]
    n = w.shape[1]
    order = np.argsort([np.argmax(c3[:, j].mean(axis=0)) for j in range(n)], kind="stable")
    return w[:, order], c3[:, order]


def nmf(m: Any, n: int, restarts: int = 10, seed: int = 0, max_iter: int = 500, tol: float = 1e-6, solver: str = "hals") -> tuple[np.ndarray, np.ndarray]:
    """NMF M ≈ W C, best (least squared error) of `restarts` seeded random starts.

    `m` is (muscles, samples), or (trials, muscles, samples) for one W shared by all trials (the
    trials are concatenated in time; C per trial). Returns W (muscles × n) with **unit-max columns**
    and C: (n, samples), or (trials, n, samples) for 3-D input. Synergies are ordered by the time
    of their activation peak (mean over trials), i.e. in activation order. Deterministic for a
    given seed. `solver`: 'hals' (default; batched numpy HALS, fast) or 'sklearn' (scikit-learn's
    coordinate-descent NMF, one restart at a time; same objective).
    """
    a = _as_3d(m)
    three_d = np.asarray(m).ndim == 3
    n_trials, n_muscles, n_samples = a.shape
    if not (isinstance(n, (int, np.integer)) and 1 <= n <= n_muscles):
        raise ValueError(f"n = {n}: must be an integer in 1..{n_muscles}")
    if restarts < 1:
        raise ValueError(f"restarts = {restarts}: must be ≥ 1")
    x = np.concatenate(list(a), axis=1)[None]  # 1 × muscles × (trials · samples)
    w, c = _nmf_batch(x, int(n), restarts, seed, max_iter, tol, solver)
    c3 = c[0].reshape(n, n_trials, n_samples).transpose(1, 0, 2)
    w, c3 = _order_and_normalise(w[0], c3)
    return (w, c3) if three_d else (w, c3[0])


# Choice of N ---------------------------------------------------------------------------------

@dataclass
class NChoice:
    n: int  # the paper's rule (MODEL.md)
    n_vaf90: int  # the common rule: smallest N with mean VAF ≥ 0.90
    mean_r2: dict[int, float]
    anova_f: float
    anova_p: float
    step_p_holm: dict[int, float]  # N → Holm-adjusted p of the paired t-test N vs N + 1
    step_delta: dict[int, float]  # N → mean R²(N + 1) − mean R²(N)
    met: bool  # False when no N met the R² ≥ 0.95 rule (then n = the largest N tried)
    rule: str = (
        "smallest N with mean R² ≥ 0.95 whose step to N+1 is not significant (one-way ANOVA across N, "
        "post-hoc paired t-tests between neighbours, Holm correction, α = 0.05) or < 0.01"
    )


def _holm(p: Sequence[float]) -> list[float]:
    p = np.asarray(p, dtype=float)
    k = len(p)
    order = np.argsort(p)
    adj = np.empty(k)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (k - rank) * p[i]))
        adj[i] = running
    return adj.tolist()


def choose_n(r2_by_n: Mapping[int, Sequence[float]]) -> NChoice:
    """Choose N from per-trial R² (N → one value per trial), MODEL.md's rule; see the module doc."""
    from scipy import stats

    ns = sorted(r2_by_n)
    vals = {n: np.asarray(r2_by_n[n], dtype=float) for n in ns}
    mean = {n: float(vals[n].mean()) for n in ns}
    n_trials = len(vals[ns[0]])
    if n_trials >= 2 and len(ns) >= 2:
        groups = [vals[n] for n in ns]
        if all(np.ptp(g) == 0 for g in groups):
            f, p = (math.inf, 0.0) if len({float(g[0]) for g in groups}) > 1 else (0.0, 1.0)
        else:
            f, p = stats.f_oneway(*groups)
        raw = []
        for a, b in zip(ns[:-1], ns[1:]):
            d = vals[b] - vals[a]
            if np.all(d == d[0]):
                raw.append(0.0 if d[0] != 0 else 1.0)
            else:
                raw.append(float(stats.ttest_rel(vals[b], vals[a]).pvalue))
        adj = _holm(raw)
    else:  # one trial: no statistics, only the ΔR² rule
        f, p = float("nan"), float("nan")
        adj = [0.0] * (len(ns) - 1)
    anova_sig = not (p > ALPHA)  # NaN (one trial) counts as "cannot reject": steps judged by ΔR²
    step_p = {a: float(q) for a, q in zip(ns[:-1], adj)}
    step_d = {a: mean[b] - mean[a] for a, b in zip(ns[:-1], ns[1:])}
    chosen, met = ns[-1], False
    for n in ns:
        if mean[n] < R2_THRESHOLD:
            continue
        if n == ns[-1]:
            chosen, met = n, True
            break
        significant = anova_sig and step_p[n] <= ALPHA if n_trials >= 2 else True
        if not significant or step_d[n] < DELTA_R2:
            chosen, met = n, True
            break
    n90 = next((n for n in ns if mean[n] >= VAF_COMMON), ns[-1])
    return NChoice(chosen, n90, mean, float(f), float(p), step_p, step_d, met)


# Trapezoids ----------------------------------------------------------------------------------

def trapezoid(t: np.ndarray, onset_s: float, rise_end_s: float, plateau_end_s: float, offset_s: float, amplitude: float) -> np.ndarray:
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


def fit_trapezoid(t: Any, c: Any, min_phase_s: float | None = None, baseline: bool = False, secondary: str = "keep") -> dict[str, float]:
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
        raise ValueError(f"fit_trapezoid: t and c must be 1-D of the same length ≥ 5, got {t.shape}, {c.shape}")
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
        return dict(onset_s=mid - 2 * eps, rise_end_s=mid - eps, plateau_end_s=mid + eps, offset_s=mid + 2 * eps, amplitude=0.0, r2=1.0, **extra)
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
        starts.append([a0 - ramp / 2, ramp, max(a1 - a0 - ramp, 0.0), ramp, float(np.median(c_fit[above]))] + b0)
    starts.append([t[ipk] - 0.1 * span, 0.1 * span, 0.0, 0.1 * span, peak] + b0)
    best = None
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
    return dict(onset_s=float(on), rise_end_s=float(re), plateau_end_s=float(pe), offset_s=float(of), amplitude=float(a), r2=float(fit_r2), **extra)


# Extraction ----------------------------------------------------------------------------------

@dataclass
class SynergyAnalysis:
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
        return self.choice.n_vaf90

    def mean_pattern(self) -> np.ndarray:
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
    settings = dict(n_range=ns, restarts=int(restarts), seed=int(seed), max_iter=int(max_iter), tol=float(tol), solver=solver,
                    init="random uniform", nmf_sample_step=int(step), w_normalisation="unit max", n_rule=choice.rule,
                    n_forced=n is not None, muscle_scale=muscle_scale, trapezoid_secondary_bursts=secondary,
                    trapezoid_floor=floor,
                    trapezoid_diagnostics="floor (c ≈ b + trapezoid) and main-burst onset: reported, not in the drive")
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


# Synergy model file --------------------------------------------------------------------------

def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, Path):
        return _toml_value(str(v))
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _toml_key(k: str) -> str:
    k = str(k)
    return k if k and all(ch.isalnum() or ch in "_-" for ch in k) else _toml_value(k)


def _toml_table(name: str, d: Mapping[str, Any]) -> list[str]:
    lines = [f"[{name}]"]
    subs = []
    for k, v in d.items():
        if isinstance(v, Mapping) and v and any(isinstance(x, Mapping) for x in v.values()) or (isinstance(v, Mapping) and len(v) > 6):
            subs.append((k, v))
        else:
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    for k, v in subs:
        lines.append("")
        lines += _toml_table(f"{name}.{_toml_key(k)}", v)
    return lines


def versions() -> dict[str, str]:
    """Versions of synstand, its engine and the numeric libraries (for provenance)."""
    import numpy
    import scipy
    import sklearn

    import synstand

    out = {"synstand": synstand.__version__, "engine": synstand.ENGINE_VERSION, "python": platform.python_version(),
           "numpy": numpy.__version__, "scipy": scipy.__version__, "scikit-learn": sklearn.__version__}
    try:
        from importlib.metadata import version

        out["ezc3d"] = version("ezc3d")
    except Exception:  # not installed: no C3D input was read
        pass
    return out


def write_synergy_toml(path: str | Path, W: Any, patterns: Sequence[Mapping[str, Any]], provenance: Mapping[str, Any] | None = None,
                       muscle_names: Sequence[str] = MUSCLE_NAMES, min_weight: float = 0.0) -> Path:
    """Write a synergy model file (the format `Model.with_synergies` reads).

    W: (muscles × N) non-negative; patterns: one per synergy, either a trapezoid dict (onset_s,
    rise_end_s, plateau_end_s, offset_s, amplitude; extra keys such as r2 are ignored) or a sampled
    dict (t0_s, dt_s, values). Times are simulation time (s). Weights ≤ `min_weight` are left out
    (absent = 0). `provenance` goes into the `[provenance]` table (nested mappings become subtables);
    library versions are added under `provenance.versions` unless given.
    """
    w = np.asarray(W, dtype=float)
    if w.ndim != 2 or w.shape[0] != len(muscle_names):
        raise ValueError(f"W: expected shape ({len(muscle_names)}, N), got {w.shape}")
    if w.shape[1] != len(patterns):
        raise ValueError(f"W has {w.shape[1]} synergies but {len(patterns)} patterns were given")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("W: weights must be finite and ≥ 0")
    prov = dict(provenance or {})
    prov.setdefault("versions", versions())
    lines = ["# Synergy model file: written by synstand.synergy.write_synergy_toml", ""]
    lines += _toml_table("provenance", prov)
    for j, p in enumerate(patterns):
        weights = {m: float(w[i, j]) for i, m in enumerate(muscle_names) if w[i, j] > min_weight}
        if not weights:
            weights = {muscle_names[int(np.argmax(w[:, j]))]: 0.0}
        lines += ["", "[[synergy]]", f"weights = {_toml_value(weights)}"]
        keys_t = ("onset_s", "rise_end_s", "plateau_end_s", "offset_s", "amplitude")
        if all(k in p for k in keys_t):
            lines.append(f"trapezoid = {_toml_value({k: float(p[k]) for k in keys_t})}")
        elif all(k in p for k in ("t0_s", "dt_s", "values")):
            vals = [float(x) for x in np.asarray(p["values"], dtype=float)]
            lines.append(f"sampled = {_toml_value({'t0_s': float(p['t0_s']), 'dt_s': float(p['dt_s']), 'values': vals})}")
        else:
            raise ValueError(f"pattern {j + 1}: give trapezoid keys {keys_t} or sampled keys (t0_s, dt_s, values)")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    return out


def read_synergy_toml(path: str | Path) -> dict[str, Any]:
    """The file as data: {provenance, W (12 × N), patterns (list of dicts)}."""
    import tomllib

    d = tomllib.loads(Path(path).read_text())
    syn = d.get("synergy", [])
    w = np.zeros((len(MUSCLE_NAMES), len(syn)))
    pats = []
    for j, s in enumerate(syn):
        for m, v in s.get("weights", {}).items():
            w[MUSCLE_NAMES.index(m), j] = v
        pats.append(dict(s["trapezoid"]) if "trapezoid" in s else dict(s["sampled"]))
    return {"provenance": d.get("provenance", {}), "W": w, "patterns": pats}


# From trial files to a synergy model -----------------------------------------------------------

#: The analysis window used by default, s around seat-off. The paper's is −1.0 … +1.0 s
#: (`kinematics.WINDOW_S`); the reference subject's movement ends ≈ 1.3 s after seat-off and its
#: plantarflexor (S4) activity continues into quiet standing, so the default is widened to +1.5 s.
DEFAULT_WINDOW_S = (-1.0, 1.5)
#: Trapezoid fits of recorded trials: without the EMG baseline floor (`extract`'s `floor`).
TRIALS_FLOOR = "subtract"


@dataclass
class TrialsExtraction:
    prepared: Any  # inverse.Prepared
    analysis: SynergyAnalysis
    source: str  # "activations" (eq. 15) | "emg" (normalised envelopes of the recorded muscles)
    W12: np.ndarray  # (12, n): W with zero rows for muscles not in the analysed set
    t_seat_off_model_s: float  # the model reference's seat-off (simulation time)
    synthetic: bool
    paths: list[str]
    window_s: tuple[float, float]
    model_info: dict[str, Any] = field(default_factory=dict)
    reference_movement_s: tuple[float, float] = (float("nan"), float("nan"))  # reference motion's movement span, relative to its seat-off

    @property
    def window_cuts_movement(self) -> bool:
        a, b = self.reference_movement_s
        return bool(a < self.window_s[0] or b > self.window_s[1])

    def patterns_sim(self, kind: str = "trapezoid") -> list[dict]:
        """Temporal patterns in simulation time (seat-off ↦ the reference motion's seat-off).

        Trapezoids may extend beyond the analysis window (a fitted offset after its end); sampled
        patterns are the mean C over the window and are zero outside it."""
        off = self.t_seat_off_model_s
        if kind == "trapezoid":
            return [{k: (v + off if k.endswith("_s") else v) for k, v in tr.items()} for tr in self.analysis.trapezoids]
        if kind == "sampled":
            t = self.analysis.t
            mc = self.analysis.mean_pattern()
            return [dict(t0_s=float(t[0] + off), dt_s=float(np.median(np.diff(t))), values=mc[j].tolist()) for j in range(self.analysis.n)]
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
) -> TrialsExtraction:
    """C3D trials → EMG envelopes, kinematics, inverse dynamics, eq. (15) → synergy analysis.

    `mapping`: a label-mapping file or dict (default: `mapping.toml` beside the first trial if there
    is one, else `io.DEFAULT_MAPPING`). `source`: analyse the eq. (15) activations (12 muscles, the
    paper's pipeline) or the normalised EMG envelopes of the recorded muscles only. `muscle_scale`
    (`extract`): "peak" (default) factorises each muscle scaled to its peak over the session, "none"
    the activations in activation units. `floor` (`extract`): "subtract" (default) fits each
    temporal pattern as floor + trapezoid and drives with the trapezoid, "none" fits the
    trapezoid alone. `progress(stage, done, total)`."""
    from synstand import inverse, io as sio
    from synstand.model import Model

    if source not in ("activations", "emg"):
        raise ValueError(f"source = {source!r}: allowed 'activations' or 'emg'")
    paths = [Path(p) for p in paths]
    if not paths:
        raise ValueError("no trial files given")
    if mapping is None:
        cand = paths[0].parent / "mapping.toml"
        mapping = cand if cand.is_file() else None
    mp = mapping if isinstance(mapping, Mapping) else sio.load_mapping(mapping)
    model = Model.default() if model is None else model
    trials = []
    for k, p in enumerate(paths):
        trials.append(sio.read_trial(p, mp))
        if progress:
            progress("read", k + 1, len(paths))
    prep = inverse.prepare(trials, model, window_s=window_s, closed_loop=closed_loop,
                           progress=(lambda d, t: progress("kinematics", d, t)) if progress else None)
    data = prep.activations if source == "activations" else prep.envelopes
    ana = extract(data, n_range=[k for k in n_range if k <= data.shape[1]], restarts=restarts, seed=seed, t=prep.t_rel, n=n,
                  muscle_scale=muscle_scale, floor=floor, progress=(lambda d, t: progress("nmf", d, t)) if progress else None)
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
    span = (float(ref["t"][moving[0]] - t_so), float(ref["t"][moving[-1]] - t_so)) if len(moving) else (float("nan"), float("nan"))
    return TrialsExtraction(prep, ana, source, w12, t_so, synthetic, [str(p) for p in paths], tuple(window_s), info, span)


def write_extraction(path: str | Path, ex: TrialsExtraction, kind: str = "trapezoid", extra_provenance: Mapping[str, Any] | None = None) -> Path:
    """The synergy model file of an extraction, with provenance (inputs with their SHA-256, settings, versions)."""
    import hashlib

    a, p = ex.analysis, ex.prepared
    prov: dict[str, Any] = {
        "generator": "synstand extract (synstand.synergy.from_trials)",
        "synthetic_inputs": ex.synthetic,
    }
    if ex.synthetic:
        prov["note"] = ("extracted from synthetic trials (the reference subject): they show the pipeline recovers what was put "
                        "in, not the paper's physiology")
    prov["model"] = ex.model_info
    prov["inputs"] = {Path(f).name: hashlib.sha256(Path(f).read_bytes()).hexdigest() for f in ex.paths}
    prov["settings"] = dict(a.settings, source=ex.source, window_s=list(ex.window_s), pattern_kind=kind,
                            emg_normalisation=p.normalisation, closed_loop_torque_subtracted=bool(np.any(p.extra_torque != 0)),
                            seat_off_mapped_to_s=ex.t_seat_off_model_s,
                            reference_movement_from_seat_off_s=[round(x, 4) for x in ex.reference_movement_s])
    prov["result"] = {"n": a.n, "n_vaf90": a.n_vaf90, "mean_r2_by_n": {str(k): round(float(v), 6) for k, v in a.choice.mean_r2.items()},
                      "pooled_r2": round(float(a.pooled_r2), 6), "infeasible_frames": p.solution.n_infeasible,
                      "frames": int(len(p.solution.feasible))}
    diag = {}
    for j, tr in enumerate(ex.patterns_sim("trapezoid")):
        d = {k: round(float(tr[k]), 6) for k in ("floor", "main_burst_onset_s", "secondary_peak_s") if k in tr}
        if "secondary_bursts" in tr:
            d["secondary_bursts"] = int(tr["secondary_bursts"])
        diag[f"S{j + 1}"] = d
    if any(diag.values()):
        prov["result"]["trapezoid_diagnostics"] = diag  # not in the drive (simulation time)
    if extra_provenance:
        prov.update(extra_provenance)
    return write_synergy_toml(path, ex.W12, ex.patterns_sim(kind), prov)
