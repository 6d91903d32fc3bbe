"""The calibration rule (synstand.study.calibrate): blind to onset shifts, deterministic for a
seed, restartable, and its synergy file loads back as the set it found."""

from __future__ import annotations

import ast
import inspect
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import synstand
from synstand import _core
from synstand.study import calibrate as rule

pytestmark = pytest.mark.slow

#: A tiny search (for the tests, not for conclusions): two bodies, a few candidates, one stage.
TINY = rule.Settings(
    generations=2,
    population=4,
    restarts=1,
    ensemble=((), (("muscle_law.strength_scale", 0.95),)),
    two_stage=False,
    # The pieces H35-H38 added, off: each test below turns on the one it is about.
    feasible_restarts=0,
    stall_only_inside=False,
    first_stage_changes=(),
)
#: The rule with its bounds as prices alone (its first stage before H32): the weights show in the cost.
PRICES = rule.Settings(bounds_as_constraints=False, standing_as_constraint=False, face_as_constraint=False)


def test_the_rule_reads_no_onset_shift(model: synstand.Model) -> None:
    # No name, attribute or string in the code (docstrings aside) refers to an onset shift.
    tree = ast.parse(inspect.getsource(rule))
    docstrings = {
        id(n.body[0].value)
        for n in ast.walk(tree)
        if isinstance(n, (ast.Module, ast.FunctionDef, ast.ClassDef))
        and n.body
        and isinstance(n.body[0], ast.Expr)
        and isinstance(n.body[0].value, ast.Constant)
    }
    words = [
        str(getattr(n, "id", None) or getattr(n, "attr", None) or getattr(n, "value", ""))
        for n in ast.walk(tree)
        if isinstance(n, (ast.Name, ast.Attribute, ast.Constant)) and id(n) not in docstrings
    ]
    assert not [w for w in words if "onset_shift" in w]
    genome = rule.Genome(model)
    paths = genome.values(np.zeros(genome.dim))
    assert not any("onset_shift" in p or "amplitude_scale" in p for p in paths)
    # The start set is reproduced by the zero gene vector.
    for p, v in paths.items():
        assert v == pytest.approx(model.get(p), abs=1e-12), p


def test_same_seed_same_bytes_and_resume(model: synstand.Model, tmp_path: Path) -> None:
    a = rule.calibrate(model, TINY, threads=1)
    b = rule.calibrate(model, TINY, threads=2)
    fa, fb = (
        rule.write(tmp_path / "a.toml", model, a, TINY, "start"),
        rule.write(tmp_path / "b.toml", model, b, TINY, "start"),
    )
    assert fa.read_bytes() == fb.read_bytes(), "thread count changed the result"
    # Interrupted after one generation and resumed: the same result as in one go.
    ckpt = tmp_path / "search.ckpt"
    rule.calibrate(model, replace(TINY, generations=1), checkpoint=ckpt)
    with pytest.raises(synstand.SynstandError, match="checkpoint of another model or other settings"):
        rule.calibrate(model, replace(TINY, generations=2, seed=5), checkpoint=ckpt)
    heavier = model.replace({"segments.hat.mass_kg": model.get("segments.hat.mass_kg") * 1.05})
    with pytest.raises(synstand.SynstandError, match="checkpoint of another model"):  # same synergies
        rule.calibrate(heavier, replace(TINY, generations=1), checkpoint=ckpt)
    # Same settings but one more generation: a different key, so it must start anew — use the
    # full settings from the start instead and resume after the first generation.
    ckpt2 = tmp_path / "search2.ckpt"
    seen: list[int] = []

    class Stop(Exception):
        pass

    def stop_after_first(gen: int, _n: int, _best: float) -> None:
        seen.append(gen)
        if gen == 1:
            raise Stop

    with pytest.raises(Stop):
        rule.calibrate(model, TINY, checkpoint=ckpt2, progress=stop_after_first)
    resumed = rule.calibrate(model, TINY, checkpoint=ckpt2)
    assert resumed.values == a.values and resumed.cost == a.cost


