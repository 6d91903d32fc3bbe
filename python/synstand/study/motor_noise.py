"""Motor noise: does the nominal rise survive the person's own trial-to-trial variability?

A person who stands up does so in every trial, although no two trials drive the muscles alike.
The reference subject's trials vary each synergy's amplitude by α_j ~ 1 + N(0, σ_α) and its onset
by δ_j ~ N(0, σ_δ) (`synstand.data.subject.Variability`: σ_α = 8 %, σ_δ = 15 ms). Here the
model is run, closed loop and to its horizon, with `n_draws` such draws on top of its set's own
scales and shifts, and each run's outcome class is counted: the share that stands and stays up is
the rise's robustness to motor noise. Three modes separate the two sources: both, amplitudes only,
onsets only (each with the same draws, the other source zeroed).

This is a study of the nominal rise, not part of the calibration rule (which reads no onset shift).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from synstand import _core
from synstand.data.subject import Variability
from synstand.model import Model

MODES = ("amplitude and onset", "amplitude only", "onset only")
DEFAULT_DRAWS = 200


@dataclass
class NoiseResult:
    """One mode's runs: how many of `n_draws` ended in each outcome class."""

    mode: str
    n_draws: int
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def stand_and_stay_up(self) -> int:
        """Runs that stood up and stayed up to the horizon."""
        return sum(v for k, v in self.counts.items() if k.startswith("stood_up") and k.endswith("stays up"))

    def row(self) -> dict[str, Any]:
        """A flat, JSON-able summary."""
        return {
            "mode": self.mode,
            "n_draws": self.n_draws,
            "stand_and_stay_up": self.stand_and_stay_up,
            "counts": dict(sorted(self.counts.items(), key=lambda kv: -kv[1])),
        }


def draws(n_synergies: int, n_draws: int, seed: int, var: Variability) -> tuple[np.ndarray, np.ndarray]:
    """(α, δ), each (n_draws, n_synergies): the subject's trial draws (`subject.generate`'s law)."""
    if n_draws < 1:
        raise _core.SynstandError(f"n_draws = {n_draws}: allowed is an integer ≥ 1")
    rng = np.random.default_rng(seed)
    alpha = 1.0 + var.amplitude_sd * rng.standard_normal((n_draws, n_synergies))
    delta = var.onset_sd_s * rng.standard_normal((n_draws, n_synergies))
    return alpha, delta


def outcome_class(label: str, strategy: str, stays_up: bool, fall_direction: str) -> str:
    """One run's class: e.g. "stood_up stabilisation, stays up", "stood_up momentum, falls
    backward", "fell_forward"."""
    if label != "stood_up":
        return label
    return f"stood_up {strategy}, " + ("stays up" if stays_up else f"falls {fall_direction or 'later'}")


def run(
    model: Model,
    n_draws: int = DEFAULT_DRAWS,
    seed: int = 0,
    variability: Variability = Variability(),
    threads: int = 2,
) -> list[NoiseResult]:
    """The three modes (`MODES`) of `n_draws` runs each, on the parallel sweep engine."""
    n = model.n_synergies
    syn = model.synergies()
    shift0 = np.array([float(s["onset_shift_s"]) for s in syn])
    scale0 = np.array([float(s["amplitude_scale"]) for s in syn])
    alpha, delta = draws(n, n_draws, seed, variability)
    cols = [f"synergy.{k}.amplitude_scale" for k in range(1, n + 1)]
    cols += [f"synergy.{k}.onset_shift_s" for k in range(1, n + 1)]
    out = []
    for mode in MODES:
        a = alpha if mode != "onset only" else np.ones_like(alpha)
        d = delta if mode != "amplitude only" else np.zeros_like(delta)
        table = np.ascontiguousarray(np.hstack([scale0 * a, shift0 + d]))
        r = _core.SweepEngine(model.core, [(cols, table)], None, threads).run(0, n_draws)
        counts = Counter(
            outcome_class(
                _core.LABEL_NAMES[lab],
                _core.STRATEGY_NAMES[st],
                bool(up),
                _core.FALL_DIRECTIONS[fd],
            )
            for lab, st, up, fd in zip(
                r["label"], r["strategy"], r["stays_up"], r["fall_direction"], strict=True
            )
        )
        out.append(NoiseResult(mode, n_draws, dict(counts)))
    return out
