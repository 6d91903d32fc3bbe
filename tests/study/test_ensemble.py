"""Issue 8's ensemble (synstand.study.ensemble): the members, the seated start re-derived for
another chair height, the paper's pattern judged as a direct simulation sees it, the cut of the
δ3 axis into classes, the spread, the figure and the `synstand ensemble` command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import synstand
from synstand.study import boundaries as B
from synstand.study import calibrate as rule
from synstand.study import ensemble as E
from synstand.viz import figures
from tests.cli_runner import run_cli

JOINTS = ("ankle", "knee", "hip", "trunk")


def _q(model: synstand.Model, changes: dict[str, float]) -> np.ndarray:
    return np.array([changes.get(f"initial.q_rad.{j}", model.get(f"initial.q_rad.{j}")) for j in JOINTS])


@pytest.mark.parametrize("dh_m", [-0.02, 0.0, 0.02, 0.05])
def test_seated_start_keeps_the_seat_load_and_the_trunk(model: synstand.Model, dh_m: float) -> None:
    h0 = model.get("chair.height_m")
    q0, q = _q(model, {}), _q(model, E.seated_start(model, h0 + dh_m))
    p0, p = model.joint_positions(q0), model.joint_positions(q)
    # The seat's compression (so its load, k·compression) is the base posture's.
    assert (h0 + dh_m) - p[2, 1] == pytest.approx(h0 - p0[2, 1], abs=1e-12)
    # Shank, pelvis and HAT keep their orientation: the segments above the hip are translated.
    assert np.allclose(p[:2], p0[:2], atol=1e-12)
    assert np.allclose(p[3:] - p[2], p0[3:] - p0[2], atol=1e-12)
    if dh_m == 0.0:
        assert np.allclose(q, q0, atol=1e-12)


def test_seated_start_refuses_a_chair_the_thigh_cannot_reach(model: synstand.Model) -> None:
    with pytest.raises(synstand.SynstandError, match="chair.height_m"):
        E.seated_start(model, model.get("chair.height_m") + 1.0)


def test_members_are_valid_changes_of_the_model(model: synstand.Model) -> None:
    ms = E.members(model)
    assert len(ms) == 16 and ms[0].name == "nominal" and ms[0].changes == {}
    assert len({m.name for m in ms}) == 16
    assert {m.name for m in ms if m.body} == {
        "mass +5 %", "mass −5 %", "f_max +5 %", "f_max −5 %",
        "chair +2 cm", "chair −2 cm", "SRS γ +20 %", "SRS γ −20 %",
    }  # fmt: skip
    for m in ms[1:]:
        changed = model.replace(m.changes)  # every path exists and every value is in range
        assert any(changed.get(p) != model.get(p) for p in m.changes), m.name
    chair = next(m for m in ms if m.name == "chair +2 cm").changes
    assert chair["chair.height_m"] == pytest.approx(model.get("chair.height_m") + 0.02)


def test_postural_gain_members_scale_the_gains_the_model_uses(model: synstand.Model) -> None:
    """±20 % of the gains that act: the coupled design's factor on the default (engine 0.6), the
    per-joint K_P, K_D where `postural.inertia_gains` is off (the per_joint_pd variant)."""
    up = next(m for m in E.members(model) if m.name == "postural gains +20 %").changes
    assert model.get("postural.inertia_gains") == 1.0
    assert up == {"postural.coupled_gain_scale": pytest.approx(1.2)}
    per_joint = synstand.Model.variant("per_joint_pd")
    up = next(m for m in E.members(per_joint) if m.name == "postural gains +20 %").changes
    assert len(up) == 8 and up["postural.kp_nm_per_rad.hip"] == pytest.approx(1.2 * 2.3)


def test_pattern_is_what_direct_simulations_show(model: synstand.Model) -> None:
    pat = E.pattern(model)
    eta = model.get("outcome.height_threshold_m")
    for row in pat.rows:
        o = synstand.simulate(model, onset_shifts_s={3: row["d3_s"]}).outcome
        assert (row["label"], row["strategy"], row["stays_up"]) == (o.label, o.strategy, o.stays_up)
        assert row["max_com_height_m"] == o.metrics["max_com_height_m"]
    by = {round(r["d3_s"] * 1000): r for r in pat.rows}
    assert pat.criteria["−100 fails, η never reached"] == (
        by[-100]["label"] != "stood_up" and by[-100]["max_com_height_m"] < eta
    )
    assert pat.criteria["−50 momentum"] == (
        by[-50]["label"] == "stood_up" and by[-50]["strategy"] == "momentum"
    )
    assert pat.holds == all(pat.criteria.values())


def test_segments_cut_the_axis_at_the_boundaries() -> None:
    bs = [B.Boundary(-0.1005, -0.1, "a", "b"), B.Boundary(0.05, 0.0505, "b", "c")]
    segs = B.segments(bs, -0.2, 0.2, "ignored")
    assert [c for *_, c in segs] == ["a", "b", "c"]
    assert segs[0][0] == -0.2 and segs[-1][1] == 0.2
    assert segs[0][1] == pytest.approx(-0.10025) and segs[1][1] == pytest.approx(0.05025)
    assert B.segments([], -0.2, 0.2, "x") == [(-0.2, 0.2, "x")]


def _result(name: str, bounds: list[B.Boundary], holds: bool) -> E.MemberResult:
    pat = E.Pattern([], {"c": holds})
    return E.MemberResult(
        E.Member(name, {}, False), "nominal", pat, bounds, B.segments(bounds, -0.2, 0.2, "a")
    )


def test_spread_counts_each_boundary_kind_once_per_member() -> None:
    rs = [
        _result("x", [B.Boundary(-0.1, -0.0995, "a", "b"), B.Boundary(0.0, 0.0005, "b", "a")], True),
        _result("y", [B.Boundary(-0.05, -0.0495, "a", "b"), B.Boundary(0.1, 0.1005, "a", "b")], False),
    ]
    sp = E.spread(rs)
    assert sp["a → b"]["members"] == 2
    assert sp["a → b"]["min_ms"] == pytest.approx(-99.75) and sp["a → b"]["max_ms"] == pytest.approx(-49.75)
    assert sp["b → a"]["members"] == 1
    md = E.markdown(rs)
    assert "holds in 1 of 2 members" in md


def test_ensemble_figure_has_a_row_per_member(tmp_path: Path, model: synstand.Model) -> None:
    rows = [E.evaluate(model).row(), E.evaluate(model.replace({"postural.delay_s": 0.11}), "delay").row()]
    json.dumps(rows, allow_nan=False)  # the rows are JSON as written
    p = figures.ensemble_bands(tmp_path / "bands.png", rows, [-100, -50, 0, 50, 100])
    assert p.stat().st_size > 10_000
    assert rows[0]["segments"][0]["from_ms"] == pytest.approx(-200.0)


@pytest.mark.slow
def test_rederived_member_resumes_from_its_checkpoint(tmp_path: Path, model: synstand.Model) -> None:
    start = Path(__file__).resolve().parents[2] / "models" / "extracted_synergies.toml"
    settings = rule.Settings(generations=1, population=4, restarts=1, feasible_restarts=0)
    redo = E.rule_rederiver(start, settings, 2, tmp_path)
    member = E.members(model)[1]
    m1 = redo(model.replace(member.changes), member)
    ckpts = sorted(tmp_path.glob("*.ckpt"))  # one per stage of the rule (H30)
    assert [p.name.split(".")[-2] for p in ckpts] == ["stage1", "stage2"]
    stamps = [p.stat().st_mtime_ns for p in ckpts]
    m2 = redo(model.replace(member.changes), member)  # finished: read back, not searched again
    assert [p.stat().st_mtime_ns for p in ckpts] == stamps
    paths = [p for p, *_ in m1.params() if p.startswith("synergy.")]
    assert [m1.get(p) for p in paths] == [m2.get(p) for p in paths]
    assert any(m1.get(p) != model.get(p) for p in paths)


@pytest.mark.slow
def test_ensemble_command_writes_its_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(E, "members", _two)
    code, out, err = run_cli(["ensemble", "--out", str(tmp_path)], capsys, monkeypatch)
    assert code == 0, err
    assert "holds in" in out
    data = json.loads((tmp_path / "ensemble.json").read_text())
    assert [m["member"] for m in data["members"]] == ["nominal", "mass +5 %"]
    assert (tmp_path / "ensemble_bands.png").is_file() and (tmp_path / "ensemble.md").is_file()


_ALL = E.members


def _two(m: synstand.Model) -> list[E.Member]:
    return _ALL(m)[:2]
