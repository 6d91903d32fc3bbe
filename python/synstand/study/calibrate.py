"""The calibration rule: a body (and a start synergy set) → the closed-loop model's nominal synergies.

One documented rule, in the way predictive-simulation tools calibrate controllers (SCONE: CMA-ES
on closed-loop simulations with effort and task terms). It knows nothing of onset shifts or of
Fig. 8: it reads no `synergy.*.onset_shift_s` and no label of a shifted run.

- **Parameters** (bounded, relative to the start set, e.g. a subject's extracted synergies): per
  synergy a shift of its whole trapezoid (s), log-scales of its rise, plateau and fall durations
  and of its amplitude, and a log-scale of every weight above 0.05.
- **Objective** (minimised): effort Σ∫a² dt + tracking of the reference motion (the subject's
  measured kinematics, RMS rad, and the rise's peak joint speed above 4 rad/s) + the chair front
  face's peak push on the knees in the rise (per body weight) + distance to the
  start set (½‖x‖² in gene units), with penalties for not standing up and for not staying up to
  the model's horizon, over an ensemble of bodies (the nominal, +5 % trunk and thigh mass, −5 %
  strength, +2 cm chair) so the optimum is not a knife edge, and for falling after a push of ±60 N
  for 0.1 s at 5 s or of ±100 N for 0.1 s at the nominal run's own success (the stance stage's
  catch); and penalties on the nominal run outside issue 7's physiological bounds (peak activation
  > 0.8, peak muscle torque above 1.0 / 1.5 / 1.5 N·m/kg per leg at ankle / knee / hip, a rise
  feedback share > 0.3 at a joint, the delay-free element dissipating > 20 % of the muscles'
  positive work).
- **Search**: CMA-ES (the `cma` package; Hansen 2016) from the start set, σ₀ = 0.05 gene units
  (the standing set around the start is thin: docs/calibration.md H9), genes bounded to ±3, a
  fixed population, the start set's own cost as the first best; each generation's candidates ×
  scenarios run on the parallel sweep engine (bitwise deterministic whatever the thread count),
  so a seed gives the same bytes. A checkpoint after every generation makes it restartable.
  `restarts` independent searches (seeds S, S + 1, …) from the same start, the lowest cost kept
  (docs/calibration.md H22: one search ends in one of several basins, H20–H21); each search stops
  once it has converged (H25).
- **Two stages** (H30): first with the bounds as prices (the terms above), then from that set
  with the bounds, and standing up and staying up, as constraints (Deb 2000's feasibility rule:
  a candidate outside them ranks below every one inside; H29). As prices alone the search
  traded a bound for effort and tracking (H25–H28); as constraints from the start set it found a
  set inside them in one search of three, and that set fell (H29). The chair face's push is a
  constraint in both stages (H32): on a face that holds the knee, a priced first stage ended
  rising off the shins and the second could not leave it (H23, H31).

The choices and the dated log of any change to the rule: docs/calibration.md.
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import cma  # type: ignore[import-untyped]
import numpy as np

from synstand import _core
from synstand.data.synergy_file import write_synergy_toml
from synstand.model import Model
from synstand.simulate import simulate

JOINTS = tuple(_core.JOINT_NAMES)
MUSCLES = tuple(_core.MUSCLE_NAMES)
_METRIC = {name: i for i, name in enumerate(_core.METRIC_NAMES)}
_STOOD_UP = list(_core.LABEL_NAMES).index("stood_up")
_TRAPEZOID = ("onset_s", "rise_end_s", "plateau_end_s", "offset_s", "amplitude")
#: Lumped (two-leg) muscle-torque bounds from issue 7, N·m per kg of body mass per leg × 2 legs.
_TORQUE_BOUND_NM_PER_KG = {"ankle": 2.0, "knee": 3.0, "hip": 3.0}


@dataclass(frozen=True)
class Settings:
    """The rule's settings (defaults = the documented rule)."""

    #: Generations of each search: all of them, or with `stall_generations` > 0 at most this many.
    generations: int = 600
    #: Stop a search once its best generation has improved by less than `stall_tolerance` (cost
    #: units) over the last this many generations (docs/calibration.md H24, H25: 200 generations
    #: left searches far from converged); 0 = always run `generations` (the rule before H25: 200).
    stall_generations: int = 50
    stall_tolerance: float = 0.5
    #: With `two_stage`: in stage 2 the stall test stops a search only once its best is inside the
    #: constraints (a cost below `BOUND_OFFSET`); one still outside runs its `generations`
    #: (docs/calibration.md H37: H32's feasible set came at generation ≈ 450, after a plateau).
    stall_only_inside: bool = True
    population: int = 16
    #: Independent searches from the same start (seeds `seed`, `seed` + 1, …); the one of lowest
    #: cost is the rule's result, ties to the lowest seed (docs/calibration.md H22).
    restarts: int = 3
    #: With `two_stage`: stage 1 adds searches (seeds `seed` + `restarts`, …) while none of its
    #: searches has ended at a set that rises on its feet (`rises_on_its_feet`: it stands up and
    #: stays up to the horizon with the face's push within its limit), up to this many searches in
    #: all (docs/calibration.md H35, H36: a model change that left the rise as it was sent all
    #: three into the face's basin, H34); 0 = exactly `restarts`.
    feasible_restarts: int = 9
    #: With `two_stage`: parameter values of the body stage 1 searches on (stage 2 and every check
    #: run on the model as given), e.g. the chair face at the seat's stiffness, so that the first
    #: stage finds a rise on the feet before the face is hard (a continuation; docs/calibration.md
    #: H38: engine 0.11's face, 10 kN/m and 300 N·s/m, no frame: H47); empty = stage 1 on the model as given.
    first_stage_changes: tuple[tuple[str, float], ...] = (
        ("chair.face_stiffness_npm", 10000.0),
        ("chair.face_damping_nspm", 300.0),
        ("chair.face_frame_stiffness_npm", 0.0),
    )
    sigma0: float = 0.05
    gene_bound: float = 3.0
    seed: int = 0
    tracking_weight_per_rad: float = 100.0
    #: The rise's peak joint speed above this bound costs `joint_speed_weight_per_radps` per rad/s
    #: (docs/calibration.md H17: the RMS tracking term let the rise end in a 13 rad/s kick; the
    #: reference motion peaks at 2.7 rad/s). Weight 0 = the rule before H17.
    joint_speed_bound_radps: float = 4.0
    joint_speed_weight_per_radps: float = 5.0
    #: The chair's front face's largest push on the knee in the rise costs this much per body
    #: weight (docs/calibration.md H18: engine 0.8's set rose with its shanks wedged against the
    #: chair's front face, up to 1.4 BW; the subject's legs do not touch the chair). 0 = before H18.
    chair_face_weight_per_bw: float = 50.0
    #: The rise's largest excursion of a joint past its range (eq. (2)'s θ_lo … θ_hi, where the
    #: limit torque sets in) costs this much per rad. Off (0): docs/calibration.md H19, with 100
    #: per rad, was rejected (its set still overshot by 0.17 rad and kicked at 10 rad/s).
    range_excursion_weight_per_rad: float = 0.0
    #: The floor's largest pull on the feet (its vertical reaction below 0: feet that stand on it
    #: would leave it) costs this much per body weight (docs/calibration.md H26: H25's set pulled
    #: 832 N for 21 ms at its stance engagement). 0 = off (the rule before H26).
    floor_pull_weight_per_bw: float = 50.0
    #: The nominal run's bounds as constraints, not prices (Deb 2000's feasibility rule, as a cost
    #: CMA-ES can rank; docs/calibration.md H29): a candidate that breaks any of them costs
    #: `BOUND_OFFSET` + `BOUND_OFFSET` × its violation (`bound_violation`) more, so it ranks below
    #: every candidate that keeps them. Off: the bounds are the weighted terms alone (≤ H28).
    bounds_as_constraints: bool = True
    #: With `bounds_as_constraints`: a nominal run that does not stand up and stay up to the
    #: horizon breaks a constraint too, by 1 (docs/calibration.md H30: under H29's rule a set that
    #: keeps the bounds and falls beat one that stands and breaks them by a little).
    standing_as_constraint: bool = True
    #: The chair face's push above `face_push_limit_n` as a constraint even where the other bounds
    #: are prices (so in stage 1 too): a candidate over it costs `BOUND_OFFSET` × (1 + its excess
    #: per limit) more (docs/calibration.md H32: on a face that holds the knee, H23 and H31, the
    #: priced first stage ended rising off the shins and the second could not leave it). Off: the
    #: face is a price in stage 1 (≤ H31).
    face_as_constraint: bool = True
    #: Two stages (docs/calibration.md H30): first a search with the bounds as prices alone (these
    #: settings with `bounds_as_constraints` and `standing_as_constraint` off) from the start set,
    #: then the search with these settings from the first stage's set (its genes and its distance
    #: term relative to that set). Off: one search, these settings, from the start set.
    two_stage: bool = True
    #: The bounds beyond issue 7's (used only with `bounds_as_constraints`): the rise's peak joint
    #: speed (rad/s), the chair face's peak push (N) and the floor's pull (per body weight).
    speed_limit_radps: float = 6.7
    face_push_limit_n: float = 39.0
    floor_pull_limit_per_bw: float = 0.05
    distance_weight: float = 0.5
    push_force_n: float = 60.0
    push_start_s: float = 5.0
    push_duration_s: float = 0.1
    #: A push of ± this force for `push_duration_s` at the nominal run's own success (the stance
    #: stage's catch, docs/calibration.md H11); 0 = none.
    success_push_force_n: float = 100.0
    #: The ensemble of bodies: dotted-path changes relative to the model (scaled by `_scaled`).
    ensemble: tuple[tuple[tuple[str, float], ...], ...] = (
        (),
        (("segments.hat.mass_kg", 1.05), ("segments.thigh.mass_kg", 1.05)),
        (("muscle_law.strength_scale", 0.95),),
        (("chair.height_m", 1.0 + 0.02 / 0.555),),
    )


