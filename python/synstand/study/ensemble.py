"""The ensemble of issue 8: the Fig. 8 result of modest changes to the body, the controller and the
criteria, with the nominal synergies as they are (a person does not relearn for ±5 %) and, for
the body changes, with synergies re-derived by the calibration rule (`study/calibrate.py`).

Per member: the paper's pattern at its five points (`pattern`) and the outcome-class boundaries
along δ3 (`study/boundaries.py`). What the members are, and why:

- body mass ±5 % (every moving segment), every muscle's f_max ±5 %;
- the nervous delay λ = 90 / 110 ms (the paper's 100 ms ± 10 %);
- the chair ±2 cm, with the seated start re-derived for each height (`seated_start`);
- the integration step 0.5 ms (a numerical check, not a body);
- the delay-free element (short-range stiffness γ) ±20 %;
- the postural gains (every K_P, K_D) ±20 %;
- the height criterion η ±2 cm (a change of the observer, not of the body).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from synstand import _core
from synstand.model import Model
from synstand.study import boundaries
from synstand.study import calibrate as rule

D3_KEY = "synergy.3.onset_shift_s"
STOOD_UP = "stood_up"
SEGMENTS = ("shank", "thigh", "pelvis", "hat")
JOINTS = ("ankle", "knee", "hip", "trunk")
#: Margin (s) every paper point should keep from the nearest boundary (issue 8).
MARGIN_GOAL_S = 0.015


@dataclass(frozen=True)
class Member:
    """One ensemble member: dotted-path changes to the base model. `body` marks a change of the
    body (mass, strength, chair, muscle stiffness) for which the synergies are also re-derived."""

    name: str
    changes: dict[str, float]
    body: bool


def seated_start(model: Model, chair_height_m: float) -> dict[str, float]:
    """The seated start for another chair height: the same seat compression (so the same seat
    load, the seated equilibrium of the base model), the shank as in the base posture and the
    pelvis/HAT orientation unchanged; only the knee and hip angles change.

    Geometry (sagittal chain, MODEL.md conventions): y_hip = y_knee + L_thigh·cos(θ_knee − θ_ankle),
    and the pelvis' absolute angle θ_ankle − θ_knee + θ_hip is kept."""
    q0 = np.array([model.get(f"initial.q_rad.{j}") for j in JOINTS])
    pts = model.joint_positions(q0)
    knee, hip = pts[1], pts[2]
    thigh_m = float(np.hypot(*(hip - knee)))
    compression_m = model.get("chair.height_m") - float(hip[1])
    cos_rel = (chair_height_m - compression_m - float(knee[1])) / thigh_m
    if not -1.0 < cos_rel < 1.0:
        raise _core.SynstandError(
            f"chair.height_m = {chair_height_m} m: no seated start with the thigh on the seat "
            f"(the knee is at {knee[1]:.3f} m, the thigh {thigh_m:.3f} m long)"
        )
    rel0 = q0[1] - q0[0]
    rel = math.copysign(math.acos(cos_rel), rel0)
    knee_q = q0[0] + rel
    hip_q = q0[2] + (knee_q - q0[1])  # the pelvis keeps its absolute angle
    return {"initial.q_rad.knee": float(knee_q), "initial.q_rad.hip": float(hip_q)}


def _scaled(model: Model, paths: list[str], factor: float) -> dict[str, float]:
    return {p: model.get(p) * factor for p in paths}


def members(model: Model) -> list[Member]:
    """The 16 members of issue 8's ensemble (the first is the base model itself)."""
    mass = [f"segments.{s}.mass_kg" for s in SEGMENTS]
    fmax = [f"muscles.{m}.f_max_n" for m in _core.MUSCLE_NAMES]
    gains = [f"postural.{g}.{j}" for g in ("kp_nm_per_rad", "kd_nms_per_rad") for j in JOINTS]
    if model.get("postural.inertia_gains"):  # the coupled design: one factor on its K_P and K_D
        gains = ["postural.coupled_gain_scale"]
    srs = ["intrinsic.stiffness_per_force_over_l_opt"]
    chair = model.get("chair.height_m")
    eta = model.get("outcome.height_threshold_m")
    out = [Member("nominal", {}, False)]
    for sign, word in ((1, "+"), (-1, "−")):
        out.append(Member(f"mass {word}5 %", _scaled(model, mass, 1 + 0.05 * sign), True))
    for sign, word in ((1, "+"), (-1, "−")):
        out.append(Member(f"f_max {word}5 %", _scaled(model, fmax, 1 + 0.05 * sign), True))
    out += [
        Member("delay 90 ms", {"postural.delay_s": 0.09}, False),
        Member("delay 110 ms", {"postural.delay_s": 0.11}, False),
    ]
    for sign, word in ((1, "+"), (-1, "−")):
        h = chair + 0.02 * sign
        out.append(Member(f"chair {word}2 cm", {"chair.height_m": h, **seated_start(model, h)}, True))
    out.append(Member("dt 0.5 ms", {"simulation.dt_s": 0.0005}, False))
    for sign, word in ((1, "+"), (-1, "−")):
        out.append(Member(f"SRS γ {word}20 %", _scaled(model, srs, 1 + 0.2 * sign), True))
    for sign, word in ((1, "+"), (-1, "−")):
        out.append(Member(f"postural gains {word}20 %", _scaled(model, gains, 1 + 0.2 * sign), False))
    out += [
        Member("η +2 cm", {"outcome.height_threshold_m": eta + 0.02}, False),
        Member("η −2 cm", {"outcome.height_threshold_m": eta - 0.02}, False),
    ]
    return out


