"""Ground-truth recovery on generated (synthetic) trials: C3D → EMG chain → NMF → choice of N.

Synthetic trials built from known synergies: passing shows the pipeline recovers what was put in,
not the paper's physiology. Small sets (6 trials, 3 restarts) keep the suite fast."""

import numpy as np
import pytest

import synstand
from synstand import inverse, subject, synergy


@pytest.fixture(scope="module")
def model():
    return synstand.Model.default()


BORDERLINE_N3 = pytest.mark.xfail(strict=True, reason=(
    "known gap (issue note): at the synthetic EMG's noise floor the paper's rule is borderline for "
    "the constructed N = 3 set: ΔR² 3→4 = 0.0100 on the calibrated default (0.0098 before it), "
    "against the rule's 0.01, so N = 4 is chosen"))


@pytest.mark.parametrize("n_true", [pytest.param(3, marks=BORDERLINE_N3), 4, 5])
def test_recovers_constructed_synergies_from_generated_trials(tmp_path, model, n_true):
    w, pats = subject.constructed_synergies(n_true, inverse.reference_seat_off(model))
    s = subject.generate(tmp_path, n_trials=6, seed=n_true, model=model, synergies=(w, pats), torque_consistent=False)
    ex = synergy.from_trials(s["trials"], model=model, n_range=range(1, 8), restarts=3, seed=0, source="emg")
    a = ex.analysis
    assert ex.synthetic
    assert a.n == n_true, {k: round(float(v.mean()), 4) for k, v in a.r2.items()}
    # IL is deep (no surface EMG): the truth is compared on the recorded muscles
    rec = ex.prepared.measured
    idx, cos = synergy.match(w[rec], ex.W12[rec])
    assert cos.min() >= 0.95, cos
    # activation order preserved: the true synergies were built in order 1 → n
    assert idx == sorted(idx)


def test_generated_trials_are_reproducible(tmp_path, model):
    a = subject.generate(tmp_path / "a", n_trials=2, seed=7, model=model)
    b = subject.generate(tmp_path / "b", n_trials=2, seed=7, model=model)
    for pa, pb in zip(a["trials"], b["trials"]):
        assert pa.read_bytes() == pb.read_bytes()
    c = subject.generate(tmp_path / "c", n_trials=1, seed=8, model=model)
    assert c["trials"][0].read_bytes() != a["trials"][0].read_bytes()


def test_generated_trials_carry_the_model_motion_and_forces(tmp_path, model):
    """Noise-free trials: the pipeline's kinematics and inverse dynamics reproduce the plates."""
    v = subject.Variability(marker_noise_m=0.0, plate_noise_n=0.0)
    s = subject.generate(tmp_path, n_trials=2, seed=1, model=model, variability=v)
    ex = synergy.from_trials(s["trials"], model=model, n_range=range(1, 3), restarts=1)
    p = ex.prepared
    seat, feet = p.plate_residual_rms_n["seat"], p.plate_residual_rms_n["feet"]
    assert seat.max() < 2.0 and feet.max() < 5.0  # N, RMS (10 Hz kinematics vs 1 kHz truth)
    gt = np.load(tmp_path / "ground_truth.npz")
    for k, name in enumerate(p.names):
        assert p.seat_off_s[k] == pytest.approx(float(gt[f"{name}/seat_off_s"]), abs=0.02)


@pytest.mark.xfail(strict=True, reason=(
    "known gap (issue note): with the own-posture impedance in the loop, the torque-consistent "
    "projection of the N = 4 truth is not of rank 4 (R² by N 0.632/0.895/0.947/0.965/…; the rule "
    "picks 5)"))
def test_full_chain_through_eq15_recovers_torque_consistent_synergies(tmp_path, model):
    """Through the eq. (15) step too: true synergies derived from the reference motion itself
    (static optimisation → NMF, N = 4), so that their drive nearly produces the motion's torques;
    the true activations are its projection onto those torques (open loop here). The projection
    changes the activations (drive vs truth R² ≈ 0.92), so the bar is cosine ≥ 0.9, not 0.95."""
    r = model.reference()
    qdd = np.gradient(r["qd"], r["t"], axis=0)
    so = inverse.solve_activations(model, r["q"], r["qd"], qdd, np.zeros((len(r["t"]), 12)), measured=np.ones(12, bool))
    assert so.feasible.all()
    w, c = synergy.nmf(so.activation.T, 4, restarts=10, seed=0)
    dt = float(r["t"][1] - r["t"][0])
    pats = [dict(t0_s=float(r["t"][0]), dt_s=dt, values=c[j]) for j in range(4)]
    s = subject.generate(tmp_path, n_trials=6, seed=4, model=model, synergies=(w, pats), torque_consistent=True, closed_loop=False)
    ex = synergy.from_trials(s["trials"], model=model, n_range=range(1, 8), restarts=3, seed=0, closed_loop=False)
    assert ex.analysis.n == 4, {k: round(float(v.mean()), 4) for k, v in ex.analysis.r2.items()}
    _, cos = synergy.match(w, ex.W12)
    assert cos.min() >= 0.9, cos


def test_shape_report_covers_model_md_ranges(model):
    rep = subject.shape_report(model)
    assert set(rep) == set(subject.SHAPE_RANGES)
    assert all(np.isfinite(v) for v in rep.values())
    # the final posture's CoM is the model's CoM of the last reference sample
    assert rep["final_com_x_m"] == pytest.approx(float(model.com(model.reference()["q"][-1])[0]))
