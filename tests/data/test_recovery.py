"""Ground-truth recovery on generated (synthetic) trials: C3D → EMG chain → NMF → choice of N.

Synthetic trials built from known synergies: passing shows the pipeline recovers what was put in,
not the paper's physiology. Small sets (6 trials, 3 restarts) keep the suite fast."""

import numpy as np
import pytest

import synstand
from synstand.data import extract, inverse, nmf, patterns, subject
from synstand.model import MODELS_DIR
from tools.calibration import nominal

pytestmark = pytest.mark.slow  # the module fixtures generate and extract a subject (≥ 10 s)

BORDERLINE_N3 = pytest.mark.xfail(
    strict=True,
    reason=(
        "known gap (issue note): at the synthetic EMG's noise floor the paper's rule misses the "
        "constructed N = 3 set: "
        "with the default per-muscle peak scaling before NMF, R²(3) = 0.935 < 0.95 (the weakly "
        "activated muscles' EMG "
        "noise counts on their own scale), so N = 4; unscaled (muscle_scale='none') ΔR² 3→4 = "
        "0.0100, against the rule's 0.01"
    ),
)


@pytest.mark.parametrize("n_true", [pytest.param(3, marks=BORDERLINE_N3), 4, 5])
def test_recovers_constructed_synergies_from_generated_trials(tmp_path, model, n_true):
    w, pats = subject.constructed_synergies(n_true, inverse.reference_seat_off(model))
    s = subject.generate(
        tmp_path, n_trials=6, seed=n_true, model=model, synergies=(w, pats), torque_consistent=False
    )
    ex = extract.from_trials(s["trials"], model=model, n_range=range(1, 8), restarts=3, seed=0, source="emg")
    a = ex.analysis
    assert ex.synthetic
    assert a.n == n_true, {k: round(float(v.mean()), 4) for k, v in a.r2.items()}
    # IL is deep (no surface EMG): the truth is compared on the recorded muscles
    rec = ex.prepared.measured
    idx, cos = extract.match(w[rec], ex.W12[rec])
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
    ex = extract.from_trials(s["trials"], model=model, n_range=range(1, 3), restarts=1)
    p = ex.prepared
    seat, feet = p.plate_residual_rms_n["seat"], p.plate_residual_rms_n["feet"]
    assert seat.max() < 2.0 and feet.max() < 5.0  # N, RMS (10 Hz kinematics vs 1 kHz truth)
    gt = np.load(tmp_path / "ground_truth.npz")
    for k, name in enumerate(p.names):
        assert p.seat_off_s[k] == pytest.approx(float(gt[f"{name}/seat_off_s"]), abs=0.02)


@pytest.mark.xfail(
    strict=True,
    reason=(
        "known gap (issue note): the open-loop torque-consistent projection of this N = 4 truth "
        "(NMF of the min Σm² "
        "activations) is not of rank 4: R² by N 0.648/0.825/0.915/0.954/0.968 with the default peak scaling "
        "(ΔR² 4→5 = 0.014), 0.632/0.895/0.947/0.965/0.979 unscaled; the rule picks 5 either way"
    ),
)
def test_full_chain_through_eq15_recovers_torque_consistent_synergies(tmp_path, model):
    """Through the eq. (15) step too: true synergies derived from the reference motion itself
    (static optimisation → NMF, N = 4), so that their drive nearly produces the motion's torques;
    the true activations are its projection onto those torques (open loop here). The projection
    changes the activations (drive vs truth R² ≈ 0.92), so the bar is cosine ≥ 0.9, not 0.95."""
    r = model.reference()
    qdd = np.gradient(r["qd"], r["t"], axis=0)
    so = inverse.solve_activations(
        model, r["q"], r["qd"], qdd, np.zeros((len(r["t"]), 12)), measured=np.ones(12, bool)
    )
    assert so.feasible.all()
    w, c = nmf.nmf(so.activation.T, 4, restarts=10, seed=0)
    dt = float(r["t"][1] - r["t"][0])
    pats = [dict(t0_s=float(r["t"][0]), dt_s=dt, values=c[j]) for j in range(4)]
    s = subject.generate(
        tmp_path,
        n_trials=6,
        seed=4,
        model=model,
        synergies=(w, pats),
        torque_consistent=True,
        closed_loop=False,
    )
    ex = extract.from_trials(
        s["trials"], model=model, n_range=range(1, 8), restarts=3, seed=0, closed_loop=False
    )
    assert ex.analysis.n == 4, {k: round(float(v.mean()), 4) for k, v in ex.analysis.r2.items()}
    _, cos = extract.match(w, ex.W12)
    assert cos.min() >= 0.9, cos


def test_shape_report_covers_model_md_ranges(model):
    rep = subject.shape_report(model)
    assert set(rep) == set(subject.SHAPE_RANGES)
    assert all(np.isfinite(v) for v in rep.values())
    # the final posture's CoM is the model's CoM of the last reference sample
    assert rep["final_com_x_m"] == pytest.approx(float(model.com(model.reference()["q"][-1])[0]))