def test_restarts_keep_the_lowest_cost_of_independent_searches(model: synstand.Model, tmp_path: Path) -> None:
    """H22: `restarts` searches at seeds S, S + 1, … are the single searches at those seeds, and
    the rule keeps the cheapest; each search resumes from its own checkpoint."""
    singles = [rule.calibrate(model, replace(TINY, seed=seed)) for seed in (3, 4, 5)]
    seen: list[tuple[int, int]] = []
    best = rule.calibrate(
        model,
        replace(TINY, seed=3, restarts=3),
        checkpoint=tmp_path / "c.pkl",
        progress=lambda g, n, _b: seen.append((g, n)),
    )
    cheapest = min(singles, key=lambda r: r.cost)  # `min` keeps the first of equal costs
    assert (best.values, best.cost, best.seed) == (cheapest.values, cheapest.cost, cheapest.seed)
    assert [r.seed for r in singles] == [3, 4, 5]
    assert seen == [(g, 6) for g in range(1, 7)]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.seed3.pkl", "c.seed4.pkl", "c.seed5.pkl"]
    # A single search's checkpoint is valid whatever the number of restarts.
    again = rule.calibrate(model, replace(TINY, seed=4), checkpoint=tmp_path / "c.seed4.pkl")
    assert (again.values, again.cost) == (singles[1].values, singles[1].cost)
    with pytest.raises(synstand.SynstandError, match="restarts = 0"):
        rule.calibrate(model, replace(TINY, restarts=0))


def test_two_stages_are_the_priced_search_then_the_constrained_one_from_its_set(
    model: synstand.Model, tmp_path: Path
) -> None:
    """H30: the two-stage rule is the search with the bounds as prices, then the search with
    these settings from that set as its file stores it; progress counts both stages; each stage
    has its own checkpoints."""
    two = replace(TINY, two_stage=True, bounds_as_constraints=True, standing_as_constraint=True)
    first = rule.calibrate(
        model, replace(two, two_stage=False, bounds_as_constraints=False, standing_as_constraint=False)
    )
    second = rule.calibrate(model.replace(rule.written(first.values)), replace(two, two_stage=False))
    seen: list[tuple[int, int]] = []
    both = rule.calibrate(
        model, two, checkpoint=tmp_path / "c.pkl", progress=lambda g, n, _b: seen.append((g, n))
    )
    assert (both.values, both.cost) == (second.values, second.cost)
    assert rule.total_generations(two) == 4 and seen == [(g, 4) for g in range(1, 5)]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.stage1.pkl", "c.stage2.pkl"]
    # Weights at the file's threshold or below are 0 in stage 2's start, as `write` leaves them out.
    assert rule.written({"synergy.1.weight.SOL": 1e-13, "synergy.1.onset_s": 1e-13}) == {
        "synergy.1.weight.SOL": 0.0,
        "synergy.1.onset_s": 1e-13,
    }


def test_written_file_loads_as_the_found_set(model: synstand.Model, tmp_path: Path) -> None:
    res = rule.calibrate(model, TINY)
    path = rule.write(tmp_path / "s.toml", model, res, TINY, "start")
    loaded = model.with_synergies(path)
    for p, v in res.values.items():
        assert loaded.get(p) == pytest.approx(v, rel=1e-12, abs=1e-12), p


def test_success_pushes_are_a_pair_of_opposite_forces_or_none() -> None:
    """The runs a candidate gets beyond `scenarios` (what bench_calibrate counts)."""
    assert rule.success_pushes(rule.Settings(success_push_force_n=100.0)) == (100.0, -100.0)
    assert rule.success_pushes(rule.Settings(success_push_force_n=0.0)) == ()


