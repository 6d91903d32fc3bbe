"""The Python view of the model: load, change, query. Numerics are in the Rust core."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from synstand import _core
from synstand._util.files import read_text_bounded
from synstand.errors import ModelFileError, ModelFileNotFoundError

#: The largest synergy file read (as the core's model and data files: 64 MiB).
_MAX_FILE_BYTES = 64 << 20

#: The environment variable naming data folders a model file's files may come from, besides
#: its own folder (see `Model.from_toml`).
DATA_PATH_ENV = "SYNSTAND_DATA_PATH"


def data_path_from_env() -> list[str]:
    """The folders of `SYNSTAND_DATA_PATH` (`os.pathsep`-separated; empty entries skipped)."""
    return [d for d in os.environ.get(DATA_PATH_ENV, "").split(os.pathsep) if d]


#: The model files in a source checkout (crates/synstand-core/assets, which the repository's
#: models/ links to). An installed wheel has no such folder: the core embeds these files
#: (`Model.default`, `Model.variant`, `_core.embedded_file`).
MODELS_DIR = Path(__file__).resolve().parents[2] / "crates" / "synstand-core" / "assets"


@dataclass(frozen=True)
class Segment:
    """One body segment's geometry and inertia (shank, thigh, pelvis, HAT)."""

    name: str
    length_m: float
    mass_kg: float
    com_from_distal_m: float
    inertia_kgm2: float  # about the segment's own CoM


@dataclass(frozen=True)
class InverseDynamics:
    """Result of `Model.inverse_dynamics`: actuator torques and the chair and floor reactions."""

    torque: np.ndarray  # joint torques the actuators must supply, (T, 4) or (4,), N·m
    force_chair: np.ndarray  # chair force on the hip, (T, 2) or (2,), N
    force_floor: np.ndarray  # ground reaction on the fixed feet, (T, 2) or (2,), N


def _vec(a: Any) -> np.ndarray:
    """A contiguous float64 array (the core reads arrays in place)."""
    return np.ascontiguousarray(a, dtype=np.float64)


def _frames(a: Any, name: str) -> tuple[np.ndarray, bool]:
    x = np.ascontiguousarray(a, dtype=np.float64)
    single = x.ndim == 1
    x2 = x.reshape(1, -1) if single else x
    if x2.ndim != 2 or x2.shape[1] != 4:
        raise _core.SynstandError(f"{name}: expected shape (4,) or (T, 4), got {x.shape}")
    return x2, single


