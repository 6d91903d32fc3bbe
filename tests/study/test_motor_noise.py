"""`study/motor_noise.py` and `synstand motor-noise`: the rise under the subject's own variability."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from synstand import _core
from synstand.cli import main
from synstand.data.subject import Variability
from synstand.model import Model
from synstand.simulate import simulate
from synstand.study import motor_noise


@pytest.fixture(scope="module")
def model():
    return Model.default()


def test_without_noise_every_draw_is_the_nominal_run(model):
    o = simulate(model, record=False).outcome
    nominal = motor_noise.outcome_class(o.label, o.strategy, o.stays_up, o.fall_direction)
    for r in motor_noise.run(model, 4, variability=Variability(amplitude_sd=0.0, onset_sd_s=0.0)):
        assert r.counts == {nominal: 4}


def test_each_draw_is_the_run_with_its_amplitudes_and_onsets(model):
    """The engine's class of a draw = `simulate` with that draw's α and δ (both modes' sources)."""
    var = Variability()
    alpha, delta = motor_noise.draws(model.n_synergies, 6, 3, var)
    want = []
    for a, d in zip(alpha, delta, strict=True):
        o = simulate(model, onset_shifts_s=list(d), amplitude_scales=list(a), record=False).outcome
        want.append(motor_noise.outcome_class(o.label, o.strategy, o.stays_up, o.fall_direction))
    both = motor_noise.run(model, 6, seed=3, variability=var)[0]
    assert both.mode == "amplitude and onset"
    assert both.counts == {k: want.count(k) for k in set(want)}
    assert both.stand_and_stay_up == sum(k.endswith("stays up") for k in want)


def test_counts_do_not_depend_on_threads_and_follow_the_seed(model):
    a = [r.row() for r in motor_noise.run(model, 12, seed=1, threads=1)]
    b = [r.row() for r in motor_noise.run(model, 12, seed=1, threads=2)]
    assert a == b
    assert [r["n_draws"] for r in a] == [12, 12, 12]
    d1, _ = motor_noise.draws(4, 12, 1, Variability())
    d2, _ = motor_noise.draws(4, 12, 2, Variability())
    assert not np.array_equal(d1, d2)


def test_no_draws_is_a_clear_error(model):
    with pytest.raises(_core.SynstandError, match="n_draws = 0"):
        motor_noise.run(model, 0)


def test_cli_prints_the_modes_and_writes_json(tmp_path):
    out = tmp_path / "noise.json"
    r = CliRunner().invoke(main, ["motor-noise", "--draws", "8", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "stand and stay up" in r.output and "onset only" in r.output
    got = json.loads(out.read_text())
    assert [m["mode"] for m in got["modes"]] == list(motor_noise.MODES)
    assert all(sum(m["counts"].values()) == 8 for m in got["modes"])
    bad = CliRunner().invoke(main, ["motor-noise", "--draws", "0"])
    assert bad.exit_code == 2 and "--draws" in bad.output