@dataclass
class Result:
    """What the rule found: the synergy set's parameter values, its cost and how it got there."""

    values: dict[str, float]
    cost: float
    generation: int
    genes: list[float]
    history: list[tuple[int, float, float]] = field(default_factory=list)  # (gen, best, median)
    seed: int = 0  # of the search that found it


class Genome:
    """The bounded parameters of the rule, relative to the start set of `model`."""

    def __init__(self, model: Model) -> None:
        self.n = model.n_synergies
        self.start = {
            f"synergy.{k}.{f}": model.get(f"synergy.{k}.{f}")
            for k in range(1, self.n + 1)
            for f in (*_TRAPEZOID, *(f"weight.{m}" for m in MUSCLES))
        }
        self.genes: list[tuple[int, str, float]] = []  # (synergy, kind, scale of one gene unit)
        for k in range(1, self.n + 1):
            self.genes += [(k, "shift", 0.1), (k, "rise", 0.3), (k, "plateau", 0.3)]
            self.genes += [(k, "fall", 0.3), (k, "amplitude", 0.3)]
            self.genes += [
                (k, f"w:{m}", 0.3) for m in MUSCLES if self.start[f"synergy.{k}.weight.{m}"] > 0.05
            ]

    @property
    def dim(self) -> int:
        """Number of genes."""
        return len(self.genes)

    def values(self, x: Sequence[float] | np.ndarray) -> dict[str, float]:
        """The synergy parameters (dotted paths) of gene vector `x`."""
        g = {(k, kind): float(xi) * sc for (k, kind, sc), xi in zip(self.genes, x, strict=True)}
        s = self.start
        out: dict[str, float] = {}
        for k in range(1, self.n + 1):
            p = f"synergy.{k}."
            onset = s[p + "onset_s"] + g[(k, "shift")]
            rise = (s[p + "rise_end_s"] - s[p + "onset_s"]) * math.exp(g[(k, "rise")])
            plateau = (s[p + "plateau_end_s"] - s[p + "rise_end_s"]) * math.exp(g[(k, "plateau")])
            fall = (s[p + "offset_s"] - s[p + "plateau_end_s"]) * math.exp(g[(k, "fall")])
            out[p + "onset_s"] = onset
            out[p + "rise_end_s"] = onset + rise
            out[p + "plateau_end_s"] = onset + rise + plateau
            out[p + "offset_s"] = onset + rise + plateau + fall
            out[p + "amplitude"] = min(s[p + "amplitude"] * math.exp(g[(k, "amplitude")]), 10.0)
            for m in MUSCLES:
                w = s[p + f"weight.{m}"]
                if (k, f"w:{m}") in g:
                    w = min(w * math.exp(g[(k, f"w:{m}")]), 10.0)
                out[p + f"weight.{m}"] = w
        return out


