"""synstand: sit-to-stand neuro-musculoskeletal simulation driven by muscle synergies."""

from synstand._core import ENGINE_VERSION, JOINT_NAMES, METRIC_NAMES, MUSCLE_NAMES, SWITCH_PATHS
from synstand._util.provenance import SYNSTAND_VERSION
from synstand.errors import (
    HashMismatchError,
    InternalError,
    MissingDependencyError,
    ModelFileError,
    ModelFileNotFoundError,
    ParameterError,
    SweepDirError,
    SweepSpecError,
    SweepSpecNotFoundError,
    SynstandError,
    TrialError,
    TrialNotFoundError,
)
from synstand.model import Model, Segment
from synstand.simulate import Outcome, Result, Trajectory, simulate

__all__ = [
    "ENGINE_VERSION",
    "JOINT_NAMES",
    "METRIC_NAMES",
    "MUSCLE_NAMES",
    "SWITCH_PATHS",
    "HashMismatchError",
    "InternalError",
    "MissingDependencyError",
    "Model",
    "ModelFileError",
    "ModelFileNotFoundError",
    "Outcome",
    "ParameterError",
    "Result",
    "Segment",
    "SweepDirError",
    "SweepSpecError",
    "SweepSpecNotFoundError",
    "SynstandError",
    "Trajectory",
    "TrialError",
    "TrialNotFoundError",
    "simulate",
]
__version__ = SYNSTAND_VERSION