def _nominal_cost(model: synstand.Model, metric: str, value: float, settings: rule.Settings) -> float:
    """The rule's cost of a nominal run that stands and stays up, all metrics 0 but `metric`."""
    names = list(synstand.METRIC_NAMES)
    metrics = np.zeros((1, len(names)))
    metrics[0, names.index(metric)] = value
    metrics[0, names.index("rise_muscle_positive_work_j")] = 100.0
    run = {"label": [list(_core.LABEL_NAMES).index("stood_up")], "stays_up": [True], "metrics": metrics}
    return rule.cost_of([run], 0, 1, model, settings)


def test_the_rise_peak_joint_speed_costs_its_excess_over_the_bound(model: synstand.Model) -> None:
    """H17's term: weight × (the nominal run's peak joint speed − bound)⁺, nothing below the bound."""
    s = PRICES

    def cost(speed_radps: float) -> float:
        return _nominal_cost(model, "rise_peak_joint_speed_radps", speed_radps, s)

    assert cost(s.joint_speed_bound_radps - 1.0) == cost(0.0)
    assert cost(s.joint_speed_bound_radps + 6.0) - cost(0.0) == pytest.approx(
        6.0 * s.joint_speed_weight_per_radps
    )


def test_the_chair_face_push_costs_its_weight_per_body_weight(model: synstand.Model) -> None:
    """H18's term: weight × the nominal rise's peak push of the chair's front face / body weight."""
    body_weight_n = rule.body_mass_kg(model) * model.get("body.gravity_mps2")
    for s in (PRICES, replace(PRICES, chair_face_weight_per_bw=0.0)):
        extra = _nominal_cost(model, "rise_peak_chair_face_force_n", body_weight_n, s)
        base = _nominal_cost(model, "rise_peak_chair_face_force_n", 0.0, s)
        assert extra - base == pytest.approx(s.chair_face_weight_per_bw, abs=1e-12)


def test_the_floor_pull_costs_its_weight_per_body_weight(model: synstand.Model) -> None:
    """H26's term: weight × the floor's largest pull on the feet / body weight; a floor that only
    pushes costs nothing."""
    body_weight_n = rule.body_mass_kg(model) * model.get("body.gravity_mps2")
    for s in (replace(PRICES, floor_pull_weight_per_bw=0.0), PRICES):
        pull = _nominal_cost(model, "floor_min_force_y_n", -0.5 * body_weight_n, s)
        push = _nominal_cost(model, "floor_min_force_y_n", 300.0, s)
        base = _nominal_cost(model, "floor_min_force_y_n", 0.0, s)
        assert push == base
        assert pull - base == pytest.approx(0.5 * s.floor_pull_weight_per_bw, abs=1e-12)


def test_bounds_as_constraints_rank_a_violation_below_every_kept_bound(model: synstand.Model) -> None:
    """H29's rule (the second stage's since H30): a nominal run outside a bound costs BOUND_OFFSET ×
    (1 + its violation) more, the violation being Σ (value / bound − 1)⁺; inside every bound,
    nothing more."""
    on = replace(PRICES, bounds_as_constraints=True)
    off = PRICES
    for metric, inside, outside, excess in (
        ("peak_activation", 0.79, 0.88, 0.1),
        ("rise_feedback_share_ankle", 0.29, 0.36, 0.2),
        ("rise_peak_chair_face_force_n", 39.0, 78.0, 1.0),
    ):
        for value, extra in ((inside, 0.0), (outside, rule.BOUND_OFFSET * (1.0 + excess))):
            diff = _nominal_cost(model, metric, value, on) - _nominal_cost(model, metric, value, off)
            assert diff == pytest.approx(extra, rel=1e-9, abs=1e-9), (metric, value)
    # The floor's pull: its bound is a share of body weight, a push never breaks it.
    body_weight_n = rule.body_mass_kg(model) * model.get("body.gravity_mps2")
    for force_n, extra in ((300.0, 0.0), (-0.04 * body_weight_n, 0.0), (-0.1 * body_weight_n, 2.0)):
        diff = _nominal_cost(model, "floor_min_force_y_n", force_n, on) - _nominal_cost(
            model, "floor_min_force_y_n", force_n, off
        )
        assert diff == pytest.approx(extra * rule.BOUND_OFFSET if extra else 0.0, rel=1e-9, abs=1e-9)