def _scaled(model: Model, changes: Sequence[tuple[str, float]]) -> dict[str, float]:
    return {path: model.get(path) * factor for path, factor in changes}


def scenarios(model: Model, s: Settings) -> list[tuple[str, dict[str, float]]]:
    """(name, changes) of every run a candidate gets: the ensemble's bodies, then the pushes."""
    out = [(f"body {i}", _scaled(model, ch)) for i, ch in enumerate(s.ensemble)]
    for f in (s.push_force_n, -s.push_force_n):
        push = {"perturbation.force_x_n": f, "perturbation.start_s": s.push_start_s}
        push["perturbation.duration_s"] = s.push_duration_s
        out.append((f"push {f:+.0f} N", push))
    return out


def success_pushes(s: Settings) -> tuple[float, ...]:
    """The forces (N) of the pushes every candidate gets at its own nominal success, after the
    runs of `scenarios` (none when `success_push_force_n` is 0)."""
    f = s.success_push_force_n
    return (f, -f) if f > 0.0 else ()


def _metric(r: Mapping[str, Any], i: int, name: str) -> float:
    return float(r["metrics"][i][_METRIC[name]])


#: With `Settings.bounds_as_constraints`: the least extra cost of a candidate that breaks a bound
#: (above any cost a candidate that keeps them has: those stay below ≈ 500).
BOUND_OFFSET = 1000.0


