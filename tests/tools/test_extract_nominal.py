"""tools/calibration/nominal.extract_nominal's subject options (docs/calibration.md H39, H42)."""

import pytest

from synstand.data import subject
from synstand.model import Model
from tools.calibration import nominal

pytestmark = pytest.mark.slow  # generates and extracts a small closed-loop subject (≈ 10 s)


def test_closed_loop_subject_with_a_short_window_is_written_with_its_provenance(tmp_path):
    out = tmp_path / "ext.toml"
    ex = nominal.extract_nominal(
        subject.provisional_model(),
        out,
        n_trials=3,
        restarts=1,
        motion="simulated",
        n_synergies=3,
        window_s=(-1.0, 0.55),
    )
    assert ex.analysis.n == 3  # fixed, not chosen
    assert tuple(ex.window_s) == (-1.0, 0.55)
    text = out.read_text()
    assert 'motion = "simulated"' in text and "n_synergies = 3" in text
    assert "window_s = [-1.0, 0.55]" in text
    assert Model.default().with_synergies(out).n_synergies == 3