def test_face_as_constraint_ranks_a_push_over_the_limit_below_every_other_with_prices(
    model: synstand.Model,
) -> None:
    """H32's switch: with the other bounds as prices, a nominal rise whose face push exceeds the
    limit costs BOUND_OFFSET × (1 + excess / limit) more, one at or below it nothing more, and the
    other bounds stay prices; with the bounds as constraints it changes nothing (the face is one
    of them)."""
    on = replace(PRICES, face_as_constraint=True)
    limit = on.face_push_limit_n
    for push_n, extra in ((0.0, 0.0), (limit, 0.0), (3.0 * limit, rule.BOUND_OFFSET * 3.0)):
        diff = _nominal_cost(model, "rise_peak_chair_face_force_n", push_n, on) - _nominal_cost(
            model, "rise_peak_chair_face_force_n", push_n, PRICES
        )
        assert diff == pytest.approx(extra, rel=1e-9, abs=1e-9), push_n
    for metric, value in (("peak_activation", 0.9), ("rise_feedback_share_ankle", 0.5)):
        assert _nominal_cost(model, metric, value, on) == _nominal_cost(model, metric, value, PRICES)
    both = replace(PRICES, bounds_as_constraints=True)
    both_and_face = replace(both, face_as_constraint=True)
    for push_n in (0.0, 3.0 * limit):
        with_face = _nominal_cost(model, "rise_peak_chair_face_force_n", push_n, both_and_face)
        assert with_face == _nominal_cost(model, "rise_peak_chair_face_force_n", push_n, both)


def test_standing_as_constraint_breaks_by_one_when_the_nominal_falls(model: synstand.Model) -> None:
    """H30's rule: with the bounds as constraints, a nominal run that does not stay up breaks a
    constraint by 1 (BOUND_OFFSET × 2 more), one that stands and stays up by 0."""
    names = list(synstand.METRIC_NAMES)
    metrics = np.zeros((1, len(names)))
    metrics[0, names.index("rise_muscle_positive_work_j")] = 100.0
    metrics[0, names.index("fall_time_s")] = 4.0
    stood = list(_core.LABEL_NAMES).index("stood_up")
    both = rule.Settings(bounds_as_constraints=True, standing_as_constraint=True)
    bounds = rule.Settings(bounds_as_constraints=True, standing_as_constraint=False)
    for up, extra in ((True, 0.0), (False, 2.0 * rule.BOUND_OFFSET)):
        run = {"label": [stood], "stays_up": [up], "metrics": metrics}
        diff = rule.cost_of([run], 0, 1, model, both) - rule.cost_of([run], 0, 1, model, bounds)
        assert diff == pytest.approx(extra, abs=1e-9)


def test_a_joint_past_its_range_costs_its_weight_per_rad(model: synstand.Model) -> None:
    """H19's term (off by default, rejected): weight × the nominal rise's largest excursion of a
    joint past its range."""
    for s in (PRICES, replace(PRICES, range_excursion_weight_per_rad=100.0)):
        extra = _nominal_cost(model, "rise_peak_range_excursion_rad", 0.2, s)
        base = _nominal_cost(model, "rise_peak_range_excursion_rad", 0.0, s)
        assert extra - base == pytest.approx(0.2 * s.range_excursion_weight_per_rad, abs=1e-12)