#: Issue 7's other bounds on the nominal run: peak activation, each rise feedback share, and the
#: delay-free element's dissipation per unit of the muscles' positive work.
_ACTIVATION_BOUND = 0.8
_SHARE_BOUND = 0.3
_DISSIPATION_BOUND = 0.2


def body_mass_kg(model: Model) -> float:
    """The body's mass: the four moving segments and the fixed feet (kg)."""
    segments = ("shank", "thigh", "pelvis", "hat")
    return sum(model.get(f"segments.{seg}.mass_kg") for seg in segments) + model.get("body.feet_mass_kg")


def _excess(value: float, bound: float) -> float:
    """How far `value` is beyond `bound`, (value / bound − 1)⁺; a value that is not finite (a run
    that never rose) breaks its bound by 1."""
    return max(0.0, value / bound - 1.0) if math.isfinite(value) else 1.0


def bound_violation(r: Mapping[str, Any], i: int, model: Model, s: Settings) -> float:
    """How far the nominal run `r[i]` is outside the physiological bounds, Σ (value / bound − 1)⁺
    over issue 7's (peak activation 0.8; peak muscle torque 1.0 / 1.5 / 1.5 N·m/kg per leg;
    each rise feedback share 0.3; the element's dissipation 20 % of the muscles' positive work)
    and the rule's (`speed_limit_radps`, `face_push_limit_n`, `floor_pull_limit_per_bw`); 0 when
    it keeps every one."""
    mass = body_mass_kg(model)
    body_weight_n = mass * model.get("body.gravity_mps2")
    work = max(_metric(r, i, "rise_muscle_positive_work_j"), 1e-9)
    pairs = [
        (_metric(r, i, "peak_activation"), _ACTIVATION_BOUND),
        (_metric(r, i, "rise_element_dissipation_j") / work, _DISSIPATION_BOUND),
        (_metric(r, i, "rise_peak_joint_speed_radps"), s.speed_limit_radps),
        (_metric(r, i, "rise_peak_chair_face_force_n"), s.face_push_limit_n),
        (max(0.0, -_metric(r, i, "floor_min_force_y_n")), s.floor_pull_limit_per_bw * body_weight_n),
    ]
    pairs += [
        (_metric(r, i, f"peak_torque_muscle_{j}_nm"), b * mass) for j, b in _TORQUE_BOUND_NM_PER_KG.items()
    ]
    pairs += [(_metric(r, i, f"rise_feedback_share_{j}"), _SHARE_BOUND) for j in JOINTS]
    return sum(_excess(v, b) for v, b in pairs)


