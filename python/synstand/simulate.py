"""`simulate`: one forward run of the closed-loop model (Rust core), numpy out."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Iterable, Mapping, Sequence

import numpy as np

from synstand import _core
from synstand.errors import ParameterError
from synstand.model import Model

if TYPE_CHECKING:
    import polars as pl

TRAJECTORY_FIELDS = (
    "t",
    "q",
    "qd",
    "qdd",
    "reference_q",
    "reference_qd",
    "synergy_activation",
    "activation",
    "torque_muscle",
    "torque_postural",
    "torque_impedance",
    "torque_intrinsic",
    "torque_tone",
    "torque_resistance",
    "force_chair",
    "force_floor",
    "com",
    "cop_x",
    "torque_foot",
)


@dataclass(frozen=True)
class Trajectory:
    """One row per accepted 1 ms step (plus the final state). SI units, radians."""

    t: np.ndarray  # (T,) s
    q: np.ndarray  # (T, 4) rad: ankle, knee, hip, trunk
    qd: np.ndarray  # (T, 4) rad/s
    qdd: np.ndarray  # (T, 4) rad/s²
    reference_q: np.ndarray  # (T, 4) rad
    reference_qd: np.ndarray  # (T, 4) rad/s
    synergy_activation: np.ndarray  # (T, N): α_j c_j(t − δ_j)
    activation: np.ndarray  # (T, 12) muscle activations m_i
    torque_muscle: np.ndarray  # (T, 4) N·m
    torque_postural: np.ndarray  # (T, 4) N·m (delayed PID)
    torque_impedance: np.ndarray  # (T, 4) N·m (the older joint impedances, a variant)
    torque_intrinsic: np.ndarray  # (T, 4) N·m (short-range stiffness of active muscle)
    torque_tone: np.ndarray  # (T, 4) N·m (the stance tone's part of torque_muscle)
    torque_resistance: np.ndarray  # (T, 4) N·m (−D, joint resistance)
    force_chair: np.ndarray  # (T, 2) N, on the hip
    force_floor: np.ndarray  # (T, 2) N, ground reaction on the feet
    com: np.ndarray  # (T, 2) m, CoM of the four moving segments
    cop_x: np.ndarray  # (T,) m, the floor's CoP from the ankle (NaN where the floor pulls)
    torque_foot: np.ndarray  # (T,) N·m, ankle torque the floor could not react (foot.cop_limit)

    def __len__(self) -> int:
        return len(self.t)

    def columns(self) -> dict[str, np.ndarray]:
        """{field name: array} of every field, in `TRAJECTORY_FIELDS` order."""
        return {f: getattr(self, f) for f in TRAJECTORY_FIELDS}


@dataclass(frozen=True)
class Outcome:
    """How a run ended: the paper's label, the strategy, stays-up and the metrics."""

    label: str  # stood_up | fell_forward | fell_backward | unable_to_lift | diverged
    strategy: str  # momentum | stabilisation | none
    stays_up: bool
    fall_direction: str  # forward | backward | down | "" (after success; not part of the label)
    metrics: dict[str, float] = field(default_factory=dict)
    #: Why the run ended (`_core.STOP_REASONS`): horizon | diverged | body_contact | later_fall |
    #: unrecoverable_exit | success | still | feet_off_floor | fallen_onto_chair; its time is
    #: metrics["end_time_s"].
    stop_reason: str = "horizon"

    @classmethod
    def from_dict(cls, d: dict) -> Outcome:
        """From the core's outcome dict."""
        return cls(
            d["label"],
            d["strategy"],
            d["stays_up"],
            d["fall_direction"],
            dict(d["metrics"]),
            d["stop_reason"],
        )


@dataclass(frozen=True)
class Result:
    """One run: its trajectory (None unless recorded) and its outcome."""

    trajectory: Trajectory | None
    outcome: Outcome


def _is_number(v: object) -> bool:
    """A real number that is not a bool (numpy's included); NaN and infinities count here."""
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


def _finite(v: object, what: str, unit: str) -> float:
    if not _is_number(v):
        raise ParameterError(f"{what} = {v!r}: expected a finite number{unit}, got {type(v).__name__}")
    x = float(v)  # type: ignore[arg-type]
    if not math.isfinite(x):
        raise ParameterError(
            f"{what} = {x}: not a finite number (a synergy left out keeps its nominal value){unit}"
        )
    return x