class Model:
    """Immutable model parameters (a Rust `Model`). Change with `replace`."""

    __slots__ = ("_m",)

    def __init__(self, core: _core.Model):
        self._m = core

    # Construction ----------------------------------------------------------------------
    @classmethod
    def default(cls) -> Model:
        """The repository's default model (models/default.toml, embedded in the core)."""
        return cls(_core.Model.default())

    @classmethod
    def from_toml(cls, path: str | Path, *, data_path: Sequence[str | Path] = ()) -> Model:
        """Load a model file. The files it names (`extends`, `reference.file`, `synergies.file`)
        must be inside its folder (the folder of the file it resolves to) or inside a data
        folder: one of `data_path` or of the environment variable `SYNSTAND_DATA_PATH` (folders
        separated by `os.pathsep`), searched in that order after the model's own folder. A name
        that leaves them (`..`, an absolute path, a symbolic link pointing elsewhere) is a
        `ModelFileError` naming the field and the name as written."""
        dirs = [str(d) for d in data_path] + data_path_from_env()
        return cls(_core.Model.from_toml(str(path), dirs))

    @classmethod
    def variant(cls, name: str) -> Model:
        """A named variant of the default model, embedded in the core like the default:
        "reference_impedance" (impedance about the reference, its own synergies), "paper_literal"."""
        return cls(_core.Model.variant(name))

    def replace(self, changes: Mapping[str, float | bool | str]) -> Model:
        """A copy with parameters changed by dotted path, e.g. {"chair.height_m": 0.5}."""
        if not isinstance(changes, Mapping):
            raise _core.SynstandError(
                f"changes = {changes!r}: expected a mapping {{dotted path: number | bool | text}}"
            )
        return Model(self._m.replace(dict(changes)))

    def passive_chain(self) -> Model:
        """A copy that is the rigid chain only: no muscle force, postural or stance control,
        impedance or short-range stiffness, joint resistance, chair or contact stop (for energy
        checks and skeleton-only benchmarks)."""
        changes: dict[str, float | bool | str] = {
            "muscle_law.strength_scale": 0.0,
            "postural.enabled": False,
            "impedance.form": "none",
            "resistance.limit_stiffness_nm": 0.0,
            "chair.enabled": False,
            "outcome.runaway_speed_radps": 1e4,
            "intrinsic.enabled": False,
            "stance.enabled": False,
            "outcome.stop_at_body_contact": False,
            "foot.cop_limit": False,  # the chain's base pinned, as eq. (1) has it
        }
        changes.update({f"resistance.damping_nms_per_rad.{j}": 0.0 for j in _core.JOINT_NAMES})
        return self.replace(changes)

    def with_synergies(self, path: str | Path) -> Model:
        """A copy driven by the synergy file at `path` (TOML, see `synstand.synergy`)."""
        p = Path(path)
        text = read_text_bounded(p, "synergy file", _MAX_FILE_BYTES, (ModelFileError, ModelFileNotFoundError))
        return Model(self._m.with_synergy_toml(text, str(p)))

    # Parameters --------------------------------------------------------------------------
    def params(self) -> list[tuple[str, float, str, float, float]]:
        """[(dotted path, value, unit, min, max)] for every numeric parameter."""
        return self._m.params()

    def choices(self) -> list[tuple[str, str]]:
        """[(dotted path, value)] of the text-valued parameters (e.g. impedance.form)."""
        return self._m.choices()

    def get(self, path: str) -> float:
        """The value of a numeric parameter or a 0/1 switch by dotted path."""
        return self._m.get(path)

    @property
    def name(self) -> str:
        """The model's name."""
        return self._m.name

    @property
    def n_synergies(self) -> int:
        """Number of synergies N."""
        return self._m.n_synergies

    @property
    def sources(self) -> list[tuple[str, str]]:
        """[(file, sha256)] of the synergy and reference files the model was built from."""
        return self._m.sources

    @property
    def segments(self) -> list[Segment]:
        """The four segments, shank → HAT."""
        return [Segment(*s) for s in self._m.segments]

    @property
    def ankle_height_m(self) -> float:
        """Height of the ankle joint (the chain's base) above the floor, m."""
        return self._m.ankle_height_m

    @property
    def gravity_mps2(self) -> float:
        """Gravitational acceleration, m/s²."""
        return self._m.gravity_mps2

    def synergies(self) -> list[dict]:
        """One dict per synergy: weights, pattern, onset shift, amplitude scale."""
        return self._m.synergies()

    def reference(self) -> dict[str, np.ndarray]:
        """The reference motion: {"t": (T,), "q": (T, 4), "qd": (T, 4)}."""
        return self._m.reference()

    # Rigid-body dynamics (no muscles, passive terms or chair) -------------------------------
    def mass_matrix(self, q: Any) -> np.ndarray:
        """M(θ), the 4 × 4 joint-space mass matrix of the rigid chain."""
        return self._m.mass_matrix(_vec(q))

    def bias_forces(self, q: Any, qd: Any) -> np.ndarray:
        """h(θ, θ̇) + g(θ), so that M q̈ + bias = τ."""
        return self._m.bias_forces(_vec(q), _vec(qd))

    def rigid_forward_dynamics(self, q: Any, qd: Any, tau: Any) -> np.ndarray:
        """θ̈ of the rigid chain under joint torques τ (no muscles, passive terms, chair)."""
        return self._m.rigid_forward_dynamics(_vec(q), _vec(qd), _vec(tau))

    def rigid_inverse_dynamics(self, q: Any, qd: Any, qdd: Any) -> np.ndarray:
        """τ that gives the rigid chain the acceleration θ̈ (no muscles, passive terms, chair)."""
        return self._m.rigid_inverse_dynamics(_vec(q), _vec(qd), _vec(qdd))

    # Full model ---------------------------------------------------------------------------
    def inverse_dynamics(self, q: Any, qd: Any, qdd: Any) -> InverseDynamics:
        """Joint torques needed with the passive terms and the chair, and the reaction forces."""
        (q2, single), (qd2, _), (qdd2, _) = _frames(q, "q"), _frames(qd, "qd"), _frames(qdd, "qdd")
        d = self._m.inverse_dynamics_frames(q2, qd2, qdd2)
        if single:
            return InverseDynamics(d["torque"][0], d["force_chair"][0], d["force_floor"][0])
        return InverseDynamics(d["torque"], d["force_chair"], d["force_floor"])

    def muscle_torque_map(self, q: Any, qd: Any) -> tuple[np.ndarray, np.ndarray]:
        """τ_mus = B m + τ_PE per frame: (B (T, 4, 12), τ_PE (T, 4))."""
        (q2, _), (qd2, _) = _frames(q, "q"), _frames(qd, "qd")
        b, tpe, _, _ = self._m.muscle_torque_map(q2, qd2)
        return b, tpe

    def muscle_lengths(self, q: Any, qd: Any) -> tuple[np.ndarray, np.ndarray]:
        """Normalised muscle lengths l̃ and velocities ṽ per frame, (T, 12) each."""
        (q2, _), (qd2, _) = _frames(q, "q"), _frames(qd, "qd")
        _, _, ln, vn = self._m.muscle_torque_map(q2, qd2)
        return ln, vn

    def com(self, q: Any) -> np.ndarray:
        """CoM (x, y) of the four moving segments, m: (2,) or (T, 2)."""
        q2, single = _frames(q, "q")
        c = self._m.com_frames(q2)
        return c[0] if single else c

    def joint_positions(self, q: Any) -> np.ndarray:
        """Points ankle, knee, hip, lumbar, head_top: (5, 2) or (T, 5, 2)."""
        q2, single = _frames(q, "q")
        p = self._m.joint_positions_frames(q2)
        return p[0] if single else p

    def energy(self, q: Any, qd: Any) -> tuple[float, float]:
        """(kinetic, potential) energy of the rigid chain, J."""
        return self._m.energy(_vec(q), _vec(qd))

    @property
    def core(self) -> _core.Model:
        """The Rust model (`synstand._core.Model`)."""
        return self._m

    def __repr__(self) -> str:
        return f"Model({self.name!r}, {self.n_synergies} synergies)"