def cost_of(runs: Sequence[Mapping[str, Any]], i: int, n_bodies: int, model: Model, s: Settings) -> float:
    """The objective's task and physiology terms for candidate `i` (the distance term is added by
    the caller): `runs` are the sweep-engine results of every scenario, in `scenarios` order."""
    horizon = model.get("simulation.duration_s")
    mass = body_mass_kg(model)
    c = 0.0
    for k, r in enumerate(runs):
        stood = int(r["label"][i]) == _STOOD_UP
        up = bool(r["stays_up"][i])
        if k >= n_bodies:  # a push on the nominal body
            c += 0.0 if (stood and up) else 20.0
            continue
        w = 1.0 if k == 0 else 0.5
        if not stood:
            c += w * (100.0 + 100.0 * max(0.0, 1.0 - _metric(r, i, "max_com_height_m")))
        elif not up:
            fall = _metric(r, i, "fall_time_s")
            c += w * (30.0 + 3.0 * (horizon - (fall if math.isfinite(fall) else 0.0)))
        if k == 0:
            c += _metric(r, i, "muscle_effort_s")
            track = _metric(r, i, "tracking_rms_rad")
            c += s.tracking_weight_per_rad * (track if math.isfinite(track) else 1.0)
            speed = _metric(r, i, "rise_peak_joint_speed_radps")
            c += s.joint_speed_weight_per_radps * max(0.0, speed - s.joint_speed_bound_radps)
            face = _metric(r, i, "rise_peak_chair_face_force_n") / (mass * model.get("body.gravity_mps2"))
            c += s.chair_face_weight_per_bw * face
            pull = max(0.0, -_metric(r, i, "floor_min_force_y_n")) / (mass * model.get("body.gravity_mps2"))
            c += s.floor_pull_weight_per_bw * (pull if math.isfinite(pull) else 0.0)
            c += s.range_excursion_weight_per_rad * _metric(r, i, "rise_peak_range_excursion_rad")
            c += 50.0 * max(0.0, _metric(r, i, "peak_activation") - _ACTIVATION_BOUND)
            for j, per_kg in _TORQUE_BOUND_NM_PER_KG.items():
                c += 0.2 * max(0.0, _metric(r, i, f"peak_torque_muscle_{j}_nm") - per_kg * mass)
            for j in JOINTS:
                c += 50.0 * max(0.0, _metric(r, i, f"rise_feedback_share_{j}") - _SHARE_BOUND)
            work = max(_metric(r, i, "rise_muscle_positive_work_j"), 1e-9)
            c += 50.0 * max(0.0, _metric(r, i, "rise_element_dissipation_j") / work - _DISSIPATION_BOUND)
            if s.bounds_as_constraints:
                v = bound_violation(r, i, model, s)
                v += 1.0 if s.standing_as_constraint and not (stood and up) else 0.0
                c += BOUND_OFFSET * (1.0 + v) if v > 0.0 else 0.0
            elif s.face_as_constraint:  # the face alone (`bound_violation` counts it with the rest)
                v = _excess(_metric(r, i, "rise_peak_chair_face_force_n"), s.face_push_limit_n)
                c += BOUND_OFFSET * (1.0 + v) if v > 0.0 else 0.0
    return c


