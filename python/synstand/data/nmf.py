"""Non-negative matrix factorisation and the choice of N (docs/model.md §5, step 3 and
"EMG and synergy practice"). Imports nothing from the package.

- `nmf`: M ≈ W C (batched numpy HALS, or scikit-learn's coordinate descent), best of several
  seeded restarts. **W columns are normalised to unit maximum** (the strongest muscle of each
  synergy has weight 1; C carries the activation scale), so a synergy file's weights are in
  [0, 1] and a trapezoid amplitude is the activation of that synergy's strongest muscle.
- `r2`: the coefficient of determination as uncentred VAF, R² = 1 − ‖M − WC‖² / ‖M‖².
- `choose_n`: the paper's choice of N (docs/model.md): NMF per trial for N = 1…8; the smallest N whose
  mean R² ≥ 0.95 and whose step to N + 1 is either not significant (one-way ANOVA of the per-trial
  R² across N, then post-hoc paired t-tests between neighbouring N with Holm's correction over the
  neighbour pairs, α = 0.05) or smaller than ΔR² = 0.01. The common rule (smallest N with mean
  VAF ≥ 0.90) is reported beside it.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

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
        raise ValueError(
            f"activations: expected (muscles, samples) or (trials, muscles, samples), got shape {a.shape}"
        )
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


def _hals(
    x: np.ndarray,
    n: int,
    rng: np.random.Generator,
    max_iter: int,
    tol: float,
    w0: np.ndarray | None = None,
    fix_w: bool = False,
    c0: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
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
                upd = (
                    w[:, :, j]
                    + (a[:, :, j] - (w @ bm[:, :, j : j + 1])[:, :, 0])
                    / np.maximum(bm[:, j, j], 1e-300)[:, None]
                )
                w[:, :, j] = np.maximum(upd, 1e-12)
        p = w.transpose(0, 2, 1) @ xa
        q = w.transpose(0, 2, 1) @ w
        for j in range(n):
            upd = (
                c[:, j, :]
                + (p[:, j, :] - (q[:, j : j + 1, :] @ c)[:, 0]) / np.maximum(q[:, j, j], 1e-300)[:, None]
            )
            c[:, j, :] = np.maximum(upd, 0.0)
        if it % 10 == 9:
            err = (
                nx
                - 2.0 * np.einsum("bjs,bjs->b", p, c)
                + np.einsum("bjk,bjk->b", q, c @ c.transpose(0, 2, 1))
            )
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

    model = NMF(
        n_components=n,
        init="random",
        solver="cd",
        beta_loss="frobenius",
        max_iter=max_iter,
        tol=tol,
        random_state=seed,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ConvergenceWarning on max_iter: the best restart is kept anyway
        ct = model.fit_transform(x.T)  # samples × n
    return model.components_.T, ct.T


def _nmf_batch(
    xs: np.ndarray, n: int, restarts: int, seed: int, max_iter: int, tol: float, solver: str
) -> tuple[np.ndarray, np.ndarray]:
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
            best: Any = None
            for k in range(restarts):
                w, c = _sk_once(xs[b], n, seed * 1000 + 17 * n + k, max_iter, tol)
                e = float(np.sum((xs[b] - w @ c) ** 2))
                if best is None or e < best[0]:
                    best = (e, w, c)
            ws.append(best[1])
            cs.append(best[2])
        return np.stack(ws), np.stack(cs)
    raise ValueError(
        f"solver = {solver!r}: allowed 'hals' (batched numpy HALS) or 'sklearn' (scikit-learn NMF, cd)"
    )


def _order_and_normalise(w: np.ndarray, c3: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = w.max(axis=0)
    s = np.where(s > 0, s, 1.0)
    w, c3 = w / s, c3 * s[None, :, None]
    n = w.shape[1]
    order = np.argsort([np.argmax(c3[:, j].mean(axis=0)) for j in range(n)], kind="stable")
    return w[:, order], c3[:, order]


def nmf(
    m: Any,
    n: int,
    restarts: int = 10,
    seed: int = 0,
    max_iter: int = 500,
    tol: float = 1e-6,
    solver: str = "hals",
) -> tuple[np.ndarray, np.ndarray]:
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
    """`choose_n`'s result: the paper's N, the common rule's, and the statistics behind them."""

    n: int  # the paper's rule (docs/model.md)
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


def _holm(p: Sequence[float] | np.ndarray) -> list[float]:
    p = np.asarray(p, dtype=float)
    k = len(p)
    order = np.argsort(p)
    adj = np.empty(k)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (k - rank) * p[i]))
        adj[i] = running
    return adj.tolist()


def choose_n(r2_by_n: Mapping[int, Sequence[float] | np.ndarray]) -> NChoice:
    """Choose N from per-trial R² (N → one value per trial), docs/model.md's rule; see the module doc."""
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
