# Over 400 lines: the C3D reader, writer and label mapping check each other; kept together.
"""Trial I/O: C3D files via ezc3d (markers, analog EMG, force plates) into a typed `Trial`.

A **label mapping** (TOML) says which C3D labels are which markers, muscles and force-plate
channels, which C3D axes point forward and up, the expected rates and the gap-filling limit, so a
lab's own files load through the same reader. The reference subject's mapping is
`DEFAULT_MAPPING` (and is written beside generated trials as `mapping.toml`)::

    [markers]            # role = C3D point label; roles: ankle knee hip lumbar shoulder head
    ankle = "ANKLE"
    ...
    [axes]               # C3D axis (with sign) pointing anterior, and pointing up
    forward = "+x"
    up = "+z"
    [emg]                # muscle (MUSCLE_NAMES) = analog label; unrecorded muscles are left out
    TA = "EMG_TA"
    ...
    [plates.seat]        # force on the body, (forward, up) components: analog label and scale
    forward = { label = "SEAT_FX", scale = 1.0 }
    up = { label = "SEAT_FZ", scale = 1.0 }
    [plates.feet]
    ...
    [rates]              # optional: the file must have these rates, else an error
    markers_hz = 200.0
    analog_hz = 1000.0
    [gaps]
    max_fill_s = 0.05    # interior marker NaN gaps up to this long are filled (cubic spline)
    [mvc]                # optional: EMG envelope at maximal voluntary contraction, per muscle
    TA = 0.35

Conventions of a `Trial`: markers in the model's sagittal frame (x forward, y up; m), plate forces
are the force **on the body** (x forward, y up; N), EMG in the file's analog units.

Errors (`TrialError`, a SynstandError and so a ValueError, with the file name; a missing file is
a `TrialNotFoundError`, also an OSError): missing labels (lists what the file has), rates
different from the mapping's, marker gaps longer than `gaps.max_fill_s` or at the start/end of a
trial, NaN in analog channels, truncated files (fewer frames than the header announces), an
analog rate that is not an integer multiple of the marker rate.

Gap filling (documented, never silent): interior NaN runs in a marker's coordinates no longer than
`max_fill_s` are filled by a cubic spline through the valid samples; the filled spans are listed
in `Trial.filled_gaps`.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from synstand._core import MUSCLE_NAMES
from synstand._util import toml
from synstand._util.files import read_text_bounded
from synstand.errors import TrialError, TrialNotFoundError
from synstand.extras import require

MARKER_ROLES = ("ankle", "knee", "hip", "lumbar", "shoulder", "head")
PLATE_ROLES = ("seat", "feet")
SURFACE_MUSCLES = tuple(m for m in MUSCLE_NAMES if m != "IL")  # IL is deep: no surface EMG


DEFAULT_MAPPING: dict[str, Any] = {
    "markers": {r: r.upper() for r in MARKER_ROLES},
    "axes": {"forward": "+x", "up": "+z"},
    "emg": {m: f"EMG_{m}" for m in SURFACE_MUSCLES},
    "plates": {
        "seat": {"forward": {"label": "SEAT_FX", "scale": 1.0}, "up": {"label": "SEAT_FZ", "scale": 1.0}},
        "feet": {"forward": {"label": "FEET_FX", "scale": 1.0}, "up": {"label": "FEET_FZ", "scale": 1.0}},
    },
    "rates": {},
    "gaps": {"max_fill_s": 0.05},
    "mvc": {},
}


@dataclass
class Trial:
    """One sit-to-stand trial. Sagittal frame: x forward, y up. SI units except EMG (file units)."""

    name: str
    marker_rate_hz: float
    analog_rate_hz: float
    markers: dict[str, np.ndarray]  # role → (T, 2) m
    emg: dict[str, np.ndarray]  # muscle → (S,) analog units (V)
    plates: dict[str, np.ndarray]  # "seat" | "feet" → (S, 2) N, force on the body, at the analog rate
    mvc: dict[str, float] = field(default_factory=dict)  # muscle → MVC envelope, analog units
    meta: dict[str, str] = field(default_factory=dict)
    filled_gaps: list[tuple[str, float, float]] = field(default_factory=list)  # (marker, start s, length s)

    @property
    def n_frames(self) -> int:
        """Number of marker frames."""
        return len(next(iter(self.markers.values())))

    @property
    def marker_time_s(self) -> np.ndarray:
        """Time of each marker frame, s (from 0)."""
        return np.arange(self.n_frames) / self.marker_rate_hz

    @property
    def analog_time_s(self) -> np.ndarray:
        """Time of each analog sample, s (from 0)."""
        n = len(next(iter(self.emg.values()))) if self.emg else len(next(iter(self.plates.values())))
        return np.arange(n) / self.analog_rate_hz

    @property
    def duration_s(self) -> float:
        """Length of the trial, s."""
        return self.n_frames / self.marker_rate_hz


# Mapping --------------------------------------------------------------------------------------


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in base.items()}
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping) and k not in ("markers", "emg", "mvc"):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def load_mapping(path: str | Path | None = None) -> dict[str, Any]:
    """The mapping file at `path` over `DEFAULT_MAPPING` (its [markers], [emg], [mvc] replace the
    defaults' whole tables), validated."""
    if path is None:
        m = _merge(DEFAULT_MAPPING, {})
    else:
        p = Path(path)
        try:
            d = tomllib.loads(read_text_bounded(p, "mapping file", errors=(TrialError, TrialNotFoundError)))
        except tomllib.TOMLDecodeError as e:
            raise TrialError(f"mapping file {p}: not valid TOML ({e})") from None
        m = _merge(DEFAULT_MAPPING, d)
    _validate_mapping(m, str(path) if path else "default mapping")
    return m


def _axis(spec: str, where: str) -> tuple[int, float]:
    s = str(spec).strip().lower()
    sign = -1.0 if s.startswith("-") else 1.0
    s = s.lstrip("+-")
    if s not in ("x", "y", "z"):
        raise TrialError(f"{where}: axis {spec!r} must be one of +x, -x, +y, -y, +z, -z")
    return "xyz".index(s), sign


#: The tables of a mapping file and, for those with fixed keys, their keys.
_MAPPING_TABLES = ("markers", "axes", "emg", "plates", "rates", "gaps", "mvc")
_FIXED_KEYS = {"axes": ("forward", "up"), "rates": ("markers_hz", "analog_hz"), "gaps": ("max_fill_s",)}


def _show(v: Any) -> str:
    """A value as the error shows it: its TOML-ish repr, cut to one short line."""
    r = repr(v)
    return r if len(r) <= 60 and "\n" not in r else r[:57].replace("\n", " ") + "..."


def _kind(v: Any) -> str:
    """What a TOML value is, for an error message."""
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return "text"
    if isinstance(v, Mapping):
        return "a table"
    if isinstance(v, (list, tuple)):
        return "a list"
    return type(v).__name__


def _label(v: Any, where: str) -> str:
    """A C3D label: non-empty text."""
    if not isinstance(v, str) or not v.strip():
        got = "empty text" if isinstance(v, str) else _kind(v)
        raise TrialError(f"{where} = {_show(v)}: {got}, expected a C3D label (non-empty text)")
    return v


def _number(v: Any, where: str, allowed: str, ok: Any) -> float:
    """A finite number (not a boolean) with `ok(v)`; `allowed` says what is allowed, with unit."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TrialError(f"{where} = {_show(v)}: {_kind(v)}, expected a number {allowed}")
    x = float(v)
    if not (np.isfinite(x) and ok(x)):
        raise TrialError(f"{where} = {_show(v)}: allowed {allowed}")
    return x


def _validate_mapping(m: Mapping[str, Any], where: str) -> None:
    """Refuse a mapping whose tables, keys or values have the wrong type or range, naming the
    file, the field and the value (issue 16: `TA = 5` under [emg] used to fail later, unnamed)."""
    for tbl in m:
        if tbl not in _MAPPING_TABLES:
            raise TrialError(f"{where}: unknown table [{tbl}] (allowed {list(_MAPPING_TABLES)})")
    for tbl in _MAPPING_TABLES:
        if not isinstance(m.get(tbl), Mapping):
            raise TrialError(
                f"{where}: {tbl} = {_show(m.get(tbl))}: {_kind(m.get(tbl))}, expected a table [{tbl}]"
            )
        for k in m[tbl]:
            if tbl in _FIXED_KEYS and k not in _FIXED_KEYS[tbl]:
                raise TrialError(f"{where}: [{tbl}] unknown key {k!r} (allowed {list(_FIXED_KEYS[tbl])})")
    for r, lab in m["markers"].items():
        if r not in MARKER_ROLES:
            raise TrialError(f"{where}: [markers] {r!r} is not a marker role (allowed {MARKER_ROLES})")
        _label(lab, f"{where}: [markers] {r}")
    missing = [r for r in ("ankle", "knee", "hip", "lumbar") if r not in m["markers"]]
    if missing or not ({"shoulder", "head"} & set(m["markers"])):
        raise TrialError(
            f"{where}: [markers] needs ankle, knee, hip, lumbar and shoulder or head (missing "
            f"{missing or ['shoulder/head']})"
        )
    for k, lab in m["emg"].items():
        if k not in MUSCLE_NAMES:
            raise TrialError(f"{where}: [emg] {k!r} is not a muscle (allowed {list(MUSCLE_NAMES)})")
        _label(lab, f"{where}: [emg] {k}")
    for k, v in m["mvc"].items():
        if k not in MUSCLE_NAMES:
            raise TrialError(f"{where}: [mvc] {k!r} is not a muscle (allowed {list(MUSCLE_NAMES)})")
        _number(
            v,
            f"{where}: [mvc] {k}",
            "> 0 (the EMG envelope at MVC, the file's analog units)",
            lambda x: x > 0,
        )
    for comp in ("forward", "up"):
        if comp not in m["axes"]:
            raise TrialError(f'{where}: [axes] {comp} is missing (e.g. {comp} = "+x")')
        if not isinstance(m["axes"][comp], str):
            v = m["axes"][comp]
            raise TrialError(
                f"{where}: [axes] {comp} = {_show(v)}: {_kind(v)}, expected one of +x, -x, +y, -y, +z, -z"
            )
    a1, a2 = (
        _axis(m["axes"]["forward"], f"{where}: [axes] forward"),
        _axis(m["axes"]["up"], f"{where}: [axes] up"),
    )
    if a1[0] == a2[0]:
        raise TrialError(f"{where}: [axes] forward and up use the same axis")
    for p, spec in m["plates"].items():
        if p not in PLATE_ROLES:
            raise TrialError(f"{where}: [plates.{p}] is not a plate role (allowed {PLATE_ROLES})")
        if not isinstance(spec, Mapping):
            raise TrialError(
                f"{where}: plates.{p} = {_show(spec)}: {_kind(spec)}, expected a table [plates.{p}]"
            )
        for comp in spec:
            if comp not in ("forward", "up"):
                raise TrialError(f"{where}: [plates.{p}] unknown key {comp!r} (allowed ['forward', 'up'])")
        for comp in ("forward", "up"):
            c = spec.get(comp)
            if not isinstance(c, Mapping) or "label" not in c:
                raise TrialError(f'{where}: [plates.{p}] needs {comp} = {{ label = "...", scale = 1.0 }}')
            for k in c:
                if k not in ("label", "scale"):
                    raise TrialError(
                        f"{where}: [plates.{p}] {comp}.{k}: unknown key (allowed ['label', 'scale'])"
                    )
            _label(c["label"], f"{where}: [plates.{p}] {comp}.label")
            if "scale" in c:
                _number(
                    c["scale"],
                    f"{where}: [plates.{p}] {comp}.scale",
                    "≠ 0 (N per analog unit)",
                    lambda x: x != 0,
                )
    for k, v in m["rates"].items():
        _number(v, f"{where}: [rates] {k}", "> 0 Hz", lambda x: x > 0)
    if "max_fill_s" in m["gaps"]:
        _number(m["gaps"]["max_fill_s"], f"{where}: [gaps] max_fill_s", "≥ 0 s", lambda x: x >= 0)


def write_mapping(path: str | Path, mapping: Mapping[str, Any] | None = None) -> Path:
    """Write a mapping (default: `DEFAULT_MAPPING`) as TOML."""
    m = dict(DEFAULT_MAPPING if mapping is None else mapping)
    lines = [
        "# Label mapping: which C3D labels are which markers, muscles and force-plate channels (synstand.io)"
    ]
    for tbl in ("markers", "axes", "emg", "rates", "gaps", "mvc"):
        lines += ["", f"[{tbl}]"] + [f"{k} = {toml.literal(v)}" for k, v in m.get(tbl, {}).items()]
    for p, spec in m["plates"].items():
        lines += ["", f"[plates.{p}]"] + [f"{k} = {toml.literal(v)}" for k, v in spec.items()]
    out = Path(path)
    out.write_text("\n".join(lines) + "\n")
    return out


# Reading --------------------------------------------------------------------------------------


def _labels(c3d: Any, group: str) -> list[str]:
    try:
        return [str(s).strip() for s in c3d["parameters"][group]["LABELS"]["value"]]
    except KeyError:
        return []


def _fill_gaps(
    name: str, x: np.ndarray, rate: float, max_fill_s: float, file: str, filled: list
) -> np.ndarray:
    """Fill interior NaN runs ≤ max_fill_s by a cubic spline over the valid samples; else error."""
    from scipy.interpolate import CubicSpline

    bad = ~np.all(np.isfinite(x), axis=1)
    if not bad.any():
        return x
    n = len(x)
    if bad.all():
        raise TrialError(f"{file}: marker {name!r} has no valid sample")
    edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(int), [0]])))
    runs = list(zip(edges[::2], edges[1::2]))
    for s, e in runs:
        length = (e - s) / rate
        if s == 0 or e == n:
            raise TrialError(
                f"{file}: marker {name!r} is missing at the {'start' if s == 0 else 'end'} of the trial "
                f"({length:.3f} s from {s / rate:.3f} s): cannot interpolate; trim the trial"
            )
        if length > max_fill_s + 1e-12:
            raise TrialError(
                f"{file}: marker {name!r} has a {length:.3f} s gap at {s / rate:.3f} s, longer than the "
                f"{max_fill_s:.3f} s the mapping allows to fill ([gaps] max_fill_s)"
            )
    i = np.arange(n)
    cs = CubicSpline(i[~bad], x[~bad], axis=0)
    y = x.copy()
    y[bad] = cs(i[bad])
    filled += [(name, s / rate, (e - s) / rate) for s, e in runs]
    return y


def _declared_size(path: Path) -> tuple[int, int] | None:
    """(frames the header declares, bytes the data need up to the last frame), from the raw C3D
    header (Intel byte order only; None otherwise). ezc3d silently reads what is there of a
    truncated file, so the size is checked against the header here."""
    import struct

    with open(path, "rb") as f:
        raw = f.read(512 * 3)
    if len(raw) < 512:
        return None
    pblock = raw[0]
    if pblock < 2 or len(raw) < (pblock - 1) * 512 + 4:
        return None
    proc = raw[(pblock - 1) * 512 + 3]
    if proc != 84:  # 84 = Intel; DEC/MIPS: not checked
        return None
    n_pts, n_an, first, last = struct.unpack_from("<HHHH", raw, 2)
    scale = struct.unpack_from("<f", raw, 12)[0]
    data_start = struct.unpack_from("<H", raw, 16)[0]
    n_frames = last - first + 1
    word = 4 if scale < 0 else 2
    need = (data_start - 1) * 512 + n_frames * (4 * n_pts + n_an) * word
    return n_frames, need


def read_trial(path: str | Path, mapping: Mapping[str, Any] | str | Path | None = None) -> Trial:
    """Read one C3D trial into a `Trial` using a label mapping (dict, path, or None = default)."""
    ezc3d = require("ezc3d", "c3d", "reading and writing C3D trials")

    p = Path(path)
    file = p.name
    if isinstance(mapping, Mapping):
        _validate_mapping(mapping, "mapping")
    m = mapping if isinstance(mapping, Mapping) else load_mapping(mapping)
    if not p.is_file():
        if not p.exists():
            raise TrialNotFoundError(f"{p}: no such file")
        raise TrialError(f"{p}: not a regular file")
    declared = _declared_size(p)
    if declared is not None and p.stat().st_size < declared[1]:
        raise TrialError(
            f"{file}: truncated: {p.stat().st_size} bytes, the header's {declared[0]} frames "
            f"need {declared[1]}"
        )
    try:
        c = ezc3d.c3d(str(p))
    except Exception as e:  # ezc3d raises RuntimeError / IOError with terse messages
        raise TrialError(f"{file}: not a readable C3D file ({e})") from None

    # Rates and completeness.
    rate_m = float(c["header"]["points"]["frame_rate"])
    rate_a = float(c["header"]["analogs"]["frame_rate"])
    want = m.get("rates", {})
    for key, have in (("markers_hz", rate_m), ("analog_hz", rate_a)):
        if key in want and abs(float(want[key]) - have) > 1e-6 * max(1.0, have):
            raise TrialError(
                f"{file}: {'marker' if key == 'markers_hz' else 'analog'} rate is {have:g} Hz, "
                f"the mapping expects {float(want[key]):g} Hz ([rates] {key})"
            )
    if rate_m <= 0:
        raise TrialError(f"{file}: marker rate {rate_m:g} Hz is invalid")
    pts = np.asarray(c["data"]["points"], dtype=float)
    ana = np.asarray(c["data"]["analogs"], dtype=float)
    hdr = c["header"]["points"]
    n_expected = int(hdr["last_frame"]) - int(hdr["first_frame"]) + 1
    if pts.shape[2] < n_expected:
        raise TrialError(f"{file}: truncated: {pts.shape[2]} of {n_expected} marker frames present")
    per_frame = rate_a / rate_m if rate_a > 0 else 0.0
    if rate_a > 0 and abs(per_frame - round(per_frame)) > 1e-9:
        raise TrialError(
            f"{file}: analog rate {rate_a:g} Hz is not an integer multiple of the marker rate {rate_m:g} Hz"
        )
    n_analog_expected = n_expected * int(round(per_frame))
    if ana.size and ana.shape[2] < n_analog_expected:
        raise TrialError(f"{file}: truncated: {ana.shape[2]} of {n_analog_expected} analog samples present")

    # Markers.
    plabels = _labels(c, "POINT")
    units = "mm"
    try:
        units = str(c["parameters"]["POINT"]["UNITS"]["value"][0]).strip().lower()
    except (KeyError, IndexError):
        pass
    scale = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}.get(units)
    if scale is None:
        raise TrialError(f"{file}: POINT:UNITS {units!r} not understood (mm, cm or m)")
    (fi, fs), (ui, us) = _axis(m["axes"]["forward"], "axes"), _axis(m["axes"]["up"], "axes")
    missing = [lab for lab in m["markers"].values() if lab not in plabels]
    if missing:
        raise TrialError(
            f"{file}: marker label(s) {missing} not in the file (it has {plabels}); fix the "
            "mapping's [markers]"
        )
    gap = float(m["gaps"].get("max_fill_s", 0.05))
    filled: list = []
    markers = {}
    for role, lab in m["markers"].items():
        k = plabels.index(lab)
        xy = np.stack([fs * pts[fi, k], us * pts[ui, k]], axis=1) * scale
        markers[role] = _fill_gaps(role, xy, rate_m, gap, file, filled)

    # Analog channels.
    alabels = _labels(c, "ANALOG")
    need = list(m["emg"].values()) + [
        s[comp]["label"] for s in m["plates"].values() for comp in ("forward", "up")
    ]
    missing = [lab for lab in need if lab not in alabels]
    if missing:
        raise TrialError(
            f"{file}: analog label(s) {missing} not in the file (it has {alabels}); fix the "
            "mapping's [emg] / [plates]"
        )

    def channel(lab: str) -> np.ndarray:
        x = ana[0, alabels.index(lab)]
        if not np.all(np.isfinite(x)):
            bad = np.flatnonzero(~np.isfinite(x))
            raise TrialError(
                f"{file}: analog channel {lab!r} has {len(bad)} NaN/inf samples (first at "
                f"{bad[0] / rate_a:.4f} s); "
                "analog gaps are not filled"
            )
        return x.copy()

    emg = {mu: channel(lab) for mu, lab in m["emg"].items()}
    plates = {
        name: np.stack(
            [
                channel(s["forward"]["label"]) * float(s["forward"].get("scale", 1.0)),
                channel(s["up"]["label"]) * float(s["up"].get("scale", 1.0)),
            ],
            axis=1,
        )
        for name, s in m["plates"].items()
    }
    meta = {}
    try:
        grp = c["parameters"]["SYNSTAND"]
        for k, v in grp.items():
            if k != "__METADATA__":
                val = v["value"]
                meta[k] = str(val[0]) if len(val) == 1 else ",".join(map(str, val))
    except KeyError:
        pass
    return Trial(p.stem, rate_m, rate_a, markers, emg, plates, dict(m.get("mvc", {})), meta, filled)


# Writing --------------------------------------------------------------------------------------


def write_trial(path: str | Path, trial: Trial, mapping: Mapping[str, Any] | None = None) -> Path:
    """Write a `Trial` as C3D (markers in mm; the mapping's labels and axes; lateral axis = 0).

    `trial.meta` goes into a `SYNSTAND` parameter group (strings)."""
    ezc3d = require("ezc3d", "c3d", "reading and writing C3D trials")

    m = mapping if mapping is not None else DEFAULT_MAPPING
    rate_a_per = trial.analog_rate_hz / trial.marker_rate_hz
    if abs(rate_a_per - round(rate_a_per)) > 1e-9:
        raise TrialError(f"{trial.name}: analog rate must be an integer multiple of the marker rate")
    n = trial.n_frames
    roles = list(m["markers"])
    (fi, fs), (ui, us) = _axis(m["axes"]["forward"], "axes"), _axis(m["axes"]["up"], "axes")
    pts = np.zeros((4, len(roles), n))
    pts[3] = 1.0
    for k, r in enumerate(roles):
        xy = np.asarray(trial.markers[r], dtype=float) * 1e3
        pts[fi, k] = fs * xy[:, 0]
        pts[ui, k] = us * xy[:, 1]
        bad = ~np.all(np.isfinite(xy), axis=1)
        pts[:3, k, bad] = np.nan
    labels, chans = [], []
    for mu, lab in m["emg"].items():
        labels.append(lab)
        chans.append(np.asarray(trial.emg[mu], dtype=float))
    for name, s in m["plates"].items():
        f = np.asarray(trial.plates[name], dtype=float)
        for comp, col in (("forward", 0), ("up", 1)):
            labels.append(s[comp]["label"])
            chans.append(f[:, col] / float(s[comp].get("scale", 1.0)))
    n_a = n * int(round(rate_a_per))
    for lab, ch in zip(labels, chans):
        if len(ch) != n_a:
            raise TrialError(f"{trial.name}: analog channel {lab} has {len(ch)} samples, expected {n_a}")
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [float(trial.marker_rate_hz)]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(m["markers"][r] for r in roles)
    c["data"]["points"] = pts
    c["parameters"]["ANALOG"]["RATE"]["value"] = [float(trial.analog_rate_hz)]
    c["parameters"]["ANALOG"]["LABELS"]["value"] = tuple(labels)
    c["data"]["analogs"] = np.asarray(chans)[None]
    c.add_parameter("POINT", "UNITS", "mm")
    analog_units = ["V" if lab in m["emg"].values() else "N" for lab in labels]
    c.add_parameter("ANALOG", "UNITS", analog_units)
    for key, value in trial.meta.items():
        c.add_parameter("SYNSTAND", str(key).upper()[:30], str(value))
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    c.write(str(out))
    return out