def calibrate(
    model: Model,
    settings: Settings = Settings(),
    threads: int = 1,
    checkpoint: Path | None = None,
    progress: Callable[[int, int, float], None] | None = None,
) -> Result:
    """Run the rule from `model`'s synergies (the start set). `progress(gen, total, best)` is
    called after each generation (counted over all `settings.restarts` searches of every stage,
    `total_generations`). With `checkpoint`, the search state is saved after every generation
    and a run resumes from it (same settings and model required); each search has its own file
    beside it, `<stem>[.stage<N>][.seed<S>]<suffix>` (the stage with `two_stage`, the seed with
    several restarts)."""
    if settings.restarts < 1:
        raise _core.SynstandError(f"restarts = {settings.restarts}: allowed is an integer ≥ 1 (searches)")
    if not settings.two_stage:
        return _restarts(model, settings, threads, checkpoint, progress, 0, total_generations(settings))
    # Stage 1: the bounds as prices; stage 2: these settings, from stage 1's set.
    total = total_generations(settings)
    first = replace(
        settings,
        two_stage=False,
        bounds_as_constraints=False,
        standing_as_constraint=False,
        stall_only_inside=False,
    )
    one = max(settings.restarts, settings.feasible_restarts) * settings.generations
    stage = [
        checkpoint.with_name(f"{checkpoint.stem}.stage{k}{checkpoint.suffix}") if checkpoint else None
        for k in (1, 2)
    ]
    body1 = model.replace(dict(settings.first_stage_changes)) if settings.first_stage_changes else model
    # Each search's set is judged (a 10 s run) only where more searches could follow.
    inside = (
        (lambda res: rises_on_its_feet(body1, res.values, settings))
        if settings.feasible_restarts > settings.restarts
        else None
    )
    res1 = _restarts(body1, first, threads, stage[0], progress, 0, total, settings.feasible_restarts, inside)
    start2 = model.replace(written(res1.values))
    return _restarts(start2, replace(settings, two_stage=False), threads, stage[1], progress, one, total)


#: Weights at or below this are left out of the file `write` stores (absent = 0): the
#: extraction's NMF leaves residues of ≈ 1e-13.
WRITTEN_MIN_WEIGHT = 1e-12


def written(values: Mapping[str, float]) -> dict[str, float]:
    """A set's parameter values as `write` stores them (weights ≤ WRITTEN_MIN_WEIGHT are 0): stage
    2 starts from stage 1's set as its file would give it."""
    return {p: 0.0 if ".weight." in p and v <= WRITTEN_MIN_WEIGHT else v for p, v in values.items()}


def rises_on_its_feet(model: Model, values: Mapping[str, float], s: Settings) -> bool:
    """The set's nominal run, to the model's horizon, stands up and stays up with the chair face's
    push within `face_push_limit_n`: a first stage that ends here hands the second a rise it can
    refine (`feasible_restarts`; H36: a set that never rises keeps the face's limit too, H35)."""
    o = simulate(model.replace(written(values)), record=False).outcome
    return (
        o.label == "stood_up"
        and o.stays_up
        and o.metrics["rise_peak_chair_face_force_n"] <= s.face_push_limit_n
    )


def total_generations(settings: Settings) -> int:
    """The generations `calibrate` counts in its progress: every search's budget, per stage."""
    if not settings.two_stage:
        return settings.restarts * settings.generations
    return (max(settings.restarts, settings.feasible_restarts) + settings.restarts) * settings.generations


def _restarts(
    model: Model,
    settings: Settings,
    threads: int,
    checkpoint: Path | None,
    progress: Callable[[int, int, float], None] | None,
    offset: int,
    total: int,
    until_feasible: int = 0,
    inside: Callable[[Result], bool] | None = None,
) -> Result:
    """`settings.restarts` searches of one stage, the cheapest kept; progress counted from `offset`
    of `total`. With `until_feasible` > `restarts` and `inside`, more searches follow while none
    of them has ended `inside`, up to `until_feasible` in all."""
    best: Result | None = None
    found_inside = False
    k = 0
    while k < settings.restarts or (inside is not None and k < until_feasible and not found_inside):
        one = replace(settings, seed=settings.seed + k, restarts=1)
        path = checkpoint
        if checkpoint is not None and (settings.restarts > 1 or until_feasible > 1):
            path = checkpoint.with_name(f"{checkpoint.stem}.seed{one.seed}{checkpoint.suffix}")
        done = offset + k * settings.generations
        found = best.cost if best is not None else math.inf

        def step(gen: int, _n: int, cost: float, done: int = done, found: float = found) -> None:
            if progress is not None:
                progress(done + gen, total, min(cost, found))

        res = _search(model, one, threads, path, step)
        if len(res.history) < settings.generations:  # converged early: its budget is done too
            step(settings.generations, settings.generations, res.cost)
        if best is None or res.cost < best.cost:
            best = res
        if inside is not None and not found_inside:
            found_inside = inside(res)
        k += 1
    assert best is not None
    return best


