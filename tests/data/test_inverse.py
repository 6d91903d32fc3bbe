"""Inverse dynamics against the forward model; eq. (15) constraints; the closed-loop torque."""

import numpy as np
import pytest

import synstand
from synstand.data import inverse


@pytest.fixture(scope="module")
def run(model):
    return synstand.simulate(model, duration_s=2.0).trajectory


def test_inverse_dynamics_recovers_the_forward_simulation_torques(model, run):
    idd = inverse.inverse_dynamics(model, run.q, run.qd, run.qdd)
    applied = run.torque_muscle + run.torque_postural + run.torque_impedance + run.torque_intrinsic
    applied[:, 0] += run.torque_foot  # what the foot could not pass on (foot.cop_limit)
    assert np.max(np.abs(idd.torque - applied)) <= 1e-6
    assert np.max(np.abs(idd.force_chair - run.force_chair)) <= 1e-6
    assert np.max(np.abs(idd.force_floor - run.force_floor)) <= 1e-6


def test_closed_loop_torque_matches_the_simulated_impedance():
    # the own-posture form: its torque depends on the body's own path only, so the closed-loop
    # torque along a simulated path must equal the simulated impedance torque
    model = synstand.Model.variant("own_posture")  # the default before issue 7
    assert dict(model.choices())["impedance.form"] == "own_posture"
    run = synstand.simulate(model, duration_s=2.0).trajectory
    tau = inverse.closed_loop_torque(model, run.t, run.q, run.qd)
    peak = np.abs(run.torque_impedance).max()
    # the RK4 θ_slow state and the exact piecewise-linear integration differ by O(h²)
    assert np.max(np.abs(tau - run.torque_impedance)) <= 1e-4 * max(peak, 1.0) + 1e-2


def test_activation_optimisation_meets_the_torques_on_feasible_frames(model, run):
    rng = np.random.default_rng(1)
    q, qd, qdd = run.q[::5], run.qd[::5], run.qdd[::5]
    target = rng.uniform(0, 1, (len(q), 12))
    extra = run.torque_postural[::5] + run.torque_impedance[::5] + run.torque_intrinsic[::5]
    extra[:, 0] += run.torque_foot[::5]
    sol = inverse.solve_activations(model, q, qd, qdd, target, extra_torque=extra)
    assert sol.activation.min() >= 0.0 and sol.activation.max() <= 1.0
    assert sol.feasible.mean() > 0.9  # the forward run's own muscles met these torques
    assert sol.max_residual_feasible_nm <= 1e-6
    # the residual is B m + τ_PE − (τ_needed − τ_extra), checked independently
    b, tpe = model.muscle_torque_map(q, qd)
    miss = np.einsum("tkj,tj->tk", b, sol.activation) + tpe - (sol.torque - extra)
    assert np.allclose(miss, sol.residual, atol=1e-9)


def test_infeasible_frames_are_flagged_with_the_least_violation(model, run):
    q, qd, qdd = run.q[:50:5], run.qd[:50:5], run.qdd[:50:5]
    big = np.tile([0.0, 5000.0, 0.0, 0.0], (len(q), 1))  # 5 kN·m at the knee: out of reach
    sol = inverse.solve_activations(model, q, qd, qdd, np.zeros((len(q), 12)), extra_torque=-big)
    assert not sol.feasible.any()
    assert np.all(np.abs(sol.residual[:, 1]) > 1000.0)
    assert sol.activation.min() >= 0.0 and sol.activation.max() <= 1.0


def test_tracks_the_emg_when_it_already_meets_the_torques(model, run):
    # activations the forward run used are feasible for its muscle torque: eq. (15) returns them
    q, qd, qdd = run.q[200:1200:20], run.qd[200:1200:20], run.qdd[200:1200:20]
    m_true = run.activation[200:1200:20]
    extra = (
        run.torque_postural[200:1200:20]
        + run.torque_impedance[200:1200:20]
        + run.torque_intrinsic[200:1200:20]
    )
    extra[:, 0] += run.torque_foot[200:1200:20]  # what the foot could not pass on
    sol = inverse.solve_activations(model, q, qd, qdd, m_true, measured=np.ones(12, bool), extra_torque=extra)
    assert np.all(sol.feasible)
    assert np.max(np.abs(sol.activation - m_true)) < 1e-6


@pytest.mark.parametrize("d3_s", [0.0, 0.05])
def test_postural_replay_matches_the_simulated_delayed_pid(d3_s):
    """The delayed PID replayed along a run's own kinematics (docs/calibration.md H41) is the
    torque the simulation applied, up to the replay's sampling (RK4 stages vs 1 ms samples),
    until the stance stage engages; the stance stage's own command is not replayed."""
    from synstand.data import subject

    m = subject.provisional_model()
    r = synstand.simulate(m, onset_shifts_s={3: d3_s})
    tr = r.trajectory
    est = inverse.postural_torque_along(m, tr.t, tr.q, tr.qd)
    pre = tr.t < r.outcome.metrics["success_time_s"]
    rms = np.sqrt((tr.torque_postural[pre] ** 2).mean(axis=0))
    assert rms.min() > 5.0  # a real load on every joint, not a vacuous match
    assert np.abs(est[pre] - tr.torque_postural[pre]).max() < 0.5  # N·m
    assert np.abs(est).max() <= 50.0  # the paper's clip
    # after engagement (no delay, a 0.2 s ramp) the PID fades out
    assert np.abs(est[-1]).max() < 1e-6


def test_postural_replay_refuses_an_integral_term_and_is_off_with_the_pid():
    m = synstand.Model.default()
    t = np.arange(0.0, 1.0, 0.001)
    q = np.tile(m.reference()["q"][0], (len(t), 1))
    with pytest.raises(ValueError, match="postural.ki_nm_per_rad_s"):
        inverse.postural_torque_along(m.replace({"postural.ki_nm_per_rad_s.knee": 10.0}), t, q, 0 * q)
    off = inverse.postural_torque_along(m.replace({"postural.enabled": 0}), t, q + 0.1, 0 * q)
    assert not off.any()
