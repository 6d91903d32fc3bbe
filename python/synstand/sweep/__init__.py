"""Sweeps: a TOML spec → points → the Rust engine (rayon, or Dask tasks) → a parquet dataset.

`spec` parses and validates a spec (the one parser), `plan` is what a sweep directory holds to
rebuild its engine, `store` reads and writes the directory (the one reader and writer), `run`
runs or resumes a sweep, `maps` cuts strategy-map slices of the results. The names below are the
package's public API (as `synstand.sweep.run`, `synstand.sweep.load`, …).

Layer: imports the top level (`synstand.model`, `synstand.errors`) and `synstand._util` only.
"""

from synstand.errors import SynstandError
from synstand.sweep.maps import PAPER_AXIS, PAPER_VALUES
from synstand.sweep.run import RunReport, default_threads, estimate, run
from synstand.sweep.spec import (
    MAX_AXIS_VALUES,
    MAX_LARGE_SWEEP_POINTS,
    MAX_SWEEP_POINTS,
    SWITCHES,
    Spec,
    load_spec,
    parse_spec,
)
from synstand.sweep.store import (
    DEFAULT_CHUNK_SIZE,
    FALL_DTYPE,
    LABEL_DTYPE,
    LABELS,
    STRATEGY_DTYPE,
    base_model,
    done_chunks,
    info,
    load,
    load_trajectories,
    nominal_values,
    part_path,
    point_model,
    prepare,
    read_results,
    traj_path,
)

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "FALL_DTYPE",
    "LABELS",
    "LABEL_DTYPE",
    "MAX_AXIS_VALUES",
    "MAX_LARGE_SWEEP_POINTS",
    "MAX_SWEEP_POINTS",
    "PAPER_AXIS",
    "PAPER_VALUES",
    "STRATEGY_DTYPE",
    "SWITCHES",
    "RunReport",
    "Spec",
    "SynstandError",
    "base_model",
    "default_threads",
    "done_chunks",
    "estimate",
    "info",
    "load",
    "load_spec",
    "load_trajectories",
    "nominal_values",
    "parse_spec",
    "part_path",
    "point_model",
    "prepare",
    "read_results",
    "run",
    "traj_path",
]
