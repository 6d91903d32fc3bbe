"""Type stubs of the Rust extension `synstand._core` (crates/synstand-py), checked against the built
module by `stubtest synstand._core` (`make lint`)."""

from typing import Any, Callable, Sequence, final

import numpy as np
import numpy.typing as npt

_F64 = npt.NDArray[np.float64]

__all__ = [
    "Model",
    "simulate",
    "embedded_file",
    "solve_activation_frames",
    "classify",
    "SweepEngine",
    "model_digest",
    "LABEL_NAMES",
    "STRATEGY_NAMES",
    "FALL_DIRECTIONS",
    "STOP_REASONS",
    "SynstandError",
    "ENGINE_VERSION",
    "ENGINE_ISA",
    "JOINT_NAMES",
    "MUSCLE_NAMES",
    "SEGMENT_NAMES",
    "METRIC_NAMES",
    "SWITCH_PATHS",
    "VARIANTS",
    "MAX_THREADS",
    "MAX_TRAJECTORY_VALUES",
    "MAX_EXTENDS_DEPTH",
    "MAX_POINTS_PER_CALL",
    "_guard_selftest",
]

ENGINE_VERSION: str
ENGINE_ISA: str
JOINT_NAMES: list[str]
MUSCLE_NAMES: list[str]
SEGMENT_NAMES: list[str]
METRIC_NAMES: list[str]
LABEL_NAMES: list[str]
STRATEGY_NAMES: list[str]
FALL_DIRECTIONS: list[str]
STOP_REASONS: list[str]
SWITCH_PATHS: list[str]
VARIANTS: list[str]
MAX_THREADS: int
MAX_TRAJECTORY_VALUES: int
MAX_EXTENDS_DEPTH: int
MAX_POINTS_PER_CALL: int

# The base of the hierarchy of synstand.errors, re-exported under its old name.
from synstand.errors import SynstandError as SynstandError

@final
class Model:
    @staticmethod
    def default() -> Model: ...
    @staticmethod
    def variant(name: str) -> Model:
        """A named variant of the default model: one of `VARIANTS` ("reference_impedance", "paper_literal")."""
    @staticmethod
    def from_toml(path: str, data_dirs: list[str] = ...) -> Model:
        """Load a model file; the files it names must be inside its folder or one of `data_dirs`."""
    def replace(self, changes: dict[str, float | bool | str]) -> Model: ...
    def with_synergy_toml(self, text: str, file: str) -> Model: ...
    def params(self) -> list[tuple[str, float, str, float, float]]: ...
    def choices(self) -> list[tuple[str, str]]: ...
    def get(self, path: str) -> float: ...
    @property
    def name(self) -> str: ...
    @property
    def n_synergies(self) -> int: ...
    @property
    def sources(self) -> list[tuple[str, str]]: ...
    @property
    def ankle_height_m(self) -> float: ...
    @property
    def gravity_mps2(self) -> float: ...
    @property
    def segments(self) -> list[tuple[str, float, float, float, float]]: ...
    def synergies(self) -> list[dict[str, Any]]: ...
    def reference(self) -> dict[str, _F64]: ...
    def mass_matrix(self, q: _F64) -> _F64: ...
    def bias_forces(self, q: _F64, qd: _F64) -> _F64: ...
    def rigid_forward_dynamics(self, q: _F64, qd: _F64, tau: _F64) -> _F64: ...
    def rigid_inverse_dynamics(self, q: _F64, qd: _F64, qdd: _F64) -> _F64: ...
    def inverse_dynamics_frames(self, q: _F64, qd: _F64, qdd: _F64) -> dict[str, _F64]: ...
    def muscle_torque_map(self, q: _F64, qd: _F64) -> tuple[_F64, _F64, _F64, _F64]: ...
    def com_frames(self, q: _F64) -> _F64: ...
    def joint_positions_frames(self, q: _F64) -> _F64: ...
    def energy(self, q: _F64, qd: _F64) -> tuple[float, float]: ...

def embedded_file(name: str) -> str:
    """The text of a file embedded in the core (model files and provisional_synergies.toml)."""
    ...

def simulate(
    model: Model,
    onset_shifts_s: Sequence[float | None] | None = None,
    amplitude_scales: Sequence[float | None] | None = None,
    duration_s: float | None = None,
    record: bool = True,
) -> tuple[dict[str, _F64] | None, dict[str, Any]]: ...
def solve_activation_frames(
    b_map: _F64, b: _F64, target: _F64, weights: _F64, lo: _F64, hi: _F64
) -> tuple[_F64, _F64, npt.NDArray[np.bool_]]: ...
def classify(model: Model, t: _F64, com: _F64, hip_y: _F64, chair_fy: _F64) -> dict[str, Any]: ...
def model_digest(model: Model) -> str: ...
def _guard_selftest(parallel: bool = False) -> None:
    """Test hook: a deliberate panic inside the boundary guard (raises SynstandError)."""

@final
class SweepEngine:
    def __new__(cls, model: Model, blocks: list[tuple[list[str], _F64]], duration_s: float | None = None, threads: int = 1) -> SweepEngine: ...
    @property
    def n_points(self) -> int: ...
    @property
    def axis_paths(self) -> list[str]: ...
    @property
    def threads(self) -> int: ...
    @property
    def duration_s(self) -> float: ...
    def run(self, start: int, end: int, progress: Callable[[int], None] | None = None) -> dict[str, Any]: ...
    def run_indices(self, indices: npt.NDArray[np.uint64]) -> dict[str, Any]: ...
    def check(self) -> None: ...
    def point_values(self, start: int, end: int) -> _F64: ...
    def model_at(self, i: int) -> Model: ...
    def trajectories(self, indices: npt.NDArray[np.uint64], stride: int) -> dict[str, _F64]: ...
