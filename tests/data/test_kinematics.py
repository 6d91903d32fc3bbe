"""Joint angles from markers (docs/model.md conventions), derivatives, seat-off detection, alignment."""

import numpy as np
import pytest

from synstand.data import inverse
from synstand.data import kinematics as kin


def test_joint_angles_invert_the_model_kinematics(model):
    rng = np.random.default_rng(0)
    q = np.column_stack(
        [
            rng.uniform(-0.3, 0.4, 50),
            rng.uniform(0, 2.0, 50),
            rng.uniform(-0.2, 2.0, 50),
            rng.uniform(-0.3, 0.8, 50),
        ]
    )
    p = model.joint_positions(q)
    markers = {"ankle": p[:, 0], "knee": p[:, 1], "hip": p[:, 2], "lumbar": p[:, 3], "head": p[:, 4]}
    assert np.max(np.abs(kin.joint_angles(markers) - q)) < 1e-12
    # a shoulder marker anywhere on the HAT line gives the same angles, translation does not matter
    d = (p[:, 4] - p[:, 3]) * 0.7
    m2 = {k: v + np.array([0.4, -0.1]) for k, v in dict(markers, shoulder=p[:, 3] + d).items()}
    assert np.max(np.abs(kin.joint_angles(m2) - q)) < 1e-12


def test_derivatives_of_a_cubic_are_exact():
    t = np.linspace(0, 2, 201)
    q = np.column_stack([t**3, 2 * t**2, -t, np.ones_like(t)])
    to = np.linspace(0.1, 1.9, 37)
    a, b, c = kin.derivatives(t, q, to)
    assert np.allclose(a[:, 0], to**3) and np.allclose(b[:, 0], 3 * to**2) and np.allclose(c[:, 0], 6 * to)
    assert np.allclose(c[:, 1], 4.0) and np.allclose(b[:, 2], -1.0)


def test_seat_off_from_the_plate_and_the_hip_marker():
    t = np.arange(3000) / 1000.0
    f = np.where(t < 1.2, 600.0, np.where(t < 1.3, 600.0 * (1.3 - t) / 0.1, 0.0))
    hip = 0.5 + 0.2 * np.clip(t - 1.0, 0, None)  # rises above 0.555 at 1.275 s
    so = kin.seat_off(t, f, hip, t, 0.555)
    assert so.seated_load_n == pytest.approx(600.0)
    assert so.t_s == pytest.approx(
        1.298, abs=0.005
    )  # 2 % of 600 N = 12 N at 1.298 s (± the 25 Hz filter's smoothing of the kink)
    assert so.t_marker_s == pytest.approx(1.275, abs=1e-3)
    with pytest.raises(ValueError, match="disagree by"):
        kin.seat_off(t, f, hip - 0.05, t, 0.555)  # marker would say 1.525 s
    with pytest.raises(ValueError, match="never unloads"):
        kin.seat_off(t, np.full_like(t, 600.0))
    with pytest.raises(ValueError, match="must start seated"):
        kin.seat_off(t, np.zeros_like(t))


def test_window_grid_and_coverage():
    rel, ab = kin.window_grid(1.5, (-1.0, 1.0), 1000.0)
    assert (
        len(rel) == 2001
        and rel[0] == -1.0
        and rel[-1] == pytest.approx(1.0)
        and ab[1000] == pytest.approx(1.5)
    )
    with pytest.raises(ValueError, match="not inside the recording"):
        kin.check_window(ab, 0.0, 2.0, "t", (-1.0, 1.0))


def test_reference_seat_off_is_where_the_chair_force_vanishes(model):
    ts = inverse.reference_seat_off(model)
    r = model.reference()
    qdd = np.gradient(r["qd"], r["t"], axis=0)
    fy = model.inverse_dynamics(r["q"], r["qd"], qdd).force_chair[:, 1]
    i = np.searchsorted(r["t"], ts)
    assert fy[i - 1] > 0 and fy[i] <= 0
