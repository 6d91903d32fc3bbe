"""The Python API against the Rust core (issue 2, item 8): rigid-body functions, model
changes and their errors, `simulate` shapes and per-synergy shifts/scales, inverse dynamics,
kinematics. Invariants only: the default model's synergies and reference are recalibrated
over time, so no simulated outcome is hard-coded here."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import synstand
from synstand import SynstandError

ROOT = Path(__file__).resolve().parents[1]
JOINTS = ("ankle", "knee", "hip", "trunk")
SEATED = np.array([0.0, 1.607, 1.607, 0.0])


@pytest.fixture(scope="module")
def default_run(model):
    return synstand.simulate(model, duration_s=3.0)


def passive(model: synstand.Model) -> synstand.Model:
    """No muscle force, control, impedance, resistance or chair: the rigid chain only."""
    return model.passive_chain()


def rng_states(n: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-3.0, 3.0, 4), rng.uniform(-5.0, 5.0, 4), rng.uniform(-30.0, 30.0, 4)


# Rigid-body functions -------------------------------------------------------------------------


def test_mass_matrix_symmetric_positive_definite(model):
    for q, _, _ in rng_states(50):
        m = model.mass_matrix(q)
        assert m.shape == (4, 4) and m.dtype == np.float64
        np.testing.assert_allclose(m, m.T, atol=1e-14)
        assert np.linalg.eigvalsh(m).min() > 0.0


def test_mass_matrix_and_bias_consistent_with_rigid_inverse_dynamics(model):
    for q, qd, qdd in rng_states(50, seed=2):
        tau = model.rigid_inverse_dynamics(q, qd, qdd)
        expect = model.mass_matrix(q) @ qdd + model.bias_forces(q, qd)
        np.testing.assert_allclose(tau, expect, rtol=1e-12, atol=1e-9)
        # The mass matrix is the Hessian of the kinetic energy in θ̇: T = ½ θ̇ᵀ M θ̇.
        ke, _ = model.energy(q, qd)
        assert math.isclose(ke, 0.5 * qd @ model.mass_matrix(q) @ qd, rel_tol=1e-12)
        # Linear in θ̈ with slope M.
        d = model.rigid_inverse_dynamics(q, qd, qdd + np.eye(4)[1]) - tau
        np.testing.assert_allclose(d, model.mass_matrix(q)[:, 1], rtol=1e-9, atol=1e-9)


def test_rigid_forward_inverse_round_trip(model):
    rng = np.random.default_rng(3)
    for q, qd, qdd in rng_states(50, seed=3):
        tau = rng.uniform(-200, 200, 4)
        acc = model.rigid_forward_dynamics(q, qd, tau)
        np.testing.assert_allclose(model.rigid_inverse_dynamics(q, qd, acc), tau, rtol=1e-10, atol=1e-8)
        np.testing.assert_allclose(
            model.rigid_forward_dynamics(q, qd, model.rigid_inverse_dynamics(q, qd, qdd)),
            qdd,
            rtol=1e-8,
            atol=1e-8,
        )


def test_gravity_torques_from_the_com(model):
    # At rest the bias is gravity; leaning the whole body at the ankle needs −m g x_CoM there.
    q = np.array([0.1, 0.0, 0.0, 0.0])
    mass = sum(s.mass_kg for s in model.segments)
    bias = model.bias_forces(q, np.zeros(4))
    assert math.isclose(bias[0], -mass * model.gravity_mps2 * model.com(q)[0], rel_tol=1e-12)
    np.testing.assert_allclose(model.bias_forces(np.zeros(4), np.zeros(4)), 0.0, atol=1e-12)


def test_rigid_inputs_are_checked(model):
    with pytest.raises(SynstandError, match="q: expected 4 values"):
        model.mass_matrix(np.zeros(3))
    with pytest.raises(SynstandError, match="not finite"):
        model.bias_forces(np.array([0, math.nan, 0, 0.0]), np.zeros(4))


# Model: segments, params, replace ---------------------------------------------------------------


def test_segments_and_body(model):
    segs = model.segments
    assert [s.name for s in segs] == ["shank", "thigh", "pelvis", "hat"]
    for s in segs:
        for f in ("length_m", "mass_kg", "com_from_distal_m", "inertia_kgm2"):
            assert getattr(s, f) == model.get(f"segments.{s.name}.{f}")
    assert model.ankle_height_m == model.get("body.ankle_height_m")
    assert model.gravity_mps2 == model.get("body.gravity_mps2")


def test_params_unique_and_get(model):
    params = model.params()
    paths = [p[0] for p in params]
    assert len(paths) == len(set(paths))
    for key in ("chair.height_m", "postural.delay_s", "synergy.3.onset_shift_s", "synergy.3.amplitude_scale"):
        assert key in paths
    for path, value, unit, lo, hi in params:
        assert lo <= value <= hi, path
        assert model.get(path) == value
        assert isinstance(unit, str) and unit


def test_replace_changes_a_copy(model):
    before = model.params()
    enabled = model.get("postural.enabled")
    h = 0.5 if model.get("chair.height_m") != 0.5 else 0.52
    form = "reference" if dict(model.choices())["impedance.form"] != "reference" else "none"
    m2 = model.replace({"chair.height_m": h, "postural.enabled": False, "impedance.form": form})
    assert m2.get("chair.height_m") == h
    assert m2.get("postural.enabled") == 0.0
    assert dict(m2.choices())["impedance.form"] == form
    # Only those changed, and the original is untouched.
    changed = {p[0] for p, q in zip(before, m2.params()) if p[1] != q[1]}
    assert changed == {"chair.height_m"}
    assert model.params() == before
    assert dict(model.choices())["impedance.form"] != form
    assert model.get("postural.enabled") == enabled


def test_replace_errors_name_key_value_and_range(model):
    with pytest.raises(SynstandError) as e:
        model.replace({"chair.height_m": 5.0})
    msg = str(e.value)
    assert "chair.height_m" in msg and "5" in msg and "[0.1, 1.5]" in msg
    assert isinstance(e.value, ValueError)
    with pytest.raises(SynstandError, match=r"postural\.delay_s = 0\.0005.*0 or at least simulation\.dt_s"):
        model.replace({"postural.delay_s": 0.0005})
    with pytest.raises(SynstandError, match="not a finite number"):
        model.replace({"chair.stiffness_npm": float("nan")})
    with pytest.raises(SynstandError, match=r"unknown parameter 'chair\.heigth_m'.*chair\.height_m"):
        model.replace({"chair.heigth_m": 0.5})
    with pytest.raises(SynstandError, match=r"impedance\.form.*'springy'.*'own_posture'"):
        model.replace({"impedance.form": "springy"})
    with pytest.raises(SynstandError, match=r"chair\.enabled.*0 \(false\) or 1 \(true\)"):
        model.replace({"chair.enabled": 2})
    with pytest.raises(SynstandError, match=r"segments\.shank\.com_from_distal_m"):
        model.replace({"segments.shank.com_from_distal_m": 0.6})
    n = model.n_synergies
    with pytest.raises(SynstandError, match=rf"1..={n}"):
        model.replace({f"synergy.{n + 1}.onset_shift_s": 0.0})


def test_from_toml_is_the_default(model):
    m = synstand.Model.from_toml(ROOT / "models" / "default.toml")
    assert m.params() == model.params()
    assert m.choices() == model.choices()
    with pytest.raises(SynstandError, match="cannot read"):
        synstand.Model.from_toml(ROOT / "models" / "missing.toml")


def test_from_toml_rejects_a_bad_file(tmp_path, model):
    text = (ROOT / "models" / "default.toml").read_text()
    for name in ("nominal_synergies.toml", "reference_motion.csv"):
        (tmp_path / name).write_bytes((ROOT / "models" / name).read_bytes())
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("height_m = 0.555", "height_m = 9.0", 1))
    assert bad.read_text() != text
    with pytest.raises(SynstandError, match=r"chair\.height_m = 9 is out of range: allowed \[0\.1, 1\.5\]"):
        synstand.Model.from_toml(bad)
    (tmp_path / "reference_motion.csv").write_text(
        (ROOT / "models" / "reference_motion.csv").read_text() + "\n"
    )
    good = tmp_path / "good.toml"
    good.write_text(text)
    with pytest.raises(SynstandError, match="reference_motion.csv: content hash mismatch"):
        synstand.Model.from_toml(good)


# simulate --------------------------------------------------------------------------------------


def test_simulate_shapes_and_types(model, default_run):
    r = default_run
    tr = r.trajectory
    n = model.n_synergies
    t_len = len(tr.t)
    if r.outcome.label != "diverged":
        assert t_len == 3001
    widths = {
        "q": 4,
        "qd": 4,
        "qdd": 4,
        "reference_q": 4,
        "reference_qd": 4,
        "synergy_activation": n,
        "activation": 12,
        "torque_muscle": 4,
        "torque_postural": 4,
        "torque_impedance": 4,
        "torque_intrinsic": 4,
        "torque_tone": 4,
        "torque_resistance": 4,
        "force_chair": 2,
        "force_floor": 2,
        "com": 2,
    }
    assert tr.cop_x.shape == (t_len,) and tr.torque_foot.shape == (t_len,)
    for name, w in widths.items():
        a = getattr(tr, name)
        assert a.shape == (t_len, w), name
        assert a.dtype == np.float64
        assert np.isfinite(a).all(), name
    np.testing.assert_allclose(np.diff(tr.t), model.get("simulation.dt_s"), rtol=1e-9)
    assert tr.t[0] == 0.0
    assert ((tr.activation >= 0) & (tr.activation <= 1)).all()
    o = r.outcome
    assert o.label in {"stood_up", "fell_forward", "fell_backward", "unable_to_lift", "diverged"}
    assert o.strategy in {"momentum", "stabilisation", "none"}
    assert (o.strategy != "none") == (o.label == "stood_up")
    assert set(o.metrics) == set(synstand.METRIC_NAMES)
    assert o.stays_up == (o.label == "stood_up" and o.fall_direction == "")
    # The first row is the model's initial state, on the chair.
    np.testing.assert_allclose(tr.q[0], [model.get(f"initial.q_rad.{j}") for j in JOINTS])
    assert tr.force_chair[0, 1] > 0
    np.testing.assert_allclose(tr.com, model.com(tr.q), atol=1e-12)


def test_simulate_full_length_of_a_passive_run(model):
    r = synstand.simulate(passive(model), duration_s=3.0)
    assert len(r.trajectory.t) == 3001
    assert r.trajectory.t[-1] == pytest.approx(3.0)
    np.testing.assert_array_equal(r.trajectory.torque_muscle, 0.0)
    np.testing.assert_array_equal(r.trajectory.force_chair, 0.0)
    short = synstand.simulate(passive(model), duration_s=0.5)
    assert len(short.trajectory.t) == 501
    np.testing.assert_array_equal(short.trajectory.q, r.trajectory.q[:501])


def test_record_false_gives_the_same_outcome(model, default_run):
    r = synstand.simulate(model, duration_s=3.0, record=False)
    assert r.trajectory is None
    assert r.outcome.label == default_run.outcome.label
    assert r.outcome.strategy == default_run.outcome.strategy
    for k, v in r.outcome.metrics.items():
        w = default_run.outcome.metrics[k]
        assert (math.isnan(v) and math.isnan(w)) or v == w, k


def test_shifts_as_sequence_mapping_and_replace_agree(model):
    n = model.n_synergies
    k = min(3, n)
    seq = [0.0] * n
    seq[k - 1] = 0.05
    a = synstand.simulate(model, onset_shifts_s=seq, duration_s=2.0)
    b = synstand.simulate(model, onset_shifts_s={k: 0.05}, duration_s=2.0)
    c = synstand.simulate(model.replace({f"synergy.{k}.onset_shift_s": 0.05}), duration_s=2.0)
    for x in (b, c):
        np.testing.assert_array_equal(a.trajectory.q, x.trajectory.q)
        np.testing.assert_array_equal(a.trajectory.synergy_activation, x.trajectory.synergy_activation)
    # The shifted synergy's signal is the unshifted one 50 ms later; the others are unchanged.
    base = synstand.simulate(model, duration_s=2.0)
    s0, s1 = base.trajectory.synergy_activation, a.trajectory.synergy_activation
    np.testing.assert_allclose(s1[50:, k - 1], s0[:-50, k - 1], atol=1e-9)
    others = [j for j in range(n) if j != k - 1]
    np.testing.assert_array_equal(s1[:, others], s0[:, others])


def test_amplitude_scales(model):
    # Full-length runs: a weaker synergy may end a run early at a body contact.
    model = model.replace({"outcome.stop_at_body_contact": False})
    n = model.n_synergies
    base = synstand.simulate(model, duration_s=1.5)
    half = synstand.simulate(model, amplitude_scales={1: 0.5}, duration_s=1.5)
    np.testing.assert_allclose(
        half.trajectory.synergy_activation[:, 0], 0.5 * base.trajectory.synergy_activation[:, 0], atol=1e-12
    )
    assert base.trajectory.synergy_activation[:, 0].max() > 0, (
        "synergy 1 must be active in 1.5 s for this check"
    )
    seq = synstand.simulate(model, amplitude_scales=[0.5] + [1.0] * (n - 1), duration_s=1.5)
    np.testing.assert_array_equal(seq.trajectory.q, half.trajectory.q)
    # All synergies off: no muscle activation at all.
    off = synstand.simulate(model, amplitude_scales=[0.0] * n, duration_s=0.5)
    np.testing.assert_array_equal(off.trajectory.activation, 0.0)


def test_wrong_shift_lengths_and_numbers_are_rejected(model):
    n = model.n_synergies
    with pytest.raises(
        SynstandError, match=rf"onset_shifts_s: {n + 1} values given, the model has {n} synergies"
    ):
        synstand.simulate(model, onset_shifts_s=[0.0] * (n + 1))
    with pytest.raises(SynstandError, match="amplitude_scales"):
        synstand.simulate(model, amplitude_scales=[1.0] * (n - 1))
    for bad in (0, n + 1, -1):
        with pytest.raises(SynstandError, match=rf"synergy {bad} does not exist"):
            synstand.simulate(model, onset_shifts_s={bad: 0.01})
    with pytest.raises(SynstandError, match=r"synergy\.1\.onset_shift_s = 9 is out of range"):
        synstand.simulate(model, onset_shifts_s={1: 9.0})
    with pytest.raises(SynstandError, match=r"synergy\.2\.amplitude_scale = -1 is out of range"):
        synstand.simulate(model, amplitude_scales={2: -1.0})
    with pytest.raises(SynstandError, match="duration_s"):
        synstand.simulate(model, duration_s=0.0)
    with pytest.raises(SynstandError, match="duration_s"):
        synstand.simulate(model, duration_s=float("nan"))


# Inverse dynamics and kinematics ----------------------------------------------------------------


def test_inverse_dynamics_of_a_simulation_gives_the_applied_torques(model, default_run):
    tr = default_run.trajectory
    inv = model.inverse_dynamics(tr.q, tr.qd, tr.qdd)
    applied = tr.torque_muscle + tr.torque_postural + tr.torque_impedance + tr.torque_intrinsic
    applied[:, 0] += tr.torque_foot  # what the foot could not pass on (foot.cop_limit)
    scale = 1.0 + np.abs(applied).max() + np.abs(tr.force_chair).max()
    assert np.abs(inv.torque - applied).max() <= 1e-9 * scale
    np.testing.assert_allclose(inv.force_chair, tr.force_chair, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(inv.force_floor, tr.force_floor, rtol=1e-9, atol=1e-7)


@pytest.mark.parametrize("cop_limit", [False, True])
def test_the_cop_is_the_feet_moment_balance(model, cop_limit):
    """x_p F_y = −τ_A − h_A F_x + x_f m_f g (foot.rs) from the recorded torques and floor force;
    with foot.cop_limit it never leaves the foot where the floor pushes, and the limit acts."""
    m = model.replace({"foot.cop_limit": cop_limit})
    tr = synstand.simulate(m, duration_s=3.0).trajectory
    joint = tr.torque_muscle + tr.torque_postural + tr.torque_impedance + tr.torque_intrinsic
    tau_a = (joint + tr.torque_resistance)[:, 0] + tr.torque_foot
    f = tr.force_floor
    feet_weight_moment = m.get("body.feet_com_x_m") * m.get("body.feet_mass_kg") * 9.81
    moment = -tau_a - m.ankle_height_m * f[:, 0] + feet_weight_moment
    push = f[:, 1] > 0
    np.testing.assert_allclose(tr.cop_x[push] * f[push, 1], moment[push], rtol=1e-9, atol=1e-6)
    assert np.isnan(tr.cop_x[~push]).all()
    heel, toe = m.get("foot.heel_x_m"), m.get("foot.toe_x_m")
    on_foot = (tr.cop_x[push] >= heel - 1e-9) & (tr.cop_x[push] <= toe + 1e-9)
    if cop_limit:
        assert on_foot.all() and (tr.torque_foot != 0).any()
    else:
        assert (tr.torque_foot == 0).all()


def test_inverse_dynamics_batch_vs_single(model):
    rng = np.random.default_rng(5)
    q = np.column_stack(
        [
            rng.uniform(-0.3, 0.4, 40),
            rng.uniform(0.5, 2.0, 40),
            rng.uniform(0.5, 2.0, 40),
            rng.uniform(-0.3, 0.5, 40),
        ]
    )
    qd, qdd = rng.uniform(-1, 1, (40, 4)), rng.uniform(-5, 5, (40, 4))
    batch = model.inverse_dynamics(q, qd, qdd)
    assert (
        batch.torque.shape == (40, 4)
        and batch.force_chair.shape == (40, 2)
        and batch.force_floor.shape == (40, 2)
    )
    for i in range(40):
        one = model.inverse_dynamics(q[i], qd[i], qdd[i])
        assert one.torque.shape == (4,) and one.force_chair.shape == (2,)
        np.testing.assert_array_equal(one.torque, batch.torque[i])
        np.testing.assert_array_equal(one.force_chair, batch.force_chair[i])
        np.testing.assert_array_equal(one.force_floor, batch.force_floor[i])
    # Without chair contact and passive terms the full inverse is the rigid one.
    p = passive(model)
    for i in range(5):
        np.testing.assert_allclose(
            p.inverse_dynamics(q[i], qd[i], qdd[i]).torque,
            p.rigid_inverse_dynamics(q[i], qd[i], qdd[i]),
            rtol=1e-12,
            atol=1e-9,
        )
    with pytest.raises(SynstandError, match="frames"):
        model.inverse_dynamics(q, qd[:10], qdd)
    with pytest.raises(SynstandError, match=r"expected shape \(4,\) or \(T, 4\)"):
        model.inverse_dynamics(q[:, :3], qd[:, :3], qdd[:, :3])


def test_seated_inverse_dynamics_is_in_equilibrium(model):
    inv = model.inverse_dynamics(SEATED, np.zeros(4), np.zeros(4))
    # docs/model.md: ≈ 604 N on the seat; the joints need almost no torque.
    assert inv.force_chair[1] == pytest.approx(604.0, abs=5.0)
    assert np.abs(inv.torque).max() < 3.0
    w = (sum(s.mass_kg for s in model.segments) + model.get("body.feet_mass_kg")) * model.gravity_mps2
    assert inv.force_floor[1] + inv.force_chair[1] == pytest.approx(w, rel=1e-12)


def test_com_and_joint_positions(model):
    c = model.com(SEATED)
    assert c.shape == (2,)
    assert c[0] == pytest.approx(-0.339, abs=1e-3) and c[1] == pytest.approx(0.685, abs=1e-3)
    qs = np.stack([SEATED, np.zeros(4), np.array([0.1, 0.2, 0.3, 0.4])])
    cs = model.com(qs)
    assert cs.shape == (3, 2)
    np.testing.assert_array_equal(cs[0], c)
    p = model.joint_positions(np.zeros(4))
    assert p.shape == (5, 2)
    np.testing.assert_allclose(p[0], [0.0, model.ankle_height_m])
    np.testing.assert_allclose(p[:, 0], 0.0, atol=1e-15)
    np.testing.assert_allclose(p[-1, 1], model.ankle_height_m + sum(s.length_m for s in model.segments))
    ps = model.joint_positions(qs)
    assert ps.shape == (3, 5, 2)
    np.testing.assert_array_equal(ps[1], p)
    # Seated: hip ≈ 0.495 m high, thigh ≈ horizontal behind the knee.
    seated = model.joint_positions(SEATED)
    assert seated[2, 1] == pytest.approx(0.495, abs=1e-3)
    # The CoM is the mass-weighted mean of the segment CoMs built from the points.
    segs = model.segments
    for q in qs:
        pts = model.joint_positions(q)
        com = sum(
            s.mass_kg * (pts[i] + (pts[i + 1] - pts[i]) * s.com_from_distal_m / s.length_m)
            for i, s in enumerate(segs)
        )
        np.testing.assert_allclose(model.com(q), com / sum(s.mass_kg for s in segs), atol=1e-12)
    with pytest.raises(SynstandError):
        model.com(np.zeros((3, 5)))


def test_energy_is_conserved_by_a_passive_python_run(model):
    p = passive(model)
    tr = synstand.simulate(p, duration_s=3.0).trajectory
    e = np.array([sum(p.energy(q, qd)) for q, qd in zip(tr.q, tr.qd)])
    ke = np.array([p.energy(q, qd)[0] for q, qd in zip(tr.q, tr.qd)])
    assert ke.max() > 100.0
    assert np.abs(e - e[0]).max() / ke.max() < 1e-4


# Outcome of a given trajectory (the tracker behind simulate, via _core.classify) --------------


def _path(knots, seat_off_t, h=0.555, dt=1e-3):
    t = np.arange(0.0, knots[-1][0] + dt / 2, dt)
    k = np.array(knots)
    com = np.column_stack([np.interp(t, k[:, 0], k[:, 1]), np.interp(t, k[:, 0], k[:, 2])])
    seated = t < seat_off_t
    hip_y = np.where(seated, h - 0.06, h + 0.1)
    chair_fy = np.where(seated, 600.0, 0.0)
    return t, com, hip_y, chair_fy


@pytest.mark.parametrize(
    "knots, seat_off, label, strategy",
    [
        (
            [(0, -0.34, 0.68), (1.0, -0.2, 0.72), (1.5, 0.0, 1.03), (3.0, 0.0, 1.03)],
            1.0,
            "stood_up",
            "momentum",
        ),
        (
            [(0, -0.34, 0.68), (1.2, -0.05, 0.72), (1.8, 0.0, 1.03), (3.0, 0.0, 1.03)],
            1.2,
            "stood_up",
            "stabilisation",
        ),
        (
            [(0, -0.34, 0.68), (1.0, -0.05, 0.72), (1.5, 0.1, 0.9), (2.0, 0.4, 0.8)],
            1.0,
            "fell_forward",
            "none",
        ),
        (
            [(0, -0.34, 0.68), (1.0, -0.05, 0.72), (1.5, 0.0, 0.9), (2.0, -0.4, 0.6)],
            1.0,
            "fell_backward",
            "none",
        ),
        (
            [(0, -0.34, 0.68), (1.0, -0.05, 0.72), (2.0, 0.0, 0.95), (3.0, 0.0, 0.95)],
            1.0,
            "unable_to_lift",
            "none",
        ),
    ],
)
def test_classify_constructed_trajectories(model, knots, seat_off, label, strategy):
    crit = {
        "outcome.support_x_min_m": -0.10,
        "outcome.support_x_max_m": 0.20,
        "outcome.height_threshold_m": 1.0,
        "outcome.strategy_threshold_x_m": -0.10,
        "outcome.lift_off": "seat_off",
        "chair.height_m": 0.555,
    }
    o = synstand._core.classify(model.replace(crit).core, *_path(knots, seat_off))
    assert (o["label"], o["strategy"]) == (label, strategy)
    assert o["metrics"]["seat_off_time_s"] == pytest.approx(seat_off, abs=1e-9)


def test_classify_matches_simulate(model, default_run):
    tr = default_run.trajectory
    hip_y = np.ascontiguousarray(model.joint_positions(tr.q)[:, 2, 1])
    o = synstand._core.classify(model.core, tr.t, tr.com, hip_y, np.ascontiguousarray(tr.force_chair[:, 1]))
    out = default_run.outcome
    assert (o["label"], o["strategy"], o["stays_up"], o["fall_direction"]) == (
        out.label,
        out.strategy,
        out.stays_up,
        out.fall_direction,
    )
    for k in (
        "seat_off_time_s",
        "com_x_at_seat_off_m",
        "time_com_reaches_eta_s",
        "max_com_height_m",
        "success_time_s",
        "fall_time_s",
    ):
        a, b = o["metrics"][k], out.metrics[k]
        assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, abs=1e-12), k


def test_with_synergies_loads_a_synergy_file(model, tmp_path):
    shifted = model.replace({"synergy.1.onset_shift_s": 0.1})
    m = shifted.with_synergies(ROOT / "models" / "nominal_synergies.toml")
    # The default's own synergy file: the same synergies, with the shifts reset to 0.
    assert m.n_synergies == model.n_synergies
    for a, b in zip(m.synergies(), model.synergies()):
        np.testing.assert_array_equal(a["weights"], b["weights"])
        assert a["kind"] == b["kind"]
        assert a["onset_shift_s"] == 0.0 and a["amplitude_scale"] == 1.0
    with pytest.raises(SynstandError, match="cannot read synergy file"):
        model.with_synergies(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text(
        "[[synergy]]\nweights = { QUAD = 1.0 }\ntrapezoid = { onset_s = 0.1, rise_end_s = 0.2, "
        "plateau_end_s = 0.3, offset_s = 0.4, amplitude = 1.0 }\n"
    )
    with pytest.raises(SynstandError, match=r"synergy\.1\.weight\.QUAD: unknown muscle"):
        model.with_synergies(bad)


def test_simulate_defaults_to_the_model_duration(model: synstand.Model) -> None:
    # issue 13 item 2: the API's defaults come from the model
    short = model.replace({"simulation.duration_s": 1.0})
    tr = synstand.simulate(short).trajectory
    assert len(tr.t) == 1001 and tr.t[-1] == pytest.approx(1.0)
    end = synstand.simulate(model, record=False).outcome.metrics["end_time_s"]
    assert end <= model.get("simulation.duration_s")