def _search(
    model: Model,
    s: Settings,
    threads: int,
    checkpoint: Path | None,
    progress: Callable[[int, int, float], None],
) -> Result:
    """One CMA-ES search of the rule, seed `s.seed`."""
    # The objective is the one the shipped sets were derived with (engine <= 0.14): a run goes on
    # past its feet leaving the floor over the toes (engine 0.15's stop) and past a decided fall
    # landing against the chair (engine 0.16's). Those stops end only runs that have already
    # failed, so they cannot change which candidate stands, but they shorten them and with them
    # the whole-run terms (effort, floor pull) that rank failures against each other, and CMA-ES's
    # path follows the ranking (docs/calibration.md H44, H45).
    base = model.replace(
        {
            "outcome.early_stop": True,
            "outcome.stop_at_feet_off_floor": False,
            "outcome.stop_at_fallen_onto_chair": False,
        }
    )
    genome = Genome(base)
    scen = scenarios(base, s)
    n_bodies = len(s.ensemble)
    paths = list(genome.values(np.zeros(genome.dim)).keys())
    # The checkpoint belongs to this search: these settings, this start set and this body.
    # (`restarts` is not part of one search: a search's checkpoint is valid whatever their number.)
    # (Nor is `stall_only_inside`: it decides only where a search stops, not its generations.)
    search_settings = {
        k: v for k, v in asdict(s).items() if k not in ("restarts", "feasible_restarts", "stall_only_inside")
    }
    key = (search_settings, genome.start, [(path, value) for path, value, *_ in base.params()])
    horizon = base.get("simulation.duration_s")
    # Every scenario is a set of parameter changes: one sweep of candidates × scenarios, with the
    # changed parameters as columns (so both threads stay busy while short runs end early).
    scen_paths = sorted({p for _, ch in scen for p in ch})
    scen_values = np.array([[ch.get(p, base.get(p)) for p in scen_paths] for _, ch in scen])

    def sweep(cols: list[str], table: np.ndarray, parts: int) -> list[dict[str, Any]]:
        """Run `table`'s rows (`parts` scenarios of equal length, one after the other) and split
        the results by scenario."""
        every = _core.SweepEngine(base.core, [(cols, table)], None, threads).run(0, len(table))
        n = len(table) // parts
        return [{key: col[k * n : (k + 1) * n] for key, col in every.items()} for k in range(parts)]

    def evaluate(xs: Sequence[np.ndarray]) -> list[float]:
        n = len(xs)
        rows = np.array([[v[p] for p in paths] for v in map(genome.values, xs)])
        table = np.vstack([np.hstack([rows, np.tile(v, (n, 1))]) for v in scen_values])
        runs = sweep([*paths, *scen_paths], table, len(scen))
        forces = success_pushes(s)
        if forces:
            # The pushes at each candidate's own success (a candidate that does not stand up gets
            # its push after the horizon: not held, as its nominal run).
            t = np.array([_metric(runs[0], i, "success_time_s") for i in range(n)])
            t = np.where(np.isfinite(t), t, horizon)
            cols = [*paths, "perturbation.start_s", "perturbation.force_x_n", "perturbation.duration_s"]
            dur = s.push_duration_s
            push = [np.column_stack([t, np.full(n, g), np.full(n, dur)]) for g in forces]
            table = np.vstack([np.hstack([rows, p]) for p in push])
            runs += sweep(cols, table, len(forces))
        return [
            cost_of(runs, i, n_bodies, base, s) + s.distance_weight * float(np.dot(x, x))
            for i, x in enumerate(xs)
        ]

    state = _load_checkpoint(checkpoint, key)
    if state is None:
        x0 = np.zeros(genome.dim)
        opts = {
            "seed": s.seed + 1,
            "popsize": s.population,
            "bounds": [-s.gene_bound, s.gene_bound],
            "verbose": -9,
        }
        es = cma.CMAEvolutionStrategy(x0, s.sigma0, opts)
        # The start set is the first best: the result is never worse than where the search starts.
        best = Result(genome.values(x0), evaluate([x0])[0], -1, [0.0] * genome.dim, seed=s.seed)
        gen0 = 0
    else:
        es, best, gen0 = state
        best.seed = s.seed  # (the key holds the seed; files before H22 have no field for it)
        progress(gen0, s.generations, best.cost)  # where the resumed search stands
    for gen in range(gen0, s.generations):
        if stalled(best.history, s.stall_generations, s.stall_tolerance) and (
            not s.stall_only_inside or best.cost < BOUND_OFFSET
        ):
            break  # (tested before each generation, so a resumed converged search ends at once)
        xs = es.ask()
        costs = evaluate(xs)
        es.tell(xs, costs)
        i = int(np.argmin(costs))
        if costs[i] < best.cost:
            genes = [float(v) for v in xs[i]]
            best = Result(genome.values(xs[i]), float(costs[i]), gen, genes, best.history, s.seed)
        best.history.append((gen, float(min(costs)), float(np.median(costs))))
        if checkpoint is not None:
            _save_checkpoint(checkpoint, key, es, best, gen + 1)
        progress(gen + 1, s.generations, best.cost)
    return best