@dataclass
class Pattern:
    """The paper's pattern at its five points (issue 8): −100 ms fails with η never reached;
    −50 … +100 ms stand and stay up to the horizon; −50 ms momentum; +50 ms stabilisation."""

    rows: list[dict[str, Any]]
    criteria: dict[str, bool]

    @property
    def holds(self) -> bool:
        """Every criterion holds."""
        return all(self.criteria.values())


def pattern(model: Model, threads: int = 2) -> Pattern:
    """Run the paper's five points on the sweep engine and judge the pattern."""
    pts = np.array(boundaries.PAPER_POINTS_S)
    r = _core.SweepEngine(model.core, [([D3_KEY], pts[:, None])], None, threads).run(0, len(pts))
    mi = list(_core.METRIC_NAMES).index
    rows = [
        {
            "d3_s": float(p),
            "label": _core.LABEL_NAMES[lab],
            "strategy": _core.STRATEGY_NAMES[st],
            "stays_up": bool(up),
            "max_com_height_m": float(mt[mi("max_com_height_m")]),
        }
        for p, lab, st, up, mt in zip(
            pts, r["label"], r["strategy"], r["stays_up"], r["metrics"], strict=True
        )
    ]
    by = {round(row["d3_s"] * 1000): row for row in rows}
    eta = model.get("outcome.height_threshold_m")
    criteria = {
        "−100 fails, η never reached": by[-100]["label"] != STOOD_UP and by[-100]["max_com_height_m"] < eta,
        "−50 … +100 stand and stay up": all(
            by[d]["label"] == STOOD_UP and by[d]["stays_up"] for d in (-50, 0, 50, 100)
        ),
        "−50 momentum": by[-50]["label"] == STOOD_UP and by[-50]["strategy"] == "momentum",
        "+50 stabilisation": by[50]["label"] == STOOD_UP and by[50]["strategy"] == "stabilisation",
    }
    return Pattern(rows, criteria)


@dataclass
class MemberResult:
    """One member's pattern and boundaries, with the nominal or the re-derived synergies."""

    member: Member
    synergies: str  # "nominal" | "re-derived"
    pattern: Pattern
    bounds: list[boundaries.Boundary]
    segments: list[tuple[float, float, str]]
    margins_s: dict[float, float] = field(default_factory=dict)

    @property
    def stays_up_at_ms(self) -> list[int]:
        """The paper's points (ms) at which the body stands and stays up to the horizon."""
        return [round(r["d3_s"] * 1000) for r in self.pattern.rows if r["stays_up"]]

    @property
    def nearest_boundary_text(self) -> str:
        """The distance (ms) of the paper's points to the nearest boundary, or "no boundary"."""
        near = min(self.margins_s.values(), default=math.inf)
        return f"{near * 1000:.1f}" if math.isfinite(near) else "no boundary"

    def row(self) -> dict[str, Any]:
        """A flat, JSON-able summary."""
        return {
            "member": self.member.name,
            "synergies": self.synergies,
            "pattern_holds": self.pattern.holds,
            **{f"criterion: {k}": v for k, v in self.pattern.criteria.items()},
            "stays_up_at_ms": self.stays_up_at_ms,
            "boundaries": [
                {"at_ms": b.at_s * 1000, "below": b.class_below, "above": b.class_above} for b in self.bounds
            ],
            "margins_ms": {  # None: no boundary in the range
                f"{round(p * 1000):+d}": m * 1000 if math.isfinite(m) else None
                for p, m in self.margins_s.items()
            },
            "segments": [{"from_ms": a * 1000, "to_ms": b * 1000, "class": c} for a, b, c in self.segments],
        }


Progress = Callable[[str, int, int], Any]


def evaluate(
    model: Model,
    name: str = "nominal",
    synergies: str = "nominal",
    lo_s: float = -0.2,
    hi_s: float = 0.2,
    threads: int = 2,
    member: Member | None = None,
) -> MemberResult:
    """Pattern and boundaries of one model."""
    bounds = boundaries.find(model, D3_KEY, lo_s=lo_s, hi_s=hi_s, threads=threads)
    at_lo = "" if bounds else boundaries.classes(model, D3_KEY, np.array([lo_s]), threads)[0]
    return MemberResult(
        member or Member(name, {}, False),
        synergies,
        pattern(model, threads),
        bounds,
        boundaries.segments(bounds, lo_s, hi_s, at_lo),
        boundaries.margins(bounds),
    )


