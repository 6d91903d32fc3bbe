"""tools/calibration/motor_noise_rule.py (docs/calibration.md H40): the rule's motor-noise members."""

import numpy as np

from synstand.study import calibrate as rule
from tools.calibration import motor_noise_rule


def test_members_are_antithetic_amplitude_draws_after_the_bodies():
    members = motor_noise_rule.noise_members(4)
    assert len(members) == 4
    a = np.array([[v for _, v in m] for m in members])
    assert all(p == f"synergy.{k + 1}.amplitude_scale" for m in members for k, (p, _) in enumerate(m))
    np.testing.assert_allclose(a[0] + a[1], 2.0, atol=1e-15)  # each pair mirrors about 1
    np.testing.assert_allclose(a[2] + a[3], 2.0, atol=1e-15)
    assert 0.01 < np.abs(a - 1).mean() < 0.15  # draws of σ 8 %, not all 1
    s = motor_noise_rule.settings(4)
    assert s.ensemble[: len(rule.Settings().ensemble)] == rule.Settings().ensemble
    assert s.ensemble[len(rule.Settings().ensemble) :] == members
    # the rule reads no onset shift (issue 12): the members scale amplitudes only
    assert not any("onset" in p for m in s.ensemble for p, _ in m)


def test_start_set_is_searched_from_and_named_in_the_provenance(tmp_path, monkeypatch):
    """`--start SET` (H40b): the search starts from SET's synergies and the written file names it.
    The search itself is replaced by its start (x = 0, the rule's own first candidate)."""
    from synstand.model import MODELS_DIR, Model

    start_file = MODELS_DIR / "provisional_synergies.toml"
    seen = {}

    def fake_calibrate(model, s, threads, checkpoint):
        seen["weights"] = np.array([syn["weights"] for syn in model.synergies()])
        seen["members"] = s.ensemble
        genome = rule.Genome(model)
        return rule.Result(values=genome.values(np.zeros(genome.dim)), cost=1.0, generation=0, genes=[])

    monkeypatch.setattr(rule, "calibrate", fake_calibrate)
    monkeypatch.setattr(motor_noise_rule.motor_noise, "run", lambda model, threads: [])
    motor_noise_rule.main(["--start", str(start_file), "--out", str(tmp_path), "--models", str(MODELS_DIR)])
    truth = Model.default().with_synergies(start_file)
    np.testing.assert_array_equal(seen["weights"], [syn["weights"] for syn in truth.synergies()])
    assert not np.array_equal(seen["weights"], [syn["weights"] for syn in Model.default().synergies()])
    assert seen["members"][-4:] == motor_noise_rule.noise_members(4)
    text = (tmp_path / "nominal_h40.toml").read_text()
    assert f'start_set = "{start_file}"' in text
