"""The MuJoCo peer of `make bench` (benchmarks/mjcf/*.xml): the committed files are what
`python -m benchmarks.mjcf` makes of the default model, and (where mujoco is installed) they
are the model's body: its tendons' moment arms and F_max, its joint ranges and its seat."""

from __future__ import annotations

import numpy as np
import pytest

import synstand
from benchmarks import mjcf

JOINTS = mjcf.JOINTS


def test_committed_files_are_up_to_date(model):
    for name, text in mjcf.files(model).items():
        path = mjcf.DIR / name
        assert path.is_file(), f"{path} missing: run `python -m benchmarks.mjcf`"
        assert path.read_text() == text, f"{path} is out of date: run `python -m benchmarks.mjcf`"


def test_the_files_grow_by_what_they_say(model):
    texts = mjcf.files(model)
    assert "<muscle" not in texts["skeleton.xml"]
    assert texts["muscles.xml"].count("<muscle ") == 12
    assert 'contact="disable"' in texts["muscles.xml"]
    assert 'contact="disable"' not in texts["muscles_contact.xml"]
    assert texts["muscles_contact.xml"].count('limited="true"') == 4


@pytest.fixture(scope="module")
def mujoco():
    return pytest.importorskip("mujoco")


def test_tendons_carry_the_models_moment_arms_and_strength(model, mujoco):
    m = mujoco.MjModel.from_xml_path(str(mjcf.DIR / "muscles.xml"))
    d = mujoco.MjData(m)
    names = list(synstand._core.MUSCLE_NAMES)
    r = np.array([[model.get(f"muscles.{n}.moment_arm_m.{j}") for n in names] for j in JOINTS])
    assert np.count_nonzero(r) == mjcf.files(model)["muscles.xml"].count("<joint joint=")
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(-1.0, 1.0, 4)
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        # synstand: l_i = l_ref,i − Σ_k r_ik (θ_k − θ_ref,k): the tendon's length is −Rᵀ θ.
        np.testing.assert_allclose(d.ten_length, -(r.T @ q), atol=1e-15)
    f_max = [model.get(f"muscles.{n}.f_max_n") * model.get("muscle_law.strength_scale") for n in names]
    np.testing.assert_array_equal(m.actuator_gainprm[:, 2], f_max)
    assert [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)] == names


def test_contact_file_has_the_models_ranges_damping_and_seat(model, mujoco):
    m = mujoco.MjModel.from_xml_path(str(mjcf.DIR / "muscles_contact.xml"))
    d = mujoco.MjData(m)
    lo = [model.get(f"resistance.range_lo_rad.{j}") for j in JOINTS]
    hi = [model.get(f"resistance.range_hi_rad.{j}") for j in JOINTS]
    np.testing.assert_array_equal(m.jnt_range, np.array([lo, hi]).T)
    damping = [model.get(f"resistance.damping_nms_per_rad.{j}") for j in JOINTS]
    np.testing.assert_array_equal(m.dof_damping, damping)
    # Seated (initial posture): the hip sphere rests on the seat's top, inside its span.
    d.qpos[:] = [model.get(f"initial.q_rad.{j}") for j in JOINTS]
    mujoco.mj_forward(m, d)
    seat = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "seat")
    hip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "hip")
    seat_top = d.geom_xpos[seat][2] + m.geom_size[seat][2]
    assert d.geom_xpos[hip][2] - m.geom_size[hip][0] == pytest.approx(seat_top, abs=1e-12)
    x = d.geom_xpos[hip][0]
    assert model.get("chair.seat_x_min_m") < x < model.get("chair.seat_x_max_m")
