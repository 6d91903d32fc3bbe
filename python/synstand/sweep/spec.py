"""Sweeps: a TOML spec → points → the Rust engine (rayon, or Dask tasks) → a parquet dataset.

Spec (TOML; the bundled specs are package data, ``synstand/sweeps/*.toml``, linked from the
repository's ``sweeps/``; docs/sweeps.md is the reference)::

    [sweep]
    name = "onset_amplitude_s3"      # required
    duration_s = 3.0                 # optional: the model's simulation.duration_s otherwise
    model = "../models/default.toml" # optional base model file (relative to the spec); default model
    seed = 0                         # optional: default seed of a random design
    chunk_size = 512                 # optional: points per chunk (one parquet part each)
    early_stop = true                # optional: end each run once its outcome is decided
    stays_up = false                 # optional: end it at success (stays_up not needed)

    [set]                            # optional: fixed changes of the base model
    "postural.delay_s" = 0.1

    [axes]                           # the swept parameters, by dotted path
    "synergy.3.onset_shift_s" = [-0.10, -0.05, 0.0, 0.05, 0.10]    # explicit list
    "synergy.3.amplitude_scale" = { start = 0.6, stop = 1.4, num = 9 }  # linspace
    "chair.height_m" = { min = 0.40, max = 0.60 }                   # random design axis

    [design]                         # needed when an axis is {min, max}
    kind = "sobol"                   # or "lhs" (Latin hypercube); scipy.stats.qmc
    n = 1024
    seed = 1

    [trajectories]                   # optional: downsampled CoM path + joint angles of a few points
    points = [0, 12]                 # point indices, and/or
    every = 1000                     # every k-th point
    stride = 10                      # keep every 10th 1 ms row (and the last)

Points are the cartesian product of the list/linspace axes (in file order, the last varying
fastest) and, if any, the random design (one block of rows, varying fastest of all).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from synstand import _core
from synstand._util.files import read_text_bounded
from synstand.errors import SweepSpecError, SweepSpecNotFoundError, SynstandError
from synstand.model import Model
from synstand.sweep import adaptive

#: Boolean model switches: swept as 0/1 (TOML true/false accepted). The core's one list.
SWITCHES: tuple[str, ...] = tuple(_core.SWITCH_PATHS)

_SWEEP_KEYS = {"name", "duration_s", "model", "seed", "chunk_size", "description", "early_stop", "stays_up"}

#: The model switches behind the spec's [sweep] early_stop = true (issue 15): every stop that
#: keeps each row's label, strategy and stays_up (tests/sweep/test_early_stop.py).
EARLY_STOP_SWITCHES = {
    "outcome.early_stop": True,
    "outcome.stop_at_unrecoverable_exit": True,
    "outcome.stop_when_still": True,
}
#: ... and behind [sweep] stays_up = false: the run ends at success (stays_up unknown, null).
NO_STAYS_UP_SWITCHES = {"outcome.stays_up_needed": False}
_DESIGN_KEYS = {"kind", "n", "seed"}
_ADAPTIVE_KEYS = {"kind", "coarse_step", "screen_dt_s", "margin"}
#: An adaptive map's defaults: coarsest lattice every 16th grid value (each axis keeps ≥ 5
#: nodes), only mixed cells refined (margin 0), no screening; `rule` is not a key of the spec
#: but the refinement rule's version (`adaptive.RULE`), kept in the plan's design.
ADAPTIVE_DEFAULTS: dict[str, Any] = {
    "kind": "adaptive",
    "coarse_step": 16,
    "screen_dt_s": None,
    "margin": 0,
    "rule": adaptive.RULE,
}
_TRAJ_KEYS = {"points", "every", "stride"}
_TOP_KEYS = {"sweep", "set", "axes", "design", "trajectories"}

# Limits (issue 16), checked before anything is allocated, simulated or written:
#: The most values of one axis (a list, a {start, stop, num} range, a random design's n): each
#: axis is held in memory (8 bytes a value and column), never their product.
MAX_AXIS_VALUES = 1 << 20
#: The most points of a sweep run without `allow_large` (`synstand sweep --allow-large`): at
#: ≈ 5 ms a point on one core, 10⁶ points are ≈ 1.4 core-hours.
MAX_SWEEP_POINTS = 10**6
#: The most points of any sweep (allow_large too): point indices stay exact as float64 (JSON,
#: plotting) below 2⁵³.
MAX_LARGE_SWEEP_POINTS = 1 << 53
#: The largest spec file read (explicit value lists of ≈ 300,000 values; use ranges beyond).
MAX_SPEC_BYTES = 4 << 20


#: The keys of an axis given as a table: a linspace or a random-design range.
_RANGE_KEYS = {"start", "stop", "num"}
_RANDOM_KEYS = {"min", "max"}
#: Keys that mark a table of [axes] as an (attempted) axis, not a level of dotted keys.
_AXIS_FORM_HINTS = _RANGE_KEYS | _RANDOM_KEYS | {"step", "values", "n", "end"}


def _err(where: str, msg: str) -> SweepSpecError:
    return SweepSpecError(f"{where}: {msg}")


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


# ---------------------------------------------------------------------------------------
# Spec
# ---------------------------------------------------------------------------------------


@dataclass
class Spec:
    """A validated sweep spec."""

    path: Path | None
    text: str
    name: str
    duration_s: float | None
    model_path: Path | None
    set: dict[str, Any]
    seed: int | None
    chunk_size: int | None
    #: Blocks of the cartesian product: (paths, values (rows, len(paths))), last fastest.
    blocks: list[tuple[list[str], np.ndarray]]
    design: dict[str, Any] | None = None
    traj_points: list[int] = field(default_factory=list)
    traj_every: int | None = None
    traj_stride: int = 10

    @property
    def axis_paths(self) -> list[str]:
        """Every swept parameter, in point order (blocks, then their paths)."""
        return [p for paths, _ in self.blocks for p in paths]

    @property
    def n_points(self) -> int:
        """Number of points (the product of the blocks' lengths)."""
        return math.prod(v.shape[0] for _, v in self.blocks)

    def check_size(self, allow_large: bool = False) -> int:
        """The number of points if it is within `MAX_SWEEP_POINTS` (or, with `allow_large`,
        `MAX_LARGE_SWEEP_POINTS`), else a SynstandError naming the limit and how to go beyond it."""
        n = self.n_points
        src = str(self.path) if self.path else "<spec>"
        if n > MAX_LARGE_SWEEP_POINTS:
            raise _err(
                f"{src}: axes",
                f"{n:.3g} points ({' × '.join(str(v.shape[0]) for _, v in self.blocks)}) exceed the "
                f"limit of 2^53 points of any sweep: use fewer values per axis, or split it into sweeps",
            )
        if n > MAX_SWEEP_POINTS and not allow_large:
            raise _err(
                f"{src}: axes",
                f"{n} points ({' × '.join(str(v.shape[0]) for _, v in self.blocks)}) exceed the limit "
                f"of {MAX_SWEEP_POINTS} points of a sweep: pass --allow-large (Python: allow_large=True) "
                "to run it chunk by chunk (check its run time with --dry-run first), or use fewer values",
            )
        return n

    def model(self) -> Model:
        """The base model: the spec's model file (or the default) with its [set] applied."""
        base = Model.from_toml(self.model_path) if self.model_path else Model.default()
        return base.replace(self.set) if self.set else base


def _flatten_axes(table: Mapping[str, Any], prefix: str = "") -> Iterable[tuple[str, Any]]:
    """Dotted paths of [axes]: quoted keys and unquoted (nested) dotted keys alike."""
    for k, v in table.items():
        path = f"{prefix}{k}"
        if isinstance(v, dict) and v and not set(v) & _AXIS_FORM_HINTS:
            yield from _flatten_axes(v, path + ".")
        else:
            yield path, v


def _check_value(model: Model, where: str, path: str, v: Any) -> float:
    """One axis value: the right type, finite, accepted by the model (range + consistency)."""
    if isinstance(v, bool):
        if path not in SWITCHES:
            raise _err(where, f"{v!r} is a boolean: {path} takes a number")
        x = 1.0 if v else 0.0
    elif _is_num(v):
        try:
            x = float(v)
        except OverflowError:
            raise _err(where, f"{v} is not a finite number (beyond the float range)") from None
    elif isinstance(v, str):
        raise _err(
            where,
            f"{v!r} is text: only numeric parameters can be swept (set text choices such as "
            "impedance.form in [set])",
        )
    else:
        raise _err(where, f"{v!r} ({type(v).__name__}): expected a number")
    if not math.isfinite(x):
        raise _err(where, f"{x} is not a finite number")
    try:
        model.replace({path: x})
    except SynstandError as e:
        raise _err(where, str(e)) from None
    return x


def _check_values(model: Model, where: str, path: str, v: list[Any]) -> list[float]:
    """A list axis's values: each of the right type and finite; the smallest and the largest
    checked by the model (a parameter's valid values form an interval, so the others are valid
    too; the engine range-checks every value again when the plan is built)."""
    vals = []
    for i, x in enumerate(v):
        if isinstance(x, bool) or not _is_num(x) or abs(x) > 1e300 or not math.isfinite(x):
            _check_value(model, f"{where}[{i}]", path, x)  # raises the value's own error
        vals.append(1.0 if x is True else float(x))
    if path in SWITCHES:
        picks: list[int] = list(range(len(v)))
    else:
        picks = sorted({int(np.argmin(vals)), int(np.argmax(vals))})
    for i in picks:
        _check_value(model, f"{where}[{i}]", path, v[i])
    return vals


def _check_axis_length(where: str, n: int) -> None:
    if n > MAX_AXIS_VALUES:
        raise _err(
            where,
            f"{n} values exceed the limit of {MAX_AXIS_VALUES} (2^20) values per axis: use fewer, or "
            "more axes (their product is never held in memory)",
        )


def _int(where: str, v: Any, lo: int = 0) -> int:
    if not isinstance(v, int) or isinstance(v, bool):
        raise _err(where, f"{v!r}: expected an integer")
    if v < lo:
        raise _err(where, f"{v} is out of range: allowed ≥ {lo}")
    return v


def parse_spec(text: str, path: Path | None = None) -> Spec:
    """Parse and validate spec text. Errors name the file and the key."""
    src = str(path) if path else "<spec>"
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        hint = " (a key given twice — duplicate axis?)" if "overwrite" in str(e).lower() else ""
        raise SweepSpecError(f"{src}: invalid TOML: {e}{hint}") from None
    for k in doc:
        if k not in _TOP_KEYS:
            raise _err(f"{src}: [{k}]", f"unknown table: allowed {sorted(_TOP_KEYS)}")
    sw = doc.get("sweep")
    if not isinstance(sw, dict):
        raise _err(src, 'missing [sweep] table (with at least name = "...")')
    for k in sw:
        if k not in _SWEEP_KEYS:
            raise _err(f"{src}: sweep.{k}", f"unknown key: allowed {sorted(_SWEEP_KEYS)}")
    name = sw.get("name")
    if not isinstance(name, str) or not name.strip():
        raise _err(f"{src}: sweep.name", "missing or not a non-empty string")
    duration = sw.get("duration_s")
    if duration is not None:
        if not _is_num(duration):
            raise _err(
                f"{src}: sweep.duration_s",
                f"{duration!r} ({type(duration).__name__}): expected a number of seconds in (0, 120]",
            )
        if not (0 < float(duration) <= 120 and math.isfinite(duration)):
            raise _err(f"{src}: sweep.duration_s", f"{duration!r} is out of range: allowed (0, 120] s")
        duration = float(duration)
    model_path = None
    if "model" in sw:
        if not isinstance(sw["model"], str):
            raise _err(f"{src}: sweep.model", f"{sw['model']!r}: expected a file path")
        base_dir = path.parent if path else Path.cwd()
        model_path = (base_dir / sw["model"]).resolve()
        if not model_path.is_file():
            raise _err(f"{src}: sweep.model", f"{sw['model']} → {model_path}: no such file")
    seed = _int(f"{src}: sweep.seed", sw["seed"]) if "seed" in sw else None
    chunk = _int(f"{src}: sweep.chunk_size", sw["chunk_size"], 1) if "chunk_size" in sw else None
    if chunk is not None and chunk > _core.MAX_POINTS_PER_CALL:
        raise _err(
            f"{src}: sweep.chunk_size",
            f"{chunk} is out of range: allowed 1..={_core.MAX_POINTS_PER_CALL} "
            "(a chunk's results are held in memory)",
        )

    sets = doc.get("set", {})
    if not isinstance(sets, dict):
        raise _err(f"{src}: set", 'expected a table of "dotted.path" = value')
    sets = dict(_flatten_axes(sets))
    implied: dict[str, Any] = {}
    for key, default, switches in (
        ("early_stop", False, EARLY_STOP_SWITCHES),
        ("stays_up", True, NO_STAYS_UP_SWITCHES),
    ):
        v = sw.get(key, default)
        if not isinstance(v, bool):
            raise _err(f"{src}: sweep.{key}", f"{v!r}: expected true or false")
        if v != default:
            implied |= switches
    for k, v in implied.items():
        if k in sets and sets[k] != v:
            raise _err(
                f'{src}: set."{k}"',
                f"{sets[k]!r} contradicts [sweep] early_stop/stays_up (which set it to {v!r}): choose one",
            )
        sets[k] = v
    try:
        base = Model.from_toml(model_path) if model_path else Model.default()
    except SynstandError as e:
        raise _err(f"{src}: sweep.model", str(e)) from None
    for k, v in sets.items():
        if isinstance(v, (dict, list)):
            raise _err(f'{src}: set."{k}"', f"{v!r}: expected one number, boolean or text choice")
        try:
            base = base.replace({k: v})
        except SynstandError as e:
            raise _err(f'{src}: set."{k}"', str(e)) from None

    axes = doc.get("axes")
    if not isinstance(axes, dict) or not axes:
        raise _err(
            f"{src}: axes", 'missing or empty [axes] table: give at least one "dotted.path" = [values]'
        )
    known = {p[0] for p in base.params()} | set(SWITCHES)
    blocks: list[tuple[list[str], np.ndarray]] = []
    random_axes: list[tuple[str, float, float]] = []
    seen: set[str] = set()
    for p, v in _flatten_axes(axes):
        where = f'{src}: axes."{p}"'
        if p in seen:
            raise _err(
                where,
                "duplicate axis: this parameter is given twice (quoted and unquoted keys are the same path)",
            )
        seen.add(p)
        if p in sets:
            raise _err(where, "both swept here and fixed in [set]: choose one")
        choices = dict(base.choices())
        if p in choices:
            raise _err(
                where,
                f"a text choice (now {choices[p]!r}): only numeric parameters can be axes; fix "
                "it in [set], or run one sweep per choice",
            )
        if p not in known:
            try:
                base.get(p)
            except SynstandError as e:
                raise _err(where, str(e)) from None
            raise _err(where, "not a sweepable numeric parameter")
        if isinstance(v, list):
            if not v:
                raise _err(where, "empty axis: give at least one value")
            _check_axis_length(where, len(v))
            vals = _check_values(base, where, p, v)
            if len(set(vals)) != len(vals):
                raise _err(where, f"repeated values in {vals[:20]}{' …' if len(vals) > 20 else ''}")
            blocks.append(([p], np.array(vals, dtype=np.float64).reshape(-1, 1)))
        elif isinstance(v, dict) and set(v) <= _RANGE_KEYS:
            missing = _RANGE_KEYS - set(v)
            if missing:
                raise _err(where, f"missing {sorted(missing)}: a range needs start, stop and num")
            num = _int(f"{where}.num", v["num"])
            if num == 0:
                raise _err(f"{where}.num", "empty axis: num = 0")
            _check_axis_length(f"{where}.num", num)
            a = _check_value(base, f"{where}.start", p, v["start"])
            b = _check_value(base, f"{where}.stop", p, v["stop"])
            if num > 1 and a == b:
                raise _err(where, f"start = stop = {a} with num = {num}: repeated values")
            grid = _linspace(a, b, num)
            if p in SWITCHES:  # a switch takes 0 and 1 only: every value is checked
                for i, x in enumerate(grid):
                    _check_value(base, f"{where}[{i}]", p, float(x))
            # (else the grid lies between its checked ends; the engine range-checks every value)
            blocks.append(([p], grid.reshape(-1, 1)))
        elif isinstance(v, dict) and set(v) <= _RANDOM_KEYS:
            if set(v) != _RANDOM_KEYS:
                raise _err(where, "a random-design axis needs both min and max")
            lo = _check_value(base, f"{where}.min", p, v["min"])
            hi = _check_value(base, f"{where}.max", p, v["max"])
            if not lo < hi:
                raise _err(where, f"min = {lo} must be below max = {hi}")
            if p in SWITCHES:
                raise _err(where, "a switch (0/1) cannot be a continuous random axis: give [0, 1]")
            random_axes.append((p, lo, hi))
        else:
            unknown = sorted(set(v) - _RANGE_KEYS - _RANDOM_KEYS) if isinstance(v, dict) else []
            raise _err(
                where,
                (f"unknown key(s) {unknown} in {v!r}: " if unknown else f"{v!r}: ")
                + "expected a list of values, {start, stop, num} (linspace) or {min, max} (random "
                "design, with [design])",
            )

    design = doc.get("design")
    if isinstance(design, dict) and design.get("kind") == "adaptive":
        if random_axes:
            raise _err(
                f"{src}: design.kind",
                f'"adaptive" refines a grid: the random axes {[a[0] for a in random_axes]} need '
                '"sobol" or "lhs"',
            )
        design = adaptive_design(design, base, f"{src}: design")
    elif random_axes:
        if not isinstance(design, dict):
            raise _err(
                f"{src}: design",
                'missing [design] table (kind = "sobol"|"lhs", n, seed) for the random axes '
                f"{[a[0] for a in random_axes]}",
            )
        for k in design:
            if k not in _DESIGN_KEYS:
                raise _err(f"{src}: design.{k}", f"unknown key: allowed {sorted(_DESIGN_KEYS)}")
        kind = design.get("kind")
        if kind not in ("sobol", "lhs"):
            raise _err(f"{src}: design.kind", f'{kind!r}: allowed "sobol" or "lhs"')
        if "n" not in design:
            raise _err(f"{src}: design.n", "missing: the number of random points")
        n = _int(f"{src}: design.n", design["n"], 1)
        _check_axis_length(f"{src}: design.n", n)
        if kind == "sobol" and n & (n - 1):
            raise _err(
                f"{src}: design.n",
                f"{n}: a Sobol design needs a power of 2 (e.g. {1 << n.bit_length()}) to stay balanced",
            )
        dseed = design.get("seed", seed)
        if dseed is None:
            raise _err(
                f"{src}: design.seed",
                "missing (and no sweep.seed): a random design needs a seed to be reproducible",
            )
        dseed = _int(f"{src}: design.seed", dseed)
        blocks.append(([a[0] for a in random_axes], _design(kind, n, dseed, random_axes)))
        design = {"kind": kind, "n": n, "seed": dseed}
    elif design is not None:
        raise _err(
            f"{src}: design", 'given, but no axis is a random {min, max} axis (and kind is not "adaptive")'
        )

    tr = doc.get("trajectories", {})
    if not isinstance(tr, dict):
        raise _err(f"{src}: trajectories", "expected a table")
    for k in tr:
        if k not in _TRAJ_KEYS:
            raise _err(f"{src}: trajectories.{k}", f"unknown key: allowed {sorted(_TRAJ_KEYS)}")
    n_points = math.prod(v.shape[0] for _, v in blocks)
    pts = tr.get("points", [])
    if not isinstance(pts, list):
        raise _err(f"{src}: trajectories.points", "expected a list of point indices")
    pts = [_int(f"{src}: trajectories.points[{i}]", x) for i, x in enumerate(pts)]
    for i, x in enumerate(pts):
        if x >= n_points:
            raise _err(
                f"{src}: trajectories.points[{i}]",
                f"{x} is out of range: the sweep has {n_points} points (0..{n_points - 1})",
            )
    if tr and design is not None and design["kind"] == "adaptive":
        raise _err(
            f"{src}: trajectories", "not available for an adaptive map (its points are chosen as it runs)"
        )
    every = _int(f"{src}: trajectories.every", tr["every"], 1) if "every" in tr else None
    stride = _int(f"{src}: trajectories.stride", tr.get("stride", 10), 1)

    return Spec(
        path=path,
        text=text,
        name=name,
        duration_s=duration,
        model_path=model_path,
        set=sets,
        seed=seed,
        chunk_size=chunk,
        blocks=blocks,
        design=design,
        traj_points=sorted(set(pts)),
        traj_every=every,
        traj_stride=stride,
    )


def adaptive_design(table: Mapping[str, Any], model: Model, where: str = "design") -> dict[str, Any]:
    """A validated adaptive [design] table, the defaults filled in."""
    for k in table:
        if k not in _ADAPTIVE_KEYS:
            raise _err(f"{where}.{k}", f"unknown key for an adaptive map: allowed {sorted(_ADAPTIVE_KEYS)}")
    d = ADAPTIVE_DEFAULTS | dict(table)
    step = _int(f"{where}.coarse_step", d["coarse_step"], 1)
    if step & (step - 1):
        raise _err(
            f"{where}.coarse_step", f"{step}: expected a power of 2 (grid values between coarse nodes)"
        )
    margin = _int(f"{where}.margin", d["margin"], 0)
    if margin > 4:
        raise _err(f"{where}.margin", f"{margin} is out of range: allowed 0..=4 cells")
    dt = d["screen_dt_s"]
    if dt is not None:
        model_dt = model.get("simulation.dt_s")
        if not _is_num(dt) or not math.isfinite(dt) or not model_dt < dt <= 0.01:
            raise _err(
                f"{where}.screen_dt_s",
                f"{dt!r} is out of range: allowed a step in ({model_dt}, 0.01] s, larger than the model's",
            )
        dt = float(dt)
    return {**ADAPTIVE_DEFAULTS, "coarse_step": step, "screen_dt_s": dt, "margin": margin}


def as_adaptive(spec: Spec) -> Spec:
    """The grid spec `spec` as an adaptive map with the default design (`synstand sweep
    --adaptive`); an adaptive spec unchanged."""
    if spec.design is not None and spec.design["kind"] == "adaptive":
        return spec
    where = str(spec.path) if spec.path else "<spec>"
    if spec.design is not None:
        raise _err(f"{where}: design.kind", f"--adaptive refines a grid, not a {spec.design['kind']} design")
    if spec.traj_points or spec.traj_every:
        raise _err(f"{where}: trajectories", "not available for an adaptive map")
    return replace(spec, design=dict(ADAPTIVE_DEFAULTS))


def _linspace(a: float, b: float, num: int) -> np.ndarray:
    """np.linspace rounded to 12 significant digits of the range's scale, so that
    {start = -0.175, stop = 0.175, num = 15} holds exactly 0.0, -0.05, … (the decimals a
    reader expects), not 2.8e-17 or -0.04999999999999999."""
    v = np.linspace(a, b, num)
    scale = max(abs(a), abs(b))
    if scale > 0:
        v = np.round(v, max(0, 12 - int(np.floor(np.log10(scale)))))
    if num > 1:
        v[0], v[-1] = a, b
    return v + 0.0  # no -0.0


def _design(kind: str, n: int, seed: int, axes: list[tuple[str, float, float]]) -> np.ndarray:
    from scipy.stats import qmc

    d = len(axes)
    rng = np.random.default_rng(seed)
    sampler = qmc.Sobol(d, scramble=True, rng=rng) if kind == "sobol" else qmc.LatinHypercube(d, rng=rng)
    u = sampler.random(n)
    lo = np.array([a[1] for a in axes])
    hi = np.array([a[2] for a in axes])
    return np.ascontiguousarray(qmc.scale(u, lo, hi), dtype=np.float64)


def bundled_dir() -> Path:
    """The folder of the sweep specs shipped with the package (`synstand/sweeps`)."""
    d = resources.files("synstand") / "sweeps"
    # pip installs a wheel unpacked, so the package data is a folder on disk; the spec's
    # `sweep.model` is resolved relative to the spec's folder, which needs a real path.
    if not isinstance(d, Path):
        raise SweepSpecError(f"the bundled sweep specs are not a folder on disk ({d}): install unzipped")
    return d


def bundled_specs() -> list[str]:
    """The names of the bundled sweep specs (`elderly`, `paper_fig8`, ...), sorted."""
    return sorted(p.stem for p in bundled_dir().glob("*.toml"))


def resolve_spec(path: str | Path) -> Path:
    """`path` if it exists; else, if it names a bundled spec (`sweeps/NAME.toml`, `NAME.toml` or
    `NAME`), the bundled file, so that the paths of the repository's `sweeps/` work from any
    folder; else `path` unchanged (reading it then fails naming the bundled specs)."""
    p = Path(path)
    if p.exists() or p.parent not in (Path("."), Path("sweeps")):
        return p
    name = p.name if p.suffix == ".toml" else f"{p.name}.toml"
    bundled = bundled_dir() / name
    return bundled if bundled.is_file() else p


def load_spec(path: str | Path) -> Spec:
    """Read and validate the spec file at `path` (or the bundled spec it names, `resolve_spec`)."""
    p = resolve_spec(path)
    try:
        text = read_text_bounded(p, "sweep spec", MAX_SPEC_BYTES, (SweepSpecError, SweepSpecNotFoundError))
    except SweepSpecNotFoundError as e:
        raise SweepSpecNotFoundError(f"{e} (bundled specs: {', '.join(bundled_specs())})") from None
    return parse_spec(text, p.resolve())
