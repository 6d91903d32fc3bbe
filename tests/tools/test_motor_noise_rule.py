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