def stalled(history: Sequence[tuple[int, float, float]], window: int, tolerance: float) -> bool:
    """Whether a search has converged: over the last `window` generations its best generation
    cost fell by less than `tolerance` below the best of the generations before them (`history`
    holds (generation, best, median) per generation; never with `window` = 0)."""
    if window <= 0 or len(history) <= window:
        return False
    before = min(h[1] for h in history[:-window])
    return before - min(h[1] for h in history) < tolerance


def _save_checkpoint(path: Path, key: Any, es: Any, best: Result, gen: int) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(pickle.dumps({"key": key, "es": es, "best": best, "gen": gen}))
    tmp.replace(path)


def _load_checkpoint(path: Path | None, key: Any) -> tuple[Any, Result, int] | None:
    if path is None or not path.exists():
        return None
    d = pickle.loads(path.read_bytes())  # our own file, written by _save_checkpoint
    if d.get("key") != key:
        raise _core.SynstandError(
            f"{path}: checkpoint of another model or other settings; remove it to start anew"
        )
    return d["es"], d["best"], int(d["gen"])


def write(path: Path, model: Model, result: Result, settings: Settings, start_file: str) -> Path:
    """Write the calibrated set as a synergy model file with the rule's provenance."""
    n = model.n_synergies
    v = result.values
    w = np.array([[v[f"synergy.{k}.weight.{m}"] for k in range(1, n + 1)] for m in MUSCLES])
    patterns = [{f: v[f"synergy.{k}.{f}"] for f in _TRAPEZOID} for k in range(1, n + 1)]
    settings_table: dict[str, Any] = {
        k: val for k, val in asdict(settings).items() if k not in ("ensemble", "first_stage_changes")
    }
    settings_table["first_stage_changes"] = [f"{p} = {v:g}" for p, v in settings.first_stage_changes]
    bodies = [" ".join(f"{p}×{f:g}" for p, f in body) or "nominal" for body in settings.ensemble]
    settings_table["ensemble"] = bodies
    prov: dict[str, Any] = {
        "generator": "synstand calibrate: the calibration rule "
        "(synstand.study.calibrate; docs/calibration.md)",
        "start_set": start_file,
        "model": model.name,
        "rule": {
            "search": "CMA-ES (cma), genes bounded, from the start set"
            + ("; stage 2 from stage 1's set, the bounds as constraints" if settings.two_stage else ""),
            "objective": "effort + tracking of the reference motion and its speed + distance to the "
            "start set + penalties (stand, stay up, ensemble of bodies, ±push, "
            "issue 7's physiological bounds, the chair's push on the knees)",
            "blind_to_the_onset_experiment": True,
        },
        "settings": settings_table,
        "result": {"cost": result.cost, "best_generation": result.generation, "seed": result.seed},
    }
    return write_synergy_toml(path, w, patterns, prov, min_weight=WRITTEN_MIN_WEIGHT)