def run(
    model: Model,
    threads: int = 2,
    lo_s: float = -0.2,
    hi_s: float = 0.2,
    rederive: Callable[[Model, Member], Model] | None = None,
    progress: Progress | None = None,
) -> list[MemberResult]:
    """Every member with the base model's synergies; with `rederive` (a function returning the
    member's model with synergies re-derived by the rule) the body members once more."""
    step = progress or (lambda *a: None)
    ms = members(model)
    todo = [(m, "nominal") for m in ms]
    if rederive is not None:
        todo += [(m, "re-derived") for m in ms if m.body]
    out = []
    for i, (mem, syn) in enumerate(todo):
        step("ensemble", i, len(todo))
        mm = model.replace(mem.changes) if mem.changes else model
        if syn == "re-derived" and rederive is not None:
            mm = rederive(mm, mem)
        out.append(evaluate(mm, mem.name, syn, lo_s, hi_s, threads, member=mem))
    step("ensemble", len(todo), len(todo))
    return out


def spread(results: list[MemberResult]) -> dict[str, dict[str, float]]:
    """Over the members, each boundary kind (class below → above, first occurrence per member):
    count, min, median, max of its position (ms)."""
    kinds: dict[str, list[float]] = {}
    for r in results:
        seen = set()
        for b in r.bounds:
            k = f"{b.class_below} → {b.class_above}"
            if k not in seen:
                seen.add(k)
                kinds.setdefault(k, []).append(b.at_s * 1000)
    return {
        k: {"members": len(v), "min_ms": min(v), "median_ms": float(np.median(v)), "max_ms": max(v)}
        for k, v in kinds.items()
    }


def rule_rederiver(
    start_synergies: str | Path, settings: rule.Settings, threads: int, cache_dir: Path
) -> Callable[[Model, Member], Model]:
    """A `rederive` for `run`: the member's body calibrated by the rule (study/calibrate.py) from
    `start_synergies` (e.g. the subject's extracted set), as `make nominal` derives the nominal
    set. Each member's search is checkpointed in `cache_dir`, so an interrupted run resumes and
    a finished one is not repeated."""
    cache_dir.mkdir(parents=True, exist_ok=True)

    def rederive(member_model: Model, member: Member) -> Model:
        start = member_model.with_synergies(start_synergies)
        sign = member.name.replace("+", "plus").replace("−", "minus")
        slug = "".join(c if c.isalnum() else "_" for c in sign)
        res = rule.calibrate(start, settings, threads=threads, checkpoint=cache_dir / f"{slug}.ckpt")
        return start.replace(res.values)

    return rederive


def _short(cls: str) -> str:
    return cls.replace("stood_up-", "")


def spread_table(spread_by_kind: Mapping[str, Mapping[str, float]]) -> list[str]:
    """`spread`'s result as the lines of a Markdown table."""
    head = [
        "| boundary (first of its kind per member) | members | min (ms) | median (ms) | max (ms) |",
        "|---|---|---|---|---|",
    ]
    return head + [
        f"| {_short(k)} | {v['members']} | {v['min_ms']:+.1f} | {v['median_ms']:+.1f} | {v['max_ms']:+.1f} |"
        for k, v in spread_by_kind.items()
    ]


def markdown(results: list[MemberResult]) -> str:
    """The ensemble as Markdown: one row per member, then the boundaries' spread."""
    head = [
        "| member | synergies | boundaries along δ3 (ms): class below → above | paper's pattern | "
        "stays up at (ms) | nearest boundary to a paper point (ms) |",
        "|---|---|---|---|---|---|",
    ]
    rows = []
    for r in results:
        bounds = "; ".join(
            f"{b.at_s * 1000:+.1f} ({_short(b.class_below)}→{_short(b.class_above)})" for b in r.bounds
        )
        failed = [k for k, ok in r.pattern.criteria.items() if not ok]
        verdict = "holds" if not failed else "no: " + ", ".join(failed)
        ups = ", ".join(f"{d:+d}" for d in r.stays_up_at_ms) or "none"
        rows.append(
            f"| {r.member.name} | {r.synergies} | {bounds or 'none'} | {verdict} | {ups} | "
            f"{r.nearest_boundary_text} |"
        )
    kinds = list(dict.fromkeys(r.synergies for r in results))
    counts = [
        f"in {sum(r.pattern.holds for r in results if r.synergies == k)} of "
        f"{sum(r.synergies == k for r in results)} members with the {k} synergies"
        for k in kinds
    ]
    nominal = [r for r in results if r.synergies == kinds[0]] if kinds else []
    tail = [
        "",
        "The paper's pattern holds " + ", and ".join(counts) + ".",
        "",
        *spread_table(spread(nominal)),
    ]
    if len(kinds) > 1:
        tail.append(f"(spread over the members with the {kinds[0]} synergies)")
    return "\n".join(head + rows + tail) + "\n"