def test_stalled_reads_the_improvement_over_the_last_window() -> None:
    """H24's convergence test: stalled once the best of the last `window` generations is less
    than `tolerance` below the best before them; never with window 0 or too short a history."""
    hist = [(0, 10.0, 12.0), (1, 8.0, 9.0), (2, 7.9, 8.5), (3, 7.7, 8.0)]
    assert not rule.stalled(hist, 0, 0.5)
    assert not rule.stalled(hist, 4, 0.5)  # no generation before the window
    assert rule.stalled(hist, 2, 0.5)  # 8.0 → 7.7: 0.3 < 0.5
    assert not rule.stalled(hist, 2, 0.25)
    assert not rule.stalled(hist, 3, 0.5)  # 10.0 → 7.7
    # A worse generation in the window does not count as progress (the best is what counts).
    assert rule.stalled([(0, 5.0, 6.0), (1, 9.0, 9.5), (2, 5.1, 6.0)], 2, 0.01)


def test_a_stalled_search_stops_and_resumes_stopped(model: synstand.Model, tmp_path: Path) -> None:
    """With stall_generations = 1 and an infinite tolerance every search has converged after its
    second generation: it stops there (of 5), and a resume from its checkpoint runs nothing more."""
    s = replace(TINY, generations=5, stall_generations=1, stall_tolerance=float("inf"))
    ckpt = tmp_path / "s.pkl"
    first: list[int] = []
    res = rule.calibrate(model, s, checkpoint=ckpt, progress=lambda g, _n, _b: first.append(g))
    assert [h[0] for h in res.history] == [0, 1] and first == [1, 2, 5]
    seen: list[int] = []
    again = rule.calibrate(model, s, checkpoint=ckpt, progress=lambda g, _n, _b: seen.append(g))
    assert seen == [2, 5] and (again.values, again.cost) == (res.values, res.cost)  # (5: the budget done)
    # The first two generations are those of a search without the test (the stop reads only).
    two = rule.calibrate(model, replace(TINY, generations=2))
    assert (two.values, two.cost, two.history) == (res.values, res.cost, res.history)


def test_feasible_restarts_add_searches_while_none_rises_on_its_feet(
    model: synstand.Model, monkeypatch: pytest.MonkeyPatch
) -> None:
    """H35, H36: with `feasible_restarts`, a stage's searches go on past `restarts` (seeds S + 3,
    …) while none has ended `inside` (in the rule: `rises_on_its_feet`), and stop at the first
    one that has or at `feasible_restarts` searches; the cheapest is kept, inside or not; without,
    exactly `restarts` run."""
    costs = {0: 5000.0, 1: 4000.0, 2: 3000.0, 3: 360.0, 4: 80.0, 5: 70.0}
    rises = {4, 5}
    ran: list[int] = []

    def fake_search(_model, s, _threads, _path, _progress):  # type: ignore[no-untyped-def]
        ran.append(s.seed)
        history = [(0, 0.0, 0.0)] * s.generations
        return rule.Result(
            values={}, cost=costs.get(s.seed, 9000.0), generation=0, genes=[], history=history, seed=s.seed
        )

    monkeypatch.setattr(rule, "_search", fake_search)
    inside = lambda r: r.seed in rises  # noqa: E731
    s = replace(TINY, restarts=3)
    assert rule._restarts(model, s, 1, None, None, 0, 1).seed == 2 and ran == [0, 1, 2]
    ran.clear()
    # Seed 3 is cheaper than the first three but does not rise (H35's): the search goes on to seed 4.
    best = rule._restarts(model, s, 1, None, None, 0, 1, 9, inside)
    assert (best.seed, best.cost) == (4, 80.0) and ran == [0, 1, 2, 3, 4]
    ran.clear()
    rises.clear()
    best = rule._restarts(model, s, 1, None, None, 0, 1, 9, inside)
    assert ran == list(range(9)) and best.seed == 5
    # One of the first three rises: no search is added.
    ran.clear()
    rises.add(1)
    assert rule._restarts(model, s, 1, None, None, 0, 1, 9, inside).seed == 2 and ran == [0, 1, 2]