@pytest.fixture(scope="module")
def default_subject_extraction(tmp_path_factory):
    """The done-when of issue 3: `synstand subject generate --trials 17 --seed 0` (ground truth: the
    provisional set, the calibration rule's from the torque-aware refit) + `synstand extract`, on
    the default model, as `make nominal` does (steps 7–9). ≈ 15 s."""
    d = tmp_path_factory.mktemp("default_subject")
    default = synstand.Model.default()
    truth = subject.provisional_model(default)
    s = subject.generate(d, n_trials=17, seed=0, model=truth)
    ex = extract.from_trials(s["trials"], model=default, restarts=10, seed=0)
    return truth, ex


def test_default_subject_extraction_chooses_four_synergies_in_the_paper_roles(default_subject_extraction):
    truth, ex = default_subject_extraction
    a = ex.analysis
    assert a.n == 4, {k: round(float(v.mean()), 4) for k, v in a.r2.items()}
    assert a.choice.step_delta[3] >= nmf.DELTA_R2 and a.choice.mean_r2[4] >= nmf.R2_THRESHOLD
    w_true, _ = subject.model_synergies(truth)
    idx, cos = extract.match(w_true, ex.W12)
    assert idx == [0, 1, 2, 3] and cos.min() >= 0.9, (
        idx,
        cos,
    )  # activation order (peak of C) = the truth's order
    # the paper's role numbering is the activation order here
    w0, _ = nominal.template_synergies(ex.t_seat_off_model_s)
    assert nominal.match_roles(ex.W12, w0).tolist() == [0, 1, 2, 3]
    names = list(synstand._core.MUSCLE_NAMES)
    for j, role in enumerate(("RA", "TA", "VAS", "SOL")):
        w = ex.W12[:, j]
        assert w[names.index(role)] >= 0.5 * w.max(), (j + 1, role, dict(zip(names, w.round(2))))


def test_extracted_set_is_the_extraction_of_the_default_subject(default_subject_extraction):
    """models/extracted_synergies.toml is what `make nominal` extracts from the reference subject
    (the start set of the default model's calibration, step 10)."""
    _, ex = default_subject_extraction
    syn = synstand.Model.default().with_synergies(MODELS_DIR / "extracted_synergies.toml").synergies()
    w = np.stack([np.asarray(s["weights"], float) for s in syn], axis=1)
    assert w.shape == (12, 4)
    np.testing.assert_allclose(w, ex.W12, atol=1e-9)
    for s, tr in zip(syn, ex.patterns_sim()):
        np.testing.assert_allclose(
            s["trapezoid"],
            [tr[k] for k in ("onset_s", "rise_end_s", "plateau_end_s", "offset_s", "amplitude")],
            atol=1e-9,
        )


def test_default_subject_trapezoids_are_fitted_above_the_emg_floor(default_subject_extraction):
    """The drive's trapezoids are fitted as floor + trapezoid and the floor (EMG baseline noise left by
    rectification; the truth has none) stays out of the drive. It is small, but under S4's small
    pattern a trapezoid fitted without it becomes a long ramp that starts ≥ 0.2 s earlier, before S3:
    the order 1 → 4 depends on the floor being fitted (issue-3 note)."""
    _, ex = default_subject_extraction
    a = ex.analysis
    assert a.settings["trapezoid_floor"] == "subtract"
    assert all(0 <= tr["floor"] < 0.1 for tr in a.trapezoids)
    mc = a.mean_pattern()
    no_floor = [patterns.fit_trapezoid(a.t, mc[j]) for j in range(a.n)]
    assert no_floor[3]["onset_s"] < a.trapezoids[3]["onset_s"] - 0.2
    assert no_floor[3]["onset_s"] < a.trapezoids[2]["onset_s"]


def test_default_subject_onsets_in_order_1_to_4(default_subject_extraction):
    _, ex = default_subject_extraction
    on = [tr["onset_s"] for tr in ex.analysis.trapezoids]
    assert on == sorted(on)


def test_default_subject_s3_is_vas_but_es_follows_the_lumbar_need(default_subject_extraction):
    """The paper's S3 = VAS + ES does not emerge from the chain with no hand edit (docs/calibration.md
    H33; issue 12 asks to report it, not to edit it in): S3 holds VAS (≥ half of its largest weight)
    and carries the largest share of VAS's drive (weight × amplitude), but ES's largest share is
    in S2, with LD: eq. (15) makes ES follow the motion's lumbar-extension need, which ends before
    the knee's (docs/calibration.md, History 5)."""
    _, ex = default_subject_extraction
    names = list(synstand._core.MUSCLE_NAMES)
    w = ex.W12[:, 2]
    assert w[names.index("VAS")] >= 0.5 * w.max()
    amp = np.array([tr["amplitude"] for tr in ex.analysis.trapezoids])
    assert int(np.argmax(ex.W12[names.index("VAS")] * amp)) == 2
    assert int(np.argmax(ex.W12[names.index("ES")] * amp)) == 1
    assert int(np.argmax(ex.W12[:, 1])) == names.index("LD")
