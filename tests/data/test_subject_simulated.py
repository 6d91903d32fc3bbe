"""The reference subject with closed-loop trials (`subject.generate(motion="simulated")`,
docs/calibration.md H39): each trial is the truth model's own run."""

from __future__ import annotations

import numpy as np
import pytest

from synstand.data import subject
from synstand.simulate import simulate


@pytest.fixture(scope="module")
def truth():
    return subject.provisional_model()


def test_simulated_trials_are_the_models_own_runs(tmp_path, truth):
    """Each trial's kinematics and drive are the closed-loop run with that trial's (α, δ), and the
    run stands and stays up; the ground truth records the draws."""
    s = subject.generate(tmp_path, n_trials=2, seed=3, model=truth, motion="simulated")
    gt = np.load(tmp_path / "ground_truth.npz")
    assert str(gt["motion"]) == "simulated"
    w, _ = subject.model_synergies(truth)
    for k in range(2):
        name = f"trial_{k + 1:02d}"
        alpha, delta = gt[f"{name}/alpha"], gt[f"{name}/delta_s"]
        assert np.all(alpha != 1.0) and np.all(delta != 0.0)  # the draws are applied, not the nominal run
        r = simulate(truth, onset_shifts_s=list(delta), amplitude_scales=list(alpha))
        assert r.outcome.label == "stood_up" and r.outcome.stays_up
        tau = gt[f"{name}/t_s"]
        n = len(tau)
        assert n % 5 == 0 and n < len(r.trajectory.t)  # whole marker frames, cut after the rise
        np.testing.assert_array_equal(
            gt[f"{name}/c"], r.trajectory.synergy_activation[:n].T.astype(np.float32)
        )
        m_syn = np.clip(w @ r.trajectory.synergy_activation[:n].T, 0.0, 1.0)
        np.testing.assert_array_equal(gt[f"{name}/m_syn"], m_syn.astype(np.float32))
        assert s["attempts"][k] == int(gt[f"{name}/attempts"]) >= 1
        # seat-off of the trial = the run's (the chair force vanishes), quiet standing at the end
        i_so = np.flatnonzero(r.trajectory.force_chair[:n, 1] <= 0)
        assert float(gt[f"{name}/seat_off_s"]) == pytest.approx(
            float(r.trajectory.t[i_so[i_so > 0][0]]), abs=0.002
        )
        assert np.abs(r.trajectory.qd[n - 1]).max() < 0.05


def test_simulated_trials_are_reproducible_and_seeded(tmp_path, truth):
    a = subject.generate(tmp_path / "a", n_trials=1, seed=5, model=truth, motion="simulated")
    b = subject.generate(tmp_path / "b", n_trials=1, seed=5, model=truth, motion="simulated")
    c = subject.generate(tmp_path / "c", n_trials=1, seed=6, model=truth, motion="simulated")
    assert a["trials"][0].read_bytes() == b["trials"][0].read_bytes()
    assert a["trials"][0].read_bytes() != c["trials"][0].read_bytes()


def test_a_model_that_cannot_stand_is_no_subject(tmp_path, truth):
    weak = truth.replace({"synergy.3.amplitude_scale": 0.2})
    with pytest.raises(ValueError, match="did not stand and stay up"):
        subject.generate(tmp_path, n_trials=1, seed=0, model=weak, motion="simulated")


def test_simulated_motion_refuses_a_separate_truth_and_unknown_motions(tmp_path, truth):
    w, pats = subject.model_synergies(truth)
    with pytest.raises(ValueError, match="synergies: with motion = 'simulated'"):
        subject.generate(tmp_path, n_trials=1, model=truth, synergies=(w, pats), motion="simulated")
    with pytest.raises(ValueError, match="motion = 'replayed'"):
        subject.generate(tmp_path, n_trials=1, model=truth, motion="replayed")


def test_closed_loop_emg_follows_the_runs_own_activations(tmp_path, truth):
    """Without the torque projection the true activations are the run's muscle activations (the
    drive faded into the stance tone after success), not the drive."""
    subject.generate(tmp_path, n_trials=1, seed=2, model=truth, motion="simulated", torque_consistent=False)
    gt = np.load(tmp_path / "ground_truth.npz")
    r = simulate(
        truth, onset_shifts_s=list(gt["trial_01/delta_s"]), amplitude_scales=list(gt["trial_01/alpha"])
    )
    n = len(gt["trial_01/t_s"])
    np.testing.assert_array_equal(gt["trial_01/m_true"], r.trajectory.activation[:n].T.astype(np.float32))
    # after success the hand-over moves the muscles off the drive
    assert np.abs(gt["trial_01/m_true"] - gt["trial_01/m_syn"]).max() > 0.01