def test_rises_on_its_feet_is_the_nominal_stand_with_the_face_within_its_limit(model: synstand.Model) -> None:
    """H36: the default's set rises (stands, stays up, no face push); with S3 gone it does not."""
    s = rule.Settings()
    assert rule.rises_on_its_feet(model, {}, s)
    assert not rule.rises_on_its_feet(model, {"synergy.3.amplitude": 0.0}, s)
    assert not rule.rises_on_its_feet(model, {}, replace(s, face_push_limit_n=-1.0))


def test_stall_only_inside_lets_a_search_outside_the_constraints_run_on(
    model: synstand.Model, monkeypatch: pytest.MonkeyPatch
) -> None:
    """H37: with `stall_only_inside` a stalled search stops only once its best is inside the
    constraints (a cost below `BOUND_OFFSET`); without, the stall test alone decides."""
    monkeypatch.setattr(rule, "stalled", lambda *_a: True)  # every search has stalled at once
    assert rule.calibrate(model, TINY).history == []
    assert rule.calibrate(model, replace(TINY, stall_only_inside=True)).history == []  # inside: stops
    monkeypatch.setattr(rule, "BOUND_OFFSET", -1.0)  # every best is outside
    ran = rule.calibrate(model, replace(TINY, stall_only_inside=True))
    assert len(ran.history) == TINY.generations


def test_first_stage_changes_move_only_the_first_search_to_the_changed_body(model: synstand.Model) -> None:
    """H38: with `first_stage_changes` stage 1 searches on the changed body, stage 2 on the model
    as given from stage 1's set (here a weaker body, which changes the costs for sure; H38 uses
    the chair's soft face)."""
    weaker = (("muscle_law.strength_scale", 0.9),)
    two = replace(TINY, two_stage=True, bounds_as_constraints=True, standing_as_constraint=True)
    first_settings = replace(two, two_stage=False, bounds_as_constraints=False, standing_as_constraint=False)
    first = rule.calibrate(model.replace(dict(weaker)), first_settings)
    second = rule.calibrate(model.replace(rule.written(first.values)), replace(two, two_stage=False))
    both = rule.calibrate(model, replace(two, first_stage_changes=weaker))
    assert (both.values, both.cost) == (second.values, second.cost)
    plain = rule.calibrate(model, two)
    assert plain.values != both.values or plain.cost != both.cost


def test_the_objective_is_blind_to_the_feet_off_floor_stop(model: synstand.Model) -> None:
    """The rule's runs go on past the feet leaving the floor over the toes (docs/calibration.md
    H45): a start whose candidates go over their toes gives the same search with the model's stop
    on (the default since engine 0.15) as with it off. Were the stop left on in the search, its
    shorter failing runs would cost less effort, and the two would differ (checked)."""
    start = model.replace({"synergy.3.amplitude_scale": 1.2, "synergy.2.amplitude_scale": 1.3})
    assert synstand.simulate(start, record=False).outcome.stop_reason == "feet_off_floor"
    on = rule.calibrate(start, TINY)
    off = rule.calibrate(start.replace({"outcome.stop_at_feet_off_floor": False}), TINY)
    assert on.cost == off.cost and on.values == off.values


def test_the_objective_is_blind_to_the_fallen_onto_chair_stop(model: synstand.Model) -> None:
    """The rule's runs go on past a decided fall landing against the chair (engine 0.16's stop;
    docs/calibration.md H46): a start that falls backward onto the chair gives the same search with
    the stop on (the default) as with it off. Were the stop left on in the search, its shorter
    failing runs would cost less effort, and the two would differ (checked)."""
    start = model.replace({"synergy.2.amplitude_scale": 0.6})
    assert synstand.simulate(start, record=False).outcome.stop_reason == "fallen_onto_chair"
    on = rule.calibrate(start, TINY)
    off = rule.calibrate(start.replace({"outcome.stop_at_fallen_onto_chair": False}), TINY)
    assert on.cost == off.cost and on.values == off.values