def _per_synergy(
    values: Sequence[float] | Mapping[int, float] | None, n: int, name: str, unit: str = ""
) -> list[float | None] | None:
    """One entry per synergy (None: keep the model's value) from a sequence of N numbers or a
    {synergy number 1..=N: number} mapping. NaN, infinities, bools and other types are refused."""
    if values is None:
        return None
    u = f" (unit {unit})" if unit else ""
    if isinstance(values, Mapping):
        out: list[float | None] = [None] * n
        for k, v in values.items():
            if not isinstance(k, numbers.Integral) or isinstance(k, (bool, np.bool_)) or not 1 <= k <= n:
                raise ParameterError(
                    f"{name}: synergy {k!r} does not exist: keys are synergy numbers, ints in 1..={n}"
                )
            out[int(k) - 1] = _finite(v, f"{name}[{int(k)}]", u)
        return out
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise ParameterError(
            f"{name} = {values!r}: expected {n} numbers (one per synergy) or {{synergy number: number}}"
        )
    vals: list[float | None] = [_finite(v, f"{name}[{j}]", u) for j, v in enumerate(values)]
    if len(vals) != n:
        raise ParameterError(f"{name}: {len(vals)} values given, the model has {n} synergies")
    return vals


def simulate(
    model: Model,
    onset_shifts_s: Sequence[float] | Mapping[int, float] | None = None,
    amplitude_scales: Sequence[float] | Mapping[int, float] | None = None,
    duration_s: float | None = None,
    record: bool = True,
) -> Result:
    """Run the model for `duration_s` (default: the model's `simulation.duration_s`). Shifts δ_j (s)
    and scales α_j: one per synergy, or {synergy number: value}."""
    n = model.n_synergies
    if not isinstance(record, (bool, np.bool_)):
        raise _core.SynstandError(f"record = {record!r}: expected True or False")
    duration = (
        model.get("simulation.duration_s")
        if duration_s is None
        else _finite(duration_s, "duration_s", " (unit s)")
    )
    traj, outcome = _core.simulate(
        model.core,
        _per_synergy(onset_shifts_s, n, "onset_shifts_s", "s"),
        _per_synergy(amplitude_scales, n, "amplitude_scales"),
        duration,
        bool(record),
    )
    return Result(Trajectory(**traj) if traj is not None else None, Outcome.from_dict(outcome))


def trajectory_frame(result: Result) -> "pl.DataFrame":
    """The trajectory as a Polars DataFrame, one row per frame: t, q_<joint>, qd_<joint>,
    qdd_<joint>, reference_q_<joint>, reference_qd_<joint>, synergy_<j>, activation_<muscle>,
    torque_<kind>_<joint>, force_chair_x/y, force_floor_x/y, com_x/y, cop_x, torque_foot (SI units,
    radians)."""
    import polars as pl

    tr = result.trajectory
    if tr is None:
        raise _core.SynstandError("this result has no trajectory: simulate with record=True")
    cols: dict[str, np.ndarray] = {"t": tr.t}
    for f in ("q", "qd", "qdd", "reference_q", "reference_qd"):
        a = getattr(tr, f)
        cols.update({f"{f}_{j}": a[:, k] for k, j in enumerate(_core.JOINT_NAMES)})
    cols.update(
        {f"synergy_{j + 1}": tr.synergy_activation[:, j] for j in range(tr.synergy_activation.shape[1])}
    )
    cols.update({f"activation_{m}": tr.activation[:, i] for i, m in enumerate(_core.MUSCLE_NAMES)})
    for kind in ("muscle", "postural", "impedance", "resistance"):
        a = getattr(tr, f"torque_{kind}")
        cols.update({f"torque_{kind}_{j}": a[:, k] for k, j in enumerate(_core.JOINT_NAMES)})
    for f in ("force_chair", "force_floor", "com"):
        a = getattr(tr, f)
        cols.update({f"{f}_x": a[:, 0], f"{f}_y": a[:, 1]})
    cols.update({"cop_x": tr.cop_x, "torque_foot": tr.torque_foot})
    return pl.DataFrame({k: np.ascontiguousarray(v, dtype=np.float64) for k, v in cols.items()})
